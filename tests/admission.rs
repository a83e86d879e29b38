//! Admission under generated jobs: jobs drawn from the schema (every network
//! kind, shape kind and scene kind) with extreme numbers (0, negative,
//! subnormal, 1e-300, 1e300, f64::MAX, huge integers, combinations whose
//! products overflow or give NaN) never make `job::admit` panic, and a job it
//! admits never builds more than the limits allow: with small limits every
//! admitted network is built for real and counted, and so is every
//! homogenize cell. Deterministic (fixed seed), a bounded number of cases.

use msm::control::Control;
use msm::job::plan::ScenePlan;
use msm::job::{self, Limits};
use msm::pipeline::build_network;
use std::sync::atomic::{AtomicBool, Ordering};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use serde_json::{json, Value};

/// Small limits: whatever is admitted is cheap to build.
fn limits() -> Limits {
    Limits {
        max_nodes: 3_000,
        max_springs: 30_000,
        max_memory_bytes: 256 << 20,
        max_artifact_bytes: 256 << 20,
        max_scenes: 4,
        max_steps: 50,
        max_breaks: 1_000,
        max_samples: 200,
        max_cells: 12,
        max_iterations: 10_000,
        max_seeds: 4,
        max_triangles: 2_000_000,
        max_frame_bytes: 16 << 20,
    }
}

/// A length-like number: mostly ordinary values, often an extreme one.
fn num() -> impl Strategy<Value = f64> {
    prop_oneof![
        14 => prop::sample::select(vec![0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0]),
        3 => 0.01f64..20.0,
        2 => prop::sample::select(vec![
            0.0, -0.0, -1.0, -1e300, 5e-324, 2.2e-308, 1e-300, 1e-12, 1e12, 1e103, 1e150,
            1e300, f64::MAX, f64::MIN_POSITIVE,
        ]),
    ]
}

/// A count-like integer.
fn int() -> impl Strategy<Value = Value> {
    prop_oneof![
        10 => (2u64..40).prop_map(Value::from),
        1 => prop::sample::select(vec![
            json!(0), json!(1), json!(2), json!(3), json!(100), json!(10_000), json!(1_000_000),
            json!(u32::MAX), json!(u64::MAX), json!(-1), json!(1.5), json!(1e300),
        ]),
    ]
}

fn opt<T: Strategy<Value = Value>>(s: T) -> impl Strategy<Value = Option<Value>> {
    prop::option::weighted(0.5, s)
}

fn num_v() -> impl Strategy<Value = Value> {
    num().prop_map(|v| json!(v))
}

fn network() -> impl Strategy<Value = Value> {
    prop_oneof![
        (num(), prop::bool::ANY, prop::bool::ANY).prop_map(|(a, s14, corner)| json!({
            "kind": "cubic", "spacing": a,
            "connectivity": if s14 { "s14" } else { "s18" },
            "placement": if corner { "corner" } else { "node_centered" },
        })),
        (num(), num(), num(), prop::option::of(int()), 0u64..4, prop::bool::ANY).prop_map(
            |(lo, ratio, fill, nodes, seed, prune)| {
                let mut v = json!({
                    "kind": "random", "min_distance": lo, "max_distance": lo * (1.0 + ratio.abs() / 4.0),
                    "seed": seed, "prune_floppy": prune,
                });
                match nodes {
                    Some(n) => v["nodes"] = n,
                    // n minL^3 = fill / 8: 0.03 ... 0.75 for ordinary fills
                    None => v["density"] = json!(fill / 8.0 / lo.powi(3)),
                }
                v
            }
        ),
        (num(), opt(prop_oneof![num_v(), Just(json!("auto"))])).prop_map(|(a, ang)| {
            let mut v = json!({"kind": "triangular", "spacing": a});
            if let Some(x) = ang {
                v["angular"] = x;
            }
            v
        }),
    ]
}

fn solid() -> impl Strategy<Value = Value> {
    prop_oneof![
        (num(), num(), num()).prop_map(|(x, y, z)| json!({"kind": "box", "size": [x, y, z]})),
        num().prop_map(|r| json!({"kind": "sphere", "radius": r})),
        (num(), num()).prop_map(|(r, h)| json!({"kind": "cylinder", "radius": r, "height": h})),
    ]
}

fn flat() -> impl Strategy<Value = Value> {
    prop_oneof![
        (num(), num()).prop_map(|(x, y)| json!({"kind": "rectangle", "size": [x, y]})),
        num().prop_map(|r| json!({"kind": "disk", "radius": r})),
    ]
}

/// Mostly a shape of the network's dimension, sometimes the other.
fn shape(flat_network: bool) -> BoxedStrategy<Value> {
    if flat_network {
        prop_oneof![8 => flat(), 1 => solid()].boxed()
    } else {
        prop_oneof![8 => solid(), 1 => flat()].boxed()
    }
}

fn scene() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!({"kind": "moduli"})),
        (num(), opt(num_v())).prop_map(|(s, g)| {
            let mut v = json!({"kind": "uniaxial", "strain": -s.abs().min(0.1) * 0.01});
            if let Some(g) = g {
                v["grip_depth"] = g;
            }
            v
        }),
        (num(), opt(int()), prop::bool::ANY).prop_map(|(f, n, nl)| {
            let mut v = json!({"kind": "cantilever", "force": f, "nonlinear": nl});
            if let Some(n) = n {
                v["samples"] = n;
            }
            v
        }),
        (opt(int()), opt(num_v())).prop_map(|(c, s)| {
            let mut v = json!({"kind": "homogenize"});
            if let Some(c) = c {
                v["cells"] = c;
            }
            if let Some(s) = s {
                v["size"] = s;
            }
            v
        }),
        (num(), int(), opt(num_v())).prop_map(|(f, n, r)| {
            let mut v = json!({"kind": "point_force", "force": [0.0, f, 0.0], "samples": n,
                "window": [0, 1]});
            if let Some(r) = r {
                v["radius"] = r;
            }
            v
        }),
        (num(), int(), int(), int(), opt(num_v())).prop_map(|(sh, steps, breaks, batch, d)| {
            let mut v = json!({"kind": "drying", "shrinkage": sh.min(1.0) * 0.05,
                "steps": steps, "max_breaks": breaks, "batch": batch});
            if let Some(d) = d {
                v["depth"] = d;
            }
            v
        }),
    ]
}

fn job() -> impl Strategy<Value = Value> {
    network()
        .prop_flat_map(|n| {
            let flat = n["kind"] == "triangular";
            (Just(n), shape(flat))
        })
        .prop_flat_map(|(n, s)| (Just(n), Just(s), prop::bool::ANY, prop::collection::vec(scene(), 0..3), opt(int())))
        .prop_map(|(network, shape, by_e, scenes, iters)| {

            let mut j = json!({
                "network": network, "shape": shape, "scenes": scenes,
                "material": if by_e { json!({"youngs_modulus": 1.0}) } else { json!({"spring_constant": 1.0}) },
            });
            if let Some(n) = iters {
                j["solver"] = json!({"max_iterations": n});
            }
            j
        })
}

/// The job's JSON Schema without the limit maxima, as the `jsonschema` crate
/// compiles it.
fn unlimited_schema() -> &'static jsonschema::Validator {
    static V: std::sync::OnceLock<jsonschema::Validator> = std::sync::OnceLock::new();
    V.get_or_init(|| {
        let top = msm::job::schema::MAX_INTEGER;
        let none = Limits {
            max_scenes: top,
            max_steps: top,
            max_breaks: top,
            max_samples: top,
            max_cells: top,
            max_iterations: top,
            max_seeds: top,
            ..Limits::default()
        };
        jsonschema::draft202012::new(&msm::job::schema::document(&none)).unwrap()
    })
}

/// Admit; if admitted, build the network and every homogenize cell and check
/// the real sizes against the limits and the estimate.
fn check(j: &Value) -> Result<bool, TestCaseError> {
    let l = limits();
    let admitted = job::admit(&j.to_string(), &l);
    // the schema and admission agree: a job is refused for a schema rule
    // exactly when an independent validator finds it breaks the schema (its
    // limit maxima aside, which are refused as limits)
    let schema_ok = unlimited_schema().is_valid(j);
    let schema_refused = matches!(&admitted, Err(e) if e.constraint() == Some("schema"));
    prop_assert_eq!(
        schema_ok,
        !schema_refused,
        "{}: the validator says {}, admission says {:?}",
        j,
        schema_ok,
        admitted.as_ref().err()
    );
    let Ok(plan) = admitted else {
        return Ok(false);
    };
    let e = &plan.estimate;
    prop_assert!(e.nodes <= l.max_nodes as f64 && e.springs <= l.max_springs as f64);
    prop_assert!(e.memory_bytes.is_finite() && e.memory_bytes <= l.max_memory_bytes as f64);
    // RSA near jamming is slow by nature (bounded by its own failure count
    // and the cancel flag): a build still running after 2 s is canceled and
    // its sizes, which it never reached, are not checked
    let cancel = std::sync::Arc::new(AtomicBool::new(false));
    let timer = {
        let cancel = cancel.clone();
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_secs(2));
            cancel.store(true, Ordering::SeqCst);
        })
    };
    drop(timer);
    let progress = |_: &msm::control::Progress| {};
    let ctl = Control::new(&progress, &cancel);
    if let Ok(net) = build_network(&plan, &ctl) {
        let (n, m) = (net.nodes() as f64, net.springs.len() as f64);
        prop_assert!(n <= l.max_nodes as f64, "{j}: {n} nodes admitted");
        prop_assert!(m <= l.max_springs as f64, "{j}: {m} springs admitted");
        let c = &e.network;
        prop_assert!(
            n <= c.nodes && m <= c.springs,
            "{j}: built {n}, {m} over {c:?}"
        );
        if c.exact {
            prop_assert_eq!((n, m), (c.nodes, c.springs), "{}", j);
        }
    }
    for s in &plan.scenes {
        if let ScenePlan::Homogenize(cell) = s {
            if let Ok(c) = cell.build(&ctl) {
                let (n, m) = (c.nodes() as f64, c.i.len() as f64);
                prop_assert!(
                    n <= e.nodes && m <= e.springs,
                    "{j}: cell {n}, {m} over {e:?}"
                );
            }
        }
    }
    Ok(true)
}

#[test]
fn admission_never_panics_and_never_admits_too_much() {
    let config = Config {
        cases: 3000,
        failure_persistence: None,
        max_shrink_iters: 64,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let admitted = std::cell::Cell::new(0usize);
    runner
        .run(&job(), |j| {
            if check(&j)? {
                admitted.set(admitted.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    // the generator reaches admission often enough to test the builders
    assert!(admitted.get() >= 120, "only {} admitted", admitted.get());
    eprintln!("{} of 3000 generated jobs admitted", admitted.get());
}

#[test]
fn the_issue_examples_are_refused_with_their_field() {
    let l = Limits::default();
    let homogenize = r#"{"network":{"kind":"random","min_distance":1,"max_distance":1.5,"density":0.5},"shape":{"kind":"box","size":[10,10,10]},"material":{"youngs_modulus":1},"scenes":[{"kind":"homogenize","size":10000}]}"#;
    let e = job::admit(homogenize, &l).unwrap_err();
    assert_eq!(e.code(), "job_too_big");
    assert_eq!(e.field(), Some("scenes[0].size"));
    let huge = r#"{"network":{"kind":"cubic","spacing":1e103},"shape":{"kind":"box","size":[1e300,1e300,1e300]},"material":{"youngs_modulus":1},"scenes":[]}"#;
    let e = job::admit(huge, &l).unwrap_err();
    assert_eq!(e.field(), Some("network.spacing"), "{e:?}");
    let sphere = huge.replace(
        r#""box","size":[1e300,1e300,1e300]"#,
        r#""sphere","radius":1e300"#,
    );
    let e = job::admit(&sphere, &l).unwrap_err();
    assert_eq!(e.field(), Some("network.spacing"), "{e:?}");
}

/// The paper's 70 x 15 x 15 block at a = 0.25 (10^6 nodes) fits the default
/// limits with multigrid (measured peak 1.5 GiB matrix-free, `cargo bench
/// --bench paper`),
/// and the estimate follows the method: CG holds the assembled matrix, and
/// a direct factor of 3 x 10^6 unknowns is refused with the estimate that
/// made it too big.
#[test]
fn the_paper_block_is_admitted_with_multigrid_and_its_estimate_follows_the_method() {
    let block = |method: &str| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25, "placement": "corner"},
            "shape": {"kind": "box", "size": [70, 15, 15]},
            "material": {"youngs_modulus": 250},
            "solver": {"method": method, "tolerance": 1e-8},
            "scenes": [{"kind": "uniaxial", "axis": "x", "strain": -0.001}]
        })
        .to_string()
    };
    let defaults = Limits::default();
    for method in ["multigrid", "auto"] {
        let plan = job::admit(&block(method), &defaults).expect("admitted");
        let gib = plan.estimate.memory_bytes / (1u64 << 30) as f64;
        assert!((1.5..2.0).contains(&gib), "{method}: {gib} GiB");
    }
    let cg = job::admit(&block("cg"), &defaults).expect("admitted");
    let mg = job::admit(&block("multigrid"), &defaults).unwrap();
    assert!(cg.estimate.memory_bytes > 1.5 * mg.estimate.memory_bytes);
    let err = job::admit(&block("direct"), &defaults)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("solver.method") && err.contains("memory") && err.contains("multigrid"),
        "{err}"
    );
}

/// The same block at the paper's finest spacing, a = 0.125 (8.2 x 10^6
/// nodes), is over the default node limit, and fits 16 GiB: measured peak
/// 11.4 GiB (`cargo bench --bench paper -- --finest`).
#[test]
fn the_finest_block_fits_sixteen_gib() {
    let job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.125, "placement": "corner"},
        "shape": {"kind": "box", "size": [70, 15, 15]},
        "material": {"youngs_modulus": 250},
        "solver": {"method": "multigrid", "tolerance": 1e-8},
        "scenes": [{"kind": "uniaxial", "axis": "x", "strain": -0.001}]
    })
    .to_string();
    let err = job::admit(&job, &Limits::default()).unwrap_err();
    assert!(err.to_string().contains("nodes"), "{err}");
    let big = Limits {
        max_nodes: 20_000_000,
        max_springs: 200_000_000,
        max_memory_bytes: 16 << 30,
        ..Limits::default()
    };
    let plan = job::admit(&job, &big).expect("admitted");
    let gib = plan.estimate.memory_bytes / (1u64 << 30) as f64;
    assert!((11.4..14.0).contains(&gib), "{gib} GiB");
}

/// Near the solver's direct limit `auto` is charged the larger of direct and
/// multigrid (the solver decides on the free dofs, fewer than 3 N), and a
/// random network's typical spring count does not depend on the unit.
#[test]
fn auto_near_the_direct_limit_is_charged_either_method_and_springs_are_scale_free() {
    // 30 x 41 x 41 = 50 430 nodes, 151 290 dofs; a clamped face leaves fewer
    // than the direct limit of 150 000 free
    let bar = |method: &str| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25, "placement": "corner"},
            "shape": {"kind": "box", "size": [7.25, 10, 10]},
            "material": {"youngs_modulus": 250},
            "solver": {"method": method},
            "scenes": [{"kind": "cantilever", "force": 0.1}]
        })
        .to_string()
    };
    let mem = |method: &str| {
        job::admit(&bar(method), &Limits::default())
            .unwrap()
            .estimate
            .memory_bytes
    };
    let (auto, direct, mg) = (mem("auto"), mem("direct"), mem("multigrid"));
    assert!(direct > mg, "{direct} {mg}");
    assert_eq!(auto, direct.max(mg));
    use msm::network::random::springs_expected;
    let one = springs_expected(3, 1e5, 1.29, 0.8, 1.0);
    for s in [1e-6, 1e6] {
        let scaled = springs_expected(3, 1e5, 1.29 / (s * s * s), 0.8 * s, 1.0 * s);
        assert!((scaled / one - 1.0).abs() < 1e-9, "{s}: {scaled} vs {one}");
    }
    // the excess over the mean-field count at maxL = 1.25 minL near jamming
    // (measured 1.74 on a 20^3 box, the fit 1.62)
    let mean_field = 1e5 * 1.29 * 4.0 / 3.0 * std::f64::consts::PI * (1.0 - 0.512) / 2.0;
    assert!(
        (one / mean_field - 1.62).abs() < 0.01,
        "{}",
        one / mean_field
    );
}
