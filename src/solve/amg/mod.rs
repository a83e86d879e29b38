//! Smoothed-aggregation algebraic multigrid (Vanek, Mandel, Brezina), used as the
//! preconditioner of conjugate gradients. The near-null space is the rigid-body
//! modes (6 in 3D, 3 in 2D) restricted to the free dofs, so random networks
//! coarsen as well as lattices. Per level: greedy aggregation of the block (node)
//! graph (a cubic lattice's finest level takes its 3 x 3 x 3 node blocks,
//! `lattice_blocks.rs`), a tentative prolongator from a per-aggregate
//! orthonormalisation of the near-null space, one damped-Jacobi smoothing step
//! P = (I - w D^-1 A) P_tent, the Galerkin product A_c = P^T A P, and a
//! Chebyshev smoother bounded by a Lanczos estimate. The finest matrix is read
//! a node's rows at a time (`row_groups.rs`), so a matrix-free one is never
//! stored. The coarsest level
//! is solved by dense Cholesky. Hand-written: no maintained Rust crate offers SA-AMG
//! for systems with a near-null space.
//!
//! The folder is the multigrid and nothing else: `aggregation.rs` the
//! aggregates and prolongators, `lattice_blocks.rs` a cubic lattice's block
//! aggregates, `galerkin.rs` the coarse operators, `grouped.rs` the
//! hierarchy's storage (rows sharing one column list), `row_groups.rs` the
//! finest matrix read a node's rows at a time, `chebyshev.rs` the smoother,
//! `release_pages.rs` the freed memory handed back between the set-up's
//! phases, `block.rs` the V-cycle of a block of vectors at once (LOBPCG's);
//! here the hierarchy, its set-up and its V-cycle.

pub mod aggregation;
pub mod block;
pub mod chebyshev;
pub mod galerkin;
pub mod grouped;
pub mod lattice_blocks;
pub mod release_pages;
pub mod row_groups;

use crate::control::Control;
use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::amg::aggregation::{aggregate, group_rows, smooth_prolongator, tentative};
use crate::solve::amg::chebyshev::{chebyshev, spectral_radius, LMAX_SAFETY};
use crate::solve::amg::galerkin::{galerkin, Smoothed};
use crate::solve::amg::grouped::{Grouped, Rows};
use crate::solve::amg::lattice_blocks::lattice_aggregates;
use crate::solve::amg::row_groups::RowGroups;
use crate::solve::assemble::DofMap;
use crate::solve::cg::Preconditioner;
use crate::solve::operator::Operator;

const COARSEST: usize = 800;
const MAX_LEVELS: usize = 12;
/// Strength-of-connection threshold on coarse levels.
const STRENGTH: f64 = 0.25;

/// One level of the hierarchy. The prolongator and the coarse operators are
/// stored in f32 with shared row patterns (`Grouped`):
/// mixed precision inside the preconditioner, which stays a fixed operator
/// (symmetric up to one f32 rounding of the coarse entries, whose two
/// triangles are summed in different orders); the outer CG works on the f64
/// fine matrix and recomputes its true residual. Each coarse operator is the Galerkin product of the
/// f32-rounded transfers, so the levels are consistent with each other.
struct Level {
    /// This level's matrix (empty on level 0, whose matrix the caller keeps).
    a: Grouped,
    /// Prolongator to this level from the next coarser one (fine x coarse);
    /// the restriction is its transpose, applied as such.
    p: Grouped,
    inv_diag: Vec<f64>,
    /// Upper bound of the spectrum of D^-1 A.
    lmax: f64,
}

/// What one coarsening step makes.
struct Built {
    p: Grouped,
    inv_diag: Vec<f64>,
    lmax: f64,
    coarse: Grouped,
    b_coarse: Vec<f64>,
    coarse_node: Vec<u32>,
}

/// Coarsen the level matrix `a` (rows grouped by `node`, near-null space `b`
/// with `m` columns); None when no coarsening is possible.
/// `op` applies the same matrix (faster, or in f64): the Lanczos estimate's.
fn level<A: RowGroups>(
    a: &A,
    op: &dyn Operator,
    node: &[u32],
    b: Vec<f64>,
    m: usize,
    theta: f64,
    structured: Option<Vec<u32>>,
) -> Result<Option<Built>> {
    let diag = a.diagonal();
    if diag.iter().any(|&x| x.is_nan() || x <= 0.0) {
        return Err(Error::failed(
            "setup",
            "a free degree of freedom has no stiffness: the network is floppy there",
        ));
    }
    let inv_diag: Vec<f64> = diag.iter().map(|&x| 1.0 / x).collect();
    drop(diag);
    let lmax = spectral_radius(op, &inv_diag) * LMAX_SAFETY;
    let agg = structured.unwrap_or_else(|| aggregate(a, node, theta));
    let naggs = agg.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    let (agg_ptr, agg_rows) = group_rows(&agg, naggs);
    let (p_tent, b_coarse, coarse_node) = tentative(&agg_ptr, &agg_rows, &b, m);
    drop(b);
    if p_tent.ncols >= a.nrows() {
        return Ok(None);
    }
    let w = 4.0 / (3.0 * lmax);
    let p = smooth_prolongator(a, &inv_diag, w, &p_tent);
    crate::solve::amg::release_pages::release_free_pages();
    // R = P^T computed an aggregate at a time as the product needs it
    let r = Smoothed::new(a, &p_tent, &agg, agg_ptr, agg_rows, &inv_diag, w);
    let coarse = galerkin(&r, a, &p);
    drop(r);
    drop(p_tent);
    crate::solve::amg::release_pages::release_free_pages();
    Ok(Some(Built {
        p,
        inv_diag,
        lmax,
        coarse,
        b_coarse,
        coarse_node,
    }))
}

pub struct Amg {
    levels: Vec<Level>,
    coarse_factor: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

impl Amg {
    pub fn levels(&self) -> usize {
        self.levels.len() + 1
    }

    /// Bytes held by the hierarchy (not counting the caller's finest matrix).
    pub fn memory_bytes(&self) -> usize {
        let n = self.coarse_factor.l_dirty().len();
        self.levels
            .iter()
            .map(|l| l.a.memory_bytes() + l.p.memory_bytes() + l.inv_diag.len() * 8)
            .sum::<usize>()
            + n * 8
    }

    /// The hierarchy for the finest matrix `a`, read a node's rows at a
    /// time (an assembled matrix, or the matrix-free stiffness computing its
    /// f32 rows when asked); `fine` applies the same matrix (in f64).
    pub fn new<A: RowGroups>(
        net: &Network,
        dofs: &DofMap,
        a: &A,
        fine: &dyn Operator,
        ctl: &Control,
    ) -> Result<Self> {
        let m = if net.dim == 3 { 6 } else { 3 };
        let (mut b, mut node) = near_null_space(net, dofs);
        let mut levels = Vec::new();
        // the finest matrix is borrowed, not copied: the caller keeps it and
        // passes it back to `on` (level 0 stores an empty matrix)
        let mut coarse: Option<Grouped> = None;
        loop {
            let rows = coarse.as_ref().map_or(a.nrows(), |c| c.nrows);
            if rows <= COARSEST || levels.len() >= MAX_LEVELS {
                break;
            }
            ctl.check()?;
            ctl.stage("setup", levels.len() as f64 / 8.0);
            // every spring is a strong connection on the finest level; coarse operators
            // are denser and keep only their strong couplings
            let built = match &coarse {
                None => {
                    let blocks = lattice_aggregates(net, &node, a);
                    level(a, fine, &node, b, m, 0.0, blocks)?
                }
                Some(c) => level(c, c, &node, b, m, STRENGTH, None)?,
            };
            let Some(built) = built else {
                break; // no coarsening possible
            };
            levels.push(Level {
                a: coarse.take().unwrap_or_default(),
                p: built.p,
                inv_diag: built.inv_diag,
                lmax: built.lmax,
            });
            coarse = Some(built.coarse);
            b = built.b_coarse;
            node = built.coarse_node;
        }
        let n = coarse.as_ref().map_or(a.nrows(), |c| c.nrows);
        let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
        match &coarse {
            Some(m) => fill_dense(&mut dense, m),
            // no coarser level: the exact f64 matrix, column by column from
            // the operator, rather than its f32 rows
            None => {
                let mut e = vec![0.0; n];
                for j in 0..n {
                    e[j] = 1.0;
                    fine.apply(&e, dense.column_mut(j).as_mut_slice());
                    e[j] = 0.0;
                }
            }
        }
        let coarse_factor = nalgebra::Cholesky::new(dense).ok_or_else(|| {
            Error::failed(
                "setup",
                "the coarsest multigrid operator is not positive definite: the network has a floppy mode or an unconstrained rigid-body motion",
            )
        })?;
        let amg = Amg {
            levels,
            coarse_factor,
        };
        Ok(amg)
    }

    /// The preconditioner for the finest matrix `a` (the one the hierarchy was
    /// built from, or one close to it such as a tangent stiffness).
    pub fn on<'a>(&'a self, a: &'a dyn Operator) -> AmgOn<'a> {
        AmgOn { amg: self, fine: a }
    }

    fn cycle(&self, fine: &dyn Operator, l: usize, b: &[f64], x: &mut [f64]) {
        if l == self.levels.len() {
            let v = self
                .coarse_factor
                .solve(&nalgebra::DVector::from_column_slice(b));
            x.copy_from_slice(v.as_slice());
            return;
        }
        let lev = &self.levels[l];
        let a: &dyn Operator = if l == 0 { fine } else { &lev.a };
        x.iter_mut().for_each(|v| *v = 0.0);
        chebyshev(a, &lev.inv_diag, lev.lmax, b, x, true);
        let mut ax = vec![0.0; b.len()];
        a.apply(x, &mut ax);
        let r: Vec<f64> = b.iter().zip(&ax).map(|(p, q)| p - q).collect();
        let mut bc = vec![0.0; lev.p.ncols];
        lev.p.mul_transpose_vec(&r, &mut bc);
        let mut xc = vec![0.0; bc.len()];
        self.cycle(fine, l + 1, &bc, &mut xc);
        let mut corr = vec![0.0; b.len()];
        lev.p.mul_vec(&xc, &mut corr);
        x.iter_mut().zip(&corr).for_each(|(v, c)| *v += c);
        chebyshev(a, &lev.inv_diag, lev.lmax, b, x, false);
    }
}

/// The entries of `m` into the zeroed dense matrix `dense`.
fn fill_dense<M: Rows>(dense: &mut nalgebra::DMatrix<f64>, m: &M) {
    for i in 0..m.nrows() {
        let (c, v) = m.row(i);
        for (&j, &x) in c.iter().zip(v) {
            dense[(i, j as usize)] = x.into();
        }
    }
}

/// A multigrid hierarchy applied to a given finest matrix.
pub struct AmgOn<'a> {
    amg: &'a Amg,
    fine: &'a dyn Operator,
}

impl Preconditioner for AmgOn<'_> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.amg.cycle(self.fine, 0, r, z);
    }
}

/// The near-null space the hierarchy starts from: the rigid-body modes (3D: 3
/// translations, then the rotations about x, y and z through the centroid of
/// the nodes; 2D: 2 translations and the in-plane rotation) restricted to the
/// free dofs, row-major (`dofs.len()` rows of 6 or 3), and the node of each
/// free dof. Public so that other solvers can be handed the same modes
/// (`benches/peers.rs` gives them to pyamg).
pub fn near_null_space(net: &Network, dofs: &DofMap) -> (Vec<f64>, Vec<u32>) {
    let d = net.dim;
    let m = if d == 3 { 6 } else { 3 };
    let mut centroid = [0.0; 3];
    for p in &net.pos {
        for k in 0..3 {
            centroid[k] += p[k] / net.nodes() as f64;
        }
    }
    let mut b = vec![0.0; dofs.len() * m];
    let mut node: Vec<u32> = Vec::with_capacity(dofs.len());
    for (i, &dof) in dofs.dof.iter().enumerate() {
        let v = dof as usize / d;
        let c = dof as usize % d;
        node.push(v as u32);
        let x = [
            net.pos[v][0] - centroid[0],
            net.pos[v][1] - centroid[1],
            net.pos[v][2] - centroid[2],
        ];
        let row = &mut b[i * m..(i + 1) * m];
        row[c] = 1.0;
        if d == 3 {
            // columns 3..6: rotations about x, y, z (omega x r)
            match c {
                0 => {
                    row[4] = x[2];
                    row[5] = -x[1];
                }
                1 => {
                    row[3] = -x[2];
                    row[5] = x[0];
                }
                _ => {
                    row[3] = x[1];
                    row[4] = -x[0];
                }
            }
        } else if c == 0 {
            row[2] = -x[1];
        } else {
            row[2] = x[0];
        }
    }
    (b, node)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;
    use crate::network::{cubic, random};
    use crate::solve::assemble_linear;
    use crate::solve::bc::BoundaryConditions;
    use crate::solve::matrix_free::SpringOperator;

    fn lattice(shape: Shape, a: f64) -> Network {
        let p = cubic::CubicParams {
            spacing: a,
            s14: false,
            corner: true,
            density: 1.0,
        };
        cubic::build(&shape, &p, &Control::silent()).unwrap()
    }

    /// One end face fixed: prescribed rows are left out.
    fn clamped(net: &Network) -> BoundaryConditions {
        let mut bc = BoundaryConditions::new(net);
        let x0 = net.pos.iter().map(|p| p[0]).fold(f64::MAX, f64::min);
        for (v, p) in net.pos.iter().enumerate() {
            if p[0] < x0 + 1e-9 {
                bc.fix(v as u32);
            }
        }
        bc
    }

    /// The coarse operator from the restriction computed an aggregate at a
    /// time has the bits of the one from the stored transpose of P.
    fn same_coarse_operator<A: RowGroups>(a: &A, op: &dyn Operator, net: &Network, dofs: &DofMap) {
        let (b, node) = near_null_space(net, dofs);
        let inv_diag: Vec<f64> = a.diagonal().iter().map(|d| 1.0 / d).collect();
        let w = 4.0 / (3.0 * spectral_radius(op, &inv_diag) * LMAX_SAFETY);
        let agg = lattice_aggregates(net, &node, a).unwrap_or_else(|| aggregate(a, &node, 0.0));
        let naggs = agg.iter().map(|&x| x as usize + 1).max().unwrap();
        let (agg_ptr, agg_rows) = group_rows(&agg, naggs);
        let (tent, _, coarse_node) = tentative(&agg_ptr, &agg_rows, &b, 6);
        let p = smooth_prolongator(a, &inv_diag, w, &tent);
        let r = p.transpose_grouped(&coarse_node);
        let stored = galerkin(&r, a, &p);
        let r = Smoothed::new(a, &tent, &agg, agg_ptr, agg_rows, &inv_diag, w);
        let computed = galerkin(&r, a, &p);
        assert!(stored.nnz() > 0);
        assert_eq!(stored, computed);
    }

    #[test]
    fn the_computed_restriction_is_the_transpose_of_the_prolongator() {
        // a lattice, matrix-free, in structured blocks
        let net = lattice(
            Shape::Box {
                size: [5.0, 2.0, 1.5],
            },
            0.25,
        );
        let (dofs, k) = assemble_linear(&net, &clamped(&net)).unwrap();
        let op = SpringOperator::new(&net, &dofs).unwrap();
        same_coarse_operator(&op, &op, &net, &dofs);
        // a random network, assembled, greedy aggregates
        let net = random::build(
            &Shape::Box {
                size: [8.0, 4.0, 4.0],
            },
            &random::RandomParams {
                min_distance: 0.8,
                max_distance: 1.5,
                count: random::Count::Density(1.29),
                seed: 5,
                mass_density: 1.0,
            },
            &Control::silent(),
        )
        .unwrap();
        let (dofs2, k2) = assemble_linear(&net, &clamped(&net)).unwrap();
        same_coarse_operator(&k2.matrix, &k2.matrix, &net, &dofs2);
        drop(k);
    }
}
