//! The job: its JSON format (`spec.rs` with the scenes' and the artifacts'
//! parts in `spec/`, `tagged.rs`) and the JSON Schema derived from it
//! (`schema/`), reading it (`parse.rs`), validation before any work
//! (`validate.rs`), admission into a resolved plan (`plan.rs`) and its stored
//! form (`stored.rs`), size estimates (`estimate/`) checked against the
//! configured limits (`limits.rs`), and accuracy targets (`accuracy/`: the choice, and `model.rs` its data).
//! The plan is run by `crate::pipeline`. Knows nothing of HTTP.

pub mod accuracy;
pub mod estimate;
pub mod given;
pub mod inputs;
pub mod limits;
pub mod parse;
pub mod plan;
pub mod schema;
pub mod sources;
pub mod spec;
pub mod stored;
pub mod tagged;
pub mod validate;

pub use estimate::Estimate;
pub use limits::{Limits, Needs};
pub use plan::{admit, admit_in, admit_with, Plan};
pub use spec::Job;
pub use stored::PLAN_VERSION;
