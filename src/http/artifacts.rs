//! Artifact downloads, streamed from the file whatever its size (tower-http's
//! `ServeFile`: 64 KiB reads): Content-Length, one byte range per request
//! (`Range: bytes=START-`, 206, to resume a download), HEAD, and gzip when the
//! client accepts it (the router's compression layer; text formats only, and
//! never a range).

use axum::extract::{Path, Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use tower::ServiceExt;
use tower_http::services::ServeFile;

use crate::http::error::ApiError;
use crate::http::jobs::require_job;
use crate::http::responses::{Binary, ErrorResponse};
use crate::http::AppState;

/// A file a scene wrote, in a format the job asked for (`artifacts`), with
/// its content type. The job's result lists them (`result.artifacts`, with
/// their sizes).
#[utoipa::path(get, path = "/jobs/{id}/artifacts/{name}", operation_id = "get_artifact", tag = "jobs",
    params(crate::http::openapi::JobId,
        ("name" = String, Path, description = "The artifact's file name, from the result's `artifacts`"),
        ("Range" = Option<String>, Header, description = "One byte range: `bytes=START-END`, `bytes=START-` (resume a download) or `bytes=-LAST`; a range in another unit is ignored")),
    responses(
        (status = 200, description = "The whole file (gzip-compressed on the way when the client sends \
            `Accept-Encoding: gzip` and the format is text; then without Content-Length)",
            headers(("Content-Length" = u64, description = "The file's size in bytes"),
                ("Accept-Ranges" = String, description = "`bytes`")),
            content(
                (String = "application/json"), (String = "text/csv"), (String = "image/svg+xml"),
                (String = "text/plain"), (Binary = "application/zip"), (Binary = "application/gzip"),
                (Binary = "application/octet-stream"), (Binary = "application/xml"),
                (Binary = "application/vnd.msm.view"))),
        (status = 206, description = "The range asked for, with the file's content type",
            headers(("Content-Range" = String, description = "`bytes START-END/SIZE`"),
                ("Content-Length" = u64, description = "The range's size in bytes")),
            content(
                (Binary = "application/json"), (Binary = "text/csv"), (Binary = "image/svg+xml"),
                (Binary = "text/plain"), (Binary = "application/zip"), (Binary = "application/gzip"),
                (Binary = "application/octet-stream"), (Binary = "application/xml"),
                (Binary = "application/vnd.msm.view"))),
        (status = 304, description = "Not modified since `If-Modified-Since`"),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, description = "No such job or artifact (`not_found`)", body = ErrorResponse),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 416, description = "The range is not within the file, is not a byte range, or asks for \
            several ranges (`range_not_satisfiable`)",
            headers(("Content-Range" = String, description = "`bytes */SIZE`")), body = ErrorResponse),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn artifact(
    State(st): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    req: Request,
) -> Result<Response, ApiError> {
    let safe = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            && !s.starts_with('.')
    };
    if !safe(&id) || !safe(&name) {
        return Err(ApiError::NotFound(format!("no artifact {name}")));
    }
    require_job(&st, &id).await?;
    let missing = || ApiError::NotFound(format!("job {id} has no artifact {name}"));
    let path = st.artifacts.join(&id).join(&name);
    let size = match tokio::fs::metadata(&path).await {
        Ok(m) if m.is_file() => m.len(),
        _ => return Err(missing()),
    };
    let ctype = crate::artifacts::content_type(&name);
    let mime: mime::Mime = ctype
        .parse()
        .map_err(|e| ApiError::Internal(format!("content type {ctype}: {e}")))?;
    let what = format!("artifact {name} of job {id}");
    let mut resp = serve_file(req, &path, &mime, size, &what)
        .await?
        .ok_or_else(missing)?;
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}\"")) {
        resp.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(resp)
}

/// Serve the file at `path` (`size` bytes, of type `mime`; `what` it is, for
/// the log) to `req`: whole, one byte range (a `Range` in another unit is
/// ignored), or not modified; None when the file is gone. A file served
/// never changes under its name (a job's artifact, an input's content), so
/// it may be cached.
pub async fn serve_file(
    mut req: Request,
    path: &std::path::Path,
    mime: &mime::Mime,
    size: u64,
    what: &str,
) -> Result<Option<Response>, ApiError> {
    // a Range in a unit other than bytes is ignored (RFC 9110, 14.2)
    let bytes_range = req
        .headers()
        .get(header::RANGE)
        .map(|v| v.as_bytes().trim_ascii_start().starts_with(b"bytes="));
    if bytes_range == Some(false) {
        req.headers_mut().remove(header::RANGE);
    }
    let Ok(resp) = ServeFile::new_with_mime(path, mime).oneshot(req).await;
    match resp.status() {
        StatusCode::RANGE_NOT_SATISFIABLE => return Err(ApiError::RangeNotSatisfiable { size }),
        StatusCode::NOT_FOUND => return Ok(None),
        s if s.is_server_error() => return Err(ApiError::Internal(format!("serving {what}: {s}"))),
        _ => {}
    }
    let mut resp = resp.map(axum::body::Body::new).into_response();
    if resp.status().is_success() || resp.status() == StatusCode::NOT_MODIFIED {
        resp.headers_mut().insert(
            header::CACHE_CONTROL,
            HeaderValue::from_static(crate::http::cache::ARTIFACT),
        );
    }
    Ok(Some(resp))
}
