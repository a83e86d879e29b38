//! Admission: the one function that turns a request body into an admitted plan,
//! parsed, validated, resolved into the library's own types (defaults
//! applied) and estimated against the limits. The service's POST, its
//! recovery, and `msm run` all go through [`admit`]; the runner takes the plan
//! and never validates or checks a limit again.

use serde::{Deserialize, Serialize};

use crate::artifacts::format::JSON_MAX_NODES;
use crate::artifacts::Format;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::job::estimate::{self, Estimate};
use crate::job::limits::{Limits, Needs};
use crate::job::sources::Sources;
use crate::job::spec::*;
use crate::network::cubic::CubicParams;
use crate::network::given::GivenPlan;
use crate::network::random::{Count, RandomParams};
use crate::network::triangular::TriangularParams;
use crate::scenes::cantilever::CantileverParams;
use crate::scenes::drying::DryingParams;
use crate::scenes::dynamic::DynamicParams;
use crate::scenes::homogenize::Cell;
use crate::scenes::load::LoadParams;
use crate::scenes::modes::ModesParams;
use crate::scenes::point_force::PointForceParams;
use crate::scenes::uniaxial::UniaxialParams;
use crate::solve::SolverOptions;
use crate::theory::target::Target;

/// A job that passed admission: valid, resolved into the library's types, and
/// within the limits by its estimate. It holds everything the run needs and
/// nothing of the job's text (clients are echoed the text the service
/// stores). Its stored form ([`Plan::to_stored`]) is what the service keeps
/// with the job, so that the plan admitted at POST is what runs, on any
/// instance and after any restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The job's `name`, echoed in its result.
    pub name: Option<String>,
    /// The object the network fills.
    pub shape: Shape,
    /// The generator and its parameters.
    pub network: NetworkPlan,
    /// What calibration aims at.
    pub target: Target,
    /// How k is chosen for a target E (`material.calibration`).
    pub calibration: Calibration,
    /// Mass density of the nodes.
    pub density: f64,
    /// The scenes, in order, with what they need resolved.
    pub scenes: Vec<ScenePlan>,
    pub solver: SolverOptions,
    /// The files each scene writes (empty for the scenes that do not solve).
    pub artifacts: Vec<SceneArtifacts>,
    /// The periodic cells of a random network's homogenized calibration
    /// (empty otherwise).
    pub calibration_cells: Vec<Cell>,
    /// `network.surface: "corrected"`.
    pub surface: bool,
    /// The seeds of an ensemble (`network.seeds`); empty for one network.
    pub seeds: Vec<u64>,
    /// What an accuracy target chose (`accuracy` with `"auto"`).
    pub accuracy: Option<crate::job::accuracy::AccuracyReport>,
    /// What admission estimated; the figures the limits were checked against.
    pub estimate: Estimate,
    /// The smallest limits this plan needs (its work and its estimate): an
    /// instance runs it only when they fit its own.
    pub needs: Needs,
}

/// The artifact formats of one scene and the field that asked for them.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SceneArtifacts {
    pub formats: Vec<Format>,
    /// `scenes[2].artifacts`, `artifacts`, or empty for the default.
    pub field: String,
    /// Asked for as `"all"`: formats that do not suit the network (JSON for a
    /// big one) are left out instead of refused.
    pub all: bool,
}

/// Which generator builds the network, with its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NetworkPlan {
    Cubic(CubicParams),
    Random {
        params: RandomParams,
        /// Remove floppy nodes before calibration.
        prune_floppy: bool,
        /// Masses from the nodes' Voronoi cells (else rho V / N each).
        #[serde(default)]
        voronoi_masses: bool,
    },
    /// `angular` is the paper's beta (a placeholder 1 for `"auto"`, which
    /// calibration replaces).
    Triangular(TriangularParams),
    /// The user's own network (`job/given.rs`).
    Given(Box<GivenPlan>),
}

/// One scene, resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "params", rename_all = "snake_case")]
pub enum ScenePlan {
    Moduli,
    Uniaxial(UniaxialParams),
    Cantilever(CantileverParams),
    PointForce(PointForceParams),
    Drying(DryingParams),
    /// The periodic cell to homogenise.
    Homogenize(Cell),
    Load(LoadParams),
    Modes(ModesParams),
    Dynamic(Box<DynamicParams>),
}

impl ScenePlan {
    pub fn kind(&self) -> &'static str {
        match self {
            ScenePlan::Moduli => "moduli",
            ScenePlan::Uniaxial(_) => "uniaxial",
            ScenePlan::Cantilever(_) => "cantilever",
            ScenePlan::PointForce(_) => "point_force",
            ScenePlan::Drying(_) => "drying",
            ScenePlan::Homogenize(_) => "homogenize",
            ScenePlan::Load(_) => "load",
            ScenePlan::Modes(_) => "modes",
            ScenePlan::Dynamic(_) => "dynamic",
        }
    }

    /// Does the scene solve an equilibrium of the job's network?
    pub fn solves(&self) -> bool {
        !matches!(self, ScenePlan::Moduli | ScenePlan::Homogenize(_))
    }
}

/// Admission's figures, as reported to clients.
#[derive(Debug, Clone, Serialize)]
pub struct EstimateView {
    pub nodes: f64,
    pub springs: f64,
    pub memory_bytes: f64,
    pub artifact_bytes: f64,
}

impl Plan {
    pub fn estimate_view(&self) -> EstimateView {
        EstimateView {
            nodes: self.estimate.nodes,
            springs: self.estimate.springs,
            memory_bytes: self.estimate.memory_bytes,
            artifact_bytes: self.estimate.artifact_bytes,
        }
    }
}

/// Parse, validate, resolve and estimate a job. Every refusal names its field.
pub fn admit(text: &str, limits: &Limits) -> Result<Plan> {
    admit_with(text, limits, None)
}

/// [`admit`], with every scene's artifacts replaced by `artifacts` (`msm run
/// --artifacts`).
pub fn admit_with(text: &str, limits: &Limits, artifacts: Option<&Artifacts>) -> Result<Plan> {
    admit_in(text, limits, artifacts, &Sources::none())
}

/// [`admit_with`], with the files the job names found through `sources`
/// (the service's inputs, or the job file's directory in `msm run`).
pub fn admit_in(
    text: &str,
    limits: &Limits,
    artifacts: Option<&Artifacts>,
    sources: &Sources,
) -> Result<Plan> {
    let job = crate::job::parse::parse(text)?;
    let (shape, given) = match (&job.network, &job.shape) {
        (NetworkSpec::Given(g), _) => {
            let (shape, given) = crate::job::given::admit(g, &job, sources, limits)?;
            (shape, Some(given))
        }
        (_, Some(s)) => (shape_of(s, sources, limits)?, None),
        (_, None) => {
            return Err(Error::invalid(
                "shape",
                "missing: the object the network fills (only a given network may leave it out)",
            ))
        }
    };
    crate::job::validate::validate(&job, &shape)?;
    limits.check_work(&job)?;
    if let Some(given) = given {
        let plan = resolve(&job, shape.clone(), artifacts, Some(given))?;
        return estimated(plan, &job, limits);
    }
    if job.accuracy.is_none() {
        return admit_resolved(job, &shape, limits, artifacts);
    }
    // the coarsest network that meets the target and the limits; the plan
    // echoes the job as written ("auto")
    let choice = crate::job::accuracy::choose(&job, &shape, &|candidate| {
        // a candidate has numbers where the job has "auto": validated as such
        // (a random one's density against jamming)
        crate::job::validate::validate(candidate, &shape)?;
        admit_resolved(candidate.clone(), &shape, limits, artifacts).map(|_| ())
    })?;
    let mut plan = admit_resolved(choice.job, &shape, limits, artifacts)?;
    if let Some(finest) = choice.finest {
        // a refining load scene may reach the finest network the limits
        // took: its estimate is the job's (what it may need)
        let finest = admit_resolved(finest, &shape, limits, artifacts)?;
        plan.estimate = finest.estimate;
        plan.needs = finest.needs;
    }
    plan.accuracy = Some(choice.report);
    Ok(plan)
}

/// Admission of a job whose resolutions are all given: resolve, estimate,
/// check against the limits.
fn admit_resolved(
    job: Job,
    shape: &Shape,
    limits: &Limits,
    artifacts: Option<&Artifacts>,
) -> Result<Plan> {
    let plan = resolve(&job, shape.clone(), artifacts, None)?;
    estimated(plan, &job, limits)
}

/// A resolved plan's estimate, checked against the limits.
fn estimated(mut plan: Plan, job: &Job, limits: &Limits) -> Result<Plan> {
    for s in &mut plan.scenes {
        if let ScenePlan::Dynamic(d) = s {
            d.max_steps = usize::try_from(limits.max_steps).unwrap_or(usize::MAX);
            d.max_frame_bytes = limits.max_frame_bytes as f64;
        }
    }
    plan.estimate = estimate::estimate(&plan, limits.max_nodes)?;
    check_frames(&plan, limits)?;
    if matches!(plan.shape, Shape::Mesh(_)) && plan.estimate.network.nodes < 1.0 {
        return Err(Error::invalid(
            "network",
            "no node of the network falls inside the mesh: use a finer network (a smaller spacing, or more nodes)",
        ));
    }
    settle_json(&mut plan)?;
    keep_view(&mut plan);
    let (bytes, field) = estimate::artifact_bytes(&plan);
    plan.estimate.artifact_bytes = bytes;
    plan.estimate.artifact_field = field;
    limits.check(&plan.estimate)?;
    for scene in &plan.scenes {
        if let ScenePlan::Modes(m) = scene {
            crate::job::spec::check_modes_count(m, plan.shape.dim(), &plan.estimate.network)?;
        }
    }
    plan.needs = Needs::of(job, &plan.estimate);
    Ok(plan)
}

/// A dynamic scene's frames: stored ones need a format that holds them, and
/// live ones of a run of known steps fit the stream's byte budget (the run
/// checks the rest, `scenes::dynamic::frames::check`).
fn check_frames(plan: &Plan, limits: &Limits) -> Result<()> {
    use crate::scenes::dynamic::frames::{count, live_bytes};
    for (i, (s, a)) in plan.scenes.iter().zip(&plan.artifacts).enumerate() {
        let ScenePlan::Dynamic(d) = s else { continue };
        let Some(every) = d.frame_every else { continue };
        if d.store_frames
            && !a
                .formats
                .iter()
                .any(|f| matches!(f, Format::Vtu | Format::Npz))
        {
            return Err(Error::invalid(
                format!("scenes[{i}].store_frames"),
                "stored frames are written as vtu (a VTU per frame and a .pvd) or npz (one time series): add one of them to the scene's artifacts",
            ));
        }
        if let crate::scenes::dynamic::Length::Steps(steps) = d.length {
            let nodes = plan.estimate.network.nodes.max(1.0) as usize;
            let per = live_bytes(nodes, plan.shape.dim());
            let bytes = count(steps, every) as f64 * per;
            if bytes > limits.max_frame_bytes as f64 {
                return Err(Error::TooBig {
                    field: format!("scenes[{i}].frame_every"),
                    message: format!(
                        "the frames would take {bytes:.4e} bytes of an event stream ({} of about {per:.0}), over the limit of {} (--max-frame-mib): take frame_every at least {}",
                        count(steps, every),
                        limits.max_frame_bytes,
                        (bytes / limits.max_frame_bytes as f64 * every as f64).ceil() as usize
                    ),
                    estimate: bytes,
                    limit: limits.max_frame_bytes as f64,
                });
            }
        }
    }
    Ok(())
}

/// The JSON artifact is for networks up to [`JSON_MAX_NODES`] nodes: asked
/// for by name on a bigger one it is refused, pointing at `npz`; within
/// `"all"` it is left out.
fn settle_json(plan: &mut Plan) -> Result<()> {
    let nodes = plan.estimate.network.nodes;
    if nodes <= JSON_MAX_NODES {
        return Ok(());
    }
    for a in &mut plan.artifacts {
        if !a.formats.contains(&Format::Json) {
            continue;
        }
        if !a.all {
            return Err(Error::invalid(
                a.field.clone(),
                format!(
                    "the json artifact is for networks up to {JSON_MAX_NODES} nodes, and this one has about {nodes}: ask for npz (the same arrays, for numpy.load)"
                ),
            ));
        }
        a.formats.retain(|f| *f != Format::Json);
    }
    Ok(())
}

/// A scene that asked for no artifacts keeps its 3D view too (`"view"`, for
/// the dashboard) when the network is within the view's budget of springs
/// ([`crate::artifacts::view::MAX_SPRINGS`]): a small job shows itself
/// without being asked. A bigger one keeps it when asked (its surface layer).
fn keep_view(plan: &mut Plan) {
    if plan.estimate.network.springs > crate::artifacts::view::MAX_SPRINGS as f64 {
        return;
    }
    for a in &mut plan.artifacts {
        if a.field.is_empty() && a.formats == Format::DEFAULT {
            a.formats.push(Format::View);
        }
    }
}

/// Each scene's artifact formats: the override, else the scene's own, else the
/// job's, else the default; none for the scenes that do not solve.
fn scene_artifacts(job: &Job, over: Option<&Artifacts>) -> Vec<SceneArtifacts> {
    job.scenes
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let own = match s {
                SceneSpec::Uniaxial(u) => &u.artifacts,
                SceneSpec::Cantilever(c) => &c.artifacts,
                SceneSpec::PointForce(p) => &p.artifacts,
                SceneSpec::Drying(d) => &d.artifacts,
                SceneSpec::Load(l) => &l.artifacts,
                SceneSpec::Modes(m) => &m.artifacts,
                SceneSpec::Dynamic(d) => &d.artifacts,
                SceneSpec::Moduli(_) | SceneSpec::Homogenize(_) => {
                    return SceneArtifacts::default()
                }
            };
            let (asked, field) = match (over, own, &job.artifacts) {
                (Some(a), _, _) => (Some(a), "artifacts".to_string()),
                (None, Some(a), _) => (Some(a), format!("scenes[{i}].artifacts")),
                (None, None, Some(a)) => (Some(a), "artifacts".to_string()),
                (None, None, None) => (None, String::new()),
            };
            SceneArtifacts {
                formats: asked.map_or(Format::DEFAULT.to_vec(), Artifacts::formats),
                field,
                all: matches!(asked, Some(Artifacts::All(_))),
            }
        })
        .collect()
}

/// The library's types for a validated job, defaults applied.
fn resolve(
    job: &Job,
    shape: Shape,
    artifacts: Option<&Artifacts>,
    given: Option<GivenPlan>,
) -> Result<Plan> {
    let density = job.material.density.unwrap_or(1.0);
    let network = match &job.network {
        NetworkSpec::Cubic(c) => NetworkPlan::Cubic(CubicParams {
            spacing: c.spacing.value().ok_or_else(auto_without_accuracy)?,
            s14: c.connectivity == Connectivity::S14,
            corner: c.placement == Placement::Corner,
            density,
        }),
        NetworkSpec::Random(r) => NetworkPlan::Random {
            params: random_params(r, density),
            prune_floppy: r.prune_floppy,
            voronoi_masses: r.masses == crate::job::spec::RandomMasses::Voronoi,
        },
        NetworkSpec::Triangular(t) => NetworkPlan::Triangular(TriangularParams {
            spacing: t.spacing,
            angular: match t.angular {
                Some(Angular::Beta(b)) => b,
                // a placeholder strength; calibration sets the real one
                Some(Angular::Mode(AngularMode::Auto)) => 1.0,
                None => 0.0,
            },
            density,
        }),
        // read and checked by admission (job/given.rs)
        NetworkSpec::Given(_) => NetworkPlan::Given(Box::new(given.ok_or_else(|| {
            Error::failed(
                "admission",
                "a given network is admitted through job::given",
            )
        })?)),
    };
    let target = Target {
        youngs_modulus: job.material.youngs_modulus,
        spring_constant: job.material.spring_constant,
        poisson_ratio: job.material.poisson_ratio,
        auto_angular: matches!(
            &job.network,
            NetworkSpec::Triangular(TriangularSpec {
                angular: Some(Angular::Mode(AngularMode::Auto)),
                ..
            })
        ),
    };
    let scenes = job
        .scenes
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let at = format!("scenes[{i}]");
            Ok(match s {
                SceneSpec::Moduli(_) => ScenePlan::Moduli,
                SceneSpec::Uniaxial(u) => ScenePlan::Uniaxial(u.params(&at)?),
                SceneSpec::Cantilever(c) => ScenePlan::Cantilever(c.params(&at)?),
                SceneSpec::PointForce(p) => ScenePlan::PointForce(p.params()),
                SceneSpec::Drying(d) => ScenePlan::Drying(d.params()),
                SceneSpec::Load(l) => ScenePlan::Load(l.params(&at)?),
                SceneSpec::Modes(m) => ScenePlan::Modes(m.params(&at)?),
                SceneSpec::Dynamic(d) => ScenePlan::Dynamic(Box::new(d.params(&at)?)),
                SceneSpec::Homogenize(h) => ScenePlan::Homogenize(cell_of(&network, &shape, h, i)?),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let calibration_cells = match (&network, job.material.calibration) {
        (NetworkPlan::Random { params, .. }, Calibration::Homogenized) => {
            calibration_cells(params, &shape)
        }
        _ => Vec::new(),
    };
    let surface = match &job.network {
        NetworkSpec::Cubic(c) => c.surface == Surface::Corrected,
        NetworkSpec::Random(r) => r.surface == Surface::Corrected,
        NetworkSpec::Triangular(_) | NetworkSpec::Given(_) => false,
    };
    let seeds = match &job.network {
        NetworkSpec::Random(r) => r.seeds.clone().unwrap_or_default(),
        _ => Vec::new(),
    };
    Ok(Plan {
        name: job.name.clone(),
        calibration: job.material.calibration,
        accuracy: None,
        seeds,
        surface,
        calibration_cells,
        artifacts: scene_artifacts(job, artifacts),
        solver: job.solver,
        shape,
        network,
        target,
        density,
        scenes,
        estimate: Estimate::default(),
        needs: Needs::default(),
    })
}

impl Plan {
    /// The plan of the same job on a coarser network of the same kind:
    /// lattices at 2^level times the spacing; random networks with the
    /// distances 2^level times as long and 2^(dim level) times fewer nodes
    /// (the same seed). The scenes are the job's; a homogenized calibration
    /// measures its own cells.
    pub fn coarsened(&self, level: u32) -> Plan {
        self.rescaled(f64::from(1u32 << level))
    }

    /// The plan at `2^-level` times the spacing (a random network's
    /// distances alike, and 2^(level dim) times its nodes): the networks an
    /// accuracy target's refinement solves (`pipeline/refine.rs`).
    pub fn refined(&self, level: u32) -> Plan {
        self.rescaled(1.0 / f64::from(1u32 << level))
    }

    /// The plan with every length of its network times `f`.
    fn rescaled(&self, f: f64) -> Plan {
        let mut p = self.clone();
        match &mut p.network {
            NetworkPlan::Cubic(c) => c.spacing *= f,
            NetworkPlan::Triangular(t) => t.spacing *= f,
            // a given network has no other resolution (its load scenes
            // take no error estimate, its jobs no accuracy target)
            NetworkPlan::Given(_) => {}
            NetworkPlan::Random { params, .. } => {
                let fewer = f.powi(p.shape.dim() as i32);
                params.min_distance *= f;
                params.max_distance *= f;
                params.count = match params.count {
                    Count::Nodes(n) => Count::Nodes(((n as f64 / fewer).round() as usize).max(1)),
                    Count::Density(d) => Count::Density(d / fewer),
                };
                if !p.calibration_cells.is_empty() {
                    p.calibration_cells = calibration_cells(params, &p.shape);
                }
            }
        }
        p
    }

    /// The plan of one member of an ensemble: the network of `seed`, and the
    /// calibration and homogenize cells of that seed.
    pub fn for_seed(&self, seed: u64) -> Plan {
        let mut p = self.clone();
        p.seeds.clear();
        if let NetworkPlan::Random { params, .. } = &mut p.network {
            params.seed = seed;
            if !p.calibration_cells.is_empty() {
                p.calibration_cells = calibration_cells(params, &p.shape);
            }
        }
        // a homogenize scene's cell has the member's seed too
        for scene in &mut p.scenes {
            if let ScenePlan::Homogenize(Cell::Random { seed: s, .. }) = scene {
                *s = seed;
            }
        }
        p
    }
}

/// The side of a random network's periodic cell (`size`, default about 3000
/// nodes) and the network's node density, which the cell keeps.
fn cell_side(params: &RandomParams, shape: &Shape, size: Option<f64>) -> (f64, f64) {
    let density = params.target(shape) as f64 / shape.measure();
    let root = 1.0 / shape.dim() as f64;
    (
        size.unwrap_or_else(|| (3000.0 / density).powf(root)),
        density,
    )
}

/// Periodic cells the homogenized calibration of a random network measures.
pub const CALIBRATION_SEEDS: u64 = 4;

/// The cells of a random network's homogenized calibration: boxes of about
/// 3000 nodes (at least 3 max_distance wide) at the network's density, with
/// the generator's statistics and seeds other than the network's own, so that
/// a `homogenize` scene of the job checks the calibration on a fresh seed.
fn calibration_cells(params: &RandomParams, shape: &Shape) -> Vec<Cell> {
    let (side, density) = cell_side(params, shape, None);
    let side = side.max(3.0 * params.max_distance * 1.01);
    (1..=CALIBRATION_SEEDS)
        .map(|k| Cell::Random {
            dim: 3,
            side,
            nodes: (density * side.powi(3)).round(),
            min_distance: params.min_distance,
            max_distance: params.max_distance,
            seed: params.seed.wrapping_add(k),
        })
        .collect()
}

/// The periodic cell of a homogenize scene: the lattice's own cell repeated
/// `cells` times (default 4), or a random box of side `size` (default: about
/// 3000 nodes) at the network's node density.
// `!(side >= ...)` on purpose: a NaN side is refused too
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn cell_of(network: &NetworkPlan, shape: &Shape, h: &HomogenizeSpec, index: usize) -> Result<Cell> {
    // each kind of cell takes its own size field: refuse the other's
    match (network, h.cells, h.size) {
        (NetworkPlan::Random { .. }, Some(_), _) => return Err(Error::invalid(
            format!("scenes[{index}].cells"),
            "a random network's periodic cell is sized by `size` (its side), not by lattice cells",
        )),
        (NetworkPlan::Cubic(_) | NetworkPlan::Triangular(_), _, Some(_)) => {
            return Err(Error::invalid(
                format!("scenes[{index}].size"),
                "a lattice's periodic cell is sized by `cells` (cells per side), not by `size`",
            ))
        }
        _ => {}
    }
    Ok(match network {
        NetworkPlan::Cubic(c) => Cell::Cubic {
            spacing: c.spacing,
            cells: h.cells.unwrap_or(4),
            s14: c.s14,
        },
        NetworkPlan::Random { params, .. } => {
            let (side, density) = cell_side(params, shape, h.size);
            if !(side >= 3.0 * params.max_distance) {
                return Err(Error::invalid(
                    format!("scenes[{index}].size"),
                    format!(
                        "the periodic box ({side:.4e}) must be at least 3 max_distance ({}) wide",
                        3.0 * params.max_distance
                    ),
                ));
            }
            Cell::Random {
                dim: shape.dim(),
                side,
                nodes: (density * side.powi(shape.dim() as i32)).round(),
                min_distance: params.min_distance,
                max_distance: params.max_distance,
                seed: params.seed,
            }
        }
        NetworkPlan::Triangular(t) => Cell::Triangular {
            spacing: t.spacing,
            cells: h.cells.unwrap_or(4),
            angular: t.angular > 0.0,
        },
        NetworkPlan::Given(_) => {
            return Err(Error::invalid(
                format!("scenes[{index}].kind"),
                "a given network has no periodic cell to homogenise",
            ))
        }
    })
}

/// The shape of a job: a built-in one, or a mesh read and checked through
/// `sources`.
pub fn shape_of(s: &ShapeSpec, sources: &Sources, limits: &Limits) -> Result<Shape> {
    Ok(match s {
        ShapeSpec::Box(b) => Shape::Box { size: b.size },
        ShapeSpec::Sphere(b) => Shape::Sphere { radius: b.radius },
        ShapeSpec::Cylinder(c) => Shape::Cylinder {
            radius: c.radius,
            height: c.height,
        },
        ShapeSpec::Rectangle(r) => Shape::Rectangle { size: r.size },
        ShapeSpec::Disk(d) => Shape::Disk { radius: d.radius },
        ShapeSpec::Mesh(m) => return sources.mesh(m, limits.max_triangles),
    })
}

fn auto_without_accuracy() -> Error {
    Error::invalid(
        "accuracy",
        "\"auto\" is chosen for an accuracy target, which is missing",
    )
}

pub fn random_params(r: &RandomSpec, density: f64) -> RandomParams {
    RandomParams {
        min_distance: r.min_distance,
        max_distance: r.max_distance,
        count: match (r.nodes, r.density) {
            (Some(n), _) => Count::Nodes(usize::try_from(n).unwrap_or(usize::MAX)),
            (None, d) => Count::Density(d.and_then(|d| d.value()).unwrap_or(0.0)),
        },
        seed: r.seed,
        mass_density: density,
    }
}
