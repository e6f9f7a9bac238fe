//! The in-memory result of a run: everything run.json, table.csv and table.exr are written from.

mod run_table;
pub use run_table::{IncidentTable, RunTable};

use crate::scene::{Incident, Scene};
use crate::table::Tally;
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

/// One incident direction's tally.
#[derive(Debug, Clone, PartialEq)]
pub struct IncidentResult {
    pub incident: Incident,
    pub tally: Tally,
    /// Ray segments traced for this direction.
    pub segments: u64,
}

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub version: String,
    pub scene: Scene,
    pub surface: SurfaceReport,
    pub timing: Timing,
    pub incidents: Vec<IncidentResult>,
}
