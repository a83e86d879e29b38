//! Several `msm serve` instances on one real PostgreSQL (`--store postgres://`):
//! a shared queue of 60 jobs, an instance killed with SIGKILL mid-job, event
//! streams across instances with resume, a cancel across instances,
//! migrations run by instances starting together, and a sweep of twelve
//! children spread over three instances. Each test starts its own
//! database (tests/common/postgres.rs).

mod common;

use std::collections::{HashMap, HashSet};
use std::time::{Duration, Instant};

use common::postgres::Postgres;
use common::*;
use serde_json::{json, Value};

/// `n` instances on the database, one data directory each, one shared
/// artifact directory.
fn instances(pg: &Postgres, name: &str, n: usize, extra: &[&str]) -> Vec<Server> {
    let shared = data_dir(&format!("{name}-artifacts"));
    let mut args = vec![
        "--store".to_string(),
        pg.url(),
        "--artifacts-dir".into(),
        shared.to_str().unwrap().into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    (0..n)
        .map(|i| Server::start(&data_dir(&format!("{name}-{i}")), &args))
        .collect()
}

/// A job of about a second here (a 60 000-node random network's moduli).
fn mid_job(seed: u64) -> String {
    json!({"name": format!("mid-{seed}"), "network": {"kind": "random", "min_distance": 0.8,
        "max_distance": 1.5, "nodes": 60000, "seed": seed},
        "shape": {"kind": "box", "size": [45, 35, 35]},
        "material": {"youngs_modulus": 100}, "scenes": [{"kind": "moduli"}]})
    .to_string()
}

/// The instance (its `owner` name in the database) each job ran on.
async fn owners(pg: &Postgres) -> HashMap<String, String> {
    let c = pg.client().await;
    c.query("SELECT id, COALESCE(owner, '') FROM jobs", &[])
        .await
        .unwrap()
        .iter()
        .map(|r| (r.get(0), r.get(1)))
        .collect()
}

/// A log in which attempts never overlap: every `running` status event
/// follows a `queued` one (no second run starts before the first was taken
/// back), the progress left is one attempt's, and exactly one terminal
/// status event ends it.
fn one_run_at_a_time(events: &[Sse]) {
    let mut queued = false;
    for e in events {
        if e.event == "status" {
            match e.data["status"].as_str().unwrap() {
                "queued" => queued = true,
                "running" => {
                    assert!(queued, "a run started without being queued: {events:?}");
                    queued = false;
                }
                _ => {}
            }
        }
    }
    assert_eq!(terminal_count(events), 1, "{events:?}");
    // an interrupted attempt's progress was dropped: all of it follows the
    // last start
    let last_start = events
        .iter()
        .rposition(|e| e.event == "status" && e.data["status"] == "running");
    if let Some(p) = events.iter().position(|e| e.event == "progress") {
        assert!(last_start.is_some_and(|s| s < p), "{events:?}");
    }
    let ids: Vec<u64> = events.iter().map(|e| e.id).collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
}

#[tokio::test]
async fn three_instances_share_one_queue_of_sixty_jobs() {
    let pg = Postgres::start("sixty");
    let servers = instances(&pg, "sixty", 3, &["--workers", "2", "--queue", "100"]);
    let c = reqwest::Client::new();
    let body = example("cantilever.json");
    let mut ids = Vec::new();
    for i in 0..60 {
        let (code, j) = post(&c, &servers[i % 3], &body).await;
        assert_eq!(code, 202, "{j}");
        ids.push(j["id"].as_str().unwrap().to_string());
    }
    for (i, id) in ids.iter().enumerate() {
        // any instance answers for any job
        let j = wait_status(&c, &servers[(i + 1) % 3], id, "succeeded", 300).await;
        assert_eq!(j["attempts"], 1, "{j}");
    }
    // every instance ran some, and each job's log is one run's
    let by = owners(&pg).await;
    let ran: HashSet<&String> = ids.iter().map(|id| &by[id]).collect();
    assert_eq!(ran.len(), 3, "the jobs ran on {ran:?}");
    for (i, id) in ids.iter().enumerate().step_by(7) {
        let events = follow(
            &c,
            &servers[i % 3].url(&format!("/jobs/{id}/events")),
            None,
            usize::MAX,
        )
        .await;
        one_run_at_a_time(&events);
        assert_eq!(ending(&events, "succeeded").event, "result");
    }
    // the list is the shared one
    let list = get_json(&c, &servers[2].url("/jobs?status=succeeded&limit=100")).await;
    assert_eq!(list["total"], 60, "{list}");
    // artifacts written by one instance are served by every other
    let id = &ids[0];
    let done = get_json(&c, &servers[0].url(&format!("/jobs/{id}"))).await;
    let name = done["result"]["artifacts"][0]["name"]
        .as_str()
        .expect("a profile")
        .to_string();
    for s in &servers {
        let url = s.url(&format!("/jobs/{id}/artifacts/{name}"));
        assert_eq!(status(&c, &url).await, 200, "{url}");
    }
}

#[tokio::test]
async fn a_killed_instance_has_its_jobs_run_again_elsewhere_exactly_once() {
    let pg = Postgres::start("kill");
    let mut servers = instances(&pg, "kill", 3, &["--workers", "1", "--lease-seconds", "4"]);
    let c = reqwest::Client::new();
    let mut ids = Vec::new();
    for i in 0..9 {
        let (code, j) = post(&c, &servers[i % 3], &mid_job(i as u64 + 1)).await;
        assert_eq!(code, 202, "{j}");
        ids.push(j["id"].as_str().unwrap().to_string());
    }
    // wait until the first instance runs a job, then kill it
    let victim = servers.remove(0);
    let prefix = format!("{}-", victim.child.id());
    let db = pg.client().await;
    let deadline = Instant::now() + Duration::from_secs(120);
    let running = "SELECT id FROM jobs WHERE status = 'running' AND starts_with(owner, $1)";
    while db.query(running, &[&prefix]).await.unwrap().is_empty() {
        assert!(
            Instant::now() < deadline,
            "the first instance never ran a job"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    victim.kill();
    // the job it was running when it died (its lease has not run out yet;
    // none if that job ended just before the kill)
    let rows = db.query(running, &[&prefix]).await.unwrap();
    assert!(rows.len() <= 1, "one worker");
    let taken: String = rows.first().map(|r| r.get(0)).unwrap_or_default();
    // every job ends succeeded once, the killed one on a second attempt
    for id in &ids {
        let j = wait_status(&c, &servers[0], id, "succeeded", 300).await;
        let want = if *id == taken { 2 } else { 1 };
        assert_eq!(j["attempts"], want, "{j}");
        let events = follow(
            &c,
            &servers[1].url(&format!("/jobs/{id}/events")),
            None,
            usize::MAX,
        )
        .await;
        one_run_at_a_time(&events);
        assert_eq!(ending(&events, "succeeded").event, "result");
        if *id == taken {
            let requeued = events
                .iter()
                .filter(|e| e.event == "status" && e.data["status"] == "queued")
                .count();
            assert_eq!(requeued, 2, "{events:?}");
        }
    }
    let by = owners(&pg).await;
    if !taken.is_empty() {
        assert!(!by[&taken].starts_with(&prefix), "{by:?}");
    }
    for s in &servers {
        assert_eq!(status(&c, &s.url("/health")).await, 200);
    }
}

#[tokio::test]
async fn an_event_stream_from_another_instance_resumes_on_a_third() {
    let pg = Postgres::start("sse");
    let servers = instances(&pg, "sse", 3, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let (code, j) = post(&c, &servers[0], &long_job()).await;
    assert_eq!(code, 202, "{j}");
    let id = j["id"].as_str().unwrap().to_string();
    wait_status(&c, &servers[0], &id, "running", 60).await;
    let by = owners(&pg).await;
    let runner = servers
        .iter()
        .position(|s| by[&id].starts_with(&format!("{}-", s.child.id())))
        .expect("one of them runs it");
    let others: Vec<&Server> = (0..3)
        .filter(|&i| i != runner)
        .map(|i| &servers[i])
        .collect();
    let path = format!("/jobs/{id}/events");
    // three events from one instance that does not run it, then the
    // connection is dropped; the rest from the other one
    let head = follow(&c, &others[0].url(&path), None, 3).await;
    assert_eq!(head.len(), 3);
    let rest = follow(&c, &others[1].url(&path), Some(head[2].id), usize::MAX).await;
    let mut joined = head.clone();
    joined.extend(rest);
    ending(&joined, "succeeded");
    // exactly the whole log, read again from the start
    let whole = follow(&c, &servers[runner].url(&path), None, usize::MAX).await;
    assert_eq!(joined, whole);
    assert!(whole.iter().any(|e| e.event == "progress"), "{whole:?}");
    one_run_at_a_time(&whole);
}

#[tokio::test]
async fn a_cancel_on_one_instance_stops_a_job_running_on_another() {
    let pg = Postgres::start("cancel");
    let servers = instances(&pg, "cancel", 2, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let (code, j) = post(&c, &servers[0], &long_job()).await;
    assert_eq!(code, 202, "{j}");
    let id = j["id"].as_str().unwrap().to_string();
    wait_status(&c, &servers[0], &id, "running", 60).await;
    let by = owners(&pg).await;
    // cancel on the instance that does not run it
    let runner = servers
        .iter()
        .position(|s| by[&id].starts_with(&format!("{}-", s.child.id())))
        .expect("one of them runs it");
    let other = &servers[1 - runner];
    let r = c
        .post(other.url(&format!("/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    let t = Instant::now();
    wait_status(&c, other, &id, "canceled", 30).await;
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    let events = follow(
        &c,
        &other.url(&format!("/jobs/{id}/events")),
        None,
        usize::MAX,
    )
    .await;
    ending(&events, "canceled");
}

#[tokio::test]
async fn a_stopped_instance_hands_its_running_job_to_another() {
    let pg = Postgres::start("term");
    let mut servers = instances(&pg, "term", 2, &["--workers", "1", "--grace-seconds", "1"]);
    let c = reqwest::Client::new();
    let (code, j) = post(&c, &servers[0], &long_job()).await;
    assert_eq!(code, 202, "{j}");
    let id = j["id"].as_str().unwrap().to_string();
    wait_status(&c, &servers[0], &id, "running", 60).await;
    let by = owners(&pg).await;
    let runner = servers
        .iter()
        .position(|s| by[&id].starts_with(&format!("{}-", s.child.id())))
        .expect("one of them runs it");
    let mut stopped = servers.remove(runner);
    // SIGTERM: past its grace the job goes back to the queue, its attempt
    // refunded, and the other instance runs it at once (no lease to wait for)
    let st = stopped.terminate().await;
    assert!(st.success(), "{st:?}");
    let j = wait_status(&c, &servers[0], &id, "succeeded", 120).await;
    assert_eq!(j["attempts"], 1, "{j}");
    let events = follow(
        &c,
        &servers[0].url(&format!("/jobs/{id}/events")),
        None,
        usize::MAX,
    )
    .await;
    one_run_at_a_time(&events);
    let runs = events
        .iter()
        .filter(|e| e.event == "status" && e.data["status"] == "running")
        .count();
    assert_eq!(runs, 2, "{events:?}");
    assert!(!owners(&pg).await[&id].starts_with(&format!("{}-", stopped.child.id())));
}

#[tokio::test]
async fn an_instance_that_stalls_past_its_lease_gives_the_job_up() {
    let pg = Postgres::start("stall");
    let servers = instances(&pg, "stall", 2, &["--workers", "1", "--lease-seconds", "2"]);
    let c = reqwest::Client::new();
    let (code, j) = post(&c, &servers[0], &long_job()).await;
    assert_eq!(code, 202, "{j}");
    let id = j["id"].as_str().unwrap().to_string();
    wait_status(&c, &servers[0], &id, "running", 60).await;
    let by = owners(&pg).await;
    let runner = servers
        .iter()
        .position(|s| by[&id].starts_with(&format!("{}-", s.child.id())))
        .expect("one of them runs it");
    let (stalled, other) = (&servers[runner], &servers[1 - runner]);
    let pid = stalled.child.id().to_string();
    // frozen past its lease: the other instance takes the job back and runs it
    let signal = |s: &str| {
        assert!(std::process::Command::new("kill")
            .args([s, &pid])
            .status()
            .unwrap()
            .success())
    };
    signal("-STOP");
    let deadline = Instant::now() + Duration::from_secs(60);
    while !owners(&pg).await[&id].starts_with(&format!("{}-", other.child.id())) {
        assert!(Instant::now() < deadline, "the job was not taken back");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    // thawed, the first run finds its lease gone and writes nothing more
    signal("-CONT");
    let j = wait_status(&c, other, &id, "succeeded", 120).await;
    assert_eq!(j["attempts"], 2, "{j}");
    let events = follow(
        &c,
        &other.url(&format!("/jobs/{id}/events")),
        None,
        usize::MAX,
    )
    .await;
    one_run_at_a_time(&events);
    assert_eq!(ending(&events, "succeeded").event, "result");
    assert!(owners(&pg).await[&id].starts_with(&format!("{}-", other.child.id())));
    // both instances stay healthy
    for s in &servers {
        assert_eq!(status(&c, &s.url("/health")).await, 200);
    }
}

#[tokio::test]
async fn instances_starting_together_migrate_the_schema_once() {
    let pg = Postgres::start("migrate");
    let shared = data_dir("migrate-artifacts");
    let url = pg.url();
    let args = [
        "--store",
        url.as_str(),
        "--artifacts-dir",
        shared.to_str().unwrap(),
    ];
    let children: Vec<_> = (0..3)
        .map(|i| Server::spawn(&data_dir(&format!("migrate-{i}")), &args, &[]))
        .collect();
    let servers: Vec<Server> = children.into_iter().map(Server::listening).collect();
    let db = pg.client().await;
    let rows = db
        .query("SELECT version FROM msm_migrations ORDER BY version", &[])
        .await
        .unwrap();
    let versions: Vec<i32> = rows.iter().map(|r| r.get(0)).collect();
    // each version once (1: jobs and events, 2: sweeps, 3: plans, instances,
    // 4: inputs)
    assert_eq!(versions, vec![1, 2, 3, 4]);
    // and the schema works from each
    let c = reqwest::Client::new();
    for s in &servers {
        let (code, j) = post(&c, s, &example("cantilever.json")).await;
        assert_eq!(code, 202, "{j}");
        wait_status(&c, s, j["id"].as_str().unwrap(), "succeeded", 120).await;
    }
    // a restart finds the schema current
    drop(servers);
    let s = Server::start(&data_dir("migrate-again"), &args);
    let list: Value = get_json(&c, &s.url("/jobs")).await;
    assert_eq!(list["total"], 3, "{list}");
}

#[tokio::test]
async fn a_sweep_of_twelve_children_spreads_over_the_instances() {
    let pg = Postgres::start("sweep");
    let servers = instances(&pg, "sweep", 3, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let template: Value = serde_json::from_str(&mid_job(1)).unwrap();
    let body = json!({"name": "spread", "template": template, "parameters": {
        "network.max_distance": [1.3, 1.5, 1.7], "network.seed": {"from": 1, "to": 4, "step": 1}}});
    let key = Some("spread-1");
    let (code, _, acc) = post_sweep(&c, &servers[0], &body, key).await;
    assert_eq!(code, 202, "{acc}");
    // the same key on another instance answers the same sweep
    let (code, h, again) = post_sweep(&c, &servers[2], &body, key).await;
    assert_eq!(code, 202);
    assert_eq!(h["idempotent-replayed"], "true");
    assert_eq!(again, acc);
    let id = acc["id"].as_str().unwrap().to_string();
    let jobs = sweep_jobs(&acc);
    assert_eq!(jobs.len(), 12);
    // one stream of all twelve, from an instance that did not take the POST
    let events = follow(
        &c,
        &servers[1].url(&format!("/sweeps/{id}/events")),
        None,
        100_000,
    )
    .await;
    let last = events.last().unwrap();
    assert_eq!(
        (last.event.as_str(), &last.data),
        ("sweep", &json!({"status": "succeeded"}))
    );
    for job in &jobs {
        let ends = events
            .iter()
            .filter(|e| {
                e.data["job"] == job.as_str()
                    && e.event == "status"
                    && e.data["data"]["status"] == "succeeded"
            })
            .count();
        assert_eq!(ends, 1, "{job}");
    }
    // the children ran on every instance, each once
    let by = owners(&pg).await;
    let ran: HashSet<&String> = jobs.iter().map(|id| &by[id]).collect();
    assert_eq!(ran.len(), 3, "the children ran on {ran:?}");
    // the table is the same from every instance, a row per child with its result
    let mut tables = Vec::new();
    for s in &servers {
        let v = get_json(&c, &s.url(&format!("/sweeps/{id}"))).await;
        assert_eq!(v["status"], "succeeded", "{v}");
        assert_eq!(v["counts"]["succeeded"], 12, "{v}");
        tables.push(v["children"].clone());
    }
    assert!(tables.iter().all(|t| *t == tables[0]));
    for (i, k) in tables[0].as_array().unwrap().iter().enumerate() {
        assert_eq!(k["id"], jobs[i].as_str());
        assert_eq!(k["status"], "succeeded");
        let j = get_json(&c, &servers[2].url(&format!("/jobs/{}", jobs[i]))).await;
        assert_eq!(j["attempts"], 1, "{j}");
        assert_eq!(
            k["results"]["scenes.0.youngs_modulus"],
            j["result"]["scenes"][0]["youngs_modulus"]
        );
    }
    let csv = get_text(&c, &servers[2].url(&format!("/sweeps/{id}/table.csv"))).await;
    assert_eq!(csv.lines().count(), 13, "{csv}");
    let all = get_json(&c, &servers[1].url("/jobs?limit=100")).await;
    assert_eq!(all["total"], 12, "{all}");
}

#[tokio::test]
async fn retention_takes_a_sweep_with_the_last_of_its_children() {
    let pg = Postgres::start("sweep-retention");
    let servers = instances(
        &pg,
        "sweep-retention",
        1,
        &["--workers", "1", "--keep-max", "2"],
    );
    let s = &servers[0];
    let c = reqwest::Client::new();
    let small = example("bar-s18.json");
    let template: Value = serde_json::from_str(&small).unwrap();
    let body = json!({"template": template, "parameters": {"name": ["a", "b"]}});
    let (code, _, acc) = post_sweep(&c, s, &body, None).await;
    assert_eq!(code, 202, "{acc}");
    let id = acc["id"].as_str().unwrap().to_string();
    for (j, name) in sweep_jobs(&acc).iter().zip(["a [0]", "b [1]"]) {
        let done = wait_status(&c, s, j, "succeeded", 60).await;
        assert_eq!(done["name"], name);
    }
    for _ in 0..2 {
        let (code, j) = post(&c, s, &small).await;
        assert_eq!(code, 202, "{j}");
        wait_status(&c, s, j["id"].as_str().unwrap(), "succeeded", 60).await;
    }
    let deadline = Instant::now() + Duration::from_secs(10);
    while status(&c, &s.url(&format!("/sweeps/{id}"))).await != 404 {
        assert!(Instant::now() < deadline, "the sweep outlived its children");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let left: i64 = pg
        .client()
        .await
        .query_one("SELECT COUNT(*) FROM sweep_jobs", &[])
        .await
        .unwrap()
        .get(0);
    assert_eq!(left, 0);
}

/// A cubic block of `side`^3 nodes at spacing 1, measured by its moduli:
/// 36^3 = 46 656 nodes (over 10^4), or 4^3.
fn block(side: u32, name: &str) -> String {
    json!({"name": name, "network": {"kind": "cubic", "spacing": 1},
        "shape": {"kind": "box", "size": [side, side, side]},
        "material": {"youngs_modulus": 100}, "scenes": [{"kind": "moduli"}]})
    .to_string()
}

#[tokio::test]
async fn each_instance_claims_only_the_jobs_its_limits_admit_and_a_job_none_admits_waits() {
    let pg = Postgres::start("limits");
    let shared = data_dir("limits-artifacts");
    let start = |name: &str, max_nodes: &str, workers: &str| {
        Server::start(
            &data_dir(name),
            &[
                "--store",
                &pg.url(),
                "--artifacts-dir",
                shared.to_str().unwrap(),
                "--workers",
                workers,
                "--queue",
                "100",
                "--grace-seconds",
                "1",
                "--max-nodes",
                max_nodes,
            ],
        )
    };
    let mut a = start("limits-a", "1000000", "2");
    let b = start("limits-b", "10000", "2");
    let c = reqwest::Client::new();
    // B refuses a large job itself: its limits decide what it admits
    let (code, j) = post(&c, &b, &block(36, "large")).await;
    assert_eq!(code, 422, "{j}");
    let (mut large, mut small) = (Vec::new(), Vec::new());
    for i in 0..20 {
        let (code, j) = post(&c, &a, &block(36, &format!("large-{i}"))).await;
        assert_eq!(code, 202, "{j}");
        large.push(j["id"].as_str().unwrap().to_string());
        let s = if i % 2 == 0 { &a } else { &b };
        let (code, j) = post(&c, s, &block(4, &format!("small-{i}"))).await;
        assert_eq!(code, 202, "{j}");
        small.push(j["id"].as_str().unwrap().to_string());
    }
    // every job succeeds once: none fails on B for a limit
    for id in large.iter().chain(&small) {
        let j = wait_status(&c, &b, id, "succeeded", 300).await;
        assert_eq!(j["attempts"], 1, "{j}");
    }
    let by = owners(&pg).await;
    let a_prefix = format!("{}-", a.child.id());
    for id in &large {
        assert!(by[id].starts_with(&a_prefix), "{id} ran on {}", by[id]);
    }
    // A stops: what it alone admits waits, and says why; B goes on
    let st = a.terminate().await;
    assert!(st.success(), "{st:?}");
    // A back with one worker: a long job, then three large ones behind it,
    // and A stopped again at once (the long one goes back to the queue)
    let mut a2 = start("limits-a", "1000000", "1");
    let (code, j) = post(&c, &a2, &long_job()).await;
    assert_eq!(code, 202, "{j}");
    let long = j["id"].as_str().unwrap().to_string();
    let mut late = Vec::new();
    for i in 0..3 {
        let (code, j) = post(&c, &a2, &block(36, &format!("late-{i}"))).await;
        assert_eq!(code, 202, "{j}");
        late.push(j["id"].as_str().unwrap().to_string());
    }
    let st = a2.terminate().await;
    assert!(st.success(), "{st:?}");
    for id in &late {
        let j = get_json(&c, &b.url(&format!("/jobs/{id}"))).await;
        assert_eq!(j["status"], "queued", "{j}");
        let w = &j["waiting"];
        // 36^3 nodes: over B's 10^4
        assert_eq!(w["needs"]["max_nodes"], 46656.0, "{j}");
        let reason = w["reason"].as_str().unwrap();
        assert!(reason.contains("max_nodes"), "{j}");
    }
    for i in 0..4 {
        let (code, j) = post(&c, &b, &block(4, &format!("meanwhile-{i}"))).await;
        assert_eq!(code, 202, "{j}");
        wait_status(&c, &b, j["id"].as_str().unwrap(), "succeeded", 60).await;
    }
    for id in late.iter().chain([&long]) {
        let j = get_json(&c, &b.url(&format!("/jobs/{id}"))).await;
        assert_eq!(j["status"], "queued", "B must not take it: {j}");
    }
    // A returns: they run there
    let a3 = start("limits-a", "1000000", "2");
    for id in late.iter().chain([&long]) {
        let j = wait_status(&c, &b, id, "succeeded", 300).await;
        assert!(j.get("waiting").is_none(), "{j}");
    }
    drop(a3);
}

/// How the database goes away in an outage test.
#[derive(Clone, Copy, PartialEq)]
enum Outage {
    /// `pg_ctl stop -m fast`, as an operator would.
    Stop,
    /// SIGKILL to the postmaster and its processes; the start recovers.
    Kill,
}

/// The answer to a POST of `body`: its status, its `Retry-After`, its body.
async fn post_with_headers(
    c: &reqwest::Client,
    s: &Server,
    body: &str,
) -> (u16, Option<String>, Value) {
    let r = c
        .post(s.url("/jobs"))
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .await
        .unwrap();
    let retry = r
        .headers()
        .get("retry-after")
        .map(|v| v.to_str().unwrap().to_string());
    (
        r.status().as_u16(),
        retry,
        r.json().await.unwrap_or(Value::Null),
    )
}

/// Wait until every server's /health answers `want`: the seconds it took.
async fn health_becomes(c: &reqwest::Client, servers: &[Server], want: u16, secs: u64) -> f64 {
    let t = Instant::now();
    loop {
        let mut all = true;
        for s in servers {
            all &= status(c, &s.url("/health")).await == want;
        }
        if all {
            return t.elapsed().as_secs_f64();
        }
        assert!(
            t.elapsed() < Duration::from_secs(secs),
            "/health did not answer {want} within {secs} s"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The database goes away for 10 s while jobs run on two instances, then
/// comes back: every job succeeds exactly once, /health is 503 during the
/// outage and 200 within 5 s after, POSTs are 503 with Retry-After during it
/// and 202 after (a client retrying through it makes one job), and an event
/// stream followed across it is the job's whole log, in order.
async fn jobs_survive_an_outage(name: &str, how: Outage) {
    // a crash keeps what was committed only with PostgreSQL's durability
    // (the tests' fast settings commit before the log is written)
    let pg = match how {
        Outage::Stop => Postgres::start(name),
        Outage::Kill => Postgres::start_durable(name),
    };
    let servers = instances(&pg, name, 2, &["--workers", "1"]);
    // a connection per request: none idles through the outage into the
    // server's keep-alive timeout
    let c = reqwest::Client::builder()
        .pool_max_idle_per_host(0)
        .build()
        .unwrap();
    let mut ids = Vec::new();
    for i in 0..6 {
        let body = if i == 0 { long_job() } else { mid_job(i) };
        let (code, j) = post(&c, &servers[i as usize % 2], &body).await;
        assert_eq!(code, 202, "{j}");
        ids.push(j["id"].as_str().unwrap().to_string());
    }
    // the long job is followed from the instance that may not run it
    let db = pg.client().await;
    let t = Instant::now();
    let running = "SELECT 1 FROM jobs WHERE id = $1 AND status = 'running'";
    while db.query(running, &[&ids[0]]).await.unwrap().is_empty() {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "the long job never ran"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    drop(db);
    let url = servers[1].url(&format!("/jobs/{}/events", ids[0]));
    let followed = {
        let c = c.clone();
        tokio::spawn(async move { follow(&c, &url, None, usize::MAX).await })
    };
    tokio::time::sleep(Duration::from_millis(300)).await;
    let down = Instant::now();
    match how {
        Outage::Stop => pg.stop(),
        Outage::Kill => pg.kill(),
    }
    // during the outage: unhealthy, and writes refused with a retry
    let took = health_becomes(&c, &servers, 503, 5).await;
    eprintln!("{name}: /health 503 {took:.2} s after the database went away");
    for s in &servers {
        let (code, retry, body) = post_with_headers(&c, s, &mid_job(99)).await;
        assert_eq!(code, 503, "{body}");
        assert_eq!(body["error"]["code"], "store_unavailable", "{body}");
        assert!(retry.is_some_and(|r| r.parse::<u64>().unwrap() >= 1));
        let (code, _, body) = {
            let r = c
                .get(s.url(&format!("/jobs/{}", ids[1])))
                .send()
                .await
                .unwrap();
            (r.status().as_u16(), (), r.json::<Value>().await.unwrap())
        };
        assert_eq!(code, 503, "a read needs the store: {body}");
    }
    // a client submitting now retries through the outage: one job
    let retried = {
        let client =
            msm::client::Client::new(servers[0].base.clone()).with_retry(msm::client::Retry {
                max_retries: 20,
                ..msm::client::Retry::default()
            });
        tokio::spawn(async move { client.submit(mid_job(7)).await })
    };
    tokio::time::sleep(Duration::from_secs(10).saturating_sub(down.elapsed())).await;
    pg.start_again();
    let back = health_becomes(&c, &servers, 200, 5).await;
    eprintln!("{name}: /health 200 {back:.2} s after the database was back");
    for s in &servers {
        let (code, j) = post(&c, s, &mid_job(100)).await;
        assert_eq!(code, 202, "{j}");
        ids.push(j["id"].as_str().unwrap().to_string());
    }
    let id = retried
        .await
        .unwrap()
        .expect("the retried submission is accepted");
    ids.push(id);
    // every job succeeds, once, on its first attempt (the outage was
    // shorter than a lease)
    for id in &ids {
        let j = wait_status(&c, &servers[0], id, "succeeded", 300).await;
        assert_eq!(j["attempts"], 1, "{j}");
        let events = follow(
            &c,
            &servers[1].url(&format!("/jobs/{id}/events")),
            None,
            usize::MAX,
        )
        .await;
        one_run_at_a_time(&events);
        assert_eq!(ending(&events, "succeeded").event, "result");
    }
    let db = pg.client().await;
    let n: i64 = db
        .query_one("SELECT COUNT(*) FROM jobs", &[])
        .await
        .unwrap()
        .get(0);
    assert_eq!(n as usize, ids.len(), "a retry made a second job");
    // the stream followed across the outage is the whole log, in order
    let streamed = followed.await.unwrap();
    let stored = follow(
        &c,
        &servers[0].url(&format!("/jobs/{}/events", ids[0])),
        None,
        usize::MAX,
    )
    .await;
    assert_eq!(streamed, stored);
    // the failures are history: counted, not a state
    let metrics = get_text(&c, &servers[0].url("/metrics")).await;
    let failed: f64 = metrics
        .lines()
        .filter(|l| l.starts_with("msm_store_failures_total{"))
        .map(|l| l.rsplit(' ').next().unwrap().parse::<f64>().unwrap())
        .sum();
    assert!(failed > 0.0, "{metrics}");
    for s in &servers {
        let h = get_json(&c, &s.url("/health")).await;
        assert_ne!(h["status"], "unhealthy", "{h}");
    }
}

#[tokio::test]
async fn a_stopped_database_is_an_outage_every_instance_recovers_from() {
    jobs_survive_an_outage("stopped", Outage::Stop).await;
}

#[tokio::test]
async fn a_killed_database_recovers_and_so_does_every_instance() {
    jobs_survive_an_outage("crashed", Outage::Kill).await;
}

#[tokio::test]
async fn an_instance_whose_database_is_unreachable_at_start_exits_non_zero() {
    // a port nothing listens on
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let data = data_dir("unreachable");
    let t = Instant::now();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["serve", "--port", "0", "--data"])
        .arg(&data)
        .args([
            "--store",
            &format!("postgres://msm@127.0.0.1:{port}/postgres"),
        ])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(!stdout.contains("listening"), "it served: {stdout}");
    assert!(
        stderr.contains("cannot reach the job store at start"),
        "{stderr}"
    );
    assert!(t.elapsed() < Duration::from_secs(30), "{:?}", t.elapsed());
    let _ = std::fs::remove_dir_all(&data);
}

#[tokio::test]
async fn a_pool_exhausted_by_a_held_lock_answers_503_in_time_never_hangs() {
    let pg = Postgres::start("pool");
    let servers = instances(&pg, "pool", 1, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let (code, j) = post(&c, &servers[0], &example("cantilever.json")).await;
    assert_eq!(code, 202, "{j}");
    let id = j["id"].as_str().unwrap().to_string();
    wait_status(&c, &servers[0], &id, "succeeded", 120).await;
    // another connection holds a lock every query of the jobs waits for
    let mut holder = pg.client().await;
    let tx = holder.transaction().await.unwrap();
    tx.batch_execute("LOCK TABLE jobs IN ACCESS EXCLUSIVE MODE")
        .await
        .unwrap();
    // more requests at once than the pool has connections (16)
    let t = Instant::now();
    let mut calls = Vec::new();
    for i in 0..24 {
        let (c, post_url) = (c.clone(), servers[0].url("/jobs"));
        let (get, body) = (
            servers[0].url(&format!("/jobs/{id}")),
            example("cantilever.json"),
        );
        calls.push(tokio::spawn(async move {
            let t = Instant::now();
            let r = if i % 2 == 0 {
                c.get(get).send().await.unwrap()
            } else {
                c.post(post_url)
                    .header("content-type", "application/json")
                    .body(body)
                    .send()
                    .await
                    .unwrap()
            };
            let code = r.status().as_u16();
            let retry = r.headers().contains_key("retry-after");
            let body: Value = r.json().await.unwrap_or(Value::Null);
            (code, retry, body, t.elapsed())
        }));
    }
    // the requests hold every connection: the ping finds none in time
    tokio::time::sleep(Duration::from_millis(500)).await;
    let health = get_json(&c, &servers[0].url("/health")).await;
    let mut slowest = Duration::ZERO;
    for call in calls {
        let (code, retry, body, took) = call.await.unwrap();
        assert_eq!(code, 503, "{body}");
        assert_eq!(body["error"]["code"], "store_unavailable", "{body}");
        assert!(retry, "{body}");
        slowest = slowest.max(took);
    }
    eprintln!("pool: 24 requests answered 503 within {slowest:?}; /health {health}");
    assert!(slowest < Duration::from_secs(20), "{slowest:?}");
    assert_eq!(health["status"], "unhealthy", "{health}");
    // the lock released, it serves again
    tx.rollback().await.unwrap();
    drop(holder);
    let back = health_becomes(&c, &servers, 200, 10).await;
    eprintln!("pool: /health 200 {back:.2} s after the lock was released");
    let (code, j) = post(&c, &servers[0], &example("cantilever.json")).await;
    assert_eq!(code, 202, "{j}");
    eprintln!("pool: first 503s answered in {:?}", t.elapsed());
}
