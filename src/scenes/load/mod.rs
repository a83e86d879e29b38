//! Scene `load` (physics.md 4.6): supports and loads of your own on any
//! object. Regions select nodes (`regions.rs`); supports hold them and a case
//! that leaves a rigid-body mode free is refused naming it (`supports.rs`);
//! forces are spread over their regions by area or volume, gravity by mass
//! (`loads.rs`); the solved state reports displacements, probes, reactions,
//! energies, spring and node-stress statistics (`measure.rs`); and every
//! result carries an error estimate from the same case on coarser networks
//! (`estimate.rs`). It generalises `uniaxial` (clamped grips: two plane
//! supports with the grips' displacements) and `cantilever` (a plane fixed,
//! a force on the other end).

pub mod estimate;
pub mod faces;
pub mod loads;
pub mod measure;
pub mod regions;
pub mod supports;

use serde::{Deserialize, Serialize};

use crate::artifacts::Fields;
use crate::control::Control;
use crate::error::Result;
use crate::geometry::{Shape, Vec3};
use crate::network::{Lattice, Network};
use crate::scenes::common::SystemCache;
use crate::solve::bc::BoundaryConditions;
use crate::solve::nonlinear::{self, NonlinearReport};
use crate::solve::{SolveReport, SolverOptions};

pub use estimate::{ErrorEstimate, Estimate};
pub use loads::{AppliedLoad, Load};
pub use measure::{Largest, Probe, SpringStats, StressStats};
pub use regions::{Region, Share, Side};
pub use supports::{Support, SupportKind};

/// The scene's parameters, resolved at admission (`scenes[i]` of a job).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadParams {
    /// The scene's path (`scenes[2]`), for the refusals made at run time.
    pub at: String,
    pub supports: Vec<Support>,
    pub loads: Vec<Load>,
    pub probes: Vec<Vec3>,
    pub nonlinear: bool,
    pub estimate: Estimate,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SupportResult {
    /// The region's kind (`plane`, `box`, ...).
    pub region: String,
    /// Nodes in the region.
    pub nodes: usize,
    /// Degrees of freedom it holds (those an earlier support held stay
    /// that one's).
    pub held_dofs: usize,
    /// The force the support exerts on the object (k0 a0).
    pub reaction: Vec3,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoadResult {
    pub supports: Vec<SupportResult>,
    pub loads: Vec<AppliedLoad>,
    /// |sum of the reactions + sum of the loads| / the largest of their
    /// magnitudes: how well the reactions balance the loads.
    pub balance: f64,
    pub max_displacement: Largest,
    pub probes: Vec<Probe>,
    pub probe_method: String,
    /// Stored elastic energy (k0 a0^2).
    pub strain_energy: f64,
    /// Work of the loads and the imposed displacements: linear, applied
    /// proportionally, half of (loads + reactions) . u (Clapeyron; equal to
    /// the strain energy at equilibrium); nonlinear, the dead loads' f . u
    /// when the imposed displacements are zero (else None: the work then
    /// depends on the path).
    pub external_work: Option<f64>,
    pub springs: SpringStats,
    pub stress: StressStats,
    pub nonlinear: bool,
    /// The error estimate from coarser networks (absent with
    /// `"error_estimate": false`, or when it could not be made: see
    /// `error_estimate_note`).
    pub error_estimate: Option<ErrorEstimate>,
    pub error_estimate_note: Option<String>,
    pub solver: SolveReport,
    pub nonlinear_solver: Option<NonlinearReport>,
}

/// A case solved on one network.
struct Solved {
    u: Vec<f64>,
    bc: BoundaryConditions,
    support_nodes: Vec<usize>,
    owned: Vec<Vec<usize>>,
    applied: Vec<AppliedLoad>,
    report: SolveReport,
    nonlinear: Option<NonlinearReport>,
}

/// Build the boundary conditions of the case on `net`, check them and solve.
fn solve_case(
    net: &Network,
    shape: &Shape,
    spec: &LoadParams,
    opts: &SolverOptions,
    cache: &mut SystemCache,
    ctl: &Control,
) -> Result<Solved> {
    one_body(net, shape, &spec.at)?;
    let mut bc = BoundaryConditions::new(net);
    let mut nodes = Vec::with_capacity(spec.supports.len());
    for s in &spec.supports {
        let path = format!("{}.region", s.at);
        let ids = s.region.select(net, shape, &path)?;
        if ids.is_empty() {
            return Err(loads::empty(&path, &s.region));
        }
        nodes.push(ids);
    }
    let owned = supports::apply(&spec.supports, &nodes, &mut bc);
    supports::check_held(net, &bc, &spec.at)?;
    let applied = loads::apply(&spec.loads, net, shape, &mut bc)?;
    let (u_lin, report, sys) = cache.solve(net, &bc, opts, ctl)?;
    let (u, nl) = if spec.nonlinear {
        let (u, r) = nonlinear::solve(net, &bc, sys, opts, &Default::default(), ctl)?;
        (u, Some(r))
    } else {
        (u_lin, None)
    };
    Ok(Solved {
        u,
        bc,
        support_nodes: nodes.iter().map(Vec::len).collect(),
        owned,
        applied,
        report,
        nonlinear: nl,
    })
}

/// Refuse a mesh whose fill falls apart: a load case acts on one body (its
/// supports hold one piece, the others would float free).
fn one_body(net: &Network, shape: &Shape, at: &str) -> Result<()> {
    if shape.mesh().is_none() {
        return Ok(());
    }
    let mut pieces: Vec<usize> = crate::network::stats::pieces(net)
        .iter()
        .map(Vec::len)
        .collect();
    if pieces.len() <= 1 {
        return Ok(());
    }
    pieces.sort_unstable_by(|a, b| b.cmp(a));
    Err(crate::error::Error::invalid(
        at,
        format!(
            "a load case needs one body, but the network filling the mesh falls apart into {} pieces of {:?} nodes: load each piece as its own mesh, or use a finer network that joins them",
            pieces.len(),
            pieces
        ),
    ))
}

/// The result of a solved case, without its error estimate, and the node
/// stress.
fn measure_case(net: &Network, spec: &LoadParams, solved: &Solved) -> (LoadResult, Vec<[f64; 6]>) {
    let state = measure::State::new(net, &solved.u, spec.nonlinear);
    let bc = &solved.bc;
    let supports: Vec<SupportResult> = spec
        .supports
        .iter()
        .zip(&solved.owned)
        .zip(&solved.support_nodes)
        .map(|((s, dofs), &n)| SupportResult {
            region: s.region.kind().into(),
            nodes: n,
            held_dofs: dofs.len(),
            reaction: state.reaction(bc, dofs),
        })
        .collect();
    // every load, including the part on held dofs (which the reactions
    // then carry)
    let mut sum = [0.0; 3];
    let mut size = 0.0f64;
    for l in &solved.applied {
        (0..3).for_each(|c| sum[c] += l.total[c]);
        size = size.max(norm3(&l.total));
    }
    for s in &supports {
        (0..3).for_each(|c| sum[c] += s.reaction[c]);
        size = size.max(norm3(&s.reaction));
    }
    let balance = if size > 0.0 { norm3(&sum) / size } else { 0.0 };
    let prescribed_zero = bc
        .fixed
        .iter()
        .zip(&bc.value)
        .all(|(&f, &v)| !f || v == 0.0);
    let external_work = if spec.nonlinear {
        prescribed_zero.then(|| bc.force.iter().zip(&solved.u).map(|(f, u)| f * u).sum())
    } else {
        // half of (f_ext + reactions) . u over every dof: K u . u / 2
        // computed from the loads and the reactions, not the springs
        let mut w = 0.0;
        for (dof, u) in solved.u.iter().enumerate() {
            let reaction = if bc.fixed[dof] {
                state.internal[dof] - bc.force[dof]
            } else {
                0.0
            };
            w += 0.5 * (bc.force[dof] + reaction) * u;
        }
        Some(w)
    };
    let (sigma, stress) = state.stress();
    (
        LoadResult {
            supports,
            loads: solved.applied.clone(),
            balance,
            max_displacement: state.largest(),
            probes: spec.probes.iter().map(|p| state.probe(p)).collect(),
            probe_method: measure::PROBE_METHOD.into(),
            strain_energy: state.strain_energy,
            external_work,
            springs: state.springs(),
            stress,
            nonlinear: spec.nonlinear,
            error_estimate: None,
            error_estimate_note: None,
            solver: solved.report.clone(),
            nonlinear_solver: solved.nonlinear.clone(),
        },
        sigma,
    )
}

fn norm3(v: &Vec3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The quantities the error estimate compares, by name.
fn quantities(r: &LoadResult) -> Vec<(String, Vec<f64>)> {
    let mut out = vec![
        ("strain_energy".to_string(), vec![r.strain_energy]),
        (
            "max_displacement".to_string(),
            vec![r.max_displacement.magnitude],
        ),
    ];
    for (k, p) in r.probes.iter().enumerate() {
        out.push((format!("probes[{k}].displacement"), p.displacement.to_vec()));
    }
    for (k, s) in r.supports.iter().enumerate() {
        out.push((format!("supports[{k}].reaction"), s.reaction.to_vec()));
    }
    out
}

/// The error estimate's coarser networks: `build(1)` builds and calibrates
/// the job's network at twice the spacing, `build(2)` at four times; `order`
/// is the order a lattice's estimate assumes (`estimate.rs`).
pub struct Coarser<'a> {
    pub build: &'a mut dyn FnMut(u32) -> Result<Network>,
    pub order: f64,
}

/// Solve the case on the job's network, measure it, and estimate its error
/// on the coarser networks.
pub fn run(
    net: &Network,
    shape: &Shape,
    spec: &LoadParams,
    opts: &SolverOptions,
    cache: &mut SystemCache,
    ctl: &Control,
    coarse: Coarser,
) -> Result<(LoadResult, Fields)> {
    let solved = solve_case(net, shape, spec, opts, cache, ctl)?;
    let (mut result, sigma) = measure_case(net, spec, &solved);
    let levels = match spec.estimate {
        Estimate::Off => 0,
        Estimate::Two => 1,
        Estimate::Three => 2,
    };
    if levels > 0 {
        match estimate_on(net, shape, spec, opts, ctl, coarse, levels, &result) {
            Ok(e) => result.error_estimate = Some(e),
            Err(note) => result.error_estimate_note = Some(note),
        }
        // a cancel or timeout while estimating stops the job, not the estimate
        ctl.check()?;
    }
    let fields = Fields {
        displacement: solved.u,
        fixed: solved.bc.fixed,
        node_stress: sigma,
        ..Default::default()
    };
    Ok((result, fields))
}

/// The error estimate, or why it could not be made (a region that selects
/// nodes by id, a coarse network that cannot be built or misses a region).
/// A cancel or timeout is not a note: it stops the job.
#[allow(clippy::too_many_arguments)]
fn estimate_on(
    net: &Network,
    shape: &Shape,
    spec: &LoadParams,
    opts: &SolverOptions,
    ctl: &Control,
    coarse: Coarser,
    levels: u32,
    fine: &LoadResult,
) -> std::result::Result<ErrorEstimate, String> {
    let by_id = spec.supports.iter().any(|s| s.region.by_id())
        || spec
            .loads
            .iter()
            .any(|l| matches!(l, Load::Force { region, .. } if region.by_id()));
    if by_id {
        return Err("a region selects nodes by id, which name nodes of this network only: no coarser network has them".into());
    }
    let mut spacings = vec![estimate::spacing(net)];
    let mut nodes = vec![net.nodes()];
    let mut coarse_q = Vec::new();
    for level in 1..=levels {
        let c = (coarse.build)(level).map_err(|e| {
            format!(
                "the network of {} times the spacing cannot be built: {}",
                1 << level,
                e.message()
            )
        })?;
        let mut cache = SystemCache::default();
        let solved = solve_case(&c, shape, spec, opts, &mut cache, ctl).map_err(|e| {
            format!(
                "the case on the network of {} times the spacing ({} nodes) fails: {}",
                1 << level,
                c.nodes(),
                e.message()
            )
        })?;
        let (r, _) = measure_case(&c, spec, &solved);
        spacings.push(estimate::spacing(&c));
        nodes.push(c.nodes());
        coarse_q.push(quantities(&r));
    }
    let order = (!matches!(net.lattice, Lattice::Random { .. })).then_some(coarse.order);
    Ok(estimate::combine(
        &quantities(fine),
        &coarse_q,
        order,
        spacings,
        nodes,
    ))
}
