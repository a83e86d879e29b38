//! The shared store's schema: versioned migrations, applied at start under
//! an advisory lock so that instances starting together apply each once.

use super::db;
use crate::error::{Error, Result};

/// The advisory lock migrations run under (any constant unique to msm).
pub(super) const MIGRATION_LOCK: i64 = 0x6d73_6d5f_6d69_6772;

/// The versioned schema: each entry runs once, in order, in one transaction.
pub(super) const MIGRATIONS: [&str; 4] = [
    "
CREATE TABLE jobs (
    id TEXT PRIMARY KEY,
    name TEXT,
    status TEXT NOT NULL,
    created_at BIGINT NOT NULL,
    started_at BIGINT,
    finished_at BIGINT,
    spec TEXT NOT NULL,
    stage TEXT,
    stage_fraction DOUBLE PRECISION NOT NULL DEFAULT 0,
    fraction DOUBLE PRECISION NOT NULL DEFAULT 0,
    result TEXT,
    error TEXT,
    attempts BIGINT NOT NULL DEFAULT 0,
    next_seq BIGINT NOT NULL DEFAULT 1,
    idempotency_key TEXT UNIQUE,
    owner TEXT,
    lease_until BIGINT,
    cancel_requested BOOLEAN NOT NULL DEFAULT FALSE
);
CREATE INDEX jobs_by_time ON jobs (created_at DESC, id DESC);
CREATE INDEX jobs_by_status ON jobs (status, created_at, id);
CREATE INDEX jobs_by_finish ON jobs (finished_at) WHERE finished_at IS NOT NULL;
CREATE INDEX jobs_by_owner ON jobs (owner) WHERE status = 'running';
CREATE TABLE events (
    job_id TEXT NOT NULL,
    seq BIGINT NOT NULL,
    kind TEXT NOT NULL,
    data TEXT NOT NULL,
    PRIMARY KEY (job_id, seq)
);
",
    "
CREATE TABLE sweeps (
    id TEXT PRIMARY KEY,
    name TEXT,
    created_at BIGINT NOT NULL,
    spec TEXT NOT NULL,
    idempotency_key TEXT UNIQUE
);
CREATE TABLE sweep_jobs (
    sweep_id TEXT NOT NULL,
    idx INTEGER NOT NULL,
    job_id TEXT NOT NULL,
    params TEXT NOT NULL,
    PRIMARY KEY (sweep_id, idx)
);
",
    // the plan admitted at submission and the limits it needs (JSON, NULL
    // for jobs stored before); the running instances and their limits
    "
ALTER TABLE jobs ADD COLUMN plan TEXT, ADD COLUMN needs TEXT;
CREATE TABLE instances (
    id TEXT PRIMARY KEY,
    limits TEXT NOT NULL,
    seen_at BIGINT NOT NULL
);
",
    // uploaded inputs (`POST /inputs`): their records; the content is a
    // file beside the shared artifacts, named by the id's digest
    "
CREATE TABLE inputs (
    id TEXT PRIMARY KEY,
    size BIGINT NOT NULL,
    summary TEXT NOT NULL,
    created_at BIGINT NOT NULL,
    used_at BIGINT NOT NULL
);
CREATE INDEX inputs_by_use ON inputs (used_at);
",
];

/// Apply the migrations this database has not seen, one transaction under an
/// advisory lock (instances starting together wait for each other).
pub(super) async fn migrate(c: &mut deadpool_postgres::Object) -> Result<()> {
    let tx = c.transaction().await.map_err(db)?;
    // instances starting together wait for the one migrating, however long
    tx.batch_execute("SET LOCAL client_min_messages = warning; SET LOCAL lock_timeout = 0")
        .await
        .map_err(db)?;
    tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])
        .await
        .map_err(db)?;
    tx.batch_execute(
        "CREATE TABLE IF NOT EXISTS msm_migrations (version INTEGER PRIMARY KEY, applied_at BIGINT NOT NULL)",
    )
    .await
    .map_err(db)?;
    let done: i32 = tx
        .query_one("SELECT COALESCE(MAX(version), 0) FROM msm_migrations", &[])
        .await
        .map_err(db)?
        .get(0);
    if done as usize > MIGRATIONS.len() {
        return Err(Error::failed(
            "store",
            format!(
                "the database's schema (version {done}) is newer than this msm's ({}): upgrade msm",
                MIGRATIONS.len()
            ),
        ));
    }
    for (i, m) in MIGRATIONS.iter().enumerate().skip(done as usize) {
        tx.batch_execute(m).await.map_err(db)?;
        tx.execute(
            "INSERT INTO msm_migrations (version, applied_at) VALUES ($1, $2)",
            &[&(i as i32 + 1), &crate::service::now_ms()],
        )
        .await
        .map_err(db)?;
        tracing::info!(version = i + 1, "store schema migrated");
    }
    tx.commit().await.map_err(db)
}
