//! Live frames of running jobs (a `dynamic` scene's displacements), apart
//! from the event log: a frame is never stored, and each job keeps only its
//! latest one, in a `watch` slot. The job replaces it and never waits; each
//! SSE stream sends the newest frame it has not sent, at most
//! `max_frame_rate` a second and `max_frame_bytes` in all, and tells the
//! client how many it skipped. A slow client costs the job nothing but the
//! slot, and the job encodes a frame only while someone listens, at most at
//! the rate a stream may send them.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use tokio::sync::watch;

/// One encoded frame: its number, and its JSON object without `skipped`
/// (which each stream adds for itself).
#[derive(Debug)]
pub struct FrameEvent {
    pub index: u64,
    pub body: String,
}

type Slot = watch::Sender<Option<Arc<FrameEvent>>>;

#[derive(Default)]
pub struct Frames {
    slots: Mutex<HashMap<String, Slot>>,
}

impl Frames {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Slot>> {
        self.slots.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A job starts running here.
    pub fn open(&self, id: &str) {
        self.lock()
            .entry(id.to_string())
            .or_insert_with(|| watch::channel(None).0);
    }

    /// Does a stream take this job's frames now?
    pub fn listening(&self, id: &str) -> bool {
        self.lock().get(id).is_some_and(|s| s.receiver_count() > 0)
    }

    /// Replace the job's latest frame.
    pub fn publish(&self, id: &str, f: FrameEvent) {
        if let Some(s) = self.lock().get(id) {
            s.send_replace(Some(Arc::new(f)));
        }
    }

    /// The job's frames while it runs here; None otherwise.
    pub fn subscribe(&self, id: &str) -> Option<watch::Receiver<Option<Arc<FrameEvent>>>> {
        self.lock().get(id).map(|s| s.subscribe())
    }

    /// The job ended: its streams' frames end (the receivers see the sender
    /// gone).
    pub fn close(&self, id: &str) {
        self.lock().remove(id);
    }

    pub fn close_all(&self) {
        self.lock().clear();
    }
}

/// A frame's JSON object, without `skipped`: `scene`, `index`, `step`,
/// `time`, `dim`, `nodes` (the network's), `count` (the nodes shown),
/// `subset` (`all` or `subsample`), `stride`, `ids` (base64 of u32 LE node
/// ids, only for a subset) and `displacement` (base64 of f32 LE, `dim` per
/// node shown).
pub fn encode(scene: usize, f: &crate::control::Frame) -> String {
    use base64::Engine;
    let b64 = base64::engine::general_purpose::STANDARD;
    let floats: Vec<u8> = f
        .displacement
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let count = f.displacement.len() / f.dim.max(1);
    let ids = f.ids.map(|ids| {
        let bytes: Vec<u8> = ids.iter().flat_map(|x| x.to_le_bytes()).collect();
        format!(",\"ids\":\"{}\"", b64.encode(bytes))
    });
    format!(
        "{{\"scene\":{scene},\"index\":{},\"step\":{},\"time\":{},\"dim\":{},\"nodes\":{},\"count\":{count},\"subset\":\"{}\",\"stride\":{}{},\"displacement\":\"{}\"}}",
        f.index,
        f.step,
        serde_json::Value::from(f.time),
        f.dim,
        f.nodes,
        f.subset,
        f.stride,
        ids.unwrap_or_default(),
        b64.encode(floats),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slot_keeps_the_latest_frame_and_closes_with_the_job() {
        let f = Frames::default();
        f.open("a");
        assert!(!f.listening("a"));
        let mut rx = f.subscribe("a").unwrap();
        assert!(f.listening("a"));
        for index in 0..5 {
            f.publish(
                "a",
                FrameEvent {
                    index,
                    body: "{}".into(),
                },
            );
        }
        assert_eq!(rx.borrow_and_update().as_ref().unwrap().index, 4);
        f.close("a");
        assert!(f.subscribe("a").is_none());
        assert!(rx.has_changed().is_err());
    }

    #[test]
    fn a_frame_decodes_to_its_values() {
        use base64::Engine;
        let d = [1.5f32, -2.0, 0.25, 3.0, 4.0, 5.0];
        let ids = [0u32, 7];
        let f = crate::control::Frame {
            index: 3,
            step: 30,
            time: 0.125,
            dim: 3,
            nodes: 10,
            ids: Some(&ids),
            displacement: &d,
            subset: "subsample",
            stride: 7,
        };
        let body = encode(1, &f);
        // the admission's bound of a frame, here for 2 of 10 nodes shown
        let raw = 2.0 * (3.0 * 4.0 + 4.0);
        assert!((body.len() as f64) <= raw * 4.0 / 3.0 + 300.0);
        let v: serde_json::Value = serde_json::from_str(&body).unwrap();
        assert_eq!(v["count"], 2);
        assert_eq!(v["time"], 0.125);
        let b64 = base64::engine::general_purpose::STANDARD;
        let bytes = b64.decode(v["displacement"].as_str().unwrap()).unwrap();
        let back: Vec<f32> = bytes
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, d);
        let bytes = b64.decode(v["ids"].as_str().unwrap()).unwrap();
        assert_eq!(bytes[4..8], 7u32.to_le_bytes());
    }
}
