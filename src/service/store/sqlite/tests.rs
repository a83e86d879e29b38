//! What only the embedded store does: its schema migrations (from a data
//! directory made before they were versioned), and recovery across a
//! reopen. What both stores do is checked by tests/store.rs.

use super::*;

fn open(name: &str) -> (std::path::PathBuf, SqliteStore) {
    let dir = fresh(name);
    let s = SqliteStore::open(&dir.join("msm.db")).unwrap();
    (dir, s)
}

fn fresh(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("msm-store-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The schema of the first release, made at every open before the schema
/// was versioned (later releases added `stage_fraction` and
/// `idempotency_key` in place).
const FIRST_RELEASE: &str = "
PRAGMA journal_mode = WAL;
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
INSERT INTO jobs (id, name, status, created_at, finished_at, spec, result, attempts, next_seq)
    VALUES ('old-done', 'kept', 'succeeded', 1, 5, '{\"a\":1}', '{\"r\":2}', 1, 4);
INSERT INTO jobs (id, name, status, created_at, spec, next_seq)
    VALUES ('old-queued', NULL, 'queued', 2, '{\"b\":1}', 2);
INSERT INTO events (job_id, seq, kind, data) VALUES
    ('old-done', 1, 'status', '{\"status\":\"queued\"}'),
    ('old-done', 2, 'status', '{\"status\":\"running\",\"attempt\":1}'),
    ('old-done', 3, 'status', '{\"status\":\"succeeded\"}'),
    ('old-queued', 1, 'status', '{\"status\":\"queued\"}');
";

/// The columns the last unversioned release added at open.
const LAST_UNVERSIONED: &str = "
ALTER TABLE jobs ADD COLUMN stage_fraction REAL NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN idempotency_key TEXT;
CREATE UNIQUE INDEX IF NOT EXISTS jobs_by_key ON jobs (idempotency_key) WHERE idempotency_key IS NOT NULL;
CREATE INDEX IF NOT EXISTS jobs_by_finish ON jobs (finished_at) WHERE finished_at IS NOT NULL;
UPDATE jobs SET idempotency_key = 'k-old' WHERE id = 'old-queued';
";

fn user_version(path: &std::path::Path) -> i64 {
    Connection::open(path)
        .unwrap()
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .unwrap()
}

/// A data directory of an unversioned release opens, is migrated to the
/// current version, keeps its jobs and events, and works as a new one.
fn migrates_from(name: &str, ddl: &[&str]) {
    let dir = fresh(name);
    let path = dir.join("msm.db");
    {
        let c = Connection::open(&path).unwrap();
        for d in ddl {
            c.execute_batch(d).unwrap();
        }
    }
    assert_eq!(user_version(&path), 0);
    let s = SqliteStore::open(&path).unwrap();
    assert_eq!(user_version(&path), schema::VERSION as i64);
    let done = s.get("old-done").unwrap().unwrap();
    assert_eq!(
        (done.status, done.result.as_deref(), done.stage_fraction),
        (Status::Succeeded, Some(r#"{"r":2}"#), 0.0)
    );
    // stored before plans were: none, and claimable by any instance
    assert_eq!((done.plan, done.needs), (None, None));
    assert_eq!(s.events_after("old-done", 0, 10).unwrap().len(), 3);
    // its event ids go on from where they were
    let q = s.claim("old-queued", 10).unwrap().unwrap();
    assert_eq!(q.seq, 2);
    // the new columns work: idempotency keys, unique
    let key = (ddl.len() > 1).then(|| "k-old".to_string());
    assert_eq!(s.get("old-queued").unwrap().unwrap().idempotency_key, key);
    let mut j = JobRecord::queued(
        "new".into(),
        None,
        "{}".into(),
        Some("k-new".into()),
        Some("plan".into()),
        Some(Needs::default()),
    );
    j.created_at = 3;
    assert!(matches!(s.insert(&j).unwrap(), Inserted::New(_)));
    j.id = "new-again".into();
    assert!(matches!(s.insert(&j).unwrap(), Inserted::Existing(e) if e.id == "new"));
    s.progress("new", "build", 0.5, 0.25).unwrap();
    assert_eq!(s.get("new").unwrap().unwrap().stage_fraction, 0.5);
    // a second open migrates nothing and sees the same
    drop(s);
    let s = SqliteStore::open(&path).unwrap();
    assert_eq!(user_version(&path), schema::VERSION as i64);
    assert_eq!(s.count_by_status().unwrap()[0], (Status::Queued, 1));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_store_of_the_first_release_is_migrated() {
    migrates_from("first", &[FIRST_RELEASE]);
}

#[test]
fn a_store_of_the_last_unversioned_release_is_migrated() {
    migrates_from("unversioned", &[FIRST_RELEASE, LAST_UNVERSIONED]);
}

#[test]
fn a_newer_schema_is_refused() {
    let (dir, s) = open("newer");
    drop(s);
    let path = dir.join("msm.db");
    Connection::open(&path)
        .unwrap()
        .execute_batch(&format!("PRAGMA user_version = {}", schema::VERSION + 1))
        .unwrap();
    let e = SqliteStore::open(&path).err().expect("refused");
    assert!(e.message().contains("newer than this msm's"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_reopened_store_hands_back_the_interrupted_and_the_queued() {
    let (dir, s) = open("reopen");
    for (i, id) in ["a", "b", "c"].iter().enumerate() {
        let spec = format!("{{\"{id}\":1}}");
        let mut j = JobRecord::queued(id.to_string(), None, spec, None, None, None);
        j.created_at = i as i64;
        s.insert(&j).unwrap();
    }
    s.claim("b", 10).unwrap().unwrap();
    s.append_event("b", EventKind::Progress, "{}").unwrap();
    drop(s);
    let s = SqliteStore::open(&dir.join("msm.db")).unwrap();
    assert_eq!(
        s.interrupted().unwrap(),
        vec![Interrupted {
            id: "b".into(),
            attempts: 1
        }]
    );
    // recovery keeps the attempt and drops the progress
    let ev = s
        .requeue("b", r#"{"status":"queued"}"#, false)
        .unwrap()
        .unwrap();
    assert_eq!(ev.seq, 4);
    assert_eq!(s.events_after("b", 0, 10).unwrap().len(), 3);
    assert_eq!(s.get("b").unwrap().unwrap().attempts, 1);
    let queued: Vec<(String, String)> = s
        .queued()
        .unwrap()
        .into_iter()
        .map(|q| (q.id, q.spec))
        .collect();
    assert_eq!(
        queued,
        [
            ("a", r#"{"a":1}"#),
            ("b", r#"{"b":1}"#),
            ("c", r#"{"c":1}"#)
        ]
        .map(|(i, s)| (i.to_string(), s.to_string()))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_full_or_read_only_database_is_the_disks_error() {
    use crate::error::Storage;
    use rusqlite::ffi;
    let of = |code| db(rusqlite::Error::SqliteFailure(ffi::Error::new(code), None));
    let full = of(ffi::SQLITE_FULL);
    assert_eq!(full.storage(), Some(Storage::Full));
    assert_eq!(full.code(), "storage_full");
    assert_eq!(full.to_json()["error"]["stage"], "store");
    for code in [ffi::SQLITE_READONLY, ffi::SQLITE_PERM] {
        assert_eq!(of(code).code(), "storage_unavailable", "{code}");
    }
    for code in [ffi::SQLITE_BUSY, ffi::SQLITE_CORRUPT, ffi::SQLITE_IOERR] {
        assert_eq!(of(code).code(), "failed", "{code}");
    }
}
