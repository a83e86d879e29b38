//! `msm`: physically calibrated mass-spring models of elastic solids.
//!
//! The physics core (networks, theory, scenes, the pipeline that runs a job's
//! plan) is a plain library: no async, no
//! HTTP, no global state. Long computations take a [`control::Control`] carrying a
//! progress callback and a cancel flag. See `ARCHITECTURE.md` for the map; the
//! physics is that of Kot, Nagahashi and Szymczak, *Elastic moduli of simple
//! mass spring models* (2015), whose equations the modules cite.
//!
//! Feature `service` (default): the job service (`http`, `service`) and
//! `testing::Server`, a real `msm serve` for integration tests. Feature
//! `client` (default): `client::Client`, an async client of the service's
//! HTTP API.

// Index loops mirror the formulas of physics.md; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

pub mod artifacts;
#[cfg(feature = "client")]
pub mod client;
pub mod control;
pub mod error;
pub mod geometry;
#[cfg(feature = "service")]
pub mod http;
pub mod job;
pub mod network;
pub mod pipeline;
pub mod plot;
pub mod scenes;
#[cfg(feature = "service")]
pub mod service;
pub mod solve;
#[cfg(feature = "service")]
pub mod testing;
pub mod theory;

pub use control::{Control, Progress};
pub use error::{Error, Result};
