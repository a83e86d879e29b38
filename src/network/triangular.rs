//! The 2D triangular lattice (physics.md 3.5): equilateral triangles of side a,
//! one k, optionally Kirkwood angular springs between adjacent bonds at each node.
//!
//! Angular constant, in the paper's convention: the job gives `angular` = beta_p
//! (k0 a0^2 per rad^2), for which the paper prints nu2 = (1 - x)/(3 + x) with
//! x = 3 beta_p / (2 k a^2). In this code each angle stores (beta/2)(delta theta)^2
//! with beta = beta_p / 4, which gives the same x = 6 beta / (k a^2); so the mapping
//! is `beta_per_angle = angular / 4`.
//!
//! Sites: rows of spacing a sqrt3/2 with every other row shifted by a/2, the
//! lattice centred on the shape's centre; sites inside the shape are kept.

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::cells::CellList;
use crate::network::{Angles, Lattice, Network, Springs};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangularParams {
    pub spacing: f64,
    /// beta_p of the paper's convention (0: no angular springs).
    pub angular: f64,
    /// Mass density (m0/a0^2).
    pub density: f64,
}

/// Per-angle constant of this code from the paper's beta_p.
pub fn beta_per_angle(angular_paper: f64) -> f64 {
    angular_paper / 4.0
}

pub fn build(shape: &Shape, p: &TriangularParams, ctl: &Control) -> Result<Network> {
    if shape.dim() != 2 {
        return Err(Error::invalid(
            "shape.kind",
            "triangular lattices fill 2D shapes (rectangle, disk)",
        ));
    }
    let a = p.spacing;
    let h = a * 3f64.sqrt() / 2.0;
    let (lo, hi) = shape.bounds();
    let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let rows = (0.5 * (hi[1] - lo[1]) / h + 1e-9).floor() as i64;
    let cols = (0.5 * (hi[0] - lo[0]) / a + 1e-9).floor() as i64 + 1;
    let mut pos = Vec::new();
    for j in -rows..=rows {
        for i in -cols..=cols {
            let shift = if j.rem_euclid(2) == 1 { 0.5 } else { 0.0 };
            let x = [c[0] + (i as f64 + shift) * a, c[1] + j as f64 * h, 0.0];
            if shape.contains(&x) {
                pos.push(x);
            }
        }
    }
    ctl.check()?;
    // nearest neighbours are the pairs within a; the next distance is a sqrt3
    let range = 1.01 * a;
    let cells = CellList::new(&pos, range);
    let pairs = cells.pairs_within(&pos, range, ctl)?;
    let mut springs = Springs::default();
    for (i, j) in pairs {
        springs.push(i, j, 1.0, a);
    }
    let n = pos.len();
    let mut net = Network {
        dim: 2,
        mass: vec![p.density * a * h; n],
        surface: vec![false; n],
        pos,
        springs,
        angles: Angles::default(),
        volume: shape.measure(),
        spring_constant: 1.0,
        angular_constant: 0.0,
        lattice: Lattice::Triangular { a },
    };
    // surface: fewer than 6 neighbours
    let (off, _) = net.adjacency();
    for v in 0..n {
        net.surface[v] = off[v + 1] - off[v] < 6;
    }
    if p.angular > 0.0 {
        net.angles = adjacent_angles(&net, beta_per_angle(p.angular));
        net.angular_constant = p.angular;
    }
    Ok(net)
}

/// Angles between consecutive bonds around each node that subtend less than pi
/// (six per bulk node, fewer on the boundary), each with constant `beta`.
pub fn adjacent_angles(net: &Network, beta: f64) -> Angles {
    let (off, adj) = net.adjacency();
    let mut angles = Angles::default();
    let mut around: Vec<(f64, u32)> = Vec::new();
    for v in 0..net.nodes() {
        around.clear();
        let pv = net.pos[v];
        for &(w, _) in &adj[off[v] as usize..off[v + 1] as usize] {
            let q = net.pos[w as usize];
            around.push(((q[1] - pv[1]).atan2(q[0] - pv[0]), w));
        }
        around.sort_by(|x, y| x.0.total_cmp(&y.0));
        let m = around.len();
        if m < 2 {
            continue;
        }
        for t in 0..m {
            let (t0, a) = around[t];
            let (t1, b) = around[(t + 1) % m];
            let mut gap = t1 - t0;
            if gap <= 0.0 {
                gap += 2.0 * std::f64::consts::PI;
            }
            if gap < std::f64::consts::PI - 1e-6 {
                angles.center.push(v as u32);
                angles.a.push(a);
                angles.b.push(b);
                angles.beta.push(beta);
                angles.rest.push(gap);
            }
        }
    }
    angles
}

/// Estimated (nodes, springs), for the job limits.
pub fn estimate(shape: &Shape, p: &TriangularParams) -> (f64, f64) {
    let n = shape.measure() / (p.spacing * p.spacing * 3f64.sqrt() / 2.0);
    (n, 3.0 * n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bulk_nodes_have_six_neighbours_and_six_angles() {
        let shape = Shape::Disk { radius: 4.0 };
        let net = build(
            &shape,
            &TriangularParams {
                spacing: 1.0,
                angular: 0.4,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        assert!(net
            .pos
            .iter()
            .any(|p| p[0].abs() < 1e-12 && p[1].abs() < 1e-12));
        let (off, _) = net.adjacency();
        let bulk = (0..net.nodes())
            .filter(|&v| off[v + 1] - off[v] == 6)
            .count();
        assert!(bulk > 30);
        let centre = net
            .pos
            .iter()
            .position(|p| p[0].abs() < 1e-12 && p[1].abs() < 1e-12)
            .unwrap() as u32;
        let at_centre = net.angles.center.iter().filter(|&&c| c == centre).count();
        assert_eq!(at_centre, 6);
        assert!(net
            .angles
            .rest
            .iter()
            .all(|t| (t - std::f64::consts::PI / 3.0).abs() < 1e-9));
        assert!(net.springs.rest.iter().all(|&l| l == 1.0));
    }
}
