//! Linear solver benchmark: cubic s18 and random (set A) networks under uniaxial
//! and cantilever loads, 10^3 to 10^6 nodes, for each method: time per stage,
//! iterations, final relative residual, error against a tight reference solve and
//! peak memory. Each row runs in its own process so its peak RSS is its own.
//! `cargo bench --bench solvers` (`-- --quick` stops at 10^5 nodes).

mod common;
use common::{network, peak_rss_mib};

use std::time::Instant;

use msm::network::Network;
use msm::solve::bc::{BoundaryConditions, Region};
use msm::solve::{LinearSystem, Method, SolverOptions};
use msm::Control;

fn extent(net: &Network) -> (f64, f64) {
    net.pos
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])))
}

fn load(net: &Network, scene: &str, range: f64) -> BoundaryConditions {
    let mut bc = BoundaryConditions::new(net);
    let (lo, hi) = extent(net);
    if scene == "uniaxial" {
        let grip = 1.5 * range;
        for v in 0..net.nodes() as u32 {
            let x = net.pos[v as usize][0];
            if x < lo + grip || x > hi - grip {
                bc.prescribe(v, 0, -0.001 * (x - lo));
            }
        }
        bc.remove_rigid_modes(net);
    } else {
        for v in (Region::Slab {
            axis: 0,
            min: lo - 1.0,
            max: lo + 0.5 * range,
        })
        .select(net)
        {
            bc.fix(v);
        }
        let end = Region::Slab {
            axis: 0,
            min: hi - 0.5 * range,
            max: hi + 1.0,
        }
        .select(net);
        for &v in &end {
            bc.add_force(v, &[0.0, -0.1 / end.len() as f64, 0.0]);
        }
    }
    bc
}

fn one(kind: &str, scene: &str, nodes: usize, method: Method) {
    let aspect = if scene == "uniaxial" { 2.0 } else { 4.0 };
    let net = network(kind, nodes, aspect);
    let range = if kind == "cubic" { 2f64.sqrt() } else { 1.5 };
    let bc = load(&net, scene, range);
    let ctl = Control::silent();
    let opts = SolverOptions {
        method,
        tolerance: 1e-8,
        max_iterations: 100_000,
    };
    let sys = match LinearSystem::new(&net, &bc, &opts, &ctl) {
        Ok(s) => s,
        Err(e) => {
            println!(
                "| {kind} {scene} | {} | - | {method:?} | failed: {e} |",
                net.nodes()
            );
            return;
        }
    };
    let (u, rep) = sys.solve(&net, &bc, &ctl).unwrap();
    // a second load case on the same prepared solver
    let mut bc2 = bc.clone();
    bc2.force.iter_mut().for_each(|f| *f *= -2.0);
    bc2.value.iter_mut().for_each(|v| *v *= 0.5);
    let t = Instant::now();
    let _ = sys.solve(&net, &bc2, &ctl).unwrap();
    let second = t.elapsed().as_secs_f64();
    let rss = peak_rss_mib();
    drop(sys);
    // reference: tight solve (direct while it fits, else multigrid to 1e-13)
    let ref_opts = SolverOptions {
        method: if rep.unknowns <= 200_000 {
            Method::Direct
        } else {
            Method::Multigrid
        },
        tolerance: 1e-13,
        max_iterations: 100_000,
    };
    let err = if ref_opts.method == method && method == Method::Direct {
        0.0
    } else {
        let r = LinearSystem::new(&net, &bc, &ref_opts, &ctl).unwrap();
        let (ur, _) = r.solve(&net, &bc, &ctl).unwrap();
        let d: f64 = u
            .iter()
            .zip(&ur)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        d / ur.iter().map(|b| b * b).sum::<f64>().sqrt()
    };
    println!(
        "| {kind} {scene} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {} | {:.1e} | {:.1e} | {:.0} |",
        net.nodes(),
        rep.unknowns,
        rep.method,
        rep.assemble_seconds,
        rep.setup_seconds,
        rep.solve_seconds,
        second,
        rep.iterations,
        rep.relative_residual,
        err,
        rss
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let parts: Vec<&str> = args[i + 1].split(':').collect();
        let method = match parts[3] {
            "direct" => Method::Direct,
            "cg" => Method::Cg,
            _ => Method::Multigrid,
        };
        one(parts[0], parts[1], parts[2].parse().unwrap(), method);
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    println!("| case | nodes | unknowns | method | assemble s | setup s | solve s | 2nd load s | iterations | rel. residual | error vs reference | peak RSS MiB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut cases: Vec<String> = Vec::new();
    for kind in ["cubic", "random"] {
        for scene in ["uniaxial", "cantilever"] {
            for &n in &[1_000usize, 10_000, 30_000, 100_000, 300_000, 1_000_000] {
                if quick && n > 100_000 {
                    continue;
                }
                if kind == "random" && n > 300_000 {
                    continue; // generating it alone takes most of a minute
                }
                if scene == "cantilever" && n > 300_000 {
                    continue;
                }
                let mut methods = vec!["multigrid"];
                if n <= 30_000 {
                    methods.push("direct"); // ~9e4 unknowns at 3e4 nodes
                }
                if n <= 100_000 {
                    methods.push("cg");
                }
                for m in methods {
                    cases.push(format!("{kind}:{scene}:{n}:{m}"));
                }
            }
        }
    }
    for c in cases {
        common::run_case(&c);
    }
}
