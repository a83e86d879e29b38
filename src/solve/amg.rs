//! Smoothed-aggregation algebraic multigrid (Vanek, Mandel, Brezina), used as the
//! preconditioner of conjugate gradients. The near-null space is the rigid-body
//! modes (6 in 3D, 3 in 2D) restricted to the free dofs, so random networks
//! coarsen as well as lattices. Per level: greedy aggregation of the block (node)
//! graph (a cubic lattice's finest level takes its 3 x 3 x 3 node blocks,
//! `lattice_blocks.rs`), a tentative prolongator from a per-aggregate
//! orthonormalisation of the near-null space, one damped-Jacobi smoothing step
//! P = (I - w D^-1 A) P_tent, the Galerkin product A_c = P^T A P, and a
//! Chebyshev smoother bounded by a Lanczos estimate. The finest matrix is read
//! a node's rows at a time (`row_groups.rs`), so a matrix-free one is never
//! stored. The coarsest level
//! is solved by dense Cholesky. Hand-written: no maintained Rust crate offers SA-AMG
//! for systems with a near-null space.

use rayon::prelude::*;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::assemble::DofMap;
use crate::solve::cg::Preconditioner;
use crate::solve::csr::Csr;
use crate::solve::galerkin::{galerkin, Smoothed};
use crate::solve::grouped::{Grouped, Rows};
use crate::solve::lattice_blocks::lattice_aggregates;
use crate::solve::operator::Operator;
use crate::solve::row_groups::RowGroups;

const COARSEST: usize = 800;
const MAX_LEVELS: usize = 12;
const CHEBYSHEV_DEGREE: usize = 3;
const NONE: u32 = u32::MAX;
/// Strength-of-connection threshold on coarse levels.
const STRENGTH: f64 = 0.25;
/// The Chebyshev smoother's upper bound over the Lanczos estimate of the
/// largest eigenvalue of D^-1 A (a lower bound: within 1% on a path
/// Laplacian, and above a 60-step power iteration on every level of the
/// lattice blocks measured in docs/benchmarks.md).
const LMAX_SAFETY: f64 = 1.1;

/// One level of the hierarchy. The prolongator and the coarse operators are
/// stored in f32 with shared row patterns (`Grouped`):
/// mixed precision inside the preconditioner, which stays a fixed operator
/// (symmetric up to one f32 rounding of the coarse entries, whose two
/// triangles are summed in different orders); the outer CG works on the f64
/// fine matrix and recomputes its true residual. Each coarse operator is the Galerkin product of the
/// f32-rounded transfers, so the levels are consistent with each other.
struct Level {
    /// This level's matrix (empty on level 0, whose matrix the caller keeps).
    a: Grouped,
    /// Prolongator to this level from the next coarser one (fine x coarse);
    /// the restriction is its transpose, applied as such.
    p: Grouped,
    inv_diag: Vec<f64>,
    /// Upper bound of the spectrum of D^-1 A.
    lmax: f64,
}

/// What one coarsening step makes.
struct Built {
    p: Grouped,
    inv_diag: Vec<f64>,
    lmax: f64,
    coarse: Grouped,
    b_coarse: Vec<f64>,
    coarse_node: Vec<u32>,
}

/// Coarsen the level matrix `a` (rows grouped by `node`, near-null space `b`
/// with `m` columns); None when no coarsening is possible.
/// `op` applies the same matrix (faster, or in f64): the Lanczos estimate's.
fn level<A: RowGroups>(
    a: &A,
    op: &dyn Operator,
    node: &[u32],
    b: Vec<f64>,
    m: usize,
    theta: f64,
    structured: Option<Vec<u32>>,
) -> Result<Option<Built>> {
    let diag = a.diagonal();
    if diag.iter().any(|&x| x.is_nan() || x <= 0.0) {
        return Err(Error::failed(
            "setup",
            "a free degree of freedom has no stiffness: the network is floppy there",
        ));
    }
    let inv_diag: Vec<f64> = diag.iter().map(|&x| 1.0 / x).collect();
    drop(diag);
    let lmax = spectral_radius(op, &inv_diag) * LMAX_SAFETY;
    let agg = structured.unwrap_or_else(|| aggregate(a, node, theta));
    let naggs = agg.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    let (p_tent, b_coarse, coarse_node) = tentative(&agg, naggs, &b, m);
    drop(b);
    if p_tent.ncols >= a.nrows() {
        return Ok(None);
    }
    let w = 4.0 / (3.0 * lmax);
    let p = smooth_prolongator(a, &inv_diag, w, &p_tent);
    crate::solve::heap::release_free_pages();
    // R = P^T computed an aggregate at a time as the product needs it
    let coarse = galerkin(&Smoothed::new(a, &p_tent, &agg, &inv_diag, w), a, &p);
    drop(p_tent);
    crate::solve::heap::release_free_pages();
    Ok(Some(Built {
        p,
        inv_diag,
        lmax,
        coarse,
        b_coarse,
        coarse_node,
    }))
}

pub struct Amg {
    levels: Vec<Level>,
    coarse_factor: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

impl Amg {
    pub fn levels(&self) -> usize {
        self.levels.len() + 1
    }

    /// Bytes held by the hierarchy (not counting the caller's finest matrix).
    pub fn memory_bytes(&self) -> usize {
        let n = self.coarse_factor.l_dirty().len();
        self.levels
            .iter()
            .map(|l| l.a.memory_bytes() + l.p.memory_bytes() + l.inv_diag.len() * 8)
            .sum::<usize>()
            + n * 8
    }

    /// The hierarchy for the finest matrix `a`, read a node's rows at a
    /// time (an assembled matrix, or the matrix-free stiffness computing its
    /// f32 rows when asked); `fine` applies the same matrix (in f64).
    pub fn new<A: RowGroups>(
        net: &Network,
        dofs: &DofMap,
        a: &A,
        fine: &dyn Operator,
        ctl: &Control,
    ) -> Result<Self> {
        let m = if net.dim == 3 { 6 } else { 3 };
        let (mut b, mut node) = near_null_space(net, dofs);
        let mut levels = Vec::new();
        // the finest matrix is borrowed, not copied: the caller keeps it and
        // passes it back to `on` (level 0 stores an empty matrix)
        let mut coarse: Option<Grouped> = None;
        loop {
            let rows = coarse.as_ref().map_or(a.nrows(), |c| c.nrows);
            if rows <= COARSEST || levels.len() >= MAX_LEVELS {
                break;
            }
            ctl.check()?;
            ctl.stage("setup", levels.len() as f64 / 8.0);
            // every spring is a strong connection on the finest level; coarse operators
            // are denser and keep only their strong couplings
            let built = match &coarse {
                None => {
                    let blocks = lattice_aggregates(net, &node, a);
                    level(a, fine, &node, b, m, 0.0, blocks)?
                }
                Some(c) => level(c, c, &node, b, m, STRENGTH, None)?,
            };
            let Some(built) = built else {
                break; // no coarsening possible
            };
            levels.push(Level {
                a: coarse.take().unwrap_or_default(),
                p: built.p,
                inv_diag: built.inv_diag,
                lmax: built.lmax,
            });
            coarse = Some(built.coarse);
            b = built.b_coarse;
            node = built.coarse_node;
        }
        let n = coarse.as_ref().map_or(a.nrows(), |c| c.nrows);
        let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
        match &coarse {
            Some(m) => fill_dense(&mut dense, m),
            // no coarser level: the exact f64 matrix, column by column from
            // the operator, rather than its f32 rows
            None => {
                let mut e = vec![0.0; n];
                for j in 0..n {
                    e[j] = 1.0;
                    fine.apply(&e, dense.column_mut(j).as_mut_slice());
                    e[j] = 0.0;
                }
            }
        }
        let coarse_factor = nalgebra::Cholesky::new(dense).ok_or_else(|| {
            Error::failed(
                "setup",
                "the coarsest multigrid operator is not positive definite: the network has a floppy mode or an unconstrained rigid-body motion",
            )
        })?;
        let amg = Amg {
            levels,
            coarse_factor,
        };
        Ok(amg)
    }

    /// The preconditioner for the finest matrix `a` (the one the hierarchy was
    /// built from, or one close to it such as a tangent stiffness).
    pub fn on<'a>(&'a self, a: &'a dyn Operator) -> AmgOn<'a> {
        AmgOn { amg: self, fine: a }
    }

    fn cycle(&self, fine: &dyn Operator, l: usize, b: &[f64], x: &mut [f64]) {
        if l == self.levels.len() {
            let v = self
                .coarse_factor
                .solve(&nalgebra::DVector::from_column_slice(b));
            x.copy_from_slice(v.as_slice());
            return;
        }
        let lev = &self.levels[l];
        let a: &dyn Operator = if l == 0 { fine } else { &lev.a };
        x.iter_mut().for_each(|v| *v = 0.0);
        chebyshev(a, lev, b, x, true);
        let mut ax = vec![0.0; b.len()];
        a.apply(x, &mut ax);
        let r: Vec<f64> = b.iter().zip(&ax).map(|(p, q)| p - q).collect();
        let mut bc = vec![0.0; lev.p.ncols];
        lev.p.mul_transpose_vec(&r, &mut bc);
        let mut xc = vec![0.0; bc.len()];
        self.cycle(fine, l + 1, &bc, &mut xc);
        let mut corr = vec![0.0; b.len()];
        lev.p.mul_vec(&xc, &mut corr);
        x.iter_mut().zip(&corr).for_each(|(v, c)| *v += c);
        chebyshev(a, lev, b, x, false);
    }
}

/// The entries of `m` into the zeroed dense matrix `dense`.
fn fill_dense<M: Rows>(dense: &mut nalgebra::DMatrix<f64>, m: &M) {
    for i in 0..m.nrows() {
        let (c, v) = m.row(i);
        for (&j, &x) in c.iter().zip(v) {
            dense[(i, j as usize)] = x.into();
        }
    }
}

/// A multigrid hierarchy applied to a given finest matrix.
pub struct AmgOn<'a> {
    amg: &'a Amg,
    fine: &'a dyn Operator,
}

impl Preconditioner for AmgOn<'_> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.amg.cycle(self.fine, 0, r, z);
    }
}

/// The near-null space the hierarchy starts from: the rigid-body modes (3D: 3
/// translations, then the rotations about x, y and z through the centroid of
/// the nodes; 2D: 2 translations and the in-plane rotation) restricted to the
/// free dofs, row-major (`dofs.len()` rows of 6 or 3), and the node of each
/// free dof. Public so that other solvers can be handed the same modes
/// (`benches/peers.rs` gives them to pyamg).
pub fn near_null_space(net: &Network, dofs: &DofMap) -> (Vec<f64>, Vec<u32>) {
    let d = net.dim;
    let m = if d == 3 { 6 } else { 3 };
    let mut centroid = [0.0; 3];
    for p in &net.pos {
        for k in 0..3 {
            centroid[k] += p[k] / net.nodes() as f64;
        }
    }
    let mut b = vec![0.0; dofs.len() * m];
    let mut node: Vec<u32> = Vec::with_capacity(dofs.len());
    for (i, &dof) in dofs.dof.iter().enumerate() {
        let v = dof as usize / d;
        let c = dof as usize % d;
        node.push(v as u32);
        let x = [
            net.pos[v][0] - centroid[0],
            net.pos[v][1] - centroid[1],
            net.pos[v][2] - centroid[2],
        ];
        let row = &mut b[i * m..(i + 1) * m];
        row[c] = 1.0;
        if d == 3 {
            // columns 3..6: rotations about x, y, z (omega x r)
            match c {
                0 => {
                    row[4] = x[2];
                    row[5] = -x[1];
                }
                1 => {
                    row[3] = -x[2];
                    row[5] = x[0];
                }
                _ => {
                    row[3] = x[1];
                    row[4] = -x[0];
                }
            }
        } else if c == 0 {
            row[2] = -x[1];
        } else {
            row[2] = x[0];
        }
    }
    (b, node)
}

/// Chebyshev smoothing of A x = b on [lmax/30, lmax] of D^-1 A, from the current x.
/// With `zero` the current x is zero and its residual is b itself.
fn chebyshev(a: &dyn Operator, lev: &Level, b: &[f64], x: &mut [f64], zero: bool) {
    let n = b.len();
    let (lmax, lmin) = (lev.lmax, lev.lmax / 30.0);
    let theta = 0.5 * (lmax + lmin);
    let delta = 0.5 * (lmax - lmin);
    let sigma = theta / delta;
    let mut rho = 1.0 / sigma;
    let mut ax = vec![0.0; n];
    let mut r: Vec<f64> = if zero {
        b.to_vec()
    } else {
        a.apply(x, &mut ax);
        b.iter().zip(&ax).map(|(p, q)| p - q).collect()
    };
    let mut dvec: Vec<f64> = r
        .iter()
        .zip(&lev.inv_diag)
        .map(|(ri, di)| ri * di / theta)
        .collect();
    for k in 0..CHEBYSHEV_DEGREE {
        x.iter_mut().zip(&dvec).for_each(|(xi, di)| *xi += di);
        if k + 1 == CHEBYSHEV_DEGREE {
            break;
        }
        a.apply(&dvec, &mut ax);
        r.iter_mut().zip(&ax).for_each(|(ri, a)| *ri -= a);
        let rho_new = 1.0 / (2.0 * sigma - rho);
        let c1 = rho_new * rho;
        let c2 = 2.0 * rho_new / delta;
        dvec.par_iter_mut()
            .zip(r.par_iter())
            .zip(lev.inv_diag.par_iter())
            .for_each(|((di, ri), inv)| *di = c1 * *di + c2 * ri * inv);
        rho = rho_new;
    }
}

/// Largest eigenvalue of D^-1 A, from 20 Lanczos steps on the symmetric
/// D^-1/2 A D^-1/2 (no reorthogonalisation: the largest Ritz value never
/// exceeds the true one, and approaches it much faster than power iteration,
/// whose estimate from a smooth start stayed 10-25% low on the coarse levels
/// of a 2.5 x 10^6-unknown lattice and let the Chebyshev smoother amplify the
/// top of the spectrum). Deterministic start (a hash of the index).
fn spectral_radius(a: &dyn Operator, inv_diag: &[f64]) -> f64 {
    const STEPS: usize = 20;
    let n = a.nrows();
    let sq: Vec<f64> = inv_diag.iter().map(|d| d.sqrt()).collect();
    let mut v: Vec<f64> = (0..n as u64)
        .map(|i| {
            let mut z = i.wrapping_add(0x9e3779b97f4a7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    // fixed-chunk reductions: the same bits whatever the thread count
    use crate::solve::csr::{dot, norm};
    let nv = norm(&v);
    v.iter_mut().for_each(|x| *x /= nv);
    let mut prev = vec![0.0; n];
    let (mut x, mut w) = (vec![0.0; n], vec![0.0; n]);
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    let mut b_prev = 0.0;
    for _ in 0..STEPS.min(n) {
        // w = S v - b_prev prev, S = D^-1/2 A D^-1/2
        x.par_iter_mut()
            .zip(v.par_iter().zip(&sq))
            .for_each(|(x, (v, s))| *x = v * s);
        a.apply(&x, &mut w);
        w.par_iter_mut()
            .zip(sq.par_iter().zip(&prev))
            .for_each(|(w, (s, p))| *w = *w * s - b_prev * p);
        let al = dot(&w, &v);
        w.par_iter_mut().zip(&v).for_each(|(w, v)| *w -= al * v);
        alpha.push(al);
        let b = norm(&w);
        // an invariant subspace found (or a NaN): the Ritz values are exact
        if b.is_nan() || b <= 1e-12 * al.abs() {
            break;
        }
        beta.push(b);
        b_prev = b;
        std::mem::swap(&mut prev, &mut v);
        v.par_iter_mut().zip(&w).for_each(|(v, w)| *v = w / b);
    }
    let k = alpha.len();
    let mut t = nalgebra::DMatrix::<f64>::zeros(k, k);
    for i in 0..k {
        t[(i, i)] = alpha[i];
        if i + 1 < k {
            t[(i, i + 1)] = beta[i];
            t[(i + 1, i)] = beta[i];
        }
    }
    t.symmetric_eigenvalues().max()
}

/// Greedy aggregation of the block graph (rows grouped by `node`): a root and all
/// its free neighbours, then stragglers join a neighbouring aggregate, then the
/// rest form their own. Returns the aggregate of every row.
fn aggregate<A: RowGroups>(a: &A, node: &[u32], theta: f64) -> Vec<u32> {
    let nn = node.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    // block graph: rows of each node, then neighbour nodes
    let mut first = vec![NONE; nn];
    for (r, &v) in node.iter().enumerate() {
        if first[v as usize] == NONE {
            first[v as usize] = r as u32;
        }
    }
    // block norms ||A_vw||_F of every block pair, then the strong neighbours:
    // ||A_vw|| >= theta max_u ||A_vu|| (relative to the row's strongest coupling)
    // a node's rows are consecutive
    let mut mark = vec![NONE; nn];
    let mut acc = vec![0.0f64; nn];
    let mut adj_ptr = vec![0usize; nn + 1];
    let mut adj: Vec<u32> = Vec::new();
    let mut touched: Vec<u32> = Vec::new();
    let mut buf = A::Buf::default();
    for v in 0..nn {
        touched.clear();
        let mut r = first[v] as usize;
        while first[v] != NONE && r < node.len() && node[r] as usize == v {
            let view = a.rows_at(r, &mut buf);
            for q in 0..view.count {
                if node[r + q] as usize != v {
                    break;
                }
                for (&c, &x) in view.cols.iter().zip(view.vals(q)) {
                    let w = node[c as usize];
                    if w as usize == v {
                        continue;
                    }
                    if mark[w as usize] != v as u32 {
                        mark[w as usize] = v as u32;
                        acc[w as usize] = 0.0;
                        touched.push(w);
                    }
                    let x: f64 = x.into();
                    acc[w as usize] += x * x;
                }
            }
            r += view.count;
        }
        let strongest = touched.iter().map(|&w| acc[w as usize]).fold(0.0, f64::max);
        for &w in &touched {
            if acc[w as usize] >= theta * theta * strongest {
                adj.push(w);
            }
        }
        adj_ptr[v + 1] = adj.len();
    }
    let nbrs = |v: usize| &adj[adj_ptr[v]..adj_ptr[v + 1]];
    let mut agg = vec![NONE; nn];
    let mut count = 0u32;
    for v in 0..nn {
        if first[v] == NONE || agg[v] != NONE {
            continue;
        }
        if nbrs(v).iter().all(|&w| agg[w as usize] == NONE) {
            agg[v] = count;
            for &w in nbrs(v) {
                agg[w as usize] = count;
            }
            count += 1;
        }
    }
    let phase1 = agg.clone();
    for v in 0..nn {
        if first[v] == NONE || agg[v] != NONE {
            continue;
        }
        if let Some(&w) = nbrs(v).iter().find(|&&w| phase1[w as usize] != NONE) {
            agg[v] = phase1[w as usize];
        }
    }
    for v in 0..nn {
        if first[v] == NONE || agg[v] != NONE {
            continue;
        }
        agg[v] = count;
        for &w in nbrs(v) {
            if agg[w as usize] == NONE {
                agg[w as usize] = count;
            }
        }
        count += 1;
    }
    node.iter().map(|&v| agg[v as usize]).collect()
}

/// Tentative prolongator: per aggregate, an orthonormal basis (modified
/// Gram-Schmidt with rank detection) of the near-null space restricted to its rows.
/// Returns (P_tent, coarse near-null space, coarse node of each coarse dof).
fn tentative(agg: &[u32], naggs: usize, b: &[f64], m: usize) -> (Csr, Vec<f64>, Vec<u32>) {
    let n = agg.len();
    let mut rows_of: Vec<Vec<u32>> = vec![Vec::new(); naggs];
    for (r, &g) in agg.iter().enumerate() {
        rows_of[g as usize].push(r as u32);
    }
    // each fine row belongs to one aggregate: its entries are that aggregate's
    // coarse columns, at most m of them
    let mut first_col = vec![0u32; n];
    let mut count = vec![0u8; n];
    let mut vals = vec![0.0f64; n * m];
    let mut bc: Vec<f64> = Vec::new();
    let mut coarse_node = Vec::new();
    let mut ncoarse = 0u32;
    for (g, rows) in rows_of.iter().enumerate() {
        let k = rows.len();
        let mut q: Vec<Vec<f64>> = Vec::new();
        let mut rmat: Vec<Vec<f64>> = Vec::new(); // rows of R for accepted columns
        for col in 0..m {
            let mut v: Vec<f64> = rows.iter().map(|&r| b[r as usize * m + col]).collect();
            let orig = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let mut coeffs = Vec::with_capacity(q.len());
            for qi in &q {
                let c: f64 = qi.iter().zip(&v).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(qi).for_each(|(x, y)| *x -= c * y);
                coeffs.push(c);
            }
            // record the projections on the accepted basis for the coarse B
            for (ri, c) in rmat.iter_mut().zip(&coeffs) {
                ri[col] = *c;
            }
            let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if nv > 1e-10 * orig.max(1e-300) && q.len() < k {
                v.iter_mut().for_each(|x| *x /= nv);
                q.push(v);
                let mut row = vec![0.0; m];
                row[col] = nv;
                rmat.push(row);
            }
        }
        for (t, &r) in rows.iter().enumerate() {
            let r = r as usize;
            first_col[r] = ncoarse;
            count[r] = q.len() as u8;
            for (j, qj) in q.iter().enumerate() {
                vals[r * m + j] = qj[t];
            }
        }
        for row in &rmat {
            bc.extend_from_slice(row);
            coarse_node.push(g as u32);
        }
        ncoarse += q.len() as u32;
    }
    let mut row_ptr = Vec::with_capacity(n + 1);
    row_ptr.push(0usize);
    let total: usize = count.iter().map(|&c| c as usize).sum();
    let mut col = Vec::with_capacity(total);
    let mut val = Vec::with_capacity(total);
    for r in 0..n {
        for j in 0..count[r] as usize {
            col.push(first_col[r] + j as u32);
            val.push(vals[r * m + j]);
        }
        row_ptr.push(col.len());
    }
    (
        Csr {
            nrows: n,
            ncols: ncoarse as usize,
            row_ptr,
            col,
            val,
        },
        bc,
        coarse_node,
    )
}

/// P = P_tent - w D^-1 A P_tent (w = 4 / (3 lmax)), straight into f32
/// with shared row patterns: the rows of one node have the same columns in A
/// and in P_tent, so their row pattern of A P_tent is found once and their
/// values accumulate side by side (each summed in the order of a row-by-row
/// product).
fn smooth_prolongator<A: RowGroups>(a: &A, inv_diag: &[f64], w: f64, p_tent: &Csr) -> Grouped {
    use crate::solve::grouped::{GroupParts, MAX_GROUP};
    let n = a.nrows();
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    while i < n {
        let run = a.run_len(i);
        let mut e = i + 1;
        while e < i + run && p_tent.row(e).0 == p_tent.row(i).0 {
            e += 1;
        }
        groups.push((i, e));
        i = e;
    }
    let g = groups.iter().map(|&(s, e)| e - s).max().unwrap_or(1);
    const CHUNK: usize = 512;
    let nc = p_tent.ncols;
    let parts: Vec<GroupParts> = groups
        .par_chunks(CHUNK)
        .map_init(
            || {
                let scratch = (vec![u32::MAX; nc], vec![0.0f64; nc * g]);
                (
                    scratch.0,
                    scratch.1,
                    Vec::<u32>::new(),
                    Vec::<f64>::new(),
                    A::Buf::default(),
                )
            },
            |(mark, acc, cols, row, buf), chunk| {
                let mut out = GroupParts::default();
                for &(i0, i1) in chunk {
                    let k = i1 - i0;
                    let tag = i0 as u32;
                    cols.clear();
                    let view = a.rows_at(i0, buf);
                    let ac = view.cols;
                    let av: Vec<_> = (0..k).map(|q| view.vals(q)).collect();
                    for (t, &f) in ac.iter().enumerate() {
                        let mut x = [0.0f64; MAX_GROUP];
                        for (xq, v) in x.iter_mut().zip(&av) {
                            *xq = v[t].into();
                        }
                        let (pc, pv) = p_tent.row(f as usize);
                        for (&c, &y) in pc.iter().zip(pv) {
                            let c = c as usize;
                            let slot = &mut acc[c * g..c * g + k];
                            if mark[c] != tag {
                                mark[c] = tag;
                                slot.iter_mut().for_each(|v| *v = 0.0);
                                cols.push(c as u32);
                            }
                            for (v, xq) in slot.iter_mut().zip(&x) {
                                *v += xq * y;
                            }
                        }
                    }
                    cols.sort_unstable();
                    out.rows.push(k);
                    out.lens.push(cols.len());
                    out.col.extend_from_slice(cols);
                    for q in 0..k {
                        let r = i0 + q;
                        let scale = -w * inv_diag[r];
                        let (tc, tv) = p_tent.row(r);
                        row.clear();
                        row.extend(cols.iter().map(|&c| acc[c as usize * g + q] * scale));
                        // P_tent's columns are a subset of the row's (A has its diagonal)
                        let mut p = 0;
                        for (&c, &v) in tc.iter().zip(tv) {
                            while cols[p] != c {
                                p += 1;
                            }
                            row[p] += v;
                        }
                        out.val.extend(row.iter().map(|&v| v as f32));
                    }
                }
                out
            },
        )
        .collect();
    Grouped::from_parts(n, nc, parts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;
    use crate::network::{cubic, random};
    use crate::solve::assemble_linear;
    use crate::solve::bc::BoundaryConditions;
    use crate::solve::matrix_free::SpringOperator;

    fn lattice(shape: Shape, a: f64) -> Network {
        let p = cubic::CubicParams {
            spacing: a,
            s14: false,
            corner: true,
            density: 1.0,
        };
        cubic::build(&shape, &p, &Control::silent()).unwrap()
    }

    /// One end face fixed: prescribed rows are left out.
    fn clamped(net: &Network) -> BoundaryConditions {
        let mut bc = BoundaryConditions::new(net);
        let x0 = net.pos.iter().map(|p| p[0]).fold(f64::MAX, f64::min);
        for (v, p) in net.pos.iter().enumerate() {
            if p[0] < x0 + 1e-9 {
                bc.fix(v as u32);
            }
        }
        bc
    }

    /// The coarse operator from the restriction computed an aggregate at a
    /// time has the bits of the one from the stored transpose of P.
    fn same_coarse_operator<A: RowGroups>(a: &A, op: &dyn Operator, net: &Network, dofs: &DofMap) {
        let (b, node) = near_null_space(net, dofs);
        let inv_diag: Vec<f64> = a.diagonal().iter().map(|d| 1.0 / d).collect();
        let w = 4.0 / (3.0 * spectral_radius(op, &inv_diag) * LMAX_SAFETY);
        let agg = lattice_aggregates(net, &node, a).unwrap_or_else(|| aggregate(a, &node, 0.0));
        let naggs = agg.iter().map(|&x| x as usize + 1).max().unwrap();
        let (tent, _, coarse_node) = tentative(&agg, naggs, &b, 6);
        let p = smooth_prolongator(a, &inv_diag, w, &tent);
        let r = p.transpose_grouped(&coarse_node);
        let stored = galerkin(&r, a, &p);
        let computed = galerkin(&Smoothed::new(a, &tent, &agg, &inv_diag, w), a, &p);
        assert!(stored.nnz() > 0);
        assert_eq!(stored, computed);
    }

    #[test]
    fn the_computed_restriction_is_the_transpose_of_the_prolongator() {
        // a lattice, matrix-free, in structured blocks
        let net = lattice(
            Shape::Box {
                size: [5.0, 2.0, 1.5],
            },
            0.25,
        );
        let (dofs, k) = assemble_linear(&net, &clamped(&net)).unwrap();
        let op = SpringOperator::new(&net, &dofs).unwrap();
        same_coarse_operator(&op, &op, &net, &dofs);
        // a random network, assembled, greedy aggregates
        let net = random::build(
            &Shape::Box {
                size: [8.0, 4.0, 4.0],
            },
            &random::RandomParams {
                min_distance: 0.8,
                max_distance: 1.5,
                count: random::Count::Density(1.29),
                seed: 5,
                mass_density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        let (dofs2, k2) = assemble_linear(&net, &clamped(&net)).unwrap();
        same_coarse_operator(&k2.matrix, &k2.matrix, &net, &dofs2);
        drop(k);
    }

    #[test]
    fn the_spectral_radius_estimate_is_tight_from_below() {
        // D^-1 A of the path Laplacian tridiag(-1, 2, -1): the largest
        // eigenvalue is 1 + cos(pi / (n + 1))
        let n = 4000;
        let mut a = Csr {
            nrows: n,
            ncols: n,
            row_ptr: vec![0],
            ..Default::default()
        };
        for i in 0..n {
            for (j, v) in [(i.wrapping_sub(1), -1.0), (i, 2.0), (i + 1, -1.0)] {
                if j < n {
                    a.col.push(j as u32);
                    a.val.push(v);
                }
            }
            a.row_ptr.push(a.col.len());
        }
        let exact = 1.0 + (std::f64::consts::PI / (n + 1) as f64).cos();
        let est = spectral_radius(&a, &vec![0.5; n]);
        assert!(
            est <= exact * (1.0 + 1e-12) && est >= 0.99 * exact,
            "{est} vs {exact}"
        );
        assert!(est * LMAX_SAFETY > exact);
    }
}
