//! Reading given networks (issue 36, section 5): a 10^6-node, 10^7-spring
//! network read and checked in at most 3 s, a 10^6-tetrahedron mesh's
//! edges in at most 3 s, on 2 cores, with memory at most 1.5 times the
//! network's own size. `cargo bench --bench given`.
//!
//! Written to a temporary directory (`-- --dir D` keeps and reuses them):
//! - `net.npz`: a 100^3 grid (corners jittered by up to 0.2) with 10^7
//!   springs taken evenly from each node's 13 neighbours (s26, one way),
//!   in a shuffled order with their ends swapped at random (the worst case
//!   for a reader's sort), written by msm's own npz writer (positions,
//!   springs, constants, rest lengths, masses, displacements, flags);
//! - `net.lammps`: the same network as msm's LAMMPS data file (JSON has
//!   no room for it: msm writes JSON up to 5e4 nodes);
//! - `mesh-binary.msh`, `mesh-ascii.msh`: 55^3 unit cubes (jittered by
//!   0.1) cut into six Kuhn tetrahedra each, 998 250 tetrahedra on 175 616
//!   nodes, as Gmsh MSH 4.1 (`common/msh.rs`).
//!
//! Each file is read in a child process (`--case FILE RUNS`): `read_file`
//! (which for a mesh includes its springs, the unique tet edges) and
//! `GivenData::check`, timed over the runs (median, min, max), with the
//! process's CPU time per run (on a loaded machine), the peak resident set
//! (VmHWM) after the first, and for a mesh `tet_edges` timed alone. The network's own size is what the result holds: positions
//! (24 B per node), spring ends as held (two u64, 16 B per spring), the
//! per-spring and per-node arrays the file gives (8 B per value) and the
//! tetrahedra (four u64, 32 B); "compact" counts the ends and corners as
//! u32 (what msm's `Network` holds). Then `msm::job::admit_in` of a moduli
//! job on `net.npz` (digest, read, check, convex hull, estimate).
//! `-- --runs N` (default 5).

mod common;

use std::path::{Path, PathBuf};
use std::time::Instant;

use msm::network::given::{self, Fields, GivenData};

const NODES_SIDE: usize = 100;
const SPRINGS: usize = 10_000_000;
const CUBES: usize = 55;

fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn fmt((med, lo, hi): (f64, f64, f64)) -> String {
    format!("{med:.2} ({lo:.2}-{hi:.2})")
}

/// The grid network: positions and springs (shuffled, ends swapped).
fn grid_network() -> GivenData {
    let s = NODES_SIDE;
    let id = |x: usize, y: usize, z: usize| (x + s * (y + s * z)) as u64;
    let mut pos = Vec::with_capacity(s * s * s);
    for z in 0..s {
        for y in 0..s {
            for x in 0..s {
                let v = id(x, y, z);
                let r = |k: u64| 0.2 * (2.0 * common::msh::unit(v * 3 + k) - 1.0);
                pos.push([x as f64 + r(0), y as f64 + r(1), z as f64 + r(2)]);
            }
        }
    }
    // the 13 neighbours of s26 one way (the first non-zero offset positive)
    let mut offsets = Vec::new();
    for dz in -1i64..=1 {
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let o = [dx, dy, dz];
                if o.iter().find(|&&c| c != 0).is_some_and(|&c| c > 0) {
                    offsets.push(o);
                }
            }
        }
    }
    let mut candidates = Vec::new();
    for z in 0..s as i64 {
        for y in 0..s as i64 {
            for x in 0..s as i64 {
                for o in &offsets {
                    let (a, b, c) = (x + o[0], y + o[1], z + o[2]);
                    let inside = |v: i64| (0..s as i64).contains(&v);
                    if inside(a) && inside(b) && inside(c) {
                        candidates.push([
                            id(x as usize, y as usize, z as usize),
                            id(a as usize, b as usize, c as usize),
                        ]);
                    }
                }
            }
        }
    }
    // SPRINGS of them, evenly spread
    let total = candidates.len();
    let mut springs: Vec<[u64; 2]> = (0..total)
        .filter(|&c| (c + 1) * SPRINGS / total > c * SPRINGS / total)
        .map(|c| candidates[c])
        .collect();
    drop(candidates);
    // Fisher-Yates, deterministic
    for k in (1..springs.len()).rev() {
        let r = (common::msh::unit(1 << 40 | k as u64) * (k + 1) as f64) as usize;
        springs.swap(k, r.min(k));
        if common::msh::unit(1 << 41 | k as u64) < 0.5 {
            springs[k].swap(0, 1);
        }
    }
    GivenData {
        dim: 3,
        pos,
        springs,
        ..GivenData::default()
    }
}

/// Write the files (those not in `dir` yet).
fn write_files(dir: &Path) {
    let npz = dir.join("net.npz");
    let lammps = dir.join("net.lammps");
    if !npz.exists() || !lammps.exists() {
        let t = Instant::now();
        let data = grid_network();
        let net = data.network((NODES_SIDE as f64 - 1.0).powi(3), 1.0);
        drop(data);
        eprintln!("grid network built in {:.1} s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let f = std::io::BufWriter::new(std::fs::File::create(&npz).unwrap());
        msm::artifacts::npz::write(f, &net, &vec![0.0; 3 * net.nodes()], &[], &[]).unwrap();
        eprintln!("net.npz written in {:.1} s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let f = std::io::BufWriter::new(std::fs::File::create(&lammps).unwrap());
        msm::artifacts::lammps::write(f, &net, false).unwrap();
        eprintln!("net.lammps written in {:.1} s", t.elapsed().as_secs_f64());
    }
    for (name, binary) in [("mesh-binary.msh", true), ("mesh-ascii.msh", false)] {
        let path = dir.join(name);
        if path.exists() {
            continue;
        }
        let (pos, tets) = common::msh::kuhn_grid(CUBES, 0.1);
        let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        common::msh::write(&mut f, &pos, &tets, binary).unwrap();
    }
    let job = serde_json::json!({
        "network": {"kind": "given", "file": "net.npz"},
        "material": {"youngs_modulus": 100, "calibration": "scale"},
        "scenes": [{"kind": "moduli"}]
    });
    std::fs::write(dir.join("job.json"), job.to_string()).unwrap();
}

/// The result's own size (bytes): as held, and with u32 ids.
fn own_size(d: &GivenData) -> (f64, f64) {
    let (n, m) = (d.pos.len() as f64, d.springs.len() as f64);
    let opt = |a: &Option<Vec<f64>>| a.as_ref().map_or(0.0, |v| 8.0 * v.len() as f64);
    let arrays = opt(&d.spring_constants)
        + opt(&d.rest_lengths)
        + opt(&d.masses)
        + opt(&d.angle_constants)
        + opt(&d.rest_angles);
    let (q, h, p) = (
        d.tets.len() as f64,
        d.hexes.len() as f64,
        d.angles.len() as f64,
    );
    let held = 24.0 * n + 16.0 * m + 32.0 * q + 64.0 * h + 24.0 * p + arrays;
    let compact = 24.0 * n + 8.0 * m + 16.0 * q + 32.0 * h + 12.0 * p + arrays;
    (held, compact)
}

const MIB: f64 = (1u64 << 20) as f64;

/// This process's CPU time so far (user + system, s), from /proc: beside
/// the wall time on a loaded machine.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // the fields after the command's closing parenthesis: utime, stime are
    // the 12th and 13th
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}

/// The child: read and check `path` `runs` times, print the table's row.
fn case(path: &Path, runs: usize) {
    let limits = msm::job::Limits::default();
    let fields = Fields {
        root: "network.file",
        per_array: false,
    };
    let before = common::proc_status_mib("self", "VmRSS:");
    let (mut read, mut check, mut total) = (Vec::new(), Vec::new(), Vec::new());
    let mut peak = 0.0;
    let mut last = None;
    let cpu = cpu_seconds();
    for r in 0..runs {
        drop(last.take());
        let t = Instant::now();
        let (data, format) =
            given::read_file(path, "network.file", limits.max_nodes, limits.max_springs).unwrap();
        let t_read = t.elapsed().as_secs_f64();
        data.check(&fields).unwrap();
        let t_all = t.elapsed().as_secs_f64();
        read.push(t_read);
        check.push(t_all - t_read);
        total.push(t_all);
        if r == 0 {
            peak = common::peak_rss_mib();
        }
        last = Some((data, format));
    }
    let cpu = (cpu_seconds() - cpu) / runs as f64;
    let (data, format) = last.unwrap();
    let edges = if data.tets.is_empty() {
        "-".to_string()
    } else {
        let mut t = Vec::new();
        for _ in 0..runs {
            let s = Instant::now();
            let e = given::tet_edges(&data.tets);
            t.push(s.elapsed().as_secs_f64());
            assert_eq!(e.len(), data.springs.len());
        }
        fmt(stats(t))
    };
    let (held, compact) = own_size(&data);
    let file_mib = std::fs::metadata(path).map_or(f64::NAN, |m| m.len() as f64 / MIB);
    println!(
        "| {} ({format:?}, {file_mib:.0} MiB) | {} | {} | {} | {} | {} | {} | {cpu:.2} | {edges} | {peak:.0} (from {before:.0}) | {:.0} / {:.0} | {:.2} / {:.2} |",
        path.file_name().unwrap().to_string_lossy(),
        data.pos.len(),
        data.springs.len(),
        data.tets.len(),
        fmt(stats(read)),
        fmt(stats(check)),
        fmt(stats(total)),
        held / MIB,
        compact / MIB,
        peak * MIB / held,
        peak * MIB / compact,
    );
}

/// The child of the admission row: `msm::job::admit_in` of `job.json`.
fn admit_case(job: &Path, runs: usize) {
    let limits = msm::job::Limits::default();
    let text = std::fs::read_to_string(job).unwrap();
    let dir = job.parent().unwrap();
    let sources = msm::job::sources::Sources::local(dir);
    let mut times = Vec::new();
    let mut peak = 0.0;
    for r in 0..runs {
        let t = Instant::now();
        let plan = msm::job::admit_in(&text, &limits, None, &sources).unwrap();
        times.push(t.elapsed().as_secs_f64());
        if r == 0 {
            peak = common::peak_rss_mib();
        }
        drop(plan);
    }
    println!(
        "| admission of a moduli job on net.npz (`msm::job::admit_in`) | {} | peak {peak:.0} MiB |",
        fmt(stats(times))
    );
}

fn child(args: &[String], at: usize) -> Option<(PathBuf, usize)> {
    let path = PathBuf::from(args.get(at + 1)?);
    let runs = args.get(at + 2)?.parse().ok()?;
    Some((path, runs))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |f: &str| args.iter().position(|a| a == f);
    if let Some((path, runs)) = flag("--case").and_then(|at| child(&args, at)) {
        return case(&path, runs);
    }
    if let Some((path, runs)) = flag("--admit").and_then(|at| child(&args, at)) {
        return admit_case(&path, runs);
    }
    let runs: usize = flag("--runs")
        .and_then(|at| args.get(at + 1)?.parse().ok())
        .unwrap_or(5);
    let (dir, keep) = match flag("--dir").and_then(|at| args.get(at + 1)) {
        Some(d) => (PathBuf::from(d), true),
        None => (
            std::env::temp_dir().join(format!("msm-bench-given-{}", std::process::id())),
            false,
        ),
    };
    std::fs::create_dir_all(&dir).unwrap();
    write_files(&dir);
    let exe = std::env::current_exe().unwrap();
    let run = |mode: &str, path: &Path| {
        let out = std::process::Command::new(&exe)
            .args([mode, &path.to_string_lossy(), &runs.to_string()])
            .output()
            .unwrap();
        print!("{}", String::from_utf8_lossy(&out.stdout));
        if !out.status.success() {
            println!(
                "| {} | failed: {} |",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .last()
                    .unwrap_or("")
            );
        }
    };
    println!(
        "{} cores; {runs} runs each; times in s, median (min-max); memory in MiB\n",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!("| file | nodes | springs | tetrahedra | read | check | read + check | CPU s per read + check | tet edges alone | peak RSS | own size (held / compact) | peak / own (held / compact) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for name in ["net.npz", "mesh-binary.msh", "mesh-ascii.msh", "net.lammps"] {
        run("--case", &dir.join(name));
    }
    println!("\n| job | time | memory |\n|---|---|---|");
    run("--admit", &dir.join("job.json"));
    if !keep {
        std::fs::remove_dir_all(&dir).ok();
    }
}
