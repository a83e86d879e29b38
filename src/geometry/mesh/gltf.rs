//! glTF 2.0 through the `gltf` crate: binary (`.glb`, its BIN chunk) or JSON
//! with its buffers embedded as base64 data URIs (an uploaded file stands
//! alone: a buffer in another file is refused, upload the `.glb`). The
//! triangle primitives of every node of the default scene (or of every
//! scene's roots when none is default), in world coordinates; a node's group
//! is its name, or its mesh's name, or `mesh<index>`.

use base64::Engine as _;

use super::check::Raw;
use super::error::MeshError;
use super::read::{too_many, Format};

pub(crate) fn read(bytes: &[u8], max_triangles: usize) -> Result<Raw, MeshError> {
    let gltf = gltf::Gltf::from_slice(bytes)
        .map_err(|e| MeshError::format(format!("not a valid glTF 2.0 file: {e}")))?;
    let mut buffers: Vec<Vec<u8>> = Vec::new();
    for buffer in gltf.document.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                MeshError::format("the glTF file names a binary chunk it does not have")
            })?,
            gltf::buffer::Source::Uri(uri) => {
                let Some(b64) = uri
                    .strip_prefix("data:")
                    .and_then(|rest| rest.split_once(";base64,"))
                    .map(|(_, d)| d)
                else {
                    return Err(MeshError::format(format!(
                        "the glTF buffer {} is in another file ({uri}); upload a .glb, or embed the buffer as a data URI",
                        buffer.index()
                    )));
                };
                base64::engine::general_purpose::STANDARD
                    .decode(b64)
                    .map_err(|e| {
                        MeshError::format(format!("glTF buffer {}: {e}", buffer.index()))
                    })?
            }
        };
        if data.len() < buffer.length() {
            return Err(MeshError::format(format!(
                "the glTF buffer {} has {} bytes, fewer than the {} it declares",
                buffer.index(),
                data.len(),
                buffer.length()
            )));
        }
        buffers.push(data);
    }
    let mut raw = Raw {
        format: Format::Gltf,
        vertices: Vec::new(),
        triangles: Vec::new(),
        group: Vec::new(),
        group_names: Vec::new(),
    };
    let roots: Vec<gltf::Node> = match gltf.document.default_scene() {
        Some(s) => s.nodes().collect(),
        None => gltf.document.scenes().flat_map(|s| s.nodes()).collect(),
    };
    let mut stack: Vec<(gltf::Node, [[f64; 4]; 4])> =
        roots.into_iter().map(|n| (n, IDENTITY)).collect();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > gltf.document.nodes().len() * 4 + 16 {
            return Err(MeshError::format("the glTF node hierarchy has a cycle"));
        }
        let local = node.transform().matrix().map(|c| c.map(f64::from));
        let world = mul(&parent, &local);
        for child in node.children() {
            stack.push((child, world));
        }
        let Some(mesh) = node.mesh() else { continue };
        let name = node
            .name()
            .or(mesh.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("mesh{}", mesh.index()));
        let g = match raw.group_names.iter().position(|n| *n == name) {
            Some(g) => g,
            None => {
                raw.group_names.push(name);
                raw.group_names.len() - 1
            }
        } as u32;
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(MeshError::format(format!(
                    "glTF mesh {:?} has a primitive of mode {:?}; msm reads triangles only",
                    mesh.name().unwrap_or(""),
                    prim.mode()
                )));
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
            let Some(positions) = reader.read_positions() else {
                return Err(MeshError::format(
                    "a glTF primitive has no POSITION attribute",
                ));
            };
            let base = raw.vertices.len() as u32;
            let n = positions.len() as u32;
            raw.vertices.extend(positions.map(|p| apply(&world, p)));
            let before = raw.triangles.len();
            match reader.read_indices() {
                Some(indices) => {
                    let idx: Vec<u32> = indices.into_u32().collect();
                    too_many(
                        (before + idx.len() / 3) as u64,
                        max_triangles,
                        "the glTF file has at least",
                    )?;
                    if idx.iter().any(|&i| i >= n) || !idx.len().is_multiple_of(3) {
                        return Err(MeshError::format(
                            "a glTF primitive's indices are not whole triangles of its vertices",
                        ));
                    }
                    raw.triangles.extend(
                        idx.chunks_exact(3)
                            .map(|t| [base + t[0], base + t[1], base + t[2]]),
                    );
                }
                None => {
                    too_many(
                        (before as u64) + n as u64 / 3,
                        max_triangles,
                        "the glTF file has at least",
                    )?;
                    raw.triangles.extend(
                        (0..n / 3).map(|t| [base + 3 * t, base + 3 * t + 1, base + 3 * t + 2]),
                    );
                }
            }
            raw.group
                .extend(std::iter::repeat_n(g, raw.triangles.len() - before));
        }
    }
    Ok(raw)
}

const IDENTITY: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Column-major 4x4 product a * b.
fn mul(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut out = [[0.0; 4]; 4];
    for c in 0..4 {
        for r in 0..4 {
            out[c][r] = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    out
}

fn apply(m: &[[f64; 4]; 4], p: [f32; 3]) -> [f64; 3] {
    let p = p.map(f64::from);
    std::array::from_fn(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
}
