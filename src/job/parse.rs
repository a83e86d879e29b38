//! Reading a job from JSON text: text that is not JSON is `Malformed`; JSON of
//! the wrong shape (unknown field, wrong type, number out of range) is
//! `Invalid`; each error names the field by its path. No validation here:
//! [`crate::job::admit`] validates the parsed job once.

use crate::error::{Error, Result};
use crate::job::spec::Job;
use crate::job::tagged;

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
            Error::invalid(field, format!("{inner}: numbers must be finite f64"))
        } else {
            Error::Malformed {
                field,
                message: format!("not valid JSON: {inner}"),
            }
        }
    })?;
    if !value.is_object() {
        return Err(Error::invalid("job", "a job is a JSON object"));
    }
    tagged::from_value(value).map_err(|(path, msg)| {
        Error::invalid(if path.is_empty() { "job".into() } else { path }, msg)
    })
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
