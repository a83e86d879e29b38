//! The matrix-free operator is the assembled stiffness; multigrid on it agrees with direct and gives the same bits on any thread count.

use super::*;

/// A corner-placed lattice whose spacing is no binary fraction: its
/// positions are rounded differently from place to place.
fn odd_lattice() -> Network {
    cubic::build(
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
    .unwrap()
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
    let odd = odd_lattice();
    let random = random_block();
    let plane = sheet([12.0, 6.0], 0.0);
    // angular springs keep the assembled matrix
    let angled = sheet([12.0, 6.0], 0.3);
    let (adofs, _) = assemble_linear(&angled, &uniaxial(&angled, 0.01)).unwrap();
    assert!(SpringOperator::new(&angled, &adofs).is_none());
    let wide = sheet([40.0, 20.0], 0.0);
    let fine = bar(0.125);
    // (network, supports, few distinct springs, nodes share patterns): the
    // small networks' supports make patterns of a quarter of their nodes
    // or more, which may then be listed
    for (net, bc, few, shared) in [
        (&plane, uniaxial(&plane, 0.01), true, None),
        (&wide, uniaxial(&wide, 0.01), true, Some(true)),
        (&lattice, cantilever(&lattice, 0.3), true, None),
        (&lattice, uniaxial(&lattice, 0.01), true, None),
        (&fine, uniaxial(&fine, 0.01), true, Some(true)),
        (&fine, cantilever(&fine, 0.3), true, Some(true)),
        (&odd, uniaxial(&odd, 0.01), true, None),
        (&random, uniaxial(&random, 0.01), false, Some(false)),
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
        // shared or listed, the same bits
        if let Some(shared) = shared {
            assert_eq!(op.patterned(), shared, "{} nodes", net.nodes());
        }
        // the fine bar's interior (a third of its nodes) four at a time,
        // where the CPU can
        if net.dim == 3 && shared == Some(true) && crate::solve::matrix_free::lanes_available() {
            assert!(
                4 * op.nodes_in_lanes() > net.nodes(),
                "{}",
                op.nodes_in_lanes()
            );
        }
        let listed = SpringOperator::listed(net, &dofs).unwrap();
        assert!(!listed.patterned());
        let mut y2 = vec![0.0; x.len()];
        listed.apply(&x, &mut y2);
        assert!(y1.iter().zip(&y2).all(|(a, b)| a.to_bits() == b.to_bits()));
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
            let mut other = Default::default();
            let same = RowGroups::rows_at(&listed, r, &mut other);
            assert_eq!(same.cols, view.cols);
            assert_eq!(same.vals(0), view.vals(0));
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
    let random = random_box([40.0, 20.0, 20.0]);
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

/// The exact springs' matrix-free force and energy are the static solver's
/// (`energy_and_gradient` on the full vector, held components zero) to
/// round-off: on lattices (one with no binary-fraction spacing), a random
/// network and a 2D sheet, under displacements large enough to rotate the
/// springs, with pre-stressed springs among them (also between held nodes),
/// and with the same bits on 1 and 3 threads.
#[test]
fn the_exact_springs_kernel_is_the_static_solvers_energy_and_gradient() {
    use super::assemble::energy_and_gradient;
    use super::matrix_free::SpringOperator;
    use crate::solve::matrix_free::exact::ExactSprings;
    let odd = odd_lattice();
    let mut prestressed = bar(0.25);
    for s in (0..prestressed.springs.len()).step_by(7) {
        prestressed.springs.rest[s] *= 0.97;
    }
    let mut prestressed_fine = bar(0.125);
    for s in (0..prestressed_fine.springs.len()).step_by(7) {
        prestressed_fine.springs.rest[s] *= 0.97;
    }
    // (network, clamp depth, more than a quarter of the nodes four at a
    // time): the fine bar's interior nodes share their patterns; every
    // seventh spring pre-stressed, few neighbours do
    for (net, depth, four) in [
        (bar(0.125), 0.3, true),
        (prestressed_fine, 0.6, false),
        (bar(0.25), 0.3, false),
        (odd, 0.35, false),
        (prestressed, 0.6, false),
        (random_block(), 0.3, false),
        (sheet([12.0, 6.0], 0.0), 1.1, false),
    ] {
        let bc = cantilever(&net, depth);
        let dofs = super::assemble::DofMap::new(&bc);
        let op = SpringOperator::new(&net, &dofs).unwrap();
        let exact = ExactSprings::new(&net, &op);
        if four && crate::solve::matrix_free::lanes_available() {
            let lanes = exact.nodes_in_lanes(&op);
            assert!(4 * lanes > net.nodes(), "{lanes} of {}", net.nodes());
        }
        // about a tenth of the spacing: the springs turn by several degrees
        let u: Vec<f64> = (0..dofs.len())
            .map(|i| 0.02 * (((i * 37) % 11) as f64 - 5.0))
            .collect();
        let full = dofs.full(&u, &vec![0.0; net.dim * net.nodes()]);
        let mut grad = vec![0.0; full.len()];
        let e0 = energy_and_gradient(&net, &full, &mut grad, None);
        let want: Vec<f64> = dofs.dof.iter().map(|&d| grad[d as usize]).collect();
        let at = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut f = vec![0.0; dofs.len()];
                let e = exact.force(&op, &u, &mut f);
                (f, e)
            })
        };
        let (f, e1) = at(1);
        let scale = want.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(scale > 0.0);
        for (i, (a, b)) in want.iter().zip(&f).enumerate() {
            assert!((a - b).abs() <= 1e-12 * scale, "dof {i}: {a} vs {b}");
        }
        assert!((e0 - e1).abs() <= 1e-12 * e0, "energy {e0} vs {e1}");
        let (f3, e3) = at(3);
        assert_eq!(f3, f);
        assert_eq!(e3.to_bits(), e1.to_bits());
        // the lists of a listed operator: the same bits
        let listed = SpringOperator::listed(&net, &dofs).unwrap();
        let mut g = vec![0.0; dofs.len()];
        let e2 = ExactSprings::new(&net, &listed).force(&listed, &u, &mut g);
        assert!(g.iter().zip(&f).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(e2.to_bits(), e1.to_bits());
    }
}
