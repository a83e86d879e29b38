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

/// A store that starts failing every write once `broken` is set.
struct Breakable {
    inner: SqliteStore,
    broken: AtomicBool,
}

impl Breakable {
    fn check(&self) -> Result<()> {
        if self.broken.load(Ordering::SeqCst) {
            Err(Error::failed("store", "disk I/O error (injected)"))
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
    assert!(s.health().is_ok());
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
        if s.health().is_err() && s.busy_workers() == 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(s.health().unwrap_err().contains("store"));
    assert_eq!(s.busy_workers(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}
