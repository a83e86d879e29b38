//! Time integration of M a + C v + f_int(u) = F(t) on the free dofs: `verlet`
//! (explicit velocity Verlet, symplectic, the default) and `newmark`
//! (implicit average acceleration, unconditionally stable), with Rayleigh
//! damping C = alpha M + beta K (K the unstressed network's stiffness) and
//! either linear springs (f_int = K u) or the geometrically exact ones of the
//! nonlinear solve (`assemble::energy_and_gradient`). `limit` estimates the
//! explicit stability limit from Lanczos steps on M^-1 K.
//!
//! Every step's energies are kept: kinetic T, elastic V, the dissipated D
//! and the external work W (trapezoidal in the displacement), and the
//! balance T + V + D - W - (T + V)_0. A run whose energy leaves its bound
//! (the integrator's conserved energy grown a hundredfold past every
//! energy the run took in) stops at that step with an error, so no result
//! carries a NaN from a blow-up.

pub mod limit;
pub mod newmark;
pub mod verlet;

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::error::{Error, Result};
use crate::network::Network;
use crate::solve::assemble::{energy_and_gradient, DofMap};
use crate::solve::csr::dot;
use crate::solve::matrix_free::exact::ExactSprings;
use crate::solve::matrix_free::SpringOperator;
use crate::solve::operator::Operator;

/// Which integrator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    Verlet,
    Newmark,
}

impl Integrator {
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Verlet => "verlet",
            Integrator::Newmark => "newmark",
        }
    }
}

/// Rayleigh damping C = alpha M + beta K.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Rayleigh {
    pub alpha: f64,
    pub beta: f64,
}

impl Rayleigh {
    /// The damping ratio of a mode of angular frequency omega:
    /// alpha / (2 omega) + beta omega / 2.
    pub fn ratio(&self, omega: f64) -> f64 {
        if omega > 0.0 {
            self.alpha / (2.0 * omega) + self.beta * omega / 2.0
        } else {
            0.0
        }
    }

    /// The pair whose ratio is `zeta` at `omega` and least there (alpha =
    /// zeta omega, beta = zeta / omega): the damping of the modes near omega
    /// is zeta, and it grows away from it on both sides.
    pub fn at(zeta: f64, omega: f64) -> Rayleigh {
        Rayleigh {
            alpha: zeta * omega,
            beta: zeta / omega,
        }
    }

    pub fn is_zero(&self) -> bool {
        self.alpha == 0.0 && self.beta == 0.0
    }
}

/// The time course of a load: on from t = 0 (`step`), or on for `duration`
/// and then off (`pulse`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum History {
    Step,
    Pulse { duration: f64 },
}

impl History {
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            History::Step => 1.0,
            // on for t < duration: a pulse of n dt holds for n steps' forces
            History::Pulse { duration } => {
                if t < duration * (1.0 - 1e-12) {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// The system integrated: the free dofs' stiffness, masses and loads.
pub struct System<'a> {
    pub net: &'a Network,
    pub dofs: &'a DofMap,
    /// The unstressed network's linear stiffness on the free dofs.
    pub stiffness: &'a dyn Operator,
    /// The same, assembled: newmark's effective matrix is built from it
    /// (verlet needs only the operator).
    pub matrix: Option<&'a crate::solve::csr::Csr>,
    /// Mass of each free dof.
    pub mass: Vec<f64>,
    pub damping: Rayleigh,
    /// Geometrically exact springs (else linear)...
    pub nonlinear: bool,
    /// ... through the matrix-free kernel when the network has one (else
    /// the static solver's serial `energy_and_gradient`).
    pub exact: Option<(&'a SpringOperator, &'a ExactSprings)>,
    /// The loads: free-dof force vectors and their histories.
    pub loads: Vec<(Vec<f64>, History)>,
}

impl System<'_> {
    /// F(t) on the free dofs.
    pub fn force(&self, t: f64, out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        for (f, h) in &self.loads {
            let g = h.at(t);
            if g != 0.0 {
                out.iter_mut().zip(f).for_each(|(o, x)| *o += g * x);
            }
        }
    }

    /// The internal force f_int(u) on the free dofs and the elastic energy.
    /// Linear: K u and u.K u / 2; exact: the springs' gradient and energy.
    pub fn internal(&self, u: &[f64], out: &mut [f64], full: &mut Vec<f64>) -> f64 {
        if let (true, Some((op, exact))) = (self.nonlinear, self.exact) {
            exact.force(op, u, out)
        } else if self.nonlinear {
            let zeros = vec![0.0; self.dofs.free.len()];
            *full = self.dofs.full(u, &zeros);
            let mut grad = vec![0.0; full.len()];
            let e = energy_and_gradient(self.net, full, &mut grad, None);
            for (o, &d) in out.iter_mut().zip(&self.dofs.dof) {
                *o = grad[d as usize];
            }
            e
        } else {
            self.stiffness.apply(u, out);
            0.5 * dot(u, out)
        }
    }

    pub fn kinetic(&self, v: &[f64]) -> f64 {
        0.5 * v
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| m * v * v)
            .sum::<f64>()
    }
}

/// The starting state on the free dofs.
pub struct Start {
    pub displacement: Vec<f64>,
    pub velocity: Vec<f64>,
}

/// The run: its step, count, and how often the observer sees the state.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    pub dt: f64,
    pub steps: usize,
    /// The observer is called at step 0 and every `every` steps (and at the
    /// last)...
    pub every: usize,
    /// ... and every `frame_every` steps (0: never).
    pub frame_every: usize,
}

impl Schedule {
    /// Does the observer see this step?
    pub fn observes(&self, step: usize) -> bool {
        step.is_multiple_of(self.every)
            || step == self.steps
            || (self.frame_every > 0 && step.is_multiple_of(self.frame_every))
    }
}

/// The energies at one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    pub kinetic: f64,
    pub elastic: f64,
    /// Dissipated by the damping since t = 0.
    pub dissipated: f64,
    /// Work done by the loads since t = 0.
    pub work: f64,
    /// The integrator's conserved energy: verlet's modified energy T + V -
    /// F.u - dt^2/8 |f|^2_(M^-1) (f the net force; exactly conserved for
    /// linear springs, undamped, under constant loads), newmark's T + V -
    /// F.u (the same, exactly, for its scheme).
    pub conserved: f64,
}

impl Energies {
    /// T + V.
    pub fn total(&self) -> f64 {
        self.kinetic + self.elastic
    }
}

/// What the observer sees at a recorded step.
pub struct Snapshot<'a> {
    pub step: usize,
    pub time: f64,
    /// Free-dof displacement and velocity.
    pub displacement: &'a [f64],
    pub velocity: &'a [f64],
    pub energies: Energies,
}

/// What an integration did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntegrationReport {
    pub integrator: Integrator,
    pub steps: usize,
    pub dt: f64,
    pub seconds: f64,
    pub steps_per_second: f64,
    /// Newmark: the linear solves' iterations in all, and the most in one
    /// step; nonlinear: the modified Newton iterations.
    pub solver_iterations: usize,
    pub max_step_iterations: usize,
}

/// Integrate; `observe` sees the steps [`Schedule::observes`] names.
pub fn integrate(
    sys: &System,
    integrator: Integrator,
    start: Start,
    schedule: Schedule,
    solver: &crate::solve::SolverOptions,
    observe: &mut dyn FnMut(&Snapshot),
    ctl: &Control,
) -> Result<IntegrationReport> {
    let t = std::time::Instant::now();
    let (iterations, most) = match integrator {
        Integrator::Verlet => verlet::run(sys, start, schedule, observe, ctl).map(|()| (0, 0))?,
        Integrator::Newmark => newmark::run(sys, start, schedule, solver, observe, ctl)?,
    };
    let seconds = t.elapsed().as_secs_f64();
    Ok(IntegrationReport {
        integrator,
        steps: schedule.steps,
        dt: schedule.dt,
        seconds,
        steps_per_second: schedule.steps as f64 / seconds.max(1e-9),
        solver_iterations: iterations,
        max_step_iterations: most,
    })
}

/// After a step: the guard, the observer if the schedule names the step, and
/// every `every` steps the cancel check and a progress report.
#[allow(clippy::too_many_arguments)]
pub(crate) fn after_step(
    step: usize,
    time: f64,
    u: &[f64],
    v: &[f64],
    e: &Energies,
    start: &Energies,
    schedule: &Schedule,
    observe: &mut dyn FnMut(&Snapshot),
    every: usize,
    ctl: &Control,
) -> Result<()> {
    guard(step, time, e, scale(start, e))?;
    if schedule.observes(step) {
        observe(&Snapshot {
            step,
            time,
            displacement: u,
            velocity: v,
            energies: *e,
        });
    }
    if step.is_multiple_of(every) {
        ctl.check()?;
        ctl.progress(crate::control::Progress {
            stage: "dynamic",
            fraction: step as f64 / schedule.steps as f64,
            iteration: Some(step),
            residual: None,
            detail: &[("time", time), ("energy", e.total())],
        });
    }
    Ok(())
}

/// The blow-up guard. `scale` is the most energy the run held at its start
/// or took in since (|W|, D); a stable run's T + V stays within a small
/// multiple of it (near the explicit limit the highest modes' T + V swings
/// up to 1 / (1 - (omega dt / 2)^2) times their share of the conserved
/// energy: 50 at 0.99 of the limit). Past a thousand times it, or anything
/// not finite, the run stops at `step`. The conserved energy cannot be the
/// guard: above the limit it is an indefinite form, still conserved while
/// T + V grows without bound.
pub(crate) fn guard(step: usize, time: f64, e: &Energies, scale: f64) -> Result<()> {
    let bound = 1e3 * scale;
    let bad = !(e.total().is_finite() && e.conserved.is_finite() && e.work.is_finite())
        || e.total() > bound;
    if bad {
        return Err(Error::failed(
            "dynamic",
            format!(
                "the integration blew up at step {step} (t = {time:.6e}): the energy {:.3e} left its bound {bound:.3e} (a thousand times the most the run held or took in); the time step is too long for these springs (a nonlinear run stiffens as it deforms): take a smaller dt or dt_fraction, or newmark",
                e.total(),
            ),
        ));
    }
    Ok(())
}

/// The guard's scale: the most energy held at the start or taken in.
pub(crate) fn scale(start: &Energies, e: &Energies) -> f64 {
    start
        .total()
        .max(start.conserved.abs())
        .max(e.work.abs())
        .max(e.dissipated.abs())
}

/// Sums over fixed chunks, added in order: the same bits on any thread
/// count.
pub(crate) const CHUNK: usize = 1 << 14;
