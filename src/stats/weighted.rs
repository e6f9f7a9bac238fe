//! Weighted estimates against predictions, and against each other, through their standard
//! errors.
//!
//! A table bin holds an estimate x with a standard error σ computed from the same paths
//! (Σw, Σw²). Against a prediction μ its z-score is z = (x − μ)/σ; over independent cells
//! Σ z² is approximately χ² with one degree of freedom per cell, less any fitted
//! parameters (nothing constrains the total, unlike Pearson's counts). Two estimates of the
//! same quantity with their own errors (a bin and its reciprocal, two seeds) give
//! z = (a − b)/√(σa² + σb²).
//!
//! Cells are left out when their combined standard error is 0 (no spread to judge by) or
//! when they rest on fewer than `min_rays` paths. σ estimated from few paths is noisy and,
//! for count-like weights, correlated with x (a low count has a small σ), which biases Σ z²
//! upward by about 2/n per cell at n paths: 2 % per cell at the default 100 rays. Mass in a
//! bin whose estimate has no paths at all is invisible to these tests; Pearson's test on the
//! ray counts ([`super::pearson`]) sees it.

//!
//! # Standard errors estimated from few samples
//!
//! An ensemble's standard error comes from the spread of R realizations: it is itself an
//! estimate on ν = R − 1 degrees of freedom, so (x − μ)/σ follows Student's t with ν degrees,
//! not a standard normal, and t² has mean ν/(ν − 2) and a heavy tail (ν = 15: mean 1.15, and
//! a 4σ excursion 40 times as likely as for a normal). [`chi2_vs_prediction_with_dof`] and
//! [`chi2_difference_with_dof`] take each cell's t (for a difference of two estimates, with the
//! Welch–Satterthwaite degrees of freedom ν = (σa² + σb²)² / (σa⁴/νa + σb⁴/νb)) through its
//! two-sided p-value to the z² with the same p-value, z² = Φ⁻¹(p/2)², so that each term is
//! χ²₁ again and the sum is χ² on the cells. With ν = ∞ (errors from many paths) the term
//! is the plain z².

use super::chi2::{Chi2Test, chi2_sf};
use super::error::{StatsError, check_values, same_len};
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
use std::f64::consts::SQRT_2;

/// Default [`WeightedOptions::min_rays`].
pub const DEFAULT_MIN_RAYS: u64 = 100;

/// Per-cell estimates with their standard errors and the number of paths behind each.
#[derive(Debug, Clone, Copy)]
pub struct Estimates<'a> {
    /// The estimate x of each cell, in the unit of the quantity judged (a BRDF bin: 1/sr).
    /// Must be finite.
    pub values: &'a [f64],
    /// Standard error σ of each estimate, in the same unit; finite and >= 0. A cell with
    /// σ = 0 is left out of the tests.
    pub stderrs: &'a [f64],
    /// Number of paths behind each estimate; cells below
    /// [`WeightedOptions::min_rays`] are left out.
    pub rays: &'a [u64],
}

impl Estimates<'_> {
    fn check(&self, what: &'static str) -> Result<(), StatsError> {
        same_len(
            what,
            ("values", self.values.len()),
            ("stderrs", self.stderrs.len()),
        )?;
        same_len(
            what,
            ("values", self.values.len()),
            ("rays", self.rays.len()),
        )?;
        if self.values.is_empty() {
            return Err(StatsError::Empty { what });
        }
        check_values(what, "values", self.values, false)?;
        check_values(what, "stderrs", self.stderrs, true)
    }
}

/// Options of the weighted χ² tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WeightedOptions {
    /// Cells resting on fewer paths are left out (for a difference: fewer paths on the two
    /// sides together, so that mass on one side only is still judged). Default
    /// [`DEFAULT_MIN_RAYS`].
    pub min_rays: u64,
    /// Parameters of the prediction fitted to the same data. Default 0.
    pub fitted_params: usize,
}

impl Default for WeightedOptions {
    fn default() -> Self {
        Self {
            min_rays: DEFAULT_MIN_RAYS,
            fitted_params: 0,
        }
    }
}

/// The χ²₁ value with the same two-sided p-value as Student's t with `dof` degrees of freedom
/// (the module notes); t² itself when `dof` is above 10⁷ (where t and the normal differ by
/// less than the accuracy of the t distribution's tail), or when p underflows (|t| so large
/// that the cell fails any test either way).
pub fn t_to_chi2(t: f64, dof: f64) -> f64 {
    if dof.is_nan() || dof > 1e7 || !t.is_finite() {
        return t * t;
    }
    let Ok(st) = StudentsT::new(0.0, 1.0, dof) else {
        return t * t;
    };
    let half_p = st.sf(t.abs());
    if half_p.is_nan() || half_p <= 1e-300 {
        return t * t;
    }
    let z = Normal::standard().inverse_cdf(half_p);
    z * z
}

/// Σ ((x − μ)/σ)² over the cells with σ > 0 and at least `min_rays` paths, on
/// cells − `fitted_params` degrees of freedom. `pooled` counts the cells left out.
///
/// Errors: empty or mismatched slices, NaN or infinite values, negative σ, or no degrees of
/// freedom left.
pub fn chi2_vs_prediction(
    est: Estimates<'_>,
    predictions: &[f64],
    opts: &WeightedOptions,
) -> Result<Chi2Test, StatsError> {
    chi2_vs_prediction_with_dof(est, f64::INFINITY, predictions, opts)
}

/// [`chi2_vs_prediction`] for standard errors estimated on `dof` degrees of freedom (an
/// ensemble of R realizations: R − 1), each term calibrated through Student's t
/// ([`t_to_chi2`]).
pub fn chi2_vs_prediction_with_dof(
    est: Estimates<'_>,
    dof: f64,
    predictions: &[f64],
    opts: &WeightedOptions,
) -> Result<Chi2Test, StatsError> {
    const WHAT: &str = "chi-square against standard errors";
    est.check(WHAT)?;
    same_len(
        WHAT,
        ("values", est.values.len()),
        ("predictions", predictions.len()),
    )?;
    check_values(WHAT, "predictions", predictions, false)?;
    let terms = (0..est.values.len())
        .filter(|&i| est.stderrs[i] > 0.0 && est.rays[i] >= opts.min_rays)
        .map(|i| t_to_chi2((est.values[i] - predictions[i]) / est.stderrs[i], dof));
    finish(WHAT, terms, est.values.len(), opts.fitted_params)
}

/// Σ z² of the differences of two estimates, z = (a − b)/√(σa² + σb²), over the cells with
/// σa² + σb² > 0 and at least `min_rays` paths on the two sides together, on
/// cells − `fitted_params` degrees of freedom (reciprocity: a = f(wi, wo), b = f(wo, wi)).
///
/// Errors: as [`chi2_vs_prediction`], and when `a` and `b` differ in length.
pub fn chi2_difference(
    a: Estimates<'_>,
    b: Estimates<'_>,
    opts: &WeightedOptions,
) -> Result<Chi2Test, StatsError> {
    chi2_difference_with_dof(a, b, (f64::INFINITY, f64::INFINITY), opts)
}

/// [`chi2_difference`] for standard errors estimated on `dof` = (νa, νb) degrees of freedom,
/// each term calibrated through Student's t with the Welch–Satterthwaite degrees of freedom
/// ([`t_to_chi2`]).
pub fn chi2_difference_with_dof(
    a: Estimates<'_>,
    b: Estimates<'_>,
    dof: (f64, f64),
    opts: &WeightedOptions,
) -> Result<Chi2Test, StatsError> {
    const WHAT: &str = "chi-square of differences";
    a.check(WHAT)?;
    b.check(WHAT)?;
    same_len(WHAT, ("a", a.values.len()), ("b", b.values.len()))?;
    let var = |i: usize| a.stderrs[i].powi(2) + b.stderrs[i].powi(2);
    let terms = (0..a.values.len())
        .filter(|&i| var(i) > 0.0 && a.rays[i].saturating_add(b.rays[i]) >= opts.min_rays)
        .map(|i| {
            let (va, vb) = (a.stderrs[i].powi(2), b.stderrs[i].powi(2));
            // Welch–Satterthwaite; a side with infinite degrees adds nothing to the sum.
            let nu = (va + vb).powi(2) / (va * va / dof.0 + vb * vb / dof.1);
            t_to_chi2((a.values[i] - b.values[i]) / var(i).sqrt(), nu)
        });
    finish(WHAT, terms, a.values.len(), opts.fitted_params)
}

fn finish(
    what: &'static str,
    terms: impl Iterator<Item = f64>,
    inputs: usize,
    fitted_params: usize,
) -> Result<Chi2Test, StatsError> {
    let (mut statistic, mut cells) = (0.0, 0usize);
    for t in terms {
        statistic += t;
        cells += 1;
    }
    if cells <= fitted_params {
        return Err(StatsError::NoDegreesOfFreedom {
            what,
            cells,
            fitted_params,
        });
    }
    let dof = cells - fitted_params;
    Ok(Chi2Test {
        statistic,
        dof,
        p_value: chi2_sf(what, statistic, dof)?,
        cells,
        pooled: inputs - cells,
    })
}

/// z = (x − μ)/σ per cell: `None` where σ is not > 0, where any of the three is not finite,
/// or where a shorter slice has no entry (the result is as long as the longest slice).
pub fn z_scores(values: &[f64], predictions: &[f64], stderrs: &[f64]) -> Vec<Option<f64>> {
    let n = values.len().max(predictions.len()).max(stderrs.len());
    (0..n)
        .map(|i| {
            let (x, mu, s) = (values.get(i)?, predictions.get(i)?, stderrs.get(i)?);
            let z = (x - mu) / s;
            (*s > 0.0 && x.is_finite() && mu.is_finite() && z.is_finite()).then_some(z)
        })
        .collect()
}

/// z = (a − b)/√(σa² + σb²) for two independent estimates with their own standard errors;
/// `None` when the combined error is not > 0 or anything is not finite.
pub fn difference_z(a: f64, sa: f64, b: f64, sb: f64) -> Option<f64> {
    let s = sa.hypot(sb);
    let z = (a - b) / s;
    (s > 0.0 && sa >= 0.0 && sb >= 0.0 && a.is_finite() && b.is_finite() && z.is_finite())
        .then_some(z)
}

/// Two-sided p-value of a standard normal z: P(|Z| ≥ |z|) = erfc(|z|/√2). NaN for NaN.
///
/// Uses libm's erfc (a port of musl's, accurate to about an ulp); statrs's is within 5e-11
/// relative at p = 0.05.
pub fn two_sided_p(z: f64) -> f64 {
    libm::erfc(z.abs() / SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::RngExt;

    fn est<'a>(values: &'a [f64], stderrs: &'a [f64], rays: &'a [u64]) -> Estimates<'a> {
        Estimates {
            values,
            stderrs,
            rays,
        }
    }

    /// Seed 11: for Student's t samples on ν = 15 the calibrated terms have the χ²₁ mean and
    /// tail, the raw t² do not (mean ν/(ν − 2) = 1.154); with ν = ∞ the term is z².
    #[test]
    fn t_calibration_turns_student_t_squares_into_chi2_1() {
        use statrs::distribution::{ContinuousCDF, StudentsT};
        let st = StudentsT::new(0.0, 1.0, 15.0).unwrap();
        let mut r = rng::stream(11, rng::tag::TEST, &[]);
        let n = 200_000;
        let (mut raw, mut cal, mut tail) = (0.0, 0.0, 0usize);
        for _ in 0..n {
            let t = st.inverse_cdf(r.random::<f64>().clamp(1e-12, 1.0 - 1e-12));
            raw += t * t;
            let c = t_to_chi2(t, 15.0);
            cal += c;
            tail += usize::from(c > 6.634_896_601); // χ²₁ 0.99 quantile
        }
        let (raw, cal) = (raw / n as f64, cal / n as f64);
        // Standard error of a χ²₁ mean over 2e5 samples: √(2/2e5) = 0.0032.
        assert!((cal - 1.0).abs() < 0.013, "calibrated mean {cal}");
        assert!((raw - 15.0 / 13.0).abs() < 0.03, "raw mean {raw}");
        let frac = tail as f64 / n as f64;
        assert!((frac - 0.01).abs() < 0.0012, "tail {frac}");
        assert_eq!(t_to_chi2(2.5, f64::INFINITY), 6.25);
        assert_eq!(t_to_chi2(2.5, 1e9), 6.25);
        let near = t_to_chi2(2.5, 1e4);
        assert!(near < 6.25 && near > 6.24, "{near}");
    }

    #[test]
    fn predictions_met_exactly_give_zero() {
        let v = [1.0, 2.0, 3.0];
        let t = chi2_vs_prediction(est(&v, &[0.1; 3], &[500; 3]), &v, &Default::default());
        let t = t.unwrap();
        assert_eq!((t.statistic, t.dof, t.cells, t.pooled), (0.0, 3, 3, 0));
        assert!((t.p_value - 1.0).abs() < 1e-12);
    }

    #[test]
    fn one_sigma_per_cell_matches_the_closed_form() {
        // Four cells one σ off (signs do not matter): χ² = 4 on 4 dof,
        // p = exp(−2)(1 + 2) = 0.40600584970983811.
        let v = [1.1, 1.8, 3.3, 4.0];
        let s = [0.1, 0.2, 0.3, 0.5];
        let mu = [1.0, 2.0, 3.0, 3.5];
        let t = chi2_vs_prediction(est(&v, &s, &[1000; 4]), &mu, &Default::default()).unwrap();
        assert!((t.statistic - 4.0).abs() < 1e-12, "{t}");
        assert_eq!(t.dof, 4);
        assert!((t.p_value - 0.406_005_849_709_838_1).abs() < 1e-9, "{t}");
        // A fitted parameter removes one dof: p = exp(−2)·... for 3 dof via statrs.
        let opts = WeightedOptions {
            fitted_params: 1,
            ..Default::default()
        };
        let t = chi2_vs_prediction(est(&v, &s, &[1000; 4]), &mu, &opts).unwrap();
        assert_eq!(t.dof, 3);
        let z = [1.0, -1.0, 1.0, 1.0];
        let zs = z_scores(&v, &mu, &s);
        for (a, b) in zs.iter().zip(z) {
            assert!((a.unwrap() - b).abs() < 1e-12);
        }
    }

    #[test]
    fn cells_without_error_or_rays_are_left_out() {
        let v = [1.0, 5.0, 7.0, 2.0];
        let s = [0.5, 0.0, 1.0, 0.5];
        let rays = [200, 200, 10, 200];
        let mu = [0.5, 0.0, 0.0, 2.0];
        let t = chi2_vs_prediction(est(&v, &s, &rays), &mu, &Default::default()).unwrap();
        // Cell 1 has σ = 0, cell 2 only 10 rays: χ² = 1 + 0 on 2 dof.
        assert_eq!((t.cells, t.pooled, t.dof), (2, 2, 2));
        assert!((t.statistic - 1.0).abs() < 1e-12);
        // No usable cell at all is an error.
        let r = chi2_vs_prediction(est(&v, &[0.0; 4], &rays), &mu, &Default::default());
        assert!(matches!(r, Err(StatsError::NoDegreesOfFreedom { .. })));
    }

    #[test]
    fn differences_combine_both_errors() {
        assert!((difference_z(1.0, 0.3, 0.5, 0.4).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(difference_z(1.0, 0.0, 1.0, 0.0), None);
        assert_eq!(difference_z(f64::NAN, 0.1, 1.0, 0.1), None);
        assert_eq!(difference_z(1.0, -0.1, 1.0, 0.1), None);
        // Reciprocity of two tables: cell 0 is 1σ off, cell 1 equal, cell 2 has mass on one
        // side only (100 rays there, none on the other) and is still judged.
        let a = est(&[1.0, 2.0, 0.3], &[0.3, 0.1, 0.1], &[150, 150, 100]);
        let b = est(&[0.5, 2.0, 0.0], &[0.4, 0.1, 0.0], &[150, 150, 0]);
        let t = chi2_difference(a, b, &Default::default()).unwrap();
        assert_eq!((t.cells, t.dof), (3, 3));
        assert!((t.statistic - (1.0 + 0.0 + 9.0)).abs() < 1e-9, "{t}");
        let short = est(&[1.0], &[0.1], &[100]);
        assert!(matches!(
            chi2_difference(a, short, &Default::default()),
            Err(StatsError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn z_scores_mark_what_cannot_be_judged() {
        let z = z_scores(
            &[1.0, 2.0, f64::NAN, 4.0, 5.0],
            &[0.0, 2.0, 0.0, 4.0],
            &[1.0, 0.0, 1.0, -1.0, 1.0],
        );
        assert_eq!(z, vec![Some(1.0), None, None, None, None]);
        let p = two_sided_p(1.959_963_984_540_054);
        assert!((p - 0.05).abs() < 1e-15, "{p:e}");
        assert!((two_sided_p(-1.959_963_984_540_054) - 0.05).abs() < 1e-15);
        assert!(two_sided_p(f64::NAN).is_nan());
        assert_eq!(two_sided_p(0.0), 1.0);
    }

    #[test]
    fn bad_estimates_are_errors() {
        let o = WeightedOptions::default();
        let r = chi2_vs_prediction(est(&[], &[], &[]), &[], &o);
        assert!(matches!(r, Err(StatsError::Empty { .. })));
        let r = chi2_vs_prediction(est(&[1.0, 2.0], &[0.1], &[100, 100]), &[1.0, 2.0], &o);
        assert!(matches!(r, Err(StatsError::LengthMismatch { .. })));
        let r = chi2_vs_prediction(est(&[1.0], &[0.1], &[100]), &[f64::NAN], &o);
        assert!(matches!(r, Err(StatsError::NonFinite { .. })));
        let r = chi2_vs_prediction(est(&[1.0], &[-0.1], &[100]), &[1.0], &o);
        assert!(matches!(r, Err(StatsError::Negative { .. })));
        let r = chi2_vs_prediction(est(&[1e300], &[1e-300], &[100]), &[0.0], &o);
        assert!(matches!(r, Err(StatsError::NonFinite { .. })), "{r:?}");
    }

    /// Under H0, 200 seeded trials (seed 21) of 40 cells, each the mean of 500 weights
    /// w = μ_c · 2u (u uniform, so mean μ_c) with its sample standard error, give χ² p-values
    /// of which between 2 and 21 are below 0.05 (Binomial(200, 0.05) puts 0.0009 outside
    /// [2, 21]: a two-sided significance of 0.001); with the weights scaled by 1.05 (H1, seed 22) every
    /// one of 20 trials gives p < 1e-6.
    #[test]
    fn p_values_are_uniform_under_h0_and_tiny_under_h1() {
        let (cells, n) = (40usize, 500usize);
        let mu: Vec<f64> = (0..cells).map(|c| 0.1 + c as f64 * 0.05).collect();
        let sample = |seed: u64, trial: u64, scale: f64| {
            let mut r = rng::stream(seed, rng::tag::TEST, &[trial]);
            let mut v = Vec::with_capacity(cells);
            let mut s = Vec::with_capacity(cells);
            for &m in &mu {
                let (mut s1, mut s2) = (0.0, 0.0);
                for _ in 0..n {
                    let w = scale * m * 2.0 * r.random::<f64>();
                    s1 += w;
                    s2 += w * w;
                }
                let nf = n as f64;
                v.push(s1 / nf);
                s.push(((s2 - s1 * s1 / nf) / (nf * (nf - 1.0))).sqrt());
            }
            (v, s)
        };
        let rays = vec![n as u64; cells];
        let mut below = 0;
        for trial in 0..200 {
            let (v, s) = sample(21, trial, 1.0);
            let t = chi2_vs_prediction(est(&v, &s, &rays), &mu, &Default::default()).unwrap();
            below += usize::from(t.p_value < 0.05);
        }
        assert!((2..=21).contains(&below), "{below} of 200 below 0.05");
        for trial in 0..20 {
            let (v, s) = sample(22, trial, 1.05);
            let t = chi2_vs_prediction(est(&v, &s, &rays), &mu, &Default::default()).unwrap();
            assert!(t.p_value < 1e-6, "H1 trial {trial}: {t}");
        }
    }
}
