//! The client's errors: the service's own error answers, typed, and what can
//! go wrong on the way to it.

use std::fmt;
use std::time::Duration;

use crate::client::types::{ErrorBody, JobStatus};

/// An error answer of the service: its HTTP status and its body
/// `{"error": {"code", "message", "field"?, ...}}`.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    /// The HTTP status (400, 401, 404, 409, 413, 415, 422, 503, ...).
    pub status: u16,
    /// The error object. An answer that did not carry one (a proxy's page)
    /// gets the code `http_<status>` and the start of its text.
    pub body: Box<ErrorBody>,
    /// `Retry-After` (503: the queue is full or the server is stopping).
    pub retry_after: Option<Duration>,
}

impl ApiError {
    /// `invalid_job`, `job_too_big`, `not_found`, `job_not_finished`, ...
    pub fn code(&self) -> &str {
        &self.body.code
    }

    pub fn message(&self) -> &str {
        &self.body.message
    }

    /// The offending field's dotted path (`network.spacing`), if named.
    pub fn field(&self) -> Option<&str> {
        self.body.field.as_deref()
    }

    /// The job itself was refused (not JSON, invalid, too big, too large a
    /// body, not JSON's media type): retrying it unchanged cannot succeed.
    pub fn is_input_error(&self) -> bool {
        matches!(self.status, 400 | 413 | 415 | 422)
    }

    /// Worth retrying later: 408, 429 and the 5xx (a full queue, a stopping
    /// server).
    pub fn is_transient(&self) -> bool {
        matches!(self.status, 408 | 429) || self.status >= 500
    }
}

impl fmt::Display for ApiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "HTTP {}: {}", self.status, self.body)
    }
}

impl std::error::Error for ApiError {}

/// Everything a client call can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The service answered with an error.
    #[error("{0}")]
    Api(#[from] ApiError),
    /// The job ended without a result (`failed` or `canceled`), when its
    /// result was asked for.
    #[error("job {id} {status}{}", error.as_ref().map(|e| format!(": {e}")).unwrap_or_default())]
    Job {
        id: String,
        status: JobStatus,
        error: Option<Box<ErrorBody>>,
    },
    /// The job has not ended yet (its result was asked for).
    #[error("job {id} is {status}: it has no result yet")]
    Unfinished { id: String, status: JobStatus },
    /// The event stream broke and could not be resumed within the retries.
    #[error("the event stream of job {job} was lost after {attempts} attempts to resume (last event {last_event_id:?}): {cause}")]
    StreamLost {
        job: String,
        last_event_id: Option<u64>,
        attempts: u32,
        cause: Box<Error>,
    },
    /// Connecting, sending or reading failed.
    #[error("{0}")]
    Http(#[from] reqwest::Error),
    /// The answer was not what the API states (not JSON, a field missing).
    #[error("unexpected answer from the service: {0}")]
    Protocol(String),
    /// The base URL cannot take the request's path.
    #[error("invalid URL {url}: {message}")]
    Url { url: String, message: String },
    /// Writing a downloaded artifact.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Reading a file to upload.
    #[error("cannot read {}: {source}", path.display())]
    File {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
}

impl Error {
    /// The service's error answer, if this is one.
    pub fn api(&self) -> Option<&ApiError> {
        match self {
            Error::Api(e) => Some(e),
            _ => None,
        }
    }

    /// A transport failure or a transient answer (5xx, 408, 429): the same
    /// request may succeed later.
    pub fn is_transient(&self) -> bool {
        match self {
            Error::Api(e) => e.is_transient(),
            Error::Http(e) => !e.is_builder() && !e.is_redirect() && !e.is_decode(),
            _ => false,
        }
    }
}

/// The client's result type.
pub type Result<T> = std::result::Result<T, Error>;
