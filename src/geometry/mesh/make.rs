//! Meshes made in code, for tests and benchmarks: a tessellated sphere, a
//! box, and a checked mesh of one group from either.

use crate::geometry::Vec3;

/// A UV sphere of radius `r` centred at the origin: `rings` rings of
/// `segments` quads between the poles, 2 rings segments - 2 segments
/// triangles (closed, outward normals).
pub fn uv_sphere(r: f64, rings: usize, segments: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    use std::f64::consts::PI;
    let mut v = vec![[0.0, 0.0, r]];
    for i in 1..rings {
        let th = PI * i as f64 / rings as f64;
        for j in 0..segments {
            let ph = 2.0 * PI * j as f64 / segments as f64;
            v.push([
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos(),
            ]);
        }
    }
    v.push([0.0, 0.0, -r]);
    let south = (v.len() - 1) as u32;
    let at = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let mut t = Vec::new();
    for j in 0..segments {
        t.push([0, at(1, j), at(1, j + 1)]);
        t.push([south, at(rings - 1, j + 1), at(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            t.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            t.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    (v, t)
}

/// The box [lo, hi] as 12 triangles, outward normals.
pub fn box_mesh(lo: Vec3, hi: Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let v: Vec<Vec3> = (0..8)
        .map(|k| {
            [
                if k & 1 == 0 { lo[0] } else { hi[0] },
                if k & 2 == 0 { lo[1] } else { hi[1] },
                if k & 4 == 0 { lo[2] } else { hi[2] },
            ]
        })
        .collect();
    let quads = [
        [0, 2, 3, 1], // z = lo
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}

/// A checked mesh of one group (`stl`) from vertices and triangles, as an
/// STL file would give them.
pub fn single(v: Vec<Vec3>, t: Vec<[u32; 3]>) -> Result<super::Mesh, super::MeshError> {
    let n = t.len();
    super::Mesh::new(
        super::Format::Stl,
        v,
        t,
        vec![0; n],
        vec!["stl".into()],
        super::DEFAULT_MAX_TRIANGLES,
    )
}
