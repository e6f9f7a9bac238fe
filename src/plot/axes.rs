//! A plain Cartesian frame for the companion plots: heading, grid at given ticks, tick labels,
//! axis titles (the y title reads upward) and a legend, all drawn with the embedded font.

use super::canvas::{
    Area, DrawResult, Style, font, measure, text, text_centred, text_right, text_vertical,
};
use plotters::prelude::*;

/// What a frame shows.
pub(crate) struct AxesSpec<'a> {
    pub heading: &'a str,
    /// Data range of x and y.
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub xticks: &'a [f64],
    pub yticks: &'a [f64],
    pub xfmt: &'a dyn Fn(f64) -> String,
    pub yfmt: &'a dyn Fn(f64) -> String,
    pub xlabel: &'a str,
    pub ylabel: &'a str,
}

/// A drawn frame: its plotting rectangle in pixels of the area and its data ranges.
pub(crate) struct Axes {
    pub left: i32,
    pub top: i32,
    pub right: i32,
    pub bottom: i32,
    pub x: (f64, f64),
    pub y: (f64, f64),
}

/// How a legend entry is drawn.
pub(crate) enum Mark {
    Line(RGBColor),
    Dashed(RGBColor),
    Dot(RGBColor),
}

const GRID: RGBColor = RGBColor(228, 228, 228);
const FRAME: RGBColor = RGBColor(120, 120, 120);

impl Axes {
    /// Draws the frame of `spec` filling `area` and returns it.
    pub fn draw(area: &Area, spec: &AxesSpec) -> DrawResult<Axes> {
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (w as i32, h as i32);
        text_centred(area, spec.heading, (w / 2, 6), &font(16.0))?;
        let label = font(12.0);
        let ylab_w = spec
            .yticks
            .iter()
            .map(|&v| measure(&(spec.yfmt)(v), &label).0)
            .max()
            .unwrap_or(0);
        let ax = Axes {
            left: 30 + ylab_w + 8,
            top: 34,
            right: w - 18,
            bottom: h - 50,
            x: spec.x,
            y: spec.y,
        };
        for &v in spec.xticks {
            let (x, _) = ax.map((v, spec.y.0));
            area.draw(&PathElement::new(vec![(x, ax.top), (x, ax.bottom)], GRID))?;
            area.draw(&PathElement::new(
                vec![(x, ax.bottom), (x, ax.bottom + 4)],
                FRAME,
            ))?;
            text_centred(area, &(spec.xfmt)(v), (x, ax.bottom + 6), &label)?;
        }
        for &v in spec.yticks {
            let (_, y) = ax.map((spec.x.0, v));
            area.draw(&PathElement::new(vec![(ax.left, y), (ax.right, y)], GRID))?;
            area.draw(&PathElement::new(
                vec![(ax.left - 4, y), (ax.left, y)],
                FRAME,
            ))?;
            text_right(area, &(spec.yfmt)(v), (ax.left - 7, y - 8), &label)?;
        }
        area.draw(&Rectangle::new(
            [(ax.left, ax.top), (ax.right, ax.bottom)],
            FRAME,
        ))?;
        let title = font(14.0);
        text_centred(
            area,
            spec.xlabel,
            ((ax.left + ax.right) / 2, ax.bottom + 26),
            &title,
        )?;
        text_vertical(area, spec.ylabel, (12, (ax.top + ax.bottom) / 2), &title)?;
        Ok(ax)
    }

    /// Pixel of the data point `(x, y)`, clamped into the plotting rectangle.
    pub fn map(&self, (x, y): (f64, f64)) -> (i32, i32) {
        let fx = ((x - self.x.0) / (self.x.1 - self.x.0)).clamp(0.0, 1.0);
        let fy = ((y - self.y.0) / (self.y.1 - self.y.0)).clamp(0.0, 1.0);
        (
            self.left + (fx * (self.right - self.left) as f64).round() as i32,
            self.bottom - (fy * (self.bottom - self.top) as f64).round() as i32,
        )
    }

    /// A polyline through the finite data points.
    pub fn line(&self, area: &Area, pts: &[(f64, f64)], style: ShapeStyle) -> DrawResult {
        let px: Vec<(i32, i32)> = pts
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|&p| self.map(p))
            .collect();
        area.draw(&PathElement::new(px, style))?;
        Ok(())
    }

    /// A dashed straight line between two data points.
    pub fn dashed(&self, area: &Area, a: (f64, f64), b: (f64, f64), color: RGBColor) -> DrawResult {
        dashed(area, self.map(a), self.map(b), color)
    }

    /// A legend box in the upper-left (or, with `right`, upper-right) corner of the plotting
    /// rectangle.
    pub fn legend(&self, area: &Area, entries: &[(String, Mark)], right: bool) -> DrawResult {
        if entries.is_empty() {
            return Ok(());
        }
        let st: Style = font(12.0);
        let w = entries
            .iter()
            .map(|e| measure(&e.0, &st).0)
            .max()
            .unwrap_or(0)
            + 38;
        let x0 = if right {
            self.right - 8 - w
        } else {
            self.left + 8
        };
        let y0 = self.top + 8;
        let h = entries.len() as i32 * 18 + 6;
        area.draw(&Rectangle::new(
            [(x0, y0), (x0 + w, y0 + h)],
            WHITE.mix(0.9).filled(),
        ))?;
        area.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], GRID))?;
        for (k, (name, mark)) in entries.iter().enumerate() {
            let y = y0 + 12 + 18 * k as i32;
            match mark {
                Mark::Line(c) => {
                    area.draw(&PathElement::new(
                        vec![(x0 + 6, y), (x0 + 26, y)],
                        c.stroke_width(2),
                    ))?;
                }
                Mark::Dashed(c) => dashed(area, (x0 + 6, y), (x0 + 27, y), *c)?,
                Mark::Dot(c) => {
                    area.draw(&Circle::new((x0 + 16, y), 3, c.filled()))?;
                }
            }
            text(area, name, (x0 + 32, y - 8), &st)?;
        }
        Ok(())
    }
}

/// A dashed straight line (6 px on, 4 px off) between two pixels.
pub(crate) fn dashed(area: &Area, a: (i32, i32), b: (i32, i32), color: RGBColor) -> DrawResult {
    let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
    let len = dx.hypot(dy);
    let mut s = 0.0;
    while s < len {
        let e = (s + 6.0).min(len);
        let p = |t: f64| {
            (
                a.0 + (dx * t / len).round() as i32,
                a.1 + (dy * t / len).round() as i32,
            )
        };
        area.draw(&PathElement::new(vec![p(s), p(e)], color))?;
        s += 10.0;
    }
    Ok(())
}
