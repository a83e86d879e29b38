//! Numerical stability under stress (docs/stability.md): scale invariance,
//! stiffness and strain ranges, conditioning, near-floppy and damaged networks,
//! round-off at 10^5-10^6 nodes (`#[ignore]`: `cargo test --release --test
//! stability -- --ignored`). Every case runs through the library (`msm::job`, `msm::pipeline`,
//! `msm::solve`), with fixed seeds; the figures each one measured are in
//! docs/stability.md (run with `-- --nocapture` to see them printed).

use msm::job::plan::ScenePlan;
use msm::job::{admit, Limits};
use msm::network::Network;
use msm::solve::assemble::linear_forces;
use msm::solve::bc::BoundaryConditions;
use msm::solve::{LinearSystem, Method, SolveReport, SolverOptions};
use msm::{Control, Error};
use serde_json::{json, Value};

// ---------------------------------------------------------------- helpers

/// Admit and run a job through the library; the result as JSON.
fn run(job: &Value) -> Result<Value, Error> {
    let plan = admit(&job.to_string(), &Limits::default())?;
    run_plan(&plan)
}

fn run_plan(plan: &msm::job::Plan) -> Result<Value, Error> {
    let r = msm::pipeline::run(plan, &Control::silent(), &mut |_, _| {}, None)?;
    Ok(serde_json::to_value(&r).unwrap())
}

fn ok(job: &Value) -> Value {
    run(job).unwrap_or_else(|e| panic!("{e}: {job}"))
}

/// A number of a result by JSON pointer, finite.
fn num(v: &Value, pointer: &str) -> f64 {
    let x = v
        .pointer(pointer)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no number at {pointer}"));
    assert!(x.is_finite(), "{pointer} = {x}");
    x
}

/// Figures for the log: [1.2e-15, ...].
fn sci(xs: &[f64]) -> String {
    let parts: Vec<String> = xs.iter().map(|x| format!("{x:.2e}")).collect();
    format!("[{}]", parts.join(", "))
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// ||a - b|| / ||b||.
fn rel_field(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let n: f64 = b.iter().map(|y| y * y).sum();
    (d / n).sqrt()
}

fn solver(method: &str, tolerance: f64) -> Value {
    json!({"method": method, "tolerance": tolerance, "max_iterations": 200000})
}

fn options(method: Method, tolerance: f64) -> SolverOptions {
    SolverOptions {
        method,
        tolerance,
        max_iterations: 200_000,
    }
}

const METHODS: [(&str, Method); 3] = [
    ("direct", Method::Direct),
    ("cg", Method::Cg),
    ("multigrid", Method::Multigrid),
];

/// The (k = 1) network a job would build.
fn network(job: &Value) -> Network {
    let plan = admit(&job.to_string(), &Limits::default()).unwrap();
    msm::pipeline::build_network(&plan, &Control::silent()).unwrap()
}

fn extent(net: &Network, axis: usize) -> (f64, f64) {
    net.pos
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[axis]), b.max(p[axis]))
        })
}

/// Uniaxial constraints: u_x = strain (x - mid) within `grip` of each end,
/// rigid modes removed.
fn uniaxial_bc(net: &Network, strain: f64, grip: f64) -> BoundaryConditions {
    let (lo, hi) = extent(net, 0);
    let mid = 0.5 * (lo + hi);
    let mut bc = BoundaryConditions::new(net);
    for v in 0..net.nodes() {
        let x = net.pos[v][0];
        if x <= lo + grip || x >= hi - grip {
            bc.prescribe(v as u32, 0, strain * (x - mid));
        }
    }
    bc.remove_rigid_modes(net);
    bc
}

/// Cantilever constraints: the first node layer fixed, a total force along
/// `axis` shared by the last layer.
fn cantilever_bc(net: &Network, force: f64, axis: usize) -> BoundaryConditions {
    let (lo, hi) = extent(net, 0);
    let eps = 1e-9 * (hi - lo);
    let mut bc = BoundaryConditions::new(net);
    let loaded: Vec<usize> = (0..net.nodes())
        .filter(|&v| net.pos[v][0] >= hi - eps)
        .collect();
    for v in 0..net.nodes() {
        if net.pos[v][0] <= lo + eps {
            bc.fix(v as u32);
        }
    }
    let mut f = [0.0; 3];
    f[axis] = force / loaded.len() as f64;
    for &v in &loaded {
        bc.add_force(v as u32, &f);
    }
    bc
}

/// ||f_ext - K u|| / ||f_ext - K u_prescribed|| on the free dofs, from the
/// spring forces themselves (not the solver's matrix): the residual of a
/// returned solution, recomputed independently.
fn force_balance(net: &Network, bc: &BoundaryConditions, u: &[f64]) -> f64 {
    let n = u.len();
    let mut ku = vec![0.0; n];
    linear_forces(net, u, &mut ku);
    let up: Vec<f64> = (0..n)
        .map(|d| if bc.fixed[d] { bc.value[d] } else { 0.0 })
        .collect();
    let mut kp = vec![0.0; n];
    linear_forces(net, &up, &mut kp);
    let (mut r, mut b) = (0.0, 0.0);
    for d in (0..n).filter(|&d| !bc.fixed[d]) {
        r += (bc.force[d] - ku[d]).powi(2);
        b += (bc.force[d] - kp[d]).powi(2);
    }
    (r / b).sqrt()
}

/// Solve through the library with one method; the displacement, the report.
fn solve(
    net: &Network,
    bc: &BoundaryConditions,
    method: Method,
    tolerance: f64,
) -> Result<(Vec<f64>, SolveReport), Error> {
    let opts = options(method, tolerance);
    let sys = LinearSystem::new(net, bc, &opts, &Control::silent())?;
    sys.solve(net, bc, &Control::silent())
}

// ------------------------------------------------------- scale invariance

/// Scale invariance. Lengths (box, spacing, min/max distance) times s, the
/// random density times s^-3 and the cantilever force times s^2 (E has units
/// k0/a0: with the same target E the spring constant scales as s), for
/// s = 1e-6 and 1e6: E and nu of `uniaxial` (and the cantilever tip / s) equal
/// those at s = 1 to 1e-8 relative. Measured: worst 1.5e-12 (the lattice's
/// tip; E and nu 9e-15), docs/stability.md.
#[test]
fn lengths_scaled_by_1e_minus6_and_1e6_give_the_same_moduli() {
    let cubic = |s: f64| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5 * s, "placement": "corner"},
            "shape": {"kind": "box", "size": [8.0 * s, 2.0 * s, 2.0 * s]},
            "material": {"youngs_modulus": 250},
            "scenes": [{"kind": "uniaxial"}, {"kind": "cantilever", "force": 0.1 * s * s}]
        })
    };
    let random = |s: f64| {
        json!({
            "network": {"kind": "random", "min_distance": 0.9 * s, "max_distance": 1.72 * s,
                        "density": 0.85 / (s * s * s), "seed": 11, "prune_floppy": true},
            "shape": {"kind": "box", "size": [16.0 * s, 5.0 * s, 5.0 * s]},
            "material": {"youngs_modulus": 100},
            "scenes": [{"kind": "uniaxial"}, {"kind": "cantilever", "force": 0.1 * s * s}]
        })
    };
    let mut worst: f64 = 0.0;
    for (name, make) in [
        ("cubic", &cubic as &dyn Fn(f64) -> Value),
        ("random", &random),
    ] {
        let base = ok(&make(1.0));
        let e0 = num(&base, "/scenes/0/youngs_modulus");
        let nu0 = num(&base, "/scenes/0/poisson_ratio");
        let tip0 = num(&base, "/scenes/1/tip_deflection");
        let k0 = num(&base, "/material/spring_constant");
        let nodes0 = num(&base, "/network/nodes");
        for s in [1e-6, 1e6] {
            let r = ok(&make(s));
            assert_eq!(num(&r, "/network/nodes"), nodes0, "{name} s={s}");
            let d = [
                rel(num(&r, "/scenes/0/youngs_modulus"), e0),
                rel(num(&r, "/scenes/0/poisson_ratio"), nu0),
                rel(num(&r, "/scenes/1/tip_deflection") / s, tip0),
                rel(num(&r, "/material/spring_constant") / s, k0),
            ];
            eprintln!(
                "scale {name} s={s:e}: E, nu, tip/s, k/s rel diff {}",
                sci(&d)
            );
            for x in d {
                assert!(x < 1e-8, "{name} s={s}: {d:?}");
                worst = worst.max(x);
            }
        }
    }
    eprintln!("scale invariance: worst relative difference {worst:.2e}");
}

// -------------------------------------------------------- stiffness range

/// Stiffness range. Target E from 1e-9 to 1e12 (k0/a0), each method (direct,
/// CG, multigrid): E / target and nu equal those at E = 1 to 1e-8 relative,
/// and the corner s18 block meets its closed form 2.5 k/a to 1e-8. Tolerances
/// are relative throughout (||b - Ax|| / ||b||, Newton's residual over the
/// load). Measured: worst 4.2e-14 across targets, 1.8e-13 against the closed
/// form (docs/stability.md).
#[test]
fn targets_from_1e_minus9_to_1e12_give_the_same_relative_modulus() {
    let job = |e: f64, method: &str| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5, "placement": "corner"},
            "shape": {"kind": "box", "size": [8, 2, 2]},
            "material": {"youngs_modulus": e},
            "scenes": [{"kind": "uniaxial"}],
            "solver": solver(method, 1e-12)
        })
    };
    let mut worst: f64 = 0.0;
    let mut worst_cf: f64 = 0.0;
    for (m, _) in METHODS {
        let base = ok(&job(1.0, m));
        let ratio0 = num(&base, "/scenes/0/youngs_modulus");
        let nu0 = num(&base, "/scenes/0/poisson_ratio");
        for e in [1e-9, 1e-6, 1e-3, 1e3, 1e6, 1e9, 1e12] {
            let r = ok(&job(e, m));
            let ratio = num(&r, "/scenes/0/youngs_modulus") / e;
            let d = rel(ratio, ratio0).max(rel(num(&r, "/scenes/0/poisson_ratio"), nu0));
            let cf = num(&r, "/scenes/0/error/youngs_modulus_vs_closed_form").abs();
            assert!(d < 1e-8, "{m} E={e}: E/target {ratio} vs {ratio0}");
            assert!(cf < 1e-8, "{m} E={e}: closed form {cf}");
            worst = worst.max(d);
            worst_cf = worst_cf.max(cf);
        }
    }
    eprintln!("stiffness range: worst E/target difference {worst:.2e}, worst vs closed form {worst_cf:.2e}");
}

// ----------------------------------------------------------- strain range

/// Strain range, uniaxial. Imposed strains from 1e-12 to 0.1 (the job
/// format's bound: the scene is linear) through jobs, and 0.5 through the
/// library's plan: E and nu equal those at the default -0.001 to 1e-8.
/// Measured: worst 2.0e-15 (docs/stability.md).
#[test]
fn uniaxial_strains_from_1e_minus12_to_one_half_give_the_same_moduli() {
    let job = |strain: f64| {
        json!({
            "network": {"kind": "random", "min_distance": 0.9, "max_distance": 1.72,
                        "density": 0.85, "seed": 3, "prune_floppy": true},
            "shape": {"kind": "box", "size": [16, 5, 5]},
            "material": {"youngs_modulus": 100},
            "scenes": [{"kind": "uniaxial", "strain": strain}]
        })
    };
    let base = ok(&job(-1e-3));
    let e0 = num(&base, "/scenes/0/youngs_modulus");
    let nu0 = num(&base, "/scenes/0/poisson_ratio");
    let mut worst: f64 = 0.0;
    let mut check = |r: &Value, strain: f64| {
        let d = rel(num(r, "/scenes/0/youngs_modulus"), e0)
            .max(rel(num(r, "/scenes/0/poisson_ratio"), nu0));
        assert!(d < 1e-8, "strain {strain}: {d}");
        assert_eq!(num(r, "/scenes/0/imposed_strain"), strain);
        worst = worst.max(d);
    };
    for strain in [-1e-12, 1e-12, -1e-9, 1e-6, 0.01, 0.1, -0.1] {
        check(&ok(&job(strain)), strain);
    }
    // beyond the format's bound, through the plan: the library stays linear
    let mut plan = admit(&job(0.1).to_string(), &Limits::default()).unwrap();
    for strain in [0.5, -0.5] {
        let ScenePlan::Uniaxial(u) = &mut plan.scenes[0] else {
            panic!("uniaxial")
        };
        u.strain = strain;
        check(&run_plan(&plan).unwrap(), strain);
    }
    eprintln!("uniaxial strain range: worst relative difference {worst:.2e}");
}

/// Strain range, cantilever. Linear loads from 1e-13 to 41 (10x the paper's
/// large load of 4.1) give the same tip / F to 1e-8; the geometrically exact
/// solve (`nonlinear`) at 4.1e-9 agrees with the linear one to 1e-6 (its
/// tolerance is relative to the load), and at 4.1, 8.2, 20.5 and 41 either
/// converges (finite, residual <= 1e-8) or fails with the load fraction it
/// reached in the job's error. Never NaN. Measured: linear 6.2e-16, tiny
/// nonlinear 5.8e-13; 4.1 and 8.2 converge, 20.5 and 41 fail at 62.6% and
/// 31.3% of the load (docs/stability.md).
#[test]
fn cantilever_loads_up_to_ten_times_the_papers_converge_or_say_how_far_they_got() {
    let job = |force: f64, nonlinear: bool| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.25},
            "shape": {"kind": "box", "size": [4, 1, 1]},
            "material": {"youngs_modulus": 250},
            "scenes": [{"kind": "cantilever", "force": force, "nonlinear": nonlinear}]
        })
    };
    let base = ok(&job(0.1, false));
    let c0 = num(&base, "/scenes/0/tip_deflection") / 0.1;
    let mut worst: f64 = 0.0;
    for f in [1e-13, 1e-6, 4.1, 41.0] {
        let r = ok(&job(f, false));
        let d = rel(num(&r, "/scenes/0/tip_deflection") / f, c0);
        assert!(d < 1e-8, "linear F={f}: {d}");
        worst = worst.max(d);
    }
    let small = ok(&job(4.1e-9, true));
    let d_small = rel(num(&small, "/scenes/0/tip_deflection") / 4.1e-9, c0);
    assert!(
        d_small < 1e-6,
        "nonlinear at 1e-9 of the paper's load: {d_small}"
    );
    eprintln!("cantilever linear: worst tip/F difference {worst:.2e}; nonlinear at 4.1e-9 vs linear {d_small:.2e}");
    for f in [4.1, 8.2, 20.5, 41.0] {
        match run(&job(f, true)) {
            Ok(r) => {
                let tip = num(&r, "/scenes/0/tip_deflection");
                let res = num(&r, "/scenes/0/nonlinear_solver/relative_residual");
                assert!(res <= 1e-8, "F={f}: residual {res}");
                // far stiffer than the linear answer at large loads, never more
                assert!(tip.abs() < (f * c0).abs(), "F={f}: tip {tip}");
                let steps = num(&r, "/scenes/0/nonlinear_solver/load_steps");
                let cut = num(&r, "/scenes/0/nonlinear_solver/cutbacks");
                eprintln!("cantilever nonlinear F={f}: tip {tip:.4} (linear {:.4}), residual {res:.1e}, {steps} steps, {cut} cutbacks", f * c0);
            }
            Err(e) => {
                assert_eq!(e.code(), "failed", "F={f}: {e}");
                let m = e.message();
                assert!(
                    m.contains("% of it"),
                    "F={f}: the load fraction is missing: {m}"
                );
                eprintln!("cantilever nonlinear F={f}: refused: {m}");
            }
        }
    }
}

// ------------------------------------------------------------ conditioning

/// Conditioning. A slender bar (L/h = 100, corner s18, 3 nodes across) and a
/// thin plate (16 x 16 x one layer of cells): direct, CG and multigrid give
/// the same E, nu (bar, uniaxial) and tip deflections (cantilevers: the bar;
/// the plate in and out of its plane) to 1e-6, and the same displacement
/// fields (through `msm::solve`, uniaxial and cantilever constraints) to
/// 1e-6; the iterative reports carry the Lanczos condition estimate, direct
/// none. Measured: worst 3.9e-8 (the bar's multigrid field); CG condition
/// estimates 2.2e6-3.8e9, multigrid 3-4 (docs/stability.md).
#[test]
fn slender_bars_and_thin_plates_agree_across_methods() {
    let bar = |method: &str| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 1.0 / 3.0, "placement": "corner"},
            "shape": {"kind": "box", "size": [100, 1, 1]},
            "material": {"youngs_modulus": 250},
            "scenes": [{"kind": "uniaxial"}, {"kind": "cantilever", "force": 1e-4}],
            "solver": solver(method, 1e-13)
        })
    };
    // one layer of cells: the corner placement's two node layers (the
    // node-centred one would be a single, planar and floppy, layer); the
    // uniaxial scene needs nodes inside the central 80% of every width, so the
    // plate is bent out of its plane and in it
    let plate = |method: &str| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5, "placement": "corner"},
            "shape": {"kind": "box", "size": [16, 16, 0.5]},
            "material": {"youngs_modulus": 250},
            "scenes": [{"kind": "cantilever", "force": 1e-3, "direction": "-y"},
                       {"kind": "cantilever", "force": 1e-3, "direction": "-z"}],
            "solver": solver(method, 1e-13)
        })
    };
    for (name, make) in [
        ("bar L/h=100", &bar as &dyn Fn(&str) -> Value),
        ("plate h=a", &plate),
    ] {
        let direct = ok(&make("direct"));
        let pick = |r: &Value| {
            if r["scenes"][0]["kind"] == "uniaxial" {
                vec![
                    num(r, "/scenes/0/youngs_modulus"),
                    num(r, "/scenes/0/poisson_ratio"),
                    num(r, "/scenes/1/tip_deflection"),
                ]
            } else {
                vec![
                    num(r, "/scenes/0/tip_deflection"),
                    num(r, "/scenes/1/tip_deflection"),
                ]
            }
        };
        let d0 = pick(&direct);
        assert!(direct["scenes"][1]["solver"]["condition_estimate"].is_null());
        assert_eq!(direct["scenes"][1]["solver"]["method"], "direct");
        for m in ["cg", "multigrid"] {
            let r = ok(&make(m));
            let d: Vec<f64> = pick(&r).iter().zip(&d0).map(|(a, b)| rel(*a, *b)).collect();
            let kappa = num(&r, "/scenes/1/solver/condition_estimate");
            let its = num(&r, "/scenes/1/solver/iterations");
            eprintln!("{name} {m}: measured vs direct {}; last cantilever {its} iterations, condition estimate {kappa:.3e}", sci(&d));
            assert!(d.iter().all(|x| *x < 1e-6), "{name} {m}: {d:?}");
            assert!(kappa >= 1.0);
        }
    }
    // the displacement fields themselves, through the library
    for (name, job, axis) in [("bar", bar("auto"), 1), ("plate", plate("auto"), 2)] {
        let net = network(&job);
        for (load, bc) in [
            ("uniaxial", uniaxial_bc(&net, -1e-3, 0.6)),
            ("cantilever", cantilever_bc(&net, -1e-4, axis)),
        ] {
            // the residual's round-off floor is eps ||K|| ||u|| / ||b||: about
            // 3e-8 for the bar's free bending under uniaxial grips, which the
            // direct solve's iterative refinement reaches
            let (ud, rd) = solve(&net, &bc, Method::Direct, 1e-13).unwrap();
            let fd = force_balance(&net, &bc, &ud);
            eprintln!(
                "{name} {load} direct: residual {:.1e}, recomputed {fd:.1e}",
                rd.relative_residual
            );
            assert!(fd < 1e-6, "{name} {load} direct {rd:?}");
            for m in [Method::Cg, Method::Multigrid] {
                let (u, r) = solve(&net, &bc, m, 1e-13).unwrap();
                let d = rel_field(&u, &ud);
                eprintln!(
                    "{name} {load} {m:?}: field vs direct {d:.2e}, residual {:.1e}, {} its, kappa {:.2e}",
                    force_balance(&net, &bc, &u),
                    r.iterations,
                    r.condition_estimate.unwrap()
                );
                assert!(d < 1e-6, "{name} {load} {m:?}: field {d}");
            }
        }
    }
}

// ------------------------------------------------------- near-floppy networks

/// Near-floppy networks. Random networks, pruned and not, as max/min
/// distance falls from 1.9 to 1.2 and S through 6: each is solved with a
/// residual recomputed from the spring forces below 1e-8 and a finite E, or
/// refused naming its floppy nodes (or its loose piece). Below rigidity
/// (S < 6, collective mechanisms) a solved E is zero to round-off and the
/// solver's note says the matrix is singular. Never a silent wrong answer.
/// Measured: 4 solved with a nonzero E (recomputed residuals <= 9.8e-13), 2
/// solved with E / Eq. 20 ~ 1e-13 and the note (S = 5.47, 4.61), 6 refused
/// (docs/stability.md).
#[test]
fn near_floppy_random_networks_are_solved_with_a_verified_residual_or_refused() {
    let mut solved = 0;
    let mut refused = 0;
    for max_d in [1.9, 1.6, 1.45, 1.35, 1.25, 1.2] {
        for prune in [false, true] {
            let job = json!({
                "network": {"kind": "random", "min_distance": 1.0, "max_distance": max_d,
                            "density": 0.6, "seed": 7, "prune_floppy": prune},
                "shape": {"kind": "box", "size": [12, 5, 5]},
                "material": {"spring_constant": 1},
                "scenes": [{"kind": "uniaxial"}],
                "solver": solver("auto", 1e-12)
            });
            let net = network(&job);
            let s = 2.0 * net.springs.len() as f64 / net.nodes().max(1) as f64;
            let label = format!(
                "max/min {max_d} prune {prune}: S = {s:.2}, {} nodes",
                net.nodes()
            );
            match run(&job) {
                Ok(r) => {
                    let e = num(&r, "/scenes/0/youngs_modulus");
                    let est = num(&r, "/scenes/0/estimate/youngs_modulus");
                    let res = num(&r, "/scenes/0/solver/relative_residual");
                    let note = &r["scenes"][0]["solver"]["note"];
                    // a network that carries no load (below rigidity, S < 6:
                    // collective mechanisms) is said to be singular, never
                    // passed off as a stiff one
                    if (e / est).abs() < 1e-6 {
                        assert!(
                            note.as_str().is_some_and(|n| n.contains("singular")),
                            "{label}: E/Eq20 = {} without a note",
                            e / est
                        );
                        assert!(s < 6.0, "{label}: no stiffness at S = {s}");
                    } else {
                        assert!(e > 0.0, "{label}: E = {e}");
                    }
                    assert!(res <= 1e-10, "{label}: residual {res}");
                    // recomputed from the spring forces, on the same network
                    let bc = uniaxial_bc(&net, -1e-3, 1.5 * max_d);
                    match solve(&net, &bc, Method::Auto, 1e-12) {
                        Ok((u, _)) => {
                            let fb = force_balance(&net, &bc, &u);
                            assert!(fb < 1e-8, "{label}: force balance {fb}");
                            eprintln!("{label}: solved, E/Eq20 = {:.3e} by {}, residual {res:.1e}, recomputed {fb:.1e}{}", e / est, r["scenes"][0]["solver"]["method"], if note.is_null() { "" } else { " (singular: note)" });
                        }
                        Err(err) => {
                            panic!("{label}: the job solved but the library refused: {err}")
                        }
                    }
                    solved += 1;
                }
                Err(err) => {
                    let m = err.message();
                    assert_eq!(err.code(), "failed", "{label}: {err}");
                    // floppy nodes named, or the loose piece and its first node
                    assert!(
                        (m.contains("floppy node") && m.contains("nodes "))
                            || (m.contains("connected piece") && m.contains("(node ")),
                        "{label}: the floppy nodes are not named: {m}"
                    );
                    eprintln!("{label}: refused: {}", &m[..m.len().min(120)]);
                    refused += 1;
                }
            }
        }
    }
    // the sweep really reaches both outcomes
    assert!(
        solved > 0 && refused > 0,
        "{solved} solved, {refused} refused"
    );
}

// ------------------------------------------------------------------ damage

/// Damage. The springs crossing a plane through a bar weakened to 1e-8 of k
/// (a crack): each method converges with a residual recomputed from the spring
/// forces below 1e-8 or reports the trouble as an error; when solved, the
/// force through the crack is 1e-8 x (grip span / a) of the intact bar's
/// within a factor 2 (the weak layer takes the whole imposed displacement),
/// and the methods agree to 1e-6. Measured: all three converge (recomputed
/// residuals 1.3e-15, 1.0e-12, 1.9e-15), force ratio 1.318e-7 against
/// 1.2e-7, fields within 4.1e-8 (docs/stability.md).
#[test]
fn a_plane_of_springs_weakened_to_1e_minus8_is_solved_or_reported() {
    let job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5},
        "shape": {"kind": "box", "size": [8, 2, 2]},
        "material": {"spring_constant": 1},
        "scenes": [{"kind": "moduli"}]
    });
    let intact = network(&job);
    let mut cracked = intact.clone();
    let plane = 4.25;
    let mut cut = 0;
    for s in 0..cracked.springs.len() {
        let (i, j) = (cracked.springs.i[s] as usize, cracked.springs.j[s] as usize);
        if (cracked.pos[i][0] < plane) != (cracked.pos[j][0] < plane) {
            cracked.springs.k[s] *= 1e-8;
            cut += 1;
        }
    }
    assert!(cut > 0);
    let through = |net: &Network, u: &[f64]| {
        (0..net.springs.len())
            .filter(|&s| {
                let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
                (net.pos[i][0] < plane) != (net.pos[j][0] < plane)
            })
            .map(|s| {
                let (t, n) = msm::solve::assemble::linear_tension(net, u, s);
                let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
                t * n[0]
                    * if net.pos[j][0] > net.pos[i][0] {
                        1.0
                    } else {
                        -1.0
                    }
            })
            .sum::<f64>()
    };
    let grip = 1.0;
    let bc = uniaxial_bc(&intact, -1e-3, grip);
    let (lo, hi) = extent(&intact, 0);
    let span = hi - lo - 2.0 * grip;
    let (u_intact, _) = solve(&intact, &bc, Method::Direct, 1e-12).unwrap();
    let f_intact = through(&intact, &u_intact);
    let mut fields: Vec<(Method, Vec<f64>)> = Vec::new();
    for (_, m) in METHODS {
        match solve(&cracked, &bc, m, 1e-12) {
            Ok((u, r)) => {
                let fb = force_balance(&cracked, &bc, &u);
                let ratio = through(&cracked, &u) / f_intact;
                eprintln!(
                    "damage {m:?}: residual {:.1e}, recomputed {fb:.1e}, force ratio {ratio:.3e}, {} its, kappa {:?}",
                    r.relative_residual, r.iterations, r.condition_estimate
                );
                assert!(fb < 1e-8, "{m:?}: force balance {fb}");
                // the weak plane (one spacing a thick) takes the whole imposed
                // displacement between the grips: 1e-8 x (span / a) of the force
                let expected = 1e-8 * span / 0.5;
                assert!(
                    (0.5 * expected..2.0 * expected).contains(&ratio),
                    "{m:?}: the crack carries {ratio} of the intact force, expected about {expected}"
                );
                fields.push((m, u));
            }
            Err(e) => {
                assert_eq!(e.code(), "failed", "{m:?}: {e}");
                assert!(!e.message().is_empty());
                eprintln!("damage {m:?}: reported: {}", e.message());
            }
        }
    }
    assert!(!fields.is_empty(), "no method solved the cracked bar");
    for (m, u) in &fields[1..] {
        let d = rel_field(u, &fields[0].1);
        eprintln!("damage {m:?} field vs {:?}: {d:.2e}", fields[0].0);
        assert!(d < 1e-6, "{m:?}: {d}");
    }
}

// --------------------------------------------------------------- round-off

fn big_limits() -> Limits {
    Limits {
        max_memory_bytes: 64 << 30,
        ..Limits::default()
    }
}

/// Round-off at 10^6 nodes. The corner s18 block 160 x 80 x 80 (1 056 321
/// nodes, multigrid): uniaxial E equals the closed form 2.5 k/a to 1e-8.
/// Slow (minutes, about 8 GB): `cargo test --release --test stability --
/// --ignored`. Measured: E 1.9e-13, nu 6.7e-13 from the closed form, 18
/// iterations, 215 s (docs/stability.md).
#[test]
#[ignore]
fn a_million_node_corner_block_gives_the_closed_form_e() {
    let job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 1, "placement": "corner"},
        "shape": {"kind": "box", "size": [160, 80, 80]},
        "material": {"youngs_modulus": 250},
        "scenes": [{"kind": "uniaxial"}],
        "solver": solver("multigrid", 1e-12)
    });
    let plan = admit(&job.to_string(), &big_limits()).unwrap();
    let r = run_plan(&plan).unwrap();
    let nodes = num(&r, "/network/nodes");
    let e = num(&r, "/scenes/0/error/youngs_modulus_vs_closed_form").abs();
    let nu = num(&r, "/scenes/0/error/poisson_ratio_vs_closed_form").abs();
    eprintln!(
        "10^6: {nodes} nodes, E vs closed form {e:.2e}, nu {nu:.2e}, {} iterations, kappa {}, {:.1} s",
        r["scenes"][0]["solver"]["iterations"],
        r["scenes"][0]["solver"]["condition_estimate"],
        num(&r, "/timings/total")
    );
    assert!(nodes >= 1e6);
    assert!(e < 1e-8 && nu < 1e-8, "{e} {nu}");
}

/// Round-off at 10^5 nodes. The corner s18 block 80 x 40 x 40 (136 161 nodes):
/// the direct and multigrid answers (E, nu, and E against the closed form)
/// agree to 1e-8. Slow: `cargo test --release --test stability -- --ignored`.
/// Measured: E 3.8e-14, nu 9.7e-14 apart; direct vs closed form 9.9e-14
/// (direct 400 s and 8.8 GB, multigrid 23 s; docs/stability.md).
#[test]
#[ignore]
fn direct_and_multigrid_agree_at_1e5_nodes() {
    let job = |m: &str| {
        json!({
            "network": {"kind": "cubic", "connectivity": "s18", "spacing": 1, "placement": "corner"},
            "shape": {"kind": "box", "size": [80, 40, 40]},
            "material": {"youngs_modulus": 250},
            "scenes": [{"kind": "uniaxial"}],
            "solver": solver(m, 1e-12)
        })
    };
    let go = |m: &str| run_plan(&admit(&job(m).to_string(), &big_limits()).unwrap()).unwrap();
    let (d, g) = (go("direct"), go("multigrid"));
    let de = rel(
        num(&g, "/scenes/0/youngs_modulus"),
        num(&d, "/scenes/0/youngs_modulus"),
    );
    let dn = rel(
        num(&g, "/scenes/0/poisson_ratio"),
        num(&d, "/scenes/0/poisson_ratio"),
    );
    let cf = num(&d, "/scenes/0/error/youngs_modulus_vs_closed_form").abs();
    eprintln!(
        "10^5: {} nodes, multigrid vs direct E {de:.2e} nu {dn:.2e}; direct vs closed form {cf:.2e}; direct {:.1} s, multigrid {:.1} s ({} its, kappa {})",
        d["network"]["nodes"],
        num(&d, "/timings/total"),
        num(&g, "/timings/total"),
        g["scenes"][0]["solver"]["iterations"],
        g["scenes"][0]["solver"]["condition_estimate"]
    );
    assert!(de < 1e-8 && dn < 1e-8 && cf < 1e-8, "{de} {dn} {cf}");
}

/// The cost of the condition estimate: Sturm bisection on the Lanczos
/// tridiagonal of `cg::LANCZOS_CAP` coefficients (the most it keeps) against
/// the PCG solve of the slender cantilever (block Jacobi, thousands of
/// iterations) it comes from. Timing only (release): `cargo test --release
/// --test stability -- --ignored --nocapture`. Measured: 2.7 ms against a
/// 5.9 s solve of 6682 iterations, 0.05% (docs/stability.md).
#[test]
#[ignore]
fn the_condition_estimate_costs_a_small_fraction_of_the_solve() {
    use msm::solve::cg::{condition_from_coefficients, LANCZOS_CAP};
    let job = json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 1.0 / 3.0, "placement": "corner"},
        "shape": {"kind": "box", "size": [100, 1, 1]},
        "material": {"youngs_modulus": 250},
        "scenes": [{"kind": "moduli"}]
    });
    let net = network(&job);
    let bc = cantilever_bc(&net, -1e-4, 1);
    let t = std::time::Instant::now();
    let (_, r) = solve(&net, &bc, Method::Cg, 1e-10).unwrap();
    let solve_s = t.elapsed().as_secs_f64();
    // coefficients of a spectrum like the solve's: alpha ~ 1 / lambda
    let alphas: Vec<f64> = (0..LANCZOS_CAP)
        .map(|k| 1.0 / (1.0 + (k % 97) as f64))
        .collect();
    let betas: Vec<f64> = (0..LANCZOS_CAP)
        .map(|k| 0.5 + 0.4 * ((k * 7919) % 13) as f64 / 13.0)
        .collect();
    let t = std::time::Instant::now();
    let reps = 20;
    let mut kappa = 0.0;
    for _ in 0..reps {
        kappa = condition_from_coefficients(&alphas, &betas).unwrap();
    }
    let est_s = t.elapsed().as_secs_f64() / reps as f64;
    eprintln!(
        "condition estimate of {LANCZOS_CAP} coefficients: {:.2} ms (kappa {kappa:.2e}); the CG solve: {} iterations in {solve_s:.3} s ({:.3} ms per iteration), estimate {:.2e}: {:.2}% of the solve",
        est_s * 1e3,
        r.iterations,
        solve_s * 1e3 / r.iterations as f64,
        r.condition_estimate.unwrap(),
        100.0 * est_s / solve_s
    );
    assert!(est_s < 0.05 * solve_s, "{est_s} s against {solve_s} s");
}

// ---------------------------------------------------------------- dynamics

/// A dynamic scene on a small s18 bar, clamped at x-min, struck across its
/// free end: an impulse that excites the highest modes too.
fn struck_bar(extra: Value) -> Value {
    let mut scene = json!({
        "kind": "dynamic", "steps": 4000,
        "velocity": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 0.5}}, "velocity": [0.01, 0.02, 0.0]}],
        "probes": [[4, 0.5, 0.5]]
    });
    for (k, v) in extra.as_object().unwrap() {
        scene[k] = v.clone();
    }
    json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5},
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": [scene],
    })
}

#[test]
fn verlet_near_its_limit_holds_and_past_it_is_refused() {
    // 0.99 of the limit: the modified energy holds to round-off, T + V
    // within its bound; the limit is an upper bound of omega_max, so 0.99
    // of it is below the true limit
    let r = ok(&struck_bar(json!({"dt_fraction": 0.99})));
    let s = &r["scenes"][0];
    let limit = num(s, "/limit/dt_limit");
    assert!(num(s, "/limit/omega_max_bound") >= num(s, "/limit/omega_max"));
    assert!(
        num(s, "/energy/conserved_drift") < 1e-10,
        "{}",
        s["energy"]["conserved_drift"]
    );
    // near the limit the highest modes' T + V swings by up to
    // 1 / (1 - (omega dt / 2)^2) of their share: bounded, not growing
    let balance = num(s, "/energy/max_balance_error");
    eprintln!("dt 0.99 of the limit: balance error {balance:.3e}");
    assert!(balance < 50.0, "{balance}");
    // 1.01 of it: refused, naming the limit
    let (e, m) = match run(&struck_bar(json!({"dt": 1.01 * limit}))) {
        Err(e) => (e.field().unwrap_or_default().to_string(), e.to_string()),
        Ok(_) => panic!("ran above the limit"),
    };
    assert_eq!(e, "scenes[0].dt");
    assert!(m.contains(&format!("{limit:.6e}")), "{m}");
}

/// The integrator itself past the true limit stops at the step its energy
/// leaves its bound, with an error, and reports no NaN.
#[test]
fn a_blow_up_stops_with_an_error_at_its_step() {
    use msm::solve::assemble::DofMap;
    use msm::solve::dynamics::{self, limit, Integrator, Rayleigh, Schedule, Start, System};
    use msm::solve::matrix_free::SpringOperator;
    let job = struck_bar(json!({}));
    let net = network(&job);
    let mut bc = BoundaryConditions::new(&net);
    let (lo, _) = extent(&net, 0);
    for v in 0..net.nodes() {
        if net.pos[v][0] <= lo + 1e-9 {
            bc.fix(v as u32);
        }
    }
    let dofs = DofMap::new(&bc);
    let op = SpringOperator::new(&net, &dofs).unwrap();
    let mass: Vec<f64> = dofs.dof.iter().map(|&x| net.mass[x as usize / 3]).collect();
    let lim = limit::estimate(&op, &mass, Rayleigh::default(), &Control::silent()).unwrap();
    let sys = System {
        net: &net,
        dofs: &dofs,
        stiffness: &op,
        matrix: None,
        mass: mass.clone(),
        damping: Rayleigh::default(),
        nonlinear: false,
        exact: None,
        loads: Vec::new(),
    };
    let n = dofs.len();
    let start = || Start {
        displacement: vec![0.0; n],
        velocity: (0..n)
            .map(|i| 1e-3 * (((i * 7919) % 13) as f64 - 6.0))
            .collect(),
    };
    let mut seen_nan = false;
    let mut observe =
        |s: &dynamics::Snapshot| seen_nan |= s.displacement.iter().any(|x| !x.is_finite());
    let err = dynamics::integrate(
        &sys,
        Integrator::Verlet,
        start(),
        Schedule {
            dt: 1.05 * 2.0 / lim.omega_max,
            steps: 100_000,
            every: 1,
            frame_every: 0,
        },
        &options(Method::Auto, 1e-10),
        &mut observe,
        &Control::silent(),
    )
    .expect_err("past the limit it grows");
    let m = err.to_string();
    assert!(m.contains("blew up at step"), "{m}");
    let step: usize = m
        .split("step ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(step < 2000, "{step}");
    assert!(!seen_nan);
    // the same start at the limit's 0.9 runs its steps
    let mut quiet = |_: &dynamics::Snapshot| {};
    dynamics::integrate(
        &sys,
        Integrator::Verlet,
        start(),
        Schedule {
            dt: 0.9 * lim.dt_limit,
            steps: 5000,
            every: 100,
            frame_every: 0,
        },
        &options(Method::Auto, 1e-10),
        &mut quiet,
        &Control::silent(),
    )
    .unwrap();
}

/// Springs weakened to 1e-8 of k leave the limit (set by the stiff ones)
/// and the energy's conservation as they are.
#[test]
fn springs_weakened_to_1e_8_keep_verlet_stable() {
    use msm::solve::assemble::DofMap;
    use msm::solve::dynamics::{self, limit, Integrator, Rayleigh, Schedule, Start, System};
    use msm::solve::matrix_free::SpringOperator;
    let mut net = network(&struck_bar(json!({})));
    for s in (0..net.springs.len()).step_by(5) {
        net.springs.k[s] *= 1e-8;
    }
    let mut bc = BoundaryConditions::new(&net);
    let (lo, _) = extent(&net, 0);
    for v in 0..net.nodes() {
        if net.pos[v][0] <= lo + 1e-9 {
            bc.fix(v as u32);
        }
    }
    let dofs = DofMap::new(&bc);
    let op = SpringOperator::new(&net, &dofs).unwrap();
    let mass: Vec<f64> = dofs.dof.iter().map(|&x| net.mass[x as usize / 3]).collect();
    let lim = limit::estimate(&op, &mass, Rayleigh::default(), &Control::silent()).unwrap();
    let sys = System {
        net: &net,
        dofs: &dofs,
        stiffness: &op,
        matrix: None,
        mass,
        damping: Rayleigh::default(),
        nonlinear: false,
        exact: None,
        loads: Vec::new(),
    };
    let n = dofs.len();
    let (mut first, mut worst) = (None, 0.0f64);
    let mut observe = |s: &dynamics::Snapshot| {
        let c = s.energies.conserved;
        let c0 = *first.get_or_insert(c);
        worst = worst.max((c - c0).abs() / c0.abs());
        assert!(s.energies.total().is_finite());
    };
    dynamics::integrate(
        &sys,
        Integrator::Verlet,
        Start {
            displacement: vec![0.0; n],
            velocity: (0..n)
                .map(|i| 1e-3 * (((i * 7919) % 13) as f64 - 6.0))
                .collect(),
        },
        Schedule {
            dt: 0.5 * lim.dt_limit,
            steps: 20_000,
            every: 100,
            frame_every: 0,
        },
        &options(Method::Auto, 1e-10),
        &mut observe,
        &Control::silent(),
    )
    .unwrap();
    eprintln!("weak springs: conserved energy within {worst:.2e}");
    assert!(worst < 1e-10, "{worst}");
}

/// A free body spinning with exact springs keeps its angular momentum.
#[test]
fn a_freely_spinning_body_keeps_its_angular_momentum() {
    let r = ok(&json!({
        "network": {"kind": "cubic", "connectivity": "s18", "spacing": 0.5},
        "shape": {"kind": "box", "size": [3, 2, 1]},
        "material": {"youngs_modulus": 250, "density": 1},
        "scenes": [{"kind": "dynamic", "steps": 3000, "supports": [], "nonlinear": true,
                    "velocity": [{"region": {"box": {"min": [-1, -1, -1], "max": [4, 3, 2]}},
                                  "velocity": [0.01, 0, 0], "angular_velocity": [0.05, 0.1, 0.2]}]}],
    }));
    let m = &r["scenes"][0]["momentum"];
    let (dl, da) = (num(m, "/linear_change"), num(m, "/angular_change"));
    eprintln!("spinning body: momentum change {dl:.2e}, angular {da:.2e}");
    assert!(dl < 1e-12, "{m}");
    assert!(da < 1e-10, "{m}");
    assert!(num(m, "/angular_start/2").abs() > 0.0);
}

/// A near-floppy random network (few springs per node, its floppy nodes
/// pruned) still integrates stably at half the limit; its softest modes are
/// the first the scene reports.
#[test]
fn a_near_floppy_random_network_integrates_stably() {
    let r = ok(&json!({
        "network": {"kind": "random", "min_distance": 1.0, "max_distance": 1.35,
                    "density": 0.6, "seed": 7, "prune_floppy": true},
        "shape": {"kind": "box", "size": [12, 5, 5]},
        "material": {"spring_constant": 1, "density": 1},
        "scenes": [{"kind": "dynamic", "steps": 5000,
                    "velocity": [{"region": {"plane": {"axis": "x", "side": "max", "depth": 1.5}}, "velocity": [0, 0.01, 0]}],
                    "probes": [[11, 2.5, 2.5]]}],
    }));
    let s = &r["scenes"][0];
    assert!(
        num(s, "/energy/conserved_drift") < 1e-10,
        "{}",
        s["energy"]["conserved_drift"]
    );
    let modes = s["network_modes"].as_array().unwrap();
    assert!(!modes.is_empty());
    let cutoff = num(s, "/dispersion/cutoff_frequency");
    let soft = modes
        .iter()
        .filter(|f| f.as_f64().unwrap() < 1e-6 * cutoff)
        .count();
    assert_eq!(s["soft_modes"].as_u64().unwrap() as usize, soft);
    eprintln!(
        "near-floppy random: softest mode f = {}, cutoff {}",
        modes[0], s["dispersion"]["cutoff_frequency"]
    );
}
