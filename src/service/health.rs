//! The service's health as of now, one component at a time: each check
//! says `ok`, `degraded` (it still serves, worse) or `unhealthy` (it cannot
//! accept jobs), and the service is as healthy as its worst component. No
//! check keeps a past failure: that is history, for `/metrics` and the log.
//!
//! The store's check ([`store`]): a ping with a short timeout, and the
//! store's calls of the last few seconds ([`WINDOW`]). It is `unhealthy`
//! when the ping fails or does not answer in time; `degraded` when the ping
//! or a recent call was slow ([`SLOW`]) or a recent call failed; else `ok`.

use std::time::Duration;

use serde::Serialize;

use crate::service::store::{JobStore, Watched, SLOW, WINDOW};

/// The longest the store's ping may take before the store counts as down.
pub const PING_TIMEOUT: Duration = Duration::from_secs(2);

/// How healthy a component is, from best to worst.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    Ok,
    /// It serves, slowly or near a limit.
    Degraded,
    /// It cannot accept jobs now.
    Unhealthy,
}

impl Level {
    pub fn as_str(&self) -> &'static str {
        match self {
            Level::Ok => "ok",
            Level::Degraded => "degraded",
            Level::Unhealthy => "unhealthy",
        }
    }
}

/// One component's check: its name, its level, and, unless `ok`, why (in
/// words for an operator; no server detail, which goes to the log).
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    pub component: &'static str,
    pub level: Level,
    pub problem: Option<String>,
}

/// The job store now (blocking: up to [`PING_TIMEOUT`]).
pub fn store(store: &Watched) -> Check {
    let t0 = std::time::Instant::now();
    let ping = store.ping(PING_TIMEOUT);
    let took = t0.elapsed();
    let recent = store.recent();
    let (level, problem) = if let Err(e) = ping {
        tracing::warn!("health: the job store does not answer: {e}");
        (
            Level::Unhealthy,
            Some(format!(
                "the job store does not answer (within {} s)",
                PING_TIMEOUT.as_secs()
            )),
        )
    } else if took > SLOW {
        (
            Level::Degraded,
            Some(format!(
                "the job store answers slowly ({:.1} s)",
                took.as_secs_f64()
            )),
        )
    } else if let Some((op, ago, _)) = recent.failed {
        (
            Level::Degraded,
            Some(format!(
                "a call to the job store ({op}) failed {:.1} s ago; it answers again",
                ago.as_secs_f64()
            )),
        )
    } else if let Some((op, d)) = recent.slow {
        (
            Level::Degraded,
            Some(format!(
                "a call to the job store ({op}) took {:.1} s within the last {} s",
                d.as_secs_f64(),
                WINDOW.as_secs()
            )),
        )
    } else {
        (Level::Ok, None)
    };
    Check {
        component: "store",
        level,
        problem,
    }
}
