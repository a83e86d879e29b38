//! Reading a job from JSON text: text that is not JSON is `Malformed`; JSON
//! that breaks the job's schema (unknown field, wrong type, number out of its
//! range) is `Schema`; each error names the field by its path. The rules that
//! tie fields together are checked later, once, by [`crate::job::admit`].

use crate::error::{Error, Result};
use crate::job::spec::Job;
use crate::job::{schema, tagged};

/// Longest job text admitted (bytes); the HTTP body limit is of the same order.
pub const MAX_TEXT_BYTES: usize = 1 << 20;

/// Deepest JSON nesting accepted (a job nests about 4 levels).
const MAX_DEPTH: usize = 32;

pub fn parse(text: &str) -> Result<Job> {
    if text.len() > MAX_TEXT_BYTES {
        return Err(Error::TooBig {
            field: "body".into(),
            message: format!(
                "the job text is {} bytes, over the limit of {MAX_TEXT_BYTES}",
                text.len()
            ),
            estimate: text.len() as f64,
            limit: MAX_TEXT_BYTES as f64,
        });
    }
    check_depth(text)?;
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
            Error::schema(field, format!("{inner}: numbers must be finite f64"))
        } else {
            Error::Malformed {
                field,
                message: format!("not valid JSON: {inner}"),
            }
        }
    })?;
    if !value.is_object() {
        return Err(Error::schema("job", "a job is a JSON object"));
    }
    let mut value = value;
    integral_numbers(&mut value);
    // serde first, for its errors on types and unknown or missing fields; then
    // the schema's bounds, on the same text
    let job = tagged::from_value(value.clone()).map_err(|(path, msg)| {
        Error::schema(if path.is_empty() { "job".into() } else { path }, msg)
    })?;
    schema::check(&value)?;
    Ok(job)
}

/// JSON has one kind of number, and JSON Schema reads `3.0` as the integer 3:
/// so do we. A number with no fractional part, in the range of 64-bit
/// integers, becomes an integer before serde reads it (an `f64` field reads an
/// integer exactly as it read the float).
fn integral_numbers(v: &mut serde_json::Value) {
    use serde_json::Value;
    match v {
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            if x.fract() == 0.0
                && (-9.223_372_036_854_776e18..1.844_674_407_370_955_2e19).contains(&x)
            {
                *v = if x >= 0.0 {
                    Value::from(x as u64)
                } else {
                    Value::from(x as i64)
                };
            }
        }
        Value::Array(a) => a.iter_mut().for_each(integral_numbers),
        Value::Object(o) => o.values_mut().for_each(integral_numbers),
        _ => {}
    }
}

/// Refuse deep nesting before serde sees it (serde_json stops at 128 levels,
/// but the tagged enums re-read values recursively; keep it shallow).
fn check_depth(text: &str) -> Result<()> {
    let (mut depth, mut in_str, mut esc) = (0usize, false, false);
    for b in text.bytes() {
        if in_str {
            match (esc, b) {
                (true, _) => esc = false,
                (false, b'\\') => esc = true,
                (false, b'"') => in_str = false,
                _ => {}
            }
            continue;
        }
        match b {
            b'"' => in_str = true,
            b'{' | b'[' => {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(Error::Malformed {
                        field: "body".into(),
                        message: format!("nested deeper than {MAX_DEPTH} levels"),
                    });
                }
            }
            b'}' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(())
}
