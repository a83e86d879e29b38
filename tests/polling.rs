//! Polling made cheap: the `ETag` of a job, of a page of jobs and of a sweep,
//! answered `304` while nothing changed; `?view=summary` without the arrays
//! that grow with the job; the `Cache-Control` of each endpoint.

mod common;

use common::*;
use serde_json::{json, Value};

async fn get(c: &reqwest::Client, url: &str, tag: Option<&str>) -> reqwest::Response {
    let mut r = c.get(url);
    if let Some(t) = tag {
        r = r.header("if-none-match", t);
    }
    r.send().await.unwrap()
}

fn header(r: &reqwest::Response, name: &str) -> String {
    r.headers()
        .get(name)
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default()
}

#[tokio::test]
async fn a_job_and_the_list_answer_304_while_unchanged() {
    let s = Server::start(&data_dir("etag"), &[]);
    let c = reqwest::Client::new();
    let (code, body) = post(&c, &s, &example("cantilever.json")).await;
    assert_eq!(code, 202, "{body}");
    let id = body["id"].as_str().unwrap().to_string();
    let url = s.url(&format!("/jobs/{id}"));
    wait_status(&c, &s, &id, "succeeded", 120).await;

    // a finished job: tagged, revalidated, and 304 with no body for its tag
    let first = get(&c, &url, None).await;
    assert_eq!(first.status(), 200);
    let tag = header(&first, "etag");
    assert!(tag.starts_with("W/\""), "{tag}");
    assert_eq!(header(&first, "cache-control"), "no-cache");
    let full: Value = first.json().await.unwrap();
    let again = get(&c, &url, Some(&tag)).await;
    assert_eq!(again.status(), 304);
    assert_eq!(header(&again, "etag"), tag);
    assert!(again.bytes().await.unwrap().is_empty());
    // a stale tag, or one of several, is answered as it should be
    assert_eq!(get(&c, &url, Some("W/\"0\"")).await.status(), 200);
    let several = format!("W/\"0\", {tag}");
    assert_eq!(get(&c, &url, Some(&several)).await.status(), 304);
    // the same body gzipped keeps its (weak) tag
    let gz = c
        .get(&url)
        .header("accept-encoding", "gzip")
        .header("if-none-match", &tag)
        .send()
        .await
        .unwrap();
    assert_eq!(gz.status(), 304);

    // the summary: every scalar of the full result, none of the profiles
    let r = get(&c, &format!("{url}?view=summary"), None).await;
    assert_eq!(r.status(), 200);
    let summary_tag = header(&r, "etag");
    assert_ne!(summary_tag, tag, "two representations, two tags");
    let summary: Value = r.json().await.unwrap();
    assert_eq!(
        summary["omitted"],
        json!(["scenes.0.profile", "scenes.1.profile"])
    );
    let mut expected = full.clone();
    for scene in expected["result"]["scenes"].as_array_mut().unwrap() {
        assert!(scene["profile"].as_array().unwrap().len() > 8);
        scene.as_object_mut().unwrap().remove("profile");
    }
    expected["omitted"] = summary["omitted"].clone();
    assert_eq!(summary, expected);
    // the profiles are what a summary leaves out (each scene's `validity`,
    // a few conditions in words, stays)
    assert!(summary.to_string().len() < full.to_string().len());
    let r = get(&c, &format!("{url}?view=summary"), Some(&summary_tag)).await;
    assert_eq!(r.status(), 304);
    assert_eq!(
        get(&c, &format!("{url}?view=full"), Some(&tag))
            .await
            .status(),
        304
    );
    // a bad view is named
    let bad = get(&c, &format!("{url}?view=tiny"), None).await;
    assert_eq!(bad.status(), 400);
    assert_eq!(header(&bad, "cache-control"), "no-store");
    assert!(bad.text().await.unwrap().contains("view"));

    // the list: 304 until a job is added, then a new tag
    let list = s.url("/jobs");
    let r = get(&c, &list, None).await;
    assert_eq!(header(&r, "cache-control"), "no-cache");
    let list_tag = header(&r, "etag");
    assert_eq!(get(&c, &list, Some(&list_tag)).await.status(), 304);
    let (code, _) = post(&c, &s, &example("bar-s18.json")).await;
    assert_eq!(code, 202);
    let r = get(&c, &list, Some(&list_tag)).await;
    assert_eq!(r.status(), 200);
    assert_ne!(header(&r, "etag"), list_tag);
    // a tag names a body, whichever query produced it
    let r = get(&c, &s.url("/jobs?status=failed"), Some(&list_tag)).await;
    assert_eq!(r.status(), 200);

    // cache lifetimes that fit each endpoint
    for (path, want) in [
        ("/health", "no-store"),
        ("/metrics", "no-store"),
        ("/openapi.json", "no-cache"),
        ("/jobs/nope", "no-store"),
    ] {
        assert_eq!(
            header(&get(&c, &s.url(path), None).await, "cache-control"),
            want,
            "{path}"
        );
    }
    let posted = c
        .post(s.url("/jobs"))
        .header("content-type", "application/json")
        .body(example("bar-s18.json"))
        .send()
        .await
        .unwrap();
    assert_eq!(header(&posted, "cache-control"), "no-store");
}

#[tokio::test]
async fn an_artifact_is_kept_a_while_and_a_running_job_changes_its_tag() {
    let s = Server::start(&data_dir("etag-artifact"), &[]);
    let c = reqwest::Client::new();
    let job = json!({"name": "with-files", "network": {"kind": "cubic", "spacing": 1},
        "shape": {"kind": "box", "size": [4, 4, 8]}, "material": {"youngs_modulus": 1},
        "scenes": [{"kind": "uniaxial", "axis": "z"}], "artifacts": ["json"]});
    let (code, body) = post(&c, &s, &job.to_string()).await;
    assert_eq!(code, 202, "{body}");
    let id = body["id"].as_str().unwrap().to_string();
    let done = wait_status(&c, &s, &id, "succeeded", 120).await;
    let name = done["result"]["artifacts"][0]["name"].as_str().unwrap();
    let r = get(&c, &s.url(&format!("/jobs/{id}/artifacts/{name}")), None).await;
    assert_eq!(r.status(), 200);
    assert_eq!(header(&r, "cache-control"), "private, max-age=300");

    // a running job's tag follows its progress, not its ETA (recomputed at
    // every read): polls between two progress updates are answered 304
    let (code, body) = post(&c, &s, &long_job()).await;
    assert_eq!(code, 202);
    let id = body["id"].as_str().unwrap().to_string();
    let url = s.url(&format!("/jobs/{id}"));
    wait_status(&c, &s, &id, "running", 60).await;
    let mut tag = header(&get(&c, &url, None).await, "etag");
    let (mut unchanged, mut moved) = (0, 0);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while unchanged == 0 || moved == 0 {
        assert!(
            std::time::Instant::now() < deadline,
            "{unchanged} polls unchanged, {moved} moved"
        );
        let r = get(&c, &url, Some(&tag)).await;
        match r.status().as_u16() {
            304 => unchanged += 1,
            200 => {
                let t = header(&r, "etag");
                assert_ne!(t, tag, "a 200 to a matching tag");
                let job: Value = r.json().await.unwrap();
                assert!(job["progress"]["fraction"].is_number());
                tag = t;
                moved += 1;
            }
            other => panic!("GET {url}: {other}"),
        }
        tokio::time::sleep(std::time::Duration::from_millis(40)).await;
    }
    c.post(s.url(&format!("/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    let ended = wait_status(&c, &s, &id, "canceled", 60).await;
    let r = get(&c, &url, None).await;
    let t2 = header(&r, "etag");
    let body: Value = r.json().await.unwrap();
    assert_eq!(body, ended);
    assert_eq!(get(&c, &url, Some(&t2)).await.status(), 304);
}
