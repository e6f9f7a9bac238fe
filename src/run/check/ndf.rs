//! Check 1: the mesh's facet normals against Beckmann, and measured α against point density.
//!
//! **Histogram.** Facet normals are binned in θm (uniform bins over [0°, 90°)), each facet
//! weighted by its projected (xy) area wₜ (the weights sum to 1, the tile's area). Beckmann
//! with the measured (αx, αy) gives the projected-area fraction of each ring exactly:
//! P(θm < T) = (1/2π) ∫ (1 − exp(−tan²T·k(φ))) / (αx αy k(φ)) dφ with
//! k(φ) = cos²φ/αx² + sin²φ/αy² (isotropic: 1 − exp(−tan²T/α²)).
//! Counts are replaced by effective counts n_eff·Wᵦ with Kish's n_eff = (Σw)²/Σw² and Wᵦ the
//! bin's area fraction, and compared with n_eff·Pᵦ by Pearson χ² (cells under 5 pooled, the
//! fitted α's removing degrees of freedom).
//!
//! This is a goodness-of-fit *measure*, not a test: neighbouring facets share vertices and the
//! field is smooth over a correlation length, so facet normals are far from independent samples
//! (the true effective sample size is nearer the number of correlation areas than the number of
//! facets), and a piecewise-linear interpolant of a Gaussian field does not have exactly
//! Gaussian slopes. Its p-value is reported, and the line is INFO.
//!
//! **α against point density.** The mesh is a linear interpolant of the field, which smooths
//! it: the measured α falls short of the field's by a gap that shrinks like h² ∝ 1/(points·ℓ²),
//! i.e. like (√points·ℓ)⁻². The surface is rebuilt at points/16 and points/4 (same seed) and the
//! relative gap (α_measured − α_field)/α_field reported against √points·ℓ with
//! gap·(√points·ℓ)², which is roughly constant when the interpolation error dominates.

use super::{Context, Line, fmt_p};
use crate::error::Result;
use crate::mesh::Mesh;
use crate::stats::{PearsonOptions, pearson_with};
use crate::tile::build_surface;
use std::f64::consts::{FRAC_PI_2, TAU};

/// θm bins of the histogram.
pub const THETA_BINS: usize = 30;

/// Beckmann's projected-area fraction of facets with θm < `t` (radians).
pub fn beckmann_cdf(t: f64, ax: f64, ay: f64) -> f64 {
    if t >= FRAC_PI_2 {
        return 1.0;
    }
    let t2 = t.tan().powi(2);
    if (ax - ay).abs() <= 1e-12 * ax {
        return -(-t2 / (ax * ax)).exp_m1();
    }
    let n = 512;
    (0..n)
        .map(|j| {
            let phi = (j as f64 + 0.5) / n as f64 * TAU;
            let k = phi.cos().powi(2) / (ax * ax) + phi.sin().powi(2) / (ay * ay);
            -(-t2 * k).exp_m1() / (ax * ay * k)
        })
        .sum::<f64>()
        / n as f64
}

/// The area-weighted θm histogram (fractions summing to 1) and Kish's effective count.
pub fn histogram(mesh: &Mesh, bins: usize) -> (Vec<f64>, f64) {
    let mut h = vec![0.0; bins];
    let (mut sw, mut sw2) = (0.0, 0.0);
    for t in 0..mesh.triangles.len() {
        let c = mesh.cross(t);
        let w = c.z / 2.0;
        let theta = (c.z / c.length()).clamp(-1.0, 1.0).acos();
        let b = ((theta / FRAC_PI_2 * bins as f64) as usize).min(bins - 1);
        h[b] += w;
        sw += w;
        sw2 += w * w;
    }
    for v in &mut h {
        *v /= sw;
    }
    (h, sw * sw / sw2)
}

/// One (points, √points·ℓ, relative α gap to the field) row of the density study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaGap {
    /// Sample points requested for this surface (before duplicates were merged).
    pub points: usize,
    /// √points × ℓ, with the correlation length ℓ in torus units (the tile is 1 × 1): sample
    /// points per correlation length along one axis.
    pub points_per_correlation_length: f64,
    /// √((αx² + αy²)/2) measured on the mesh (projected-area-weighted facet slopes).
    pub alpha_measured: f64,
    /// The same for the continuous field (exact spectral sum), before triangulation.
    pub alpha_field: f64,
    /// (α_measured − α_field)/α_field.
    pub rel_gap: f64,
}

/// Measured against field α at each point count (same seed and spec otherwise).
pub fn alpha_study(
    spec: &crate::scene::SurfaceSpec,
    seed: u64,
    counts: &[usize],
) -> Result<Vec<AlphaGap>> {
    counts
        .iter()
        .map(|&n| {
            let mut s = spec.clone();
            s.points = n;
            let surf = build_surface(&s, seed)?;
            Ok(gap_of(&surf.report))
        })
        .collect()
}

fn gap_of(r: &crate::report::SurfaceReport) -> AlphaGap {
    AlphaGap {
        points: r.points_requested,
        points_per_correlation_length: r.points_per_correlation_length,
        alpha_measured: r.alpha_measured,
        alpha_field: r.alpha_field,
        rel_gap: (r.alpha_measured - r.alpha_field) / r.alpha_field,
    }
}

/// The NDF lines (all INFO; the histogram line SKIP when the measured α has no Beckmann
/// distribution or the histogram leaves χ² no degrees of freedom, e.g. on a flat mesh).
pub fn check(ctx: &Context) -> Result<Vec<Line>> {
    const NAME: &str = "ndf histogram vs Beckmann(measured alpha)";
    let mut lines = vec![match super::beckmann_unusable(ctx) {
        Some(why) => Line::skip(NAME, why),
        None => histogram_line(ctx, NAME),
    }];
    density_lines(ctx, &mut lines)?;
    if let Some(line) = axes_line(ctx) {
        lines.push(line);
    }
    Ok(lines)
}

/// Allowance, degrees, for the mesh's own error in the principal axis (a linear interpolant's
/// slopes against the field's), added to the realisation's 4σ.
pub const AXES_MESH_ALLOWANCE_DEG: f64 = 0.5;

/// For an anisotropic scene: the principal axis of the facets' slope covariance (the one
/// nearest the `alpha_x` axis) against `surface.orientation_deg`. The realised field's axis
/// differs from the request by its random cross moment, of standard deviation σ computed from
/// its modes ([`crate::surface::Heightfield::axis_sigma_deg`]); the mesh is held to 4σ (p ≈ 6e-5
/// two-sided) plus [`AXES_MESH_ALLOWANCE_DEG`]. Asserted: surfaces whose axes are not where the
/// scene says fail it.
fn axes_line(ctx: &Context) -> Option<Line> {
    const NAME: &str = "ndf principal axes vs orientation_deg";
    let spec = &ctx.scene.surface;
    // A measured map's axes are its own, not a request.
    if spec.alpha_x == spec.alpha_y || spec.heightmap.is_some() {
        return None;
    }
    let r = &ctx.surface.report;
    let field = &ctx.surface.field;
    let Some(measured) = r.orientation_deg_measured else {
        return Some(Line::skip(NAME, "the mesh's slopes are isotropic"));
    };
    // The difference of two axis angles, reduced to (−90°, 90°].
    let wrap = |d: f64| {
        let d = (d + 90.0).rem_euclid(180.0) - 90.0;
        if d == -90.0 { 90.0 } else { d }
    };
    let gap = wrap(measured - spec.orientation_deg);
    let sigma = field.axis_sigma_deg();
    let bound = 4.0 * sigma + AXES_MESH_ALLOWANCE_DEG;
    let field_axis = field
        .principal_axis_deg()
        .map_or("-".to_owned(), |a| format!("{a:.3}"));
    Some(Line::assert(
        NAME,
        format!(
            "mesh axis {measured:.3} deg, field {field_axis} deg, requested {} deg: gap {gap:.3} \
             deg",
            spec.orientation_deg
        ),
        format!(
            "|gap| <= 4 sigma + {AXES_MESH_ALLOWANCE_DEG} = {bound:.3} deg (sigma {sigma:.3} deg \
             from the modes)"
        ),
        gap.abs() <= bound,
    ))
}

fn histogram_line(ctx: &Context, name: &str) -> Line {
    let (ax, ay) = ctx.alpha_measured();
    let (h, n_eff) = histogram(&ctx.surface.mesh, THETA_BINS);
    let w = FRAC_PI_2 / THETA_BINS as f64;
    let expected: Vec<f64> = (0..THETA_BINS)
        .map(|b| {
            n_eff
                * (beckmann_cdf((b + 1) as f64 * w, ax, ay) - beckmann_cdf(b as f64 * w, ax, ay))
                    .max(0.0)
        })
        .collect();
    let observed: Vec<f64> = h.iter().map(|v| v * n_eff).collect();
    let fitted = if ctx.scene.surface.alpha_x == ctx.scene.surface.alpha_y {
        1
    } else {
        2
    };
    let t = match pearson_with(
        &observed,
        &expected,
        &PearsonOptions {
            fitted_params: fitted,
            ..PearsonOptions::default()
        },
    ) {
        Ok(t) => t,
        Err(e) => return Line::skip(name, e),
    };
    let max_dev = h
        .iter()
        .zip(&expected)
        .map(|(o, e)| (o - e / n_eff).abs())
        .fold(0.0, f64::max);
    Line::info(
        name,
        format!(
            "chi2/dof = {:.2} on {} dof, p = {} (n_eff = {:.0}; not independent samples), max |dW| = {:.2e}",
            t.statistic / t.dof as f64,
            t.dof,
            fmt_p(t.p_value),
            n_eff,
            max_dev
        ),
    )
}

/// α with 5 decimals, or in scientific notation when that would show 0.00000.
fn fmt_alpha(a: f64) -> String {
    if a == 0.0 || a.abs() >= 1e-4 {
        format!("{a:.5}")
    } else {
        format!("{a:.4e}")
    }
}

/// α measured against requested, and the density study.
fn density_lines(ctx: &Context, lines: &mut Vec<Line>) -> Result<()> {
    let r = &ctx.surface.report;
    lines.push(Line::info(
        "ndf alpha measured vs requested",
        format!(
            "alpha {} vs {}: gap {:+.3} % (field {})",
            fmt_alpha(r.alpha_measured),
            fmt_alpha(r.alpha_requested),
            100.0 * (r.alpha_measured - r.alpha_requested) / r.alpha_requested,
            fmt_alpha(r.alpha_field)
        ),
    ));
    if ctx.sizes.alpha_study {
        let n = ctx.scene.surface.points;
        // points/16 and points/4, at least 16 points, each distinct and below the scene's.
        let mut counts: Vec<usize> = [(n / 16).max(16), (n / 4).max(16)]
            .into_iter()
            .filter(|&c| c < n)
            .collect();
        counts.dedup();
        let mut rows = alpha_study(&ctx.scene.surface, ctx.scene.seed, &counts)?;
        rows.push(gap_of(r));
        for g in rows {
            let stat = if g.rel_gap.is_finite() {
                format!(
                    "sqrt(points)*l = {:.1}: gap {:+.4} %, gap*(sqrt(points)*l)^2 = {:+.3}",
                    g.points_per_correlation_length,
                    100.0 * g.rel_gap,
                    g.rel_gap * g.points_per_correlation_length.powi(2)
                )
            } else {
                format!(
                    "sqrt(points)*l = {:.1}: no relative gap (field alpha {:e}, measured {:e})",
                    g.points_per_correlation_length, g.alpha_field, g.alpha_measured
                )
            };
            lines.push(Line::info(
                format!("ndf alpha gap at {} points", g.points),
                stat,
            ));
        }
    }
    Ok(())
}
