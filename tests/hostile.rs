//! Fault injection against the real `msm serve`: hostile jobs covering every
//! size field, every scene's parameters and extreme numbers (the issue's two
//! examples among them). Each is refused with a 4xx whose body names the
//! field, or is admitted and ends `failed` within seconds; afterwards /health
//! is 200 and an ordinary job succeeds.

mod common;

use std::time::Instant;

use common::*;
use serde_json::{json, Value};

/// A valid job to mutate: a 4 x 1 x 1 bar.
fn bar() -> Value {
    serde_json::from_str(&example("bar-s18.json")).unwrap()
}

fn with(mut j: Value, path: &[&str], v: Value) -> Value {
    let mut at = &mut j;
    for p in &path[..path.len() - 1] {
        at = match p.parse::<usize>() {
            Ok(i) => &mut at[i],
            Err(_) => &mut at[*p],
        };
    }
    let last = path[path.len() - 1];
    match last.parse::<usize>() {
        Ok(i) => at[i] = v,
        Err(_) => at[last] = v,
    }
    j
}

fn scene(s: Value) -> Value {
    with(bar(), &["scenes"], json!([s]))
}

fn random(extra: Value) -> Value {
    let mut net =
        json!({"kind": "random", "min_distance": 1.0, "max_distance": 1.5, "density": 0.5});
    for (k, v) in extra.as_object().unwrap() {
        net[k] = v.clone();
    }
    json!({"network": net, "shape": {"kind": "box", "size": [10, 10, 10]},
        "material": {"youngs_modulus": 1}, "scenes": [{"kind": "moduli"}]})
}

fn sphere(scenes: Value) -> Value {
    json!({"network": {"kind": "cubic", "spacing": 1.0}, "shape": {"kind": "sphere", "radius": 3.0},
        "material": {"youngs_modulus": 1}, "scenes": scenes})
}

fn drying(extra: Value) -> Value {
    let mut s = json!({"kind": "drying", "steps": 2});
    for (k, v) in extra.as_object().unwrap() {
        s[k] = v.clone();
    }
    json!({"network": {"kind": "cubic", "spacing": 1.0}, "shape": {"kind": "box", "size": [4, 4, 2]},
        "material": {"youngs_modulus": 1}, "scenes": [s]})
}

enum Want {
    /// Refused with this status class and a body naming this field.
    Refused(&'static str),
    /// Admitted, then `failed`.
    Fails,
}
use Want::*;

fn cases() -> Vec<(&'static str, String, Want)> {
    let j = |v: Value| v.to_string();
    let huge_box = json!({"network": {"kind": "cubic", "spacing": 1e103},
        "shape": {"kind": "box", "size": [1e300, 1e300, 1e300]},
        "material": {"youngs_modulus": 1}, "scenes": [{"kind": "moduli"}]});
    vec![
        // the issue's two examples
        (
            "issue: homogenize of a 10000-wide random box",
            r#"{"network":{"kind":"random","min_distance":1,"max_distance":1.5,"density":0.5},"shape":{"kind":"box","size":[10,10,10]},"material":{"youngs_modulus":1},"scenes":[{"kind":"homogenize","size":10000}]}"#.into(),
            Refused("scenes[0].size"),
        ),
        ("issue: box 1e300 at spacing 1e103", j(huge_box.clone()), Refused("network.spacing")),
        (
            "sphere 1e300 at spacing 1e103",
            j(with(huge_box.clone(), &["shape"], json!({"kind": "sphere", "radius": 1e300}))),
            Refused("network.spacing"),
        ),
        (
            "cylinder of f64::MAX",
            j(with(huge_box, &["shape"], json!({"kind": "cylinder", "radius": f64::MAX, "height": 1e103}))),
            Refused("network.spacing"),
        ),
        // network sizes
        ("subnormal spacing", j(with(bar(), &["network", "spacing"], json!(5e-324))), Refused("network.spacing")),
        ("4e9 nodes", j(with(bar(), &["network", "spacing"], json!(0.001))), Refused("network")),
        ("spacing not a whole number of cells", j(with(bar(), &["network", "spacing"], json!(0.3))), Refused("network.spacing")),
        ("negative spacing", j(with(bar(), &["network", "spacing"], json!(-1))), Refused("network.spacing")),
        ("zero box side", j(with(bar(), &["shape", "size", "1"], json!(0))), Refused("shape.size[1]")),
        ("number beyond f64", bar().to_string().replace("0.25", "1e400"), Refused("network")),
        ("random: u64::MAX nodes", j(random(json!({"nodes": u64::MAX, "density": null}))), Refused("network.nodes")),
        ("random: density past jamming", j(random(json!({"density": 1e300}))), Refused("network.density")),
        ("random: min_distance 1e-300", j(random(json!({"min_distance": 1e-300, "density": 1.0}))), Refused("network.min_distance")),
        (
            "random: max_distance 1e300",
            j(random(json!({"max_distance": 1e300}))),
            Refused("network"),
        ),
        (
            "triangular: spacing 1e-300",
            j(json!({"network": {"kind": "triangular", "spacing": 1e-300}, "shape": {"kind": "rectangle", "size": [1, 1]},
                "material": {"youngs_modulus": 1}, "scenes": []})),
            Refused("network.spacing"),
        ),
        (
            "triangular: spacing beyond the disk",
            j(json!({"network": {"kind": "triangular", "spacing": 1e300}, "shape": {"kind": "disk", "radius": 1},
                "material": {"youngs_modulus": 1}, "scenes": []})),
            Refused("network.spacing"),
        ),
        // work bounds
        ("1000 scenes", j(with(bar(), &["scenes"], json!(vec![json!({"kind": "moduli"}); 1000]))), Refused("scenes")),
        ("solver iterations 1e15", j(with(bar(), &["solver"], json!({"max_iterations": 1_000_000_000_000_000u64}))), Refused("solver.max_iterations")),
        ("solver tolerance 0", j(with(bar(), &["solver"], json!({"tolerance": 0.0}))), Refused("solver.tolerance")),
        ("name of 300 characters", j(with(bar(), &["name"], json!("n".repeat(300)))), Refused("name")),
        // drying
        ("drying: 1e9 steps", j(drying(json!({"steps": 1_000_000_000}))), Refused("scenes[0].steps")),
        ("drying: fractional steps", j(drying(json!({"steps": 1.5}))), Refused("scenes[0].steps")),
        ("drying: u64::MAX breaks", j(drying(json!({"max_breaks": u64::MAX}))), Refused("scenes[0].max_breaks")),
        ("drying: shrinkage 1e300", j(drying(json!({"shrinkage": 1e300}))), Refused("scenes[0].shrinkage")),
        ("drying: batch 0", j(drying(json!({"batch": 0}))), Refused("scenes[0].batch")),
        ("drying: base deeper than the block", j(drying(json!({"base_depth": 1e300}))), Refused("scenes[0].base_depth")),
        // point force
        ("point_force: 1e6 samples", j(sphere(json!([{"kind": "point_force", "samples": 1_000_000}]))), Refused("scenes[0].samples")),
        (
            "point_force: window past the samples",
            j(sphere(json!([{"kind": "point_force", "window": [0, 10_000_000_000_000_000_000u64]}]))),
            Refused("scenes[0].window"),
        ),
        ("point_force: zero force", j(sphere(json!([{"kind": "point_force", "force": [0, 0, 0]}]))), Refused("scenes[0].force")),
        ("point_force: on a box", j(scene(json!({"kind": "point_force"}))), Refused("scenes[0].kind")),
        // cantilever, uniaxial
        ("cantilever: 0 samples", j(scene(json!({"kind": "cantilever", "samples": 0}))), Refused("scenes[0].samples")),
        ("cantilever: 1e12 samples", j(scene(json!({"kind": "cantilever", "samples": 1_000_000_000_000u64}))), Refused("scenes[0].samples")),
        ("cantilever: zero force", j(scene(json!({"kind": "cantilever", "force": 0.0}))), Refused("scenes[0].force")),
        ("uniaxial: strain 1e300", j(scene(json!({"kind": "uniaxial", "strain": 1e300}))), Refused("scenes[0].strain")),
        ("uniaxial: negative grip", j(scene(json!({"kind": "uniaxial", "grip_depth": -1}))), Refused("scenes[0].grip_depth")),
        ("uniaxial: grips deeper than the bar", j(scene(json!({"kind": "uniaxial", "grip_depth": 3}))), Refused("scenes[0].grip_depth")),
        // homogenize
        ("homogenize: 1e6 cells", j(scene(json!({"kind": "homogenize", "cells": 1_000_000}))), Refused("scenes[0].cells")),
        ("homogenize: 2 cells", j(scene(json!({"kind": "homogenize", "cells": 2}))), Refused("scenes[0].cells")),
        (
            "homogenize: random box of 1e-300",
            j(with(random(json!({})), &["scenes"], json!([{"kind": "homogenize", "size": 1e-300}]))),
            Refused("scenes[0].size"),
        ),
        (
            "homogenize: random box of 1e300",
            j(with(random(json!({})), &["scenes"], json!([{"kind": "homogenize", "size": 1e300}]))),
            Refused("scenes[0].size"),
        ),
        // material
        ("material: E of 1e400", bar().to_string().replace("250", "1e400"), Refused("material.youngs_modulus")),
        ("material: negative density", j(with(bar(), &["material", "density"], json!(-1))), Refused("material.density")),
        // parser
        ("nesting 100000 deep", format!("{{\"name\": {}{}}}", "[".repeat(100_000), "]".repeat(100_000)), Refused("body")),
        // admitted, fails at once: one node and no spring
        (
            "random: 1 node in a big box",
            j(random(json!({"nodes": 1, "density": null}))),
            Fails,
        ),
    ]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_jobs_are_refused_or_fail_and_the_server_stays_up() {
    let s = Server::start(&data_dir("hostile"), &["--workers", "2"]);
    let c = reqwest::Client::new();
    let cases = cases();
    assert!(cases.len() >= 25);
    let mut running = Vec::new();
    for (what, body, want) in &cases {
        let t = Instant::now();
        let (code, b) = post(&c, &s, body).await;
        match want {
            Refused(field) => {
                assert!((400..500).contains(&code), "{what}: {code} {b}");
                let got = b["error"]["field"].as_str().unwrap_or_default();
                assert!(
                    got == *field
                        || got.starts_with(&format!("{field}."))
                        || got.starts_with(&format!("{field}[")),
                    "{what}: field {got:?}, wanted {field:?}: {b}"
                );
                assert!(
                    !b["error"]["message"]
                        .as_str()
                        .unwrap_or_default()
                        .is_empty(),
                    "{what}: {b}"
                );
                // refused at admission: nothing was built
                assert!(
                    t.elapsed().as_secs_f64() < 5.0,
                    "{what}: took {:?}",
                    t.elapsed()
                );
            }
            Fails => {
                assert_eq!(code, 202, "{what}: {b}");
                running.push((what, b["id"].as_str().unwrap().to_string()));
            }
        }
    }
    for (what, id) in running {
        let j = wait_status(&c, &s, &id, "failed", 30).await;
        assert!(j["error"].is_object(), "{what}: {j}");
    }
    assert_eq!(status(&c, &s.url("/health")).await, 200);
    let (code, b) = post(&c, &s, &example("bar-s18.json")).await;
    assert_eq!(code, 202, "{b}");
    wait_status(&c, &s, b["id"].as_str().unwrap(), "succeeded", 60).await;
}
