//! Random sequential addition of hard spheres in 3D for random networks
//! (`random.rs` connects them).
//!
//! RSA runs in the object's bounding box grown by a margin of 2 minL and keeps the
//! nodes inside the object, so the object's faces see bulk statistics (no wall
//! layering), which is what the paper's moving sampling window achieves. Proposals
//! are drawn in a grid of cells of side minL/sqrt3 (at most one node each): a point
//! is uniform in a uniformly chosen *candidate* cell, and cells proven fully covered
//! by the exclusion spheres of their neighbours leave the candidate list; a cell
//! that rejected a proposal is split into eight subcells, of which those proven
//! covered are dropped. Rejected
//! proposals never bias RSA, so restricting proposals to a superset of the free
//! space leaves the statistics exact while keeping the cost linear in N up to close
//! to jamming. Hand-written because no crate does RSA with cell lists.
//!
//! At 10^6 nodes the proposal loop waits on memory, not arithmetic (about 37
//! proposals per placed node, each at a random place of a grid of tens of MB):
//! candidates are 4-byte entries, the next proposal's candidate is guessed from
//! the generator's buffered words and fetched while the current one is tested,
//! and the 5^3 stencil and its occupants are fetched at once. None of it touches
//! the random sequence: the output for a seed is pinned bit for bit by a test.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::random::RandomParams;

pub(crate) fn rsa(
    shape: &Shape,
    p: &RandomParams,
    target: usize,
    ctl: &Control,
) -> Result<Vec<Vec3>> {
    let grid = Grid::new(shape, p.min_distance);
    // a candidate packs a cell (and subcell) index: 4 bytes while 8 per cell and
    // the flag bit fit
    if (grid.cells() as u64) * 8 < 1 << 31 {
        rsa_with::<u32>(shape, p, target, &grid, ctl)
    } else {
        rsa_with::<u64>(shape, p, target, &grid, ctl)
    }
}

/// The RSA grid: cells of side a hair below minL/sqrt3 (two points of one cell
/// are always closer than minL) over the bounding box grown by the margin, and
/// two padding cells on each side so the 5^3 stencil needs no bounds checks.
struct Grid {
    side: f64,
    lo: Vec3,
    dims: [usize; 3],
}

impl Grid {
    const PAD: usize = 2;

    fn new(shape: &Shape, min_d: f64) -> Self {
        let margin = 2.0 * min_d;
        let (blo, bhi) = shape.bounds();
        let side = min_d / 3f64.sqrt() * (1.0 - 1e-9);
        let inner = [0, 1, 2].map(|d| ((bhi[d] - blo[d] + 2.0 * margin) / side).ceil() as usize);
        Grid {
            side,
            lo: [0, 1, 2].map(|d| blo[d] - margin - Self::PAD as f64 * side),
            dims: inner.map(|n| n + 2 * Self::PAD),
        }
    }

    fn cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    fn cell_lo(&self, c: usize) -> Vec3 {
        let x = c % self.dims[0];
        let y = (c / self.dims[0]) % self.dims[1];
        let z = c / (self.dims[0] * self.dims[1]);
        [
            self.lo[0] + x as f64 * self.side,
            self.lo[1] + y as f64 * self.side,
            self.lo[2] + z as f64 * self.side,
        ]
    }
}

/// A candidate: a cell (level 0) or a cell and one of its eight subcells
/// (level 1, index cell * 8 + subcell), and the flag of a subcell whose
/// union-coverage test already failed, in the top bit.
trait Entry: Copy {
    fn pack(v: u64) -> Self;
    fn index(self) -> u64;
    fn tested(self) -> bool;
    fn mark(&mut self);
}

impl Entry for u32 {
    fn pack(v: u64) -> Self {
        v as u32
    }
    fn index(self) -> u64 {
        (self & !(1 << 31)) as u64
    }
    fn tested(self) -> bool {
        self >> 31 != 0
    }
    fn mark(&mut self) {
        *self |= 1 << 31
    }
}

impl Entry for u64 {
    fn pack(v: u64) -> Self {
        v
    }
    fn index(self) -> u64 {
        self & !(1 << 63)
    }
    fn tested(self) -> bool {
        self >> 63 != 0
    }
    fn mark(&mut self) {
        *self |= 1 << 63
    }
}

/// The generator's words, buffered so the next proposal's candidate can be
/// guessed (and fetched from memory) while the current one is tested. Hands out
/// the words of the ChaCha8 stream in order, a u64 as two words low first, as
/// the generator itself does: the draws are the same.
struct Words {
    rng: ChaCha8Rng,
    buf: [u32; 256],
    head: usize,
    tail: usize,
}

impl Words {
    fn new(rng: ChaCha8Rng) -> Self {
        Words {
            rng,
            buf: [0; 256],
            head: 0,
            tail: 0,
        }
    }

    #[inline]
    fn ensure(&mut self, n: usize) {
        if self.tail - self.head < n {
            self.buf.copy_within(self.head..self.tail, 0);
            self.tail -= self.head;
            self.head = 0;
            while self.tail < self.buf.len() {
                self.buf[self.tail] = self.rng.next_u32();
                self.tail += 1;
            }
        }
    }

    /// The k-th word to come, without drawing it.
    #[inline]
    fn peek(&mut self, k: usize) -> u32 {
        self.ensure(k + 1);
        self.buf[self.head + k]
    }
}

impl RngCore for Words {
    #[inline]
    fn next_u32(&mut self) -> u32 {
        self.ensure(1);
        self.head += 1;
        self.buf[self.head - 1]
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        let lo = self.next_u32() as u64;
        let hi = self.next_u32() as u64;
        (hi << 32) | lo
    }

    fn fill_bytes(&mut self, dst: &mut [u8]) {
        rand::rand_core::impls::fill_bytes_via_next(self, dst)
    }
}

/// Ask the memory for the line holding `x` (a hint: no effect on results).
#[inline(always)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint that never faults; nothing is read or written.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(x as *const T as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

fn rsa_with<E: Entry>(
    shape: &Shape,
    p: &RandomParams,
    target: usize,
    grid: &Grid,
    ctl: &Control,
) -> Result<Vec<Vec3>> {
    let min_d = p.min_distance;
    let min2 = min_d * min_d;
    let margin = 2.0 * min_d;
    let (side, dims) = (grid.side, grid.dims);
    let pad = Grid::PAD;
    let ncell = grid.cells();
    // candidate cells: those whose centre lies within the margin of the object
    let half_diag = 0.5 * side * 3f64.sqrt();
    let mut cand: Vec<E> = Vec::new();
    for z in pad..dims[2] - pad {
        for y in pad..dims[1] - pad {
            for x in pad..dims[0] - pad {
                let c = (z * dims[1] + y) * dims[0] + x;
                let l = grid.cell_lo(c);
                let centre = [l[0] + 0.5 * side, l[1] + 0.5 * side, l[2] + 0.5 * side];
                if shape.signed_distance(&centre) <= margin - half_diag {
                    cand.push(E::pack(c as u64));
                }
            }
        }
    }
    // the 124 neighbour cells, nearest first so conflicts are found early
    let mut stencil: Vec<(i64, isize)> = Vec::with_capacity(124);
    for dz in -2i64..=2 {
        for dy in -2i64..=2 {
            for dx in -2i64..=2 {
                if (dx, dy, dz) != (0, 0, 0) {
                    let off = dx + dims[0] as i64 * (dy + dims[1] as i64 * dz);
                    stencil.push((dx * dx + dy * dy + dz * dz, off as isize));
                }
            }
        }
    }
    stencil.sort();
    let stencil: Vec<isize> = stencil.into_iter().map(|(_, o)| o).collect();
    // the first cell of each of the stencil's 25 rows of 5, to prefetch them
    let rows: Vec<isize> = (-2isize..=2)
        .flat_map(|dz| (-2isize..=2).map(move |dy| (dz, dy)))
        .map(|(dz, dy)| -2 + dims[0] as isize * (dy + dims[1] as isize * dz))
        .collect();

    let mut occupant = vec![u32::MAX; ncell];
    // candidates at two levels: whole cells (level 0, the list `cand`) and the
    // 2^3 subcells of cells that failed once (level 1; 4^3 measured slower: the
    // refinement tests cost more than the finer subcells save); sampling is
    // uniform by volume.
    let mut levels: [Vec<E>; 2] = [cand, Vec::new()];
    const WEIGHT: [usize; 2] = [8, 1];
    const BITS: [u32; 2] = [0, 3];
    let sides = [side, side / 2.0];
    let entry_box = |level: usize, e: u64| -> (usize, Vec3) {
        let c = (e >> BITS[level]) as usize;
        let mut l = grid.cell_lo(c);
        if level == 1 {
            let b = (e & 7) as usize;
            let q = sides[1];
            l = [
                l[0] + (b & 1) as f64 * q,
                l[1] + ((b >> 1) & 1) as f64 * q,
                l[2] + (b >> 2) as f64 * q,
            ];
        }
        (c, l)
    };
    let mut pts: Vec<Vec3> = Vec::with_capacity(target + target / 2);
    let mut inside = 0usize;
    let mut rng = Words::new(ChaCha8Rng::seed_from_u64(p.seed));
    let mut neigh: Vec<Vec3> = Vec::with_capacity(124);
    // the occupants of the stencil, nearest first
    let mut ids = [0u32; 124];
    let mut failures_in_a_row = 0usize;
    let mut proposals = 0u64;
    while inside < target {
        proposals += 1;
        if proposals.is_multiple_of(65536) {
            ctl.check()?;
            ctl.stage("build", 0.5 * inside as f64 / target as f64);
        }
        let total: usize = (0..2).map(|l| WEIGHT[l] * levels[l].len()).sum();
        let entries: usize = levels.iter().map(|l| l.len()).sum();
        if total == 0 || failures_in_a_row > 1_000_000 + 20 * entries {
            return Err(Error::invalid(
                p.count_field(),
                format!(
                    "random sequential addition jammed: only {inside} of the {target} requested nodes fit in the object with min_distance {min_d}; ask for at most {inside}"
                ),
            ));
        }
        let mut r = rng.random_range(0..total);
        let mut level = 0;
        while r >= WEIGHT[level] * levels[level].len() {
            r -= WEIGHT[level] * levels[level].len();
            level += 1;
        }
        let slot = r / WEIGHT[level];
        let entry = levels[level][slot];
        let (c, blo) = entry_box(level, entry.index());
        // the whole stencil at once, rather than line by line as the scan finds it
        for &o in &rows {
            let row = &occupant[(c as isize + o) as usize..(c as isize + o + 5) as usize];
            prefetch(&row[0]);
            prefetch(&row[4]);
        }
        if occupant[c] != u32::MAX {
            // part of a cell filled since it was refined
            levels[level].swap_remove(slot);
            failures_in_a_row += 1;
            continue;
        }
        let w = sides[level];
        let x = [
            blo[0] + rng.random::<f64>() * w,
            blo[1] + rng.random::<f64>() * w,
            blo[2] + rng.random::<f64>() * w,
        ];
        // the next proposal's candidate, if this one changes no list: most do
        // not, so fetch it while this one is tested
        if total <= u32::MAX as usize {
            let r = ((rng.peek(0) as u64 * total as u64) >> 32) as usize;
            let next = if r < WEIGHT[0] * levels[0].len() {
                levels[0].get(r / WEIGHT[0])
            } else {
                levels[1].get(r - WEIGHT[0] * levels[0].len())
            };
            if let Some(e) = next {
                prefetch(e);
            }
        }
        let mut n = 0;
        for &o in &stencil {
            let q = occupant[(c as isize + o) as usize];
            ids[n] = q;
            n += (q != u32::MAX) as usize;
        }
        for &q in &ids[..n] {
            prefetch(&pts[q as usize]);
        }
        // nearest first; remember who is in the way
        let mut blocker = u32::MAX;
        for &q in &ids[..n] {
            let y = &pts[q as usize];
            if (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2) < min2 {
                blocker = q;
                break;
            }
        }
        if blocker == u32::MAX {
            occupant[c] = pts.len() as u32;
            pts.push(x);
            if shape.contains(&x) {
                inside += 1;
            }
            levels[level].swap_remove(slot);
            failures_in_a_row = 0;
            continue;
        }
        failures_in_a_row += 1;
        if level > 0
            && covered(
                &blo,
                w,
                0,
                std::slice::from_ref(&pts[blocker as usize]),
                min2,
            )
        {
            levels[level].swap_remove(slot);
            continue;
        }
        if level == 1 && entry.tested() {
            continue;
        }
        // the spheres reaching into the box (nearest point closer than minL, with
        // a margin far above rounding): the others cannot hold any part of it, so
        // leaving them out changes no answer
        let reach = min2 * (1.0 + 1e-9);
        neigh.clear();
        for &q in &ids[..n] {
            let y = pts[q as usize];
            let mut d2 = 0.0;
            for d in 0..3 {
                let near = (blo[d] - y[d]).max(y[d] - blo[d] - w).max(0.0);
                d2 += near * near;
            }
            if d2 < reach {
                neigh.push(y);
            }
        }
        if level == 0 {
            // refine into the subcells not proven covered
            levels[0].swap_remove(slot);
            for k in 0..8u64 {
                let child = (entry.index() << 3) | k;
                let (_, klo) = entry_box(1, child);
                if !covered(&klo, sides[1], 0, &neigh, min2) {
                    levels[1].push(E::pack(child));
                }
            }
        } else if covered(&blo, w, 2, &neigh, min2) {
            levels[1].swap_remove(slot);
        } else {
            levels[1][slot].mark();
        }
    }
    Ok(pts)
}

/// Is the box [lo, lo + side]^3 inside the union of the exclusion spheres? Proven
/// by one sphere holding the whole box, or recursively all eight halves.
fn covered(lo: &Vec3, side: f64, depth: u32, centres: &[Vec3], r2: f64) -> bool {
    let one = centres.iter().any(|q| {
        let mut d2 = 0.0;
        for d in 0..3 {
            let far = (q[d] - lo[d]).abs().max((q[d] - lo[d] - side).abs());
            d2 += far * far;
        }
        d2 < r2
    });
    if one {
        return true;
    }
    if depth == 0 {
        return false;
    }
    let h = 0.5 * side;
    (0..8).all(|k| {
        let sub = [
            lo[0] + h * (k & 1) as f64,
            lo[1] + h * ((k >> 1) & 1) as f64,
            lo[2] + h * ((k >> 2) & 1) as f64,
        ];
        covered(&sub, h, depth - 1, centres, r2)
    })
}
