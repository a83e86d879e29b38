//! The Galerkin product R A P of the multigrid set-up, computed group by
//! group in the hierarchy's storage (`grouped.rs`) without holding A P, and
//! without storing R: the restriction of smoothed aggregation is computed
//! an aggregate at a time from the tentative prolongator and the rows of A
//! (`Smoothed`), with the same bits as the transpose of the stored P.

use rayon::prelude::*;

use crate::solve::amg::grouped::{GroupParts, Grouped, Rows, MAX_GROUP};
use crate::solve::amg::row_groups::RowGroups;
use crate::solve::csr::Csr;

/// The rows of R, a group at a time (the modes of one aggregate share their
/// columns).
pub trait Restriction: Sync {
    type Buf: Default + Send;
    fn nrows(&self) -> usize;
    fn ncols(&self) -> usize;
    fn groups(&self) -> usize;
    /// Group g's rows and their columns (fine rows, ascending).
    fn support<'a>(
        &'a self,
        g: usize,
        buf: &'a mut Self::Buf,
    ) -> (std::ops::Range<usize>, &'a [u32]);
    /// The values of group g's rows at its t-th column, fine row i, whose row
    /// of A (`cols`, `vals`) is given: into `out`, one per row.
    fn values<V: Copy + Into<f64>>(
        &self,
        g: usize,
        t: usize,
        i: usize,
        cols: &[u32],
        vals: &[V],
        out: &mut [f64; MAX_GROUP],
    );
}

/// A stored restriction.
impl Restriction for Grouped {
    type Buf = ();
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.ncols
    }
    fn groups(&self) -> usize {
        Grouped::groups(self)
    }
    fn support<'a>(&'a self, g: usize, _: &'a mut ()) -> (std::ops::Range<usize>, &'a [u32]) {
        let rows = self.group_rows(g);
        let cols = self.row(rows.start).0;
        (rows, cols)
    }
    fn values<V: Copy + Into<f64>>(
        &self,
        g: usize,
        t: usize,
        _: usize,
        _: &[u32],
        _: &[V],
        out: &mut [f64; MAX_GROUP],
    ) {
        for (o, r) in out.iter_mut().zip(self.group_rows(g)) {
            *o = self.row(r).1[t] as f64;
        }
    }
}

/// The transpose of the smoothed prolongator P = T - w D^-1 A T, column
/// block by column block: group g (aggregate g's coarse dofs) has as columns
/// the fine rows whose row of A reaches into the aggregate, and at fine row
/// i the values (sum over A_it T_tc for t in the aggregate, in A's column
/// order) * (-w / D_i) + T_ic, rounded to f32: what `smooth_prolongator`
/// stores in row i of P.
pub struct Smoothed<'a, A: RowGroups> {
    pub a: &'a A,
    /// The tentative prolongator: row t holds its aggregate's coarse dofs.
    pub tent: &'a Csr,
    /// The aggregate of each fine row.
    pub agg: &'a [u32],
    /// Aggregate g's fine rows are `agg_rows[agg_ptr[g]..agg_ptr[g + 1]]`.
    pub agg_ptr: Vec<usize>,
    pub agg_rows: Vec<u32>,
    /// First coarse dof of each aggregate (aggregates + 1 entries).
    pub coarse_ptr: Vec<usize>,
    pub inv_diag: &'a [f64],
    pub w: f64,
}

impl<'a, A: RowGroups> Smoothed<'a, A> {
    /// `agg_ptr`, `agg_rows`: each aggregate's rows (`aggregation::group_rows`).
    pub fn new(
        a: &'a A,
        tent: &'a Csr,
        agg: &'a [u32],
        agg_ptr: Vec<usize>,
        agg_rows: Vec<u32>,
        inv_diag: &'a [f64],
        w: f64,
    ) -> Self {
        let naggs = agg_ptr.len() - 1;
        // an aggregate's rows all hold its coarse dofs (none when its modes
        // had rank 0, which the tentative prolongator never leaves)
        let mut coarse_ptr = vec![0usize; naggs + 1];
        for g in 0..naggs {
            debug_assert!(agg_ptr[g] < agg_ptr[g + 1], "aggregate {g} is empty");
            let r = agg_rows[agg_ptr[g]] as usize;
            let c = tent.row(r).0;
            coarse_ptr[g] = c.first().map_or(coarse_ptr[g], |&c| c as usize);
            coarse_ptr[g + 1] = coarse_ptr[g] + c.len();
        }
        Smoothed {
            a,
            tent,
            agg,
            agg_ptr,
            agg_rows,
            coarse_ptr,
            inv_diag,
            w,
        }
    }
}

/// Scratch of `Smoothed::support`.
pub struct SupportBuf<B> {
    a: B,
    cols: Vec<u32>,
}

impl<B: Default> Default for SupportBuf<B> {
    fn default() -> Self {
        SupportBuf {
            a: B::default(),
            cols: Vec::new(),
        }
    }
}

impl<A: RowGroups> Restriction for Smoothed<'_, A> {
    type Buf = SupportBuf<A::Buf>;
    // R is the transpose of the tentative prolongator's shape
    #[allow(clippy::misnamed_getters)]
    fn nrows(&self) -> usize {
        self.tent.ncols
    }
    #[allow(clippy::misnamed_getters)]
    fn ncols(&self) -> usize {
        self.tent.nrows
    }
    fn groups(&self) -> usize {
        self.agg_ptr.len() - 1
    }
    fn support<'b>(
        &'b self,
        g: usize,
        buf: &'b mut Self::Buf,
    ) -> (std::ops::Range<usize>, &'b [u32]) {
        buf.cols.clear();
        let rows = &self.agg_rows[self.agg_ptr[g]..self.agg_ptr[g + 1]];
        let mut k = 0;
        while k < rows.len() {
            let v = self.a.rows_at(rows[k] as usize, &mut buf.a);
            buf.cols.extend_from_slice(v.cols);
            // the aggregate's next rows in the same run share these columns
            let mut e = k + 1;
            while e < rows.len() && (rows[e] as usize) < v.first + v.count {
                e += 1;
            }
            k = e;
        }
        buf.cols.sort_unstable();
        buf.cols.dedup();
        (self.coarse_ptr[g]..self.coarse_ptr[g + 1], &buf.cols)
    }
    fn values<V: Copy + Into<f64>>(
        &self,
        g: usize,
        _: usize,
        i: usize,
        cols: &[u32],
        vals: &[V],
        out: &mut [f64; MAX_GROUP],
    ) {
        let n = self.coarse_ptr[g + 1] - self.coarse_ptr[g];
        let mut acc = [0.0f64; MAX_GROUP];
        for (&t, &x) in cols.iter().zip(vals) {
            if self.agg[t as usize] as usize == g {
                let x: f64 = x.into();
                for (a, &y) in acc.iter_mut().zip(self.tent.row(t as usize).1) {
                    *a += x * y;
                }
            }
        }
        let scale = -self.w * self.inv_diag[i];
        let own = self.agg[i] as usize == g;
        let tv = self.tent.row(i).1;
        for q in 0..n {
            let mut v = acc[q] * scale;
            if own {
                v += tv[q];
            }
            out[q] = v as f32 as f64;
        }
        out[n..].iter_mut().for_each(|o| *o = 0.0);
    }
}

pub fn galerkin<R: Restriction, A: RowGroups, P: Rows>(r: &R, a: &A, p: &P) -> Grouped {
    assert_eq!(r.ncols(), a.nrows());
    assert_eq!(a.ncols(), p.nrows());
    const CHUNK: usize = 128;
    // per fine and coarse column its slot in compact accumulators (valid
    // while its mark is the group's tag): a group touches a few thousand
    // columns, whose sums then stay in cache
    struct Scratch<RB, AB> {
        mark_f: Vec<u32>,
        slot_f: Vec<u32>,
        acc_f: Vec<[f64; MAX_GROUP]>,
        fine: Vec<u32>,
        mark_c: Vec<u32>,
        slot_c: Vec<u32>,
        acc_c: Vec<[f64; MAX_GROUP]>,
        coarse: Vec<u32>,
        r: RB,
        a: AB,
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
                r: R::Buf::default(),
                a: A::Buf::default(),
            },
            |s, k| {
                let mut out = GroupParts::default();
                for grp in k * CHUNK..((k + 1) * CHUNK).min(ngroups) {
                    let (rows, rc) = r.support(grp, &mut s.r);
                    let n = rows.len();
                    let tag = grp as u32;
                    s.fine.clear();
                    s.acc_f.clear();
                    // consecutive fine rows sharing one column list (a node's
                    // rows) are taken together: one slot lookup per column for
                    // all of them, each entry still summed row after row (the
                    // same order, so the same bits, as one row at a time);
                    // the accumulators are 8 wide whatever n (zeros past n)
                    let mut t = 0;
                    while t < rc.len() {
                        let view = a.rows_at(rc[t] as usize, &mut s.a);
                        let end = view.first + view.count;
                        let mut e = t + 1;
                        while e < rc.len() && (rc[e] as usize) < end {
                            e += 1;
                        }
                        let mut xs = [[0.0f64; MAX_GROUP]; MAX_GROUP];
                        let mut avs: [&[A::V]; MAX_GROUP] = [&[]; MAX_GROUP];
                        for (b, f) in (t..e).enumerate() {
                            let i = rc[f] as usize;
                            avs[b] = view.vals(i - view.first);
                            r.values(grp, f, i, view.cols, avs[b], &mut xs[b]);
                        }
                        let batch = e - t;
                        for (k, &c) in view.cols.iter().enumerate() {
                            let slot = slot_of(
                                c,
                                tag,
                                &mut s.mark_f,
                                &mut s.slot_f,
                                &mut s.fine,
                                &mut s.acc_f,
                            );
                            let acc = &mut s.acc_f[slot];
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
                            let slot = slot_of(
                                c,
                                tag,
                                &mut s.mark_c,
                                &mut s.slot_c,
                                &mut s.coarse,
                                &mut s.acc_c,
                            );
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
    Grouped::from_parts(r.nrows(), p.ncols(), parts)
}

/// Column c's slot in a group's compact accumulators (`tag` the group):
/// found, or made and zeroed, marking c.
#[inline(always)]
fn slot_of(
    c: u32,
    tag: u32,
    mark: &mut [u32],
    slot: &mut [u32],
    cols: &mut Vec<u32>,
    acc: &mut Vec<[f64; MAX_GROUP]>,
) -> usize {
    let k = c as usize;
    if mark[k] != tag {
        mark[k] = tag;
        slot[k] = cols.len() as u32;
        cols.push(c);
        acc.push([0.0; MAX_GROUP]);
    }
    slot[k] as usize
}

/// The same column list (one group's rows share theirs).
#[inline(always)]
fn same(a: &[u32], b: &[u32]) -> bool {
    std::ptr::eq(a.as_ptr(), b.as_ptr()) && a.len() == b.len()
}
