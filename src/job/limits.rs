//! Size limits of a job and the estimates checked against them before any work,
//! so a job too big is refused up front with the figure that made it too big.

use crate::error::{Error, Result};
use crate::job::run::{cubic_params, random_params, shape_of};
use crate::job::spec::{Job, NetworkSpec, TriangularSpec};
use crate::network::{cubic, triangular};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most nodes a job may build.
    pub max_nodes: u64,
    /// Most central springs a job may build.
    pub max_springs: u64,
    /// Most memory a job's estimate may reach (bytes).
    pub max_memory_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_nodes: 4_000_000,
            max_springs: 40_000_000,
            max_memory_bytes: 8 << 30,
        }
    }
}

/// Estimated size of a job.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub nodes: f64,
    pub springs: f64,
    pub memory_bytes: f64,
}

pub fn estimate(job: &Job) -> Estimate {
    let shape = shape_of(&job.shape);
    let (nodes, springs, extra) = match &job.network {
        NetworkSpec::Cubic(c) => {
            let (n, s) = cubic::estimate(&shape, &cubic_params(c, 1.0));
            // the site grid (u32 per site)
            (n, s, 8.0 * n)
        }
        NetworkSpec::Random(r) => {
            let p = random_params(r, 1.0);
            let (n, s) = p.estimate(&shape);
            // RSA grid: occupant and candidate u32 per cell of side minL/sqrt3, over
            // the object grown by 2 minL, plus the placed points of the margin
            let (lo, hi) = shape.bounds();
            let m = 4.0 * r.min_distance;
            let vol: f64 = (0..3).map(|d| hi[d] - lo[d] + m).product();
            let cells = vol / (r.min_distance / 3f64.sqrt()).powi(3);
            (n, s, 8.0 * cells + 24.0 * n)
        }
        NetworkSpec::Triangular(TriangularSpec { spacing, .. }) => {
            let (n, s) = triangular::estimate(
                &shape,
                &triangular::TriangularParams {
                    spacing: *spacing,
                    angular: 0.0,
                    density: 1.0,
                },
            );
            // angular springs: 2 per spring
            (n, s, 2.0 * s * 28.0)
        }
    };
    // network arrays (33 B/node, 24 B/spring), the pair list and adjacency built
    // while generating and measuring (8 + 16 B/spring), per-node scratch (64 B)
    let mut memory = nodes * (33.0 + 64.0) + springs * (24.0 + 24.0) + extra;
    if job.scenes.iter().any(|s| s.solves()) {
        // stiffness of 3 dofs per node: 9 (N + 2 springs) entries of 12 bytes; the
        // whole solve (matrix, multigrid hierarchy or Cholesky fill below the
        // direct limit, vectors) peaked at 3.9 times that for 10^5 and 10^6
        // nodes (docs/benchmarks.md)
        memory += 9.0 * (nodes + 2.0 * springs) * 12.0 * 4.0;
    }
    Estimate {
        nodes,
        springs,
        memory_bytes: memory,
    }
}

impl Limits {
    pub fn check(&self, job: &Job) -> Result<Estimate> {
        let e = estimate(job);
        let too_big = |field: &str, what: &str, est: f64, limit: f64| {
            Error::TooBig {
            field: field.into(),
            message: format!(
                "the job would build about {est:.3e} {what}, over the limit of {limit:.3e}; use a coarser network or a smaller object"
            ),
            estimate: est,
            limit,
        }
        };
        if e.nodes > self.max_nodes as f64 {
            return Err(too_big("network", "nodes", e.nodes, self.max_nodes as f64));
        }
        if e.springs > self.max_springs as f64 {
            return Err(too_big(
                "network",
                "springs",
                e.springs,
                self.max_springs as f64,
            ));
        }
        if e.memory_bytes > self.max_memory_bytes as f64 {
            return Err(too_big(
                "network",
                "bytes of memory",
                e.memory_bytes,
                self.max_memory_bytes as f64,
            ));
        }
        Ok(e)
    }
}
