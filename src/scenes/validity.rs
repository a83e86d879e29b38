//! When a scene's theory holds. Every comparison a scene makes with theory
//! carries the condition that theory needs and whether this job meets it
//! ([`Validity`]), so that an error against a theory used outside its range
//! reads as such and not as a failure of the network. Each threshold is
//! stated once here, with its source.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

/// A theory's condition of validity, evaluated on one job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Validity {
    /// The comparisons it governs: keys of the scene's `error` (nested keys
    /// dotted, `vs_target.youngs_modulus`; the point force's `deviation.*`).
    pub errors: Vec<Cow<'static, str>>,
    /// The theory and what it needs, in words.
    pub condition: Cow<'static, str>,
    /// The quantity the condition bounds (`radius / height`), or for a
    /// condition on the job's kind what it asks of (`network`).
    pub measure: Cow<'static, str>,
    /// This job's value of the measure (None for a condition of kind).
    pub value: Option<f64>,
    /// The bounds the value must meet: value >= `at_least`, value <=
    /// `at_most` (both None: the theory holds at any value).
    pub at_least: Option<f64>,
    pub at_most: Option<f64>,
    /// Whether this job meets the condition.
    pub applies: bool,
}

impl Validity {
    /// A condition on a measured value: it applies when the value is within
    /// the bounds given.
    pub fn bounded(
        errors: &[&'static str],
        condition: impl Into<Cow<'static, str>>,
        measure: &'static str,
        value: f64,
        at_least: Option<f64>,
        at_most: Option<f64>,
    ) -> Validity {
        let applies = value.is_finite()
            && at_least.is_none_or(|lo| value >= lo)
            && at_most.is_none_or(|hi| value <= hi);
        Validity {
            errors: errors.iter().map(|&e| Cow::Borrowed(e)).collect(),
            condition: condition.into(),
            measure: measure.into(),
            value: Some(value),
            at_least,
            at_most,
            applies,
        }
    }

    /// A condition on the job's kind (a lattice, not a random network).
    pub fn of_kind(
        errors: &[&'static str],
        condition: &'static str,
        measure: &'static str,
        applies: bool,
    ) -> Validity {
        Validity {
            errors: errors.iter().map(|&e| Cow::Borrowed(e)).collect(),
            condition: condition.into(),
            measure: measure.into(),
            value: None,
            at_least: None,
            at_most: None,
            applies,
        }
    }
}

/// `moduli`: a node-centred lattice's Born moduli reach the infinite
/// lattice's closed form with this many nodes across its thinnest side.
/// Source: measured on node-centred s18 cubes, whose Born E is short of the
/// closed form by the springs their surface lacks: -14.4%, -8.8%, -7.4% and
/// -4.9% at 12, 20, 24 and 36 nodes across (about 1 - (1 - 0.6/n)^3; s14
/// -6.0% at 36). A thinner object has the deficit of fewer faces.
pub const BULK_NODES_ACROSS: f64 = 36.0;

/// `uniaxial` with clamped grips: the fitted central half must lie this many
/// section widths from each grip. Source: St-Venant's principle (a clamp's
/// self-equilibrated end disturbance decays over about a width), measured on
/// corner s18 bars of section 2 x 2 (a = 0.25, exact with free grips),
/// clamped: nu is off by 1.1%, 0.8%, 0.3% and 0.08% at gaps of 0.49, 0.74,
/// 0.99 and 1.24 widths, E within 0.12% throughout. Free grips impose the
/// uniform uniaxial state, which meets them exactly.
pub const CLAMP_WIDTHS: f64 = 1.0;

/// `cantilever`, Euler-Bernoulli: slenderness L/h. Source: the shear term
/// of Timoshenko (docs/physics.md 4.3) adds 3 E I / (kappa G A L^2) =
/// 0.75 (h/L)^2 of the tip at nu = 1/4 (4.7% at L/h = 4, 0.75% at 10).
pub const SLENDER_EULER_BERNOULLI: f64 = 10.0;

/// `cantilever`, Timoshenko: slenderness L/h. Source: St-Venant's principle,
/// the clamp and the load's introduction each disturb about one section
/// height, leaving a beam-like span at L/h = 3; docs/validation.md has the
/// corrected lattice within 2.1% of Timoshenko at L/h = 3.9.
pub const SLENDER_TIMOSHENKO: f64 = 3.0;

/// `cantilever` with `nonlinear`: the linear beam theories hold up to this
/// tip deflection over the length. Source: the elastica of an end-loaded
/// cantilever (shooting on EI theta'' = -F cos theta) has its tip 1.0% short
/// of the linear F L^3 / (3 E I) at a deflection of 0.1 L, 3.8% at 0.2 L.
pub const SMALL_DEFLECTION: f64 = 0.1;

/// `point_force`: the window's nearest sample must be this many averaging
/// radii h from the loaded node, so that no averaging sphere holds it.
/// Source: the strain fit and Hardy's stress (docs/physics.md 4.2) average
/// over the h-sphere; Kelvin's field is singular at the load, and the
/// network's response at the loaded node is its discrete core.
pub const POINT_CLEARANCE: f64 = 1.0;

/// `point_force`: the window's farthest sample must be this many averaging
/// radii h inside the held shell. Source: as [`POINT_CLEARANCE`], an
/// averaging sphere reaching into the held shell measures the boundary
/// condition, not the solid.
pub const SHELL_CLEARANCE: f64 = 1.0;

/// `point_force` with a `fixed` shell: the largest share of the window's
/// Kelvin strain (or stress) that the held sphere's image field may make.
/// Source: the fixed sphere's exact solution is Kelvin's plus a regular
/// field ([`kelvin_image_strain`]); 1% is a fifth of the best deviation
/// measured (0.045-0.052, bulk-calibrated s18 with the Kelvin shell,
/// docs/validation.md).
pub const IMAGE_SHARE: f64 = 0.01;

/// `drying`: the film theory needs the top face's half-width (a cylinder's
/// radius) to be this many block heights. Source: the rim relaxes over about
/// the height; docs/validation.md (intact cubic cylinders, depth 1.5): the
/// central strain is -32% off the film at radius / height 2, -16% at 2.5,
/// -2.6% at 5 and -0.3% at 7.5 (at equal radius / depth, 13.3, -16% and
/// -2.6%: the height governs, not the decay depth).
pub const FILM_RADIUS_HEIGHTS: f64 = 6.0;

/// `homogenize` of a random network: the periodic cell's side in connection
/// ranges. Source: docs/validation.md's cells of about 1200 nodes (5 to 9
/// max_distance for set A) reproduce the bulk trends; docs/physics.md 2: cells
/// of 3000 nodes (about 9 max_distance) scatter 0.4% across seeds. A
/// lattice's periodic cell is exact at any number of cells.
pub const CELL_RANGES: f64 = 5.0;

/// The strain of the image field that a sphere of radius `big_r` held fixed
/// adds to Kelvin's at `x` (from the force's point), for the force `f` and
/// the material (E, nu). Kelvin's displacement on the sphere is (c/R)((3 - 4
/// nu) F + (F.n) n), c = (1 + nu) / (8 pi E (1 - nu)); the regular Navier
/// solution w = A F + B (F.x) x + C r^2 F with B = -c/R^3, C = -B (3 - 2
/// nu)/(4 - 6 nu) and A = -c (3 - 4 nu)/R - C R^2 cancels it there, and its
/// strain is (B/2 + C)(F_i x_j + F_j x_i) + B (F.x) delta_ij.
pub fn kelvin_image_strain(
    x: &[f64; 3],
    f: &[f64; 3],
    e: f64,
    nu: f64,
    big_r: f64,
) -> [[f64; 3]; 3] {
    let (b, c) = image_coefficients(e, nu, big_r);
    let fx: f64 = (0..3).map(|k| f[k] * x[k]).sum();
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            (0.5 * b + c) * (f[i] * x[j] + f[j] * x[i]) + if i == j { b * fx } else { 0.0 }
        })
    })
}

/// B and C of [`kelvin_image_strain`].
fn image_coefficients(e: f64, nu: f64, big_r: f64) -> (f64, f64) {
    let c = (1.0 + nu) / (8.0 * std::f64::consts::PI * e * (1.0 - nu));
    let b = -c / big_r.powi(3);
    (b, -b * (3.0 - 2.0 * nu) / (4.0 - 6.0 * nu))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::point_force::{kelvin_fields, kelvin_u};

    #[test]
    fn bounds_decide_whether_a_condition_applies() {
        let v = Validity::bounded(&["a"], "c", "m", 4.0, Some(FILM_RADIUS_HEIGHTS), None);
        assert!(!v.applies);
        assert!(Validity::bounded(&["a"], "c", "m", 6.0, Some(6.0), None).applies);
        assert!(Validity::bounded(&["a"], "c", "m", 0.1, None, Some(0.1)).applies);
        assert!(!Validity::bounded(&["a"], "c", "m", 0.2, None, Some(0.1)).applies);
        assert!(!Validity::bounded(&["a"], "c", "m", f64::NAN, None, None).applies);
        assert!(Validity::bounded(&["a"], "c", "m", -3.0, None, None).applies);
        // read back as written
        let text = serde_json::to_string(&v).unwrap();
        assert_eq!(serde_json::from_str::<Validity>(&text).unwrap(), v);
    }

    /// The image field's displacement, w = A F + B (F.x) x + C r^2 F.
    fn image_u(x: &[f64; 3], f: &[f64; 3], e: f64, nu: f64, big_r: f64) -> [f64; 3] {
        let (b, c) = image_coefficients(e, nu, big_r);
        let k = (1.0 + nu) / (8.0 * std::f64::consts::PI * e * (1.0 - nu));
        let a = -k * (3.0 - 4.0 * nu) / big_r - c * big_r * big_r;
        let fx: f64 = (0..3).map(|i| f[i] * x[i]).sum();
        let r2: f64 = x.iter().map(|v| v * v).sum();
        std::array::from_fn(|i| a * f[i] + b * fx * x[i] + c * r2 * f[i])
    }

    #[test]
    fn the_image_field_holds_the_sphere_and_is_in_equilibrium() {
        let (e, nu, big_r) = (100.0, 0.3, 5.0);
        let f = [0.3, 10.0, -2.0];
        // Kelvin's plus the image's displacement vanish on the sphere
        for n in [[1.0, 0.0, 0.0], [0.6, 0.0, 0.8], [0.48, 0.6, 0.64]] {
            let x = n.map(|v| v * big_r);
            let (k, w) = (kelvin_u(&x, &f, e, nu), image_u(&x, &f, e, nu, big_r));
            for c in 0..3 {
                assert!((k[c] + w[c]).abs() < 1e-14, "{k:?} {w:?}");
            }
        }
        // its strain is the symmetric gradient of its displacement, and the
        // stress it gives has no divergence (central differences of a
        // field quadratic in x: exact to round-off)
        let (mu, lambda) = (
            e / (2.0 * (1.0 + nu)),
            e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        );
        let stress = |x: &[f64; 3]| -> [[f64; 3]; 3] {
            let s = kelvin_image_strain(x, &f, e, nu, big_r);
            let tr = s[0][0] + s[1][1] + s[2][2];
            std::array::from_fn(|i| {
                std::array::from_fn(|j| 2.0 * mu * s[i][j] + if i == j { lambda * tr } else { 0.0 })
            })
        };
        let x = [1.0, -0.7, 2.2];
        let h = 1e-3;
        let shifted = |x: &[f64; 3], j: usize, d: f64| {
            let mut y = *x;
            y[j] += d;
            y
        };
        let s = kelvin_image_strain(&x, &f, e, nu, big_r);
        let scale = s.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
        for i in 0..3 {
            for j in 0..3 {
                let grad = |a: usize, b: usize| {
                    (image_u(&shifted(&x, b, h), &f, e, nu, big_r)[a]
                        - image_u(&shifted(&x, b, -h), &f, e, nu, big_r)[a])
                        / (2.0 * h)
                };
                let sym = 0.5 * (grad(i, j) + grad(j, i));
                assert!((sym - s[i][j]).abs() < 1e-9 * scale, "{sym} {}", s[i][j]);
            }
            let div: f64 = (0..3)
                .map(|j| {
                    (stress(&shifted(&x, j, h))[i][j] - stress(&shifted(&x, j, -h))[i][j])
                        / (2.0 * h)
                })
                .sum();
            assert!(div.abs() < 1e-9 * scale * e, "div {div}");
        }
        // and it is small against Kelvin's near the force, large near the shell
        let share = |r: f64| {
            let x = [r / 3f64.sqrt(); 3];
            let w = kelvin_image_strain(&x, &f, e, nu, big_r);
            let k = kelvin_fields(&x, &f, e, nu).0;
            let norm = |t: &[[f64; 3]; 3]| t.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
            norm(&w) / norm(&k)
        };
        assert!(
            share(0.5) < 1e-2 && share(4.5) > 0.1,
            "{} {}",
            share(0.5),
            share(4.5)
        );
    }
}
