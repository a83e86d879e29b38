//! Job endpoints: submit, read, list, cancel, artifacts. Thin: parse the request,
//! call the scheduler or the store, shape the JSON.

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
use crate::service::rfc3339;
use crate::service::store::{JobRecord, Status};

fn links(id: &str) -> Value {
    json!({"self": format!("/jobs/{id}"), "events": format!("/jobs/{id}/events"),
           "cancel": format!("/jobs/{id}/cancel")})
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
        "progress": {"stage": j.stage, "fraction": j.fraction},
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
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    body::require_json(&headers)?;
    let bytes = body::read(body, &st).await?;
    let text = String::from_utf8(bytes)
        .map_err(|_| ApiError::BadRequest("the body is not UTF-8 text".into()))?;
    let sched = st.scheduler.clone();
    let rec = tokio::task::spawn_blocking(move || sched.submit(&text))
        .await
        .map_err(|e| ApiError::Internal(e.to_string()))??;
    let mut headers = HeaderMap::new();
    if let Ok(v) = HeaderValue::from_str(&format!("/jobs/{}", rec.id)) {
        headers.insert(header::LOCATION, v);
    }
    Ok((
        StatusCode::ACCEPTED,
        headers,
        Json(json!({"id": rec.id, "status": "queued", "links": links(&rec.id)})),
    )
        .into_response())
}

pub async fn get(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let rec = st
        .scheduler
        .store
        .get(&id)?
        .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))?;
    Ok(Json(view(&rec, true)))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ListQuery {
    status: Option<String>,
    limit: Option<usize>,
    after: Option<String>,
}

pub async fn list(
    State(st): State<AppState>,
    q: std::result::Result<Query<ListQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let status = match q.status.as_deref() {
        None => None,
        Some(s) => Some(Status::parse(s).ok_or_else(|| {
            ApiError::BadRequest(format!(
                "status must be one of queued, running, succeeded, failed, canceled; got {s}"
            ))
        })?),
    };
    let limit = q.limit.unwrap_or(50);
    if limit == 0 || limit > 500 {
        return Err(ApiError::BadRequest(
            "limit must be between 1 and 500".into(),
        ));
    }
    let jobs = st.scheduler.store.list(status, limit, q.after.as_deref())?;
    let next = if jobs.len() == limit {
        jobs.last().map(|j| j.id.clone())
    } else {
        None
    };
    Ok(Json(json!({
        "jobs": jobs.iter().map(|j| view(j, false)).collect::<Vec<_>>(),
        "next": next,
    })))
}

pub async fn cancel(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let status = st
        .scheduler
        .cancel(&id)?
        .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))?;
    let code = if status.is_terminal() && status != Status::Canceled {
        StatusCode::CONFLICT
    } else {
        StatusCode::ACCEPTED
    };
    let message = match status {
        Status::Running => "cancel requested; the job stops within about a second",
        Status::Canceled => "canceled",
        _ => "the job has already ended",
    };
    Ok((
        code,
        Json(json!({"id": id, "status": status, "message": message})),
    )
        .into_response())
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
    if st.scheduler.store.get(&id)?.is_none() {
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
