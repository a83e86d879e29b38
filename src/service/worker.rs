//! Running one job: the bridge from the library's progress callback and scene
//! results to the store's event log and the hub. Runs on a blocking thread.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use serde_json::json;

use crate::control::{Control, Progress};
use crate::error::Error;
use crate::job::{self, Limits};
use crate::service::hub::Hub;
use crate::service::now_ms;
use crate::service::store::{EventRecord, JobStore, Status};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Finished(Status),
    /// Interrupted by shutdown: back in the queue.
    Requeued,
}

pub struct Emitter<'a> {
    pub store: &'a dyn JobStore,
    pub hub: &'a Hub,
    pub id: &'a str,
}

impl Emitter<'_> {
    pub fn emit(&self, kind: &str, data: serde_json::Value) {
        let text = data.to_string();
        match self.store.append_event(self.id, kind, &text) {
            Ok(seq) => self.hub.publish(
                self.id,
                EventRecord {
                    seq,
                    kind: kind.to_string(),
                    data: text,
                },
            ),
            Err(e) => tracing::error!(job = self.id, "cannot store event: {e}"),
        }
    }
}

/// Run a stored job to its end. `cancel` is the job's flag; `shutdown` tells a
/// cancellation caused by server shutdown from one asked by a client.
#[allow(clippy::too_many_arguments)]
pub fn run(
    store: &dyn JobStore,
    hub: &Hub,
    id: &str,
    artifacts: &std::path::Path,
    limits: &Limits,
    cancel: &AtomicBool,
    shutdown: &AtomicBool,
) -> (Outcome, f64) {
    let t0 = std::time::Instant::now();
    let em = Emitter { store, hub, id };
    let Some(rec) = store.get(id).ok().flatten() else {
        return (Outcome::Finished(Status::Failed), 0.0);
    };
    if let Err(e) = store.start(id, now_ms()) {
        tracing::error!(job = id, "cannot mark running: {e}");
    }
    hub.open(id);
    em.emit(
        "status",
        json!({"status": "running", "attempt": rec.attempts + 1}),
    );
    let on_progress = |p: &Progress| {
        let _ = store.progress(id, p.stage, p.fraction);
        let mut d = json!({"stage": p.stage, "fraction": p.fraction});
        if let Some(it) = p.iteration {
            d["iteration"] = it.into();
        }
        if let Some(r) = p.residual {
            d["residual"] = r.into();
        }
        for (k, v) in p.detail {
            d[*k] = (*v).into();
        }
        em.emit("progress", d);
    };
    let ctl = Control::new(&on_progress, cancel);
    let result = job::admit(&rec.spec, limits).and_then(|plan| {
        let dir = artifacts.join(id);
        job::run(
            &plan,
            &ctl,
            &mut |i, scene| {
                em.emit("scene", json!({"index": i, "result": scene}));
            },
            Some(&dir),
        )
    });
    let now = now_ms();
    let outcome = match result {
        Ok(r) => {
            let value = serde_json::to_value(&r).unwrap_or_default();
            let text = value.to_string();
            let _ = store.finish(id, Status::Succeeded, Some(&text), None, now);
            em.emit("status", json!({"status": "succeeded"}));
            em.emit("result", value);
            Outcome::Finished(Status::Succeeded)
        }
        Err(Error::Canceled) if shutdown.load(std::sync::atomic::Ordering::Relaxed) => {
            let _ = store.requeue(id);
            em.emit("status", json!({"status": "queued", "reason": "server shutting down; the job runs again at the next start"}));
            Outcome::Requeued
        }
        Err(Error::Canceled) => {
            let _ = store.finish(id, Status::Canceled, None, None, now);
            em.emit("status", json!({"status": "canceled"}));
            Outcome::Finished(Status::Canceled)
        }
        Err(e) => {
            let body = e.to_json();
            let _ = store.finish(id, Status::Failed, None, Some(&body.to_string()), now);
            em.emit("status", json!({"status": "failed"}));
            em.emit("error", body);
            Outcome::Finished(Status::Failed)
        }
    };
    hub.close(id);
    (outcome, t0.elapsed().as_secs_f64())
}

/// Shared, clonable cancel flag.
pub type CancelFlag = Arc<AtomicBool>;
