//! The Torrance-Sparrow / Cook-Torrance microfacet BRDF over any normal distribution with a
//! Smith Λ, and the visible normal distribution.
//!
//! With h = (wi + wo)/|wi + wo| (Walter et al. 2007; pbrt-v4
//! `DielectricBxDF`/`ConductorBxDF::f(wo, wi)`, arguments swapped into our (wi, wo) order):
//!
//!   f(wi, wo) = F(wi·h) D(h) G2(wi, wo, h) / (4 cos θi cos θo),
//!
//! 0 when wi or wo is at or below the horizon. G2 is [`G2Form::Separable`] or
//! [`G2Form::HeightCorrelated`]; F is a constant or one channel of a [`Fresnel`] model. The
//! formula is symmetric in (wi, wo) (wi·h = wo·h), so the model is reciprocal.
//!
//! Visible normals (Heitz 2014): D_ω(m) = G1(ω, m) max(0, ω·m) D(m) / cos θω, a
//! probability density over m (∫ D_ω dm = 1, which is Smith's integral for Λ).

use super::Brdf;
use super::ndf::Ndf;
use super::smith::{G2Form, g1_from_lambda};
use crate::fresnel::Fresnel;
use crate::fresnel::{conductor, schlick};
use glam::DVec3;

/// A microfacet normal distribution together with its Smith Λ: what the microfacet model needs.
/// Implemented by the closed forms ([`Ndf`]) and by the facet-histogram
/// [`super::measured::MeasuredNdf`].
pub trait Distribution {
    /// D(m) in 1/sr for a unit facet normal m, with ∫ D(m) cos θm dm = 1; 0 for m·n ≤ 0.
    fn d(&self, m: DVec3) -> f64;

    /// Smith Λ(ω) ≥ 0: 0 at normal incidence, +∞ for a horizontal ω.
    fn lambda(&self, w: DVec3) -> f64;

    /// G1(ω, m) = χ⁺(ω·m)/(1 + Λ(ω)).
    fn g1(&self, w: DVec3, m: DVec3) -> f64 {
        g1_from_lambda(self.lambda(w), w.dot(m))
    }

    /// G2(wi, wo, m) in the chosen form.
    fn g2(&self, form: G2Form, wi: DVec3, wo: DVec3, m: DVec3) -> f64 {
        let (ci, co) = (wi.dot(m), wo.dot(m));
        if ci <= 0.0 || co <= 0.0 {
            return 0.0;
        }
        form.g2(self.lambda(wi), self.lambda(wo), ci, co)
    }

    /// The visible normal density D_ω(m) = G1(ω, m) max(0, ω·m) D(m)/cos θω (0 for cos θω ≤ 0).
    fn d_visible(&self, w: DVec3, m: DVec3) -> f64 {
        let c = w.dot(m);
        if w.z <= 0.0 || c <= 0.0 {
            return 0.0;
        }
        let d = self.d(m);
        if d == 0.0 {
            return 0.0;
        }
        self.g1(w, m) * c * d / w.z
    }
}

impl Distribution for Ndf {
    fn d(&self, m: DVec3) -> f64 {
        Ndf::d(self, m)
    }
    fn lambda(&self, w: DVec3) -> f64 {
        Ndf::lambda(self, w)
    }
}

/// The facet reflectance F(wi·h) of a microfacet model: one channel.
#[derive(Debug, Clone, PartialEq)]
pub enum Reflectance {
    /// The same reflectance at every angle (1: a perfect mirror facet).
    Constant(f64),
    /// Channel `channel` of a scene Fresnel model (`Fresnel::None` is a constant per channel).
    Fresnel {
        /// The scene's Fresnel model, evaluated at the facet cosine wi·h.
        model: Fresnel,
        /// Index of the channel (wavelength band) of `model` used; build through
        /// [`Reflectance::from_fresnel`] to have it checked.
        channel: usize,
    },
}

impl Reflectance {
    /// Channel `channel` of `model`; panics if the model has no such channel.
    pub fn from_fresnel(model: &Fresnel, channel: usize) -> Self {
        let n = match model {
            Fresnel::None { reflectance } => reflectance.len(),
            Fresnel::Schlick { f0 } => f0.len(),
            Fresnel::Conductor { eta, k, .. } => eta.len().min(k.len()),
        };
        assert!(
            channel < n,
            "Fresnel model has {n} channels, channel {channel} requested"
        );
        Reflectance::Fresnel {
            model: model.clone(),
            channel,
        }
    }

    /// F at the facet cosine `cos_i` = wi·m (the same formulas the tracer uses, from
    /// [`crate::fresnel`]).
    pub fn eval(&self, cos_i: f64) -> f64 {
        match self {
            Reflectance::Constant(r) => *r,
            Reflectance::Fresnel { model, channel } => match model {
                Fresnel::None { reflectance } => reflectance[*channel],
                Fresnel::Schlick { f0 } => schlick(cos_i, f0[*channel]),
                Fresnel::Conductor { eta, k, .. } => conductor(cos_i, eta[*channel], k[*channel]),
            },
        }
    }
}

/// f(wi, wo) = F(wi·h) D(h) G2(wi, wo, h) / (4 cos θi cos θo).
#[derive(Debug, Clone, PartialEq)]
pub struct MicrofacetBrdf<D = Ndf> {
    /// The facet normal distribution D(h) (1/sr) and its Smith Λ.
    pub distribution: D,
    /// How masking and shadowing combine: separable (Mitsuba) or height-correlated (pbrt-v4).
    pub g2: G2Form,
    /// The facet reflectance F(wi·h), one channel.
    pub reflectance: Reflectance,
}

impl<D: Distribution> MicrofacetBrdf<D> {
    /// Perfectly reflecting facets (F = 1).
    pub fn new(distribution: D, g2: G2Form) -> Self {
        Self {
            distribution,
            g2,
            reflectance: Reflectance::Constant(1.0),
        }
    }

    /// The same model with channel `channel` of a Fresnel model.
    pub fn with_fresnel(self, model: &Fresnel, channel: usize) -> Self {
        Self {
            reflectance: Reflectance::from_fresnel(model, channel),
            ..self
        }
    }

    /// The same model with a constant facet reflectance.
    pub fn with_reflectance(self, r: f64) -> Self {
        Self {
            reflectance: Reflectance::Constant(r),
            ..self
        }
    }
}

impl<D: Distribution> Brdf for MicrofacetBrdf<D> {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let s = wi + wo;
        let len = s.length();
        if len == 0.0 {
            return 0.0;
        }
        let h = s / len;
        let d = self.distribution.d(h);
        if d == 0.0 {
            return 0.0;
        }
        let g = self.distribution.g2(self.g2, wi, wo, h);
        if g == 0.0 {
            return 0.0;
        }
        self.reflectance.eval(wi.dot(h)) * d * g / (4.0 * wi.z * wo.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;
    use crate::analytic::test_support::{
        albedo, graded_around, horizon_kinks, integrate_sphere, test_ndfs,
    };
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn weak_white_furnace_over_the_full_sphere_of_wi() {
        // ∫ G1(wo, h) D(h) / (4 |cos θo|) dwi = 1, h = normalize(wi + wo), wi over the whole
        // sphere. Breakpoints: the mirror direction (θi = θo, φi = φo + π) where D(h) peaks, and
        // θi = π − θo where h crosses the horizon (GGX's D jumps to 0 there). Converged to
        // 1e-9; tolerance 1e-7.
        for d in test_ndfs() {
            for to in [0.0f64, 30.0, 60.0, 80.0] {
                for po in [0.0, 1.0] {
                    let wo = direction(to.to_radians(), po);
                    let f = |wi: DVec3| {
                        let s = wi + wo;
                        let l = s.length();
                        if l == 0.0 {
                            return 0.0;
                        }
                        let h = s / l;
                        d.g1(wo, h) * d.d(h) / (4.0 * wo.z.abs())
                    };
                    let tr = to.to_radians();
                    let mut pts = graded_around(tr, 0.0, PI);
                    pts.push(PI - tr);
                    pts.sort_by(f64::total_cmp);
                    let i = integrate_sphere(f, &pts, |_| vec![], po + PI, 1e-9);
                    assert!((i - 1.0).abs() < 1e-7, "{d:?} θo={to} φo={po}: {i}");
                }
            }
        }
    }

    #[test]
    fn visible_normals_integrate_to_one() {
        for d in test_ndfs() {
            for t in [0.0f64, 45.0, 85.0] {
                let w = direction(t.to_radians(), 0.4);
                let a = d.alpha_x.max(d.alpha_y);
                let mut pts = vec![0.0, a.atan() / 3.0, a.atan(), (3.0 * a).atan(), FRAC_PI_2];
                pts.push(FRAC_PI_2 - t.to_radians());
                pts.sort_by(f64::total_cmp);
                let i = integrate_sphere(|m| d.d_visible(w, m), &pts, horizon_kinks(w), 0.4, 1e-10);
                assert!((i - 1.0).abs() < 1e-7, "{d:?} θ={t}: {i}");
            }
        }
    }

    #[test]
    fn microfacet_brdf_has_its_closed_form_at_normal_incidence() {
        // wi = wo = n: h = n, Λ = 0, G2 = 1: f = F D(n) / 4 = F / (4 π αx αy).
        for form in [G2Form::Separable, G2Form::HeightCorrelated] {
            let m = MicrofacetBrdf::new(Ndf::ggx_aniso(0.2, 0.3), form).with_reflectance(0.5);
            let want = 0.5 / (4.0 * PI * 0.2 * 0.3);
            assert!((m.eval(DVec3::Z, DVec3::Z) - want).abs() < 1e-12 * want);
            assert_eq!(m.eval(DVec3::Z, DVec3::new(0.6, 0.0, -0.8)), 0.0);
            assert_eq!(m.eval(DVec3::X, DVec3::Z), 0.0);
        }
    }

    #[test]
    fn fresnel_channels_scale_the_brdf_by_the_facet_reflectance() {
        let base = MicrofacetBrdf::new(Ndf::beckmann(0.3), G2Form::HeightCorrelated);
        let (wi, wo) = (direction(1.0, 0.0), direction(0.5, 2.5));
        let h = (wi + wo).normalize();
        let c = wi.dot(h);
        let f1 = base.eval(wi, wo);
        let none = Fresnel::None {
            reflectance: vec![0.2, 0.9],
        };
        assert!((base.clone().with_fresnel(&none, 1).eval(wi, wo) - 0.9 * f1).abs() < 1e-15);
        let sch = Fresnel::Schlick { f0: vec![0.04] };
        let want = schlick(c, 0.04) * f1;
        assert!((base.clone().with_fresnel(&sch, 0).eval(wi, wo) - want).abs() < 1e-14 * want);
        let gold = Fresnel::Conductor {
            preset: None,
            eta: vec![0.143119, 0.374957, 1.44248],
            k: vec![3.98316, 2.38572, 1.60322],
        };
        for ch in 0..3 {
            let want = conductor(
                c,
                [0.143119, 0.374957, 1.44248][ch],
                [3.98316, 2.38572, 1.60322][ch],
            ) * f1;
            let got = base.clone().with_fresnel(&gold, ch).eval(wi, wo);
            assert!((got - want).abs() < 1e-14 * want, "channel {ch}");
        }
    }

    #[test]
    #[should_panic(expected = "channel 3 requested")]
    fn asking_for_a_missing_fresnel_channel_panics() {
        let _ = Reflectance::from_fresnel(&Fresnel::Schlick { f0: vec![0.04; 3] }, 3);
    }

    #[test]
    fn single_scattering_albedo_is_below_one_and_loses_more_when_rough() {
        // Smith single scattering drops the energy of multiply-scattered paths: albedo ≤ 1,
        // near 1 for smooth surfaces at normal incidence (1 − albedo = masking loss only),
        // and falling with α. Integral converged to 1e-9.
        for form in [G2Form::Separable, G2Form::HeightCorrelated] {
            for t in [0.0f64, 45.0, 75.0] {
                let wi = direction(t.to_radians(), 0.3);
                let mut last = 1.0;
                for a in [0.05, 0.3, 1.0] {
                    let m = MicrofacetBrdf::new(Ndf::beckmann(a), form);
                    let alb = albedo(&m, wi, 1e-9);
                    assert!(alb <= last + 1e-8, "{form:?} θi={t} α={a}: {alb} > {last}");
                    assert!(alb > 0.3, "{form:?} θi={t} α={a}: {alb}");
                    last = alb;
                }
            }
            let alb = albedo(
                &MicrofacetBrdf::new(Ndf::beckmann(0.05), form),
                DVec3::Z,
                1e-10,
            );
            assert!((alb - 1.0).abs() < 2e-3, "{form:?}: {alb}");
        }
    }
}
