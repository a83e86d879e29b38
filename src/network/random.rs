//! Random (disordered) networks, physics.md 3.4: nodes by random sequential
//! addition (RSA) with a hard minimum distance (`random_space.rs` in 3D,
//! `random_plane.rs` in 2D), then a spring between every pair closer than the
//! maximum distance; the parameters, the counts and spring bounds admission
//! uses, and the connection step.

use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::cells::CellList;
use crate::network::random_plane::JAMMING_N_D2;
use crate::network::{Angles, Counts, Lattice, Network, Springs};

/// RSA of hard spheres of diameter d jams at packing fraction 0.3841, i.e. at
/// n d^3 = 0.3841 * 6 / pi.
pub const JAMMING_N_D3: f64 = 0.3841 * 6.0 / std::f64::consts::PI;

/// How many nodes to place.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Count {
    /// Exactly this many nodes inside the object.
    Nodes(usize),
    /// This many nodes per unit volume (N = round(n V)).
    Density(f64),
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RandomParams {
    pub min_distance: f64,
    pub max_distance: f64,
    pub count: Count,
    pub seed: u64,
    /// Mass density (m0/a0^3; m0/a0^2 in 2D).
    pub mass_density: f64,
}

impl RandomParams {
    /// Target number of nodes inside the object.
    pub fn target(&self, shape: &Shape) -> usize {
        match self.count {
            Count::Nodes(n) => n,
            Count::Density(n) => (n * shape.measure()).round() as usize,
        }
    }

    pub(crate) fn count_field(&self) -> &'static str {
        match self.count {
            Count::Nodes(_) => "network.nodes",
            Count::Density(_) => "network.density",
        }
    }

    /// Refuse, before any work, a request beyond RSA's jamming limit.
    // `!(nd3 <= ...)` on purpose: a NaN packing is refused too
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn check_reachable(&self, shape: &Shape) -> Result<()> {
        let v = shape.measure();
        let target = self.target(shape);
        let dim = shape.dim() as i32;
        let (jamming, power) = if dim == 2 {
            (JAMMING_N_D2, "^2")
        } else {
            (JAMMING_N_D3, "^3")
        };
        let nd3 = target as f64 / v * self.min_distance.powi(dim);
        if !(v.is_finite() && v > 0.0 && nd3.is_finite()) {
            return Err(Error::invalid(
                self.count_field(),
                format!(
                    "{target} nodes in volume {v} at min_distance {} is not a finite packing; use numbers of a sane scale",
                    self.min_distance
                ),
            ));
        }
        if target == 0 {
            return Err(Error::invalid(
                self.count_field(),
                format!("asks for no node at all in an object of volume {v}"),
            ));
        }
        // small objects fluctuate: allow three standard deviations of the count
        let jam_count = jamming * v / self.min_distance.powi(dim);
        if !(nd3 <= jamming * (1.0 + 3.0 / jam_count.max(1.0).sqrt())) {
            let reachable = jam_count.floor();
            return Err(Error::invalid(
                self.count_field(),
                format!(
                    "{target} nodes with min_distance {} in {} {v} means n*min_distance{power} = {nd3:.3}, beyond the jamming limit {jamming:.3} of random sequential addition: at most about {reachable} nodes can be placed",
                    self.min_distance,
                    if dim == 2 { "area" } else { "volume" }
                ),
            ));
        }
        Ok(())
    }

    /// Sizes before building, for the job limits: the node count is exact
    /// (the target), the springs a bound ([`springs_per_node`]: RSA packs pairs
    /// near minL more densely than a uniform gas); `grid` is the RSA grid's
    /// cell count.
    pub fn count(&self, shape: &Shape) -> Counts {
        let n = self.target(shape) as f64;
        let lo = self.min_distance;
        let dim = shape.dim();
        let springs = springs_bound(dim, n, n / shape.measure(), lo, self.max_distance);
        let (blo, bhi) = shape.bounds();
        let side = lo / (dim as f64).sqrt();
        let grid = (0..dim)
            .map(|d| ((bhi[d] - blo[d] + 4.0 * lo) / side).ceil() + 4.0)
            .product();
        Counts {
            nodes: n,
            springs,
            grid,
            exact: false,
        }
    }
}

/// Bound on the springs of an RSA network of `nodes` nodes at `density`
/// nodes per volume: the mean-field count nodes density V_shell / 2 times
/// [`PAIR_EXCESS`] plus three standard deviations and a few springs (small
/// networks fluctuate), capped by the packing bound (balls of diameter minL
/// around the neighbours fit in the ball of radius maxL + minL/2, less the
/// node's own).
pub fn springs_bound(dim: usize, nodes: f64, density: f64, min_d: f64, max_d: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let shell = if dim == 2 {
        pi * (max_d.powi(2) - min_d.powi(2)).max(0.0)
    } else {
        4.0 / 3.0 * pi * (max_d.powi(3) - min_d.powi(3)).max(0.0)
    };
    let packing = ((2.0 * max_d / min_d + 1.0).powi(dim as i32) - 1.0) / 2.0;
    let mean = nodes * density * shell / 2.0;
    (mean * PAIR_EXCESS + 3.0 * mean.sqrt() + 8.0).min(nodes * packing)
}

/// The springs an RSA network typically has, for its memory estimate: the
/// mean-field count times the excess of pairs near contact, a fixed number
/// of pairs per node spread over the shell: 1 + 0.9 phi minL^d / (maxL^d -
/// minL^d) with phi = n minL^d (measured on 20^3 boxes near 90% of jamming:
/// 1.00 for set A, 1.28 at maxL = 1.5 minL, 1.74 at 1.25 minL, 2.2 at
/// 1.125 minL; the formula gives 1.11, 1.26, 1.62 and 2.4), never above
/// [`springs_bound`].
pub fn springs_expected(dim: usize, nodes: f64, density: f64, min_d: f64, max_d: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let shell = if dim == 2 {
        pi * (max_d.powi(2) - min_d.powi(2)).max(0.0)
    } else {
        4.0 / 3.0 * pi * (max_d.powi(3) - min_d.powi(3)).max(0.0)
    };
    let d = dim as i32;
    let phi = density * min_d.powi(d);
    // scale-free: the shell relative to the exclusion volume
    let excess = 1.0 + 0.9 * phi / ((max_d / min_d).powi(d) - 1.0).max(1e-12);
    (nodes * density * shell / 2.0 * excess).min(springs_bound(dim, nodes, density, min_d, max_d))
}

/// Bound on the ratio of an RSA network's springs to the mean-field count:
/// RSA packs pairs near minL more densely than a uniform gas, most in thin
/// shells (maxL close to minL) near jamming; the property test
/// (tests/admission.rs) builds admitted networks against it.
pub const PAIR_EXCESS: f64 = 2.5;

/// Place nodes by RSA and connect them.
pub fn build(shape: &Shape, p: &RandomParams, ctl: &Control) -> Result<Network> {
    let target = p.target(shape);
    let placed = if shape.dim() == 2 {
        crate::network::random_plane::rsa(shape, p, target, ctl)?
    } else {
        crate::network::random_space::rsa(shape, p, target, ctl)?
    };
    connect(shape, p, placed, ctl)
}

fn connect(shape: &Shape, p: &RandomParams, placed: Vec<Vec3>, ctl: &Control) -> Result<Network> {
    let kept: Vec<Vec3> = placed.into_iter().filter(|x| shape.contains(x)).collect();
    // renumber in cell order so neighbours are close in memory
    let cells = CellList::new(&kept, p.max_distance);
    let pos: Vec<Vec3> = cells
        .spatial_order()
        .iter()
        .map(|&v| kept[v as usize])
        .collect();
    drop(kept);
    let cells = CellList::new(&pos, p.max_distance);
    let pairs = cells.pairs_within(&pos, p.max_distance, ctl)?;
    // the rest lengths in parallel (each its own: the same bits on any number
    // of threads)
    let rest: Vec<f64> = {
        use rayon::prelude::*;
        pairs
            .par_iter()
            .map(|&(i, j)| {
                let (a, b) = (&pos[i as usize], &pos[j as usize]);
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
            })
            .collect()
    };
    let (i, j): (Vec<u32>, Vec<u32>) = pairs.into_iter().unzip();
    let springs = Springs {
        k: vec![1.0; i.len()],
        i,
        j,
        rest,
    };
    let n = pos.len();
    let surface = pos
        .iter()
        .map(|x| shape.signed_distance(x) > -p.min_distance)
        .collect();
    let volume = shape.measure();
    Ok(Network {
        dim: shape.dim(),
        mass: vec![p.mass_density * volume / n as f64; n],
        pos,
        surface,
        springs,
        angles: Angles::default(),
        volume,
        spring_constant: 1.0,
        angular_constant: 0.0,
        lattice: Lattice::Random {
            min_distance: p.min_distance,
            max_distance: p.max_distance,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(seed: u64, count: Count) -> RandomParams {
        RandomParams {
            min_distance: 0.8,
            max_distance: 1.5,
            count,
            seed,
            mass_density: 1.0,
        }
    }

    fn cube(side: f64) -> Shape {
        Shape::Box {
            size: [side, side, side],
        }
    }

    #[test]
    fn reproducible_from_the_seed_and_respects_min_distance() {
        let shape = cube(8.0);
        let a = build(&shape, &params(7, Count::Density(1.29)), &Control::silent()).unwrap();
        let b = build(&shape, &params(7, Count::Density(1.29)), &Control::silent()).unwrap();
        let c = build(&shape, &params(8, Count::Density(1.29)), &Control::silent()).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.pos, c.pos);
        assert_eq!(a.nodes(), (1.29f64 * 512.0).round() as usize);
        // brute force: no pair closer than min_distance, springs exactly the pairs < max
        let mut pairs = 0;
        for i in 0..a.nodes() {
            for j in i + 1..a.nodes() {
                let d = crate::geometry::norm(&crate::geometry::sub(&a.pos[i], &a.pos[j]));
                assert!(d >= 0.8, "pair {i} {j} at {d}");
                pairs += (d < 1.5) as usize;
            }
        }
        assert_eq!(pairs, a.springs.len());
        assert!(a.pos.iter().all(|x| shape.contains(x)));
    }

    #[test]
    fn exact_node_count_and_uniform_density() {
        let shape = cube(12.0);
        let n = build(&shape, &params(3, Count::Nodes(2000)), &Control::silent()).unwrap();
        assert_eq!(n.nodes(), 2000);
        // no wall layering: the outer shell of depth 1 holds its share of nodes
        let shell = n
            .pos
            .iter()
            .filter(|x| shape.signed_distance(x) > -1.0)
            .count() as f64;
        let share = 1.0 - (10.0f64 / 12.0).powi(3);
        assert!((shell / 2000.0 - share).abs() < 0.05, "{shell}");
    }

    /// FNV-1a over the network's bits: positions in order, springs in order (ends,
    /// constant, rest length), surface flags and masses.
    fn fingerprint(net: &Network) -> u64 {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut eat = |w: u64| {
            for b in w.to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        };
        eat(net.nodes() as u64);
        eat(net.springs.len() as u64);
        for x in &net.pos {
            x.iter().for_each(|c| eat(c.to_bits()));
        }
        for s in 0..net.springs.len() {
            eat(((net.springs.i[s] as u64) << 32) | net.springs.j[s] as u64);
            eat(net.springs.k[s].to_bits());
            eat(net.springs.rest[s].to_bits());
        }
        net.surface.iter().for_each(|&b| eat(b as u64));
        net.mass.iter().for_each(|m| eat(m.to_bits()));
        h
    }

    fn set_a_cube(n: usize, seed: u64) -> Network {
        let shape = cube((n as f64 / 1.29).cbrt());
        build(&shape, &params(seed, Count::Nodes(n)), &Control::silent()).unwrap()
    }

    /// The output for a seed is pinned bit for bit: every test and validation
    /// figure on random networks depends on it, so a faster generator must
    /// reproduce the same random sequence (hashes taken from the generator of
    /// commit c5e14fe).
    #[test]
    fn rsa_output_is_pinned_bit_for_bit() {
        let got = [
            fingerprint(&set_a_cube(1_000, 1)),
            fingerprint(&set_a_cube(1_000, 2)),
            fingerprint(&set_a_cube(10_000, 1)),
            fingerprint(&set_a_cube(10_000, 3)),
        ];
        assert_eq!(
            got,
            [
                0xec6c_3d4d_cca2_ff37,
                0xdc10_d321_d497_c62d,
                0x743c_38ef_c7eb_7451,
                0xba03_ec72_3cad_2ce1
            ],
            "{got:#x?}"
        );
        // a sphere and a pruned cylinder at other statistics
        let sphere = build(
            &Shape::Sphere { radius: 7.0 },
            &params(5, Count::Density(1.29)),
            &Control::silent(),
        )
        .unwrap();
        let mut cyl = build(
            &Shape::Cylinder {
                radius: 4.0,
                height: 10.0,
            },
            &RandomParams {
                min_distance: 0.6,
                max_distance: 0.95,
                count: Count::Density(2.5),
                seed: 11,
                mass_density: 2.0,
            },
            &Control::silent(),
        )
        .unwrap();
        let pruned = crate::network::stats::prune_floppy(&mut cyl, &Control::silent()).unwrap();
        let got = [fingerprint(&sphere), fingerprint(&cyl), pruned.nodes as u64];
        assert_eq!(
            got,
            [0xf78d_e543_ed2e_77d4, 0xd1f6_2f87_f879_5324, 14],
            "{got:#x?}"
        );
    }

    /// As [`rsa_output_is_pinned_bit_for_bit`] at 10^5 nodes.
    #[test]
    fn rsa_output_is_pinned_bit_for_bit_at_1e5_nodes() {
        let got = fingerprint(&set_a_cube(100_000, 1));
        assert_eq!(got, 0x5ec6_ccee_4d50_df7d, "{got:#x}");
    }

    #[test]
    fn unreachable_counts_are_refused_with_the_reachable_count() {
        let shape = cube(8.0);
        // admission's check (the builder itself finds out by jamming)
        let e = params(1, Count::Density(1.6))
            .check_reachable(&shape)
            .unwrap_err();
        assert_eq!(e.field(), Some("network.density"));
        assert!(e.message().contains("at most about"), "{e}");
        // just under the jamming limit: RSA cannot reach it in practice either
        let Err(e) = build(
            &shape,
            &params(1, Count::Density(1.425)),
            &Control::silent(),
        ) else {
            panic!("n minL^3 = 0.7296 is beyond what RSA reaches in practice")
        };
        assert!(e.message().contains("jammed"), "{e}");
    }
}
