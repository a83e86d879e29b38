//! Drying benchmark: time per broken spring against the size of the cylinder,
//! cubic and random, on the exact path (every break re-solves the whole
//! network) and the fast one (a break relaxes its neighbourhood), one process
//! per row (so each peak memory is its own).
//! `cargo bench --bench drying [-- --max-radius R] [-- --case kind:radius[:refactor[:path]]]`,
//! `-- --targets` the two cylinders only (fast path).
//! The cylinder keeps its proportions (height = radius / 2, shrinkage depth
//! 1.5 a0, thresholds 0.01 +- 20%, 10 steps); rows stop growing for a network
//! kind and path once one takes fifteen minutes, where that row is stopped and
//! says how far it got. The first rows
//! are the baseline that rebuilds the factorisation after every break.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use msm::job;
use msm::job::limits::Limits;
use msm::scenes::SceneResult;
use msm::{Control, Progress};

/// Seconds after which a row is stopped (and its series grows no further):
/// 900, or `DRYING_CAP_SECONDS`.
fn cap() -> u64 {
    std::env::var("DRYING_CAP_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(900)
}
use serde_json::json;

fn one(kind: &str, radius: f64, refactor: &str, path: &str) {
    let (network, shape, shrinkage, depth) = match kind {
        "cubic" => (
            json!({"kind": "cubic", "spacing": 1.0}),
            json!({"kind": "cylinder", "radius": radius, "height": radius / 2.0}),
            0.05,
            json!(1.5),
        ),
        "random" => (
            json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
                   "density": 1.29, "seed": 7}),
            json!({"kind": "cylinder", "radius": radius, "height": radius / 2.0}),
            0.05,
            json!(1.5),
        ),
        // the targets: a = 0.5 (about 14 000 nodes), and set A scaled
        // to minL 0.37 (about 10^5 nodes); the shrinkage depth a quarter of
        // the height
        "cubic-a0.5" => (
            json!({"kind": "cubic", "spacing": 0.5}),
            json!({"kind": "cylinder", "radius": 12, "height": 4}),
            0.15,
            json!(null),
        ),
        _ => (
            json!({"kind": "random", "min_distance": 0.37, "max_distance": 0.7,
                   "density": 13, "seed": 7}),
            json!({"kind": "cylinder", "radius": 20, "height": 6}),
            0.15,
            json!(null),
        ),
    };
    let mut scene = json!({"kind": "drying", "shrinkage": shrinkage, "steps": 10,
                           "threshold": 0.01, "threshold_spread": 0.2, "seed": 1,
                           "refactor": refactor, "path": path});
    if !depth.is_null() {
        scene["depth"] = depth;
    }
    let spec = json!({
        "network": network,
        "shape": shape,
        "material": {"spring_constant": 1.0},
        "scenes": [scene]
    });
    let plan = job::admit(&spec.to_string(), &Limits::default()).unwrap();
    // a row is stopped after CAP seconds; it then reports how far it got
    let cancel = AtomicBool::new(false);
    let seen = Mutex::new((String::new(), 0.0, 0.0, 0.0));
    let note = |p: &Progress| {
        let mut s = seen.lock().unwrap();
        s.0 = p.stage.to_string();
        s.1 = p.fraction;
        for (k, v) in p.detail {
            match *k {
                "broken" => s.2 = *v,
                "step" => s.3 = *v,
                _ => {}
            }
        }
    };
    let ctl = Control::new(&note, &cancel);
    let t = Instant::now();
    let r = std::thread::scope(|sc| {
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let flag = &cancel;
        sc.spawn(move || {
            // a dropped sender (the row finished) ends the wait early
            if let Err(RecvTimeoutError::Timeout) = rx.recv_timeout(Duration::from_secs(cap())) {
                flag.store(true, Ordering::Relaxed);
            }
        });
        let r = msm::pipeline::run(&plan, &ctl, &mut |_, _| {}, None);
        drop(tx);
        r
    });
    let total = t.elapsed().as_secs_f64();
    let r = match r {
        Ok(r) => r,
        Err(msm::Error::Canceled) => {
            let s = seen.lock().unwrap();
            println!(
                "| {kind} | {radius} | {path} | {refactor} | stopped at {} s in {} (step {}) at {:.0}%, {} broken | | | | | | | > {total:.0} | | | | | | | {:.0} |",
                cap(),
                s.0,
                s.3,
                100.0 * s.1,
                s.2,
                common::peak_rss_mib()
            );
            return;
        }
        Err(e) => panic!("{e}"),
    };
    let SceneResult::Drying(d) = &r.scenes[0] else {
        unreachable!()
    };
    let s = &d.solver;
    println!(
        "| {kind} | {radius} | {path} | {refactor} | {} | {} | {} | {} | {:.4} | {} | {:.4} | {:.1} | {:.2} | {:.1} | {:.1} | {} | {:.1} | {:.2} | {:.0} |",
        r.network.nodes,
        s.unknowns,
        s.method,
        d.broken_springs,
        d.onset.measured_time.unwrap_or(f64::NAN),
        d.top.fragments,
        d.top.crack_length_per_area,
        total,
        1e3 * d.seconds_per_break.unwrap_or(f64::NAN),
        s.setup_seconds,
        s.solve_seconds,
        s.refreshes,
        s.iterations as f64 / s.solves.max(1) as f64,
        d.top.anisotropy_index,
        common::peak_rss_mib()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let parts: Vec<&str> = args[i + 1].split(':').collect();
        one(
            parts[0],
            parts[1].parse().unwrap(),
            parts.get(2).copied().unwrap_or("update"),
            parts.get(3).copied().unwrap_or("exact"),
        );
        return;
    }
    let max_radius: f64 = args
        .iter()
        .position(|a| a == "--max-radius")
        .map(|i| args[i + 1].parse().unwrap())
        .unwrap_or(32.0);
    println!("| network | radius | path | refactor | nodes | unknowns | preconditioner | broken | onset | fragments | crack length per area | total s | ms per break | setup s | solve s | refreshes | iterations per solve | anisotropy | peak RSS MiB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut cases: Vec<String> = Vec::new();
    if args.iter().any(|a| a == "--targets") {
        cases.push("cubic-a0.5:12:update:fast".into());
        cases.push("random-minL0.37:20:update:fast".into());
    } else {
        // the baseline: a fresh factorisation for every break, on the small sizes
        for radius in [6.0, 8.0, 12.0] {
            cases.push(format!("cubic:{radius}:rebuild:exact"));
        }
        for path in ["exact", "fast"] {
            for kind in ["cubic", "random"] {
                for radius in [6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0] {
                    if radius <= max_radius {
                        cases.push(format!("{kind}:{radius}:update:{path}"));
                    }
                }
            }
        }
    }
    let mut slow: Vec<String> = Vec::new();
    for c in cases {
        let mut parts = c.split(':');
        let kind = parts.next().unwrap();
        let path = parts.nth(2).unwrap_or("exact");
        let series = format!("{kind}:{path}");
        if slow.contains(&series) {
            continue;
        }
        let t = Instant::now();
        common::run_case(&c);
        if t.elapsed().as_secs() >= cap() && !c.contains("rebuild") {
            slow.push(series);
        }
    }
}
