//! Scene `drying` (physics.md 4.4): a block bonded to a rigid base at its bottom
//! face dries from its top face and cracks.
//!
//! Drying is an eigenstrain: a spring whose midpoint lies a depth d below the
//! top face has its rest length shortened by eps*(d, t) L0 with
//! eps*(d, t) = shrinkage t exp(-d / depth), t = step / steps the drying time.
//! The eigenstrain grows linearly within each step, and springs break when
//! their strain passes their threshold (`threshold` (1 + spread u), u uniform
//! in [-1, 1], seeded), quasi-statically and at exactly their threshold
//! (`solve/fracture/`). The bottom layer of nodes (`base_depth`) is fixed.
//!
//! Theory, for the error every result carries: far from the rim of a wide
//! block the layer is laterally constrained (a film on a substrate), so a
//! horizontal spring at depth d is strained by exactly eps*(d, t) and the
//! first crack is due when the weakest central top spring reaches its
//! threshold. `film` compares the intact network's central top springs with
//! this, and `onset` the first break.
//!
//! `measures.rs` turns the broken springs of the top layer into crack length
//! per area, fragments and orientation statistics; the artifacts are the top
//! view as SVG (`artifacts/cracks.rs`), the broken springs as CSV, the per-step
//! log as the profile CSV and the cracked network as VTK.

pub mod measures;

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::artifacts::cracks::{self, Outline, TopView};
use crate::artifacts::Fields;
use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::Network;
use crate::scenes::common::{connection_range, end_layer, extent, rel};
use crate::scenes::validity::{Validity, FILM_RADIUS_HEIGHTS};
use crate::solve::bc::BoundaryConditions;
use crate::solve::fracture::{
    self, Break, Fracture, FractureOptions, FractureReport, Load, StepReport,
};
use crate::solve::SolverOptions;
use measures::TopLayer;

/// The scene's parameters, resolved at admission (`scenes[i]` of a job).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DryingParams {
    /// Final eigenstrain (rest-length shrink) at the top face.
    pub shrinkage: f64,
    /// Decay length of the shrinkage below the top face (a0); None: a
    /// quarter of the network's height.
    pub depth: Option<f64>,
    pub steps: usize,
    /// Breaking strain, and the relative spread of the thresholds with its
    /// seed.
    pub threshold: f64,
    pub threshold_spread: f64,
    pub seed: u64,
    /// Springs broken at once in an avalanche.
    pub batch: usize,
    pub max_breaks: usize,
    /// Thickness of the bonded base layer (a0); None: one node layer.
    pub base_depth: Option<f64>,
    pub refactor: Refactor,
    pub path: BreakPath,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Refactor {
    #[default]
    Update,
    Rebuild,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum BreakPath {
    #[default]
    Auto,
    Exact,
    Fast,
}

/// Nodes above which `path: auto` takes the fast path.
pub const FAST_NODES: usize = 5000;

/// The laterally constrained film check on the intact network at t = 1.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FilmCheck {
    /// Horizontal top-layer springs in the central region compared.
    pub springs: usize,
    /// Their mean strain under the full drying eigenstrain, intact network.
    pub measured_strain: f64,
    /// The film theory's mean eps*(d, 1) over the same springs.
    pub theory_strain: f64,
}

/// When the first spring broke, against the film theory.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Onset {
    /// Drying time t in [0, 1] of the first break (None: nothing broke).
    pub measured_time: Option<f64>,
    /// The time the weakest central top spring reaches its threshold in the
    /// film theory (may exceed 1: no crack expected).
    pub film_time: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DryingErrors {
    /// measured / theory - 1 of the film check.
    pub central_strain_vs_film: f64,
    /// (measured - film) / film onset time, None when nothing broke.
    pub onset_vs_film: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DryingResult {
    pub shrinkage: f64,
    pub depth: f64,
    pub steps: usize,
    pub threshold: f64,
    pub threshold_spread: f64,
    pub seed: u64,
    pub batch: usize,
    pub base_depth: f64,
    pub base_nodes: usize,
    /// Springs broken (cracks, not the springs detached with loose pieces).
    pub broken_springs: usize,
    /// Of those, broken in avalanches (over threshold after another break).
    pub avalanche_breaks: usize,
    /// Crack measures on the top layer.
    pub top: TopLayer,
    pub film: FilmCheck,
    pub onset: Onset,
    pub error: DryingErrors,
    /// When the film theory of `error` holds, and whether this block meets it.
    pub validity: Vec<Validity>,
    /// One entry per drying step. Every broken spring, in breaking order, is
    /// in the `broken.csv` artifact only: the list grows with the network.
    pub log: Vec<StepReport>,
    pub solver: FractureReport,
    /// Scene seconds per broken spring.
    pub seconds_per_break: Option<f64>,
    /// Set when breaking stopped early (the `max_breaks` bound).
    pub stopped: Option<String>,
}

/// Top area and outline of the shapes a block can dry in.
fn top_face(shape: &Shape) -> Result<(f64, Outline)> {
    match *shape {
        Shape::Cylinder { radius, .. } => Ok((
            std::f64::consts::PI * radius * radius,
            Outline::Circle { radius },
        )),
        Shape::Box { size } => Ok((
            size[0] * size[1],
            Outline::Rect {
                min: [0.0, 0.0],
                max: [size[0], size[1]],
            },
        )),
        _ => Err(Error::invalid(
            "shape.kind",
            "drying needs a flat top face: a cylinder or a box",
        )),
    }
}

/// Is a point in the central region (the middle third across the top face)?
fn central(shape: &Shape, p: &[f64; 3]) -> bool {
    match *shape {
        Shape::Cylinder { radius, .. } => p[0].hypot(p[1]) <= radius / 3.0,
        Shape::Box { size } => (0..2).all(|c| (p[c] - 0.5 * size[c]).abs() <= size[c] / 6.0),
        _ => false,
    }
}

/// The refusal of a base layer that holds every node (or none): at
/// admission when it is as thick as the object, else when the network shows
/// it.
pub fn base_refused(base_depth: f64) -> Error {
    Error::invalid(
        "base_depth",
        format!("the base layer {base_depth} must hold some but not all nodes"),
    )
}

/// The film theory's conditions: far from the rim of a wide block (the
/// top face's half-width, a cylinder's radius, over the block's height), a
/// network whose springs follow the continuum strain (a lattice).
fn film_validity(shape: &Shape, lattice: bool) -> Vec<Validity> {
    let (lo, hi) = shape.bounds();
    let half = match *shape {
        Shape::Cylinder { radius, .. } => radius,
        _ => 0.5 * (hi[0] - lo[0]).min(hi[1] - lo[1]),
    };
    let both = ["central_strain_vs_film", "onset_vs_film"];
    vec![
        Validity::bounded(
            &both,
            format!(
                "laterally constrained film: far from the rim, which relaxes over about the \
                 block's height, so the top's radius (a box's half-width) needs \
                 {FILM_RADIUS_HEIGHTS} heights or more"
            ),
            "radius / height",
            half / (hi[2] - lo[2]),
            Some(FILM_RADIUS_HEIGHTS),
            None,
        ),
        Validity::of_kind(
            &both,
            "a spring's film strain is the continuum's along it: exact for a lattice, whose \
             central top springs are held by symmetry; a random network's springs relax \
             non-affinely (15-17% below it, docs/accuracy.md)",
            "network",
            lattice,
        ),
    ]
}

/// Run the drying scene. The top view (SVG) and the list of breaks (CSV) are
/// rendered only when `files` asks for them (the job's summary artifacts).
pub fn run(
    net: &Network,
    shape: &Shape,
    spec: &DryingParams,
    opts: &SolverOptions,
    files: bool,
    ctl: &Control,
) -> Result<(DryingResult, Fields)> {
    let t_scene = Instant::now();
    let (area, outline) = top_face(shape)?;
    let (zlo, ztop) = extent(net, 2);
    let depth = spec.depth.unwrap_or(0.25 * (ztop - zlo));
    let base_depth = spec.base_depth.unwrap_or_else(|| end_layer(net));
    let mut bc = BoundaryConditions::new(net);
    let mut base_nodes = 0;
    for v in 0..net.nodes() {
        if net.pos[v][2] <= zlo + base_depth {
            bc.fix(v as u32);
            base_nodes += 1;
        }
    }
    if base_nodes == 0 || base_nodes == net.nodes() {
        return Err(base_refused(base_depth));
    }
    // the eigenstrain of the whole drying (t = 1) and one step of it
    let sp = &net.springs;
    let mut full = Load::zero(net);
    let mut film_eps = vec![0.0; sp.len()];
    for s in 0..sp.len() {
        let (a, b) = (net.pos[sp.i[s] as usize], net.pos[sp.j[s] as usize]);
        let zmid = 0.5 * (a[2] + b[2]);
        let len = crate::geometry::norm(&crate::geometry::sub(&b, &a));
        film_eps[s] = spec.shrinkage * (-(ztop - zmid).max(0.0) / depth).exp();
        full.shortening[s] = film_eps[s] * len;
    }
    let mut step_load = full.clone();
    step_load
        .shortening
        .iter_mut()
        .for_each(|x| *x /= spec.steps as f64);
    let thresholds =
        fracture::thresholds(sp.len(), spec.threshold, spec.threshold_spread, spec.seed);
    let mut f = Fracture::new(
        net,
        &bc,
        thresholds.clone(),
        opts,
        FractureOptions {
            batch: spec.batch,
            max_breaks: spec.max_breaks,
            rebuild_always: spec.refactor == Refactor::Rebuild,
            steps: spec.steps,
            fast: match spec.path {
                BreakPath::Auto => net.nodes() > FAST_NODES,
                BreakPath::Exact => false,
                BreakPath::Fast => true,
            },
        },
        ctl,
    )?;
    // the film check on the intact network
    let layer_thickness = match net.lattice {
        crate::network::Lattice::Random { .. } => connection_range(net),
        _ => end_layer(net),
    };
    let e_full = f.response_strains(&full, ctl)?;
    let central_springs: Vec<usize> = (0..sp.len())
        .filter(|&s| {
            let (a, b) = (net.pos[sp.i[s] as usize], net.pos[sp.j[s] as usize]);
            let mid = [
                0.5 * (a[0] + b[0]),
                0.5 * (a[1] + b[1]),
                0.5 * (a[2] + b[2]),
            ];
            let len = crate::geometry::norm(&crate::geometry::sub(&b, &a));
            a[2].min(b[2]) >= ztop - layer_thickness
                && ((b[2] - a[2]) / len).abs() < 0.2
                && central(shape, &mid)
                && f.intact[s]
        })
        .collect();
    let mean = |v: &dyn Fn(usize) -> f64| {
        central_springs.iter().map(|&s| v(s)).sum::<f64>() / central_springs.len().max(1) as f64
    };
    let film = FilmCheck {
        springs: central_springs.len(),
        measured_strain: mean(&|s| e_full[s]),
        theory_strain: mean(&|s| film_eps[s]),
    };
    let film_time = central_springs
        .iter()
        .map(|&s| thresholds[s] / film_eps[s])
        .fold(f64::INFINITY, f64::min);

    let stage = "scene:drying";
    let mut log = Vec::with_capacity(spec.steps);
    for step in 1..=spec.steps {
        ctl.check()?;
        let r = f.step(step, &step_load, ctl)?;
        // the drying time reached: the step's end, or the last break's load
        // when `max_breaks` stopped it
        let time = match (&f.stopped, f.breaks.last()) {
            (Some(_), Some(b)) => b.time(spec.steps),
            _ => step as f64 / spec.steps as f64,
        };
        ctl.milestone(Progress {
            stage,
            fraction: step as f64 / spec.steps as f64,
            iteration: None,
            residual: None,
            detail: &[
                ("step", step as f64),
                ("time", time),
                ("broken", r.broken as f64),
                ("relaxations", r.relaxations as f64),
                ("solver_seconds", r.solver_seconds),
            ],
        });
        log.push(r);
        if f.stopped.is_some() {
            break;
        }
    }

    let broken_mask: Vec<bool> = (0..sp.len())
        .map(|s| !f.intact[s] && !f.detached[s])
        .collect();
    let (top, layer) = measures::top_layer(
        net,
        layer_thickness,
        area,
        &broken_mask,
        &f.intact,
        connection_range(net),
    );
    let u = f.displacement();
    let onset_time = f.breaks.first().map(|b| b.time(spec.steps));
    let files = if files {
        let view = top_view(net, &f, &layer, &broken_mask, &u, outline, &top);
        vec![
            ("top.svg".into(), cracks::svg(&view)),
            ("broken.csv".into(), breaks_csv(&f.breaks, spec.steps)),
        ]
    } else {
        Vec::new()
    };
    let fields = Fields {
        displacement: u,
        fixed: bc.fixed.clone(),
        profile: Some((
            vec![
                "step",
                "broken",
                "relaxations",
                "iterations",
                "solver_seconds",
            ],
            log.iter()
                .map(|r| {
                    vec![
                        r.step as f64,
                        r.broken as f64,
                        r.relaxations as f64,
                        r.iterations as f64,
                        r.solver_seconds,
                    ]
                })
                .collect(),
        )),
        removed: (0..sp.len()).map(|s| !f.intact[s]).collect(),
        files,
        node_stress: Vec::new(),
        modes: Vec::new(),
        broken_step: {
            let mut step = vec![0u32; sp.len()];
            for b in &f.breaks {
                step[b.spring as usize] = b.step as u32;
            }
            step
        },
        ..Default::default()
    };
    let broken_springs = f.breaks.len();
    let seconds = t_scene.elapsed().as_secs_f64();
    Ok((
        DryingResult {
            shrinkage: spec.shrinkage,
            depth,
            steps: spec.steps,
            threshold: spec.threshold,
            threshold_spread: spec.threshold_spread,
            seed: spec.seed,
            batch: spec.batch,
            base_depth,
            base_nodes,
            broken_springs,
            avalanche_breaks: f.breaks.iter().filter(|b| b.avalanche).count(),
            error: DryingErrors {
                central_strain_vs_film: rel(film.measured_strain, film.theory_strain),
                onset_vs_film: onset_time.map(|t| rel(t, film_time)),
            },
            validity: film_validity(
                shape,
                !matches!(net.lattice, crate::network::Lattice::Random { .. }),
            ),
            top,
            film,
            onset: Onset {
                measured_time: onset_time,
                film_time,
            },
            log,
            solver: f.report.clone(),
            seconds_per_break: (broken_springs > 0).then(|| seconds / broken_springs as f64),
            stopped: f.stopped.clone(),
        },
        fields,
    ))
}

/// The top layer as drawn: its nodes where they moved, coloured by fragment,
/// and its broken springs.
fn top_view(
    net: &Network,
    f: &Fracture,
    layer: &measures::Layer,
    broken_mask: &[bool],
    u: &[f64],
    outline: Outline,
    top: &TopLayer,
) -> TopView {
    let sp = &net.springs;
    let title = format!(
        "{} broken, {} fragments, crack length/area {:.3}, anisotropy {:.2}",
        top.broken, top.fragments, top.crack_length_per_area, top.anisotropy_index
    );
    TopView {
        title,
        outline,
        nodes: (0..net.nodes())
            .filter(|&v| layer.in_layer[v] && !f.dropped[v])
            .map(|v| {
                (
                    [net.pos[v][0] + u[3 * v], net.pos[v][1] + u[3 * v + 1]],
                    layer.fragment[v],
                )
            })
            .collect(),
        cracks: (0..sp.len())
            .filter(|&s| {
                broken_mask[s]
                    && layer.in_layer[sp.i[s] as usize]
                    && layer.in_layer[sp.j[s] as usize]
            })
            .map(|s| {
                let (a, b) = (net.pos[sp.i[s] as usize], net.pos[sp.j[s] as usize]);
                ([a[0], a[1]], [b[0], b[1]])
            })
            .collect(),
        dot: 0.18 * connection_range(net),
    }
}

/// Every break in order, as CSV (`load` in steps, `time` = load / steps).
fn breaks_csv(breaks: &[Break], steps: usize) -> String {
    let mut csv = String::from("spring,i,j,step,load,time,strain,threshold,avalanche\n");
    for b in breaks {
        csv.push_str(&format!(
            "{},{},{},{},{:e},{:e},{:e},{:e},{}\n",
            b.spring,
            b.i,
            b.j,
            b.step,
            b.load,
            b.time(steps),
            b.strain,
            b.threshold,
            b.avalanche as u8
        ));
    }
    csv
}
