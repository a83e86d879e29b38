//! Preconditioned conjugate gradients with a relative tolerance (residual over
//! load), progress reports and cancellation, and the 3x3 block-Jacobi
//! preconditioner (one block per node's free dofs).

use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::solve::assemble::DofMap;
use crate::solve::csr::{axpy, dot, norm, Csr};

/// z = M^-1 r for a symmetric positive definite M.
pub trait Preconditioner: Sync {
    fn apply(&self, r: &[f64], z: &mut [f64]);
}

/// Outcome of an iterative solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgOutcome {
    pub iterations: usize,
    pub relative_residual: f64,
}

/// Solve A x = b from x = 0 to ||b - A x|| <= tol ||b||.
pub fn pcg(
    a: &Csr,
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
    a: &Csr,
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
            },
        ));
    }
    let mut r = b.to_vec();
    {
        let mut ax = vec![0.0; n];
        a.mul_vec(&x, &mut ax);
        axpy(-1.0, &ax, &mut r);
    }
    if norm(&r) <= tol * bnorm {
        let relative_residual = norm(&r) / bnorm;
        return Ok((
            x,
            CgOutcome {
                iterations: 0,
                relative_residual,
            },
        ));
    }
    let mut z = vec![0.0; n];
    m.apply(&r, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut res = 1.0;
    for it in 1..=max_iterations {
        a.mul_vec(&p, &mut q);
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
                },
            ));
        }
        m.apply(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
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
