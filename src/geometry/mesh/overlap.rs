//! Triangles that cross or overlap one another (a self-intersecting surface,
//! two bodies pushed into each other): the inside test would count such a
//! region twice or not at all, so the mesh is refused. Candidate pairs come
//! from a uniform grid of the triangles' bounding boxes (cells of about two
//! mean edge lengths; a pair is tested once, in the lowest cell both cover).
//! Triangles that share no vertex cross where an edge of one passes through
//! the other; triangles that share one vertex, where the edge opposite it
//! passes through the other; triangles that share an edge, where they fold
//! onto each other (the two far vertices on the same side, in one plane).
//! "Through" is strict by a tolerance of 1e-9 of the bounding-box diagonal,
//! so touching is not crossing. Not detected: two coplanar triangles that
//! share no edge and overlap within their plane.

use super::check::{centroid, cross};
use super::error::{at, MeshError, Problem};
use crate::geometry::Vec3;

pub(crate) fn check(v: &[Vec3], t: &[[u32; 3]], diag2: f64) -> Result<(), MeshError> {
    let eps = 1e-9 * diag2.sqrt();
    let nt = t.len();
    let mean_edge = t
        .iter()
        .map(|tri| dist(&v[tri[0] as usize], &v[tri[1] as usize]))
        .sum::<f64>()
        / nt as f64;
    let (lo, hi) = super::check::bounds_of(v.iter());
    let mut h = 2.0 * mean_edge;
    // at most about 8 cells per triangle in all
    let cells = |h: f64| {
        (0..3)
            .map(|d| ((hi[d] - lo[d]) / h).floor() + 1.0)
            .product::<f64>()
    };
    while cells(h) > 8.0 * nt as f64 {
        h *= 1.5;
    }
    let n: [u64; 3] = std::array::from_fn(|d| ((hi[d] - lo[d]) / h) as u64 + 1);
    let cell = |x: f64, d: usize| (((x - lo[d]) / h) as u64).min(n[d] - 1);
    let range = |tri: &[u32; 3]| -> [(u64, u64); 3] {
        std::array::from_fn(|d| {
            let xs = tri.map(|i| v[i as usize][d]);
            (
                cell(xs[0].min(xs[1]).min(xs[2]), d),
                cell(xs[0].max(xs[1]).max(xs[2]), d),
            )
        })
    };
    let ranges: Vec<[(u64, u64); 3]> = t.iter().map(range).collect();
    let mut entries: Vec<(u64, u32)> = Vec::new();
    for (ti, r) in ranges.iter().enumerate() {
        for k in r[2].0..=r[2].1 {
            for j in r[1].0..=r[1].1 {
                for i in r[0].0..=r[0].1 {
                    entries.push(((k * n[1] + j) * n[0] + i, ti as u32));
                }
            }
        }
    }
    entries.sort_unstable();
    let mut count = 0usize;
    let mut first: Option<Vec3> = None;
    let mut s = 0;
    while s < entries.len() {
        let mut e = s + 1;
        while e < entries.len() && entries[e].0 == entries[s].0 {
            e += 1;
        }
        let key = entries[s].0;
        for x in s..e {
            for y in x + 1..e {
                let (a, b) = (entries[x].1 as usize, entries[y].1 as usize);
                // the lowest cell both cover tests the pair
                let (ra, rb) = (ranges[a], ranges[b]);
                let low: [u64; 3] = std::array::from_fn(|d| ra[d].0.max(rb[d].0));
                if (low[2] * n[1] + low[1]) * n[0] + low[0] != key {
                    continue;
                }
                if crossing(v, &t[a], &t[b], eps) {
                    count += 1;
                    first = first.or_else(|| Some(centroid(v, &t[a])));
                }
            }
        }
        s = e;
    }
    match first {
        None => Ok(()),
        Some(p) => Err(MeshError::new(
            Problem::SelfIntersecting,
            format!(
                "the mesh intersects itself: {count} pairs of triangles cross or overlap, the first near {}",
                at(&p)
            ),
        )),
    }
}

fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: &Vec3, b: &Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn dist(a: &Vec3, b: &Vec3) -> f64 {
    crate::geometry::norm(&sub(a, b))
}

fn crossing(v: &[Vec3], a: &[u32; 3], b: &[u32; 3], eps: f64) -> bool {
    let shared: Vec<u32> = a.iter().filter(|x| b.contains(x)).copied().collect();
    let pa = a.map(|i| v[i as usize]);
    let pb = b.map(|i| v[i as usize]);
    match shared.len() {
        0 => {
            (0..3).any(|k| segment_through(&pa[k], &pa[(k + 1) % 3], &pb, eps))
                || (0..3).any(|k| segment_through(&pb[k], &pb[(k + 1) % 3], &pa, eps))
        }
        1 => {
            let far = |tri: &[u32; 3], p: &[Vec3; 3]| {
                let k = tri.iter().position(|x| *x == shared[0]).unwrap_or(0);
                (p[(k + 1) % 3], p[(k + 2) % 3])
            };
            let (a1, a2) = far(a, &pa);
            let (b1, b2) = far(b, &pb);
            segment_through(&a1, &a2, &pb, eps) || segment_through(&b1, &b2, &pa, eps)
        }
        2 => {
            let (s0, s1) = (v[shared[0] as usize], v[shared[1] as usize]);
            let c = pa[a.iter().position(|x| !shared.contains(x)).unwrap_or(0)];
            let d = pb[b.iter().position(|x| !shared.contains(x)).unwrap_or(0)];
            let e = sub(&s1, &s0);
            let nc = cross(&e, &sub(&c, &s0));
            let nd = cross(&e, &sub(&d, &s0));
            let len = crate::geometry::norm(&nc);
            // d in the plane of (s0, s1, c), on c's side of the shared edge
            len > 0.0 && (dot(&nc, &sub(&d, &s0)) / len).abs() <= eps && dot(&nc, &nd) > 0.0
        }
        _ => false,
    }
}

/// Does the segment pq pass through the interior of triangle t (strictly,
/// by `eps`)?
fn segment_through(p: &Vec3, q: &Vec3, t: &[Vec3; 3], eps: f64) -> bool {
    let n = cross(&sub(&t[1], &t[0]), &sub(&t[2], &t[0]));
    let len = crate::geometry::norm(&n);
    if len == 0.0 {
        return false;
    }
    let dp = dot(&n, &sub(p, &t[0])) / len;
    let dq = dot(&n, &sub(q, &t[0])) / len;
    if !((dp > eps && dq < -eps) || (dp < -eps && dq > eps)) {
        return false;
    }
    let s = dp / (dp - dq);
    let x: Vec3 = std::array::from_fn(|d| p[d] + s * (q[d] - p[d]));
    // strictly inside each edge, by eps
    (0..3).all(|k| {
        let (a, b) = (&t[k], &t[(k + 1) % 3]);
        let e = sub(b, a);
        let el = crate::geometry::norm(&e);
        el > 0.0 && dot(&cross(&e, &sub(&x, a)), &n) / (len * el) > eps
    })
}
