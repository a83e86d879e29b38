//! Drying benchmark: time per broken spring against the size of the cylinder,
//! cubic and random, one process per row (so each peak memory is its own).
//! `cargo bench --bench drying [-- --max-radius R] [-- --case kind:radius]`.
//! The cylinder keeps its proportions (height = radius / 2, shrinkage depth
//! 1.5 a0, thresholds 0.01 +- 20%, 10 steps); rows stop growing for a network
//! kind once one takes longer than five minutes. The first rows are the
//! baseline that rebuilds the factorisation after every break.

mod common;

use std::time::Instant;

use msm::job;
use msm::job::limits::Limits;
use msm::scenes::SceneResult;
use msm::Control;
use serde_json::json;

fn one(kind: &str, radius: f64, refactor: &str) {
    let network = match kind {
        "cubic" => json!({"kind": "cubic", "spacing": 1.0}),
        _ => json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
                    "density": 1.29, "seed": 7}),
    };
    let spec = json!({
        "network": network,
        "shape": {"kind": "cylinder", "radius": radius, "height": radius / 2.0},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "drying", "shrinkage": 0.05, "depth": 1.5, "steps": 10,
                    "threshold": 0.01, "threshold_spread": 0.2, "seed": 1,
                    "refactor": refactor}]
    });
    let plan = job::admit(&spec.to_string(), &Limits::default()).unwrap();
    let t = Instant::now();
    let r = job::run(&plan, &Control::silent(), &mut |_, _| {}, None).unwrap();
    let total = t.elapsed().as_secs_f64();
    let SceneResult::Drying(d) = &r.scenes[0] else {
        unreachable!()
    };
    let s = &d.solver;
    println!(
        "| {kind} | {radius} | {refactor} | {} | {} | {} | {} | {:.1} | {:.2} | {:.1} | {:.1} | {} | {:.1} | {:.2} | {:.0} |",
        r.network.nodes,
        s.unknowns,
        s.method,
        d.broken_springs,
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
        );
        return;
    }
    let max_radius: f64 = args
        .iter()
        .position(|a| a == "--max-radius")
        .map(|i| args[i + 1].parse().unwrap())
        .unwrap_or(32.0);
    println!("| network | radius | refactor | nodes | unknowns | preconditioner | broken | total s | ms per break | setup s | solve s | refreshes | iterations per solve | anisotropy | peak RSS MiB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut cases: Vec<String> = Vec::new();
    // the baseline: a fresh factorisation for every break, on the small sizes
    for radius in [6.0, 8.0, 12.0] {
        cases.push(format!("cubic:{radius}:rebuild"));
    }
    for kind in ["cubic", "random"] {
        for radius in [6.0, 8.0, 12.0, 16.0, 24.0, 32.0] {
            if radius <= max_radius {
                cases.push(format!("{kind}:{radius}:update"));
            }
        }
    }
    let mut slow: Vec<String> = Vec::new();
    for c in cases {
        let kind = c.split(':').next().unwrap().to_string();
        if slow.contains(&kind) {
            continue;
        }
        let t = Instant::now();
        common::run_case(&c);
        if t.elapsed().as_secs() > 300 && c.ends_with("update") {
            slow.push(kind);
        }
    }
}
