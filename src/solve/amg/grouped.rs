//! Sparse matrices whose consecutive rows share one column list, stored once
//! per group: the rows of one node in a prolongator, the modes of one
//! aggregate in a restriction or a coarse operator. With f32 values this is
//! the storage of the multigrid hierarchy (about 4.3 bytes per entry against
//! 12 for f64 CSR), applied to f64 vectors with f64 accumulation.
//! Hand-written: no sparse crate stores shared row patterns.

use rayon::prelude::*;

use crate::solve::csr::{chunk_ranges, split_lengths, Csr};

/// Rows of a sparse matrix, each a sorted column list and its values.
pub trait Rows: Sync {
    type V: Copy + Into<f64> + Send + Sync;
    fn nrows(&self) -> usize;
    fn ncols(&self) -> usize;
    fn row(&self, i: usize) -> (&[u32], &[Self::V]);

    /// y = A x, rows in parallel, accumulated in f64.
    fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(4096).enumerate().for_each(|(chunk, ys)| {
            let r0 = chunk * 4096;
            for (k, yr) in ys.iter_mut().enumerate() {
                let (c, v) = self.row(r0 + k);
                let mut s = 0.0;
                for (&j, &a) in c.iter().zip(v) {
                    s += a.into() * x[j as usize];
                }
                *yr = s;
            }
        });
    }

    fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows())
            .map(|r| {
                let (c, v) = self.row(r);
                c.binary_search(&(r as u32)).map_or(0.0, |p| v[p].into())
            })
            .collect()
    }
}

impl<T: Copy + Into<f64> + Send + Sync> Rows for Csr<T> {
    type V = T;
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.ncols
    }
    fn row(&self, i: usize) -> (&[u32], &[T]) {
        Csr::row(self, i)
    }
}

/// Rows in groups with one column list each.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Grouped {
    pub nrows: usize,
    pub ncols: usize,
    /// Group of each row.
    group: Vec<u32>,
    /// First row of each group (groups + 1 entries).
    first: Vec<u32>,
    /// Group g's columns are `col[col_ptr[g]..col_ptr[g + 1]]`.
    col_ptr: Vec<usize>,
    col: Vec<u32>,
    /// Group g's values, row by row, from `val_ptr[g]`.
    val_ptr: Vec<usize>,
    val: Vec<f32>,
}

/// Most rows a group holds (the 6 rigid modes of an aggregate in 3D, the 3
/// dofs of a node).
pub const MAX_GROUP: usize = 8;

impl Grouped {
    /// Group consecutive rows with identical columns (at most `MAX_GROUP`),
    /// values rounded to f32.
    pub fn from_rows<M: Rows>(m: &M) -> Self {
        let n = m.nrows();
        let mut g = Grouped {
            nrows: n,
            ncols: m.ncols(),
            group: Vec::with_capacity(n),
            first: vec![0],
            col_ptr: vec![0],
            val_ptr: vec![0],
            ..Default::default()
        };
        let mut i = 0;
        while i < n {
            let cols = m.row(i).0;
            let mut e = i + 1;
            while e < n && e - i < MAX_GROUP && m.row(e).0 == cols {
                e += 1;
            }
            let id = g.first.len() as u32 - 1;
            g.col.extend_from_slice(cols);
            for r in i..e {
                g.group.push(id);
                g.val.extend(m.row(r).1.iter().map(|&v| v.into() as f32));
            }
            g.first.push(e as u32);
            g.col_ptr.push(g.col.len());
            g.val_ptr.push(g.val.len());
            i = e;
        }
        g
    }

    /// Build from groups in order: each part holds, per group, its row count,
    /// its columns and its values row by row.
    pub(crate) fn from_parts(nrows: usize, ncols: usize, parts: Vec<GroupParts>) -> Self {
        let ngroups: usize = parts.iter().map(|p| p.rows.len()).sum();
        let ncol: usize = parts.iter().map(|p| p.col.len()).sum();
        let nval: usize = parts.iter().map(|p| p.val.len()).sum();
        let mut g = Grouped {
            nrows,
            ncols,
            group: Vec::with_capacity(nrows),
            first: Vec::with_capacity(ngroups + 1),
            col_ptr: Vec::with_capacity(ngroups + 1),
            col: Vec::with_capacity(ncol),
            val_ptr: Vec::with_capacity(ngroups + 1),
            val: Vec::with_capacity(nval),
        };
        g.first.push(0);
        g.col_ptr.push(0);
        g.val_ptr.push(0);
        for (k, p) in parts.into_iter().enumerate() {
            let mut c0 = 0;
            for (&rows, &len) in p.rows.iter().zip(&p.lens) {
                let id = g.first.len() as u32 - 1;
                let row0 = *g.first.last().unwrap();
                g.group.extend(std::iter::repeat_n(id, rows));
                g.first.push(row0 + rows as u32);
                g.col.extend_from_slice(&p.col[c0..c0 + len]);
                c0 += len;
                g.col_ptr.push(g.col.len());
                g.val_ptr.push(g.val_ptr.last().unwrap() + rows * len);
            }
            g.val.extend_from_slice(&p.val);
            drop(p);
            // the parts' pages go back as they are copied, so the parts and
            // the result are not both resident whole (freed pieces of this
            // size stay in the allocator's arenas otherwise)
            if k % 256 == 255 {
                crate::solve::amg::release_pages::release_free_pages();
            }
        }
        debug_assert_eq!(g.group.len(), nrows);
        g
    }

    pub fn groups(&self) -> usize {
        self.first.len() - 1
    }

    /// Rows of group `g`.
    pub fn group_rows(&self, g: usize) -> std::ops::Range<usize> {
        self.first[g] as usize..self.first[g + 1] as usize
    }

    pub fn nnz(&self) -> usize {
        self.val.len()
    }

    /// The rows of the group holding row i.
    pub fn rows_of_group_at(&self, i: usize) -> std::ops::Range<usize> {
        self.group_rows(self.group[i] as usize)
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.group.len() * 4
            + self.first.len() * 4
            + (self.col_ptr.len() + self.val_ptr.len()) * 8
            + self.col.len() * 4
            + self.val.len() * 4
    }

    /// y = A^T x. Fixed chunks of rows in parallel, each summing into its own
    /// range of y; the chunks are added in order, so the result has the same
    /// bits whatever the thread count. Lets the hierarchy keep P alone and
    /// restrict with its transpose.
    pub fn mul_transpose_vec(&self, x: &[f64], y: &mut [f64]) {
        const CHUNK: usize = 16384;
        let parts: Vec<(usize, Vec<f64>)> = (0..self.nrows.div_ceil(CHUNK))
            .into_par_iter()
            .map(|k| {
                let rows = k * CHUNK..((k + 1) * CHUNK).min(self.nrows);
                let (mut lo, mut hi) = (usize::MAX, 0);
                for r in rows.clone() {
                    let c = self.row(r).0;
                    if let (Some(&a), Some(&b)) = (c.first(), c.last()) {
                        lo = lo.min(a as usize);
                        hi = hi.max(b as usize + 1);
                    }
                }
                if lo >= hi {
                    return (0, Vec::new());
                }
                let mut acc = vec![0.0; hi - lo];
                for r in rows {
                    let (c, v) = self.row(r);
                    let xr = x[r];
                    for (&j, &a) in c.iter().zip(v) {
                        acc[j as usize - lo] += a as f64 * xr;
                    }
                }
                (lo, acc)
            })
            .collect();
        y.iter_mut().for_each(|v| *v = 0.0);
        for (lo, acc) in parts {
            y[lo..lo + acc.len()]
                .iter_mut()
                .zip(&acc)
                .for_each(|(v, a)| *v += a);
        }
    }

    /// The transpose, with its rows grouped as given (`group_of[c]` for each
    /// column c of this matrix, consecutive columns in one group). Built
    /// without an intermediate copy when every row holding a column of a
    /// group holds all its columns (a prolongator's rows hold all the modes
    /// of an aggregate); otherwise by the plain transpose.
    pub fn transpose_grouped(&self, group_of: &[u32]) -> Grouped {
        self.transpose_in(group_of)
            .unwrap_or_else(|| self.transpose())
    }

    fn transpose_in(&self, group_of: &[u32]) -> Option<Grouped> {
        let ng = group_of.last().map_or(0, |&g| g as usize + 1);
        let mut first = vec![0u32; ng + 1];
        for (c, &g) in group_of.iter().enumerate() {
            let prev = if c == 0 { 0 } else { group_of[c - 1] };
            if g < prev || g > prev + 1 || (c == 0 && g != 0) {
                return None;
            }
            first[g as usize + 1] = c as u32 + 1;
        }
        // rows per group (counted on each group's first column)
        let mut len = vec![0usize; ng];
        let mut count = vec![0usize; self.ncols];
        for r in 0..self.nrows {
            for &c in self.row(r).0 {
                count[c as usize] += 1;
            }
        }
        for g in 0..ng {
            let cols = first[g] as usize..first[g + 1] as usize;
            len[g] = count[cols.start];
            if cols.clone().any(|c| count[c] != len[g]) {
                return None;
            }
        }
        drop(count);
        let mut t = Grouped {
            nrows: self.ncols,
            ncols: self.nrows,
            group: group_of.to_vec(),
            first,
            col_ptr: Vec::with_capacity(ng + 1),
            col: Vec::new(),
            val_ptr: Vec::with_capacity(ng + 1),
            val: Vec::new(),
        };
        t.col_ptr.push(0);
        t.val_ptr.push(0);
        for g in 0..ng {
            t.col_ptr.push(t.col_ptr[g] + len[g]);
            t.val_ptr
                .push(t.val_ptr[g] + len[g] * t.group_rows(g).len());
        }
        t.col = vec![u32::MAX; t.col_ptr[ng]];
        t.val = vec![0.0; t.val_ptr[ng]];
        let mut cursor = vec![0usize; ng];
        for r in 0..self.nrows {
            let (cs, vs) = self.row(r);
            for (&c, &v) in cs.iter().zip(vs) {
                let g = t.group[c as usize] as usize;
                let q = c as usize - t.first[g] as usize;
                if q == 0 {
                    t.col[t.col_ptr[g] + cursor[g]] = r as u32;
                    cursor[g] += 1;
                }
                let pos = cursor[g].checked_sub(1)?;
                if t.col[t.col_ptr[g] + pos] != r as u32 {
                    return None;
                }
                t.val[t.val_ptr[g] + q * len[g] + pos] = v;
            }
        }
        Some(t)
    }

    /// The transpose, regrouped.
    pub fn transpose(&self) -> Grouped {
        Grouped::from_rows(&transpose(self))
    }
}

/// The transpose of any row storage, as CSR.
pub fn transpose<M: Rows>(m: &M) -> Csr<M::V>
where
    M::V: Default,
{
    let mut count = vec![0usize; m.ncols() + 1];
    for r in 0..m.nrows() {
        for &c in m.row(r).0 {
            count[c as usize + 1] += 1;
        }
    }
    for i in 0..m.ncols() {
        count[i + 1] += count[i];
    }
    let nnz = count[m.ncols()];
    let mut fill = count.clone();
    let mut col = vec![0u32; nnz];
    let mut val = vec![M::V::default(); nnz];
    for r in 0..m.nrows() {
        let (cs, vs) = m.row(r);
        for (&c, &v) in cs.iter().zip(vs) {
            let p = fill[c as usize];
            col[p] = r as u32;
            val[p] = v;
            fill[c as usize] += 1;
        }
    }
    Csr {
        nrows: m.ncols(),
        ncols: m.nrows(),
        row_ptr: count,
        col,
        val,
    }
}

/// A run of output groups (see `Grouped::from_parts`).
#[derive(Default)]
pub(crate) struct GroupParts {
    pub rows: Vec<usize>,
    pub lens: Vec<usize>,
    pub col: Vec<u32>,
    pub val: Vec<f32>,
}

impl Rows for Grouped {
    type V = f32;
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.ncols
    }
    fn row(&self, i: usize) -> (&[u32], &[f32]) {
        let g = self.group[i] as usize;
        let cols = &self.col[self.col_ptr[g]..self.col_ptr[g + 1]];
        let start = self.val_ptr[g] + (i - self.first[g] as usize) * cols.len();
        (cols, &self.val[start..start + cols.len()])
    }

    /// y = A x group by group: the x entries of a group's columns are
    /// gathered once for all its rows, then each row is a contiguous dot
    /// product (four partial sums in a fixed order: the same bits for any
    /// thread count).
    fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        const GROUPS: usize = 1024;
        let chunks = chunk_ranges(self.groups(), GROUPS);
        let ys = split_lengths(
            y,
            chunks
                .iter()
                .map(|g| (self.first[g.end] - self.first[g.start]) as usize),
        );
        chunks.into_par_iter().zip(ys).for_each(|(groups, ys)| {
            let mut xg: Vec<f64> = Vec::new();
            let mut out = 0;
            for g in groups {
                let cols = &self.col[self.col_ptr[g]..self.col_ptr[g + 1]];
                let k = self.group_rows(g).len();
                let len = cols.len();
                if len == 0 {
                    ys[out..out + k].fill(0.0);
                    out += k;
                    continue;
                }
                xg.clear();
                xg.extend(cols.iter().map(|&c| x[c as usize]));
                let vals = &self.val[self.val_ptr[g]..self.val_ptr[g] + k * len];
                for (row, yq) in vals.chunks_exact(len).zip(&mut ys[out..out + k]) {
                    *yq = dot_f32(row, &xg);
                }
                out += k;
            }
        });
    }
}

/// sum a_t x_t with four partial sums (vectorisable), added in a fixed order.
#[inline(always)]
fn dot_f32(a: &[f32], x: &[f64]) -> f64 {
    let mut s = [0.0f64; 4];
    let (ah, at) = a.split_at(a.len() / 4 * 4);
    let (xh, xt) = x.split_at(ah.len());
    for (a4, x4) in ah.chunks_exact(4).zip(xh.chunks_exact(4)) {
        for q in 0..4 {
            s[q] += a4[q] as f64 * x4[q];
        }
    }
    let mut tail = 0.0;
    for (&a, &x) in at.iter().zip(xt) {
        tail += a as f64 * x;
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::amg::galerkin::galerkin;

    fn random_csr(nrows: usize, ncols: usize, per_row: usize, seed: u64, block: usize) -> Csr {
        // rows in blocks of `block` sharing columns, deterministic values
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as usize
        };
        let mut row_ptr = vec![0];
        let (mut col, mut val) = (Vec::new(), Vec::new());
        let mut cols: Vec<u32> = Vec::new();
        for r in 0..nrows {
            if r % block == 0 {
                cols = (0..per_row).map(|_| (next() % ncols) as u32).collect();
                cols.sort_unstable();
                cols.dedup();
            }
            for &c in &cols {
                col.push(c);
                val.push((next() % 1000) as f64 / 250.0 - 2.0);
            }
            row_ptr.push(col.len());
        }
        Csr {
            nrows,
            ncols,
            row_ptr,
            col,
            val,
        }
    }

    #[test]
    fn grouped_storage_galerkin_and_transpose_match_csr() {
        let a = random_csr(60, 60, 7, 3, 3);
        let p = random_csr(60, 12, 4, 5, 3);
        let pg = Grouped::from_rows(&p);
        assert!(pg.groups() <= 20 && pg.nnz() == p.nnz());
        // the reference in f64 from the f32-rounded prolongator
        let p32 = Csr {
            val: p.val.iter().map(|&v| v as f32 as f64).collect(),
            ..p.clone()
        };
        let reference = p32.transpose().mul(&a.mul(&p32));
        let rg = pg.transpose();
        assert_eq!(rg.nrows, 12);
        let p32t = p32.transpose();
        for i in 0..12 {
            let (c, v) = rg.row(i);
            let (c2, v2) = p32t.row(i);
            assert_eq!(c, c2);
            v.iter()
                .zip(v2)
                .for_each(|(x, y)| assert_eq!(*x as f64, *y));
        }
        let ac = galerkin(&rg, &a, &pg);
        assert_eq!(ac.nrows, 12);
        let x: Vec<f64> = (0..12).map(|i| (i as f64 * 0.37).sin()).collect();
        let (mut y1, mut y2) = (vec![0.0; 12], vec![0.0; 12]);
        ac.mul_vec(&x, &mut y1);
        reference.mul_vec(&x, &mut y2);
        for (u, w) in y1.iter().zip(&y2) {
            assert!((u - w).abs() <= 1e-6 * w.abs().max(1.0), "{u} vs {w}");
        }
        for i in 0..12 {
            assert_eq!(ac.row(i).0, reference.row(i).0);
        }
        // the transposed product, and the transpose grouped as asked: the random
        // pattern falls back to the plain transpose
        let xf: Vec<f64> = (0..60).map(|i| (i as f64 * 0.11).cos()).collect();
        let (mut t1, mut t2) = (vec![0.0; 12], vec![0.0; 12]);
        pg.mul_transpose_vec(&xf, &mut t1);
        rg.mul_vec(&xf, &mut t2);
        for (u, w) in t1.iter().zip(&t2) {
            assert!((u - w).abs() <= 1e-12 * w.abs().max(1.0));
        }
        let group_of: Vec<u32> = (0..12).map(|c| c / 3).collect();
        let tg = pg.transpose_grouped(&group_of);
        for i in 0..12 {
            assert_eq!(tg.row(i), rg.row(i));
        }
    }

    #[test]
    fn a_prolongator_with_whole_aggregates_transposes_in_place() {
        // rows hold whole groups of 3 columns: the grouped transpose applies
        let mut p = Csr {
            nrows: 9,
            ncols: 6,
            row_ptr: vec![0],
            ..Default::default()
        };
        for r in 0..9usize {
            let groups: &[u32] = if r % 3 == 0 { &[0, 1] } else { &[r as u32 % 2] };
            for &g in groups {
                for m in 0..3 {
                    p.col.push(3 * g + m);
                    p.val.push((r * 7 + m as usize) as f64 * 0.25);
                }
            }
            p.row_ptr.push(p.col.len());
        }
        let pg = Grouped::from_rows(&p);
        let group_of = vec![0, 0, 0, 1, 1, 1];
        let t = pg.transpose_in(&group_of).expect("whole aggregates");
        assert_eq!(t.groups(), 2);
        let plain = pg.transpose();
        for i in 0..6 {
            assert_eq!(t.row(i), plain.row(i));
        }
    }
}
