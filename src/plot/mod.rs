//! Figures for readers: the one plotter of the validation report, the
//! dashboard, the sweeps and the benches. Pure code: no job, no service.
//!
//! - [`ticks`]: the tick chooser (nice numbers, log decades);
//! - [`svg`]: line plots as plain inline SVG;
//! - [`duration`]: durations as µs, ms, s or min;
//! - [`xml`]: the one XML escape;
//! - [`audit`]: the same rules read back from an SVG, for tests.

pub mod audit;
pub mod duration;
pub mod svg;
pub mod ticks;
pub mod xml;

pub use duration::duration;
pub use svg::{plot, Axis, Series};
pub use ticks::Scale;
pub use xml::escape;
