//! The accept loop: HTTP/1.1 and HTTP/2 (prior knowledge) served by hyper, with
//! what `axum::serve` lacks: a deadline for a request's headers (a slow client
//! that dribbles them is disconnected; an idle keep-alive connection is closed
//! after the same time) and a cap on open connections (connection N+1 waits in
//! the listen backlog until one closes). Shutdown stops accepting, lets open
//! requests finish and closes idle connections.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto;
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

/// How the server treats connections.
#[derive(Debug, Clone, Copy)]
pub struct Connections {
    /// Time a client has to send a request's headers, from the first byte it
    /// may send (also the idle time of a keep-alive connection).
    pub header_timeout: Duration,
    /// Connections served at once.
    pub max: usize,
    /// After shutdown, time open connections get to finish their requests.
    pub drain: Duration,
}

/// Serve `app` on `listener` until `shutdown` completes, then drain.
pub async fn run(
    listener: TcpListener,
    app: Router,
    conns: Connections,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<()> {
    let mut builder = auto::Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(conns.header_timeout);
    builder
        .http2()
        .timer(TokioTimer::new())
        .keep_alive_interval(conns.header_timeout)
        .keep_alive_timeout(conns.header_timeout);
    let graceful = GracefulShutdown::new();
    let slots = Arc::new(Semaphore::new(conns.max.max(1)));
    tokio::pin!(shutdown);
    loop {
        let slot = tokio::select! {
            s = slots.clone().acquire_owned() => s.expect("the semaphore is never closed"),
            _ = &mut shutdown => break,
        };
        let stream = tokio::select! {
            r = listener.accept() => match r {
                Ok((stream, _peer)) => stream,
                Err(e) => {
                    accept_error(e).await;
                    continue;
                }
            },
            _ = &mut shutdown => break,
        };
        let _ = stream.set_nodelay(true);
        let service = TowerToHyperService::new(app.clone());
        let conn = builder
            .serve_connection_with_upgrades(TokioIo::new(stream), service)
            .into_owned();
        let conn = graceful.watch(conn);
        tokio::spawn(async move {
            if let Err(e) = conn.await {
                tracing::debug!("connection ended: {e}");
            }
            drop(slot);
        });
    }
    drop(listener);
    tokio::select! {
        _ = graceful.shutdown() => {}
        _ = tokio::time::sleep(conns.drain) => {
            tracing::warn!("connections still open after {:?}; closing them", conns.drain);
        }
    }
    Ok(())
}

/// A failed accept: a client that went away is nothing; running out of file
/// descriptors must not spin the loop, so wait a little before the next try.
async fn accept_error(e: std::io::Error) {
    use std::io::ErrorKind::*;
    if matches!(
        e.kind(),
        ConnectionAborted | ConnectionReset | ConnectionRefused | Interrupted
    ) {
        return;
    }
    tracing::error!("accept failed: {e}");
    tokio::time::sleep(Duration::from_millis(100)).await;
}
