//! Structural checks before a solve, so a singular system never reaches a solver:
//! floppy nodes with free dofs, and connected components whose constraints leave
//! a rigid-body motion. Errors say how many and where.

use crate::error::{Error, Result};
use crate::network::stats::{floppy_nodes_given, pieces};
use crate::network::Network;
use crate::solve::bc::{rigid_modes, BoundaryConditions};

pub fn check_solvable(net: &Network, bc: &BoundaryConditions) -> Result<()> {
    let d = net.dim;
    let fully_fixed = |v: usize| (0..d).all(|c| bc.fixed[d * v + c]);
    let floppy = floppy_nodes_given(net, &|v, c| bc.fixed[d * v + c]);
    if !floppy.is_empty() {
        let ids: Vec<String> = floppy.iter().take(20).map(|v| v.to_string()).collect();
        let p = net.pos[floppy[0] as usize];
        return Err(Error::failed(
            "solve",
            format!(
                "{} floppy node(s) (fewer than {d} independent spring directions) would make the system singular: nodes {}{} (the first at [{:.3}, {:.3}, {:.3}]); prune them (random networks: \"prune_floppy\": true) or use more springs per node",
                floppy.len(),
                ids.join(", "),
                if floppy.len() > 20 { ", ..." } else { "" },
                p[0], p[1], p[2]
            ),
        ));
    }
    // components and their rigid modes on the constrained dofs
    let members = pieces(net);
    let nmodes = if d == 3 { 6 } else { 3 };
    for nodes in &members {
        if nodes.iter().all(|&v| fully_fixed(v as usize)) {
            continue;
        }
        let modes = rigid_modes(net, Some(nodes));
        // rank of the rigid modes on the constrained dofs against their rank on the
        // whole piece (a piece on a line has no rotation about it)
        let mut fixed_gram = nalgebra::DMatrix::<f64>::zeros(nmodes, nmodes);
        let mut all_gram = nalgebra::DMatrix::<f64>::zeros(nmodes, nmodes);
        for &v in nodes {
            for c in 0..d {
                let dof = d * v as usize + c;
                for a in 0..nmodes {
                    for b in 0..nmodes {
                        let x = modes[a][dof] * modes[b][dof];
                        all_gram[(a, b)] += x;
                        if bc.fixed[dof] {
                            fixed_gram[(a, b)] += x;
                        }
                    }
                }
            }
        }
        let scale = all_gram.diagonal().max().max(1e-300);
        let rank_of = |g: nalgebra::DMatrix<f64>| {
            g.symmetric_eigenvalues()
                .iter()
                .filter(|&&e| e > 1e-10 * scale)
                .count()
        };
        let rank = rank_of(fixed_gram);
        let nmodes = rank_of(all_gram);
        if rank < nmodes {
            let p = net.pos[nodes[0] as usize];
            return Err(Error::failed(
                "solve",
                format!(
                    "a connected piece of {} node(s) (node {} at [{:.3}, {:.3}, {:.3}]{}) can move as a rigid body: its constraints remove only {rank} of its {nmodes} rigid-body modes; fix more of it or let the scene remove rigid modes",
                    nodes.len(),
                    nodes[0],
                    p[0], p[1], p[2],
                    if members.len() > 1 { format!(", one of {} pieces", members.len()) } else { String::new() }
                ),
            ));
        }
    }
    Ok(())
}
