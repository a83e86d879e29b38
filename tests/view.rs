//! `GET /jobs/{id}/scenes/{n}/view` against the real server: the view a
//! small job keeps by default, read back from its binary layout (counts, a
//! cantilever's tip against the result's number, a drying job's broken
//! springs against its count, a modes scene's frames), gzip, the ETag and
//! its 304, and the 404 of a scene without a view.

mod common;

use std::io::Read;

use common::*;
use serde_json::{json, Value};

/// A view file: its header and its arrays' bytes.
struct View {
    header: Value,
    arrays: Vec<u8>,
}

impl View {
    fn parse(bytes: &[u8]) -> View {
        assert_eq!(&bytes[..8], b"MSMVIEW1");
        let len = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
        assert_eq!((12 + len) % 4, 0, "the arrays start 4-aligned");
        View {
            header: serde_json::from_slice(&bytes[12..12 + len]).unwrap(),
            arrays: bytes[12 + len..].to_vec(),
        }
    }

    fn array(&self, name: &str) -> (usize, usize, &[u8]) {
        let a = self.header["arrays"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["name"] == name)
            .unwrap_or_else(|| panic!("no array {name}: {}", self.header));
        let (off, count, comp) = (
            a["offset"].as_u64().unwrap() as usize,
            a["count"].as_u64().unwrap() as usize,
            a["components"].as_u64().unwrap() as usize,
        );
        (count, comp, &self.arrays[off..off + 4 * count * comp])
    }

    fn f32s(&self, name: &str) -> Vec<f32> {
        let (_, _, b) = self.array(name);
        b.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn u32s(&self, name: &str) -> Vec<u32> {
        let (_, _, b) = self.array(name);
        b.chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
}

async fn finished(client: &reqwest::Client, s: &Server, body: &str) -> (String, Value) {
    let (code, accepted) = post(client, s, body).await;
    assert_eq!(code, 202, "{accepted}");
    let id = accepted["id"].as_str().unwrap().to_string();
    let job = wait_status(client, s, &id, "succeeded", 120).await;
    (id, job)
}

async fn view(client: &reqwest::Client, s: &Server, id: &str, n: usize) -> View {
    let r = client
        .get(s.url(&format!("/jobs/{id}/scenes/{n}/view")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "application/vnd.msm.view");
    View::parse(&r.bytes().await.unwrap())
}

#[tokio::test]
async fn a_cantilever_keeps_its_view_and_serves_it_gzipped_with_an_etag() {
    let s = Server::start(&data_dir("view-cantilever"), &[]);
    let client = reqwest::Client::new();
    let (id, job) = finished(&client, &s, &example("cantilever.json")).await;
    let result = &job["result"];
    let url = s.url(&format!("/jobs/{id}/scenes/0/view"));
    let r = client
        .get(&url)
        .header("accept-encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-encoding"], "gzip");
    let tag = r.headers()["etag"].to_str().unwrap().to_string();
    let mut bytes = Vec::new();
    flate2::read::GzDecoder::new(&r.bytes().await.unwrap()[..])
        .read_to_end(&mut bytes)
        .unwrap();
    let v = View::parse(&bytes);
    let (n, m) = (
        result["network"]["nodes"].as_u64().unwrap() as usize,
        result["network"]["springs"].as_u64().unwrap() as usize,
    );
    assert_eq!(v.header["subset"], "all");
    assert_eq!(
        (v.header["nodes"].as_u64(), v.header["springs"].as_u64()),
        (Some(n as u64), Some(m as u64))
    );
    // geometry: 12 bytes a node and 8 a spring; each field its own
    assert_eq!(v.array("positions").0, n);
    assert_eq!(v.array("springs").0, m);
    assert!(v.u32s("springs").iter().all(|&i| (i as usize) < n));
    assert!(bytes.len() < 12 * n + 8 * m + 16 * n + 8 * m + 65536);
    // the tip: the mean deflection of the last layer, as the result says
    let pos = v.f32s("positions");
    let u = v.f32s("displacement");
    let xmax = pos.chunks_exact(3).map(|p| p[0]).fold(f32::MIN, f32::max);
    let tip: Vec<f64> = (0..n)
        .filter(|&k| pos[3 * k] >= xmax - 1e-4)
        .map(|k| u[3 * k + 1] as f64)
        .collect();
    let tip = tip.iter().sum::<f64>() / tip.len() as f64;
    let want = result["scenes"][0]["tip_deflection"].as_f64().unwrap();
    assert!(
        (tip - want).abs() <= 1e-5 * want.abs(),
        "view {tip}, result {want}"
    );
    // the fields a cantilever has, with units and ticks covering them
    let fields = v.header["fields"].as_array().unwrap();
    let names: Vec<&str> = fields.iter().map(|f| f["name"].as_str().unwrap()).collect();
    for want in [
        "displacement_magnitude",
        "displacement_y",
        "strain",
        "force",
    ] {
        assert!(names.contains(&want), "{names:?}");
    }
    for f in fields {
        assert!(
            f["lo"].as_f64() <= f["min"].as_f64() && f["hi"].as_f64() >= f["max"].as_f64(),
            "{f}"
        );
        assert!(!f["unit"].as_str().unwrap().is_empty());
    }
    assert_eq!(v.f32s("strain").len(), m);
    // the same view again: 304 with its tag
    let again = client
        .get(&url)
        .header("if-none-match", &tag)
        .send()
        .await
        .unwrap();
    assert_eq!(again.status(), 304);
    // the result lists the file among its artifacts
    let artifacts = result["artifacts"].as_array().unwrap();
    assert!(artifacts
        .iter()
        .any(|a| a["name"] == "scene-0.view" && a["format"] == "view"));
}

#[tokio::test]
async fn drying_and_modes_views_carry_their_breaks_and_frames() {
    let s = Server::start(&data_dir("view-drying-modes"), &[]);
    let client = reqwest::Client::new();
    let (id, job) = finished(&client, &s, &example("drying-cubic.json")).await;
    let v = view(&client, &s, &id, 0).await;
    let broken = v.f32s("broken_step");
    let cracks = broken.iter().filter(|&&b| b > 0.0).count();
    assert_eq!(
        cracks as u64,
        job["result"]["scenes"][0]["broken_springs"]
            .as_u64()
            .unwrap()
    );
    assert!(cracks > 0);
    let steps = v.header["steps"].as_u64().unwrap();
    assert!((1..=10).contains(&steps), "{steps}");
    assert!(broken.iter().all(|&b| b <= steps as f32));

    let (id, job) = finished(&client, &s, &example("modes.json")).await;
    let v = view(&client, &s, &id, 0).await;
    let count = job["result"]["scenes"][0]["modes"]
        .as_array()
        .unwrap()
        .len();
    assert_eq!(v.header["frames"]["kind"], "modes");
    assert_eq!(v.header["frames"]["count"].as_u64(), Some(count as u64));
    let n = v.header["nodes"].as_u64().unwrap() as usize;
    assert_eq!(v.array("frames").0, count * n);
    assert_eq!(
        v.header["frames"]["fields"].as_array().unwrap().len(),
        count
    );
}

#[tokio::test]
async fn a_scene_without_a_view_says_how_to_keep_one() {
    let s = Server::start(&data_dir("view-none"), &[]);
    let client = reqwest::Client::new();
    let job = json!({"name": "no-view", "network": {"kind": "cubic", "spacing": 0.5},
        "shape": {"kind": "box", "size": [4, 1, 1]}, "material": {"youngs_modulus": 100},
        "scenes": [{"kind": "moduli"}, {"kind": "cantilever", "artifacts": ["summary"]}]})
    .to_string();
    let (id, _) = finished(&client, &s, &job).await;
    for n in [0, 1, 7] {
        let r = client
            .get(s.url(&format!("/jobs/{id}/scenes/{n}/view")))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 404);
        let e: Value = r.json().await.unwrap();
        assert_eq!(e["error"]["code"], "not_found");
        let msg = e["error"]["message"].as_str().unwrap();
        assert!(
            msg.contains("kept no 3D view") && msg.contains("\"view\""),
            "{msg}"
        );
    }
    let r = client
        .get(s.url("/jobs/nosuchjob/scenes/0/view"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
}
