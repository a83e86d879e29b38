//! Nested-dissection ordering from node coordinates, for the sparse Cholesky:
//! recursive bisection at the median of the longest extent, the nodes of the
//! lower half that touch the upper half form the separator and are numbered last.
//! faer's AMD fills 3D spring networks badly; geometric dissection gives the
//! O(n^(4/3)) fill of a 3D grid.

use crate::network::Network;
use crate::solve::assemble::{DofMap, NONE};

const LEAF: usize = 64;

/// Node order (all nodes with free dofs), separators last at every level.
pub fn node_order(net: &Network, dofs: &DofMap) -> Vec<u32> {
    let d = net.dim;
    let mut nodes: Vec<u32> = (0..net.nodes())
        .filter(|&v| (0..d).any(|c| dofs.free[d * v + c] != NONE))
        .map(|v| v as u32)
        .collect();
    let (off, adj) = net.adjacency();
    let mut label = vec![0u32; net.nodes()];
    let mut next_label = 1u32;
    let mut out = Vec::with_capacity(nodes.len());
    dissect(
        net,
        &off,
        &adj,
        &mut nodes,
        &mut label,
        &mut next_label,
        &mut out,
    );
    out
}

fn dissect(
    net: &Network,
    off: &[u32],
    adj: &[(u32, u32)],
    nodes: &mut [u32],
    label: &mut [u32],
    next: &mut u32,
    out: &mut Vec<u32>,
) {
    if nodes.len() <= LEAF {
        out.extend_from_slice(nodes);
        return;
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &v in nodes.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(net.pos[v as usize][k]);
            hi[k] = hi[k].max(net.pos[v as usize][k]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap();
    let mid = nodes.len() / 2;
    nodes.select_nth_unstable_by(mid, |&a, &b| {
        net.pos[a as usize][axis].total_cmp(&net.pos[b as usize][axis])
    });
    let right_label = *next;
    *next += 1;
    for &v in &nodes[mid..] {
        label[v as usize] = right_label;
    }
    // separator: left nodes with a neighbour on the right
    let (left, right) = nodes.split_at_mut(mid);
    let mut sep = Vec::new();
    let mut w = 0;
    for r in 0..left.len() {
        let v = left[r] as usize;
        let touches = adj[off[v] as usize..off[v + 1] as usize]
            .iter()
            .any(|&(m, _)| label[m as usize] == right_label);
        if touches {
            sep.push(left[r]);
        } else {
            left[w] = left[r];
            w += 1;
        }
    }
    // clear the right labels before recursing (labels are unique per call anyway)
    dissect(net, off, adj, &mut left[..w], label, next, out);
    dissect(net, off, adj, right, label, next, out);
    out.extend_from_slice(&sep);
}

/// Free-dof permutation from a node order: (forward new -> old, inverse old -> new).
pub fn dof_permutation(order: &[u32], dofs: &DofMap) -> (Vec<u32>, Vec<u32>) {
    let d = dofs.dim;
    let mut fwd = Vec::with_capacity(dofs.len());
    for &v in order {
        for c in 0..d {
            let f = dofs.free[d * v as usize + c];
            if f != NONE {
                fwd.push(f);
            }
        }
    }
    let mut inv = vec![0u32; fwd.len()];
    for (new, &old) in fwd.iter().enumerate() {
        inv[old as usize] = new as u32;
    }
    (fwd, inv)
}
