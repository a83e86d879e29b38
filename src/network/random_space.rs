//! Random sequential addition of hard spheres in 3D for random networks
//! (`random.rs` connects them; `rsa_grid.rs` holds the grid and the tests).
//!
//! RSA runs in the object's bounding box grown by a margin of 2 minL and keeps the
//! nodes inside the object, so the object's faces see bulk statistics (no wall
//! layering), which is what the paper's moving sampling window achieves. Proposals
//! are drawn in a grid of cells of side minL/sqrt3 (at most one node each): a point
//! is uniform in a *candidate* box chosen by volume; cells proven covered by the
//! exclusion spheres of their neighbours leave the candidate list, and a cell that
//! rejected a proposal is split into eight subcells, of which those proven covered
//! are dropped. Rejected proposals never bias RSA, so restricting proposals to a
//! superset of the free space leaves the statistics exact while keeping the cost
//! linear in N up to close to jamming. Hand-written because no crate does RSA with
//! cell lists.
//!
//! Proposals come in batches, drawn from the candidates as they stand at the
//! batch's start: a Poisson number of them, uniform over the candidates, in a
//! uniformly random order of time. That is the RSA process itself (proposals
//! are a Poisson process in space and time), and a candidate filled or covered
//! during the batch is still a superset of the free space. So a batch is tested
//! in parallel against the points placed before it (read only), and only the
//! survivors, a few per cent late in the run, are then placed one by one in
//! their time order against the batch's own earlier points. The candidate lists
//! are kept in tile order, so a stretch of a list is a compact patch of the grid
//! whose neighbourhood stays in cache; each stretch of 64 proposals on average
//! draws from its own place of the generator's stream. Nothing depends on the
//! thread count: the output for a seed is pinned bit for bit by a test.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicU16, Ordering::Relaxed};

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::random::RandomParams;
use crate::network::rsa_grid::{octant_rows, rows, Grid, Space, KEEP, MARK, REFINE, REMOVE};

pub(crate) fn rsa(
    shape: &Shape,
    p: &RandomParams,
    target: usize,
    ctl: &Control,
) -> Result<Vec<Vec3>> {
    let grid = Grid::new(shape, p.min_distance);
    if grid.cells() >= u32::MAX as usize {
        // cells and list slots travel as u32 (admission refuses such grids long
        // before: 2^32 cells are 100 GB)
        return Err(Error::invalid(
            "network.min_distance",
            format!(
                "random sequential addition would need a grid of {} cells, over 2^32; raise min_distance",
                grid.cells()
            ),
        ));
    }
    // a candidate packs a cell's key (and subcell): 4 bytes while 8 per key and
    // the flag bit fit
    if (grid.keys() as u64) * 8 < 1 << 31 {
        rsa_with::<u32>(shape, p, target, &grid, ctl)
    } else {
        rsa_with::<u64>(shape, p, target, &grid, ctl)
    }
}

/// A candidate: a cell (level 0, its key) or a cell and one of its eight
/// subcells (level 1, index key * 8 + subcell), and the flag of a subcell whose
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

/// A proposal that no point placed before its batch is in the way of.
#[derive(Clone, Copy)]
struct Survivor {
    level: u8,
    slot: u32,
    cell: u32,
    x: Vec3,
}

/// A Poisson draw of mean `lambda` (at most a few hundred) by inversion.
fn poisson(rng: &mut impl Rng, lambda: f64) -> usize {
    let u: f64 = rng.random();
    let (mut k, mut p) = (0usize, (-lambda).exp());
    let mut cdf = p;
    while u > cdf && p > 0.0 {
        k += 1;
        p *= lambda / k as f64;
        cdf += p;
    }
    k
}

/// Proposals per segment of a batch, on average: segments are drawn from in
/// parallel, each from its own place of the generator's stream.
const SEGMENT: f64 = 64.0;

fn rsa_with<E: Entry + Send + Sync>(
    shape: &Shape,
    p: &RandomParams,
    target: usize,
    grid: &Grid,
    ctl: &Control,
) -> Result<Vec<Vec3>> {
    use rand::seq::SliceRandom;
    use rayon::prelude::*;
    let min_d = p.min_distance;
    let margin = 2.0 * min_d;
    let (side, dims) = (grid.side, grid.dims);
    let pad = Grid::PAD;
    // candidate cells: those whose centre lies within the margin of the object,
    // by key (the lists stay sorted, so a stretch of a list is a patch of the
    // grid)
    let half_diag = 0.5 * side * 3f64.sqrt();
    // tile by tile (a tile's keys are consecutive), skipping the tiles and
    // rows past the grid's end
    let tile = 1usize << Grid::TILE_BITS;
    let cand: Vec<E> = (0..grid.keys() / tile.pow(3))
        .into_par_iter()
        .flat_map_iter(|t| {
            let first = (t * tile.pow(3)) as u64;
            let [x0, y0, z0] = grid.coords(first);
            let span = |i0: usize, n: usize| i0.max(pad)..(i0 + tile).min(n - pad);
            let (xs, ys, zs) = (span(x0, dims[0]), span(y0, dims[1]), span(z0, dims[2]));
            zs.flat_map(move |z| ys.clone().map(move |y| (y, z)))
                .flat_map(move |(y, z)| xs.clone().map(move |x| [x, y, z]))
                .filter(|&[x, y, z]| {
                    let centre = [x, y, z].map(|i| i as f64 * side);
                    let centre = [0, 1, 2].map(|d| grid.lo[d] + centre[d] + 0.5 * side);
                    shape.signed_distance(&centre) <= margin - half_diag
                })
                .map(move |[x, y, z]| {
                    let m = tile - 1;
                    E::pack(
                        first
                            | (((z & m) << (2 * Grid::TILE_BITS))
                                | ((y & m) << Grid::TILE_BITS)
                                | (x & m)) as u64,
                    )
                })
        })
        .collect();
    let mut space = Space {
        grid,
        cellpos: vec![[0.0; 3]; grid.cells()],
        occupied: vec![0; grid.cells().div_ceil(64) + 2],
        rows: rows(dims),
        octant_rows: octant_rows(dims),
        min2: min_d * min_d,
        sides: [side, side / 2.0],
    };
    // candidates at two levels: whole cells (level 0) and the 2^3 subcells of
    // cells that failed once (level 1; 4^3 measured slower: the refinement
    // tests cost more than the finer subcells save); sampling is uniform by
    // volume.
    let mut levels: [Vec<E>; 2] = [cand, Vec::new()];
    const WEIGHT: [usize; 2] = [8, 1];
    let mut pts: Vec<Vec3> = Vec::with_capacity(target + target / 2);
    let mut inside = 0usize;
    let base = ChaCha8Rng::seed_from_u64(p.seed);
    let mut since_placed = 0usize;
    // each candidate's fate in a batch, and the rebuild's spare list: kept
    // from batch to batch (fresh ones cost a page fault per 4 KiB each time)
    let mut fate: [Vec<AtomicU16>; 2] = [Vec::new(), Vec::new()];
    let (mut spare, mut children) = (Vec::new(), Vec::new());
    let mut nbatch = 0u64;
    while inside < target {
        ctl.check()?;
        ctl.stage("build", 0.5 * inside as f64 / target as f64);
        let total: usize = (0..2).map(|l| WEIGHT[l] * levels[l].len()).sum();
        let entries: usize = levels.iter().map(|l| l.len()).sum();
        if total == 0 || since_placed > 1_000_000 + 20 * entries {
            return Err(Error::invalid(
                p.count_field(),
                format!(
                    "random sequential addition jammed: only {inside} of the {target} requested nodes fit in the object with min_distance {min_d}; ask for at most {inside}"
                ),
            ));
        }
        // A batch: a Poisson number of proposals uniform over the candidates as
        // they stand, in a uniformly random order. A candidate filled or covered
        // during the batch is still a superset of the free space, and rejected
        // proposals never bias RSA, so the statistics stay exact. The weight
        // space (level 0, then level 1) is cut into segments, each with its own
        // Poisson count and its own place in the stream (stream 2b for batch b),
        // so they are drawn and tested in parallel, and the outcome does not
        // depend on the thread count.
        let k = (entries / 2).clamp(4096, 4 * pts.len() + 65536) as f64;
        let seg_len = ((SEGMENT * total as f64 / k).ceil() as usize).max(1);
        let nseg = total.div_ceil(seg_len);
        for (f, l) in fate.iter_mut().zip(&levels) {
            f.truncate(l.len());
            f.iter_mut().for_each(|a| *a.get_mut() = KEEP);
            f.resize_with(l.len(), || AtomicU16::new(KEEP));
        }
        let (sp, lv, fa) = (&space, &levels, &fate);
        let parts: Vec<(Vec<Survivor>, usize)> = (0..nseg)
            .into_par_iter()
            .with_min_len(16)
            .map_init(
                || ([[0.0; 3]; 125], base.clone(), Vec::new()),
                |(near, rng, drawn), s| {
                    rng.set_stream(2 * nbatch);
                    rng.set_word_pos((s as u128) << 24);
                    let lo = s * seg_len;
                    let len = seg_len.min(total - lo);
                    let n = poisson(rng, SEGMENT * len as f64 / seg_len as f64);
                    // the segment's proposals drawn first, asking the memory for
                    // what their tests read, then tested in the same order
                    drawn.clear();
                    for _ in 0..n {
                        let r = lo + rng.random_range(0..len);
                        let (level, slot) = if r < WEIGHT[0] * lv[0].len() {
                            (0, r / WEIGHT[0])
                        } else {
                            (1, r - WEIGHT[0] * lv[0].len())
                        };
                        let e = lv[level][slot];
                        let (c, cell, blo) = sp.entry_box(level, e.index());
                        let w = sp.sides[level];
                        let u: [f64; 3] = rng.random();
                        let x = [blo[0] + u[0] * w, blo[1] + u[1] * w, blo[2] + u[2] * w];
                        if level == 0 || !e.tested() {
                            // a rejection here makes the full test
                            sp.prefetch_block(c);
                        } else {
                            sp.prefetch_around(c);
                        }
                        drawn.push((level, slot, e.tested(), c, cell, blo, x));
                    }
                    let mut out = Vec::new();
                    for &(level, slot, tested, c, cell, blo, x) in drawn.iter() {
                        // what an earlier proposal of the batch proved is what
                        // this one would: skip the finer tests then (the fate is
                        // the same whichever order the proposals run in)
                        let now = fa[level][slot].load(Relaxed);
                        match sp.test(level, tested, c, &cell, &blo, &x, near, now != KEEP) {
                            None => out.push(Survivor {
                                level: level as u8,
                                slot: slot as u32,
                                cell: c as u32,
                                x,
                            }),
                            // a cell's subcell mask comes from the cell and the
                            // points before the batch alone, so every proposal
                            // in it writes the same one (and one that proves no
                            // more than is known writes nothing)
                            Some(f) if f > now => {
                                fa[level][slot].fetch_max(f, Relaxed);
                            }
                            Some(_) => {}
                        }
                    }
                    (out, n)
                },
            )
            .collect();
        let proposed: usize = parts.iter().map(|p| p.1).sum();
        let mut survivors: Vec<Survivor> = parts.into_iter().flat_map(|p| p.0).collect();
        // the survivors in a uniformly random order (that of the proposals'
        // times), each against the batch's earlier points
        let mut rng = base.clone();
        rng.set_stream(2 * nbatch + 1);
        survivors.shuffle(&mut rng);
        nbatch += 1;
        let (placed, placed_inside) = place(
            &mut space,
            &survivors,
            shape,
            &mut pts,
            target - inside,
            &fate,
        );
        inside += placed_inside;
        if inside == target {
            break;
        }
        rebuild(&mut levels, &fate, &mut spare, &mut children);
        since_placed = if placed == 0 {
            since_placed + proposed
        } else {
            0
        };
    }
    Ok(pts)
}

/// The survivors placed in their order, each unless a point placed before it
/// (in this batch: the others were tested) is in the way, until `wanted` of them
/// are inside the object: how many are placed, and how many inside.
fn place(
    space: &mut Space,
    survivors: &[Survivor],
    shape: &Shape,
    pts: &mut Vec<Vec3>,
    wanted: usize,
    fate: &[Vec<AtomicU16>; 2],
) -> (usize, usize) {
    let (mut placed, mut inside) = (0, 0);
    for (i, q) in survivors.iter().enumerate() {
        if let Some(next) = survivors.get(i + 4) {
            space.prefetch_around(next.cell as usize);
        }
        let c = q.cell as usize;
        if space
            .first_blocker(c, &space.grid.cell_lo(c), &q.x)
            .is_some()
        {
            continue;
        }
        space.place(c, q.x);
        pts.push(q.x);
        placed += 1;
        fate[q.level as usize][q.slot as usize].store(REMOVE, Relaxed);
        if shape.contains(&q.x) {
            inside += 1;
            if inside == wanted {
                break;
            }
        }
    }
    (placed, inside)
}

/// The candidate lists after a batch, still by key: cells kept, split into
/// their subcells not proven covered, or dropped; subcells kept, flagged as
/// tested, or dropped.
fn rebuild<E: Entry>(
    levels: &mut [Vec<E>; 2],
    fate: &[Vec<AtomicU16>; 2],
    spare: &mut Vec<E>,
    children: &mut Vec<E>,
) {
    children.clear();
    let mut f0 = fate[0].iter();
    levels[0].retain(|e| {
        let f = f0.next().unwrap().load(Relaxed);
        if f & 0xff00 == REFINE {
            for b in 0..8u64 {
                if f & (1 << b) != 0 {
                    children.push(E::pack((e.index() << 3) | b));
                }
            }
        }
        f == KEEP
    });
    let mut f1 = fate[1].iter();
    levels[1].retain_mut(|e| match f1.next().unwrap().load(Relaxed) {
        KEEP => true,
        MARK => {
            e.mark();
            true
        }
        _ => false,
    });
    merge(&levels[1], children, spare);
    std::mem::swap(&mut levels[1], spare);
}

/// Two lists sorted by index, merged into `out`.
fn merge<E: Entry>(a: &[E], b: &[E], out: &mut Vec<E>) {
    out.clear();
    out.reserve(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        // branch-free: which list gives the next entry is a coin toss
        let take_a = a[i].index() <= b[j].index();
        out.push(if take_a { a[i] } else { b[j] });
        i += take_a as usize;
        j += !take_a as usize;
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
}
