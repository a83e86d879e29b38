//! Periodic cells of the networks, for homogenisation (physics.md 4.5): a box
//! (a rectangle in 2D) repeated in space. Springs join nodes through the
//! periodic images; each spring stores its vector (minimum image) so strain
//! acts on it exactly, and each angular spring its two bond vectors.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Vec3;
use crate::network::random::JAMMING_N_D3;
use crate::network::random_plane::JAMMING_N_D2;

/// A periodic network in the box [0, sides) (2D: z unused).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicNetwork {
    pub dim: usize,
    pub sides: [f64; 3],
    pub pos: Vec<Vec3>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// Spring constants relative to the reference k.
    pub k: Vec<f64>,
    /// Vector from node i to the image of node j that the spring joins.
    pub vec: Vec<Vec3>,
    /// Angular springs (2D): the angle at `center` from bond vector `va` (to
    /// node `a`'s image) counter-clockwise to `vb` (to node `b`'s), each with
    /// the reference per-angle constant.
    pub angles: PeriodicAngles,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct PeriodicAngles {
    pub center: Vec<u32>,
    pub a: Vec<u32>,
    pub b: Vec<u32>,
    pub va: Vec<Vec3>,
    pub vb: Vec<Vec3>,
}

impl PeriodicNetwork {
    fn empty(dim: usize, sides: [f64; 3]) -> Self {
        PeriodicNetwork {
            dim,
            sides,
            pos: Vec::new(),
            i: Vec::new(),
            j: Vec::new(),
            k: Vec::new(),
            vec: Vec::new(),
            angles: PeriodicAngles::default(),
        }
    }

    /// Volume (area in 2D) of the cell.
    pub fn volume(&self) -> f64 {
        self.sides[..self.dim].iter().product()
    }

    /// Side along x.
    pub fn side(&self) -> f64 {
        self.sides[0]
    }

    pub fn nodes(&self) -> usize {
        self.pos.len()
    }

    fn push(&mut self, i: u32, j: u32, k: f64, v: Vec3) {
        self.i.push(i);
        self.j.push(j);
        self.k.push(k);
        self.vec.push(v);
    }
}

/// `cells`^3 cubic cells of spacing a (s18 or s14), periodic.
pub fn cubic(a: f64, cells: usize, s14: bool, ctl: &Control) -> Result<PeriodicNetwork> {
    if cells < 3 {
        return Err(Error::invalid(
            "scenes.cells",
            "a periodic lattice cell needs at least 3 cells per side",
        ));
    }
    let m = cells as i64;
    let id = |x: i64, y: i64, z: i64| -> u32 {
        (((z.rem_euclid(m)) * m + y.rem_euclid(m)) * m + x.rem_euclid(m)) as u32
    };
    let side = a * cells as f64;
    let mut net = PeriodicNetwork::empty(3, [side; 3]);
    for z in 0..m {
        for y in 0..m {
            for x in 0..m {
                net.pos.push([x as f64 * a, y as f64 * a, z as f64 * a]);
            }
        }
    }
    let offs = crate::network::cubic::offsets(s14);
    for z in 0..m {
        ctl.check()?;
        for y in 0..m {
            for x in 0..m {
                for (o, rel) in &offs {
                    let v = [o[0] as f64 * a, o[1] as f64 * a, o[2] as f64 * a];
                    net.push(id(x, y, z), id(x + o[0], y + o[1], z + o[2]), *rel, v);
                }
            }
        }
    }
    Ok(net)
}

/// Rows of the periodic triangular cell of `cells` columns: even (rows
/// alternate their shift) and about as tall as the cell is wide.
pub fn triangular_rows(cells: usize) -> usize {
    2 * ((cells as f64 / 3f64.sqrt()).ceil() as usize).max(2)
}

/// A periodic triangular lattice of side a: `cells` columns by
/// [`triangular_rows`] rows, with (`angular`) the six angles at every node
/// between consecutive bonds.
pub fn triangular(a: f64, cells: usize, angular: bool, ctl: &Control) -> Result<PeriodicNetwork> {
    if cells < 3 {
        return Err(Error::invalid(
            "scenes.cells",
            "a periodic lattice cell needs at least 3 cells per side",
        ));
    }
    ctl.check()?;
    let (m, rows) = (cells as i64, triangular_rows(cells) as i64);
    let h = a * 3f64.sqrt() / 2.0;
    let mut net = PeriodicNetwork::empty(2, [a * cells as f64, h * rows as f64, 0.0]);
    let id = |x: i64, y: i64| (y.rem_euclid(rows) * m + x.rem_euclid(m)) as u32;
    for y in 0..rows {
        for x in 0..m {
            let shift = if y % 2 == 1 { 0.5 } else { 0.0 };
            net.pos.push([(x as f64 + shift) * a, y as f64 * h, 0.0]);
        }
    }
    // the six bond directions counter-clockwise from +x; the neighbour in
    // direction d of site (x, y) is (x + dx, y + dy), dx depending on the row
    let neighbour = |x: i64, y: i64, d: usize| -> (i64, i64) {
        let odd = y.rem_euclid(2) == 1;
        let (up_right, up_left) = if odd { (x + 1, x) } else { (x, x - 1) };
        match d {
            0 => (x + 1, y),
            1 => (up_right, y + 1),
            2 => (up_left, y + 1),
            3 => (x - 1, y),
            4 => (up_left, y - 1),
            _ => (up_right, y - 1),
        }
    };
    let dir = |d: usize| -> Vec3 {
        let t = std::f64::consts::PI / 3.0 * d as f64;
        [a * t.cos(), a * t.sin(), 0.0]
    };
    for y in 0..rows {
        for x in 0..m {
            // three bonds per site (directions 0, 1, 2) make every bond once
            for d in 0..3 {
                let (nx, ny) = neighbour(x, y, d);
                net.push(id(x, y), id(nx, ny), 1.0, dir(d));
            }
            if angular {
                for d in 0..6 {
                    let (ax, ay) = neighbour(x, y, d);
                    let (bx, by) = neighbour(x, y, (d + 1) % 6);
                    net.angles.center.push(id(x, y));
                    net.angles.a.push(id(ax, ay));
                    net.angles.b.push(id(bx, by));
                    net.angles.va.push(dir(d));
                    net.angles.vb.push(dir((d + 1) % 6));
                }
            }
        }
    }
    Ok(net)
}

fn min_image(d: f64, side: f64) -> f64 {
    d - side * (d / side).round()
}

/// A periodic random network: RSA of `n` nodes with minimum distance `min_d` in
/// the cube (square in 2D) of side `side`, springs between pairs (through
/// images) closer than `max_d`. Cells of side >= max_d, 27-cell (9 in 2D)
/// periodic stencil.
#[allow(clippy::too_many_arguments)]
pub fn random(
    dim: usize,
    side: f64,
    n: usize,
    min_d: f64,
    max_d: f64,
    seed: u64,
    ctl: &Control,
) -> Result<PeriodicNetwork> {
    let nd3 = n as f64 / side.powi(dim as i32) * min_d.powi(dim as i32);
    let jamming = if dim == 2 { JAMMING_N_D2 } else { JAMMING_N_D3 };
    if nd3 > jamming {
        return Err(Error::invalid(
            "network.density",
            format!("n*min_distance^{dim} = {nd3:.3} is beyond the jamming limit {jamming:.3}"),
        ));
    }
    let per = ((side / max_d).floor() as usize).max(1);
    if per < 3 {
        return Err(Error::invalid(
            "scenes.size",
            format!("the periodic box ({side:.3}) must be at least 3 max_distance wide"),
        ));
    }
    let cell = side / per as f64;
    let cell_of = |p: &Vec3| -> [usize; 3] {
        [0, 1, 2].map(|d| {
            if d < dim {
                ((p[d] / cell) as usize).min(per - 1)
            } else {
                0
            }
        })
    };
    let flat = |c: [usize; 3]| (c[2] * per + c[1]) * per + c[0];
    let layers = if dim == 3 { per } else { 1 };
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); per * per * layers];
    let zs: &[usize] = if dim == 3 { &[per - 1, 0, 1] } else { &[0] };
    let mut pos: Vec<Vec3> = Vec::with_capacity(n);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (min2, max2) = (min_d * min_d, max_d * max_d);
    let neighbours = |c: [usize; 3]| {
        let mut out = Vec::with_capacity(27);
        for &dz in zs {
            for dy in [per - 1, 0, 1] {
                for dx in [per - 1, 0, 1] {
                    out.push(flat([
                        (c[0] + dx) % per,
                        (c[1] + dy) % per,
                        (c[2] + dz) % layers,
                    ]));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    };
    let mut attempts = 0u64;
    let budget = 5_000u64 * n as u64 + 1_000_000;
    while pos.len() < n {
        attempts += 1;
        if attempts > budget {
            return Err(Error::invalid(
                "network.density",
                format!("random sequential addition jammed in the periodic cell after placing {} of {n} nodes", pos.len()),
            ));
        }
        if attempts.is_multiple_of(65536) {
            ctl.check()?;
        }
        let p = [
            rng.random::<f64>() * side,
            rng.random::<f64>() * side,
            if dim == 3 {
                rng.random::<f64>() * side
            } else {
                0.0
            },
        ];
        let c = cell_of(&p);
        let free = neighbours(c).iter().all(|&g| {
            grid[g].iter().all(|&q| {
                let q = pos[q as usize];
                let d2: f64 = (0..3).map(|d| min_image(p[d] - q[d], side).powi(2)).sum();
                d2 >= min2
            })
        });
        if free {
            grid[flat(c)].push(pos.len() as u32);
            pos.push(p);
        }
    }
    let mut sides = [side; 3];
    if dim == 2 {
        sides[2] = 0.0;
    }
    let mut net = PeriodicNetwork {
        pos,
        ..PeriodicNetwork::empty(dim, sides)
    };
    for a in 0..net.nodes() {
        if a % 4096 == 0 {
            ctl.check()?;
        }
        let pa = net.pos[a];
        for g in neighbours(cell_of(&pa)) {
            for &b in &grid[g] {
                if (b as usize) <= a {
                    continue;
                }
                let pb = net.pos[b as usize];
                let v = [0, 1, 2].map(|d| min_image(pb[d] - pa[d], side));
                if v.iter().map(|x| x * x).sum::<f64>() < max2 {
                    net.push(a as u32, b, 1.0, v);
                }
            }
        }
    }
    Ok(net)
}
