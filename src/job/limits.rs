//! Limits of a job, checked at admission: the work it asks for (scenes, steps,
//! samples, cells, iterations) and the size its estimate reaches (nodes,
//! springs, memory, artifact bytes), so a job too big is refused up front with
//! the figure that made it too big. `api/job-format.md` lists them.

use crate::error::{Error, Result};
use crate::job::estimate::Estimate;
use crate::job::spec::{Job, SceneSpec};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most nodes a job may build (its network, or a homogenize cell).
    pub max_nodes: u64,
    /// Most central springs a job may build.
    pub max_springs: u64,
    /// Most memory a job's estimate may reach (bytes).
    pub max_memory_bytes: u64,
    /// Most bytes of artifact files a job may write.
    pub max_artifact_bytes: u64,
    /// Most scenes in one job.
    pub max_scenes: u64,
    /// Most drying steps of a scene.
    pub max_steps: u64,
    /// Most breaks a drying scene may ask for (`max_breaks`).
    pub max_breaks: u64,
    /// Most sample points of a scene (`samples` of cantilever, point_force).
    pub max_samples: u64,
    /// Most cells per side of a homogenize lattice cell.
    pub max_cells: u64,
    /// Highest `solver.max_iterations`.
    pub max_iterations: u64,
    /// Most seeds of an ensemble (`network.seeds`).
    pub max_seeds: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_nodes: 4_000_000,
            max_springs: 40_000_000,
            max_memory_bytes: 8 << 30,
            max_artifact_bytes: 16 << 30,
            max_scenes: 16,
            max_steps: 10_000,
            max_breaks: 1_000_000,
            max_samples: 10_000,
            max_cells: 60,
            max_iterations: 1_000_000,
            max_seeds: 32,
        }
    }
}

fn too_big(field: &str, est: f64, limit: u64, what: &str, hint: &str) -> Error {
    Error::TooBig {
        field: field.into(),
        message: format!("{what} {est:.4e}, over the limit of {limit}; {hint}"),
        estimate: est,
        limit: limit as f64,
    }
}

impl Limits {
    /// The work a job asks for, field by field (before any estimate).
    pub fn check_work(&self, job: &Job) -> Result<()> {
        let count = |field: &str, v: usize, limit: u64, what: &str| -> Result<()> {
            if v as u64 > limit {
                Err(too_big(field, v as f64, limit, what, "ask for less"))
            } else {
                Ok(())
            }
        };
        count(
            "scenes",
            job.scenes.len(),
            self.max_scenes,
            "the job has scenes:",
        )?;
        count(
            "solver.max_iterations",
            job.solver.max_iterations,
            self.max_iterations,
            "iteration cap",
        )?;
        if let crate::job::spec::NetworkSpec::Random(r) = &job.network {
            if let Some(seeds) = &r.seeds {
                count(
                    "network.seeds",
                    seeds.len(),
                    self.max_seeds,
                    "the ensemble has seeds:",
                )?;
            }
        }
        for (i, s) in job.scenes.iter().enumerate() {
            let at = |f: &str| format!("scenes[{i}].{f}");
            match s {
                SceneSpec::Drying(d) => {
                    count(&at("steps"), d.steps, self.max_steps, "drying steps")?;
                    count(&at("max_breaks"), d.max_breaks, self.max_breaks, "breaks")?;
                }
                SceneSpec::Cantilever(c) => {
                    if let Some(n) = c.samples {
                        count(&at("samples"), n, self.max_samples, "profile points")?;
                    }
                }
                SceneSpec::PointForce(p) => {
                    count(&at("samples"), p.samples, self.max_samples, "sample points")?;
                }
                SceneSpec::Homogenize(h) => {
                    if let Some(n) = h.cells {
                        count(&at("cells"), n, self.max_cells, "cells per side")?;
                    }
                }
                SceneSpec::Moduli(_) | SceneSpec::Uniaxial(_) => {}
            }
        }
        Ok(())
    }

    /// The estimate against the size limits. A figure that is not a finite
    /// number (an overflow) is refused like one over the limit.
    pub fn check(&self, e: &Estimate) -> Result<()> {
        let hint = "use a coarser network or a smaller object";
        let files = "ask for fewer artifact formats, or compact ones (vtu, npz, lammps.gz)";
        let over = |v: f64, limit: u64| !(v.is_finite() && v <= limit as f64);
        let figures = [
            (
                &e.nodes_field,
                e.nodes,
                self.max_nodes,
                "the job would build nodes:",
            ),
            (
                &e.springs_field,
                e.springs,
                self.max_springs,
                "the job would build springs:",
            ),
            (
                &e.memory_field,
                e.memory_bytes,
                self.max_memory_bytes,
                "the job would use bytes of memory:",
            ),
            (
                &e.artifact_field,
                e.artifact_bytes,
                self.max_artifact_bytes,
                "the job's artifact files would take bytes:",
            ),
        ];
        for (k, (field, v, limit, what)) in figures.into_iter().enumerate() {
            if over(v, limit) {
                let est = if v.is_nan() { f64::INFINITY } else { v };
                let hint = if k == 3 {
                    files
                } else if field == "solver.method" {
                    "a direct factor grows as n^(4/3): use \"multigrid\" (or \"cg\"), or a coarser network"
                } else {
                    hint
                };
                return Err(too_big(field, est, limit, what, hint));
            }
        }
        Ok(())
    }
}
