//! Blinn-Phong: a lobe in the half vector h = (wi + wo)/|wi + wo|, plus a Lambertian term;
//! the Blinn-Phong normal distribution; and its correspondence with Beckmann α.
//!
//! BRDF (Blinn 1977, normalised as in Giesen 2009, "The Blinn-Phong normalization zoo"):
//!
//!   f(wi, wo) = k_d/π + k_s C (n·h)ⁿ.
//!
//! - Exact: C = (n + 2)(n + 4) / (8π (2^(−n/2) + n)). This is what Giesen's constant
//!   normalises: the *BRDF's albedo at normal incidence*, ∫ C (n·h)ⁿ cos θo dωo = 1 for wi = n
//!   (there θh = θo/2; the integral is 8π (n + 2^(−n/2)) / ((n+2)(n+4))). It does *not* make
//!   ∫ C cosⁿθh cos θh dωh = 1; that is the NDF normalisation (n + 2)/(2π) of
//!   [`blinn_phong_ndf`].
//! - Approximate: C = (n + 8)/(8π), the common approximation (Akenine-Möller et al., Real-Time
//!   Rendering); 7.5 % above the exact constant at n = 10, exact in the limit n → ∞.
//!
//! Reciprocal: h is symmetric in (wi, wo), and wi + wo = wo + wi bit for bit.

use super::Brdf;
use glam::DVec3;
use std::f64::consts::{FRAC_1_PI, PI};

/// Which constant C multiplies the Blinn-Phong lobe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlinnNormalization {
    /// Giesen's exact (n+2)(n+4)/(8π(2^(−n/2)+n)): albedo k_s at normal incidence.
    Exact,
    /// The common approximation (n+8)/(8π).
    Approximate,
}

/// The Blinn-Phong BRDF k_d/π + k_s C (n·h)ⁿ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlinnPhong {
    /// Diffuse albedo.
    pub kd: f64,
    /// Specular weight.
    pub ks: f64,
    /// Exponent n ≥ 0 of cos θh.
    pub exponent: f64,
    /// Which constant C multiplies the lobe (see [`BlinnPhong::lobe_scale`]).
    pub normalization: BlinnNormalization,
}

impl BlinnPhong {
    /// Giesen's exact normalisation (albedo k_s at normal incidence).
    pub fn exact(kd: f64, ks: f64, exponent: f64) -> Self {
        Self::new(kd, ks, exponent, BlinnNormalization::Exact)
    }

    /// The approximate normalisation (n + 8)/(8π).
    pub fn approximate(kd: f64, ks: f64, exponent: f64) -> Self {
        Self::new(kd, ks, exponent, BlinnNormalization::Approximate)
    }

    /// k_d/π + k_s C (n·h)ⁿ with the chosen normalisation.
    ///
    /// # Panics
    /// If `exponent` is negative, infinite or NaN.
    pub fn new(kd: f64, ks: f64, exponent: f64, normalization: BlinnNormalization) -> Self {
        assert!(
            exponent >= 0.0 && exponent.is_finite(),
            "Blinn-Phong exponent must be finite and ≥ 0, got {exponent}"
        );
        Self {
            kd,
            ks,
            exponent,
            normalization,
        }
    }

    /// The constant C in front of the lobe.
    pub fn lobe_scale(&self) -> f64 {
        match self.normalization {
            BlinnNormalization::Exact => blinn_phong_exact_normalization(self.exponent),
            BlinnNormalization::Approximate => blinn_phong_approx_normalization(self.exponent),
        }
    }
}

impl Brdf for BlinnPhong {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let h = (wi + wo).normalize();
        self.kd * FRAC_1_PI + self.ks * self.lobe_scale() * h.z.clamp(0.0, 1.0).powf(self.exponent)
    }
}

/// Giesen's (2009) exact Blinn-Phong BRDF normalisation (n+2)(n+4)/(8π(2^(−n/2)+n)): with it,
/// ∫ C (n·h)ⁿ cos θo dωo = 1 at normal incidence.
pub fn blinn_phong_exact_normalization(n: f64) -> f64 {
    (n + 2.0) * (n + 4.0) / (8.0 * PI * ((-n / 2.0).exp2() + n))
}

/// The common approximation (n + 8)/(8π) of [`blinn_phong_exact_normalization`].
pub fn blinn_phong_approx_normalization(n: f64) -> f64 {
    (n + 8.0) / (8.0 * PI)
}

/// The Blinn-Phong normal distribution D(m) = (n + 2)/(2π) cosⁿθm for m·n > 0, else 0
/// (Blinn 1977; Walter et al. 2007), normalised so that ∫ D(m) cos θm dm = 1.
pub fn blinn_phong_ndf(exponent: f64, m: DVec3) -> f64 {
    if m.z <= 0.0 {
        return 0.0;
    }
    (exponent + 2.0) / (2.0 * PI) * m.z.min(1.0).powf(exponent)
}

/// The Blinn-Phong NDF exponent that matches Beckmann α: n = 2/α² − 2 (Walter et al. 2007,
/// "Microfacet models for refraction through rough surfaces", section on the Phong
/// distribution: αp = 2 αb⁻² − 2).
///
/// It matches *normal distributions* ([`blinn_phong_ndf`] against Beckmann D; the peaks agree
/// exactly: (n+2)/(2π) = 1/(πα²)), so it is the exponent of a half-vector lobe. A Phong lobe
/// around the mirror direction is about four times narrower in exponent (r·wo ≈ cos 2θh near the
/// peak at normal incidence), so it is *not* the exponent for [`super::phong::Phong`].
/// n ≥ 0 needs α ≤ 1; for α > 1 the value is negative (in (−2, 0)) and has no lobe meaning.
pub fn phong_exponent_for_beckmann(alpha: f64) -> f64 {
    2.0 / (alpha * alpha) - 2.0
}

/// The inverse of [`phong_exponent_for_beckmann`]: α = √(2/(n + 2)), for n > −2.
pub fn beckmann_alpha_for_phong_exponent(n: f64) -> f64 {
    (2.0 / (n + 2.0)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;
    use crate::analytic::ndf::Ndf;
    use crate::analytic::test_support::{albedo, integrate_sphere};
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn giesen_normalisation_gives_unit_albedo_at_normal_incidence() {
        // What Giesen's constant normalises: the BRDF's albedo for wi = n (k_d = 0, k_s = 1).
        // Adaptive integral converged to 1e-10 absolute; tolerance 1e-8.
        for n in [0.0, 1.0, 10.0, 100.0, 1000.0] {
            let m = BlinnPhong::exact(0.0, 1.0, n);
            let a = albedo(&m, DVec3::Z, 1e-10);
            assert!((a - 1.0).abs() < 1e-8, "n={n}: albedo {a}");
        }
    }

    #[test]
    fn approximate_normalisation_is_seven_and_a_half_percent_high_at_n_10() {
        let r = blinn_phong_approx_normalization(10.0) / blinn_phong_exact_normalization(10.0);
        assert!((r - 1.074_77).abs() < 1e-4, "{r}");
        // So its albedo at normal incidence is that ratio.
        let a = albedo(&BlinnPhong::approximate(0.0, 1.0, 10.0), DVec3::Z, 1e-10);
        assert!((a - r).abs() < 1e-8, "{a} vs {r}");
        // And the two constants converge for large n.
        let r = blinn_phong_approx_normalization(1e6) / blinn_phong_exact_normalization(1e6);
        assert!((r - 1.0).abs() < 1e-5, "{r}");
    }

    #[test]
    fn blinn_phong_ndf_is_normalised_over_projected_area_and_giesens_constant_is_not() {
        for n in [0.0, 3.0, 40.0, 500.0] {
            let proj = |m: DVec3| blinn_phong_ndf(n, m) * m.z;
            let i = integrate_sphere(proj, &[0.0, FRAC_PI_2], |_| vec![], 0.0, 1e-11);
            assert!((i - 1.0).abs() < 1e-9, "n={n}: ∫ D cos = {i}");
            // Giesen's C in place of (n+2)/(2π) gives C·2π/(n+2) = (n+4)/(4(2^(−n/2)+n)),
            // which is 1 only at n = 0 and tends to 1/4 (the half-vector Jacobian 1/(4 wo·h)).
            let g = blinn_phong_exact_normalization(n) * 2.0 * PI / (n + 2.0);
            let gi = integrate_sphere(
                |m| blinn_phong_exact_normalization(n) * m.z.powf(n) * m.z,
                &[0.0, FRAC_PI_2],
                |_| vec![],
                0.0,
                1e-11,
            );
            assert!((gi - g).abs() < 1e-9, "n={n}: {gi} vs {g}");
        }
        let g40 = blinn_phong_exact_normalization(40.0) * 2.0 * PI / 42.0;
        assert!(
            (g40 - 44.0 / (4.0 * (40.0 + 2f64.powi(-20)))).abs() < 1e-14,
            "{g40}"
        );
    }

    #[test]
    fn phong_beckmann_correspondence_values_inverse_and_matching_peaks() {
        assert_eq!(phong_exponent_for_beckmann(1.0), 0.0);
        assert!((phong_exponent_for_beckmann(0.5) - 6.0).abs() < 1e-12);
        assert!((phong_exponent_for_beckmann(0.1) - 198.0).abs() < 1e-10);
        assert!((phong_exponent_for_beckmann(2f64.sqrt()) + 1.0).abs() < 1e-12);
        for alpha in [0.01, 0.05, 0.3, 0.9, 1.0] {
            let n = phong_exponent_for_beckmann(alpha);
            let back = beckmann_alpha_for_phong_exponent(n);
            assert!(
                (back - alpha).abs() < 1e-12 * alpha.max(1.0),
                "{alpha} -> {n} -> {back}"
            );
            // The distributions agree at their peak, 1/(πα²).
            let db = Ndf::beckmann(alpha).d(DVec3::Z);
            let dp = blinn_phong_ndf(n, DVec3::Z);
            assert!((db - dp).abs() < 1e-12 * db, "α={alpha}: {db} vs {dp}");
            // And, for small α, nearby: at θm = α/2 they differ by O(α²) relatively.
            if alpha <= 0.05 {
                let m = direction(alpha / 2.0, 0.3);
                let (b, p) = (Ndf::beckmann(alpha).d(m), blinn_phong_ndf(n, m));
                assert!((b / p - 1.0).abs() < 2.0 * alpha * alpha, "{b} vs {p}");
            }
        }
    }
}
