//! Shared field rules for scene validation: number and integer checks, how a value is printed
//! in an error, and the beam limits.

use crate::{Error, Result};

/// Largest accepted `beam.rays` (per incident direction).
pub const MAX_RAYS: u64 = 100_000_000_000;
/// Largest accepted total: `beam.rays` × number of incident directions.
pub const MAX_TOTAL_RAYS: u64 = 1_000_000_000_000;
/// Largest accepted incident polar angle θi, degrees (`beam.theta_i_deg`,
/// `beam.incident[i].theta_i_deg`).
///
/// A beam ray descends cot θi per unit of horizontal travel and must meet the surface before it
/// has fallen through the tile's height range R (the heightfield is continuous and covers the
/// plane), so it crosses at most R·tan θi tiles before its first hit. That bound is reached by
/// beams along a lattice axis (φi = 0°, 90°, …), which see one height profile repeated every
/// tile: at θi = 89.999999° and α = 0.3 (R = 0.05) that is 3·10⁶ tiles, 0.3 s per ray, and it
/// grows without end toward 90°. At 89.99° (tan θi = 5 730) it is 5 730·R tiles: 290 on the
/// default surface, and under the tracer's 100 000-tile budget for any R < 17, while accepted
/// surfaces have R of a few times the RMS height σ ≤ α/(2π) ≤ 0.8 (the lowest wave number on the
/// torus is 1, so ⟨h²⟩ ≤ ⟨|∇h|²⟩/(4π²)). Beam rays are never cut short
/// (`trace::grid::UNCAPPED_DESCENT`), so every accepted θi has no leaks; the limit bounds their
/// cost.
pub const MAX_THETA_I_DEG: f64 = 89.99;

/// Most incident directions in one scene.
pub const MAX_INCIDENT: usize = 100_000;

/// `v` when finite and `ok`, with −0 made +0.
pub(super) fn number(field: &str, v: f64, ok: bool, expected: &str) -> Result<f64> {
    if v.is_finite() && ok {
        Ok(v + 0.0)
    } else {
        Err(Error::field(field, fmt_num(v), expected))
    }
}

/// An integer in `min..=max`, `default` when absent.
pub(super) fn integer(
    field: &str,
    v: Option<i64>,
    default: u64,
    min: u64,
    max: u64,
) -> Result<u64> {
    let Some(v) = v else {
        return Ok(default);
    };
    match u64::try_from(v) {
        Ok(u) if (min..=max).contains(&u) => Ok(u),
        _ => Err(Error::field(
            field,
            v,
            format!("an integer from {min} to {max}"),
        )),
    }
}

/// A number as a user would write it: `1`, `0.3`, `1e-20`, `nan`, `inf`.
pub(super) fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        "nan".to_owned()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else if v == v.trunc() && v.abs() < 1e15 {
        format!("{v}")
    } else {
        format!("{v:?}")
    }
}
