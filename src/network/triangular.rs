//! The 2D triangular lattice (physics.md 3.5): equilateral triangles of side a,
//! one k, optionally Kirkwood angular springs between adjacent bonds at each node.
//!
//! Angular constant, in the paper's convention: the job gives `angular` = beta_p
//! (k0 a0^2 per rad^2), for which the paper prints nu2 = (1 - x)/(3 + x) with
//! x = 3 beta_p / (2 k a^2). In this code each angle stores (beta/2)(delta theta)^2
//! with beta = beta_p / 4, which gives the same x = 6 beta / (k a^2); so the mapping
//! is `beta_per_angle = angular / 4`.
//!
//! Sites: rows of spacing a sqrt3/2 with every other row shifted by a/2, the
//! lattice centred on the shape's centre; sites inside the shape are kept.

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::cells::CellList;
use crate::network::{Angles, Counts, Lattice, Network, Springs};

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TriangularParams {
    pub spacing: f64,
    /// beta_p of the paper's convention (0: no angular springs).
    pub angular: f64,
    /// Mass density (m0/a0^2).
    pub density: f64,
}

/// Per-angle constant of this code from the paper's beta_p.
pub fn beta_per_angle(angular_paper: f64) -> f64 {
    angular_paper / 4.0
}

pub fn build(shape: &Shape, p: &TriangularParams, ctl: &Control) -> Result<Network> {
    if shape.dim() != 2 {
        return Err(Error::invalid(
            "shape.kind",
            "triangular lattices fill 2D shapes (rectangle, disk)",
        ));
    }
    let a = p.spacing;
    let h = a * 3f64.sqrt() / 2.0;
    let (rows, cols) = grid(shape, a)?;
    let mut pos = Vec::new();
    for j in -rows..=rows {
        ctl.check()?;
        for i in -cols..=cols {
            let x = site(shape, a, i, j);
            if shape.contains(&x) {
                pos.push(x);
            }
        }
    }
    // nearest neighbours are the pairs within a; the next distance is a sqrt3
    let range = 1.01 * a;
    let cells = CellList::new(&pos, range);
    let pairs = cells.pairs_within(&pos, range, ctl)?;
    let mut springs = Springs::default();
    for (i, j) in pairs {
        springs.push(i, j, 1.0, a);
    }
    let n = pos.len();
    let mut net = Network {
        dim: 2,
        mass: vec![p.density * a * h; n],
        surface: vec![false; n],
        pos,
        springs,
        angles: Angles::default(),
        volume: shape.measure(),
        spring_constant: 1.0,
        angular_constant: 0.0,
        lattice: Lattice::Triangular { a },
    };
    // surface: fewer than 6 neighbours
    let (off, _) = net.adjacency();
    for v in 0..n {
        net.surface[v] = off[v + 1] - off[v] < 6;
    }
    if p.angular > 0.0 {
        net.angles = adjacent_angles(&net, beta_per_angle(p.angular));
        net.angular_constant = p.angular;
    }
    Ok(net)
}

/// Angles between consecutive bonds around each node that subtend less than pi
/// (six per bulk node, fewer on the boundary), each with constant `beta`.
pub fn adjacent_angles(net: &Network, beta: f64) -> Angles {
    let (off, adj) = net.adjacency();
    let mut angles = Angles::default();
    let mut around: Vec<(f64, u32)> = Vec::new();
    for v in 0..net.nodes() {
        around.clear();
        let pv = net.pos[v];
        for &(w, _) in &adj[off[v] as usize..off[v + 1] as usize] {
            let q = net.pos[w as usize];
            around.push(((q[1] - pv[1]).atan2(q[0] - pv[0]), w));
        }
        around.sort_by(|x, y| x.0.total_cmp(&y.0));
        let m = around.len();
        if m < 2 {
            continue;
        }
        for t in 0..m {
            let (t0, a) = around[t];
            let (t1, b) = around[(t + 1) % m];
            let mut gap = t1 - t0;
            if gap <= 0.0 {
                gap += 2.0 * std::f64::consts::PI;
            }
            if gap < std::f64::consts::PI - 1e-6 {
                angles.center.push(v as u32);
                angles.a.push(a);
                angles.b.push(b);
                angles.beta.push(beta);
                angles.rest.push(gap);
            }
        }
    }
    angles
}

/// Most sites along one axis of a triangular lattice.
pub const MAX_SITES_PER_AXIS: f64 = 1e7;

/// Rows and columns of the site grid, centred on the shape: rows `-rows..=rows`
/// (spacing a sqrt3/2, odd rows shifted by a/2), columns `-cols..=cols`.
fn grid(shape: &Shape, a: f64) -> Result<(i64, i64)> {
    let h = a * 3f64.sqrt() / 2.0;
    let (lo, hi) = shape.bounds();
    let rows = (0.5 * (hi[1] - lo[1]) / h + 1e-9).floor();
    let cols = (0.5 * (hi[0] - lo[0]) / a + 1e-9).floor() + 1.0;
    for (n, axis) in [(cols, "x"), (rows, "y")] {
        if !(n.is_finite() && 2.0 * n + 1.0 <= MAX_SITES_PER_AXIS) {
            return Err(Error::TooBig {
                field: "network.spacing".into(),
                message: format!(
                    "{:.3e} sites of spacing {a} along {axis}, over the limit of {MAX_SITES_PER_AXIS:.0e} per axis; use a coarser network or a smaller object",
                    2.0 * n + 1.0
                ),
                estimate: if n.is_nan() { f64::INFINITY } else { 2.0 * n + 1.0 },
                limit: MAX_SITES_PER_AXIS,
            });
        }
    }
    Ok((rows as i64, cols as i64))
}

fn site(shape: &Shape, a: f64, i: i64, j: i64) -> Vec3 {
    let h = a * 3f64.sqrt() / 2.0;
    let (lo, hi) = shape.bounds();
    let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let shift = if j.rem_euclid(2) == 1 { 0.5 } else { 0.0 };
    [c[0] + (i as f64 + shift) * a, c[1] + j as f64 * h, 0.0]
}

/// Exact nodes and springs of the lattice `build` makes, counted row by row
/// (each row holds an interval of sites around the middle, found by bisection
/// with the builder's own inside test) without building it. The count stops
/// once it passes `cap` nodes (then a lower bound, above the cap).
pub fn count(shape: &Shape, p: &TriangularParams, cap: f64) -> Result<Counts> {
    let a = p.spacing;
    let (rows, cols) = grid(shape, a)?;
    let inside = |i: i64, j: i64| shape.contains(&site(shape, a, i, j));
    let interval = |j: i64| -> Option<(i64, i64)> {
        let start = [0, -1].into_iter().find(|&i| inside(i, j))?;
        // largest i in [start, cols] and smallest in [-cols, start] inside
        let (mut good, mut bad) = (start, cols + 1);
        while bad - good > 1 {
            let mid = good + (bad - good) / 2;
            if inside(mid, j) {
                good = mid
            } else {
                bad = mid
            }
        }
        let hi = good;
        let (mut good, mut bad) = (start, -cols - 1);
        while good - bad > 1 {
            let mid = good - (good - bad) / 2;
            if inside(mid, j) {
                good = mid
            } else {
                bad = mid
            }
        }
        Some((good, hi))
    };
    let mut ivs: Vec<Option<(i64, i64)>> = Vec::new();
    let mut upper = 0.0;
    for j in -rows..=rows {
        let iv = interval(j);
        if let Some((a, b)) = iv {
            upper += (b - a + 1) as f64;
        }
        if upper > cap {
            return Ok(Counts {
                nodes: upper,
                springs: upper,
                grid: upper,
                exact: false,
            });
        }
        ivs.push(iv);
    }
    let len = |lo: i64, hi: i64| (hi - lo + 1).max(0) as f64;
    let (mut nodes, mut springs) = (0.0, 0.0);
    for (r, iv) in ivs.iter().enumerate() {
        let Some((a0, b0)) = *iv else { continue };
        nodes += len(a0, b0);
        springs += (len(a0, b0) - 1.0).max(0.0);
        let j = r as i64 - rows;
        if let Some(Some((c, d))) = ivs.get(r + 1) {
            // neighbours in the next row: i' = i + delta
            let deltas = if j.rem_euclid(2) == 1 {
                [0, 1]
            } else {
                [-1, 0]
            };
            for delta in deltas {
                springs += len(a0.max(c - delta), b0.min(d - delta));
            }
        }
    }
    let grid = ((2 * rows + 1) * (2 * cols + 1)) as f64;
    Ok(Counts {
        nodes,
        springs,
        grid,
        exact: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_the_built_counts() {
        let shapes = [
            Shape::Disk { radius: 4.0 },
            Shape::Disk { radius: 2.7 },
            Shape::Disk { radius: 0.3 },
            Shape::Rectangle { size: [5.0, 3.0] },
            Shape::Rectangle { size: [2.0, 2.0] },
            Shape::Rectangle { size: [0.5, 7.3] },
        ];
        for shape in &shapes {
            for a in [1.0, 0.5, 0.3, 0.25] {
                let p = TriangularParams {
                    spacing: a,
                    angular: 0.0,
                    density: 1.0,
                };
                let c = count(shape, &p, 1e9).unwrap();
                let net = build(shape, &p, &Control::silent()).unwrap();
                assert_eq!(
                    (c.nodes, c.springs),
                    (net.nodes() as f64, net.springs.len() as f64),
                    "{shape:?} {a}"
                );
            }
        }
    }

    #[test]
    fn bulk_nodes_have_six_neighbours_and_six_angles() {
        let shape = Shape::Disk { radius: 4.0 };
        let net = build(
            &shape,
            &TriangularParams {
                spacing: 1.0,
                angular: 0.4,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        assert!(net
            .pos
            .iter()
            .any(|p| p[0].abs() < 1e-12 && p[1].abs() < 1e-12));
        let (off, _) = net.adjacency();
        let bulk = (0..net.nodes())
            .filter(|&v| off[v + 1] - off[v] == 6)
            .count();
        assert!(bulk > 30);
        let centre = net
            .pos
            .iter()
            .position(|p| p[0].abs() < 1e-12 && p[1].abs() < 1e-12)
            .unwrap() as u32;
        let at_centre = net.angles.center.iter().filter(|&&c| c == centre).count();
        assert_eq!(at_centre, 6);
        assert!(net
            .angles
            .rest
            .iter()
            .all(|t| (t - std::f64::consts::PI / 3.0).abs() < 1e-9));
        assert!(net.springs.rest.iter().all(|&l| l == 1.0));
    }
}
