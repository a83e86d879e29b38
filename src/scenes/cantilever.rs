//! Scene `cantilever` (physics.md 4.3): a bar with one end frozen (lattices: the
//! first layer of nodes; random networks: nodes within 1.1 minL of the end) and a
//! force perpendicular to it on the free end, shared equally by the end nodes.
//! The centre-line deflection is compared with Euler-Bernoulli,
//! y = F x^2 (3L - x) / (6 E I), and Timoshenko, which adds F x / (kappa G A)
//! with kappa = 5/6, x measured from the middle of the frozen region. With
//! `nonlinear` the geometrically exact equilibrium is solved (large loads), where
//! the linear theories are shown for reference only.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::artifacts::Fields;
use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::{Lattice, Network};
use crate::scenes::common::{end_layer, extent, rel, section, Axis, Material, SystemCache};
use crate::scenes::validity::{
    Validity, SLENDER_EULER_BERNOULLI, SLENDER_TIMOSHENKO, SMALL_DEFLECTION,
};
use crate::solve::bc::BoundaryConditions;
use crate::solve::nonlinear::{self, NonlinearReport};
use crate::solve::{SolveReport, SolverOptions};

/// The scene's parameters, resolved at admission (`scenes[i]` of a job).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CantileverParams {
    /// Total end force (k0 a0).
    pub force: f64,
    pub direction: Direction,
    /// Geometrically exact (large-load) solve.
    pub nonlinear: bool,
    /// Points of the deflection profile (None: one per lattice layer, 16 for
    /// random networks).
    pub samples: Option<usize>,
}

/// The direction of the end force, perpendicular to the bar (along x).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Direction {
    #[serde(rename = "-y")]
    MinusY,
    #[serde(rename = "+y")]
    PlusY,
    #[serde(rename = "-z")]
    MinusZ,
    #[serde(rename = "+z")]
    PlusZ,
}

impl Direction {
    /// The axis the force is along, and its sign.
    pub fn axis_sign(self) -> (Axis, f64) {
        match self {
            Direction::MinusY => (Axis::Y, -1.0),
            Direction::PlusY => (Axis::Y, 1.0),
            Direction::MinusZ => (Axis::Z, -1.0),
            Direction::PlusZ => (Axis::Z, 1.0),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ProfilePoint {
    /// Distance from the middle of the frozen region (a0).
    pub x: f64,
    /// Mean deflection of the nodes at x, along the force (a0, signed).
    pub deflection: f64,
    pub euler_bernoulli: f64,
    pub timoshenko: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CantileverErrors {
    /// (tip - theory) / theory at the loaded end.
    pub tip_vs_euler_bernoulli: f64,
    pub tip_vs_timoshenko: f64,
    /// Largest |deflection - timoshenko| over the profile, relative to the
    /// Timoshenko tip deflection.
    pub profile_max_vs_timoshenko: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CantileverResult {
    pub profile: Vec<ProfilePoint>,
    /// Mean deflection of the loaded nodes along the force (a0).
    pub tip_deflection: f64,
    /// Effective length: loaded end minus the middle of the frozen region (a0).
    pub length: f64,
    pub force: f64,
    /// E and nu used by the beam theories (the material the network stands
    /// for: the bulk's when calibrated for it, else the network's Eq. 20).
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    /// Second moment of the section (3D: a0^4; 2D: h^3/12 per unit
    /// thickness, a0^3).
    pub second_moment: f64,
    /// Section area (3D) or width h (2D).
    pub area: f64,
    /// 2D only: how the beam theories read the sheet. `plane_stress`: the
    /// network's E2 and nu2 are a thin sheet's in-plane moduli (E2 = E t,
    /// nu2 = nu for thickness t), and the theories run per unit thickness with
    /// I = h^3/12, A = h, G2 = E2 / (2 (1 + nu2)) (a plane-strain body, E2 =
    /// E / (1 - nu^2) and nu2 = nu / (1 - nu), gives the same deflections in
    /// E2 and nu2).
    pub convention: Option<Cow<'static, str>>,
    pub frozen_nodes: usize,
    pub loaded_nodes: usize,
    pub nonlinear: bool,
    pub error: CantileverErrors,
    /// When the beam theories of `error` hold, and whether this bar meets it.
    pub validity: Vec<Validity>,
    pub solver: SolveReport,
    pub nonlinear_solver: Option<NonlinearReport>,
}

/// The beam theories' conditions: slenderness `l_over_h` (effective length
/// over the section's height along the force) for each, and with a
/// nonlinear solve a small `tip_over_l`.
fn beam_validity(l_over_h: f64, tip_over_l: f64, nonlinear: bool) -> Vec<Validity> {
    let mut out = vec![
        Validity::bounded(
            &["tip_vs_euler_bernoulli"],
            format!(
                "Euler-Bernoulli leaves out shear, which adds about 0.75 (h/L)^2 of the tip \
                 (physics.md 4.3): a slender beam, L/h >= {SLENDER_EULER_BERNOULLI}"
            ),
            "L/h",
            l_over_h,
            Some(SLENDER_EULER_BERNOULLI),
            None,
        ),
        Validity::bounded(
            &["tip_vs_timoshenko", "profile_max_vs_timoshenko"],
            format!(
                "Timoshenko beam: the clamp and the load disturb about a section height each \
                 (St-Venant), so the span needs L/h >= {SLENDER_TIMOSHENKO}"
            ),
            "L/h",
            l_over_h,
            Some(SLENDER_TIMOSHENKO),
            None,
        ),
    ];
    if nonlinear {
        out.push(Validity::bounded(
            &[
                "tip_vs_euler_bernoulli",
                "tip_vs_timoshenko",
                "profile_max_vs_timoshenko",
            ],
            format!(
                "linear beam theory against the geometrically exact solve: small deflection, \
                 |tip| / L <= {SMALL_DEFLECTION} (the elastica's tip is then within 1% of the \
                 linear one)"
            ),
            "|tip| / L",
            tip_over_l.abs(),
            None,
            Some(SMALL_DEFLECTION),
        ));
    }
    out
}

pub fn run(
    net: &Network,
    shape: &Shape,
    spec: &CantileverParams,
    material: &Material,
    opts: &SolverOptions,
    cache: &mut SystemCache,
    ctl: &Control,
) -> Result<(CantileverResult, Fields)> {
    let (axis, sign) = spec.direction.axis_sign();
    let bend = axis.index();
    let d = net.dim;
    let (area, inertia) = section(shape, 0, bend)?;
    let (lo, hi) = extent(net, 0);
    let depth = end_layer(net);
    let layers = match net.lattice {
        Lattice::Random { .. } => None,
        Lattice::Cubic { a, .. } | Lattice::Triangular { a } => {
            Some(((hi - lo) / a).round() as usize + 1)
        }
    };
    let (blo, bhi) = shape.bounds();
    // lattices: first and last node layer; random: within 1.1 minL of the ends
    let (frozen_to, loaded_from) = match net.lattice {
        Lattice::Random { .. } => (blo[0] + depth, bhi[0] - depth),
        _ => (lo + depth, hi - depth),
    };
    let frozen: Vec<usize> = (0..net.nodes())
        .filter(|&v| net.pos[v][0] <= frozen_to)
        .collect();
    let loaded: Vec<usize> = (0..net.nodes())
        .filter(|&v| net.pos[v][0] >= loaded_from)
        .collect();
    if frozen.is_empty() || loaded.is_empty() {
        return Err(Error::failed("cantilever", "no node at one end of the bar"));
    }
    let mut bc = BoundaryConditions::new(net);
    for &v in &frozen {
        bc.fix(v as u32);
    }
    let mut f = [0.0; 3];
    f[bend] = sign * spec.force / loaded.len() as f64;
    for &v in &loaded {
        bc.add_force(v as u32, &f);
    }
    let (fx0, fx1) = frozen
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(net.pos[v][0]), b.max(net.pos[v][0]))
        });
    let x0 = 0.5 * (fx0 + fx1);
    let x_load = loaded.iter().map(|&v| net.pos[v][0]).sum::<f64>() / loaded.len() as f64;
    let length = x_load - x0;
    let (u_lin, report, sys) = cache.solve(net, &bc, opts, ctl)?;
    let (u, nl_report) = if spec.nonlinear {
        let (u, r) = nonlinear::solve(net, &bc, sys, opts, &Default::default(), ctl)?;
        (u, Some(r))
    } else {
        (u_lin, None)
    };
    let (e, nu) = (material.youngs_modulus, material.poisson_ratio);
    let g = e / (2.0 * (1.0 + nu));
    let fsigned = sign * spec.force;
    let eb = |x: f64| fsigned * x * x * (3.0 * length - x) / (6.0 * e * inertia);
    let timo = |x: f64| eb(x) + fsigned * x / (5.0 / 6.0 * g * area);
    // profile: bins along the free part
    let nbins = spec.samples.or(layers).unwrap_or(16).max(2);
    let width = (hi - lo) / nbins as f64;
    let mut sum = vec![0.0; nbins];
    let mut sx = vec![0.0; nbins];
    let mut cnt = vec![0usize; nbins];
    for v in 0..net.nodes() {
        let b = (((net.pos[v][0] - lo) / width) as usize).min(nbins - 1);
        sum[b] += u[d * v + bend];
        sx[b] += net.pos[v][0];
        cnt[b] += 1;
    }
    let profile: Vec<ProfilePoint> = (0..nbins)
        .filter(|&b| cnt[b] > 0)
        .map(|b| {
            let x = sx[b] / cnt[b] as f64 - x0;
            ProfilePoint {
                x,
                deflection: sum[b] / cnt[b] as f64,
                euler_bernoulli: if x > 0.0 { eb(x) } else { 0.0 },
                timoshenko: if x > 0.0 { timo(x) } else { 0.0 },
            }
        })
        .collect();
    let tip = loaded.iter().map(|&v| u[d * v + bend]).sum::<f64>() / loaded.len() as f64;
    let tip_t = timo(length);
    let profile_max = profile
        .iter()
        .map(|p| (p.deflection - p.timoshenko).abs())
        .fold(0.0, f64::max)
        / tip_t.abs();
    let fields = Fields {
        profile: Some((
            vec!["x", "deflection", "euler_bernoulli", "timoshenko"],
            profile
                .iter()
                .map(|p| vec![p.x, p.deflection, p.euler_bernoulli, p.timoshenko])
                .collect(),
        )),
        displacement: u,
        fixed: bc.fixed,
        ..Default::default()
    };
    Ok((
        CantileverResult {
            tip_deflection: tip,
            length,
            force: fsigned,
            youngs_modulus: e,
            poisson_ratio: nu,
            second_moment: inertia,
            area,
            convention: (d == 2).then_some("plane_stress".into()),
            frozen_nodes: frozen.len(),
            loaded_nodes: loaded.len(),
            nonlinear: spec.nonlinear,
            error: CantileverErrors {
                tip_vs_euler_bernoulli: rel(tip, eb(length)),
                tip_vs_timoshenko: rel(tip, tip_t),
                profile_max_vs_timoshenko: profile_max,
            },
            validity: beam_validity(
                length / (bhi[bend] - blo[bend]),
                tip / length,
                spec.nonlinear,
            ),
            profile,
            solver: report,
            nonlinear_solver: nl_report,
        },
        fields,
    ))
}
