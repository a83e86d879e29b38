//! PLY, ASCII and binary (either byte order), through `ply-rs-bw`: the
//! `vertex` element's `x`, `y`, `z` and the `face` element's
//! `vertex_indices` (or `vertex_index`) lists, polygons fanned into
//! triangles. The header is read first: element counts that the file's size
//! cannot hold (every element takes at least a byte), or faces over
//! `max_triangles`, are refused before the payload is read.

use std::io::BufReader;
use std::path::Path;

use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::check::Raw;
use super::error::{MeshError, Problem};
use super::read::{one_group, too_many, Format};

pub(crate) fn read(path: &Path, size: u64, max_triangles: usize) -> Result<Raw, MeshError> {
    let open = || {
        std::fs::File::open(path)
            .map(BufReader::new)
            .map_err(|e| MeshError::new(Problem::Io, format!("cannot read the PLY file: {e}")))
    };
    let parser = Parser::<DefaultElement>::new();
    let header = parser.read_ply_header(&mut open()?).map_err(|e| bad(&e))?;
    let count = |name: &str| header.elements.get(name).map(|e| e.count as u64);
    let (Some(nv), Some(nf)) = (count("vertex"), count("face")) else {
        return Err(MeshError::format(
            "a PLY mesh needs a `vertex` and a `face` element",
        ));
    };
    for (name, n) in [("vertex", nv), ("face", nf)] {
        if n > size {
            return Err(MeshError::format(format!(
                "the PLY header claims {n} {name} elements, more than its {size} bytes can hold"
            )));
        }
    }
    too_many(
        nf,
        max_triangles,
        "the PLY header claims faces for at least",
    )?;
    let ply = parser.read_ply(&mut open()?).map_err(|e| bad(&e))?;
    let empty = Vec::new();
    let vertex = ply.payload.get("vertex").unwrap_or(&empty);
    let face = ply.payload.get("face").unwrap_or(&empty);
    let mut vertices = Vec::with_capacity(vertex.len());
    for (i, v) in vertex.iter().enumerate() {
        let c = |k: &str| v.get(k).and_then(scalar);
        match (c("x"), c("y"), c("z")) {
            (Some(x), Some(y), Some(z)) => vertices.push([x, y, z]),
            _ => {
                return Err(MeshError::format(format!(
                    "PLY vertex {i} has no numeric x, y and z"
                )))
            }
        }
    }
    let mut triangles = Vec::with_capacity(face.len());
    for (i, f) in face.iter().enumerate() {
        let Some(list) = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .and_then(list)
        else {
            return Err(MeshError::format(format!(
                "PLY face {i} has no vertex_indices list"
            )));
        };
        if list.len() < 3 || list.iter().any(|&k| k >= vertices.len() as u64) {
            return Err(MeshError::format(format!(
                "PLY face {i} has {} corners or an index past the {} vertices",
                list.len(),
                vertices.len()
            )));
        }
        for k in 1..list.len() - 1 {
            triangles.push([list[0] as u32, list[k] as u32, list[k + 1] as u32]);
        }
        too_many(
            triangles.len() as u64,
            max_triangles,
            "the PLY file has at least",
        )?;
    }
    Ok(one_group(Format::Ply, vertices, triangles))
}

fn bad(e: &dyn std::fmt::Display) -> MeshError {
    MeshError::format(format!("not a valid PLY file: {e}"))
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

/// A list of vertex indices; a negative index is returned as past any count.
fn list(p: &Property) -> Option<Vec<u64>> {
    fn signed(v: i64) -> u64 {
        u64::try_from(v).unwrap_or(u64::MAX)
    }
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| signed(x as i64)).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as u64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| signed(x as i64)).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as u64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| signed(x as i64)).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as u64).collect(),
        _ => return None,
    })
}
