//! Implicit Newmark, average acceleration (gamma = 1/2, beta_N = 1/4):
//! unconditionally stable and, for linear springs, energy-conserving: over a
//! step T + V + D - W changes by nothing but the linear solve's residual,
//! with W the trapezoidal work 1/2 (F_n + F_n+1) . du and D the damping's
//! du . C du / dt. Each step solves K_eff du = b with K_eff = (4/dt^2 +
//! 2 alpha/dt) M + (1 + 2 beta/dt) K, prepared once by the static solvers
//! (direct, CG or multigrid: `solve::prepare`). Geometrically exact springs
//! iterate modified Newton on the same K_eff until the residual of the
//! step's equation is `solver.tolerance` of its load.

use crate::control::Control;
use crate::error::{Error, Result};
use crate::solve::csr::{dot, norm, Csr};
use crate::solve::{prepare, solve_prepared, SolverOptions};

use super::{after_step, Energies, Schedule, Snapshot, Start, System};

/// Most modified Newton iterations in a step of a nonlinear run.
pub const MAX_NEWTON: usize = 50;

/// Runs; returns the solves' iterations in all and the most of one step.
pub fn run(
    sys: &System,
    start: Start,
    schedule: Schedule,
    solver: &SolverOptions,
    observe: &mut dyn FnMut(&Snapshot),
    ctl: &Control,
) -> Result<(usize, usize)> {
    let n = sys.mass.len();
    let dt = schedule.dt;
    let super::Rayleigh { alpha, beta } = sys.damping;
    let k = sys
        .matrix
        .ok_or_else(|| Error::failed("dynamic", "newmark needs the assembled stiffness"))?;
    let cm = 4.0 / (dt * dt) + 2.0 * alpha / dt;
    let ck = 1.0 + 2.0 * beta / dt;
    let keff = effective(k, &sys.mass, cm, ck);
    let prepared = prepare(sys.net, sys.dofs, &keff, solver, ctl)?;
    let Start {
        displacement: mut u,
        velocity: mut v,
    } = start;
    let mut full = Vec::new();
    let mut fint = vec![0.0; n];
    let mut force = vec![0.0; n];
    let mut force_new = vec![0.0; n];
    let mut kv = vec![0.0; n];
    sys.force(0.0, &mut force);
    let mut elastic = sys.internal(&u, &mut fint, &mut full);
    k.mul_vec(&v, &mut kv);
    // M a_0 = F_0 - f_int(u_0) - C v_0
    let mut a: Vec<f64> = (0..n)
        .map(|i| (force[i] - fint[i] - alpha * sys.mass[i] * v[i] - beta * kv[i]) / sys.mass[i])
        .collect();
    let mut e = Energies {
        kinetic: sys.kinetic(&v),
        elastic,
        ..Default::default()
    };
    e.conserved = e.total();
    let start_e = e;
    observe(&Snapshot {
        step: 0,
        time: 0.0,
        displacement: &u,
        velocity: &v,
        energies: e,
    });
    let (mut total_iterations, mut most) = (0, 0);
    let mut du = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut trial = vec![0.0; n];
    let mut kdu = vec![0.0; n];
    for step in 1..=schedule.steps {
        let time = step as f64 * dt;
        sys.force(time, &mut force_new);
        // b = F' - f_int(u) + M (4/dt v + a) + alpha M v + beta K v
        k.mul_vec(&v, &mut kv);
        let b: Vec<f64> = (0..n)
            .map(|i| {
                force_new[i] - fint[i]
                    + sys.mass[i] * (4.0 / dt * v[i] + a[i] + alpha * v[i])
                    + beta * kv[i]
            })
            .collect();
        let (x, it, _) = solve_prepared(&prepared, &keff, &b, solver, ctl)?;
        du.copy_from_slice(&x);
        let mut iterations = it;
        if sys.nonlinear {
            // R(du) = cm M du + (ck - 1) K du + f_int(u + du) - f_int(u) - b,
            // zero after the first solve for linear springs
            let scale_b = norm(&b).max(f64::MIN_POSITIVE);
            let mut newton = 0;
            loop {
                for i in 0..n {
                    trial[i] = u[i] + du[i];
                }
                sys.internal(&trial, &mut r, &mut full);
                k.mul_vec(&du, &mut kdu);
                for i in 0..n {
                    r[i] = cm * sys.mass[i] * du[i] + (ck - 1.0) * kdu[i] + (r[i] - fint[i]) - b[i];
                }
                if norm(&r) <= solver.tolerance * scale_b {
                    break;
                }
                newton += 1;
                if newton > MAX_NEWTON {
                    return Err(Error::failed(
                        "dynamic",
                        format!(
                            "newmark's modified Newton did not converge in {MAX_NEWTON} iterations at step {step} (t = {time:.6e}, residual {:.3e} of the step's load): take a smaller dt",
                            norm(&r) / scale_b
                        ),
                    ));
                }
                let (c, it, _) = solve_prepared(&prepared, &keff, &r, solver, ctl)?;
                iterations += it.max(1);
                du.iter_mut().zip(&c).for_each(|(d, c)| *d -= c);
            }
        }
        total_iterations += iterations;
        most = most.max(iterations);
        // a' = 4/dt^2 du - 4/dt v - a, v' = 2/dt du - v
        k.mul_vec(&du, &mut kdu);
        let mdu: f64 = (0..n).map(|i| sys.mass[i] * du[i] * du[i]).sum();
        e.dissipated += (alpha * mdu + beta * dot(&du, &kdu)) / dt;
        e.work += 0.5
            * (0..n)
                .map(|i| (force[i] + force_new[i]) * du[i])
                .sum::<f64>();
        for i in 0..n {
            a[i] = 4.0 / (dt * dt) * du[i] - 4.0 / dt * v[i] - a[i];
            v[i] = 2.0 / dt * du[i] - v[i];
            u[i] += du[i];
        }
        std::mem::swap(&mut force, &mut force_new);
        elastic = sys.internal(&u, &mut fint, &mut full);
        e.kinetic = sys.kinetic(&v);
        e.elastic = elastic;
        e.conserved = e.total() + e.dissipated - e.work;
        after_step(
            step, time, &u, &v, &e, &start_e, &schedule, observe, 16, ctl,
        )?;
    }
    Ok((total_iterations, most))
}

/// cm M + ck K on K's pattern (every free row holds its diagonal).
fn effective(k: &Csr, mass: &[f64], cm: f64, ck: f64) -> Csr {
    let mut out = k.clone();
    for r in 0..out.nrows {
        for p in out.row_ptr[r]..out.row_ptr[r + 1] {
            out.val[p] *= ck;
            if out.col[p] as usize == r {
                out.val[p] += cm * mass[r];
            }
        }
    }
    out
}
