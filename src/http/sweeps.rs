//! Sweep endpoints: submit a template with the fields to vary, read the
//! collected table (JSON, CSV, an SVG plot of a result against a parameter),
//! follow the children's events in one stream, cancel and delete. Thin: the
//! expansion is `service::sweep`, the queuing `Scheduler::submit_sweep`.

use std::collections::{BTreeMap, BTreeSet};
use std::convert::Infallible;
use std::time::Duration;

use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::Json;
use futures_util::stream::{self, StreamExt};
use serde::Deserialize;
use serde_json::{json, Map, Value};

use crate::http::error::ApiError;
use crate::http::jobs::blocking;
use crate::http::responses::{
    ErrorResponse, SweepAccepted, SweepCancelReply, SweepChild, SweepCounts, SweepLinks, SweepView,
};
use crate::http::AppState;
use crate::http::{body, cache};
use crate::job::Job;
use crate::service::rfc3339;
use crate::service::scheduler::{Scheduler, SweepDeleted};
use crate::service::store::{JobRecord, Status, SweepRecord};
use crate::service::sweep;

/// A sweep: a job template, the fields to vary and how to combine them.
#[derive(utoipa::ToSchema)]
#[allow(dead_code)] // the request is read by `service::sweep`; here for the document
pub struct SweepRequest {
    /// 1 to 200 characters; child `i` is named `<name> [i]` (or the
    /// template's name with its index).
    name: Option<String>,
    /// The children's common job (the `Job` schema).
    template: Job,
    /// 1 to 16 field paths of the template (dot-separated names, list
    /// entries by index: `network.seed`, `scenes.0.strain`), each with its
    /// values: a list of 1 to 1000 values, or a range `{"from", "to",
    /// "step"}` or `{"from", "to", "count"}` (both ends included). At most
    /// 1000 children in all.
    #[schema(value_type = Object, example = json!({"network.max_distance": [1.3, 1.5, 1.7], "network.seed": {"from": 1, "to": 2, "step": 1}}))]
    parameters: Value,
    /// `product` (every combination, the last field varying fastest; the
    /// default) or `zip` (the i-th values together; lists of one length).
    #[schema(value_type = Option<String>, pattern = "^(product|zip)$")]
    combine: Option<String>,
}

/// The path parameter of every `/sweeps/{id}` operation.
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Path)]
#[allow(dead_code)]
pub struct SweepId {
    /// The sweep's id
    id: String,
}

fn not_found(id: &str) -> ApiError {
    ApiError::NotFound(format!("no sweep with id {id}"))
}

/// A sweep's children as stored now, in order (a child pruned by retention
/// is left out).
fn children(
    s: &Scheduler,
    sw: &SweepRecord,
) -> crate::error::Result<Vec<(usize, JobRecord, Value)>> {
    let mut out = Vec::with_capacity(sw.children.len());
    for (i, (id, params)) in sw.children.iter().enumerate() {
        if let Some(j) = s.store.get(id)? {
            out.push((i, j, serde_json::from_str(params).unwrap_or(Value::Null)));
        }
    }
    Ok(out)
}

/// The view of a sweep: its status from its children's, and the table.
fn view(sw: &SweepRecord, kids: &[(usize, JobRecord, Value)]) -> SweepView {
    let mut counts = SweepCounts::default();
    let mut rows = Vec::with_capacity(kids.len());
    for (i, j, params) in kids {
        match j.status {
            Status::Queued => counts.queued += 1,
            Status::Running => counts.running += 1,
            Status::Succeeded => counts.succeeded += 1,
            Status::Failed => counts.failed += 1,
            Status::Canceled => counts.canceled += 1,
        }
        let results = j
            .result
            .as_deref()
            .and_then(|r| serde_json::from_str::<Value>(r).ok())
            .map(|r| {
                Value::Object(
                    sweep::scalars(&r)
                        .into_iter()
                        .map(|(k, v)| (k, json!(v)))
                        .collect::<Map<String, Value>>(),
                )
            })
            .unwrap_or_else(|| json!({}));
        let error = j.error.as_deref().and_then(|e| {
            serde_json::from_str::<Value>(e)
                .ok()
                .and_then(|e| e.get("error").cloned())
        });
        rows.push(SweepChild {
            index: *i,
            id: j.id.clone(),
            status: j.status,
            fraction: if j.status == Status::Succeeded {
                1.0
            } else {
                j.fraction
            },
            parameters: params.clone(),
            results,
            error,
        });
    }
    counts.deleted = (sw.children.len() - kids.len()) as u64;
    let statuses: Vec<Status> = kids.iter().map(|(_, j, _)| j.status).collect();
    let parameters = serde_json::from_str::<Value>(&sw.spec)
        .ok()
        .and_then(|v| {
            v.get("parameters")
                .and_then(Value::as_object)
                .map(|m| m.keys().cloned().collect())
        })
        .unwrap_or_default();
    SweepView {
        id: sw.id.clone(),
        name: sw.name.clone(),
        status: if statuses.is_empty() {
            Status::Canceled
        } else {
            sweep::status(&statuses)
        },
        created_at: rfc3339(sw.created_at),
        parameters,
        fraction: if rows.is_empty() {
            1.0
        } else {
            rows.iter().map(|r| r.fraction).sum::<f64>() / rows.len() as f64
        },
        counts,
        children: rows,
        links: SweepLinks::of(&sw.id),
    }
}

async fn load(st: &AppState, id: &str) -> Result<SweepView, ApiError> {
    let id = id.to_string();
    blocking(st, move |s| {
        let sw = s.store.get_sweep(&id)?.ok_or_else(|| not_found(&id))?;
        let kids = children(s, &sw)?;
        Ok(view(&sw, &kids))
    })
    .await
}

/// Submit a sweep.
///
/// Every child (the template with one combination of the values set) is
/// checked as a job would be, against the schema, the rules tying fields
/// together and the server's limits, before any is stored; the queue must
/// have room for all of them. The sweep and its children are stored in one
/// commit, then the children are queued like jobs. With an
/// `Idempotency-Key`, a repeated key answers the first sweep's 202 (with
/// `Idempotent-Replayed: true`); the same key with a different body is
/// refused (422 `idempotency_key_reused`).
#[utoipa::path(post, path = "/sweeps", operation_id = "submit_sweep", tag = "sweeps",
    request_body(content = SweepRequest, content_type = "application/json",
        example = json!({"name": "E against S", "template": {"network": {"kind": "random",
            "min_distance": 0.8, "max_distance": 1.5, "density": 1.29, "seed": 1},
            "shape": {"kind": "box", "size": [8, 8, 8]}, "material": {"spring_constant": 1},
            "scenes": [{"kind": "moduli"}]},
            "parameters": {"network.max_distance": [1.3, 1.5, 1.7], "network.seed": [1, 2]}})),
    params(("Idempotency-Key" = Option<String>, Header, max_length = 255, min_length = 1, pattern = "^[!-~]([ -~]*[!-~])?$",
        description = "1 to 255 visible ASCII characters: a repeated key answers the first sweep")),
    responses(
        (status = 202, description = "Accepted: the sweep and its children are stored and queued", body = SweepAccepted,
            headers(("Location" = String, description = "/sweeps/{id}"),
                ("Idempotent-Replayed" = String, description = "`true` when a repeated Idempotency-Key answered the first sweep")),
            links(
                ("GetSweep" = (operation_id = "get_sweep", parameters(("id" = "$response.body#/id")))),
                ("SweepEvents" = (operation_id = "sweep_events", parameters(("id" = "$response.body#/id")))),
            )),
        (status = 400, description = "Not JSON or not UTF-8 (`malformed_job`, `bad_request`)", body = ErrorResponse),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 408, description = "The body did not arrive within the request timeout (`request_timeout`); nothing was stored", body = ErrorResponse),
        (status = 413, description = "The body is over the size limit (`body_too_large`)", body = ErrorResponse),
        (status = 415, description = "Not sent as `Content-Type: application/json` (`unsupported_media_type`)", body = ErrorResponse,
            headers(("Accept-Post" = String, description = "application/json"))),
        (status = 422, description = "Refused (`invalid_job`, `job_too_big`, or `idempotency_key_reused`): `field` names the sweep's field (`parameters.network.seed`), or the template's (`template.network.max_distance`) with the child's values in the message", body = ErrorResponse),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, description = "The queue has no room for every child (`queue_full`), the server is shutting down (`shutting_down`), the job store cannot be reached now (`store_unavailable`), or its data or artifacts directory cannot be written (`storage_unavailable`; nothing was stored)", body = ErrorResponse,
            headers(("Retry-After" = u32, description = "seconds"))),
        (status = 507, description = "Not enough disk (`storage_full`): the children's artifact estimates together exceed the free space under the artifacts directory minus the reserve (`--min-free-mib`), with `needed_bytes`, `free_bytes` and `reserve_bytes`; or the disk was full when the sweep was stored. Nothing was stored", body = ErrorResponse),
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
    let key = crate::http::jobs::idempotency_key(&req_headers)?;
    let sub = blocking(&st, move |s| {
        s.submit_sweep(&text, key.as_deref())
            .map_err(|r| ApiError::refused(r, "sweep"))
    })
    .await?;
    let (sw, replayed) = (sub.sweep, sub.replayed);
    let mut headers = HeaderMap::new();
    if let Ok(v) = HeaderValue::from_str(&format!("/sweeps/{}", sw.id)) {
        headers.insert(header::LOCATION, v);
    }
    if replayed {
        headers.insert("idempotent-replayed", HeaderValue::from_static("true"));
    }
    Ok((
        StatusCode::ACCEPTED,
        headers,
        Json(SweepAccepted {
            id: sw.id.clone(),
            status: "queued",
            jobs: sw.children.iter().map(|(id, _)| id.clone()).collect(),
            links: SweepLinks::of(&sw.id),
        }),
    )
        .into_response())
}

/// A sweep: its status, and the collected table (each child's parameters,
/// status and scalar results).
#[utoipa::path(get, path = "/sweeps/{id}", operation_id = "get_sweep", tag = "sweeps",
    params(SweepId, crate::http::openapi::IfNoneMatch),
    responses(
        (status = 200, description = "The sweep", body = SweepView,
            headers(("ETag" = String, description = "A weak tag of this body: send it back as `If-None-Match`"),
                ("Cache-Control" = String, description = "`no-cache`: keep it, but ask again with the tag"))),
        (status = 304, response = crate::http::openapi::NotModified),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn get(
    State(st): State<AppState>,
    Path(id): Path<String>,
    req_headers: HeaderMap,
) -> Result<Response, ApiError> {
    Ok(cache::json(&req_headers, &load(&st, &id).await?))
}

/// A CSV cell: numbers as they are, text quoted when it needs to be.
fn cell(v: &Value) -> String {
    let s = match v {
        Value::String(s) => s.clone(),
        Value::Null => String::new(),
        other => other.to_string(),
    };
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

/// The collected table as CSV: `index, job, status`, the swept parameters,
/// then every scalar result (the union over the children, by path).
#[utoipa::path(get, path = "/sweeps/{id}/table.csv", operation_id = "sweep_table", tag = "sweeps",
    params(SweepId, crate::http::openapi::IfNoneMatch),
    responses(
        (status = 200, description = "One row per child", content_type = "text/csv", body = String,
            headers(("ETag" = String, description = "A weak tag of this body"))),
        (status = 304, response = crate::http::openapi::NotModified),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn table(
    State(st): State<AppState>,
    Path(id): Path<String>,
    req_headers: HeaderMap,
) -> Result<Response, ApiError> {
    let v = load(&st, &id).await?;
    let columns: BTreeSet<String> = v
        .children
        .iter()
        .flat_map(|c| {
            c.results
                .as_object()
                .into_iter()
                .flat_map(|m| m.keys().cloned())
        })
        .collect();
    let mut out = String::from("index,job,status");
    for p in v.parameters.iter().chain(&columns) {
        out.push(',');
        out.push_str(&cell(&Value::String(p.clone())));
    }
    out.push('\n');
    for c in &v.children {
        out.push_str(&format!("{},{},{}", c.index, c.id, c.status.as_str()));
        for p in &v.parameters {
            out.push(',');
            out.push_str(&cell(c.parameters.get(p).unwrap_or(&Value::Null)));
        }
        for k in &columns {
            out.push(',');
            out.push_str(&cell(c.results.get(k).unwrap_or(&Value::Null)));
        }
        out.push('\n');
    }
    Ok(cache::tagged(
        &req_headers,
        out.into_bytes(),
        "text/csv; charset=utf-8",
    ))
}

#[derive(Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct PlotQuery {
    /// The x axis: a swept parameter whose values are numbers (default: the
    /// first swept one), or a result (a column of the table, e.g.
    /// `network.mean_springs_per_node`).
    #[param(min_length = 1, max_length = 200)]
    x: Option<String>,
    /// The result on the y axis, a column of the table (`results` of a
    /// child; default: the first whose path ends in `youngs_modulus`, else
    /// the first).
    #[param(min_length = 1, max_length = 200)]
    y: Option<String>,
}

/// An SVG plot of a result against a swept parameter (or another result):
/// over the children that succeeded, one line per combination of the swept
/// parameters other than x (other than the first, when x is a result).
#[utoipa::path(get, path = "/sweeps/{id}/plot.svg", operation_id = "sweep_plot", tag = "sweeps",
    params(SweepId, PlotQuery, crate::http::openapi::IfNoneMatch),
    responses(
        (status = 200, description = "The plot", content_type = "image/svg+xml", body = String,
            headers(("ETag" = String, description = "A weak tag of this body"))),
        (status = 304, response = crate::http::openapi::NotModified),
        (status = 400, description = "`x` is neither a swept parameter with numbers nor a result of the sweep, or `y` is not a result (`bad_request`)", body = ErrorResponse),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn plot(
    State(st): State<AppState>,
    Path(id): Path<String>,
    q: std::result::Result<Query<PlotQuery>, axum::extract::rejection::QueryRejection>,
    req_headers: HeaderMap,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let v = load(&st, &id).await?;
    let columns: BTreeSet<String> = v
        .children
        .iter()
        .flat_map(|c| {
            c.results
                .as_object()
                .into_iter()
                .flat_map(|m| m.keys().cloned())
        })
        .collect();
    let x = match q.x {
        Some(x) if v.parameters.contains(&x) || columns.contains(&x) => x,
        Some(x) => {
            return Err(ApiError::BadRequest(format!(
                "x must be a swept parameter {:?} or a result of the sweep's children (a column of /sweeps/{id}/table.csv); got {x:?}",
                v.parameters
            )))
        }
        None => v.parameters.first().cloned().unwrap_or_default(),
    };
    // the parameter that runs along each line: x, or the first swept one
    // when x is a result; the others' combinations give the lines
    let along = if v.parameters.contains(&x) {
        x.clone()
    } else {
        v.parameters.first().cloned().unwrap_or_default()
    };
    let y = match q.y {
        Some(y) if columns.contains(&y) => y,
        Some(y) => {
            return Err(ApiError::BadRequest(format!(
                "y must be a result of the sweep's children (a column of /sweeps/{id}/table.csv); got {y:?}"
            )))
        }
        None => columns
            .iter()
            .find(|c| c.ends_with("youngs_modulus"))
            .or_else(|| columns.iter().next())
            .cloned()
            .ok_or_else(|| ApiError::BadRequest("no child has succeeded yet: nothing to plot".into()))?,
    };
    // per line its points, each with the child's page (a click opens it)
    let mut lines: BTreeMap<String, Vec<(f64, f64, String)>> = BTreeMap::new();
    for c in &v.children {
        let Some(yv) = c.results.get(&y).and_then(Value::as_f64) else {
            continue;
        };
        let Some(xv) = c
            .parameters
            .get(&x)
            .or_else(|| c.results.get(&x))
            .and_then(Value::as_f64)
        else {
            if v.parameters.contains(&x) {
                return Err(ApiError::BadRequest(format!(
                    "x = {x} takes values that are not numbers"
                )));
            }
            continue;
        };
        let others: Vec<String> = v
            .parameters
            .iter()
            .filter(|p| **p != along)
            .map(|p| {
                format!(
                    "{p} = {}",
                    cell(c.parameters.get(p).unwrap_or(&Value::Null))
                )
            })
            .collect();
        lines
            .entry(others.join(", "))
            .or_default()
            .push((xv, yv, format!("/ui/jobs/{}", c.id)));
    }
    if lines.is_empty() {
        return Err(ApiError::BadRequest(format!(
            "no child that succeeded has numbers for both x = {x} and y = {y}: nothing to plot"
        )));
    }
    // every text in the SVG comes from the user (names, values, paths); the
    // plotter escapes it. Units are the job format's own for each field.
    let integral = |pick: fn(&(f64, f64, String)) -> f64| {
        lines.values().flatten().all(|p| pick(p).fract() == 0.0)
    };
    let axis = |name: &str, integer: bool| {
        let label = format!("{name} (job units)");
        if integer {
            crate::plot::Axis::integer(label)
        } else {
            crate::plot::Axis::linear(label)
        }
    };
    let x_axis = axis(&x, integral(|p| p.0));
    let y_axis = axis(&y, integral(|p| p.1));
    let series: Vec<crate::plot::Series> = lines
        .into_iter()
        .map(|(label, mut points)| {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            let links = points.iter().map(|p| p.2.clone()).collect();
            let points = points.into_iter().map(|p| (p.0, p.1)).collect();
            crate::plot::Series::data(if label.is_empty() { y.clone() } else { label }, points)
                .links(links)
        })
        .collect();
    let title = v.name.clone().unwrap_or_else(|| format!("sweep {}", v.id));
    let svg = crate::plot::plot(&title, &x_axis, &y_axis, &series);
    Ok(cache::tagged(
        &req_headers,
        svg.into_bytes(),
        "image/svg+xml",
    ))
}

/// Children whose event streams one sweep stream follows at once.
const FOLLOWED: usize = 32;

/// The children's events as one stream of server-sent events.
///
/// Each event of a child is sent with its own name (`status`, `progress`,
/// `scene`, `result`, `error`) and the data `{"index", "job", "id", "data"}`:
/// the child's place in the sweep, its job id, the event's id in the job's
/// own log and the event's data. At most 32 children are followed at once,
/// in the sweep's order (the order they are queued in). Once every child has ended, a last `sweep`
/// event `{"status"}` gives the sweep's status and the stream ends. The
/// stream carries no event ids: after a dropped connection it starts again
/// from the first events (a child's `index` and `id` tell repeats apart); a
/// child's own stream (`/jobs/{id}/events`) resumes with Last-Event-ID.
#[utoipa::path(get, path = "/sweeps/{id}/events", operation_id = "sweep_events", tag = "sweeps",
    params(SweepId),
    security(("bearer" = []), ("query_token" = [])),
    responses(
        (status = 200, description = "The event stream (`event` and `data` lines; `data` is JSON), and keep-alive comments",
            content_type = "text/event-stream", body = crate::http::responses::SweepStreamEvent),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn events(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let sw = blocking(&st, {
        let id = id.clone();
        move |s| s.store.get_sweep(&id)?.ok_or_else(|| not_found(&id))
    })
    .await?;
    // made lazily: a child's stream is opened when it is its turn
    let st2 = st.clone();
    let streams = sw
        .children
        .clone()
        .into_iter()
        .enumerate()
        .map(move |(i, (job, _))| {
            // the event's data is JSON as stored: wrapped as text, not parsed
            // again (a result event holds the whole result)
            let quoted = Value::String(job.clone()).to_string();
            crate::http::sse::job_stream(st2.clone(), job, 0)
                .map(move |e| {
                    let data = if e.data.is_empty() { "null" } else { &e.data };
                    Ok::<_, Infallible>(Event::default().event(e.kind.as_str()).data(format!(
                        r#"{{"index":{i},"job":{quoted},"id":{},"data":{data}}}"#,
                        e.seq
                    )))
                })
                .boxed()
        });
    // at most FOLLOWED children's streams at once, in the sweep's order: the
    // children are queued in that order, so the ones followed are the ones
    // running or next; a later child's events wait in its log, not lost
    let all = stream::iter(streams).flatten_unordered(FOLLOWED);
    let last = stream::once(async move {
        let status = load(&st, &sw.id)
            .await
            .map(|v| v.status.as_str())
            .unwrap_or("failed");
        Ok::<_, Infallible>(
            Event::default()
                .event("sweep")
                .data(json!({"status": status}).to_string()),
        )
    });
    let s = all.chain(last);
    Ok(Sse::new(s)
        .keep_alive(
            KeepAlive::new()
                .interval(Duration::from_secs(10))
                .text("keep-alive"),
        )
        .into_response())
}

/// Cancel a sweep: every child that has not ended is canceled (a queued one
/// at once, a running one within about a second).
#[utoipa::path(post, path = "/sweeps/{id}/cancel", operation_id = "cancel_sweep", tag = "sweeps",
    params(SweepId),
    responses(
        (status = 202, description = "Canceled, or cancel requested for the running children", body = SweepCancelReply),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn cancel(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let v = blocking(&st, {
        let id = id.clone();
        move |s| {
            let sw = s.cancel_sweep(&id)?.ok_or_else(|| not_found(&id))?;
            let kids = children(s, &sw)?;
            Ok(view(&sw, &kids))
        }
    })
    .await?;
    let message = if v.counts.running > 0 {
        "cancel requested; the running children stop within about a second"
    } else {
        "every child has ended"
    };
    Ok((
        StatusCode::ACCEPTED,
        Json(SweepCancelReply {
            id,
            status: v.status,
            message: message.into(),
        }),
    )
        .into_response())
}

/// Delete a sweep whose children have all ended, with its children (their
/// events and artifacts); refused while one is queued or running.
#[utoipa::path(delete, path = "/sweeps/{id}", operation_id = "delete_sweep", tag = "sweeps",
    params(SweepId),
    responses(
        (status = 204, description = "Deleted, with its children"),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 409, description = "A child is queued or running (`sweep_not_finished`): cancel the sweep first", body = ErrorResponse),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn delete(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let d = blocking(&st, {
        let id = id.clone();
        move |s| Ok(s.delete_sweep(&id)?)
    })
    .await?;
    Ok(match d {
        SweepDeleted::Gone => StatusCode::NO_CONTENT.into_response(),
        SweepDeleted::NotFound => return Err(not_found(&id)),
        SweepDeleted::NotFinished(status) => (
            StatusCode::CONFLICT,
            Json(json!({"error": {"code": "sweep_not_finished", "message": format!(
                "a child of sweep {id} is {}; cancel the sweep (POST /sweeps/{id}/cancel) and delete it once its children have ended",
                status.as_str())}})),
        )
            .into_response(),
    })
}
