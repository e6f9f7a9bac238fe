//! Quantities against roughness, simulated points against a reference's lines:
//! - orders.png: the energy of each scattering order, the simulated surface against the Smith
//!   microsurface (the random walk of Heitz et al. 2016), one panel per incident direction;
//! - retro.png: the retro-reflection ratio of each oblique incident direction (no reference).
//!
//! Simulated values are points with ±1 standard error bars; the reference's are lines through
//! its values, with its own error bars.
//!
//! All inputs are plain data supplied by the caller (the comparison lives elsewhere).

use super::axes::{self, Axes, AxesSpec, Mark};
use super::canvas::{self, Area, DrawResult, font, palette, text_centred, tick_label};
use crate::Result;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One value with its standard error at one α.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// The surface's α.
    pub alpha: f64,
    /// The albedo of the order.
    pub value: f64,
    /// Its standard error.
    pub stderr: f64,
}

/// One series (a scattering order, an incident direction) in one panel.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderSeries {
    /// The series' name in the key (`order 1`, `θi 60°`).
    pub name: String,
    /// The simulated surface's values, by α.
    pub simulated: Vec<Point>,
    /// The reference's (the Smith microsurface walk's), by α; may be empty.
    pub walk: Vec<Point>,
}

/// One panel.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderPanel {
    /// The panel's heading (`θi = 45°`).
    pub heading: String,
    /// The series drawn.
    pub series: Vec<OrderSeries>,
}

/// The words of a figure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureText<'a> {
    /// The title line.
    pub title: &'a str,
    /// The y axis' label.
    pub ylabel: &'a str,
    /// The reference's name in the key; empty when there is none.
    pub reference: &'a str,
}

const PANEL_W: u32 = 460;
const PANEL_H: u32 = 400;
const TITLE_H: u32 = 64;
/// Wide enough for a title and key over a single panel.
const MIN_W: u32 = 760;

/// Pixel size of orders.png for `n` panels (one row).
pub fn orders_size(n: usize) -> (u32, u32) {
    ((PANEL_W * n.max(1) as u32).max(MIN_W), TITLE_H + PANEL_H)
}

/// Renders the panels side by side to `path` (orders.png, retro.png).
pub fn render_orders(text: FigureText, panels: &[OrderPanel], path: &Path) -> Result<()> {
    canvas::render_png(path, orders_size(panels.len()), |root| {
        let w = root.dim_in_pixel().0 as i32;
        text_centred(root, text.title, (w / 2, 10), &font(16.0))?;
        if let Some(p) = panels.first() {
            key(root, p, text.reference, (w / 2, 42))?;
        }
        let body = root.margin(TITLE_H, 0, 0, 0);
        let cells = body.split_evenly((1, panels.len().max(1)));
        for (panel, cell) in panels.iter().zip(&cells) {
            draw_panel(cell, panel, text.ylabel)?;
        }
        Ok(())
    })
}

/// The single-panel figures [`render_order_panels`] writes for the figure `stem` (`orders`,
/// `retro`) of `n` panels: `panel-<stem>-1` … `panel-<stem>-<n>`, left to right.
pub fn order_panel_names(stem: &str, n: usize) -> Vec<String> {
    (1..=n)
        .map(|k| super::panel_name(stem, &k.to_string()))
        .collect()
}

/// Writes each panel of the figure `stem` ([`render_orders`]'s orders.png or retro.png) as a
/// figure of its own, a paper's column wide ([`super::COLUMN_W`]), into `dir`
/// ([`order_panel_names`], PNG and SVG), with the figure's key under the frame. Returns the
/// paths written, PNG then SVG.
pub fn render_order_panels(
    text: FigureText,
    panels: &[OrderPanel],
    stem: &str,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (p, name) in panels.iter().zip(order_panel_names(stem, panels.len())) {
        let path = dir.join(name);
        axes::render_column(&path, &key_entries(p, text.reference), &[], |area| {
            draw_panel(area, p, text.ylabel)
        })?;
        written.extend(canvas::png_and_svg(path));
    }
    Ok(written)
}

fn draw_panel(area: &Area, p: &OrderPanel, ylabel: &str) -> DrawResult {
    let points: Vec<&Point> = p
        .series
        .iter()
        .flat_map(|s| s.simulated.iter().chain(&s.walk))
        .filter(|q| q.alpha.is_finite() && q.value.is_finite())
        .collect();
    let amax = points.iter().map(|q| q.alpha).fold(0.0, f64::max);
    let amin = points.iter().map(|q| q.alpha).fold(f64::INFINITY, f64::min);
    let vmax = points
        .iter()
        .map(|q| q.value + q.stderr.max(0.0))
        .fold(0.0, f64::max);
    let (x0, x1) = if amin < amax {
        let pad = 0.05 * (amax - amin);
        (amin - pad, amax + pad)
    } else {
        (amin.min(amax) - 0.1, amax + 0.1)
    };
    // Albedos of lossless facets are at most 1: the axis stops there when the data do.
    let top = vmax.max(1e-3) * 1.05;
    let y1 = if top > 1.0 && vmax <= 1.0 {
        1.0
    } else {
        canvas::nice_ceil(top)
    };
    let xstep = canvas::nice_step(x1 - x0, 5);
    let xt: Vec<f64> = (0..)
        .map(|k| (x0 / xstep).ceil() * xstep + k as f64 * xstep)
        .take_while(|&x| x <= x1 + 1e-12)
        .collect();
    let ystep = canvas::nice_step(y1, 5);
    let yt: Vec<f64> = (0..)
        .map(|k| k as f64 * ystep)
        .take_while(|&y| y <= y1 + 1e-12)
        .collect();
    let ax = Axes::draw(
        area,
        &AxesSpec {
            heading: &p.heading,
            x: (x0, x1),
            y: (0.0, y1),
            xticks: &xt,
            yticks: &yt,
            xfmt: &tick_label,
            yfmt: &tick_label,
            xlabel: "α (measured)",
            ylabel,
        },
    )?;
    for (k, s) in p.series.iter().enumerate() {
        let c = palette(k);
        let walk: Vec<(f64, f64)> = s.walk.iter().map(|q| (q.alpha, q.value)).collect();
        ax.line(area, &walk, c.stroke_width(2))?;
        if s.walk.is_empty() {
            // No reference: a thin line joins the simulated points.
            let sim: Vec<(f64, f64)> = s.simulated.iter().map(|q| (q.alpha, q.value)).collect();
            ax.line(area, &sim, c.stroke_width(1))?;
        }
        for q in s.walk.iter().chain(&s.simulated) {
            bar(area, &ax, q, c)?;
        }
        for q in &s.simulated {
            area.draw(&Circle::new(ax.map((q.alpha, q.value)), 4, c.filled()))?;
        }
    }
    Ok(())
}

/// One line of keys, centred at (cx, y), shared by every panel: per series its colour, a dot
/// for the simulation and a line for the reference (when there is one).
fn key(area: &Area, p: &OrderPanel, reference: &str, (cx, y): (i32, i32)) -> DrawResult {
    let st = font(13.0);
    let items = key_entries(p, reference);
    let widths: Vec<i32> = items
        .iter()
        .map(|(t, _)| canvas::measure(t, &st).0 + 34)
        .collect();
    let mut x = cx - widths.iter().sum::<i32>() / 2;
    for ((t, m), w) in items.iter().zip(widths) {
        axes::draw_mark(area, m, (x, y))?;
        canvas::text(area, t, (x + 26, y - 8), &st)?;
        x += w;
    }
    Ok(())
}

/// The key's entries: the simulation's dot, the reference's line (when there is one), and each
/// series' colour.
fn key_entries(p: &OrderPanel, reference: &str) -> Vec<(String, Mark)> {
    let grey = RGBColor(60, 60, 60);
    let mut items: Vec<(String, Mark)> = vec![("simulated (±1 s.e.)".into(), Mark::Dot(grey))];
    if !reference.is_empty() {
        items.push((reference.into(), Mark::Line(grey)));
    }
    items.extend(axes::palette_lines(p.series.iter().map(|s| &s.name)));
    items
}

/// A ±1 standard error bar with caps.
fn bar(area: &Area, ax: &Axes, q: &Point, c: RGBColor) -> DrawResult {
    if !(q.stderr > 0.0 && q.stderr.is_finite()) {
        return Ok(());
    }
    let (x, lo) = ax.map((q.alpha, q.value - q.stderr));
    let (_, hi) = ax.map((q.alpha, q.value + q.stderr));
    area.draw(&PathElement::new(vec![(x, lo), (x, hi)], c))?;
    area.draw(&PathElement::new(vec![(x - 3, lo), (x + 3, lo)], c))?;
    area.draw(&PathElement::new(vec![(x - 3, hi), (x + 3, hi)], c))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_png_has_one_panel_per_direction_with_the_data_drawn() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("orders.png");
        let pts = |v: &[f64]| -> Vec<Point> {
            v.iter()
                .enumerate()
                .map(|(i, &x)| Point {
                    alpha: 0.3 + 0.4 * i as f64,
                    value: x,
                    stderr: 0.01,
                })
                .collect()
        };
        let panel = |t: f64| OrderPanel {
            heading: format!("θi = {t}°"),
            series: vec![
                OrderSeries {
                    name: "order 1".into(),
                    simulated: pts(&[0.95, 0.8, 0.6]),
                    walk: pts(&[0.94, 0.78, 0.58]),
                },
                OrderSeries {
                    name: "order 2".into(),
                    simulated: pts(&[0.05, 0.18, 0.3]),
                    walk: pts(&[0.06, 0.2, 0.33]),
                },
            ],
        };
        let text = FigureText {
            title: "test",
            ylabel: "albedo",
            reference: "walk",
        };
        render_orders(text, &[panel(0.0), panel(45.0)], &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), orders_size(2));
        // Each panel holds pixels of both orders' colours.
        for k in 0..2u32 {
            for c in [palette(0), palette(1)] {
                let found = img
                    .enumerate_pixels()
                    .any(|(x, y, p)| x / PANEL_W == k && y > TITLE_H && p.0 == [c.0, c.1, c.2]);
                assert!(found, "panel {k} lacks colour {c:?}");
            }
        }
        // The SVG twin parses as XML and heads the same two panels.
        let svg = std::fs::read_to_string(path.with_extension("svg")).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let texts: Vec<&str> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text())
            .map(str::trim)
            .collect();
        for h in ["θi = 0°", "θi = 45°"] {
            assert_eq!(texts.iter().filter(|t| **t == h).count(), 1, "{texts:?}");
        }
    }
}
