//! A roughness sweep: one scene run at several isotropic α, each run compared with the models.
//!
//! `run_sweep` writes, under the output directory, one normal run directory per α
//! (`alpha_<α>/`, see [`dir_name`], with compare.csv and compare.json but no pictures), then `sweep.csv`
//! ([`sweep_csv_text`]) and `sweep.png` ([`crate::plot::render_sweep`]).

use super::{CompareOptions, Comparison, ModelKind, compare_run, write_comparison};
use crate::pipeline::{self, RunOptions};
use crate::plot::{self, LobeOptions, NamedBrdf, SweepData, SweepLobe};
use crate::report::RunTable;
use crate::scene::Scene;
use crate::{Error, Result};
use std::fmt::Write as _;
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
    pub compare: CompareOptions,
    /// Draw sweep.png.
    pub plots: bool,
}

/// One α of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    pub alpha_requested: f64,
    pub alpha_measured: f64,
    pub dir: PathBuf,
    pub comparison: Comparison,
}

/// Parses `--alphas`: a comma-separated list of distinct numbers in (0, 5].
pub fn parse_alphas(text: &str) -> Result<Vec<f64>> {
    let bad = |v: &str, why: &str| Error::field("--alphas", format!("{v:?}"), why.to_string());
    let accepted = "a comma-separated list of distinct numbers in (0, 5], e.g. 0.1,0.3,1.0";
    let mut out: Vec<f64> = Vec::new();
    for part in text.split(',') {
        let p = part.trim();
        if p.is_empty() {
            return Err(bad(text, &format!("empty entry; expected {accepted}")));
        }
        let a: f64 = p
            .parse()
            .map_err(|_| bad(p, &format!("not a number; expected {accepted}")))?;
        if !(a.is_finite() && a > 0.0 && a <= 5.0) {
            return Err(bad(p, &format!("out of range; expected {accepted}")));
        }
        if out.contains(&a) {
            return Err(bad(p, &format!("repeated; expected {accepted}")));
        }
        out.push(a);
    }
    Ok(out)
}

/// The fitted Lambert and Phong models and the Beckmann/Smith prediction from the measured α
/// (whole-table parameters), as plot overlays.
pub fn overlays(c: &Comparison, table: &RunTable, channel: usize) -> Vec<NamedBrdf> {
    let mut v = Vec::new();
    for (kind, label) in [
        (ModelKind::Lambert, "Lambert fit"),
        (ModelKind::Phong, "Phong fit"),
        (ModelKind::BeckmannMeasured, "Beckmann/Smith, measured α"),
    ] {
        if let Some(m) = c
            .overall_fit(kind)
            .and_then(|f| f.brdf(&table.scene.material.fresnel, channel))
        {
            v.push(NamedBrdf::new(label, move |wi, wo| {
                crate::analytic::Brdf::eval(&m, wi, wo)
            }));
        }
    }
    v
}

/// The run directory of α under the sweep's output: `alpha_<α>` with α in plain notation
/// (`alpha_0.3`, `alpha_1`), or in scientific notation when plain would be longer than 20
/// characters (`alpha_1e-300`: plain, a 300-digit name that no file system accepts). Both are
/// Rust's shortest round-trip forms, so distinct α get distinct directories.
pub fn dir_name(alpha: f64) -> String {
    format!("alpha_{}", short(alpha))
}

/// `v` in plain notation, or scientific when plain is longer than 20 characters (both exact).
fn short(v: f64) -> String {
    let plain = format!("{v}");
    if plain.len() <= 20 {
        plain
    } else {
        format!("{v:e}")
    }
}

/// Runs the sweep into `out`. Returns one row per α.
pub fn run_sweep(scene: &Scene, out: &Path, opts: &SweepOptions) -> Result<Vec<SweepRow>> {
    if opts.alphas.is_empty() {
        return Err(Error::field("--alphas", "\"\"", "at least one α"));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io("creating", out, e))?;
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
    for &a in &opts.alphas {
        let mut s = scene.clone();
        s.surface.alpha_x = a;
        s.surface.alpha_y = a;
        if let Some(r) = opts.rays {
            s.beam.rays = r;
        }
        let dir = out.join(dir_name(a));
        let (report, mesh) = pipeline::run(
            &s,
            &RunOptions {
                threads: opts.threads,
                progress: false,
            },
        )?;
        crate::io::write_run_dir(&report, None, &dir)?;
        let table = RunTable::from_report(&report);
        let c = compare_run(&table, Some(&mesh), &opts.compare)?;
        write_comparison(&c, &dir)?;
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
        if let Some(n) = c.overall_fit(ModelKind::Phong).and_then(|f| f.exponent) {
            data.phong.push((c.alpha_measured, n));
        }
        for (kind, _, pts) in &mut errs {
            if let Some(f) = c.overall_fit(*kind) {
                pts.push((a, f.rel_rms));
            }
        }
        rows.push(SweepRow {
            alpha_requested: a,
            alpha_measured: c.alpha_measured,
            dir,
            comparison: c,
        });
    }
    for (_, name, mut points) in errs {
        points.sort_by(|x, y| x.0.total_cmp(&y.0));
        data.fit_errors.push(plot::FitErrors {
            name: name.into(),
            points,
        });
    }
    crate::plot::write_atomic(
        &out.join("sweep.csv"),
        sweep_csv_text(scene, &rows).as_bytes(),
    )?;
    let title = format!(
        "{} rays per direction, {} points",
        opts.rays.unwrap_or(scene.beam.rays),
        scene.surface.points
    );
    if opts.plots {
        plot::render_sweep(
            &title,
            &data,
            &LobeOptions {
                log_scale: false,
                decades: 4.0,
            },
            &out.join("sweep.png"),
        )?;
    }
    Ok(rows)
}

/// sweep.csv: one row per α. Columns: `alpha_requested` (exact, scientific notation for tiny
/// values), `alpha_measured`, `albedo_<θi>`
/// (compared channel, per incident direction, `_phi<φ>` added when φi ≠ 0), `phong_n` and
/// `blinn_phong_n` (whole-table fitted exponents), `walter_n` = 2/α² − 2 at the measured α
/// (Walter's Blinn-Phong-equivalent exponent of a Beckmann surface), then the whole-table
/// relative RMS errors `lambert_err`, `phong_err`, `blinn_phong_err` (fits) and
/// `beckmann_pred_err` (Beckmann + height-correlated Smith at the measured α, no fit), and the
/// same model's χ²/dof `beckmann_pred_chi2_dof`.
pub fn sweep_csv_text(scene: &Scene, rows: &[SweepRow]) -> String {
    let mut out = String::from("alpha_requested,alpha_measured");
    for inc in &scene.beam.incident {
        let _ = write!(out, ",albedo_{}", inc.theta_i_deg);
        if inc.phi_i_deg != 0.0 {
            let _ = write!(out, "_phi{}", inc.phi_i_deg);
        }
    }
    out.push_str(",phong_n,blinn_phong_n,walter_n,lambert_err,phong_err,blinn_phong_err,beckmann_pred_err,beckmann_pred_chi2_dof\n");
    let f = |v: Option<f64>| match v {
        Some(x) if x.is_finite() => format!("{x:.6}"),
        _ => String::new(),
    };
    for r in rows {
        let c = &r.comparison;
        let _ = write!(out, "{},{:.6}", short(r.alpha_requested), r.alpha_measured);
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
    }
    out
}

#[cfg(test)]
mod tests {
    use super::dir_name;

    #[test]
    fn run_directories_have_short_exact_names() {
        assert_eq!(dir_name(0.3), "alpha_0.3");
        assert_eq!(dir_name(1.0), "alpha_1");
        assert_eq!(dir_name(0.05), "alpha_0.05");
        // Plain notation would be 300 digits long (a name too long for any file system).
        assert_eq!(dir_name(1e-300), "alpha_1e-300");
        for a in [1e-300, 3.7e-9, 0.123456789, 5.0] {
            let back: f64 = dir_name(a)["alpha_".len()..].parse().unwrap();
            assert_eq!(back, a);
        }
    }
}
