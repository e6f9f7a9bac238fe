//! One-dimensional quadrature: Gauss-Legendre rules and a globally adaptive Gauss-Kronrod
//! (7, 15) integrator with breakpoints, in f64.
//!
//! The adaptive integrator follows QUADPACK's QAG strategy: every interval carries the 15-point
//! Kronrod estimate and the error estimate |K15 − G7|; the interval with the largest error is
//! bisected until the summed error is below the tolerance. Because the *global* error is
//! driven down (not a per-interval share of it), jumps and kinks that are not at breakpoints
//! still converge; putting known kinks in `points` makes it converge much faster. A peak narrower
//! than the node spacing of its initial interval can be missed entirely (K15 and G7 both read
//! ~0 and agree): put peaks in `points`.
//! Nested calls integrate over rectangles (the models' tests do this for solid-angle integrals).

/// Kronrod abscissae on [−1, 1] (the non-negative half, descending; QUADPACK `qk15`). The odd
/// indices 1, 3, 5, 7 are the 7-point Gauss nodes.
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights for [`XGK`].
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// 7-point Gauss weights for XGK[1], XGK[3], XGK[5], XGK[7].
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Most intervals [`integrate`] keeps before it stops refining.
const MAX_INTERVALS: usize = 4000;

/// An integral and an estimate of its absolute error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The integral's estimate (the sum of the intervals' 15-point Kronrod values).
    pub value: f64,
    /// Sum of the per-interval |K15 − G7| estimates (conservative for smooth integrands).
    pub error: f64,
}

/// Nodes and weights of the n-point Gauss-Legendre rule on [−1, 1] (exact for polynomials of
/// degree ≤ 2n − 1). Nodes ascend. Newton iteration on Pₙ from Chebyshev-like starting points;
/// accurate to a few ulps for n up to several hundred.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n > 0, "a Gauss-Legendre rule needs at least one node");
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let nf = n as f64;
    for i in 0..n.div_ceil(2) {
        // The i-th largest root.
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre_and_derivative(n, z);
            dp = d;
            let dz = p / d;
            z -= dz;
            if dz.abs() <= 1e-16 * z.abs().max(1.0) {
                break;
            }
        }
        let (_, d) = legendre_and_derivative(n, z);
        if d.is_finite() {
            dp = d;
        }
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        x[n - 1 - i] = z;
        x[i] = -z;
        w[n - 1 - i] = wi;
        w[i] = wi;
    }
    if n % 2 == 1 {
        x[n / 2] = 0.0;
    }
    (x, w)
}

/// Pₙ(z) and Pₙ'(z) by the three-term recurrence.
fn legendre_and_derivative(n: usize, z: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, z);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let nf = n as f64;
    (p1, nf * (z * p1 - p0) / (z * z - 1.0))
}

/// ∫ₐᵇ f by the n-point Gauss-Legendre rule.
pub fn gauss_legendre_integrate<F: Fn(f64) -> f64>(f: F, a: f64, b: f64, n: usize) -> f64 {
    let (x, w) = gauss_legendre(n);
    let (c, h) = ((a + b) / 2.0, (b - a) / 2.0);
    x.iter()
        .zip(&w)
        .map(|(&xi, &wi)| wi * f(c + h * xi))
        .sum::<f64>()
        * h
}

/// Kronrod (15) value and |K15 − G7| on [a, b]. An error below the rounding level of the sum
/// (50 ulps of ∫|f|) is reported as 0: refining cannot reduce it.
fn gk15<F: Fn(f64) -> f64>(f: &F, a: f64, b: f64) -> (f64, f64) {
    let (c, h) = ((a + b) / 2.0, (b - a) / 2.0);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    let mut kabs = WGK[7] * fc.abs();
    for j in 0..7 {
        let d = h * XGK[j];
        let (f0, f1) = (f(c - d), f(c + d));
        k += WGK[j] * (f0 + f1);
        kabs += WGK[j] * (f0.abs() + f1.abs());
        if j % 2 == 1 {
            g += WG[j / 2] * (f0 + f1);
        }
    }
    let err = ((k - g) * h).abs();
    let floor = 50.0 * f64::EPSILON * (kabs * h).abs();
    (k * h, if err <= floor { 0.0 } else { err })
}

/// ∫ f from the first to the last of `points` (ascending breakpoints), refined until the
/// estimated absolute error is ≤ `tol` or 4000 intervals are in use.
/// Check [`Estimate::error`] when it matters.
pub fn integrate<F: Fn(f64) -> f64>(f: F, points: &[f64], tol: f64) -> Estimate {
    assert!(points.len() >= 2, "integrate needs at least two points");
    assert!(
        points.windows(2).all(|p| p[0] <= p[1]),
        "breakpoints must ascend"
    );
    // (a, b, value, error)
    let mut ivs: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(64);
    for p in points.windows(2) {
        if p[1] > p[0] {
            let (v, e) = gk15(&f, p[0], p[1]);
            ivs.push((p[0], p[1], v, e));
        }
    }
    loop {
        let total: f64 = ivs.iter().map(|iv| iv.3).sum();
        if total <= tol || ivs.len() >= MAX_INTERVALS {
            break;
        }
        let (worst, _) =
            ivs.iter().enumerate().fold(
                (0, -1.0),
                |(bi, be), (i, iv)| {
                    if iv.3 > be { (i, iv.3) } else { (bi, be) }
                },
            );
        let (a, b, _, _) = ivs[worst];
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            // Cannot be split in f64: accept it as it is.
            ivs[worst].3 = 0.0;
            continue;
        }
        let (v0, e0) = gk15(&f, a, m);
        let (v1, e1) = gk15(&f, m, b);
        ivs[worst] = (a, m, v0, e0);
        ivs.push((m, b, v1, e1));
    }
    Estimate {
        value: ivs.iter().map(|iv| iv.2).sum(),
        error: ivs.iter().map(|iv| iv.3).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫₋₁¹ xᵏ dx.
    fn moment(k: i32) -> f64 {
        if k % 2 == 1 {
            0.0
        } else {
            2.0 / (k + 1) as f64
        }
    }

    #[test]
    fn gauss_legendre_is_exact_to_degree_2n_minus_1() {
        for n in [1usize, 2, 5, 16, 64] {
            let (x, w) = gauss_legendre(n);
            assert!(x.windows(2).all(|p| p[0] < p[1]));
            for k in 0..(2 * n as i32) {
                let q: f64 = x.iter().zip(&w).map(|(&xi, &wi)| wi * xi.powi(k)).sum();
                assert!((q - moment(k)).abs() < 1e-13, "n={n} k={k}: {q}");
            }
        }
    }

    #[test]
    fn kronrod_constants_are_exact_to_degree_22_and_contain_gauss_7() {
        // The Gauss nodes inside XGK agree with an independently computed 7-point rule.
        let (x7, w7) = gauss_legendre(7);
        for j in 0..4 {
            assert!((XGK[2 * j + 1] - x7[6 - j]).abs() < 1e-15);
            assert!((WG[j] - w7[6 - j]).abs() < 1e-15);
        }
        for k in 0..=22 {
            let (v, _) = gk15(&|x: f64| x.powi(k), -1.0, 1.0);
            assert!((v - moment(k)).abs() < 1e-14, "k={k}: {v}");
        }
    }

    #[test]
    fn adaptive_integration_resolves_peaks_and_jumps() {
        // A narrow Gaussian: ∫₋₁¹ exp(−x²/ε²) = ε√π erf(1/ε).
        let eps = 1e-3;
        let want = eps * std::f64::consts::PI.sqrt() * libm::erf(1.0 / eps);
        let got = integrate(|x| (-(x * x) / (eps * eps)).exp(), &[-1.0, 0.0, 0.3], 1e-13);
        let tail = eps * std::f64::consts::PI.sqrt() / 2.0 * libm::erfc(0.3 / eps);
        assert!((got.value - (want - tail)).abs() < 1e-12, "{got:?}");
        // A jump at an irrational point without a breakpoint.
        let j = std::f64::consts::FRAC_1_SQRT_2;
        let got = integrate(|x| if x < j { 1.0 } else { 3.0 }, &[0.0, 1.0], 1e-10);
        assert!((got.value - (j + 3.0 * (1.0 - j))).abs() < 1e-9, "{got:?}");
    }
}
