//! The Galerkin product R A P of the multigrid set-up, computed group by
//! group in the hierarchy's storage (`grouped.rs`) without holding A P.

use rayon::prelude::*;

use crate::solve::grouped::{GroupParts, Grouped, Rows, MAX_GROUP};

/// The Galerkin product R A P (R = P^T), rows in parallel, without forming
/// A P or R A whole: the rows of one group of R (the modes of one aggregate)
/// accumulate their rows of R A side by side over the fine columns in a dense
/// scratch, one marker test for the whole group, then multiply P the same
/// way. Each entry is summed in one fixed order, so the result has the same
/// bits whatever the thread count; it is rounded to f32 and grouped as R is.
pub fn galerkin<A: Rows, P: Rows>(r: &Grouped, a: &A, p: &P) -> Grouped {
    assert_eq!(r.ncols, a.nrows());
    assert_eq!(a.ncols(), p.nrows());
    const CHUNK: usize = 128;
    // per fine and coarse column its slot in compact accumulators (valid
    // while its mark is the group's tag): a group touches a few thousand
    // columns, whose sums then stay in cache
    struct Scratch {
        mark_f: Vec<u32>,
        slot_f: Vec<u32>,
        acc_f: Vec<[f64; MAX_GROUP]>,
        fine: Vec<u32>,
        mark_c: Vec<u32>,
        slot_c: Vec<u32>,
        acc_c: Vec<[f64; MAX_GROUP]>,
        coarse: Vec<u32>,
    }
    let ngroups = r.groups();
    let nchunks = ngroups.div_ceil(CHUNK);
    let parts: Vec<GroupParts> = (0..nchunks)
        .into_par_iter()
        .map_init(
            || Scratch {
                mark_f: vec![u32::MAX; a.ncols()],
                slot_f: vec![0; a.ncols()],
                acc_f: Vec::new(),
                fine: Vec::new(),
                mark_c: vec![u32::MAX; p.ncols()],
                slot_c: vec![0; p.ncols()],
                acc_c: Vec::new(),
                coarse: Vec::new(),
            },
            |s, k| {
                let mut out = GroupParts::default();
                for grp in k * CHUNK..((k + 1) * CHUNK).min(ngroups) {
                    let rows = r.group_rows(grp);
                    let (i0, n) = (rows.start, rows.len());
                    let tag = grp as u32;
                    s.fine.clear();
                    s.acc_f.clear();
                    let rc = r.row(i0).0;
                    let rv: Vec<&[f32]> = (0..n).map(|q| r.row(i0 + q).1).collect();
                    // consecutive fine rows sharing one column list (a node's
                    // rows) are taken together: one slot lookup per column for
                    // all of them, each entry still summed row after row (the
                    // same order, so the same bits, as one row at a time);
                    // the accumulators are 8 wide whatever n (zeros past n)
                    let mut t = 0;
                    while t < rc.len() {
                        let ac = a.row(rc[t] as usize).0;
                        let mut e = t + 1;
                        while e < rc.len() && e - t < MAX_GROUP && same(a.row(rc[e] as usize).0, ac)
                        {
                            e += 1;
                        }
                        let mut xs = [[0.0f64; MAX_GROUP]; MAX_GROUP];
                        let mut avs: [&[A::V]; MAX_GROUP] = [&[]; MAX_GROUP];
                        for (b, f) in (t..e).enumerate() {
                            for (xq, v) in xs[b].iter_mut().zip(&rv) {
                                *xq = v[f] as f64;
                            }
                            avs[b] = a.row(rc[f] as usize).1;
                        }
                        let batch = e - t;
                        for (k, &c) in ac.iter().enumerate() {
                            let c = c as usize;
                            if s.mark_f[c] != tag {
                                s.mark_f[c] = tag;
                                s.slot_f[c] = s.fine.len() as u32;
                                s.fine.push(c as u32);
                                s.acc_f.push([0.0; MAX_GROUP]);
                            }
                            let acc = &mut s.acc_f[s.slot_f[c] as usize];
                            for b in 0..batch {
                                let y: f64 = avs[b][k].into();
                                for (v, xq) in acc.iter_mut().zip(&xs[b]) {
                                    *v += xq * y;
                                }
                            }
                        }
                        t = e;
                    }
                    s.coarse.clear();
                    s.acc_c.clear();
                    let mut t = 0;
                    while t < s.fine.len() {
                        let pc = p.row(s.fine[t] as usize).0;
                        let mut e = t + 1;
                        while e < s.fine.len()
                            && e - t < MAX_GROUP
                            && same(p.row(s.fine[e] as usize).0, pc)
                        {
                            e += 1;
                        }
                        let batch = e - t;
                        let mut pvs: [&[P::V]; MAX_GROUP] = [&[]; MAX_GROUP];
                        for (b, f) in (t..e).enumerate() {
                            pvs[b] = p.row(s.fine[f] as usize).1;
                        }
                        for (k, &c) in pc.iter().enumerate() {
                            let c = c as usize;
                            if s.mark_c[c] != tag {
                                s.mark_c[c] = tag;
                                s.slot_c[c] = s.coarse.len() as u32;
                                s.coarse.push(c as u32);
                                s.acc_c.push([0.0; MAX_GROUP]);
                            }
                            let slot = s.slot_c[c] as usize;
                            for b in 0..batch {
                                let y: f64 = pvs[b][k].into();
                                let tb = s.acc_f[t + b];
                                for (v, tq) in s.acc_c[slot].iter_mut().zip(&tb) {
                                    *v += tq * y;
                                }
                            }
                        }
                        t = e;
                    }
                    s.coarse.sort_unstable();
                    out.rows.push(n);
                    out.lens.push(s.coarse.len());
                    out.col.extend_from_slice(&s.coarse);
                    for q in 0..n {
                        out.val.extend(
                            s.coarse
                                .iter()
                                .map(|&c| s.acc_c[s.slot_c[c as usize] as usize][q] as f32),
                        );
                    }
                }
                out
            },
        )
        .collect();
    Grouped::from_parts(r.nrows, p.ncols(), parts)
}

/// The same column list (one group's rows share theirs).
#[inline(always)]
fn same(a: &[u32], b: &[u32]) -> bool {
    std::ptr::eq(a.as_ptr(), b.as_ptr()) && a.len() == b.len()
}
