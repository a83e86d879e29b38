//! Each node's Voronoi cell inside the object: its volume (area in 2D), for a
//! random network's `"masses": "voronoi"` (physics.md 3.4).
//!
//! A cell is the object's bounding box (rectangle) clipped by the bisector
//! planes of the node's neighbours, nearest first, until the next neighbour
//! is farther than twice the cell's farthest corner (no plane beyond can cut
//! it). Exact for a box or a rectangle. In any other object a cell with a
//! corner outside it keeps the fraction of its volume inside, measured on a
//! stratified grid of 8^3 (16^2) points over the cell; the cells then hold
//! the object's volume to that sampling's error (1% on a sphere of 6 cells
//! across), which the result's total mass against rho V states.
//!
//! Written here: the Rust Voronoi crates are 2D (`voronoice`) or bind voro++
//! (C++, and its walls do not take an arbitrary object), and a convex cell
//! clipped by planes is a few dozen lines.

use crate::control::Control;
use crate::error::Result;
use crate::geometry::{Shape, Vec3};
use crate::network::cells::CellList;

/// The cells' volumes, and their sum.
pub struct Volumes {
    pub of_node: Vec<f64>,
    pub sum: f64,
}

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A convex polygon's vector area (Newell): its normal times its area.
fn vector_area(poly: &[Vec3]) -> Vec3 {
    let mut s = [0.0; 3];
    for k in 0..poly.len() {
        let c = cross(poly[k], poly[(k + 1) % poly.len()]);
        s = [s[0] + c[0], s[1] + c[1], s[2] + c[2]];
    }
    s.map(|x| 0.5 * x)
}

/// A convex cell: its faces (3D, each a convex polygon) or its one polygon
/// (2D, in the z = 0 plane), around the node it belongs to.
struct Cell {
    dim: usize,
    faces: Vec<Vec<Vec3>>,
}

impl Cell {
    fn bounding(dim: usize, lo: Vec3, hi: Vec3) -> Cell {
        let corner = |v: usize| -> Vec3 {
            std::array::from_fn(|c| if v >> c & 1 == 1 { hi[c] } else { lo[c] })
        };
        let faces = if dim == 2 {
            vec![[0, 1, 3, 2].iter().map(|&v| corner(v)).collect()]
        } else {
            [
                [0, 2, 6, 4],
                [1, 5, 7, 3],
                [0, 4, 5, 1],
                [2, 3, 7, 6],
                [0, 1, 3, 2],
                [4, 6, 7, 5],
            ]
            .iter()
            .map(|f| f.iter().map(|&v| corner(v)).collect())
            .collect()
        };
        Cell { dim, faces }
    }

    /// Keep the part where n . x <= c.
    fn clip(&mut self, n: Vec3, c: f64) {
        let scale = dot(n, n).sqrt();
        let eps = 1e-12 * scale * (1.0 + c.abs() / scale);
        let mut cap: Vec<Vec3> = Vec::new();
        let mut faces = Vec::with_capacity(self.faces.len() + 1);
        for face in &self.faces {
            let side: Vec<f64> = face.iter().map(|&p| dot(n, p) - c).collect();
            if side.iter().all(|&s| s <= eps) {
                faces.push(face.clone());
                continue;
            }
            let mut kept = Vec::with_capacity(face.len() + 1);
            for k in 0..face.len() {
                let (p, q) = (face[k], face[(k + 1) % face.len()]);
                let (sp, sq) = (side[k], side[(k + 1) % face.len()]);
                if sp <= eps {
                    kept.push(p);
                    if sp >= -eps {
                        // on the plane: a corner of the new face too
                        cap.push(p);
                    }
                }
                if (sp < -eps && sq > eps) || (sp > eps && sq < -eps) {
                    let t = sp / (sp - sq);
                    let x = std::array::from_fn(|d| p[d] + t * (q[d] - p[d]));
                    kept.push(x);
                    cap.push(x);
                }
            }
            if kept.len() >= 3 {
                faces.push(kept);
            }
        }
        if self.dim == 3 && cap.len() >= 3 {
            // the new face, its points in order around n
            let mid: Vec3 =
                std::array::from_fn(|d| cap.iter().map(|p| p[d]).sum::<f64>() / cap.len() as f64);
            let u = {
                let a = if n[0].abs() < 0.9 * scale {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 1.0, 0.0]
                };
                cross(n, a)
            };
            let v = cross(n, u);
            let angle = |p: &Vec3| {
                let d = sub(*p, mid);
                dot(d, v).atan2(dot(d, u))
            };
            cap.sort_by(|a, b| angle(a).total_cmp(&angle(b)));
            cap.dedup_by(|a, b| dot(sub(*a, *b), sub(*a, *b)) <= eps * eps);
            if cap.len() >= 3 {
                faces.push(cap);
            }
        }
        self.faces = faces;
    }

    /// The farthest corner's distance from `p`.
    fn reach(&self, p: Vec3) -> f64 {
        self.faces
            .iter()
            .flatten()
            .map(|&q| dot(sub(q, p), sub(q, p)))
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// Volume (area in 2D), as the cones from `p`, a point inside.
    fn measure(&self, p: Vec3) -> f64 {
        if self.dim == 2 {
            return self.faces.first().map_or(0.0, |f| vector_area(f)[2].abs());
        }
        self.faces
            .iter()
            .map(|f| {
                let a = vector_area(f);
                let area = dot(a, a).sqrt();
                if area == 0.0 {
                    return 0.0;
                }
                let h = dot(sub(f[0], p), a).abs() / area;
                area * h / 3.0
            })
            .sum()
    }

    /// Whether `x` is inside (on the side of every face that `p` is on).
    fn holds(&self, p: Vec3, x: Vec3) -> bool {
        let faces: Box<dyn Iterator<Item = (Vec3, Vec3)>> = if self.dim == 2 {
            // the polygon's edges, each as a plane normal to z
            let f = &self.faces[0];
            Box::new((0..f.len()).map(move |k| {
                let e = sub(f[(k + 1) % f.len()], f[k]);
                (f[k], cross(e, [0.0, 0.0, 1.0]))
            }))
        } else {
            Box::new(self.faces.iter().map(|f| (f[0], vector_area(f))))
        };
        for (at, n) in faces {
            let inner = dot(sub(p, at), n);
            let side = dot(sub(x, at), n);
            if side * inner < 0.0 && side.abs() > 0.0 {
                return false;
            }
        }
        true
    }

    fn corners(&self) -> impl Iterator<Item = &Vec3> {
        self.faces.iter().flatten()
    }
}

/// Every node's Voronoi cell inside `shape`.
pub fn volumes(pos: &[Vec3], dim: usize, shape: &Shape, ctl: &Control) -> Result<Volumes> {
    let n = pos.len();
    let (lo, hi) = shape.bounds();
    let (lo, hi) = if dim == 2 {
        ([lo[0], lo[1], 0.0], [hi[0], hi[1], 0.0])
    } else {
        (lo, hi)
    };
    let spacing = (shape.measure() / n.max(1) as f64).powf(1.0 / dim as f64);
    let grid = CellList::new(pos, 2.0 * spacing);
    let is_box = matches!(shape, Shape::Box { .. } | Shape::Rectangle { .. });
    let mut of_node = vec![0.0; n];
    for (i, &p) in pos.iter().enumerate() {
        if i % 4096 == 0 {
            ctl.check()?;
            ctl.stage("masses", i as f64 / n as f64);
        }
        let mut r = 2.0 * spacing;
        let cell = loop {
            let mut near: Vec<(f64, u32)> = grid
                .within(pos, &p, r)
                .into_iter()
                .filter(|&j| j as usize != i)
                .map(|j| {
                    let d = sub(pos[j as usize], p);
                    (dot(d, d), j)
                })
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut cell = Cell::bounding(dim, lo, hi);
            let mut reach = cell.reach(p);
            for &(d2, j) in &near {
                if d2 > 4.0 * reach * reach {
                    break;
                }
                let q = pos[j as usize];
                let nrm = sub(q, p);
                let mid: Vec3 = std::array::from_fn(|d| 0.5 * (p[d] + q[d]));
                cell.clip(nrm, dot(nrm, mid));
                reach = cell.reach(p);
            }
            // no node beyond r can cut a cell within r / 2 of its node
            if 2.0 * reach <= r || r > 2.0 * dot(sub(hi, lo), sub(hi, lo)).sqrt() {
                break cell;
            }
            r *= 2.0;
        };
        let mut v = cell.measure(p);
        if !is_box && cell.corners().any(|c| !shape.contains(c)) {
            v *= inside_fraction(&cell, p, shape);
        }
        of_node[i] = v;
    }
    let sum = of_node.iter().sum();
    Ok(Volumes { of_node, sum })
}

/// The fraction of `cell`'s points (a stratified grid over its bounds)
/// inside `shape`.
fn inside_fraction(cell: &Cell, p: Vec3, shape: &Shape) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for c in cell.corners() {
        for d in 0..3 {
            lo[d] = lo[d].min(c[d]);
            hi[d] = hi[d].max(c[d]);
        }
    }
    let m = if cell.dim == 2 { 16 } else { 8 };
    let zs = if cell.dim == 2 { 1 } else { m };
    let (mut in_cell, mut in_both) = (0usize, 0usize);
    for a in 0..m {
        for b in 0..m {
            for c in 0..zs {
                let t = [a, b, c].map(|k| (k as f64 + 0.5) / m as f64);
                let mut x: Vec3 = std::array::from_fn(|d| lo[d] + t[d] * (hi[d] - lo[d]));
                if cell.dim == 2 {
                    x[2] = 0.0;
                }
                if cell.holds(p, x) {
                    in_cell += 1;
                    in_both += usize::from(shape.contains(&x));
                }
            }
        }
    }
    if in_cell == 0 {
        1.0
    } else {
        in_both as f64 / in_cell as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cells_of_a_grid_are_its_cubes_and_partition_the_box() {
        // nodes at the centres of a 4 x 3 x 2 grid of unit cubes: each
        // Voronoi cell is its cube
        let mut pos = Vec::new();
        for z in 0..2 {
            for y in 0..3 {
                for x in 0..4 {
                    pos.push([x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5]);
                }
            }
        }
        let shape = Shape::Box {
            size: [4.0, 3.0, 2.0],
        };
        let v = volumes(&pos, 3, &shape, &Control::silent()).unwrap();
        for (i, &x) in v.of_node.iter().enumerate() {
            assert!((x - 1.0).abs() < 1e-12, "node {i}: {x}");
        }
        assert!((v.sum - 24.0).abs() < 1e-11);
    }

    #[test]
    fn cells_in_a_sphere_hold_its_volume_to_the_sampling_error() {
        // a grid of nodes inside a sphere: the cells cut by the surface
        // keep their sampled inside fraction
        let r = 3.0;
        let mut pos = Vec::new();
        for x in -3..3 {
            for y in -3..3 {
                for z in -3..3 {
                    let p = [x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5];
                    if dot(p, p) < r * r {
                        pos.push(p);
                    }
                }
            }
        }
        let shape = Shape::Sphere { radius: r };
        let v = volumes(&pos, 3, &shape, &Control::silent()).unwrap();
        let want = shape.measure();
        assert!(
            (v.sum / want - 1.0).abs() < 0.02,
            "{} against {want}",
            v.sum
        );
        // an inner cell is its whole cube
        assert!(v.of_node.iter().any(|&x| (x - 1.0).abs() < 1e-12));
    }

    #[test]
    fn random_points_partition_a_box_and_a_rectangle_exactly() {
        use rand::{Rng, SeedableRng};
        for seed in 0..4 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let pos: Vec<Vec3> = (0..300)
                .map(|_| {
                    [
                        3.0 * rng.random::<f64>(),
                        2.0 * rng.random::<f64>(),
                        rng.random::<f64>(),
                    ]
                })
                .collect();
            let shape = Shape::Box {
                size: [3.0, 2.0, 1.0],
            };
            let v = volumes(&pos, 3, &shape, &Control::silent()).unwrap();
            assert!((v.sum / 6.0 - 1.0).abs() < 1e-10, "seed {seed}: {}", v.sum);
            assert!(v.of_node.iter().all(|&x| x > 0.0));
            let flat: Vec<Vec3> = pos.iter().map(|p| [p[0], p[1], 0.0]).collect();
            let shape = Shape::Rectangle { size: [3.0, 2.0] };
            let a = volumes(&flat, 2, &shape, &Control::silent()).unwrap();
            assert!((a.sum / 6.0 - 1.0).abs() < 1e-10, "seed {seed}: {}", a.sum);
        }
    }
}
