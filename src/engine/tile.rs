//! One tile of a scene's surface, built: the continuous heightfield, its triangulated mesh and
//! the statistics of both ([`build_surface`]), and the memory a build may take.
//!
//! Every command that builds a surface (run, sweep, accuracy, check, smith, compare's
//! measured-NDF mesh) goes through [`build_surface`], after [`check_surface_memory`].

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::surface::{Heightfield, SurfaceSpec, points};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Requested against measured surface statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceReport {
    /// √((αx² + αy²)/2) = √⟨|∇h|²⟩ requested.
    pub alpha_requested: f64,
    /// The same, measured on the mesh from projected-area-weighted facet slopes.
    pub alpha_measured: f64,
    /// Beckmann αx requested (√2 × RMS slope ∂h/∂x), from the scene.
    pub alpha_x_requested: f64,
    /// Beckmann αy requested (√2 × RMS slope ∂h/∂y), from the scene.
    pub alpha_y_requested: f64,
    /// αx measured on the mesh: √(2⟨(∂h/∂u)²⟩) over facets, weighted by projected area, along
    /// the scene's `alpha_x` axis u (x itself unless `surface.orientation_deg` rotates it).
    pub alpha_x_measured: f64,
    /// αy measured on the mesh along the `alpha_y` axis v, like `alpha_x_measured`.
    pub alpha_y_measured: f64,
    /// The scene's `surface.orientation_deg`: the angle of the `alpha_x` axis from +x.
    #[serde(default)]
    pub orientation_deg_requested: f64,
    /// The angle from +x of the mesh's principal slope axis nearest the `alpha_x` axis, degrees
    /// (the eigenvector of the facets' slope covariance within 45° of it); `None` (not written)
    /// when the mesh's slopes or the requested surface are isotropic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_deg_measured: Option<f64>,
    /// The same axis of the continuous field (exact spectral sums): it differs from the request
    /// by the realisation's random cross moment ⟨∂h/∂u ∂h/∂v⟩.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_deg_field: Option<f64>,
    /// α of the continuous field (exact spectral sum), before triangulation.
    pub alpha_field: f64,
    /// Mesh vertices (sample points after duplicates were merged).
    pub points: usize,
    /// Sample points requested.
    pub points_requested: usize,
    /// Sample points dropped because they coincided with another after quantisation to 2⁻²⁶.
    pub duplicates_merged: usize,
    /// Triangles (facets) of the mesh, about twice the vertices.
    pub triangles: usize,
    /// Spectral modes in the heightfield.
    pub modes: usize,
    /// Sample points per correlation length along one axis: √points × ℓ.
    pub points_per_correlation_length: f64,
    /// Lowest vertex height, torus units (the tile is 1 × 1).
    pub height_min: f64,
    /// Highest vertex height, torus units.
    pub height_max: f64,
    /// RMS of the vertex heights about their mean, torus units.
    pub height_rms: f64,
    /// The measured map the surface was made from (`surface.heightmap`): its size, scale,
    /// what was removed, its α, RMS height and autocorrelation length (not written for a
    /// synthesised surface).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heightmap: Option<crate::surface::heightmap::MapReport>,
}

/// A built surface: the continuous field, its mesh and the statistics of both.
pub struct Surface {
    /// The continuous Gaussian heightfield (spectral sum) the mesh samples.
    pub field: Heightfield,
    /// The periodic triangulation of the sample points, with the field's heights.
    pub mesh: Mesh,
    /// Requested against measured statistics of the field and the mesh.
    pub report: SurfaceReport,
    /// How long the build took.
    pub timing: BuildTiming,
}

/// Wall time of a surface build, seconds. The heights are computed during the triangulation,
/// so `surface_s` is the spectrum and points and `mesh_s` the triangulation and heights together.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BuildTiming {
    /// Spectrum synthesis, point generation and mesh assembly.
    pub surface_s: f64,
    /// The periodic Delaunay triangulation (with the heights computed beside it).
    pub mesh_s: f64,
}

/// √((αx² + αy²)/2) without underflow or overflow: the squares of α = 1e-300 underflow to 0
/// and of α = 1e300 overflow, so it is computed as hypot(αx, αy)/√2 (hypot scales internally),
/// and is exactly α when αx = αy = α.
pub fn rms_alpha(alpha_x: f64, alpha_y: f64) -> f64 {
    if alpha_x == alpha_y {
        return alpha_x;
    }
    alpha_x.hypot(alpha_y) * std::f64::consts::FRAC_1_SQRT_2
}

/// Synthesises and triangulates the surface of `spec`, after checking that it fits in memory
/// ([`check_surface_memory`]): every command that builds a surface (run, compare's measured-NDF
/// mesh, sweep, accuracy, check) goes through here.
pub fn build_surface(spec: &SurfaceSpec, seed: u64) -> Result<Surface> {
    check_surface_memory(spec)?;
    let t0 = Instant::now();
    let field = match &spec.heightmap {
        None => Heightfield::gaussian(spec, seed)?,
        Some(map) => crate::surface::heightmap::field(spec, map, seed)?,
    };
    let pts = points::generate(spec.pattern, spec.points, seed);
    let t1 = Instant::now();
    let (distinct, duplicates_merged) = crate::mesh::periodic::distinct_points(&pts)?;
    // spade triangulates on one thread while the heights take the others.
    let (tri, heights) = rayon::join(
        || crate::mesh::periodic::triangulate_distinct(&distinct, duplicates_merged),
        || field.heights(&distinct),
    );
    let tri = tri?;
    let t2 = Instant::now();
    let mesh = Mesh::from_triangulation(tri, &heights);
    let t3 = Instant::now();
    let s = mesh.slope_stats();
    let (alpha_u, alpha_v, cross_uv) = s.along(spec.axes());
    let (hmin, hmax) = mesh.height_range();
    let n = heights.len() as f64;
    let mean = heights.iter().sum::<f64>() / n;
    // Scaled by a power of two where the squares would underflow (α ≲ 1e-150); exact otherwise.
    let m =
        crate::numeric::pow2_scale(heights.iter().fold(0.0_f64, |a, h| a.max((h - mean).abs())));
    let rms = (heights
        .iter()
        .map(|h| ((h - mean) * m).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
        / m;
    let report = SurfaceReport {
        alpha_requested: rms_alpha(spec.alpha_x, spec.alpha_y),
        alpha_measured: s.alpha,
        alpha_x_requested: spec.alpha_x,
        alpha_y_requested: spec.alpha_y,
        alpha_x_measured: alpha_u,
        alpha_y_measured: alpha_v,
        orientation_deg_requested: spec.orientation_deg,
        orientation_deg_measured: if spec.alpha_x == spec.alpha_y {
            None
        } else {
            crate::surface::principal_axis_deg(
                alpha_u.powi(2),
                alpha_v.powi(2),
                cross_uv,
                spec.axes(),
            )
        },
        orientation_deg_field: if spec.alpha_x == spec.alpha_y {
            None
        } else {
            field.principal_axis_deg()
        },
        alpha_field: rms_alpha(field.alpha_x(), field.alpha_y()),
        points: mesh.vertices.len(),
        points_requested: spec.points,
        duplicates_merged,
        triangles: mesh.triangles.len(),
        modes: field.modes(),
        points_per_correlation_length: (spec.points as f64).sqrt() * spec.correlation_length,
        height_min: hmin,
        height_max: hmax,
        height_rms: rms,
        heightmap: match &spec.heightmap {
            Some(map) => Some(map.prepared()?.report.clone()),
            None => None,
        },
    };
    let timing = BuildTiming {
        surface_s: (t1 - t0).as_secs_f64() + (t3 - t2).as_secs_f64(),
        mesh_s: (t2 - t1).as_secs_f64(),
    };
    Ok(Surface {
        field,
        mesh,
        report,
        timing,
    })
}

/// Bytes per sample point while a surface is built and traced: spade's DCEL with its ghost
/// copies, the mesh, and the grid.
pub const BYTES_PER_POINT: u64 = 600;

/// Rough peak memory of building the surface of `spec` (triangulation, mesh and grid), bytes.
pub fn estimate_surface_memory(spec: &SurfaceSpec) -> u64 {
    spec.points as u64 * BYTES_PER_POINT
}

/// The environment variable that lowers the memory a command may plan for, in MiB.
pub const MEMORY_LIMIT_VAR: &str = "MICROSURF_MEMORY_LIMIT_MIB";

/// Memory a command may use, bytes: Linux MemAvailable (8 GiB where that cannot be read),
/// lowered to [`MEMORY_LIMIT_VAR`] MiB when that is set (a positive integer; anything else is an
/// [`Error::InvalidField`] naming the variable).
pub fn available_memory() -> Result<u64> {
    let avail = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map(|kib| kib.saturating_mul(1024))
        .unwrap_or(8 << 30);
    match std::env::var(MEMORY_LIMIT_VAR) {
        Err(std::env::VarError::NotPresent) => Ok(avail),
        Ok(v) => match v.trim().parse::<u64>() {
            Ok(mib) if mib > 0 => Ok(avail.min(mib.saturating_mul(1 << 20))),
            _ => Err(Error::field(
                MEMORY_LIMIT_VAR,
                format!("{v:?}"),
                "a positive whole number of MiB, or unset",
            )),
        },
        Err(std::env::VarError::NotUnicode(v)) => Err(Error::field(
            MEMORY_LIMIT_VAR,
            format!("{v:?}"),
            "a positive whole number of MiB, or unset",
        )),
    }
}

/// Fails with [`Error::TooLarge`] when building the surface of `spec` would not fit in memory.
pub fn check_surface_memory(spec: &SurfaceSpec) -> Result<()> {
    let need = estimate_surface_memory(spec);
    let avail = available_memory()?;
    if need > avail {
        return Err(Error::TooLarge {
            needed_mib: need >> 20,
            available_mib: avail >> 20,
            what: format!("a surface of {} points", spec.points),
            hint: "surface.points".into(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::rms_alpha;

    #[test]
    fn rms_alpha_neither_underflows_nor_overflows() {
        // The squares of 1e-300 underflow to 0 (the old formula recorded alpha_requested 0).
        assert_eq!(rms_alpha(1e-300, 1e-300), 1e-300);
        let want = 5f64.sqrt() * 1e-300;
        assert!((rms_alpha(1e-300, 3e-300) - want).abs() <= 4.0 * f64::EPSILON * want);
        assert_eq!(rms_alpha(1e300, 1e300), 1e300);
        let (ax, ay) = (0.1f64, 0.4f64);
        let plain = ((ax * ax + ay * ay) / 2.0).sqrt();
        assert!((rms_alpha(ax, ay) - plain).abs() <= 2.0 * f64::EPSILON * plain);
    }
}
