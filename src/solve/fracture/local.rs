//! The fast path of a breaking network: a break relaxes its neighbourhood,
//! and the whole network is re-solved at each step's start and end (and
//! when a neighbourhood will not settle).
//!
//! The state x and the step's response y are kept with their residuals
//! r = b - K x, exactly: removing a spring of tension T adds T b_s to r (b_s
//! is +n at one end and -n at the other), advancing the load by dl adds
//! dl r_y to r_x, and a correction d subtracts K d. After a break:
//! - the nodes within `HOPS` springs of it are relaxed (CG on their rows,
//!   every other dof held), which leaves a residual on the ring around them
//!   (the reactions of the held nodes);
//! - every dof whose residual is over a limit is then relaxed on its own,
//!   until none is (Southwell's relaxation: the residual spreads and shrinks).
//!   The limit is `RELAX` times the largest spring tension of x (or of y,
//!   if larger) at the last whole solve (`RELAX_Y` times y's for y, which
//!   only times the events: an error in it reaches x through r_x and is
//!   relaxed there);
//! - when that takes more than `SWEEP` relaxations per node of the patch, the
//!   whole network is re-solved instead (warm CG with the run's
//!   preconditioner, to the solver tolerance).
//!
//! x and y relax in parallel, each in a fixed order. Springs break one at a
//! time (`batch` is the exact path's).
//!
//! Each spring's next event is a key in a tree of minima: the load at which
//! it reaches its threshold, lambda + (threshold - e) / e_y, or, when it is
//! over its threshold already, lambda - e / threshold (the most overstrained
//! first, as on the exact path). A relaxation changes the keys of the springs
//! at the nodes it moved only. The outcome depends on nothing but the
//! network, the loads and the thresholds: not on threads or timing.
//!
//! The limits were chosen against the exact path (docs/benchmarks.md): at
//! 1e-2 the crack length differed by up to 6% from seed to seed, at 5e-3
//! by 2%.

use super::*;

/// Graph hops around a broken spring's nodes that its patch reaches.
const HOPS: usize = 2;
/// The residual a dof of x may keep, relative to the largest spring tension.
const RELAX: f64 = 5e-3;
/// The same for y.
const RELAX_Y: f64 = 1.5e-2;
/// Single-dof relaxations a break may cost per node of its patch before the
/// whole network is re-solved instead.
const SWEEP: usize = 200;
/// Relative residual the patches are solved to.
const PATCH_TOL: f64 = 1e-6;

/// The least key over the springs and its spring (ties: the lower index),
/// as a segment tree.
struct MinTree {
    size: usize,
    key: Vec<f64>,
    arg: Vec<u32>,
    /// Scratch of `set_many`: all false between calls.
    dirty: Vec<bool>,
}

impl MinTree {
    fn new(n: usize) -> Self {
        let size = n.next_power_of_two().max(1);
        MinTree {
            size,
            key: vec![f64::INFINITY; 2 * size],
            arg: vec![0; 2 * size],
            dirty: vec![false; 2 * size],
        }
    }

    /// Set every key at once.
    fn fill(&mut self, keys: &[f64]) {
        let n = self.size;
        self.key[n..n + keys.len()].copy_from_slice(keys);
        for (i, a) in self.arg[n..].iter_mut().enumerate() {
            *a = i as u32;
        }
        for p in (1..n).rev() {
            self.pull(p);
        }
    }

    fn pull(&mut self, p: usize) {
        let (l, r) = (2 * p, 2 * p + 1);
        let k = if self.key[r] < self.key[l] { r } else { l };
        self.key[p] = self.key[k];
        self.arg[p] = self.arg[k];
    }

    /// Set the keys of many springs, renewing each inner node above them
    /// once (nearby springs share most of their ancestors).
    fn set_many(&mut self, keys: &[(u32, f64)]) {
        let mut level: Vec<usize> = Vec::with_capacity(keys.len());
        for &(s, k) in keys {
            let p = self.size + s as usize;
            self.key[p] = k;
            level.push(p);
        }
        while level.first().is_some_and(|&p| p > 1) {
            let mut up = Vec::with_capacity(level.len() / 2 + 1);
            for &p in &level {
                if !self.dirty[p / 2] {
                    self.dirty[p / 2] = true;
                    up.push(p / 2);
                }
            }
            for &p in &up {
                self.pull(p);
                self.dirty[p] = false;
            }
            level = up;
        }
    }

    fn min(&self) -> (f64, usize) {
        (self.key[1], self.arg[1] as usize)
    }
}

/// A residual being kept: its entries, its limit, and the dofs that passed
/// the limit since they were last relaxed.
#[derive(Default)]
struct Track {
    r: Vec<f64>,
    limit: f64,
    hot: Vec<u32>,
}

impl Track {
    /// Add `v` to entry `i`.
    #[inline]
    fn bump(&mut self, i: usize, v: f64) {
        let old = self.r[i];
        let new = old + v;
        self.r[i] = new;
        if new.abs() > self.limit && old.abs() <= self.limit {
            self.hot.push(i as u32);
        }
    }
}

/// The fast path's state beside the breaking network's.
pub(super) struct Local {
    /// The step's response (free dofs).
    y: Vec<f64>,
    /// The residuals of x and of y.
    track: [Track; 2],
    keys: MinTree,
    /// Per node and per spring: the stamp of the last pass that listed it;
    /// per free dof, the stamp of the last patch that held it and its place
    /// there.
    node_mark: Vec<u32>,
    spring_mark: Vec<u32>,
    dof_mark: Vec<u32>,
    place: Vec<u32>,
    stamp: u32,
}

impl Local {
    pub(super) fn new(nodes: usize, springs: usize, nfree: usize) -> Self {
        Local {
            y: vec![0.0; nfree],
            track: [0, 1].map(|_| Track {
                r: vec![0.0; nfree],
                ..Default::default()
            }),
            keys: MinTree::new(springs),
            node_mark: vec![0; nodes],
            spring_mark: vec![0; springs],
            dof_mark: vec![0; nfree],
            place: vec![0; nfree],
            stamp: 0,
        }
    }

    /// A new stamp for the marks.
    fn next_stamp(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.node_mark.iter_mut().for_each(|m| *m = 0);
            self.spring_mark.iter_mut().for_each(|m| *m = 0);
            self.dof_mark.iter_mut().for_each(|m| *m = 0);
            self.stamp = 1;
        }
        self.stamp
    }
}

/// What the relaxation of one vector reads.
struct Rows<'a> {
    k: &'a Csr,
    diag_pos: &'a [usize],
    diag0: &'a [f64],
    pinned: &'a [bool],
}

/// A patch's rows restricted to its own columns, with their inverse
/// diagonal.
struct PatchMatrix {
    dofs: Vec<usize>,
    ptr: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
    dinv: Vec<f64>,
}

impl PatchMatrix {
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        for (r, yr) in y.iter_mut().enumerate() {
            *yr = (self.ptr[r]..self.ptr[r + 1])
                .map(|p| self.val[p] * x[self.col[p] as usize])
                .sum();
        }
    }
}

/// Relax one vector `x` with its residual: the patch solved, then the dofs
/// over the limit one by one. The dofs relaxed one by one join `moved`;
/// false when that took more than `cap`.
fn relax(
    rows: &Rows,
    patch: &PatchMatrix,
    x: &mut [f64],
    t: &mut Track,
    cap: usize,
    moved: &mut Vec<u32>,
) -> bool {
    let b: Vec<f64> = patch.dofs.iter().map(|&f| t.r[f]).collect();
    let delta = patch_cg(patch, &b);
    for (&f, &dv) in patch.dofs.iter().zip(&delta) {
        if dv != 0.0 {
            x[f] += dv;
            let (cols, vals) = rows.k.row(f);
            for (&q, &a) in cols.iter().zip(vals) {
                t.bump(q as usize, -a * dv);
            }
        }
    }
    let mut done = 0;
    while let Some(i) = t.hot.pop() {
        let i = i as usize;
        let ri = t.r[i];
        if ri.abs() <= t.limit || rows.pinned[i] {
            continue;
        }
        let kii = rows.k.val[rows.diag_pos[i]];
        if kii <= 1e-9 * rows.diag0[i] {
            // a direction no intact spring holds: nothing to relax
            continue;
        }
        done += 1;
        if done > cap {
            t.hot.clear();
            return false;
        }
        let dv = ri / kii;
        x[i] += dv;
        let (cols, vals) = rows.k.row(i);
        for (&q, &a) in cols.iter().zip(vals) {
            t.bump(q as usize, -a * dv);
        }
        moved.push(i as u32);
    }
    true
}

impl Fracture<'_> {
    /// One step on the fast path (see the module's text); the same report as
    /// [`Fracture::step`].
    pub(super) fn step_fast(
        &mut self,
        step: usize,
        increment: &Load,
        ctl: &Control,
    ) -> Result<StepReport> {
        let start = self.report.clone();
        self.note_forces(increment)?;
        let mut local = self.local.take().unwrap_or_else(|| {
            Local::new(self.net.nodes(), self.net.springs.len(), self.dofs.len())
        });
        let mut lambda = 0.0;
        self.global(&mut local, increment, lambda, ctl)?;
        while self.stopped.is_none() {
            ctl.check()?;
            let (key, s) = local.keys.min();
            let avalanche = key <= lambda;
            if !avalanche {
                if key > 1.0 {
                    self.advance_fast(&mut local, 1.0 - lambda, increment);
                    break;
                }
                self.advance_fast(&mut local, key - lambda, increment);
                lambda = key;
            }
            let strain = self.strain_one(s, &self.x_now, &self.current);
            self.break_spring(s, step, step as f64 - 1.0 + lambda, strain, avalanche);
            self.relax_local(&mut local, increment, lambda, ctl)?;
            if !avalanche {
                self.progress(step, lambda, ctl);
            }
        }
        // the state the step ends in, to the solver's tolerance
        let b = self.rhs(&self.current);
        let x0 = std::mem::take(&mut self.x_now);
        self.x_now = self.solve(&b, x0, ctl)?;
        self.report.global_corrections += 1;
        self.local = Some(local);
        Ok(self.step_report(step, &start))
    }

    /// Solve the state and the step's response on the whole network, warm;
    /// renew their residuals, limits and every spring's key.
    fn global(
        &mut self,
        local: &mut Local,
        increment: &Load,
        lambda: f64,
        ctl: &Control,
    ) -> Result<()> {
        let bx = self.rhs(&self.current);
        let x0 = std::mem::take(&mut self.x_now);
        self.x_now = self.solve(&bx, x0, ctl)?;
        let by = self.rhs(increment);
        let mut y0 = std::mem::take(&mut local.y);
        for (y, &p) in y0.iter_mut().zip(&self.pinned) {
            if p {
                *y = 0.0;
            }
        }
        local.y = self.solve(&by, y0, ctl)?;
        self.report.global_corrections += 1;
        self.report.relaxations += 1;
        // springs removed before (the setup's loose nodes and pieces) are in
        // the residuals just computed
        self.removed.clear();
        let sp = &self.net.springs;
        let tension = [(&self.x_now, &self.current), (&local.y, increment)].map(|(x, load)| {
            (0..sp.len())
                .filter(|&s| self.intact[s])
                .map(|s| (sp.k[s] * self.len0[s] * self.strain_one(s, x, load)).abs())
                .fold(0.0, f64::max)
        });
        // x's scale is at least a step's worth of tension (x is zero before
        // the first step)
        let limits = [RELAX * tension[0].max(tension[1]), RELAX_Y * tension[1]];
        for (k, b) in [(0, &bx), (1, &by)] {
            let x = if k == 0 { &self.x_now } else { &local.y };
            let t = &mut local.track[k];
            t.limit = limits[k];
            t.hot.clear();
            self.stiffness.matrix.mul_vec(x, &mut t.r);
            for ((ri, &bi), &p) in t.r.iter_mut().zip(b).zip(&self.pinned) {
                *ri = if p { 0.0 } else { bi - *ri };
            }
        }
        let keys: Vec<f64> = (0..sp.len())
            .map(|s| self.key(s, &local.y, increment, lambda))
            .collect();
        local.keys.fill(&keys);
        Ok(())
    }

    /// Move the load and the state by `dl` along the step (exact between
    /// breaks: the residual moves with the response's).
    fn advance_fast(&mut self, local: &mut Local, dl: f64, increment: &Load) {
        self.current.add_scaled(dl, increment);
        for (x, y) in self.x_now.iter_mut().zip(&local.y) {
            *x += dl * y;
        }
        let [tx, ty] = &mut local.track;
        for (i, (r, ry)) in tx.r.iter_mut().zip(&ty.r).enumerate() {
            let old = *r;
            *r += dl * ry;
            if r.abs() > tx.limit && old.abs() <= tx.limit {
                tx.hot.push(i as u32);
            }
        }
    }

    /// A spring's next event as a key (see the module's text).
    fn key(&self, s: usize, y: &[f64], increment: &Load, lambda: f64) -> f64 {
        if !self.intact[s] {
            return f64::INFINITY;
        }
        let thr = self.thresholds[s];
        let e = self.strain_one(s, &self.x_now, &self.current);
        if e > thr {
            return lambda - e / thr;
        }
        let ey = self.strain_one(s, y, increment);
        if ey > 0.0 {
            lambda + (thr - e) / ey
        } else {
            f64::INFINITY
        }
    }

    /// The strain of spring s for free dofs `x` under `load`.
    fn strain_one(&self, s: usize, x: &[f64], load: &Load) -> f64 {
        let d = self.net.dim;
        let sp = &self.net.springs;
        let (i, j) = (sp.i[s] as usize, sp.j[s] as usize);
        let u = |v: usize, c: usize| {
            let f = self.dofs.free[d * v + c];
            if f == NONE {
                load.value[d * v + c]
            } else {
                x[f as usize]
            }
        };
        let n = &self.dir[s];
        let stretch: f64 = (0..d).map(|c| n[c] * (u(j, c) - u(i, c))).sum();
        (stretch + load.shortening[s]) / self.len0[s]
    }

    /// After a break: the removed springs' tensions into the residuals, the
    /// neighbourhood relaxed, the moved springs' keys renewed.
    fn relax_local(
        &mut self,
        local: &mut Local,
        increment: &Load,
        lambda: f64,
        ctl: &Control,
    ) -> Result<()> {
        let removed = std::mem::take(&mut self.removed);
        let d = self.net.dim;
        let sp = &self.net.springs;
        let mut seeds = Vec::new();
        let mut gone = Vec::with_capacity(removed.len());
        for &s in &removed {
            let s = s as usize;
            gone.push((s as u32, f64::INFINITY));
            let tension = [
                self.strain_one(s, &self.x_now, &self.current),
                self.strain_one(s, &local.y, increment),
            ]
            .map(|e| sp.k[s] * self.len0[s] * e);
            for (t, tension) in local.track.iter_mut().zip(tension) {
                for (v, sign) in [(sp.i[s] as usize, -1.0), (sp.j[s] as usize, 1.0)] {
                    for c in 0..d {
                        let f = self.dofs.free[d * v + c];
                        if f != NONE {
                            t.bump(f as usize, sign * tension * self.dir[s][c]);
                        }
                    }
                }
            }
            seeds.extend([sp.i[s], sp.j[s]]);
        }
        local.keys.set_many(&gone);
        // the dofs of nodes pinned by this break hold no residual and no response
        for &v in &seeds {
            if self.dropped[v as usize] {
                for c in 0..d {
                    let f = self.dofs.free[d * v as usize + c];
                    if f != NONE {
                        let f = f as usize;
                        for t in &mut local.track {
                            let old = t.r[f];
                            t.bump(f, -old);
                        }
                        local.y[f] = 0.0;
                    }
                }
            }
        }
        let nodes = self.patch(local, &seeds);
        let patch = self.patch_matrix(local, &nodes);
        self.report.relaxations += 1;
        self.report.local_relaxations += 1;
        let cap = SWEEP * (nodes.len() + 64);
        let rows = Rows {
            k: &self.stiffness.matrix,
            diag_pos: &self.diag_pos,
            diag0: &self.diag0,
            pinned: &self.pinned,
        };
        let [tx, ty] = &mut local.track;
        let (x, y) = (&mut self.x_now, &mut local.y);
        let (mut mx, mut my) = (Vec::new(), Vec::new());
        let (okx, oky) = rayon::join(
            || relax(&rows, &patch, x, tx, cap, &mut mx),
            || relax(&rows, &patch, y, ty, cap, &mut my),
        );
        if !(okx && oky) {
            return self.global(local, increment, lambda, ctl);
        }
        // the keys of the springs at the nodes the relaxation moved
        let stamp = local.next_stamp();
        let mut keys = Vec::new();
        let relaxed = mx
            .iter()
            .chain(&my)
            .map(|&f| self.dofs.dof[f as usize] / d as u32);
        for v in nodes.iter().copied().chain(relaxed) {
            if local.node_mark[v as usize] == stamp {
                continue;
            }
            local.node_mark[v as usize] = stamp;
            for &(_, s) in self.islands.springs_of(v as usize) {
                if self.intact[s as usize] && local.spring_mark[s as usize] != stamp {
                    local.spring_mark[s as usize] = stamp;
                    keys.push((s, self.key(s as usize, &local.y, increment, lambda)));
                }
            }
        }
        local.keys.set_many(&keys);
        Ok(())
    }

    /// The nodes within `HOPS` springs (intact or not) of `seeds`, dropped
    /// nodes left out, in the order found.
    fn patch(&self, local: &mut Local, seeds: &[u32]) -> Vec<u32> {
        let stamp = local.next_stamp();
        let mut nodes = Vec::new();
        for &v in seeds {
            if !self.dropped[v as usize] && local.node_mark[v as usize] != stamp {
                local.node_mark[v as usize] = stamp;
                nodes.push(v);
            }
        }
        let mut start = 0;
        for _ in 0..HOPS {
            let end = nodes.len();
            for k in start..end {
                for &(w, _) in self.islands.springs_of(nodes[k] as usize) {
                    if !self.dropped[w as usize] && local.node_mark[w as usize] != stamp {
                        local.node_mark[w as usize] = stamp;
                        nodes.push(w);
                    }
                }
            }
            start = end;
        }
        nodes
    }

    /// The rows of the free, unpinned dofs of `nodes`, restricted to them.
    fn patch_matrix(&self, local: &mut Local, nodes: &[u32]) -> PatchMatrix {
        let d = self.net.dim;
        let stamp = local.stamp;
        let mut dofs: Vec<usize> = Vec::with_capacity(d * nodes.len());
        for &v in nodes {
            for c in 0..d {
                let f = self.dofs.free[d * v as usize + c];
                if f != NONE && !self.pinned[f as usize] {
                    local.dof_mark[f as usize] = stamp;
                    local.place[f as usize] = dofs.len() as u32;
                    dofs.push(f as usize);
                }
            }
        }
        let k = &self.stiffness.matrix;
        let mut m = PatchMatrix {
            ptr: Vec::with_capacity(dofs.len() + 1),
            col: Vec::new(),
            val: Vec::new(),
            dinv: Vec::with_capacity(dofs.len()),
            dofs: Vec::new(),
        };
        m.ptr.push(0);
        for &f in &dofs {
            let (cols, vals) = k.row(f);
            let mut dg = 0.0;
            for (&q, &a) in cols.iter().zip(vals) {
                if local.dof_mark[q as usize] == stamp {
                    m.col.push(local.place[q as usize]);
                    m.val.push(a);
                    if q as usize == f {
                        dg = a;
                    }
                }
            }
            m.ptr.push(m.col.len());
            // a direction no intact spring holds stays where it is
            m.dinv.push(if dg > 1e-9 * self.diag0[f] {
                1.0 / dg
            } else {
                0.0
            });
        }
        m.dofs = dofs;
        m
    }
}

/// Jacobi-preconditioned CG from zero on a patch to `PATCH_TOL`.
fn patch_cg(m: &PatchMatrix, b: &[f64]) -> Vec<f64> {
    use crate::solve::csr::dot;
    let n = b.len();
    let mut x = vec![0.0; n];
    let b2 = dot(b, b);
    if b2 == 0.0 {
        return x;
    }
    let mut r = b.to_vec();
    let mut z: Vec<f64> = r.iter().zip(&m.dinv).map(|(a, d)| a * d).collect();
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut q = vec![0.0; n];
    for _ in 0..4 * n.max(50) {
        m.apply(&p, &mut q);
        let pq = dot(&p, &q);
        if pq <= 0.0 {
            break;
        }
        let alpha = rz / pq;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        if dot(&r, &r) <= PATCH_TOL * PATCH_TOL * b2 {
            break;
        }
        for i in 0..n {
            z[i] = r[i] * m.dinv[i];
        }
        let rz1 = dot(&r, &z);
        let beta = rz1 / rz;
        rz = rz1;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::MinTree;

    #[test]
    fn the_tree_keeps_the_least_key_and_the_lower_index_on_ties() {
        let keys = [5.0, 3.0, 7.0, 3.0, 9.0];
        let mut t = MinTree::new(keys.len());
        t.fill(&keys);
        assert_eq!(t.min(), (3.0, 1));
        t.set_many(&[(1, 8.0)]);
        assert_eq!(t.min(), (3.0, 3));
        t.set_many(&[(3, f64::INFINITY), (4, -1.0), (0, -1.0)]);
        assert_eq!(t.min(), (-1.0, 0));
        t.set_many(&[(0, 2.0), (4, 2.5)]);
        assert_eq!(t.min(), (2.0, 0));
    }
}
