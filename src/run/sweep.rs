//! A roughness sweep: one scene run at several isotropic α, each run compared with the models.
//!
//! `run_sweep` writes, under the output directory, one normal run directory per α
//! (`alpha_<α>/`, with compare.csv and compare.json but no pictures), then `sweep.csv`
//! ([`sweep_csv_text`]) and `sweep.png` ([`crate::plot::render_sweep`]). The whole tree is
//! staged and installed at once ([`crate::io::atomic`]), so an existing directory is checked
//! before the first α runs and an interrupted sweep leaves nothing half-written.

use crate::compare::{CompareOptions, Comparison, ModelKind, compare_run, write_comparison};
use crate::io::atomic::{DirKind, Staging};
use crate::plot::{self, LobeOptions, NamedBrdf, SweepData, SweepLobe};
use crate::report::RunTable;
use crate::run::pipeline;
use crate::scene::Scene;
use crate::{Error, Result};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// What a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Isotropic α values, in order.
    pub alphas: Vec<f64>,
    /// Rays per incident direction (`None`: the scene's).
    pub rays: Option<u64>,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// How each α's run is compared with the models (channel, bin rules, minimum rays).
    pub compare: CompareOptions,
    /// Draw sweep.png.
    pub plots: bool,
    /// With `plots`, also each panel of sweep.png, orders.png and retro.png as a figure of
    /// its own, a paper's column wide (`panel-sweep-…`, `panel-orders-…`, `panel-retro-…`).
    pub panels: bool,
    /// Replace a previous sweep directory even when it holds files microsurf did not write.
    pub force: bool,
}

/// One α of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// The isotropic Beckmann α the scene was run at (one entry of `--alphas`).
    pub alpha_requested: f64,
    /// √⟨|∇h|²⟩ measured on the generated mesh (projected-area-weighted facet slopes); it
    /// differs from the request by the finite tile's sampling of the random surface.
    pub alpha_measured: f64,
    /// The α's run directory, `<out>/alpha_<α>` ([`alpha_dir_name`]), valid once the sweep
    /// has been installed.
    pub dir: PathBuf,
    /// The run compared with the models, as written to that directory's compare.json.
    pub comparison: Comparison,
}

/// The run directory name of α inside a sweep's output: `alpha_<α>`, α as its shortest
/// round-trip decimal, in exponent notation below 1e-5 (`alpha_0.3`, `alpha_1e-300`). Any α the
/// sweep accepts gives at most `"alpha_".len()` + 24 = 30 bytes (the longest shortest
/// round-trip f64 is 24 characters, `-1.2345678901234567e-308`), far below the 255-byte name
/// limit of common file systems, and distinct α give distinct names.
pub fn alpha_dir_name(alpha: f64) -> String {
    format!("alpha_{}", crate::io::csv::number(alpha))
}

/// The scene a sweep runs at `alpha`: `scene` made isotropic at `alpha`, with `rays` rays per
/// incident direction when given, validated again as a scene.
pub fn alpha_scene(scene: &Scene, alpha: f64, rays: Option<u64>) -> Result<Scene> {
    scene.edit(|p| {
        p.surface.alpha_x = alpha;
        p.surface.alpha_y = alpha;
        if let Some(r) = rays {
            p.beam.rays = r;
        }
    })
}

/// Checks everything a sweep will run before anything is simulated or written: at least one
/// α, each in the range [`parse_alphas`] accepts, `--rays` within the scene's beam limits
/// ([`crate::scene::check_rays`], the rule `beam.rays` obeys), every α's scene through the
/// scene validation itself (its TOML read back), and each run's memory
/// ([`pipeline::check_memory`]).
pub fn validate_sweep(scene: &Scene, opts: &SweepOptions) -> Result<()> {
    if opts.alphas.is_empty() {
        return Err(Error::field("alphas", "\"\"", "at least one α"));
    }
    // A traced map's α is its own; a spectrum-mode map is rescaled to each α like a
    // synthesised spectrum.
    if let Some(map) = &scene.surface.heightmap
        && map.wrap().is_some()
    {
        return Err(Error::field(
            "alphas",
            opts.alphas
                .iter()
                .map(|a| a.to_string())
                .collect::<Vec<_>>()
                .join(","),
            format!(
                "a scene whose α can be set: its heightmap is traced as it is (periodize = \
                 {:?}); use periodize = \"spectrum\" to draw its spectrum at other α",
                map.periodize.name()
            ),
        ));
    }
    if let Some(r) = opts.rays {
        crate::scene::check_rays("rays", r, scene.beam.incident.len())?;
    }
    for &a in &opts.alphas {
        if !alpha_ok(a) {
            return Err(Error::field("alphas", a, ALPHAS_ACCEPTED));
        }
        let s = alpha_scene(scene, a, opts.rays)?;
        pipeline::check_memory(&s)?;
    }
    Ok(())
}

const ALPHAS_ACCEPTED: &str =
    "a comma-separated list of distinct numbers in (0, 5], e.g. 0.1,0.3,1.0";

/// The α range of a sweep: the scene's `surface.alpha` range.
fn alpha_ok(a: f64) -> bool {
    a.is_finite() && a > 0.0 && a <= crate::scene::MAX_ALPHA
}

/// Parses `--alphas`: a comma-separated list of distinct numbers in (0, 5].
pub fn parse_alphas(text: &str) -> Result<Vec<f64>> {
    let bad = |v: &str, why: &str| Error::field("alphas", format!("{v:?}"), why.to_string());
    let accepted = ALPHAS_ACCEPTED;
    let mut out: Vec<f64> = Vec::new();
    for part in text.split(',') {
        let p = part.trim();
        if p.is_empty() {
            return Err(bad(text, &format!("empty entry; expected {accepted}")));
        }
        let a: f64 = p
            .parse()
            .map_err(|_| bad(p, &format!("not a number; expected {accepted}")))?;
        if !alpha_ok(a) {
            return Err(bad(p, &format!("out of range; expected {accepted}")));
        }
        if out.contains(&a) {
            return Err(bad(p, &format!("repeated; expected {accepted}")));
        }
        out.push(a);
    }
    Ok(out)
}

/// The plot overlays (whole-table parameters): for mirror facets the fitted Lambert and Phong
/// models and the Beckmann/Smith prediction from the measured α; for Lambertian facets the
/// fitted Lambert model and Oren–Nayar's full and qualitative predictions (so spheres.png shows
/// the rough surface's flattened sphere beside Lambert's).
pub fn overlays(c: &Comparison, table: &RunTable, channel: usize) -> Vec<NamedBrdf> {
    let mut v = Vec::new();
    let models: &[(ModelKind, &str)] = match table.scene.material.facet {
        crate::scene::FacetModel::Lambertian => &[
            (ModelKind::Lambert, "Lambert, whole-table fit"),
            (ModelKind::OrenNayar, "Oren-Nayar, whole-table fit"),
            (
                ModelKind::OrenNayarQualitative,
                "Oren-Nayar qual., whole-table fit",
            ),
        ],
        crate::scene::FacetModel::Mirror => &[
            (ModelKind::Lambert, "Lambert, whole-table fit"),
            (ModelKind::Phong, "Phong, whole-table fit"),
            (
                ModelKind::BeckmannMeasured,
                "Beckmann/Smith at the measured α (no fit)",
            ),
        ],
    };
    for &(kind, label) in models {
        let Some(fit) = c.overall_fit(kind) else {
            continue;
        };
        if let Some(m) = fit.brdf(&table.scene.material.fresnel, channel) {
            let named =
                NamedBrdf::new(label, move |wi, wo| crate::analytic::Brdf::eval(&m, wi, wo));
            v.push(match fit.flags.first() {
                Some(_) => named.flagged(
                    fit.flags
                        .iter()
                        .map(|f| f.name())
                        .collect::<Vec<_>>()
                        .join(", "),
                ),
                None => named,
            });
        }
    }
    v
}

/// Runs the sweep into `out`. Returns one row per α.
pub fn run_sweep(scene: &Scene, out: &Path, opts: &SweepOptions) -> Result<Vec<SweepRow>> {
    run_sweep_with(scene, out, opts, &|_| {})
}

/// [`run_sweep`], telling `step` what each α step does (a line for a log).
///
/// The whole tree is staged and installed at the end, so `out` is never half-written; each α's
/// run directory is also kept, as it is finished, in the sibling `OUT.checkpoint` (see
/// [`checkpoint_dir`]). A sweep that was interrupted is resumed by running it again: an α whose
/// run directory there reads back complete and verified, with this sweep's scene at that α, is
/// not simulated again (its table is reused, its comparison made again), and the checkpoint is
/// removed once the sweep is installed.
pub fn run_sweep_with(
    scene: &Scene,
    out: &Path,
    opts: &SweepOptions,
    step: &dyn Fn(&str),
) -> Result<Vec<SweepRow>> {
    validate_sweep(scene, opts)?;
    // The whole tree is staged and installed at the end: refused before the first ray, and
    // never left half-written.
    let stage = Staging::create(out, DirKind::Sweep, opts.force)?;
    let ck = checkpoint_dir(out);
    if ck.join("shard.json").exists() {
        return Err(Error::OutputDir {
            path: out.to_path_buf(),
            message: format!(
                "{} holds the checkpoint of an interrupted run, not of a sweep: resume that \
                 run, or sweep into another directory",
                ck.display()
            ),
        });
    }
    let mut rows = Vec::new();
    let mut data = SweepData {
        error_label: "RMS relative error (Ω⊥-weighted)".into(),
        ..Default::default()
    };
    type Series = (ModelKind, &'static str, Vec<(f64, f64)>);
    let mut errs: Vec<Series> = vec![
        (ModelKind::Lambert, "Lambert fit", vec![]),
        (ModelKind::Phong, "Phong fit", vec![]),
        (ModelKind::BlinnPhong, "Blinn-Phong fit", vec![]),
        (
            ModelKind::BeckmannMeasured,
            "Beckmann/Smith prediction",
            vec![],
        ),
    ];
    let n = opts.alphas.len();
    for (i, &a) in opts.alphas.iter().enumerate() {
        let s = alpha_scene(scene, a, opts.rays)?;
        let sub = alpha_dir_name(a);
        let dir = out.join(&sub);
        let kept = ck.join(&sub);
        let reused = crate::io::read::read_run_dir(&kept)
            .ok()
            .filter(|t| t.scene == s);
        let (table, mesh) = match reused {
            Some(table) => {
                step(&format!(
                    "alpha {a} ({} of {n}): reusing {}",
                    i + 1,
                    kept.display()
                ));
                let mesh = pipeline::rebuild_mesh(&table)?;
                (table, mesh)
            }
            None => {
                step(&format!("alpha {a} ({} of {n}): simulating", i + 1));
                // The sweep runs in the command's thread pool: no pool nested in it.
                let crate::RunOutput { report, mesh } =
                    pipeline::simulate(&s, &pipeline::no_progress)?;
                let table = RunTable::from_report(&report);
                std::fs::create_dir_all(&ck).map_err(|e| Error::io("creating", &ck, e))?;
                let keep = Staging::create(&kept, DirKind::Run, true)?;
                crate::io::write_table_files(&table, None, &keep, "")?;
                keep.commit()?;
                (table, mesh)
            }
        };
        crate::io::write_table_files(&table, None, &stage, &sub)?;
        let c = compare_run(&table, Some(&mesh), &opts.compare)?;
        write_comparison(&c, &stage.path().join(&sub))?;
        // The lobe shown: the first oblique direction (or the first).
        let k = table
            .incidents
            .iter()
            .position(|i| i.incident.theta_i_deg > 0.0)
            .unwrap_or(0);
        let models = overlays(&c, &table, opts.compare.channel);
        let lobe_rows = plot::lobe_rows(&table, opts.compare.channel, &models);
        if let Some(row) = lobe_rows.into_iter().nth(k) {
            data.lobes.push(SweepLobe {
                alpha: a,
                theta_i_deg: row.incident.theta_i_deg,
                panel: row.in_plane,
            });
        }
        for (kind, points) in [
            (ModelKind::BlinnPhong, &mut data.blinn_phong),
            (ModelKind::Phong, &mut data.phong),
        ] {
            if let Some(f) = c.overall_fit(kind)
                && let Some(n) = f.exponent
            {
                points.push(plot::ExponentPoint {
                    alpha: c.alpha_measured,
                    n,
                    stderr: f.exponent_stderr,
                    at_bound: f.flags.iter().any(|g| {
                        matches!(
                            g,
                            crate::compare::FitFlag::ExponentAtLowerBound
                                | crate::compare::FitFlag::ExponentAtUpperBound
                        )
                    }),
                });
            }
        }
        for (kind, _, pts) in &mut errs {
            if let Some(f) = c.overall_fit(*kind) {
                pts.push((a, f.rel_rms));
            }
        }
        // The error a true model would show on these bins: the floor under every fit error.
        let sets: Vec<crate::compare::bins::BinSet> = table
            .incidents
            .iter()
            .map(|inc| {
                crate::compare::bins::BinSet::new(
                    inc,
                    &table.binning,
                    opts.compare.channel,
                    opts.compare.min_rays,
                )
            })
            .collect();
        let floor = crate::compare::bins::noise_rel_rms(&sets.iter().collect::<Vec<_>>());
        if floor.is_finite() {
            data.noise_floor.push((a, floor));
        }
        rows.push(SweepRow {
            alpha_requested: a,
            alpha_measured: c.alpha_measured,
            dir,
            comparison: c,
        });
    }
    data.noise_floor.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (_, name, mut points) in errs {
        points.sort_by(|x, y| x.0.total_cmp(&y.0));
        data.fit_errors.push(plot::FitErrors {
            name: name.into(),
            points,
        });
    }
    stage.write_file("sweep.csv", |w| {
        w.write_all(sweep_csv_text(scene, &rows).as_bytes())
            .map_err(|e| Error::io("writing", "sweep.csv", e))
    })?;
    let title = format!(
        "{} rays per direction, {} points",
        opts.rays.unwrap_or(scene.beam.rays),
        scene.surface.points
    );
    if opts.plots {
        plot::render_sweep(
            &title,
            &data,
            &LobeOptions::default(),
            &stage.path().join("sweep.png"),
        )?;
        if opts.panels {
            plot::sweep::render_sweep_panels(&data, &LobeOptions::default(), stage.path())?;
        }
        let panels = order_panels(&rows);
        if !panels.is_empty() {
            let title = format!(
                "Energy by scattering order: the surface against the Smith microsurface \
                 (Heitz et al. 2016), {title}"
            );
            let text = plot::FigureText {
                title: &title,
                ylabel: "albedo of the order",
                reference: "Smith microsurface walk",
            };
            plot::render_orders(text, &panels, &stage.path().join("orders.png"))?;
            if opts.panels {
                plot::orders::render_order_panels(text, &panels, "orders", stage.path())?;
            }
        }
        if scene.material.facet == crate::scene::FacetModel::Lambertian {
            let title = format!("Retro-reflection, Lambertian facets: {title}");
            let text = plot::FigureText {
                title: &title,
                ylabel: "backscatter / forward",
                reference: "",
            };
            let panels = [retro_panel(&rows)];
            plot::render_orders(text, &panels, &stage.path().join("retro.png"))?;
            if opts.panels {
                plot::orders::render_order_panels(text, &panels, "retro", stage.path())?;
            }
        }
    }
    stage.commit()?;
    if ck.exists() {
        std::fs::remove_dir_all(&ck)
            .map_err(|e| Error::io("removing the sweep's checkpoint", &ck, e))?;
    }
    Ok(rows)
}

/// orders.png's panels: per incident direction, each scattering order's albedo against the
/// measured α, simulated and on the Smith microsurface. Empty unless every row's comparison
/// has the walk by order (`table.orders` with mirror facets).
pub fn order_panels(rows: &[SweepRow]) -> Vec<plot::OrderPanel> {
    use plot::orders::Point;
    let Some(first) = rows
        .first()
        .and_then(|r| r.comparison.microsurface.as_ref())
    else {
        return Vec::new();
    };
    let with_orders = |r: &SweepRow| {
        r.comparison
            .microsurface
            .as_ref()
            .is_some_and(|m| m.directions.iter().all(|d| d.parts.len() > 1))
    };
    if !rows.iter().all(with_orders) {
        return Vec::new();
    }
    first
        .directions
        .iter()
        .enumerate()
        .map(|(k, d)| plot::OrderPanel {
            heading: format!("θi = {}°", d.incident.theta_i_deg),
            series: (1..d.parts.len())
                .map(|g| {
                    let pick = |sim: bool| {
                        rows.iter()
                            .map(|r| {
                                let m = r.comparison.microsurface.as_ref().expect("checked");
                                let p = &m.directions[k].parts[g];
                                let (value, stderr) = if sim {
                                    (p.albedo_sim, p.albedo_sim_stderr)
                                } else {
                                    (p.albedo_walk, p.albedo_walk_stderr)
                                };
                                Point {
                                    alpha: r.alpha_measured,
                                    value,
                                    stderr,
                                }
                            })
                            .collect::<Vec<_>>()
                    };
                    let sorted = |mut v: Vec<Point>| {
                        v.sort_by(|a, b| a.alpha.total_cmp(&b.alpha));
                        v
                    };
                    plot::OrderSeries {
                        name: format!("order {}", d.parts[g].order),
                        simulated: sorted(pick(true)),
                        walk: sorted(pick(false)),
                    }
                })
                .collect(),
        })
        .collect()
}

/// retro.png's panel: each oblique incident direction's retro-reflection ratio against the
/// measured α.
pub fn retro_panel(rows: &[SweepRow]) -> plot::OrderPanel {
    use plot::orders::Point;
    let mut series: Vec<plot::OrderSeries> = Vec::new();
    for r in rows {
        for x in &r.comparison.retroreflection {
            let i = x.incident;
            let name = if i.phi_i_deg == 0.0 {
                format!("θi {}°", i.theta_i_deg)
            } else {
                format!("θi {}°, φi {}°", i.theta_i_deg, i.phi_i_deg)
            };
            let p = Point {
                alpha: r.alpha_measured,
                value: x.ratio,
                stderr: x.ratio_stderr,
            };
            match series.iter_mut().find(|s| s.name == name) {
                Some(s) => s.simulated.push(p),
                None => series.push(plot::OrderSeries {
                    name,
                    simulated: vec![p],
                    walk: Vec::new(),
                }),
            }
        }
    }
    for s in &mut series {
        s.simulated.sort_by(|a, b| a.alpha.total_cmp(&b.alpha));
    }
    plot::OrderPanel {
        heading: "retro-reflection ratio against α".into(),
        series,
    }
}

/// Where a run or a sweep into `out` keeps its checkpoint: the sibling `OUT.checkpoint`.
pub fn checkpoint_dir(out: &Path) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "microsurf-out".into());
    out.with_file_name(format!("{name}.checkpoint"))
}

/// sweep.csv: one row per α. Columns: `alpha_requested` (exact, scientific notation for tiny
/// values), `alpha_measured`, `albedo_<θi>`
/// (compared channel, per incident direction, `_phi<φ>` added when φi ≠ 0), `phong_n` and
/// `blinn_phong_n` (whole-table fitted exponents), `walter_n` = 2/α² − 2 at the measured α
/// (Walter's Blinn-Phong-equivalent exponent of a Beckmann surface), then the whole-table
/// relative RMS errors `lambert_err`, `phong_err`, `blinn_phong_err` (fits) and
/// `beckmann_pred_err` (Beckmann + height-correlated Smith at the measured α, no fit), and the
/// same model's χ²/dof `beckmann_pred_chi2_dof`; last, per oblique incident direction,
/// `retro_<θi>` and `retro_<θi>_stderr`: the retro-reflection ratio ([`crate::compare::retro`]).
pub fn sweep_csv_text(scene: &Scene, rows: &[SweepRow]) -> String {
    let mut out = String::from("alpha_requested,alpha_measured");
    for inc in &scene.beam.incident {
        let _ = write!(out, ",albedo_{}", inc.theta_i_deg);
        if inc.phi_i_deg != 0.0 {
            let _ = write!(out, "_phi{}", inc.phi_i_deg);
        }
    }
    out.push_str(",phong_n,blinn_phong_n,walter_n,lambert_err,phong_err,blinn_phong_err,beckmann_pred_err,beckmann_pred_chi2_dof");
    let oblique: Vec<_> = scene
        .beam
        .incident
        .iter()
        .filter(|i| i.theta_i_deg > 0.0)
        .collect();
    for inc in &oblique {
        let mut name = format!("retro_{}", inc.theta_i_deg);
        if inc.phi_i_deg != 0.0 {
            name.push_str(&format!("_phi{}", inc.phi_i_deg));
        }
        let _ = write!(out, ",{name},{name}_stderr");
    }
    out.push('\n');
    let f = |v: Option<f64>| match v {
        Some(x) if x.is_finite() => format!("{x:.6}"),
        _ => String::new(),
    };
    for r in rows {
        let c = &r.comparison;
        let _ = write!(
            out,
            "{},{:.6}",
            crate::io::csv::number(r.alpha_requested),
            r.alpha_measured
        );
        for a in &c.albedo {
            let _ = write!(out, ",{a:.6}");
        }
        let fit = |k: ModelKind| c.overall_fit(k);
        let am = r.alpha_measured;
        let _ = writeln!(
            out,
            ",{},{},{},{},{},{},{},{}",
            f(fit(ModelKind::Phong).and_then(|x| x.exponent)),
            f(fit(ModelKind::BlinnPhong).and_then(|x| x.exponent)),
            f(Some(2.0 / (am * am) - 2.0)),
            f(fit(ModelKind::Lambert).map(|x| x.rel_rms)),
            f(fit(ModelKind::Phong).map(|x| x.rel_rms)),
            f(fit(ModelKind::BlinnPhong).map(|x| x.rel_rms)),
            f(fit(ModelKind::BeckmannMeasured).map(|x| x.rel_rms)),
            f(fit(ModelKind::BeckmannMeasured).map(|x| x.chi2_per_dof)),
        );
        out.pop();
        for inc in &oblique {
            let r = c.retroreflection.iter().find(|r| r.incident == **inc);
            let _ = write!(
                out,
                ",{},{}",
                f(r.map(|r| r.ratio)),
                f(r.map(|r| r.ratio_stderr))
            );
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::alpha_dir_name;

    #[test]
    fn run_directories_have_short_exact_names() {
        assert_eq!(alpha_dir_name(0.3), "alpha_0.3");
        assert_eq!(alpha_dir_name(1.0), "alpha_1");
        assert_eq!(alpha_dir_name(0.05), "alpha_0.05");
        // Plain notation would be 300 digits long (a name too long for any file system).
        assert_eq!(alpha_dir_name(1e-300), "alpha_1e-300");
        for a in [1e-300, 3.7e-9, 0.123456789, 5.0] {
            let back: f64 = alpha_dir_name(a)["alpha_".len()..].parse().unwrap();
            assert_eq!(back, a);
        }
    }
}
