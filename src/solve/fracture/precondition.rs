//! The solves of a breaking network: warm CG on the exact stiffness,
//! preconditioned by an earlier factorisation (Woodbury-corrected) or
//! hierarchy, rebuilt by the ski-rental rule counted in operations.

use super::*;

/// The preconditioner with pinned dofs held (their corrections zeroed): the
/// projection of an SPD operator, SPD on the free subspace.
struct Masked<'a> {
    inner: &'a dyn Preconditioner,
    pinned: &'a [bool],
    any: bool,
}

impl Preconditioner for Masked<'_> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.inner.apply(r, z);
        if self.any {
            z.iter_mut()
                .zip(self.pinned)
                .filter(|(_, &p)| p)
                .for_each(|(v, _)| *v = 0.0);
        }
    }
}

impl Fracture<'_> {
    /// Rebuild the preconditioner from the current stiffness (plus the shift).
    pub(super) fn refresh(&mut self, ctl: &Control) -> Result<()> {
        let t = Instant::now();
        let mut reg = self.stiffness.matrix.clone();
        for (r, &p) in self.diag_pos.iter().enumerate() {
            reg.val[p] += SHIFT * self.diag0[r];
        }
        match &mut self.prepared {
            Some(Prepared::Direct(d)) => d.factor(&reg, &self.dofs)?,
            _ => {
                self.prepared = Some(prepare(self.net, &self.dofs, &reg, &self.options, ctl)?);
            }
        }
        let prepared = self.prepared.as_ref().expect("just prepared");
        self.reg = match prepared {
            Prepared::Multigrid(_) => reg,
            _ => Csr::default(),
        };
        self.report.setup_seconds += t.elapsed().as_secs_f64();
        self.report.refreshes += 1;
        self.report.method = prepared.name().into();
        let n = self.dofs.len().max(1) as f64;
        self.refresh_cost = match prepared {
            Prepared::Direct(d) => {
                self.report.factor_nonzeros = Some(d.factor_nnz());
                (d.factor_nnz() as f64 / (4.0 * n)).max(4.0) as usize
            }
            Prepared::Multigrid(m) => {
                self.report.levels = Some(m.levels());
                // a hierarchy costs a few tens of V-cycles (two SpGEMMs per level)
                30
            }
            Prepared::Cg(_) => 2,
        };
        self.fresh_iterations = None;
        self.excess_iterations = 0;
        self.lowrank.clear();
        self.lowrank_flops = 0.0;
        self.stale = false;
        self.factor_flops = self
            .report
            .factor_nonzeros
            .map_or(0.0, |f| (f as f64) * (f as f64) / n);
        Ok(())
    }

    /// CG on the current stiffness from `x0`, refreshing the preconditioner
    /// by the ski-rental rule or when a solve fails to converge.
    pub(super) fn solve(&mut self, b: &[f64], x0: Vec<f64>, ctl: &Control) -> Result<Vec<f64>> {
        // a stale preconditioner gets a bounded try before it is rebuilt
        let cap = self.options.max_iterations.min(500);
        if self.stale {
            self.refresh(ctl)?;
        }
        for attempt in 0..2 {
            let t = Instant::now();
            let result = {
                let cg;
                let amg;
                let prepared = self.prepared.as_ref().expect("prepared in new");
                let corrected;
                let inner: &dyn Preconditioner = match prepared {
                    Prepared::Direct(d) => {
                        corrected = Corrected {
                            factor: d,
                            lowrank: &self.lowrank,
                        };
                        &corrected
                    }
                    Prepared::Cg(m) => {
                        cg = m;
                        &cg
                    }
                    Prepared::Multigrid(m) => {
                        amg = m.on(&self.reg);
                        &amg
                    }
                };
                let pre = Masked {
                    inner,
                    pinned: &self.pinned,
                    any: self.report.dropped_nodes > 0,
                };
                let max = if attempt == 0 {
                    cap
                } else {
                    self.options.max_iterations
                };
                pcg_from(
                    &self.stiffness.matrix,
                    b,
                    x0.clone(),
                    &pre,
                    self.options.tolerance,
                    max,
                    ctl,
                    "solve",
                )
            };
            let secs = t.elapsed().as_secs_f64();
            self.report.solve_seconds += secs;
            match result {
                Ok((x, o)) => {
                    let r = &mut self.report;
                    r.solves += 1;
                    r.iterations += o.iterations;
                    r.max_iterations_per_solve = r.max_iterations_per_solve.max(o.iterations);
                    r.max_relative_residual = r.max_relative_residual.max(o.relative_residual);
                    match self.fresh_iterations {
                        None => self.fresh_iterations = Some(o.iterations.max(1)),
                        Some(fresh) => {
                            self.excess_iterations += o.iterations.saturating_sub(fresh);
                        }
                    }
                    // the correction's share of every application
                    let m = self.lowrank.len() as f64;
                    self.lowrank_flops +=
                        (o.iterations as f64) * (2.0 * m * self.dofs.len() as f64 + 2.0 * m * m);
                    if self.excess_iterations > self.refresh_cost
                        || (self.factor_flops > 0.0 && self.lowrank_flops > self.factor_flops)
                        || (self.fopts.rebuild_always && self.rebuilt_for != self.breaks.len())
                    {
                        self.rebuilt_for = self.breaks.len();
                        self.refresh(ctl)?;
                    }
                    return Ok(x);
                }
                Err(Error::Canceled) => return Err(Error::Canceled),
                Err(e) if attempt == 1 => return Err(e),
                Err(_) => self.refresh(ctl)?,
            }
        }
        unreachable!("the second attempt returns")
    }
}
