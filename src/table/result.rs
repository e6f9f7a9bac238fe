//! One incident direction's result over an ensemble: the tally of plain sums and the
//! realizations' means and spreads.

use super::{Ensemble, Tally};
use crate::geometry::Incident;

/// One incident direction's result: the plain sums over every realization, and the
/// ensemble's per-bin means and spreads. The table's values come from [`IncidentResult::brdf`]
/// and its neighbours, which are the tally's own for a single tile.
#[derive(Debug, Clone, PartialEq)]
pub struct IncidentResult {
    /// The incident direction (θi, φi in degrees) these results are for.
    pub incident: Incident,
    /// Sums over every realization: counters, rays per bin, and (for one realization) the
    /// weights the table is derived from.
    pub tally: Tally,
    /// Ray segments traced for this direction, over every realization.
    pub segments: u64,
    /// Means and spreads over the realizations ([`Ensemble`]).
    pub ensemble: Ensemble,
}

impl IncidentResult {
    /// The result of one realization's tally.
    pub fn single(incident: Incident, tally: Tally, segments: u64) -> Self {
        let ensemble = Ensemble::of(&tally);
        Self {
            incident,
            tally,
            segments,
            ensemble,
        }
    }

    /// Adds the next realization's result for the same incident direction.
    pub fn add_realization(&mut self, other: &IncidentResult) {
        debug_assert_eq!(self.incident, other.incident);
        self.tally.merge(&other.tally);
        self.segments += other.segments;
        self.ensemble.add(&other.tally);
    }

    /// The result of channels `k·c .. (k+1)·c` alone ([`Tally::channel_group`]): with
    /// `table.orders`, group 0 is the total and group k the paths of scattering order k.
    pub fn channel_group(&self, k: usize, c: usize) -> IncidentResult {
        IncidentResult {
            incident: self.incident,
            tally: self.tally.channel_group(k, c),
            segments: self.segments,
            ensemble: self.ensemble.channel_group(k, c),
        }
    }

    /// Realizations in this result.
    pub fn realizations(&self) -> usize {
        self.ensemble.realizations
    }

    fn single_tile(&self) -> bool {
        self.ensemble.realizations == 1
    }

    /// BRDF estimate (1/sr) of bin `bin`, channel `c`: the tally's for one tile, the mean over
    /// realizations for an ensemble.
    pub fn brdf(&self, bin: usize, c: usize) -> f64 {
        if self.single_tile() {
            self.tally.brdf(bin, c)
        } else {
            self.ensemble.brdf(bin, c)
        }
    }

    /// Standard error (1/sr) of [`IncidentResult::brdf`]: ray-only for one tile, from the spread
    /// between realizations (ray and tile noise) for an ensemble.
    pub fn stderr(&self, bin: usize, c: usize) -> f64 {
        if self.single_tile() {
            self.tally.brdf_stderr(bin, c)
        } else {
            self.ensemble.brdf_stderr(bin, c)
        }
    }

    /// Ray-only standard error (1/sr) of [`IncidentResult::brdf`].
    pub fn stderr_ray(&self, bin: usize, c: usize) -> f64 {
        if self.single_tile() {
            self.tally.brdf_stderr(bin, c)
        } else {
            self.ensemble.brdf_stderr_ray(bin, c)
        }
    }

    /// Directional albedo per channel.
    pub fn albedo(&self) -> Vec<f64> {
        if self.single_tile() {
            self.tally.albedo()
        } else {
            self.ensemble.albedo()
        }
    }

    /// Standard error of the albedo per channel (as [`IncidentResult::stderr`]).
    pub fn albedo_stderr(&self) -> Vec<f64> {
        if self.single_tile() {
            self.tally.albedo_stderr()
        } else {
            self.ensemble.albedo_stderr()
        }
    }

    /// Ray-only standard error of the albedo per channel.
    pub fn albedo_stderr_ray(&self) -> Vec<f64> {
        if self.single_tile() {
            self.tally.albedo_stderr()
        } else {
            self.ensemble.albedo_stderr_ray()
        }
    }

    /// Energy fraction (first channel) leaving after exactly 1, 2, … bounces.
    pub fn albedo_by_bounce(&self) -> Vec<f64> {
        if self.single_tile() {
            self.tally.albedo_by_bounce()
        } else {
            self.ensemble.albedo_by_bounce()
        }
    }
}
