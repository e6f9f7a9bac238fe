//! Pictures of a run, rendered in pure Rust (plotters on an RGB buffer, an embedded DejaVu Sans
//! font, PNG encoding by `image`) and written atomically (temporary file + rename).
//!
//! - `lobes.rs` → lobes.png: the BRDF in the plane of incidence and in the cross plane, as polar
//!   plots with error bars and a Cartesian companion, one row per incident direction.
//! - `hemisphere.rs` → hemisphere.png: the whole table over the projected disk of outgoing
//!   directions, false colour, with the mirror direction marked.
//! - `spheres.rs` → spheres.png: spheres shaded with the simulated BRDF (in colour from
//!   channels r, g, b) and any other BRDF given, under a directional light, a point light and
//!   a spotlight.
//! - `sweep.rs` → sweep.png: lobes across α and the fitted Blinn-Phong and Phong exponents and fit
//!   errors against α (data supplied by the caller).
//! - `orders.rs` → orders.png and retro.png: each scattering order's energy against α, the
//!   simulated surface against the Smith microsurface walk, and the retro-reflection ratio
//!   against α (data supplied by the caller).
//! - `slice.rs`: slices of a table and curves of analytic BRDFs along them.
//!
//! Every renderer is a function of in-memory data (a [`RunTable`], slices, curves) to one PNG
//! file, so the pictures come out the same from a fresh run ([`plot_run`]) and from a run
//! directory read back from disk ([`plot_table`] with `io::read::read_run_dir`).

pub mod accuracy;
mod axes;
mod backend;
mod canvas;
pub mod hemisphere;
pub mod lobes;
pub mod orders;
pub mod overlay;
pub mod slice;
pub mod smith;
pub mod spheres;
pub mod sweep;

pub use crate::analytic::{Brdf, TableBrdf};
pub use backend::{TextBox, record_text};
pub use hemisphere::{HemisphereOptions, render_hemisphere};
pub use lobes::{LobeOptions, LobePanel, LobeRow, lobe_rows, render_lobes};
pub use orders::{FigureText, OrderPanel, OrderSeries, render_orders};
pub use slice::{Curve, Slice, SlicePoint};
pub use spheres::{Light, SphereLights, render_sphere_rows, render_spheres, shade_sphere};
pub use sweep::{ExponentPoint, FitErrors, SweepData, SweepLobe, render_sweep};

use crate::report::RunReport;
use crate::report::RunTable;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Width in pixels of every single-panel figure (`--panels`): meant to be set a paper's column
/// wide (3.33 in, 240 pt, or wider), where its smallest text, 12 px from ascent to descent (a
/// 10.3 px em in DejaVu Sans), is at least 8.25 pt.
pub const COLUMN_W: u32 = 300;

/// The file a single-panel figure of the figure `stem` (`lobes`, `sweep`, `accuracy`…) is
/// written to, beside the figure: `panel-<stem>-<key>.png`, with its SVG twin.
pub fn panel_name(stem: &str, key: &str) -> String {
    format!("panel-{stem}-{key}.png")
}

/// A BRDF with a name for legends and row labels (a fitted Lambert, Phong, Beckmann…).
pub struct NamedBrdf {
    /// The label shown in legends and row titles.
    pub name: String,
    /// The model, evaluated in 1/sr in the crate's (wi, wo) convention.
    pub brdf: Box<dyn Brdf + Send + Sync>,
    /// Why the model should not be read as a description of the table (a fit whose
    /// parameters ended at a bound of their range, or that reflects more than it receives):
    /// such curves are drawn dashed and the legend names the reason. `None` for a sound model.
    pub flag: Option<String>,
}

impl NamedBrdf {
    /// Boxes `brdf` under the label `name`.
    pub fn new(name: impl Into<String>, brdf: impl Brdf + Send + Sync + 'static) -> Self {
        Self {
            name: name.into(),
            brdf: Box::new(brdf),
            flag: None,
        }
    }

    /// The same model flagged as degenerate for `reason` (see [`NamedBrdf::flag`]).
    pub fn flagged(mut self, reason: impl Into<String>) -> Self {
        self.flag = Some(reason.into());
        self
    }
}

impl std::fmt::Debug for NamedBrdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NamedBrdf")
            .field("name", &self.name)
            .field("flag", &self.flag)
            .finish_non_exhaustive()
    }
}

/// What [`plot_run`] and [`plot_table`] draw.
#[derive(Debug)]
pub struct PlotOptions {
    /// Channel plotted (index into the material's channels); 0 by default.
    pub channel: usize,
    /// Logarithmic radius / value axis in lobes.png (default false: the classic linear lobe).
    pub log_lobes: bool,
    /// Logarithmic colour scale in hemisphere.png (default true: the peak would hide the rest).
    pub log_hemisphere: bool,
    /// Decades shown by logarithmic scales.
    pub decades: f64,
    /// Analytic BRDFs drawn over the simulated lobes and as extra rows of spheres.png.
    pub models: Vec<NamedBrdf>,
    /// Lights and viewer of spheres.png.
    pub lights: SphereLights,
    /// Also each lobe panel and each hemisphere map as a figure of its own, a paper's column
    /// wide ([`lobes::render_lobe_panels`], [`hemisphere::render_hemisphere_panels`]).
    pub panels: bool,
    /// One value scale per column of lobes.png ([`LobeOptions::shared`]; default false: one
    /// per panel, labelled).
    pub shared_lobe_scale: bool,
    /// Each hemisphere map over its own colour range ([`HemisphereOptions::per_panel`];
    /// default false: one range for all).
    pub per_panel_colour: bool,
}

impl Default for PlotOptions {
    fn default() -> Self {
        Self {
            channel: 0,
            log_lobes: false,
            log_hemisphere: true,
            decades: 4.0,
            models: Vec::new(),
            lights: SphereLights::default(),
            panels: false,
            shared_lobe_scale: false,
            per_panel_colour: false,
        }
    }
}

/// The picture files [`plot_table`] writes, in order: each figure as PNG and as SVG.
pub const PICTURES: [&str; 6] = crate::io::atomic::RUN_PICTURES;

/// The files a figure drawn to `png` makes: the PNG and its SVG twin beside it.
pub fn figure_files(png: &str) -> [String; 2] {
    [
        png.to_string(),
        canvas::svg_path(Path::new(png)).display().to_string(),
    ]
}

/// Writes lobes, hemisphere and spheres (PNG and SVG, [`PICTURES`]) for a fresh run into `dir`
/// (which must exist). Returns the paths written.
pub fn plot_run(report: &RunReport, dir: &Path, opts: &PlotOptions) -> Result<Vec<PathBuf>> {
    plot_table(&RunTable::from_report(report), dir, opts)
}

/// Writes lobes, hemisphere and spheres (PNG and SVG, [`PICTURES`]) for `table` into `dir`
/// (which must exist). Returns the paths written.
pub fn plot_table(table: &RunTable, dir: &Path, opts: &PlotOptions) -> Result<Vec<PathBuf>> {
    let channels = table.channels().len();
    if opts.channel >= channels {
        return Err(Error::field(
            "channel",
            opts.channel,
            format!("a channel index below {channels}"),
        ));
    }
    if !dir.is_dir() {
        return Err(Error::OutputDir {
            path: dir.to_path_buf(),
            message: "is not a directory; pictures are written into an existing run directory"
                .into(),
        });
    }
    let title = title(table, opts.channel);
    let paths: Vec<PathBuf> = PICTURES.iter().map(|n| dir.join(n)).collect();

    let lobes_by_row = lobe_rows(table, opts.channel, &opts.models);
    let lobe_opts = LobeOptions {
        log_scale: opts.log_lobes,
        decades: opts.decades,
        shared: opts.shared_lobe_scale,
        top: None,
    };
    render_lobes(&title, &lobes_by_row, &lobe_opts, &paths[0])?;

    let hemi = HemisphereOptions {
        log_scale: opts.log_hemisphere,
        decades: opts.decades,
        per_panel: opts.per_panel_colour,
        ..HemisphereOptions::default()
    };
    render_hemisphere(&title, table, opts.channel, &hemi, &paths[2])?;

    // The simulated row in colour when the material has r, g and b channels; the models are
    // fitted to one channel and drawn grey.
    let colour = spheres::rgb_channels(table.channels());
    let simulated: Vec<TableBrdf> = match colour {
        Some(rgb) => rgb
            .iter()
            .map(|&c| TableBrdf::new(table, c))
            .collect::<Result<_>>()?,
        None => vec![TableBrdf::new(table, opts.channel)?],
    };
    let label = if colour.is_some() {
        "simulated (r, g, b)".to_string()
    } else {
        "simulated".to_string()
    };
    // A flagged fit's row says so, as its lobes legend does.
    let names: Vec<String> = opts
        .models
        .iter()
        .map(|m| match &m.flag {
            Some(why) => format!("{} (flagged: {why})", m.name),
            None => m.name.clone(),
        })
        .collect();
    let mut rows: Vec<(&str, Vec<&dyn Brdf>)> = vec![(
        label.as_str(),
        simulated.iter().map(|b| b as &dyn Brdf).collect(),
    )];
    for (m, name) in opts.models.iter().zip(&names) {
        rows.push((name, vec![m.brdf.as_ref()]));
    }
    spheres::render_sphere_rows(&title, &rows, &opts.lights, &paths[4])?;
    let mut panels = Vec::new();
    if opts.panels {
        panels.extend(lobes::render_lobe_panels(&lobes_by_row, &lobe_opts, dir)?);
        panels.extend(hemisphere::render_hemisphere_panels(
            table,
            opts.channel,
            &hemi,
            dir,
        )?);
    }
    Ok(paths.into_iter().chain(panels).collect())
}

/// The headline every picture of a run carries.
fn title(t: &RunTable, channel: usize) -> String {
    let s = &t.surface;
    let alpha = if t.isotropic() {
        format!(
            "α = {} (measured {:.4})",
            canvas::short(s.alpha_requested),
            s.alpha_measured
        )
    } else {
        let turned = if s.orientation_deg_requested == 0.0 {
            String::new()
        } else {
            format!(", axes at {}°", canvas::short(s.orientation_deg_requested))
        };
        format!(
            "αx = {}, αy = {} (measured {:.4}, {:.4}){turned}",
            canvas::short(s.alpha_x_requested),
            canvas::short(s.alpha_y_requested),
            s.alpha_x_measured,
            s.alpha_y_measured
        )
    };
    let e = &t.scene.effects;
    let effects = match (e.shadowing, e.masking) {
        (true, true) => format!("shadowing + masking, ≤ {} bounces", e.max_bounces),
        (true, false) => "shadowing only".into(),
        (false, true) => format!("masking only, ≤ {} bounces", e.max_bounces),
        (false, false) => "no shadowing or masking".into(),
    };
    format!(
        "{alpha}, {effects}, {} rays per direction, channel {}, seed {}",
        t.scene.beam.rays,
        t.channels()[channel],
        t.scene.seed
    )
}
