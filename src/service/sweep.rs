//! Sweeps: one job template, some of its fields varied, one child job per
//! combination. This module is the pure part: reading a sweep, expanding it
//! into child specs, the collected table (each child's scalar results) and the
//! sweep's status from its children's. The scheduler queues the children
//! (`Scheduler::submit_sweep`); the HTTP layer shows the table.

use serde_json::{Map, Value};

use crate::error::{Error, Result};
use crate::service::store::Status;

/// Children one sweep may have.
pub const MAX_CHILDREN: usize = 1000;
/// Values one parameter may take.
const MAX_VALUES: usize = 1000;

/// How the parameters' values are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    /// Every combination (the first parameter varies slowest).
    Product,
    /// The i-th values together; every list has the same length.
    Zip,
}

/// A sweep as submitted, checked.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    pub name: Option<String>,
    pub template: Value,
    /// (dotted path, its values), in the order given.
    pub parameters: Vec<(String, Vec<Value>)>,
    pub combine: Combine,
}

fn invalid(field: &str, message: impl Into<String>) -> Error {
    Error::invalid(field, message)
}

/// The values of a range `{"from", "to", "step"}` or `{"from", "to",
/// "count"}` (both ends included; `count` values evenly spaced).
fn range(field: &str, r: &Map<String, Value>) -> Result<Vec<Value>> {
    for k in r.keys() {
        if !["from", "to", "step", "count"].contains(&k.as_str()) {
            return Err(invalid(
                &format!("{field}.{k}"),
                "unknown field: a range has from, to and step or count",
            ));
        }
    }
    let num = |k: &str| -> Result<f64> {
        r.get(k)
            .and_then(Value::as_f64)
            .filter(|v| v.is_finite())
            .ok_or_else(|| invalid(&format!("{field}.{k}"), "must be a finite number"))
    };
    let (from, to) = (num("from")?, num("to")?);
    let values: Vec<f64> = match (r.get("step"), r.get("count")) {
        (Some(_), None) => {
            let step = num("step")?;
            if step <= 0.0 {
                return Err(invalid(&format!("{field}.step"), "must be positive"));
            }
            if to < from {
                return Err(invalid(&format!("{field}.to"), "must be at least from"));
            }
            let n = ((to - from) / step + 1e-9).floor() + 1.0;
            if n > MAX_VALUES as f64 {
                return Err(invalid(
                    field,
                    format!("the range has {n} values; at most {MAX_VALUES}"),
                ));
            }
            (0..n as usize).map(|i| from + step * i as f64).collect()
        }
        (None, Some(c)) => {
            let n = c
                .as_u64()
                .filter(|n| (1..=MAX_VALUES as u64).contains(n))
                .ok_or_else(|| {
                    invalid(
                        &format!("{field}.count"),
                        format!("must be a whole number from 1 to {MAX_VALUES}"),
                    )
                })? as usize;
            if n == 1 {
                vec![from]
            } else {
                (0..n)
                    .map(|i| from + (to - from) * i as f64 / (n - 1) as f64)
                    .collect()
            }
        }
        _ => {
            return Err(invalid(
                field,
                "a range needs either step or count (not both)",
            ))
        }
    };
    // whole numbers stay integers (seeds, counts)
    let int = [from, to].iter().all(|v| v.fract() == 0.0)
        && r.get("step")
            .is_none_or(|s| s.as_f64().is_some_and(|s| s.fract() == 0.0))
        && r.get("count").is_none();
    // the round-off of a range through zero (-0.3 + 3 * 0.1) is zero
    let scale = from.abs().max(to.abs());
    Ok(values
        .into_iter()
        .map(|v| if v.abs() < 1e-12 * scale { 0.0 } else { v })
        .map(|v| {
            if int && v.abs() < 9.0e15 {
                Value::from(v.round() as i64)
            } else {
                // 12 significant digits: 1.3 + 0.1 * 2 is 1.5, not 1.5000000000000002
                Value::from(format!("{v:.11e}").parse::<f64>().unwrap_or(v))
            }
        })
        .collect())
}

/// A dotted path's segments: object keys, or array indices (`scenes.0.strain`,
/// or `scenes[0].strain` as the job's error fields write it).
fn segments(path: &str) -> Option<Vec<String>> {
    let dotted = path.replace('[', ".").replace(']', "");
    let s: Vec<String> = dotted.split('.').map(str::to_string).collect();
    (!path.is_empty() && s.iter().all(|x| !x.is_empty())).then_some(s)
}

/// Set `path` in `v` to `value`: every segment but the last must exist (an
/// object key, or an index into an array); the last may add an object key.
pub fn set_path(v: &mut Value, path: &str, value: Value) -> std::result::Result<(), String> {
    let segs = segments(path).ok_or("a path is dot-separated names, e.g. network.seed")?;
    let mut cur = v;
    for (i, seg) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        cur = match cur {
            Value::Object(m) => {
                if last {
                    m.insert(seg.clone(), value);
                    return Ok(());
                }
                m.get_mut(seg.as_str())
                    .ok_or_else(|| format!("the template has no {}", segs[..=i].join(".")))?
            }
            Value::Array(a) => {
                let k: usize = seg.parse().map_err(|_| {
                    format!("{} is a list: index it by number", segs[..i].join("."))
                })?;
                let len = a.len();
                let slot = a
                    .get_mut(k)
                    .ok_or_else(|| format!("{} has {len} entries", segs[..i].join(".")))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => {
                return Err(format!(
                    "{} is not an object or a list",
                    segs[..i].join(".")
                ))
            }
        };
    }
    Ok(())
}

/// A job error placed in the sweep's template: its field under `template.`,
/// `note` (which child) after its message. A malformed job is the
/// template's fault, which parsed as JSON: invalid.
pub fn in_template(e: Error, note: &str) -> Error {
    let field = |f: String| format!("template.{f}");
    let message = |m: String| format!("{m}{note}");
    match e {
        Error::Schema {
            field: f,
            message: m,
        } => Error::Schema {
            field: field(f),
            message: message(m),
        },
        Error::Invalid {
            field: f,
            message: m,
        }
        | Error::Malformed {
            field: f,
            message: m,
        } => Error::Invalid {
            field: field(f),
            message: message(m),
        },
        Error::TooBig {
            field: f,
            message: m,
            estimate,
            limit,
        } => Error::TooBig {
            field: field(f),
            message: message(m),
            estimate,
            limit,
        },
        other => other,
    }
}

impl SweepSpec {
    /// Read a sweep: `{"name"?, "template", "parameters", "combine"?}`.
    pub fn parse(text: &str) -> Result<SweepSpec> {
        let v: Value = serde_json::from_str(text).map_err(|e| Error::Malformed {
            field: String::new(),
            message: format!("the sweep is not JSON: {e}"),
        })?;
        let Value::Object(m) = v else {
            return Err(invalid(
                "",
                "a sweep is an object with template and parameters",
            ));
        };
        for k in m.keys() {
            if !["name", "template", "parameters", "combine", "$schema"].contains(&k.as_str()) {
                return Err(invalid(
                    k,
                    "unknown field: a sweep has name, template, parameters and combine",
                ));
            }
        }
        let name = match m.get("name") {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) if (1..=200).contains(&s.chars().count()) => Some(s.clone()),
            Some(_) => return Err(invalid("name", "must be a string of 1 to 200 characters")),
        };
        let template = match m.get("template") {
            Some(t @ Value::Object(_)) => t.clone(),
            _ => return Err(invalid("template", "must be a job (an object)")),
        };
        // absent or null: the default
        let combine = match m.get("combine") {
            None | Some(Value::Null) => Combine::Product,
            Some(Value::String(s)) if s == "product" => Combine::Product,
            Some(Value::String(s)) if s == "zip" => Combine::Zip,
            Some(_) => return Err(invalid("combine", "must be product or zip")),
        };
        let Some(Value::Object(p)) = m.get("parameters") else {
            return Err(invalid(
                "parameters",
                "must be an object: each field path to its values, e.g. {\"network.seed\": [1, 2]}",
            ));
        };
        if p.is_empty() {
            return Err(invalid("parameters", "must vary at least one field"));
        }
        if p.len() > 16 {
            return Err(invalid("parameters", "at most 16 fields may vary"));
        }
        let mut parameters = Vec::new();
        for (path, values) in p {
            let field = format!("parameters.{path}");
            if segments(path).is_none() || path.len() > 200 {
                return Err(invalid(
                    &field,
                    "a field path is dot-separated names or list indices, e.g. network.seed or scenes.0.strain",
                ));
            }
            if parameters
                .iter()
                .any(|(q, _): &(String, Vec<Value>)| segments(q) == segments(path))
            {
                return Err(invalid(&field, "names the same field as another parameter"));
            }
            let values = match values {
                Value::Array(a) if !a.is_empty() && a.len() <= MAX_VALUES => a.clone(),
                Value::Array(_) => {
                    return Err(invalid(
                        &field,
                        format!("a list of 1 to {MAX_VALUES} values"),
                    ))
                }
                Value::Object(r) => range(&field, r)?,
                _ => {
                    return Err(invalid(
                        &field,
                        "must be a list of values or a range {from, to, step | count}",
                    ))
                }
            };
            // every value must fit the template
            let mut probe = template.clone();
            set_path(&mut probe, path, values[0].clone()).map_err(|m| invalid(&field, m))?;
            parameters.push((path.clone(), values));
        }
        let spec = SweepSpec {
            name,
            template,
            parameters,
            combine,
        };
        let n = spec.count()?;
        if n > MAX_CHILDREN {
            return Err(invalid(
                "parameters",
                format!("the sweep has {n} children; at most {MAX_CHILDREN}"),
            ));
        }
        // the template is a job: with the first values set it must follow the
        // job's schema (a field no parameter sets, such as its name, is
        // checked here and not only as each child's)
        let mut probe = spec.template.clone();
        for (path, values) in &spec.parameters {
            set_path(&mut probe, path, values[0].clone())
                .map_err(|m| invalid(&format!("parameters.{path}"), m))?;
        }
        crate::job::parse::parse(&probe.to_string()).map_err(|e| in_template(e, ""))?;
        Ok(spec)
    }

    /// How many children the sweep has.
    fn count(&self) -> Result<usize> {
        match self.combine {
            Combine::Product => Ok(self
                .parameters
                .iter()
                .map(|(_, v)| v.len())
                .try_fold(1usize, |a, n| a.checked_mul(n))
                .unwrap_or(usize::MAX)),
            Combine::Zip => {
                let n = self.parameters[0].1.len();
                for (path, v) in &self.parameters {
                    if v.len() != n {
                        return Err(invalid(
                            &format!("parameters.{path}"),
                            format!(
                                "zip needs lists of one length: {} has {n} values, {path} has {}",
                                self.parameters[0].0,
                                v.len()
                            ),
                        ));
                    }
                }
                Ok(n)
            }
        }
    }

    /// The children: each one's values of the parameters (in order) and its
    /// job, the template with them set. A child's name is the sweep's (or
    /// its own, from the template or a swept `name`) with its index.
    pub fn expand(&self) -> Result<Vec<(Map<String, Value>, Value)>> {
        let n = self.count()?;
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let mut params = Map::new();
            let mut rest = i;
            // product: the last parameter varies fastest
            let picks: Vec<usize> = match self.combine {
                Combine::Zip => vec![i; self.parameters.len()],
                Combine::Product => {
                    let mut p = vec![0; self.parameters.len()];
                    for (k, (_, v)) in self.parameters.iter().enumerate().rev() {
                        p[k] = rest % v.len();
                        rest /= v.len();
                    }
                    p
                }
            };
            let mut job = self.template.clone();
            for ((path, values), &k) in self.parameters.iter().zip(&picks) {
                set_path(&mut job, path, values[k].clone())
                    .map_err(|m| invalid(&format!("parameters.{path}"), m))?;
                params.insert(path.clone(), values[k].clone());
            }
            // the sweep's name, else the child's own (a swept one included)
            let base = self
                .name
                .clone()
                .or_else(|| job.get("name").and_then(Value::as_str).map(String::from));
            if let (Some(b), Value::Object(m)) = (&base, &mut job) {
                // a name holds 200 characters: the index is kept whole
                let tag = format!(" [{i}]");
                let keep = 200 - tag.chars().count();
                let name: String = b.chars().take(keep).chain(tag.chars()).collect();
                m.insert("name".into(), Value::String(name));
            }
            out.push((params, job));
        }
        Ok(out)
    }
}

/// A child's scalar results: every finite number in its result by dotted
/// path, descending into lists of at most 16 objects (the scenes) but not
/// into longer lists or lists of numbers (profiles, samples, breaks), nor
/// into the artifact list.
pub fn scalars(result: &Value) -> Vec<(String, f64)> {
    fn walk(v: &Value, path: &str, out: &mut Vec<(String, f64)>) {
        let join = |k: &str| {
            if path.is_empty() {
                k.to_string()
            } else {
                format!("{path}.{k}")
            }
        };
        match v {
            Value::Number(n) => {
                if let Some(x) = n.as_f64().filter(|x| x.is_finite()) {
                    out.push((path.to_string(), x));
                }
            }
            Value::Object(m) => {
                for (k, x) in m {
                    if path.is_empty() && k == "artifacts" {
                        continue;
                    }
                    walk(x, &join(k), out);
                }
            }
            Value::Array(a) if a.len() <= 16 && a.iter().all(Value::is_object) => {
                for (i, x) in a.iter().enumerate() {
                    walk(x, &join(&i.to_string()), out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(result, "", &mut out);
    out
}

/// A sweep's status from its children's: `queued` while all wait,
/// `running` while some run or wait, and once all have ended: `succeeded`
/// if all did, `failed` if any failed, else `canceled`.
pub fn status(children: &[Status]) -> Status {
    if children.iter().all(|s| *s == Status::Queued) {
        Status::Queued
    } else if children.iter().any(|s| !s.is_terminal()) {
        Status::Running
    } else if children.iter().all(|s| *s == Status::Succeeded) {
        Status::Succeeded
    } else if children.contains(&Status::Failed) {
        Status::Failed
    } else {
        Status::Canceled
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A job: a small random network under uniaxial strain.
    fn template() -> Value {
        json!({"name": "t", "network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
            "density": 1.29, "seed": 1}, "shape": {"kind": "box", "size": [6, 6, 6]},
            "material": {"spring_constant": 1}, "scenes": [{"kind": "uniaxial", "strain": 0.001}]})
    }

    #[test]
    fn a_product_and_a_zip_expand_in_order() {
        let t = template();
        let s = json!({"template": t, "parameters": {"network.max_distance": [1.3, 1.5, 1.7],
            "network.seed": {"from": 1, "to": 2, "step": 1}}});
        let spec = SweepSpec::parse(&s.to_string()).unwrap();
        let kids = spec.expand().unwrap();
        assert_eq!(kids.len(), 6);
        assert_eq!(kids[1].0["network.max_distance"], json!(1.3));
        assert_eq!(kids[1].0["network.seed"], json!(2));
        assert_eq!(kids[5].1["network"]["max_distance"], json!(1.7));
        assert_eq!(kids[5].1["name"], json!("t [5]"));
        let z = json!({"template": t, "combine": "zip", "parameters": {
            "scenes.0.strain": {"from": 0.001, "to": 0.003, "count": 3}, "network.seed": [4, 5, 6]}});
        let kids = SweepSpec::parse(&z.to_string()).unwrap().expand().unwrap();
        assert_eq!(kids.len(), 3);
        assert_eq!(kids[2].1["scenes"][0]["strain"], json!(0.003));
        assert_eq!(kids[2].1["network"]["seed"], json!(6));
        let r = json!({"template": t, "parameters": {"network.max_distance": {"from": 1.3, "to": 1.8, "step": 0.1}}});
        let kids = SweepSpec::parse(&r.to_string()).unwrap().expand().unwrap();
        let v: Vec<f64> = kids
            .iter()
            .map(|k| k.0["network.max_distance"].as_f64().unwrap())
            .collect();
        assert_eq!(v, [1.3, 1.4, 1.5, 1.6, 1.7, 1.8]);
        // a range through zero meets it
        let z = json!({"template": t, "parameters": {"scenes.0.strain": {"from": -0.03, "to": 0.03, "step": 0.01}}});
        let kids = SweepSpec::parse(&z.to_string()).unwrap().expand().unwrap();
        assert_eq!(kids[3].0["scenes.0.strain"], json!(0.0));
        // a long name keeps the child's index
        let long =
            json!({"name": "n".repeat(200), "template": t, "parameters": {"network.seed": [1, 2]}});
        let kids = SweepSpec::parse(&long.to_string())
            .unwrap()
            .expand()
            .unwrap();
        let name = kids[1].1["name"].as_str().unwrap();
        assert!(
            name.ends_with(" [1]") && name.chars().count() == 200,
            "{name}"
        );
        // an index in brackets, as the job's error fields write it
        let b = json!({"template": t, "parameters": {"scenes[0].strain": [0.002]}});
        let kids = SweepSpec::parse(&b.to_string()).unwrap().expand().unwrap();
        assert_eq!(kids[0].1["scenes"][0]["strain"], json!(0.002));
    }

    #[test]
    fn a_null_combine_is_the_default_product() {
        let t = template();
        let parameters = json!({"network.max_distance": [1.3, 1.5], "network.seed": [1, 2]});
        let null = json!({"template": t, "parameters": parameters, "combine": null});
        let absent = json!({"template": t, "parameters": parameters});
        let spec = SweepSpec::parse(&null.to_string()).unwrap();
        assert_eq!(spec.combine, Combine::Product);
        assert_eq!(
            spec.expand().unwrap(),
            SweepSpec::parse(&absent.to_string())
                .unwrap()
                .expand()
                .unwrap()
        );
        for bad in [json!("Zip"), json!(1), json!(["zip"])] {
            let s = json!({"template": t, "parameters": parameters, "combine": bad});
            let e = SweepSpec::parse(&s.to_string()).unwrap_err();
            assert_eq!(e.field(), Some("combine"), "{e}");
        }
    }

    #[test]
    fn bad_sweeps_name_the_field() {
        let t = template();
        let mut long = t.clone();
        long["name"] = json!("n".repeat(201));
        for (s, field) in [
            (json!({"template": t, "parameters": {}}), "parameters"),
            (
                json!({"template": t, "parameters": {"network.x.y": [1]}}),
                "parameters.network.x.y",
            ),
            (
                json!({"template": t, "parameters": {"scenes.3.strain": [1]}}),
                "parameters.scenes.3.strain",
            ),
            (
                json!({"template": t, "parameters": {"network.seed": []}}),
                "parameters.network.seed",
            ),
            (
                json!({"template": t, "parameters": {"network.seed": {"from": 1, "to": 0, "step": 1}}}),
                "parameters.network.seed.to",
            ),
            (
                json!({"template": t, "parameters": {"network.seed": {"from": 0, "to": 1e9, "step": 1}}}),
                "parameters.network.seed",
            ),
            (
                json!({"template": t, "combine": "zip", "parameters": {"network.seed": [1, 2], "network.kind": [1]}}),
                "parameters.network.kind",
            ),
            (
                json!({"template": 3, "parameters": {"network.seed": [1]}}),
                "template",
            ),
            (
                json!({"template": t, "parameters": {"network.seed": [1]}, "extra": 1}),
                "extra",
            ),
            (
                json!({"template": t, "parameters": {"scenes.0.strain": [0.1], "scenes[0].strain": [0.2]}}),
                "parameters.scenes[0].strain",
            ),
            // the template is a job: what no parameter sets follows its schema
            (
                json!({"template": long, "parameters": {"network.seed": [1]}}),
                "template.name",
            ),
            (
                json!({"template": t, "parameters": {"network.seed": ["one"]}}),
                "template.network.seed",
            ),
        ] {
            let e = SweepSpec::parse(&s.to_string()).unwrap_err();
            assert_eq!(e.field(), Some(field), "{s}: {e}");
        }
    }

    #[test]
    fn scalars_skip_long_lists_and_statuses_combine() {
        let r = json!({"network": {"nodes": 10}, "scenes": [{"e": 1.5, "profile": [1, 2, 3]}],
            "artifacts": [{"bytes": 3}]});
        assert_eq!(
            scalars(&r),
            vec![
                ("network.nodes".to_string(), 10.0),
                ("scenes.0.e".to_string(), 1.5)
            ]
        );
        use Status::*;
        assert_eq!(status(&[Queued, Queued]), Queued);
        assert_eq!(status(&[Queued, Succeeded]), Running);
        assert_eq!(status(&[Succeeded, Succeeded]), Succeeded);
        assert_eq!(status(&[Succeeded, Canceled]), Canceled);
        assert_eq!(status(&[Failed, Canceled]), Failed);
    }
}
