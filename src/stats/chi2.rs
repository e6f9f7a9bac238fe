//! Pearson's χ² goodness-of-fit test of observed counts against expected counts.
//!
//! χ² = Σ (O − E)² / E over the cells, with dof = cells − 1 − fitted parameters (the − 1 is
//! the constraint ΣO = ΣE of a multinomial sample, so `expected` must be scaled to the
//! observed total), and the p-value P(χ²_dof ≥ χ²) from the χ² distribution (statrs).
//!
//! Pooling (the rule of pbrt-v3's `Chi2Test` and Mitsuba's `ChiSquareTest`): the χ²
//! approximation needs E ≥ 5 per cell, so every cell with E < `min_expected` (and every cell
//! with E = 0, whatever the threshold) is added into one pooled cell. If the pooled cell's
//! own E is still below the threshold, it is merged into the unpooled cell with the smallest
//! E (the lowest index on ties), which then stands for all of them; it is never dropped, so
//! every observation stays in the statistic and ΣO = ΣE still holds. Either way the pool
//! counts as at most one cell in the degrees of freedom.
//!
//! Observations in cells with E = 0 are pooled like any other low cell: they raise χ² through
//! the pooled cell rather than rejecting outright (pbrt rejects when such cells hold more than
//! a tiny fraction of the samples; rounding at bin edges makes a hard rule fragile). A caller
//! that wants strictness checks such cells itself.

use super::error::{StatsError, check_values, same_len};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::fmt;

/// Cells expected to hold fewer counts than this are pooled (the usual rule of thumb).
pub const MIN_EXPECTED: f64 = 5.0;

const WHAT: &str = "Pearson chi-square";

/// The outcome of a χ² test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chi2Test {
    /// The χ² statistic.
    pub statistic: f64,
    /// Degrees of freedom of the reference χ² distribution.
    pub dof: usize,
    /// P(χ²_dof ≥ statistic) under the null hypothesis.
    pub p_value: f64,
    /// Cells that entered the statistic (a pooled cell counts once).
    pub cells: usize,
    /// Input cells that did not enter as a cell of their own: in [`pearson`], the cells with
    /// too small an expected count that were pooled; in the weighted tests, the cells left out
    /// (no standard error or too few rays).
    pub pooled: usize,
}

impl Chi2Test {
    /// True when the test does not reject at per-test level `level` (p ≥ level).
    pub fn passes(&self, level: f64) -> bool {
        self.p_value >= level
    }
}

impl fmt::Display for Chi2Test {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "chi2 = {:.6} on {} dof over {} cells ({} pooled or left out), p = {:.6e}",
            self.statistic, self.dof, self.cells, self.pooled, self.p_value
        )
    }
}

/// Options of [`pearson_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PearsonOptions {
    /// Cells with a smaller expected count are pooled. Default [`MIN_EXPECTED`] (5).
    pub min_expected: f64,
    /// Parameters of the expected distribution fitted to the same data; each one removes a
    /// degree of freedom. Default 0.
    pub fitted_params: usize,
}

impl Default for PearsonOptions {
    fn default() -> Self {
        Self {
            min_expected: MIN_EXPECTED,
            fitted_params: 0,
        }
    }
}

/// Pearson χ² of `observed` against `expected` counts (same length, finite, ≥ 0), with cells
/// expected below 5 pooled and `fitted_params` parameters fitted to the data.
pub fn pearson(
    observed: &[f64],
    expected: &[f64],
    fitted_params: usize,
) -> Result<Chi2Test, StatsError> {
    pearson_with(
        observed,
        expected,
        &PearsonOptions {
            fitted_params,
            ..PearsonOptions::default()
        },
    )
}

/// Pearson χ² of `observed` against `expected` counts with explicit options (see the module
/// documentation for the pooling rule).
///
/// Errors: empty or mismatched slices, NaN, infinite or negative values, every expected count
/// zero, an invalid threshold, or fewer than `2 + fitted_params` cells after pooling.
pub fn pearson_with(
    observed: &[f64],
    expected: &[f64],
    opts: &PearsonOptions,
) -> Result<Chi2Test, StatsError> {
    same_len(
        WHAT,
        ("observed", observed.len()),
        ("expected", expected.len()),
    )?;
    if observed.is_empty() {
        return Err(StatsError::Empty { what: WHAT });
    }
    if !(opts.min_expected.is_finite() && opts.min_expected >= 0.0) {
        return Err(StatsError::InvalidParameter {
            what: WHAT,
            name: "min_expected",
            value: opts.min_expected,
            expected: "finite and >= 0",
        });
    }
    check_values(WHAT, "observed", observed, true)?;
    check_values(WHAT, "expected", expected, true)?;
    if expected.iter().all(|&e| e == 0.0) {
        return Err(StatsError::ZeroExpected { what: WHAT });
    }

    // Cells kept on their own, as (observed, expected); and the pool.
    let mut kept: Vec<(f64, f64)> = Vec::with_capacity(observed.len());
    let (mut pool_o, mut pool_e, mut pooled) = (0.0, 0.0, 0usize);
    for (&o, &e) in observed.iter().zip(expected) {
        if e < opts.min_expected || e == 0.0 {
            pool_o += o;
            pool_e += e;
            pooled += 1;
        } else {
            kept.push((o, e));
        }
    }
    if pooled > 0 {
        if pool_e >= opts.min_expected && pool_e > 0.0 {
            kept.push((pool_o, pool_e));
        } else if let Some(smallest) =
            (0..kept.len()).min_by(|&a, &b| kept[a].1.total_cmp(&kept[b].1))
        {
            kept[smallest].0 += pool_o;
            kept[smallest].1 += pool_e;
        } else {
            // Nothing else to merge into: the pool is the only cell (pool_e > 0 because not
            // every expected count is zero), and the dof check below rejects it.
            kept.push((pool_o, pool_e));
        }
    }

    let cells = kept.len();
    if cells < 2 + opts.fitted_params {
        return Err(StatsError::NoDegreesOfFreedom {
            what: WHAT,
            cells,
            fitted_params: opts.fitted_params,
        });
    }
    let dof = cells - 1 - opts.fitted_params;
    let statistic: f64 = kept.iter().map(|&(o, e)| (o - e) * (o - e) / e).sum();
    Ok(Chi2Test {
        statistic,
        dof,
        p_value: chi2_sf(WHAT, statistic, dof)?,
        cells,
        pooled,
    })
}

/// P(χ²_dof ≥ x), in [0, 1].
pub(super) fn chi2_sf(what: &'static str, x: f64, dof: usize) -> Result<f64, StatsError> {
    if !x.is_finite() {
        // Finite inputs can still overflow a sum of squares.
        return Err(StatsError::NonFinite {
            what,
            slice: "statistic",
            index: 0,
            value: x,
        });
    }
    let d = ChiSquared::new(dof as f64).map_err(|_| StatsError::InvalidParameter {
        what,
        name: "dof",
        value: dof as f64,
        expected: "a positive number of degrees of freedom",
    })?;
    let p = d.sf(x);
    Ok(if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::RngExt;
    use statrs::distribution::{Binomial, DiscreteCDF};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    #[test]
    fn exactly_expected_counts_give_zero_and_p_one() {
        let e = [12.0, 30.5, 7.0, 100.0, 5.0];
        let t = pearson(&e, &e, 0).unwrap();
        assert_eq!(t.statistic, 0.0);
        assert_eq!(t.dof, 4);
        assert_eq!(t.cells, 5);
        assert_eq!(t.pooled, 0);
        assert!(close(t.p_value, 1.0, 1e-12), "{t}");
    }

    #[test]
    fn p_values_match_closed_forms() {
        // dof 2: P(χ² ≥ x) = exp(−x/2). χ² = (100 + 0 + 100)/20 = 10.
        let t = pearson(&[10.0, 20.0, 30.0], &[20.0; 3], 0).unwrap();
        assert!(close(t.statistic, 10.0, 1e-15));
        assert_eq!(t.dof, 2);
        assert!(close(t.p_value, (-5.0f64).exp(), 1e-9), "{t}");
        // dof 1: P(χ² ≥ x) = erfc(√(x/2)); χ² = 4, p = erfc(√2) = 0.04550026389635842.
        let t = pearson(&[60.0, 40.0], &[50.0, 50.0], 0).unwrap();
        assert!(close(t.statistic, 4.0, 1e-15));
        assert!(close(t.p_value, 0.045_500_263_896_358_42, 1e-9), "{t}");
        // A fitted parameter removes a dof: χ² = (225 + 25 + 25 + 225)/25 = 20 on 2 dof.
        let t = pearson(&[10.0, 20.0, 30.0, 40.0], &[25.0; 4], 1).unwrap();
        assert_eq!(t.dof, 2);
        assert!(close(t.p_value, (-10.0f64).exp(), 1e-9), "{t}");
        // dof 4: P(χ² ≥ x) = exp(−x/2)(1 + x/2); against statrs directly as well.
        let (o, e) = ([14.0, 6.0, 11.0, 9.0, 10.0], [10.0; 5]);
        let t = pearson(&o, &e, 0).unwrap();
        let x: f64 = (16.0 + 16.0 + 1.0 + 1.0) / 10.0;
        assert!(close(t.statistic, x, 1e-15));
        assert!(close(t.p_value, (-x / 2.0).exp() * (1.0 + x / 2.0), 1e-9));
        assert!(close(t.p_value, ChiSquared::new(4.0).unwrap().sf(x), 1e-14));
    }

    #[test]
    fn low_cells_are_pooled_into_one_cell() {
        // Cells 2, 3, 4 (E = 3, 1, 2) pool into E = 6 ≥ 5: four cells, three pooled.
        let e = [100.0, 50.0, 3.0, 1.0, 2.0, 10.0];
        let o = [90.0, 55.0, 5.0, 0.0, 4.0, 12.0];
        let t = pearson(&o, &e, 0).unwrap();
        assert_eq!((t.cells, t.pooled, t.dof), (4, 3, 3));
        let want = 100.0 / 100.0 + 25.0 / 50.0 + 4.0 / 10.0 + 9.0 / 6.0;
        assert!(close(t.statistic, want, 1e-14), "{t}");
    }

    #[test]
    fn a_pool_below_threshold_merges_into_the_smallest_cell() {
        // Cells 2, 3 (E = 2, 1) pool into E = 3 < 5, which merges into cell 4 (E = 8, the
        // smallest unpooled): cells {0}, {1}, {2, 3, 4}; dof 2.
        let e = [100.0, 50.0, 2.0, 1.0, 8.0];
        let o = [104.0, 45.0, 3.0, 2.0, 7.0];
        let t = pearson(&o, &e, 0).unwrap();
        assert_eq!((t.cells, t.pooled, t.dof), (3, 2, 2));
        let want = 16.0 / 100.0 + 25.0 / 50.0 + 1.0 / 11.0;
        assert!(close(t.statistic, want, 1e-14), "{t}");
        // The threshold is a parameter: at 0 only the zero cells pool.
        let opts = PearsonOptions {
            min_expected: 0.0,
            fitted_params: 0,
        };
        let t = pearson_with(&[1.0, 2.0, 3.0], &[2.0, 2.0, 0.0], &opts).unwrap();
        // The zero cell (O = 3) merges into cell 0 (E = 2 is the smallest, lowest index).
        assert_eq!((t.cells, t.pooled, t.dof), (2, 1, 1));
        assert!(close(t.statistic, 4.0 / 2.0, 1e-15), "{t}");
    }

    #[test]
    fn degenerate_input_is_an_error_not_a_panic() {
        assert!(matches!(
            pearson(&[], &[], 0),
            Err(StatsError::Empty { .. })
        ));
        assert!(matches!(
            pearson(&[1.0], &[1.0, 2.0], 0),
            Err(StatsError::LengthMismatch { .. })
        ));
        assert!(matches!(
            pearson(&[1.0, f64::NAN], &[1.0, 2.0], 0),
            Err(StatsError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            pearson(&[1.0, 2.0], &[f64::INFINITY, 2.0], 0),
            Err(StatsError::NonFinite { index: 0, .. })
        ));
        assert!(matches!(
            pearson(&[1.0, -2.0], &[1.0, 2.0], 0),
            Err(StatsError::Negative { .. })
        ));
        assert!(matches!(
            pearson(&[1.0, 2.0], &[0.0, 0.0], 0),
            Err(StatsError::ZeroExpected { .. })
        ));
        // One cell, or everything pooled into one: no degrees of freedom.
        assert!(matches!(
            pearson(&[10.0], &[10.0], 0),
            Err(StatsError::NoDegreesOfFreedom { .. })
        ));
        assert!(matches!(
            pearson(&[1.0, 2.0, 1.0], &[1.0, 2.0, 1.0], 0),
            Err(StatsError::NoDegreesOfFreedom { .. })
        ));
        assert!(matches!(
            pearson(&[10.0, 10.0], &[10.0, 10.0], 1),
            Err(StatsError::NoDegreesOfFreedom { .. })
        ));
        let bad = PearsonOptions {
            min_expected: f64::NAN,
            fitted_params: 0,
        };
        assert!(matches!(
            pearson_with(&[1.0, 2.0], &[1.0, 2.0], &bad),
            Err(StatsError::InvalidParameter { .. })
        ));
        // Messages name the problem.
        let msg = pearson(&[1.0, f64::NAN], &[1.0, 2.0], 0)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("observed[1] = NaN"), "{msg}");
        // Overflowing squares are an error, not a NaN p-value.
        assert!(matches!(
            pearson(&[1e300, 0.0], &[10.0, 10.0], 0),
            Err(StatsError::NonFinite { .. })
        ));
    }

    /// 30 cells with p_i ∝ 0.85^i (the tail cells expect < 5 counts at n = 400, so pooling
    /// is exercised); `shift` multiplies even cells by (1 + shift) and odd cells by (1 − shift).
    fn cells(shift: f64) -> Vec<f64> {
        let w: Vec<f64> = (0..30)
            .map(|i| 0.85f64.powi(i) * if i % 2 == 0 { 1.0 + shift } else { 1.0 - shift })
            .collect();
        let s: f64 = w.iter().sum();
        w.iter().map(|x| x / s).collect()
    }

    /// Multinomial counts of `n` draws from `p`, from stream (seed, TEST, [trial]).
    fn multinomial(p: &[f64], n: usize, seed: u64, trial: u64) -> Vec<f64> {
        let mut cdf = Vec::with_capacity(p.len());
        let mut acc = 0.0;
        for &q in p {
            acc += q;
            cdf.push(acc);
        }
        let mut r = rng::stream(seed, rng::tag::TEST, &[trial]);
        let mut counts = vec![0.0; p.len()];
        for _ in 0..n {
            let u = r.random::<f64>() * acc;
            let k = cdf.partition_point(|&c| c <= u).min(p.len() - 1);
            counts[k] += 1.0;
        }
        counts
    }

    /// True unless `k` of `n` Binomial(n, q) trials lies in either tail of probability
    /// below `tail`.
    fn within_binomial(k: u64, n: u64, q: f64, tail: f64) -> bool {
        let b = Binomial::new(q, n).unwrap();
        let below = b.cdf(k);
        let above = if k == 0 { 1.0 } else { b.sf(k - 1) };
        below >= tail && above >= tail
    }

    /// Under H0, 200 seeded multinomial samples (seed 11, n = 400, the 30 cells of [`cells`])
    /// give p-values that are roughly uniform: the numbers below 0.05 and below 0.5 are
    /// within their Binomial(200, ·) distributions at a two-sided significance of 0.002
    /// (0.001 per tail). Under H1 (±30 % on alternate cells, n = 2000, seed 12) every one of
    /// 20 samples gives p < 1e-6.
    #[test]
    fn p_values_are_uniform_under_h0_and_tiny_under_h1() {
        let p0 = cells(0.0);
        let (trials, n) = (200u64, 400usize);
        let (mut below_05, mut below_50, mut pooled_any) = (0u64, 0u64, false);
        for trial in 0..trials {
            let o = multinomial(&p0, n, 11, trial);
            let e: Vec<f64> = p0.iter().map(|q| q * n as f64).collect();
            let t = pearson(&o, &e, 0).unwrap();
            assert!((0.0..=1.0).contains(&t.p_value));
            below_05 += u64::from(t.p_value < 0.05);
            below_50 += u64::from(t.p_value < 0.5);
            pooled_any |= t.pooled > 0;
        }
        assert!(pooled_any, "the test should exercise pooling");
        assert!(
            within_binomial(below_05, trials, 0.05, 0.001),
            "{below_05} of {trials} p-values below 0.05"
        );
        assert!(
            within_binomial(below_50, trials, 0.5, 0.001),
            "{below_50} of {trials} p-values below 0.5"
        );

        let p1 = cells(0.3);
        let n = 2000;
        for trial in 0..20 {
            let o = multinomial(&p1, n, 12, trial);
            let e: Vec<f64> = p0.iter().map(|q| q * n as f64).collect();
            let t = pearson(&o, &e, 0).unwrap();
            assert!(t.p_value < 1e-6, "H1 sample {trial}: {t}");
        }
    }
}
