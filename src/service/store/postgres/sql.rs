//! The shared store's own SQL pieces (the rest is `store/sql/`): rows and
//! arguments for the driver, event appends and their notifications.

use deadpool_postgres::Transaction;
use tokio_postgres::types::ToSql;
use tokio_postgres::Row;

use super::db;
use crate::error::Result;
use crate::service::event::EventKind;
use crate::service::store::sql::{self, Arg, Placeholders};
use crate::service::store::*;

/// The dialect's argument marks.
pub(super) const D: Placeholders = Placeholders::Dollar;

impl sql::Row for Row {
    fn opt_text(&self, i: usize) -> Result<Option<String>> {
        self.try_get(i).map_err(db)
    }
    fn opt_int(&self, i: usize) -> Result<Option<i64>> {
        self.try_get(i).map_err(db)
    }
    fn real(&self, i: usize) -> Result<f64> {
        self.try_get(i).map_err(db)
    }
}

/// Every row decoded by `f`.
pub(super) fn decode<T>(rows: &[Row], f: impl Fn(&Row) -> Result<T>) -> Result<Vec<T>> {
    rows.iter().map(f).collect()
}

/// Append one event (the job's row gives its seq) and announce it; the
/// notification is delivered when the transaction commits.
/// Store a new job row by `stmt` (the dialect's INSERT_JOB, perhaps with an
/// ON CONFLICT clause), with `key` as its idempotency key; the rows written.
pub(super) async fn insert_job_in(
    tx: &Transaction<'_>,
    stmt: &str,
    j: &JobRecord,
    key: &Option<String>,
) -> Result<u64> {
    let needs = crate::service::store::sql::row::needs_text(j.needs.as_ref());
    tx.execute(
        stmt,
        &[
            &j.id,
            &j.name,
            &j.status.as_str(),
            &j.created_at,
            &j.spec,
            key,
            &j.plan,
            &needs,
        ],
    )
    .await
    .map_err(db)
}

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

/// A built statement's arguments as the driver takes them.
pub(super) fn pg_args(args: &[Arg]) -> Vec<Box<dyn ToSql + Sync + Send>> {
    args.iter()
        .map(|a| -> Box<dyn ToSql + Sync + Send> {
            match a {
                Arg::Text(s) => Box::new(s.clone()),
                Arg::Int(i) => Box::new(*i),
            }
        })
        .collect()
}

pub(super) fn refs(args: &[Box<dyn ToSql + Sync + Send>]) -> Vec<&(dyn ToSql + Sync)> {
    args.iter()
        .map(|a| a.as_ref() as &(dyn ToSql + Sync))
        .collect()
}
