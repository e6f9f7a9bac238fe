//! Check 4: single scattering against the height-correlated Smith model.
//!
//! Shadowing and masking on, one bounce, reflectance 1: a path that meets the surface again
//! after its first reflection is terminated, so the table is the single-scattering BRDF. It is
//! compared with the Torrance–Sparrow model f = D(h) G2(wi, wo) / (4 cos θi cos θo) with
//! Beckmann D and the height-correlated Smith G2 = 1/(1 + Λ(wi) + Λ(wo)) at the *measured*
//! (αx, αy), through bin averages (never bin centres): the albedo gap (simulated − model,
//! the model's albedo summed over the same bins) and the lobe's relative RMS difference
//! ‖f_sim − f_model‖ / ‖f_model‖ in the projected-solid-angle norm (the noise floor
//! ‖stderr‖/‖f_model‖ is printed beside it).
//!
//! Theory only approximates this: Smith's G2 assumes the heights and normals of facets
//! uncorrelated, and the height-correlated form still ignores the correlation of occluders along
//! a ray; on a real Gaussian surface both matter more as α grows (steeper facets, more of the
//! light masked). The tile's NDF is also not exactly Beckmann: it holds a few hundred
//! correlation areas, so its slope histogram fluctuates by ~5 % per ring (check 1), and the
//! mesh's lobe inherits that. The bounds are therefore calibrated, not derived, and grow with
//! the measured α: albedo |gap| ≤ 0.02 + 0.03 α (0.04 + 0.03 α at θi ≥ 75°), lobe rel RMS
//! ≤ 5 % + 30 % α + 2/√(correlation areas) (10 % more at θi ≥ 75°) plus 2× the noise floor,
//! where 1/√(correlation areas) = ℓ (the tile has area 1) is the relative fluctuation of the
//! tile's slope histogram. Measured on 16 384-point
//! tiles (seed 7, ℓ = 0.05): α = 0.1: albedo gaps ≤ 0.001, lobe ≤ 13 %; α = 0.3: ≤ 0.004, ≤ 18 %;
//! α = 1: ≤ 0.041 (θi = 60°: the simulated surface masks less than Smith predicts), ≤ 42 %.

use super::{Context, Line};
use crate::analytic::{G2Form, MicrofacetBrdf, Ndf, bin_averages};
use crate::error::Result;
use crate::gonio::direction;
use crate::scene::Effects;
use crate::table::Binning;

/// Incident polar angles (degrees).
pub const THETA_I: [f64; 4] = [0.0, 30.0, 60.0, 75.0];
/// Table resolution (θ, φ bins).
pub const BINS: (usize, usize) = (18, 36);

/// Allowed |albedo gap| at incidence `theta_deg` for measured α `alpha`.
pub fn albedo_tolerance(theta_deg: f64, alpha: f64) -> f64 {
    (if theta_deg < 75.0 { 0.02 } else { 0.04 }) + 0.03 * alpha
}

/// Allowed lobe relative RMS at incidence `theta_deg` for measured α `alpha` on a tile of
/// correlation length `l`, before the noise allowance.
pub fn lobe_tolerance(theta_deg: f64, alpha: f64, l: f64) -> f64 {
    (if theta_deg < 75.0 { 0.05 } else { 0.15 }) + 0.30 * alpha + 2.0 * l
}

/// One incident direction's comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleResult {
    /// Polar angle of the light, degrees (φi = 0).
    pub theta_i_deg: f64,
    /// Simulated single-scattering albedo: the fraction of rays leaving after one bounce.
    pub albedo_sim: f64,
    /// The model's albedo over the same bins: Σ_b f̄_b Ω⊥_b with f̄_b its bin average.
    pub albedo_model: f64,
    /// ‖f_sim − f_model‖/‖f_model‖ over the bins, in the projected-solid-angle norm.
    pub lobe_rel_rms: f64,
    /// The noise floor ‖stderr‖/‖f_model‖ in the same norm: what ray noise alone gives.
    pub noise_rel_rms: f64,
}

/// Simulates and compares at each of `theta_i` (degrees).
///
/// # Panics
/// When the measured α has no Beckmann distribution ([`Ndf::alphas_usable`]); [`check`] skips
/// the comparison then.
pub fn compare(ctx: &Context, theta_i: &[f64]) -> Vec<SingleResult> {
    let (ax, ay) = ctx.alpha_measured();
    let model = MicrofacetBrdf::new(
        Ndf::beckmann_aniso(ax, ay).with_orientation(ctx.scene.surface.orientation_deg),
        G2Form::HeightCorrelated,
    );
    let inc: Vec<(f64, f64)> = theta_i.iter().map(|&t| (t, 0.0)).collect();
    let effects = Effects {
        shadowing: true,
        masking: true,
        max_bounces: 1,
    };
    let runs = ctx.simulate(effects, &inc, ctx.sizes.single_rays, BINS);
    let binning = Binning::new(BINS.0, BINS.1);
    runs.iter()
        .map(|r| {
            let t = &r.tally;
            let wi = direction(r.incident.theta_i_deg.to_radians(), 0.0);
            let fm = bin_averages(&model, wi, &binning, 6);
            let (mut am, mut d2, mut m2, mut s2) = (0.0, 0.0, 0.0, 0.0);
            for (b, &m) in fm.iter().enumerate() {
                let o = binning.projected_solid_angle(b / binning.phi_bins);
                am += m * o;
                d2 += (t.brdf(b, 0) - m).powi(2) * o;
                m2 += m * m * o;
                s2 += t.brdf_stderr(b, 0).powi(2) * o;
            }
            SingleResult {
                theta_i_deg: r.incident.theta_i_deg,
                albedo_sim: t.albedo()[0],
                albedo_model: am,
                lobe_rel_rms: (d2 / m2).sqrt(),
                noise_rel_rms: (s2 / m2).sqrt(),
            }
        })
        .collect()
}

/// Runs the single-scattering check at each θi of [`THETA_I`]: a bounded albedo line and a
/// bounded lobe line per direction, with the tolerances of [`albedo_tolerance`] and
/// [`lobe_tolerance`] (plus twice the noise floor); all SKIP when the measured α has no
/// Beckmann distribution. Never `Err`.
pub fn check(ctx: &Context) -> Result<Vec<Line>> {
    let alpha = ctx.surface.report.alpha_measured;
    let mut lines = Vec::new();
    if let Some(why) = super::beckmann_unusable(ctx) {
        for t in THETA_I {
            lines.push(Line::skip(format!("single albedo theta_i={t}"), &why));
            lines.push(Line::skip(format!("single lobe theta_i={t}"), &why));
        }
        return Ok(lines);
    }
    for s in compare(ctx, &THETA_I) {
        let gap = s.albedo_sim - s.albedo_model;
        let ta = albedo_tolerance(s.theta_i_deg, alpha);
        lines.push(Line::assert(
            format!("single albedo theta_i={}", s.theta_i_deg),
            format!(
                "sim {:.4} vs Smith {:.4}: gap {gap:+.4}",
                s.albedo_sim, s.albedo_model
            ),
            format!("|gap| <= {ta:.3}"),
            gap.abs() <= ta,
        ));
        let tl = lobe_tolerance(s.theta_i_deg, alpha, ctx.scene.surface.correlation_length)
            + 2.0 * s.noise_rel_rms;
        lines.push(Line::assert(
            format!("single lobe theta_i={}", s.theta_i_deg),
            format!(
                "rel RMS {:.2} % (noise floor {:.2} %)",
                100.0 * s.lobe_rel_rms,
                100.0 * s.noise_rel_rms
            ),
            format!("<= {:.1} %", 100.0 * tl),
            s.lobe_rel_rms <= tl,
        ));
    }
    Ok(lines)
}
