//! Every number of a result is finite before it is stored or streamed.
//! serde_json writes NaN and infinity as `null`, which would pass a broken
//! figure off as an absent one; [`check`] instead walks the Rust values through
//! their `Serialize` impls (the same fields, names and order as the JSON) and
//! names the JSON path of the first non-finite `f64` or `f32`.

use std::fmt;

use serde::ser::{self, Serialize};

use crate::error::{Error, Result};

/// Ok when every floating-point number `value` serialises is finite; else the
/// path of the first one that is not (`scenes[0].youngs_modulus`), prefixed
/// by `root` when it is not empty.
pub fn first_non_finite<T: Serialize + ?Sized>(value: &T, root: &str) -> Option<(String, f64)> {
    let mut w = Walker {
        path: if root.is_empty() {
            Vec::new()
        } else {
            vec![Seg::Key(root.to_string())]
        },
    };
    match value.serialize(&mut w) {
        Ok(()) => None,
        Err(Found::NonFinite { path, value }) => Some((path, value)),
        // a value that cannot be serialised at all is serde_json's concern
        Err(Found::Other(_)) => None,
    }
}

/// [`first_non_finite`] as the job's error: `Error::failed(stage, ..)` naming
/// the path and the value.
pub fn check<T: Serialize + ?Sized>(value: &T, root: &str, stage: &str) -> Result<()> {
    match first_non_finite(value, root) {
        None => Ok(()),
        Some((path, v)) => Err(Error::failed(
            stage,
            format!("the result holds a non-finite number ({v}) at `{path}`: the computation lost its precision, so nothing is reported"),
        )),
    }
}

enum Seg {
    /// A struct field or variant name (borrowed: no allocation per field).
    Name(&'static str),
    /// A map key or the root's name.
    Key(String),
    Index(usize),
}

struct Walker {
    path: Vec<Seg>,
}

impl Walker {
    fn render(&self) -> String {
        let mut s = String::new();
        for seg in &self.path {
            let name: &str = match seg {
                Seg::Name(f) => f,
                Seg::Key(f) => f,
                Seg::Index(i) => {
                    s.push_str(&format!("[{i}]"));
                    continue;
                }
            };
            if !s.is_empty() {
                s.push('.');
            }
            s.push_str(name);
        }
        if s.is_empty() {
            s.push_str("(root)");
        }
        s
    }

    fn number(&self, v: f64) -> std::result::Result<(), Found> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Found::NonFinite {
                path: self.render(),
                value: v,
            })
        }
    }
}

#[derive(Debug)]
enum Found {
    NonFinite { path: String, value: f64 },
    Other(String),
}

impl fmt::Display for Found {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Found::NonFinite { path, value } => write!(f, "{value} at {path}"),
            Found::Other(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for Found {}

impl ser::Error for Found {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Found::Other(msg.to_string())
    }
}

type R = std::result::Result<(), Found>;

/// A sequence, tuple or map being walked: the next element's index.
struct Compound<'a> {
    w: &'a mut Walker,
    index: usize,
}

impl<'a> Compound<'a> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> R {
        self.w.path.push(Seg::Index(self.index));
        self.index += 1;
        let r = value.serialize(&mut *self.w);
        self.w.path.pop();
        r
    }

    fn field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> R {
        self.w.path.push(Seg::Name(key));
        let r = value.serialize(&mut *self.w);
        self.w.path.pop();
        r
    }
}

impl<'a> ser::Serializer for &'a mut Walker {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = MapWalk<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    fn serialize_bool(self, _: bool) -> R {
        Ok(())
    }
    fn serialize_i8(self, _: i8) -> R {
        Ok(())
    }
    fn serialize_i16(self, _: i16) -> R {
        Ok(())
    }
    fn serialize_i32(self, _: i32) -> R {
        Ok(())
    }
    fn serialize_i64(self, _: i64) -> R {
        Ok(())
    }
    fn serialize_u8(self, _: u8) -> R {
        Ok(())
    }
    fn serialize_u16(self, _: u16) -> R {
        Ok(())
    }
    fn serialize_u32(self, _: u32) -> R {
        Ok(())
    }
    fn serialize_u64(self, _: u64) -> R {
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> R {
        self.number(v as f64)
    }
    fn serialize_f64(self, v: f64) -> R {
        self.number(v)
    }
    fn serialize_char(self, _: char) -> R {
        Ok(())
    }
    fn serialize_str(self, _: &str) -> R {
        Ok(())
    }
    fn serialize_bytes(self, _: &[u8]) -> R {
        Ok(())
    }
    fn serialize_none(self) -> R {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> R {
        value.serialize(self)
    }
    fn serialize_unit(self) -> R {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> R {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> R {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, value: &T) -> R {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> R {
        Compound { w: self, index: 0 }.field(variant, value)
    }
    fn serialize_seq(self, _: Option<usize>) -> std::result::Result<Compound<'a>, Found> {
        Ok(Compound { w: self, index: 0 })
    }
    fn serialize_tuple(self, _: usize) -> std::result::Result<Compound<'a>, Found> {
        Ok(Compound { w: self, index: 0 })
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Found> {
        Ok(Compound { w: self, index: 0 })
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Found> {
        self.path.push(Seg::Name(variant));
        Ok(Compound { w: self, index: 0 })
    }
    fn serialize_map(self, _: Option<usize>) -> std::result::Result<MapWalk<'a>, Found> {
        Ok(MapWalk {
            w: self,
            key: String::new(),
        })
    }
    fn serialize_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Found> {
        Ok(Compound { w: self, index: 0 })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> std::result::Result<Compound<'a>, Found> {
        self.path.push(Seg::Name(variant));
        Ok(Compound { w: self, index: 0 })
    }
}

/// The element-wise compounds (sequences and tuples) and the field-wise ones
/// (structs): each visits its items in order; a variant's `end` leaves the
/// variant's path segment.
macro_rules! walk_elements {
    ($($trait:ident :: $method:ident, pops: $pops:expr;)*) => {$(
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = Found;
            fn $method<T: Serialize + ?Sized>(&mut self, value: &T) -> R {
                self.element(value)
            }
            fn end(self) -> R {
                if $pops {
                    self.w.path.pop();
                }
                Ok(())
            }
        }
    )*};
}

macro_rules! walk_fields {
    ($($trait:ident, pops: $pops:expr;)*) => {$(
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = Found;
            fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> R {
                self.field(key, value)
            }
            fn end(self) -> R {
                if $pops {
                    self.w.path.pop();
                }
                Ok(())
            }
        }
    )*};
}

walk_elements! {
    SerializeSeq::serialize_element, pops: false;
    SerializeTuple::serialize_element, pops: false;
    SerializeTupleStruct::serialize_field, pops: false;
    SerializeTupleVariant::serialize_field, pops: true;
}

walk_fields! {
    SerializeStruct, pops: false;
    SerializeStructVariant, pops: true;
}

/// A map being walked: keys become path segments (as JSON writes them).
struct MapWalk<'a> {
    w: &'a mut Walker,
    key: String,
}

impl ser::SerializeMap for MapWalk<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> R {
        self.key = match serde_json::to_value(key) {
            Ok(serde_json::Value::String(s)) => s,
            Ok(other) => other.to_string(),
            Err(e) => return Err(Found::Other(e.to_string())),
        };
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> R {
        self.w.path.push(Seg::Key(std::mem::take(&mut self.key)));
        let r = value.serialize(&mut *self.w);
        self.w.path.pop();
        r
    }
    fn end(self) -> R {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Inner {
        e: f64,
        pair: [f64; 2],
        maybe: Option<f64>,
    }

    #[derive(Serialize)]
    #[serde(tag = "kind", rename_all = "snake_case")]
    enum Scene {
        Uniaxial { inner: Inner },
        Other(Inner),
    }

    #[derive(Serialize)]
    struct Outer {
        name: &'static str,
        scenes: Vec<Scene>,
        map: BTreeMap<String, f64>,
        flag: bool,
    }

    fn inner(e: f64, p: f64, m: Option<f64>) -> Inner {
        Inner {
            e,
            pair: [1.0, p],
            maybe: m,
        }
    }

    fn outer(scenes: Vec<Scene>, m: f64) -> Outer {
        Outer {
            name: "x",
            scenes,
            map: BTreeMap::from([("a".to_string(), 1.0), ("b".to_string(), m)]),
            flag: true,
        }
    }

    #[test]
    fn finite_values_pass() {
        let o = outer(
            vec![Scene::Uniaxial {
                inner: inner(1.0, 2.0, None),
            }],
            3.0,
        );
        assert_eq!(first_non_finite(&o, ""), None);
        assert!(check(&o, "", "result").is_ok());
        // and serde_json agrees it is a plain document
        assert!(serde_json::to_string(&o).is_ok());
    }

    #[test]
    fn the_first_non_finite_number_is_named_by_its_json_path() {
        let o = outer(
            vec![
                Scene::Uniaxial {
                    inner: inner(1.0, 2.0, Some(4.0)),
                },
                Scene::Uniaxial {
                    inner: inner(1.0, f64::NAN, None),
                },
            ],
            f64::INFINITY,
        );
        let (path, v) = first_non_finite(&o, "").unwrap();
        assert_eq!(path, "scenes[1].inner.pair[1]");
        assert!(v.is_nan());
        // internally tagged enums and newtype variants keep the field names
        let o = outer(
            vec![Scene::Other(inner(1.0, 1.0, Some(f64::NEG_INFINITY)))],
            1.0,
        );
        assert_eq!(first_non_finite(&o, "").unwrap().0, "scenes[0].maybe");
        // maps use their keys; a root prefix is kept
        let o = outer(vec![], f64::INFINITY);
        assert_eq!(first_non_finite(&o, "result").unwrap().0, "result.map.b");
        // a bare number
        assert_eq!(first_non_finite(&f64::NAN, "").unwrap().0, "(root)");
        assert_eq!(first_non_finite(&(f32::NAN as f64), "x").unwrap().0, "x");
    }

    #[test]
    fn the_error_is_a_failure_that_names_the_path() {
        let o = outer(vec![Scene::Other(inner(f64::NAN, 1.0, None))], 1.0);
        let e = check(&o, "", "result").unwrap_err();
        assert_eq!(e.code(), "failed");
        let text = e.to_string();
        assert!(
            text.contains("`scenes[0].e`") && text.contains("NaN"),
            "{text}"
        );
    }
}
