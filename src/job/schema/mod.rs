//! The job's JSON Schema, derived from the job types (`spec.rs` and the scene
//! specs, `#[derive(ToSchema)]`): here its components and the stand-alone
//! document; `check.rs` admission's check of a job against it; `markdown.rs`
//! the field reference of api/job-format.md.
//!
//! - [`components`]: the named schemas (`Job`, `CubicSpec`, ...), as the
//!   OpenAPI document embeds them.
//! - [`document`]: the stand-alone JSON Schema (draft 2020-12) of a job,
//!   `api/job.schema.json`, with the server's limits as maxima.

mod check;
mod markdown;

pub use check::check;
pub use markdown::markdown;

use std::sync::OnceLock;

use serde_json::{Map, Value};
use utoipa::openapi::schema::{Object, ObjectBuilder, Schema, Type};
use utoipa::openapi::RefOr;
use utoipa::{PartialSchema, ToSchema};

use crate::job::limits::Limits;
use crate::job::spec::Job;

/// Where the components live in the OpenAPI document.
const OPENAPI_REFS: &str = "#/components/schemas/";
/// Where they live in the stand-alone JSON Schema.
const SCHEMA_REFS: &str = "#/$defs/";

/// A string that takes one of `values` (with a default, if it has one).
pub fn string_enum(values: &[&str], default: Option<&str>, description: &str) -> Object {
    ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some(values.iter().copied()))
        .default(default.map(Value::from))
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
pub(super) fn base_defs() -> &'static Map<String, Value> {
    static DEFS: OnceLock<Map<String, Value>> = OnceLock::new();
    DEFS.get_or_init(|| {
        let mut defs: Map<String, Value> = components()
            .into_iter()
            .map(|(name, s)| {
                let mut v = serde_json::to_value(s).expect("a schema is JSON");
                numbers_bounded(&mut v);
                (name, v)
            })
            .collect();
        for (component, field, key, rule) in rules_beyond_attributes() {
            property_mut(&mut defs, component, field)[key] = rule;
        }
        defs
    })
}

/// Single-field rules that utoipa's attributes cannot state (a number that is
/// not zero: positive or negative; a vector with a non-zero component), added
/// to the derived components here, the one place they are stated; [`check`]
/// enforces them like the others.
fn rules_beyond_attributes() -> [(&'static str, &'static str, &'static str, Value); 3] {
    let nonzero = serde_json::json!([{"exclusiveMinimum": 0}, {"exclusiveMaximum": 0}]);
    [
        ("UniaxialSpec", "strain", "oneOf", nonzero.clone()),
        ("CantileverSpec", "force", "oneOf", nonzero.clone()),
        (
            "PointForceSpec",
            "force",
            "contains",
            serde_json::json!({"oneOf": nonzero}),
        ),
    ]
}

/// Largest integer a job may hold where no other bound applies: 2^53 - 1, the
/// largest that every JSON reader keeps exactly.
pub const MAX_INTEGER: u64 = (1 << 53) - 1;

/// State what the reader accepts where no rule bounds a number: an integer up
/// to [`MAX_INTEGER`] (a larger one does not fit the Rust integer it is read
/// into), a number within the finite f64 range (`1e400` is valid JSON but no
/// f64).
fn numbers_bounded(v: &mut Value) {
    match v {
        Value::Object(o) => {
            let is = |t: &str| match o.get("type") {
                Some(Value::String(s)) => s == t,
                Some(Value::Array(ts)) => ts.iter().any(|s| s == t),
                _ => false,
            };
            let (max, min) = if is("integer") {
                (Some(Value::from(MAX_INTEGER)), None)
            } else if is("number") {
                (Some(Value::from(f64::MAX)), Some(Value::from(-f64::MAX)))
            } else {
                (None, None)
            };
            let upper = o.contains_key("maximum") || o.contains_key("exclusiveMaximum");
            let lower = o.contains_key("minimum") || o.contains_key("exclusiveMinimum");
            if let Some(m) = max.filter(|_| !upper) {
                o.insert("maximum".into(), m);
            }
            if let Some(m) = min.filter(|_| !lower) {
                o.insert("minimum".into(), m);
            }
            o.values_mut().for_each(numbers_bounded);
        }
        Value::Array(a) => a.iter_mut().for_each(numbers_bounded),
        _ => {}
    }
}

/// The per-field limits of a server, as the maxima its schema states. The
/// limits are checked by [`Limits::check_work`] (422 `job_too_big`); here they
/// are published so that a client sees them.
pub fn apply_limits(defs: &mut Map<String, Value>, limits: &Limits) {
    let table = [
        ("Job", "scenes", "maxItems", limits.max_scenes),
        ("DryingSpec", "steps", "maximum", limits.max_steps),
        ("DryingSpec", "max_breaks", "maximum", limits.max_breaks),
        ("CantileverSpec", "samples", "maximum", limits.max_samples),
        ("PointForceSpec", "samples", "maximum", limits.max_samples),
        ("HomogenizeSpec", "cells", "maximum", limits.max_cells),
        ("RandomSpec", "seeds", "maxItems", limits.max_seeds),
        (
            "SolverOptions",
            "max_iterations",
            "maximum",
            limits.max_iterations,
        ),
    ];
    for (component, field, key, v) in table {
        let prop = property_mut(defs, component, field);
        prop[key] = Value::from(v);
        // a default above this server's limit is refused like any value over
        // it: not a default a client may rely on here
        if let Some(d) = prop
            .get("default")
            .and_then(Value::as_u64)
            .filter(|d| *d > v)
        {
            if let Some(o) = prop.as_object_mut() {
                o.remove("default");
                let text = o.get("description").and_then(Value::as_str).unwrap_or("");
                let note = format!(
                    "{text} On this server the default ({d}) is over the limit ({v}): give a value."
                );
                o.insert("description".into(), Value::from(note));
            }
        }
    }
}

/// One property of one component.
fn property_mut<'a>(
    defs: &'a mut Map<String, Value>,
    component: &str,
    field: &str,
) -> &'a mut Value {
    defs.get_mut(component)
        .and_then(|c| c.pointer_mut(&format!("/properties/{field}")))
        .unwrap_or_else(|| panic!("the job schema has {component}.{field}"))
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
