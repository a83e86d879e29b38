//! Ensembles (`network.seeds`): the job runs once per seed, one member after
//! the other (the memory of one), and every number of the results is
//! summarised over the members as mean, standard deviation and a 95%
//! interval for the mean (Student's t). The first member's result stays the
//! job's main result (its files are the ones written); `ensemble` holds the
//! summary.

use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::job::plan::Plan;
use crate::pipeline::calibrate::CellCache;
use crate::pipeline::run::{run_one, JobResult};
use crate::scenes::SceneResult;

/// The ensemble's summary, as the result reports it. Members with
/// neighbouring seeds share calibration cells (a random network's
/// homogenized calibration measures seeds seed+1..seed+4): the calibration
/// is a property of the statistics, and its own uncertainty is reported with
/// it; the spread here is the networks'. Scene seeds (a drying scene's
/// thresholds) are the job's; each member's springs draw their own.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EnsembleReport {
    /// The members' seeds, in the order they ran.
    pub seeds: Vec<u64>,
    /// The members' network statistics, calibrations and scene results,
    /// each number replaced by `{mean, std, ci95: [low, high], values}`
    /// (arrays of the same length element by element, so the cantilever
    /// profile becomes a band: deflection mean +- std at each point).
    pub network: Value,
    pub material: Value,
    pub scenes: Vec<Value>,
}

/// Run every member of the ensemble. Progress reports carry `member`,
/// `members` and the member's `scenes_done` among their figures; `on_scene`
/// sees the first member's scenes.
pub fn run(
    plan: &Plan,
    ctl: &Control,
    on_scene: &mut dyn FnMut(usize, &SceneResult),
    artifacts: Option<&std::path::Path>,
    cells: Option<&CellCache>,
) -> Result<JobResult> {
    let t0 = std::time::Instant::now();
    let local = CellCache::default();
    let cells = cells.unwrap_or(&local);
    let n = plan.seeds.len();
    // the first member's whole result, and every member's summary input
    // (long lists cut to their length, so that n members with a long
    // profile or many samples do not hold n copies of them)
    let mut first: Option<JobResult> = None;
    let mut members: Vec<[Value; 3]> = Vec::with_capacity(n);
    for (m, &seed) in plan.seeds.iter().enumerate() {
        ctl.check()?;
        let member = plan.for_seed(seed);
        let done = std::cell::Cell::new(0usize);
        let forward = |p: &Progress| {
            let mut detail: Vec<(&str, f64)> = p.detail.to_vec();
            detail.push(("member", m as f64));
            detail.push(("members", n as f64));
            detail.push(("scenes_done", done.get() as f64));
            ctl.milestone(Progress {
                detail: &detail,
                ..p.clone()
            });
        };
        let inner = Control::new(&forward, ctl.flag());
        let mut counted = |i: usize, s: &SceneResult| {
            done.set(i + 1);
            if m == 0 {
                on_scene(i, s);
            }
        };
        let dir = if m == 0 { artifacts } else { None };
        let r = run_one(&member, &inner, &mut counted, dir, Some(cells))?;
        members.push([
            cut(json!(r.network)),
            cut(json!(r.material)),
            cut(json!(r.scenes)),
        ]);
        if m == 0 {
            first = Some(r);
        }
    }
    let field = |k: usize| -> Vec<Value> { members.iter().map(|m| m[k].clone()).collect() };
    let scenes = summarise(&field(2));
    let report = EnsembleReport {
        seeds: plan.seeds.clone(),
        network: summarise(&field(0)),
        material: summarise(&field(1)),
        scenes: match scenes {
            Value::Array(a) => a,
            _ => Vec::new(),
        },
    };
    let mut first = first.ok_or_else(|| Error::failed("ensemble", "no member ran"))?;
    first.ensemble = Some(report);
    first.timings.total = t0.elapsed().as_secs_f64();
    Ok(first)
}

/// Longest list a member's summary keeps; a longer one is summarised by its
/// length alone.
pub const MAX_LIST: usize = 4096;

/// `v` with every list longer than [`MAX_LIST`] replaced by `{"length": n}`.
fn cut(v: Value) -> Value {
    match v {
        Value::Array(a) if a.len() > MAX_LIST => json!({ "length": a.len() }),
        Value::Array(a) => Value::Array(a.into_iter().map(cut).collect()),
        Value::Object(o) => Value::Object(o.into_iter().map(|(k, v)| (k, cut(v))).collect()),
        v => v,
    }
}

/// Two-sided 95% Student t quantiles for 1..=30 degrees of freedom.
const T95: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// Mean, sample standard deviation and the 95% interval of the mean.
pub fn statistics(x: &[f64]) -> (f64, f64, [f64; 2]) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, 0.0, [mean, mean]);
    }
    let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let t = T95.get(x.len() - 2).copied().unwrap_or(1.96);
    let half = t * std / n.sqrt();
    (mean, std, [mean - half, mean + half])
}

/// The members' values of one field, summarised (module docs): numbers by
/// their statistics, objects key by key, arrays of one length element by
/// element; anything else is kept when all members agree, else listed.
pub fn summarise(values: &[Value]) -> Value {
    if values.iter().all(Value::is_number) {
        let x: Vec<f64> = values.iter().filter_map(Value::as_f64).collect();
        let (mean, std, ci) = statistics(&x);
        return json!({"mean": mean, "std": std, "ci95": ci, "values": x});
    }
    if let Some(objects) = values
        .iter()
        .map(Value::as_object)
        .collect::<Option<Vec<_>>>()
    {
        let mut keys: Vec<&String> = Vec::new();
        for o in &objects {
            for k in o.keys() {
                if !keys.contains(&k) {
                    keys.push(k);
                }
            }
        }
        let mut out = Map::new();
        for k in keys {
            let of: Vec<Value> = objects.iter().filter_map(|o| o.get(k)).cloned().collect();
            out.insert(k.clone(), summarise(&of));
        }
        return Value::Object(out);
    }
    if let Some(arrays) = values
        .iter()
        .map(Value::as_array)
        .collect::<Option<Vec<_>>>()
    {
        let len = arrays[0].len();
        if arrays.iter().all(|a| a.len() == len) {
            return Value::Array(
                (0..len)
                    .map(|i| summarise(&arrays.iter().map(|a| a[i].clone()).collect::<Vec<_>>()))
                    .collect(),
            );
        }
    }
    if values.windows(2).all(|w| w[0] == w[1]) {
        return values[0].clone();
    }
    json!({ "values": values })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_get_mean_std_and_a_student_interval() {
        let (m, s, ci) = statistics(&[1.0, 2.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((s - 1.0).abs() < 1e-12);
        let half = 4.303 / 3f64.sqrt();
        assert!((ci[0] - (2.0 - half)).abs() < 1e-12 && (ci[1] - (2.0 + half)).abs() < 1e-12);
    }

    #[test]
    fn objects_and_arrays_are_summarised_field_by_field() {
        let v = summarise(&[
            json!({"e": 1.0, "axis": "x", "p": [{"y": 1.0}, {"y": 3.0}], "n": [1, 2]}),
            json!({"e": 3.0, "axis": "x", "p": [{"y": 3.0}, {"y": 5.0}], "n": [1]}),
        ]);
        assert_eq!(v["e"]["mean"], 2.0);
        assert_eq!(v["axis"], "x");
        assert_eq!(v["p"][1]["y"]["mean"], 4.0);
        assert_eq!(v["p"][1]["y"]["std"], 2f64.sqrt());
        assert_eq!(v["n"]["values"], json!([[1, 2], [1]]));
    }
}
