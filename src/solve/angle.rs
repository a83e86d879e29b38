//! The geometry of one angular spring (2D Kirkwood model, physics.md 3.5): the
//! angle theta at node `center` turning counter-clockwise from its bond to `a`
//! to its bond to `b`, its gradient and its Hessian with respect to the three
//! nodes' positions.
//!
//! With r_a = x_a - x_c, r_b = x_b - x_c and phi(r) = atan2(r_y, r_x),
//! theta = phi(r_b) - phi(r_a); grad phi = (-r_y, r_x) / |r|^2 and
//! Hess phi = [[2 x y, y^2 - x^2], [y^2 - x^2, -2 x y]] / |r|^4. The node
//! derivatives follow from r_a and r_b being differences of positions.

use crate::network::Network;

/// The order of an angle's nodes in `AngleState`: center, a, b.
pub const ANGLE_NODES: [usize; 3] = [0, 1, 2];

/// An angle at displacement u (or at rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleState {
    /// theta - rest, in (-pi, pi].
    pub excess: f64,
    /// d theta / d(x_c, y_c, x_a, y_a, x_b, y_b).
    pub grad: [f64; 6],
    /// The Hessian of theta in the same order.
    pub hess: [[f64; 6]; 6],
}

fn phi_derivatives(r: [f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
    let (x, y) = (r[0], r[1]);
    let q = x * x + y * y;
    let g = [-y / q, x / q];
    let q2 = q * q;
    let h = [
        [2.0 * x * y / q2, (y * y - x * x) / q2],
        [(y * y - x * x) / q2, -2.0 * x * y / q2],
    ];
    (g, h)
}

/// Angle t of `net` at displacement `u` (full 2D dof vector), or at rest.
pub fn angle_state(net: &Network, t: usize, u: Option<&[f64]>) -> AngleState {
    let x = angle_nodes(net, t).map(|v| {
        let p = net.pos[v];
        match u {
            Some(u) => [p[0] + u[2 * v], p[1] + u[2 * v + 1]],
            None => [p[0], p[1]],
        }
    });
    let ra = [x[1][0] - x[0][0], x[1][1] - x[0][1]];
    let rb = [x[2][0] - x[0][0], x[2][1] - x[0][1]];
    let theta = (ra[0] * rb[1] - ra[1] * rb[0]).atan2(ra[0] * rb[0] + ra[1] * rb[1]);
    let pi = std::f64::consts::PI;
    let mut excess = theta - net.angles.rest[t];
    if excess <= -pi {
        excess += 2.0 * pi;
    } else if excess > pi {
        excess -= 2.0 * pi;
    }
    let (ga, ha) = phi_derivatives(ra);
    let (gb, hb) = phi_derivatives(rb);
    let mut grad = [0.0; 6];
    let mut hess = [[0.0; 6]; 6];
    // theta = phi(r_b) - phi(r_a); r_a = x_a - x_c (node 1), r_b = x_b - x_c (node 2)
    for (end, sign, g, h) in [(1usize, -1.0, ga, ha), (2usize, 1.0, gb, hb)] {
        for c in 0..2 {
            grad[2 * end + c] += sign * g[c];
            grad[c] -= sign * g[c];
        }
        // sign * (e_end - e_c) (e_end - e_c)^T (x) H
        for (p, sp) in [(0usize, -1.0), (end, 1.0)] {
            for (q, sq) in [(0usize, -1.0), (end, 1.0)] {
                for a in 0..2 {
                    for c in 0..2 {
                        hess[2 * p + a][2 * q + c] += sign * sp * sq * h[a][c];
                    }
                }
            }
        }
    }
    AngleState { excess, grad, hess }
}

/// Angle t's nodes: center, a, b.
pub fn angle_nodes(net: &Network, t: usize) -> [usize; 3] {
    [
        net.angles.center[t] as usize,
        net.angles.a[t] as usize,
        net.angles.b[t] as usize,
    ]
}

/// The linearised change of angle t under the displacement u (full 2D dof
/// vector), g . u, with the angle's state at rest (for its gradient).
pub fn linear_change(net: &Network, t: usize, u: &[f64]) -> (f64, AngleState) {
    let st = angle_state(net, t, None);
    let change = angle_nodes(net, t)
        .iter()
        .enumerate()
        .map(|(p, &v)| st.grad[2 * p] * u[2 * v] + st.grad[2 * p + 1] * u[2 * v + 1])
        .sum();
    (change, st)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{Angles, Lattice, Springs};

    fn three(points: [[f64; 2]; 3], rest: f64) -> Network {
        Network {
            dim: 2,
            pos: points.iter().map(|p| [p[0], p[1], 0.0]).collect(),
            mass: vec![1.0; 3],
            surface: vec![false; 3],
            springs: Springs::default(),
            angles: Angles {
                center: vec![0],
                a: vec![1],
                b: vec![2],
                beta: vec![1.0],
                rest: vec![rest],
            },
            volume: 1.0,
            spring_constant: 1.0,
            angular_constant: 1.0,
            lattice: Lattice::Triangular { a: 1.0 },
        }
    }

    #[test]
    fn gradient_and_hessian_are_the_finite_differences() {
        let net = three([[0.1, -0.2], [1.3, 0.1], [0.4, 0.9]], 1.0);
        let u0 = [0.01, 0.02, -0.03, 0.05, 0.02, -0.01];
        let s0 = angle_state(&net, 0, Some(&u0));
        let h = 1e-6;
        for k in 0..6 {
            let mut up = u0;
            let mut um = u0;
            up[k] += h;
            um[k] -= h;
            let (sp, sm) = (
                angle_state(&net, 0, Some(&up)),
                angle_state(&net, 0, Some(&um)),
            );
            let fd = (sp.excess - sm.excess) / (2.0 * h);
            assert!(
                (fd - s0.grad[k]).abs() < 1e-8,
                "grad {k}: {fd} vs {}",
                s0.grad[k]
            );
            for m in 0..6 {
                let fd = (sp.grad[m] - sm.grad[m]) / (2.0 * h);
                assert!((fd - s0.hess[k][m]).abs() < 1e-6, "hess {k}{m}");
            }
        }
        // a rigid rotation and translations change no angle
        let rot: Vec<f64> = net.pos.iter().flat_map(|p| [-p[1], p[0]]).collect();
        let along = |m: &[f64]| (0..6).map(|k| s0.grad[k] * m[k]).sum::<f64>();
        let s_rest = angle_state(&net, 0, None);
        let along_rest = |m: &[f64]| (0..6).map(|k| s_rest.grad[k] * m[k]).sum::<f64>();
        assert!(along_rest(&rot).abs() < 1e-14);
        assert!(along_rest(&[1.0, 0.0, 1.0, 0.0, 1.0, 0.0]).abs() < 1e-14);
        assert!(along(&[0.0, 1.0, 0.0, 1.0, 0.0, 1.0]).abs() < 1e-14);
    }

    #[test]
    fn the_angle_is_measured_counter_clockwise_from_a_to_b() {
        let net = three([[0.0, 0.0], [1.0, 0.0], [0.5, 0.75f64.sqrt()]], 0.0);
        let s = angle_state(&net, 0, None);
        assert!((s.excess - std::f64::consts::PI / 3.0).abs() < 1e-14);
    }
}
