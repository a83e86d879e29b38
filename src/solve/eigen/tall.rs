//! Products of tall blocks (n x k, n up to millions, k tens of columns) for
//! LOBPCG: Gram matrices A^T W B and combinations S C with a small C, in
//! parallel over fixed chunks of rows whose partial sums are added in
//! order (the same bits whatever the thread count).
//!
//! Hand-written, not faer's matmul: on a 10^5-node bar (n = 318 000, k = 42)
//! faer's products took 3 to 13 s per LOBPCG iteration for about 10^9 flops
//! (its kernels are tuned for large square-ish products, not for an inner
//! dimension of 10^5 behind a 42 x 42 result), where a pass over the rows in
//! chunks that stay in cache takes a fraction of a second.

use faer::Mat;
use rayon::prelude::*;

/// Rows per chunk: a chunk of two 42-column blocks stays within L2.
const ROWS: usize = 1024;

/// A^T W B (W diagonal, or the identity for None): a.ncols() x b.ncols().
pub fn gram(a: &Mat<f64>, b: &Mat<f64>, w: Option<&[f64]>) -> Mat<f64> {
    let (n, p, q) = (a.nrows(), a.ncols(), b.ncols());
    assert_eq!(b.nrows(), n);
    let parts: Vec<Vec<f64>> = (0..n.div_ceil(ROWS))
        .into_par_iter()
        .map(|c| {
            let rows = c * ROWS..((c + 1) * ROWS).min(n);
            let mut acc = vec![0.0; p * q];
            let mut wb = vec![0.0; rows.len()];
            for j in 0..q {
                let bj = &b.col_as_slice(j)[rows.clone()];
                match w {
                    Some(w) => {
                        for ((x, b), w) in wb.iter_mut().zip(bj).zip(&w[rows.clone()]) {
                            *x = b * w;
                        }
                    }
                    None => wb.copy_from_slice(bj),
                }
                for i in 0..p {
                    let ai = &a.col_as_slice(i)[rows.clone()];
                    acc[j * p + i] = dot(ai, &wb);
                }
            }
            acc
        })
        .collect();
    let mut g = Mat::<f64>::zeros(p, q);
    for part in parts {
        for j in 0..q {
            for i in 0..p {
                g[(i, j)] += part[j * p + i];
            }
        }
    }
    g
}

/// S C: s.nrows() x c.ncols().
pub fn times(s: &Mat<f64>, c: &Mat<f64>) -> Mat<f64> {
    let (n, m, k) = (s.nrows(), s.ncols(), c.ncols());
    assert_eq!(c.nrows(), m);
    let mut out = Mat::<f64>::zeros(n, k);
    if n == 0 || k == 0 {
        return out;
    }
    // each chunk's rows of every output column, row chunk by row chunk
    let parts: Vec<Vec<f64>> = (0..n.div_ceil(ROWS))
        .into_par_iter()
        .map(|q| {
            let rows = q * ROWS..((q + 1) * ROWS).min(n);
            let len = rows.len();
            let mut acc = vec![0.0; len * k];
            for j in 0..k {
                let out = &mut acc[j * len..(j + 1) * len];
                for i in 0..m {
                    let cij = c[(i, j)];
                    if cij == 0.0 {
                        continue;
                    }
                    for (o, x) in out.iter_mut().zip(&s.col_as_slice(i)[rows.clone()]) {
                        *o += cij * x;
                    }
                }
            }
            acc
        })
        .collect();
    for (q, part) in parts.iter().enumerate() {
        let r0 = q * ROWS;
        let len = part.len() / k;
        for j in 0..k {
            out.col_as_slice_mut(j)[r0..r0 + len].copy_from_slice(&part[j * len..(j + 1) * len]);
        }
    }
    out
}

/// a -= b, column by column.
pub fn sub_assign(a: &mut Mat<f64>, b: &Mat<f64>) {
    for j in 0..a.ncols() {
        a.col_as_slice_mut(j)
            .par_iter_mut()
            .zip(b.col_as_slice(j).par_iter())
            .for_each(|(x, y)| *x -= y);
    }
}

/// A dot product in four partial sums (vectorises; a fixed order).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            s[l] += x[l] * y[l];
        }
    }
    let mut t = (s[0] + s[1]) + (s[2] + s[3]);
    for (x, y) in ra.iter().zip(rb) {
        t += x * y;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(n: usize, k: usize, seed: usize) -> Mat<f64> {
        Mat::from_fn(n, k, |i, j| {
            (((i * 31 + j * 17 + seed) * 7919) % 1009) as f64 / 1009.0 - 0.5
        })
    }

    #[test]
    fn the_tall_products_are_faers() {
        let n = 3000; // three chunks, the last one short
        let (a, b) = (block(n, 5, 1), block(n, 7, 2));
        let w: Vec<f64> = (0..n).map(|i| 1.0 + (i % 3) as f64).collect();
        let wb = Mat::from_fn(n, 7, |i, j| w[i] * b[(i, j)]);
        let expected: Mat<f64> = a.transpose() * &wb;
        let g = gram(&a, &b, Some(&w));
        let c = block(5, 3, 3);
        let expected_sc: Mat<f64> = &a * &c;
        let sc = times(&a, &c);
        for i in 0..5 {
            for j in 0..7 {
                assert!((g[(i, j)] - expected[(i, j)]).abs() <= 1e-10 * n as f64);
            }
        }
        for i in 0..n {
            for j in 0..3 {
                assert!((sc[(i, j)] - expected_sc[(i, j)]).abs() <= 1e-12);
            }
        }
        let mut d = sc.clone();
        sub_assign(&mut d, &sc);
        assert!((0..3).all(|j| d.col_as_slice(j).iter().all(|&x| x == 0.0)));
    }
}
