//! Faults against the real server process: kill -9 during a job until its
//! attempts are used up, a second server on the same data directory, a job
//! past `--max-job-seconds`, and /health while many SSE clients replay; a
//! full or read-only disk (`faults/disk.rs`).

mod common;
#[path = "faults/disk.rs"]
mod disk;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

fn error_code(job: &serde_json::Value) -> &str {
    job["error"]["code"].as_str().unwrap_or("")
}

#[tokio::test]
async fn three_kills_during_one_job_exhaust_its_attempts_and_others_proceed() {
    let dir = data_dir("attempts");
    let c = reqwest::Client::new();
    let mut s = Server::start(&dir, &["--workers", "1"]);
    let (_, long) = post(&c, &s, &long_job()).await;
    let id = long["id"].as_str().unwrap().to_string();
    let (_, short) = post(&c, &s, &example("bar-s18.json")).await;
    let short_id = short["id"].as_str().unwrap().to_string();
    for attempt in 1..=3 {
        let j = wait_status(&c, &s, &id, "running", 60).await;
        assert_eq!(j["attempts"], attempt);
        s.kill();
        s = Server::start(&dir, &["--workers", "1"]);
    }
    // the fourth start does not run it again
    let j = wait_status(&c, &s, &id, "failed", 10).await;
    assert_eq!(error_code(&j), "attempts_exhausted", "{j}");
    assert_eq!(j["attempts"], 3);
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    assert_eq!(ending(&events, "failed").event, "error");
    // three runs were started, and the interrupted ones' progress is gone
    let runs = events
        .iter()
        .filter(|e| e.event == "status" && e.data["status"] == "running")
        .count();
    assert_eq!(runs, 3);
    assert!(events.iter().all(|e| e.event != "progress"));
    // the other job and a new one still succeed
    wait_status(&c, &s, &short_id, "succeeded", 60).await;
    let (code, next) = post(&c, &s, &example("bar-s18.json")).await;
    assert_eq!(code, 202);
    wait_status(&c, &s, next["id"].as_str().unwrap(), "succeeded", 60).await;
    assert_eq!(status(&c, &s.url("/health")).await, 200);
}

#[tokio::test]
async fn a_second_server_on_the_same_data_is_refused() {
    let dir = data_dir("lock");
    let c = reqwest::Client::new();
    let s = Server::start(&dir, &["--workers", "1"]);
    let (_, long) = post(&c, &s, &long_job()).await;
    let id = long["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &id, "running", 60).await;
    let out = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["serve", "--port", "0", "--data"])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("msm.lock"), "{err}");
    // the first server was not disturbed: the job finishes with intact events
    let job = wait_status(&c, &s, &id, "succeeded", 120).await;
    assert_eq!(job["attempts"], 1);
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    assert_eq!(ending(&events, "succeeded").data, job["result"]);
    assert!(events.windows(2).all(|w| w[1].id == w[0].id + 1));
    let running = events
        .iter()
        .filter(|e| e.event == "status" && e.data["status"] == "running")
        .count();
    assert_eq!(running, 1);
}

#[tokio::test]
async fn a_job_past_max_job_seconds_fails_with_timeout() {
    let dir = data_dir("timeout");
    let c = reqwest::Client::new();
    let s = Server::start(&dir, &["--workers", "1", "--max-job-seconds", "1"]);
    // the clock starts before the POST: the job may start before its 202
    // reaches the client
    let t = Instant::now();
    let (_, long) = post(&c, &s, &long_job()).await;
    let id = long["id"].as_str().unwrap().to_string();
    let j = wait_status(&c, &s, &id, "failed", 30).await;
    assert_eq!(error_code(&j), "timeout", "{j}");
    assert!(t.elapsed() >= Duration::from_secs(1), "{:?}", t.elapsed());
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    assert_eq!(ending(&events, "failed").data["error"]["code"], "timeout");
    // the worker is free again
    let (_, next) = post(&c, &s, &example("bar-s18.json")).await;
    wait_status(&c, &s, next["id"].as_str().unwrap(), "succeeded", 30).await;
}

/// /health keeps answering 200 while 100 SSE clients replay a finished job's
/// log and a job runs, and every replay is complete. How fast it answers
/// (tens of milliseconds) is a figure of `cargo bench --bench load -- --only
/// health`, not of this test: here each probe only has to come back within
/// two seconds, far above any scheduling hiccup of a loaded machine, far
/// below a health check's timeout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_answers_while_a_hundred_clients_replay() {
    let dir = data_dir("health");
    let c = reqwest::Client::new();
    let s = Server::start(&dir, &["--workers", "1"]);
    // a log with many events: a drying job, one progress event per step
    let drying = serde_json::json!({"name": "log", "network": {"kind": "cubic", "spacing": 1.0},
        "shape": {"kind": "cylinder", "radius": 5, "height": 3},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "drying", "steps": 40, "depth": 1.0, "threshold_spread": 0.2}]});
    let (code, b) = post(&c, &s, &drying.to_string()).await;
    assert_eq!(code, 202, "{b}");
    let id = b["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &id, "succeeded", 120).await;
    let url = s.url(&format!("/jobs/{id}/events"));
    let n_events = follow(&c, &url, None, usize::MAX).await.len();
    assert!(n_events > 40, "{n_events}");
    // a job running meanwhile
    let (_, long) = post(&c, &s, &long_job()).await;
    let long_id = long["id"].as_str().unwrap().to_string();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut clients = Vec::new();
    for _ in 0..100 {
        let (c, url, stop) = (reqwest::Client::new(), url.clone(), stop.clone());
        clients.push(tokio::spawn(async move {
            let mut replays = 0;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                assert_eq!(follow(&c, &url, None, usize::MAX).await.len(), n_events);
                replays += 1;
            }
            replays
        }));
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    // the probe runs on its own thread and runtime, so the 100 clients' parsing
    // in this process does not delay it
    let health = s.url("/health");
    let times = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async move {
            let probe = reqwest::Client::new();
            let mut times = Vec::new();
            for _ in 0..40 {
                let t = Instant::now();
                assert_eq!(status(&probe, &health).await, 200);
                times.push(t.elapsed());
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            times
        })
    })
    .join()
    .unwrap();
    let mut times = times;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let mut replays = 0;
    for cl in clients {
        replays += cl.await.unwrap();
    }
    times.sort();
    let p95 = times[times.len() * 95 / 100 - 1];
    eprintln!(
        "health: median {:?}, p95 {p95:?}, max {:?}; {replays} replays of {n_events} events",
        times[times.len() / 2],
        times[times.len() - 1]
    );
    assert!(replays >= 100, "{replays}");
    assert!(times[times.len() - 1] < Duration::from_secs(2), "{times:?}");
    let j = status(&c, &s.url(&format!("/jobs/{long_id}"))).await;
    assert_eq!(j, 200);
}

#[tokio::test]
async fn cancel_then_sigterm_ends_canceled_not_requeued() {
    let dir = data_dir("cancel-term");
    let c = reqwest::Client::new();
    let mut s = Server::start(&dir, &["--workers", "1", "--grace-seconds", "0"]);
    let (_, long) = post(&c, &s, &long_job()).await;
    let id = long["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &id, "running", 60).await;
    let r = c
        .post(s.url(&format!("/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    s.terminate().await;
    drop(s);
    let s = Server::start(&dir, &["--workers", "1"]);
    let j = wait_status(&c, &s, &id, "canceled", 5).await;
    assert_eq!(j["attempts"], 1);
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    ending(&events, "canceled");
    assert!(
        events
            .iter()
            .all(|e| e.data["status"] != "queued" || e.id == 1),
        "{events:?}"
    );
}

#[tokio::test]
async fn a_restart_with_tighter_limits_keeps_the_jobs_it_cannot_take_queued_and_says_why() {
    let dir = data_dir("readmit");
    let c = reqwest::Client::new();
    let s = Server::start(&dir, &["--workers", "1"]);
    let (_, long) = post(&c, &s, &long_job()).await;
    let (_, queued) = post(&c, &s, &example("bar-s18.json")).await;
    let long_id = long["id"].as_str().unwrap().to_string();
    let queued_id = queued["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &long_id, "running", 60).await;
    s.kill();
    // admitted once, by the first server's limits: a server whose limits are
    // lower keeps them queued, never fails them, and says what they need
    let s = Server::start(&dir, &["--workers", "1", "--max-nodes", "100"]);
    let tiny = serde_json::json!({"network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5},
        "shape": {"kind": "box", "size": [2, 1, 1]}, "material": {"youngs_modulus": 10},
        "scenes": [{"kind": "moduli"}]});
    let (code, b) = post(&c, &s, &tiny.to_string()).await;
    assert_eq!(code, 202, "{b}");
    wait_status(&c, &s, b["id"].as_str().unwrap(), "succeeded", 30).await;
    for id in [&long_id, &queued_id] {
        let j = get_json(&c, &s.url(&format!("/jobs/{id}"))).await;
        assert_eq!(j["status"], "queued", "{j}");
        let w = &j["waiting"];
        assert!(w["needs"]["max_nodes"].as_f64().unwrap() > 100.0, "{j}");
        assert!(w["reason"].as_str().unwrap().contains("max_nodes"), "{j}");
    }
    assert_eq!(status(&c, &s.url("/health")).await, 200);
    s.kill();
    // limits that fit: both run, the plans admitted at their POST
    let s = Server::start(&dir, &["--workers", "1"]);
    for id in [&long_id, &queued_id] {
        let j = wait_status(&c, &s, id, "succeeded", 300).await;
        assert!(j.get("waiting").is_none(), "{j}");
    }
}
