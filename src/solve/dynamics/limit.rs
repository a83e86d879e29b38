//! The explicit stability limit dt_c = 2 / omega_max (damped: times
//! sqrt(1 + zeta^2) - zeta, zeta the damping ratio at omega_max), with
//! omega_max^2 the largest eigenvalue of M^-1 K, from Lanczos steps on the
//! symmetric M^-1/2 K M^-1/2. Lanczos' largest Ritz value theta is a lower
//! bound of lambda_max; theta + beta_m |s_m| (the Ritz pair's residual) an
//! upper one (Parlett, The Symmetric Eigenvalue Problem, 13.2). The limit
//! takes the upper bound, so a step below it is stable; steps stop when the
//! two agree to `TOLERANCE`. Without reorthogonalisation: lost orthogonality
//! only repeats converged Ritz values, and the vectors kept are three.

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::error::{Error, Result};
use crate::solve::csr::{dot, norm};
use crate::solve::operator::Operator;

use super::Rayleigh;

/// Relative gap of the bounds at which Lanczos stops.
pub const TOLERANCE: f64 = 1e-3;

/// Most Lanczos steps.
pub const MAX_STEPS: usize = 400;

/// The estimate of omega_max and the limit it sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Limit {
    /// Lanczos' largest Ritz value's sqrt (a lower bound of omega_max).
    pub omega_max: f64,
    /// The upper bound of omega_max the limit uses.
    pub omega_max_bound: f64,
    /// The damping ratio at the bound.
    pub damping_ratio: f64,
    /// 2 / omega_max_bound, times sqrt(1 + zeta^2) - zeta when damped.
    pub dt_limit: f64,
    pub lanczos_steps: usize,
}

/// The limit of the free-dof stiffness `k` with masses `mass`.
pub fn estimate(k: &dyn Operator, mass: &[f64], damping: Rayleigh, ctl: &Control) -> Result<Limit> {
    let n = mass.len();
    if n == 0 {
        return Err(Error::failed("dynamic", "no free degree of freedom"));
    }
    let isq: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    // a fixed start rich in every mode: alternating signs excite the highest
    let mut q: Vec<f64> = (0..n)
        .map(|i| {
            let s = if (i / 3 + i) % 2 == 0 { 1.0 } else { -1.0 };
            s * (1.0 + 0.25 * ((i as f64) * 0.618_033_988_7).fract())
        })
        .collect();
    let q0 = norm(&q);
    q.iter_mut().for_each(|x| *x /= q0);
    let mut q_prev = vec![0.0; n];
    let (mut alphas, mut betas) = (Vec::new(), Vec::new());
    let mut beta_prev = 0.0;
    let mut x = vec![0.0; n];
    let mut y = vec![0.0; n];
    let (mut theta, mut bound) = (0.0f64, f64::INFINITY);
    for step in 1..=MAX_STEPS.min(n) {
        // w = A q - beta q_prev, A = M^-1/2 K M^-1/2
        for i in 0..n {
            x[i] = q[i] * isq[i];
        }
        k.apply(&x, &mut y);
        let mut w: Vec<f64> = (0..n)
            .map(|i| y[i] * isq[i] - beta_prev * q_prev[i])
            .collect();
        let a = dot(&w, &q);
        w.iter_mut().zip(&q).for_each(|(w, q)| *w -= a * q);
        let b = norm(&w);
        alphas.push(a);
        betas.push(b);
        if step % 10 == 0 || step == MAX_STEPS.min(n) || b <= 1e-14 * a.abs() {
            let (t, last) = top_ritz(&alphas, &betas);
            theta = t;
            bound = t + b * last.abs();
            if b <= 1e-14 * a.abs() || bound - theta <= TOLERANCE * theta {
                return Ok(limit(theta, bound, damping, step));
            }
            ctl.check()?;
        }
        q_prev = std::mem::replace(&mut q, w);
        q.iter_mut().for_each(|x| *x /= b);
        beta_prev = b;
    }
    Ok(limit(theta, bound, damping, alphas.len()))
}

fn limit(theta: f64, bound: f64, damping: Rayleigh, steps: usize) -> Limit {
    let (w, wb) = (theta.max(0.0).sqrt(), bound.max(0.0).sqrt());
    let zeta = damping.ratio(wb);
    Limit {
        omega_max: w,
        omega_max_bound: wb,
        damping_ratio: zeta,
        dt_limit: 2.0 / wb * ((1.0 + zeta * zeta).sqrt() - zeta),
        lanczos_steps: steps,
    }
}

/// The largest eigenvalue of the Lanczos tridiagonal and its eigenvector's
/// last component.
fn top_ritz(alphas: &[f64], betas: &[f64]) -> (f64, f64) {
    let m = alphas.len();
    let mut t = nalgebra::DMatrix::<f64>::zeros(m, m);
    for i in 0..m {
        t[(i, i)] = alphas[i];
        if i + 1 < m {
            t[(i, i + 1)] = betas[i];
            t[(i + 1, i)] = betas[i];
        }
    }
    let eig = t.symmetric_eigen();
    let (j, &top) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("m >= 1");
    (top, eig.eigenvectors[(m - 1, j)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::csr::Csr;

    /// A chain of n masses m between springs k, fixed at both ends:
    /// omega_max = 2 sqrt(k/m) sin(n pi / (2 (n + 1))).
    fn chain(n: usize, k: f64) -> Csr {
        let mut row_ptr = vec![0];
        let (mut col, mut val) = (Vec::new(), Vec::new());
        for i in 0..n {
            if i > 0 {
                col.push(i as u32 - 1);
                val.push(-k);
            }
            col.push(i as u32);
            val.push(2.0 * k);
            if i + 1 < n {
                col.push(i as u32 + 1);
                val.push(-k);
            }
            row_ptr.push(col.len());
        }
        Csr {
            nrows: n,
            ncols: n,
            row_ptr,
            col,
            val,
        }
    }

    #[test]
    fn the_bounds_hold_the_chains_highest_frequency() {
        for n in [5, 50, 500] {
            let (k, m) = (3.0f64, 2.0f64);
            let exact = 2.0
                * (k / m).sqrt()
                * (n as f64 * std::f64::consts::PI / (2.0 * (n as f64 + 1.0))).sin();
            let l = estimate(
                &chain(n, k),
                &vec![m; n],
                Rayleigh::default(),
                &Control::silent(),
            )
            .unwrap();
            assert!(
                l.omega_max <= exact * (1.0 + 1e-12),
                "{n}: {} > {exact}",
                l.omega_max
            );
            assert!(
                l.omega_max_bound >= exact * (1.0 - 1e-12),
                "{n}: {} < {exact}",
                l.omega_max_bound
            );
            assert!(l.omega_max_bound <= exact * (1.0 + TOLERANCE), "{n}");
            assert!((l.dt_limit - 2.0 / l.omega_max_bound).abs() < 1e-15);
        }
    }

    #[test]
    fn damping_shortens_the_limit() {
        let k = chain(50, 1.0);
        let free = estimate(&k, &vec![1.0; 50], Rayleigh::default(), &Control::silent()).unwrap();
        let damped = estimate(
            &k,
            &vec![1.0; 50],
            Rayleigh {
                alpha: 0.0,
                beta: 0.1,
            },
            &Control::silent(),
        )
        .unwrap();
        let zeta = 0.05 * damped.omega_max_bound;
        assert!((damped.damping_ratio - zeta).abs() < 1e-12);
        let want = free.dt_limit * ((1.0 + zeta * zeta).sqrt() - zeta);
        assert!((damped.dt_limit - want).abs() < 1e-12 * want);
    }
}
