//! Network generation benchmark: prints a table of build time, memory and
//! statistics for cubic and random (paper set A) networks from 10^3 to 10^6 nodes.
//! Run with `cargo bench --bench networks` (add `-- --quick` to stop at 10^5, or
//! `-- --density X --nodes N` for one random network).

mod common;
use common::peak_rss_mib;

use std::time::Instant;

use msm::geometry::Shape;
use msm::network::cubic::{self, CubicParams};
use msm::network::random::{self, Count, RandomParams};
use msm::network::stats;
use msm::Control;

fn row(kind: &str, target: usize, f: impl FnOnce() -> msm::network::Network) {
    let t = Instant::now();
    let net = f();
    let secs = t.elapsed().as_secs_f64();
    let s = stats::compute(&net, &Control::silent()).unwrap();
    println!(
        "| {kind:<22} | {target:>9} | {:>9} | {:>10} | {:>6.2} | {:>6.3} | {:>8.3} | {:>9.1} | {:>9.1} |",
        s.nodes,
        s.springs,
        s.mean_springs_per_node,
        s.mean_length / s.characteristic_length,
        secs,
        net.memory_bytes() as f64 / (1u64 << 20) as f64,
        peak_rss_mib()
    );
}

fn random_row(n: usize, density: f64, min_d: f64, max_d: f64) {
    let side = (n as f64 / density).cbrt();
    row(&format!("random n={density} L={max_d}"), n, || {
        random::build(
            &Shape::Box { size: [side; 3] },
            &RandomParams {
                min_distance: min_d,
                max_distance: max_d,
                count: Count::Nodes(n),
                seed: 1,
                mass_density: 1.0,
            },
            &Control::silent(),
        )
        .expect("random network")
    });
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let get = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse::<f64>().ok())
    };
    println!("| network                | requested |     nodes |    springs |      S |  <L>/l | build s | network MiB | peak RSS MiB |");
    println!("|------------------------|-----------|-----------|------------|--------|--------|---------|-------------|--------------|");
    if let (Some(d), Some(n)) = (get("--density"), get("--nodes")) {
        random_row(
            n as usize,
            d,
            get("--min").unwrap_or(0.8),
            get("--max").unwrap_or(1.5),
        );
        return;
    }
    let sizes: &[usize] = if quick {
        &[1_000, 10_000, 100_000]
    } else {
        &[1_000, 10_000, 100_000, 1_000_000]
    };
    for &n in sizes {
        let cells = (n as f64).cbrt().round();
        row("cubic s18", n, || {
            cubic::build(
                &Shape::Box { size: [cells; 3] },
                &CubicParams {
                    spacing: 1.0,
                    s14: false,
                    corner: false,
                    density: 1.0,
                },
                &Control::silent(),
            )
            .expect("cubic lattice")
        });
    }
    for &n in sizes {
        random_row(n, 1.29, 0.8, 1.5);
    }
}
