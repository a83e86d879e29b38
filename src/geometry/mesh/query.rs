//! The mesh's queries: inside tests by crossings along x, distances through
//! parry's BVH.
//!
//! Inside (`Index`): a line parallel to x through (y, z) crosses the surface
//! where the projections of triangles onto the yz plane hold (y, z); a
//! crossing counts +1 where the line leaves the material (the normal's x is
//! positive) and -1 where it enters, and a point is inside when the
//! crossings beyond it sum to more than zero. The triangles are binned on a
//! yz grid, so a query reads the few of its bin, and a lattice row reads its
//! bin once for all its sites (`row`). Hand-written rather than parry's
//! pseudo-normal test because the fill needs whole rows at once, and because
//! it is exact where a row runs through an edge or a vertex: a point on an
//! edge's projection is decided by a symbolic perturbation of the point, and
//! an edge is evaluated the same way from both its triangles (from its lower
//! vertex index), so the two always agree and a line through a shared edge
//! or vertex crosses once, never twice or not at all.
//!
//! Distance (`Distance`): the distance to the closest point of the surface
//! (or of one face group) is parry3d-f64's point projection on its `TriMesh`
//! BVH; the sign of a signed distance comes from the inside test above, so
//! that both always agree with the fill.

use std::sync::OnceLock;

use parry3d_f64::math::{Isometry, Point};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::TriMesh;

use crate::geometry::Vec3;

/// Triangles binned on a yz grid.
pub(crate) struct Index {
    lo: [f64; 2],
    inv: [f64; 2],
    n: [usize; 2],
    start: Vec<u32>,
    tris: Vec<u32>,
}

impl Index {
    pub fn new(v: &[Vec3], t: &[[u32; 3]], bounds: &(Vec3, Vec3)) -> Index {
        let lo = [bounds.0[1], bounds.0[2]];
        let w = [bounds.1[1] - lo[0], bounds.1[2] - lo[1]];
        let w = w.map(|x| if x > 0.0 { x } else { 1.0 });
        // about one cell per triangle
        let h = (w[0] * w[1] / t.len().max(1) as f64).sqrt();
        let n = w.map(|x| ((x / h).ceil() as usize).clamp(1, 1 << 14));
        let inv = [n[0] as f64 / w[0], n[1] as f64 / w[1]];
        let mut index = Index {
            lo,
            inv,
            n,
            start: vec![0; n[0] * n[1] + 1],
            tris: Vec::new(),
        };
        let range = |index: &Index, tri: &[u32; 3]| {
            let p = tri.map(|i| v[i as usize]);
            let y = (
                p[0][1].min(p[1][1]).min(p[2][1]),
                p[0][1].max(p[1][1]).max(p[2][1]),
            );
            let z = (
                p[0][2].min(p[1][2]).min(p[2][2]),
                p[0][2].max(p[1][2]).max(p[2][2]),
            );
            (
                index.cell(0, y.0),
                index.cell(0, y.1),
                index.cell(1, z.0),
                index.cell(1, z.1),
            )
        };
        for tri in t {
            let (y0, y1, z0, z1) = range(&index, tri);
            for k in z0..=z1 {
                for j in y0..=y1 {
                    index.start[k * n[0] + j + 1] += 1;
                }
            }
        }
        for c in 0..n[0] * n[1] {
            index.start[c + 1] += index.start[c];
        }
        let mut fill = index.start.clone();
        index.tris = vec![0; index.start[n[0] * n[1]] as usize];
        for (ti, tri) in t.iter().enumerate() {
            let (y0, y1, z0, z1) = range(&index, tri);
            for k in z0..=z1 {
                for j in y0..=y1 {
                    let c = k * n[0] + j;
                    index.tris[fill[c] as usize] = ti as u32;
                    fill[c] += 1;
                }
            }
        }
        index
    }

    fn cell(&self, axis: usize, x: f64) -> usize {
        let c = (x - self.lo[axis]) * self.inv[axis];
        if c >= 0.0 {
            (c as usize).min(self.n[axis] - 1)
        } else {
            0
        }
    }

    fn bin(&self, y: f64, z: f64) -> &[u32] {
        let c = self.cell(1, z) * self.n[0] + self.cell(0, y);
        &self.tris[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// The crossings of the line through (y, z) along x: (x, +1 leaving the
    /// material or -1 entering it, the triangle).
    pub fn crossings(
        &self,
        v: &[Vec3],
        t: &[[u32; 3]],
        y: f64,
        z: f64,
        out: &mut Vec<(f64, i32, u32)>,
    ) {
        out.clear();
        for &ti in self.bin(y, z) {
            let tri = t[ti as usize];
            let s0 = edge_sign(v, tri[0], tri[1], y, z);
            let s1 = edge_sign(v, tri[1], tri[2], y, z);
            let s2 = edge_sign(v, tri[2], tri[0], y, z);
            if s0 == 0 || s0 != s1 || s1 != s2 {
                continue;
            }
            let [a, b, c] = tri.map(|i| v[i as usize]);
            let n = super::check::cross(&sub(&b, &a), &sub(&c, &a));
            if n[0] == 0.0 {
                continue;
            }
            let x = a[0] - (n[1] * (y - a[1]) + n[2] * (z - a[2])) / n[0];
            out.push((x, s0, ti));
        }
    }

    /// Components (by `component[t]`) other than `own` that hold `p`.
    pub fn holders(
        &self,
        v: &[Vec3],
        t: &[[u32; 3]],
        component: &[u32],
        own: u32,
        p: &Vec3,
    ) -> usize {
        let mut out = Vec::new();
        self.crossings(v, t, p[1], p[2], &mut out);
        let mut sums: rustc_hash::FxHashMap<u32, i32> = Default::default();
        for &(x, s, ti) in &out {
            let c = component[ti as usize];
            if c != own && x > p[0] {
                *sums.entry(c).or_default() += s;
            }
        }
        sums.values().filter(|&&s| s != 0).count()
    }

    pub fn contains(&self, v: &[Vec3], t: &[[u32; 3]], p: &Vec3) -> bool {
        let mut out = Vec::new();
        self.crossings(v, t, p[1], p[2], &mut out);
        out.iter().filter(|c| c.0 > p[0]).map(|c| c.1).sum::<i32>() > 0
    }

    /// Which of the sites `x0 + i a` (i < `inside.len()`) on the line through
    /// (y, z) are inside.
    pub fn row(
        &self,
        v: &[Vec3],
        t: &[[u32; 3]],
        [y, z]: [f64; 2],
        x0: f64,
        a: f64,
        inside: &mut [bool],
    ) {
        let mut out = Vec::new();
        self.crossings(v, t, y, z, &mut out);
        out.sort_unstable_by(|p, q| p.0.total_cmp(&q.0));
        let mut beyond: i32 = out.iter().map(|c| c.1).sum();
        let mut k = 0;
        for (i, slot) in inside.iter_mut().enumerate() {
            let x = x0 + i as f64 * a;
            while k < out.len() && out[k].0 <= x {
                beyond -= out[k].1;
                k += 1;
            }
            *slot = beyond > 0;
        }
    }
}

fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The side of (y, z) from the projected edge i -> j: +1 left, -1 right, the
/// point perturbed by (eps, eps^2) where it is on the edge's line; 0 only
/// for an edge along x (its projection is a point). Evaluated from the lower
/// vertex index so that both triangles of an edge see the same value.
fn edge_sign(v: &[Vec3], i: u32, j: u32, y: f64, z: f64) -> i32 {
    let (u, w, s) = if i < j { (i, j, 1) } else { (j, i, -1) };
    let (a, b) = (v[u as usize], v[w as usize]);
    let (dy, dz) = (b[1] - a[1], b[2] - a[2]);
    let e = dy * (z - a[2]) - dz * (y - a[1]);
    let r = if e != 0.0 {
        e
    } else if dz != 0.0 {
        -dz
    } else {
        dy
    };
    if r > 0.0 {
        s
    } else if r < 0.0 {
        -s
    } else {
        0
    }
}

/// The BVHs of the distance queries: of the whole surface, and of each face
/// group (built on first use).
pub(crate) struct Distance {
    all: TriMesh,
    groups: Vec<OnceLock<TriMesh>>,
    /// Triangles per group.
    sizes: Vec<usize>,
}

fn trimesh(v: &[Vec3], t: impl Iterator<Item = [u32; 3]>) -> TriMesh {
    let t: Vec<[u32; 3]> = t.collect();
    TriMesh::new(v.iter().map(|p| Point::new(p[0], p[1], p[2])).collect(), t)
}

impl Distance {
    pub fn new(v: &[Vec3], t: &[[u32; 3]], group: &[u32], groups: usize) -> Distance {
        let mut sizes = vec![0; groups];
        for &g in group {
            sizes[g as usize] += 1;
        }
        Distance {
            all: trimesh(v, t.iter().copied()),
            groups: (0..groups).map(|_| OnceLock::new()).collect(),
            sizes,
        }
    }

    /// Distance from `p` to the closest point of the surface.
    pub fn to_surface(&self, p: &Vec3) -> f64 {
        distance(&self.all, p)
    }

    /// Distance from `p` to the faces of group `g` (None for a group of no
    /// triangles).
    pub fn to_group(
        &self,
        v: &[Vec3],
        t: &[[u32; 3]],
        group: &[u32],
        g: usize,
        p: &Vec3,
    ) -> Option<f64> {
        if self.sizes.get(g).is_none_or(|&n| n == 0) {
            return None;
        }
        let mesh = self.groups[g].get_or_init(|| {
            trimesh(
                v,
                t.iter()
                    .zip(group)
                    .filter(|(_, &k)| k as usize == g)
                    .map(|(t, _)| *t),
            )
        });
        Some(distance(mesh, p))
    }
}

fn distance(mesh: &TriMesh, p: &Vec3) -> f64 {
    let q = Point::new(p[0], p[1], p[2]);
    let proj = mesh.project_point(&Isometry::identity(), &q, false);
    (proj.point - q).norm()
}
