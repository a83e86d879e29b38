//! The one HTTP error type: every failure becomes a status and a JSON body
//! `{"error": {"code", "message", "field"?...}}`.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::json;

use crate::error::Error;
use crate::service::scheduler::Refusal;

#[derive(Debug)]
pub enum ApiError {
    Job(Error),
    NotFound(String),
    BadRequest(String),
    TooLarge(usize),
    QueueFull,
    ShuttingDown,
    Internal(String),
}

impl From<Refusal> for ApiError {
    fn from(r: Refusal) -> Self {
        match r {
            Refusal::Job(e) => ApiError::Job(e),
            Refusal::QueueFull => ApiError::QueueFull,
            Refusal::ShuttingDown => ApiError::ShuttingDown,
            Refusal::Store(e) => ApiError::Internal(e.to_string()),
            // answered by http::jobs::create itself (422 idempotency_key_reused)
            Refusal::KeyReused(first) => ApiError::BadRequest(format!(
                "this Idempotency-Key was used for job {first} with a different body"
            )),
        }
    }
}

impl From<Error> for ApiError {
    fn from(e: Error) -> Self {
        match e {
            Error::Failed { .. } => ApiError::Internal(e.to_string()),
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
            ApiError::Internal(m) => (
                StatusCode::INTERNAL_SERVER_ERROR,
                json!({"error": {"code": "internal", "message": m}}),
            ),
        };
        let mut resp = (status, axum::Json(body)).into_response();
        if matches!(self, ApiError::QueueFull | ApiError::ShuttingDown) {
            resp.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from_static("5"));
        }
        resp
    }
}
