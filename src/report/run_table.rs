//! The BRDF table of a finished run as the files hold it: values, standard errors and ray counts
//! per bin and channel, plus each incident direction's counters and albedos.
//!
//! A [`crate::table::Tally`] keeps the raw sums (Σw, Σw²) that a merge needs; table.csv keeps
//! only the derived `brdf`, `stderr`, `stderr_ray` and `rays`, so a tally cannot be rebuilt
//! exactly from disk. [`RunTable`] is what both sources can give: [`RunTable::from_report`]
//! derives it from a fresh run, `io::read::read_run_dir` reads it back from a run directory,
//! and the io writers write it (a run read from disk can be written again, byte for byte).
//! Everything that only looks at a finished table (the plots, compare) takes a `RunTable`.

use super::{EnsembleReport, IncidentResult, RunReport, SurfaceReport, Timing};
use crate::scene::{Incident, Scene};
use crate::table::{Binning, Counters};

/// One incident direction's table.
#[derive(Debug, Clone, PartialEq)]
pub struct IncidentTable {
    /// The incident direction (θi, φi in degrees).
    pub incident: Incident,
    /// How every launched path ended, summed over realizations.
    pub counters: Counters,
    /// Directional albedo per channel.
    pub albedo: Vec<f64>,
    /// Standard error of the albedo per channel (with tile variance for an ensemble).
    pub albedo_stderr: Vec<f64>,
    /// Ray-only standard error of the albedo per channel.
    pub albedo_stderr_ray: Vec<f64>,
    /// Energy fraction (first channel) leaving after exactly 1, 2, … bounces.
    pub albedo_by_bounce: Vec<f64>,
    /// BRDF (1/sr) per bin and channel, index bin × channels + channel.
    pub brdf: Vec<f64>,
    /// Standard error (1/sr) of `brdf`, same index: ray-only for one tile, from the spread
    /// between realizations (ray and tile noise) for an ensemble.
    pub stderr: Vec<f64>,
    /// Ray-only standard error (1/sr) of `brdf`, same index (equal to `stderr` for one tile).
    pub stderr_ray: Vec<f64>,
    /// Paths that left through each bin.
    pub rays: Vec<u64>,
    /// Ray segments traced for this direction (run.json's `segments`).
    pub segments: u64,
    /// Departures that skipped a facet crossed from behind within rounding (run.json's
    /// `edge_skips`, a diagnostic).
    pub edge_skips: u64,
}

impl IncidentTable {
    /// The table of one incident direction's result.
    pub fn from_result(r: &IncidentResult) -> Self {
        let t = &r.tally;
        let n = t.binning.len() * t.channels;
        let (mut brdf, mut stderr, mut stderr_ray) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for bin in 0..t.binning.len() {
            for c in 0..t.channels {
                brdf.push(r.brdf(bin, c));
                stderr.push(r.stderr(bin, c));
                stderr_ray.push(r.stderr_ray(bin, c));
            }
        }
        Self {
            incident: r.incident,
            counters: t.counters,
            albedo: r.albedo(),
            albedo_stderr: r.albedo_stderr(),
            albedo_stderr_ray: r.albedo_stderr_ray(),
            albedo_by_bounce: r.albedo_by_bounce(),
            brdf,
            stderr,
            stderr_ray,
            rays: t.rays.clone(),
            segments: r.segments,
            edge_skips: t.edge_skips,
        }
    }

    /// Number of channels (the length of `albedo`).
    pub fn channels(&self) -> usize {
        self.albedo.len()
    }

    /// BRDF (1/sr) of bin `bin` (θ row × phi_bins + φ column), channel `c`.
    pub fn brdf(&self, bin: usize, c: usize) -> f64 {
        self.brdf[bin * self.channels() + c]
    }

    /// Standard error (1/sr) of [`IncidentTable::brdf`].
    pub fn stderr(&self, bin: usize, c: usize) -> f64 {
        self.stderr[bin * self.channels() + c]
    }
}

/// A finished run's table, from memory or from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct RunTable {
    /// Version of microsurf that made the run (from run.json when read from disk).
    pub version: String,
    /// The resolved scene (its seed, material channels, beam and table resolution).
    pub scene: Scene,
    /// The ensemble's surface statistics.
    pub surface: SurfaceReport,
    /// The realizations, their seeds and surface statistics.
    pub ensemble: EnsembleReport,
    /// Seconds per stage of the run that made the table.
    pub timing: Timing,
    /// The outgoing-direction bins, from the scene's table resolution.
    pub binning: Binning,
    /// One table per incident direction, in the scene's order.
    pub incidents: Vec<IncidentTable>,
    /// With `table.orders`: per incident direction, the tables of the paths that left after
    /// exactly 1, 2 and ≥ 3 bounces; empty otherwise.
    pub orders: Vec<Vec<IncidentTable>>,
}

impl RunTable {
    /// Degrees of freedom of the table's standard errors: R − 1 for an ensemble of R tiles
    /// (the spread between them), K − 1 for one tile traced in K replicates (a stratified or
    /// Sobol beam, [`crate::table::replicates`]), infinite for one tile of independent rays.
    pub fn stderr_dof(&self) -> f64 {
        crate::table::stderr_dof(self.ensemble.realizations, self.scene.beam().replicates)
    }

    /// The table of a fresh run.
    pub fn from_report(r: &RunReport) -> Self {
        Self {
            version: r.version.clone(),
            scene: r.scene.clone(),
            surface: r.surface.clone(),
            ensemble: r.ensemble.clone(),
            timing: r.timing.clone(),
            binning: Binning::new(r.scene.table.theta_bins, r.scene.table.phi_bins),
            incidents: r.incidents.iter().map(IncidentTable::from_result).collect(),
            orders: r
                .orders
                .iter()
                .map(|o| o.iter().map(IncidentTable::from_result).collect())
                .collect(),
        }
    }

    /// Channel names.
    pub fn channels(&self) -> &[String] {
        &self.scene.material.channels
    }

    /// True when the requested surface is isotropic (αx = αy), so the BRDF depends on the
    /// outgoing azimuth only through φo − φi.
    pub fn isotropic(&self) -> bool {
        self.scene.surface.alpha_x == self.scene.surface.alpha_y
    }
}
