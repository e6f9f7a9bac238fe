//! Measured heightmaps: from a grid of heights to what the simulator needs.
//!
//! A [`Grid`] is row-major: `z[j * nx + i]` is the height at column `i` (x = i·dx) and row `j`
//! (y = j·dy), NaN marking a missing pixel. Lateral and height units are the caller's, used
//! consistently; every length here (coefficients, slopes, correlation lengths, frequencies) is in
//! them. Nothing here does I/O: [`detrend`] removes a fitted form, [`fill_nan`] closes holes,
//! [`stats`] measures α, slope anisotropy, height RMS and correlation lengths, [`periodogram`]
//! turns the map into a power spectrum sampled on the integer wave vectors of a torus, and
//! [`sample`] interpolates the map under a periodic or mirrored boundary.
//!
//! The functions that read `z` panic if `z.len() != nx·ny` ([`Grid::new`] checks that up
//! front). [`stats`] and [`periodogram`] expect a NaN-free map (run [`fill_nan`] first); a NaN
//! left in makes their results NaN.
//!
//! Fit coordinates: x and y are pixel-centre coordinates centred on the map centre, i.e.
//! x = i·dx − (nx−1)·dx/2 and y = j·dy − (ny−1)·dy/2, so the constant term of a fitted plane is
//! the plane's height at the middle of the map (not at pixel (0, 0)).

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};
use std::f64::consts::{E, PI};
use std::sync::Arc;

/// A measured map after detrending and NaN filling.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Columns (samples along x).
    pub nx: usize,
    /// Rows (samples along y).
    pub ny: usize,
    /// Pixel pitch along x, physical units.
    pub dx: f64,
    /// Pixel pitch along y, physical units.
    pub dy: f64,
    /// Heights, row-major (`z[j * nx + i]`), NaN = missing.
    pub z: Vec<f64>,
}

impl Grid {
    /// A grid after checking its shape: `z.len() == nx·ny`, both sizes ≥ 1, pitches positive and
    /// finite, and no infinite height (NaN is allowed: it marks a missing pixel).
    pub fn new(nx: usize, ny: usize, dx: f64, dy: f64, z: Vec<f64>) -> Result<Grid, String> {
        if nx == 0 || ny == 0 {
            return Err(format!(
                "a height map needs at least one pixel, got {nx}×{ny}"
            ));
        }
        if z.len() != nx * ny {
            return Err(format!(
                "a {nx}×{ny} height map needs {} heights, got {}",
                nx * ny,
                z.len()
            ));
        }
        if !(dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0) {
            return Err(format!(
                "pixel pitch must be positive and finite, got dx = {dx}, dy = {dy}"
            ));
        }
        if let Some(k) = z.iter().position(|v| v.is_infinite()) {
            return Err(format!(
                "height at pixel ({}, {}) is infinite",
                k % nx,
                k / nx
            ));
        }
        Ok(Grid { nx, ny, dx, dy, z })
    }

    fn check_shape(&self) {
        assert_eq!(
            self.z.len(),
            self.nx * self.ny,
            "height map of {}×{} pixels holds {} heights",
            self.nx,
            self.ny,
            self.z.len()
        );
    }
}

/// What detrending removes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Detrend {
    /// Nothing (not even the mean).
    None,
    /// The mean height.
    Mean,
    /// The least-squares plane a + b·x + c·y.
    Plane,
    /// The least-squares quadric a + b·x + c·y + d·x² + e·xy + f·y².
    Quadratic,
}

impl Detrend {
    /// The scene's name for it.
    pub fn name(&self) -> &'static str {
        match self {
            Detrend::None => "none",
            Detrend::Mean => "mean",
            Detrend::Plane => "plane",
            Detrend::Quadratic => "quadratic",
        }
    }
}

/// What was removed, for the run report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Removed {
    /// Which form was fitted.
    pub detrend: Detrend,
    /// Coefficients in the order a, b, c, d, e, f (as many as the form has), physical units,
    /// with x, y measured from the map centre; empty for [`Detrend::None`]. A term the valid
    /// pixels cannot determine (e.g. a slope along an axis of one pixel) is 0.
    pub coefficients: Vec<f64>,
    /// ∂z/∂x of the form at the map centre (b); 0 for None and Mean.
    pub tilt_x: f64,
    /// ∂z/∂y of the form at the map centre (c); 0 for None and Mean.
    pub tilt_y: f64,
    /// atan(√(b² + c²)), degrees.
    pub tilt_deg: f64,
    /// RMS over the valid pixels of the removed form.
    pub rms_removed: f64,
}

/// Fits `how` by least squares over the valid (non-NaN) pixels and subtracts it from every
/// pixel (NaN pixels stay NaN). The fit uses the centred coordinates of the module docs, scaled
/// to [−1, 1] per axis, and solves the normal equations by Cholesky in f64; a basis term that
/// is linearly dependent on the earlier ones over the valid pixels is dropped (coefficient 0).
/// With no valid pixel nothing is removed and every coefficient is 0.
pub fn detrend(grid: &mut Grid, how: Detrend) -> Removed {
    grid.check_shape();
    let terms = match how {
        Detrend::None => 0,
        Detrend::Mean => 1,
        Detrend::Plane => 3,
        Detrend::Quadratic => 6,
    };
    if terms == 0 {
        return Removed {
            detrend: how,
            coefficients: Vec::new(),
            tilt_x: 0.0,
            tilt_y: 0.0,
            tilt_deg: 0.0,
            rms_removed: 0.0,
        };
    }
    let (nx, ny) = (grid.nx, grid.ny);
    let (xc, yc) = (
        (nx as f64 - 1.0) * grid.dx / 2.0,
        (ny as f64 - 1.0) * grid.dy / 2.0,
    );
    // Scale so the scaled coordinates span [−1, 1]; an axis of one pixel keeps scale 1 (its
    // terms are then all zero and get dropped).
    let sx = if xc > 0.0 { xc } else { 1.0 };
    let sy = if yc > 0.0 { yc } else { 1.0 };
    let basis = |i: usize, j: usize| -> [f64; 6] {
        let u = (i as f64 * grid.dx - xc) / sx;
        let v = (j as f64 * grid.dy - yc) / sy;
        [1.0, u, v, u * u, u * v, v * v]
    };
    let mut a = [[0.0; 6]; 6];
    let mut rhs = [0.0; 6];
    let mut valid = 0usize;
    for j in 0..ny {
        for i in 0..nx {
            let z = grid.z[j * nx + i];
            if z.is_nan() {
                continue;
            }
            valid += 1;
            let p = basis(i, j);
            for r in 0..terms {
                rhs[r] += p[r] * z;
                for c in 0..terms {
                    a[r][c] += p[r] * p[c];
                }
            }
        }
    }
    let scaled = solve_normal(&a, &rhs, terms);
    let mut sum2 = 0.0;
    for j in 0..ny {
        for i in 0..nx {
            let p = basis(i, j);
            let form: f64 = (0..terms).map(|k| scaled[k] * p[k]).sum();
            let z = &mut grid.z[j * nx + i];
            if !z.is_nan() {
                sum2 += form * form;
                *z -= form;
            }
        }
    }
    let unscale = [1.0, sx, sy, sx * sx, sx * sy, sy * sy];
    let coefficients: Vec<f64> = (0..terms).map(|k| scaled[k] / unscale[k]).collect();
    let (tilt_x, tilt_y) = if terms >= 3 {
        (coefficients[1], coefficients[2])
    } else {
        (0.0, 0.0)
    };
    Removed {
        detrend: how,
        coefficients,
        tilt_x,
        tilt_y,
        tilt_deg: tilt_x.hypot(tilt_y).atan().to_degrees(),
        rms_removed: if valid > 0 {
            (sum2 / valid as f64).sqrt()
        } else {
            0.0
        },
    }
}

/// Solves the leading `n`×`n` block of the symmetric positive semi-definite system `a x = b` by
/// Cholesky. A pivot that has lost all but 1e-10 of its diagonal to the earlier columns marks a
/// term that is (numerically) a combination of earlier ones: it is dropped, its unknown 0.
fn solve_normal(a: &[[f64; 6]; 6], b: &[f64; 6], n: usize) -> [f64; 6] {
    let mut l = [[0.0; 6]; 6];
    let mut keep = [false; 6];
    for k in 0..n {
        let d = a[k][k] - (0..k).map(|m| l[k][m] * l[k][m]).sum::<f64>();
        if a[k][k] <= 0.0 || d <= 1e-10 * a[k][k] {
            continue;
        }
        keep[k] = true;
        let lkk = d.sqrt();
        l[k][k] = lkk;
        for r in k + 1..n {
            let s = a[r][k] - (0..k).map(|m| l[r][m] * l[k][m]).sum::<f64>();
            l[r][k] = s / lkk;
        }
    }
    let mut y = [0.0; 6];
    for k in (0..n).filter(|&k| keep[k]) {
        let s = b[k] - (0..k).map(|m| l[k][m] * y[m]).sum::<f64>();
        y[k] = s / l[k][k];
    }
    let mut x = [0.0; 6];
    for k in (0..n).rev().filter(|&k| keep[k]) {
        let s = y[k] - (k + 1..n).map(|r| l[r][k] * x[r]).sum::<f64>();
        x[k] = s / l[k][k];
    }
    x
}

/// The 4-neighbours of pixel `k` inside the map (no wrap).
fn neighbours(k: usize, nx: usize, ny: usize) -> impl Iterator<Item = usize> {
    let (i, j) = (k % nx, k / nx);
    [
        (i > 0).then(|| k - 1),
        (i + 1 < nx).then(|| k + 1),
        (j > 0).then(|| k - nx),
        (j + 1 < ny).then(|| k + nx),
    ]
    .into_iter()
    .flatten()
}

/// Fills NaN pixels from their valid neighbours: in each sweep every NaN pixel with at least one
/// valid 4-neighbour (inside the map, no wrap) gets the mean of its valid 4-neighbours as they
/// were before the sweep; sweeps repeat until no NaN is left. Returns the number of pixels
/// filled (0 for a map without NaN). A map whose every pixel is NaN is an error. Work is linear
/// in the pixel count: each sweep visits only the pixels next to the previous sweep's.
pub fn fill_nan(grid: &mut Grid) -> Result<usize, String> {
    grid.check_shape();
    let (nx, ny) = (grid.nx, grid.ny);
    let n = nx * ny;
    let (missing, _) = nan_pixels(&grid.z, nx);
    if missing == 0 {
        return Ok(0);
    }
    if missing == n {
        return Err(format!(
            "every pixel of the {nx}×{ny} height map is missing (NaN): nothing to fill from"
        ));
    }
    let z = &mut grid.z;
    let mut queued = vec![false; n];
    let mut frontier: Vec<usize> = (0..n)
        .filter(|&k| z[k].is_nan() && neighbours(k, nx, ny).any(|m| !z[m].is_nan()))
        .collect();
    for &k in &frontier {
        queued[k] = true;
    }
    let mut filled = 0;
    let mut values = Vec::new();
    while !frontier.is_empty() {
        values.clear();
        for &k in &frontier {
            let (mut sum, mut count) = (0.0, 0u32);
            for m in neighbours(k, nx, ny) {
                if !z[m].is_nan() {
                    sum += z[m];
                    count += 1;
                }
            }
            values.push(sum / f64::from(count));
        }
        for (&k, &v) in frontier.iter().zip(&values) {
            z[k] = v;
        }
        filled += frontier.len();
        let mut next = Vec::new();
        for &k in &frontier {
            for m in neighbours(k, nx, ny) {
                if z[m].is_nan() && !queued[m] {
                    queued[m] = true;
                    next.push(m);
                }
            }
        }
        frontier = next;
    }
    Ok(filled)
}

/// Count of NaN pixels and the first one, (i, j), in row-major order. `nx` must be ≥ 1 unless
/// `z` is empty.
pub fn nan_pixels(z: &[f64], nx: usize) -> (usize, Option<(usize, usize)>) {
    assert!(
        nx > 0 || z.is_empty(),
        "a height map row has at least one pixel"
    );
    let count = z.iter().filter(|v| v.is_nan()).count();
    let first = z.iter().position(|v| v.is_nan()).map(|k| (k % nx, k / nx));
    (count, first)
}

/// Statistics of a (detrended, NaN-free) map, physical units. A NaN pixel makes the values that
/// use it NaN; a quantity the map is too small to define (a slope along an axis of fewer than 3
/// pixels) is NaN.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapStats {
    /// √2 × RMS of (z[i+1] − z[i−1])/(2dx) over the pixels with 0 < i < nx−1 (all rows).
    pub alpha_x: f64,
    /// √2 × RMS of (z[j+1] − z[j−1])/(2dy) over the pixels with 0 < j < ny−1 (all columns).
    pub alpha_y: f64,
    /// √((αx² + αy²)/2).
    pub alpha: f64,
    /// ⟨∂x z ∂y z⟩ over the pixels where both differences are defined.
    pub slope_covariance_xy: f64,
    /// Angle (degrees, in (−90, 90]) from +x toward +y of the principal axis of larger slope
    /// variance of [[⟨zx²⟩, ⟨zx zy⟩], [⟨zx zy⟩, ⟨zy²⟩]], all three averaged over the pixels where
    /// both differences are defined; 0 when that matrix is isotropic to 1e-12 relative.
    pub principal_axis_deg: f64,
    /// RMS height about the mean.
    pub height_rms: f64,
    /// Lag at which the radially averaged autocovariance first falls to 1/e of its zero-lag
    /// value (see [`stats`]); None if it does not within half the smaller map side.
    pub correlation_length: Option<f64>,
    /// The same along x (lags (k, 0)), searched up to half the map's x side.
    pub correlation_length_x: Option<f64>,
    /// The same along y (lags (0, k)), searched up to half the map's y side.
    pub correlation_length_y: Option<f64>,
}

/// Measures a map.
///
/// Slopes are central differences at interior pixels (never one-sided). The correlation
/// lengths come from the autocovariance (heights about their mean) estimated without
/// wrap-around: the map is zero-padded to (2nx, 2ny), the autocorrelation taken by FFT, and the
/// sum at each lag divided by its number of overlapping pixel pairs (nx−|kx|)(ny−|ky|) (the
/// unbiased estimator). The radial profile averages the lags whose length r = |(kx·dx, ky·dy)|
/// rounds to the same multiple of w = min(dx, dy), for bins up to half the smaller map side;
/// each bin sits at the mean r of its lags, and the 1/e crossing is interpolated linearly
/// between consecutive bins. Along an axis the lags are k·dx (or k·dy) for k ≤ n/2.
pub fn stats(grid: &Grid) -> MapStats {
    grid.check_shape();
    let (nx, ny, dx, dy) = (grid.nx, grid.ny, grid.dx, grid.dy);
    let z = &grid.z;
    let at = |i: usize, j: usize| z[j * nx + i];
    let gx = |i: usize, j: usize| (at(i + 1, j) - at(i - 1, j)) / (2.0 * dx);
    let gy = |i: usize, j: usize| (at(i, j + 1) - at(i, j - 1)) / (2.0 * dy);
    let interior = |n: usize| 1..n.saturating_sub(1);

    let (mut sx, mut cx) = (0.0, 0usize);
    for j in 0..ny {
        for i in interior(nx) {
            sx += gx(i, j).powi(2);
            cx += 1;
        }
    }
    let (mut sy, mut cy) = (0.0, 0usize);
    for j in interior(ny) {
        for i in 0..nx {
            sy += gy(i, j).powi(2);
            cy += 1;
        }
    }
    let (mut cxx, mut cyy, mut cxy, mut c2) = (0.0, 0.0, 0.0, 0usize);
    for j in interior(ny) {
        for i in interior(nx) {
            let (a, b) = (gx(i, j), gy(i, j));
            cxx += a * a;
            cyy += b * b;
            cxy += a * b;
            c2 += 1;
        }
    }
    let mean_of = |s: f64, c: usize| if c > 0 { s / c as f64 } else { f64::NAN };
    let alpha_x = (2.0 * mean_of(sx, cx)).sqrt();
    let alpha_y = (2.0 * mean_of(sy, cy)).sqrt();
    let (cxx, cyy, cxy) = (mean_of(cxx, c2), mean_of(cyy, c2), mean_of(cxy, c2));
    let principal_axis_deg = if c2 == 0 {
        f64::NAN
    } else {
        let scale = cxx + cyy;
        if (cxx - cyy).abs() <= 1e-12 * scale && cxy.abs() <= 1e-12 * scale {
            0.0
        } else {
            let deg = (0.5 * (2.0 * cxy).atan2(cxx - cyy)).to_degrees();
            if deg <= -90.0 { deg + 180.0 } else { deg }
        }
    };

    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let height_rms = (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();

    let (cov, px) = autocovariance(grid, mean);
    let c = |kx: i64, ky: i64| {
        let py = 2 * ny as i64;
        cov[(ky.rem_euclid(py) * px as i64 + kx.rem_euclid(px as i64)) as usize]
    };
    let c0 = c(0, 0);

    // Radial profile.
    let w = dx.min(dy);
    let r_max = (nx as f64 * dx).min(ny as f64 * dy) / 2.0;
    let bins = (r_max / w).floor() as usize + 1;
    let (mut sum_c, mut sum_r, mut count) = (vec![0.0; bins], vec![0.0; bins], vec![0usize; bins]);
    let kx_max = (((bins as f64 - 0.5) * w / dx).floor() as i64).min(nx as i64 - 1);
    let ky_max = (((bins as f64 - 0.5) * w / dy).floor() as i64).min(ny as i64 - 1);
    for ky in -ky_max..=ky_max {
        for kx in -kx_max..=kx_max {
            let r = (kx as f64 * dx).hypot(ky as f64 * dy);
            let b = (r / w).round() as usize;
            if b < bins {
                sum_c[b] += c(kx, ky);
                sum_r[b] += r;
                count[b] += 1;
            }
        }
    }
    let radial: Vec<(f64, f64)> = (0..bins)
        .filter(|&b| count[b] > 0)
        .map(|b| (sum_r[b] / count[b] as f64, sum_c[b] / count[b] as f64))
        .collect();
    let along_x: Vec<(f64, f64)> = (0..=nx as i64 / 2)
        .map(|k| (k as f64 * dx, c(k, 0)))
        .collect();
    let along_y: Vec<(f64, f64)> = (0..=ny as i64 / 2)
        .map(|k| (k as f64 * dy, c(0, k)))
        .collect();

    MapStats {
        alpha_x,
        alpha_y,
        alpha: ((alpha_x * alpha_x + alpha_y * alpha_y) / 2.0).sqrt(),
        slope_covariance_xy: cxy,
        principal_axis_deg,
        height_rms,
        correlation_length: first_fall(&radial, c0),
        correlation_length_x: first_fall(&along_x, c0),
        correlation_length_y: first_fall(&along_y, c0),
    }
}

/// Where the profile `(lag, value)` (first point the zero lag) first falls to `c0`/e, linearly
/// interpolated; None if it never does or `c0` is not positive.
fn first_fall(profile: &[(f64, f64)], c0: f64) -> Option<f64> {
    if c0.is_nan() || c0 <= 0.0 {
        return None;
    }
    let target = c0 / E;
    profile.windows(2).find_map(|p| {
        let ((r0, v0), (r1, v1)) = (p[0], p[1]);
        (v1 <= target).then(|| r0 + (v0 - target) / (v0 - v1) * (r1 - r0))
    })
}

/// The unbiased aperiodic autocovariance of the map about `mean`, on the padded (2nx)×(2ny)
/// lag grid (lag (kx, ky) at index (ky mod 2ny)·2nx + (kx mod 2nx)), and the padded row length.
fn autocovariance(grid: &Grid, mean: f64) -> (Vec<f64>, usize) {
    let (nx, ny) = (grid.nx, grid.ny);
    let (px, py) = (2 * nx, 2 * ny);
    let mut buf = vec![Complex::new(0.0, 0.0); px * py];
    for j in 0..ny {
        for i in 0..nx {
            buf[j * px + i].re = grid.z[j * nx + i] - mean;
        }
    }
    let mut planner = FftPlanner::new();
    let (fx, fy) = (planner.plan_fft_forward(px), planner.plan_fft_forward(py));
    fft2(&mut buf, px, py, &fx, &fy);
    for v in &mut buf {
        *v = Complex::new(v.norm_sqr(), 0.0);
    }
    let (ix, iy) = (planner.plan_fft_inverse(px), planner.plan_fft_inverse(py));
    fft2(&mut buf, px, py, &ix, &iy);
    let scale = 1.0 / (px * py) as f64;
    let cov = buf
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let (a, b) = (k % px, k / px);
            let kx = a.min(px - a);
            let ky = b.min(py - b);
            let pairs = nx.saturating_sub(kx) * ny.saturating_sub(ky);
            if pairs > 0 {
                v.re * scale / pairs as f64
            } else {
                0.0
            }
        })
        .collect();
    (cov, px)
}

/// In-place 2-D FFT of a row-major `nx`×`ny` buffer: `fx` along rows, `fy` along columns.
fn fft2(
    buf: &mut [Complex<f64>],
    nx: usize,
    ny: usize,
    fx: &Arc<dyn Fft<f64>>,
    fy: &Arc<dyn Fft<f64>>,
) {
    fx.process(buf);
    let mut cols = vec![Complex::new(0.0, 0.0); nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            cols[i * ny + j] = buf[j * nx + i];
        }
    }
    fy.process(&mut cols);
    for j in 0..ny {
        for i in 0..nx {
            buf[j * nx + i] = cols[i * ny + j];
        }
    }
}

/// The map's power spectrum sampled on the wave vectors of a torus.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSpectrum {
    /// (mx, my, power) for each wave vector m of the half plane (my > 0, or my = 0 and mx > 0)
    /// inside the map's Nyquist band, sorted by my then mx; power ≥ 0 is the periodogram
    /// P interpolated at frequency m/tile (see [`periodogram`]).
    pub modes: Vec<(i32, i32, f64)>,
}

/// The map's periodogram sampled on the integer wave vectors of a torus of side `tile`.
///
/// The map's mean is subtracted, the result multiplied by the separable Hann window
/// w(i)·w(j), w(i) = sin²(π(i+½)/n), and transformed by an unpadded (nx, ny) DFT Z;
/// P(kx, ky) = |Z|² / Σw², with Σw² = Σᵢ w(i)² · Σⱼ w(j)², and P(0, 0) set to 0. By Parseval,
/// Σ over all DFT bins of P = nx·ny · Σ(w·z)² / Σw²; for a stationary map of variance σ² its
/// expectation is nx·ny·σ², so the height variance per unit frequency area is P·dx·dy, and the
/// pair (m, −m) of a synthesised tile carries variance 2·P·dx·dy / tile².
///
/// Bin kx sits at frequency kx/(nx·dx) (kx in −nx/2..nx/2, FFT order wrapped), likewise ky.
/// Mode m = (mx, my) has frequency m/tile; it is kept when it is not zero and
/// |mx|/tile < 1/(2dx), |my|/tile < 1/(2dy) (a frequency within 1e-12 relative of the Nyquist
/// edge counts as on it, so rounding in tile = n·dx cannot decide it). Its power is the
/// bilinear interpolation of P between the four surrounding bins, indices wrapped (the DFT is
/// periodic in frequency) but clamped to the band's edge bins ±⌊n/2⌋, so an interpolation never
/// reaches across the Nyquist edge to the opposite side. A tile that is not positive and finite
/// gives no mode.
pub fn periodogram(grid: &Grid, tile: f64) -> MapSpectrum {
    grid.check_shape();
    let (nx, ny, dx, dy) = (grid.nx, grid.ny, grid.dx, grid.dy);
    if !(tile.is_finite() && tile > 0.0) || nx * ny == 0 {
        return MapSpectrum { modes: Vec::new() };
    }
    let hann = |n: usize| -> Vec<f64> {
        (0..n)
            .map(|i| (PI * (i as f64 + 0.5) / n as f64).sin().powi(2))
            .collect()
    };
    let (wx, wy) = (hann(nx), hann(ny));
    let mean = grid.z.iter().sum::<f64>() / grid.z.len() as f64;
    let mut buf: Vec<Complex<f64>> = grid
        .z
        .iter()
        .enumerate()
        .map(|(k, &v)| Complex::new((v - mean) * wx[k % nx] * wy[k / nx], 0.0))
        .collect();
    let mut planner = FftPlanner::new();
    let (fx, fy) = (planner.plan_fft_forward(nx), planner.plan_fft_forward(ny));
    fft2(&mut buf, nx, ny, &fx, &fy);
    let energy = wx.iter().map(|w| w * w).sum::<f64>() * wy.iter().map(|w| w * w).sum::<f64>();
    let mut p: Vec<f64> = buf.iter().map(|v| v.norm_sqr() / energy).collect();
    p[0] = 0.0;

    let inside = |m: i64, d: f64| (m.unsigned_abs() as f64) * 2.0 * d < tile * (1.0 - 1e-12);
    let mx_max = (tile / (2.0 * dx)).ceil() as i64;
    let my_max = (tile / (2.0 * dy)).ceil() as i64;
    let (lx, ly) = (nx as f64 * dx / tile, ny as f64 * dy / tile);
    let mut modes = Vec::new();
    for my in (0..=my_max).filter(|&m| inside(m, dy)) {
        for mx in (-mx_max..=mx_max).filter(|&m| inside(m, dx)) {
            if my == 0 && mx <= 0 {
                continue;
            }
            let (a0, a1, tx) = bins(snap(mx as f64 * lx), nx);
            let (b0, b1, ty) = bins(snap(my as f64 * ly), ny);
            let q = |a: usize, b: usize| p[b * nx + a];
            let power = lerp(
                lerp(q(a0, b0), q(a1, b0), tx),
                lerp(q(a0, b1), q(a1, b1), tx),
                ty,
            );
            modes.push((mx as i32, my as i32, power));
        }
    }
    MapSpectrum { modes }
}

/// Storage indices of the two DFT bins around the signed bin coordinate `u` and the weight of
/// the upper one: signed bins clamped to ±⌊n/2⌋, then wrapped into 0..n.
fn bins(u: f64, n: usize) -> (usize, usize, f64) {
    let edge = (n / 2) as i64;
    let lo = u.floor();
    let t = u - lo;
    let wrap = |k: i64| k.clamp(-edge, edge).rem_euclid(n as i64) as usize;
    (wrap(lo as i64), wrap(lo as i64 + 1), t)
}

/// `u` rounded to the nearest integer when it is within a few ulps of it (so that i·dx/dx
/// lands on pixel i exactly), else `u`.
fn snap(u: f64) -> f64 {
    let r = u.round();
    if (u - r).abs() <= 8.0 * f64::EPSILON * r.abs().max(1.0) {
        r
    } else {
        u
    }
}

/// (1−t)·a + t·b, exactly `a` at t = 0.
fn lerp(a: f64, b: f64, t: f64) -> f64 {
    if t == 0.0 { a } else { (1.0 - t) * a + t * b }
}

/// Boundary rule for [`sample`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    /// The map is one period: x wraps at nx·dx, y at ny·dy.
    Periodic,
    /// Even reflection: the period is 2(nx−1)·dx by 2(ny−1)·dy, made of the map and its mirror
    /// images about its first and last pixel centres (so column nx−1 is not repeated); heights
    /// are continuous across every seam. An axis of one pixel is constant.
    Mirror,
}

/// Bilinear interpolation of the grid at physical (x, y), pixel centres at (i·dx, j·dy), under
/// `wrap`. At a pixel centre (to a few ulps of x/dx) it returns that pixel exactly. A
/// non-finite coordinate gives NaN.
pub fn sample(grid: &Grid, wrap: Wrap, x: f64, y: f64) -> f64 {
    grid.check_shape();
    if !(x.is_finite() && y.is_finite()) {
        return f64::NAN;
    }
    let (i0, i1, tx) = axis(x / grid.dx, grid.nx, wrap);
    let (j0, j1, ty) = axis(y / grid.dy, grid.ny, wrap);
    let z = |i: usize, j: usize| grid.z[j * grid.nx + i];
    lerp(
        lerp(z(i0, j0), z(i1, j0), tx),
        lerp(z(i0, j1), z(i1, j1), tx),
        ty,
    )
}

/// The two pixel indices around pixel coordinate `u` along an axis of `n` pixels under `wrap`,
/// and the weight of the second.
fn axis(u: f64, n: usize, wrap: Wrap) -> (usize, usize, f64) {
    let u = snap(u);
    match wrap {
        Wrap::Periodic => {
            let nf = n as f64;
            let mut w = u.rem_euclid(nf);
            if w >= nf {
                w = 0.0;
            }
            let i0 = (w.floor() as usize).min(n - 1);
            (i0, (i0 + 1) % n, w - i0 as f64)
        }
        Wrap::Mirror => {
            if n == 1 {
                return (0, 0, 0.0);
            }
            let last = (n - 1) as f64;
            let p = 2.0 * last;
            let mut w = u.rem_euclid(p);
            if w >= p {
                w = 0.0;
            }
            if w > last {
                w = p - w;
            }
            let i0 = (w.floor() as usize).min(n - 2);
            (i0, i0 + 1, w - i0 as f64)
        }
    }
}

/// The period of the grid under `wrap`, physical units (px, py). Under [`Wrap::Mirror`] an axis
/// of one pixel has period 0 (it is constant).
pub fn period(grid: &Grid, wrap: Wrap) -> (f64, f64) {
    match wrap {
        Wrap::Periodic => (grid.nx as f64 * grid.dx, grid.ny as f64 * grid.dy),
        Wrap::Mirror => (
            2.0 * (grid.nx as f64 - 1.0) * grid.dx,
            2.0 * (grid.ny as f64 - 1.0) * grid.dy,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;
    use rand_pcg::Pcg64Mcg;

    /// A grid with z = f(x, y) at the pixel centres x = i·dx, y = j·dy.
    fn grid_of(nx: usize, ny: usize, dx: f64, dy: f64, f: impl Fn(f64, f64) -> f64) -> Grid {
        let z = (0..nx * ny)
            .map(|k| f((k % nx) as f64 * dx, (k / nx) as f64 * dy))
            .collect();
        Grid::new(nx, ny, dx, dy, z).unwrap()
    }

    fn noise(nx: usize, ny: usize, seed: u128) -> Grid {
        let mut r = Pcg64Mcg::new(seed | 1);
        let z = (0..nx * ny).map(|_| r.random::<f64>() - 0.5).collect();
        Grid::new(nx, ny, 0.1, 0.1, z).unwrap()
    }

    /// A map of random-phase Fourier modes on the period n·dx (dx = 1/n), amplitudes √S(f)
    /// with S(f) = exp(−π²(ℓu² fu² + ℓv² fv²)), (fu, fv) the frequency in axes rotated by
    /// `theta` from +x: autocovariance ∝ exp(−u²/ℓu² − v²/ℓv²).
    fn gaussian_field(n: usize, lu: f64, lv: f64, theta: f64, seed: u128) -> Grid {
        let dx = 1.0 / n as f64;
        let mut r = Pcg64Mcg::new(seed | 1);
        let (c, s) = (theta.cos(), theta.sin());
        let m_max = (1.4 * n as f64 * dx / lu.min(lv)).ceil() as i64 + 1;
        let mut modes = Vec::new();
        for my in 0..=m_max {
            for mx in -m_max..=m_max {
                if my == 0 && mx <= 0 {
                    continue;
                }
                let (fx, fy) = (mx as f64, my as f64); // the period is 1
                let (fu, fv) = (c * fx + s * fy, -s * fx + c * fy);
                let e = PI * PI * (lu * lu * fu * fu + lv * lv * fv * fv);
                if e < 18.0 {
                    let phase = 2.0 * PI * r.random::<f64>();
                    modes.push((fx, fy, (-e / 2.0).exp(), phase));
                }
            }
        }
        // Σ a cos(2π(fx x + fy y) + p), row by row:
        // Re((cos + i sin)(2π fx x) · a e^{i(2π fy y + p)}).
        let xs: Vec<f64> = (0..n).map(|i| i as f64 * dx).collect();
        let mut z = vec![0.0; n * n];
        for &(fx, fy, a, p) in &modes {
            let (sin_x, cos_x): (Vec<f64>, Vec<f64>) =
                xs.iter().map(|&x| (2.0 * PI * fx * x).sin_cos()).unzip();
            for (j, row) in z.chunks_mut(n).enumerate() {
                let (ci, cr) = (2.0 * PI * fy * xs[j] + p).sin_cos();
                for i in 0..n {
                    row[i] += a * (cr * cos_x[i] - ci * sin_x[i]);
                }
            }
        }
        Grid::new(n, n, dx, dx, z).unwrap()
    }

    #[test]
    fn detrend_plane_coefficients_are_about_the_map_centre() {
        let (nx, ny, dx, dy) = (40, 30, 0.5, 0.25);
        let (xc, yc) = (39.0 * dx / 2.0, 29.0 * dy / 2.0);
        let (lx, ly) = (nx as f64 * dx, ny as f64 * dy);
        // The ripple is even about the centre with whole periods: orthogonal to 1, x and y.
        let ripple = |x: f64, y: f64| {
            1e-3 * (2.0 * PI * 3.0 * (x - xc) / lx).cos() * (2.0 * PI * 2.0 * (y - yc) / ly).cos()
        };
        let mut g = grid_of(nx, ny, dx, dy, |x, y| {
            3.0 + 0.2 * (x - xc) - 0.1 * (y - yc) + ripple(x, y)
        });
        let removed = detrend(&mut g, Detrend::Plane);
        let c = &removed.coefficients;
        assert_eq!(c.len(), 3);
        assert!((c[0] - 3.0).abs() < 1e-9, "{c:?}");
        assert!((c[1] - 0.2).abs() < 1e-9, "{c:?}");
        assert!((c[2] + 0.1).abs() < 1e-9, "{c:?}");
        assert_eq!((removed.tilt_x, removed.tilt_y), (c[1], c[2]));
        let tilt = 0.05f64.sqrt().atan().to_degrees();
        assert!(
            (removed.tilt_deg - tilt).abs() < 1e-9,
            "{}",
            removed.tilt_deg
        );
        let left = grid_of(nx, ny, dx, dy, ripple);
        for (a, b) in g.z.iter().zip(&left.z) {
            assert!((a - b).abs() < 1e-12);
        }

        // Built from pixel (0, 0) instead, the constant is the height at the map centre.
        let mut g = grid_of(nx, ny, dx, dy, |x, y| 3.0 + 0.2 * x - 0.1 * y);
        let removed = detrend(&mut g, Detrend::Plane);
        let centre = 3.0 + 0.2 * xc - 0.1 * yc;
        assert!((removed.coefficients[0] - centre).abs() < 1e-9);
        assert!(
            removed.coefficients[0] > 3.5,
            "not the height at pixel (0, 0)"
        );
    }

    #[test]
    fn detrend_quadratic_removes_a_paraboloid() {
        let (nx, ny, dx, dy) = (50, 37, 0.2, 0.3);
        let f = |x: f64, y: f64| 1.0 + 0.1 * x - 0.7 * y + 0.3 * x * x - 0.2 * x * y + 0.5 * y * y;
        let mut g = grid_of(nx, ny, dx, dy, f);
        let removed = detrend(&mut g, Detrend::Quadratic);
        let rms = (g.z.iter().map(|v| v * v).sum::<f64>() / g.z.len() as f64).sqrt();
        assert!(rms < 1e-9, "residual RMS {rms}");
        let c = &removed.coefficients;
        assert_eq!(c.len(), 6);
        // Centring shifts only the lower-order terms.
        for (got, want) in c[3..].iter().zip([0.3, -0.2, 0.5]) {
            assert!((got - want).abs() < 1e-9, "{c:?}");
        }
        let (xc, yc) = (49.0 * dx / 2.0, 36.0 * dy / 2.0);
        assert!((c[0] - f(xc, yc)).abs() < 1e-9);
        assert!((c[1] - (0.1 + 0.6 * xc - 0.2 * yc)).abs() < 1e-9);
        assert!((c[2] - (-0.7 - 0.2 * xc + 1.0 * yc)).abs() < 1e-9);
        let orig = grid_of(nx, ny, dx, dy, f);
        let want = (orig.z.iter().map(|v| v * v).sum::<f64>() / orig.z.len() as f64).sqrt();
        assert!((removed.rms_removed - want).abs() < 1e-9 * want);
    }

    #[test]
    fn detrend_none_leaves_the_map_and_mean_removes_only_the_mean() {
        let mut g = noise(17, 11, 7);
        for v in &mut g.z {
            *v += 5.0;
        }
        let before = g.clone();
        let removed = detrend(&mut g, Detrend::None);
        assert_eq!(g, before);
        assert!(removed.coefficients.is_empty());
        assert_eq!(removed.rms_removed, 0.0);

        let mean = before.z.iter().sum::<f64>() / before.z.len() as f64;
        let removed = detrend(&mut g, Detrend::Mean);
        assert!((removed.coefficients[0] - mean).abs() < 1e-12);
        assert!((removed.rms_removed - mean.abs()).abs() < 1e-12);
        assert_eq!(removed.tilt_deg, 0.0);
        for (a, b) in g.z.iter().zip(&before.z) {
            assert!((a - (b - mean)).abs() < 1e-12);
        }
    }

    #[test]
    fn detrend_skips_nan_pixels_in_the_fit() {
        let mut g = grid_of(30, 20, 1.0, 1.0, |x, y| -2.0 + 0.05 * x + 0.3 * y);
        // The left third and a few scattered pixels are missing.
        for j in 0..20 {
            for i in 0..10 {
                g.z[j * 30 + i] = f64::NAN;
            }
        }
        for k in [215, 333, 599] {
            g.z[k] = f64::NAN;
        }
        let missing: Vec<bool> = g.z.iter().map(|v| v.is_nan()).collect();
        let removed = detrend(&mut g, Detrend::Plane);
        let c = &removed.coefficients;
        assert!(c.iter().all(|v| v.is_finite()), "{c:?}");
        assert!(
            (c[1] - 0.05).abs() < 1e-9 && (c[2] - 0.3).abs() < 1e-9,
            "{c:?}"
        );
        assert!(
            (c[0] - (-2.0 + 0.05 * 14.5 + 0.3 * 9.5)).abs() < 1e-9,
            "{c:?}"
        );
        assert!(removed.rms_removed.is_finite());
        for (v, &m) in g.z.iter().zip(&missing) {
            assert_eq!(v.is_nan(), m);
            assert!(m || v.abs() < 1e-9);
        }
    }

    #[test]
    fn fill_nan_fills_a_block_within_its_neighbours_range() {
        let (nx, ny) = (20, 15);
        let mut g = noise(nx, ny, 3);
        let before = g.clone();
        let hole = |k: usize| (5..10).contains(&(k % nx)) && (4..8).contains(&(k / nx));
        for k in (0..nx * ny).filter(|&k| hole(k)) {
            g.z[k] = f64::NAN;
        }
        assert_eq!(nan_pixels(&g.z, nx), (20, Some((5, 4))));
        let ring: Vec<f64> = (0..nx * ny)
            .filter(|&k| !hole(k) && neighbours(k, nx, ny).any(hole))
            .map(|k| g.z[k])
            .collect();
        let lo = ring.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = ring.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(fill_nan(&mut g), Ok(20));
        assert_eq!(nan_pixels(&g.z, nx), (0, None));
        for k in 0..nx * ny {
            if hole(k) {
                assert!(
                    (lo..=hi).contains(&g.z[k]),
                    "{} not in [{lo}, {hi}]",
                    g.z[k]
                );
            } else {
                assert_eq!(g.z[k], before.z[k]);
            }
        }
        assert_eq!(fill_nan(&mut g), Ok(0));
    }

    #[test]
    fn fill_nan_sweeps_from_the_previous_state_without_wrap() {
        // Each sweep reads the state before it: the middle pixel sees both fronts at once.
        let n = f64::NAN;
        let mut g = Grid::new(5, 1, 1.0, 1.0, vec![0.0, n, n, n, 8.0]).unwrap();
        assert_eq!(fill_nan(&mut g), Ok(3));
        assert_eq!(g.z, vec![0.0, 0.0, 4.0, 8.0, 8.0]);
        // A corner pixel uses its two in-map neighbours, not the far column or row.
        let z = vec![n, 2.0, 1000.0, 4.0, 0.0, 0.0, 1000.0, 0.0, 0.0];
        let mut g = Grid::new(3, 3, 1.0, 1.0, z).unwrap();
        assert_eq!(fill_nan(&mut g), Ok(1));
        assert_eq!(g.z[0], 3.0);
    }

    #[test]
    fn fill_nan_rejects_an_all_nan_map() {
        let mut g = Grid::new(4, 3, 1.0, 1.0, vec![f64::NAN; 12]).unwrap();
        let err = fill_nan(&mut g).unwrap_err();
        assert!(err.contains("NaN") && err.contains("4×3"), "{err}");
        assert_eq!(nan_pixels(&g.z, 4), (12, Some((0, 0))));
        let z = vec![1.0, 2.0, 3.0, 4.0, f64::NAN, 6.0, f64::NAN, 8.0];
        assert_eq!(nan_pixels(&z, 3), (2, Some((1, 1))));
    }

    #[test]
    fn grid_new_checks_its_shape() {
        assert!(Grid::new(3, 2, 1.0, 1.0, vec![0.0; 6]).is_ok());
        assert!(Grid::new(3, 2, 1.0, 1.0, vec![0.0; 5]).is_err());
        assert!(Grid::new(0, 2, 1.0, 1.0, vec![]).is_err());
        assert!(Grid::new(3, 2, 0.0, 1.0, vec![0.0; 6]).is_err());
        assert!(Grid::new(1, 1, 1.0, 1.0, vec![f64::INFINITY]).is_err());
        assert!(Grid::new(1, 1, 1.0, 1.0, vec![f64::NAN]).is_ok());
    }

    #[test]
    fn stats_sinusoid_has_its_slope_and_height() {
        // z = A sin(2πx/λ), λ = 16 dx; the interior columns 1..=400 hold whole periods.
        let (a, p, dx) = (0.3, 16.0, 0.05);
        let lambda = p * dx;
        let g = grid_of(402, 4, dx, 0.07, |x, _| a * (2.0 * PI * x / lambda).sin());
        let s = stats(&g);
        // Central differences see (2πA/λ)·cos(2πx/λ)·sin δ/δ with δ = 2π dx/λ.
        let delta = 2.0 * PI * dx / lambda;
        let want = 2.0 * PI * a / lambda * delta.sin() / delta;
        assert!(
            (s.alpha_x - want).abs() < 1e-9 * want,
            "{} vs {want}",
            s.alpha_x
        );
        assert!(s.alpha_y.abs() < 1e-15, "{}", s.alpha_y);
        assert!((s.alpha - want / 2f64.sqrt()).abs() < 1e-9 * want);
        assert!(s.slope_covariance_xy.abs() < 1e-15);
        assert_eq!(s.principal_axis_deg, 0.0);
        let rms = a / 2f64.sqrt();
        assert!((s.height_rms - rms).abs() < 5e-3 * rms, "{}", s.height_rms);
        // Along x the autocovariance of a sinusoid, cos(2πr/λ)/2 scaled, falls to 1/e at
        // r = λ·acos(1/e)/(2π).
        let lx = lambda * (1.0 / E).acos() / (2.0 * PI);
        let got = s.correlation_length_x.unwrap();
        assert!((got - lx).abs() < 0.03 * lx, "{got} vs {lx}");
        assert_eq!(s.correlation_length_y, None);
    }

    #[test]
    fn stats_gaussian_correlated_map_has_its_correlation_length() {
        let n = 160;
        let ell = 6.0 / n as f64;
        for seed in [11, 12] {
            let g = gaussian_field(n, ell, ell, 0.0, seed);
            let s = stats(&g);
            for (name, got) in [
                ("radial", s.correlation_length),
                ("x", s.correlation_length_x),
                ("y", s.correlation_length_y),
            ] {
                let got = got.unwrap();
                assert!((got - ell).abs() < 0.1 * ell, "{name}: {got} vs {ell}");
            }
            // α = 2σ/ℓ per axis for this autocovariance (less the central-difference bias).
            let want = 2.0 * s.height_rms / ell;
            assert!((s.alpha - want).abs() < 0.1 * want, "{} vs {want}", s.alpha);
        }
    }

    #[test]
    fn stats_principal_axis_follows_sheared_slopes() {
        let n = 192;
        let dx = 1.0 / n as f64;
        for (deg, seed) in [(30.0f64, 5), (-30.0, 6), (120.0, 7)] {
            // Short correlation (steep slopes) along `deg`, long across it.
            let g = gaussian_field(n, 6.0 * dx, 18.0 * dx, deg.to_radians(), seed);
            let s = stats(&g);
            let want = if deg > 90.0 { deg - 180.0 } else { deg };
            assert!(
                (s.principal_axis_deg - want).abs() < 2.0,
                "{} vs {want}",
                s.principal_axis_deg
            );
            assert_eq!(s.slope_covariance_xy > 0.0, want > 0.0);
        }
    }

    #[test]
    fn periodogram_sinusoid_peaks_at_its_wave_vector() {
        let (n, l) = (64, 2.0);
        let dx = l / n as f64;
        let g = grid_of(n, n, dx, dx, |x, _| (2.0 * PI * 5.0 * x / l).cos());
        let spec = periodogram(&g, l);
        let &(mx, my, _) = spec
            .modes
            .iter()
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .unwrap();
        assert_eq!((mx, my), (5, 0));
        // Half plane, inside Nyquist (|m| < 32), all of it once.
        assert_eq!(spec.modes.len(), 31 + 31 * 63);
        for &(mx, my, p) in &spec.modes {
            assert!(my > 0 || (my == 0 && mx > 0), "({mx}, {my})");
            assert!(mx.abs() < 32 && my < 32, "({mx}, {my})");
            assert!(p >= 0.0);
        }
        // The Hann window spreads the line over bins (4..6, −1..1) only, none on the DC or
        // Nyquist lines, so Parseval holds exactly: 2 Σ P = nx·ny·Σ(w z)² / Σw².
        let total: f64 = 2.0 * spec.modes.iter().map(|m| m.2).sum::<f64>();
        assert!((parseval(&g) - total).abs() < 1e-9 * total, "{total}");
    }

    /// nx·ny·Σ(w z')² / Σw² − (Σ w z')² / Σw², z' = z − mean: the sum of the periodogram over
    /// all DFT bins but (0, 0).
    fn parseval(g: &Grid) -> f64 {
        let w = |i: usize, n: usize| (PI * (i as f64 + 0.5) / n as f64).sin().powi(2);
        let mean = g.z.iter().sum::<f64>() / g.z.len() as f64;
        let (mut s1, mut s2, mut e) = (0.0, 0.0, 0.0);
        for (k, v) in g.z.iter().enumerate() {
            let wk = w(k % g.nx, g.nx) * w(k / g.nx, g.ny);
            s1 += wk * (v - mean);
            s2 += (wk * (v - mean)).powi(2);
            e += wk * wk;
        }
        ((g.nx * g.ny) as f64 * s2 - s1 * s1) / e
    }

    #[test]
    fn periodogram_keeps_parseval_on_an_odd_grid() {
        // With n odd no bin lies on the Nyquist edge, so the half plane holds every bin but DC.
        let g = noise(45, 45, 9);
        let spec = periodogram(&g, 45.0 * 0.1);
        assert_eq!(spec.modes.len(), 22 + 22 * 45);
        let total: f64 = 2.0 * spec.modes.iter().map(|m| m.2).sum::<f64>();
        let want = parseval(&g);
        assert!((total - want).abs() < 1e-9 * want, "{total} vs {want}");
    }

    /// The periodogram at signed bin (kx, ky) by a direct DFT sum (no FFT).
    fn raw(g: &Grid, kx: i64, ky: i64) -> f64 {
        let w = |i: usize, n: usize| (PI * (i as f64 + 0.5) / n as f64).sin().powi(2);
        let mean = g.z.iter().sum::<f64>() / g.z.len() as f64;
        let (mut re, mut im, mut e) = (0.0, 0.0, 0.0);
        for (k, v) in g.z.iter().enumerate() {
            let (i, j) = (k % g.nx, k / g.nx);
            let wk = w(i, g.nx) * w(j, g.ny);
            let phase = -2.0
                * PI
                * ((kx * i as i64) as f64 / g.nx as f64 + (ky * j as i64) as f64 / g.ny as f64);
            re += wk * (v - mean) * phase.cos();
            im += wk * (v - mean) * phase.sin();
            e += wk * wk;
        }
        (re * re + im * im) / e
    }

    fn power_at(s: &MapSpectrum, mx: i32, my: i32) -> f64 {
        s.modes
            .iter()
            .find(|m| (m.0, m.1) == (mx, my))
            .map(|m| m.2)
            .unwrap()
    }

    #[test]
    fn periodogram_interpolates_bilinearly_between_bins() {
        // 32 × 24 map, pitch 0.1; tile = 6.4 puts mode m at bins (mx/2, 3·my/8).
        let g = noise(32, 24, 4);
        let s = periodogram(&g, 6.4);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-300);
        for mx in [-7, 2, 5] {
            assert!(
                close(power_at(&s, 2 * mx, 8), raw(&g, mx as i64, 3)),
                "{mx}"
            );
            let mid = (raw(&g, mx as i64, 3) + raw(&g, mx as i64 + 1, 3)) / 2.0;
            assert!(close(power_at(&s, 2 * mx + 1, 8), mid), "{mx}");
        }
        let mid = (raw(&g, 4, 0) + raw(&g, 5, 0)) / 2.0;
        assert!(close(power_at(&s, 9, 0), mid));
        let four = (raw(&g, 1, 1) + raw(&g, 2, 1) + raw(&g, 1, 2) + raw(&g, 2, 2)) / 4.0;
        assert!(close(power_at(&s, 3, 4), four));
        // Up to the Nyquist bin (16 ≡ −16) of an even axis.
        let edge = (raw(&g, 15, 3) + raw(&g, 16, 3)) / 2.0;
        assert!(close(power_at(&s, 31, 8), edge));
        // Band: |mx|·0.2 < 6.4 and |my|·0.2 < 6.4.
        assert!(!s.modes.iter().any(|m| m.0.abs() >= 32 || m.1 >= 32));
        assert!(s.modes.iter().any(|m| (m.0, m.1) == (-31, 31)));
    }

    #[test]
    fn periodogram_clamps_at_the_nyquist_edge_of_an_odd_axis() {
        // 45 × 45 map, pitch 0.1, tile 18: mode 89 sits at bin 22.25, past the last bin 22.
        let g = noise(45, 45, 8);
        let s = periodogram(&g, 18.0);
        let edge = raw(&g, 22, 1);
        let wrapped = 0.75 * edge + 0.25 * raw(&g, -22, 1);
        let got = power_at(&s, 89, 4);
        assert!((got - edge).abs() <= 1e-9 * edge, "{got} vs {edge}");
        assert!(
            (got - wrapped).abs() > 1e-6 * edge,
            "the test needs P(22, 1) ≠ P(−22, 1)"
        );
        assert!(!s.modes.iter().any(|m| m.0.abs() >= 90));
    }

    #[test]
    fn periodogram_modes_fill_the_half_plane_inside_nyquist() {
        // |mx| < 3.7/(2·0.1) = 18.5, |my| < 3.7/(2·0.2) = 9.25.
        let mut g = noise(30, 20, 2);
        g.dy = 0.2;
        let s = periodogram(&g, 3.7);
        assert_eq!(s.modes.len(), 18 + 9 * 37);
        let mut last = (i32::MIN, i32::MIN);
        for &(mx, my, p) in &s.modes {
            assert!(my > 0 || (my == 0 && mx > 0));
            assert!(mx.abs() <= 18 && (0..=9).contains(&my));
            assert!(p >= 0.0 && p.is_finite());
            assert!((my, mx) > last, "sorted by my then mx");
            last = (my, mx);
        }
        assert!(periodogram(&g, 0.0).modes.is_empty());
    }

    #[test]
    fn sample_hits_pixel_centres_and_midpoints() {
        let g = noise(7, 5, 1);
        let (dx, dy) = (0.1, 0.3);
        let g = Grid { dy, ..g };
        for wrap in [Wrap::Periodic, Wrap::Mirror] {
            for j in 0..5 {
                for i in 0..7 {
                    let (x, y) = (i as f64 * dx, j as f64 * dy);
                    assert_eq!(
                        sample(&g, wrap, x, y),
                        g.z[j * 7 + i],
                        "{wrap:?} ({i}, {j})"
                    );
                    if i + 1 < 7 {
                        let mid = (g.z[j * 7 + i] + g.z[j * 7 + i + 1]) / 2.0;
                        let got = sample(&g, wrap, (i as f64 + 0.5) * dx, y);
                        assert!((got - mid).abs() < 1e-12, "{wrap:?}");
                    }
                    if j + 1 < 5 {
                        let mid = (g.z[j * 7 + i] + g.z[(j + 1) * 7 + i]) / 2.0;
                        let got = sample(&g, wrap, x, (j as f64 + 0.5) * dy);
                        assert!((got - mid).abs() < 1e-12, "{wrap:?}");
                    }
                }
            }
        }
        assert!(sample(&g, Wrap::Periodic, f64::NAN, 0.0).is_nan());
    }

    #[test]
    fn sample_periodic_wraps_at_the_map_side() {
        let g = noise(7, 5, 2);
        let (px, py) = period(&g, Wrap::Periodic);
        assert!((px - 0.7).abs() < 1e-15 && (py - 0.5).abs() < 1e-15);
        let mut r = Pcg64Mcg::new(77);
        for _ in 0..200 {
            let (x, y) = (r.random::<f64>() * px, r.random::<f64>() * py);
            let a = sample(&g, Wrap::Periodic, x, y);
            let b = sample(&g, Wrap::Periodic, x + px, y - 2.0 * py);
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        // Between the last column and the first.
        let seam = (g.z[6] + g.z[0]) / 2.0;
        assert!((sample(&g, Wrap::Periodic, 0.65, 0.0) - seam).abs() < 1e-12);
        assert!((sample(&g, Wrap::Periodic, -0.05, 0.0) - seam).abs() < 1e-12);
    }

    #[test]
    fn sample_mirror_reflects_about_the_end_pixels() {
        let g = noise(7, 5, 3);
        let (px, py) = period(&g, Wrap::Mirror);
        assert!((px - 1.2).abs() < 1e-12 && (py - 0.8).abs() < 1e-12);
        let end = 0.6; // (nx − 1)·dx
        let mut r = Pcg64Mcg::new(78);
        for _ in 0..200 {
            let (x, y) = (r.random::<f64>() * px, r.random::<f64>() * py);
            let a = sample(&g, Wrap::Mirror, x, y);
            assert!((a - sample(&g, Wrap::Mirror, -x, y)).abs() < 1e-12);
            assert!((a - sample(&g, Wrap::Mirror, x, -y)).abs() < 1e-12);
            assert!((a - sample(&g, Wrap::Mirror, x + px, y + py)).abs() < 1e-12);
            let s = x / 10.0;
            let (l, rr) = (
                sample(&g, Wrap::Mirror, end - s, y),
                sample(&g, Wrap::Mirror, end + s, y),
            );
            assert!((l - rr).abs() < 1e-12, "reflection about the last column");
        }
        // Continuous across the seam, and the last column is not repeated.
        let (a, b) = (
            sample(&g, Wrap::Mirror, end - 1e-9, 0.0),
            sample(&g, Wrap::Mirror, end + 1e-9, 0.0),
        );
        assert!((a - b).abs() < 1e-6);
        assert_eq!(sample(&g, Wrap::Mirror, end + 0.1, 0.0), g.z[5]);
        assert_eq!(sample(&g, Wrap::Mirror, -0.1, 0.0), g.z[1]);
    }
}
