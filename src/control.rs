//! Progress reporting and cooperative cancellation, passed explicitly to every
//! long-running function (no global state). The library calls
//! [`Control::progress`] as often as it likes; reports are throttled here to a few
//! per second, so callers (the CLI, the service's SSE stream) never see a flood.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};

/// One progress report.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress<'a> {
    /// Stage of the job: `build`, `stats`, `calibrate`, `scene:<kind>`, ...
    pub stage: &'a str,
    /// Fraction of the stage done, in [0, 1].
    pub fraction: f64,
    /// Solver iteration, when a solver is running.
    pub iteration: Option<usize>,
    /// Solver relative residual, when a solver is running.
    pub residual: Option<f64>,
    /// Named figures of the stage (for example a drying step: `step`,
    /// `broken`, `relaxations`, `solver_seconds`); empty for most reports.
    pub detail: &'a [(&'a str, f64)],
}

/// Progress callback and cancel flag of one job.
pub struct Control<'a> {
    on_progress: &'a dyn Fn(&Progress),
    cancel: &'a AtomicBool,
    last: Cell<Option<Instant>>,
    interval: Duration,
}

static NEVER: AtomicBool = AtomicBool::new(false);

impl<'a> Control<'a> {
    pub fn new(on_progress: &'a dyn Fn(&Progress), cancel: &'a AtomicBool) -> Self {
        Control {
            on_progress,
            cancel,
            last: Cell::new(None),
            interval: Duration::from_millis(250),
        }
    }

    /// A control that reports nothing and is never canceled (tests, benches).
    pub fn silent() -> Control<'static> {
        Control::new(&|_| {}, &NEVER)
    }

    /// Report progress; throttled to one report per 250 ms except stage ends.
    pub fn progress(&self, p: Progress) {
        let now = Instant::now();
        let due = match self.last.get() {
            None => true,
            Some(t) => now.duration_since(t) >= self.interval,
        };
        if due || p.fraction >= 1.0 {
            self.last.set(Some(now));
            (self.on_progress)(&p);
        }
    }

    /// Report a milestone (one per drying step, say): never throttled.
    pub fn milestone(&self, p: Progress) {
        self.last.set(Some(Instant::now()));
        (self.on_progress)(&p);
    }

    /// Shorthand for a stage fraction without solver figures.
    pub fn stage(&self, stage: &str, fraction: f64) {
        self.progress(Progress {
            stage,
            fraction,
            iteration: None,
            residual: None,
            detail: &[],
        });
    }

    /// The cancel flag, for a control that reports elsewhere but stops with
    /// this one.
    pub fn flag(&self) -> &'a AtomicBool {
        self.cancel
    }

    pub fn is_canceled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// `Err(Error::Canceled)` once the cancel flag is set.
    pub fn check(&self) -> Result<()> {
        if self.is_canceled() {
            Err(Error::Canceled)
        } else {
            Ok(())
        }
    }
}
