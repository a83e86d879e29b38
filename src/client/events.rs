//! A job's event stream that resumes itself: when the connection drops (or
//! ends, or goes silent) before the job's terminal `status` event, it
//! reconnects with `Last-Event-ID` set to the last event it passed on, after
//! a backoff, at most `Retry::max_retries` times in a row; events it has
//! passed on already are never passed on again. A stream asked for after
//! the job's last event ends with no event (the server's answer is empty
//! and the job has ended).

use std::pin::Pin;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;
use std::task::{Context, Poll};

use futures_util::stream::{self, BoxStream, Stream, StreamExt};

use crate::client::sse::{Parser, RawEvent};
use crate::client::{Client, Error, Event, Result};

/// The events of one job, to its terminal `status` event: a [`Stream`] of
/// `Result<Event>` (or call [`Events::next`]). It ends after the terminal
/// event; an error that ends it early (the job is unknown, the token is
/// refused, the retries ran out: [`Error::StreamLost`]) is its last item.
///
/// ```no_run
/// # async fn demo(client: msm::client::Client, id: &str) -> msm::client::Result<()> {
/// let mut events = client.events(id);
/// while let Some(event) = events.next().await {
///     let event = event?;
///     println!("{} {}", event.id, event.kind());
/// }
/// println!("resumed {} times", events.reconnects());
/// # Ok(())
/// # }
/// ```
pub struct Events {
    inner: BoxStream<'static, Result<Event>>,
    seen: Arc<Seen>,
}

/// What the caller can read while the stream runs.
#[derive(Default)]
struct Seen {
    /// The last event id passed on, plus one (0: none yet).
    last: AtomicU64,
    reconnects: AtomicU32,
}

impl Seen {
    fn last(&self) -> Option<u64> {
        self.last.load(Ordering::Relaxed).checked_sub(1)
    }
}

struct State {
    client: Client,
    id: String,
    last: Option<u64>,
    body: Option<BoxStream<'static, reqwest::Result<bytes::Bytes>>>,
    parser: Parser,
    /// Items read and not yet passed on.
    pending: std::collections::VecDeque<Result<Event>>,
    /// Connection attempts failed in a row (reset by each new event).
    failures: u32,
    /// Why the last connection ended.
    cause: Option<Error>,
    /// A connection has been made once (later ones are reconnections).
    connected: bool,
    /// New events the current connection carried.
    fresh: usize,
    done: bool,
    seen: Arc<Seen>,
}

impl Events {
    pub(crate) fn new(client: Client, id: String, last: Option<u64>) -> Events {
        let seen = Arc::new(Seen::default());
        seen.last
            .store(last.map_or(0, |l| l.saturating_add(1)), Ordering::Relaxed);
        let state = State {
            client,
            id,
            last,
            body: None,
            parser: Parser::default(),
            pending: Default::default(),
            failures: 0,
            cause: None,
            connected: false,
            fresh: 0,
            done: false,
            seen: seen.clone(),
        };
        let inner = stream::unfold(state, |mut st| async move {
            let item = st.next_event().await?;
            Some((item, st))
        })
        .boxed();
        Events { inner, seen }
    }

    /// The next event, or `None` after the terminal one (or after an error
    /// that ended the stream).
    pub async fn next(&mut self) -> Option<Result<Event>> {
        StreamExt::next(self).await
    }

    /// The id of the last event passed on (what a resume sends as
    /// `Last-Event-ID`).
    pub fn last_event_id(&self) -> Option<u64> {
        self.seen.last()
    }

    /// How many times the stream reconnected.
    pub fn reconnects(&self) -> u32 {
        self.seen.reconnects.load(Ordering::Relaxed)
    }
}

impl Stream for Events {
    type Item = Result<Event>;

    fn poll_next(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Self::Item>> {
        self.inner.as_mut().poll_next(cx)
    }
}

impl State {
    async fn next_event(&mut self) -> Option<Result<Event>> {
        loop {
            if let Some(item) = self.pending.pop_front() {
                if item.as_ref().is_ok_and(Event::is_terminal) {
                    self.done = true;
                    self.body = None;
                    self.pending.clear();
                }
                return Some(item);
            }
            if self.done {
                return None;
            }
            if self.body.is_none() {
                if let Err(e) = self.connect().await {
                    self.done = true;
                    return Some(Err(e));
                }
                continue;
            }
            let idle = self.client.retry().idle_timeout;
            let body = self.body.as_mut().expect("connected");
            match tokio::time::timeout(idle, body.next()).await {
                Ok(Some(Ok(chunk))) => {
                    let mut raw = Vec::new();
                    self.parser.push(&chunk, &mut raw);
                    for r in raw {
                        self.take(r);
                        if self.body.is_none() {
                            break; // the server said to reconnect
                        }
                    }
                }
                Ok(Some(Err(e))) => self.dropped(Error::Http(e)),
                Ok(None) => {
                    // a whole answer without a new event: the job may have
                    // ended at or before the last id asked after
                    if self.fresh == 0 && job_has_ended(&self.client, &self.id).await {
                        self.done = true;
                        self.body = None;
                        continue;
                    }
                    self.dropped(Error::Protocol(
                        "the stream ended before the job's terminal status event".into(),
                    ))
                }
                Err(_) => self.dropped(Error::Protocol(format!(
                    "nothing arrived for {} s",
                    idle.as_secs()
                ))),
            }
        }
    }

    /// The connection is lost: the next round reconnects.
    fn dropped(&mut self, cause: Error) {
        self.body = None;
        self.failures += 1;
        self.cause = Some(cause);
    }

    /// (Re)connect after the backoff the failures so far call for.
    async fn connect(&mut self) -> Result<()> {
        let retry = self.client.retry();
        loop {
            if self.failures > retry.max_retries {
                return Err(Error::StreamLost {
                    job: self.id.clone(),
                    last_event_id: self.last,
                    attempts: self.failures - 1,
                    cause: Box::new(
                        self.cause
                            .take()
                            .unwrap_or_else(|| Error::Protocol("the connection was lost".into())),
                    ),
                });
            }
            if self.failures > 0 {
                let mut wait = retry.backoff(self.failures);
                if let Some(Error::Api(a)) = &self.cause {
                    if let Some(after) = a.retry_after {
                        wait = wait.max(after.min(retry.max_backoff));
                    }
                }
                tokio::time::sleep(wait).await;
            }
            if self.connected {
                self.seen.reconnects.fetch_add(1, Ordering::Relaxed);
            }
            match self.client.open_events(&self.id, self.last).await {
                Ok(resp) => {
                    self.connected = true;
                    self.fresh = 0;
                    self.parser.reset();
                    self.body = Some(resp.bytes_stream().boxed());
                    return Ok(());
                }
                Err(e) if e.is_transient() => {
                    self.connected = true;
                    self.failures += 1;
                    self.cause = Some(e);
                }
                // an unknown job, a refused token: no retry helps
                Err(e) => return Err(e),
            }
        }
    }

    /// One event off the wire: queued to pass on if it is new.
    fn take(&mut self, raw: RawEvent) {
        let Some(id) = raw.id.as_deref().and_then(|s| s.trim().parse::<u64>().ok()) else {
            self.pending.push_back(Err(Error::Protocol(format!(
                "a `{}` event without a numeric id",
                raw.event
            ))));
            return;
        };
        if id <= self.last.unwrap_or(0) {
            // not a new event: a repeat, or the `error` the server sends
            // (with the last id) when it cannot read the log: reconnect
            if raw.event == "error" {
                self.dropped(Error::Protocol(format!(
                    "the server could not read the event log: {}",
                    raw.data
                )));
            }
            return;
        }
        self.last = Some(id);
        self.fresh += 1;
        self.seen.last.store(id + 1, Ordering::Relaxed);
        self.failures = 0;
        self.cause = None;
        self.pending.push_back(
            Event::parse(id, &raw.event, &raw.data)
                .map_err(|e| Error::Protocol(format!("event {id} ({}): {e}", raw.event))),
        );
    }
}

/// The job's status says it has ended (a failed look says no).
async fn job_has_ended(client: &Client, id: &str) -> bool {
    client.summary(id).await.is_ok_and(|j| {
        matches!(
            j.get("status").and_then(serde_json::Value::as_str),
            Some("succeeded" | "failed" | "canceled")
        )
    })
}
