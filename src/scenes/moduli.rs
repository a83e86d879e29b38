//! Scene `moduli`: the theoretical elastic moduli of the network (physics.md 2):
//! Eq. 19/20, the full Born tensor with its isotropic projection and an isotropy
//! measure, and for lattices the closed forms of physics.md 3 side by side. Pure
//! sums over springs: no stiffness matrix, no solve.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::network::Lattice;
use crate::network::Network;
use crate::scenes::common::{extent, rel};
use crate::scenes::validity::{Validity, BULK_NODES_ACROSS};
use crate::theory::born::{self, born_parts, isotropic_projection, isotropy, sum_k_l2, to_rows};
use crate::theory::closed_form;
use crate::theory::isotropic::Isotropic;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModuliResult {
    /// Young's modulus of the network's isotropic Born projection (k0/a0; k0 in
    /// 2D). Equals Eq. 20 for central springs.
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub bulk_modulus: f64,
    pub shear_modulus: f64,
    pub lame_lambda: f64,
    /// Born elastic tensor of the actual network in Voigt form (order in `voigt`).
    pub elastic_tensor: Vec<Vec<f64>>,
    pub voigt: Vec<Cow<'static, str>>,
    /// Anisotropy of the Born tensor.
    pub isotropy: IsotropyReport,
    /// Eq. 19/20 from the central springs alone: (1/V) sum k L^2 and the moduli.
    pub eq20: Eq20,
    /// Closed-form moduli of the infinite lattice at the same k (lattices only).
    pub closed_form: Option<ClosedForm>,
    /// Relative errors: network moduli against the closed form (the surface
    /// deficit of a finite lattice) and against the job's target material.
    pub error: ModuliError,
    /// When the theories of `error` hold, and whether this network meets it.
    pub validity: Vec<Validity>,
    pub units: Cow<'static, str>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IsotropyReport {
    /// ||C - C_iso|| / ||C|| (tensor Frobenius norm): 0 for an isotropic tensor.
    pub relative_deviation: f64,
    /// 2 C44 / (C11 - C12) of the cubic average (2C33/(C11-C12) in 2D): 1 if isotropic.
    pub zener_ratio: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Eq20 {
    /// (1/V) sum_springs k L^2.
    pub sum_k_l2_per_volume: f64,
    pub youngs_modulus: f64,
    pub bulk_modulus: f64,
    pub poisson_ratio: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ClosedForm {
    #[serde(flatten)]
    pub moduli: Isotropic,
    pub elastic_tensor: Vec<Vec<f64>>,
    /// Which formula: "s18: lambda = mu = k/a" ...
    pub formula: Cow<'static, str>,
}

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct ModuliError {
    /// (network - closed form) / closed form, per modulus.
    pub vs_closed_form: Option<RelativeErrors>,
    /// (network - target) / target for the calibrated quantities.
    pub vs_target: Option<RelativeErrors>,
}

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct RelativeErrors {
    pub youngs_modulus: Option<f64>,
    pub poisson_ratio: Option<f64>,
    pub bulk_modulus: Option<f64>,
    pub shear_modulus: Option<f64>,
}

/// Target material, for the error against it.
#[derive(Debug, Clone, Copy, Default)]
pub struct TargetMaterial {
    pub youngs_modulus: Option<f64>,
    pub poisson_ratio: Option<f64>,
}

/// The Born moduli are the material's only where the network deforms
/// affinely (physics.md 2), and the closed form is the infinite lattice's
/// (physics.md 3.3, 3.6).
fn validity(net: &Network) -> Vec<Validity> {
    let mut out = vec![Validity::of_kind(
        &["vs_target.youngs_modulus", "vs_target.poisson_ratio"],
        "Born (Eq. 19/20) moduli are affine: exact for a lattice, which does not relax \
         (physics.md 3.5, 4.5); a disordered network relaxes and is softer (physics.md 2, \
         the homogenize scene measures by how much)",
        "network",
        !matches!(net.lattice, Lattice::Random { .. }),
    )];
    let errors = [
        "vs_closed_form.youngs_modulus",
        "vs_closed_form.poisson_ratio",
        "vs_closed_form.bulk_modulus",
        "vs_closed_form.shear_modulus",
    ];
    match net.lattice {
        Lattice::Random { .. } => {}
        Lattice::Cubic {
            corner: true, a, ..
        } => out.push(Validity::bounded(
            &errors,
            "closed form of the infinite lattice: element superposition (corner) is its bulk \
             at any size (physics.md 3.3)",
            "nodes across the thinnest side",
            nodes_across(net, a),
            None,
            None,
        )),
        Lattice::Cubic { a, .. } | Lattice::Triangular { a } => out.push(Validity::bounded(
            &errors,
            format!(
                "closed form of the infinite lattice: the bulk; a node-centred object's surface \
                 layer lacks springs (physics.md 3.3, 3.6), so it needs {BULK_NODES_ACROSS} or \
                 more nodes across its thinnest side"
            ),
            "nodes across the thinnest side",
            nodes_across(net, a),
            Some(BULK_NODES_ACROSS),
            None,
        )),
    }
    out
}

/// Node layers across the network's thinnest extent: spacing `a` along
/// every axis of a cubic lattice, a triangular lattice's rows a sqrt3/2
/// apart along y.
fn nodes_across(net: &Network, a: f64) -> f64 {
    (0..net.dim)
        .map(|c| {
            let (lo, hi) = extent(net, c);
            let step = match net.lattice {
                Lattice::Triangular { .. } if c == 1 => a * 3f64.sqrt() / 2.0,
                _ => a,
            };
            ((hi - lo) / step).round() + 1.0
        })
        .fold(f64::INFINITY, f64::min)
}

pub fn run(net: &Network, target: &TargetMaterial) -> ModuliResult {
    let dim = net.dim;
    let c = born_parts(net).total();
    let iso = isotropic_projection(dim, &c);
    let (dev, zener) = isotropy(dim, &c);
    let t = sum_k_l2(net) / net.volume;
    let eq20 = if dim == 3 {
        Eq20 {
            sum_k_l2_per_volume: t,
            youngs_modulus: t / 6.0,
            bulk_modulus: t / 9.0,
            poisson_ratio: 0.25,
        }
    } else {
        Eq20 {
            sum_k_l2_per_volume: t,
            youngs_modulus: t / 3.0,
            bulk_modulus: t / 4.0,
            poisson_ratio: 1.0 / 3.0,
        }
    };
    let closed = closed_form::isotropic(net).map(|m| ClosedForm {
        elastic_tensor: to_rows(&born::isotropic_tensor(dim, &m)),
        moduli: m,
        formula: match net.lattice {
            crate::network::Lattice::Cubic { s14: false, .. } => "s18: lambda = mu = k/a",
            crate::network::Lattice::Cubic { s14: true, .. } => {
                "s14: lambda = mu = kappa/(2a), k_C = 3/8 kappa"
            }
            _ if net.angles.is_empty() => "triangular: lambda = mu = sqrt3 k/4",
            _ => "Kirkwood: K2 = sqrt3 k/2, mu = sqrt3 k/4 + 3 sqrt3 beta/(2a^2), beta = angular/4",
        }
        .into(),
    });
    let error = ModuliError {
        vs_closed_form: closed.as_ref().map(|cf| RelativeErrors {
            youngs_modulus: Some(rel(iso.youngs_modulus, cf.moduli.youngs_modulus)),
            poisson_ratio: Some(rel(iso.poisson_ratio, cf.moduli.poisson_ratio)),
            bulk_modulus: Some(rel(iso.bulk_modulus, cf.moduli.bulk_modulus)),
            shear_modulus: Some(rel(iso.shear_modulus, cf.moduli.shear_modulus)),
        }),
        vs_target: if target.youngs_modulus.is_some() || target.poisson_ratio.is_some() {
            Some(RelativeErrors {
                youngs_modulus: target.youngs_modulus.map(|e| rel(iso.youngs_modulus, e)),
                poisson_ratio: target.poisson_ratio.map(|nu| rel(iso.poisson_ratio, nu)),
                ..Default::default()
            })
        } else {
            None
        },
    };
    ModuliResult {
        youngs_modulus: iso.youngs_modulus,
        poisson_ratio: iso.poisson_ratio,
        bulk_modulus: iso.bulk_modulus,
        shear_modulus: iso.shear_modulus,
        lame_lambda: iso.lame_lambda,
        elastic_tensor: to_rows(&c),
        voigt: born::voigt_labels(dim)
            .into_iter()
            .map(Cow::Borrowed)
            .collect(),
        isotropy: IsotropyReport {
            relative_deviation: dev,
            zener_ratio: zener,
        },
        eq20,
        closed_form: closed,
        error,
        validity: validity(net),
        units: if dim == 3 {
            "moduli in k0/a0"
        } else {
            "moduli in k0 (2D, per unit thickness)"
        }
        .into(),
    }
}
