//! The shared store's SQL pieces: column lists, rows to records, event
//! appends and their notifications, list filters.

use deadpool_postgres::Transaction;
use tokio_postgres::types::ToSql;
use tokio_postgres::Row;

use super::db;
use crate::error::{Error, Result};
use crate::service::event::EventKind;
use crate::service::store::*;

pub(super) const COLUMNS: &str = "id, name, status, created_at, started_at, finished_at, spec, stage, fraction, result, error, attempts, stage_fraction, idempotency_key";
/// The same without the result and the spec, for lists (neither is shown).
pub(super) const LIST_COLUMNS: &str = "id, name, status, created_at, started_at, finished_at, '' AS spec, stage, fraction, NULL::text AS result, error, attempts, stage_fraction, idempotency_key";

pub(super) const TERMINAL: &str = "('succeeded', 'failed', 'canceled')";

pub(super) fn row_to_job(r: &Row) -> JobRecord {
    let status: String = r.get(2);
    JobRecord {
        id: r.get(0),
        name: r.get(1),
        status: Status::parse(&status).unwrap_or(Status::Failed),
        created_at: r.get(3),
        started_at: r.get(4),
        finished_at: r.get(5),
        spec: r.get(6),
        stage: r.get(7),
        fraction: r.get(8),
        result: r.get(9),
        error: r.get(10),
        attempts: r.get(11),
        stage_fraction: r.get(12),
        idempotency_key: r.get(13),
    }
}

pub(super) fn row_to_event(r: &Row) -> Result<EventRecord> {
    let kind: String = r.get(1);
    Ok(EventRecord {
        seq: r.get::<_, i64>(0) as u64,
        kind: EventKind::parse(&kind)
            .ok_or_else(|| Error::failed("store", format!("unknown event kind {kind:?}")))?,
        data: r.get(2),
    })
}

/// Append one event (the job's row gives its seq) and announce it; the
/// notification is delivered when the transaction commits.
pub(super) async fn append_in(
    tx: &Transaction<'_>,
    id: &str,
    kind: EventKind,
    data: &str,
) -> Result<u64> {
    let row = tx
        .query_one(
            "WITH s AS (UPDATE jobs SET next_seq = next_seq + 1 WHERE id = $1 RETURNING next_seq - 1 AS seq),
                  e AS (INSERT INTO events (job_id, seq, kind, data) SELECT $1, seq, $2, $3 FROM s RETURNING seq)
             SELECT seq, pg_notify('msm_events', $1) FROM e",
            &[&id, &kind.as_str(), &data],
        )
        .await
        .map_err(db)?;
    Ok(row.get::<_, i64>(0) as u64)
}

pub(super) async fn append_all(
    tx: &Transaction<'_>,
    id: &str,
    events: &[(EventKind, String)],
) -> Result<Vec<EventRecord>> {
    let mut out = Vec::with_capacity(events.len());
    for (kind, data) in events {
        let seq = append_in(tx, id, *kind, data).await?;
        out.push(EventRecord {
            seq,
            kind: *kind,
            data: data.clone(),
        });
    }
    Ok(out)
}

pub(super) async fn notify_queue(tx: &Transaction<'_>) -> Result<()> {
    tx.execute("SELECT pg_notify('msm_queue', '')", &[])
        .await
        .map_err(db)?;
    Ok(())
}

/// The WHERE clause of a filter (without the page cursor) and its arguments.
pub(super) fn filter_sql(f: &ListFilter) -> (String, Vec<Box<dyn ToSql + Sync + Send>>) {
    let mut sql = String::from(" WHERE TRUE");
    let mut args: Vec<Box<dyn ToSql + Sync + Send>> = Vec::new();
    if !f.statuses.is_empty() {
        let names: Vec<String> = f.statuses.iter().map(|s| s.as_str().into()).collect();
        args.push(Box::new(names));
        sql.push_str(&format!(" AND status = ANY(${})", args.len()));
    }
    if let Some(p) = &f.name_prefix {
        args.push(Box::new(p.clone()));
        sql.push_str(&format!(" AND starts_with(name, ${})", args.len()));
    }
    if let Some(t) = f.created_after {
        args.push(Box::new(t));
        sql.push_str(&format!(" AND created_at >= ${}", args.len()));
    }
    if let Some(t) = f.created_before {
        args.push(Box::new(t));
        sql.push_str(&format!(" AND created_at < ${}", args.len()));
    }
    (sql, args)
}

pub(super) fn refs(args: &[Box<dyn ToSql + Sync + Send>]) -> Vec<&(dyn ToSql + Sync)> {
    args.iter()
        .map(|a| a.as_ref() as &(dyn ToSql + Sync))
        .collect()
}
