//! Random sequential addition of disks in a 2D object (physics.md 3.4 in the
//! plane): the same rule as in 3D, nodes no closer than minL, proposed in the
//! cells within 2 minL of the object (and inside it) so its edges see bulk
//! statistics.
//! Proposals are drawn uniformly in a uniformly chosen candidate cell of a grid
//! of side minL/sqrt2 (at most one node each); a cell that rejected a proposal
//! and is proven covered by its neighbours' exclusion disks leaves the list.
//! Rejections never bias RSA, so the statistics are exact. Hand-written
//! because no crate does RSA with cell lists.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::random::RandomParams;

/// RSA of disks of diameter d jams at coverage 0.5472, i.e. at
/// n d^2 = 0.5472 * 4 / pi.
pub const JAMMING_N_D2: f64 = 0.5472 * 4.0 / std::f64::consts::PI;

/// Side of the proposal cells: a hair below minL/sqrt2, so two points of one
/// cell are always closer than minL.
pub fn cell_side(min_distance: f64) -> f64 {
    min_distance / 2f64.sqrt() * (1.0 - 1e-9)
}

/// Place `target` nodes inside `shape` (all placed points, inside or in the
/// margin, are returned; the caller keeps those inside).
pub fn rsa(shape: &Shape, p: &RandomParams, target: usize, ctl: &Control) -> Result<Vec<Vec3>> {
    let min_d = p.min_distance;
    let min2 = min_d * min_d;
    let margin = 2.0 * min_d;
    let (blo, bhi) = shape.bounds();
    let side = cell_side(min_d);
    // two padding cells on each side so the 5 x 5 stencil needs no bounds checks
    const PAD: usize = 2;
    let inner = [0, 1].map(|d| ((bhi[d] - blo[d] + 2.0 * margin) / side).ceil() as usize);
    let dims = inner.map(|n| n + 2 * PAD);
    let lo = [0, 1].map(|d| blo[d] - margin - PAD as f64 * side);
    let cell_lo = |c: usize| -> [f64; 2] {
        [
            lo[0] + (c % dims[0]) as f64 * side,
            lo[1] + (c / dims[0]) as f64 * side,
        ]
    };
    let half_diag = 0.5 * side * 2f64.sqrt();
    let mut cand: Vec<u32> = Vec::new();
    for y in PAD..dims[1] - PAD {
        for x in PAD..dims[0] - PAD {
            let c = y * dims[0] + x;
            let l = cell_lo(c);
            let centre = [l[0] + 0.5 * side, l[1] + 0.5 * side, 0.0];
            if shape.signed_distance(&centre) <= margin - half_diag {
                cand.push(c as u32);
            }
        }
    }
    // the 24 neighbour cells, nearest first
    let mut stencil: Vec<(i64, isize)> = Vec::with_capacity(24);
    for dy in -2i64..=2 {
        for dx in -2i64..=2 {
            if (dx, dy) != (0, 0) {
                stencil.push((dx * dx + dy * dy, (dx + dims[0] as i64 * dy) as isize));
            }
        }
    }
    stencil.sort();
    let stencil: Vec<isize> = stencil.into_iter().map(|(_, o)| o).collect();
    let mut occupant = vec![u32::MAX; dims[0] * dims[1]];
    let mut pts: Vec<Vec3> = Vec::with_capacity(target + target / 2);
    let mut inside = 0usize;
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut neigh: Vec<[f64; 2]> = Vec::with_capacity(24);
    let mut proposals = 0u64;
    // cells with uncovered slivers too thin for the coverage test stay
    // candidates: a long run of rejections means RSA has jammed
    let mut failures_in_a_row = 0usize;
    while inside < target {
        proposals += 1;
        if proposals.is_multiple_of(65536) {
            ctl.check()?;
            ctl.stage("build", 0.5 * inside as f64 / target as f64);
        }
        if cand.is_empty() || failures_in_a_row > 1_000_000 + 20 * cand.len() {
            return Err(Error::invalid(
                if matches!(p.count, crate::network::random::Count::Nodes(_)) {
                    "network.nodes"
                } else {
                    "network.density"
                },
                format!(
                    "random sequential addition jammed: only {inside} of the {target} requested nodes fit in the object with min_distance {min_d}; ask for at most {inside}"
                ),
            ));
        }
        let slot = rng.random_range(0..cand.len());
        let c = cand[slot] as usize;
        let l = cell_lo(c);
        let x = [
            l[0] + rng.random::<f64>() * side,
            l[1] + rng.random::<f64>() * side,
        ];
        let free = stencil.iter().all(|&o| {
            let q = occupant[(c as isize + o) as usize];
            q == u32::MAX || {
                let y = &pts[q as usize];
                (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) >= min2
            }
        });
        if free {
            occupant[c] = pts.len() as u32;
            let point = [x[0], x[1], 0.0];
            if shape.contains(&point) {
                inside += 1;
            }
            pts.push(point);
            cand.swap_remove(slot);
            failures_in_a_row = 0;
            continue;
        }
        failures_in_a_row += 1;
        neigh.clear();
        for &o in &stencil {
            let q = occupant[(c as isize + o) as usize];
            if q != u32::MAX {
                neigh.push([pts[q as usize][0], pts[q as usize][1]]);
            }
        }
        if covered(&l, side, 3, &neigh, min2) {
            cand.swap_remove(slot);
        }
    }
    Ok(pts)
}

/// Is the square [lo, lo + side]^2 inside the union of the exclusion disks?
/// Proven by one disk holding the whole square, or recursively all four halves.
fn covered(lo: &[f64; 2], side: f64, depth: u32, centres: &[[f64; 2]], r2: f64) -> bool {
    let one = centres.iter().any(|q| {
        let fx = (q[0] - lo[0]).abs().max((q[0] - lo[0] - side).abs());
        let fy = (q[1] - lo[1]).abs().max((q[1] - lo[1] - side).abs());
        fx * fx + fy * fy < r2
    });
    if one {
        return true;
    }
    if depth == 0 {
        return false;
    }
    let h = 0.5 * side;
    (0..4).all(|k| {
        let sub = [lo[0] + h * (k & 1) as f64, lo[1] + h * (k >> 1) as f64];
        covered(&sub, h, depth - 1, centres, r2)
    })
}

#[cfg(test)]
mod tests {
    use crate::control::Control;
    use crate::geometry::Shape;
    use crate::network::random::{build, Count, RandomParams};

    fn params(seed: u64, count: Count) -> RandomParams {
        RandomParams {
            min_distance: 0.8,
            max_distance: 1.6,
            count,
            seed,
            mass_density: 1.0,
        }
    }

    #[test]
    fn disks_are_reproducible_exact_in_number_and_never_closer_than_min_distance() {
        let shape = Shape::Disk { radius: 9.0 };
        let a = build(&shape, &params(5, Count::Density(0.9)), &Control::silent()).unwrap();
        let b = build(&shape, &params(5, Count::Density(0.9)), &Control::silent()).unwrap();
        let c = build(&shape, &params(6, Count::Density(0.9)), &Control::silent()).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.pos, c.pos);
        assert_eq!(a.dim, 2);
        assert_eq!(a.nodes(), (0.9 * shape.measure()).round() as usize);
        let mut pairs = 0;
        for i in 0..a.nodes() {
            assert_eq!(a.pos[i][2], 0.0);
            for j in i + 1..a.nodes() {
                let d = crate::geometry::norm(&crate::geometry::sub(&a.pos[i], &a.pos[j]));
                assert!(d >= 0.8, "pair {i} {j} at {d}");
                pairs += (d < 1.6) as usize;
            }
        }
        assert_eq!(pairs, a.springs.len());
        // admission's spring bound holds
        let counts = params(5, Count::Density(0.9)).count(&shape);
        assert!(a.springs.len() as f64 <= counts.springs);
        // the edge sees bulk statistics: the outer ring holds its share
        let ring = a
            .pos
            .iter()
            .filter(|x| shape.signed_distance(x) > -1.5)
            .count() as f64;
        let share = 1.0 - (7.5f64 / 9.0).powi(2);
        assert!((ring / a.nodes() as f64 - share).abs() < 0.05, "{ring}");
    }

    #[test]
    fn a_jammed_plane_is_refused_not_looped_on() {
        // admitted by the small-object allowance, unreachable in practice
        let shape = Shape::Rectangle { size: [20.0, 6.0] };
        let mut p = params(1, Count::Density(0.8));
        p.min_distance = 1.0;
        p.check_reachable(&shape).unwrap();
        let e = build(&shape, &p, &Control::silent()).unwrap_err();
        assert!(e.message().contains("jammed"), "{e}");
        assert_eq!(e.field(), Some("network.density"));
    }
}
