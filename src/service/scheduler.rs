//! The scheduler: admits jobs (validation, limits, queue bound), persists them
//! before acknowledging, and runs them on a pool of `workers` blocking threads in
//! submission order. Cancellation is cooperative through each job's flag;
//! shutdown stops admission and lets running jobs finish within a grace period,
//! after which they are interrupted and put back in the queue.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::json;
use tokio::sync::{mpsc, Semaphore};

use crate::error::{Error, Result};
use crate::job::{self, Limits};
use crate::service::hub::Hub;
use crate::service::now_ms;
use crate::service::store::{JobRecord, JobStore, Status};
use crate::service::worker::{self, Emitter, Outcome};

#[derive(Debug, Clone)]
pub struct Config {
    /// Where job artifacts go: `<artifacts>/<job id>/<name>`.
    pub artifacts: std::path::PathBuf,
    pub workers: usize,
    pub queue: usize,
    pub limits: Limits,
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
    /// The store failed (500).
    Store(Error),
}

pub struct Scheduler {
    pub store: Arc<dyn JobStore>,
    pub hub: Arc<Hub>,
    pub config: Config,
    tx: mpsc::UnboundedSender<String>,
    rx: Mutex<Option<mpsc::UnboundedReceiver<String>>>,
    queued: AtomicUsize,
    busy: AtomicUsize,
    running: Mutex<HashMap<String, Arc<AtomicBool>>>,
    shutdown: Arc<AtomicBool>,
    /// Total seconds and count of finished runs, for /metrics.
    run_micros: AtomicU64,
    runs: AtomicU64,
}

impl Scheduler {
    /// A scheduler over a store; jobs left queued or running by a previous
    /// process are queued again, oldest first.
    pub fn new(store: Arc<dyn JobStore>, config: Config) -> Result<Arc<Self>> {
        let (tx, rx) = mpsc::unbounded_channel();
        let pending = store.recover()?;
        let s = Arc::new(Scheduler {
            store,
            hub: Arc::new(Hub::default()),
            config,
            tx,
            rx: Mutex::new(Some(rx)),
            queued: AtomicUsize::new(0),
            busy: AtomicUsize::new(0),
            running: Mutex::new(HashMap::new()),
            shutdown: Arc::new(AtomicBool::new(false)),
            run_micros: AtomicU64::new(0),
            runs: AtomicU64::new(0),
        });
        for id in pending {
            s.hub.open(&id);
            s.queued.fetch_add(1, Ordering::SeqCst);
            let _ = s.tx.send(id);
        }
        Ok(s)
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

    /// Validate, check limits and queue room, persist, enqueue. Blocking (the
    /// store write): call from a blocking thread.
    pub fn submit(&self, body: &str) -> std::result::Result<JobRecord, Refusal> {
        if self.is_shutting_down() {
            return Err(Refusal::ShuttingDown);
        }
        let plan = job::admit(body, &self.config.limits).map_err(Refusal::Job)?;
        let job = &plan.job;
        // reserve a queue slot
        let prev = self.queued.fetch_add(1, Ordering::SeqCst);
        if prev >= self.config.queue {
            self.queued.fetch_sub(1, Ordering::SeqCst);
            return Err(Refusal::QueueFull);
        }
        let rec = JobRecord {
            id: uuid::Uuid::now_v7().to_string(),
            name: job.name.clone(),
            status: Status::Queued,
            created_at: now_ms(),
            started_at: None,
            finished_at: None,
            spec: body.to_string(),
            stage: None,
            fraction: 0.0,
            result: None,
            error: None,
            attempts: 0,
        };
        if let Err(e) = self.store.insert(&rec) {
            self.queued.fetch_sub(1, Ordering::SeqCst);
            return Err(Refusal::Store(e));
        }
        self.hub.open(&rec.id);
        Emitter {
            store: self.store.as_ref(),
            hub: &self.hub,
            id: &rec.id,
        }
        .emit("status", json!({"status": "queued"}));
        let _ = self.tx.send(rec.id.clone());
        Ok(rec)
    }

    /// Cancel a job: a queued one ends at once, a running one within about a
    /// second. Returns the status after the request; None for an unknown id.
    pub fn cancel(&self, id: &str) -> Result<Option<Status>> {
        if let Some(flag) = self.running.lock().unwrap().get(id) {
            flag.store(true, Ordering::SeqCst);
            return Ok(Some(Status::Running));
        }
        let Some(rec) = self.store.get(id)? else {
            return Ok(None);
        };
        if rec.status == Status::Queued {
            self.store
                .finish(id, Status::Canceled, None, None, now_ms())?;
            Emitter {
                store: self.store.as_ref(),
                hub: &self.hub,
                id,
            }
            .emit("status", json!({"status": "canceled"}));
            self.hub.close(id);
            return Ok(Some(Status::Canceled));
        }
        Ok(Some(rec.status))
    }

    /// The dispatch loop: runs until shutdown, at most `workers` jobs at a time.
    pub async fn run(self: Arc<Self>) {
        let mut rx = self.rx.lock().unwrap().take().expect("run is called once");
        let permits = Arc::new(Semaphore::new(self.config.workers.max(1)));
        loop {
            let permit = tokio::select! {
                p = permits.clone().acquire_owned() => p.expect("semaphore open"),
                _ = wait_for(&self.shutdown) => break,
            };
            let id = tokio::select! {
                id = rx.recv() => match id { Some(id) => id, None => break },
                _ = wait_for(&self.shutdown) => break,
            };
            self.queued.fetch_sub(1, Ordering::SeqCst);
            // canceled while queued?
            match self.store.get(&id) {
                Ok(Some(rec)) if rec.status == Status::Queued => {}
                _ => continue,
            }
            let flag = Arc::new(AtomicBool::new(false));
            self.running
                .lock()
                .unwrap()
                .insert(id.clone(), flag.clone());
            self.busy.fetch_add(1, Ordering::SeqCst);
            let me = self.clone();
            tokio::task::spawn_blocking(move || {
                let span = tracing::info_span!("job", id = %id);
                let _g = span.enter();
                tracing::info!("started");
                let (outcome, secs) = worker::run(
                    me.store.as_ref(),
                    &me.hub,
                    &id,
                    &me.config.artifacts,
                    &me.config.limits,
                    &flag,
                    &me.shutdown,
                );
                tracing::info!(?outcome, seconds = secs, "ended");
                if let Outcome::Finished(_) = outcome {
                    me.run_micros
                        .fetch_add((secs * 1e6) as u64, Ordering::Relaxed);
                    me.runs.fetch_add(1, Ordering::Relaxed);
                }
                me.running.lock().unwrap().remove(&id);
                me.busy.fetch_sub(1, Ordering::SeqCst);
                drop(permit);
            });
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
        for flag in self.running.lock().unwrap().values() {
            flag.store(true, Ordering::SeqCst);
        }
        let hard = tokio::time::Instant::now() + Duration::from_secs(10);
        while self.busy_workers() > 0 && tokio::time::Instant::now() < hard {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        // end the event streams of jobs that stay queued
        self.hub.close_all();
    }
}

async fn wait_for(flag: &AtomicBool) {
    while !flag.load(Ordering::SeqCst) {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
