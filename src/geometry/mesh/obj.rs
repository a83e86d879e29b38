//! Wavefront OBJ through `tobj`, its `o` and `g` groups kept as named face
//! groups (groups of the same name are one group). Polygons are fanned into
//! triangles by `tobj`; points and lines are ignored. The triangles are
//! counted in a first streaming pass, so a file over `max_triangles` is
//! refused before `tobj` holds it.

use std::io::{BufRead, BufReader};
use std::path::Path;

use super::check::Raw;
use super::error::{MeshError, Problem};
use super::read::{too_many, Format};

pub(crate) fn read(path: &Path, max_triangles: usize) -> Result<Raw, MeshError> {
    let open = || {
        std::fs::File::open(path)
            .map(BufReader::new)
            .map_err(|e| MeshError::new(Problem::Io, format!("cannot read the OBJ file: {e}")))
    };
    let mut count: u64 = 0;
    for line in open()?.split(b'\n') {
        let line = line.map_err(|e| MeshError::format(format!("OBJ file unreadable: {e}")))?;
        if line.starts_with(b"f ") || line.starts_with(b"f\t") {
            let corners = line[1..]
                .split(|c| c.is_ascii_whitespace())
                .filter(|w| !w.is_empty())
                .count();
            count += corners.saturating_sub(2) as u64;
            too_many(count, max_triangles, "the OBJ file has at least")?;
        }
    }
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _materials) = tobj::load_obj_buf(&mut open()?, &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| MeshError::format(format!("not a valid OBJ file: {e}")))?;
    let mut raw = Raw {
        format: Format::Obj,
        vertices: Vec::new(),
        triangles: Vec::new(),
        group: Vec::new(),
        group_names: Vec::new(),
    };
    for model in models {
        let name = if model.name.is_empty() || model.name == "unnamed_object" {
            "obj".to_string()
        } else {
            model.name.clone()
        };
        let g = match raw.group_names.iter().position(|n| *n == name) {
            Some(g) => g,
            None => {
                raw.group_names.push(name);
                raw.group_names.len() - 1
            }
        } as u32;
        let base = raw.vertices.len() as u32;
        let p = &model.mesh.positions;
        raw.vertices
            .extend(p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
        let nv = (p.len() / 3) as u32;
        for t in model.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= nv) {
                return Err(MeshError::format(format!(
                    "the OBJ group {:?} has a face with a vertex index past its {nv} vertices",
                    model.name
                )));
            }
            raw.triangles.push([base + t[0], base + t[1], base + t[2]]);
            raw.group.push(g);
        }
    }
    Ok(raw)
}
