//! The artifact formats a job can ask for (`"artifacts": ["vtu", ...]` or
//! `"all"`), their file names and content types, and an upper bound of each
//! file's size for admission's estimate.

use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, OneOfBuilder, Schema, Type};
use utoipa::openapi::RefOr;
use utoipa::ToSchema;

/// One artifact format. `summary` is the small files a scene has (profile CSV,
/// drying top view SVG and broken-spring CSV); every other format is a file
/// the size of the network.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, ToSchema,
)]
#[schema(description = "An artifact format")]
pub enum Format {
    #[serde(rename = "summary")]
    Summary,
    #[serde(rename = "vtu")]
    Vtu,
    #[serde(rename = "vtp")]
    Vtp,
    #[serde(rename = "vtk")]
    Vtk,
    #[serde(rename = "npz")]
    Npz,
    #[serde(rename = "json")]
    Json,
    #[serde(rename = "lammps")]
    Lammps,
    #[serde(rename = "lammps.gz")]
    LammpsGz,
}

/// The JSON artifact is for networks up to this many nodes; bigger ones ask
/// for `npz`, which holds the same arrays in a sixth of the space.
pub const JSON_MAX_NODES: f64 = 50_000.0;

/// The spring count the byte bounds take for a network with `springs`
/// springs and `angles` angular springs: an angle (three ids and two
/// numbers, or four ids and a type) writes at most what two springs write.
pub fn bound_springs(springs: f64, angles: f64) -> f64 {
    springs + 2.0 * angles
}

impl Format {
    pub const ALL: [Format; 8] = [
        Format::Summary,
        Format::Vtu,
        Format::Vtp,
        Format::Vtk,
        Format::Npz,
        Format::Json,
        Format::Lammps,
        Format::LammpsGz,
    ];

    /// What a job writes when it does not say.
    pub const DEFAULT: [Format; 1] = [Format::Summary];

    pub fn name(self) -> &'static str {
        match self {
            Format::Summary => "summary",
            Format::Vtu => "vtu",
            Format::Vtp => "vtp",
            Format::Vtk => "vtk",
            Format::Npz => "npz",
            Format::Json => "json",
            Format::Lammps => "lammps",
            Format::LammpsGz => "lammps.gz",
        }
    }

    /// The file's name for scene `index` (summaries name their own files).
    pub fn file_name(self, index: usize) -> String {
        format!("scene-{index}.{}", self.name())
    }

    /// The content type of a file of this format.
    pub fn content_type(self) -> &'static str {
        match self {
            Format::Summary => "text/csv; charset=utf-8",
            // VTK XML with appended raw binary data is not well-formed XML,
            // and has no registered media type
            Format::Vtu | Format::Vtp => "application/octet-stream",
            Format::Vtk | Format::Lammps => "text/plain; charset=utf-8",
            Format::Npz => "application/zip",
            Format::Json => "application/json",
            Format::LammpsGz => "application/gzip",
        }
    }

    /// At most how many bytes the file takes for a network of `n` nodes and
    /// `m` springs in `d` dimensions (summaries: see the scene's estimate);
    /// an angular spring counts as two springs ([`bound_springs`]).
    /// Compressed formats count at their uncompressed size (deflate never
    /// grows data by more than 0.1%): the bound must hold whatever the data.
    pub fn max_bytes(self, n: f64, m: f64, d: f64) -> f64 {
        // a number in `{:e}` form with its separator: "-1.2345678901234567e-100 "
        const NUM: f64 = 25.0;
        // a node or spring id with its separator
        const ID: f64 = 11.0;
        let deflated = |raw: f64| raw * 1.001 + 64.0 * 1024.0;
        match self {
            Format::Summary => 0.0,
            // points, displacement (3 x f64), constrained (3 x u8); per
            // spring: connectivity and offset (i64 at worst), type, index,
            // force and strain
            Format::Vtu | Format::Vtp => deflated(n * 51.0 + m * (24.0 + 1.0 + 4.0 + 16.0)),
            Format::Vtk => 512.0 + n * 6.0 * NUM + m * (2.0 + 2.0 * ID + 2.0 * NUM),
            // positions, displacements (d x f8), constraints (d x bool);
            // springs (2 x u4), constants, rest lengths (f8), removed (bool)
            Format::Npz => deflated(4096.0 + n * 17.0 * d + m * 25.0),
            // positions and displacements, constrained rows; spring rows and
            // removed ids
            Format::Json => {
                512.0 + n * d * (2.0 * NUM + 2.0 * ID) + m * (3.0 * ID + 2.0 * NUM + 4.0)
            }
            // atoms; bonds; a bond type per spring at worst
            Format::Lammps | Format::LammpsGz => {
                let raw = 1024.0 + n * (3.0 * ID + 3.0 * NUM) + m * (5.0 * ID + 2.0 * NUM);
                if self == Format::LammpsGz {
                    deflated(raw)
                } else {
                    raw
                }
            }
        }
    }
}

/// What a job (or one scene) asks to be written: `"all"` or a list of
/// formats. Absent: `["summary"]`.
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

/// The format names, for messages.
pub fn names() -> String {
    Format::ALL.map(Format::name).join(", ")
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
            "Files to write for the scenes that solve: \"all\" or a list of formats; absent or null: [\"summary\"]. \
             summary: the scene's small files (profile CSV; drying: top view SVG and broken-spring CSV). \
             vtu / vtp: VTK XML UnstructuredGrid / PolyData, binary, zlib-compressed (ParaView, VTK, meshio). \
             vtk: legacy VTK, ASCII. npz: NumPy arrays (numpy.load). json: the same arrays as JSON (networks up to 50 000 nodes). \
             lammps / lammps.gz: LAMMPS data file (read_data), plain or gzip-compressed. \
             A scene's own `artifacts` replaces the job's for that scene.",
        ))
        .build();
    RefOr::T(Schema::OneOf(one_of))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde() {
        for f in Format::ALL {
            let text = serde_json::to_string(&f).unwrap();
            assert_eq!(text, format!("\"{}\"", f.name()));
            assert_eq!(serde_json::from_str::<Format>(&text).unwrap(), f);
        }
    }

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
