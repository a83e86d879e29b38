//! The LAMMPS input script of a `dynamic` scene (`"artifacts": ["lammps"]`):
//! the same run in LAMMPS. `scene-N.in` reads `scene-N-start.lammps`, the
//! network's data file at the scene's start (node positions X + u0, a
//! `Velocities` section, and the loads' forces in a `Forces` section read by
//! `fix property/atom`), beside `scene-N.lammps`, the network at rest.
//!
//! The run: `units lj` in msm's units (a0, k0, m0), `bond_style harmonic`
//! (K = k/2), `pair_style zero` with the neighbour list never rebuilt (a
//! spring network has no pairs), velocity Verlet (`fix nve`, the scheme of
//! msm's `verlet`), the held components by `fix setforce` at zero (their
//! velocity is zero from the start), each load by `fix addforce` of its
//! per-atom forces times its time course, mass damping alpha M by `fix
//! viscous` (scaled by each atom type's mass; LAMMPS applies it at the half
//! step, as msm does), `timestep` dt, `run` steps, the probes dumped every
//! record, and the end state written by `write_dump`. LAMMPS's harmonic
//! bonds are geometrically exact: they are msm's `nonlinear` springs, and a
//! linear run differs from them by the order of the strain squared.
//! Stiffness damping (beta K) has no LAMMPS fix and is left out, said in
//! the script's header.

use std::io::Write;

use crate::network::Network;

/// What a `dynamic` scene hands its deck: the run and its start.
#[derive(Debug, Clone, Default)]
pub struct Run {
    pub dt: f64,
    pub steps: usize,
    pub record_every: usize,
    /// Per dof (the network's, `dim` per node).
    pub displacement: Vec<f64>,
    pub velocity: Vec<f64>,
    pub fixed: Vec<bool>,
    /// Each load: its force per dof, and the time it stops (None: never).
    pub loads: Vec<(Vec<f64>, Option<f64>)>,
    pub alpha: f64,
    pub beta: f64,
    pub nonlinear: bool,
    /// The probes' node ids.
    pub probes: Vec<usize>,
}

pub fn script_name(scene: usize) -> String {
    format!("scene-{scene}.in")
}

pub fn start_name(scene: usize, gzip: bool) -> String {
    format!(
        "scene-{scene}-start.lammps{}",
        if gzip { ".gz" } else { "" }
    )
}

/// Ids of `nodes` (0-based) as LAMMPS `group` commands of at most 500 ids
/// each (a group command appends).
fn group(w: &mut dyn Write, name: &str, nodes: &[usize]) -> std::io::Result<()> {
    for chunk in nodes.chunks(500) {
        write!(w, "group {name} id")?;
        for v in chunk {
            write!(w, " {}", v + 1)?;
        }
        writeln!(w)?;
    }
    Ok(())
}

pub fn write_script(
    mut w: impl Write,
    scene: usize,
    net: &Network,
    run: &Run,
    gzip: bool,
) -> std::io::Result<()> {
    let d = net.dim;
    let n = net.nodes();
    writeln!(
        w,
        "# msm dynamic scene {scene}: the same run in LAMMPS (lmp -in {})",
        script_name(scene)
    )?;
    writeln!(
        w,
        "# units: msm's a0, k0, m0 (t0 = sqrt(m0/k0)); springs as harmonic bonds, K = k/2"
    )?;
    if !run.nonlinear {
        writeln!(w, "# msm ran linear springs: LAMMPS's harmonic bonds are exact, so the runs differ by the order of the strain squared")?;
    }
    if run.beta != 0.0 {
        writeln!(
            w,
            "# stiffness damping beta = {:e} has no LAMMPS fix: left out (this run is not msm's)",
            run.beta
        )?;
    }
    writeln!(w, "units lj")?;
    writeln!(w, "dimension {d}")?;
    writeln!(w, "boundary s s {}", if d == 2 { "p" } else { "s" })?;
    writeln!(w, "atom_style bond")?;
    writeln!(w, "atom_modify map array")?;
    writeln!(w, "special_bonds lj/coul 0.0 1.0 1.0")?;
    writeln!(w, "bond_style harmonic")?;
    writeln!(w, "pair_style zero 1.0")?;
    let loads = !run.loads.is_empty();
    if loads {
        write!(w, "fix loads all property/atom")?;
        for k in 0..run.loads.len() {
            for c in ["x", "y", "z"] {
                write!(w, " d_f{k}{c}")?;
            }
        }
        writeln!(w)?;
        writeln!(
            w,
            "read_data {} fix loads NULL Forces",
            start_name(scene, gzip)
        )?;
    } else {
        writeln!(w, "read_data {}", start_name(scene, gzip))?;
    }
    writeln!(w, "pair_coeff * *")?;
    writeln!(w, "neighbor 0.0 bin")?;
    writeln!(w, "neigh_modify once yes")?;
    writeln!(w, "comm_modify cutoff 0.0")?;
    writeln!(w, "timestep {:e}", run.dt)?;
    writeln!(w, "fix step all nve")?;
    let names = ["x", "y", "z"];
    for c in 0..d {
        let held: Vec<usize> = (0..n).filter(|&v| run.fixed[d * v + c]).collect();
        if held.is_empty() {
            continue;
        }
        let g = format!("held_{}", names[c]);
        group(&mut w, &g, &held)?;
        let args: Vec<&str> = (0..3)
            .map(|k| if k == c { "0.0" } else { "NULL" })
            .collect();
        writeln!(w, "fix {g} {g} setforce {}", args.join(" "))?;
    }
    for (k, (_, until)) in run.loads.iter().enumerate() {
        // msm's pulse is on for t < duration (1 - 1e-12)
        let on = until.map_or(String::new(), |t| {
            format!("*(time<{:e})", t * (1.0 - 1e-12))
        });
        for c in names {
            writeln!(w, "variable f{k}{c} atom d_f{k}{c}{on}")?;
        }
        writeln!(w, "fix load{k} all addforce v_f{k}x v_f{k}y v_f{k}z")?;
    }
    if run.alpha != 0.0 {
        // gamma_i = alpha m_i: the types are the distinct masses (lammps.rs)
        let mut masses: Vec<f64> = net.mass.clone();
        masses.sort_by(f64::total_cmp);
        masses.dedup_by(|a, b| a.to_bits() == b.to_bits());
        write!(w, "fix damping all viscous {:e}", run.alpha)?;
        for (t, m) in masses.iter().enumerate() {
            write!(w, " scale {} {m:e}", t + 1)?;
        }
        writeln!(w)?;
    }
    if d == 2 {
        writeln!(w, "fix plane all enforce2d")?;
    }
    if !run.probes.is_empty() {
        let mut probes = run.probes.clone();
        probes.sort_unstable();
        probes.dedup();
        group(&mut w, "probes", &probes)?;
        writeln!(
            w,
            "dump probes probes custom {} scene-{scene}-probes.dump id x y z vx vy vz",
            run.record_every
        )?;
        writeln!(w, "dump_modify probes sort id format float %.17g")?;
    }
    writeln!(w, "thermo_style custom step time ke pe etotal")?;
    writeln!(w, "thermo {}", run.record_every.max(run.steps / 100).max(1))?;
    writeln!(w, "run {}", run.steps)?;
    writeln!(w, "write_dump all custom scene-{scene}-end.dump id x y z vx vy vz modify sort id format float %.17g")?;
    w.flush()
}
