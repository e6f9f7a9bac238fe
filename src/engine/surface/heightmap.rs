//! Measured heightmaps as surfaces: `[surface] heightmap = "scan.gsf"`.
//!
//! A map is read ([`super::mapfile`]), scaled to one length unit (the file's pixel size
//! and height unit where it carries them, else the scene's `pixel_size` and `z_scale`), its NaN
//! pixels filled when the scene asks, and a form removed ([`measured::detrend`]: by default the
//! least-squares plane, as profilometry software levels a scan). It then becomes the unit
//! torus in one of three ways (`surface.periodize`):
//!
//! - **`spectrum`** (the default) keeps the map's statistics, not its points: the detrended
//!   map's power spectrum (Hann-windowed periodogram, [`measured::periodogram`]) on the wave
//!   vectors of a square tile as wide as the map's shorter side gives the variance of each
//!   Fourier mode, and every realization is an exactly periodic Gaussian field with that
//!   spectrum, scaled to exactly the map's αx and αy like a synthesised surface. So any number
//!   of realizations of "the same material" can be drawn. Waves shorter than 8 mesh spacings
//!   (|k| > √points/8 cycles per tile), which the mesh would not resolve, are left out and
//!   their slope given to the others by the scaling.
//! - **`periodic`** traces the measured points themselves, the map taken as one period (right
//!   for a map that is periodic, such as microsurf's own fields written by `microsurf
//!   surface`); a measured map's edges then meet with a step, reported as `seam_step_ratio`.
//! - **`mirror`** traces the measured points with the map mirrored about its edges: the period
//!   is twice the map each way, made of the map and its three mirror images, so heights are
//!   continuous everywhere (slopes change sign at the seams).
//!
//! The traced modes interpolate heights bilinearly between pixel centres. A traced map must
//! make a square tile; a map that does not must use `spectrum`.

use super::mapfile::{MapFormat, parse_bytes};
use super::measured::{self, Detrend, Grid, MapStats, Wrap};
use super::{Heightfield, SurfaceSpec};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// How a measured map becomes the unit torus (see the module notes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Periodize {
    /// Periodic Gaussian fields with the map's power spectrum and α.
    Spectrum,
    /// The map's points, the map as one period.
    Periodic,
    /// The map's points, mirrored about its edges.
    Mirror,
}

impl Periodize {
    /// The scene's name for it.
    pub fn name(&self) -> &'static str {
        match self {
            Periodize::Spectrum => "spectrum",
            Periodize::Periodic => "periodic",
            Periodize::Mirror => "mirror",
        }
    }
}

/// Most wave numbers per tile the mesh is asked to resolve: a spectrum-mode field keeps
/// |k| ≤ √points / this (8 mesh spacings per shortest wave).
pub const POINTS_PER_SHORTEST_WAVE: f64 = 8.0;

/// The largest map α accepted, as for a synthesised surface (`surface.alpha`).
pub const MAX_MAP_ALPHA: f64 = 5.0;

/// A scene's measured map: which file, how it is scaled and made periodic. Built by scene
/// validation, which reads the map once (the prepared map is shared by every clone).
#[derive(Debug, Clone)]
pub struct HeightmapSpec {
    /// The file, as resolved (relative to the scene file's directory, then made absolute).
    pub path: PathBuf,
    /// SHA-256 of the file's bytes when the scene was resolved: a later build refuses a file
    /// that changed.
    pub sha256: String,
    /// The scene's `surface.pixel_size` (lateral pitch, in the heights' length unit), if given.
    pub pixel_size: Option<f64>,
    /// The scene's `surface.z_scale` (stored value × z_scale = height), if given.
    pub z_scale: Option<f64>,
    /// How the map becomes the torus.
    pub periodize: Periodize,
    /// The form removed.
    pub detrend: Detrend,
    /// Whether NaN pixels are filled from their neighbours (else they are an error).
    pub fill_nan: bool,
    prepared: Arc<OnceLock<Arc<Prepared>>>,
}

impl PartialEq for HeightmapSpec {
    fn eq(&self, o: &Self) -> bool {
        self.path == o.path
            && self.sha256 == o.sha256
            && self.pixel_size == o.pixel_size
            && self.z_scale == o.z_scale
            && self.periodize == o.periodize
            && self.detrend == o.detrend
            && self.fill_nan == o.fill_nan
    }
}

impl Serialize for HeightmapSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        /// The scene file's keys (a key the scene did not give is not written).
        #[derive(Serialize)]
        struct Keys<'a> {
            heightmap: String,
            heightmap_sha256: &'a str,
            #[serde(skip_serializing_if = "Option::is_none")]
            pixel_size: Option<f64>,
            #[serde(skip_serializing_if = "Option::is_none")]
            z_scale: Option<f64>,
            periodize: Periodize,
            detrend: &'a str,
            fill_nan: bool,
        }
        Keys {
            heightmap: self.path.display().to_string(),
            heightmap_sha256: &self.sha256,
            pixel_size: self.pixel_size,
            z_scale: self.z_scale,
            periodize: self.periodize,
            detrend: self.detrend.name(),
            fill_nan: self.fill_nan,
        }
        .serialize(s)
    }
}

/// A map read and processed, ready to build surfaces from.
#[derive(Debug)]
pub struct Prepared {
    /// The processed map in torus units (its period under the mode's wrap is 1 × 1).
    pub grid: Grid,
    /// Its statistics in torus units (slopes as measured; lengths and heights ÷ tile).
    pub stats: MapStats,
    /// Spectrum mode: every wave vector of the half plane within the map's band, with its
    /// power (cut to the mesh at build time); empty for the traced modes.
    pub modes: Vec<(i32, i32, f64)>,
    /// What run.json reports of the map.
    pub report: MapReport,
}

/// What run.json reports of a measured map (`surface.heightmap`), physical units unless said.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapReport {
    /// The file read.
    pub file: String,
    /// SHA-256 of its bytes.
    pub sha256: String,
    /// Its format (`gsf`, `npy`, `exr`, `png`, `text`).
    pub format: String,
    /// Pixels along x and y.
    pub nx: usize,
    /// Pixels along y.
    pub ny: usize,
    /// Pixel pitch along x and y.
    pub pixel_size: [f64; 2],
    /// Where the pitch and the height scale came from: `file` (a .gsf's XReal/XRes and units,
    /// metres) or `scene` (`pixel_size`, `z_scale`).
    pub scale_from: String,
    /// How it was made periodic.
    pub periodize: Periodize,
    /// The physical side of the square tile the torus stands for.
    pub tile: f64,
    /// NaN pixels filled from their neighbours.
    pub nan_filled: usize,
    /// The form removed: `none`, `mean`, `plane` or `quadratic`.
    pub detrend: Detrend,
    /// Its least-squares coefficients about the map centre (a, b, c[, d, e, f] of
    /// a + bx + cy + dx² + exy + fy²), physical units.
    pub detrend_coefficients: Vec<f64>,
    /// The removed plane's slopes ∂z/∂x, ∂z/∂y.
    pub tilt: [f64; 2],
    /// The removed tilt as an angle, degrees.
    pub tilt_deg: f64,
    /// RMS height of the removed form.
    pub removed_rms: f64,
    /// Beckmann α of the processed map along x and y (√2 × RMS central-difference slope).
    pub alpha_x: f64,
    /// Along y.
    pub alpha_y: f64,
    /// √((αx² + αy²)/2).
    pub alpha: f64,
    /// RMS height of the processed map.
    pub height_rms: f64,
    /// Autocorrelation length (radially averaged autocovariance falls to 1/e); `None` when it
    /// does not within half the map's shorter side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation_length: Option<f64>,
    /// The same along x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation_length_x: Option<f64>,
    /// The same along y.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation_length_y: Option<f64>,
    /// Principal axis of the map's slope covariance, degrees from +x.
    pub principal_axis_deg: f64,
    /// RMS of the height steps where the map's opposite edges meet (as `periodic` joins them)
    /// over the RMS of the steps between neighbouring pixels: about 1 for a periodic map, far
    /// above for a measured one.
    pub seam_step_ratio: f64,
    /// Spectrum mode: Fourier modes within the map's band (before the mesh's cut); 0 otherwise.
    pub spectrum_modes: usize,
}

impl HeightmapSpec {
    /// A spec whose map is read and processed now (errors name the file or the scene key).
    #[allow(clippy::too_many_arguments)]
    pub fn open(
        path: PathBuf,
        expected_sha256: Option<String>,
        pixel_size: Option<f64>,
        z_scale: Option<f64>,
        periodize: Periodize,
        detrend: Detrend,
        fill_nan: bool,
    ) -> Result<Self> {
        let mut spec = Self {
            path,
            sha256: expected_sha256.unwrap_or_default(),
            pixel_size,
            z_scale,
            periodize,
            detrend,
            fill_nan,
            prepared: Arc::new(OnceLock::new()),
        };
        let p = spec.load()?;
        spec.sha256 = p.report.sha256.clone();
        let _ = spec.prepared.set(Arc::new(p));
        Ok(spec)
    }

    /// A spec for a resolved scene (run.json's): the map is read only when a surface is built.
    #[allow(clippy::too_many_arguments)]
    pub fn deferred(
        path: PathBuf,
        sha256: String,
        pixel_size: Option<f64>,
        z_scale: Option<f64>,
        periodize: Periodize,
        detrend: Detrend,
        fill_nan: bool,
    ) -> Self {
        Self {
            path,
            sha256,
            pixel_size,
            z_scale,
            periodize,
            detrend,
            fill_nan,
            prepared: Arc::new(OnceLock::new()),
        }
    }

    /// The processed map, read on first use.
    pub fn prepared(&self) -> Result<Arc<Prepared>> {
        if let Some(p) = self.prepared.get() {
            return Ok(p.clone());
        }
        let p = Arc::new(self.load()?);
        Ok(self.prepared.get_or_init(|| p).clone())
    }

    fn bad(&self, message: impl Into<String>) -> Error {
        Error::Heightmap {
            path: self.path.clone(),
            message: message.into(),
        }
    }

    fn load(&self) -> Result<Prepared> {
        use sha2::Digest;
        let path = &self.path;
        MapFormat::from_path(path)?;
        let bytes = std::fs::read(path).map_err(|e| self.bad(format!("cannot be read: {e}")))?;
        let sha: String = sha2::Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        if !self.sha256.is_empty() && self.sha256 != sha {
            return Err(self.bad(format!(
                "the file changed since the scene was resolved: its SHA-256 is {sha}, the \
                 scene's surface.heightmap_sha256 is {}",
                self.sha256
            )));
        }
        let raw = parse_bytes(path, &bytes)?;
        drop(bytes);
        let (dx, dy, from_file_xy) = match (raw.pixel_size_m, self.pixel_size) {
            (Some((dx, dy)), None) => (dx, dy, true),
            (Some((dx, _)), Some(v)) => {
                return Err(Error::field(
                    "surface.pixel_size",
                    v,
                    format!(
                        "not with a map that carries its own pixel size ({} has {dx:e} m per \
                         pixel): remove surface.pixel_size",
                        path.display()
                    ),
                ));
            }
            (None, Some(v)) => (v, v, false),
            (None, None) => {
                return Err(Error::field(
                    "surface.pixel_size",
                    "(missing)",
                    format!(
                        "required: {} carries no pixel size; give the lateral pitch, in the \
                         length unit of the heights (after surface.z_scale)",
                        path.display()
                    ),
                ));
            }
        };
        let factor = match (raw.z_to_m, self.z_scale, raw.format) {
            (Some(_), Some(v), _) => {
                return Err(Error::field(
                    "surface.z_scale",
                    v,
                    format!(
                        "not with a map that carries its own height unit ({}): remove \
                         surface.z_scale",
                        path.display()
                    ),
                ));
            }
            (Some(f), None, _) => f,
            (None, Some(v), _) => v,
            (None, None, MapFormat::Png) => {
                return Err(Error::field(
                    "surface.z_scale",
                    "(missing)",
                    format!(
                        "required for a 16-bit PNG map ({}): the height of one grey level, in \
                         the length unit of surface.pixel_size",
                        path.display()
                    ),
                ));
            }
            (None, None, _) => 1.0,
        };
        let scale_from = if from_file_xy { "file" } else { "scene" };
        let z: Vec<f64> = raw.z.iter().map(|v| v * factor).collect();
        if z.iter().any(|v| v.is_infinite()) {
            return Err(self.bad(format!(
                "heights overflow when scaled by {factor:e} (surface.z_scale)"
            )));
        }
        let mut grid = Grid::new(raw.nx, raw.ny, dx, dy, z).map_err(|m| self.bad(m))?;
        let (nan, first) = measured::nan_pixels(&grid.z, grid.nx);
        let nan_filled = if nan > 0 {
            if !self.fill_nan {
                let (i, j) = first.unwrap_or((0, 0));
                return Err(self.bad(format!(
                    "{nan} of its {} pixels are NaN (missing), the first at column {i}, row {j}; \
                     set surface.fill_nan = true to fill them from their neighbours",
                    grid.nx * grid.ny
                )));
            }
            measured::fill_nan(&mut grid).map_err(|m| self.bad(m))?
        } else {
            0
        };
        let removed = measured::detrend(&mut grid, self.detrend);
        let stats = measured::stats(&grid);
        let plausible = |a: f64| a.is_finite() && a > 0.0 && a <= MAX_MAP_ALPHA;
        if !(plausible(stats.alpha_x) && plausible(stats.alpha_y)) {
            return Err(self.bad(format!(
                "its slopes give alpha_x = {:.4e}, alpha_y = {:.4e} with a pixel size of \
                 {dx:e} × {dy:e} and heights scaled by {factor:e}; a surface needs each in \
                 (0, {MAX_MAP_ALPHA}]: check the pixel size and the height scale \
                 (surface.pixel_size, surface.z_scale){}",
                stats.alpha_x,
                stats.alpha_y,
                if scale_from == "file" {
                    ", here from the file"
                } else {
                    ""
                }
            )));
        }
        let (nx, ny) = (grid.nx, grid.ny);
        let (w, h) = match self.periodize {
            Periodize::Spectrum => {
                let s = (nx as f64 * dx).min(ny as f64 * dy);
                (s, s)
            }
            Periodize::Periodic => measured::period(&grid, Wrap::Periodic),
            Periodize::Mirror => measured::period(&grid, Wrap::Mirror),
        };
        if (w / h - 1.0).abs() > 1e-6 {
            return Err(Error::field(
                "surface.periodize",
                format!("{:?}", self.periodize.name()),
                format!(
                    "\"spectrum\" for this map: traced as {:?} it makes a {w:e} × {h:e} tile, \
                     and the torus is square (crop the map to a square to trace its points)",
                    self.periodize.name()
                ),
            ));
        }
        let tile = w;
        let modes = match self.periodize {
            Periodize::Spectrum => measured::periodogram(&grid, tile).modes,
            _ => Vec::new(),
        };
        let seam_step_ratio = seam_ratio(&grid);
        let report = MapReport {
            file: path.display().to_string(),
            sha256: sha,
            format: raw.format.name().to_owned(),
            nx,
            ny,
            pixel_size: [dx, dy],
            scale_from: scale_from.to_owned(),
            periodize: self.periodize,
            tile,
            nan_filled,
            detrend: self.detrend,
            detrend_coefficients: removed.coefficients.clone(),
            tilt: [removed.tilt_x, removed.tilt_y],
            tilt_deg: removed.tilt_deg,
            removed_rms: removed.rms_removed,
            alpha_x: stats.alpha_x,
            alpha_y: stats.alpha_y,
            alpha: stats.alpha,
            height_rms: stats.height_rms,
            correlation_length: stats.correlation_length,
            correlation_length_x: stats.correlation_length_x,
            correlation_length_y: stats.correlation_length_y,
            principal_axis_deg: stats.principal_axis_deg,
            seam_step_ratio,
            spectrum_modes: modes.len(),
        };
        // Torus units: lengths and heights over the tile; slopes unchanged.
        for v in &mut grid.z {
            *v /= tile;
        }
        grid.dx /= tile;
        grid.dy /= tile;
        let stats = MapStats {
            height_rms: stats.height_rms / tile,
            correlation_length: stats.correlation_length.map(|l| l / tile),
            correlation_length_x: stats.correlation_length_x.map(|l| l / tile),
            correlation_length_y: stats.correlation_length_y.map(|l| l / tile),
            ..stats
        };
        Ok(Prepared {
            grid,
            stats,
            modes,
            report,
        })
    }

    /// The wrap of a traced mode (`None` for `spectrum`).
    pub fn wrap(&self) -> Option<Wrap> {
        match self.periodize {
            Periodize::Spectrum => None,
            Periodize::Periodic => Some(Wrap::Periodic),
            Periodize::Mirror => Some(Wrap::Mirror),
        }
    }
}

/// The spectrum-mode modes a mesh of `points` points keeps: |k| ≤ √points /
/// [`POINTS_PER_SHORTEST_WAVE`] (at least 1).
pub fn modes_for_mesh(modes: &[(i32, i32, f64)], points: usize) -> Vec<(i32, i32, f64)> {
    let k = ((points as f64).sqrt() / POINTS_PER_SHORTEST_WAVE).max(1.0);
    modes
        .iter()
        .copied()
        .filter(|&(mx, my, _)| ((mx as f64).powi(2) + (my as f64).powi(2)) <= k * k)
        .collect()
}

/// The field of `spec`'s heightmap for realization seed `seed`.
pub fn field(spec: &SurfaceSpec, map: &HeightmapSpec, seed: u64) -> Result<Heightfield> {
    let p = map.prepared()?;
    match map.wrap() {
        None => {
            let modes = modes_for_mesh(&p.modes, spec.points);
            Heightfield::from_power(spec, seed, &modes).map_err(|_| {
                map.bad(
                    "its power spectrum has no wave along one axis within the mesh's band: \
                     the map is too smooth along it for periodize = \"spectrum\" at these \
                     surface.points",
                )
            })
        }
        Some(wrap) => Ok(Heightfield::sampled(p.grid.clone(), wrap, &p.stats)),
    }
}

/// RMS of the steps across the map's wrap (last column to first, last row to first) over the
/// RMS of the steps between neighbouring pixels inside it.
fn seam_ratio(g: &Grid) -> f64 {
    let (nx, ny) = (g.nx, g.ny);
    let at = |i: usize, j: usize| g.z[j * nx + i];
    let (mut seam, mut ns, mut inner, mut ni) = (0.0, 0.0, 0.0, 0.0);
    for j in 0..ny {
        for i in 0..nx {
            let (r, u) = ((i + 1) % nx, (j + 1) % ny);
            let dxs = (at(r, j) - at(i, j)).powi(2);
            let dys = (at(i, u) - at(i, j)).powi(2);
            if i + 1 == nx {
                seam += dxs;
                ns += 1.0;
            } else {
                inner += dxs;
                ni += 1.0;
            }
            if j + 1 == ny {
                seam += dys;
                ns += 1.0;
            } else {
                inner += dys;
                ni += 1.0;
            }
        }
    }
    if inner == 0.0 {
        return 0.0;
    }
    ((seam / ns) / (inner / ni)).sqrt()
}

/// Resolves a scene's `surface.heightmap` against the scene file's directory (`base`), made
/// absolute against the working directory.
pub fn resolve_path(name: &str, base: Option<&Path>) -> PathBuf {
    let p = Path::new(name);
    let joined = match base {
        Some(b) if p.is_relative() => b.join(p),
        _ => p.to_path_buf(),
    };
    std::path::absolute(&joined).unwrap_or(joined)
}
