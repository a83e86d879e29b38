//! The multigrid smoother (`amg/mod.rs`): Chebyshev polynomial smoothing on
//! [lmax/30, lmax] of D^-1 A, and the Lanczos estimate of lmax it needs.

use rayon::prelude::*;

use crate::solve::operator::Operator;

pub(super) const CHEBYSHEV_DEGREE: usize = 3;

/// The smoothed interval's lower end is lmax / LMIN_RATIO.
pub(super) const LMIN_RATIO: f64 = 30.0;

/// The Chebyshev smoother's upper bound over the Lanczos estimate of the
/// largest eigenvalue of D^-1 A (a lower bound: within 1% on a path
/// Laplacian, and above a 60-step power iteration on every level of the
/// lattice blocks measured in docs/benchmarks.md).
pub const LMAX_SAFETY: f64 = 1.1;

/// Chebyshev smoothing of A x = b on [lmax/30, lmax] of D^-1 A, from the current x.
/// With `zero` the current x is zero and its residual is b itself.
pub fn chebyshev(
    a: &dyn Operator,
    inv_diag: &[f64],
    lmax: f64,
    b: &[f64],
    x: &mut [f64],
    zero: bool,
) {
    let n = b.len();
    let lmin = lmax / LMIN_RATIO;
    let theta = 0.5 * (lmax + lmin);
    let delta = 0.5 * (lmax - lmin);
    let sigma = theta / delta;
    let mut rho = 1.0 / sigma;
    let mut ax = vec![0.0; n];
    let mut r: Vec<f64> = if zero {
        b.to_vec()
    } else {
        a.apply(x, &mut ax);
        b.iter().zip(&ax).map(|(p, q)| p - q).collect()
    };
    let mut dvec: Vec<f64> = r
        .iter()
        .zip(inv_diag)
        .map(|(ri, di)| ri * di / theta)
        .collect();
    for k in 0..CHEBYSHEV_DEGREE {
        x.iter_mut().zip(&dvec).for_each(|(xi, di)| *xi += di);
        if k + 1 == CHEBYSHEV_DEGREE {
            break;
        }
        a.apply(&dvec, &mut ax);
        r.iter_mut().zip(&ax).for_each(|(ri, a)| *ri -= a);
        let rho_new = 1.0 / (2.0 * sigma - rho);
        let c1 = rho_new * rho;
        let c2 = 2.0 * rho_new / delta;
        dvec.par_iter_mut()
            .zip(r.par_iter())
            .zip(inv_diag.par_iter())
            .for_each(|((di, ri), inv)| *di = c1 * *di + c2 * ri * inv);
        rho = rho_new;
    }
}

/// Largest eigenvalue of D^-1 A, from 20 Lanczos steps on the symmetric
/// D^-1/2 A D^-1/2 (no reorthogonalisation: the largest Ritz value never
/// exceeds the true one, and approaches it much faster than power iteration,
/// whose estimate from a smooth start stayed 10-25% low on the coarse levels
/// of a 2.5 x 10^6-unknown lattice and let the Chebyshev smoother amplify the
/// top of the spectrum). Deterministic start (a hash of the index).
pub fn spectral_radius(a: &dyn Operator, inv_diag: &[f64]) -> f64 {
    const STEPS: usize = 20;
    let n = a.nrows();
    let sq: Vec<f64> = inv_diag.iter().map(|d| d.sqrt()).collect();
    let mut v: Vec<f64> = (0..n as u64)
        .map(|i| {
            let mut z = i.wrapping_add(0x9e3779b97f4a7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    // fixed-chunk reductions: the same bits whatever the thread count
    use crate::solve::csr::{dot, norm};
    let nv = norm(&v);
    v.iter_mut().for_each(|x| *x /= nv);
    let mut prev = vec![0.0; n];
    let (mut x, mut w) = (vec![0.0; n], vec![0.0; n]);
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    let mut b_prev = 0.0;
    for _ in 0..STEPS.min(n) {
        // w = S v - b_prev prev, S = D^-1/2 A D^-1/2
        x.par_iter_mut()
            .zip(v.par_iter().zip(&sq))
            .for_each(|(x, (v, s))| *x = v * s);
        a.apply(&x, &mut w);
        w.par_iter_mut()
            .zip(sq.par_iter().zip(&prev))
            .for_each(|(w, (s, p))| *w = *w * s - b_prev * p);
        let al = dot(&w, &v);
        w.par_iter_mut().zip(&v).for_each(|(w, v)| *w -= al * v);
        alpha.push(al);
        let b = norm(&w);
        // an invariant subspace found (or a NaN): the Ritz values are exact
        if b.is_nan() || b <= 1e-12 * al.abs() {
            break;
        }
        beta.push(b);
        b_prev = b;
        std::mem::swap(&mut prev, &mut v);
        v.par_iter_mut().zip(&w).for_each(|(v, w)| *v = w / b);
    }
    let k = alpha.len();
    let mut t = nalgebra::DMatrix::<f64>::zeros(k, k);
    for i in 0..k {
        t[(i, i)] = alpha[i];
        if i + 1 < k {
            t[(i, i + 1)] = beta[i];
            t[(i + 1, i)] = beta[i];
        }
    }
    t.symmetric_eigenvalues().max()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::csr::Csr;

    #[test]
    fn the_spectral_radius_estimate_is_tight_from_below() {
        // D^-1 A of the path Laplacian tridiag(-1, 2, -1): the largest
        // eigenvalue is 1 + cos(pi / (n + 1))
        let n = 4000;
        let mut a = Csr {
            nrows: n,
            ncols: n,
            row_ptr: vec![0],
            ..Default::default()
        };
        for i in 0..n {
            for (j, v) in [(i.wrapping_sub(1), -1.0), (i, 2.0), (i + 1, -1.0)] {
                if j < n {
                    a.col.push(j as u32);
                    a.val.push(v);
                }
            }
            a.row_ptr.push(a.col.len());
        }
        let exact = 1.0 + (std::f64::consts::PI / (n + 1) as f64).cos();
        let est = spectral_radius(&a, &vec![0.5; n]);
        assert!(
            est <= exact * (1.0 + 1e-12) && est >= 0.99 * exact,
            "{est} vs {exact}"
        );
        assert!(est * LMAX_SAFETY > exact);
    }
}
