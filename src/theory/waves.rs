//! Elastic wave speeds and the lattice's dispersion (physics.md 4.8):
//! the bar speed sqrt(E / rho) of a wave long against the section, the
//! bulk P and S speeds sqrt((lambda + 2 mu) / rho) and sqrt(mu / rho) (2D:
//! the in-plane moduli, lambda = E nu / (1 - nu^2)), the chain's
//! omega = 2 sqrt(k/m) |sin(q a / 2)|, whose phase speed falls short of the
//! long-wave speed by sin(pi / N) / (pi / N) at N nodes per wavelength, and
//! the frequency shift of the time integrators on a mode of omega:
//! verlet (2/dt) asin(omega dt / 2), newmark (2/dt) atan(omega dt / 2).

/// The three speeds of an isotropic material of E, nu and density rho in
/// `dim` dimensions: (bar, P, S).
pub fn speeds(dim: usize, e: f64, nu: f64, rho: f64) -> (f64, f64, f64) {
    let mu = e / (2.0 * (1.0 + nu));
    let lambda = if dim == 3 {
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    } else {
        e * nu / (1.0 - nu * nu)
    };
    (
        (e / rho).sqrt(),
        ((lambda + 2.0 * mu) / rho).sqrt(),
        (mu / rho).sqrt(),
    )
}

/// The chain's phase speed over its long-wave speed at `nodes` nodes per
/// wavelength: sin(pi / N) / (pi / N).
pub fn chain_phase_ratio(nodes: f64) -> f64 {
    let x = std::f64::consts::PI / nodes;
    if x == 0.0 {
        1.0
    } else {
        x.sin() / x
    }
}

/// The angular frequency a mode of `omega` rings at under velocity Verlet
/// with step `dt` (None past its limit, omega dt > 2).
pub fn verlet_frequency(omega: f64, dt: f64) -> Option<f64> {
    let x = omega * dt / 2.0;
    (x <= 1.0).then(|| 2.0 / dt * x.asin())
}

/// The same under Newmark's average acceleration (any dt).
pub fn newmark_frequency(omega: f64, dt: f64) -> f64 {
    2.0 / dt * (omega * dt / 2.0).atan()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_obey_their_relations() {
        // nu = 0.25: lambda = mu, c_P = sqrt(3) c_S
        let (bar, p, s) = speeds(3, 2.5, 0.25, 1.0);
        assert!((p / s - 3f64.sqrt()).abs() < 1e-12);
        assert!((bar - 2.5f64.sqrt()).abs() < 1e-12);
        assert!(p > bar && bar > s);
        // 2D: c_P^2 = E / (1 - nu^2) / rho
        let (_, p2, _) = speeds(2, 1.0, 1.0 / 3.0, 1.0);
        assert!((p2 * p2 - 1.0 / (1.0 - 1.0 / 9.0)).abs() < 1e-12);
    }

    #[test]
    fn the_chains_phase_speed_falls_short_as_the_wavelength_shortens() {
        assert!((chain_phase_ratio(2.0) - 2.0 / std::f64::consts::PI).abs() < 1e-12);
        let r = chain_phase_ratio(20.0);
        assert!((1.0 - r - (std::f64::consts::PI / 20.0).powi(2) / 6.0).abs() < 1e-5);
    }

    #[test]
    fn verlet_raises_and_newmark_lowers_a_frequency() {
        let (w, dt) = (1.0, 0.5);
        assert!(verlet_frequency(w, dt).unwrap() > w);
        assert!(newmark_frequency(w, dt) < w);
        assert!(verlet_frequency(5.0, 0.5).is_none());
    }
}
