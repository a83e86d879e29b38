//! The embedded store: SQLite in WAL mode with `synchronous = FULL`, so the
//! commit behind a 202 survives power loss.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

use rusqlite::types::Value;
use rusqlite::{params, Connection, OptionalExtension};

use super::*;
use crate::error::Error;

/// SQLite in WAL mode: one writer connection, and a few reader connections so
/// reads (SSE replay, lists) run beside writes. Every call is blocking: call it
/// from a blocking thread, never from the async runtime.
pub struct SqliteStore {
    writer: Mutex<Connection>,
    readers: Vec<Mutex<Connection>>,
    next_reader: AtomicUsize,
}

const READERS: usize = 4;

fn db(e: rusqlite::Error) -> Error {
    Error::failed("store", format!("database error: {e}"))
}

const SCHEMA: &str = "
PRAGMA journal_mode = WAL;
PRAGMA synchronous = FULL;
PRAGMA busy_timeout = 5000;
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    name TEXT,
    status TEXT NOT NULL,
    created_at INTEGER NOT NULL,
    started_at INTEGER,
    finished_at INTEGER,
    spec TEXT NOT NULL,
    stage TEXT,
    fraction REAL NOT NULL DEFAULT 0,
    result TEXT,
    error TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    next_seq INTEGER NOT NULL DEFAULT 1
);
CREATE INDEX IF NOT EXISTS jobs_by_time ON jobs (created_at DESC, id DESC);
CREATE INDEX IF NOT EXISTS jobs_by_status ON jobs (status, created_at DESC, id DESC);
CREATE TABLE IF NOT EXISTS events (
    job_id TEXT NOT NULL,
    seq INTEGER NOT NULL,
    kind TEXT NOT NULL,
    data TEXT NOT NULL,
    PRIMARY KEY (job_id, seq)
);
CREATE TABLE IF NOT EXISTS sweeps (
    id TEXT PRIMARY KEY,
    name TEXT,
    created_at INTEGER NOT NULL,
    spec TEXT NOT NULL,
    idempotency_key TEXT UNIQUE
);
CREATE TABLE IF NOT EXISTS sweep_jobs (
    sweep_id TEXT NOT NULL,
    idx INTEGER NOT NULL,
    job_id TEXT NOT NULL,
    params TEXT NOT NULL,
    PRIMARY KEY (sweep_id, idx)
);
";

/// Columns added after the first release, for stores made by older versions.
const ADDED_COLUMNS: [(&str, &str); 2] = [
    ("stage_fraction", "REAL NOT NULL DEFAULT 0"),
    ("idempotency_key", "TEXT"),
];

const INDEXES: &str = "
CREATE UNIQUE INDEX IF NOT EXISTS jobs_by_key ON jobs (idempotency_key) WHERE idempotency_key IS NOT NULL;
CREATE INDEX IF NOT EXISTS jobs_by_finish ON jobs (finished_at) WHERE finished_at IS NOT NULL;
";

/// Retention: the sweeps none of whose children are left.
const PRUNE_SWEEPS: [&str; 2] = [
    "DELETE FROM sweep_jobs WHERE sweep_id IN (SELECT sweep_id FROM sweep_jobs GROUP BY sweep_id \
     HAVING SUM(job_id IN (SELECT id FROM jobs)) = 0)",
    "DELETE FROM sweeps WHERE id NOT IN (SELECT sweep_id FROM sweep_jobs)",
];

impl SqliteStore {
    pub fn open(path: &Path) -> Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| {
                Error::failed("store", format!("cannot create {}: {e}", dir.display()))
            })?;
        }
        let conn = Connection::open(path).map_err(db)?;
        conn.execute_batch(SCHEMA).map_err(db)?;
        for (name, decl) in ADDED_COLUMNS {
            let has: bool = conn
                .query_row(
                    "SELECT COUNT(*) FROM pragma_table_info('jobs') WHERE name = ?1",
                    [name],
                    |r| r.get::<_, i64>(0),
                )
                .map_err(db)?
                > 0;
            if !has {
                conn.execute_batch(&format!("ALTER TABLE jobs ADD COLUMN {name} {decl}"))
                    .map_err(db)?;
            }
        }
        conn.execute_batch(INDEXES).map_err(db)?;
        let mut readers = Vec::with_capacity(READERS);
        for _ in 0..READERS {
            let r = Connection::open_with_flags(
                path,
                rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY
                    | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
            )
            .map_err(db)?;
            r.execute_batch("PRAGMA busy_timeout = 5000;").map_err(db)?;
            readers.push(Mutex::new(r));
        }
        Ok(SqliteStore {
            writer: Mutex::new(conn),
            readers,
            next_reader: AtomicUsize::new(0),
        })
    }

    fn writer(&self) -> MutexGuard<'_, Connection> {
        self.writer.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A free reader connection, or wait for the next one in turn.
    fn reader(&self) -> MutexGuard<'_, Connection> {
        for r in &self.readers {
            if let Ok(g) = r.try_lock() {
                return g;
            }
        }
        let i = self.next_reader.fetch_add(1, Ordering::Relaxed) % self.readers.len();
        self.readers[i].lock().unwrap_or_else(|p| p.into_inner())
    }
}

const COLUMNS: &str = "id, name, status, created_at, started_at, finished_at, spec, stage, fraction, result, error, attempts, stage_fraction, idempotency_key";
/// The same without the result and the spec, for lists (neither is shown).
const LIST_COLUMNS: &str = "id, name, status, created_at, started_at, finished_at, '', stage, fraction, NULL, error, attempts, stage_fraction, idempotency_key";

const TERMINAL: &str = "('succeeded', 'failed', 'canceled')";

fn row_to_job(r: &rusqlite::Row) -> rusqlite::Result<JobRecord> {
    let status: String = r.get(2)?;
    Ok(JobRecord {
        id: r.get(0)?,
        name: r.get(1)?,
        status: Status::parse(&status).unwrap_or(Status::Failed),
        created_at: r.get(3)?,
        started_at: r.get(4)?,
        finished_at: r.get(5)?,
        spec: r.get(6)?,
        stage: r.get(7)?,
        fraction: r.get(8)?,
        result: r.get(9)?,
        error: r.get(10)?,
        attempts: r.get(11)?,
        stage_fraction: r.get(12)?,
        idempotency_key: r.get(13)?,
    })
}

fn get_in(conn: &Connection, id: &str) -> Result<Option<JobRecord>> {
    conn.query_row(
        &format!("SELECT {COLUMNS} FROM jobs WHERE id = ?1"),
        [id],
        row_to_job,
    )
    .optional()
    .map_err(db)
}

fn append_in(tx: &Connection, id: &str, kind: EventKind, data: &str) -> Result<u64> {
    let seq: i64 = tx
        .query_row(
            "UPDATE jobs SET next_seq = next_seq + 1 WHERE id = ?1 RETURNING next_seq - 1",
            [id],
            |r| r.get(0),
        )
        .map_err(db)?;
    tx.execute(
        "INSERT INTO events (job_id, seq, kind, data) VALUES (?1, ?2, ?3, ?4)",
        params![id, seq, kind.as_str(), data],
    )
    .map_err(db)?;
    Ok(seq as u64)
}

fn delete_in(tx: &Connection, id: &str) -> Result<()> {
    tx.execute("DELETE FROM events WHERE job_id = ?1", [id])
        .map_err(db)?;
    tx.execute("DELETE FROM jobs WHERE id = ?1", [id])
        .map_err(db)?;
    Ok(())
}

/// The WHERE clause of a filter (without the page cursor) and its arguments.
fn filter_sql(f: &ListFilter) -> (String, Vec<Value>) {
    let mut sql = String::from(" WHERE 1 = 1");
    let mut args: Vec<Value> = Vec::new();
    if !f.statuses.is_empty() {
        let marks = vec!["?"; f.statuses.len()].join(", ");
        sql.push_str(&format!(" AND status IN ({marks})"));
        args.extend(
            f.statuses
                .iter()
                .map(|s| Value::from(s.as_str().to_string())),
        );
    }
    if let Some(p) = &f.name_prefix {
        sql.push_str(" AND substr(name, 1, length(?)) = ?");
        args.push(p.clone().into());
        args.push(p.clone().into());
    }
    if let Some(t) = f.created_after {
        sql.push_str(" AND created_at >= ?");
        args.push(t.into());
    }
    if let Some(t) = f.created_before {
        sql.push_str(" AND created_at < ?");
        args.push(t.into());
    }
    (sql, args)
}

impl JobStore for SqliteStore {
    fn insert(&self, j: &JobRecord) -> Result<Inserted> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        if let Some(key) = &j.idempotency_key {
            let existing = tx
                .query_row(
                    &format!("SELECT {COLUMNS} FROM jobs WHERE idempotency_key = ?1"),
                    [key],
                    row_to_job,
                )
                .optional()
                .map_err(db)?;
            if let Some(e) = existing {
                return Ok(Inserted::Existing(e));
            }
        }
        tx.execute(
            "INSERT INTO jobs (id, name, status, created_at, spec, idempotency_key) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![j.id, j.name, j.status.as_str(), j.created_at, j.spec, j.idempotency_key],
        )
        .map_err(db)?;
        let data = r#"{"status":"queued"}"#;
        let seq = append_in(&tx, &j.id, EventKind::Status, data)?;
        tx.commit().map_err(db)?;
        Ok(Inserted::New(EventRecord {
            seq,
            kind: EventKind::Status,
            data: data.into(),
        }))
    }

    fn get(&self, id: &str) -> Result<Option<JobRecord>> {
        get_in(&self.reader(), id)
    }

    fn list(&self, f: &ListFilter) -> Result<JobPage> {
        let conn = self.reader();
        let (wh, args) = filter_sql(f);
        let total: i64 = conn
            .query_row(
                &format!("SELECT COUNT(*) FROM jobs{wh}"),
                rusqlite::params_from_iter(args.iter()),
                |r| r.get(0),
            )
            .map_err(db)?;
        let cursor: Option<(i64, String)> = match &f.after {
            Some(a) => conn
                .query_row("SELECT created_at, id FROM jobs WHERE id = ?1", [a], |r| {
                    Ok((r.get(0)?, r.get(1)?))
                })
                .optional()
                .map_err(db)?,
            None => None,
        };
        let mut sql = format!("SELECT {LIST_COLUMNS} FROM jobs{wh}");
        let mut args = args;
        if let Some((t, id)) = cursor {
            sql.push_str(" AND (created_at < ? OR (created_at = ? AND id < ?))");
            args.push(t.into());
            args.push(t.into());
            args.push(id.into());
        }
        sql.push_str(" ORDER BY created_at DESC, id DESC LIMIT ?");
        args.push((f.limit as i64).into());
        let mut stmt = conn.prepare(&sql).map_err(db)?;
        let jobs = stmt
            .query_map(rusqlite::params_from_iter(args), row_to_job)
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        Ok(JobPage {
            jobs,
            total: total as u64,
        })
    }

    fn claim(&self, id: &str, now: i64) -> Result<Option<EventRecord>> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let attempt: Option<i64> = tx
            .query_row(
                "UPDATE jobs SET status = 'running', started_at = ?2, attempts = attempts + 1, stage = NULL, stage_fraction = 0, fraction = 0 WHERE id = ?1 AND status = 'queued' RETURNING attempts",
                params![id, now],
                |r| r.get(0),
            )
            .optional()
            .map_err(db)?;
        let Some(attempt) = attempt else {
            return Ok(None);
        };
        let data = serde_json::json!({"status": "running", "attempt": attempt}).to_string();
        let seq = append_in(&tx, id, EventKind::Status, &data)?;
        tx.commit().map_err(db)?;
        Ok(Some(EventRecord {
            seq,
            kind: EventKind::Status,
            data,
        }))
    }

    fn progress(&self, id: &str, stage: &str, stage_fraction: f64, fraction: f64) -> Result<()> {
        self.writer()
            .execute(
                "UPDATE jobs SET stage = ?2, stage_fraction = ?3, fraction = ?4 WHERE id = ?1",
                params![id, stage, stage_fraction, fraction],
            )
            .map_err(db)?;
        Ok(())
    }

    fn finish(
        &self,
        id: &str,
        from: Status,
        to: Status,
        result: Option<&str>,
        error: Option<&str>,
        now: i64,
        events: &[(EventKind, String)],
    ) -> Result<Option<Vec<EventRecord>>> {
        debug_assert!(to.is_terminal());
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let changed = tx
            .execute(
                "UPDATE jobs SET status = ?3, result = ?4, error = ?5, finished_at = ?6 WHERE id = ?1 AND status = ?2",
                params![id, from.as_str(), to.as_str(), result, error, now],
            )
            .map_err(db)?;
        if changed == 0 {
            return Ok(None);
        }
        let mut out = Vec::with_capacity(events.len());
        for (kind, data) in events {
            let seq = append_in(&tx, id, *kind, data)?;
            out.push(EventRecord {
                seq,
                kind: *kind,
                data: data.clone(),
            });
        }
        tx.commit().map_err(db)?;
        Ok(Some(out))
    }

    fn requeue(&self, id: &str, event: &str, refund: bool) -> Result<Option<EventRecord>> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let changed = tx
            .execute(
                "UPDATE jobs SET status = 'queued', started_at = NULL, stage = NULL, stage_fraction = 0, fraction = 0, attempts = max(attempts - ?2, 0) WHERE id = ?1 AND status = 'running'",
                params![id, refund as i64],
            )
            .map_err(db)?;
        if changed == 0 {
            return Ok(None);
        }
        tx.execute(
            "DELETE FROM events WHERE job_id = ?1 AND kind != 'status'",
            [id],
        )
        .map_err(db)?;
        let seq = append_in(&tx, id, EventKind::Status, event)?;
        tx.commit().map_err(db)?;
        Ok(Some(EventRecord {
            seq,
            kind: EventKind::Status,
            data: event.into(),
        }))
    }

    fn append_event(&self, id: &str, kind: EventKind, data: &str) -> Result<u64> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let seq = append_in(&tx, id, kind, data)?;
        tx.commit().map_err(db)?;
        Ok(seq)
    }

    fn events_after(&self, id: &str, after: u64, limit: usize) -> Result<Vec<EventRecord>> {
        let conn = self.reader();
        let mut stmt = conn
            .prepare_cached(
                "SELECT seq, kind, data FROM events WHERE job_id = ?1 AND seq > ?2 ORDER BY seq LIMIT ?3",
            )
            .map_err(db)?;
        let rows = stmt
            .query_map(params![id, after as i64, limit as i64], |r| {
                Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?, r.get(2)?))
            })
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        rows.into_iter()
            .map(|(seq, kind, data)| {
                let kind = EventKind::parse(&kind).ok_or_else(|| {
                    Error::failed("store", format!("unknown event kind {kind:?}"))
                })?;
                Ok(EventRecord {
                    seq: seq as u64,
                    kind,
                    data,
                })
            })
            .collect()
    }

    fn interrupted(&self) -> Result<Vec<Interrupted>> {
        let conn = self.writer();
        let mut stmt = conn
            .prepare(
                "SELECT id, attempts FROM jobs WHERE status = 'running' ORDER BY created_at, id",
            )
            .map_err(db)?;
        let rows = stmt
            .query_map([], |r| {
                Ok(Interrupted {
                    id: r.get(0)?,
                    attempts: r.get(1)?,
                })
            })
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        Ok(rows)
    }

    fn queued(&self) -> Result<Vec<(String, String)>> {
        let conn = self.writer();
        let mut stmt = conn
            .prepare("SELECT id, spec FROM jobs WHERE status = 'queued' ORDER BY created_at, id")
            .map_err(db)?;
        let rows = stmt
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        Ok(rows)
    }

    fn delete(&self, id: &str) -> Result<Deleted> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let status: Option<String> = tx
            .query_row("SELECT status FROM jobs WHERE id = ?1", [id], |r| r.get(0))
            .optional()
            .map_err(db)?;
        let Some(status) = status else {
            return Ok(Deleted::NotFound);
        };
        let status = Status::parse(&status).unwrap_or(Status::Failed);
        if !status.is_terminal() {
            return Ok(Deleted::NotFinished(status));
        }
        delete_in(&tx, id)?;
        tx.commit().map_err(db)?;
        Ok(Deleted::Gone)
    }

    fn prune(&self, finished_before: Option<i64>, keep_max: Option<usize>) -> Result<Vec<String>> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let mut ids: Vec<String> = Vec::new();
        if let Some(t) = finished_before {
            let mut stmt = tx
                .prepare(&format!(
                    "SELECT id FROM jobs WHERE status IN {TERMINAL} AND finished_at < ?1 ORDER BY finished_at, id"
                ))
                .map_err(db)?;
            ids.extend(
                stmt.query_map([t], |r| r.get::<_, String>(0))
                    .map_err(db)?
                    .collect::<rusqlite::Result<Vec<_>>>()
                    .map_err(db)?,
            );
        }
        if let Some(keep) = keep_max {
            let mut stmt = tx
                .prepare(&format!(
                    "SELECT id FROM jobs WHERE status IN {TERMINAL} ORDER BY finished_at DESC, id DESC LIMIT -1 OFFSET ?1"
                ))
                .map_err(db)?;
            let mut older = stmt
                .query_map([keep as i64], |r| r.get::<_, String>(0))
                .map_err(db)?
                .collect::<rusqlite::Result<Vec<_>>>()
                .map_err(db)?;
            older.reverse();
            for id in older {
                if !ids.contains(&id) {
                    ids.push(id);
                }
            }
        }
        for id in &ids {
            delete_in(&tx, id)?;
        }
        if !ids.is_empty() {
            // a sweep goes with the last of its children
            for q in PRUNE_SWEEPS {
                tx.execute(q, []).map_err(db)?;
            }
        }
        tx.commit().map_err(db)?;
        Ok(ids)
    }

    fn insert_sweep(&self, sw: &SweepRecord, jobs: &[JobRecord]) -> Result<SweepInserted> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        if let Some(key) = &sw.idempotency_key {
            // the one writer holds the lock: no other insert races this
            let first: Option<String> = tx
                .query_row(
                    "SELECT id FROM sweeps WHERE idempotency_key = ?1",
                    [key],
                    |r| r.get(0),
                )
                .optional()
                .map_err(db)?;
            if let Some(first) = first {
                drop(tx);
                drop(conn);
                return self
                    .get_sweep(&first)?
                    .map(SweepInserted::Existing)
                    .ok_or_else(|| Error::failed("store", "a sweep vanished while read"));
            }
        }
        tx.execute(
            "INSERT INTO sweeps (id, name, created_at, spec, idempotency_key) VALUES (?1, ?2, ?3, ?4, ?5)",
            params![sw.id, sw.name, sw.created_at, sw.spec, sw.idempotency_key],
        )
        .map_err(db)?;
        let data = r#"{"status":"queued"}"#;
        let mut out = Vec::with_capacity(jobs.len());
        for (i, (j, (_, p))) in jobs.iter().zip(&sw.children).enumerate() {
            tx.execute(
                "INSERT INTO jobs (id, name, status, created_at, spec) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![j.id, j.name, j.status.as_str(), j.created_at, j.spec],
            )
            .map_err(db)?;
            tx.execute(
                "INSERT INTO sweep_jobs (sweep_id, idx, job_id, params) VALUES (?1, ?2, ?3, ?4)",
                params![sw.id, i as i64, j.id, p],
            )
            .map_err(db)?;
            let seq = append_in(&tx, &j.id, EventKind::Status, data)?;
            out.push(EventRecord {
                seq,
                kind: EventKind::Status,
                data: data.into(),
            });
        }
        tx.commit().map_err(db)?;
        Ok(SweepInserted::New(out))
    }

    fn get_sweep(&self, id: &str) -> Result<Option<SweepRecord>> {
        let conn = self.reader();
        let head = conn
            .query_row(
                "SELECT name, created_at, spec, idempotency_key FROM sweeps WHERE id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
            )
            .optional()
            .map_err(db)?;
        let Some((name, created_at, spec, idempotency_key)) = head else {
            return Ok(None);
        };
        let mut stmt = conn
            .prepare_cached(
                "SELECT job_id, params FROM sweep_jobs WHERE sweep_id = ?1 ORDER BY idx",
            )
            .map_err(db)?;
        let children = stmt
            .query_map([id], |r| Ok((r.get(0)?, r.get(1)?)))
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        Ok(Some(SweepRecord {
            id: id.to_string(),
            name,
            created_at,
            spec,
            children,
            idempotency_key,
        }))
    }

    fn delete_sweep(&self, id: &str) -> Result<bool> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        tx.execute("DELETE FROM sweep_jobs WHERE sweep_id = ?1", [id])
            .map_err(db)?;
        let n = tx
            .execute("DELETE FROM sweeps WHERE id = ?1", [id])
            .map_err(db)?;
        tx.commit().map_err(db)?;
        Ok(n > 0)
    }

    fn count_by_status(&self) -> Result<Vec<(Status, u64)>> {
        let conn = self.reader();
        let mut stmt = conn
            .prepare_cached("SELECT status, COUNT(*) FROM jobs GROUP BY status")
            .map_err(db)?;
        let rows = stmt
            .query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?)))
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        Ok(Status::ALL
            .iter()
            .map(|s| {
                (
                    *s,
                    rows.iter()
                        .find(|(n, _)| n == s.as_str())
                        .map(|r| r.1 as u64)
                        .unwrap_or(0),
                )
            })
            .collect())
    }
}

#[cfg(test)]
mod tests;
