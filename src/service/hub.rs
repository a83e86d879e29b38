//! Live fan-out of job events to SSE subscribers. Every event is first appended
//! to the store (which gives it its id), then published here; a subscriber that
//! falls behind is dropped and reconnects with Last-Event-ID to read the rest from
//! the store, so the solver never waits for a slow client.
//!
//! A job is opened when it is queued, but its broadcast channel (which holds
//! `CAPACITY` slots up front, about 80 KiB) is made only when a first
//! subscriber comes: a queue of thousands of jobs nobody watches costs a map
//! entry each.

use std::collections::HashMap;
use std::sync::Mutex;

use tokio::sync::broadcast;

use crate::service::event::EventRecord;

const CAPACITY: usize = 1024;

/// An open job: no channel until someone listens.
enum Slot {
    Open,
    Live(broadcast::Sender<EventRecord>),
}

#[derive(Default)]
pub struct Hub {
    channels: Mutex<HashMap<String, Slot>>,
}

impl Hub {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Slot>> {
        self.channels.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Open a job that is queued or about to run.
    pub fn open(&self, id: &str) {
        self.lock().entry(id.to_string()).or_insert(Slot::Open);
    }

    /// Publish to current subscribers (none is fine).
    pub fn publish(&self, id: &str, ev: EventRecord) {
        if let Some(Slot::Live(tx)) = self.lock().get(id) {
            let _ = tx.send(ev);
        }
    }

    /// Subscribe to an open job's live events; None if it is not open (ended,
    /// or never queued here).
    pub fn subscribe(&self, id: &str) -> Option<broadcast::Receiver<EventRecord>> {
        let mut map = self.lock();
        let slot = map.get_mut(id)?;
        Some(match slot {
            Slot::Live(tx) => tx.subscribe(),
            Slot::Open => {
                let (tx, rx) = broadcast::channel(CAPACITY);
                *slot = Slot::Live(tx);
                rx
            }
        })
    }

    /// Shutdown: every stream ends.
    pub fn close_all(&self) {
        self.lock().clear();
    }

    /// The job ended: subscribers see the stream close after its last event.
    pub fn close(&self, id: &str) {
        self.lock().remove(id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::event::EventKind;

    fn ev(seq: u64) -> EventRecord {
        EventRecord {
            seq,
            kind: EventKind::Progress,
            data: "{}".into(),
        }
    }

    #[test]
    fn channels_are_made_for_listeners_only() {
        let hub = Hub::default();
        hub.open("a");
        hub.open("b");
        // nobody listens to b: publishing to it is a no-op and makes no channel
        hub.publish("b", ev(1));
        assert!(matches!(hub.lock().get("b"), Some(Slot::Open)));
        let mut rx = hub.subscribe("a").unwrap();
        let mut rx2 = hub.subscribe("a").unwrap();
        hub.publish("a", ev(7));
        assert_eq!(rx.try_recv().unwrap().seq, 7);
        assert_eq!(rx2.try_recv().unwrap().seq, 7);
        hub.close("a");
        assert!(rx.try_recv().is_err());
        assert!(hub.subscribe("a").is_none());
        assert!(hub.subscribe("never").is_none());
    }
}
