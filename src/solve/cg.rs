//! Preconditioned conjugate gradients with a relative tolerance (residual over
//! load), progress reports and cancellation, and the 3x3 block-Jacobi
//! preconditioner (one block per node's free dofs). PCG keeps its step
//! lengths alpha_k and beta_k: they are the Lanczos tridiagonal of the
//! preconditioned matrix, whose extreme eigenvalues (Sturm bisection, O(m) per
//! probe) give the condition estimate of the report.

use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::solve::assemble::DofMap;
use crate::solve::csr::{axpy, dot, norm, Csr};
use crate::solve::operator::Operator;

/// z = M^-1 r for a symmetric positive definite M.
pub trait Preconditioner: Sync {
    fn apply(&self, r: &[f64], z: &mut [f64]);
}

/// Outcome of an iterative solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgOutcome {
    pub iterations: usize,
    pub relative_residual: f64,
    /// Condition number of the preconditioned matrix M^-1 A estimated from the
    /// Lanczos tridiagonal of the first `LANCZOS_CAP` iterations (a lower
    /// bound: the extreme Ritz values approach the spectrum's ends from inside);
    /// None without an iteration.
    pub condition_estimate: Option<f64>,
}

/// Iterations whose coefficients the condition estimate keeps: 2 f64 each, and
/// the estimate costs O(cap) per bisection step, once per solve.
pub const LANCZOS_CAP: usize = 5000;

/// The Lanczos tridiagonal of PCG from its coefficients: diagonal
/// 1/alpha_k + beta_{k-1}/alpha_{k-1}, off-diagonal sqrt(beta_k)/alpha_k.
/// `betas` has one fewer entry than `alphas` (or as many: the last is unused).
pub fn lanczos_tridiagonal(alphas: &[f64], betas: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = alphas.len();
    let mut d = Vec::with_capacity(m);
    let mut e = Vec::with_capacity(m.saturating_sub(1));
    for k in 0..m {
        let mut dk = 1.0 / alphas[k];
        if k > 0 {
            dk += betas[k - 1] / alphas[k - 1];
        }
        d.push(dk);
        if k + 1 < m {
            e.push(betas[k].sqrt() / alphas[k]);
        }
    }
    (d, e)
}

/// Eigenvalues of the symmetric tridiagonal (d, e) below `x` (Sturm count).
fn sturm_count(d: &[f64], e: &[f64], x: f64, tiny: f64) -> usize {
    let mut count = 0;
    let mut q = 1.0;
    for k in 0..d.len() {
        q = d[k] - x - if k > 0 { e[k - 1] * e[k - 1] / q } else { 0.0 };
        if q.abs() < tiny {
            q = -tiny;
        }
        if q < 0.0 {
            count += 1;
        }
    }
    count
}

/// The extreme eigenvalues (min, max) of the symmetric tridiagonal (d, e) by
/// Sturm bisection from Gershgorin bounds, each to 1e-10 relative (at most 200
/// halvings).
pub fn tridiagonal_extremes(d: &[f64], e: &[f64]) -> Option<(f64, f64)> {
    let m = d.len();
    if m == 0 || d.iter().chain(e).any(|v| !v.is_finite()) {
        return None;
    }
    let (mut glo, mut ghi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..m {
        let r = if k > 0 { e[k - 1].abs() } else { 0.0 } + if k + 1 < m { e[k].abs() } else { 0.0 };
        glo = glo.min(d[k] - r);
        ghi = ghi.max(d[k] + r);
    }
    let scale = glo.abs().max(ghi.abs());
    if scale == 0.0 {
        return None;
    }
    let tiny = f64::EPSILON * scale * 1e-3;
    // the index-th eigenvalue (0-based) by bisection on the Sturm count
    let nth = |index: usize| {
        let (mut lo, mut hi) = (glo, ghi);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if sturm_count(d, e, mid, tiny) > index {
                hi = mid;
            } else {
                lo = mid;
            }
            // relative to the eigenvalue itself, however small
            if hi - lo <= 1e-10 * lo.abs().min(hi.abs()) {
                break;
            }
        }
        0.5 * (lo + hi)
    };
    Some((nth(0), nth(m - 1)))
}

/// lambda_max / lambda_min of the Lanczos tridiagonal of PCG's coefficients;
/// None when it has no positive lower end.
pub fn condition_from_coefficients(alphas: &[f64], betas: &[f64]) -> Option<f64> {
    let (d, e) = lanczos_tridiagonal(alphas, betas);
    let (lo, hi) = tridiagonal_extremes(&d, &e)?;
    (lo > 0.0 && hi.is_finite()).then(|| (hi / lo).max(1.0))
}

/// Solve A x = b from x = 0 to ||b - A x|| <= tol ||b||.
pub fn pcg(
    a: &dyn Operator,
    b: &[f64],
    m: &dyn Preconditioner,
    tol: f64,
    max_iterations: usize,
    ctl: &Control,
    stage: &str,
) -> Result<(Vec<f64>, CgOutcome)> {
    pcg_from(a, b, vec![0.0; b.len()], m, tol, max_iterations, ctl, stage)
}

/// Solve A x = b from the guess `x` (a warm start: the previous solution of a
/// nearby system) to ||b - A x|| <= tol ||b||. A singular A is fine when b lies
/// in its range (a consistent system, such as the self-equilibrated loads of
/// free mechanisms): CG then converges in the range.
#[allow(clippy::too_many_arguments)]
pub fn pcg_from(
    a: &dyn Operator,
    b: &[f64],
    mut x: Vec<f64>,
    m: &dyn Preconditioner,
    tol: f64,
    max_iterations: usize,
    ctl: &Control,
    stage: &str,
) -> Result<(Vec<f64>, CgOutcome)> {
    let n = b.len();
    let bnorm = norm(b);
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok((
            x,
            CgOutcome {
                iterations: 0,
                relative_residual: 0.0,
                condition_estimate: None,
            },
        ));
    }
    let mut r = b.to_vec();
    {
        let mut ax = vec![0.0; n];
        a.apply(&x, &mut ax);
        axpy(-1.0, &ax, &mut r);
    }
    if norm(&r) <= tol * bnorm {
        let relative_residual = norm(&r) / bnorm;
        return Ok((
            x,
            CgOutcome {
                iterations: 0,
                relative_residual,
                condition_estimate: None,
            },
        ));
    }
    let mut z = vec![0.0; n];
    m.apply(&r, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut res = 1.0;
    let cap = max_iterations.min(LANCZOS_CAP);
    let mut alphas = Vec::with_capacity(cap.min(256));
    let mut betas = Vec::with_capacity(cap.min(256));
    for it in 1..=max_iterations {
        a.apply(&p, &mut q);
        let pq = dot(&p, &q);
        if pq.is_nan() || pq <= 0.0 || !pq.is_finite() {
            return Err(Error::failed(
                stage,
                format!(
                    "conjugate gradients broke down at iteration {it} (p.Ap = {pq:e}): the stiffness matrix is singular or indefinite, which means a floppy mode or an unconstrained rigid-body motion"
                ),
            ));
        }
        let alpha = rz / pq;
        if alphas.len() < cap {
            alphas.push(alpha);
        }
        axpy(alpha, &p, &mut x);
        axpy(-alpha, &q, &mut r);
        res = norm(&r) / bnorm;
        ctl.progress(Progress {
            stage,
            fraction: (res.ln() / tol.ln()).clamp(0.0, 1.0),
            iteration: Some(it),
            residual: Some(res),
            detail: &[],
        });
        ctl.check()?;
        if !res.is_finite() {
            return Err(Error::failed(stage, "the residual became NaN or infinite"));
        }
        if res <= tol {
            return Ok((
                x,
                CgOutcome {
                    iterations: it,
                    relative_residual: res,
                    condition_estimate: condition_from_coefficients(&alphas, &betas),
                },
            ));
        }
        m.apply(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        if betas.len() + 1 < cap {
            betas.push(beta);
        }
        rz = rz_new;
        for (pi, zi) in p.iter_mut().zip(&z) {
            *pi = zi + beta * *pi;
        }
    }
    Err(Error::failed(
        stage,
        format!(
            "conjugate gradients did not reach the relative residual {tol:e} in {max_iterations} iterations (reached {res:e}); a nearly floppy network converges very slowly: try the direct or multigrid solver"
        ),
    ))
}

/// Block-Jacobi: the inverse of each node's diagonal block of free dofs.
pub struct BlockJacobi {
    /// (first row, size, inverse block row-major 3x3)
    blocks: Vec<(u32, u8, [f64; 9])>,
}

impl BlockJacobi {
    pub fn new(a: &Csr, dofs: &DofMap) -> Result<Self> {
        let mut blocks = Vec::new();
        let mut r = 0usize;
        while r < a.nrows {
            let node = dofs.node_of(r);
            let mut size = 1;
            while r + size < a.nrows && dofs.node_of(r + size) == node {
                size += 1;
            }
            let mut m = nalgebra::DMatrix::<f64>::zeros(size, size);
            for i in 0..size {
                let (cols, vals) = a.row(r + i);
                for (&c, &v) in cols.iter().zip(vals) {
                    let c = c as usize;
                    if c >= r && c < r + size {
                        m[(i, c - r)] = v;
                    }
                }
            }
            // a block can be singular while its node is not floppy (its springs
            // span the space only with the help of a prescribed component): then
            // the diagonal alone preconditions it
            let scale = m.diagonal().max().max(f64::MIN_POSITIVE);
            let regular = m.determinant().abs() > 1e-12 * scale.powi(size as i32);
            let inv = match m.clone().try_inverse() {
                Some(inv) if regular && inv.iter().all(|x| x.is_finite()) => inv,
                _ if m.diagonal().iter().all(|&d| d > 0.0) => {
                    nalgebra::DMatrix::from_diagonal(&m.diagonal().map(|d| 1.0 / d))
                }
                _ => {
                    return Err(Error::failed(
                        "solve",
                        format!("node {node} has a free direction without stiffness: it is floppy (its springs do not span the space)"),
                    ))
                }
            };
            let mut flat = [0.0; 9];
            for i in 0..size {
                for j in 0..size {
                    flat[i * 3 + j] = inv[(i, j)];
                }
            }
            blocks.push((r as u32, size as u8, flat));
            r += size;
        }
        Ok(BlockJacobi { blocks })
    }
}

impl<P: Preconditioner> Preconditioner for &P {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        (**self).apply(r, z)
    }
}

impl Preconditioner for BlockJacobi {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        for (start, size, inv) in &self.blocks {
            let (s, n) = (*start as usize, *size as usize);
            for i in 0..n {
                let mut acc = 0.0;
                for j in 0..n {
                    acc += inv[i * 3 + j] * r[s + j];
                }
                z[s + i] = acc;
            }
        }
    }
}
