use super::*;
use crate::service::store::SqliteStore;

const JOB: &str = r#"{"name": "NAME", "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5},
    "shape": {"kind": "box", "size": [2, 1, 1]}, "material": {"youngs_modulus": 10},
    "scenes": [{"kind": "moduli"}]}"#;

async fn wait_end(s: &Scheduler, id: &str) -> JobRecord {
    for _ in 0..200 {
        let j = s.store.get(id).unwrap().unwrap();
        if j.status.is_terminal() {
            return j;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    panic!("job {id} did not end");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panicking_run_fails_internal_and_frees_its_worker() {
    let dir = std::env::temp_dir().join(format!("msm-sched-panic-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let store = Arc::new(SqliteStore::open(&dir.join("msm.db")).unwrap());
    // panics in the build stage for a job named "boom", runs the rest
    let runner: Arc<Runner> = Arc::new(|plan, ctl, on_scene, out| {
        if plan.name.as_deref() == Some("boom") {
            ctl.stage("build", 0.5);
            panic!("injected failure");
        }
        crate::pipeline::run(plan, ctl, on_scene, out)
    });
    let config = Config::new(dir.join("artifacts"), 1, 8, Limits::default());
    let s = Scheduler::with_runner(store, config, runner).unwrap();
    tokio::spawn(s.clone().run());
    let submit = |name: &str| {
        let s = s.clone();
        let body = JOB.replace("NAME", name);
        async move {
            tokio::task::spawn_blocking(move || s.submit(&body, None).unwrap().job.id)
                .await
                .unwrap()
        }
    };
    let boom = submit("boom").await;
    let fine = submit("fine").await;
    let j = wait_end(&s, &boom).await;
    assert_eq!(j.status, Status::Failed);
    let e: serde_json::Value = serde_json::from_str(j.error.as_deref().unwrap()).unwrap();
    assert_eq!(e["error"]["code"], "internal");
    assert_eq!(e["error"]["stage"], "build");
    assert!(e["error"]["message"]
        .as_str()
        .unwrap()
        .contains("injected failure"));
    // the only worker was freed: the next job runs and succeeds
    assert_eq!(wait_end(&s, &fine).await.status, Status::Succeeded);
    for _ in 0..100 {
        if s.busy_workers() == 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(s.busy_workers(), 0);
    // the failed job's log ends with its error, then one terminal status
    let log = s.store.events_after(&boom, 0, 100).unwrap();
    let kinds: Vec<_> = log.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds.first(),
        Some(&crate::service::event::EventKind::Status)
    );
    assert_eq!(
        kinds[kinds.len() - 2],
        crate::service::event::EventKind::Error
    );
    assert_eq!(log.iter().filter(|e| e.is_terminal()).count(), 1);
    assert!(log.last().unwrap().is_terminal());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A store that starts failing every write with `injected` once `broken`
/// is set, and cannot be reached for writes while `away` is.
struct Breakable {
    inner: SqliteStore,
    broken: AtomicBool,
    injected: Error,
    away: AtomicBool,
}

impl Breakable {
    fn check(&self) -> Result<()> {
        if self.away.load(Ordering::SeqCst) {
            Err(crate::service::store::unavailable("injected outage"))
        } else if self.broken.load(Ordering::SeqCst) {
            Err(self.injected.clone())
        } else {
            Ok(())
        }
    }
}

use crate::service::event::{EventKind, EventRecord};
use crate::service::store::{Interrupted, JobPage, ListFilter};

impl JobStore for Breakable {
    fn insert(&self, job: &JobRecord) -> Result<Inserted> {
        self.check()?;
        self.inner.insert(job)
    }
    fn get(&self, id: &str) -> Result<Option<JobRecord>> {
        self.inner.get(id)
    }
    fn list(&self, filter: &ListFilter) -> Result<JobPage> {
        self.inner.list(filter)
    }
    fn claim(&self, id: &str, now: i64) -> Result<Option<EventRecord>> {
        self.check()?;
        self.inner.claim(id, now)
    }
    fn progress(&self, id: &str, stage: &str, sf: f64, f: f64) -> Result<()> {
        self.check()?;
        self.inner.progress(id, stage, sf, f)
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
        self.check()?;
        self.inner.finish(id, from, to, result, error, now, events)
    }
    fn requeue(&self, id: &str, event: &str, refund: bool) -> Result<Option<EventRecord>> {
        self.check()?;
        self.inner.requeue(id, event, refund)
    }
    fn append_event(&self, id: &str, kind: EventKind, data: &str) -> Result<u64> {
        self.check()?;
        self.inner.append_event(id, kind, data)
    }
    fn events_after(&self, id: &str, after: u64, limit: usize) -> Result<Vec<EventRecord>> {
        self.inner.events_after(id, after, limit)
    }
    fn interrupted(&self) -> Result<Vec<Interrupted>> {
        self.inner.interrupted()
    }
    fn queued(&self) -> Result<Vec<crate::service::store::QueuedJob>> {
        self.inner.queued()
    }
    fn delete(&self, id: &str) -> Result<Deleted> {
        self.check()?;
        self.inner.delete(id)
    }
    fn prune(&self, before: Option<i64>, keep: Option<usize>) -> Result<Vec<String>> {
        self.check()?;
        self.inner.prune(before, keep)
    }
    fn count_by_status(&self) -> Result<Vec<(Status, u64)>> {
        self.inner.count_by_status()
    }
    fn insert_sweep(
        &self,
        sweep: &crate::service::store::SweepRecord,
        jobs: &[JobRecord],
    ) -> Result<crate::service::store::SweepInserted> {
        self.check()?;
        self.inner.insert_sweep(sweep, jobs)
    }
    fn get_sweep(&self, id: &str) -> Result<Option<crate::service::store::SweepRecord>> {
        self.inner.get_sweep(id)
    }
    fn delete_sweep(&self, id: &str) -> Result<bool> {
        self.inner.delete_sweep(id)
    }
    fn put_input(
        &self,
        input: &crate::service::store::InputRecord,
    ) -> Result<crate::service::store::InputPut> {
        self.check()?;
        self.inner.put_input(input)
    }
    fn get_input(&self, id: &str) -> Result<Option<crate::service::store::InputRecord>> {
        self.inner.get_input(id)
    }
    fn delete_input(&self, id: &str) -> Result<crate::service::store::InputDeleted> {
        self.check()?;
        self.inner.delete_input(id)
    }
    fn prune_inputs(&self, before: i64) -> Result<Vec<String>> {
        self.check()?;
        self.inner.prune_inputs(before)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_store_failure_mid_job_reaches_health_and_subscribers() {
    let dir = std::env::temp_dir().join(format!("msm-sched-store-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let store = Arc::new(Breakable {
        inner: SqliteStore::open(&dir.join("msm.db")).unwrap(),
        broken: AtomicBool::new(false),
        injected: Error::failed("store", "disk I/O error (injected)"),
        away: AtomicBool::new(false),
    });
    let gate = Arc::new(AtomicBool::new(false));
    let (st, g) = (store.clone(), gate.clone());
    // the run breaks the store, then waits to be stopped
    let runner: Arc<Runner> = Arc::new(move |_plan, ctl, _on_scene, _out| {
        st.broken.store(true, Ordering::SeqCst);
        g.store(true, Ordering::SeqCst);
        for _ in 0..400 {
            ctl.stage("build", 0.5);
            ctl.check()?;
            std::thread::sleep(Duration::from_millis(5));
        }
        Err(Error::failed("build", "was not stopped"))
    });
    let config = Config::new(dir.join("artifacts"), 1, 8, Limits::default());
    let s = Scheduler::with_runner(store.clone(), config, runner).unwrap();
    let body = JOB.replace("NAME", "x");
    let id = {
        let s = s.clone();
        tokio::task::spawn_blocking(move || s.submit(&body, None).unwrap().job.id)
            .await
            .unwrap()
    };
    let mut rx = s.hub.subscribe(&id).unwrap();
    let health = || crate::service::health::store(&s.watched);
    assert_eq!(health().level, crate::service::health::Level::Ok);
    tokio::spawn(s.clone().run());
    let mut last = None;
    while let Ok(Ok(e)) = tokio::time::timeout(Duration::from_secs(10), rx.recv()).await {
        last = Some(e);
    }
    assert!(gate.load(Ordering::SeqCst));
    let last = last.expect("events");
    assert_eq!(last.status(), Some(Status::Failed), "{last:?}");
    // the worker is freed just after the end is recorded
    for _ in 0..100 {
        if s.busy_workers() == 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // the failure is the present state for a few seconds (the store still
    // answers its ping: degraded), and counted for /metrics for good
    let h = health();
    assert_eq!(h.level, crate::service::health::Level::Degraded, "{h:?}");
    assert!(h.problem.unwrap().contains("store"));
    let failed: u64 = s.watched.failures().iter().map(|(_, n)| n).sum();
    assert!(failed >= 1);
    assert_eq!(s.busy_workers(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_ending_while_the_store_is_away_stores_its_result_once_it_is_back() {
    let dir = std::env::temp_dir().join(format!("msm-sched-away-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let store = Arc::new(Breakable {
        inner: SqliteStore::open(&dir.join("msm.db")).unwrap(),
        broken: AtomicBool::new(false),
        injected: Error::failed("store", "disk I/O error (injected)"),
        away: AtomicBool::new(false),
    });
    // the store goes away as the run starts: its progress, its scene and its
    // end cannot be stored
    let st = store.clone();
    let runner: Arc<Runner> = Arc::new(move |plan, ctl, on_scene, out| {
        st.away.store(true, Ordering::SeqCst);
        crate::pipeline::run(plan, ctl, on_scene, out)
    });
    let config = Config::new(dir.join("artifacts"), 1, 8, Limits::default());
    let s = Scheduler::with_runner(store.clone(), config, runner).unwrap();
    let body = JOB.replace("NAME", "away");
    let id = {
        let s = s.clone();
        tokio::task::spawn_blocking(move || s.submit(&body, None).unwrap().job.id)
            .await
            .unwrap()
    };
    let mut rx = s.hub.subscribe(&id).unwrap();
    tokio::spawn(s.clone().run());
    // the end was tried and kept: the job is still running in the store
    let finish_failures = || {
        s.watched
            .failures()
            .iter()
            .find(|(op, _)| *op == "finish")
            .unwrap()
            .1
    };
    for _ in 0..400 {
        if finish_failures() > 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    assert!(finish_failures() > 0, "the end was never tried");
    assert_eq!(s.store.get(&id).unwrap().unwrap().status, Status::Running);
    assert_eq!(s.busy_workers(), 1, "the worker holds the result");
    // the store comes back: the end is stored, with the scene held back
    store.away.store(false, Ordering::SeqCst);
    let mut job = None;
    for _ in 0..800 {
        let j = s.store.get(&id).unwrap().unwrap();
        if j.status.is_terminal() {
            job = Some(j);
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    let job = job.expect("the job ended once the store was back");
    assert_eq!(job.status, Status::Succeeded);
    assert!(job.result.is_some());
    assert_eq!(job.attempts, 1);
    let log = s.store.events_after(&id, 0, 100).unwrap();
    let kinds: Vec<EventKind> = log.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [
            EventKind::Status,
            EventKind::Status,
            EventKind::Scene,
            EventKind::Result,
            EventKind::Status
        ],
        "{log:?}"
    );
    assert!(log.windows(2).all(|w| w[0].seq < w[1].seq));
    // a subscriber saw each stored event once, and no unstored failure
    let mut seen = Vec::new();
    while let Ok(Ok(e)) = tokio::time::timeout(Duration::from_secs(5), rx.recv()).await {
        seen.push(e);
    }
    assert_eq!(
        seen.last().and_then(|e| e.status()),
        Some(Status::Succeeded)
    );
    assert!(seen.iter().all(|e| e.seq < u64::MAX - 1), "{seen:?}");
    let mut seqs: Vec<u64> = seen.iter().map(|e| e.seq).collect();
    seqs.dedup();
    assert_eq!(seqs.len(), seen.len(), "an event twice: {seen:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A disk that fills under the store while a job runs, and has room again
/// by the job's end: the job ends `storage_full` at stage `store`, not with
/// the generic `store` code.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_under_the_store_ends_the_job_storage_full() {
    let dir = std::env::temp_dir().join(format!("msm-sched-full-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let store = Arc::new(Breakable {
        inner: SqliteStore::open(&dir.join("msm.db")).unwrap(),
        broken: AtomicBool::new(false),
        away: AtomicBool::new(false),
        injected: Error::io(
            "store",
            "database error: database or disk is full (injected)",
            &std::io::ErrorKind::StorageFull.into(),
        ),
    });
    let st = store.clone();
    // the disk fills at the run's first progress report, which stops the
    // run; space is freed before it returns
    let runner: Arc<Runner> = Arc::new(move |_plan, ctl, _on_scene, _out| {
        st.broken.store(true, Ordering::SeqCst);
        ctl.stage("build", 0.5);
        let stopped = ctl.check();
        st.broken.store(false, Ordering::SeqCst);
        stopped?;
        Err(Error::failed("build", "was not stopped"))
    });
    let config = Config::new(dir.join("artifacts"), 1, 8, Limits::default());
    let s = Scheduler::with_runner(store.clone(), config, runner).unwrap();
    tokio::spawn(s.clone().run());
    let body = JOB.replace("NAME", "x");
    let id = {
        let s = s.clone();
        tokio::task::spawn_blocking(move || s.submit(&body, None).unwrap().job.id)
            .await
            .unwrap()
    };
    let j = wait_end(&s, &id).await;
    assert_eq!(j.status, Status::Failed);
    let e: serde_json::Value = serde_json::from_str(j.error.as_deref().unwrap()).unwrap();
    assert_eq!(e["error"]["code"], "storage_full", "{e}");
    assert_eq!(e["error"]["stage"], "store", "{e}");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("disk is full"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
