//! Service load: the release `msm serve` on 127.0.0.1 under a Rust load
//! generator, printed as a markdown table. Two phases of `--seconds` each (60 by
//! default): `GET /jobs/{id}` of a finished job, then durable `POST /jobs` of a
//! small moduli-only job (the server's queue is made big enough to accept them
//! all). Every answer other than 200 / 202 counts as an error. The server's
//! resident memory is read from /proc before and after each phase.
//!
//! Before them, `GET /health` every 20 ms while 100 SSE clients replay a
//! finished job's log and a job runs (phase `health`).
//!
//! Then, per store, a third and fourth phase: the claim latency (200 jobs one
//! after another on an idle server: the time from a job's creation to its
//! claim by a worker, `started_at - created_at`), and the event throughput of
//! the store itself (in process, no HTTP: one job's `progress` events
//! appended back to back by one writer, and by four writers on four jobs).
//!
//! `cargo bench --bench load` (options after `--`: `--seconds N`,
//! `--concurrency C`, `--bin PATH` to load another build of `msm`, `--only health`,
//! `get`, `post`, `claim` or `events`, `--stores sqlite,postgres`: the stores to
//! measure, side by side; PostgreSQL is started for the bench with the
//! machine's initdb and pg_ctl, as the tests do).

#[allow(dead_code)] // only proc_status_mib: the memory is the server's
mod common;
// the service tests' harness, for the line `msm serve` prints when it listens
#[path = "../tests/common/mod.rs"]
mod served;

use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::Value;

const JOB: &str = r#"{"name": "load", "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25},
  "shape": {"kind": "box", "size": [4, 1, 1]}, "material": {"youngs_modulus": 250},
  "scenes": [{"kind": "moduli"}]}"#;

/// A finished job with a long log, replayed in the health phase (one
/// progress event per step), and a job that runs meanwhile.
const REPLAYED: &str = r#"{"name": "log", "network": {"kind": "cubic", "spacing": 1.0},
  "shape": {"kind": "cylinder", "radius": 5, "height": 3}, "material": {"spring_constant": 1.0},
  "scenes": [{"kind": "drying", "steps": 40, "depth": 1.0, "threshold_spread": 0.2}]}"#;
const RUNNING: &str = r#"{"name": "meanwhile", "network": {"kind": "cubic", "spacing": 0.05},
  "shape": {"kind": "box", "size": [4, 1, 1]}, "material": {"youngs_modulus": 250},
  "scenes": [{"kind": "uniaxial", "strain": 0.001}]}"#;

struct Options {
    seconds: u64,
    concurrency: usize,
    bin: String,
    only: Option<String>,
    stores: Vec<String>,
}

fn options() -> Options {
    let mut o = Options {
        seconds: 60,
        concurrency: 16,
        bin: env!("CARGO_BIN_EXE_msm").to_string(),
        only: None,
        stores: vec!["sqlite".into()],
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().cloned().expect("option needs a value");
        match a.as_str() {
            "--seconds" => o.seconds = value().parse().expect("--seconds N"),
            "--concurrency" => o.concurrency = value().parse().expect("--concurrency C"),
            "--bin" => o.bin = value(),
            "--only" => o.only = Some(value()),
            "--stores" => o.stores = value().split(',').map(str::to_string).collect(),
            _ => {} // cargo bench passes --bench
        }
    }
    o
}

struct Server {
    child: Child,
    base: String,
    data: std::path::PathBuf,
}

impl Server {
    /// On `store`: `sqlite` or a postgres:// address.
    fn start(bin: &str, store: &str) -> Server {
        let data = std::env::temp_dir().join(format!("msm-load-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&data);
        let mut child = Command::new(bin)
            .args([
                "serve",
                "--port",
                "0",
                "--workers",
                "1",
                "--queue",
                "10000000",
                "--store",
                store,
            ])
            .arg("--data")
            .arg(&data)
            .env("RUST_LOG", "error")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("msm serve starts");
        let base = served::listening_base(&mut child);
        Server { child, base, data }
    }

    /// Current resident memory of the server (MiB).
    fn rss_mib(&self) -> f64 {
        common::proc_status_mib(&self.child.id().to_string(), "VmRSS:")
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.data);
    }
}

struct Tally {
    latencies_us: Vec<u32>,
    errors: u64,
}

/// `concurrency` clients sending `send` back to back for `seconds`.
async fn hammer<F, Fut>(concurrency: usize, seconds: u64, want: u16, send: F) -> (Tally, f64)
where
    F: Fn() -> Fut + Send + Sync + 'static,
    Fut: std::future::Future<Output = Result<reqwest::Response, reqwest::Error>> + Send,
{
    let send = Arc::new(send);
    let t0 = Instant::now();
    let end = t0 + Duration::from_secs(seconds);
    let mut tasks = Vec::new();
    for _ in 0..concurrency {
        let send = send.clone();
        tasks.push(tokio::spawn(async move {
            let mut t = Tally {
                latencies_us: Vec::new(),
                errors: 0,
            };
            while Instant::now() < end {
                let s = Instant::now();
                let ok = match send().await {
                    Ok(r) => r.status().as_u16() == want && r.bytes().await.is_ok(),
                    Err(_) => false,
                };
                t.latencies_us.push(s.elapsed().as_micros() as u32);
                if !ok {
                    t.errors += 1;
                }
            }
            t
        }));
    }
    let mut all = Tally {
        latencies_us: Vec::new(),
        errors: 0,
    };
    for task in tasks {
        let t = task.await.unwrap();
        all.latencies_us.extend(t.latencies_us);
        all.errors += t.errors;
    }
    (all, t0.elapsed().as_secs_f64())
}

fn row(store: &str, what: &str, clients: usize, t: &mut Tally, secs: f64, rss: (f64, f64)) {
    t.latencies_us.sort_unstable();
    let n = t.latencies_us.len();
    let q = |p: f64| t.latencies_us[((n as f64 * p) as usize).min(n - 1)] as f64 / 1000.0;
    println!(
        "| {store} | {what} | {secs:.0} | {} | {n} | {} | {:.0} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} |",
        clients,
        t.errors,
        n as f64 / secs,
        q(0.5),
        q(0.99),
        q(1.0),
        rss.0,
        rss.1
    );
}

async fn health(c: &reqwest::Client, s: &Server) -> Value {
    c.get(format!("{}/health", s.base))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap()
}

#[tokio::main]
async fn main() {
    let o = options();
    let pg = o
        .stores
        .iter()
        .any(|s| s == "postgres")
        .then(|| served::postgres::Postgres::start_durable("load"));
    let mut claims = Vec::new();
    let mut events = Vec::new();
    println!(
        "| store | phase | s | clients | requests | errors | requests/s | p50 ms | p99 ms | max ms | RSS before MiB | RSS after MiB |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for store in &o.stores {
        let address = match store.as_str() {
            "postgres" => pg.as_ref().unwrap().url(),
            _ => "sqlite".to_string(),
        };
        let s = Server::start(&o.bin, &address);
        if let Some(c) = http_phases(&o, store, &s).await {
            claims.push((store.clone(), c));
        }
        drop(s);
        if o.only.as_deref().is_none_or(|x| x == "events") {
            events.push((store.clone(), event_throughput(&address)));
        }
    }
    if !claims.is_empty() {
        println!("\n| store | claim latency p50 ms | p99 ms | max ms | jobs |");
        println!("|---|---|---|---|---|");
        for (store, mut ms) in claims {
            ms.sort_unstable();
            let n = ms.len();
            println!(
                "| {store} | {} | {} | {} | {n} |",
                ms[n / 2],
                ms[(n * 99 / 100).min(n - 1)],
                ms[n - 1]
            );
        }
    }
    if !events.is_empty() {
        println!("\n| store | events/s, one writer | events/s, four writers on four jobs |");
        println!("|---|---|---|");
        for (store, (one, four)) in events {
            println!("| {store} | {one:.0} | {four:.0} |");
        }
    }
}

/// `GET /health` probed every 20 ms for `--seconds` while 100 SSE clients
/// replay a finished job's long log back to back and a job runs: the
/// service's promise that health answers in tens of milliseconds under
/// streaming load (target: p99 under 50 ms). Replays that come back short
/// count as errors.
async fn health_under_replay(o: &Options, store: &str, s: &Server) {
    let c = reqwest::Client::new();
    let submit = |body: &'static str| {
        let c = c.clone();
        let url = format!("{}/jobs", s.base);
        async move {
            let r = c
                .post(url)
                .header("content-type", "application/json")
                .body(body)
                .send()
                .await
                .unwrap();
            r.json::<Value>().await.unwrap()["id"]
                .as_str()
                .unwrap()
                .to_string()
        }
    };
    // one progress event per drying step
    let id = submit(REPLAYED).await;
    let url = format!("{}/jobs/{id}/events", s.base);
    let n_events = served::follow(&c, &url, None, usize::MAX).await.len();
    let _running = submit(RUNNING).await;
    let end = Instant::now() + Duration::from_secs(o.seconds);
    let short = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut clients = Vec::new();
    for _ in 0..100 {
        let (c, url, short) = (reqwest::Client::new(), url.clone(), short.clone());
        clients.push(tokio::spawn(async move {
            while Instant::now() < end {
                if served::follow(&c, &url, None, usize::MAX).await.len() != n_events {
                    short.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
            }
        }));
    }
    let before = s.rss_mib();
    // the probe on its own thread and runtime: the replayers' parsing in this
    // process does not delay it
    let health = format!("{}/health", s.base);
    let t0 = Instant::now();
    let mut tally = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async move {
            let probe = reqwest::Client::new();
            let mut t = Tally {
                latencies_us: Vec::new(),
                errors: 0,
            };
            while Instant::now() < end {
                let start = Instant::now();
                let ok = matches!(probe.get(&health).send().await, Ok(r) if r.status() == 200);
                t.latencies_us.push(start.elapsed().as_micros() as u32);
                t.errors += u64::from(!ok);
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            t
        })
    })
    .join()
    .unwrap();
    let secs = t0.elapsed().as_secs_f64();
    for client in clients {
        client.await.unwrap();
    }
    tally.errors += short.load(std::sync::atomic::Ordering::Relaxed);
    let after = s.rss_mib();
    let what = format!("GET /health while 100 clients replay {n_events} events");
    row(store, &what, 1, &mut tally, secs, (before, after));
}

/// 200 small jobs one after another on the idle server: for each, the time
/// from its creation to its claim (the store's millisecond times).
async fn claim_latency(s: &Server) -> Vec<i64> {
    let c = reqwest::Client::new();
    let mut out = Vec::new();
    for _ in 0..200 {
        let r = c
            .post(format!("{}/jobs", s.base))
            .header("content-type", "application/json")
            .body(JOB)
            .send()
            .await
            .unwrap();
        let id = r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        let url = format!("{}/jobs/{id}/events", s.base);
        served::follow(&c, &url, None, usize::MAX).await;
        let j: Value = c
            .get(format!("{}/jobs/{id}", s.base))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let t = |k: &str| {
            chrono::DateTime::parse_from_rfc3339(j[k].as_str().unwrap())
                .unwrap()
                .timestamp_millis()
        };
        out.push(t("started_at") - t("created_at"));
    }
    out
}

/// The store's own event appends per second (no HTTP): 20 000 `progress`
/// events of one running job by one writer, then 5 000 on each of four jobs
/// by four writers at once.
fn event_throughput(address: &str) -> (f64, f64) {
    use msm::service::store::{EventKind, JobRecord, JobStore, PgStore, SqliteStore};
    let dir = std::env::temp_dir().join(format!("msm-load-events-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let store: Arc<dyn JobStore> = if address == "sqlite" {
        Arc::new(SqliteStore::open(&dir.join("msm.db")).unwrap())
    } else {
        Arc::new(PgStore::open(address, Duration::from_secs(30)).unwrap())
    };
    let data = r#"{"stage":"solve","stage_fraction":0.5,"fraction":0.5,"eta_seconds":1.0}"#;
    let running = |n: usize| -> Vec<String> {
        (0..n)
            .map(|i| {
                let id = format!(
                    "bench-{}-{i}-{}",
                    std::process::id(),
                    msm::service::now_ms()
                );
                store
                    .insert(&JobRecord::queued(
                        id.clone(),
                        None,
                        JOB.into(),
                        None,
                        None,
                        None,
                    ))
                    .unwrap();
                store.claim(&id, msm::service::now_ms()).unwrap().unwrap();
                id
            })
            .collect()
    };
    let one = running(1);
    let t = Instant::now();
    for _ in 0..20_000 {
        store
            .append_event(&one[0], EventKind::Progress, data)
            .unwrap();
    }
    let single = 20_000.0 / t.elapsed().as_secs_f64();
    let four = running(4);
    let t = Instant::now();
    std::thread::scope(|sc| {
        for id in &four {
            let store = store.clone();
            sc.spawn(move || {
                for _ in 0..5_000 {
                    store.append_event(id, EventKind::Progress, data).unwrap();
                }
            });
        }
    });
    let parallel = 20_000.0 / t.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    (single, parallel)
}

/// The GET phase, the claim latency (on the idle server) and the POST phase,
/// on one server; returns the claim latencies if they were measured.
async fn http_phases(o: &Options, store: &str, s: &Server) -> Option<Vec<i64>> {
    let c = reqwest::Client::builder()
        .pool_max_idle_per_host(o.concurrency)
        .build()
        .unwrap();
    let run = |phase: &str| o.only.as_deref().is_none_or(|x| x == phase);
    if run("health") {
        health_under_replay(o, store, s).await;
    }
    if run("get") {
        let r = c
            .post(format!("{}/jobs", s.base))
            .header("content-type", "application/json")
            .body(JOB)
            .send()
            .await
            .unwrap();
        let id = r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        let url = format!("{}/jobs/{id}", s.base);
        while c
            .get(&url)
            .send()
            .await
            .unwrap()
            .json::<Value>()
            .await
            .unwrap()["status"]
            != "succeeded"
        {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let before = s.rss_mib();
        let client = c.clone();
        let (mut t, secs) = hammer(o.concurrency, o.seconds, 200, move || {
            client.get(&url).send()
        })
        .await;
        row(
            store,
            "GET /jobs/{id}",
            o.concurrency,
            &mut t,
            secs,
            (before, s.rss_mib()),
        );
    }
    let claims = if run("claim") {
        Some(claim_latency(s).await)
    } else {
        None
    };
    if run("post") {
        let before = s.rss_mib();
        let client = c.clone();
        let url = format!("{}/jobs", s.base);
        let (mut t, secs) = hammer(o.concurrency, o.seconds, 202, move || {
            client
                .post(&url)
                .header("content-type", "application/json")
                .body(JOB)
                .send()
        })
        .await;
        let after = s.rss_mib();
        row(
            store,
            "POST /jobs",
            o.concurrency,
            &mut t,
            secs,
            (before, after),
        );
        let h = health(&c, s).await;
        println!(
            "\nAfter the POST phase: {} jobs still queued (one worker runs them).",
            h["queue_depth"]
        );
    }
    claims
}
