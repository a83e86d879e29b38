//! The lowest eigenpairs of K u = lambda M u (lambda = omega^2), K the
//! stiffness of the free dofs and M the diagonal lumped masses: `dense.rs`
//! for small systems (M^-1/2 K M^-1/2 through faer's self-adjoint
//! eigendecomposition), `lobpcg.rs` above (Knyazev 2001, preconditioned by
//! the multigrid V-cycle of K; `tall.rs` its products of tall blocks).
//! Every pair's residual ||K u - lambda M u|| is
//! recomputed from K and M, whichever method ran.

pub mod dense;
pub mod lobpcg;
mod tall;

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::assemble::DofMap;
use crate::solve::csr::{norm, Csr};

/// Free dofs up to which the dense solver runs (its matrix is n^2 f64,
/// 12 MB at this size, and the eigendecomposition about 9 n^3 operations:
/// a second on 2 cores, where LOBPCG takes a fraction of it).
pub const DENSE_LIMIT: usize = 1200;

/// Which eigen solver to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EigenMethod {
    /// Dense up to [`DENSE_LIMIT`] free dofs, LOBPCG above.
    Auto,
    Dense,
    Lobpcg,
}

/// The problem: the free-dof stiffness, the mass of each free dof, and the
/// network and dofs the multigrid preconditioner is built from (None: a
/// matrix of no network, which LOBPCG preconditions by its diagonal).
pub struct Problem<'a> {
    pub network: Option<(&'a Network, &'a DofMap)>,
    pub stiffness: &'a Csr,
    /// Mass of each free dof (its node's), all positive.
    pub mass: Vec<f64>,
    /// Pairs asked for (the lowest).
    pub count: usize,
    /// Of them, the zero-frequency (rigid-body) ones the supports leave free:
    /// LOBPCG then preconditions K + shift M.
    pub rigid: usize,
}

/// What the eigen solve did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EigenReport {
    /// `dense` or `lobpcg`.
    pub method: Cow<'static, str>,
    /// Free unknowns.
    pub unknowns: usize,
    /// LOBPCG iterations (0 for dense).
    pub iterations: usize,
    /// LOBPCG's block size: the pairs asked for plus guard vectors.
    pub block_size: Option<usize>,
    /// The residual tolerance LOBPCG converged to (a pair whose round-off
    /// floor is higher: to near that floor).
    pub tolerance: f64,
    /// The preconditioner of LOBPCG (`multigrid`).
    pub preconditioner: Option<Cow<'static, str>>,
    pub seconds: f64,
}

/// Eigenpairs in increasing lambda, each vector M-orthonormal (u^T M u = 1),
/// on the free dofs.
pub struct Eigenpairs {
    pub values: Vec<f64>,
    pub vectors: Vec<Vec<f64>>,
    pub report: EigenReport,
}

/// The lowest `problem.count` pairs; LOBPCG converges each pair's residual
/// ||K u - lambda M u|| / ||K u|| to `tolerance`, or to near its round-off
/// floor where that is higher (`lobpcg.rs`).
pub fn lowest(
    problem: &Problem,
    method: EigenMethod,
    tolerance: f64,
    max_iterations: usize,
    ctl: &Control,
) -> Result<Eigenpairs> {
    let n = problem.stiffness.nrows;
    if problem.count == 0 || problem.count > n {
        return Err(Error::failed(
            "eigen",
            format!("{} pairs asked of {n} unknowns", problem.count),
        ));
    }
    if let Some(i) = problem
        .mass
        .iter()
        .position(|&m| !(m > 0.0 && m.is_finite()))
    {
        return Err(Error::failed(
            "eigen",
            format!(
                "free dof {i} has mass {}: every mass must be positive",
                problem.mass[i]
            ),
        ));
    }
    let t = std::time::Instant::now();
    let dense = match method {
        EigenMethod::Dense => true,
        EigenMethod::Lobpcg => false,
        // LOBPCG needs room for its three blocks
        EigenMethod::Auto => n <= DENSE_LIMIT || 3 * lobpcg::block_size(problem) >= n,
    };
    let mut out = if dense {
        dense::lowest(problem, ctl)?
    } else {
        lobpcg::lowest(problem, tolerance, max_iterations, ctl)?
    };
    out.report.seconds = t.elapsed().as_secs_f64();
    Ok(out)
}

/// ||K u - lambda M u|| / ||K u|| of a pair; for a rigid-body pair (K u
/// near zero) the scale is `lambda_ref` ||M u||, `lambda_ref` the first
/// elastic pair's lambda.
pub fn residual(k: &Csr, mass: &[f64], lambda: f64, u: &[f64], lambda_ref: f64) -> f64 {
    let mut ku = vec![0.0; u.len()];
    k.mul_vec(u, &mut ku);
    let r: Vec<f64> = ku
        .iter()
        .zip(mass.iter().zip(u))
        .map(|(a, (m, x))| a - lambda * m * x)
        .collect();
    let mu: Vec<f64> = mass.iter().zip(u).map(|(m, x)| m * x).collect();
    let scale = norm(&ku).max(lambda_ref.abs() * norm(&mu));
    if scale == 0.0 {
        norm(&r)
    } else {
        norm(&r) / scale
    }
}
