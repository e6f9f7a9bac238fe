//! accuracy.png: lobe error and error against the reference versus tracing time, log–log, with
//! the 1/√N line through the smallest run.

use super::axes::{Axes, AxesSpec, Mark};
use super::canvas::{self, palette, tick_label};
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
    /// What the reference is ("exact" or "largest"), for the legend.
    pub reference: &'static str,
}

/// Renders a ray-count study (`rows`, one per ray count) to `path`.
pub fn render_accuracy(title: &str, rows: &[AccuracyPoint], path: &Path) -> Result<()> {
    let rays: Vec<&AccuracyPoint> = rows.iter().filter(|r| r.trace_s > 0.0).collect();
    canvas::render_png(path, (900, 620), |root| {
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
        let range = |v: &[f64]| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() {
                (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
            } else {
                (0.0, 1.0)
            }
        };
        let (x0, x1) = range(&xs);
        let (y0, y1) = range(&ys);
        let xt: Vec<f64> = (x0 as i32..=x1 as i32).map(f64::from).collect();
        let yt: Vec<f64> = (y0 as i32..=y1 as i32).map(f64::from).collect();
        let fmt = |v: f64| tick_label(10f64.powf(v));
        let heading = format!("What accuracy costs: {title}");
        let ax = Axes::draw(
            root,
            &AxesSpec {
                heading: &heading,
                x: (x0, x1),
                y: (y0, y1),
                xticks: &xt,
                yticks: &yt,
                xfmt: &fmt,
                yfmt: &fmt,
                xlabel: "rays per incident direction (log scale)",
                ylabel: "relative lobe error (log scale)",
            },
        )?;
        // Errors that are not defined (infinite: no bin with two paths) are not drawn.
        let se: Vec<(f64, f64)> = rays
            .iter()
            .filter(|r| r.rel_stderr.is_finite())
            .map(|r| (lx(r), ly(r.rel_stderr)))
            .collect();
        let re: Vec<(f64, f64)> = rays
            .iter()
            .filter_map(|r| {
                r.ref_error
                    .filter(|e| e.is_finite())
                    .map(|e| (lx(r), ly(e)))
            })
            .collect();
        let (c0, c1, grey) = (palette(0), palette(1), RGBColor(150, 150, 150));
        if let Some(&(x, y)) = se.first() {
            // 1/√N: slope −1/2 in log–log.
            ax.dashed(root, (x, y), (x1, y - 0.5 * (x1 - x)), grey)?;
        }
        for (pts, c) in [(&se, c0), (&re, c1)] {
            ax.line(root, pts, c.stroke_width(2))?;
            for &p in pts.iter() {
                root.draw(&Circle::new(ax.map(p), 4, c.filled()))?;
            }
        }
        let reference = rays.first().map_or("reference", |r| r.reference);
        let mut legend = vec![(
            "standard error (energy-weighted)".to_string(),
            Mark::Line(c0),
        )];
        if !re.is_empty() {
            legend.push((
                format!("error against the {reference} reference"),
                Mark::Line(c1),
            ));
        }
        legend.push(("1/√N".to_string(), Mark::Dashed(grey)));
        ax.legend(root, &legend, true)?;
        // Tracing time of each point, under the markers.
        let small = canvas::font(10.0);
        for r in rays.iter().filter(|r| r.rel_stderr.is_finite()) {
            let (px, py) = ax.map((lx(r), ly(r.rel_stderr)));
            canvas::text(
                root,
                &format!("{:.2} s", r.trace_s),
                (px + 6, py + 4),
                &small,
            )?;
        }
        Ok(())
    })
}
