//! Supports and rigid-body modes: each support holds its region's nodes
//! (components fixed at zero, or given displacements), and a load case that
//! leaves a rigid-body mode free is refused before any solve, naming the free
//! modes ("translation along y, rotation about x"), instead of reaching a
//! singular matrix. A dof held by two supports belongs to the first (its
//! reaction is that support's).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::bc::{rigid_modes, BoundaryConditions};

use super::regions::Region;

/// What a support holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupportKind {
    /// The components held at zero (x, y, z).
    Fix([bool; 3]),
    /// The displacement imposed per component (None: free).
    Displacement([Option<f64>; 3]),
}

/// One support, resolved at admission; `at` is its path
/// (`scenes[0].supports[1]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Support {
    pub at: String,
    pub region: Region,
    pub kind: SupportKind,
}

impl Support {
    /// The imposed value of each component (None: free).
    pub fn values(&self) -> [Option<f64>; 3] {
        match &self.kind {
            SupportKind::Fix(held) => held.map(|h| h.then_some(0.0)),
            SupportKind::Displacement(d) => *d,
        }
    }
}

/// Hold each support's nodes in `bc`; returns per support the dofs it owns
/// (a dof already held by an earlier support stays that one's).
pub fn apply(
    supports: &[Support],
    nodes: &[Vec<u32>],
    bc: &mut BoundaryConditions,
) -> Vec<Vec<usize>> {
    let d = bc.dim;
    supports
        .iter()
        .zip(nodes)
        .map(|(s, ids)| {
            let values = s.values();
            let mut owned = Vec::new();
            for &v in ids {
                for (c, value) in values.iter().enumerate().take(d) {
                    let dof = d * v as usize + c;
                    if let (Some(x), false) = (value, bc.fixed[dof]) {
                        bc.prescribe(v, c, *x);
                        owned.push(dof);
                    }
                }
            }
            owned
        })
        .collect()
}

/// The rigid-body modes' names, in the order of [`rigid_modes`].
fn mode_names(dim: usize) -> &'static [&'static str] {
    if dim == 3 {
        &[
            "translation along x",
            "translation along y",
            "translation along z",
            "rotation about x",
            "rotation about y",
            "rotation about z",
        ]
    } else {
        &[
            "translation along x",
            "translation along y",
            "rotation about z",
        ]
    }
}

/// The rigid-body modes the held dofs leave free, by name (empty: none).
/// The modes' Gram matrix on the held dofs has a null space of the free
/// combinations; each is named by the basis mode it is most of, taken in
/// turn and projected out, so that a rotation about an axis off the
/// centroid reads as the rotation it mostly is.
pub fn free_modes(net: &Network, bc: &BoundaryConditions) -> Vec<&'static str> {
    let modes = rigid_modes(net, None);
    let m = modes.len();
    let mut gram = nalgebra::DMatrix::<f64>::zeros(m, m);
    let mut all = nalgebra::DMatrix::<f64>::zeros(m, m);
    for dof in 0..bc.fixed.len() {
        for a in 0..m {
            for b in 0..m {
                let x = modes[a][dof] * modes[b][dof];
                all[(a, b)] += x;
                if bc.fixed[dof] {
                    gram[(a, b)] += x;
                }
            }
        }
    }
    let scale = all.diagonal().max().max(1e-300);
    let eig = gram.symmetric_eigen();
    // the null space, as columns in mode coordinates
    let mut null: Vec<nalgebra::DVector<f64>> = (0..m)
        .filter(|&k| eig.eigenvalues[k] <= 1e-9 * scale)
        .map(|k| eig.eigenvectors.column(k).into_owned())
        .collect();
    // a body on a line has no rotation about it: not a mode to hold
    let all_eig = all.symmetric_eigen();
    let degenerate = (0..m)
        .filter(|&k| all_eig.eigenvalues[k] <= 1e-9 * scale)
        .count();
    let free = null.len().saturating_sub(degenerate);
    let names = mode_names(net.dim);
    let mut out = Vec::new();
    for _ in 0..free {
        // the basis mode with the largest component in the null space
        let weight = |k: usize| null.iter().map(|v| v[k] * v[k]).sum::<f64>();
        let Some(k) = (0..m)
            .filter(|k| !out.contains(&names[*k]))
            .max_by(|&x, &y| weight(x).total_cmp(&weight(y)))
        else {
            break;
        };
        out.push(names[k]);
        // project e_k's part out of the null space and re-orthonormalise
        let mut dir = nalgebra::DVector::<f64>::zeros(m);
        for v in &null {
            dir += v * v[k];
        }
        let n = dir.norm();
        if n == 0.0 {
            continue;
        }
        dir /= n;
        let mut rest: Vec<nalgebra::DVector<f64>> = Vec::new();
        for v in &null {
            let mut w = v - &dir * dir.dot(v);
            for r in &rest {
                w -= r * r.dot(&w);
            }
            if w.norm() > 1e-8 {
                rest.push(w.normalize());
            }
        }
        null = rest;
    }
    out
}

/// Refuse a load case whose supports leave rigid-body modes free.
pub fn check_held(net: &Network, bc: &BoundaryConditions, at: &str) -> Result<()> {
    let free = free_modes(net, bc);
    if free.is_empty() {
        return Ok(());
    }
    Err(Error::invalid(
        format!("{at}.supports"),
        format!(
            "leave {} rigid-body mode{} free: {}; hold more components or more of the object (a support that fixes a face removes all of them)",
            free.len(),
            if free.len() == 1 { "" } else { "s" },
            free.join(", ")
        ),
    ))
}
