//! Theoretical elastic moduli of a network (physics.md 1-3): isotropic relations,
//! the affine (Born) elastic tensor with its isotropic projection (which equals
//! Eq. 19/20 for central springs), the closed forms of the lattices, and the
//! spring constants that give a target material (`target.rs`, the formulas
//! of the calibration that `crate::pipeline::calibrate` runs), and Van Gelder's
//! per-edge constants of a tet mesh (`van_gelder.rs`).

pub mod bar_modes;
pub mod born;
pub mod closed_form;
pub mod isotropic;
pub mod target;
pub mod van_gelder;
pub mod waves;
