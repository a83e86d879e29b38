//! What makes a crack pattern "natural" measurable, on the top layer of a
//! cracked network: crack length per unit area, fragments, and the orientation
//! of the cracks with anisotropy indices.
//!
//! - Top layer: nodes within `thickness` of the top face; its springs join two
//!   such nodes. Cracks are its broken springs (springs detached with loose
//!   nodes or islands are not cracks).
//! - Crack length (stereology, Buffon's needle): a line of length l crosses on
//!   average (2 / pi) l sum|p_s| / A of the layer's springs, with p_s a spring
//!   projected on the top plane and A the top area; so the broken springs
//!   measure L / A = (pi / 2) N_broken / sum|p_s|, whatever the network.
//! - Fragments: connected pieces of the top layer's intact springs with at
//!   least `MIN_FRAGMENT` nodes (smaller ones are chips, counted apart). The
//!   count is topological: in the linear theory a crack plane left with
//!   springs that the opening does not stretch (one lattice diagonal family
//!   along a crack, say) carries no load but still joins its two sides, so
//!   pieces separated mechanically can count as one.
//! - Spring orientation: the angles theta of the broken springs projected on
//!   the top plane, modulo 180 degrees, weighted by |p_s|, in 10-degree bins.
//!   Its harmonics |<e^{4 i theta}>| and |<e^{8 i theta}>| are the 4- and
//!   8-fold anisotropy; a lattice's springs only have lattice directions, so
//!   the same numbers of all its top springs (the lattice's own bias) are given
//!   for reference.
//!   The anisotropy index is the larger of the two harmonics of the broken
//!   springs: a crack in a cubic lattice can only cut springs along the axes
//!   and diagonals, 0, 45, 90 and 135 degrees (8-fold harmonic 1), and cracks
//!   along the lattice planes weight the axes or the diagonals (4-fold); a
//!   random network's cracks cut springs of every direction (both near 0,
//!   within the sampling noise of about 1 / sqrt(broken springs)).
//! - Crack path orientation: at each broken spring, the principal axis of the
//!   midpoints of the broken springs within `PATH_RADIUS` connection ranges
//!   (the local crack tangent), weighted by its coherence (l1 - l2) / (l1 + l2).
//!   Its harmonics say whether the crack paths, rather than the springs they
//!   cut, run along preferred directions. On small blocks with branching
//!   cracks it is noisy (0.1 to 0.3 for both kinds of network on a 10 a0
//!   cylinder), so it is reported but not the index.

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;
use crate::network::cells::CellList;
use crate::network::stats::pieces_of;
use crate::network::Network;

/// Smallest top-layer piece counted as a fragment.
pub const MIN_FRAGMENT: usize = 4;
/// Radius of the crack-tangent neighbourhood, in connection ranges.
pub const PATH_RADIUS: f64 = 2.5;
const BINS: usize = 18;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Orientation {
    /// Bin width (degrees); bin b covers [b w, (b + 1) w) from the x axis.
    pub bin_degrees: f64,
    /// Weight per bin (sum of projected lengths, a0), normalised to sum 1.
    pub histogram: Vec<f64>,
    /// |<e^{4 i theta}>| and |<e^{8 i theta}>| of the weighted distribution.
    pub fourfold: f64,
    pub eightfold: f64,
    /// Angle (degrees) of the strongest 4-fold direction.
    pub fourfold_direction_degrees: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TopLayer {
    /// Layer thickness below the top face (a0).
    pub thickness: f64,
    /// Height of the top face (the highest node, a0).
    pub top: f64,
    pub nodes: usize,
    pub springs: usize,
    /// Cracks: broken springs of the layer.
    pub broken: usize,
    /// Area of the top face (a0^2).
    pub area: f64,
    pub crack_length: f64,
    /// Crack length per unit area (1/a0).
    pub crack_length_per_area: f64,
    /// Pieces of at least MIN_FRAGMENT nodes, and their sizes, largest first.
    pub fragments: usize,
    pub fragment_sizes: Vec<usize>,
    /// Smaller pieces (single nodes included).
    pub chips: usize,
    /// Fragments of the intact layer (1 unless the layer itself is sparse).
    pub intact_fragments: usize,
    /// Orientation of the broken springs.
    pub springs_orientation: Orientation,
    /// Orientation of all the layer's springs (the network's own bias).
    pub network_orientation: Orientation,
    /// Orientation of the crack paths (local tangents).
    pub path_orientation: Orientation,
    /// max(fourfold, eightfold) of the broken springs' orientation: near 1
    /// when the cracks cut only lattice directions, near 0 for cracks with
    /// no preferred direction.
    pub anisotropy_index: f64,
}

/// The top layer of a network and, for drawing, its pieces.
pub struct Layer {
    pub in_layer: Vec<bool>,
    /// Per node: index of its top-layer piece (fragments first, largest
    /// first), or None for nodes outside the layer or in chips.
    pub fragment: Vec<Option<usize>>,
}

pub fn top_layer(
    net: &Network,
    thickness: f64,
    area: f64,
    broken: &[bool],
    intact: &[bool],
    range: f64,
) -> (TopLayer, Layer) {
    let top = net
        .pos
        .iter()
        .map(|p| p[2])
        .fold(f64::NEG_INFINITY, f64::max);
    let in_layer: Vec<bool> = net.pos.iter().map(|p| p[2] >= top - thickness).collect();
    let sp = &net.springs;
    let layer_springs: Vec<usize> = (0..sp.len())
        .filter(|&s| in_layer[sp.i[s] as usize] && in_layer[sp.j[s] as usize])
        .collect();
    let proj = |s: usize| -> [f64; 2] {
        let (a, b) = (net.pos[sp.i[s] as usize], net.pos[sp.j[s] as usize]);
        [b[0] - a[0], b[1] - a[1]]
    };
    let cracks: Vec<usize> = layer_springs
        .iter()
        .copied()
        .filter(|&s| broken[s])
        .collect();
    let plen = |p: [f64; 2]| (p[0] * p[0] + p[1] * p[1]).sqrt();
    let total: f64 = layer_springs.iter().map(|&s| plen(proj(s))).sum();
    let crack_length_per_area = if total > 0.0 {
        std::f64::consts::FRAC_PI_2 * cracks.len() as f64 / total
    } else {
        0.0
    };
    let angles = |set: &[usize]| -> Vec<(f64, f64)> {
        set.iter()
            .map(|&s| {
                let p = proj(s);
                (p[1].atan2(p[0]), plen(p))
            })
            .collect()
    };
    let springs_orientation = orientation(&angles(&cracks));
    let network_orientation = orientation(&angles(&layer_springs));
    let path_orientation = orientation(&crack_tangents(net, &cracks, PATH_RADIUS * range));
    let anisotropy_index = springs_orientation
        .fourfold
        .max(springs_orientation.eightfold);

    let pieces = |keep: &dyn Fn(usize) -> bool| -> Vec<Vec<u32>> {
        let mut p: Vec<Vec<u32>> = pieces_of(net, &|s| {
            keep(s) && in_layer[sp.i[s] as usize] && in_layer[sp.j[s] as usize]
        })
        .into_iter()
        .filter(|p| in_layer[p[0] as usize])
        .collect();
        p.sort_by_key(|p| std::cmp::Reverse(p.len()));
        p
    };
    let now = pieces(&|s| intact[s]);
    let intact_fragments = pieces(&|_| true)
        .iter()
        .filter(|p| p.len() >= MIN_FRAGMENT)
        .count();
    let fragment_sizes: Vec<usize> = now
        .iter()
        .map(|p| p.len())
        .filter(|&n| n >= MIN_FRAGMENT)
        .collect();
    let mut fragment = vec![None; net.nodes()];
    for (k, p) in now.iter().enumerate().take(fragment_sizes.len()) {
        for &v in p {
            fragment[v as usize] = Some(k);
        }
    }
    (
        TopLayer {
            thickness,
            top,
            nodes: in_layer.iter().filter(|&&b| b).count(),
            springs: layer_springs.len(),
            broken: cracks.len(),
            area,
            crack_length: crack_length_per_area * area,
            crack_length_per_area,
            fragments: fragment_sizes.len(),
            chips: now.len() - fragment_sizes.len(),
            fragment_sizes,
            intact_fragments,
            springs_orientation,
            network_orientation,
            path_orientation,
            anisotropy_index,
        },
        Layer { in_layer, fragment },
    )
}

/// Weighted orientation statistics of axial angles (radians, any range).
pub fn orientation(samples: &[(f64, f64)]) -> Orientation {
    let mut hist = vec![0.0; BINS];
    let (mut c4, mut s4, mut c8, mut s8, mut wsum) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let width = std::f64::consts::PI / BINS as f64;
    for &(theta, w) in samples {
        if w <= 0.0 || !theta.is_finite() {
            continue;
        }
        let t = theta.rem_euclid(std::f64::consts::PI);
        hist[((t / width) as usize).min(BINS - 1)] += w;
        c4 += w * (4.0 * t).cos();
        s4 += w * (4.0 * t).sin();
        c8 += w * (8.0 * t).cos();
        s8 += w * (8.0 * t).sin();
        wsum += w;
    }
    if wsum > 0.0 {
        hist.iter_mut().for_each(|h| *h /= wsum);
    }
    let norm = |c: f64, s: f64| {
        if wsum > 0.0 {
            (c * c + s * s).sqrt() / wsum
        } else {
            0.0
        }
    };
    Orientation {
        bin_degrees: 180.0 / BINS as f64,
        histogram: hist,
        fourfold: norm(c4, s4),
        eightfold: norm(c8, s8),
        fourfold_direction_degrees: (s4.atan2(c4) / 4.0).to_degrees().rem_euclid(90.0),
    }
}

/// Local crack tangents (angle, coherence) from the broken springs' midpoints.
fn crack_tangents(net: &Network, cracks: &[usize], radius: f64) -> Vec<(f64, f64)> {
    let sp = &net.springs;
    let mids: Vec<Vec3> = cracks
        .iter()
        .map(|&s| {
            let (a, b) = (net.pos[sp.i[s] as usize], net.pos[sp.j[s] as usize]);
            [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.0]
        })
        .collect();
    if mids.len() < 3 || radius <= 0.0 {
        return Vec::new();
    }
    let cells = CellList::new(&mids, radius);
    mids.iter()
        .map(|p| {
            let near = cells.within(&mids, p, radius);
            if near.len() < 3 {
                return (0.0, 0.0);
            }
            let n = near.len() as f64;
            let (mx, my) = near.iter().fold((0.0, 0.0), |(x, y), &k| {
                (x + mids[k as usize][0] / n, y + mids[k as usize][1] / n)
            });
            let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
            for &k in &near {
                let (dx, dy) = (mids[k as usize][0] - mx, mids[k as usize][1] - my);
                sxx += dx * dx;
                syy += dy * dy;
                sxy += dx * dy;
            }
            let tr = sxx + syy;
            if tr <= 0.0 {
                return (0.0, 0.0);
            }
            let diff = ((sxx - syy).powi(2) + 4.0 * sxy * sxy).sqrt();
            // principal axis of the scatter: the local crack direction
            (0.5 * (2.0 * sxy).atan2(sxx - syy), diff / tr)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonics_of_simple_distributions() {
        let axes = orientation(&[(0.0, 1.0), (std::f64::consts::FRAC_PI_2, 1.0)]);
        assert!((axes.fourfold - 1.0).abs() < 1e-12);
        assert!((axes.histogram[0] - 0.5).abs() < 1e-12);
        assert!((axes.histogram[9] - 0.5).abs() < 1e-12);
        let diagonals = orientation(&[(0.0, 1.0), (std::f64::consts::FRAC_PI_4, 1.0)]);
        assert!(diagonals.fourfold < 1e-12);
        assert!((diagonals.eightfold - 1.0).abs() < 1e-12);
        let uniform: Vec<(f64, f64)> = (0..360)
            .map(|k| (k as f64 * std::f64::consts::PI / 360.0, 1.0))
            .collect();
        let u = orientation(&uniform);
        assert!(u.fourfold < 1e-9 && u.eightfold < 1e-9);
    }
}
