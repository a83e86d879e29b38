//! The one HTTP error type: every failure becomes a status and a JSON body
//! `{"error": {"code", "message", "field"?...}}`. Internal errors are logged in
//! full and answered with a generic message and the request id, so that no file
//! path, SQL text or other server detail reaches a client.

use std::any::Any;

use axum::extract::Request;
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde_json::json;

use crate::error::{Error, Storage};
use crate::service::disk::{Refused, Shortfall};
use crate::service::scheduler::Refusal;

#[derive(Debug)]
pub enum ApiError {
    Job(Error),
    NotFound(String),
    BadRequest(String),
    TooLarge(usize),
    QueueFull,
    ShuttingDown,
    /// No valid bearer token; `presented` tells a wrong token from none.
    Unauthorized {
        presented: bool,
    },
    /// POST /jobs without `Content-Type: application/json`; holds what came.
    UnsupportedMediaType(Option<String>),
    /// The request (or its body) did not arrive in time.
    Timeout(String),
    /// An `Idempotency-Key` used before with another body: `first` is the
    /// id of the job or sweep (`submitted`) it was used for.
    KeyReused {
        submitted: &'static str,
        first: String,
    },
    /// POST /inputs neither as `application/octet-stream` nor `model/*`;
    /// holds what came.
    UnsupportedInputType(Option<String>),
    /// An upload that is not a mesh msm can use: why.
    InvalidInput(String),
    /// An input that queued or running jobs (some of their ids) refer to.
    InputInUse {
        id: String,
        jobs: Vec<String>,
    },
    /// A `Range` that is not one byte range within a file of `size` bytes.
    RangeNotSatisfiable {
        size: u64,
    },
    /// The job's artifacts would not fit on the disk (507 `storage_full`).
    NoSpace(Shortfall),
    /// The disk refused a write: full (507 `storage_full`) or not writable
    /// (503 `storage_unavailable`).
    Storage(Storage),
    /// The store cannot be reached now (503 `store_unavailable` with
    /// `Retry-After`): the detail is logged, never sent.
    StoreUnavailable(String),
    /// A server-side failure: the detail is logged, never sent.
    Internal(String),
}

/// The detail of an internal error, handed from the response to [`conceal`].
#[derive(Clone)]
struct InternalDetail(String);

const INTERNAL_MESSAGE: &str = "internal error; the server log has the details";

/// The seconds a client is asked to wait when the store cannot be reached.
pub const STORE_RETRY_AFTER: u64 = 2;

impl ApiError {
    /// The refusal of a submitted `submitted` (`job` or `sweep`, which a
    /// reused key's answer names).
    pub fn refused(r: Refusal, submitted: &'static str) -> Self {
        match r {
            Refusal::Job(e) => ApiError::Job(e),
            Refusal::QueueFull => ApiError::QueueFull,
            Refusal::ShuttingDown => ApiError::ShuttingDown,
            Refusal::Store(e) => e.into(),
            Refusal::Disk(Refused::Short(s)) => ApiError::NoSpace(s),
            Refusal::Disk(Refused::Unwritable(why)) => ApiError::Storage(why),
            Refusal::KeyReused(first) => ApiError::KeyReused { submitted, first },
        }
    }
}

impl From<Refusal> for ApiError {
    /// A job's refusal (a sweep's is [`ApiError::refused`] with `sweep`).
    fn from(r: Refusal) -> Self {
        ApiError::refused(r, "job")
    }
}

impl From<Error> for ApiError {
    fn from(e: Error) -> Self {
        match e {
            e if crate::service::store::is_unavailable(&e) => {
                ApiError::StoreUnavailable(e.message())
            }
            Error::Failed { .. } => ApiError::Internal(e.to_string()),
            Error::Storage { storage, .. } => {
                tracing::error!("the disk refused a write: {e}");
                ApiError::Storage(storage)
            }
            other => ApiError::Job(other),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, body) = match &self {
            ApiError::Job(e) => {
                let status = match e {
                    Error::Malformed { .. } => StatusCode::BAD_REQUEST,
                    _ => StatusCode::UNPROCESSABLE_ENTITY,
                };
                (status, e.to_json())
            }
            ApiError::NotFound(what) => (
                StatusCode::NOT_FOUND,
                json!({"error": {"code": "not_found", "message": what}}),
            ),
            ApiError::BadRequest(m) => (
                StatusCode::BAD_REQUEST,
                json!({"error": {"code": "bad_request", "message": m}}),
            ),
            ApiError::TooLarge(limit) => (
                StatusCode::PAYLOAD_TOO_LARGE,
                json!({"error": {"code": "body_too_large", "field": "body",
                    "message": format!("the request body is over the limit of {limit} bytes"), "limit": limit}}),
            ),
            ApiError::QueueFull => (
                StatusCode::SERVICE_UNAVAILABLE,
                json!({"error": {"code": "queue_full", "message": "the job queue is full; retry later"}}),
            ),
            ApiError::ShuttingDown => (
                StatusCode::SERVICE_UNAVAILABLE,
                json!({"error": {"code": "shutting_down", "message": "the server is shutting down"}}),
            ),
            ApiError::Unauthorized { presented } => (
                StatusCode::UNAUTHORIZED,
                json!({"error": {"code": "unauthorized", "message": if *presented {
                    "the bearer token is not valid"
                } else {
                    "this endpoint needs the header Authorization: Bearer <token>"
                }}}),
            ),
            ApiError::UnsupportedMediaType(got) => (
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                json!({"error": {"code": "unsupported_media_type", "field": "content-type",
                "message": match got {
                    Some(t) => format!("a job must be sent as Content-Type: application/json, not {t}"),
                    None => "a job must be sent with Content-Type: application/json".into(),
                }}}),
            ),
            ApiError::UnsupportedInputType(got) => (
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                json!({"error": {"code": "unsupported_media_type", "field": "content-type",
                "message": match got {
                    Some(t) => format!("an input must be sent as Content-Type: application/octet-stream or model/*, not {t}"),
                    None => "an input must be sent with Content-Type: application/octet-stream or model/*".into(),
                }}}),
            ),
            ApiError::InvalidInput(m) => (
                StatusCode::UNPROCESSABLE_ENTITY,
                json!({"error": {"code": "invalid_input", "field": "body",
                    "message": format!("{m}; the input was not kept")}}),
            ),
            ApiError::InputInUse { id, jobs } => (
                StatusCode::CONFLICT,
                json!({"error": {"code": "input_in_use", "message": format!(
                    "input {id} is named by queued or running jobs ({}); cancel them or let them end, then delete it",
                    jobs.join(", ")), "jobs": jobs}}),
            ),
            ApiError::Timeout(m) => (
                StatusCode::REQUEST_TIMEOUT,
                json!({"error": {"code": "request_timeout", "message": m}}),
            ),
            ApiError::KeyReused { submitted, first } => (
                StatusCode::UNPROCESSABLE_ENTITY,
                json!({"error": {"code": "idempotency_key_reused", "message": format!(
                    "this Idempotency-Key was used for {submitted} {first} with a different body"
                )}}),
            ),
            ApiError::RangeNotSatisfiable { size } => (
                StatusCode::RANGE_NOT_SATISFIABLE,
                json!({"error": {"code": "range_not_satisfiable", "field": "range",
                    "message": format!("the Range header must ask for one byte range within the file's {size} bytes (bytes=START-END, bytes=START- or bytes=-LAST)")}}),
            ),
            ApiError::NoSpace(s) => (
                StatusCode::INSUFFICIENT_STORAGE,
                json!({"error": {"code": Storage::Full.code(), "message": s.message(),
                    "needed_bytes": s.needed_bytes, "free_bytes": s.free_bytes,
                    "reserve_bytes": s.reserve_bytes}}),
            ),
            ApiError::Storage(Storage::Full) => (
                StatusCode::INSUFFICIENT_STORAGE,
                json!({"error": {"code": Storage::Full.code(),
                    "message": "the server's disk is full: nothing could be stored; retry once space is freed"}}),
            ),
            ApiError::Storage(Storage::Unavailable) => (
                StatusCode::SERVICE_UNAVAILABLE,
                json!({"error": {"code": Storage::Unavailable.code(),
                    "message": "the server's data or artifacts directory cannot be written (read-only or not permitted); retry later"}}),
            ),
            ApiError::StoreUnavailable(_) => (
                StatusCode::SERVICE_UNAVAILABLE,
                json!({"error": {"code": "store_unavailable", "message": format!(
                    "the job store cannot be reached now; retry after {STORE_RETRY_AFTER} s"
                )}}),
            ),
            ApiError::Internal(_) => (
                StatusCode::INTERNAL_SERVER_ERROR,
                json!({"error": {"code": "internal", "message": INTERNAL_MESSAGE}}),
            ),
        };
        let mut resp = (status, axum::Json(body)).into_response();
        let headers = resp.headers_mut();
        match &self {
            ApiError::QueueFull
            | ApiError::ShuttingDown
            | ApiError::Storage(Storage::Unavailable) => {
                headers.insert(header::RETRY_AFTER, HeaderValue::from_static("5"));
            }
            ApiError::StoreUnavailable(detail) => {
                tracing::warn!("answered 503: the store cannot be reached: {detail}");
                headers.insert(header::RETRY_AFTER, HeaderValue::from(STORE_RETRY_AFTER));
            }
            ApiError::Unauthorized { presented } => {
                headers.insert(
                    header::WWW_AUTHENTICATE,
                    HeaderValue::from_static(if *presented {
                        "Bearer realm=\"msm\", error=\"invalid_token\""
                    } else {
                        "Bearer realm=\"msm\""
                    }),
                );
            }
            ApiError::UnsupportedMediaType(_) => {
                headers.insert("accept-post", HeaderValue::from_static("application/json"));
            }
            ApiError::UnsupportedInputType(_) => {
                headers.insert(
                    "accept-post",
                    HeaderValue::from_static("application/octet-stream, model/*"),
                );
            }
            ApiError::RangeNotSatisfiable { size } => {
                if let Ok(v) = HeaderValue::from_str(&format!("bytes */{size}")) {
                    headers.insert(header::CONTENT_RANGE, v);
                }
            }
            ApiError::Internal(detail) => {
                resp.extensions_mut().insert(InternalDetail(detail.clone()));
            }
            _ => {}
        }
        resp
    }
}

/// The request id that `SetRequestIdLayer` put on the request.
fn request_id(req: &Request) -> String {
    req.headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-")
        .to_string()
}

fn internal_response(request_id: &str) -> Response {
    (
        StatusCode::INTERNAL_SERVER_ERROR,
        axum::Json(
            json!({"error": {"code": "internal", "message": INTERNAL_MESSAGE,
            "request_id": request_id}}),
        ),
    )
        .into_response()
}

/// Middleware: an internal error is logged with its detail and request id, and
/// the client gets the generic body with that id (to quote when reporting it).
pub async fn conceal(req: Request, next: Next) -> Response {
    let id = request_id(&req);
    let resp = next.run(req).await;
    match resp.extensions().get::<InternalDetail>() {
        Some(InternalDetail(detail)) => {
            tracing::error!(request_id = %id, "internal error: {detail}");
            internal_response(&id)
        }
        None => resp,
    }
}

/// For `CatchPanicLayer`: a panicking handler becomes an internal error.
pub fn on_panic(payload: Box<dyn Any + Send + 'static>) -> Response {
    let detail = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("(no message)");
    ApiError::Internal(format!("handler panicked: {detail}")).into_response()
}
