//! The job: its JSON format (`spec.rs`), validation before any work
//! (`validate.rs`), size estimates against the configured limits (`limits.rs`),
//! and the pipeline that runs it in-process (`run.rs`). Knows nothing of HTTP.

pub mod limits;
pub mod plan;
pub mod run;
pub mod spec;
pub mod tagged;
pub mod validate;

pub use limits::Limits;
pub use plan::{admit, Plan};
pub use run::{run, JobResult, Timings};
pub use spec::Job;
