//! Exactly periodic Gaussian random heightfields on the unit torus.
//!
//! The field is a finite sum of Fourier modes with integer wave vectors k = (kx, ky):
//! h(x) = Σ Re(C_k e^{2πi k·x}) over a half plane of k, so it is periodic by construction and is
//! evaluated exactly (no interpolation) at any point. The coefficients are complex Gaussian with
//! variance ∝ S(k) = exp(−π²(ℓx² kx² + ℓy² ky²)), the spectrum of the Gaussian autocorrelation
//! exp(−x²/ℓx² − y²/ℓy²). Modes with π²(ℓx²kx² + ℓy²ky²) > 18 (S < 1.5e-8) are dropped.
//!
//! Normalisation is exact for the realisation, not only in expectation: since distinct modes are
//! orthogonal on the torus, ⟨(∂h/∂x)²⟩ = Σ |C_k|² (2π kx)² / 2 exactly, and the coefficients are
//! scaled so that √2·RMS(∂h/∂x) = αx and √2·RMS(∂h/∂y) = αy hold for the continuous field.
//! (The ratio is matched by tilting the spectrum by exp(β(kx² − ky²)), with β found by bisection;
//! β corrects the sampling noise of the realised spectrum and, along an axis with only |k| ≤ 2
//! within the cut, the difference between the lattice sum and the continuous spectrum.)
//!
//! For an anisotropic request the correlation lengths are ℓx = ℓ√(αy/αx), ℓy = ℓ√(αx/αy), so
//! that √(ℓx ℓy) = ℓ and one height variance σ² gives both slopes (α = 2σ/ℓ per axis). The tile
//! is one unit wide, so an axis whose correlation length is long against it has few modes: scenes
//! accept at most 0.5 along each axis ([`MAX_CORRELATION_LENGTH`] explains why),
//! and an axis with no mode at all (ℓ > √18/π) is an error here, not a NaN.

pub mod heightmap;
pub mod mapfile;
pub mod measured;
pub mod points;

/// The height spectrum of the random field: which Fourier modes it has and their amplitudes.
/// Every kind gives a Gaussian random field (so Gaussian slopes, the Beckmann NDF in
/// expectation); they differ in how height correlates over distance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "spectrum")]
pub enum Spectrum {
    /// Autocorrelation exp(−r²/ℓ²): S(k) ∝ exp(−π²ℓ²k²), cut where it falls below 1.5e-8.
    Gaussian,
    /// Autocorrelation exp(−r/ℓ): S(k) ∝ (1 + 4π²ℓ²k²)^(−3/2), the von Kármán spectrum of
    /// Hurst exponent ½. Its slope variance grows without bound with the wave number, so only
    /// wavelengths ≥ `cutoff_length` are kept (|k| ≤ 1/cutoff_length).
    Exponential {
        /// Shortest wavelength kept, torus units.
        cutoff_length: f64,
    },
    /// The von Kármán (self-affine, "fractal") spectrum S(k) ∝ (1 + 4π²ℓ²k²)^(−(H+1)) of Hurst
    /// exponent H ∈ (0, 1): flat below the roll-off 1/(2πℓ), a power law k^(−2(H+1)) above it,
    /// and cut at |k| ≤ 1/`cutoff_length` so that α is finite. H = ½ is the exponential.
    PowerLaw {
        /// Hurst exponent H, in (0, 1).
        hurst: f64,
        /// Shortest wavelength kept, torus units.
        cutoff_length: f64,
    },
}

impl Spectrum {
    /// Whether the mode of wave vector k (k² = kx² + ky²) with scaled squared wave number
    /// q² = ℓx²kx² + ℓy²ky² is kept.
    fn keeps(&self, q2: f64, k2: f64) -> bool {
        match *self {
            Spectrum::Gaussian => PI * PI * q2 <= SPECTRAL_CUT,
            Spectrum::Exponential { cutoff_length } | Spectrum::PowerLaw { cutoff_length, .. } => {
                k2 * cutoff_length * cutoff_length <= 1.0
            }
        }
    }

    /// The amplitude √S of a kept mode of scaled squared wave number q², relative to k = 0.
    fn amplitude(&self, q2: f64) -> f64 {
        match *self {
            Spectrum::Gaussian => (-PI * PI * q2 / 2.0).exp(),
            Spectrum::Exponential { .. } => (1.0 + 4.0 * PI * PI * q2).powf(-0.75),
            Spectrum::PowerLaw { hurst, .. } => {
                (1.0 + 4.0 * PI * PI * q2).powf(-(hurst + 1.0) / 2.0)
            }
        }
    }

    /// Largest |kx| and |ky| a kept mode can have, for correlation lengths (ℓu, ℓv) along the
    /// axes u = (c, s), v = (−s, c).
    fn k_max(&self, lx: f64, ly: f64, (c, s): (f64, f64)) -> (i32, i32) {
        match *self {
            Spectrum::Gaussian if s == 0.0 => (
                ((SPECTRAL_CUT.sqrt() / (PI * lx)).floor() as i32).max(1),
                ((SPECTRAL_CUT.sqrt() / (PI * ly)).floor() as i32).max(1),
            ),
            Spectrum::Gaussian => {
                // The bounding box of the rotated ellipse π²(ℓu² ku² + ℓv² kv²) ≤ cut.
                let r = SPECTRAL_CUT.sqrt() / PI;
                let (ex, ey) = (r / lx, r / ly);
                (
                    ((c * ex).hypot(s * ey).floor() as i32).max(1),
                    ((s * ex).hypot(c * ey).floor() as i32).max(1),
                )
            }
            Spectrum::Exponential { cutoff_length } | Spectrum::PowerLaw { cutoff_length, .. } => {
                let k = ((1.0 / cutoff_length).floor() as i32).max(1);
                (k, k)
            }
        }
    }
}

/// Approximate number of Fourier modes of a heightfield (see `surface`): for the Gaussian
/// spectrum the half ellipse π²(ℓx²kx² + ℓy²ky²) ≤ 18 of integer wave vectors, for the others
/// the half disk |k| ≤ 1/cutoff_length.
pub fn spectral_modes(
    alpha_x: f64,
    alpha_y: f64,
    correlation_length: f64,
    spectrum: Spectrum,
) -> f64 {
    match spectrum {
        Spectrum::Gaussian => {
            let (lx, ly) = axis_lengths(alpha_x, alpha_y, correlation_length);
            let r = 18f64.sqrt() / std::f64::consts::PI;
            std::f64::consts::FRAC_PI_2 * (r / lx).max(1.0) * (r / ly).max(1.0)
        }
        Spectrum::Exponential { cutoff_length } | Spectrum::PowerLaw { cutoff_length, .. } => {
            std::f64::consts::FRAC_PI_2 * (1.0 / cutoff_length).max(1.0).powi(2)
        }
    }
}

/// Largest accepted `surface.correlation_length`, in torus units; for an anisotropic surface,
/// the largest accepted correlation length along either axis (see
/// [`crate::scene::axis_correlation_lengths`]).
///
/// The tile is one unit wide, so its Fourier modes have integer wave numbers and the Gaussian
/// spectrum exp(−π²ℓ²k²) along an axis of correlation length ℓ is sampled at k = 0, ±1, ±2, …
/// up to the cut |k| ≤ √18/(πℓ) ≈ 1.35/ℓ. At ℓ = 0.5 that leaves |k| ≤ 2; beyond 0.675 only
/// |k| = 1 carries the axis's slope, and beyond 1.35 nothing does (its α could not be made
/// nonzero). How far the lattice sum of the slope variance, Σ k² e^{−π²ℓ²k²}, is from the
/// continuous spectrum's integral is 2 e^{−1/ℓ²}(2/ℓ² − 1) by Poisson summation: 0.06 % at
/// ℓ = 0.3, 4 % at 0.4, 26 % at 0.5, 57 % at 0.6. Up to 0.5 the realised spectrum is tilted to
/// the requested αx/αy (see `surface`), so α is exact; 0.5 is the limit the isotropic surface
/// always had, and it now holds for each axis.
pub const MAX_CORRELATION_LENGTH: f64 = 0.5;

/// The correlation lengths along x and y of a request (αx, αy, ℓ): ℓx = ℓ√(αy/αx) and
/// ℓy = ℓ√(αx/αy), so that √(ℓx ℓy) = ℓ and one height variance gives both slopes.
pub fn axis_lengths(alpha_x: f64, alpha_y: f64, correlation_length: f64) -> (f64, f64) {
    (
        correlation_length * (alpha_y / alpha_x).sqrt(),
        correlation_length * (alpha_x / alpha_y).sqrt(),
    )
}

/// How sample points are laid on the unit torus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Pattern {
    /// Independent uniform points.
    Uniform,
    /// One uniform point per cell of a near-square stratification with exactly `points` cells.
    Jittered,
}

/// The random surface.
///
/// Serialised with the scene file's keys: the spectrum's and `orientation_deg` for a
/// synthesised surface, the map's (`heightmap`, `heightmap_sha256`, …) for a measured one.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceSpec {
    /// Beckmann α along x: √2 × RMS slope ∂h/∂x.
    pub alpha_x: f64,
    /// Beckmann α along y.
    pub alpha_y: f64,
    /// Correlation length ℓ of the autocorrelation (exp(−r²/ℓ²) for the Gaussian spectrum,
    /// see [`Spectrum`] for the others), torus units. For anisotropic surfaces this is the
    /// geometric mean √(ℓx ℓy).
    pub correlation_length: f64,
    /// Number of sample points (vertices before duplicates are merged).
    pub points: usize,
    /// How the sample points are laid out.
    pub pattern: Pattern,
    /// Independent tiles of these statistics simulated and averaged (an ensemble); 1 is a
    /// single tile, whose error bars hold ray noise only.
    pub realizations: usize,
    /// The height spectrum ([`Spectrum::Gaussian`] unless the scene names another); written
    /// flat, as the scene's keys `spectrum`, `cutoff_length` and `hurst`.
    pub spectrum: Spectrum,
    /// Angle of the anisotropy axes, degrees, from +x toward +y: `alpha_x` is the roughness
    /// along u = (cos θ, sin θ) and `alpha_y` along v = (−sin θ, cos θ). 0 leaves them on x
    /// and y.
    pub orientation_deg: f64,
    /// A measured map the surface is made from instead of a synthesised spectrum
    /// (`surface.heightmap`); `alpha_x`, `alpha_y` and `correlation_length` are then the map's.
    pub heightmap: Option<heightmap::HeightmapSpec>,
}

impl Serialize for SurfaceSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Synthesised<'a> {
            alpha_x: f64,
            alpha_y: f64,
            correlation_length: f64,
            points: usize,
            pattern: Pattern,
            realizations: usize,
            #[serde(flatten)]
            spectrum: &'a Spectrum,
            orientation_deg: f64,
        }
        #[derive(Serialize)]
        struct Measured<'a> {
            alpha_x: f64,
            alpha_y: f64,
            correlation_length: f64,
            points: usize,
            pattern: Pattern,
            realizations: usize,
            #[serde(flatten)]
            map: &'a heightmap::HeightmapSpec,
        }
        match &self.heightmap {
            None => Synthesised {
                alpha_x: self.alpha_x,
                alpha_y: self.alpha_y,
                correlation_length: self.correlation_length,
                points: self.points,
                pattern: self.pattern,
                realizations: self.realizations,
                spectrum: &self.spectrum,
                orientation_deg: self.orientation_deg,
            }
            .serialize(s),
            Some(map) => Measured {
                alpha_x: self.alpha_x,
                alpha_y: self.alpha_y,
                correlation_length: self.correlation_length,
                points: self.points,
                pattern: self.pattern,
                realizations: self.realizations,
                map,
            }
            .serialize(s),
        }
    }
}

impl SurfaceSpec {
    /// (cos θ, sin θ) of [`SurfaceSpec::orientation_deg`]; exactly (1, 0) at 0.
    pub fn axes(&self) -> (f64, f64) {
        axes(self.orientation_deg)
    }
}

/// (cos θ, sin θ) of an orientation in degrees; exactly (1, 0) at 0, and exact at multiples
/// of 90° so that a quarter turn maps the wave-vector lattice onto itself.
pub fn axes(orientation_deg: f64) -> (f64, f64) {
    let q = orientation_deg / 90.0;
    if q == q.round() {
        match (q as i64).rem_euclid(4) {
            0 => (1.0, 0.0),
            1 => (0.0, 1.0),
            2 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        }
    } else {
        let (s, c) = orientation_deg.to_radians().sin_cos();
        (c, s)
    }
}

use crate::rng;
use crate::{Error, Result};
use rand::RngExt;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::{FRAC_PI_4, PI};

/// Spectral cut: modes with π²(ℓx²kx² + ℓy²ky²) above this are dropped.
const SPECTRAL_CUT: f64 = 18.0;

/// The bracket of the tilt exponent β searched first (all accepted scenes of earlier versions
/// were solved within it, and are solved the same way, bit for bit).
const TILT_BRACKET: f64 = 20.0;

/// The tilt β with Σ w kx² / Σ w ky² = `target` for the weights
/// w = p·e^{2β(kx² − ky²)/`scale_k` − shift} of the modes `flat` = (kx², ky², p), and the common
/// factor `shift` (0 within [`TILT_BRACKET`], where nothing can overflow; else the largest
/// exponent). `None` when no tilt can reach the target: no mode with kx ≠ 0, or none with
/// ky ≠ 0.
///
/// The ratio runs from 0 (β → −∞: the weight gathers on the modes of largest ky² − kx², which
/// have kx = 0) to ∞ (β → +∞: largest kx² − ky², ky = 0), so a root exists whenever both axes
/// have a mode. It is searched in [−20, 20] first; where the realised spectrum is that far off
/// the ratio (an axis with only |k| ≤ 2 within the cut, whose lattice sum differs from the
/// continuous spectrum's integral), the bracket is doubled until it holds the root.
fn tilt(flat: &[(f64, f64, f64)], target: f64, scale_k: f64) -> Option<(f64, f64)> {
    let has_x = flat.iter().any(|&(kx2, _, p)| kx2 > 0.0 && p > 0.0);
    let has_y = flat.iter().any(|&(_, ky2, p)| ky2 > 0.0 && p > 0.0);
    if !(has_x && has_y && target.is_finite() && target > 0.0) {
        return None;
    }
    let shift_at = |beta: f64| {
        if beta.abs() <= TILT_BRACKET {
            0.0
        } else {
            flat.iter()
                .filter(|&&(_, _, p)| p > 0.0)
                .map(|&(kx2, ky2, _)| 2.0 * beta * (kx2 - ky2) / scale_k)
                .fold(f64::NEG_INFINITY, f64::max)
        }
    };
    let ratio = |beta: f64, shift: f64| {
        let (mut sx, mut sy) = (0.0, 0.0);
        for &(kx2, ky2, p) in flat {
            let w = p * (2.0 * beta * (kx2 - ky2) / scale_k - shift).exp();
            sx += w * kx2;
            sy += w * ky2;
        }
        sx / sy
    };
    // Ratio at the ends of the bracket; a ratio of 0/0 or ∞ still orders correctly against
    // the target except NaN, which cannot arise with the shift (the top weight is 1).
    let mut bound = TILT_BRACKET;
    while !(ratio(-bound, shift_at(-bound)) < target && ratio(bound, shift_at(bound)) >= target) {
        bound *= 2.0;
        if bound > 1e12 {
            return None;
        }
    }
    let (mut lo, mut hi) = (-bound, bound);
    for _ in 0..200 + 2 * (bound / TILT_BRACKET).log2() as usize {
        let mid = 0.5 * (lo + hi);
        if ratio(mid, shift_at(mid)) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let beta = 0.5 * (lo + hi);
    Some((beta, shift_at(beta)))
}

/// A periodic Gaussian random heightfield.
#[derive(Debug, Clone)]
pub struct Heightfield {
    kx_max: i32,
    /// For each ky in 0..=ky_max, the range of `kx`/`c` entries with that ky.
    row_start: Vec<usize>,
    kx: Vec<i32>,
    c_re: Vec<f64>,
    c_im: Vec<f64>,
    alpha_x: f64,
    alpha_y: f64,
    /// 2⟨∂h/∂u ∂h/∂v⟩ (see [`Heightfield::alpha_cross`]).
    cross: f64,
    /// See [`Heightfield::axis_sigma_deg`].
    axis_sigma_deg: f64,
    /// (cos θ, sin θ) of the anisotropy axes.
    axes: (f64, f64),
    sigma: f64,
    /// A measured map traced as it is (no modes then): heights by bilinear interpolation.
    map: Option<std::sync::Arc<(measured::Grid, measured::Wrap)>>,
}

/// The angle, degrees from +x, of the axis u of a slope covariance given in the frame (u, v) =
/// ((c, s), (−s, c)) as (α_u², α_v², 2⟨∂u ∂v⟩), after rotating u by the off-diagonal term onto
/// its principal axis: θ + ½·atan(2·cross/(α_u² − α_v²)), the eigenvector within 45° of u (for α_u < α_v the principal axis of larger variance is the image of v, and u is
/// the one 90° from it). `None` when the covariance is isotropic (no axes).
pub fn principal_axis_deg(au2: f64, av2: f64, cross: f64, (c, s): (f64, f64)) -> Option<f64> {
    let diff = au2 - av2;
    if diff.abs() <= 1e-12 * (au2 + av2) && cross.abs() <= 1e-12 * (au2 + av2) {
        return None;
    }
    // tan 2δ = 2·cross/(a − b) for either eigenvector; ½·atan gives the one within 45° of u.
    let delta = if diff == 0.0 {
        FRAC_PI_4.copysign(cross)
    } else {
        0.5 * (2.0 * cross / diff).atan()
    };
    Some(s.atan2(c).to_degrees() + delta.to_degrees())
}

/// One standard normal deviate (Box–Muller; the generator is a deterministic stream).
fn normal(r: &mut impl rand::Rng) -> f64 {
    let u1: f64 = 1.0 - r.random::<f64>(); // (0, 1]
    let u2: f64 = r.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

impl Heightfield {
    /// Synthesises the field of `spec` from `seed`.
    ///
    /// Fails with [`Error::InvalidField`] (naming `surface.correlation_length`) when one axis has
    /// no Fourier mode within the spectral cut, so that its slope cannot be made nonzero: a
    /// correlation length along an axis (see [`axis_lengths`]) of more than √18/π ≈ 1.35 tile
    /// widths. Scene validation rejects far less than that (each axis at most
    /// [`MAX_CORRELATION_LENGTH`]), so this only guards specs built in code.
    pub fn gaussian(spec: &SurfaceSpec, seed: u64) -> Result<Self> {
        let (ax, ay) = (spec.alpha_x, spec.alpha_y);
        let l = spec.correlation_length;
        let (lx, ly) = axis_lengths(ax, ay, l);
        let spectrum = spec.spectrum;
        let (c, s) = spec.axes();
        // A wave vector's components along the anisotropy axes u = (c, s), v = (−s, c);
        // exactly (kx, ky) when the axes are x and y.
        let along = |kx: f64, ky: f64| (kx * c + ky * s, ky * c - kx * s);
        let (kx_max, ky_max) = spectrum.k_max(lx, ly, (c, s));
        let amplitude = |kx: i32, ky: i32| {
            let (ku, kv) = along(kx as f64, ky as f64);
            let q2 = (lx * ku).powi(2) + (ly * kv).powi(2);
            let k2 = (kx as f64).powi(2) + (ky as f64).powi(2);
            spectrum.keeps(q2, k2).then(|| spectrum.amplitude(q2))
        };
        Self::synthesise(spec, seed, (kx_max, ky_max), amplitude)
    }

    /// A field with the power spectrum of a measured map: wave vectors (mx, my) of the half
    /// plane with their power (any positive scale), each mode's coefficient a complex Gaussian
    /// of that variance drawn from `seed` as [`Heightfield::gaussian`] draws them, and the
    /// result tilted and scaled to exactly (αx, αy) of `spec` along x and y.
    pub fn from_power(spec: &SurfaceSpec, seed: u64, modes: &[(i32, i32, f64)]) -> Result<Self> {
        let kx_max = modes.iter().map(|m| m.0.abs()).max().unwrap_or(1).max(1);
        let ky_max = modes.iter().map(|m| m.1).max().unwrap_or(1).max(1);
        let width = 2 * kx_max as usize + 1;
        let mut table = vec![0.0; width * (ky_max as usize + 1)];
        for &(mx, my, p) in modes {
            if my >= 0 && p > 0.0 && p.is_finite() {
                table[my as usize * width + (mx + kx_max) as usize] = p;
            }
        }
        let amplitude = |kx: i32, ky: i32| {
            let p = table[ky as usize * width + (kx + kx_max) as usize];
            (p > 0.0).then(|| p.sqrt())
        };
        Self::synthesise(spec, seed, (kx_max, ky_max), amplitude)
    }

    /// The common synthesis: complex Gaussian coefficients of amplitude `amplitude(kx, ky)` (None
    /// drops the mode) over |kx| ≤ kx_max, 0 ≤ ky ≤ ky_max, tilted to spec's αx/αy and scaled.
    fn synthesise(
        spec: &SurfaceSpec,
        seed: u64,
        (kx_max, ky_max): (i32, i32),
        amplitude: impl Fn(i32, i32) -> Option<f64>,
    ) -> Result<Self> {
        let (ax, ay) = (spec.alpha_x, spec.alpha_y);
        let l = spec.correlation_length;
        let (lx, ly) = axis_lengths(ax, ay, l);
        let (c, s) = spec.axes();
        let along = |kx: f64, ky: f64| (kx * c + ky * s, ky * c - kx * s);
        let mut rows: Vec<Vec<(i32, f64, f64)>> = vec![Vec::new(); ky_max as usize + 1];
        for ky in 0..=ky_max {
            // One stream per row keeps the realisation independent of the order of evaluation.
            let mut r = rng::stream(seed, rng::tag::SPECTRUM, &[ky as u64]);
            for kx in -kx_max..=kx_max {
                // Half plane: ky > 0, or ky == 0 and kx > 0. Draws are made for every kx so the
                // stream position does not depend on the cut.
                let (g1, g2) = (normal(&mut r), normal(&mut r));
                let in_half = ky > 0 || kx > 0;
                if !in_half {
                    continue;
                }
                let Some(s) = amplitude(kx, ky) else {
                    continue;
                };
                rows[ky as usize].push((kx, s * g1, s * g2));
            }
        }
        // Tilt to match the requested anisotropy exactly, then scale.
        let flat: Vec<(f64, f64, f64)> = rows
            .iter()
            .enumerate()
            .flat_map(|(ky, row)| {
                row.iter().map(move |&(kx, re, im)| {
                    let (ku, kv) = along(kx as f64, ky as f64);
                    (ku.powi(2), kv.powi(2), re * re + im * im)
                })
            })
            .collect();
        let scale_k = (kx_max.max(ky_max) as f64).powi(2);
        let (beta, shift) = tilt(&flat, (ax / ay).powi(2), scale_k).ok_or_else(|| {
            let (lmax, axis) = if lx >= ly { (lx, "x") } else { (ly, "y") };
            Error::field(
                "surface.correlation_length",
                l,
                format!(
                    "a length that leaves Fourier modes along both axes: with alpha_x = {ax} and \
                     alpha_y = {ay} the correlation length along {axis} is {lmax:.4} torus \
                     units, longer than the tile can hold (scenes accept at most {} along \
                     each axis)",
                    MAX_CORRELATION_LENGTH
                ),
            )
        })?;
        // Σ w kx² with the tilt, relative to the common factor e^{shift}.
        let mut sx = 0.0;
        for &(kx2, ky2, p) in &flat {
            sx += p * (2.0 * beta * (kx2 - ky2) / scale_k - shift).exp() * kx2;
        }
        // α_x² = Σ |C|² 4π² kx²  ⇒  scale² = αx² / (4π² Σ w kx²).
        let scale = ax / (2.0 * PI * sx.sqrt());
        let mut row_start = Vec::with_capacity(rows.len() + 1);
        let (mut kxs, mut c_re, mut c_im) = (Vec::new(), Vec::new(), Vec::new());
        let mut var = 0.0;
        for (ky, row) in rows.iter().enumerate() {
            row_start.push(kxs.len());
            for &(kx, re, im) in row {
                let (ku, kv) = along(kx as f64, ky as f64);
                let e = beta * (ku.powi(2) - kv.powi(2)) / scale_k;
                let f = scale * (e - shift / 2.0).exp();
                kxs.push(kx);
                c_re.push(re * f);
                c_im.push(im * f);
                var += (re * re + im * im) * f * f / 2.0;
            }
        }
        row_start.push(kxs.len());
        let mut hf = Self {
            kx_max,
            row_start,
            kx: kxs,
            c_re,
            c_im,
            alpha_x: 0.0,
            alpha_y: 0.0,
            cross: 0.0,
            axis_sigma_deg: f64::INFINITY,
            axes: (c, s),
            sigma: var.sqrt(),
            map: None,
        };
        let m = crate::numeric::pow2_scale(
            hf.c_re
                .iter()
                .chain(&hf.c_im)
                .fold(0.0_f64, |a, c| a.max(c.abs())),
        );
        hf.field_alphas(m);
        if m != 1.0 {
            // The squares of coefficients this small (α ≲ 1e-150) or large underflow or
            // overflow: the RMS height from the scaled coefficients instead.
            let v: f64 = hf
                .c_re
                .iter()
                .zip(&hf.c_im)
                .map(|(re, im)| ((re * m).powi(2) + (im * m).powi(2)) / 2.0)
                .sum();
            hf.sigma = v.sqrt() / m;
        }
        Ok(hf)
    }

    /// Exact (αx, αy) of the continuous field from its coefficients, each multiplied by the
    /// power of two `m` (so that their squares neither underflow nor overflow; 1 for any
    /// ordinary surface, where the result is bit for bit the unscaled one).
    ///
    /// The slopes are taken along the anisotropy axes u, v, and the cross moment
    /// 2⟨∂h/∂u ∂h/∂v⟩ = 4π² Σ |C|² ku kv is stored beside them (0 in expectation; nonzero in a
    /// realisation, whose modes have random powers).
    fn field_alphas(&mut self, m: f64) {
        let (c, s) = self.axes;
        let (mut su, mut sv, mut suv) = (0.0, 0.0, 0.0);
        for ky in 0..self.row_start.len() - 1 {
            for i in self.row_start[ky]..self.row_start[ky + 1] {
                let p = (self.c_re[i] * m).powi(2) + (self.c_im[i] * m).powi(2);
                let (kx, kyf) = (self.kx[i] as f64, ky as f64);
                let (ku, kv) = (kx * c + kyf * s, kyf * c - kx * s);
                su += p * ku.powi(2);
                sv += p * kv.powi(2);
                suv += p * ku * kv;
            }
        }
        self.alpha_x = 2.0 * PI * su.sqrt() / m;
        self.alpha_y = 2.0 * PI * sv.sqrt() / m;
        self.cross = 4.0 * PI * PI * suv / (m * m);
        // The cross sum Σ p ku kv has mean 0 and, each mode's power p being exponentially
        // distributed about its spectrum S (E p² = 2S², so S² ≈ p²/2), variance Σ S² ku² kv²;
        // the axis turns by δ ≈ cross/(α_u² − α_v²), whose standard deviation this is.
        let mut var = 0.0;
        for ky in 0..self.row_start.len() - 1 {
            for i in self.row_start[ky]..self.row_start[ky + 1] {
                let p = (self.c_re[i] * m).powi(2) + (self.c_im[i] * m).powi(2);
                let (kx, kyf) = (self.kx[i] as f64, ky as f64);
                let (ku, kv) = (kx * c + kyf * s, kyf * c - kx * s);
                var += 0.5 * (p * ku * kv).powi(2);
            }
        }
        self.axis_sigma_deg = (var.sqrt() / (su - sv).abs()).to_degrees();
    }

    /// Standard deviation, degrees, of the realised principal slope axis about the requested
    /// one over realisations of this spectrum (from the cross moment's variance over the
    /// modes); infinite for an isotropic field.
    pub fn axis_sigma_deg(&self) -> f64 {
        self.axis_sigma_deg
    }

    /// 2⟨∂h/∂u ∂h/∂v⟩ of the continuous field along its anisotropy axes (u, v), the off-diagonal
    /// of the slope covariance in the units of α².
    pub fn alpha_cross(&self) -> f64 {
        self.cross
    }

    /// The axis of largest slope variance of the continuous field, degrees from +x, reduced to
    /// within 90° of the requested orientation: where `alpha_x` > `alpha_y` it is u rotated by
    /// the realisation's small cross term, and where `alpha_x` < `alpha_y` v is that axis, so
    /// the angle of u is returned (the one 90° from it). `None` for an isotropic field.
    pub fn principal_axis_deg(&self) -> Option<f64> {
        principal_axis_deg(
            self.alpha_x.powi(2),
            self.alpha_y.powi(2),
            self.cross,
            self.axes,
        )
    }

    /// A measured map on the unit torus, traced as it is: `grid` in torus units (its period
    /// under `wrap` is 1 × 1), heights by bilinear interpolation between its pixels. `stats`
    /// gives the α's, cross moment and RMS height reported for it.
    pub fn sampled(grid: measured::Grid, wrap: measured::Wrap, stats: &measured::MapStats) -> Self {
        Self {
            kx_max: 0,
            row_start: vec![0],
            kx: Vec::new(),
            c_re: Vec::new(),
            c_im: Vec::new(),
            alpha_x: stats.alpha_x,
            alpha_y: stats.alpha_y,
            // 2⟨∂h/∂x ∂h/∂y⟩, in the units of α² = 2⟨(∂h/∂x)²⟩.
            cross: 2.0 * stats.slope_covariance_xy,
            axis_sigma_deg: f64::INFINITY,
            axes: (1.0, 0.0),
            sigma: stats.height_rms,
            map: Some(std::sync::Arc::new((grid, wrap))),
        }
    }

    /// Number of Fourier modes.
    pub fn modes(&self) -> usize {
        self.kx.len()
    }

    /// √2·RMS slope along x of the continuous field.
    pub fn alpha_x(&self) -> f64 {
        self.alpha_x
    }

    /// √2·RMS slope along y of the continuous field.
    pub fn alpha_y(&self) -> f64 {
        self.alpha_y
    }

    /// RMS height of the continuous field.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Height and gradient (h, ∂h/∂x, ∂h/∂y) at (x, y).
    pub fn eval(&self, x: f64, y: f64) -> (f64, f64, f64) {
        if let Some(m) = &self.map {
            // Central differences of the interpolant, one tenth of a pixel wide.
            let (hx, hy) = (m.0.dx / 10.0, m.0.dy / 10.0);
            let f = |x: f64, y: f64| measured::sample(&m.0, m.1, x, y);
            return (
                f(x, y),
                (f(x + hx, y) - f(x - hx, y)) / (2.0 * hx),
                (f(x, y + hy) - f(x, y - hy)) / (2.0 * hy),
            );
        }
        let n = self.kx_max as usize;
        // ex[n + k] = e^{2πi k x} for k in −n..=n, by recurrence from e^{2πi x}.
        let mut ex = vec![(0.0, 0.0); 2 * n + 1];
        let (s, c) = (2.0 * PI * x).sin_cos();
        ex[n] = (1.0, 0.0);
        for k in 1..=n {
            let (pr, pi) = ex[n + k - 1];
            let v = (pr * c - pi * s, pr * s + pi * c);
            ex[n + k] = v;
            ex[n - k] = (v.0, -v.1);
        }
        let (sy, cy) = (2.0 * PI * y).sin_cos();
        let (mut eyr, mut eyi) = (1.0, 0.0);
        let (mut h, mut gx, mut gy) = (0.0, 0.0, 0.0);
        for ky in 0..self.row_start.len() - 1 {
            // Row sums: Σ C e^{2πi kx x} and Σ C kx e^{2πi kx x}.
            let (mut ar, mut ai, mut br, mut bi) = (0.0, 0.0, 0.0, 0.0);
            for i in self.row_start[ky]..self.row_start[ky + 1] {
                let (er, ei) = ex[(self.kx[i] + self.kx_max) as usize];
                let (cr, ci) = (self.c_re[i], self.c_im[i]);
                let (pr, pi) = (cr * er - ci * ei, cr * ei + ci * er);
                ar += pr;
                ai += pi;
                let k = self.kx[i] as f64;
                br += k * pr;
                bi += k * pi;
            }
            // Multiply by e^{2πi ky y}; h = Re, ∂/∂x = Re(2πi kx ·) = −2π Im, same for y.
            let (zr, zi) = (ar * eyr - ai * eyi, ar * eyi + ai * eyr);
            let wi = br * eyi + bi * eyr;
            h += zr;
            gx -= 2.0 * PI * wi;
            gy -= 2.0 * PI * ky as f64 * zi;
            let t = eyr * cy - eyi * sy;
            eyi = eyr * sy + eyi * cy;
            eyr = t;
        }
        (h, gx, gy)
    }

    /// Height at (x, y).
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let mut scratch = Vec::new();
        self.height_with(x, y, &mut scratch)
    }

    /// Height at (x, y) using `scratch` for the table of e^{2πi kx x} (no allocation once it
    /// has grown). The row sums run over contiguous kx ranges in four independent lanes, which
    /// the compiler vectorises; the result differs from [`Heightfield::eval`] only by rounding.
    pub fn height_with(&self, x: f64, y: f64, scratch: &mut Vec<f64>) -> f64 {
        if let Some(m) = &self.map {
            return measured::sample(&m.0, m.1, x, y);
        }
        let n = self.kx_max as usize;
        let len = 2 * n + 1;
        scratch.clear();
        scratch.resize(2 * len, 0.0);
        let (er, ei) = scratch.split_at_mut(len);
        let (s, c) = (2.0 * PI * x).sin_cos();
        er[n] = 1.0;
        for k in 1..=n {
            let (pr, pi) = (er[n + k - 1], ei[n + k - 1]);
            let (vr, vi) = (pr * c - pi * s, pr * s + pi * c);
            er[n + k] = vr;
            ei[n + k] = vi;
            er[n - k] = vr;
            ei[n - k] = -vi;
        }
        let (sy, cy) = (2.0 * PI * y).sin_cos();
        let (mut eyr, mut eyi) = (1.0, 0.0);
        let mut h = 0.0;
        for ky in 0..self.row_start.len() - 1 {
            let (a, b) = (self.row_start[ky], self.row_start[ky + 1]);
            if b > a {
                let off = (self.kx[a] + self.kx_max) as usize;
                let (cr, ci) = (&self.c_re[a..b], &self.c_im[a..b]);
                let (xr, xi) = (&er[off..off + (b - a)], &ei[off..off + (b - a)]);
                let (mut sr, mut si) = ([0.0f64; 4], [0.0f64; 4]);
                let m = (b - a) / 4 * 4;
                for j in (0..m).step_by(4) {
                    for l in 0..4 {
                        sr[l] += cr[j + l] * xr[j + l] - ci[j + l] * xi[j + l];
                        si[l] += cr[j + l] * xi[j + l] + ci[j + l] * xr[j + l];
                    }
                }
                let (mut ar, mut ai) =
                    (sr[0] + sr[1] + sr[2] + sr[3], si[0] + si[1] + si[2] + si[3]);
                for j in m..b - a {
                    ar += cr[j] * xr[j] - ci[j] * xi[j];
                    ai += cr[j] * xi[j] + ci[j] * xr[j];
                }
                h += ar * eyr - ai * eyi;
            }
            let t = eyr * cy - eyi * sy;
            eyi = eyr * sy + eyi * cy;
            eyr = t;
        }
        h
    }

    /// Heights at many points, in parallel (deterministic: each point is independent).
    pub fn heights(&self, pts: &[[f64; 2]]) -> Vec<f64> {
        let mut out = vec![0.0; pts.len()];
        out.par_chunks_mut(1024)
            .zip(pts.par_chunks(1024))
            .for_each(|(o, p)| {
                let mut scratch = Vec::new();
                for (h, q) in o.iter_mut().zip(p) {
                    *h = self.height_with(q[0], q[1], &mut scratch);
                }
            });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Pattern;

    fn spec(ax: f64, ay: f64, l: f64) -> SurfaceSpec {
        SurfaceSpec {
            alpha_x: ax,
            alpha_y: ay,
            correlation_length: l,
            points: 0,
            pattern: Pattern::Uniform,
            realizations: 1,
            spectrum: Spectrum::Gaussian,
            orientation_deg: 0.0,
            heightmap: None,
        }
    }

    #[test]
    fn fast_height_matches_the_full_evaluation() {
        let hf = Heightfield::gaussian(&spec(0.5, 0.2, 0.03), 4).unwrap();
        for &(x, y) in &[(0.1, 0.2), (0.77, 0.013), (0.5, 0.999), (0.0, 0.0)] {
            let (a, _, _) = hf.eval(x, y);
            let b = hf.height(x, y);
            assert!((a - b).abs() < 1e-13, "{a} {b}");
        }
    }

    #[test]
    fn field_is_periodic() {
        let hf = Heightfield::gaussian(&spec(0.3, 0.3, 0.1), 3).unwrap();
        for &(x, y) in &[(0.1, 0.2), (0.77, 0.013), (0.5, 0.999)] {
            let a = hf.height(x, y);
            let b = hf.height(x + 1.0, y - 1.0);
            assert!((a - b).abs() < 1e-12 * (1.0 + a.abs()), "{a} {b}");
        }
    }

    #[test]
    fn realised_alpha_is_exact_and_anisotropy_matches() {
        for &(ax, ay) in &[(0.3, 0.3), (0.1, 0.4), (1.0, 0.05)] {
            let hf = Heightfield::gaussian(&spec(ax, ay, 0.08), 11).unwrap();
            assert!(
                (hf.alpha_x() / ax - 1.0).abs() < 1e-9,
                "{} vs {ax}",
                hf.alpha_x()
            );
            assert!(
                (hf.alpha_y() / ay - 1.0).abs() < 1e-9,
                "{} vs {ay}",
                hf.alpha_y()
            );
        }
    }

    #[test]
    fn gradient_matches_finite_differences_and_spatial_slope_variance() {
        let hf = Heightfield::gaussian(&spec(0.3, 0.2, 0.1), 5).unwrap();
        let (_, gx, gy) = hf.eval(0.31, 0.62);
        let e = 1e-6;
        let fx = (hf.height(0.31 + e, 0.62) - hf.height(0.31 - e, 0.62)) / (2.0 * e);
        let fy = (hf.height(0.31, 0.62 + e) - hf.height(0.31, 0.62 - e)) / (2.0 * e);
        assert!(
            (gx - fx).abs() < 1e-6 && (gy - fy).abs() < 1e-6,
            "{gx} {fx} {gy} {fy}"
        );
        // A 200×200 grid average of ∂h/∂x² is the spatial mean up to the grid's aliasing of
        // modes above 100 cycles (none here: kx_max = 13).
        let n = 200;
        let (mut sx, mut sy) = (0.0, 0.0);
        for j in 0..n {
            for i in 0..n {
                let (_, gx, gy) = hf.eval(i as f64 / n as f64, j as f64 / n as f64);
                sx += gx * gx;
                sy += gy * gy;
            }
        }
        let ax = (2.0 * sx / (n * n) as f64).sqrt();
        let ay = (2.0 * sy / (n * n) as f64).sqrt();
        assert!((ax / 0.3 - 1.0).abs() < 1e-9, "{ax}");
        assert!((ay / 0.2 - 1.0).abs() < 1e-9, "{ay}");
    }

    #[test]
    fn heights_are_gaussian_with_the_stated_sigma() {
        // σ = α ℓ / 2 in expectation; the realisation is within a few percent for ~1000 modes.
        let hf = Heightfield::gaussian(&spec(0.3, 0.3, 0.05), 2).unwrap();
        assert!(
            (hf.sigma() / (0.3 * 0.05 / 2.0) - 1.0).abs() < 0.1,
            "{}",
            hf.sigma()
        );
        assert!(hf.modes() > 800, "{}", hf.modes());
    }
    fn with(spectrum: Spectrum, ax: f64, ay: f64, l: f64) -> SurfaceSpec {
        SurfaceSpec {
            spectrum,
            ..spec(ax, ay, l)
        }
    }

    /// (|k|, |C_k|²) of every mode.
    fn mode_powers(hf: &Heightfield) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for ky in 0..hf.row_start.len() - 1 {
            for i in hf.row_start[ky]..hf.row_start[ky + 1] {
                let k = ((hf.kx[i] as f64).powi(2) + (ky as f64).powi(2)).sqrt();
                out.push((k, hf.c_re[i].powi(2) + hf.c_im[i].powi(2)));
            }
        }
        out
    }

    #[test]
    fn other_spectra_have_exactly_the_requested_alpha_and_their_cutoff() {
        for spectrum in [
            Spectrum::Exponential {
                cutoff_length: 0.02,
            },
            Spectrum::PowerLaw {
                hurst: 0.3,
                cutoff_length: 0.02,
            },
        ] {
            for (ax, ay) in [(0.3, 0.3), (0.2, 0.5)] {
                let hf = Heightfield::gaussian(&with(spectrum, ax, ay, 0.05), 7).unwrap();
                assert!((hf.alpha_x() / ax - 1.0).abs() < 1e-12, "{spectrum:?}");
                assert!((hf.alpha_y() / ay - 1.0).abs() < 1e-12, "{spectrum:?}");
                let powers = mode_powers(&hf);
                // Every wave vector of the half disk |k| <= 1/0.02 = 50, none beyond.
                assert!(powers.iter().all(|&(k, _)| k <= 50.0 + 1e-9));
                let half_disk = (1..=50)
                    .map(|ky| 2 * ((2500 - ky * ky) as f64).sqrt().floor() as usize + 1)
                    .sum::<usize>()
                    + 50;
                assert_eq!(powers.len(), half_disk, "{spectrum:?}");
            }
        }
    }

    #[test]
    fn power_law_modes_follow_the_von_karman_spectrum() {
        // Mean |C|² over two rings of wave numbers, against S ∝ (1 + 4π²ℓ²k²)^−(H+1) averaged
        // over the same modes. |C|² of one mode is exponentially distributed (two Gaussian
        // parts), so a ring mean of n modes has relative standard error 1/√n; the log ratio of
        // two ring means is held to 4 combined standard errors (two-sided p ≈ 6e-5, seed 11).
        let (l, hurst) = (0.05, 0.7);
        let spectrum = Spectrum::PowerLaw {
            hurst,
            cutoff_length: 0.008,
        };
        let hf = Heightfield::gaussian(&with(spectrum, 0.3, 0.3, l), 11).unwrap();
        let powers = mode_powers(&hf);
        let s = |k: f64| (1.0 + 4.0 * PI * PI * l * l * k * k).powf(-(hurst + 1.0));
        let ring = |lo: f64, hi: f64| {
            let m: Vec<(f64, f64)> = powers
                .iter()
                .copied()
                .filter(|&(k, _)| k >= lo && k < hi)
                .collect();
            let n = m.len() as f64;
            let power = m.iter().map(|p| p.1).sum::<f64>() / n;
            let model = m.iter().map(|p| s(p.0)).sum::<f64>() / n;
            (power, model, n)
        };
        let (p1, s1, n1) = ring(10.0, 14.0);
        let (p2, s2, n2) = ring(80.0, 100.0);
        let gap = ((p1 / p2) / (s1 / s2)).ln();
        let se = (1.0 / n1 + 1.0 / n2).sqrt();
        assert!(
            gap.abs() < 4.0 * se,
            "log of the observed over the model ratio {gap:.4}, standard error {se:.4}"
        );
        // And the Gaussian spectrum's power at k = 80 would be far below: the test can fail.
        assert!(s2 / s1 > 1e-3);
    }
}
