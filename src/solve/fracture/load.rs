//! What loads a breaking network: a load that grows with lambda within a
//! step (or the state reached), and the seeded breaking thresholds.

use super::*;

/// A load: what grows with lambda within a step, or the state reached.
#[derive(Debug, Clone, PartialEq)]
pub struct Load {
    /// Per spring: rest-length shortening (a0), the eigenstrain times L0.
    pub shortening: Vec<f64>,
    /// Per dof: prescribed displacement (read where the dof is fixed).
    pub value: Vec<f64>,
    /// Per dof: external force.
    pub force: Vec<f64>,
}

impl Load {
    pub fn zero(net: &Network) -> Self {
        let n = net.dim * net.nodes();
        Load {
            shortening: vec![0.0; net.springs.len()],
            value: vec![0.0; n],
            force: vec![0.0; n],
        }
    }

    pub(super) fn add_scaled(&mut self, f: f64, other: &Load) {
        for (a, b) in [
            (&mut self.shortening, &other.shortening),
            (&mut self.value, &other.value),
            (&mut self.force, &other.force),
        ] {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += f * y);
        }
    }
}

/// Breaking strains: `threshold` times 1 + `spread` u with u uniform in
/// [-1, 1], one draw per spring in spring order from a ChaCha8 stream seeded
/// by `seed` (the same network and seed give the same thresholds).
pub fn thresholds(springs: usize, threshold: f64, spread: f64, seed: u64) -> Vec<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..springs)
        .map(|_| threshold * (1.0 + spread * (2.0 * rng.random::<f64>() - 1.0)))
        .collect()
}
