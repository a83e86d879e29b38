//! What the breaking reports: each break, each step, the whole run.

use std::borrow::Cow;

use super::*;

/// One broken spring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Break {
    pub spring: u32,
    pub i: u32,
    pub j: u32,
    /// Step (1-based) in which it broke.
    pub step: usize,
    /// Load at the break in steps: step - 1 + lambda.
    pub load: f64,
    /// Its strain when it broke (= threshold at an event, above it in an
    /// avalanche).
    pub strain: f64,
    pub threshold: f64,
    /// Broke in an avalanche (over its threshold after another break, at the
    /// same load) rather than at a load event.
    pub avalanche: bool,
}

impl Break {
    /// The drying time of the break in [0, 1], the load split into `steps`.
    pub fn time(&self, steps: usize) -> f64 {
        self.load / steps as f64
    }
}

/// What the breaking solver did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct FractureReport {
    /// `exact` (every break re-solves the whole network) or `fast` (a break
    /// relaxes its neighbourhood; the whole network when the residual says so).
    pub path: Cow<'static, str>,
    /// The preconditioner's method (`direct`, `cg`, `multigrid`); every solve
    /// is CG on the exact stiffness.
    pub method: Cow<'static, str>,
    pub unknowns: usize,
    pub nonzeros: usize,
    pub factor_nonzeros: Option<usize>,
    pub levels: Option<usize>,
    /// Equilibria computed (a load event or an avalanche round each).
    pub relaxations: usize,
    /// CG solves (the state after each round of breaks, and the step's
    /// response before each event search).
    pub solves: usize,
    pub iterations: usize,
    pub max_iterations_per_solve: usize,
    /// Preconditioner builds (the first included).
    pub refreshes: usize,
    pub assemble_seconds: f64,
    pub setup_seconds: f64,
    pub solve_seconds: f64,
    /// Largest final ||b - K x|| / ||b|| over the solves.
    pub max_relative_residual: f64,
    /// Pieces cut loose from every anchor, their nodes pinned where they were
    /// and their springs detached (not counted as broken).
    pub islands: usize,
    pub dropped_nodes: usize,
    /// Of the dropped nodes, those that could carry no load (at most `dim`
    /// intact springs in independent directions), their springs detached.
    pub loose_nodes: usize,
    pub detached_springs: usize,
    /// The fast path: neighbourhoods relaxed after breaks, and solves of the
    /// whole network (each step's start and end, and when the residual grew).
    pub local_relaxations: usize,
    pub global_corrections: usize,
}

/// Per step: what the step did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    pub step: usize,
    /// Springs broken so far.
    pub broken: usize,
    pub relaxations: usize,
    pub iterations: usize,
    pub solver_seconds: f64,
}
