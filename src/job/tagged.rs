//! Deserialisation of the job's `{"kind": ..., ...}` objects with the full field
//! path in errors. serde's internally tagged enums buffer their content and lose
//! the path below the tag (`network: unknown field` instead of
//! `network.spcing: unknown field`); here the object is read as a JSON value, the
//! kind picks the variant, and the variant's own path is carried up inside the
//! error message between two `PATH_MARK`s, which [`crate::job::run::parse`] folds
//! back into the field path.

use serde::de::DeserializeOwned;
use serde_json::Value;

pub const PATH_MARK: char = '\u{1}';

/// Split a message carrying an inner path: (inner path, message).
pub fn split_path(msg: &str) -> Option<(&str, &str)> {
    let rest = msg.strip_prefix(PATH_MARK)?;
    let end = rest.find(PATH_MARK)?;
    Some((&rest[..end], &rest[end + 1..]))
}

/// Join a parent path and a child path.
pub fn join(parent: &str, child: &str) -> String {
    match (parent, child) {
        ("" | ".", c) => c.to_string(),
        (p, "" | ".") => p.to_string(),
        (p, c) if c.starts_with('[') => format!("{p}{c}"),
        (p, c) => format!("{p}.{c}"),
    }
}

/// Deserialise `T` from a value, errors as (path, message) with nested paths folded.
pub fn from_value<T: DeserializeOwned>(v: Value) -> Result<T, (String, String)> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let msg = e.into_inner().to_string();
        match split_path(&msg) {
            Some((inner, m)) => (join(&path, inner), m.to_string()),
            None => (if path == "." { String::new() } else { path }, msg),
        }
    })
}

/// Error carrying an inner path, for the enclosing deserializer.
pub fn path_error<E: serde::de::Error>(path: &str, msg: &str) -> E {
    E::custom(format!("{PATH_MARK}{path}{PATH_MARK}{msg}"))
}

/// Take the object and its `kind`, or explain what was expected.
pub fn kind_of<E: serde::de::Error>(v: Value, expected: &[&str]) -> Result<(String, Value), E> {
    let Value::Object(mut obj) = v else {
        return Err(E::custom(format!(
            "expected an object with a `kind` (one of {})",
            expected.join(", ")
        )));
    };
    match obj.remove("kind") {
        Some(Value::String(k)) => {
            if expected.contains(&k.as_str()) {
                Ok((k, Value::Object(obj)))
            } else {
                Err(path_error(
                    "kind",
                    &format!(
                        "unknown kind `{k}`, expected one of {}",
                        expected.join(", ")
                    ),
                ))
            }
        }
        Some(_) => Err(path_error("kind", "must be a string")),
        None => Err(E::custom(format!(
            "missing field `kind` (one of {})",
            expected.join(", ")
        ))),
    }
}

/// Implement `Deserialize` for an enum of newtype variants tagged by `kind`.
macro_rules! tagged_enum {
    ($name:ident { $($tag:literal => $variant:ident($ty:ty)),+ $(,)? }) => {
        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let v = <serde_json::Value as serde::Deserialize>::deserialize(d)?;
                let (kind, rest) = $crate::job::tagged::kind_of::<D::Error>(v, &[$($tag),+])?;
                match kind.as_str() {
                    $($tag => $crate::job::tagged::from_value::<$ty>(rest)
                        .map($name::$variant)
                        .map_err(|(p, m)| $crate::job::tagged::path_error(&p, &m)),)+
                    _ => unreachable!("kind_of checked the kind"),
                }
            }
        }
    };
}
pub(crate) use tagged_enum;
