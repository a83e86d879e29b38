//! The job store: jobs, their event logs and results, behind a small trait so a
//! server-grade database can replace the embedded SQLite later. Knows nothing of
//! physics or HTTP. All methods are short and synchronous; the SQLite store
//! serialises them on one connection in WAL mode.

use std::path::Path;
use std::sync::Mutex;

use rusqlite::{params, Connection, OptionalExtension};
use serde::Serialize;

use crate::error::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Queued,
    Running,
    Succeeded,
    Failed,
    Canceled,
}

impl Status {
    pub const ALL: [Status; 5] = [
        Status::Queued,
        Status::Running,
        Status::Succeeded,
        Status::Failed,
        Status::Canceled,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Queued => "queued",
            Status::Running => "running",
            Status::Succeeded => "succeeded",
            Status::Failed => "failed",
            Status::Canceled => "canceled",
        }
    }

    pub fn parse(s: &str) -> Option<Status> {
        Status::ALL.iter().copied().find(|x| x.as_str() == s)
    }

    pub fn is_terminal(&self) -> bool {
        matches!(self, Status::Succeeded | Status::Failed | Status::Canceled)
    }
}

/// One job as stored. Times are Unix milliseconds.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    pub id: String,
    pub name: Option<String>,
    pub status: Status,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    /// The job as submitted (JSON).
    pub spec: String,
    pub stage: Option<String>,
    pub fraction: f64,
    /// Result JSON when succeeded.
    pub result: Option<String>,
    /// Error JSON when failed.
    pub error: Option<String>,
    /// Times the job was started (more than 1 after a restart).
    pub attempts: i64,
}

/// One event of a job's log; `seq` increases per job.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRecord {
    pub seq: u64,
    pub kind: String,
    pub data: String,
}

pub trait JobStore: Send + Sync {
    /// Insert a new queued job; durable when this returns.
    fn insert(&self, job: &JobRecord) -> Result<()>;
    fn get(&self, id: &str) -> Result<Option<JobRecord>>;
    /// Newest first; `after` is the id of the last job of the previous page.
    fn list(
        &self,
        status: Option<Status>,
        limit: usize,
        after: Option<&str>,
    ) -> Result<Vec<JobRecord>>;
    /// Mark running (sets started_at, counts the attempt).
    fn start(&self, id: &str, now: i64) -> Result<()>;
    fn progress(&self, id: &str, stage: &str, fraction: f64) -> Result<()>;
    /// Final status with result or error.
    fn finish(
        &self,
        id: &str,
        status: Status,
        result: Option<&str>,
        error: Option<&str>,
        now: i64,
    ) -> Result<()>;
    /// Back to queued (graceful shutdown of a running job).
    fn requeue(&self, id: &str) -> Result<()>;
    /// Append to the job's event log; returns the event's seq.
    fn append_event(&self, id: &str, kind: &str, data: &str) -> Result<u64>;
    fn events_after(&self, id: &str, after: u64) -> Result<Vec<EventRecord>>;
    /// After a restart: jobs left running go back to queued (their partial events
    /// dropped); returns every queued id, oldest first.
    fn recover(&self) -> Result<Vec<String>>;
    fn count_by_status(&self) -> Result<Vec<(Status, u64)>>;
}

pub struct SqliteStore {
    conn: Mutex<Connection>,
}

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
";

impl SqliteStore {
    pub fn open(path: &Path) -> Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| {
                Error::failed("store", format!("cannot create {}: {e}", dir.display()))
            })?;
        }
        let conn = Connection::open(path).map_err(db)?;
        conn.execute_batch(SCHEMA).map_err(db)?;
        Ok(SqliteStore {
            conn: Mutex::new(conn),
        })
    }

    fn conn(&self) -> std::sync::MutexGuard<'_, Connection> {
        self.conn.lock().unwrap_or_else(|p| p.into_inner())
    }
}

const COLUMNS: &str =
    "id, name, status, created_at, started_at, finished_at, spec, stage, fraction, result, error, attempts";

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
    })
}

impl JobStore for SqliteStore {
    fn insert(&self, j: &JobRecord) -> Result<()> {
        self.conn()
            .execute(
                "INSERT INTO jobs (id, name, status, created_at, spec) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![j.id, j.name, j.status.as_str(), j.created_at, j.spec],
            )
            .map_err(db)?;
        Ok(())
    }

    fn get(&self, id: &str) -> Result<Option<JobRecord>> {
        self.conn()
            .query_row(
                &format!("SELECT {COLUMNS} FROM jobs WHERE id = ?1"),
                [id],
                row_to_job,
            )
            .optional()
            .map_err(db)
    }

    fn list(
        &self,
        status: Option<Status>,
        limit: usize,
        after: Option<&str>,
    ) -> Result<Vec<JobRecord>> {
        let conn = self.conn();
        let cursor: Option<(i64, String)> = match after {
            Some(a) => conn
                .query_row("SELECT created_at, id FROM jobs WHERE id = ?1", [a], |r| {
                    Ok((r.get(0)?, r.get(1)?))
                })
                .optional()
                .map_err(db)?,
            None => None,
        };
        let mut sql = format!("SELECT {COLUMNS} FROM jobs WHERE 1 = 1");
        let mut args: Vec<rusqlite::types::Value> = Vec::new();
        if let Some(s) = status {
            sql.push_str(" AND status = ?");
            args.push(s.as_str().to_string().into());
        }
        if let Some((t, id)) = cursor {
            sql.push_str(" AND (created_at < ? OR (created_at = ? AND id < ?))");
            args.push(t.into());
            args.push(t.into());
            args.push(id.into());
        }
        sql.push_str(" ORDER BY created_at DESC, id DESC LIMIT ?");
        args.push((limit as i64).into());
        let mut stmt = conn.prepare(&sql).map_err(db)?;
        let rows = stmt
            .query_map(rusqlite::params_from_iter(args), row_to_job)
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        Ok(rows)
    }

    fn start(&self, id: &str, now: i64) -> Result<()> {
        self.conn()
            .execute(
                "UPDATE jobs SET status = 'running', started_at = ?2, attempts = attempts + 1, stage = NULL, fraction = 0 WHERE id = ?1",
                params![id, now],
            )
            .map_err(db)?;
        Ok(())
    }

    fn progress(&self, id: &str, stage: &str, fraction: f64) -> Result<()> {
        self.conn()
            .execute(
                "UPDATE jobs SET stage = ?2, fraction = ?3 WHERE id = ?1",
                params![id, stage, fraction],
            )
            .map_err(db)?;
        Ok(())
    }

    fn finish(
        &self,
        id: &str,
        status: Status,
        result: Option<&str>,
        error: Option<&str>,
        now: i64,
    ) -> Result<()> {
        self.conn()
            .execute(
                "UPDATE jobs SET status = ?2, result = ?3, error = ?4, finished_at = ?5 WHERE id = ?1",
                params![id, status.as_str(), result, error, now],
            )
            .map_err(db)?;
        Ok(())
    }

    fn requeue(&self, id: &str) -> Result<()> {
        self.conn()
            .execute(
                "UPDATE jobs SET status = 'queued', started_at = NULL, stage = NULL, fraction = 0 WHERE id = ?1",
                [id],
            )
            .map_err(db)?;
        Ok(())
    }

    fn append_event(&self, id: &str, kind: &str, data: &str) -> Result<u64> {
        let mut conn = self.conn();
        let tx = conn.transaction().map_err(db)?;
        let seq: i64 = tx
            .query_row(
                "UPDATE jobs SET next_seq = next_seq + 1 WHERE id = ?1 RETURNING next_seq - 1",
                [id],
                |r| r.get(0),
            )
            .map_err(db)?;
        tx.execute(
            "INSERT INTO events (job_id, seq, kind, data) VALUES (?1, ?2, ?3, ?4)",
            params![id, seq, kind, data],
        )
        .map_err(db)?;
        tx.commit().map_err(db)?;
        Ok(seq as u64)
    }

    fn events_after(&self, id: &str, after: u64) -> Result<Vec<EventRecord>> {
        let conn = self.conn();
        let mut stmt = conn
            .prepare_cached(
                "SELECT seq, kind, data FROM events WHERE job_id = ?1 AND seq > ?2 ORDER BY seq",
            )
            .map_err(db)?;
        let rows = stmt
            .query_map(params![id, after as i64], |r| {
                Ok(EventRecord {
                    seq: r.get::<_, i64>(0)? as u64,
                    kind: r.get(1)?,
                    data: r.get(2)?,
                })
            })
            .map_err(db)?
            .collect::<rusqlite::Result<Vec<_>>>()
            .map_err(db)?;
        Ok(rows)
    }

    fn recover(&self) -> Result<Vec<String>> {
        let mut conn = self.conn();
        let tx = conn.transaction().map_err(db)?;
        // the interrupted attempt's progress and partial scenes go; its status
        // events stay, so the log tells what happened
        tx.execute(
            "DELETE FROM events WHERE kind != 'status' AND job_id IN (SELECT id FROM jobs WHERE status = 'running')",
            [],
        )
        .map_err(db)?;
        tx.execute(
            "UPDATE jobs SET status = 'queued', started_at = NULL, stage = NULL, fraction = 0 WHERE status = 'running'",
            [],
        )
        .map_err(db)?;
        let ids = {
            let mut stmt = tx
                .prepare("SELECT id FROM jobs WHERE status = 'queued' ORDER BY created_at, id")
                .map_err(db)?;
            let ids = stmt
                .query_map([], |r| r.get::<_, String>(0))
                .map_err(db)?
                .collect::<rusqlite::Result<Vec<_>>>()
                .map_err(db)?;
            ids
        };
        tx.commit().map_err(db)?;
        Ok(ids)
    }

    fn count_by_status(&self) -> Result<Vec<(Status, u64)>> {
        let conn = self.conn();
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
mod tests {
    use super::*;

    fn job(id: &str, t: i64) -> JobRecord {
        JobRecord {
            id: id.into(),
            name: Some("x".into()),
            status: Status::Queued,
            created_at: t,
            started_at: None,
            finished_at: None,
            spec: "{}".into(),
            stage: None,
            fraction: 0.0,
            result: None,
            error: None,
            attempts: 0,
        }
    }

    #[test]
    fn lifecycle_pagination_events_and_recovery() {
        let dir = std::env::temp_dir().join(format!("msm-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let s = SqliteStore::open(&dir.join("msm.db")).unwrap();
        for (i, id) in ["a", "b", "c"].iter().enumerate() {
            s.insert(&job(id, i as i64)).unwrap();
        }
        let page = s.list(None, 2, None).unwrap();
        assert_eq!(
            page.iter().map(|j| j.id.as_str()).collect::<Vec<_>>(),
            ["c", "b"]
        );
        let page = s.list(None, 2, Some("b")).unwrap();
        assert_eq!(
            page.iter().map(|j| j.id.as_str()).collect::<Vec<_>>(),
            ["a"]
        );
        s.start("b", 10).unwrap();
        assert_eq!(s.append_event("b", "status", "{}").unwrap(), 1);
        assert_eq!(s.append_event("b", "progress", "{}").unwrap(), 2);
        assert_eq!(s.events_after("b", 1).unwrap().len(), 1);
        assert_eq!(s.list(Some(Status::Running), 10, None).unwrap()[0].id, "b");
        s.finish("c", Status::Succeeded, Some("{\"r\":1}"), None, 11)
            .unwrap();
        // restart: b (running) is queued again, its progress dropped, seq goes on
        drop(s);
        let s = SqliteStore::open(&dir.join("msm.db")).unwrap();
        assert_eq!(s.recover().unwrap(), vec!["a".to_string(), "b".to_string()]);
        assert_eq!(s.events_after("b", 0).unwrap().len(), 1);
        assert_eq!(s.append_event("b", "status", "{}").unwrap(), 3);
        let b = s.get("b").unwrap().unwrap();
        assert_eq!((b.status, b.attempts), (Status::Queued, 1));
        let counts = s.count_by_status().unwrap();
        assert!(counts.contains(&(Status::Succeeded, 1)) && counts.contains(&(Status::Queued, 2)));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
