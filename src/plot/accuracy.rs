//! accuracy.png: lobe error and error against the reference versus tracing time, log–log, with
//! the 1/√N line through the smallest run.

use super::axes::{self, Axes, AxesSpec, Mark, along};
use super::canvas::{self, palette};
use crate::error::Result;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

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

/// A tracing time as a label: `0.43 s`, or in milliseconds below 0.1 s (`3.1 ms`).
fn seconds_label(t: f64) -> String {
    if t < 0.1 {
        format!("{:.1} ms", 1e3 * t)
    } else {
        format!("{t:.2} s")
    }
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

/// The effect sets of `rays`, one panel each, in the order the rows give them.
fn effect_sets(rays: &[&AccuracyPoint]) -> Vec<&'static str> {
    let mut sets: Vec<&'static str> = Vec::new();
    for r in rays {
        if !sets.contains(&r.effects) {
            sets.push(r.effects);
        }
    }
    if sets.is_empty() {
        sets.push("scene");
    }
    sets
}

/// The runs drawn (those with a tracing time) of one effect set.
fn of_set<'a>(rays: &[&'a AccuracyPoint], set: &str) -> Vec<&'a AccuracyPoint> {
    rays.iter().copied().filter(|r| r.effects == set).collect()
}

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
    // One panel per effect set, two to a row.
    let sets = effect_sets(&rays);
    let cols = sets.len().min(2);
    let grid_rows = sets.len().div_ceil(2);
    let size = (900 * cols as u32, 620 * grid_rows as u32);
    canvas::render_png(path, size, |root| {
        let areas = root.split_evenly((grid_rows, cols));
        for (area, set) in areas.iter().zip(&sets) {
            let heading = if sets.len() > 1 || *set != "scene" {
                format!("What accuracy costs: {title}, effects: {set}")
            } else {
                format!("What accuracy costs: {title}")
            };
            let rays = of_set(&rays, set);
            let (_, h) = area.dim_in_pixel();
            let (plot, note) = area.split_vertically(h as i32 - NOTE_H);
            let ax = panel(&plot, &heading, &rays, false)?;
            let small = canvas::font(12.0);
            let width = plot.dim_in_pixel().0 as i32 - ax.left - 18;
            let lines = canvas::wrap(&notes_text(&rays), width, &small);
            for (k, l) in lines.iter().enumerate() {
                canvas::text(&note, l, (ax.left, 4 + 16 * k as i32), &small)?;
            }
        }
        Ok(())
    })
}

/// The single-panel figures [`render_accuracy_panels`] writes for `rows`: one per effect set,
/// `panel-accuracy-<set>`, in accuracy.png's order.
pub fn accuracy_panel_names(rows: &[AccuracyPoint]) -> Vec<String> {
    let rays: Vec<&AccuracyPoint> = rows.iter().filter(|r| r.trace_s > 0.0).collect();
    effect_sets(&rays)
        .iter()
        .map(|set| super::panel_name("accuracy", set))
        .collect()
}

/// Writes each panel of accuracy.png as a figure of its own, a paper's column wide
/// ([`super::COLUMN_W`]), into `dir` ([`accuracy_panel_names`], PNG and SVG): the legend and
/// the notes follow under the frame, and the tracing times stand in two staggered rows where one
/// would overprint. Returns the paths written, PNG then SVG.
pub fn render_accuracy_panels(rows: &[AccuracyPoint], dir: &Path) -> Result<Vec<PathBuf>> {
    let rays: Vec<&AccuracyPoint> = rows.iter().filter(|r| r.trace_s > 0.0).collect();
    let mut written = Vec::new();
    for (set, name) in effect_sets(&rays).iter().zip(accuracy_panel_names(rows)) {
        let path = dir.join(name);
        let rays = of_set(&rays, set);
        let heading = format!("What accuracy costs: {set}");
        let mut notes = vec!["Along the top: each run's tracing time.".to_string()];
        notes.push(notes_text(&rays));
        notes.retain(|n| !n.is_empty());
        axes::render_column(&path, &legend(&rays), &notes, |area| {
            panel(area, &heading, &rays, true).map(|_| ())
        })?;
        written.extend(canvas::png_and_svg(path));
    }
    Ok(written)
}

/// The samplings of `rays`, one pair of curves each, in the order the rows give them.
fn modes(rays: &[&AccuracyPoint]) -> Vec<&'static str> {
    let mut modes: Vec<&'static str> = Vec::new();
    for r in rays {
        if !modes.contains(&r.sampling) {
            modes.push(r.sampling);
        }
    }
    modes
}

/// The colours of a sampling's standard-error and measured-error curves.
fn colours(k: usize, several: bool) -> (RGBColor, RGBColor) {
    if several {
        (palette(k), palette(k))
    } else {
        (palette(0), palette(1))
    }
}

const GREY: RGBColor = RGBColor(150, 150, 150);

/// Whether a run's measured error is drawn (it has a finite one).
fn measured(r: &AccuracyPoint) -> Option<f64> {
    r.ref_error.filter(|e| e.is_finite())
}

/// The legend of one effect set's panel.
fn legend(rays: &[&AccuracyPoint]) -> Vec<(String, Mark)> {
    let modes = modes(rays);
    let several = modes.len() > 1;
    let reference = rays.first().map_or("reference", |r| r.reference);
    let mut legend = Vec::new();
    for (k, mode) in modes.iter().enumerate() {
        let (cs, ce) = colours(k, several);
        let prefix = if several {
            format!("{mode}: ")
        } else {
            String::new()
        };
        legend.push((
            format!("{prefix}standard error (energy-weighted)"),
            Mark::Ring(cs),
        ));
        if rays
            .iter()
            .any(|r| r.sampling == *mode && measured(r).is_some())
        {
            let name = match reference {
                "largest" => "error against the largest run (correlated, see below)".into(),
                "independent" => "error against an independent run (its noise removed)".into(),
                r => format!("error against the {r} reference"),
            };
            legend.push((format!("{prefix}{name}"), Mark::Line(ce)));
        }
    }
    legend.push((
        "1/√N through the smallest run".to_string(),
        Mark::Dashed(GREY),
    ));
    legend
}

/// The note on a reference that is the largest run, as one paragraph; empty otherwise.
fn notes_text(rays: &[&AccuracyPoint]) -> String {
    let largest = rays.first().is_some_and(|r| r.reference == "largest");
    if largest && rays.iter().any(|r| measured(r).is_some()) {
        "The reference is the largest run (N_ref rays) and every smaller run is a prefix of its \
         ray stream, so the error against it is correlated with it: in expectation the true \
         error times √(1 − N / N_ref)."
            .into()
    } else {
        String::new()
    }
}

/// One effect set's curves (`rays`) on `root` under `heading`: with the legend in a lower
/// corner, or without it (`column`, a column figure's legend is drawn below it) and with
/// shorter axis titles. Returns the frame.
fn panel(
    root: &canvas::Area,
    heading: &str,
    rays: &[&AccuracyPoint],
    column: bool,
) -> canvas::DrawResult<Axes> {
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
    // The tracing times hold a strip along the top (two rows where one would overprint):
    // the y range grows by that strip, so that no curve runs under a time.
    let small = canvas::font(12.0);
    let first = rays.first().map(|r| r.sampling);
    let firsts: Vec<&AccuracyPoint> = rays
        .iter()
        .copied()
        .filter(|r| Some(r.sampling) == first)
        .collect();
    let labels: Vec<String> = firsts.iter().map(|r| seconds_label(r.trace_s)).collect();
    // The frame's width before it is drawn (its left edge waits on the y labels, which wait on
    // this range): the area less 120 px, more than the margins of labels up to "0.005 %", so
    // the estimate errs toward staggering.
    let frame_w = root.dim_in_pixel().0 as f64 - 120.0;
    let gaps: Vec<f64> = firsts
        .windows(2)
        .map(|w| (lx(w[1]) - lx(w[0])) / (x1 - x0) * frame_w)
        .collect();
    let touch = gaps.iter().zip(labels.windows(2)).any(|(g, l)| {
        let half = |t: &str| f64::from(canvas::measure(t, &small).0) / 2.0;
        *g < half(&l[0]) + half(&l[1]) + 8.0
    });
    let strip = if touch { 40.0 } else { 24.0 };
    let plot_h = f64::from(Axes::plot_height(root)).max(strip + 1.0);
    let y1 = y0 + (y1 - y0) * plot_h / (plot_h - strip);
    let xt = ticks_125(x0, x1);
    let yt: Vec<f64> = ticks_125(y0, y1)
        .into_iter()
        .filter(|&t| t <= y1 - (y1 - y0) * strip / plot_h)
        .collect();
    let xfmt = |v: f64| count_label(10f64.powf(v));
    let yfmt = |v: f64| percent_label(10f64.powf(v));
    let ax = Axes::draw(
        root,
        &AxesSpec {
            heading,
            x: (x0, x1),
            y: (y0, y1),
            xticks: &xt,
            yticks: &yt,
            xfmt: &xfmt,
            yfmt: &yfmt,
            xlabel: if column {
                "rays per direction (log scale)"
            } else {
                "rays per incident direction (log scale); along the top: each run's tracing time"
            },
            ylabel: if column {
                "lobe error (log scale)"
            } else {
                "relative lobe error (log scale)"
            },
        },
    )?;
    let modes = modes(rays);
    let several = modes.len() > 1;
    let mut pts = Vec::new();
    for (k, mode) in modes.iter().enumerate() {
        let of_mode = || rays.iter().filter(|r| r.sampling == *mode);
        // Errors that are not defined (infinite: no bin with two paths) are not drawn.
        let se: Vec<(f64, f64)> = of_mode()
            .filter(|r| r.rel_stderr.is_finite())
            .map(|r| (lx(r), ly(r.rel_stderr)))
            .collect();
        let re: Vec<(f64, f64)> = of_mode()
            .filter_map(|r| measured(r).map(|e| (lx(r), ly(e))))
            .collect();
        let (cs, ce) = colours(k, several);
        if let (0, Some(&(x, y)), Some(&(xe, _))) = (k, se.first(), se.last()) {
            // 1/√N through the first sampling's smallest run: slope −1/2 in log–log.
            ax.dashed(root, (x, y), (xe, y - 0.5 * (xe - x)), GREY)?;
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
        pts.extend(along(&se, 16));
        pts.extend(along(&re, 16));
    }
    if !column {
        // The tracing times hold the top; of the lower corners the legend takes the one that
        // covers least of the lines (errors fall toward the lower right: usually the left).
        ax.legend_clear_among(root, &legend(rays), &pts, &[(false, true), (true, true)])?;
    }
    // Tracing time of each run along the top of the plot, above its ray count. With several
    // samplings, the first one's times (the others' differ by little and would overprint
    // them; accuracy.csv has every run's).
    for (k, (r, t)) in firsts.iter().zip(&labels).enumerate() {
        let (px, _) = ax.map((lx(r), y0));
        let y = ax.top + 4 + if touch && k % 2 == 1 { 16 } else { 0 };
        root.draw(&PathElement::new(
            vec![(px, ax.top), (px, ax.top + 3)],
            GREY,
        ))?;
        canvas::text_centred(root, t, (px, y), &small)?;
    }
    Ok(ax)
}
