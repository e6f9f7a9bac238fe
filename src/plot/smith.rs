//! smith.png: the single-scattering albedo gap (simulated − Beckmann + Smith at the measured α)
//! against the incident angle, one line per α with ±2σ error bars; the height-correlated model
//! in the left panel, the separable model in the right one, each with the zero line dashed.
//!
//! The input is plain series (the study that computes them lives in `crate::run::smith`).

use super::axes::{self, Axes, AxesSpec, Mark, along};
use super::canvas::{self, Area, DrawResult, font, palette, text_centred, tick_label};
use crate::Result;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One α's albedo gap across incident angles.
#[derive(Debug, Clone, PartialEq)]
pub struct GapSeries {
    /// Legend text, e.g. "α = 0.3 (measured 0.297)".
    pub label: String,
    /// Incident polar angles, degrees.
    pub theta: Vec<f64>,
    /// Albedo gap at each angle.
    pub gap: Vec<f64>,
    /// Standard error of each gap; the bars are ±2 of them.
    pub stderr: Vec<f64>,
}

/// Pixel size of smith.png.
pub const SIZE: (u32, u32) = (1400, 620);

/// Renders smith.png to `path`: `correlated` (gaps against height-correlated Smith) on the
/// left, `separable` on the right.
pub fn render_smith(
    title: &str,
    correlated: &[GapSeries],
    separable: &[GapSeries],
    path: &Path,
) -> Result<()> {
    canvas::render_png(path, SIZE, |root| {
        let w = root.dim_in_pixel().0 as i32;
        text_centred(
            root,
            &format!("Single scattering against Smith: {title}"),
            (w / 2, 10),
            &font(18.0),
        )?;
        let body = root.margin(36, 0, 0, 0);
        let (left, right) = body.split_horizontally(body.dim_in_pixel().0 / 2);
        // Both panels share the y range so that the two models read against each other.
        let (y0, y1, yt) = gap_axis(correlated.iter().chain(separable));
        panel(&left, HEADINGS[0], correlated, (y0, y1, &yt), true)?;
        panel(&right, HEADINGS[1], separable, (y0, y1, &yt), true)
    })
}

/// The panels' headings: height-correlated, then separable.
const HEADINGS: [&str; 2] = [
    "albedo − height-correlated Smith",
    "albedo − separable Smith",
];

/// The single-panel figures [`render_smith_panels`] writes: the height-correlated panel, then
/// the separable one.
pub fn smith_panel_names() -> [String; 2] {
    ["correlated", "separable"].map(|k| super::panel_name("smith", k))
}

/// Writes each panel of smith.png as a figure of its own, a paper's column wide
/// ([`super::COLUMN_W`]), into `dir` ([`smith_panel_names`], PNG and SVG), on the y range the
/// two share in smith.png, with the legend under the frame. Returns the paths written, PNG then
/// SVG.
pub fn render_smith_panels(
    correlated: &[GapSeries],
    separable: &[GapSeries],
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let (y0, y1, yt) = gap_axis(correlated.iter().chain(separable));
    let mut written = Vec::new();
    for ((name, heading), series) in smith_panel_names()
        .iter()
        .zip(HEADINGS)
        .zip([correlated, separable])
    {
        let path = dir.join(name);
        axes::render_column(&path, &legend(series), &[], |area| {
            panel(area, heading, series, (y0, y1, &yt), false)
        })?;
        written.extend(canvas::png_and_svg(path));
    }
    Ok(written)
}

/// A y range holding every gap ± 2σ and 0, with round ticks.
fn gap_axis<'a>(series: impl Iterator<Item = &'a GapSeries>) -> (f64, f64, Vec<f64>) {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for s in series {
        for (g, e) in s.gap.iter().zip(&s.stderr) {
            let e = if e.is_finite() { 2.0 * e } else { 0.0 };
            if g.is_finite() {
                lo = lo.min(g - e);
                hi = hi.max(g + e);
            }
        }
    }
    if hi - lo <= 0.0 {
        (lo, hi) = (-0.01, 0.01);
    }
    let pad = 0.05 * (hi - lo);
    let step = canvas::nice_step(hi - lo + 2.0 * pad, 6);
    let lo = ((lo - pad) / step).floor() * step;
    let hi = ((hi + pad) / step).ceil() * step;
    let n = ((hi - lo) / step).round() as i64;
    let ticks = (0..=n).map(|i| lo + i as f64 * step).collect();
    (lo, hi, ticks)
}

/// The legend of a panel: each α's line and the zero line.
fn legend(series: &[GapSeries]) -> Vec<(String, Mark)> {
    let mut legend = axes::palette_lines(series.iter().map(|s| &s.label));
    legend.push(("no gap".to_string(), Mark::Dashed(GREY)));
    legend
}

const GREY: RGBColor = RGBColor(120, 120, 120);

/// One panel; its legend in the corner that hides the least of the data when `corner_legend`
/// (else the caller draws it).
fn panel(
    area: &Area,
    heading: &str,
    series: &[GapSeries],
    y: (f64, f64, &[f64]),
    corner_legend: bool,
) -> DrawResult {
    let xt: Vec<f64> = (0..=6).map(|k| 15.0 * k as f64).collect();
    let yfmt = |v: f64| tick_label(if v.abs() < 1e-12 { 0.0 } else { v });
    let ax = Axes::draw(
        area,
        &AxesSpec {
            heading,
            x: (0.0, 90.0),
            y: (y.0, y.1),
            xticks: &xt,
            yticks: y.2,
            xfmt: &tick_label,
            yfmt: &yfmt,
            xlabel: "θi (degrees)",
            ylabel: "albedo gap, ±2σ",
        },
    )?;
    ax.dashed(area, (0.0, 0.0), (90.0, 0.0), GREY)?;
    let mut drawn: Vec<(f64, f64)> = Vec::new();
    let n = series.len().max(1) as f64;
    for (k, s) in series.iter().enumerate() {
        let c = palette(k);
        // Each α is shifted by a fraction of a degree so that overlapping bars stay readable.
        let dx = 0.6 * (k as f64 - (n - 1.0) / 2.0);
        let pts: Vec<(f64, f64)> = s
            .theta
            .iter()
            .zip(&s.gap)
            .map(|(&t, &g)| (t + dx, g))
            .collect();
        ax.line(area, &pts, c.stroke_width(2))?;
        drawn.extend(along(&pts, 8));
        for (&(t, g), &e) in pts.iter().zip(&s.stderr) {
            if !(t.is_finite() && g.is_finite()) {
                continue;
            }
            if e.is_finite() && e > 0.0 {
                let (a, b) = (ax.map((t, g - 2.0 * e)), ax.map((t, g + 2.0 * e)));
                area.draw(&PathElement::new(vec![a, b], c.stroke_width(1)))?;
                for p in [a, b] {
                    area.draw(&PathElement::new(
                        vec![(p.0 - 4, p.1), (p.0 + 4, p.1)],
                        c.stroke_width(1),
                    ))?;
                }
            }
            area.draw(&Circle::new(ax.map((t, g)), 3, c.filled()))?;
        }
    }
    if corner_legend {
        ax.legend_clear(area, &legend(series), &drawn)?;
    }
    Ok(())
}
