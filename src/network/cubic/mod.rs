//! Cubic lattices (physics.md 3.1-3.3): connectivity s18 (nearest neighbours and
//! face diagonals, one k) or s14 (nearest neighbours with kappa and body diagonals
//! with 3/8 kappa), placed node-centred (nodes at cell centres, 0.5a inside the
//! surface) or by element superposition (nodes on cell corners, each cell adding
//! k/4 to its edges, k/2 to its face diagonals, 3/8 kappa to its body diagonals and
//! m/8 to its corners, so surface springs and masses come out weaker).
//!
//! Sites along an axis are either tiled (box sides and the cylinder's height: the
//! length must be a whole number of cells), centred on the shape's centre (sphere,
//! cylinder cross-section: a site sits at the centre, which the point-force scene
//! loads), or for a mesh symmetric in its bounding box, as many as whole cells
//! cover it (an extent of N cells: the box's sites, half a spacing inside).

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::{Angles, Counts, Lattice, Network, Springs};

mod count;
pub use count::count;

/// Neighbour offsets, one of each +/- pair.
const NEAREST: [[i64; 3]; 3] = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
const FACE: [[i64; 3]; 6] = [
    [1, 1, 0],
    [1, -1, 0],
    [1, 0, 1],
    [1, 0, -1],
    [0, 1, 1],
    [0, 1, -1],
];
const BODY: [[i64; 3]; 4] = [[1, 1, 1], [1, 1, -1], [1, -1, 1], [1, -1, -1]];

/// Ratio k_C / k_A of the s14 lattice that makes it isotropic.
pub const S14_DIAGONAL_RATIO: f64 = 3.0 / 8.0;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CubicParams {
    /// Lattice spacing a (a0).
    pub spacing: f64,
    /// 14-spring variant instead of 18.
    pub s14: bool,
    /// Element superposition (corner nodes) instead of node-centred.
    pub corner: bool,
    /// Mass density (m0/a0^3).
    pub density: f64,
}

/// Lattice sites: `origin[d] + i * a` for i in 0..n[d].
struct Sites {
    origin: [f64; 3],
    n: [usize; 3],
    a: f64,
}

impl Sites {
    fn for_shape(shape: &Shape, a: f64) -> Result<Sites> {
        let (lo, hi) = shape.bounds();
        // tiled axes: which axes must hold a whole number of cells
        let tiled: [bool; 3] = match shape {
            Shape::Box { .. } => [true; 3],
            Shape::Cylinder { .. } => [false, false, true],
            Shape::Sphere { .. } | Shape::Mesh(_) => [false; 3],
            _ => {
                return Err(Error::invalid(
                    "shape.kind",
                    "cubic lattices fill 3D shapes (box, sphere, cylinder, mesh); use a triangular network for rectangle and disk",
                ))
            }
        };
        let names = ["x", "y", "z"];
        let mut origin = [0.0; 3];
        let mut n = [0usize; 3];
        for d in 0..3 {
            let len = hi[d] - lo[d];
            if tiled[d] {
                let cells = len / a;
                too_many(cells, names[d], len, a)?;
                let whole = cells.round();
                if whole < 1.0 || (cells - whole).abs() > 1e-6 * cells.max(1.0) {
                    return Err(Error::invalid(
                        "network.spacing",
                        format!(
                            "the object's {} extent {} is {:.4} cells of spacing {}; a cubic lattice needs a whole number (at least 1) of cells along it",
                            names[d], len, cells, a
                        ),
                    ));
                }
                n[d] = whole as usize;
                origin[d] = lo[d] + 0.5 * a;
            } else if matches!(shape, Shape::Mesh(_)) {
                // as many sites as whole cells cover the extent, symmetric in
                // it: an extent of N cells takes N sites half a spacing inside
                // its faces, the box's node-centred lattice (and corner
                // placement's cells then tile it)
                too_many(len / a, names[d], len, a)?;
                let m = (len / a - 1e-6).ceil().max(1.0) as usize;
                n[d] = m;
                origin[d] = 0.5 * (lo[d] + hi[d]) - 0.5 * (m - 1) as f64 * a;
            } else {
                let half = 0.5 * len;
                too_many(len / a, names[d], len, a)?;
                let m = (half / a + 1e-9).floor() as usize;
                n[d] = 2 * m + 1;
                origin[d] = 0.5 * (lo[d] + hi[d]) - m as f64 * a;
            }
        }
        Ok(Sites { origin, n, a })
    }

    fn pos(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.origin[0] + i as f64 * self.a,
            self.origin[1] + j as f64 * self.a,
            self.origin[2] + k as f64 * self.a,
        ]
    }

    fn count(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Which sites of row (j, k) are inside the shape.
    fn row(&self, shape: &Shape, j: usize, k: usize, inside: &mut [bool]) {
        let p = self.pos(0, j, k);
        shape.row(p[1], p[2], p[0], self.a, inside);
    }
}

/// The cells (site = cell centre) of an element-superposition lattice: those
/// whose centre is inside, and for a mesh those wholly inside (all eight
/// corners; a mesh has no faces along the lattice to round to).
fn cells_inside(shape: &Shape, sites: &Sites) -> Vec<bool> {
    let [nx, ny, nz] = sites.n;
    let mut cell = vec![false; sites.count()];
    let mut row = vec![false; nx + 1];
    if !matches!(shape, Shape::Mesh(_)) {
        for k in 0..nz {
            for j in 0..ny {
                sites.row(shape, j, k, &mut row[..nx]);
                cell[(k * ny + j) * nx..(k * ny + j + 1) * nx].copy_from_slice(&row[..nx]);
            }
        }
        return cell;
    }
    // corners (i, j, k) at site (i, j, k) - a/2, inside or not
    let a = sites.a;
    let mut corner = vec![false; (nx + 1) * (ny + 1) * (nz + 1)];
    for k in 0..=nz {
        for j in 0..=ny {
            let p = sites.pos(0, j, k);
            let at = (k * (ny + 1) + j) * (nx + 1);
            shape.row(
                p[1] - 0.5 * a,
                p[2] - 0.5 * a,
                p[0] - 0.5 * a,
                a,
                &mut corner[at..at + nx + 1],
            );
        }
    }
    let c = |i: usize, j: usize, k: usize| corner[(k * (ny + 1) + j) * (nx + 1) + i];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                cell[(k * ny + j) * nx + i] =
                    (0..8).all(|b| c(i + (b & 1), j + ((b >> 1) & 1), k + (b >> 2)));
            }
        }
    }
    cell
}

/// Refuse more than [`MAX_SITES_PER_AXIS`] sites along an axis (or a ratio
/// that is not a finite number) before any count is cast to an integer.
fn too_many(cells: f64, axis: &str, len: f64, a: f64) -> Result<()> {
    if cells.is_finite() && cells <= MAX_SITES_PER_AXIS {
        return Ok(());
    }
    Err(Error::TooBig {
        field: "network.spacing".into(),
        message: format!(
            "the object's {axis} extent {len:.4e} is {cells:.3e} spacings of {a:.4e}, over the limit of {MAX_SITES_PER_AXIS:.0e} sites per axis; use a coarser network or a smaller object"
        ),
        estimate: if cells.is_nan() { f64::INFINITY } else { cells },
        limit: MAX_SITES_PER_AXIS,
    })
}

/// Neighbour offsets (one of each +/- pair) and their constants relative to k
/// (kappa for s14).
pub fn offsets(s14: bool) -> Vec<([i64; 3], f64)> {
    let mut v: Vec<([i64; 3], f64)> = NEAREST.iter().map(|o| (*o, 1.0)).collect();
    if s14 {
        v.extend(BODY.iter().map(|o| (*o, S14_DIAGONAL_RATIO)));
    } else {
        v.extend(FACE.iter().map(|o| (*o, 1.0)));
    }
    v
}

fn len_of(o: &[i64; 3]) -> f64 {
    ((o[0] * o[0] + o[1] * o[1] + o[2] * o[2]) as f64).sqrt()
}

/// Build a cubic lattice network with reference spring constant 1 (calibration
/// scales it afterwards).
pub fn build(shape: &Shape, p: &CubicParams, ctl: &Control) -> Result<Network> {
    let sites = Sites::for_shape(shape, p.spacing)?;
    if p.corner {
        build_corner(shape, p, &sites, ctl)
    } else {
        build_centred(shape, p, &sites, ctl)
    }
}

/// The node id at grid point (i, j, k) of a grid of `n` points a side, x
/// fastest; `u32::MAX` outside the grid or where there is no node.
fn id_at(id: &[u32], n: [usize; 3], i: i64, j: i64, k: i64) -> u32 {
    let inside = |c: i64, len: usize| c >= 0 && c < len as i64;
    if inside(i, n[0]) && inside(j, n[1]) && inside(k, n[2]) {
        id[((k as usize * n[1]) + j as usize) * n[0] + i as usize]
    } else {
        u32::MAX
    }
}

fn build_centred(shape: &Shape, p: &CubicParams, sites: &Sites, ctl: &Control) -> Result<Network> {
    let a = p.spacing;
    let [nx, ny, nz] = sites.n;
    let mut id = vec![u32::MAX; sites.count()];
    let mut pos = Vec::new();
    let mut row = vec![false; nx];
    for k in 0..nz {
        ctl.check()?;
        for j in 0..ny {
            sites.row(shape, j, k, &mut row);
            for i in 0..nx {
                if row[i] {
                    id[(k * ny + j) * nx + i] = pos.len() as u32;
                    pos.push(sites.pos(i, j, k));
                }
            }
        }
    }
    let lookup = |i: i64, j: i64, k: i64| id_at(&id, [nx, ny, nz], i, j, k);
    let offs = offsets(p.s14);
    let mut springs = Springs::default();
    let mut surface = vec![false; pos.len()];
    for k in 0..nz as i64 {
        ctl.check()?;
        ctl.stage("build", k as f64 / nz as f64);
        for j in 0..ny as i64 {
            for i in 0..nx as i64 {
                let me = lookup(i, j, k);
                if me == u32::MAX {
                    continue;
                }
                for (o, rel) in &offs {
                    let other = lookup(i + o[0], j + o[1], k + o[2]);
                    if other != u32::MAX {
                        springs.push(me, other, *rel, a * len_of(o));
                    }
                }
                surface[me as usize] = NEAREST.iter().any(|o| {
                    lookup(i + o[0], j + o[1], k + o[2]) == u32::MAX
                        || lookup(i - o[0], j - o[1], k - o[2]) == u32::MAX
                });
            }
        }
    }
    let n = pos.len();
    Ok(Network {
        dim: 3,
        mass: vec![p.density * a * a * a; n],
        pos,
        surface,
        springs,
        angles: Angles::default(),
        volume: shape.measure(),
        spring_constant: 1.0,
        angular_constant: 0.0,
        lattice: Lattice::Cubic {
            a,
            s14: p.s14,
            corner: false,
        },
    })
}

fn build_corner(shape: &Shape, p: &CubicParams, sites: &Sites, ctl: &Control) -> Result<Network> {
    let a = p.spacing;
    let [nx, ny, nz] = sites.n;
    // cells (site = cell centre) inside the shape
    let cell = cells_inside(shape, sites);
    let ncells = cell.iter().filter(|&&c| c).count();
    let is_cell = |i: i64, j: i64, k: i64| -> bool {
        i >= 0
            && j >= 0
            && k >= 0
            && i < nx as i64
            && j < ny as i64
            && k < nz as i64
            && cell[((k as usize * ny) + j as usize) * nx + i as usize]
    };
    // corners: (nx+1)(ny+1)(nz+1), corner (i,j,k) touches cells (i-1..=i, ...)
    let (cx, cy, cz) = (nx + 1, ny + 1, nz + 1);
    let mut id = vec![u32::MAX; cx * cy * cz];
    let mut pos = Vec::new();
    let mut mass = Vec::new();
    let mut surface = Vec::new();
    let cell_mass = p.density * a * a * a;
    for k in 0..cz as i64 {
        ctl.check()?;
        for j in 0..cy as i64 {
            for i in 0..cx as i64 {
                let mut touching = 0;
                for dk in -1..=0 {
                    for dj in -1..=0 {
                        for di in -1..=0 {
                            touching += is_cell(i + di, j + dj, k + dk) as usize;
                        }
                    }
                }
                if touching > 0 {
                    id[((k as usize * cy) + j as usize) * cx + i as usize] = pos.len() as u32;
                    let c = sites.pos(i as usize, j as usize, k as usize);
                    pos.push([c[0] - 0.5 * a, c[1] - 0.5 * a, c[2] - 0.5 * a]);
                    mass.push(cell_mass * touching as f64 / 8.0);
                    surface.push(touching < 8);
                }
            }
        }
    }
    let corner = |i: i64, j: i64, k: i64| id_at(&id, [cx, cy, cz], i, j, k);
    let offs = offsets(p.s14);
    let mut springs = Springs::default();
    for k in 0..cz as i64 {
        ctl.check()?;
        ctl.stage("build", k as f64 / cz as f64);
        for j in 0..cy as i64 {
            for i in 0..cx as i64 {
                let me = corner(i, j, k);
                if me == u32::MAX {
                    continue;
                }
                for (o, rel) in &offs {
                    let other = corner(i + o[0], j + o[1], k + o[2]);
                    if other == u32::MAX {
                        continue;
                    }
                    // cells holding the segment: along a moving axis the one between
                    // the two corners, along a fixed axis either side
                    let p0 = [i, j, k];
                    let choices: Vec<Vec<i64>> = (0..3)
                        .map(|d| {
                            if o[d] != 0 {
                                vec![p0[d].min(p0[d] + o[d])]
                            } else {
                                vec![p0[d] - 1, p0[d]]
                            }
                        })
                        .collect();
                    let mut holding = 0usize;
                    for &ci in &choices[0] {
                        for &cj in &choices[1] {
                            for &ck in &choices[2] {
                                holding += is_cell(ci, cj, ck) as usize;
                            }
                        }
                    }
                    // share per cell: edges 1/4 (4 cells), face diagonals 1/2 (2 cells),
                    // body diagonals 1 (1 cell): 1 / (cells that can hold it)
                    let share = 1.0 / (choices.iter().map(|c| c.len()).product::<usize>() as f64);
                    if holding > 0 {
                        springs.push(me, other, rel * share * holding as f64, a * len_of(o));
                    }
                }
            }
        }
    }
    Ok(Network {
        dim: 3,
        pos,
        mass,
        surface,
        springs,
        angles: Angles::default(),
        volume: ncells as f64 * a * a * a,
        spring_constant: 1.0,
        angular_constant: 0.0,
        lattice: Lattice::Cubic {
            a,
            s14: p.s14,
            corner: true,
        },
    })
}

/// Most lattice sites along one axis (the site grid is indexed by `usize`
/// products and node ids are `u32`).
pub const MAX_SITES_PER_AXIS: f64 = 1e7;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_the_built_counts() {
        let shapes = [
            Shape::Box {
                size: [4.0, 1.0, 1.5],
            },
            Shape::Box {
                size: [1.0, 1.0, 1.0],
            },
            Shape::Sphere { radius: 3.0 },
            Shape::Sphere { radius: 2.3 },
            Shape::Sphere { radius: 0.4 },
            Shape::Cylinder {
                radius: 2.2,
                height: 3.0,
            },
            Shape::Cylinder {
                radius: 1.0,
                height: 1.0,
            },
        ];
        let mut checked = 0;
        for shape in &shapes {
            for a in [1.0, 0.5, 0.25] {
                for s14 in [false, true] {
                    for corner in [false, true] {
                        let p = CubicParams {
                            spacing: a,
                            s14,
                            corner,
                            density: 1.0,
                        };
                        let Ok(c) = count(shape, &p, 1e9) else {
                            assert!(build(shape, &p, &Control::silent()).is_err());
                            continue;
                        };
                        let net = build(shape, &p, &Control::silent()).unwrap();
                        assert!(c.exact);
                        assert_eq!(
                            (c.nodes, c.springs),
                            (net.nodes() as f64, net.springs.len() as f64),
                            "{shape:?} {p:?}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 60, "{checked}");
    }

    #[test]
    fn absurd_spacings_are_refused_before_any_cast() {
        let sphere = Shape::Sphere { radius: 1e300 };
        let p = CubicParams {
            spacing: 1e103,
            s14: false,
            corner: false,
            density: 1.0,
        };
        let e = count(&sphere, &p, 1e9).unwrap_err();
        assert_eq!(e.field(), Some("network.spacing"));
        let b = Shape::Box {
            size: [1e300, 1e300, 1e300],
        };
        let e = count(
            &b,
            &CubicParams {
                spacing: 1e290,
                ..p
            },
            1e9,
        )
        .unwrap_err();
        assert_eq!(e.field(), Some("network.spacing"));
        let tiny = CubicParams {
            spacing: 5e-324,
            ..p
        };
        assert!(count(&Shape::Box { size: [1.0; 3] }, &tiny, 1e9).is_err());
    }

    fn bar(a: f64, s14: bool, corner: bool) -> Network {
        let shape = Shape::Box {
            size: [4.0, 1.0, 1.0],
        };
        build(
            &shape,
            &CubicParams {
                spacing: a,
                s14,
                corner,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap()
    }

    #[test]
    fn node_centred_bar_counts_match_the_paper() {
        let n = bar(0.5, false, false);
        assert_eq!((n.nodes(), n.springs.len()), (32, 132));
        let n = bar(0.25, false, false);
        assert_eq!((n.nodes(), n.springs.len()), (256, 1632));
        // nodes sit 0.5a inside the surface
        let minx = n.pos.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        assert!((minx - 0.125).abs() < 1e-15);
    }

    #[test]
    fn corner_placement_weakens_surface_springs_and_masses() {
        let n = bar(0.5, false, true);
        // 9 x 3 x 3 corners
        assert_eq!(n.nodes(), 81);
        let total_mass: f64 = n.mass.iter().sum();
        assert!((total_mass - 4.0).abs() < 1e-12);
        // sum of k L^2 equals cells * 15 k a^2
        let s: f64 = (0..n.springs.len())
            .map(|s| n.springs.k[s] * n.springs.rest[s].powi(2))
            .sum();
        assert!((s - 32.0 * 15.0 * 0.25).abs() < 1e-12);
        // an edge on the bar's outer edge belongs to one cell: k/4
        let kmin = n.springs.k.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((kmin - 0.25).abs() < 1e-15);
    }

    #[test]
    fn whole_cells_are_required() {
        let shape = Shape::Box {
            size: [4.0, 1.0, 1.0],
        };
        let e = build(
            &shape,
            &CubicParams {
                spacing: 0.3,
                s14: false,
                corner: false,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap_err();
        assert_eq!(e.field(), Some("network.spacing"));
    }

    #[test]
    fn sphere_has_a_node_at_the_centre() {
        let n = build(
            &Shape::Sphere { radius: 2.0 },
            &CubicParams {
                spacing: 0.5,
                s14: false,
                corner: false,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        assert!(n.pos.iter().any(|p| p.iter().all(|c| c.abs() < 1e-12)));
        assert!(n.pos.iter().all(|p| crate::geometry::norm(p) <= 2.0 + 1e-9));
    }
}
