//! The scheduler on a shared store (several instances, one queue): jobs are
//! claimed from the store when a worker is free, leases are renewed by a
//! heartbeat, and jobs whose instance stopped are taken back by a reaper.
//!
//! - **Dispatch.** A free worker claims the oldest queued job whose needs
//!   fit this instance's limits (`claim_next`) and runs the plan stored with
//!   it at its POST; a job no running instance's limits fit stays queued. With
//!   nothing queued it waits for the store's `Queue` notification, or a
//!   second at most (a notification lost on a dropped connection costs a
//!   second, no more).
//! - **Heartbeat**, every `lease / 3` but at least once a second (until the
//!   last of this instance's jobs stops, shutdown included): renews this
//!   instance's leases and counts the shared queue; a job with a cancel asked for it (on any instance)
//!   is stopped, and a job whose lease was lost (this instance stalled past
//!   it and another took the job back) is stopped without writing more.
//! - **Reaper**, on the same beat: running jobs whose lease ran out are queued
//!   again with the attempt kept charged, as after a crash, or failed with
//!   `attempts_exhausted` once they used `max_attempts`.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use serde_json::json;
use tokio::sync::{broadcast, Semaphore};

use super::{wait_for, Scheduler};
use crate::error::Result;
use crate::service::stop::Stop;
use crate::service::store::{Claimed, Reaping, Status, Wake};
use crate::service::worker::{self, Outcome};
use crate::service::{failure, now_ms};

/// The longest a free worker waits before it looks at the queue again.
const POLL: Duration = Duration::from_secs(1);

impl Scheduler {
    /// Jobs queued in the shared store, by every instance; kept for
    /// `queue_depth` (health and metrics).
    pub(super) fn shared_queue_len(&self) -> Result<usize> {
        let n = self.store.count_queued()? as usize;
        self.queued.store(n, Ordering::SeqCst);
        Ok(n)
    }

    /// The dispatch loop on a shared store, until shutdown.
    pub(super) async fn run_shared(self: Arc<Self>, permits: Arc<Semaphore>) {
        let leases = tokio::spawn(self.clone().leases());
        let mut wakes = self.store.wakes();
        loop {
            let permit = tokio::select! {
                p = permits.clone().acquire_owned() => p.expect("semaphore open"),
                _ = wait_for(&self.shutdown) => break,
            };
            let me = self.clone();
            let claimed = tokio::task::spawn_blocking(move || {
                me.store.claim_next(now_ms(), &me.config.limits)
            })
            .await;
            match claimed {
                Ok(Ok(Some(c))) => {
                    self.launch(permit, c.id.clone(), move |me, _| {
                        Some(me.run_shared_job(c))
                    });
                }
                Ok(Ok(None)) => {
                    drop(permit);
                    tokio::select! {
                        _ = queue_wake(&mut wakes) => {}
                        _ = wait_for(&self.shutdown) => break,
                    }
                }
                Ok(Err(e)) => {
                    drop(permit);
                    tracing::warn!("cannot claim a job: {e}");
                    tokio::time::sleep(POLL).await;
                }
                Err(e) => {
                    drop(permit);
                    tracing::error!("the claim panicked: {e}");
                    tokio::time::sleep(POLL).await;
                }
            }
        }
        // the jobs still running keep their leases until they stop (a
        // graceful shutdown gives them its grace period)
        while self.busy_workers() > 0 {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        leases.abort();
    }

    /// Admit a claimed job's spec again, then run it (blocking).
    fn run_shared_job(&self, c: Claimed) -> (Outcome, f64) {
        let em = self.emitter(&c.id);
        em.publish_all(vec![c.event.clone()]);
        // claimed as the shutdown began: straight back, the attempt refunded
        if self.is_shutting_down() {
            let ev = r#"{"status":"queued","reason":"server shutting down; the job runs again on another instance or at the next start"}"#;
            return match self.store.requeue(&c.id, ev, true) {
                Ok(Some(e)) => {
                    em.publish_all(vec![e]);
                    (Outcome::Requeued, 0.0)
                }
                Ok(None) => (Outcome::Requeued, 0.0),
                Err(e) => (Outcome::StoreFailed(e.message()), 0.0),
            };
        }
        // an earlier run of this job here lost its lease, and the job came
        // back: that run stops, writing nothing, before this one starts
        let old = self.running().get(&c.id).cloned();
        if let Some(old) = old {
            old.lease_lost();
            let t = std::time::Instant::now();
            while self
                .running()
                .get(&c.id)
                .is_some_and(|s| Arc::ptr_eq(s, &old))
                && t.elapsed() < Duration::from_secs(10)
            {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        // claimed because its needs fit this instance's limits: the plan
        // admitted at its POST runs
        let plan = match self.stored_plan(&c.id, &c.spec, c.plan.as_deref()) {
            Ok(p) => p,
            Err(e) => {
                tracing::warn!(job = %c.id, "not admitted by this instance: {e}");
                let body = e.to_json().to_string();
                let o = worker::record_end(&em, Status::Running, Status::Failed, None, Some(&body));
                return (o, 0.0);
            }
        };
        let stop = Arc::new(Stop::default());
        self.running().insert(c.id.clone(), stop.clone());
        self.run_claimed(&c.id, &plan, c.event, stop)
    }

    /// Heartbeat and reaper, on one beat, until aborted.
    async fn leases(self: Arc<Self>) {
        let beat =
            (self.config.lease / 3).clamp(Duration::from_millis(100), Duration::from_secs(1));
        let mut tick = tokio::time::interval(beat);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tick.tick().await;
            let me = self.clone();
            if let Err(e) = tokio::task::spawn_blocking(move || me.beat()).await {
                tracing::error!("the heartbeat panicked: {e}");
            }
        }
    }

    /// One heartbeat and one pass of the reaper (blocking).
    fn beat(&self) {
        // the jobs held before the heartbeat: one claimed after it is not
        // taken for lost
        let held: Vec<(String, Arc<Stop>)> = self
            .running()
            .iter()
            .map(|(id, s)| (id.clone(), s.clone()))
            .collect();
        let ids: Vec<String> = held.iter().map(|(id, _)| id.clone()).collect();
        self.list_instance();
        match self.store.heartbeat(&ids) {
            Ok(leases) => {
                for (id, stop) in &held {
                    match leases.iter().find(|l| l.id == *id) {
                        Some(l) if l.cancel => stop.cancel(),
                        Some(_) => {}
                        None => {
                            // its run may just have ended; if not, it stops
                            // and writes nothing more
                            if self.running().get(id).is_some_and(|s| Arc::ptr_eq(s, stop)) {
                                tracing::warn!(job = %id, "lease lost: stopping");
                                stop.lease_lost();
                            }
                        }
                    }
                }
            }
            Err(e) => {
                // this instance may be the one in trouble: it takes nothing back
                tracing::warn!("heartbeat failed: {e}");
                return;
            }
        }
        if let Err(e) = self.shared_queue_len() {
            tracing::warn!("cannot count the queue: {e}");
        }
        let now = now_ms();
        let expired = match self.store.expired(&ids) {
            Ok(x) => x,
            Err(e) => {
                tracing::warn!("cannot look for expired leases: {e}");
                return;
            }
        };
        for job in expired {
            let exhausted = job.attempts >= self.config.max_attempts as i64;
            let queued = json!({"status": "queued",
                "reason": if exhausted { "the instance running the job stopped" }
                          else { "the instance running the job stopped; it runs again" },
                "attempts": job.attempts})
            .to_string();
            let body = failure(
                "attempts_exhausted",
                "",
                &format!(
                    "the instance running the job stopped during each of its {} attempts (crash, out of memory or kill); it is not run again",
                    job.attempts
                ),
            )
            .to_string();
            let how = Reaping {
                queued: &queued,
                fail: exhausted.then_some(body.as_str()),
            };
            match self.store.reap(&job.id, now, &how) {
                Ok(Some(events)) => {
                    tracing::warn!(job = %job.id, attempts = job.attempts, exhausted,
                        "lease expired: taken back");
                    self.emitter(&job.id).publish_all(events);
                }
                Ok(None) => {}
                Err(e) => tracing::warn!(job = %job.id, "cannot take back an expired job: {e}"),
            }
        }
    }
}

/// Wait for a `Queue` notification, or `POLL` at most; a lagging receiver
/// counts as one (it may have missed one).
async fn queue_wake(wakes: &mut Option<broadcast::Receiver<Wake>>) {
    let Some(rx) = wakes.as_mut() else {
        tokio::time::sleep(POLL).await;
        return;
    };
    let _ = tokio::time::timeout(POLL, async {
        loop {
            match rx.recv().await {
                Ok(Wake::Queue) | Err(broadcast::error::RecvError::Lagged(_)) => return,
                Ok(Wake::Events(_)) => {}
                Err(broadcast::error::RecvError::Closed) => {
                    tokio::time::sleep(POLL).await;
                    return;
                }
            }
        }
    })
    .await;
}
