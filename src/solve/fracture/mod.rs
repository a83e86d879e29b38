//! Quasi-static breaking of springs (the drying scene, a bar pulled apart).
//!
//! The network is linear elastic between breaks, and each step's load (rest
//! length shortenings, prescribed displacements, forces) grows linearly in a
//! load fraction lambda in [0, 1]. So every spring's strain is linear in lambda
//! for a fixed set of intact springs, and the next spring to fail, and the exact
//! load at which it reaches its threshold, follow from two solves: the state
//! now and the response to the rest of the step ("sequentially linear"
//! analysis). That spring breaks at exactly its threshold; the network is
//! relaxed at that load; springs then over their threshold break, the most
//! overstrained first (`batch` at a time), until none is; then the load
//! grows to the next event or the end of the step.
//!
//! Strain is the small-strain measure of the linear solve: (n . (u_j - u_i) +
//! shortening) / L0, with n and L0 the spring's direction and length in the
//! unstressed network. Only tension breaks springs.
//!
//! Re-solving after a break: removing a spring keeps the matrix pattern (its
//! values are subtracted in place). The solves are CG on the exact current
//! stiffness, warm-started from the previous solution. With the direct method
//! the preconditioner is a Cholesky factorisation of an earlier stiffness plus
//! a 1e-8 diagonal shift, corrected by the Woodbury identity for the springs
//! removed since (`lowrank.rs`: one solve with the factor per removal), so it
//! is the exact inverse of the shifted current stiffness and CG takes one or
//! two iterations. With multigrid or block Jacobi the hierarchy of an earlier
//! stiffness preconditions as it is (K_now = K_built - low rank: a few more
//! iterations per break). Either is rebuilt by the ski-rental rule (never more
//! than twice the best possible cost): when the correction's operations, or
//! the extra iterations of a stale preconditioner, add up to the cost of a
//! rebuild. Costs are counted in operations, not seconds, so that results do
//! not depend on the machine's load: a Cholesky factor with F entries of n
//! columns costs about F^2 / n, a solve with it 4 F. The shift also keeps the
//! factorisation positive definite when breaks leave floppy nodes; their loads
//! are self-equilibrated (in the range of K), which CG solves exactly. Loose
//! nodes (at most `dim` springs left, in independent directions: no load in
//! the linear theory) are dropped as breaks make them, and pieces cut loose
//! from every anchor are found after each break (`islands.rs`): their springs
//! are detached (not counted as broken) and their nodes pinned where they are,
//! so no solve ever sees a free rigid piece.
//!
//! The folder is fracture alone: `load.rs` the load that grows with lambda
//! and the seeded thresholds, `cracks.rs` what a break does to the network,
//! `local.rs` the fast path's local relaxation, `precondition.rs` the solves
//! and the rebuild rule of their preconditioner, `lowrank.rs` the Woodbury
//! correction of a factor, `islands.rs` the pieces cut loose, `report.rs`
//! what a run reports; here the stepping.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::geometry::sub;
use crate::network::stats::pieces_of;
use crate::network::Network;
use crate::solve::assemble::{DofMap, Stiffness, NONE};
use crate::solve::bc::BoundaryConditions;
use crate::solve::cg::{pcg_from, Preconditioner};
use crate::solve::csr::Csr;
use crate::solve::fracture::islands::IslandFinder;
use crate::solve::fracture::lowrank::{Corrected, LowRank};
use crate::solve::{assemble_linear, prepare, Prepared, SolverOptions};

/// Relative diagonal shift of the matrix the preconditioner is built from.
const SHIFT: f64 = 1e-8;

mod cracks;
pub mod islands;
mod load;
mod local;
pub mod lowrank;
mod precondition;
mod report;

pub use load::{thresholds, Load};
pub use report::{Break, FractureReport, StepReport};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FractureOptions {
    /// Springs broken at once when several are over their threshold.
    pub batch: usize,
    /// Stop after this many breaks (a bound on run time).
    pub max_breaks: usize,
    /// Rebuild the preconditioner after every break, so that each solve
    /// starts from a fresh factorisation (the baseline the update strategy
    /// is measured against).
    pub rebuild_always: bool,
    /// The load steps the whole load is split into: progress reports the
    /// time of each break as load / steps (in [0, 1]).
    pub steps: usize,
    /// The fast path (`local.rs`): a break relaxes its neighbourhood, the
    /// whole network is re-solved when the residual says so.
    pub fast: bool,
}

/// A network under load, breaking.
pub struct Fracture<'a> {
    net: &'a Network,
    dofs: DofMap,
    stiffness: Stiffness,
    diag_pos: Vec<usize>,
    diag0: Vec<f64>,
    prepared: Option<Prepared>,
    /// The shifted matrix the multigrid hierarchy was built from (its finest
    /// level); empty for the other methods.
    reg: Csr,
    options: SolverOptions,
    fopts: FractureOptions,
    /// Per spring: unit direction and length in the unstressed network.
    dir: Vec<[f64; 3]>,
    len0: Vec<f64>,
    pub thresholds: Vec<f64>,
    /// Per spring: still holds (neither broken nor detached).
    pub intact: Vec<bool>,
    pub detached: Vec<bool>,
    /// Per node: pinned because its piece was cut loose.
    pub dropped: Vec<bool>,
    /// Per free index: pinned.
    pinned: Vec<bool>,
    anchored: Vec<bool>,
    /// Per node: intact springs.
    degree: Vec<u32>,
    /// Per node: an external force acts on it (it is never dropped as loose).
    loaded: Vec<bool>,
    islands: IslandFinder,
    current: Load,
    x_now: Vec<f64>,
    pub breaks: Vec<Break>,
    pub report: FractureReport,
    fresh_iterations: Option<usize>,
    /// Iterations beyond the fresh count since the last rebuild, and what a
    /// rebuild costs in iterations.
    excess_iterations: usize,
    refresh_cost: usize,
    /// Breaks when the preconditioner was last rebuilt (`rebuild_always`).
    rebuilt_for: usize,
    /// With the direct method: the factorisation's correction for the springs
    /// removed since it was built, the operations that correction has cost
    /// (its columns and its share of every application) and what a new
    /// factorisation costs, F^2 / n.
    lowrank: LowRank,
    lowrank_flops: f64,
    factor_flops: f64,
    /// The correction failed (round-off) or grew too large: rebuild first.
    stale: bool,
    /// Why breaking stopped early (`max_breaks`), if it did.
    pub stopped: Option<String>,
    /// The fast path: the springs removed since the last relaxation, and its
    /// own state.
    removed: Vec<u32>,
    local: Option<local::Local>,
}

impl<'a> Fracture<'a> {
    /// Set up on the intact network: `bc` fixes the anchored dofs (its values
    /// and forces are the initial load), `thresholds` the breaking strain of
    /// each spring.
    pub fn new(
        net: &'a Network,
        bc: &BoundaryConditions,
        thresholds: Vec<f64>,
        options: &SolverOptions,
        fopts: FractureOptions,
        ctl: &Control,
    ) -> Result<Self> {
        let d = net.dim;
        let t = Instant::now();
        let (dofs, stiffness) = assemble_linear(net, bc)?;
        let diag_pos = stiffness.diagonal_positions();
        let diag0: Vec<f64> = diag_pos
            .iter()
            .map(|&p| stiffness.matrix.val[p].max(f64::MIN_POSITIVE))
            .collect();
        let (dir, len0): (Vec<[f64; 3]>, Vec<f64>) = (0..net.springs.len())
            .map(|s| {
                let r = sub(
                    &net.pos[net.springs.j[s] as usize],
                    &net.pos[net.springs.i[s] as usize],
                );
                let l = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                ([r[0] / l, r[1] / l, r[2] / l], l)
            })
            .unzip();
        let anchored: Vec<bool> = (0..net.nodes())
            .map(|v| (0..d).any(|c| bc.fixed[d * v + c]))
            .collect();
        let (off, adj) = net.adjacency();
        let degree: Vec<u32> = off.windows(2).map(|w| w[1] - w[0]).collect();
        let assemble_seconds = t.elapsed().as_secs_f64();
        let mut current = Load::zero(net);
        current.value.clone_from(&bc.value);
        current.force.clone_from(&bc.force);
        let nfree = dofs.len();
        let mut f = Fracture {
            net,
            report: FractureReport {
                unknowns: nfree,
                nonzeros: stiffness.matrix.nnz(),
                assemble_seconds,
                ..Default::default()
            },
            dofs,
            stiffness,
            diag_pos,
            diag0,
            prepared: None,
            reg: Csr::default(),
            // the fast path's whole solves are few and start near the
            // answer: a kept hierarchy serves them at a fraction of a
            // factorisation's cost (2.5x less solve time on a 38k-unknown
            // cylinder), so `auto` means multigrid there
            options: match (fopts.fast, options.method) {
                (true, crate::solve::Method::Auto) => SolverOptions {
                    method: crate::solve::Method::Multigrid,
                    ..*options
                },
                _ => *options,
            },
            fopts,
            dir,
            len0,
            thresholds,
            intact: vec![true; net.springs.len()],
            detached: vec![false; net.springs.len()],
            dropped: vec![false; net.nodes()],
            pinned: vec![false; nfree],
            anchored,
            degree,
            loaded: (0..net.nodes())
                .map(|v| (0..d).any(|c| bc.force[d * v + c] != 0.0))
                .collect(),
            islands: IslandFinder::new(off, adj),
            current,
            x_now: vec![0.0; nfree],
            breaks: Vec::new(),
            fresh_iterations: None,
            excess_iterations: 0,
            refresh_cost: 1,
            rebuilt_for: 0,
            lowrank: LowRank::default(),
            lowrank_flops: 0.0,
            factor_flops: 0.0,
            stale: false,
            stopped: None,
            removed: Vec::new(),
            local: None,
        };
        f.report.path = if fopts.fast { "fast" } else { "exact" }.into();
        // pieces that no boundary condition holds are islands from the start
        let anchored = &f.anchored;
        let loose: Vec<Vec<u32>> = pieces_of(net, &|_| true)
            .into_iter()
            .filter(|p| !p.iter().any(|&v| anchored[v as usize]))
            .collect();
        for piece in loose {
            f.drop_piece(&piece);
        }
        f.settle((0..net.nodes() as u32).collect(), Vec::new());
        f.refresh(ctl)?;
        let b = f.rhs(&f.current);
        f.x_now = f.solve(&b, vec![0.0; nfree], ctl)?;
        f.report.relaxations += 1;
        Ok(f)
    }

    /// The current full displacement (prescribed values included).
    pub fn displacement(&self) -> Vec<f64> {
        self.dofs.full(&self.x_now, &self.current.value)
    }

    /// Strain of every spring now (NaN for springs that no longer hold).
    pub fn strains(&self) -> Vec<f64> {
        let u = self.displacement();
        self.strain_of(&u, &self.current.shortening)
    }

    /// Total force the springs exert on a set of nodes (for a grip: minus the
    /// reaction the grip must supply).
    pub fn spring_force_on(&self, nodes: &[u32]) -> [f64; 3] {
        let d = self.net.dim;
        let sp = &self.net.springs;
        let e = self.strains();
        let mut mark = vec![false; self.net.nodes()];
        for &v in nodes {
            mark[v as usize] = true;
        }
        let mut f = [0.0; 3];
        for s in (0..sp.len()).filter(|&s| self.intact[s]) {
            let t = sp.k[s] * e[s] * self.len0[s];
            for (node, sign) in [(sp.i[s] as usize, 1.0), (sp.j[s] as usize, -1.0)] {
                if mark[node] {
                    for c in 0..d {
                        f[c] += sign * t * self.dir[s][c];
                    }
                }
            }
        }
        f
    }

    /// Strains of the response to `increment` alone with the springs intact
    /// now (a linear check before loading; the state is not changed).
    pub fn response_strains(&mut self, increment: &Load, ctl: &Control) -> Result<Vec<f64>> {
        let b = self.rhs(increment);
        let x = self.solve(&b, vec![0.0; self.dofs.len()], ctl)?;
        let u = self.dofs.full(&x, &increment.value);
        Ok(self.strain_of(&u, &increment.shortening))
    }

    /// Apply `increment` over one step, breaking springs as they reach their
    /// thresholds. `step` is the 1-based step number recorded with each break.
    pub fn step(&mut self, step: usize, increment: &Load, ctl: &Control) -> Result<StepReport> {
        if self.fopts.fast {
            return self.step_fast(step, increment, ctl);
        }
        let start = self.report.clone();
        self.note_forces(increment)?;
        let mut lambda = 0.0;
        let b = self.rhs(increment);
        let mut x_inc = self.solve(&b, vec![0.0; self.dofs.len()], ctl)?;
        // the step response is re-solved only when an event search needs it
        // (not between the breaks of an avalanche)
        let mut inc_stale = false;
        while self.stopped.is_none() {
            ctl.check()?;
            let u_now = self.displacement();
            let e_now = self.strain_of(&u_now, &self.current.shortening);
            // avalanche: springs over their threshold at this load
            let mut over: Vec<(f64, usize)> = (0..e_now.len())
                .filter(|&s| self.intact[s] && e_now[s] > self.thresholds[s])
                .map(|s| (e_now[s] / self.thresholds[s], s))
                .collect();
            if !over.is_empty() {
                over.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                over.truncate(self.fopts.batch.max(1));
                for &(_, s) in &over {
                    self.break_spring(s, step, step as f64 - 1.0 + lambda, e_now[s], true);
                }
                self.relax_state(ctl)?;
                inc_stale = true;
                continue;
            }
            // the next event: the first spring to reach its threshold
            if inc_stale {
                // every path below re-marks it stale or leaves the loop
                x_inc = self.relax_increment(increment, x_inc, ctl)?;
            }
            let u_inc = self.dofs.full(&x_inc, &increment.value);
            let e_inc = self.strain_of(&u_inc, &increment.shortening);
            let mut next: Option<(f64, usize)> = None;
            for s in 0..e_inc.len() {
                if !self.intact[s] || e_inc[s] <= 0.0 {
                    continue;
                }
                let dl = (self.thresholds[s] - e_now[s]) / e_inc[s];
                if next.is_none_or(|(best, bs)| dl < best || (dl == best && s < bs)) {
                    next = Some((dl, s));
                }
            }
            match next {
                Some((dl, s)) if lambda + dl <= 1.0 => {
                    let dl = dl.max(0.0);
                    lambda += dl;
                    self.advance(dl, increment, &x_inc);
                    let strain = e_now[s] + dl * e_inc[s];
                    self.break_spring(s, step, step as f64 - 1.0 + lambda, strain, false);
                    self.relax_state(ctl)?;
                    inc_stale = true;
                    self.progress(step, lambda, ctl);
                }
                _ => {
                    self.advance(1.0 - lambda, increment, &x_inc);
                    break;
                }
            }
        }
        Ok(self.step_report(step, &start))
    }

    /// What a step did, against the report at its start.
    fn step_report(&self, step: usize, start: &FractureReport) -> StepReport {
        StepReport {
            step,
            broken: self.breaks.len(),
            relaxations: self.report.relaxations - start.relaxations,
            iterations: self.report.iterations - start.iterations,
            solver_seconds: self.report.solve_seconds - start.solve_seconds,
        }
    }

    /// A load event's progress: the step, the springs broken, the drying time.
    fn progress(&self, step: usize, lambda: f64, ctl: &Control) {
        ctl.progress(Progress {
            stage: "scene:drying",
            fraction: lambda,
            iteration: None,
            residual: None,
            detail: &[
                ("step", step as f64),
                ("broken", self.breaks.len() as f64),
                (
                    "time",
                    (step as f64 - 1.0 + lambda) / self.fopts.steps.max(1) as f64,
                ),
            ],
        });
    }

    /// Nodes the increment pushes are loaded (never dropped as loose); a
    /// force on a node a crack cut loose is an error.
    fn note_forces(&mut self, increment: &Load) -> Result<()> {
        let d = self.net.dim;
        for v in 0..self.net.nodes() {
            if (0..d).any(|c| increment.force[d * v + c] != 0.0) {
                if self.dropped[v] {
                    return Err(Error::failed(
                        "solve",
                        format!("a force acts on node {v}, which a crack has cut loose"),
                    ));
                }
                self.loaded[v] = true;
            }
        }
        Ok(())
    }

    /// Move the load and the state along the increment (exact between breaks).
    fn advance(&mut self, dl: f64, increment: &Load, x_inc: &[f64]) {
        self.current.add_scaled(dl, increment);
        for (x, y) in self.x_now.iter_mut().zip(x_inc) {
            *x += dl * y;
        }
    }

    /// Re-solve the state after breaks.
    fn relax_state(&mut self, ctl: &Control) -> Result<()> {
        let b = self.rhs(&self.current);
        let x0 = std::mem::take(&mut self.x_now);
        self.x_now = self.solve(&b, x0, ctl)?;
        self.report.relaxations += 1;
        Ok(())
    }

    /// Re-solve the step's response after breaks (pinned dofs do not move).
    fn relax_increment(
        &mut self,
        increment: &Load,
        mut x_inc: Vec<f64>,
        ctl: &Control,
    ) -> Result<Vec<f64>> {
        for (x, &p) in x_inc.iter_mut().zip(&self.pinned) {
            if p {
                *x = 0.0;
            }
        }
        let b = self.rhs(increment);
        self.solve(&b, x_inc, ctl)
    }

    fn strain_of(&self, u: &[f64], shortening: &[f64]) -> Vec<f64> {
        let d = self.net.dim;
        let sp = &self.net.springs;
        (0..sp.len())
            .map(|s| {
                if !self.intact[s] {
                    return f64::NAN;
                }
                let (i, j) = (sp.i[s] as usize, sp.j[s] as usize);
                let n = &self.dir[s];
                let stretch: f64 = (0..d).map(|c| n[c] * (u[d * j + c] - u[d * i + c])).sum();
                (stretch + shortening[s]) / self.len0[s]
            })
            .collect()
    }

    /// Free right-hand side of a load: f - sum over intact springs of
    /// k (n . du_prescribed + shortening) B^T n.
    fn rhs(&self, load: &Load) -> Vec<f64> {
        let d = self.net.dim;
        let sp = &self.net.springs;
        let up = self.dofs.full(&vec![0.0; self.dofs.len()], &load.value);
        let mut g = vec![0.0; up.len()];
        for s in (0..sp.len()).filter(|&s| self.intact[s]) {
            let (i, j) = (sp.i[s] as usize, sp.j[s] as usize);
            let n = &self.dir[s];
            let stretch: f64 = (0..d).map(|c| n[c] * (up[d * j + c] - up[d * i + c])).sum();
            let t = sp.k[s] * (stretch + load.shortening[s]);
            for c in 0..d {
                g[d * j + c] += t * n[c];
                g[d * i + c] -= t * n[c];
            }
        }
        self.dofs
            .dof
            .iter()
            .map(|&k| load.force[k as usize] - g[k as usize])
            .collect()
    }
}

#[cfg(test)]
mod tests;
