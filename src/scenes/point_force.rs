//! Scene `point_force` (physics.md 4.2): Kelvin's problem. A force on the node
//! nearest the centre of a sphere, the outer shell (nodes within one connection
//! range of the surface) fixed or given the Kelvin displacement. Strain and
//! stress are sampled at evenly spaced points on the [1,1,1] ray: strain from a
//! least-squares fit of the displacement gradient to the nodes within radius h,
//! stress by Hardy's method (the spring tensions times the fraction of each spring
//! inside the averaging sphere, over its volume). Both are compared with Kelvin's
//! exact field; the result gives the mean absolute deviation per component over a
//! window of sample indices.

use serde::{Deserialize, Serialize};

use crate::artifacts::Fields;
use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::{norm, Shape, Vec3};
use crate::network::cells::CellList;
use crate::network::Network;
use crate::scenes::common::{connection_range, Material, SystemCache};
use crate::scenes::validity::{
    kelvin_image_strain, Validity, IMAGE_SHARE, POINT_CLEARANCE, SHELL_CLEARANCE,
};
use crate::solve::assemble::linear_tension;
use crate::solve::bc::{BoundaryConditions, Region};
use crate::solve::{SolveReport, SolverOptions};
use crate::theory::born::VOIGT_3D;

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Outer {
    #[default]
    Fixed,
    Kelvin,
}

/// The scene's parameters, resolved at admission (`scenes[i]` of a job).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointForceParams {
    /// Force on the central node (k0 a0).
    pub force: [f64; 3],
    pub outer: Outer,
    /// Sample points on the ray.
    pub samples: usize,
    /// Sample indices [first, last] compared with Kelvin, first <= last <
    /// samples.
    pub window: [usize; 2],
    /// Averaging radius h (a0); None: 2 x the characteristic length.
    pub radius: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sample {
    /// Distance from the centre (a0).
    pub r: f64,
    /// Voigt xx yy zz yz xz xy (tensor components, no factor 2).
    pub strain: [f64; 6],
    pub stress: [f64; 6],
    pub kelvin_strain: [f64; 6],
    pub kelvin_stress: [f64; 6],
    /// Kelvin's field through the same estimators (its displacements at the
    /// same nodes fitted the same way, the tensions it gives the same springs
    /// averaged the same way): what the measurement would read if the network
    /// followed Kelvin exactly, the smoothing of the h-sphere included.
    pub kelvin_strain_smoothed: [f64; 6],
    pub kelvin_stress_smoothed: [f64; 6],
    /// Nodes in the averaging sphere.
    pub nodes: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Deviation {
    /// Mean |measured - Kelvin| per Voigt component over the window.
    pub strain: [f64; 6],
    pub stress: [f64; 6],
    /// The same, summed over components and divided by the summed mean |Kelvin|.
    pub strain_relative: f64,
    pub stress_relative: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointForceResult {
    pub samples: Vec<Sample>,
    pub window: [usize; 2],
    /// Against Kelvin's point values (the h-sphere's smoothing of Kelvin's
    /// 1/r^2 field counts as error).
    pub deviation: Deviation,
    /// Against Kelvin through the same estimators (the smoothing corrected:
    /// what an exact network would read).
    pub deviation_smoothed: Deviation,
    /// When Kelvin's solution holds for the window, and whether it does here.
    pub validity: Vec<Validity>,
    pub outer: Outer,
    pub radius: f64,
    pub loaded_node: u32,
    pub shell_nodes: usize,
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub solver: SolveReport,
}

/// Kelvin displacement at x for force f.
pub fn kelvin_u(x: &Vec3, f: &Vec3, e: f64, nu: f64) -> Vec3 {
    let r = norm(x);
    let n = [x[0] / r, x[1] / r, x[2] / r];
    let fn_: f64 = (0..3).map(|k| f[k] * n[k]).sum();
    let c = (1.0 + nu) / (8.0 * std::f64::consts::PI * e * (1.0 - nu) * r);
    [0, 1, 2].map(|i| c * ((3.0 - 4.0 * nu) * f[i] + fn_ * n[i]))
}

/// Kelvin strain and stress tensors at x.
pub fn kelvin_fields(x: &Vec3, f: &Vec3, e: f64, nu: f64) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
    let r = norm(x);
    let n = [x[0] / r, x[1] / r, x[2] / r];
    let fn_: f64 = (0..3).map(|k| f[k] * n[k]).sum();
    let pi = std::f64::consts::PI;
    let ce = -(1.0 + nu) / (8.0 * pi * e * (1.0 - nu) * r * r);
    let cs = -1.0 / (8.0 * pi * (1.0 - nu) * r * r);
    let mut eps = [[0.0; 3]; 3];
    let mut sig = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let d = if i == j { 1.0 } else { 0.0 };
            let sym = f[i] * n[j] + f[j] * n[i];
            eps[i][j] = ce * ((1.0 - 2.0 * nu) * sym - fn_ * d + 3.0 * fn_ * n[i] * n[j]);
            sig[i][j] = cs * ((1.0 - 2.0 * nu) * (sym - fn_ * d) + 3.0 * fn_ * n[i] * n[j]);
        }
    }
    (eps, sig)
}

fn voigt(t: &[[f64; 3]; 3]) -> [f64; 6] {
    let mut v = [0.0; 6];
    for (k, &(i, j)) in VOIGT_3D.iter().enumerate() {
        v[k] = t[i][j];
    }
    v
}

/// Length fraction of the segment a-b inside the sphere (c, h).
fn fraction_inside(a: &Vec3, b: &Vec3, c: &Vec3, h: f64) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let m = [a[0] - c[0], a[1] - c[1], a[2] - c[2]];
    let qa: f64 = d.iter().map(|x| x * x).sum();
    let qb: f64 = 2.0 * (0..3).map(|k| d[k] * m[k]).sum::<f64>();
    let qc: f64 = m.iter().map(|x| x * x).sum::<f64>() - h * h;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc <= 0.0 {
        return 0.0;
    }
    let s = disc.sqrt();
    let (t0, t1) = ((-qb - s) / (2.0 * qa), (-qb + s) / (2.0 * qa));
    (t1.min(1.0) - t0.max(0.0)).max(0.0)
}

/// The measured fields over the window against a reference (Kelvin's, point
/// by point or through the estimators).
fn deviation_of(
    win: &[Sample],
    reference: impl Fn(&Sample) -> (&[f64; 6], &[f64; 6]),
) -> Deviation {
    let nw = win.len() as f64;
    let mut dev = Deviation {
        strain: [0.0; 6],
        stress: [0.0; 6],
        strain_relative: 0.0,
        stress_relative: 0.0,
    };
    let (mut se, mut ss, mut ke, mut ks) = (0.0, 0.0, 0.0, 0.0);
    for c in 0..6 {
        let mean = |f: &dyn Fn(&Sample) -> f64| win.iter().map(f).sum::<f64>() / nw;
        dev.strain[c] = mean(&|s| (s.strain[c] - reference(s).0[c]).abs());
        dev.stress[c] = mean(&|s| (s.stress[c] - reference(s).1[c]).abs());
        se += dev.strain[c];
        ss += dev.stress[c];
        ke += mean(&|s| reference(s).0[c].abs());
        ks += mean(&|s| reference(s).1[c].abs());
    }
    // the window's samples hold 4 nodes or more (checked), and Kelvin's
    // field is nowhere zero there unless the force is
    dev.strain_relative = if ke > 0.0 { se / ke } else { 0.0 };
    dev.stress_relative = if ks > 0.0 { ss / ks } else { 0.0 };
    dev
}

/// Kelvin's conditions over the window: its nearest sample `near` averaging
/// radii from the load, its farthest `inside` radii clear of the held shell,
/// and the share `image` the held shell's image field makes of Kelvin's.
fn kelvin_validity(near: f64, inside: f64, image: f64) -> Vec<Validity> {
    let errors = [
        "deviation.strain_relative",
        "deviation.stress_relative",
        "deviation_smoothed.strain_relative",
        "deviation_smoothed.stress_relative",
    ];
    vec![
        Validity::bounded(
            &errors,
            format!(
                "Kelvin's field away from the point: no averaging sphere of the window holds the \
                 loaded node, the nearest sample {POINT_CLEARANCE} averaging radius h or more from it"
            ),
            "nearest sample's distance from the load / h",
            near,
            Some(POINT_CLEARANCE),
            None,
        ),
        Validity::bounded(
            &errors,
            format!(
                "Kelvin's field inside the solid: the farthest sample {SHELL_CLEARANCE} \
                 averaging radius h or more inside the held shell, so that no averaging sphere \
                 reaches it"
            ),
            "farthest sample's distance inside the held shell / h",
            inside,
            Some(SHELL_CLEARANCE),
            None,
        ),
        Validity::bounded(
            &errors,
            format!(
                "Kelvin's infinite solid: a shell held fixed adds the sphere's image field, \
                 which may make at most {IMAGE_SHARE} of the window's strain and stress (a \
                 Kelvin shell adds none)"
            ),
            "image field / Kelvin over the window",
            image,
            None,
            Some(IMAGE_SHARE),
        ),
    ]
}

/// The share of the window's Kelvin strain and stress (the larger) that the
/// image field of a sphere of radius `big_r` held fixed adds, summed over
/// the window and the Voigt components as [`deviation_of`] sums.
fn image_share(win: &[Sample], dir: f64, f: &Vec3, e: f64, nu: f64, big_r: f64) -> f64 {
    let (mu, lambda) = (
        e / (2.0 * (1.0 + nu)),
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
    );
    let (mut we, mut ws, mut ke, mut ks) = (0.0, 0.0, 0.0, 0.0);
    for s in win {
        let w = kelvin_image_strain(&[s.r * dir; 3], f, e, nu, big_r);
        let tr = w[0][0] + w[1][1] + w[2][2];
        let sig: [[f64; 3]; 3] = std::array::from_fn(|i| {
            std::array::from_fn(|j| 2.0 * mu * w[i][j] + if i == j { lambda * tr } else { 0.0 })
        });
        we += voigt(&w).iter().map(|v| v.abs()).sum::<f64>();
        ws += voigt(&sig).iter().map(|v| v.abs()).sum::<f64>();
        ke += s.kelvin_strain.iter().map(|v| v.abs()).sum::<f64>();
        ks += s.kelvin_stress.iter().map(|v| v.abs()).sum::<f64>();
    }
    (we / ke).max(ws / ks)
}

/// Strain (least-squares displacement gradient over the nodes within h of
/// p) and Hardy stress (the springs' force dyads, weighted by the length
/// fraction inside the sphere, over its volume) of a displacement field `u`
/// with spring tensions `tension`.
#[allow(clippy::too_many_arguments)]
fn estimate(
    net: &Network,
    near: &[u32],
    p: &Vec3,
    h: f64,
    vol_h: f64,
    off: &[u32],
    adj: &[(u32, u32)],
    u: &[f64],
    tension: &[f64],
) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
    // least-squares displacement gradient: u = u0 + G (x - p)
    let mut ata = nalgebra::Matrix4::<f64>::zeros();
    let mut atb = nalgebra::Matrix4x3::<f64>::zeros();
    for &v in near {
        let x = net.pos[v as usize];
        let row = nalgebra::Vector4::new(1.0, x[0] - p[0], x[1] - p[1], x[2] - p[2]);
        ata += row * row.transpose();
        for c in 0..3 {
            for q in 0..4 {
                atb[(q, c)] += row[q] * u[3 * v as usize + c];
            }
        }
    }
    let mut strain = [[0.0; 3]; 3];
    if near.len() >= 4 {
        if let Some(inv) = ata.try_inverse() {
            let sol = inv * atb; // rows 1..4: d u_c / d x_q
            for i in 0..3 {
                for j in 0..3 {
                    strain[i][j] = 0.5 * (sol[(j + 1, i)] + sol[(i + 1, j)]);
                }
            }
        }
    }
    // Hardy stress from the springs touching the averaging sphere
    let mut stress = [[0.0; 3]; 3];
    let mut seen = std::collections::HashSet::new();
    for &v in near {
        for &(_, s) in &adj[off[v as usize] as usize..off[v as usize + 1] as usize] {
            if !seen.insert(s) {
                continue;
            }
            let (i, j) = (
                net.springs.i[s as usize] as usize,
                net.springs.j[s as usize] as usize,
            );
            let frac = fraction_inside(&net.pos[i], &net.pos[j], p, h);
            if frac == 0.0 {
                continue;
            }
            let rv: Vec<f64> = (0..3).map(|c| net.pos[j][c] - net.pos[i][c]).collect();
            let len = (rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]).sqrt();
            for a in 0..3 {
                for b in 0..3 {
                    stress[a][b] += tension[s as usize] * rv[a] * rv[b] / len * frac / vol_h;
                }
            }
        }
    }
    (strain, stress)
}

pub fn run(
    net: &Network,
    shape: &Shape,
    spec: &PointForceParams,
    material: &Material,
    opts: &SolverOptions,
    cache: &mut SystemCache,
    ctl: &Control,
) -> Result<(PointForceResult, Fields)> {
    let Shape::Sphere { radius: big_r } = *shape else {
        return Err(Error::invalid("shape.kind", "point_force needs a sphere"));
    };
    let (e, nu) = (material.youngs_modulus, material.poisson_ratio);
    let range = connection_range(net);
    let l = (net.volume / net.nodes() as f64).cbrt();
    let h = spec.radius.unwrap_or(2.0 * l);
    let centre = Region::Nearest([0.0; 3]).select(net)[0];
    let c0 = net.pos[centre as usize];
    let mut bc = BoundaryConditions::new(net);
    let shell = Region::Shell {
        center: [0.0; 3],
        inner: big_r - range,
    }
    .select(net);
    for &v in &shell {
        let x = net.pos[v as usize];
        let rel = [x[0] - c0[0], x[1] - c0[1], x[2] - c0[2]];
        let u = match spec.outer {
            Outer::Fixed => [0.0; 3],
            Outer::Kelvin => kelvin_u(&rel, &spec.force, e, nu),
        };
        for c in 0..3 {
            bc.prescribe(v, c, u[c]);
        }
    }
    bc.add_force(centre, &spec.force);
    let (u, report, _) = cache.solve(net, &bc, opts, ctl)?;
    // spring tensions (linear)
    let tension: Vec<f64> = (0..net.springs.len())
        .map(|s| linear_tension(net, &u, s).0)
        .collect();
    // Kelvin's field put through the same estimators: its displacement at
    // every node (zero at the loaded node, where it is singular) and the
    // spring tensions it would give
    let u_kelvin: Vec<f64> = net
        .pos
        .iter()
        .flat_map(|x| {
            let rel = [x[0] - c0[0], x[1] - c0[1], x[2] - c0[2]];
            if norm(&rel) < 1e-12 * big_r {
                [0.0; 3]
            } else {
                kelvin_u(&rel, &spec.force, e, nu)
            }
        })
        .collect();
    let tension_kelvin: Vec<f64> = (0..net.springs.len())
        .map(|s| linear_tension(net, &u_kelvin, s).0)
        .collect();
    let (off, adj) = net.adjacency();
    let cells = CellList::new(&net.pos, h.max(range));
    let dir = 1.0 / 3f64.sqrt();
    let vol_h = 4.0 / 3.0 * std::f64::consts::PI * h * h * h;
    let mut samples = Vec::with_capacity(spec.samples);
    for k in 0..spec.samples {
        let r = big_r * (k as f64 + 0.5) / spec.samples as f64;
        let p = [c0[0] + r * dir, c0[1] + r * dir, c0[2] + r * dir];
        let near = cells.within(&net.pos, &p, h);
        let (strain, stress) = estimate(net, &near, &p, h, vol_h, &off, &adj, &u, &tension);
        let (smoothed_strain, smoothed_stress) = estimate(
            net,
            &near,
            &p,
            h,
            vol_h,
            &off,
            &adj,
            &u_kelvin,
            &tension_kelvin,
        );
        let rel = [p[0] - c0[0], p[1] - c0[1], p[2] - c0[2]];
        let (ke, ks) = kelvin_fields(&rel, &spec.force, e, nu);
        samples.push(Sample {
            r,
            strain: voigt(&strain),
            stress: voigt(&stress),
            kelvin_strain: voigt(&ke),
            kelvin_stress: voigt(&ks),
            kelvin_strain_smoothed: voigt(&smoothed_strain),
            kelvin_stress_smoothed: voigt(&smoothed_stress),
            nodes: near.len(),
        });
    }
    let win = &samples[spec.window[0]..=spec.window[1]];
    if let Some(s) = win.iter().find(|s| s.nodes < 4) {
        return Err(Error::invalid(
            "radius",
            format!(
                "the averaging sphere of radius {h:.4} holds {} node(s) at r = {:.4}, too few for a strain: use a larger radius (default 2 l)",
                s.nodes, s.r
            ),
        ));
    }
    let deviation = deviation_of(win, |s| (&s.kelvin_strain, &s.kelvin_stress));
    let last = win[win.len() - 1].r;
    let far = norm(&[0, 1, 2].map(|c| c0[c] + last * dir));
    let validity = kelvin_validity(
        win[0].r / h,
        (big_r - range - far) / h,
        match spec.outer {
            Outer::Fixed => image_share(win, dir, &spec.force, e, nu, big_r),
            Outer::Kelvin => 0.0,
        },
    );
    let deviation_smoothed = deviation_of(win, |s| {
        (&s.kelvin_strain_smoothed, &s.kelvin_stress_smoothed)
    });
    let fields = Fields {
        displacement: u,
        fixed: bc.fixed,
        profile: Some((
            vec![
                "r",
                "strain_xy",
                "kelvin_strain_xy",
                "stress_xy",
                "kelvin_stress_xy",
            ],
            samples
                .iter()
                .map(|s| {
                    vec![
                        s.r,
                        s.strain[5],
                        s.kelvin_strain[5],
                        s.stress[5],
                        s.kelvin_stress[5],
                    ]
                })
                .collect(),
        )),
        ..Default::default()
    };
    Ok((
        PointForceResult {
            window: spec.window,
            deviation,
            deviation_smoothed,
            validity,
            outer: spec.outer,
            radius: h,
            loaded_node: centre,
            shell_nodes: shell.len(),
            youngs_modulus: e,
            poisson_ratio: nu,
            samples,
            solver: report,
        },
        fields,
    ))
}
