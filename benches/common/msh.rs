//! A small Gmsh MSH 4.1 writer (ASCII and binary) for the benches: one
//! node block and one block of 4-node tetrahedra (type 4), node tags
//! `1..=n`, element tags `1..=m`. Only what msm's reader needs (no
//! `$Entities`); written here because msm reads MSH and does not write it.

use std::io::{self, Write};

/// Write nodes `pos` and tetrahedra `tets` (0-based node ids) as MSH 4.1,
/// binary (`size_t` 8, little-endian) or ASCII.
pub fn write(
    w: &mut impl Write,
    pos: &[[f64; 3]],
    tets: &[[u32; 4]],
    binary: bool,
) -> io::Result<()> {
    let (n, m) = (pos.len() as u64, tets.len() as u64);
    w.write_all(b"$MeshFormat\n")?;
    if binary {
        w.write_all(b"4.1 1 8\n")?;
        w.write_all(&1i32.to_le_bytes())?;
        w.write_all(b"\n")?;
    } else {
        w.write_all(b"4.1 0 8\n")?;
    }
    w.write_all(b"$EndMeshFormat\n$Nodes\n")?;
    let z = |w: &mut dyn Write, x: u64| w.write_all(&x.to_le_bytes());
    let i = |w: &mut dyn Write, x: i32| w.write_all(&x.to_le_bytes());
    if binary {
        for x in [1, n, 1, n] {
            z(w, x)?;
        }
        i(w, 3)?;
        i(w, 1)?;
        i(w, 0)?;
        z(w, n)?;
        for t in 1..=n {
            z(w, t)?;
        }
        for p in pos {
            for x in p {
                w.write_all(&x.to_le_bytes())?;
            }
        }
        w.write_all(b"\n$EndNodes\n$Elements\n")?;
        for x in [1, m, 1, m] {
            z(w, x)?;
        }
        i(w, 3)?;
        i(w, 1)?;
        i(w, 4)?;
        z(w, m)?;
        for (e, t) in tets.iter().enumerate() {
            z(w, e as u64 + 1)?;
            for &v in t {
                z(w, v as u64 + 1)?;
            }
        }
        w.write_all(b"\n$EndElements\n")?;
    } else {
        writeln!(w, "1 {n} 1 {n}\n3 1 0 {n}")?;
        for t in 1..=n {
            writeln!(w, "{t}")?;
        }
        for p in pos {
            writeln!(w, "{} {} {}", p[0], p[1], p[2])?;
        }
        writeln!(w, "$EndNodes\n$Elements\n1 {m} 1 {m}\n3 1 4 {m}")?;
        for (e, t) in tets.iter().enumerate() {
            writeln!(
                w,
                "{} {} {} {} {}",
                e + 1,
                t[0] + 1,
                t[1] + 1,
                t[2] + 1,
                t[3] + 1
            )?;
        }
        w.write_all(b"$EndElements\n")?;
    }
    w.flush()
}

/// A grid of `c`^3 unit cubes (corners jittered by up to `jitter` along
/// each axis, deterministically), each cut into the six Kuhn tetrahedra
/// around its diagonal from corner (0,0,0) to (1,1,1), every one
/// positively oriented: `(c + 1)^3` nodes, `6 c^3` tetrahedra.
pub fn kuhn_grid(c: usize, jitter: f64) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let s = c + 1;
    let id = |x: usize, y: usize, z: usize| (x + s * (y + s * z)) as u32;
    let mut pos = Vec::with_capacity(s * s * s);
    for z in 0..s {
        for y in 0..s {
            for x in 0..s {
                let v = id(x, y, z) as u64;
                let r = |k: u64| jitter * (2.0 * unit(v * 3 + k) - 1.0);
                pos.push([x as f64 + r(0), y as f64 + r(1), z as f64 + r(2)]);
            }
        }
    }
    // corner bits: x + 2y + 4z; the six monotone paths 0 -> 7
    let paths: [[usize; 4]; 6] = [
        [0, 1, 3, 7],
        [0, 1, 5, 7],
        [0, 2, 3, 7],
        [0, 2, 6, 7],
        [0, 4, 5, 7],
        [0, 4, 6, 7],
    ];
    let corner = |b: usize| [(b & 1) as f64, (b >> 1 & 1) as f64, (b >> 2 & 1) as f64];
    let oriented: Vec<[usize; 4]> = paths
        .iter()
        .map(|&p| {
            let [a, b, c, d] = p.map(corner);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
            let det = u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
                + u[2] * (v[0] * w[1] - v[1] * w[0]);
            if det < 0.0 {
                [p[0], p[2], p[1], p[3]]
            } else {
                p
            }
        })
        .collect();
    let mut tets = Vec::with_capacity(6 * c * c * c);
    for z in 0..c {
        for y in 0..c {
            for x in 0..c {
                let at = |b: usize| id(x + (b & 1), y + (b >> 1 & 1), z + (b >> 2 & 1));
                for p in &oriented {
                    tets.push(p.map(at));
                }
            }
        }
    }
    (pos, tets)
}

/// A deterministic number in [0, 1) from `k` (splitmix64).
pub fn unit(k: u64) -> f64 {
    let mut z = k.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}
