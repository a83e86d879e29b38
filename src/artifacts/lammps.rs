//! LAMMPS data file of the undeformed network (atom_style bond, bond_style
//! harmonic): one atom per node (molecule 1, its mass), one bond per spring.
//! LAMMPS's harmonic bond stores E = K (r - r0)^2, so K = k/2 and r0 is the rest
//! length; springs with the same (k, rest length) share a bond type. 2D networks
//! get z = 0 and a thin z box (use `dimension 2`). Optionally gzip-compressed
//! as it is written (`.lammps.gz`; `read_data` reads it as it is).

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

use crate::network::Network;

pub fn write(path: &Path, net: &Network, gzip: bool) -> std::io::Result<()> {
    let file = super::create(path).map_err(|e| std::io::Error::other(e.message()))?;
    if gzip {
        let z = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
        let mut w = std::io::BufWriter::with_capacity(1 << 16, z);
        write_to(&mut w, net)?;
        w.into_inner()
            .map_err(|e| e.into_error())?
            .finish()?
            .flush()
    } else {
        let mut w = file;
        write_to(&mut w, net)?;
        w.flush()
    }
}

fn write_to(w: &mut dyn Write, net: &Network) -> std::io::Result<()> {
    let n = net.nodes();
    let m = net.springs.len();
    // bond types by (k, r0), rounded to 12 significant digits
    let key = |s: usize| {
        (
            format!("{:.12e}", net.springs.k[s]),
            format!("{:.12e}", net.springs.rest[s]),
        )
    };
    let mut types: HashMap<(String, String), usize> = HashMap::new();
    let mut order: Vec<usize> = Vec::new();
    let mut type_of = Vec::with_capacity(m);
    for s in 0..m {
        let next = types.len() + 1;
        let t = *types.entry(key(s)).or_insert_with(|| {
            order.push(s);
            next
        });
        type_of.push(t);
    }
    // one atom type per distinct mass
    let mut masses: Vec<f64> = Vec::new();
    let mut atom_type = Vec::with_capacity(n);
    for v in 0..n {
        let t = match masses
            .iter()
            .position(|&x| (x - net.mass[v]).abs() <= 1e-12 * x.abs())
        {
            Some(t) => t,
            None => {
                masses.push(net.mass[v]);
                masses.len() - 1
            }
        };
        atom_type.push(t + 1);
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &net.pos {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    writeln!(
        w,
        "LAMMPS data file from msm (units: a0, k0, m0; bond_style harmonic, K = k/2)\n"
    )?;
    writeln!(w, "{n} atoms\n{m} bonds\n")?;
    writeln!(
        w,
        "{} atom types\n{} bond types\n",
        masses.len(),
        types.len()
    )?;
    let names = ["x", "y", "z"];
    for c in 0..3 {
        let pad = 0.5 * (hi[c] - lo[c]).max(1.0) * 0.1 + 0.5;
        writeln!(
            w,
            "{:e} {:e} {}lo {}hi",
            lo[c] - pad,
            hi[c] + pad,
            names[c],
            names[c]
        )?;
    }
    writeln!(w, "\nMasses\n")?;
    for (t, m) in masses.iter().enumerate() {
        writeln!(w, "{} {m:e}", t + 1)?;
    }
    writeln!(w, "\nBond Coeffs # harmonic\n")?;
    for (t, &s) in order.iter().enumerate() {
        writeln!(
            w,
            "{} {:e} {:e}",
            t + 1,
            0.5 * net.springs.k[s],
            net.springs.rest[s]
        )?;
    }
    writeln!(w, "\nAtoms # bond\n")?;
    for v in 0..n {
        let p = net.pos[v];
        writeln!(
            w,
            "{} 1 {} {:e} {:e} {:e}",
            v + 1,
            atom_type[v],
            p[0],
            p[1],
            p[2]
        )?;
    }
    writeln!(w, "\nBonds\n")?;
    for s in 0..m {
        writeln!(
            w,
            "{} {} {} {}",
            s + 1,
            type_of[s],
            net.springs.i[s] + 1,
            net.springs.j[s] + 1
        )?;
    }
    Ok(())
}
