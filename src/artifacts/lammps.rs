//! LAMMPS data file of the undeformed network (atom_style bond, bond_style
//! harmonic): one atom per node (molecule 1, its mass), one bond per spring.
//! LAMMPS's harmonic bond stores E = K (r - r0)^2, so K = k/2 and r0 is the rest
//! length; springs with the same (k, rest length), to the bit, share a bond
//! type. 2D networks get z = 0 and a thin z box (use `dimension 2`). A
//! network with angular springs is written for atom_style angle and
//! angle_style harmonic, E = K (theta - theta0)^2: K = beta/2, theta0 the
//! rest angle's magnitude in degrees (LAMMPS's angles are unsigned), atom 2
//! of each angle its vertex; each Angle Coeffs line ends with the exact
//! signed rest angle in radians as a comment (`# theta0_rad <value>`), which
//! LAMMPS ignores and msm's reader prefers, since degrees do not carry the
//! radians to the bit. Every number is Rust's shortest form that parses back
//! to the same f64 (`{:e}`), and K = k/2 is exact: msm reads the file back
//! (`network::given`, `"network": {"kind": "given", "file": ...}`) as the
//! same network to the bit. Optionally gzip-compressed as it is written
//! (`.lammps.gz`; `read_data` reads it as it is).

use std::io::Write;

use crate::network::Network;

pub fn write(file: impl Write, net: &Network, gzip: bool) -> std::io::Result<()> {
    write_state(file, net, None, gzip)
}

/// A state of the network to write instead of its rest: each node at X + u,
/// with its velocity (a `Velocities` section), and per-node values in a
/// custom section LAMMPS reads through `fix property/atom` (`read_data ...
/// fix ID NULL Forces`): the `dynamic` scene's start (`lammps_deck.rs`).
pub struct State<'a> {
    pub displacement: &'a [f64],
    pub velocity: &'a [f64],
    /// Columns per node, each `dim` values per node (the loads' forces).
    pub forces: &'a [Vec<f64>],
}

/// The data file of the network, at rest or in a [`State`].
pub fn write_state(
    file: impl Write,
    net: &Network,
    state: Option<&State>,
    gzip: bool,
) -> std::io::Result<()> {
    if gzip {
        let z = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
        let mut w = std::io::BufWriter::with_capacity(1 << 16, z);
        write_to(&mut w, net, state)?;
        w.into_inner()
            .map_err(|e| e.into_error())?
            .finish()?
            .flush()
    } else {
        let mut w = file;
        write_to(&mut w, net, state)?;
        w.flush()
    }
}

/// Group `count` items by their (a, b) values, equal to the bit (a type's
/// values are those of each of its items, so the file keeps every bit): the
/// type of each item (1-based) and one item per type. Sorted, so that the
/// memory is two u32 per item whatever the number of types (a random
/// network has a bond type per spring).
fn types(count: usize, value: impl Fn(usize) -> (f64, f64)) -> (Vec<u32>, Vec<usize>) {
    let mut order: Vec<u32> = (0..count as u32).collect();
    order.sort_by(|&x, &y| {
        let (a, b) = (value(x as usize), value(y as usize));
        a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1))
    });
    let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
    let mut type_of = vec![0u32; count];
    let mut first: Vec<usize> = Vec::new();
    for &i in &order {
        let v = value(i as usize);
        let new = match first.last() {
            Some(&f) => {
                let r = value(f);
                !(same(v.0, r.0) && same(v.1, r.1))
            }
            None => true,
        };
        if new {
            first.push(i as usize);
        }
        type_of[i as usize] = first.len() as u32;
    }
    (type_of, first)
}

fn write_to(w: &mut dyn Write, net: &Network, state: Option<&State>) -> std::io::Result<()> {
    let d = net.dim;
    let at = |v: usize| -> [f64; 3] {
        let mut p = net.pos[v];
        if let Some(s) = state {
            for c in 0..d {
                p[c] += s.displacement[d * v + c];
            }
        }
        p
    };
    let n = net.nodes();
    let m = net.springs.len();
    let sp = &net.springs;
    let (type_of, order) = types(m, |s| (sp.k[s], sp.rest[s]));
    let (atom_type, mass_of) = types(n, |v| (net.mass[v], 0.0));
    let masses: Vec<f64> = mass_of.iter().map(|&v| net.mass[v]).collect();
    let an = &net.angles;
    let na = an.len();
    let (angle_type, angle_order) = types(na, |t| (an.beta[t], an.rest[t]));
    let style = if na > 0 { "angle" } else { "bond" };
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in 0..n {
        let p = at(v);
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    writeln!(
        w,
        "LAMMPS data file from msm (units: a0, k0, m0; atom_style {style}; bond_style harmonic, K = k/2{})\n",
        if na > 0 { "; angle_style harmonic, K = beta/2" } else { "" }
    )?;
    writeln!(w, "{n} atoms\n{m} bonds")?;
    if na > 0 {
        writeln!(w, "{na} angles")?;
    }
    writeln!(
        w,
        "\n{} atom types\n{} bond types",
        masses.len(),
        order.len()
    )?;
    if na > 0 {
        writeln!(w, "{} angle types", angle_order.len())?;
    }
    writeln!(w)?;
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
    if na > 0 {
        writeln!(w, "\nAngle Coeffs # harmonic\n")?;
        for (t, &a) in angle_order.iter().enumerate() {
            writeln!(
                w,
                "{} {:e} {:e} # theta0_rad {:e}",
                t + 1,
                0.5 * an.beta[a],
                an.rest[a].abs().to_degrees(),
                an.rest[a]
            )?;
        }
    }
    writeln!(w, "\nAtoms # {style}\n")?;
    for v in 0..n {
        let p = at(v);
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
    if let Some(s) = state {
        writeln!(w, "\nVelocities\n")?;
        for v in 0..n {
            let mut u = [0.0; 3];
            u[..d].copy_from_slice(&s.velocity[d * v..d * v + d]);
            writeln!(w, "{} {:e} {:e} {:e}", v + 1, u[0], u[1], u[2])?;
        }
        if !s.forces.is_empty() {
            writeln!(w, "\nForces\n")?;
            for v in 0..n {
                write!(w, "{}", v + 1)?;
                for f in s.forces {
                    for c in 0..3 {
                        let x = if c < d { f[d * v + c] } else { 0.0 };
                        write!(w, " {x:e}")?;
                    }
                }
                writeln!(w)?;
            }
        }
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
    if na > 0 {
        writeln!(w, "\nAngles\n")?;
        for t in 0..na {
            writeln!(
                w,
                "{} {} {} {} {}",
                t + 1,
                angle_type[t],
                an.a[t] + 1,
                an.center[t] + 1,
                an.b[t] + 1
            )?;
        }
    }
    Ok(())
}
