//! The geometrically exact springs' internal force and elastic energy on the
//! free dofs, node by node, without a matrix: the explicit integrator's
//! f_int(u) for `nonlinear` springs. Held components are zero, as in the
//! linear operator whose neighbour lists it walks. For each spring end of
//! node v with rest vector r0 from v to its neighbour w, du = u_w - u_v,
//! r = r0 + du and stretch = (pre + 2 r0.du + du.du) / (|r| + rest)
//! (`assemble::energy_and_gradient`'s, free of cancellation), v takes
//! -k stretch r / |r|, with one square root and one division
//! (1 / ((|r| + rest) |r|) gives both the stretch and the force).
//!
//! Each spring is computed at both its ends. That needs no scatter: rows are
//! independent, each summed in a fixed order, so a call has the same bits on
//! any thread count. A spring loop that stores each spring's force and sums
//! them per node does half the arithmetic but was no faster on this
//! kernel's machine (the per-node gather of the springs' forces costs what
//! the arithmetic saves, benches/dynamics.rs `--case kernel=`). An end holds
//! its neighbour's first row, so a neighbour with every component free is
//! one load, and its code into the table of the distinct (k, r0, rest,
//! pre): a lattice has a few dozen.

use rayon::prelude::*;

use super::{distinct, SpringOperator};
use crate::network::Network;
use crate::solve::csr::{chunk_ranges, split_lengths};

/// Flags of an end: the node is the spring's second (its rest vector
/// reversed)...
const REVERSED: u32 = 1 << 31;
/// ... and the neighbour has a held component (its displacement is loaded
/// component by component, and when it has nothing free the spring's energy
/// is the node's alone).
const PARTIAL: u32 = 1 << 30;
const INDEX: u32 = PARTIAL - 1;

/// Nodes a task computes (their partial energies are added in order).
const NODES: usize = 4096;

/// The exact springs of a [`SpringOperator`]'s network.
pub struct ExactSprings {
    /// Per spring end of the operator (its `nbr` order): the neighbour's
    /// first row (`base`, so that a neighbour with every component free is
    /// one load of 3 consecutive values) with the flags above...
    cols: Vec<u32>,
    /// ... and its code into `table`.
    codes: Vec<u32>,
    /// (k, r0 from the first node to the second, rest, pre) of each
    /// distinct spring, pre = |r0|^2 - rest^2 (0 when rest is |r0| to its
    /// round-off, as the static solver has it).
    table: Vec<[f64; 6]>,
    /// The energy of the springs between nodes with nothing free (constant).
    held: f64,
}

impl ExactSprings {
    /// The exact springs of `net`, whose linear operator is `op`.
    pub fn new(net: &Network, op: &SpringOperator) -> ExactSprings {
        let (spring_code, table) = distinct(net.springs.len(), |s| {
            let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
            let r0 = [0, 1, 2].map(|c| net.pos[j][c] - net.pos[i][c]);
            let rest = net.springs.rest[s];
            let pre = crate::solve::assemble::prestress(&r0, rest);
            [net.springs.k[s], r0[0], r0[1], r0[2], rest, pre]
        });
        assert!(
            (op.nrows as u64) < INDEX as u64 && table.len() < INDEX as usize,
            "rows and codes fit below the flags"
        );
        let free = |v: u32| op.mask[v as usize] != 0;
        let held = (0..net.springs.len())
            .filter(|&s| !free(net.springs.i[s]) && !free(net.springs.j[s]))
            .map(|s| {
                let [k, x, y, z, rest, pre] = table[spring_code[s] as usize];
                let stretch = pre / ((x * x + y * y + z * z).sqrt() + rest);
                0.5 * k * stretch * stretch
            })
            .sum();
        // the operator's ends are node by node, sorted by neighbour: the
        // same sort here puts each end's spring at an end of its neighbour
        // (ends to one neighbour are interchangeable there)
        let (off, adj) = net.adjacency();
        let mut cols = Vec::with_capacity(op.nbr.len());
        let mut codes = Vec::with_capacity(op.nbr.len());
        let mut list: Vec<(u32, u32)> = Vec::new();
        let all = (1u8 << net.dim) - 1;
        for v in 0..net.nodes() {
            if op.mask[v] == 0 {
                continue;
            }
            list.clear();
            list.extend(adj[off[v] as usize..off[v + 1] as usize].iter().copied());
            list.sort_unstable();
            for &(j, s) in &list {
                debug_assert_eq!(op.nbr[cols.len()], j, "node {v}: the operator's end");
                let second = net.springs.i[s as usize] as usize != v;
                // 2D nodes and springs from a node to itself take the slow path too
                let partial = net.dim != 3 || op.mask[j as usize] != all || j as usize == v;
                cols.push(
                    op.base[j as usize]
                        | if second { REVERSED } else { 0 }
                        | if partial { PARTIAL } else { 0 },
                );
                codes.push(spring_code[s as usize]);
            }
        }
        assert_eq!(cols.len(), op.nbr.len(), "one spring per end");
        ExactSprings {
            cols,
            codes,
            table,
            held,
        }
    }

    /// f_int(u) into `out` (both free-dof vectors) and the elastic energy.
    pub fn force(&self, op: &SpringOperator, u: &[f64], out: &mut [f64]) -> f64 {
        let n = op.mask.len();
        let d = op.dim;
        let chunks = chunk_ranges(n, NODES);
        let outs = split_lengths(
            out,
            chunks
                .iter()
                .map(|v| (op.base[v.end] - op.base[v.start]) as usize),
        );
        let parts: Vec<f64> = chunks
            .into_par_iter()
            .zip(outs)
            .map(|(nodes, out)| {
                let mut k = 0;
                let mut energy = 0.0;
                for v in nodes {
                    let m = op.mask[v];
                    if m == 0 {
                        continue;
                    }
                    let (f, e) = self.node(op, u, v);
                    energy += e;
                    for (c, &fc) in f.iter().enumerate().take(d) {
                        if m & (1 << c) != 0 {
                            out[k] = fc;
                            k += 1;
                        }
                    }
                }
                energy
            })
            .collect();
        self.held + parts.iter().sum::<f64>()
    }

    /// Node v's internal force and its share of the springs' energy: half
    /// of each spring's with a neighbour that has a free component (the
    /// neighbour adds the other half), all of it with one that has none.
    #[inline(always)]
    fn node(&self, op: &SpringOperator, u: &[f64], v: usize) -> ([f64; 3], f64) {
        let uv = op.load(u, v);
        let mut f = [0.0; 3];
        let mut e = 0.0;
        for t in op.ptr[v]..op.ptr[v + 1] {
            let col = self.cols[t];
            let b = (col & INDEX) as usize;
            let (uw, share) = if col & PARTIAL == 0 {
                ([u[b], u[b + 1], u[b + 2]], 0.25)
            } else {
                let w = op.nbr[t] as usize;
                if w == v {
                    continue; // a spring from v to itself stretches by nothing
                }
                (op.load(u, w), if op.mask[w] == 0 { 0.5 } else { 0.25 })
            };
            let [k, x, y, z, rest, pre] = self.table[self.codes[t] as usize];
            let s = if col & REVERSED != 0 { -1.0 } else { 1.0 };
            let r0 = [s * x, s * y, s * z];
            let du = [uw[0] - uv[0], uw[1] - uv[1], uw[2] - uv[2]];
            let r = [r0[0] + du[0], r0[1] + du[1], r0[2] + du[2]];
            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            let num = pre
                + 2.0 * (r0[0] * du[0] + r0[1] * du[1] + r0[2] * du[2])
                + (du[0] * du[0] + du[1] * du[1] + du[2] * du[2]);
            // stretch = num / (len + rest), the force k stretch / len
            let q = 1.0 / ((len + rest) * len);
            let g = k * num * q;
            let stretch = num * q * len;
            f[0] -= g * r[0];
            f[1] -= g * r[1];
            f[2] -= g * r[2];
            e += share * k * stretch * stretch;
        }
        (f, e)
    }
}
