//! Rows to records: the job columns both stores select, and their decoding
//! through [`Row`], the few typed reads a driver's row type gives.

use crate::error::{Error, Result};
use crate::service::event::{EventKind, EventRecord};
use crate::service::store::{InputRecord, JobRecord, Limits, Needs, Status};

/// A job's columns, in the order [`job`] reads them.
pub const COLUMNS: &str = "id, name, status, created_at, started_at, finished_at, spec, stage, fraction, result, error, attempts, stage_fraction, idempotency_key, plan, needs";
/// The same without the result, the spec and the plan, for lists (none is
/// shown).
pub const LIST_COLUMNS: &str = "id, name, status, created_at, started_at, finished_at, '' AS spec, stage, fraction, CAST(NULL AS TEXT) AS result, error, attempts, stage_fraction, idempotency_key, CAST(NULL AS TEXT) AS plan, needs";
/// An event's columns, in the order [`event`] reads them.
pub const EVENT_COLUMNS: &str = "seq, kind, data";

/// A result row of either driver, read by column index.
pub trait Row {
    fn opt_text(&self, i: usize) -> Result<Option<String>>;
    fn opt_int(&self, i: usize) -> Result<Option<i64>>;
    fn real(&self, i: usize) -> Result<f64>;

    fn text(&self, i: usize) -> Result<String> {
        self.opt_text(i)?.ok_or_else(|| null(i))
    }
    fn int(&self, i: usize) -> Result<i64> {
        self.opt_int(i)?.ok_or_else(|| null(i))
    }
}

fn null(i: usize) -> Error {
    Error::failed(
        "store",
        format!("column {i} is NULL where a value was expected"),
    )
}

/// A status as stored; an unknown one reads as failed (it cannot run).
pub fn status(s: &str) -> Status {
    Status::parse(s).unwrap_or(Status::Failed)
}

/// A row of [`COLUMNS`] or [`LIST_COLUMNS`].
pub fn job(r: &impl Row) -> Result<JobRecord> {
    Ok(JobRecord {
        id: r.text(0)?,
        name: r.opt_text(1)?,
        status: status(&r.text(2)?),
        created_at: r.int(3)?,
        started_at: r.opt_int(4)?,
        finished_at: r.opt_int(5)?,
        spec: r.text(6)?,
        stage: r.opt_text(7)?,
        fraction: r.real(8)?,
        result: r.opt_text(9)?,
        error: r.opt_text(10)?,
        attempts: r.int(11)?,
        stage_fraction: r.real(12)?,
        idempotency_key: r.opt_text(13)?,
        plan: r.opt_text(14)?,
        needs: needs(r.opt_text(15)?.as_deref()),
    })
}

/// Needs as stored: JSON text, None for none.
pub fn needs_text(n: Option<&Needs>) -> Option<String> {
    n.map(|n| serde_json::to_string(n).expect("needs are plain numbers"))
}

/// Stored needs; needs this msm cannot read count as none (any instance
/// may take the job, and admits it again), so no job waits for ever.
pub fn needs(text: Option<&str>) -> Option<Needs> {
    text.and_then(|t| serde_json::from_str(t).ok())
}

/// Limits as stored (JSON text, the fields named as [`Needs`]'s).
pub fn limits_text(l: &Limits) -> String {
    serde_json::to_string(l).expect("limits are plain numbers")
}

pub fn limits(text: &str) -> Result<Limits> {
    serde_json::from_str(text)
        .map_err(|e| Error::failed("store", format!("unreadable instance limits: {e}")))
}

/// A row of [`EVENT_COLUMNS`].
pub fn event(r: &impl Row) -> Result<EventRecord> {
    let kind = r.text(1)?;
    Ok(EventRecord {
        seq: r.int(0)? as u64,
        kind: EventKind::parse(&kind)
            .ok_or_else(|| Error::failed("store", format!("unknown event kind {kind:?}")))?,
        data: r.text(2)?,
    })
}

/// A row of [`super::query::GET_INPUT`].
pub fn input(r: &impl Row) -> Result<InputRecord> {
    Ok(InputRecord {
        id: r.text(0)?,
        size: r.int(1)?.max(0) as u64,
        summary: r.text(2)?,
        created_at: r.int(3)?,
        used_at: r.int(4)?,
    })
}
