//! Sweeps on the scheduler: every child admitted before any is stored, the
//! queue's room checked for all of them, the sweep and its children stored in
//! one commit, then queued like any job. Cancel and delete apply to the
//! children.

use serde_json::Value;

use super::{Refusal, Scheduler};
use crate::error::{Error, Result};
use crate::service::now_ms;
use crate::service::store::{Deleted, JobRecord, Status, SweepInserted, SweepRecord};
use crate::service::sweep::{in_template, SweepSpec};

/// A sweep accepted: the one stored now, or the first one stored with the
/// same idempotency key (`replayed`).
#[derive(Debug, Clone)]
pub struct SweepSubmitted {
    pub sweep: SweepRecord,
    pub replayed: bool,
}

/// What deleting a sweep did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SweepDeleted {
    Gone,
    NotFound,
    /// A child has not finished: nothing was deleted.
    NotFinished(Status),
}

impl Scheduler {
    /// Admit, check room, persist and queue a sweep's children. Blocking.
    pub fn submit_sweep(
        &self,
        body: &str,
        key: Option<&str>,
    ) -> std::result::Result<SweepSubmitted, Refusal> {
        if self.is_shutting_down() {
            return Err(Refusal::ShuttingDown);
        }
        let spec = SweepSpec::parse(body).map_err(Refusal::Job)?;
        let kids = spec.expand().map_err(Refusal::Job)?;
        // more children than the queue ever holds: no retry would help
        if kids.len() > self.config.queue {
            return Err(Refusal::Job(Error::TooBig {
                field: "parameters".into(),
                message: format!(
                    "the sweep has {} children; the queue holds at most {} jobs (--queue)",
                    kids.len(),
                    self.config.queue
                ),
                estimate: kids.len() as f64,
                limit: self.config.queue as f64,
            }));
        }
        let mut plans = Vec::with_capacity(kids.len());
        let mut jobs = Vec::with_capacity(kids.len());
        let mut children = Vec::with_capacity(kids.len());
        for (i, (params, child)) in kids.iter().enumerate() {
            let text = child.to_string();
            let plan = self.admit(&text).map_err(|e| {
                let which = Value::Object(params.clone());
                Refusal::Job(in_template(e, &format!(" (child {i}: {which})")))
            })?;
            let rec = JobRecord::queued(
                uuid::Uuid::now_v7().to_string(),
                plan.name.clone(),
                text,
                None,
                Some(plan.to_stored()),
                Some(plan.needs.clone()),
            );
            children.push((rec.id.clone(), Value::Object(params.clone()).to_string()));
            jobs.push(rec);
            plans.push(plan);
        }
        self.fits_disk(&plans)?;
        let room = self.room(jobs.len())?;
        let sweep = SweepRecord {
            id: uuid::Uuid::now_v7().to_string(),
            name: spec.name.clone(),
            created_at: now_ms(),
            spec: body.to_string(),
            children,
            idempotency_key: key.map(str::to_string),
        };
        match self.store.insert_sweep(&sweep, &jobs) {
            Err(e) => Err(Refusal::Store(e)),
            Ok(SweepInserted::Existing(first)) => {
                if first.spec == body {
                    Ok(SweepSubmitted {
                        sweep: first,
                        replayed: true,
                    })
                } else {
                    Err(Refusal::KeyReused(first.id))
                }
            }
            Ok(SweepInserted::New(events)) => {
                room.queue(
                    jobs.into_iter()
                        .zip(plans)
                        .zip(events)
                        .map(|((rec, plan), ev)| (rec.id, plan, ev))
                        .collect(),
                );
                Ok(SweepSubmitted {
                    sweep,
                    replayed: false,
                })
            }
        }
    }

    /// Cancel every child that has not ended; None for an unknown sweep.
    /// Blocking.
    pub fn cancel_sweep(&self, id: &str) -> Result<Option<SweepRecord>> {
        let Some(sweep) = self.store.get_sweep(id)? else {
            return Ok(None);
        };
        for (child, _) in &sweep.children {
            self.cancel(child)?;
        }
        Ok(Some(sweep))
    }

    /// Delete a sweep whose children have all ended, with them (their events
    /// and artifacts). Blocking.
    pub fn delete_sweep(&self, id: &str) -> Result<SweepDeleted> {
        let Some(sweep) = self.store.get_sweep(id)? else {
            return Ok(SweepDeleted::NotFound);
        };
        for (child, _) in &sweep.children {
            if let Some(j) = self.store.get(child)? {
                if !j.status.is_terminal() {
                    return Ok(SweepDeleted::NotFinished(j.status));
                }
            }
        }
        for (child, _) in &sweep.children {
            match self.delete(child)? {
                Deleted::Gone | Deleted::NotFound => {}
                Deleted::NotFinished(s) => return Ok(SweepDeleted::NotFinished(s)),
            }
        }
        self.store.delete_sweep(id)?;
        Ok(SweepDeleted::Gone)
    }
}
