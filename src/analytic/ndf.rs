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
    /// Beckmann-Spizzichino: the slope distribution of a Gaussian height field, exp(−t²).
    Beckmann,
    /// GGX / Trowbridge-Reitz.
    Ggx,
}

/// A closed-form normal distribution with roughness αx along x and αy along y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ndf {
    /// Beckmann or GGX.
    pub kind: NdfKind,
    /// Beckmann α along the surface's x axis (√2 × RMS slope ∂h/∂x), dimensionless; the
    /// constructors check it with [`Ndf::alphas_usable`], a direct assignment does not.
    pub alpha_x: f64,
    /// Beckmann α along the surface's y axis (√2 × RMS slope ∂h/∂y), dimensionless; checked
    /// like [`Ndf::alpha_x`].
    pub alpha_y: f64,
    /// (cos θ, sin θ) of the angle θ of the `alpha_x` axis from the surface's +x (see
    /// [`Ndf::with_orientation`]); (1, 0) unless rotated.
    axes: (f64, f64),
}

impl Ndf {
    /// A distribution with αx, αy accepted by [`Ndf::alphas_usable`].
    ///
    /// # Panics
    /// When they are not: for α computed from data (a mesh, a run.json) use [`Ndf::try_new`].
    pub fn new(kind: NdfKind, alpha_x: f64, alpha_y: f64) -> Self {
        match Self::try_new(kind, alpha_x, alpha_y) {
            Ok(d) => d,
            Err(why) => panic!("{why}"),
        }
    }

    /// A distribution with αx, αy, or why there is none (see [`Ndf::alphas_usable`]).
    pub fn try_new(kind: NdfKind, alpha_x: f64, alpha_y: f64) -> Result<Self, String> {
        Self::alphas_usable(alpha_x, alpha_y)?;
        Ok(Self {
            kind,
            alpha_x,
            alpha_y,
            axes: (1.0, 0.0),
        })
    }

    /// The same distribution with its axes rotated by `orientation_deg` about the normal:
    /// `alpha_x` then holds along (cos θ, sin θ) and `alpha_y` along (−sin θ, cos θ), as
    /// `surface.orientation_deg` rotates a scene's surface. D, Λ and α(φ) are evaluated on the
    /// direction expressed in those axes.
    pub fn with_orientation(self, orientation_deg: f64) -> Self {
        Self {
            axes: crate::surface::axes(orientation_deg),
            ..self
        }
    }

    /// The angle of the `alpha_x` axis from +x, degrees (0 unless [`Ndf::with_orientation`]).
    pub fn orientation_deg(&self) -> f64 {
        self.axes.1.atan2(self.axes.0).to_degrees()
    }

    /// `w` in the distribution's own axes: (w·u, w·v, w·n).
    #[inline]
    pub(crate) fn local(&self, w: DVec3) -> DVec3 {
        let (c, s) = self.axes;
        if s == 0.0 && c == 1.0 {
            return w;
        }
        DVec3::new(c * w.x + s * w.y, c * w.y - s * w.x, w.z)
    }

    /// Whether αx, αy make a distribution that can be evaluated: both finite and > 0, with
    /// αx·αy a normal f64 (≥ 2.2e-308). D carries 1/(π αx αy): with αx·αy = 0 (an axis of a
    /// flat or one-dimensional surface, where D is a delta function in that slope) or
    /// subnormal (α below about 1.5e-154 on both axes) the normalisation is 1/0 or loses its
    /// precision, and a delta has no value to evaluate at a point. `Err` says which bound
    /// failed, in words.
    pub fn alphas_usable(alpha_x: f64, alpha_y: f64) -> Result<(), String> {
        for (name, a) in [("alpha_x", alpha_x), ("alpha_y", alpha_y)] {
            if !a.is_finite() {
                return Err(format!("{name} = {a} is not finite"));
            }
            if a <= 0.0 {
                return Err(format!(
                    "{name} = {a}: a microfacet distribution needs alpha > 0 (alpha 0 is a flat \
                     surface along that axis, whose distribution of normals is a delta function)"
                ));
            }
        }
        if alpha_x * alpha_y < f64::MIN_POSITIVE {
            return Err(format!(
                "alpha_x * alpha_y = {alpha_x:e} * {alpha_y:e} is below the smallest normal f64 \
                 ({:e}): the normalisation 1/(pi alpha_x alpha_y) would lose its precision or \
                 divide by 0",
                f64::MIN_POSITIVE
            ));
        }
        Ok(())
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

    /// Whether αx = αy exactly (D and Λ then depend on θ only, not on φ, whatever the
    /// orientation).
    pub fn is_isotropic(&self) -> bool {
        self.alpha_x == self.alpha_y
    }

    /// α(φ) = √(cos²φ αx² + sin²φ αy²) in the azimuth of `w` (αx when w is along ±z).
    pub fn alpha_at(&self, w: DVec3) -> f64 {
        let w = self.local(w);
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
        let m = self.local(m);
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
    fn alphas_that_make_no_distribution_are_refused_with_a_reason() {
        // A flat axis (α = 0, measured on a 1- or 2-point mesh), damaged input (negative, NaN,
        // ∞) and a product below the normal range (α ≈ 1e-162 on both axes) have no
        // distribution; each reason names the offending α.
        for (ax, ay, names) in [
            (0.0, 0.3, "alpha_x"),
            (0.021, 0.0, "alpha_y"),
            (-0.1, 0.3, "alpha_x"),
            (0.3, f64::NAN, "alpha_y"),
            (f64::INFINITY, 0.3, "alpha_x"),
            (1e-162, 1e-162, "alpha_x * alpha_y"),
        ] {
            let why = Ndf::try_new(NdfKind::Beckmann, ax, ay).unwrap_err();
            assert!(why.contains(names), "({ax}, {ay}): {why}");
            assert!(Ndf::try_new(NdfKind::Ggx, ax, ay).is_err());
        }
        // Small but normal products still evaluate to finite values.
        let d = Ndf::try_new(NdfKind::Beckmann, 1e-150, 1e-150).unwrap();
        assert!(d.d(direction(0.3, 0.0)).is_finite());
        assert_eq!(Ndf::try_new(NdfKind::Ggx, 0.3, 0.3), Ok(Ndf::ggx(0.3)));
    }

    #[test]
    #[should_panic(expected = "alpha_y = 0")]
    fn new_panics_naming_the_axis_for_a_flat_axis() {
        let _ = Ndf::beckmann_aniso(0.3, 0.0);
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
