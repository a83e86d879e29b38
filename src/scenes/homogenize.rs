//! Scene `homogenize` (physics.md 4.5): the exact elastic tensor of the network's
//! material. A periodic cell of the same network (cubic lattices: `cells`^3
//! cells; triangular: `cells` columns, angular springs included; random: a
//! periodic RSA box or square of side `size` with the job's minL, maxL, density
//! and seed), with the job's calibrated constants, is put under each of the six
//! (2D: three) unit macroscopic strains; the periodic fluctuation w solves
//! K w = -f_affine (the nodes relax non-affinely), and the virial stress of the
//! relaxed springs and angles gives one column of C. Next to it: the affine Born tensor and Eq. 20 of the
//! same cell, and how far Eq. 20 is from the truth.

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::error::Result;
use crate::network::periodic::{self, PeriodicNetwork};
use crate::scenes::common::rel;
use crate::scenes::validity::{Validity, CELL_RANGES};
use crate::solve::assemble::DofMap;
use crate::solve::bc::BoundaryConditions;
use crate::solve::cg::{pcg, BlockJacobi};
use crate::solve::csr::Csr;
use crate::theory::born::{isotropic_projection, isotropy, to_rows, voigt_pairs};
use crate::theory::isotropic::Isotropic;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HomogenizeResult {
    /// Exact (relaxed) elastic tensor, Voigt xx yy zz yz xz xy (k0/a0); 2D
    /// xx yy xy (k0).
    pub elastic_tensor: Vec<Vec<f64>>,
    /// Isotropic projection of the exact tensor.
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub bulk_modulus: f64,
    pub shear_modulus: f64,
    /// ||C - C_iso|| / ||C|| and the Zener ratio of the exact tensor.
    pub isotropy_deviation: f64,
    pub zener_ratio: f64,
    /// The affine (Born) tensor of the same cell and its Eq. 20 moduli.
    pub born_tensor: Vec<Vec<f64>>,
    pub estimate: Isotropic,
    /// (Eq. 20 - exact) / exact: how far the affine estimate is from the truth.
    pub error: EstimateError,
    /// When the exact tensor of `error` is the material's, and whether this
    /// cell meets it.
    pub validity: Vec<Validity>,
    /// The periodic cell.
    pub cell: CellStats,
    /// CG iterations per strain case and the largest final residual.
    pub iterations: Vec<usize>,
    pub relative_residual: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EstimateError {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub bulk_modulus: f64,
    pub shear_modulus: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CellStats {
    /// Side along x (a0).
    pub side: f64,
    /// Every side (a0): the triangular cell is a rectangle.
    pub sides: Vec<f64>,
    pub nodes: usize,
    pub springs: usize,
    /// Angular springs (2D Kirkwood lattices).
    pub angles: usize,
    pub mean_springs_per_node: f64,
}

/// The periodic cell of a homogenize scene, resolved at admission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Cell {
    /// `cells`^3 cubic cells of the lattice's spacing and connectivity.
    Cubic {
        spacing: f64,
        cells: usize,
        s14: bool,
    },
    /// A periodic triangular lattice, `cells` columns by
    /// `periodic::triangular_rows(cells)` rows, with or without its angles.
    Triangular {
        spacing: f64,
        cells: usize,
        angular: bool,
    },
    /// A periodic RSA box (square in 2D) of side `side` holding `nodes` nodes
    /// (a whole number).
    Random {
        dim: usize,
        side: f64,
        nodes: f64,
        min_distance: f64,
        max_distance: f64,
        seed: u64,
    },
}

impl Cell {
    /// A lattice's periodic cell is its bulk at any size; a random one
    /// stands for the material when it spans many connection ranges.
    pub fn validity(&self) -> Validity {
        let errors = [
            "youngs_modulus",
            "poisson_ratio",
            "bulk_modulus",
            "shear_modulus",
        ];
        match *self {
            Cell::Random {
                side, max_distance, ..
            } => Validity::bounded(
                &errors,
                format!(
                    "the exact tensor of a random material: a representative periodic cell, \
                     {CELL_RANGES} or more connection ranges on a side"
                ),
                "cell side / max_distance",
                side / max_distance,
                Some(CELL_RANGES),
                None,
            ),
            Cell::Cubic { cells, .. } | Cell::Triangular { cells, .. } => Validity::bounded(
                &errors,
                "the exact tensor of a lattice: its periodic cell is the infinite lattice at \
                 any number of cells",
                "cells per side",
                cells as f64,
                None,
                None,
            ),
        }
    }

    /// Build the cell (uncalibrated).
    pub fn build(&self, ctl: &Control) -> Result<PeriodicNetwork> {
        match *self {
            Cell::Cubic {
                spacing,
                cells,
                s14,
            } => periodic::cubic(spacing, cells, s14, ctl),
            Cell::Triangular {
                spacing,
                cells,
                angular,
            } => periodic::triangular(spacing, cells, angular, ctl),
            Cell::Random {
                dim,
                side,
                nodes,
                min_distance,
                max_distance,
                seed,
            } => periodic::random(
                dim,
                side,
                (nodes as usize).max(1),
                min_distance,
                max_distance,
                seed,
                ctl,
            ),
        }
    }
}

/// One interaction of the cell as a linear measure of the macroscopic strain
/// eps and the nodes' periodic fluctuation w, m = A : eps + sum_p g_p . w_p,
/// storing (kappa/2) m^2: a spring's stretch (A = L n n, g = -n at i and n at
/// j, kappa = k) or an angle's change (A = sym(t_b n_b) - sym(t_a n_a) with t
/// the bond direction turned by +90 degrees, g the angle's gradient, kappa =
/// beta). The stress is (1/V) sum kappa m A, and K = sum kappa g g^T.
struct Measure {
    kappa: f64,
    a: [[f64; 3]; 3],
    nodes: [u32; 3],
    g: [[f64; 3]; 3],
    count: usize,
}

fn measures(cell: &PeriodicNetwork, k0: f64, beta: f64) -> Vec<Measure> {
    let mut out = Vec::with_capacity(cell.i.len() + cell.angles.center.len());
    let unit = |v: &[f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        ([v[0] / l, v[1] / l, v[2] / l], l)
    };
    for s in 0..cell.i.len() {
        let (n, l) = unit(&cell.vec[s]);
        let mut a = [[0.0; 3]; 3];
        for x in 0..3 {
            for y in 0..3 {
                a[x][y] = l * n[x] * n[y];
            }
        }
        out.push(Measure {
            kappa: k0 * cell.k[s],
            a,
            nodes: [cell.i[s], cell.j[s], 0],
            g: [[-n[0], -n[1], -n[2]], n, [0.0; 3]],
            count: 2,
        });
    }
    let an = &cell.angles;
    for t in 0..an.center.len() {
        let (na, la) = unit(&an.va[t]);
        let (nb, lb) = unit(&an.vb[t]);
        let (ta, tb) = ([-na[1], na[0], 0.0], [-nb[1], nb[0], 0.0]);
        let mut a = [[0.0; 3]; 3];
        for x in 0..2 {
            for y in 0..2 {
                a[x][y] =
                    0.5 * (tb[x] * nb[y] + tb[y] * nb[x]) - 0.5 * (ta[x] * na[y] + ta[y] * na[x]);
            }
        }
        // d theta / d x_a = -t_a / |v_a|, d theta / d x_b = t_b / |v_b|
        let ga = [-ta[0] / la, -ta[1] / la, 0.0];
        let gb = [tb[0] / lb, tb[1] / lb, 0.0];
        out.push(Measure {
            kappa: beta,
            a,
            nodes: [an.center[t], an.a[t], an.b[t]],
            g: [[-ga[0] - gb[0], -ga[1] - gb[1], 0.0], ga, gb],
            count: 3,
        });
    }
    out
}

/// Homogenise `cell` with springs of constant `k0` and angles of per-angle
/// constant `beta` (the network's), reporting progress as `stage`.
pub fn run(
    cell: &Cell,
    k0: f64,
    beta: f64,
    tol: f64,
    ctl: &Control,
    stage: &str,
) -> Result<HomogenizeResult> {
    let cellnet = cell.build(ctl)?;
    let d = cellnet.dim;
    let n = cellnet.nodes();
    let m = cellnet.i.len();
    let all = measures(&cellnet, k0, beta);
    // node 0 fixed removes the periodic translations
    let mut bc = BoundaryConditions {
        dim: d,
        fixed: vec![false; d * n],
        value: vec![0.0; d * n],
        force: vec![0.0; d * n],
    };
    for c in 0..d {
        bc.fixed[c] = true;
    }
    let dofs = DofMap::new(&bc);
    let a = assemble(&all, d, &dofs);
    let pre = BlockJacobi::new(&a, &dofs)?;
    let vol = cellnet.volume();
    let pairs = voigt_pairs(d);
    let nv = pairs.len();
    let mut c = nalgebra::DMatrix::<f64>::zeros(nv, nv);
    let mut born = nalgebra::DMatrix::<f64>::zeros(nv, nv);
    let mut iterations = Vec::new();
    let mut worst = 0.0f64;
    for (col, &(p, q)) in pairs.iter().enumerate() {
        ctl.check()?;
        ctl.stage(stage, col as f64 / nv as f64);
        // unit engineering strain: eps_pq = eps_qp = 1/2 off the diagonal
        let mut eps = [[0.0; 3]; 3];
        if p == q {
            eps[p][p] = 1.0;
        } else {
            eps[p][q] = 0.5;
            eps[q][p] = 0.5;
        }
        let affine: Vec<f64> = all
            .iter()
            .map(|ms| {
                (0..3)
                    .map(|x| (0..3).map(|y| ms.a[x][y] * eps[x][y]).sum::<f64>())
                    .sum()
            })
            .collect();
        let mut g = vec![0.0; d * n];
        let mut flow = 0.0f64;
        for (ms, &af) in all.iter().zip(&affine) {
            let t = ms.kappa * af;
            flow += t * t;
            for p in 0..ms.count {
                let v = ms.nodes[p] as usize;
                for x in 0..d {
                    g[d * v + x] += t * ms.g[p][x];
                }
            }
        }
        let rhs: Vec<f64> = dofs.dof.iter().map(|&dd| -g[dd as usize]).collect();
        // centrosymmetric lattices do not relax: the affine forces cancel to
        // round-off, which must not be fed to CG on a singular s14 matrix
        let rnorm = rhs.iter().map(|x| x * x).sum::<f64>().sqrt();
        let (w, out) = if rnorm <= 1e-12 * flow.sqrt() {
            (
                vec![0.0; rhs.len()],
                crate::solve::cg::CgOutcome {
                    iterations: 0,
                    relative_residual: 0.0,
                    condition_estimate: None,
                },
            )
        } else {
            pcg(&a, &rhs, &pre, tol, 100_000, ctl, stage)?
        };
        iterations.push(out.iterations);
        worst = worst.max(out.relative_residual);
        let mut full = vec![0.0; d * n];
        for (f, &dd) in dofs.dof.iter().enumerate() {
            full[dd as usize] = w[f];
        }
        let mut sigma = [[0.0; 3]; 3];
        let mut sigma_affine = [[0.0; 3]; 3];
        for (ms, &af) in all.iter().zip(&affine) {
            let mut relax = 0.0;
            for p in 0..ms.count {
                let v = ms.nodes[p] as usize;
                for x in 0..d {
                    relax += ms.g[p][x] * full[d * v + x];
                }
            }
            let (t, ta) = (ms.kappa * (af + relax), ms.kappa * af);
            for x in 0..3 {
                for y in 0..3 {
                    sigma[x][y] += t * ms.a[x][y] / vol;
                    sigma_affine[x][y] += ta * ms.a[x][y] / vol;
                }
            }
        }
        for (row, &(x, y)) in pairs.iter().enumerate() {
            c[(row, col)] = sigma[x][y];
            born[(row, col)] = sigma_affine[x][y];
        }
    }
    // symmetrise the round-off
    let c = (&c + c.transpose()) * 0.5;
    let exact = isotropic_projection(d, &c);
    let estimate = isotropic_projection(d, &born);
    let (dev, zener) = isotropy(d, &c);
    Ok(HomogenizeResult {
        elastic_tensor: to_rows(&c),
        youngs_modulus: exact.youngs_modulus,
        poisson_ratio: exact.poisson_ratio,
        bulk_modulus: exact.bulk_modulus,
        shear_modulus: exact.shear_modulus,
        isotropy_deviation: dev,
        zener_ratio: zener,
        born_tensor: to_rows(&born),
        error: EstimateError {
            youngs_modulus: rel(estimate.youngs_modulus, exact.youngs_modulus),
            poisson_ratio: rel(estimate.poisson_ratio, exact.poisson_ratio),
            bulk_modulus: rel(estimate.bulk_modulus, exact.bulk_modulus),
            shear_modulus: rel(estimate.shear_modulus, exact.shear_modulus),
        },
        estimate,
        validity: vec![cell.validity()],
        cell: CellStats {
            side: cellnet.side(),
            sides: cellnet.sides[..d].to_vec(),
            nodes: n,
            springs: m,
            angles: cellnet.angles.center.len(),
            mean_springs_per_node: 2.0 * m as f64 / n as f64,
        },
        iterations,
        relative_residual: worst,
    })
}

/// Free-dof stiffness of the periodic cell, sum kappa g g^T (rows sorted;
/// small cells only).
fn assemble(all: &[Measure], d: usize, dofs: &DofMap) -> Csr {
    let nf = dofs.len();
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nf];
    for ms in all {
        for p in 0..ms.count {
            for q in 0..ms.count {
                let (r, c) = (ms.nodes[p] as usize, ms.nodes[q] as usize);
                for x in 0..d {
                    for y in 0..d {
                        let (fr, fc) = (dofs.free[d * r + x], dofs.free[d * c + y]);
                        if fr != u32::MAX && fc != u32::MAX {
                            rows[fr as usize].push((fc, ms.kappa * ms.g[p][x] * ms.g[q][y]));
                        }
                    }
                }
            }
        }
    }
    let mut row_ptr = vec![0usize];
    let mut col = Vec::new();
    let mut val = Vec::new();
    for mut r in rows {
        r.sort_unstable_by_key(|e| e.0);
        let mut last = u32::MAX;
        for (c, v) in r {
            if c == last {
                *val.last_mut().unwrap() += v;
            } else {
                col.push(c);
                val.push(v);
                last = c;
            }
        }
        row_ptr.push(col.len());
    }
    Csr {
        nrows: nf,
        ncols: nf,
        row_ptr,
        col,
        val,
    }
}
