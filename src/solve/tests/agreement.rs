//! The methods agree with each other and with analytic cases; bad problems are refused; a solve can be canceled.

use super::*;

#[test]
fn methods_agree_on_lattice_and_random_problems() {
    let cases = [(bar(0.25), true), (random_block(), false)];
    for (net, is_cantilever) in cases {
        let bc = if is_cantilever {
            cantilever(&net, 0.2)
        } else {
            uniaxial(&net, -0.001)
        };
        let (ud, rd) = solve_with(&net, &bc, Method::Direct);
        assert_eq!(rd.method, "direct");
        assert!(rd.relative_residual < 1e-10, "{rd:?}");
        for m in [Method::Cg, Method::Multigrid] {
            let (u, r) = solve_with(&net, &bc, m);
            assert!(
                rel_diff(&u, &ud) < 1e-8,
                "{m:?}: {} {r:?}",
                rel_diff(&u, &ud)
            );
            assert!(r.iterations > 0 && r.relative_residual <= 1e-11, "{r:?}");
            eprintln!("{m:?}: {} iterations", r.iterations);
        }
    }
}

#[test]
fn multigrid_needs_far_fewer_iterations_than_jacobi() {
    let net = random_block();
    let bc = uniaxial(&net, -0.001);
    let (_, cg) = solve_with(&net, &bc, Method::Cg);
    let (_, mg) = solve_with(&net, &bc, Method::Multigrid);
    assert!(mg.levels.unwrap() >= 2);
    eprintln!(
        "mg {} cg {} levels {:?}",
        mg.iterations, cg.iterations, mg.levels
    );
    assert!(
        mg.iterations * 4 < cg.iterations,
        "mg {} cg {}",
        mg.iterations,
        cg.iterations
    );
}

fn line(ks: &[f64]) -> Network {
    let n = ks.len() + 1;
    let mut springs = Springs::default();
    for (s, &k) in ks.iter().enumerate() {
        springs.push(s as u32, s as u32 + 1, k, 1.0);
    }
    Network {
        dim: 3,
        pos: (0..n).map(|i| [i as f64, 0.0, 0.0]).collect(),
        mass: vec![1.0; n],
        surface: vec![true; n],
        springs,
        angles: Angles::default(),
        volume: 1.0,
        spring_constant: 1.0,
        angular_constant: 0.0,
        lattice: Lattice::Random {
            min_distance: 1.0,
            max_distance: 1.1,
        },
    }
}

/// Fix node 0, keep the others on the x axis, pull the last one.
fn pulled(net: &Network, f: f64) -> BoundaryConditions {
    let mut bc = BoundaryConditions::new(net);
    bc.fix(0);
    for v in 1..net.nodes() as u32 {
        bc.prescribe(v, 1, 0.0);
        bc.prescribe(v, 2, 0.0);
    }
    bc.add_force(net.nodes() as u32 - 1, &[f, 0.0, 0.0]);
    bc
}

#[test]
fn two_and_three_node_analytic_cases() {
    for m in [Method::Direct, Method::Cg] {
        let net = line(&[2.0]);
        let (u, _) = solve_with(&net, &pulled(&net, 1.0), m);
        assert!((u[3] - 0.5).abs() < 1e-12, "{u:?}");
        // springs in series: u1 = F/k1, u2 = F/k1 + F/k2
        let net = line(&[2.0, 4.0]);
        let (u, _) = solve_with(&net, &pulled(&net, 1.0), m);
        assert!((u[3] - 0.5).abs() < 1e-12);
        assert!((u[6] - 0.75).abs() < 1e-12);
    }
}

#[test]
fn floppy_and_unconstrained_networks_are_refused() {
    // a dangling node with one spring
    let mut net = bar(0.5);
    net.pos.push([5.0, 0.25, 0.25]);
    net.mass.push(1.0);
    net.surface.push(true);
    net.springs.push(31, 32, 1.0, 1.0);
    let bc = cantilever(&net, 0.3);
    let e = LinearSystem::new(&net, &bc, &SolverOptions::default(), &Control::silent())
        .err()
        .unwrap();
    assert!(
        e.message().contains("floppy node") && e.message().contains("32"),
        "{e}"
    );
    // a free body under load
    let net = bar(0.5);
    let mut bc = BoundaryConditions::new(&net);
    bc.add_force(3, &[1.0, 0.0, 0.0]);
    let e = LinearSystem::new(&net, &bc, &SolverOptions::default(), &Control::silent())
        .err()
        .unwrap();
    assert!(
        e.message().contains("rigid body") && e.message().contains("0 of its 6"),
        "{e}"
    );
    // removing rigid modes adds exactly six constraints and makes it solvable
    assert_eq!(bc.remove_rigid_modes(&net).len(), 6);
    assert!(LinearSystem::new(&net, &bc, &SolverOptions::default(), &Control::silent()).is_ok());
    // a second, unconnected piece is found too
    let mut two = bar(0.5);
    let shift = two.nodes() as u32;
    let other = bar(0.5);
    for p in &other.pos {
        two.pos.push([p[0] + 10.0, p[1], p[2]]);
        two.mass.push(1.0);
        two.surface.push(true);
    }
    for s in 0..other.springs.len() {
        two.springs.push(
            other.springs.i[s] + shift,
            other.springs.j[s] + shift,
            1.0,
            other.springs.rest[s],
        );
    }
    let bc = cantilever(&two, 0.3);
    let e = LinearSystem::new(&two, &bc, &SolverOptions::default(), &Control::silent())
        .err()
        .unwrap();
    assert!(e.message().contains("one of 2 pieces"), "{e}");
}

#[test]
fn cancellation_stops_a_long_solve() {
    let net = random_block();
    let bc = uniaxial(&net, -0.001);
    let cancel = AtomicBool::new(false);
    let ctl = Control::new(&|_| {}, &cancel);
    let opts = SolverOptions {
        method: Method::Cg,
        tolerance: 1e-300,
        max_iterations: usize::MAX,
    };
    let sys = LinearSystem::new(&net, &bc, &opts, &ctl).unwrap();
    let t = std::time::Instant::now();
    std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(200));
            cancel.store(true, Ordering::Relaxed);
        });
        let e = sys.solve(&net, &bc, &ctl).err().unwrap();
        assert_eq!(e, crate::error::Error::Canceled);
    });
    // uncanceled, this solve (tolerance 1e-300, no iteration cap) would
    // never end: any bound proves the flag is read, and a wide one never
    // trips on a loaded machine
    assert!(t.elapsed().as_secs_f64() < 10.0);
}
