//! Smith masking: Λ for Beckmann and GGX, G1 and the two G2 forms (Heitz 2014, "Understanding
//! the masking-shadowing function in microfacet-based BRDFs", JCGT 3(2)).
//!
//! For a direction ω at polar angle θ and azimuth φ, with α(φ) = √(cos²φ αx² + sin²φ αy²)
//! (isotropic: α) and a = 1/(α(φ) tan θ):
//!
//! - Beckmann: Λ(ω) = (erf(a) − 1)/2 + exp(−a²)/(2a√π). Evaluated as
//!   (exp(−a²)/(a√π) − erfc(a))/2 with libm's f64 erfc, which keeps full relative accuracy in
//!   the tail a ≫ 1 where erf(a) − 1 would cancel.
//! - GGX: Λ(ω) = (√(1 + α(φ)² tan²θ) − 1)/2, evaluated as
//!   x/(2(√(1 + x) + 1)) with x = α² tan²θ to avoid cancellation near normal incidence.
//!
//! In components, α(φ)² tan²θ = (ωx² αx² + ωy² αy²)/ωz². Λ = 0 at θ = 0, and Λ = +∞ for a
//! horizontal direction (ωz = 0): then G1 = 1/(1 + ∞) = 0 with no NaN. (pbrt-v4's
//! `Lambda` returns 0 when tan²θ is infinite, which makes G1 = 1 at exactly 90°; we do not.)
//! Λ depends on |cos θ|, as in pbrt; the models only evaluate it for upper-hemisphere
//! directions.
//!
//! - G1(ω, m) = χ⁺(ω·m) / (1 + Λ(ω)).
//! - G2, [`G2Form::Separable`]: G1(wi, m) G1(wo, m) (Mitsuba's `smith_g1(wi)·smith_g1(wo)`).
//! - G2, [`G2Form::HeightCorrelated`]: χ⁺(wi·m) χ⁺(wo·m) / (1 + Λ(wi) + Λ(wo)) (pbrt-v4
//!   `TrowbridgeReitzDistribution::G(wo, wi)`; symmetric, so pbrt's (wo, wi) order is moot).
//!
//! Since (1 + Λi)(1 + Λo) ≥ 1 + Λi + Λo, the separable form is never larger than the
//! height-correlated one; they agree when either direction is normal.

use super::ndf::{Ndf, NdfKind};
use glam::DVec3;
use std::f64::consts::PI;

/// How G2 combines the masking of wi and wo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum G2Form {
    /// G1(wi) G1(wo), uncorrelated masking and shadowing (Mitsuba).
    Separable,
    /// 1/(1 + Λ(wi) + Λ(wo)), height-correlated (pbrt-v4; Heitz 2014).
    HeightCorrelated,
}

impl G2Form {
    /// G2 from Λ(wi), Λ(wo) and the facet cosines wi·m, wo·m (χ⁺ is taken of these).
    /// Infinite Λ give 0.
    pub fn g2(self, lambda_i: f64, lambda_o: f64, cos_im: f64, cos_om: f64) -> f64 {
        if cos_im <= 0.0 || cos_om <= 0.0 {
            return 0.0;
        }
        match self {
            G2Form::Separable => 1.0 / ((1.0 + lambda_i) * (1.0 + lambda_o)),
            G2Form::HeightCorrelated => 1.0 / (1.0 + lambda_i + lambda_o),
        }
    }
}

/// G1 = χ⁺(ω·m)/(1 + Λ(ω)); 0 for Λ = +∞.
pub fn g1_from_lambda(lambda: f64, cos_wm: f64) -> f64 {
    if cos_wm <= 0.0 {
        0.0
    } else {
        1.0 / (1.0 + lambda)
    }
}

/// Beckmann Λ as a function of a = 1/(α tan θ) ≥ 0: (erf(a) − 1)/2 + exp(−a²)/(2a√π).
/// a = 0 (grazing) gives +∞, a = +∞ (normal incidence) gives 0.
pub fn lambda_beckmann(a: f64) -> f64 {
    if a.is_nan() {
        return f64::NAN;
    }
    if a <= 0.0 {
        return f64::INFINITY;
    }
    if a == f64::INFINITY {
        return 0.0;
    }
    // Both terms underflow together for a ≳ 27, giving 0.
    ((-a * a).exp() / (a * PI.sqrt()) - libm::erfc(a)).max(0.0) / 2.0
}

/// GGX Λ as a function of x = α² tan²θ ≥ 0: (√(1 + x) − 1)/2.
pub fn lambda_ggx(alpha2_tan2: f64) -> f64 {
    let x = alpha2_tan2;
    if x == f64::INFINITY {
        return f64::INFINITY;
    }
    x / (2.0 * ((1.0 + x).sqrt() + 1.0))
}

impl Ndf {
    /// Smith Λ(ω) for this distribution (see the module notes); ω need not be upper (|cos θ| is
    /// used). 0 along ±z, +∞ for a horizontal ω.
    pub fn lambda(&self, w: DVec3) -> f64 {
        let z = w.z.abs();
        let w = self.local(w);
        // α(φ)² sin²θ for a unit ω.
        let r2 = w.x * w.x * self.alpha_x * self.alpha_x + w.y * w.y * self.alpha_y * self.alpha_y;
        if r2 == 0.0 {
            return 0.0;
        }
        if z == 0.0 {
            return f64::INFINITY;
        }
        match self.kind {
            NdfKind::Beckmann => lambda_beckmann(z / r2.sqrt()),
            NdfKind::Ggx => lambda_ggx(r2 / (z * z)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;
    use crate::analytic::test_support::{smith_integral, test_ndfs};
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn lambda_is_zero_at_normal_incidence_finite_to_89_99_deg_and_g1_vanishes_at_90_deg() {
        for d in test_ndfs() {
            assert_eq!(d.lambda(DVec3::Z), 0.0, "{d:?}");
            for phi in [0.0, 0.9, FRAC_PI_2, 4.0] {
                let mut last = 0.0;
                for i in 1..=8999 {
                    let t = (i as f64 * 0.01).to_radians();
                    let l = d.lambda(direction(t, phi));
                    assert!(l.is_finite() && l >= 0.0, "{d:?} θ={t}: Λ={l}");
                    assert!(l >= last, "{d:?}: Λ not monotone at θ={t}");
                    last = l;
                }
                assert!(last > 1.0, "{d:?}: Λ(89.99°) = {last}");
                // Exactly horizontal: Λ = ∞ and G1 = 0 even for a facet tilted toward ω.
                let w = DVec3::new(phi.cos(), phi.sin(), 0.0);
                let m = (w + DVec3::Z).normalize();
                assert_eq!(d.lambda(w), f64::INFINITY);
                assert_eq!(g1_from_lambda(d.lambda(w), w.dot(m)), 0.0);
                for form in [G2Form::Separable, G2Form::HeightCorrelated] {
                    let g = form.g2(d.lambda(w), d.lambda(DVec3::Z), w.dot(m), m.z);
                    assert_eq!(g, 0.0);
                }
            }
        }
    }

    #[test]
    fn lambda_matches_a_quadrature_of_smiths_integral() {
        // 1 + Λ(ω) = ∫ max(0, ω·m) D(m) dm / cos θω. The quadrature converges to ~1e-11
        // absolute in the integral; the brief asks 1e-4, we hold 1e-7 relative to 1 + Λ (the
        // division by cos θω at 89° amplifies the quadrature error ~60×).
        for d in test_ndfs() {
            let (lo, hi) = (d.alpha_x.min(d.alpha_y), d.alpha_x.max(d.alpha_y));
            let lobe = [lo.atan() / 3.0, lo.atan(), hi.atan(), (3.0 * hi).atan()];
            for t in [10.0f64, 30.0, 50.0, 70.0, 80.0, 85.0, 89.0] {
                for phi in [0.0, 0.7, FRAC_PI_2] {
                    let w = direction(t.to_radians(), phi);
                    let want = smith_integral(|m| d.d(m), w, &lobe, 1e-12);
                    let got = 1.0 + d.lambda(w);
                    assert!(
                        (got - want).abs() < 1e-7 * want,
                        "{d:?} θ={t} φ={phi}: 1+Λ = {got}, integral {want}"
                    );
                    if d.is_isotropic() {
                        break;
                    }
                }
            }
        }
    }

    #[test]
    fn beckmann_lambda_keeps_its_relative_accuracy_in_the_tail() {
        // Λ = exp(−a²)/(2a√π) Σ_{k≥1} (−1)^(k+1) (2k−1)!!/(2a²)^k for a ≫ 1 (from the
        // asymptotic series of erfc; 12 terms are far below 1e-10 for a ≥ 8). The closed form
        // subtracts two nearly equal terms there; erfc keeps the difference to ~2a² ulps.
        for a in [8.0f64, 12.0, 20.0] {
            let (mut term, mut sum) = (1.0, 0.0);
            for k in 1..=12 {
                term *= -((2 * k - 1) as f64) / (2.0 * a * a);
                sum -= term;
            }
            let series = (-a * a).exp() / (2.0 * a * PI.sqrt()) * sum;
            let l = lambda_beckmann(a);
            assert!(
                (l - series).abs() < 1e-10 * series,
                "a={a}: {l} vs {series}"
            );
        }
        assert_eq!(lambda_beckmann(40.0), 0.0);
        assert_eq!(lambda_beckmann(0.0), f64::INFINITY);
        // Small a: Λ ≈ exp(−a²)/(2a√π) − 1/2 + a/√π.
        let a = 1e-6;
        let approx = 1.0 / (2.0 * a * PI.sqrt()) - 0.5 + a / PI.sqrt();
        assert!((lambda_beckmann(a) - approx).abs() < 1e-9 * approx);
    }

    #[test]
    fn separable_g2_never_exceeds_height_correlated_and_both_agree_at_normal_incidence() {
        let d = Ndf::beckmann(0.5);
        for ti in [0.0f64, 20.0, 60.0, 85.0] {
            for to in [0.0f64, 40.0, 80.0] {
                let (wi, wo) = (
                    direction(ti.to_radians(), 0.0),
                    direction(to.to_radians(), 2.0),
                );
                let (li, lo) = (d.lambda(wi), d.lambda(wo));
                let s = G2Form::Separable.g2(li, lo, 1.0, 1.0);
                let h = G2Form::HeightCorrelated.g2(li, lo, 1.0, 1.0);
                assert!(s <= h && h <= 1.0, "{ti} {to}: {s} {h}");
                if ti == 0.0 || to == 0.0 {
                    assert!((s - h).abs() < 1e-15);
                }
            }
        }
        assert_eq!(G2Form::HeightCorrelated.g2(0.0, 0.0, -0.1, 1.0), 0.0);
        assert_eq!(G2Form::Separable.g2(0.0, 0.0, 1.0, 0.0), 0.0);
    }
}
