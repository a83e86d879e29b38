//! Filling a mesh (issue 35): a UV sphere of 10^5 triangles filled with 10^6
//! nodes by the node-centred cubic lattice, against the built-in box of the
//! same volume (target: at most 5 s, and at most 1.3 times the box). Also the
//! mesh's check and index (what admission and the run do once) and a random
//! network's inside tests. Median of 5 runs. `cargo bench --bench mesh`.
//!
//! Then memory: one process per (triangles, nodes) pair checks, indexes and
//! fills a sphere and reports its peak resident set (VmHWM); a least-squares
//! fit RSS = c0 + c_t triangles + c_n nodes over the grid, and each row's
//! distance from it, show whether memory grows linearly in both.
//! `-- --memory-only` skips the timings.

use std::time::Instant;

use msm::geometry::mesh::{make, Mesh, MeshShape};
use msm::geometry::Shape;
use msm::network::cubic::{self, CubicParams};
use msm::Control;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        last = Some(f());
        times.push(t.elapsed().as_secs_f64());
    }
    (median(times), last.unwrap())
}

/// A UV sphere of about `triangles` triangles enclosing `nodes` lattice
/// sites at a = 1: its vertices and triangles, and its radius.
fn sphere(triangles: usize, nodes: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>, f64) {
    // 2 n^2 - 2 n triangles for n rings and n segments
    let n = ((triangles as f64 / 2.0).sqrt().round() as usize).max(4);
    let r = (3.0 * nodes / (4.0 * std::f64::consts::PI)).cbrt();
    let (v, t) = make::uv_sphere(r, n, n);
    (v, t, r)
}

fn mesh_of(v: Vec<[f64; 3]>, t: Vec<[u32; 3]>) -> Mesh {
    make::single(v, t).unwrap()
}

fn params(corner: bool) -> CubicParams {
    CubicParams {
        spacing: 1.0,
        s14: false,
        corner,
        density: 1.0,
    }
}

/// This process's peak resident set, MiB.
fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// The child of the memory table: check, index and fill one sphere, then
/// print `triangles nodes peak_MiB`.
fn memory_child(triangles: usize, nodes: f64) {
    let (v, t, _) = sphere(triangles, nodes);
    let shape = Shape::Mesh(Box::new(MeshShape::from_mesh(mesh_of(v, t))));
    let tri = shape.mesh().unwrap().summary().triangles;
    let net = cubic::build(&shape, &params(false), &Control::silent()).unwrap();
    println!("{tri} {} {}", net.nodes(), peak_rss_mib());
}

/// Solve the 3 x 3 normal equations of a least-squares fit y = X c.
fn fit(x: &[[f64; 3]], y: &[f64]) -> [f64; 3] {
    let mut a = [[0.0; 4]; 3];
    for (row, &yi) in x.iter().zip(y) {
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
            a[i][3] += row[i] * yi;
        }
    }
    // Gauss-Jordan on the augmented 3 x 4 matrix (positive definite: no
    // pivoting needed)
    for i in 0..3 {
        let p = a[i][i];
        a[i].iter_mut().skip(i).for_each(|x| *x /= p);
        let pivot = a[i];
        for (k, row) in a.iter_mut().enumerate() {
            if k != i {
                let f = row[i];
                row.iter_mut()
                    .zip(&pivot)
                    .skip(i)
                    .for_each(|(x, p)| *x -= f * p);
            }
        }
    }
    [a[0][3], a[1][3], a[2][3]]
}

fn memory_table() {
    let exe = std::env::current_exe().unwrap();
    let mut rows = Vec::new();
    for &triangles in &[10_000usize, 100_000, 400_000] {
        for &nodes in &[1.25e5, 1.0e6, 4.0e6] {
            let out = std::process::Command::new(&exe)
                .args(["--memory-child", &triangles.to_string(), &nodes.to_string()])
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let text = String::from_utf8_lossy(&out.stdout);
            let f: Vec<f64> = text
                .split_whitespace()
                .filter_map(|w| w.parse().ok())
                .collect();
            rows.push((f[0], f[1], f[2]));
        }
    }
    let x: Vec<[f64; 3]> = rows.iter().map(|r| [1.0, r.0, r.1]).collect();
    let y: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let c = fit(&x, &y);
    println!();
    println!("| triangles | nodes | peak RSS MiB | fit MiB | row / fit |");
    println!("| --- | --- | --- | --- | --- |");
    for r in &rows {
        let f = c[0] + c[1] * r.0 + c[2] * r.1;
        println!(
            "| {} | {} | {:.0} | {:.0} | {:.3} |",
            r.0,
            r.1,
            r.2,
            f,
            r.2 / f
        );
    }
    println!(
        "\nfit: {:.1} MiB + {:.0} bytes per triangle + {:.0} bytes per node",
        c[0],
        c[1] * 1048576.0,
        c[2] * 1048576.0
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--memory-child") {
        memory_child(args[i + 1].parse().unwrap(), args[i + 2].parse().unwrap());
        return;
    }
    if !args.iter().any(|a| a == "--memory-only") {
        timings();
    }
    memory_table();
}

fn timings() {
    let runs = 5;
    // 2 * 224 * 224 - 2 * 224 = 99 904 triangles, 10^6 a^3 of volume
    let (v, t, r) = sphere(100_352, 1.0e6);
    let triangles = t.len();
    let (check, mesh) = time(runs, || mesh_of(v.clone(), t.clone()));
    let volume = mesh.volume();
    let sphere = Shape::Mesh(Box::new(MeshShape::from_mesh(mesh)));
    let side = volume.cbrt();
    let boxed = Shape::Box {
        size: [side.round(); 3],
    };
    let p = params(false);
    let ctl = Control::silent();
    let (fill, net) = time(runs, || cubic::build(&sphere, &p, &ctl).unwrap());
    let nodes = net.nodes();
    drop(net);
    let (fill_box, net) = time(runs, || cubic::build(&boxed, &p, &ctl).unwrap());
    let box_nodes = net.nodes();
    drop(net);
    let corner = params(true);
    let (fill_corner, net) = time(runs, || cubic::build(&sphere, &corner, &ctl).unwrap());
    let corner_nodes = net.nodes();
    drop(net);
    // random points' inside tests, as RSA asks them
    let m = sphere.mesh().unwrap();
    let pts: Vec<[f64; 3]> = (0..1_000_000u64)
        .map(|i| {
            let h = |k: u64| {
                ((i.wrapping_mul(0x9E3779B97F4A7C15)
                    .wrapping_add(k.wrapping_mul(0x632BE59BD9B4E019)))
                    >> 11) as f64
                    / (1u64 << 53) as f64
            };
            [
                r * (2.0 * h(1) - 1.0),
                r * (2.0 * h(2) - 1.0),
                r * (2.0 * h(3) - 1.0),
            ]
        })
        .collect();
    let (inside, count) = time(runs, || pts.iter().filter(|p| m.contains(p)).count());
    println!("| what | size | median of {runs} (s) |");
    println!("| --- | --- | --- |");
    println!("| check and index the mesh | {triangles} triangles | {check:.3} |");
    println!("| fill the mesh, node-centred | {nodes} nodes | {fill:.3} |");
    println!("| fill the box of the same volume | {box_nodes} nodes | {fill_box:.3} |");
    println!("| ratio mesh / box | | {:.2} |", fill / fill_box);
    println!(
        "| fill the mesh, corner (cells wholly inside) | {corner_nodes} nodes | {fill_corner:.3} |"
    );
    println!("| 10^6 inside tests at random points | {count} inside | {inside:.3} |");
}
