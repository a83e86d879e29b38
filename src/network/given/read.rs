//! Reading a network file: its format, its counts against the limits, and
//! msm's JSON export.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::*;
use crate::error::{Error, Result};

/// The formats a network file may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FileFormat {
    /// msm's JSON artifact.
    Json,
    /// msm's `.npz` artifact.
    Npz,
    /// A LAMMPS data file (msm's `lammps` or `lammps.gz` artifact, or
    /// another tool's), plain or gzipped.
    Lammps,
    /// A Gmsh MSH 4.1 mesh, ASCII or binary (`msh.rs`).
    Msh,
    /// TetGen's `.node` + `.ele` pair (`tetgen.rs`).
    Tetgen,
    /// A VTK XML UnstructuredGrid (`vtu.rs`).
    Vtu,
}

/// Read a network file, refusing a claimed count beyond `max_nodes` or
/// `max_springs` before reading the arrays (`.npz`: from its headers;
/// LAMMPS: from its header lines). The format is the content's: a zip is
/// an npz, a gzip stream LAMMPS data (msm writes `.lammps.gz`, streamed
/// through the decoder), text whose first character is `{` msm's JSON, and
/// any other text LAMMPS data.
pub fn read_file(
    path: &Path,
    field: &str,
    max_nodes: u64,
    max_springs: u64,
) -> Result<(GivenData, FileFormat)> {
    let bad = |m: String| Error::invalid(field, m);
    let mut head = [0u8; 4];
    let mut file = std::fs::File::open(path).map_err(|e| {
        bad(format!(
            "cannot open the network file {}: {e}",
            path.display()
        ))
    })?;
    let got = file.read(&mut head).unwrap_or(0);
    if let Some(pair) = tetgen_pair(path) {
        let (node, ele) = pair.map_err(bad)?;
        return Ok((
            read_tetgen(&node, &ele, field, max_nodes, max_springs)?,
            FileFormat::Tetgen,
        ));
    }
    if got >= 4 && &head == b"PK\x03\x04" {
        return Ok((
            read_npz(path, field, max_nodes, max_springs)?,
            FileFormat::Npz,
        ));
    }
    let reopen = || {
        std::fs::File::open(path).map_err(|e| {
            bad(format!(
                "cannot open the network file {}: {e}",
                path.display()
            ))
        })
    };
    if got >= 2 && head[..2] == [0x1f, 0x8b] {
        let z = flate2::bufread::MultiGzDecoder::new(BufReader::with_capacity(1 << 16, reopen()?));
        return Ok((
            read_lammps(
                BufReader::with_capacity(1 << 16, z),
                field,
                max_nodes,
                max_springs,
            )?,
            FileFormat::Lammps,
        ));
    }
    let mut r = BufReader::with_capacity(1 << 16, reopen()?);
    // JSON or a mesh file (its whole text read below), else LAMMPS
    let whole = loop {
        let buf = r.fill_buf().map_err(|e| {
            bad(format!(
                "cannot read the network file {}: {e}",
                path.display()
            ))
        })?;
        if buf.is_empty() {
            break false;
        }
        match buf.iter().position(|b| !b.is_ascii_whitespace()) {
            Some(at) => {
                let rest = &buf[at..];
                break rest[0] == b'{' || rest.starts_with(b"$MeshFormat") || rest[0] == b'<';
            }
            None => {
                let n = buf.len();
                r.consume(n);
            }
        }
    };
    if !whole {
        let read = read_lammps(
            reopen().map(|f| BufReader::with_capacity(1 << 16, f))?,
            field,
            max_nodes,
            max_springs,
        );
        return match read {
            Ok(data) => Ok((data, FileFormat::Lammps)),
            Err(e) => Err(tetgen_alone(path).map_or(e, bad)),
        };
    }
    let text = std::fs::read(path).map_err(|e| {
        bad(format!(
            "cannot read the network file {}: {e}",
            path.display()
        ))
    })?;
    if let Some(read) = mesh_format(&text) {
        return read(text, field, max_nodes, max_springs);
    }
    Ok((
        read_json(&text, field, max_nodes, max_springs)?,
        FileFormat::Json,
    ))
}

/// Why a file that LAMMPS could not read is refused, when it looks like
/// one half of a TetGen mesh without its name (an upload): its first line
/// (comments aside) is the 3 or 4 counts a `.node` or `.ele` starts with.
fn tetgen_alone(path: &Path) -> Option<String> {
    let mut head = Vec::with_capacity(4096);
    std::fs::File::open(path)
        .ok()?
        .take(4096)
        .read_to_end(&mut head)
        .ok()?;
    let text = String::from_utf8_lossy(&head);
    let first = text
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .find(|l| !l.is_empty())?;
    let words: Vec<&str> = first.split_whitespace().collect();
    let counts = (3..=4).contains(&words.len()) && words.iter().all(|w| w.parse::<u64>().is_ok());
    counts.then(|| {
        format!(
            "this looks like one file of a TetGen mesh (its first line is the counts {first:?} of a .node or .ele), and a TetGen mesh is two files: name the .node in a job's `file`, with the .ele beside it under the same stem; to upload it, convert it to one file first (Gmsh MSH 4.1 or VTU, e.g. `meshio convert mesh.node mesh.vtu`)"
        )
    })
}

/// A TetGen file (`.node` or `.ele`) and the other one beside it, same
/// stem: their bytes, or why not.
type TetgenBytes = std::result::Result<(Vec<u8>, Vec<u8>), String>;

fn tetgen_pair(path: &Path) -> Option<TetgenBytes> {
    let ext = path.extension()?.to_str()?;
    if ext != "node" && ext != "ele" {
        return None;
    }
    let read = |p: &Path| {
        std::fs::read(p).map_err(|e| {
            format!(
                "a TetGen mesh is a .node and a .ele file beside each other: cannot read {}: {e}",
                p.display()
            )
        })
    };
    let (node, ele) = (path.with_extension("node"), path.with_extension("ele"));
    Some(read(&node).and_then(|n| Ok((n, read(&ele)?))))
}

type MeshReader = fn(Vec<u8>, &str, u64, u64) -> Result<(GivenData, FileFormat)>;

/// A mesh file's reader, from its first bytes: `$MeshFormat` (MSH), `<`
/// (VTU's XML). The MSH file's text is let go before its cells' edges are
/// made.
fn mesh_format(text: &[u8]) -> Option<MeshReader> {
    let head = text.trim_ascii_start();
    if head.starts_with(b"$MeshFormat") {
        return Some(|t, f, n, s| {
            let (pos, cells) = super::msh::read_cells(&t, f, n, s)?;
            drop(t);
            Ok((cells.data(f, pos, s)?, FileFormat::Msh))
        });
    }
    if head.starts_with(b"<") {
        return Some(|t, f, n, s| Ok((read_vtu(&t, f, n, s)?, FileFormat::Vtu)));
    }
    None
}

/// Counts against the limits, before the arrays are read.
pub(super) fn check_counts(
    field: &str,
    nodes: u64,
    springs: u64,
    max_nodes: u64,
    max_springs: u64,
) -> Result<()> {
    check_limits(
        field,
        &[
            ("nodes", nodes, max_nodes, "max_nodes"),
            ("springs", springs, max_springs, "max_springs"),
        ],
    )
}

/// Each claimed `(what, count, limit, limit's name)` against its limit:
/// the first over it is `job_too_big`.
pub(super) fn check_limits(field: &str, counts: &[(&str, u64, u64, &str)]) -> Result<()> {
    for &(what, count, limit, name) in counts {
        if count > limit {
            return Err(Error::TooBig {
                field: field.into(),
                message: format!(
                    "the network file has {count} {what}, over the limit of {limit} ({name}): give a smaller network"
                ),
                estimate: count as f64,
                limit: limit as f64,
            });
        }
    }
    Ok(())
}

#[derive(Deserialize)]
struct JsonTable {
    columns: Vec<String>,
    rows: Vec<Vec<serde_json::Value>>,
}

#[derive(Deserialize)]
struct JsonDoc {
    dimension: usize,
    positions: Vec<Vec<f64>>,
    springs: JsonTable,
    #[serde(default)]
    angles: Option<JsonTable>,
    #[serde(default)]
    masses: Option<Vec<f64>>,
}

/// msm's JSON artifact (`api/artifacts.md`): `dimension`, `positions`,
/// `springs` {columns i, j, k, rest_length}, optional `angles` {center, a,
/// b, beta, rest_angle}; displacements and constraints are ignored.
pub fn read_json(text: &[u8], field: &str, max_nodes: u64, max_springs: u64) -> Result<GivenData> {
    let bad = |m: String| Error::invalid(field, m);
    let doc: JsonDoc = serde_json::from_slice(text).map_err(|e| {
        bad(format!(
            "the network file is neither an npz nor msm's JSON network (dimension, positions, springs): {e}"
        ))
    })?;
    check_counts(
        field,
        doc.positions.len() as u64,
        doc.springs.rows.len() as u64,
        max_nodes,
        max_springs,
    )?;
    let d = doc.dimension;
    if !(d == 2 || d == 3) {
        return Err(bad(format!("`dimension` is 2 or 3, not {d}")));
    }
    let mut pos = Vec::with_capacity(doc.positions.len());
    for (v, p) in doc.positions.iter().enumerate() {
        if p.len() != d {
            return Err(bad(format!(
                "`positions[{v}]` has {} coordinates, and the dimension is {d}",
                p.len()
            )));
        }
        pos.push([p[0], p[1], if d == 3 { p[2] } else { 0.0 }]);
    }
    let col = |t: &JsonTable, name: &str, what: &str| -> Result<usize> {
        t.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| bad(format!("`{what}` has no column {name:?}")))
    };
    let num = |v: &serde_json::Value, at: String| -> Result<f64> {
        v.as_f64()
            .ok_or_else(|| bad(format!("`{at}` is not a number")))
    };
    let id = |v: &serde_json::Value, at: String| -> Result<u64> {
        v.as_u64()
            .ok_or_else(|| bad(format!("`{at}` is not a node id (a non-negative integer)")))
    };
    let t = &doc.springs;
    let (ci, cj) = (col(t, "i", "springs")?, col(t, "j", "springs")?);
    let ck = t.columns.iter().position(|c| c == "k");
    let cr = t.columns.iter().position(|c| c == "rest_length");
    let mut data = GivenData {
        dim: d,
        pos,
        masses: doc.masses,
        ..GivenData::default()
    };
    let mut k = ck.map(|_| Vec::with_capacity(t.rows.len()));
    let mut rest = cr.map(|_| Vec::with_capacity(t.rows.len()));
    for (s, row) in t.rows.iter().enumerate() {
        let cell = |c: usize| {
            row.get(c)
                .ok_or_else(|| bad(format!("`springs.rows[{s}]` has {} columns", row.len())))
        };
        data.springs.push([
            id(cell(ci)?, format!("springs.rows[{s}][{ci}]"))?,
            id(cell(cj)?, format!("springs.rows[{s}][{cj}]"))?,
        ]);
        if let (Some(c), Some(k)) = (ck, k.as_mut()) {
            k.push(num(cell(c)?, format!("springs.rows[{s}][{c}]"))?);
        }
        if let (Some(c), Some(r)) = (cr, rest.as_mut()) {
            r.push(num(cell(c)?, format!("springs.rows[{s}][{c}]"))?);
        }
    }
    data.spring_constants = k;
    data.rest_lengths = rest;
    if let Some(t) = &doc.angles {
        let (cc, ca, cb) = (
            col(t, "center", "angles")?,
            col(t, "a", "angles")?,
            col(t, "b", "angles")?,
        );
        let cbeta = col(t, "beta", "angles")?;
        let crest = t.columns.iter().position(|c| c == "rest_angle");
        let mut beta = Vec::with_capacity(t.rows.len());
        let mut rest = crest.map(|_| Vec::with_capacity(t.rows.len()));
        for (a, row) in t.rows.iter().enumerate() {
            let cell = |c: usize| {
                row.get(c)
                    .ok_or_else(|| bad(format!("`angles.rows[{a}]` has {} columns", row.len())))
            };
            data.angles.push([
                id(cell(ca)?, format!("angles.rows[{a}][{ca}]"))?,
                id(cell(cc)?, format!("angles.rows[{a}][{cc}]"))?,
                id(cell(cb)?, format!("angles.rows[{a}][{cb}]"))?,
            ]);
            beta.push(num(cell(cbeta)?, format!("angles.rows[{a}][{cbeta}]"))?);
            if let (Some(c), Some(r)) = (crest, rest.as_mut()) {
                r.push(num(cell(c)?, format!("angles.rows[{a}][{c}]"))?);
            }
        }
        data.angle_constants = Some(beta);
        data.rest_angles = rest;
    }
    Ok(data)
}
