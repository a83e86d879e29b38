//! Which calibration for a tet mesh network (docs/physics.md 3.8, the
//! table): one 6 x 2 x 2 block meshed in the styles of three meshers, each
//! calibrated by `eq20` (one k) and `van_gelder` (k_e = E sum V_T / L_e^2)
//! to E = 100, then assessed by `moduli` (the Born tensor: its isotropic E,
//! E along x = 1/S11, the isotropy deviation) and measured by `uniaxial`
//! along x (E and nu), through the job runner as `msm run` does. `scale`
//! needs given constants, which these meshes have none of.
//!
//! The meshes: a cube grid cut into the 6 Kuhn tetrahedra per cube, and into
//! 5 per cube (mirrored in alternate cubes, so that faces match); the
//! Delaunay tetrahedralisation of random points seeded as a mesher does
//! (corners, edges, faces, inside; tests/support/delaunay.rs), three seeds;
//! and a TetGen quality mesh of the box (`-pq1.414a`, read back through
//! msm's TetGen reader) when Debian's `tetgen` is on PATH
//! (`apt-get install tetgen`), else a row saying it was skipped.
//!
//! `cargo bench --bench tets`

#[path = "../tests/support/delaunay.rs"]
mod delaunay;
#[path = "../tests/support/grids.rs"]
mod grids;

use msm::control::Control;
use msm::job::{self, limits::Limits, sources::Sources};
use serde_json::{json, Value};
use std::path::Path;

const SIZE: [f64; 3] = [6.0, 2.0, 2.0];
const H: f64 = 0.25;
const E: f64 = 100.0;

type Mesh = delaunay::Mesh;

/// TetGen's quality mesh of the box (a .poly of its 8 corners and 6
/// faces): cells of at most the grid's Kuhn cells' volume times 2 (`-a`),
/// radius-edge ratio at most 1.414 (`-q`). Its .node and .ele files, in
/// `dir`, or None when `tetgen` is not installed.
fn tetgen_quality(dir: &Path) -> Option<String> {
    let mut poly = String::from("8 3 0 0\n");
    for v in 0..8 {
        let p: [f64; 3] = std::array::from_fn(|c| if v >> c & 1 == 1 { SIZE[c] } else { 0.0 });
        poly += &format!("{} {} {} {}\n", v + 1, p[0], p[1], p[2]);
    }
    // corners v = x + 2y + 4z (1-based in the file); faces x = 0, x = max, ...
    poly += "6 0\n";
    for f in [
        [0, 2, 6, 4],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 5, 7, 6],
    ] {
        poly += &format!("1\n4 {} {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1, f[3] + 1);
    }
    poly += "0\n0\n";
    std::fs::write(dir.join("box.poly"), poly).unwrap();
    let max_volume = 2.0 * H.powi(3) / 6.0;
    let status = std::process::Command::new("tetgen")
        .arg(format!("-pq1.414a{max_volume}Q"))
        .arg(dir.join("box.poly"))
        .stdout(std::process::Stdio::null())
        .status()
        .ok()?;
    assert!(status.success(), "tetgen failed: {status}");
    Some("box.1.node".into())
}

/// E along x of a Voigt tensor (engineering shear strains): 1 / S11.
fn e_along_x(c: &Value) -> f64 {
    let m = nalgebra::Matrix6::from_fn(|i, j| c[i][j].as_f64().unwrap());
    1.0 / m.try_inverse().map_or(f64::NAN, |s| s[(0, 0)])
}

fn row(dir: &Path, name: &str, network: Value, calibration: &str) {
    let spec = json!({
        "network": network,
        "shape": {"kind": "box", "size": SIZE},
        "material": {"youngs_modulus": E, "calibration": calibration},
        "scenes": [{"kind": "moduli"}, {"kind": "uniaxial", "axis": "x"}],
    });
    let limits = Limits::default();
    let plan = match job::admit_in(&spec.to_string(), &limits, None, &Sources::local(dir)) {
        Ok(p) => p,
        Err(e) => {
            println!(
                "| {name} | | | | {calibration} | refused: {} |",
                e.message()
            );
            return;
        }
    };
    let ctl = Control::silent();
    let r = msm::pipeline::run(&plan, &ctl, &mut |_, _| {}, None).unwrap();
    let r = serde_json::to_value(r).unwrap();
    let given = &r["given"];
    let (m, u) = (&r["scenes"][0], &r["scenes"][1]);
    let born_x = e_along_x(&m["elastic_tensor"]);
    let iso = m["youngs_modulus"].as_f64().unwrap();
    let ux = u["youngs_modulus"].as_f64().unwrap();
    let nu = u["poisson_ratio"].as_f64().unwrap();
    let dev = m["isotropy"]["relative_deviation"].as_f64().unwrap();
    let net = &r["network"];
    let shortest = net["min_length"].as_f64().unwrap() / net["mean_length"].as_f64().unwrap();
    let spread = r["material"]["calibration"]["constants"]["relative_std"]
        .as_f64()
        .map_or("0".to_string(), |s| format!("{s:.2}"));
    println!(
        "| {name} | {} | {} | {shortest:.1e} | {calibration} | {spread} | {iso:.1} | {born_x:.1} | {ux:.1} | {:+.1}% | {:+.1}% | {nu:.3} | {dev:.3} |",
        given["nodes"], given["cells"]["tetrahedra"],
        100.0 * (ux / E - 1.0),
        100.0 * (ux / born_x - 1.0),
    );
}

fn inline((nodes, tets): &Mesh) -> Value {
    json!({"kind": "given", "nodes": nodes, "tetrahedra": tets})
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("msm-bench-tets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "block {} x {} x {}, spacing {H}, target E = {E}; uniaxial along x, strain -0.001, free ends",
        SIZE[0], SIZE[1], SIZE[2]
    );
    println!("| mesh | nodes | tets | shortest / mean spring | calibration | k std/mean | Born E (iso) | Born E_x | uniaxial E_x | vs target | vs Born E_x | uniaxial nu | isotropy deviation |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let cubes = SIZE.map(|s| (s / H).round() as usize);
    let mut meshes = vec![
        (
            "Kuhn 6-tet grid".to_string(),
            inline(&grids::kuhn(cubes, H)),
        ),
        ("5-tet grid".to_string(), inline(&grids::five(cubes, H))),
    ];
    for seed in 1..=3 {
        meshes.push((
            format!("Delaunay, random points, seed {seed}"),
            inline(&delaunay::block(SIZE, H, seed)),
        ));
    }
    match tetgen_quality(&dir) {
        Some(file) => meshes.push((
            "TetGen -pq1.414a".to_string(),
            json!({"kind": "given", "file": file}),
        )),
        None => println!("| TetGen | skipped: `tetgen` is not on PATH (apt-get install tetgen) |"),
    }
    for (name, network) in &meshes {
        for calibration in ["eq20", "van_gelder"] {
            row(&dir, name, network.clone(), calibration);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
