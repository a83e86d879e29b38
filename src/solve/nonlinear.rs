//! Geometrically exact static equilibrium (large deformation): Newton's method on
//! the spring energy with a backtracking line search, load stepping with automatic
//! cut-back when a step fails, and a positive semi-definite tangent (the negative
//! geometric part of compressed springs is dropped) so every linear step is SPD.
//!
//! Each Newton step solves with the tangent: the direct solver refactors it on the
//! pattern analysed once; the iterative solvers run PCG on the tangent
//! preconditioned by the solver prepared for the small-strain stiffness, which
//! stays a good preconditioner.

use std::borrow::Cow;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::assemble::{energy_and_gradient, Stiffness};
use crate::solve::bc::BoundaryConditions;
use crate::solve::cg::pcg;
use crate::solve::csr::{dot, norm};
use crate::solve::{LinearSystem, Prepared, SolverOptions};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearOptions {
    /// Initial number of load steps.
    pub steps: usize,
    /// Newton iterations allowed per load step before it is cut back.
    pub max_newton: usize,
    /// Relative force residual ||f_ext - f_int|| / ||f_ext|| to reach.
    pub tolerance: f64,
    /// Smallest load increment (fraction of the full load) before giving up.
    pub min_increment: f64,
}

impl Default for NonlinearOptions {
    fn default() -> Self {
        NonlinearOptions {
            steps: 8,
            max_newton: 25,
            tolerance: 1e-8,
            min_increment: 1.0 / 4096.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NonlinearReport {
    /// Linear solver used in the Newton steps.
    pub method: Cow<'static, str>,
    pub load_steps: usize,
    pub newton_iterations: usize,
    pub cutbacks: usize,
    pub linear_iterations: usize,
    pub relative_residual: f64,
    pub seconds: f64,
}

/// Total potential energy and the free-dof residual (f_ext - f_int) at u.
fn residual(
    net: &Network,
    sys: &LinearSystem,
    bc: &BoundaryConditions,
    lambda: f64,
    u: &[f64],
    grad: &mut [f64],
) -> (f64, Vec<f64>) {
    let e = energy_and_gradient(net, u, grad, None);
    let mut work = 0.0;
    let r: Vec<f64> = sys
        .dofs
        .dof
        .iter()
        .map(|&d| {
            let d = d as usize;
            work += lambda * bc.force[d] * u[d];
            lambda * bc.force[d] - grad[d]
        })
        .collect();
    (e - work, r)
}

/// Solve the large-deformation equilibrium under the loads and prescribed
/// displacements of `bc`, reached in load steps. `sys` is the prepared linear
/// system of the same network and constraints.
pub fn solve(
    net: &Network,
    bc: &BoundaryConditions,
    sys: &LinearSystem,
    linear: &SolverOptions,
    opts: &NonlinearOptions,
    ctl: &Control,
) -> Result<(Vec<f64>, NonlinearReport)> {
    let t0 = Instant::now();
    let nd = bc.fixed.len();
    let mut tangent: Stiffness = sys.assembled(net);
    let mut direct = match &sys.prepared {
        Prepared::Direct(_) => Some(crate::solve::direct::Direct::analyse(
            net,
            &sys.dofs,
            &tangent.matrix,
        )?),
        _ => None,
    };
    let mut u = vec![0.0; nd];
    let mut grad = vec![0.0; nd];
    let mut flow = vec![0.0; nd];
    let mut flow_abs = vec![0.0; nd];
    let mut lambda = 0.0f64;
    let mut dl = 1.0 / opts.steps.max(1) as f64;
    let mut report = NonlinearReport {
        method: sys.prepared.name().into(),
        load_steps: 0,
        newton_iterations: 0,
        cutbacks: 0,
        linear_iterations: 0,
        relative_residual: 0.0,
        seconds: 0.0,
    };
    let fnorm_full = norm(&sys.dofs.gather(&bc.force));
    while lambda < 1.0 - 1e-15 {
        ctl.check()?;
        let target = (lambda + dl).min(1.0);
        let mut trial = u.clone();
        for d in 0..nd {
            if bc.fixed[d] {
                trial[d] = target * bc.value[d];
            }
        }
        let mut converged = false;
        let mut rel = f64::INFINITY;
        for _ in 0..opts.max_newton {
            let (pi0, r) = residual(net, sys, bc, target, &trial, &mut grad);
            // scale: the applied load, or the force flowing through the nodes
            // (which also sets the round-off floor of the residual)
            energy_and_gradient(net, &trial, &mut flow, Some(&mut flow_abs));
            let scale = (target * fnorm_full)
                .max(norm(&sys.dofs.gather(&flow_abs)))
                .max(1e-300);
            rel = norm(&r) / scale;
            if !rel.is_finite() {
                break;
            }
            if rel <= opts.tolerance {
                converged = true;
                break;
            }
            report.newton_iterations += 1;
            ctl.progress(Progress {
                stage: "solve",
                fraction: lambda,
                iteration: Some(report.newton_iterations),
                residual: Some(rel),
                detail: &[],
            });
            ctl.check()?;
            // the exact tangent while it is positive definite, else drop the
            // geometric part of compressed springs
            let mut delta = None;
            for drop_compressed in [false, true] {
                tangent.fill(net, &sys.dofs, Some(&trial), drop_compressed);
                let attempt = match (&mut direct, &sys.prepared) {
                    (Some(dsolver), _) => dsolver.factor(&tangent.matrix, &sys.dofs).map(|_| {
                        let mut x = r.clone();
                        dsolver.solve_in_place(&mut x);
                        (x, 0)
                    }),
                    (None, prepared) => {
                        let pre = prepared
                            .preconditioner(&tangent.matrix)
                            .expect("without a direct factor the solver is iterative");
                        pcg(
                            &tangent.matrix,
                            &r,
                            pre.as_ref(),
                            linear.tolerance.max(1e-12),
                            linear.max_iterations,
                            ctl,
                            "solve",
                        )
                        .map(|(x, o)| (x, o.iterations))
                    }
                };
                match attempt {
                    Ok((x, its)) => {
                        report.linear_iterations += its;
                        delta = Some(x);
                        break;
                    }
                    Err(Error::Canceled) => return Err(Error::Canceled),
                    Err(e) if drop_compressed => return Err(e),
                    Err(_) => continue,
                }
            }
            let delta = delta.expect("one tangent was solved");
            // backtracking line search on the total potential energy; near the
            // solution energy differences drown in round-off, so a step that
            // reduces the force residual is accepted too
            let slope = -dot(&r, &delta);
            let rnorm = norm(&r);
            let mut alpha = 1.0;
            let mut accepted = false;
            let mut cand = trial.clone();
            for _ in 0..12 {
                for (i, &d) in sys.dofs.dof.iter().enumerate() {
                    cand[d as usize] = trial[d as usize] + alpha * delta[i];
                }
                let (pi, rc) = residual(net, sys, bc, target, &cand, &mut grad);
                let energy_ok = pi.is_finite() && pi <= pi0 + 1e-4 * alpha * slope;
                let force_ok = norm(&rc) < (1.0 - 1e-4 * alpha) * rnorm;
                if energy_ok || force_ok {
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                break;
            }
            std::mem::swap(&mut trial, &mut cand);
        }
        if converged {
            u = trial;
            lambda = target;
            report.load_steps += 1;
            report.relative_residual = rel;
            dl = (dl * 1.5).min(1.0 / opts.steps.max(1) as f64 * 4.0);
        } else {
            report.cutbacks += 1;
            dl *= 0.5;
            if dl < opts.min_increment {
                return Err(Error::failed(
                    "solve",
                    format!(
                        "the nonlinear solve did not converge: the load increment fell below {} of the full load at {:.1}% of it (last residual {rel:.2e}); the structure may buckle or lose stability",
                        opts.min_increment,
                        100.0 * lambda
                    ),
                ));
            }
        }
    }
    report.seconds = t0.elapsed().as_secs_f64();
    if u.iter().any(|v| !v.is_finite()) {
        return Err(Error::failed(
            "solve",
            "the nonlinear solution is not finite",
        ));
    }
    Ok((u, report))
}
