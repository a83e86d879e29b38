//! LOBPCG (Knyazev 2001) for the lowest pairs of K u = lambda M u, M
//! diagonal, preconditioned by the multigrid V-cycle of K (of K + shift M
//! when the supports leave rigid-body modes, which make K singular).
//!
//! Written here, not taken from a crate: the Rust crates that have LOBPCG
//! (linfa-linalg) work on dense ndarray operators without a generalized
//! diagonal M or a preconditioner of our own multigrid.
//!
//! Each iteration: residuals R = K X - M X Lambda; the columns whose
//! residual meets the tolerance are soft-locked (they stay in the basis, but
//! get no new search direction); W = T R for the others; the basis
//! [X, W, P] is M-orthonormalised by SVQB (Stathopoulos and Wu 2002: the
//! Gram matrix's eigendecomposition, directions below round-off dropped,
//! twice when it was ill-conditioned) and Rayleigh-Ritz on it gives the new
//! X; P = X_new - X_old (X_old^T M X_new), the part of the step outside the
//! old block (Hetmaniuk and Lehoucq 2006). The block holds the pairs asked
//! for plus guard vectors, which converge the wanted ones faster and are
//! never reported. The starting block is a fixed ChaCha8 stream: the same
//! problem gives the same pairs.

use std::borrow::Cow;

use faer::{Mat, Side};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{EigenReport, Eigenpairs, Problem};
use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::solve::amg::Amg;
use crate::solve::cg::Preconditioner;
use crate::solve::csr::{norm, Csr};
use crate::solve::operator::Operator;

/// The seed of the starting block.
const SEED: u64 = 0x006d_6f64_6573;

/// The relative shift of K + shift M that the preconditioner of a free body
/// factors, times max K_ii / m_i (about a quarter of lambda_max).
const SHIFT: f64 = 1e-3;

/// The diagonal preconditioner of a matrix of no network.
struct Jacobi(Vec<f64>);

impl Preconditioner for Jacobi {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        for ((z, r), d) in z.iter_mut().zip(r).zip(&self.0) {
            *z = r * d;
        }
    }
}

/// Block size: the pairs asked for and guard vectors.
pub fn block_size(p: &Problem) -> usize {
    p.count + (p.count / 4).max(4)
}

/// K + shift M (a copy of K with the diagonal raised).
fn shifted(k: &Csr, mass: &[f64], shift: f64) -> Csr {
    let mut s = k.clone();
    for r in 0..s.nrows {
        let (lo, hi) = (s.row_ptr[r], s.row_ptr[r + 1]);
        for p in lo..hi {
            if s.col[p] as usize == r {
                s.val[p] += shift * mass[r];
            }
        }
    }
    s
}

/// Columns of `s` times the diagonal `d`.
fn scale_rows(s: &Mat<f64>, d: &[f64]) -> Mat<f64> {
    Mat::from_fn(s.nrows(), s.ncols(), |i, j| d[i] * s[(i, j)])
}

/// K applied to each column.
fn apply_cols(k: &Csr, s: &Mat<f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(s.nrows(), s.ncols());
    for j in 0..s.ncols() {
        k.mul_vec(s.col_as_slice(j), out.col_as_slice_mut(j));
    }
    out
}

/// M-orthonormalise the columns of `s` (SVQB), dropping the directions whose
/// Gram eigenvalue is below round-off; returns the new basis.
fn svqb(s: &Mat<f64>, mass: &[f64]) -> Result<Mat<f64>> {
    let mut s = s.clone();
    for _pass in 0..3 {
        let ms = scale_rows(&s, mass);
        let g: Mat<f64> = s.transpose() * &ms;
        let k = g.nrows();
        let d: Vec<f64> = (0..k).map(|i| 1.0 / g[(i, i)].max(1e-300).sqrt()).collect();
        let gs = Mat::from_fn(k, k, |i, j| d[i] * g[(i, j)] * d[j]);
        let evd = gs
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| Error::failed("eigen", format!("SVQB failed: {e:?}")))?;
        let (v, l) = (evd.U(), evd.S().column_vector());
        let lmax = (0..k).map(|i| l[i]).fold(0.0, f64::max);
        let keep: Vec<usize> = (0..k).filter(|&i| l[i] > 1e-14 * lmax).collect();
        if keep.is_empty() {
            return Err(Error::failed("eigen", "the LOBPCG basis collapsed"));
        }
        let t = Mat::from_fn(k, keep.len(), |i, c| {
            d[i] * v[(i, keep[c])] / l[keep[c]].sqrt()
        });
        s = &s * &t;
        let lmin = keep.iter().map(|&i| l[i]).fold(f64::INFINITY, f64::min);
        // well conditioned: one pass is orthonormal to round-off
        if lmin > 1e-6 * lmax {
            break;
        }
    }
    Ok(s)
}

/// Rayleigh-Ritz on an M-orthonormal basis `s`: the lowest `nx` Ritz values
/// and their coefficients.
fn rayleigh_ritz(s: &Mat<f64>, ks: &Mat<f64>, nx: usize) -> Result<(Vec<f64>, Mat<f64>)> {
    let g: Mat<f64> = s.transpose() * ks;
    let k = g.nrows();
    let gs = Mat::from_fn(k, k, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
    let evd = gs
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::failed("eigen", format!("Rayleigh-Ritz failed: {e:?}")))?;
    let (v, l) = (evd.U(), evd.S().column_vector());
    let nx = nx.min(k);
    Ok((
        (0..nx).map(|i| l[i]).collect(),
        Mat::from_fn(k, nx, |i, j| v[(i, j)]),
    ))
}

pub fn lowest(p: &Problem, tol: f64, max_iterations: usize, ctl: &Control) -> Result<Eigenpairs> {
    let k = p.stiffness;
    let n = k.nrows;
    let mass = &p.mass;
    let nx = block_size(p).min(n / 3);
    let wanted = p.count;
    if nx < wanted {
        return Err(Error::failed(
            "eigen",
            format!("LOBPCG needs 3 x {wanted} unknowns at least, and has {n}"),
        ));
    }
    // the preconditioner: multigrid of K, or of K + shift M for a free body
    ctl.stage("setup", 0.0);
    let diag = k.diagonal();
    let scale = diag
        .iter()
        .zip(mass)
        .map(|(d, m)| d / m)
        .fold(0.0, f64::max);
    let shifted = (p.rigid > 0).then(|| shifted(k, mass, SHIFT * scale));
    let pre_matrix = shifted.as_ref().unwrap_or(k);
    let amg = match p.network {
        Some((net, dofs)) => Some(Amg::new(
            net,
            dofs,
            pre_matrix,
            pre_matrix as &dyn Operator,
            ctl,
        )?),
        None => None,
    };
    let jacobi = Jacobi(pre_matrix.diagonal().iter().map(|d| 1.0 / d).collect());
    let pre: Box<dyn Preconditioner + '_> = match &amg {
        Some(m) => Box::new(m.on(pre_matrix)),
        None => Box::new(jacobi),
    };
    ctl.stage("setup", 1.0);

    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let x0 = Mat::from_fn(n, nx, |_, _| rng.random::<f64>() - 0.5);
    let mut x = svqb(&x0, mass)?;
    let mut kx = apply_cols(k, &x);
    let (mut lambda, c) = rayleigh_ritz(&x, &kx, nx)?;
    x = &x * &c;
    kx = &kx * &c;
    let nx = x.ncols();
    let mut p_dir: Option<Mat<f64>> = None;
    let mut iterations = 0;
    let mut res = vec![f64::INFINITY; nx];
    loop {
        // residuals and their scales
        let lambda_ref = lambda
            .get(p.rigid)
            .copied()
            .unwrap_or(lambda[nx - 1])
            .abs()
            .max(f64::MIN_POSITIVE);
        let mut r = Mat::<f64>::zeros(n, nx);
        for j in 0..nx {
            let (xc, kc) = (x.col_as_slice(j), kx.col_as_slice(j));
            let rc = r.col_as_slice_mut(j);
            for i in 0..n {
                rc[i] = kc[i] - lambda[j] * mass[i] * xc[i];
            }
            let mx: Vec<f64> = (0..n).map(|i| mass[i] * xc[i]).collect();
            let s = norm(kc).max(lambda_ref * norm(&mx));
            res[j] = norm(r.col_as_slice(j)) / s;
        }
        let converged = (0..wanted).filter(|&j| res[j] <= tol).count();
        ctl.progress(Progress {
            stage: "eigen",
            fraction: converged as f64 / wanted as f64,
            iteration: Some(iterations),
            residual: res[..wanted]
                .iter()
                .copied()
                .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b)))),
            detail: &[],
        });
        if converged == wanted {
            break;
        }
        if iterations >= max_iterations {
            return Err(Error::failed(
                "eigen",
                format!(
                    "LOBPCG did not converge in {max_iterations} iterations: {converged} of {wanted} pairs within {tol:e}, the largest residual {:e}",
                    res[..wanted].iter().copied().fold(0.0, f64::max)
                ),
            ));
        }
        ctl.check()?;
        iterations += 1;
        // soft locking: converged wanted columns get no new direction
        let active: Vec<usize> = (0..nx).filter(|&j| j >= wanted || res[j] > tol).collect();
        let mut w = Mat::<f64>::zeros(n, active.len());
        for (c, &j) in active.iter().enumerate() {
            pre.apply(r.col_as_slice(j), w.col_as_slice_mut(c));
        }
        let extra = active.len() + p_dir.as_ref().map_or(0, |_| active.len());
        let mut s = Mat::<f64>::zeros(n, nx + extra);
        for j in 0..nx {
            s.col_as_slice_mut(j).copy_from_slice(x.col_as_slice(j));
        }
        for c in 0..active.len() {
            s.col_as_slice_mut(nx + c)
                .copy_from_slice(w.col_as_slice(c));
        }
        if let Some(pd) = &p_dir {
            for (c, &j) in active.iter().enumerate() {
                s.col_as_slice_mut(nx + active.len() + c)
                    .copy_from_slice(pd.col_as_slice(j));
            }
        }
        let s = svqb(&s, mass)?;
        let ks = apply_cols(k, &s);
        let (l, c) = rayleigh_ritz(&s, &ks, nx)?;
        let x_new = &s * &c;
        // P: the step's part outside the old block
        let mx_old = scale_rows(&x, mass);
        let overlap: Mat<f64> = mx_old.transpose() * &x_new;
        let pd = &x_new - &x * &overlap;
        p_dir = Some(pd);
        x = x_new;
        kx = &ks * &c;
        lambda = l;
    }
    let vectors = (0..wanted).map(|j| x.col_as_slice(j).to_vec()).collect();
    Ok(Eigenpairs {
        values: lambda[..wanted].to_vec(),
        vectors,
        report: EigenReport {
            method: Cow::Borrowed("lobpcg"),
            unknowns: n,
            iterations,
            block_size: Some(nx),
            tolerance: tol,
            preconditioner: Some(Cow::Borrowed(if amg.is_some() {
                "multigrid"
            } else {
                "jacobi"
            })),
            seconds: 0.0,
        },
    })
}
