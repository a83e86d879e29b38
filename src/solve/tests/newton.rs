//! The nonlinear (Newton) solver against the linear one and under a large load.

use super::*;

fn tip_deflection(net: &Network, u: &[f64]) -> f64 {
    let xmax = net.pos.iter().map(|p| p[0]).fold(f64::MIN, f64::max);
    let end: Vec<usize> = (0..net.nodes())
        .filter(|&v| net.pos[v][0] > xmax - 1e-9)
        .collect();
    end.iter().map(|&v| u[3 * v + 1]).sum::<f64>() / end.len() as f64
}

fn calibrated_bar(a: f64) -> Network {
    let mut net = bar(a);
    crate::theory::target::set_constants(
        &mut net,
        &crate::theory::target::Target {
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

/// The linear and the nonlinear displacements under `bc`, on one system.
fn linear_and_nonlinear(
    net: &Network,
    bc: &BoundaryConditions,
    opts: &SolverOptions,
) -> (Vec<f64>, Vec<f64>, nonlinear::NonlinearReport) {
    let sys = LinearSystem::new(net, bc, opts, &Control::silent()).unwrap();
    let (ul, _) = sys.solve(net, bc, &Control::silent()).unwrap();
    let (un, rep) =
        nonlinear::solve(net, bc, &sys, opts, &Default::default(), &Control::silent()).unwrap();
    (ul, un, rep)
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
        let (ul, un, rep) = linear_and_nonlinear(&net, &bc, &opts);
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
    let (ul, un, rep) = linear_and_nonlinear(&net, &bc, &SolverOptions::default());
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
