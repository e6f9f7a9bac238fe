//! sweep.png: how the lobe changes with roughness, and how well the fitted models follow.
//!
//! The top of the picture is a grid of polar lobe plots (as in lobes.png, plane of incidence),
//! one per α in the order given, each with its overlays. Below are two plots:
//! - the fitted exponents against 2/α² − 2, with ±1 standard error bars from the fits and fits
//!   held at a bound of the exponent's search drawn hollow (their exponent is not a
//!   measurement); both axes are logarithmic when every value is positive:
//!   - Blinn-Phong's, with the line n = 2/α² − 2: Walter et al.'s Blinn-Phong exponent
//!     equivalent to Beckmann α (the half-vector lobes agree near their peak);
//!   - the energy-normalised Phong exponent, with the line n = (2/α² − 2)/4. Phong's lobe is
//!     (r·wo)ⁿ about the mirror direction r, and at normal incidence the half vector lies
//!     halfway between n and wo, so θh = θr/2: (cos θr)ⁿ ≈ 1 − n θr²/2 and (cos θh)ᵐ ≈
//!     1 − m θr²/8 have the same curvature at the peak when n = m/4. Away from normal
//!     incidence the two lobes differ in shape, so the whole-table Phong fit is expected
//!     near this line, not on it.
//! - each model's fit error against α, one line per model.
//!
//! All inputs are plain data supplied by the caller (the fits live elsewhere).

use super::axes::{self, Axes, AxesSpec, Mark, along};
use super::canvas::{self, Area, DrawResult, font, palette, text_centred, tick_label};
use super::lobes::{LobeOptions, LobePanel, draw_polar};
use crate::Result;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One α of the sweep: its plane-of-incidence lobe and overlays.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepLobe {
    /// The surface's Beckmann α (the sweep's requested value), shown in the panel's heading.
    pub alpha: f64,
    /// θi of the slice shown (marks the light and mirror directions).
    pub theta_i_deg: f64,
    /// The plane-of-incidence slice and the model curves drawn over it.
    pub panel: LobePanel,
}

/// One model's fit errors across α.
#[derive(Debug, Clone, PartialEq)]
pub struct FitErrors {
    /// The model's legend label.
    pub name: String,
    /// (α, error), ordered by α.
    pub points: Vec<(f64, f64)>,
}

/// One α's fitted exponent (Blinn-Phong's or Phong's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExponentPoint {
    /// The measured α.
    pub alpha: f64,
    /// The fitted exponent.
    pub n: f64,
    /// Its standard error, when the fit gives one.
    pub stderr: Option<f64>,
    /// The fit ended at a bound of the exponent's search range.
    pub at_bound: bool,
}

/// Everything sweep.png shows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SweepData {
    /// The polar lobe panels, drawn in this order, four per row.
    pub lobes: Vec<SweepLobe>,
    /// The fitted Blinn-Phong exponents, by α.
    pub blinn_phong: Vec<ExponentPoint>,
    /// The fitted (energy-normalised) Phong exponents, by α.
    pub phong: Vec<ExponentPoint>,
    /// One line per model in the fit-error plot, against α.
    pub fit_errors: Vec<FitErrors>,
    /// What the fit error is (axis label), e.g. "RMS relative error".
    pub error_label: String,
    /// (α, error) of a model equal to the truth, from the tables' standard errors alone
    /// ([`crate::compare::bins::noise_rel_rms`]): drawn dashed as the noise floor.
    pub noise_floor: Vec<(f64, f64)>,
}

const POLAR_W: u32 = 470;
const ROW_H: u32 = 320;
const PLOT_H: u32 = 380;
const TITLE_H: u32 = 40;
const COLUMNS: usize = 4;

/// Pixel size of sweep.png for `n` lobes.
pub fn sweep_size(n: usize) -> (u32, u32) {
    let cols = n.clamp(1, COLUMNS) as u32;
    let rows = n.div_ceil(COLUMNS) as u32;
    ((cols * POLAR_W).max(1100), TITLE_H + rows * ROW_H + PLOT_H)
}

/// Renders sweep.png to `path`.
pub fn render_sweep(title: &str, data: &SweepData, opts: &LobeOptions, path: &Path) -> Result<()> {
    let n = data.lobes.len();
    canvas::render_png(path, sweep_size(n), |root| {
        let w = root.dim_in_pixel().0 as i32;
        text_centred(
            root,
            &format!("Roughness sweep: {title}"),
            (w / 2, 12),
            &font(18.0),
        )?;
        let rows = n.div_ceil(COLUMNS) as u32;
        let (grid, plots) = root.margin(TITLE_H, 0, 0, 0).split_vertically(rows * ROW_H);
        for (k, lobe) in data.lobes.iter().enumerate() {
            let (col, row) = ((k % COLUMNS) as i32, (k / COLUMNS) as i32);
            let cell = grid.margin(row * ROW_H as i32, 0, col * POLAR_W as i32, 0);
            let (cell, _) = cell.split_horizontally(POLAR_W);
            let (cell, _) = cell.split_vertically(ROW_H);
            let head = format!(
                "α = {}, θi = {}°",
                canvas::short(lobe.alpha),
                canvas::short(lobe.theta_i_deg)
            );
            draw_polar(&cell, &lobe.panel, &head, Some(lobe.theta_i_deg), opts)?;
        }
        let (left, right) = plots.split_horizontally(plots.dim_in_pixel().0 / 2);
        draw_exponents(&left, data, true)?;
        draw_errors(&right, data, true)?;
        Ok(())
    })
}

/// The single-panel figures [`render_sweep_panels`] writes for `data`: each lobe
/// (`panel-sweep-a<α>`, in sweep.png's order), then the exponent plot (`panel-sweep-exponents`)
/// and the fit-error plot (`panel-sweep-errors`).
pub fn sweep_panel_names(data: &SweepData) -> Vec<String> {
    data.lobes
        .iter()
        .map(|l| format!("a{}", canvas::short(l.alpha)))
        .chain(["exponents".to_string(), "errors".to_string()])
        .map(|k| super::panel_name("sweep", &k))
        .collect()
}

/// Writes each panel of sweep.png as a figure of its own, a paper's column wide
/// ([`super::COLUMN_W`]), into `dir` ([`sweep_panel_names`], PNG and SVG): the lobes as
/// [`super::lobes::render_lobe_panels`] draws a polar panel, the two plots with their legends
/// under the frame. Returns the paths written, PNG then SVG.
pub fn render_sweep_panels(
    data: &SweepData,
    opts: &LobeOptions,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let names = sweep_panel_names(data);
    let mut written = Vec::new();
    let mut push = |path: PathBuf| written.extend(canvas::png_and_svg(path));
    for (lobe, name) in data.lobes.iter().zip(&names) {
        let path = dir.join(name);
        let head = format!(
            "α = {}, θi = {}°",
            canvas::short(lobe.alpha),
            canvas::short(lobe.theta_i_deg)
        );
        canvas::render_png(&path, super::lobes::polar_panel_size(&lobe.panel), |area| {
            draw_polar(area, &lobe.panel, &head, Some(lobe.theta_i_deg), opts)
        })?;
        push(path);
    }
    let n = data.lobes.len();
    let path = dir.join(&names[n]);
    axes::render_column(&path, &exponent_legend(data), &[], |area| {
        draw_exponents(area, data, false)
    })?;
    push(path);
    let path = dir.join(&names[n + 1]);
    axes::render_column(&path, &error_legend(data), &[], |area| {
        draw_errors(area, data, false)
    })?;
    push(path);
    Ok(written)
}

/// An axis over `values`: (lo, hi, ticks) in plotted units (log10 when `log`).
fn axis(values: &[f64], log: bool) -> (f64, f64, Vec<f64>) {
    let finite: Vec<f64> = values
        .iter()
        .copied()
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .collect();
    if log {
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() {
            (lo.log10().floor(), hi.log10().ceil())
        } else {
            (0.0, 1.0)
        };
        let hi = if hi <= lo { lo + 1.0 } else { hi };
        (lo, hi, (lo as i32..=hi as i32).map(f64::from).collect())
    } else {
        let hi = finite.iter().copied().fold(0.0, f64::max);
        let hi = if hi > 0.0 {
            canvas::nice_ceil(hi * 1.05)
        } else {
            1.0
        };
        let step = canvas::nice_step(hi, 5);
        (
            0.0,
            hi,
            (0..=((hi / step).round() as usize))
                .map(|i| i as f64 * step)
                .collect(),
        )
    }
}

fn no_data(area: &Area, what: &str) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    text_centred(area, what, (w as i32 / 2, h as i32 / 2), &font(14.0))
}

const GREY: RGBColor = RGBColor(150, 150, 150);
const FLOOR: RGBColor = RGBColor(120, 120, 120);

/// The exponent plot's two series: (name, points, colour, the reference's divisor of 2/α² − 2).
fn exponent_series(data: &SweepData) -> [(&'static str, &[ExponentPoint], RGBColor, f64); 2] {
    [
        ("Blinn-Phong", &data.blinn_phong, palette(2), 1.0),
        ("Phong", &data.phong, palette(0), 4.0),
    ]
}

/// The exponent plot's legend.
fn exponent_legend(data: &SweepData) -> Vec<(String, Mark)> {
    let mut legend = Vec::new();
    for (name, points, c, div) in exponent_series(data) {
        if points.is_empty() {
            continue;
        }
        legend.push((format!("{name} fit, ±1 s.e."), Mark::Dot(c)));
        legend.push(if div == 1.0 {
            (
                "n = 2/α² − 2 (Walter et al.)".to_string(),
                Mark::Dashed(GREY),
            )
        } else {
            (
                "n = (2/α² − 2)/4 (Phong's, same peak curvature at θi = 0)".to_string(),
                Mark::Dashed(c),
            )
        });
    }
    let all = || data.blinn_phong.iter().chain(&data.phong);
    if all().any(|p| p.at_bound) {
        legend.push(("hollow: at a search bound".to_string(), Mark::Line(GREY)));
    }
    legend
}

/// The fit-error plot's legend.
fn error_legend(data: &SweepData) -> Vec<(String, Mark)> {
    let mut legend = axes::palette_lines(data.fit_errors.iter().map(|s| &s.name));
    if data
        .noise_floor
        .iter()
        .any(|p| p.0.is_finite() && p.1.is_finite())
    {
        legend.push((
            "noise floor: a true model's error, from the standard errors".to_string(),
            Mark::Dashed(FLOOR),
        ));
    }
    legend
}

/// The fitted Blinn-Phong and Phong exponents against 2/α² − 2, each with its reference line;
/// the legend in the corner that hides the least of the points when `corner_legend` (else the
/// caller draws it).
fn draw_exponents(area: &Area, data: &SweepData, corner_legend: bool) -> DrawResult {
    let series = exponent_series(data);
    let pts = |points: &'_ [ExponentPoint]| -> Vec<(f64, ExponentPoint)> {
        points
            .iter()
            .map(|p| (2.0 / (p.alpha * p.alpha) - 2.0, *p))
            .filter(|(x, p)| x.is_finite() && p.n.is_finite())
            .collect()
    };
    let every: Vec<(f64, ExponentPoint)> = series.iter().flat_map(|s| pts(s.1)).collect();
    if every.is_empty() {
        return no_data(area, "fitted exponents: no data");
    }
    let log = every.iter().all(|(x, p)| *x > 0.0 && p.n > 0.0);
    let xs: Vec<f64> = every.iter().map(|(x, _)| *x).collect();
    let (x0, x1, xticks) = axis(&xs, log);
    // The y axis holds the points and both reference lines over the x range.
    let mut ys: Vec<f64> = every.iter().map(|(_, p)| p.n).collect();
    let (xlo, xhi) = if log {
        (10f64.powf(x0), 10f64.powf(x1))
    } else {
        (x0, x1)
    };
    for (_, points, _, div) in &series {
        if !points.is_empty() {
            ys.extend(
                [xlo / div, xhi / div]
                    .into_iter()
                    .filter(|v| !log || *v > 0.0),
            );
        }
    }
    let (y0, y1, yticks) = axis(&ys, log);
    let f = |v: f64| if log { v.log10() } else { v };
    let fmt = move |v: f64| tick_label(if log { 10f64.powf(v) } else { v });
    let ax = Axes::draw(
        area,
        &AxesSpec {
            heading: "fitted exponents",
            x: (x0, x1),
            y: (y0, y1),
            xticks: &xticks,
            yticks: &yticks,
            xfmt: &fmt,
            yfmt: &fmt,
            xlabel: if log {
                "2/α² − 2 (log scale)"
            } else {
                "2/α² − 2"
            },
            ylabel: if log {
                "exponent n (log scale)"
            } else {
                "exponent n"
            },
        },
    )?;
    let mut placed = Vec::new();
    for (_, points, c, div) in series {
        if points.is_empty() {
            continue;
        }
        let line = if div == 1.0 { GREY } else { c };
        // The reference n = (2/α² − 2)/div across the x range, sampled so that a log axis
        // draws it straight where it is straight.
        let reference: Vec<(f64, f64)> = (0..=32)
            .map(|k| {
                let x = x0 + (x1 - x0) * f64::from(k) / 32.0;
                let v = if log { 10f64.powf(x) } else { x };
                (x, v / div)
            })
            .filter(|&(_, n)| !log || n > 0.0)
            .map(|(x, n)| (x, f(n)))
            .filter(|&(_, y)| (y0..=y1).contains(&y))
            .collect();
        for w in reference.windows(2) {
            ax.dashed(area, w[0], w[1], line)?;
        }
        for (x, p) in pts(points) {
            if let Some(se) = p.stderr.filter(|e| e.is_finite() && *e > 0.0) {
                let lo_n = p.n - se;
                let bottom = if log && lo_n <= 0.0 { y0 } else { f(lo_n) };
                let (px, b) = ax.map((f(x), bottom));
                let (_, t) = ax.map((f(x), f(p.n + se)));
                area.draw(&PathElement::new(vec![(px, b), (px, t)], c))?;
            }
            let at = ax.map((f(x), f(p.n)));
            if p.at_bound {
                area.draw(&Circle::new(at, 4, c.stroke_width(2)))?;
            } else {
                area.draw(&Circle::new(at, 4, c.filled()))?;
            }
            placed.push((f(x), f(p.n)));
        }
    }
    if corner_legend {
        ax.legend_clear(area, &exponent_legend(data), &placed)?;
    }
    Ok(())
}

/// Each model's fit error against α, with the noise floor; the legend in the corner that hides
/// the least of the lines when `corner_legend` (else the caller draws it).
fn draw_errors(area: &Area, data: &SweepData, corner_legend: bool) -> DrawResult {
    let (series, floor, label) = (&data.fit_errors, &data.noise_floor, &data.error_label);
    let all = || series.iter().flat_map(|s| s.points.iter()).chain(floor);
    let alphas: Vec<f64> = all().map(|p| p.0).collect();
    let errs: Vec<f64> = all().map(|p| p.1).collect();
    if !alphas.iter().any(|a| a.is_finite()) {
        return no_data(area, "fit errors: no data");
    }
    let (x0, x1, xt) = axis(&alphas, false);
    let (y0, y1, yt) = axis(&errs, false);
    let ax = Axes::draw(
        area,
        &AxesSpec {
            heading: "fit error against α",
            x: (x0, x1),
            y: (y0, y1),
            xticks: &xt,
            yticks: &yt,
            xfmt: &tick_label,
            yfmt: &tick_label,
            xlabel: "α",
            ylabel: if label.is_empty() { "fit error" } else { label },
        },
    )?;
    for (k, s) in series.iter().enumerate() {
        let c = palette(k);
        ax.line(area, &s.points, c.stroke_width(2))?;
        for &p in s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
        {
            area.draw(&Circle::new(ax.map(p), 3, c.filled()))?;
        }
    }
    let floor: Vec<(f64, f64)> = floor
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if !floor.is_empty() {
        for w in floor.windows(2) {
            ax.dashed(area, w[0], w[1], FLOOR)?;
        }
        for &p in &floor {
            area.draw(&Circle::new(ax.map(p), 3, FLOOR.filled()))?;
        }
    }
    if corner_legend {
        let mut pts: Vec<(f64, f64)> = series.iter().flat_map(|s| along(&s.points, 16)).collect();
        pts.extend(along(&floor, 16));
        ax.legend_clear(area, &error_legend(data), &pts)?;
    }
    Ok(())
}
