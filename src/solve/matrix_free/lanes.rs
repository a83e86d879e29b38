//! Four nodes at once, one in each lane of an AVX2 register: the interior of
//! a lattice, where consecutive nodes share their pattern of ends and have
//! every component free, so that their rows and each neighbour's are 12
//! consecutive values. Those are loaded as three registers and transposed
//! to x, y and z of the four nodes (three lane-crossing permutes, two blends
//! and a shuffle), and the forces transposed back. Each node's sums are those
//! of the one-node kernels, in their order, with no fused multiply-add: the
//! same bits on any machine, with or without AVX2. Hand-written with
//! intrinsics: the compiler's own packing of the same loop went through the
//! stack (a store of two halves then a load of the whole, which stalls), and
//! was 3 times slower than this.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use super::{exact, load_at, End};

/// Nodes computed side by side.
pub const LANES: usize = 4;

/// Whether this CPU runs the kernels here.
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// How a chunk's nodes are computed, in order.
pub enum Step<T> {
    /// Nodes first..first + LANES side by side, with the group's ends; its
    /// first `done` nodes were computed by earlier steps (a run's last group
    /// overlaps the one before it, with the same values).
    Lanes { first: usize, done: usize, ends: T },
    /// One node alone.
    One(usize),
}

/// Walks `nodes` in order, in groups of LANES where `group(v)` gives the
/// ends shared by v..v + LANES: a run of one pattern whose length is no
/// multiple of LANES ends with a group that steps back over nodes already
/// computed, so only the nodes of short runs (a row's first and last) go
/// alone.
#[inline(always)]
pub fn walk<T>(
    nodes: std::ops::Range<usize>,
    group: impl Fn(usize) -> Option<T>,
    mut step: impl FnMut(Step<T>),
) {
    let mut v = nodes.start;
    while v < nodes.end {
        let back = (0..LANES)
            .take_while(|&s| v >= nodes.start + s)
            .find_map(|s| group(v - s).map(|ends| (s, ends)));
        match back {
            Some((done, ends)) => {
                step(Step::Lanes {
                    first: v - done,
                    done,
                    ends,
                });
                v += LANES - done;
            }
            None => {
                step(Step::One(v));
                v += 1;
            }
        }
    }
}

/// Nodes of 0..n that `walk` computes side by side.
#[cfg(test)]
pub fn count<T>(n: usize, group: impl Fn(usize) -> Option<T>) -> usize {
    let mut count = 0;
    walk(0..n, group, |step| {
        if let Step::Lanes { done, .. } = step {
            count += LANES - done;
        }
    });
    count
}

/// x, y and z of four nodes whose 12 components are `p[0..12]`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn transpose_in(p: &[f64]) -> [__m256d; 3] {
    debug_assert!(p.len() >= 12);
    let a = _mm256_loadu_pd(p.as_ptr()); // x0 y0 z0 x1
    let b = _mm256_loadu_pd(p.as_ptr().add(4)); // y1 z1 x2 y2
    let c = _mm256_loadu_pd(p.as_ptr().add(8)); // z2 x3 y3 z3
    let p0 = _mm256_permute2f128_pd::<0x30>(a, b); // x0 y0 x2 y2
    let q0 = _mm256_permute2f128_pd::<0x21>(a, c); // z0 x1 z2 x3
    let r0 = _mm256_permute2f128_pd::<0x30>(b, c); // y1 z1 y3 z3
    [
        _mm256_blend_pd::<0b1010>(p0, q0),
        _mm256_shuffle_pd::<0b0101>(p0, r0),
        _mm256_blend_pd::<0b1010>(q0, r0),
    ]
}

/// Stores x, y and z of four nodes as their 12 components into `p[0..12]`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn transpose_out(v: [__m256d; 3], p: &mut [f64]) {
    assert!(p.len() >= 12);
    let [x, y, z] = v;
    let p0 = _mm256_shuffle_pd::<0b0000>(x, y); // x0 y0 x2 y2
    let q0 = _mm256_shuffle_pd::<0b1010>(z, x); // z0 x1 z2 x3
    let r0 = _mm256_shuffle_pd::<0b1111>(y, z); // y1 z1 y3 z3
    _mm256_storeu_pd(p.as_mut_ptr(), _mm256_permute2f128_pd::<0x20>(p0, q0));
    _mm256_storeu_pd(
        p.as_mut_ptr().add(4),
        _mm256_permute2f128_pd::<0x30>(r0, p0),
    );
    _mm256_storeu_pd(
        p.as_mut_ptr().add(8),
        _mm256_permute2f128_pd::<0x31>(q0, r0),
    );
}

/// A neighbour's x, y and z in the four lanes: its rows from `bj` on, the
/// lanes' 3 apart (held components 0).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn neighbours(x: &[f64], bj: usize, mask: u8) -> [__m256d; 3] {
    if mask == 7 {
        return transpose_in(&x[bj..bj + 12]);
    }
    let t = [0, 1, 2, 3].map(|l| load_at(x, bj + 3 * l, mask));
    [0, 1, 2].map(|c| _mm256_setr_pd(t[0][c], t[1][c], t[2][c], t[3][c]))
}

/// K x of the four nodes sharing the pattern `ends`, the first's rows from
/// `b` on, written to `out[0..12]` (`SpringOperator::node_force`'s sums).
///
/// # Safety
/// The CPU has AVX2 (`available`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn linear(ends: &[End], table: &[[f64; 4]], x: &[f64], b: usize, out: &mut [f64]) {
    let [xx, xy, xz] = transpose_in(&x[b..b + 12]);
    let (mut fx, mut fy, mut fz) = (
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
    );
    for e in ends {
        let [jx, jy, jz] = neighbours(x, (b as i64 + e.row as i64) as usize, e.mask);
        let [k, n0, n1, n2] = table[e.code as usize];
        let (k, n0, n1, n2) = (
            _mm256_set1_pd(k),
            _mm256_set1_pd(n0),
            _mm256_set1_pd(n1),
            _mm256_set1_pd(n2),
        );
        // k (n0 (xi - xj) + n1 (yi - yj) + n2 (zi - zj)), left to right
        let t = _mm256_add_pd(
            _mm256_mul_pd(n0, _mm256_sub_pd(xx, jx)),
            _mm256_mul_pd(n1, _mm256_sub_pd(xy, jy)),
        );
        let s = _mm256_mul_pd(
            k,
            _mm256_add_pd(t, _mm256_mul_pd(n2, _mm256_sub_pd(xz, jz))),
        );
        fx = _mm256_add_pd(fx, _mm256_mul_pd(s, n0));
        fy = _mm256_add_pd(fy, _mm256_mul_pd(s, n1));
        fz = _mm256_add_pd(fz, _mm256_mul_pd(s, n2));
    }
    transpose_out([fx, fy, fz], out);
}

#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn linear(_: &[End], _: &[[f64; 4]], _: &[f64], _: usize, _: &mut [f64]) {
    unreachable!("no lanes off x86_64 (`available`)")
}

/// The exact springs' internal force of the four nodes sharing the pattern
/// `ends`, the first's rows from `b` on, written to `out[0..12]`, and each
/// node's share of the energy (`exact::spring`'s sums, one square root and
/// one division a lane).
///
/// # Safety
/// The CPU has AVX2 (`available`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn exact(
    ends: &[exact::End],
    table: &[[f64; 6]],
    u: &[f64],
    b: usize,
    out: &mut [f64],
) -> [f64; LANES] {
    let [vx, vy, vz] = transpose_in(&u[b..b + 12]);
    let zero = _mm256_setzero_pd();
    let (mut fx, mut fy, mut fz, mut en) = (zero, zero, zero, zero);
    let (one, two) = (_mm256_set1_pd(1.0), _mm256_set1_pd(2.0));
    for e in ends {
        if e.node == 0 {
            continue; // a spring from v to itself stretches by nothing
        }
        let [wx, wy, wz] = neighbours(u, (b as i64 + e.row as i64) as usize, e.mask);
        let share = _mm256_set1_pd(if e.mask == 0 { 0.5 } else { 0.25 });
        let [k, x, y, z, rest, pre] = table[e.code as usize];
        let s = if e.reversed { -1.0 } else { 1.0 };
        let (rx, ry, rz) = (
            _mm256_set1_pd(s * x),
            _mm256_set1_pd(s * y),
            _mm256_set1_pd(s * z),
        );
        let (k, rest, pre) = (_mm256_set1_pd(k), _mm256_set1_pd(rest), _mm256_set1_pd(pre));
        let (dx, dy, dz) = (
            _mm256_sub_pd(wx, vx),
            _mm256_sub_pd(wy, vy),
            _mm256_sub_pd(wz, vz),
        );
        let (px, py, pz) = (
            _mm256_add_pd(rx, dx),
            _mm256_add_pd(ry, dy),
            _mm256_add_pd(rz, dz),
        );
        let dot = |a: [__m256d; 3], c: [__m256d; 3]| {
            _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(a[0], c[0]), _mm256_mul_pd(a[1], c[1])),
                _mm256_mul_pd(a[2], c[2]),
            )
        };
        let len = _mm256_sqrt_pd(dot([px, py, pz], [px, py, pz]));
        let num = _mm256_add_pd(
            _mm256_add_pd(pre, _mm256_mul_pd(two, dot([rx, ry, rz], [dx, dy, dz]))),
            dot([dx, dy, dz], [dx, dy, dz]),
        );
        let q = _mm256_div_pd(one, _mm256_mul_pd(_mm256_add_pd(len, rest), len));
        let g = _mm256_mul_pd(_mm256_mul_pd(k, num), q);
        let stretch = _mm256_mul_pd(_mm256_mul_pd(num, q), len);
        fx = _mm256_sub_pd(fx, _mm256_mul_pd(g, px));
        fy = _mm256_sub_pd(fy, _mm256_mul_pd(g, py));
        fz = _mm256_sub_pd(fz, _mm256_mul_pd(g, pz));
        let w = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(share, k), stretch), stretch);
        en = _mm256_add_pd(en, w);
    }
    transpose_out([fx, fy, fz], out);
    let mut energy = [0.0; LANES];
    _mm256_storeu_pd(energy.as_mut_ptr(), en);
    energy
}

#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn exact(
    _: &[exact::End],
    _: &[[f64; 6]],
    _: &[f64],
    _: usize,
    _: &mut [f64],
) -> [f64; LANES] {
    unreachable!("no lanes off x86_64 (`available`)")
}
