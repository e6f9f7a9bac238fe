//! Test helpers: adaptive integrals over the sphere and hemisphere (tests only).

use super::quadrature::integrate;
use super::{Brdf, Ndf, direction};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, PI};

/// Breakpoints graded geometrically around `c` (c ± 10^(-3.5), …, c ± 1, half-decade steps),
/// kept inside [lo, hi], plus lo, c and hi. Adaptive Gauss-Kronrod can agree with itself on a
/// peak narrower than its node spacing and stop early; graded breakpoints around a peak's known
/// position remove that failure for any width down to ~1e-4.
pub fn graded_around(c: f64, lo: f64, hi: f64) -> Vec<f64> {
    let mut v = vec![lo, c, hi];
    for k in 0..8 {
        let d = 10f64.powf(-3.5 + 0.5 * k as f64);
        v.extend([c - d, c + d]);
    }
    v.retain(|x| (lo..=hi).contains(x));
    v.sort_by(f64::total_cmp);
    v
}

/// ∫ f(ω) dω over θ ∈ [theta_points[0], theta_points[last]] (breakpoints `theta_points`) and all
/// azimuths, with φ = phi_center + ψ, ψ ∈ [−π, π] and ψ breakpoints `psi_points(θ)` plus
/// [`graded_around`] 0 (peaks are expected at ψ = 0). Nested adaptive Gauss-Kronrod; the inner
/// tolerance is 1 % of the outer one per radian.
pub fn integrate_sphere<F, P>(
    f: F,
    theta_points: &[f64],
    psi_points: P,
    phi_center: f64,
    tol: f64,
) -> f64
where
    F: Fn(DVec3) -> f64,
    P: Fn(f64) -> Vec<f64>,
{
    let est = integrate(
        |t| {
            let mut pts = psi_points(t);
            pts.extend(graded_around(0.0, -PI, PI));
            pts.retain(|p| (-PI..=PI).contains(p));
            pts.sort_by(f64::total_cmp);
            let st = t.sin();
            integrate(|psi| f(direction(t, phi_center + psi)), &pts, tol * 1e-2).value * st
        },
        theta_points,
        tol,
    );
    est.value
}

/// Directional albedo ∫ f(wi, wo) cos θo dωo over the upper hemisphere, with breakpoints at the
/// mirror direction of `wi` (where every lobe here peaks).
pub fn albedo<B: Brdf + ?Sized>(model: &B, wi: DVec3, tol: f64) -> f64 {
    let ti = wi.z.clamp(-1.0, 1.0).acos();
    let phi_r = wi.y.atan2(wi.x) + PI;
    let pts = graded_around(ti, 0.0, FRAC_PI_2);
    integrate_sphere(|wo| model.eval(wi, wo) * wo.z, &pts, |_| vec![], phi_r, tol)
}

/// ψ breakpoints (relative to φw) where max(0, w·m) has its kink on the ring of polar angle θm:
/// w·m = 0 where cos ψ = −cot θw cot θm.
pub fn horizon_kinks(w: DVec3) -> impl Fn(f64) -> Vec<f64> {
    let tw = w.z.clamp(-1.0, 1.0).acos();
    let cot_w = tw.cos() / tw.sin();
    move |t: f64| {
        let c = -cot_w * t.cos() / t.sin();
        if (-1.0..=1.0).contains(&c) {
            let p = c.acos();
            vec![-p, p]
        } else {
            vec![]
        }
    }
}

/// Smith's integral ∫ max(0, w·m) D(m) dm / cos θw over the upper hemisphere of m, with
/// breakpoints at `lobe_thetas` (where D changes scale) and at the kinks of max(0, w·m).
pub fn smith_integral<F: Fn(DVec3) -> f64>(d: F, w: DVec3, lobe_thetas: &[f64], tol: f64) -> f64 {
    let tw = w.z.clamp(-1.0, 1.0).acos();
    let mut pts = vec![0.0, FRAC_PI_2, FRAC_PI_2 - tw];
    pts.extend(
        lobe_thetas
            .iter()
            .filter(|t| (0.0..=FRAC_PI_2).contains(*t)),
    );
    pts.sort_by(f64::total_cmp);
    let i = integrate_sphere(
        |m| w.dot(m).max(0.0) * d(m),
        &pts,
        horizon_kinks(w),
        w.y.atan2(w.x),
        tol,
    );
    i / w.z
}

/// The distributions the model tests sweep: Beckmann and GGX at α = 0.05, 0.3, 1, 2, and both
/// anisotropic at (αx, αy) = (0.1, 0.5).
pub fn test_ndfs() -> Vec<Ndf> {
    let mut v = vec![];
    for a in [0.05, 0.3, 1.0, 2.0] {
        v.push(Ndf::beckmann(a));
        v.push(Ndf::ggx(a));
    }
    v.push(Ndf::beckmann_aniso(0.1, 0.5));
    v.push(Ndf::ggx_aniso(0.1, 0.5));
    v
}
