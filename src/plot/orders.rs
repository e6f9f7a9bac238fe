//! orders.png: the energy of each scattering order against roughness, the simulated surface
//! against the Smith microsurface (the random walk of Heitz et al. 2016), one panel per
//! incident direction. Simulated albedos are points with ±1 standard error bars; the walk's
//! are lines through its values, with its own error bars.
//!
//! All inputs are plain data supplied by the caller (the comparison lives elsewhere).

use super::axes::{Axes, AxesSpec, Mark};
use super::canvas::{self, Area, DrawResult, font, palette, text_centred, tick_label};
use crate::Result;
use plotters::prelude::*;
use std::path::Path;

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

/// One scattering order in one panel.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderSeries {
    /// The order's name (`1`, `2`, `3+`).
    pub order: String,
    /// The simulated surface's albedo of this order, by α.
    pub simulated: Vec<Point>,
    /// The Smith microsurface walk's, by α.
    pub walk: Vec<Point>,
}

/// One incident direction's panel.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderPanel {
    /// θi of the panel.
    pub theta_i_deg: f64,
    /// The orders drawn.
    pub series: Vec<OrderSeries>,
}

const PANEL_W: u32 = 460;
const PANEL_H: u32 = 400;
const TITLE_H: u32 = 64;

/// Pixel size of orders.png for `n` panels (one row).
pub fn orders_size(n: usize) -> (u32, u32) {
    (PANEL_W * n.max(1) as u32, TITLE_H + PANEL_H)
}

/// Renders orders.png to `path`.
pub fn render_orders(title: &str, panels: &[OrderPanel], path: &Path) -> Result<()> {
    canvas::render_png(path, orders_size(panels.len()), |root| {
        let w = root.dim_in_pixel().0 as i32;
        text_centred(root, title, (w / 2, 10), &font(16.0))?;
        if let Some(p) = panels.first() {
            key(root, p, (w / 2, 42))?;
        }
        let body = root.margin(TITLE_H, 0, 0, 0);
        let cells = body.split_evenly((1, panels.len().max(1)));
        for (panel, cell) in panels.iter().zip(&cells) {
            draw_panel(cell, panel)?;
        }
        Ok(())
    })
}

fn draw_panel(area: &Area, p: &OrderPanel) -> DrawResult {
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
    let heading = format!("θi = {}°", p.theta_i_deg);
    let ax = Axes::draw(
        area,
        &AxesSpec {
            heading: &heading,
            x: (x0, x1),
            y: (0.0, y1),
            xticks: &xt,
            yticks: &yt,
            xfmt: &tick_label,
            yfmt: &tick_label,
            xlabel: "α (measured)",
            ylabel: "albedo of the order",
        },
    )?;
    for (k, s) in p.series.iter().enumerate() {
        let c = palette(k);
        let walk: Vec<(f64, f64)> = s.walk.iter().map(|q| (q.alpha, q.value)).collect();
        ax.line(area, &walk, c.stroke_width(2))?;
        for q in s.walk.iter().chain(&s.simulated) {
            bar(area, &ax, q, c)?;
        }
        for q in &s.simulated {
            area.draw(&Circle::new(ax.map((q.alpha, q.value)), 4, c.filled()))?;
        }
    }
    Ok(())
}

/// One line of keys, centred at (cx, y), shared by every panel: per order its colour, a dot
/// for the simulation and a line for the walk.
fn key(area: &Area, p: &OrderPanel, (cx, y): (i32, i32)) -> DrawResult {
    let st = font(13.0);
    let mut items: Vec<(String, Mark)> = vec![
        (
            "simulated (±1 s.e.)".into(),
            Mark::Dot(RGBColor(60, 60, 60)),
        ),
        (
            "Smith microsurface walk".into(),
            Mark::Line(RGBColor(60, 60, 60)),
        ),
    ];
    for (k, s) in p.series.iter().enumerate() {
        items.push((format!("order {}", s.order), Mark::Line(palette(k))));
    }
    let widths: Vec<i32> = items
        .iter()
        .map(|(t, _)| canvas::measure(t, &st).0 + 34)
        .collect();
    let mut x = cx - widths.iter().sum::<i32>() / 2;
    for ((t, m), w) in items.iter().zip(widths) {
        match m {
            Mark::Dot(c) => area.draw(&Circle::new((x + 10, y), 4, c.filled()))?,
            Mark::Line(c) | Mark::Dashed(c) => area.draw(&PathElement::new(
                vec![(x, y), (x + 20, y)],
                c.stroke_width(2),
            ))?,
        }
        canvas::text(area, t, (x + 26, y - 8), &st)?;
        x += w;
    }
    Ok(())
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
        let panel = |t| OrderPanel {
            theta_i_deg: t,
            series: vec![
                OrderSeries {
                    order: "1".into(),
                    simulated: pts(&[0.95, 0.8, 0.6]),
                    walk: pts(&[0.94, 0.78, 0.58]),
                },
                OrderSeries {
                    order: "2".into(),
                    simulated: pts(&[0.05, 0.18, 0.3]),
                    walk: pts(&[0.06, 0.2, 0.33]),
                },
            ],
        };
        render_orders("test", &[panel(0.0), panel(45.0)], &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), orders_size(2));
        // Each panel holds pixels of both orders' colours.
        for k in 0..2u32 {
            for c in [palette(0), palette(1)] {
                let found = img
                    .enumerate_pixels()
                    .any(|(x, _, p)| x / PANEL_W == k && p.0 == [c.0, c.1, c.2]);
                assert!(found, "panel {k} lacks colour {c:?}");
            }
        }
    }
}
