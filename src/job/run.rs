//! Running a job in-process: parse and validate, check the limits, build the
//! network, measure it, calibrate it, run the scenes it asks for (and nothing
//! else), with a timer per stage.

use std::time::Instant;

use serde::Serialize;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::job::plan::Plan;
use crate::job::spec::*;
use crate::job::tagged;
use crate::job::validate::validate;
use crate::network::random::{Count, RandomParams};
use crate::network::stats::{self, NetworkStats};
use crate::network::{cubic, random, triangular, Network};
use crate::scenes::common::SystemCache;
use crate::scenes::{cantilever, drying, homogenize, moduli, point_force, uniaxial, SceneResult};
use crate::theory::calibrate::{calibrate, Target};

/// The whole result of a job.
#[derive(Debug, Clone, Serialize)]
pub struct JobResult {
    pub name: Option<String>,
    /// Statistics of the built, calibrated network.
    pub network: NetworkStats,
    /// The spring constants the calibration chose and the target they meet.
    pub material: MaterialReport,
    /// One result per requested scene, in order.
    pub scenes: Vec<SceneResult>,
    /// Seconds per stage.
    pub timings: Timings,
    /// Files written for the solved scenes (when an artifact directory was given).
    pub artifacts: Vec<Artifact>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Artifact {
    /// Index of the scene in `scenes`.
    pub scene: usize,
    pub name: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct MaterialReport {
    /// Calibrated (or given) reference spring constant k (k0).
    pub spring_constant: f64,
    /// Angular constant in the paper's convention (k0 a0^2/rad^2), 0 if none.
    pub angular_constant: f64,
    /// Target Young's modulus, if calibrated to one.
    pub youngs_modulus: Option<f64>,
    /// Target Poisson ratio, if given.
    pub poisson_ratio: Option<f64>,
    /// Mass density used for node masses.
    pub density: f64,
}

/// Wall-clock seconds per stage (rapier-style stage counters).
#[derive(Debug, Clone, Serialize, Default)]
pub struct Timings {
    /// Generating nodes and springs.
    pub build: f64,
    /// Statistics and floppy-node detection.
    pub stats: f64,
    /// Calibrating spring constants.
    pub calibrate: f64,
    /// One entry per scene, in order.
    pub scenes: Vec<f64>,
    /// Whole job.
    pub total: f64,
}

/// Parse a job from JSON text and validate it. Text that is not JSON is
/// `Malformed`; JSON of the wrong shape (unknown field, wrong type, number out of
/// range) and invalid values are `Invalid`; each error names the field by its path.
pub fn parse(text: &str) -> Result<Job> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let value: serde_json::Value = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let field = if path == "." || path.is_empty() || path == "?" {
            "body".to_string()
        } else {
            path
        };
        if inner.to_string().starts_with("number out of range") {
            Error::invalid(field, format!("{inner}: numbers must be finite f64"))
        } else {
            Error::Malformed {
                field,
                message: format!("not valid JSON: {inner}"),
            }
        }
    })?;
    if !value.is_object() {
        return Err(Error::invalid("job", "a job is a JSON object"));
    }
    let job: Job = tagged::from_value(value).map_err(|(path, msg)| {
        Error::invalid(if path.is_empty() { "job".into() } else { path }, msg)
    })?;
    validate(&job)?;
    Ok(job)
}

pub fn shape_of(s: &ShapeSpec) -> Shape {
    match s {
        ShapeSpec::Box(b) => Shape::Box { size: b.size },
        ShapeSpec::Sphere(b) => Shape::Sphere { radius: b.radius },
        ShapeSpec::Cylinder(c) => Shape::Cylinder {
            radius: c.radius,
            height: c.height,
        },
        ShapeSpec::Rectangle(r) => Shape::Rectangle { size: r.size },
        ShapeSpec::Disk(d) => Shape::Disk { radius: d.radius },
    }
}

pub fn cubic_params(c: &CubicSpec, density: f64) -> cubic::CubicParams {
    cubic::CubicParams {
        spacing: c.spacing,
        s14: c.connectivity == Connectivity::S14,
        corner: c.placement == Placement::Corner,
        density,
    }
}

pub fn random_params(r: &RandomSpec, density: f64) -> RandomParams {
    RandomParams {
        min_distance: r.min_distance,
        max_distance: r.max_distance,
        count: match (r.nodes, r.density) {
            (Some(n), _) => Count::Nodes(n as usize),
            (None, d) => Count::Density(d.unwrap_or(0.0)),
        },
        seed: r.seed,
        mass_density: density,
    }
}

/// Build the (uncalibrated, k = 1) network of a job.
pub fn build_network(job: &Job, ctl: &Control) -> Result<Network> {
    let shape = shape_of(&job.shape);
    let density = job.material.density.unwrap_or(1.0);
    match &job.network {
        NetworkSpec::Cubic(c) => cubic::build(&shape, &cubic_params(c, density), ctl),
        NetworkSpec::Random(r) => {
            let mut net = random::build(&shape, &random_params(r, density), ctl)?;
            if r.prune_floppy {
                stats::prune_floppy(&mut net);
            }
            Ok(net)
        }
        NetworkSpec::Triangular(t) => {
            let angular = match t.angular {
                Some(Angular::Beta(b)) => b,
                // a placeholder strength; calibration sets the real one
                Some(Angular::Mode(AngularMode::Auto)) => 1.0,
                None => 0.0,
            };
            triangular::build(
                &shape,
                &triangular::TriangularParams {
                    spacing: t.spacing,
                    angular,
                    density,
                },
                ctl,
            )
        }
    }
}

fn target_of(job: &Job) -> Target {
    Target {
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
    }
}

/// Run an admitted job. `on_scene` sees each scene's result as soon as it is done.
pub fn run(
    plan: &Plan,
    ctl: &Control,
    on_scene: &mut dyn FnMut(usize, &SceneResult),
    artifacts: Option<&std::path::Path>,
) -> Result<JobResult> {
    let t0 = Instant::now();
    let job = &plan.job;
    let mut timings = Timings::default();

    ctl.stage("build", 0.0);
    let t = Instant::now();
    let mut net = build_network(job, ctl)?;
    timings.build = t.elapsed().as_secs_f64();
    ctl.stage("build", 1.0);
    ctl.check()?;

    let t = Instant::now();
    calibrate(&mut net, &target_of(job))?;
    timings.calibrate = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let network = stats::compute(&net);
    timings.stats = t.elapsed().as_secs_f64();
    ctl.stage("stats", 1.0);

    let shape = shape_of(&job.shape);
    let mut cache = SystemCache::default();
    let mut scenes = Vec::with_capacity(job.scenes.len());
    let mut written = Vec::new();
    for (i, spec) in job.scenes.iter().enumerate() {
        ctl.check()?;
        let stage = format!("scene:{}", spec.kind());
        ctl.stage(&stage, 0.0);
        let t = Instant::now();
        let mut fields = None;
        let result = match spec {
            SceneSpec::Moduli(_) => SceneResult::Moduli(moduli::run(
                &net,
                &moduli::TargetMaterial {
                    youngs_modulus: job.material.youngs_modulus,
                    poisson_ratio: job.material.poisson_ratio,
                },
            )),
            SceneSpec::Uniaxial(u) => {
                let (r, f) = uniaxial::run(&net, &shape, u, &job.solver, &mut cache, ctl)?;
                fields = Some(f);
                SceneResult::Uniaxial(r)
            }
            SceneSpec::Cantilever(c) => {
                let (r, f) = cantilever::run(&net, &shape, c, &job.solver, &mut cache, ctl)?;
                fields = Some(f);
                SceneResult::Cantilever(r)
            }
            SceneSpec::PointForce(pf) => {
                let (r, f) = point_force::run(&net, &shape, pf, &job.solver, &mut cache, ctl)?;
                fields = Some(f);
                SceneResult::PointForce(r)
            }
            SceneSpec::Drying(d) => {
                let (r, f) = drying::run(&net, &shape, d, &job.solver, ctl)?;
                fields = Some(f);
                SceneResult::Drying(Box::new(r))
            }
            SceneSpec::Homogenize(h) => SceneResult::Homogenize(homogenize::run(
                &job.network,
                &net,
                h,
                job.solver.tolerance.min(1e-10),
                ctl,
            )?),
        };
        if let (Some(dir), Some(f)) = (artifacts, fields.take()) {
            for name in crate::artifacts::write_scene(dir, i, &net, &f)? {
                written.push(Artifact { scene: i, name });
            }
        }
        timings.scenes.push(t.elapsed().as_secs_f64());
        ctl.stage(&stage, 1.0);
        on_scene(i, &result);
        scenes.push(result);
    }
    timings.total = t0.elapsed().as_secs_f64();
    Ok(JobResult {
        name: job.name.clone(),
        network,
        material: MaterialReport {
            spring_constant: net.spring_constant,
            angular_constant: net.angular_constant,
            youngs_modulus: job.material.youngs_modulus,
            poisson_ratio: job.material.poisson_ratio,
            density: job.material.density.unwrap_or(1.0),
        },
        scenes,
        timings,
        artifacts: written,
    })
}
