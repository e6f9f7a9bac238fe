//! The single-scattering Smith study: how far the Gaussian surface's single scattering is from
//! Beckmann + Smith, across roughness and incidence, with ensemble error bars.
//!
//! For each isotropic α the scene's surface (points, correlation length, realizations, seed)
//! is made isotropic at α and traced with shadowing and masking on, one bounce (a path that
//! meets the surface again after its first reflection is terminated), one channel of
//! reflectance 1, at each θi (φi = 0) with the scene's rays and table resolution. Each
//! (α, θi) table is compared with the Torrance–Sparrow model with Beckmann D at the ensemble's
//! *measured* (αx, αy) and the height-correlated and the separable Smith G2, through bin
//! averages ([`bin_averages`], 24 × 24 nodes per bin), as check 4
//! ([`crate::run::check::single`]) does for one tile on 6 × 6 nodes:
//!
//! - the albedo gap: simulated albedo − the model's albedo summed over the same bins
//!   (Σ f̄_b Ω⊥_b), and the gap over the simulated albedo's standard error;
//! - χ² of the table against the model through the bins' standard errors
//!   ([`chi2_vs_prediction_with_dof`], bins with at least [`DEFAULT_MIN_RAYS`] paths and
//!   σ > 0; each term calibrated through Student's t on the R − 1 degrees of freedom of an
//!   ensemble's errors);
//! - the lobe's relative L2 difference ‖f_sim − f_model‖/‖f_model‖ and the noise floor
//!   ‖σ‖/‖f_model‖, both in the Ω⊥ norm over every bin.
//!
//! With `surface.realizations` = R ≥ 2 the standard errors come from the spread between the
//! tiles, so they hold the tile-to-tile variance of the slope histogram as well as ray noise;
//! with R = 1 they hold ray noise only, and χ² then measures how this one tile's NDF differs
//! from Beckmann rather than how single scattering differs from Smith.
//!
//! The verdict of a row is `pass` when the height-correlated model passes χ² at
//! p ≥ [`P_PASS`], `gap` when it does not, and `untested` when no bin could enter the test.

use crate::analytic::{G2Form, MicrofacetBrdf, Ndf, bin_averages};
use crate::gonio::direction;
use crate::plot::smith::GapSeries;
use crate::report::{IncidentTable, RunTable};
use crate::run::pipeline::{self, Progress};
use crate::run::sweep::{SweepOptions, validate_sweep};
use crate::scene::{Effects, Fresnel, Incident, MAX_THETA_I_DEG, Scene};
use crate::stats::{DEFAULT_MIN_RAYS, Estimates, WeightedOptions, chi2_vs_prediction_with_dof};
use crate::{Error, Result};
use serde::Serialize;
use std::io::Write;

/// Incident polar angles (degrees) of a study when none are given.
pub const DEFAULT_THETA_I: [f64; 5] = [0.0, 30.0, 60.0, 75.0, 85.0];

/// The χ² p-value at or above which the height-correlated model passes.
pub const P_PASS: f64 = 0.01;

/// Nodes per bin and axis of the models' bin averages (midpoint rule in sin²θo, φo). At
/// grazing incidence and small α the lobe is a narrow peak at the horizon that few nodes miss:
/// on 18 × 24 bins at α = 0.099, θi = 85° the model's albedo is 0.7735 with 6 nodes, 0.9066
/// with 12, 0.91318 with 24 and 0.91323 with 48 (θi = 0: 0.99917, 0.99979, 0.99995, 0.99999);
/// at α ≥ 0.3 every count agrees to 1e-5. 24 keeps the quadrature error near 5e-5 in albedo.
const BIN_NODES: usize = 24;

/// One (α, θi) of the study: a line of smith.csv and an element of smith.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SmithRow {
    /// The isotropic Beckmann α the surface was made at (one entry of the study's α list).
    pub alpha_requested: f64,
    /// The ensemble's measured α (RMS over realizations of each tile's measured α).
    pub alpha_measured: f64,
    /// Tiles R in the ensemble (`surface.realizations`); the errors are tile-to-tile for R ≥ 2.
    pub realizations: usize,
    /// Polar angle of the light, degrees (φi = 0).
    pub theta_i_deg: f64,
    /// Simulated single-scattering albedo: the fraction of the incident power that leaves
    /// after one bounce (ensemble mean over the tiles).
    pub albedo_sim: f64,
    /// Standard error of `albedo_sim` (from the spread between tiles when realizations ≥ 2).
    pub albedo_sim_stderr: f64,
    /// Albedo of Beckmann + height-correlated Smith at the measured α, over the table's bins.
    pub albedo_correlated: f64,
    /// Albedo of Beckmann + separable Smith at the measured α, over the table's bins.
    pub albedo_separable: f64,
    /// albedo_sim − albedo_correlated.
    pub gap_correlated: f64,
    /// gap_correlated / albedo_sim_stderr.
    pub gap_correlated_z: f64,
    /// albedo_sim − albedo_separable.
    pub gap_separable: f64,
    /// gap_separable / albedo_sim_stderr.
    pub gap_separable_z: f64,
    /// χ²/dof of the table against Beckmann + height-correlated Smith; NaN (an empty field in
    /// smith.csv) when no bin could enter the test.
    pub chi2_per_dof_correlated: f64,
    /// The p-value of that χ², in [0, 1]; NaN when untested. Decides [`SmithRow::verdict`].
    pub p_correlated: f64,
    /// χ²/dof of the table against Beckmann + separable Smith; NaN when untested.
    pub chi2_per_dof_separable: f64,
    /// The p-value of that χ², in [0, 1]; NaN when untested (reported, not judged).
    pub p_separable: f64,
    /// Degrees of freedom of both χ² tests (the bins that entered them).
    pub dof: usize,
    /// ‖f_sim − f_correlated‖ / ‖f_correlated‖, Ω⊥ norm over every bin.
    pub lobe_rel_l2_correlated: f64,
    /// ‖σ‖ / ‖f_correlated‖, Ω⊥ norm over every bin: the noise floor of the lobe difference.
    pub noise_rel_l2: f64,
    /// `pass` (p_correlated ≥ [`P_PASS`]), `gap`, or `untested` (no bin entered χ²).
    pub verdict: &'static str,
}

const THETA_ACCEPTED: &str =
    "a comma-separated list of distinct angles in degrees in [0, 89.99], e.g. 0,30,60,75,85";

/// Parses `--theta-i`: a comma-separated list of distinct incident polar angles in
/// [0, [`MAX_THETA_I_DEG`]] degrees.
pub fn parse_theta_i(text: &str) -> Result<Vec<f64>> {
    let mut out: Vec<f64> = Vec::new();
    for part in text.split(',') {
        let p = part.trim();
        if p.is_empty() {
            return Err(bad_theta(text, "empty entry"));
        }
        let t: f64 = p.parse().map_err(|_| bad_theta(p, "not a number"))?;
        check_theta(p, t, &out)?;
        out.push(t);
    }
    Ok(out)
}

fn bad_theta(v: &str, why: &str) -> Error {
    Error::field(
        "theta_i",
        format!("{v:?}"),
        format!("{why}; expected {THETA_ACCEPTED}"),
    )
}

/// Checks one incident angle `t` (written `shown`) against the range and the angles before it.
fn check_theta(shown: &str, t: f64, before: &[f64]) -> Result<()> {
    if !(0.0..=MAX_THETA_I_DEG).contains(&t) {
        return Err(bad_theta(shown, "out of range"));
    }
    if before.contains(&t) {
        return Err(bad_theta(shown, "repeated"));
    }
    Ok(())
}

/// The scene the study runs at `alpha`: `scene`'s seed, surface (isotropic at `alpha`), rays and
/// table, with shadowing and masking on, one bounce, one channel (the scene's first name) of
/// reflectance 1, and the incident directions `theta_i` at φi = 0; validated again as a scene.
pub fn study_scene(scene: &Scene, alpha: f64, theta_i: &[f64]) -> Result<Scene> {
    scene.edit(|p| {
        p.surface.alpha_x = alpha;
        p.surface.alpha_y = alpha;
        // An isotropic surface has no axes to turn; Smith's theory is of mirror facets.
        p.surface.orientation_deg = 0.0;
        p.material.facet = crate::scene::FacetModel::Mirror;
        p.effects = Effects {
            shadowing: true,
            masking: true,
            max_bounces: 1,
        };
        let channel = p
            .material
            .channels
            .first()
            .cloned()
            .unwrap_or_else(|| "r".into());
        p.material.channels = vec![channel];
        p.material.fresnel = Fresnel::None {
            reflectance: vec![1.0],
        };
        p.beam.incident = theta_i
            .iter()
            .map(|&t| Incident {
                theta_i_deg: t,
                phi_i_deg: 0.0,
            })
            .collect();
    })
}

/// Checks everything a study will run before anything is simulated: at least one α, each in
/// `--alphas`' range (the sweep's rule, [`validate_sweep`]), at least one distinct θi in range
/// (`--theta-i`), and each α's study scene through the scene validation (its TOML read back:
/// the rays against the directions and realizations) and the memory check.
pub fn validate(scene: &Scene, alphas: &[f64], theta_i: &[f64]) -> Result<()> {
    validate_sweep(
        scene,
        &SweepOptions {
            alphas: alphas.to_vec(),
            rays: None,
            threads: None,
            compare: Default::default(),
            plots: false,
            panels: false,
            force: false,
        },
    )?;
    if theta_i.is_empty() {
        return Err(Error::field(
            "theta_i",
            "\"\"",
            format!("at least one angle; expected {THETA_ACCEPTED}"),
        ));
    }
    for (i, &t) in theta_i.iter().enumerate() {
        check_theta(&t.to_string(), t, &theta_i[..i])?;
    }
    for &a in alphas {
        let s = study_scene(scene, a, theta_i)?;
        pipeline::check_memory(&s)?;
    }
    Ok(())
}

/// Runs the study on the current thread pool, reporting no progress.
pub fn study(scene: &Scene, alphas: &[f64], theta_i: &[f64]) -> Result<Vec<SmithRow>> {
    study_with(scene, alphas, theta_i, &pipeline::no_progress)
}

/// Runs the study (see the module docs): one row per (α, θi), α-major, in the order given.
/// Everything is validated first ([`validate`]).
pub fn study_with(
    scene: &Scene,
    alphas: &[f64],
    theta_i: &[f64],
    progress: Progress<'_>,
) -> Result<Vec<SmithRow>> {
    validate(scene, alphas, theta_i)?;
    let mut rows = Vec::with_capacity(alphas.len() * theta_i.len());
    for &alpha in alphas {
        let s = study_scene(scene, alpha, theta_i)?;
        let crate::RunOutput {
            report,
            mesh: _mesh,
        } = pipeline::simulate(&s, progress)?;
        let table = RunTable::from_report(&report);
        let (ax, ay) = (
            report.surface.alpha_x_measured,
            report.surface.alpha_y_measured,
        );
        Ndf::alphas_usable(ax, ay).map_err(|why| {
            Error::field(
                "alphas",
                alpha,
                format!("a surface with a Beckmann distribution at its measured alpha ({why})"),
            )
        })?;
        let correlated = MicrofacetBrdf::new(Ndf::beckmann_aniso(ax, ay), G2Form::HeightCorrelated);
        let separable = MicrofacetBrdf::new(Ndf::beckmann_aniso(ax, ay), G2Form::Separable);
        for inc in &table.incidents {
            let wi = direction(inc.incident.theta_i_deg.to_radians(), 0.0);
            let fc = bin_averages(&correlated, wi, &table.binning, BIN_NODES);
            let fs = bin_averages(&separable, wi, &table.binning, BIN_NODES);
            rows.push(row(&report.surface, &table, inc, &fc, &fs));
        }
    }
    Ok(rows)
}

/// χ² of a table against a model, its errors estimated on `stderr_dof` degrees of freedom:
/// (χ²/dof, p, dof), NaN and 0 when no bin can enter.
fn chi2(f: &[f64], se: &[f64], rays: &[u64], model: &[f64], stderr_dof: f64) -> (f64, f64, usize) {
    let est = Estimates {
        values: f,
        stderrs: se,
        rays,
    };
    let opts = WeightedOptions {
        min_rays: DEFAULT_MIN_RAYS,
        fitted_params: 0,
    };
    match chi2_vs_prediction_with_dof(est, stderr_dof, model, &opts) {
        Ok(t) => (t.statistic / t.dof as f64, t.p_value, t.dof),
        Err(_) => (f64::NAN, f64::NAN, 0),
    }
}

fn row(
    surface: &crate::report::SurfaceReport,
    table: &RunTable,
    inc: &IncidentTable,
    fc: &[f64],
    fs: &[f64],
) -> SmithRow {
    let b = table.binning;
    let f: Vec<f64> = (0..b.len()).map(|k| inc.brdf(k, 0)).collect();
    let se: Vec<f64> = (0..b.len()).map(|k| inc.stderr(k, 0)).collect();
    let omega = |k: usize| b.projected_solid_angle(k / b.phi_bins);
    let albedo = |m: &[f64]| m.iter().enumerate().map(|(k, v)| v * omega(k)).sum::<f64>();
    let norm2 = |v: &dyn Fn(usize) -> f64| (0..b.len()).map(|k| v(k).powi(2) * omega(k)).sum();
    let m2: f64 = norm2(&|k| fc[k]);
    let d2: f64 = norm2(&|k| f[k] - fc[k]);
    let s2: f64 = norm2(&|k| se[k]);
    let (albedo_correlated, albedo_separable) = (albedo(fc), albedo(fs));
    let (albedo_sim, albedo_sim_stderr) = (inc.albedo[0], inc.albedo_stderr[0]);
    let (chi_c, p_c, dof) = chi2(&f, &se, &inc.rays, fc, table.stderr_dof());
    let (chi_s, p_s, _) = chi2(&f, &se, &inc.rays, fs, table.stderr_dof());
    let gap_c = albedo_sim - albedo_correlated;
    let gap_s = albedo_sim - albedo_separable;
    SmithRow {
        alpha_requested: surface.alpha_requested,
        alpha_measured: surface.alpha_measured,
        realizations: table.ensemble.realizations,
        theta_i_deg: inc.incident.theta_i_deg,
        albedo_sim,
        albedo_sim_stderr,
        albedo_correlated,
        albedo_separable,
        gap_correlated: gap_c,
        gap_correlated_z: gap_c / albedo_sim_stderr,
        gap_separable: gap_s,
        gap_separable_z: gap_s / albedo_sim_stderr,
        chi2_per_dof_correlated: chi_c,
        p_correlated: p_c,
        chi2_per_dof_separable: chi_s,
        p_separable: p_s,
        dof,
        lobe_rel_l2_correlated: (d2 / m2).sqrt(),
        noise_rel_l2: (s2 / m2).sqrt(),
        verdict: if p_c.is_nan() {
            "untested"
        } else if p_c >= P_PASS {
            "pass"
        } else {
            "gap"
        },
    }
}

/// Header of smith.csv.
pub const CSV_HEADER: &str = "alpha_requested,alpha_measured,realizations,theta_i_deg,albedo_sim,albedo_sim_stderr,albedo_correlated,albedo_separable,gap_correlated,gap_correlated_z,gap_separable,gap_separable_z,chi2_per_dof_correlated,p_correlated,chi2_per_dof_separable,p_separable,dof,lobe_rel_l2_correlated,noise_rel_l2,verdict";

/// A number for smith.csv: the shortest round-trip decimal, empty when not finite.
fn field(v: f64) -> String {
    if v.is_finite() {
        crate::io::csv::number(v)
    } else {
        String::new()
    }
}

/// Writes smith.csv (numbers that are not defined, e.g. a z-score with no standard error, are
/// empty fields).
pub fn write_csv<W: Write>(rows: &[SmithRow], w: &mut W) -> Result<()> {
    let io = |e| Error::io("writing", "smith.csv", e);
    writeln!(w, "{CSV_HEADER}").map_err(io)?;
    for r in rows {
        let nums = [
            r.alpha_requested,
            r.alpha_measured,
            r.realizations as f64,
            r.theta_i_deg,
            r.albedo_sim,
            r.albedo_sim_stderr,
            r.albedo_correlated,
            r.albedo_separable,
            r.gap_correlated,
            r.gap_correlated_z,
            r.gap_separable,
            r.gap_separable_z,
            r.chi2_per_dof_correlated,
            r.p_correlated,
            r.chi2_per_dof_separable,
            r.p_separable,
            r.dof as f64,
            r.lobe_rel_l2_correlated,
            r.noise_rel_l2,
        ];
        let text: Vec<String> = nums.into_iter().map(field).collect();
        writeln!(w, "{},{}", text.join(","), r.verdict).map_err(io)?;
    }
    Ok(())
}

/// Writes smith.json: the rows as an array of objects with the CSV's keys (numbers that are not
/// defined are null).
pub fn write_json<W: Write>(rows: &[SmithRow], w: &mut W) -> Result<()> {
    serde_json::to_writer_pretty(&mut *w, rows).map_err(|e| {
        if e.is_io() {
            Error::io("writing", "smith.json", e.into())
        } else {
            Error::Encode {
                what: "smith.json".into(),
                message: e.to_string(),
            }
        }
    })?;
    writeln!(w).map_err(|e| Error::io("writing", "smith.json", e))
}

/// The figure's series: per α, the albedo gap against the height-correlated model and against
/// the separable model, each with the simulated albedo's standard error.
pub fn gap_series(rows: &[SmithRow]) -> (Vec<GapSeries>, Vec<GapSeries>) {
    let mut alphas: Vec<f64> = Vec::new();
    for r in rows {
        if !alphas.contains(&r.alpha_requested) {
            alphas.push(r.alpha_requested);
        }
    }
    let series = |gap: fn(&SmithRow) -> f64| -> Vec<GapSeries> {
        alphas
            .iter()
            .map(|&a| {
                let rs: Vec<&SmithRow> = rows.iter().filter(|r| r.alpha_requested == a).collect();
                GapSeries {
                    label: format!(
                        "α = {} (measured {:.3})",
                        crate::io::csv::number(a),
                        rs.first().map_or(f64::NAN, |r| r.alpha_measured)
                    ),
                    theta: rs.iter().map(|r| r.theta_i_deg).collect(),
                    gap: rs.iter().map(|r| gap(r)).collect(),
                    stderr: rs.iter().map(|r| r.albedo_sim_stderr).collect(),
                }
            })
            .collect()
    };
    (series(|r| r.gap_correlated), series(|r| r.gap_separable))
}
