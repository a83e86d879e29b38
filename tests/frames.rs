//! A `dynamic` scene's live frames over the job's event stream: `frame`
//! events at most `--max-frame-rate` a second, the newest one each time,
//! with the count of the frames the stream skipped; they decode to the
//! network's displacements, and the stream still ends with the job's
//! terminal status.

mod common;

use base64::Engine;
use common::*;
use serde_json::json;

fn floats(b64: &str) -> Vec<f32> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(b64)
        .unwrap();
    bytes
        .chunks(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[tokio::test]
async fn frames_stream_at_the_rate_limit_and_count_what_they_skip() {
    let s = Server::start(&data_dir("frames"), &["--max-frame-rate", "20"]);
    let c = reqwest::Client::new();
    // a plucked bar of 640 nodes for 60 000 steps, a frame every 50: many
    // more frames than 20 a second
    let job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25},
        "shape": {"kind": "box", "size": [10, 1, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": [{"kind": "dynamic", "steps": 60000, "frame_every": 50,
            "release": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.25}}, "force": [0, -0.5, 0]}]}]
    });
    let (code, body) = post(&c, &s, &job.to_string()).await;
    assert_eq!(code, 202, "{body}");
    let events = follow(
        &c,
        &s.url(body["links"]["events"].as_str().unwrap()),
        None,
        usize::MAX,
    )
    .await;
    let frames: Vec<&Sse> = events.iter().filter(|e| e.event == "frame").collect();
    assert_eq!(ending(&events, "succeeded").event, "result");
    let result = &events
        .iter()
        .rev()
        .find(|e| e.event == "result")
        .unwrap()
        .data;
    let made = result["scenes"][0]["frames"]["frames"].as_u64().unwrap();
    assert_eq!(made, 60000 / 50 + 1);
    assert!(frames.len() >= 2, "{} frames", frames.len());
    assert!(
        (frames.len() as u64) < made,
        "a frame a step sent: no rate limit"
    );
    let n = result["network"]["nodes"].as_u64().unwrap() as usize;
    let mut next = 0u64;
    let mut shown_tip = Vec::new();
    for f in &frames {
        let d = &f.data;
        let index = d["index"].as_u64().unwrap();
        // the skipped ones are those between this frame and the last sent
        assert_eq!(d["skipped"].as_u64().unwrap(), index - next, "{d:.300}");
        next = index + 1;
        assert_eq!(d["step"].as_u64().unwrap(), 50 * index);
        assert_eq!(d["subset"], "all");
        assert_eq!(d["count"].as_u64().unwrap() as usize, n);
        assert_eq!(d["nodes"].as_u64().unwrap() as usize, n);
        assert!(d.get("ids").is_none());
        let u = floats(d["displacement"].as_str().unwrap());
        assert_eq!(u.len(), 3 * n);
        assert!(u.iter().all(|x| x.is_finite()));
        // the last node is at the free end's far corner: it moves in y
        shown_tip.push(u[3 * (n - 1) + 1]);
    }
    // the events of the log keep their ids in order; frames carry none
    let logged: Vec<&Sse> = events.iter().filter(|e| e.event != "frame").collect();
    assert!(logged.windows(2).all(|w| w[0].id < w[1].id));
    // a released tip swings both ways
    let (lo, hi) = shown_tip
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    if frames.len() >= 8 {
        assert!(lo < 0.0 && hi > lo, "{shown_tip:?}");
    }
}

#[tokio::test]
async fn frames_over_the_stream_budget_are_refused_up_front() {
    let s = Server::start(&data_dir("frames-budget"), &["--max-frame-mib", "1"]);
    let c = reqwest::Client::new();
    let job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25},
        "shape": {"kind": "box", "size": [10, 1, 1]},
        "material": {"youngs_modulus": 250},
        "scenes": [{"kind": "dynamic", "steps": 1000, "frame_every": 1}]
    });
    let (code, body) = post(&c, &s, &job.to_string()).await;
    assert_eq!(code, 422, "{body}");
    assert_eq!(body["error"]["field"], "scenes[0].frame_every", "{body}");
    let msg = body["error"]["message"].as_str().unwrap();
    assert!(msg.contains("--max-frame-mib"), "{msg}");
}
