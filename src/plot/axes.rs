//! A Cartesian frame for the plots that are not polar or disks: heading, grid at given ticks,
//! tick labels, axis titles (the y title reads upward) and a legend, all in the embedded font.
//!
//! plotters' chart ([`ChartBuilder`], its mesh) builds the frame: grid, tick marks, tick labels
//! and axis titles, at the ticks each figure chooses (a [`Ranged`] axis whose key points are
//! given). Two things are drawn here because plotters' charts do not do them:
//! - legends: plotters' series labels are a box in a fixed corner, one line per entry; here a
//!   legend takes the corner that hides the fewest data points ([`Axes::legend_clear`]), or
//!   stands under the frame as lines wrapped to its width ([`legend_strip`], the column figures
//!   of [`render_column`]), and flagged models have their own dashed mark;
//! - dashed lines of even dash length along any polyline ([`dashed_path`]).
//!
//! The polar lobe frames (`lobes.rs`) and hemisphere disks (`hemisphere.rs`) are drawn by hand
//! for the same reason: plotters has no polar coordinates.

use super::canvas::{Area, DrawResult, Style, font, measure, text, text_centred, wrap};
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

/// Height of a column figure's frame ([`render_column`]): heading, axes, tick labels and axis
/// titles. Its legend follows below it.
pub(crate) const COLUMN_FRAME_H: i32 = 290;

/// The legend's and notes' text size in a column figure: the smallest text it has.
const COLUMN_TEXT: f64 = 12.0;

/// The lines of a column figure's notes, wrapped to its width.
fn column_notes(notes: &[String]) -> Vec<String> {
    let w = super::COLUMN_W as i32 - 16;
    notes
        .iter()
        .flat_map(|n| wrap(n, w, &font(COLUMN_TEXT)))
        .collect()
}

/// Pixel size of a column figure ([`render_column`]) with `legend` and `notes`.
pub(crate) fn column_size(legend: &[(String, Mark)], notes: &[String]) -> (u32, u32) {
    let w = super::COLUMN_W as i32;
    let st = font(COLUMN_TEXT);
    let strip = legend_strip_height(legend, w - 16, &st);
    let line_h = (st.size * 1.35).ceil() as i32;
    let notes = column_notes(notes).len() as i32 * line_h;
    (
        w as u32,
        (COLUMN_FRAME_H + 4 + strip + 4 + notes + 6) as u32,
    )
}

/// Renders a figure of one panel, a paper's column wide ([`super::COLUMN_W`]), to `path` and
/// its SVG twin: `draw` draws the frame and the data, without a legend, in the top
/// [`COLUMN_FRAME_H`] pixels; `legend` follows as lines under it, wrapped to the width (a legend
/// box inside a frame this narrow would hide the data), then `notes`, wrapped.
pub(crate) fn render_column(
    path: &Path,
    legend: &[(String, Mark)],
    notes: &[String],
    draw: impl Fn(&Area) -> DrawResult,
) -> crate::Result<()> {
    let st = font(COLUMN_TEXT);
    let w = super::COLUMN_W as i32;
    super::canvas::render_png(path, column_size(legend, notes), |root| {
        let (frame, below) = root.split_vertically(COLUMN_FRAME_H);
        draw(&frame)?;
        let h = legend_strip(&below, legend, (8, 4), w - 16, &st)?;
        let line_h = (st.size * 1.35).ceil() as i32;
        for (k, l) in column_notes(notes).iter().enumerate() {
            text(&below, l, (8, 4 + h + 4 + k as i32 * line_h), &st)?;
        }
        Ok(())
    })
}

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

/// A linear axis over a data range whose ticks are given: plotters' chart draws its grid,
/// tick marks and labels at exactly these values (the figures choose them: 1, 2 and 5 per
/// decade, the lobe scales' round steps), where its own coordinates choose their own.
struct Ticked {
    range: (f64, f64),
    ticks: Vec<f64>,
}

impl Ticked {
    fn new(range: (f64, f64), ticks: &[f64]) -> Self {
        Self {
            range,
            ticks: ticks.to_vec(),
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let f = (v - self.range.0) / (self.range.1 - self.range.0);
        limit.0 + (f * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.range.0..self.range.1
    }
}

/// Only a fallback: every frame gives its own formatter.
impl ValueFormatter<f64> for Ticked {
    fn format(v: &f64) -> String {
        super::canvas::tick_label(*v)
    }
}

/// How a legend entry is drawn.
pub(crate) enum Mark {
    /// A model curve.
    Line(RGBColor),
    /// A thin dashed reference line (light and mirror directions).
    Dashed(RGBColor),
    /// A flagged (degenerate) model curve: dashed at the curves' width.
    DashedLine(RGBColor),
    /// Simulated points.
    Dot(RGBColor),
    /// Points drawn as open circles (a reported standard error beside a measured error).
    Ring(RGBColor),
}

/// Legend entries for series drawn as lines in the palette's colours, in order: one per name.
pub(crate) fn palette_lines<'a>(
    names: impl IntoIterator<Item = &'a String>,
) -> Vec<(String, Mark)> {
    names
        .into_iter()
        .enumerate()
        .map(|(k, n)| (n.clone(), Mark::Line(super::canvas::palette(k))))
        .collect()
}

/// Draws `mark`'s sample in a legend, 20 px wide, from `x` on the centre line `y`.
pub(crate) fn draw_mark(area: &Area, mark: &Mark, (x, y): (i32, i32)) -> DrawResult {
    match mark {
        Mark::Line(c) => {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 20, y)],
                c.stroke_width(2),
            ))?;
        }
        Mark::Dashed(c) => dashed(area, (x, y), (x + 21, y), *c)?,
        Mark::DashedLine(c) => dashed_path(area, &[(x, y), (x + 22, y)], c.stroke_width(2))?,
        Mark::Dot(c) => {
            area.draw(&Circle::new((x + 10, y), 3, c.filled()))?;
        }
        Mark::Ring(c) => {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 20, y)],
                c.stroke_width(1),
            ))?;
            area.draw(&Circle::new((x + 10, y), 4, WHITE.filled()))?;
            area.draw(&Circle::new((x + 10, y), 4, c.stroke_width(1)))?;
        }
    }
    Ok(())
}

/// Where [`legend_strip`] puts each entry (its mark's left and its first line's top, relative
/// to the strip's corner, and its label's lines) and the strip's height. An entry too wide for
/// the strip on its own has its label wrapped onto lines of its own.
#[allow(clippy::type_complexity)]
fn strip_layout(
    entries: &[(String, Mark)],
    width: i32,
    st: &Style,
) -> (Vec<((i32, i32), Vec<String>)>, i32) {
    let line_h = (st.size * 1.35).ceil() as i32;
    let (mut x, mut y, mut next_y) = (0, 0, 0);
    let mut at = Vec::with_capacity(entries.len());
    for (name, _) in entries {
        let lines = if 26 + measure(name, st).0 <= width {
            vec![name.clone()]
        } else {
            wrap(name, width - 26, st)
        };
        let w = 26 + lines.iter().map(|l| measure(l, st).0).max().unwrap_or(0);
        if x > 0 && (x + w > width || lines.len() > 1) {
            x = 0;
            y = next_y;
        }
        next_y = next_y.max(y + line_h * lines.len() as i32);
        at.push(((x, y), lines));
        x += w + 14;
    }
    (at, next_y)
}

/// The height [`legend_strip`] takes for `entries` across `width` pixels.
pub(crate) fn legend_strip_height(entries: &[(String, Mark)], width: i32, st: &Style) -> i32 {
    strip_layout(entries, width, st).1
}

/// A legend laid out in lines from `(x0, y0)` across at most `width` pixels: each entry is its
/// mark and label, and an entry that would cross the width starts a new line. Returns the
/// height used.
pub(crate) fn legend_strip(
    area: &Area,
    entries: &[(String, Mark)],
    (x0, y0): (i32, i32),
    width: i32,
    st: &Style,
) -> DrawResult<i32> {
    let line_h = (st.size * 1.35).ceil() as i32;
    let (at, height) = strip_layout(entries, width, st);
    for ((_, mark), ((x, y), lines)) in entries.iter().zip(at) {
        let (x, y) = (x0 + x, y0 + y);
        draw_mark(area, mark, (x, y + line_h / 2 - 1))?;
        for (k, l) in lines.iter().enumerate() {
            text(area, l, (x + 26, y + k as i32 * line_h), st)?;
        }
    }
    Ok(height)
}

const GRID: RGBColor = RGBColor(228, 228, 228);
const FRAME: RGBColor = RGBColor(120, 120, 120);

impl Axes {
    /// Height in pixels of the plotting rectangle [`Axes::draw`] makes in `area`.
    pub fn plot_height(area: &Area) -> i32 {
        area.dim_in_pixel().1 as i32 - Self::TOP - Self::BELOW
    }

    /// The plotting rectangle's distance from the area's top and bottom edges.
    const TOP: i32 = 34;
    const BELOW: i32 = 50;

    /// Draws the frame of `spec` filling `area` and returns it.
    pub fn draw(area: &Area, spec: &AxesSpec) -> DrawResult<Axes> {
        let (w, _) = area.dim_in_pixel();
        text_centred(area, spec.heading, (w as i32 / 2, 6), &font(16.0))?;
        let label = font(12.0);
        let ylab_w = spec
            .yticks
            .iter()
            .map(|&v| measure(&(spec.yfmt)(v), &label).0)
            .max()
            .unwrap_or(0);
        // plotters' chart builds the frame: the grid at the given ticks, tick marks, tick
        // labels and axis titles (text goes through the backend's font layout like all text).
        let style = |st: Style| TextStyle::from(("DejaVu Sans", f64::from(st.size)).into_font());
        let mut chart = ChartBuilder::on(area)
            .margin_top(Self::TOP)
            .margin_right(18)
            .margin_bottom(6)
            .margin_left(5)
            .x_label_area_size(Self::BELOW - 6)
            .y_label_area_size(33 + ylab_w)
            .build_cartesian_2d(
                Ticked::new(spec.x, spec.xticks),
                Ticked::new(spec.y, spec.yticks),
            )?;
        let xfmt = |v: &f64| (spec.xfmt)(*v);
        let yfmt = |v: &f64| (spec.yfmt)(*v);
        chart
            .configure_mesh()
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .axis_style(FRAME)
            .set_all_tick_mark_size(4)
            .x_label_style(style(label))
            .y_label_style(style(label))
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .axis_desc_style(style(font(14.0)))
            .x_desc(spec.xlabel)
            .y_desc(spec.ylabel)
            .draw()?;
        // The plotting rectangle, in the area's pixels.
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let (bx, by) = area.get_base_pixel();
        let ax = Axes {
            left: xs.start - bx,
            top: ys.start - by,
            right: xs.end - 1 - bx,
            bottom: ys.end - 1 - by,
            x: spec.x,
            y: spec.y,
        };
        area.draw(&Rectangle::new(
            [(ax.left, ax.top), (ax.right, ax.bottom)],
            FRAME,
        ))?;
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

    /// A legend box in the corner of the plotting rectangle that covers the fewest of `pts`
    /// (data coordinates; the upper left, upper right, lower left, lower right in that order of
    /// preference among equals), so that it hides as little of the data as it can.
    pub fn legend_clear(
        &self,
        area: &Area,
        entries: &[(String, Mark)],
        pts: &[(f64, f64)],
    ) -> DrawResult {
        let corners = [(false, false), (true, false), (false, true), (true, true)];
        self.legend_clear_among(area, entries, pts, &corners)
    }

    /// [`Axes::legend_clear`] among the given corners only, each (right, bottom), in order of
    /// preference among equals.
    pub fn legend_clear_among(
        &self,
        area: &Area,
        entries: &[(String, Mark)],
        pts: &[(f64, f64)],
        corners: &[(bool, bool)],
    ) -> DrawResult {
        let (right, bottom) = self.clear_corner(entries, pts, corners);
        self.legend_in(area, entries, right, bottom)
    }

    /// The corner (right, bottom) of `corners` whose legend box covers the fewest of `pts`.
    fn clear_corner(
        &self,
        entries: &[(String, Mark)],
        pts: &[(f64, f64)],
        corners: &[(bool, bool)],
    ) -> (bool, bool) {
        let (w, h) = legend_box(entries);
        let covered = |right: bool, bottom: bool| {
            let (x0, y0) = self.legend_corner((w, h), right, bottom);
            pts.iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|&p| self.map(p))
                .filter(|&(x, y)| {
                    (x0 - 6..=x0 + w + 6).contains(&x) && (y0 - 6..=y0 + h + 6).contains(&y)
                })
                .count()
        };
        corners
            .iter()
            .copied()
            .min_by_key(|&(r, b)| covered(r, b))
            .unwrap_or((false, false))
    }

    /// The top-left pixel of a `w` × `h` legend box in a corner.
    fn legend_corner(&self, (w, h): (i32, i32), right: bool, bottom: bool) -> (i32, i32) {
        let x0 = if right {
            self.right - 8 - w
        } else {
            self.left + 8
        };
        let y0 = if bottom {
            self.bottom - 8 - h
        } else {
            self.top + 8
        };
        (x0, y0)
    }

    /// A legend box in a corner of the plotting rectangle: right or left, bottom or top.
    pub fn legend_in(
        &self,
        area: &Area,
        entries: &[(String, Mark)],
        right: bool,
        bottom: bool,
    ) -> DrawResult {
        if entries.is_empty() {
            return Ok(());
        }
        let st: Style = font(12.0);
        let (w, h) = legend_box(entries);
        let (x0, y0) = self.legend_corner((w, h), right, bottom);
        area.draw(&Rectangle::new(
            [(x0, y0), (x0 + w, y0 + h)],
            WHITE.mix(0.9).filled(),
        ))?;
        area.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], GRID))?;
        for (k, (name, mark)) in entries.iter().enumerate() {
            let y = y0 + 12 + 18 * k as i32;
            draw_mark(area, mark, (x0 + 6, y))?;
            text(area, name, (x0 + 32, y - 8), &st)?;
        }
        Ok(())
    }
}

/// Points along the polyline through `pts` (data coordinates), `n` per segment, for
/// [`Axes::legend_clear`] to keep a legend off the lines as well as the markers.
pub(crate) fn along(pts: &[(f64, f64)], n: usize) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = pts.first().copied().into_iter().collect();
    for w in pts.windows(2) {
        for k in 1..=n {
            let t = k as f64 / n as f64;
            out.push((
                w[0].0 + t * (w[1].0 - w[0].0),
                w[0].1 + t * (w[1].1 - w[0].1),
            ));
        }
    }
    out
}

/// Width and height of the legend box [`Axes::legend_in`] draws for `entries`.
fn legend_box(entries: &[(String, Mark)]) -> (i32, i32) {
    let st: Style = font(12.0);
    let w = entries
        .iter()
        .map(|e| measure(&e.0, &st).0)
        .max()
        .unwrap_or(0)
        + 38;
    (w, entries.len() as i32 * 18 + 6)
}

/// A dashed straight line (6 px on, 4 px off) between two pixels.
pub(crate) fn dashed(area: &Area, a: (i32, i32), b: (i32, i32), color: RGBColor) -> DrawResult {
    dashed_with(area, &[a, b], color.into(), (6.0, 4.0))
}

/// A dashed polyline through `pts` (8 px on, 5 px off, measured along the line).
pub(crate) fn dashed_path(area: &Area, pts: &[(i32, i32)], style: ShapeStyle) -> DrawResult {
    dashed_with(area, pts, style, (8.0, 5.0))
}

fn dashed_with(
    area: &Area,
    pts: &[(i32, i32)],
    style: ShapeStyle,
    pattern: (f64, f64),
) -> DrawResult {
    for dash in dash_runs(pts, pattern) {
        area.draw(&PathElement::new(dash, style))?;
    }
    Ok(())
}

/// The "on" stretches of a dashed polyline through `pts` (`on` pixels drawn, `off` left out,
/// measured along the line), each a polyline of its own.
///
/// Every step either ends a segment or ends an "on" or "off" stretch, and a stretch whose
/// remainder rounding has left at a hair's breadth is ended outright, so the walk always moves
/// on (a phase a rounding error short of `on`, at a position where adding it changes nothing,
/// once stalled it for good).
fn dash_runs(pts: &[(i32, i32)], (on, off): (f64, f64)) -> Vec<Vec<(i32, i32)>> {
    const EPS: f64 = 1e-9;
    let mut runs = Vec::new();
    let mut phase = 0.0; // distance into the current on+off period
    let mut dash: Vec<(i32, i32)> = Vec::new();
    let flush = |dash: &mut Vec<(i32, i32)>, runs: &mut Vec<Vec<(i32, i32)>>| {
        if dash.len() > 1 {
            runs.push(std::mem::take(dash));
        }
        dash.clear();
    };
    for seg in pts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
        let len = dx.hypot(dy);
        let at = |t: f64| {
            (
                a.0 + (dx * t / len.max(1e-12)).round() as i32,
                a.1 + (dy * t / len.max(1e-12)).round() as i32,
            )
        };
        let mut s = 0.0;
        while s < len {
            let drawing = phase < on;
            let left = if drawing {
                on - phase
            } else {
                on + off - phase
            }
            .max(0.0);
            let (step, e) = if left >= len - s {
                (len - s, len)
            } else {
                (left, s + left)
            };
            if drawing {
                if dash.is_empty() {
                    dash.push(at(s));
                }
                dash.push(at(e));
            }
            phase += step;
            s = e;
            if drawing && phase >= on - EPS {
                phase = phase.max(on);
                flush(&mut dash, &mut runs);
            } else if !drawing && phase >= on + off - EPS {
                phase = 0.0;
            }
        }
    }
    flush(&mut dash, &mut runs);
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dashes_cover_their_share_of_any_polyline_and_the_walk_ends() {
        // 5 000 random vertices in a 2000 px square (seed 3), and the single segments and
        // repeated points that stall a careless walk: the drawn stretches are at most `on`
        // long and, over the whole line, within 1 % of on / (on + off) of its length.
        use rand::RngExt;
        let mut rng = crate::engine::rng::stream(3, 0, &[]);
        let mut pts: Vec<(i32, i32)> = (0..5_000)
            .map(|_| (rng.random_range(0..2000), rng.random_range(0..2000)))
            .collect();
        pts.extend([(5, 5), (5, 5), (5, 5), (1000, 5), (1000, 5)]);
        let length = |p: &[(i32, i32)]| -> f64 {
            p.windows(2)
                .map(|w| ((w[1].0 - w[0].0) as f64).hypot((w[1].1 - w[0].1) as f64))
                .sum()
        };
        for (on, off) in [(8.0, 5.0), (6.0, 4.0), (0.7, 0.3)] {
            let runs = dash_runs(&pts, (on, off));
            let drawn: f64 = runs.iter().map(|r| length(r)).sum();
            let share = drawn / length(&pts);
            let want = on / (on + off);
            // Rounding to pixels moves each dash's ends by up to half a pixel.
            let tol = if on < 1.0 { 0.2 } else { 0.01 };
            assert!(
                (share - want).abs() < tol,
                "{on}/{off}: {share} against {want}"
            );
        }
        assert_eq!(dash_runs(&[(3, 4)], (8.0, 5.0)).len(), 0);
        assert_eq!(dash_runs(&[(0, 0), (100, 0)], (8.0, 5.0)).len(), 8);
    }

    #[test]
    fn a_legend_takes_the_corner_that_hides_the_least_data() {
        let ax = Axes {
            left: 60,
            top: 30,
            right: 660,
            bottom: 430,
            x: (0.0, 1.0),
            y: (0.0, 1.0),
        };
        let entries = vec![("a model".to_string(), Mark::Line(BLACK))];
        let all = [(false, false), (true, false), (false, true), (true, true)];
        // A line falling from the upper left to the lower right leaves the other two corners
        // free: the upper right, preferred to the lower left.
        let falling = along(&[(0.0, 1.0), (1.0, 0.0)], 64);
        assert_eq!(ax.clear_corner(&entries, &falling, &all), (true, false));
        // A rising line: the upper left.
        let rising = along(&[(0.0, 0.0), (1.0, 1.0)], 64);
        assert_eq!(ax.clear_corner(&entries, &rising, &all), (false, false));
        // Data along the top: a lower corner; among lower corners only, the emptier one.
        let top = along(&[(0.0, 0.98), (1.0, 0.98)], 64);
        assert_eq!(ax.clear_corner(&entries, &top, &all), (false, true));
        let low_left = along(&[(0.0, 0.02), (0.3, 0.02)], 64);
        assert_eq!(
            ax.clear_corner(&entries, &low_left, &[(false, true), (true, true)]),
            (true, true)
        );
    }
}
