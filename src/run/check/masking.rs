//! Check 3: masking. The fraction of the microsurface visible from a direction ω.
//!
//! Points are sampled uniformly over the facets' area *projected toward ω*: a facet t with
//! probability ∝ Aₜ·max(0, ω·nₜ), a uniform point on it, lifted by [`crate::trace::LIFT`] and
//! traced toward ω with [`Grid::closest`](crate::trace::Grid::closest) excluding its own facet;
//! it is visible when the ray escapes. The escaping fraction estimates
//! visible projected area / total projected area toward ω.
//!
//! What that should be. Seen from ω, every line of sight meets the heightfield exactly once
//! first, so the *visible* projected area of a tile is its macro cross-section cos θ (A_macro =
//! 1); the *total* front-facing projected area is W(ω) = Σₜ Aₜ max(0, ω·nₜ). So the fraction is
//! exactly cos θ / W(ω) for this mesh, with no statistical assumption: it is Smith's
//! 1/(1 + Λ(ω)) with Λ from Smith's integral over the mesh's own facets (FORMULAS.md: 1 + Λ =
//! ∫ max(0, ω·m) D(m) dm / cos θ). Smith's uncorrelated-height assumption only enters how the
//! visible fraction is shared among facet normals, not its total. The traced fraction is
//! binomial about cos θ/W: asserted by a two-sided z-test per direction, Šidák 0.01 over the
//! directions (this tests the tracer's visibility, edges and wrap-around).
//!
//! Against Smith–Beckmann G1 = 1/(1 + Λ_Beckmann(ω)) with the measured α the agreement is only
//! as good as the mesh's NDF is Beckmann (check 1). The gap is bounded: the relative gap of
//! G1 is Λ-difference/(1 + Λ), and ΔΛ follows from the NDF's shape, which for a mesh resolving
//! the correlation length matches Beckmann in its second moment exactly (α is measured) and in
//! its tails to a few per cent (the tile holds only a few hundred correlation areas, so its
//! slope histogram fluctuates by ~ 1/√(correlation areas) ≈ 5 % per ring, check 1). Toward
//! grazing, Λ is dominated by the steepest facets, where that fluctuation lives. [`tolerance`]
//! allows 1 % up to 70°, 2 % up to 80° and 4 % at 85° (measured on 16 384-point tiles at α =
//! 0.3 and 1: at most 0.66 %; on the default scene 1.1 % at 85°). The binomial noise of 50 000
//! samples (≤ 0.4 % relative at 85°) is inside these bounds.

use super::{Context, Line, fmt_p, stats_err};
use crate::analytic::{Ndf, NdfKind};
use crate::error::Result;
use crate::gonio::{alias::Alias, direction};
use crate::mesh::Mesh;
use crate::rng;
use crate::stats::{SIGNIFICANCE, sidak_level, two_sided_p};
use crate::trace::{FacetRef, Grid, LIFT, Outcome};
use glam::DVec3;
use rand::RngExt;
use rayon::prelude::*;

/// Polar angles (degrees) of the viewing directions.
pub const THETA: [f64; 8] = [0.0, 20.0, 40.0, 60.0, 70.0, 75.0, 80.0, 85.0];

/// Samples per work item.
const CHUNK: u64 = 4096;

/// Relative tolerance on the gap to Smith–Beckmann G1 at polar angle `theta_deg`.
pub fn tolerance(theta_deg: f64) -> f64 {
    if theta_deg <= 70.0 {
        0.01
    } else if theta_deg <= 80.0 {
        0.02
    } else {
        0.04
    }
}

/// Result of the visibility sampling toward one direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Visibility {
    /// Points sampled over the front-facing projected area toward ω.
    pub samples: u64,
    /// Samples whose ray toward ω escaped the surface: the visible ones.
    pub escaped: u64,
    /// Samples whose ray crossed a facet from behind or fell below the lowest point (a hole
    /// in the mesh or the tracer; 0 on a sound mesh, and any makes the check fail).
    pub leaked: u64,
    /// The exact visible fraction cos θ / Σ A max(0, ω·n) of the mesh.
    pub exact: f64,
}

/// Traces `samples` visibility rays toward `w`; `index` selects the random streams.
pub fn visibility(
    mesh: &Mesh,
    grid: &Grid,
    w: DVec3,
    samples: u64,
    seed: u64,
    index: u64,
) -> Visibility {
    let weights: Vec<f64> = (0..mesh.triangles.len())
        .map(|t| (0.5 * mesh.cross(t).dot(w)).max(0.0))
        .collect();
    let total: f64 = weights.iter().sum();
    let alias = Alias::new(&weights);
    let chunks = samples.div_ceil(CHUNK);
    let (escaped, leaked) = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut r = rng::stream(seed, rng::tag::CHECK, &[index, c]);
            let n = CHUNK.min(samples - c * CHUNK);
            let (mut esc, mut leak) = (0u64, 0u64);
            for _ in 0..n {
                let t = alias.sample(r.random(), r.random());
                let [a, b, cc] = mesh.corners(t);
                let su = r.random::<f64>().sqrt();
                let v: f64 = r.random();
                let mut p = a * (1.0 - su) + b * (su * (1.0 - v)) + cc * (su * v);
                let f = p.floor();
                p.x -= f.x;
                p.y -= f.y;
                p.z += LIFT;
                let facet = FacetRef {
                    tri: t as u32,
                    shift: [-f.x as i64, -f.y as i64],
                };
                match grid.closest(p, w, Some(facet)).0 {
                    Outcome::Escaped => esc += 1,
                    Outcome::Leaked => leak += 1,
                    Outcome::Hit(_) => {}
                }
            }
            (esc, leak)
        })
        .reduce(|| (0, 0), |x, y| (x.0 + y.0, x.1 + y.1));
    Visibility {
        samples,
        escaped,
        leaked,
        exact: (w.z / total).min(1.0),
    }
}

/// Runs the masking check at each polar angle of [`THETA`] (φ = 0): one asserted line per
/// direction for the traced visible fraction against the mesh's exact cos θ/W(ω), then one
/// bounded line per direction against Smith–Beckmann G1 at the measured α (SKIP when the
/// measured α has no Beckmann distribution). Never `Err` in practice: the Šidák level of a
/// fixed test count always exists.
pub fn check(ctx: &Context) -> Result<Vec<Line>> {
    let (ax, ay) = ctx.alpha_measured();
    // Measured α 0 on an axis: the exact visible-fraction test still runs, the comparison with
    // Smith–Beckmann cannot be made.
    let ndf = Ndf::try_new(NdfKind::Beckmann, ax, ay)
        .map(|d| d.with_orientation(ctx.scene.surface.orientation_deg));
    let level =
        sidak_level(SIGNIFICANCE, THETA.len()).map_err(|e| stats_err("check.masking", e))?;
    let mut lines = Vec::new();
    let mut bounded = Vec::new();
    for (k, &theta) in THETA.iter().enumerate() {
        let w = direction(theta.to_radians(), 0.0);
        let v = visibility(
            &ctx.surface.mesh,
            &ctx.grid,
            w,
            ctx.sizes.masking_samples,
            ctx.scene.seed,
            k as u64,
        );
        let m = v.samples as f64;
        let frac = v.escaped as f64 / m;
        let var = m * v.exact * (1.0 - v.exact);
        let (z, p) = if var > 0.0 {
            let z = (v.escaped as f64 - m * v.exact) / var.sqrt();
            (z, two_sided_p(z))
        } else {
            // Exact fraction 1 (normal view): every sample must escape.
            let ok = v.escaped == v.samples;
            (0.0, if ok { 1.0 } else { 0.0 })
        };
        lines.push(Line::assert(
            format!("masking visible fraction theta={theta}"),
            format!(
                "traced {frac:.5} vs exact cos/W {:.5}: z = {z:+.2}, p = {}, leaked {}",
                v.exact,
                fmt_p(p),
                v.leaked
            ),
            format!("p >= {} (Sidak 0.01 over {})", fmt_p(level), THETA.len()),
            p >= level && v.leaked == 0,
        ));
        let name = format!("masking vs Smith-Beckmann G1 theta={theta}");
        let ndf = match &ndf {
            Ok(ndf) => ndf,
            Err(why) => {
                bounded.push(Line::skip(
                    name,
                    format!("no Beckmann distribution at the measured alpha ({why})"),
                ));
                continue;
            }
        };
        let g1 = 1.0 / (1.0 + ndf.lambda(w));
        let gap = (frac - g1) / g1;
        let tol = tolerance(theta);
        bounded.push(Line::assert(
            name,
            format!(
                "traced {frac:.5} vs G1 {g1:.5}: rel gap {:+.3} %",
                100.0 * gap
            ),
            format!("|gap| <= {} %", 100.0 * tol),
            gap.abs() <= tol,
        ));
    }
    lines.extend(bounded);
    Ok(lines)
}
