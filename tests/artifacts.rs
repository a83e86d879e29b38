//! Artifacts on request: a job writes the formats it asks for and nothing
//! else; third-party readers (numpy, meshio, VTK, LAMMPS; tests/artifacts/run)
//! agree with every format; admission bounds the bytes; downloads stream
//! with Content-Length, ranges and gzip, and keep the server's memory flat;
//! /metrics reports the directory.

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;
use serde_json::{json, Value};

/// `msm run JOB --out DIR [extra]`: the result, also saved as DIR/result.json
/// (what tests/artifacts/run reads).
fn msm_run(job: &Value, out: &Path, extra: &[&str]) -> (i32, Value) {
    let _ = std::fs::remove_dir_all(out);
    std::fs::create_dir_all(out).unwrap();
    let path = out.with_extension("job.json");
    std::fs::write(&path, job.to_string()).unwrap();
    let res = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q", "--compact"])
        .arg(&path)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let text = String::from_utf8(res.stdout).unwrap();
    let v: Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{e}: {text} {}", String::from_utf8_lossy(&res.stderr)));
    if res.status.success() {
        std::fs::write(out.join("result.json"), &text).unwrap();
    }
    (res.status.code().unwrap_or(-1), v)
}

fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("msm-art-{name}-{}", std::process::id()))
}

fn example_json(name: &str) -> Value {
    serde_json::from_str(&example(name)).unwrap()
}

/// The files in a directory but `result.json`.
fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "result.json")
        .collect();
    names.sort();
    names
}

/// (name, format) of each listed artifact, sorted by name.
fn listed(result: &Value) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = result["artifacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            (
                a["name"].as_str().unwrap().to_string(),
                a["format"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn a_job_writes_what_it_asks_for_and_nothing_else() {
    let dir = scratch("asks");
    // no `artifacts`: the summaries, and on a small network the 3D view; a
    // uniaxial scene has no summary
    let (code, r) = msm_run(&example_json("uniaxial-s18.json"), &dir, &[]);
    assert_eq!(code, 0, "{r}");
    assert_eq!(files_in(&dir), ["scene-0.view"]);
    assert_eq!(listed(&r), [("scene-0.view".into(), "view".into())]);
    // the cantilever's profiles are summaries
    let (_, r) = msm_run(&example_json("cantilever.json"), &dir, &[]);
    assert_eq!(
        listed(&r),
        [
            ("scene-0-profile.csv".into(), "summary".into()),
            ("scene-0.view".into(), "view".into()),
            ("scene-1-profile.csv".into(), "summary".into()),
            ("scene-1.view".into(), "view".into())
        ]
    );
    assert_eq!(
        files_in(&dir),
        [
            "scene-0-profile.csv",
            "scene-0.view",
            "scene-1-profile.csv",
            "scene-1.view"
        ]
    );
    for a in r["artifacts"].as_array().unwrap() {
        let on_disk = std::fs::metadata(dir.join(a["name"].as_str().unwrap()))
            .unwrap()
            .len();
        assert_eq!(a["bytes"], on_disk, "{a}");
        let ctype = if a["format"] == "view" {
            "application/vnd.msm.view"
        } else {
            "text/csv; charset=utf-8"
        };
        assert_eq!(a["content_type"], ctype);
    }
    // the job's list, replaced by a scene's own
    let mut job = example_json("cantilever.json");
    job["artifacts"] = json!(["npz", "lammps.gz"]);
    job["scenes"][1]["artifacts"] = json!(["vtu"]);
    let (_, r) = msm_run(&job, &dir, &[]);
    assert_eq!(
        listed(&r),
        [
            ("scene-0.lammps.gz".into(), "lammps.gz".into()),
            ("scene-0.npz".into(), "npz".into()),
            ("scene-1.vtu".into(), "vtu".into())
        ]
    );
    assert_eq!(
        files_in(&dir),
        ["scene-0.lammps.gz", "scene-0.npz", "scene-1.vtu"]
    );
    // the command line replaces both; `none` writes nothing at all
    let (_, r) = msm_run(&job, &dir, &["--artifacts", "none"]);
    assert_eq!(r["artifacts"], json!([]));
    assert!(files_in(&dir).is_empty());
    let (_, r) = msm_run(&job, &dir, &["--artifacts", "vtk,summary"]);
    assert_eq!(listed(&r).len(), 4, "{:?}", listed(&r));
    assert_eq!(files_in(&dir).len(), 4);
    // a scene that solves nothing has no `artifacts`
    let mut job = example_json("bar-s18.json");
    job["scenes"][0]["artifacts"] = json!("all");
    let (code, e) = msm_run(&job, &dir, &[]);
    assert_eq!(code, 2, "{e}");
    assert_eq!(e["error"]["field"], "scenes[0].artifacts", "{e}");
    // an unknown format is named by its place
    let mut job = example_json("cantilever.json");
    job["artifacts"] = json!(["vtu", "vtx"]);
    let (_, e) = msm_run(&job, &dir, &[]);
    assert_eq!(e["error"]["field"], "artifacts[1]", "{e}");
    assert_eq!(e["error"]["constraint"], "schema", "{e}");
    // --artifacts without --out has nowhere to write
    let job = dir.with_extension("job.json");
    let res = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q"])
        .arg(&job)
        .args(["--artifacts", "all"])
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&res.stderr).contains("--out"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_artifact_budget_is_checked_up_front() {
    let dir = scratch("budget");
    let mut job = example_json("uniaxial-s18.json");
    // 2673 nodes, 20784 springs: the legacy VTK bound is over 1 MB
    job["artifacts"] = json!(["vtk"]);
    let (code, e) = msm_run(&job, &dir, &["--max-artifact-gib", "0.001"]);
    assert_eq!(code, 2, "{e}");
    assert_eq!(e["error"]["code"], "job_too_big", "{e}");
    assert_eq!(e["error"]["field"], "artifacts", "{e}");
    assert!(e["error"]["estimate"].as_f64().unwrap() > 1.0e6, "{e}");
    assert!(files_in(&dir).is_empty());
    // the compact summary of the same job fits
    job["artifacts"] = json!(["summary"]);
    let (code, r) = msm_run(&job, &dir, &["--max-artifact-gib", "0.001"]);
    assert_eq!(code, 0, "{r}");
    // JSON is for small networks: by name it is refused, within "all" left out
    let big = json!({"network": {"kind": "cubic", "spacing": 1},
        "shape": {"kind": "box", "size": [60, 30, 30]},
        "material": {"youngs_modulus": 1},
        "scenes": [{"kind": "uniaxial", "artifacts": ["npz", "json"]}]});
    let e = msm::job::admit(&big.to_string(), &msm::job::Limits::default()).unwrap_err();
    assert_eq!(e.field(), Some("scenes[0].artifacts"), "{e}");
    assert!(e.to_string().contains("npz"), "{e}");
    let mut all = big.clone();
    all["scenes"][0]["artifacts"] = json!("all");
    let plan = msm::job::admit(&all.to_string(), &msm::job::Limits::default()).unwrap();
    let formats = &plan.artifacts[0].formats;
    assert!(
        !formats.contains(&msm::artifacts::Format::Json),
        "{formats:?}"
    );
    assert!(
        formats.contains(&msm::artifacts::Format::Npz),
        "{formats:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every format of four scenes (a lattice under uniaxial load, a random
/// cantilever, a drying block with broken springs, a point force), read by
/// numpy, meshio, VTK and LAMMPS, and checked against the result and each
/// other (tests/artifacts/read.py).
#[test]
fn third_party_readers_agree_with_every_format() {
    let jobs = [
        ("uniaxial", example_json("uniaxial-s18.json")),
        ("random", example_json("cantilever-random.json")),
        ("drying", example_json("drying-cubic.json")),
        ("sheet", example_json("sheet-kirkwood.json")),
        (
            "point",
            json!({"network": {"kind": "cubic", "spacing": 0.5},
                "shape": {"kind": "sphere", "radius": 3},
                "material": {"youngs_modulus": 100, "poisson_ratio": 0.25},
                "scenes": [{"kind": "point_force", "force": [0, 10, 0], "outer": "kelvin"}]}),
        ),
    ];
    let mut dirs = Vec::new();
    for (name, job) in jobs {
        let dir = scratch(&format!("read-{name}"));
        let (code, r) = msm_run(&job, &dir, &["--artifacts", "all"]);
        assert_eq!(code, 0, "{name}: {r}");
        assert!(listed(&r).len() >= 7, "{name}: {:?}", listed(&r));
        dirs.push(dir);
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/artifacts/run");
    let out = Command::new(script).args(&dirs).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let files: usize = dirs.iter().map(|d| files_in(d).len()).sum();
    assert!(
        stdout.contains(&format!("ok {files} files")),
        "{stdout}\n{stderr}"
    );
    for d in dirs {
        let _ = std::fs::remove_dir_all(d);
    }
}

async fn artifact_job(c: &reqwest::Client, s: &Server, artifacts: Value) -> (String, Value) {
    let mut job = example_json("cantilever.json");
    job["artifacts"] = artifacts;
    let (code, body) = post(c, s, &job.to_string()).await;
    assert_eq!(code, 202, "{body}");
    let id = body["id"].as_str().unwrap().to_string();
    let job = wait_status(c, s, &id, "succeeded", 120).await;
    (id, job["result"].clone())
}

fn header<'a>(r: &'a reqwest::Response, name: &str) -> &'a str {
    r.headers()
        .get(name)
        .map(|v| v.to_str().unwrap())
        .unwrap_or("")
}

#[tokio::test]
async fn downloads_stream_with_length_ranges_and_gzip() {
    let data = data_dir("art-download");
    let s = Server::start(&data, &[]);
    let c = reqwest::Client::new();
    let (id, result) = artifact_job(&c, &s, json!(["summary", "vtk", "vtu", "npz"])).await;
    let arts = result["artifacts"].as_array().unwrap();
    assert_eq!(arts.len(), 8, "{arts:?}");
    let url = |name: &str| s.url(&format!("/jobs/{id}/artifacts/{name}"));
    let mut total = 0;
    for a in arts {
        let name = a["name"].as_str().unwrap();
        let on_disk = std::fs::read(data.join("artifacts").join(&id).join(name)).unwrap();
        assert_eq!(a["bytes"], on_disk.len(), "{a}");
        total += on_disk.len();
        let r = c.get(url(name)).send().await.unwrap();
        assert_eq!(r.status(), 200, "{name}");
        assert_eq!(header(&r, "content-type"), a["content_type"], "{name}");
        assert_eq!(header(&r, "content-length"), on_disk.len().to_string());
        assert_eq!(header(&r, "accept-ranges"), "bytes");
        assert!(header(&r, "content-disposition").contains(name));
        assert!(r.bytes().await.unwrap() == on_disk, "{name}");
    }
    // a download resumed with a range, and the last bytes
    let whole = std::fs::read(data.join("artifacts").join(&id).join("scene-0.vtk")).unwrap();
    let size = whole.len();
    let range = |spec: String| {
        let c = c.clone();
        let u = url("scene-0.vtk");
        async move { c.get(u).header("range", spec).send().await.unwrap() }
    };
    let first = range("bytes=0-999".into()).await;
    assert_eq!(first.status(), 206);
    assert_eq!(
        header(&first, "content-range"),
        format!("bytes 0-999/{size}")
    );
    let mut joined = first.bytes().await.unwrap().to_vec();
    let rest = range("bytes=1000-".into()).await;
    assert_eq!(rest.status(), 206);
    assert_eq!(header(&rest, "content-length"), (size - 1000).to_string());
    joined.extend_from_slice(&rest.bytes().await.unwrap());
    assert!(joined == whole, "the two ranges make the file");
    let tail = range("bytes=-10".into()).await;
    assert!(tail.bytes().await.unwrap() == whole[size - 10..]);
    // a range in another unit is ignored: the whole file
    let r = range("pages=1-2".into()).await;
    assert_eq!(r.status(), 200);
    assert!(r.bytes().await.unwrap() == whole);
    for bad in [
        format!("bytes={size}-"),
        "bytes=0-1,5-6".into(),
        "bytes=abc".into(),
    ] {
        let r = range(bad.clone()).await;
        assert_eq!(r.status(), 416, "{bad}");
        assert_eq!(
            header(&r, "content-range"),
            format!("bytes */{size}"),
            "{bad}"
        );
        let e: Value = r.json().await.unwrap();
        assert_eq!(e["error"]["code"], "range_not_satisfiable", "{bad}: {e}");
    }
    // gzip on the way for text, when asked; the compressed formats as they are
    let r = c
        .get(url("scene-0.vtk"))
        .header("accept-encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(header(&r, "content-encoding"), "gzip");
    let zipped = r.bytes().await.unwrap();
    assert!(zipped.len() < size * 3 / 4, "{} of {size}", zipped.len());
    let mut text = Vec::new();
    flate2::read::GzDecoder::new(&zipped[..])
        .read_to_end(&mut text)
        .unwrap();
    assert!(text == whole, "gzip decodes to the file");
    for name in ["scene-0.npz", "scene-0.vtu"] {
        let r = c
            .get(url(name))
            .header("accept-encoding", "gzip")
            .send()
            .await
            .unwrap();
        assert_eq!(header(&r, "content-encoding"), "", "{name}");
        assert!(!header(&r, "content-length").is_empty(), "{name}");
    }
    // HEAD: the length, no body
    let r = c.head(url("scene-0.vtu")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert!(!header(&r, "content-length").is_empty());
    assert!(r.bytes().await.unwrap().is_empty());
    // not found: no such file, a hidden one, a path outside
    for name in ["scene-9.vtu", ".scene-0.vtu.partial", "..%2Fmsm.db"] {
        assert_eq!(status(&c, &url(name)).await, 404, "{name}");
    }
    // the directory's total in /metrics
    let m = c.get(s.url("/metrics")).send().await.unwrap();
    let m = m.text().await.unwrap();
    assert!(
        m.contains(&format!("msm_artifact_bytes {total}\n")),
        "{total}: {m}"
    );
    assert!(m.contains("msm_artifact_files 8\n"), "{m}");
}

/// Resident and peak resident memory of a process, in bytes.
fn memory(pid: u32) -> (u64, u64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let kb = |key: &str| -> u64 {
        status
            .lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse().ok())
            .unwrap()
    };
    (kb("VmRSS:") * 1024, kb("VmHWM:") * 1024)
}

/// A 300 MB artifact streams through: the server's peak memory does not grow
/// with the file, and a range resumes the download near its end.
#[tokio::test]
async fn a_big_download_streams_in_flat_memory() {
    use futures_util::StreamExt;
    let data = data_dir("art-big");
    let s = Server::start(&data, &[]);
    let c = reqwest::Client::new();
    let (id, _) = artifact_job(&c, &s, json!(["vtk"])).await;
    // stand in for a 10^6-node file: the same name, 300 MB (sparse)
    let size: u64 = 300 << 20;
    let path = data.join("artifacts").join(&id).join("scene-0.vtk");
    std::fs::OpenOptions::new()
        .write(true)
        .open(&path)
        .unwrap()
        .set_len(size)
        .unwrap();
    let url = s.url(&format!("/jobs/{id}/artifacts/scene-0.vtk"));
    let (before, peak_before) = memory(s.child.id());
    let r = c.get(&url).send().await.unwrap();
    assert_eq!(header(&r, "content-length"), size.to_string());
    let mut got = 0u64;
    let mut body = r.bytes_stream();
    while let Some(chunk) = body.next().await {
        got += chunk.unwrap().len() as u64;
    }
    assert_eq!(got, size);
    let (_, peak) = memory(s.child.id());
    // (the earlier peak, of the job's own run, may be higher than now)
    assert!(
        peak < before.max(peak_before) + (48 << 20),
        "the server's peak memory rose from {before} to {peak} bytes for a {size}-byte file"
    );
    let r = c
        .get(&url)
        .header("range", format!("bytes={}-", size - 4096))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 206);
    assert_eq!(r.bytes().await.unwrap().len(), 4096);
}
