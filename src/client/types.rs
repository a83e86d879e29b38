//! What the service answers, as the client reads it: jobs, pages, events and
//! errors. Results are the library's own [`JobResult`] and [`SceneResult`].

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::pipeline::JobResult;
use crate::scenes::SceneResult;

/// A job's status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Canceled,
}

impl JobStatus {
    pub fn as_str(&self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Canceled => "canceled",
        }
    }

    /// `succeeded`, `failed` or `canceled`: the job will not change again.
    pub fn is_terminal(&self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Canceled
        )
    }
}

impl fmt::Display for JobStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The service's error object: the `error` of `{"error": {...}}`, in an
/// error response or a failed job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorBody {
    /// Machine-readable: `invalid_job`, `job_too_big`, `not_found`,
    /// `queue_full`, `timeout`, ...
    pub code: String,
    pub message: String,
    /// The offending field's dotted path (`network.spacing`), or `body`,
    /// `content-type`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// A refused job: `schema`, `semantic` or `limit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraint: Option<String>,
    /// `job_too_big`: the estimate over the limit, and the limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    /// A failed job: the stage it was in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage: Option<String>,
    /// `internal`: the request id the server logged the details under.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request_id: Option<String>,
    /// Any other member.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl fmt::Display for ErrorBody {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.field {
            Some(field) => write!(f, "{}: {}: {}", self.code, field, self.message),
            None => write!(f, "{}: {}", self.code, self.message),
        }
    }
}

/// `{"error": {...}}`.
#[derive(Debug, Clone, Deserialize)]
pub(crate) struct ErrorEnvelope {
    pub error: ErrorBody,
}

/// How far a job is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobProgress {
    /// The current stage (`build`, `calibrate`, `scene:uniaxial`...).
    pub stage: Option<String>,
    /// Fraction of the current stage done, in [0, 1].
    pub stage_fraction: f64,
    /// Fraction of the whole job done, in [0, 1].
    pub fraction: f64,
    /// Seconds left at the pace so far (running jobs with a pace only).
    pub eta_seconds: Option<f64>,
}

/// A job as `GET /jobs/{id}` reports it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JobView {
    pub id: String,
    /// The job's `name`, if it had one.
    pub name: Option<String>,
    pub status: JobStatus,
    /// RFC 3339 UTC.
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Starts charged to the job.
    pub attempts: i64,
    pub progress: JobProgress,
    /// The result, once the job succeeded (not in a list's page).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result: Option<Box<JobResult>>,
    /// Why the job failed or was canceled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorBody>,
}

/// A page of `GET /jobs`, newest first.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JobPage {
    /// The jobs of this page, without their results.
    pub jobs: Vec<JobView>,
    /// Jobs matching the filter, over all pages.
    pub total: u64,
    /// The `after` cursor of the next page; `None` on the last page.
    pub next: Option<String>,
}

/// The answer to a cancel: the job's status after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CancelReply {
    pub id: String,
    /// `canceled` (a queued job), `running` (it stops within about a second
    /// and ends `canceled`), or the status of a job that had already ended.
    pub status: JobStatus,
    pub message: String,
}

/// A submitted job.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submitted {
    pub id: String,
    /// A repeated Idempotency-Key answered the first job with this key.
    pub replayed: bool,
}

/// The filter and page of `GET /jobs`. Every field is optional.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ListQuery {
    /// Jobs in any of these states (all when empty).
    pub statuses: Vec<JobStatus>,
    /// Jobs whose name starts with this.
    pub name_prefix: Option<String>,
    /// Jobs created at or after / before these RFC 3339 times.
    pub created_after: Option<String>,
    pub created_before: Option<String>,
    /// Jobs per page, 1 to 500 (the server's default: 50).
    pub limit: Option<usize>,
    /// The `next` cursor of the previous page.
    pub after: Option<String>,
}

impl ListQuery {
    pub(crate) fn pairs(&self) -> Vec<(&'static str, String)> {
        let mut q = Vec::new();
        if !self.statuses.is_empty() {
            let s: Vec<&str> = self.statuses.iter().map(JobStatus::as_str).collect();
            q.push(("status", s.join(",")));
        }
        let opts = [
            ("name_prefix", &self.name_prefix),
            ("created_after", &self.created_after),
            ("created_before", &self.created_before),
            ("after", &self.after),
        ];
        for (k, v) in opts {
            if let Some(v) = v {
                q.push((k, v.clone()));
            }
        }
        if let Some(l) = self.limit {
            q.push(("limit", l.to_string()));
        }
        q
    }
}

/// A `status` event: every change of the job's status.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatusEvent {
    pub status: JobStatus,
    /// `running`: which start this is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attempt: Option<u32>,
    /// `queued` again after an interrupted run: why, and the starts so far.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attempts: Option<u32>,
    /// Any other member.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// A `progress` event (a few per second at most).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressEvent {
    /// `build`, `stats`, `calibrate`, `scene:uniaxial`, ...
    pub stage: String,
    /// Fraction of the stage done, and of the whole job, in [0, 1].
    pub stage_fraction: f64,
    pub fraction: f64,
    /// Seconds left at the pace so far; `None` until there is a pace.
    pub eta_seconds: Option<f64>,
    /// A solver's iteration and relative residual, while one runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iteration: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual: Option<f64>,
    /// The stage's named figures (a drying step's `step`, `broken`...; an
    /// ensemble's `member`, `members`, `scenes_done`).
    #[serde(flatten)]
    pub figures: BTreeMap<String, f64>,
}

/// A `scene` event: one scene done.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SceneEvent {
    /// The scene's place in the job, from 0.
    pub index: usize,
    pub result: SceneResult,
}

/// What an event says, by its kind.
#[derive(Debug, Clone)]
pub enum EventData {
    Status(StatusEvent),
    Progress(ProgressEvent),
    Scene(Box<SceneEvent>),
    /// The job's whole result, just before its `succeeded` status.
    Result(Box<JobResult>),
    /// Why the job failed, just before its `failed` status.
    Error(ErrorBody),
    /// An event of a kind this client does not know.
    Other {
        event: String,
        data: Value,
    },
}

/// One event of a job's log.
#[derive(Debug, Clone)]
pub struct Event {
    /// Its place in the job's log: increasing, never reused.
    pub id: u64,
    pub data: EventData,
}

impl Event {
    /// The event's kind as the stream names it: `status`, `progress`,
    /// `scene`, `result`, `error`, or another.
    pub fn kind(&self) -> &str {
        match &self.data {
            EventData::Status(_) => "status",
            EventData::Progress(_) => "progress",
            EventData::Scene(_) => "scene",
            EventData::Result(_) => "result",
            EventData::Error(_) => "error",
            EventData::Other { event, .. } => event,
        }
    }

    /// The status a `status` event announces.
    pub fn status(&self) -> Option<JobStatus> {
        match &self.data {
            EventData::Status(s) => Some(s.status),
            _ => None,
        }
    }

    /// The job's last event: its terminal status.
    pub fn is_terminal(&self) -> bool {
        self.status().is_some_and(|s| s.is_terminal())
    }

    /// The event's data as JSON, as the server sent it (up to the order of
    /// members).
    pub fn to_json(&self) -> Value {
        let v = match &self.data {
            EventData::Status(s) => serde_json::to_value(s),
            EventData::Progress(p) => serde_json::to_value(p),
            EventData::Scene(s) => serde_json::to_value(s),
            EventData::Result(r) => serde_json::to_value(r),
            EventData::Error(e) => Ok(serde_json::json!({ "error": e })),
            EventData::Other { data, .. } => Ok(data.clone()),
        };
        v.unwrap_or(Value::Null)
    }

    /// Read an event's data by its kind.
    pub(crate) fn parse(id: u64, event: &str, data: &str) -> serde_json::Result<Event> {
        let data = match event {
            "status" => EventData::Status(serde_json::from_str(data)?),
            "progress" => EventData::Progress(serde_json::from_str(data)?),
            "scene" => EventData::Scene(serde_json::from_str(data)?),
            "result" => EventData::Result(serde_json::from_str(data)?),
            "error" => EventData::Error(serde_json::from_str::<ErrorEnvelope>(data)?.error),
            other => EventData::Other {
                event: other.to_string(),
                data: serde_json::from_str(data)?,
            },
        };
        Ok(Event { id, data })
    }
}

/// How a job ended, as its event stream told it.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub id: String,
    /// `succeeded`, `failed` or `canceled`.
    pub status: JobStatus,
    /// The result, when the job succeeded (and the stream carried its
    /// `result` event: it does unless followed from after it).
    pub result: Option<Box<JobResult>>,
    /// Why it failed.
    pub error: Option<ErrorBody>,
    /// The id of the terminal event.
    pub last_event_id: u64,
}

impl Outcome {
    /// The result of a job that succeeded, else [`crate::client::Error::Job`].
    pub fn into_result(self) -> crate::client::Result<JobResult> {
        match (self.status, self.result) {
            (JobStatus::Succeeded, Some(r)) => Ok(*r),
            (JobStatus::Succeeded, None) => Err(crate::client::Error::Protocol(format!(
                "job {} succeeded but its stream held no result event",
                self.id
            ))),
            (status, _) => Err(crate::client::Error::Job {
                id: self.id,
                status,
                error: self.error.map(Box::new),
            }),
        }
    }
}
