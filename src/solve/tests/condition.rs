//! The Lanczos condition estimate and the reports that carry it.

use super::*;
use crate::solve::csr::Csr;

/// The identity preconditioner.
struct Identity;

impl cg::Preconditioner for Identity {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
    }
}

#[test]
fn the_lanczos_estimate_finds_the_condition_number_of_a_known_spectrum() {
    // diag(1, ..., 100) and a tridiagonal (1D Laplacian) with known ends
    let n = 100;
    let diag = Csr {
        nrows: n,
        ncols: n,
        row_ptr: (0..=n).collect(),
        col: (0..n as u32).collect(),
        val: (1..=n).map(|i| i as f64).collect(),
    };
    let b = vec![1.0; n];
    let (_, o) = cg::pcg(&diag, &b, &Identity, 1e-12, 1000, &Control::silent(), "t").unwrap();
    let k = o.condition_estimate.unwrap();
    assert!((k / 100.0 - 1.0).abs() < 1e-6, "{k}");
    // scaling the matrix by 1e-9 or 1e12 changes nothing (relative throughout)
    for s in [1e-9, 1e12] {
        let scaled = Csr {
            val: diag.val.iter().map(|v| v * s).collect(),
            ..diag.clone()
        };
        let (_, o) = cg::pcg(&scaled, &b, &Identity, 1e-12, 1000, &Control::silent(), "t").unwrap();
        let ks = o.condition_estimate.unwrap();
        assert!((ks / k - 1.0).abs() < 1e-8, "{s}: {ks} vs {k}");
    }
    // 1D Laplacian with Dirichlet ends: eigenvalues 2 - 2 cos(j pi / (n + 1))
    let mut row_ptr = vec![0];
    let (mut col, mut val) = (Vec::new(), Vec::new());
    for r in 0..n {
        for c in r.saturating_sub(1)..(r + 2).min(n) {
            col.push(c as u32);
            val.push(if c == r { 2.0 } else { -1.0 });
        }
        row_ptr.push(col.len());
    }
    let lap = Csr {
        nrows: n,
        ncols: n,
        row_ptr,
        col,
        val,
    };
    let (x, o) = cg::pcg(&lap, &b, &Identity, 1e-12, 1000, &Control::silent(), "t").unwrap();
    assert!(x.iter().all(|v| v.is_finite()));
    let th = |j: f64| 2.0 - 2.0 * (j * std::f64::consts::PI / (n as f64 + 1.0)).cos();
    // b = 1 excites only the symmetric modes: the largest it sees is j = n - 1
    let exact = th(n as f64 - 1.0) / th(1.0);
    let k = o.condition_estimate.unwrap();
    assert!((k / exact - 1.0).abs() < 1e-3, "{k} vs {exact}");
}

#[test]
fn tridiagonal_extremes_match_a_dense_eigen_solve() {
    let d = [4.0, 1.0, 3.0, 2.5, 7.0];
    let e = [0.5, -1.2, 0.3, 2.0];
    let (lo, hi) = cg::tridiagonal_extremes(&d, &e).unwrap();
    let mut m = nalgebra::DMatrix::<f64>::zeros(5, 5);
    for k in 0..5 {
        m[(k, k)] = d[k];
        if k < 4 {
            m[(k, k + 1)] = e[k];
            m[(k + 1, k)] = e[k];
        }
    }
    let ev = m.symmetric_eigenvalues();
    let (elo, ehi) = (ev.min(), ev.max());
    assert!(
        (lo - elo).abs() < 1e-9 * ehi && (hi - ehi).abs() < 1e-9 * ehi,
        "{lo} {hi} vs {elo} {ehi}"
    );
    assert!(cg::tridiagonal_extremes(&[], &[]).is_none());
    assert!(cg::tridiagonal_extremes(&[f64::NAN], &[]).is_none());
}

#[test]
fn iterative_reports_carry_a_condition_estimate_and_direct_none() {
    let net = bar(0.25);
    let bc = cantilever(&net, 0.2);
    let (_, rd) = solve_with(&net, &bc, Method::Direct);
    assert_eq!(rd.condition_estimate, None);
    let (_, rc) = solve_with(&net, &bc, Method::Cg);
    let (_, rm) = solve_with(&net, &bc, Method::Multigrid);
    let (kc, km) = (
        rc.condition_estimate.unwrap(),
        rm.condition_estimate.unwrap(),
    );
    // multigrid preconditions far better than block Jacobi
    assert!(
        kc > 10.0 && km >= 1.0 && km < kc / 10.0,
        "cg {kc}, multigrid {km}"
    );
}
