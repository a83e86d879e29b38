//! What a break does to the network: the spring leaves the stiffness (in
//! place), nodes left loose are dropped, and pieces cut loose from every
//! anchor are detached and pinned.

use super::*;

impl Fracture<'_> {
    pub(super) fn break_spring(
        &mut self,
        s: usize,
        step: usize,
        load: f64,
        strain: f64,
        avalanche: bool,
    ) {
        let net = self.net;
        let (i, j) = (net.springs.i[s], net.springs.j[s]);
        self.remove(s);
        self.breaks.push(Break {
            spring: s as u32,
            i,
            j,
            step,
            load,
            strain,
            threshold: self.thresholds[s],
            avalanche,
        });
        if self.breaks.len() >= self.fopts.max_breaks {
            self.stopped = Some(format!(
                "max_breaks: stopped after {} broken springs",
                self.breaks.len()
            ));
        }
        self.settle(vec![i, j], vec![(i, j)]);
    }

    /// Take a spring out of the stiffness.
    pub(super) fn remove(&mut self, s: usize) {
        let net = self.net;
        self.intact[s] = false;
        self.degree[net.springs.i[s] as usize] -= 1;
        self.degree[net.springs.j[s] as usize] -= 1;
        self.stiffness.add_spring(net, &self.dofs, s, -1.0);
        if self.fopts.fast {
            // the fast path corrects no factorisation: it relaxes locally
            self.removed.push(s as u32);
            return;
        }
        // (the rebuild-always baseline refactorises instead)
        if let (Some(Prepared::Direct(d)), false, false) =
            (&self.prepared, self.stale, self.fopts.rebuild_always)
        {
            let dim = net.dim;
            let mut b = Vec::with_capacity(2 * dim);
            for (node, sign) in [
                (net.springs.i[s] as usize, -1.0),
                (net.springs.j[s] as usize, 1.0),
            ] {
                for c in 0..dim {
                    let f = self.dofs.free[dim * node + c];
                    if f != NONE {
                        b.push((f, sign * self.dir[s][c]));
                    }
                }
            }
            if b.is_empty() {
                return;
            }
            let n = self.dofs.len();
            let m = self.lowrank.len() as f64;
            self.lowrank_flops += 4.0 * d.factor_nnz() as f64 + m * m + 12.0 * m;
            // keep W within 256 MB and below a few hundred columns
            let too_big = self.lowrank.len() >= 400 || (self.lowrank.len() + 1) * n * 8 > 256 << 20;
            if too_big || !self.lowrank.add(d, n, b, net.springs.k[s]) {
                self.stale = true;
            }
        }
    }

    /// Does node v carry no load whatever its neighbours do? True when it has
    /// no anchor, no force and its intact springs' directions are linearly
    /// independent (at most `dim` of them, not collinear or coplanar): it then
    /// moves to leave every one of them unstrained, so it joins nothing. A
    /// straight lattice chain (collinear springs) does carry load and stays.
    pub(super) fn carries_no_load(&self, v: usize) -> bool {
        let d = self.net.dim;
        if self.dropped[v] || self.anchored[v] || self.loaded[v] || self.degree[v] as usize > d {
            return false;
        }
        let dirs: Vec<[f64; 3]> = self
            .islands
            .springs_of(v)
            .iter()
            .filter(|&&(_, s)| self.intact[s as usize])
            .map(|&(_, s)| self.dir[s as usize])
            .collect();
        let m = dirs.len();
        let g = nalgebra::DMatrix::from_fn(m, m, |a, b| {
            (0..3).map(|c| dirs[a][c] * dirs[b][c]).sum::<f64>()
        });
        m == 0 || g.determinant() > 1e-8
    }

    /// After springs were removed: drop the nodes among `check` that carry no
    /// load (`carries_no_load`), detaching their springs and cascading to
    /// their neighbours; then drop the pieces that the removals between the
    /// node pairs `cuts` left without an anchor.
    pub(super) fn settle(&mut self, mut check: Vec<u32>, mut cuts: Vec<(u32, u32)>) {
        while let Some(v) = check.pop() {
            let vi = v as usize;
            if !self.carries_no_load(vi) {
                continue;
            }
            let mut former = Vec::new();
            for (w, s) in self.islands.springs_of(vi).to_vec() {
                if self.intact[s as usize] {
                    self.remove(s as usize);
                    self.detached[s as usize] = true;
                    self.report.detached_springs += 1;
                    former.push(w);
                    check.push(w);
                }
            }
            for pair in former.windows(2) {
                cuts.push((pair[0], pair[1]));
            }
            self.pin(vi);
            self.report.loose_nodes += 1;
        }
        for (a, b) in cuts {
            if self.dropped[a as usize] || self.dropped[b as usize] {
                continue;
            }
            let intact = &self.intact;
            let anchored = &self.anchored;
            if let Some(piece) = self.islands.cut_off(a, b, &|s| intact[s], &|v| anchored[v]) {
                self.drop_piece(&piece);
            }
        }
    }

    pub(super) fn pin(&mut self, v: usize) {
        let d = self.net.dim;
        self.dropped[v] = true;
        self.report.dropped_nodes += 1;
        for c in 0..d {
            let f = self.dofs.free[d * v + c];
            if f != NONE {
                self.pinned[f as usize] = true;
            }
        }
    }

    /// Detach the springs of a piece that lost its anchors and pin its nodes.
    pub(super) fn drop_piece(&mut self, piece: &[u32]) {
        self.report.islands += 1;
        for &v in piece {
            let v = v as usize;
            self.pin(v);
            for (_, s) in self.islands.springs_of(v).to_vec() {
                let s = s as usize;
                if self.intact[s] {
                    self.remove(s);
                    self.detached[s] = true;
                    self.report.detached_springs += 1;
                }
            }
        }
    }
}
