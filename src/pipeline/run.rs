//! Running an admitted plan in-process: build the network, calibrate it,
//! measure it, run the scenes it asks for (and nothing else), with a timer per
//! stage. Nothing here validates or checks a limit: admission did. Every scene
//! result, and the whole result, is checked finite (`finite.rs`) before it
//! is handed on: a NaN fails the job naming its JSON path.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::artifacts::Artifact;
use crate::control::Control;
use crate::error::Result;
use crate::job::plan::{NetworkPlan, Plan, ScenePlan};
use crate::job::spec::Calibration;
use crate::network::stats::{self, MassReport, NetworkStats, Pruned};
use crate::network::surface::SurfaceReport;
use crate::network::{cubic, random, triangular, Network};
use crate::pipeline::calibrate::{self, CalibrationReport, CellCache};
use crate::pipeline::finite;
use crate::scenes::common::SystemCache;
use crate::scenes::{
    cantilever, drying, dynamic, homogenize, load, modes, moduli, point_force, uniaxial,
    SceneResult,
};

/// The whole result of a job.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    /// Files written for the solved scenes (when an artifact directory was
    /// given), in the formats each asked for, with their sizes.
    pub artifacts: Vec<Artifact>,
    /// What an accuracy target chose and the errors it predicts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<crate::job::accuracy::AccuracyReport>,
    /// An ensemble (`network.seeds`): the members' statistics. The fields
    /// above are then the first member's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ensemble: Option<crate::pipeline::ensemble::EnsembleReport>,
    /// A mesh shape: the mesh, the network's volume fraction of it, and its
    /// pieces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<crate::pipeline::fill::MeshReport>,
    /// A given network (`network.kind: "given"`): its source, counts,
    /// content fingerprint and where its volume came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub given: Option<crate::network::given::GivenReport>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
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
    /// How k was chosen (`material.calibration`) and, when homogenized, the
    /// bulk modulus it measured and its uncertainty.
    pub calibration: CalibrationReport,
    /// The continuum the network stands for, which the scenes' theories use.
    pub theory: crate::scenes::common::Material,
    /// What `network.surface: "corrected"` changed (absent without it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface: Option<SurfaceReport>,
}

/// Wall-clock seconds per stage (rapier-style stage counters).
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Timings {
    /// Generating nodes and springs.
    pub build: f64,
    /// Statistics and floppy-node detection.
    pub stats: f64,
    /// Calibrating spring constants.
    pub calibrate: f64,
    /// One entry per scene, in order (without writing its artifacts).
    pub scenes: Vec<f64>,
    /// Writing the artifact files, all scenes (absent when none was written).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub artifacts: Option<f64>,
    /// Whole job.
    pub total: f64,
}

/// How the plan's builder set the masses (`MassReport::rule`).
fn mass_rule(plan: &Plan, net: &Network) -> &'static str {
    match &plan.network {
        NetworkPlan::Cubic(p) if p.corner => "corner",
        NetworkPlan::Cubic(_) | NetworkPlan::Triangular(_) => "lattice",
        NetworkPlan::Random {
            voronoi_masses: true,
            ..
        } => "voronoi",
        NetworkPlan::Random { .. } => "uniform",
        NetworkPlan::Given(g) if g.masses => "given",
        NetworkPlan::Given(g) => {
            // the cells' shares, unless some node is on none (then uniform)
            let uniform = g.density * g.volume / net.nodes().max(1) as f64;
            if net.mass.iter().all(|&m| m == uniform) {
                "uniform"
            } else {
                "cells"
            }
        }
    }
}

/// Build the (uncalibrated, k = 1) network of a plan.
pub fn build_network(plan: &Plan, ctl: &Control) -> Result<Network> {
    build_pruned(plan, ctl).map(|(net, _)| net)
}

/// [`build_network`], with what pruning its floppy nodes removed (a random
/// network's `prune_floppy`; nothing otherwise).
pub fn build_pruned(plan: &Plan, ctl: &Control) -> Result<(Network, Pruned)> {
    match &plan.network {
        NetworkPlan::Given(g) => Ok((g.build()?, Pruned::default())),
        _ => build_with_cells(plan, ctl).map(|(net, pruned, _)| (net, pruned)),
    }
}

/// [`build_pruned`], and a given network's tetrahedra when its calibration
/// reads them (`van_gelder`; empty otherwise).
fn build_with_cells(plan: &Plan, ctl: &Control) -> Result<(Network, Pruned, Vec<[u64; 4]>)> {
    let shape = &plan.shape;
    let built = |net| Ok((net, Pruned::default(), Vec::new()));
    match &plan.network {
        NetworkPlan::Cubic(p) => built(cubic::build(shape, p, ctl)?),
        NetworkPlan::Random {
            params,
            prune_floppy,
            voronoi_masses,
        } => {
            let mut net = random::build(shape, params, ctl)?;
            let pruned = if *prune_floppy {
                stats::prune_floppy(&mut net, ctl)?
            } else {
                Pruned::default()
            };
            if *voronoi_masses {
                let cells = crate::network::voronoi::volumes(&net.pos, net.dim, shape, ctl)?;
                net.mass = cells
                    .of_node
                    .iter()
                    .map(|v| params.mass_density * v)
                    .collect();
            }
            Ok((net, pruned, Vec::new()))
        }
        NetworkPlan::Triangular(p) => built(triangular::build(shape, p, ctl)?),
        NetworkPlan::Given(g) if plan.calibration == Calibration::VanGelder => {
            let (net, tets) = g.build_with_cells()?;
            Ok((net, Pruned::default(), tets))
        }
        NetworkPlan::Given(g) => built(g.build()?),
    }
}

/// Run an admitted job. `on_scene` sees each scene's result as soon as it is done.
pub fn run(
    plan: &Plan,
    ctl: &Control,
    on_scene: &mut dyn FnMut(usize, &SceneResult),
    artifacts: Option<&std::path::Path>,
) -> Result<JobResult> {
    run_with(plan, ctl, on_scene, artifacts, None)
}

/// [`run`], reusing the homogenized calibration's cells measured by earlier
/// jobs (`cells`; the service keeps one for its lifetime). An ensemble runs
/// each member in turn (`ensemble.rs`); an accuracy target on load scenes
/// refines the network until their estimates meet it (`refine.rs`).
pub fn run_with(
    plan: &Plan,
    ctl: &Control,
    on_scene: &mut dyn FnMut(usize, &SceneResult),
    artifacts: Option<&std::path::Path>,
    cells: Option<&CellCache>,
) -> Result<JobResult> {
    let refinement = plan.accuracy.as_ref().and_then(|a| a.refinement.as_ref());
    let result = match refinement {
        Some(r) => crate::pipeline::refine::run(plan, r, ctl, on_scene, artifacts, cells),
        None => run_members(plan, ctl, on_scene, artifacts, cells),
    }?;
    // serde_json would write a NaN as null: refuse it, naming where it is
    finite::check(&result, "", "result")?;
    Ok(result)
}

/// One network, or one per member of an ensemble.
pub fn run_members(
    plan: &Plan,
    ctl: &Control,
    on_scene: &mut dyn FnMut(usize, &SceneResult),
    artifacts: Option<&std::path::Path>,
    cells: Option<&CellCache>,
) -> Result<JobResult> {
    if plan.seeds.is_empty() {
        run_one(plan, ctl, on_scene, artifacts, cells)
    } else {
        crate::pipeline::ensemble::run(plan, ctl, on_scene, artifacts, cells)
    }
}

/// One network: build, calibrate, measure, run the scenes.
pub fn run_one(
    plan: &Plan,
    ctl: &Control,
    on_scene: &mut dyn FnMut(usize, &SceneResult),
    artifacts: Option<&std::path::Path>,
    cells: Option<&CellCache>,
) -> Result<JobResult> {
    let t0 = Instant::now();
    let mut timings = Timings::default();

    ctl.stage("build", 0.0);
    let t = Instant::now();
    // a stored plan's mesh: read, verified and checked again
    plan.shape.load()?;
    let (mut net, pruned, tets) = build_with_cells(plan, ctl)?;
    let given = match &plan.network {
        NetworkPlan::Given(g) => Some(g.report(&net)),
        _ => None,
    };
    let mesh = crate::pipeline::fill::report(&plan.shape, &net)?;
    timings.build = t.elapsed().as_secs_f64();
    ctl.stage("build", 1.0);
    ctl.check()?;

    let t = Instant::now();
    let (surface, calibration, material) = calibrate::calibrate(&mut net, plan, ctl, cells, &tets)?;
    drop(tets);
    timings.calibrate = t.elapsed().as_secs_f64();
    ctl.check()?;

    let t = Instant::now();
    let network = NetworkStats {
        pruned_nodes: pruned.nodes,
        pruned_springs: pruned.springs,
        mass: Some(MassReport::of(&net, mass_rule(plan, &net), plan.density)),
        ..stats::compute(&net, ctl)?
    };
    timings.stats = t.elapsed().as_secs_f64();
    ctl.stage("stats", 1.0);

    let shape = &plan.shape;
    let solver = &plan.solver;
    let mut cache = SystemCache::default();
    let mut scenes = Vec::with_capacity(plan.scenes.len());
    let mut written = Vec::new();
    for (i, spec) in plan.scenes.iter().enumerate() {
        ctl.check()?;
        let stage = format!("scene:{}", spec.kind());
        ctl.stage(&stage, 0.0);
        let t = Instant::now();
        let mut fields = None;
        let result = (|| -> Result<SceneResult> {
            Ok(match spec {
                ScenePlan::Moduli => SceneResult::Moduli(moduli::run(
                    &net,
                    &moduli::TargetMaterial {
                        youngs_modulus: plan.target.youngs_modulus,
                        poisson_ratio: plan.target.poisson_ratio,
                    },
                )),
                ScenePlan::Uniaxial(u) => {
                    let (r, f) = uniaxial::run(&net, shape, u, &material, solver, &mut cache, ctl)?;
                    fields = Some(f);
                    SceneResult::Uniaxial(r)
                }
                ScenePlan::Cantilever(c) => {
                    let (r, f) =
                        cantilever::run(&net, shape, c, &material, solver, &mut cache, ctl)?;
                    fields = Some(f);
                    SceneResult::Cantilever(r)
                }
                ScenePlan::PointForce(pf) => {
                    let (r, f) =
                        point_force::run(&net, shape, pf, &material, solver, &mut cache, ctl)?;
                    fields = Some(f);
                    SceneResult::PointForce(r)
                }
                ScenePlan::Drying(d) => {
                    // the top view and the list of breaks are drawn for the
                    // summary files only
                    let files = artifacts.is_some()
                        && plan.artifacts[i]
                            .formats
                            .contains(&crate::artifacts::Format::Summary);
                    let (r, f) = drying::run(&net, shape, d, solver, files, ctl)?;
                    fields = Some(f);
                    SceneResult::Drying(Box::new(r))
                }
                ScenePlan::Load(l) => {
                    // the error estimate's coarser networks: the job's
                    // network at 2^level times the spacing, calibrated alike
                    let mut coarse = |level: u32| -> Result<Network> {
                        let p = plan.coarsened(level);
                        let mut net = build_network(&p, ctl)?;
                        calibrate::calibrate(&mut net, &p, ctl, cells, &[])?;
                        Ok(net)
                    };
                    let coarse = load::Coarser {
                        build: &mut coarse,
                        order: load::estimate::ASSUMED_ORDER,
                    };
                    let (r, f) = load::run(&net, shape, l, solver, &mut cache, ctl, coarse)?;
                    fields = Some(f);
                    SceneResult::Load(Box::new(r))
                }
                ScenePlan::Dynamic(dy) => {
                    let (r, f) =
                        dynamic::run(&net, shape, dy, &material, plan.density, solver, ctl)?;
                    fields = Some(f);
                    SceneResult::Dynamic(Box::new(r))
                }
                ScenePlan::Modes(m) => {
                    let (r, f) = modes::run(&net, shape, m, &material, plan.density, solver, ctl)?;
                    fields = Some(f);
                    SceneResult::Modes(Box::new(r))
                }
                ScenePlan::Homogenize(cell) => SceneResult::Homogenize(homogenize::run(
                    cell,
                    net.spring_constant,
                    triangular::beta_per_angle(net.angular_constant),
                    solver.tolerance.min(1e-10),
                    ctl,
                    "scene:homogenize",
                )?),
            })
        })()
        .map_err(|e| e.within(&format!("scenes[{i}]")))?;
        // before it is streamed (`on_scene`) or written anywhere
        finite::check(&result, &format!("scenes[{i}]"), &stage)?;
        timings.scenes.push(t.elapsed().as_secs_f64());
        if let (Some(dir), Some(f)) = (artifacts, fields.take()) {
            let t = Instant::now();
            let formats = &plan.artifacts[i].formats;
            written.extend(crate::artifacts::write_scene(
                dir,
                i,
                &net,
                &f,
                formats,
                plan.shape.mesh(),
                ctl,
            )?);
            *timings.artifacts.get_or_insert(0.0) += t.elapsed().as_secs_f64();
        }
        ctl.stage(&stage, 1.0);
        on_scene(i, &result);
        scenes.push(result);
    }
    timings.total = t0.elapsed().as_secs_f64();
    Ok(JobResult {
        name: plan.name.clone(),
        network,
        material: MaterialReport {
            spring_constant: net.spring_constant,
            angular_constant: net.angular_constant,
            youngs_modulus: plan.target.youngs_modulus,
            poisson_ratio: plan.target.poisson_ratio,
            density: plan.density,
            calibration,
            theory: material,
            surface,
        },
        scenes,
        timings,
        artifacts: written,
        accuracy: plan.accuracy.clone(),
        ensemble: None,
        mesh,
        given,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::{admit, Limits};
    use crate::scenes::SceneResult;

    #[test]
    fn a_scene_field_refused_at_run_time_is_named_by_its_path() {
        let text = r#"{"network": {"kind": "cubic", "spacing": 1},
            "shape": {"kind": "cylinder", "radius": 3, "height": 2},
            "material": {"spring_constant": 1},
            "scenes": [{"kind": "moduli"}, {"kind": "drying", "shrinkage": 0.05,
                        "threshold": 0.01, "base_depth": 1.5}]}"#;
        // the nodes lie at z = 0.5 and 1.5: a base 1.5 deep above the lowest
        // holds them all, which only the built network shows
        let plan = admit(text, &Limits::default()).unwrap();
        let e = run(&plan, &Control::silent(), &mut |_, _| {}, None).unwrap_err();
        assert_eq!(e.field(), Some("scenes[1].base_depth"), "{e}");
        assert!(e.message().contains("some but not all nodes"), "{e}");
    }

    /// A result without its clock readings (timings, `*_seconds`).
    fn untimed(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(o) => {
                o.retain(|k, _| k != "timings" && !k.contains("seconds"));
                o.values_mut().for_each(untimed);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(untimed),
            _ => {}
        }
    }

    #[test]
    fn a_stored_plan_runs_to_the_same_result() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("api/examples");
        for name in ["cantilever-random.json", "drying-cubic.json"] {
            let text = std::fs::read_to_string(dir.join(name)).unwrap();
            let plan = admit(&text, &Limits::default()).unwrap();
            let stored = Plan::from_stored(&plan.to_stored()).unwrap();
            let result = |p: &Plan| {
                let r = run(p, &Control::silent(), &mut |_, _| {}, None).unwrap();
                let mut v = serde_json::to_value(r).unwrap();
                untimed(&mut v);
                v
            };
            assert_eq!(result(&stored), result(&plan), "{name}");
        }
    }

    #[test]
    fn a_non_finite_number_in_a_result_fails_it_naming_the_json_path() {
        let text = r#"{"network": {"kind": "cubic", "spacing": 0.5},
            "shape": {"kind": "box", "size": [4, 1, 1]},
            "material": {"spring_constant": 1},
            "scenes": [{"kind": "moduli"}, {"kind": "uniaxial"}]}"#;
        let plan = admit(text, &Limits::default()).unwrap();
        let mut r = run(&plan, &Control::silent(), &mut |_, _| {}, None).unwrap();
        // the real result is finite throughout
        assert!(finite::check(&r, "", "result").is_ok());
        let SceneResult::Uniaxial(u) = &mut r.scenes[1] else {
            panic!("scene 1 is uniaxial")
        };
        u.solver.relative_residual = f64::NAN;
        let e = finite::check(&r, "", "result").unwrap_err();
        assert_eq!(e.code(), "failed");
        assert!(
            e.message().contains("`scenes[1].solver.relative_residual`"),
            "{e}"
        );
        // serde_json alone would have written it as null
        let v = serde_json::to_value(&r).unwrap();
        assert!(v["scenes"][1]["solver"]["relative_residual"].is_null());
        u_is_checked_before_streaming(&mut r);
    }

    /// A scene result is checked with its index as the path's root.
    fn u_is_checked_before_streaming(r: &mut JobResult) {
        let e = finite::check(&r.scenes[1], "scenes[1]", "scene:uniaxial").unwrap_err();
        assert!(
            e.message().contains("`scenes[1].solver.relative_residual`"),
            "{e}"
        );
    }
}
