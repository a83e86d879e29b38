//! The `dynamic` scene's speed, energy and accuracy (docs/benchmarks.md,
//! docs/dynamics.md). `cargo bench --bench dynamics` prints three tables:
//!
//! 1. speed: explicit steps per second on node-centred s18 cubes of about
//!    10^4, 10^5 and 10^6 nodes (a = 1, clamped at x-min, struck on the
//!    x-max face), msm's linear and exact (`nonlinear`) springs, against
//!    LAMMPS (the artifacts venv's wheel, `fix nve`, `pair_style zero`, no
//!    neighbour rebuilds, 2 OpenMP threads: `-sf omp -pk omp 2`) running the
//!    deck msm writes for the same network, dt and steps;
//! 2. energy: undamped velocity Verlet at half the limit over 10^5 steps on
//!    a 10^4-node plucked bar: the modified energy's drift and T + V's
//!    largest departure from its start;
//! 3. accuracy: the first bending, axial and torsion frequencies of a
//!    10 x 1 x 1 bar (`modes`) and its bar wave speed (`dynamic`, a long
//!    pulse), by network and resolution, against theory.
//!
//! 4. where a step's time goes: the linear operator's product, the exact
//!    springs' force and one pass over the step's vectors (`--case
//!    kernel=NODES`, not in the default run).
//!
//! `-- --quick`: the 10^4 and 10^5 speed rows and the accuracy table's
//! lattices; `-- --no-lammps`: msm alone. One process per row.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use msm::control::Control;
use msm::job::{self, Limits};
use serde_json::{json, Value};

fn limits() -> Limits {
    Limits {
        max_memory_bytes: 20 << 30,
        max_artifact_bytes: 64 << 30,
        ..Limits::default()
    }
}

fn run(job: &Value, out: Option<&Path>) -> Value {
    let plan = job::admit(&job.to_string(), &limits()).unwrap();
    let r = msm::pipeline::run(&plan, &Control::silent(), &mut |_, _| {}, out).unwrap();
    serde_json::to_value(&r).unwrap()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The artifacts venv's python (numpy, LAMMPS), made as the tests make it.
fn python() -> Option<PathBuf> {
    let venv = root().join("target/artifacts-venv");
    let ok = Command::new(root().join("tests/common/venv"))
        .arg(&venv)
        .arg(root().join("tests/artifacts/requirements.txt"))
        .arg(root().join("tests/artifacts/constraints.txt"))
        .status()
        .ok()?
        .success();
    ok.then(|| venv.join("bin/python"))
}

/// A cube of about `nodes` nodes at a = 1, struck on its x-max face.
fn cube(nodes: usize, steps: usize, nonlinear: bool, lammps: bool) -> Value {
    let side = (nodes as f64).cbrt().round() - 1.0;
    json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 1.0},
        "shape": {"kind": "box", "size": [side, side, side]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": [{"kind": "dynamic", "steps": steps, "nonlinear": nonlinear,
            "velocity": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 1.0}}, "velocity": [-0.01, 0, 0]}],
            "artifacts": if lammps { json!(["lammps", "npz"]) } else { json!(["summary"]) }}],
    })
}

fn speed(arg: &str) {
    let mut it = arg.split(':');
    let nodes: usize = it.next().unwrap().parse().unwrap();
    let steps: usize = it.next().unwrap().parse().unwrap();
    let with_lammps = it.next() == Some("lammps");
    let linear = run(&cube(nodes, steps, false, false), None);
    let s = &linear["scenes"][0];
    let lin = s["report"]["steps_per_second"].as_f64().unwrap();
    let springs = linear["network"]["springs"].as_u64().unwrap();
    let dir = std::env::temp_dir().join(format!("msm-bench-dynamics-{nodes}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let exact = run(&cube(nodes, steps, true, with_lammps), Some(&dir));
    let ex = exact["scenes"][0]["report"]["steps_per_second"]
        .as_f64()
        .unwrap();
    let (lmp, err) = if with_lammps {
        lammps(&dir, steps)
    } else {
        (f64::NAN, f64::NAN)
    };
    println!(
        "| {} | {springs} | {steps} | {lin:.1} | {ex:.1} | {} | {} | {} | {:.0} |",
        linear["network"]["nodes"],
        if lmp.is_nan() {
            "-".into()
        } else {
            format!("{lmp:.1}")
        },
        if lmp.is_nan() {
            "-".into()
        } else {
            format!("{:.2}", ex / lmp)
        },
        if err.is_nan() {
            "-".into()
        } else {
            format!("{err:.1e}")
        },
        common::peak_rss_mib(),
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// LAMMPS on the deck in `dir` with 2 OpenMP threads: its loop's steps per
/// second (from its log's "Loop time"), and its end state's error against
/// msm's relative to the largest displacement.
fn lammps(dir: &Path, steps: usize) -> (f64, f64) {
    let Some(py) = python() else {
        return (f64::NAN, f64::NAN);
    };
    let script = r#"
import ctypes, os, sys, re, json
lib = os.path.join(sys.prefix, "lib", "libmpi.so.12")
if os.path.exists(lib): ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
import lammps
os.chdir(sys.argv[1])
lmp = lammps.lammps(cmdargs=["-log", "bench.log", "-screen", "none", "-nocite", "-sf", "omp", "-pk", "omp", "2"])
lmp.file("scene-0.in")
lmp.close()
loop = re.search(r"Loop time of ([0-9.eE+-]+) on", open("bench.log").read())
print(json.dumps({"loop": float(loop.group(1))}))
"#;
    let out = Command::new(&py)
        .args(["-c", script])
        .arg(dir)
        .env("OMP_NUM_THREADS", "2")
        .output()
        .unwrap();
    if !out.status.success() {
        eprintln!("lammps: {}", String::from_utf8_lossy(&out.stderr));
        return (f64::NAN, f64::NAN);
    }
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let loop_s = v["loop"].as_f64().unwrap();
    let cmp = Command::new(&py)
        .arg(root().join("tests/artifacts/lammps_dynamic.py"))
        .arg(dir)
        .arg("0")
        .arg("--compare-only")
        .output()
        .unwrap();
    let err = serde_json::from_slice::<Value>(&cmp.stdout)
        .ok()
        .and_then(|v| v["relative_error"].as_f64())
        .unwrap_or(f64::NAN);
    (steps as f64 / loop_s, err)
}

fn energy() {
    // a 10 x 1 x 1 bar, 10 nodes across: 12 221 nodes
    let r = run(
        &json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.1},
            "shape": {"kind": "box", "size": [10, 1, 1]},
            "material": {"youngs_modulus": 250, "density": 1},
            "scenes": [{"kind": "dynamic", "steps": 100000, "dt_fraction": 0.5,
                "release": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.1}}, "force": [0, -0.5, 0]}]}],
        }),
        None,
    );
    let s = &r["scenes"][0];
    let e = &s["energy"];
    let start = e["kinetic"][0].as_f64().unwrap() + e["elastic"][0].as_f64().unwrap();
    let most = e["kinetic"]
        .as_array()
        .unwrap()
        .iter()
        .zip(e["elastic"].as_array().unwrap())
        .map(|(k, v)| (k.as_f64().unwrap() + v.as_f64().unwrap() - start).abs() / start)
        .fold(0.0, f64::max);
    println!(
        "| {} | {} | {:.3} | {:.2e} | {most:.2e} | {:.2e} | {:.1} |",
        r["network"]["nodes"],
        s["steps"],
        s["dt_fraction"].as_f64().unwrap(),
        e["conserved_drift"].as_f64().unwrap(),
        e["max_balance_error"].as_f64().unwrap(),
        s["report"]["seconds"].as_f64().unwrap(),
    );
}

fn accuracy(arg: &str) {
    let (kind, across) = arg.split_once(':').unwrap();
    let across: f64 = across.parse().unwrap();
    let a = 1.0 / across;
    let network = match kind {
        "node" => json!({"kind": "cubic", "connectivity": "s18", "spacing": a}),
        "corner" => {
            json!({"kind": "cubic", "connectivity": "s18", "spacing": a, "placement": "corner"})
        }
        "random-eq20" | "random-homogenized" => json!({"kind": "random",
            "min_distance": 0.8 * a, "max_distance": 1.5 * a, "density": 1.29 / (a * a * a), "seed": 1}),
        _ => panic!("{kind}"),
    };
    let job = json!({
        "network": network,
        "shape": {"kind": "box", "size": [10, 1, 1]},
        "material": {"youngs_modulus": 250, "poisson_ratio": 0.25, "density": 1,
            "calibration": if kind == "random-homogenized" { "homogenized" } else { "eq20" }},
        "scenes": [
            {"kind": "modes", "count": 10},
            {"kind": "dynamic", "duration": 0.6, "supports": [],
             "loads": [{"load": {"region": {"plane": {"axis": "x", "side": "min", "depth": a}}, "force": [1, 0, 0]}, "duration": 0.5}],
             "probes": [[2, 0.5, 0.5], [4, 0.5, 0.5], [6, 0.5, 0.5], [8, 0.5, 0.5]]}
        ],
    });
    let r = run(&job, None);
    let m = &r["scenes"][0];
    let err = |t: &str| {
        m["modes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["type"] == t && x["order"] == 1)
            .and_then(|x| x["error"].as_f64())
            .map_or("-".to_string(), |e| format!("{:+.2}%", 100.0 * e))
    };
    let w = &r["scenes"][1]["wave"];
    let bar = w["error_vs_bar"]
        .as_f64()
        .map_or("-".into(), |e| format!("{:+.2}%", 100.0 * e));
    println!(
        "| {kind} | {across} | {} | {} | {} | {} | {bar} |",
        r["network"]["nodes"],
        err("bending_y"),
        err("axial"),
        err("torsion"),
    );
}

/// Where an explicit step's time goes, on a cube of about `nodes` nodes
/// clamped at x-min: the linear operator's product, the exact springs'
/// force, and one fused pass over the step's vectors, each the median of 5
/// timings of `reps` calls, in ns per spring end (per dof for the pass).
fn kernel(arg: &str) {
    use msm::solve::assemble::DofMap;
    use msm::solve::bc::BoundaryConditions;
    use msm::solve::matrix_free::exact::ExactSprings;
    use msm::solve::matrix_free::SpringOperator;
    use msm::solve::operator::Operator;
    let nodes: usize = arg.parse().unwrap();
    let side = (nodes as f64).cbrt().round() - 1.0;
    let net = msm::network::cubic::build(
        &msm::geometry::Shape::Box {
            size: [side, side, side],
        },
        &msm::network::cubic::CubicParams {
            spacing: 1.0,
            s14: false,
            corner: false,
            density: 1.0,
        },
        &Control::silent(),
    )
    .unwrap();
    let mut bc = BoundaryConditions::new(&net);
    for v in 0..net.nodes() {
        if net.pos[v][0] < 0.5 {
            bc.fix(v as u32);
        }
    }
    let dofs = DofMap::new(&bc);
    let op = SpringOperator::new(&net, &dofs).unwrap();
    let exact = ExactSprings::new(&net, &op);
    let n = dofs.len();
    let ends = 2 * net.springs.len();
    let scale: f64 = std::env::var("KSCALE")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1e-3);
    let u: Vec<f64> = (0..n)
        .map(|i| scale * ((i * 37 % 11) as f64 - 5.0))
        .collect();
    let mut out = vec![0.0; n];
    let (mut v, mut a) = (vec![0.0; n], vec![1e-3; n]);
    let reps = (2e8 / ends as f64).ceil() as usize;
    let time = |f: &mut dyn FnMut()| -> f64 {
        let mut t: Vec<f64> = (0..5)
            .map(|_| {
                let s = std::time::Instant::now();
                for _ in 0..reps {
                    f();
                }
                s.elapsed().as_secs_f64() / reps as f64
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[2]
    };
    let linear = time(&mut || op.apply(&u, &mut out));
    let nonlinear = time(&mut || {
        std::hint::black_box(exact.force(&op, &u, &mut out));
    });
    let pass = time(&mut || {
        use rayon::prelude::*;
        v.par_chunks_mut(1 << 14)
            .zip(a.par_chunks_mut(1 << 14))
            .zip(out.par_chunks(1 << 14))
            .for_each(|((v, a), f)| {
                for i in 0..v.len() {
                    v[i] += 0.5 * a[i];
                    a[i] = f[i] - 1e-3 * v[i];
                }
            })
    });
    println!(
        "| {} | {ends} | {:.0} | {:.2} | {:.0} | {:.2} | {:.0} | {:.2} |",
        net.nodes(),
        linear * 1e6,
        linear * 1e9 / ends as f64,
        nonlinear * 1e6,
        nonlinear * 1e9 / ends as f64,
        pass * 1e6,
        pass * 1e9 / n as f64,
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let (what, rest) = args[i + 1].split_once('=').unwrap();
        match what {
            "speed" => speed(rest),
            "energy" => energy(),
            "accuracy" => accuracy(rest),
            "kernel" => kernel(rest),
            _ => panic!("{what}"),
        }
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    let lammps = if args.iter().any(|a| a == "--no-lammps") {
        ""
    } else {
        ":lammps"
    };
    println!(
        "Speed: explicit steps per second (2 threads; LAMMPS 2 OpenMP threads on the same deck)\n"
    );
    println!("| nodes | springs | steps | msm linear steps/s | msm exact steps/s | LAMMPS steps/s | msm exact / LAMMPS | end state vs LAMMPS | peak MiB |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let rows: &[(usize, usize)] = if quick {
        &[(10_000, 2000), (100_000, 300)]
    } else {
        &[(10_000, 2000), (100_000, 300), (1_000_000, 100)]
    };
    for (nodes, steps) in rows {
        common::run_case(&format!("speed={nodes}:{steps}{lammps}"));
    }
    if !quick {
        println!("\nEnergy: undamped velocity Verlet, a plucked 10 x 1 x 1 bar\n");
        println!("| nodes | steps | dt / limit | modified energy drift | max abs(T+V - start) / start | max balance error | seconds |");
        println!("|---|---|---|---|---|---|---|");
        common::run_case("energy=");
    }
    println!("\nAccuracy: a 10 x 1 x 1 bar, E = 250, nu = 0.25, rho = 1; errors against theory\n");
    println!("| network | nodes across | nodes | first bending | first axial | first torsion | bar wave speed |");
    println!("|---|---|---|---|---|---|---|");
    let mut cases = vec!["node:4", "node:8", "corner:4", "corner:8"];
    if !quick {
        cases.extend([
            "node:12",
            "random-eq20:4",
            "random-homogenized:4",
            "random-eq20:6",
            "random-homogenized:6",
        ]);
    }
    for c in cases {
        common::run_case(&format!("accuracy={c}"));
    }
}
