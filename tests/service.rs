//! The job service end to end: the real `msm serve` binary on a free 127.0.0.1
//! port with its own data directory, driven over HTTP with reqwest.

mod common;

use std::time::{Duration, Instant};

use common::*;
use serde_json::{json, Value};

#[tokio::test]
async fn post_follow_events_and_compare_with_the_job() {
    let s = Server::start(&data_dir("follow"), &[]);
    let c = reqwest::Client::new();
    let (code, body) = post(&c, &s, &example("bar-s18.json")).await;
    assert_eq!(code, 202, "{body}");
    assert_eq!(body["status"], "queued");
    let id = body["id"].as_str().unwrap().to_string();
    let events = follow(
        &c,
        &s.url(body["links"]["events"].as_str().unwrap()),
        None,
        usize::MAX,
    )
    .await;
    let kinds: Vec<&str> = events.iter().map(|e| e.event.as_str()).collect();
    assert_eq!(kinds.first(), Some(&"status"));
    assert!(
        kinds.contains(&"progress") && kinds.contains(&"scene"),
        "{kinds:?}"
    );
    assert_eq!(ending(&events, "succeeded").event, "result");
    assert!(events.windows(2).all(|w| w[0].id < w[1].id));
    let job: Value = c
        .get(s.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(job["status"], "succeeded");
    assert_eq!(job["result"], ending(&events, "succeeded").data);
    assert_eq!(job["result"]["network"]["nodes"], 256);
    let e = job["result"]["scenes"][0]["youngs_modulus"]
        .as_f64()
        .unwrap();
    assert!((e / 250.0 - 1.0).abs() < 1e-12);
    for key in ["created_at", "started_at", "finished_at"] {
        assert!(
            job[key].as_str().unwrap().ends_with('Z'),
            "{key}: {}",
            job[key]
        );
    }
    // the scene event carries the same scene result
    let scene = events.iter().find(|e| e.event == "scene").unwrap();
    assert_eq!(scene.data["result"], job["result"]["scenes"][0]);
    // a late client gets the whole log replayed, a resuming one exactly the rest
    let again = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    assert_eq!(again, events);
    let k = events[2].id;
    let rest = follow(
        &c,
        &s.url(&format!("/jobs/{id}/events")),
        Some(k),
        usize::MAX,
    )
    .await;
    assert_eq!(rest, events[3..].to_vec());
}

#[tokio::test]
async fn resume_a_live_stream_with_last_event_id() {
    let s = Server::start(&data_dir("resume"), &[]);
    let c = reqwest::Client::new();
    let (_, body) = post(&c, &s, &long_job()).await;
    let id = body["id"].as_str().unwrap().to_string();
    let url = s.url(&format!("/jobs/{id}/events"));
    let head = follow(&c, &url, None, 3).await;
    assert_eq!(head.len(), 3);
    let tail = follow(&c, &url, Some(head[2].id), usize::MAX).await;
    let whole = follow(&c, &url, None, usize::MAX).await;
    let mut joined = head.clone();
    joined.extend(tail);
    assert_eq!(joined, whole);
    assert_eq!(ending(&whole, "succeeded").event, "result");
    // progress carries stage and fraction
    let p = whole.iter().find(|e| e.event == "progress").unwrap();
    assert!(p.data["stage"].is_string() && p.data["fraction"].is_number());
}

#[tokio::test]
async fn cancel_a_long_job() {
    let s = Server::start(&data_dir("cancel"), &[]);
    let c = reqwest::Client::new();
    let (_, body) = post(&c, &s, &long_job()).await;
    let id = body["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &id, "running", 30).await;
    let t = Instant::now();
    let r = c
        .post(s.url(&format!("/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    let job = wait_status(&c, &s, &id, "canceled", 10).await;
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
    assert!(job.get("result").is_none());
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    let last = events.last().unwrap();
    assert_eq!(
        (last.event.as_str(), &last.data["status"]),
        ("status", &json!("canceled"))
    );
    // canceling again: already ended
    let r = c
        .post(s.url(&format!("/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    let r = c.post(s.url("/jobs/nope/cancel")).send().await.unwrap();
    assert_eq!(r.status(), 404);
}

#[tokio::test]
async fn every_error_status_with_its_body() {
    let s = Server::start(
        &data_dir("errors"),
        &[
            "--workers",
            "1",
            "--queue",
            "1",
            "--max-body-kib",
            "2",
            "--max-nodes",
            "5000",
        ],
    );
    let c = reqwest::Client::new();
    // 400: not JSON
    let (code, b) = post(&c, &s, "{\"network\": ").await;
    assert_eq!(code, 400, "{b}");
    assert_eq!(b["error"]["code"], "malformed_job");
    // 422: a well-formed invalid job names the field
    let bad = example("bar-s18.json").replace("0.25", "-1");
    let (code, b) = post(&c, &s, &bad).await;
    assert_eq!(code, 422);
    assert_eq!(b["error"]["field"], "network.spacing");
    assert!(b["error"]["message"].as_str().unwrap().contains("positive"));
    let (code, b) = post(
        &c,
        &s,
        &example("bar-s18.json").replace("\"spacing\"", "\"spacng\""),
    )
    .await;
    assert_eq!(
        (code, b["error"]["field"].as_str()),
        (422, Some("network.spacng"))
    );
    // 422: over the node limit, with the estimate
    let big = example("bar-s18.json").replace("0.25", "0.05");
    let (code, b) = post(&c, &s, &big).await;
    assert_eq!(code, 422);
    assert_eq!(b["error"]["code"], "job_too_big");
    assert!((b["error"]["estimate"].as_f64().unwrap() - 32000.0).abs() < 1e-6);
    // 413: body over the limit
    let (code, b) = post(&c, &s, &format!("{{\"name\": \"{}\"}}", "x".repeat(4000))).await;
    assert_eq!(code, 413);
    assert_eq!(b["error"]["code"], "body_too_large");
    // 404s
    let r = c.get(s.url("/jobs/does-not-exist")).send().await.unwrap();
    assert_eq!(r.status(), 404);
    let b: Value = r.json().await.unwrap();
    assert_eq!(b["error"]["code"], "not_found");
    assert_eq!(status(&c, &s.url("/jobs/x/events")).await, 404);
    assert_eq!(status(&c, &s.url("/jobs/x/artifacts/a.vtk")).await, 404);
    // 400: bad query
    assert_eq!(status(&c, &s.url("/jobs?status=sleeping")).await, 400);
    // 503: on a server with one worker and a queue of one, a long job running and
    // one waiting fill it, the third is refused
    let q = Server::start(&data_dir("queue"), &["--workers", "1", "--queue", "1"]);
    let (c1, b1) = post(&c, &q, &long_job()).await;
    assert_eq!(c1, 202, "{b1}");
    wait_status(&c, &q, b1["id"].as_str().unwrap(), "running", 30).await;
    let (c2, _) = post(&c, &q, &example("bar-s18.json")).await;
    assert_eq!(c2, 202);
    let r = c
        .post(q.url("/jobs"))
        .header("content-type", "application/json")
        .body(example("bar-s18.json"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 503);
    assert_eq!(r.headers()["retry-after"], "5");
    let b: Value = r.json().await.unwrap();
    assert_eq!(b["error"]["code"], "queue_full");
    // health, metrics and the API document
    let h: Value = c
        .get(s.url("/health"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(h["status"], "ok");
    assert_eq!(h["workers"], 1);
    let m = c
        .get(s.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(m.contains("msm_jobs{status=\"running\"}") && m.contains("msm_queue_depth"));
    let api = c
        .get(s.url("/openapi.yaml"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(api.contains("openapi:") && api.contains("/jobs/{id}/events"));
}

#[tokio::test]
async fn twenty_concurrent_jobs_with_several_listeners_each() {
    let s = Server::start(&data_dir("load"), &["--queue", "100"]);
    let c = reqwest::Client::new();
    let mut jobs = Vec::new();
    for i in 0..20 {
        // alternate lattices and seeded random networks, each with a known answer
        let body = if i % 2 == 0 {
            example("bar-s18.json").replace("250", &format!("{}", 100 + i))
        } else {
            example("sphere-random.json").replace("\"seed\": 1", &format!("\"seed\": {i}"))
        };
        let (code, b) = post(&c, &s, &body).await;
        assert_eq!(code, 202, "{b}");
        let target = if i % 2 == 0 { 100.0 + i as f64 } else { 100.0 };
        jobs.push((b["id"].as_str().unwrap().to_string(), target));
    }
    let mut tasks = Vec::new();
    for (id, _) in &jobs {
        for _ in 0..3 {
            let (c, url) = (c.clone(), s.url(&format!("/jobs/{id}/events")));
            tasks.push(tokio::spawn(async move {
                follow(&c, &url, None, usize::MAX).await
            }));
        }
    }
    let mut streams = Vec::new();
    for t in tasks {
        streams.push(t.await.unwrap());
    }
    for (k, (id, target)) in jobs.iter().enumerate() {
        let job: Value = c
            .get(s.url(&format!("/jobs/{id}")))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        assert_eq!(job["status"], "succeeded");
        let e = job["result"]["scenes"][0]["youngs_modulus"]
            .as_f64()
            .unwrap();
        assert!((e / target - 1.0).abs() < 1e-12, "{id}: {e}");
        for s3 in &streams[3 * k..3 * k + 3] {
            let r = ending(s3, "succeeded");
            assert_eq!(r.event, "result");
            assert_eq!(r.data, job["result"]);
        }
    }
    // the dashboard view: newest first, paginated
    let page: Value = c
        .get(s.url("/jobs?limit=7"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(page["jobs"].as_array().unwrap().len(), 7);
    assert_eq!(page["jobs"][0]["id"], jobs[19].0.as_str());
    let next = page["next"].as_str().unwrap();
    let page2: Value = c
        .get(s.url(&format!("/jobs?limit=20&after={next}&status=succeeded")))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(page2["jobs"].as_array().unwrap().len(), 13);
    assert_eq!(page2["jobs"][0]["id"], jobs[12].0.as_str());
    assert!(page2["next"].is_null());
}

#[tokio::test]
async fn a_killed_server_loses_no_job() {
    let dir = data_dir("kill");
    let s = Server::start(&dir, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let (_, long) = post(&c, &s, &long_job()).await;
    let (_, short) = post(&c, &s, &example("bar-s18.json")).await;
    let long_id = long["id"].as_str().unwrap().to_string();
    let short_id = short["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &long_id, "running", 30).await;
    s.kill();
    // same data, new process: the running job runs again, the queued one stays queued
    let s = Server::start(&dir, &["--workers", "1"]);
    let job = wait_status(&c, &s, &long_id, "succeeded", 120).await;
    assert_eq!(job["attempts"], 2);
    // 150 000 placed; floppy ones pruned (the default) are counted
    let network = &job["result"]["network"];
    assert_eq!(
        network["nodes"].as_u64().unwrap() + network["pruned_nodes"].as_u64().unwrap(),
        150000,
        "{network}"
    );
    let short = wait_status(&c, &s, &short_id, "succeeded", 60).await;
    assert_eq!(short["result"]["network"]["nodes"], 256);
    // the log tells the story and still ends with the result
    let events = follow(
        &c,
        &s.url(&format!("/jobs/{long_id}/events")),
        None,
        usize::MAX,
    )
    .await;
    let running = events
        .iter()
        .filter(|e| e.event == "status" && e.data["status"] == "running")
        .count();
    assert_eq!(running, 2);
    assert_eq!(ending(&events, "succeeded").event, "result");
    assert!(events.windows(2).all(|w| w[0].id < w[1].id));
}

#[tokio::test]
async fn sigterm_requeues_running_jobs_after_the_grace_period() {
    let dir = data_dir("term");
    let mut s = Server::start(&dir, &["--workers", "1", "--grace-seconds", "1"]);
    let c = reqwest::Client::new();
    let (_, long) = post(&c, &s, &long_job()).await;
    let id = long["id"].as_str().unwrap().to_string();
    wait_status(&c, &s, &id, "running", 30).await;
    let status = s.terminate().await;
    assert!(status.success(), "{status:?}");
    drop(s);
    let s = Server::start(&dir, &["--workers", "1"]);
    let job = wait_status(&c, &s, &id, "succeeded", 120).await;
    // a graceful requeue refunds its attempt: only starts that did not end
    // cleanly count towards --max-attempts
    assert_eq!(job["attempts"], 1);
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    assert!(events.iter().any(|e| e.event == "status"
        && e.data["status"] == "queued"
        && e.data["reason"].is_string()));
}

#[tokio::test]
async fn a_drying_job_streams_one_progress_event_per_step_and_serves_its_image() {
    let s = Server::start(&data_dir("drying"), &[]);
    let c = reqwest::Client::new();
    let job = json!({
        "network": {"kind": "cubic", "spacing": 1.0},
        "shape": {"kind": "cylinder", "radius": 5, "height": 3},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "drying", "steps": 5, "depth": 1.0, "threshold_spread": 0.2}]
    });
    let (code, body) = post(&c, &s, &job.to_string()).await;
    assert_eq!(code, 202, "{body}");
    let id = body["id"].as_str().unwrap().to_string();
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    assert_eq!(ending(&events, "succeeded").event, "result");
    let steps: Vec<&Value> = events
        .iter()
        .filter(|e| e.event == "progress" && e.data.get("step").is_some())
        .map(|e| &e.data)
        .collect();
    assert_eq!(steps.len(), 5, "one event per drying step");
    for (k, p) in steps.iter().enumerate() {
        assert_eq!(p["stage"], "scene:drying");
        assert_eq!(p["step"].as_f64().unwrap() as usize, k + 1);
        for key in ["broken", "relaxations", "solver_seconds"] {
            assert!(p[key].is_number(), "{key} in {p}");
        }
        // the drying time, for a dashboard drawing the cracks as they grow
        assert_eq!(p["time"].as_f64().unwrap(), (k + 1) as f64 / 5.0);
    }
    let result = &ending(&events, "succeeded").data;
    let broken = result["scenes"][0]["broken_springs"].as_f64().unwrap();
    assert_eq!(steps[4]["broken"].as_f64().unwrap(), broken);
    let r = c
        .get(s.url(&format!("/jobs/{id}/artifacts/scene-0-top.svg")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("image/svg+xml"));
    assert!(r.text().await.unwrap().starts_with("<svg"));
    // a drying job on a sphere is refused with the field that says why
    let bad = json!({
        "network": {"kind": "cubic", "spacing": 1.0},
        "shape": {"kind": "sphere", "radius": 3},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "drying"}]
    });
    let (code, body) = post(&c, &s, &bad.to_string()).await;
    assert_eq!(code, 422, "{body}");
    assert_eq!(body["error"]["field"], "scenes[0].kind");
    let bad = json!({
        "network": {"kind": "cubic", "spacing": 1.0},
        "shape": {"kind": "cylinder", "radius": 3, "height": 2},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "drying", "threshold_spread": 1.5}]
    });
    let (code, body) = post(&c, &s, &bad.to_string()).await;
    assert_eq!(code, 422, "{body}");
    assert_eq!(body["error"]["field"], "scenes[0].threshold_spread");
}

#[tokio::test]
async fn a_sigterm_right_after_the_listening_line_is_a_graceful_stop() {
    // the handler is installed before the line is printed: no moment after
    // it where SIGTERM's default action would kill the server
    for i in 0..8 {
        let mut s = Server::start(&data_dir(&format!("early-term-{i}")), &[]);
        let status = s.terminate().await;
        assert!(status.success(), "round {i}: {status:?}");
    }
}
