//! hemisphere.png: the whole table of each incident direction as a false-colour map over the
//! projected disk of outgoing directions.
//!
//! A pixel at (x, y) of the unit disk (x to the right, y up) shows the bin of the outgoing
//! direction with sin θo cos φo = x, sin θo sin φo = y, so the centre is the normal, the rim the
//! horizon, φo = 0° is to the right and φo = 90° at the top; equal areas of the disk are equal
//! projected solid angles. Faint circles mark θo = 30° and 60°. A white ring marks the mirror
//! direction (θi, φi + 180°) and a white cross the direction toward the light (θi, φi). The
//! colour map is viridis, linear over [0, max] or logarithmic over `decades` decades below the
//! largest value (rounded up to a decade), with its colour bar beside each panel. The range is
//! one for every panel (the largest value of the whole table), so panels compare by colour;
//! `per_panel` gives each panel its own. Bins no path left through are painted light grey,
//! apart from the colour map, so that "no data" never reads as "small".
//!
//! The table's bins are uniform in θo, so near the pole a bin is a thin wedge of little solid
//! angle and few rays: drawn as they are, they make a radial star of noise. By default
//! (`merge_pole`) each row is shown in groups of neighbouring φ columns, the fewest that make
//! a display cell about as wide on the disk (sin θo · group · Δφ) as it is deep (cos θo · Δθ),
//! each cell the mean of its bins (the bins of a row have equal solid angles, so the mean is
//! the group's own BRDF estimate); a cell is grey only when none of its bins saw a path.
//! The table is unchanged; `render_hemisphere_panels` draws one panel per figure, a column
//! wide.

use super::canvas::{self, Area, DrawResult, Scale, font, text, text_centred, tick_label, viridis};
use crate::report::{IncidentTable, RunTable};
use crate::table::Binning;
use crate::{Error, Result};
use glam::DVec3;
use plotters::prelude::*;
use std::path::Path;

/// How the maps are coloured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HemisphereOptions {
    /// Logarithmic colour scale.
    pub log_scale: bool,
    /// Decades shown on a logarithmic scale.
    pub decades: f64,
    /// Each panel coloured over its own range (false: one range for all).
    pub per_panel: bool,
    /// Near the pole, show the mean of neighbouring φ bins of a row ([`pole_groups`]), so that
    /// a display cell is about as wide as it is deep instead of a thin noisy wedge (false:
    /// every bin on its own).
    pub merge_pole: bool,
}

impl Default for HemisphereOptions {
    fn default() -> Self {
        Self {
            log_scale: true,
            decades: 4.0,
            per_panel: false,
            merge_pole: true,
        }
    }
}

const PANEL_W: i32 = 440;
const PANEL_H: i32 = 410;
const TITLE_H: i32 = 44;
const RADIUS: i32 = 150;
/// Panels per row.
const COLUMNS: usize = 4;

/// Pixel size of hemisphere.png for `n` incident directions.
pub fn hemisphere_size(n: usize) -> (u32, u32) {
    let n = n.max(1);
    let cols = n.min(COLUMNS);
    let rows = n.div_ceil(COLUMNS);
    (
        (cols as i32 * PANEL_W) as u32,
        (TITLE_H + rows as i32 * PANEL_H) as u32,
    )
}

/// Centre (pixels of the whole picture) and radius of the disk of panel `k`.
pub fn disk_geometry(k: usize) -> ((i32, i32), i32) {
    let (col, row) = ((k % COLUMNS) as i32, (k / COLUMNS) as i32);
    (
        (
            col * PANEL_W + 40 + RADIUS,
            TITLE_H + row * PANEL_H + 52 + RADIUS,
        ),
        RADIUS,
    )
}

/// The table value painted at the point (x, y) of the unit disk (None outside it).
pub fn disk_value(
    inc: &IncidentTable,
    binning: Binning,
    channel: usize,
    x: f64,
    y: f64,
) -> Option<f64> {
    disk_bin(binning, x, y).map(|b| inc.brdf(b, channel))
}

/// The table bin under the point (x, y) of the unit disk (None outside it).
pub fn disk_bin(binning: Binning, x: f64, y: f64) -> Option<usize> {
    let s2 = x * x + y * y;
    if s2 > 1.0 {
        return None;
    }
    Some(binning.bin_of(DVec3::new(x, y, (1.0 - s2).sqrt())))
}

/// For each θ row of `binning`, how many neighbouring φ columns one display cell merges: the
/// smallest divisor g of `phi_bins` with g · sin θ · Δφ ≥ cos θ · Δθ at the row's middle θ (the
/// cell's width on the disk at least its depth), and 1 where a single bin is already as wide.
pub fn pole_groups(binning: Binning) -> Vec<usize> {
    let (dt, dp) = (
        std::f64::consts::FRAC_PI_2 / binning.theta_bins as f64,
        std::f64::consts::TAU / binning.phi_bins as f64,
    );
    let divisors: Vec<usize> = (1..=binning.phi_bins)
        .filter(|&g| binning.phi_bins.is_multiple_of(g))
        .collect();
    (0..binning.theta_bins)
        .map(|ti| {
            let (a, b) = binning.theta_edges(ti);
            let t = 0.5 * (a + b);
            let (depth, per_column) = (t.cos() * dt, t.sin() * dp);
            divisors
                .iter()
                .copied()
                .find(|&g| g as f64 * per_column >= depth)
                .unwrap_or(binning.phi_bins)
        })
        .collect()
}

/// What a display cell shows: the mean BRDF of its bins, or None when none of them saw a path.
fn cell_value(
    inc: &IncidentTable,
    binning: Binning,
    channel: usize,
    bin: usize,
    group: usize,
) -> Option<f64> {
    let (row, col) = (bin / binning.phi_bins, bin % binning.phi_bins);
    let first = row * binning.phi_bins + col / group * group;
    let bins = first..first + group;
    if bins.clone().all(|b| inc.rays[b] == 0) {
        return None;
    }
    Some(bins.map(|b| inc.brdf(b, channel)).sum::<f64>() / group as f64)
}

/// The colour of bins that no path left through.
pub const EMPTY: RGBColor = RGBColor(214, 214, 214);

/// The largest value the colour range of panel `inc` spans: its own, or the table's.
fn range_max(table: &RunTable, inc: &IncidentTable, channel: usize, per_panel: bool) -> f64 {
    let max_of = |t: &IncidentTable| {
        (0..t.rays.len())
            .map(|b| t.brdf(b, channel))
            .fold(0.0, f64::max)
    };
    if per_panel {
        max_of(inc)
    } else {
        table.incidents.iter().map(max_of).fold(0.0, f64::max)
    }
}

/// Renders hemisphere.png for channel `channel` of `table` to `path`.
pub fn render_hemisphere(
    title: &str,
    table: &RunTable,
    channel: usize,
    opts: &HemisphereOptions,
    path: &Path,
) -> Result<()> {
    if channel >= table.channels().len() {
        return Err(Error::field(
            "channel",
            channel,
            format!("a channel index below {}", table.channels().len()),
        ));
    }
    canvas::render_png(path, hemisphere_size(table.incidents.len()), |root| {
        let w = root.dim_in_pixel().0 as i32;
        text_centred(
            root,
            "BRDF over the projected hemisphere",
            (w / 2, 4),
            &font(18.0),
        )?;
        text_centred(root, title, (w / 2, 24), &font(14.0))?;
        for (k, inc) in table.incidents.iter().enumerate() {
            let max = range_max(table, inc, channel, opts.per_panel);
            let ((cx, cy), radius) = disk_geometry(k);
            let layout = PanelLayout {
                centre: (cx, cy),
                radius,
                heading_x: cx + 40,
                footer: (cx - radius - 20, PANEL_W - 40),
            };
            draw_panel(root, &layout, inc, table.binning, channel, max, opts)?;
        }
        Ok(())
    })
}

/// Width of a single-panel figure ([`render_hemisphere_panels`]), as a lobe panel's: meant to
/// be set a column wide, where its 12 px text is at least 8 pt.
pub const HEMI_PANEL_W: u32 = super::COLUMN_W;
/// Disk radius and centre of a single-panel figure.
const HEMI_PANEL_R: i32 = 86;
const HEMI_PANEL_CX: i32 = 126;
const HEMI_PANEL_CY: i32 = HEMI_PANEL_R + 50;

/// The footer's lines, wrapped to `width` pixels.
fn footer_lines(width: i32) -> Vec<String> {
    canvas::wrap(
        "rings: θo = 30°, 60°; rim: φo; grey: no path; ○ mirror, + light",
        width,
        &font(12.0),
    )
}

/// Pixel size of a single-panel hemisphere figure.
pub fn hemisphere_panel_size() -> (u32, u32) {
    let lines = footer_lines(HEMI_PANEL_W as i32 - 16).len() as i32;
    (
        HEMI_PANEL_W,
        (HEMI_PANEL_CY + HEMI_PANEL_R + 22 + 16 * lines + 4) as u32,
    )
}

/// The file a single-panel hemisphere figure of `i` is written to (with its SVG twin).
pub fn hemisphere_panel_name(i: crate::geometry::Incident) -> String {
    super::panel_name("hemisphere", &super::lobes::incident_tag(i))
}

/// Writes each incident direction's map as a figure of its own, a column wide, into `dir`
/// ([`hemisphere_panel_name`], PNG and SVG), coloured as [`render_hemisphere`] colours them
/// (one range for all unless `per_panel`). Returns the paths written, PNG then SVG.
pub fn render_hemisphere_panels(
    table: &RunTable,
    channel: usize,
    opts: &HemisphereOptions,
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>> {
    let mut written = Vec::new();
    for inc in &table.incidents {
        let max = range_max(table, inc, channel, opts.per_panel);
        let path = dir.join(hemisphere_panel_name(inc.incident));
        let layout = PanelLayout {
            centre: (HEMI_PANEL_CX, HEMI_PANEL_CY),
            radius: HEMI_PANEL_R,
            heading_x: HEMI_PANEL_W as i32 / 2,
            footer: (8, HEMI_PANEL_W as i32 - 16),
        };
        canvas::render_png(&path, hemisphere_panel_size(), |root| {
            draw_panel(root, &layout, inc, table.binning, channel, max, opts)
        })?;
        written.extend(canvas::png_and_svg(path));
    }
    Ok(written)
}

/// Where a panel is drawn: its disk, the centre of its heading, and its footer's left edge
/// and width.
struct PanelLayout {
    centre: (i32, i32),
    radius: i32,
    heading_x: i32,
    footer: (i32, i32),
}

fn draw_panel(
    root: &Area,
    layout: &PanelLayout,
    inc: &IncidentTable,
    binning: Binning,
    channel: usize,
    max: f64,
    opts: &HemisphereOptions,
) -> DrawResult {
    let ((cx, cy), r) = (layout.centre, layout.radius);
    let groups = if opts.merge_pole {
        pole_groups(binning)
    } else {
        vec![1; binning.theta_bins]
    };
    let scale = Scale::new(max, opts.log_scale, opts.decades);
    let i = inc.incident;
    let albedo = inc.albedo.get(channel).copied().unwrap_or(0.0);
    text_centred(
        root,
        &format!(
            "θi = {}°, φi = {}°, albedo {albedo:.4}",
            canvas::short(i.theta_i_deg),
            canvas::short(i.phi_i_deg)
        ),
        (layout.heading_x, cy - r - 44),
        &font(16.0),
    )?;

    // The map, as one image (embedded as such in the SVG); pixels outside the disk stay white.
    let side = 2 * r as usize;
    let mut map = vec![255u8; side * side * 3];
    for py in -r..r {
        for px in -r..r {
            let (x, y) = ((px as f64 + 0.5) / r as f64, -(py as f64 + 0.5) / r as f64);
            if let Some(b) = disk_bin(binning, x, y) {
                let group = groups[b / binning.phi_bins];
                let c = match cell_value(inc, binning, channel, b, group) {
                    None => EMPTY,
                    Some(v) => viridis(scale.unit(v)),
                };
                let k = 3 * ((py + r) as usize * side + (px + r) as usize);
                map[k..k + 3].copy_from_slice(&[c.0, c.1, c.2]);
            }
        }
    }
    let image = BitMapElement::with_owned_buffer((cx - r, cy - r), (side as u32, side as u32), map)
        .expect("the buffer holds side × side RGB pixels");
    root.draw(&image)?;
    let circle = |s: f64| -> Vec<(i32, i32)> {
        (0..=240)
            .map(|j| {
                let a = j as f64 / 240.0 * std::f64::consts::TAU;
                (
                    cx + (s * r as f64 * a.cos()).round() as i32,
                    cy - (s * r as f64 * a.sin()).round() as i32,
                )
            })
            .collect()
    };
    for t in [30f64, 60.0] {
        root.draw(&PathElement::new(
            circle(t.to_radians().sin()),
            WHITE.mix(0.45),
        ))?;
    }
    root.draw(&PathElement::new(circle(1.0), RGBColor(90, 90, 90)))?;
    let small = font(12.0);
    text(root, "0°", (cx + r + 5, cy - 7), &small)?;
    text_centred(root, "90°", (cx, cy - r - 18), &small)?;
    text(root, "180°", (cx - r - 34, cy - 7), &small)?;
    text_centred(root, "270°", (cx, cy + r + 4), &small)?;
    let (fx, fw) = layout.footer;
    for (k, line) in footer_lines(fw).iter().enumerate() {
        text(root, line, (fx, cy + r + 22 + 16 * k as i32), &font(12.0))?;
    }

    // Mirror and light directions.
    let (st, _) = i.theta_i_deg.to_radians().sin_cos();
    let phi = i.phi_i_deg.to_radians();
    let px = |s: f64, a: f64| {
        (
            cx + (s * r as f64 * a.cos()).round() as i32,
            cy - (s * r as f64 * a.sin()).round() as i32,
        )
    };
    let m = px(st, phi + std::f64::consts::PI);
    root.draw(&Circle::new(m, 8, BLACK.stroke_width(1)))?;
    root.draw(&Circle::new(m, 7, WHITE.stroke_width(2)))?;
    let l = px(st, phi);
    for (a, b) in [((-6, 0), (6, 0)), ((0, -6), (0, 6))] {
        root.draw(&PathElement::new(
            vec![(l.0 + a.0, l.1 + a.1), (l.0 + b.0, l.1 + b.1)],
            WHITE.stroke_width(2),
        ))?;
    }

    // Colour bar.
    let (bx, top, bottom) = (cx + r + 30, cy - r, cy + r);
    for y in top..=bottom {
        let t = (bottom - y) as f64 / (bottom - top) as f64;
        root.draw(&PathElement::new(vec![(bx, y), (bx + 14, y)], viridis(t)))?;
    }
    root.draw(&Rectangle::new(
        [(bx, top), (bx + 14, bottom)],
        RGBColor(90, 90, 90),
    ))?;
    for v in scale.ticks() {
        let y = bottom - (scale.unit(v) * (bottom - top) as f64).round() as i32;
        root.draw(&PathElement::new(vec![(bx + 14, y), (bx + 18, y)], BLACK))?;
        text(root, &tick_label(v), (bx + 21, y - 6), &font(12.0))?;
    }
    let label = if scale.log { "1/sr (log)" } else { "1/sr" };
    text_centred(root, label, (bx + 10, top - 20), &font(12.0))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::tables::synthetic_table;
    use std::f64::consts::{FRAC_PI_2, TAU};

    #[test]
    fn the_largest_disk_value_is_at_the_mirror_direction() {
        let table = synthetic_table(0.1, &[(40.0, 30.0)], (45, 90));
        let inc = &table.incidents[0];
        let mut best = (f64::MIN, 0.0, 0.0);
        for j in 0..200 {
            for i in 0..200 {
                let (x, y) = (i as f64 / 100.0 - 1.0, j as f64 / 100.0 - 1.0);
                if let Some(v) = disk_value(inc, table.binning, 0, x, y)
                    && v > best.0
                {
                    best = (v, x, y);
                }
            }
        }
        let a = 210f64.to_radians();
        let s = 40f64.to_radians().sin();
        assert!(
            (best.1 - s * a.cos()).abs() < 0.05 && (best.2 - s * a.sin()).abs() < 0.05,
            "{best:?}"
        );
    }

    #[test]
    fn panels_share_one_range_and_empty_bins_stand_apart() {
        let mut table = synthetic_table(0.3, &[(0.0, 0.0), (60.0, 0.0)], (9, 12));
        // The second direction is a thousand times dimmer, and one of its bins is empty.
        for v in &mut table.incidents[1].brdf {
            *v *= 1e-3;
        }
        table.incidents[1].rays[0] = 0;
        table.incidents[1].brdf[0] = 0.0;
        let own = |k: usize| range_max(&table, &table.incidents[k], 0, true);
        let shared = |k: usize| range_max(&table, &table.incidents[k], 0, false);
        assert_eq!(shared(0), shared(1));
        assert_eq!(shared(1), own(0).max(own(1)));
        // The dim panel is coloured on the table's range, not lifted to its own.
        assert!(own(1) < 0.01 * shared(1));
        // Drawn: the empty bin (θo < 10°, φo < 30°) has the empty colour in panel 1 and not in
        // panel 0, and the empty colour is none of the map's.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("h.png");
        let raw = HemisphereOptions {
            merge_pole: false,
            ..HemisphereOptions::default()
        };
        render_hemisphere("t", &table, 0, &raw, &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        let (_, r) = disk_geometry(0);
        // A pixel of bin 0 (as draw_panel maps pixels to the disk).
        let (px, py) = (12, -4);
        let (x, y) = ((px as f64 + 0.5) / r as f64, -(py as f64 + 0.5) / r as f64);
        assert_eq!(disk_bin(table.binning, x, y), Some(0));
        let at = |k: usize| {
            let ((cx, cy), _) = disk_geometry(k);
            img.get_pixel((cx + px) as u32, (cy + py) as u32).0
        };
        assert_eq!(at(1), [EMPTY.0, EMPTY.1, EMPTY.2]);
        assert_ne!(at(0), [EMPTY.0, EMPTY.1, EMPTY.2]);
        for t in 0..=100 {
            let c = viridis(t as f64 / 100.0);
            assert_ne!((c.0, c.1, c.2), (EMPTY.0, EMPTY.1, EMPTY.2));
        }
        // Merged near the pole (the default), bin 0 shares a display cell with bins that saw
        // paths: the cell shows their mean, in the map's colours.
        render_hemisphere("t", &table, 0, &HemisphereOptions::default(), &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        let ((cx, cy), _) = disk_geometry(1);
        let px = img.get_pixel((cx + px) as u32, (cy + py) as u32).0;
        let g = pole_groups(table.binning)[0];
        assert!(g > 1, "{g}");
        let inc = &table.incidents[1];
        let mean = (0..g).map(|b| inc.brdf(b, 0)).sum::<f64>() / g as f64;
        let scale = Scale::new(shared(1), true, 4.0);
        let c = viridis(scale.unit(mean));
        assert_eq!(px, [c.0, c.1, c.2]);
    }

    #[test]
    fn pole_groups_make_cells_about_as_wide_as_deep() {
        // 5° × 5° bins: a row keeps its bins from θo = 45° outward (a bin is already as wide
        // as deep there); nearer the pole it merges the fewest columns, a divisor of 72, that
        // make a cell at least as wide as deep; the first row merges the most.
        for (nt, np) in [(18usize, 72usize), (90, 180), (9, 12), (45, 90)] {
            let b = Binning::new(nt, np);
            let groups = pole_groups(b);
            let (dt, dp) = (FRAC_PI_2 / nt as f64, TAU / np as f64);
            for (ti, &g) in groups.iter().enumerate() {
                assert_eq!(np % g, 0, "{nt}×{np} row {ti}: {g}");
                let (lo, hi) = b.theta_edges(ti);
                let t = 0.5 * (lo + hi);
                let wide = |g: usize| g as f64 * t.sin() * dp >= t.cos() * dt;
                assert!(wide(g) || g == np, "{nt}×{np} row {ti}: {g}");
                let smaller = (1..g).rev().find(|d| np % d == 0);
                if let Some(d) = smaller {
                    assert!(!wide(d), "{nt}×{np} row {ti}: {d} would do");
                }
                if t >= 45f64.to_radians() && dp >= dt {
                    assert_eq!(g, 1, "{nt}×{np} row {ti}");
                }
            }
            assert!(groups.windows(2).all(|w| w[0] >= w[1]), "{groups:?}");
            assert!(groups[0] > 1);
        }
    }

    #[test]
    fn panels_tile_the_picture() {
        assert_eq!(hemisphere_size(1), (440, 454));
        assert_eq!(hemisphere_size(6), (4 * 440, 44 + 2 * 410));
        let ((cx, cy), r) = disk_geometry(5);
        assert!(cx - r - 36 >= 440 && cx + r + 90 <= 2 * 440 && cy + r + 40 <= 44 + 2 * 410);
    }
}
