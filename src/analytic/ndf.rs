//! Beckmann and GGX (Trowbridge-Reitz) normal distributions, isotropic and anisotropic.
//!
//! For a unit facet normal m with m·n > 0 (n = +z), writing
//! t² = tan²θm (cos²φm/αx² + sin²φm/αy²) = (mx²/αx² + my²/αy²)/mz²
//! (Heitz 2014, "Understanding the masking-shadowing function in microfacet-based BRDFs",
//! JCGT 3(2), anisotropic forms; Walter et al. 2007 for the isotropic ones):
//!
//! - Beckmann: D(m) = exp(−t²) / (π αx αy cos⁴θm),
//! - GGX:      D(m) = 1 / (π αx αy cos⁴θm (1 + t²)²) = 1 / (π αx αy (mx²/αx² + my²/αy² + mz²)²),
//!
//! and D = 0 for m·n ≤ 0. Both satisfy ∫ D(m) (m·n) dm = 1 over the hemisphere. For αx = αy = α
//! they reduce to the isotropic forms with t² = tan²θm/α² and π α² in the denominator. (Note the
//! prefactor: the anisotropic forms have π αx αy, not π α².)
//!
//! α is the Beckmann α = √⟨|∇h|²⟩ of the surface (√2 × RMS slope per axis), and the same number
//! is used as GGX's α; nothing is remapped. Smith's Λ for these distributions is in
//! [`super::smith`].

use glam::DVec3;
use std::f64::consts::PI;

/// Which closed-form distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NdfKind {
    Beckmann,
    /// GGX / Trowbridge-Reitz.
    Ggx,
}

/// A closed-form normal distribution with roughness αx along x and αy along y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ndf {
    pub kind: NdfKind,
    pub alpha_x: f64,
    pub alpha_y: f64,
}

impl Ndf {
    /// A distribution with αx, αy > 0 (finite).
    pub fn new(kind: NdfKind, alpha_x: f64, alpha_y: f64) -> Self {
        assert!(
            alpha_x > 0.0 && alpha_y > 0.0 && alpha_x.is_finite() && alpha_y.is_finite(),
            "alpha must be finite and > 0, got ({alpha_x}, {alpha_y})"
        );
        Self {
            kind,
            alpha_x,
            alpha_y,
        }
    }

    /// Isotropic Beckmann with α.
    pub fn beckmann(alpha: f64) -> Self {
        Self::new(NdfKind::Beckmann, alpha, alpha)
    }

    /// Anisotropic Beckmann with αx, αy.
    pub fn beckmann_aniso(alpha_x: f64, alpha_y: f64) -> Self {
        Self::new(NdfKind::Beckmann, alpha_x, alpha_y)
    }

    /// Isotropic GGX with α.
    pub fn ggx(alpha: f64) -> Self {
        Self::new(NdfKind::Ggx, alpha, alpha)
    }

    /// Anisotropic GGX with αx, αy.
    pub fn ggx_aniso(alpha_x: f64, alpha_y: f64) -> Self {
        Self::new(NdfKind::Ggx, alpha_x, alpha_y)
    }

    pub fn is_isotropic(&self) -> bool {
        self.alpha_x == self.alpha_y
    }

    /// α(φ) = √(cos²φ αx² + sin²φ αy²) in the azimuth of `w` (αx when w is along ±z).
    pub fn alpha_at(&self, w: DVec3) -> f64 {
        let r2 = w.x * w.x + w.y * w.y;
        if r2 == 0.0 {
            return self.alpha_x;
        }
        ((w.x * w.x * self.alpha_x * self.alpha_x + w.y * w.y * self.alpha_y * self.alpha_y) / r2)
            .sqrt()
    }

    /// D(m) in 1/sr for a unit facet normal m; 0 for m·n ≤ 0.
    pub fn d(&self, m: DVec3) -> f64 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let sx = m.x / ax;
        let sy = m.y / ay;
        let z2 = m.z * m.z;
        match self.kind {
            NdfKind::Beckmann => {
                let num = (-(sx * sx + sy * sy) / z2).exp();
                if num == 0.0 {
                    // Far in the tail (also avoids 0/0 when cos⁴θm underflows).
                    return 0.0;
                }
                num / (PI * ax * ay * z2 * z2)
            }
            NdfKind::Ggx => {
                let q = sx * sx + sy * sy + z2;
                1.0 / (PI * ax * ay * q * q)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;
    use crate::analytic::test_support::integrate_sphere;
    use std::f64::consts::FRAC_PI_2;

    /// ∫ D(m) cos θm dm over the hemisphere, with a θ breakpoint at the lobe's width.
    fn projected_integral(d: &Ndf) -> f64 {
        let (lo, hi) = (d.alpha_x.min(d.alpha_y), d.alpha_x.max(d.alpha_y));
        let mut pts = vec![
            0.0,
            lo.atan() / 4.0,
            lo.atan(),
            hi.atan(),
            (3.0 * hi).atan(),
            FRAC_PI_2,
        ];
        pts.sort_by(f64::total_cmp);
        integrate_sphere(
            |m| d.d(m) * m.z,
            &pts,
            |_| vec![-FRAC_PI_2, FRAC_PI_2],
            0.0,
            1e-11,
        )
    }

    #[test]
    fn every_ndf_integrates_to_one_over_projected_area() {
        // Nested adaptive Gauss-Kronrod converged to 1e-11 absolute; tolerance 1e-9 leaves room
        // for the inner integrals' errors.
        for alpha in [0.05, 0.3, 1.0, 2.0] {
            for d in [Ndf::beckmann(alpha), Ndf::ggx(alpha)] {
                let i = projected_integral(&d);
                assert!((i - 1.0).abs() < 1e-9, "{d:?}: {i}");
            }
        }
        for d in [Ndf::beckmann_aniso(0.1, 0.5), Ndf::ggx_aniso(0.1, 0.5)] {
            let i = projected_integral(&d);
            assert!((i - 1.0).abs() < 1e-9, "{d:?}: {i}");
        }
    }

    #[test]
    fn ndfs_have_their_closed_form_peaks_vanish_below_the_horizon_and_reduce_to_isotropic() {
        for alpha in [0.05, 0.3, 1.0] {
            let want = 1.0 / (PI * alpha * alpha);
            assert!((Ndf::beckmann(alpha).d(DVec3::Z) - want).abs() < 1e-12 * want);
            assert!((Ndf::ggx(alpha).d(DVec3::Z) - want).abs() < 1e-12 * want);
        }
        for d in [Ndf::beckmann_aniso(0.1, 0.5), Ndf::ggx_aniso(0.1, 0.5)] {
            assert_eq!(d.d(DVec3::new(0.6, 0.0, -0.8)), 0.0);
            assert_eq!(d.d(DVec3::new(0.0, 1.0, 0.0)), 0.0);
            // Anisotropy: a normal tilted along x (the smooth axis) is rarer than along y.
            let (mx, my) = (direction(0.2, 0.0), direction(0.2, FRAC_PI_2));
            assert!(d.d(mx) < d.d(my));
        }
        // The Beckmann tail underflows to 0 without NaN right down to the horizon.
        for z in [1e-3, 1e-30, 1e-160, 1e-300] {
            let m = DVec3::new((1.0f64 - z * z).sqrt(), 0.0, z);
            assert_eq!(Ndf::beckmann(0.3).d(m), 0.0);
            assert!(Ndf::ggx(0.3).d(m).is_finite());
        }
        // Isotropic closed forms with tan²θm/α² and π α².
        let (alpha, t) = (0.4f64, 0.7f64);
        let m = direction(t, 1.1);
        let aniso = Ndf::beckmann_aniso(alpha, alpha).d(m);
        let iso =
            (-(t.tan().powi(2)) / (alpha * alpha)).exp() / (PI * alpha * alpha * t.cos().powi(4));
        assert!((aniso - iso).abs() < 1e-13 * iso);
        let ggx = 1.0
            / (PI
                * alpha
                * alpha
                * t.cos().powi(4)
                * (1.0 + t.tan().powi(2) / (alpha * alpha)).powi(2));
        assert!((Ndf::ggx(alpha).d(m) - ggx).abs() < 1e-13 * ggx);
    }
}
