//! The `dynamic` scene through the library (`msm::job::admit`,
//! `msm::pipeline::run`): a plucked cantilever rings at the network's own
//! first mode and near beam theory, velocity Verlet conserves its modified
//! energy to round-off, Newmark conserves the physical energy, Rayleigh
//! damping takes what theory says from a mode, a pulse's front travels at
//! the bar speed, and the bad inputs are refused naming their field.

use msm::job::{admit, Limits};
use msm::{Control, Error};
use serde_json::{json, Value};

fn run(job: &Value) -> Result<Value, Error> {
    let plan = admit(&job.to_string(), &Limits::default())?;
    let r = msm::pipeline::run(&plan, &Control::silent(), &mut |_, _| {}, None)?;
    Ok(serde_json::to_value(&r).unwrap())
}

fn ok(job: &Value) -> Value {
    run(job).unwrap_or_else(|e| panic!("{e}: {job}"))
}

fn num(v: &Value, pointer: &str) -> f64 {
    let x = v
        .pointer(pointer)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no number at {pointer}: {v:.2000}"));
    assert!(x.is_finite(), "{pointer} = {x}");
    x
}

/// The refusal of a job: (field, message).
fn refused(job: &Value) -> (String, String) {
    let e = run(job).expect_err("refused");
    (e.field().unwrap_or_default().to_string(), e.to_string())
}

/// A node-centred s18 bar along x, E = 250, rho = 1.
fn bar(spacing: f64, size: [f64; 3], scenes: Value) -> Value {
    json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": spacing},
        "shape": {"kind": "box", "size": size},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": scenes,
    })
}

fn tip_release(force: f64) -> Value {
    json!([{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.25}}, "force": [0, force, 0]}])
}

#[test]
fn a_plucked_cantilever_rings_at_its_first_mode() {
    // first bending f ~ 0.0253 (period 40): 8 periods
    let r = ok(&bar(
        0.25,
        [10.0, 1.0, 1.0],
        json!([
            {"kind": "dynamic", "duration": 320.0, "release": tip_release(-0.5), "probes": [[10, 0.5, 0.5]]},
            {"kind": "modes", "count": 2}
        ]),
    ));
    let s = &r["scenes"][0];
    let f = &s["probes"][0]["frequency"];
    assert_eq!(f["component"], "y");
    assert_eq!(f["theory_mode"], "bending_y 1");
    let measured = num(f, "/measured");
    let mode = num(f, "/network_mode");
    // the network's own mode, from the modes scene beside it
    assert!((mode - num(&r, "/scenes/1/modes/0/frequency")).abs() < 1e-9 * mode);
    // the peak is read to a small fraction of the record's resolution
    // (1/320: 12% of f); the integrator's shift at half the limit is 1e-7
    assert!(num(f, "/cycles") > 7.0);
    let err = num(f, "/error_vs_network_mode");
    assert!(
        err.abs() < 1e-3,
        "measured {measured} against the mode {mode}: {err}"
    );
    assert!(num(f, "/integrator_shift").abs() < 1e-5);
    // the theory's error is the modes scene's (bending at 4 nodes across)
    let theory_err = num(f, "/error");
    let modes_err = num(&r, "/scenes/1/modes/0/error");
    assert!(
        (theory_err - modes_err).abs() < 2e-3,
        "{theory_err} vs {modes_err}"
    );
    // velocity Verlet: the modified energy to round-off, T + V to its
    // O((omega dt)^2) oscillation
    assert!(
        num(s, "/energy/conserved_drift") < 1e-11,
        "{}",
        s["energy"]["conserved_drift"]
    );
    assert!(num(s, "/energy/max_balance_error") < 1e-4);
    assert!((num(s, "/dt_fraction") - 0.5).abs() < 1e-12);
    assert_eq!(s["start"], "release");
}

#[test]
fn newmark_conserves_the_energy_of_linear_springs() {
    let r = ok(&json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5},
        "shape": {"kind": "box", "size": [8, 1, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "solver": {"method": "direct"},
        "scenes": [{"kind": "dynamic", "integrator": "newmark", "dt": 0.5, "steps": 400,
                    "release": tip_release(-0.5), "probes": [[8, 0.5, 0.5]]}],
    }));
    let s = &r["scenes"][0];
    // far above the explicit limit, and stable
    assert!(num(s, "/dt_fraction") > 10.0);
    assert!(
        num(s, "/energy/max_balance_error") < 1e-10,
        "{}",
        s["energy"]["max_balance_error"]
    );
    // average acceleration lowers a mode's frequency by its atan shift
    let f = &s["probes"][0]["frequency"];
    assert!(num(f, "/integrator_shift") < 0.0);
    let predicted = num(f, "/integrator_shift");
    let measured = num(f, "/error_vs_network_mode");
    assert!(
        (measured - predicted).abs() < 2e-3,
        "{measured} vs {predicted}"
    );
}

#[test]
fn rayleigh_damping_takes_what_theory_says_from_the_first_mode() {
    // mass-proportional damping, alpha = 2 zeta omega_1: the first mode's
    // amplitude decays as exp(-zeta omega_1 t). (Stiffness damping would
    // shorten verlet's limit by about 2 zeta(omega_max): newmark's case.)
    let (zeta, f1) = (0.02, 0.025_332_597);
    let alpha = 2.0 * zeta * 2.0 * std::f64::consts::PI * f1;
    let r = ok(&bar(
        0.25,
        [10.0, 1.0, 1.0],
        json!([{"kind": "dynamic", "duration": 320.0, "release": tip_release(-0.5),
                "damping": {"rayleigh": [alpha, 0]}, "probes": [[10, 0.5, 0.5]]}]),
    ));
    let s = &r["scenes"][0];
    let f1 = num(s, "/network_modes/0");
    let omega = 2.0 * std::f64::consts::PI * f1;
    let zeta = alpha / (2.0 * omega);
    let times: Vec<f64> = s["times"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    let uy: Vec<f64> = s["probes"][0]["displacement"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u[1].as_f64().unwrap())
        .collect();
    // the peaks of |u_y|
    let peaks: Vec<(f64, f64)> = (1..uy.len() - 1)
        .filter(|&i| uy[i].abs() >= uy[i - 1].abs() && uy[i].abs() > uy[i + 1].abs())
        .map(|i| (times[i], uy[i].abs().ln()))
        .collect();
    assert!(peaks.len() >= 12, "{}", peaks.len());
    // the least-squares slope of ln |u| at the peaks against time
    let n = peaks.len() as f64;
    let (mt, ml) = (
        peaks.iter().map(|p| p.0).sum::<f64>() / n,
        peaks.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = peaks.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum::<f64>()
        / peaks.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    let want = -zeta * omega;
    assert!(
        (slope / want - 1.0).abs() < 0.01,
        "decay {slope} against {want}"
    );
    // the energy balance holds with the dissipation counted
    assert!(num(s, "/energy/max_balance_error") < 1e-3);
    let d = s["energy"]["dissipated"].as_array().unwrap();
    assert!(d.last().unwrap().as_f64().unwrap() > 0.5 * num(s, "/energy/scale"));
}

#[test]
fn stiffness_damping_under_newmark_takes_its_ratio() {
    // zeta at the first mode by ratio (alpha and beta): newmark, whose
    // step the damping does not limit; the energy decays as exp(-2 zeta
    // omega t) once the higher modes, damped more, are gone
    let zeta = 0.02;
    let r = ok(&json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25},
        "shape": {"kind": "box", "size": [10, 1, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "solver": {"method": "direct"},
        "scenes": [{"kind": "dynamic", "integrator": "newmark", "dt": 0.2, "duration": 320.0,
                    "release": tip_release(-0.5), "damping": {"ratio": zeta}, "probes": [[10, 0.5, 0.5]]}],
    }));
    let s = &r["scenes"][0];
    let f1 = num(s, "/damping/at_frequency");
    assert!((f1 - num(s, "/network_modes/0")).abs() < 1e-12);
    let omega = 2.0 * std::f64::consts::PI * f1;
    assert!((num(s, "/damping/alpha") - zeta * omega).abs() < 1e-12);
    assert!((num(s, "/damping/beta") - zeta / omega).abs() < 1e-12);
    // T + V + D - W: exact for newmark up to the direct solve
    assert!(num(s, "/energy/max_balance_error") < 1e-9);
    let times: Vec<f64> = s["times"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    let e: Vec<f64> = (0..times.len())
        .map(|i| num(s, &format!("/energy/kinetic/{i}")) + num(s, &format!("/energy/elastic/{i}")))
        .collect();
    // mean energy over a period at two periods and at seven: ratio
    // exp(-2 zeta omega 5 T) (newmark's own shift of omega is 3e-5 here)
    let period = 1.0 / f1;
    let mean = |from: f64| {
        let v: Vec<f64> = (0..times.len())
            .filter(|&i| times[i] >= from && times[i] < from + period)
            .map(|i| e[i])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let measured = (mean(7.0 * period) / mean(2.0 * period)).ln() / (5.0 * period);
    let want = -2.0 * zeta * omega;
    assert!(
        (measured / want - 1.0).abs() < 0.01,
        "{measured} against {want}"
    );
}

#[test]
fn a_long_pulse_travels_at_the_bar_speed() {
    // a free bar pushed at x-min for 0.5 t0: its front passes four probes
    let r = ok(&bar(
        0.25,
        [10.0, 1.0, 1.0],
        json!([{"kind": "dynamic", "duration": 0.6, "supports": [],
                "loads": [{"load": {"region": {"plane": {"axis": "x", "side": "min", "depth": 0.25}}, "force": [1, 0, 0]}, "duration": 0.5}],
                "probes": [[2, 0.5, 0.5], [4, 0.5, 0.5], [6, 0.5, 0.5], [8, 0.5, 0.5]]}]),
    ));
    let w = &r["scenes"][0]["wave"];
    assert_eq!(w["polarisation"], "longitudinal");
    assert_eq!(w["applies"], "bar");
    // the thin node-centred bar is stiffer than its material (its axial
    // modes are, physics.md 4.7) and its front disperses: within 8%, and
    // below the P speed
    let (c, bar_c, p_c) = (
        num(w, "/measured"),
        num(w, "/bar_speed"),
        num(w, "/p_speed"),
    );
    assert!((c / bar_c - 1.0).abs() < 0.08, "{c} vs {bar_c}");
    assert!(c < p_c);
    // a free body's momentum: the pulse's impulse as the integrator
    // applies it, dt (F_0/2 + F_1 + ... + F_(k-1) + F_k/2) with F on for
    // t < 0.5 (the last step's half kick is the one the force ends in)
    let s = &r["scenes"][0];
    let dt = num(s, "/dt");
    let on = (0.5 / dt).ceil();
    let m = &s["momentum"];
    assert!(
        (num(m, "/linear_end/0") - dt * (on - 0.5)).abs() < 1e-12,
        "{m}"
    );
}

#[test]
fn bad_inputs_are_refused_naming_their_field() {
    let scene = |extra: Value| {
        let mut s = json!({"kind": "dynamic", "steps": 10, "probes": [[5, 0.5, 0.5]]});
        for (k, v) in extra.as_object().unwrap() {
            s[k] = v.clone();
        }
        bar(0.5, [10.0, 1.0, 1.0], json!([s]))
    };
    for (extra, field, says) in [
        (json!({"dt": 0}), "scenes[0].dt", ""),
        (json!({"dt": -1e-3}), "scenes[0].dt", ""),
        (json!({"dt": 1.0}), "scenes[0].dt", "stability limit"),
        (json!({"steps": 2_000_000}), "scenes[0].steps", "limit"),
        (
            json!({"steps": null, "duration": 1e9}),
            "scenes[0].duration",
            "--max-steps",
        ),
        (json!({"duration": 1.0}), "scenes[0].duration", "not both"),
        (
            json!({"steps": null}),
            "scenes[0].steps",
            "steps or duration",
        ),
        (
            json!({"damping": {"ratio": -0.1}}),
            "scenes[0].damping.ratio",
            "",
        ),
        (
            json!({"damping": {"rayleigh": [0, -1]}}),
            "scenes[0].damping.rayleigh[1]",
            "at least 0",
        ),
        (
            json!({"probes": [[20, 0.5, 0.5]]}),
            "scenes[0].probes[0]",
            "outside",
        ),
        (
            json!({"steps": 100000, "record_every": 1}),
            "scenes[0].record_every",
            "records",
        ),
        (json!({"integrator": "euler"}), "scenes[0].integrator", ""),
        (json!({"dt_fraction": 1.5}), "scenes[0].dt_fraction", ""),
        (json!({"frame_every": 0}), "scenes[0].frame_every", ""),
        (
            json!({"store_frames": true}),
            "scenes[0].store_frames",
            "frame_every",
        ),
        (
            json!({"frame_every": 1, "store_frames": true, "artifacts": ["vtu"], "steps": 5000}),
            "scenes[0].frame_every",
            "1000",
        ),
        (
            json!({"frame_every": 5, "store_frames": true, "artifacts": ["vtk"]}),
            "scenes[0].store_frames",
            "vtu",
        ),
    ] {
        let job = scene(extra.clone());
        let (f, m) = refused(&job);
        assert_eq!(f, field, "{extra}: {m}");
        assert!(m.contains(says), "{extra}: {m}");
    }
    // a density of zero
    let mut job = scene(json!({}));
    job["material"]["density"] = json!(0);
    let (f, _) = refused(&job);
    assert_eq!(f, "material.density");
}

/// Run a job with its artifacts into `dir` (emptied first).
fn run_into(job: &Value, dir: &std::path::Path) -> Value {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let plan = admit(&job.to_string(), &Limits::default()).unwrap();
    let r = msm::pipeline::run(&plan, &Control::silent(), &mut |_, _| {}, Some(dir)).unwrap();
    serde_json::to_value(&r).unwrap()
}

fn scratch(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name)
}

/// The npy array `name` of an npz file: (shape, little-endian bytes).
fn npy(path: &std::path::Path, name: &str) -> (Vec<usize>, Vec<u8>) {
    use std::io::Read;
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut bytes = Vec::new();
    zip.by_name(&format!("{name}.npy"))
        .unwrap()
        .read_to_end(&mut bytes)
        .unwrap();
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let head = String::from_utf8_lossy(&bytes[10..10 + len]).to_string();
    let shape = head
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let shape = shape
        .split(',')
        .filter(|x| !x.trim().is_empty())
        .map(|x| x.trim().parse().unwrap())
        .collect();
    (shape, bytes[10 + len..].to_vec())
}

#[test]
fn stored_frames_are_a_paraview_collection_and_a_numpy_series() {
    let dir = scratch("dynamic-frames");
    let r = run_into(
        &bar(
            0.5,
            [10.0, 1.0, 1.0],
            json!([{"kind": "dynamic", "steps": 200, "frame_every": 40, "store_frames": true,
                    "release": tip_release(-0.5), "artifacts": ["vtu", "npz"]}]),
        ),
        &dir,
    );
    let s = &r["scenes"][0];
    assert_eq!(s["frames"]["frames"], 6);
    assert_eq!(s["frames"]["stored"], 6);
    let names: Vec<&str> = r["artifacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    for k in 0..6 {
        assert!(
            names.contains(&format!("scene-0-frame-{k:05}.vtu").as_str()),
            "{names:?}"
        );
    }
    let pvd = std::fs::read_to_string(dir.join("scene-0-frames.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 6);
    assert!(pvd.contains("file=\"scene-0-frame-00005.vtu\""));
    // the series: times at 40 dt, the last frame the final state in f32
    let dt = num(s, "/dt");
    let (shape, time) = npy(&dir.join("scene-0-frames.npz"), "time");
    assert_eq!(shape, vec![6]);
    let t5 = f64::from_le_bytes(time[40..48].try_into().unwrap());
    assert!((t5 - 200.0 * dt).abs() < 1e-12 * t5);
    let (shape, frames) = npy(&dir.join("scene-0-frames.npz"), "displacements");
    let n = shape[1];
    assert_eq!(shape, vec![6, n, 3]);
    let (_, last) = npy(&dir.join("scene-0.npz"), "displacements");
    let first_frame_moves = (0..3 * n).any(|i| {
        let x = f32::from_le_bytes(frames[4 * i..4 * i + 4].try_into().unwrap());
        x != 0.0
    });
    assert!(first_frame_moves, "the release's displacement is frame 0");
    for i in 0..3 * n {
        let f = f32::from_le_bytes(frames[4 * (5 * 3 * n + i)..][..4].try_into().unwrap());
        let u = f64::from_le_bytes(last[8 * i..8 * i + 8].try_into().unwrap());
        assert_eq!(f, u as f32, "dof {i}");
    }
}

/// target/artifacts-venv (numpy, LAMMPS' Python module), made by
/// tests/common/venv as tests/artifacts/run makes it.
fn artifacts_python() -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = root.join("target/artifacts-venv");
    let ok = std::process::Command::new(root.join("tests/common/venv"))
        .arg(&venv)
        .arg(root.join("tests/artifacts/requirements.txt"))
        .arg(root.join("tests/artifacts/constraints.txt"))
        .status()
        .unwrap()
        .success();
    assert!(ok, "tests/common/venv failed");
    venv.join("bin/python")
}

#[test]
fn lammps_runs_the_same_simulation_from_the_deck() {
    // a clamped bar released from a tip load, with a pulse on its top face,
    // an initial spin of its free half and mass damping: 1000 steps of
    // exact springs in msm and in LAMMPS from the deck msm writes
    let dir = scratch("dynamic-lammps");
    let top = json!({"box": {"min": [8, 0, 0.6], "max": [10, 1, 1.1]}});
    let r = run_into(
        &bar(
            0.5,
            [10.0, 1.0, 1.0],
            json!([{"kind": "dynamic", "steps": 1000, "nonlinear": true,
                    "release": tip_release(-2.0),
                    "velocity": [{"region": {"box": {"min": [5, -1, -1], "max": [11, 2, 2]}}, "angular_velocity": [0.02, 0, 0]}],
                    "loads": [{"load": {"region": top, "force": [0, 0, -1]}, "duration": 2.0}],
                    "damping": {"rayleigh": [0.01, 0]},
                    "probes": [[10, 0.5, 0.5]], "artifacts": ["lammps", "npz"]}]),
        ),
        &dir,
    );
    let s = &r["scenes"][0];
    assert!(
        num(s, "/dt") * 1000.0 > 2.0,
        "the pulse ends inside the run"
    );
    for name in ["scene-0.in", "scene-0-start.lammps", "scene-0.lammps"] {
        assert!(dir.join(name).exists(), "{name}");
    }
    let out = std::process::Command::new(artifacts_python())
        .arg(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/artifacts/lammps_dynamic.py"),
        )
        .arg(&dir)
        .arg("0")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(stdout.trim().lines().last().unwrap()).unwrap();
    assert_eq!(v["steps"], 1000);
    assert!(num(&v, "/max_displacement") > 0.01, "{v}");
    // the same scheme on the same springs: the positions agree to round-off
    assert!(num(&v, "/relative_error") < 1e-8, "{v}");
}
