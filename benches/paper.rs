//! Whole jobs at the paper's resolution, and the memory estimate against the
//! measured peak. Each row runs `msm run` under `/usr/bin/time -v` (wall time
//! and peak RSS of the process) and admits the same job in-process for the
//! estimate the limits check (`msm::job::admit`).
//! `cargo bench --bench paper` runs both tables; `-- --memory` only the
//! estimate table (`-- --only TEXT` the rows whose label contains TEXT), `-- --block` only the paper's block at a = 0.25,
//! `-- --finest` only the block at the paper's finest spacing, a = 0.125
//! (8.2 x 10^6 nodes: about 3 minutes and 10.2 GiB).

use serde_json::{json, Value};

fn job(name: &str, spacing: f64, size: [f64; 3], method: &str, scene: Value) -> Value {
    json!({
        "name": name,
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": spacing, "placement": "corner"},
        "shape": {"kind": "box", "size": size},
        "material": {"youngs_modulus": 250},
        "solver": {"method": method, "tolerance": 1e-8},
        "scenes": [scene]
    })
}

fn random_job(name: &str, nodes: usize, method: &str) -> Value {
    // set A statistics in a 2:1:1 block
    let side = (nodes as f64 / 1.29 / 2.0).cbrt();
    json!({
        "name": name,
        "network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "nodes": nodes, "seed": 1, "prune_floppy": true},
        "shape": {"kind": "box", "size": [2.0 * side, side, side]},
        "material": {"youngs_modulus": 250, "poisson_ratio": 0.25},
        "solver": {"method": method, "tolerance": 1e-8},
        "scenes": [uniaxial()]
    })
}

fn uniaxial() -> Value {
    json!({"kind": "uniaxial", "axis": "x", "strain": -0.001, "ends": "free"})
}

struct Measured {
    wall: f64,
    peak_mib: f64,
    result: Value,
}

/// The directory the jobs are written to (a given network's file beside them).
fn dir() -> std::path::PathBuf {
    std::env::temp_dir().join("msm-bench-paper")
}

fn run(job: &Value, extra: &[&str]) -> Result<Measured, String> {
    let dir = dir();
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let path = dir.join("job.json");
    std::fs::write(&path, job.to_string()).map_err(|e| e.to_string())?;
    let out = std::process::Command::new("/usr/bin/time")
        .args(["-v", env!("CARGO_BIN_EXE_msm"), "run", "-q", "--compact"])
        .args([
            "--max-memory-gib",
            "22",
            "--max-nodes",
            "20000000",
            "--max-springs",
            "200000000",
        ])
        .args(extra)
        .arg(&path)
        .output()
        .map_err(|e| format!("cannot start /usr/bin/time: {e}"))?;
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(err
            .lines()
            .find(|l| !l.starts_with('\t'))
            .unwrap_or("failed")
            .to_string());
    }
    let field = |name: &str| {
        err.lines()
            .find_map(|l| l.trim().strip_prefix(name).map(|v| v.trim().to_string()))
    };
    let wall = field("Elapsed (wall clock) time (h:mm:ss or m:ss):")
        .map(|t| {
            t.split(':').fold(0.0, |acc, part| {
                acc * 60.0 + part.parse::<f64>().unwrap_or(0.0)
            })
        })
        .unwrap_or(f64::NAN);
    let peak_mib = field("Maximum resident set size (kbytes):")
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0);
    let result = serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())?;
    Ok(Measured {
        wall,
        peak_mib,
        result,
    })
}

/// The estimate admission checks, under the default limits except memory.
fn estimate_mib(job: &Value) -> Result<(f64, bool), String> {
    let mut limits = msm::job::Limits::default();
    let default_memory = limits.max_memory_bytes;
    limits.max_memory_bytes = u64::MAX;
    limits.max_nodes = 20_000_000;
    limits.max_springs = 200_000_000;
    let dir = dir();
    let sources = msm::job::sources::Sources::local(&dir);
    let plan =
        msm::job::admit_in(&job.to_string(), &limits, None, &sources).map_err(|e| e.to_string())?;
    let bytes = plan.estimate.memory_bytes;
    Ok((bytes / (1u64 << 20) as f64, bytes <= default_memory as f64))
}

/// Whether `label`'s row runs: all of them, or those containing the text
/// after `--only`.
fn wanted(label: &str) -> bool {
    let args: Vec<String> = std::env::args().collect();
    match args.iter().position(|a| a == "--only") {
        Some(i) => args
            .get(i + 1)
            .is_some_and(|only| label.contains(only.as_str())),
        None => true,
    }
}

fn row(label: &str, job: &Value) {
    if !wanted(label) {
        return;
    }
    let est = estimate_mib(job);
    match run(job, &[]) {
        Ok(m) => {
            let s = &m.result["scenes"][0];
            let solver = &s["solver"];
            // a dynamic scene names its integrator
            let method = solver["method"]
                .as_str()
                .or(s["integrator"].as_str())
                .unwrap_or("-");
            let (est_mib, admitted) = est.unwrap_or((f64::NAN, false));
            // a scene without a linear solve (dynamic, modes) has "-" there
            let stage = |k: &str| solver[k].as_f64().map_or("-".into(), |x| format!("{x:.1}"));
            let residual = solver["relative_residual"]
                .as_f64()
                .map_or("-".into(), |x| format!("{x:.1e}"));
            let count = |v: &Value| {
                if v.is_null() {
                    "-".into()
                } else {
                    v.to_string()
                }
            };
            let nodes = m.result["network"]["nodes"].as_f64().unwrap_or(f64::NAN);
            let per_node = |mib: f64| mib * 1048576.0 / nodes;
            println!(
                "| {label} | {nodes} | {} | {} | {:.1} | {} | {} | {} | {} | {} | {:.0} | {:.0} | {:.0} | {:.0} | {:+.0}% | {} |",
                count(&solver["unknowns"]),
                method,
                m.wall,
                stage("assemble_seconds"),
                stage("setup_seconds"),
                stage("solve_seconds"),
                count(&solver["iterations"]),
                residual,
                m.peak_mib,
                est_mib,
                per_node(m.peak_mib),
                per_node(est_mib),
                100.0 * (est_mib / m.peak_mib - 1.0),
                if admitted { "yes" } else { "no" },
            );
        }
        Err(e) => println!("| {label} | failed: {e} |"),
    }
}

/// A given network: the random job's network written as msm's npz into the
/// jobs' directory (`net/`), and the same uniaxial job on it.
fn given_job(nodes: usize, method: &str) -> Result<Value, String> {
    // the uniaxial scene's npz holds its network
    let source = random_job("given source", nodes, "multigrid");
    let out = dir().join("net");
    let _ = std::fs::remove_dir_all(&out);
    run(
        &source,
        &["--out", out.to_str().unwrap_or("net"), "--artifacts", "npz"],
    )?;
    let file = std::fs::read_dir(&out)
        .map_err(|e| e.to_string())?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .find(|name| name.ends_with(".npz"))
        .ok_or("the source job wrote no npz")?;
    let mut job = random_job("given", nodes, method);
    job["network"] = json!({"kind": "given", "file": format!("net/{file}")});
    job["material"] = json!({"youngs_modulus": 250, "calibration": "eq20"});
    Ok(job)
}

/// A lattice bar's scene beside its solve: the dynamic scene's velocity
/// Verlet, or the modes.
fn bar_job(name: &str, spacing: f64, scene: Value) -> Value {
    json!({
        "name": name,
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": spacing},
        "shape": {"kind": "box", "size": [10.0, 1.0, 1.0]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": [scene]
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let only_memory = args.iter().any(|a| a == "--memory");
    let only_block = args.iter().any(|a| a == "--block");
    let finest = args.iter().any(|a| a == "--finest");
    println!("| case | nodes | unknowns | method | wall s | assemble s | setup s | solve s | iterations | rel. residual | peak RSS MiB | estimate MiB | peak B/node | estimate B/node | estimate vs peak | admitted by default |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let block = [70.0, 15.0, 15.0];
    if finest {
        row(
            "paper block a = 0.125, uniaxial",
            &job("block-finest", 0.125, block, "multigrid", uniaxial()),
        );
        return;
    }
    if !only_memory {
        row(
            "paper block a = 0.25, uniaxial",
            &job("block-uniaxial", 0.25, block, "multigrid", uniaxial()),
        );
        row(
            "paper block a = 0.25, cantilever",
            &job(
                "block-cantilever",
                0.25,
                block,
                "multigrid",
                json!({"kind": "cantilever", "force": 0.1, "direction": "-y"}),
            ),
        );
    }
    if only_block {
        return;
    }
    for (label, spacing, size, method) in [
        ("direct 16 x 4 x 4", 0.25, [16.0, 4.0, 4.0], "direct"),
        ("direct 20 x 5 x 5", 0.25, [20.0, 5.0, 5.0], "direct"),
        ("cg 32 x 8 x 8", 0.25, [32.0, 8.0, 8.0], "cg"),
        ("cg 24 x 6 x 6", 0.25, [24.0, 6.0, 6.0], "cg"),
        ("multigrid 32 x 8 x 8", 0.25, [32.0, 8.0, 8.0], "multigrid"),
        (
            "multigrid 48 x 12 x 12",
            0.25,
            [48.0, 12.0, 12.0],
            "multigrid",
        ),
        ("auto 24 x 6 x 6", 0.25, [24.0, 6.0, 6.0], "auto"),
    ] {
        row(label, &job(label, spacing, size, method, uniaxial()));
    }
    for (label, nodes, method) in [
        ("random direct", 20_000usize, "direct"),
        ("random cg", 100_000, "cg"),
        ("random multigrid", 100_000, "multigrid"),
        ("random multigrid", 300_000, "multigrid"),
    ] {
        row(label, &random_job(label, nodes, method));
    }
    // a 2D sheet of springs alone runs matrix-free with greedy aggregates
    for (label, size, method) in [
        ("triangular direct 100 x 50", [100, 50], "direct"),
        ("triangular direct 200 x 100", [200, 100], "direct"),
        ("triangular cg 200 x 100", [200, 100], "cg"),
        ("triangular multigrid 400 x 200", [400, 200], "multigrid"),
    ] {
        let sheet = json!({
            "name": "sheet",
            "network": {"kind": "triangular", "spacing": 0.5, "angular": 0.0},
            "shape": {"kind": "rectangle", "size": size},
            "material": {"spring_constant": 1.0},
            "solver": {"method": method, "tolerance": 1e-8},
            "scenes": [{"kind": "uniaxial", "axis": "x", "strain": -0.001, "ends": "free"}]
        });
        row(label, &sheet);
    }
    for (label, nodes, method) in [
        ("given (npz) direct", 20_000, "direct"),
        ("given (npz) cg", 100_000, "cg"),
        ("given (npz) multigrid", 100_000, "multigrid"),
    ] {
        if !wanted(label) {
            continue;
        }
        match given_job(nodes, method) {
            Ok(job) => row(label, &job),
            Err(e) => println!("| {label} | failed: {e} |"),
        }
    }
    let release = json!([{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.25}}, "force": [0, -0.5, 0]}]);
    for (label, spacing) in [
        ("dynamic verlet bar a = 0.05", 0.05),
        ("dynamic verlet bar a = 0.025", 0.025),
    ] {
        let scene = json!({"kind": "dynamic", "steps": 200, "release": release, "probes": [[10, 0.5, 0.5]]});
        row(label, &bar_job(label, spacing, scene));
    }
    // no static solve: an impulse on the free end
    let impulse = json!([{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.25}}, "velocity": [0, -0.01, 0]}]);
    let scene =
        json!({"kind": "dynamic", "steps": 200, "velocity": impulse, "probes": [[10, 0.5, 0.5]]});
    let label = "dynamic verlet impulse bar a = 0.025";
    row(label, &bar_job(label, 0.025, scene));
    let modes = json!({"kind": "modes", "count": 10});
    row("modes bar a = 0.05", &bar_job("modes", 0.05, modes));
}
