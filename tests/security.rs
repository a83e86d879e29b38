//! The service's security defaults against the real server: the bearer token,
//! the job body's media type, CORS, the header and body timeouts, the
//! connection cap, and error bodies that reveal no server path or SQL.

mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use common::*;
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

const TOKEN: &str = "s3cret-token-0123456789";

fn job_json() -> String {
    example("bar-s18.json")
}

async fn post_as(
    c: &reqwest::Client,
    s: &Server,
    content_type: Option<&str>,
    token: Option<&str>,
) -> reqwest::Response {
    let mut req = c.post(s.url("/jobs")).body(job_json());
    if let Some(t) = content_type {
        req = req.header("content-type", t);
    }
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    req.send().await.unwrap()
}

/// Send `method path` with an optional Authorization header; the status and body.
async fn call(
    c: &reqwest::Client,
    s: &Server,
    method: &str,
    path: &str,
    auth: Option<&str>,
) -> (u16, reqwest::header::HeaderMap, Value) {
    let mut req = c.request(method.parse().unwrap(), s.url(path));
    if let Some(a) = auth {
        req = req.header("authorization", a);
    }
    if method == "POST" {
        req = req
            .header("content-type", "application/json")
            .body(job_json());
    }
    let r = req.send().await.unwrap();
    let code = r.status().as_u16();
    let headers = r.headers().clone();
    let text = r.text().await.unwrap();
    (
        code,
        headers,
        serde_json::from_str(&text).unwrap_or(Value::Null),
    )
}

#[tokio::test]
async fn the_token_guards_every_endpoint_but_health_metrics_and_the_document() {
    // the token comes from the environment, as in the container
    let s = Server::start_env(
        &data_dir("sec-token"),
        &["--cors-origin", "http://app.example"],
        &[("MSM_TOKEN", TOKEN)],
    );
    let c = reqwest::Client::new();
    let good = format!("Bearer {TOKEN}");
    let r = post_as(&c, &s, Some("application/json"), Some(TOKEN)).await;
    assert_eq!(r.status(), 202);
    let id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let protected = [
        ("GET", "/jobs".to_string()),
        ("POST", "/jobs".to_string()),
        ("GET", format!("/jobs/{id}")),
        ("DELETE", format!("/jobs/{id}")),
        ("GET", format!("/jobs/{id}/events")),
        ("POST", format!("/jobs/{id}/cancel")),
        ("GET", format!("/jobs/{id}/artifacts/scene-0.json")),
        ("GET", "/no/such/endpoint".to_string()),
    ];
    let wrong = [
        None,
        Some("Bearer wrong-token-0123456789".to_string()),
        Some(format!("Bearer {TOKEN}x")),
        Some(format!("Basic {TOKEN}")),
        Some(TOKEN.to_string()),
    ];
    for (method, path) in &protected {
        for auth in &wrong {
            let (code, h, b) = call(&c, &s, method, path, auth.as_deref()).await;
            assert_eq!(code, 401, "{method} {path} with {auth:?}: {b}");
            assert_eq!(b["error"]["code"], "unauthorized", "{method} {path}");
            assert!(
                h["www-authenticate"]
                    .to_str()
                    .unwrap()
                    .starts_with("Bearer"),
                "{method} {path}"
            );
        }
    }
    // with the token: the endpoints answer as usual (DELETE last: it may
    // remove the job if it has already finished)
    for (method, path) in protected.iter().filter(|(m, _)| *m != "DELETE") {
        let (code, _, b) = call(&c, &s, method, path, Some(&good)).await;
        assert_ne!(code, 401, "{method} {path}: {b}");
    }
    assert_eq!(call(&c, &s, "GET", "/jobs", Some(&good)).await.0, 200);
    assert_eq!(
        call(&c, &s, "GET", &format!("/jobs/{id}"), Some(&good))
            .await
            .0,
        200
    );
    // the scheme is case-insensitive
    let lower = format!("bearer {TOKEN}");
    assert_eq!(call(&c, &s, "GET", "/jobs", Some(&lower)).await.0, 200);
    // open endpoints
    assert_eq!(call(&c, &s, "GET", "/health", None).await.0, 200);
    assert_eq!(call(&c, &s, "GET", "/metrics", None).await.0, 200);
    // the API's description is public: a client generator fetches it first
    for doc in ["/openapi.json", "/openapi.yaml"] {
        assert_eq!(call(&c, &s, "GET", doc, None).await.0, 200, "{doc}");
    }
    // EventSource cannot set headers: the stream takes ?token=, nothing else does
    let events = follow(
        &c,
        &s.url(&format!("/jobs/{id}/events?token={TOKEN}")),
        None,
        usize::MAX,
    )
    .await;
    assert_eq!(ending(&events, "succeeded").event, "result");
    let (code, _, _) = call(
        &c,
        &s,
        "GET",
        &format!("/jobs/{id}/events?token=wrong-token-0123456789"),
        None,
    )
    .await;
    assert_eq!(code, 401);
    let (code, _, _) = call(&c, &s, "GET", &format!("/jobs/{id}?token={TOKEN}"), None).await;
    assert_eq!(code, 401);
    // the job has ended: with the token, DELETE removes it
    let (code, _, b) = call(&c, &s, "DELETE", &format!("/jobs/{id}"), Some(&good)).await;
    assert_eq!(code, 204, "{b}");
    // a CORS preflight carries no credentials and is answered without them
    let r = c
        .request(reqwest::Method::OPTIONS, s.url("/jobs"))
        .header("origin", "http://app.example")
        .header("access-control-request-method", "POST")
        .header(
            "access-control-request-headers",
            "authorization, content-type",
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.headers()["access-control-allow-origin"],
        "http://app.example"
    );
    let allowed = r.headers()["access-control-allow-headers"]
        .to_str()
        .unwrap()
        .to_ascii_lowercase();
    assert!(
        allowed.contains("authorization") && allowed.contains("content-type"),
        "{allowed}"
    );
    // a 401 also carries the CORS headers, so the page can read it
    let r = c
        .get(s.url("/jobs"))
        .header("origin", "http://app.example")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 401);
    assert_eq!(
        r.headers()["access-control-allow-origin"],
        "http://app.example"
    );
}

#[tokio::test]
async fn jobs_must_be_sent_as_json_and_cors_is_off_by_default() {
    let s = Server::start(&data_dir("sec-ctype"), &[]);
    let c = reqwest::Client::new();
    for ctype in [
        None,
        Some("text/plain"),
        Some("application/x-www-form-urlencoded"),
        Some("application/json; charset=latin1"),
    ] {
        let r = post_as(&c, &s, ctype, None).await;
        assert_eq!(r.status(), 415, "{ctype:?}");
        assert_eq!(r.headers()["accept-post"], "application/json");
        let b: Value = r.json().await.unwrap();
        assert_eq!(b["error"]["code"], "unsupported_media_type", "{ctype:?}");
        assert_eq!(b["error"]["field"], "content-type");
    }
    let mut ids = Vec::new();
    for ctype in [
        "application/json",
        "application/json; charset=utf-8",
        "Application/JSON;charset=UTF-8",
    ] {
        let r = post_as(&c, &s, Some(ctype), None).await;
        assert_eq!(r.status(), 202, "{ctype}");
        ids.push(r.json::<Value>().await.unwrap()["id"].clone());
    }
    // the refused ones left nothing behind
    let list = get_json(&c, &s.url("/jobs")).await;
    assert_eq!(list["jobs"].as_array().unwrap().len(), 3, "{list}");
    // no CORS header for any origin, and no preflight approval
    let r = c
        .get(s.url("/health"))
        .header("origin", "http://evil.example")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(r.headers().get("access-control-allow-origin").is_none());
    let r = c
        .request(reqwest::Method::OPTIONS, s.url("/jobs"))
        .header("origin", "http://evil.example")
        .header("access-control-request-method", "POST")
        .send()
        .await
        .unwrap();
    assert!(r.headers().get("access-control-allow-origin").is_none());
    assert!(r.headers().get("access-control-allow-methods").is_none());
}

#[tokio::test]
async fn a_configured_origin_is_the_only_one_allowed() {
    let s = Server::start(
        &data_dir("sec-cors"),
        &[
            "--cors-origin",
            "https://a.example",
            "--cors-origin",
            "http://b.example:8000",
        ],
    );
    let c = reqwest::Client::new();
    for (origin, allowed) in [
        ("https://a.example", true),
        ("http://b.example:8000", true),
        ("http://a.example", false),
        ("https://a.example.evil", false),
        ("null", false),
    ] {
        let r = c
            .get(s.url("/health"))
            .header("origin", origin)
            .send()
            .await
            .unwrap();
        let got = r.headers().get("access-control-allow-origin");
        if allowed {
            assert_eq!(got.unwrap(), origin);
        } else {
            assert!(got.is_none(), "{origin}");
        }
    }
}

#[test]
fn bad_security_flags_stop_the_server_before_it_starts() {
    for args in [
        &["--token", "short"][..],
        &["--token", "has a space in it, sixteen+"],
        &["--cors-origin", "*"],
        &["--cors-origin", "app.example"],
        &["--cors-origin", "https://app.example/path"],
        &["--header-timeout-seconds", "0"],
        &["--max-connections", "0"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_msm"))
            .args(["serve", "--port", "0", "--data"])
            .arg(data_dir("sec-flags"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("invalid"), "{args:?}: {err}");
        assert!(err.contains(args[0]), "{args:?}: {err}");
        // the token never appears in the message
        if args[0] == "--token" {
            assert!(!err.contains(args[1]), "{err}");
        }
    }
}

/// Wait until the server closes `stream`, writing `dribble` bytes every 200 ms
/// meanwhile; how long that took (None: still open after `limit`).
async fn time_until_closed(
    stream: &mut TcpStream,
    dribble: &[u8],
    limit: Duration,
) -> Option<Duration> {
    let t = Instant::now();
    let mut buf = [0u8; 1024];
    while t.elapsed() < limit {
        match tokio::time::timeout(Duration::from_millis(200), stream.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => return Some(t.elapsed()),
            Ok(Ok(_)) => {} // a 408 or an error page before the close is fine
            Err(_) => {
                if stream.write_all(dribble).await.is_err() {
                    return Some(t.elapsed());
                }
            }
        }
    }
    None
}

#[tokio::test]
async fn slow_clients_time_out_but_long_streams_do_not() {
    let s = Server::start(
        &data_dir("sec-slow"),
        &[
            "--header-timeout-seconds",
            "1",
            "--request-timeout-seconds",
            "1",
        ],
    );
    let addr = s.base.strip_prefix("http://").unwrap().to_string();
    let c = reqwest::Client::new();
    // an event stream longer than both timeouts runs to its end
    let (code, b) = post(&c, &s, &long_job()).await;
    assert_eq!(code, 202, "{b}");
    let id = b["id"].as_str().unwrap().to_string();
    let stream = {
        let (c, url) = (c.clone(), s.url(&format!("/jobs/{id}/events")));
        tokio::spawn(async move {
            let t = Instant::now();
            (follow(&c, &url, None, usize::MAX).await, t.elapsed())
        })
    };
    // slowloris: headers dribbled a line at a time are cut off after ~1 s
    let mut slow = TcpStream::connect(&addr).await.unwrap();
    slow.write_all(b"GET /health HTTP/1.1\r\nHost: x\r\n")
        .await
        .unwrap();
    let took = time_until_closed(&mut slow, b"X-Slow: 1\r\n", Duration::from_secs(5))
        .await
        .expect("a slow client is disconnected");
    assert!(took >= Duration::from_millis(800), "{took:?}");
    // a client that connects and sends nothing is cut off too
    let mut silent = TcpStream::connect(&addr).await.unwrap();
    assert!(time_until_closed(&mut silent, b"", Duration::from_secs(5))
        .await
        .is_some());
    // a slow body gets 408 after the request timeout and nothing is stored
    let mut body = TcpStream::connect(&addr).await.unwrap();
    body.write_all(
        b"POST /jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 500\r\n\r\n{\"name\": \"slow\",",
    )
    .await
    .unwrap();
    let mut answer = Vec::new();
    let t = Instant::now();
    let _ = tokio::time::timeout(Duration::from_secs(5), body.read_to_end(&mut answer)).await;
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("request_timeout"), "{answer}");
    assert!(t.elapsed() < Duration::from_secs(4));
    let list = get_json(&c, &s.url("/jobs")).await;
    assert_eq!(list["jobs"].as_array().unwrap().len(), 1, "{list}");
    let (events, took) = stream.await.unwrap();
    assert_eq!(ending(&events, "succeeded").event, "result");
    assert!(
        took > Duration::from_secs(1),
        "the stream took only {took:?}"
    );
}

async fn get_health(stream: &mut TcpStream) -> String {
    stream
        .write_all(b"GET /health HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    let mut buf = vec![0u8; 4096];
    let n = stream.read(&mut buf).await.unwrap();
    String::from_utf8_lossy(&buf[..n]).into_owned()
}

#[tokio::test]
async fn the_connection_cap_holds_the_next_connection_until_one_closes() {
    let s = Server::start(&data_dir("sec-cap"), &["--max-connections", "2"]);
    let addr = s.base.strip_prefix("http://").unwrap().to_string();
    let mut first = TcpStream::connect(&addr).await.unwrap();
    let mut second = TcpStream::connect(&addr).await.unwrap();
    assert!(get_health(&mut first).await.starts_with("HTTP/1.1 200"));
    assert!(get_health(&mut second).await.starts_with("HTTP/1.1 200"));
    // both stay open (keep-alive); the third waits in the backlog
    let mut third = TcpStream::connect(&addr).await.unwrap();
    let waiting = tokio::time::timeout(Duration::from_millis(700), get_health(&mut third)).await;
    assert!(
        waiting.is_err(),
        "connection 3 was served while 2 were open"
    );
    drop(first);
    let mut buf = vec![0u8; 4096];
    let n = tokio::time::timeout(Duration::from_secs(3), third.read(&mut buf))
        .await
        .expect("connection 3 is served once one closes")
        .unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 200"));
    assert!(get_health(&mut second).await.starts_with("HTTP/1.1 200"));
}

fn assert_no_internals(body: &str, data: &std::path::Path) {
    let canonical = data.canonicalize().unwrap();
    for secret in [
        data.to_string_lossy().as_ref(),
        canonical.to_string_lossy().as_ref(),
        std::env::temp_dir().to_string_lossy().as_ref(),
        "msm.db",
        "sqlite",
        "SQL",
        "database",
    ] {
        assert!(!body.contains(secret), "{secret:?} in {body}");
    }
}

#[tokio::test]
async fn error_bodies_name_no_path_and_no_sqlite_internals() {
    // artifacts cannot be written: `artifacts` is a file, not a directory
    let data = data_dir("sec-paths");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::write(data.join("artifacts"), "not a directory").unwrap();
    let s = Server::start(&data, &[]);
    let c = reqwest::Client::new();
    let (code, b) = post(&c, &s, &example("cantilever.json")).await;
    assert_eq!(code, 202, "{b}");
    let id = b["id"].as_str().unwrap().to_string();
    let job = wait_status(&c, &s, &id, "failed", 60).await;
    assert_eq!(job["error"]["stage"], "artifacts", "{job}");
    let text = c
        .get(s.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_no_internals(&text, &data);
    let events = follow(&c, &s.url(&format!("/jobs/{id}/events")), None, usize::MAX).await;
    let error = events.iter().find(|e| e.event == "error").unwrap();
    assert_no_internals(&error.data.to_string(), &data);
    // the store fails: another process holds the write lock past the busy timeout
    let db = rusqlite::Connection::open(data.join("msm.db")).unwrap();
    db.execute_batch("BEGIN EXCLUSIVE").unwrap();
    let r = c
        .post(s.url("/jobs"))
        .header("content-type", "application/json")
        .body(job_json())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 500);
    let request_id = r.headers()["x-request-id"].to_str().unwrap().to_string();
    let text = r.text().await.unwrap();
    let b: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(b["error"]["code"], "internal");
    assert_eq!(b["error"]["request_id"], request_id.as_str());
    assert_no_internals(&text, &data);
    db.execute_batch("ROLLBACK").unwrap();
    // the server carries on
    let (code, b) = post(&c, &s, &job_json()).await;
    assert_eq!(code, 202, "{b}");
}
