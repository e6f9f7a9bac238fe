//! Small numerical helpers shared by the layers (a leaf module: it imports nothing of ours).

/// A power of two `m` for sums of squares of values up to `max_abs`: 1 when the squares of
/// such values neither underflow nor overflow (|x| in [2^-400, 2^400], which leaves room for
/// sums of 2^100 terms and for products with areas), and otherwise 2^-e with e the binary
/// exponent of `max_abs`, so that `max_abs · m` lies in [1, 2). Multiplying by a power of two
/// is exact (short of subnormals), so Σ (x·m)² / m² is the sum of squares as if computed with
/// unbounded exponent, and with m = 1 it is bit for bit the plain sum.
pub fn pow2_scale(max_abs: f64) -> f64 {
    /// 2^-400.
    const LO: f64 = f64::from_bits((1023 - 400) << 52);
    if !(max_abs.is_finite() && max_abs > 0.0) || (LO..=1.0 / LO).contains(&max_abs) {
        return 1.0;
    }
    let e = max_abs.log2().floor() as i32;
    // 2^-e, built in two steps so that neither factor leaves the normal range.
    let half = -e / 2;
    2f64.powi(half) * 2f64.powi(-e - half)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordinary_values_are_not_scaled_and_extreme_ones_land_in_one_to_two() {
        for x in [1e-100, 0.3, 1.0, 7.0, 1e100, 0.0, f64::NAN, f64::INFINITY] {
            assert_eq!(pow2_scale(x), 1.0, "{x}");
        }
        for x in [1e-300, 3.7e-200, 1e-307, 1e200, 1.5e300] {
            let m = pow2_scale(x);
            assert_eq!(m.log2().fract(), 0.0, "{x}: {m} is not a power of two");
            let y = x * m;
            assert!((1.0..2.0).contains(&y), "{x} · {m} = {y}");
        }
    }

    #[test]
    fn scaled_sums_of_squares_recover_tiny_rms_values() {
        let xs = [1e-300, 2e-300, 3e-300];
        let m = pow2_scale(3e-300);
        let plain: f64 = xs.iter().map(|x| x * x).sum();
        assert_eq!(plain, 0.0, "the plain squares underflow");
        let rms = (xs.iter().map(|x| (x * m).powi(2)).sum::<f64>() / 3.0).sqrt() / m;
        let want = (14.0f64 / 3.0).sqrt() * 1e-300;
        assert!((rms / want - 1.0).abs() < 1e-15, "{rms} vs {want}");
    }
}
