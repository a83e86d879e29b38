//! `GET /jobs/{id}/events`: the job's event log as server-sent events. The log
//! after `Last-Event-ID` is replayed from the store, then live events follow from
//! the hub; the stream ends after the job's terminal event. Subscribing before
//! reading the log means no event falls between the two.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{self, Stream, StreamExt};
use tokio_stream::wrappers::BroadcastStream;

use crate::http::error::ApiError;
use crate::http::AppState;
use crate::service::store::EventRecord;

fn is_terminal(e: &EventRecord) -> bool {
    e.kind == "result"
        || e.kind == "error"
        || (e.kind == "status" && e.data.contains("\"canceled\""))
}

fn to_event(e: EventRecord) -> Result<Event, Infallible> {
    Ok(Event::default()
        .id(e.seq.to_string())
        .event(e.kind)
        .data(e.data))
}

pub async fn events(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let last: u64 = match headers.get("last-event-id") {
        None => 0,
        Some(v) => v
            .to_str()
            .ok()
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| {
                ApiError::BadRequest("Last-Event-ID must be an event id (integer)".into())
            })?,
    };
    let store = st.scheduler.store.clone();
    if store.get(&id)?.is_none() {
        return Err(ApiError::NotFound(format!("no job with id {id}")));
    }
    let live = st.scheduler.hub.subscribe(&id);
    let replay = store.events_after(&id, last)?;
    let ended = replay.iter().any(is_terminal);
    let seen = replay.last().map(|e| e.seq).unwrap_or(last);
    let live_stream = match (ended, live) {
        (false, Some(rx)) => BroadcastStream::new(rx)
            // a lagging client is cut off; it reconnects with Last-Event-ID
            .take_while(|r| std::future::ready(r.is_ok()))
            .filter_map(|r| std::future::ready(r.ok()))
            .filter(move |e| std::future::ready(e.seq > seen))
            .scan(false, |done, e| {
                if *done {
                    return std::future::ready(None);
                }
                *done = is_terminal(&e);
                std::future::ready(Some(e))
            })
            .boxed(),
        _ => stream::empty().boxed(),
    };
    let s = stream::iter(replay).chain(live_stream).map(to_event);
    Ok(Sse::new(s).keep_alive(
        KeepAlive::new()
            .interval(Duration::from_secs(10))
            .text("keep-alive"),
    ))
}
