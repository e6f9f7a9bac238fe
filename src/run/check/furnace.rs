//! Check 5: the white furnace. Reflectance 1, shadowing and masking on, at least 32 bounces:
//! every path carries weight 1 and either escapes or is terminated, so the albedo equals
//! 1 − (terminated fraction) up to rounding (asserted to 1e-12), no path leaks or is invalid
//! (asserted), and the energy by bounce order is reported.

use super::{Context, Line};
use crate::error::Result;
use crate::scene::Effects;

/// Incident polar angles (degrees) of the furnace.
pub const THETA_I: [f64; 3] = [0.0, 60.0, 85.0];

/// Runs the white furnace at each θi of [`THETA_I`]: one asserted line per direction, failing
/// when |albedo − (1 − terminated fraction)| > 1e-12, a path leaked or was invalid, or the
/// path counters do not add up. Never `Err` (the surface is already built).
pub fn check(ctx: &Context) -> Result<Vec<Line>> {
    let inc: Vec<(f64, f64)> = THETA_I.iter().map(|&t| (t, 0.0)).collect();
    let effects = Effects {
        shadowing: true,
        masking: true,
        max_bounces: ctx.scene.effects.max_bounces.max(32),
    };
    let runs = ctx.simulate(effects, &inc, ctx.sizes.furnace_rays, (9, 36));
    let mut lines = Vec::new();
    for r in &runs {
        let t = &r.tally;
        let c = t.counters;
        let term = c.terminated as f64 / c.launched as f64;
        let albedo = t.albedo()[0];
        let gap = (albedo - (1.0 - term)).abs();
        let b = t.albedo_by_bounce();
        let get = |i: usize| b.get(i).copied().unwrap_or(0.0);
        let rest: f64 = b.iter().skip(3).sum();
        lines.push(Line::assert(
            format!("furnace theta_i={}", r.incident.theta_i_deg),
            format!(
                "|albedo - (1 - terminated)| = {gap:.1e} (albedo {albedo:.6}, terminated {term:.2e}), leaked+invalid = {}; by bounce 1: {:.4}, 2: {:.4}, 3: {:.4}, >3: {:.2e}",
                c.leaked + c.invalid,
                get(0),
                get(1),
                get(2),
                rest
            ),
            "<= 1e-12, 0 leaked/invalid",
            gap <= 1e-12 && c.leaked == 0 && c.invalid == 0 && c.balanced(),
        ));
    }
    Ok(lines)
}
