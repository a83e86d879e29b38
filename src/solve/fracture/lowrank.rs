//! A Cholesky factorisation of M0 corrected for springs removed since: the
//! Woodbury identity applies (M0 - U C U^T)^-1 with U the removed springs'
//! vectors b = B^T n (six entries each) and C their constants:
//!
//!   (M0 - U C U^T)^-1 r = z + W S^-1 U^T z,  z = M0^-1 r,  W = M0^-1 U,
//!   S = C^-1 - U^T W (symmetric positive definite while M0 - U C U^T is).
//!
//! Each removal costs one solve with the factor (its column of W) and a new
//! row of the Cholesky factor of S; each application one solve, m sparse dot
//! products, two triangular solves of size m and an n x m product. Written
//! here because the update is specific to this use: faer's sparse Cholesky has
//! no rank-one downdate of a supernodal factor.

use crate::solve::cg::Preconditioner;
use crate::solve::direct::Direct;

/// The correction of one factorisation: empty after each rebuild.
#[derive(Default)]
pub struct LowRank {
    /// Per removed spring: its vector's nonzeros (free index, value).
    cols: Vec<Vec<(u32, f64)>>,
    /// M0^-1 b per removed spring.
    w: Vec<Vec<f64>>,
    /// Rows of the lower Cholesky factor of S (row j has j + 1 entries).
    l: Vec<Vec<f64>>,
}

impl LowRank {
    pub fn len(&self) -> usize {
        self.cols.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cols.is_empty()
    }

    pub fn clear(&mut self) {
        self.cols.clear();
        self.w.clear();
        self.l.clear();
    }

    /// Record the removal of k b b^T. False when S would lose positive
    /// definiteness to round-off (the caller rebuilds the factorisation).
    pub fn add(&mut self, factor: &Direct, n: usize, b: Vec<(u32, f64)>, k: f64) -> bool {
        let mut w = vec![0.0; n];
        for &(i, v) in &b {
            w[i as usize] = v;
        }
        factor.solve_in_place(&mut w);
        let m = self.cols.len();
        let bw = |bj: &[(u32, f64)], w: &[f64]| -> f64 {
            bj.iter().map(|&(i, v)| v * w[i as usize]).sum()
        };
        // new row of S: S_mj = -b_m . w_j (= -b_j . w_m), S_mm = 1/k - b_m . w_m
        let mut row = Vec::with_capacity(m + 1);
        for j in 0..m {
            let mut s = -bw(&self.cols[j], &w);
            for i in 0..j {
                s -= row[i] * self.l[j][i];
            }
            row.push(s / self.l[j][j]);
        }
        let diag = 1.0 / k - bw(&b, &w) - row.iter().map(|x| x * x).sum::<f64>();
        // S is the Schur complement of the SPD system; a pivot this small
        // relative to 1/k means round-off has taken over
        if diag.is_nan() || diag <= 1e-12 / k {
            return false;
        }
        row.push(diag.sqrt());
        self.cols.push(b);
        self.w.push(w);
        self.l.push(row);
        true
    }

    /// z = (M0 - U C U^T)^-1 r.
    pub fn apply(&self, factor: &Direct, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
        factor.solve_in_place(z);
        let m = self.cols.len();
        if m == 0 {
            return;
        }
        // y = S^-1 U^T z by forward and back substitution with L
        let mut y: Vec<f64> = self
            .cols
            .iter()
            .map(|b| b.iter().map(|&(i, v)| v * z[i as usize]).sum())
            .collect();
        for j in 0..m {
            let s: f64 = (0..j).map(|i| self.l[j][i] * y[i]).sum();
            y[j] = (y[j] - s) / self.l[j][j];
        }
        for j in (0..m).rev() {
            let s: f64 = (j + 1..m).map(|i| self.l[i][j] * y[i]).sum();
            y[j] = (y[j] - s) / self.l[j][j];
        }
        for (w, &yj) in self.w.iter().zip(&y) {
            for (zi, wi) in z.iter_mut().zip(w) {
                *zi += yj * wi;
            }
        }
    }
}

/// A factorisation with its low-rank correction, as a preconditioner.
pub struct Corrected<'a> {
    pub factor: &'a Direct,
    pub lowrank: &'a LowRank,
}

impl Preconditioner for Corrected<'_> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.lowrank.apply(self.factor, r, z);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::geometry::Shape;
    use crate::network::cubic::{build, CubicParams};
    use crate::solve::assemble::{DofMap, Stiffness, NONE};
    use crate::solve::bc::BoundaryConditions;

    #[test]
    fn the_correction_matches_a_fresh_factorisation() {
        let net = build(
            &Shape::Box {
                size: [4.0, 2.0, 2.0],
            },
            &CubicParams {
                spacing: 1.0,
                s14: false,
                corner: true,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        let mut bc = BoundaryConditions::new(&net);
        for v in 0..net.nodes() {
            if net.pos[v][0] < 0.5 {
                bc.fix(v as u32);
            }
        }
        let dofs = DofMap::new(&bc);
        let mut k = Stiffness::pattern(&net, &dofs);
        k.fill(&net, &dofs, None, false);
        let shifted = |k: &Stiffness| {
            let mut a = k.matrix.clone();
            for p in k.diagonal_positions() {
                a.val[p] *= 1.0 + 1e-8;
            }
            a
        };
        let factor = |a: &crate::solve::csr::Csr| {
            let mut d = Direct::analyse(&net, &dofs, a).unwrap();
            d.factor(a, &dofs).unwrap();
            d
        };
        let a0 = shifted(&k);
        let d0 = factor(&a0);
        // remove three springs through the correction
        let mut lr = LowRank::default();
        let n = dofs.len();
        for s in [5usize, 17, 40] {
            let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
            let r = crate::geometry::sub(&net.pos[j], &net.pos[i]);
            let l = crate::geometry::norm(&r);
            let mut b = Vec::new();
            for (node, sign) in [(i, -1.0), (j, 1.0)] {
                for c in 0..3 {
                    let f = dofs.free[3 * node + c];
                    if f != NONE {
                        b.push((f, sign * r[c] / l));
                    }
                }
            }
            assert!(lr.add(&d0, n, b, net.springs.k[s]));
            k.add_spring(&net, &dofs, s, -1.0);
        }
        // the same shift of K0's diagonal on the cracked stiffness
        let mut a1 = k.matrix.clone();
        for p in k.diagonal_positions() {
            a1.val[p] += a0.val[p] - a0.val[p] / (1.0 + 1e-8);
        }
        let d1 = factor(&a1);
        let r: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
        let mut z_lr = vec![0.0; n];
        lr.apply(&d0, &r, &mut z_lr);
        let mut z = r.clone();
        d1.solve_in_place(&mut z);
        let diff = z
            .iter()
            .zip(&z_lr)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let scale = z.iter().map(|a| a.abs()).fold(0.0, f64::max);
        assert!(diff < 1e-9 * scale, "{diff} against {scale}");
    }
}
