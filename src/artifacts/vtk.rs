//! Legacy VTK (ASCII, POLYDATA): deformed node positions, springs as LINES,
//! point data `displacement` (vectors), cell data `spring_force` (tension
//! positive) and `strain`. Removed (broken) springs are left out. Opens in
//! ParaView and OVITO.

use std::io::Write;

use super::spring_length;
use crate::network::Network;

pub fn write(mut w: impl Write, net: &Network, u: &[f64], removed: &[bool]) -> std::io::Result<()> {
    let d = net.dim;
    let n = net.nodes();
    let is_kept = |s: &usize| !removed.get(*s).copied().unwrap_or(false);
    let m = (0..net.springs.len()).filter(is_kept).count();
    let kept = || (0..net.springs.len()).filter(is_kept);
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
    for s in kept() {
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
    let sp = &net.springs;
    for s in kept() {
        writeln!(w, "{:e}", sp.k[s] * (spring_length(net, u, s) - sp.rest[s]))?;
    }
    writeln!(w, "SCALARS strain double 1\nLOOKUP_TABLE default")?;
    for s in kept() {
        writeln!(w, "{:e}", spring_length(net, u, s) / sp.rest[s] - 1.0)?;
    }
    w.flush()
}
