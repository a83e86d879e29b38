//! An error a job asks for (`accuracy.relative_error` with `network.spacing`
//! or `network.density` `"auto"`): msm picks the coarsest network whose error
//! model meets the target for every scene the job runs, within the server's
//! limits, and reports the choice and the predicted errors.
//!
//! The model is [`MODEL`]: for each kind of network, each scene's measured
//! relative error against theory at a few resolutions, in nodes across the
//! scene's length scale (the box's smaller cross-section side for uniaxial
//! and cantilever, the sphere's radius for point_force, the shrinkage depth
//! for drying), on the shapes the bench measured (uniaxial and cantilever on
//! boxes, point_force on spheres, drying on cylinders; others are refused).
//! Between points it is interpolated log-log on the curve's upper envelope;
//! past the finest it follows the last segment's slope when that one falls,
//! else it stays at the finest point's error; coarser than the coarsest
//! point it is not used. Its provenance: the rows of
//! `cargo bench --bench accuracy` (docs/accuracy.md), which regenerates them.
//!
//! No model knows the user's object: a `load` scene meets the target through
//! its own error estimate instead (`pipeline/refine.rs`). Admission starts
//! from the model's choice for the other scenes, or else from [`MIN_ACROSS`]
//! nodes across the object's thinnest side, and allows as many halvings of
//! the spacing ([`Refinement::levels`]) as the limits take; the run halves
//! it while a load scene's estimate is above the target.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::job::spec::{
    axis, Calibration, Connectivity, DiskSpec, Job, NetworkSpec, OrAuto, Placement, SceneSpec,
    ShapeSpec, Surface,
};

pub use model::{Curve, MODEL};

mod model;

/// What the accuracy target chose, as the result reports it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AccuracyReport {
    /// The target (`accuracy.relative_error`).
    pub relative_error: f64,
    /// The model's kind of network.
    pub network: Cow<'static, str>,
    /// The chosen lattice spacing, or for a random network the chosen
    /// density with the distances it implies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_distance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_distance: Option<f64>,
    /// The model's error for each scene at the choice (scenes without a
    /// resolution error, moduli and homogenize, are left out, and `load`
    /// scenes, which `refinement` reports).
    pub predicted: Vec<Predicted>,
    /// `load` scenes: how their error estimates refined the network.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refinement: Option<Refinement>,
}

/// An accuracy target met through the `load` scenes' error estimates
/// (module docs). Admission fills `scenes` and `levels`; the run adds a
/// step per network it solved and whether the target was met.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Refinement {
    /// The `load` scenes whose estimates must meet the target.
    pub scenes: Vec<usize>,
    /// How many halvings of the starting spacing the limits allow.
    pub levels: u32,
    /// One per network solved, coarse to fine.
    #[serde(default)]
    pub steps: Vec<RefinementStep>,
    /// Whether the last step's estimate meets the target (absent before the
    /// run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub met: Option<bool>,
    /// Why the refinement stopped short of the target, when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RefinementStep {
    /// The lattice spacing (a0), or for a random network its density.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    pub nodes: usize,
    /// The largest estimated relative error over the load scenes'
    /// quantities, and which it is (`scenes[0].probes[1].displacement`).
    pub relative_error: f64,
    pub worst: String,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Predicted {
    pub scene: usize,
    pub kind: Cow<'static, str>,
    /// Nodes across the scene's length scale.
    pub nodes_across: f64,
    pub relative_error: f64,
}

/// The model's error at `m` nodes across (see the module docs): on the
/// curve's upper envelope (each point raised to the largest error measured
/// at or past it, so an error that changes sign between two resolutions does
/// not promise a zero), interpolated log-log; None coarser than the coarsest
/// point measured (the model does not know).
pub fn predict(points: &[(f64, f64)], m: f64) -> Option<f64> {
    // errors below 1e-12 (exact to round-off) are taken as 1e-12
    let mut env: Vec<(f64, f64)> = points.iter().map(|&(m, e)| (m, e.max(1e-12))).collect();
    for i in (0..env.len().saturating_sub(1)).rev() {
        env[i].1 = env[i].1.max(env[i + 1].1);
    }
    let (first, last) = (*env.first()?, *env.last()?);
    if m < first.0 * (1.0 - 1e-9) {
        return None;
    }
    let at = |a: (f64, f64), b: (f64, f64), x: f64| {
        let t = (x.ln() - a.0.ln()) / (b.0.ln() - a.0.ln());
        (a.1.ln() + (b.1.ln() - a.1.ln()) * t).exp()
    };
    if env.len() == 1 || m <= first.0 {
        return Some(first.1);
    }
    for w in env.windows(2) {
        if m <= w[1].0 {
            return Some(at(w[0], w[1], m));
        }
    }
    let prev = env[env.len() - 2];
    Some(if last.1 < prev.1 {
        at(prev, last, m)
    } else {
        last.1
    })
}

/// Set A (minL 0.8, maxL 1.5 at 1.29 nodes per unit volume) in node
/// spacings l = n^(-1/3): the random networks the model measured.
pub const SET_A: (f64, f64) = (0.870, 1.632);

fn near(x: f64, y: f64) -> bool {
    (x / y - 1.0).abs() <= 0.05
}

/// The model's name for the job's network, or why it has none.
fn network_class(job: &Job) -> Result<&'static str> {
    let none = |why: &str| {
        Err(Error::invalid(
            "accuracy",
            format!("no error model for {why}"),
        ))
    };
    match &job.network {
        NetworkSpec::Cubic(c) => {
            if c.connectivity == Connectivity::S14 {
                return none("s14 lattices (their mechanisms make the error depend on the solver)");
            }
            match (c.placement, c.surface, job.material.calibration) {
                (Placement::NodeCentered, Surface::None, Calibration::Eq20) => {
                    Ok("cubic node_centered eq20")
                }
                (Placement::NodeCentered, Surface::Corrected, _) => {
                    Ok("cubic node_centered corrected")
                }
                (Placement::Corner, ..) => Ok("cubic corner"),
                _ => none("node-centred lattices calibrated for the bulk without the surface correction: use surface \"corrected\""),
            }
        }
        NetworkSpec::Random(_) if matches!(job.shape, Some(ShapeSpec::Rectangle(_) | ShapeSpec::Disk(_))) => {
            none("2D random networks (the models were measured in 3D)")
        }
        NetworkSpec::Random(r) if !near(r.min_distance, SET_A.0) || !near(r.max_distance, SET_A.1) => {
            none(&format!(
                "random networks other than set A's statistics (with density \"auto\", min_distance {} and max_distance {} node spacings, within 5%)",
                SET_A.0, SET_A.1
            ))
        }
        NetworkSpec::Random(r) => match (r.surface, job.material.calibration) {
            (Surface::None, Calibration::Eq20) => Ok("random set A eq20"),
            (Surface::Corrected, Calibration::Homogenized) => {
                Ok("random set A corrected homogenized")
            }
            _ => none(
                "random networks other than eq20 (plain) or homogenized with surface \"corrected\"",
            ),
        },
        NetworkSpec::Triangular(_) => none("2D lattices"),
        NetworkSpec::Given(_) => none("given networks (they have one resolution)"),
    }
}

/// A scene's model name and length scale (module docs), or None for the
/// scenes without a resolution error (and `load`, which refines instead).
fn scene_scale(
    job: &Job,
    shape: &Shape,
    scene: &SceneSpec,
    index: usize,
) -> Result<Option<(&'static str, f64)>> {
    // the smaller side across an axis
    let across = |axis: usize| match job.shape.as_ref().unwrap_or(&NO_SHAPE) {
        ShapeSpec::Box(b) => b.size[(axis + 1) % 3].min(b.size[(axis + 2) % 3]),
        ShapeSpec::Cylinder(c) if axis == 2 => 2.0 * c.radius,
        ShapeSpec::Cylinder(c) => c.height.min(2.0 * c.radius),
        ShapeSpec::Sphere(s) => 2.0 * s.radius,
        _ => f64::NAN,
    };
    let cross = across(0);
    // the shapes the model measured each scene on (benches/accuracy.rs)
    let measured_on = match scene {
        SceneSpec::Uniaxial(_) | SceneSpec::Cantilever(_) => Some("box"),
        SceneSpec::PointForce(_) => Some("sphere"),
        SceneSpec::Drying(_) => Some("cylinder"),
        _ => None,
    };
    let kind = shape.kind();
    if let Some(shape) = measured_on.filter(|s| *s != kind) {
        return Err(Error::invalid(
            format!("scenes[{index}].kind"),
            format!("the error model measured this scene on a {shape}, not a {kind}: give the resolution instead of \"auto\""),
        ));
    }
    Ok(match scene {
        SceneSpec::Moduli(_) | SceneSpec::Homogenize(_) | SceneSpec::Load(_) => None,
        SceneSpec::Uniaxial(u) => Some((
            "uniaxial",
            across(axis(&u.axis, &format!("scenes[{index}].axis"))?.index()),
        )),
        SceneSpec::Cantilever(c) if c.nonlinear => Some(("cantilever_large", cross)),
        SceneSpec::Cantilever(_) => Some(("cantilever", cross)),
        SceneSpec::PointForce(_) => Some(("point_force", 0.5 * cross)),
        SceneSpec::Drying(d) => {
            let height = match job.shape.as_ref().unwrap_or(&NO_SHAPE) {
                ShapeSpec::Box(b) => b.size[2],
                ShapeSpec::Cylinder(c) => c.height,
                _ => f64::NAN,
            };
            Some(("drying", d.depth.unwrap_or(0.25 * height)))
        }
        #[allow(unreachable_patterns)]
        _ => {
            return Err(Error::invalid(
                format!("scenes[{index}].kind"),
                "no error model for this scene",
            ))
        }
    })
}

/// The largest length that tiles every side a lattice must tile (a box's
/// three, a cylinder's height), so that `base / k` is a valid spacing.
/// A job without a shape (a given network, which takes no accuracy
/// target): no side to measure.
const NO_SHAPE: ShapeSpec = ShapeSpec::Disk(DiskSpec { radius: f64::NAN });

fn tiling_base(shape: &ShapeSpec) -> Result<f64> {
    let sides: Vec<f64> = match shape {
        ShapeSpec::Box(b) => b.size.to_vec(),
        ShapeSpec::Cylinder(c) => vec![c.height],
        ShapeSpec::Sphere(s) => return Ok(s.radius),
        // a mesh's lattice is centred on its bounds: any spacing fills it
        ShapeSpec::Mesh(_) => return Ok(1.0),
        _ => {
            return Err(Error::invalid(
                "network.spacing",
                "\"auto\" fills 3D shapes",
            ))
        }
    };
    let small = sides.iter().cloned().fold(f64::INFINITY, f64::min);
    for j in 1..=64 {
        let base = small / j as f64;
        if sides.iter().all(|s| {
            let q = s / base;
            (q - q.round()).abs() < 1e-9 * q.max(1.0)
        }) {
            return Ok(base);
        }
    }
    Err(Error::invalid(
        "network.spacing",
        "\"auto\" needs the sides a lattice tiles to share a common measure (their ratios small fractions); give a spacing",
    ))
}

/// Nodes across the object's thinnest side where a job whose only
/// resolution-dependent scenes are `load` scenes starts refining: its first
/// error estimate then compares it with a network of half as many across.
pub const MIN_ACROSS: f64 = 4.0;

/// Most halvings of the spacing a `load` scene's refinement may take (each
/// one is 8 times the nodes in 3D; the limits stop it sooner).
pub const MAX_LEVELS: u32 = 6;

/// The `load` scenes an accuracy target refines through their estimates,
/// checked to have one: an estimate asked for, and no region by node ids
/// (which a finer network does not have).
fn load_scenes(job: &Job) -> Result<Vec<usize>> {
    let mut out = Vec::new();
    for (i, s) in job.scenes.iter().enumerate() {
        let SceneSpec::Load(l) = s else { continue };
        let refuse = |field: String, why: &str| {
            Err(Error::invalid(
                field,
                format!("an accuracy target refines a load scene through its error estimate, and {why}: give the resolution instead of \"auto\""),
            ))
        };
        if matches!(
            l.error_estimate,
            crate::job::spec::EstimateSpec::Flag(false)
        ) {
            return refuse(format!("scenes[{i}].error_estimate"), "this one is off");
        }
        for (k, s) in l.supports.iter().enumerate() {
            if s.region.nodes.is_some() {
                return refuse(
                    format!("scenes[{i}].supports[{k}].region.nodes"),
                    "node ids name the nodes of one network only",
                );
            }
        }
        for (k, f) in l.loads.iter().enumerate() {
            if f.region.as_ref().is_some_and(|r| r.nodes.is_some()) {
                return refuse(
                    format!("scenes[{i}].loads[{k}].region.nodes"),
                    "node ids name the nodes of one network only",
                );
            }
        }
        out.push(i);
    }
    Ok(out)
}

/// The network's name in the report when no model scene needs its class.
fn network_label(job: &Job) -> &'static str {
    network_class(job).unwrap_or(match &job.network {
        NetworkSpec::Cubic(_) => "cubic",
        NetworkSpec::Random(_) => "random",
        NetworkSpec::Triangular(_) => "triangular",
        NetworkSpec::Given(_) => "given",
    })
}

/// What [`choose`] chose: the job with its resolution, the report, and for
/// `load` scenes the finest job the refinement may reach (whose estimate
/// admission reserves).
pub struct Choice {
    pub job: Job,
    pub report: AccuracyReport,
    pub finest: Option<Job>,
}

/// The job with `"auto"` replaced by the coarsest choice that meets the
/// target within the limits, and the report; `admissible` runs the rest of
/// admission on a candidate (its estimate against the limits).
pub fn choose(job: &Job, shape: &Shape, admissible: &dyn Fn(&Job) -> Result<()>) -> Result<Choice> {
    let target = job
        .accuracy
        .as_ref()
        .map(|a| a.relative_error)
        .unwrap_or(f64::NAN);
    let loads = load_scenes(job)?;
    let mut scenes = Vec::new();
    for (i, s) in job.scenes.iter().enumerate() {
        if let Some(scale) = scene_scale(job, shape, s, i)? {
            scenes.push((i, scale));
        }
    }
    // the model's class matters to the scenes it predicts; a job whose only
    // resolution-dependent scenes are load scenes refines without it
    let class = if scenes.is_empty() && !loads.is_empty() {
        network_label(job)
    } else {
        network_class(job)?
    };
    let scenes = scenes
        .into_iter()
        .map(|(i, (kind, scale))| {
            MODEL
                .iter()
                .find(|c| c.network == class && c.scene == kind)
                .map(|curve| (i, kind, scale, curve))
                .ok_or_else(|| {
                    Error::invalid(
                        format!("scenes[{i}].kind"),
                        format!("the error model has no {kind} curve for a {class} network; give the resolution instead of \"auto\""),
                    )
                })
        })
        .collect::<Result<Vec<_>>>()?;
    let random = matches!(job.network, NetworkSpec::Random(_));
    let (lo, hi) = shape.bounds();
    let thinnest = (0..shape.dim())
        .map(|k| hi[k] - lo[k])
        .fold(f64::INFINITY, f64::min);
    let base = if random {
        1.0
    } else if matches!(shape, Shape::Mesh(_)) {
        // a mesh's lattice is centred on its bounds: any spacing fills it,
        // and k / thinnest puts k nodes across its thinnest side
        thinnest
    } else {
        tiling_base(job.shape.as_ref().unwrap_or(&NO_SHAPE))?
    };
    // candidates, coarse to fine: spacings base / k, or 2^(k/8) nodes per
    // unit length for random networks
    let resolution = |k: usize| -> f64 {
        if random {
            2f64.powf(k as f64 / 8.0 - 2.0)
        } else {
            k as f64 / base
        }
    };
    // None while a scene is coarser than its curve's coarsest point
    let predicted = |per_length: f64| -> Option<Vec<Predicted>> {
        scenes
            .iter()
            .map(|(i, kind, scale, curve)| {
                Some(Predicted {
                    scene: *i,
                    kind: (*kind).into(),
                    nodes_across: scale * per_length,
                    relative_error: predict(curve.points, scale * per_length)?,
                })
            })
            .collect()
    };
    let worst = |p: &[Predicted]| p.iter().map(|p| p.relative_error).fold(0.0, f64::max);
    // candidates too coarse to build (a cube of one node, a random object of
    // no node, a cell narrower than the springs) are skipped until the first
    // that admission takes; past it, the first one over the limits ends the
    // search (finer ones are bigger still)
    let mut best: Option<(f64, f64)> = None;
    let mut refused: Option<Error> = None;
    let mut skipped = 0;
    for k in 1..=4096 {
        let per_length = resolution(k);
        let Some(p) = predicted(per_length) else {
            continue;
        };
        // a load scene starts from MIN_ACROSS nodes across the thinnest side
        if !loads.is_empty() && per_length * thinnest < MIN_ACROSS * (1.0 - 1e-9) {
            continue;
        }
        let candidate = with_resolution(job, per_length);
        if let Err(e) = admissible(&candidate) {
            if best.is_some() {
                break;
            }
            refused = Some(e);
            skipped += 1;
            if skipped >= MAX_SKIPPED {
                break;
            }
            continue;
        }
        let err = worst(&p);
        best = Some((per_length, err));
        if err <= target {
            let mut report = report(&candidate, class, target, p);
            let mut finest = None;
            if !loads.is_empty() {
                // as many halvings as the limits take
                let mut levels = 0;
                for level in 1..=MAX_LEVELS {
                    let finer = with_resolution(job, per_length * f64::from(1u32 << level));
                    if admissible(&finer).is_err() {
                        break;
                    }
                    levels = level;
                    finest = Some(finer);
                }
                report.refinement = Some(Refinement {
                    scenes: loads,
                    levels,
                    steps: Vec::new(),
                    met: None,
                    note: None,
                });
            }
            return Ok(Choice {
                job: candidate,
                report,
                finest,
            });
        }
    }
    Err(match (best, refused) {
        (Some((per_length, err)), _) => Error::TooBig {
            field: "accuracy.relative_error".into(),
            message: format!(
                "the error model reaches {err:.3e} at best within this server's limits ({per_length:.4} nodes per unit length), not {target}: ask for a larger error"
            ),
            estimate: err,
            limit: target,
        },
        // no candidate was admissible: why the last one was not
        (None, Some(e)) => e,
        (None, None) => Error::invalid("accuracy", "no resolution to try"),
    })
}

/// Candidates refused before the search gives up on finding an admissible
/// one (2^8 in resolution for random networks, 1/64 of the tiling length for
/// lattices).
const MAX_SKIPPED: usize = 64;

/// The job at `per_length` nodes per unit length: the spacing, or the
/// density with min_distance and max_distance (given in node spacings)
/// scaled to it.
fn with_resolution(job: &Job, per_length: f64) -> Job {
    let mut j = job.clone();
    // the candidate is a job with its resolution given
    j.accuracy = None;
    match &mut j.network {
        NetworkSpec::Cubic(c) => c.spacing = OrAuto::Value(1.0 / per_length),
        NetworkSpec::Random(r) => {
            r.density = Some(OrAuto::Value(per_length.powi(3)));
            r.min_distance /= per_length;
            r.max_distance /= per_length;
        }
        NetworkSpec::Triangular(_) | NetworkSpec::Given(_) => {}
    }
    j
}

/// The report of a choice: the resolution as `with_resolution` wrote it
/// into the candidate.
fn report(
    candidate: &Job,
    class: &'static str,
    target: f64,
    predicted: Vec<Predicted>,
) -> AccuracyReport {
    let mut r = AccuracyReport {
        relative_error: target,
        network: class.into(),
        spacing: None,
        density: None,
        min_distance: None,
        max_distance: None,
        predicted,
        refinement: None,
    };
    match &candidate.network {
        NetworkSpec::Random(n) => {
            r.density = n.density.and_then(|d| d.value());
            r.min_distance = Some(n.min_distance);
            r.max_distance = Some(n.max_distance);
        }
        NetworkSpec::Cubic(c) => r.spacing = c.spacing.value(),
        NetworkSpec::Triangular(_) | NetworkSpec::Given(_) => {}
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_interpolates_log_log_and_extrapolates_the_last_slope() {
        let p = [(2.0, 0.4), (4.0, 0.1)];
        let at = |m: f64| predict(&p, m).unwrap();
        assert!((at(2.0) - 0.4).abs() < 1e-12);
        assert!((at(2f64.powf(1.5)) - 0.2).abs() < 1e-12);
        assert!((at(8.0) - 0.025).abs() < 1e-12);
        // coarser than measured: the model does not know
        assert_eq!(predict(&p, 1.0), None);
        // a curve that stops falling does not promise more
        assert_eq!(predict(&[(2.0, 0.1), (4.0, 0.2)], 16.0), Some(0.2));
    }
}
