//! `GET /health`: the service's health now, built from a list of component
//! checks (`service::health`), each run on a blocking thread. 200 for `ok`,
//! `degraded` and `shutting_down`; 503 for `unhealthy`, the one state a load
//! balancer or orchestrator should act on (take the instance out, until it
//! answers 200 again: it recovers by itself, with no restart).

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::IntoResponse;
use axum::Json;

use crate::http::responses::{Health, HealthCheck};
use crate::http::AppState;
use crate::service::disk::Component;
use crate::service::health::{self, Check, Level};
use crate::service::store::Dispatch;

/// Every component's check, now (blocking): the store's, and the disk's
/// (probed by the caller, which reports its figures too).
fn checks(st: &AppState, disk: &Component) -> Vec<Check> {
    vec![health::store(&st.scheduler.watched), disk.check()]
}

/// Health now: the job store, the disk, the queue and the workers.
#[utoipa::path(get, path = "/health", operation_id = "health", tag = "service",
    security(()),
    responses(
        (status = 200, description = "Healthy, degraded (it serves, slowly or near a limit) or shutting down", body = Health),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, description = "Unhealthy: a component cannot accept jobs now (the job store does not answer, or the disk is full or cannot be written)", body = Health),
    ))]
pub async fn health(State(st): State<AppState>) -> impl IntoResponse {
    let s = st.scheduler.clone();
    // a store in this process answers its ping without a call (the checks do
    // not block): answered here, fast under load; a database is pinged on a
    // blocking thread
    // the disk is probed here: a statvfs and an access per directory take
    // microseconds, less than the hop to a blocking thread would under load
    let disk = s.config.disk.component();
    let checks = if s.store.dispatch() == Dispatch::Memory {
        checks(&st, &disk)
    } else {
        let (st, disk) = (st.clone(), disk.clone());
        tokio::task::spawn_blocking(move || checks(&st, &disk))
            .await
            .unwrap_or_else(|e| {
                vec![Check {
                    component: "health",
                    level: Level::Unhealthy,
                    problem: Some(format!("the health check failed: {e}")),
                }]
            })
    };
    let worst = checks.iter().map(|c| c.level).max().unwrap_or(Level::Ok);
    let code = if worst == Level::Unhealthy {
        StatusCode::SERVICE_UNAVAILABLE
    } else {
        StatusCode::OK
    };
    let status = match worst {
        Level::Ok if s.is_shutting_down() => "shutting_down",
        l => l.as_str(),
    };
    let problem = checks.iter().find_map(|c| c.problem.clone());
    (
        code,
        Json(Health {
            status,
            problem,
            checks: checks
                .into_iter()
                .map(|c| HealthCheck {
                    component: c.component,
                    status: c.level.as_str(),
                    problem: c.problem,
                })
                .collect(),
            queue_depth: s.queue_depth() as u64,
            queue_capacity: s.config.queue as u64,
            workers: s.config.workers as u64,
            workers_busy: s.busy_workers() as u64,
            disk,
        }),
    )
}
