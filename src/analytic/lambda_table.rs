//! A cached table of Smith's Λ, for distributions whose Λ is a costly sum (the measured NDF).
//!
//! With P(ω) = cos θ (1 + Λ(ω)) the projected area facing ω, the table stores the excess
//! R = P − cos θ = cos θ Λ at `theta_samples` polar angles on [0, π/2] (both ends included) and
//! `phi_samples` azimuths uniform on [0, 2π) (periodic). It interpolates R linearly in θ and
//! with a periodic Catmull-Rom cubic in φ (linearly with fewer than 4 φ samples), and forms
//! Λ = R/cos θ with the query's exact cos θ. R is bounded and smooth (0 at θ = 0, finite at 90°)
//! where Λ is not (it grows like 1/cos θ), so G1 = cos θ/P stays accurate right down to the
//! horizon. Storing R rather than P removes the interpolation error of cos θ itself (~1e-6 at
//! 1024 samples) and keeps Λ exactly 0 wherever every facet faces ω.
//!
//! The θ samples are uniform in u with θ = π/2 (1 − (1 − u)²): R bends fastest near the
//! horizon (on a scale of α for a smooth surface) and is tiny near the pole for every surface.
//! These three choices are measured improvements over bilinear interpolation of P on a uniform
//! θ grid, at no extra cost: with 1024 × 64 samples the worst error near the horizon falls from
//! 2.3e-4 to 1.3e-5 for Beckmann α = 0.05, and from 2.5e-2 to 2.4e-3 for αx = 0.1, αy = 0.5.
//!
//! Accuracy with the default 1024 × 64: worst relative error of 1 + Λ (= of G1) over
//! θ ≤ 89.99°, against the closed forms (tests below): 2.2e-6 for Beckmann α = 0.3, 1.3e-5 for
//! Beckmann α = 0.05, 7.4e-6 for GGX α = 0.05, 6.6e-7 for α = 1; for the anisotropic αx = 0.1,
//! αy = 0.5, where the φ spacing of 5.6° dominates, 2.4e-3 (1.4e-4 for θ ≤ 80°, 2e-5 for
//! θ ≤ 70°): raise `phi_samples` for strongly anisotropic surfaces. A table of a finite facet set
//! (whose P has a kink wherever ω is perpendicular to a facet) does a little worse: 9.6e-6 for
//! 2¹⁵ Beckmann facets of α = 0.3.

use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, TAU};

/// Resolution of a [`LambdaTable`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LambdaTableSpec {
    /// Polar samples on [0, π/2], ends included, graded toward the horizon (≥ 2).
    pub theta_samples: usize,
    /// Azimuth samples on [0, 2π) (≥ 1; 1 makes the table isotropic, sampled at φ = 0).
    pub phi_samples: usize,
}

impl Default for LambdaTableSpec {
    /// 1024 × 64.
    fn default() -> Self {
        Self {
            theta_samples: 1024,
            phi_samples: 64,
        }
    }
}

/// Tabulated cos θ Λ(θ, φ) = P − cos θ, interpolated linearly in θ and cubically in φ.
#[derive(Debug, Clone, PartialEq)]
pub struct LambdaTable {
    spec: LambdaTableSpec,
    /// R = P − cos θ at (θ_j, φ_k), index j × phi_samples + k; θ_j = theta_of(j/(nθ − 1)).
    excess: Vec<f64>,
}

impl LambdaTable {
    /// Tabulates `projected_area(ω)` = cos θω (1 + Λ(ω)) for upward unit ω.
    pub fn build<F: Fn(DVec3) -> f64>(projected_area: F, spec: LambdaTableSpec) -> Self {
        assert!(
            spec.theta_samples >= 2 && spec.phi_samples >= 1,
            "a Λ table needs ≥ 2 θ samples and ≥ 1 φ sample, got {spec:?}"
        );
        let dp = TAU / spec.phi_samples as f64;
        let mut excess = Vec::with_capacity(spec.theta_samples * spec.phi_samples);
        for j in 0..spec.theta_samples {
            let t = if j + 1 == spec.theta_samples {
                FRAC_PI_2
            } else {
                theta_of(j as f64 / (spec.theta_samples - 1) as f64)
            };
            let (st, ct) = t.sin_cos();
            // cos(π/2) rounds to 6e-17: use an exactly horizontal direction in the last row.
            let ct = if j + 1 == spec.theta_samples { 0.0 } else { ct };
            for k in 0..spec.phi_samples {
                let (sp, cp) = (k as f64 * dp).sin_cos();
                excess.push(projected_area(DVec3::new(st * cp, st * sp, ct)) - ct);
            }
        }
        Self { spec, excess }
    }

    /// The resolution the table was built with.
    pub fn spec(&self) -> LambdaTableSpec {
        self.spec
    }

    /// Interpolated P(ω) for a unit ω (|cos θ| is used, as for the closed-form Λ).
    pub fn projected_area(&self, w: DVec3) -> f64 {
        self.excess(w) + w.z.abs()
    }

    /// Interpolated R(ω) = P(ω) − |cos θω| = |cos θω| Λ(ω).
    fn excess(&self, w: DVec3) -> f64 {
        let (nt, np) = (self.spec.theta_samples, self.spec.phi_samples);
        let rho = (w.x * w.x + w.y * w.y).sqrt();
        let theta = rho.atan2(w.z.abs());
        let u = u_of(theta) * (nt - 1) as f64;
        let j = (u.floor() as usize).min(nt - 2);
        let a = (u - j as f64).clamp(0.0, 1.0);
        let (k0, k1, b) = if np == 1 {
            (0, 0, 0.0)
        } else {
            let mut phi = w.y.atan2(w.x);
            if phi < 0.0 {
                phi += TAU;
            }
            let v = phi / (TAU / np as f64);
            let k = (v.floor() as usize).min(np - 1);
            (k, (k + 1) % np, (v - k as f64).clamp(0.0, 1.0))
        };
        let at = |jj: usize, kk: usize| self.excess[jj * np + kk];
        let row = |jj: usize| {
            if np < 4 {
                return at(jj, k0) * (1.0 - b) + at(jj, k1) * b;
            }
            let (km, k2) = ((k0 + np - 1) % np, (k1 + 1) % np);
            let (p0, p1, p2, p3) = (at(jj, km), at(jj, k0), at(jj, k1), at(jj, k2));
            // Catmull-Rom through p1 (b = 0) and p2 (b = 1).
            p1 + 0.5
                * b
                * (p2 - p0
                    + b * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + b * (3.0 * (p1 - p2) + p3 - p0)))
        };
        row(j) * (1.0 - a) + row(j + 1) * a
    }

    /// Λ(ω) = R(ω)/|cos θω| (≥ 0); +∞ for a horizontal ω.
    pub fn lambda(&self, w: DVec3) -> f64 {
        let z = w.z.abs();
        if z == 0.0 {
            return f64::INFINITY;
        }
        self.excess(w).max(0.0) / z
    }
}

/// Polar angle of the table coordinate u ∈ [0, 1]: θ = π/2 (1 − (1 − u)²). Samples are twice
/// as sparse as uniform ones at the pole, where P ≈ cos θ is smooth for every surface, and
/// become dense toward the horizon, where P bends on a scale of α for a smooth surface.
fn theta_of(u: f64) -> f64 {
    FRAC_PI_2 * (1.0 - (1.0 - u) * (1.0 - u))
}

/// The inverse of [`theta_of`].
fn u_of(theta: f64) -> f64 {
    1.0 - (1.0 - theta / FRAC_PI_2).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;
    use crate::analytic::ndf::Ndf;

    #[test]
    fn table_of_a_closed_form_lambda_interpolates_within_its_stated_accuracy() {
        // P = cos θ (1 + Λ) of the closed forms, tabulated at the default resolution.
        // The tolerances are the documented accuracies with 50–80 % margin.
        for (d, tol) in [
            (Ndf::beckmann(0.3), 4e-6),
            (Ndf::beckmann(0.05), 2e-5),
            (Ndf::ggx(0.05), 1.2e-5),
            (Ndf::beckmann(1.0), 1e-6),
            (Ndf::beckmann_aniso(0.1, 0.5), 4e-3),
        ] {
            // At the horizon P is the limit cos θ Λ → α(φ)/(2√π) (Beckmann), α(φ)/2 (GGX).
            let p = |w: DVec3| {
                if w.z > 0.0 {
                    w.z * (1.0 + d.lambda(w))
                } else if d.kind == crate::analytic::NdfKind::Beckmann {
                    d.alpha_at(w) / (2.0 * std::f64::consts::PI.sqrt())
                } else {
                    d.alpha_at(w) / 2.0
                }
            };
            let t = LambdaTable::build(p, LambdaTableSpec::default());
            let mut worst: f64 = 0.0;
            for i in 0..20000 {
                let th = (89.99f64).to_radians() * ((i as f64 * 0.618_033_988_749_895).fract());
                let w = direction(th, i as f64 * 2.399_963_229_728_653);
                let (a, b) = (1.0 + t.lambda(w), 1.0 + d.lambda(w));
                worst = worst.max((a - b).abs() / b);
            }
            assert!(
                worst < tol,
                "{d:?}: worst relative error of 1 + Λ = {worst:e}"
            );
            assert_eq!(t.lambda(DVec3::Z), 0.0);
            assert_eq!(t.lambda(DVec3::new(0.6, 0.8, 0.0)), f64::INFINITY);
        }
    }
}
