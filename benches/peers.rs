//! Peers side by side: msm's multigrid-preconditioned CG against pyamg's
//! smoothed aggregation (rigid-body modes, CG) on msm's own matrices: the
//! cubic s18 (a = 1) and random set A 2:1:1 blocks of the solver bench under its
//! uniaxial load, from 10^5 to 3 x 10^6 unknowns. Each row runs in two processes,
//! one after the other, so that each peak RSS is its own. The first (this
//! executable with `--case`) builds the network, solves it with msm to a
//! relative residual of 1e-8 and writes, as .npy files under target/peers/CASE/,
//! the free-dof stiffness K (the CSR the solver used), the right-hand side
//! b = f - K_fp u_p, the near-null space (the 6 rigid-body modes on the free
//! dofs, as msm's hierarchy starts from), each free row's dof and msm's
//! solution. The second, `benches/peers/pyamg_solve.py`, loads them, solves the
//! same system with pyamg to the same tolerance and reports its times, its
//! recomputed residual, the checksums of the K it loaded and the residual of
//! msm's solution on that K. pyamg, scipy and numpy are installed from PyPI
//! into target/peers-venv (benches/peers/requirements.txt) when missing.
//!
//! `cargo bench --bench peers` (`-- --quick` stops at 3 x 10^5 unknowns,
//! `-- --max-unknowns N` at N, `-- --kind cubic|random` runs one network; `-- --layout auto|csr|padded` picks how pyamg is
//! handed the matrix, see the script; `-- --clean` deletes each case's .npy
//! files once its row is printed: at 3 x 10^6 unknowns they are about 2 GB).

mod common;
use common::peak_rss_mib;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use msm::network::{stats, Network};
use msm::solve::amg::near_null_space;
use msm::solve::bc::BoundaryConditions;
use msm::solve::{LinearSystem, Method, SolverOptions};
use msm::Control;
use serde_json::{json, Value};

/// Targets by unknowns (about 3 per node, less the prescribed u_x of the grips).
const SIZES: [usize; 4] = [100_000, 300_000, 1_000_000, 3_000_000];
const TOLERANCE: f64 = 1e-8;

fn network(kind: &str, nodes: usize) -> (Network, usize) {
    let mut net = common::network(kind, nodes, 2.0);
    if kind == "cubic" {
        return (net, 0);
    }
    // a random network can have a node with too few spring directions
    // (the solver bench's 3 x 10^4-node block has one): remove it, as a
    // job does by default (`prune_floppy`), rather than hand over a singular K
    let pruned = stats::prune_floppy(&mut net, &Control::silent())
        .unwrap()
        .nodes;
    (net, pruned)
}

/// The solver bench's uniaxial load: u_x = -0.001 (x - lo) prescribed within
/// 1.5 x the spring range of both ends, lateral motion free, rigid modes
/// removed by the minimal constraints.
fn uniaxial(net: &Network, range: f64) -> BoundaryConditions {
    let mut bc = BoundaryConditions::new(net);
    let (lo, hi) = net
        .pos
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    let grip = 1.5 * range;
    for v in 0..net.nodes() as u32 {
        let x = net.pos[v as usize][0];
        if x < lo + grip || x > hi - grip {
            bc.prescribe(v, 0, -0.001 * (x - lo));
        }
    }
    bc.remove_rigid_modes(net);
    bc
}

/// A .npy file (format 1.0): the magic, the header dict padded with spaces to
/// a multiple of 64 bytes, then the little-endian data.
fn write_npy<const N: usize>(
    path: &Path,
    descr: &str,
    shape: &[usize],
    data: impl Iterator<Item = [u8; N]>,
) {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path).unwrap());
    w.write_all(b"\x93NUMPY\x01\x00").unwrap();
    w.write_all(&(header.len() as u16).to_le_bytes()).unwrap();
    w.write_all(header.as_bytes()).unwrap();
    for x in data {
        w.write_all(&x).unwrap();
    }
    w.flush().unwrap();
}

/// One row's msm half, in this process: build, solve, write the arrays, print
/// a JSON line.
fn msm_case(kind: &str, target: usize, dir: &Path) {
    let t = Instant::now();
    let (net, pruned) = network(kind, target / 3);
    let build_seconds = t.elapsed().as_secs_f64();
    let range = if kind == "cubic" { 2f64.sqrt() } else { 1.5 };
    let bc = uniaxial(&net, range);
    let ctl = Control::silent();
    let opts = SolverOptions {
        method: Method::Multigrid,
        tolerance: TOLERANCE,
        max_iterations: 100_000,
    };
    let sys = LinearSystem::new(&net, &bc, &opts, &ctl).unwrap();
    let (u, rep) = sys.solve(&net, &bc, &ctl).unwrap();
    let rss = peak_rss_mib();

    let t = Instant::now();
    std::fs::create_dir_all(dir).unwrap();
    // msm solved matrix-free: the same stiffness, assembled for pyamg
    let stiffness = sys.assembled(&net);
    let k = &stiffness.matrix;
    let n = k.nrows;
    let b = sys.rhs(&net, &bc);
    let x = sys.dofs.gather(&u);
    let (modes, _) = near_null_space(&net, &sys.dofs);
    let m = modes.len() / n;
    write_npy(
        &dir.join("indptr.npy"),
        "<i8",
        &[n + 1],
        k.row_ptr.iter().map(|&p| (p as i64).to_le_bytes()),
    );
    write_npy(
        &dir.join("indices.npy"),
        "<i4",
        &[k.nnz()],
        k.col.iter().map(|&c| (c as i32).to_le_bytes()),
    );
    let f8 = |name: &str, shape: &[usize], v: &[f64]| {
        write_npy(
            &dir.join(name),
            "<f8",
            shape,
            v.iter().map(|x| x.to_le_bytes()),
        )
    };
    f8("data.npy", &[k.nnz()], &k.val);
    f8("b.npy", &[n], &b);
    f8("B.npy", &[n, m], &modes);
    f8("x_msm.npy", &[n], &x);
    write_npy(
        &dir.join("dof.npy"),
        "<i8",
        &[n],
        sys.dofs.dof.iter().map(|&d| (d as i64).to_le_bytes()),
    );
    // how the free dofs fall on nodes: BSR 3x3 needs every node whole or absent
    let d = net.dim;
    let mut per_node = vec![0u8; net.nodes()];
    for &dof in &sys.dofs.dof {
        per_node[dof as usize / d] += 1;
    }
    let partial = per_node
        .iter()
        .filter(|&&c| c > 0 && (c as usize) < d)
        .count();
    let frobenius = k.val.iter().map(|v| v * v).sum::<f64>().sqrt();
    let meta = json!({
        "case": format!("{kind} uniaxial"),
        "dim": d,
        "nodes": net.nodes(),
        "pruned": pruned,
        "unknowns": n,
        "nnz": k.nnz(),
        "partial_nodes": partial,
        "frobenius": frobenius,
        "sum": k.val.iter().sum::<f64>(),
        "b_norm": b.iter().map(|v| v * v).sum::<f64>().sqrt(),
    });
    std::fs::write(dir.join("meta.json"), meta.to_string()).unwrap();
    let write_seconds = t.elapsed().as_secs_f64();
    let mut out = meta;
    let o = out.as_object_mut().unwrap();
    o.insert("build_s".into(), json!(build_seconds));
    o.insert("assemble_s".into(), json!(rep.assemble_seconds));
    o.insert("setup_s".into(), json!(rep.setup_seconds));
    o.insert("solve_s".into(), json!(rep.solve_seconds));
    o.insert("iterations".into(), json!(rep.iterations));
    o.insert("residual".into(), json!(rep.relative_residual));
    o.insert("levels".into(), json!(rep.levels));
    o.insert("rss_mib".into(), json!(rss));
    o.insert("write_s".into(), json!(write_seconds));
    println!("{out}");
}

/// The target directory this bench was built into (its executable is
/// TARGET/PROFILE/deps/peers-HASH).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.ancestors().nth(3).unwrap().to_path_buf()
}

/// target/peers-venv with numpy, scipy and pyamg, made or remade when it is
/// missing or the requirements changed; returns its python.
fn venv(target: &Path) -> PathBuf {
    let venv = target.join("peers-venv");
    let python = venv.join("bin/python");
    let req = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/peers/requirements.txt");
    let want = std::fs::read_to_string(&req).unwrap();
    let stamp = venv.join(".requirements");
    if python.exists() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(want.as_str()) {
        return python;
    }
    eprintln!(
        "peers: installing {} into {}",
        req.display(),
        venv.display()
    );
    let _ = std::fs::remove_dir_all(&venv);
    let ok = |c: &mut Command| c.status().map(|s| s.success()).unwrap_or(false);
    assert!(
        ok(Command::new("python3").arg("-m").arg("venv").arg(&venv)),
        "python3 -m venv failed (Debian: apt-get install python3-venv)"
    );
    assert!(
        ok(Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r"
            ])
            .arg(&req)),
        "pip install -r {} failed",
        req.display()
    );
    std::fs::write(&stamp, want).unwrap();
    python
}

fn run_json(cmd: &mut Command, what: &str) -> Result<Value, String> {
    let out = cmd.output().map_err(|e| format!("{what}: {e}"))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "{what} failed: {}",
            err.lines().last().unwrap_or("no message")
        ));
    }
    let line = stdout.lines().last().unwrap_or("");
    serde_json::from_str(line).map_err(|e| format!("{what}: {e} in {line:?}"))
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
    };
    if let Some(case) = arg("--case") {
        let (kind, n) = case.split_once(':').unwrap();
        let dir = PathBuf::from(arg("--dir").unwrap());
        msm_case(kind, n.parse().unwrap(), &dir);
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    let clean = args.iter().any(|a| a == "--clean");
    let max: usize = arg("--max-unknowns").map_or(usize::MAX, |s| s.parse().unwrap());
    let layout = arg("--layout").map_or("auto", |s| s.as_str());
    let target = target_dir();
    let python = venv(&target);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/peers/pyamg_solve.py");
    let versions = Command::new(&python)
        .args(["-c", "import numpy, scipy, pyamg, sys; print(f'python {sys.version.split()[0]}, numpy {numpy.__version__}, scipy {scipy.__version__}, pyamg {pyamg.__version__}')"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!(
        "msm multigrid on {} threads against pyamg smoothed aggregation + CG (single-threaded sparse kernels), tolerance {TOLERANCE:e}; {versions}",
        rayon::current_num_threads()
    );
    println!();
    println!("| case | unknowns | msm setup s | msm solve s | msm total s | msm iterations | msm residual | pyamg layout | pyamg setup s | pyamg solve s | pyamg total s | pyamg iterations | pyamg residual | ratio pyamg/msm | msm peak RSS MiB | pyamg peak RSS MiB | same matrix: ‖K‖_F rel. diff, msm x residual in scipy |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut notes = Vec::new();
    let only = arg("--kind");
    for kind in ["cubic", "random"] {
        if only.is_some_and(|k| k != kind) {
            continue;
        }
        for &n in &SIZES {
            if (quick && n > 300_000) || n > max {
                continue;
            }
            let name = format!("{kind}-{n}");
            let dir = target.join("peers").join(&name);
            let exe = std::env::current_exe().unwrap();
            let msm = match run_json(
                Command::new(&exe)
                    .args(["--case", &format!("{kind}:{n}"), "--dir"])
                    .arg(&dir),
                "msm",
            ) {
                Ok(v) => v,
                Err(e) => {
                    println!("| {kind} uniaxial | ~{n} | {e} |");
                    continue;
                }
            };
            let py = run_json(
                Command::new(&python).arg(&script).arg(&dir).args([
                    "--tol",
                    &TOLERANCE.to_string(),
                    "--layout",
                    layout,
                ]),
                "pyamg",
            );
            if clean {
                let _ = std::fs::remove_dir_all(&dir);
            }
            let msm_total = f(&msm, "setup_s") + f(&msm, "solve_s");
            let head = format!(
                "| {kind} uniaxial | {} | {:.2} | {:.2} | {:.2} | {} | {:.1e} |",
                msm["unknowns"],
                f(&msm, "setup_s"),
                f(&msm, "solve_s"),
                msm_total,
                msm["iterations"],
                f(&msm, "residual"),
            );
            let py = match py {
                Ok(v) => v,
                Err(e) => {
                    println!("{head} {e} |");
                    continue;
                }
            };
            let py_total = f(&py, "setup_s") + f(&py, "solve_s");
            println!(
                "{head} {} | {:.2} | {:.2} | {:.2} | {} | {:.1e} | {:.2} | {:.0} | {:.0} | {:.0e}, {:.1e} |",
                py["layout"].as_str().unwrap_or("?"),
                f(&py, "setup_s"),
                f(&py, "solve_s"),
                py_total,
                py["iterations"],
                f(&py, "residual"),
                py_total / msm_total,
                f(&msm, "rss_mib"),
                f(&py, "rss_mib"),
                (f(&py, "frobenius") - f(&msm, "frobenius")).abs() / f(&msm, "frobenius"),
                f(&py, "msm_x_residual"),
            );
            notes.push(format!(
                "{kind} {n}: {} nodes ({} pruned as floppy), {} nonzeros, {} nodes with only some dofs free; msm: build {:.2} s, assemble {:.2} s, {} levels, arrays written in {:.2} s; pyamg: levels of {} unknowns, operator complexity {:.2}, load {:.2} s, conversion {:.2} s",
                msm["nodes"],
                msm["pruned"],
                msm["nnz"],
                msm["partial_nodes"],
                f(&msm, "build_s"),
                f(&msm, "assemble_s"),
                msm["levels"],
                f(&msm, "write_s"),
                py["level_sizes"],
                f(&py, "operator_complexity"),
                f(&py, "load_s"),
                f(&py, "convert_s"),
            ));
        }
    }
    println!();
    for n in notes {
        println!("- {n}");
    }
}
