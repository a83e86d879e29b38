//! Stiffness of the free degrees of freedom, assembled straight into CSR: the
//! pattern is built once from the node adjacency (no triplet list), each spring
//! remembers where its off-diagonal blocks sit, and values are refilled in place
//! when k or the state changes. Also the spring forces of a displacement field.
//!
//! Angular springs (2D Kirkwood model, physics.md 3.5) couple three nodes: the
//! angle theta at `center` from its bond to `a` to its bond to `b`, energy
//! (beta/2)(theta - rest)^2. With g = d theta / dx and H its Hessian, the force is
//! beta (theta - rest) g, the linear stiffness beta g g^T and the exact tangent
//! beta g g^T + beta (theta - rest) H (`angle.rs`).

use crate::geometry::sub;
use crate::network::Network;
use crate::solve::angle::{angle_nodes, angle_state, linear_change, ANGLE_NODES};
use crate::solve::bc::BoundaryConditions;
use crate::solve::csr::Csr;

pub const NONE: u32 = u32::MAX;

/// Numbering of the free dofs (dof = dim * node + component).
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    pub dim: usize,
    /// Per dof: its free index, or NONE when prescribed.
    pub free: Vec<u32>,
    /// Per free index: its dof.
    pub dof: Vec<u32>,
}

impl DofMap {
    pub fn new(bc: &BoundaryConditions) -> Self {
        let mut free = vec![NONE; bc.fixed.len()];
        let mut dof = Vec::new();
        for (d, &fixed) in bc.fixed.iter().enumerate() {
            if !fixed {
                free[d] = dof.len() as u32;
                dof.push(d as u32);
            }
        }
        DofMap {
            dim: bc.dim,
            free,
            dof,
        }
    }

    pub fn len(&self) -> usize {
        self.dof.len()
    }

    pub fn is_empty(&self) -> bool {
        self.dof.is_empty()
    }

    pub fn node_of(&self, free_index: usize) -> u32 {
        self.dof[free_index] / self.dim as u32
    }

    fn nfree(&self, node: usize) -> u32 {
        (0..self.dim)
            .filter(|&c| self.free[self.dim * node + c] != NONE)
            .count() as u32
    }

    /// The full dof vector of free values `x` and, where a dof is prescribed,
    /// its value in `prescribed` (a full dof vector).
    pub fn full(&self, x: &[f64], prescribed: &[f64]) -> Vec<f64> {
        self.free
            .iter()
            .enumerate()
            .map(|(d, &f)| {
                if f == NONE {
                    prescribed[d]
                } else {
                    x[f as usize]
                }
            })
            .collect()
    }

    /// Gather the free entries of a full dof vector.
    pub fn gather(&self, full: &[f64]) -> Vec<f64> {
        self.dof.iter().map(|&d| full[d as usize]).collect()
    }
}

/// The stiffness matrix of the free dofs and where each spring writes into it.
#[derive(Debug, Clone)]
pub struct Stiffness {
    pub matrix: Csr,
    /// Per spring: offset of node j's column block in node i's rows, and of i's in j's.
    spring_pos: Vec<[u32; 2]>,
    /// Per node: offset of its own column block in its rows.
    diag_pos: Vec<u32>,
    /// Per node: its first free row (NONE if it has none).
    first_row: Vec<u32>,
    /// Per angle: for each ordered pair (p, q) of its nodes (center, a, b), the
    /// offset of q's column block in p's rows.
    angle_pos: Vec<[u32; 9]>,
}

impl Stiffness {
    /// Build the pattern for the free dofs of `dofs` (values zero).
    pub fn pattern(net: &Network, dofs: &DofMap) -> Self {
        let d = net.dim;
        let n = net.nodes();
        let (off, adj) = net.adjacency();
        // the node pairs an angle couples, both ways (center-a and center-b are
        // usually springs too, a-b in a triangle as well; duplicates merge below)
        let (aoff, aadj) = angle_adjacency(net);
        let mut spring_pos = vec![[NONE; 2]; net.springs.len()];
        let mut diag_pos = vec![NONE; n];
        let mut first_row = vec![NONE; n];
        let mut row_ptr = Vec::with_capacity(dofs.len() + 1);
        row_ptr.push(0usize);
        let mut col: Vec<u32> = Vec::new();
        let mut entries: Vec<(u32, u32)> = Vec::new();
        let mut cols_of_node: Vec<u32> = Vec::new();
        for i in 0..n {
            let nf = dofs.nfree(i);
            if nf == 0 {
                continue;
            }
            entries.clear();
            entries.extend_from_slice(&adj[off[i] as usize..off[i + 1] as usize]);
            entries.extend(
                aadj[aoff[i] as usize..aoff[i + 1] as usize]
                    .iter()
                    .map(|&m| (m, ANGLE)),
            );
            entries.push((i as u32, NONE));
            entries.sort_unstable();
            cols_of_node.clear();
            let mut last = NONE;
            let mut last_pos = 0u32;
            for &(m, s) in &entries {
                let pos = if m == last {
                    last_pos
                } else {
                    let p = cols_of_node.len() as u32;
                    for c in 0..d {
                        let f = dofs.free[d * m as usize + c];
                        if f != NONE {
                            cols_of_node.push(f);
                        }
                    }
                    last = m;
                    last_pos = p;
                    p
                };
                if s == NONE {
                    diag_pos[i] = pos;
                } else if s != ANGLE {
                    let side = if net.springs.i[s as usize] as usize == i {
                        0
                    } else {
                        1
                    };
                    spring_pos[s as usize][side] = pos;
                }
            }
            first_row[i] = (row_ptr.len() - 1) as u32;
            for _ in 0..nf {
                col.extend_from_slice(&cols_of_node);
                row_ptr.push(col.len());
            }
        }
        let nnz = col.len();
        let mut k = Stiffness {
            matrix: Csr {
                nrows: dofs.len(),
                ncols: dofs.len(),
                row_ptr,
                col,
                val: vec![0.0; nnz],
            },
            spring_pos,
            diag_pos,
            first_row,
            angle_pos: Vec::new(),
        };
        k.angle_pos = (0..net.angles.len())
            .map(|t| {
                let nodes = angle_nodes(net, t);
                let mut pos = [NONE; 9];
                for (p, &row) in nodes.iter().enumerate() {
                    for (q, &column) in nodes.iter().enumerate() {
                        pos[3 * p + q] = k.block_offset(dofs, row, column);
                    }
                }
                pos
            })
            .collect();
        k
    }

    /// Offset of `col_node`'s column block in `row_node`'s rows (NONE when
    /// either has no free dof or the pattern does not couple them). Each row's
    /// columns are sorted, and a node's free dofs are consecutive.
    fn block_offset(&self, dofs: &DofMap, row_node: usize, col_node: usize) -> u32 {
        let d = dofs.dim;
        let Some(first) = (0..d)
            .map(|c| dofs.free[d * col_node + c])
            .find(|&f| f != NONE)
        else {
            return NONE;
        };
        if self.first_row[row_node] == NONE {
            return NONE;
        }
        let r = self.first_row[row_node] as usize;
        let cols = &self.matrix.col[self.matrix.row_ptr[r]..self.matrix.row_ptr[r + 1]];
        cols.binary_search(&first).map_or(NONE, |p| p as u32)
    }

    /// Refill the values. `u` = None: the linear stiffness of the unstressed
    /// network, sum k n n^T. `u` = Some(full dof vector): the tangent at x = X + u,
    /// k n n^T + (f/L)(I - n n^T); with `drop_compressed` the geometric part of
    /// compressed springs (f < 0) is left out, which keeps the tangent positive
    /// semi-definite when the exact one is not.
    pub fn fill(&mut self, net: &Network, dofs: &DofMap, u: Option<&[f64]>, drop_compressed: bool) {
        let d = net.dim;
        self.matrix.val.iter_mut().for_each(|v| *v = 0.0);
        for s in 0..net.springs.len() {
            let block = spring_block(net, s, u, drop_compressed);
            self.scatter(net, dofs, d, s, &block, 1.0);
        }
        for t in 0..net.angles.len() {
            let st = angle_state(net, t, u);
            let beta = net.angles.beta[t];
            // without the curvature term (theta - rest) H, which is indefinite,
            // when a positive semi-definite tangent is asked for
            let geo = if u.is_none() || drop_compressed {
                0.0
            } else {
                beta * st.excess
            };
            let nodes = angle_nodes(net, t);
            for p in 0..3 {
                for q in 0..3 {
                    let mut block = [[0.0; 3]; 3];
                    for (a, row) in block.iter_mut().enumerate().take(2) {
                        for (c, v) in row.iter_mut().enumerate().take(2) {
                            *v = beta * st.grad[2 * p + a] * st.grad[2 * q + c]
                                + geo * st.hess[2 * p + a][2 * q + c];
                        }
                    }
                    let pos = self.angle_pos[t][3 * p + q];
                    self.add_block(dofs, d, nodes[p], nodes[q], pos, &block, 1.0);
                }
            }
        }
    }

    /// Add `factor` times spring s's linear stiffness (the unstressed block
    /// k n n^T) into the matrix: -1.0 removes a broken spring in O(1), keeping
    /// the pattern (and so any symbolic factorisation) unchanged.
    pub fn add_spring(&mut self, net: &Network, dofs: &DofMap, s: usize, factor: f64) {
        let block = spring_block(net, s, None, false);
        self.scatter(net, dofs, net.dim, s, &block, factor);
    }

    /// Add `factor` times spring s's block into its four places.
    fn scatter(
        &mut self,
        net: &Network,
        dofs: &DofMap,
        d: usize,
        s: usize,
        block: &[[f64; 3]; 3],
        factor: f64,
    ) {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        self.add_block(dofs, d, i, i, self.diag_pos[i], block, factor);
        self.add_block(dofs, d, j, j, self.diag_pos[j], block, factor);
        self.add_block(dofs, d, i, j, self.spring_pos[s][0], block, -factor);
        self.add_block(dofs, d, j, i, self.spring_pos[s][1], block, -factor);
    }

    /// Index in the value array of each free row's diagonal entry.
    pub fn diagonal_positions(&self) -> Vec<usize> {
        (0..self.matrix.nrows)
            .map(|r| {
                let (start, end) = (self.matrix.row_ptr[r], self.matrix.row_ptr[r + 1]);
                (start..end)
                    .find(|&p| self.matrix.col[p] as usize == r)
                    .expect("every free row has its diagonal in the pattern")
            })
            .collect()
    }

    #[allow(clippy::too_many_arguments)]
    fn add_block(
        &mut self,
        dofs: &DofMap,
        d: usize,
        row_node: usize,
        col_node: usize,
        pos: u32,
        block: &[[f64; 3]; 3],
        sign: f64,
    ) {
        if self.first_row[row_node] == NONE || pos == NONE {
            return;
        }
        let mut row = self.first_row[row_node] as usize;
        for c in 0..d {
            if dofs.free[d * row_node + c] == NONE {
                continue;
            }
            let start = self.matrix.row_ptr[row] + pos as usize;
            let mut k = 0;
            for e in 0..d {
                if dofs.free[d * col_node + e] != NONE {
                    self.matrix.val[start + k] += sign * block[c][e];
                    k += 1;
                }
            }
            row += 1;
        }
    }
}

/// Marks an angle coupling in the pattern's entry list.
const ANGLE: u32 = NONE - 1;

/// For node v, `adj[off[v]..off[v+1]]` are the nodes an angle couples it with.
fn angle_adjacency(net: &Network) -> (Vec<u32>, Vec<u32>) {
    let n = net.nodes();
    let mut off = vec![0u32; n + 1];
    for t in 0..net.angles.len() {
        for w in ANGLE_NODES {
            off[angle_nodes(net, t)[w] + 1] += 2;
        }
    }
    for v in 0..n {
        off[v + 1] += off[v];
    }
    let mut fill = off.clone();
    let mut adj = vec![0u32; off[n] as usize];
    for t in 0..net.angles.len() {
        for w in ANGLE_NODES {
            let v = angle_nodes(net, t)[w];
            for o in ANGLE_NODES.into_iter().filter(|&o| o != w) {
                adj[fill[v] as usize] = angle_nodes(net, t)[o] as u32;
                fill[v] += 1;
            }
        }
    }
    (off, adj)
}

/// Spring direction, current length and tension at displacement u (or rest).
/// The stretch is computed without cancellation: len - rest =
/// ((|r0| - rest)(|r0| + rest) + 2 r0.du + du.du) / (len + rest), with r0 the
/// rest vector and du the relative displacement, so that it keeps its
/// relative precision however small the strain (|r0 + du| - rest loses all
/// of it below a strain of about 1e-16, and most of it at 1e-10: the force
/// residual of a tiny load would then sit on a round-off floor far above
/// Newton's relative tolerance).
fn spring_state(net: &Network, s: usize, u: Option<&[f64]>) -> ([f64; 3], f64, f64) {
    let d = net.dim;
    let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
    let r0 = sub(&net.pos[j], &net.pos[i]);
    let mut du = [0.0; 3];
    if let Some(u) = u {
        for c in 0..d {
            du[c] = u[d * j + c] - u[d * i + c];
        }
    }
    let r = [r0[0] + du[0], r0[1] + du[1], r0[2] + du[2]];
    let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let n = [r[0] / len, r[1] / len, r[2] / len];
    let rest = net.springs.rest[s];
    let num = prestress(&r0, rest)
        + 2.0 * (r0[0] * du[0] + r0[1] * du[1] + r0[2] * du[2])
        + (du[0] * du[0] + du[1] * du[1] + du[2] * du[2]);
    let stretch = num / (len + rest);
    let tension = net.springs.k[s] * stretch;
    (n, len, tension)
}

/// |r0|^2 - rest^2 of a spring with rest vector r0: the numerator of its
/// stretch at zero displacement. A rest length that is the node distance up
/// to its round-off (a lattice's a * sqrt(2) against the computed |r0|) is
/// the unstressed reference the linear model assumes, not a pre-stress of
/// k * 1e-16 a: that would set an absolute floor under the residual of small
/// loads.
pub(crate) fn prestress(r0: &[f64; 3], rest: f64) -> f64 {
    let len0 = (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]).sqrt();
    if (len0 - rest).abs() <= 8.0 * f64::EPSILON * rest {
        0.0
    } else {
        (len0 - rest) * (len0 + rest)
    }
}

fn spring_block(
    net: &Network,
    s: usize,
    u: Option<&[f64]>,
    drop_compressed: bool,
) -> [[f64; 3]; 3] {
    let k = net.springs.k[s];
    let (n, len, f) = spring_state(net, s, u);
    let geo = if u.is_none() || (drop_compressed && f < 0.0) {
        0.0
    } else {
        f / len
    };
    let mut b = [[0.0; 3]; 3];
    for a in 0..3 {
        for c in 0..3 {
            let nn = n[a] * n[c];
            b[a][c] = k * nn + geo * (if a == c { 1.0 } else { 0.0 } - nn);
        }
    }
    b
}

/// Linearised tension of spring s under displacement u (tension positive) and
/// its unit direction from node i to node j of the unstressed network.
pub fn linear_tension(net: &Network, u: &[f64], s: usize) -> (f64, [f64; 3]) {
    let d = net.dim;
    let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
    let r = sub(&net.pos[j], &net.pos[i]);
    let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let n = [r[0] / len, r[1] / len, r[2] / len];
    let stretch: f64 = (0..d).map(|c| n[c] * (u[d * j + c] - u[d * i + c])).sum();
    (net.springs.k[s] * stretch, n)
}

/// Linearised spring forces of a displacement field: out = K u (full dofs), with
/// K the stiffness of the unstressed network.
pub fn linear_forces(net: &Network, u: &[f64], out: &mut [f64]) {
    let d = net.dim;
    out.iter_mut().for_each(|v| *v = 0.0);
    for s in 0..net.springs.len() {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        let (f, n) = linear_tension(net, u, s);
        for c in 0..d {
            out[d * j + c] += f * n[c];
            out[d * i + c] -= f * n[c];
        }
    }
    for t in 0..net.angles.len() {
        // beta g (g . u)
        let (change, st) = linear_change(net, t, u);
        let m = net.angles.beta[t] * change;
        for (p, &v) in angle_nodes(net, t).iter().enumerate() {
            out[2 * v] += m * st.grad[2 * p];
            out[2 * v + 1] += m * st.grad[2 * p + 1];
        }
    }
}

/// Exact spring energy and its gradient (internal forces) at displacement u.
/// `flow`, if given, receives per dof the sum of |spring force component| meeting
/// there: the force level that sets the round-off floor of the gradient.
pub fn energy_and_gradient(
    net: &Network,
    u: &[f64],
    grad: &mut [f64],
    mut flow: Option<&mut [f64]>,
) -> f64 {
    let d = net.dim;
    grad.iter_mut().for_each(|v| *v = 0.0);
    if let Some(f) = flow.as_deref_mut() {
        f.iter_mut().for_each(|v| *v = 0.0);
    }
    let mut e = 0.0;
    for s in 0..net.springs.len() {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        let (n, _, f) = spring_state(net, s, Some(u));
        // f = k * stretch (computed without cancellation)
        let k = net.springs.k[s];
        e += if k > 0.0 { 0.5 * f * f / k } else { 0.0 };
        for c in 0..d {
            grad[d * j + c] += f * n[c];
            grad[d * i + c] -= f * n[c];
        }
        if let Some(fl) = flow.as_deref_mut() {
            for c in 0..d {
                fl[d * j + c] += (f * n[c]).abs();
                fl[d * i + c] += (f * n[c]).abs();
            }
        }
    }
    for t in 0..net.angles.len() {
        let st = angle_state(net, t, Some(u));
        let beta = net.angles.beta[t];
        e += 0.5 * beta * st.excess * st.excess;
        let m = beta * st.excess;
        for (p, w) in ANGLE_NODES.into_iter().enumerate() {
            let v = angle_nodes(net, t)[w];
            for c in 0..2 {
                grad[2 * v + c] += m * st.grad[2 * p + c];
                if let Some(fl) = flow.as_deref_mut() {
                    fl[2 * v + c] += (m * st.grad[2 * p + c]).abs();
                }
            }
        }
    }
    e
}
