//! The shared store: PostgreSQL, whose queue several `msm serve` instances
//! share (`--store postgres://USER@HOST:PORT/DB`).
//!
//! - Jobs are claimed with `FOR UPDATE SKIP LOCKED`: two instances never claim
//!   one job, and neither waits for the other's claim.
//! - A claim leases the job to this instance (`owner`, `lease_until`); its
//!   heartbeat renews the lease. A job whose lease runs out (its instance
//!   died) is taken back by any instance's reaper, its attempt kept charged.
//!   Every write a running job makes (progress, events, its end) is
//!   conditional on this instance still owning it, so an instance that lost
//!   its lease cannot write into the next attempt's log. A finished job keeps
//!   the name of the instance that ran it in `owner`.
//! - Events go in one table with per-job increasing ids and are announced
//!   with NOTIFY (`msm_events`, the job's id; `msm_queue` when a job is
//!   queued). One connection per instance LISTENs, and hands the
//!   notifications to the scheduler and the event streams ([`Wake`]).
//! - The schema is versioned (`msm_migrations`); migrations run at start
//!   under an advisory lock, so instances that start together apply each
//!   one once.
//!
//! The client is tokio-postgres with a deadpool pool, on a small runtime of
//! the store's own: the trait is blocking (callers are on blocking threads,
//! as for SQLite), and each call hands its query to that runtime and waits.

use std::future::Future;
use std::str::FromStr;
use std::time::Duration;

use deadpool_postgres::{Manager, ManagerConfig, Pool, RecyclingMethod};
use tokio::sync::broadcast;
use tokio_postgres::NoTls;

use super::sql::{query, row, transition, Row as _};
use super::*;
use crate::error::Error;
use crate::service::store::unavailable;

mod listen;
mod schema;
mod sql;

use listen::listen;
use schema::migrate;
use sql::*;

/// Connections in each instance's pool (besides its one listener).
const POOL: usize = 16;
/// The longest one store call may take (a query on a dead connection must not
/// hold its thread, least of all the heartbeat's).
const CALL: Duration = Duration::from_secs(20);
/// The longest a call waits for a connection of the pool (all of them busy,
/// or the database refusing new ones): then it fails as an outage.
const POOL_WAIT: Duration = Duration::from_secs(5);
/// The server ends a statement waiting this long for a lock, and one
/// running this long, so that a connection is never held past [`CALL`] by a
/// statement still waiting on the server (a call dropped at its timeout
/// would leave it there).
const LOCK_TIMEOUT_MS: u64 = 5_000;
const STATEMENT_TIMEOUT_MS: u64 = 15_000;
/// The database's clock in Unix ms: leases are set and judged by it, so the
/// instances' clocks need not agree.
const NOW_MS: &str = "(EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::bigint";
/// Notifications buffered for slow readers (who then poll the store).
const WAKES: usize = 4096;
/// A database error with its causes (tokio-postgres says only `db error`
/// at the top, the server's message below), classified: an outage (the
/// server cannot be reached, is shutting down or restarting, has no room, a
/// statement or lock wait ran out, the pool had no connection in time) is
/// [`unavailable`]; any other error is a fault.
fn db<E: std::error::Error + 'static>(e: E) -> Error {
    let mut m = e.to_string();
    let mut outage = false;
    let mut cur: Option<&(dyn std::error::Error + 'static)> = Some(&e);
    let mut first = true;
    while let Some(s) = cur {
        if !first {
            m.push_str(&format!(": {s}"));
        }
        first = false;
        if let Some(d) = s.downcast_ref::<tokio_postgres::error::DbError>() {
            outage = transient(d.code().code());
            // the server's answer decides, whatever its causes
            cur = None;
            continue;
        }
        if let Some(p) = s.downcast_ref::<deadpool_postgres::PoolError>() {
            outage |= matches!(
                p,
                deadpool_postgres::PoolError::Timeout(_) | deadpool_postgres::PoolError::Closed
            );
        }
        if let Some(t) = s.downcast_ref::<tokio_postgres::Error>() {
            outage |= t.is_closed();
        }
        outage |= s.is::<std::io::Error>();
        cur = s.source();
    }
    if outage {
        unavailable(format!("the database cannot be reached: {m}"))
    } else {
        Error::failed("store", format!("database error: {m}"))
    }
}

/// SQLSTATEs of a server that cannot serve now: connection exceptions
/// (08), insufficient resources (53: too many connections, disk full),
/// operator intervention (57: shutdown, crash recovery, a statement
/// canceled by `statement_timeout`), a lock not granted in `lock_timeout`
/// (55P03), and a serialization failure or deadlock (40001, 40P01).
fn transient(code: &str) -> bool {
    code.starts_with("08")
        || code.starts_with("53")
        || code.starts_with("57")
        || matches!(code, "55P03" | "40001" | "40P01")
}

pub struct PgStore {
    /// The store's runtime (None once dropped: see `Drop`).
    rt: Option<tokio::runtime::Runtime>,
    pool: Pool,
    /// This instance's name in `owner`: unique per process.
    instance: String,
    lease_ms: i64,
    wake: broadcast::Sender<Wake>,
}

impl Drop for PgStore {
    fn drop(&mut self) {
        // a runtime may not be dropped where blocking is not allowed (the
        // server's own runtime drops the store)
        if let Some(rt) = self.rt.take() {
            rt.shutdown_background();
        }
    }
}

impl PgStore {
    /// Connect (`postgres://USER[:PASSWORD]@HOST[:PORT]/DB`), run the
    /// migrations not yet applied, and start listening. Jobs this instance
    /// claims are leased for `lease` at a time.
    pub fn open(url: &str, lease: Duration) -> Result<Self> {
        let mut cfg = tokio_postgres::Config::from_str(url)
            .map_err(|e| Error::failed("store", format!("bad --store address: {e}")))?;
        // bounded waits on the server too, after any options of the address
        let options = format!(
            "{} -c lock_timeout={LOCK_TIMEOUT_MS} -c statement_timeout={STATEMENT_TIMEOUT_MS}",
            cfg.get_options().unwrap_or("")
        );
        cfg.options(options.trim_start());
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("msm-postgres")
            .enable_all()
            .build()
            .map_err(|e| Error::failed("store", format!("cannot start the store: {e}")))?;
        let manager = Manager::from_config(
            cfg.clone(),
            NoTls,
            ManagerConfig {
                recycling_method: RecyclingMethod::Fast,
            },
        );
        let pool = {
            let _g = rt.enter();
            Pool::builder(manager)
                .max_size(POOL)
                .runtime(deadpool_postgres::Runtime::Tokio1)
                .wait_timeout(Some(POOL_WAIT))
                .create_timeout(Some(Duration::from_secs(10)))
                .build()
                .map_err(db)?
        };
        let (wake, _) = broadcast::channel(WAKES);
        let store = PgStore {
            rt: Some(rt),
            pool,
            instance: format!("{}-{}", std::process::id(), uuid::Uuid::now_v7().simple()),
            lease_ms: lease.as_millis().max(1) as i64,
            wake,
        };
        store.run(|pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            migrate(&mut c).await
        })?;
        store.rt().spawn(listen(cfg, store.wake.clone()));
        Ok(store)
    }

    /// This instance's name in the jobs it owns.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    fn rt(&self) -> &tokio::runtime::Runtime {
        self.rt
            .as_ref()
            .expect("the store's runtime lives as long as it")
    }

    /// Run `f(pool, instance)` on the store's runtime and wait for it: usable
    /// from any thread, blocking it as an SQLite call would.
    fn run<T, F, Fut>(&self, f: F) -> Result<T>
    where
        T: Send + 'static,
        F: FnOnce(Pool, String) -> Fut,
        Fut: Future<Output = Result<T>> + Send + 'static,
    {
        self.run_within(CALL, f)
    }

    /// [`PgStore::run`] bounded by `limit`: past it the call fails as an
    /// outage.
    fn run_within<T, F, Fut>(&self, limit: Duration, f: F) -> Result<T>
    where
        T: Send + 'static,
        F: FnOnce(Pool, String) -> Fut,
        Fut: Future<Output = Result<T>> + Send + 'static,
    {
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let fut = f(self.pool.clone(), self.instance.clone());
        self.rt().spawn(async move {
            let r = match tokio::time::timeout(limit, fut).await {
                Ok(r) => r,
                Err(_) => Err(unavailable(format!(
                    "the database did not answer within {:.1} s",
                    limit.as_secs_f64()
                ))),
            };
            let _ = tx.send(r);
        });
        rx.recv()
            .map_err(|_| Error::failed("store", "the store's runtime stopped"))?
    }
}

impl JobStore for PgStore {
    fn insert(&self, j: &JobRecord) -> Result<Inserted> {
        let j = j.clone();
        self.run(|pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let stmt = format!(
                "{} ON CONFLICT (idempotency_key) DO NOTHING",
                D.mark(query::INSERT_JOB, 1)
            );
            let inserted = insert_job_in(&tx, &stmt, &j, &j.idempotency_key).await?;
            if inserted == 0 {
                let row = tx
                    .query_one(&D.mark(&query::job_by_key(), 1), &[&j.idempotency_key])
                    .await
                    .map_err(db)?;
                return Ok(Inserted::Existing(Box::new(row::job(&row)?)));
            }
            let seq = append_in(&tx, &j.id, EventKind::Status, transition::QUEUED).await?;
            notify_queue(&tx).await?;
            tx.commit().await.map_err(db)?;
            Ok(Inserted::New(transition::status_event(
                seq,
                transition::QUEUED,
            )))
        })
    }

    fn get(&self, id: &str) -> Result<Option<JobRecord>> {
        let id = id.to_string();
        self.run(|pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let row = c
                .query_opt(&D.mark(&query::get_job(), 1), &[&id])
                .await
                .map_err(db)?;
            row.as_ref().map(row::job).transpose()
        })
    }

    fn list(&self, f: &ListFilter) -> Result<JobPage> {
        let f = f.clone();
        self.run(|pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let count = query::count(D, &f);
            let total: i64 = c
                .query_one(&count.sql, &refs(&pg_args(&count.args)))
                .await
                .map_err(db)?
                .get(0);
            let cursor = match &f.after {
                Some(a) => c
                    .query_opt(&D.mark(query::CURSOR, 1), &[a])
                    .await
                    .map_err(db)?
                    .map(|r| (r.get::<_, i64>(0), r.get::<_, String>(1))),
                None => None,
            };
            let page = query::page(D, &f, cursor);
            let rows = c
                .query(&page.sql, &refs(&pg_args(&page.args)))
                .await
                .map_err(db)?;
            Ok(JobPage {
                jobs: decode(&rows, row::job)?,
                total: total as u64,
            })
        })
    }

    /// A job queued on this store is claimed by [`JobStore::claim_next`]; a
    /// claim by id takes it only if it is still queued.
    fn claim(&self, id: &str, now: i64) -> Result<Option<EventRecord>> {
        let (id, lease) = (id.to_string(), self.lease_ms);
        self.run(move |pool, me| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let row = tx
                .query_opt(
                    &format!("UPDATE jobs SET {}, owner = $2, lease_until = {NOW_MS} + $3::bigint, cancel_requested = FALSE WHERE id = $4 AND status = 'queued' RETURNING attempts", D.mark(transition::CLAIM_SET, 1)),
                    &[&now, &me, &lease, &id],
                )
                .await
                .map_err(db)?;
            let Some(row) = row else { return Ok(None) };
            let data = transition::running(row.get(0));
            let seq = append_in(&tx, &id, EventKind::Status, &data).await?;
            tx.commit().await.map_err(db)?;
            Ok(Some(transition::status_event(seq, data)))
        })
    }

    fn progress(&self, id: &str, stage: &str, stage_fraction: f64, fraction: f64) -> Result<()> {
        let (id, stage) = (id.to_string(), stage.to_string());
        self.run(move |pool, me| async move {
            let c = pool.get().await.map_err(db)?;
            c.execute(
                "UPDATE jobs SET stage = $2, stage_fraction = $3, fraction = $4 WHERE id = $1 AND owner = $5 AND status = 'running'",
                &[&id, &stage, &stage_fraction, &fraction, &me],
            )
            .await
            .map_err(db)?;
            Ok(())
        })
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
        let (id, result, error) = (
            id.to_string(),
            result.map(str::to_string),
            error.map(str::to_string),
        );
        let events = events.to_vec();
        self.run(move |pool, me| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            // a running job is ended only by the instance that owns it
            let changed = tx
                .execute(
                    &format!("UPDATE jobs SET {}, lease_until = NULL WHERE id = $5 AND status = $6 AND (status <> 'running' OR owner = $7)", D.mark(transition::FINISH_SET, 1)),
                    &[&to.as_str(), &result, &error, &now, &id, &from.as_str(), &me],
                )
                .await
                .map_err(db)?;
            if changed == 0 {
                return Ok(None);
            }
            let out = append_all(&tx, &id, &events).await?;
            tx.commit().await.map_err(db)?;
            Ok(Some(out))
        })
    }

    fn requeue(&self, id: &str, event: &str, refund: bool) -> Result<Option<EventRecord>> {
        let (id, event) = (id.to_string(), event.to_string());
        self.run(move |pool, me| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let row = tx
                .query_opt(
                    "SELECT cancel_requested FROM jobs WHERE id = $1 AND status = 'running' AND owner = $2 FOR UPDATE",
                    &[&id, &me],
                )
                .await
                .map_err(db)?;
            let Some(row) = row else { return Ok(None) };
            if row.get::<_, bool>(0) {
                // a cancel asked on another instance, not yet seen here
                tx.execute(
                    "UPDATE jobs SET status = 'canceled', finished_at = $2, lease_until = NULL WHERE id = $1",
                    &[&id, &crate::service::now_ms()],
                )
                .await
                .map_err(db)?;
                let data = transition::ended(Status::Canceled);
                let seq = append_in(&tx, &id, EventKind::Status, &data).await?;
                tx.commit().await.map_err(db)?;
                return Ok(Some(transition::status_event(seq, data)));
            }
            tx.execute(
                &format!("UPDATE jobs SET {}, attempts = GREATEST(attempts - $2, 0), owner = NULL, lease_until = NULL WHERE id = $1", transition::REQUEUE_SET),
                &[&id, &(refund as i64)],
            )
            .await
            .map_err(db)?;
            tx.execute(&D.mark(transition::DROP_PARTIAL, 1), &[&id])
                .await
                .map_err(db)?;
            let seq = append_in(&tx, &id, EventKind::Status, &event).await?;
            notify_queue(&tx).await?;
            tx.commit().await.map_err(db)?;
            Ok(Some(transition::status_event(seq, event)))
        })
    }

    /// Only the instance running the job appends to its log.
    fn append_event(&self, id: &str, kind: EventKind, data: &str) -> Result<u64> {
        let (id, data) = (id.to_string(), data.to_string());
        self.run(move |pool, me| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let owned = tx
                .query_opt(
                    "SELECT 1 FROM jobs WHERE id = $1 AND status = 'running' AND owner = $2 FOR UPDATE",
                    &[&id, &me],
                )
                .await
                .map_err(db)?;
            if owned.is_none() {
                return Err(Error::failed(
                    crate::service::worker::LEASE_LOST,
                    "the job is no longer leased to this instance",
                ));
            }
            let seq = append_in(&tx, &id, kind, &data).await?;
            tx.commit().await.map_err(db)?;
            Ok(seq)
        })
    }

    fn events_after(&self, id: &str, after: u64, limit: usize) -> Result<Vec<EventRecord>> {
        let id = id.to_string();
        self.run(move |pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let rows = c
                .query(
                    &D.mark(&query::events_after(), 1),
                    &[&id, &(after.min(i64::MAX as u64) as i64), &(limit as i64)],
                )
                .await
                .map_err(db)?;
            decode(&rows, row::event)
        })
    }

    /// On a shared store a running job may be another instance's: the ones
    /// left by a stopped instance are found by their expired lease instead.
    fn interrupted(&self) -> Result<Vec<Interrupted>> {
        Ok(Vec::new())
    }

    /// Queued jobs are claimed from the store, not queued in memory.
    fn queued(&self) -> Result<Vec<QueuedJob>> {
        Ok(Vec::new())
    }

    fn delete(&self, id: &str) -> Result<Deleted> {
        let id = id.to_string();
        self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let row = tx
                .query_opt("SELECT status FROM jobs WHERE id = $1 FOR UPDATE", &[&id])
                .await
                .map_err(db)?;
            let Some(row) = row else {
                return Ok(Deleted::NotFound);
            };
            let status = row::status(row.get(0));
            if !status.is_terminal() {
                return Ok(Deleted::NotFinished(status));
            }
            tx.execute("DELETE FROM events WHERE job_id = $1", &[&id])
                .await
                .map_err(db)?;
            tx.execute("DELETE FROM jobs WHERE id = $1", &[&id])
                .await
                .map_err(db)?;
            tx.commit().await.map_err(db)?;
            Ok(Deleted::Gone)
        })
    }

    fn prune(&self, finished_before: Option<i64>, keep_max: Option<usize>) -> Result<Vec<String>> {
        self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let terminal = transition::TERMINAL;
            let mut by_age: Vec<String> = Vec::new();
            if let Some(t) = finished_before {
                let rows = tx
                    .query(
                        &format!("SELECT id FROM jobs WHERE status IN {terminal} AND finished_at < $1 ORDER BY finished_at, id FOR UPDATE SKIP LOCKED"),
                        &[&t],
                    )
                    .await
                    .map_err(db)?;
                by_age.extend(rows.iter().map(|r| r.get::<_, String>(0)));
            }
            let mut beyond: Vec<String> = Vec::new();
            if let Some(keep) = keep_max {
                let rows = tx
                    .query(
                        &format!("SELECT id FROM jobs WHERE status IN {terminal} ORDER BY finished_at DESC, id DESC OFFSET $1 FOR UPDATE SKIP LOCKED"),
                        &[&(keep as i64)],
                    )
                    .await
                    .map_err(db)?;
                beyond.extend(rows.iter().map(|r| r.get::<_, String>(0)));
            }
            let ids = transition::keep_max(by_age, beyond);
            tx.execute("DELETE FROM events WHERE job_id = ANY($1)", &[&ids])
                .await
                .map_err(db)?;
            tx.execute("DELETE FROM jobs WHERE id = ANY($1)", &[&ids])
                .await
                .map_err(db)?;
            if !ids.is_empty() {
                for q in transition::PRUNE_SWEEPS {
                    tx.execute(q, &[]).await.map_err(db)?;
                }
            }
            tx.commit().await.map_err(db)?;
            Ok(ids)
        })
    }

    fn count_by_status(&self) -> Result<Vec<(Status, u64)>> {
        let rows = self.run(|pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let rows = c.query(query::COUNT_BY_STATUS, &[]).await.map_err(db)?;
            decode(&rows, |r| Ok((r.text(0)?, r.int(1)?)))
        })?;
        Ok(transition::counts(&rows))
    }

    fn insert_sweep(&self, sw: &SweepRecord, jobs: &[JobRecord]) -> Result<SweepInserted> {
        let (sw, jobs) = (sw.clone(), jobs.to_vec());
        // Ok(Err(id)): the key was taken by sweep `id`
        let done = self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            // a concurrent insert of the same key waits for this one's end
            let inserted = tx
                .execute(
                    &format!(
                        "{} ON CONFLICT (idempotency_key) DO NOTHING",
                        D.mark(query::INSERT_SWEEP, 1)
                    ),
                    &[
                        &sw.id,
                        &sw.name,
                        &sw.created_at,
                        &sw.spec,
                        &sw.idempotency_key,
                    ],
                )
                .await
                .map_err(db)?;
            if inserted == 0 {
                let row = tx
                    .query_one(&D.mark(query::SWEEP_BY_KEY, 1), &[&sw.idempotency_key])
                    .await
                    .map_err(db)?;
                return Ok(Err(row.get::<_, String>(0)));
            }
            let mut out = Vec::with_capacity(jobs.len());
            let (insert_job, insert_child) = (
                D.mark(query::INSERT_JOB, 1),
                D.mark(query::INSERT_SWEEP_JOB, 1),
            );
            for (i, (j, (_, p))) in jobs.iter().zip(&sw.children).enumerate() {
                // a sweep's child has no key of its own
                insert_job_in(&tx, &insert_job, j, &None).await?;
                tx.execute(&insert_child, &[&sw.id, &(i as i32), &j.id, p])
                    .await
                    .map_err(db)?;
                let seq = append_in(&tx, &j.id, EventKind::Status, transition::QUEUED).await?;
                out.push(transition::status_event(seq, transition::QUEUED));
            }
            notify_queue(&tx).await?;
            tx.commit().await.map_err(db)?;
            Ok(Ok(out))
        })?;
        match done {
            Ok(events) => Ok(SweepInserted::New(events)),
            Err(first) => self
                .get_sweep(&first)?
                .map(SweepInserted::Existing)
                .ok_or_else(|| Error::failed("store", "a sweep vanished while read")),
        }
    }

    fn get_sweep(&self, id: &str) -> Result<Option<SweepRecord>> {
        let id = id.to_string();
        self.run(move |pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let Some(head) = c
                .query_opt(&D.mark(query::GET_SWEEP, 1), &[&id])
                .await
                .map_err(db)?
            else {
                return Ok(None);
            };
            let rows = c
                .query(&D.mark(query::SWEEP_CHILDREN, 1), &[&id])
                .await
                .map_err(db)?;
            Ok(Some(SweepRecord {
                id,
                name: head.opt_text(0)?,
                created_at: head.int(1)?,
                spec: head.text(2)?,
                children: decode(&rows, |r| Ok((r.text(0)?, r.text(1)?)))?,
                idempotency_key: head.opt_text(3)?,
            }))
        })
    }

    fn delete_sweep(&self, id: &str) -> Result<bool> {
        let id = id.to_string();
        self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let [children, head] = query::DELETE_SWEEP;
            tx.execute(&D.mark(children, 1), &[&id]).await.map_err(db)?;
            let n = tx.execute(&D.mark(head, 1), &[&id]).await.map_err(db)?;
            tx.commit().await.map_err(db)?;
            Ok(n > 0)
        })
    }

    fn put_input(&self, i: &InputRecord) -> Result<InputPut> {
        let i = i.clone();
        self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let n = tx
                .execute(
                    &D.mark(query::INSERT_INPUT, 1),
                    &[
                        &i.id,
                        &(i.size as i64),
                        &i.summary,
                        &i.created_at,
                        &i.used_at,
                    ],
                )
                .await
                .map_err(db)?;
            if n > 0 {
                tx.commit().await.map_err(db)?;
                return Ok(InputPut::New);
            }
            tx.execute(&D.mark(query::TOUCH_INPUT, 1), &[&i.used_at, &i.id])
                .await
                .map_err(db)?;
            let first = tx
                .query_one(&D.mark(query::GET_INPUT, 1), &[&i.id])
                .await
                .map_err(db)?;
            let first = row::input(&first)?;
            tx.commit().await.map_err(db)?;
            Ok(InputPut::Existing(first))
        })
    }

    fn get_input(&self, id: &str) -> Result<Option<InputRecord>> {
        let id = id.to_string();
        self.run(move |pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            c.query_opt(&D.mark(query::GET_INPUT, 1), &[&id])
                .await
                .map_err(db)?
                .map(|r| row::input(&r))
                .transpose()
        })
    }

    /// The input's row is locked first, so an upload of the same content
    /// (which renews it) waits for the delete or the refusal. A job
    /// admitted on another instance between the look and the delete is
    /// not seen: it fails when it runs, saying that its input is gone.
    fn delete_input(&self, id: &str) -> Result<InputDeleted> {
        let id = id.to_string();
        self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let held = tx
                .query_opt("SELECT id FROM inputs WHERE id = $1 FOR UPDATE", &[&id])
                .await
                .map_err(db)?;
            if held.is_none() {
                return Ok(InputDeleted::NotFound);
            }
            let users = tx
                .query(
                    &D.mark(query::INPUT_USERS, 1),
                    &[&query::input_pattern(&id), &(INPUT_USERS_SHOWN as i64)],
                )
                .await
                .map_err(db)?;
            if !users.is_empty() {
                return Ok(InputDeleted::InUse(decode(&users, |r| r.text(0))?));
            }
            tx.execute(&D.mark(query::DELETE_INPUT, 1), &[&id])
                .await
                .map_err(db)?;
            tx.commit().await.map_err(db)?;
            Ok(InputDeleted::Gone)
        })
    }

    fn prune_inputs(&self, used_before: i64) -> Result<Vec<String>> {
        self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let rows = tx
                .query(
                    &format!("{} FOR UPDATE SKIP LOCKED", D.mark(query::UNUSED_INPUTS, 1)),
                    &[&used_before],
                )
                .await
                .map_err(db)?;
            let ids = decode(&rows, |r| r.text(0))?;
            tx.execute("DELETE FROM inputs WHERE id = ANY($1)", &[&ids])
                .await
                .map_err(db)?;
            tx.commit().await.map_err(db)?;
            Ok(ids)
        })
    }

    fn count_queued(&self) -> Result<u64> {
        self.run(|pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let n: i64 = c
                .query_one("SELECT COUNT(*) FROM jobs WHERE status = 'queued'", &[])
                .await
                .map_err(db)?
                .get(0);
            Ok(n as u64)
        })
    }

    fn dispatch(&self) -> Dispatch {
        Dispatch::Claim
    }

    /// The needs are compared in SQL, each named need with the limit of its
    /// name (a need without a limit of its name, or null, holds nothing
    /// back, as `Limits::fits` reads them).
    fn claim_next(&self, now: i64, limits: &Limits) -> Result<Option<Claimed>> {
        let (lease, limits) = (self.lease_ms, row::limits_text(limits));
        self.run(move |pool, me| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let row = tx
                .query_opt(
                    &format!("UPDATE jobs SET {}, owner = $2, lease_until = {NOW_MS} + $3::bigint, cancel_requested = FALSE
                     WHERE id = (SELECT id FROM jobs WHERE status = 'queued' AND (needs IS NULL OR NOT EXISTS (
                         SELECT 1 FROM jsonb_each_text(needs::jsonb) n
                         WHERE n.value::float8 > COALESCE(($4::text::jsonb ->> n.key)::float8, 'Infinity')))
                       ORDER BY created_at, id LIMIT 1 FOR UPDATE SKIP LOCKED)
                     RETURNING id, spec, attempts, plan, needs", D.mark(transition::CLAIM_SET, 1)),
                    &[&now, &me, &lease, &limits],
                )
                .await
                .map_err(db)?;
            let Some(row) = row else { return Ok(None) };
            let (id, spec, attempt): (String, String, i64) = (row.get(0), row.get(1), row.get(2));
            let (plan, needs) = (row.opt_text(3)?, row::needs(row.opt_text(4)?.as_deref()));
            let data = transition::running(attempt);
            let seq = append_in(&tx, &id, EventKind::Status, &data).await?;
            tx.commit().await.map_err(db)?;
            Ok(Some(Claimed {
                id,
                spec,
                plan,
                needs,
                event: transition::status_event(seq, data),
            }))
        })
    }

    fn heartbeat(&self, held: &[String]) -> Result<Vec<Lease>> {
        let (lease, held) = (self.lease_ms, held.to_vec());
        self.run(move |pool, me| async move {
            let c = pool.get().await.map_err(db)?;
            let rows = c
                .query(
                    &format!("UPDATE jobs SET lease_until = {NOW_MS} + $2::bigint WHERE owner = $1 AND status = 'running' AND id = ANY($3) RETURNING id, cancel_requested"),
                    &[&me, &lease, &held],
                )
                .await
                .map_err(db)?;
            Ok(rows
                .iter()
                .map(|r| Lease {
                    id: r.get(0),
                    cancel: r.get(1),
                })
                .collect())
        })
    }

    fn expired(&self, held: &[String]) -> Result<Vec<Interrupted>> {
        let held = held.to_vec();
        self.run(move |pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let rows = c
                .query(
                    &format!("SELECT id, attempts FROM jobs WHERE status = 'running' AND lease_until < {NOW_MS} AND NOT (id = ANY($1)) ORDER BY created_at, id"),
                    &[&held],
                )
                .await
                .map_err(db)?;
            Ok(rows
                .iter()
                .map(|r| Interrupted {
                    id: r.get(0),
                    attempts: r.get(1),
                })
                .collect())
        })
    }

    fn reap(&self, id: &str, now: i64, how: &Reaping) -> Result<Option<Vec<EventRecord>>> {
        let (id, queued, fail) = (
            id.to_string(),
            how.queued.to_string(),
            how.fail.map(str::to_string),
        );
        self.run(move |pool, _| async move {
            let mut c = pool.get().await.map_err(db)?;
            let tx = c.transaction().await.map_err(db)?;
            let row = tx
                .query_opt(
                    &format!("UPDATE jobs SET {}, owner = NULL, lease_until = NULL WHERE id = $1 AND status = 'running' AND lease_until < {NOW_MS} RETURNING cancel_requested", transition::REQUEUE_SET),
                    &[&id],
                )
                .await
                .map_err(db)?;
            let Some(row) = row else { return Ok(None) };
            let cancel: bool = row.get(0);
            tx.execute(&D.mark(transition::DROP_PARTIAL, 1), &[&id])
                .await
                .map_err(db)?;
            let mut events = vec![(EventKind::Status, queued)];
            match &fail {
                // a cancel asked while its instance was dying is honoured
                _ if cancel => {
                    tx.execute(
                        "UPDATE jobs SET status = 'canceled', finished_at = $2 WHERE id = $1",
                        &[&id, &now],
                    )
                    .await
                    .map_err(db)?;
                    events.push((EventKind::Status, transition::ended(Status::Canceled)));
                }
                Some(body) => {
                    tx.execute(
                        "UPDATE jobs SET status = 'failed', error = $2, finished_at = $3 WHERE id = $1",
                        &[&id, body, &now],
                    )
                    .await
                    .map_err(db)?;
                    events.push((EventKind::Error, body.clone()));
                    events.push((EventKind::Status, transition::ended(Status::Failed)));
                }
                None => notify_queue(&tx).await?,
            }
            let out = append_all(&tx, &id, &events).await?;
            tx.commit().await.map_err(db)?;
            Ok(Some(out))
        })
    }

    fn request_cancel(&self, id: &str) -> Result<bool> {
        let id = id.to_string();
        self.run(move |pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let n = c
                .execute(
                    "UPDATE jobs SET cancel_requested = TRUE WHERE id = $1 AND status = 'running'",
                    &[&id],
                )
                .await
                .map_err(db)?;
            Ok(n > 0)
        })
    }

    /// Also forgets instances unseen for an hour (long stopped).
    fn register(&self, limits: &Limits) -> Result<()> {
        let limits = row::limits_text(limits);
        self.run(move |pool, me| async move {
            let c = pool.get().await.map_err(db)?;
            c.execute(
                &format!("INSERT INTO instances (id, limits, seen_at) VALUES ($1, $2, {NOW_MS}) ON CONFLICT (id) DO UPDATE SET limits = EXCLUDED.limits, seen_at = EXCLUDED.seen_at"),
                &[&me, &limits],
            )
            .await
            .map_err(db)?;
            c.execute(
                &format!("DELETE FROM instances WHERE seen_at < {NOW_MS} - 3600000"),
                &[],
            )
            .await
            .map_err(db)?;
            Ok(())
        })
    }

    fn retire(&self) -> Result<()> {
        self.run(move |pool, me| async move {
            let c = pool.get().await.map_err(db)?;
            c.execute("DELETE FROM instances WHERE id = $1", &[&me])
                .await
                .map_err(db)?;
            Ok(())
        })
    }

    /// Seen within this instance's lease (by the database's clock).
    fn instances(&self) -> Result<Vec<Instance>> {
        let lease = self.lease_ms;
        self.run(move |pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            let rows = c
                .query(
                    &format!("SELECT id, limits, seen_at FROM instances WHERE seen_at >= {NOW_MS} - $1::bigint ORDER BY id"),
                    &[&lease],
                )
                .await
                .map_err(db)?;
            decode(&rows, |r| {
                Ok(Instance {
                    id: r.text(0)?,
                    limits: row::limits(&r.text(1)?)?,
                    seen_at: r.int(2)?,
                })
            })
        })
    }

    /// `SELECT 1` on a connection of the pool: an exhausted pool does not
    /// answer either.
    fn ping(&self, timeout: Duration) -> Result<()> {
        self.run_within(timeout, |pool, _| async move {
            let c = pool.get().await.map_err(db)?;
            c.simple_query("SELECT 1").await.map_err(db)?;
            Ok(())
        })
    }

    fn wakes(&self) -> Option<broadcast::Receiver<Wake>> {
        Some(self.wake.subscribe())
    }
}
