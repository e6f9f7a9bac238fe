//! The in-memory result of a run: everything run.json, table.csv and table.exr are written from.

pub mod partial;
mod run_table;
pub use crate::table::IncidentResult;
pub use crate::tile::SurfaceReport;
pub use run_table::{IncidentTable, RunTable};

use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// Wall-clock seconds per stage.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Synthesising the heightfield's spectrum and sample points, and joining the heights to
    /// the triangulation, summed over realizations.
    pub surface_s: f64,
    /// Triangulating the points (with the heights computed alongside), summed over
    /// realizations.
    pub mesh_s: f64,
    /// Building the acceleration grid, summed over realizations.
    pub accel_s: f64,
    /// Tracing every incident direction, summed over realizations.
    pub trace_s: f64,
    /// The whole run, start to end. Realization r + 1 is built while r is traced, so this can
    /// be less than the sum of the stages.
    pub total_s: f64,
    /// Launched paths per second of tracing.
    pub rays_per_s: f64,
    /// Ray segments (primary rays plus every traced bounce) per second of tracing.
    pub segments_per_s: f64,
    /// Threads of the pool the run traced on.
    pub threads: usize,
}

/// Rays per incident direction of realization `r`: `rays` split evenly over `realizations`,
/// the first `rays % realizations` realizations taking one more.
pub fn realization_rays(rays: u64, realizations: usize, r: usize) -> u64 {
    let n = realizations as u64;
    rays / n + u64::from((r as u64) < rays % n)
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
    /// Requested against measured statistics of this realization's tile.
    pub surface: SurfaceReport,
    /// Directional albedo per incident direction (the scene's order) and channel.
    pub albedo: Vec<Vec<f64>>,
}

/// The ensemble of a run: how many realizations, the spread of their measured α, and each one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnsembleReport {
    /// Number of independent surface tiles (realizations) traced, at least 1.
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

    /// The ensemble's surface statistics: one tile's for a single realization. For an ensemble,
    /// the measured α's, the field's α and the RMS height are RMS over the realizations (the
    /// ensemble's own), the principal axes their mean, the height range spans them all, and the requested values and counts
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
            // Axes are angles modulo 180°: each member's is taken within 90° of the request.
            let axis = |f: fn(&SurfaceReport) -> Option<f64>| -> Option<f64> {
                let o = s.orientation_deg_requested;
                let v: Option<Vec<f64>> = m
                    .iter()
                    .map(|x| f(&x.surface).map(|a| o + (a - o + 90.0).rem_euclid(180.0) - 90.0))
                    .collect();
                v.map(|v| v.iter().sum::<f64>() / v.len() as f64)
            };
            s.orientation_deg_measured = axis(|x| x.orientation_deg_measured);
            s.orientation_deg_field = axis(|x| x.orientation_deg_field);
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
    /// Version of microsurf that made the run (the crate's version).
    pub version: String,
    /// The resolved scene the run was made from.
    pub scene: Scene,
    /// The ensemble's surface statistics ([`EnsembleReport::surface`]).
    pub surface: SurfaceReport,
    /// The realizations, their seeds and surface statistics, and the spread of their α.
    pub ensemble: EnsembleReport,
    /// Wall-clock seconds per stage and throughput.
    pub timing: Timing,
    /// One result per incident direction, in the scene's order.
    pub incidents: Vec<IncidentResult>,
    /// With `table.orders`: per incident direction, the results of the paths that left after
    /// exactly 1, 2 and ≥ 3 bounces ([`crate::table::ORDERS`]); empty otherwise.
    pub orders: Vec<Vec<IncidentResult>>,
}

impl RunReport {
    /// Degrees of freedom of the table's standard errors ([`crate::table::stderr_dof`]): R − 1
    /// for an ensemble, K − 1 for one tile in K replicates, infinite for one tile of
    /// independent rays.
    pub fn stderr_dof(&self) -> f64 {
        crate::table::stderr_dof(self.ensemble.realizations, self.scene.beam().replicates)
    }
}
