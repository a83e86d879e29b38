//! A mesh face group split over the nodes of its region: each face is cut
//! into n x n equal sub-triangles (n = 8 per spacing along its middle edge,
//! as a plane region samples 8 x 8 points per cell), and each sub-triangle's
//! area and area-weighted outward normal go to the region node nearest its
//! centroid. The parts sum to the group's area and area-weighted normal
//! exactly (up to rounding), whatever the nodes; when a face is a lattice-
//! aligned rectangle whose cells n divides, each sub-triangle lies in one
//! cell and a node's part is exactly its cell's, as on a built-in box.

use crate::geometry::mesh::Mesh;
use crate::geometry::Vec3;
use crate::network::cells::CellList;
use crate::network::Network;

use super::estimate::spacing;

/// Sub-triangles per spacing along a face's middle edge.
const PER_SPACING: f64 = 8.0;
/// Most sub-triangles of one group.
const MAX_SAMPLES: f64 = 4.0e6;

/// One node's part of the group's faces.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Part {
    /// Area (a0^2).
    pub area: f64,
    /// Area times the outward unit normal (a0^2).
    pub normal: Vec3,
}

fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(v: &Vec3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Each node's part (in the order of `nodes`, non-empty) of the faces of the
/// mesh's group `group` (which exists).
pub fn parts(net: &Network, mesh: &Mesh, group: &str, nodes: &[u32]) -> Vec<Part> {
    let v = mesh.vertices();
    let tri = mesh.triangles();
    let faces: Vec<usize> = mesh
        .groups()
        .into_iter()
        .find(|g| g.name == group)
        .map(|g| g.triangles)
        .unwrap_or_default();
    let s = spacing(net);
    // subdivisions per face, fewer when the group would take too many
    let mut divs: Vec<f64> = faces
        .iter()
        .map(|&t| {
            let [a, b, c] = tri[t].map(|k| v[k as usize]);
            let mut e = [norm(&sub(&b, &a)), norm(&sub(&c, &b)), norm(&sub(&a, &c))];
            e.sort_by(f64::total_cmp);
            (PER_SPACING * (e[1] / s).ceil()).max(1.0)
        })
        .collect();
    let total: f64 = divs.iter().map(|n| n * n).sum();
    if total > MAX_SAMPLES {
        let f = (MAX_SAMPLES / total).sqrt();
        divs.iter_mut().for_each(|n| *n = (*n * f).floor().max(1.0));
    }
    let pos: Vec<Vec3> = nodes.iter().map(|&k| net.pos[k as usize]).collect();
    let reach = 2.0 * s;
    let cells = CellList::new(&pos, reach);
    let d2 = |j: usize, q: &Vec3| (0..3).map(|k| (pos[j][k] - q[k]).powi(2)).sum::<f64>();
    let nearest = |q: &Vec3| -> usize {
        let near = cells.within(&pos, q, reach);
        let pick = |it: &mut dyn Iterator<Item = usize>| {
            it.min_by(|&x, &y| d2(x, q).total_cmp(&d2(y, q)).then(x.cmp(&y)))
        };
        pick(&mut near.iter().map(|&j| j as usize))
            .or_else(|| pick(&mut (0..pos.len())))
            .expect("a group region has nodes")
    };
    let mut out = vec![Part::default(); nodes.len()];
    for (&t, &n) in faces.iter().zip(&divs) {
        let [a, b, c] = tri[t].map(|k| v[k as usize]);
        let (u, w) = (sub(&b, &a), sub(&c, &a));
        let cross = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let n2 = n * n;
        let normal = cross.map(|x| 0.5 * x / n2);
        let area = norm(&normal);
        let steps = n as usize;
        let mut give = |i: f64, j: f64| {
            let q = [0, 1, 2].map(|k| a[k] + i / n * u[k] + j / n * w[k]);
            let p = &mut out[nearest(&q)];
            p.area += area;
            (0..3).for_each(|k| p.normal[k] += normal[k]);
        };
        for i in 0..steps {
            for j in 0..steps - i {
                // the sub-triangle pointing like the face, then the one
                // pointing the other way
                give(i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0);
                if i + j + 1 < steps {
                    give(i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0);
                }
            }
        }
    }
    out
}
