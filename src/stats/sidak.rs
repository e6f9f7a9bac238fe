//! The Šidák correction for a family of independent tests.
//!
//! Running m independent tests, each at level a, rejects at least one true hypothesis with
//! probability 1 − (1 − a)^m. To keep that family-wise error at α, each test uses
//! a = 1 − (1 − α)^(1/m) (slightly above Bonferroni's α/m). This is the convention of the
//! χ² tests of pbrt (v3's `Chi2Test(..., significanceLevel, numTests)`) and Mitsuba
//! (`ChiSquareTest.run(significance_level=0.01, test_count=m)`): an overall significance of
//! α = 0.01 ([`SIGNIFICANCE`]) spread over the number of tests in the run, and the family
//! passes only if every test's p-value is at least the per-test level.

use super::error::{StatsError, check_values};
use std::fmt;

/// The overall significance of a family of tests by the pbrt / Mitsuba convention.
pub const SIGNIFICANCE: f64 = 0.01;

const WHAT: &str = "Sidak correction";

/// The per-test level 1 − (1 − α)^(1/m) that keeps the family-wise error of `tests`
/// independent tests at `alpha` (computed as −expm1(ln1p(−α)/m), accurate for tiny levels).
///
/// Errors: `alpha` not in (0, 1), or `tests` = 0.
pub fn sidak_level(alpha: f64, tests: usize) -> Result<f64, StatsError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(StatsError::InvalidParameter {
            what: WHAT,
            name: "alpha",
            value: alpha,
            expected: "a significance level in (0, 1)",
        });
    }
    if tests == 0 {
        return Err(StatsError::Empty { what: WHAT });
    }
    Ok(-((-alpha).ln_1p() / tests as f64).exp_m1())
}

/// The decision on a family of tests.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyDecision {
    /// Number of tests in the family.
    pub tests: usize,
    /// Family-wise significance.
    pub alpha: f64,
    /// Šidák level each test is held to.
    pub per_test_level: f64,
    /// The smallest p-value of the family.
    pub min_p: f64,
    /// Indices of the tests with p below the per-test level.
    pub failed: Vec<usize>,
    /// True iff no test failed.
    pub pass: bool,
}

impl fmt::Display for FamilyDecision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} of {} tests below the Sidak level {:.4e} (alpha {}), smallest p = {:.4e}",
            if self.pass { "pass" } else { "FAIL" },
            self.failed.len(),
            self.tests,
            self.per_test_level,
            self.alpha,
            self.min_p
        )?;
        if !self.failed.is_empty() {
            let shown: Vec<String> = self.failed.iter().take(10).map(|i| i.to_string()).collect();
            let more = if self.failed.len() > 10 { ", ..." } else { "" };
            write!(f, " (failed: {}{more})", shown.join(", "))?;
        }
        Ok(())
    }
}

/// Decides a family of tests with the Šidák correction: it passes iff every p-value is at
/// least [`sidak_level`]`(alpha, p_values.len())`.
///
/// Errors: no p-values, a p-value that is NaN or outside [0, 1], or an invalid `alpha`.
pub fn sidak_family(p_values: &[f64], alpha: f64) -> Result<FamilyDecision, StatsError> {
    check_values(WHAT, "p_values", p_values, true)?;
    if let Some(&value) = p_values.iter().find(|p| **p > 1.0) {
        return Err(StatsError::InvalidParameter {
            what: WHAT,
            name: "p_values",
            value,
            expected: "a p-value in [0, 1]",
        });
    }
    let level = sidak_level(alpha, p_values.len())?;
    let failed: Vec<usize> = (0..p_values.len())
        .filter(|&i| p_values[i] < level)
        .collect();
    Ok(FamilyDecision {
        tests: p_values.len(),
        alpha,
        per_test_level: level,
        min_p: p_values.iter().copied().fold(1.0, f64::min),
        pass: failed.is_empty(),
        failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_test_keeps_alpha_and_more_tests_lower_it() {
        assert!((sidak_level(0.01, 1).unwrap() - 0.01).abs() < 1e-17);
        let mut last = 0.01;
        for m in 2..200 {
            let a = sidak_level(0.01, m).unwrap();
            assert!(a < last, "m = {m}: {a} !< {last}");
            // Slightly above Bonferroni, and exact: (1 − a)^m = 1 − α.
            assert!(a > 0.01 / m as f64);
            assert!(((1.0 - a).powi(m as i32) - 0.99).abs() < 1e-12);
            last = a;
        }
        // Tiny levels stay accurate: m = 10⁹ gives ≈ −ln(0.99)/10⁹.
        let a = sidak_level(0.01, 1_000_000_000).unwrap();
        assert!((a / (-(0.99f64).ln() / 1e9) - 1.0).abs() < 1e-8, "{a}");
    }

    #[test]
    fn a_family_passes_only_if_every_test_passes() {
        let level = sidak_level(SIGNIFICANCE, 4).unwrap();
        let d = sidak_family(&[0.5, 0.2, 0.9, level], SIGNIFICANCE).unwrap();
        assert!(d.pass, "{d}");
        assert_eq!(d.min_p, level);
        let d = sidak_family(&[0.5, 0.002, 0.9, 0.001], SIGNIFICANCE).unwrap();
        // 0.002 passes alone at 0.01 but not at the corrected 0.00251; 0.001 fails both.
        assert!(!d.pass);
        assert_eq!(d.failed, vec![1, 3]);
        assert!(d.to_string().starts_with("FAIL: 2 of 4"), "{d}");
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(sidak_level(0.0, 3).is_err());
        assert!(sidak_level(1.0, 3).is_err());
        assert!(sidak_level(f64::NAN, 3).is_err());
        assert!(matches!(
            sidak_level(0.01, 0),
            Err(StatsError::Empty { .. })
        ));
        assert!(sidak_family(&[], 0.01).is_err());
        assert!(sidak_family(&[0.5, f64::NAN], 0.01).is_err());
        assert!(sidak_family(&[0.5, -0.1], 0.01).is_err());
        assert!(sidak_family(&[1.5], 0.01).is_err());
    }
}
