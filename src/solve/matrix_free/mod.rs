//! The linear stiffness of the unstressed network applied spring by spring,
//! without a stored matrix: (K x)_i = sum over the springs s = (i, j) of node i
//! of k_s n_s (n_s . (x_i - x_j)), with n_s the unit rest direction and
//! prescribed components of x taken as zero. Each node keeps its neighbours
//! and a code into a table of the distinct (k, n) of its springs: a lattice
//! has a few dozen (springs equal to 2^-44 share one), so the operator holds
//! 8 bytes per spring end where f64 CSR
//! holds about 36, and a product streams a fifth of the bytes. Rows are
//! computed independently, each in a fixed order, so a product has the same
//! bits for any thread count. Nodes whose ends look alike (a lattice's) share
//! one list of them, relative to the node (`patterns`): a node is then 4
//! bytes. Springs only: a network with angular springs
//! keeps its assembled matrix. Hand-written: the operator is the physics of
//! this crate's networks, no sparse crate knows it. `exact` walks the same
//! lists for the geometrically exact springs' force.

pub mod exact;
mod lanes;
pub mod patterns;

pub use lanes::available as lanes_available;

use rayon::prelude::*;
use rustc_hash::FxHashMap;
use std::sync::OnceLock;

use crate::network::Network;
use crate::solve::amg::row_groups::{RowGroups, RowView};
use crate::solve::assemble::{DofMap, NONE};
use crate::solve::csr::{chunk_ranges, split_lengths};
use crate::solve::operator::Operator;
use lanes::{Step, LANES};
use patterns::Patterns;

/// The free-dof stiffness of a network without angular springs, matrix-free.
pub struct SpringOperator {
    nrows: usize,
    dim: usize,
    /// Free dofs before node v (nodes + 1 entries): node v's free components
    /// are rows `base[v]..base[v + 1]`.
    base: Vec<u32>,
    /// Bit c set when component c of node v is free.
    mask: Vec<u8>,
    /// The node of each row.
    row_node: Vec<u32>,
    /// Each node's spring ends, by neighbour (none for a node with nothing
    /// free).
    ends: Ends,
    /// (k, n_x, n_y, n_z) of each distinct spring.
    table: Vec<[f64; 4]>,
    /// Entries the assembled matrix would hold.
    nnz: usize,
    /// The f32 rows of the nodes of each (pattern, own mask), when
    /// patterned: the multigrid set-up reads them instead of computing each
    /// node's. Found on its first read (the explicit integrator reads none).
    shared: OnceLock<FxHashMap<(u32, u8), SharedRows>>,
}

/// Rows of the assembled matrix shared by the nodes of one pattern and
/// mask: the columns relative to the node's first row, and the values as
/// `fill_node` writes them.
struct SharedRows {
    cols: Vec<i32>,
    vals: Vec<f32>,
}

/// Where a node's spring ends are.
enum Ends {
    /// Node v's are `ptr[v]..ptr[v + 1]` of `nbr` and `code`.
    Listed {
        ptr: Vec<usize>,
        nbr: Vec<u32>,
        code: Vec<u32>,
    },
    /// Node v's are its pattern's, relative to v.
    Patterned(Patterns<End>),
}

/// A spring end relative to its node v: the neighbour v + node, whose
/// components are rows from base[v] + row on (those of `mask` set), and
/// the spring's code.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct End {
    node: i32,
    row: i32,
    code: u32,
    mask: u8,
}

/// Node v's (neighbour, code) per spring end, by neighbour.
enum EndsOf<'a> {
    Listed(std::iter::Zip<std::slice::Iter<'a, u32>, std::slice::Iter<'a, u32>>),
    Patterned(i64, std::slice::Iter<'a, End>),
}

impl Iterator for EndsOf<'_> {
    type Item = (u32, u32);
    fn next(&mut self) -> Option<(u32, u32)> {
        match self {
            EndsOf::Listed(it) => it.next().map(|(&j, &c)| (j, c)),
            EndsOf::Patterned(v, it) => it.next().map(|e| ((*v + e.node as i64) as u32, e.code)),
        }
    }
}

/// Most distinct springs the table dedups; a network with more (a random
/// network: every spring its own length and direction) gets one entry per
/// spring.
const DISTINCT_CAP: usize = 1 << 16;

/// Springs whose table entries are found together.
const CHUNK: usize = 1 << 18;

impl SpringOperator {
    /// None when the network has angular springs (they need the assembled
    /// matrix).
    pub fn new(net: &Network, dofs: &DofMap) -> Option<Self> {
        Self::build(net, dofs, true)
    }

    /// With `patterned`, nodes share their patterns when they have few.
    fn build(net: &Network, dofs: &DofMap, patterned: bool) -> Option<Self> {
        if !net.angles.is_empty() {
            return None;
        }
        let d = net.dim;
        let n = net.nodes();
        let mut base = Vec::with_capacity(n + 1);
        let mut mask = vec![0u8; n];
        let mut count = 0u32;
        for (v, m) in mask.iter_mut().enumerate() {
            base.push(count);
            for c in 0..d {
                if dofs.free[d * v + c] != NONE {
                    *m |= 1 << c;
                    count += 1;
                }
            }
        }
        base.push(count);
        let mut row_node = Vec::with_capacity(count as usize);
        for (v, m) in mask.iter().enumerate() {
            row_node.extend(std::iter::repeat_n(v as u32, m.count_ones() as usize));
        }
        let (spring_code, table) = spring_table(net);
        let (off, adj) = net.adjacency();
        let mut ptr = Vec::with_capacity(n + 1);
        ptr.push(0usize);
        let ends: usize = (0..n)
            .filter(|&v| mask[v] != 0)
            .map(|v| (off[v + 1] - off[v]) as usize)
            .sum();
        let mut nbr = Vec::with_capacity(ends);
        let mut code = Vec::with_capacity(ends);
        let mut list: Vec<(u32, u32)> = Vec::new();
        let mut nnz = 0usize;
        for v in 0..n {
            if mask[v] != 0 {
                list.clear();
                list.extend(
                    adj[off[v] as usize..off[v + 1] as usize]
                        .iter()
                        .map(|&(j, s)| (j, spring_code[s as usize])),
                );
                list.sort_unstable();
                let rows = mask[v].count_ones() as usize;
                let mut cols = rows;
                for (t, &(j, c)) in list.iter().enumerate() {
                    nbr.push(j);
                    code.push(c);
                    if (t == 0 || list[t - 1].0 != j) && j as usize != v {
                        cols += mask[j as usize].count_ones() as usize;
                    }
                }
                nnz += rows * cols;
            }
            ptr.push(nbr.len());
        }
        let found = patterned
            .then(|| {
                Patterns::find(n, |v, list| {
                    let (b, w) = (base[v] as i64, v as i64);
                    list.extend((ptr[v]..ptr[v + 1]).map(|e| {
                        let j = nbr[e] as usize;
                        End {
                            node: (j as i64 - w) as i32,
                            row: (base[j] as i64 - b) as i32,
                            code: code[e],
                            mask: mask[j],
                        }
                    }))
                })
            })
            .flatten();
        let ends = match found {
            Some(p) => Ends::Patterned(p),
            None => Ends::Listed { ptr, nbr, code },
        };
        let op = SpringOperator {
            nrows: count as usize,
            dim: d,
            base,
            mask,
            row_node,
            ends,
            table,
            nnz,
            shared: OnceLock::new(),
        };
        Some(op)
    }

    /// The rows of each (pattern, own mask) of a patterned operator, from
    /// its first node.
    fn shared_rows(&self) -> FxHashMap<(u32, u8), SharedRows> {
        let mut shared = FxHashMap::default();
        let Ends::Patterned(p) = &self.ends else {
            return shared;
        };
        let mut blocks = Vec::new();
        for (v, &m) in self.mask.iter().enumerate() {
            if m == 0 {
                continue;
            }
            shared.entry((p.id(v), m)).or_insert_with(|| {
                let len = self.node_len(v);
                let (mut cols, mut vals) = (vec![0; len], vec![0.0; len * m.count_ones() as usize]);
                self.fill_node(v, &mut blocks, &mut cols, &mut vals);
                let b = self.base[v] as i64;
                SharedRows {
                    cols: cols.iter().map(|&c| (c as i64 - b) as i32).collect(),
                    vals,
                }
            });
        }
        shared
    }

    /// Node v's (neighbour, code) per spring end, by neighbour.
    fn ends_of(&self, v: usize) -> EndsOf<'_> {
        match &self.ends {
            Ends::Listed { ptr, nbr, code } => {
                let r = ptr[v]..ptr[v + 1];
                EndsOf::Listed(nbr[r.clone()].iter().zip(&code[r]))
            }
            Ends::Patterned(p) => EndsOf::Patterned(v as i64, p.of(v).iter()),
        }
    }

    /// Whether nodes share their patterns of ends.
    pub fn patterned(&self) -> bool {
        matches!(self.ends, Ends::Patterned(_))
    }

    /// Entries the assembled matrix would hold.
    pub fn nnz(&self) -> usize {
        self.nnz
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        let ends = match &self.ends {
            Ends::Listed { ptr, nbr, code } => ptr.len() * 8 + (nbr.len() + code.len()) * 4,
            Ends::Patterned(p) => p.memory_bytes(),
        } + self.shared.get().map_or(0, |shared| {
            shared
                .values()
                .map(|r| r.cols.len() * 4 + r.vals.len() * 4)
                .sum::<usize>()
        });
        (self.base.len() + self.row_node.len()) * 4 + self.mask.len() + ends + self.table.len() * 32
    }

    /// Node v's displacement from the free-dof vector x (prescribed
    /// components 0).
    #[inline(always)]
    fn load(&self, x: &[f64], v: usize) -> [f64; 3] {
        load_at(x, self.base[v] as usize, self.mask[v])
    }

    /// Node v's force (K x)_v.
    #[inline(always)]
    fn node_force(&self, x: &[f64], v: usize) -> [f64; 3] {
        let xi = self.load(x, v);
        let mut f = [0.0; 3];
        match &self.ends {
            Ends::Listed { ptr, nbr, code } => {
                for e in ptr[v]..ptr[v + 1] {
                    let xj = self.load(x, nbr[e] as usize);
                    spring_force(&mut f, &xi, &xj, &self.table[code[e] as usize]);
                }
            }
            Ends::Patterned(p) => {
                let b = self.base[v] as i64;
                for e in p.of(v) {
                    let xj = load_at(x, (b + e.row as i64) as usize, e.mask);
                    spring_force(&mut f, &xi, &xj, &self.table[e.code as usize]);
                }
            }
        }
        f
    }

    /// Node v's columns in the assembled matrix (v and its neighbours' free
    /// components).
    fn node_len(&self, v: usize) -> usize {
        let free = |w: usize| self.mask[w].count_ones() as usize;
        let mut last = None;
        let mut len = free(v);
        for (j, _) in self.ends_of(v) {
            if j as usize != v && last != Some(j) {
                len += free(j as usize);
            }
            last = Some(j);
        }
        len
    }

    /// Node v's rows of the assembled matrix in f32: its columns into `cols`
    /// (`node_len(v)` of them) and its rows' values one after the other into
    /// `vals`. `blocks` is scratch.
    fn fill_node(
        &self,
        v: usize,
        blocks: &mut Vec<(u32, [[f64; 3]; 3])>,
        cols: &mut [u32],
        vals: &mut [f32],
    ) {
        let d = self.dim;
        let len = cols.len();
        let mv = self.mask[v];
        // (neighbour, 3x3 block) of the node, merged by neighbour
        blocks.clear();
        let mut diag = [[0.0f64; 3]; 3];
        for (j, code) in self.ends_of(v) {
            if j as usize == v {
                continue; // a spring from v to itself stretches by nothing
            }
            let [k, n0, n1, n2] = self.table[code as usize];
            let nv = [n0, n1, n2];
            let mut b = [[0.0; 3]; 3];
            for a in 0..3 {
                for c in 0..3 {
                    b[a][c] = k * nv[a] * nv[c];
                    diag[a][c] += b[a][c];
                }
            }
            match blocks.last_mut() {
                Some((last, acc)) if *last == j => {
                    for a in 0..3 {
                        for c in 0..3 {
                            acc[a][c] += b[a][c];
                        }
                    }
                }
                _ => blocks.push((j, b)),
            }
        }
        // columns in order: neighbours below v, v, neighbours above
        let split = blocks.partition_point(|&(j, _)| (j as usize) < v);
        let order = blocks[..split]
            .iter()
            .map(|(j, b)| (*j as usize, b, -1.0))
            .chain(std::iter::once((v, &diag, 1.0)))
            .chain(blocks[split..].iter().map(|(j, b)| (*j as usize, b, -1.0)));
        let mut t = 0;
        for (w, b, sign) in order {
            let comps = (0..d).filter(|&c| self.mask[w] & (1 << c) != 0);
            for (k, c) in (self.base[w]..).zip(comps) {
                cols[t] = k;
                for (r, a) in (0..d).filter(|&a| mv & (1 << a) != 0).enumerate() {
                    vals[r * len + t] = (sign * b[a][c]) as f32;
                }
                t += 1;
            }
        }
        assert_eq!(t, len, "node {v}: columns counted and written");
    }
}

/// A node's rows computed on demand (`RowGroups for SpringOperator`): the
/// last node asked for is kept.
#[derive(Default)]
pub struct NodeRows {
    node: Option<usize>,
    cols: Vec<u32>,
    vals: Vec<f32>,
    blocks: Vec<(u32, [[f64; 3]; 3])>,
}

/// The f32 rows of the assembled matrix, a node's at a time, computed when
/// asked for: what the multigrid set-up reads instead of a stored matrix.
impl RowGroups for SpringOperator {
    type V = f32;
    type Buf = NodeRows;
    fn nrows(&self) -> usize {
        self.nrows
    }
    fn ncols(&self) -> usize {
        self.nrows
    }
    fn run_len(&self, i: usize) -> usize {
        let v = self.row_node[i] as usize;
        self.base[v + 1] as usize - i
    }
    fn rows_at<'a>(&'a self, i: usize, buf: &'a mut NodeRows) -> RowView<'a, f32> {
        let v = self.row_node[i] as usize;
        let (b0, b1) = (self.base[v] as usize, self.base[v + 1] as usize);
        let shared = match &self.ends {
            Ends::Patterned(p) => self
                .shared
                .get_or_init(|| self.shared_rows())
                .get(&(p.id(v), self.mask[v])),
            Ends::Listed { .. } => None,
        };
        if let Some(rows) = shared {
            if buf.node != Some(v) {
                buf.cols.clear();
                buf.cols
                    .extend(rows.cols.iter().map(|&c| (b0 as i64 + c as i64) as u32));
                buf.node = Some(v);
            }
            let len = buf.cols.len();
            let mut view = RowView::new(i, &buf.cols);
            for r in i..b1 {
                view.push(&rows.vals[(r - b0) * len..(r - b0 + 1) * len]);
            }
            return view;
        }
        if buf.node != Some(v) {
            let len = self.node_len(v);
            let k = self.mask[v].count_ones() as usize;
            buf.cols.resize(len, 0);
            buf.vals.resize(k * len, 0.0);
            self.fill_node(v, &mut buf.blocks, &mut buf.cols, &mut buf.vals);
            buf.node = Some(v);
        }
        let len = buf.cols.len();
        let mut view = RowView::new(i, &buf.cols);
        for r in i..b1 {
            view.push(&buf.vals[(r - b0) * len..(r - b0 + 1) * len]);
        }
        view
    }
}

impl Operator for SpringOperator {
    fn nrows(&self) -> usize {
        self.nrows
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        const NODES: usize = 4096;
        let n = self.mask.len();
        // each chunk of nodes writes its own rows
        let chunks = chunk_ranges(n, NODES);
        let ys = split_lengths(
            y,
            chunks
                .iter()
                .map(|v| (self.base[v.end] - self.base[v.start]) as usize),
        );
        chunks
            .into_par_iter()
            .zip(ys)
            .for_each(|(nodes, ys)| self.apply_nodes(x, nodes, ys));
    }
}

impl SpringOperator {
    /// The rows of `nodes` of K x into `ys`: four nodes at once where they
    /// can be (`lanes`), else one by one.
    fn apply_nodes(&self, x: &[f64], nodes: std::ops::Range<usize>, ys: &mut [f64]) {
        let d = self.dim;
        let wide = lanes::available();
        let end = nodes.end;
        let mut k = 0;
        lanes::walk(
            nodes,
            |v| self.lanes_at(wide, v, end),
            |step| match step {
                Step::Lanes { first, done, ends } => {
                    // the nodes done have every component free: 3 rows each
                    let at = k - 3 * done;
                    // SAFETY: `available` said the CPU has the lanes' AVX2
                    unsafe {
                        let b = self.base[first] as usize;
                        lanes::linear(ends, &self.table, x, b, &mut ys[at..at + 12])
                    };
                    k = at + 3 * LANES;
                }
                Step::One(v) => {
                    let m = self.mask[v];
                    if m != 0 {
                        let f = self.node_force(x, v);
                        for (c, &fc) in f.iter().enumerate().take(d) {
                            if m & (1 << c) != 0 {
                                ys[k] = fc;
                                k += 1;
                            }
                        }
                    }
                }
            },
        );
    }

    /// The ends shared by nodes v..v + LANES (below `end`) when they can be
    /// computed side by side.
    #[inline(always)]
    fn lanes_at(&self, wide: bool, v: usize, end: usize) -> Option<&[End]> {
        match &self.ends {
            Ends::Patterned(p) => self.group(p, wide, v, end),
            Ends::Listed { .. } => None,
        }
    }

    /// Pattern `p`'s ends at nodes v..v + LANES (below `end`) when they can
    /// be computed side by side: lanes on this CPU (`wide`), 3D, every
    /// component free (their rows one after the other) and one pattern. The
    /// exact springs' patterns are grouped by the same rule.
    #[inline(always)]
    fn group<'a, E: Copy + Eq + std::hash::Hash + Send + Sync>(
        &self,
        p: &'a Patterns<E>,
        wide: bool,
        v: usize,
        end: usize,
    ) -> Option<&'a [E]> {
        (wide
            && self.dim == 3
            && v + LANES <= end
            && self.mask[v..v + LANES].iter().all(|&m| m == 7)
            && p.shared::<LANES>(v))
        .then(|| p.ends(p.id(v)))
    }
}

/// The displacement of the node whose components are rows from `b` on (those
/// of mask `m` set; the others 0).
#[inline(always)]
fn load_at(x: &[f64], b: usize, m: u8) -> [f64; 3] {
    if m == 7 {
        return [x[b], x[b + 1], x[b + 2]];
    }
    let mut out = [0.0; 3];
    let mut k = b;
    for (c, o) in out.iter_mut().enumerate() {
        if m & (1 << c) != 0 {
            *o = x[k];
            k += 1;
        }
    }
    out
}

/// Adds a linear spring's force k n (n . (xi - xj)) on its node i.
#[inline(always)]
fn spring_force(f: &mut [f64; 3], xi: &[f64; 3], xj: &[f64; 3], entry: &[f64; 4]) {
    let [k, n0, n1, n2] = *entry;
    let s = k * (n0 * (xi[0] - xj[0]) + n1 * (xi[1] - xj[1]) + n2 * (xi[2] - xj[2]));
    f[0] += s * n0;
    f[1] += s * n1;
    f[2] += s * n2;
}

/// Per spring its code into the table of distinct (k, n): see [`distinct`].
fn spring_table(net: &Network) -> (Vec<u32>, Vec<[f64; 4]>) {
    distinct(net.springs.len(), |s| {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        let r = [
            net.pos[j][0] - net.pos[i][0],
            net.pos[j][1] - net.pos[i][1],
            net.pos[j][2] - net.pos[i][2],
        ];
        // as `assemble::linear_tension` has it
        let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        [net.springs.k[s], r[0] / len, r[1] / len, r[2] / len]
    })
}

/// Per spring (of `m`) its code into a table of the distinct `entry(s)`,
/// found chunk by chunk in parallel and merged in chunk order (so the codes do
/// not depend on the thread count); one entry per spring past
/// `DISTINCT_CAP`.
fn distinct<const N: usize>(
    m: usize,
    entry: impl Fn(usize) -> [f64; N] + Sync,
) -> (Vec<u32>, Vec<[f64; N]>) {
    // springs equal to about 2^-44 share the first one's entry: a lattice
    // whose spacing is no binary fraction has node positions rounded
    // differently from place to place, and its thousands of last-bit
    // variants of a few directions would otherwise each take an entry
    let key = |e: &[f64; N]| e.map(|v| (v.to_bits().wrapping_add(0x80)) & !0xff);
    type Local<const N: usize> = Option<(Vec<u32>, Vec<[f64; N]>)>;
    let locals: Vec<Local<N>> = (0..m.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut seen: FxHashMap<[u64; N], u32> = FxHashMap::default();
            let mut codes = Vec::with_capacity(CHUNK);
            let mut distinct = Vec::new();
            for s in c * CHUNK..((c + 1) * CHUNK).min(m) {
                let e = entry(s);
                let id = *seen.entry(key(&e)).or_insert_with(|| {
                    distinct.push(e);
                    distinct.len() as u32 - 1
                });
                if distinct.len() > DISTINCT_CAP {
                    return None;
                }
                codes.push(id);
            }
            Some((codes, distinct))
        })
        .collect();
    let each = || -> (Vec<u32>, Vec<[f64; N]>) {
        (
            (0..m as u32).collect(),
            (0..m).into_par_iter().map(&entry).collect(),
        )
    };
    let mut global: FxHashMap<[u64; N], u32> = FxHashMap::default();
    let mut table = Vec::new();
    let mut remaps = Vec::with_capacity(locals.len());
    for local in &locals {
        let Some((_, distinct)) = local else {
            return each();
        };
        let remap: Vec<u32> = distinct
            .iter()
            .map(|e| {
                *global.entry(key(e)).or_insert_with(|| {
                    table.push(*e);
                    table.len() as u32 - 1
                })
            })
            .collect();
        if table.len() > DISTINCT_CAP {
            return each();
        }
        remaps.push(remap);
    }
    let codes: Vec<u32> = locals
        .into_par_iter()
        .zip(remaps)
        .flat_map_iter(|(local, remap)| {
            let (codes, _) = local.expect("checked above");
            codes.into_iter().map(move |c| remap[c as usize])
        })
        .collect();
    (codes, table)
}

#[cfg(test)]
impl SpringOperator {
    pub(crate) fn distinct_springs(&self) -> usize {
        self.table.len()
    }

    /// Nodes whose products are computed four at a time (`lanes`), as
    /// `apply` groups them in one chunk.
    pub(crate) fn nodes_in_lanes(&self) -> usize {
        let n = self.mask.len();
        lanes::count(n, |v| self.lanes_at(lanes::available(), v, n))
    }

    /// The operator with every node's ends listed.
    pub(crate) fn listed(net: &Network, dofs: &DofMap) -> Option<Self> {
        Self::build(net, dofs, false)
    }
}
