//! Job endpoints: submit, read, list, cancel, delete, artifacts. Thin: parse the
//! request, call the scheduler or the store (always on a blocking thread: the
//! store is synchronous SQLite), shape the JSON.

use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use serde_json::{json, Value};

use crate::http::body;
use crate::http::error::ApiError;
use crate::http::AppState;
use crate::service::scheduler::{Refusal, Scheduler};
use crate::service::store::{Deleted, JobRecord, ListFilter, Status};
use crate::service::worker::eta_seconds;
use crate::service::{now_ms, rfc3339};

/// Run a blocking call on the scheduler (the store) off the async runtime.
pub async fn blocking<T, F>(st: &AppState, f: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(&Scheduler) -> Result<T, ApiError> + Send + 'static,
{
    let s = st.scheduler.clone();
    tokio::task::spawn_blocking(move || f(&s))
        .await
        .map_err(|e| ApiError::Internal(format!("a request task failed: {e}")))?
}

/// A refusal with its own status and code.
fn refuse(status: StatusCode, code: &str, message: String) -> Response {
    (
        status,
        Json(json!({"error": {"code": code, "message": message}})),
    )
        .into_response()
}

fn links(id: &str) -> Value {
    json!({"self": format!("/jobs/{id}"), "events": format!("/jobs/{id}/events"),
           "cancel": format!("/jobs/{id}/cancel")})
}

/// Seconds left for a running job at its pace so far.
fn eta(j: &JobRecord) -> Option<f64> {
    match (j.status, j.started_at) {
        (Status::Running, Some(t)) => eta_seconds((now_ms() - t) as f64 / 1e3, j.fraction),
        _ => None,
    }
}

/// The JSON view of a job; the result only when `full`.
pub fn view(j: &JobRecord, full: bool) -> Value {
    let mut v = json!({
        "id": j.id,
        "name": j.name,
        "status": j.status,
        "created_at": rfc3339(j.created_at),
        "started_at": j.started_at.map(rfc3339),
        "finished_at": j.finished_at.map(rfc3339),
        "attempts": j.attempts,
        "progress": {"stage": j.stage, "stage_fraction": j.stage_fraction,
            "fraction": j.fraction, "eta_seconds": eta(j)},
        "links": links(&j.id),
    });
    if full {
        if let Some(r) = &j.result {
            v["result"] = serde_json::from_str(r).unwrap_or(Value::Null);
        }
    }
    if let Some(e) = &j.error {
        v["error"] = serde_json::from_str::<Value>(e)
            .ok()
            .and_then(|e| e.get("error").cloned())
            .unwrap_or(Value::Null);
    }
    v
}

pub async fn create(
    State(st): State<AppState>,
    req_headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    body::require_json(&req_headers)?;
    let bytes = body::read(body, &st).await?;
    let text = String::from_utf8(bytes)
        .map_err(|_| ApiError::BadRequest("the body is not UTF-8 text".into()))?;
    let key = match req_headers.get("idempotency-key") {
        None => None,
        Some(v) => Some(
            v.to_str()
                .ok()
                .filter(|k| !k.is_empty() && k.len() <= 255)
                .ok_or_else(|| {
                    ApiError::BadRequest(
                        "Idempotency-Key must be 1 to 255 visible ASCII characters".into(),
                    )
                })?
                .to_string(),
        ),
    };
    let submitted = blocking(&st, move |s| match s.submit(&text, key.as_deref()) {
        Ok(x) => Ok(Ok(x)),
        Err(Refusal::KeyReused(first)) => Ok(Err(refuse(
            StatusCode::UNPROCESSABLE_ENTITY,
            "idempotency_key_reused",
            format!("this Idempotency-Key was used for job {first} with a different body"),
        ))),
        Err(r) => Err(r.into()),
    })
    .await?;
    let sub = match submitted {
        Ok(sub) => sub,
        Err(resp) => return Ok(resp),
    };
    let id = &sub.job.id;
    let mut headers = HeaderMap::new();
    if let Ok(v) = HeaderValue::from_str(&format!("/jobs/{id}")) {
        headers.insert(header::LOCATION, v);
    }
    if sub.replayed {
        headers.insert("idempotent-replayed", HeaderValue::from_static("true"));
    }
    Ok((
        StatusCode::ACCEPTED,
        headers,
        Json(json!({"id": id, "status": "queued", "links": links(id)})),
    )
        .into_response())
}

pub async fn get(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let rec = blocking(&st, {
        let id = id.clone();
        move |s| Ok(s.store.get(&id)?)
    })
    .await?
    .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))?;
    Ok(Json(view(&rec, true)))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ListQuery {
    /// One status or several, comma-separated.
    status: Option<String>,
    name_prefix: Option<String>,
    created_after: Option<String>,
    created_before: Option<String>,
    limit: Option<usize>,
    after: Option<String>,
}

fn time_param(name: &str, v: Option<&str>) -> Result<Option<i64>, ApiError> {
    let Some(v) = v else { return Ok(None) };
    let t = humantime::parse_rfc3339_weak(v).map_err(|e| {
        ApiError::BadRequest(format!(
            "{name} must be an RFC 3339 UTC time such as 2026-01-31T12:00:00Z ({e}); got {v}"
        ))
    })?;
    let ms = t
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0);
    Ok(Some(ms))
}

pub async fn list(
    State(st): State<AppState>,
    q: std::result::Result<Query<ListQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let mut statuses = Vec::new();
    for s in q.status.iter().flat_map(|s| s.split(',')) {
        let s = s.trim();
        statuses.push(Status::parse(s).ok_or_else(|| {
            ApiError::BadRequest(format!(
                "status must be one or more (comma-separated) of queued, running, succeeded, failed, canceled; got {s:?}"
            ))
        })?);
    }
    let limit = q.limit.unwrap_or(50);
    if limit == 0 || limit > 500 {
        return Err(ApiError::BadRequest(
            "limit must be between 1 and 500".into(),
        ));
    }
    let filter = ListFilter {
        statuses,
        name_prefix: q.name_prefix,
        created_after: time_param("created_after", q.created_after.as_deref())?,
        created_before: time_param("created_before", q.created_before.as_deref())?,
        limit,
        after: q.after,
    };
    let page = blocking(&st, move |s| Ok(s.store.list(&filter)?)).await?;
    let next = if page.jobs.len() == limit {
        page.jobs.last().map(|j| j.id.clone())
    } else {
        None
    };
    Ok(Json(json!({
        "jobs": page.jobs.iter().map(|j| view(j, false)).collect::<Vec<_>>(),
        "total": page.total,
        "next": next,
    })))
}

pub async fn cancel(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let status = blocking(&st, {
        let id = id.clone();
        move |s| Ok(s.cancel(&id)?)
    })
    .await?
    .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))?;
    let code = if status.is_terminal() && status != Status::Canceled {
        StatusCode::CONFLICT
    } else {
        StatusCode::ACCEPTED
    };
    let message = match status {
        Status::Running => {
            "cancel requested; the job stops within about a second and ends canceled"
        }
        Status::Canceled => "canceled",
        _ => "the job has already ended",
    };
    Ok((
        code,
        Json(json!({"id": id, "status": status, "message": message})),
    )
        .into_response())
}

/// `DELETE /jobs/{id}`: a finished job goes with its events and artifacts (204);
/// a queued or running one is refused (409) until canceled.
pub async fn delete(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let d = blocking(&st, {
        let id = id.clone();
        move |s| Ok(s.delete(&id)?)
    })
    .await?;
    Ok(match d {
        Deleted::Gone => StatusCode::NO_CONTENT.into_response(),
        Deleted::NotFound => return Err(ApiError::NotFound(format!("no job with id {id}"))),
        Deleted::NotFinished(status) => refuse(
            StatusCode::CONFLICT,
            "job_not_finished",
            format!(
                "job {id} is {}; cancel it (POST /jobs/{id}/cancel) and delete it once it has ended",
                status.as_str()
            ),
        ),
    })
}

pub async fn artifact(
    State(st): State<AppState>,
    Path((id, name)): Path<(String, String)>,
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
    let known = blocking(&st, {
        let id = id.clone();
        move |s| Ok(s.store.get(&id)?.is_some())
    })
    .await?;
    if !known {
        return Err(ApiError::NotFound(format!("no job with id {id}")));
    }
    let path = st.data_dir.join("artifacts").join(&id).join(&name);
    let bytes = tokio::fs::read(&path)
        .await
        .map_err(|_| ApiError::NotFound(format!("job {id} has no artifact {name}")))?;
    let ctype = match name.rsplit('.').next().unwrap_or("") {
        "json" => "application/json",
        "csv" => "text/csv; charset=utf-8",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "vtk" | "lammps" => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    };
    Ok(([(header::CONTENT_TYPE, ctype)], bytes).into_response())
}
