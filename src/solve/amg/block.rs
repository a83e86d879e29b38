//! The V-cycle applied to a block of vectors at once (LOBPCG's residuals,
//! `solve/eigen/lobpcg.rs`): each matrix of the hierarchy is read once for
//! all the block's columns instead of once per column, where a V-cycle's
//! time goes on the fine levels (the products are memory-bound). A block of
//! k vectors of length n is stored row by row: entry (i, c) at i k + c. The
//! smoother, transfers and coarse solve are `Amg::cycle`'s, so each column
//! gets the V-cycle of that column (the same in exact arithmetic; the sums
//! of the f32 levels run in another order).

use rayon::prelude::*;

use super::chebyshev::{CHEBYSHEV_DEGREE, LMIN_RATIO};
use super::grouped::Rows;
use super::Amg;
use crate::solve::csr::Csr;

/// Rows per parallel chunk of the block products.
const ROWS: usize = 1024;

/// Y = A X for blocks of `k` columns, rows in parallel, accumulated in f64.
pub fn mul_block<M: Rows>(a: &M, x: &[f64], k: usize, y: &mut [f64]) {
    y.par_chunks_mut(ROWS * k)
        .enumerate()
        .for_each(|(chunk, ys)| {
            let r0 = chunk * ROWS;
            for (q, yr) in ys.chunks_exact_mut(k).enumerate() {
                let (c, v) = a.row(r0 + q);
                yr.fill(0.0);
                for (&j, &av) in c.iter().zip(v) {
                    let av: f64 = av.into();
                    let j = j as usize * k;
                    for (y, x) in yr.iter_mut().zip(&x[j..j + k]) {
                        *y += av * x;
                    }
                }
            }
        });
}

/// Y = A^T X for blocks of `k` columns: fixed chunks of rows in parallel,
/// each summing into its own range of Y, the chunks added in order (the
/// same bits whatever the thread count).
pub fn mul_transpose_block<M: Rows>(a: &M, x: &[f64], k: usize, y: &mut [f64]) {
    const CHUNK: usize = 16384;
    let n = a.nrows();
    let parts: Vec<(usize, Vec<f64>)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|q| {
            let rows = q * CHUNK..((q + 1) * CHUNK).min(n);
            let (mut lo, mut hi) = (usize::MAX, 0);
            for r in rows.clone() {
                let c = a.row(r).0;
                if let (Some(&f), Some(&l)) = (c.first(), c.last()) {
                    lo = lo.min(f as usize);
                    hi = hi.max(l as usize + 1);
                }
            }
            if lo >= hi {
                return (0, Vec::new());
            }
            let mut acc = vec![0.0; (hi - lo) * k];
            for r in rows {
                let (c, v) = a.row(r);
                let xr = &x[r * k..r * k + k];
                for (&j, &av) in c.iter().zip(v) {
                    let av: f64 = av.into();
                    let j = (j as usize - lo) * k;
                    for (s, x) in acc[j..j + k].iter_mut().zip(xr) {
                        *s += av * x;
                    }
                }
            }
            (lo * k, acc)
        })
        .collect();
    y.iter_mut().for_each(|v| *v = 0.0);
    for (lo, acc) in parts {
        y[lo..lo + acc.len()]
            .iter_mut()
            .zip(&acc)
            .for_each(|(v, a)| *v += a);
    }
}

/// `chebyshev::chebyshev` on a block of `k` columns: Chebyshev smoothing of
/// A X = B on [lmax / LMIN_RATIO, lmax] of D^-1 A from the current X (zero
/// with `zero`: its residual is B).
fn chebyshev_block(
    apply: &dyn Fn(&[f64], &mut [f64]),
    inv_diag: &[f64],
    lmax: f64,
    b: &[f64],
    k: usize,
    x: &mut [f64],
    zero: bool,
) {
    let lmin = lmax / LMIN_RATIO;
    let theta = 0.5 * (lmax + lmin);
    let delta = 0.5 * (lmax - lmin);
    let sigma = theta / delta;
    let mut rho = 1.0 / sigma;
    let mut ax = vec![0.0; b.len()];
    let mut r: Vec<f64> = if zero {
        b.to_vec()
    } else {
        apply(x, &mut ax);
        b.iter().zip(&ax).map(|(p, q)| p - q).collect()
    };
    let mut d = vec![0.0; b.len()];
    d.par_chunks_mut(k)
        .zip(r.par_chunks(k))
        .zip(inv_diag.par_iter())
        .for_each(|((d, r), inv)| {
            for (d, r) in d.iter_mut().zip(r) {
                *d = r * inv / theta;
            }
        });
    for step in 0..CHEBYSHEV_DEGREE {
        x.par_iter_mut()
            .zip(d.par_iter())
            .for_each(|(x, d)| *x += d);
        if step + 1 == CHEBYSHEV_DEGREE {
            break;
        }
        apply(&d, &mut ax);
        r.par_iter_mut()
            .zip(ax.par_iter())
            .for_each(|(r, a)| *r -= a);
        let rho_new = 1.0 / (2.0 * sigma - rho);
        let c1 = rho_new * rho;
        let c2 = 2.0 * rho_new / delta;
        d.par_chunks_mut(k)
            .zip(r.par_chunks(k))
            .zip(inv_diag.par_iter())
            .for_each(|((d, r), inv)| {
                for (d, r) in d.iter_mut().zip(r) {
                    *d = c1 * *d + c2 * r * inv;
                }
            });
        rho = rho_new;
    }
}

impl Amg {
    /// The V-cycle of `k` right-hand sides `b` at once (row by row, see the
    /// module's doc) into `x`; `fine` the finest matrix, as in [`Amg::on`].
    pub fn cycle_block(&self, fine: &Csr, b: &[f64], k: usize, x: &mut [f64]) {
        self.cycle_block_at(fine, 0, b, k, x);
    }

    fn cycle_block_at(&self, fine: &Csr, l: usize, b: &[f64], k: usize, x: &mut [f64]) {
        if l == self.levels.len() {
            let n = b.len() / k;
            let rhs = nalgebra::DMatrix::from_fn(n, k, |i, c| b[i * k + c]);
            let v = self.coarse_factor.solve(&rhs);
            for i in 0..n {
                for c in 0..k {
                    x[i * k + c] = v[(i, c)];
                }
            }
            return;
        }
        let lev = &self.levels[l];
        let apply = |u: &[f64], v: &mut [f64]| {
            if l == 0 {
                mul_block(fine, u, k, v)
            } else {
                mul_block(&lev.a, u, k, v)
            }
        };
        x.iter_mut().for_each(|v| *v = 0.0);
        chebyshev_block(&apply, &lev.inv_diag, lev.lmax, b, k, x, true);
        let mut ax = vec![0.0; b.len()];
        apply(x, &mut ax);
        let r: Vec<f64> = b.iter().zip(&ax).map(|(p, q)| p - q).collect();
        drop(ax);
        let mut bc = vec![0.0; lev.p.ncols * k];
        mul_transpose_block(&lev.p, &r, k, &mut bc);
        drop(r);
        let mut xc = vec![0.0; bc.len()];
        self.cycle_block_at(fine, l + 1, &bc, k, &mut xc);
        let mut corr = vec![0.0; b.len()];
        mul_block(&lev.p, &xc, k, &mut corr);
        x.par_iter_mut()
            .zip(corr.par_iter())
            .for_each(|(v, c)| *v += c);
        chebyshev_block(&apply, &lev.inv_diag, lev.lmax, b, k, x, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::network::cubic::{self, CubicParams};
    use crate::solve::bc::BoundaryConditions;
    use crate::solve::cg::Preconditioner;

    #[test]
    fn the_block_v_cycle_is_the_v_cycle_of_each_column() {
        // 24 x 12 x 12 nodes (node-centred: the first layer at x = 0.125),
        // the x-min layer clamped
        let shape = crate::geometry::Shape::Box {
            size: [6.0, 3.0, 3.0],
        };
        let p = CubicParams {
            spacing: 0.25,
            s14: false,
            corner: false,
            density: 1.0,
        };
        let net = cubic::build(&shape, &p, &Control::silent()).unwrap();
        let mut bc = BoundaryConditions::new(&net);
        for v in 0..net.nodes() {
            if net.pos[v][0] < 0.2 {
                bc.fix(v as u32);
            }
        }
        let (dofs, k) = crate::solve::assemble_linear(&net, &bc).unwrap();
        let a = &k.matrix;
        let amg = Amg::new(&net, &dofs, a, a, &Control::silent()).unwrap();
        assert!(amg.levels() >= 2);
        let n = a.nrows;
        let cols = 3;
        let b: Vec<f64> = (0..n * cols)
            .map(|i| ((i * 7919) % 1013) as f64 / 1013.0 - 0.5)
            .collect();
        let mut x = vec![0.0; n * cols];
        amg.cycle_block(a, &b, cols, &mut x);
        let one = amg.on(a);
        for c in 0..cols {
            let bc: Vec<f64> = (0..n).map(|i| b[i * cols + c]).collect();
            let mut z = vec![0.0; n];
            one.apply(&bc, &mut z);
            let scale = z.iter().map(|v| v.abs()).fold(0.0, f64::max);
            for i in 0..n {
                assert!(
                    (z[i] - x[i * cols + c]).abs() <= 1e-5 * scale,
                    "column {c}, row {i}: {} vs {}",
                    x[i * cols + c],
                    z[i]
                );
            }
        }
    }
}
