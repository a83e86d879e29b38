//! Uploaded inputs (`POST /inputs` and `/inputs/{id}`) against the real
//! server: content-addressed and deduplicated, checked before they are kept,
//! bounded in size and time, never left half-written, refused to delete while
//! a job names them, pruned when none does, and uploaded by `msm submit`.

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;
use serde_json::{json, Value};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// A closed, outward-oriented cube of side `side` as a binary STL (12
/// triangles, 684 bytes).
fn cube_stl(side: f32) -> Vec<u8> {
    tessellated_cube(1, side)
}

/// A cube of side `side` whose faces are each `n` x `n` squares of two
/// triangles (12 n^2 triangles), outward-oriented, as a binary STL (normals
/// left zero: readers take the winding). Grid points are computed from their
/// integer indices, so the faces' shared edges meet exactly.
fn tessellated_cube(n: u32, side: f32) -> Vec<u8> {
    // each face: origin and two axes whose cross product points outward
    let faces: [([u32; 3], [u32; 3], [u32; 3]); 6] = [
        ([0, 0, 0], [0, 1, 0], [1, 0, 0]),
        ([0, 0, 1], [1, 0, 0], [0, 1, 0]),
        ([0, 0, 0], [1, 0, 0], [0, 0, 1]),
        ([0, 1, 0], [0, 0, 1], [1, 0, 0]),
        ([0, 0, 0], [0, 0, 1], [0, 1, 0]),
        ([1, 0, 0], [0, 1, 0], [0, 0, 1]),
    ];
    let at = |(o, u, v): ([u32; 3], [u32; 3], [u32; 3]), i: u32, j: u32| -> [f32; 3] {
        std::array::from_fn(|k| (o[k] * n + i * u[k] + j * v[k]) as f32 * side / n as f32)
    };
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&(12 * n * n).to_le_bytes());
    for f in faces {
        for i in 0..n {
            for j in 0..n {
                let (a, b, c, d) = (
                    at(f, i, j),
                    at(f, i + 1, j),
                    at(f, i + 1, j + 1),
                    at(f, i, j + 1),
                );
                for tri in [[a, b, c], [a, c, d]] {
                    out.extend_from_slice(&[0u8; 12]);
                    for p in tri {
                        for x in p {
                            out.extend_from_slice(&x.to_le_bytes());
                        }
                    }
                    out.extend_from_slice(&[0u8; 2]);
                }
            }
        }
    }
    out
}

/// The id the service gives `bytes`.
fn id_of(bytes: &[u8]) -> String {
    use sha2::Digest;
    let d = sha2::Sha256::digest(bytes);
    format!(
        "sha256:{}",
        d.iter().map(|b| format!("{b:02x}")).collect::<String>()
    )
}

/// The files in the server's inputs directory (contents and uploads on
/// their way alike).
fn files(data: &Path) -> Vec<String> {
    match std::fs::read_dir(data.join("artifacts").join("inputs")) {
        Ok(d) => d
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    }
}

async fn upload(c: &reqwest::Client, s: &Server, ctype: &str, body: Vec<u8>) -> (u16, Value) {
    let r = c
        .post(s.url("/inputs"))
        .header("content-type", ctype)
        .body(body)
        .send()
        .await
        .unwrap();
    let code = r.status().as_u16();
    (code, r.json().await.unwrap_or(Value::Null))
}

/// Send `head` and then `body` on a raw connection; the answer (up to the
/// close), or what came before `wait` ran out.
async fn raw(addr: &str, head: String, body: &[u8], close: bool, wait: Duration) -> String {
    let mut conn = TcpStream::connect(addr).await.unwrap();
    conn.write_all(head.as_bytes()).await.unwrap();
    conn.write_all(body).await.unwrap();
    if close {
        drop(conn);
        return String::new();
    }
    let mut answer = Vec::new();
    let _ = tokio::time::timeout(wait, conn.read_to_end(&mut answer)).await;
    String::from_utf8_lossy(&answer).into_owned()
}

/// Until `f` holds, for at most a few seconds (a server noticing a dropped
/// connection).
async fn eventually(what: &str, mut f: impl FnMut() -> bool) {
    for _ in 0..100 {
        if f() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("{what} did not happen within 5 s");
}

#[tokio::test]
async fn an_upload_is_stored_once_by_its_content_and_served_back() {
    let data = data_dir("inputs-dedup");
    let s = Server::start(&data, &[]);
    let c = reqwest::Client::new();
    let cube = cube_stl(4.0);
    let id = id_of(&cube);
    // unknown before
    let head = c
        .head(s.url(&format!("/inputs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(head.status().as_u16(), 404);
    let (code, first) = upload(&c, &s, "application/octet-stream", cube.clone()).await;
    assert_eq!(code, 201, "{first}");
    assert_eq!(first["id"], id.as_str());
    assert_eq!(first["size"], 684);
    assert_eq!(first["format"], "stl");
    assert_eq!(first["triangles"], 12);
    assert!(
        (first["volume"].as_f64().unwrap() - 64.0).abs() < 1e-9,
        "{first}"
    );
    assert_eq!(first["bounds"], json!([[0.0, 0.0, 0.0], [4.0, 4.0, 4.0]]));
    // the same content again, as a model/* type: 200, the same input
    let (code, again) = upload(&c, &s, "model/stl", cube.clone()).await;
    assert_eq!(code, 200, "{again}");
    assert_eq!(again, first);
    assert_eq!(files(&data), [id.strip_prefix("sha256:").unwrap()]);
    // metadata, existence, content
    assert_eq!(get_json(&c, &s.url(&format!("/inputs/{id}"))).await, first);
    let head = c
        .head(s.url(&format!("/inputs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(head.status().as_u16(), 200);
    let got = c
        .get(s.url(&format!("/inputs/{id}/content")))
        .send()
        .await
        .unwrap();
    assert_eq!(got.status().as_u16(), 200);
    assert_eq!(got.headers()["content-type"], "application/octet-stream");
    assert_eq!(got.bytes().await.unwrap().as_ref(), cube.as_slice());
    let part = c
        .get(s.url(&format!("/inputs/{id}/content")))
        .header("range", "bytes=80-83")
        .send()
        .await
        .unwrap();
    assert_eq!(part.status().as_u16(), 206);
    assert_eq!(part.bytes().await.unwrap().as_ref(), &12u32.to_le_bytes());
    // a larger file than a job's body may be (--max-body-kib, 256 KiB)
    let fine = tessellated_cube(30, 4.0);
    assert!(fine.len() > 512 << 10);
    let (code, b) = upload(&c, &s, "model/stl", fine.clone()).await;
    assert_eq!(code, 201, "{b}");
    assert_eq!(b["triangles"], 10800);
    assert!((b["volume"].as_f64().unwrap() - 64.0).abs() < 1e-6, "{b}");
    // another content is another input; deleted, it is gone with its file
    let big = cube_stl(5.0);
    let (code, other) = upload(&c, &s, "application/octet-stream", big.clone()).await;
    assert_eq!(code, 201, "{other}");
    assert_ne!(other["id"], first["id"]);
    let del = c
        .delete(s.url(&format!("/inputs/{}", other["id"].as_str().unwrap())))
        .send()
        .await
        .unwrap();
    assert_eq!(del.status().as_u16(), 204);
    assert_eq!(files(&data).len(), 2);
    assert_eq!(
        status(
            &c,
            &s.url(&format!("/inputs/{}", other["id"].as_str().unwrap()))
        )
        .await,
        404
    );
}

#[tokio::test]
async fn a_bad_upload_is_refused_and_leaves_nothing() {
    let data = data_dir("inputs-bad");
    let s = Server::start(
        &data,
        &["--max-input-mib", "1", "--request-timeout-seconds", "1"],
    );
    let addr = s.base.strip_prefix("http://").unwrap().to_string();
    let c = reqwest::Client::new();
    // an open mesh: a cube missing a face's two triangles
    let cube = cube_stl(4.0);
    let open = {
        let mut b = cube[..80].to_vec();
        b.extend_from_slice(&10u32.to_le_bytes());
        b.extend_from_slice(&cube[84..84 + 10 * 50]);
        b
    };
    let (code, b) = upload(&c, &s, "application/octet-stream", open.clone()).await;
    assert_eq!(code, 422, "{b}");
    assert_eq!(b["error"]["code"], "invalid_input");
    assert_eq!(b["error"]["field"], "body");
    let message = b["error"]["message"].as_str().unwrap();
    assert!(message.contains("open edges"), "{message}");
    assert!(message.contains("not kept"), "{message}");
    assert_eq!(
        status(&c, &s.url(&format!("/inputs/{}", id_of(&open)))).await,
        404
    );
    // not a mesh at all, an empty body, a binary STL claiming 10^9 triangles
    let mut claims = cube.clone();
    claims[80..84].copy_from_slice(&1_000_000_000u32.to_le_bytes());
    for junk in [b"hello, world".to_vec(), Vec::new(), claims] {
        let (code, b) = upload(&c, &s, "application/octet-stream", junk).await;
        assert_eq!(code, 422, "{b}");
        assert_eq!(b["error"]["field"], "body", "{b}");
    }
    // not sent as a file
    let (code, b) = upload(&c, &s, "application/json", cube.clone()).await;
    assert_eq!(code, 415, "{b}");
    assert_eq!(b["error"]["field"], "content-type");
    // over --max-input-mib: refused by its Content-Length, or when the
    // stream passes the limit. On raw connections that send no more than
    // the server reads before it answers: a client still writing when the
    // server closes may see its write fail (a broken pipe) or its answer
    // reset, which says nothing of the server.
    let limit = 1usize << 20;
    let head = |framing: String| {
        format!("POST /inputs HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n{framing}\r\n\r\n")
    };
    let declared = raw(
        &addr,
        head(format!("Content-Length: {}", limit + 1)),
        &[],
        false,
        Duration::from_secs(5),
    )
    .await;
    // limit + 1 bytes in one chunk, and nothing after them
    let mut chunk = format!("{:x}\r\n", limit + 1).into_bytes();
    chunk.extend(std::iter::repeat_n(b' ', limit + 1));
    let streamed = raw(
        &addr,
        head("Transfer-Encoding: chunked".into()),
        &chunk,
        false,
        Duration::from_secs(5),
    )
    .await;
    for answer in [declared, streamed] {
        assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
        let body: Value = serde_json::from_str(answer.split("\r\n\r\n").nth(1).unwrap_or(""))
            .unwrap_or_else(|_| panic!("{answer}"));
        assert_eq!(body["error"]["code"], "body_too_large", "{body}");
        assert_eq!(body["error"]["limit"], limit, "{body}");
    }
    // cut off halfway: the connection closes before the body's end
    let head = |n: usize| {
        format!("POST /inputs HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\nContent-Length: {n}\r\n\r\n")
    };
    raw(&addr, head(cube.len()), &cube[..300], true, Duration::ZERO).await;
    // slow: the rest never comes, and the request timeout answers
    let answer = raw(
        &addr,
        head(cube.len()),
        &cube[..300],
        false,
        Duration::from_secs(5),
    )
    .await;
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("request_timeout"), "{answer}");
    eventually("the cut-off uploads' removal", || files(&data).is_empty()).await;
    assert_eq!(
        status(&c, &s.url(&format!("/inputs/{}", id_of(&cube)))).await,
        404
    );
    // ids that are not sha256:<hex> name nothing, and no path is made of them
    for bad in [
        "..%2F..%2Fmsm.db",
        "sha256:..%2F..%2Fmsm.db",
        "sha256:ABCDEF",
        &format!("sha256:{}", "A".repeat(64)),
    ] {
        for path in [format!("/inputs/{bad}"), format!("/inputs/{bad}/content")] {
            assert_eq!(status(&c, &s.url(&path)).await, 404, "{path}");
        }
        let del = c
            .delete(s.url(&format!("/inputs/{bad}")))
            .send()
            .await
            .unwrap();
        assert_eq!(del.status().as_u16(), 404, "{bad}");
    }
    assert!(data.join("msm.db").is_file());
}

#[tokio::test]
async fn inputs_need_the_token_as_jobs_do() {
    let token = "a-token-of-sixteen-or-more";
    let s = Server::start_env(&data_dir("inputs-token"), &[], &[("MSM_TOKEN", token)]);
    let c = reqwest::Client::new();
    let cube = cube_stl(4.0);
    let (code, _) = upload(&c, &s, "application/octet-stream", cube.clone()).await;
    assert_eq!(code, 401);
    let id = id_of(&cube);
    for path in [format!("/inputs/{id}"), format!("/inputs/{id}/content")] {
        assert_eq!(status(&c, &s.url(&path)).await, 401, "{path}");
    }
    let r = c
        .post(s.url("/inputs"))
        .bearer_auth(token)
        .header("content-type", "application/octet-stream")
        .body(cube)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 201);
}

/// A job on a mesh input: the moduli of a cube filled with a cubic lattice.
fn mesh_job(input: &str, name: &str) -> String {
    json!({"name": name, "network": {"kind": "cubic", "spacing": 1},
        "shape": {"kind": "mesh", "input": input},
        "material": {"youngs_modulus": 1, "poisson_ratio": 0.25},
        "scenes": [{"kind": "moduli"}]})
    .to_string()
}

/// A small job on a built-in box (a retention pass runs after each job).
fn box_job(name: &str) -> String {
    json!({"name": name, "network": {"kind": "cubic", "spacing": 1},
        "shape": {"kind": "box", "size": [3, 3, 3]},
        "material": {"youngs_modulus": 1, "poisson_ratio": 0.25},
        "scenes": [{"kind": "moduli"}]})
    .to_string()
}

async fn posted(c: &reqwest::Client, s: &Server, body: &str) -> String {
    let (code, b) = post(c, s, body).await;
    assert_eq!(code, 202, "{b}");
    b["id"].as_str().unwrap().to_string()
}

async fn uploaded(c: &reqwest::Client, s: &Server, body: Vec<u8>) -> String {
    let (code, b) = upload(c, s, "application/octet-stream", body).await;
    assert!(code == 201 || code == 200, "{code} {b}");
    b["id"].as_str().unwrap().to_string()
}

async fn delete_code(c: &reqwest::Client, s: &Server, id: &str) -> (u16, Value) {
    let r = c
        .delete(s.url(&format!("/inputs/{id}")))
        .send()
        .await
        .unwrap();
    let code = r.status().as_u16();
    (code, r.json().await.unwrap_or(Value::Null))
}

#[tokio::test]
async fn jobs_name_inputs_that_exist_and_keep_them_while_queued_or_running() {
    let data = data_dir("inputs-jobs");
    let s = Server::start(&data, &["--workers", "1"]);
    let c = reqwest::Client::new();
    // an input nobody uploaded is refused at admission
    let (code, b) = post(
        &c,
        &s,
        &mesh_job(&format!("sha256:{}", "0".repeat(64)), "none"),
    )
    .await;
    assert_eq!(code, 422, "{b}");
    assert_eq!(b["error"]["field"], "shape.input", "{b}");
    // a job on an uploaded input runs
    let id = uploaded(&c, &s, cube_stl(4.0)).await;
    let job = posted(&c, &s, &mesh_job(&id, "cube")).await;
    let done = wait_status(&c, &s, &job, "succeeded", 120).await;
    assert!(done["result"]["scenes"][0].is_object(), "{done}");
    // while a job naming it waits behind a long one, it cannot be deleted
    let long = posted(&c, &s, &long_job()).await;
    wait_status(&c, &s, &long, "running", 60).await;
    let waiting = posted(&c, &s, &mesh_job(&id, "waiting")).await;
    let (code, b) = delete_code(&c, &s, &id).await;
    assert_eq!(code, 409, "{b}");
    assert_eq!(b["error"]["code"], "input_in_use");
    assert_eq!(b["error"]["jobs"], json!([waiting]));
    for j in [&waiting, &long] {
        c.post(s.url(&format!("/jobs/{j}/cancel")))
            .send()
            .await
            .unwrap();
        wait_status(&c, &s, j, "canceled", 60).await;
    }
    // once no queued or running job names it, it goes, content and all
    let (code, b) = delete_code(&c, &s, &id).await;
    assert_eq!(code, 204, "{b}");
    assert!(files(&data).is_empty(), "{:?}", files(&data));
    let (code, b) = post(&c, &s, &mesh_job(&id, "after")).await;
    assert_eq!(code, 422, "{b}");
    assert_eq!(b["error"]["field"], "shape.input", "{b}");
}

#[tokio::test]
async fn retention_removes_the_inputs_no_stored_job_names() {
    let data = data_dir("inputs-retention");
    let s = Server::start(&data, &["--workers", "1", "--keep-finished", "1s"]);
    let c = reqwest::Client::new();
    let unused = uploaded(&c, &s, cube_stl(4.0)).await;
    let named = uploaded(&c, &s, cube_stl(5.0)).await;
    // `named` is named by a job that waits behind a long one past the age
    let long = posted(&c, &s, &long_job()).await;
    wait_status(&c, &s, &long, "running", 60).await;
    let job = posted(&c, &s, &mesh_job(&named, "named")).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    // the long job's end runs retention: the unused input goes, the named
    // one stays while its job is queued, runs, and is stored
    c.post(s.url(&format!("/jobs/{long}/cancel")))
        .send()
        .await
        .unwrap();
    wait_status(&c, &s, &job, "succeeded", 120).await;
    assert_eq!(status(&c, &s.url(&format!("/inputs/{unused}"))).await, 404);
    assert_eq!(status(&c, &s.url(&format!("/inputs/{named}"))).await, 200);
    // its job pruned past the age, the next retention takes it too
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let last = posted(&c, &s, &box_job("last")).await;
    wait_status(&c, &s, &last, "succeeded", 60).await;
    eventually("the pruned job's input's removal", || {
        files(&data).is_empty()
    })
    .await;
    assert_eq!(status(&c, &s.url(&format!("/inputs/{named}"))).await, 404);
}

#[tokio::test]
async fn submit_uploads_the_files_a_job_names_once_and_names_them_by_id() {
    let data = data_dir("inputs-submit");
    let s = Server::start(&data, &[]);
    let c = reqwest::Client::new();
    let dir = data_dir("inputs-submit-files");
    std::fs::create_dir_all(dir.join("parts")).unwrap();
    let cube = cube_stl(4.0);
    std::fs::write(dir.join("parts").join("cube.stl"), &cube).unwrap();
    let mut job: Value = serde_json::from_str(&mesh_job("x", "submitted")).unwrap();
    job["shape"] = json!({"kind": "mesh", "file": "parts/cube.stl"});
    std::fs::write(dir.join("job.json"), job.to_string()).unwrap();
    let submit = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_msm"))
            .args([
                "submit",
                dir.join("job.json").to_str().unwrap(),
                "--server",
                &s.base,
            ])
            .env_remove("MSM_TOKEN")
            .output()
            .unwrap()
    };
    let id = id_of(&cube);
    for sent in [true, false] {
        let out = submit();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert_eq!(err.contains("already on the service"), !sent, "{err}");
        let job_id = String::from_utf8_lossy(&out.stdout).trim().to_string();
        let view = wait_status(&c, &s, &job_id, "succeeded", 120).await;
        assert_eq!(view["status"], "succeeded");
    }
    // the job as stored names the input, not the file
    let page = get_json(&c, &s.url("/jobs")).await;
    assert_eq!(page["total"], 2, "{page}");
    assert_eq!(status(&c, &s.url(&format!("/inputs/{id}"))).await, 200);
    // the client does the same from Rust; a file it cannot read is its error
    let client = msm::client::Client::new(s.base.clone());
    let up = client
        .upload(&dir.join("parts").join("cube.stl"))
        .await
        .unwrap();
    assert_eq!((up.id.as_str(), up.sent), (id.as_str(), false));
    let other = dir.join("other.stl");
    std::fs::write(&other, cube_stl(6.0)).unwrap();
    let up = client.upload(&other).await.unwrap();
    assert!(up.sent);
    assert_eq!(client.input(&up.id).await.unwrap().triangles, 12);
    let missing = client.upload(&dir.join("missing.stl")).await.unwrap_err();
    assert!(
        matches!(missing, msm::client::Error::File { .. }),
        "{missing}"
    );
    let open = dir.join("open.stl");
    std::fs::write(&open, &cube[..84 + 10 * 50]).unwrap();
    let refused = client.upload(&open).await.unwrap_err();
    assert_eq!(
        refused.api().map(|a| a.code()),
        Some("invalid_input"),
        "{refused}"
    );
}

#[tokio::test]
async fn on_the_shared_store_an_input_uploaded_to_one_instance_runs_on_another() {
    let pg = common::postgres::Postgres::start("inputs");
    let shared = data_dir("inputs-shared-artifacts");
    let start = |name: &str| {
        Server::start(
            &data_dir(name),
            &[
                "--store",
                &pg.url(),
                "--artifacts-dir",
                shared.to_str().unwrap(),
                "--workers",
                "1",
            ],
        )
    };
    let (a, b) = (start("inputs-shared-a"), start("inputs-shared-b"));
    let c = reqwest::Client::new();
    let id = uploaded(&c, &a, cube_stl(4.0)).await;
    assert_eq!(
        get_json(&c, &b.url(&format!("/inputs/{id}"))).await["id"],
        id.as_str()
    );
    // the instance whose one worker runs a long job hands the job posted to
    // it to the other
    let long = posted(&c, &a, &long_job()).await;
    wait_status(&c, &a, &long, "running", 60).await;
    let busy = |s: &Server| {
        let (c, url) = (c.clone(), s.url("/health"));
        async move { get_json(&c, &url).await["workers_busy"] == 1 }
    };
    let (busy, idle) = if busy(&a).await { (&a, &b) } else { (&b, &a) };
    let job = posted(&c, busy, &mesh_job(&id, "elsewhere")).await;
    let done = wait_status(&c, idle, &job, "succeeded", 120).await;
    assert!(done["result"]["scenes"][0].is_object(), "{done}");
    let db = pg.client().await;
    let owner = |id: String| {
        let db = &db;
        async move {
            db.query_one("SELECT owner FROM jobs WHERE id = $1", &[&id])
                .await
                .unwrap()
                .get::<_, Option<String>>(0)
        }
    };
    assert_ne!(owner(job.clone()).await, owner(long.clone()).await);
    c.post(a.url(&format!("/jobs/{long}/cancel")))
        .send()
        .await
        .unwrap();
    // one instance deletes it for all
    let (code, _) = delete_code(&c, &b, &id).await;
    assert_eq!(code, 204);
    assert_eq!(status(&c, &a.url(&format!("/inputs/{id}"))).await, 404);
}

/// A given network job on an uploaded network file.
fn network_job(input: &str, name: &str) -> Value {
    json!({"name": name, "network": {"kind": "given", "input": input},
        "material": {"youngs_modulus": 100, "calibration": "scale"},
        "scenes": [{"kind": "moduli"}]})
}

async fn upload_network(c: &reqwest::Client, s: &Server, body: Vec<u8>) -> (u16, Value) {
    let r = c
        .post(s.url("/inputs?kind=network"))
        .header("content-type", "application/octet-stream")
        .body(body)
        .send()
        .await
        .unwrap();
    let code = r.status().as_u16();
    (code, r.json().await.unwrap_or(Value::Null))
}

#[tokio::test]
async fn a_network_file_is_uploaded_checked_and_run_as_a_given_network_and_swept() {
    let data = data_dir("inputs-network");
    let s = Server::start(&data, &["--workers", "1"]);
    let c = reqwest::Client::new();
    let npz = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("api/examples/networks/random-block.npz"),
    )
    .unwrap();
    let (code, v) = upload_network(&c, &s, npz.clone()).await;
    assert_eq!(code, 201, "{v}");
    let id = id_of(&npz);
    assert_eq!(v["id"], id);
    assert_eq!(v["kind"], "network");
    assert_eq!(v["format"], "npz");
    assert_eq!(v["dimension"], 3);
    let nodes = v["nodes"].as_u64().unwrap();
    assert!(nodes > 0 && v["springs"].as_u64().unwrap() > nodes, "{v}");
    assert_eq!(get_json(&c, &s.url(&format!("/inputs/{id}"))).await, v);
    // a mesh is still a mesh, and says so
    let (code, m) = upload(&c, &s, "model/stl", cube_stl(4.0)).await;
    assert_eq!(code, 201, "{m}");
    assert_eq!(m["kind"], "mesh");
    // refused, and nothing kept: a bad kind, a mesh sent as a network, a
    // network with a spring to a missing node
    let r = c
        .post(s.url("/inputs?kind=volume"))
        .header("content-type", "application/octet-stream")
        .body(npz.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 400);
    let b: Value = r.json().await.unwrap();
    assert!(
        b["error"]["message"].as_str().unwrap().contains("kind"),
        "{b}"
    );
    let (code, b) = upload_network(&c, &s, cube_stl(4.0)).await;
    assert_eq!(code, 422, "{b}");
    assert_eq!(b["error"]["code"], "invalid_input");
    let bad = json!({"dimension": 2, "positions": [[0, 0], [1, 0], [0, 1]],
        "springs": {"columns": ["i", "j"], "rows": [[0, 1], [1, 2], [2, 7]]}});
    let (code, b) = upload_network(&c, &s, bad.to_string().into_bytes()).await;
    assert_eq!(code, 422, "{b}");
    let msg = b["error"]["message"].as_str().unwrap();
    assert!(msg.contains("1 of 3") && msg.contains("[2, 7]"), "{msg}");
    // half of a TetGen mesh: an upload is one file, and the error says how
    // to make one
    let node = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("api/examples/networks/tet-block.node"),
    )
    .unwrap();
    let (code, b) = upload_network(&c, &s, node).await;
    assert_eq!(code, 422, "{b}");
    let msg = b["error"]["message"].as_str().unwrap();
    assert!(
        msg.contains("TetGen") && msg.contains("MSH 4.1 or VTU"),
        "{msg}"
    );
    assert_eq!(files(&data).len(), 2, "{:?}", files(&data));
    // a job on it runs, and names the input it ran on
    let job = posted(&c, &s, &network_job(&id, "uploaded").to_string()).await;
    let done = wait_status(&c, &s, &job, "succeeded", 120).await;
    let g = &done["result"]["given"];
    assert_eq!(g["source"], "input", "{g}");
    assert_eq!(g["input"], id);
    assert_eq!(g["format"], "npz");
    assert_eq!(g["nodes"], nodes);
    let e = done["result"]["scenes"][0]["eq20"]["youngs_modulus"]
        .as_f64()
        .unwrap();
    assert!((e - 100.0).abs() < 1e-9, "{e}");
    // an id nobody uploaded, and a file on the service, are refused
    let (code, b) = post(
        &c,
        &s,
        &network_job(&format!("sha256:{}", "0".repeat(64)), "none").to_string(),
    )
    .await;
    assert_eq!(code, 422, "{b}");
    assert_eq!(b["error"]["field"], "network.input", "{b}");
    let mut local = network_job(&id, "local");
    local["network"] = json!({"kind": "given", "file": "net.npz"});
    let (code, b) = post(&c, &s, &local.to_string()).await;
    assert_eq!(code, 422, "{b}");
    assert_eq!(b["error"]["field"], "network.file", "{b}");
    // the common case: one uploaded network, a sweep over E
    let body = json!({"name": "E on my network", "template": network_job(&id, "swept"),
        "parameters": {"material.youngs_modulus": [50, 200]}});
    let (code, _, acc) = post_sweep(&c, &s, &body, None).await;
    assert_eq!(code, 202, "{acc}");
    let mut k = Vec::new();
    for (j, want) in sweep_jobs(&acc).iter().zip([50.0, 200.0]) {
        let done = wait_status(&c, &s, j, "succeeded", 120).await;
        let r = &done["result"];
        assert_eq!(r["given"]["input"], id);
        let e = r["scenes"][0]["eq20"]["youngs_modulus"].as_f64().unwrap();
        assert!((e / want - 1.0).abs() < 1e-12, "{e} {want}");
        k.push(r["material"]["spring_constant"].as_f64().unwrap());
    }
    assert!((k[1] / k[0] - 4.0).abs() < 1e-12, "{k:?}");
    // named by queued jobs or not, the input is deleted once none runs
    let (code, b) = delete_code(&c, &s, &id).await;
    assert_eq!(code, 204, "{b}");
    // msm submit uploads a network file the job names, as a network
    let dir = data_dir("inputs-network-files");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("net.npz"), &npz).unwrap();
    let mut job = network_job(&id, "submitted");
    job["network"] = json!({"kind": "given", "file": "net.npz"});
    std::fs::write(dir.join("job.json"), job.to_string()).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_msm"))
        .args([
            "submit",
            dir.join("job.json").to_str().unwrap(),
            "--server",
            &s.base,
        ])
        .env_remove("MSM_TOKEN")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let job_id = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let view = wait_status(&c, &s, &job_id, "succeeded", 120).await;
    assert_eq!(view["result"]["given"]["input"], id);
    assert_eq!(
        get_json(&c, &s.url(&format!("/inputs/{id}"))).await["kind"],
        "network"
    );
}
