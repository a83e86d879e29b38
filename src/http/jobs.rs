//! Job endpoints: submit, read, list, cancel, delete, artifacts. Thin: parse the
//! request, call the scheduler or the store (always on a blocking thread: the
//! store is synchronous SQLite), shape the JSON.

use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::http::error::ApiError;
use crate::http::responses::{
    Accepted, CancelReply, ErrorResponse, JobPage, JobView, Links, Progress, Waiting,
};
use crate::http::AppState;
use crate::http::{body, cache};
use crate::job::Job;
use crate::service::scheduler::Scheduler;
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

/// `404 not_found` unless the store has job `id`.
pub async fn require_job(st: &AppState, id: &str) -> Result<(), ApiError> {
    let known = blocking(st, {
        let id = id.to_string();
        move |s| Ok(s.store.get(&id)?.is_some())
    })
    .await?;
    if known {
        Ok(())
    } else {
        Err(ApiError::NotFound(format!("no job with id {id}")))
    }
}

/// Job `id`'s record, or `404 not_found`.
pub async fn record(st: &AppState, id: &str) -> Result<JobRecord, ApiError> {
    blocking(st, {
        let id = id.to_string();
        move |s| Ok(s.store.get(&id)?)
    })
    .await?
    .ok_or_else(|| ApiError::NotFound(format!("no job with id {id}")))
}

/// The request's `Idempotency-Key`, if it sent one: 1 to 255 visible ASCII
/// characters.
pub(crate) fn idempotency_key(h: &HeaderMap) -> Result<Option<String>, ApiError> {
    let Some(v) = h.get("idempotency-key") else {
        return Ok(None);
    };
    v.to_str()
        .ok()
        .filter(|k| (1..=255).contains(&k.len()) && k.bytes().all(|b| (b' '..=b'~').contains(&b)))
        .map(|k| Some(k.to_string()))
        .ok_or_else(|| {
            ApiError::BadRequest("Idempotency-Key must be 1 to 255 visible ASCII characters".into())
        })
}

/// A refusal with its own status and code.
pub(crate) fn refuse(status: StatusCode, code: &str, message: String) -> Response {
    (
        status,
        Json(json!({"error": {"code": code, "message": message}})),
    )
        .into_response()
}

/// Seconds left for a running job at its pace so far.
fn eta(j: &JobRecord) -> Option<f64> {
    match (j.status, j.started_at) {
        (Status::Running, Some(t)) => eta_seconds((now_ms() - t) as f64 / 1e3, j.fraction),
        _ => None,
    }
}

/// The view of a job; the result only when `full`.
pub fn view(j: &JobRecord, full: bool) -> JobView {
    let result = match (&j.result, full) {
        (Some(r), true) => Some(serde_json::from_str(r).unwrap_or(Value::Null)),
        _ => None,
    };
    let error = j.error.as_ref().map(|e| {
        serde_json::from_str::<Value>(e)
            .ok()
            .and_then(|e| e.get("error").cloned())
            .unwrap_or(Value::Null)
    });
    JobView {
        id: j.id.clone(),
        name: j.name.clone(),
        status: j.status,
        created_at: rfc3339(j.created_at),
        started_at: j.started_at.map(rfc3339),
        finished_at: j.finished_at.map(rfc3339),
        attempts: j.attempts,
        progress: Progress {
            stage: j.stage.clone(),
            stage_fraction: j.stage_fraction,
            fraction: j.fraction,
            eta_seconds: eta(j),
        },
        links: Links::of(&j.id),
        result,
        omitted: None,
        error,
        waiting: None,
    }
}

/// Why a queued job waits, when no running instance's limits admit it
/// (None for every other job).
async fn waiting(st: &AppState, j: &JobRecord) -> Result<Option<Waiting>, ApiError> {
    let (Status::Queued, Some(needs)) = (j.status, j.needs.clone()) else {
        return Ok(None);
    };
    blocking(st, move |s| {
        if !s.store.admitting(&needs)?.is_empty() {
            return Ok(None);
        }
        let running = s.store.instances()?;
        let reason = match running.first() {
            None => "no instance is running".to_string(),
            Some(i) => match i.limits.fits(&needs) {
                Err(crate::error::Error::TooBig {
                    field,
                    estimate,
                    limit,
                    ..
                }) => format!(
                    "no running instance's limits admit it: it needs {field} of at least {estimate}, and instance {} has {limit}",
                    i.id
                ),
                _ => "no running instance's limits admit it".to_string(),
            },
        };
        Ok(Some(Waiting { reason, needs }))
    })
    .await
}

/// Submit a job.
///
/// The job is read, checked against its schema and the rules that tie its
/// fields together, estimated, and checked against the server's limits before
/// it is accepted; an accepted job is on disk before the answer is sent. With an
/// `Idempotency-Key`, a repeated key answers the first job's 202 (with
/// `Idempotent-Replayed: true`) instead of queuing a new job; the same key with a
/// different body is refused (422 `idempotency_key_reused`).
#[utoipa::path(post, path = "/jobs", operation_id = "submit_job", tag = "jobs",
    request_body(content = Job, content_type = "application/json",
        description = "The job (api/job-format.md, api/job.schema.json).",
        example = json!({"name": "bar", "network": {"kind": "cubic", "spacing": 1},
            "shape": {"kind": "box", "size": [4, 4, 8]},
            "material": {"youngs_modulus": 1, "poisson_ratio": 0.25},
            "scenes": [{"kind": "moduli"}, {"kind": "uniaxial", "axis": "z"}]})),
    params(("Idempotency-Key" = Option<String>, Header, max_length = 255, min_length = 1, pattern = "^[!-~]([ -~]*[!-~])?$",
        description = "1 to 255 visible ASCII characters: a repeated key answers the first job")),
    responses(
        (status = 202, description = "Accepted and queued", body = Accepted,
            headers(("Location" = String, description = "/jobs/{id}"),
                ("Idempotent-Replayed" = String, description = "`true` when a repeated Idempotency-Key answered the first job")),
            links(
                ("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))),
                ("JobEvents" = (operation_id = "job_events", parameters(("id" = "$response.body#/id")))),
                ("CancelJob" = (operation_id = "cancel_job", parameters(("id" = "$response.body#/id")))),
                ("DeleteJob" = (operation_id = "delete_job", parameters(("id" = "$response.body#/id")))),
            )),
        (status = 400, description = "Not JSON or not UTF-8 (`malformed_job`, `bad_request`)", body = ErrorResponse),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 408, description = "The body did not arrive within the request timeout (`request_timeout`); nothing was stored", body = ErrorResponse),
        (status = 413, description = "The body is over the size limit (`body_too_large`)", body = ErrorResponse),
        (status = 415, description = "Not sent as `Content-Type: application/json` (`unsupported_media_type`, field `content-type`); a charset other than utf-8 counts as not JSON", body = ErrorResponse,
            headers(("Accept-Post" = String, description = "application/json"))),
        (status = 422, description = "Refused: a rule of the job's schema (`invalid_job`, constraint `schema`), a rule tying fields together (`invalid_job`, constraint `semantic`), the server's limits (`job_too_big`, with `estimate` and `limit`), or an Idempotency-Key reused with another body (`idempotency_key_reused`); `field` names the offending field", body = ErrorResponse),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, description = "The queue is full (`queue_full`), the server is shutting down (`shutting_down`), the job store cannot be reached now (`store_unavailable`; nothing was stored, or the job was: retry with the same Idempotency-Key), or its data or artifacts directory cannot be written (`storage_unavailable`: read-only or not permitted; nothing was stored)", body = ErrorResponse,
            headers(("Retry-After" = u32, description = "seconds"))),
        (status = 507, description = "Not enough disk (`storage_full`): the job's artifact estimate exceeds the free space under the artifacts directory minus the reserve (`--min-free-mib`), with `needed_bytes`, `free_bytes` and `reserve_bytes`; or the disk was full when the job was stored (no sizes). Nothing was stored", body = ErrorResponse),
    ))]
pub async fn create(
    State(st): State<AppState>,
    req_headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    body::require_json(&req_headers)?;
    let bytes = body::read(body, &st).await?;
    let text = String::from_utf8(bytes)
        .map_err(|_| ApiError::BadRequest("the body is not UTF-8 text".into()))?;
    let key = idempotency_key(&req_headers)?;
    let sub = blocking(&st, move |s| Ok(s.submit(&text, key.as_deref())?)).await?;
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
        Json(Accepted {
            id: id.clone(),
            status: "queued",
            links: Links::of(id),
        }),
    )
        .into_response())
}

/// How much of a job `GET /jobs/{id}` answers with.
#[derive(Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct GetQuery {
    /// `full` (the default): the whole result. `summary`: the result without
    /// the arrays that grow with the job (each scene's `profile`, `samples`,
    /// `log` and `fragment_sizes`, also inside an ensemble's summaries);
    /// `omitted` lists the paths left out.
    #[param(inline, value_type = Option<View>)]
    view: Option<String>,
}

/// `view` of `GET /jobs/{id}`.
#[derive(utoipa::ToSchema)]
#[allow(dead_code)] // the parameter's schema; the handler reads the text
pub enum View {
    #[schema(rename = "full")]
    Full,
    #[schema(rename = "summary")]
    Summary,
}

/// The fields of a scene's result that `?view=summary` leaves out: arrays
/// whose length grows with the job (profile points, samples along the ray,
/// drying steps, fragment sizes).
pub const SUMMARY_OMITS: [&str; 4] = ["profile", "samples", "log", "fragment_sizes"];

/// Remove [`SUMMARY_OMITS`] from a result's scenes, wherever they nest;
/// the paths removed (`scenes.0.profile`), in order.
pub fn summarise(result: &mut Value) -> Vec<String> {
    fn walk(v: &mut Value, path: &mut Vec<String>, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                for k in SUMMARY_OMITS {
                    if m.shift_remove(k).is_some() {
                        out.push(
                            path.iter()
                                .cloned()
                                .chain([k.to_string()])
                                .collect::<Vec<_>>()
                                .join("."),
                        );
                    }
                }
                for (k, x) in m.iter_mut() {
                    path.push(k.clone());
                    walk(x, path, out);
                    path.pop();
                }
            }
            Value::Array(a) => {
                for (i, x) in a.iter_mut().enumerate() {
                    path.push(i.to_string());
                    walk(x, path, out);
                    path.pop();
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    if let Some(scenes) = result.get_mut("scenes") {
        walk(scenes, &mut vec!["scenes".to_string()], &mut out);
    }
    out
}

/// A job: its status and progress, its result once it succeeded, its error
/// once it failed.
///
/// The answer carries an `ETag`: a request whose `If-None-Match` names it is
/// answered `304 Not Modified` without a body, so a dashboard can poll a job
/// for the price of its headers. `?view=summary` leaves out the arrays that
/// grow with the job.
#[utoipa::path(get, path = "/jobs/{id}", operation_id = "get_job", tag = "jobs",
    params(crate::http::openapi::JobId, GetQuery, crate::http::openapi::IfNoneMatch),
    responses(
        (status = 200, description = "The job", body = JobView,
            headers(("ETag" = String, description = "A weak tag of this body, its `eta_seconds` aside (a running job's tag changes with its progress): send it back as `If-None-Match`"),
                ("Cache-Control" = String, description = "`no-cache`: keep it, but ask again with the tag")),
            links(
                ("JobEvents" = (operation_id = "job_events", parameters(("id" = "$response.body#/id")))),
                ("FirstArtifact" = (operation_id = "get_artifact", parameters(("id" = "$response.body#/id"),
                    ("name" = "$response.body#/result/artifacts/0/name")))),
            )),
        (status = 304, response = crate::http::openapi::NotModified),
        (status = 400, description = "A bad query parameter (`bad_request`)", body = ErrorResponse),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn get(
    State(st): State<AppState>,
    Path(id): Path<String>,
    q: std::result::Result<Query<GetQuery>, axum::extract::rejection::QueryRejection>,
    req_headers: HeaderMap,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let summary = match q.view.as_deref() {
        None | Some("full") => false,
        Some("summary") => true,
        Some(v) => {
            return Err(ApiError::BadRequest(format!(
                "view must be full or summary; got {v:?}"
            )))
        }
    };
    let rec = record(&st, &id).await?;
    let mut v = view(&rec, true);
    v.waiting = waiting(&st, &rec).await?;
    if summary {
        if let Some(r) = v.result.as_mut() {
            v.omitted = Some(summarise(r));
        }
    }
    Ok(without_eta(&req_headers, v, |v| vec![&mut v.progress]))
}

/// The answer's tag leaves out the ETA, recomputed from the clock on every
/// read, so that a running job's tag changes with its progress, not with
/// each request (a weak tag: the ETA alone is an insignificant change). The
/// body is serialised once for the tag, and again only for a `200` that
/// holds an ETA (a running job: no result).
fn without_eta<T: Serialize>(
    req: &HeaderMap,
    mut value: T,
    progress: impl Fn(&mut T) -> Vec<&mut Progress>,
) -> Response {
    let etas: Vec<Option<f64>> = progress(&mut value)
        .into_iter()
        .map(|p| p.eta_seconds.take())
        .collect();
    let tagged = serde_json::to_vec(&value).expect("response bodies serialise");
    cache::json_tagged_by(req, tagged, move |bytes| {
        if etas.iter().all(Option::is_none) {
            return bytes;
        }
        for (p, eta) in progress(&mut value).into_iter().zip(etas) {
            p.eta_seconds = eta;
        }
        serde_json::to_vec(&value).expect("response bodies serialise")
    })
}

#[derive(Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct ListQuery {
    /// One status or several, comma-separated: queued, running, succeeded,
    /// failed, canceled (e.g. `succeeded,failed`).
    #[param(
        pattern = "^ *(queued|running|succeeded|failed|canceled) *(, *(queued|running|succeeded|failed|canceled) *)*$"
    )]
    status: Option<String>,
    /// Jobs whose name starts with this.
    name_prefix: Option<String>,
    /// Jobs created at or after this RFC 3339 UTC time (2026-01-31T12:00:00Z).
    #[param(format = DateTime)]
    created_after: Option<String>,
    /// Jobs created before this RFC 3339 UTC time.
    #[param(format = DateTime)]
    created_before: Option<String>,
    /// Jobs per page, 1 to 500 (default 50).
    #[param(minimum = 1, maximum = 500)]
    limit: Option<usize>,
    /// The `next` cursor of the previous page.
    after: Option<String>,
}

fn time_param(name: &str, v: Option<&str>) -> Result<Option<i64>, ApiError> {
    let Some(v) = v else { return Ok(None) };
    let t = chrono::DateTime::parse_from_rfc3339(v).map_err(|e| {
        ApiError::BadRequest(format!(
            "{name} must be an RFC 3339 time such as 2026-01-31T12:00:00Z ({e}); got {v}"
        ))
    })?;
    Ok(Some(t.timestamp_millis()))
}

/// List jobs, newest first, filtered and paged.
///
/// Tagged like `GET /jobs/{id}`: a poll whose `If-None-Match` names the
/// page's `ETag` is answered `304` while nothing on it changed.
#[utoipa::path(get, path = "/jobs", operation_id = "list_jobs", tag = "jobs",
    params(ListQuery, crate::http::openapi::IfNoneMatch),
    responses(
        (status = 200, description = "A page of jobs (without results)", body = JobPage,
            headers(("ETag" = String, description = "A weak tag of this body, its `eta_seconds` aside (a running job's tag changes with its progress): send it back as `If-None-Match`"),
                ("Cache-Control" = String, description = "`no-cache`: keep it, but ask again with the tag"))),
        (status = 304, response = crate::http::openapi::NotModified),
        (status = 400, description = "A bad query parameter (`bad_request`)", body = ErrorResponse),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn list(
    State(st): State<AppState>,
    q: std::result::Result<Query<ListQuery>, axum::extract::rejection::QueryRejection>,
    req_headers: HeaderMap,
) -> Result<Response, ApiError> {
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
    let page = JobPage {
        jobs: page.jobs.iter().map(|j| view(j, false)).collect(),
        total: page.total as u64,
        next,
    };
    Ok(without_eta(&req_headers, page, |p| {
        p.jobs.iter_mut().map(|j| &mut j.progress).collect()
    }))
}

/// Cancel a job. A queued job ends at once; a running one stops within about
/// a second; a job whose cancel was accepted (202) always ends `canceled`,
/// even if a shutdown or its timeout comes too.
#[utoipa::path(post, path = "/jobs/{id}/cancel", operation_id = "cancel_job", tag = "jobs",
    params(crate::http::openapi::JobId),
    responses(
        (status = 202, description = "Canceled, or cancel requested", body = CancelReply),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 409, description = "The job already succeeded or failed", body = CancelReply),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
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
        Json(CancelReply {
            id,
            status,
            message: message.into(),
        }),
    )
        .into_response())
}

/// Delete a finished job with its events and artifacts; a queued or running
/// one is refused until canceled.
#[utoipa::path(delete, path = "/jobs/{id}", operation_id = "delete_job", tag = "jobs",
    params(crate::http::openapi::JobId),
    responses(
        (status = 204, description = "Deleted"),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 409, description = "The job is queued or running (`job_not_finished`): cancel it first", body = ErrorResponse),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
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
