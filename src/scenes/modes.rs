//! Scene `modes` (physics.md 4.7): the lowest `count` free vibrations of the
//! network, K u = omega^2 M u with M the lumped node masses and the
//! supports' dofs removed (`solve::eigen`). Supports use the `load` scene's
//! regions (`supports: []` a free body); by default the first layer of nodes
//! at x-min is clamped, as the cantilever's. The rigid-body modes the
//! supports leave free (6 for a free body, 3 in 2D) are solved as well and
//! reported apart, in `rigid_modes`, not among the `count` elastic ones.
//!
//! Each mode is named by its shape, not its order: the mass-weighted share
//! of its kinetic energy in each slice's mean axial and transverse motion
//! and rotation about the bar's axis (`axial`, `bending_y`, `bending_z`,
//! `torsion`; `other` when none holds half). Degenerate pairs (a square
//! section's y and z bending) are rotated within their eigenspace to the
//! pure y and z shapes first. A box along x (a rectangle in 2D) clamped at
//! x-min or free is then compared with beam and bar theory
//! (`theory::bar_modes`): the n-th mode of each kind with the n-th
//! frequency of its theory.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::artifacts::Fields;
use crate::control::Control;
use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::{Lattice, Network};
use crate::scenes::common::{end_layer, extent, rel, section, Axis, Material};
use crate::scenes::load::{supports, Region, Side, Support, SupportKind};
use crate::scenes::validity::{Validity, SLENDER_EULER_BERNOULLI, SLENDER_TIMOSHENKO};
use crate::solve::bc::BoundaryConditions;
use crate::solve::eigen::{self, EigenMethod, EigenReport, Problem};
use crate::solve::{Method, SolverOptions};
use crate::theory::bar_modes::{self, Bar, Ends};

/// The scene's parameters, resolved at admission (`scenes[i]` of a job).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModesParams {
    /// The scene's path (`scenes[2]`), for the refusals made at run time.
    pub at: String,
    /// Elastic modes asked for.
    pub count: usize,
    /// The supports; None: the default clamp of the x-min end; empty: a free
    /// body.
    pub supports: Option<Vec<Support>>,
}

/// Modes asked of one scene at most (the schema's bound).
pub const MAX_COUNT: usize = 200;

/// Relative gap of eigenvalues below which modes are one degenerate set.
const DEGENERATE: f64 = 1e-6;

/// The share of a mode's kinetic energy (mass-weighted |u|^2) in each
/// kind of motion of the bar's slices along x.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Shares {
    /// Each slice's mean x displacement.
    pub axial: f64,
    /// Each slice's mean y displacement.
    pub bending_y: f64,
    /// Each slice's mean z displacement (3D).
    pub bending_z: f64,
    /// Each slice's rotation about its centroid's x axis (3D).
    pub torsion: f64,
}

/// One elastic mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Frequency f = omega / (2 pi) (1 / t0, t0 = a0 sqrt(m0 / k0 a0)).
    pub frequency: f64,
    pub angular_frequency: f64,
    /// `bending_y`, `bending_z`, `axial`, `torsion` or `other`.
    #[serde(rename = "type")]
    pub kind: Cow<'static, str>,
    /// Its order among the modes of its type (1: the first y-bending).
    pub order: usize,
    pub shares: Shares,
    /// The theory's frequency (bending: Timoshenko), None where no theory
    /// applies (see `theory`).
    pub theory: Option<f64>,
    /// (frequency - theory) / theory.
    pub error: Option<f64>,
    /// Bending: the Euler-Bernoulli frequency and the error against it.
    pub euler_bernoulli: Option<f64>,
    pub error_vs_euler_bernoulli: Option<f64>,
    /// ||K u - omega^2 M u|| / ||K u||.
    pub residual: f64,
}

/// A rigid-body mode (omega ~ 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidMode {
    pub angular_frequency_squared: f64,
    /// ||K u - omega^2 M u|| / (omega_1^2 ||M u||), omega_1 the first
    /// elastic mode's.
    pub residual: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModesResult {
    pub modes: Vec<Mode>,
    /// The rigid-body modes the supports leave free, apart from `modes`.
    pub rigid_modes: Vec<RigidMode>,
    /// Their names (`translation along x`, ...), in the basis they span
    /// (the solver's rigid vectors are any orthonormal basis of it).
    pub rigid_motions: Vec<Cow<'static, str>>,
    /// `clamped_free` (the default clamp, or a support fixing a plane at
    /// x-min), `free_free` (no support) or `other`.
    pub ends: Cow<'static, str>,
    /// Held nodes and dofs.
    pub held_nodes: usize,
    pub held_dofs: usize,
    /// The theory's bar: free length (clamped: from the middle of the
    /// clamped layer to the free end of the box; free: the box's length),
    /// section sides along y and z (a0; 2D: z None).
    pub length: Option<f64>,
    pub section: Option<[f64; 2]>,
    /// E, nu, G, rho of the theories: the material the network stands for
    /// (as every scene's theory, `material.theory` of the result) and the
    /// job's density.
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub shear_modulus: f64,
    pub density: f64,
    /// Cowper's shear coefficient of the Timoshenko correction.
    pub shear_coefficient: f64,
    /// Saint-Venant's torsion constant J and the polar moment I_p (3D).
    pub torsion_constant: Option<f64>,
    pub polar_moment: Option<f64>,
    /// The network's total mass, and (mass - rho V) / (rho V).
    pub total_mass: f64,
    pub mass_vs_density_volume: f64,
    /// When the theories apply, in words; and each condition evaluated.
    pub theory: Cow<'static, str>,
    pub validity: Vec<Validity>,
    /// The largest residual of the elastic modes.
    pub max_residual: f64,
    pub solver: EigenReport,
}

/// The bar the theory describes, when there is one.
pub(crate) struct Beam {
    pub(crate) bar: Bar,
    pub(crate) ends: Ends,
    /// Second moments for bending along y and z.
    pub(crate) inertia: [f64; 2],
    /// J and I_p (3D).
    pub(crate) torsion: Option<(f64, f64)>,
    pub(crate) sides: [f64; 2],
}

/// The supports held, and what they leave: the held nodes, the rigid-body
/// motions left free, the clamp's plane, and the ends the bar theories know
/// (clamped-free for the x-min clamp that leaves no rigid motion,
/// free-free for `supports: []`).
pub(crate) struct Held {
    pub(crate) bc: BoundaryConditions,
    pub(crate) nodes: usize,
    pub(crate) clamp_x: f64,
    pub(crate) rigid_motions: Vec<&'static str>,
    pub(crate) ends: Option<Ends>,
}

pub(crate) fn held(net: &Network, shape: &Shape, supports_of: Option<&[Support]>) -> Result<Held> {
    let mut bc = BoundaryConditions::new(net);
    let (nodes, clamp, clamp_x) = hold(net, shape, supports_of, &mut bc)?;
    let rigid_motions = supports::free_modes(net, &bc);
    let ends = if clamp && rigid_motions.is_empty() {
        Some(Ends::ClampedFree)
    } else if supports_of.is_some_and(<[Support]>::is_empty) {
        Some(Ends::FreeFree)
    } else {
        None
    };
    Ok(Held {
        bc,
        nodes,
        clamp_x,
        rigid_motions,
        ends,
    })
}

/// Hold the supports (None: the default clamp of the x-min end) in `bc`:
/// the held node count, whether they are the clamp of the x-min end, and
/// the middle of the first support's x extent (the clamp's plane).
pub(crate) fn hold(
    net: &Network,
    shape: &Shape,
    supports_of: Option<&[Support]>,
    bc: &mut BoundaryConditions,
) -> Result<(usize, bool, f64)> {
    let Some(list) = supports_of else {
        // the cantilever's clamp: the first node layer (random: within 1.1
        // min_distance of the end)
        let depth = end_layer(net);
        let (lo, _) = extent(net, 0);
        let to = match net.lattice {
            Lattice::Random { .. } => shape.bounds().0[0] + depth,
            _ => lo + depth,
        };
        let held: Vec<usize> = (0..net.nodes()).filter(|&v| net.pos[v][0] <= to).collect();
        for &v in &held {
            bc.fix(v as u32);
        }
        return Ok((held.len(), true, mid_x(net, &held)));
    };
    let mut nodes = Vec::with_capacity(list.len());
    for s in list {
        let path = format!("{}.region", s.at);
        let ids = s.region.select(net, shape, &path)?;
        if ids.is_empty() {
            return Err(Error::invalid(
                path,
                format!(
                    "the {} region holds no node of the network",
                    s.region.kind()
                ),
            ));
        }
        nodes.push(ids);
    }
    supports::apply(list, &nodes, bc);
    let held: usize = nodes.iter().map(Vec::len).sum();
    let clamp = list.len() == 1
        && matches!(
            list[0].region,
            Region::Plane {
                axis: Axis::X,
                side: Side::Min,
                ..
            }
        )
        && list[0].kind == SupportKind::Fix([true; 3]);
    let ids: Vec<usize> = nodes
        .first()
        .map_or(Vec::new(), |n| n.iter().map(|&v| v as usize).collect());
    Ok((held, clamp, mid_x(net, &ids)))
}

/// The middle of the nodes' x extent.
fn mid_x(net: &Network, ids: &[usize]) -> f64 {
    let (a, b) = ids
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(net.pos[v][0]), b.max(net.pos[v][0]))
        });
    0.5 * (a + b)
}

/// The theory's bar: a box (3D) or rectangle (2D), clamped at x-min or free.
pub(crate) fn beam(
    shape: &Shape,
    dim: usize,
    ends: Option<Ends>,
    clamp_x: f64,
    material: &Material,
    density: f64,
) -> Option<Beam> {
    let ends = ends?;
    let (lo, hi) = shape.bounds();
    let ok = matches!(shape, Shape::Box { .. }) && dim == 3
        || matches!(shape, Shape::Rectangle { .. }) && dim == 2;
    if !ok {
        return None;
    }
    let (area, iy) = section(shape, 0, 1).ok()?;
    let iz = if dim == 3 {
        section(shape, 0, 2).ok()?.1
    } else {
        0.0
    };
    let length = match ends {
        Ends::ClampedFree => hi[0] - clamp_x,
        Ends::FreeFree => hi[0] - lo[0],
    };
    let sides = [hi[1] - lo[1], if dim == 3 { hi[2] - lo[2] } else { 0.0 }];
    Some(Beam {
        bar: Bar {
            length,
            youngs_modulus: material.youngs_modulus,
            poisson_ratio: material.poisson_ratio,
            density,
            area,
        },
        ends,
        inertia: [iy, iz],
        torsion: (dim == 3).then(|| {
            (
                bar_modes::torsion_constant(sides[0], sides[1]),
                bar_modes::polar_moment(sides[0], sides[1]),
            )
        }),
        sides,
    })
}

/// Per-slice sums of a mode, for its shares.
struct Slices {
    of: Vec<usize>,
    mass: Vec<f64>,
    centroid: Vec<[f64; 2]>,
    inertia: Vec<f64>,
}

impl Slices {
    /// Slices along x: the lattice's layers, or for random networks widths
    /// of an eighth of the section's thinner side.
    fn new(net: &Network, shape: &Shape) -> Slices {
        let (lo, hi) = extent(net, 0);
        let (blo, bhi) = shape.bounds();
        let thin = (1..net.dim)
            .map(|k| bhi[k] - blo[k])
            .fold(f64::INFINITY, f64::min);
        let width = match net.lattice {
            Lattice::Cubic { a, .. } | Lattice::Triangular { a } => a,
            Lattice::Random { .. } => thin / 8.0,
        };
        let count = (((hi - lo) / width).round() as usize + 1).clamp(1, 100_000);
        let of: Vec<usize> = net
            .pos
            .iter()
            .map(|p| (((p[0] - lo) / width).round().max(0.0) as usize).min(count - 1))
            .collect();
        let mut mass = vec![0.0; count];
        let mut c = vec![[0.0; 2]; count];
        for (v, &s) in of.iter().enumerate() {
            let m = net.mass[v];
            mass[s] += m;
            c[s][0] += m * net.pos[v][1];
            c[s][1] += m * net.pos[v][2];
        }
        for s in 0..count {
            if mass[s] > 0.0 {
                c[s] = [c[s][0] / mass[s], c[s][1] / mass[s]];
            }
        }
        let mut inertia = vec![0.0; count];
        for (v, &s) in of.iter().enumerate() {
            let (dy, dz) = (net.pos[v][1] - c[s][0], net.pos[v][2] - c[s][1]);
            inertia[s] += net.mass[v] * (dy * dy + dz * dz);
        }
        Slices {
            of,
            mass,
            centroid: c,
            inertia,
        }
    }

    /// Per slice the mass-weighted mean displacements (x, y, z) and the
    /// rotation about x.
    fn means(&self, net: &Network, u: &[f64]) -> Vec<[f64; 4]> {
        let d = net.dim;
        let mut out = vec![[0.0; 4]; self.mass.len()];
        for (v, &s) in self.of.iter().enumerate() {
            let m = net.mass[v];
            for c in 0..d {
                out[s][c] += m * u[d * v + c];
            }
            if d == 3 {
                let (dy, dz) = (
                    net.pos[v][1] - self.centroid[s][0],
                    net.pos[v][2] - self.centroid[s][1],
                );
                out[s][3] += m * (dy * u[d * v + 2] - dz * u[d * v + 1]);
            }
        }
        for (s, o) in out.iter_mut().enumerate() {
            if self.mass[s] > 0.0 {
                for c in 0..3 {
                    o[c] /= self.mass[s];
                }
            }
            if self.inertia[s] > 0.0 {
                o[3] /= self.inertia[s];
            }
        }
        out
    }

    fn shares(&self, net: &Network, u: &[f64]) -> Shares {
        let d = net.dim;
        let total: f64 = (0..net.nodes())
            .map(|v| net.mass[v] * (0..d).map(|c| u[d * v + c].powi(2)).sum::<f64>())
            .sum();
        if total == 0.0 {
            return Shares::default();
        }
        let mut s = [0.0; 4];
        for (k, m) in self.means(net, u).iter().enumerate() {
            for c in 0..3 {
                s[c] += self.mass[k] * m[c] * m[c];
            }
            s[3] += self.inertia[k] * m[3] * m[3];
        }
        Shares {
            axial: s[0] / total,
            bending_y: s[1] / total,
            bending_z: s[2] / total,
            torsion: s[3] / total,
        }
    }
}

/// The type a mode's shares name.
fn kind_of(s: &Shares) -> &'static str {
    let all = [
        ("axial", s.axial),
        ("bending_y", s.bending_y),
        ("bending_z", s.bending_z),
        ("torsion", s.torsion),
    ];
    let (name, best) = all
        .into_iter()
        .fold(("other", 0.0), |a, b| if b.1 > a.1 { b } else { a });
    if best >= 0.5 {
        name
    } else {
        "other"
    }
}

/// Rotate each degenerate set of modes within its eigenspace so that its
/// members' y-bending contents are extreme (a square section's y and z
/// bending pair comes out as pure y and pure z).
fn split_degenerate(net: &Network, slices: &Slices, values: &[f64], vectors: &mut [Vec<f64>]) {
    let mut start = 0;
    while start < values.len() {
        let mut end = start + 1;
        while end < values.len()
            && (values[end] - values[start]).abs() <= DEGENERATE * values[end].abs().max(1e-300)
        {
            end += 1;
        }
        if end - start > 1 {
            let k = end - start;
            let means: Vec<Vec<[f64; 4]>> = (start..end)
                .map(|j| slices.means(net, &vectors[j]))
                .collect();
            let mut a = nalgebra::DMatrix::<f64>::zeros(k, k);
            for i in 0..k {
                for j in 0..k {
                    a[(i, j)] = (0..slices.mass.len())
                        .map(|s| slices.mass[s] * means[i][s][1] * means[j][s][1])
                        .sum();
                }
            }
            let eig = a.symmetric_eigen();
            let mut order: Vec<usize> = (0..k).collect();
            order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
            let old: Vec<Vec<f64>> = vectors[start..end].to_vec();
            for (r, &c) in order.iter().enumerate() {
                let w = eig.eigenvectors.column(c);
                let v = &mut vectors[start + r];
                v.iter_mut().for_each(|x| *x = 0.0);
                for (i, o) in old.iter().enumerate() {
                    for (x, y) in v.iter_mut().zip(o) {
                        *x += w[i] * y;
                    }
                }
            }
        }
        start = end;
    }
}

/// The theory's frequencies (theory, Euler-Bernoulli) of the `order`-th
/// mode of `kind`.
pub(crate) fn theory_of(b: &Beam, kind: &str, order: usize) -> Option<(f64, Option<f64>)> {
    match kind {
        "bending_y" | "bending_z" => {
            let i = b.inertia[usize::from(kind == "bending_z")];
            (i > 0.0).then(|| {
                let (eb, t) = b.bar.bending(b.ends, order, i);
                (t, Some(eb))
            })
        }
        "axial" => Some((b.bar.axial(b.ends, order), None)),
        "torsion" => b
            .torsion
            .map(|(j, ip)| (b.bar.torsion(b.ends, order, j, ip), None)),
        _ => None,
    }
}

fn validity(b: Option<&Beam>) -> (Cow<'static, str>, Vec<Validity>) {
    let Some(b) = b else {
        return (
            "no theory: the bar theories hold for a box along x (a rectangle in 2D) clamped at x-min (the default supports, or one plane support at x-min fixing x, y and z) or free (supports: [])".into(),
            vec![Validity::of_kind(
                &["modes[].error"],
                "a box along x clamped at x-min or free",
                "shape and supports",
                false,
            )],
        );
    };
    let h = b.sides[0].max(b.sides[1]);
    let l_over_h = b.bar.length / h;
    (
        format!(
            "bar theory for a {} bar of free length {:.4} and section {:.4} x {:.4}: bending by Euler-Bernoulli with Timoshenko's first-order correction (Cowper's kappa = {:.4}), longitudinal and Saint-Venant torsion waves (warping free; a clamp that holds warping stiffens a rectangle's torsion a little, a square's hardly). E and nu are the material the network stands for, rho the job's density. The n-th mode of each type is compared with the theory's n-th; beam theories lose accuracy as the mode's half wavelength nears the section",
            match b.ends {
                Ends::ClampedFree => "clamped-free",
                Ends::FreeFree => "free-free",
            },
            b.bar.length,
            b.sides[0],
            b.sides[1],
            bar_modes::shear_coefficient(b.bar.poisson_ratio)
        )
        .into(),
        vec![
            Validity::bounded(
                &["modes[].error_vs_euler_bernoulli"],
                format!("Euler-Bernoulli leaves out shear and rotary inertia: a slender bar, L/h >= {SLENDER_EULER_BERNOULLI}"),
                "L/h",
                l_over_h,
                Some(SLENDER_EULER_BERNOULLI),
                None,
            ),
            Validity::bounded(
                &["modes[].error"],
                format!("Timoshenko's correction, and the one-dimensional wave theories of axial and torsional modes, need the span long against the section: L/h >= {SLENDER_TIMOSHENKO}"),
                "L/h",
                l_over_h,
                Some(SLENDER_TIMOSHENKO),
                None,
            ),
        ],
    )
}

pub fn run(
    net: &Network,
    shape: &Shape,
    spec: &ModesParams,
    material: &Material,
    density: f64,
    opts: &SolverOptions,
    ctl: &Control,
) -> Result<(ModesResult, Fields)> {
    let d = net.dim;
    let Held {
        bc,
        nodes: held_nodes,
        clamp_x,
        rigid_motions,
        ends,
    } = held(net, shape, spec.supports.as_deref())?;
    let rigid = rigid_motions.len();
    let (dofs, stiffness) = crate::solve::assemble_linear(net, &bc).map_err(|_| {
        Error::invalid(
            format!("{}.supports", spec.at),
            "hold every degree of freedom: nothing is left to vibrate",
        )
    })?;
    let n = dofs.len();
    if spec.count + rigid > n {
        return Err(Error::invalid(
            format!("{}.count", spec.at),
            format!(
                "{} modes asked, but the network has {n} free degrees of freedom{}: ask for at most {}",
                spec.count,
                if rigid > 0 {
                    format!(", {rigid} of them rigid-body modes")
                } else {
                    String::new()
                },
                n.saturating_sub(rigid)
            ),
        ));
    }
    ctl.check()?;
    let mass: Vec<f64> = dofs.dof.iter().map(|&x| net.mass[x as usize / d]).collect();
    let problem = Problem {
        network: Some((net, &dofs)),
        stiffness: &stiffness.matrix,
        mass,
        count: spec.count + rigid,
        rigid,
    };
    let method = match opts.method {
        Method::Auto => EigenMethod::Auto,
        Method::Direct => EigenMethod::Dense,
        Method::Cg | Method::Multigrid => EigenMethod::Lobpcg,
    };
    // an eigenvalue's error goes as its residual squared: the solver's
    // tolerance is the eigenvalues', their residuals' its square root
    let tolerance = opts.tolerance.sqrt();
    let pairs = eigen::lowest(&problem, method, tolerance, opts.max_iterations, ctl)?;
    let lambda_ref = pairs.values.get(rigid).copied().unwrap_or(1.0);
    let residuals: Vec<f64> = (0..pairs.values.len())
        .map(|j| {
            eigen::residual(
                &stiffness.matrix,
                &problem.mass,
                pairs.values[j],
                &pairs.vectors[j],
                if j < rigid { lambda_ref } else { 0.0 },
            )
        })
        .collect();
    let zeros = vec![0.0; d * net.nodes()];
    let mut full: Vec<Vec<f64>> = pairs.vectors.iter().map(|x| dofs.full(x, &zeros)).collect();
    let slices = Slices::new(net, shape);
    split_degenerate(net, &slices, &pairs.values[rigid..], &mut full[rigid..]);

    let b = beam(shape, d, ends, clamp_x, material, density);
    let mut seen: std::collections::HashMap<&'static str, usize> = Default::default();
    let modes: Vec<Mode> = (rigid..pairs.values.len())
        .map(|j| {
            let lambda = pairs.values[j].max(0.0);
            let omega = lambda.sqrt();
            let f = omega / (2.0 * std::f64::consts::PI);
            let shares = slices.shares(net, &full[j]);
            let kind = kind_of(&shares);
            let order = {
                let c = seen.entry(kind).or_insert(0);
                *c += 1;
                *c
            };
            let th = b.as_ref().and_then(|b| theory_of(b, kind, order));
            Mode {
                frequency: f,
                angular_frequency: omega,
                kind: kind.into(),
                order,
                shares,
                theory: th.map(|t| t.0),
                error: th.map(|t| rel(f, t.0)),
                euler_bernoulli: th.and_then(|t| t.1),
                error_vs_euler_bernoulli: th.and_then(|t| t.1).map(|eb| rel(f, eb)),
                residual: residuals[j],
            }
        })
        .collect();
    let (theory, validity) = validity(b.as_ref());
    let total_mass: f64 = net.mass.iter().sum();
    let volume = shape.measure();
    let g = material.youngs_modulus / (2.0 * (1.0 + material.poisson_ratio));
    // the first elastic mode is the files' displacement; every mode a field
    let fields = Fields {
        displacement: full.get(rigid).cloned().unwrap_or_else(|| zeros.clone()),
        fixed: bc.fixed.clone(),
        modes: full.split_off(rigid),
        ..Default::default()
    };
    Ok((
        ModesResult {
            max_residual: modes.iter().map(|m| m.residual).fold(0.0, f64::max),
            modes,
            rigid_modes: (0..rigid)
                .map(|j| RigidMode {
                    angular_frequency_squared: pairs.values[j],
                    residual: residuals[j],
                })
                .collect(),
            rigid_motions: rigid_motions.iter().map(|&s| Cow::Borrowed(s)).collect(),
            ends: match ends {
                Some(Ends::ClampedFree) => "clamped_free",
                Some(Ends::FreeFree) => "free_free",
                None => "other",
            }
            .into(),
            held_nodes,
            held_dofs: bc.fixed.iter().filter(|&&f| f).count(),
            length: b.as_ref().map(|b| b.bar.length),
            section: b.as_ref().map(|b| b.sides),
            youngs_modulus: material.youngs_modulus,
            poisson_ratio: material.poisson_ratio,
            shear_modulus: g,
            density,
            shear_coefficient: bar_modes::shear_coefficient(material.poisson_ratio),
            torsion_constant: b.as_ref().and_then(|b| b.torsion.map(|t| t.0)),
            polar_moment: b.as_ref().and_then(|b| b.torsion.map(|t| t.1)),
            total_mass,
            mass_vs_density_volume: rel(total_mass, density * volume),
            theory,
            validity,
            solver: pairs.report,
        },
        fields,
    ))
}
