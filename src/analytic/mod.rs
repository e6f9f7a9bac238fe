//! Reference BRDF models, independent of the simulator they are compared with.
//!
//! Nothing here imports `trace`, `gonio`, `mesh` or `pipeline`: the models are built from their
//! published formulas (see each file) and from plain facet lists, never from the tracer.
//!
//! Conventions (as in the rest of the crate): directions are unit [`DVec3`]s pointing *away*
//! from the surface in the local frame where the macro normal is +z; `wi` points toward the
//! light, `wo` toward the viewer; the argument order is always `(wi, wo)`. pbrt writes
//! `f(wo, wi)`: every formula ported from pbrt has its arguments swapped into our order, and
//! every model here is reciprocal anyway. `alpha` is the Beckmann α = √⟨|∇h|²⟩ (√2 × the RMS
//! slope per axis), never remapped. BRDF values are in 1/sr, one channel, and 0 when either
//! direction is at or below the horizon. All arithmetic is f64.
//!
//! - [`lambert`] — k_d/π.
//! - [`phong`] — classic and energy-normalised Phong lobes around the mirror direction.
//! - [`blinn`] — Blinn-Phong half-vector lobes (Giesen's exact normalisation and the common
//!   approximation), the Blinn-Phong NDF and its correspondence with Beckmann α.
//! - [`ndf`] — Beckmann and GGX normal distributions, isotropic and anisotropic.
//! - [`smith`] — Smith Λ, G1 and the two G2 forms.
//! - [`microfacet`] — the Torrance-Sparrow / Cook-Torrance model over any [`Distribution`].
//! - [`heitz`] — the random walk on the Smith microsurface (Heitz et al. 2016): multiple
//!   scattering between conductor facets, tabulated per scattering order.
//! - [`measured`] — a microfacet model whose D is a histogram of a facet list and whose Λ is
//!   Smith's integral over the same facets ([`facet_sums`], [`lambda_table`]).
//! - [`quadrature`] — Gauss-Legendre and adaptive Gauss-Kronrod rules.
//! - [`tabulated`] — a simulated table as a BRDF at any pair of directions ([`TableBrdf`],
//!   interpolated between bins and incident directions: a measured BxDF).
//!
//! A model is compared with a gonioreflectometer table through its *bin average*
//! ([`bin_average`]), never its value at a bin centre.

pub mod blinn;
pub mod facet_sums;
pub mod heitz;
pub mod lambda_table;
pub mod lambert;
pub mod measured;
pub mod microfacet;
pub mod ndf;
pub mod oren_nayar;
pub mod phong;
pub mod quadrature;
pub mod smith;
pub mod tabulated;
#[cfg(test)]
mod test_support;

pub use blinn::{
    BlinnNormalization, BlinnPhong, beckmann_alpha_for_phong_exponent, blinn_phong_ndf,
    phong_exponent_for_beckmann,
};
pub use facet_sums::FacetSums;
pub use heitz::SmithWalk;
pub use lambda_table::{LambdaTable, LambdaTableSpec};
pub use lambert::Lambert;
pub use measured::{HistogramSpec, MeasuredBrdf, MeasuredNdf, ThetaSpacing};
pub use microfacet::{Distribution, MicrofacetBrdf, Reflectance};
pub use ndf::{Ndf, NdfKind};
pub use oren_nayar::{OrenNayar, OrenNayarForm};
pub use phong::{Phong, PhongNormalization};
pub use smith::G2Form;
pub use tabulated::TableBrdf;

use crate::table::Binning;
use glam::DVec3;

/// A one-channel BRDF in 1/sr. `eval` is 0 when `wi` or `wo` is at or below the horizon.
pub trait Brdf {
    /// f(wi, wo) in 1/sr for unit directions in the local frame (macro normal +z), `wi` toward
    /// the light and `wo` toward the viewer; 0 when either has z ≤ 0.
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64;
}

/// Any `Fn(wi, wo) -> f64` is a BRDF (handy for tests and ad-hoc models).
impl<F: Fn(DVec3, DVec3) -> f64> Brdf for F {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        self(wi, wo)
    }
}

/// The rule [`bin_average_with`] uses inside a bin. Both integrate in the variables
/// (s = sin²θo, φo), in which the projected measure is uniform (cos θ dω = ds/2 dφ), so both are
/// exact for a constant BRDF. A discontinuous model (the measured NDF's BRDF is piecewise
/// constant in h) converges only as O(1/n): use n well above the number of histogram rings an
/// outgoing bin spans (each θo bin of width Δ spans about Δ/2 of θh at normal incidence).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinRule {
    /// n × n midpoints, error O(1/n²) for smooth f.
    Midpoint(usize),
    /// n × n Gauss-Legendre nodes, exact for f polynomial of degree ≤ 2n − 1 in (s, φ).
    GaussLegendre(usize),
}

impl BinRule {
    /// Nodes on [0, 1] and weights summing to 1.
    fn nodes(self) -> Vec<(f64, f64)> {
        match self {
            BinRule::Midpoint(n) => {
                assert!(n > 0, "a bin rule needs at least one node");
                (0..n)
                    .map(|j| ((j as f64 + 0.5) / n as f64, 1.0 / n as f64))
                    .collect()
            }
            BinRule::GaussLegendre(n) => {
                let (x, w) = quadrature::gauss_legendre(n);
                x.iter()
                    .zip(&w)
                    .map(|(&xi, &wi)| ((xi + 1.0) / 2.0, wi / 2.0))
                    .collect()
            }
        }
    }
}

/// The model's average over outgoing bin `bin` of `binning` for light from `wi`:
/// ∫_bin f(wi, wo) cos θo dωo / Ω⊥, with Ω⊥ = (φ1 − φ0)(sin²θ1 − sin²θ0)/2, by the n × n
/// midpoint rule in (sin²θo, φo). This is the quantity a gonioreflectometer bin estimates.
pub fn bin_average<B: Brdf + ?Sized>(
    model: &B,
    wi: DVec3,
    binning: &Binning,
    bin: usize,
    n: usize,
) -> f64 {
    bin_average_nodes(model, wi, binning, bin, &BinRule::Midpoint(n).nodes())
}

/// [`bin_average`] with a chosen rule.
pub fn bin_average_with<B: Brdf + ?Sized>(
    model: &B,
    wi: DVec3,
    binning: &Binning,
    bin: usize,
    rule: BinRule,
) -> f64 {
    bin_average_nodes(model, wi, binning, bin, &rule.nodes())
}

/// [`bin_average`] for every bin, in bin index order (θ row × phi_bins + φ column).
pub fn bin_averages<B: Brdf + ?Sized>(
    model: &B,
    wi: DVec3,
    binning: &Binning,
    n: usize,
) -> Vec<f64> {
    bin_averages_with(model, wi, binning, BinRule::Midpoint(n))
}

/// [`bin_averages`] with a chosen rule.
pub fn bin_averages_with<B: Brdf + ?Sized>(
    model: &B,
    wi: DVec3,
    binning: &Binning,
    rule: BinRule,
) -> Vec<f64> {
    let nodes = rule.nodes();
    (0..binning.len())
        .map(|b| bin_average_nodes(model, wi, binning, b, &nodes))
        .collect()
}

fn bin_average_nodes<B: Brdf + ?Sized>(
    model: &B,
    wi: DVec3,
    binning: &Binning,
    bin: usize,
    nodes: &[(f64, f64)],
) -> f64 {
    assert!(bin < binning.len(), "bin {bin} out of range");
    let (t0, t1) = binning.theta_edges(bin / binning.phi_bins);
    let (p0, p1) = binning.phi_edges(bin % binning.phi_bins);
    let (s0, s1) = (t0.sin().powi(2), t1.sin().powi(2));
    let mut acc = 0.0;
    for &(u, wu) in nodes {
        let s = s0 + (s1 - s0) * u;
        let (sin_t, cos_t) = (s.sqrt(), (1.0 - s).max(0.0).sqrt());
        let mut row = 0.0;
        for &(v, wv) in nodes {
            let phi = p0 + (p1 - p0) * v;
            let wo = DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
            row += wv * model.eval(wi, wo);
        }
        acc += wu * row;
    }
    acc
}

pub use crate::geometry::direction;

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn bin_average_of_a_constant_is_exact() {
        let b = Binning::new(7, 5);
        let wi = direction(0.4, 1.0);
        for rule in [
            BinRule::Midpoint(1),
            BinRule::Midpoint(3),
            BinRule::GaussLegendre(4),
        ] {
            for bin in 0..b.len() {
                let v = bin_average_with(&|_: DVec3, _: DVec3| 0.7, wi, &b, bin, rule);
                // Only the rounding of a sum of equal terms.
                assert!((v - 0.7).abs() < 1e-15, "{rule:?} bin {bin}: {v}");
            }
        }
    }

    #[test]
    fn bin_average_of_cos_theta_matches_the_closed_form() {
        // ∫_bin cos θ · cos θ dω / Ω⊥ = Δφ (cos³θ0 − cos³θ1)/3 / Ω⊥.
        let b = Binning::new(9, 4);
        let f = |_: DVec3, wo: DVec3| wo.z.max(0.0);
        for ti in 0..b.theta_bins {
            let (t0, t1) = b.theta_edges(ti);
            let want = (PI / 2.0) * (t0.cos().powi(3) - t1.cos().powi(3))
                / 3.0
                / b.projected_solid_angle(ti);
            let bin = ti * b.phi_bins + 1;
            // cos θ = √(1 − s) is smooth in s except at s = 1 (the last row), where the midpoint
            // error is O(n^(-3/2)) instead of O(n^(-2)).
            let mid = bin_average(&f, DVec3::Z, &b, bin, 64);
            assert!(
                (mid - want).abs() < 2e-4 * want,
                "row {ti}: {mid} vs {want}"
            );
            let gl = bin_average_with(&f, DVec3::Z, &b, bin, BinRule::GaussLegendre(16));
            let tol = if ti + 1 == b.theta_bins { 1e-4 } else { 1e-13 };
            assert!((gl - want).abs() < tol * want, "row {ti}: {gl} vs {want}");
        }
    }

    #[test]
    fn bin_averages_weighted_by_projected_solid_angle_sum_to_the_albedo() {
        // Σ_bins avg · Ω⊥ = ∫ f cos θ dω, exactly for a Lambertian model (albedo k_d).
        let b = Binning::new(6, 8);
        let m = Lambert::new(0.6);
        let avg = bin_averages(&m, direction(1.0, 2.0), &b, 2);
        assert_eq!(avg.len(), b.len());
        let albedo: f64 = avg
            .iter()
            .enumerate()
            .map(|(i, v)| v * b.projected_solid_angle(i / b.phi_bins))
            .sum();
        assert!((albedo - 0.6).abs() < 1e-14, "{albedo}");
    }
}
