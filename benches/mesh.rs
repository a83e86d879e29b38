//! Filling a mesh (issue 35): a UV sphere of 10^5 triangles filled with 10^6
//! nodes by the node-centred cubic lattice, against the built-in box of the
//! same volume (target: at most 5 s, and at most 1.3 times the box). Also the
//! mesh's check and index (what admission and the run do once) and a random
//! network's inside tests. Median of 5 runs. `cargo bench --bench mesh`.

use std::time::Instant;

use msm::geometry::mesh::{make, Format, Mesh, MeshShape, DEFAULT_MAX_TRIANGLES};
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

fn main() {
    let runs = 5;
    // 2 * 224 * 224 - 2 * 224 = 99 904 triangles
    let (rings, segments) = (224, 224);
    // radius for 10^6 a^3 of volume
    let r = (3.0e6 / (4.0 * std::f64::consts::PI)).cbrt();
    let (v, t) = make::uv_sphere(r, rings, segments);
    let triangles = t.len();
    let (check, mesh) = time(runs, || {
        let n = t.len();
        Mesh::new(
            Format::Stl,
            v.clone(),
            t.clone(),
            vec![0; n],
            vec!["stl".into()],
            DEFAULT_MAX_TRIANGLES,
        )
        .unwrap()
    });
    let volume = mesh.volume();
    let sphere = Shape::Mesh(Box::new(MeshShape::from_mesh(mesh)));
    let side = volume.cbrt();
    let boxed = Shape::Box {
        size: [side.round(); 3],
    };
    let p = CubicParams {
        spacing: 1.0,
        s14: false,
        corner: false,
        density: 1.0,
    };
    let ctl = Control::silent();
    let (fill, net) = time(runs, || cubic::build(&sphere, &p, &ctl).unwrap());
    let nodes = net.nodes();
    drop(net);
    let (fill_box, net) = time(runs, || cubic::build(&boxed, &p, &ctl).unwrap());
    let box_nodes = net.nodes();
    drop(net);
    let corner = CubicParams { corner: true, ..p };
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
