//! An accuracy target on `load` scenes (`accuracy.relative_error` with
//! `"auto"`): no error model knows the user's object, so the job runs on the
//! network admission started from, and again at half the spacing while a
//! load scene's error estimate is above the target and the limits allowed
//! the finer network (`accuracy.refinement.levels`). The last run is the
//! result; each run's worst estimate is a step of `accuracy.refinement`.
//!
//! An ensemble's estimate of a quantity is its members' mean estimate plus
//! the half-width of the 95% interval of its members' mean value, relative
//! to that mean: the seeds' spread is an error of the ensemble's answer too.
//!
//! Cost: a run at half the spacing has 2^dim times the nodes, so the runs
//! before the last add at most 1/(2^dim - 1) of its time (1/7 in 3D).
//! `on_scene` sees the last run's scenes only, after it ends; artifacts are
//! written by every run and the last one's stay.

use serde_json::Value;

use crate::control::Control;
use crate::error::Result;
use crate::job::accuracy::{Refinement, RefinementStep};
use crate::job::plan::{NetworkPlan, Plan};
use crate::network::random::Count;
use crate::pipeline::calibrate::CellCache;
use crate::pipeline::run::{run_members, JobResult};
use crate::scenes::SceneResult;

/// Run `plan` refining it as `refinement` says (module docs).
pub fn run(
    plan: &Plan,
    refinement: &Refinement,
    ctl: &Control,
    on_scene: &mut dyn FnMut(usize, &SceneResult),
    artifacts: Option<&std::path::Path>,
    cells: Option<&CellCache>,
) -> Result<JobResult> {
    let accuracy = plan.accuracy.clone().expect("a refined plan has a target");
    let target = accuracy.relative_error;
    let mut steps = Vec::new();
    for level in 0..=refinement.levels {
        ctl.check()?;
        let p = plan.refined(level);
        let mut result = run_members(&p, ctl, &mut |_, _| {}, artifacts, cells)?;
        let (relative_error, worst, note) = match worst(&result, &refinement.scenes) {
            Ok((e, w)) => (e, w, None),
            Err(note) => (f64::NAN, String::new(), Some(note)),
        };
        let (spacing, density) = resolution(&p);
        let met = relative_error <= target;
        if relative_error.is_finite() {
            steps.push(RefinementStep {
                spacing,
                density,
                nodes: result.network.nodes,
                relative_error,
                worst,
            });
        }
        if met || note.is_some() || level == refinement.levels {
            let note = note.or_else(|| {
                (!met).then(|| {
                    format!(
                        "the estimate is {relative_error:.3e} on the finest network this server's limits take ({} halvings of the spacing), not {target}: ask for a larger error, or a server with larger limits",
                        refinement.levels
                    )
                })
            });
            let mut report = accuracy;
            report.spacing = spacing;
            report.density = density;
            if let NetworkPlan::Random { params, .. } = &p.network {
                report.min_distance = Some(params.min_distance);
                report.max_distance = Some(params.max_distance);
            }
            report.refinement = Some(Refinement {
                steps,
                met: Some(met),
                note,
                ..refinement.clone()
            });
            result.accuracy = Some(report);
            for (i, s) in result.scenes.iter().enumerate() {
                on_scene(i, s);
            }
            return Ok(result);
        }
    }
    unreachable!("the last level returns")
}

/// A plan's lattice spacing, or its random network's density.
fn resolution(p: &Plan) -> (Option<f64>, Option<f64>) {
    match &p.network {
        NetworkPlan::Cubic(c) => (Some(c.spacing), None),
        NetworkPlan::Triangular(t) => (Some(t.spacing), None),
        NetworkPlan::Given(_) => (None, None),
        NetworkPlan::Random { params, .. } => match params.count {
            Count::Density(d) => (None, Some(d)),
            Count::Nodes(_) => (None, None),
        },
    }
}

/// The largest estimated relative error over the load scenes' quantities
/// and its name (`scenes[0].probes[1].displacement`), or why a scene has
/// no estimate.
fn worst(result: &JobResult, scenes: &[usize]) -> std::result::Result<(f64, String), String> {
    let mut worst = (f64::NEG_INFINITY, String::new());
    for &i in scenes {
        let Some(SceneResult::Load(l)) = result.scenes.get(i) else {
            continue;
        };
        let (e, name) = match &result.ensemble {
            Some(ensemble) => ensemble_error(&ensemble.scenes[i]["error_estimate"]),
            None => l
                .error_estimate
                .as_ref()
                .map(|e| (e.relative_error, e.worst.clone())),
        }
        .ok_or_else(|| {
            format!(
                "scenes[{i}] has no error estimate to refine by: {}",
                l.error_estimate_note.as_deref().unwrap_or("none was made")
            )
        })?;
        if e > worst.0 {
            worst = (e, format!("scenes[{i}].{name}"));
        }
    }
    Ok(worst)
}

/// An ensemble's relative error of its worst quantity (module docs), from
/// the summary of its members' `error_estimate`.
fn ensemble_error(summary: &Value) -> Option<(f64, String)> {
    let mut worst: Option<(f64, String)> = None;
    for q in summary["quantities"].as_array()? {
        let estimate = q["relative_error"]["mean"].as_f64()?;
        let (mut mean, mut half) = (0.0, 0.0);
        for c in q["value"].as_array()? {
            let m = c["mean"].as_f64()?;
            let ci = c["ci95"].as_array()?;
            let h = 0.5 * (ci.get(1)?.as_f64()? - ci.first()?.as_f64()?);
            mean += m * m;
            half += h * h;
        }
        let spread = if mean > 0.0 {
            (half / mean).sqrt()
        } else {
            0.0
        };
        let e = estimate + spread;
        if worst.as_ref().is_none_or(|w| e > w.0) {
            worst = Some((e, q["name"].as_str()?.to_string()));
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A cantilever-like load case on a 4 x 1 x 1 bar (corrected lattice).
    fn bar(target: f64) -> String {
        json!({
            "network": {"kind": "cubic", "spacing": "auto", "surface": "corrected"},
            "shape": {"kind": "box", "size": [4, 1, 1]},
            "material": {"youngs_modulus": 250},
            "accuracy": {"relative_error": target},
            "scenes": [{"kind": "load",
                "supports": [{"region": {"plane": {"axis": "x", "side": "min", "depth": 0.3}},
                              "fix": ["x", "y", "z"]}],
                "loads": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.3}},
                           "force": [0, 0, -0.1]}],
                "probes": [[3.9, 0.5, 0.5]]}]
        })
        .to_string()
    }

    fn refinement(r: &JobResult) -> &Refinement {
        r.accuracy.as_ref().unwrap().refinement.as_ref().unwrap()
    }

    #[test]
    fn the_spacing_halves_until_the_estimate_meets_the_target() {
        let limits = crate::job::Limits::default();
        let plan = crate::job::admit(&bar(0.04), &limits).unwrap();
        // admission: 4 nodes across the bar's 1 x 1 section, and the
        // halvings the default limits take (4 million nodes)
        let a = plan.accuracy.as_ref().unwrap();
        assert_eq!(a.spacing, Some(0.25));
        let r = a.refinement.as_ref().unwrap();
        assert_eq!((r.scenes.clone(), r.levels), (vec![0], 4));
        let mut seen = Vec::new();
        let result =
            crate::pipeline::run(&plan, &Control::silent(), &mut |i, _| seen.push(i), None)
                .unwrap();
        let r = refinement(&result);
        assert_eq!(r.met, Some(true), "{r:?}");
        assert!(r.note.is_none());
        let last = r.steps.last().unwrap();
        assert!(last.relative_error <= 0.04, "{r:?}");
        // 4.9% on the first network, within the target on the second
        assert!(r.steps.len() >= 2, "{r:?}");
        // coarse to fine by halvings, each step but the last above the target
        for (k, s) in r.steps.iter().enumerate() {
            assert_eq!(s.spacing, Some(0.25 / f64::from(1u32 << k)));
            assert_eq!(s.relative_error > 0.04, k + 1 < r.steps.len(), "{r:?}");
        }
        // the result is the last network's, and its scene is streamed once
        assert_eq!(seen, vec![0]);
        assert_eq!(result.network.nodes, last.nodes);
        assert_eq!(result.accuracy.as_ref().unwrap().spacing, last.spacing);
        let SceneResult::Load(l) = &result.scenes[0] else {
            panic!()
        };
        let e = l.error_estimate.as_ref().unwrap();
        assert_eq!(e.relative_error, last.relative_error);
        assert_eq!(format!("scenes[0].{}", e.worst), last.worst);
    }

    #[test]
    fn a_target_the_limits_cannot_reach_ends_on_the_finest_network_and_says_so() {
        let limits = crate::job::Limits {
            max_nodes: 3000,
            ..Default::default()
        };
        // 256 nodes at a = 1/4, 2048 at 1/8: one halving within 3000
        let plan = crate::job::admit(&bar(1e-9), &limits).unwrap();
        let a = plan.accuracy.as_ref().unwrap();
        assert_eq!(a.refinement.as_ref().unwrap().levels, 1);
        // admission reserves what the finest network needs
        assert!(plan.estimate.nodes > 2000.0, "{:?}", plan.estimate.nodes);
        let result = crate::pipeline::run(&plan, &Control::silent(), &mut |_, _| {}, None).unwrap();
        let r = refinement(&result);
        assert_eq!(r.met, Some(false));
        assert_eq!(r.steps.len(), 2);
        assert!(r.note.as_ref().unwrap().contains("limits"), "{r:?}");
        assert_eq!(result.network.nodes, r.steps[1].nodes);
    }

    #[test]
    fn an_ensembles_error_adds_the_seeds_spread_to_the_mean_estimate() {
        let q = |name: &str, rel: f64, means: &[f64], halves: &[f64]| {
            json!({"name": name, "relative_error": {"mean": rel},
                   "value": means.iter().zip(halves).map(|(m, h)| json!({"mean": m, "ci95": [m - h, m + h]})).collect::<Vec<_>>()})
        };
        let s = json!({"quantities": [
            q("strain_energy", 0.01, &[2.0], &[0.1]),
            q("probes[0].displacement", 0.02, &[3.0, 4.0], &[0.0, 0.0]),
        ]});
        let (e, name) = ensemble_error(&s).unwrap();
        // 0.01 + 0.1 / 2 beats 0.02 + 0
        assert_eq!(name, "strain_energy");
        assert!((e - 0.06).abs() < 1e-12, "{e}");
        // a summary without the estimate has none
        assert_eq!(ensemble_error(&Value::Null), None);
    }
}
