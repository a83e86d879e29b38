//! Where admitted jobs wait for a worker, as the store dispatches them
//! ([`Dispatch`]); the one place the scheduler tells the two apart.
//!
//! - **Memory** (one instance's store): at start the jobs a previous process
//!   left are recovered and queued; a submission takes room in the in-memory
//!   count, and once stored its job is opened in the hub and queued in a
//!   channel the dispatch loop reads in order.
//! - **Claim** (a shared store): the room is the store's count of queued
//!   jobs, whoever queued them; a stored job is announced by the store's
//!   notifications, and free workers claim from the store (`shared.rs`).

use std::sync::atomic::Ordering;
use std::sync::Arc;

use tokio::sync::Semaphore;

use super::{wait_for, Refusal, Scheduler};
use crate::error::Result;
use crate::job::Plan;
use crate::service::event::EventRecord;
use crate::service::store::Dispatch;

/// Room taken in the queue for jobs about to be stored; given back when
/// dropped, unless the stored jobs were queued ([`Room::queue`]).
pub(super) struct Room<'a> {
    s: &'a Scheduler,
    /// Slots held in the in-memory count.
    held: usize,
}

impl Drop for Room<'_> {
    fn drop(&mut self) {
        if self.held > 0 {
            self.s.queued.fetch_sub(self.held, Ordering::SeqCst);
        }
    }
}

impl Room<'_> {
    /// The jobs were stored (with their first events): queue them.
    pub(super) fn queue(mut self, jobs: Vec<(String, Plan, EventRecord)>) {
        match self.s.dispatch {
            Dispatch::Memory => {
                for (id, plan, ev) in jobs {
                    self.s.hub.open(&id);
                    self.s.frames.open(&id);
                    self.s.hub.publish(&id, ev);
                    let _ = self.s.tx.send((id, Arc::new(plan)));
                }
                // the slots are the queued jobs' now
                self.held = 0;
            }
            // the store announced them to every instance
            Dispatch::Claim => {}
        }
    }
}

impl Scheduler {
    /// At start: take over what a previous process left.
    pub(super) fn take_over(&self) -> Result<()> {
        match self.dispatch {
            Dispatch::Memory => self.recover(),
            // found by their expired leases (the reaper)
            Dispatch::Claim => Ok(()),
        }
    }

    /// Room for `n` more jobs, or the queue is full.
    pub(super) fn room(&self, n: usize) -> std::result::Result<Room<'_>, Refusal> {
        match self.dispatch {
            Dispatch::Memory => {
                let prev = self.queued.fetch_add(n, Ordering::SeqCst);
                let room = Room { s: self, held: n };
                if prev + n > self.config.queue {
                    return Err(Refusal::QueueFull);
                }
                Ok(room)
            }
            Dispatch::Claim => {
                // the shared queue's length, whoever queued its jobs
                if self.shared_queue_len().map_err(Refusal::Store)? + n > self.config.queue {
                    return Err(Refusal::QueueFull);
                }
                Ok(Room { s: self, held: 0 })
            }
        }
    }

    /// Hand queued jobs to free workers until shutdown.
    pub(super) async fn dispatch_loop(self: Arc<Self>, permits: Arc<Semaphore>) {
        match self.dispatch {
            Dispatch::Memory => self.run_memory(permits).await,
            Dispatch::Claim => self.run_shared(permits).await,
        }
    }

    /// The in-memory queue, in submission order.
    async fn run_memory(self: Arc<Self>, permits: Arc<Semaphore>) {
        let mut rx = self
            .rx
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
            .expect("run is called once");
        loop {
            let permit = tokio::select! {
                p = permits.clone().acquire_owned() => p.expect("semaphore open"),
                _ = wait_for(&self.shutdown) => break,
            };
            let (id, plan) = tokio::select! {
                q = rx.recv() => match q { Some(q) => q, None => break },
                _ = wait_for(&self.shutdown) => break,
            };
            self.queued.fetch_sub(1, Ordering::SeqCst);
            self.launch(permit, id, move |me, id| me.execute(id, &plan));
        }
    }
}
