//! A store that keeps a record of its own calls: how many failed, by
//! operation (`/metrics`' `msm_store_failures_total`), and the last failure
//! and the last slow call, which the health check reads within a short
//! window. Nothing here is sticky: a failure older than the window is
//! history (the counter and the log keep it), never a state.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::*;
use crate::error::Error;
use crate::service::worker::LEASE_LOST;

/// The operations counted, in the order `/metrics` lists them.
pub const OPERATIONS: [&str; 28] = [
    "insert",
    "get",
    "list",
    "claim",
    "progress",
    "finish",
    "requeue",
    "append_event",
    "events_after",
    "interrupted",
    "queued",
    "delete",
    "prune",
    "count_by_status",
    "insert_sweep",
    "get_sweep",
    "delete_sweep",
    "count_queued",
    "claim_next",
    "heartbeat",
    "expired",
    "reap",
    "request_cancel",
    "register",
    "retire",
    "instances",
    "admitting",
    "ping",
];

/// A call slower than this makes the store `degraded` for a window.
pub const SLOW: Duration = Duration::from_secs(1);
/// How long a failed or slow call counts as the store's present state.
pub const WINDOW: Duration = Duration::from_secs(5);

/// What the store's recent calls say, as of one moment.
#[derive(Debug, Clone, PartialEq)]
pub struct Recently {
    /// The last failed call within the window: its operation, how long ago,
    /// and its message.
    pub failed: Option<(&'static str, Duration, String)>,
    /// The slowest call within the window, if slower than [`SLOW`].
    pub slow: Option<(&'static str, Duration)>,
}

#[derive(Default)]
struct Recent {
    failed: Option<(Instant, &'static str, String)>,
    slow: Option<(Instant, &'static str, Duration)>,
}

/// The wrapper: forwards every call to the store it holds and records it.
pub struct Watched {
    inner: Arc<dyn JobStore>,
    failures: [AtomicU64; OPERATIONS.len()],
    recent: Mutex<Recent>,
}

impl Watched {
    pub fn new(inner: Arc<dyn JobStore>) -> Watched {
        Watched {
            inner,
            failures: std::array::from_fn(|_| AtomicU64::new(0)),
            recent: Mutex::new(Recent::default()),
        }
    }

    /// Failed calls since start, by operation (in [`OPERATIONS`] order).
    pub fn failures(&self) -> Vec<(&'static str, u64)> {
        OPERATIONS
            .iter()
            .zip(&self.failures)
            .map(|(op, n)| (*op, n.load(Ordering::Relaxed)))
            .collect()
    }

    /// The last failure and the slowest call within [`WINDOW`], if any.
    pub fn recent(&self) -> Recently {
        let r = self.recent.lock().unwrap_or_else(|p| p.into_inner());
        let now = Instant::now();
        let within = |t: &Instant| now.duration_since(*t) <= WINDOW;
        Recently {
            failed: r
                .failed
                .as_ref()
                .filter(|(t, _, _)| within(t))
                .map(|(t, op, m)| (*op, now.duration_since(*t), m.clone())),
            slow: r
                .slow
                .as_ref()
                .filter(|(t, _, _)| within(t))
                .map(|(_, op, d)| (*op, *d)),
        }
    }

    /// Call `f` as operation `op` and record how it went. A write refused
    /// because this instance lost a job's lease is no failure of the store.
    fn call<T>(&self, op: &'static str, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let t0 = Instant::now();
        let out = f();
        let took = t0.elapsed();
        let failed = match &out {
            Err(Error::Failed { stage, .. }) if stage == LEASE_LOST => None,
            Err(e) => Some(e.message()),
            Ok(_) => None,
        };
        if failed.is_some() || took > SLOW {
            let mut r = self.recent.lock().unwrap_or_else(|p| p.into_inner());
            let now = Instant::now();
            if let Some(m) = failed {
                let i = OPERATIONS.iter().position(|o| *o == op).unwrap_or(0);
                self.failures[i].fetch_add(1, Ordering::Relaxed);
                tracing::warn!(operation = op, "store call failed: {m}");
                r.failed = Some((now, op, m));
            }
            // the slowest of the window: a newer one replaces an older one
            // only if slower, or once the older one left the window
            let replace = match &r.slow {
                Some((t, _, d)) => took >= *d || now.duration_since(*t) > WINDOW,
                None => true,
            };
            if took > SLOW && replace {
                r.slow = Some((now, op, took));
            }
        }
        out
    }
}

impl JobStore for Watched {
    fn insert(&self, job: &JobRecord) -> Result<Inserted> {
        self.call("insert", || self.inner.insert(job))
    }
    fn get(&self, id: &str) -> Result<Option<JobRecord>> {
        self.call("get", || self.inner.get(id))
    }
    fn list(&self, filter: &ListFilter) -> Result<JobPage> {
        self.call("list", || self.inner.list(filter))
    }
    fn claim(&self, id: &str, now: i64) -> Result<Option<EventRecord>> {
        self.call("claim", || self.inner.claim(id, now))
    }
    fn progress(&self, id: &str, stage: &str, stage_fraction: f64, fraction: f64) -> Result<()> {
        self.call("progress", || {
            self.inner.progress(id, stage, stage_fraction, fraction)
        })
    }
    fn finish(
        &self,
        id: &str,
        from: Status,
        to: Status,
        result: Option<&str>,
        error: Option<&str>,
        now: i64,
        events: &[(EventKind, String)],
    ) -> Result<Option<Vec<EventRecord>>> {
        self.call("finish", || {
            self.inner.finish(id, from, to, result, error, now, events)
        })
    }
    fn requeue(&self, id: &str, event: &str, refund: bool) -> Result<Option<EventRecord>> {
        self.call("requeue", || self.inner.requeue(id, event, refund))
    }
    fn append_event(&self, id: &str, kind: EventKind, data: &str) -> Result<u64> {
        self.call("append_event", || self.inner.append_event(id, kind, data))
    }
    fn events_after(&self, id: &str, after: u64, limit: usize) -> Result<Vec<EventRecord>> {
        self.call("events_after", || self.inner.events_after(id, after, limit))
    }
    fn interrupted(&self) -> Result<Vec<Interrupted>> {
        self.call("interrupted", || self.inner.interrupted())
    }
    fn queued(&self) -> Result<Vec<QueuedJob>> {
        self.call("queued", || self.inner.queued())
    }
    fn delete(&self, id: &str) -> Result<Deleted> {
        self.call("delete", || self.inner.delete(id))
    }
    fn prune(&self, finished_before: Option<i64>, keep_max: Option<usize>) -> Result<Vec<String>> {
        self.call("prune", || self.inner.prune(finished_before, keep_max))
    }
    fn count_by_status(&self) -> Result<Vec<(Status, u64)>> {
        self.call("count_by_status", || self.inner.count_by_status())
    }
    fn insert_sweep(&self, sweep: &SweepRecord, jobs: &[JobRecord]) -> Result<SweepInserted> {
        self.call("insert_sweep", || self.inner.insert_sweep(sweep, jobs))
    }
    fn get_sweep(&self, id: &str) -> Result<Option<SweepRecord>> {
        self.call("get_sweep", || self.inner.get_sweep(id))
    }
    fn delete_sweep(&self, id: &str) -> Result<bool> {
        self.call("delete_sweep", || self.inner.delete_sweep(id))
    }
    fn put_input(&self, input: &InputRecord) -> Result<InputPut> {
        self.call("put_input", || self.inner.put_input(input))
    }
    fn get_input(&self, id: &str) -> Result<Option<InputRecord>> {
        self.call("get_input", || self.inner.get_input(id))
    }
    fn delete_input(&self, id: &str) -> Result<InputDeleted> {
        self.call("delete_input", || self.inner.delete_input(id))
    }
    fn prune_inputs(&self, used_before: i64) -> Result<Vec<String>> {
        self.call("prune_inputs", || self.inner.prune_inputs(used_before))
    }
    fn count_queued(&self) -> Result<u64> {
        self.call("count_queued", || self.inner.count_queued())
    }
    fn dispatch(&self) -> Dispatch {
        self.inner.dispatch()
    }
    fn claim_next(&self, now: i64, limits: &Limits) -> Result<Option<Claimed>> {
        self.call("claim_next", || self.inner.claim_next(now, limits))
    }
    fn heartbeat(&self, held: &[String]) -> Result<Vec<Lease>> {
        self.call("heartbeat", || self.inner.heartbeat(held))
    }
    fn expired(&self, held: &[String]) -> Result<Vec<Interrupted>> {
        self.call("expired", || self.inner.expired(held))
    }
    fn reap(&self, id: &str, now: i64, how: &Reaping) -> Result<Option<Vec<EventRecord>>> {
        self.call("reap", || self.inner.reap(id, now, how))
    }
    fn request_cancel(&self, id: &str) -> Result<bool> {
        self.call("request_cancel", || self.inner.request_cancel(id))
    }
    fn register(&self, limits: &Limits) -> Result<()> {
        self.call("register", || self.inner.register(limits))
    }
    fn retire(&self) -> Result<()> {
        self.call("retire", || self.inner.retire())
    }
    fn instances(&self) -> Result<Vec<Instance>> {
        self.call("instances", || self.inner.instances())
    }
    fn admitting(&self, needs: &Needs) -> Result<Vec<Instance>> {
        self.call("admitting", || self.inner.admitting(needs))
    }
    fn ping(&self, timeout: Duration) -> Result<()> {
        self.call("ping", || self.inner.ping(timeout))
    }
    fn wakes(&self) -> Option<tokio::sync::broadcast::Receiver<Wake>> {
        self.inner.wakes()
    }
}
