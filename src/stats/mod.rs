//! Statistical tests for judging simulated tables: Pearson χ² with pooling, χ² and z-scores
//! against standard errors, and the Šidák correction for families of tests.
//!
//! This module works on plain slices of numbers. It does not import the tracer, the
//! gonioreflectometer, the mesh or the run layer (ARCHITECTURE.md: the judges stay independent of
//! what they judge); callers turn tallies into slices.
//!
//! - `chi2.rs`: Pearson χ² of observed against expected counts, cells below an expected count
//!   of 5 pooled (the pbrt-v3 / Mitsuba rule), p-value from the χ² distribution.
//! - `weighted.rs`: χ² and z-scores of weighted estimates against predictions using their
//!   standard errors, and the difference of two estimates with their own errors (reciprocity).
//! - `sidak.rs`: the Šidák per-test level for a family of tests at an overall significance
//!   (0.01 by convention) and the family's pass/fail decision.
//! - `error.rs`: why a test could not be computed.
//!
//! Every function validates its input and returns a [`StatsError`] for degenerate input
//! (empty, mismatched lengths, NaN or infinite values, no degrees of freedom); none panics.

mod chi2;
mod error;
mod sidak;
mod weighted;

pub use chi2::{Chi2Test, MIN_EXPECTED, PearsonOptions, pearson, pearson_with};
pub use error::StatsError;
pub use sidak::{FamilyDecision, SIGNIFICANCE, sidak_family, sidak_level};
pub use weighted::{
    DEFAULT_MIN_RAYS, Estimates, WeightedOptions, chi2_difference, chi2_difference_with_dof,
    chi2_vs_prediction, chi2_vs_prediction_with_dof, difference_z, t_to_chi2, two_sided_p,
    z_scores,
};
