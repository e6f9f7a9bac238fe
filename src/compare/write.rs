//! A comparison as text (stdout), compare.csv and compare.json, each file written atomically
//! (temporary sibling + rename) into the run directory.
//!
//! compare.csv: header [`CSV_HEADER`], one row per scope × model. `scope` is `all` for the
//! whole-table fit or `theta_i=<θ>_phi_i=<φ>`; `theta_i_deg`, `phi_i_deg` are empty for `all`.
//! Parameters a model does not have are empty; `alpha_x`, `alpha_y` are the microfacet α (equal
//! for the isotropic fits). `fitted_params` is 0 for the predictions (`beckmann-measured`,
//! `measured-ndf`). `rel_rms` and `chi2_per_dof` are defined in [`super`]. `kd_stderr`,
//! `ks_stderr`, `exponent_stderr`, `alpha_stderr` are the fitted parameters' standard errors
//! ([`super::fit`]), empty for a parameter the model does not fit or one held at a bound. `flags` lists, separated
//! by `;`, what is wrong with the fitted parameters ([`super::FitFlag`]: a parameter at an end of
//! its search range, `kd-above-1`, `kd-plus-ks-above-1`); empty when nothing is.
//!
//! compare.json holds the whole [`Comparison`]: besides the fits, `cannot_compare` (null, or
//! why no model could be judged: then compare.csv has its header only) and, per scope,
//! `skipped` (models left out, each with its `reason`).

use super::{Comparison, ModelFit, ScopeComparison};
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// compare.csv's header.
pub const CSV_HEADER: &str = "scope,theta_i_deg,phi_i_deg,model,fitted_params,kd,ks,exponent,alpha_x,alpha_y,bins,rel_rms,chi2,dof,chi2_per_dof,kd_stderr,ks_stderr,exponent_stderr,alpha_stderr,flags";

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

fn scope_name(s: &ScopeComparison) -> (String, String, String) {
    match s.incident {
        Some(i) => (
            format!("theta_i={}_phi_i={}", i.theta_i_deg, i.phi_i_deg),
            format!("{}", i.theta_i_deg),
            format!("{}", i.phi_i_deg),
        ),
        None => ("all".into(), String::new(), String::new()),
    }
}

/// compare.csv as text.
pub fn csv_text(c: &Comparison) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for s in c.directions.iter().chain(std::iter::once(&c.overall)) {
        let (name, t, p) = scope_name(s);
        for f in &s.fits {
            let _ = writeln!(
                out,
                "{name},{t},{p},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                f.model.name(),
                f.fitted_params,
                opt(f.kd),
                opt(f.ks),
                opt(f.exponent),
                opt(f.alpha_x),
                opt(f.alpha_y),
                f.bins,
                num(f.rel_rms),
                num(f.chi2),
                f.dof,
                num(f.chi2_per_dof),
                opt(f.kd_stderr),
                opt(f.ks_stderr),
                opt(f.exponent_stderr),
                opt(f.alpha_stderr),
                f.flags
                    .iter()
                    .map(|g| g.name())
                    .collect::<Vec<_>>()
                    .join(";")
            );
        }
    }
    if let Some(m) = &c.microsurface {
        let scopes = m
            .directions
            .iter()
            .map(|d| {
                (
                    format!(
                        "theta_i={}_phi_i={}",
                        d.incident.theta_i_deg, d.incident.phi_i_deg
                    ),
                    format!("{}", d.incident.theta_i_deg),
                    format!("{}", d.incident.phi_i_deg),
                    &d.parts,
                )
            })
            .chain(std::iter::once((
                "all".to_string(),
                String::new(),
                String::new(),
                &m.overall,
            )));
        for (name, t, p, parts) in scopes {
            for w in parts {
                let _ = writeln!(
                    out,
                    "{name},{t},{p},{},0,,,,{},{},{},{},{},{},{},,,,,",
                    walk_model_name(&w.order),
                    m.alpha_x,
                    m.alpha_y,
                    w.bins,
                    num(w.rel_rms),
                    num(w.chi2),
                    w.dof,
                    num(w.chi2_per_dof)
                );
            }
        }
    }
    out
}

/// compare.csv's model name of the Smith microsurface walk's rows: `smith-walk` for every
/// path, `smith-walk-order-1`, `-2`, `-3+` for one scattering order.
pub fn walk_model_name(order: &str) -> String {
    if order == "all" {
        "smith-walk".into()
    } else {
        format!("smith-walk-order-{order}")
    }
}

/// compare.json as text (non-finite numbers become null).
pub fn json_text(c: &Comparison) -> Result<String> {
    serde_json::to_string_pretty(c).map_err(|e| Error::Encode {
        what: "compare.json".into(),
        message: e.to_string(),
    })
}

/// Writes compare.csv and compare.json into `dir`. Returns the paths written.
pub fn write_comparison(c: &Comparison, dir: &Path) -> Result<Vec<PathBuf>> {
    let csv = dir.join("compare.csv");
    crate::io::atomic::write_file_atomic(&csv, csv_text(c).as_bytes())?;
    let json = dir.join("compare.json");
    crate::io::atomic::write_file_atomic(&json, json_text(c)?.as_bytes())?;
    Ok(vec![csv, json])
}

/// `v` with `decimals` decimals, followed by `±stderr` (same decimals) when there is one.
fn pm(v: f64, se: Option<f64>, decimals: usize) -> String {
    match se {
        Some(e) => format!("{v:.decimals$}±{e:.decimals$}"),
        None => format!("{v:.decimals$}"),
    }
}

fn params(f: &ModelFit) -> String {
    let mut s = Vec::new();
    if let Some(v) = f.kd {
        s.push(format!("kd={}", pm(v, f.kd_stderr, 4)));
    }
    if let Some(v) = f.ks {
        s.push(format!("ks={}", pm(v, f.ks_stderr, 4)));
    }
    if let Some(v) = f.exponent {
        s.push(format!("n={}", pm(v, f.exponent_stderr, 2)));
    }
    match (f.alpha_x, f.alpha_y) {
        (Some(x), Some(y)) if x == y => s.push(format!("alpha={}", pm(x, f.alpha_stderr, 4))),
        (Some(x), Some(y)) => s.push(format!("alpha_x={x:.4} alpha_y={y:.4}")),
        _ => {}
    }
    if s.is_empty() {
        s.push("(mesh facets)".into());
    }
    s.join(" ")
}

/// α with 4 decimals, or in scientific notation where that would read 0.0000 (α = 1e-300).
fn alpha(a: f64) -> String {
    if a == 0.0 || a.abs() >= 1e-4 {
        format!("{a:.4}")
    } else {
        format!("{a:.3e}")
    }
}

/// The comparison as a readable table.
pub fn format_comparison(c: &Comparison) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "compare: channel {}, bins with >= {} rays; alpha requested {}, measured {} (x {}, y {})",
        c.channel,
        c.min_rays,
        alpha(c.alpha_requested),
        alpha(c.alpha_measured),
        alpha(c.alpha_x_measured),
        alpha(c.alpha_y_measured)
    );
    if let Some(why) = &c.cannot_compare {
        let _ = writeln!(out, "cannot compare: {why}");
        return out;
    }
    let _ = writeln!(
        out,
        "rel RMS = sqrt(sum Ω⊥ ((model - sim)/sim)² / sum Ω⊥); chi2/dof against the standard errors; ± = standard error of a fitted parameter (none when held at a bound); * = prediction, nothing fitted; ! = parameters not physical (see the lines below the fit)"
    );
    for s in c.directions.iter().chain(std::iter::once(&c.overall)) {
        let head = match s.incident {
            Some(i) => format!("theta_i {}°, phi_i {}°", i.theta_i_deg, i.phi_i_deg),
            None => "whole table (one parameter set for every direction)".into(),
        };
        let _ = writeln!(out, "\n{head}: {} bins", s.bins);
        let _ = writeln!(
            out,
            "  {:<21} {:<50} {:>9} {:>12}",
            "model", "parameters", "rel RMS", "chi2/dof"
        );
        for f in &s.fits {
            let star = if f.fitted_params == 0 { "*" } else { "" };
            let mark = if f.flags.is_empty() { "" } else { "  !" };
            let _ = writeln!(
                out,
                "  {:<21} {:<50} {:>8.2} % {:>12.4}{mark}",
                format!("{}{star}", f.model.name()),
                params(f),
                100.0 * f.rel_rms,
                f.chi2_per_dof
            );
            for g in &f.flags {
                let _ = writeln!(out, "  {:<21} ! {}", "", g.describe());
            }
        }
        for k in &s.skipped {
            let _ = writeln!(out, "  {:<21} skipped: {}", k.model.name(), k.reason);
        }
    }
    if let Some(m) = &c.microsurface {
        out.push_str(&format_microsurface(m));
    }
    if !c.retroreflection.is_empty() {
        let _ = writeln!(
            out,
            "\nretro-reflection (BRDF toward the light, θo = θi, φo = φi, over forward, φo = φi + 180°):"
        );
        for r in &c.retroreflection {
            let _ = writeln!(
                out,
                "  theta_i {:>5}°: {:.4}±{:.4} / {:.4}±{:.4} = {:.3}±{:.3}",
                r.incident.theta_i_deg,
                r.backscatter,
                r.backscatter_stderr,
                r.forward,
                r.forward_stderr,
                r.ratio,
                r.ratio_stderr
            );
        }
    }
    out.push_str(&super::renderers::format_renderers(&c.renderers));
    out
}

/// The Smith microsurface comparison as a readable table.
fn format_microsurface(m: &super::microsurface::MicrosurfaceComparison) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nSmith microsurface (Heitz et al. 2016 random walk; Beckmann slopes, alpha_x {}, \
         alpha_y {} measured; heights independent of slopes; {} walks per direction), \
         against both standard errors:",
        alpha(m.alpha_x),
        alpha(m.alpha_y),
        m.walks
    );
    let _ = writeln!(
        out,
        "  {:<16} {:<6} {:>19} {:>19} {:>7} {:>8} {:>9}",
        "scope", "order", "albedo sim", "albedo walk", "gap σ", "rel RMS", "chi2/dof"
    );
    let scopes = m
        .directions
        .iter()
        .map(|d| (format!("theta_i {}°", d.incident.theta_i_deg), &d.parts))
        .chain(std::iter::once(("all".to_string(), &m.overall)));
    for (name, parts) in scopes {
        for w in parts {
            let _ = writeln!(
                out,
                "  {:<16} {:<6} {:>19} {:>19} {:>7} {:>6.2} % {:>9.3}",
                name,
                w.order,
                format!("{:.5}±{:.5}", w.albedo_sim, w.albedo_sim_stderr),
                format!("{:.5}±{:.5}", w.albedo_walk, w.albedo_walk_stderr),
                // No gap to weigh when neither albedo has an error (lossless facets: all 1).
                if w.albedo_gap_sigmas.is_finite() {
                    format!("{:.1}", w.albedo_gap_sigmas)
                } else {
                    "—".into()
                },
                100.0 * w.rel_rms,
                w.chi2_per_dof
            );
        }
    }
    out
}

/// Prints [`format_comparison`] to stdout.
pub fn print_comparison(c: &Comparison) {
    print!("{}", format_comparison(c));
}
