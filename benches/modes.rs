//! The `modes` scene's speed and accuracy (docs/benchmarks.md): the first 10
//! modes of a node-centred s18 bar 10 x 1 x 1 (E = 250, rho = 1, clamped at
//! x-min) at about 10^3, 10^4 and 10^5 nodes: the scene's wall time, the
//! solver and its iterations, the largest residual, the first bending,
//! torsion and axial frequencies against theory, and the peak memory.
//!
//! `cargo bench --bench modes` (`-- --quick`: the two smaller rows). One
//! process per row, so each row's peak memory is its own.

mod common;

use std::sync::atomic::AtomicBool;

use msm::control::Control;
use msm::job::{self, Limits};
use serde_json::{json, Value};

/// Nodes across the section: 5 (1250 nodes), 10 (10^4), 22 (1.06 x 10^5).
const ACROSS: [usize; 3] = [5, 10, 22];

fn case(arg: &str) {
    let across: usize = arg.parse().unwrap();
    let a = 1.0 / across as f64;
    let job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": a},
        "shape": {"kind": "box", "size": [10, 1, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": [{"kind": "modes", "count": 10}],
    });
    let limits = Limits {
        max_memory_bytes: 20 << 30,
        ..Limits::default()
    };
    let plan = job::admit(&job.to_string(), &limits).unwrap();
    let cancel = AtomicBool::new(false);
    let ctl = Control::new(&|_| {}, &cancel);
    let r: Value =
        serde_json::to_value(msm::pipeline::run(&plan, &ctl, &mut |_, _| {}, None).unwrap())
            .unwrap();
    let s = &r["scenes"][0];
    let err = |kind: &str| {
        s["modes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["type"] == kind && m["order"] == 1)
            .and_then(|m| m["error"].as_f64())
            .map_or("-".to_string(), |e| format!("{:+.2}%", 100.0 * e))
    };
    let solver = &s["solver"];
    println!(
        "| {across} | {} | {} | {} | {:.2} | {:.2} | {} | {:.1e} | {} | {} | {} | {:.0} |",
        r["network"]["nodes"],
        solver["unknowns"],
        solver["method"].as_str().unwrap(),
        r["timings"]["scenes"][0].as_f64().unwrap(),
        solver["seconds"].as_f64().unwrap(),
        solver["iterations"],
        s["max_residual"].as_f64().unwrap(),
        err("bending_y"),
        err("torsion"),
        err("axial"),
        common::peak_rss_mib(),
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--trace") {
        // the per-iteration trace of LOBPCG (time per step, residuals)
        tracing_subscriber::fmt()
            .with_env_filter(tracing_subscriber::EnvFilter::new("msm::eigen=debug"))
            .with_writer(std::io::stderr)
            .init();
    }
    if let Some(i) = args.iter().position(|a| a == "--case") {
        case(&args[i + 1]);
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    println!("| nodes across | nodes | unknowns | solver | scene s | eigen s | iterations | max residual | first bending | first torsion | first axial | peak MiB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for across in ACROSS.iter().take(if quick { 2 } else { 3 }) {
        common::run_case(&across.to_string());
    }
}
