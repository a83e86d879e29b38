//! What a job (or one of its scenes) asks to be written: `"artifacts": "all"`
//! or a list of formats (`crate::artifacts::Format`), as JSON and on the
//! command line (`msm run --artifacts`), with its schema.

use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, OneOfBuilder, Schema, Type};
use utoipa::openapi::RefOr;

use crate::artifacts::format::{names, Format};

/// What a job (or one scene) asks to be written: `"all"` or a list of
/// formats. Absent: `["summary"]`, and `"view"` too on a network within the
/// view's budget (`job::plan`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Artifacts {
    All(AllFormats),
    List(Vec<Format>),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AllFormats {
    All,
}

impl Artifacts {
    /// The formats asked for, each once, in the order of [`Format::ALL`].
    pub fn formats(&self) -> Vec<Format> {
        let mut out = match self {
            Artifacts::All(_) => Format::ALL.to_vec(),
            Artifacts::List(l) => l.clone(),
        };
        out.sort();
        out.dedup();
        out
    }

    /// Read the command line's `--artifacts`: `all`, `none` or a
    /// comma-separated list of formats.
    pub fn from_arg(s: &str) -> Result<Artifacts, String> {
        match s.trim() {
            "all" => Ok(Artifacts::All(AllFormats::All)),
            "none" | "" => Ok(Artifacts::List(Vec::new())),
            list => list
                .split(',')
                .map(|f| {
                    let f = f.trim();
                    Format::ALL
                        .into_iter()
                        .find(|x| x.name() == f)
                        .ok_or_else(|| {
                            format!(
                                "unknown artifact format `{f}`, expected all, none or a list of {}",
                                names()
                            )
                        })
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Artifacts::List),
        }
    }
}

impl<'de> Deserialize<'de> for Artifacts {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::String(s) if s == "all" => Ok(Artifacts::All(AllFormats::All)),
            v @ serde_json::Value::Array(_) => crate::job::tagged::from_value::<Vec<Format>>(v)
                .map(Artifacts::List)
                .map_err(|(p, m)| crate::job::tagged::path_error(&p, &m)),
            other => Err(D::Error::custom(format!(
                "must be \"all\" or a list of formats ({}), got {other}",
                names()
            ))),
        }
    }
}

/// `artifacts`: `"all"` or a list of formats (or null: the default).
pub fn schema() -> RefOr<Schema> {
    let one_of = OneOfBuilder::new()
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .item(
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some(["all"]))
                .description(Some("every format")),
        )
        .item(
            ArrayBuilder::new()
                .items(crate::job::schema::string_enum(
                    &Format::ALL.map(Format::name),
                    None,
                    "an artifact format",
                ))
                .description(Some("these formats")),
        )
        .description(Some(
            "Files to write for the scenes that solve: \"all\" or a list of formats; absent or null: [\"summary\"], \
             and \"view\" too when the network has at most 200 000 springs. \
             summary: the scene's small files (profile CSV; drying: top view SVG and broken-spring CSV). \
             vtu / vtp: VTK XML UnstructuredGrid / PolyData, binary, zlib-compressed (ParaView, VTK, meshio). \
             vtk: legacy VTK, ASCII. npz: NumPy arrays (numpy.load). json: the same arrays as JSON (networks up to 50 000 nodes). \
             lammps / lammps.gz: LAMMPS data file (read_data), plain or gzip-compressed. \
             view: the dashboard's 3D view (a compact binary: f32 positions, u32 spring pairs, the displacement \
             and the scene's fields; served by GET /jobs/{id}/scenes/{n}/view; above 200 000 springs its surface layer). \
             A scene's own `artifacts` replaces the job's for that scene.",
        ))
        .build();
    RefOr::T(Schema::OneOf(one_of))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_read_from_json_and_the_command_line() {
        let all: Artifacts = serde_json::from_str("\"all\"").unwrap();
        assert_eq!(all.formats(), Format::ALL.to_vec());
        let l: Artifacts = serde_json::from_str(r#"["npz", "vtu", "npz"]"#).unwrap();
        assert_eq!(l.formats(), vec![Format::Vtu, Format::Npz]);
        assert_eq!(
            Artifacts::from_arg("vtu, lammps.gz").unwrap().formats(),
            vec![Format::Vtu, Format::LammpsGz]
        );
        assert!(Artifacts::from_arg("none").unwrap().formats().is_empty());
        assert!(Artifacts::from_arg("vtx").unwrap_err().contains("vtx"));
        let e = serde_json::from_str::<Artifacts>("\"some\"").unwrap_err();
        assert!(e.to_string().contains("\"all\" or a list"), "{e}");
    }
}
