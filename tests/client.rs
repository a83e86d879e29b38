//! `msm::client` against real servers (`msm::testing::Server`): submit,
//! follow, wait, the typed result and its JSON, artifacts, cancel, delete,
//! list, the service's errors typed; event streams resumed after the
//! connection drops (a proxy in the test cuts them), with every event once
//! and in order; `msm submit`, with and without `--follow`. Also every
//! example's result read back as the library's types, unchanged.

mod common;

use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use serde_json::{json, Value};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

use msm::client::{Client, Error, Event, EventData, JobStatus, ListQuery, Retry};
use msm::testing::Server;

const BIN: &str = env!("CARGO_BIN_EXE_msm");

/// A server of this crate's binary with `args`.
fn server(args: &[&str]) -> Server {
    Server::with_binary(BIN)
        .args(args)
        .start()
        .expect("msm serve starts")
}

/// A small job with two scenes and a few artifact files (a few hundred
/// nodes).
fn small_job(name: &str) -> Value {
    json!({"name": name,
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250},
        "scenes": [{"kind": "moduli"}, {"kind": "cantilever", "force": 0.1, "direction": "-y"}],
        "artifacts": ["summary", "vtu", "json"]})
}

/// A job that runs for about a second with a progress event per step.
fn drying_job() -> Value {
    let text = common::example("drying-cubic.json");
    serde_json::from_str(&text).unwrap()
}

/// Every event of a job as (id, kind, data), as a plain SSE reader sees it
/// without Last-Event-ID.
async fn replay(server: &Server, id: &str) -> Vec<(u64, String, Value)> {
    let c = reqwest::Client::new();
    common::follow(
        &c,
        &server.url(&format!("/jobs/{id}/events")),
        None,
        usize::MAX,
    )
    .await
    .into_iter()
    .map(|e| (e.id, e.event, e.data))
    .collect()
}

fn as_tuples(events: &[Event]) -> Vec<(u64, String, Value)> {
    events
        .iter()
        .map(|e| (e.id, e.kind().to_string(), e.to_json()))
        .collect()
}

async fn raw_json(server: &Server, path: &str) -> Value {
    reqwest::get(server.url(path))
        .await
        .unwrap()
        .json()
        .await
        .unwrap()
}

fn api(e: Error) -> msm::client::ApiError {
    match e {
        Error::Api(a) => a,
        other => panic!("expected an error answer, got {other:?}"),
    }
}

#[tokio::test]
async fn a_job_submitted_followed_and_read_back() {
    let s = server(&["--workers", "1"]);
    let client = s.client();
    let id = client.submit(small_job("client-small")).await.unwrap();

    // the live stream: increasing ids, scenes, the result, then the end
    let mut stream = client.events(&id);
    let mut events = Vec::new();
    while let Some(e) = stream.next().await {
        events.push(e.unwrap());
    }
    assert!(events.windows(2).all(|w| w[0].id < w[1].id));
    assert_eq!(stream.reconnects(), 0);
    assert_eq!(stream.last_event_id(), Some(events.last().unwrap().id));
    assert_eq!(events[0].status(), Some(JobStatus::Queued));
    let last = events.last().unwrap();
    assert_eq!(last.status(), Some(JobStatus::Succeeded));
    assert!(matches!(
        events[events.len() - 2].data,
        EventData::Result(_)
    ));
    let scenes: Vec<usize> = events
        .iter()
        .filter_map(|e| match &e.data {
            EventData::Scene(s) => Some(s.index),
            _ => None,
        })
        .collect();
    assert_eq!(scenes, [0, 1]);
    let progress = events
        .iter()
        .find_map(|e| match &e.data {
            EventData::Progress(p) => Some(p.clone()),
            _ => None,
        })
        .expect("progress events");
    assert!((0.0..=1.0).contains(&progress.fraction));
    // the typed events are the server's JSON, unchanged
    let whole = replay(&s, &id).await;
    assert_eq!(as_tuples(&events), whole);
    // after an event: the rest; after the last: nothing, and no error
    let third = events[2].id;
    let mut rest = Vec::new();
    let mut after = client.events_after(&id, third);
    while let Some(e) = after.next().await {
        rest.push(e.unwrap());
    }
    assert_eq!(as_tuples(&rest), whole[3..].to_vec());
    let mut after = client.events_after(&id, events.last().unwrap().id);
    assert!(after.next().await.is_none());
    assert_eq!(after.reconnects(), 0);

    // wait on a finished job replays its log; the outcome carries the result
    let outcome = client.wait(&id).await.unwrap();
    assert_eq!(outcome.status, JobStatus::Succeeded);
    assert_eq!(outcome.last_event_id, last.id);
    let from_stream = outcome.into_result().unwrap();

    // the view and the result, typed, are the JSON the server sends
    let view = client.get(&id).await.unwrap();
    assert_eq!(view.status, JobStatus::Succeeded);
    assert_eq!(view.name.as_deref(), Some("client-small"));
    assert!(view.finished_at.is_some() && view.error.is_none());
    let result = client.result(&id).await.unwrap();
    let raw = raw_json(&s, &format!("/jobs/{id}")).await;
    assert_eq!(serde_json::to_value(&result).unwrap(), raw["result"]);
    assert_eq!(
        serde_json::to_value(&from_stream).unwrap(),
        serde_json::to_value(view.result.as_deref().unwrap()).unwrap()
    );
    assert!(matches!(
        result.scenes[1],
        msm::scenes::SceneResult::Cantilever(_)
    ));

    // artifacts: bytes and files, as the result lists them
    assert!(result.artifacts.len() >= 3, "{:?}", result.artifacts);
    let dir = std::env::temp_dir().join(format!("msm-client-dl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for a in &result.artifacts {
        let bytes = client.artifact(&id, &a.name).await.unwrap();
        assert_eq!(bytes.len() as u64, a.bytes, "{}", a.name);
        let path = dir.join(&a.name);
        let written = client.download(&id, &a.name, &path).await.unwrap();
        assert_eq!(written, a.bytes);
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
    }
    let missing = api(client.artifact(&id, "nothing.vtu").await.unwrap_err());
    assert_eq!((missing.status, missing.code()), (404, "not_found"));
    assert!(client
        .download(&id, "nothing.vtu", &dir.join("nothing.vtu"))
        .await
        .is_err());
    assert!(!dir.join("nothing.vtu").exists());
    std::fs::remove_dir_all(&dir).unwrap();

    // list: by status and name; then delete
    let page = client
        .list(&ListQuery {
            statuses: vec![JobStatus::Succeeded],
            name_prefix: Some("client-".into()),
            ..Default::default()
        })
        .await
        .unwrap();
    assert_eq!(page.total, 1);
    assert_eq!(page.jobs[0].id, id);
    assert!(page.jobs[0].result.is_none() && page.next.is_none());
    let none = client
        .list(&ListQuery {
            statuses: vec![JobStatus::Failed, JobStatus::Canceled],
            ..Default::default()
        })
        .await
        .unwrap();
    assert_eq!(none.total, 0);
    client.delete(&id).await.unwrap();
    let gone = api(client.get(&id).await.unwrap_err());
    assert_eq!((gone.status, gone.code()), (404, "not_found"));
    let gone = api(client.events(&id).next().await.unwrap().unwrap_err());
    assert_eq!(gone.status, 404);
}

#[tokio::test]
async fn the_service_errors_are_typed() {
    let s = server(&["--workers", "1", "--max-nodes", "100000"]);
    let client = s.client();
    let e = api(client.submit("{not json").await.unwrap_err());
    assert_eq!((e.status, e.code()), (400, "malformed_job"));
    assert!(e.is_input_error() && !e.is_transient());

    let mut bad = small_job("bad");
    bad["network"]["spacing"] = json!(-1);
    let e = api(client.submit(&bad).await.unwrap_err());
    assert_eq!((e.status, e.code()), (422, "invalid_job"));
    assert_eq!(e.field(), Some("network.spacing"));
    assert_eq!(e.body.constraint.as_deref(), Some("schema"));
    assert!(!e.message().is_empty());

    let mut big = small_job("big");
    big["network"]["spacing"] = json!(0.02);
    big["scenes"] = json!([{"kind": "moduli"}]);
    big.as_object_mut().unwrap().remove("artifacts");
    let e = api(client.submit(&big).await.unwrap_err());
    assert_eq!((e.status, e.code()), (422, "job_too_big"));
    assert!(e.body.estimate.unwrap() > e.body.limit.unwrap());

    let e = api(client.get("no-such-job").await.unwrap_err());
    assert_eq!((e.status, e.code()), (404, "not_found"));
    let e = api(client.cancel("no-such-job").await.unwrap_err());
    assert_eq!(e.status, 404);
    assert!(matches!(
        client.events("no-such-job").next().await,
        Some(Err(Error::Api(msm::client::ApiError { status: 404, .. })))
    ));

    // Idempotency-Key: the first job again, and a reused key refused
    let first = client
        .submit_idempotent(small_job("idem"), "client-key-1")
        .await
        .unwrap();
    assert!(!first.replayed);
    let again = client
        .submit_idempotent(small_job("idem"), "client-key-1")
        .await
        .unwrap();
    assert_eq!(again.id, first.id);
    assert!(again.replayed);
    let e = api(client
        .submit_idempotent(small_job("other"), "client-key-1")
        .await
        .unwrap_err());
    assert_eq!((e.status, e.code()), (422, "idempotency_key_reused"));
    client.wait(&first.id).await.unwrap();

    // nothing listens: a transport error, transient
    let port = TcpListener::bind("127.0.0.1:0")
        .await
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let nobody = Client::new(format!("http://127.0.0.1:{port}"));
    let e = nobody.submit(small_job("x")).await.unwrap_err();
    assert!(matches!(e, Error::Http(_)) && e.is_transient(), "{e:?}");
}

#[tokio::test]
async fn a_token_is_sent_when_given() {
    let token = "client-test-token-0123456789";
    let s = Server::with_binary(BIN).token(token).start().unwrap();
    let bare = Client::new(s.base());
    let e = api(bare.submit(small_job("t")).await.unwrap_err());
    assert_eq!((e.status, e.code()), (401, "unauthorized"));
    let wrong = Client::new(s.base()).with_token("a-wrong-token-of-some-length");
    assert_eq!(
        api(wrong.list(&ListQuery::default()).await.unwrap_err()).status,
        401
    );
    // the server's own client carries the token, for the stream too
    let client = s.client();
    let id = client.submit(small_job("t")).await.unwrap();
    let outcome = client.wait(&id).await.unwrap();
    assert_eq!(outcome.status, JobStatus::Succeeded);
    let e = api(bare.events(&id).next().await.unwrap().unwrap_err());
    assert_eq!(e.status, 401);
}

#[tokio::test]
async fn cancel_and_delete() {
    let s = server(&["--workers", "1"]);
    let client = s.client();
    let id = client.submit(common::long_job()).await.unwrap();
    assert!(matches!(
        client.result(&id).await,
        Err(Error::Unfinished { .. })
    ));
    let e = api(client.delete(&id).await.unwrap_err());
    assert_eq!((e.status, e.code()), (409, "job_not_finished"));

    // follow until it runs, cancel, and read the same stream to its end
    let mut events = client.events(&id);
    loop {
        let e = events.next().await.unwrap().unwrap();
        if e.status() == Some(JobStatus::Running) {
            break;
        }
    }
    let reply = client.cancel(&id).await.unwrap();
    assert_eq!(reply.id, id);
    assert!(
        matches!(reply.status, JobStatus::Running | JobStatus::Canceled),
        "{reply:?}"
    );
    let mut last = None;
    while let Some(e) = events.next().await {
        last = Some(e.unwrap());
    }
    assert_eq!(last.unwrap().status(), Some(JobStatus::Canceled));

    let outcome = client.wait(&id).await.unwrap();
    assert_eq!(outcome.status, JobStatus::Canceled);
    assert!(matches!(
        outcome.into_result(),
        Err(Error::Job {
            status: JobStatus::Canceled,
            ..
        })
    ));
    match client.result(&id).await {
        Err(Error::Job { id: j, status, .. }) => {
            assert_eq!((j.as_str(), status), (id.as_str(), JobStatus::Canceled))
        }
        other => panic!("{other:?}"),
    }
    // a second cancel answers the status; so does one of a finished job
    assert_eq!(
        client.cancel(&id).await.unwrap().status,
        JobStatus::Canceled
    );
    let done = client.submit(small_job("done")).await.unwrap();
    client.wait(&done).await.unwrap();
    assert_eq!(
        client.cancel(&done).await.unwrap().status,
        JobStatus::Succeeded
    );

    client.delete(&id).await.unwrap();
    assert_eq!(api(client.get(&id).await.unwrap_err()).status, 404);
    assert_eq!(api(client.delete(&id).await.unwrap_err()).status, 404);
    let page = client.list(&ListQuery::default()).await.unwrap();
    assert_eq!(
        page.jobs.iter().map(|j| j.id.as_str()).collect::<Vec<_>>(),
        [done.as_str()]
    );
}

/// What the proxy does with its n-th connection (from 0).
#[derive(Clone, Copy, Debug)]
enum Cut {
    /// Pass everything.
    Pass,
    /// Pass this many bytes of the server's answer, then close both ends.
    After(usize),
    /// Close the connection at once.
    Refuse,
}

/// A TCP proxy in front of `upstream`: its address and the count of
/// connections it took.
async fn proxy(
    upstream: SocketAddr,
    policy: impl Fn(usize) -> Cut + Send + Sync + 'static,
) -> (SocketAddr, Arc<AtomicUsize>) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let count = Arc::new(AtomicUsize::new(0));
    let seen = count.clone();
    tokio::spawn(async move {
        loop {
            let Ok((inbound, _)) = listener.accept().await else {
                return;
            };
            let n = seen.fetch_add(1, Ordering::SeqCst);
            let cut = policy(n);
            tokio::spawn(relay(inbound, upstream, cut));
        }
    });
    (addr, count)
}

async fn relay(inbound: TcpStream, upstream: SocketAddr, cut: Cut) {
    if let Cut::Refuse = cut {
        drop(inbound);
        return;
    }
    let Ok(outbound) = TcpStream::connect(upstream).await else {
        return;
    };
    let (mut ci, mut co) = inbound.into_split();
    let (mut si, mut so) = outbound.into_split();
    let up = tokio::spawn(async move {
        let _ = tokio::io::copy(&mut ci, &mut so).await;
    });
    let limit = match cut {
        Cut::After(n) => n,
        _ => usize::MAX,
    };
    let mut passed = 0usize;
    let mut buf = vec![0u8; 16 * 1024];
    loop {
        let n = match si.read(&mut buf).await {
            Ok(0) | Err(_) => break,
            Ok(n) => n,
        };
        let take = n.min(limit - passed);
        if co.write_all(&buf[..take]).await.is_err() {
            break;
        }
        passed += take;
        if passed >= limit {
            break;
        }
    }
    // the cut: both directions closed, as a dropped connection
    up.abort();
    let _ = co.shutdown().await;
}

fn addr_of(server: &Server) -> SocketAddr {
    server
        .base()
        .strip_prefix("http://")
        .unwrap()
        .parse()
        .unwrap()
}

#[tokio::test]
async fn the_stream_resumes_after_the_server_drops_it() {
    let s = server(&["--workers", "1"]);
    let direct = s.client();
    // the first three connections are cut after 700 bytes of the answer
    // (headers included: each carries a few events and part of the next)
    let (addr, connections) = proxy(
        addr_of(&s),
        |n| {
            if n < 3 {
                Cut::After(700)
            } else {
                Cut::Pass
            }
        },
    )
    .await;
    let through = Client::new(format!("http://{addr}")).with_retry(Retry {
        initial_backoff: Duration::from_millis(20),
        ..Retry::default()
    });
    let id = direct.submit(drying_job()).await.unwrap();
    // followed live, from the first event
    let mut stream = through.events(&id);
    let mut got = Vec::new();
    while let Some(e) = stream.next().await {
        got.push(e.unwrap());
    }
    assert_eq!(stream.reconnects(), 3);
    assert_eq!(connections.load(Ordering::SeqCst), 4);
    assert_eq!(got.last().unwrap().status(), Some(JobStatus::Succeeded));
    // every event exactly once, in order: the server's whole log
    let whole = replay(&s, &id).await;
    assert!(whole.len() > 10, "{}", whole.len());
    assert_eq!(as_tuples(&got), whole);

    // a finished job's replay, cut mid-way once (in the result event)
    let total: usize = whole.iter().map(|(_, _, d)| d.to_string().len()).sum();
    let (addr, connections) = proxy(addr_of(&s), move |n| {
        if n == 0 {
            Cut::After(total / 2)
        } else {
            Cut::Pass
        }
    })
    .await;
    let through = Client::new(format!("http://{addr}"));
    let mut got = Vec::new();
    let outcome = through.follow(&id, |e| got.push(e.clone())).await.unwrap();
    assert_eq!(connections.load(Ordering::SeqCst), 2);
    assert_eq!(as_tuples(&got), whole);
    assert_eq!(outcome.status, JobStatus::Succeeded);
    assert!(outcome.result.is_some());
}

#[tokio::test]
async fn the_retries_are_bounded() {
    let s = server(&["--workers", "1"]);
    let id = s.client().submit(small_job("bounded")).await.unwrap();
    s.client().wait(&id).await.unwrap();
    let whole = replay(&s, &id).await;
    // one cut, then every connection refused
    let (addr, connections) = proxy(addr_of(&s), |n| {
        if n == 0 {
            Cut::After(600)
        } else {
            Cut::Refuse
        }
    })
    .await;
    let through = Client::new(format!("http://{addr}")).with_retry(Retry {
        max_retries: 3,
        initial_backoff: Duration::from_millis(10),
        max_backoff: Duration::from_millis(40),
        ..Retry::default()
    });
    let mut stream = through.events(&id);
    let mut got = Vec::new();
    let err = loop {
        match stream.next().await.expect("the stream ends with its error") {
            Ok(e) => got.push(e),
            Err(e) => break e,
        }
    };
    assert!(stream.next().await.is_none());
    match err {
        Error::StreamLost {
            attempts,
            last_event_id,
            ref cause,
            ..
        } => {
            assert_eq!(attempts, 3);
            assert_eq!(last_event_id, got.last().map(|e| e.id));
            assert!(cause.is_transient(), "{cause:?}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(connections.load(Ordering::SeqCst), 4);
    // what came before the cut is the log's beginning
    assert!(!got.is_empty());
    assert_eq!(as_tuples(&got), whole[..got.len()].to_vec());
}

#[test]
fn the_testing_server_finds_the_binary_and_cleans_up() {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    // no binary given: `msm` next to this test executable (target/*/)
    let found = msm::testing::find_binary().unwrap();
    assert_eq!(
        std::fs::canonicalize(&found).unwrap(),
        std::fs::canonicalize(BIN).unwrap()
    );
    let mut s = Server::start().unwrap();
    let data = s.data_dir().to_path_buf();
    assert!(data.join("msm.db").exists());
    assert!(s.url("/health").starts_with("http://127.0.0.1:"));
    let health = rt.block_on(async {
        reqwest::get(s.url("/health"))
            .await
            .unwrap()
            .json::<Value>()
            .await
            .unwrap()
    });
    assert_eq!(health["status"], "ok");
    // a job through its client, then a graceful stop
    let outcome = rt.block_on(async {
        let c = s.client();
        let id = c.submit(small_job("testing")).await.unwrap();
        c.wait(&id).await.unwrap()
    });
    assert_eq!(outcome.status, JobStatus::Succeeded);
    let status = rt.block_on(s.terminate()).unwrap();
    assert!(status.success(), "{status:?}");
    drop(s);
    assert!(!data.exists(), "{} is left", data.display());

    // a kept data directory, a second server refused on it, a kill
    let dir = common::data_dir("client-testing");
    let first = Server::with_binary(BIN).data_dir(&dir).start().unwrap();
    let second = Server::with_binary(BIN).data_dir(&dir).start();
    assert!(second.is_err());
    first.kill().unwrap();
    assert!(dir.join("msm.db").exists());
    let again = Server::with_binary(BIN).data_dir(&dir).start().unwrap();
    drop(again);
    assert!(dir.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `msm submit ARGS`: exit code, stdout, stderr.
fn submit(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let out = Command::new(BIN)
        .arg("submit")
        .args(args)
        .env_remove("MSM_TOKEN")
        .env_remove("MSM_SERVER")
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[tokio::test]
async fn msm_submit_prints_the_id_or_follows_the_job() {
    let token = "submit-test-token-0123456789";
    let s = Server::with_binary(BIN)
        .token(token)
        .args(["--workers", "1"])
        .start()
        .unwrap();
    let client = s.client();
    let dir = common::data_dir("client-submit-files");
    std::fs::create_dir_all(&dir).unwrap();
    let job = dir.join("job.json");
    std::fs::write(&job, small_job("submitted").to_string()).unwrap();
    let job = job.to_str().unwrap();

    // without --follow: the id alone on stdout
    let (code, out, err) = submit(&[job, "--server", s.base(), "--token", token], &[]);
    assert_eq!(code, 0, "{err}");
    let id = out.trim();
    assert_eq!(out.lines().count(), 1);
    assert_eq!(client.wait(id).await.unwrap().status, JobStatus::Succeeded);

    // --follow, stderr not a terminal: plain lines there, the result on stdout
    let (code, out, err) = submit(
        &[job, "--server", s.base(), "--follow"],
        &[("MSM_TOKEN", token)],
    );
    assert_eq!(code, 0, "{err}");
    let printed: Value = serde_json::from_str(&out).expect("the result JSON");
    let id = err
        .lines()
        .find_map(|l| l.strip_prefix("submitted job "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or_else(|| panic!("{err}"))
        .to_string();
    let raw = raw_json_with(&s, &format!("/jobs/{id}"), token).await;
    assert_eq!(printed, raw["result"]);
    for line in [
        "[status] queued",
        "[status] running (attempt 1)",
        "[status] succeeded",
    ] {
        assert!(err.lines().any(|l| l == line), "{line:?} in {err}");
    }
    assert!(err.contains("[build]") && err.contains("%"), "{err}");
    assert!(err.contains("[scene 1] done"), "{err}");
    assert!(
        !err.contains('\u{1b}'),
        "no terminal codes in a pipe: {err}"
    );

    // --quiet --compact: nothing on stderr but the result, one line
    let (code, out, err) = submit(
        &[
            job,
            "--server",
            s.base(),
            "--token",
            token,
            "-f",
            "-q",
            "--compact",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 1);
    assert!(err.is_empty(), "{err}");

    // a refused job: its error JSON, exit 2
    let mut bad = small_job("bad");
    bad["shape"]["size"] = json!([4, 1]);
    let bad_path = dir.join("bad.json");
    std::fs::write(&bad_path, bad.to_string()).unwrap();
    let (code, out, err) = submit(
        &[
            bad_path.to_str().unwrap(),
            "--server",
            s.base(),
            "--token",
            token,
            "--follow",
        ],
        &[],
    );
    assert_eq!(code, 2, "{out} {err}");
    let e: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(e["error"]["code"], "invalid_job");
    assert!(e["error"]["field"].is_string(), "{e}");
    // an unreadable file: 2; no token: refused, 1; nobody listening: 1
    let (code, _, _) = submit(&["/no/such/job.json", "--server", s.base()], &[]);
    assert_eq!(code, 2);
    let (code, out, _) = submit(&[job, "--server", s.base()], &[]);
    assert_eq!(code, 1);
    assert_eq!(
        serde_json::from_str::<Value>(&out).unwrap()["error"]["code"],
        "unauthorized"
    );
    let (code, _, err) = submit(&[job, "--server", "http://127.0.0.1:9"], &[]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("cannot submit"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn msm_submit_follow_exits_1_when_the_job_fails() {
    let s = server(&["--workers", "1", "--max-job-seconds", "1"]);
    let dir = common::data_dir("client-submit-fail");
    std::fs::create_dir_all(&dir).unwrap();
    let job = dir.join("long.json");
    std::fs::write(&job, common::long_job()).unwrap();
    let (code, out, err) = submit(
        &[job.to_str().unwrap(), "--server", s.base(), "--follow"],
        &[],
    );
    assert_eq!(code, 1, "{out} {err}");
    let e: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(e["error"]["code"], "timeout", "{e}");
    assert!(err.lines().any(|l| l == "[status] failed"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

async fn raw_json_with(server: &Server, path: &str, token: &str) -> Value {
    reqwest::Client::new()
        .get(server.url(path))
        .bearer_auth(token)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap()
}

/// Jobs whose results hold every result type: each example that runs in a
/// second or two, a small point force and a small ensemble.
fn result_jobs() -> Vec<(String, String)> {
    let mut jobs: Vec<(String, String)> = [
        "bar-s18.json",
        "bar-s14-corner.json",
        "cantilever.json",
        "cantilever-accuracy.json",
        "cantilever-random.json",
        "drying-cubic.json",
        "kirkwood.json",
        "sheet-kirkwood.json",
        "strip-random-2d.json",
        "triangular.json",
        "uniaxial-s18.json",
        "uniaxial-s18-corrected.json",
    ]
    .iter()
    .map(|n| (n.to_string(), common::example(n)))
    .collect();
    jobs.push((
        "point force".into(),
        json!({"network": {"kind": "cubic", "spacing": 0.5},
            "shape": {"kind": "sphere", "radius": 3},
            "material": {"youngs_modulus": 100, "poisson_ratio": 0.25},
            "scenes": [{"kind": "point_force", "force": [0, 10, 0], "outer": "fixed", "samples": 20, "window": [2, 15]}]})
        .to_string(),
    ));
    jobs.push((
        "ensemble".into(),
        json!({"network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
                "density": 1.29, "seeds": [1, 2], "prune_floppy": true, "surface": "corrected"},
            "shape": {"kind": "box", "size": [12, 6, 6]},
            "material": {"youngs_modulus": 100, "calibration": "homogenized"},
            "scenes": [{"kind": "moduli"}, {"kind": "uniaxial"}, {"kind": "homogenize", "size": 6}]})
        .to_string(),
    ));
    jobs
}

#[test]
fn results_read_back_as_the_library_types() {
    use msm::job::{self, Limits};
    use msm::pipeline::JobResult;
    for (name, text) in result_jobs() {
        let plan = job::admit(&text, &Limits::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let result = msm::pipeline::run(&plan, &msm::Control::silent(), &mut |_, _| {}, None)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let json = serde_json::to_value(&result).unwrap();
        let back: JobResult =
            serde_json::from_value(json.clone()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(serde_json::to_value(&back).unwrap(), json, "{name}");
        // the text too (float_roundtrip: every number exact)
        let text = serde_json::to_string(&result).unwrap();
        let back: JobResult = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string(&back).unwrap(), text, "{name}");
    }
}

/// A fake service: answers each request with `answer(n)` (n from 0: the
/// status line and headers, and a JSON body), and keeps each request's
/// `Idempotency-Key`.
async fn fake(
    answer: impl Fn(usize) -> (&'static str, &'static str) + Send + Sync + 'static,
) -> (SocketAddr, Arc<std::sync::Mutex<Vec<Option<String>>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let keys = Arc::new(std::sync::Mutex::new(Vec::new()));
    let (seen, answer) = (keys.clone(), Arc::new(answer));
    tokio::spawn(async move {
        loop {
            let (mut sock, _) = listener.accept().await.unwrap();
            let (seen, answer) = (seen.clone(), answer.clone());
            tokio::spawn(async move {
                // the head, then the body its Content-Length says
                let mut buf = Vec::new();
                let mut chunk = [0u8; 4096];
                let head_end = loop {
                    let n = sock.read(&mut chunk).await.unwrap();
                    if n == 0 {
                        return;
                    }
                    buf.extend_from_slice(&chunk[..n]);
                    if let Some(p) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
                        break p + 4;
                    }
                };
                let head = String::from_utf8_lossy(&buf[..head_end]).to_lowercase();
                let header = |name: &str| {
                    head.lines()
                        .find_map(|l| l.strip_prefix(&format!("{name}: ")))
                        .map(|v| v.trim().to_string())
                };
                let len: usize = header("content-length").map_or(0, |v| v.parse().unwrap());
                while buf.len() < head_end + len {
                    let n = sock.read(&mut chunk).await.unwrap();
                    buf.extend_from_slice(&chunk[..n]);
                }
                let n = {
                    let mut k = seen.lock().unwrap();
                    k.push(header("idempotency-key"));
                    k.len() - 1
                };
                let (status, body) = answer(n);
                let reply = format!(
                    "HTTP/1.1 {status}\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
                    body.len()
                );
                sock.write_all(reply.as_bytes()).await.unwrap();
            });
        }
    });
    (addr, keys)
}

const UNAVAILABLE: &str = r#"{"error": {"code": "store_unavailable", "message": "the job store cannot be reached now; retry after 1 s"}}"#;

#[tokio::test]
async fn a_submission_is_retried_after_503_with_one_idempotency_key() {
    // two 503s with Retry-After, then the job is accepted
    let (addr, keys) = fake(|n| {
        if n < 2 {
            ("503 Service Unavailable\r\nretry-after: 1", UNAVAILABLE)
        } else {
            ("202 Accepted", r#"{"id": "the-job", "status": "queued"}"#)
        }
    })
    .await;
    let client = Client::new(format!("http://{addr}"));
    let t = std::time::Instant::now();
    let id = client.submit(small_job("retried")).await.unwrap();
    assert_eq!(id, "the-job");
    // each Retry-After was waited
    assert!(t.elapsed() >= Duration::from_secs(2), "{:?}", t.elapsed());
    let keys = keys.lock().unwrap().clone();
    assert_eq!(keys.len(), 3, "{keys:?}");
    // one key of its own, sent with every try: a retry never makes two jobs
    assert!(keys[0].as_ref().is_some_and(|k| !k.is_empty()), "{keys:?}");
    assert!(keys.iter().all(|k| *k == keys[0]), "{keys:?}");
    // a key given is the one sent
    let (addr, keys) = fake(|n| {
        if n < 1 {
            ("503 Service Unavailable\r\nretry-after: 0", UNAVAILABLE)
        } else {
            ("202 Accepted", r#"{"id": "the-job", "status": "queued"}"#)
        }
    })
    .await;
    let client = Client::new(format!("http://{addr}"));
    let sub = client
        .submit_idempotent(small_job("keyed"), "my-key")
        .await
        .unwrap();
    assert_eq!(sub.id, "the-job");
    assert_eq!(
        *keys.lock().unwrap(),
        [Some("my-key".into()), Some("my-key".into())]
    );
}

#[tokio::test]
async fn the_retries_after_503_are_bounded() {
    let (addr, keys) = fake(|_| ("503 Service Unavailable\r\nretry-after: 0", UNAVAILABLE)).await;
    let client = Client::new(format!("http://{addr}")).with_retry(Retry {
        max_retries: 3,
        initial_backoff: Duration::from_millis(10),
        max_backoff: Duration::from_millis(40),
        ..Retry::default()
    });
    let err = client.submit(small_job("never")).await.unwrap_err();
    let api = err.api().expect("the service's answer");
    assert_eq!((api.status, api.code()), (503, "store_unavailable"));
    assert!(err.is_transient());
    // the first try and three more
    assert_eq!(keys.lock().unwrap().len(), 4);
    // a read is retried the same way
    let err = client.get("some-job").await.unwrap_err();
    assert_eq!(err.api().unwrap().status, 503);
    assert_eq!(keys.lock().unwrap().len(), 8);
}
