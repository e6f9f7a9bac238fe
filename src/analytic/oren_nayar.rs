//! Oren and Nayar's rough diffuse reflector (1994, "Generalization of Lambert's reflectance
//! model", SIGGRAPH '94): a surface of V-cavities of Lambertian facets whose slope angles are
//! Gaussian with standard deviation σ (radians), with masking, shadowing and interreflection.
//!
//! With α = max(θi, θo), β = min(θi, θo) (Oren–Nayar's angles, not the Beckmann roughness) and
//! c = cos(φo − φi):
//!
//! - **Qualitative** model: f = ρ/π (A + B max(0, c) sin α tan β), A = 1 − 0.5 σ²/(σ² + 0.33),
//!   B = 0.45 σ²/(σ² + 0.09).
//! - **Full** model, direct plus one interreflection, f = f1 + f2:
//!   C1 = 1 − 0.5 σ²/(σ² + 0.33); C2 = 0.45 σ²/(σ² + 0.09) sin α for c ≥ 0, else
//!   0.45 σ²/(σ² + 0.09)(sin α − (2β/π)³); C3 = 0.125 σ²/(σ² + 0.09)(4αβ/π²)²;
//!   f1 = ρ/π [C1 + c C2 tan β + (1 − |c|) C3 tan((α + β)/2)];
//!   f2 = 0.17 ρ²/π σ²/(σ² + 0.13) [1 − c (2β/π)²].
//!
//! Both are Lambert's ρ/π at σ = 0.
//!
//! **σ from a surface.** Oren–Nayar's facets tilt in one plane per cavity, with the slope
//! angle θ Gaussian of variance σ². A Gaussian heightfield of Beckmann α has slopes ∂h/∂x,
//! ∂h/∂y each of variance α²/2, so the slope in one plane has standard deviation α/√2 and its
//! angle σ = atan(α/√2) ([`sigma_from_alpha`]). From a mesh, the facets' own polar angles θm
//! (projected-area weighted) give σ = √(⟨θm²⟩/2) ([`sigma_from_facets`]): θm² is the sum of two
//! such one-plane angles' squares for small slopes.

use super::Brdf;
use glam::DVec3;
use std::f64::consts::{FRAC_1_PI, PI};

/// Which Oren–Nayar form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrenNayarForm {
    /// The full model: direct term with C1, C2, C3 and the interreflection term f2.
    Full,
    /// The qualitative model (A, B), without interreflection.
    Qualitative,
}

/// f(wi, wo) of Oren–Nayar with facet albedo ρ and slope-angle deviation σ (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrenNayar {
    /// Facet albedo ρ.
    pub rho: f64,
    /// Standard deviation of the facet slope angle, radians.
    pub sigma: f64,
    /// Full or qualitative.
    pub form: OrenNayarForm,
}

impl OrenNayar {
    /// The model of `form` with albedo `rho` and deviation `sigma` (radians).
    pub fn new(rho: f64, sigma: f64, form: OrenNayarForm) -> Self {
        Self { rho, sigma, form }
    }
}

/// σ = atan(α/√2) for a Gaussian surface of Beckmann roughness α (see the module notes).
pub fn sigma_from_alpha(alpha: f64) -> f64 {
    (alpha * std::f64::consts::FRAC_1_SQRT_2).atan()
}

/// σ = √(⟨θm²⟩/2) over facets (unit normal, weight): the projected-area-weighted mean of the
/// squared polar angle of the normals (see the module notes). 0 for no weight.
pub fn sigma_from_facets(facets: &[(DVec3, f64)]) -> f64 {
    let (mut s, mut w) = (0.0, 0.0);
    for &(n, a) in facets {
        if a > 0.0 && n.is_finite() {
            let t = n.x.hypot(n.y).atan2(n.z);
            s += a * t * t;
            w += a;
        }
    }
    if w > 0.0 { (s / w / 2.0).sqrt() } else { 0.0 }
}

impl Brdf for OrenNayar {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let ti = wi.x.hypot(wi.y).atan2(wi.z);
        let to = wo.x.hypot(wo.y).atan2(wo.z);
        let (a, b) = (ti.max(to), ti.min(to));
        // cos(φo − φi) from the directions' horizontal parts (1 along the normal: no azimuth).
        let (ri, ro) = (wi.x.hypot(wi.y), wo.x.hypot(wo.y));
        let c = if ri > 0.0 && ro > 0.0 {
            ((wi.x * wo.x + wi.y * wo.y) / (ri * ro)).clamp(-1.0, 1.0)
        } else {
            1.0
        };
        let s2 = self.sigma * self.sigma;
        let rho = self.rho;
        match self.form {
            OrenNayarForm::Qualitative => {
                let ka = 1.0 - 0.5 * s2 / (s2 + 0.33);
                let kb = 0.45 * s2 / (s2 + 0.09);
                rho * FRAC_1_PI * (ka + kb * c.max(0.0) * a.sin() * b.tan())
            }
            OrenNayarForm::Full => {
                let c1 = 1.0 - 0.5 * s2 / (s2 + 0.33);
                let k = 0.45 * s2 / (s2 + 0.09);
                let c2 = if c >= 0.0 {
                    k * a.sin()
                } else {
                    k * (a.sin() - (2.0 * b / PI).powi(3))
                };
                let c3 = 0.125 * s2 / (s2 + 0.09) * (4.0 * a * b / (PI * PI)).powi(2);
                let f1 = rho
                    * FRAC_1_PI
                    * (c1 + c * c2 * b.tan() + (1.0 - c.abs()) * c3 * ((a + b) / 2.0).tan());
                let f2 = 0.17 * rho * rho * FRAC_1_PI * s2 / (s2 + 0.13)
                    * (1.0 - c * (2.0 * b / PI).powi(2));
                f1 + f2
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;

    #[test]
    fn at_sigma_zero_both_forms_are_lambert() {
        for form in [OrenNayarForm::Full, OrenNayarForm::Qualitative] {
            let m = OrenNayar::new(0.7, 0.0, form);
            for (ti, to, p) in [(0.3, 1.2, 2.0), (1.4, 0.1, 0.0), (0.0, 0.0, 0.0)] {
                let f = m.eval(direction(ti, 0.0), direction(to, p));
                assert!((f - 0.7 / PI).abs() < 1e-15, "{form:?}: {f}");
            }
            assert_eq!(m.eval(direction(0.3, 0.0), DVec3::new(0.0, 0.6, -0.8)), 0.0);
        }
    }

    #[test]
    fn the_forms_match_hand_evaluations_and_are_reciprocal() {
        // θi = 60°, θo = 30°, φo − φi = 0, σ = 0.5, ρ = 0.9, by hand from the formulas:
        let (s2, a, b) = (0.25f64, PI / 3.0, PI / 6.0);
        let c1 = 1.0 - 0.5 * s2 / (s2 + 0.33);
        let k = 0.45 * s2 / (s2 + 0.09);
        let full = 0.9 / PI * (c1 + k * a.sin() * b.tan())
            + 0.17 * 0.81 / PI * s2 / (s2 + 0.13) * (1.0 - (2.0 * b / PI).powi(2));
        let qual = 0.9 / PI * (c1 + k * a.sin() * b.tan());
        let (wi, wo) = (direction(a, 0.0), direction(b, 0.0));
        let f = OrenNayar::new(0.9, 0.5, OrenNayarForm::Full);
        let q = OrenNayar::new(0.9, 0.5, OrenNayarForm::Qualitative);
        assert!((f.eval(wi, wo) - full).abs() < 1e-14);
        assert!((q.eval(wi, wo) - qual).abs() < 1e-14);
        // Both are symmetric in (wi, wo), at any azimuth.
        for p in [0.0, 1.0, 2.5, PI] {
            let (x, y) = (direction(1.1, 0.4), direction(0.35, 0.4 + p));
            for m in [f, q] {
                assert!((m.eval(x, y) - m.eval(y, x)).abs() < 1e-14);
            }
        }
        // Rough surfaces backscatter: toward the light above the mirror side.
        let back = f.eval(direction(1.0, 0.0), direction(1.0, 0.0));
        let fwd = f.eval(direction(1.0, 0.0), direction(1.0, PI));
        assert!(back > 1.5 * fwd, "{back} {fwd}");
    }

    #[test]
    fn sigma_maps_from_alpha_and_from_facets_alike_for_small_slopes() {
        // 40 000 facets with Gaussian slopes of α = 0.1 (seeded): σ from either route agrees
        // to the small-angle approximation (θ ≈ tan θ, 0.3 %) and to sampling (σ² to √(2/N),
        // so σ to 0.4 %; the bound is 2 %).
        use rand::RngExt;
        let alpha: f64 = 0.1;
        let mut r = crate::rng::stream(3, crate::rng::tag::TEST, &[17]);
        let mut normal = || {
            let (u1, u2): (f64, f64) = (1.0 - r.random::<f64>(), r.random());
            (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
        };
        let facets: Vec<(DVec3, f64)> = (0..40_000)
            .map(|_| {
                let (sx, sy) = (
                    normal() * alpha / 2f64.sqrt(),
                    normal() * alpha / 2f64.sqrt(),
                );
                (DVec3::new(-sx, -sy, 1.0).normalize(), 1.0)
            })
            .collect();
        let from_facets = sigma_from_facets(&facets);
        let from_alpha = sigma_from_alpha(alpha);
        assert!(
            (from_facets / from_alpha - 1.0).abs() < 0.02,
            "{from_facets} {from_alpha}"
        );
        assert_eq!(sigma_from_facets(&[]), 0.0);
    }
}
