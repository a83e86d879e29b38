//! A linear operator on the free dofs: what conjugate gradients and the
//! multigrid smoother apply. A stored matrix (`Csr`, `Grouped`) is one; the
//! matrix-free spring stiffness (`matrix_free::SpringOperator`) is another.

use crate::solve::amg::grouped::Rows;

/// y = A x on vectors of the free dofs.
pub trait Operator: Sync {
    fn nrows(&self) -> usize;
    fn apply(&self, x: &[f64], y: &mut [f64]);
}

impl<M: Rows> Operator for M {
    fn nrows(&self) -> usize {
        Rows::nrows(self)
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.mul_vec(x, y)
    }
}
