//! `msm`: physically calibrated mass-spring models of elastic solids.
//!
//! The physics core (networks, theory, scenes) is a plain library: no async, no
//! HTTP, no global state. Long computations take a [`control::Control`] carrying a
//! progress callback and a cancel flag. See `ARCHITECTURE.md` for the map; the
//! physics is that of Kot, Nagahashi and Szymczak, *Elastic moduli of simple
//! mass spring models* (2015), whose equations the modules cite.

// Index loops mirror the formulas of physics.md; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

pub mod artifacts;
pub mod control;
pub mod error;
pub mod geometry;
#[cfg(feature = "service")]
pub mod http;
pub mod job;
pub mod network;
pub mod scenes;
#[cfg(feature = "service")]
pub mod service;
pub mod solve;
pub mod theory;
pub mod validation;

pub use control::{Control, Progress};
pub use error::{Error, Result};
