//! The finite-element reference of `cargo bench --bench fem` on its coarsest
//! meshes: benches/fem/fem.py (scikit-fem, quadratic tetrahedra on gmsh's
//! meshes) solves each case of benches/fem/cases.json on the first two mesh
//! levels. Ignored by default: its Python packages are not among those .ci/run
//! installs (gmsh's wheel also needs the system's X and OpenGL libraries, see
//! benches/fem/requirements.txt). Run it with
//! `cargo test --test fem_reference -- --ignored` (it makes target/fem-venv first, about
//! a minute, then about 30 s).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// target/fem-venv, made by tests/common/venv as the bench makes it.
fn python() -> PathBuf {
    let target = std::env::current_exe()
        .unwrap()
        .ancestors()
        .nth(3)
        .unwrap()
        .to_path_buf();
    let venv = target.join("fem-venv");
    let dir = manifest().join("benches/fem");
    let ok = Command::new(manifest().join("tests/common/venv"))
        .arg(&venv)
        .arg(dir.join("requirements.txt"))
        .arg(dir.join("constraints.txt"))
        .status()
        .unwrap()
        .success();
    assert!(ok, "tests/common/venv failed");
    venv.join("bin/python")
}

fn cases() -> Value {
    serde_json::from_str(
        &std::fs::read_to_string(manifest().join("benches/fem/cases.json")).unwrap(),
    )
    .unwrap()
}

/// The committed STL files are the ones fem.py writes from cases.json.
#[test]
#[ignore = "needs target/fem-venv (gmsh from PyPI): cargo test --test fem_reference -- --ignored"]
fn stl_files_are_current() {
    let out = tempdir("stl");
    let ok = Command::new(python())
        .arg(manifest().join("benches/fem/fem.py"))
        .arg("stl")
        .arg(manifest().join("benches/fem/cases.json"))
        .arg(&out)
        .status()
        .unwrap()
        .success();
    assert!(ok);
    for case in cases()["cases"].as_array().unwrap() {
        let name = format!("{}.stl", case["name"].as_str().unwrap());
        let written = std::fs::read_to_string(out.join(&name)).unwrap();
        let committed =
            std::fs::read_to_string(manifest().join("benches/fem").join(&name)).unwrap();
        assert!(
            written == committed,
            "benches/fem/{name} is not what fem.py stl writes: run `target/fem-venv/bin/python benches/fem/fem.py stl benches/fem/cases.json benches/fem`"
        );
    }
}

fn tempdir(what: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("msm-fem-{what}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Each case on the two coarsest meshes: the clamp's reaction balances the
/// load, the external work is twice the strain energy (both to 1e-9: the
/// assembly and the solve), and the two levels agree within 0.5% on the energy
/// and 3% on every compared probe component (the study converges; the bench
/// refines on to 0.1%).
#[test]
#[ignore = "needs target/fem-venv (gmsh from PyPI): cargo test --test fem_reference -- --ignored"]
fn coarse_meshes_balance_and_converge() {
    let python = python();
    for case in cases()["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let out = Command::new(&python)
            .arg(manifest().join("benches/fem/fem.py"))
            .arg("solve")
            .arg(manifest().join("benches/fem/cases.json"))
            .arg(name)
            .args(["--levels", "2"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "fem.py solve {name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let study: Value = serde_json::from_slice(&out.stdout).unwrap();
        let levels = study["levels"].as_array().unwrap();
        assert_eq!(levels.len(), 2, "{name}");
        let force: Vec<f64> = case["load"]["force"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_f64().unwrap())
            .collect();
        let scale = force.iter().map(|f| f * f).sum::<f64>().sqrt();
        for level in levels {
            for (c, f) in force.iter().enumerate() {
                let r = level["reaction"][c].as_f64().unwrap();
                assert!(
                    (r + f).abs() < 1e-9 * scale,
                    "{name} h {}: reaction {r} against the load {f}",
                    level["h"]
                );
            }
            let (e, w) = (
                level["energy"].as_f64().unwrap(),
                level["work"].as_f64().unwrap(),
            );
            assert!(
                (w - 2.0 * e).abs() < 1e-9 * w,
                "{name}: work {w}, energy {e}"
            );
            assert!(level["relative_residual"].as_f64().unwrap() < 1e-10);
        }
        let change = &levels[1]["change"];
        for (q, c) in change.as_object().unwrap() {
            let bound = if q == "energy" { 0.005 } else { 0.03 };
            assert!(
                c.as_f64().unwrap() < bound,
                "{name}: {q} changes by {c} from the first mesh to the second"
            );
        }
        assert!(change.get("energy").is_some());
    }
}
