//! Deserialisation of the job's `{"kind": ..., ...}` objects with the full field
//! path in errors. serde's internally tagged enums buffer their content and lose
//! the path below the tag (`network: unknown field` instead of
//! `network.spcing: unknown field`); here the object is read as a JSON value, the
//! kind picks the variant, and the variant's own path is carried up inside the
//! error message between two `PATH_MARK`s, which [`from_value`] folds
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

/// The schema of one variant of a tagged enum: the variant type's own object
/// schema with `kind` (the tag, required) in front of its properties. Inlined
/// rather than combined with `allOf`, because the variant types forbid unknown
/// properties and `additionalProperties: false` does not see the properties of
/// a sibling `allOf` branch.
pub fn variant_schema(
    tag: &str,
    inner: utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>,
) -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{Object, ObjectBuilder, Schema, Type};
    use utoipa::openapi::RefOr;
    let RefOr::T(Schema::Object(obj)) = inner else {
        unreachable!("the variants of a tagged job enum are structs with named fields")
    };
    let kind = ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some([tag]))
        .description(Some(format!("`{tag}`")))
        .build();
    let mut out = obj;
    let mut props = Object::new().properties;
    props.insert("kind".to_string(), RefOr::T(Schema::Object(kind)));
    props.extend(std::mem::take(&mut out.properties));
    out.properties = props;
    out.required.insert(0, "kind".to_string());
    RefOr::T(Schema::Object(out))
}

/// The schema of a tagged enum: `oneOf` the variants' components, with a
/// `kind` discriminator.
pub fn enum_schema(
    tags_and_names: &[(&str, String)],
    description: &str,
) -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{Discriminator, OneOfBuilder, Ref, Schema};
    let refs = |name: &str| format!("#/components/schemas/{name}");
    let mut one_of = OneOfBuilder::new();
    for (_, name) in tags_and_names {
        one_of = one_of.item(Ref::new(refs(name)));
    }
    let one_of = one_of
        .discriminator(Some(Discriminator::with_mapping(
            "kind",
            tags_and_names.iter().map(|(t, n)| (t.to_string(), refs(n))),
        )))
        .description(Some(description))
        .build();
    utoipa::openapi::RefOr::T(Schema::OneOf(one_of))
}

/// Implement `Deserialize` and the schema (`ToSchema`) for an enum of newtype
/// variants tagged by `kind`.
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

        impl utoipa::PartialSchema for $name {
            fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
                $crate::job::tagged::enum_schema(
                    &[$(($tag, <$ty as utoipa::ToSchema>::name().into_owned())),+],
                    concat!("One of: ", $("`", $tag, "` "),+, "(by `kind`)."),
                )
            }
        }

        impl utoipa::ToSchema for $name {
            fn schemas(
                schemas: &mut Vec<(String, utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>)>,
            ) {
                $(
                    schemas.push((
                        <$ty as utoipa::ToSchema>::name().into_owned(),
                        $crate::job::tagged::variant_schema($tag, <$ty as utoipa::PartialSchema>::schema()),
                    ));
                    <$ty as utoipa::ToSchema>::schemas(schemas);
                )+
            }
        }
    };
}
pub(crate) use tagged_enum;
