//! Shared field rules for scene validation: number and integer checks, how a value is printed
//! in an error, and the beam limits.

use crate::{Error, Result};

/// Largest accepted `beam.rays` (per incident direction).
pub const MAX_RAYS: u64 = 100_000_000_000;
/// Largest accepted total: `beam.rays` × number of incident directions.
pub const MAX_TOTAL_RAYS: u64 = 1_000_000_000_000;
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
