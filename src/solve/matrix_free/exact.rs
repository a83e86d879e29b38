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
//! pre): a lattice has a few dozen. When the operator's nodes share
//! patterns, so do these ends, and four interior nodes are computed at once
//! (`lanes`).

use rayon::prelude::*;

use super::lanes::{self, Step, LANES};
use super::patterns::Patterns;
use super::{distinct, load_at, SpringOperator};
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

/// Where a node's spring ends are: as the operator has its own.
enum Ends {
    /// Per end of the operator's lists (their order): the neighbour's first
    /// row (`base`, so that a neighbour with every component free is one
    /// load of 3 consecutive values) with the flags above, and its code
    /// into `table`.
    Listed { cols: Vec<u32>, codes: Vec<u32> },
    /// Per node its pattern's (a lattice's nodes share a few): see
    /// `patterns`, and when the exact springs have too many (rest lengths
    /// that vary from spring to spring), each node its own.
    Patterned(Patterns<End>),
}

/// A spring end relative to its node v: the neighbour v + node, whose
/// components are rows from base[v] + row on (those of `mask` set), the
/// spring's code and whether v is its second node.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub(super) struct End {
    pub node: i32,
    pub row: i32,
    pub code: u32,
    pub mask: u8,
    pub reversed: bool,
}

/// The exact springs of a [`SpringOperator`]'s network.
pub struct ExactSprings {
    ends: Ends,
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
        let sorted = |v: usize, list: &mut Vec<(u32, u32)>| {
            list.clear();
            if op.mask[v] != 0 {
                list.extend(adj[off[v] as usize..off[v + 1] as usize].iter().copied());
                list.sort_unstable();
            }
            debug_assert!(list.iter().map(|e| e.0).eq(op.ends_of(v).map(|e| e.0)));
        };
        let second = |v: usize, s: u32| net.springs.i[s as usize] as usize != v;
        let ends = if op.patterned() {
            let relative = |v: usize, out: &mut Vec<End>| {
                let mut list = Vec::new();
                sorted(v, &mut list);
                let (b, w) = (op.base[v] as i64, v as i64);
                out.extend(list.iter().map(|&(j, s)| End {
                    node: (j as i64 - w) as i32,
                    row: (op.base[j as usize] as i64 - b) as i32,
                    code: spring_code[s as usize],
                    mask: op.mask[j as usize],
                    reversed: second(v, s),
                }));
            };
            let n = net.nodes();
            Ends::Patterned(
                Patterns::find(n, relative).unwrap_or_else(|| Patterns::each(n, relative)),
            )
        } else {
            let mut cols = Vec::new();
            let mut codes = Vec::new();
            let mut list = Vec::new();
            let all = (1u8 << net.dim) - 1;
            for v in 0..net.nodes() {
                sorted(v, &mut list);
                for &(j, s) in &list {
                    // 2D nodes and springs from a node to itself take the slow path too
                    let partial = net.dim != 3 || op.mask[j as usize] != all || j as usize == v;
                    cols.push(
                        op.base[j as usize]
                            | if second(v, s) { REVERSED } else { 0 }
                            | if partial { PARTIAL } else { 0 },
                    );
                    codes.push(spring_code[s as usize]);
                }
            }
            Ends::Listed { cols, codes }
        };
        ExactSprings { ends, table, held }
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
        let wide = lanes::available();
        let parts: Vec<f64> = chunks
            .into_par_iter()
            .zip(outs)
            .map(|(nodes, out)| {
                let mut k = 0;
                let mut energy = 0.0;
                let end = nodes.end;
                lanes::walk(
                    nodes,
                    |v| self.lanes_at(op, wide, v, end),
                    |step| match step {
                        Step::Lanes { first, done, ends } => {
                            let (at, b) = (k - 3 * done, op.base[first] as usize);
                            // SAFETY: `available` said the CPU has the lanes' AVX2
                            let e = unsafe {
                                lanes::exact(ends, &self.table, u, b, &mut out[at..at + 12])
                            };
                            // node by node, as below, each node once
                            e[done..].iter().for_each(|e| energy += e);
                            k = at + 3 * LANES;
                        }
                        Step::One(v) => {
                            let m = op.mask[v];
                            if m == 0 {
                                return;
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
                    },
                );
                energy
            })
            .collect();
        self.held + parts.iter().sum::<f64>()
    }

    /// The ends shared by nodes v..v + LANES (below `end`) when they can be
    /// computed side by side (`SpringOperator::group`).
    #[inline(always)]
    fn lanes_at(&self, op: &SpringOperator, wide: bool, v: usize, end: usize) -> Option<&[End]> {
        match &self.ends {
            Ends::Patterned(p) => op.group(p, wide, v, end),
            Ends::Listed { .. } => None,
        }
    }

    /// Node v's internal force and its share of the springs' energy: half
    /// of each spring's with a neighbour that has a free component (the
    /// neighbour adds the other half), all of it with one that has none.
    #[inline(always)]
    fn node(&self, op: &SpringOperator, u: &[f64], v: usize) -> ([f64; 3], f64) {
        let uv = op.load(u, v);
        let mut f = [0.0; 3];
        let mut e = 0.0;
        match &self.ends {
            Ends::Listed { cols, codes } => {
                let super::Ends::Listed { ptr, nbr, .. } = &op.ends else {
                    unreachable!("listed exact springs go with listed operators")
                };
                for t in ptr[v]..ptr[v + 1] {
                    let col = cols[t];
                    let b = (col & INDEX) as usize;
                    let (uw, share) = if col & PARTIAL == 0 {
                        ([u[b], u[b + 1], u[b + 2]], 0.25)
                    } else {
                        let w = nbr[t] as usize;
                        if w == v {
                            continue; // a spring from v to itself stretches by nothing
                        }
                        (op.load(u, w), if op.mask[w] == 0 { 0.5 } else { 0.25 })
                    };
                    let entry = &self.table[codes[t] as usize];
                    spring(&mut f, &mut e, &uv, &uw, share, entry, col & REVERSED != 0);
                }
            }
            Ends::Patterned(p) => {
                let b = op.base[v] as i64;
                for end in p.of(v) {
                    if end.node == 0 {
                        continue; // a spring from v to itself stretches by nothing
                    }
                    let uw = load_at(u, (b + end.row as i64) as usize, end.mask);
                    let share = if end.mask == 0 { 0.5 } else { 0.25 };
                    let entry = &self.table[end.code as usize];
                    spring(&mut f, &mut e, &uv, &uw, share, entry, end.reversed);
                }
            }
        }
        (f, e)
    }
}

/// Adds one exact spring's force on its node (displacement uv, the
/// neighbour's uw) to f and its share of the energy to e.
#[inline(always)]
fn spring(
    f: &mut [f64; 3],
    e: &mut f64,
    uv: &[f64; 3],
    uw: &[f64; 3],
    share: f64,
    entry: &[f64; 6],
    reversed: bool,
) {
    let [k, x, y, z, rest, pre] = *entry;
    let s = if reversed { -1.0 } else { 1.0 };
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
    *e += share * k * stretch * stretch;
}

#[cfg(test)]
impl ExactSprings {
    /// Nodes whose forces are computed four at a time, as
    /// `SpringOperator::nodes_in_lanes` counts them.
    pub(crate) fn nodes_in_lanes(&self, op: &SpringOperator) -> usize {
        let n = op.mask.len();
        lanes::count(n, |v| self.lanes_at(op, lanes::available(), v, n))
    }
}
