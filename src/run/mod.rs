//! The one place that orchestrates: it builds surfaces, traces them and hands the tables to the
//! judges (compare, check) and the pictures (plot). Nothing below this layer runs a simulation.
//!
//! - [`pipeline`] — a scene's run: every realization of its ensemble, built, traced, dropped.
//! - [`sweep`] — the scene at each of a list of α, compared and drawn.
//! - [`accuracy`] — the lobe's error against rays and points.
//! - [`smith`] — single scattering against Smith–Beckmann across α and θi.
//! - [`check`] — the validation battery against theory.
//! - [`export`] — a run's table in the formats other tools read.

pub mod accuracy;
pub mod check;
pub mod export;
pub mod pipeline;
pub mod shard;
pub mod smith;
pub mod sweep;
