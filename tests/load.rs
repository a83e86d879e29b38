//! The `load` scene through `msm run`: it reproduces `cantilever` and
//! `uniaxial` when configured as them, balances its reactions, estimates its
//! error on coarser networks, and refuses what cannot be solved with the
//! field that says why.

use std::process::Command;

use serde_json::{json, Value};

/// `msm run` on a job: its exit code and its output (the result or the error).
fn outcome(job: &Value, out: Option<&std::path::Path>) -> (Option<i32>, Value) {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    job.to_string().hash(&mut h);
    let path = std::env::temp_dir().join(format!(
        "msm-load-{}-{}.json",
        std::process::id(),
        h.finish()
    ));
    std::fs::write(&path, job.to_string()).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_msm"));
    cmd.args(["run", "-q", "--compact"]).arg(&path);
    if let Some(o) = out {
        cmd.arg("--out").arg(o);
    }
    let res = cmd.output().unwrap();
    let _ = std::fs::remove_file(&path);
    let v = serde_json::from_slice(&res.stdout).unwrap_or_else(|_| {
        panic!(
            "{}\n{}",
            String::from_utf8_lossy(&res.stdout),
            String::from_utf8_lossy(&res.stderr)
        )
    });
    (res.status.code(), v)
}

fn run(job: &Value, out: Option<&std::path::Path>) -> Value {
    let (code, v) = outcome(job, out);
    assert_eq!(code, Some(0), "{v}");
    v
}

/// The refusal of a job `msm run` will not run (exit 2): (field, message).
fn refused(job: &Value) -> (String, String) {
    let (code, v) = outcome(job, None);
    assert_eq!(code, Some(2), "{v}");
    let e = &v["error"];
    (
        e["field"].as_str().unwrap_or_default().to_string(),
        e["message"].as_str().unwrap_or_default().to_string(),
    )
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// The displacements of scene `i`'s JSON artifact.
fn displacements(dir: &std::path::Path, i: usize) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join(format!("scene-{i}.json"))).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    v["displacements"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|row| row.as_array().unwrap().iter().map(num).collect::<Vec<_>>())
        .collect()
}

fn bar(scenes: Value) -> Value {
    json!({
        "network": {"kind": "cubic", "spacing": 0.25},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250},
        "artifacts": ["json"],
        "scenes": scenes
    })
}

/// The cantilever as a load case: the first node layer fixed, the end
/// force on the last layer (equal shares: each node of a node-centred
/// lattice's end face has the same area).
fn cantilever_as_load(nonlinear: bool) -> Value {
    json!({"kind": "load", "nonlinear": nonlinear,
        "supports": [{"region": {"plane": {"axis": "x", "side": "min", "depth": 0.25}}, "fix": ["x", "y", "z"]}],
        "loads": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.25}}, "force": [0, -0.1, 0]}],
        "probes": [[3.875, 0.5, 0.5], [2.0, 0.5, 0.5]]})
}

#[test]
fn load_configured_as_the_cantilever_gives_its_numbers() {
    for nonlinear in [false, true] {
        let dir = std::env::temp_dir().join(format!(
            "msm-load-cantilever-{}-{nonlinear}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let job = bar(json!([
            {"kind": "cantilever", "force": 0.1, "nonlinear": nonlinear},
            cantilever_as_load(nonlinear)
        ]));
        let r = run(&job, Some(&dir));
        let (c, l) = (&r["scenes"][0], &r["scenes"][1]);
        let (uc, ul) = (displacements(&dir, 0), displacements(&dir, 1));
        assert_eq!(uc.len(), ul.len());
        let scale = uc.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (k, (a, b)) in uc.iter().zip(&ul).enumerate() {
            assert!((a - b).abs() <= 1e-9 * scale, "dof {k}: {a} vs {b}");
        }
        // every loaded node moves alike in y: the tip deflection is the
        // probe's at a node of the loaded layer (3.875 = 4 - a/2)
        let tip = num(&l["probes"][0]["displacement"][1]);
        let mean_tip = num(&c["tip_deflection"]);
        assert!(rel(tip, mean_tip) < 0.05, "{tip} vs {mean_tip}");
        // the reaction holds the force (1e-9 relative)
        let reaction = num(&l["supports"][0]["reaction"][1]);
        assert!(rel(reaction, 0.1) < 1e-9, "{reaction}");
        assert!(num(&l["balance"]) < 1e-9, "{}", l["balance"]);
        assert_eq!(l["loads"][0]["share"], "area");
        assert_eq!(num(&l["loads"][0]["nodes"]), num(&c["loaded_nodes"]));
        assert_eq!(num(&l["supports"][0]["nodes"]), num(&c["frozen_nodes"]));
        if !nonlinear {
            // Clapeyron: the work of the loads is the stored energy
            let (w, e) = (num(&l["external_work"]), num(&l["strain_energy"]));
            assert!(rel(w, e) < 1e-9, "{w} vs {e}");
            // F . u_tip / 2 with the force spread equally
            assert!(rel(e, 0.5 * 0.1 * -mean_tip) < 1e-9, "{e} vs {mean_tip}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn load_configured_as_clamped_uniaxial_gives_its_numbers() {
    let strain = -0.001;
    let (a, len) = (0.5, 8.0);
    let grip = 0.4;
    let end = |x: f64| json!([strain * (x - 0.5 * len), 0, 0]);
    let dir = std::env::temp_dir().join(format!("msm-load-uniaxial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let job = json!({
        "network": {"kind": "cubic", "spacing": a},
        "shape": {"kind": "box", "size": [len, 2, 2]},
        "material": {"spring_constant": 1.0},
        "artifacts": ["json"],
        "scenes": [
            {"kind": "uniaxial", "strain": strain, "ends": "clamped", "grip_depth": grip},
            {"kind": "load", "error_estimate": false, "supports": [
                {"region": {"plane": {"axis": "x", "side": "min", "depth": grip}}, "displacement": end(0.5 * a)},
                {"region": {"plane": {"axis": "x", "side": "max", "depth": grip}}, "displacement": end(len - 0.5 * a)}
            ]}
        ]
    });
    let r = run(&job, Some(&dir));
    let (u, l) = (&r["scenes"][0], &r["scenes"][1]);
    let (uu, ul) = (displacements(&dir, 0), displacements(&dir, 1));
    let scale = uu.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (k, (p, q)) in uu.iter().zip(&ul).enumerate() {
        assert!((p - q).abs() <= 1e-9 * scale, "dof {k}: {p} vs {q}");
    }
    // the far grip's reaction is the momentum flow through the mid plane
    let flow = num(&u["reaction_force"]);
    let reaction = num(&l["supports"][1]["reaction"][0]);
    assert!(rel(reaction, flow) < 1e-9, "{reaction} vs {flow}");
    assert!(num(&l["balance"]) < 1e-9);
    assert!(l["error_estimate"].is_null());
    // displacements only: the work is the reactions' and equals the energy
    let (w, e) = (num(&l["external_work"]), num(&l["strain_energy"]));
    assert!(rel(w, e) < 1e-9, "{w} vs {e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_error_estimate_brackets_the_lattice_error_and_measures_its_order() {
    // corner placement: nodes on the faces at every spacing, so that the
    // regions hold the same faces on the coarser networks
    let face = |side: &str| json!({"plane": {"axis": "x", "side": side, "depth": 0.01}});
    let scene = json!({"kind": "load", "error_estimate": "three",
        "supports": [{"region": face("min"), "fix": ["x", "y", "z"]}],
        "loads": [{"region": face("max"), "force": [0, -0.1, 0]}],
        "probes": [[4.0, 0.5, 0.5], [2.0, 0.5, 0.5]]});
    let job = json!({
        "network": {"kind": "cubic", "spacing": 0.125, "placement": "corner"},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250},
        "scenes": [scene]
    });
    let r = run(&job, None);
    let l = &r["scenes"][0];
    let est = &l["error_estimate"];
    assert_eq!(est["method"], "richardson_measured_order", "{est}");
    assert_eq!(est["spacings"], json!([0.125, 0.25, 0.5]));
    let q = est["quantities"].as_array().unwrap();
    let names: Vec<&str> = q.iter().map(|x| x["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "strain_energy",
            "max_displacement",
            "probes[0].displacement",
            "probes[1].displacement",
            "supports[0].reaction"
        ]
    );
    // the energy under the end force converges from below (the coarser
    // corner lattices are stiffer), the differences shrinking with the
    // spacing in the same direction
    let energy = &q[0];
    let (e1, e2, e4) = (
        num(&energy["value"][0]),
        num(&energy["coarse"][0][0]),
        num(&energy["coarse"][1][0]),
    );
    assert!(e4 < e2 && e2 < e1 && e1 - e2 < e2 - e4, "{e1} {e2} {e4}");
    let order = num(&energy["order"]);
    assert!((0.5..=4.0).contains(&order), "{order}");
    assert!(
        (order - ((e2 - e4) / (e1 - e2)).log2()).abs() < 1e-12,
        "{order}"
    );
    let rel_err = num(&energy["relative_error"]);
    assert!(rel_err > 0.0 && rel_err < 0.1, "{rel_err}");
    // the extrapolation moves toward the beam's energy F delta / 2 with
    // Timoshenko's delta = F L^3 / (3 E I) + F L / (kappa G A)
    let (f, l, e, i, g, a) = (0.1, 4.0, 250.0, 1.0 / 12.0, 100.0, 1.0);
    let timoshenko = 0.5 * f * (f * l * l * l / (3.0 * e * i) + f * l / (5.0 / 6.0 * g * a));
    let extrapolated = num(&energy["extrapolated"][0]);
    assert!(
        (extrapolated - timoshenko).abs() < (e1 - timoshenko).abs(),
        "{extrapolated} vs {e1}, beam {timoshenko}"
    );
    // a reaction fixed by the force has nothing to estimate
    assert!(num(&q[4]["relative_error"]) < 1e-9);
    assert!(num(&est["relative_error"]) >= rel_err);
}

#[test]
fn gravity_spreads_by_mass_and_the_reactions_carry_the_weight() {
    let job = json!({
        "network": {"kind": "random", "nodes": 1500, "min_distance": 0.07, "max_distance": 0.2, "seed": 3, "prune_floppy": true},
        "shape": {"kind": "cylinder", "radius": 0.6, "height": 2.0},
        "material": {"youngs_modulus": 100, "density": 2.0},
        "artifacts": ["vtu"],
        "scenes": [{"kind": "load",
            "supports": [{"region": {"plane": {"axis": "z", "side": "min", "depth": 0.2}}, "fix": ["x", "y", "z"]}],
            "loads": [{"gravity": [0, 0, -1]},
                      {"region": {"sphere": {"center": [0, 0, 2], "radius": 0.5}}, "force": [0.2, 0, 0]}],
            "probes": [[0, 0, 1.8]]}]
    });
    let dir = std::env::temp_dir().join(format!("msm-load-gravity-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let r = run(&job, Some(&dir));
    let l = &r["scenes"][0];
    // the vtu carries the node stress beside the displacement
    let vtu = std::fs::read(dir.join("scene-0.vtu")).unwrap();
    let head = String::from_utf8_lossy(&vtu[..4096.min(vtu.len())]).to_string();
    assert!(
        head.contains(r#"Name="stress" NumberOfComponents="6""#),
        "{head}"
    );
    assert!(head.contains(r#"Name="displacement""#), "{head}");
    let _ = std::fs::remove_dir_all(&dir);
    // weight: density x the object's volume, whatever the seed
    let volume = std::f64::consts::PI * 0.36 * 2.0;
    let weight = num(&l["loads"][0]["total"][2]);
    assert!(rel(weight, -2.0 * volume) < 1e-9, "{weight}");
    assert_eq!(l["loads"][0]["share"], "mass");
    assert_eq!(l["loads"][1]["share"], "volume");
    let reaction = &l["supports"][0]["reaction"];
    assert!(rel(num(&reaction[2]), 2.0 * volume) < 1e-9, "{reaction}");
    assert!(rel(num(&reaction[0]), -0.2) < 1e-9, "{reaction}");
    assert!(num(&l["balance"]) < 1e-9);
    // the tip leans along the force and sags under the weight
    let u = &l["probes"][0]["displacement"];
    assert!(num(&u[0]) > 0.0 && num(&u[2]) < 0.0, "{u}");
    // random networks: the coarse-fine difference, no extrapolation
    let e = &l["error_estimate"];
    assert_eq!(e["method"], "coarse_fine_difference", "{l}");
    assert!(e["quantities"][0]["extrapolated"].is_null());
    assert!(num(&l["stress"]["von_mises"]["max"]) > 0.0);
    assert!(num(&l["springs"]["strain"]["max"]) > 0.0);
}

fn case(supports: Value, loads: Value) -> Value {
    bar(json!([{"kind": "load", "supports": supports, "loads": loads}]))
}

fn fixed_end() -> Value {
    json!([{"region": {"plane": {"axis": "x", "side": "min", "depth": 0.25}}, "fix": ["x", "y", "z"]}])
}

#[test]
fn a_group_name_the_shape_does_not_have_is_refused() {
    let (field, message) = refused(&case(
        json!([{"region": {"group": "clamp", "depth": 0.3}, "fix": ["x", "y", "z"]}]),
        json!([]),
    ));
    assert_eq!(field, "scenes[0].supports[0].region.group");
    assert!(message.contains("\"clamp\""), "{message}");
    let (field, _) = refused(&case(
        fixed_end(),
        json!([{"group": "top", "pressure": 1.0}]),
    ));
    assert_eq!(field, "scenes[0].loads[0].group");
}

#[test]
fn a_region_outside_the_object_is_refused_at_admission() {
    let (field, message) = refused(&case(
        fixed_end(),
        json!([{"region": {"box": {"min": [5, 0, 0], "max": [6, 1, 1]}}, "force": [0, -1, 0]}]),
    ));
    assert_eq!(field, "scenes[0].loads[0].region.box");
    assert!(message.contains("outside the object"), "{message}");
    let (field, _) = refused(&case(
        json!([{"region": {"sphere": {"center": [0, 0, -3], "radius": 1}}, "fix": ["x"]}]),
        json!([]),
    ));
    assert_eq!(field, "scenes[0].supports[0].region.sphere");
    let mut job = case(fixed_end(), json!([]));
    job["scenes"][0]["probes"] = json!([[2, 0.5, 1.5]]);
    assert_eq!(refused(&job).0, "scenes[0].probes[0]");
}

#[test]
fn a_force_on_an_empty_region_is_refused_with_its_path() {
    // inside the bar, between the lattice's nodes (at 0.125 + 0.25 k)
    let (field, message) = refused(&case(
        fixed_end(),
        json!([{"gravity": [0, 0, -1]},
               {"region": {"box": {"min": [2.1, 0.3, 0.3], "max": [2.2, 0.35, 0.35]}}, "force": [0, -1, 0]}]),
    ));
    assert_eq!(field, "scenes[0].loads[1].region");
    assert!(message.contains("selects no node"), "{message}");
    let (field, _) = refused(&case(
        json!([{"region": {"nodes": [100000]}, "fix": ["x"]}]),
        json!([]),
    ));
    assert_eq!(field, "scenes[0].supports[0].region.nodes[0]");
}

#[test]
fn a_load_case_free_to_rotate_is_refused_naming_the_free_modes() {
    // every component held on one line of nodes: the bar can turn about it
    let line = json!([{"region": {"box": {"min": [-1, 0.1, 0.1], "max": [5, 0.15, 0.15]}}, "fix": ["x", "y", "z"]}]);
    let (field, message) = refused(&case(line, json!([])));
    assert_eq!(field, "scenes[0].supports");
    assert!(
        message.contains("1 rigid-body mode free: rotation about x"),
        "{message}"
    );
    // a face held along x alone slides along y and z and turns about x
    let face =
        json!([{"region": {"plane": {"axis": "x", "side": "min", "depth": 0.25}}, "fix": ["x"]}]);
    let (_, message) = refused(&case(face, json!([])));
    for mode in [
        "translation along y",
        "translation along z",
        "rotation about x",
    ] {
        assert!(message.contains(mode), "{message}");
    }
    assert!(message.contains("3 rigid-body modes free"), "{message}");
}

#[test]
fn malformed_supports_and_loads_are_refused_by_field() {
    let (field, _) = refused(&case(
        json!([{"region": {"plane": {"axis": "x", "side": "min", "depth": 0.25}}, "fix": ["x"], "displacement": [0, 0, 0]}]),
        json!([]),
    ));
    assert_eq!(field, "scenes[0].supports[0]");
    let (field, _) = refused(&case(
        json!([{"region": {"plane": {"axis": "x", "side": "min", "depth": 0.25}, "nodes": [1]}, "fix": ["x"]}]),
        json!([]),
    ));
    assert_eq!(field, "scenes[0].supports[0].region");
    let (field, _) = refused(&case(fixed_end(), json!([{"force": [0, 1, 0]}])));
    assert_eq!(field, "scenes[0].loads[0].region");
    let (field, _) = refused(&case(json!([]), json!([])));
    assert_eq!(field, "scenes[0].supports");
    let (field, _) = refused(&case(
        json!([{"region": {"plane": {"axis": "w", "side": "min", "depth": 0.25}}, "fix": ["x"]}]),
        json!([]),
    ));
    assert!(
        field.starts_with("scenes[0].supports[0].region.plane"),
        "{field}"
    );
}

/// An OBJ file of axis-aligned boxes `[lo, hi]`, each face a group named
/// after its side (`xmin`, `xmax`, ...; a box after the first adds its
/// number: `xmax1`), written to a fresh file; returns its path.
fn boxes_obj(name: &str, boxes: &[([f64; 3], [f64; 3])]) -> std::path::PathBuf {
    use std::fmt::Write;
    let mut obj = String::new();
    for (b, (lo, hi)) in boxes.iter().enumerate() {
        for k in 0..8 {
            let c = |d: usize| if k >> d & 1 == 0 { lo[d] } else { hi[d] };
            writeln!(obj, "v {} {} {}", c(0), c(1), c(2)).unwrap();
        }
        // the quads of each side, counter-clockwise seen from outside
        let sides = [
            ("zmin", [0, 2, 3, 1]),
            ("zmax", [4, 5, 7, 6]),
            ("ymin", [0, 1, 5, 4]),
            ("ymax", [2, 6, 7, 3]),
            ("xmin", [0, 4, 6, 2]),
            ("xmax", [1, 3, 7, 5]),
        ];
        let suffix = if b == 0 { String::new() } else { b.to_string() };
        for (side, q) in sides {
            writeln!(obj, "g {side}{suffix}").unwrap();
            let f = |i: usize| 8 * b + q[i] + 1;
            writeln!(obj, "f {} {} {}", f(0), f(1), f(2)).unwrap();
            writeln!(obj, "f {} {} {}", f(0), f(2), f(3)).unwrap();
        }
    }
    let path = std::env::temp_dir().join(format!("msm-load-{name}-{}.obj", std::process::id()));
    std::fs::write(&path, obj).unwrap();
    path
}

/// The bar of 16 x 4 x 4 cells of the spacing 0.25 as a mesh with named
/// faces and as the built-in box. A mesh's sites are symmetric in its
/// bounding box, as many as whole cells cover it: those of the box's
/// node-centred lattice, half a spacing inside every face.
fn mesh_bar(name: &str, scenes: Value) -> (Value, std::path::PathBuf) {
    let path = boxes_obj(name, &[([0.0; 3], [4.0, 1.0, 1.0])]);
    let mut job = bar(scenes);
    job["shape"] = json!({"kind": "mesh", "file": path.to_str().unwrap()});
    (job, path)
}

#[test]
fn a_pressure_on_a_mesh_group_equals_the_same_force_on_the_built_in_box() {
    let p = 0.3;
    let dir = |k: &str| {
        std::env::temp_dir().join(format!("msm-load-pressure-{k}-{}", std::process::id()))
    };
    let (mesh_dir, box_dir) = (dir("mesh"), dir("box"));
    let clamp = json!([{"region": {"group": "xmin"}, "fix": ["x", "y", "z"]}]);
    let (job, obj) = mesh_bar(
        "pressure",
        json!([
            {"kind": "load", "supports": clamp, "loads": [{"group": "xmax", "pressure": p}]},
            // the same total force on the group's region, spread by area
            {"kind": "load", "supports": clamp,
             "loads": [{"region": {"group": "xmax", "depth": 0.2}, "force": [-p, 0, 0]}]}
        ]),
    );
    let on_mesh = run(&job, Some(&mesh_dir));
    let on_box = run(
        &bar(
            json!([{"kind": "load", "supports": fixed_end(), "error_estimate": false,
            "loads": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.25}}, "force": [-p, 0, 0]}]}]),
        ),
        Some(&box_dir),
    );
    let (m, f, b) = (
        &on_mesh["scenes"][0],
        &on_mesh["scenes"][1],
        &on_box["scenes"][0],
    );
    // the pressure pushes along the inward normal: p times the face's area
    // (1 x 1) against +x, on the 4 x 4 nodes of the end layer
    let area = 1.0;
    let total = &m["loads"][0]["total"];
    assert!((num(&total[0]) + p * area).abs() < 1e-12 * p, "{total}");
    assert!(
        num(&total[1]).abs() < 1e-12 && num(&total[2]).abs() < 1e-12,
        "{total}"
    );
    assert_eq!(m["loads"][0]["kind"], "pressure");
    assert_eq!(m["loads"][0]["share"], "area");
    assert_eq!(num(&m["loads"][0]["nodes"]), 16.0);
    assert_eq!(num(&m["supports"][0]["nodes"]), 16.0);
    assert_eq!(m["supports"][0]["region"], "group");
    // the clamp's reaction balances p x area
    for r in [m, f] {
        let reaction = &r["supports"][0]["reaction"];
        assert!(rel(num(&reaction[0]), p * area) < 1e-9, "{reaction}");
        assert!(num(&r["balance"]) < 1e-9, "{}", r["balance"]);
    }
    // the node-centred lattice fills the mesh as it fills the box, and each
    // end node takes its cell's area of the face: the same solution
    let ub = displacements(&box_dir, 0);
    let scale = ub.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    assert!(scale > 0.0);
    for k in 0..2 {
        let um = displacements(&mesh_dir, k);
        assert_eq!(um.len(), ub.len());
        for (i, (a, b)) in um.iter().zip(&ub).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * scale,
                "scene {k}, dof {i}: {a} vs {b}"
            );
        }
    }
    assert!(rel(num(&m["strain_energy"]), num(&b["strain_energy"])) < 1e-9);
    // the error estimate solves the case on the coarser mesh fill as well
    assert!(
        m["error_estimate"].is_object(),
        "{}",
        m["error_estimate_note"]
    );
    for d in [&obj, &mesh_dir, &box_dir] {
        let _ = std::fs::remove_file(d);
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_group_the_mesh_does_not_have_is_refused_listing_its_groups() {
    let (job, obj) = mesh_bar(
        "unknown-group",
        json!([{"kind": "load",
            "supports": [{"region": {"group": "clamp", "depth": 0.3}, "fix": ["x", "y", "z"]}],
            "loads": [{"group": "xmax", "pressure": 1.0}]}]),
    );
    let (field, message) = refused(&job);
    assert_eq!(field, "scenes[0].supports[0].region.group");
    assert!(message.contains("\"clamp\""), "{message}");
    assert!(
        message.contains("\"xmin\"") && message.contains("\"zmax\""),
        "{message}"
    );
    let (job, _) = mesh_bar(
        "unknown-group",
        json!([{"kind": "load",
            "supports": [{"region": {"group": "xmin"}, "fix": ["x", "y", "z"]}],
            "loads": [{"group": "top", "pressure": 1.0}]}]),
    );
    let (field, message) = refused(&job);
    assert_eq!(field, "scenes[0].loads[0].group");
    assert!(
        message.contains("\"top\"") && message.contains("\"xmax\""),
        "{message}"
    );
    let _ = std::fs::remove_file(obj);
}

#[test]
fn a_mesh_filled_in_two_pieces_is_refused_with_their_sizes() {
    // two unit cubes a spacing apart: 4 x 4 x 4 nodes each, not joined
    let obj = boxes_obj(
        "two-pieces",
        &[([0.0; 3], [1.0; 3]), ([2.0, 0.0, 0.0], [3.0, 1.0, 1.0])],
    );
    let mut job = bar(json!([{"kind": "load",
        "supports": [{"region": {"group": "xmin"}, "fix": ["x", "y", "z"]}],
        "loads": [{"group": "xmax1", "pressure": 1.0}]}]));
    job["shape"] = json!({"kind": "mesh", "file": obj.to_str().unwrap()});
    let (field, message) = refused(&job);
    assert_eq!(field, "scenes[0]");
    assert!(message.contains("2 pieces of [64, 64] nodes"), "{message}");
    let _ = std::fs::remove_file(obj);
}

#[test]
fn an_accuracy_target_on_a_load_scene_needs_its_estimate() {
    let mut job = bar(
        json!([{"kind": "load", "supports": fixed_end(), "error_estimate": false,
        "loads": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.25}}, "force": [0, 0, -0.1]}]}]),
    );
    job["network"]["spacing"] = json!("auto");
    job["accuracy"] = json!({"relative_error": 0.05});
    let (field, message) = refused(&job);
    assert_eq!(field, "scenes[0].error_estimate");
    assert!(message.contains("error estimate"), "{message}");
    // node ids name one network's nodes: no finer network has them
    job["scenes"][0]["error_estimate"] = json!(true);
    job["scenes"][0]["supports"] =
        json!([{"region": {"nodes": [0, 1, 2]}, "fix": ["x", "y", "z"]}]);
    let (field, _) = refused(&job);
    assert_eq!(field, "scenes[0].supports[0].region.nodes");
}
