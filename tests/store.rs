//! The job stores' conformance suite: every `JobStore` method, against the
//! embedded SQLite and a real PostgreSQL (tests/common/postgres.rs), with the
//! same cases and the same expectations. Each case runs on a database of its
//! own; "another handle" is a second store opened on the same database (for
//! PostgreSQL, another instance). What differs by design follows the store's
//! `dispatch()`: a shared store (`Claim`) leases, renews, reaps and passes
//! cancels on; a store of one instance (`Memory`) keeps the defaults.

mod common;

use std::collections::HashSet;
use std::sync::{Arc, Barrier};
use std::time::Duration;

use msm::service::store::*;
use serde_json::{json, Value};

/// A database for one case: open as many handles on it as the case wants.
struct Db {
    /// A handle whose claims are leased for `lease` (a shared store's).
    open: Box<dyn Fn(Duration) -> Arc<dyn JobStore>>,
}

impl Db {
    fn handle(&self) -> Arc<dyn JobStore> {
        (self.open)(Duration::from_secs(60))
    }
}

type Case = (&'static str, fn(&Db));

const CASES: [Case; 12] = [
    ("transitions", transitions),
    ("attempts", attempts),
    ("events", events),
    ("lists", lists),
    ("retention", retention),
    ("sweeps", sweeps),
    ("idempotency", idempotency),
    ("concurrent_claimers", concurrent_claimers),
    ("leases", leases),
    ("plans_and_needs", plans_and_needs),
    ("instances", instances),
    ("inputs", inputs),
];

/// The limits of an instance that takes anything the tests queue.
const ANY: Limits = Limits {
    max_nodes: u64::MAX,
    max_springs: u64::MAX,
    max_memory_bytes: u64::MAX,
    max_artifact_bytes: u64::MAX,
    max_scenes: u64::MAX,
    max_steps: u64::MAX,
    max_breaks: u64::MAX,
    max_samples: u64::MAX,
    max_cells: u64::MAX,
    max_iterations: u64::MAX,
    max_seeds: u64::MAX,
    max_triangles: u64::MAX,
    max_frame_bytes: u64::MAX,
};

#[test]
fn sqlite() {
    let root = std::env::temp_dir().join(format!("msm-conformance-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    for (name, case) in CASES {
        eprintln!("sqlite: {name}");
        let path = root.join(name).join("msm.db");
        case(&Db {
            open: Box::new(move |_| Arc::new(SqliteStore::open(&path).unwrap())),
        });
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn postgres() {
    let pg = common::postgres::Postgres::start("conformance");
    let rt = tokio::runtime::Runtime::new().unwrap();
    let admin = rt.block_on(pg.client());
    for (name, case) in CASES {
        eprintln!("postgres: {name}");
        rt.block_on(admin.batch_execute(&format!("CREATE DATABASE {name}")))
            .unwrap();
        let url = format!("postgres://msm@127.0.0.1:{}/{name}", pg.port);
        case(&Db {
            open: Box::new(move |lease| Arc::new(PgStore::open(&url, lease).unwrap())),
        });
    }
}

fn job(id: &str, t: i64, name: &str) -> JobRecord {
    JobRecord {
        created_at: t,
        ..JobRecord::queued(
            id.into(),
            Some(name.into()),
            format!(r#"{{"job":"{id}"}}"#),
            None,
            None,
            None,
        )
    }
}

fn keyed(id: &str, t: i64, key: &str) -> JobRecord {
    JobRecord {
        idempotency_key: Some(key.into()),
        ..job(id, t, "keyed")
    }
}

fn ended(s: Status) -> Vec<(EventKind, String)> {
    vec![(EventKind::Status, json!({ "status": s }).to_string())]
}

fn data(e: &EventRecord) -> Value {
    serde_json::from_str(&e.data).unwrap()
}

fn log(s: &dyn JobStore, id: &str) -> Vec<EventRecord> {
    s.events_after(id, 0, 1000).unwrap()
}

fn status(s: &dyn JobStore, id: &str) -> Status {
    s.get(id).unwrap().unwrap().status
}

/// Each change only from the state it leaves; a job ends once, its
/// terminal status event last.
fn transitions(db: &Db) {
    let s = db.handle();
    for (i, id) in ["a", "b", "c", "d"].iter().enumerate() {
        match s.insert(&job(id, i as i64, "t")).unwrap() {
            Inserted::New(e) => {
                assert_eq!((e.seq, e.kind), (1, EventKind::Status));
                assert_eq!(data(&e), json!({"status": "queued"}));
            }
            other => panic!("{other:?}"),
        }
    }
    let a = s.get("a").unwrap().unwrap();
    assert_eq!(
        (a.status, a.attempts, a.spec.as_str(), a.name.as_deref()),
        (Status::Queued, 0, r#"{"job":"a"}"#, Some("t"))
    );
    assert_eq!((a.started_at, a.finished_at, a.result), (None, None, None));
    assert_eq!(s.get("nope").unwrap(), None);
    // queued -> running, once
    let started = s.claim("a", 10).unwrap().unwrap();
    assert_eq!((started.seq, started.kind), (2, EventKind::Status));
    assert_eq!(data(&started), json!({"status": "running", "attempt": 1}));
    assert_eq!(s.claim("a", 11).unwrap(), None);
    let a = s.get("a").unwrap().unwrap();
    assert_eq!(
        (a.status, a.started_at, a.attempts),
        (Status::Running, Some(10), 1)
    );
    s.progress("a", "build", 0.5, 0.25).unwrap();
    let a = s.get("a").unwrap().unwrap();
    assert_eq!(
        (a.stage.as_deref(), a.stage_fraction, a.fraction),
        (Some("build"), 0.5, 0.25)
    );
    // running -> succeeded only from running
    let wrong = s.finish(
        "a",
        Status::Queued,
        Status::Canceled,
        None,
        None,
        12,
        &ended(Status::Canceled),
    );
    assert_eq!(wrong.unwrap(), None);
    let mut last = vec![(EventKind::Result, r#"{"r":1}"#.to_string())];
    last.extend(ended(Status::Succeeded));
    let evs = s
        .finish(
            "a",
            Status::Running,
            Status::Succeeded,
            Some(r#"{"r":1}"#),
            None,
            13,
            &last,
        )
        .unwrap()
        .unwrap();
    assert_eq!(evs.iter().map(|e| e.seq).collect::<Vec<_>>(), [3, 4]);
    // a job ends once: no second end from any status
    for from in Status::ALL {
        let again = s.finish(
            "a",
            from,
            Status::Failed,
            None,
            Some("{}"),
            14,
            &ended(Status::Failed),
        );
        assert_eq!(again.unwrap(), None, "from {from:?}");
    }
    let a = s.get("a").unwrap().unwrap();
    assert_eq!(
        (a.status, a.result.as_deref(), a.error, a.finished_at),
        (Status::Succeeded, Some(r#"{"r":1}"#), None, Some(13))
    );
    let l = log(s.as_ref(), "a");
    assert!(l.last().unwrap().is_terminal());
    assert_eq!(l.iter().filter(|e| e.is_terminal()).count(), 1);
    // a finished job is neither claimed nor requeued
    assert_eq!(s.claim("a", 15).unwrap(), None);
    assert_eq!(
        s.requeue("a", r#"{"status":"queued"}"#, false).unwrap(),
        None
    );
    // queued -> canceled (a cancel in the queue); a requeue needs running
    assert_eq!(
        s.requeue("b", r#"{"status":"queued"}"#, true).unwrap(),
        None
    );
    let evs = s
        .finish(
            "b",
            Status::Queued,
            Status::Canceled,
            None,
            None,
            16,
            &ended(Status::Canceled),
        )
        .unwrap()
        .unwrap();
    assert!(evs[0].is_terminal() && evs[0].seq == 2);
    assert_eq!(s.claim("b", 17).unwrap(), None);
    // running -> failed, with its error
    s.claim("c", 18).unwrap().unwrap();
    let mut fail = vec![(EventKind::Error, r#"{"error":"x"}"#.to_string())];
    fail.extend(ended(Status::Failed));
    s.finish(
        "c",
        Status::Running,
        Status::Failed,
        None,
        Some(r#"{"error":"x"}"#),
        19,
        &fail,
    )
    .unwrap()
    .unwrap();
    assert_eq!(
        s.get("c").unwrap().unwrap().error.as_deref(),
        Some(r#"{"error":"x"}"#)
    );
    // delete: only what has finished
    assert_eq!(s.delete("d").unwrap(), Deleted::NotFinished(Status::Queued));
    s.claim("d", 20).unwrap().unwrap();
    assert_eq!(
        s.delete("d").unwrap(),
        Deleted::NotFinished(Status::Running)
    );
    assert_eq!(s.delete("zz").unwrap(), Deleted::NotFound);
    assert_eq!(s.delete("c").unwrap(), Deleted::Gone);
    assert_eq!(s.get("c").unwrap(), None);
    assert!(log(s.as_ref(), "c").is_empty());
    assert_eq!(s.delete("c").unwrap(), Deleted::NotFound);
    // counts of every status
    let counts = s.count_by_status().unwrap();
    assert_eq!(counts.len(), Status::ALL.len());
    for (st, n) in [
        (Status::Queued, 0),
        (Status::Running, 1),
        (Status::Succeeded, 1),
        (Status::Canceled, 1),
        (Status::Failed, 0),
    ] {
        assert!(counts.contains(&(st, n)), "{st:?} {counts:?}");
    }
    assert_eq!(s.count_queued().unwrap(), 0);
}

/// Each start charges an attempt, logged with it; a requeue keeps it
/// (recovery) or refunds it (graceful shutdown) and drops the attempt's
/// partial events.
fn attempts(db: &Db) {
    let s = db.handle();
    s.insert(&job("j", 1, "a")).unwrap();
    s.claim("j", 2).unwrap().unwrap();
    assert_eq!(s.append_event("j", EventKind::Progress, "{}").unwrap(), 3);
    s.progress("j", "solve", 0.5, 0.5).unwrap();
    let back = s
        .requeue("j", r#"{"status":"queued","reason":"r"}"#, false)
        .unwrap()
        .unwrap();
    assert_eq!((back.seq, back.kind), (4, EventKind::Status));
    let j = s.get("j").unwrap().unwrap();
    assert_eq!(
        (j.status, j.attempts, j.started_at, j.stage, j.fraction),
        (Status::Queued, 1, None, None, 0.0)
    );
    // the progress went; queued, running, queued stay
    let kinds: Vec<_> = log(s.as_ref(), "j").iter().map(|e| e.seq).collect();
    assert_eq!(kinds, [1, 2, 4]);
    assert_eq!(s.requeue("j", "{}", false).unwrap(), None);
    let second = s.claim("j", 5).unwrap().unwrap();
    assert_eq!(data(&second), json!({"status": "running", "attempt": 2}));
    s.requeue("j", r#"{"status":"queued"}"#, true)
        .unwrap()
        .unwrap();
    assert_eq!(s.get("j").unwrap().unwrap().attempts, 1);
    let third = s.claim("j", 6).unwrap().unwrap();
    assert_eq!(data(&third), json!({"status": "running", "attempt": 2}));
    assert_eq!(s.get("j").unwrap().unwrap().attempts, 2);
}

/// Event ids increase per job, each log on its own; pages of a log.
fn events(db: &Db) {
    let s = db.handle();
    s.insert(&job("x", 1, "e")).unwrap();
    s.insert(&job("y", 2, "e")).unwrap();
    s.claim("x", 3).unwrap().unwrap();
    s.claim("y", 3).unwrap().unwrap();
    let mut seqs = Vec::new();
    for i in 0..10 {
        seqs.push(
            s.append_event("x", EventKind::Progress, &format!(r#"{{"i":{i}}}"#))
                .unwrap(),
        );
        if i % 3 == 0 {
            s.append_event("y", EventKind::Scene, "{}").unwrap();
        }
    }
    assert_eq!(seqs, (3..13).collect::<Vec<u64>>());
    assert_eq!(
        log(s.as_ref(), "y")
            .iter()
            .map(|e| e.seq)
            .collect::<Vec<_>>(),
        [1, 2, 3, 4, 5, 6]
    );
    // pages: after an id, at most a limit, in order
    let page = s.events_after("x", 4, 3).unwrap();
    assert_eq!(page.iter().map(|e| e.seq).collect::<Vec<_>>(), [5, 6, 7]);
    assert_eq!(data(&page[0]), json!({"i": 2}));
    assert_eq!(page[0].kind, EventKind::Progress);
    assert_eq!(s.events_after("x", 12, 10).unwrap(), []);
    assert_eq!(s.events_after("x", u64::MAX, 10).unwrap(), []);
    assert_eq!(s.events_after("nobody", 0, 10).unwrap(), []);
    let mut all = Vec::new();
    let mut after = 0;
    loop {
        let p = s.events_after("x", after, 4).unwrap();
        let Some(l) = p.last() else { break };
        after = l.seq;
        all.extend(p);
    }
    assert_eq!(all.len(), 12);
    // another handle reads the same log
    assert_eq!(log(db.handle().as_ref(), "x"), log(s.as_ref(), "x"));
}

/// Lists: newest first, pages after a job, filters by status, name prefix
/// and creation time, without results or specs, with the filtered total.
fn lists(db: &Db) {
    let s = db.handle();
    for (i, (id, name)) in [("a", "x-first"), ("b", "y"), ("c", "y"), ("d", "x-%")]
        .iter()
        .enumerate()
    {
        s.insert(&job(id, i as i64, name)).unwrap();
    }
    s.claim("b", 10).unwrap().unwrap();
    s.finish(
        "c",
        Status::Queued,
        Status::Canceled,
        None,
        None,
        11,
        &ended(Status::Canceled),
    )
    .unwrap()
    .unwrap();
    let list = |f: ListFilter| {
        let p = s
            .list(&ListFilter {
                limit: f.limit.max(1),
                ..f
            })
            .unwrap();
        let ids: Vec<String> = p.jobs.iter().map(|j| j.id.clone()).collect();
        (ids, p.total)
    };
    let f = |statuses: Vec<Status>, limit, after: Option<&str>| ListFilter {
        statuses,
        limit,
        after: after.map(str::to_string),
        ..Default::default()
    };
    assert_eq!(list(f(vec![], 2, None)), (vec!["d".into(), "c".into()], 4));
    assert_eq!(
        list(f(vec![], 2, Some("c"))),
        (vec!["b".into(), "a".into()], 4)
    );
    assert_eq!(list(f(vec![], 2, Some("a"))), (vec![], 4));
    assert_eq!(
        list(f(vec![Status::Running], 10, None)),
        (vec!["b".into()], 1)
    );
    let both = f(vec![Status::Queued, Status::Canceled], 10, None);
    assert_eq!(list(both), (vec!["d".into(), "c".into(), "a".into()], 3));
    let page = s.list(&f(vec![], 10, None)).unwrap();
    assert!(page
        .jobs
        .iter()
        .all(|j| j.result.is_none() && j.spec.is_empty()));
    assert_eq!(page.jobs[2].status, Status::Running);
    let named = |p: &str| {
        list(ListFilter {
            name_prefix: Some(p.into()),
            limit: 10,
            ..Default::default()
        })
    };
    assert_eq!(named("x-"), (vec!["d".into(), "a".into()], 2));
    // a prefix is text, not a pattern
    assert_eq!(named("x-%"), (vec!["d".into()], 1));
    assert_eq!(named("z"), (vec![], 0));
    let timed = list(ListFilter {
        created_after: Some(1),
        created_before: Some(3),
        limit: 10,
        ..Default::default()
    });
    assert_eq!(timed, (vec!["c".into(), "b".into()], 2));
}

/// Retention: finished jobs past an age, or beyond the newest `keep_max`,
/// oldest first; never unfinished ones; a sweep goes with its last child.
fn retention(db: &Db) {
    let s = db.handle();
    for i in 0..5 {
        let id = format!("f{i}");
        s.insert(&job(&id, 10 + i, "f")).unwrap();
        s.finish(
            &id,
            Status::Queued,
            Status::Canceled,
            None,
            None,
            10 + i,
            &ended(Status::Canceled),
        )
        .unwrap()
        .unwrap();
    }
    s.insert(&job("q", 1, "q")).unwrap();
    s.insert(&job("r", 2, "r")).unwrap();
    s.claim("r", 3).unwrap().unwrap();
    assert!(s.prune(None, None).unwrap().is_empty());
    assert_eq!(s.prune(Some(11), None).unwrap(), ["f0"]);
    assert!(log(s.as_ref(), "f0").is_empty());
    assert_eq!(s.prune(None, Some(2)).unwrap(), ["f1", "f2"]);
    // both at once: the aged first, then the oldest beyond the newest one
    assert_eq!(s.prune(Some(14), Some(1)).unwrap(), ["f3"]);
    assert_eq!(s.prune(None, Some(0)).unwrap(), ["f4"]);
    assert_eq!(
        s.prune(Some(i64::MAX), Some(0)).unwrap(),
        Vec::<String>::new()
    );
    assert_eq!(
        (status(s.as_ref(), "q"), status(s.as_ref(), "r")),
        (Status::Queued, Status::Running)
    );
    // a sweep goes with the last of its children
    let kids = [job("k0", 20, "k"), job("k1", 21, "k")];
    let sw = sweep("s", &kids, None);
    s.insert_sweep(&sw, &kids).unwrap();
    s.finish(
        "k0",
        Status::Queued,
        Status::Canceled,
        None,
        None,
        30,
        &ended(Status::Canceled),
    )
    .unwrap()
    .unwrap();
    assert_eq!(s.prune(Some(31), None).unwrap(), ["k0"]);
    assert_eq!(s.get_sweep("s").unwrap().unwrap().children.len(), 2);
    s.finish(
        "k1",
        Status::Queued,
        Status::Canceled,
        None,
        None,
        32,
        &ended(Status::Canceled),
    )
    .unwrap()
    .unwrap();
    assert_eq!(s.prune(None, Some(0)).unwrap(), ["k1"]);
    assert_eq!(s.get_sweep("s").unwrap(), None);
}

fn sweep(id: &str, kids: &[JobRecord], key: Option<&str>) -> SweepRecord {
    SweepRecord {
        id: id.into(),
        name: Some(format!("sweep {id}")),
        created_at: 5,
        spec: format!(r#"{{"sweep":"{id}"}}"#),
        children: kids
            .iter()
            .enumerate()
            .map(|(i, k)| (k.id.clone(), json!({ "i": i }).to_string()))
            .collect(),
        idempotency_key: key.map(str::to_string),
    }
}

/// A sweep and its children in one commit; read back in order; an
/// idempotency key returns the first; deleted as a record.
fn sweeps(db: &Db) {
    let s = db.handle();
    let kids: Vec<JobRecord> = (0..3).map(|i| job(&format!("c{i}"), i, "child")).collect();
    let sw = sweep("s1", &kids, Some("sk"));
    match s.insert_sweep(&sw, &kids).unwrap() {
        SweepInserted::New(evs) => {
            assert_eq!(evs.len(), 3);
            assert!(evs
                .iter()
                .all(|e| e.seq == 1 && data(e) == json!({"status": "queued"})));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(s.get_sweep("s1").unwrap().unwrap(), sw);
    assert_eq!(s.get_sweep("none").unwrap(), None);
    // the children are queued jobs, each with its queued event
    for k in &kids {
        assert_eq!(status(s.as_ref(), &k.id), Status::Queued);
        assert_eq!(log(s.as_ref(), &k.id).len(), 1);
    }
    assert_eq!(s.count_queued().unwrap(), 3);
    // the same key: the first sweep, nothing of this one stored
    let other: Vec<JobRecord> = (0..2).map(|i| job(&format!("o{i}"), i, "o")).collect();
    match s
        .insert_sweep(&sweep("s2", &other, Some("sk")), &other)
        .unwrap()
    {
        SweepInserted::Existing(first) => assert_eq!(first, sw),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        (s.get_sweep("s2").unwrap(), s.get("o0").unwrap()),
        (None, None)
    );
    // without a key, two sweeps are two
    let more = [job("m0", 9, "m")];
    assert!(matches!(
        s.insert_sweep(&sweep("s3", &more, None), &more).unwrap(),
        SweepInserted::New(_)
    ));
    assert!(s.delete_sweep("s1").unwrap());
    assert!(!s.delete_sweep("s1").unwrap());
    assert_eq!(s.get_sweep("s1").unwrap(), None);
    // the record only: its children stay jobs
    assert_eq!(status(s.as_ref(), "c0"), Status::Queued);
    assert!(s.get_sweep("s3").unwrap().is_some());
}

/// A job with a key that is taken is not stored: the first one comes back.
fn idempotency(db: &Db) {
    let s = db.handle();
    assert!(matches!(
        s.insert(&keyed("k1", 1, "key")).unwrap(),
        Inserted::New(_)
    ));
    match s.insert(&keyed("k2", 2, "key")).unwrap() {
        Inserted::Existing(j) => {
            assert_eq!((j.id.as_str(), j.spec.as_str()), ("k1", r#"{"job":"k1"}"#));
            assert_eq!(j.idempotency_key.as_deref(), Some("key"));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(s.get("k2").unwrap(), None);
    // another key, or none, is another job; the key holds after the job ran
    assert!(matches!(
        s.insert(&keyed("k3", 3, "other")).unwrap(),
        Inserted::New(_)
    ));
    assert!(matches!(
        s.insert(&job("k4", 4, "n")).unwrap(),
        Inserted::New(_)
    ));
    assert!(matches!(
        s.insert(&job("k5", 5, "n")).unwrap(),
        Inserted::New(_)
    ));
    s.claim("k1", 6).unwrap().unwrap();
    let again = db.handle().insert(&keyed("k6", 7, "key")).unwrap();
    assert!(matches!(again, Inserted::Existing(j) if j.id == "k1" && j.status == Status::Running));
    assert_eq!(s.count_queued().unwrap(), 3);
}

/// Two claimers (two handles: two instances of a shared store) race for
/// the same queued jobs, by `claim_next` and by id, round after round:
/// never do both get one job, and every job is claimed.
fn concurrent_claimers(db: &Db) {
    let handles = [db.handle(), db.handle()];
    const ROUNDS: usize = 12;
    const JOBS: usize = 8;
    for round in 0..ROUNDS {
        let ids: Vec<String> = (0..JOBS).map(|i| format!("r{round}-{i}")).collect();
        for (i, id) in ids.iter().enumerate() {
            handles[0]
                .insert(&job(id, (round * JOBS + i) as i64, "race"))
                .unwrap();
        }
        let gate = Arc::new(Barrier::new(2));
        let got: Vec<Vec<String>> = std::thread::scope(|sc| {
            let workers: Vec<_> = handles
                .iter()
                .enumerate()
                .map(|(w, s)| {
                    let (gate, ids) = (gate.clone(), ids.clone());
                    sc.spawn(move || {
                        gate.wait();
                        let mut mine = Vec::new();
                        // one by claim_next, then one by id, from opposite ends
                        for k in 0..JOBS {
                            if let Some(c) = s.claim_next(100, &ANY).unwrap() {
                                assert_eq!(c.spec, format!(r#"{{"job":"{}"}}"#, c.id));
                                assert_eq!(data(&c.event)["attempt"], 1);
                                mine.push(c.id);
                            }
                            let id = if (w + round) % 2 == 0 {
                                &ids[k]
                            } else {
                                &ids[JOBS - 1 - k]
                            };
                            if s.claim(id, 100).unwrap().is_some() {
                                mine.push(id.clone());
                            }
                        }
                        mine
                    })
                })
                .collect();
            workers.into_iter().map(|w| w.join().unwrap()).collect()
        });
        let (a, b): (HashSet<_>, HashSet<_>) = (got[0].iter().collect(), got[1].iter().collect());
        assert_eq!(
            a.len() + b.len(),
            got[0].len() + got[1].len(),
            "claimed twice by one: {got:?}"
        );
        assert!(
            a.is_disjoint(&b),
            "round {round}: both claimed {:?}",
            a.intersection(&b)
        );
        assert_eq!(a.len() + b.len(), JOBS, "round {round}: {got:?}");
        for id in &ids {
            let j = handles[1].get(id).unwrap().unwrap();
            assert_eq!((j.status, j.attempts), (Status::Running, 1), "{id}");
            let runs = log(handles[0].as_ref(), id)
                .iter()
                .filter(|e| data(e)["status"] == "running")
                .count();
            assert_eq!(runs, 1, "{id}");
        }
    }
    assert_eq!(handles[0].claim_next(200, &ANY).unwrap(), None);
}

/// What a shared store adds (leases renewed by a heartbeat, expired ones
/// reaped, cancels passed on, notifications), and what a store of one
/// instance answers instead.
fn leases(db: &Db) {
    let s = db.handle();
    for i in 0..4 {
        s.insert(&job(&format!("l{i}"), i, "l")).unwrap();
    }
    match s.dispatch() {
        Dispatch::Memory => {
            // one instance: the queue is recovered from the store, cancels
            // reach the run through the scheduler, events through the hub
            s.claim("l0", 1).unwrap().unwrap();
            assert_eq!(s.heartbeat(&["l0".into()]).unwrap(), []);
            assert_eq!(s.expired(&[]).unwrap(), []);
            let how = Reaping {
                queued: "{}",
                fail: None,
            };
            assert_eq!(s.reap("l0", 2, &how).unwrap(), None);
            assert!(!s.request_cancel("l0").unwrap());
            assert!(s.wakes().is_none());
            assert_eq!(
                s.interrupted().unwrap(),
                [Interrupted {
                    id: "l0".into(),
                    attempts: 1
                }]
            );
            let queued: Vec<String> = s.queued().unwrap().into_iter().map(|q| q.id).collect();
            assert_eq!(queued, ["l1", "l2", "l3"]);
        }
        Dispatch::Claim => shared_leases(db, s),
    }
}

fn shared_leases(db: &Db, s: Arc<dyn JobStore>) {
    let mut wakes = s.wakes().expect("a shared store notifies");
    let other = db.handle();
    // the queue is the store's: nothing is handed back to recover
    assert_eq!(
        (s.interrupted().unwrap(), s.queued().unwrap()),
        (vec![], vec![])
    );
    let c = s.claim_next(1, &ANY).unwrap().unwrap();
    assert_eq!(c.id, "l0");
    // a heartbeat renews what this instance holds and still owns
    let beat = s.heartbeat(&["l0".into(), "l1".into()]).unwrap();
    assert_eq!(
        beat,
        [Lease {
            id: "l0".into(),
            cancel: false
        }]
    );
    assert_eq!(other.heartbeat(&["l0".into()]).unwrap(), []);
    // only the owner writes into a running job's log, or ends it
    assert!(other.append_event("l0", EventKind::Progress, "{}").is_err());
    let end = other.finish(
        "l0",
        Status::Running,
        Status::Succeeded,
        None,
        None,
        2,
        &ended(Status::Succeeded),
    );
    assert_eq!(end.unwrap(), None);
    assert_eq!(other.requeue("l0", "{}", true).unwrap(), None);
    // a cancel asked anywhere reaches the owner's heartbeat
    assert!(other.request_cancel("l0").unwrap());
    assert!(!other.request_cancel("l1").unwrap());
    assert_eq!(
        s.heartbeat(&["l0".into()]).unwrap(),
        [Lease {
            id: "l0".into(),
            cancel: true
        }]
    );
    // ... and a requeue of a job with a cancel asked cancels it
    let ev = s
        .requeue("l0", r#"{"status":"queued"}"#, true)
        .unwrap()
        .unwrap();
    assert_eq!(data(&ev), json!({"status": "canceled"}));
    assert_eq!(status(s.as_ref(), "l0"), Status::Canceled);
    // a lease that runs out: taken back by another instance, the attempt
    // kept and the partial events dropped
    let short = (db.open)(Duration::from_millis(300));
    let c = short.claim_next(3, &ANY).unwrap().unwrap();
    assert_eq!(c.id, "l1");
    short.append_event("l1", EventKind::Progress, "{}").unwrap();
    assert_eq!(other.expired(&[]).unwrap(), []);
    std::thread::sleep(Duration::from_millis(700));
    assert_eq!(other.expired(&["l1".into()]).unwrap(), []);
    assert_eq!(
        other.expired(&[]).unwrap(),
        [Interrupted {
            id: "l1".into(),
            attempts: 1
        }]
    );
    let queued = r#"{"status":"queued","reason":"r"}"#;
    let how = Reaping { queued, fail: None };
    let evs = other.reap("l1", 4, &how).unwrap().unwrap();
    assert_eq!(evs.len(), 1);
    assert_eq!(other.reap("l1", 4, &how).unwrap(), None);
    let l1 = s.get("l1").unwrap().unwrap();
    assert_eq!((l1.status, l1.attempts), (Status::Queued, 1));
    assert_eq!(log(s.as_ref(), "l1").len(), 3);
    // the lost run cannot write any more
    assert!(short.append_event("l1", EventKind::Progress, "{}").is_err());
    assert_eq!(short.heartbeat(&["l1".into()]).unwrap(), []);
    // reaped with its attempts used up: failed, its error then its status last
    let c = short.claim_next(5, &ANY).unwrap().unwrap();
    assert_eq!(
        (c.id.as_str(), data(&c.event)["attempt"].as_i64()),
        ("l1", Some(2))
    );
    std::thread::sleep(Duration::from_millis(700));
    let how = Reaping {
        queued,
        fail: Some(r#"{"error":"attempts_exhausted"}"#),
    };
    let evs = other.reap("l1", 6, &how).unwrap().unwrap();
    let kinds: Vec<_> = evs.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [EventKind::Status, EventKind::Error, EventKind::Status]
    );
    assert!(evs[2].is_terminal());
    let l1 = s.get("l1").unwrap().unwrap();
    assert_eq!((l1.status, l1.error.as_deref()), (Status::Failed, how.fail));
    // a cancel asked while its instance died is honoured by the reaper
    let c = short.claim_next(7, &ANY).unwrap().unwrap();
    assert!(s.request_cancel(&c.id).unwrap());
    std::thread::sleep(Duration::from_millis(700));
    let evs = other
        .reap(&c.id, 8, &Reaping { queued, fail: None })
        .unwrap()
        .unwrap();
    assert_eq!(data(evs.last().unwrap()), json!({"status": "canceled"}));
    // the store announced queued work and grown logs
    let mut seen = (false, false);
    while let Ok(w) = wakes.try_recv() {
        match w {
            Wake::Queue => seen.0 = true,
            Wake::Events(id) if id == "l1" => seen.1 = true,
            Wake::Events(_) => {}
        }
    }
    assert_eq!(seen, (true, true));
}

fn needing(nodes: f64, steps: u64) -> Needs {
    Needs {
        max_nodes: nodes,
        max_steps: steps,
        max_scenes: 1,
        ..Needs::default()
    }
}

fn limited(nodes: u64) -> Limits {
    Limits {
        max_nodes: nodes,
        ..Limits::default()
    }
}

/// A job keeps the plan admitted at submission and its needs; a claimer
/// takes the oldest job whose needs fit its limits, passing over the
/// others, and a job stored without needs fits any.
fn plans_and_needs(db: &Db) {
    let s = db.handle();
    let with = |id: &str, t: i64, needs: Option<Needs>| JobRecord {
        plan: needs.as_ref().map(|_| format!("plan of {id}")),
        needs,
        ..job(id, t, "p")
    };
    let big = needing(50_000.0, 10);
    let small = needing(100.0, 10);
    s.insert(&with("big", 1, Some(big.clone()))).unwrap();
    s.insert(&with("old", 2, None)).unwrap();
    s.insert(&with("small", 3, Some(small.clone()))).unwrap();
    s.insert(&with("big2", 4, Some(big.clone()))).unwrap();
    let sw = [with("kid", 5, Some(small.clone()))];
    s.insert_sweep(&sweep("sw", &sw, None), &sw).unwrap();
    let got = s.get("big").unwrap().unwrap();
    assert_eq!(
        (got.plan.as_deref(), got.needs.as_ref()),
        (Some("plan of big"), Some(&big))
    );
    assert_eq!(s.get("kid").unwrap().unwrap().needs, Some(small.clone()));
    // lists show the needs, not the plan
    let page = s
        .list(&ListFilter {
            limit: 10,
            ..Default::default()
        })
        .unwrap();
    assert!(page.jobs.iter().all(|j| j.plan.is_none()));
    assert!(page.jobs.iter().any(|j| j.needs == Some(big.clone())));
    if s.dispatch() == Dispatch::Memory {
        let q = s.queued().unwrap();
        assert_eq!(q.len(), 5);
        assert_eq!(
            (q[0].id.as_str(), q[0].plan.as_deref(), q[0].needs.as_ref()),
            ("big", Some("plan of big"), Some(&big))
        );
        assert_eq!((q[1].plan.as_ref(), q[1].needs.as_ref()), (None, None));
    }
    // an instance of 10 000 nodes: the old job, then the small ones
    let b = db.handle();
    let mut order = Vec::new();
    while let Some(c) = b.claim_next(10, &limited(10_000)).unwrap() {
        if c.id == "small" {
            assert_eq!(
                (c.plan.as_deref(), c.needs.as_ref()),
                (Some("plan of small"), Some(&small))
            );
        }
        order.push(c.id);
    }
    assert_eq!(order, ["old", "small", "kid"]);
    // every limit counts, not only the nodes
    let few_steps = Limits {
        max_steps: 5,
        ..ANY
    };
    assert_eq!(b.claim_next(11, &few_steps).unwrap(), None);
    assert_eq!(
        (status(s.as_ref(), "big"), status(s.as_ref(), "big2")),
        (Status::Queued, Status::Queued)
    );
    // an instance they fit takes them, oldest first
    let a = db.handle();
    let c = a.claim_next(12, &limited(1_000_000)).unwrap().unwrap();
    assert_eq!(
        (c.id.as_str(), c.plan.as_deref(), c.needs),
        ("big", Some("plan of big"), Some(big.clone()))
    );
    // a limit exactly at the need fits
    let c = a.claim_next(13, &limited(50_000)).unwrap().unwrap();
    assert_eq!(c.id, "big2");
    assert_eq!(a.claim_next(14, &ANY).unwrap(), None);
}

/// The running instances, with their limits: which could take a job with
/// given needs, and none once they retired (or, on a shared store, once
/// their lease passed without a heartbeat).
fn instances(db: &Db) {
    let a = db.handle();
    assert_eq!(a.instances().unwrap(), []);
    a.register(&limited(1_000_000)).unwrap();
    let seen = a.instances().unwrap();
    assert_eq!(seen.len(), 1);
    assert_eq!(seen[0].limits, limited(1_000_000));
    let big = needing(50_000.0, 10);
    assert_eq!(a.admitting(&big).unwrap(), seen);
    // registering again renews, the same instance
    a.register(&limited(1_000_000)).unwrap();
    let again = a.instances().unwrap();
    assert_eq!((again.len(), &again[0].id), (1, &seen[0].id));
    assert!(again[0].seen_at >= seen[0].seen_at);
    match a.dispatch() {
        Dispatch::Memory => {
            // the one instance: it admits only what fits its limits
            a.register(&limited(10_000)).unwrap();
            assert_eq!(a.admitting(&big).unwrap(), []);
            assert_eq!(a.admitting(&needing(100.0, 1)).unwrap().len(), 1);
        }
        Dispatch::Claim => {
            let b = db.handle();
            b.register(&limited(10_000)).unwrap();
            let all = b.instances().unwrap();
            assert_eq!(all.len(), 2);
            let ids: Vec<&str> = all.iter().map(|i| i.id.as_str()).collect();
            assert!(ids.contains(&seen[0].id.as_str()));
            // only A takes the large job; either takes a small one
            let takers = b.admitting(&big).unwrap();
            assert_eq!(
                takers.iter().map(|i| &i.id).collect::<Vec<_>>(),
                [&seen[0].id]
            );
            assert_eq!(b.admitting(&needing(100.0, 1)).unwrap().len(), 2);
            // A stops: nobody takes the large job, and that is the answer
            a.retire().unwrap();
            assert_eq!(b.admitting(&big).unwrap(), []);
            assert_eq!(b.instances().unwrap().len(), 1);
            // an instance whose heartbeat stopped is gone after a lease
            let short = (db.open)(Duration::from_millis(300));
            a.register(&limited(1_000_000)).unwrap();
            assert_eq!(short.admitting(&big).unwrap().len(), 1);
            std::thread::sleep(Duration::from_millis(700));
            assert_eq!(short.admitting(&big).unwrap(), []);
            b.register(&limited(10_000)).unwrap();
            assert_eq!(short.instances().unwrap().len(), 1);
        }
    }
    a.retire().unwrap();
    a.retire().unwrap();
    assert!(a.instances().unwrap().iter().all(|i| i.id != seen[0].id));
}

fn input(hex: char, t: i64) -> InputRecord {
    InputRecord {
        id: format!("sha256:{}", hex.to_string().repeat(64)),
        size: 684,
        summary: r#"{"format":"stl","triangles":12}"#.into(),
        created_at: t,
        used_at: t,
    }
}

/// A job whose spec names input `id`.
fn naming(job_id: &str, t: i64, input: &str) -> JobRecord {
    JobRecord {
        spec: json!({"shape": {"kind": "mesh", "input": input}}).to_string(),
        ..job(job_id, t, "mesh")
    }
}

/// Inputs: stored once (the same id again renews the first), deleted
/// unless a queued or running job names them, pruned when no stored job
/// names them and they were last uploaded before the cut; every handle
/// sees the same.
fn inputs(db: &Db) {
    let (s, other) = (db.handle(), db.handle());
    let a = input('a', 10);
    assert_eq!(s.put_input(&a).unwrap(), InputPut::New);
    assert_eq!(other.get_input(&a.id).unwrap(), Some(a.clone()));
    assert_eq!(s.get_input(&input('f', 0).id).unwrap(), None);
    // the same content again: the first record, used again
    let again = InputRecord {
        created_at: 20,
        used_at: 20,
        summary: "{}".into(),
        ..a.clone()
    };
    let renewed = InputRecord {
        used_at: 20,
        ..a.clone()
    };
    assert_eq!(
        other.put_input(&again).unwrap(),
        InputPut::Existing(renewed.clone())
    );
    assert_eq!(s.get_input(&a.id).unwrap(), Some(renewed));
    // named by a queued job, then a running one: kept; once it ended: deleted
    s.insert(&naming("uses-a", 30, &a.id)).unwrap();
    s.insert(&job("plain", 31, "plain")).unwrap();
    assert_eq!(
        other.delete_input(&a.id).unwrap(),
        InputDeleted::InUse(vec!["uses-a".into()])
    );
    s.claim("uses-a", 32).unwrap().unwrap();
    assert_eq!(
        s.delete_input(&a.id).unwrap(),
        InputDeleted::InUse(vec!["uses-a".into()])
    );
    s.finish(
        "uses-a",
        Status::Running,
        Status::Succeeded,
        Some("{}"),
        None,
        33,
        &ended(Status::Succeeded),
    )
    .unwrap()
    .unwrap();
    assert_eq!(other.delete_input(&a.id).unwrap(), InputDeleted::Gone);
    assert_eq!(s.get_input(&a.id).unwrap(), None);
    assert_eq!(s.delete_input(&a.id).unwrap(), InputDeleted::NotFound);
    // retention: only what no stored job names, used before the cut
    let (b, c, d) = (input('b', 40), input('c', 41), input('d', 50));
    for i in [&b, &c, &d] {
        s.put_input(i).unwrap();
    }
    s.insert(&naming("uses-c", 42, &c.id)).unwrap();
    s.finish(
        "uses-c",
        Status::Queued,
        Status::Canceled,
        None,
        None,
        43,
        &ended(Status::Canceled),
    )
    .unwrap()
    .unwrap();
    assert!(s.prune_inputs(40).unwrap().is_empty());
    // c is named by a finished job still stored, d was used after the cut
    assert_eq!(other.prune_inputs(45).unwrap(), vec![b.id.clone()]);
    assert_eq!(s.get_input(&b.id).unwrap(), None);
    assert_eq!(s.prune(None, Some(0)).unwrap(), ["uses-a", "uses-c"]);
    assert_eq!(s.prune_inputs(45).unwrap(), vec![c.id.clone()]);
    assert_eq!(s.prune_inputs(i64::MAX).unwrap(), vec![d.id.clone()]);
    assert_eq!(status(s.as_ref(), "plain"), Status::Queued);
}
