//! Admission's check of a job against its schema: the rules the schema states
//! that serde does not enforce by itself (numeric ranges, array lengths,
//! string enums and lengths, `contains`), each refused with the field's path.
//! Written here rather than with a JSON Schema validator crate because those
//! report a failed `oneOf` at the enclosing object ("not valid under any of the
//! schemas") instead of naming the field; here the `kind` discriminator picks
//! the branch, as the job's reader does. The tests check it against such a
//! crate (tests/admission.rs, tests/contract.rs).

use serde_json::{Map, Value};

use super::base_defs;
use crate::error::{Error, Result};
use crate::job::tagged::join;

/// Check a job (already read by serde, so of the right types and fields)
/// against the bounds its schema states.
pub fn check(job: &Value) -> Result<()> {
    let defs = base_defs();
    walk(defs, &defs["Job"], job, "")
}

fn resolve<'a>(defs: &'a Map<String, Value>, node: &'a Value) -> &'a Value {
    match node.get("$ref").and_then(Value::as_str) {
        Some(r) => {
            let name = r.rsplit('/').next().unwrap_or(r);
            defs.get(name).unwrap_or(node)
        }
        None => node,
    }
}

/// Does the node's `type` admit the value's JSON type?
fn admits(defs: &Map<String, Value>, node: &Value, v: &Value) -> bool {
    let node = resolve(defs, node);
    let kind = |t: &str| match t {
        "null" => v.is_null(),
        "boolean" => v.is_boolean(),
        "integer" => v.is_u64() || v.is_i64(),
        "number" => v.is_number(),
        "string" => v.is_string(),
        "array" => v.is_array(),
        "object" => v.is_object(),
        _ => true,
    };
    match node.get("type") {
        Some(Value::String(t)) => kind(t),
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).any(kind),
        _ => true,
    }
}

fn walk(defs: &Map<String, Value>, node: &Value, v: &Value, path: &str) -> Result<()> {
    let node = resolve(defs, node);
    if v.is_null() {
        return Ok(());
    }
    if let Some(branches) = node.get("oneOf").and_then(Value::as_array) {
        if let Some(prop) = node
            .pointer("/discriminator/propertyName")
            .and_then(Value::as_str)
        {
            let tag = v.get(prop).and_then(Value::as_str).unwrap_or_default();
            if let Some(target) = node
                .pointer("/discriminator/mapping")
                .and_then(|m| m.get(tag))
            {
                let target = Value::Object(Map::from_iter([("$ref".into(), target.clone())]));
                return walk(defs, &target, v, path);
            }
            return Ok(()); // an unknown kind: serde refused it already
        }
        // a value passes when one branch its type admits passes; the node's
        // own keywords apply as well
        let mut why = Vec::new();
        let mut passed = false;
        let mut only = None;
        for b in branches.iter().filter(|b| admits(defs, b, v)) {
            match walk(defs, b, v, path) {
                Ok(()) => {
                    passed = true;
                    break;
                }
                Err(e) => {
                    why.push(e.message());
                    only = Some(e);
                }
            }
        }
        // one branch took the value (an optional object's): its own error,
        // with the deeper field it names
        if !passed && why.len() == 1 {
            return Err(only.expect("one error"));
        }
        if !passed && !why.is_empty() {
            let field = if path.is_empty() { "job" } else { path };
            return Err(Error::schema(field, why.join("; or ")));
        }
    }
    let field = if path.is_empty() { "job" } else { path };
    let fail = |why: String| Err(Error::schema(field, why));
    if let Some(allowed) = node.get("enum").and_then(Value::as_array) {
        if !allowed.contains(v) {
            let names: Vec<String> = allowed.iter().map(|a| a.to_string()).collect();
            return fail(format!("must be one of {}, got {v}", names.join(", ")));
        }
    }
    if let Some(x) = v.as_f64() {
        let bound = |k: &str| node.get(k).and_then(Value::as_f64);
        if let Some(m) = bound("exclusiveMinimum") {
            if x <= m {
                return fail(if m == 0.0 {
                    format!("must be positive, got {v}")
                } else {
                    format!("must be greater than {m}, got {v}")
                });
            }
        }
        if let Some(m) = bound("minimum") {
            if x < m {
                return fail(format!("must be at least {m}, got {v}"));
            }
        }
        if let Some(m) = bound("exclusiveMaximum") {
            if x >= m {
                return fail(format!("must be less than {m}, got {v}"));
            }
        }
        if let Some(m) = bound("maximum") {
            if x > m {
                return fail(format!("must be at most {m}, got {v}"));
            }
        }
    }
    if let Some(s) = v.as_str() {
        let len = s.chars().count() as u64;
        if let Some(m) = node.get("maxLength").and_then(Value::as_u64) {
            if len > m {
                return fail(format!("must be at most {m} characters, got {len}"));
            }
        }
        if let Some(m) = node.get("minLength").and_then(Value::as_u64) {
            if len < m {
                return fail(format!("must be at least {m} characters, got {len}"));
            }
        }
    }
    if let Value::Array(items) = v {
        let n = items.len() as u64;
        let (lo, hi) = (
            node.get("minItems").and_then(Value::as_u64),
            node.get("maxItems").and_then(Value::as_u64),
        );
        match (lo, hi) {
            (Some(a), Some(b)) if a == b && n != a => {
                return fail(format!("must have exactly {a} items, got {n}"))
            }
            (Some(a), _) if n < a => return fail(format!("must have at least {a} items, got {n}")),
            (_, Some(b)) if n > b => return fail(format!("must have at most {b} items, got {n}")),
            _ => {}
        }
        if let Some(wanted) = node.get("contains") {
            if !items.iter().any(|x| walk(defs, wanted, x, path).is_ok()) {
                return fail("must have a non-zero item".to_string());
            }
        }
        if let Some(each) = node.get("items") {
            for (i, x) in items.iter().enumerate() {
                walk(defs, each, x, &format!("{path}[{i}]"))?;
            }
        }
    }
    if let (Some(Value::Object(props)), Value::Object(obj)) = (node.get("properties"), v) {
        for (k, x) in obj {
            if let Some(sub) = props.get(k) {
                walk(defs, sub, x, &join(path, k))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::schema::document;
    use crate::job::Limits;
    use serde_json::json;

    fn refused(job: Value) -> (String, String) {
        match check(&job) {
            Err(Error::Schema { field, message }) => (field, message),
            other => panic!("expected a schema error, got {other:?}"),
        }
    }

    fn job(scene: Value) -> Value {
        json!({"network": {"kind": "cubic", "spacing": 1},
               "shape": {"kind": "sphere", "radius": 3},
               "material": {"youngs_modulus": 1}, "scenes": [scene]})
    }

    #[test]
    fn bounds_are_named_by_their_path() {
        let mut j = job(json!({"kind": "moduli"}));
        j["shape"]["radius"] = json!(0);
        assert_eq!(refused(j).0, "shape.radius");
        let (f, m) = refused(job(json!({"kind": "drying", "shrinkage": 0.7})));
        assert_eq!(f, "scenes[0].shrinkage");
        assert!(m.contains("at most 0.5"), "{m}");
        let (f, _) = refused(job(json!({"kind": "uniaxial", "axis": "w"})));
        assert_eq!(f, "scenes[0].axis");
        let mut j = job(json!({"kind": "moduli"}));
        j["network"] = json!({"kind": "triangular", "spacing": 1, "angular": -1});
        assert_eq!(refused(j).0, "network.angular");
        let mut j = job(json!({"kind": "moduli"}));
        j["shape"] = json!({"kind": "box", "size": [1, 0, 1]});
        assert_eq!(refused(j).0, "shape.size[1]");
    }

    #[test]
    fn nulls_defaults_and_auto_pass() {
        let mut j = job(json!({"kind": "point_force", "radius": null}));
        j["network"] = json!({"kind": "triangular", "spacing": 1, "angular": "auto"});
        check(&j).unwrap();
    }

    #[test]
    fn the_document_states_the_limits_and_points_at_its_own_defs() {
        let doc = document(&Limits::default());
        let text = doc.to_string();
        assert!(!text.contains("#/components/"), "{text}");
        assert_eq!(doc["properties"]["scenes"]["maxItems"], 16);
        assert_eq!(
            doc["$defs"]["DryingSpec"]["properties"]["steps"]["maximum"],
            1_000_000
        );
    }
}
