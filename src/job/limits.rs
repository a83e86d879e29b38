//! Limits of a job, checked at admission: the work it asks for (scenes, steps,
//! samples, cells, iterations) and the size its estimate reaches (nodes,
//! springs, memory, artifact bytes), so a job too big is refused up front with
//! the figure that made it too big. `api/job-format.md` lists them.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::job::estimate::Estimate;
use crate::job::spec::{Job, SceneSpec};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
    /// Most triangles of a mesh shape (`--max-triangles`).
    #[serde(default = "default_max_triangles")]
    pub max_triangles: u64,
    /// Most bytes of `frame` events one event stream may carry (a `dynamic`
    /// scene's `frame_every`, `--max-frame-mib`).
    #[serde(default = "default_max_frame_bytes")]
    pub max_frame_bytes: u64,
}

fn default_max_frame_bytes() -> u64 {
    crate::scenes::dynamic::frames::DEFAULT_MAX_FRAME_BYTES
}

fn default_max_triangles() -> u64 {
    crate::geometry::mesh::DEFAULT_MAX_TRIANGLES as u64
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_nodes: 4_000_000,
            max_springs: 40_000_000,
            max_memory_bytes: 8 << 30,
            max_artifact_bytes: 16 << 30,
            max_scenes: 16,
            max_steps: 1_000_000,
            max_breaks: 1_000_000,
            max_samples: 10_000,
            max_cells: 60,
            max_iterations: 1_000_000,
            max_seeds: 32,
            max_triangles: default_max_triangles(),
            max_frame_bytes: default_max_frame_bytes(),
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

/// The smallest limits an admitted job needs: each figure admission checked,
/// named after the limit it is compared with. Stored with the job, so that an
/// instance claims only the jobs that fit its own limits ([`Limits::fits`])
/// and never fails an admitted job for a limit; a job that no instance can
/// take reports these.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Needs {
    pub max_nodes: f64,
    pub max_springs: f64,
    pub max_memory_bytes: f64,
    pub max_artifact_bytes: f64,
    pub max_scenes: u64,
    pub max_steps: u64,
    pub max_breaks: u64,
    pub max_samples: u64,
    pub max_cells: u64,
    pub max_iterations: u64,
    pub max_seeds: u64,
}

impl Needs {
    /// The needs of a job's work (its counts, before any estimate) and of its
    /// estimate.
    pub fn of(job: &Job, e: &Estimate) -> Needs {
        let mut n = Needs {
            max_nodes: e.nodes,
            max_springs: e.springs,
            max_memory_bytes: e.memory_bytes,
            max_artifact_bytes: e.artifact_bytes,
            ..Needs::default()
        };
        for w in work(job) {
            let slot = match w.limit {
                Work::Scenes => &mut n.max_scenes,
                Work::Steps => &mut n.max_steps,
                Work::Breaks => &mut n.max_breaks,
                Work::Samples => &mut n.max_samples,
                Work::Cells => &mut n.max_cells,
                Work::Iterations => &mut n.max_iterations,
                Work::Seeds => &mut n.max_seeds,
            };
            *slot = (*slot).max(w.value as u64);
        }
        n
    }
}

/// Which work limit a count is charged to.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Work {
    Scenes,
    Steps,
    Breaks,
    Samples,
    Cells,
    Iterations,
    Seeds,
}

/// One count of the work a job asks for, with its field.
struct Count {
    field: String,
    value: usize,
    limit: Work,
    what: &'static str,
}

/// Every count of the work a job asks for, field by field.
fn work(job: &Job) -> Vec<Count> {
    let c = |field: String, value: usize, limit: Work, what: &'static str| Count {
        field,
        value,
        limit,
        what,
    };
    let mut out = vec![
        c(
            "scenes".into(),
            job.scenes.len(),
            Work::Scenes,
            "the job has scenes:",
        ),
        c(
            "solver.max_iterations".into(),
            job.solver.max_iterations,
            Work::Iterations,
            "iteration cap",
        ),
    ];
    if let crate::job::spec::NetworkSpec::Random(r) = &job.network {
        if let Some(seeds) = &r.seeds {
            out.push(c(
                "network.seeds".into(),
                seeds.len(),
                Work::Seeds,
                "the ensemble has seeds:",
            ));
        }
    }
    for (i, s) in job.scenes.iter().enumerate() {
        let at = |f: &str| format!("scenes[{i}].{f}");
        match s {
            SceneSpec::Drying(d) => {
                out.push(c(at("steps"), d.steps, Work::Steps, "drying steps"));
                out.push(c(at("max_breaks"), d.max_breaks, Work::Breaks, "breaks"));
            }
            SceneSpec::Cantilever(cs) => {
                if let Some(n) = cs.samples {
                    out.push(c(at("samples"), n, Work::Samples, "profile points"));
                }
            }
            SceneSpec::PointForce(p) => {
                out.push(c(at("samples"), p.samples, Work::Samples, "sample points"));
            }
            SceneSpec::Homogenize(h) => {
                if let Some(n) = h.cells {
                    out.push(c(at("cells"), n, Work::Cells, "cells per side"));
                }
            }
            SceneSpec::Load(l) => {
                out.push(c(at("probes"), l.probes.len(), Work::Samples, "probes"));
            }
            SceneSpec::Dynamic(dy) => {
                if let Some(n) = dy.steps {
                    out.push(c(at("steps"), n, Work::Steps, "time steps"));
                }
                out.push(c(at("probes"), dy.probes.len(), Work::Samples, "probes"));
            }
            SceneSpec::Moduli(_) | SceneSpec::Uniaxial(_) | SceneSpec::Modes(_) => {}
        }
    }
    out
}

impl Limits {
    fn work_limit(&self, w: Work) -> u64 {
        match w {
            Work::Scenes => self.max_scenes,
            Work::Steps => self.max_steps,
            Work::Breaks => self.max_breaks,
            Work::Samples => self.max_samples,
            Work::Cells => self.max_cells,
            Work::Iterations => self.max_iterations,
            Work::Seeds => self.max_seeds,
        }
    }

    /// Does an admitted job fit these limits? The first limit it needs more
    /// of, as the 422 `job_too_big` admission would give (its field the
    /// limit's name).
    pub fn fits(&self, n: &Needs) -> Result<()> {
        let sizes = [
            ("max_nodes", n.max_nodes, self.max_nodes),
            ("max_springs", n.max_springs, self.max_springs),
            (
                "max_memory_bytes",
                n.max_memory_bytes,
                self.max_memory_bytes,
            ),
            (
                "max_artifact_bytes",
                n.max_artifact_bytes,
                self.max_artifact_bytes,
            ),
            ("max_scenes", n.max_scenes as f64, self.max_scenes),
            ("max_steps", n.max_steps as f64, self.max_steps),
            ("max_breaks", n.max_breaks as f64, self.max_breaks),
            ("max_samples", n.max_samples as f64, self.max_samples),
            ("max_cells", n.max_cells as f64, self.max_cells),
            (
                "max_iterations",
                n.max_iterations as f64,
                self.max_iterations,
            ),
            ("max_seeds", n.max_seeds as f64, self.max_seeds),
        ];
        for (name, need, limit) in sizes {
            if !(need.is_finite() && need <= limit as f64) {
                return Err(too_big(
                    name,
                    need,
                    limit,
                    "the job needs",
                    "run it on an instance with a higher limit",
                ));
            }
        }
        Ok(())
    }

    /// The work a job asks for, field by field (before any estimate).
    pub fn check_work(&self, job: &Job) -> Result<()> {
        for w in work(job) {
            let limit = self.work_limit(w.limit);
            if w.value as u64 > limit {
                return Err(too_big(
                    &w.field,
                    w.value as f64,
                    limit,
                    w.what,
                    "ask for less",
                ));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_admitted_plan_fits_the_limits_that_admitted_it_and_names_the_first_it_exceeds() {
        let text = r#"{"network": {"kind": "cubic", "spacing": 0.5},
            "shape": {"kind": "box", "size": [4, 2, 2]},
            "material": {"youngs_modulus": 1},
            "scenes": [{"kind": "moduli"}, {"kind": "cantilever", "force": 0.1, "samples": 40}]}"#;
        let limits = Limits::default();
        let plan = crate::job::admit(text, &limits).unwrap();
        let n = &plan.needs;
        assert_eq!(n.max_nodes, plan.estimate.nodes);
        assert_eq!((n.max_scenes, n.max_samples), (2, 40));
        limits.fits(n).unwrap();
        let small = Limits {
            max_nodes: n.max_nodes as u64 - 1,
            ..limits
        };
        let e = small.fits(n).unwrap_err();
        assert!(
            matches!(&e, Error::TooBig { field, .. } if field == "max_nodes"),
            "{e:?}"
        );
        let fewer = Limits {
            max_samples: 39,
            ..limits
        };
        assert!(
            matches!(fewer.fits(n), Err(Error::TooBig { field, .. }) if field == "max_samples")
        );
        // the same plan admitted under the smallest limits it needs
        let exact = Limits {
            max_nodes: n.max_nodes.ceil() as u64,
            max_springs: n.max_springs.ceil() as u64,
            max_memory_bytes: n.max_memory_bytes.ceil() as u64,
            max_artifact_bytes: n.max_artifact_bytes.ceil() as u64,
            max_scenes: n.max_scenes,
            max_samples: n.max_samples,
            ..limits
        };
        exact.fits(n).unwrap();
    }
}

#[cfg(test)]
mod dynamic_defaults {
    #[test]
    fn a_stored_dynamic_plan_defaults_to_the_default_limits() {
        let l = super::Limits::default();
        assert_eq!(
            l.max_steps as usize,
            crate::scenes::dynamic::DEFAULT_MAX_STEPS
        );
    }
}
