//! Service load: the release `msm serve` on 127.0.0.1 under a Rust load
//! generator, printed as a markdown table. Two phases of `--seconds` each (60 by
//! default): `GET /jobs/{id}` of a finished job, then durable `POST /jobs` of a
//! small moduli-only job (the server's queue is made big enough to accept them
//! all). Every answer other than 200 / 202 counts as an error. The server's
//! resident memory is read from /proc before and after each phase.
//!
//! `cargo bench --bench load` (options after `--`: `--seconds N`,
//! `--concurrency C`, `--bin PATH` to load another build of `msm`, `--only get`
//! or `--only post`).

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

struct Options {
    seconds: u64,
    concurrency: usize,
    bin: String,
    only: Option<String>,
}

fn options() -> Options {
    let mut o = Options {
        seconds: 60,
        concurrency: 16,
        bin: env!("CARGO_BIN_EXE_msm").to_string(),
        only: None,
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
    fn start(bin: &str) -> Server {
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

fn row(what: &str, o: &Options, t: &mut Tally, secs: f64, rss: (f64, f64)) {
    t.latencies_us.sort_unstable();
    let n = t.latencies_us.len();
    let q = |p: f64| t.latencies_us[((n as f64 * p) as usize).min(n - 1)] as f64 / 1000.0;
    println!(
        "| {what} | {secs:.0} | {} | {n} | {} | {:.0} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} |",
        o.concurrency,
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
    let s = Server::start(&o.bin);
    let c = reqwest::Client::builder()
        .pool_max_idle_per_host(o.concurrency)
        .build()
        .unwrap();
    println!(
        "| phase | s | clients | requests | errors | requests/s | p50 ms | p99 ms | max ms | RSS before MiB | RSS after MiB |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let run = |phase: &str| o.only.as_deref().is_none_or(|x| x == phase);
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
        row("GET /jobs/{id}", &o, &mut t, secs, (before, s.rss_mib()));
    }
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
        row("POST /jobs", &o, &mut t, secs, (before, after));
        let h = health(&c, &s).await;
        println!(
            "\nAfter the POST phase: {} jobs still queued (one worker runs them).",
            h["queue_depth"]
        );
    }
}
