//! What the benchmark binaries share.

#[allow(dead_code)] // the given bench's mesh files
pub mod msh;

/// Peak resident memory of this process so far (MiB), from /proc.
pub fn peak_rss_mib() -> f64 {
    proc_status_mib("self", "VmHWM:")
}

/// A memory figure (`VmRSS:`, `VmHWM:`...) of process `pid` ("self" for this
/// one), in MiB, from /proc; NaN where there is no /proc.
pub fn proc_status_mib(pid: &str, field: &str) -> f64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// Run one row of a table in a fresh process (`EXE --case CASE`), so each
/// row's peak memory is its own; print its output, or a row saying it crashed.
#[allow(dead_code)] // the networks bench runs its rows in-process
pub fn run_case(case: &str) {
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new(&exe)
        .args(["--case", case])
        .output()
        .unwrap();
    print!("{}", String::from_utf8_lossy(&out.stdout));
    if !out.status.success() {
        println!(
            "| {case} | crashed: {} |",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        );
    }
}

/// The solver benches' blocks: cubic s18 at a = 1, or random set A (min 0.8,
/// max 1.5, 1.29 nodes per unit volume, seed 1), about `nodes` nodes in an
/// `aspect`:1:1 box.
#[allow(dead_code)] // not every bench builds these
pub fn network(kind: &str, nodes: usize, aspect: f64) -> msm::network::Network {
    use msm::geometry::Shape;
    use msm::network::cubic::{self, CubicParams};
    use msm::network::random::{self, Count, RandomParams};
    let ctl = msm::Control::silent();
    if kind == "cubic" {
        let side = (nodes as f64 / aspect).cbrt().round().max(2.0);
        cubic::build(
            &Shape::Box {
                size: [aspect * side, side, side],
            },
            &CubicParams {
                spacing: 1.0,
                s14: false,
                corner: false,
                density: 1.0,
            },
            &ctl,
        )
        .unwrap()
    } else {
        let side = (nodes as f64 / 1.29 / aspect).cbrt();
        random::build(
            &Shape::Box {
                size: [aspect * side, side, side],
            },
            &RandomParams {
                min_distance: 0.8,
                max_distance: 1.5,
                count: Count::Nodes(nodes),
                seed: 1,
                mass_density: 1.0,
            },
            &ctl,
        )
        .unwrap()
    }
}
