//! Static equilibrium of a spring network under boundary conditions.
//!
//! `bc.rs` boundary conditions and node sets; `assemble.rs` the stiffness of the
//! free dofs straight into CSR (`csr.rs`; `angle.rs` the angular springs'
//! terms), or applied without a matrix (`matrix_free.rs`, networks of springs
//! alone), both an `operator.rs` to the solvers; the linear solvers
//! `direct.rs` (faer Cholesky, `ordering.rs` nested dissection), `cg.rs`
//! (block-Jacobi PCG) and `amg/` (smoothed-aggregation multigrid as the PCG
//! preconditioner: its hierarchy, storage and smoother); `nonlinear.rs` Newton
//! with line search and load stepping; `fracture/` quasi-static breaking of
//! springs (with its own helpers: islands cut off, low-rank corrections of a
//! factor); `checks.rs` refuses singular systems up front.

pub mod amg;
pub mod angle;
pub mod assemble;
pub mod bc;
pub mod cg;
pub mod checks;
pub mod csr;
pub mod direct;
pub mod dynamics;
pub mod eigen;
pub mod fracture;
pub mod matrix_free;
pub mod nonlinear;
pub mod operator;
pub mod ordering;

use std::borrow::Cow;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::error::{Error, Result};
use crate::network::Network;
use assemble::{linear_forces, DofMap, Stiffness};
use bc::BoundaryConditions;
use csr::norm;
use matrix_free::SpringOperator;
use operator::Operator;

/// Which linear solver to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Direct up to `DIRECT_LIMIT` unknowns, multigrid above.
    #[default]
    Auto,
    Direct,
    Cg,
    Multigrid,
}

/// Unknowns up to which `auto` picks the direct solver (3D fill grows as n^(4/3)).
pub const DIRECT_LIMIT: usize = 150_000;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields, default)]
#[schema(default)]
pub struct SolverOptions {
    /// `auto` | `direct` | `cg` | `multigrid`.
    pub method: Method,
    /// Relative residual ||b - A x|| / ||b|| to reach (iterative solvers).
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 1.0)]
    pub tolerance: f64,
    /// Iteration cap of the iterative solvers (at most the server's
    /// `--max-iterations`).
    #[schema(minimum = 1)]
    pub max_iterations: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            method: Method::Auto,
            tolerance: 1e-10,
            max_iterations: 20_000,
        }
    }
}

/// What a solve did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// The method that ran (`direct`, `cg`, `multigrid`).
    pub method: Cow<'static, str>,
    /// Free unknowns.
    pub unknowns: usize,
    /// Nonzeros of the stiffness matrix.
    pub nonzeros: usize,
    /// Iterations (0 for direct, whose few steps of iterative refinement
    /// toward `tolerance` are not counted).
    pub iterations: usize,
    /// Final ||b - A x|| / ||b||, computed afresh.
    pub relative_residual: f64,
    /// Assembly seconds.
    pub assemble_seconds: f64,
    /// Factorisation or hierarchy set-up seconds.
    pub setup_seconds: f64,
    /// Solve seconds.
    pub solve_seconds: f64,
    /// Multigrid levels or Cholesky factor entries, when relevant.
    pub levels: Option<usize>,
    pub factor_nonzeros: Option<usize>,
    /// The factorisation or hierarchy was prepared for an earlier load case and
    /// reused (its set-up time is not spent again).
    pub reused: bool,
    /// Condition number of the preconditioned stiffness (M^-1 K) estimated
    /// from the Lanczos coefficients of PCG (`cg` and `multigrid`; a lower
    /// bound, from at most the first `cg::LANCZOS_CAP` iterations); None for
    /// `direct`, which has no iteration to read it from, and for a solve that
    /// needed no iteration.
    pub condition_estimate: Option<f64>,
    /// Set when `auto` had to change method, with the reason (a singular
    /// stiffness: mechanisms the load does not excite).
    pub note: Option<String>,
}

/// A prepared linear solver for one matrix; solves any number of load cases.
pub enum Prepared {
    Direct(Box<direct::Direct>),
    Cg(cg::BlockJacobi),
    Multigrid(Box<amg::Amg>),
}

impl Prepared {
    /// The preconditioner of an iterative solver for matrix `a` (the matrix it
    /// was prepared for or one close to it, such as a tangent); None for direct.
    pub fn preconditioner<'a>(
        &'a self,
        a: &'a dyn Operator,
    ) -> Option<Box<dyn cg::Preconditioner + 'a>> {
        match self {
            Prepared::Direct(_) => None,
            Prepared::Cg(m) => Some(Box::new(m)),
            Prepared::Multigrid(m) => Some(Box::new(m.on(a))),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Prepared::Direct(_) => "direct",
            Prepared::Cg(_) => "cg",
            Prepared::Multigrid(_) => "multigrid",
        }
    }
}

/// The free-dof stiffness a linear system applies.
pub enum Fine {
    /// Assembled: the direct and CG solvers, networks with angular springs.
    Assembled(Stiffness),
    /// Matrix-free (`matrix_free.rs`): multigrid on networks of springs
    /// only, which then hold no fine matrix; the hierarchy's set-up reads
    /// the f32 rows a node at a time, computed as it asks.
    MatrixFree(SpringOperator),
}

/// The linear system of a network under boundary conditions, with its solver.
pub struct LinearSystem {
    pub dofs: DofMap,
    pub fine: Fine,
    pub prepared: Prepared,
    pub options: SolverOptions,
    pub assemble_seconds: f64,
    pub setup_seconds: f64,
    /// Why `auto` fell back to another method, if it did.
    pub note: Option<String>,
    solves: std::sync::atomic::AtomicUsize,
}

impl LinearSystem {
    /// Load cases solved so far.
    pub fn solves(&self) -> usize {
        self.solves.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The free-dof stiffness as an operator.
    pub fn operator(&self) -> &dyn Operator {
        match &self.fine {
            Fine::Assembled(k) => &k.matrix,
            Fine::MatrixFree(op) => op,
        }
    }

    /// The assembled linear stiffness (a copy, or assembled now when the
    /// system is matrix-free): what a nonlinear solve refills as its tangent.
    pub fn assembled(&self, net: &Network) -> Stiffness {
        match &self.fine {
            Fine::Assembled(k) => k.clone(),
            Fine::MatrixFree(_) => linear_stiffness(net, &self.dofs),
        }
    }

    /// Entries of the free-dof stiffness (stored or not).
    pub fn nonzeros(&self) -> usize {
        match &self.fine {
            Fine::Assembled(k) => k.matrix.nnz(),
            Fine::MatrixFree(op) => op.nnz(),
        }
    }

    /// Check, assemble and prepare the solver (factorise / build the hierarchy).
    /// Multigrid on a network of springs alone runs matrix-free.
    pub fn new(
        net: &Network,
        bc: &BoundaryConditions,
        options: &SolverOptions,
        ctl: &Control,
    ) -> Result<Self> {
        checks::check_solvable(net, bc)?;
        let t = Instant::now();
        let dofs = free_dofs(bc)?;
        let fine = match resolve(options.method, dofs.len()) {
            Method::Multigrid => SpringOperator::new(net, &dofs).map(Fine::MatrixFree),
            _ => None,
        }
        .unwrap_or_else(|| Fine::Assembled(linear_stiffness(net, &dofs)));
        let assemble_seconds = t.elapsed().as_secs_f64();
        ctl.stage("assemble", 1.0);
        ctl.check()?;
        let t = Instant::now();
        let prepared = match &fine {
            Fine::Assembled(k) => prepare(net, &dofs, &k.matrix, options, ctl),
            Fine::MatrixFree(op) => {
                ctl.stage("setup", 0.0);
                // the hierarchy reads the f32 rows a node at a time
                let m = amg::Amg::new(net, &dofs, op, op, ctl);
                ctl.stage("setup", 1.0);
                m.map(|m| Prepared::Multigrid(Box::new(m)))
            }
        };
        let (fine, prepared, note) = match prepared {
            Ok(p) => (fine, p, None),
            // A zero pivot or a singular coarse operator: the network has
            // mechanisms (s14 lattices have three). CG still converges to the
            // minimum-norm equilibrium when the load does not excite them, and
            // fails with its own breakdown error when it does.
            Err(Error::Failed { stage, message })
                if options.method == Method::Auto && (stage == "factor" || stage == "setup") =>
            {
                let k = match fine {
                    Fine::Assembled(k) => k,
                    Fine::MatrixFree(op) => {
                        drop(op);
                        linear_stiffness(net, &dofs)
                    }
                };
                let pre = cg::BlockJacobi::new(&k.matrix, &dofs)?;
                (
                    Fine::Assembled(k),
                    Prepared::Cg(pre),
                    Some(fallback_note(&message)),
                )
            }
            Err(e) => return Err(e),
        };
        Ok(LinearSystem {
            dofs,
            fine,
            prepared,
            options: *options,
            assemble_seconds,
            setup_seconds: t.elapsed().as_secs_f64(),
            note,
            solves: std::sync::atomic::AtomicUsize::new(0),
        })
    }

    /// Right-hand side of the free dofs: f - K u_prescribed.
    pub fn rhs(&self, net: &Network, bc: &BoundaryConditions) -> Vec<f64> {
        let up = self.dofs.full(&vec![0.0; self.dofs.len()], &bc.value);
        let mut ku = vec![0.0; up.len()];
        linear_forces(net, &up, &mut ku);
        self.dofs
            .dof
            .iter()
            .map(|&d| bc.force[d as usize] - ku[d as usize])
            .collect()
    }

    /// Solve one load case; returns the full displacement vector (prescribed
    /// values included) and the report.
    pub fn solve(
        &self,
        net: &Network,
        bc: &BoundaryConditions,
        ctl: &Control,
    ) -> Result<(Vec<f64>, SolveReport)> {
        let b = self.rhs(net, bc);
        let reused = self
            .solves
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            > 0;
        let t = Instant::now();
        let (x, iterations, condition_estimate) =
            solve_prepared(&self.prepared, self.operator(), &b, &self.options, ctl)?;
        let solve_seconds = t.elapsed().as_secs_f64();
        let relative_residual = relative_residual(self.operator(), &x, &b);
        if !relative_residual.is_finite() || x.iter().any(|v| !v.is_finite()) {
            return Err(Error::failed("solve", "the solution is not finite"));
        }
        let u = self.dofs.full(&x, &bc.value);
        let report = SolveReport {
            method: self.prepared.name().into(),
            unknowns: self.dofs.len(),
            nonzeros: self.nonzeros(),
            iterations,
            relative_residual,
            assemble_seconds: self.assemble_seconds,
            setup_seconds: self.setup_seconds,
            solve_seconds,
            levels: match &self.prepared {
                Prepared::Multigrid(m) => Some(m.levels()),
                _ => None,
            },
            factor_nonzeros: match &self.prepared {
                Prepared::Direct(d) => Some(d.factor_nnz()),
                _ => None,
            },
            reused,
            condition_estimate,
            note: self.note.clone(),
        };
        Ok((u, report))
    }
}

/// The free dofs of `bc` and the linear stiffness of the unstressed network
/// on them (an error when nothing is free).
pub fn assemble_linear(net: &Network, bc: &BoundaryConditions) -> Result<(DofMap, Stiffness)> {
    let dofs = free_dofs(bc)?;
    let stiffness = linear_stiffness(net, &dofs);
    Ok((dofs, stiffness))
}

/// The linear stiffness of the unstressed network on the free dofs, assembled.
fn linear_stiffness(net: &Network, dofs: &DofMap) -> Stiffness {
    let mut stiffness = Stiffness::pattern(net, dofs);
    stiffness.fill(net, dofs, None, false);
    stiffness
}

/// The free dofs of `bc` (an error when nothing is free).
fn free_dofs(bc: &BoundaryConditions) -> Result<DofMap> {
    let dofs = DofMap::new(bc);
    if dofs.is_empty() {
        return Err(Error::failed(
            "solve",
            "every degree of freedom is prescribed",
        ));
    }
    Ok(dofs)
}

fn fallback_note(message: &str) -> String {
    format!(
        "{message}; switched to block-Jacobi CG, which converges to the minimum-norm equilibrium when the load does not excite the mechanism"
    )
}

/// The method `requested` runs for `unknowns` free dofs.
pub fn resolve(requested: Method, unknowns: usize) -> Method {
    match requested {
        Method::Auto if unknowns <= DIRECT_LIMIT => Method::Direct,
        Method::Auto => Method::Multigrid,
        m => m,
    }
}

pub fn relative_residual(a: &dyn Operator, x: &[f64], b: &[f64]) -> f64 {
    let mut ax = vec![0.0; b.len()];
    a.apply(x, &mut ax);
    let r: Vec<f64> = b.iter().zip(&ax).map(|(p, q)| p - q).collect();
    let bn = norm(b);
    if bn == 0.0 {
        norm(&r)
    } else {
        norm(&r) / bn
    }
}

/// Iterative refinement of a direct solution: x += A^-1 (b - A x) with the
/// same factor while the relative residual is above `tol` and still halves, at
/// most `REFINEMENTS` times. An ill-conditioned stiffness (a slender bar in
/// bending: condition ~1e10) leaves the plain Cholesky solution at a relative
/// residual of 1e-8 to 1e-7; one or two steps bring it to round-off. Returns
/// the steps taken.
pub fn refine(
    a: &dyn Operator,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    mut solve: impl FnMut(&mut [f64]),
) -> usize {
    let bn = norm(b);
    if bn == 0.0 {
        return 0;
    }
    let mut ax = vec![0.0; b.len()];
    let residual = |x: &[f64], ax: &mut [f64]| -> Vec<f64> {
        a.apply(x, ax);
        b.iter().zip(ax.iter()).map(|(p, q)| p - q).collect()
    };
    let mut r = residual(x, &mut ax);
    let mut res = norm(&r) / bn;
    let mut steps = 0;
    while res > tol && steps < REFINEMENTS && res.is_finite() {
        solve(&mut r);
        let trial: Vec<f64> = x.iter().zip(&r).map(|(xi, di)| xi + di).collect();
        let r_new = residual(&trial, &mut ax);
        let res_new = norm(&r_new) / bn;
        if res_new.is_nan() || res_new >= 0.5 * res {
            break;
        }
        x.copy_from_slice(&trial);
        r = r_new;
        res = res_new;
        steps += 1;
    }
    steps
}

/// Most refinement steps of a direct solve.
pub const REFINEMENTS: usize = 4;

/// Set up the chosen solver for matrix `a`.
pub fn prepare(
    net: &Network,
    dofs: &DofMap,
    a: &csr::Csr,
    options: &SolverOptions,
    ctl: &Control,
) -> Result<Prepared> {
    let method = resolve(options.method, a.nrows);
    ctl.stage("setup", 0.0);
    let p = match method {
        Method::Direct => {
            let mut d = direct::Direct::analyse(net, dofs, a)?;
            ctl.check()?;
            d.factor(a, dofs)?;
            Prepared::Direct(Box::new(d))
        }
        Method::Cg => Prepared::Cg(cg::BlockJacobi::new(a, dofs)?),
        Method::Multigrid => Prepared::Multigrid(Box::new(amg::Amg::new(net, dofs, a, a, ctl)?)),
        Method::Auto => unreachable!(),
    };
    ctl.stage("setup", 1.0);
    Ok(p)
}

/// Solve with a prepared solver: (x, iterations, condition estimate of the
/// iterative solvers).
pub fn solve_prepared(
    p: &Prepared,
    a: &dyn Operator,
    b: &[f64],
    options: &SolverOptions,
    ctl: &Control,
) -> Result<(Vec<f64>, usize, Option<f64>)> {
    match p {
        Prepared::Direct(d) => {
            let mut x = b.to_vec();
            d.solve_in_place(&mut x);
            refine(a, b, &mut x, options.tolerance, |r| d.solve_in_place(r));
            Ok((x, 0, None))
        }
        iterative => {
            let pre = iterative
                .preconditioner(a)
                .expect("iterative solvers precondition");
            let (x, o) = cg::pcg(
                a,
                b,
                pre.as_ref(),
                options.tolerance,
                options.max_iterations,
                ctl,
                "solve",
            )?;
            Ok((x, o.iterations, o.condition_estimate))
        }
    }
}

#[cfg(test)]
mod tests;
