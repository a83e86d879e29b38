//! Running an admitted plan (`crate::job::Plan`) in-process: build the
//! network, calibrate it, measure it and run its scenes (`run.rs`), one
//! member after the other for an ensemble (`ensemble.rs`), finer and finer
//! for an accuracy target on load scenes (`refine.rs`); the calibration
//! stage (`calibrate.rs`: Eq. 20 through `theory::target`, the homogenized
//! calibration, the material the scenes' theories use); and the check that
//! a result holds no NaN or infinity (`finite.rs`). Nothing here validates
//! or checks a limit: admission did. Knows nothing of HTTP.

pub mod calibrate;
pub mod ensemble;
pub mod fill;
pub mod finite;
pub mod refine;
pub mod run;

pub use run::{build_network, run, run_with, JobResult, MaterialReport, Timings};
