//! The grid random sequential addition runs on (`random_space.rs` drives it):
//! cells of side minL/sqrt3 holding at most one point each, listed by tiles
//! through their keys, with a bitmap of the occupied cells, and the tests a
//! proposal makes against the points placed so far: is a point in the way, and
//! what does the rejection prove about the box it was drawn in (filled,
//! covered by the exclusion spheres, to be split into subcells).

use crate::geometry::{Shape, Vec3};

/// The RSA grid: cells of side a hair below minL/sqrt3 (two points of one cell
/// are always closer than minL) over the bounding box grown by the margin, and
/// two padding cells on each side so the 5^3 stencil needs no bounds checks.
pub(super) struct Grid {
    pub(super) side: f64,
    pub(super) lo: Vec3,
    pub(super) dims: [usize; 3],
}

impl Grid {
    pub(super) const PAD: usize = 2;

    pub(super) fn new(shape: &Shape, min_d: f64) -> Self {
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

    /// Cells are listed by tiles of TILE^3 (a tile's cells together, in
    /// row order inside it), so a stretch of a candidate list is a compact
    /// patch of the grid whose neighbourhood stays in cache. A key holds a
    /// cell's tile coordinates and its place in the tile as bit fields, so it
    /// is decoded with shifts.
    pub(super) const TILE_BITS: u32 = 4;

    /// The bits of each tile coordinate.
    fn tile_bits(&self) -> [u32; 3] {
        self.dims.map(|n| {
            n.div_ceil(1 << Self::TILE_BITS)
                .next_power_of_two()
                .trailing_zeros()
        })
    }

    /// The range of the keys.
    pub(super) fn keys(&self) -> usize {
        let b = self.tile_bits();
        1 << (b[0] + b[1] + b[2] + 3 * Self::TILE_BITS)
    }

    /// A cell's key: its tile (z, y, x), then its place in the tile (z, y, x).
    #[cfg(test)]
    fn key(&self, x: usize, y: usize, z: usize) -> u64 {
        let (b, t) = (self.tile_bits(), Self::TILE_BITS);
        let m = (1 << t) - 1;
        let tile = ((z >> t) << (b[0] + b[1])) | ((y >> t) << b[0]) | (x >> t);
        ((tile as u64) << (3 * t)) | (((z & m) << (2 * t)) | ((y & m) << t) | (x & m)) as u64
    }

    /// The grid coordinates of a key.
    #[inline]
    pub(super) fn coords(&self, key: u64) -> [usize; 3] {
        let (b, t) = (self.tile_bits(), Self::TILE_BITS);
        let m = (1u64 << t) - 1;
        let tile = key >> (3 * t);
        let x = ((tile & ((1 << b[0]) - 1)) << t) | (key & m);
        let y = (((tile >> b[0]) & ((1 << b[1]) - 1)) << t) | ((key >> t) & m);
        let z = ((tile >> (b[0] + b[1])) << t) | ((key >> (2 * t)) & m);
        [x as usize, y as usize, z as usize]
    }

    pub(super) fn cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub(super) fn cell_lo(&self, c: usize) -> Vec3 {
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

/// A candidate's fate in a batch, as `priority << 8 | subcells`: the highest
/// priority any of its proposals proved wins, so the fate does not depend on
/// the order the proposals are tested in.
pub(super) const KEEP: u16 = 0;
/// The subcell failed the finer coverage test: kept, flagged so the test is
/// not repeated.
pub(super) const MARK: u16 = 1 << 8;
/// The cell is replaced by its subcells not proven covered (low byte, bit k:
/// subcell k).
pub(super) const REFINE: u16 = 2 << 8;
/// Filled (its cell holds a point) or covered.
pub(super) const REMOVE: u16 = 3 << 8;

/// The cells a point within minL of a point of a cell can lie in: the 5^3
/// block around it, as 25 rows of 5 cells (the offset of each row's first
/// cell in the grid's cell array).
pub(super) fn rows(dims: [usize; 3]) -> [(isize, u32); 25] {
    let mut rows = [(0isize, 31u32); 25];
    for dz in -2isize..=2 {
        for dy in -2isize..=2 {
            rows[((dz + 2) * 5 + dy + 2) as usize].0 =
                -2 + dims[0] as isize * (dy + dims[1] as isize * dz);
        }
    }
    rows
}

/// See [`Space::octant_rows`]. Distances in cell sides: from a point of the
/// lower half of a cell, the cells at offsets -2..=2 along an axis are at
/// least 1, 0, 0, 1/2 and 3/2 away (mirrored for the upper half); minL is
/// sqrt 3 sides.
pub(super) fn octant_rows(dims: [usize; 3]) -> [Vec<(isize, u32)>; 8] {
    let gap = |d: isize, upper: bool| -> f64 {
        let d = if upper { -d } else { d };
        [1.0, 0.0, 0.0, 0.5, 1.5][(d + 2) as usize]
    };
    std::array::from_fn(|oct| {
        let up = [oct & 1 != 0, oct & 2 != 0, oct & 4 != 0];
        let mut rows: Vec<(f64, isize, u32)> = Vec::new();
        for dz in -2isize..=2 {
            for dy in -2isize..=2 {
                let gyz = gap(dy, up[1]).powi(2) + gap(dz, up[2]).powi(2);
                let mut mask = 0u32;
                let mut nearest = f64::INFINITY;
                for dx in -2isize..=2 {
                    let g = gyz + gap(dx, up[0]).powi(2);
                    // a hair of margin: the test itself is exact
                    if g < 3.0 * (1.0 + 1e-6) {
                        mask |= 1 << (dx + 2);
                        nearest = nearest.min(g);
                    }
                }
                if mask != 0 {
                    let o = -2 + dims[0] as isize * (dy + dims[1] as isize * dz);
                    rows.push((nearest, o, mask));
                }
            }
        }
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        rows.into_iter().map(|(_, o, m)| (o, m)).collect()
    })
}

/// The RSA state a batch reads: the points by cell, and which cells hold one.
pub(super) struct Space<'a> {
    pub(super) grid: &'a Grid,
    /// The coordinates of each cell's point (meaningless where `occupied` has
    /// no bit).
    pub(super) cellpos: Vec<Vec3>,
    /// One bit per cell: does it hold a point?
    pub(super) occupied: Vec<u64>,
    /// The 25 rows with the mask of all five cells, in the same form as
    /// `octant_rows`.
    pub(super) rows: [(isize, u32); 25],
    /// For each octant of a cell, the rows of five cells a point within minL
    /// of a point of the octant can lie in, nearest first, with the mask of
    /// the row's cells that can.
    pub(super) octant_rows: [Vec<(isize, u32)>; 8],
    pub(super) min2: f64,
    pub(super) sides: [f64; 2],
}

impl Space<'_> {
    /// The cell and lower corner of a candidate: a cell (level 0, its key) or a
    /// cell and one of its eight subcells (level 1, key * 8 + subcell).
    #[inline]
    pub(super) fn entry_box(&self, level: usize, e: u64) -> (usize, Vec3, Vec3) {
        let g = self.grid;
        let [x, y, z] = g.coords(e >> (3 * level));
        let c = (z * g.dims[1] + y) * g.dims[0] + x;
        let cell = [
            g.lo[0] + x as f64 * g.side,
            g.lo[1] + y as f64 * g.side,
            g.lo[2] + z as f64 * g.side,
        ];
        let mut l = cell;
        if level == 1 {
            let b = (e & 7) as usize;
            let q = self.sides[1];
            l = [
                l[0] + (b & 1) as f64 * q,
                l[1] + ((b >> 1) & 1) as f64 * q,
                l[2] + (b >> 2) as f64 * q,
            ];
        }
        (c, cell, l)
    }

    #[inline]
    pub(super) fn is_occupied(&self, c: usize) -> bool {
        self.occupied[c >> 6] >> (c & 63) & 1 != 0
    }

    /// Ask the memory for the cells nearest to cell `c` (a hint).
    #[inline]
    pub(super) fn prefetch_around(&self, c: usize) {
        let (dx, dxy) = (self.grid.dims[0], self.grid.dims[0] * self.grid.dims[1]);
        prefetch(&self.occupied[c >> 6]);
        for o in [c - 2, c + 2, c - dx, c + dx, c - dxy, c + dxy] {
            prefetch(&self.cellpos[o]);
        }
    }

    /// Ask the memory for all the 5^3 cells around cell `c` (a hint).
    #[inline]
    pub(super) fn prefetch_block(&self, c: usize) {
        for &(o, _) in &self.rows {
            let first = (c as isize + o) as usize;
            prefetch(&self.cellpos[first]);
            prefetch(&self.cellpos[first + 4]);
        }
    }

    pub(super) fn place(&mut self, c: usize, x: Vec3) {
        self.cellpos[c] = x;
        self.occupied[c >> 6] |= 1 << (c & 63);
    }

    /// The occupied cells among those of `mask` in the row of five that
    /// starts at cell `first`, as bits: one bitmap word pair read.
    #[inline]
    fn row_bits(&self, first: usize, mask: u32) -> u32 {
        let (w, sh) = (first >> 6, first & 63);
        let pair = self.occupied[w] as u128 | (self.occupied[w + 1] as u128) << 64;
        (pair >> sh) as u32 & mask
    }

    /// The points of the given rows' cells around cell `c` (offsets and
    /// masks, as `rows` and `octant_rows` hold them), into `out`; their
    /// number. Reads only the occupied cells' coordinates.
    #[inline]
    fn gather(&self, c: usize, rows: &[(isize, u32)], out: &mut [Vec3; 125]) -> usize {
        let mut n = 0;
        for &(o, mask) in rows {
            let first = (c as isize + o) as usize;
            let mut bits = self.row_bits(first, mask);
            while bits != 0 {
                let j = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                out[n] = self.cellpos[first + j];
                n += 1;
            }
        }
        n
    }

    /// A point placed closer than minL to `x` in cell `c` (the cell itself
    /// included), found scanning the rows of cells that can hold one, nearest
    /// first, for the octant of the cell `x` lies in.
    #[inline]
    pub(super) fn first_blocker(&self, c: usize, lo: &Vec3, x: &Vec3) -> Option<Vec3> {
        let h = 0.5 * self.sides[0];
        let oct = (x[0] - lo[0] >= h) as usize
            | ((x[1] - lo[1] >= h) as usize) << 1
            | ((x[2] - lo[2] >= h) as usize) << 2;
        for &(o, mask) in &self.octant_rows[oct] {
            let first = (c as isize + o) as usize;
            let mut bits = self.row_bits(first, mask);
            while bits != 0 {
                let j = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let y = &self.cellpos[first + j];
                if dist2(x, y) < self.min2 {
                    return Some(*y);
                }
            }
        }
        None
    }

    /// A proposal in candidate `entry` (flag in the top bit) at `x` in cell `c`,
    /// tested against the points placed so far: `None` if none is in the way,
    /// else what the rejection proves about the candidate.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn test(
        &self,
        level: usize,
        tested: bool,
        c: usize,
        cell_lo: &Vec3,
        lo: &Vec3,
        x: &Vec3,
        near: &mut [Vec3; 125],
        known: bool,
    ) -> Option<u16> {
        if self.is_occupied(c) {
            // the cell filled since the candidate was listed
            return Some(REMOVE);
        }
        let b = self.first_blocker(c, cell_lo, x)?;
        let w = self.sides[level];
        if level > 0 && covered(lo, w, 0, std::slice::from_ref(&b), self.min2) {
            return Some(REMOVE);
        }
        if (level == 1 && tested) || known {
            return Some(KEEP);
        }
        // the 5^3 block around a cell; a subcell is an octant of its cell:
        // only the rows its points reach
        let n = if level == 0 {
            self.gather(c, &self.rows, near)
        } else {
            let oct = (lo[0] > cell_lo[0]) as usize
                | ((lo[1] > cell_lo[1]) as usize) << 1
                | ((lo[2] > cell_lo[2]) as usize) << 2;
            self.gather(c, &self.octant_rows[oct], near)
        };
        // the spheres reaching into the box (nearest point closer than minL, with
        // a margin far above rounding): the others cannot hold any part of it, so
        // leaving them out changes no answer
        let reach = self.min2 * (1.0 + 1e-9);
        let mut m = 0;
        for i in 0..n {
            let y = near[i];
            let mut d2 = 0.0;
            for d in 0..3 {
                let g = (lo[d] - y[d]).max(y[d] - lo[d] - w).max(0.0);
                d2 += g * g;
            }
            near[m] = y;
            m += (d2 < reach) as usize;
        }
        let neigh = &near[..m];
        Some(if level == 0 {
            let mut mask = 0u16;
            let q = self.sides[1];
            for k in 0..8 {
                let klo = [
                    lo[0] + (k & 1) as f64 * q,
                    lo[1] + ((k >> 1) & 1) as f64 * q,
                    lo[2] + (k >> 2) as f64 * q,
                ];
                if !covered(&klo, q, 2, neigh, self.min2) {
                    mask |= 1 << k;
                }
            }
            REFINE | mask
        } else if covered(lo, w, 2, neigh, self.min2) {
            REMOVE
        } else {
            MARK
        })
    }
}

/// Ask the memory for the line holding `x` (a hint: no effect on results).
#[inline(always)]
pub(super) fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint that never faults; nothing is read or written.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(x as *const T as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

#[inline]
pub(super) fn dist2(x: &Vec3, y: &Vec3) -> f64 {
    (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)
}

/// Is the box [lo, lo + side]^3 inside the union of the exclusion spheres? Proven
/// by one sphere holding the whole box, or recursively all eight halves.
pub(super) fn covered(lo: &Vec3, side: f64, depth: u32, centres: &[Vec3], r2: f64) -> bool {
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
    // a point of the box outside every sphere disproves it at once (the
    // recursion would find no sphere for the part holding it either)
    let mid = [lo[0] + h, lo[1] + h, lo[2] + h];
    if !centres.iter().any(|q| dist2(&mid, q) < r2) {
        return false;
    }
    (0..8).all(|k| {
        let sub = [
            lo[0] + h * (k & 1) as f64,
            lo[1] + h * ((k >> 1) & 1) as f64,
            lo[2] + h * ((k >> 2) & 1) as f64,
        ];
        covered(&sub, h, depth - 1, centres, r2)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn grid() -> Grid {
        Grid::new(
            &Shape::Box {
                size: [9.0, 5.0, 7.0],
            },
            0.8,
        )
    }

    #[test]
    fn keys_decode_to_their_cells_and_keep_tiles_together() {
        let g = grid();
        let mut seen = std::collections::HashSet::new();
        for z in 0..g.dims[2] {
            for y in 0..g.dims[1] {
                for x in 0..g.dims[0] {
                    let k = g.key(x, y, z);
                    assert!((k as usize) < g.keys());
                    assert_eq!(g.coords(k), [x, y, z]);
                    assert!(seen.insert(k));
                    // a tile's 16^3 cells share the key's high bits
                    assert_eq!(k >> 12, g.key(x & !15, y & !15, z & !15) >> 12);
                }
            }
        }
    }

    /// Every pair of points closer than minL is seen by the octant scan: points
    /// drawn in a cell and around it, against brute force.
    #[test]
    fn the_octant_rows_see_every_point_within_min_distance() {
        let g = grid();
        let min_d: f64 = 0.8;
        let mut space = Space {
            grid: &g,
            cellpos: vec![[0.0; 3]; g.cells()],
            occupied: vec![0; g.cells().div_ceil(64) + 2],
            rows: rows(g.dims),
            octant_rows: octant_rows(g.dims),
            min2: min_d * min_d,
            sides: [g.side, g.side / 2.0],
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let cell_of = |p: &Vec3| -> usize {
            let i = [0, 1, 2].map(|d| ((p[d] - g.lo[d]) / g.side) as usize);
            (i[2] * g.dims[1] + i[1]) * g.dims[0] + i[0]
        };
        let centre = [g.dims[0] / 2, g.dims[1] / 2, g.dims[2] / 2];
        let c = (centre[2] * g.dims[1] + centre[1]) * g.dims[0] + centre[0];
        let lo = g.cell_lo(c);
        let mut found = 0;
        for _ in 0..20_000 {
            let x: Vec3 = [0, 1, 2].map(|d| lo[d] + rng.random::<f64>() * g.side);
            // a point just inside minL of x, in some direction
            let u: Vec3 = [0, 1, 2].map(|_| rng.random::<f64>() - 0.5);
            let n = dist2(&u, &[0.0; 3]).sqrt();
            let r = min_d * (1.0 - 1e-3 * rng.random::<f64>());
            let y: Vec3 = [0, 1, 2].map(|d| x[d] + u[d] / n * r);
            let cy = cell_of(&y);
            if cy == c {
                continue;
            }
            space.place(cy, y);
            assert_eq!(space.first_blocker(c, &lo, &x), Some(y), "x {x:?} y {y:?}");
            space.occupied[cy >> 6] &= !(1 << (cy & 63));
            found += 1;
        }
        assert!(found > 19_000);
    }

    /// A box proven covered has no point outside the spheres: sampled.
    #[test]
    fn a_covered_box_has_no_free_point() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let r2 = 0.64;
        let (mut proven, mut refuted) = (0, 0);
        for _ in 0..2000 {
            let centres: Vec<Vec3> = (0..4)
                .map(|_| [0, 1, 2].map(|_| rng.random::<f64>() * 2.0 - 0.9))
                .collect();
            let lo = [0.0; 3];
            let side = 0.23;
            if covered(&lo, side, 2, &centres, r2) {
                proven += 1;
                for _ in 0..200 {
                    let p: Vec3 = [0, 1, 2].map(|_| rng.random::<f64>() * side);
                    assert!(centres.iter().any(|q| dist2(&p, q) < r2));
                }
            } else {
                refuted += 1;
            }
        }
        assert!(proven > 100 && refuted > 100, "{proven} {refuted}");
    }
}
