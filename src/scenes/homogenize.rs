//! Scene `homogenize` (physics.md 4.5): the exact elastic tensor of the network's
//! material. A periodic cell of the same network (lattices: `cells`^3 cells;
//! random: a periodic RSA box of side `size` with the job's minL, maxL, density
//! and seed), with the job's calibrated spring constant, is put under each of the
//! six unit macroscopic strains; the periodic fluctuation w solves K w = -f_affine
//! (the nodes relax non-affinely), and the virial stress of the relaxed springs
//! gives one column of C. Next to it: the affine Born tensor and Eq. 20 of the
//! same cell, and how far Eq. 20 is from the truth.

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::error::Result;
use crate::network::periodic::{self, PeriodicNetwork};
use crate::scenes::common::rel;
use crate::solve::assemble::DofMap;
use crate::solve::bc::BoundaryConditions;
use crate::solve::cg::{pcg, BlockJacobi};
use crate::solve::csr::Csr;
use crate::theory::born::{isotropic_projection, isotropy, to_rows, VOIGT_3D};
use crate::theory::isotropic::Isotropic;

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HomogenizeSpec {
    /// Lattices: cells per side of the periodic cell (default 4).
    #[serde(default)]
    #[schema(minimum = 3)]
    pub cells: Option<usize>,
    /// Random networks: side of the periodic box (a0); default: about 3000 nodes.
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub size: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct HomogenizeResult {
    /// Exact (relaxed) elastic tensor, Voigt xx yy zz yz xz xy (k0/a0).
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
    /// The periodic cell.
    pub cell: CellStats,
    /// CG iterations per strain case and the largest final residual.
    pub iterations: Vec<usize>,
    pub relative_residual: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct EstimateError {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub bulk_modulus: f64,
    pub shear_modulus: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CellStats {
    pub side: f64,
    pub nodes: usize,
    pub springs: usize,
    pub mean_springs_per_node: f64,
}

/// The periodic cell of a homogenize scene, resolved at admission.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// `cells`^3 cubic cells of the lattice's spacing and connectivity.
    Cubic {
        spacing: f64,
        cells: usize,
        s14: bool,
    },
    /// A periodic RSA box of side `side` holding `nodes` nodes (a whole number).
    Random {
        side: f64,
        nodes: f64,
        min_distance: f64,
        max_distance: f64,
        seed: u64,
    },
}

impl Cell {
    /// Build the cell (uncalibrated).
    pub fn build(&self, ctl: &Control) -> Result<PeriodicNetwork> {
        match *self {
            Cell::Cubic {
                spacing,
                cells,
                s14,
            } => periodic::cubic(spacing, cells, s14, ctl),
            Cell::Random {
                side,
                nodes,
                min_distance,
                max_distance,
                seed,
            } => periodic::random(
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

/// Homogenise `cell` with springs of constant `k0` (the network's), reporting
/// progress as `stage`.
pub fn run(cell: &Cell, k0: f64, tol: f64, ctl: &Control, stage: &str) -> Result<HomogenizeResult> {
    let cellnet = cell.build(ctl)?;
    let n = cellnet.nodes();
    let m = cellnet.i.len();
    let dirs: Vec<[f64; 3]> = cellnet
        .vec
        .iter()
        .map(|v| {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        })
        .collect();
    let lens: Vec<f64> = cellnet
        .vec
        .iter()
        .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
        .collect();
    // node 0 fixed removes the three periodic translations
    let mut bc = BoundaryConditions {
        dim: 3,
        fixed: vec![false; 3 * n],
        value: vec![0.0; 3 * n],
        force: vec![0.0; 3 * n],
    };
    for c in 0..3 {
        bc.fixed[c] = true;
    }
    let dofs = DofMap::new(&bc);
    let a = assemble(&cellnet, &dirs, k0, &dofs);
    let pre = BlockJacobi::new(&a, &dofs)?;
    let vol = cellnet.volume();
    let mut c = nalgebra::DMatrix::<f64>::zeros(6, 6);
    let mut born = nalgebra::DMatrix::<f64>::zeros(6, 6);
    let mut iterations = Vec::new();
    let mut worst = 0.0f64;
    for (col, &(p, q)) in VOIGT_3D.iter().enumerate() {
        ctl.check()?;
        ctl.stage(stage, col as f64 / 6.0);
        // unit engineering strain: eps_pq = eps_qp = 1/2 off the diagonal
        let mut eps = [[0.0; 3]; 3];
        if p == q {
            eps[p][p] = 1.0;
        } else {
            eps[p][q] = 0.5;
            eps[q][p] = 0.5;
        }
        let affine: Vec<f64> = (0..m)
            .map(|s| {
                let (nv, v) = (dirs[s], cellnet.vec[s]);
                (0..3)
                    .map(|x| (0..3).map(|y| nv[x] * eps[x][y] * v[y]).sum::<f64>())
                    .sum()
            })
            .collect();
        let mut g = vec![0.0; 3 * n];
        let mut flow = 0.0f64;
        for s in 0..m {
            let t = k0 * cellnet.k[s] * affine[s];
            flow += t * t;
            let (i, j) = (cellnet.i[s] as usize, cellnet.j[s] as usize);
            for x in 0..3 {
                g[3 * j + x] += t * dirs[s][x];
                g[3 * i + x] -= t * dirs[s][x];
            }
        }
        let rhs: Vec<f64> = dofs.dof.iter().map(|&d| -g[d as usize]).collect();
        // centrosymmetric lattices do not relax: the affine forces cancel to
        // round-off, which must not be fed to CG on a singular s14 matrix
        let rnorm = rhs.iter().map(|x| x * x).sum::<f64>().sqrt();
        let (w, out) = if rnorm <= 1e-12 * flow.sqrt() {
            (
                vec![0.0; rhs.len()],
                crate::solve::cg::CgOutcome {
                    iterations: 0,
                    relative_residual: 0.0,
                },
            )
        } else {
            pcg(&a, &rhs, &pre, tol, 100_000, ctl, stage)?
        };
        iterations.push(out.iterations);
        worst = worst.max(out.relative_residual);
        let mut full = vec![0.0; 3 * n];
        for (f, &d) in dofs.dof.iter().enumerate() {
            full[d as usize] = w[f];
        }
        let mut sigma = [[0.0; 3]; 3];
        let mut sigma_affine = [[0.0; 3]; 3];
        for s in 0..m {
            let (i, j) = (cellnet.i[s] as usize, cellnet.j[s] as usize);
            let relax: f64 = (0..3)
                .map(|x| dirs[s][x] * (full[3 * j + x] - full[3 * i + x]))
                .sum();
            let kk = k0 * cellnet.k[s];
            let (t, ta) = (kk * (affine[s] + relax), kk * affine[s]);
            for x in 0..3 {
                for y in 0..3 {
                    sigma[x][y] += t * lens[s] * dirs[s][x] * dirs[s][y] / vol;
                    sigma_affine[x][y] += ta * lens[s] * dirs[s][x] * dirs[s][y] / vol;
                }
            }
        }
        for (row, &(x, y)) in VOIGT_3D.iter().enumerate() {
            c[(row, col)] = sigma[x][y];
            born[(row, col)] = sigma_affine[x][y];
        }
    }
    // symmetrise the round-off
    let c = (&c + c.transpose()) * 0.5;
    let exact = isotropic_projection(3, &c);
    let estimate = isotropic_projection(3, &born);
    let (dev, zener) = isotropy(3, &c);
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
        cell: CellStats {
            side: cellnet.side,
            nodes: n,
            springs: m,
            mean_springs_per_node: 2.0 * m as f64 / n as f64,
        },
        iterations,
        relative_residual: worst,
    })
}

/// Free-dof stiffness of the periodic cell (rows sorted; small cells only).
fn assemble(net: &PeriodicNetwork, dirs: &[[f64; 3]], k0: f64, dofs: &DofMap) -> Csr {
    let nf = dofs.len();
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nf];
    for s in 0..net.i.len() {
        let (i, j) = (net.i[s] as usize, net.j[s] as usize);
        let k = k0 * net.k[s];
        let nv = dirs[s];
        for x in 0..3 {
            for y in 0..3 {
                let b = k * nv[x] * nv[y];
                for (r, c, sign) in [(i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)] {
                    let (fr, fc) = (dofs.free[3 * r + x], dofs.free[3 * c + y]);
                    if fr != u32::MAX && fc != u32::MAX {
                        rows[fr as usize].push((fc, sign * b));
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
