//! The HTTP service: a thin axum shell around the scheduler. `jobs.rs` the job
//! endpoints, `inputs.rs` the uploaded inputs', `sse.rs` the event streams, `auth.rs` the bearer token, `body.rs`
//! the job body's media type and timed read, `error.rs`
//! the error type, `health.rs` the health check, `responses.rs` the response bodies, `openapi.rs` the routes with
//! their OpenAPI operations and the document, `server.rs` the accept loop;
//! here the router with its middleware, metrics and the serve entry
//! point.

pub mod artifacts;
pub mod auth;
pub mod body;
pub mod cache;
pub mod dashboard;
pub mod error;
pub mod health;
pub mod inputs;
pub mod jobs;
pub mod openapi;
pub mod responses;
pub mod server;
pub mod spec;
pub mod sse;
pub mod sweeps;
pub mod view;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{header, HeaderName, HeaderValue, Method};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::Router;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::TraceLayer;

use crate::service::scheduler::Scheduler;

#[derive(Clone)]
pub struct AppState {
    pub scheduler: Arc<Scheduler>,
    /// Where job artifacts are (shared by the instances of a shared store).
    pub artifacts: PathBuf,
    pub max_body: usize,
    /// Largest upload (`POST /inputs`), in bytes.
    pub max_input: u64,
    /// Bound on a request: the whole of a quick one, the body of POST /jobs.
    pub request_timeout: Duration,
}

/// Who may call the service, and from which web pages.
#[derive(Clone, Debug, Default)]
pub struct Access {
    /// When set, every endpoint but /health, /metrics and the OpenAPI
    /// document needs it.
    pub token: Option<auth::Token>,
    /// Origins whose pages may call the API (CORS); none by default.
    pub cors_origins: Vec<HeaderValue>,
}

/// A CORS origin as given on the command line: `scheme://host[:port]`, exactly
/// what a browser sends in its `Origin` header.
pub fn parse_origin(text: &str) -> Result<HeaderValue, String> {
    let rest = text
        .strip_prefix("https://")
        .or_else(|| text.strip_prefix("http://"))
        .ok_or_else(|| format!("origin {text:?} must start with http:// or https://"))?;
    if rest.is_empty() || rest.contains(['/', '?', '#', '*', ' ']) {
        return Err(format!(
            "origin {text:?} must be scheme://host[:port], without a path or wildcard"
        ));
    }
    HeaderValue::from_str(text).map_err(|_| format!("origin {text:?} is not a valid header value"))
}

fn cors(origins: &[HeaderValue]) -> CorsLayer {
    CorsLayer::new()
        .allow_origin(AllowOrigin::list(origins.iter().cloned()))
        .allow_methods([Method::GET, Method::HEAD, Method::POST, Method::DELETE])
        .allow_headers([
            header::AUTHORIZATION,
            header::CONTENT_TYPE,
            HeaderName::from_static("last-event-id"),
            HeaderName::from_static("idempotency-key"),
            header::IF_NONE_MATCH,
        ])
        .expose_headers([
            header::LOCATION,
            header::RETRY_AFTER,
            HeaderName::from_static("x-request-id"),
            header::ETAG,
        ])
        .max_age(Duration::from_secs(600))
}

/// Answer 408 when a quick request takes longer than the request timeout.
async fn within(State(limit): State<Duration>, req: Request, next: Next) -> Response {
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(resp) => resp,
        Err(_) => error::ApiError::Timeout(format!(
            "the request took longer than {} s",
            limit.as_secs_f64()
        ))
        .into_response(),
    }
}

/// A request's log span: method, path (never the query, which may hold a
/// token) and request id.
fn span(req: &Request) -> tracing::Span {
    let id = req
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!("request", method = %req.method(), path = %req.uri().path(), request_id = %id)
}

/// The router and the OpenAPI document of a server with these limits; the
/// router serves the document (see [`router`]).
pub fn routes(
    limits: &crate::job::Limits,
    request_timeout: Duration,
) -> (Router<AppState>, serde_json::Value) {
    let (bounded, own_timing) = openapi::routes();
    // Bounded as a whole by the request timeout. POST /jobs bounds the reading
    // of its body only, so that admission and the durable commit always run to
    // their answer; an event stream is unbounded.
    let bounded = bounded.route_layer(middleware::from_fn_with_state(request_timeout, within));
    openapi::assemble(bounded, own_timing, limits)
}

pub fn router(state: AppState, access: &Access) -> Router {
    let max_body = state.max_body;
    let (app, doc) = routes(&state.scheduler.config.limits, state.request_timeout);
    let doc = openapi::for_server(doc, access.token.is_some());
    let mut app = app
        .merge(
            dashboard::routes().route_layer(middleware::from_fn_with_state(
                state.request_timeout,
                within,
            )),
        )
        .layer(axum::Extension(Arc::new(openapi::Documents::render(&doc))))
        .fallback(|| async { error::ApiError::NotFound("no such endpoint".into()) })
        .layer(CatchPanicLayer::custom(error::on_panic))
        .layer(middleware::from_fn(error::conceal))
        .layer(DefaultBodyLimit::max(max_body))
        .layer(compression());
    if let Some(token) = &access.token {
        app = app.layer(middleware::from_fn_with_state(token.clone(), auth::require));
    }
    if !access.cors_origins.is_empty() {
        app = app.layer(cors(&access.cors_origins));
    }
    app.layer(middleware::from_fn(cache::default_no_store))
        .layer(TraceLayer::new_for_http().make_span_with(span))
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .with_state(state)
}

/// gzip (fastest level) when the client accepts it, for text: never for the
/// event stream, images, or the already compressed artifacts.
fn compression() -> CompressionLayer<impl tower_http::compression::Predicate> {
    use tower_http::compression::predicate::{DefaultPredicate, NotForContentType, Predicate};
    let predicate = DefaultPredicate::new()
        .and(NotForContentType::const_new("application/zip"))
        .and(NotForContentType::const_new("application/gzip"))
        .and(NotForContentType::const_new("application/octet-stream"));
    CompressionLayer::new()
        .quality(tower_http::CompressionLevel::Fastest)
        .compress_when(predicate)
}

/// Prometheus metrics: `msm_jobs` by status, `msm_queue_depth`,
/// `msm_workers_busy`, `msm_workers`, `msm_store_failures_total` by
/// operation, `msm_job_seconds`, the artifact directory's
/// `msm_artifact_bytes` and `msm_artifact_files`, and the disks'
/// `msm_disk_free_bytes` (by directory) and `msm_disk_reserve_bytes`.
#[utoipa::path(get, path = "/metrics", operation_id = "metrics", tag = "service",
    security(()),
    responses(
        (status = 200, description = "Prometheus text exposition format", content_type = "text/plain", body = String),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
    ))]
pub async fn metrics(State(st): State<AppState>) -> impl IntoResponse {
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
    out.push_str(
        "# HELP msm_store_failures_total Failed calls to the job store since start, by operation.\n# TYPE msm_store_failures_total counter\n",
    );
    for (op, n) in s.watched.failures() {
        out.push_str(&format!(
            "msm_store_failures_total{{operation=\"{op}\"}} {n}\n"
        ));
    }
    let (secs, runs) = s.run_stats();
    out.push_str(
        "# HELP msm_job_seconds Wall time of finished job runs.\n# TYPE msm_job_seconds summary\n",
    );
    out.push_str(&format!(
        "msm_job_seconds_sum {secs}\nmsm_job_seconds_count {runs}\n"
    ));
    // the artifact directory, measured (not counted), on a blocking thread
    let dir = st.artifacts.clone();
    if let Ok((bytes, files)) = tokio::task::spawn_blocking(move || disk_usage(&dir)).await {
        out.push_str(
            "# HELP msm_artifact_bytes Bytes of the artifact files on disk.\n# TYPE msm_artifact_bytes gauge\n",
        );
        out.push_str(&format!("msm_artifact_bytes {bytes}\n"));
        out.push_str(
            "# HELP msm_artifact_files Artifact files on disk.\n# TYPE msm_artifact_files gauge\n",
        );
        out.push_str(&format!("msm_artifact_files {files}\n"));
    }
    let disk = st.scheduler.config.disk.clone();
    if let Ok(lines) = tokio::task::spawn_blocking(move || disk.metrics()).await {
        out.push_str(&lines);
    }
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], out)
}

/// Bytes and files under `dir` (the artifact directory: one directory per
/// job); a missing directory holds nothing.
fn disk_usage(dir: &std::path::Path) -> (u64, u64) {
    let (mut bytes, mut files) = (0, 0);
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            match e.metadata() {
                Ok(m) if m.is_dir() => stack.push(e.path()),
                Ok(m) => {
                    bytes += m.len();
                    files += 1;
                }
                Err(_) => {}
            }
        }
    }
    (bytes, files)
}

/// The signals that stop the server (SIGTERM, SIGINT), installed when this
/// is called: before the listening line is printed, so that a SIGTERM sent
/// as soon as a client reads it stops the server gracefully instead of
/// killing it by the signal's default action.
pub fn stop_signals() -> std::io::Result<impl std::future::Future<Output = ()> + Send + 'static> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        let mut term = signal(SignalKind::terminate())?;
        let mut int = signal(SignalKind::interrupt())?;
        Ok(async move {
            tokio::select! {
                _ = term.recv() => {},
                _ = int.recv() => {},
            }
        })
    }
    #[cfg(not(unix))]
    {
        Ok(async {
            let _ = tokio::signal::ctrl_c().await;
        })
    }
}

/// Serve until `stop` ([`stop_signals`]), then shut down gracefully: refuse new jobs, let
/// running ones finish within `grace`, requeue the rest, close the streams, and
/// let the open requests finish.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    access: &Access,
    conns: server::Connections,
    grace: Duration,
    stop: impl std::future::Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let scheduler = state.scheduler.clone();
    let dispatcher = tokio::spawn(scheduler.clone().run());
    let app = router(state, access);
    let shutdown = async move {
        stop.await;
        tracing::info!("shutting down: refusing new jobs, waiting for running ones");
        scheduler.shutdown(grace).await;
    };
    server::run(listener, app, conns, shutdown).await?;
    dispatcher.abort();
    Ok(())
}
