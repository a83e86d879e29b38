//! Helpers the solved scenes share: the network's connection range, node sets at
//! the ends of a bar, least-squares slopes, cross-section properties, and the
//! linear-system cache that lets scenes with the same constraints share one
//! factorisation or hierarchy.

use std::borrow::Cow;
use std::collections::HashMap;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::{Lattice, Network};
use crate::solve::angle::{angle_nodes, linear_change};
use crate::solve::assemble::linear_tension;
use crate::solve::bc::BoundaryConditions;
use crate::solve::{LinearSystem, SolveReport, SolverOptions};

/// The continuum material a network stands for, which the scenes' theories
/// use: the target E when the network was calibrated for its bulk (with the
/// bulk's Poisson ratio), else the network's own Eq. 20 (Born) moduli.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Material {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    /// `eq20` (the network's Born moduli), `closed_form` (a lattice's bulk),
    /// `bulk_eq20` (a corrected random network's bulk), `homogenized` (the
    /// periodic cells' mean).
    pub source: Cow<'static, str>,
}

impl Material {
    /// The network's own Born (Eq. 20) moduli.
    pub fn of_network(net: &Network) -> Material {
        let iso = crate::theory::born::isotropic_projection(
            net.dim,
            &crate::theory::born::born_parts(net).total(),
        );
        Material {
            youngs_modulus: iso.youngs_modulus,
            poisson_ratio: iso.poisson_ratio,
            source: "eq20".into(),
        }
    }
}

/// Longest spring rest length: the connection range (lattices: a sqrt2 for s18,
/// a sqrt3 for s14; random networks: about max_distance).
pub fn connection_range(net: &Network) -> f64 {
    match net.lattice {
        Lattice::Random { max_distance, .. } => max_distance,
        _ => net.springs.rest.iter().cloned().fold(0.0, f64::max),
    }
}

/// Depth of the first layer of nodes at a face: half a lattice spacing for
/// lattices (exactly one node layer), 1.1 minL for random networks.
pub fn end_layer(net: &Network) -> f64 {
    match net.lattice {
        Lattice::Random { min_distance, .. } => 1.1 * min_distance,
        Lattice::Cubic { a, .. } | Lattice::Triangular { a } => 0.5 * a,
    }
}

/// Node extent along an axis.
pub fn extent(net: &Network, axis: usize) -> (f64, f64) {
    net.pos
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[axis]), hi.max(p[axis]))
        })
}

/// Least-squares slope and intercept of y against x.
pub fn fit_line(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let n = xs.len() as f64;
    if xs.len() < 2 {
        return None;
    }
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// Momentum flow through the plane x_axis = `at` under the displacement `u`
/// (linear forces): the force along `axis` the part beyond the plane exerts on
/// the part before it, summed over the springs that cross it and the angles
/// with nodes on both sides (each angle's forces on its nodes before the plane).
pub fn plane_force(net: &Network, u: &[f64], axis: usize, at: f64) -> f64 {
    let before = |v: usize| net.pos[v][axis] < at;
    let mut force = 0.0;
    for s in 0..net.springs.len() {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        if before(i) == before(j) {
            continue;
        }
        // the pull of the far part on the near one along this spring
        let (t, n) = linear_tension(net, u, s);
        let toward_far = if before(i) { 1.0 } else { -1.0 };
        force += t * toward_far * n[axis];
    }
    for t in 0..net.angles.len() {
        let nodes = angle_nodes(net, t);
        let near = nodes.iter().filter(|&&v| before(v)).count();
        if near == 0 || near == 3 {
            continue;
        }
        // force on node p: -beta (g . u) g_p
        let (change, st) = linear_change(net, t, u);
        for (p, &v) in nodes.iter().enumerate() {
            if before(v) {
                force -= net.angles.beta[t] * change * st.grad[2 * p + axis];
            }
        }
    }
    force
}

/// Area of the section perpendicular to `axis` and its second moment for bending
/// along `bend` (the deflection direction), from the object's shape.
pub fn section(shape: &Shape, axis: usize, bend: usize) -> Result<(f64, f64)> {
    match *shape {
        Shape::Box { size } => {
            let other = 3 - axis - bend;
            let (h, b) = (size[bend], size[other]);
            Ok((h * b, b * h.powi(3) / 12.0))
        }
        // a 2D strip: its width is the section, per unit thickness
        Shape::Rectangle { size } if axis < 2 && bend < 2 && bend != axis => {
            let h = size[bend];
            Ok((h, h.powi(3) / 12.0))
        }
        Shape::Cylinder { radius, .. } if axis == 2 => {
            let a = std::f64::consts::PI * radius * radius;
            Ok((a, std::f64::consts::PI * radius.powi(4) / 4.0))
        }
        _ => Err(Error::invalid(
            "shape.kind",
            "this scene needs a bar: a box (or a cylinder along z), or a rectangle in 2D",
        )),
    }
}

/// A coordinate axis: a scene's loading axis, the direction of a force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// 0, 1 or 2: the coordinate's index.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// `x`, `y` or `z`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// Prepared linear systems by constraint pattern: scenes whose boundary
/// conditions fix the same dofs share one factorisation or hierarchy.
#[derive(Default)]
pub struct SystemCache {
    systems: HashMap<Vec<bool>, LinearSystem>,
}

impl SystemCache {
    pub fn solve(
        &mut self,
        net: &Network,
        bc: &BoundaryConditions,
        opts: &SolverOptions,
        ctl: &Control,
    ) -> Result<(Vec<f64>, SolveReport, &LinearSystem)> {
        if !self.systems.contains_key(&bc.fixed) {
            let sys = LinearSystem::new(net, bc, opts, ctl)?;
            self.systems.insert(bc.fixed.clone(), sys);
        }
        let sys = &self.systems[&bc.fixed];
        let (u, mut report) = sys.solve(net, bc, ctl)?;
        report.reused = report.reused || sys.solves() > 1;
        Ok((u, report, sys))
    }
}

/// Relative error (a - b) / b; against a reference of exactly 0 (a target
/// Poisson ratio of 0) the difference a - b, which is what a relative error
/// would be measured in for a quantity of order one.
pub fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a - b
    } else {
        (a - b) / b
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn errors_against_zero_are_differences() {
        assert_eq!(super::rel(1.5, 1.0), 0.5);
        assert_eq!(super::rel(0.01, 0.0), 0.01);
        assert!(super::rel(0.0, 0.0) == 0.0);
    }
}
