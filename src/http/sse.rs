//! `GET /jobs/{id}/events`: the job's event log as server-sent events. The log
//! after `Last-Event-ID` is replayed from the store in pages (each read on a
//! blocking thread), then live events follow from the hub; the stream ends
//! after the job's terminal status event, its last. Subscribing before reading
//! the log means no event falls between the two. On a shared store (several
//! instances) the job may run elsewhere: the log is read again whenever the
//! store's notifications say it grew.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, KeepAliveStream, Sse};
use futures_util::stream::{self, BoxStream, Stream, StreamExt};
use tokio::sync::broadcast;
use tokio_stream::wrappers::BroadcastStream;

use crate::http::error::ApiError;
use crate::http::jobs::blocking;
use crate::http::AppState;
use crate::service::event::EventRecord;
use crate::service::failure;
use crate::service::store::Wake;

/// Events read from the store per page of a replay.
const PAGE: usize = 256;

fn to_event(e: EventRecord) -> Result<Event, Infallible> {
    Ok(Event::default()
        .id(e.seq.to_string())
        .event(e.kind.as_str())
        .data(e.data))
}

/// Replay state: the last seq sent, and whether the log has ended.
struct Replay {
    st: AppState,
    id: String,
    after: u64,
    done: bool,
}

/// The stored log after `after`, page by page; the stream yields pages and
/// ends after the page holding the terminal event or a short page. A store
/// error ends it with a (not stored) `error` event.
fn replay(st: AppState, id: String, after: u64) -> impl Stream<Item = Vec<EventRecord>> {
    stream::unfold(
        Replay {
            st,
            id,
            after,
            done: false,
        },
        |mut r| async move {
            if r.done {
                return None;
            }
            let (id, after) = (r.id.clone(), r.after);
            match read_through_outage(&r.st, move |s| {
                Ok(s.store.events_after(&id, after, PAGE)?)
            })
            .await
            {
                Ok(page) => {
                    if page.len() < PAGE || page.iter().any(EventRecord::is_terminal) {
                        r.done = true;
                    }
                    if let Some(last) = page.last() {
                        r.after = last.seq;
                    }
                    if page.is_empty() {
                        return None;
                    }
                    Some((page, r))
                }
                Err(_) => {
                    r.done = true;
                    Some((vec![store_error(r.after)], r))
                }
            }
        },
    )
}

/// Follow state on a shared store: the last seq sent, the notifications.
struct Follow {
    st: AppState,
    id: String,
    after: u64,
    wakes: Option<broadcast::Receiver<Wake>>,
    done: bool,
    /// The job had ended (or the server is stopping) at the last empty read.
    last_look: bool,
}

/// The longest a follower waits before it reads the log again without a
/// notification (one lost on a dropped connection delays events this much).
const POLL: Duration = Duration::from_secs(1);

/// On a shared store a job may run on another instance: its log is read
/// from the store in pages, and again whenever a notification says it grew
/// (or after `POLL` at most), until the terminal event.
fn follow(
    st: AppState,
    id: String,
    after: u64,
    wakes: broadcast::Receiver<Wake>,
) -> impl Stream<Item = Vec<EventRecord>> {
    stream::unfold(
        Follow {
            st,
            id,
            after,
            wakes: Some(wakes),
            done: false,
            last_look: false,
        },
        |mut f| async move {
            if f.done {
                return None;
            }
            loop {
                let (id, after) = (f.id.clone(), f.after);
                let read = read_through_outage(&f.st, move |s| {
                    Ok(s.store.events_after(&id, after, PAGE)?)
                })
                .await;
                match read {
                    Ok(page) if !page.is_empty() => {
                        f.after = page.last().map_or(f.after, |e| e.seq);
                        f.done = page.iter().any(EventRecord::is_terminal);
                        return Some((page, f));
                    }
                    Ok(_) => {
                        // nothing new: the stream ends if the job has ended
                        // (a resume after its last event) or is gone, or the
                        // server is stopping; else it waits for more. An end
                        // seen after the read is read once more (its events
                        // were committed with it).
                        if f.last_look {
                            return None;
                        }
                        let id = f.id.clone();
                        let ended = read_through_outage(&f.st, move |s| Ok(s.store.get(&id)?))
                            .await
                            .map(|j| j.is_none_or(|j| j.status.is_terminal()))
                            .unwrap_or(true);
                        if ended || f.st.scheduler.is_shutting_down() {
                            f.last_look = true;
                            continue;
                        }
                        wait_for_events(&mut f.wakes, &f.id).await
                    }
                    Err(_) => {
                        f.done = true;
                        return Some((vec![store_error(f.after)], f));
                    }
                }
            }
        },
    )
}

/// A read of the store for a stream: while the store cannot be reached, it
/// is read again every `POLL` (the stream stays open, with its keep-alives,
/// and goes on from the last event sent when the store answers); a server
/// that stops, or another error, ends the stream.
async fn read_through_outage<T, F>(st: &AppState, f: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: Fn(&crate::service::scheduler::Scheduler) -> Result<T, ApiError> + Send + Sync + 'static,
{
    let f = std::sync::Arc::new(f);
    loop {
        let g = f.clone();
        match blocking(st, move |s| g(s)).await {
            Err(ApiError::StoreUnavailable(_)) if !st.scheduler.is_shutting_down() => {
                tokio::time::sleep(POLL).await
            }
            other => return other,
        }
    }
}

/// Wait for a notification of new events of job `id`, or `POLL` at most.
async fn wait_for_events(wakes: &mut Option<broadcast::Receiver<Wake>>, id: &str) {
    let Some(rx) = wakes.as_mut() else {
        tokio::time::sleep(POLL).await;
        return;
    };
    let _ = tokio::time::timeout(POLL, async {
        loop {
            match rx.recv().await {
                Ok(Wake::Events(j)) if j == id => return,
                Ok(_) => {}
                Err(broadcast::error::RecvError::Lagged(_)) => return,
                Err(broadcast::error::RecvError::Closed) => std::future::pending::<()>().await,
            }
        }
    })
    .await;
}

/// The (not stored) event that ends a stream whose log cannot be read.
fn store_error(after: u64) -> EventRecord {
    EventRecord {
        seq: after,
        kind: crate::service::event::EventKind::Error,
        data: failure(
            "store",
            "store",
            "the event log cannot be read; reconnect later",
        )
        .to_string(),
    }
}

/// The job's events as server-sent events.
///
/// Events: `status` ({status, attempt?, reason?}), `progress` ({stage,
/// stage_fraction, fraction (overall), eta_seconds (null until there is a
/// pace), iteration?, residual?, ...}, a few per second at most), `scene`
/// ({index, result}), then `result` (the whole result) or `error` ({error}),
/// and last exactly one terminal `status` event (succeeded, failed or
/// canceled); the stream ends after it. Every event has an increasing `id`;
/// with `Last-Event-ID` exactly the events after it are sent. A finished job's
/// whole log is replayed. Idle streams get keep-alive comments. The stream of a
/// job requeued by a shutdown ends after its `status` {status: queued} event;
/// reconnect with Last-Event-ID.
#[utoipa::path(get, path = "/jobs/{id}/events", operation_id = "job_events", tag = "jobs",
    params(crate::http::openapi::JobId,
        ("Last-Event-ID" = Option<String>, Header, pattern = "^[0-9]{1,19}$",
            description = "The id of the last event received: only the events after it are sent")),
    security(("bearer" = []), ("query_token" = [])),
    responses(
        (status = 200, description = "The event stream: one `StreamEvent` per event (`id`, `event` and `data` lines; `data` is JSON), and keep-alive comments",
            content_type = "text/event-stream", body = crate::http::responses::StreamEvent),
        (status = 400, description = "Last-Event-ID is not a non-negative integer (`bad_request`)", body = crate::http::responses::ErrorResponse),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, response = crate::http::openapi::NotFound),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn events(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Sse<KeepAliveStream<BoxStream<'static, Result<Event, Infallible>>>>, ApiError> {
    let last: u64 = match headers.get("last-event-id") {
        None => 0,
        // an event's id as it was sent: 1 to 19 decimal digits
        Some(v) => v
            .to_str()
            .ok()
            .map(str::trim)
            .filter(|s| (1..=19).contains(&s.len()) && s.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| {
                ApiError::BadRequest(
                    "Last-Event-ID must be an event id (1 to 19 decimal digits)".into(),
                )
            })?,
    };
    crate::http::jobs::require_job(&st, &id).await?;
    let keep_alive = KeepAlive::new()
        .interval(Duration::from_secs(10))
        .text("keep-alive");
    // no frame after the terminal event: the log's stream marks it as it
    // passes (both streams are polled by this one task, so the frames see
    // the mark before they are polled again), and the frames end there; a
    // frame already waiting out the rate limit when the run ended would
    // otherwise follow it
    let ended = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let frames = frame_stream(&st, &id, ended.clone());
    let s = job_stream(st, id, last).map(move |e| {
        if e.is_terminal() {
            ended.store(true, std::sync::atomic::Ordering::SeqCst);
        }
        to_event(e)
    });
    let s = stream::select(s, frames.map(Ok));
    Ok(Sse::new(s.boxed()).keep_alive(keep_alive))
}

/// A running job's frames for one stream (service/frames.rs): the newest
/// one not yet sent, at most `max_frame_rate` a second and
/// `max_frame_bytes` in all, as `frame` events (no id: a reconnection
/// resumes the log, and frames go on from the newest). `skipped` counts the
/// frames this stream did not send since the run's first. Empty for a job
/// not running on this instance; over once `ended` (the job's terminal
/// event has been sent).
fn frame_stream(
    st: &AppState,
    id: &str,
    ended: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> BoxStream<'static, Event> {
    let Some(rx) = st.scheduler.frames.subscribe(id) else {
        return stream::empty().boxed();
    };
    struct S {
        rx: tokio::sync::watch::Receiver<
            Option<std::sync::Arc<crate::service::frames::FrameEvent>>,
        >,
        next: tokio::time::Instant,
        sent: Option<u64>,
        bytes: u64,
        id: String,
        ended: std::sync::Arc<std::sync::atomic::AtomicBool>,
    }
    let gap = Duration::from_secs_f64(1.0 / st.scheduler.config.max_frame_rate.max(1e-3));
    let budget = st.scheduler.config.limits.max_frame_bytes;
    let s = S {
        rx,
        next: tokio::time::Instant::now(),
        sent: None,
        bytes: 0,
        id: id.to_string(),
        ended,
    };
    stream::unfold(s, move |mut s| async move {
        loop {
            tokio::time::sleep_until(s.next).await;
            s.rx.changed().await.ok()?;
            if s.ended.load(std::sync::atomic::Ordering::SeqCst) {
                return None;
            }
            let Some(f) = s.rx.borrow_and_update().clone() else {
                continue;
            };
            if s.sent.is_some_and(|k| f.index <= k) {
                continue;
            }
            let skipped = f.index - s.sent.map_or(0, |k| k + 1);
            let data = format!("{{\"skipped\":{skipped},{}", &f.body[1..]);
            s.bytes += data.len() as u64;
            if s.bytes > budget {
                tracing::warn!(job = %s.id, "a stream's frames reached --max-frame-mib: no more frames on it");
                return None;
            }
            s.sent = Some(f.index);
            s.next = tokio::time::Instant::now() + gap;
            return Some((Event::default().event("frame").data(data), s));
        }
    })
    .boxed()
}

/// A job's log after `last`, then its live events, to its terminal event:
/// replayed from the store and followed through the hub, or, on a store that
/// announces its events (`wakes`: a shared one, whose jobs may run on other
/// instances), read again whenever a notification says it grew. Also the sweep stream's
/// source, one per child.
pub fn job_stream(st: AppState, id: String, last: u64) -> BoxStream<'static, EventRecord> {
    // subscribed before the first read: no notification falls in between
    if let Some(wakes) = st.scheduler.store.wakes() {
        return follow(st, id, last, wakes).flat_map(stream::iter).boxed();
    }
    let live = st.scheduler.hub.subscribe(&id);
    // replay, remembering the last seq and whether the log ended
    let seen = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(last));
    let ended = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (seen2, ended2) = (seen.clone(), ended.clone());
    let replayed = replay(st.clone(), id, last).flat_map(move |page| {
        use std::sync::atomic::Ordering;
        if let Some(l) = page.last() {
            seen2.store(l.seq, Ordering::SeqCst);
        }
        if page
            .iter()
            .any(|e| e.is_terminal() || e.seq >= u64::MAX - 1)
        {
            ended2.store(true, Ordering::SeqCst);
        }
        stream::iter(page)
    });
    let live_stream = stream::once(async move {
        use std::sync::atomic::Ordering;
        let (ended, seen) = (ended.load(Ordering::SeqCst), seen.load(Ordering::SeqCst));
        match (ended, live) {
            (false, Some(rx)) => BroadcastStream::new(rx)
                // a lagging client is cut off; it reconnects with Last-Event-ID
                .take_while(|r| std::future::ready(r.is_ok()))
                .filter_map(|r| std::future::ready(r.ok()))
                .filter(move |e| std::future::ready(e.seq > seen))
                .scan(false, |done, e| {
                    if *done {
                        return std::future::ready(None);
                    }
                    *done = e.is_terminal();
                    std::future::ready(Some(e))
                })
                .boxed(),
            _ => stream::empty().boxed(),
        }
    })
    .flatten();
    replayed.chain(live_stream).boxed()
}
