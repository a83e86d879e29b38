//! Network statistics of physics.md 3.4 (N, springs, S, l, <L>, dL) and the
//! checks that keep a singular system away from the solvers: floppy nodes (fewer
//! than 3 non-coplanar springs in 3D, 2 non-collinear in 2D), connected components,
//! and Maxwell counting (S > 2d).

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::error::Result;
use crate::geometry::sub;
use crate::network::Network;

/// The nodes' lumped masses against the continuum's, rho V.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MassReport {
    /// How the masses were set: `lattice` (rho a^3 per node, rho a h in 2D),
    /// `corner` (each cell's rho a^3 in eighths to its corners), `uniform`
    /// (rho V / N each), `voronoi` (rho times each node's Voronoi volume in
    /// the object), `cells` (a given network's share of its tetrahedra's and
    /// hexahedra's volumes) or `given` (a given network's own).
    pub rule: String,
    /// The sum of the node masses (m0).
    pub total: f64,
    /// rho V: `material.density` times the object's volume (area in 2D).
    pub expected: f64,
    /// total / expected - 1: 0 to round-off but where nodes were pruned
    /// (their mass goes with them), the lattice does not fill the object
    /// (node-centred: rho a^3 times N), a Voronoi cell was sampled, or the
    /// masses were given.
    pub relative_error: f64,
}

impl MassReport {
    pub fn of(net: &Network, rule: &str, density: f64) -> MassReport {
        let total: f64 = net.mass.iter().sum();
        let expected = density * net.volume;
        MassReport {
            rule: rule.into(),
            total,
            expected,
            relative_error: total / expected - 1.0,
        }
    }
}

/// How many floppy node ids a report lists.
const LISTED: usize = 20;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct NetworkStats {
    /// Dimension, 2 or 3.
    pub dimension: usize,
    /// Number of nodes N.
    pub nodes: usize,
    /// Number of central springs.
    pub springs: usize,
    /// Number of angular springs (2D Kirkwood model).
    pub angular_springs: usize,
    /// S = 2 springs / N.
    pub mean_springs_per_node: f64,
    /// l = (V/N)^(1/3) in 3D, (A/N)^(1/2) in 2D (a0).
    pub characteristic_length: f64,
    /// Mean rest length <L> (a0).
    pub mean_length: f64,
    /// Standard deviation of the rest lengths dL (a0).
    pub length_std: f64,
    /// Shortest and longest rest length (a0).
    pub min_length: f64,
    pub max_length: f64,
    /// Volume (3D) or area (2D) of the object (a0^3 or a0^2).
    pub volume: f64,
    /// Node density N/V.
    pub node_density: f64,
    /// Reference spring constant k (k0): nearest-neighbour k of lattices (kappa for
    /// s14), the uniform k of random networks.
    pub spring_constant: f64,
    /// Angular constant in the paper's convention (k0 a0^2/rad^2), 0 if none.
    pub angular_constant: f64,
    /// Nodes on the object's surface.
    pub surface_nodes: usize,
    /// Nodes with fewer than `dimension` independent spring directions.
    pub floppy_nodes: usize,
    /// The first floppy node ids (at most 20).
    pub floppy_node_ids: Vec<u32>,
    /// Floppy nodes removed before these statistics were taken (a random
    /// network's `prune_floppy`), and the springs that went with them: 0
    /// when nothing was pruned. `nodes` and `springs` count what is left.
    #[serde(default)]
    pub pruned_nodes: usize,
    #[serde(default)]
    pub pruned_springs: usize,
    /// Connected components of the spring graph (1 for a connected network).
    pub components: usize,
    /// Necessary conditions for rigidity hold: connected, no floppy node, and
    /// S > 2 * dimension (Maxwell). The solvers detect any remaining zero mode.
    pub rigid: bool,
    /// The total mass against rho V (a job's result; absent in results
    /// stored before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<MassReport>,
}

/// The statistics, checking the cancel flag between the passes over the network.
pub fn compute(net: &Network, ctl: &Control) -> Result<NetworkStats> {
    let n = net.nodes();
    let m = net.springs.len();
    let d = net.dim;
    let (mut sum, mut sum2) = (0.0, 0.0);
    let (mut lmin, mut lmax) = (f64::INFINITY, 0.0f64);
    for &l in &net.springs.rest {
        sum += l;
        sum2 += l * l;
        lmin = lmin.min(l);
        lmax = lmax.max(l);
    }
    let mean = if m > 0 { sum / m as f64 } else { 0.0 };
    let var = if m > 0 {
        (sum2 / m as f64 - mean * mean).max(0.0)
    } else {
        0.0
    };
    ctl.check()?;
    let floppy = floppy_nodes(net);
    ctl.check()?;
    let components = components(net);
    ctl.check()?;
    let s = if n > 0 {
        2.0 * m as f64 / n as f64
    } else {
        0.0
    };
    Ok(NetworkStats {
        dimension: d,
        nodes: n,
        springs: m,
        angular_springs: net.angles.len(),
        mean_springs_per_node: s,
        characteristic_length: (net.volume / n.max(1) as f64).powf(1.0 / d as f64),
        mean_length: mean,
        length_std: var.sqrt(),
        min_length: if m > 0 { lmin } else { 0.0 },
        max_length: lmax,
        volume: net.volume,
        node_density: n as f64 / net.volume,
        spring_constant: net.spring_constant,
        angular_constant: net.angular_constant,
        surface_nodes: net.surface.iter().filter(|&&s| s).count(),
        floppy_nodes: floppy.len(),
        floppy_node_ids: floppy.iter().take(LISTED).cloned().collect(),
        pruned_nodes: 0,
        pruned_springs: 0,
        mass: None,
        components,
        rigid: n > 0 && components == 1 && floppy.is_empty() && s > 2.0 * d as f64,
    })
}

/// Nodes whose springs do not span the space: their directions' scatter matrix
/// sum n n^T has a (numerically) zero determinant relative to its trace.
pub fn floppy_nodes(net: &Network) -> Vec<u32> {
    floppy_nodes_given(net, &|_, _| false)
}

/// Floppy nodes when the dofs for which `fixed(node, component)` holds are
/// constrained: a constrained direction counts as a spring along it.
pub fn floppy_nodes_given(net: &Network, fixed: &dyn Fn(usize, usize) -> bool) -> Vec<u32> {
    let d = net.dim;
    let mut scatter = vec![[0.0f64; 6]; net.nodes()]; // xx yy zz xy xz yz
    for (v, m) in scatter.iter_mut().enumerate() {
        for c in 0..d {
            if fixed(v, c) {
                m[c] += 1.0;
            }
        }
    }
    for s in 0..net.springs.len() {
        let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
        let r = sub(&net.pos[j], &net.pos[i]);
        let l2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        if l2 == 0.0 {
            continue;
        }
        let t = [
            r[0] * r[0] / l2,
            r[1] * r[1] / l2,
            r[2] * r[2] / l2,
            r[0] * r[1] / l2,
            r[0] * r[2] / l2,
            r[1] * r[2] / l2,
        ];
        for v in [i, j] {
            for c in 0..6 {
                scatter[v][c] += t[c];
            }
        }
    }
    let mut out = Vec::new();
    for (v, m) in scatter.iter().enumerate() {
        let [xx, yy, zz, xy, xz, yz] = *m;
        let floppy = if d == 3 {
            let tr = (xx + yy + zz) / 3.0;
            let det =
                xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
            tr == 0.0 || det / tr.powi(3) < 1e-8
        } else {
            let tr = (xx + yy) / 2.0;
            tr == 0.0 || (xx * yy - xy * xy) / (tr * tr) < 1e-8
        };
        if floppy {
            out.push(v as u32);
        }
    }
    out
}

/// What pruning floppy nodes removed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Pruned {
    pub nodes: usize,
    pub springs: usize,
}

/// Remove floppy nodes until none is left (removing one can make a neighbour
/// floppy: the "floppy tails" of low-S random networks). Returns what was removed.
pub fn prune_floppy(net: &mut Network, ctl: &Control) -> Result<Pruned> {
    let springs = net.springs.len();
    let mut removed = 0;
    loop {
        ctl.check()?;
        let floppy = floppy_nodes(net);
        if floppy.is_empty() || floppy.len() == net.nodes() {
            return Ok(Pruned {
                nodes: removed,
                springs: springs - net.springs.len(),
            });
        }
        let mut keep = vec![true; net.nodes()];
        for v in floppy {
            keep[v as usize] = false;
        }
        removed += net.retain_nodes(&keep);
    }
}

/// The connected pieces of the spring graph (union-find over springs): the node
/// ids of each piece, pieces ordered by their smallest node.
pub fn pieces(net: &Network) -> Vec<Vec<u32>> {
    pieces_of(net, &|_| true)
}

/// The connected pieces of the graph of the springs `keep` accepts (a cracked
/// network's intact springs, say), in the same form as [`pieces`].
pub fn pieces_of(net: &Network, keep: &dyn Fn(usize) -> bool) -> Vec<Vec<u32>> {
    let n = net.nodes();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for s in (0..net.springs.len()).filter(|&s| keep(s)) {
        let a = find(&mut parent, net.springs.i[s]);
        let b = find(&mut parent, net.springs.j[s]);
        if a != b {
            parent[a.max(b) as usize] = a.min(b);
        }
    }
    // roots are the smallest node of their piece, so a map by root keeps order
    let mut index = vec![u32::MAX; n];
    let mut out: Vec<Vec<u32>> = Vec::new();
    for v in 0..n as u32 {
        let r = find(&mut parent, v) as usize;
        if index[r] == u32::MAX {
            index[r] = out.len() as u32;
            out.push(Vec::new());
        }
        out[index[r] as usize].push(v);
    }
    out
}

/// Number of connected components.
pub fn components(net: &Network) -> usize {
    pieces(net).len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::geometry::Shape;
    use crate::network::cubic::{build, CubicParams};

    #[test]
    fn lattice_statistics() {
        let net = build(
            &Shape::Box {
                size: [4.0, 1.0, 1.0],
            },
            &CubicParams {
                spacing: 0.25,
                s14: false,
                corner: false,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        let s = compute(&net, &Control::silent()).unwrap();
        assert_eq!(s.nodes, 256);
        assert_eq!(s.springs, 1632);
        assert!((s.mean_springs_per_node - 2.0 * 1632.0 / 256.0).abs() < 1e-12);
        assert!((s.characteristic_length - 0.25).abs() < 1e-12);
        assert_eq!(s.floppy_nodes, 0);
        assert_eq!(s.components, 1);
        assert!(s.rigid);
        assert!((s.min_length - 0.25).abs() < 1e-15);
        assert!((s.max_length - 0.25 * 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn pruning_removes_floppy_tails() {
        let mut net = build(
            &Shape::Box {
                size: [1.0, 1.0, 1.0],
            },
            &CubicParams {
                spacing: 0.5,
                s14: false,
                corner: false,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        // a tail of two nodes: pruning the end makes the next one floppy too
        for (k, x) in [2.0, 3.0].iter().enumerate() {
            net.pos.push([*x, 0.25, 0.25]);
            net.mass.push(1.0);
            net.surface.push(true);
            net.springs
                .push(if k == 0 { 1 } else { 8 }, 8 + k as u32, 1.0, 1.0);
        }
        let pruned = prune_floppy(&mut net, &Control::silent()).unwrap();
        assert_eq!(
            pruned,
            Pruned {
                nodes: 2,
                springs: 2
            }
        );
        assert_eq!(net.nodes(), 8);
        assert_eq!(compute(&net, &Control::silent()).unwrap().floppy_nodes, 0);
        assert_eq!(net.springs.len(), 24);
    }

    #[test]
    fn a_node_on_a_line_is_floppy() {
        let mut net = build(
            &Shape::Box {
                size: [1.0, 1.0, 1.0],
            },
            &CubicParams {
                spacing: 0.5,
                s14: false,
                corner: false,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        // a dangling node with one spring
        net.pos.push([2.0, 0.25, 0.25]);
        net.mass.push(1.0);
        net.surface.push(true);
        net.springs.push(1, 8, 1.0, 1.0);
        let s = compute(&net, &Control::silent()).unwrap();
        assert_eq!(s.floppy_node_ids, vec![8]);
        assert!(!s.rigid);
    }
}
