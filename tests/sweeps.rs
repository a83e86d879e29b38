//! Sweeps against the real server on its embedded SQLite store: a product and
//! a zip expanded in order, the collected table as JSON and CSV, the SVG plot,
//! one event stream of every child, refusals naming the field, a sweep over
//! the queue's size or its room refused whole, cancel and delete applied to the children, and a
//! sweep kept across a restart and pruned with the last of its children.

mod common;

use std::time::{Duration, Instant};

use common::*;
use serde_json::{json, Value};

/// A small random network's moduli: well under a second per child.
fn template() -> Value {
    json!({"name": "s", "network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
        "density": 1.29, "seed": 1}, "shape": {"kind": "box", "size": [6, 6, 6]},
        "material": {"spring_constant": 1}, "scenes": [{"kind": "moduli"}]})
}

async fn get(c: &reqwest::Client, s: &Server, path: &str) -> (u16, String, String) {
    let r = c.get(s.url(path)).send().await.unwrap();
    let code = r.status().as_u16();
    let ct = r
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    (code, ct, r.text().await.unwrap())
}

async fn wait_sweep(c: &reqwest::Client, s: &Server, id: &str, want: &str, secs: u64) -> Value {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let v = get_json(c, &s.url(&format!("/sweeps/{id}"))).await;
        if v["status"] == want {
            return v;
        }
        assert!(
            Instant::now() < deadline,
            "sweep {id} still {} (wanted {want}): {v}",
            v["status"]
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_product_sweep_collects_its_table_csv_plot_and_events() {
    let dir = data_dir("sweep-product");
    let mut s = Server::start(&dir, &["--workers", "2"]);
    let c = reqwest::Client::new();
    let body = json!({"name": "E against S", "template": template(), "parameters": {
        "network.max_distance": [1.4, 1.7], "network.seed": {"from": 1, "to": 2, "step": 1}}});
    let (code, headers, acc) = post_sweep(&c, &s, &body, None).await;
    assert_eq!(code, 202, "{acc}");
    let id = acc["id"].as_str().unwrap().to_string();
    assert_eq!(headers["location"], format!("/sweeps/{id}"));
    assert_eq!(acc["status"], "queued");
    let jobs = sweep_jobs(&acc);
    assert_eq!(jobs.len(), 4);

    // one stream of every child's events, ending with the sweep's status
    let events = follow(&c, &s.url(&format!("/sweeps/{id}/events")), None, 10_000).await;
    let last = events.last().unwrap();
    assert_eq!(
        (last.event.as_str(), &last.data),
        ("sweep", &json!({"status": "succeeded"}))
    );
    for (i, job) in jobs.iter().enumerate() {
        let mine: Vec<&Sse> = events
            .iter()
            .filter(|e| e.data["index"] == i && e.data["job"] == job.as_str())
            .collect();
        let ends: Vec<&&Sse> = mine
            .iter()
            .filter(|e| e.event == "status" && e.data["data"]["status"] == "succeeded")
            .collect();
        assert_eq!(ends.len(), 1, "child {i}: {mine:?}");
        assert!(mine.iter().any(|e| e.event == "result"), "child {i}");
        // a child's events come in its own log's order
        let ids: Vec<u64> = mine
            .iter()
            .map(|e| e.data["id"].as_u64().unwrap())
            .collect();
        assert!(ids.windows(2).all(|w| w[0] < w[1]), "child {i}: {ids:?}");
    }

    // the table: the product in order (the last parameter fastest)
    let v = wait_sweep(&c, &s, &id, "succeeded", 10).await;
    assert_eq!(v["name"], "E against S");
    assert_eq!(
        v["parameters"],
        json!(["network.max_distance", "network.seed"])
    );
    assert_eq!(v["counts"]["succeeded"], 4);
    assert_eq!(v["counts"]["deleted"], 0);
    assert_eq!(v["fraction"], 1.0);
    let expect = [(1.4, 1), (1.4, 2), (1.7, 1), (1.7, 2)];
    let kids = v["children"].as_array().unwrap();
    for (i, (k, (d, seed))) in kids.iter().zip(expect).enumerate() {
        assert_eq!(k["index"], i);
        assert_eq!(k["id"], jobs[i].as_str());
        assert_eq!(
            k["parameters"],
            json!({"network.max_distance": d, "network.seed": seed})
        );
        let e = k["results"]["scenes.0.youngs_modulus"].as_f64().unwrap();
        assert!(e > 0.0, "{k}");
        // the table's numbers are the child's own result
        let job = get_json(&c, &s.url(&format!("/jobs/{}", jobs[i]))).await;
        assert_eq!(job["name"], format!("E against S [{i}]"));
        assert_eq!(
            job["result"]["scenes"][0]["youngs_modulus"].as_f64(),
            Some(e)
        );
        assert_eq!(
            k["results"]["network.mean_springs_per_node"],
            job["result"]["network"]["mean_springs_per_node"]
        );
        assert!(k["results"].get("network.floppy_node_ids").is_none());
    }
    // a longer connection range gives more springs per node and a stiffer network
    let s_of = |k: usize| {
        kids[k]["results"]["network.mean_springs_per_node"]
            .as_f64()
            .unwrap()
    };
    let e_of = |k: usize| {
        kids[k]["results"]["scenes.0.youngs_modulus"]
            .as_f64()
            .unwrap()
    };
    assert!(s_of(2) > s_of(0) && e_of(2) > e_of(0));

    // CSV: one row per child, the parameters then every scalar result
    let (code, ct, csv) = get(&c, &s, &format!("/sweeps/{id}/table.csv")).await;
    assert_eq!(code, 200);
    assert!(ct.starts_with("text/csv"), "{ct}");
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 5, "{csv}");
    assert_eq!(
        rows[0][..5],
        [
            "index",
            "job",
            "status",
            "network.max_distance",
            "network.seed"
        ]
    );
    let col = rows[0]
        .iter()
        .position(|h| *h == "scenes.0.youngs_modulus")
        .unwrap();
    for (i, r) in rows[1..].iter().enumerate() {
        assert_eq!(r.len(), rows[0].len());
        assert_eq!(
            r[..3],
            [i.to_string().as_str(), jobs[i].as_str(), "succeeded"]
        );
        assert_eq!(r[col].parse::<f64>().unwrap(), e_of(i));
    }

    // the plot: one line per seed, a marker per child
    let (code, ct, svg) = get(
        &c,
        &s,
        &format!("/sweeps/{id}/plot.svg?x=network.max_distance&y=scenes.0.poisson_ratio"),
    )
    .await;
    assert_eq!((code, ct.as_str()), (200, "image/svg+xml"), "{svg}");
    assert!(
        svg.starts_with("<svg")
            && svg.contains("network.seed = 1")
            && svg.contains("network.seed = 2")
    );
    assert_eq!(svg.matches(r#"class="point""#).count(), 4, "{svg}");
    // nice ticks, units in the labels (msm::plot::audit, as tests/figures.rs)
    msm::plot::audit::check(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
    // against a result (E against S), the lines run along the first parameter
    let (code, _, svg) = get(
        &c,
        &s,
        &format!("/sweeps/{id}/plot.svg?x=network.mean_springs_per_node"),
    )
    .await;
    assert_eq!(code, 200, "{svg}");
    assert_eq!(svg.matches(r#"class="point""#).count(), 4);
    msm::plot::audit::check(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
    for bad in ["x=network.nodes.x", "y=nope", "x=network.seed&z=1"] {
        let (code, _, b) = get(&c, &s, &format!("/sweeps/{id}/plot.svg?{bad}")).await;
        assert_eq!(code, 400, "{bad}: {b}");
    }
    assert_eq!(status(&c, &s.url("/sweeps/nope")).await, 404);
    assert_eq!(status(&c, &s.url("/sweeps/nope/table.csv")).await, 404);

    // kept across a restart
    s.terminate().await;
    let s = Server::start(&dir, &["--workers", "2"]);
    let again = get_json(&c, &s.url(&format!("/sweeps/{id}"))).await;
    assert_eq!(again["status"], "succeeded");
    assert_eq!(again["children"], v["children"]);
    let (_, _, csv2) = get(&c, &s, &format!("/sweeps/{id}/table.csv")).await;
    assert_eq!(csv2, csv);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_zip_pairs_values_and_bad_sweeps_name_their_field() {
    let dir = data_dir("sweep-zip");
    let s = Server::start(&dir, &["--workers", "2", "--queue", "3"]);
    let c = reqwest::Client::new();
    let mut t = template();
    t["scenes"] = json!([{"kind": "uniaxial"}]);
    let body = json!({"template": t, "combine": "zip", "parameters": {
        "scenes.0.strain": {"from": -0.001, "to": -0.003, "count": 3}, "network.seed": [4, 5, 6]}});
    let (code, _, acc) = post_sweep(&c, &s, &body, None).await;
    assert_eq!(code, 202, "{acc}");
    let id = acc["id"].as_str().unwrap();
    let v = wait_sweep(&c, &s, id, "succeeded", 60).await;
    for (i, k) in v["children"].as_array().unwrap().iter().enumerate() {
        let strain = -0.001 * (i + 1) as f64;
        assert_eq!(
            k["parameters"],
            json!({"scenes.0.strain": strain, "network.seed": 4 + i})
        );
        assert_eq!(
            k["results"]["scenes.0.imposed_strain"].as_f64(),
            Some(strain)
        );
        let job = get_json(&c, &s.url(&format!("/jobs/{}", k["id"].as_str().unwrap()))).await;
        assert_eq!(job["name"], format!("s [{i}]"));
        assert_eq!(
            job["result"]["scenes"][0]["imposed_strain"].as_f64(),
            Some(strain)
        );
    }

    // a repeated Idempotency-Key answers the first sweep; another body with
    // it is refused
    let key = Some("zip-1");
    let (code, h, first) = post_sweep(&c, &s, &body, key).await;
    assert_eq!(code, 202);
    assert!(!h.contains_key("idempotent-replayed"));
    wait_sweep(&c, &s, first["id"].as_str().unwrap(), "succeeded", 60).await;
    let (code, h, again) = post_sweep(&c, &s, &body, key).await;
    assert_eq!(code, 202);
    assert_eq!(h["idempotent-replayed"], "true");
    assert_eq!(again, first);
    let mut other = body.clone();
    other["parameters"]["network.seed"] = json!([7, 8, 9]);
    let (code, _, e) = post_sweep(&c, &s, &other, key).await;
    assert_eq!(code, 422);
    assert_eq!(
        e,
        json!({"error": {"code": "idempotency_key_reused", "message": format!(
            "this Idempotency-Key was used for sweep {} with a different body",
            first["id"].as_str().unwrap()
        )}})
    );

    let before = get_json(&c, &s.url("/jobs")).await;
    for (body, field) in [
        (
            json!({"template": template(), "parameters": {"network.bogus.x": [1]}}),
            "parameters.network.bogus.x",
        ),
        (
            json!({"template": template(), "parameters": {"network.seed": "1..3"}}),
            "parameters.network.seed",
        ),
        (
            json!({"template": template(), "parameters": {"network.max_distance": [1.5, -1]}}),
            "template.network.max_distance",
        ),
        (
            json!({"template": template(), "combine": "zip", "parameters": {"network.seed": [1, 2], "network.max_distance": [1.5]}}),
            "parameters.network.max_distance",
        ),
        (
            json!({"template": template(), "combine": "cross", "parameters": {"network.seed": [1]}}),
            "combine",
        ),
        (json!({"parameters": {"network.seed": [1]}}), "template"),
        (
            json!({"template": template(), "parameters": {"network.seed": {"from": 1, "to": 5000, "step": 1}}}),
            "parameters.network.seed",
        ),
    ] {
        let (code, _, e) = post_sweep(&c, &s, &body, None).await;
        assert_eq!(code, 422, "{body}: {e}");
        assert_eq!(e["error"]["field"], field, "{e}");
        assert!(!e["error"]["message"].as_str().unwrap().is_empty());
    }
    // the child that breaks the rules is named
    let (_, _, e) = post_sweep(
        &c,
        &s,
        &json!({"template": template(),
        "parameters": {"network.max_distance": [1.5, -1]}}),
        None,
    )
    .await;
    assert!(
        e["error"]["message"].as_str().unwrap().contains("child 1"),
        "{e}"
    );
    // more children than the queue ever holds: refused with the count
    let (code, _, e) = post_sweep(
        &c,
        &s,
        &json!({"template": template(),
        "parameters": {"network.seed": [1, 2, 3, 4]}}),
        None,
    )
    .await;
    assert_eq!(code, 422, "{e}");
    assert_eq!(e["error"]["code"], "job_too_big");
    assert_eq!(e["error"]["field"], "parameters");
    assert!(e["error"]["message"]
        .as_str()
        .unwrap()
        .contains("4 children"));
    // not JSON, not sent as JSON
    let r = c
        .post(s.url("/sweeps"))
        .header("content-type", "application/json")
        .body("{")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 400);
    let r = c
        .post(s.url("/sweeps"))
        .body(json!({"template": template()}).to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 415);
    // nothing refused was stored
    assert_eq!(get_json(&c, &s.url("/jobs")).await["jobs"], before["jobs"]);

    // a null combine is the default: a product (a zip of these lists is refused)
    let (code, _, acc) = post_sweep(
        &c,
        &s,
        &json!({"template": template(), "combine": null,
        "parameters": {"network.seed": [1, 2], "network.max_distance": [1.5]}}),
        None,
    )
    .await;
    assert_eq!(code, 202, "{acc}");
    assert_eq!(acc["jobs"].as_array().unwrap().len(), 2, "{acc}");
    wait_sweep(&c, &s, acc["id"].as_str().unwrap(), "succeeded", 60).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn canceling_a_sweep_cancels_its_children_and_delete_takes_them() {
    let dir = data_dir("sweep-cancel");
    let s = Server::start(&dir, &["--workers", "1", "--queue", "3"]);
    let c = reqwest::Client::new();
    let long: Value = serde_json::from_str(&long_job()).unwrap();
    let (code, _, acc) = post_sweep(
        &c,
        &s,
        &json!({"template": long,
        "parameters": {"network.seed": [1, 2, 3]}}),
        None,
    )
    .await;
    assert_eq!(code, 202, "{acc}");
    let id = acc["id"].as_str().unwrap().to_string();
    let jobs = sweep_jobs(&acc);
    wait_status(&c, &s, &jobs[0], "running", 60).await;
    assert_eq!(
        wait_sweep(&c, &s, &id, "running", 5).await["counts"]["queued"],
        2
    );
    // two more children fit the queue but not its room now: the whole sweep
    // is refused for later, and nothing of it is stored
    let (code, h, e) = post_sweep(
        &c,
        &s,
        &json!({"template": template(), "parameters": {"network.seed": [1, 2]}}),
        None,
    )
    .await;
    assert_eq!(code, 503, "{e}");
    assert_eq!(e["error"]["code"], "queue_full");
    assert!(h.contains_key("retry-after"));
    assert_eq!(get_json(&c, &s.url("/jobs")).await["total"], 3);

    let r = c
        .delete(s.url(&format!("/sweeps/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 409);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "sweep_not_finished");
    for j in &jobs {
        assert_eq!(
            status(&c, &s.url(&format!("/jobs/{j}"))).await,
            200,
            "nothing deleted"
        );
    }

    let r = c
        .post(s.url(&format!("/sweeps/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    let v = wait_sweep(&c, &s, &id, "canceled", 30).await;
    assert_eq!(v["counts"]["canceled"], 3, "{v}");
    for j in &jobs {
        assert_eq!(
            get_json(&c, &s.url(&format!("/jobs/{j}"))).await["status"],
            "canceled"
        );
    }
    // the stream of an ended sweep replays and ends
    let events = follow(&c, &s.url(&format!("/sweeps/{id}/events")), None, 10_000).await;
    assert_eq!(events.last().unwrap().data, json!({"status": "canceled"}));
    assert_eq!(
        events
            .iter()
            .filter(|e| e.event == "status" && e.data["data"]["status"] == "canceled")
            .count(),
        3
    );

    let r = c
        .delete(s.url(&format!("/sweeps/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 204);
    assert_eq!(status(&c, &s.url(&format!("/sweeps/{id}"))).await, 404);
    for j in &jobs {
        assert_eq!(status(&c, &s.url(&format!("/jobs/{j}"))).await, 404);
    }
    let r = c
        .delete(s.url(&format!("/sweeps/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retention_takes_a_sweep_with_the_last_of_its_children() {
    let dir = data_dir("sweep-retention");
    let s = Server::start(&dir, &["--workers", "1", "--keep-max", "2"]);
    let c = reqwest::Client::new();
    let (code, _, acc) = post_sweep(
        &c,
        &s,
        &json!({"template": template(), "parameters": {"network.seed": [1, 2]}}),
        None,
    )
    .await;
    assert_eq!(code, 202, "{acc}");
    let id = acc["id"].as_str().unwrap().to_string();
    wait_sweep(&c, &s, &id, "succeeded", 30).await;
    // each newer job pushes a child out; the sweep says so, and goes with
    // the last one
    for k in 1..=2 {
        let (code, j) = post(&c, &s, &template().to_string()).await;
        assert_eq!(code, 202, "{j}");
        wait_status(&c, &s, j["id"].as_str().unwrap(), "succeeded", 30).await;
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let r = c.get(s.url(&format!("/sweeps/{id}"))).send().await.unwrap();
            let code = r.status().as_u16();
            let v: Value = r.json().await.unwrap();
            if k == 1 && code == 200 && v["counts"]["deleted"] == 1 {
                assert_eq!(v["status"], "succeeded", "{v}");
                assert_eq!(v["children"].as_array().unwrap().len(), 1, "{v}");
                break;
            }
            if k == 2 && code == 404 {
                break;
            }
            assert!(Instant::now() < deadline, "after {k} jobs: {code} {v}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
    assert_eq!(get_json(&c, &s.url("/jobs")).await["total"], 2);
}
