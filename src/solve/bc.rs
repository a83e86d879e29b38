//! Boundary conditions on the network's degrees of freedom (dof = dim * node +
//! component): fixed or prescribed displacements, nodal forces, node sets selected
//! by region, and the minimal set of constraints that removes the rigid-body modes
//! a scene leaves free.

use crate::geometry::{norm, sub, Vec3};
use crate::network::Network;

#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryConditions {
    pub dim: usize,
    /// Per dof: is its displacement prescribed?
    pub fixed: Vec<bool>,
    /// Per dof: the prescribed displacement (used where `fixed`).
    pub value: Vec<f64>,
    /// Per dof: external force.
    pub force: Vec<f64>,
}

/// A set of nodes by position.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// Nodes with `min <= x[axis] <= max`.
    Slab { axis: usize, min: f64, max: f64 },
    /// Nodes at distance >= `inner` from `center`.
    Shell { center: Vec3, inner: f64 },
    /// The node nearest to a point.
    Nearest(Vec3),
    /// All nodes.
    All,
}

impl Region {
    pub fn select(&self, net: &Network) -> Vec<u32> {
        match self {
            Region::Slab { axis, min, max } => (0..net.nodes())
                .filter(|&v| (*min..=*max).contains(&net.pos[v][*axis]))
                .map(|v| v as u32)
                .collect(),
            Region::Shell { center, inner } => (0..net.nodes())
                .filter(|&v| norm(&sub(&net.pos[v], center)) >= *inner)
                .map(|v| v as u32)
                .collect(),
            Region::Nearest(p) => (0..net.nodes())
                .min_by(|&a, &b| norm(&sub(&net.pos[a], p)).total_cmp(&norm(&sub(&net.pos[b], p))))
                .map(|v| vec![v as u32])
                .unwrap_or_default(),
            Region::All => (0..net.nodes() as u32).collect(),
        }
    }
}

impl BoundaryConditions {
    pub fn new(net: &Network) -> Self {
        let n = net.dim * net.nodes();
        BoundaryConditions {
            dim: net.dim,
            fixed: vec![false; n],
            value: vec![0.0; n],
            force: vec![0.0; n],
        }
    }

    pub fn fix(&mut self, node: u32) {
        for c in 0..self.dim {
            self.prescribe(node, c, 0.0);
        }
    }

    pub fn prescribe(&mut self, node: u32, component: usize, value: f64) {
        let d = self.dim * node as usize + component;
        self.fixed[d] = true;
        self.value[d] = value;
    }

    pub fn add_force(&mut self, node: u32, f: &[f64]) {
        for c in 0..self.dim {
            self.force[self.dim * node as usize + c] += f[c];
        }
    }

    /// Add the fewest single-dof constraints (value 0) that remove the rigid-body
    /// modes the current constraints leave (3-2-1 in 3D, 2-1 in 2D, on three nodes
    /// far apart). Returns the dofs added.
    pub fn remove_rigid_modes(&mut self, net: &Network) -> Vec<usize> {
        let d = self.dim;
        let modes = rigid_modes(net, None);
        let m = modes.len();
        // Gram matrix of the modes restricted to the fixed dofs
        let mut gram = vec![0.0f64; m * m];
        for (dof, _) in self.fixed.iter().enumerate().filter(|(_, &f)| f) {
            for a in 0..m {
                for b in 0..m {
                    gram[a * m + b] += modes[a][dof] * modes[b][dof];
                }
            }
        }
        let rank = |g: &[f64]| {
            let mat = nalgebra::DMatrix::from_row_slice(m, m, g);
            let scale = mat.diagonal().max().max(1e-300);
            mat.symmetric_eigenvalues()
                .iter()
                .filter(|&&e| e > 1e-9 * scale)
                .count()
        };
        let mut added = Vec::new();
        if rank(&gram) == m || net.nodes() == 0 {
            return added;
        }
        // candidate nodes: far apart
        let a = 0usize;
        let far = |from: &[usize]| {
            (0..net.nodes())
                .max_by(|&x, &y| {
                    let dx: f64 = from
                        .iter()
                        .map(|&f| norm(&sub(&net.pos[x], &net.pos[f])))
                        .sum();
                    let dy: f64 = from
                        .iter()
                        .map(|&f| norm(&sub(&net.pos[y], &net.pos[f])))
                        .sum();
                    dx.total_cmp(&dy)
                })
                .unwrap()
        };
        let b = far(&[a]);
        let a = far(&[b]);
        let c = far(&[a, b]);
        let cands: Vec<usize> = [a, b, c]
            .iter()
            .flat_map(|&v| (0..d).map(move |k| d * v + k))
            .collect();
        let mut current = rank(&gram);
        while current < m {
            let mut best: Option<(usize, usize, Vec<f64>)> = None;
            for &dof in &cands {
                if self.fixed[dof] {
                    continue;
                }
                let mut g = gram.clone();
                for x in 0..m {
                    for y in 0..m {
                        g[x * m + y] += modes[x][dof] * modes[y][dof];
                    }
                }
                let r = rank(&g);
                if best.as_ref().is_none_or(|b| r > b.1) {
                    best = Some((dof, r, g));
                }
            }
            match best {
                Some((dof, r, g)) if r > current => {
                    self.fixed[dof] = true;
                    self.value[dof] = 0.0;
                    gram = g;
                    current = r;
                    added.push(dof);
                }
                _ => break,
            }
        }
        added
    }
}

/// The rigid-body modes of the network's nodes (dim*N each): translations, then
/// rotations about the centroid of `nodes` (all if None). The rotations are
/// divided by the nodes' RMS distance from that centroid, so that every mode has
/// entries of order one whatever the unit of length: the rank tests on their
/// Gram matrices (relative thresholds) then give the same answer for a body
/// 1e-6 or 1e6 across (a0).
pub fn rigid_modes(net: &Network, nodes: Option<&[u32]>) -> Vec<Vec<f64>> {
    let d = net.dim;
    let n = net.nodes();
    let mut centroid = [0.0; 3];
    let count = nodes.map(|s| s.len()).unwrap_or(n).max(1) as f64;
    let mut acc = |p: &Vec3| (0..3).for_each(|k| centroid[k] += p[k] / count);
    match nodes {
        Some(s) => s.iter().for_each(|&v| acc(&net.pos[v as usize])),
        None => net.pos.iter().for_each(&mut acc),
    }
    let mut r2 = 0.0;
    let mut acc2 = |p: &Vec3| r2 += sub(p, &centroid).iter().map(|x| x * x).sum::<f64>() / count;
    match nodes {
        Some(s) => s.iter().for_each(|&v| acc2(&net.pos[v as usize])),
        None => net.pos.iter().for_each(&mut acc2),
    }
    let radius = if r2.sqrt() > 0.0 && r2.is_finite() {
        r2.sqrt()
    } else {
        1.0
    };
    let nmodes = if d == 3 { 6 } else { 3 };
    let mut modes = vec![vec![0.0; d * n]; nmodes];
    for v in 0..n {
        let x = sub(&net.pos[v], &centroid).map(|c| c / radius);
        for k in 0..d {
            modes[k][d * v + k] = 1.0;
        }
        if d == 3 {
            // rotations about x, y, z: omega x r
            modes[3][3 * v + 1] = -x[2];
            modes[3][3 * v + 2] = x[1];
            modes[4][3 * v] = x[2];
            modes[4][3 * v + 2] = -x[0];
            modes[5][3 * v] = -x[1];
            modes[5][3 * v + 1] = x[0];
        } else {
            modes[2][2 * v] = -x[1];
            modes[2][2 * v + 1] = x[0];
        }
    }
    modes
}
