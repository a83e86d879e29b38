//! The job: its JSON format (`spec.rs`, `tagged.rs`) and the JSON Schema derived
//! from it (`schema.rs`), reading it (`parse.rs`),
//! validation before any work (`validate.rs`), admission into a resolved plan
//! (`plan.rs`), size estimates (`estimate.rs`) checked against the configured
//! limits (`limits.rs`), and the pipeline that runs a plan in-process
//! (`run.rs`), whose results `finite.rs` checks hold no NaN or infinity.
//! Knows nothing of HTTP.

pub mod accuracy;
pub mod calibration;
pub mod ensemble;
pub mod estimate;
pub mod finite;
pub mod limits;
pub mod parse;
pub mod plan;
pub mod run;
pub mod schema;
pub mod spec;
pub mod stored;
pub mod tagged;
pub mod validate;

pub use estimate::Estimate;
pub use limits::{Limits, Needs};
pub use plan::{admit, admit_with, Plan};
pub use run::{run, JobResult, Timings};
pub use spec::Job;
pub use stored::PLAN_VERSION;
