//! The error estimate of a `load` result (physics.md 4.6), since no closed
//! form exists for an arbitrary object: the same case solved again on a
//! coarser network of the same kind.
//!
//! - Lattices: a network of twice the spacing gives Richardson's estimate
//!   (Q_fine - Q_coarse) / (2^p - 1) with the assumed order p = 1
//!   ([`ASSUMED_ORDER`]): the whole coarse-fine difference. The corrected
//!   node-centred lattice converges in second order in smooth fields
//!   (physics.md 3.6), but a load case's clamped edges and re-entrant corners
//!   are singular, and the finite-element check (`cargo bench --bench fem`:
//!   an L bracket and a holed plate) measured orders from 0.6 to 1 there;
//!   assuming 2 would promise a third of the error. `"three"` adds a network
//!   of four times the spacing, and the order each quantity shows,
//!   log2(|Q_4 - Q_2| / |Q_2 - Q_1|), replaces the assumed one where the two
//!   differences point the same way and it is between 0.5 and 4 (else the
//!   network is not yet in the asymptotic range, and the assumed order
//!   stays).
//! - Random networks: the coarse network has an eighth of the nodes and twice
//!   the distances; their convergence has no fixed order, so the estimate is
//!   the whole coarse-fine difference. An ensemble (`network.seeds`) adds the
//!   spread over the seeds: its summary reports every quantity's standard
//!   deviation beside it.
//!
//! Each quantity is a vector (a probe's displacement, a support's reaction)
//! or a number (the strain energy, the largest displacement), and its
//! relative error is the estimate's norm over the value's norm.

use serde::{Deserialize, Serialize};

use crate::network::{Lattice, Network};

/// Which estimate a scene asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimate {
    Off,
    /// One coarser network.
    Two,
    /// Two coarser networks: the order measured.
    Three,
}

/// The order a lattice's estimate assumes (module docs): the first order of
/// the singular edges and corners every clamped object has.
pub const ASSUMED_ORDER: f64 = 1.0;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Estimated {
    /// `strain_energy`, `max_displacement`, `probes[k]`, `supports[k].reaction`.
    pub name: String,
    /// The value on the job's network.
    pub value: Vec<f64>,
    /// On the coarser networks (twice, then four times the spacing).
    pub coarse: Vec<Vec<f64>>,
    /// The order used: the assumed one (1), the measured one (`three`), or
    /// None for the coarse-fine difference of
    /// random networks.
    pub order: Option<f64>,
    /// The value extrapolated to an infinitely fine lattice (lattices only).
    pub extrapolated: Option<Vec<f64>>,
    /// Estimated error of `value`, per component.
    pub error: Vec<f64>,
    /// |error| / |value| (0 when both are 0).
    pub relative_error: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ErrorEstimate {
    /// `richardson` (lattices), `richardson_measured_order`
    /// (`three`) or `coarse_fine_difference` (random networks).
    pub method: String,
    /// Node spacing of each network, fine to coarse (lattices: the spacing;
    /// random: (volume / nodes)^(1/dim)).
    pub spacings: Vec<f64>,
    pub nodes: Vec<usize>,
    pub quantities: Vec<Estimated>,
    /// The largest relative error over the quantities, and which it is.
    pub relative_error: f64,
    pub worst: String,
}

/// A network's node spacing, as the estimate reports it.
pub fn spacing(net: &Network) -> f64 {
    match net.lattice {
        Lattice::Cubic { a, .. } | Lattice::Triangular { a } => a,
        Lattice::Random { .. } => {
            (net.volume / net.nodes().max(1) as f64).powf(1.0 / net.dim as f64)
        }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// The estimate from the quantities on the fine network and on each coarser
/// one (same names, same order); `order` the lattice's assumed order, None
/// for random networks.
pub fn combine(
    fine: &[(String, Vec<f64>)],
    coarse: &[Vec<(String, Vec<f64>)>],
    order: Option<f64>,
    spacings: Vec<f64>,
    nodes: Vec<usize>,
) -> ErrorEstimate {
    let mut quantities = Vec::with_capacity(fine.len());
    for (k, (name, value)) in fine.iter().enumerate() {
        let c: Vec<Vec<f64>> = coarse.iter().map(|q| q[k].1.clone()).collect();
        let d1 = diff(value, &c[0]);
        let (order, error, extrapolated) = if let Some(assumed) = order {
            // the order shows only where the differences keep their sign
            // (the asymptotic range)
            let measured = c.get(1).and_then(|c2| {
                let d2 = diff(&c[0], c2);
                let same_sign = d1.iter().zip(&d2).map(|(a, b)| a * b).sum::<f64>() > 0.0;
                let p = (norm(&d2) / norm(&d1)).log2();
                (same_sign && p.is_finite() && (0.5..=4.0).contains(&p)).then_some(p)
            });
            let p = measured.unwrap_or(assumed);
            let f = 1.0 / (2f64.powf(p) - 1.0);
            // error of the fine value: Q_exact - Q_fine = (Q_fine - Q_coarse) / (2^p - 1)
            let error: Vec<f64> = d1.iter().map(|x| x * f).collect();
            let extrapolated = value.iter().zip(&error).map(|(v, e)| v + e).collect();
            (Some(p), error, Some(extrapolated))
        } else {
            (None, d1, None)
        };
        let (e, v) = (norm(&error), norm(value));
        quantities.push(Estimated {
            name: name.clone(),
            value: value.clone(),
            coarse: c,
            order,
            extrapolated,
            relative_error: if e == 0.0 {
                0.0
            } else if v > 0.0 {
                e / v
            } else {
                1.0
            },
            error,
        });
    }
    let (worst, relative_error) = quantities
        .iter()
        .map(|q| (q.name.clone(), q.relative_error))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or_default();
    ErrorEstimate {
        method: match (order.is_some(), coarse.len()) {
            (false, _) => "coarse_fine_difference",
            (true, 1) => "richardson",
            (true, _) => "richardson_measured_order",
        }
        .into(),
        spacings,
        nodes,
        quantities,
        relative_error,
        worst,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(v: f64) -> Vec<(String, Vec<f64>)> {
        vec![("x".to_string(), vec![v])]
    }

    #[test]
    fn richardson_recovers_a_second_order_limit() {
        // Q(h) = 1 + h^2: fine h = 1, coarse 2, coarsest 4
        let e = combine(&q(2.0), &[q(5.0)], Some(2.0), vec![1.0, 2.0], vec![8, 1]);
        let x = &e.quantities[0];
        assert!((x.extrapolated.as_ref().unwrap()[0] - 1.0).abs() < 1e-12);
        assert!((x.error[0] + 1.0).abs() < 1e-12);
        assert!((e.relative_error - 0.5).abs() < 1e-12);
        assert_eq!(e.method, "richardson");
    }

    #[test]
    fn three_networks_measure_the_order() {
        // Q(h) = 1 + h^1.5
        let f = |h: f64| 1.0 + h.powf(1.5);
        let e = combine(
            &q(f(1.0)),
            &[q(f(2.0)), q(f(4.0))],
            Some(1.0),
            vec![],
            vec![],
        );
        let x = &e.quantities[0];
        assert!((x.order.unwrap() - 1.5).abs() < 1e-12);
        assert!((x.extrapolated.as_ref().unwrap()[0] - 1.0).abs() < 1e-12);
        assert_eq!(e.method, "richardson_measured_order");
    }

    #[test]
    fn random_networks_take_the_whole_difference() {
        let e = combine(&q(2.0), &[q(2.5)], None, vec![], vec![]);
        assert_eq!(e.quantities[0].error, vec![-0.5]);
        assert!(e.quantities[0].extrapolated.is_none());
        assert_eq!(e.method, "coarse_fine_difference");
    }
}
