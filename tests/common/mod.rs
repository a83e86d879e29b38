//! What the service tests share: the real `msm serve` binary on a free 127.0.0.1
//! port with its own data directory (`msm::testing::Server`), driven over HTTP
//! with reqwest.
#![allow(dead_code)]

pub mod postgres;

use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

use futures_util::StreamExt;
use serde_json::{json, Value};

/// `msm::testing::Server` on a data directory the test names (kept, so a
/// test can restart a server on it), with this crate's own binary.
pub struct Server {
    /// The process, by its id (`s.child.id()`).
    pub child: Process,
    pub base: String,
    inner: msm::testing::Server,
}

/// The server's process id.
pub struct Process(u32);

impl Process {
    pub fn id(&self) -> u32 {
        self.0
    }
}

/// A server process started and not yet listening.
pub type Spawned = msm::testing::Starting;

impl Server {
    pub fn start(data: &Path, extra: &[&str]) -> Server {
        Server::start_env(data, extra, &[])
    }

    /// `start` with environment variables (e.g. MSM_TOKEN).
    pub fn start_env(data: &Path, extra: &[&str], env: &[(&str, &str)]) -> Server {
        Server::listening(Server::spawn(data, extra, env))
    }

    /// Start the process without waiting for it to listen (several servers
    /// starting together): then [`Server::listening`].
    pub fn spawn(data: &Path, extra: &[&str], env: &[(&str, &str)]) -> Spawned {
        let mut b = msm::testing::Server::with_binary(env!("CARGO_BIN_EXE_msm"))
            .data_dir(data)
            .args(extra);
        for (k, v) in env {
            b = b.env(k, v);
        }
        b.spawn().expect("msm serve starts")
    }

    /// A spawned server once it listens.
    pub fn listening(spawned: Spawned) -> Server {
        let inner = spawned.listening().expect("msm serve listens");
        Server {
            child: Process(inner.pid()),
            base: inner.base().to_string(),
            inner,
        }
    }

    pub fn url(&self, path: &str) -> String {
        self.inner.url(path)
    }

    /// A graceful stop: SIGTERM, then wait for the process to end.
    pub async fn terminate(&mut self) -> std::process::ExitStatus {
        self.inner.terminate().await.expect("server stops")
    }

    /// A real kill (SIGKILL), not a graceful stop.
    pub fn kill(self) {
        self.inner.kill().expect("server killed");
    }
}

/// The base URL a starting `msm serve` prints on its first line of standard
/// output (`msm listening on http://127.0.0.1:PORT`).
pub fn listening_base(child: &mut Child) -> String {
    msm::testing::base_url_of(child).expect("msm serve listens")
}

pub fn data_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("msm-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

pub fn example(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/api/examples/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// A job that runs for seconds (a 150 000-node random network).
pub fn long_job() -> String {
    json!({"name": "long", "network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
        "nodes": 150000, "seed": 1}, "shape": {"kind": "box", "size": [60, 45, 45]},
        "material": {"youngs_modulus": 100}, "scenes": [{"kind": "moduli"}]})
    .to_string()
}

#[derive(Debug, Clone, PartialEq)]
pub struct Sse {
    pub id: u64,
    pub event: String,
    pub data: Value,
}

/// Read an event stream to its end (or `max` events), with an overall timeout.
pub async fn follow(
    client: &reqwest::Client,
    url: &str,
    last: Option<u64>,
    max: usize,
) -> Vec<Sse> {
    let mut req = client.get(url);
    if let Some(l) = last {
        req = req.header("Last-Event-ID", l.to_string());
    }
    let resp = req.send().await.unwrap();
    assert_eq!(resp.status(), 200);
    assert!(resp.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/event-stream"));
    let mut stream = resp.bytes_stream();
    let mut buf = String::new();
    let mut out = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    let (mut id, mut event, mut data) = (0u64, String::new(), String::new());
    while let Ok(Some(chunk)) = tokio::time::timeout_at(deadline.into(), stream.next()).await {
        buf.push_str(&String::from_utf8_lossy(&chunk.unwrap()));
        while let Some(pos) = buf.find('\n') {
            let line: String = buf.drain(..=pos).collect();
            let line = line.trim_end_matches(['\n', '\r']);
            if line.is_empty() {
                if !event.is_empty() {
                    out.push(Sse {
                        id,
                        event: std::mem::take(&mut event),
                        data: serde_json::from_str(&data).unwrap(),
                    });
                    data.clear();
                    if out.len() >= max {
                        return out;
                    }
                }
            } else if let Some(v) = line.strip_prefix("id: ") {
                id = v.parse().unwrap();
            } else if let Some(v) = line.strip_prefix("event: ") {
                event = v.to_string();
            } else if let Some(v) = line.strip_prefix("data: ") {
                data.push_str(v);
            }
        }
    }
    assert!(Instant::now() < deadline, "event stream did not end");
    out
}

/// GET a JSON document.
pub async fn get_json(client: &reqwest::Client, url: &str) -> Value {
    client.get(url).send().await.unwrap().json().await.unwrap()
}

/// GET a text body (CSV, SVG, metrics).
pub async fn get_text(client: &reqwest::Client, url: &str) -> String {
    client.get(url).send().await.unwrap().text().await.unwrap()
}

/// POST a sweep, with an Idempotency-Key if given: the status, the headers
/// (names in lower case) and the JSON answer.
pub async fn post_sweep(
    client: &reqwest::Client,
    s: &Server,
    body: &Value,
    key: Option<&str>,
) -> (u16, std::collections::HashMap<String, String>, Value) {
    let mut req = client
        .post(s.url("/sweeps"))
        .header("content-type", "application/json")
        .body(body.to_string());
    if let Some(k) = key {
        req = req.header("idempotency-key", k);
    }
    let r = req.send().await.unwrap();
    let code = r.status().as_u16();
    let headers = r
        .headers()
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_str().unwrap_or("").to_string()))
        .collect();
    (code, headers, r.json().await.unwrap_or(Value::Null))
}

/// The child job ids of a sweep's 202 answer, in order.
pub fn sweep_jobs(accepted: &Value) -> Vec<String> {
    accepted["jobs"]
        .as_array()
        .expect("a sweep's jobs")
        .iter()
        .map(|j| j.as_str().unwrap().to_string())
        .collect()
}

pub async fn status(client: &reqwest::Client, url: &str) -> u16 {
    client.get(url).send().await.unwrap().status().as_u16()
}

pub async fn post(client: &reqwest::Client, s: &Server, body: &str) -> (u16, Value) {
    let r = client
        .post(s.url("/jobs"))
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .await
        .unwrap();
    let code = r.status().as_u16();
    if code == 202 {
        follows_schema(body);
    }
    (code, r.json().await.unwrap_or(Value::Null))
}

/// Every job the server accepts follows `api/job.schema.json`, as an
/// independent validator reads it.
pub fn follows_schema(body: &str) {
    static SCHEMA: std::sync::OnceLock<jsonschema::Validator> = std::sync::OnceLock::new();
    let v = SCHEMA.get_or_init(|| {
        let path = format!("{}/api/job.schema.json", env!("CARGO_MANIFEST_DIR"));
        let schema: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        jsonschema::draft202012::new(&schema).unwrap()
    });
    let job: Value = serde_json::from_str(body).expect("an accepted job is JSON");
    let errors: Vec<String> = v
        .iter_errors(&job)
        .map(|e| format!("{}: {e}", e.instance_path))
        .collect();
    assert!(
        errors.is_empty(),
        "the server accepted a job that breaks its schema: {errors:?}\n{body}"
    );
}

pub async fn wait_status(
    client: &reqwest::Client,
    s: &Server,
    id: &str,
    want: &str,
    secs: u64,
) -> Value {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let j = get_json(client, &s.url(&format!("/jobs/{id}"))).await;
        if j["status"] == want {
            return j;
        }
        assert!(
            Instant::now() < deadline,
            "job {id} still {} (wanted {want})",
            j["status"]
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// A finished job's log ends with its result (or error) then its one terminal
/// status event; returns that second-to-last event and checks there is exactly
/// one terminal status event.
pub fn ending<'a>(events: &'a [Sse], status: &str) -> &'a Sse {
    let last = events.last().expect("events");
    assert_eq!(
        (last.event.as_str(), last.data["status"].as_str()),
        ("status", Some(status)),
        "{events:?}"
    );
    assert_eq!(terminal_count(events), 1, "{events:?}");
    &events[events.len().saturating_sub(2)]
}

/// How many terminal status events a log holds.
pub fn terminal_count(events: &[Sse]) -> usize {
    events
        .iter()
        .filter(|e| {
            e.event == "status"
                && ["succeeded", "failed", "canceled"]
                    .contains(&e.data["status"].as_str().unwrap_or(""))
        })
        .count()
}
