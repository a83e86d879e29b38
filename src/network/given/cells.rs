//! The cells of a given mesh: their volumes (the object's V of Eq. 19/20
//! when a network comes with its cells) and their unique edges (the
//! springs of a tet mesh network, the most common MSM in graphics), and
//! for hexahedra the edges plus the face diagonals (s18-like).
//!
//! Hexahedra are kept apart from the tetrahedra (`GivenData::hexes`): a
//! per-tetrahedron calibration reads the tetrahedra around an edge, and a
//! hexahedron split into tetrahedra would hand it cells whose edges are
//! not all springs. Their volume is measured by that split (six
//! tetrahedra around the diagonal 0-6), exact for parallelepipeds.

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;

/// Signed volume of the tetrahedron `t` (positive when `d` is on the side of
/// `a, b, c` their counter-clockwise normal points to).
pub fn tet_volume(pos: &[Vec3], t: &[u64; 4]) -> f64 {
    let [a, b, c, d] = t.map(|v| pos[v as usize]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0]))
        / 6.0
}

/// The six edges of a tetrahedron, as pairs of its corners' slots.
pub const TET_EDGES: [[usize; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];

/// The unique edges of the tetrahedra, each `[i, j]` with i < j, sorted:
/// the springs of a tet mesh network, in the order their per-spring arrays
/// (constants, rest lengths) follow.
pub fn tet_edges(tets: &[[u64; 4]]) -> Vec<[u64; 2]> {
    mesh_springs(tets, &[], MeshSprings::Edges)
}

/// The twelve edges of a hexahedron, corners in VTK and Gmsh order (0-3
/// the bottom face counter-clockwise, 4-7 the top above them).
pub const HEX_EDGES: [[usize; 2]; 12] = [
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 0],
    [4, 5],
    [5, 6],
    [6, 7],
    [7, 4],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// The twelve face diagonals of a hexahedron (two per face).
pub const HEX_FACE_DIAGONALS: [[usize; 2]; 12] = [
    [0, 2],
    [1, 3],
    [4, 6],
    [5, 7],
    [0, 5],
    [1, 4],
    [1, 6],
    [2, 5],
    [2, 7],
    [3, 6],
    [3, 4],
    [0, 7],
];

/// A hexahedron as six tetrahedra around its diagonal 0-6, each positive
/// for a hexahedron in the right-handed order.
const HEX_TETS: [[usize; 4]; 6] = [
    [0, 1, 2, 6],
    [0, 2, 3, 6],
    [0, 3, 7, 6],
    [0, 7, 4, 6],
    [0, 4, 5, 6],
    [0, 5, 1, 6],
];

/// The volume of a hexahedron: the sum of its six tetrahedra's signed
/// volumes (positive in VTK's corner order).
pub fn hex_volume(pos: &[Vec3], h: &[u64; 8]) -> f64 {
    HEX_TETS
        .iter()
        .map(|t| tet_volume(pos, &t.map(|c| h[c])))
        .sum()
}

/// Which springs a mesh file's cells give (`network.springs` as a string).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub enum MeshSprings {
    /// The cells' unique edges (the default for tetrahedra).
    #[serde(rename = "edges")]
    Edges,
    /// The edges plus the face diagonals of each hexahedron (s18-like; the
    /// default for hexahedra; tetrahedra have no face diagonals).
    #[serde(rename = "edges+face_diagonals")]
    EdgesFaceDiagonals,
}

impl MeshSprings {
    /// The default for a mesh's cells: face diagonals when it has
    /// hexahedra (their edges alone do not resist shear).
    pub fn default_for(hexes: usize) -> MeshSprings {
        if hexes > 0 {
            MeshSprings::EdgesFaceDiagonals
        } else {
            MeshSprings::Edges
        }
    }
}

/// The unique springs of a mesh's cells, each `[i, j]` with i < j,
/// sorted: the tetrahedra's edges and the hexahedra's edges, plus their
/// face diagonals for [`MeshSprings::EdgesFaceDiagonals`].
pub fn mesh_springs(tets: &[[u64; 4]], hexes: &[[u64; 8]], mode: MeshSprings) -> Vec<[u64; 2]> {
    let diagonals: &[[usize; 2]] = match mode {
        MeshSprings::Edges => &[],
        MeshSprings::EdgesFaceDiagonals => &HEX_FACE_DIAGONALS,
    };
    let hex_pairs: Vec<[usize; 2]> = HEX_EDGES.iter().chain(diagonals).copied().collect();
    let count = 6 * tets.len() + hex_pairs.len() * hexes.len();
    let Some(max) = tets.iter().flatten().chain(hexes.iter().flatten()).max() else {
        return Vec::new();
    };
    // grouped by their smaller end (`pairs.rs`: a count per node up to the
    // largest id, so for ids about as many as the cells' corners), 4 bytes
    // a pair of a batch beside the result; else one sort of all the pairs
    if *max < 8 * count as u64 + 1024 {
        let pairs = |f: &mut dyn FnMut(u32, u32)| {
            for t in tets {
                for [a, b] in TET_EDGES {
                    let (i, j) = (t[a], t[b]);
                    f(i.min(j) as u32, i.max(j) as u32);
                }
            }
            for h in hexes {
                for [a, b] in &hex_pairs {
                    let (i, j) = (h[*a], h[*b]);
                    f(i.min(j) as u32, i.max(j) as u32);
                }
            }
        };
        let mut e: Vec<[u64; 2]> = Vec::new();
        let unique = |i: u32, js: &mut [u32]| {
            let mut last = None;
            for &j in js.iter() {
                if last != Some(j) {
                    e.push([i as u64, j as u64]);
                    last = Some(j);
                }
            }
        };
        if super::pairs::by_smaller_end(*max as usize + 1, count, pairs, unique).is_some() {
            e.shrink_to_fit();
            return e;
        }
    }
    let mut e: Vec<[u64; 2]> = Vec::with_capacity(count);
    for t in tets {
        for [a, b] in TET_EDGES {
            let (i, j) = (t[a], t[b]);
            e.push([i.min(j), i.max(j)]);
        }
    }
    for h in hexes {
        for [a, b] in &hex_pairs {
            let (i, j) = (h[*a], h[*b]);
            e.push([i.min(j), i.max(j)]);
        }
    }
    e.sort_unstable();
    e.dedup();
    e.shrink_to_fit();
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cube_of_five_tetrahedra_has_its_volume_and_eighteen_edges() {
        // the unit cube's corners, v = x + 2y + 4z
        let pos: Vec<Vec3> = (0..8)
            .map(|v| [(v & 1) as f64, (v >> 1 & 1) as f64, (v >> 2 & 1) as f64])
            .collect();
        // the central tetrahedron and the four at alternate corners
        let tets = [
            [1, 2, 4, 7],
            [0, 1, 2, 4],
            [3, 1, 2, 7],
            [5, 1, 4, 7],
            [6, 2, 4, 7],
        ];
        let v: f64 = tets.iter().map(|t| tet_volume(&pos, t).abs()).sum();
        assert!((v - 1.0).abs() < 1e-15, "{v}");
        assert!((tet_volume(&pos, &tets[0]).abs() - 1.0 / 3.0).abs() < 1e-15);
        // 12 cube edges and 6 face diagonals
        assert_eq!(tet_edges(&tets).len(), 18);
        assert!(tet_edges(&tets).windows(2).all(|w| w[0] < w[1]));
        // ids far apart (the sort of all the pairs) give the same edges
        let far: Vec<[u64; 4]> = tets.iter().map(|t| t.map(|v| v << 40)).collect();
        let e: Vec<[u64; 2]> = tet_edges(&tets)
            .iter()
            .map(|e| e.map(|v| v << 40))
            .collect();
        assert_eq!(tet_edges(&far), e);
    }

    #[test]
    fn a_unit_hexahedron_has_volume_one_and_eighteen_or_twelve_springs() {
        let pos: Vec<Vec3> = (0..8)
            .map(|v| [(v & 1) as f64, (v >> 1 & 1) as f64, (v >> 2 & 1) as f64])
            .collect();
        // VTK order: the bottom face counter-clockwise, then the top
        let h = [0, 1, 3, 2, 4, 5, 7, 6];
        assert!((hex_volume(&pos, &h) - 1.0).abs() < 1e-15);
        let all = mesh_springs(&[], &[h], MeshSprings::EdgesFaceDiagonals);
        assert_eq!(all.len(), 24);
        let lengths = |e: &[[u64; 2]]| {
            e.iter()
                .map(|&[i, j]| {
                    let (a, b) = (pos[i as usize], pos[j as usize]);
                    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
                })
                .collect::<Vec<f64>>()
        };
        // 12 unit edges and 12 face diagonals of sqrt 2, no body diagonal
        let l = lengths(&all);
        assert_eq!(l.iter().filter(|&&x| (x - 1.0).abs() < 1e-12).count(), 12);
        assert_eq!(
            l.iter()
                .filter(|&&x| (x - 2f64.sqrt()).abs() < 1e-12)
                .count(),
            12
        );
        let edges = mesh_springs(&[], &[h], MeshSprings::Edges);
        assert!(lengths(&edges).iter().all(|&x| (x - 1.0).abs() < 1e-12));
        assert_eq!(edges.len(), 12);
    }
}
