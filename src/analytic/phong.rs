//! Phong's lobe around the mirror direction, plus a Lambertian term.
//!
//! Phong (1975), in the BRDF form of Lewis (1994), "Making shaders more physically plausible":
//! with the mirror direction r = 2(n·wi)n − wi and n = +z,
//!
//!   f(wi, wo) = k_d/π + k_s C (max(0, r·wo))ⁿ,
//!
//! where C = 1 for the classic (raw) lobe and C = (n + 2)/(2π) for the energy-normalised one.
//! With C = (n+2)/(2π) and k_s = 1 the lobe's albedo ∫ f cos θo dωo is exactly 1 at normal
//! incidence (∫ cosⁿθ cos θ dω = 2π/(n+2)) and below 1 at oblique incidence (Lewis 1994: the
//! horizon cuts the lobe, and for a narrow lobe the albedo tends to cos θi); the raw lobe has
//! albedo 2π k_s/(n+2) at normal incidence.
//!
//! r·wo = 2 (n·wi)(n·wo) − wi·wo is symmetric in (wi, wo), so the model is reciprocal; it is
//! evaluated in that symmetric form, which makes f(wi, wo) and f(wo, wi) bit-identical.
//! The lobe is 0 where r·wo ≤ 0 (so n = 0 gives a constant lobe on the half-space r·wo > 0).

use super::Brdf;
use glam::DVec3;
use std::f64::consts::{FRAC_1_PI, PI};

/// Which constant C multiplies the Phong lobe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhongNormalization {
    /// C = 1: the classic k_s (r·wo)ⁿ.
    Raw,
    /// C = (n + 2)/(2π): albedo exactly k_s at normal incidence.
    Energy,
}

/// The Phong BRDF k_d/π + k_s C (r·wo)ⁿ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phong {
    /// Diffuse albedo.
    pub kd: f64,
    /// Specular weight.
    pub ks: f64,
    /// Phong exponent n ≥ 0 (of the lobe around the mirror direction, not of a half-vector
    /// lobe: see [`super::blinn::phong_exponent_for_beckmann`] for the difference).
    pub exponent: f64,
    /// Which constant C multiplies the lobe (see [`Phong::lobe_scale`]).
    pub normalization: PhongNormalization,
}

impl Phong {
    /// The classic, unnormalised lobe k_d/π + k_s (r·wo)ⁿ.
    pub fn raw(kd: f64, ks: f64, exponent: f64) -> Self {
        Self::new(kd, ks, exponent, PhongNormalization::Raw)
    }

    /// The energy-normalised lobe k_d/π + k_s (n+2)/(2π) (r·wo)ⁿ.
    pub fn normalized(kd: f64, ks: f64, exponent: f64) -> Self {
        Self::new(kd, ks, exponent, PhongNormalization::Energy)
    }

    /// k_d/π + k_s C (r·wo)ⁿ with the chosen normalisation.
    ///
    /// # Panics
    /// If `exponent` is negative, infinite or NaN.
    pub fn new(kd: f64, ks: f64, exponent: f64, normalization: PhongNormalization) -> Self {
        assert!(
            exponent >= 0.0 && exponent.is_finite(),
            "Phong exponent must be finite and ≥ 0, got {exponent}"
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
            PhongNormalization::Raw => 1.0,
            PhongNormalization::Energy => (self.exponent + 2.0) / (2.0 * PI),
        }
    }

    /// The specular lobe alone, (max(0, r·wo))ⁿ without k_s or C.
    pub fn lobe(&self, wi: DVec3, wo: DVec3) -> f64 {
        let c = 2.0 * wi.z * wo.z - wi.dot(wo);
        if c <= 0.0 {
            0.0
        } else {
            c.min(1.0).powf(self.exponent)
        }
    }
}

impl Brdf for Phong {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        self.kd * FRAC_1_PI + self.ks * self.lobe_scale() * self.lobe(wi, wo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;
    use crate::analytic::test_support::albedo;

    #[test]
    fn normalized_phong_albedo_is_one_at_normal_incidence_and_at_most_one_elsewhere() {
        // Tolerance: the adaptive integral is converged to 1e-10 absolute; 1e-8 leaves room.
        for n in [0.0, 1.0, 10.0, 100.0, 1000.0] {
            let m = Phong::normalized(0.0, 1.0, n);
            let a0 = albedo(&m, DVec3::Z, 1e-10);
            assert!((a0 - 1.0).abs() < 1e-8, "n={n}: albedo at 0° = {a0}");
            let mut last = a0;
            for t in [20.0f64, 45.0, 70.0, 85.0] {
                let a = albedo(&m, direction(t.to_radians(), 0.5), 1e-10);
                assert!(a <= 1.0 + 1e-8, "n={n}, θi={t}: albedo {a}");
                // The horizon cuts more of the lobe as θi grows.
                assert!(a <= last + 1e-8, "n={n}, θi={t}: albedo {a} > {last}");
                last = a;
            }
        }
    }

    #[test]
    fn raw_phong_albedo_at_normal_incidence_is_2pi_over_n_plus_2() {
        for n in [1.0, 7.0, 50.0] {
            let m = Phong::raw(0.25, 0.5, n);
            let a = albedo(&m, DVec3::Z, 1e-11);
            let want = 0.25 + 0.5 * 2.0 * PI / (n + 2.0);
            assert!((a - want).abs() < 1e-9, "n={n}: {a} vs {want}");
        }
    }

    #[test]
    fn phong_lobe_peaks_at_the_mirror_direction() {
        let m = Phong::normalized(0.0, 1.0, 20.0);
        let wi = direction(0.6, 0.2);
        let r = DVec3::new(-wi.x, -wi.y, wi.z);
        assert!((m.eval(wi, r) - 22.0 / (2.0 * PI)).abs() < 1e-12);
        assert!(m.eval(wi, direction(0.7, 0.2 + PI)) < m.eval(wi, r));
    }
}
