//! The spring constants that give a target material (physics.md 2), the
//! formulas of the calibration (`crate::pipeline::calibrate`):
//! `youngs_modulus` sets the uniform k by Eq. 20 on the actual network (its Born
//! isotropic projection, which is Eq. 20 for central springs and adds the angular
//! springs' share in 2D); `spring_constant` takes k as given. A Poisson ratio other
//! than the Cauchy value is only reachable with 2D angular springs, whose strength
//! is then chosen (`angular: "auto"`) so that the bulk material's nu is the
//! target (the lattice's closed form, which is exact for the infinite lattice).

use crate::error::{Error, Result};
use crate::network::{Lattice, Network};
use crate::theory::born::{born_parts, bulk_shear};
use crate::theory::closed_form::triangular_shear_parts;
use crate::theory::isotropic::Isotropic;

/// What to calibrate to.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Target {
    /// Either E (`youngs_modulus`) or k (`spring_constant`) is given.
    pub youngs_modulus: Option<f64>,
    pub spring_constant: Option<f64>,
    /// Target Poisson ratio; only with `auto_angular` may it differ from Cauchy's.
    pub poisson_ratio: Option<f64>,
    /// Choose the angular constant to hit `poisson_ratio`.
    pub auto_angular: bool,
}

/// Network moduli as linear functions of the central and angular constants:
/// K = K_c + K_a, mu = mu_c + mu_a at the current constants.
struct Parts {
    kc: f64,
    muc: f64,
    ka: f64,
    mua: f64,
}

fn parts(net: &Network) -> Parts {
    let b = born_parts(net);
    let (kc, muc) = bulk_shear(net.dim, &b.central);
    let (ka, mua) = bulk_shear(net.dim, &b.angular);
    Parts { kc, muc, ka, mua }
}

/// The bulk material's parts: the closed form of the infinite triangular
/// lattice (3.5; its response is affine, so this is exact), else the network's
/// own Born tensor. The angular constant that gives a Poisson ratio is a
/// property of the material, so "auto" chooses it on the bulk.
fn bulk_parts(net: &Network) -> Parts {
    match net.lattice {
        Lattice::Triangular { a } => {
            let (muc, mua) = triangular_shear_parts(net.spring_constant, a, net.angular_constant);
            // K2 = lambda + mu = 2 muc: angles change no dilation
            Parts {
                kc: 2.0 * muc,
                muc,
                ka: 0.0,
                mua,
            }
        }
        _ => parts(net),
    }
}

/// Scale the network's constants in place to the target.
pub fn set_constants(net: &mut Network, t: &Target) -> Result<()> {
    let dim = net.dim;
    let cauchy = Isotropic::cauchy_poisson_ratio(dim);
    if net.springs.is_empty() {
        return Err(Error::failed("calibrate", "the network has no spring"));
    }
    if t.auto_angular {
        let nu = t.poisson_ratio.ok_or_else(|| {
            Error::invalid(
                "network.angular",
                "\"auto\" chooses the angular constant from material.poisson_ratio, which is missing",
            )
        })?;
        // first the ratio beta/k that gives nu: mu/K = r
        let r = if dim == 3 {
            3.0 * (1.0 - 2.0 * nu) / (2.0 * (1.0 + nu))
        } else {
            (1.0 - nu) / (1.0 + nu)
        };
        let p = bulk_parts(net);
        let denom = p.mua - r * p.ka;
        let factor = (r * p.kc - p.muc) / denom;
        if !(factor.is_finite() && factor >= 0.0) {
            let own = Isotropic::from_bulk_shear(dim, p.kc, p.muc).poisson_ratio;
            return Err(Error::invalid(
                "material.poisson_ratio",
                format!(
                    "angular springs can only lower the Poisson ratio of this network below its central-spring value {own:.6}; {nu} cannot be reached"
                ),
            ));
        }
        net.scale_angular(factor);
    } else if let Some(nu) = t.poisson_ratio {
        if net.angles.is_empty() && (nu - cauchy).abs() > 1e-9 {
            return Err(cauchy_error(dim, nu));
        }
    }
    match (t.youngs_modulus, t.spring_constant) {
        (Some(e), None) => {
            let p = parts(net);
            if t.auto_angular || net.angles.is_empty() {
                // beta/k fixed: E is linear in the common scale
                let m = Isotropic::from_bulk_shear(dim, p.kc + p.ka, p.muc + p.mua);
                net.scale_constants(e / m.youngs_modulus);
            } else {
                // beta fixed, solve E(s k) = e for the spring scale s:
                // 2D: 4 K mu = E (K + mu) with K = s kc + ka, mu = s muc + mua
                let (c1, c2) = if dim == 3 { (9.0, 3.0) } else { (4.0, 1.0) };
                // c1 K mu = E (c2 K + mu)
                let qa = c1 * p.kc * p.muc;
                let qb = c1 * (p.kc * p.mua + p.ka * p.muc) - e * (c2 * p.kc + p.muc);
                let qc = c1 * p.ka * p.mua - e * (c2 * p.ka + p.mua);
                let disc = qb * qb - 4.0 * qa * qc;
                let s = (-qb + disc.max(0.0).sqrt()) / (2.0 * qa);
                if !(s.is_finite() && s > 0.0) {
                    return Err(Error::invalid(
                        "material.youngs_modulus",
                        format!("no positive spring constant gives E = {e} with the given angular constant"),
                    ));
                }
                scale_springs(net, s);
            }
        }
        (None, Some(k)) => {
            let ratio = k / net.spring_constant;
            if t.auto_angular {
                net.scale_constants(ratio);
            } else {
                scale_springs(net, ratio);
            }
        }
        _ => {
            return Err(Error::invalid(
                "material",
                "give exactly one of youngs_modulus and spring_constant",
            ))
        }
    }
    Ok(())
}

fn scale_springs(net: &mut Network, s: f64) {
    net.springs.k.iter_mut().for_each(|k| *k *= s);
    net.spring_constant *= s;
}

pub fn cauchy_error(dim: usize, nu: f64) -> Error {
    let (cauchy, how) = if dim == 3 {
        (
            "1/4",
            "no 3D network of central springs can have another value",
        )
    } else {
        (
            "1/3",
            "only angular springs can change it: set network.angular to \"auto\" (Kirkwood model)",
        )
    };
    Error::invalid(
        "material.poisson_ratio",
        format!(
            "a network of central springs obeys the Cauchy relation lambda = mu, so an isotropic one has Poisson ratio {cauchy} whatever its spring constants; {nu} was asked, and {how}"
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::geometry::Shape;
    use crate::network::random::{self, Count, RandomParams};
    use crate::network::triangular::{self, TriangularParams};
    use crate::network::{cubic, Network};
    use crate::theory::born::{isotropic_projection, sum_k_l2};

    fn e_of(net: &Network) -> Isotropic {
        isotropic_projection(net.dim, &born_parts(net).total())
    }

    fn by_e(e: f64) -> Target {
        Target {
            youngs_modulus: Some(e),
            spring_constant: None,
            poisson_ratio: None,
            auto_angular: false,
        }
    }

    #[test]
    fn youngs_modulus_is_hit_by_eq20_to_1e12() {
        let bar = Shape::Box {
            size: [4.0, 1.0, 1.0],
        };
        for (s14, corner) in [(false, false), (true, false), (false, true)] {
            let mut net = cubic::build(
                &bar,
                &cubic::CubicParams {
                    spacing: 0.25,
                    s14,
                    corner,
                    density: 1.0,
                },
                &Control::silent(),
            )
            .unwrap();
            set_constants(&mut net, &by_e(250.0)).unwrap();
            let eq20 = sum_k_l2(&net) / (6.0 * net.volume);
            assert!((eq20 / 250.0 - 1.0).abs() < 1e-12, "{eq20}");
        }
        let mut net = random::build(
            &Shape::Box { size: [5.0; 3] },
            &RandomParams {
                min_distance: 0.8,
                max_distance: 1.5,
                count: Count::Density(1.29),
                seed: 1,
                mass_density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        set_constants(&mut net, &by_e(100.0)).unwrap();
        let eq20 = sum_k_l2(&net) / (6.0 * net.volume);
        assert!((eq20 / 100.0 - 1.0).abs() < 1e-12);
        // the closed form of calibration: k = 6 V E / sum L^2
        let l2: f64 = net.springs.rest.iter().map(|l| l * l).sum();
        assert!((net.spring_constant / (6.0 * net.volume * 100.0 / l2) - 1.0).abs() < 1e-12);
    }

    fn disk(angular: f64) -> Network {
        triangular::build(
            &Shape::Disk { radius: 6.0 },
            &TriangularParams {
                spacing: 1.0,
                angular,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap()
    }

    #[test]
    fn kirkwood_calibration_hits_e_and_nu() {
        // fixed beta: E is met, nu follows
        let mut net = disk(0.2);
        set_constants(&mut net, &by_e(10.0)).unwrap();
        assert!((e_of(&net).youngs_modulus / 10.0 - 1.0).abs() < 1e-12);
        assert!((net.angular_constant - 0.2).abs() < 1e-15);
        // auto: E met by the network's Eq. 20, nu by the bulk (the closed
        // form, which the disk's Born tensor approaches as its surface shrinks)
        let t = Target {
            youngs_modulus: Some(10.0),
            spring_constant: None,
            poisson_ratio: Some(0.2),
            auto_angular: true,
        };
        let mut net = disk(1.0);
        set_constants(&mut net, &t).unwrap();
        let m = e_of(&net);
        assert!((m.youngs_modulus / 10.0 - 1.0).abs() < 1e-12);
        let bulk = crate::theory::closed_form::isotropic(&net).unwrap();
        assert!(
            (bulk.poisson_ratio - 0.2).abs() < 1e-14,
            "{}",
            bulk.poisson_ratio
        );
        assert!((m.poisson_ratio - 0.2).abs() < 0.02, "{}", m.poisson_ratio);
        let mut big = triangular::build(
            &Shape::Disk { radius: 40.0 },
            &TriangularParams {
                spacing: 1.0,
                angular: 1.0,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        set_constants(&mut big, &t).unwrap();
        let far = e_of(&big).poisson_ratio - 0.2;
        assert!(far.abs() < (m.poisson_ratio - 0.2).abs() / 4.0, "{far}");
    }

    #[test]
    fn cauchy_relation_refuses_other_poisson_ratios() {
        let mut net = disk(0.0);
        let t = Target {
            poisson_ratio: Some(0.3),
            ..by_e(1.0)
        };
        let e = set_constants(&mut net, &t).unwrap_err();
        assert_eq!(e.field(), Some("material.poisson_ratio"));
        assert!(e.message().contains("Cauchy"));
    }
}
