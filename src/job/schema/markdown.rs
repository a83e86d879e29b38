//! The field reference of api/job-format.md, rendered from the schema's
//! components.

use serde_json::Value;

use super::components_json;
use crate::job::limits::Limits;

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
                one_line(description(p)).replace('|', "\\|"),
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
    if let Some(branches) = p
        .get("oneOf")
        .and_then(Value::as_array)
        .filter(|_| p.get("type").is_none())
    {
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
        // the bounds every number has (the f64 range, 2^53 - 1) go unsaid
        let implied = |v: &Value| {
            v.as_f64().map(f64::abs) == Some(f64::MAX) || v.as_u64() == Some(super::MAX_INTEGER)
        };
        if let Some(v) = node.get(key).filter(|v| !implied(v)) {
            rules.push(format!("{sym}{v}"));
        }
    }
    let items = p.get("items").unwrap_or(&Value::Null);
    for (key, sym) in [("exclusiveMinimum", "each > "), ("minimum", "each >= ")] {
        if let Some(v) = items
            .get(key)
            .filter(|v| v.as_f64().map(f64::abs) != Some(f64::MAX))
        {
            rules.push(format!("{sym}{v}"));
        }
    }
    // the rules beyond utoipa's attributes (schema/mod.rs)
    if p.get("type").is_some() && p.get("oneOf").is_some() {
        rules.push("not 0".into());
    }
    if p.get("contains").is_some() {
        rules.push("not all 0".into());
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

/// A property's description, or for an optional reference (`oneOf` of the
/// reference and null) the one utoipa puts beside the reference.
fn description(p: &Value) -> &str {
    p.get("description")
        .and_then(Value::as_str)
        .or_else(|| {
            p.get("oneOf")?
                .as_array()?
                .iter()
                .find_map(|b| b.get("description").and_then(Value::as_str))
        })
        .unwrap_or("")
}
