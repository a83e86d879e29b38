//! The affine (Born) elastic tensor of a network (physics.md 2):
//! C_ijkl = (1/V) sum_springs k L^2 n_i n_j n_k n_l, plus for angular springs
//! (1/V) sum_angles beta S_ij S_kl with S = sym(t_b n_b^T) - sym(t_a n_a^T) (t the
//! bond direction turned by +90 degrees: the change of the angle under strain eps
//! is S : eps). Stored in Voigt form: 3D order xx, yy, zz, yz, xz, xy (6 x 6), 2D
//! order xx, yy, xy (3 x 3), no factors of 2 (C_IJ = C_ijkl).

use nalgebra::DMatrix;

use crate::geometry::sub;
use crate::network::Network;
use crate::theory::isotropic::Isotropic;

pub const VOIGT_3D: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
pub const VOIGT_2D: [(usize, usize); 3] = [(0, 0), (1, 1), (0, 1)];

pub fn voigt_pairs(dim: usize) -> &'static [(usize, usize)] {
    if dim == 3 {
        &VOIGT_3D
    } else {
        &VOIGT_2D
    }
}

/// Voigt labels, for results.
pub fn voigt_labels(dim: usize) -> Vec<&'static str> {
    if dim == 3 {
        vec!["xx", "yy", "zz", "yz", "xz", "xy"]
    } else {
        vec!["xx", "yy", "xy"]
    }
}

/// The central-spring and angular-spring parts of the Born tensor, separately
/// (calibration scales them independently).
#[derive(Debug, Clone)]
pub struct BornParts {
    pub dim: usize,
    pub central: DMatrix<f64>,
    pub angular: DMatrix<f64>,
}

impl BornParts {
    pub fn total(&self) -> DMatrix<f64> {
        &self.central + &self.angular
    }
}

/// Sum of k L^2 over the springs (the numerator of Eq. 19/20).
pub fn sum_k_l2(net: &Network) -> f64 {
    net.springs
        .k
        .iter()
        .zip(&net.springs.rest)
        .map(|(k, l)| k * l * l)
        .sum()
}

pub fn born_parts(net: &Network) -> BornParts {
    let dim = net.dim;
    let pairs = voigt_pairs(dim);
    let m = pairs.len();
    let mut central = DMatrix::<f64>::zeros(m, m);
    let acc = central_sums(net, pairs);
    let mut t = 0;
    for p in 0..m {
        for q in p..m {
            central[(p, q)] = acc[t] / net.volume;
            central[(q, p)] = central[(p, q)];
            t += 1;
        }
    }
    let mut angular = DMatrix::<f64>::zeros(m, m);
    if !net.angles.is_empty() {
        let mut acc = vec![0.0f64; m * m];
        let mut sv = vec![0.0f64; m];
        for t in 0..net.angles.len() {
            let c = net.pos[net.angles.center[t] as usize];
            let dir = |v: u32| {
                let r = sub(&net.pos[v as usize], &c);
                let l = (r[0] * r[0] + r[1] * r[1]).sqrt();
                [r[0] / l, r[1] / l]
            };
            let na = dir(net.angles.a[t]);
            let nb = dir(net.angles.b[t]);
            let (ta, tb) = ([-na[1], na[0]], [-nb[1], nb[0]]);
            // S = sym(tb nb^T) - sym(ta na^T); Voigt 2D entries xx, yy, xy
            for (p, &(i, j)) in VOIGT_2D.iter().enumerate() {
                sv[p] =
                    0.5 * (tb[i] * nb[j] + tb[j] * nb[i]) - 0.5 * (ta[i] * na[j] + ta[j] * na[i]);
            }
            let beta = net.angles.beta[t];
            for p in 0..m {
                for q in 0..m {
                    acc[p * m + q] += beta * sv[p] * sv[q];
                }
            }
        }
        for p in 0..m {
            for q in 0..m {
                angular[(p, q)] = acc[p * m + q] / net.volume;
            }
        }
    }
    BornParts {
        dim,
        central,
        angular,
    }
}

/// The sums over the springs of k L^2 (n n)_p (n n)_q, for p <= q in Voigt
/// order (the upper triangle by rows). Summed in parallel over fixed chunks of
/// springs, the chunks' sums added in order: the same bits whatever the number
/// of threads.
fn central_sums(net: &Network, pairs: &[(usize, usize)]) -> Vec<f64> {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 15;
    let m = pairs.len();
    let tri = m * (m + 1) / 2;
    let sp = &net.springs;
    let chunk = |c: usize| -> [f64; 21] {
        let mut acc = [0.0f64; 21];
        let mut nn = [0.0f64; 6];
        for s in c * CHUNK..((c + 1) * CHUNK).min(sp.len()) {
            let r = sub(&net.pos[sp.j[s] as usize], &net.pos[sp.i[s] as usize]);
            let len2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            if len2 == 0.0 {
                continue;
            }
            let w = sp.k[s] * sp.rest[s] * sp.rest[s];
            for (p, &(i, j)) in pairs.iter().enumerate() {
                nn[p] = r[i] * r[j] / len2;
            }
            let mut t = 0;
            for p in 0..m {
                let wp = w * nn[p];
                for q in p..m {
                    acc[t] += wp * nn[q];
                    t += 1;
                }
            }
        }
        acc
    };
    let parts: Vec<[f64; 21]> = (0..sp.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(chunk)
        .collect();
    let mut acc = vec![0.0; tri];
    for part in parts {
        for (a, b) in acc.iter_mut().zip(part) {
            *a += b;
        }
    }
    acc
}

/// Bulk and shear modulus of the isotropic tensor nearest to C (Frobenius norm):
/// K = C_iijj / d^2, mu = (C_ijij - C_iijj / d) / (d^2 + d - 2).
pub fn bulk_shear(dim: usize, c: &DMatrix<f64>) -> (f64, f64) {
    let d = dim;
    let mut iijj = 0.0;
    for i in 0..d {
        for j in 0..d {
            iijj += c[(i, j)];
        }
    }
    let mut ijij = 0.0;
    for i in 0..c.nrows() {
        ijij += if i < d { c[(i, i)] } else { 2.0 * c[(i, i)] };
    }
    let df = d as f64;
    let k = iijj / (df * df);
    let mu = (ijij - iijj / df) / (df * df + df - 2.0);
    (k, mu)
}

pub fn isotropic_projection(dim: usize, c: &DMatrix<f64>) -> Isotropic {
    let (k, mu) = bulk_shear(dim, c);
    Isotropic::from_bulk_shear(dim, k, mu)
}

/// Voigt matrix of an isotropic tensor.
pub fn isotropic_tensor(dim: usize, m: &Isotropic) -> DMatrix<f64> {
    let n = voigt_pairs(dim).len();
    let mut c = DMatrix::<f64>::zeros(n, n);
    for i in 0..dim {
        for j in 0..dim {
            c[(i, j)] = m.lame_lambda;
        }
        c[(i, i)] += 2.0 * m.shear_modulus;
    }
    for s in dim..n {
        c[(s, s)] = m.shear_modulus;
    }
    c
}

/// Frobenius norm of the 4th-order tensor behind a Voigt matrix (shear indices
/// stand for two tensor index pairs each).
pub fn tensor_norm(dim: usize, c: &DMatrix<f64>) -> f64 {
    let w = |i: usize| if i < dim { 1.0 } else { 2.0 };
    let mut s = 0.0;
    for i in 0..c.nrows() {
        for j in 0..c.ncols() {
            s += w(i) * w(j) * c[(i, j)] * c[(i, j)];
        }
    }
    s.sqrt()
}

/// Relative distance of C from its isotropic projection (0 for an isotropic
/// tensor), and the Zener ratio 2 C44 / (C11 - C12) of its cubic average (1 when
/// isotropic).
pub fn isotropy(dim: usize, c: &DMatrix<f64>) -> (f64, f64) {
    let iso = isotropic_tensor(dim, &isotropic_projection(dim, c));
    let dev = tensor_norm(dim, &(c - &iso)) / tensor_norm(dim, c).max(f64::MIN_POSITIVE);
    let d = dim;
    let n = c.nrows();
    let c11 = (0..d).map(|i| c[(i, i)]).sum::<f64>() / d as f64;
    let mut c12 = 0.0;
    let mut cnt = 0.0;
    for i in 0..d {
        for j in i + 1..d {
            c12 += c[(i, j)];
            cnt += 1.0;
        }
    }
    c12 /= cnt;
    let c44 = (d..n).map(|i| c[(i, i)]).sum::<f64>() / (n - d) as f64;
    (dev, 2.0 * c44 / (c11 - c12))
}

pub fn to_rows(c: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..c.nrows())
        .map(|i| (0..c.ncols()).map(|j| c[(i, j)]).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::geometry::Shape;
    use crate::network::cubic::{self, CubicParams};
    use crate::network::triangular::{self, TriangularParams};
    use crate::network::Network;
    use crate::theory::closed_form::kirkwood_poisson_ratio;

    /// Born tensor of the infinite lattice from the star of one bulk node: its
    /// springs at half weight (each is shared by two nodes) and its angles, over the
    /// volume per node.
    fn bulk_tensor(net: &Network, v: u32, volume_per_node: f64) -> DMatrix<f64> {
        let mut star = net.clone();
        let keep: Vec<bool> = (0..net.springs.len())
            .map(|s| net.springs.i[s] == v || net.springs.j[s] == v)
            .collect();
        star.springs.retain(&keep);
        star.springs.k.iter_mut().for_each(|k| *k *= 0.5);
        let mut angles = crate::network::Angles::default();
        for t in 0..net.angles.len() {
            if net.angles.center[t] == v {
                angles.center.push(v);
                angles.a.push(net.angles.a[t]);
                angles.b.push(net.angles.b[t]);
                angles.beta.push(net.angles.beta[t]);
                angles.rest.push(net.angles.rest[t]);
            }
        }
        star.angles = angles;
        star.volume = volume_per_node;
        born_parts(&star).total()
    }

    fn nearest(net: &Network, p: [f64; 3]) -> u32 {
        (0..net.nodes())
            .min_by(|&a, &b| {
                let da = crate::geometry::norm(&crate::geometry::sub(&net.pos[a], &p));
                let db = crate::geometry::norm(&crate::geometry::sub(&net.pos[b], &p));
                da.total_cmp(&db)
            })
            .unwrap() as u32
    }

    fn cube_lattice(a: f64, s14: bool, k: f64) -> Network {
        let mut net = cubic::build(
            &Shape::Box { size: [4.0 * a; 3] },
            &CubicParams {
                spacing: a,
                s14,
                corner: false,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        net.scale_constants(k);
        net
    }

    #[test]
    fn s18_bulk_tensor_is_the_closed_form() {
        let (a, k) = (0.5, 2.0);
        let net = cube_lattice(a, false, k);
        let v = nearest(&net, [1.25, 1.25, 1.25]);
        let c = bulk_tensor(&net, v, a * a * a);
        for i in 0..3 {
            assert!((c[(i, i)] - 3.0 * k / a).abs() < 1e-12, "C11 {}", c[(i, i)]);
            assert!((c[(i + 3, i + 3)] - k / a).abs() < 1e-12, "C44");
            for j in 0..3 {
                if i != j {
                    assert!((c[(i, j)] - k / a).abs() < 1e-12, "C12");
                }
            }
        }
        let iso = isotropic_projection(3, &c);
        assert!((iso.youngs_modulus - 2.5 * k / a).abs() < 1e-12);
        assert!((iso.poisson_ratio - 0.25).abs() < 1e-14);
        assert!((iso.bulk_modulus - 5.0 * k / (3.0 * a)).abs() < 1e-12);
        let (dev, zener) = isotropy(3, &c);
        assert!(dev < 1e-14 && (zener - 1.0).abs() < 1e-14);
    }

    #[test]
    fn s14_bulk_tensor_gives_e_of_1_25_kappa_over_a() {
        let (a, kappa) = (0.25, 3.0);
        let net = cube_lattice(a, true, kappa);
        let v = nearest(&net, [0.625, 0.625, 0.625]);
        let c = bulk_tensor(&net, v, a * a * a);
        assert!((c[(0, 0)] - 1.5 * kappa / a).abs() < 1e-12);
        assert!((c[(0, 1)] - 0.5 * kappa / a).abs() < 1e-12);
        assert!((c[(3, 3)] - 0.5 * kappa / a).abs() < 1e-12);
        let iso = isotropic_projection(3, &c);
        assert!((iso.youngs_modulus - 1.25 * kappa / a).abs() < 1e-12);
        assert!((iso.poisson_ratio - 0.25).abs() < 1e-14);
        assert!(isotropy(3, &c).0 < 1e-14);
    }

    fn triangle_lattice(a: f64, k: f64, angular: f64) -> (Network, u32) {
        let mut net = triangular::build(
            &Shape::Disk { radius: 4.0 * a },
            &TriangularParams {
                spacing: a,
                angular,
                density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        net.springs.k.iter_mut().for_each(|x| *x *= k);
        net.spring_constant = k;
        let v = nearest(&net, [0.0; 3]);
        (net, v)
    }

    #[test]
    fn triangular_lattice_has_nu_one_third_and_e_2k_over_sqrt3() {
        let (a, k) = (0.7, 1.9);
        let (net, v) = triangle_lattice(a, k, 0.0);
        let c = bulk_tensor(&net, v, 3f64.sqrt() / 2.0 * a * a);
        let iso = isotropic_projection(2, &c);
        assert!((iso.poisson_ratio - 1.0 / 3.0).abs() < 1e-13);
        assert!((iso.youngs_modulus - 2.0 * k / 3f64.sqrt()).abs() < 1e-12);
        assert!((iso.bulk_modulus - 3f64.sqrt() * k / 2.0).abs() < 1e-12);
        assert!(isotropy(2, &c).0 < 1e-13);
    }

    #[test]
    fn kirkwood_angular_springs_give_the_documented_nu() {
        let (a, k) = (0.7, 1.9);
        for angular in [0.05, 0.3, 1.0] {
            let (net, v) = triangle_lattice(a, k, angular);
            let c = bulk_tensor(&net, v, 3f64.sqrt() / 2.0 * a * a);
            let iso = isotropic_projection(2, &c);
            let nu = kirkwood_poisson_ratio(k, a, angular);
            assert!(
                (iso.poisson_ratio - nu).abs() < 1e-13,
                "{} vs {nu}",
                iso.poisson_ratio
            );
            // K2 is unchanged by angles, mu gains 3 sqrt3 beta / (2 a^2), beta = angular/4
            assert!((iso.bulk_modulus - 3f64.sqrt() * k / 2.0).abs() < 1e-12);
            let mu = 3f64.sqrt() * k / 4.0 + 3.0 * 3f64.sqrt() * (angular / 4.0) / (2.0 * a * a);
            assert!((iso.shear_modulus - mu).abs() < 1e-12);
            assert!(isotropy(2, &c).0 < 1e-13);
            // and the closed-form module agrees
            let mut with_k = net.clone();
            with_k.angular_constant = angular;
            let cf = crate::theory::closed_form::isotropic(&with_k).unwrap();
            assert!((cf.poisson_ratio - nu).abs() < 1e-14);
        }
    }

    #[test]
    fn eq20_is_the_born_isotropic_projection() {
        let net = cube_lattice(0.5, false, 1.3);
        let c = born_parts(&net).total();
        let iso = isotropic_projection(3, &c);
        let t = sum_k_l2(&net) / net.volume;
        assert!((iso.youngs_modulus - t / 6.0).abs() < 1e-12 * t);
        assert!((iso.bulk_modulus - t / 9.0).abs() < 1e-12 * t);
        assert!((iso.poisson_ratio - 0.25).abs() < 1e-13);
        let (net, _) = triangle_lattice(1.0, 1.0, 0.0);
        let c = born_parts(&net).total();
        let iso = isotropic_projection(2, &c);
        let t = sum_k_l2(&net) / net.volume;
        assert!((iso.youngs_modulus - t / 3.0).abs() < 1e-12 * t);
        assert!((iso.bulk_modulus - t / 4.0).abs() < 1e-12 * t);
    }
}
