//! The Delaunay tetrahedralisation of a point set, by Bowyer-Watson, for the
//! tests and the calibration bench (benches/tets.rs) to mesh a block the way
//! a Delaunay mesher does, with no mesher installed.
//!
//! Written here because the Rust crates that do it are either a wrapper of
//! TetGen's C++ (`tritet`: AGPL-3.0 and a C++ build in every test run) or a
//! large library (`delaunay`) for what is, for a few thousand points, sixty
//! lines. It is O(points x cells): each point scans every cell's
//! circumsphere. Exact predicates are not needed for the meshes made here:
//! random points in general position, the block's faces exactly planar
//! (coplanar points give a zero orientation, never a wrong sign), and the
//! result is checked (every cell positive, the volumes summing to the
//! block's) by the caller.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

pub type Mesh = (Vec<[f64; 3]>, Vec<[usize; 4]>);

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Six times the signed volume of (a, b, c, d).
pub fn orient(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    dot(sub(b, a), cross(sub(c, a), sub(d, a)))
}

/// The circumsphere's centre and squared radius.
fn sphere(p: &[[f64; 3]], t: [usize; 4]) -> ([f64; 3], f64) {
    let a = p[t[0]];
    let (u, v, w) = (sub(p[t[1]], a), sub(p[t[2]], a), sub(p[t[3]], a));
    let det = dot(u, cross(v, w));
    // x = (|u|^2 (v x w) + |v|^2 (w x u) + |w|^2 (u x v)) / (2 det)
    let (cu, cv, cw) = (cross(v, w), cross(w, u), cross(u, v));
    let (nu, nv, nw) = (dot(u, u), dot(v, v), dot(w, w));
    let x: [f64; 3] = std::array::from_fn(|k| (nu * cu[k] + nv * cv[k] + nw * cw[k]) / (2.0 * det));
    ([a[0] + x[0], a[1] + x[1], a[2] + x[2]], dot(x, x))
}

/// The Delaunay cells of `points` (their convex hull filled), positively
/// oriented, as indices into `points`.
pub fn tetrahedralise(points: &[[f64; 3]]) -> Vec<[usize; 4]> {
    let n = points.len();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    // a tetrahedron far around the points: a sphere through a hull face and
    // one of its corners then bulges past the face by ~ r^2 / far, far less
    // than any point's distance from the hull face it is not on
    let far = 1e4 * (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let mut p = points.to_vec();
    for s in [
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ] {
        p.push(std::array::from_fn(|k| centre[k] + far * s[k]));
    }
    let mut cells: Vec<([usize; 4], [f64; 3], f64)> = Vec::new();
    let add = |cells: &mut Vec<_>, t: [usize; 4]| {
        let (c, r2) = sphere(&p, t);
        cells.push((t, c, r2));
    };
    let first = [n, n + 1, n + 2, n + 3];
    let first = if orient(p[n], p[n + 1], p[n + 2], p[n + 3]) > 0.0 {
        first
    } else {
        [n, n + 2, n + 1, n + 3]
    };
    add(&mut cells, first);
    // ordered, so that the cells come out in one order whatever the hasher
    let mut faces: BTreeMap<[usize; 3], (usize, [usize; 3])> = BTreeMap::new();
    for (v, &q) in points.iter().enumerate() {
        // the cavity: every cell whose circumsphere holds q
        faces.clear();
        let mut c = 0;
        while c < cells.len() {
            let (t, centre, r2) = cells[c];
            let d = sub(q, centre);
            if dot(d, d) < r2 {
                // its faces, each oriented to see the cell's inside
                for face in [
                    [t[1], t[2], t[3]],
                    [t[0], t[3], t[2]],
                    [t[0], t[1], t[3]],
                    [t[0], t[2], t[1]],
                ] {
                    let mut key = face;
                    key.sort_unstable();
                    faces
                        .entry(key)
                        .and_modify(|e| e.0 += 1)
                        .or_insert((1, face));
                }
                cells.swap_remove(c);
            } else {
                c += 1;
            }
        }
        // its boundary (faces of one cavity cell) joined to q
        for &(count, f) in faces.values() {
            if count == 1 {
                add(&mut cells, [v, f[0], f[1], f[2]]);
            }
        }
    }
    let mut tets: Vec<[usize; 4]> = cells
        .into_iter()
        .map(|(t, _, _)| t)
        .filter(|t| t.iter().all(|&v| v < n))
        .collect();
    // cells flat to rounding (four points of one hull face) hold no volume
    let scale = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max).powi(3);
    tets.retain(|t| orient(p[t[0]], p[t[1]], p[t[2]], p[t[3]]) > 1e-12 * scale);
    tets.sort_unstable();
    tets
}

/// Points as a Delaunay mesher seeds a block `size` at spacing `h`: its 8
/// corners, random points on its 12 edges (one per h) and 6 faces (one per
/// h^2), and random points inside (one per h^3) kept h/10 off the faces;
/// each at least 0.3 h from those before it (a mesher never puts two
/// points nearly together; uniform points would, and their cells would be
/// slivers).
pub fn block_points(size: [f64; 3], h: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts: Vec<[f64; 3]> = Vec::new();
    for v in 0..8 {
        pts.push(std::array::from_fn(|c| {
            if v >> c & 1 == 1 {
                size[c]
            } else {
                0.0
            }
        }));
    }
    // a candidate from `draw` (up to 100 tries), kept if far enough
    let mut place = |pts: &mut Vec<[f64; 3]>, draw: &mut dyn FnMut(&mut ChaCha8Rng) -> [f64; 3]| {
        for _ in 0..100 {
            let p = draw(&mut rng);
            let near = pts.iter().any(|q| {
                let d = sub(p, *q);
                dot(d, d) < (0.3 * h) * (0.3 * h)
            });
            if !near {
                pts.push(p);
                return;
            }
        }
    };
    for axis in 0..3 {
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        // along the edges parallel to `axis`
        let count = (size[axis] / h).round() as usize - 1;
        for (sa, sb) in [
            (0.0, 0.0),
            (size[a], 0.0),
            (0.0, size[b]),
            (size[a], size[b]),
        ] {
            for _ in 0..count {
                place(&mut pts, &mut |rng| {
                    let mut p = [0.0; 3];
                    p[axis] = rng.random::<f64>() * size[axis];
                    (p[a], p[b]) = (sa, sb);
                    p
                });
            }
        }
    }
    for axis in 0..3 {
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        // on the faces normal to `axis`
        let count = (size[a] * size[b] / (h * h)).round() as usize;
        for side in [0.0, size[axis]] {
            for _ in 0..count {
                place(&mut pts, &mut |rng| {
                    let mut p = [0.0; 3];
                    p[axis] = side;
                    p[a] = rng.random::<f64>() * size[a];
                    p[b] = rng.random::<f64>() * size[b];
                    p
                });
            }
        }
    }
    let inside = (size.iter().product::<f64>() / h.powi(3)).round() as usize;
    let margin = 0.1 * h;
    for _ in 0..inside {
        place(&mut pts, &mut |rng| {
            std::array::from_fn(|c| margin + rng.random::<f64>() * (size[c] - 2.0 * margin))
        });
    }
    pts
}

/// The Delaunay mesh of [`block_points`], checked: every cell positive and
/// the cells filling the block.
pub fn block(size: [f64; 3], h: f64, seed: u64) -> Mesh {
    let nodes = block_points(size, h, seed);
    let tets = tetrahedralise(&nodes);
    let volume: f64 = tets
        .iter()
        .map(|t| orient(nodes[t[0]], nodes[t[1]], nodes[t[2]], nodes[t[3]]) / 6.0)
        .sum();
    let want: f64 = size.iter().product();
    assert!(
        (volume / want - 1.0).abs() < 1e-9,
        "the Delaunay cells of seed {seed} fill {volume} of the block's {want}"
    );
    (nodes, tets)
}
