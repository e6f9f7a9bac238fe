//! The in-memory result of a run: everything run.json, table.csv and table.exr are written from.

mod run_table;
pub use run_table::{IncidentTable, RunTable};

use crate::scene::{Incident, Scene};
use crate::table::{Ensemble, Tally};
use serde::{Deserialize, Serialize};

/// Requested against measured surface statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceReport {
    /// √((αx² + αy²)/2) = √⟨|∇h|²⟩ requested.
    pub alpha_requested: f64,
    /// The same, measured on the mesh from projected-area-weighted facet slopes.
    pub alpha_measured: f64,
    pub alpha_x_requested: f64,
    pub alpha_y_requested: f64,
    pub alpha_x_measured: f64,
    pub alpha_y_measured: f64,
    /// α of the continuous field (exact spectral sum), before triangulation.
    pub alpha_field: f64,
    /// Mesh vertices (sample points after duplicates were merged).
    pub points: usize,
    /// Sample points requested.
    pub points_requested: usize,
    pub duplicates_merged: usize,
    pub triangles: usize,
    /// Spectral modes in the heightfield.
    pub modes: usize,
    /// Sample points per correlation length along one axis: √points × ℓ.
    pub points_per_correlation_length: f64,
    pub height_min: f64,
    pub height_max: f64,
    pub height_rms: f64,
}

/// Wall-clock seconds per stage.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Timing {
    pub surface_s: f64,
    pub mesh_s: f64,
    pub accel_s: f64,
    pub trace_s: f64,
    pub total_s: f64,
    /// Launched paths per second of tracing.
    pub rays_per_s: f64,
    /// Ray segments (primary rays plus every traced bounce) per second of tracing.
    pub segments_per_s: f64,
    pub threads: usize,
}

/// One incident direction's result: the plain sums over every realization, and the
/// ensemble's per-bin means and spreads. The table's values come from [`IncidentResult::brdf`]
/// and its neighbours, which are the tally's own for a single tile.
#[derive(Debug, Clone, PartialEq)]
pub struct IncidentResult {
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

/// One realization of an ensemble: its seed, rays, surface statistics and albedos.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealizationReport {
    /// Realization number, from 0.
    pub index: usize,
    /// The seed every stream of this realization derives from
    /// ([`crate::rng::realization_seed`]).
    pub seed: u64,
    /// Rays per incident direction.
    pub rays: u64,
    pub surface: SurfaceReport,
    /// Directional albedo per incident direction (the scene's order) and channel.
    pub albedo: Vec<Vec<f64>>,
}

/// The ensemble of a run: how many realizations, the spread of their measured α, and each one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnsembleReport {
    pub realizations: usize,
    /// Whether the table's `stderr` includes tile-to-tile variance: true for 2 or more
    /// realizations (the spread between them), false for one tile (ray noise only).
    pub tile_variance_in_stderr: bool,
    /// Mean of the realizations' measured α.
    pub alpha_measured_mean: f64,
    /// Their sample standard deviation (0 for one realization).
    pub alpha_measured_sd: f64,
    /// RMS of the realizations' measured α: the α of the ensemble's slope distribution
    /// (α² is the mean squared slope, and the ensemble's is the mean of its tiles').
    pub alpha_measured_rms: f64,
    /// Every realization, in order.
    pub members: Vec<RealizationReport>,
}

fn rms(xs: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = xs.collect();
    // Scaled by a power of two where the squares would underflow or overflow.
    let m = crate::numeric::pow2_scale(v.iter().fold(0.0_f64, |a, x| a.max(x.abs())));
    (v.iter().map(|x| (x * m).powi(2)).sum::<f64>() / v.len() as f64).sqrt() / m
}

impl EnsembleReport {
    /// The report of `members` (at least one, in order).
    pub fn new(members: Vec<RealizationReport>) -> Self {
        assert!(
            !members.is_empty(),
            "an ensemble has at least one realization"
        );
        let r = members.len();
        let a: Vec<f64> = members.iter().map(|m| m.surface.alpha_measured).collect();
        let mean = a.iter().sum::<f64>() / r as f64;
        let sd = if r > 1 {
            (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (r - 1) as f64).sqrt()
        } else {
            0.0
        };
        Self {
            realizations: r,
            tile_variance_in_stderr: r > 1,
            alpha_measured_mean: mean,
            alpha_measured_sd: sd,
            alpha_measured_rms: rms(a.iter().copied()),
            members,
        }
    }

    /// The report of a single tile: realization 0 of `seed`, with `rays` per direction.
    pub fn one_tile(seed: u64, rays: u64, surface: SurfaceReport, albedo: Vec<Vec<f64>>) -> Self {
        Self::new(vec![RealizationReport {
            index: 0,
            seed,
            rays,
            surface,
            albedo,
        }])
    }

    /// Degrees of freedom of the table's standard errors: R − 1 for an ensemble (estimated
    /// from the spread of R realizations), infinite for one tile (from its many paths).
    pub fn stderr_dof(&self) -> f64 {
        if self.realizations > 1 {
            (self.realizations - 1) as f64
        } else {
            f64::INFINITY
        }
    }

    /// The ensemble's surface statistics: one tile's for a single realization. For an ensemble,
    /// the measured α's, the field's α and the RMS height are RMS over the realizations (the
    /// ensemble's own), the height range spans them all, and the requested values and counts
    /// (points, triangles, modes) are the first realization's: they describe one tile.
    pub fn surface(&self) -> SurfaceReport {
        let m = &self.members;
        let mut s = m[0].surface.clone();
        if m.len() > 1 {
            s.alpha_measured = rms(m.iter().map(|x| x.surface.alpha_measured));
            s.alpha_x_measured = rms(m.iter().map(|x| x.surface.alpha_x_measured));
            s.alpha_y_measured = rms(m.iter().map(|x| x.surface.alpha_y_measured));
            s.alpha_field = rms(m.iter().map(|x| x.surface.alpha_field));
            s.height_rms = rms(m.iter().map(|x| x.surface.height_rms));
            s.height_min = m
                .iter()
                .map(|x| x.surface.height_min)
                .fold(f64::INFINITY, f64::min);
            s.height_max = m
                .iter()
                .map(|x| x.surface.height_max)
                .fold(f64::NEG_INFINITY, f64::max);
        }
        s
    }
}

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub version: String,
    pub scene: Scene,
    /// The ensemble's surface statistics ([`EnsembleReport::surface`]).
    pub surface: SurfaceReport,
    pub ensemble: EnsembleReport,
    pub timing: Timing,
    pub incidents: Vec<IncidentResult>,
}
