//! Sparse Cholesky (faer) with the coordinate nested-dissection ordering of
//! `ordering.rs`. The symbolic factorisation is computed once per pattern and
//! reused when the values change (nonlinear steps); each factorisation serves any
//! number of right-hand sides (load cases).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltError;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::assemble::DofMap;
use crate::solve::csr::Csr;
use crate::solve::ordering::{dof_permutation, node_order};

pub struct Direct {
    symbolic: SymbolicCholesky<u32>,
    /// Lower triangle of A in CSC (= upper of CSR rows), pattern and value map.
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    /// For each lower-triangle entry, its index in the CSR value array.
    src: Vec<usize>,
    values: Vec<f64>,
    l_values: Vec<f64>,
    /// Free dof of each permuted row (to name the node of a zero pivot).
    perm_fwd: Vec<u32>,
    par: Par,
}

impl Direct {
    /// Symbolic analysis of the pattern of `a` (values unused).
    pub fn analyse(net: &Network, dofs: &DofMap, a: &Csr) -> Result<Self> {
        let n = a.nrows;
        // CSR row r restricted to columns >= r is CSC column r of the lower triangle
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut src = Vec::new();
        col_ptr.push(0u32);
        for r in 0..n {
            let (start, end) = (a.row_ptr[r], a.row_ptr[r + 1]);
            for p in start..end {
                if a.col[p] as usize >= r {
                    row_idx.push(a.col[p]);
                    src.push(p);
                }
            }
            col_ptr.push(row_idx.len() as u32);
        }
        let order = node_order(net, dofs);
        let (fwd, inv) = dof_permutation(&order, dofs);
        let symbolic = {
            let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
            let perm = PermRef::new_checked(&fwd, &inv, n);
            factorize_symbolic_cholesky(
                pattern,
                Side::Lower,
                SymmetricOrdering::Custom(perm),
                CholeskySymbolicParams::default(),
            )
            .map_err(|e| Error::failed("factor", format!("symbolic Cholesky failed: {e:?}")))?
        };
        let l_values = vec![0.0; symbolic.len_val()];
        let values = vec![0.0; src.len()];
        Ok(Direct {
            symbolic,
            col_ptr,
            row_idx,
            src,
            values,
            l_values,
            perm_fwd: fwd,
            par: Par::rayon(0),
        })
    }

    /// Entries of the factor (fill), for reports.
    pub fn factor_nnz(&self) -> usize {
        self.l_values.len()
    }

    /// Numeric factorisation of `a` (same pattern as analysed).
    pub fn factor(&mut self, a: &Csr, dofs: &DofMap) -> Result<()> {
        for (v, &p) in self.values.iter_mut().zip(&self.src) {
            *v = a.val[p];
        }
        let n = a.nrows;
        let req = self
            .symbolic
            .factorize_numeric_llt_scratch::<f64>(self.par, Default::default());
        let mut mem = MemBuffer::try_new(req)
            .map_err(|_| Error::failed("factor", "out of memory for the Cholesky workspace"))?;
        let stack = MemStack::new(&mut mem);
        let pattern =
            SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let mat = SparseColMatRef::new(pattern, &self.values);
        let res = self.symbolic.factorize_numeric_llt(
            &mut self.l_values,
            mat,
            Side::Lower,
            LltRegularization::default(),
            self.par,
            stack,
            Default::default(),
        );
        match res {
            Ok(_) => Ok(()),
            Err(LltError::NonPositivePivot { index }) => {
                let free = self.perm_fwd.get(index).copied().unwrap_or(0) as usize;
                let node = if free < dofs.len() {
                    dofs.node_of(free)
                } else {
                    0
                };
                Err(Error::failed(
                    "factor",
                    format!(
                        "the stiffness matrix is singular: zero pivot at node {node} (free dof {free}); the network has a floppy mode or an unconstrained rigid-body motion there"
                    ),
                ))
            }
        }
    }

    /// Solve A x = b in place. Sequential below 2 x 10^7 factor entries: one
    /// right-hand side is a chain of small triangular blocks that threads slow
    /// down (measured: 25% faster drying solves at 2.5 x 10^6 entries, 10%
    /// slower single solves at 9 x 10^4 unknowns, 6 x 10^7 entries).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = b.len();
        let par = if self.l_values.len() < 20_000_000 {
            Par::Seq
        } else {
            self.par
        };
        let req = StackReq::any_of(&[self.symbolic.solve_in_place_scratch::<f64>(1, par)]);
        let mut mem = MemBuffer::new(req);
        let stack = MemStack::new(&mut mem);
        let llt = LltRef::<'_, u32, f64>::new(&self.symbolic, &self.l_values);
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, par, stack);
    }
}

/// A factorisation of a nearby matrix preconditions CG on the exact one: after a
/// few springs break, K = K_factored - (low rank), and PCG converges in about as
/// many iterations as the rank of the change.
impl crate::solve::cg::Preconditioner for Direct {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
        self.solve_in_place(z);
    }
}
