//! The 3D view's data (`"view"`, `scene-N.view`): what the dashboard draws
//! of a solved scene, in one compact little-endian binary file the browser
//! reads straight into typed arrays (`GET /jobs/{id}/scenes/{n}/view`).
//!
//! Layout: the magic `MSMVIEW1` (8 bytes), the header's length (u32), the
//! header (UTF-8 JSON, padded with spaces to a multiple of 4 bytes), then the
//! arrays, each at the byte offset (from the start of the arrays) and of the
//! type the header names: `positions` (f32 x 3 per node, the undeformed
//! network), `springs` (u32 x 2 per spring, ids of this file's nodes),
//! `displacement` (f32 x 3 per node) and the fields of the scene
//! (`strain`, `force` per spring, f32; `stress` per node, the von Mises
//! stress, f32; `broken_step` per spring, f32: 0 intact, s broke in drying
//! step s, -1 lost with a detached piece). Geometry takes 12 bytes a node
//! and 8 a spring. A subset (below) adds `ids` (u32 per node): each node's
//! id in the network, which the job's live `frame` events use.
//!
//! `frames` is a sequence of displacement fields over the same nodes (f32 x
//! 3 per node each, in one array): the `modes` scene's mode shapes today, a
//! `dynamic` scene's frames later (`kind` says which; `labels` names each).
//!
//! Above [`MAX_SPRINGS`] springs the file keeps the surface layer (nodes
//! next to an empty cell of a grid of about the spring length, see
//! [`surface_nodes`]) and the springs between them, and every k-th of those
//! when still too many: `subset` says which (`all`, `surface`,
//! `surface_decimated`) with the network's own counts beside this file's.
//!
//! A mesh shape adds its surface, `surface_positions` (f32 x 3 per vertex)
//! and `surface_triangles` (u32 x 3), which the page draws translucent around
//! the network: at most [`MAX_SURFACE_TRIANGLES`], else the header's
//! `surface.shown` is false.
//!
//! Each field carries its unit and its colour bar's nice ticks
//! (`crate::plot::ticks`), so the page draws the bar without a tick chooser
//! of its own.

use std::collections::HashSet;
use std::io::Write;

use serde::Serialize;

use crate::artifacts::{spring_length, Fields};
use crate::geometry::mesh::Mesh;
use crate::network::Network;
use crate::plot::ticks;

/// Stored frames of a `dynamic` scene the view shows at most.
pub const VIEW_FRAMES: usize = 200;

/// The file's first bytes.
pub const MAGIC: &[u8; 8] = b"MSMVIEW1";

/// Springs above which the view keeps the surface layer (then a decimated
/// set of it): about what a browser orbits at 30 frames per second.
pub const MAX_SPRINGS: usize = 200_000;

/// Triangles of a mesh shape's surface the view keeps at most (about 2.4
/// MB): a larger mesh is left out of the view, and its header says so.
pub const MAX_SURFACE_TRIANGLES: usize = 200_000;

/// The header's length at most (fields, ticks, labels): for the byte bound.
pub const MAX_HEADER: f64 = 64.0 * 1024.0;

/// One array of the file.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ArrayInfo {
    pub name: &'static str,
    /// `f32` or `u32`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// Values per item (3 for a node's vector, 2 for a spring's ends).
    pub components: usize,
    /// Items (nodes, springs; frames x nodes for `frames`).
    pub count: usize,
    /// Byte offset from the start of the arrays.
    pub offset: usize,
}

/// A field the page can colour by.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FieldInfo {
    /// `displacement_magnitude`, `displacement_x`, ..., `strain`, `force`,
    /// `stress`, `broken_step`.
    pub name: String,
    pub label: String,
    pub unit: &'static str,
    /// `node` or `spring`.
    pub on: &'static str,
    /// The array it reads, and which component (`magnitude` or 0, 1, 2 for
    /// a vector array; `value` for a scalar one).
    pub array: &'static str,
    pub component: String,
    /// The values' extent, and the colour bar's ends and labelled ticks.
    pub min: f64,
    pub max: f64,
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<(f64, String)>,
}

/// The frames (a sequence of displacement fields).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FramesInfo {
    /// `modes` (mode shapes), later `dynamic` (frames in time).
    pub kind: &'static str,
    pub count: usize,
    pub labels: Vec<String>,
    /// The largest displacement of any frame (a0), for the page's scale.
    pub max_displacement: f64,
    /// Each frame's displacement magnitude as a field (its colour bar).
    pub fields: Vec<FieldInfo>,
}

/// The file's header.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Header {
    pub version: u32,
    pub dim: usize,
    /// This file's nodes and springs.
    pub nodes: usize,
    pub springs: usize,
    /// The network's, which a subset leaves out.
    pub network_nodes: usize,
    pub network_springs: usize,
    /// `all`, `surface` or `surface_decimated`.
    pub subset: &'static str,
    /// What the subset is, in words, for the page (empty for `all`).
    pub note: String,
    /// The undeformed network's bounding box.
    pub bounds: [[f64; 3]; 2],
    /// The largest displacement (a0).
    pub max_displacement: f64,
    /// Drying steps (the largest `broken_step`), 0 without.
    pub steps: u32,
    pub arrays: Vec<ArrayInfo>,
    pub fields: Vec<FieldInfo>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames: Option<FramesInfo>,
    /// A mesh shape's surface, drawn translucent around the network: the
    /// arrays `surface_positions` (f32 x 3 per vertex, in the network's
    /// frame) and `surface_triangles` (u32 x 3, vertex ids); absent for a
    /// built-in shape.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface: Option<SurfaceInfo>,
}

/// The mesh shape's surface in the view.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SurfaceInfo {
    pub vertices: usize,
    pub triangles: usize,
    /// False when the mesh has more than [`MAX_SURFACE_TRIANGLES`] (its
    /// arrays are then left out).
    pub shown: bool,
}

/// What the view keeps of a network: its nodes (old ids, in order) and
/// springs (old ids), and the subset's name.
struct Subset {
    nodes: Vec<usize>,
    springs: Vec<usize>,
    kind: &'static str,
}

/// Nodes on the network's surface, without its shape: the nodes whose cell
/// of a grid of the shortest spring's length has an empty neighbour (26 in
/// 3D, 8 in 2D). Exact on a lattice; on a random network some inner nodes
/// next to a sparse cell count too (the view shows them, no harm). Written
/// here: `network::surface` finds the surface from the shape, which an
/// artifact writer does not have.
pub fn surface_nodes(net: &Network) -> Vec<bool> {
    if net.nodes() == 0 {
        return Vec::new();
    }
    // the shortest spring: a lattice's spacing, so that its nodes sit at the
    // cells' centres, one a cell
    let h = net
        .springs
        .rest
        .iter()
        .copied()
        .filter(|&r| r > 0.0)
        .fold(f64::INFINITY, f64::min);
    let h = if h.is_finite() { h } else { 1.0 };
    let mut lo = [f64::INFINITY; 3];
    for p in &net.pos {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
        }
    }
    let cell = |p: &[f64; 3]| -> [i64; 3] {
        std::array::from_fn(|c| ((p[c] - lo[c]) / h + 0.5).floor() as i64)
    };
    let occupied: HashSet<[i64; 3]> = net.pos.iter().map(cell).collect();
    let reach: i64 = 1;
    let zr = if net.dim == 3 { reach } else { 0 };
    net.pos
        .iter()
        .map(|p| {
            let c = cell(p);
            (-reach..=reach).any(|dx| {
                (-reach..=reach).any(|dy| {
                    (-zr..=zr).any(|dz| !occupied.contains(&[c[0] + dx, c[1] + dy, c[2] + dz]))
                })
            })
        })
        .collect()
}

/// The nodes and springs the view keeps: all of them up to [`MAX_SPRINGS`],
/// else the surface layer's (and every broken spring), then every k-th.
fn subset(net: &Network, broken: &[u32]) -> Subset {
    let m = net.springs.len();
    if m <= MAX_SPRINGS {
        return Subset {
            nodes: (0..net.nodes()).collect(),
            springs: (0..m).collect(),
            kind: "all",
        };
    }
    let surface = if net.dim == 3 {
        surface_nodes(net)
    } else {
        vec![true; net.nodes()]
    };
    let sp = &net.springs;
    let mut springs: Vec<usize> = (0..m)
        .filter(|&s| {
            (surface[sp.i[s] as usize] && surface[sp.j[s] as usize])
                || broken.get(s).is_some_and(|&b| b > 0)
        })
        .collect();
    let mut kind = "surface";
    if springs.len() > MAX_SPRINGS {
        let stride = springs.len().div_ceil(MAX_SPRINGS);
        springs = springs.into_iter().step_by(stride).collect();
        kind = "surface_decimated";
    }
    let mut keep = vec![false; net.nodes()];
    for &s in &springs {
        keep[sp.i[s] as usize] = true;
        keep[sp.j[s] as usize] = true;
    }
    Subset {
        nodes: (0..net.nodes()).filter(|&v| keep[v]).collect(),
        springs,
        kind,
    }
}

/// A field's colour bar: the values' extent and nice ticks over it. `at`:
/// on which items (`node`, `spring`), the array and its component.
fn field(
    name: &str,
    label: &str,
    unit: &'static str,
    at: (&'static str, &'static str, &str),
    values: impl Iterator<Item = f64> + Clone,
    integer: bool,
) -> FieldInfo {
    let (min, max) = values
        .clone()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (min, max) = if min <= max { (min, max) } else { (0.0, 0.0) };
    let t = ticks::linear([min, max], integer);
    let (on, array, component) = at;
    FieldInfo {
        name: name.into(),
        label: label.into(),
        unit,
        on,
        array,
        component: component.into(),
        min,
        max,
        // the ticks' ends may sit a rounding error inside the values
        lo: t.lo.min(min),
        hi: t.hi.max(max),
        ticks: t.major.into_iter().map(|(v, l)| (v, l.text())).collect(),
    }
}

/// The von Mises stress of a Voigt tensor (xx yy zz yz xz xy).
fn von_mises(s: &[f64; 6]) -> f64 {
    let [xx, yy, zz, yz, xz, xy] = *s;
    (0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2))
        + 3.0 * (yz * yz + xz * xz + xy * xy))
        .sqrt()
}

/// The arrays being laid out, and the header's list of them.
#[derive(Default)]
struct Arrays {
    bytes: Vec<u8>,
    info: Vec<ArrayInfo>,
}

impl Arrays {
    fn f32s(&mut self, name: &'static str, components: usize, values: &[f32]) {
        self.info.push(ArrayInfo {
            name,
            kind: "f32",
            components,
            count: values.len() / components,
            offset: self.bytes.len(),
        });
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn u32s(&mut self, name: &'static str, components: usize, values: &[u32]) {
        self.info.push(ArrayInfo {
            name,
            kind: "u32",
            components,
            count: values.len() / components,
            offset: self.bytes.len(),
        });
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// A displacement field per dof as f32 x 3 per kept node.
fn vectors(d: usize, nodes: &[usize], u: &[f64]) -> Vec<f32> {
    let mut out = Vec::with_capacity(3 * nodes.len());
    for &v in nodes {
        for c in 0..3 {
            out.push(if c < d {
                u.get(d * v + c).copied().unwrap_or(0.0) as f32
            } else {
                0.0
            });
        }
    }
    out
}

/// The header and arrays of the view of `net` in the state `f`.
pub fn build(net: &Network, f: &Fields, mesh: Option<&Mesh>) -> (Header, Vec<u8>) {
    let d = net.dim;
    let sp = &net.springs;
    let keep = subset(net, &f.broken_step);
    let mut new_id = vec![u32::MAX; net.nodes()];
    for (k, &v) in keep.nodes.iter().enumerate() {
        new_id[v] = k as u32;
    }
    let mut arrays = Arrays::default();
    let positions: Vec<f32> = keep
        .nodes
        .iter()
        .flat_map(|&v| net.pos[v].map(|x| x as f32))
        .collect();
    arrays.f32s("positions", 3, &positions);
    // a subset names each node's id in the network, for the frames a
    // `dynamic` scene streams by network id
    if keep.kind != "all" {
        let ids: Vec<u32> = keep.nodes.iter().map(|&v| v as u32).collect();
        arrays.u32s("ids", 1, &ids);
    }
    let pairs: Vec<u32> = keep
        .springs
        .iter()
        .flat_map(|&s| [new_id[sp.i[s] as usize], new_id[sp.j[s] as usize]])
        .collect();
    arrays.u32s("springs", 2, &pairs);
    let u = &f.displacement;
    let disp = vectors(d, &keep.nodes, u);
    arrays.f32s("displacement", 3, &disp);
    let mut fields = Vec::new();
    let mag = |k: usize| {
        let x = &disp[3 * k..3 * k + 3];
        ((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) as f64).sqrt()
    };
    let nk = keep.nodes.len();
    let max_displacement = (0..nk).map(mag).fold(0.0, f64::max);
    fields.push(field(
        "displacement_magnitude",
        "displacement |u|",
        "a0",
        ("node", "displacement", "magnitude"),
        (0..nk).map(mag),
        false,
    ));
    for (c, axis) in ["x", "y", "z"].iter().enumerate().take(d) {
        fields.push(field(
            &format!("displacement_{axis}"),
            &format!("displacement u{axis}"),
            "a0",
            ("node", "displacement", &c.to_string()),
            (0..nk).map(|k| disp[3 * k + c] as f64),
            false,
        ));
    }
    let removed = |s: usize| f.removed.get(s).copied().unwrap_or(false);
    let has_u = u.len() == d * net.nodes();
    if has_u {
        let strain: Vec<f32> = keep
            .springs
            .iter()
            .map(|&s| (spring_length(net, u, s) / sp.rest[s] - 1.0) as f32)
            .collect();
        let force: Vec<f32> = keep
            .springs
            .iter()
            .map(|&s| (sp.k[s] * (spring_length(net, u, s) - sp.rest[s])) as f32)
            .collect();
        // a broken spring carries nothing: its extent is left out of the bar
        let intact = |vals: &[f32]| {
            let kept: Vec<f64> = keep
                .springs
                .iter()
                .zip(vals)
                .filter(|(s, _)| !removed(**s))
                .map(|(_, &x)| x as f64)
                .collect();
            kept
        };
        let s_intact = intact(&strain);
        let f_intact = intact(&force);
        fields.push(field(
            "strain",
            "spring strain L/L0 − 1",
            "1",
            ("spring", "strain", "value"),
            s_intact.iter().copied(),
            false,
        ));
        fields.push(field(
            "force",
            "spring force k (L − L0), tension positive",
            "k0 a0",
            ("spring", "force", "value"),
            f_intact.iter().copied(),
            false,
        ));
        arrays.f32s("strain", 1, &strain);
        arrays.f32s("force", 1, &force);
    }
    if f.node_stress.len() == net.nodes() {
        let stress: Vec<f32> = keep
            .nodes
            .iter()
            .map(|&v| von_mises(&f.node_stress[v]) as f32)
            .collect();
        fields.push(field(
            "stress",
            "node stress (von Mises)",
            if d == 3 { "k0/a0" } else { "k0" },
            ("node", "stress", "value"),
            stress.iter().map(|&x| x as f64),
            false,
        ));
        arrays.f32s("stress", 1, &stress);
    }
    let mut steps = 0;
    if !f.broken_step.is_empty() || !f.removed.is_empty() {
        let broken: Vec<f32> = keep
            .springs
            .iter()
            .map(|&s| match f.broken_step.get(s).copied().unwrap_or(0) {
                0 if removed(s) => -1.0,
                b => b as f32,
            })
            .collect();
        steps = f.broken_step.iter().copied().max().unwrap_or(0);
        fields.push(field(
            "broken_step",
            "drying step a spring broke in",
            "step",
            ("spring", "broken_step", "value"),
            broken.iter().filter(|&&b| b > 0.0).map(|&x| x as f64),
            true,
        ));
        arrays.f32s("broken_step", 1, &broken);
    }
    // the mode shapes, or a dynamic scene's stored frames (at most
    // VIEW_FRAMES of them, evenly spaced)
    let timed: Vec<&super::frames::StoredFrame> = {
        let n = f.frames.len();
        let step = n.div_ceil(VIEW_FRAMES).max(1);
        f.frames.iter().step_by(step).collect()
    };
    let count = if f.modes.is_empty() {
        timed.len()
    } else {
        f.modes.len()
    };
    let frames = (count > 0).then(|| {
        let mut all = Vec::with_capacity(3 * nk * count);
        let mut labels = Vec::with_capacity(count);
        if f.modes.is_empty() {
            for fr in &timed {
                for &v in &keep.nodes {
                    for c in 0..3 {
                        all.push(if c < d {
                            fr.displacement[d * v + c]
                        } else {
                            0.0
                        });
                    }
                }
                labels.push(format!("t = {:.4} (step {})", fr.time, fr.step));
            }
        } else {
            for (k, m) in f.modes.iter().enumerate() {
                all.extend(vectors(d, &keep.nodes, m));
                labels.push(format!("mode {}", k + 1));
            }
        }
        let dynamic = f.modes.is_empty();
        let biggest = all
            .chunks_exact(3)
            .map(|x| ((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) as f64).sqrt())
            .fold(0.0, f64::max);
        let fields = all
            .chunks_exact(3 * nk.max(1))
            .enumerate()
            .map(|(k, frame)| {
                field(
                    &format!("frame_{}", k + 1),
                    &if dynamic {
                        format!("|u| at {}", labels[k])
                    } else {
                        format!("mode {} shape |u| (normalised)", k + 1)
                    },
                    if dynamic { "a0" } else { "1" },
                    ("node", "frames", "magnitude"),
                    frame
                        .chunks_exact(3)
                        .map(|x| ((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) as f64).sqrt()),
                    false,
                )
            })
            .collect();
        arrays.f32s("frames", 3, &all);
        FramesInfo {
            fields,
            kind: if dynamic { "dynamic" } else { "modes" },
            count,
            labels,
            max_displacement: biggest,
        }
    });
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &v in &keep.nodes {
        for c in 0..3 {
            lo[c] = lo[c].min(net.pos[v][c]);
            hi[c] = hi[c].max(net.pos[v][c]);
        }
    }
    if keep.nodes.is_empty() {
        (lo, hi) = ([0.0; 3], [0.0; 3]);
    }
    let note = match keep.kind {
        "all" => String::new(),
        kind => format!(
            "{} of the network's {} springs: the surface layer{} (the view keeps at most {MAX_SPRINGS})",
            keep.springs.len(),
            sp.len(),
            if kind == "surface_decimated" {
                ", every k-th spring of it"
            } else {
                ""
            }
        ),
    };
    let surface = mesh.map(|m| {
        let shown = m.triangles().len() <= MAX_SURFACE_TRIANGLES;
        if shown {
            let xyz: Vec<f32> = m
                .vertices()
                .iter()
                .flat_map(|v| v.map(|x| x as f32))
                .collect();
            arrays.f32s("surface_positions", 3, &xyz);
            let tri: Vec<u32> = m.triangles().iter().flatten().copied().collect();
            arrays.u32s("surface_triangles", 3, &tri);
        }
        SurfaceInfo {
            vertices: m.vertices().len(),
            triangles: m.triangles().len(),
            shown,
        }
    });
    let header = Header {
        version: 1,
        dim: d,
        nodes: nk,
        springs: keep.springs.len(),
        network_nodes: net.nodes(),
        network_springs: sp.len(),
        subset: keep.kind,
        note,
        bounds: [lo, hi],
        max_displacement,
        steps,
        arrays: arrays.info,
        fields,
        frames,
        surface,
    };
    (header, arrays.bytes)
}

/// Write the view of `net` in the state `f`, with the mesh shape's surface.
pub fn write(
    mut w: impl Write,
    net: &Network,
    f: &Fields,
    mesh: Option<&Mesh>,
) -> std::io::Result<()> {
    let (header, arrays) = build(net, f, mesh);
    let mut json = serde_json::to_vec(&header).map_err(std::io::Error::other)?;
    while !(MAGIC.len() + 4 + json.len()).is_multiple_of(4) {
        json.push(b' ');
    }
    w.write_all(MAGIC)?;
    w.write_all(&(json.len() as u32).to_le_bytes())?;
    w.write_all(&json)?;
    w.write_all(&arrays)?;
    w.flush()
}

/// A view file read back: its header (as JSON) and its arrays' bytes. For
/// tests and tools; the page reads it in JavaScript.
pub fn read(bytes: &[u8]) -> Result<(serde_json::Value, &[u8]), String> {
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err("not a view file (no MSMVIEW1 magic)".into());
    }
    let len = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")) as usize;
    let end = 12usize
        .checked_add(len)
        .filter(|&e| e <= bytes.len())
        .ok_or("the header runs past the file")?;
    let header = serde_json::from_slice(&bytes[12..end]).map_err(|e| e.to_string())?;
    Ok((header, &bytes[end..]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::artifacts::tests::cubic_box;

    /// The header's entry of array `name`.
    fn array(h: &serde_json::Value, name: &str) -> serde_json::Value {
        h["arrays"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["name"] == name)
            .unwrap()
            .clone()
    }

    fn floats(arrays: &[u8], a: &serde_json::Value) -> Vec<f32> {
        let (off, n) = (
            a["offset"].as_u64().unwrap() as usize,
            a["count"].as_u64().unwrap() as usize * a["components"].as_u64().unwrap() as usize,
        );
        arrays[off..off + 4 * n]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect()
    }

    /// A mesh shape's surface rides along: its vertices and triangles as
    /// they are, and the header's counts.
    #[test]
    fn a_mesh_shapes_surface_is_in_the_view() {
        use crate::geometry::mesh::{Format as MeshFormat, Mesh};
        let net = cubic_box([2.0, 2.0, 2.0], 1.0);
        let fields = Fields {
            displacement: vec![0.0; 3 * net.nodes()],
            removed: vec![false; net.springs.len()],
            broken_step: vec![0; net.springs.len()],
            ..Fields::default()
        };
        // a tetrahedron, outward
        let v = vec![
            [0.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [0.0, 3.0, 0.0],
            [0.0, 0.0, 3.0],
        ];
        let t = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let mesh = Mesh::new(MeshFormat::Stl, v, t, vec![0; 4], vec!["all".into()], 100).unwrap();
        let mut bytes = Vec::new();
        write(&mut bytes, &net, &fields, Some(&mesh)).unwrap();
        let (h, arrays) = read(&bytes).unwrap();
        assert_eq!(h["surface"]["triangles"], 4);
        assert_eq!(h["surface"]["vertices"], 4);
        assert_eq!(h["surface"]["shown"], true);
        let by = |name: &str| array(&h, name);
        let xyz = floats(arrays, &by("surface_positions"));
        let mv: Vec<f32> = mesh
            .vertices()
            .iter()
            .flat_map(|p| p.map(|x| x as f32))
            .collect();
        assert_eq!(xyz, mv);
        let tri = &by("surface_triangles");
        assert_eq!(
            (tri["type"].as_str(), tri["count"].as_u64()),
            (Some("u32"), Some(4))
        );
        let o = tri["offset"].as_u64().unwrap() as usize;
        let ids: Vec<u32> = arrays[o..o + 48]
            .chunks(4)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        let want: Vec<u32> = mesh.triangles().iter().flatten().copied().collect();
        assert_eq!(ids, want);
        // without a mesh, no surface
        let mut plain = Vec::new();
        write(&mut plain, &net, &fields, None).unwrap();
        assert!(read(&plain).unwrap().0.get("surface").is_none());
    }

    #[test]
    fn a_small_network_is_kept_whole_within_its_byte_budget() {
        let net = cubic_box([4.0, 2.0, 2.0], 1.0);
        let (n, m) = (net.nodes(), net.springs.len());
        let fields = Fields {
            displacement: (0..3 * n).map(|i| 0.01 * i as f64).collect(),
            removed: (0..m).map(|s| s == 3).collect(),
            broken_step: (0..m).map(|s| u32::from(s == 3) * 2).collect(),
            modes: vec![vec![0.5; 3 * n]; 2],
            ..Fields::default()
        };
        let mut bytes = Vec::new();
        write(&mut bytes, &net, &fields, None).unwrap();
        let (h, arrays) = read(&bytes).unwrap();
        assert_eq!(h["subset"], "all");
        assert_eq!(h["nodes"], n);
        assert_eq!(h["springs"], m);
        assert_eq!(h["steps"], 2);
        assert_eq!(h["frames"]["count"], 2);
        let by = |name: &str| array(&h, name);
        // geometry: 12 bytes a node, 8 a spring
        assert_eq!(by("springs")["offset"], 12 * n);
        assert_eq!(by("displacement")["offset"], 12 * n + 8 * m);
        let u = floats(arrays, &by("displacement"));
        assert_eq!(u[7], 0.07);
        let broken = floats(arrays, &by("broken_step"));
        assert_eq!((broken[3], broken[4]), (2.0, 0.0));
        // the colour bar's ticks cover the field
        let mag = &h["fields"][0];
        assert_eq!(mag["name"], "displacement_magnitude");
        assert!(mag["lo"].as_f64().unwrap() <= mag["min"].as_f64().unwrap());
        assert!(mag["hi"].as_f64().unwrap() >= mag["max"].as_f64().unwrap());
        assert!(mag["ticks"].as_array().unwrap().len() >= 2);
        // the header is padded to a multiple of 4
        assert_eq!((bytes.len() - arrays.len()) % 4, 0);
        let bound = crate::artifacts::Format::View.max_bytes(n as f64, m as f64, 3.0)
            + crate::artifacts::format::view_frames_bytes(n as f64, 2.0);
        assert!((bytes.len() as f64) <= bound, "{} > {bound}", bytes.len());
    }

    #[test]
    fn a_network_over_the_budget_keeps_its_surface_layer() {
        let net = cubic_box([31.0, 31.0, 31.0], 1.0);
        let (n, m) = (net.nodes(), net.springs.len());
        assert!(m > MAX_SPRINGS, "{m} springs");
        let fields = Fields {
            displacement: vec![0.0; 3 * n],
            ..Fields::default()
        };
        let mut bytes = Vec::new();
        write(&mut bytes, &net, &fields, None).unwrap();
        let (h, arrays) = read(&bytes).unwrap();
        assert_eq!(h["subset"], "surface");
        assert_eq!(h["network_springs"], m);
        assert!(h["note"].as_str().unwrap().contains("surface layer"));
        let kept = h["springs"].as_u64().unwrap() as usize;
        assert!(0 < kept && kept <= MAX_SPRINGS, "{kept}");
        // every node kept lies on a face of the cube
        let pos = &arrays[..12 * h["nodes"].as_u64().unwrap() as usize];
        for p in pos.chunks_exact(12) {
            let x: Vec<f32> = p
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect();
            assert!(x.iter().any(|&c| c <= 0.5 || c >= 30.5), "{x:?}");
        }
        // each kept node names its network node, whose position it has
        let ids = h["arrays"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["name"] == "ids")
            .expect("a subset carries ids")
            .clone();
        let off = ids["offset"].as_u64().unwrap() as usize;
        let ids: Vec<u32> = arrays[off..off + 4 * ids["count"].as_u64().unwrap() as usize]
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(ids.len(), h["nodes"].as_u64().unwrap() as usize);
        assert!(ids.windows(2).all(|w| w[0] < w[1]));
        for (k, &v) in ids.iter().enumerate().step_by(97) {
            let p = &pos[12 * k..12 * k + 12];
            let x = f32::from_le_bytes(p[..4].try_into().unwrap());
            assert_eq!(
                x, net.pos[v as usize][0] as f32,
                "node {k} is network node {v}"
            );
        }
        let bound = crate::artifacts::Format::View.max_bytes(n as f64, m as f64, 3.0);
        assert!((bytes.len() as f64) <= bound, "{} > {bound}", bytes.len());
    }

    #[test]
    fn the_surface_of_a_lattice_is_its_outer_layer() {
        let net = cubic_box([4.0, 4.0, 4.0], 1.0);
        let surface = surface_nodes(&net);
        let (lo, hi) = (
            net.pos.iter().fold(f64::INFINITY, |a, p| a.min(p[0])),
            net.pos.iter().fold(f64::NEG_INFINITY, |a, p| a.max(p[0])),
        );
        for (v, p) in net.pos.iter().enumerate() {
            let outer = (0..3).any(|c| {
                let (l, h) = (
                    net.pos.iter().fold(f64::INFINITY, |a, q| a.min(q[c])),
                    net.pos.iter().fold(f64::NEG_INFINITY, |a, q| a.max(q[c])),
                );
                p[c] <= l + 1e-9 || p[c] >= h - 1e-9
            });
            assert_eq!(surface[v], outer, "node {v} at {p:?} ({lo}..{hi})");
        }
    }
}
