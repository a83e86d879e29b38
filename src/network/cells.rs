//! A uniform cell list: nodes binned into cubic cells of a given side, sorted by
//! cell (counting sort, linear in N). Finding every pair closer than r with cells of
//! side >= r visits 27 cells per node (9 in 2D), so the cost is linear in N.

use crate::control::Control;
use crate::error::Result;
use crate::geometry::Vec3;

pub struct CellList {
    pub lo: Vec3,
    pub side: f64,
    pub dims: [usize; 3],
    /// `order[start[c]..start[c+1]]` are the nodes in cell c.
    pub start: Vec<u32>,
    pub order: Vec<u32>,
}

impl CellList {
    pub fn new(pos: &[Vec3], side: f64) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in pos {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        if pos.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let dims = [0, 1, 2].map(|d| (((hi[d] - lo[d]) / side).floor() as usize + 1).max(1));
        let ncell = dims[0] * dims[1] * dims[2];
        let mut start = vec![0u32; ncell + 1];
        let cell_of: Vec<u32> = pos
            .iter()
            .map(|p| Self::index(&lo, side, &dims, p) as u32)
            .collect();
        for &c in &cell_of {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; pos.len()];
        for (v, &c) in cell_of.iter().enumerate() {
            order[fill[c as usize] as usize] = v as u32;
            fill[c as usize] += 1;
        }
        CellList {
            lo,
            side,
            dims,
            start,
            order,
        }
    }

    fn coords(lo: &Vec3, side: f64, dims: &[usize; 3], p: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|d| (((p[d] - lo[d]) / side).floor().max(0.0) as usize).min(dims[d] - 1))
    }

    fn index(lo: &Vec3, side: f64, dims: &[usize; 3], p: &Vec3) -> usize {
        let c = Self::coords(lo, side, dims, p);
        (c[2] * dims[1] + c[1]) * dims[0] + c[0]
    }

    /// Every pair (i, j), i < j, with |p_i - p_j| < r, sorted by i then j. Requires
    /// `side >= r`. Runs of nodes are searched in parallel and their pairs
    /// joined in order, so the list does not depend on the thread count.
    pub fn pairs_within(&self, pos: &[Vec3], r: f64, ctl: &Control) -> Result<Vec<(u32, u32)>> {
        use rayon::prelude::*;
        assert!(self.side >= r);
        // the cancel flag and progress are looked at between blocks of runs
        const RUN: usize = 4096;
        const BLOCK: usize = 64 * RUN;
        let mut out: Vec<(u32, u32)> = Vec::new();
        for start in (0..pos.len()).step_by(BLOCK) {
            ctl.check()?;
            ctl.stage("build", 0.5 + 0.5 * start as f64 / pos.len() as f64);
            let end = (start + BLOCK).min(pos.len());
            let runs: Vec<Vec<(u32, u32)>> = (start..end)
                .into_par_iter()
                .step_by(RUN)
                .map(|lo| self.pairs_of(pos, lo..(lo + RUN).min(end), r * r))
                .collect();
            for run in runs {
                out.extend(run);
            }
        }
        Ok(out)
    }

    /// The pairs (i, j), i < j, |p_i - p_j|^2 < r2, of the nodes i in `nodes`,
    /// sorted.
    fn pairs_of(&self, pos: &[Vec3], nodes: std::ops::Range<usize>, r2: f64) -> Vec<(u32, u32)> {
        let [nx, ny, nz] = self.dims;
        let mut out = Vec::new();
        let mut row: Vec<u32> = Vec::new();
        for i in nodes {
            let p = &pos[i];
            let c = Self::coords(&self.lo, self.side, &self.dims, p);
            row.clear();
            for z in c[2].saturating_sub(1)..=(c[2] + 1).min(nz - 1) {
                for y in c[1].saturating_sub(1)..=(c[1] + 1).min(ny - 1) {
                    for x in c[0].saturating_sub(1)..=(c[0] + 1).min(nx - 1) {
                        let cell = (z * ny + y) * nx + x;
                        for &j in
                            &self.order[self.start[cell] as usize..self.start[cell + 1] as usize]
                        {
                            if (j as usize) > i {
                                let q = &pos[j as usize];
                                let d2 = (p[0] - q[0]).powi(2)
                                    + (p[1] - q[1]).powi(2)
                                    + (p[2] - q[2]).powi(2);
                                if d2 < r2 {
                                    row.push(j);
                                }
                            }
                        }
                    }
                }
            }
            row.sort_unstable();
            out.extend(row.iter().map(|&j| (i as u32, j)));
        }
        out
    }

    /// Nodes within distance r of point p: the 27 cells around it when
    /// `side >= r`, more rings of cells for a larger r.
    pub fn within(&self, pos: &[Vec3], p: &Vec3, r: f64) -> Vec<u32> {
        let c = Self::coords(&self.lo, self.side, &self.dims, p);
        let k = ((r / self.side).ceil() as usize)
            .clamp(1, self.dims.iter().copied().max().unwrap_or(1));
        let mut out = Vec::new();
        for z in c[2].saturating_sub(k)..=(c[2] + k).min(self.dims[2] - 1) {
            for y in c[1].saturating_sub(k)..=(c[1] + k).min(self.dims[1] - 1) {
                for x in c[0].saturating_sub(k)..=(c[0] + k).min(self.dims[0] - 1) {
                    let cell = (z * self.dims[1] + y) * self.dims[0] + x;
                    for &j in &self.order[self.start[cell] as usize..self.start[cell + 1] as usize]
                    {
                        let q = &pos[j as usize];
                        let d2 =
                            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                        if d2 <= r * r {
                            out.push(j);
                        }
                    }
                }
            }
        }
        out
    }

    /// Node ids in cell order: renumbering nodes in this order keeps neighbours close
    /// in memory (and the stiffness matrix banded).
    pub fn spatial_order(&self) -> &[u32] {
        &self.order
    }
}
