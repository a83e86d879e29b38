//! Surface correction (`network.surface: "corrected"`, docs/physics.md 3.6):
//! springs near a free surface are scaled so that the surface layer is as
//! stiff as the bulk material it stands for, and the bulk k (closed form, or
//! Eq. 20 of the bulk) then gives the target E at every resolution.
//!
//! - Node-centred cubic lattices (`correct_lattice`): a spring that lies in
//!   one face of the lattice (both ends miss their neighbour across that face,
//!   and the spring is parallel to it) is scaled by a face factor (one for
//!   nearest neighbours, one for face diagonals), one in two faces (an edge)
//!   by an edge factor. The factors are derived (docs/physics.md 3.6): they
//!   make the homogeneous uniaxial state an exact equilibrium with the exact
//!   stress (s18: 3/2, 5/6, 15/8; s14, in E only: 9/8 and 19/16). Faces are
//!   found from the lattice itself, so spheres and cylinders (staircase
//!   surfaces) are corrected by the same rule as boxes.
//! - Random networks (`correct_random`): measured against the homogenized
//!   bulk, a random block is soft by about a skin of 0.29 node spacings per
//!   face, whatever its S; the springs of a node within one node spacing of
//!   a face are scaled by a fitted 1 + 0.44 per such face, and a spring takes
//!   the mean of its two nodes' factors (docs/physics.md 3.6 gives the fit
//!   and what it reaches).

use std::borrow::Cow;

use crate::geometry::{Shape, Vec3};
use crate::network::{Lattice, Network};

/// What the correction did, as the result reports it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq, utoipa::ToSchema)]
pub struct SurfaceReport {
    /// `lattice_faces` (node-centred lattices) or `surface_layer` (random).
    pub method: Cow<'static, str>,
    /// Springs whose constant was changed.
    pub springs_scaled: usize,
    /// Node-centred lattices: the factors on face and edge springs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub face_factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_factor: Option<f64>,
    /// Random networks: the largest factor given to a spring.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_factor: Option<f64>,
}

/// Factors of the face and edge springs of node-centred lattices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeFactors {
    /// Nearest-neighbour springs in one face.
    pub face_nearest: f64,
    /// Face diagonals in one face (s18).
    pub face_diagonal: f64,
    /// Nearest-neighbour springs along an edge (in two faces).
    pub edge: f64,
}

impl LatticeFactors {
    pub fn for_connectivity(s14: bool) -> LatticeFactors {
        if s14 {
            // no face diagonals; the body diagonals never lie in a face
            LatticeFactors {
                face_nearest: 1.125,
                face_diagonal: 1.0,
                edge: 1.1875,
            }
        } else {
            LatticeFactors {
                face_nearest: 1.5,
                face_diagonal: 5.0 / 6.0,
                edge: 1.875,
            }
        }
    }
}

/// Correct the network's surface by the rule for its kind (module docs);
/// `None` for networks without one (corner lattices, refused at admission,
/// and 2D lattices).
pub fn correct(net: &mut Network, shape: &Shape) -> Option<SurfaceReport> {
    match net.lattice {
        Lattice::Cubic {
            s14, corner: false, ..
        } => Some(correct_lattice(net, LatticeFactors::for_connectivity(s14))),
        Lattice::Random { .. } => Some(correct_random(net, shape)),
        _ => None,
    }
}

/// Nodes deeper than `depth` below every face of the shape.
pub fn deep_nodes(net: &Network, shape: &Shape, depth: f64) -> Vec<bool> {
    net.pos
        .iter()
        .map(|p| shape.face_distances(p).iter().all(|&d| d >= depth))
        .collect()
}

/// Scale the face and edge springs of a node-centred cubic lattice.
pub fn correct_lattice(net: &mut Network, f: LatticeFactors) -> SurfaceReport {
    let a = match net.lattice {
        Lattice::Cubic { a, .. } => a,
        _ => unreachable!("correct_lattice on a cubic lattice only"),
    };
    // integer sites, recovered from the positions
    let mut lo = [f64::INFINITY; 3];
    for p in &net.pos {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
        }
    }
    let site = |p: &Vec3| -> [i64; 3] { [0, 1, 2].map(|d| ((p[d] - lo[d]) / a).round() as i64) };
    let sites: Vec<[i64; 3]> = net.pos.iter().map(site).collect();
    let mut n = [0usize; 3];
    for s in &sites {
        for d in 0..3 {
            n[d] = n[d].max(s[d] as usize + 1);
        }
    }
    let mut occupied = vec![false; n[0] * n[1] * n[2]];
    let index = |s: [i64; 3]| -> Option<usize> {
        (0..3)
            .all(|d| s[d] >= 0 && (s[d] as usize) < n[d])
            .then(|| (s[2] as usize * n[1] + s[1] as usize) * n[0] + s[0] as usize)
    };
    for s in &sites {
        occupied[index(*s).unwrap()] = true;
    }
    // bit 2d: the neighbour at -e_d is missing; bit 2d + 1: at +e_d
    let missing: Vec<u8> = sites
        .iter()
        .map(|s| {
            let mut m = 0u8;
            for d in 0..3 {
                for (b, step) in [(0, -1), (1, 1)] {
                    let mut t = *s;
                    t[d] += step;
                    if !index(t).is_some_and(|i| occupied[i]) {
                        m |= 1 << (2 * d + b);
                    }
                }
            }
            m
        })
        .collect();
    let mut scaled = 0;
    for s in 0..net.springs.len() {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        let both = missing[i] & missing[j];
        if both == 0 {
            continue;
        }
        let faces = (0..3)
            .filter(|&d| sites[i][d] == sites[j][d])
            .map(|d| ((both >> (2 * d)) & 3).count_ones())
            .sum::<u32>();
        let nearest = net.springs.rest[s] < 1.01 * a;
        let factor = match (faces, nearest) {
            (0, _) => continue,
            (1, true) => f.face_nearest,
            (1, false) => f.face_diagonal,
            _ => f.edge,
        };
        net.springs.k[s] *= factor;
        scaled += 1;
    }
    SurfaceReport {
        method: "lattice_faces".into(),
        springs_scaled: scaled,
        face_factor: Some(f.face_nearest),
        edge_factor: Some(f.edge),
        max_factor: None,
    }
}

/// The random-network correction (fitted: docs/physics.md 3.6): the springs
/// of a node within `RANDOM_DEPTH` mean node spacings l = (V/N)^(1/3) of a
/// face are scaled by 1 + `RANDOM_RAISE` per such face; a spring takes the
/// mean of its two nodes' factors.
pub const RANDOM_RAISE: f64 = 0.44;
pub const RANDOM_DEPTH: f64 = 1.0;

/// Scale the springs of a random network near its surface (module docs).
pub fn correct_random(net: &mut Network, shape: &Shape) -> SurfaceReport {
    let spacing = (net.volume / net.nodes().max(1) as f64).cbrt();
    let depth = RANDOM_DEPTH * spacing;
    let factor: Vec<f64> = net
        .pos
        .iter()
        .map(|p| {
            shape
                .face_distances(p)
                .iter()
                .filter(|&&d| d < depth)
                .map(|_| 1.0 + RANDOM_RAISE)
                .product::<f64>()
        })
        .collect();
    let mut scaled = 0;
    let mut max_factor: f64 = 1.0;
    for s in 0..net.springs.len() {
        let f = 0.5 * (factor[net.springs.i[s] as usize] + factor[net.springs.j[s] as usize]);
        if f != 1.0 {
            net.springs.k[s] *= f;
            scaled += 1;
            max_factor = max_factor.max(f);
        }
    }
    SurfaceReport {
        method: "surface_layer".into(),
        springs_scaled: scaled,
        face_factor: None,
        edge_factor: None,
        max_factor: Some(max_factor),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::network::cubic::{self, CubicParams};

    fn lattice(shape: &Shape) -> Network {
        let p = CubicParams {
            spacing: 1.0,
            s14: false,
            corner: false,
            density: 1.0,
        };
        cubic::build(shape, &p, &Control::silent()).unwrap()
    }

    #[test]
    fn a_cube_scales_its_face_and_edge_springs_by_their_factors() {
        // 3 x 3 x 3 nodes: 12 edges of 2 springs, 6 faces with 4 face-only
        // nearest-neighbour springs and 8 face diagonals each
        let mut net = lattice(&Shape::Box { size: [3.0; 3] });
        let r = correct_lattice(&mut net, LatticeFactors::for_connectivity(false));
        let count = |k: f64| {
            net.springs
                .k
                .iter()
                .filter(|&&x| (x - k).abs() < 1e-12)
                .count()
        };
        assert_eq!(count(15.0 / 8.0), 24);
        assert_eq!(count(1.5), 24);
        assert_eq!(count(5.0 / 6.0), 48);
        assert_eq!(r.springs_scaled, 96);
        // the rest, bulk springs: untouched
        assert_eq!(count(1.0), net.springs.len() - 96);
    }

    #[test]
    fn a_sphere_staircase_gets_the_same_factors_and_random_factors_grow_at_faces() {
        let mut net = lattice(&Shape::Sphere { radius: 4.0 });
        let r = correct_lattice(&mut net, LatticeFactors::for_connectivity(false));
        assert!(r.springs_scaled > 0);
        assert!(net
            .springs
            .k
            .iter()
            .all(|&k| [1.0, 1.5, 5.0 / 6.0, 15.0 / 8.0]
                .iter()
                .any(|f| (k - f).abs() < 1e-12)));
        // random: a node near one face gets 1.44, near an edge 1.44^2
        let shape = Shape::Box {
            size: [6.0, 6.0, 6.0],
        };
        let mut net = crate::network::random::build(
            &shape,
            &crate::network::random::RandomParams {
                min_distance: 0.8,
                max_distance: 1.5,
                count: crate::network::random::Count::Density(1.29),
                seed: 3,
                mass_density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        let before = net.springs.k.clone();
        let r = correct_random(&mut net, &shape);
        let top = (1.0 + RANDOM_RAISE).powi(3);
        assert!(r.max_factor.unwrap() > 1.0 && r.max_factor.unwrap() <= top + 1e-12);
        for s in 0..net.springs.len() {
            let ratio = net.springs.k[s] / before[s];
            assert!((1.0..=top + 1e-12).contains(&ratio));
        }
    }
}
