//! The job lifecycle against the real server: cancel right after submit,
//! many listeners on one job, delete, retention, list filters, progress
//! fractions and idempotency keys.

mod common;

use std::time::Duration;

use common::*;
use serde_json::{json, Value};

fn small(name: &str) -> String {
    json!({"name": name, "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5},
        "shape": {"kind": "box", "size": [2, 1, 1]}, "material": {"youngs_modulus": 10},
        "scenes": [{"kind": "moduli"}]})
    .to_string()
}

async fn get(c: &reqwest::Client, s: &Server, path: &str) -> (u16, Value) {
    let r = c.get(s.url(path)).send().await.unwrap();
    let code = r.status().as_u16();
    (code, r.json().await.unwrap_or(Value::Null))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_cancels_right_after_submit_all_end_canceled() {
    let dir = data_dir("cancels");
    let s = std::sync::Arc::new(Server::start(&dir, &["--workers", "2", "--queue", "1000"]));
    let mut tasks = Vec::new();
    for k in 0..20 {
        let s = s.clone();
        tasks.push(tokio::spawn(async move {
            let c = reqwest::Client::new();
            let mut out = Vec::new();
            for i in 0..10 {
                let (code, b) = post(&c, &s, &small(&format!("c{k}-{i}"))).await;
                assert_eq!(code, 202, "{b}");
                let id = b["id"].as_str().unwrap().to_string();
                if i % 2 == 1 {
                    tokio::time::sleep(Duration::from_millis(2 * k as u64)).await;
                }
                let r = c
                    .post(s.url(&format!("/jobs/{id}/cancel")))
                    .send()
                    .await
                    .unwrap();
                out.push((id, r.status().as_u16()));
            }
            out
        }));
    }
    let c = reqwest::Client::new();
    let (mut accepted, mut late, mut while_running) = (0, 0, 0);
    for t in tasks {
        for (id, code) in t.await.unwrap() {
            let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
            assert_eq!(terminal_count(&events), 1, "{id}: {events:?}");
            match code {
                202 => {
                    accepted += 1;
                    if events.iter().any(|e| e.data["status"] == "running") {
                        while_running += 1;
                    }
                    let j = wait_status(&c, &s, &id, "canceled", 30).await;
                    assert!(j.get("result").is_none());
                    ending(&events, "canceled");
                }
                // too late: the job had already ended
                409 => {
                    late += 1;
                    wait_status(&c, &s, &id, "succeeded", 30).await;
                }
                other => panic!("cancel of {id} answered {other}"),
            }
        }
    }
    eprintln!("{accepted} cancels accepted ({while_running} of running jobs), {late} too late");
    assert_eq!(accepted + late, 200);
    assert!(accepted > 100, "{accepted}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_listeners_on_one_job_get_the_same_events() {
    let dir = data_dir("listeners");
    let s = Server::start(&dir, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let (_, b) = post(&c, &s, &long_job()).await;
    let id = b["id"].as_str().unwrap().to_string();
    let url = s.url(&format!("/jobs/{id}/events"));
    let mut listeners = Vec::new();
    for _ in 0..200 {
        let url = url.clone();
        listeners.push(tokio::spawn(async move {
            follow(&reqwest::Client::new(), &url, None, usize::MAX).await
        }));
    }
    let mut logs = Vec::new();
    for l in listeners {
        logs.push(l.await.unwrap());
    }
    let job = wait_status(&c, &s, &id, "succeeded", 120).await;
    for log in &logs {
        assert_eq!(log, &logs[0]);
    }
    assert_eq!(ending(&logs[0], "succeeded").data, job["result"]);
    // progress: per stage and overall, with an estimate of the time left
    let p: Vec<&Sse> = logs[0].iter().filter(|e| e.event == "progress").collect();
    assert!(!p.is_empty());
    let fr: Vec<f64> = p
        .iter()
        .map(|e| e.data["fraction"].as_f64().unwrap())
        .collect();
    assert!(fr.windows(2).all(|w| w[0] <= w[1]), "{fr:?}");
    assert!(p.iter().all(|e| e.data["stage_fraction"].is_number()));
    assert!(p
        .iter()
        .any(|e| e.data["eta_seconds"].as_f64().is_some_and(|t| t >= 0.0)));
    assert_eq!(job["progress"]["eta_seconds"], Value::Null);
}

#[tokio::test]
async fn delete_finished_jobs_refuse_running_ones() {
    let dir = data_dir("delete");
    let s = Server::start(&dir, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let (_, b) = post(&c, &s, &example("cantilever.json")).await;
    let done = b["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &done, "succeeded", 60).await;
    let art = dir.join("artifacts").join(&done);
    assert!(art.join("scene-0-profile.csv").exists());
    let (_, b) = post(&c, &s, &long_job()).await;
    let long = b["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &long, "running", 60).await;
    let del = |id: String| {
        let (c, url) = (c.clone(), s.url(&format!("/jobs/{id}")));
        async move {
            let r = c.delete(url).send().await.unwrap();
            (r.status().as_u16(), r.text().await.unwrap())
        }
    };
    let (code, body) = del(long.clone()).await;
    assert_eq!(code, 409, "{body}");
    assert!(body.contains("job_not_finished"), "{body}");
    assert_eq!(del(done.clone()).await, (204, String::new()));
    assert_eq!(get(&c, &s, &format!("/jobs/{done}")).await.0, 404);
    assert_eq!(
        status(&c, &s.url(&format!("/jobs/{done}/events"))).await,
        404
    );
    assert_eq!(
        status(
            &c,
            &s.url(&format!("/jobs/{done}/artifacts/scene-0-profile.csv"))
        )
        .await,
        404
    );
    assert!(!art.exists());
    assert_eq!(del(done).await.0, 404);
    // once canceled, the long one can go too
    c.post(s.url(&format!("/jobs/{long}/cancel")))
        .send()
        .await
        .unwrap();
    wait_status(&c, &s, &long, "canceled", 30).await;
    assert_eq!(del(long.clone()).await.0, 204);
    assert_eq!(get(&c, &s, "/jobs").await.1["total"], 0);
}

#[tokio::test]
async fn retention_keeps_the_newest_finished_jobs() {
    let dir = data_dir("retention");
    let s = Server::start(&dir, &["--workers", "1", "--keep-max", "2"]);
    let c = reqwest::Client::new();
    let mut ids = Vec::new();
    for i in 0..4 {
        let (_, b) = post(&c, &s, &small(&format!("r{i}"))).await;
        let id = b["id"].as_str().unwrap().to_string();
        wait_status(&c, &s, &id, "succeeded", 30).await;
        ids.push(id);
    }
    // pruning follows each job's end
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while get(&c, &s, "/jobs").await.1["total"] != 2 {
        assert!(std::time::Instant::now() < deadline, "not pruned");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    for (i, id) in ids.iter().enumerate() {
        let want = if i < 2 { 404 } else { 200 };
        assert_eq!(get(&c, &s, &format!("/jobs/{id}")).await.0, want, "job {i}");
    }
}

#[tokio::test]
async fn list_filters_and_total() {
    let dir = data_dir("filters");
    let s = Server::start(&dir, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let t0 = get(&c, &s, "/health").await; // warm up
    assert_eq!(t0.0, 200);
    let mut ids = Vec::new();
    for name in ["alpha-1", "alpha-2", "beta"] {
        let (_, b) = post(&c, &s, &small(name)).await;
        let id = b["id"].as_str().unwrap().to_string();
        wait_status(&c, &s, &id, "succeeded", 30).await;
        ids.push(id);
    }
    let (_, j) = get(&c, &s, &format!("/jobs/{}", ids[1])).await;
    let middle = j["created_at"].as_str().unwrap().to_string();
    c.post(s.url(&format!("/jobs/{}/cancel", ids[2])))
        .send()
        .await
        .unwrap();
    let names = |v: &Value| -> Vec<String> {
        v["jobs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["name"].as_str().unwrap().to_string())
            .collect()
    };
    let (_, v) = get(&c, &s, "/jobs?name_prefix=alpha-&limit=1").await;
    assert_eq!(
        (names(&v), &v["total"]),
        (vec!["alpha-2".to_string()], &json!(2))
    );
    assert!(v["jobs"][0].get("result").is_none());
    let (_, v) = get(&c, &s, "/jobs?status=succeeded,canceled").await;
    assert_eq!(v["total"], 3);
    let (_, v) = get(&c, &s, "/jobs?status=queued,running").await;
    assert_eq!(v["total"], 0);
    let (_, v) = get(&c, &s, &format!("/jobs?created_after={middle}")).await;
    assert_eq!(names(&v), ["beta", "alpha-2"]);
    let (_, v) = get(&c, &s, &format!("/jobs?created_before={middle}")).await;
    assert_eq!(names(&v), ["alpha-1"]);
    for bad in ["/jobs?status=done", "/jobs?created_after=yesterday"] {
        let (code, v) = get(&c, &s, bad).await;
        assert_eq!(code, 400, "{bad}: {v}");
    }
}

#[tokio::test]
async fn an_idempotency_key_returns_the_first_job() {
    let dir = data_dir("idem");
    let s = Server::start(&dir, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let send = |key: &str, body: String| {
        let (c, url, key) = (c.clone(), s.url("/jobs"), key.to_string());
        async move {
            let r = c
                .post(url)
                .header("content-type", "application/json")
                .header("idempotency-key", key)
                .body(body)
                .send()
                .await
                .unwrap();
            let replayed = r.headers().get("idempotent-replayed").is_some();
            (
                r.status().as_u16(),
                replayed,
                r.json::<Value>().await.unwrap(),
            )
        }
    };
    let (code, replayed, first) = send("k-1", small("once")).await;
    assert_eq!((code, replayed), (202, false));
    let id = first["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &id, "succeeded", 30).await;
    let (code, replayed, again) = send("k-1", small("once")).await;
    assert_eq!((code, replayed), (202, true));
    assert_eq!(again, first);
    let (code, _, other) = send("k-1", small("another")).await;
    assert_eq!(code, 422, "{other}");
    assert_eq!(
        other,
        json!({"error": {"code": "idempotency_key_reused", "message": format!(
            "this Idempotency-Key was used for job {id} with a different body"
        )}})
    );
    assert_eq!(get(&c, &s, "/jobs").await.1["total"], 1);
    // another key, another job
    let (code, _, b) = send("k-2", small("once")).await;
    assert_eq!(code, 202);
    assert_ne!(b["id"], first["id"]);
}
