//! `GET /jobs/{id}/spec`: the job as it was submitted, byte for byte, so that
//! a client (the dashboard's "rerun" button) can change it and submit it
//! again. Tagged with an `ETag` (a job's spec never changes).

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;

use crate::http::error::ApiError;
use crate::http::jobs::record;
use crate::http::responses::ErrorResponse;
use crate::http::AppState;

/// The job as submitted (the `Job` schema, api/job.schema.json), exactly the
/// bytes `POST /jobs` took, or a sweep's child as the sweep made it.
#[utoipa::path(get, path = "/jobs/{id}/spec", operation_id = "get_job_spec", tag = "jobs",
    params(crate::http::openapi::JobId, crate::http::openapi::IfNoneMatch),
    responses(
        (status = 200, description = "The job as submitted", body = Object,
            headers(("ETag" = String, description = "A weak tag of the body"))),
        (status = 304, response = crate::http::openapi::NotModified),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, description = "No such job (`not_found`)", body = ErrorResponse),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn spec(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let job = record(&st, &id).await?;
    Ok(crate::http::cache::tagged(
        &headers,
        job.spec.into_bytes(),
        "application/json",
    ))
}
