//! An independent check of the `load` scene against finite elements: the two
//! objects of benches/fem/cases.json (an L-shaped bracket and a holed plate,
//! each clamped on one face and loaded on another) solved by msm, from their
//! STL files (benches/fem/NAME.stl, written by `fem.py stl`), with a cubic
//! node-centred lattice with the surface correction and a random network
//! (set A's statistics, homogenized calibration, corrected surface, an
//! ensemble of seeds), each at three resolutions (4, 8 and 16 node spacings
//! across the thinnest member for the lattice, 6, 10 and 16 for the random
//! network); and by scikit-fem with quadratic tetrahedra
//! (benches/fem/fem.py: gmsh meshes of the same polyhedron, refined until the
//! answer changes by less than 0.1%). Printed as one markdown table per object:
//! the probe displacements, the reaction at the clamp and the strain energy,
//! msm's error against the finite elements, msm's own error estimate, and
//! whether the error lies within it.
//!
//! `cargo bench --bench fem` (options after `--`: `--case bracket|plate`,
//! `--kind cubic|random`, `--quick`: the two coarser resolutions only,
//! `--fresh`: solve the finite elements again instead of reusing the answer
//! kept in target/fem/NAME.fem.json, which is reused only while fem.py,
//! cases.json and the pins are unchanged; `--bin PATH`: another `msm`). The reference's Python packages
//! (benches/fem/requirements.txt, constraints.txt) are installed from PyPI
//! into target/fem-venv by tests/common/venv when missing.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use serde_json::{json, Value};

/// Node spacings across the thinnest member (1 a0 in both objects: the
/// bracket's legs, the plate's thickness; its ligaments beside the hole are
/// 0.75): a lattice's, and a random network's, whose corrected surface needs
/// the object deeper than max_distance plus a node spacing (2.63 l < 0.5 a0).
const ACROSS_CUBIC: [f64; 3] = [4.0, 8.0, 16.0];
const ACROSS_RANDOM: [f64; 3] = [6.0, 10.0, 16.0];
/// The random networks' ensemble.
const SEEDS: [u64; 3] = [1, 2, 3];

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The target directory this bench was built into (its executable is
/// TARGET/PROFILE/deps/fem-HASH).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.ancestors().nth(3).unwrap().to_path_buf()
}

/// target/fem-venv, made or remade by tests/common/venv; returns its python.
fn venv(target: &Path) -> PathBuf {
    let venv = target.join("fem-venv");
    let dir = manifest().join("benches/fem");
    let status = Command::new(manifest().join("tests/common/venv"))
        .arg(&venv)
        .arg(dir.join("requirements.txt"))
        .arg(dir.join("constraints.txt"))
        .status()
        .expect("tests/common/venv runs");
    assert!(status.success(), "tests/common/venv failed: {status}");
    let python = venv.join("bin/python");
    let gmsh = Command::new(&python)
        .args(["-c", "import gmsh"])
        .output()
        .unwrap();
    assert!(
        gmsh.status.success(),
        "gmsh does not load: {}\n(its wheel needs the system's X and OpenGL libraries; Debian: apt-get install libglu1-mesa libgl1 libxcursor1 libxft2 libxinerama1 libxrender1 libxfixes3 libxext6 libx11-6 libfontconfig1 libgomp1)",
        String::from_utf8_lossy(&gmsh.stderr).trim()
    );
    python
}

/// The finite-element answer of one case: kept in target/fem/NAME.fem.json,
/// solved again when missing, when its `key` is not `fem.py key`'s (the
/// script, the cases or the pins changed), or with `--fresh`.
fn reference(python: &Path, work: &Path, name: &str, fresh: bool) -> Value {
    let script = manifest().join("benches/fem/fem.py");
    let cases = manifest().join("benches/fem/cases.json");
    let path = work.join(format!("{name}.fem.json"));
    let key = Command::new(python)
        .arg(&script)
        .arg("key")
        .arg(&cases)
        .output()
        .unwrap();
    let key = String::from_utf8_lossy(&key.stdout).trim().to_string();
    if !fresh {
        if let Some(v) = std::fs::read_to_string(&path)
            .ok()
            .and_then(|s| serde_json::from_str::<Value>(&s).ok())
            .filter(|v| v["key"] == key.as_str())
        {
            return v;
        }
    }
    eprintln!("fem: solving {name} with scikit-fem (the convergence study, one line per level)");
    let out = Command::new(python)
        .arg(&script)
        .arg("solve")
        .arg(&cases)
        .arg(name)
        .stderr(std::process::Stdio::inherit())
        .output()
        .unwrap();
    assert!(out.status.success(), "fem.py solve {name} failed");
    let v: Value = serde_json::from_slice(&out.stdout).expect("fem.py prints its answer as JSON");
    std::fs::write(&path, &out.stdout).unwrap();
    v
}

/// One msm network of a row: its label and the job's `network` and `material`.
struct Resolution {
    kind: &'static str,
    across: f64,
    spacing: f64,
}

impl Resolution {
    fn label(&self) -> String {
        match self.kind {
            "cubic" => format!("cubic s18, a = 1/{}", self.across),
            _ => format!("random set A, l = 1/{}, {} seeds", self.across, SEEDS.len()),
        }
    }

    /// Cubic: node-centred s18, corrected surface (k then the bulk's, 3.6).
    /// Random: set A's statistics at node spacing l (min 0.87 l, max 1.63 l,
    /// density 1 / l^3), floppy nodes pruned, corrected surface, homogenized
    /// calibration, an ensemble of SEEDS.
    fn network(&self) -> (Value, Value) {
        let l = self.spacing;
        match self.kind {
            "cubic" => (
                json!({"kind": "cubic", "connectivity": "s18", "spacing": l, "surface": "corrected"}),
                json!({}),
            ),
            _ => (
                json!({"kind": "random", "min_distance": 0.87 * l, "max_distance": 1.63 * l,
                       "density": 1.0 / (l * l * l), "seeds": SEEDS, "prune_floppy": true,
                       "surface": "corrected"}),
                json!({"calibration": "homogenized"}),
            ),
        }
    }

    /// How deep the clamp and the load reach into their faces: one node
    /// layer of a lattice (its first layer lies a/2 inside), about one node
    /// spacing of a random network.
    fn depth(&self) -> f64 {
        match self.kind {
            "cubic" => self.spacing,
            _ => 1.1 * 0.87 * self.spacing,
        }
    }
}

fn region(face: &Value, depth: f64) -> Value {
    json!({"plane": {"axis": face["axis"], "side": face["side"], "depth": depth}})
}

/// The msm job of one case at one resolution: the STL beside it.
fn job(case: &Value, material: &Value, res: &Resolution) -> Value {
    let name = case["name"].as_str().unwrap();
    let (network, calibration) = res.network();
    let mut mat = json!({"youngs_modulus": material["youngs_modulus"]});
    mat.as_object_mut()
        .unwrap()
        .extend(calibration.as_object().unwrap().clone());
    let probes: Vec<&Value> = case["probes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| &p["point"])
        .collect();
    json!({
        "name": format!("fem-{name}-{}-{}", res.kind, res.across),
        "network": network,
        "shape": {"kind": "mesh", "file": format!("{name}.stl")},
        "material": mat,
        "scenes": [{
            "kind": "load",
            "supports": [{"region": region(&case["clamp"], res.depth()), "fix": ["x", "y", "z"]}],
            "loads": [{"region": region(&case["load"], res.depth()), "force": case["load"]["force"]}],
            "probes": probes,
        }],
    })
}

/// `msm run` (`bin`: this build's binary unless `--bin`) on a job file; its
/// result, or why not.
fn run_msm(bin: &str, path: &Path) -> Result<(Value, f64), String> {
    let t = Instant::now();
    let out = Command::new(bin)
        .args(["run", "--quiet", "--compact"])
        .arg(path)
        .output()
        .map_err(|e| e.to_string())?;
    let seconds = t.elapsed().as_secs_f64();
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(err.lines().last().unwrap_or("no message").to_string());
    }
    serde_json::from_slice(&out.stdout)
        .map(|v| (v, seconds))
        .map_err(|e| format!("result: {e}"))
}

/// The quantities of a case's table, by their names in fem.py's study: the
/// ones it converged (`energy`, and `PROBE.u<axis>` for each probe component
/// above 1% of its probe's magnitude), and `reaction.F<axis>`, the clamp's
/// reaction along the load's largest component.
fn quantities(fem: &Value, case: &Value) -> Vec<String> {
    let mut out = Vec::new();
    for p in case["probes"].as_array().unwrap() {
        for axis in ["x", "y", "z"] {
            let q = format!("{}.u{axis}", p["name"].as_str().unwrap());
            if fem["change"].get(&q).is_some() {
                out.push(q);
            }
        }
    }
    let force: Vec<f64> = case["load"]["force"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_f64().unwrap().abs())
        .collect();
    let axis = (0..3)
        .max_by(|&a, &b| force[a].total_cmp(&force[b]))
        .unwrap();
    out.push(format!("reaction.F{}", ["x", "y", "z"][axis]));
    out.push("energy".into());
    out
}

/// Where a quantity is: msm's name for it (as its error estimate names it),
/// and the component.
fn locate(case: &Value, q: &str) -> (String, usize) {
    let axis = |s: &str| "xyz".find(&s[..1]).unwrap();
    if q == "energy" {
        return ("strain_energy".into(), 0);
    }
    if let Some(a) = q.strip_prefix("reaction.F") {
        return ("supports[0].reaction".into(), axis(a));
    }
    let (probe, comp) = q.split_once(".u").unwrap();
    let k = case["probes"]
        .as_array()
        .unwrap()
        .iter()
        .position(|p| p["name"] == probe)
        .unwrap();
    (format!("probes[{k}].displacement"), axis(comp))
}

/// A quantity in fem.py's answer.
fn fem_value(answer: &Value, q: &str) -> f64 {
    let axis = |s: &str| "xyz".find(&s[..1]).unwrap();
    let v = if q == "energy" {
        &answer["energy"]
    } else if let Some(a) = q.strip_prefix("reaction.F") {
        &answer["reaction"][axis(a)]
    } else {
        let (probe, comp) = q.split_once(".u").unwrap();
        &answer["probes"][probe][axis(comp)]
    };
    v.as_f64().unwrap_or(f64::NAN)
}

/// msm's value of a quantity in the `load` scene's result, and its own
/// error estimate of it (absolute; NaN without one). A lattice: the value
/// and its Richardson error. A random ensemble (`ensemble.scenes[0]`, every
/// number as {mean, std, ci95}): the members' mean, and as its estimate the
/// mean coarse-fine difference plus the half-width of the mean's 95%
/// interval (the spread over the seeds).
fn msm_value(case: &Value, result: &Value, q: &str) -> (f64, f64) {
    let (name, c) = locate(case, q);
    let ensemble = result["ensemble"]["scenes"].get(0);
    let scene = ensemble.unwrap_or(&result["scenes"][0]);
    let value = if name == "strain_energy" {
        &scene["strain_energy"]
    } else if let Some(k) = name.strip_prefix("probes[") {
        let k: usize = k.split(']').next().unwrap().parse().unwrap();
        &scene["probes"][k]["displacement"][c]
    } else {
        &scene["supports"][0]["reaction"][c]
    };
    // the estimate's error of this quantity (an ensemble's: its members'
    // mean, the summary holding every number as {mean, std, ci95})
    let error_in = |estimate: &Value| -> Option<f64> {
        let e = &estimate["quantities"]
            .as_array()?
            .iter()
            .find(|e| e["name"] == name.as_str())?["error"][c];
        e.as_f64().or_else(|| e["mean"].as_f64())
    };
    let number = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let diff = error_in(&scene["error_estimate"]).map_or(f64::NAN, f64::abs);
    match ensemble {
        None => (number(value), diff),
        Some(_) => {
            let ci = &value["ci95"];
            let half = 0.5 * (number(&ci[1]) - number(&ci[0]));
            (number(&value["mean"]), diff + half)
        }
    }
}

fn cell(value: f64, reference: f64, estimate: f64) -> String {
    if !value.is_finite() {
        return "n/a".into();
    }
    let err = (value - reference) / reference.abs();
    let est = estimate / reference.abs();
    // the reaction balances the load to 1e-9 in both codes: no estimate needed
    let within = if err.abs() < 1e-9 {
        "yes"
    } else if !est.is_finite() {
        "?"
    } else if err.abs() <= est {
        "yes"
    } else {
        "**no**"
    };
    format!(
        "{value:.5} ({:+.2}%, est. {:.2}%, {within})",
        100.0 * err,
        100.0 * est
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let flag = |name: &str| args.iter().any(|a| a == name);
    let only_case = arg("--case");
    let only_kind = arg("--kind");
    let quick = flag("--quick");
    let fresh = flag("--fresh");
    let bin = arg("--bin").unwrap_or_else(|| env!("CARGO_BIN_EXE_msm").to_string());

    let doc: Value = serde_json::from_str(
        &std::fs::read_to_string(manifest().join("benches/fem/cases.json")).unwrap(),
    )
    .unwrap();
    let material = &doc["material"];
    let target = target_dir();
    let work = target.join("fem");
    std::fs::create_dir_all(&work).unwrap();
    let python = venv(&target);

    println!(
        "msm's `load` scene against scikit-fem (quadratic tetrahedra), E = {}, nu = {}: each cell is msm's value (its error against the finite elements, msm's own error estimate, whether the error is within it)",
        material["youngs_modulus"], material["poissons_ratio"]
    );
    for case in doc["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        if only_case.as_deref().is_some_and(|c| c != name) {
            continue;
        }
        let fem = reference(&python, &work, name, fresh);
        let answer = &fem["answer"];
        let qs = quantities(&fem, case);
        std::fs::copy(
            manifest().join(format!("benches/fem/{name}.stl")),
            work.join(format!("{name}.stl")),
        )
        .unwrap();

        println!();
        println!("### {name}: {}", case["about"].as_str().unwrap_or(""));
        println!();
        let head: Vec<&str> = qs.iter().map(|q| q.as_str()).collect();
        println!("| model | nodes | s | {} |", head.join(" | "));
        println!("|---|---|---|{}", "---|".repeat(qs.len()));
        let fem_cells: Vec<String> = qs
            .iter()
            .map(|q| {
                let v = fem_value(answer, q);
                match fem["remaining"][q].as_f64() {
                    Some(r) => format!("{v:.5} (est. {:.3}%)", 100.0 * r),
                    None => format!("{v:.5}"),
                }
            })
            .collect();
        println!(
            "| scikit-fem P2, {} tetrahedra, h = {:.3} | {} dofs | {:.0} | {} |",
            answer["tetrahedra"],
            answer["h"].as_f64().unwrap_or(f64::NAN),
            answer["dofs"],
            fem["seconds"].as_f64().unwrap_or(f64::NAN),
            fem_cells.join(" | ")
        );
        for kind in ["cubic", "random"] {
            if only_kind.as_deref().is_some_and(|k| k != kind) {
                continue;
            }
            let across = if kind == "cubic" {
                ACROSS_CUBIC
            } else {
                ACROSS_RANDOM
            };
            for &across in across.iter().take(if quick { 2 } else { 3 }) {
                let res = Resolution {
                    kind,
                    across,
                    spacing: 1.0 / across,
                };
                let path = work.join(format!("{name}-{kind}-{across}.json"));
                std::fs::write(
                    &path,
                    serde_json::to_string_pretty(&job(case, material, &res)).unwrap(),
                )
                .unwrap();
                match run_msm(&bin, &path) {
                    Ok((result, seconds)) => {
                        let cells: Vec<String> = qs
                            .iter()
                            .map(|q| {
                                let (v, est) = msm_value(case, &result, q);
                                cell(v, fem_value(answer, q), est)
                            })
                            .collect();
                        println!(
                            "| {} | {} | {seconds:.1} | {} |",
                            res.label(),
                            result["network"]["nodes"],
                            cells.join(" | ")
                        );
                    }
                    Err(e) => println!("| {} | | | msm run failed: {e} |", res.label()),
                }
            }
        }
        let study: Vec<String> = fem["levels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| {
                format!(
                    "h {:.3}: {} tetrahedra, energy {:.6e}",
                    l["h"].as_f64().unwrap_or(f64::NAN),
                    l["tetrahedra"],
                    l["energy"].as_f64().unwrap_or(f64::NAN)
                )
            })
            .collect();
        println!();
        println!(
            "- scikit-fem's study ({}converged to {}): {}; estimated remaining error of the last: {}",
            if fem["converged"] == true { "" } else { "NOT " },
            fem["tolerance"],
            study.join("; "),
            fem["remaining"]
        );
    }
}
