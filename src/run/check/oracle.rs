//! Check 2: the NDF-only oracle. With shadowing and masking off and one bounce, each ray
//! reflects off one facet drawn with probability ∝ A·max(0, wi·n), so the bin counts are
//! multinomial with probabilities known exactly from the mesh ([`crate::gonio::exact`]): the
//! expected count of bin b is N·f_b·Ω⊥_b/W and that of the below-horizon cell N·below/W, with
//! W = Σ_b f_b Ω⊥_b + below. Pearson χ² on the ray counts (cells under 5 expected pooled), one
//! test per incident direction, Šidák-corrected to 0.01 over the directions. Asserted.

use super::{Context, Line, fmt_p, stats_err};
use crate::error::Result;
use crate::gonio::{direction, exact::ndf_only_brdf};
use crate::scene::{Effects, Fresnel};
use crate::stats::{SIGNIFICANCE, pearson, sidak_level};
use crate::table::Binning;

/// Incident polar angles (degrees) of the oracle.
pub const THETA_I: [f64; 4] = [0.0, 30.0, 60.0, 80.0];
/// Table resolution of the oracle (θ, φ bins).
pub const BINS: (usize, usize) = (18, 36);

/// Runs the NDF-only oracle at each θi of [`THETA_I`] (φi = 0): one asserted line per
/// direction, failing when the Pearson p-value is below the Šidák level or any path leaked or
/// was invalid. A direction whose χ² cannot be formed (e.g. a flat mesh) is a SKIP line when
/// nothing leaked. Never `Err` in practice (the Šidák level of a fixed test count exists).
pub fn check(ctx: &Context) -> Result<Vec<Line>> {
    let inc: Vec<(f64, f64)> = THETA_I.iter().map(|&t| (t, 0.0)).collect();
    let effects = Effects {
        shadowing: false,
        masking: false,
        max_bounces: 1,
    };
    let runs = ctx.simulate(effects, &inc, ctx.sizes.oracle_rays, BINS);
    let binning = Binning::new(BINS.0, BINS.1);
    let level = sidak_level(SIGNIFICANCE, runs.len()).map_err(|e| stats_err("check.oracle", e))?;
    let fresnel = Fresnel::None {
        reflectance: vec![1.0],
    };
    let mut lines = Vec::new();
    for r in &runs {
        let t = &r.tally;
        let wi = direction(
            r.incident.theta_i_deg.to_radians(),
            r.incident.phi_i_deg.to_radians(),
        );
        let (f, below) = ndf_only_brdf(&ctx.surface.mesh, wi, &fresnel, 0, binning);
        let mut p: Vec<f64> = (0..binning.len())
            .map(|b| f[b] * binning.projected_solid_angle(b / binning.phi_bins))
            .collect();
        p.push(below);
        let total: f64 = p.iter().sum();
        let n = t.counters.launched as f64;
        let expected: Vec<f64> = p.iter().map(|v| n * v / total).collect();
        let mut observed: Vec<f64> = t.rays.iter().map(|&c| c as f64).collect();
        observed.push(t.counters.terminated as f64);
        let name = format!("oracle ndf-only theta_i={}", r.incident.theta_i_deg);
        let clean = t.counters.leaked + t.counters.invalid == 0;
        let c = match pearson(&observed, &expected, 0) {
            Ok(c) => c,
            // No χ² (e.g. a flat mesh sends every ray into one bin), but leaks still fail.
            Err(e) if clean => {
                lines.push(Line::skip(name, e));
                continue;
            }
            Err(e) => {
                lines.push(Line::assert(
                    name,
                    format!(
                        "no chi2 ({e}), leaked+invalid = {}",
                        t.counters.leaked + t.counters.invalid
                    ),
                    "0 leaked/invalid",
                    false,
                ));
                continue;
            }
        };
        lines.push(Line::assert(
            name,
            format!(
                "chi2 = {:.1} on {} dof, p = {}, leaked+invalid = {}",
                c.statistic,
                c.dof,
                fmt_p(c.p_value),
                t.counters.leaked + t.counters.invalid
            ),
            format!("p >= {} (Sidak 0.01 over {})", fmt_p(level), runs.len()),
            c.p_value >= level && clean,
        ));
    }
    Ok(lines)
}
