//! Reading a mesh file: the format from the content (magic bytes), the file
//! name's extension only where the content leaves it open, then the format's
//! reader (one file each) and the check. Every reader is bounded before it
//! allocates: the triangles a file can hold follow from its size, and a
//! header that claims more than that (or more than `max_triangles`) is
//! refused before anything is read.

use std::io::Read;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::check::Raw;
use super::error::{MeshError, Problem};
use super::Mesh;

/// The file formats msm reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    Stl,
    Obj,
    Ply,
    /// glTF 2.0, as JSON (`.gltf`, buffers embedded as data URIs) or binary
    /// (`.glb`).
    Gltf,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Stl => "stl",
            Format::Obj => "obj",
            Format::Ply => "ply",
            Format::Gltf => "gltf",
        }
    }

    fn from_extension(ext: &str) -> Option<Format> {
        match ext.to_ascii_lowercase().as_str() {
            "stl" => Some(Format::Stl),
            "obj" => Some(Format::Obj),
            "ply" => Some(Format::Ply),
            "gltf" | "glb" => Some(Format::Gltf),
            _ => None,
        }
    }
}

/// The format of a file that starts with `head` (its first bytes, 512 or
/// all of a shorter file) and has `size` bytes; `hint` is a file name or an
/// extension, used only where the content does not tell.
pub fn sniff(head: &[u8], size: u64, hint: Option<&str>) -> Result<Format, MeshError> {
    if head.starts_with(b"glTF") {
        return Ok(Format::Gltf);
    }
    if head.starts_with(b"ply") && head.get(3).is_some_and(|c| c.is_ascii_whitespace()) {
        return Ok(Format::Ply);
    }
    if super::stl::is_binary(head, size) {
        return Ok(Format::Stl);
    }
    let text = String::from_utf8_lossy(head);
    let trimmed = text.trim_start();
    if trimmed.starts_with("solid") {
        return Ok(Format::Stl);
    }
    if trimmed.starts_with('{') && text.contains("\"asset\"") {
        return Ok(Format::Gltf);
    }
    let hinted = hint.and_then(|h| {
        let ext = h.rsplit('.').next().unwrap_or(h);
        Format::from_extension(ext)
    });
    if let Some(f) = hinted {
        return Ok(f);
    }
    // OBJ has no magic: lines of `v`, `f`, `o`, `g`, `#`
    let obj_like = text.lines().take(20).any(|l| {
        let l = l.trim_start();
        l.starts_with("v ") || l.starts_with("f ") || l.starts_with("o ") || l.starts_with("g ")
    });
    if obj_like {
        return Ok(Format::Obj);
    }
    Err(MeshError::format(
        "not a mesh file msm reads: expected STL (binary or ASCII), OBJ, PLY or glTF 2.0 (.gltf or .glb)",
    ))
}

/// Read, check and index the mesh in `path`; `hint` (a file name or an
/// extension) helps only where the content leaves the format open.
pub fn read_path(path: &Path, hint: Option<&str>, max_triangles: usize) -> Result<Mesh, MeshError> {
    let io = |e: std::io::Error| {
        MeshError::new(
            Problem::Io,
            format!("cannot read the mesh file {}: {e}", path.display()),
        )
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    let mut head = Vec::with_capacity(512);
    (&mut file).take(512).read_to_end(&mut head).map_err(io)?;
    let name = path.file_name().and_then(|n| n.to_str());
    let format = sniff(&head, size, hint.or(name))?;
    let raw = match format {
        Format::Stl => super::stl::read(path, size, max_triangles)?,
        Format::Obj => super::obj::read(path, max_triangles)?,
        Format::Ply => super::ply::read(path, size, max_triangles)?,
        Format::Gltf => {
            // glTF buffers are addressed by offset: the file is read whole
            // (its size is bounded by the upload limit)
            let bytes = std::fs::read(path).map_err(io)?;
            super::gltf::read(&bytes, max_triangles)?
        }
    };
    super::check::checked(raw, max_triangles)
}

/// [`read_path`] for content in memory (tests, small files).
pub fn read_bytes(
    bytes: &[u8],
    hint: Option<&str>,
    max_triangles: usize,
) -> Result<Mesh, MeshError> {
    let dir = std::env::temp_dir().join(format!(
        "msm-mesh-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).map_err(|e| MeshError::new(Problem::Io, e.to_string()))?;
    let path = dir.join("mesh");
    let out = std::fs::write(&path, bytes)
        .map_err(|e| MeshError::new(Problem::Io, e.to_string()))
        .and_then(|()| read_path(&path, hint, max_triangles));
    let _ = std::fs::remove_dir_all(&dir);
    out
}

static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Refuse more triangles than the limit, naming both.
pub(crate) fn too_many(count: u64, max_triangles: usize, what: &str) -> Result<(), MeshError> {
    if count > max_triangles as u64 {
        return Err(MeshError::new(
            Problem::TooManyTriangles,
            format!(
                "{what} {count} triangles, over the limit of {max_triangles} (--max-triangles)"
            ),
        ));
    }
    Ok(())
}

/// One group named after the format, for the formats without groups.
pub(crate) fn one_group(format: Format, vertices: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Raw {
    Raw {
        format,
        group: vec![0; triangles.len()],
        vertices,
        triangles,
        group_names: vec![format.name().to_string()],
    }
}
