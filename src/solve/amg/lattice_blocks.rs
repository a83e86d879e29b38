//! Structured aggregation for cubic lattices: the finest level's aggregates
//! are the lattice's 3 x 3 x 3 node blocks (2 to 4 nodes a side where the
//! extent is no multiple of 3), found from the node coordinates (not from the
//! springs: a block may straddle a notch or a crack, which costs convergence,
//! not correctness). Against the
//! greedy aggregation of a general graph (`amg/mod.rs`), blocks tile the lattice
//! without stragglers, so each coarse node couples to its 26 block
//! neighbours only: the first coarse operator holds about half the entries,
//! and its Galerkin product costs about half as much. 3 a side rather than
//! 2: a 2 x 2 x 2 block of s18 nodes coarsens 24 dofs to 6, which leaves a
//! first coarse level a quarter of the fine one, too big to pay.

use crate::network::{Lattice, Network};
use crate::solve::amg::row_groups::RowGroups;

/// Blocks with fewer nodes (cut by the object's surface) join the
/// neighbouring aggregate they couple to most.
const MIN_NODES: usize = 8;

const NONE: u32 = u32::MAX;

/// The aggregate of every row (rows grouped by `node`, as `amg::aggregate`
/// returns them) for a cubic lattice, numbered in row order; None for any
/// other network, or one whose nodes are off the lattice.
pub fn lattice_aggregates<A: RowGroups>(net: &Network, node: &[u32], a: &A) -> Option<Vec<u32>> {
    let Lattice::Cubic { a: spacing, .. } = net.lattice else {
        return None;
    };
    if net.dim != 3 || net.pos.is_empty() || node.is_empty() {
        return None;
    }
    let mut lo = [f64::INFINITY; 3];
    for p in &net.pos {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
        }
    }
    // lattice index of every node, checked to sit on the lattice
    let mut idx = vec![[0u32; 3]; net.nodes()];
    let mut n = [0u32; 3];
    for (v, p) in net.pos.iter().enumerate() {
        for d in 0..3 {
            let t = (p[d] - lo[d]) / spacing;
            let r = t.round();
            if (t - r).abs() > 1e-6 || r >= u32::MAX as f64 / 4.0 {
                return None;
            }
            idx[v][d] = r as u32;
            n[d] = n[d].max(r as u32 + 1);
        }
    }
    let nb = n.map(|k| ((k as f64 / 3.0).round() as u64).max(1));
    let block = |v: usize| -> u64 {
        let b = [0, 1, 2].map(|d| idx[v][d] as u64 * nb[d] / n[d] as u64);
        (b[2] * nb[1] + b[1]) * nb[0] + b[0]
    };
    // nodes with rows, by block, numbered in row order
    let mut id: rustc_hash::FxHashMap<u64, u32> = rustc_hash::FxHashMap::default();
    let mut node_agg = vec![NONE; net.nodes()];
    let mut size: Vec<usize> = Vec::new();
    for (r, &v) in node.iter().enumerate() {
        let v = v as usize;
        if r > 0 && node[r - 1] as usize == v {
            continue;
        }
        let next = id.len() as u32;
        let g = *id.entry(block(v)).or_insert(next);
        if g == next {
            size.push(0);
        }
        node_agg[v] = g;
        size[g as usize] += 1;
    }
    drop(id);
    drop(idx);
    // small blocks join the neighbouring aggregate with the most couplings
    // to them (ties: the lower number), in order
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); size.len()];
    let mut first_row = vec![NONE; net.nodes()];
    for (r, &v) in node.iter().enumerate() {
        let v = v as usize;
        if first_row[v] == NONE {
            first_row[v] = r as u32;
            if size[node_agg[v] as usize] < MIN_NODES {
                members[node_agg[v] as usize].push(v);
            }
        }
    }
    let mut buf = A::Buf::default();
    let mut count: Vec<(u32, usize)> = Vec::new();
    for g in 0..size.len() {
        if size[g] >= MIN_NODES || members[g].is_empty() {
            continue;
        }
        count.clear();
        for &v in &members[g] {
            let view = a.rows_at(first_row[v] as usize, &mut buf);
            for &c in view.cols {
                let h = node_agg[node[c as usize] as usize];
                if h as usize != g {
                    match count.iter_mut().find(|(k, _)| *k == h) {
                        Some((_, n)) => *n += 1,
                        None => count.push((h, 1)),
                    }
                }
            }
        }
        let best = count
            .iter()
            .max_by(|x, y| x.1.cmp(&y.1).then(y.0.cmp(&x.0)))
            .map(|&(h, _)| h);
        if let Some(h) = best {
            let moved = std::mem::take(&mut members[g]);
            for &v in &moved {
                node_agg[v] = h;
            }
            size[h as usize] += size[g];
            size[g] = 0;
            // a small block not yet processed takes these nodes along if it
            // joins another in its turn
            members[h as usize].extend(moved);
        }
    }
    // renumber the aggregates left in row order
    let mut renum = vec![NONE; size.len()];
    let mut next = 0u32;
    Some(
        node.iter()
            .map(|&v| {
                let g = node_agg[v as usize] as usize;
                if renum[g] == NONE {
                    renum[g] = next;
                    next += 1;
                }
                renum[g]
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::geometry::Shape;
    use crate::network::cubic;
    use crate::solve::assemble_linear;
    use crate::solve::bc::BoundaryConditions;
    use crate::solve::matrix_free::SpringOperator;

    fn blocks(shape: Shape, corner: bool) -> (Network, Vec<u32>, Vec<u32>) {
        let p = cubic::CubicParams {
            spacing: 0.5,
            s14: false,
            corner,
            density: 1.0,
        };
        let net = cubic::build(&shape, &p, &Control::silent()).unwrap();
        let mut bc = BoundaryConditions::new(&net);
        bc.fix(0);
        let (dofs, _) = assemble_linear(&net, &bc).unwrap();
        let op = SpringOperator::new(&net, &dofs).unwrap();
        let node: Vec<u32> = dofs.dof.iter().map(|&d| d / 3).collect();
        let agg = lattice_aggregates(&net, &node, &op).expect("a lattice");
        (net, node, agg)
    }

    /// Per aggregate its nodes' lattice index ranges and count.
    fn extents(net: &Network, node: &[u32], agg: &[u32]) -> Vec<([f64; 3], [f64; 3], usize)> {
        let n = agg.iter().map(|&g| g as usize + 1).max().unwrap();
        let mut e = vec![([f64::MAX; 3], [f64::MIN; 3], 0usize); n];
        let mut seen = vec![false; net.nodes()];
        for (&v, &g) in node.iter().zip(agg) {
            if std::mem::replace(&mut seen[v as usize], true) {
                continue;
            }
            let (lo, hi, c) = &mut e[g as usize];
            for d in 0..3 {
                lo[d] = lo[d].min(net.pos[v as usize][d]);
                hi[d] = hi[d].max(net.pos[v as usize][d]);
            }
            *c += 1;
        }
        e
    }

    #[test]
    fn a_box_lattice_is_tiled_by_whole_blocks() {
        // 21 x 9 x 6 nodes: 7 x 3 x 2 blocks of 3 x 3 x 3
        let (net, node, agg) = blocks(
            Shape::Box {
                size: [10.0, 4.0, 2.5],
            },
            true,
        );
        assert_eq!(net.nodes(), 21 * 9 * 6);
        // a node's rows share their aggregate; numbered in row order
        let mut next = 0;
        for (r, &g) in agg.iter().enumerate() {
            if r > 0 && node[r] == node[r - 1] {
                assert_eq!(g, agg[r - 1]);
            }
            assert!(g <= next);
            next = next.max(g + 1);
        }
        let e = extents(&net, &node, &agg);
        assert_eq!(e.len(), 7 * 3 * 2);
        // node 0, fixed, has no rows: its block has 26
        for (g, (lo, hi, c)) in e.into_iter().enumerate() {
            assert_eq!(c, if g == 0 { 26 } else { 27 });
            for d in 0..3 {
                assert!((hi[d] - lo[d] - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn blocks_cut_by_a_curved_surface_join_a_neighbour() {
        let (net, node, agg) = blocks(
            Shape::Cylinder {
                radius: 3.0,
                height: 3.0,
            },
            false,
        );
        let e = extents(&net, &node, &agg);
        let total: usize = e.iter().map(|x| x.2).sum();
        assert_eq!(total, net.nodes() - 1); // node 0 is fixed
        for (lo, hi, c) in &e {
            // small blocks were merged; every aggregate stays compact (at
            // most two blocks, 2 to 4 nodes a side each)
            assert!(*c >= MIN_NODES, "{c} nodes");
            for d in 0..3 {
                assert!(hi[d] - lo[d] <= 8.0 * 0.5, "{lo:?} {hi:?}");
            }
        }
    }

    #[test]
    fn other_networks_are_not_blocked() {
        let (mut net, node, _) = blocks(
            Shape::Box {
                size: [3.0, 3.0, 3.0],
            },
            true,
        );
        net.pos[5][0] += 0.1; // off the lattice
        let mut bc = BoundaryConditions::new(&net);
        bc.fix(0);
        let (dofs, k) = assemble_linear(&net, &bc).unwrap();
        assert!(lattice_aggregates(&net, &node, &k.matrix).is_none());
        net.lattice = Lattice::Random {
            min_distance: 0.5,
            max_distance: 1.0,
        };
        net.pos[5][0] -= 0.1;
        assert!(lattice_aggregates(&net, &node, &k.matrix).is_none());
        drop(dofs);
    }
}
