//! Running one admitted job: the bridge from the library's progress callback and
//! scene results to the store's event log and the hub. Runs on a blocking
//! thread. The run itself is a [`Runner`] (the library's `pipeline::run` in service,
//! anything in tests) called inside `catch_unwind`: a panic becomes a `failed`
//! job with code `internal` and the stage it was in.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use serde_json::{json, Value};

use crate::control::{Control, Frame, Progress};
use crate::error::{Error, Result};
use crate::job::Plan;
use crate::pipeline::{self, JobResult};
use crate::scenes::SceneResult;
use crate::service::event::{EventKind, EventRecord};
use crate::service::frames::{self, FrameEvent, Frames};
use crate::service::hub::Hub;
use crate::service::outage::Held;
use crate::service::stop::{Reason, Stop};
use crate::service::store::{is_unavailable, JobStore, Status};
use crate::service::{failure, now_ms};

/// What runs a plan: `pipeline::run`'s signature. Its scenes and result are
/// finite (the library's runner checks them, `pipeline::finite`).
pub type Runner = dyn Fn(&Plan, &Control, &mut dyn FnMut(usize, &SceneResult), Option<&Path>) -> Result<JobResult>
    + Send
    + Sync;

/// The library's runner; the homogenized calibration's cells are measured
/// once per server and statistics (`pipeline::calibrate::CellCache`).
pub fn library() -> Arc<Runner> {
    let cells = pipeline::calibrate::CellCache::default();
    Arc::new(move |plan, ctl, on_scene, dir| {
        pipeline::run_with(plan, ctl, on_scene, dir, Some(&cells))
    })
}

/// The stage of the store error a shared store returns for a write by an
/// instance that no longer owns the job.
pub const LEASE_LOST: &str = "lease";

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    Finished(Status),
    /// Interrupted by shutdown: back in the queue.
    Requeued,
    /// The store failed: the job's end could not be recorded.
    StoreFailed(String),
}

/// Appends events to the store, then publishes them. A store error is returned,
/// never dropped.
pub struct Emitter<'a> {
    pub store: &'a dyn JobStore,
    pub hub: &'a Hub,
    pub id: &'a str,
}

impl Emitter<'_> {
    /// Store an event's text, then publish it.
    pub fn append(&self, kind: EventKind, data: &str) -> Result<()> {
        let seq = self.store.append_event(self.id, kind, data)?;
        self.hub.publish(
            self.id,
            EventRecord {
                seq,
                kind,
                data: data.to_string(),
            },
        );
        Ok(())
    }

    pub fn publish_all(&self, events: Vec<EventRecord>) {
        for e in events {
            self.hub.publish(self.id, e);
        }
    }
}

/// The overall fraction of a job across its stages: `build` and `stats` one
/// unit each, then one per scene, for each member of an ensemble (whose
/// reports carry `member`, `members` and `scenes_done`); never decreasing.
struct Overall {
    units: f64,
    scenes_done: usize,
    last: f64,
    started: Instant,
}

impl Overall {
    fn at(&mut self, stage: &str, f: f64, detail: &[(&str, f64)]) -> f64 {
        let f = if f.is_finite() {
            f.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let figure = |name: &str| detail.iter().find(|(k, _)| *k == name).map(|(_, v)| *v);
        let (member, members) = match (figure("member"), figure("members")) {
            (Some(m), Some(n)) if n >= 1.0 && m >= 0.0 && m < n => (m, n),
            _ => (0.0, 1.0),
        };
        let scenes_done = figure("scenes_done").unwrap_or(self.scenes_done as f64);
        let pos = match stage {
            "build" => f,
            "stats" | "calibrate" => 1.0 + f,
            _ => 2.0 + scenes_done + f,
        };
        let pos = (member * self.units + pos) / members;
        self.last = self.last.max((pos / self.units).min(1.0));
        self.last
    }

    /// Seconds left at the pace so far; None before there is a pace.
    fn eta(&self) -> Option<f64> {
        eta_seconds(self.started.elapsed().as_secs_f64(), self.last)
    }
}

/// A reported fraction as stored and streamed: clamped into [0, 1], 0 when
/// it is not a number.
fn unit(f: f64) -> f64 {
    if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The data of a `progress` event. Only finite numbers are streamed
/// (serde_json would write a NaN as `null`): the fractions are clamped into
/// [0, 1] (0 when not a number), and a residual, ETA or detail figure that is
/// not finite is left out.
pub fn progress_data(p: &Progress, fraction: f64, eta: Option<f64>) -> Value {
    let mut d = json!({"stage": p.stage, "stage_fraction": unit(p.fraction),
        "fraction": unit(fraction)});
    if let Some(e) = eta.filter(|e| e.is_finite()) {
        d["eta_seconds"] = e.into();
    } else {
        d["eta_seconds"] = Value::Null;
    }
    if let Some(it) = p.iteration {
        d["iteration"] = it.into();
    }
    if let Some(r) = p.residual.filter(|r| r.is_finite()) {
        d["residual"] = r.into();
    }
    for (k, v) in p.detail {
        if v.is_finite() {
            d[*k] = (*v).into();
        }
    }
    d
}

/// Seconds left after `elapsed` seconds for a fraction `done`.
pub fn eta_seconds(elapsed: f64, done: f64) -> Option<f64> {
    ((0.01..1.0).contains(&done) && elapsed > 0.0).then(|| elapsed * (1.0 - done) / done)
}

/// What one job needs to run.
pub struct Job<'a> {
    pub store: &'a dyn JobStore,
    pub hub: &'a Hub,
    /// The running jobs' latest frames, and how often a job encodes one.
    pub frames: &'a Frames,
    pub max_frame_rate: f64,
    pub runner: &'a Runner,
    pub id: &'a str,
    pub plan: &'a Plan,
    /// The `status` {running, attempt} event the claim stored.
    pub started: EventRecord,
    pub artifacts: &'a Path,
    pub stop: &'a Stop,
}

/// How the run itself ended, before the store records it.
enum Ran {
    Ok(Box<JobResult>),
    Err(Error),
    Panicked { stage: String, message: String },
}

/// Run a claimed job. Returns the store's events that end it, to be published
/// by `finish` (which the scheduler calls under its running-set lock).
pub fn run(j: &Job) -> Result<RunEnd> {
    let em = Emitter {
        store: j.store,
        hub: j.hub,
        id: j.id,
    };
    j.hub.open(j.id);
    j.hub.publish(j.id, j.started.clone());
    let stage = Mutex::new(String::from("build"));
    let store_error: Mutex<Option<Error>> = Mutex::new(None);
    // events the store could not take while it was away (outage.rs)
    let held = Held::default();
    let overall = Mutex::new(Overall {
        units: 2.0 + j.plan.scenes.len() as f64,
        scenes_done: 0,
        last: 0.0,
        started: Instant::now(),
    });
    // an outage of the store is waited out; any other store error ends the job
    let note = |r: Result<()>| {
        if let Err(e) = r.or_else(|e| if is_unavailable(&e) { Ok(()) } else { Err(e) }) {
            let mut slot = store_error.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(e);
            }
            // the job cannot be recorded: stop it
            j.stop.halt();
        }
    };
    let on_progress = |p: &Progress| {
        *stage.lock().unwrap_or_else(|e| e.into_inner()) = p.stage.to_string();
        let (fraction, eta) = {
            let mut o = overall.lock().unwrap_or_else(|e| e.into_inner());
            (o.at(p.stage, p.fraction, p.detail), o.eta())
        };
        note(j.store.progress(j.id, p.stage, unit(p.fraction), fraction));
        let d = progress_data(p, fraction, eta);
        note(held.emit(&em, EventKind::Progress, d.to_string(), false));
    };
    // a frame is encoded only for a listener, and at most at the rate a
    // stream sends them (frames.rs)
    j.frames.open(j.id);
    let gap = std::time::Duration::from_secs_f64(1.0 / j.max_frame_rate.max(1e-3));
    let last_frame: Mutex<Option<Instant>> = Mutex::new(None);
    let on_frame = |f: &Frame| {
        if !j.frames.listening(j.id) {
            return;
        }
        let now = Instant::now();
        {
            let mut last = last_frame.lock().unwrap_or_else(|e| e.into_inner());
            if last.is_some_and(|t| now.duration_since(t) < gap) {
                return;
            }
            *last = Some(now);
        }
        let scene = overall
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .scenes_done;
        j.frames.publish(
            j.id,
            FrameEvent {
                index: f.index as u64,
                body: frames::encode(scene, f),
            },
        );
    };
    let ctl = Control::new(&on_progress, j.stop.flag()).with_frames(&on_frame);
    let dir = j.artifacts.join(j.id);
    let ran = catch_unwind(AssertUnwindSafe(|| {
        (j.runner)(
            j.plan,
            &ctl,
            &mut |i, scene| {
                overall
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .scenes_done = i + 1;
                // finite: the library checks each scene before this callback
                // (pipeline::run_with) and the whole result before it returns
                let d = json!({"index": i, "result": scene}).to_string();
                note(held.emit(&em, EventKind::Scene, d, true));
            },
            Some(&dir),
        )
    }));
    j.frames.close(j.id);
    let ran = match ran {
        Ok(Ok(r)) => Ran::Ok(Box::new(r)),
        Ok(Err(e)) => Ran::Err(e),
        Err(payload) => Ran::Panicked {
            stage: stage.lock().unwrap_or_else(|e| e.into_inner()).clone(),
            message: panic_message(payload.as_ref()),
        },
    };
    let store_error = store_error.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(RunEnd {
        ran,
        store_error,
        held: held.take(),
    })
}

/// Remove the files of a job that did not succeed: no result lists them.
fn drop_files(j: &Job) {
    let dir = j.artifacts.join(j.id);
    if let Err(e) = std::fs::remove_dir_all(&dir) {
        if e.kind() != std::io::ErrorKind::NotFound {
            tracing::warn!(
                job = j.id,
                "cannot remove the artifacts of an unfinished run: {e}"
            );
        }
    }
}

/// A finished run, waiting to be recorded.
pub struct RunEnd {
    ran: Ran,
    store_error: Option<Error>,
    /// Events not stored during the run (the store was away): stored with
    /// the end, before it.
    held: Vec<(EventKind, String)>,
}

/// A job's end, decided and not yet stored (the store was away): kept, with
/// its result, to be stored when the store answers ([`record`]).
pub struct Ending {
    to: Status,
    result: Option<String>,
    error: Option<String>,
    held: Vec<(EventKind, String)>,
    /// Why it was not stored, the last time.
    pub why: String,
}

/// What recording a job's end did.
pub enum Recorded {
    Done(Outcome),
    /// The store cannot be reached now: try again later ([`record`]), or
    /// give up ([`give_up`]).
    Later(Ending),
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Record how the run ended: one transaction moves the job out of `running`
/// and appends its last events (any held back, the result or error, then the
/// terminal status), then they are published and the job's stream closed.
/// While the store cannot be reached the end is kept for later
/// ([`Recorded::Later`]).
pub fn finish(j: &Job, end: Result<RunEnd>) -> Recorded {
    let em = Emitter {
        store: j.store,
        hub: j.hub,
        id: j.id,
    };
    let end = match end {
        Ok(end) => end,
        Err(e) => RunEnd {
            ran: Ran::Err(e.clone()),
            store_error: Some(e),
            held: Vec::new(),
        },
    };
    let held = end.held;
    let reason = j.stop.reason();
    let (status, result, error): (Status, Option<Value>, Option<Value>) = match (
        &end.store_error,
        reason,
        end.ran,
    ) {
        // on a shared store, another instance runs the job now (this one's
        // lease ran out): its files and its log are not this run's to touch
        (Some(Error::Failed { stage, .. }), _, _) if stage == LEASE_LOST => {
            j.hub.close(j.id);
            return Recorded::Done(Outcome::Requeued);
        }
        (_, Some(Reason::LeaseLost), _) => {
            j.hub.close(j.id);
            return Recorded::Done(Outcome::Requeued);
        }
        // a full or read-only disk under the store has the disk's code
        (Some(e), _, _) => (
            Status::Failed,
            None,
            Some(failure(
                e.storage().map_or("store", |s| s.code()),
                "store",
                &format!("the job could not be recorded: {}", e.message()),
            )),
        ),
        (None, Some(Reason::Canceled), _) => (Status::Canceled, None, None),
        (None, _, Ran::Ok(r)) => (
            Status::Succeeded,
            Some(serde_json::to_value(&r).unwrap_or_default()),
            None,
        ),
        (None, Some(Reason::TimedOut), Ran::Err(Error::Canceled)) => (
            Status::Failed,
            None,
            Some(failure(
                "timeout",
                "",
                "the job ran longer than the server's limit (--max-job-seconds) and was stopped",
            )),
        ),
        (None, Some(Reason::ShuttingDown), Ran::Err(Error::Canceled)) => {
            drop_files(j);
            let ev = r#"{"status":"queued","reason":"server shutting down; the job runs again at the next start"}"#;
            let out = match j.store.requeue(j.id, ev, true) {
                Ok(Some(e)) => {
                    em.publish_all(vec![e]);
                    Outcome::Requeued
                }
                Ok(None) => Outcome::Finished(Status::Canceled),
                Err(e) => Outcome::StoreFailed(e.message()),
            };
            j.hub.close(j.id);
            return Recorded::Done(out);
        }
        (None, _, Ran::Err(Error::Canceled)) => (Status::Canceled, None, None),
        (None, _, Ran::Err(e)) => (Status::Failed, None, Some(e.to_json())),
        (None, _, Ran::Panicked { stage, message }) => (
            Status::Failed,
            None,
            Some(failure(
                "internal",
                &stage,
                &format!("the job stopped on an internal error: {message}"),
            )),
        ),
    };
    if status != Status::Succeeded {
        drop_files(j);
    }
    record(
        j,
        Ending {
            to: status,
            result: result.as_ref().map(|v| v.to_string()),
            error: error.as_ref().map(|v| v.to_string()),
            held,
            why: String::new(),
        },
    )
}

/// Store a job's end (again): its held events, its result or error and its
/// terminal status in one transaction, then publish them and close its
/// stream; kept for later while the store cannot be reached.
pub fn record(j: &Job, mut end: Ending) -> Recorded {
    let em = Emitter {
        store: j.store,
        hub: j.hub,
        id: j.id,
    };
    let mut events = end.held.clone();
    events.extend(end_events(
        end.to,
        end.result.as_deref(),
        end.error.as_deref(),
    ));
    match em.store.finish(
        em.id,
        Status::Running,
        end.to,
        end.result.as_deref(),
        end.error.as_deref(),
        now_ms(),
        &events,
    ) {
        Ok(stored) => {
            em.publish_all(stored.unwrap_or_default());
            j.hub.close(j.id);
            Recorded::Done(Outcome::Finished(end.to))
        }
        Err(e) if is_unavailable(&e) => {
            end.why = e.message();
            Recorded::Later(end)
        }
        Err(e) => {
            let out = store_failed(&em, e.message());
            j.hub.close(j.id);
            Recorded::Done(out)
        }
    }
}

/// Stop trying to store a job's end (the bound ran out, or the server
/// stops): as for a store failure. On a shared store the job, still
/// `running`, is taken back when its lease runs out and runs again.
pub fn give_up(j: &Job, end: Ending) -> Outcome {
    let em = Emitter {
        store: j.store,
        hub: j.hub,
        id: j.id,
    };
    let out = store_failed(&em, end.why);
    j.hub.close(j.id);
    out
}

/// The last events of a job ending `to`: its result or error, then its
/// terminal status.
fn end_events(to: Status, result: Option<&str>, error: Option<&str>) -> Vec<(EventKind, String)> {
    let mut events = Vec::new();
    if let Some(r) = result {
        events.push((EventKind::Result, r.to_string()));
    }
    if let Some(e) = error {
        events.push((EventKind::Error, e.to_string()));
    }
    events.push((EventKind::Status, json!({"status": to}).to_string()));
    events
}

/// Move a job from `from` to a terminal status with its last events; publish
/// them. If the store fails, subscribers still get a terminal event (not stored).
pub fn record_end(
    em: &Emitter,
    from: Status,
    to: Status,
    result: Option<&str>,
    error: Option<&str>,
) -> Outcome {
    let events = end_events(to, result, error);
    match em
        .store
        .finish(em.id, from, to, result, error, now_ms(), &events)
    {
        Ok(Some(stored)) => {
            em.publish_all(stored);
            Outcome::Finished(to)
        }
        // someone else ended it (cannot happen for a claimed job)
        Ok(None) => Outcome::Finished(to),
        Err(e) => store_failed(em, e.message()),
    }
}

/// The end of a job could not be stored: logged, and its subscribers get a
/// terminal event (not stored).
fn store_failed(em: &Emitter, message: String) -> Outcome {
    tracing::error!(job = em.id, "cannot record the end of the job: {message}");
    let body = failure("store", "store", "the job could not be recorded");
    em.publish_all(vec![
        EventRecord {
            seq: u64::MAX - 1,
            kind: EventKind::Error,
            data: body.to_string(),
        },
        EventRecord {
            seq: u64::MAX,
            kind: EventKind::Status,
            data: json!({"status": Status::Failed}).to_string(),
        },
    ]);
    Outcome::StoreFailed(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn progress<'a>(
        fraction: f64,
        residual: Option<f64>,
        detail: &'a [(&'a str, f64)],
    ) -> Progress<'a> {
        Progress {
            stage: "solve",
            fraction,
            iteration: Some(7),
            residual,
            detail,
        }
    }

    /// Every number of the event, recursively.
    fn numbers(v: &Value, out: &mut Vec<f64>) {
        match v {
            Value::Number(n) => out.push(n.as_f64().unwrap()),
            Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
            Value::Object(o) => o.values().for_each(|x| numbers(x, out)),
            _ => {}
        }
    }

    #[test]
    fn a_finite_progress_report_is_streamed_as_is() {
        let d = progress_data(
            &progress(0.25, Some(1e-3), &[("step", 3.0)]),
            0.5,
            Some(2.0),
        );
        assert_eq!(d["stage"], "solve");
        assert_eq!(d["stage_fraction"], 0.25);
        assert_eq!(d["fraction"], 0.5);
        assert_eq!(d["eta_seconds"], 2.0);
        assert_eq!(d["iteration"], 7);
        assert_eq!(d["residual"], 1e-3);
        assert_eq!(d["step"], 3.0);
    }

    #[test]
    fn a_non_finite_residual_or_fraction_is_never_streamed() {
        let detail = [
            ("step", f64::NAN),
            ("broken", 4.0),
            ("solver_seconds", f64::INFINITY),
        ];
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let d = progress_data(&progress(bad, Some(bad), &detail), bad, Some(bad));
            // the residual and the non-finite figures are left out ...
            assert!(d.get("residual").is_none(), "{d}");
            assert!(
                d.get("step").is_none() && d.get("solver_seconds").is_none(),
                "{d}"
            );
            assert_eq!(d["broken"], 4.0);
            // ... the fractions clamped to 0, the ETA absent
            assert_eq!(d["stage_fraction"], 0.0, "{d}");
            assert_eq!(d["fraction"], 0.0, "{d}");
            assert!(d["eta_seconds"].is_null());
            let mut all = Vec::new();
            numbers(&d, &mut all);
            assert!(all.iter().all(|x| x.is_finite()), "{d}");
            // and the text has no NaN either
            let text = d.to_string();
            assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
        }
        // out-of-range fractions are clamped into [0, 1]
        let d = progress_data(&progress(1.5, None, &[]), -0.5, None);
        assert_eq!(d["stage_fraction"], 1.0);
        assert_eq!(d["fraction"], 0.0);
    }
}
