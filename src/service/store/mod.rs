//! The job store: jobs, their event logs and results, behind a small trait with
//! two implementations: the embedded SQLite of one instance (`sqlite.rs`), and
//! PostgreSQL (`postgres/`), whose queue several instances share (claims
//! with `FOR UPDATE SKIP LOCKED`, leases renewed by heartbeats, events
//! announced with LISTEN/NOTIFY). The SQL both speak is written once
//! (`sql/`); how a store's jobs reach the workers is its [`Dispatch`], and
//! tests/store.rs holds both to one conformance suite. Knows nothing of
//! physics or HTTP. All methods are short and synchronous
//! (blocking): callers on the async runtime run them on blocking threads. Every
//! state change is conditional on the state it leaves, so two racing changes
//! cannot both apply.

use serde::Serialize;

use crate::error::Result;
pub use crate::job::limits::{Limits, Needs};
pub use crate::service::event::{EventKind, EventRecord};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Hash, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Queued,
    Running,
    Succeeded,
    Failed,
    Canceled,
}

impl Status {
    pub const ALL: [Status; 5] = [
        Status::Queued,
        Status::Running,
        Status::Succeeded,
        Status::Failed,
        Status::Canceled,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Queued => "queued",
            Status::Running => "running",
            Status::Succeeded => "succeeded",
            Status::Failed => "failed",
            Status::Canceled => "canceled",
        }
    }

    pub fn parse(s: &str) -> Option<Status> {
        Status::ALL.iter().copied().find(|x| x.as_str() == s)
    }

    pub fn is_terminal(&self) -> bool {
        matches!(self, Status::Succeeded | Status::Failed | Status::Canceled)
    }
}

/// One job as stored. Times are Unix milliseconds.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    pub id: String,
    pub name: Option<String>,
    pub status: Status,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    /// The job as submitted (JSON).
    pub spec: String,
    pub stage: Option<String>,
    /// Fraction of the current stage done.
    pub stage_fraction: f64,
    /// Fraction of the whole job done, across stages.
    pub fraction: f64,
    /// Result JSON when succeeded (not loaded by `list`).
    pub result: Option<String>,
    /// Error JSON when failed.
    pub error: Option<String>,
    /// Attempts charged: each start counts before the job runs.
    pub attempts: i64,
    /// The client's `Idempotency-Key`, if it sent one.
    pub idempotency_key: Option<String>,
    /// The plan admitted at submission, in its stored form (None for jobs
    /// stored before plans were; not loaded by `list`).
    pub plan: Option<String>,
    /// The smallest limits the job needs: an instance claims it only if they
    /// fit its own (None: any instance may, as for jobs stored before).
    pub needs: Option<Needs>,
}

impl JobRecord {
    /// A new queued job.
    pub fn queued(
        id: String,
        name: Option<String>,
        spec: String,
        key: Option<String>,
        plan: Option<String>,
        needs: Option<Needs>,
    ) -> Self {
        JobRecord {
            id,
            name,
            status: Status::Queued,
            created_at: crate::service::now_ms(),
            started_at: None,
            finished_at: None,
            spec,
            stage: None,
            stage_fraction: 0.0,
            fraction: 0.0,
            result: None,
            error: None,
            attempts: 0,
            idempotency_key: key,
            plan,
            needs,
        }
    }
}

/// Which jobs `list` returns; every filter is optional.
#[derive(Debug, Clone, Default)]
pub struct ListFilter {
    /// Any of these statuses (empty: all).
    pub statuses: Vec<Status>,
    pub name_prefix: Option<String>,
    /// Created at or after (Unix ms).
    pub created_after: Option<i64>,
    /// Created before (Unix ms).
    pub created_before: Option<i64>,
    pub limit: usize,
    /// The id of the last job of the previous page.
    pub after: Option<String>,
}

/// A page of jobs, newest first, and the size of the whole filtered set.
#[derive(Debug, Clone)]
pub struct JobPage {
    pub jobs: Vec<JobRecord>,
    pub total: u64,
}

/// What `insert` did.
#[derive(Debug, Clone, PartialEq)]
pub enum Inserted {
    /// Stored, with its first event (`queued`).
    New(EventRecord),
    /// A job with the same idempotency key was already stored: that one.
    Existing(Box<JobRecord>),
}

/// What `delete` did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Deleted {
    Gone,
    NotFound,
    /// Not finished: refused.
    NotFinished(Status),
}

/// An uploaded input as stored (the content itself is a file beside the
/// artifacts, named by its digest). Times are Unix milliseconds.
#[derive(Debug, Clone, PartialEq)]
pub struct InputRecord {
    /// `sha256:<hex>` of the content.
    pub id: String,
    /// The content's size in bytes.
    pub size: u64,
    /// What reading and checking it found (JSON: format, triangles,
    /// groups, bounds, volume).
    pub summary: String,
    pub created_at: i64,
    /// When it was last uploaded: retention counts from here.
    pub used_at: i64,
}

/// What `put_input` did.
#[derive(Debug, Clone, PartialEq)]
pub enum InputPut {
    /// Stored.
    New,
    /// The same content was stored before: that record, its `used_at` now
    /// renewed.
    Existing(InputRecord),
}

/// What `delete_input` did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum InputDeleted {
    Gone,
    NotFound,
    /// Queued or running jobs refer to it (their ids, oldest first, at most
    /// [`INPUT_USERS_SHOWN`]): refused.
    InUse(Vec<String>),
}

/// How many of the jobs holding an input a refused delete names.
pub const INPUT_USERS_SHOWN: usize = 10;

/// A job left `running` by a process that stopped without finishing it.
#[derive(Debug, Clone, PartialEq)]
pub struct Interrupted {
    pub id: String,
    pub attempts: i64,
}

/// A sweep as stored: the request, and its children in order, each a job
/// with the values of the swept parameters (a JSON object).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRecord {
    pub id: String,
    pub name: Option<String>,
    pub created_at: i64,
    /// The sweep as submitted (JSON).
    pub spec: String,
    /// (job id, parameter values), in the sweep's order.
    pub children: Vec<(String, String)>,
    /// The client's `Idempotency-Key`, if it sent one.
    pub idempotency_key: Option<String>,
}

/// What `insert_sweep` did.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepInserted {
    /// Stored, with the children's first events (`queued`).
    New(Vec<EventRecord>),
    /// A sweep with the same idempotency key was already stored: that one
    /// (nothing of this one was).
    Existing(SweepRecord),
}

/// A job claimed from a shared queue: its id, its spec, stored plan and
/// needs, and the `status` {running, attempt} event.
#[derive(Debug, Clone, PartialEq)]
pub struct Claimed {
    pub id: String,
    pub spec: String,
    pub plan: Option<String>,
    pub needs: Option<Needs>,
    pub event: EventRecord,
}

/// A queued job as [`JobStore::queued`] hands it back at recovery.
#[derive(Debug, Clone, PartialEq)]
pub struct QueuedJob {
    pub id: String,
    pub spec: String,
    pub plan: Option<String>,
    pub needs: Option<Needs>,
}

/// A running instance of the service, as the store last saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// Its name (a shared store's `owner` of the jobs it runs).
    pub id: String,
    /// What it admits and claims.
    pub limits: Limits,
    /// When it last registered (Unix ms, by the store's clock).
    pub seen_at: i64,
}

/// One of this instance's running jobs after a heartbeat renewed its lease,
/// and whether a cancel was asked for it (on any instance).
#[derive(Debug, Clone, PartialEq)]
pub struct Lease {
    pub id: String,
    pub cancel: bool,
}

/// What a shared store's notifications announce, from any instance.
#[derive(Debug, Clone, PartialEq)]
pub enum Wake {
    /// A job was queued or put back in the queue: there is work to claim.
    Queue,
    /// Events were appended to this job's log.
    Events(String),
}

/// How an expired job is taken back ([`JobStore::reap`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Reaping<'a> {
    /// The `status` {queued, reason, attempts} event, logged first.
    pub queued: &'a str,
    /// With its attempts used up: the error body it fails with (then an
    /// `error` and a `failed` status event follow); else it is queued again.
    pub fail: Option<&'a str>,
}

/// How a store's queued jobs reach a worker: what the scheduler does at
/// start, where it counts and keeps the queue, and how its workers take jobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dispatch {
    /// The store is one instance's: the scheduler recovers the jobs a
    /// previous process left ([`JobStore::interrupted`], [`JobStore::queued`])
    /// and queues admitted jobs in memory, where it counts them.
    Memory,
    /// Several instances share the store: the queue is the store's queued
    /// jobs, counted there; a free worker claims the oldest
    /// ([`JobStore::claim_next`]), leased and renewed by the heartbeat;
    /// expired leases are reaped.
    Claim,
}

pub trait JobStore: Send + Sync {
    /// Insert a new queued job with its `queued` status event; durable when this
    /// returns. A job whose idempotency key is taken is not inserted.
    fn insert(&self, job: &JobRecord) -> Result<Inserted>;
    fn get(&self, id: &str) -> Result<Option<JobRecord>>;
    /// Newest first, without results.
    fn list(&self, filter: &ListFilter) -> Result<JobPage>;
    /// `queued -> running` if still queued: charges the attempt and appends
    /// the `status` {running, attempt} event, in one commit (a crash leaves
    /// both or neither), and returns that event; None if the job is no longer
    /// queued.
    fn claim(&self, id: &str, now: i64) -> Result<Option<EventRecord>>;
    fn progress(&self, id: &str, stage: &str, stage_fraction: f64, fraction: f64) -> Result<()>;
    /// `from -> to` (a terminal status) if the job is still `from`, with its
    /// result or error, appending `events` (ending with the terminal status
    /// event) in the same transaction. Returns the stored events, or None if the
    /// job was not `from`, or `from` is itself an end (nothing changed: a job
    /// ends once).
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        id: &str,
        from: Status,
        to: Status,
        result: Option<&str>,
        error: Option<&str>,
        now: i64,
        events: &[(EventKind, String)],
    ) -> Result<Option<Vec<EventRecord>>>;
    /// `running -> queued`: the attempt's partial events are dropped, and
    /// `event` (a `queued` status) appended. A graceful shutdown refunds the
    /// attempt (`refund`); recovery after a crash keeps it charged.
    fn requeue(&self, id: &str, event: &str, refund: bool) -> Result<Option<EventRecord>>;
    /// Append to the job's event log; returns the event's seq.
    fn append_event(&self, id: &str, kind: EventKind, data: &str) -> Result<u64>;
    /// At most `limit` events after `after`, in order.
    fn events_after(&self, id: &str, after: u64, limit: usize) -> Result<Vec<EventRecord>>;
    /// Jobs left running by a previous process.
    fn interrupted(&self) -> Result<Vec<Interrupted>>;
    /// Queued jobs with their stored plans and needs, oldest first.
    fn queued(&self) -> Result<Vec<QueuedJob>>;
    /// Remove a finished job and its events.
    fn delete(&self, id: &str) -> Result<Deleted>;
    /// Remove finished jobs that finished before `finished_before` or beyond the
    /// newest `keep_max`; returns their ids.
    fn prune(&self, finished_before: Option<i64>, keep_max: Option<usize>) -> Result<Vec<String>>;
    fn count_by_status(&self) -> Result<Vec<(Status, u64)>>;

    /// Insert a sweep with its children (`jobs`, queued, each with its
    /// `queued` event), all in one commit; returns the children's events. A
    /// sweep whose idempotency key is taken is not inserted.
    fn insert_sweep(&self, sweep: &SweepRecord, jobs: &[JobRecord]) -> Result<SweepInserted>;
    fn get_sweep(&self, id: &str) -> Result<Option<SweepRecord>>;
    /// Remove a sweep's record (its children are deleted as jobs first);
    /// false if there was none.
    fn delete_sweep(&self, id: &str) -> Result<bool>;
    /// Store an uploaded input's record, unless one with its id is stored:
    /// then renew that one's `used_at` (to `input.used_at`) and return it.
    fn put_input(&self, input: &InputRecord) -> Result<InputPut>;
    fn get_input(&self, id: &str) -> Result<Option<InputRecord>>;
    /// Remove an input's record, unless a queued or running job refers to
    /// it (names its id anywhere in its spec).
    fn delete_input(&self, id: &str) -> Result<InputDeleted>;
    /// Retention: remove the records of inputs last uploaded before
    /// `used_before` that no stored job refers to; returns their ids.
    fn prune_inputs(&self, used_before: i64) -> Result<Vec<String>>;
    /// Jobs waiting in the queue.
    fn count_queued(&self) -> Result<u64> {
        Ok(self
            .count_by_status()?
            .into_iter()
            .find(|(s, _)| *s == Status::Queued)
            .map_or(0, |(_, n)| n))
    }

    // A shared queue (several instances on one database). The embedded store
    // is one instance's: it keeps the defaults, and its scheduler queues in
    // memory and recovers at start instead.

    /// How this store's queued jobs reach a worker (see [`Dispatch`]).
    fn dispatch(&self) -> Dispatch {
        Dispatch::Memory
    }
    /// Claim the oldest queued job for this instance (charging the attempt,
    /// with its `running` event, in one commit), on a shared store leased
    /// until a heartbeat renews it; None when nothing is queued. Two
    /// claimers never both get one job. Only a job whose needs fit `limits`
    /// (this instance's) is taken; the others are passed over, and a job
    /// without needs fits any.
    fn claim_next(&self, _now: i64, _limits: &Limits) -> Result<Option<Claimed>> {
        Ok(None)
    }
    /// Renew the leases of `held`, the jobs this instance runs (a job it
    /// owns but no longer runs, e.g. whose end could not be stored, is left to
    /// expire); returns those it still owns.
    fn heartbeat(&self, _held: &[String]) -> Result<Vec<Lease>> {
        Ok(Vec::new())
    }
    /// Running jobs whose lease ran out (by the database's clock), but for
    /// `held`, the ones this instance runs.
    fn expired(&self, _held: &[String]) -> Result<Vec<Interrupted>> {
        Ok(Vec::new())
    }
    /// Take back a job whose lease ran out, if it still has: its partial
    /// events dropped, the attempt kept charged, queued again or failed (see
    /// [`Reaping`]); canceled instead if a cancel was asked for it. Returns
    /// the events logged, or None if it was not expired.
    fn reap(&self, _id: &str, _now: i64, _how: &Reaping) -> Result<Option<Vec<EventRecord>>> {
        Ok(None)
    }
    /// Ask whichever instance runs the job to cancel it; false if it is not
    /// running, or if every running job is this process's (its stop flag
    /// carries the cancel).
    fn request_cancel(&self, _id: &str) -> Result<bool> {
        Ok(false)
    }
    /// Record this instance as running, with the limits it admits and claims
    /// by: at start and on every heartbeat. On a shared store the others see
    /// it for a lease after.
    fn register(&self, _limits: &Limits) -> Result<()> {
        Ok(())
    }
    /// This instance stops: it is no longer listed.
    fn retire(&self) -> Result<()> {
        Ok(())
    }
    /// The running instances: those registered within a lease (an embedded
    /// store's one instance once it registered), by id.
    fn instances(&self) -> Result<Vec<Instance>> {
        Ok(Vec::new())
    }
    /// The running instances whose limits fit `needs`: none means a job
    /// with these needs waits, and `needs` says why.
    fn admitting(&self, needs: &Needs) -> Result<Vec<Instance>> {
        Ok(self
            .instances()?
            .into_iter()
            .filter(|i| i.limits.fits(needs).is_ok())
            .collect())
    }
    /// Whether the store answers now, within `timeout` (the health check).
    /// A store inside this process (SQLite's file) has no server to ask: it
    /// answers as long as its calls do, and the health check reads those.
    fn ping(&self, _timeout: std::time::Duration) -> Result<()> {
        Ok(())
    }
    /// The store's notifications, from every instance: queued work, and
    /// grown event logs, which followers then read again. None when every
    /// event of the store's jobs is published in this process's hub.
    fn wakes(&self) -> Option<tokio::sync::broadcast::Receiver<Wake>> {
        None
    }
}

mod postgres;
mod sql;
mod sqlite;
mod unavailable;
mod watched;

pub use postgres::PgStore;
pub use sqlite::SqliteStore;
pub use unavailable::{is_unavailable, unavailable, UNAVAILABLE};
pub use watched::{Recently, Watched, OPERATIONS, SLOW, WINDOW};
