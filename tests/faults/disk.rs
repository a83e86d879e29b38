//! The disk under the server: a data directory on a 24 MiB tmpfs that fills
//! up, and an artifacts directory remounted read-only. Jobs the disk stops
//! end `storage_full` or `storage_unavailable` with their partial files
//! removed, admission refuses what cannot fit (507 with the sizes), /health
//! says `degraded` or `unhealthy` while it lasts and `ok` as soon as it is
//! over, and new jobs run again, all without a restart. Mounting needs root
//! (as on this machine and in CI): a refused mount fails the test, saying
//! why.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Value};

use crate::common::*;
use crate::error_code;

const MIB: u64 = 1 << 20;

/// A tmpfs of `mib` MiB mounted on a directory, unmounted when dropped
/// (declare it before the server, so that the server stops first).
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, mib: u64) -> Tmpfs {
        std::fs::create_dir_all(dir).unwrap();
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={mib}m"), "tmpfs"])
            .arg(dir)
            .output()
            .expect("mount(8) runs");
        assert!(
            out.status.success(),
            "this test mounts a tmpfs (it needs root): mount -t tmpfs on {} was refused: {}",
            dir.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
        Tmpfs(dir.to_path_buf())
    }

    /// `mount -o remount,OPTS`: `ro` or `rw`.
    fn remount(&self, opts: &str) {
        let out = Command::new("mount")
            .args(["-o", &format!("remount,{opts}")])
            .arg(&self.0)
            .output()
            .expect("mount(8) runs");
        assert!(
            out.status.success(),
            "remount,{opts} of {}: {}",
            self.0.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }

    /// Fill it with a file until `leave` bytes are free (as the server
    /// counts them).
    fn fill(&self, name: &str, leave: u64) {
        use std::io::Write;
        let free = msm::service::disk::probe(&self.0).unwrap().free;
        let mut f = std::fs::File::create(self.0.join(name)).unwrap();
        let chunk = vec![0u8; MIB as usize];
        let mut left = free.saturating_sub(leave);
        while left > 0 {
            let n = left.min(MIB) as usize;
            f.write_all(&chunk[..n]).unwrap();
            left -= n as u64;
        }
        f.sync_all().unwrap();
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let done = Command::new("umount").arg(&self.0).status();
        if !done.is_ok_and(|s| s.success()) {
            let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        }
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A job whose one scene writes a legacy VTK file: `size` 4 writes 4.8 MB
/// (its admission estimate is 6.2 MB) in about two seconds; `size` 8 is
/// estimated at 52 MB.
fn fill_job(size: u32) -> String {
    json!({"name": "fill", "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25,
        "placement": "node_centered"}, "shape": {"kind": "box", "size": [2 * size, size, size]},
        "material": {"youngs_modulus": 250}, "scenes": [{"kind": "uniaxial", "strain": 0.001}],
        "artifacts": ["vtk"]})
    .to_string()
}

/// /health's status code and body.
async fn health(c: &reqwest::Client, s: &Server) -> (u16, Value) {
    let r = c.get(s.url("/health")).send().await.unwrap();
    (r.status().as_u16(), r.json().await.unwrap())
}

/// The free bytes /health reports for the disk.
fn free_bytes(h: &Value) -> u64 {
    h["disk"]["free_bytes"]
        .as_u64()
        .unwrap_or_else(|| panic!("{h}"))
}

/// `msm serve` on one core (`RAYON_NUM_THREADS=1`): these tests run beside
/// the timing test of /health, and their jobs need no more.
fn start(root: &Path, args: &[&str]) -> Server {
    Server::start_env(root, args, &[("RAYON_NUM_THREADS", "1")])
}

/// Jobs admitted and not yet run when the disk changes under them: the
/// server is killed (SIGKILL: a job it had started cannot finish; the next
/// start queues it again) and started again once `change` ran. No job has
/// to keep the worker busy meanwhile, so the test costs little CPU beside
/// the others.
fn while_stopped(s: Server, root: &Path, args: &[&str], change: impl FnOnce()) -> Server {
    s.kill();
    change();
    start(root, args)
}

async fn submit(c: &reqwest::Client, s: &Server, body: &str) -> String {
    let (code, j) = post(c, s, body).await;
    assert_eq!(code, 202, "{j}");
    j["id"].as_str().unwrap().to_string()
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            } else {
                out.push(e.path());
            }
        }
    }
    out
}

/// A failed job: the disk's `code` at stage `artifacts`, its files gone.
fn stopped_by_the_disk(job: &Value, code: &str, artifacts: &Path) {
    assert_eq!(error_code(job), code, "{job}");
    assert_eq!(job["error"]["stage"], "artifacts", "{job}");
    let id = job["id"].as_str().unwrap();
    assert!(!artifacts.join(id).exists(), "the files of {id} were kept");
}

/// A 507 `storage_full` refusal with its sizes; the needed bytes exceed the
/// free ones beyond the reserve.
fn refused_for_space(code: u16, e: &Value, reserve: u64) {
    assert_eq!(code, 507, "{e}");
    let e = &e["error"];
    assert_eq!(e["code"], "storage_full", "{e}");
    let (needed, free) = (
        e["needed_bytes"].as_u64().unwrap(),
        e["free_bytes"].as_u64().unwrap(),
    );
    assert_eq!(e["reserve_bytes"], reserve, "{e}");
    assert!(needed > free.saturating_sub(reserve), "{e}");
    let m = e["message"].as_str().unwrap();
    assert!(
        m.contains(&needed.to_string()) && m.contains(&free.to_string()),
        "{m}"
    );
}

#[tokio::test]
async fn a_disk_that_fills_up_fails_jobs_storage_full_refuses_what_cannot_fit_and_recovers() {
    let root = data_dir("disk-full");
    let fs = Tmpfs::mount(&root, 24);
    let artifacts = root.join("artifacts");
    let reserve = 4 * MIB;
    let c = reqwest::Client::new();
    let args = ["--workers", "1", "--min-free-mib", "4"];
    let s = start(&root, &args);
    let (code, h) = health(&c, &s).await;
    assert_eq!((code, h["status"].as_str()), (200, Some("ok")), "{h}");
    assert_eq!(h["disk"]["reserve_bytes"], reserve);
    assert!(free_bytes(&h) > 20 * MIB, "{h}");
    let metrics = get_text(&c, &s.url("/metrics")).await;
    for line in [
        "msm_disk_free_bytes{dir=\"artifacts\"} ",
        "msm_disk_free_bytes{dir=\"data\"} ",
    ] {
        assert!(metrics.contains(line), "{metrics}");
    }

    // a job whose artifacts cannot fit, even on the empty disk, is refused
    // and not stored
    let (code, e) = post(&c, &s, &fill_job(8)).await;
    refused_for_space(code, &e, reserve);
    // and so is a sweep whose children's artifacts fit one by one (6.2 MB
    // each) but not together
    let mut template: Value = serde_json::from_str(&fill_job(4)).unwrap();
    template.as_object_mut().unwrap().remove("name");
    let sweep = json!({"name": "fills", "template": template,
        "parameters": {"material.youngs_modulus": [100, 200, 300, 400]}});
    let (code, _, e) = post_sweep(&c, &s, &sweep, None).await;
    refused_for_space(code, &e, reserve);
    assert!(
        e["error"]["needed_bytes"].as_u64().unwrap() > 20 * MIB,
        "{e}"
    );
    assert_eq!(get_json(&c, &s.url("/jobs")).await["total"], 0);

    // two jobs admitted; the disk fills (to 3 MiB free: below the reserve,
    // and less than either job writes) before they run
    let jobs = [
        submit(&c, &s, &fill_job(4)).await,
        submit(&c, &s, &fill_job(4)).await,
    ];
    let s = while_stopped(s, &root, &args, || fs.fill("ballast", 3 * MIB));
    let (code, h) = health(&c, &s).await;
    assert_eq!((code, h["status"].as_str()), (200, Some("degraded")), "{h}");
    assert_eq!(h["disk"]["status"], "degraded", "{h}");
    assert!(
        h["disk"]["problem"]
            .as_str()
            .unwrap()
            .contains("nearly full"),
        "{h}"
    );
    // nothing that writes artifacts fits now
    let (code, e) = post(&c, &s, &fill_job(4)).await;
    refused_for_space(code, &e, reserve);
    for id in &jobs {
        let job = wait_status(&c, &s, id, "failed", 60).await;
        stopped_by_the_disk(&job, "storage_full", &artifacts);
        assert!(
            job["error"]["message"]
                .as_str()
                .unwrap()
                .contains("No space left"),
            "{job}"
        );
    }
    // no partial file is left, and the server is up and still degraded
    let partial: Vec<_> = files_under(&artifacts)
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(partial.is_empty(), "{partial:?}");
    let (code, h) = health(&c, &s).await;
    assert_eq!((code, h["status"].as_str()), (200, Some("degraded")), "{h}");

    // full (under 1 MiB free): unhealthy, and admission still refuses
    fs.fill("ballast-2", 64 << 10);
    let (code, h) = health(&c, &s).await;
    assert_eq!(
        (code, h["status"].as_str()),
        (503, Some("unhealthy")),
        "{h}"
    );
    assert_eq!(h["disk"]["status"], "unhealthy", "{h}");
    assert!(h["problem"].as_str().unwrap().contains("full"), "{h}");
    let (code, e) = post(&c, &s, &fill_job(4)).await;
    refused_for_space(code, &e, reserve);

    // space freed: healthy at the next ask, and jobs run again
    std::fs::remove_file(root.join("ballast")).unwrap();
    std::fs::remove_file(root.join("ballast-2")).unwrap();
    let (code, h) = health(&c, &s).await;
    assert_eq!((code, h["status"].as_str()), (200, Some("ok")), "{h}");
    assert!(h["problem"].is_null(), "{h}");
    let id = submit(&c, &s, &fill_job(4)).await;
    let job = wait_status(&c, &s, &id, "succeeded", 60).await;
    let listed = &job["result"]["artifacts"][0];
    assert_eq!(listed["name"], "scene-0.vtk", "{job}");
    let on_disk = std::fs::metadata(artifacts.join(&id).join("scene-0.vtk")).unwrap();
    assert_eq!(listed["bytes"], on_disk.len());
    assert!(on_disk.len() > 4 * MIB);
    // the jobs the disk stopped stay on record as they ended
    for id in &jobs {
        let job = get_json(&c, &s.url(&format!("/jobs/{id}"))).await;
        assert_eq!(error_code(&job), "storage_full", "{job}");
    }
    drop(s);
    drop(fs);
}

#[tokio::test]
async fn a_read_only_artifacts_directory_gives_storage_unavailable_and_unhealthy() {
    let root = data_dir("disk-ro");
    let artifacts = root.with_file_name(format!(
        "{}-artifacts",
        root.file_name().unwrap().to_string_lossy()
    ));
    let fs = Tmpfs::mount(&artifacts, 24);
    let c = reqwest::Client::new();
    let dir = artifacts.to_str().unwrap();
    let args = [
        "--workers",
        "1",
        "--min-free-mib",
        "1",
        "--artifacts-dir",
        dir,
    ];
    let s = start(&root, &args);
    let (code, h) = health(&c, &s).await;
    assert_eq!((code, h["status"].as_str()), (200, Some("ok")), "{h}");

    // a job admitted; the artifacts directory turns read-only before it runs
    let waiting = submit(&c, &s, &fill_job(4)).await;
    let s = while_stopped(s, &root, &args, || fs.remount("ro"));
    let (code, h) = health(&c, &s).await;
    assert_eq!(
        (code, h["status"].as_str()),
        (503, Some("unhealthy")),
        "{h}"
    );
    let problem = h["disk"]["problem"].as_str().unwrap();
    assert!(
        problem.contains("artifacts directory cannot be written"),
        "{h}"
    );
    assert!(!problem.contains(dir), "/health names no path: {problem}");
    // a job that writes artifacts is refused for now (503, retry later)
    let r = c
        .post(s.url("/jobs"))
        .header("content-type", "application/json")
        .body(fill_job(4))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 503);
    assert!(r.headers().contains_key("retry-after"));
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "storage_unavailable", "{e}");
    // the admitted one runs and is stopped by the disk
    let job = wait_status(&c, &s, &waiting, "failed", 60).await;
    stopped_by_the_disk(&job, "storage_unavailable", &artifacts);
    assert!(
        job["error"]["message"]
            .as_str()
            .unwrap()
            .contains("Read-only"),
        "{job}"
    );

    // writable again: healthy at the next ask, and jobs run
    fs.remount("rw");
    let (code, h) = health(&c, &s).await;
    assert_eq!((code, h["status"].as_str()), (200, Some("ok")), "{h}");
    let id = submit(&c, &s, &fill_job(4)).await;
    let job = wait_status(&c, &s, &id, "succeeded", 60).await;
    assert!(artifacts.join(&id).join("scene-0.vtk").is_file(), "{job}");
    drop(s);
    drop(fs);
    let _ = std::fs::remove_dir_all(&root);
}
