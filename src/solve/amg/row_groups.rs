//! A matrix read the way the multigrid set-up reads it: consecutive rows
//! sharing one column list (the free components of a node, the modes of an
//! aggregate) taken together, borrowed from a stored matrix or computed on
//! demand into the reader's buffer, so the finest matrix of a matrix-free
//! system is never stored whole (`solve/matrix_free.rs`).

use rayon::prelude::*;

use crate::solve::amg::grouped::{Grouped, Rows, MAX_GROUP};
use crate::solve::csr::Csr;

/// Rows `first..first + count` of a matrix, which share the columns `cols`.
pub struct RowView<'a, V> {
    pub first: usize,
    pub count: usize,
    pub cols: &'a [u32],
    vals: [&'a [V]; MAX_GROUP],
}

impl<'a, V> RowView<'a, V> {
    pub(crate) fn new(first: usize, cols: &'a [u32]) -> Self {
        RowView {
            first,
            count: 0,
            cols,
            vals: [&[]; MAX_GROUP],
        }
    }

    pub(crate) fn push(&mut self, vals: &'a [V]) {
        self.vals[self.count] = vals;
        self.count += 1;
    }

    /// The values of row `first + q`.
    #[inline]
    pub fn vals(&self, q: usize) -> &'a [V] {
        debug_assert!(q < self.count);
        self.vals[q]
    }
}

/// Rows read a run at a time (see the module).
pub trait RowGroups: Sync {
    type V: Copy + Into<f64> + Send + Sync;
    /// Scratch a reader keeps for the rows computed on demand.
    type Buf: Default + Send;
    fn nrows(&self) -> usize;
    fn ncols(&self) -> usize;
    /// How many rows from row i on share its columns (at least 1, at most
    /// `MAX_GROUP`), without reading them.
    fn run_len(&self, i: usize) -> usize;
    /// Row i and the rows after it that share its columns (`run_len(i)` of
    /// them).
    fn rows_at<'a>(&'a self, i: usize, buf: &'a mut Self::Buf) -> RowView<'a, Self::V>;

    /// The diagonal, in parallel.
    fn diagonal(&self) -> Vec<f64> {
        let mut d = vec![0.0; self.nrows()];
        d.par_chunks_mut(4096)
            .enumerate()
            .for_each_init(Self::Buf::default, |buf, (k, ds)| {
                let r0 = k * 4096;
                let mut i = r0;
                while i < r0 + ds.len() {
                    let v = self.rows_at(i, buf);
                    for q in 0..v.count.min(r0 + ds.len() - i) {
                        let r = (i + q) as u32;
                        ds[i + q - r0] = v
                            .cols
                            .binary_search(&r)
                            .map_or(0.0, |p| v.vals(q)[p].into());
                    }
                    i += v.count;
                }
            });
        d
    }
}

/// A run: the next rows with the same columns (an assembled matrix stores
/// each row's, but a node's rows have the same), found by comparing them.
impl<T: Copy + Into<f64> + Send + Sync> RowGroups for Csr<T> {
    type V = T;
    type Buf = ();
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.ncols
    }
    fn run_len(&self, i: usize) -> usize {
        let c = self.row(i).0;
        let mut e = i + 1;
        while e < self.nrows && e - i < MAX_GROUP && self.row(e).0 == c {
            e += 1;
        }
        e - i
    }
    fn rows_at<'a>(&'a self, i: usize, _: &'a mut ()) -> RowView<'a, T> {
        stored_run(self, i, self.run_len(i))
    }
}

/// The view of rows i..i + len of a stored matrix, which share row i's
/// columns.
fn stored_run<M: Rows>(m: &M, i: usize, len: usize) -> RowView<'_, M::V> {
    let mut view = RowView::new(i, m.row(i).0);
    for r in i..i + len {
        view.push(m.row(r).1);
    }
    view
}

/// A run is the rest of the row's group.
impl RowGroups for Grouped {
    type V = f32;
    type Buf = ();
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.ncols
    }
    fn run_len(&self, i: usize) -> usize {
        self.rows_of_group_at(i).end - i
    }
    fn rows_at<'a>(&'a self, i: usize, _: &'a mut ()) -> RowView<'a, f32> {
        stored_run(self, i, self.run_len(i))
    }
}
