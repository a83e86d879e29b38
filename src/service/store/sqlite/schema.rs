//! The embedded store's schema: versioned migrations, the version applied
//! last kept in `PRAGMA user_version`, each applied once, in order, in one
//! immediate transaction at open (so two opens of one file apply it once).
//!
//! Version 1 is the schema stores made before versioning leave: those made
//! it at every open, adding missing columns in place. A data directory of
//! theirs is at version 0 and may lack those columns; version 1 adds them,
//! then it migrates on like any other.

use rusqlite::{Connection, TransactionBehavior};

use super::db;
use crate::error::{Error, Result};

/// One step of a migration.
enum Step {
    Sql(&'static str),
    /// Add each (column, declaration) the `jobs` table lacks.
    AddMissing(&'static [(&'static str, &'static str)]),
}

const V1_TABLES: &str = "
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
    next_seq INTEGER NOT NULL DEFAULT 1,
    stage_fraction REAL NOT NULL DEFAULT 0,
    idempotency_key TEXT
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

/// The columns the unversioned stores added in place after their first
/// release.
const V1_ADDED: [(&str, &str); 2] = [
    ("stage_fraction", "REAL NOT NULL DEFAULT 0"),
    ("idempotency_key", "TEXT"),
];

const V1_INDEXES: &str = "
CREATE UNIQUE INDEX IF NOT EXISTS jobs_by_key ON jobs (idempotency_key) WHERE idempotency_key IS NOT NULL;
CREATE INDEX IF NOT EXISTS jobs_by_finish ON jobs (finished_at) WHERE finished_at IS NOT NULL;
";

/// The plan admitted at submission and the limits it needs (JSON), NULL
/// for jobs stored before.
const V2_PLANS: &str = "
ALTER TABLE jobs ADD COLUMN plan TEXT;
ALTER TABLE jobs ADD COLUMN needs TEXT;
";

/// Uploaded inputs (`POST /inputs`): their records; the content is a file
/// named by the id's digest.
const V3_INPUTS: &str = "
CREATE TABLE inputs (
    id TEXT PRIMARY KEY,
    size INTEGER NOT NULL,
    summary TEXT NOT NULL,
    created_at INTEGER NOT NULL,
    used_at INTEGER NOT NULL
);
CREATE INDEX inputs_by_use ON inputs (used_at);
";

/// The versioned schema: version `i + 1` is `MIGRATIONS[i]`.
const MIGRATIONS: &[&[Step]] = &[
    &[
        Step::Sql(V1_TABLES),
        Step::AddMissing(&V1_ADDED),
        Step::Sql(V1_INDEXES),
    ],
    &[Step::Sql(V2_PLANS)],
    &[Step::Sql(V3_INPUTS)],
];

/// The schema version this msm writes.
pub(super) const VERSION: usize = MIGRATIONS.len();

fn add_missing(conn: &Connection, columns: &[(&str, &str)]) -> rusqlite::Result<()> {
    for (name, decl) in columns {
        let has: i64 = conn.query_row(
            "SELECT COUNT(*) FROM pragma_table_info('jobs') WHERE name = ?1",
            [name],
            |r| r.get(0),
        )?;
        if has == 0 {
            conn.execute_batch(&format!("ALTER TABLE jobs ADD COLUMN {name} {decl}"))?;
        }
    }
    Ok(())
}

/// Apply the migrations this database has not seen, each in its own
/// transaction with its version.
pub(super) fn migrate(conn: &mut Connection) -> Result<()> {
    loop {
        let tx = conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(db)?;
        let done: i64 = tx
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(db)?;
        let done = done.max(0) as usize;
        if done > VERSION {
            return Err(Error::failed(
                "store",
                format!(
                    "the database's schema (version {done}) is newer than this msm's ({VERSION}): upgrade msm"
                ),
            ));
        }
        let Some(steps) = MIGRATIONS.get(done) else {
            return Ok(());
        };
        for step in *steps {
            match step {
                Step::Sql(sql) => tx.execute_batch(sql),
                Step::AddMissing(columns) => add_missing(&tx, columns),
            }
            .map_err(db)?;
        }
        tx.execute_batch(&format!("PRAGMA user_version = {}", done + 1))
            .map_err(db)?;
        tx.commit().map_err(db)?;
        tracing::info!(version = done + 1, "store schema migrated");
    }
}
