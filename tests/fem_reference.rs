//! The objects and the finite-element reference of `cargo bench --bench fem`.
//! By default: msm reads the committed STL files as the cases' objects. Ignored
//! by default, the script's own checks: benches/fem/fem.py (scikit-fem,
//! quadratic tetrahedra on gmsh's meshes) solves each case of
//! benches/fem/cases.json on the first two mesh levels, and writes the STL
//! files as committed. Its Python packages are not among those .ci/run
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

/// msm reads and checks the committed STL files (closed, consistently
/// oriented, one component, no warnings): each has the volume and bounds of
/// its case's profile and thickness, and every probe lies inside, at least a
/// tenth of a0 from the surface. Runs by default: no venv needed.
#[test]
fn stl_files_are_the_cases_objects() {
    for case in cases()["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let path = manifest().join(format!("benches/fem/{name}.stl"));
        let mesh = msm::geometry::mesh::read_path(&path, Some("stl"), 1000).unwrap();
        let s = mesh.summary();
        assert_eq!(s.components, 1, "{name}");
        assert!(s.notes.is_empty(), "{name}: {:?}", s.notes);
        // the profile's area: the outer loop less the holes' regular polygons
        let shoelace = |pts: &[[f64; 2]]| {
            (0..pts.len())
                .map(|i| {
                    let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                    a[0] * b[1] - b[0] * a[1]
                })
                .sum::<f64>()
                / 2.0
        };
        let outer: Vec<[f64; 2]> = case["outer"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect();
        let mut area = shoelace(&outer);
        for h in case["holes"].as_array().unwrap() {
            let (r, n) = (h["radius"].as_f64().unwrap(), h["sides"].as_f64().unwrap());
            area -= 0.5 * n * r * r * (2.0 * std::f64::consts::PI / n).sin();
        }
        let volume = area * case["thickness"].as_f64().unwrap();
        // the STL keeps 12 significant digits of the hole's vertices
        assert!(
            (s.volume - volume).abs() < 1e-8 * volume,
            "{name}: volume {} against {volume}",
            s.volume
        );
        let (lo, hi) = outer
            .iter()
            .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            });
        let t = case["thickness"].as_f64().unwrap();
        assert_eq!(s.bounds, [[lo[0], lo[1], 0.0], [hi[0], hi[1], t]], "{name}");
        for p in case["probes"].as_array().unwrap() {
            let x: Vec<f64> = p["point"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_f64().unwrap())
                .collect();
            let x = [x[0], x[1], x[2]];
            assert!(mesh.contains(&x), "{name}: probe {x:?} outside");
            assert!(
                mesh.signed_distance(&x).abs() > 0.1,
                "{name}: probe {x:?} within 0.1 of the surface"
            );
        }
    }
}
