//! overlay.png (`microsurf overlay RUN_DIR… --out FILE`): the lobes of several runs in one
//! figure, to read how surfaces of equal α but different statistics (spectra, correlation
//! lengths, effects) scatter differently.
//!
//! One panel per incident direction the runs share (matched by θi and φi): the BRDF of the
//! first channel in the plane of incidence against signed θo (mirror side > 0), on a log scale
//! spanning four decades below the largest value, one colour per run, each bin a dot with its
//! ±1 standard error bar and the dots of a run joined; bins below the scale are left out. The
//! light (−θi) and mirror (+θi) directions are dashed.

use super::axes::{self, Axes, AxesSpec, Mark, along};
use super::canvas::{self, Scale, font, palette, text_centred, tick_label};
use super::slice::{Slice, in_plane};
use crate::Result;
use crate::report::RunTable;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Decades below the top of the shared scale.
const DECADES: f64 = 4.0;

/// One run's slice in one panel.
pub struct OverlayCurve {
    /// The legend's name of the run.
    pub name: String,
    /// Its plane-of-incidence slice.
    pub slice: Slice,
}

/// One panel: an incident direction and the runs' slices.
pub struct OverlayPanel {
    /// θi, degrees.
    pub theta_i_deg: f64,
    /// φi, degrees.
    pub phi_i_deg: f64,
    /// One curve per run, in the runs' order.
    pub curves: Vec<OverlayCurve>,
}

/// The panels of `runs` (name, table): one per incident direction every run has, in the first
/// run's order, channel 0 of each. Empty when they share none.
pub fn overlay_panels(runs: &[(String, &RunTable)]) -> Vec<OverlayPanel> {
    let Some((_, first)) = runs.first() else {
        return Vec::new();
    };
    first
        .incidents
        .iter()
        .filter_map(|inc| {
            let i = inc.incident;
            let curves: Option<Vec<OverlayCurve>> = runs
                .iter()
                .map(|(name, t)| {
                    t.incidents
                        .iter()
                        .find(|r| r.incident == i)
                        .map(|r| OverlayCurve {
                            name: name.clone(),
                            slice: in_plane(r, t.binning, 0),
                        })
                })
                .collect();
            curves.map(|curves| OverlayPanel {
                theta_i_deg: i.theta_i_deg,
                phi_i_deg: i.phi_i_deg,
                curves,
            })
        })
        .collect()
}

/// Width and height of the figure of `panels` panels (two per row).
pub fn overlay_size(panels: usize) -> (u32, u32) {
    let rows = panels.div_ceil(2).max(1) as u32;
    (1400, 80 + 520 * rows)
}

/// Draws `panels` under `title` into the PNG `path`.
pub fn render_overlay(title: &str, panels: &[OverlayPanel], path: &Path) -> Result<()> {
    let size = overlay_size(panels.len());
    canvas::render_png(path, size, |root| {
        let w = root.dim_in_pixel().0 as i32;
        text_centred(root, title, (w / 2, 14), &font(22.0))?;
        let body = root.margin(60, 10, 10, 10);
        let rows = panels.len().div_ceil(2).max(1);
        let cells = body.split_evenly((rows, 2));
        for (panel, cell) in panels.iter().zip(&cells) {
            let heading = format!(
                "θi = {}°, φi = {}°: plane of incidence",
                panel.theta_i_deg, panel.phi_i_deg
            );
            draw_panel(cell, panel, &heading, true)?;
        }
        Ok(())
    })
}

/// The single-panel figures [`render_overlay_panels`] writes beside the figure `png`: for each
/// panel `panel-<stem>-ti<θi>` (with `-pi<φi>` when φi is not 0), `<stem>` being the figure's
/// file stem.
pub fn overlay_panel_names(png: &Path, panels: &[OverlayPanel]) -> Vec<PathBuf> {
    let stem = png
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let dir = png.parent().unwrap_or(Path::new(""));
    panels
        .iter()
        .map(|p| {
            let i = crate::geometry::Incident {
                theta_i_deg: p.theta_i_deg,
                phi_i_deg: p.phi_i_deg,
            };
            dir.join(super::panel_name(&stem, &super::lobes::incident_tag(i)))
        })
        .collect()
}

/// Writes each panel of the figure `png` ([`render_overlay`]) as a figure of its own, a paper's
/// column wide ([`super::COLUMN_W`]), beside it ([`overlay_panel_names`], PNG and SVG), with the
/// legend under the frame. Returns the paths written, PNG then SVG.
pub fn render_overlay_panels(png: &Path, panels: &[OverlayPanel]) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (panel, path) in panels.iter().zip(overlay_panel_names(png, panels)) {
        let heading = format!("θi = {}°, φi = {}°", panel.theta_i_deg, panel.phi_i_deg);
        axes::render_column(&path, &legend(panel), &[], |area| {
            draw_panel(area, panel, &heading, false)
        })?;
        written.extend(canvas::png_and_svg(path));
    }
    Ok(written)
}

const MARK: RGBColor = RGBColor(150, 150, 150);

/// A panel's legend: each run's colour, then the error bars' and dashed lines' meaning.
fn legend(panel: &OverlayPanel) -> Vec<(String, Mark)> {
    let mut legend = axes::palette_lines(panel.curves.iter().map(|c| &c.name));
    legend.push((
        "±1 standard error; light (−θi) and mirror (+θi) dashed".to_string(),
        Mark::Dashed(MARK),
    ));
    legend
}

/// One panel under `heading`; its legend in the corner that hides the least of the data when
/// `corner_legend` (else the caller draws it).
fn draw_panel(
    area: &canvas::Area,
    panel: &OverlayPanel,
    heading: &str,
    corner_legend: bool,
) -> canvas::DrawResult {
    let top = panel
        .curves
        .iter()
        .flat_map(|c| c.slice.points.iter().map(|p| p.brdf + p.stderr))
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max);
    let scale = Scale::new(top, true, DECADES);
    let y = |v: f64| v.max(scale.lo).log10();
    let (y0, y1) = (y(scale.lo), y(scale.hi));
    let yticks: Vec<f64> = scale.ticks().into_iter().map(y).collect();
    let xticks: Vec<f64> = (-3..=3).map(|k| k as f64 * 30.0).collect();
    let ax = Axes::draw(
        area,
        &AxesSpec {
            heading,
            x: (-90.0, 90.0),
            y: (y0, y1),
            xticks: &xticks,
            yticks: &yticks,
            xfmt: &|v| format!("{v:.0}°"),
            yfmt: &|v| tick_label(10f64.powf(v)),
            xlabel: "signed θo (mirror side > 0)",
            ylabel: "BRDF (1/sr), log scale",
        },
    )?;
    let t = panel.theta_i_deg;
    ax.dashed(area, (-t, y0), (-t, y1), MARK)?;
    ax.dashed(area, (t, y0), (t, y1), MARK)?;
    let mut drawn: Vec<(f64, f64)> = Vec::new();
    for (k, c) in panel.curves.iter().enumerate() {
        let colour = palette(k);
        let shown: Vec<(f64, f64, f64)> = c
            .slice
            .points
            .iter()
            .filter(|p| p.brdf > scale.lo && p.brdf.is_finite())
            .map(|p| (p.theta_deg, p.brdf, p.stderr))
            .collect();
        let data: Vec<(f64, f64)> = shown.iter().map(|&(t, v, _)| (t, y(v))).collect();
        drawn.extend(along(&data, 4));
        let line: Vec<(i32, i32)> = data.iter().map(|&p| ax.map(p)).collect();
        if line.len() > 1 {
            area.draw(&PathElement::new(line, colour.stroke_width(1)))?;
        }
        for &(t, v, e) in &shown {
            if e > 0.0 {
                let (a, b) = (ax.map((t, y(v - e))), ax.map((t, y(v + e))));
                area.draw(&PathElement::new(vec![a, b], colour))?;
            }
            area.draw(&Circle::new(ax.map((t, y(v))), 3, colour.filled()))?;
        }
    }
    if corner_legend {
        ax.legend_clear(area, &legend(panel), &drawn)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_are_the_directions_every_run_shares() {
        let a = crate::fixtures::tables::synthetic_table(0.3, &[(0.0, 0.0), (30.0, 0.0)], (9, 12));
        let b =
            crate::fixtures::tables::synthetic_table(0.5, &[(30.0, 0.0), (60.0, 0.0)], (18, 24));
        let panels = overlay_panels(&[("a".into(), &a), ("b".into(), &b)]);
        assert_eq!(panels.len(), 1);
        assert_eq!(panels[0].theta_i_deg, 30.0);
        let names: Vec<&str> = panels[0].curves.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        // Each curve is its own table's slice, at its own resolution.
        assert_eq!(panels[0].curves[0].slice.points.len(), 18);
        assert_eq!(panels[0].curves[1].slice.points.len(), 36);
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o.png");
        render_overlay("t", &panels, &out).unwrap();
        let png = std::fs::read(&out).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
