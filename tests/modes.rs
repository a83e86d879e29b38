//! The `modes` scene: the eigen solvers against closed forms (a chain of
//! masses and springs), LOBPCG against the dense solver on the same
//! network, a node-centred s18 bar's first modes against beam and bar
//! theory at several resolutions, a free body's rigid-body modes, and the
//! bad inputs (exit 2 naming the field).

use std::path::PathBuf;
use std::process::Command;

use msm::control::Control;
use msm::solve::csr::Csr;
use msm::solve::eigen::{self, EigenMethod, Problem};
use serde_json::{json, Value};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("msm-modes-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `msm run` on a job: exit code and output.
fn outcome(tag: &str, job: &Value) -> (Option<i32>, Value) {
    let dir = temp_dir(tag);
    let path = dir.join("job.json");
    std::fs::write(&path, job.to_string()).unwrap();
    let res = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q", "--compact"])
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let v = serde_json::from_slice(&res.stdout).unwrap_or_else(|_| {
        panic!(
            "{}\n{}",
            String::from_utf8_lossy(&res.stdout),
            String::from_utf8_lossy(&res.stderr)
        )
    });
    (res.status.code(), v)
}

fn run(tag: &str, job: &Value) -> Value {
    let (code, v) = outcome(tag, job);
    assert_eq!(code, Some(0), "{v}");
    v
}

/// The refusal of a job (exit 2): (field, message).
fn refused(tag: &str, job: &Value) -> (String, String) {
    let (code, v) = outcome(tag, job);
    assert_eq!(code, Some(2), "{v}");
    let e = &v["error"];
    (
        e["field"].as_str().unwrap_or_default().to_string(),
        e["message"].as_str().unwrap_or_default().to_string(),
    )
}

fn bar(spacing: f64, length: f64, scenes: Value, solver: Option<&str>) -> Value {
    let mut job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": spacing},
        "shape": {"kind": "box", "size": [length, 1, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": scenes,
    });
    if let Some(m) = solver {
        job["solver"] = json!({"method": m});
    }
    job
}

/// A fixed-free chain of `n` masses m and springs k (the first spring to
/// the wall): tridiagonal K.
fn chain(n: usize, k: f64) -> Csr {
    let (mut row_ptr, mut col, mut val) = (vec![0], Vec::new(), Vec::new());
    for i in 0..n {
        if i > 0 {
            col.push(i as u32 - 1);
            val.push(-k);
        }
        col.push(i as u32);
        // the last mass has one spring
        val.push(if i + 1 == n { k } else { 2.0 * k });
        if i + 1 < n {
            col.push(i as u32 + 1);
            val.push(-k);
        }
        row_ptr.push(col.len());
    }
    Csr {
        nrows: n,
        ncols: n,
        row_ptr,
        col,
        val,
    }
}

fn chain_modes(method: EigenMethod, n: usize, count: usize) -> Vec<f64> {
    let (k, m) = (3.0, 0.5);
    let a = chain(n, k);
    let p = Problem {
        network: None,
        stiffness: &a,
        mass: vec![m; n],
        count,
        rigid: 0,
    };
    let pairs = eigen::lowest(&p, method, 1e-10, 20_000, &Control::silent()).unwrap();
    for (j, u) in pairs.vectors.iter().enumerate() {
        let r = eigen::residual(&a, &p.mass, pairs.values[j], u, 0.0);
        assert!(r < 1e-8, "pair {j}: residual {r}");
    }
    pairs.values.iter().map(|l| l.sqrt()).collect()
}

/// omega_n = 2 sqrt(k/m) sin((2n - 1) pi / (2 (2N + 1))) of the fixed-free chain.
fn chain_exact(n: usize, j: usize) -> f64 {
    let (k, m) = (3.0f64, 0.5f64);
    let arg = (2 * j + 1) as f64 * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64);
    2.0 * (k / m).sqrt() * arg.sin()
}

#[test]
fn the_dense_solver_gives_the_chain_closed_form() {
    let n = 200;
    let w = chain_modes(EigenMethod::Dense, n, 12);
    for (j, w) in w.iter().enumerate() {
        let exact = chain_exact(n, j);
        assert!((w - exact).abs() <= 1e-10 * exact, "{j}: {w} vs {exact}");
    }
}

#[test]
fn lobpcg_gives_the_chain_closed_form() {
    // no network: LOBPCG preconditioned by the diagonal
    let n = 60;
    let w = chain_modes(EigenMethod::Lobpcg, n, 5);
    for (j, w) in w.iter().enumerate() {
        let exact = chain_exact(n, j);
        assert!((w - exact).abs() <= 1e-8 * exact, "{j}: {w} vs {exact}");
    }
}

fn freqs(scene: &Value) -> Vec<f64> {
    scene["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["frequency"].as_f64().unwrap())
        .collect()
}

#[test]
fn lobpcg_with_multigrid_matches_the_dense_solver() {
    // a clamped bar and a free one, each by both solvers
    let scenes =
        json!([{"kind": "modes", "count": 8}, {"kind": "modes", "count": 4, "supports": []}]);
    let dense = run("dense", &bar(0.25, 4.0, scenes.clone(), Some("direct")));
    let lobpcg = run("lobpcg", &bar(0.25, 4.0, scenes, Some("multigrid")));
    for s in 0..2 {
        let (d, l) = (&dense["scenes"][s], &lobpcg["scenes"][s]);
        assert_eq!(d["solver"]["method"], "dense");
        assert_eq!(l["solver"]["method"], "lobpcg");
        assert_eq!(l["solver"]["preconditioner"], "multigrid");
        let (fd, fl) = (freqs(d), freqs(l));
        assert_eq!(fd.len(), fl.len());
        for (a, b) in fd.iter().zip(&fl) {
            assert!(
                (a - b).abs() <= 1e-8 * a,
                "scene {s}: dense {a} vs lobpcg {b}"
            );
        }
        // the default solver tolerance 1e-10 is the eigenvalues': LOBPCG
        // converges the residuals to its square root
        assert!(l["max_residual"].as_f64().unwrap() <= 1e-5);
        let tol = l["solver"]["tolerance"].as_f64().unwrap();
        assert!((tol - 1e-5).abs() <= 1e-15, "{tol}");
        assert_eq!(
            d["rigid_modes"].as_array().unwrap().len(),
            l["rigid_modes"].as_array().unwrap().len()
        );
    }
}

fn first(scene: &Value, kind: &str) -> Value {
    scene["modes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["type"] == kind && m["order"] == 1)
        .unwrap_or_else(|| panic!("no first {kind} mode in {}", scene["modes"]))
        .clone()
}

/// A node-centred s18 bar 10 x 1 x 1 at 4, 6 and 8 nodes across. The
/// first bending modes (y and z, degenerate on the square section, each
/// found by its shape) are within 3% of Timoshenko's frequency with the
/// material's E at every resolution (measured -2.7%, -1.5%, -1.0%: the
/// thin lattice's own shortfall, which shrinks as it refines). The axial
/// mode follows the network's own E: a node-centred bar's surface makes its
/// uniaxial E differ from the material's (+17%, +11%, +8% here, the
/// surface correction's business, not this scene's), and the first axial
/// frequency is the bar theory's with that E, sqrt(E_uniaxial / E), to 1%
/// (measured 0.3%): what is left is the solver and the classification.
#[test]
fn a_node_centred_bar_rings_at_beam_theory_at_every_resolution() {
    for across in [4.0, 6.0, 8.0] {
        let a = 1.0 / across;
        let r = run(
            &format!("bar{across}"),
            &bar(
                a,
                10.0,
                json!([{"kind": "uniaxial"}, {"kind": "modes", "count": 8}]),
                None,
            ),
        );
        let (u, s) = (&r["scenes"][0], &r["scenes"][1]);
        assert_eq!(s["ends"], "clamped_free");
        assert_eq!(s["rigid_modes"].as_array().unwrap().len(), 0);
        let kinds: Vec<&str> = s["modes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["type"].as_str().unwrap())
            .collect();
        assert_eq!(
            kinds,
            [
                "bending_y",
                "bending_z",
                "bending_y",
                "bending_z",
                "torsion",
                "bending_y",
                "bending_z",
                "axial"
            ],
            "{across} across"
        );
        for kind in ["bending_y", "bending_z"] {
            let e = first(s, kind)["error"].as_f64().unwrap();
            assert!(e.abs() <= 0.03, "{across} across: first {kind} {e}");
        }
        let e_uni = u["error"]["youngs_modulus_vs_material"].as_f64().unwrap();
        let axial = first(s, "axial")["error"].as_f64().unwrap();
        let vs_own = (1.0 + axial) / (1.0 + e_uni).sqrt() - 1.0;
        assert!(
            vs_own.abs() <= 0.01,
            "{across} across: axial {axial}, E {e_uni}"
        );
        assert!(s["max_residual"].as_f64().unwrap() <= 1e-5);
        // Timoshenko applies (L/h = 9.9); Euler-Bernoulli, at L/h >= 10, not
        let v = s["validity"].as_array().unwrap();
        assert_eq!(v[0]["errors"][0], "modes[].error_vs_euler_bernoulli");
        assert_eq!(v[0]["applies"], false);
        assert_eq!(v[1]["errors"][0], "modes[].error");
        assert_eq!(v[1]["applies"], true);
    }
}

#[test]
fn a_free_body_has_six_rigid_modes_apart() {
    let r = run(
        "free",
        &bar(
            0.25,
            4.0,
            json!([{"kind": "modes", "count": 3, "supports": []}]),
            None,
        ),
    );
    let s = &r["scenes"][0];
    assert_eq!(s["ends"], "free_free");
    let rigid = s["rigid_modes"].as_array().unwrap();
    assert_eq!(rigid.len(), 6);
    assert_eq!(s["rigid_motions"].as_array().unwrap().len(), 6);
    let w1 = s["modes"][0]["angular_frequency"].as_f64().unwrap();
    for m in rigid {
        assert!(m["angular_frequency_squared"].as_f64().unwrap().abs() <= 1e-8 * w1 * w1);
        assert!(m["residual"].as_f64().unwrap() <= 1e-8);
    }
    assert_eq!(s["modes"].as_array().unwrap().len(), 3);
    // the free-free bar's first bending pair against its theory
    assert_eq!(s["modes"][0]["type"], "bending_y");
    assert_eq!(s["modes"][1]["type"], "bending_z");
    assert!(s["modes"][0]["error"].as_f64().unwrap().abs() < 0.06);
}

#[test]
fn a_free_sheet_has_three_rigid_modes() {
    let job = json!({
        "network": {"kind": "triangular", "spacing": 0.25},
        "shape": {"kind": "rectangle", "size": [6, 1]},
        "material": {"youngs_modulus": 100},
        "scenes": [{"kind": "modes", "count": 2, "supports": []}, {"kind": "modes", "count": 2}],
    });
    let r = run("sheet", &job);
    assert_eq!(r["scenes"][0]["rigid_modes"].as_array().unwrap().len(), 3);
    assert_eq!(r["scenes"][0]["modes"][0]["type"], "bending_y");
    assert_eq!(r["scenes"][1]["rigid_modes"].as_array().unwrap().len(), 0);
    assert_eq!(r["scenes"][1]["modes"][0]["type"], "bending_y");
}

#[test]
fn bad_modes_inputs_are_refused_naming_the_field() {
    let one = |scene: Value| bar(0.5, 2.0, json!([scene]), None);
    let (f, _) = refused("zero", &one(json!({"kind": "modes", "count": 0})));
    assert_eq!(f, "scenes[0].count");
    let (f, _) = refused("many", &one(json!({"kind": "modes", "count": 201})));
    assert_eq!(f, "scenes[0].count");
    // 4 x 2 x 2 nodes, the first layer clamped: 36 free dofs
    let (f, m) = refused("dofs", &one(json!({"kind": "modes", "count": 40})));
    assert_eq!(f, "scenes[0].count");
    assert!(m.contains("36 free degrees of freedom"), "{m}");
    // a free body: 48 dofs, 6 rigid
    let (f, m) = refused(
        "free",
        &one(json!({"kind": "modes", "count": 43, "supports": []})),
    );
    assert_eq!(f, "scenes[0].count");
    assert!(m.contains("at most 42"), "{m}");
    let mut job = one(json!({"kind": "modes"}));
    job["material"]["density"] = json!(0);
    let (f, _) = refused("density", &job);
    assert_eq!(f, "material.density");
    // a region outside the object, and one inside that holds no node
    let outside = json!({"kind": "modes", "supports": [
        {"region": {"box": {"min": [5, 5, 5], "max": [6, 6, 6]}}, "fix": ["x", "y", "z"]}]});
    let (f, _) = refused("outside", &one(outside));
    assert_eq!(f, "scenes[0].supports[0].region.box");
    let empty = json!({"kind": "modes", "supports": [
        {"region": {"sphere": {"center": [0.5, 0.5, 0.5], "radius": 0.1}}, "fix": ["x"]}]});
    let (f, m) = refused("empty", &one(empty));
    assert_eq!(f, "scenes[0].supports[0].region");
    assert!(m.contains("no node"), "{m}");
    let moving = json!({"kind": "modes", "supports": [
        {"region": {"plane": {"axis": "x", "side": "min", "depth": 0.3}}, "displacement": [0.1, 0, 0]}]});
    let (f, _) = refused("moving", &one(moving));
    assert_eq!(f, "scenes[0].supports[0].displacement");
}

#[test]
fn more_modes_than_the_nodes_have_dofs_are_refused_at_admission() {
    // 4 x 2 x 2 nodes: 48 dofs before the supports hold theirs
    let job = |count: usize| bar(0.5, 2.0, json!([{"kind": "modes", "count": count}]), None);
    let limits = msm::job::Limits::default();
    let e = msm::job::admit(&job(49).to_string(), &limits).unwrap_err();
    assert_eq!(e.field(), Some("scenes[0].count"));
    let m = e.message();
    assert!(m.contains("16 nodes, 48 degrees of freedom"), "{m}");
    assert!(m.contains("checked when the network is built"), "{m}");
    // the same refusal from `msm run` (exit 2) names the field
    let (f, m) = refused("admission", &job(49));
    assert_eq!(f, "scenes[0].count");
    assert!(m.contains("48 degrees of freedom"), "{m}");
    // within the nodes' dofs but above the free ones: admitted, refused when
    // the built network's supports are known
    assert!(msm::job::admit(&job(40).to_string(), &limits).is_ok());
    // a random network: its target count bounds its nodes
    let random = json!({
        "network": {"kind": "random", "min_distance": 0.25, "max_distance": 0.48, "nodes": 20, "seed": 1},
        "shape": {"kind": "box", "size": [2, 1, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": [{"kind": "modes", "count": 61}],
    });
    let e = msm::job::admit(&random.to_string(), &limits).unwrap_err();
    assert_eq!(e.field(), Some("scenes[0].count"));
    assert!(
        e.message().contains("60 degrees of freedom"),
        "{}",
        e.message()
    );
}

#[test]
fn mode_shapes_are_vtu_point_fields() {
    let dir = temp_dir("vtu");
    let mut job = bar(
        0.5,
        4.0,
        json!([{"kind": "modes", "count": 3, "artifacts": ["vtu"]}]),
        None,
    );
    job["name"] = json!("shapes");
    let path = dir.join("job.json");
    std::fs::write(&path, job.to_string()).unwrap();
    let out = dir.join("out");
    let res = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q", "--compact"])
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let v: Value = serde_json::from_slice(&res.stdout).unwrap();
    let name = v["artifacts"][0]["name"].as_str().unwrap();
    assert!(name.ends_with(".vtu"), "{name}");
    let bytes = std::fs::read(out.join(name)).unwrap();
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(4096)]);
    for k in 1..=3 {
        assert!(head.contains(&format!("Name=\"mode_{k}\"")), "{head}");
    }
    assert!(!head.contains("Name=\"mode_4\""));
    let _ = std::fs::remove_dir_all(&dir);
}
