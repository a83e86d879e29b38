//! The embedded store: SQLite in WAL mode with `synchronous = FULL`, so the
//! commit behind a 202 survives power loss.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

use rusqlite::types::Value;
use rusqlite::{params, Connection, OptionalExtension};

use super::sql::{self, query, row, transition, Arg, Placeholders, Row as _};
use super::*;
use crate::error::Error;

/// SQLite in WAL mode: one writer connection, and a few reader connections so
/// reads (SSE replay, lists) run beside writes. Every call is blocking: call it
/// from a blocking thread, never from the async runtime.
pub struct SqliteStore {
    writer: Mutex<Connection>,
    readers: Vec<Mutex<Connection>>,
    next_reader: AtomicUsize,
    /// The store's one instance, once it registered: its name and limits
    /// (kept in memory: it runs while this process does).
    instance: Mutex<Option<Instance>>,
}

const READERS: usize = 4;

/// A database error at stage `store`; a full disk (SQLITE_FULL) or a
/// database that cannot be written (SQLITE_READONLY, SQLITE_PERM) is the
/// disk's ([`crate::error::Storage`]).
fn db(e: rusqlite::Error) -> Error {
    use crate::error::Storage;
    use rusqlite::ErrorCode;
    let message = format!("database error: {e}");
    let storage = match e.sqlite_error_code() {
        Some(ErrorCode::DiskFull) => Storage::Full,
        Some(ErrorCode::ReadOnly | ErrorCode::PermissionDenied) => Storage::Unavailable,
        _ => return Error::failed("store", message),
    };
    Error::Storage {
        storage,
        stage: "store".into(),
        message,
    }
}

/// Per-connection settings (the journal mode is the file's).
const PRAGMAS: &str = "
PRAGMA journal_mode = WAL;
PRAGMA synchronous = FULL;
PRAGMA busy_timeout = 5000;
";

impl SqliteStore {
    pub fn open(path: &Path) -> Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| {
                Error::failed("store", format!("cannot create {}: {e}", dir.display()))
            })?;
        }
        let mut conn = Connection::open(path).map_err(db)?;
        conn.execute_batch(PRAGMAS).map_err(db)?;
        schema::migrate(&mut conn)?;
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
            instance: Mutex::new(None),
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

const Q: Placeholders = Placeholders::Question;

/// The queued jobs, oldest first, as [`queued_job`] reads them.
const QUEUED: &str =
    "SELECT id, spec, plan, needs FROM jobs WHERE status = 'queued' ORDER BY created_at, id";

fn queued_job(r: &rusqlite::Row) -> Result<QueuedJob> {
    Ok(QueuedJob {
        id: r.text(0)?,
        spec: r.text(1)?,
        plan: r.opt_text(2)?,
        needs: row::needs(r.opt_text(3)?.as_deref()),
    })
}

impl sql::Row for rusqlite::Row<'_> {
    fn opt_text(&self, i: usize) -> Result<Option<String>> {
        self.get(i).map_err(db)
    }
    fn opt_int(&self, i: usize) -> Result<Option<i64>> {
        self.get(i).map_err(db)
    }
    fn real(&self, i: usize) -> Result<f64> {
        self.get(i).map_err(db)
    }
}

/// At most `max` rows of a statement, each read by `f`.
fn take<T>(
    conn: &Connection,
    sql: &str,
    args: impl rusqlite::Params,
    max: usize,
    f: impl Fn(&rusqlite::Row) -> Result<T>,
) -> Result<Vec<T>> {
    let mut stmt = conn.prepare_cached(sql).map_err(db)?;
    let mut rows = stmt.query(args).map_err(db)?;
    let mut out = Vec::new();
    while out.len() < max {
        let Some(r) = rows.next().map_err(db)? else {
            break;
        };
        out.push(f(r)?);
    }
    Ok(out)
}

/// Every row of a statement.
fn all<T>(
    conn: &Connection,
    sql: &str,
    args: impl rusqlite::Params,
    f: impl Fn(&rusqlite::Row) -> Result<T>,
) -> Result<Vec<T>> {
    take(conn, sql, args, usize::MAX, f)
}

/// The first row of a statement.
fn first<T>(
    conn: &Connection,
    sql: &str,
    args: impl rusqlite::Params,
    f: impl Fn(&rusqlite::Row) -> Result<T>,
) -> Result<Option<T>> {
    Ok(take(conn, sql, args, 1, f)?.pop())
}

fn values(args: &[Arg]) -> Vec<Value> {
    args.iter()
        .map(|a| match a {
            Arg::Text(s) => Value::from(s.clone()),
            Arg::Int(i) => Value::from(*i),
        })
        .collect()
}

fn get_in(conn: &Connection, id: &str) -> Result<Option<JobRecord>> {
    first(conn, &query::get_job(), [id], |r| row::job(r))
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

/// Store a new job row, with `key` as its idempotency key.
fn insert_in(tx: &Connection, j: &JobRecord, key: Option<&str>) -> Result<()> {
    tx.execute(
        query::INSERT_JOB,
        params![
            j.id,
            j.name,
            j.status.as_str(),
            j.created_at,
            j.spec,
            key,
            j.plan,
            row::needs_text(j.needs.as_ref())
        ],
    )
    .map_err(db)?;
    Ok(())
}

fn delete_in(tx: &Connection, id: &str) -> Result<()> {
    tx.execute("DELETE FROM events WHERE job_id = ?1", [id])
        .map_err(db)?;
    tx.execute("DELETE FROM jobs WHERE id = ?1", [id])
        .map_err(db)?;
    Ok(())
}

/// `queued -> running` in `tx`, with the event; None if not queued.
fn claim_in(tx: &Connection, id: &str, now: i64) -> Result<Option<EventRecord>> {
    let attempt: Option<i64> = tx
        .query_row(
            &format!(
                "UPDATE jobs SET {} WHERE id = ? AND status = 'queued' RETURNING attempts",
                transition::CLAIM_SET
            ),
            params![now, id],
            |r| r.get(0),
        )
        .optional()
        .map_err(db)?;
    let Some(attempt) = attempt else {
        return Ok(None);
    };
    let data = transition::running(attempt);
    let seq = append_in(tx, id, EventKind::Status, &data)?;
    Ok(Some(transition::status_event(seq, data)))
}

impl JobStore for SqliteStore {
    fn insert(&self, j: &JobRecord) -> Result<Inserted> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        if let Some(key) = &j.idempotency_key {
            if let Some(e) = first(&tx, &query::job_by_key(), [key], |r| row::job(r))? {
                return Ok(Inserted::Existing(Box::new(e)));
            }
        }
        insert_in(&tx, j, j.idempotency_key.as_deref())?;
        let seq = append_in(&tx, &j.id, EventKind::Status, transition::QUEUED)?;
        tx.commit().map_err(db)?;
        Ok(Inserted::New(transition::status_event(
            seq,
            transition::QUEUED,
        )))
    }

    fn get(&self, id: &str) -> Result<Option<JobRecord>> {
        get_in(&self.reader(), id)
    }

    fn list(&self, f: &ListFilter) -> Result<JobPage> {
        let conn = self.reader();
        let count = query::count(Q, f);
        let total: i64 = conn
            .query_row(
                &count.sql,
                rusqlite::params_from_iter(values(&count.args)),
                |r| r.get(0),
            )
            .map_err(db)?;
        let cursor = match &f.after {
            Some(a) => first(&conn, query::CURSOR, [a], |r| Ok((r.int(0)?, r.text(1)?)))?,
            None => None,
        };
        let page = query::page(Q, f, cursor);
        let jobs = all(
            &conn,
            &page.sql,
            rusqlite::params_from_iter(values(&page.args)),
            |r| row::job(r),
        )?;
        Ok(JobPage {
            jobs,
            total: total as u64,
        })
    }

    fn claim(&self, id: &str, now: i64) -> Result<Option<EventRecord>> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let ev = claim_in(&tx, id, now)?;
        tx.commit().map_err(db)?;
        Ok(ev)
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
        // a job ends once
        if from.is_terminal() {
            return Ok(None);
        }
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let changed = tx
            .execute(
                &format!(
                    "UPDATE jobs SET {} WHERE id = ? AND status = ?",
                    transition::FINISH_SET
                ),
                params![to.as_str(), result, error, now, id, from.as_str()],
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
                &format!(
                    "UPDATE jobs SET {}, attempts = max(attempts - ?, 0) WHERE id = ? AND status = 'running'",
                    transition::REQUEUE_SET
                ),
                params![refund as i64, id],
            )
            .map_err(db)?;
        if changed == 0 {
            return Ok(None);
        }
        tx.execute(transition::DROP_PARTIAL, [id]).map_err(db)?;
        let seq = append_in(&tx, id, EventKind::Status, event)?;
        tx.commit().map_err(db)?;
        Ok(Some(transition::status_event(seq, event)))
    }

    fn append_event(&self, id: &str, kind: EventKind, data: &str) -> Result<u64> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let seq = append_in(&tx, id, kind, data)?;
        tx.commit().map_err(db)?;
        Ok(seq)
    }

    fn events_after(&self, id: &str, after: u64, limit: usize) -> Result<Vec<EventRecord>> {
        all(
            &self.reader(),
            &query::events_after(),
            params![id, after.min(i64::MAX as u64) as i64, limit as i64],
            |r| row::event(r),
        )
    }

    fn interrupted(&self) -> Result<Vec<Interrupted>> {
        all(
            &self.writer(),
            "SELECT id, attempts FROM jobs WHERE status = 'running' ORDER BY created_at, id",
            [],
            |r| {
                Ok(Interrupted {
                    id: r.text(0)?,
                    attempts: r.int(1)?,
                })
            },
        )
    }

    fn queued(&self) -> Result<Vec<QueuedJob>> {
        all(&self.writer(), QUEUED, [], queued_job)
    }

    fn delete(&self, id: &str) -> Result<Deleted> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let status = first(&tx, "SELECT status FROM jobs WHERE id = ?1", [id], |r| {
            r.text(0)
        })?;
        let Some(status) = status else {
            return Ok(Deleted::NotFound);
        };
        let status = row::status(&status);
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
        let terminal = transition::TERMINAL;
        let by_age = match finished_before {
            Some(t) => all(
                &tx,
                &format!("SELECT id FROM jobs WHERE status IN {terminal} AND finished_at < ?1 ORDER BY finished_at, id"),
                [t],
                |r| r.text(0),
            )?,
            None => Vec::new(),
        };
        let beyond = match keep_max {
            Some(keep) => all(
                &tx,
                &format!("SELECT id FROM jobs WHERE status IN {terminal} ORDER BY finished_at DESC, id DESC LIMIT -1 OFFSET ?1"),
                [keep as i64],
                |r| r.text(0),
            )?,
            None => Vec::new(),
        };
        let ids = transition::keep_max(by_age, beyond);
        for id in &ids {
            delete_in(&tx, id)?;
        }
        if !ids.is_empty() {
            for q in transition::PRUNE_SWEEPS {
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
            if let Some(first) = first(&tx, query::SWEEP_BY_KEY, [key], |r| r.text(0))? {
                drop(tx);
                drop(conn);
                return self
                    .get_sweep(&first)?
                    .map(SweepInserted::Existing)
                    .ok_or_else(|| Error::failed("store", "a sweep vanished while read"));
            }
        }
        tx.execute(
            query::INSERT_SWEEP,
            params![sw.id, sw.name, sw.created_at, sw.spec, sw.idempotency_key],
        )
        .map_err(db)?;
        let mut out = Vec::with_capacity(jobs.len());
        for (i, (j, (_, p))) in jobs.iter().zip(&sw.children).enumerate() {
            // a sweep's child has no key of its own: the sweep's answers for it
            insert_in(&tx, j, None)?;
            tx.execute(query::INSERT_SWEEP_JOB, params![sw.id, i as i64, j.id, p])
                .map_err(db)?;
            let seq = append_in(&tx, &j.id, EventKind::Status, transition::QUEUED)?;
            out.push(transition::status_event(seq, transition::QUEUED));
        }
        tx.commit().map_err(db)?;
        Ok(SweepInserted::New(out))
    }

    fn get_sweep(&self, id: &str) -> Result<Option<SweepRecord>> {
        let conn = self.reader();
        let head = first(&conn, query::GET_SWEEP, [id], |r| {
            Ok((r.opt_text(0)?, r.int(1)?, r.text(2)?, r.opt_text(3)?))
        })?;
        let Some((name, created_at, spec, idempotency_key)) = head else {
            return Ok(None);
        };
        let children = all(&conn, query::SWEEP_CHILDREN, [id], |r| {
            Ok((r.text(0)?, r.text(1)?))
        })?;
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
        let [children, head] = query::DELETE_SWEEP;
        tx.execute(children, [id]).map_err(db)?;
        let n = tx.execute(head, [id]).map_err(db)?;
        tx.commit().map_err(db)?;
        Ok(n > 0)
    }

    fn put_input(&self, i: &InputRecord) -> Result<InputPut> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let n = tx
            .execute(
                query::INSERT_INPUT,
                params![i.id, i.size as i64, i.summary, i.created_at, i.used_at],
            )
            .map_err(db)?;
        let put = if n > 0 {
            InputPut::New
        } else {
            tx.execute(query::TOUCH_INPUT, params![i.used_at, i.id])
                .map_err(db)?;
            let first = first(&tx, query::GET_INPUT, [&i.id], |r| row::input(r))?
                .ok_or_else(|| Error::failed("store", "an input vanished under the writer"))?;
            InputPut::Existing(first)
        };
        tx.commit().map_err(db)?;
        Ok(put)
    }

    fn get_input(&self, id: &str) -> Result<Option<InputRecord>> {
        first(&self.reader(), query::GET_INPUT, [id], |r| row::input(r))
    }

    fn delete_input(&self, id: &str) -> Result<InputDeleted> {
        // the one writer: no job is stored between the look and the delete
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let users = all(
            &tx,
            query::INPUT_USERS,
            params![query::input_pattern(id), INPUT_USERS_SHOWN as i64],
            |r| r.text(0),
        )?;
        if !users.is_empty() {
            return Ok(InputDeleted::InUse(users));
        }
        let n = tx.execute(query::DELETE_INPUT, [id]).map_err(db)?;
        tx.commit().map_err(db)?;
        Ok(if n > 0 {
            InputDeleted::Gone
        } else {
            InputDeleted::NotFound
        })
    }

    fn prune_inputs(&self, used_before: i64) -> Result<Vec<String>> {
        let mut conn = self.writer();
        let tx = conn.transaction().map_err(db)?;
        let ids = all(&tx, query::UNUSED_INPUTS, [used_before], |r| r.text(0))?;
        for id in &ids {
            tx.execute(query::DELETE_INPUT, [id]).map_err(db)?;
        }
        tx.commit().map_err(db)?;
        Ok(ids)
    }

    fn count_by_status(&self) -> Result<Vec<(Status, u64)>> {
        let rows = all(&self.reader(), query::COUNT_BY_STATUS, [], |r| {
            Ok((r.text(0)?, r.int(1)?))
        })?;
        Ok(transition::counts(&rows))
    }

    /// The oldest queued job that fits, claimed as by id (the store's one
    /// instance holds no leases).
    fn claim_next(&self, now: i64, limits: &Limits) -> Result<Option<Claimed>> {
        let mut conn = self.writer();
        // a write from the start: a read first could not become one while
        // another connection writes
        let tx = conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(db)?;
        // the needs are read here, not in SQL: the queue of one instance
        // is short, and `Limits::fits` is the one rule
        let next = all(&tx, QUEUED, [], queued_job)?
            .into_iter()
            .find(|q| q.needs.as_ref().is_none_or(|n| limits.fits(n).is_ok()));
        let Some(q) = next else {
            return Ok(None);
        };
        let event = claim_in(&tx, &q.id, now)?
            .ok_or_else(|| Error::failed("store", "a queued job vanished under the writer"))?;
        tx.commit().map_err(db)?;
        Ok(Some(Claimed {
            id: q.id,
            spec: q.spec,
            plan: q.plan,
            needs: q.needs,
            event,
        }))
    }

    fn register(&self, limits: &Limits) -> Result<()> {
        let mut me = self.instance.lock().unwrap_or_else(|p| p.into_inner());
        let id = me.as_ref().map_or_else(
            || format!("{}-{}", std::process::id(), uuid::Uuid::now_v7().simple()),
            |i| i.id.clone(),
        );
        *me = Some(Instance {
            id,
            limits: *limits,
            seen_at: crate::service::now_ms(),
        });
        Ok(())
    }

    fn retire(&self) -> Result<()> {
        *self.instance.lock().unwrap_or_else(|p| p.into_inner()) = None;
        Ok(())
    }

    fn instances(&self) -> Result<Vec<Instance>> {
        let me = self.instance.lock().unwrap_or_else(|p| p.into_inner());
        Ok(me.iter().cloned().collect())
    }
}

mod schema;
#[cfg(test)]
mod tests;
