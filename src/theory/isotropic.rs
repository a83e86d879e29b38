//! Isotropic elastic constants and the relations between them (physics.md 1).

use serde::{Deserialize, Serialize};

/// Every isotropic constant, in k0/a0 (3D) or k0 (2D, per unit thickness).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct Isotropic {
    /// Young's modulus E (E2 in 2D).
    pub youngs_modulus: f64,
    /// Poisson ratio nu (nu2 in 2D).
    pub poisson_ratio: f64,
    /// Bulk modulus K (K2 = lambda + mu in 2D).
    pub bulk_modulus: f64,
    /// Shear modulus mu.
    pub shear_modulus: f64,
    /// First Lame constant lambda.
    pub lame_lambda: f64,
}

impl Isotropic {
    /// From bulk and shear modulus in `dim` dimensions.
    pub fn from_bulk_shear(dim: usize, k: f64, mu: f64) -> Self {
        if dim == 3 {
            Isotropic {
                youngs_modulus: 9.0 * k * mu / (3.0 * k + mu),
                poisson_ratio: (3.0 * k - 2.0 * mu) / (2.0 * (3.0 * k + mu)),
                bulk_modulus: k,
                shear_modulus: mu,
                lame_lambda: k - 2.0 * mu / 3.0,
            }
        } else {
            Isotropic {
                youngs_modulus: 4.0 * k * mu / (k + mu),
                poisson_ratio: (k - mu) / (k + mu),
                bulk_modulus: k,
                shear_modulus: mu,
                lame_lambda: k - mu,
            }
        }
    }

    /// From the Lame constants.
    pub fn from_lame(dim: usize, lambda: f64, mu: f64) -> Self {
        let k = if dim == 3 {
            lambda + 2.0 * mu / 3.0
        } else {
            lambda + mu
        };
        Self::from_bulk_shear(dim, k, mu)
    }

    /// The Poisson ratio every isotropic central-force network has (Cauchy relation
    /// lambda = mu): 1/4 in 3D, 1/3 in 2D.
    pub fn cauchy_poisson_ratio(dim: usize) -> f64 {
        if dim == 3 {
            0.25
        } else {
            1.0 / 3.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relations_hold() {
        let m = Isotropic::from_lame(3, 1.0, 1.0);
        assert!((m.youngs_modulus - 2.5).abs() < 1e-15);
        assert!((m.poisson_ratio - 0.25).abs() < 1e-15);
        assert!(
            (m.youngs_modulus - 3.0 * m.bulk_modulus * (1.0 - 2.0 * m.poisson_ratio)).abs() < 1e-14
        );
        assert!(
            (m.shear_modulus - m.youngs_modulus / (2.0 * (1.0 + m.poisson_ratio))).abs() < 1e-14
        );
        let m = Isotropic::from_lame(2, 0.7, 1.3);
        assert!((m.youngs_modulus - 4.0 * 1.3 * 2.0 / (0.7 + 2.6)).abs() < 1e-14);
        assert!((m.poisson_ratio - 0.7 / (0.7 + 2.6)).abs() < 1e-15);
    }
}
