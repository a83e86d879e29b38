//! The kinds of a job's events: one enum shared by the worker, the scheduler,
//! the store and the SSE endpoint. Every job's log ends with exactly one
//! terminal `status` event (`succeeded`, `failed` or `canceled`); a `result` or
//! `error` event comes just before it.

use serde::Deserialize;

use crate::service::store::Status;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// `{"status": ..., ...}`: every change of the job's status.
    Status,
    /// `{"stage", "stage_fraction", "fraction", "eta_seconds", ...}`.
    Progress,
    /// `{"index", "result"}`: one scene done.
    Scene,
    /// The job's result (just before the `succeeded` status event).
    Result,
    /// `{"error": {...}}` (just before the `failed` status event).
    Error,
}

impl EventKind {
    pub const ALL: [EventKind; 5] = [
        EventKind::Status,
        EventKind::Progress,
        EventKind::Scene,
        EventKind::Result,
        EventKind::Error,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            EventKind::Status => "status",
            EventKind::Progress => "progress",
            EventKind::Scene => "scene",
            EventKind::Result => "result",
            EventKind::Error => "error",
        }
    }

    pub fn parse(s: &str) -> Option<EventKind> {
        EventKind::ALL.iter().copied().find(|k| k.as_str() == s)
    }
}

/// One event of a job's log; `seq` increases per job.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRecord {
    pub seq: u64,
    pub kind: EventKind,
    pub data: String,
}

impl EventRecord {
    /// The status this event announces, if it is a status event.
    pub fn status(&self) -> Option<Status> {
        #[derive(Deserialize)]
        struct S {
            status: String,
        }
        if self.kind != EventKind::Status {
            return None;
        }
        serde_json::from_str::<S>(&self.data)
            .ok()
            .and_then(|s| Status::parse(&s.status))
    }

    /// The job's last event: its terminal status.
    pub fn is_terminal(&self) -> bool {
        self.status().is_some_and(|s| s.is_terminal())
    }
}
