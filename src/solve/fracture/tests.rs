use super::*;
use crate::geometry::Shape;
use crate::network::cubic::{self, CubicParams};
use crate::network::{Angles, Lattice, Springs};

/// Nodes along x at 0, 1, 2 joined by springs 0 (0-1) and 1 (1-2).
fn chain() -> Network {
    let mut springs = Springs::default();
    springs.push(0, 1, 1.0, 1.0);
    springs.push(1, 2, 1.0, 1.0);
    Network {
        dim: 3,
        pos: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        mass: vec![1.0; 3],
        surface: vec![true; 3],
        springs,
        angles: Angles::default(),
        volume: 1.0,
        spring_constant: 1.0,
        angular_constant: 0.0,
        lattice: Lattice::Cubic {
            a: 1.0,
            s14: false,
            corner: false,
        },
    }
}

fn fracture<'a>(net: &'a Network, bc: &BoundaryConditions, thresholds: Vec<f64>) -> Fracture<'a> {
    let options = FractureOptions {
        batch: 1,
        max_breaks: 1000,
        rebuild_always: false,
        steps: 1,
        fast: false,
    };
    Fracture::new(
        net,
        bc,
        thresholds,
        &SolverOptions::default(),
        options,
        &Control::silent(),
    )
    .unwrap()
}

#[test]
fn a_spring_breaks_at_exactly_its_threshold() {
    let net = chain();
    let mut bc = BoundaryConditions::new(&net);
    bc.fix(0);
    // node 1 moves along x only; node 2 is pulled along x
    bc.prescribe(1, 1, 0.0);
    bc.prescribe(1, 2, 0.0);
    bc.fix(2);
    let ctl = Control::silent();
    let thresholds = vec![0.01, 0.02];
    let mut f = fracture(&net, &bc, thresholds);
    let mut inc = Load::zero(&net);
    inc.value[6] = 0.1; // node 2, x: both springs reach strain 0.05 at the end
    let r = f.step(1, &inc, &ctl).unwrap();
    assert_eq!(r.broken, 1);
    let b = &f.breaks[0];
    assert_eq!(b.spring, 0);
    assert!(!b.avalanche);
    // strain lambda * 0.05 = 0.01 at lambda = 0.2, exactly
    assert!((b.strain - 0.01).abs() < 1e-12, "{}", b.strain);
    assert!((b.load - 0.2).abs() < 1e-12, "{}", b.load);
    // node 1 then follows node 2 and spring 1 is unstressed
    let e = f.strains();
    assert!(e[0].is_nan());
    assert!(e[1].abs() < 1e-9, "{}", e[1]);
    assert!(f.intact[1]);
    // just below its threshold a spring holds
    let net = chain();
    let mut f = fracture(&net, &bc, vec![0.05 * (1.0 + 1e-9), 0.06]);
    assert_eq!(f.step(1, &inc, &ctl).unwrap().broken, 0);
}

/// Pull a bar along x by its end layers (`grip` deep) until it carries no
/// load: the linear quasi-static breaking does not need small steps, so one
/// step pulls by the bar's length; returns the fracture state and the grips.
fn pull_apart(net: &Network, grip: f64) -> (Fracture<'_>, Vec<u32>, Vec<u32>, usize) {
    let ctl = Control::silent();
    let d = net.dim;
    let (lo, hi) = crate::scenes::common::extent(net, 0);
    let mut bc = BoundaryConditions::new(net);
    let mut inc = Load::zero(net);
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for v in 0..net.nodes() {
        let x = net.pos[v][0];
        if x < lo + grip {
            bc.fix(v as u32);
            left.push(v as u32);
        } else if x > hi - grip {
            bc.fix(v as u32);
            inc.value[d * v] = hi - lo;
            right.push(v as u32);
        }
    }
    let thresholds = thresholds(net.springs.len(), 0.01, 0.2, 7);
    let mut f = fracture(net, &bc, thresholds);
    let step = 1;
    f.step(step, &inc, &ctl).unwrap();
    let force = f.spring_force_on(&right)[0];
    assert!(force.abs() < 1e-9, "the bar still carries {force}");
    // one more step breaks nothing: the pieces move apart freely
    let broken = f.breaks.len();
    f.step(step + 1, &inc, &ctl).unwrap();
    assert_eq!(f.breaks.len(), broken);
    assert!(f.report.max_relative_residual <= 1e-9);
    // quasi-static: no spring broke above its threshold at a load event
    for b in f.breaks.iter().filter(|b| !b.avalanche) {
        assert!((b.strain - b.threshold).abs() < 1e-9 * b.threshold);
    }
    (f, left, right, step)
}

#[test]
fn a_pulled_bar_splits_in_two_and_the_solver_survives() {
    let ctl = Control::silent();
    // a random network: the crack must cut every spring across it. (Seeds 3, 4,
    // 5 and 7 leave a path that carries 1e-5 to 3e-4 of the load after the
    // pull, with this RSA and the one before it: only stretched springs break,
    // and a path through compressed or nearly floppy springs holds. Seed 6
    // splits cleanly.)
    let net = crate::network::random::build(
        &Shape::Box {
            size: [10.0, 3.0, 3.0],
        },
        &crate::network::random::RandomParams {
            min_distance: 0.8,
            max_distance: 1.6,
            count: crate::network::random::Count::Density(1.29),
            seed: 6,
            mass_density: 1.0,
        },
        &ctl,
    )
    .unwrap();
    let (f, left, right, _) = pull_apart(&net, 0.9);
    let pieces: Vec<_> = pieces_of(&net, &|s| f.intact[s])
        .into_iter()
        .filter(|p| p.len() > 1)
        .collect();
    assert_eq!(pieces.len(), 2, "the bar is in two pieces");
    for p in &pieces {
        let l = p.iter().any(|v| left.contains(v));
        let r = p.iter().any(|v| right.contains(v));
        assert!(l != r, "each piece holds one grip");
    }
    // both pieces move rigidly: every intact spring is unstressed
    let max = f
        .strains()
        .iter()
        .filter(|e| !e.is_nan())
        .fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(max < 1e-8, "residual strain {max}");

    // a cubic bar: in the linear theory a crack plane left with one family of
    // diagonals is a sliding mechanism, so the bar loses all its strength with
    // those springs intact; it still carries no load and nothing else breaks
    let net = cubic::build(
        &Shape::Box {
            size: [8.0, 2.0, 2.0],
        },
        &CubicParams {
            spacing: 1.0,
            s14: false,
            corner: true,
            density: 1.0,
        },
        &ctl,
    )
    .unwrap();
    let (f, _, right, _) = pull_apart(&net, 0.5);
    assert!(f.spring_force_on(&right)[0].abs() < 1e-9);
}
