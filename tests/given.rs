//! Given networks (`"network": {"kind": "given"}`) through `msm run`: a
//! network built, exported (JSON, npz, LAMMPS) and read back is the same network to
//! the bit, with the same moduli and scene results; inline networks run with
//! their volume from a shape or their convex hull; every bad input is
//! refused (exit 2) naming its field, with counts and the first offender.

#[path = "support/delaunay.rs"]
mod delaunay;
#[path = "support/grids.rs"]
#[allow(dead_code)]
mod grids;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Value};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("msm-given-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `msm run` on a job written as `dir/name`: exit code and output.
fn outcome_in(dir: &Path, name: &str, job: &Value, out: Option<&Path>) -> (Option<i32>, Value) {
    let path = dir.join(name);
    std::fs::write(&path, job.to_string()).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_msm"));
    cmd.args(["run", "-q", "--compact"]).arg(&path);
    if let Some(o) = out {
        cmd.arg("--out").arg(o);
    }
    let res = cmd.output().unwrap();
    let v = serde_json::from_slice(&res.stdout).unwrap_or_else(|_| {
        panic!(
            "{}\n{}",
            String::from_utf8_lossy(&res.stdout),
            String::from_utf8_lossy(&res.stderr)
        )
    });
    (res.status.code(), v)
}

fn run_in(dir: &Path, name: &str, job: &Value, out: Option<&Path>) -> Value {
    let (code, v) = outcome_in(dir, name, job, out);
    assert_eq!(code, Some(0), "{v}");
    v
}

/// The refusal of a job (exit 2): (field, message).
fn refused(job: &Value) -> (String, String) {
    let dir = temp_dir("refused");
    let (code, v) = outcome_in(&dir, "job.json", job, None);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(code, Some(2), "{v}");
    let e = &v["error"];
    (
        e["field"].as_str().unwrap_or_default().to_string(),
        e["message"].as_str().unwrap_or_default().to_string(),
    )
}

/// A result without its clock readings and without what tells a given
/// network from a built one (the network's own report, the generator's
/// closed forms and validity, the given report): a given network has no
/// generator, so no closed form.
fn comparable(v: &Value) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(o) => {
                o.retain(|k, _| {
                    ![
                        "timings",
                        "validity",
                        "artifacts",
                        "closed_form",
                        "vs_closed_form",
                    ]
                    .contains(&k.as_str())
                        && !k.contains("seconds")
                });
                o.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v = v.clone();
    strip(&mut v);
    v["scenes"].clone()
}

/// The network arrays of msm's JSON artifact: positions, springs, angles,
/// masses.
fn arrays(path: &Path) -> (Value, Value, Value, Value) {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    (
        v["positions"].clone(),
        v["springs"]["rows"].clone(),
        v["angles"]["rows"].clone(),
        v["masses"].clone(),
    )
}

/// Build `network` in `shape`, export it (JSON, npz, LAMMPS plain and
/// gzipped) from a load scene, read each export back as a given network,
/// and compare.
fn round_trip(tag: &str, network: Value, shape: Value, material: Value, load: Value) {
    let dir = temp_dir(tag);
    let built_out = dir.join("built");
    let job = json!({
        "network": network,
        "shape": shape,
        "material": material,
        "scenes": [{"kind": "moduli"}, load],
        "artifacts": ["json", "npz", "lammps", "lammps.gz"],
    });
    let built = run_in(&dir, "built.json", &job, Some(&built_out));
    for file in [
        "scene-1.json",
        "scene-1.npz",
        "scene-1.lammps",
        "scene-1.lammps.gz",
    ] {
        // the file beside the job, relative to it
        std::fs::copy(built_out.join(file), dir.join(file)).unwrap();
        let again_out = dir.join(format!("again-{file}"));
        let given = json!({
            "network": {"kind": "given", "file": file},
            "shape": shape,
            "material": material,
            "scenes": [{"kind": "moduli"}, load],
            "artifacts": ["json"],
        });
        let again = run_in(
            &dir,
            &format!("given-{file}.json"),
            &given,
            Some(&again_out),
        );
        assert_eq!(comparable(&again), comparable(&built), "{tag} {file}");
        assert_eq!(
            again["material"]["spring_constant"], built["material"]["spring_constant"],
            "{tag} {file}"
        );
        let g = &again["given"];
        assert_eq!(g["source"], "file");
        assert_eq!(g["file"], file);
        let format = file.rsplit_once('-').unwrap().1.split('.').nth(1).unwrap();
        assert_eq!(g["format"], format, "{file}");
        assert!(g.get("notes").is_none(), "{g}");
        assert_eq!(g["volume_source"], "shape");
        assert_eq!(g["nodes"], built["network"]["nodes"]);
        assert_eq!(g["springs"], built["network"]["springs"]);
        assert!(g["fingerprint"].as_str().unwrap().starts_with("sha256:"));
        // the network written again is the one read, to the bit
        assert_eq!(
            arrays(&again_out.join("scene-1.json")),
            arrays(&built_out.join("scene-1.json")),
            "{tag} {file}"
        );
        // and its constants taken as they are (no material target) give
        // the same moduli too
        let as_is = json!({
            "network": {"kind": "given", "file": file},
            "shape": shape,
            "material": {},
            "scenes": [{"kind": "moduli"}],
        });
        let as_is = run_in(&dir, &format!("as-is-{file}.json"), &as_is, None);
        assert_eq!(as_is["material"]["calibration"]["method"], "none");
        assert_eq!(
            as_is["scenes"][0]["elastic_tensor"], built["scenes"][0]["elastic_tensor"],
            "{tag} {file}"
        );
        assert_eq!(as_is["given"]["fingerprint"], g["fingerprint"]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn clamped(dim: usize, depth: f64) -> Value {
    let fix: Value = if dim == 3 {
        json!(["x", "y", "z"])
    } else {
        json!(["x", "y"])
    };
    let force = json!([0, -0.05, 0]);
    json!({
        "kind": "load",
        "supports": [{"region": {"plane": {"axis": "x", "side": "min", "depth": depth}}, "fix": fix}],
        "loads": [{"region": {"plane": {"axis": "x", "side": "max", "depth": depth}}, "force": force}],
        "error_estimate": false
    })
}

#[test]
fn a_cubic_network_exported_and_read_back_is_the_same_to_the_bit() {
    round_trip(
        "cubic",
        json!({"kind": "cubic", "spacing": 0.5}),
        json!({"kind": "box", "size": [3, 1, 1]}),
        json!({"youngs_modulus": 250}),
        clamped(3, 0.3),
    );
}

#[test]
fn a_random_network_exported_and_read_back_is_the_same_to_the_bit() {
    round_trip(
        "random",
        json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "nodes": 100, "seed": 3}),
        json!({"kind": "box", "size": [6, 4, 4]}),
        json!({"youngs_modulus": 100}),
        clamped(3, 1.5),
    );
}

#[test]
fn a_triangular_network_with_angles_exported_and_read_back_is_the_same_to_the_bit() {
    round_trip(
        "triangular",
        json!({"kind": "triangular", "spacing": 0.5, "angular": 0.2}),
        json!({"kind": "rectangle", "size": [4, 2]}),
        json!({"youngs_modulus": 50}),
        clamped(2, 0.3),
    );
}

/// A unit cube of 8 nodes and its 12 edges, 12 face diagonals and 4 body
/// diagonals: rigid.
fn cube() -> (Vec<[f64; 3]>, Vec<[u32; 2]>) {
    let nodes: Vec<[f64; 3]> = (0..8)
        .map(|k| [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64])
        .collect();
    let mut springs = Vec::new();
    for i in 0..8u32 {
        for j in i + 1..8 {
            springs.push([i, j]);
        }
    }
    (nodes, springs)
}

#[test]
fn an_inline_network_takes_its_volume_from_the_shape_or_else_its_hull() {
    let (nodes, springs) = cube();
    let dir = temp_dir("inline");
    let job = |shape: Option<Value>| {
        let mut j = json!({
            "network": {"kind": "given", "nodes": nodes, "springs": springs},
            "material": {"youngs_modulus": 10},
            "scenes": [{"kind": "moduli"}],
        });
        if let Some(s) = shape {
            j["shape"] = s;
        }
        j
    };
    let hull = run_in(&dir, "hull.json", &job(None), None);
    let g = &hull["given"];
    assert_eq!(g["source"], "inline");
    assert_eq!(g["volume_source"], "convex_hull");
    assert!((g["volume"].as_f64().unwrap() - 1.0).abs() < 1e-12, "{g}");
    assert_eq!(g["nodes"], 8);
    assert_eq!(g["springs"], 28);
    assert_eq!(hull["network"]["components"], 1);
    assert_eq!(hull["network"]["floppy_nodes"], 0);
    assert!(g["cauchy"].as_str().unwrap().contains("1/4"), "{g}");
    // eq20: one k for all springs, E as asked
    let e = hull["scenes"][0]["eq20"]["youngs_modulus"]
        .as_f64()
        .unwrap();
    assert!((e - 10.0).abs() < 1e-9, "{e}");
    // the shape's volume instead: a box twice the hull's, so k doubles
    let boxed = run_in(
        &dir,
        "box.json",
        &job(Some(json!({"kind": "box", "size": [2, 1, 1]}))),
        None,
    );
    assert_eq!(boxed["given"]["volume_source"], "shape");
    assert_eq!(boxed["given"]["volume"], 2.0);
    let k = |v: &Value| v["material"]["spring_constant"].as_f64().unwrap();
    assert!((k(&boxed) / k(&hull) - 2.0).abs() < 1e-12);
    // the same content, the same fingerprint (the default masses, which
    // follow the volume, are not the content)
    assert_eq!(boxed["given"]["fingerprint"], g["fingerprint"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scale_keeps_the_given_ratios_and_eq20_makes_them_one() {
    let (nodes, springs) = cube();
    let ks: Vec<f64> = (0..springs.len()).map(|s| 1.0 + (s % 3) as f64).collect();
    let dir = temp_dir("scale");
    let job = |calibration: &str| {
        json!({
            "network": {"kind": "given", "nodes": nodes, "springs": springs, "spring_constants": ks},
            "material": {"youngs_modulus": 10, "calibration": calibration},
            "scenes": [{"kind": "moduli"}],
            "artifacts": ["json"],
        })
    };
    for calibration in ["eq20", "scale"] {
        let v = run_in(
            &dir,
            &format!("{calibration}.json"),
            &job(calibration),
            None,
        );
        assert_eq!(v["material"]["calibration"]["method"], calibration);
        let e = v["scenes"][0]["eq20"]["youngs_modulus"].as_f64().unwrap();
        assert!((e - 10.0).abs() < 1e-9, "{calibration} {e}");
    }
    let (f, m) = refused(&job("homogenized"));
    assert_eq!(f, "material.calibration");
    assert!(m.contains("periodic cell"), "{m}");
    // scale is for given networks
    let (f, _) = refused(&json!({
        "network": {"kind": "cubic", "spacing": 0.5},
        "shape": {"kind": "box", "size": [2, 1, 1]},
        "material": {"youngs_modulus": 10, "calibration": "scale"},
        "scenes": []
    }));
    assert_eq!(f, "material.calibration");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_given_networks_are_refused_naming_the_field_the_count_and_the_first_offender() {
    let (nodes, springs) = cube();
    let with = |f: &dyn Fn(&mut Value)| {
        let mut j = json!({
            "network": {"kind": "given", "nodes": nodes, "springs": springs},
            "material": {"youngs_modulus": 10},
            "scenes": [{"kind": "moduli"}],
        });
        f(&mut j["network"]);
        refused(&j)
    };
    let (f, m) = with(&|n| {
        n["springs"].as_array_mut().unwrap().push(json!([3, 8]));
        n["springs"].as_array_mut().unwrap().push(json!([9, 1]));
    });
    assert_eq!(f, "network.springs");
    assert!(m.contains("2 of 30 springs"), "{m}");
    assert!(m.contains("springs[28] = [3, 8]"), "{m}");
    let (f, m) = with(&|n| n["springs"].as_array_mut().unwrap().push(json!([4, 4])));
    assert_eq!(f, "network.springs");
    assert!(m.contains("to itself") && m.contains("springs[28]"), "{m}");
    let (f, m) = with(&|n| n["springs"].as_array_mut().unwrap().push(json!([7, 0])));
    assert_eq!(f, "network.springs");
    assert!(m.contains("springs[28] = [7, 0] repeats springs[6]"), "{m}");
    let (f, m) = with(&|n| n["nodes"][5] = json!([0, 0, 0]));
    assert_eq!(f, "network.springs");
    assert!(m.contains("zero length"), "{m}");
    let (f, m) = with(&|n| n["nodes"][2] = json!([0, 1]));
    assert_eq!(f, "network.nodes");
    assert!(m.contains("nodes[2]"), "{m}");
    let (f, m) = with(&|n| n["masses"] = json!([1, 2]));
    assert_eq!(f, "network.masses");
    assert!(m.contains("8 nodes"), "{m}");
    let (f, m) = with(&|n| n["spring_constants"] = json!(vec![-1.0; 28]));
    assert_eq!(f, "network.spring_constants");
    assert!(m.contains("28 of 28"), "{m}");
    let (f, m) = with(&|n| n["file"] = json!("x.json"));
    assert_eq!(f, "network.file");
    assert!(m.contains("one way"), "{m}");
    // the limits, from the counts before any check
    let dir = temp_dir("limits");
    let job = json!({
        "network": {"kind": "given", "nodes": nodes, "springs": springs},
        "material": {"youngs_modulus": 10},
        "scenes": [{"kind": "moduli"}],
    });
    std::fs::write(dir.join("job.json"), job.to_string()).unwrap();
    let res = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q", "--compact", "--max-springs", "20"])
        .arg(dir.join("job.json"))
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(2));
    let v: Value = serde_json::from_slice(&res.stdout).unwrap();
    assert_eq!(v["error"]["field"], "network.springs", "{v}");
    assert_eq!(v["error"]["code"], "job_too_big", "{v}");
    let _ = std::fs::remove_dir_all(&dir);
    // a flat network has no hull volume
    let (f, m) = refused(&json!({
        "network": {"kind": "given", "nodes": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "springs": [[0, 1], [1, 2], [0, 2]]},
        "material": {"youngs_modulus": 10},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(f, "network.nodes");
    assert!(m.contains("give the object as `shape`"), "{m}");
}

#[test]
fn scenes_on_given_networks_are_refused_where_they_do_not_fit() {
    let (nodes, springs) = cube();
    let job = |shape: Option<Value>, scene: Value| {
        let mut j = json!({
            "network": {"kind": "given", "nodes": nodes, "springs": springs},
            "material": {"youngs_modulus": 10},
            "scenes": [scene],
        });
        if let Some(s) = shape {
            j["shape"] = s;
        }
        j
    };
    // the hull is no object to load
    let (f, m) = refused(&job(None, json!({"kind": "uniaxial"})));
    assert_eq!(f, "scenes[0].kind");
    assert!(m.contains("`shape`"), "{m}");
    // a box the nodes do not fill
    let (f, m) = refused(&job(
        Some(json!({"kind": "box", "size": [4, 1, 1]})),
        json!({"kind": "uniaxial"}),
    ));
    assert_eq!(f, "scenes[0].kind");
    assert!(
        m.contains("fill the box") && m.contains("max x face"),
        "{m}"
    );
    // nodes outside the shape
    let (f, m) = refused(&job(
        Some(json!({"kind": "box", "size": [0.5, 1, 1]})),
        json!({"kind": "moduli"}),
    ));
    assert_eq!(f, "shape");
    assert!(m.contains("4 of 8 nodes lie outside"), "{m}");
    // load needs its error estimate off
    let (f, _) = refused(&job(
        Some(json!({"kind": "box", "size": [1, 1, 1]})),
        json!({"kind": "load", "supports": [{"region": {"plane": {"axis": "x", "side": "min", "depth": 0.1}}, "fix": ["x", "y", "z"]}]}),
    ));
    assert_eq!(f, "scenes[0].error_estimate");
    let (f, _) = refused(&job(
        Some(json!({"kind": "box", "size": [1, 1, 1]})),
        json!({"kind": "drying", "shrinkage": 0.05, "threshold": 0.01}),
    ));
    assert_eq!(f, "scenes[0].kind");
    // uniaxial on a box its nodes fill runs: a lattice of 9 x 3 x 3 nodes
    // with springs to the nearest and the face-diagonal neighbours
    let mut nodes = Vec::new();
    for x in 0..9 {
        for y in 0..3 {
            for z in 0..3 {
                nodes.push([
                    0.25 + 0.5 * x as f64,
                    0.25 + 0.5 * y as f64,
                    0.25 + 0.5 * z as f64,
                ]);
            }
        }
    }
    let mut springs = Vec::new();
    for i in 0..nodes.len() {
        for j in i + 1..nodes.len() {
            let d2: f64 = (0..3).map(|c| (nodes[i][c] - nodes[j][c]).powi(2)).sum();
            if d2 < 0.5 + 1e-9 {
                springs.push([i, j]);
            }
        }
    }
    let dir = temp_dir("uniaxial");
    let v = run_in(
        &dir,
        "u.json",
        &json!({
            "network": {"kind": "given", "nodes": nodes, "springs": springs},
            "shape": {"kind": "box", "size": [4.5, 1.5, 1.5]},
            "material": {"youngs_modulus": 10},
            "scenes": [{"kind": "uniaxial", "axis": "x", "grip_depth": 0.5}],
        }),
        None,
    );
    assert!(
        v["scenes"][0]["youngs_modulus"].as_f64().unwrap() > 0.0,
        "{v}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_generated_network_still_needs_its_shape() {
    let (f, m) = refused(&json!({
        "network": {"kind": "cubic", "spacing": 0.5},
        "material": {"youngs_modulus": 10},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(f, "shape");
    assert!(m.contains("only a given network"), "{m}");
}

#[test]
fn inline_angles_rest_at_their_given_angles() {
    // a triangular sheet with angular springs, exported, given inline with
    // its rest lengths and angles left to their defaults (as given)
    let dir = temp_dir("angles");
    let out = dir.join("out");
    let built = json!({
        "network": {"kind": "triangular", "spacing": 0.5, "angular": 0.2},
        "shape": {"kind": "rectangle", "size": [3, 2]},
        "material": {"youngs_modulus": 50},
        "scenes": [clamped(2, 0.3)],
        "artifacts": ["json"],
    });
    run_in(&dir, "built.json", &built, Some(&out));
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene-0.json")).unwrap()).unwrap();
    let springs: Vec<Value> = v["springs"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| json!([r[0], r[1]]))
        .collect();
    let ks: Vec<Value> = v["springs"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r[2].clone())
        .collect();
    let angles: Vec<Value> = v["angles"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| json!([r[1], r[0], r[2]]))
        .collect();
    let betas: Vec<Value> = v["angles"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r[3].clone())
        .collect();
    // held at one end and not loaded: at rest, nothing moves
    let mut still = clamped(2, 0.3);
    still["loads"] = json!([]);
    let inline = json!({
        "network": {"kind": "given", "nodes": v["positions"], "springs": springs,
                    "spring_constants": ks, "angles": angles, "angle_constants": betas},
        "shape": {"kind": "rectangle", "size": [3, 2]},
        "material": {},
        "scenes": [{"kind": "moduli"}, still],
    });
    let r = run_in(&dir, "inline.json", &inline, None);
    assert_eq!(
        r["given"]["angular_springs"].as_u64().unwrap(),
        angles.len() as u64
    );
    let moved = r["scenes"][1]["max_displacement"]["magnitude"]
        .as_f64()
        .unwrap();
    assert!(moved < 1e-12, "{moved}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_network_file_over_the_limits_is_refused_from_its_counts() {
    for file in [
        "given-file-json.json",
        "given-file-npz.json",
        "given-file-lammps.json",
    ] {
        let path = format!("{}/api/examples/{file}", env!("CARGO_MANIFEST_DIR"));
        let res = Command::new(env!("CARGO_BIN_EXE_msm"))
            .args(["run", "-q", "--compact", "--max-springs", "100"])
            .arg(&path)
            .output()
            .unwrap();
        assert_eq!(res.status.code(), Some(2), "{file}");
        let v: Value = serde_json::from_slice(&res.stdout).unwrap();
        assert_eq!(v["error"]["code"], "job_too_big", "{file}: {v}");
        assert_eq!(v["error"]["field"], "network.file", "{file}: {v}");
        assert!(
            v["error"]["message"]
                .as_str()
                .unwrap()
                .contains("213 springs"),
            "{file}: {v}"
        );
    }
}

/// The unit cube in five tetrahedra (corner v at x = v & 1, y = v >> 1 & 1,
/// z = v >> 2 & 1): the central one and one at each of four alternate
/// corners.
fn five_tets() -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let nodes: Vec<[f64; 3]> = (0..8)
        .map(|k| [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64])
        .collect();
    let tets = vec![
        [1, 2, 4, 7],
        [0, 1, 2, 4],
        [3, 1, 2, 7],
        [5, 1, 4, 7],
        [6, 2, 4, 7],
    ];
    (nodes, tets)
}

#[test]
fn an_inline_tet_mesh_has_its_edges_as_springs_and_its_cells_as_volume() {
    let (nodes, tets) = five_tets();
    let dir = temp_dir("tets");
    // a shape twice the cells' volume beside it: the cells still decide V
    let job = json!({
        "network": {"kind": "given", "nodes": nodes, "tetrahedra": tets},
        "shape": {"kind": "box", "size": [1, 1, 1]},
        "material": {},
        "scenes": [{"kind": "moduli"}],
    });
    let v = run_in(&dir, "tets.json", &job, None);
    let g = &v["given"];
    assert_eq!(g["volume_source"], "tetrahedra");
    assert!((g["volume"].as_f64().unwrap() - 1.0).abs() < 1e-15, "{g}");
    // the unique edges: 12 of the cube and one diagonal per face
    assert_eq!(g["springs"], 18);
    // the Born tensor, computed here from the edge list:
    // C_abcd = (1/V) sum k L^2 n_a n_b n_c n_d, k = 1
    let mut edges = std::collections::BTreeSet::new();
    for t in &tets {
        for a in 0..4 {
            for b in a + 1..4 {
                edges.insert((t[a].min(t[b]), t[a].max(t[b])));
            }
        }
    }
    let voigt = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
    let mut c = [[0.0f64; 6]; 6];
    let mut sum_l2 = 0.0;
    for &(i, j) in &edges {
        let d: Vec<f64> = (0..3)
            .map(|x| nodes[j as usize][x] - nodes[i as usize][x])
            .collect();
        let l2: f64 = d.iter().map(|x| x * x).sum();
        sum_l2 += l2;
        for (p, &(a, b)) in voigt.iter().enumerate() {
            for (q, &(e, f)) in voigt.iter().enumerate() {
                c[p][q] += d[a] * d[b] * d[e] * d[f] / l2;
            }
        }
    }
    let got = &v["scenes"][0]["elastic_tensor"];
    for p in 0..6 {
        for q in 0..6 {
            let x = got[p][q].as_f64().unwrap();
            assert!(
                (x - c[p][q]).abs() < 1e-12,
                "C[{p}][{q}] = {x}, {}",
                c[p][q]
            );
        }
    }
    // Eq. 20: E = sum k L^2 / (6 V)
    let e = v["scenes"][0]["eq20"]["youngs_modulus"].as_f64().unwrap();
    assert!((e - sum_l2 / 6.0).abs() < 1e-12, "{e}");
    // a flat cell is refused, naming it
    let mut flat = nodes.clone();
    flat.push([0.5, 0.5, 0.0]);
    let mut bad = tets.clone();
    bad.push([0, 1, 3, 8]);
    let (field, msg) = refused(&json!({
        "network": {"kind": "given", "nodes": flat, "tetrahedra": bad},
        "material": {},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(field, "network.tetrahedra");
    assert!(
        msg.contains("1 of 6") && msg.contains("tetrahedra[5]"),
        "{msg}"
    );
    let mut missing = tets.clone();
    missing[2][3] = 9;
    let (field, msg) = refused(&json!({
        "network": {"kind": "given", "nodes": nodes, "tetrahedra": missing},
        "material": {},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(field, "network.tetrahedra");
    assert!(msg.contains("tetrahedra[2]"), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn van_gelder_gives_a_kuhn_mesh_its_closed_form_born_tensor() {
    // k_e = E sum_{T around e} V_T / L_e^2 makes the Born tensor
    // C = (E/V) sum_T V_T sum_{e in T} n_e^4: every Kuhn cell has one edge
    // along each axis, two of the three face diagonals x+y, y+z, x+z (each
    // in 4 of the 6 cells) and the body diagonal, so on any block of whole
    // cubes, its surface included,
    // C / E = sum_axes n^4 + (2/3) sum_face diagonals n^4 + n_body^4:
    // C11 = 13/9 E, C12 = C44 = 5/18 E, and trigonal terms (C_xxxy = 5/18 E)
    let (nodes, tets) = grids::kuhn([3, 2, 2], 1.0);
    let dir = temp_dir("van-gelder");
    let e = 40.0;
    let job = json!({
        "network": {"kind": "given", "nodes": nodes, "tetrahedra": tets},
        "material": {"youngs_modulus": e, "calibration": "van_gelder"},
        "scenes": [{"kind": "moduli"}],
    });
    let v = run_in(&dir, "kuhn.json", &job, None);
    let cal = &v["material"]["calibration"];
    assert_eq!(cal["method"], "van_gelder", "{cal}");
    // the constants differ: a body diagonal in 6 cells (V 1/6 each, L^2 3)
    // has k = E/3; an inner axis edge in 6 cells k = E; a face diagonal in
    // 4 inner cells k = E/3; a surface edge fewer
    let k = &cal["constants"];
    assert!((k["max"].as_f64().unwrap() - e).abs() < 1e-12, "{k}");
    assert!(k["relative_std"].as_f64().unwrap() > 0.1, "{k}");
    let dirs: Vec<([f64; 3], f64)> = vec![
        ([1.0, 0.0, 0.0], 1.0),
        ([0.0, 1.0, 0.0], 1.0),
        ([0.0, 0.0, 1.0], 1.0),
        ([1.0, 1.0, 0.0], 2.0 / 3.0),
        ([0.0, 1.0, 1.0], 2.0 / 3.0),
        ([1.0, 0.0, 1.0], 2.0 / 3.0),
        ([1.0, 1.0, 1.0], 1.0),
    ];
    let voigt = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
    let mut c = [[0.0f64; 6]; 6];
    for (d, w) in &dirs {
        let l = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        let n: Vec<f64> = d.iter().map(|x| x / l).collect();
        for (p, &(a, b)) in voigt.iter().enumerate() {
            for (q, &(x, y)) in voigt.iter().enumerate() {
                c[p][q] += e * w * n[a] * n[b] * n[x] * n[y];
            }
        }
    }
    assert!((c[0][0] - 13.0 / 9.0 * e).abs() < 1e-12);
    assert!((c[0][1] - 5.0 / 18.0 * e).abs() < 1e-12);
    assert!((c[5][5] - 5.0 / 18.0 * e).abs() < 1e-12);
    let m = &v["scenes"][0];
    let got = &m["elastic_tensor"];
    for p in 0..6 {
        for q in 0..6 {
            let x = got[p][q].as_f64().unwrap();
            assert!(
                (x - c[p][q]).abs() < 1e-12 * e,
                "C[{p}][{q}] = {x}, closed form {}",
                c[p][q]
            );
        }
    }
    // its isotropic projection is the target, nu the Cauchy 1/4
    let iso = m["youngs_modulus"].as_f64().unwrap();
    assert!((iso / e - 1.0).abs() < 1e-13, "{iso}");
    assert!((m["poisson_ratio"].as_f64().unwrap() - 0.25).abs() < 1e-13);
    // eq20 on the same mesh: the same isotropic E, another tensor
    let mut job = job.clone();
    job["material"]["calibration"] = json!("eq20");
    let u = run_in(&dir, "kuhn-eq20.json", &job, None);
    let iso20 = u["scenes"][0]["youngs_modulus"].as_f64().unwrap();
    assert!((iso20 / e - 1.0).abs() < 1e-12, "{iso20}");
    let c11 = u["scenes"][0]["elastic_tensor"][0][0].as_f64().unwrap();
    assert!((c11 - c[0][0]).abs() > 1e-3 * e, "{c11}");
    // the cube in 5 cells: each axis edge in 2 corner cells (V 1/6), each
    // face diagonal in 2 corner cells and the central one (V 1/3): C =
    // (2/3) E [sum_axes n^4 + sum_6 face diagonals n^4], cubic:
    // C11 = 4/3 E, C12 = C44 = 1/3 E, no trigonal term
    let (nodes, tets) = five_tets();
    let job = json!({
        "network": {"kind": "given", "nodes": nodes, "tetrahedra": tets},
        "material": {"youngs_modulus": e, "calibration": "van_gelder"},
        "scenes": [{"kind": "moduli"}],
    });
    let v = run_in(&dir, "five.json", &job, None);
    let got = &v["scenes"][0]["elastic_tensor"];
    let at = |p: usize, q: usize| got[p][q].as_f64().unwrap();
    for p in 0..6 {
        for q in 0..6 {
            let want = match (p, q) {
                _ if p == q && p < 3 => 4.0 / 3.0 * e,
                _ if p == q => e / 3.0,
                _ if p < 3 && q < 3 => e / 3.0,
                _ => 0.0,
            };
            assert!(
                (at(p, q) - want).abs() < 1e-12 * e,
                "C[{p}][{q}] = {}",
                at(p, q)
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn van_gelder_is_refused_without_tetrahedra_or_a_target() {
    let (nodes, tets) = five_tets();
    // a built network
    let (field, msg) = refused(&json!({
        "network": {"kind": "cubic", "spacing": 0.5},
        "shape": {"kind": "box", "size": [2, 1, 1]},
        "material": {"youngs_modulus": 1, "calibration": "van_gelder"},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(field, "material.calibration");
    assert!(msg.contains("no tetrahedra"), "{msg}");
    // a given network without cells
    let (cn, cs) = cube();
    let (field, msg) = refused(&json!({
        "network": {"kind": "given", "nodes": cn, "springs": cs},
        "material": {"youngs_modulus": 1, "calibration": "van_gelder"},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(field, "material.calibration");
    assert!(msg.contains("without tetrahedra"), "{msg}");
    // no target E
    let (field, msg) = refused(&json!({
        "network": {"kind": "given", "nodes": nodes, "tetrahedra": tets},
        "material": {"spring_constant": 1, "calibration": "van_gelder"},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(field, "material.calibration");
    assert!(msg.contains("youngs_modulus"), "{msg}");
    // springs that are not the cells' edges
    let mut springs: Vec<[u32; 2]> = vec![[0, 1], [0, 2], [0, 4], [1, 2], [1, 4], [2, 4]];
    springs.push([0, 7]);
    let (field, msg) = refused(&json!({
        "network": {"kind": "given", "nodes": nodes, "springs": springs, "tetrahedra": tets},
        "material": {"youngs_modulus": 1, "calibration": "van_gelder"},
        "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(field, "material.calibration");
    assert!(
        msg.contains("have no spring") && msg.contains("tetrahedra[0]"),
        "{msg}"
    );
}

#[test]
fn uniaxial_measures_a_kuhn_box_under_eq20_and_van_gelder() {
    // a box two cells across: the transverse fit has one node row inside
    // its 80% band and takes the whole width. Both calibrations give the
    // isotropic E of the target, and different tensors. Every node of a
    // Kuhn mesh is a centre of inversion of its springs (one node per cube,
    // the same star around each), so the affine field is in equilibrium in
    // the bulk: uniaxial measures the Born E_x = 1/S11 and nu = -S12/S11 up
    // to surface effects, not the target
    let (nodes, tets) = grids::kuhn([10, 2, 2], 1.0);
    let dir = temp_dir("kuhn-uniaxial");
    let e = 40.0;
    let mut measured = Vec::new();
    for calibration in ["eq20", "van_gelder"] {
        let job = json!({
            "network": {"kind": "given", "nodes": nodes, "tetrahedra": tets},
            "shape": {"kind": "box", "size": [10, 2, 2]},
            "material": {"youngs_modulus": e, "calibration": calibration},
            "scenes": [{"kind": "moduli"}, {"kind": "uniaxial", "axis": "x"}],
        });
        let v = run_in(&dir, &format!("{calibration}.json"), &job, None);
        let m = &v["scenes"][0];
        let u = &v["scenes"][1];
        let iso = m["youngs_modulus"].as_f64().unwrap();
        assert!((iso / e - 1.0).abs() < 1e-12, "{calibration}: {iso}");
        let c = &m["elastic_tensor"];
        let s = nalgebra::Matrix6::from_fn(|p, q| c[p][q].as_f64().unwrap())
            .try_inverse()
            .unwrap();
        let (born_x, born_nu) = (1.0 / s[(0, 0)], -s[(0, 1)] / s[(0, 0)]);
        let ux = u["youngs_modulus"].as_f64().unwrap();
        let nu = u["poisson_ratio"].as_f64().unwrap();
        assert!(
            (ux / born_x - 1.0).abs() < 0.01,
            "{calibration}: uniaxial E_x {ux}, Born {born_x}"
        );
        assert!(
            (nu - born_nu).abs() < 0.02,
            "{calibration}: uniaxial nu {nu}, Born {born_nu}"
        );
        measured.push(ux);
    }
    // per edge, van_gelder is nearer the target along the axis than one k
    // (docs/physics.md 3.8 tables both: Born 1/S11 = 0.85 E and 1.03 E)
    assert!(
        (measured[1] / e - 1.0).abs() < (measured[0] / e - 1.0).abs(),
        "{measured:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_delaunay_mesh_of_random_points_relaxes_below_its_born_modulus() {
    // the Delaunay cells of random points seeded as a mesher seeds a block
    // (tests/support/delaunay.rs checks that they fill it): for every seed,
    // both calibrations give the isotropic Born E of the target (van_gelder
    // on any tet mesh, eq20 by construction), and the disordered network
    // relaxes: uniaxial measures less than the affine E_x = 1/S11. Grips
    // two spacings deep: the default, 1.5 times the longest spring (here a
    // long edge on a face), leaves too short a free region in 3 lengths
    let dir = temp_dir("delaunay");
    let (e, size) = (40.0, [3.0, 1.0, 1.0]);
    for seed in 1..=3 {
        let (nodes, tets) = delaunay::block(size, 0.25, seed);
        for calibration in ["eq20", "van_gelder"] {
            let job = json!({
                "network": {"kind": "given", "nodes": nodes, "tetrahedra": tets},
                "shape": {"kind": "box", "size": size},
                "material": {"youngs_modulus": e, "calibration": calibration},
                "scenes": [{"kind": "moduli"}, {"kind": "uniaxial", "axis": "x", "grip_depth": 0.5}],
            });
            let v = run_in(&dir, &format!("{calibration}-{seed}.json"), &job, None);
            let at = format!("seed {seed}, {calibration}");
            assert_eq!(v["given"]["volume_source"], "tetrahedra", "{at}");
            assert!(
                (v["given"]["volume"].as_f64().unwrap() - 3.0).abs() < 1e-9,
                "{at}"
            );
            let m = &v["scenes"][0];
            let iso = m["youngs_modulus"].as_f64().unwrap();
            assert!((iso / e - 1.0).abs() < 1e-12, "{at}: {iso}");
            let c = &m["elastic_tensor"];
            let s = nalgebra::Matrix6::from_fn(|p, q| c[p][q].as_f64().unwrap())
                .try_inverse()
                .unwrap();
            let ux = v["scenes"][1]["youngs_modulus"].as_f64().unwrap();
            assert!(
                ux > 0.0 && ux < 1.0 / s[(0, 0)],
                "{at}: uniaxial {ux}, Born {}",
                1.0 / s[(0, 0)]
            );
            let nu = v["scenes"][1]["poisson_ratio"].as_f64().unwrap();
            assert!(nu > 0.0 && nu < 0.5, "{at}: nu {nu}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
