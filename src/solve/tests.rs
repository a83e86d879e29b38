//! Solver tests: the methods agree, analytic cases, refusals, cancellation.

use std::sync::atomic::{AtomicBool, Ordering};

use super::bc::{BoundaryConditions, Region};
use super::csr::Csr;
use super::row_groups::RowGroups;
use super::*;
use crate::control::Control;
use crate::geometry::Shape;
use crate::network::random::{self, Count, RandomParams};
use crate::network::{cubic, Angles, Lattice, Network, Springs};

fn bar(a: f64) -> Network {
    cubic::build(
        &Shape::Box {
            size: [4.0, 1.0, 1.0],
        },
        &cubic::CubicParams {
            spacing: a,
            s14: false,
            corner: false,
            density: 1.0,
        },
        &Control::silent(),
    )
    .unwrap()
}

fn random_block() -> Network {
    random::build(
        &Shape::Box {
            size: [16.0, 6.0, 6.0],
        },
        &RandomParams {
            min_distance: 0.8,
            max_distance: 1.5,
            count: Count::Density(1.29),
            seed: 3,
            mass_density: 1.0,
        },
        &Control::silent(),
    )
    .unwrap()
}

/// Clamp x < depth, load the far end: a cantilever.
fn cantilever(net: &Network, depth: f64) -> BoundaryConditions {
    let mut bc = BoundaryConditions::new(net);
    for v in (Region::Slab {
        axis: 0,
        min: -1.0,
        max: depth,
    })
    .select(net)
    {
        bc.fix(v);
    }
    let xmax = net.pos.iter().map(|p| p[0]).fold(f64::MIN, f64::max);
    let end = Region::Slab {
        axis: 0,
        min: xmax - 1e-9,
        max: xmax + 1.0,
    }
    .select(net);
    for &v in &end {
        bc.add_force(v, &[0.0, -0.1 / end.len() as f64, 0.0]);
    }
    bc
}

/// Stretch along x with free lateral motion and rigid modes removed.
fn uniaxial(net: &Network, strain: f64) -> BoundaryConditions {
    let mut bc = BoundaryConditions::new(net);
    let (lo, hi) = net
        .pos
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    for v in 0..net.nodes() as u32 {
        let x = net.pos[v as usize][0];
        if x < lo + 1.0 || x > hi - 1.0 {
            bc.prescribe(v, 0, strain * x);
        }
    }
    bc.remove_rigid_modes(net);
    bc
}

fn solve_with(net: &Network, bc: &BoundaryConditions, method: Method) -> (Vec<f64>, SolveReport) {
    let opts = SolverOptions {
        method,
        tolerance: 1e-12,
        max_iterations: 50_000,
    };
    let sys = LinearSystem::new(net, bc, &opts, &Control::silent()).unwrap();
    sys.solve(net, bc, &Control::silent()).unwrap()
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    d / b.iter().map(|x| x * x).sum::<f64>().sqrt()
}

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
    assert!(t.elapsed().as_secs_f64() < 1.5);
}

fn tip_deflection(net: &Network, u: &[f64]) -> f64 {
    let xmax = net.pos.iter().map(|p| p[0]).fold(f64::MIN, f64::max);
    let end: Vec<usize> = (0..net.nodes())
        .filter(|&v| net.pos[v][0] > xmax - 1e-9)
        .collect();
    end.iter().map(|&v| u[3 * v + 1]).sum::<f64>() / end.len() as f64
}

fn calibrated_bar(a: f64) -> Network {
    let mut net = bar(a);
    crate::theory::calibrate::calibrate(
        &mut net,
        &crate::theory::calibrate::Target {
            youngs_modulus: Some(250.0),
            spring_constant: None,
            poisson_ratio: None,
            auto_angular: false,
        },
    )
    .unwrap();
    net
}

fn scaled(bc: &BoundaryConditions, s: f64) -> BoundaryConditions {
    let mut b = bc.clone();
    b.force.iter_mut().for_each(|f| *f *= s);
    b
}

#[test]
fn nonlinear_matches_linear_for_tiny_loads() {
    let net = calibrated_bar(0.25);
    let bc = scaled(&cantilever(&net, 0.2), 1e-3); // total force 1e-4
    for method in [Method::Direct, Method::Multigrid] {
        let opts = SolverOptions {
            method,
            tolerance: 1e-12,
            max_iterations: 10_000,
        };
        let sys = LinearSystem::new(&net, &bc, &opts, &Control::silent()).unwrap();
        let (ul, _) = sys.solve(&net, &bc, &Control::silent()).unwrap();
        let (un, rep) = nonlinear::solve(
            &net,
            &bc,
            &sys,
            &opts,
            &Default::default(),
            &Control::silent(),
        )
        .unwrap();
        assert!(
            rel_diff(&un, &ul) < 1e-4,
            "{method:?}: {} {rep:?}",
            rel_diff(&un, &ul)
        );
    }
}

#[test]
fn nonlinear_cantilever_converges_under_a_large_load() {
    // physics.md 4.3: F = 4.1 on the 4 x 1 x 1 bar, E = 250
    let net = calibrated_bar(0.25);
    let bc = scaled(&cantilever(&net, 0.2), 41.0);
    let opts = SolverOptions::default();
    let sys = LinearSystem::new(&net, &bc, &opts, &Control::silent()).unwrap();
    let (ul, _) = sys.solve(&net, &bc, &Control::silent()).unwrap();
    let (un, rep) = nonlinear::solve(
        &net,
        &bc,
        &sys,
        &opts,
        &Default::default(),
        &Control::silent(),
    )
    .unwrap();
    let (lin, non) = (tip_deflection(&net, &ul), tip_deflection(&net, &un));
    eprintln!("linear tip {lin}, nonlinear tip {non}, {rep:?}");
    assert!(rep.newton_iterations <= 60 && rep.cutbacks <= 2, "{rep:?}");
    assert!(rep.relative_residual <= 1e-9);
    // the linear theory overshoots: the bent bar carries the load partly by tension
    assert!(
        lin < -3.0 && non > lin && non < -1.0,
        "linear {lin}, nonlinear {non}"
    );
}

/// The identity preconditioner.
struct Identity;

impl cg::Preconditioner for Identity {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
    }
}

#[test]
fn the_lanczos_estimate_finds_the_condition_number_of_a_known_spectrum() {
    // diag(1, ..., 100) and a tridiagonal (1D Laplacian) with known ends
    let n = 100;
    let diag = Csr {
        nrows: n,
        ncols: n,
        row_ptr: (0..=n).collect(),
        col: (0..n as u32).collect(),
        val: (1..=n).map(|i| i as f64).collect(),
    };
    let b = vec![1.0; n];
    let (_, o) = cg::pcg(&diag, &b, &Identity, 1e-12, 1000, &Control::silent(), "t").unwrap();
    let k = o.condition_estimate.unwrap();
    assert!((k / 100.0 - 1.0).abs() < 1e-6, "{k}");
    // scaling the matrix by 1e-9 or 1e12 changes nothing (relative throughout)
    for s in [1e-9, 1e12] {
        let scaled = Csr {
            val: diag.val.iter().map(|v| v * s).collect(),
            ..diag.clone()
        };
        let (_, o) = cg::pcg(&scaled, &b, &Identity, 1e-12, 1000, &Control::silent(), "t").unwrap();
        let ks = o.condition_estimate.unwrap();
        assert!((ks / k - 1.0).abs() < 1e-8, "{s}: {ks} vs {k}");
    }
    // 1D Laplacian with Dirichlet ends: eigenvalues 2 - 2 cos(j pi / (n + 1))
    let mut row_ptr = vec![0];
    let (mut col, mut val) = (Vec::new(), Vec::new());
    for r in 0..n {
        for c in r.saturating_sub(1)..(r + 2).min(n) {
            col.push(c as u32);
            val.push(if c == r { 2.0 } else { -1.0 });
        }
        row_ptr.push(col.len());
    }
    let lap = Csr {
        nrows: n,
        ncols: n,
        row_ptr,
        col,
        val,
    };
    let (x, o) = cg::pcg(&lap, &b, &Identity, 1e-12, 1000, &Control::silent(), "t").unwrap();
    assert!(x.iter().all(|v| v.is_finite()));
    let th = |j: f64| 2.0 - 2.0 * (j * std::f64::consts::PI / (n as f64 + 1.0)).cos();
    // b = 1 excites only the symmetric modes: the largest it sees is j = n - 1
    let exact = th(n as f64 - 1.0) / th(1.0);
    let k = o.condition_estimate.unwrap();
    assert!((k / exact - 1.0).abs() < 1e-3, "{k} vs {exact}");
}

#[test]
fn tridiagonal_extremes_match_a_dense_eigen_solve() {
    let d = [4.0, 1.0, 3.0, 2.5, 7.0];
    let e = [0.5, -1.2, 0.3, 2.0];
    let (lo, hi) = cg::tridiagonal_extremes(&d, &e).unwrap();
    let mut m = nalgebra::DMatrix::<f64>::zeros(5, 5);
    for k in 0..5 {
        m[(k, k)] = d[k];
        if k < 4 {
            m[(k, k + 1)] = e[k];
            m[(k + 1, k)] = e[k];
        }
    }
    let ev = m.symmetric_eigenvalues();
    let (elo, ehi) = (ev.min(), ev.max());
    assert!(
        (lo - elo).abs() < 1e-9 * ehi && (hi - ehi).abs() < 1e-9 * ehi,
        "{lo} {hi} vs {elo} {ehi}"
    );
    assert!(cg::tridiagonal_extremes(&[], &[]).is_none());
    assert!(cg::tridiagonal_extremes(&[f64::NAN], &[]).is_none());
}

#[test]
fn iterative_reports_carry_a_condition_estimate_and_direct_none() {
    let net = bar(0.25);
    let bc = cantilever(&net, 0.2);
    let (_, rd) = solve_with(&net, &bc, Method::Direct);
    assert_eq!(rd.condition_estimate, None);
    let (_, rc) = solve_with(&net, &bc, Method::Cg);
    let (_, rm) = solve_with(&net, &bc, Method::Multigrid);
    let (kc, km) = (
        rc.condition_estimate.unwrap(),
        rm.condition_estimate.unwrap(),
    );
    // multigrid preconditions far better than block Jacobi
    assert!(
        kc > 10.0 && km >= 1.0 && km < kc / 10.0,
        "cg {kc}, multigrid {km}"
    );
}

/// A triangular sheet of spacing 0.5, with the given angular constant.
fn sheet(size: [f64; 2], angular: f64) -> Network {
    crate::network::triangular::build(
        &Shape::Rectangle { size },
        &crate::network::triangular::TriangularParams {
            spacing: 0.5,
            angular,
            density: 1.0,
        },
        &Control::silent(),
    )
    .unwrap()
}

/// A triangular sheet with angular springs, its nodes displaced a little.
fn kirkwood_sheet() -> (Network, Vec<f64>) {
    let net = sheet([4.0, 2.0], 0.8);
    let u: Vec<f64> = (0..2 * net.nodes())
        .map(|i| 0.02 * ((i as f64 * 0.7).sin() + 0.3 * (i as f64 * 1.3).cos()))
        .collect();
    (net, u)
}

#[test]
fn angular_springs_assemble_their_energy_forces_and_exact_tangent() {
    let (net, u) = kirkwood_sheet();
    let n2 = 2 * net.nodes();
    let bc = BoundaryConditions::new(&net);
    let dofs = assemble::DofMap::new(&bc);
    let mut k = assemble::Stiffness::pattern(&net, &dofs);
    // the exact tangent is the derivative of the gradient
    k.fill(&net, &dofs, Some(&u), false);
    let mut g0 = vec![0.0; n2];
    let e0 = assemble::energy_and_gradient(&net, &u, &mut g0, None);
    let h = 1e-6;
    let mut col = vec![0.0; n2];
    for probe in [0usize, 7, 33, n2 / 2, n2 - 1] {
        let (mut up, mut um) = (u.clone(), u.clone());
        up[probe] += h;
        um[probe] -= h;
        let (mut gp, mut gm) = (vec![0.0; n2], vec![0.0; n2]);
        let ep = assemble::energy_and_gradient(&net, &up, &mut gp, None);
        let em = assemble::energy_and_gradient(&net, &um, &mut gm, None);
        // the gradient is the energy's derivative
        let fd = (ep - em) / (2.0 * h);
        assert!(
            (fd - g0[probe]).abs() < 1e-6 * (1.0 + e0),
            "{fd} vs {}",
            g0[probe]
        );
        let mut e = vec![0.0; n2];
        e[probe] = 1.0;
        k.matrix.mul_vec(&e, &mut col);
        for r in 0..n2 {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            assert!(
                (fd - col[r]).abs() < 1e-5,
                "K[{r}][{probe}] {} vs {fd}",
                col[r]
            );
        }
    }
    // the linear stiffness is the tangent at rest, and K u its linear forces
    k.fill(&net, &dofs, None, false);
    let mut ku = vec![0.0; n2];
    k.matrix.mul_vec(&u, &mut ku);
    let mut lin = vec![0.0; n2];
    assemble::linear_forces(&net, &u, &mut lin);
    assert!(rel_diff(&ku, &lin) < 1e-12);
    // rigid motions store no energy and the matrix kills them (3 in 2D)
    for mode in bc::rigid_modes(&net, None) {
        let mut km = vec![0.0; n2];
        k.matrix.mul_vec(&mode, &mut km);
        assert!(km.iter().map(|x| x.abs()).fold(0.0, f64::max) < 1e-10);
    }
}

#[test]
fn methods_agree_on_a_sheet_with_angular_springs() {
    let (net, _) = kirkwood_sheet();
    let mut bc = BoundaryConditions::new(&net);
    for v in 0..net.nodes() {
        let x = net.pos[v][0];
        if x < 0.3 {
            bc.fix(v as u32);
        } else if x > 3.7 {
            bc.add_force(v as u32, &[0.0, -0.01, 0.0]);
        }
    }
    let (ud, rd) = solve_with(&net, &bc, Method::Direct);
    assert!(rd.relative_residual < 1e-12);
    for method in [Method::Cg, Method::Multigrid] {
        let (u, r) = solve_with(&net, &bc, method);
        assert!(
            rel_diff(&u, &ud) < 1e-7,
            "{method:?}: {}",
            rel_diff(&u, &ud)
        );
        assert!(r.relative_residual < 1e-9);
    }
    // without its angles the same sheet is softer in bending
    let mut central = net.clone();
    central.angles = Angles::default();
    let (uc, _) = solve_with(&central, &bc, Method::Direct);
    let tip = |u: &[f64]| u.iter().skip(1).step_by(2).cloned().fold(0.0, f64::min);
    assert!(tip(&uc) < tip(&ud), "{} vs {}", tip(&uc), tip(&ud));
}

#[test]
fn angle_terms_land_on_the_free_rows_when_a_node_keeps_one_component() {
    // grips like uniaxial's: one component prescribed at vertices of angles
    let (net, u) = kirkwood_sheet();
    let mut bc = BoundaryConditions::new(&net);
    for v in 0..net.nodes() {
        if net.pos[v][0] < 0.3 || v % 7 == 0 {
            bc.prescribe(v as u32, 0, 0.0);
        }
        if v % 11 == 0 {
            bc.prescribe(v as u32, 1, 0.0);
        }
    }
    let dofs = assemble::DofMap::new(&bc);
    let mut k = assemble::Stiffness::pattern(&net, &dofs);
    k.fill(&net, &dofs, None, false);
    // u zero on the prescribed dofs: K_ff u_f equals the free rows of the
    // full network's linear forces
    let full = dofs.full(&dofs.gather(&u), &vec![0.0; u.len()]);
    let mut all = vec![0.0; u.len()];
    assemble::linear_forces(&net, &full, &mut all);
    let mut ku = vec![0.0; dofs.len()];
    k.matrix.mul_vec(&dofs.gather(&full), &mut ku);
    assert!(rel_diff(&ku, &dofs.gather(&all)) < 1e-12);
    // and the tangent at u likewise against finite differences of the gradient
    let mut t = assemble::Stiffness::pattern(&net, &dofs);
    t.fill(&net, &dofs, Some(&full), false);
    let n2 = u.len();
    let probe = dofs.dof[dofs.len() / 3] as usize;
    let h = 1e-6;
    let (mut up, mut um) = (full.clone(), full.clone());
    up[probe] += h;
    um[probe] -= h;
    let (mut gp, mut gm) = (vec![0.0; n2], vec![0.0; n2]);
    assemble::energy_and_gradient(&net, &up, &mut gp, None);
    assemble::energy_and_gradient(&net, &um, &mut gm, None);
    let mut e = vec![0.0; n2];
    e[probe] = 1.0;
    let mut col = vec![0.0; dofs.len()];
    t.matrix.mul_vec(&dofs.gather(&e), &mut col);
    for (f, &d) in dofs.dof.iter().enumerate() {
        let fd = (gp[d as usize] - gm[d as usize]) / (2.0 * h);
        assert!((fd - col[f]).abs() < 1e-5, "row {d}: {} vs {fd}", col[f]);
    }
}

/// The matrix-free stiffness is the assembled one: the same products to
/// round-off and, rounded to f32, the same rows; lattices share a few table
/// entries, random networks have one per spring.
#[test]
fn the_matrix_free_stiffness_is_the_assembled_one() {
    use super::matrix_free::SpringOperator;
    use super::operator::Operator;
    let lattice = bar(0.25);
    // a spacing that is no binary fraction: positions rounded differently
    let odd = cubic::build(
        &Shape::Box {
            size: [3.0, 0.9, 0.9],
        },
        &cubic::CubicParams {
            spacing: 0.3,
            s14: false,
            corner: true,
            density: 1.0,
        },
        &Control::silent(),
    )
    .unwrap();
    let random = random_block();
    let plane = sheet([12.0, 6.0], 0.0);
    // angular springs keep the assembled matrix
    let angled = sheet([12.0, 6.0], 0.3);
    let (adofs, _) = assemble_linear(&angled, &uniaxial(&angled, 0.01)).unwrap();
    assert!(SpringOperator::new(&angled, &adofs).is_none());
    for (net, bc, few) in [
        (&plane, uniaxial(&plane, 0.01), true),
        (&lattice, cantilever(&lattice, 0.3), true),
        (&lattice, uniaxial(&lattice, 0.01), true),
        (&odd, uniaxial(&odd, 0.01), true),
        (&random, uniaxial(&random, 0.01), false),
    ] {
        let (dofs, k) = assemble_linear(net, &bc).unwrap();
        let op = SpringOperator::new(net, &dofs).unwrap();
        assert_eq!(Operator::nrows(&op), dofs.len());
        assert_eq!(op.nnz(), k.matrix.nnz());
        assert_eq!(
            op.distinct_springs() < 100,
            few,
            "{}",
            op.distinct_springs()
        );
        let x: Vec<f64> = (0..dofs.len())
            .map(|i| ((i * 37) % 11) as f64 - 5.0)
            .collect();
        let (mut y0, mut y1) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        k.matrix.mul_vec(&x, &mut y0);
        op.apply(&x, &mut y1);
        let scale = y0.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for (a, b) in y0.iter().zip(&y1) {
            assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
        }
        // the f32 rows computed a node at a time, read from any row
        let top = k.matrix.val.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let mut buf = Default::default();
        let mut diag = Vec::new();
        for r in 0..dofs.len() {
            let (c0, v0) = k.matrix.row(r);
            let view = RowGroups::rows_at(&op, r, &mut buf);
            assert_eq!(view.first, r);
            assert_eq!(view.count, RowGroups::run_len(&op, r));
            assert_eq!(view.cols, c0, "row {r}");
            for (a, &b) in v0.iter().zip(view.vals(0)) {
                assert!((a - b as f64).abs() <= 1e-6 * top, "row {r}: {a} vs {b}");
            }
            for q in 1..view.count {
                let mut other = Default::default();
                let next = RowGroups::rows_at(&op, r + q, &mut other);
                assert_eq!(view.vals(q), next.vals(0));
            }
            let d = c0.binary_search(&(r as u32)).unwrap();
            diag.push(v0[d] as f32 as f64);
        }
        assert_eq!(RowGroups::diagonal(&op), diag);
    }
}

/// Multigrid on the matrix-free stiffness solves what the direct solver
/// solves, in 3D and on a 2D sheet without angular springs.
#[test]
fn matrix_free_multigrid_agrees_with_direct() {
    let plane = sheet([30.0, 10.0], 0.0);
    let block = bar(0.25);
    for (net, bc) in [
        (&plane, uniaxial(&plane, 0.01)),
        (&block, cantilever(&block, 0.3)),
    ] {
        let sys = LinearSystem::new(
            net,
            &bc,
            &SolverOptions {
                method: Method::Multigrid,
                tolerance: 1e-12,
                max_iterations: 1000,
            },
            &Control::silent(),
        )
        .unwrap();
        assert!(matches!(sys.fine, Fine::MatrixFree(_)));
        let (u, rep) = sys.solve(net, &bc, &Control::silent()).unwrap();
        assert!(rep.relative_residual <= 1e-12, "{rep:?}");
        let (v, _) = solve_with(net, &bc, Method::Direct);
        let scale = v.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let diff = u
            .iter()
            .zip(&v)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff <= 1e-8 * scale, "{diff} against {scale}");
    }
}

/// Multigrid gives the same bits on 1 and 3 threads: the matrix-free
/// lattice (structured blocks) and a random network (greedy aggregates),
/// each large enough that every parallel product splits into chunks.
#[test]
fn multigrid_bits_do_not_depend_on_the_thread_count() {
    let lattice = cubic::build(
        &Shape::Box {
            size: [12.0, 4.0, 4.0],
        },
        &cubic::CubicParams {
            spacing: 0.25,
            s14: false,
            corner: true,
            density: 1.0,
        },
        &Control::silent(),
    )
    .unwrap();
    let random = random::build(
        &Shape::Box {
            size: [40.0, 20.0, 20.0],
        },
        &RandomParams {
            min_distance: 0.8,
            max_distance: 1.5,
            count: Count::Density(1.29),
            seed: 3,
            mass_density: 1.0,
        },
        &Control::silent(),
    )
    .unwrap();
    for net in [&lattice, &random] {
        let bc = uniaxial(net, 0.01);
        let solve = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let sys = LinearSystem::new(
                    net,
                    &bc,
                    &SolverOptions {
                        method: Method::Multigrid,
                        tolerance: 1e-10,
                        max_iterations: 500,
                    },
                    &Control::silent(),
                )
                .unwrap();
                assert!(matches!(sys.fine, Fine::MatrixFree(_)));
                sys.solve(net, &bc, &Control::silent()).unwrap()
            })
        };
        let (u1, r1) = solve(1);
        let (u3, r3) = solve(3);
        assert!(r1.relative_residual <= 1e-10, "{r1:?}");
        assert_eq!(r1.iterations, r3.iterations);
        assert!(u1.iter().zip(&u3).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
