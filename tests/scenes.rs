//! The paper's experiments through `msm run`, with tolerances from the physics.

use std::process::Command;

use serde_json::{json, Value};

fn run(job: &Value, out: Option<&std::path::Path>) -> Value {
    let path = std::env::temp_dir().join(format!(
        "msm-scene-{}-{}.json",
        std::process::id(),
        rand_suffix(job)
    ));
    std::fs::write(&path, job.to_string()).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_msm"));
    cmd.args(["run", "-q", "--compact"]).arg(&path);
    if let Some(o) = out {
        cmd.arg("--out").arg(o);
    }
    let res = cmd.output().unwrap();
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stdout)
    );
    serde_json::from_slice(&res.stdout).unwrap()
}

/// `msm run` on a job it refuses (exit 2): the error body.
fn refused(job: Value) -> Value {
    let path = std::env::temp_dir().join(format!(
        "msm-refused-{}-{}.json",
        std::process::id(),
        rand_suffix(&job)
    ));
    std::fs::write(&path, job.to_string()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `msm run` on a job: its exit code and its output (the result or the error).
fn outcome(job: &Value) -> (Option<i32>, Value) {
    let path = std::env::temp_dir().join(format!(
        "msm-outcome-{}-{}.json",
        std::process::id(),
        rand_suffix(job)
    ));
    std::fs::write(&path, job.to_string()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q", "--compact"])
        .arg(&path)
        .output()
        .unwrap();
    (
        out.status.code(),
        serde_json::from_slice(&out.stdout).unwrap(),
    )
}

fn rand_suffix(v: &Value) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    v.to_string().hash(&mut h);
    h.finish()
}

fn uniaxial(connectivity: &str, placement: &str, a: f64) -> Value {
    let job = json!({
        "network": {"kind": "cubic", "connectivity": connectivity, "spacing": a, "placement": placement},
        "shape": {"kind": "box", "size": [8, 2, 2]},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "uniaxial"}]
    });
    run(&job, None)["scenes"][0].clone()
}

#[test]
fn cubic_lattices_give_their_closed_form_moduli_at_every_resolution() {
    // Element superposition represents the homogeneous uniaxial state exactly, so
    // E and nu match the closed forms to round-off; 0.5% is the issue's bound.
    for a in [0.5, 0.25] {
        let s = uniaxial("s18", "corner", a);
        let e = s["youngs_modulus"].as_f64().unwrap();
        assert!((e / (2.5 / a) - 1.0).abs() < 5e-3, "s18 a={a}: E = {e}");
        let nu = s["poisson_ratio"].as_f64().unwrap();
        assert!((nu / 0.25 - 1.0).abs() < 5e-3, "s18 a={a}: nu = {nu}");
        // s14 blocks carry three mechanisms (zero modes besides the rigid ones):
        // the direct factorisation meets a zero pivot and `auto` says so and
        // falls back to CG, whose minimum-norm equilibrium is the affine state
        let s = uniaxial("s14", "corner", a);
        assert_eq!(s["solver"]["method"], "cg");
        assert!(s["solver"]["note"].as_str().unwrap().contains("zero pivot"));
        let e = s["youngs_modulus"].as_f64().unwrap();
        assert!((e / (1.25 / a) - 1.0).abs() < 5e-3, "s14 a={a}: E = {e}");
        let nu = s["poisson_ratio"].as_f64().unwrap();
        assert!((nu / 0.25 - 1.0).abs() < 5e-3, "s14 a={a}: nu = {nu}");
        // the result states its own error against the closed form
        assert!(
            s["error"]["youngs_modulus_vs_closed_form"]
                .as_f64()
                .unwrap()
                .abs()
                < 5e-3
        );
    }
}

#[test]
fn node_centred_lattices_converge_to_the_closed_form_as_the_surface_layer_thins() {
    // Node-centred surface nodes miss springs: the surface layer is softer, so the
    // bar's E lies below 2.5 k/a by about the surface fraction (first order in a).
    let e1 = uniaxial("s18", "node_centered", 0.5)["error"]["youngs_modulus_vs_closed_form"]
        .as_f64()
        .unwrap();
    let e2 = uniaxial("s18", "node_centered", 0.25)["error"]["youngs_modulus_vs_closed_form"]
        .as_f64()
        .unwrap();
    assert!(e1 < 0.0 && e2 < 0.0, "{e1} {e2}");
    assert!(
        e2.abs() < 0.6 * e1.abs(),
        "error should roughly halve: {e1} -> {e2}"
    );
}

fn cantilever(a: f64) -> Value {
    let job = json!({
        "network": {"kind": "cubic", "spacing": a},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250},
        "scenes": [{"kind": "cantilever", "force": 0.1}]
    });
    run(&job, None)["scenes"][0].clone()
}

#[test]
fn small_load_cantilever_converges_toward_timoshenko() {
    let errs: Vec<f64> = [0.5, 0.25, 0.125]
        .iter()
        .map(|&a| {
            cantilever(a)["error"]["tip_vs_timoshenko"]
                .as_f64()
                .unwrap()
        })
        .collect();
    // at a = 0.5 (2 nodes across) the bar is 7.5% too soft; by a = 0.25 within 1%
    assert!(errs[0].abs() > 0.05, "{errs:?}");
    assert!(errs[1].abs() < 0.01 && errs[2].abs() < 0.01, "{errs:?}");
    // Euler-Bernoulli misses the shear deflection (about 5% at L/h = 4)
    let s = cantilever(0.25);
    let eb = s["error"]["tip_vs_euler_bernoulli"].as_f64().unwrap();
    assert!(eb > 0.04, "{eb}");
    // the profile starts at the frozen layer and ends at the loaded one
    let p = s["profile"].as_array().unwrap();
    assert_eq!(p.len(), 16);
    assert_eq!(p[0]["deflection"], 0.0);
    assert!((p.last().unwrap()["x"].as_f64().unwrap() - 3.75).abs() < 1e-12);
}

#[test]
fn large_load_cantilever_agrees_across_resolutions_and_writes_artifacts() {
    let dir = std::env::temp_dir().join(format!("msm-artifacts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let tips: Vec<f64> = [0.25, 0.125]
        .iter()
        .map(|&a| {
            let job = json!({
                "network": {"kind": "cubic", "spacing": a},
                "shape": {"kind": "box", "size": [4, 1, 1]},
                "material": {"youngs_modulus": 250},
                "scenes": [{"kind": "cantilever", "force": 4.1, "nonlinear": true}],
                "artifacts": ["summary", "vtk", "lammps", "json"]
            });
            let r = run(&job, Some(&dir));
            let s = &r["scenes"][0];
            assert!(s["nonlinear_solver"]["newton_iterations"].as_u64().unwrap() < 80);
            s["tip_deflection"].as_f64().unwrap()
        })
        .collect();
    // geometric stiffening: well short of the linear 3.6, and resolutions agree
    assert!(tips.iter().all(|t| *t < -2.0 && *t > -2.7), "{tips:?}");
    assert!((tips[0] / tips[1] - 1.0).abs() < 0.08, "{tips:?}");
    // artifacts of the last run
    let vtk = std::fs::read_to_string(dir.join("scene-0.vtk")).unwrap();
    assert!(vtk.starts_with("# vtk DataFile Version 3.0"));
    assert!(vtk.contains("POINTS 2048 double") && vtk.contains("VECTORS displacement double"));
    let lmp = std::fs::read_to_string(dir.join("scene-0.lammps")).unwrap();
    assert!(lmp.contains("2048 atoms") && lmp.contains("Bond Coeffs"));
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("scene-0.json")).unwrap()).unwrap();
    assert_eq!(j["positions"].as_array().unwrap().len(), 2048);
    assert_eq!(j["springs"]["rows"][0].as_array().unwrap().len(), 4);
    let csv = std::fs::read_to_string(dir.join("scene-0-profile.csv")).unwrap();
    assert!(csv.starts_with("x,deflection,euler_bernoulli,timoshenko"));
}

#[test]
fn scenes_sharing_constraints_share_a_factorisation() {
    let job = json!({
        "network": {"kind": "cubic", "spacing": 0.25},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250},
        "scenes": [{"kind": "cantilever", "force": 0.1}, {"kind": "cantilever", "force": 0.2}],
        "solver": {"method": "direct"}
    });
    let r = run(&job, None);
    assert_eq!(r["scenes"][0]["solver"]["reused"], false);
    assert_eq!(r["scenes"][1]["solver"]["reused"], true);
    let t0 = r["scenes"][0]["tip_deflection"].as_f64().unwrap();
    let t1 = r["scenes"][1]["tip_deflection"].as_f64().unwrap();
    assert!((t1 / t0 - 2.0).abs() < 1e-9);
}

fn homogenize(net: Value) -> Value {
    let job = json!({
        "network": net,
        "shape": {"kind": "box", "size": [6, 6, 6]},
        "material": {"spring_constant": 2.0},
        "scenes": [{"kind": "homogenize"}]
    });
    run(&job, None)["scenes"][0].clone()
}

#[test]
fn homogenize_returns_the_exact_lattice_tensor() {
    // a Bravais lattice does not relax: the exact tensor is the closed form
    let a = 0.5;
    let s = homogenize(json!({"kind": "cubic", "spacing": a}));
    let c = &s["elastic_tensor"];
    let k = 2.0;
    for i in 0..3 {
        for j in 0..6 {
            let want = if i == j {
                3.0 * k / a
            } else if j < 3 {
                k / a
            } else {
                0.0
            };
            let got = c[i][j].as_f64().unwrap();
            assert!(
                (got - want).abs() < 1e-8 * (3.0 * k / a),
                "C{i}{j} = {got}, want {want}"
            );
        }
        let shear = c[i + 3][i + 3].as_f64().unwrap();
        assert!((shear - k / a).abs() < 1e-8 * (k / a));
    }
    assert!((s["youngs_modulus"].as_f64().unwrap() - 2.5 * k / a).abs() < 1e-8);
    // s14 (three mechanisms the strains do not excite): E = 1.25 kappa/a
    let s = homogenize(json!({"kind": "cubic", "connectivity": "s14", "spacing": a}));
    assert!((s["youngs_modulus"].as_f64().unwrap() - 1.25 * k / a).abs() < 1e-8);
}

#[test]
fn homogenize_shows_eq20_overestimating_random_networks() {
    // non-affine relaxation softens disordered networks, more at low S
    let dense = homogenize(
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "density": 1.29, "seed": 2}),
    );
    let sparse = homogenize(
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.2, "density": 1.29, "seed": 2}),
    );
    let (ed, es) = (
        dense["error"]["youngs_modulus"].as_f64().unwrap(),
        sparse["error"]["youngs_modulus"].as_f64().unwrap(),
    );
    assert!(ed > 0.0 && es > ed, "{ed} {es}");
    // nu stays near the Cauchy 1/4 for the dense network and rises as S drops
    let nud = dense["poisson_ratio"].as_f64().unwrap();
    assert!((nud - 0.25).abs() < 0.01, "{nud}");
    assert!(sparse["poisson_ratio"].as_f64().unwrap() > nud);
    assert!(dense["isotropy_deviation"].as_f64().unwrap() < 0.02);
}

#[test]
fn kelvin_outer_condition_brings_the_point_force_field_closer_to_kelvin() {
    let dev = |outer: &str| {
        let job = json!({
            "network": {"kind": "cubic", "spacing": 0.25},
            "shape": {"kind": "sphere", "radius": 3},
            "material": {"youngs_modulus": 100},
            "scenes": [{"kind": "point_force", "outer": outer}]
        });
        let s = run(&job, None)["scenes"][0].clone();
        assert_eq!(s["samples"].as_array().unwrap().len(), 100);
        (
            s["deviation"]["strain_relative"].as_f64().unwrap(),
            s["deviation"]["stress_relative"].as_f64().unwrap(),
        )
    };
    let (fe, fs) = dev("fixed");
    let (ke, ks) = dev("kelvin");
    assert!(ke < fe && ks < fs, "fixed {fe} {fs}, kelvin {ke} {ks}");
    // the fields follow Kelvin's 1/r^2 within tens of percent on this coarse sphere
    assert!(fe < 0.6 && fs < 0.6, "{fe} {fs}");
}

fn drying(network: Value) -> Value {
    json!({
        "network": network,
        "shape": {"kind": "cylinder", "radius": 6, "height": 3},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "drying", "shrinkage": 0.05, "depth": 1.0, "steps": 4,
                    "threshold": 0.01, "threshold_spread": 0.2, "seed": 3}]
    })
}

#[test]
fn drying_cracks_follow_the_cubic_lattice_and_not_a_random_network() {
    let dir = std::env::temp_dir().join(format!("msm-drying-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cubic = drying(json!({"kind": "cubic", "spacing": 1.0}));
    let random = drying(
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
                               "density": 1.29, "seed": 7}),
    );
    let mut with_files = cubic.clone();
    with_files["artifacts"] = json!(["summary", "vtk"]);
    let c = run(&with_files, Some(&dir.join("cubic")))["scenes"][0].clone();
    // deterministic for a seed: the same job gives the same cracks (and
    // without files asked for, none is drawn)
    let again = run(&cubic, None)["scenes"][0].clone();
    assert!(c["top"] == again["top"], "the same crack measures");
    let per_step = |s: &Value| -> Vec<(Value, Value, Value)> {
        s["log"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    r["broken"].clone(),
                    r["relaxations"].clone(),
                    r["iterations"].clone(),
                )
            })
            .collect()
    };
    assert_eq!(per_step(&c), per_step(&again), "the same breaks per step");
    let r = run(&random, Some(&dir.join("random")))["scenes"][0].clone();
    for (s, name) in [(&c, "cubic"), (&r, "random")] {
        let broken = s["broken_springs"].as_u64().unwrap();
        assert!(broken > 20, "cracks formed: {broken}");
        // the list of breaks is an artifact only, not in the result
        assert!(s.get("broken").is_none());
        assert!(s["top"]["broken"].as_u64().unwrap() > 10);
        assert!(s["top"]["crack_length_per_area"].as_f64().unwrap() > 0.0);
        let csv = std::fs::read_to_string(dir.join(name).join("scene-0-broken.csv")).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some("spring,i,j,step,load,time,strain,threshold,avalanche")
        );
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len() as u64, broken);
        // every spring broke at its threshold at a load event, above it in an
        // avalanche, in order of load
        for (k, b) in rows.iter().enumerate() {
            let (e, t) = (b[6], b[7]);
            if b[8] == 1.0 {
                assert!(e > t);
            } else {
                assert!((e - t).abs() < 1e-9 * t, "{e} {t}");
            }
            assert!((b[5] - b[4] / 4.0).abs() < 1e-12, "time = load / steps");
            assert!(k == 0 || b[4] >= rows[k - 1][4], "in order of load");
        }
        // no crack before the film theory's onset time, within the rim's effect
        // and a random network's spread (onset / film time over seeds 1-8 of
        // this job: 1.15-1.50, mean 1.28; the generator before gave 0.86-1.60)
        let onset = s["onset"]["measured_time"].as_f64().unwrap();
        let film = s["onset"]["film_time"].as_f64().unwrap();
        assert!(onset > 0.5 * film && onset < 1.75 * film, "{onset} {film}");
        assert!(s["solver"]["max_relative_residual"].as_f64().unwrap() <= 1e-9);
        assert_eq!(s["log"].as_array().unwrap().len(), 4);
    }
    let (ac, ar) = (
        c["top"]["anisotropy_index"].as_f64().unwrap(),
        r["top"]["anisotropy_index"].as_f64().unwrap(),
    );
    assert!(
        ac > 0.8 && ar < 0.25 && ac > 4.0 * ar,
        "cubic {ac}, random {ar}"
    );
    // artifacts: the top view, the cracked network
    let svg = std::fs::read_to_string(dir.join("cubic").join("scene-0-top.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<line"));
    let vtk = std::fs::read_to_string(dir.join("cubic").join("scene-0.vtk")).unwrap();
    assert!(vtk.contains("LINES"));
}

/// The fast path (`path: fast`: a break relaxes its neighbourhood) against
/// the exact one (each break re-solves the whole network) on cylinders small
/// enough for both: the crack statistics, over three threshold seeds, within
/// 5%, and the onset (the first break, from whole solves on both paths) the
/// same. One seed's crack length differs by up to 15% at this size (900
/// breaks), in both directions: the seeds average it out.
#[test]
fn the_fast_drying_path_agrees_with_the_exact_one() {
    for network in [
        json!({"kind": "cubic", "spacing": 1.0}),
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
               "density": 1.29, "seed": 7}),
    ] {
        let mut sums = [[0.0; 3]; 2];
        for seed in 1..=3 {
            let mut onset = [0.0; 2];
            for (k, path) in ["exact", "fast"].into_iter().enumerate() {
                let job = json!({
                    "network": network,
                    "shape": {"kind": "cylinder", "radius": 8, "height": 4},
                    "material": {"spring_constant": 1.0},
                    "scenes": [{"kind": "drying", "shrinkage": 0.05, "depth": 1.5,
                                "steps": 10, "threshold": 0.01, "threshold_spread": 0.2,
                                "seed": seed, "path": path}]
                });
                let s = run(&job, None)["scenes"][0].clone();
                assert_eq!(s["solver"]["path"], path);
                let top = &s["top"];
                for (m, v) in [
                    s["broken_springs"].as_f64().unwrap(),
                    top["crack_length_per_area"].as_f64().unwrap(),
                    top["fragments"].as_f64().unwrap(),
                ]
                .into_iter()
                .enumerate()
                {
                    sums[k][m] += v;
                }
                onset[k] = s["onset"]["measured_time"].as_f64().unwrap();
            }
            assert!(
                (onset[1] / onset[0] - 1.0).abs() < 1e-6,
                "{network} seed {seed}: onset {onset:?}"
            );
        }
        for (m, name) in ["broken", "crack length per area", "fragments"]
            .iter()
            .enumerate()
        {
            let (exact, fast) = (sums[0][m], sums[1][m]);
            assert!(
                (fast / exact - 1.0).abs() < 0.05,
                "{network}: {name} exact {exact} fast {fast}"
            );
        }
    }
}

#[test]
fn homogenized_calibration_gives_the_bulk_material_its_target() {
    // lattices: the closed form, E = 2.5 k / a (s18), 1.25 kappa / a (s14);
    // a periodic cell of the lattice (homogenize) measures the material
    for (connectivity, per_k) in [("s18", 2.5), ("s14", 1.25)] {
        let job = json!({
            "network": {"kind": "cubic", "connectivity": connectivity, "spacing": 0.5},
            "shape": {"kind": "box", "size": [4, 1, 1]},
            "material": {"youngs_modulus": 250, "calibration": "homogenized"},
            "scenes": [{"kind": "homogenize"}]
        });
        let r = run(&job, None);
        let m = &r["material"];
        let k = m["spring_constant"].as_f64().unwrap();
        assert!((k - 250.0 * 0.5 / per_k).abs() < 1e-9 * k, "{m}");
        let e = r["scenes"][0]["youngs_modulus"].as_f64().unwrap();
        assert!((e / 250.0 - 1.0).abs() < 1e-6, "{connectivity}: E = {e}");
        let c = &m["calibration"];
        assert_eq!(c["source"], "closed_form", "{m}");
        assert!((c["bulk_poisson_ratio"].as_f64().unwrap() - 0.25).abs() < 1e-12);
        // Eq. 20 counts the springs missing at the surface: a stiffer k
        assert!(c["eq20_spring_constant"].as_f64().unwrap() > 1.1 * k, "{m}");
    }
    // element superposition weakens its surface springs so that Eq. 20 gives
    // the bulk k: the two calibrations agree
    let job = json!({
        "network": {"kind": "cubic", "spacing": 0.5, "placement": "corner"},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250, "calibration": "homogenized"},
        "scenes": []
    });
    let m = run(&job, None)["material"].clone();
    let (k, eq20) = (
        m["spring_constant"].as_f64().unwrap(),
        m["calibration"]["eq20_spring_constant"].as_f64().unwrap(),
    );
    assert!((k - 50.0).abs() < 1e-9 && (eq20 - k).abs() < 1e-9, "{m}");
    // the triangular lattice: E2 = 2 k / sqrt3
    let job = json!({
        "network": {"kind": "triangular", "spacing": 1},
        "shape": {"kind": "rectangle", "size": [8, 4]},
        "material": {"youngs_modulus": 2, "calibration": "homogenized"},
        "scenes": []
    });
    let k = run(&job, None)["material"]["spring_constant"]
        .as_f64()
        .unwrap();
    assert!((k - 3f64.sqrt()).abs() < 1e-9, "{k}");
    // a given k is reported as given
    let mut given = job.clone();
    given["material"] = json!({"spring_constant": 1});
    assert_eq!(
        run(&given, None)["material"]["calibration"]["method"],
        "given"
    );
    // a random network (set A): periodic cells of other seeds; a homogenize
    // scene on the network's own seed checks the material
    let job = json!({
        "network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
                    "density": 1.29, "seed": 7},
        "shape": {"kind": "box", "size": [8, 8, 8]},
        "material": {"youngs_modulus": 100, "calibration": "homogenized"},
        "scenes": [{"kind": "homogenize"}]
    });
    let r = run(&job, None);
    let c = &r["material"]["calibration"];
    assert_eq!(c["source"], "periodic_cells", "{c}");
    let seeds: Vec<u64> = c["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, [8, 9, 10, 11], "{c}");
    let uncertainty = c["relative_uncertainty"].as_f64().unwrap();
    assert!(uncertainty > 0.0 && uncertainty < 0.01, "{c}");
    let e = r["scenes"][0]["youngs_modulus"].as_f64().unwrap();
    assert!((e / 100.0 - 1.0).abs() < 0.01, "fresh seed: E = {e}");
    // Eq. 20 on the 8^3 block would make the material 15% stiff
    let eq20 = c["eq20_spring_constant"].as_f64().unwrap();
    let k = r["material"]["spring_constant"].as_f64().unwrap();
    assert!(eq20 > 1.1 * k, "{eq20} against {k}");
}

#[test]
fn homogenized_calibration_refuses_what_it_cannot_calibrate() {
    let e = refused(json!({"network": {"kind": "cubic", "spacing": 1},
        "shape": {"kind": "box", "size": [4, 2, 2]},
        "material": {"spring_constant": 1, "calibration": "homogenized"}, "scenes": []}));
    assert_eq!(e["error"]["field"], "material.calibration", "{e}");
    // a given beta cannot be scaled with k to the target
    let e = refused(
        json!({"network": {"kind": "triangular", "spacing": 1, "angular": 0.5},
        "shape": {"kind": "rectangle", "size": [6, 4]},
        "material": {"youngs_modulus": 1, "calibration": "homogenized"},
        "scenes": []}),
    );
    assert_eq!(e["error"]["field"], "material.calibration", "{e}");
    let e = refused(
        json!({"network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.6, "density": 0.8},
        "shape": {"kind": "rectangle", "size": [20, 10]},
        "material": {"youngs_modulus": 1, "calibration": "homogenized"},
        "scenes": []}),
    );
    assert_eq!(e["error"]["field"], "material.calibration", "{e}");
}

/// A 2D job: `network` in `shape`, with `material` and `scenes`.
fn sheet(network: Value, shape: Value, material: Value, scenes: Value) -> Value {
    run(
        &json!({"network": network, "shape": shape, "material": material, "scenes": scenes}),
        None,
    )
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn homogenized_triangular_lattice_is_the_closed_form() {
    let k = 1.7;
    let r = sheet(
        json!({"kind": "triangular", "spacing": 0.5}),
        json!({"kind": "rectangle", "size": [6, 4]}),
        json!({"spring_constant": k}),
        json!([{"kind": "homogenize"}]),
    );
    let h = &r["scenes"][0];
    let e2 = 2.0 * k / 3f64.sqrt();
    assert!((num(&h["poisson_ratio"]) - 1.0 / 3.0).abs() < 1e-9, "{h}");
    assert!((num(&h["youngs_modulus"]) / e2 - 1.0).abs() < 1e-9, "{h}");
    assert!(num(&h["isotropy_deviation"]) < 1e-9, "{h}");
    assert_eq!(h["cell"]["sides"].as_array().unwrap().len(), 2, "{h}");
}

/// The Kirkwood constant: with beta_p given, the periodic cell's exact
/// Poisson ratio is the paper's printed (1 - x)/(3 + x), x = 3 beta_p /
/// (2 k a^2), and "auto" reaches any target at or below 1/3 exactly.
#[test]
fn kirkwood_angular_springs_give_the_printed_poisson_ratio_exactly() {
    let (k, a) = (2.0, 0.5);
    for beta_p in [0.05, 0.2, 0.6] {
        let r = sheet(
            json!({"kind": "triangular", "spacing": a, "angular": beta_p}),
            json!({"kind": "rectangle", "size": [6, 4]}),
            json!({"spring_constant": k}),
            json!([{"kind": "homogenize", "cells": 5}]),
        );
        let h = &r["scenes"][0];
        let x = 3.0 * beta_p / (2.0 * k * a * a);
        let nu = (1.0 - x) / (3.0 + x);
        assert!(
            (num(&h["poisson_ratio"]) - nu).abs() < 1e-9,
            "{beta_p}: {h}"
        );
        assert!((num(&h["bulk_modulus"]) / (3f64.sqrt() * k / 2.0) - 1.0).abs() < 1e-9);
    }
    for nu in [0.0, 0.1, 0.2, 0.3] {
        for calibration in ["homogenized", "eq20"] {
            let r = sheet(
                json!({"kind": "triangular", "spacing": 0.5, "angular": "auto"}),
                json!({"kind": "disk", "radius": 5}),
                json!({"youngs_modulus": 40, "poisson_ratio": nu, "calibration": calibration}),
                json!([{"kind": "homogenize"}]),
            );
            let h = &r["scenes"][0];
            assert!(
                (num(&h["poisson_ratio"]) - nu).abs() < 1e-6,
                "{nu} {calibration}: {h}"
            );
            if calibration == "homogenized" {
                assert!(
                    (num(&h["youngs_modulus"]) / 40.0 - 1.0).abs() < 1e-6,
                    "{nu}: {h}"
                );
                assert_eq!(r["material"]["theory"]["source"], "homogenized");
            } else {
                // Eq. 20 on the disk counts its missing surface bonds and angles:
                // the bulk comes out stiffer than the target
                assert!(num(&h["youngs_modulus"]) > 40.0, "{nu}: {h}");
            }
        }
    }
}

#[test]
fn uniaxial_strips_measure_the_2d_poisson_ratio() {
    let strip = json!({"kind": "rectangle", "size": [60, 20]});
    for nu in [0.0, 0.1, 0.2, 1.0 / 3.0] {
        let net = if nu < 0.3 {
            json!({"kind": "triangular", "spacing": 1, "angular": "auto"})
        } else {
            json!({"kind": "triangular", "spacing": 1})
        };
        let r = sheet(
            net,
            strip.clone(),
            json!({"youngs_modulus": 10, "poisson_ratio": nu, "calibration": "homogenized"}),
            json!([{"kind": "uniaxial"}]),
        );
        for u in r["scenes"].as_array().unwrap() {
            // within 3% (against nu = 0: within 0.003)
            let measured = num(&u["poisson_ratio"]);
            assert!((measured - nu).abs() < 0.03 * nu.max(0.1), "{nu}: {u}");
            assert!(
                num(&u["error"]["youngs_modulus_vs_material"]).abs() < 0.05,
                "{u}"
            );
            assert_eq!(u["poisson_ratios"].as_array().unwrap().len(), 1);
            assert!(num(&u["solver"]["relative_residual"]) < 1e-9);
        }
    }
    // a 2D random network (RSA of disks), against its own Eq. 20 in 2D
    let r = sheet(
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 2.0, "density": 0.9, "seed": 3}),
        strip,
        json!({"youngs_modulus": 10}),
        json!([{"kind": "uniaxial"}, {"kind": "homogenize", "size": 30}]),
    );
    assert_eq!(r["network"]["dimension"], 2);
    let (u, h) = (&r["scenes"][0], &r["scenes"][1]);
    // S near 10: the nodes relax, E below Eq. 20 and nu above 1/3, in the
    // strip as in the periodic cell (measured: 9.08 and 0.351 against 9.66
    // and 0.346)
    let (eu, eh) = (num(&u["youngs_modulus"]), num(&h["youngs_modulus"]));
    assert!(
        eu < 10.0 && eh < 10.0 && (eu / eh - 1.0).abs() < 0.08,
        "{eu} {eh}"
    );
    let (nu_u, nu_h) = (num(&u["poisson_ratio"]), num(&h["poisson_ratio"]));
    assert!(
        nu_h > 1.0 / 3.0 && (nu_u / nu_h - 1.0).abs() < 0.03,
        "{nu_u} {nu_h}"
    );
}

#[test]
fn sheet_cantilevers_with_angular_springs_agree_across_solvers_and_converge_at_the_papers_load() {
    let mut tips: Vec<(String, f64, f64, f64)> = Vec::new();
    for method in ["direct", "cg", "multigrid"] {
        let r = run(
            &json!({"network": {"kind": "triangular", "spacing": 0.125, "angular": "auto"},
                "shape": {"kind": "rectangle", "size": [4, 0.9742785792574935]},
                "material": {"youngs_modulus": 250, "poisson_ratio": 0.2, "calibration": "homogenized"},
                "solver": {"method": method, "tolerance": 1e-12},
                "scenes": [{"kind": "cantilever", "force": 0.1},
                           {"kind": "cantilever", "force": 4.1, "nonlinear": true},
                           {"kind": "uniaxial"}]}),
            None,
        );
        let (lin, big, uni) = (&r["scenes"][0], &r["scenes"][1], &r["scenes"][2]);
        assert_eq!(lin["convention"], "plane_stress", "{lin}");
        // the sheet's rows fill its height: beam theory within 10%
        assert!(num(&lin["error"]["tip_vs_timoshenko"]).abs() < 0.1, "{lin}");
        let nl = &big["nonlinear_solver"];
        assert!(num(&nl["relative_residual"]) < 1e-8, "{big}");
        // large rotation: the tip falls short of the linear 41x
        let (t_lin, t_big) = (num(&lin["tip_deflection"]), num(&big["tip_deflection"]));
        assert!(
            t_big < 0.0 && t_big.abs() < 41.0 * t_lin.abs() * 0.8,
            "{t_lin} {t_big}"
        );
        tips.push((method.into(), t_lin, t_big, num(&uni["youngs_modulus"])));
    }
    let (_, l0, b0, e0) = tips[0].clone();
    for (m, l, b, e) in &tips[1..] {
        for (x, y) in [(l, l0), (b, b0), (e, e0)] {
            assert!((x / y - 1.0).abs() < 1e-6, "{m}: {x} vs {y}");
        }
    }
}

#[test]
fn sheets_refuse_what_a_plane_cannot_do() {
    let base = json!({"network": {"kind": "triangular", "spacing": 1},
        "shape": {"kind": "rectangle", "size": [20, 6]},
        "material": {"spring_constant": 1}, "scenes": []});
    for (scene, field) in [
        (json!({"kind": "uniaxial", "axis": "z"}), "scenes[0].axis"),
        (
            json!({"kind": "cantilever", "direction": "-z"}),
            "scenes[0].direction",
        ),
        (json!({"kind": "drying"}), "scenes[0].kind"),
    ] {
        let mut job = base.clone();
        job["scenes"] = json!([scene]);
        let e = refused(job);
        assert_eq!(e["error"]["field"], field, "{e}");
    }
    let mut job = base.clone();
    job["shape"] = json!({"kind": "disk", "radius": 5});
    job["scenes"] = json!([{"kind": "uniaxial"}]);
    assert_eq!(refused(job)["error"]["field"], "scenes[0].kind");
    let e = refused(
        json!({"network": {"kind": "random", "min_distance": 1, "max_distance": 1.6, "density": 1.0},
        "shape": {"kind": "rectangle", "size": [40, 20]},
        "material": {"spring_constant": 1}, "scenes": []}),
    );
    assert_eq!(e["error"]["field"], "network.density", "{e}");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("jamming"),
        "{e}"
    );
    // no error model was measured in 2D; each cell takes its own size field
    let e = refused(
        json!({"network": {"kind": "random", "min_distance": 0.87, "max_distance": 1.63, "density": "auto"},
        "shape": {"kind": "rectangle", "size": [20, 10]}, "material": {"youngs_modulus": 1},
        "accuracy": {"relative_error": 0.05}, "scenes": [{"kind": "moduli"}]}),
    );
    assert_eq!(e["error"]["field"], "accuracy", "{e}");
    let mut job = base.clone();
    job["scenes"] = json!([{"kind": "homogenize", "size": 5}]);
    assert_eq!(refused(job)["error"]["field"], "scenes[0].size");
    let e = refused(
        json!({"network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.6, "density": 0.8},
        "shape": {"kind": "rectangle", "size": [20, 10]}, "material": {"youngs_modulus": 1},
        "scenes": [{"kind": "homogenize", "cells": 5}]}),
    );
    assert_eq!(e["error"]["field"], "scenes[0].cells", "{e}");
}

#[test]
fn surface_correction_makes_node_centred_lattices_exact_in_uniaxial_stress() {
    // physics.md 3.6: the face and edge factors make the homogeneous state an
    // exact equilibrium with the exact stress, so E and nu are the target's at
    // every resolution (Eq. 20 on the same blocks: +29.6%, +12.3%, +5.7%)
    let uni = |connectivity: &str, a: f64, surface: &str, shape: Value, axis: &str| {
        let job = json!({
            "network": {"kind": "cubic", "connectivity": connectivity, "spacing": a,
                        "surface": surface},
            "shape": shape,
            "material": {"youngs_modulus": 250},
            "scenes": [{"kind": "uniaxial", "axis": axis}]
        });
        run(&job, None)
    };
    let block = json!({"kind": "box", "size": [12, 3, 3]});
    for a in [1.0, 0.5, 0.25] {
        let r = uni("s18", a, "corrected", block.clone(), "x");
        let s = &r["scenes"][0];
        let e = s["youngs_modulus"].as_f64().unwrap();
        let nu = s["poisson_ratio"].as_f64().unwrap();
        assert!((e / 250.0 - 1.0).abs() < 5e-4, "a={a}: E = {e}");
        assert!((nu / 0.25 - 1.0).abs() < 2e-3, "a={a}: nu = {nu}");
        // the scene compares with the material the network stands for
        assert_eq!(s["material"]["source"], "closed_form");
        let err = s["error"]["youngs_modulus_vs_material"].as_f64().unwrap();
        assert!(err.abs() < 5e-4, "{err}");
        let m = &r["material"];
        assert_eq!(m["surface"]["method"], "lattice_faces", "{m}");
        assert_eq!(m["calibration"]["source"], "bulk", "{m}");
        // k is the bulk's: E = 2.5 k / a
        let k = m["spring_constant"].as_f64().unwrap();
        assert!((k - 100.0 * a).abs() < 1e-9 * k, "{k}");
    }
    let plain = uni("s18", 0.5, "none", block.clone(), "x")["scenes"][0]["youngs_modulus"]
        .as_f64()
        .unwrap();
    assert!(plain > 1.1 * 250.0, "{plain}");
    // s14: corrected in E (its mechanisms leave nu undetermined)
    let e = uni("s14", 0.5, "corrected", block, "x")["scenes"][0]["youngs_modulus"]
        .as_f64()
        .unwrap();
    assert!((e / 250.0 - 1.0).abs() < 0.02, "s14: E = {e}");
    // a cylinder's staircase surface: the same rule
    let cylinder = json!({"kind": "cylinder", "radius": 1.5, "height": 12});
    let e = |surface: &str| {
        uni("s18", 0.5, surface, cylinder.clone(), "z")["scenes"][0]["youngs_modulus"]
            .as_f64()
            .unwrap()
    };
    let (corrected, none) = (e("corrected"), e("none"));
    assert!((corrected / 250.0 - 1.0).abs() < 0.02, "{corrected}");
    assert!(none > 1.1 * 250.0, "{none}");
}

#[test]
fn an_ensemble_reports_every_number_over_its_seeds() {
    let job = json!({
        "network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
                    "density": 1.29, "seeds": [3, 4, 5], "prune_floppy": true},
        "shape": {"kind": "box", "size": [12, 3, 3]},
        "material": {"youngs_modulus": 100},
        "scenes": [{"kind": "cantilever", "samples": 8}, {"kind": "moduli"},
                   {"kind": "homogenize", "size": 6}]
    });
    let r = run(&job, None);
    let e = &r["ensemble"];
    assert_eq!(e["seeds"], json!([3, 4, 5]));
    // the main result is the first member's
    let single = {
        let mut j = job.clone();
        j["network"].as_object_mut().unwrap().remove("seeds");
        j["network"]["seed"] = json!(3);
        run(&j, None)
    };
    assert_eq!(
        r["scenes"][0]["tip_deflection"],
        single["scenes"][0]["tip_deflection"]
    );
    let tip = &e["scenes"][0]["tip_deflection"];
    let values: Vec<f64> = tip["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(values.len(), 3);
    assert_eq!(
        values[0],
        single["scenes"][0]["tip_deflection"].as_f64().unwrap()
    );
    let mean = values.iter().sum::<f64>() / 3.0;
    let std = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    assert!((tip["mean"].as_f64().unwrap() - mean).abs() < 1e-15);
    assert!((tip["std"].as_f64().unwrap() - std).abs() < 1e-15);
    assert!(std > 0.0, "the seeds make different networks");
    let ci = tip["ci95"].as_array().unwrap();
    let half = 4.303 * std / 3f64.sqrt();
    assert!(
        (ci[1].as_f64().unwrap() - mean - half).abs() < 1e-12,
        "{tip}"
    );
    // the profile is a band, point by point
    let band = e["scenes"][0]["profile"].as_array().unwrap();
    assert_eq!(band.len(), 8);
    assert!(band[7]["deflection"]["std"].as_f64().unwrap() > 0.0);
    // each member's periodic cell has the member's seed
    let cell = &e["scenes"][2]["youngs_modulus"];
    assert!(cell["std"].as_f64().unwrap() > 0.0, "{cell}");
    // what all members share stays as it is
    assert_eq!(e["scenes"][0]["nonlinear"], false);
    assert!(e["network"]["nodes"]["mean"].as_f64().unwrap() > 100.0);
}

#[test]
fn point_force_compares_with_kelvin_through_the_same_smoothing() {
    // physics.md 4.2: the h-sphere's least squares and Hardy average smooth
    // Kelvin's 1/r^2 field; Kelvin put through the same estimators is what an
    // exact network would read, and the lattice calibrated for its bulk
    // follows it within 10% (Kelvin's point values: the smoothing adds more);
    // the paper's sphere, whose window keeps the h-sphere off the loaded node
    let job = json!({
        "network": {"kind": "cubic", "spacing": 0.25},
        "shape": {"kind": "sphere", "radius": 5},
        "material": {"youngs_modulus": 100, "calibration": "homogenized"},
        "scenes": [{"kind": "point_force", "outer": "kelvin"}]
    });
    let s = run(&job, None)["scenes"][0].clone();
    let smoothed = s["deviation_smoothed"]["strain_relative"].as_f64().unwrap();
    let pointwise = s["deviation"]["strain_relative"].as_f64().unwrap();
    assert!(smoothed < 0.10, "{smoothed}");
    assert!(smoothed < pointwise, "{smoothed} {pointwise}");
    assert!(s["deviation_smoothed"]["stress_relative"].as_f64().unwrap() < 0.10);
}

#[test]
fn an_accuracy_target_picks_the_coarsest_lattice_that_meets_it() {
    let job = json!({
        "network": {"kind": "cubic", "spacing": "auto"},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250},
        "accuracy": {"relative_error": 0.02},
        "scenes": [{"kind": "cantilever"}]
    });
    let r = run(&job, None);
    let acc = &r["accuracy"];
    let a = acc["spacing"].as_f64().unwrap();
    let predicted = acc["predicted"][0]["relative_error"].as_f64().unwrap();
    assert!(predicted <= 0.02, "{acc}");
    // the job is echoed as written; the network is the chosen one
    let err = r["scenes"][0]["error"]["tip_vs_timoshenko"]
        .as_f64()
        .unwrap();
    assert!(err.abs() <= 0.02, "a = {a}: {err}");
    // the next coarser spacing the box allows would not meet the model
    assert!(a < 1.0 / 3.0 + 1e-12, "{acc}");
    // a target the model cannot reach within the limits says the best it can
    let mut hard = job.clone();
    hard["accuracy"]["relative_error"] = json!(1e-9);
    let e = refused(hard);
    assert_eq!(e["error"]["code"], "job_too_big", "{e}");
    assert_eq!(e["error"]["field"], "accuracy.relative_error", "{e}");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("at best"),
        "{e}"
    );
    // "auto" and accuracy go together; the model covers what it measured
    let mut no_target = job.clone();
    no_target.as_object_mut().unwrap().remove("accuracy");
    assert_eq!(refused(no_target)["error"]["field"], "network.spacing");
    let mut fixed = job.clone();
    fixed["network"]["spacing"] = json!(0.25);
    assert_eq!(refused(fixed)["error"]["field"], "accuracy");
    let mut s14 = job.clone();
    s14["network"]["connectivity"] = json!("s14");
    let e = refused(s14);
    assert_eq!(e["error"]["field"], "accuracy", "{e}");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("s14"),
        "{e}"
    );
}

#[test]
fn ensembles_and_corrected_surfaces_refuse_what_they_cannot_do() {
    let random = |network: Value| {
        json!({"network": network, "shape": {"kind": "box", "size": [8, 4, 4]},
               "material": {"youngs_modulus": 100}, "scenes": []})
    };
    let base = json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "density": 1.29});
    let with = |k: &str, v: Value| {
        let mut n = base.clone();
        n[k] = v;
        n
    };
    let e = refused(random(with("seeds", json!([1, 2, 1]))));
    assert_eq!(e["error"]["field"], "network.seeds[2]", "{e}");
    let mut both = with("seeds", json!([1, 2]));
    both["seed"] = json!(5);
    assert_eq!(refused(random(both))["error"]["field"], "network.seeds");
    let e = refused(random(with("seeds", json!((0..40).collect::<Vec<u64>>()))));
    assert_eq!(e["error"]["code"], "job_too_big", "{e}");
    assert_eq!(e["error"]["field"], "network.seeds", "{e}");
    assert_eq!(
        refused(random(with("seeds", json!([1]))))["error"]["field"],
        "network.seeds"
    );
    // the error model measured set A's statistics (in node spacings) only
    let e = refused(json!({
        "network": {"kind": "random", "min_distance": 0.5, "max_distance": 1.0,
                    "density": "auto", "surface": "corrected"},
        "shape": {"kind": "box", "size": [12, 3, 3]},
        "material": {"youngs_modulus": 100, "calibration": "homogenized"},
        "accuracy": {"relative_error": 0.05},
        "scenes": [{"kind": "uniaxial"}]}));
    assert_eq!(e["error"]["field"], "accuracy", "{e}");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("set A"),
        "{e}"
    );
    let e = refused(json!({
        "network": {"kind": "cubic", "spacing": 0.5, "placement": "corner", "surface": "corrected"},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250}, "scenes": []}));
    assert_eq!(e["error"]["field"], "network.surface", "{e}");
}

#[test]
fn corrected_random_blocks_meet_their_target_from_six_node_spacings_wide() {
    // physics.md 3.6: set A (S about 15), a block 6 wide, 10 seeds, bulk
    // calibration: the plain surface leaves it 15% soft, the corrected one
    // within 2% (measured +0.4%, one seed's spread 3.6%; over 20 seeds +0.1%
    // +- 4.4%: five seeds, as before, left the mean 1.6% uncertain)
    let job = |surface: &str, seeds: Value| {
        json!({
            "network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
                        "density": 1.29, "seeds": seeds, "prune_floppy": true,
                        "surface": surface},
            "shape": {"kind": "box", "size": [18, 6, 6]},
            "material": {"youngs_modulus": 100, "calibration": "homogenized"},
            "scenes": [{"kind": "uniaxial"}]
        })
    };
    let r = run(
        &job("corrected", json!([1, 2, 3, 4, 5, 6, 7, 8, 9, 10])),
        None,
    );
    let e = &r["ensemble"]["scenes"][0]["youngs_modulus"];
    let mean = e["mean"].as_f64().unwrap();
    assert!((mean / 100.0 - 1.0).abs() < 0.02, "{e}");
    assert_eq!(r["material"]["surface"]["method"], "surface_layer");
    let plain = run(&job("none", json!([1, 2])), None);
    let mean = plain["ensemble"]["scenes"][0]["youngs_modulus"]["mean"]
        .as_f64()
        .unwrap();
    assert!(mean < 90.0, "{mean}");
}

#[test]
fn random_networks_prune_their_floppy_nodes_by_default_and_count_them() {
    // set A (minL 0.8, maxL 1.5, n 1.29) in a 16 x 6 x 6 box: some seeds leave
    // floppy nodes at the surface, which a solve refuses when they are kept
    let job = |seed: u64, prune: Option<bool>, scene: Value| {
        let mut network = json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
            "density": 1.29, "seed": seed});
        if let Some(p) = prune {
            network["prune_floppy"] = json!(p);
        }
        json!({"network": network, "shape": {"kind": "box", "size": [16, 6, 6]},
            "material": {"spring_constant": 1}, "scenes": [scene]})
    };
    let count = |v: &Value, k: &str| v["network"][k].as_u64().unwrap();
    let (mut with_floppy, mut refused) = (0, vec![]);
    for seed in 0..24 {
        // kept: the network as built, its floppy nodes counted (no solve)
        let kept = run(&job(seed, Some(false), json!({"kind": "moduli"})), None);
        let floppy = count(&kept, "floppy_nodes");
        assert_eq!(count(&kept, "pruned_nodes"), 0, "seed {seed}");
        // the default: pruned, and the solve succeeds
        let r = run(
            &job(seed, None, json!({"kind": "uniaxial", "strain": 0.001})),
            None,
        );
        let pruned = count(&r, "pruned_nodes");
        assert_eq!(
            pruned, floppy,
            "seed {seed}: pruned nodes against floppy ones"
        );
        assert_eq!(count(&r, "floppy_nodes"), 0, "seed {seed}");
        assert_eq!(
            count(&kept, "nodes") - count(&r, "nodes"),
            pruned,
            "seed {seed}"
        );
        assert_eq!(
            count(&kept, "springs") - count(&r, "springs"),
            count(&r, "pruned_springs"),
            "seed {seed}"
        );
        assert!(r["scenes"][0]["youngs_modulus"].as_f64().unwrap() > 0.0);
        if floppy > 0 {
            with_floppy += 1;
            assert!(count(&r, "pruned_springs") > 0, "seed {seed}");
            // kept, the solve refuses them, named, unless every one of
            // them is held by a grip (whose fixed dofs count as springs)
            let (code, e) = outcome(&job(
                seed,
                Some(false),
                json!({"kind": "uniaxial", "strain": 0.001}),
            ));
            if code != Some(0) {
                assert_eq!(code, Some(1), "seed {seed}: {e}");
                let m = e["error"]["message"].as_str().unwrap();
                assert!(m.contains("floppy node(s)"), "seed {seed}: {m}");
                refused.push(seed);
            }
        }
    }
    assert!(with_floppy > 0, "no seed of 0..24 has a floppy node");
    // the seeds that failed before pruning was the default
    assert_eq!(refused, [10, 12]);
}

/// The condition of `scene`'s validity that governs `error`, with the
/// given measure.
fn condition<'a>(scene: &'a Value, error: &str, measure: &str) -> &'a Value {
    scene["validity"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| {
            c["measure"] == measure && c["errors"].as_array().unwrap().iter().any(|e| e == error)
        })
        .unwrap_or_else(|| panic!("no {measure} for {error}: {}", scene["validity"]))
}

/// Whether the condition applies, after checking its measured value.
fn applies_at(c: &Value, value: f64) -> bool {
    let got = c["value"].as_f64().unwrap();
    assert!(
        (got - value).abs() < 1e-9 * value.abs().max(1.0),
        "{c}: want {value}"
    );
    c["applies"].as_bool().unwrap()
}

#[test]
fn moduli_say_where_the_born_moduli_and_the_closed_form_apply() {
    let moduli = |net: Value, size: [f64; 3]| {
        let job = json!({"network": net, "shape": {"kind": "box", "size": size},
            "material": {"youngs_modulus": 100}, "scenes": [{"kind": "moduli"}]});
        run(&job, None)["scenes"][0].clone()
    };
    // a node-centred bar 4 nodes thick is not the bulk; a cube 36 nodes
    // across is, within 5% (its surface deficit; 24 across: 7.4%)
    let bar = moduli(json!({"kind": "cubic", "spacing": 0.25}), [4.0, 1.0, 1.0]);
    let across = "nodes across the thinnest side";
    let c = condition(&bar, "vs_closed_form.youngs_modulus", across);
    assert!(!applies_at(c, 4.0));
    assert_eq!(c["at_least"], 36.0);
    let born = condition(&bar, "vs_target.youngs_modulus", "network");
    assert!(born["applies"].as_bool().unwrap() && born["value"].is_null());
    let deficit = |s: &Value| {
        s["error"]["vs_closed_form"]["youngs_modulus"]
            .as_f64()
            .unwrap()
    };
    let cube = moduli(json!({"kind": "cubic", "spacing": 0.25}), [6.0, 6.0, 6.0]);
    assert!(!applies_at(
        condition(&cube, "vs_closed_form.shear_modulus", across),
        24.0
    ));
    assert!(deficit(&cube) < -0.05, "{}", deficit(&cube));
    let cube = moduli(json!({"kind": "cubic", "spacing": 0.25}), [9.0, 9.0, 9.0]);
    assert!(applies_at(
        condition(&cube, "vs_closed_form.shear_modulus", across),
        36.0
    ));
    assert!(deficit(&cube).abs() < 0.05, "{}", deficit(&cube));
    // a triangular lattice counts its rows, a sqrt3/2 apart: 12 rows in 10
    let sheet = json!({"network": {"kind": "triangular", "spacing": 1.0},
        "shape": {"kind": "rectangle", "size": [20, 10]},
        "material": {"spring_constant": 1.0}, "scenes": [{"kind": "moduli"}]});
    let sheet = run(&sheet, None)["scenes"][0].clone();
    let rows = sheet["validity"][1]["value"].as_f64().unwrap();
    assert!((10.0..=12.0).contains(&rows), "{rows}");
    // element superposition is the bulk at any size
    let corner = moduli(
        json!({"kind": "cubic", "spacing": 0.25, "placement": "corner"}),
        [4.0, 1.0, 1.0],
    );
    let c = condition(&corner, "vs_closed_form.youngs_modulus", across);
    assert!(applies_at(c, 5.0) && c["at_least"].is_null());
    // a random network relaxes: its Born moduli are not the material's
    let random = moduli(
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "density": 1.29, "seed": 1}),
        [5.0, 5.0, 5.0],
    );
    let born = condition(&random, "vs_target.youngs_modulus", "network");
    assert!(!born["applies"].as_bool().unwrap());
    assert_eq!(random["validity"].as_array().unwrap().len(), 1);
}

#[test]
fn uniaxial_says_when_clamped_grips_are_too_near_the_measured_half() {
    let bar = |length: f64, ends: &str| {
        let job = json!({"network": {"kind": "cubic", "spacing": 0.5},
            "shape": {"kind": "box", "size": [length, 2, 2]},
            "material": {"youngs_modulus": 100},
            "scenes": [{"kind": "uniaxial", "ends": ends}]});
        run(&job, None)["scenes"][0].clone()
    };
    // grips 1.5 x the connection range (0.5 sqrt2) deep; the gap from a grip
    // to the fitted half, L/4 - grip, in section widths (2)
    let grip = 1.5 * 0.5 * 2f64.sqrt();
    let measure = "gap from the grips to the fitted half / section width";
    for key in ["youngs_modulus_vs_material", "poisson_ratio_vs_closed_form"] {
        let short = bar(8.0, "clamped");
        assert!(!applies_at(
            condition(&short, key, measure),
            (2.0 - grip) / 2.0
        ));
        let long = bar(16.0, "clamped");
        assert!(applies_at(
            condition(&long, key, measure),
            (4.0 - grip) / 2.0
        ));
    }
    // free grips meet the uniform state exactly: no bound
    let free = bar(8.0, "free");
    let c = condition(&free, "youngs_modulus_vs_material", measure);
    assert!(applies_at(c, (2.0 - grip) / 2.0) && c["at_least"].is_null());
}

#[test]
fn cantilevers_say_which_beam_theory_applies() {
    let beam = |length: f64, a: f64, force: f64, nonlinear: bool| {
        let job = json!({"network": {"kind": "cubic", "spacing": a},
            "shape": {"kind": "box", "size": [length, 1, 1]},
            "material": {"youngs_modulus": 250},
            "scenes": [{"kind": "cantilever", "force": force, "nonlinear": nonlinear}]});
        run(&job, None)["scenes"][0].clone()
    };
    // the paper's bar, L = 4 - a/2 - a/2 from the frozen layer's middle to the
    // loaded layer: Timoshenko applies, Euler-Bernoulli (L/h >= 10) does not
    let s = beam(4.0, 0.5, 0.1, false);
    let l = s["length"].as_f64().unwrap();
    assert!((l - 3.5).abs() < 1e-12, "{l}");
    assert!(!applies_at(
        condition(&s, "tip_vs_euler_bernoulli", "L/h"),
        3.5
    ));
    assert!(applies_at(condition(&s, "tip_vs_timoshenko", "L/h"), 3.5));
    assert!(applies_at(
        condition(&s, "profile_max_vs_timoshenko", "L/h"),
        3.5
    ));
    // a linear solve has no small-deflection condition
    assert_eq!(s["validity"].as_array().unwrap().len(), 2);
    // a slender bar: both
    let s = beam(12.0, 0.5, 0.1, false);
    assert!(applies_at(
        condition(&s, "tip_vs_euler_bernoulli", "L/h"),
        11.5
    ));
    // the paper's large load bends it far beyond small deflections; a small
    // load solved exactly stays within them
    let tip_over_l = |s: &Value| (s["tip_deflection"].as_f64().unwrap() / 3.5).abs();
    let large = beam(4.0, 0.5, 4.1, true);
    let c = condition(&large, "tip_vs_timoshenko", "|tip| / L");
    assert!(tip_over_l(&large) > 0.3 && !applies_at(c, tip_over_l(&large)));
    let small = beam(4.0, 0.5, 0.1, true);
    let c = condition(&small, "tip_vs_euler_bernoulli", "|tip| / L");
    assert!(applies_at(c, tip_over_l(&small)));
}

#[test]
fn point_forces_say_whether_the_window_sees_kelvins_infinite_solid() {
    let sphere = |outer: &str, window: [usize; 2]| {
        let job = json!({"network": {"kind": "cubic", "spacing": 0.5},
            "shape": {"kind": "sphere", "radius": 3},
            "material": {"youngs_modulus": 100, "poisson_ratio": 0.25},
            "scenes": [{"kind": "point_force", "outer": outer, "samples": 20, "window": window}]});
        run(&job, None)["scenes"][0].clone()
    };
    let near = "nearest sample's distance from the load / h";
    let shell = "farthest sample's distance inside the held shell / h";
    let image = "image field / Kelvin over the window";
    let key = "deviation_smoothed.strain_relative";
    let r = |s: &Value, k: usize| s["samples"][k]["r"].as_f64().unwrap();
    // samples at r = 3 (k + 1/2) / 20; h = 2 l (about 1): the window's first
    // sample 0.375 from the load has the loaded node in its sphere
    let s = sphere("kelvin", [2, 15]);
    let h = s["radius"].as_f64().unwrap();
    assert!(!applies_at(condition(&s, key, near), r(&s, 2) / h));
    // its last, at 2.325 (+ h), reaches into the shell held beyond 3 - 0.5 sqrt2
    let c = condition(&s, key, shell);
    let v = c["value"].as_f64().unwrap();
    assert!(v < 1.0 && !c["applies"].as_bool().unwrap(), "{c}");
    // a Kelvin shell adds no image field
    assert!(applies_at(condition(&s, key, image), 0.0));
    // a window at r = 1.125 only: its sphere clears both
    let s = sphere("kelvin", [7, 7]);
    assert!(applies_at(
        condition(&s, "deviation.stress_relative", near),
        r(&s, 7) / h
    ));
    let c = condition(&s, "deviation.stress_relative", shell);
    assert!(
        c["applies"].as_bool().unwrap() && c["value"].as_f64().unwrap() >= 1.0,
        "{c}"
    );
    // a fixed shell: the image field's share is what it is, above 1% here
    let s = sphere("fixed", [7, 7]);
    let c = condition(&s, key, image);
    let share = c["value"].as_f64().unwrap();
    assert!(
        share > 0.01 && share < 0.2 && !c["applies"].as_bool().unwrap(),
        "{c}"
    );
}

#[test]
fn drying_says_whether_the_block_is_wide_enough_for_the_film_theory() {
    // intact blocks (a threshold nothing reaches)
    let block = |radius: f64, height: f64| {
        let job = json!({"network": {"kind": "cubic", "spacing": 1.0},
            "shape": {"kind": "cylinder", "radius": radius, "height": height},
            "material": {"spring_constant": 1.0},
            "scenes": [{"kind": "drying", "shrinkage": 0.05, "depth": 1.0, "steps": 1,
                        "threshold": 0.9}]});
        run(&job, None)["scenes"][0].clone()
    };
    let narrow = block(8.0, 4.0);
    for key in ["central_strain_vs_film", "onset_vs_film"] {
        assert!(!applies_at(condition(&narrow, key, "radius / height"), 2.0));
    }
    let wide = block(18.0, 3.0);
    assert!(applies_at(
        condition(&wide, "central_strain_vs_film", "radius / height"),
        6.0
    ));
    // and where it applies, the lattice follows it
    let e = |s: &Value| s["error"]["central_strain_vs_film"].as_f64().unwrap();
    assert!(
        e(&wide).abs() < 0.02 && e(&narrow) < -0.1,
        "{} {}",
        e(&wide),
        e(&narrow)
    );
    let kind = |s: &Value, key: &str, measure: &str| {
        condition(s, key, measure)["applies"].as_bool().unwrap()
    };
    assert!(kind(&wide, "central_strain_vs_film", "network"));
    // a random network's springs relax below the film's strain
    let random = json!({"network": {"kind": "random", "min_distance": 0.8, "max_distance": 1.5,
            "density": 1.29, "seed": 7},
        "shape": {"kind": "cylinder", "radius": 12, "height": 2},
        "material": {"spring_constant": 1.0},
        "scenes": [{"kind": "drying", "shrinkage": 0.05, "depth": 1.5, "steps": 1, "threshold": 0.9}]});
    let random = run(&random, None)["scenes"][0].clone();
    assert!(applies_at(
        condition(&random, "onset_vs_film", "radius / height"),
        6.0
    ));
    assert!(!kind(&random, "central_strain_vs_film", "network"));
    assert!(e(&random) < -0.1, "{}", e(&random));
    // the shipped lattice example: within the film theory, and on time
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/api/examples/drying-cubic.json"
    );
    let job: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let cubic = run(&job, None)["scenes"][0].clone();
    assert!(
        kind(&cubic, "onset_vs_film", "radius / height")
            && kind(&cubic, "onset_vs_film", "network")
    );
    let onset = cubic["error"]["onset_vs_film"].as_f64().unwrap();
    assert!(onset.abs() < 0.02, "{onset}");
}

#[test]
fn homogenize_says_whether_a_random_cell_is_representative() {
    let cell = |size: f64| {
        homogenize_sized(
            json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "density": 1.29, "seed": 2}),
            size,
        )
    };
    let measure = "cell side / max_distance";
    assert!(!applies_at(
        condition(&cell(6.0), "youngs_modulus", measure),
        4.0
    ));
    assert!(applies_at(
        condition(&cell(7.5), "shear_modulus", measure),
        5.0
    ));
    // a lattice's periodic cell is exact at any size
    let s = homogenize(json!({"kind": "cubic", "spacing": 0.5}));
    let c = condition(&s, "bulk_modulus", "cells per side");
    assert!(applies_at(c, 4.0) && c["at_least"].is_null());
}

fn homogenize_sized(net: Value, size: f64) -> Value {
    let job = json!({
        "network": net,
        "shape": {"kind": "box", "size": [6, 6, 6]},
        "material": {"spring_constant": 2.0},
        "scenes": [{"kind": "homogenize", "size": size}]
    });
    run(&job, None)["scenes"][0].clone()
}
