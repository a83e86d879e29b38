//! The HTTP service: a thin axum shell around the scheduler. `jobs.rs` the job
//! endpoints, `sse.rs` the event streams, `error.rs` the error type, and here the
//! router, health, metrics, the OpenAPI document and the server loop.

pub mod error;
pub mod jobs;
pub mod sse;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{DefaultBodyLimit, State};
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::json;
use tower_http::compression::CompressionLayer;
use tower_http::cors::CorsLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::TraceLayer;

use crate::service::scheduler::Scheduler;

pub const OPENAPI: &str = include_str!("../../api/openapi.yaml");

#[derive(Clone)]
pub struct AppState {
    pub scheduler: Arc<Scheduler>,
    pub data_dir: PathBuf,
    pub max_body: usize,
}

pub fn router(state: AppState) -> Router {
    let max_body = state.max_body;
    Router::new()
        .route("/jobs", post(jobs::create).get(jobs::list))
        .route("/jobs/{id}", get(jobs::get).delete(jobs::delete))
        .route("/jobs/{id}/events", get(sse::events))
        .route("/jobs/{id}/cancel", post(jobs::cancel))
        .route("/jobs/{id}/artifacts/{name}", get(jobs::artifact))
        .route("/health", get(health))
        .route("/metrics", get(metrics))
        .route("/openapi.yaml", get(openapi))
        .fallback(|| async { error::ApiError::NotFound("no such endpoint".into()) })
        .layer(DefaultBodyLimit::max(max_body))
        .layer(CompressionLayer::new())
        .layer(CorsLayer::permissive())
        .layer(TimeoutLayer::with_status_code(
            axum::http::StatusCode::REQUEST_TIMEOUT,
            Duration::from_secs(30),
        ))
        .layer(TraceLayer::new_for_http())
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .with_state(state)
}

async fn health(State(st): State<AppState>) -> impl IntoResponse {
    let s = &st.scheduler;
    let health = s.health();
    let code = if health.is_ok() {
        axum::http::StatusCode::OK
    } else {
        axum::http::StatusCode::SERVICE_UNAVAILABLE
    };
    let status = match &health {
        Err(_) => "unhealthy",
        Ok(()) if s.is_shutting_down() => "shutting_down",
        Ok(()) => "ok",
    };
    (
        code,
        Json(json!({
            "status": status,
            "problem": health.err(),
            "queue_depth": s.queue_depth(),
            "queue_capacity": s.config.queue,
            "workers": s.config.workers,
            "workers_busy": s.busy_workers(),
        })),
    )
}

async fn metrics(State(st): State<AppState>) -> impl IntoResponse {
    let s = &st.scheduler;
    let mut out = String::new();
    out.push_str("# HELP msm_jobs Jobs in the store by status.\n# TYPE msm_jobs gauge\n");
    // the store is read on a blocking thread, never on the runtime
    if let Ok(counts) = jobs::blocking(&st, |s| Ok(s.store.count_by_status()?)).await {
        for (status, n) in counts {
            out.push_str(&format!("msm_jobs{{status=\"{}\"}} {n}\n", status.as_str()));
        }
    }
    out.push_str(
        "# HELP msm_queue_depth Jobs waiting for a worker.\n# TYPE msm_queue_depth gauge\n",
    );
    out.push_str(&format!("msm_queue_depth {}\n", s.queue_depth()));
    out.push_str("# HELP msm_workers_busy Workers running a job.\n# TYPE msm_workers_busy gauge\n");
    out.push_str(&format!("msm_workers_busy {}\n", s.busy_workers()));
    out.push_str("# HELP msm_workers Worker pool size.\n# TYPE msm_workers gauge\n");
    out.push_str(&format!("msm_workers {}\n", s.config.workers));
    let (secs, runs) = s.run_stats();
    out.push_str(
        "# HELP msm_job_seconds Wall time of finished job runs.\n# TYPE msm_job_seconds summary\n",
    );
    out.push_str(&format!(
        "msm_job_seconds_sum {secs}\nmsm_job_seconds_count {runs}\n"
    ));
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], out)
}

async fn openapi() -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "application/yaml")], OPENAPI)
}

/// Serve until SIGTERM or SIGINT, then shut down gracefully: refuse new jobs, let
/// running ones finish within `grace`, requeue the rest, close the streams.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    grace: Duration,
) -> std::io::Result<()> {
    let scheduler = state.scheduler.clone();
    let dispatcher = tokio::spawn(scheduler.clone().run());
    let app = router(state);
    let shutdown = async move {
        wait_for_signal().await;
        tracing::info!("shutting down: refusing new jobs, waiting for running ones");
        scheduler.shutdown(grace).await;
    };
    axum::serve(listener, app)
        .with_graceful_shutdown(shutdown)
        .await?;
    dispatcher.abort();
    Ok(())
}

async fn wait_for_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        if let Ok(mut s) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        {
            s.recv().await;
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
