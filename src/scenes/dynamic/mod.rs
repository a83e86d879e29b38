//! Scene `dynamic` (physics.md 4.8): the network in time, by
//! `solve::dynamics`. Supports as the `modes` scene's (default the x-min
//! clamp, `[]` a free body); the start is rest, the static solution of
//! `release` loads (a plucked cantilever) and initial `velocity` on
//! regions; `loads` act as steps or pulses. The time step is given or a
//! fraction of the explicit limit (`solve::dynamics::limit`).
//!
//! Reported: the probes' displacement and velocity and the energies at
//! every record, with the balance error; each probe's dominant frequency
//! (`signal.rs`) against bar theory (a box clamped at x-min or free, as
//! `modes`) and against the network's own nearest mode with the shift the
//! integrator predicts for it; for a pulse seen by two probes or more, the
//! speed of its front against the bar, P and S speeds (`theory::waves`)
//! with which of them applies; and the lattice's dispersion at the
//! pulse's length.

pub mod frames;
mod measure;
pub mod signal;

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::artifacts::Fields;
use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::{Lattice, Network};
use crate::scenes::common::{fit_line, rel, Material};
use crate::scenes::load::{loads as load_forces, AppliedLoad, Load, Region, Support};
use crate::scenes::modes::{beam, held, theory_of, Beam, Held};
use crate::scenes::validity::{Validity, SLENDER_TIMOSHENKO};
use crate::solve::assemble::{DofMap, NONE};
use crate::solve::bc::BoundaryConditions;
use crate::solve::dynamics::{
    self, limit, History, IntegrationReport, Integrator, Rayleigh, Schedule, Snapshot, Start,
    System,
};
use crate::solve::eigen::{self, EigenMethod, Problem};
use crate::solve::matrix_free::exact::ExactSprings;
use crate::solve::matrix_free::SpringOperator;
use crate::solve::operator::Operator;
use crate::solve::{LinearSystem, SolverOptions};
use crate::theory::waves;
use measure::{energy_record, frequency_of, validity_of, wave_speed};

/// Most probes of a scene.
pub const MAX_PROBES: usize = 64;
/// Most records (probe samples and energies) a scene keeps.
pub const MAX_RECORDS: usize = 20_000;
/// Records a run keeps by default.
pub const DEFAULT_RECORDS: usize = 4000;
/// Free dofs up to which the network's own lowest modes are solved, to
/// compare the measured frequencies with (above, the comparison is left
/// to a `modes` scene and said so).
pub const MODES_LIMIT: usize = 30_000;
/// The network's modes solved for the comparison.
const COMPARE_MODES: usize = 8;

/// The time step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep {
    Auto { fraction: f64 },
    Given(f64),
}

/// The run's length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Length {
    Steps(usize),
    Duration(f64),
}

/// An initial velocity on a region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Velocity {
    pub at: String,
    pub region: Region,
    pub velocity: Vec3,
    /// A rigid spin about `center` (None: the region's centre of mass).
    pub angular: Option<Vec3>,
    pub center: Option<Vec3>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingParams {
    None,
    Rayleigh(Rayleigh),
    /// zeta at f (None: the first elastic mode's).
    Ratio {
        ratio: f64,
        frequency: Option<f64>,
    },
}

/// The scene's parameters, resolved at admission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DynamicParams {
    pub at: String,
    pub integrator: Integrator,
    pub dt: TimeStep,
    pub length: Length,
    pub supports: Option<Vec<Support>>,
    pub release: Vec<Load>,
    pub velocity: Vec<Velocity>,
    pub loads: Vec<(Load, History)>,
    pub damping: DampingParams,
    pub probes: Vec<Vec3>,
    pub record_every: Option<usize>,
    pub nonlinear: bool,
    /// A frame every this many steps (frames.rs).
    #[serde(default)]
    pub frame_every: Option<usize>,
    /// Keep the frames for the files.
    #[serde(default)]
    pub store_frames: bool,
    /// The admitting instance's `--max-steps`: a `duration` whose steps
    /// only the run knows (dt auto) is held to it.
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
    /// The admitting instance's `--max-frame-mib`, in bytes: the live frames
    /// of a run whose steps only the run knows are held to it.
    #[serde(default = "default_max_frame_bytes")]
    pub max_frame_bytes: f64,
}

/// A stored plan from before these fields: the default limits' (a test in
/// `job::limits` holds them equal).
pub const DEFAULT_MAX_STEPS: usize = 1_000_000;

fn default_max_steps() -> usize {
    DEFAULT_MAX_STEPS
}

fn default_max_frame_bytes() -> f64 {
    frames::DEFAULT_MAX_FRAME_BYTES as f64
}

/// The damping that ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DampingReport {
    pub alpha: f64,
    pub beta: f64,
    /// The ratio asked for and the frequency it holds at (1/t0).
    pub ratio: Option<f64>,
    pub at_frequency: Option<f64>,
}

/// One load as applied, with its time course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimedLoad {
    #[serde(flatten)]
    pub applied: AppliedLoad,
    /// None: a step; else the pulse's length (t0).
    pub duration: Option<f64>,
}

/// A probe's record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeRecord {
    /// The point asked for, and the node recorded (the nearest).
    pub point: Vec3,
    pub node: usize,
    pub position: Vec3,
    /// Per record [ux, uy, uz] (a0) and [vx, vy, vz] (a0/t0).
    pub displacement: Vec<Vec3>,
    pub velocity: Vec<Vec3>,
    pub frequency: Option<Frequency>,
}

/// A probe's measured frequency and what it is compared with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frequency {
    /// f (1/t0) of the dominant component, by `method`.
    pub measured: f64,
    /// `x`, `y` or `z`: the component whose signal was read (the one of
    /// most variance).
    pub component: Cow<'static, str>,
    pub method: Cow<'static, str>,
    pub cycles: f64,
    pub resolution: f64,
    /// The bar theory's mode this component shows (its type and order, the
    /// order nearest in frequency), its f and the error; None where no
    /// theory applies.
    pub theory_mode: Option<Cow<'static, str>>,
    pub theory: Option<f64>,
    pub error: Option<f64>,
    /// The network's nearest mode (f, 1/t0), the error against it, and the
    /// frequency the integrator turns that mode into at this dt (its
    /// relative shift: verlet raises, newmark lowers).
    pub network_mode: Option<f64>,
    pub error_vs_network_mode: Option<f64>,
    pub integrator_shift: Option<f64>,
}

/// Energies at every record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergyRecord {
    pub kinetic: Vec<f64>,
    pub elastic: Vec<f64>,
    pub dissipated: Vec<f64>,
    pub work: Vec<f64>,
    /// (T + V + D - W - (T + V)_0) / scale, scale the most energy the run
    /// held or took in (`scale`).
    pub balance_error: Vec<f64>,
    pub scale: f64,
    pub max_balance_error: f64,
    /// The integrator's conserved energy (`solve::dynamics::Energies`): its
    /// largest change from the start over `scale`; round-off for linear
    /// springs, undamped, under constant loads.
    pub conserved_drift: f64,
}

/// Linear and angular momentum (about the origin, of the displaced
/// positions) at the start and the end: a free body under no load keeps
/// both (velocity Verlet to round-off with exact springs; linear springs
/// are not invariant under a finite rotation, so a spinning body needs
/// `nonlinear`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Momentum {
    pub linear_start: Vec3,
    pub linear_end: Vec3,
    pub angular_start: Vec3,
    pub angular_end: Vec3,
    /// |L_end - L_start| / |L_start| (0 when it starts at 0: then the
    /// change itself).
    pub linear_change: f64,
    pub angular_change: f64,
}

impl Momentum {
    fn new(l0: Vec3, l1: Vec3, a0: Vec3, a1: Vec3) -> Momentum {
        let change = |x: Vec3, y: Vec3| {
            let d = (0..3).map(|c| (y[c] - x[c]).powi(2)).sum::<f64>().sqrt();
            let m = (0..3).map(|c| x[c] * x[c]).sum::<f64>().sqrt();
            if m > 0.0 {
                d / m
            } else {
                d
            }
        };
        Momentum {
            linear_start: l0,
            linear_end: l1,
            angular_start: a0,
            angular_end: a1,
            linear_change: change(l0, l1),
            angular_change: change(a0, a1),
        }
    }
}

/// sum m v and sum m (X + u) x v over every node (held ones still).
fn momentum(net: &Network, dofs: &DofMap, u: &[f64], v: &[f64]) -> (Vec3, Vec3) {
    let d = net.dim;
    let (mut lin, mut ang) = ([0.0; 3], [0.0; 3]);
    for node in 0..net.nodes() {
        let (mut x, mut w) = (net.pos[node], [0.0; 3]);
        for c in 0..d {
            let f = dofs.free[d * node + c];
            if f != NONE {
                x[c] += u[f as usize];
                w[c] = v[f as usize];
            }
        }
        let m = net.mass[node];
        for c in 0..3 {
            lin[c] += m * w[c];
        }
        ang[0] += m * (x[1] * w[2] - x[2] * w[1]);
        ang[1] += m * (x[2] * w[0] - x[0] * w[2]);
        ang[2] += m * (x[0] * w[1] - x[1] * w[0]);
    }
    (lin, ang)
}

/// A wave front's speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaveSpeed {
    /// `longitudinal` (the pulse pushes along the probes' line),
    /// `transverse` (across it) or `oblique`.
    pub polarisation: Cow<'static, str>,
    /// Per probe (by arrival) its distance along the line (a0) and arrival
    /// time (t0): half the peak speed along the pulse's force.
    pub distances: Vec<f64>,
    pub arrivals: Vec<f64>,
    /// The least-squares slope of distance against arrival (a0/t0).
    pub measured: f64,
    /// sqrt(E / rho), sqrt((lambda + 2 mu) / rho), sqrt(mu / rho).
    pub bar_speed: f64,
    pub p_speed: f64,
    pub s_speed: f64,
    pub error_vs_bar: f64,
    pub error_vs_p: f64,
    pub error_vs_s: f64,
    /// Which speed the pulse's length and the section make the theory
    /// (`bar`, `p_wave`, `s_wave`, or `none`), and the error against it.
    pub applies: Cow<'static, str>,
    pub error: Option<f64>,
    /// The pulse's length at the bar speed, and the section across the line.
    pub pulse_length: f64,
    pub section: f64,
}

/// The lattice's dispersion, stated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dispersion {
    /// omega_max / (2 pi): no wave of the network rings above it (1/t0).
    pub cutoff_frequency: f64,
    /// The spacing a the nodes-per-wavelength count uses (a0).
    pub spacing: f64,
    /// A pulse's length over the spacing, and the chain's phase speed over
    /// the long-wave speed at that wavelength: sin(pi / N) / (pi / N).
    pub nodes_per_wavelength: Option<f64>,
    pub phase_speed_ratio: Option<f64>,
    pub note: Cow<'static, str>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DynamicResult {
    pub integrator: Integrator,
    pub nonlinear: bool,
    pub dt: f64,
    /// dt over the explicit limit.
    pub dt_fraction: f64,
    pub limit: limit::Limit,
    pub steps: usize,
    pub duration: f64,
    pub record_every: usize,
    pub damping: DampingReport,
    /// `rest`, `release`, `velocity`, `release+velocity`.
    pub start: Cow<'static, str>,
    pub held_nodes: usize,
    pub held_dofs: usize,
    pub rigid_motions: Vec<Cow<'static, str>>,
    pub release: Vec<AppliedLoad>,
    pub loads: Vec<TimedLoad>,
    pub times: Vec<f64>,
    pub probes: Vec<ProbeRecord>,
    pub energy: EnergyRecord,
    pub momentum: Momentum,
    pub wave: Option<WaveSpeed>,
    pub dispersion: Dispersion,
    /// The frames made (`frame_every`); absent without.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames: Option<frames::FramesReport>,
    /// The network's lowest elastic modes (f, 1/t0) when solved for the
    /// comparison (at most `MODES_LIMIT` free dofs), else empty.
    pub network_modes: Vec<f64>,
    /// Of them, the mechanisms: zero-frequency motions besides the rigid
    /// ones (below 1e-6 of the cutoff), which no spring resists; they
    /// drift at the speed they start with.
    pub soft_modes: usize,
    /// E, nu and rho of the theories (the material the network stands
    /// for, and the job's density).
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub density: f64,
    pub theory: Cow<'static, str>,
    pub validity: Vec<Validity>,
    pub report: IntegrationReport,
}

/// The free-dof stiffness the integrator applies: matrix-free for springs
/// alone, else (and for newmark, which factors it) assembled.
enum Stiff {
    /// With the exact springs' kernel for `nonlinear`.
    Free(SpringOperator, Option<ExactSprings>),
    Matrix(crate::solve::assemble::Stiffness),
}

impl Stiff {
    fn op(&self) -> &dyn Operator {
        match self {
            Stiff::Free(o, _) => o,
            Stiff::Matrix(k) => &k.matrix,
        }
    }
    fn matrix(&self) -> Option<&crate::solve::csr::Csr> {
        match self {
            Stiff::Free(..) => None,
            Stiff::Matrix(k) => Some(&k.matrix),
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub fn run(
    net: &Network,
    shape: &Shape,
    p: &DynamicParams,
    material: &Material,
    density: f64,
    opts: &SolverOptions,
    ctl: &Control,
) -> Result<(DynamicResult, Fields)> {
    let max_steps = p.max_steps;
    let d = net.dim;
    let Held {
        bc,
        nodes: held_nodes,
        clamp_x,
        rigid_motions,
        ends,
    } = held(net, shape, p.supports.as_deref())?;
    let rigid = rigid_motions.len();
    let dofs = DofMap::new(&bc);
    if dofs.is_empty() {
        return Err(Error::invalid(
            format!("{}.supports", p.at),
            "hold every degree of freedom: nothing is left to move",
        ));
    }
    let n = dofs.len();
    let mass: Vec<f64> = dofs.dof.iter().map(|&x| net.mass[x as usize / d]).collect();
    if let Some(i) = mass.iter().position(|&m| !(m > 0.0 && m.is_finite())) {
        return Err(Error::invalid(
            "material.density",
            format!(
                "node {} has mass {}: a dynamic scene needs every free node's mass positive",
                dofs.node_of(i),
                mass[i]
            ),
        ));
    }
    let stiff = match (p.integrator, SpringOperator::new(net, &dofs)) {
        (Integrator::Verlet, Some(op)) => {
            let exact = p.nonlinear.then(|| ExactSprings::new(net, &op));
            Stiff::Free(op, exact)
        }
        _ => Stiff::Matrix(crate::solve::assemble_linear(net, &bc)?.1),
    };
    ctl.check()?;

    // the network's lowest modes: for a ratio at the first mode, and to
    // compare the measured frequencies with
    let want_modes = n <= MODES_LIMIT
        || matches!(
            p.damping,
            DampingParams::Ratio {
                frequency: None,
                ..
            }
        );
    let network_modes = if want_modes {
        lowest_modes(net, &bc, &dofs, &mass, rigid, n, opts, ctl)?
    } else {
        Vec::new()
    };
    let (damping, damping_report) = match p.damping {
        DampingParams::None => (Rayleigh::default(), None),
        DampingParams::Rayleigh(r) => (r, None),
        DampingParams::Ratio { ratio, frequency } => {
            let f = match frequency {
                Some(f) => f,
                None => *network_modes.first().ok_or_else(|| {
                    Error::invalid(
                        format!("{}.damping.frequency", p.at),
                        "the network has no elastic mode to take the ratio at: give frequency",
                    )
                })?,
            };
            (
                Rayleigh::at(ratio, 2.0 * std::f64::consts::PI * f),
                Some((ratio, f)),
            )
        }
    };
    let lim = limit::estimate(stiff.op(), &mass, damping, ctl)?;
    let dt = match p.dt {
        TimeStep::Auto { fraction } => fraction * lim.dt_limit,
        TimeStep::Given(dt) => {
            if p.integrator == Integrator::Verlet && dt > lim.dt_limit {
                return Err(Error::invalid(
                    format!("{}.dt", p.at),
                    format!(
                        "{dt} is above the explicit stability limit {:.6e} (2 / omega_max{}, omega_max at most {:.6e} by {} Lanczos steps): give dt at most the limit, \"auto\", or integrator newmark",
                        lim.dt_limit,
                        if damping.is_zero() { "" } else { ", shortened by the damping" },
                        lim.omega_max_bound,
                        lim.lanczos_steps
                    ),
                ));
            }
            dt
        }
    };
    let steps = match p.length {
        Length::Steps(s) => s,
        Length::Duration(t) => (t / dt * (1.0 - 1e-12)).ceil().max(1.0) as usize,
    };
    if steps > max_steps {
        let field = match p.length {
            Length::Steps(_) => "steps",
            Length::Duration(_) => "duration",
        };
        return Err(Error::invalid(
            format!("{}.{field}", p.at),
            format!("the run needs {steps} steps of dt = {dt:.6e}, over the limit of {max_steps} (--max-steps): shorten it or take a longer dt"),
        ));
    }
    let every = p
        .record_every
        .unwrap_or_else(|| steps.div_ceil(DEFAULT_RECORDS))
        .max(steps.div_ceil(MAX_RECORDS))
        .max(1);
    let frame_every = p.frame_every.unwrap_or(0);
    if frame_every > 0 {
        frames::check(p, steps, frame_every, net)?;
    }

    // the start
    let zeros = vec![0.0; d * net.nodes()];
    let mut release_applied = Vec::new();
    let mut u0 = vec![0.0; n];
    if !p.release.is_empty() {
        if rigid > 0 {
            return Err(Error::invalid(
                format!("{}.release", p.at),
                format!("the supports leave {rigid} rigid-body motions free, so the release loads have no static solution: hold the body"),
            ));
        }
        let mut rbc = bc.clone();
        release_applied = load_forces::apply(&p.release, net, shape, &mut rbc)?;
        let sys = LinearSystem::new(net, &rbc, opts, ctl)?;
        let u = if p.nonlinear {
            crate::solve::nonlinear::solve(
                net,
                &rbc,
                &sys,
                opts,
                &crate::solve::nonlinear::NonlinearOptions::default(),
                ctl,
            )?
            .0
        } else {
            sys.solve(net, &rbc, ctl)?.0
        };
        u0 = dofs.gather(&u);
    }
    let mut v0 = vec![0.0; n];
    for v in &p.velocity {
        let path = format!("{}.region", v.at);
        let nodes = v.region.select(net, shape, &path)?;
        if nodes.is_empty() {
            return Err(load_forces::empty(&path, &v.region));
        }
        let center = v.center.unwrap_or_else(|| {
            let m: f64 = nodes.iter().map(|&i| net.mass[i as usize]).sum();
            [0, 1, 2].map(|c| {
                nodes
                    .iter()
                    .map(|&i| net.mass[i as usize] * net.pos[i as usize][c])
                    .sum::<f64>()
                    / m
            })
        });
        let w = v.angular.unwrap_or([0.0; 3]);
        for &node in &nodes {
            let r = [0, 1, 2].map(|c| net.pos[node as usize][c] - center[c]);
            let spin = [
                w[1] * r[2] - w[2] * r[1],
                w[2] * r[0] - w[0] * r[2],
                w[0] * r[1] - w[1] * r[0],
            ];
            for c in 0..d {
                let f = dofs.free[d * node as usize + c];
                if f != NONE {
                    v0[f as usize] = v.velocity[c] + spin[c];
                }
            }
        }
    }
    let start = match (p.release.is_empty(), p.velocity.is_empty()) {
        (true, true) => "rest",
        (false, true) => "release",
        (true, false) => "velocity",
        (false, false) => "release+velocity",
    };
    let mut timed = Vec::with_capacity(p.loads.len());
    let mut full_loads = Vec::with_capacity(p.loads.len());
    let mut forces = Vec::with_capacity(p.loads.len());
    for (load, history) in &p.loads {
        let mut lbc = BoundaryConditions::new(net);
        let applied = load_forces::apply(std::slice::from_ref(load), net, shape, &mut lbc)?;
        forces.push((dofs.gather(&lbc.force), *history));
        full_loads.push((
            lbc.force,
            match history {
                History::Step => None,
                History::Pulse { duration } => Some(*duration),
            },
        ));
        timed.push(TimedLoad {
            applied: applied.into_iter().next().expect("one load"),
            duration: match history {
                History::Step => None,
                History::Pulse { duration } => Some(*duration),
            },
        });
    }

    // the probes: their nearest nodes
    let probe_nodes: Vec<usize> = p.probes.iter().map(|q| nearest(net, q)).collect();
    let mut times = Vec::new();
    let mut pu: Vec<Vec<Vec3>> = vec![Vec::new(); p.probes.len()];
    let mut pv: Vec<Vec<Vec3>> = vec![Vec::new(); p.probes.len()];
    let mut energies = Vec::new();
    let mut observe = |s: &Snapshot| {
        times.push(s.time);
        energies.push(s.energies);
        for (k, &node) in probe_nodes.iter().enumerate() {
            let (mut u, mut v) = ([0.0; 3], [0.0; 3]);
            for c in 0..d {
                let f = dofs.free[d * node + c];
                if f != NONE {
                    u[c] = s.displacement[f as usize];
                    v[c] = s.velocity[f as usize];
                }
            }
            pu[k].push(u);
            pv[k].push(v);
        }
    };
    // the LAMMPS deck's run (artifacts/lammps_deck.rs)
    let lammps_run = Box::new(crate::artifacts::lammps_deck::Run {
        dt,
        steps,
        record_every: every,
        displacement: dofs.full(&u0, &zeros),
        velocity: dofs.full(&v0, &zeros),
        fixed: bc.fixed.clone(),
        loads: full_loads,
        alpha: damping.alpha,
        beta: damping.beta,
        nonlinear: p.nonlinear,
        probes: probe_nodes.clone(),
    });
    let sys = System {
        net,
        dofs: &dofs,
        stiffness: stiff.op(),
        matrix: stiff.matrix(),
        mass: mass.clone(),
        damping,
        nonlinear: p.nonlinear,
        exact: match &stiff {
            Stiff::Free(op, Some(exact)) => Some((op, exact)),
            _ => None,
        },
        loads: forces,
    };
    // the final state, for the files, and the momenta at both ends
    let mut last = vec![0.0; n];
    let mut ends_momentum = Vec::with_capacity(2);
    let mut recorder = frames::Recorder::new(net, &dofs, frame_every, p.store_frames, ctl);
    let report = {
        let mut both = |s: &Snapshot| {
            recorder.observe(s.step, s.time, s.displacement, ctl);
            if !(s.step.is_multiple_of(every) || s.step == steps) {
                return;
            }
            observe(s);
            if s.step == 0 || s.step == steps {
                ends_momentum.push(momentum(net, &dofs, s.displacement, s.velocity));
            }
            if s.step == steps {
                last.copy_from_slice(s.displacement);
            }
        };
        dynamics::integrate(
            &sys,
            p.integrator,
            Start {
                displacement: u0,
                velocity: v0,
            },
            Schedule {
                dt,
                steps,
                every,
                frame_every,
            },
            opts,
            &mut both,
            ctl,
        )?
    };

    let energy = energy_record(&energies);
    let momentum = match ends_momentum[..] {
        [(l0, a0), (l1, a1)] => Momentum::new(l0, l1, a0, a1),
        _ => Momentum::new([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]),
    };
    let b = beam(shape, d, ends, clamp_x, material, density);
    let probes: Vec<ProbeRecord> = (0..p.probes.len())
        .map(|k| {
            let frequency = frequency_of(
                &pu[k],
                every as f64 * dt,
                b.as_ref(),
                &network_modes,
                p.integrator,
                dt,
            );
            ProbeRecord {
                point: p.probes[k],
                node: probe_nodes[k],
                position: net.pos[probe_nodes[k]],
                displacement: std::mem::take(&mut pu[k]),
                velocity: std::mem::take(&mut pv[k]),
                frequency,
            }
        })
        .collect();
    let (bar_c, p_c, s_c) =
        waves::speeds(d, material.youngs_modulus, material.poisson_ratio, density);
    let wave = wave_speed(p, shape, &times, &probes, (bar_c, p_c, s_c));
    let spacing = match net.lattice {
        Lattice::Cubic { a, .. } | Lattice::Triangular { a } => a,
        _ => net.springs.rest.iter().sum::<f64>() / net.springs.len().max(1) as f64,
    };
    let nodes_per_wavelength = wave.as_ref().map(|w| w.pulse_length / spacing);
    let dispersion = Dispersion {
        cutoff_frequency: lim.omega_max / (2.0 * std::f64::consts::PI),
        spacing,
        nodes_per_wavelength,
        phase_speed_ratio: nodes_per_wavelength.map(waves::chain_phase_ratio),
        note: "a lattice carries waves only below its cutoff, and slower as they shorten: the chain's omega = 2 sqrt(k/m) |sin(q a / 2)| gives a phase speed sin(pi/N) / (pi/N) of the long-wave speed at N nodes per wavelength (3D lattices alike along their axes); keep a wave's N above about 10 for 2% (the pulse's N is its length at the bar speed over the spacing; for random networks the spacing is the mean spring length)".into(),
    };
    let (theory, validity) = validity_of(b.as_ref(), wave.as_ref());
    let cutoff = lim.omega_max / (2.0 * std::f64::consts::PI);
    let frames_report = (frame_every > 0).then(|| recorder.report());
    let fields = Fields {
        displacement: dofs.full(&last, &zeros),
        fixed: bc.fixed.clone(),
        frames: std::mem::take(&mut recorder.stored),
        lammps_run: Some(lammps_run),
        ..Default::default()
    };
    Ok((
        DynamicResult {
            integrator: p.integrator,
            nonlinear: p.nonlinear,
            dt,
            dt_fraction: dt / lim.dt_limit,
            limit: lim,
            steps,
            duration: steps as f64 * dt,
            record_every: every,
            damping: DampingReport {
                alpha: damping.alpha,
                beta: damping.beta,
                ratio: damping_report.map(|r| r.0),
                at_frequency: damping_report.map(|r| r.1),
            },
            start: start.into(),
            held_nodes,
            held_dofs: bc.fixed.iter().filter(|&&f| f).count(),
            rigid_motions: rigid_motions.iter().map(|&s| Cow::Borrowed(s)).collect(),
            release: release_applied,
            loads: timed,
            times,
            probes,
            energy,
            momentum,
            wave,
            dispersion,
            frames: frames_report,
            soft_modes: network_modes.iter().filter(|&&f| f < 1e-6 * cutoff).count(),
            network_modes,
            youngs_modulus: material.youngs_modulus,
            poisson_ratio: material.poisson_ratio,
            density,
            theory,
            validity,
            report,
        },
        fields,
    ))
}

/// The network's lowest `COMPARE_MODES` elastic frequencies (1/t0).
#[allow(clippy::too_many_arguments)]
fn lowest_modes(
    net: &Network,
    bc: &BoundaryConditions,
    dofs: &DofMap,
    mass: &[f64],
    rigid: usize,
    n: usize,
    opts: &SolverOptions,
    ctl: &Control,
) -> Result<Vec<f64>> {
    let count = (COMPARE_MODES + rigid).min(n);
    if count <= rigid {
        return Ok(Vec::new());
    }
    let (_, k) = crate::solve::assemble_linear(net, bc)?;
    let problem = Problem {
        network: Some((net, dofs)),
        stiffness: &k.matrix,
        mass: mass.to_vec(),
        count,
        rigid,
    };
    let pairs = eigen::lowest(
        &problem,
        EigenMethod::Auto,
        opts.tolerance,
        opts.max_iterations,
        ctl,
    )?;
    Ok(pairs.values[rigid..]
        .iter()
        .map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .collect())
}

/// The node nearest a point.
fn nearest(net: &Network, q: &Vec3) -> usize {
    (0..net.nodes())
        .min_by(|&a, &b| dist2(&net.pos[a], q).total_cmp(&dist2(&net.pos[b], q)))
        .unwrap_or(0)
}

fn dist2(a: &Vec3, b: &Vec3) -> f64 {
    (0..3).map(|c| (a[c] - b[c]).powi(2)).sum()
}
