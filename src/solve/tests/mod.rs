//! Solver tests and their shared fixtures: the methods agree, analytic cases,
//! refusals and cancellation (`agreement.rs`), the nonlinear solver
//! (`nonlinear.rs`), the condition estimate (`condition.rs`), angular springs
//! (`angular.rs`), the matrix-free operator and multigrid on it
//! (`matrix_free.rs`).

use std::sync::atomic::{AtomicBool, Ordering};

use super::amg::row_groups::RowGroups;
use super::bc::{BoundaryConditions, Region};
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
    random_box([16.0, 6.0, 6.0])
}

/// Set A statistics (seed 3) in a box.
fn random_box(size: [f64; 3]) -> Network {
    random::build(
        &Shape::Box { size },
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
mod agreement;
mod angular;
mod condition;
mod matrix_free;
mod newton;
