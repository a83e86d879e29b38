//! Legacy VTK (ASCII, POLYDATA): deformed node positions, springs as LINES,
//! point data `displacement` (vectors), cell data `spring_force` (tension
//! positive) and `strain`. Removed (broken) springs are left out. Opens in
//! ParaView and OVITO.

use std::io::Write;
use std::path::Path;

use crate::network::Network;

pub fn write(path: &Path, net: &Network, u: &[f64], removed: &[bool]) -> std::io::Result<()> {
    let d = net.dim;
    let n = net.nodes();
    let kept: Vec<usize> = (0..net.springs.len())
        .filter(|&s| !removed.get(s).copied().unwrap_or(false))
        .collect();
    let m = kept.len();
    let mut w = super::create(path).map_err(|e| std::io::Error::other(e.message()))?;
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "msm network, deformed (units a0, k0)")?;
    writeln!(w, "ASCII\nDATASET POLYDATA")?;
    writeln!(w, "POINTS {n} double")?;
    for v in 0..n {
        let mut p = net.pos[v];
        for c in 0..d {
            p[c] += u[d * v + c];
        }
        writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
    }
    writeln!(w, "LINES {m} {}", 3 * m)?;
    for &s in &kept {
        writeln!(w, "2 {} {}", net.springs.i[s], net.springs.j[s])?;
    }
    writeln!(w, "POINT_DATA {n}\nVECTORS displacement double")?;
    for v in 0..n {
        let mut x = [0.0; 3];
        x[..d].copy_from_slice(&u[d * v..d * v + d]);
        writeln!(w, "{:e} {:e} {:e}", x[0], x[1], x[2])?;
    }
    writeln!(
        w,
        "CELL_DATA {m}\nSCALARS spring_force double 1\nLOOKUP_TABLE default"
    )?;
    let mut strains = Vec::with_capacity(m);
    for &s in &kept {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        let mut r = [0.0; 3];
        for c in 0..3 {
            r[c] = net.pos[j][c] - net.pos[i][c];
            if c < d {
                r[c] += u[d * j + c] - u[d * i + c];
            }
        }
        let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let strain = len / net.springs.rest[s] - 1.0;
        strains.push(strain);
        writeln!(w, "{:e}", net.springs.k[s] * (len - net.springs.rest[s]))?;
    }
    writeln!(w, "SCALARS strain double 1\nLOOKUP_TABLE default")?;
    for e in strains {
        writeln!(w, "{e:e}")?;
    }
    w.flush()
}
