//! Live fan-out of job events to SSE subscribers. Every event is first appended
//! to the store (which gives it its id), then published here; a subscriber that
//! falls behind is dropped and reconnects with Last-Event-ID to read the rest from
//! the store, so the solver never waits for a slow client.

use std::collections::HashMap;
use std::sync::Mutex;

use tokio::sync::broadcast;

use crate::service::event::EventRecord;

const CAPACITY: usize = 1024;

#[derive(Default)]
pub struct Hub {
    channels: Mutex<HashMap<String, broadcast::Sender<EventRecord>>>,
}

impl Hub {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, broadcast::Sender<EventRecord>>> {
        self.channels.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Open the channel of a job about to run.
    pub fn open(&self, id: &str) {
        self.lock()
            .entry(id.to_string())
            .or_insert_with(|| broadcast::channel(CAPACITY).0);
    }

    /// Publish to current subscribers (none is fine).
    pub fn publish(&self, id: &str, ev: EventRecord) {
        if let Some(tx) = self.lock().get(id) {
            let _ = tx.send(ev);
        }
    }

    /// Subscribe to a running job's live events; None if it is not running.
    pub fn subscribe(&self, id: &str) -> Option<broadcast::Receiver<EventRecord>> {
        self.lock().get(id).map(|tx| tx.subscribe())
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
