//! Check 6: reciprocity, f(wi, wo) = f(wo, wi), with masking, shadowing and all bounces.
//!
//! Bin-to-bin pairing, exact with no appeal to the surface's isotropy (a finite tile is
//! isotropic only in expectation, and at these ray counts its anisotropy shows: see
//! `isotropy.rs`). A mesh of flat facets has a BRDF made of spikes (one per facet normal), so
//! comparing a *fixed* wa read in the bin around wb with a fixed wb read in the bin around wa
//! compares two different windows of half-vectors and is not reciprocal at all (measured: 30 %
//! apart, z = 5.6 on one pair). What is exactly symmetric is the bin-to-bin quantity
//! F(A, B) = ∫_A ∫_B f(wi, wo) cos θi cos θo dωi dωo / (Ω⊥_A Ω⊥_B). So the light of "bin A" is
//! spread over A, one incident direction per ray ([`super::extended`]); the count in bin B then
//! estimates F(A, B)·Ω⊥_B without bias and with exactly multinomial errors. (A few jittered
//! directions per bin, each traced with many rays, would not do: the spread between directions
//! does not shrink with the ray count and is not in the per-ray standard errors.)
//!
//! Bins: 5° θ rows and 10° φ columns; light bins at θ rows 1, 3, …, 15 (5°–10° … 75°–80°) in
//! the φ columns [0°, 10°) and [180°, 190°), so the pairs include the specular lobe as well as
//! back-scattering pairs: 16 bins, 120 pairs. Each pair gives z = (a − b)/√(σa² + σb²)
//! ([`crate::stats::difference_z`]); Σz² over the pairs resting on ≥ 100 paths together is χ²
//! with one degree of freedom per pair, asserted at 0.01 (one test). Reciprocity of geometric
//! optics makes F(A, B) = F(B, A) exact for the simulated surface, with masking, shadowing
//! and any number of bounces.

use super::extended::{self, BinCounts};
use super::{Context, Line, fmt_p};
use crate::error::Result;
use crate::stats::{Estimates, SIGNIFICANCE, WeightedOptions, chi2_difference, difference_z};
use crate::table::Binning;

/// Table resolution: 5° θ rows, 10° φ columns.
pub const BINS: (usize, usize) = (18, 36);
/// θ rows whose centres are simulated.
pub const ROWS: [usize; 8] = [1, 3, 5, 7, 9, 11, 13, 15];
/// φ columns whose centres are simulated (5° and 185°).
pub const COLUMNS: [usize; 2] = [0, 18];

/// Runs the reciprocity check: one asserted line over all 120 bin pairs of the 16 light bins
/// ([`ROWS`] × [`COLUMNS`]), failing when the χ² p-value is below 0.01 or any path leaked or
/// was invalid; SKIP when no pair rests on 100 paths and nothing leaked. Never `Err`.
pub fn check(ctx: &Context) -> Result<Vec<Line>> {
    let binning = Binning::new(BINS.0, BINS.1);
    let dirs: Vec<(usize, usize)> = ROWS
        .iter()
        .flat_map(|&r| COLUMNS.iter().map(move |&c| (r, c)))
        .collect();
    let np = binning.phi_bins;
    let max_bounces = ctx.scene.effects.max_bounces.max(32);
    let runs: Vec<BinCounts> = dirs
        .iter()
        .enumerate()
        .map(|(k, &(r, c))| {
            extended::run(
                &ctx.surface.mesh,
                &ctx.grid,
                max_bounces,
                binning,
                r * np + c,
                ctx.sizes.reciprocity_rays,
                ctx.scene.seed,
                k as u64,
            )
        })
        .collect();
    let (mut va, mut sa, mut ra) = (Vec::new(), Vec::new(), Vec::new());
    let (mut vb, mut sb, mut rb) = (Vec::new(), Vec::new(), Vec::new());
    let mut max_z: f64 = 0.0;
    for i in 0..dirs.len() {
        for j in i + 1..dirs.len() {
            let (ta, tb) = (&runs[i], &runs[j]);
            let ba = dirs[j].0 * np + dirs[j].1;
            let bb = dirs[i].0 * np + dirs[i].1;
            let ((a, s_a), (b, s_b)) = (ta.brdf(&binning, ba), tb.brdf(&binning, bb));
            va.push(a);
            sa.push(s_a);
            ra.push(ta.rays[ba]);
            vb.push(b);
            sb.push(s_b);
            rb.push(tb.rays[bb]);
            if ta.rays[ba] + tb.rays[bb] >= crate::stats::DEFAULT_MIN_RAYS
                && let Some(z) = difference_z(a, s_a, b, s_b)
            {
                max_z = max_z.max(z.abs());
            }
        }
    }
    let leaks: u64 = runs.iter().map(|t| t.leaked + t.invalid).sum();
    let name = format!("reciprocity {} light bins, {} pairs", dirs.len(), va.len());
    let t = match chi2_difference(
        Estimates {
            values: &va,
            stderrs: &sa,
            rays: &ra,
        },
        Estimates {
            values: &vb,
            stderrs: &sb,
            rays: &rb,
        },
        &WeightedOptions::default(),
    ) {
        Ok(t) => t,
        // No pair rests on enough paths (e.g. a flat mesh reflects each light bin into one
        // bin); leaks still fail.
        Err(e) if leaks == 0 => return Ok(vec![Line::skip(name, e)]),
        Err(e) => {
            return Ok(vec![Line::assert(
                name,
                format!("no chi2 ({e}), leaked+invalid = {leaks}"),
                "0 leaked/invalid",
                false,
            )]);
        }
    };
    Ok(vec![Line::assert(
        name,
        format!(
            "chi2 = {:.1} on {} pairs with >= 100 rays, p = {}, max |z| = {max_z:.2}, leaked+invalid = {leaks}",
            t.statistic,
            t.dof,
            fmt_p(t.p_value)
        ),
        format!("p >= {SIGNIFICANCE} (one test)"),
        t.p_value >= SIGNIFICANCE && leaks == 0,
    )])
}
