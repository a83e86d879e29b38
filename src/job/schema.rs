//! The job's JSON Schema, derived from the job types (`spec.rs` and the scene
//! specs, `#[derive(ToSchema)]`), and admission's check of a job against it.
//!
//! - [`components`]: the named schemas (`Job`, `CubicSpec`, ...), as the
//!   OpenAPI document embeds them.
//! - [`document`]: the stand-alone JSON Schema (draft 2020-12) of a job,
//!   `api/job.schema.json`, with the server's limits as maxima.
//! - [`check`]: the rules the schema states that serde does not enforce by
//!   itself (numeric ranges, array lengths, string enums and lengths), each
//!   refused with the field's path. Written here rather than with a JSON Schema
//!   validator crate because those report a failed `oneOf` at the enclosing
//!   object ("not valid under any of the schemas") instead of naming the field;
//!   here the `kind` discriminator picks the branch, as the job's reader does.

use std::sync::OnceLock;

use serde_json::{Map, Value};
use utoipa::openapi::schema::{Object, ObjectBuilder, Schema, Type};
use utoipa::openapi::RefOr;
use utoipa::{PartialSchema, ToSchema};

use crate::error::{Error, Result};
use crate::job::limits::Limits;
use crate::job::spec::Job;
use crate::job::tagged::join;

/// Where the components live in the OpenAPI document.
const OPENAPI_REFS: &str = "#/components/schemas/";
/// Where they live in the stand-alone JSON Schema.
const SCHEMA_REFS: &str = "#/$defs/";

/// A string that takes one of `values` (default `default`).
pub fn string_enum(values: &[&str], default: &str, description: &str) -> Object {
    ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some(values.iter().copied()))
        .default(Some(Value::from(default)))
        .description(Some(description))
        .build()
}

/// The job's named schemas, `Job` first, each once.
pub fn components() -> Vec<(String, RefOr<Schema>)> {
    let mut all = vec![(Job::name().into_owned(), Job::schema())];
    Job::schemas(&mut all);
    let mut seen = std::collections::HashSet::new();
    all.retain(|(name, _)| seen.insert(name.clone()));
    all
}

/// The components as JSON, by name, before any limit is applied.
fn base_defs() -> &'static Map<String, Value> {
    static DEFS: OnceLock<Map<String, Value>> = OnceLock::new();
    DEFS.get_or_init(|| {
        components()
            .into_iter()
            .map(|(name, s)| {
                let mut v = serde_json::to_value(s).expect("a schema is JSON");
                integers_bounded(&mut v);
                (name, v)
            })
            .collect()
    })
}

/// Largest integer a job may hold where no other bound applies: 2^53 - 1, the
/// largest that every JSON reader keeps exactly.
pub const MAX_INTEGER: u64 = (1 << 53) - 1;

/// Give every integer without an upper bound the bound [`MAX_INTEGER`], so
/// that the schema states what the reader accepts (a larger number does not
/// fit the Rust integer it is read into).
fn integers_bounded(v: &mut Value) {
    match v {
        Value::Object(o) => {
            let integer = match o.get("type") {
                Some(Value::String(t)) => t == "integer",
                Some(Value::Array(ts)) => ts.iter().any(|t| t == "integer"),
                _ => false,
            };
            if integer && !o.contains_key("maximum") {
                o.insert("maximum".into(), Value::from(MAX_INTEGER));
            }
            o.values_mut().for_each(integers_bounded);
        }
        Value::Array(a) => a.iter_mut().for_each(integers_bounded),
        _ => {}
    }
}

/// The per-field limits of a server, as the maxima its schema states. The
/// limits are checked by [`Limits::check_work`] (422 `job_too_big`); here they
/// are published so that a client sees them.
pub fn apply_limits(defs: &mut Map<String, Value>, limits: &Limits) {
    let set = |defs: &mut Map<String, Value>, component: &str, field: &str, key: &str, v: u64| {
        let prop = defs
            .get_mut(component)
            .and_then(|c| c.pointer_mut(&format!("/properties/{field}")))
            .unwrap_or_else(|| panic!("the job schema has {component}.{field}"));
        prop[key] = Value::from(v);
        // a default above this server's limit is refused: not a default here
        if prop
            .get("default")
            .and_then(Value::as_u64)
            .is_some_and(|d| d > v)
        {
            if let Some(o) = prop.as_object_mut() {
                o.remove("default");
            }
        }
    };
    set(defs, "Job", "scenes", "maxItems", limits.max_scenes);
    set(defs, "DryingSpec", "steps", "maximum", limits.max_steps);
    set(
        defs,
        "DryingSpec",
        "max_breaks",
        "maximum",
        limits.max_breaks,
    );
    set(
        defs,
        "CantileverSpec",
        "samples",
        "maximum",
        limits.max_samples,
    );
    set(
        defs,
        "PointForceSpec",
        "samples",
        "maximum",
        limits.max_samples,
    );
    set(defs, "HomogenizeSpec", "cells", "maximum", limits.max_cells);
    set(
        defs,
        "SolverOptions",
        "max_iterations",
        "maximum",
        limits.max_iterations,
    );
}

/// The components as JSON with a server's limits, for the OpenAPI document.
pub fn components_json(limits: &Limits) -> Map<String, Value> {
    let mut defs = base_defs().clone();
    apply_limits(&mut defs, limits);
    defs
}

/// The stand-alone JSON Schema of a job (`api/job.schema.json`).
pub fn document(limits: &Limits) -> Value {
    let mut defs = components_json(limits);
    let Some(Value::Object(root)) = defs.shift_remove("Job") else {
        unreachable!("the job schema has Job")
    };
    let mut doc = Map::new();
    doc.insert(
        "$schema".into(),
        "https://json-schema.org/draft/2020-12/schema".into(),
    );
    doc.insert("title".into(), "msm job".into());
    doc.extend(root);
    doc.insert("$defs".into(), Value::Object(defs));
    let mut doc = Value::Object(doc);
    rewrite_refs(&mut doc);
    doc
}

/// The field reference of api/job-format.md: one table per object of the
/// schema, `Job` first, generated from the same components (a test checks that
/// the committed guide holds exactly this text).
pub fn markdown(limits: &Limits) -> String {
    let defs = components_json(limits);
    let mut out = String::new();
    for (name, def) in &defs {
        let Some(Value::Object(props)) = def.get("properties") else {
            continue;
        };
        let required: Vec<&str> = def
            .get("required")
            .and_then(Value::as_array)
            .map(|r| r.iter().filter_map(Value::as_str).collect())
            .unwrap_or_default();
        out.push_str(&format!("### `{name}`\n"));
        if let Some(d) = def.get("description").and_then(Value::as_str) {
            out.push_str(&format!("{}\n", one_line(d)));
        }
        out.push_str("\n| field | type | required | default | rule | description |\n|---|---|---|---|---|---|\n");
        for (field, p) in props {
            let default = p
                .get("default")
                .map(|d| format!("`{d}`"))
                .unwrap_or_default();
            out.push_str(&format!(
                "| `{field}` | {} | {} | {default} | {} | {} |\n",
                type_of(p),
                if required.contains(&field.as_str()) {
                    "yes"
                } else {
                    ""
                },
                rule_of(p),
                one_line(p.get("description").and_then(Value::as_str).unwrap_or(""))
                    .replace('|', "\\|"),
            ));
        }
        out.push('\n');
    }
    for (name, def) in &defs {
        if let Some(values) = def.get("enum").and_then(Value::as_array) {
            let v: Vec<String> = values.iter().map(|v| format!("`{v}`")).collect();
            out.push_str(&format!("- `{name}`: one of {}\n", v.join(", ")));
        }
        if let Some(m) = def
            .pointer("/discriminator/mapping")
            .and_then(Value::as_object)
        {
            let v: Vec<String> = m
                .iter()
                .map(|(k, r)| {
                    format!(
                        "`{k}` ([`{}`](#{}))",
                        ref_name(r),
                        ref_name(r).to_lowercase()
                    )
                })
                .collect();
            out.push_str(&format!("- `{name}`: by `kind`, {}\n", v.join(", ")));
        }
    }
    out
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn ref_name(r: &Value) -> &str {
    r.as_str().and_then(|r| r.rsplit('/').next()).unwrap_or("?")
}

/// A property's type, for the reference tables.
fn type_of(p: &Value) -> String {
    if let Some(r) = p.get("$ref") {
        return format!("`{}`", ref_name(r));
    }
    if let Some(branches) = p.get("oneOf").and_then(Value::as_array) {
        let parts: Vec<String> = branches
            .iter()
            .filter(|b| b.get("type") != Some(&Value::from("null")))
            .map(type_of)
            .collect();
        return parts.join(" or ");
    }
    if let Some(values) = p.get("enum").and_then(Value::as_array) {
        let v: Vec<String> = values.iter().map(|v| format!("`{v}`")).collect();
        return v.join(" \\| ");
    }
    let t = match p.get("type") {
        Some(Value::Array(ts)) => ts
            .iter()
            .filter_map(Value::as_str)
            .filter(|t| *t != "null")
            .collect::<Vec<_>>()
            .join(" or "),
        Some(Value::String(t)) => t.clone(),
        _ => "any".into(),
    };
    match (t.as_str(), p.get("items")) {
        ("array", Some(items)) => format!("array of {}", type_of(items)),
        _ => t,
    }
}

/// A property's bounds, for the reference tables.
fn rule_of(p: &Value) -> String {
    let mut rules = Vec::new();
    let node = if let Some(Value::Array(b)) = p.get("oneOf") {
        b.iter().find(|b| b.get("minimum").is_some()).unwrap_or(p)
    } else {
        p
    };
    for (key, sym) in [
        ("exclusiveMinimum", "> "),
        ("minimum", ">= "),
        ("exclusiveMaximum", "< "),
        ("maximum", "<= "),
        ("maxLength", "length <= "),
    ] {
        if let Some(v) = node.get(key) {
            rules.push(format!("{sym}{v}"));
        }
    }
    let items = p.get("items").unwrap_or(&Value::Null);
    for (key, sym) in [("exclusiveMinimum", "each > "), ("minimum", "each >= ")] {
        if let Some(v) = items.get(key) {
            rules.push(format!("{sym}{v}"));
        }
    }
    match (p.get("minItems"), p.get("maxItems")) {
        (Some(a), Some(b)) if a == b => rules.push(format!("{a} items")),
        (a, b) => {
            if let Some(a) = a {
                rules.push(format!("at least {a} items"));
            }
            if let Some(b) = b {
                rules.push(format!("at most {b} items"));
            }
        }
    }
    rules.join(", ")
}

/// The schema as committed: pretty JSON and a final newline.
pub fn to_text(doc: &Value) -> String {
    let mut s = serde_json::to_string_pretty(doc).expect("the schema is JSON");
    s.push('\n');
    s
}

/// Point OpenAPI component references at `$defs`.
fn rewrite_refs(v: &mut Value) {
    match v {
        Value::String(s) if s.starts_with(OPENAPI_REFS) => {
            *s = s.replacen(OPENAPI_REFS, SCHEMA_REFS, 1);
        }
        Value::Array(a) => a.iter_mut().for_each(rewrite_refs),
        Value::Object(o) => o.values_mut().for_each(rewrite_refs),
        _ => {}
    }
}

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
        let mut first = None;
        for b in branches.iter().filter(|b| admits(defs, b, v)) {
            match walk(defs, b, v, path) {
                Ok(()) => return Ok(()),
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
        }
        return first.map_or(Ok(()), Err);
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
            10_000
        );
    }
}
