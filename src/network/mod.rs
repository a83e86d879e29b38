//! The spring network: nodes, central springs and (2D) angular springs, stored as
//! struct-of-arrays with `u32` ids so a million nodes and ten million springs fit
//! in a few hundred MB (24 bytes per spring, 33 bytes per node).
//!
//! Generators live in one file each (`cubic/`, with `count.rs` for admission;
//! `random.rs` with its RSA in `random_space.rs` and `random_plane.rs`;
//! `triangular.rs`);
//! `cells.rs` is the cell list they share; `stats.rs` computes the statistics of
//! physics.md 3.4 and the floppy-node count.

pub mod cells;
pub mod cubic;
pub mod given;
pub mod periodic;
pub mod random;
pub mod random_plane;
pub mod random_space;
mod rsa_grid;
pub mod stats;
pub mod surface;
pub mod triangular;
pub mod voronoi;

use crate::geometry::Vec3;

/// Central springs, struct of arrays. Spring s joins `i[s]` and `j[s]` (i < j),
/// with constant `k[s]` (k0) and rest length `rest[s]` (a0).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Springs {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub k: Vec<f64>,
    pub rest: Vec<f64>,
}

impl Springs {
    pub fn len(&self) -> usize {
        self.i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    pub fn push(&mut self, i: u32, j: u32, k: f64, rest: f64) {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        self.i.push(a);
        self.j.push(b);
        self.k.push(k);
        self.rest.push(rest);
    }

    /// Remove the springs for which `keep` is false, preserving order.
    pub fn retain(&mut self, keep: &[bool]) {
        let mut w = 0;
        for (r, &k) in keep.iter().enumerate().take(self.len()) {
            if k {
                self.i[w] = self.i[r];
                self.j[w] = self.j[r];
                self.k[w] = self.k[r];
                self.rest[w] = self.rest[r];
                w += 1;
            }
        }
        self.i.truncate(w);
        self.j.truncate(w);
        self.k.truncate(w);
        self.rest.truncate(w);
    }
}

/// Angular springs of the 2D Kirkwood model (physics.md 3.5): the angle at node
/// `center` between its bonds to `a` and `b` stores (beta/2)(theta - rest)^2, with
/// `beta` the per-angle constant in this code's normalisation (k0 a0^2 per rad^2).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Angles {
    pub center: Vec<u32>,
    pub a: Vec<u32>,
    pub b: Vec<u32>,
    pub beta: Vec<f64>,
    pub rest: Vec<f64>,
}

impl Angles {
    pub fn len(&self) -> usize {
        self.center.len()
    }

    pub fn is_empty(&self) -> bool {
        self.center.is_empty()
    }
}

/// What generated a network; the closed-form moduli of physics.md 3 depend on it.
#[derive(Debug, Clone, PartialEq)]
pub enum Lattice {
    /// Cubic lattice with spacing `a`; `s14` true for the 14-spring variant.
    Cubic { a: f64, s14: bool, corner: bool },
    /// Triangular lattice with side `a`.
    Triangular { a: f64 },
    /// Random network (no closed form).
    Random {
        min_distance: f64,
        max_distance: f64,
    },
}

/// A mass-spring network filling an object.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    /// 2 or 3. In 2D every z coordinate is 0.
    pub dim: usize,
    /// Node positions (a0), struct-of-arrays with `mass` and `surface`.
    pub pos: Vec<Vec3>,
    /// Node masses (m0).
    pub mass: Vec<f64>,
    /// True for nodes on (or next to) the object's surface.
    pub surface: Vec<bool>,
    pub springs: Springs,
    pub angles: Angles,
    /// Volume (3D, a0^3) or area (2D, a0^2) of the modelled object, the V of Eq. 20.
    pub volume: f64,
    /// Reference spring constant (k0): the constant of a full bulk nearest-neighbour
    /// spring (lattices) or of every spring (random networks). Scaled by calibration
    /// together with every spring's and angle's constant.
    pub spring_constant: f64,
    /// Reference angular constant in the paper's convention (section 3.5), 0 without
    /// angular springs.
    pub angular_constant: f64,
    pub lattice: Lattice,
}

impl Network {
    pub fn nodes(&self) -> usize {
        self.pos.len()
    }

    /// Multiply every spring and angle constant by `factor`.
    pub fn scale_constants(&mut self, factor: f64) {
        self.springs.k.iter_mut().for_each(|k| *k *= factor);
        self.angles.beta.iter_mut().for_each(|b| *b *= factor);
        self.spring_constant *= factor;
        self.angular_constant *= factor;
    }

    /// Multiply every angle constant by `factor` (calibration of nu in 2D).
    pub fn scale_angular(&mut self, factor: f64) {
        self.angles.beta.iter_mut().for_each(|b| *b *= factor);
        self.angular_constant *= factor;
    }

    /// Keep only the nodes for which `keep` is true (and the springs and angles
    /// between kept nodes), renumbering in order. Returns how many were removed.
    pub fn retain_nodes(&mut self, keep: &[bool]) -> usize {
        let mut new_id = vec![u32::MAX; self.nodes()];
        let mut next = 0u32;
        for v in 0..self.nodes() {
            if keep[v] {
                new_id[v] = next;
                next += 1;
            }
        }
        let removed = self.nodes() - next as usize;
        if removed == 0 {
            return 0;
        }
        let mut w = 0;
        for v in 0..self.nodes() {
            if keep[v] {
                self.pos[w] = self.pos[v];
                self.mass[w] = self.mass[v];
                self.surface[w] = self.surface[v];
                w += 1;
            }
        }
        self.pos.truncate(w);
        self.mass.truncate(w);
        self.surface.truncate(w);
        let keep_spring: Vec<bool> = (0..self.springs.len())
            .map(|s| keep[self.springs.i[s] as usize] && keep[self.springs.j[s] as usize])
            .collect();
        self.springs.retain(&keep_spring);
        for s in 0..self.springs.len() {
            self.springs.i[s] = new_id[self.springs.i[s] as usize];
            self.springs.j[s] = new_id[self.springs.j[s] as usize];
        }
        let a = std::mem::take(&mut self.angles);
        for t in 0..a.len() {
            let (c, x, y) = (a.center[t] as usize, a.a[t] as usize, a.b[t] as usize);
            if keep[c] && keep[x] && keep[y] {
                self.angles.center.push(new_id[c]);
                self.angles.a.push(new_id[x]);
                self.angles.b.push(new_id[y]);
                self.angles.beta.push(a.beta[t]);
                self.angles.rest.push(a.rest[t]);
            }
        }
        removed
    }

    /// Bytes held by the network's arrays (for the memory figures and limits).
    pub fn memory_bytes(&self) -> usize {
        self.nodes() * (24 + 8 + 1) + self.springs.len() * 24 + self.angles.len() * 28
    }

    /// Incidence in CSR form: for node v, `adj[off[v]..off[v+1]]` are (neighbour, spring id).
    pub fn adjacency(&self) -> (Vec<u32>, Vec<(u32, u32)>) {
        let n = self.nodes();
        let mut off = vec![0u32; n + 1];
        for s in 0..self.springs.len() {
            off[self.springs.i[s] as usize + 1] += 1;
            off[self.springs.j[s] as usize + 1] += 1;
        }
        for v in 0..n {
            off[v + 1] += off[v];
        }
        let mut fill = off.clone();
        let mut adj = vec![(0u32, 0u32); off[n] as usize];
        for s in 0..self.springs.len() {
            let (i, j) = (self.springs.i[s], self.springs.j[s]);
            adj[fill[i as usize] as usize] = (j, s as u32);
            fill[i as usize] += 1;
            adj[fill[j as usize] as usize] = (i, s as u32);
            fill[j as usize] += 1;
        }
        (off, adj)
    }
}

/// Sizes of a network, known before building it (for the job limits).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Counts {
    pub nodes: f64,
    pub springs: f64,
    /// Entries of the site grid the builder indexes (lattices), or cells of the
    /// RSA grid (random networks).
    pub grid: f64,
    /// Whether `nodes` and `springs` are exact (else upper bounds).
    pub exact: bool,
}
