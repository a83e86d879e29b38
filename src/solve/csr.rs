//! Compressed sparse row matrices with u32 column indices (every system here has
//! fewer than 2^32 unknowns), the products the solvers need, and a transpose.
//! Hand-written because the solvers need exactly this layout for a parallel SpMV,
//! Gustavson products for the multigrid triple product, and in-place value refill.

use rayon::prelude::*;

use crate::solve::amg::grouped::Rows;

/// Values are f64 by default; the multigrid hierarchy keeps its prolongators
/// and coarse operators as `Csr<f32>` (half the value storage), applied to f64
/// vectors with f64 accumulation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Csr<T = f64> {
    pub nrows: usize,
    pub ncols: usize,
    /// Row r holds `col[row_ptr[r]..row_ptr[r + 1]]`, sorted.
    pub row_ptr: Vec<usize>,
    pub col: Vec<u32>,
    pub val: Vec<T>,
}

impl<T: Copy + Into<f64> + Send + Sync> Csr<T> {
    pub fn nnz(&self) -> usize {
        self.col.len()
    }

    pub fn row(&self, r: usize) -> (&[u32], &[T]) {
        let (a, b) = (self.row_ptr[r], self.row_ptr[r + 1]);
        (&self.col[a..b], &self.val[a..b])
    }

    /// y = A x, rows in parallel, accumulated in f64.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(4096).enumerate().for_each(|(chunk, ys)| {
            let r0 = chunk * 4096;
            for (k, yr) in ys.iter_mut().enumerate() {
                let r = r0 + k;
                let (a, b) = (self.row_ptr[r], self.row_ptr[r + 1]);
                let mut s = 0.0;
                for p in a..b {
                    s += self.val[p].into() * x[self.col[p] as usize];
                }
                *yr = s;
            }
        });
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.row_ptr.len() * 8 + self.col.len() * 4 + self.val.len() * std::mem::size_of::<T>()
    }
}

impl Csr {
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows)
            .map(|r| {
                let (c, v) = self.row(r);
                c.iter()
                    .position(|&j| j as usize == r)
                    .map(|p| v[p])
                    .unwrap_or(0.0)
            })
            .collect()
    }

    pub fn transpose(&self) -> Csr {
        crate::solve::amg::grouped::transpose(self)
    }

    /// C = A B (Gustavson, rows of C in parallel, sorted columns). Two passes:
    /// the row lengths first, then the values straight into the final arrays,
    /// so no intermediate copy of C is ever held.
    pub fn mul(&self, b: &Csr) -> Csr {
        product(self, b)
    }
}

/// C = A B for any row storage A (see `Csr::mul`).
pub fn product<A: Rows>(a: &A, b: &Csr) -> Csr {
    assert_eq!(a.ncols(), b.nrows);
    const CHUNK: usize = 2048;
    let nchunks = a.nrows().div_ceil(CHUNK);
    // pass 1: row lengths
    let lens: Vec<Vec<usize>> = (0..nchunks)
        .into_par_iter()
        .map(|k| {
            let (r0, r1) = (k * CHUNK, ((k + 1) * CHUNK).min(a.nrows()));
            let mut mark = vec![u32::MAX; b.ncols];
            (r0..r1)
                .map(|r| {
                    let mut n = 0;
                    for &kk in a.row(r).0 {
                        for &c in b.row(kk as usize).0 {
                            if mark[c as usize] != r as u32 {
                                mark[c as usize] = r as u32;
                                n += 1;
                            }
                        }
                    }
                    n
                })
                .collect()
        })
        .collect();
    let mut row_ptr = Vec::with_capacity(a.nrows() + 1);
    row_ptr.push(0usize);
    for l in lens.iter().flatten() {
        row_ptr.push(row_ptr.last().unwrap() + l);
    }
    let nnz = *row_ptr.last().unwrap();
    let mut col = vec![0u32; nnz];
    let mut val = vec![0.0f64; nnz];
    // pass 2: each chunk fills its own slice of the output
    let mut parts: Vec<(usize, &mut [u32], &mut [f64])> = Vec::with_capacity(nchunks);
    let (mut crest, mut vrest) = (&mut col[..], &mut val[..]);
    for k in 0..nchunks {
        let (r0, r1) = (k * CHUNK, ((k + 1) * CHUNK).min(a.nrows()));
        let n = row_ptr[r1] - row_ptr[r0];
        let (c, cr) = crest.split_at_mut(n);
        let (v, vr) = vrest.split_at_mut(n);
        parts.push((k, c, v));
        crest = cr;
        vrest = vr;
    }
    parts.into_par_iter().for_each(|(k, cs, vs)| {
        let (r0, r1) = (k * CHUNK, ((k + 1) * CHUNK).min(a.nrows()));
        let mut acc = vec![0.0f64; b.ncols];
        let mut mark = vec![u32::MAX; b.ncols];
        let mut touched: Vec<u32> = Vec::new();
        let base = row_ptr[r0];
        for r in r0..r1 {
            touched.clear();
            let (ac, av) = a.row(r);
            for (&kk, &x) in ac.iter().zip(av) {
                let (bc, bv) = b.row(kk as usize);
                for (&c, &y) in bc.iter().zip(bv) {
                    if mark[c as usize] != r as u32 {
                        mark[c as usize] = r as u32;
                        acc[c as usize] = 0.0;
                        touched.push(c);
                    }
                    acc[c as usize] += x.into() * y;
                }
            }
            touched.sort_unstable();
            let off = row_ptr[r] - base;
            for (t, &c) in touched.iter().enumerate() {
                cs[off + t] = c;
                vs[off + t] = acc[c as usize];
            }
        }
    });
    Csr {
        nrows: a.nrows(),
        ncols: b.ncols,
        row_ptr,
        col,
        val,
    }
}

/// `s` cut into consecutive pieces of the given lengths: the disjoint output
/// ranges that parallel chunks of rows (or groups, or nodes) write.
pub fn split_lengths<T>(s: &mut [T], lens: impl IntoIterator<Item = usize>) -> Vec<&mut [T]> {
    let mut rest = s;
    let mut out = Vec::new();
    for len in lens {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(len);
        out.push(head);
        rest = tail;
    }
    out
}

/// The ranges 0..size, size..2 size, ... covering 0..n.
pub fn chunk_ranges(n: usize, size: usize) -> Vec<std::ops::Range<usize>> {
    (0..n)
        .step_by(size.max(1))
        .map(|a| a..(a + size).min(n))
        .collect()
}

/// Chunked in parallel, the chunk sums added in order: the same bits whatever
/// the thread count or scheduling (a rayon `sum` reduces in a tree whose shape
/// depends on work stealing).
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(8192)
        .zip(b.par_chunks(8192))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    parts.iter().sum()
}

pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// y += alpha x
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(8192)
        .zip(x.par_chunks(8192))
        .for_each(|(ys, xs)| ys.iter_mut().zip(xs).for_each(|(y, x)| *y += alpha * x));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Csr {
        // [[2, 1, 0], [0, 3, 4]]
        Csr {
            nrows: 2,
            ncols: 3,
            row_ptr: vec![0, 2, 4],
            col: vec![0, 1, 1, 2],
            val: vec![2.0, 1.0, 3.0, 4.0],
        }
    }

    #[test]
    fn products_and_transpose() {
        let a = small();
        let mut y = vec![0.0; 2];
        a.mul_vec(&[1.0, 1.0, 1.0], &mut y);
        assert_eq!(y, vec![3.0, 7.0]);
        let at = a.transpose();
        assert_eq!(at.nrows, 3);
        let ata = at.mul(&a);
        // A^T A = [[4, 2, 0], [2, 10, 12], [0, 12, 16]]
        assert_eq!(ata.row_ptr, vec![0, 2, 5, 7]);
        assert_eq!(ata.val, vec![4.0, 2.0, 2.0, 10.0, 12.0, 12.0, 16.0]);
    }
}
