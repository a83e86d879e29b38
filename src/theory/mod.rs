//! Theoretical elastic moduli of a network (physics.md 1-3): isotropic relations,
//! the affine (Born) elastic tensor with its isotropic projection (which equals
//! Eq. 19/20 for central springs), the closed forms of the lattices, and the
//! calibration of spring constants to a target material.

pub mod born;
pub mod calibrate;
pub mod closed_form;
pub mod isotropic;
