//! accuracy.png: lobe error and error against the reference versus tracing time, log–log, with
//! the 1/√N line through the smallest run.

use super::axes::{Axes, AxesSpec, Mark, along};
use super::canvas::{self, palette};
use crate::error::Result;
use plotters::prelude::*;
use std::path::Path;

/// One run of a ray-count study, as the figure draws it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccuracyPoint {
    /// Rays per incident direction.
    pub rays: u64,
    /// Tracing time, seconds (runs with 0 are not drawn).
    pub trace_s: f64,
    /// The lobe's relative standard error.
    pub rel_stderr: f64,
    /// Error against the reference, if this run is not the reference.
    pub ref_error: Option<f64>,
    /// What the reference is ("exact", "independent" or "largest"), for the legend.
    pub reference: &'static str,
    /// The beam's sampling: one pair of curves per sampling.
    pub sampling: &'static str,
    /// The effects simulated ([`crate::run::accuracy::EffectSet::name`]): one panel per set.
    pub effects: &'static str,
}

/// Log-scale ticks at 1, 2 and 5 times each power of ten inside `[lo, hi]` (log10 units).
fn ticks_125(lo: f64, hi: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for k in (lo.floor() as i32)..=(hi.ceil() as i32) {
        for m in [1.0f64, 2.0, 5.0] {
            let t = f64::from(k) + m.log10();
            if (lo - 1e-9..=hi + 1e-9).contains(&t) {
                out.push(t);
            }
        }
    }
    out
}

/// A ray count as a tick label in one notation throughout: 500, 20k, 1M.
fn count_label(n: f64) -> String {
    let n = n.round();
    let trim = |v: f64| {
        let s = format!("{v:.1}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    if n >= 1e6 {
        format!("{}M", trim(n / 1e6))
    } else if n >= 1e3 {
        format!("{}k", trim(n / 1e3))
    } else {
        trim(n)
    }
}

/// A relative error as a percentage tick label: 0.5 %, 5 %, 50 %.
fn percent_label(v: f64) -> String {
    let p = 100.0 * v;
    let s = if p >= 1.0 {
        format!("{p:.0}")
    } else {
        let s = format!("{p:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    format!("{s} %")
}

/// The data's range in log10 units, widened by a margin so that no marker sits on the frame.
fn log_range(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    // At least a factor of 2 (0.3 in log10) is shown, and 8 % of the span on each side.
    let pad = (0.08 * (hi - lo)).max(0.06);
    let (lo, hi) = (lo - pad, hi + pad);
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo)).max(0.15);
    (mid - half, mid + half)
}

/// Height of the note under the axes.
const NOTE_H: i32 = 40;

/// Renders a ray-count study (`rows`, one per ray count) to `path` (and its SVG twin).
///
/// Both axes are logarithmic with ticks at 1, 2 and 5 per decade, ray counts written as 20k
/// and errors as percentages. Each run's tracing time stands at the top of the plot above its
/// ray count, away from the curves. Against the largest run as the reference, a note says that
/// the curve is correlated with its reference: the smaller runs are prefixes of the largest
/// run's ray stream, so in expectation their error against it is their true error times
/// √(1 − N / N_ref) (the variance of a prefix's mean less the whole stream's is σ²(1/N − 1/N_ref)).
pub fn render_accuracy(title: &str, rows: &[AccuracyPoint], path: &Path) -> Result<()> {
    let rays: Vec<&AccuracyPoint> = rows.iter().filter(|r| r.trace_s > 0.0).collect();
    // One panel per effect set, in the order the rows give them, two to a row.
    let mut sets: Vec<&'static str> = Vec::new();
    for r in &rays {
        if !sets.contains(&r.effects) {
            sets.push(r.effects);
        }
    }
    if sets.is_empty() {
        sets.push("scene");
    }
    let cols = sets.len().min(2);
    let grid_rows = sets.len().div_ceil(2);
    let size = (900 * cols as u32, 620 * grid_rows as u32);
    canvas::render_png(path, size, |root| {
        let areas = root.split_evenly((grid_rows, cols));
        for (area, set) in areas.iter().zip(&sets) {
            let of_set: Vec<&AccuracyPoint> =
                rays.iter().copied().filter(|r| r.effects == *set).collect();
            let heading = if sets.len() > 1 || *set != "scene" {
                format!("{title}, effects: {set}")
            } else {
                title.to_string()
            };
            panel(area, &heading, &of_set)?;
        }
        Ok(())
    })
}

/// One effect set's curves (`rays`) on `root`, headed "What accuracy costs: `title`".
fn panel(root: &canvas::Area, title: &str, rays: &[&AccuracyPoint]) -> canvas::DrawResult {
    let lx = |r: &AccuracyPoint| (r.rays as f64).log10();
    let ly = |v: f64| v.max(1e-12).log10();
    let xs: Vec<f64> = rays.iter().map(|r| lx(r)).collect();
    let ys: Vec<f64> = rays
        .iter()
        .flat_map(|r| [Some(r.rel_stderr), r.ref_error])
        .flatten()
        .filter(|v| v.is_finite() && *v > 0.0)
        .map(ly)
        .collect();
    let (x0, x1) = log_range(&xs);
    let (y0, y1) = log_range(&ys);
    let xt = ticks_125(x0, x1);
    let yt = ticks_125(y0, y1);
    let xfmt = |v: f64| count_label(10f64.powf(v));
    let yfmt = |v: f64| percent_label(10f64.powf(v));
    let heading = format!("What accuracy costs: {title}");
    let (_, h) = root.dim_in_pixel();
    let (plot, note) = root.split_vertically(h as i32 - NOTE_H);
    let ax = Axes::draw(
        &plot,
        &AxesSpec {
            heading: &heading,
            x: (x0, x1),
            y: (y0, y1),
            xticks: &xt,
            yticks: &yt,
            xfmt: &xfmt,
            yfmt: &yfmt,
            xlabel: "rays per incident direction (log scale); along the top: each run's tracing time",
            ylabel: "relative lobe error (log scale)",
        },
    )?;
    let root = &plot;
    // One pair of curves per sampling, in the order the rows give them.
    let mut modes: Vec<&'static str> = Vec::new();
    for r in rays {
        if !modes.contains(&r.sampling) {
            modes.push(r.sampling);
        }
    }
    let several = modes.len() > 1;
    let grey = RGBColor(150, 150, 150);
    let reference = rays.first().map_or("reference", |r| r.reference);
    let mut legend = Vec::new();
    let mut pts = Vec::new();
    let mut any_re = false;
    for (k, mode) in modes.iter().enumerate() {
        let of_mode = || rays.iter().filter(|r| r.sampling == *mode);
        // Errors that are not defined (infinite: no bin with two paths) are not drawn.
        let se: Vec<(f64, f64)> = of_mode()
            .filter(|r| r.rel_stderr.is_finite())
            .map(|r| (lx(r), ly(r.rel_stderr)))
            .collect();
        let re: Vec<(f64, f64)> = of_mode()
            .filter_map(|r| {
                r.ref_error
                    .filter(|e| e.is_finite())
                    .map(|e| (lx(r), ly(e)))
            })
            .collect();
        let (cs, ce) = if several {
            (palette(k), palette(k))
        } else {
            (palette(0), palette(1))
        };
        if let (0, Some(&(x, y)), Some(&(xe, _))) = (k, se.first(), se.last()) {
            // 1/√N through the first sampling's smallest run: slope −1/2 in log–log.
            ax.dashed(root, (x, y), (xe, y - 0.5 * (xe - x)), grey)?;
        }
        // The reported standard error: a thin line through open circles; the measured
        // error: a thick line through filled ones.
        ax.line(root, &se, cs.stroke_width(1))?;
        for &p in se.iter() {
            root.draw(&Circle::new(ax.map(p), 4, cs.stroke_width(1)))?;
        }
        ax.line(root, &re, ce.stroke_width(2))?;
        for &p in re.iter() {
            root.draw(&Circle::new(ax.map(p), 4, ce.filled()))?;
        }
        let prefix = if several {
            format!("{mode}: ")
        } else {
            String::new()
        };
        legend.push((
            format!("{prefix}standard error (energy-weighted)"),
            Mark::Dot(cs),
        ));
        if !re.is_empty() {
            any_re = true;
            let name = match reference {
                "largest" => "error against the largest run (correlated, see below)".into(),
                "independent" => "error against an independent run (its noise removed)".into(),
                r => format!("error against the {r} reference"),
            };
            legend.push((format!("{prefix}{name}"), Mark::Line(ce)));
        }
        pts.extend(along(&se, 16));
        pts.extend(along(&re, 16));
    }
    legend.push((
        "1/√N through the smallest run".to_string(),
        Mark::Dashed(grey),
    ));
    // The tracing times hold the top; of the lower corners the legend takes the one that
    // covers least of the lines (errors fall toward the lower right: usually the left).
    ax.legend_clear_among(root, &legend, &pts, &[(false, true), (true, true)])?;
    // Tracing time of each run along the top of the plot, above its ray count.
    let small = canvas::font(11.0);
    let y = ax.top + 4;
    // With several samplings, the first one's times (the others' differ by little and would
    // overprint them; accuracy.csv has every run's).
    let first = rays.first().map(|r| r.sampling);
    for r in rays.iter().filter(|r| Some(r.sampling) == first) {
        let (px, _) = ax.map((lx(r), y0));
        let t = format!("{:.2} s", r.trace_s);
        root.draw(&PathElement::new(
            vec![(px, ax.top), (px, ax.top + 3)],
            grey,
        ))?;
        canvas::text_centred(root, &t, (px, y), &small)?;
    }
    if reference == "largest" && any_re {
        let lines = [
            "The reference is the largest run (N_ref rays) and every smaller run is a prefix of its ray stream, so",
            "the error against it is correlated with it: in expectation the true error times √(1 − N / N_ref).",
        ];
        for (k, l) in lines.iter().enumerate() {
            canvas::text(&note, l, (ax.left, 4 + 16 * k as i32), &small)?;
        }
    }
    Ok(())
}
