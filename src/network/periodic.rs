//! Periodic cells of the networks, for homogenisation (physics.md 4.5): a cube of
//! side L repeated in space. Springs join nodes through the periodic images; each
//! spring stores its vector (minimum image) so strain acts on it exactly.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Vec3;
use crate::network::random::JAMMING_N_D3;

/// A periodic network in the cube [0, side)^3.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicNetwork {
    pub side: f64,
    pub pos: Vec<Vec3>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// Spring constants relative to the reference k.
    pub k: Vec<f64>,
    /// Vector from node i to the image of node j that the spring joins.
    pub vec: Vec<Vec3>,
}

impl PeriodicNetwork {
    pub fn volume(&self) -> f64 {
        self.side.powi(3)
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
    let mut net = PeriodicNetwork {
        side: a * cells as f64,
        pos: Vec::new(),
        i: Vec::new(),
        j: Vec::new(),
        k: Vec::new(),
        vec: Vec::new(),
    };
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

fn min_image(d: f64, side: f64) -> f64 {
    d - side * (d / side).round()
}

/// A periodic random network: RSA of `n` nodes with minimum distance `min_d` in
/// the cube of side `side`, springs between pairs (through images) closer than
/// `max_d`. Cells of side >= max_d, 27-cell periodic stencil.
pub fn random(
    side: f64,
    n: usize,
    min_d: f64,
    max_d: f64,
    seed: u64,
    ctl: &Control,
) -> Result<PeriodicNetwork> {
    let nd3 = n as f64 / side.powi(3) * min_d.powi(3);
    if nd3 > JAMMING_N_D3 {
        return Err(Error::invalid(
            "network.density",
            format!("n*min_distance^3 = {nd3:.3} is beyond the jamming limit {JAMMING_N_D3:.3}"),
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
    let cell_of =
        |p: &Vec3| -> [usize; 3] { [0, 1, 2].map(|d| ((p[d] / cell) as usize).min(per - 1)) };
    let flat = |c: [usize; 3]| (c[2] * per + c[1]) * per + c[0];
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); per * per * per];
    let mut pos: Vec<Vec3> = Vec::with_capacity(n);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (min2, max2) = (min_d * min_d, max_d * max_d);
    let neighbours = |c: [usize; 3]| {
        let mut out = Vec::with_capacity(27);
        for dz in [per - 1, 0, 1] {
            for dy in [per - 1, 0, 1] {
                for dx in [per - 1, 0, 1] {
                    out.push(flat([
                        (c[0] + dx) % per,
                        (c[1] + dy) % per,
                        (c[2] + dz) % per,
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
            rng.random::<f64>() * side,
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
    let mut net = PeriodicNetwork {
        side,
        pos,
        i: Vec::new(),
        j: Vec::new(),
        k: Vec::new(),
        vec: Vec::new(),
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
