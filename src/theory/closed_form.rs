//! Closed-form moduli of the infinite lattices (physics.md 3.1, 3.2, 3.5), at the
//! network's current spring constants. Random networks have none.

use crate::network::triangular::beta_per_angle;
use crate::network::{Lattice, Network};
use crate::theory::isotropic::Isotropic;

/// Closed-form Lame constants (lambda, mu) of the bulk lattice, if it has them.
pub fn lame(net: &Network) -> Option<(f64, f64)> {
    let k = net.spring_constant;
    match net.lattice {
        // s18: lambda = mu = k/a
        Lattice::Cubic { a, s14: false, .. } => Some((k / a, k / a)),
        // s14: lambda = mu = kappa/(2a)
        Lattice::Cubic { a, s14: true, .. } => Some((k / (2.0 * a), k / (2.0 * a))),
        Lattice::Triangular { a } => {
            let (c, dmu) = triangular_shear_parts(k, a, net.angular_constant);
            Some((c - dmu, c + dmu))
        }
        Lattice::Random { .. } => None,
    }
}

/// The triangular lattice's shear modulus from its springs and from its
/// angles: lambda = mu = sqrt3 k / 4 without angles, which add
/// 3 sqrt3 beta / (2 a^2) to mu and take it from lambda (K2 unchanged);
/// `angular_paper` is beta_p (beta = beta_p / 4 per angle).
pub fn triangular_shear_parts(k: f64, a: f64, angular_paper: f64) -> (f64, f64) {
    let beta = beta_per_angle(angular_paper);
    (
        3f64.sqrt() * k / 4.0,
        3.0 * 3f64.sqrt() * beta / (2.0 * a * a),
    )
}

pub fn isotropic(net: &Network) -> Option<Isotropic> {
    lame(net).map(|(l, m)| Isotropic::from_lame(net.dim, l, m))
}

/// Poisson ratio of the triangular Kirkwood lattice in the paper's convention,
/// nu2 = (1 - x)/(3 + x) with x = 3 beta_p / (2 k a^2).
pub fn kirkwood_poisson_ratio(k: f64, a: f64, angular_paper: f64) -> f64 {
    let x = 3.0 * angular_paper / (2.0 * k * a * a);
    (1.0 - x) / (3.0 + x)
}
