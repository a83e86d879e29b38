//! The nodes' lumped masses (`material.density`) of every kind of network,
//! and the result's `network.mass`: the total against rho V.

use msm::control::Control;
use msm::job::{self, limits::Limits};
use serde_json::{json, Value};

fn run(network: Value, shape: Value, density: f64) -> Value {
    let job = json!({
        "network": network,
        "shape": shape,
        "material": {"youngs_modulus": 10, "density": density},
        "scenes": [{"kind": "moduli"}],
    });
    let plan = job::admit(&job.to_string(), &Limits::default()).unwrap();
    let r = msm::pipeline::run(&plan, &Control::silent(), &mut |_, _| {}, None).unwrap();
    serde_json::to_value(r).unwrap()["network"].clone()
}

fn mass(net: &Value) -> (String, f64, f64) {
    let m = &net["mass"];
    (
        m["rule"].as_str().unwrap().to_string(),
        m["total"].as_f64().unwrap(),
        m["expected"].as_f64().unwrap(),
    )
}

#[test]
fn lattices_carry_rho_a3_per_node_or_per_cell_in_eighths() {
    let shape = json!({"kind": "box", "size": [3, 2, 2]});
    // node-centred: rho a^3 per node, N = 6 x 4 x 4 nodes filling the box
    let net = run(json!({"kind": "cubic", "spacing": 0.5}), shape.clone(), 2.0);
    let (rule, total, expected) = mass(&net);
    assert_eq!(rule, "lattice");
    assert!((expected - 24.0).abs() < 1e-12);
    let n = net["nodes"].as_f64().unwrap();
    assert!((total - 2.0 * 0.125 * n).abs() < 1e-12, "{total}");
    assert!((total / expected - 1.0).abs() < 1e-12, "{net}");
    // corner placement: each cell's mass in eighths to its corners
    let net = run(
        json!({"kind": "cubic", "spacing": 0.5, "placement": "corner"}),
        shape,
        2.0,
    );
    let (rule, total, _) = mass(&net);
    assert_eq!(rule, "corner");
    assert!((total - 24.0).abs() < 1e-12, "{total}");
    // a triangular sheet: rho a h per node
    let net = run(
        json!({"kind": "triangular", "spacing": 0.5}),
        json!({"kind": "rectangle", "size": [3, 2]}),
        1.0,
    );
    assert_eq!(mass(&net).0, "lattice");
}

#[test]
fn voronoi_masses_partition_a_box_for_every_seed_and_a_cylinder_to_its_sampling() {
    for seed in 0..3 {
        let random = json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.6,
            "density": 1.29, "seed": seed, "masses": "voronoi"});
        let net = run(
            random.clone(),
            json!({"kind": "box", "size": [4, 3, 3]}),
            1.5,
        );
        let (rule, total, expected) = mass(&net);
        assert_eq!(rule, "voronoi");
        // the cells of the nodes left after pruning still fill the box
        assert!(
            (total / expected - 1.0).abs() < 1e-9,
            "seed {seed}: {total} against {expected}"
        );
        let net = run(
            random.clone(),
            json!({"kind": "cylinder", "radius": 2, "height": 3}),
            1.5,
        );
        let (_, total, expected) = mass(&net);
        assert!(
            (total / expected - 1.0).abs() < 0.02,
            "seed {seed}: {total} against {expected}"
        );
        // uniform: rho V / N each, less what pruning took
        let mut uniform = random.clone();
        uniform["masses"] = json!("uniform");
        let net = run(uniform, json!({"kind": "box", "size": [4, 3, 3]}), 1.5);
        let (rule, total, expected) = mass(&net);
        assert_eq!(rule, "uniform");
        let pruned = net["pruned_nodes"].as_f64().unwrap();
        let n = net["nodes"].as_f64().unwrap();
        assert!(
            (total / expected - n / (n + pruned)).abs() < 1e-12,
            "seed {seed}"
        );
        // 2D: the cells partition the rectangle
        let flat = json!({"kind": "random", "min_distance": 0.8, "max_distance": 1.6,
            "density": 0.9, "seed": seed, "masses": "voronoi"});
        let net = run(flat, json!({"kind": "rectangle", "size": [5, 3]}), 1.0);
        let (_, total, expected) = mass(&net);
        assert!(
            (total / expected - 1.0).abs() < 1e-9,
            "seed {seed}: 2D {total} against {expected}"
        );
    }
}

#[test]
fn a_given_tet_mesh_shares_its_cells_volumes_and_given_masses_are_kept() {
    // the unit cube in five tetrahedra: a corner node is in one corner cell
    // (volume 1/6), the other four in three corner cells and the central
    // one (1/3)
    let nodes: Vec<[f64; 3]> = (0..8)
        .map(|k| [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64])
        .collect();
    let tets = [
        [1, 2, 4, 7],
        [0, 1, 2, 4],
        [3, 1, 2, 7],
        [5, 1, 4, 7],
        [6, 2, 4, 7],
    ];
    let net = run(
        json!({"kind": "given", "nodes": nodes, "tetrahedra": tets}),
        Value::Null,
        3.0,
    );
    let (rule, total, expected) = mass(&net);
    assert_eq!(rule, "cells");
    assert!(
        (total - 3.0).abs() < 1e-12 && (expected - 3.0).abs() < 1e-12,
        "{net}"
    );
    let net = run(
        json!({"kind": "given", "nodes": nodes, "tetrahedra": tets, "masses": [1, 1, 1, 1, 1, 1, 1, 1]}),
        Value::Null,
        3.0,
    );
    let (rule, total, _) = mass(&net);
    assert_eq!(rule, "given");
    assert_eq!(total, 8.0);
}
