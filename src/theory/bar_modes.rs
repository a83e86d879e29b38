//! Free vibration of a prismatic bar along x (length L, section b x h, E, nu,
//! density rho), the formulas the `modes` scene compares with (physics.md
//! 4.7). Frequencies f in cycles per unit time (omega = 2 pi f).
//! - Bending, Euler-Bernoulli: f_n = (beta_n L)^2 / (2 pi L^2)
//!   sqrt(E I / (rho A)); Timoshenko's first-order correction for shear and
//!   rotary inertia: f_n / sqrt(1 + (beta_n r)^2 (1 + E / (kappa G))), r^2 =
//!   I / A, kappa = 10 (1 + nu) / (12 + 11 nu) (Cowper 1966, a rectangle).
//! - Longitudinal: fixed-free (2n - 1) / (4L) sqrt(E / rho), free-free
//!   n / (2L) sqrt(E / rho).
//! - Torsion (Saint-Venant, warping free): fixed-free (2n - 1) / (4L)
//!   sqrt(G J / (rho I_p)), free-free n / (2L) sqrt(...), J the torsion
//!   constant of the rectangle (its series), I_p = b h (b^2 + h^2) / 12.

use std::f64::consts::PI;

/// beta_n L of a clamped-free beam: roots of cos x cosh x = -1.
const CLAMPED_FREE: [f64; 5] = [
    1.875_104_068_711_961,
    4.694_091_132_974_175,
    7.854_757_438_237_613,
    10.995_540_734_875_467,
    14.137_168_391_046_47,
];

/// beta_n L of a free-free beam: the roots of cos x cosh x = 1 above 0.
const FREE_FREE: [f64; 5] = [
    4.730_040_744_862_704,
    7.853_204_624_095_838,
    10.995_607_838_001_671,
    14.137_165_491_257_464,
    17.278_759_657_399_48,
];

/// How the bar is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ends {
    /// x-min end clamped, x-max free.
    ClampedFree,
    /// Both ends free (a free body).
    FreeFree,
}

/// beta_n L of the n-th bending mode (n from 1); above the table the
/// asymptotes (2n - 1) pi / 2 and (2n + 1) pi / 2, within 1e-7 there.
pub fn beta_l(ends: Ends, n: usize) -> f64 {
    let k = n.max(1) - 1;
    match ends {
        Ends::ClampedFree => CLAMPED_FREE
            .get(k)
            .copied()
            .unwrap_or((2 * n - 1) as f64 * PI / 2.0),
        Ends::FreeFree => FREE_FREE
            .get(k)
            .copied()
            .unwrap_or((2 * n + 1) as f64 * PI / 2.0),
    }
}

/// Cowper's shear coefficient of a rectangle.
pub fn shear_coefficient(nu: f64) -> f64 {
    10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)
}

/// The section and material of a bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bar {
    pub length: f64,
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub density: f64,
    /// Section area (2D: the width h, per unit thickness).
    pub area: f64,
}

impl Bar {
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Euler-Bernoulli and Timoshenko frequencies of the n-th bending mode
    /// about a section axis of second moment `inertia`.
    pub fn bending(&self, ends: Ends, n: usize, inertia: f64) -> (f64, f64) {
        let bl = beta_l(ends, n);
        let l = self.length;
        let eb = bl * bl / (2.0 * PI * l * l)
            * (self.youngs_modulus * inertia / (self.density * self.area)).sqrt();
        let r2 = inertia / self.area;
        let beta = bl / l;
        let kappa = shear_coefficient(self.poisson_ratio);
        let shear = 1.0 + self.youngs_modulus / (kappa * self.shear_modulus());
        (eb, eb / (1.0 + beta * beta * r2 * shear).sqrt())
    }

    /// The n-th longitudinal frequency.
    pub fn axial(&self, ends: Ends, n: usize) -> f64 {
        wave(ends, n, self.length) * (self.youngs_modulus / self.density).sqrt()
    }

    /// The n-th torsional frequency with torsion constant `j` and polar
    /// moment `ip`.
    pub fn torsion(&self, ends: Ends, n: usize, j: f64, ip: f64) -> f64 {
        wave(ends, n, self.length) * (self.shear_modulus() * j / (self.density * ip)).sqrt()
    }
}

/// A wave mode's (2n - 1) / (4L) (fixed-free) or n / (2L) (free-free).
fn wave(ends: Ends, n: usize, l: f64) -> f64 {
    let n = n.max(1) as f64;
    match ends {
        Ends::ClampedFree => (2.0 * n - 1.0) / (4.0 * l),
        Ends::FreeFree => n / (2.0 * l),
    }
}

/// Saint-Venant's torsion constant of a b x h rectangle:
/// J = a c^3 / 3 (1 - 192 c / (pi^5 a) sum_{n odd} tanh(n pi a / (2c)) / n^5),
/// a >= c the longer and shorter sides (0.1406 a^4 for a square).
pub fn torsion_constant(b: f64, h: f64) -> f64 {
    let (a, c) = if b >= h { (b, h) } else { (h, b) };
    let sum: f64 = (0..50)
        .map(|k| {
            let n = (2 * k + 1) as f64;
            (n * PI * a / (2.0 * c)).tanh() / n.powi(5)
        })
        .sum();
    a * c.powi(3) / 3.0 * (1.0 - 192.0 * c / (PI.powi(5) * a) * sum)
}

/// The polar moment of the section, b h (b^2 + h^2) / 12.
pub fn polar_moment(b: f64, h: f64) -> f64 {
    b * h * (b * b + h * h) / 12.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_beta_tables_are_roots_of_their_frequency_equations() {
        for n in 1..=7 {
            let x = beta_l(Ends::ClampedFree, n);
            // the residual over cosh x is the root's error, to first order
            assert!((x.cos() * x.cosh() + 1.0).abs() < 1e-7 * x.cosh(), "{n}");
            let x = beta_l(Ends::FreeFree, n);
            assert!((x.cos() * x.cosh() - 1.0).abs() < 1e-7 * x.cosh(), "{n}");
        }
    }

    #[test]
    fn the_square_torsion_constant_is_0_1406_a4() {
        assert!((torsion_constant(1.0, 1.0) - 0.140_577).abs() < 1e-5);
        // a thin strip: b h^3 / 3 (1 - 0.63 h / b)
        let j = torsion_constant(20.0, 1.0);
        assert!((j - 20.0 / 3.0 * (1.0 - 0.630_2 / 20.0)).abs() < 1e-3);
    }

    #[test]
    fn timoshenko_lowers_bending_by_its_slenderness() {
        let bar = Bar {
            length: 10.0,
            youngs_modulus: 1.0,
            poisson_ratio: 0.25,
            density: 1.0,
            area: 1.0,
        };
        let (eb, t) = bar.bending(Ends::ClampedFree, 1, 1.0 / 12.0);
        let want = 1.875_104_068_711_961f64.powi(2) / (2.0 * PI * 100.0) * (1.0f64 / 12.0).sqrt();
        assert!((eb - want).abs() < 1e-15);
        assert!(t < eb && t > 0.99 * eb);
        assert!((bar.axial(Ends::ClampedFree, 1) - 0.025).abs() < 1e-15);
    }
}
