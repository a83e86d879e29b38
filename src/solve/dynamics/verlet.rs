//! Explicit velocity Verlet (kick-drift-kick), symplectic and second order:
//! v+ = v + dt/2 a, u' = u + dt v+, a' = M^-1 (F' - f_int(u') - C v+),
//! v' = v+ + dt/2 a'. The damping force takes the half-step velocity v+ (the
//! central-difference scheme's), whose stability limit is (2 / omega_max)
//! (sqrt(1 + zeta^2) - zeta) with zeta the damping ratio at omega_max
//! (`limit`). Undamped, with linear springs and constant loads, the
//! modified energy T + V - W - dt^2/8 |M a|^2_(M^-1) is conserved to
//! round-off, while T + V itself oscillates by about (omega dt)^2 / 4 of
//! each mode's share. One stiffness product a step (two with stiffness
//! damping); the vector updates are fused into two passes over fixed
//! chunks, so a run has the same bits on any thread count.

use rayon::prelude::*;

use crate::control::Control;
use crate::error::Result;

use super::{after_step, Energies, Schedule, Snapshot, Start, System, CHUNK};

pub fn run(
    sys: &System,
    start: Start,
    schedule: Schedule,
    observe: &mut dyn FnMut(&Snapshot),
    ctl: &Control,
) -> Result<()> {
    let n = sys.mass.len();
    let (dt, h) = (schedule.dt, 0.5 * schedule.dt);
    let Rayleigh { alpha, beta } = sys.damping;
    let Start {
        displacement: mut u,
        velocity: mut v,
    } = start;
    let mut fint = vec![0.0; n];
    let mut full = Vec::new();
    // which vectors the passes read: no loads, no force; no stiffness
    // damping, no K v; constant loads, one force for both ends of a step
    let loaded = !sys.loads.is_empty();
    let stiff_damped = beta != 0.0;
    let mut force = vec![0.0; n];
    let mut force_old = if loaded { vec![0.0; n] } else { Vec::new() };
    let mut kv = vec![0.0; if stiff_damped { n } else { 0 }];
    let mut a = vec![0.0; n];
    sys.force(0.0, &mut force);
    let mut elastic = sys.internal(&u, &mut fint, &mut full);
    if beta != 0.0 {
        sys.stiffness.apply(&v, &mut kv);
    }
    // a = M^-1 (F - f_int - C v), and sum m a^2, T
    let accelerate = |a: &mut [f64],
                      v: &mut [f64],
                      force: &[f64],
                      fint: &[f64],
                      kv: &[f64],
                      kick: f64|
     -> (f64, f64) {
        let parts: Vec<(f64, f64)> = a
            .par_chunks_mut(CHUNK)
            .zip(v.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (a, v))| {
                let r = c * CHUNK..c * CHUNK + a.len();
                let (fi, m) = (&fint[r.clone()], &sys.mass[r.clone()]);
                let f = if loaded { &force[r.clone()] } else { &[][..] };
                let kv = if stiff_damped { &kv[r] } else { &[][..] };
                let (mut ma2, mut t) = (0.0, 0.0);
                for i in 0..a.len() {
                    // the same sums as with zero vectors in place of the
                    // ones left out: the same bits
                    let load = if loaded { f[i] } else { 0.0 };
                    let stiff = if stiff_damped { beta * kv[i] } else { 0.0 };
                    let damp = alpha * m[i] * v[i] + stiff;
                    let acc = (load - fi[i] - damp) / m[i];
                    a[i] = acc;
                    v[i] += kick * acc;
                    ma2 += m[i] * acc * acc;
                    t += m[i] * v[i] * v[i];
                }
                (ma2, t)
            })
            .collect();
        parts
            .iter()
            .fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + 0.5 * p.1))
    };
    // at t = 0 the damping takes v_0 itself; no kick
    let (ma2, kinetic) = accelerate(&mut a, &mut v, &force, &fint, &kv, 0.0);
    let mut e = Energies {
        kinetic,
        elastic,
        dissipated: 0.0,
        work: 0.0,
        conserved: 0.0,
    };
    let modified = |e: &Energies, ma2: f64| e.total() + e.dissipated - e.work - dt * dt / 8.0 * ma2;
    e.conserved = modified(&e, ma2);
    let start_e = e;
    observe(&Snapshot {
        step: 0,
        time: 0.0,
        displacement: &u,
        velocity: &v,
        energies: e,
    });
    let constant = sys
        .loads
        .iter()
        .all(|(_, h)| matches!(h, super::History::Step));
    for step in 1..=schedule.steps {
        let time = step as f64 * dt;
        if loaded && !constant {
            std::mem::swap(&mut force, &mut force_old);
            sys.force(time, &mut force);
        }
        // kick and drift: v+ = v + h a, u += dt v+; the work of the mean
        // force over the drift and the mass damping's dissipation (a
        // constant force is its own mean)
        let (f_now, f_old) = (&force, if constant { &force } else { &force_old });
        let parts: Vec<(f64, f64)> = v
            .par_chunks_mut(CHUNK)
            .zip(u.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (v, u))| {
                let r = c * CHUNK..c * CHUNK + v.len();
                let a = &a[r.clone()];
                let (f, fo) = if loaded {
                    (&f_now[r.clone()], &f_old[r.clone()])
                } else {
                    (&[][..], &[][..])
                };
                let m = if alpha != 0.0 { &sys.mass[r] } else { &[][..] };
                let (mut w, mut d) = (0.0, 0.0);
                for i in 0..v.len() {
                    v[i] += h * a[i];
                    u[i] += dt * v[i];
                    if loaded {
                        w += 0.5 * (f[i] + fo[i]) * dt * v[i];
                    }
                    if alpha != 0.0 {
                        d += m[i] * v[i] * v[i];
                    }
                }
                (w, d)
            })
            .collect();
        let (w, dm) = parts.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1));
        e.work += w;
        e.dissipated += dt * alpha * dm;
        elastic = sys.internal(&u, &mut fint, &mut full);
        if beta != 0.0 {
            sys.stiffness.apply(&v, &mut kv);
            e.dissipated += dt * beta * crate::solve::csr::dot(&v, &kv);
        }
        let (ma2, kinetic) = accelerate(&mut a, &mut v, &force, &fint, &kv, h);
        e.kinetic = kinetic;
        e.elastic = elastic;
        e.conserved = modified(&e, ma2);
        after_step(
            step, time, &u, &v, &e, &start_e, &schedule, observe, 64, ctl,
        )?;
    }
    Ok(())
}

use super::Rayleigh;
