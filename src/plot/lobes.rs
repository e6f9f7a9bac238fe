//! lobes.png: the BRDF along vertical planes through the normal, one row per incident direction.
//!
//! Each row has three panels:
//! 1. a polar plot of the plane of incidence (the lecture picture): the normal points up, the
//!    radius is the BRDF and the angle from the normal is the signed θo, positive on the mirror
//!    side (φo = φi + 180°, right) and negative on the incident side (φo = φi, left). The
//!    simulated bins are dots joined by a thin line, with radial ±1 standard error bars; the
//!    light's direction and the mirror direction are marked;
//! 2. the same for the cross plane (φo = φi + 90° right, φi − 90° left);
//! 3. a Cartesian companion of the plane of incidence (BRDF against signed θo) with error bars,
//!    where values are easiest to read off.
//!
//! Overlay curves (models) are drawn in colour on all three, each panel with its own legend in
//! a strip under it, where it cannot cover the data; a model flagged as a degenerate or
//! at-bound fit is drawn dashed and its legend entry says why. Each panel's scale is set by
//! its data alone (models are clipped at its edge) and the polar panels state their range; with
//! [`LobeOptions::shared`] every panel of a column (every plane of incidence, polar and
//! Cartesian, and every cross plane) has the column's scale instead, so rows can be compared.
//! The default is per panel because a cross plane is often ten or more times below its plane of
//! incidence and a grazing row's peak far above a normal one's: on one scale they would be a
//! dot at the centre.
//! With `log_scale`, radii and the value axis are logarithmic over `decades` decades below the
//! largest value (rounded up to a decade); values below that range sit at the centre / bottom.

use super::NamedBrdf;
use super::axes::{Axes, AxesSpec, Mark, dashed, dashed_path, legend_strip, legend_strip_height};
use super::canvas::{
    self, Area, DrawResult, Scale, font, palette, text, text_centred, text_right, tick_label,
};
use super::slice::{self, Curve, Slice};
use crate::Result;
use crate::geometry::Incident;
use crate::report::RunTable;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// A slice with the curves drawn over it.
#[derive(Debug, Clone, PartialEq)]
pub struct LobePanel {
    /// The simulated bins along the plane, with their standard errors.
    pub slice: Slice,
    /// Model curves sampled along the same plane (drawn in colour, named in the legend).
    pub overlays: Vec<Curve>,
}

/// One incident direction's row of lobes.png.
#[derive(Debug, Clone, PartialEq)]
pub struct LobeRow {
    /// The light's direction (θi, φi in degrees) the row shows.
    pub incident: Incident,
    /// The plane of incidence: mirror half at φi + 180° (positive θo), incident half at φi.
    pub in_plane: LobePanel,
    /// The cross plane: φi + 90° (positive θo) and φi − 90°.
    pub cross_plane: LobePanel,
}

/// How lobes are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LobeOptions {
    /// Logarithmic radius and value axis.
    pub log_scale: bool,
    /// Decades shown on a logarithmic scale.
    pub decades: f64,
    /// One value scale per column of lobes.png (and for the column's panel figures) instead of
    /// one per panel.
    pub shared: bool,
    /// The top of the value scale of every panel drawn with these options (rounded up as a
    /// panel's own); `None`: each panel's own data sets it.
    pub top: Option<f64>,
}

impl Default for LobeOptions {
    fn default() -> Self {
        Self {
            log_scale: false,
            decades: 4.0,
            shared: false,
            top: None,
        }
    }
}

impl LobeOptions {
    /// The options for the three columns of `rows` (plane of incidence polar, cross plane,
    /// Cartesian plane of incidence): these options, with each column's largest data value as
    /// its `top` when `shared`.
    fn columns(&self, rows: &[LobeRow]) -> [LobeOptions; 3] {
        if !self.shared {
            return [*self; 3];
        }
        let top = |pick: fn(&LobeRow) -> &LobePanel| {
            let t = rows.iter().map(|r| data_top(pick(r))).fold(0.0, f64::max);
            LobeOptions {
                top: Some(t),
                ..*self
            }
        };
        let plane = top(|r| &r.in_plane);
        [plane, top(|r| &r.cross_plane), plane]
    }
}

/// Step of sampled model curves, degrees.
const CURVE_STEP_DEG: f64 = 0.5;

/// The rows of lobes.png for `table`, channel `channel`, with each model in `models` sampled
/// along both slices as an overlay.
pub fn lobe_rows(table: &RunTable, channel: usize, models: &[NamedBrdf]) -> Vec<LobeRow> {
    table
        .incidents
        .iter()
        .map(|inc| {
            let i = inc.incident;
            let curves = |pos: f64, neg: f64| {
                models
                    .iter()
                    .map(|m| Curve {
                        flag: m.flag.clone(),
                        ..slice::model_curve(&m.name, m.brdf.as_ref(), i, pos, neg, CURVE_STEP_DEG)
                    })
                    .collect()
            };
            LobeRow {
                incident: i,
                in_plane: LobePanel {
                    slice: slice::in_plane(inc, table.binning, channel),
                    overlays: curves(i.phi_i_deg + 180.0, i.phi_i_deg),
                },
                cross_plane: LobePanel {
                    slice: slice::cross_plane(inc, table.binning, channel),
                    overlays: curves(i.phi_i_deg + 90.0, i.phi_i_deg - 90.0),
                },
            }
        })
        .collect()
}

const POLAR_W: u32 = 470;
const CART_W: u32 = 520;
const ROW_H: u32 = 340;
const TITLE_H: u32 = 44;

/// Width of a single-panel figure ([`render_lobe_panels`]): [`super::COLUMN_W`].
pub const PANEL_W: u32 = super::COLUMN_W;
/// Height of a single-panel Cartesian figure above its legend.
const PANEL_CART_H: i32 = 270;

/// Pixel size of the single-panel polar figure of `panel`.
pub fn polar_panel_size(panel: &LobePanel) -> (u32, u32) {
    let w = PANEL_W as i32;
    let radius = (w - 96) / 2;
    (
        PANEL_W,
        (52 + radius + polar_bottom(&polar_legend(panel), w)) as u32,
    )
}

/// Pixel size of the single-panel Cartesian figure of `panel`.
pub fn cartesian_panel_size(panel: &LobePanel) -> (u32, u32) {
    let w = PANEL_W as i32;
    (
        PANEL_W,
        (PANEL_CART_H + cartesian_strip(&cartesian_legend(panel), w)) as u32,
    )
}

/// An incident direction as part of a file name: `ti30`, or `ti30-pi45` when φi is not 0.
pub fn incident_tag(i: Incident) -> String {
    let t = format!("ti{}", canvas::short(i.theta_i_deg));
    if i.phi_i_deg == 0.0 {
        t
    } else {
        format!("{t}-pi{}", canvas::short(i.phi_i_deg))
    }
}

/// The single-panel figures [`render_lobe_panels`] writes for an incident direction, in order:
/// the polar plane of incidence, the polar cross plane and the Cartesian plane of incidence.
pub fn lobe_panel_names(i: Incident) -> [String; 3] {
    let tag = incident_tag(i);
    ["plane", "cross", "cartesian"].map(|k| super::panel_name("lobes", &format!("{tag}-{k}")))
}

/// Writes every panel of `rows` as a figure of its own, a column wide ([`PANEL_W`]), into
/// `dir`: for each incident direction the files of [`lobe_panel_names`], each PNG with its SVG
/// twin, for a paper's subfigures. Returns the paths written, PNG then SVG.
pub fn render_lobe_panels(
    rows: &[LobeRow],
    opts: &LobeOptions,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let [o_plane, o_cross, o_cart] = opts.columns(rows);
    for row in rows {
        let i = row.incident;
        let head = format!(
            "θi = {}°, φi = {}°",
            canvas::short(i.theta_i_deg),
            canvas::short(i.phi_i_deg)
        );
        let [plane, cross, cart] = lobe_panel_names(i).map(|n| dir.join(n));
        canvas::render_png(&plane, polar_panel_size(&row.in_plane), |area| {
            draw_polar(
                area,
                &row.in_plane,
                &format!("{head}: plane of incidence"),
                Some(i.theta_i_deg),
                &o_plane,
            )
        })?;
        canvas::render_png(&cross, polar_panel_size(&row.cross_plane), |area| {
            draw_polar(
                area,
                &row.cross_plane,
                &format!("{head}: cross plane"),
                None,
                &o_cross,
            )
        })?;
        canvas::render_png(&cart, cartesian_panel_size(&row.in_plane), |area| {
            draw_cartesian(
                area,
                &row.in_plane,
                &format!("{head}: plane of incidence"),
                i.theta_i_deg,
                &o_cart,
            )
        })?;
        for p in [plane, cross, cart] {
            written.extend(canvas::png_and_svg(p));
        }
    }
    Ok(written)
}

/// Pixel size of lobes.png for `rows` rows.
pub fn lobes_size(rows: usize) -> (u32, u32) {
    (2 * POLAR_W + CART_W, TITLE_H + ROW_H * rows.max(1) as u32)
}

/// Renders lobes.png to `path`: a title line, then one row per entry of `rows`.
pub fn render_lobes(title: &str, rows: &[LobeRow], opts: &LobeOptions, path: &Path) -> Result<()> {
    let [o_plane, o_cross, o_cart] = opts.columns(rows);
    canvas::render_png(path, lobes_size(rows.len()), |root| {
        text_centred(
            root,
            &format!("BRDF lobes: {title}"),
            (root.dim_in_pixel().0 as i32 / 2, 12),
            &font(18.0),
        )?;
        let body = root.margin(TITLE_H, 0, 0, 0);
        let bands = body.split_evenly((rows.len().max(1), 1));
        for (row, band) in rows.iter().zip(&bands) {
            let (a, rest) = band.split_horizontally(POLAR_W);
            let (b, c) = rest.split_horizontally(POLAR_W);
            let i = row.incident;
            let head = format!(
                "θi = {}°, φi = {}°",
                canvas::short(i.theta_i_deg),
                canvas::short(i.phi_i_deg)
            );
            draw_polar(
                &a,
                &row.in_plane,
                &format!("{head}: plane of incidence"),
                Some(i.theta_i_deg),
                &o_plane,
            )?;
            draw_polar(
                &b,
                &row.cross_plane,
                &format!("{head}: cross plane"),
                None,
                &o_cross,
            )?;
            draw_cartesian(
                &c,
                &row.in_plane,
                &format!("{head}: plane of incidence"),
                i.theta_i_deg,
                &o_cart,
            )?;
        }
        Ok(())
    })
}

/// The value scale of a panel: its top is the largest value of the slice rounded up (or of the
/// overlays when the slice is empty); error bars and overlays beyond it are cut at the top.
fn panel_scale(panel: &LobePanel, opts: &LobeOptions) -> Scale {
    Scale::new(
        opts.top
            .filter(|t| *t > 0.0)
            .unwrap_or_else(|| data_top(panel)),
        opts.log_scale,
        opts.decades,
    )
}

/// The largest simulated value of a panel (of its error bars when every value is 0, else
/// 1 1/sr), before rounding: the top of its own scale.
fn data_top(panel: &LobePanel) -> f64 {
    let mut max = panel
        .slice
        .points
        .iter()
        .map(|p| p.brdf)
        .fold(0.0, f64::max);
    // A slice with no value above zero (no path left through it) keeps the scale of its error
    // bars, or 1 1/sr: never a model's, which would squash the data against the centre.
    if max <= 0.0 {
        max = panel
            .slice
            .points
            .iter()
            .map(|p| p.brdf + p.stderr)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
    }
    if max <= 0.0 {
        max = 1.0;
    }
    max
}

const GRID: RGBColor = RGBColor(215, 215, 215);
const DATA: RGBColor = RGBColor(20, 20, 20);
const MARK: RGBColor = RGBColor(150, 150, 150);

/// Whether a curve value lies on the scale (curves are not drawn beyond its ends).
fn in_range(scale: &Scale, v: f64) -> bool {
    v.is_finite() && v <= scale.hi * (1.0 + 1e-9) && (!scale.log || v >= scale.lo)
}

/// Whether a simulated value is drawn as a dot: always on a linear scale (zeros included), and
/// on a logarithmic one only when it is inside the range (zeros and values below it are left
/// out; their error bars still show).
fn shown(scale: &Scale, v: f64) -> bool {
    !scale.log || v > scale.lo
}

/// Polylines through the points, broken at every `None`; dashed when `dash` is set.
fn broken_line(
    area: &Area,
    pts: impl Iterator<Item = Option<(i32, i32)>>,
    style: ShapeStyle,
    dash: bool,
) -> DrawResult {
    let mut run: Vec<(i32, i32)> = Vec::new();
    for p in pts.chain(std::iter::once(None)) {
        match p {
            Some(p) => run.push(p),
            None if run.len() > 1 => {
                if dash {
                    dashed_path(area, &run, style)?;
                    run.clear();
                } else {
                    area.draw(&PathElement::new(std::mem::take(&mut run), style))?;
                }
            }
            None => run.clear(),
        }
    }
    Ok(())
}

/// A model curve's legend entry: its name, and for a flagged fit the reason it is drawn
/// dashed.
fn curve_entry(c: &Curve, color: RGBColor) -> (String, Mark) {
    match &c.flag {
        Some(why) => (
            format!("{} (dashed: {why})", c.name),
            Mark::DashedLine(color),
        ),
        None => (c.name.clone(), Mark::Line(color)),
    }
}

/// The legend entry of the simulated points.
fn data_entry() -> (String, Mark) {
    ("simulated, ±1 standard error".to_string(), Mark::Dot(DATA))
}

/// A polar lobe panel (see the module documentation). `mirror_of`: θi of the incident direction
/// to mark (light at −θi, mirror at +θi); `None` marks nothing.
pub(crate) fn draw_polar(
    area: &Area,
    panel: &LobePanel,
    heading: &str,
    mirror_of: Option<f64>,
    opts: &LobeOptions,
) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    text_centred(area, heading, (w / 2, 6), &font(16.0))?;
    let small = font(12.0);
    let s = &panel.slice;
    text(
        area,
        &format!("φo = {}°", canvas::short(s.phi_neg_deg)),
        (8, 30),
        &small,
    )?;
    text_right(
        area,
        &format!("φo = {}°", canvas::short(s.phi_pos_deg)),
        (w - 8, 30),
        &small,
    )?;

    let legend = polar_legend(panel);
    let top = 52;
    let bottom = polar_bottom(&legend, w);
    let radius = ((w - 96) / 2).min(h - top - bottom).max(10);
    let (cx, cy) = (w / 2, top + radius);
    let scale = panel_scale(panel, opts);
    let at = |deg: f64, r: f64| {
        let a = deg.to_radians();
        (
            cx + (r * radius as f64 * a.sin()).round() as i32,
            cy - (r * radius as f64 * a.cos()).round() as i32,
        )
    };

    // Grid: rings at the ticks, spokes every 30°, the baseline.
    let ticks: Vec<f64> = scale
        .ticks()
        .into_iter()
        .filter(|&v| scale.unit(v) > 0.0)
        .collect();
    for &v in &ticks {
        let r = scale.unit(v);
        let arc: Vec<(i32, i32)> = (0..=180).map(|k| at(k as f64 - 90.0, r)).collect();
        area.draw(&PathElement::new(arc, GRID))?;
    }
    for k in -3..=3 {
        let deg = k as f64 * 30.0;
        area.draw(&PathElement::new(vec![(cx, cy), at(deg, 1.0)], GRID))?;
        let (x, y) = at(deg, 1.0 + 16.0 / radius as f64);
        let label = format!("{}°", k * 30);
        text_centred(area, &label, (x, y - 7), &small)?;
    }
    area.draw(&PathElement::new(
        vec![(cx - radius, cy), (cx + radius, cy)],
        MARK,
    ))?;
    for &v in &ticks {
        let (x, _) = at(90.0, scale.unit(v));
        area.draw(&PathElement::new(vec![(x, cy), (x, cy + 4)], MARK))?;
        text_centred(area, &tick_label(v), (x, cy + 6), &font(12.0))?;
    }
    // Each panel has its own radial scale (cross planes are often far below the plane of
    // incidence) unless the column shares one; the label says which.
    let whose = if opts.top.is_some() {
        "every panel of this column"
    } else {
        "this panel"
    };
    let axis = if opts.log_scale {
        format!("radius: BRDF (1/sr), log, {whose} {}", tick_label(scale.hi))
    } else {
        format!(
            "radius: BRDF (1/sr), 0 to {} in {whose}",
            tick_label(scale.hi)
        )
    };
    // Under the right half of the disk, moved left as far as it must to stay on the canvas.
    let half = canvas::measure(&axis, &small).0 / 2;
    let ax_x = (cx + radius / 2).min(w - 4 - half).max(half + 4);
    text_centred(area, &axis, (ax_x, cy + 20), &small)?;

    if let Some(ti) = mirror_of {
        // Labels sit beside the lines, inside the rim, on the outer side of each line.
        let mark = font(12.0).color(&MARK);
        dashed(area, (cx, cy), at(ti, 1.0), MARK)?;
        area.draw(&PathElement::new(
            vec![(cx, cy), at(-ti, 1.0)],
            MARK.stroke_width(2),
        ))?;
        // Near normal incidence the two lines coincide along the lobe's axis, where labels
        // would sit on the data: they are left out there (the heading gives θi).
        if ti.abs() >= 5.0 {
            let (x, y) = at(ti, 0.9);
            text(area, "mirror", (x + 6, y - 6), &mark)?;
            let (x, y) = at(-ti, 0.9);
            text_right(area, "light", (x - 6, y - 6), &mark)?;
        }
    }

    // Overlays, then the data on top; lines break where they leave the scale.
    for (k, c) in panel.overlays.iter().enumerate() {
        let pts = c
            .values
            .iter()
            .map(|&(t, v)| in_range(&scale, v).then(|| at(t, scale.unit(v))));
        broken_line(area, pts, palette(k).stroke_width(2), c.flag.is_some())?;
    }
    let line = s
        .points
        .iter()
        .map(|p| shown(&scale, p.brdf).then(|| at(p.theta_deg, scale.unit(p.brdf))));
    broken_line(area, line, DATA.mix(0.5).into(), false)?;
    for p in &s.points {
        let (lo, hi) = (scale.unit(p.brdf - p.stderr), scale.unit(p.brdf + p.stderr));
        if hi > lo {
            area.draw(&PathElement::new(
                vec![at(p.theta_deg, lo), at(p.theta_deg, hi)],
                DATA,
            ))?;
        }
        if !shown(&scale, p.brdf) {
            continue;
        }
        area.draw(&Circle::new(
            at(p.theta_deg, scale.unit(p.brdf)),
            2,
            DATA.filled(),
        ))?;
    }

    // The panel's own legend, under its scale.
    legend_strip(area, &legend, (8, cy + 38), w - 16, &font(LEGEND_PX))?;
    Ok(())
}

/// Size of legend text (with the tick labels, the smallest text of a lobe panel).
const LEGEND_PX: f64 = 12.0;

/// A polar panel's legend: the data, then each overlay.
fn polar_legend(panel: &LobePanel) -> Vec<(String, Mark)> {
    let mut legend = vec![data_entry()];
    legend.extend(
        panel
            .overlays
            .iter()
            .enumerate()
            .map(|(k, c)| curve_entry(c, palette(k))),
    );
    legend
}

/// A Cartesian panel's legend: the polar one and the light and mirror lines.
fn cartesian_legend(panel: &LobePanel) -> Vec<(String, Mark)> {
    let mut legend = polar_legend(panel);
    legend.push((
        "light (−θi) and mirror (+θi)".to_string(),
        Mark::Dashed(MARK),
    ));
    legend
}

/// Space under a polar panel's disk, `w` pixels wide: its scale labels and its legend.
fn polar_bottom(legend: &[(String, Mark)], w: i32) -> i32 {
    42 + legend_strip_height(legend, w - 16, &font(LEGEND_PX))
}

/// Height of a Cartesian panel's legend strip, `w` pixels wide.
fn cartesian_strip(legend: &[(String, Mark)], w: i32) -> i32 {
    6 + legend_strip_height(legend, w - 16, &font(LEGEND_PX))
}

/// A Cartesian lobe panel: BRDF against signed θo with ±1 standard error bars, overlays, a
/// legend, and dashed lines at the light (−θi) and mirror (+θi) directions.
pub(crate) fn draw_cartesian(
    area: &Area,
    panel: &LobePanel,
    heading: &str,
    theta_i_deg: f64,
    opts: &LobeOptions,
) -> DrawResult {
    let scale = panel_scale(panel, opts);
    // Values are drawn in a linear coordinate y = f (linear) or y = log10 f (log).
    let y = |v: f64| {
        if scale.log {
            v.max(scale.lo).log10()
        } else {
            v.clamp(scale.lo, scale.hi)
        }
    };
    let (y0, y1) = (y(scale.lo), y(scale.hi));
    let yticks: Vec<f64> = scale.ticks().into_iter().map(y).collect();
    let xticks: Vec<f64> = (-3..=3).map(|k| k as f64 * 30.0).collect();
    let log = scale.log;
    // The legend goes in a strip under the axes, where it cannot cover the data.
    let legend = cartesian_legend(panel);
    let (w, h) = area.dim_in_pixel();
    let (plot, strip) = area.split_vertically(h as i32 - cartesian_strip(&legend, w as i32));
    let area = &plot;
    let ax = Axes::draw(
        area,
        &AxesSpec {
            heading,
            x: (-90.0, 90.0),
            y: (y0, y1),
            xticks: &xticks,
            yticks: &yticks,
            xfmt: &|v| format!("{v:.0}°"),
            yfmt: &|v| tick_label(if log { 10f64.powf(v) } else { v }),
            xlabel: "signed θo (mirror side > 0)",
            ylabel: if log {
                "BRDF (1/sr), log scale"
            } else {
                "BRDF (1/sr)"
            },
        },
    )?;
    ax.dashed(area, (-theta_i_deg, y0), (-theta_i_deg, y1), MARK)?;
    ax.dashed(area, (theta_i_deg, y0), (theta_i_deg, y1), MARK)?;
    for (k, c) in panel.overlays.iter().enumerate() {
        let pts = c
            .values
            .iter()
            .map(|&(t, v)| in_range(&scale, v).then(|| ax.map((t, y(v)))));
        broken_line(area, pts, palette(k).stroke_width(2), c.flag.is_some())?;
    }
    for p in &panel.slice.points {
        if p.stderr > 0.0 {
            let (a, b) = (
                ax.map((p.theta_deg, y(p.brdf - p.stderr))),
                ax.map((p.theta_deg, y(p.brdf + p.stderr))),
            );
            area.draw(&PathElement::new(vec![a, b], DATA))?;
        }
        if !shown(&scale, p.brdf) {
            continue;
        }
        area.draw(&Circle::new(
            ax.map((p.theta_deg, y(p.brdf))),
            2,
            DATA.filled(),
        ))?;
    }
    let (w, _) = strip.dim_in_pixel();
    legend_strip(&strip, &legend, (8, 0), w as i32 - 16, &font(LEGEND_PX))?;
    Ok(())
}
