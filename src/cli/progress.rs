//! Progress on standard error, for `msm run` and `msm submit --follow`: on a
//! terminal a live bar per stage (indicatif), in the order the stages came,
//! and for a followed job an overall bar with its ETA; elsewhere (a pipe, a
//! file, a CI log) one plain line per report: `[stage]  42.0%  figures`.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// One progress report, from the library's callback or a `progress` event.
pub struct Report<'a> {
    pub stage: &'a str,
    /// Fraction of the stage done.
    pub fraction: f64,
    pub iteration: Option<u64>,
    pub residual: Option<f64>,
    /// The stage's named figures.
    pub figures: &'a [(&'a str, f64)],
    /// Fraction of the whole job and the seconds left (a followed job).
    pub overall: Option<f64>,
    pub eta_seconds: Option<f64>,
}

/// Where reports go.
pub struct Bars {
    mode: Mode,
}

enum Mode {
    Quiet,
    Lines,
    Live(Mutex<Live>),
}

struct Live {
    multi: MultiProgress,
    /// A bar per stage, in the order they came (a stage that comes back,
    /// a solve between a drying scene's steps, moves its own bar).
    stages: Vec<(String, ProgressBar)>,
    overall: Option<ProgressBar>,
}

/// Bar positions per unit fraction.
const STEPS: u64 = 1000;

impl Bars {
    /// Nothing when `quiet`, bars when standard error is a terminal, plain
    /// lines otherwise.
    pub fn new(quiet: bool) -> Bars {
        let mode = if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Live(Mutex::new(Live {
                multi: MultiProgress::with_draw_target(ProgressDrawTarget::stderr()),
                stages: Vec::new(),
                overall: None,
            }))
        } else {
            Mode::Lines
        };
        Bars { mode }
    }

    pub fn report(&self, r: &Report) {
        match &self.mode {
            Mode::Quiet => {}
            Mode::Lines => eprintln!("{}", line(r)),
            Mode::Live(live) => live.lock().unwrap_or_else(|e| e.into_inner()).report(r),
        }
    }

    /// A line of its own (a status change): above the bars on a terminal.
    #[cfg_attr(not(feature = "client"), allow(dead_code))]
    pub fn note(&self, text: &str) {
        match &self.mode {
            Mode::Quiet => {}
            Mode::Lines => eprintln!("{text}"),
            Mode::Live(live) => {
                let live = live.lock().unwrap_or_else(|e| e.into_inner());
                let _ = live.multi.println(text);
            }
        }
    }

    /// Leave the bars as they are, drawn for the last time (before the
    /// result or an error is printed).
    pub fn finish(&self) {
        if let Mode::Live(live) = &self.mode {
            let mut live = live.lock().unwrap_or_else(|e| e.into_inner());
            for (_, bar) in live.stages.drain(..) {
                bar.finish();
            }
            if let Some(bar) = live.overall.take() {
                bar.finish();
            }
        }
    }
}

impl Drop for Bars {
    fn drop(&mut self) {
        self.finish();
    }
}

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ")
}

fn position(f: f64) -> u64 {
    if f.is_finite() {
        (f.clamp(0.0, 1.0) * STEPS as f64).round() as u64
    } else {
        0
    }
}

impl Live {
    fn report(&mut self, r: &Report) {
        let at = match self.stages.iter().position(|(s, _)| s == r.stage) {
            Some(i) => i,
            None => {
                let bar = ProgressBar::new(STEPS)
                    .with_style(style("{prefix:>22} [{bar:32}] {percent:>3}%  {msg}"))
                    .with_prefix(r.stage.to_string());
                let bar = match &self.overall {
                    Some(o) => self.multi.insert_before(o, bar),
                    None => self.multi.add(bar),
                };
                self.stages.push((r.stage.to_string(), bar));
                self.stages.len() - 1
            }
        };
        let bar = &self.stages[at].1;
        bar.set_position(position(r.fraction));
        bar.set_message(figures(r, true));
        if let Some(f) = r.overall {
            let multi = &self.multi;
            let bar = self.overall.get_or_insert_with(|| {
                let bar = ProgressBar::new(STEPS)
                    .with_style(style("{prefix:>22} [{bar:32}] {percent:>3}%  {msg}"))
                    .with_prefix("job");
                bar.enable_steady_tick(Duration::from_millis(500));
                multi.add(bar)
            });
            bar.set_position(position(f));
            bar.set_message(match r.eta_seconds {
                Some(s) if s.is_finite() => format!("about {} left", msm::plot::duration(s)),
                _ => String::new(),
            });
        }
    }
}

/// The figures of a report: its named figures, or the solver's iteration
/// and residual. `short`: fractional figures to 4 decimals.
fn figures(r: &Report, short: bool) -> String {
    if !r.figures.is_empty() {
        let f: Vec<String> = r
            .figures
            .iter()
            .map(|(k, v)| {
                if short && v.fract() != 0.0 {
                    format!("{k} {v:.4}")
                } else {
                    format!("{k} {v}")
                }
            })
            .collect();
        return f.join("  ");
    }
    match (r.iteration, r.residual) {
        (Some(it), Some(res)) => format!("iteration {it}  residual {res:.3e}"),
        (Some(it), None) => format!("iteration {it}"),
        _ => String::new(),
    }
}

/// A report as one plain line: `[stage]  42.0%  figures`.
pub fn line(r: &Report) -> String {
    let head = format!("[{}] {:5.1}%", r.stage, 100.0 * r.fraction);
    let rest = figures(r, false);
    if rest.is_empty() {
        head
    } else {
        format!("{head}  {rest}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report<'a>(figures: &'a [(&'a str, f64)], iteration: Option<u64>) -> Report<'a> {
        Report {
            stage: "scene:uniaxial",
            fraction: 0.5,
            iteration,
            residual: iteration.map(|_| 1.5e-7),
            figures,
            overall: None,
            eta_seconds: None,
        }
    }

    #[test]
    fn plain_lines_read_as_before() {
        assert_eq!(line(&report(&[], None)), "[scene:uniaxial]  50.0%");
        assert_eq!(
            line(&report(&[], Some(12))),
            "[scene:uniaxial]  50.0%  iteration 12  residual 1.500e-7"
        );
        assert_eq!(
            line(&report(&[("step", 3.0), ("broken", 17.0)], Some(1))),
            "[scene:uniaxial]  50.0%  step 3  broken 17"
        );
    }

    #[test]
    fn durations() {
        assert_eq!(msm::plot::duration(9.4), "9.40 s");
        assert_eq!(msm::plot::duration(200.0), "3.33 min");
        assert_eq!(msm::plot::duration(3900.0), "65.0 min");
    }
}
