//! Artifact files: what each format costs beyond the solve, in seconds, bytes
//! and peak memory, for a uniaxial block of the corner s18 lattice.
//!
//! `cargo bench --bench artifacts` (add `-- --quick` to skip the 10^6-node
//! rows). One process per row, so each row's peak memory is its own; `none`
//! is the job without an artifact directory (`msm run` without `--out`),
//! `default` the job as written (the summaries only).

mod common;

use std::sync::atomic::AtomicBool;

use msm::control::Control;
use msm::job::spec::Artifacts;
use msm::job::{self, Limits};

fn block(length: u32, side: u32) -> String {
    format!(
        r#"{{"network": {{"kind": "cubic", "connectivity": "s18", "spacing": 1, "placement": "corner"}},
            "shape": {{"kind": "box", "size": [{length}, {side}, {side}]}},
            "material": {{"youngs_modulus": 250}},
            "scenes": [{{"kind": "uniaxial", "axis": "x", "strain": -0.001}}]}}"#
    )
}

fn one(size: &str, formats: &str) {
    let text = match size {
        "1M" => block(200, 70),
        _ => block(140, 30),
    };
    let limits = Limits {
        max_memory_bytes: 20 << 30,
        ..Limits::default()
    };
    let over = match formats {
        "none" | "default" => None,
        f => Some(Artifacts::from_arg(f).unwrap()),
    };
    let plan = job::admit_with(&text, &limits, over.as_ref()).unwrap();
    let dir = std::env::temp_dir().join(format!("msm-bench-artifacts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cancel = AtomicBool::new(false);
    let ctl = Control::new(&|_| {}, &cancel);
    let out = (formats != "none").then_some(dir.as_path());
    let r = msm::pipeline::run(&plan, &ctl, &mut |_, _| {}, out).unwrap();
    let bytes: u64 = r.artifacts.iter().map(|a| a.bytes).sum();
    let names: Vec<&str> = r.artifacts.iter().map(|a| a.name.as_str()).collect();
    println!(
        "| {size} | {formats} | {} | {} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {} | {:.0} |",
        r.network.nodes,
        r.network.springs,
        r.timings.scenes[0],
        r.timings.artifacts.unwrap_or(0.0),
        r.timings.total,
        bytes as f64 / 1e6,
        plan.estimate.artifact_bytes / 1e6,
        if names.is_empty() {
            "-".to_string()
        } else {
            names.join(" ")
        },
        common::peak_rss_mib()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let (size, formats) = args[i + 1].split_once(':').unwrap();
        one(size, formats);
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    println!("| block | artifacts | nodes | springs | solve s | artifacts s | total s | MB written | MB bound | files | peak RSS MiB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let formats = [
        "none",
        "default",
        "vtu",
        "vtp",
        "npz",
        "lammps.gz",
        "lammps",
        "vtk",
    ];
    for f in formats {
        common::run_case(&format!("136k:{f}"));
    }
    if !quick {
        for f in ["none", "vtu"] {
            common::run_case(&format!("1M:{f}"));
        }
    }
}
