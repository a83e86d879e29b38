//! The scheduler: admits jobs once (`job::admit`), persists them before
//! acknowledging, and runs their plans on a pool of `workers` blocking threads
//! in submission order. Every status change goes through the store's
//! conditional updates under one lock (`running`), so a cancel cannot race a
//! dispatch or a job's end. Each start charges an attempt before the job runs; a
//! job that keeps taking the process down ends `attempts_exhausted` at
//! recovery. A job past `max_job` is stopped and fails with `timeout`. Shutdown
//! stops admission and lets running jobs finish within a grace period, after
//! which they are interrupted and put back in the queue.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use serde_json::json;
use tokio::sync::{mpsc, Semaphore};

use crate::error::{Error, Result};
use crate::job::{self, Limits, Plan};
use crate::service::disk::{self, Disk};
use crate::service::frames::Frames;
use crate::service::hub::Hub;
use crate::service::outage::Backoff;
use crate::service::stop::{Reason, Stop};
use crate::service::store::{
    Deleted, Dispatch, InputDeleted, Inserted, JobRecord, JobStore, Status, Watched,
};
use crate::service::worker::{self, Emitter, Outcome, Recorded, Runner};
use crate::service::{failure, now_ms};

#[derive(Debug, Clone)]
pub struct Config {
    /// Where job artifacts go: `<artifacts>/<job id>/<name>`.
    pub artifacts: std::path::PathBuf,
    pub workers: usize,
    pub queue: usize,
    pub limits: Limits,
    /// Starts a job may be charged; at recovery a job that used them all (the
    /// process died under it each time) fails with `attempts_exhausted`.
    pub max_attempts: u32,
    /// Wall-clock limit of one run; past it the job fails with `timeout`.
    pub max_job: Duration,
    /// Finished jobs older than this are pruned.
    pub keep_finished: Option<Duration>,
    /// At most this many finished jobs are kept (the oldest go first).
    pub keep_max: Option<usize>,
    /// How often retention runs (it also runs after each job).
    pub prune_every: Duration,
    /// On a shared store: how long a claimed job stays this instance's
    /// without a heartbeat (`--lease-seconds`); past it another instance
    /// takes it back.
    pub lease: Duration,
    /// The disks written to and the reserve admission keeps free on the
    /// artifacts directory's (`disk.rs`, `--min-free-mib`).
    pub disk: Disk,
    /// Most frames a second a job encodes and a stream sends
    /// (`--max-frame-rate`, frames.rs).
    pub max_frame_rate: f64,
}

impl Config {
    pub fn new(
        artifacts: std::path::PathBuf,
        workers: usize,
        queue: usize,
        limits: Limits,
    ) -> Self {
        Config {
            disk: Disk::new(artifacts.clone()),
            artifacts,
            workers,
            queue,
            limits,
            max_attempts: 3,
            max_job: Duration::from_secs(3600),
            keep_finished: None,
            keep_max: None,
            prune_every: Duration::from_secs(60),
            lease: Duration::from_secs(30),
            max_frame_rate: 10.0,
        }
    }
}

/// Why a submission was refused.
#[derive(Debug)]
pub enum Refusal {
    /// The job itself is at fault (400/422).
    Job(Error),
    /// The queue is full (503).
    QueueFull,
    /// The server is shutting down (503).
    ShuttingDown,
    /// The idempotency key was used before with another body (422).
    KeyReused(String),
    /// The store failed: 503 `store_unavailable` when it cannot be reached
    /// now ([`crate::service::store::is_unavailable`]), 507 or 503 when it
    /// was the disk's fault (`storage_full`, `storage_unavailable`), else 500.
    Store(Error),
    /// The job's artifacts cannot be written on this disk (507 or 503).
    Disk(disk::Refused),
}

/// An accepted submission.
#[derive(Debug)]
pub struct Submitted {
    pub job: JobRecord,
    /// The idempotency key was seen before: this is the first job with it.
    pub replayed: bool,
}

type Queued = (String, Arc<Plan>);

pub struct Scheduler {
    /// The store, through [`Watched`]: every call is counted and timed.
    pub store: Arc<dyn JobStore>,
    /// The same store's record of its calls (health, metrics).
    pub watched: Arc<Watched>,
    /// How the store's jobs reach the workers (`queue.rs`).
    dispatch: Dispatch,
    pub hub: Arc<Hub>,
    /// Running jobs' latest frames (frames.rs).
    pub frames: Arc<Frames>,
    pub config: Config,
    runner: Arc<Runner>,
    tx: mpsc::UnboundedSender<Queued>,
    rx: Mutex<Option<mpsc::UnboundedReceiver<Queued>>>,
    queued: AtomicUsize,
    busy: AtomicUsize,
    /// Running jobs' stop flags. Held while a job is claimed, canceled or ended.
    running: Mutex<HashMap<String, Arc<Stop>>>,
    shutdown: Arc<AtomicBool>,
    /// Held while this instance is listed or retired in the store, so that
    /// a heartbeat's listing never lands after shutdown's retirement.
    listing: Arc<Mutex<()>>,
    /// Total seconds and count of finished runs, for /metrics.
    run_micros: AtomicU64,
    runs: AtomicU64,
}

/// Counts a busy worker until dropped (also when a run unwinds).
struct Busy<'a>(&'a AtomicUsize);

impl Drop for Busy<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Scheduler {
    /// A scheduler running jobs through the library.
    pub fn new(store: Arc<dyn JobStore>, config: Config) -> Result<Arc<Self>> {
        Self::with_runner(store, config, worker::library())
    }

    /// A scheduler over a store with its own runner (tests). Recovery: jobs a
    /// previous process left running are failed with `attempts_exhausted` if
    /// they used their attempts, else queued again (partial events dropped);
    /// every queued job is admitted again under the current limits (one that no
    /// longer passes ends `failed` with that error) and queued, oldest first.
    pub fn with_runner(
        store: Arc<dyn JobStore>,
        config: Config,
        runner: Arc<Runner>,
    ) -> Result<Arc<Self>> {
        let (tx, rx) = mpsc::unbounded_channel();
        let watched = Arc::new(Watched::new(store));
        let s = Arc::new(Scheduler {
            dispatch: watched.dispatch(),
            store: watched.clone(),
            watched,
            hub: Arc::new(Hub::default()),
            frames: Arc::new(Frames::default()),
            config,
            runner,
            tx,
            rx: Mutex::new(Some(rx)),
            queued: AtomicUsize::new(0),
            busy: AtomicUsize::new(0),
            running: Mutex::new(HashMap::new()),
            shutdown: Arc::new(AtomicBool::new(false)),
            listing: Arc::new(Mutex::new(())),
            run_micros: AtomicU64::new(0),
            runs: AtomicU64::new(0),
        });
        s.take_over()?;
        // listed with the limits it claims by, so that a job no running
        // instance admits can say so
        s.store.register(&s.config.limits)?;
        Ok(s)
    }

    fn recover(&self) -> Result<()> {
        for job in self.store.interrupted()? {
            let em = self.emitter(&job.id);
            if job.attempts >= self.config.max_attempts as i64 {
                let body = failure(
                    "attempts_exhausted",
                    "",
                    &format!(
                        "the server stopped during each of the job's {} attempts (crash, out of memory or kill); it is not run again",
                        job.attempts
                    ),
                );
                tracing::warn!(job = %job.id, attempts = job.attempts, "attempts exhausted");
                // drop the last attempt's partial events, as for a requeue
                let ev = json!({"status": "queued", "reason": "the server stopped during the job",
                    "attempts": job.attempts});
                self.requeue_interrupted(&job.id, &ev.to_string())?;
                if let Outcome::StoreFailed(m) = worker::record_end(
                    &em,
                    Status::Queued,
                    Status::Failed,
                    None,
                    Some(&body.to_string()),
                ) {
                    return Err(Error::failed("store", m));
                }
            } else {
                let ev = json!({"status": "queued", "reason": "the server stopped during the job; it runs again",
                    "attempts": job.attempts});
                self.requeue_interrupted(&job.id, &ev.to_string())?;
            }
        }
        for q in self.store.queued()? {
            let id = q.id.clone();
            // a job this instance's limits do not admit waits, stored, for
            // one that does (a restart with higher limits; GET says so); it
            // is never failed for a limit
            if let Some(needs) = &q.needs {
                if let Err(e) = self.config.limits.fits(needs) {
                    tracing::warn!(job = %id, "waits for an instance with higher limits: {e}");
                    continue;
                }
            }
            match self.stored_plan(&id, &q.spec, q.plan.as_deref()) {
                Ok(plan) => {
                    self.hub.open(&id);
                    self.frames.open(&id);
                    self.queued.fetch_add(1, Ordering::SeqCst);
                    let _ = self.tx.send((id, Arc::new(plan)));
                }
                Err(e) => {
                    tracing::warn!(job = %id, "no longer admitted: {e}");
                    let body = e.to_json().to_string();
                    if let Outcome::StoreFailed(m) = worker::record_end(
                        &self.emitter(&id),
                        Status::Queued,
                        Status::Failed,
                        None,
                        Some(&body),
                    ) {
                        return Err(Error::failed("store", m));
                    }
                }
            }
        }
        Ok(())
    }

    /// The plan a stored job runs: the one admitted at its POST. A job stored
    /// before plans were, or whose plan another version of msm wrote, is
    /// admitted again from its spec (the one case of a second admission).
    fn stored_plan(&self, id: &str, spec: &str, stored: Option<&str>) -> Result<Plan> {
        if let Some(text) = stored {
            match Plan::from_stored(text) {
                Ok(plan) => return Ok(plan),
                Err(e) => tracing::warn!(job = %id, "admitted again from its spec: {e}"),
            }
        }
        self.admit(spec)
    }

    /// Admission, with the uploaded inputs (`<artifacts>/inputs`) a mesh
    /// shape names.
    pub(crate) fn admit(&self, text: &str) -> Result<Plan> {
        let inputs = crate::job::inputs::InputDir::new(self.config.artifacts.join("inputs"));
        let sources = crate::job::sources::Sources {
            inputs: &inputs,
            base: None,
        };
        job::admit_in(text, &self.config.limits, None, &sources)
    }

    /// Back to queued after an interrupted run. Unlike a graceful requeue, the
    /// attempt stays charged.
    fn requeue_interrupted(&self, id: &str, event: &str) -> Result<()> {
        self.store.requeue(id, event, false)?;
        Ok(())
    }

    fn emitter<'a>(&'a self, id: &'a str) -> Emitter<'a> {
        Emitter {
            store: self.store.as_ref(),
            hub: &self.hub,
            id,
        }
    }

    fn running(&self) -> MutexGuard<'_, HashMap<String, Arc<Stop>>> {
        self.running.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub fn queue_depth(&self) -> usize {
        self.queued.load(Ordering::SeqCst)
    }

    pub fn busy_workers(&self) -> usize {
        self.busy.load(Ordering::SeqCst)
    }

    pub fn run_stats(&self) -> (f64, u64) {
        (
            self.run_micros.load(Ordering::Relaxed) as f64 / 1e6,
            self.runs.load(Ordering::Relaxed),
        )
    }

    pub fn is_shutting_down(&self) -> bool {
        self.shutdown.load(Ordering::SeqCst)
    }

    /// List this instance with its limits (a heartbeat), unless it is
    /// shutting down.
    fn list_instance(&self) {
        let _listing = self.listing.lock().unwrap_or_else(|p| p.into_inner());
        if self.is_shutting_down() {
            return;
        }
        if let Err(e) = self.store.register(&self.config.limits) {
            tracing::warn!("cannot renew this instance's listing: {e}");
        }
    }

    /// A store failure no job reports: logged (the store's record counts
    /// it for /metrics, and /health sees it for a few seconds).
    fn store_failed(&self, what: &str, e: &str) {
        tracing::error!("store failure ({what}): {e}");
    }

    /// Admit, check queue room, persist, enqueue. With an idempotency key, a
    /// repeated key returns the job first stored with it (the same body is
    /// required). Blocking (the store write): call from a blocking thread.
    pub fn submit(&self, body: &str, key: Option<&str>) -> std::result::Result<Submitted, Refusal> {
        if self.is_shutting_down() {
            return Err(Refusal::ShuttingDown);
        }
        let plan = self.admit(body).map_err(Refusal::Job)?;
        self.fits_disk([&plan])?;
        let room = self.room(1)?;
        let rec = JobRecord::queued(
            uuid::Uuid::now_v7().to_string(),
            plan.name.clone(),
            body.to_string(),
            key.map(str::to_string),
            Some(plan.to_stored()),
            Some(plan.needs.clone()),
        );
        match self.store.insert(&rec) {
            Err(e) => Err(Refusal::Store(e)),
            Ok(Inserted::Existing(first)) => {
                if first.spec == body {
                    Ok(Submitted {
                        job: *first,
                        replayed: true,
                    })
                } else {
                    Err(Refusal::KeyReused(first.id))
                }
            }
            Ok(Inserted::New(ev)) => {
                room.queue(vec![(rec.id.clone(), plan, ev)]);
                Ok(Submitted {
                    job: rec,
                    replayed: false,
                })
            }
        }
    }

    /// Whether the artifacts of `plans` (a job, a sweep's children) fit
    /// on the disk together, with the reserve kept free.
    fn fits_disk<'p>(
        &self,
        plans: impl IntoIterator<Item = &'p Plan>,
    ) -> std::result::Result<(), Refusal> {
        let needed = plans.into_iter().map(|p| p.estimate.artifact_bytes).sum();
        self.config.disk.admit(needed).map_err(Refusal::Disk)
    }

    /// Cancel a job: a queued one ends at once, a running one within about a
    /// second (and then surely `canceled`). Returns the status after the
    /// request; None for an unknown id. Blocking.
    pub fn cancel(&self, id: &str) -> Result<Option<Status>> {
        let running = self.running();
        if let Some(stop) = running.get(id) {
            stop.cancel();
            return Ok(Some(Status::Running));
        }
        let em = self.emitter(id);
        match worker::record_end(&em, Status::Queued, Status::Canceled, None, None) {
            Outcome::StoreFailed(m) => return Err(Error::failed("store", m)),
            Outcome::Finished(_) | Outcome::Requeued => {}
        }
        drop(running);
        let status = self.store.get(id)?.map(|r| r.status);
        if status == Some(Status::Canceled) {
            self.hub.close(id);
            self.frames.close(id);
        }
        // running on another instance: its heartbeat sees the request
        if status == Some(Status::Running) {
            self.store.request_cancel(id)?;
        }
        Ok(status)
    }

    /// Delete a finished job with its events and artifacts. Blocking.
    pub fn delete(&self, id: &str) -> Result<Deleted> {
        let d = self.store.delete(id)?;
        if d == Deleted::Gone {
            self.hub.close(id);
            self.frames.close(id);
            self.remove_artifacts(id);
        }
        Ok(d)
    }

    fn remove_artifacts(&self, id: &str) {
        let dir = self.config.artifacts.join(id);
        if let Err(e) = std::fs::remove_dir_all(&dir) {
            if e.kind() != std::io::ErrorKind::NotFound {
                tracing::warn!(job = id, "cannot remove artifacts: {e}");
            }
        }
    }

    /// Where uploaded inputs are (`<artifacts>/inputs`).
    pub fn inputs_dir(&self) -> std::path::PathBuf {
        crate::service::inputs::dir(&self.config.artifacts)
    }

    /// Delete an uploaded input (its record, then its content), unless a
    /// queued or running job refers to it. Blocking.
    pub fn delete_input(&self, id: &str) -> Result<InputDeleted> {
        let d = self.store.delete_input(id)?;
        if d == InputDeleted::Gone {
            crate::service::inputs::remove(&self.inputs_dir(), id);
        }
        Ok(d)
    }

    /// Retention: prune finished jobs past `keep_finished` or beyond
    /// `keep_max`, oldest first; then the inputs no stored job refers to
    /// that were last uploaded before `keep_finished` (and uploads a
    /// stopped process left). Blocking. Returns how many jobs went.
    pub fn prune(&self) -> Result<usize> {
        if self.config.keep_finished.is_none() && self.config.keep_max.is_none() {
            return Ok(0);
        }
        let before = self
            .config
            .keep_finished
            .map(|d| now_ms() - d.as_millis() as i64);
        let ids = self.store.prune(before, self.config.keep_max)?;
        for id in &ids {
            self.hub.close(id);
            self.frames.close(id);
            self.remove_artifacts(id);
        }
        if !ids.is_empty() {
            tracing::info!(jobs = ids.len(), "retention pruned finished jobs");
        }
        if let (Some(before), Some(age)) = (before, self.config.keep_finished) {
            let dir = self.inputs_dir();
            let inputs = self.store.prune_inputs(before)?;
            for id in &inputs {
                crate::service::inputs::remove(&dir, id);
            }
            // an upload older than the retention age is no live request's
            let partial = crate::service::inputs::sweep_partial(&dir, age);
            if !inputs.is_empty() || partial > 0 {
                tracing::info!(
                    inputs = inputs.len(),
                    partial,
                    "retention pruned unused inputs"
                );
            }
        }
        Ok(ids.len())
    }

    /// Claim a job and run it on this (blocking) thread.
    fn execute(&self, id: &str, plan: &Plan) -> Option<(Outcome, f64)> {
        let stop = Arc::new(Stop::default());
        let started = {
            let mut running = self.running();
            match self.store.claim(id, now_ms()) {
                Ok(Some(ev)) => {
                    running.insert(id.to_string(), stop.clone());
                    ev
                }
                // canceled while queued
                Ok(None) => return None,
                Err(e) => {
                    self.store_failed("claim", &e.message());
                    return None;
                }
            }
        };
        Some(self.run_claimed(id, plan, started, stop))
    }

    /// Run a job this instance claimed (and holds in `running`) to its end.
    fn run_claimed(
        &self,
        id: &str,
        plan: &Plan,
        started: crate::service::event::EventRecord,
        stop: Arc<Stop>,
    ) -> (Outcome, f64) {
        let t0 = std::time::Instant::now();
        let j = worker::Job {
            store: self.store.as_ref(),
            hub: &self.hub,
            frames: &self.frames,
            max_frame_rate: self.config.max_frame_rate,
            runner: self.runner.as_ref(),
            id,
            plan,
            started,
            artifacts: &self.config.artifacts,
            stop: &stop,
        };
        let end = worker::run(&j);
        // this run's entry only (on a shared store a later claim of the
        // same job may hold the slot), in the lock that records its end
        let release = |running: &mut HashMap<String, Arc<Stop>>| {
            if running.get(id).is_some_and(|s| Arc::ptr_eq(s, &stop)) {
                running.remove(id);
            }
        };
        let mut recorded = {
            let mut running = self.running();
            let r = worker::finish(&j, end);
            if let Recorded::Done(_) = r {
                release(&mut running);
            }
            r
        };
        // the store is away: the end, with its result, is stored when it
        // answers (the job stays held, its lease renewed by the heartbeat
        // meanwhile), unless its lease is lost, the server stops, or the
        // bound runs out (outage.rs)
        let mut backoff = Backoff::default();
        let outcome = loop {
            let end = match recorded {
                Recorded::Done(o) => break o,
                Recorded::Later(end) => end,
            };
            match stop.reason() {
                Some(Reason::LeaseLost) => {
                    tracing::warn!(job = %id, "lease lost while its end waited for the store");
                    self.hub.close(id);
                    self.frames.close(id);
                    break Outcome::Requeued;
                }
                Some(Reason::ShuttingDown) => break worker::give_up(&j, end),
                _ => {}
            }
            let Some(wait) = backoff.wait() else {
                break worker::give_up(&j, end);
            };
            tracing::warn!(job = %id, "the job store is away; its end is stored again in {:.2} s: {}",
                wait.as_secs_f64(), end.why);
            std::thread::sleep(wait);
            let mut running = self.running();
            recorded = worker::record(&j, end);
            if let Recorded::Done(_) = recorded {
                release(&mut running);
            }
        };
        release(&mut self.running());
        (outcome, t0.elapsed().as_secs_f64())
    }

    /// The dispatch loop: runs until shutdown, at most `workers` jobs at a
    /// time, as the store dispatches ([`queue`]).
    pub async fn run(self: Arc<Self>) {
        let permits = Arc::new(Semaphore::new(self.config.workers.max(1)));
        let pruner = tokio::spawn(self.clone().retention());
        self.clone().dispatch_loop(permits).await;
        pruner.abort();
    }

    /// Run `work` (a claim and its run) on a blocking thread holding `permit`,
    /// under the wall-clock limit; log its end and prune.
    fn launch<F>(self: &Arc<Self>, permit: tokio::sync::OwnedSemaphorePermit, id: String, work: F)
    where
        F: FnOnce(&Scheduler, &str) -> Option<(Outcome, f64)> + Send + 'static,
    {
        self.busy.fetch_add(1, Ordering::SeqCst);
        let me = self.clone();
        let job_id = id.clone();
        let mut handle = tokio::task::spawn_blocking(move || {
            let _busy = Busy(&me.busy);
            let _permit = permit;
            let span = tracing::info_span!("job", id = %id);
            let _g = span.enter();
            match work(&me, &id) {
                None => tracing::info!("not started (no longer queued)"),
                Some((outcome, secs)) => {
                    tracing::info!(?outcome, seconds = secs, "ended");
                    if let Outcome::StoreFailed(m) = &outcome {
                        me.store_failed("end of a job", m);
                    }
                    if let Outcome::Finished(_) = outcome {
                        me.run_micros
                            .fetch_add((secs * 1e6) as u64, Ordering::Relaxed);
                        me.runs.fetch_add(1, Ordering::Relaxed);
                    }
                    if let Err(e) = me.prune() {
                        me.store_failed("retention", &e.message());
                    }
                }
            }
        });
        // the wall-clock limit
        let me = self.clone();
        let max = self.config.max_job;
        tokio::spawn(async move {
            if tokio::time::timeout(max, &mut handle).await.is_err() {
                if let Some(stop) = me.running().get(&job_id) {
                    tracing::warn!(job = %job_id, "past --max-job-seconds: stopping");
                    stop.timeout();
                }
                let _ = handle.await;
            }
        });
    }

    /// Retention on a timer.
    async fn retention(self: Arc<Self>) {
        if self.config.keep_finished.is_none() && self.config.keep_max.is_none() {
            return;
        }
        let mut tick = tokio::time::interval(self.config.prune_every);
        loop {
            tick.tick().await;
            let me = self.clone();
            match tokio::task::spawn_blocking(move || me.prune()).await {
                Ok(Ok(_)) => {}
                Ok(Err(e)) => self.store_failed("retention", &e.message()),
                Err(e) => self.store_failed("retention", &e.to_string()),
            }
        }
    }

    /// Stop admitting and dispatching; wait up to `grace` for running jobs, then
    /// interrupt them (they go back to the queue) and wait for them to stop.
    pub async fn shutdown(&self, grace: Duration) {
        self.shutdown.store(true, Ordering::SeqCst);
        let deadline = tokio::time::Instant::now() + grace;
        while self.busy_workers() > 0 && tokio::time::Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        for stop in self.running().values() {
            stop.shutdown();
        }
        let hard = tokio::time::Instant::now() + Duration::from_secs(10);
        while self.busy_workers() > 0 && tokio::time::Instant::now() < hard {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        // no longer listed among the instances that take jobs: the flag is
        // set, so no heartbeat lists it again after this
        let (store, listing) = (self.store.clone(), self.listing.clone());
        let retired = tokio::task::spawn_blocking(move || {
            let _listing = listing.lock().unwrap_or_else(|p| p.into_inner());
            store.retire()
        });
        match retired.await {
            Ok(Err(e)) => tracing::warn!("cannot retire this instance: {e}"),
            Err(e) => tracing::warn!("retiring panicked: {e}"),
            Ok(Ok(())) => {}
        }
        // end the event streams of jobs that stay queued
        self.hub.close_all();
        self.frames.close_all();
    }
}

async fn wait_for(flag: &AtomicBool) {
    while !flag.load(Ordering::SeqCst) {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

mod queue;
mod shared;
mod sweeps;
pub use sweeps::{SweepDeleted, SweepSubmitted};
#[cfg(test)]
mod tests;
