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

/// One frame of a time integration: the displacements of some of the
/// network's nodes at a step, f32, for a live view. The library makes one
/// every `frame_every` steps when someone takes them
/// ([`Control::wants_frames`]); the taker drops what it cannot send.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// The frame's number: step / frame_every.
    pub index: usize,
    pub step: usize,
    pub time: f64,
    pub dim: usize,
    /// The network's node count.
    pub nodes: usize,
    /// The nodes shown, when a subset of them (else all, in order).
    pub ids: Option<&'a [u32]>,
    /// `dim` values per node shown.
    pub displacement: &'a [f32],
    /// What the subset is: `all`, or `subsample` (every `stride`-th node).
    pub subset: &'static str,
    pub stride: usize,
}

/// Progress callback and cancel flag of one job.
pub struct Control<'a> {
    on_progress: &'a dyn Fn(&Progress),
    on_frame: Option<&'a dyn Fn(&Frame)>,
    cancel: &'a AtomicBool,
    last: Cell<Option<Instant>>,
    interval: Duration,
}

static NEVER: AtomicBool = AtomicBool::new(false);

impl<'a> Control<'a> {
    pub fn new(on_progress: &'a dyn Fn(&Progress), cancel: &'a AtomicBool) -> Self {
        Control {
            on_progress,
            on_frame: None,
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

    /// The same control, also taking frames (a live view of a time
    /// integration).
    pub fn with_frames(mut self, on_frame: &'a dyn Fn(&Frame)) -> Self {
        self.on_frame = Some(on_frame);
        self
    }

    /// Does anyone take frames? (Else the library makes none.)
    pub fn wants_frames(&self) -> bool {
        self.on_frame.is_some()
    }

    /// Hand a frame to its taker, if any.
    pub fn frame(&self, f: &Frame) {
        if let Some(on_frame) = self.on_frame {
            on_frame(f);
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
