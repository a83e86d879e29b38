//! The transitions both stores make, and what they write: the `status`
//! events' bodies, the columns a claim and a requeue set, the partial events a
//! requeue drops, the keep-max merge and sweep clean-up of retention, and the
//! fold of the status counts.

use crate::service::event::{EventKind, EventRecord};
use crate::service::store::Status;

/// The first event of every job (its insert, alone or in a sweep).
pub const QUEUED: &str = r#"{"status":"queued"}"#;

/// The `status` event of a start: {running, attempt}.
pub fn running(attempt: i64) -> String {
    serde_json::json!({"status": "running", "attempt": attempt}).to_string()
}

/// The terminal `status` event of an end the store makes itself (a cancel
/// seen at requeue or reap, a failure of the reaper).
pub fn ended(s: Status) -> String {
    serde_json::json!({ "status": s }).to_string()
}

/// A `status` event as stored.
pub fn status_event(seq: u64, data: impl Into<String>) -> EventRecord {
    EventRecord {
        seq,
        kind: EventKind::Status,
        data: data.into(),
    }
}

/// What a claim sets (its one argument: `started_at`); the attempt it charges
/// is `RETURNING attempts`. Only from `queued` (the caller's WHERE).
pub const CLAIM_SET: &str = "status = 'running', started_at = ?, attempts = attempts + 1, stage = NULL, stage_fraction = 0, fraction = 0";

/// What a requeue resets (no arguments). Only from `running`.
pub const REQUEUE_SET: &str =
    "status = 'queued', started_at = NULL, stage = NULL, stage_fraction = 0, fraction = 0";

/// A requeued attempt's partial events: all but its `status` ones (one
/// argument: the job id).
pub const DROP_PARTIAL: &str = "DELETE FROM events WHERE job_id = ? AND kind <> 'status'";

/// The finished statuses, as a SQL list.
pub const TERMINAL: &str = "('succeeded', 'failed', 'canceled')";

/// What an end sets (arguments: to, result, error, finished_at); the
/// caller's WHERE names the status it leaves.
pub const FINISH_SET: &str = "status = ?, result = ?, error = ?, finished_at = ?";

/// Retention's order of deletion: the jobs past the age limit (oldest
/// first), then those beyond the newest `keep_max` (`beyond`, newest first
/// as selected), oldest first and each once.
pub fn keep_max(mut by_age: Vec<String>, beyond: Vec<String>) -> Vec<String> {
    for id in beyond.into_iter().rev() {
        if !by_age.contains(&id) {
            by_age.push(id);
        }
    }
    by_age
}

/// After retention: a sweep goes with the last of its children.
pub const PRUNE_SWEEPS: [&str; 2] = [
    "DELETE FROM sweep_jobs WHERE sweep_id NOT IN \
     (SELECT sj.sweep_id FROM sweep_jobs sj JOIN jobs j ON j.id = sj.job_id)",
    "DELETE FROM sweeps WHERE id NOT IN (SELECT sweep_id FROM sweep_jobs)",
];

/// (status, count) rows as every status with its count, none left out.
pub fn counts(rows: &[(String, i64)]) -> Vec<(Status, u64)> {
    Status::ALL
        .iter()
        .map(|s| {
            let n = rows
                .iter()
                .find(|(n, _)| n == s.as_str())
                .map_or(0, |r| r.1);
            (*s, n as u64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keep_max_takes_the_aged_first_then_the_oldest_beyond_each_once() {
        let by_age = vec!["a".to_string(), "b".to_string()];
        // selected newest first
        let beyond = vec!["d".to_string(), "b".to_string(), "c".to_string()];
        assert_eq!(keep_max(by_age, beyond), ["a", "b", "c", "d"]);
    }

    #[test]
    fn counts_name_every_status() {
        let c = counts(&[("running".into(), 2), ("queued".into(), 5)]);
        assert_eq!(c.len(), Status::ALL.len());
        assert!(c.contains(&(Status::Queued, 5)) && c.contains(&(Status::Failed, 0)));
    }
}
