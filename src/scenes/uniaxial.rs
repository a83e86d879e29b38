//! Scene `uniaxial` (physics.md 4.1): a block compressed along an axis by a static
//! displacement imposed on the nodes within `grip_depth` of each end, lateral
//! motion of those nodes free (rigid modes removed by the minimal constraints) or
//! clamped. Measured: the reaction force as the momentum flow through the mid
//! plane, the axial strain from a fit of u(x) over the central half, the
//! transverse strains from fits over the central 80% of the width, E = sigma /
//! eps, nu = -eps_t / eps; compared with the Eq. 20 estimate of the network and,
//! for lattices, the closed form.

use serde::{Deserialize, Serialize};

use crate::artifacts::Fields;
use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::Network;
use crate::scenes::common::{
    connection_range, fit_line, plane_force, rel, section, Axis, Material, SystemCache,
};
use crate::scenes::validity::{Validity, CLAMP_WIDTHS};
use crate::solve::bc::BoundaryConditions;
use crate::solve::{SolveReport, SolverOptions};
use crate::theory::born::{born_parts, isotropic_projection};
use crate::theory::closed_form;

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Ends {
    /// Grip nodes move freely in the transverse directions.
    #[default]
    Free,
    /// Grip nodes are held in the transverse directions.
    Clamped,
}

/// The scene's parameters, resolved at admission (`scenes[i]` of a job).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UniaxialParams {
    pub axis: Axis,
    /// Imposed engineering strain.
    pub strain: f64,
    pub ends: Ends,
    /// Depth of each grip from the object's end (a0); None: 1.5 x the
    /// network's connection range.
    pub grip_depth: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Moduli2 {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct UniaxialErrors {
    /// (measured - material) / material: against the continuum the network
    /// stands for (`material`).
    pub youngs_modulus_vs_material: f64,
    pub poisson_ratio_vs_material: f64,
    /// (measured - Eq. 20 estimate) / estimate.
    pub youngs_modulus_vs_estimate: f64,
    pub poisson_ratio_vs_estimate: f64,
    /// (measured - closed form) / closed form, lattices only.
    pub youngs_modulus_vs_closed_form: Option<f64>,
    pub poisson_ratio_vs_closed_form: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct UniaxialResult {
    /// The loading axis (`x`, `y` or `z`).
    pub axis: String,
    /// E = stress / axial_strain (k0/a0).
    pub youngs_modulus: f64,
    /// Mean of the transverse Poisson ratios (one in 2D).
    pub poisson_ratio: f64,
    /// -eps_t / eps for each transverse axis (two in 3D, one in 2D), in axis
    /// order after the loading axis.
    pub poisson_ratios: Vec<f64>,
    /// Reaction force / cross-section area (3D: k0/a0, a modulus times a
    /// strain; 2D: reaction force / width, k0).
    pub stress: f64,
    /// Axial strain fitted over the central half.
    pub axial_strain: f64,
    /// Strain imposed through the grips.
    pub imposed_strain: f64,
    /// Momentum flow through the mid plane: sum of the axial force components
    /// of the springs (and angular springs) crossing it (k0 a0; negative in
    /// compression).
    pub reaction_force: f64,
    /// Cross-section area (3D) or width (2D, per unit thickness).
    pub area: f64,
    /// The material the network stands for (the target when calibrated for
    /// its bulk, else its Eq. 20 moduli), which `error` compares with first.
    pub material: Material,
    /// The network's Eq. 20 (Born isotropic) moduli.
    pub estimate: Moduli2,
    pub closed_form: Option<Moduli2>,
    pub error: UniaxialErrors,
    /// When the theory of `error` holds, and whether this bar meets it.
    pub validity: Vec<Validity>,
    pub grip_nodes: usize,
    pub measured_nodes: usize,
    pub solver: SolveReport,
}

/// Clamped grips disturb the uniform state over about a section width
/// (St-Venant); free grips meet it exactly. `gap` is the distance from a
/// grip to the fitted central half, in section widths.
fn st_venant(ends: Ends, gap: f64) -> Validity {
    let errors = [
        "youngs_modulus_vs_material",
        "poisson_ratio_vs_material",
        "youngs_modulus_vs_estimate",
        "poisson_ratio_vs_estimate",
        "youngs_modulus_vs_closed_form",
        "poisson_ratio_vs_closed_form",
    ];
    match ends {
        Ends::Free => Validity::bounded(
            &errors,
            "uniform uniaxial stress: free grips impose it exactly, so it holds at any length",
            "gap from the grips to the fitted half / section width",
            gap,
            None,
            None,
        ),
        Ends::Clamped => Validity::bounded(
            &errors,
            format!(
                "uniform uniaxial stress away from the grips (St-Venant): clamped grips hold the \
                 lateral contraction, a disturbance that decays over about a section width, so \
                 the fitted central half must lie {CLAMP_WIDTHS} width or more from each grip"
            ),
            "gap from the grips to the fitted half / section width",
            gap,
            Some(CLAMP_WIDTHS),
            None,
        ),
    }
}

/// Grips of depth `grip` at both ends of a length `len` must leave a free
/// central region (of at least a fifth of the length).
pub fn check_grip(grip: f64, len: f64) -> Result<()> {
    if 2.0 * grip >= 0.8 * len {
        return Err(Error::invalid(
            "grip_depth",
            format!("grips of depth {grip:.3} leave no free central region in a length of {len:.3}; use a longer block"),
        ));
    }
    Ok(())
}

pub fn run(
    net: &Network,
    shape: &Shape,
    spec: &UniaxialParams,
    material: &Material,
    opts: &SolverOptions,
    cache: &mut SystemCache,
    ctl: &Control,
) -> Result<(UniaxialResult, Fields)> {
    let a = spec.axis.index();
    let d = net.dim;
    let trans: Vec<usize> = (1..d).map(|k| (a + k) % d).collect();
    let (blo, bhi) = shape.bounds();
    let (lo, hi) = (blo[a], bhi[a]);
    let len = hi - lo;
    let mid = 0.5 * (lo + hi);
    // a given depth was checked at admission; the default one depends on the
    // network's longest spring
    let grip = match spec.grip_depth {
        Some(grip) => grip,
        None => {
            let grip = 1.5 * connection_range(net);
            check_grip(grip, len)?;
            grip
        }
    };
    let (area, _) = section(shape, a, trans[0])?;
    // the section's widest transverse extent
    let width = trans.iter().map(|&t| bhi[t] - blo[t]).fold(0.0, f64::max);
    let mut bc = BoundaryConditions::new(net);
    let mut grips = 0;
    for v in 0..net.nodes() {
        let x = net.pos[v][a];
        if x <= lo + grip || x >= hi - grip {
            bc.prescribe(v as u32, a, spec.strain * (x - mid));
            if spec.ends == Ends::Clamped {
                for &t in &trans {
                    bc.prescribe(v as u32, t, 0.0);
                }
            }
            grips += 1;
        }
    }
    bc.remove_rigid_modes(net);
    let (u, report, _) = cache.solve(net, &bc, opts, ctl)?;
    let force = plane_force(net, &u, a, mid);
    let stress = force / area;
    // fits over the central half, transverse within 80% of the width
    let (c0, c1) = (mid - 0.25 * len, mid + 0.25 * len);
    let central: Vec<usize> = (0..net.nodes())
        .filter(|&v| {
            let x = net.pos[v][a];
            x >= c0.max(lo + grip) && x <= c1.min(hi - grip)
        })
        .collect();
    let xs: Vec<f64> = central.iter().map(|&v| net.pos[v][a]).collect();
    let us: Vec<f64> = central.iter().map(|&v| u[d * v + a]).collect();
    let (eps, _) = fit_line(&xs, &us)
        .ok_or_else(|| Error::failed("measure", "too few nodes in the central region"))?;
    let mut nus = vec![0.0; trans.len()];
    for (k, &t) in trans.iter().enumerate() {
        let (tlo, thi) = (blo[t], bhi[t]);
        let (w0, w1) = (tlo + 0.1 * (thi - tlo), thi - 0.1 * (thi - tlo));
        let fit = |inner: bool| {
            let sel = central
                .iter()
                .filter(|&&v| !inner || (net.pos[v][t] >= w0 && net.pos[v][t] <= w1));
            let ys: Vec<f64> = sel.clone().map(|&v| net.pos[v][t]).collect();
            let vs: Vec<f64> = sel.map(|&v| u[d * v + t]).collect();
            fit_line(&ys, &vs)
        };
        // a coarse mesh (two cells across) has one position inside the
        // band: the fit then takes the whole width, surface layers included
        let (et, _) = fit(true)
            .or_else(|| fit(false))
            .ok_or_else(|| Error::failed("measure", "too few nodes across the central region"))?;
        nus[k] = -et / eps;
    }
    let youngs = stress / eps;
    let nu = nus.iter().sum::<f64>() / nus.len() as f64;
    let iso = isotropic_projection(net.dim, &born_parts(net).total());
    let cf = closed_form::isotropic(net);
    let fields = Fields {
        displacement: u,
        fixed: bc.fixed,
        ..Default::default()
    };
    Ok((
        UniaxialResult {
            axis: spec.axis.name().into(),
            youngs_modulus: youngs,
            poisson_ratio: nu,
            poisson_ratios: nus,
            stress,
            axial_strain: eps,
            imposed_strain: spec.strain,
            reaction_force: force,
            area,
            material: material.clone(),
            estimate: Moduli2 {
                youngs_modulus: iso.youngs_modulus,
                poisson_ratio: iso.poisson_ratio,
            },
            closed_form: cf.map(|m| Moduli2 {
                youngs_modulus: m.youngs_modulus,
                poisson_ratio: m.poisson_ratio,
            }),
            error: UniaxialErrors {
                youngs_modulus_vs_material: rel(youngs, material.youngs_modulus),
                poisson_ratio_vs_material: rel(nu, material.poisson_ratio),
                youngs_modulus_vs_estimate: rel(youngs, iso.youngs_modulus),
                poisson_ratio_vs_estimate: rel(nu, iso.poisson_ratio),
                youngs_modulus_vs_closed_form: cf.map(|m| rel(youngs, m.youngs_modulus)),
                poisson_ratio_vs_closed_form: cf.map(|m| rel(nu, m.poisson_ratio)),
            },
            validity: vec![st_venant(spec.ends, (0.25 * len - grip) / width)],
            grip_nodes: grips,
            measured_nodes: central.len(),
            solver: report,
        },
        fields,
    ))
}
