//! Aggregation for the multigrid set-up (`amg/mod.rs`): greedy aggregation of
//! the node graph, the tentative prolongator from the near-null space, and
//! its damped-Jacobi smoothing into the stored prolongator P.

use rayon::prelude::*;

use crate::solve::amg::grouped::Grouped;
use crate::solve::amg::row_groups::RowGroups;
use crate::solve::csr::Csr;

const NONE: u32 = u32::MAX;

/// Each aggregate's rows, in row order (`agg` the aggregate of every row):
/// aggregate g's are `rows[ptr[g]..ptr[g + 1]]`.
pub fn group_rows(agg: &[u32], naggs: usize) -> (Vec<usize>, Vec<u32>) {
    let mut ptr = vec![0usize; naggs + 1];
    for &g in agg {
        ptr[g as usize + 1] += 1;
    }
    for g in 0..naggs {
        ptr[g + 1] += ptr[g];
    }
    let mut fill = ptr.clone();
    let mut rows = vec![0u32; agg.len()];
    for (r, &g) in agg.iter().enumerate() {
        rows[fill[g as usize]] = r as u32;
        fill[g as usize] += 1;
    }
    (ptr, rows)
}

/// Greedy aggregation of the block graph (rows grouped by `node`): a root and all
/// its free neighbours, then stragglers join a neighbouring aggregate, then the
/// rest form their own. Returns the aggregate of every row.
pub fn aggregate<A: RowGroups>(a: &A, node: &[u32], theta: f64) -> Vec<u32> {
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
pub fn tentative(
    agg_ptr: &[usize],
    agg_rows: &[u32],
    b: &[f64],
    m: usize,
) -> (Csr, Vec<f64>, Vec<u32>) {
    let n = agg_rows.len();
    let rows_of = |g: usize| &agg_rows[agg_ptr[g]..agg_ptr[g + 1]];
    // each fine row belongs to one aggregate: its entries are that aggregate's
    // coarse columns, at most m of them
    let mut first_col = vec![0u32; n];
    let mut count = vec![0u8; n];
    let mut vals = vec![0.0f64; n * m];
    let mut bc: Vec<f64> = Vec::new();
    let mut coarse_node = Vec::new();
    let mut ncoarse = 0u32;
    for g in 0..agg_ptr.len() - 1 {
        let rows = rows_of(g);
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
pub fn smooth_prolongator<A: RowGroups>(a: &A, inv_diag: &[f64], w: f64, p_tent: &Csr) -> Grouped {
    use crate::solve::amg::grouped::{GroupParts, MAX_GROUP};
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
