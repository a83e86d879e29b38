//! Admission: the one function that turns a request body into an admitted plan
//! (parsed, validated, estimated against the limits). The service's POST, its
//! recovery, and `msm run` all go through [`admit`]; the runner takes the plan
//! and never validates again.

use serde::Serialize;

use crate::error::Result;
use crate::job::limits::{Estimate, Limits};
use crate::job::spec::Job;

/// A job that passed admission: valid, and within the limits by its estimate.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The job as parsed, defaults filled in.
    pub job: Job,
    /// What admission estimated; the figures the limits were checked against.
    pub estimate: Estimate,
}

/// Admission's figures, as reported to clients.
#[derive(Debug, Clone, Serialize)]
pub struct EstimateView {
    pub nodes: f64,
    pub springs: f64,
    pub memory_bytes: f64,
}

impl Plan {
    pub fn estimate_view(&self) -> EstimateView {
        EstimateView {
            nodes: self.estimate.nodes,
            springs: self.estimate.springs,
            memory_bytes: self.estimate.memory_bytes,
        }
    }
}

/// Parse, validate and estimate a job. Every refusal names its field.
pub fn admit(text: &str, limits: &Limits) -> Result<Plan> {
    let job = crate::job::run::parse(text)?;
    let estimate = limits.check(&job)?;
    Ok(Plan { job, estimate })
}
