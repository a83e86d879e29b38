//! The job service's core, independent of HTTP: the durable store (`store.rs`),
//! live event fan-out to subscribers (`hub.rs`), uploaded inputs' files
//! (`inputs.rs`), and the scheduler with its worker
//! pool (`scheduler.rs`) that runs jobs through the physics library on blocking
//! threads (`worker.rs`).

pub mod disk;
pub mod event;
pub mod frames;
pub mod health;
pub mod hub;
pub mod inputs;
pub mod outage;
pub mod scheduler;
pub mod stop;
pub mod store;
pub mod sweep;
pub mod worker;

/// The error body of a job the service failed (not the library):
/// `{"error": {"code", "stage"?, "message"}}`. Codes: `internal` (a panic),
/// `timeout`, `attempts_exhausted`, `store`; a job the disk stopped has the
/// disk's code (`storage_full`, `storage_unavailable`: `crate::error::Storage`).
pub fn failure(code: &str, stage: &str, message: &str) -> serde_json::Value {
    let mut e = serde_json::json!({"code": code, "message": message});
    if !stage.is_empty() {
        e["stage"] = stage.into();
    }
    serde_json::json!({ "error": e })
}

/// Unix milliseconds now.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// RFC 3339 text of a Unix-millisecond time.
pub fn rfc3339(ms: i64) -> String {
    let t = std::time::UNIX_EPOCH + std::time::Duration::from_millis(ms.max(0) as u64);
    humantime::format_rfc3339_millis(t).to_string()
}
