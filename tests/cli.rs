//! `msm run` end to end: the binary on real job files, its output JSON and exit codes.

use std::io::Write;
use std::process::{Command, Stdio};

use serde_json::Value;

fn msm(args: &[&str], stdin: Option<&str>) -> (i32, Value, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_msm"));
    cmd.args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("msm starts");
    if let Some(text) = stdin {
        child
            .stdin
            .take()
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
    }
    drop(child.stdin.take());
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let json = serde_json::from_str(&stdout).unwrap_or(Value::Null);
    (
        out.status.code().unwrap_or(-1),
        json,
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

fn example(name: &str) -> String {
    format!("{}/api/examples/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_readme_bar_runs_and_is_calibrated() {
    let (code, r, err) = msm(&["run", &example("bar-s18.json")], None);
    assert_eq!(code, 0, "{err}");
    assert_eq!(r["network"]["nodes"], 256);
    assert_eq!(r["network"]["springs"], 1632);
    let m = &r["scenes"][0];
    assert_eq!(m["kind"], "moduli");
    let e = m["youngs_modulus"].as_f64().unwrap();
    assert!((e / 250.0 - 1.0).abs() < 1e-12, "E = {e}");
    assert!((m["poisson_ratio"].as_f64().unwrap() - 0.25).abs() < 1e-12);
    for key in ["bulk_modulus", "shear_modulus"] {
        assert!(m[key].as_f64().unwrap() > 0.0);
    }
    assert_eq!(m["elastic_tensor"].as_array().unwrap().len(), 6);
    // the finite bar misses surface springs: k is above the bulk value E a / 2.5
    let k = r["network"]["spring_constant"].as_f64().unwrap();
    assert!(k > 250.0 * 0.25 / 2.5);
    assert!(m["closed_form"]["youngs_modulus"].as_f64().unwrap() > 250.0);
    // progress went to standard error, per stage
    assert!(
        err.contains("[build]") && err.contains("[scene:moduli]"),
        "{err}"
    );
    // a moduli-only job assembles and solves nothing: only these stages ran
    let timings = r["timings"].as_object().unwrap();
    let mut stages: Vec<&str> = timings.keys().map(|k| k.as_str()).collect();
    stages.sort_unstable();
    assert_eq!(stages, ["build", "calibrate", "scenes", "stats", "total"]);
}

#[test]
fn every_example_runs() {
    let dir = format!("{}/api/examples", env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let (code, r, err) = msm(&["run", "-q", path.to_str().unwrap()], None);
        assert_eq!(code, 0, "{}: {err}", path.display());
        assert!(r["network"]["nodes"].as_u64().unwrap() > 0);
        assert_eq!(
            r["scenes"].as_array().unwrap().len(),
            r["timings"]["scenes"].as_array().unwrap().len()
        );
        n += 1;
    }
    assert!(n >= 5);
}

#[test]
fn standard_input_and_kirkwood_calibration() {
    let text = std::fs::read_to_string(example("kirkwood.json")).unwrap();
    let (code, r, err) = msm(&["run", "-", "--compact"], Some(&text));
    assert_eq!(code, 0, "{err}");
    let m = &r["scenes"][0];
    assert!((m["youngs_modulus"].as_f64().unwrap() / 10.0 - 1.0).abs() < 1e-12);
    // "auto" gives the bulk lattice (its closed form) the target nu; the
    // disk's own Born projection counts its surface, within 1%
    let bulk = m["closed_form"]["poisson_ratio"].as_f64().unwrap();
    assert!((bulk - 0.2).abs() < 1e-12, "{bulk}");
    assert!((m["poisson_ratio"].as_f64().unwrap() - 0.2).abs() < 2e-3);
    assert!(r["network"]["angular_springs"].as_u64().unwrap() > 0);
    assert!(r["material"]["angular_constant"].as_f64().unwrap() > 0.0);
}

#[test]
fn random_networks_are_reproducible_from_the_seed() {
    let job = std::fs::read_to_string(example("sphere-random.json")).unwrap();
    let (_, a, _) = msm(&["run", "-q", "-"], Some(&job));
    let (_, b, _) = msm(&["run", "-q", "-"], Some(&job));
    assert_eq!(a["network"], b["network"]);
    assert_eq!(a["network"]["nodes"], 2000);
    let other = job.replace("\"seed\": 1", "\"seed\": 2");
    let (_, c, _) = msm(&["run", "-q", "-"], Some(&other));
    assert_ne!(a["network"]["mean_length"], c["network"]["mean_length"]);
}

const BAR: &str = r#"{"network": {"kind": "cubic", "spacing": 0.5},
  "shape": {"kind": "box", "size": [4, 1, 1]},
  "material": {"youngs_modulus": 250}, "scenes": [{"kind": "moduli"}]}"#;

fn refused(job: &str, extra: &[&str]) -> (String, String) {
    let mut args = vec!["run", "-q", "-"];
    args.extend_from_slice(extra);
    let (code, r, err) = msm(&args, Some(job));
    assert_eq!(code, 2, "expected refusal, got {code}: {err} {r}");
    let e = &r["error"];
    (
        e["field"].as_str().unwrap_or("").to_string(),
        e["message"].as_str().unwrap_or("").to_string(),
    )
}

#[test]
fn bad_jobs_are_refused_naming_the_field() {
    let cases: Vec<(String, &str, &str)> = vec![
        (
            BAR.replace("\"spacing\"", "\"spcing\""),
            "network.spcing",
            "unknown field",
        ),
        (BAR.replace("0.5", "-0.5"), "network.spacing", "positive"),
        (BAR.replace("0.5", "NaN"), "network.spacing", "JSON"),
        (BAR.replace("0.5", "0.3"), "network.spacing", "whole number"),
        (
            BAR.replace("moduli", "modulii"),
            "scenes[0].kind",
            "unknown kind",
        ),
        (
            BAR.replace("250", "1e999"),
            "material.youngs_modulus",
            "out of range",
        ),
        (
            BAR.replace("250}", "250, \"poisson_ratio\": 0.3}"),
            "material.poisson_ratio",
            "Cauchy",
        ),
        (
            BAR.replace("\"box\", \"size\": [4, 1, 1]", "\"disk\", \"radius\": 2"),
            "shape.kind",
            "3D",
        ),
        (
            BAR.replace(
                r#"{"kind": "cubic", "spacing": 0.5}"#,
                r#"{"kind": "random", "min_distance": 1.5, "max_distance": 1.2, "density": 1}"#,
            ),
            "network.max_distance",
            "exceed",
        ),
        (
            BAR.replace(
                r#"{"kind": "cubic", "spacing": 0.5}"#,
                r#"{"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "nodes": 100}"#,
            ),
            "network.nodes",
            "at most about",
        ),
        (
            BAR.replace("\"scenes\"", "\"scenez\""),
            "scenez",
            "unknown field",
        ),
        ("[1, 2]".to_string(), "job", "object"),
        ("{\"network\": ".to_string(), "network", "not valid JSON"),
        ("{\"network\"".to_string(), "body", "not valid JSON"),
    ];
    for (job, field, needle) in cases {
        let (f, m) = refused(&job, &[]);
        assert_eq!(f, field, "{job}: {m}");
        assert!(m.contains(needle), "{field}: {m}");
    }
}

#[test]
fn jobs_over_the_limits_are_refused_with_the_estimate() {
    let (code, r, _) = msm(&["run", "-q", "-", "--max-nodes", "20"], Some(BAR));
    assert_eq!(code, 2);
    assert_eq!(r["error"]["code"], "job_too_big");
    assert_eq!(r["error"]["estimate"], 32.0);
    assert_eq!(r["error"]["limit"], 20.0);
    // far too many nodes for the default limit: refused at once, nothing built
    let huge = BAR.replace("0.5", "0.001");
    let t = std::time::Instant::now();
    let (f, m) = refused(&huge, &[]);
    assert_eq!(f, "network");
    assert!(m.contains("nodes"), "{m}");
    assert!(t.elapsed().as_secs() < 5);
}

/// The report writer (`msm validate`) is the binary's own module behind the
/// feature `report`: with it, `msm validate` is there; without it
/// (`cargo test --no-default-features --test cli`), it refuses at once,
/// writes nothing and says how to build it.
#[test]
fn msm_validate_exists_exactly_with_the_report_feature() {
    if cfg!(feature = "report") {
        let (code, _, _) = msm(&["validate", "--help"], None);
        assert_eq!(code, 0);
        let out = Command::new(env!("CARGO_BIN_EXE_msm"))
            .args(["validate", "--help"])
            .output()
            .unwrap();
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(
            help.contains("--figures") && help.contains("validation.md"),
            "{help}"
        );
    } else {
        let dir = std::env::temp_dir().join(format!("msm-no-report-{}", std::process::id()));
        let (code, _, err) = msm(&["validate", "--out", dir.to_str().unwrap()], None);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("without the report writer") && err.contains("--features report"),
            "{err}"
        );
        assert!(!dir.exists(), "nothing written");
    }
}

#[test]
fn msm_run_fills_a_mesh_file_named_relative_to_the_job_file() {
    let dir = std::env::temp_dir().join(format!("msm-cli-mesh-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("parts")).unwrap();
    let fixture = format!(
        "{}/tests/data/meshes/sphere_binary.stl",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::copy(fixture, dir.join("parts/ball.stl")).unwrap();
    let job = dir.join("job.json");
    std::fs::write(
        &job,
        r#"{"network": {"kind": "cubic", "spacing": 0.5},
            "shape": {"kind": "mesh", "file": "parts/ball.stl", "scale": 1.5},
            "material": {"youngs_modulus": 1}, "scenes": [{"kind": "moduli"}]}"#,
    )
    .unwrap();
    let job = job.to_str().unwrap();
    let (code, out, err) = msm(&["run", job, "--quiet"], None);
    assert_eq!(code, 0, "{err}");
    let mesh = &out["mesh"];
    assert_eq!(mesh["format"], "stl", "{out}");
    assert_eq!(mesh["triangles"], 320);
    // trimesh's icosphere of radius 2, scaled 1.5: radius 3
    let volume = mesh["volume"].as_f64().unwrap();
    assert!(
        volume > 0.9 * 36.0 * std::f64::consts::PI && volume < 36.0 * std::f64::consts::PI,
        "{volume}"
    );
    assert!(out["network"]["nodes"].as_u64().unwrap() > 700, "{out}");
    assert_eq!(mesh["pieces"].as_array().unwrap().len(), 1);
    // over --max-triangles: refused, field shape
    let (code, out, err) = msm(&["run", job, "--quiet", "--max-triangles", "100"], None);
    assert_eq!(code, 2, "{out} {err}");
    assert!(
        err.contains("shape") && err.contains("over the limit of 100"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
