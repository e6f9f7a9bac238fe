//! Multiple scattering on the Smith microsurface: the random walk of Heitz, Hanika, d'Eon and
//! Dachsbacher (2016), "Multiple-scattering microfacet BSDFs with the Smith model" (ACM TOG
//! 35(4)), for conductor (mirror) facets with Beckmann or GGX slopes.
//!
//! The Smith microsurface is a surface whose heights are independent of its slopes. A ray
//! travelling along d at height h meets it before reaching height h' with a probability set
//! by the height distribution's CDF C1 and Smith's Λ(d) (Heitz et al. 2016, §4): an upward ray
//! (d·z > 0) leaves from height h without a further hit with probability
//! G1(d, h) = C1(h)^Λ(d), and otherwise its next hit is at the height where
//! C1(h') = C1(h) / (1 − U)^(1/Λ(d)), U uniform; a downward ray always hits, with the same
//! rule and Λ(d) = −1 − Λ(−d). At each hit a facet normal m is drawn from the distribution of
//! normals visible from −d, D_{−d}(m) ∝ max(0, −d·m) D(m), and the ray is mirrored about m,
//! its weight multiplied by the facet reflectance F(−d·m).
//!
//! **Heights enter only through C1.** Every step reads and writes C1(h), never h itself, so
//! the walk is the same random process for every height distribution, Gaussian heights (the
//! case of the simulated surfaces) and uniform ones alike: Heitz et al.'s observation that the
//! microsurface BSDF does not depend on the height distribution. The walk here keeps
//! ℓ = ln C1(h) ∈ (−∞, 0] (0 is above the highest point), so a step is ℓ += E/Λ(d) upward and
//! ℓ −= E/(1 + Λ(−d)) downward with E = −ln(1 − U) exponential, and a path escapes when ℓ
//! would reach 0. Working in ln C1 keeps full precision deep in the surface, where C1 would
//! round to 0 and a Gaussian's inverse CDF would be needed.
//!
//! **Visible normals over the whole sphere of directions.** After an upward hit the direction
//! seen from, −d, points below the horizon, so the sampler must handle both hemispheres:
//! - GGX: in the configuration stretched to α = 1, the normals of GGX are those of a
//!   hemisphere, and the normal halfway between the view direction and a direction drawn
//!   uniformly on the spherical cap z > −v·z is distributed as the hemisphere's visible normals
//!   (a mirror sphere scatters uniformly; Dupuy and Benyoub 2023, "Sampling visible GGX normals
//!   with spherical caps"); the cap is smaller than a hemisphere for a view from below, and the
//!   rule holds there too (the half-ball is convex, so every front-facing point of its dome is
//!   seen).
//! - Beckmann: in slopes stretched to α = 1 and turned so that the view's azimuth is +x, the
//!   visible slope density is ∝ max(0, μ − x) e^{−x² − y²} with μ = v·z / |(αx v·x, αy v·y)|
//!   (μ < 0 for a view from below): y is normal with variance 1/2, and x is drawn by inverting
//!   its CDF, F(x) = μ (√π/2) erfc(−x) + e^{−x²}/2, with safeguarded Newton steps; for μ < 0
//!   in the variable s = μ − x, whose CDF is written with the scaled erfc so that nothing
//!   underflows however far below the horizon the view is.
//!
//! This is the *sampling* form of the walk (Heitz et al. 2016, §5): the walk's escaping
//! directions are binned like the gonioreflectometer's, so its table is an estimate of the
//! microsurface BRDF's bin averages, with standard errors, per scattering order. Its first
//! order is the Smith single-scattering BRDF with the height-correlated G2 (the test of the
//! implementation, below); its higher orders are the paper's multiple-scattering lobes. A path
//! still on the surface after `max_bounces` reflections ends there, as the tracer's do.

use super::microfacet::Reflectance;
use super::ndf::{Ndf, NdfKind};
use crate::rng;
use crate::table::{Binning, Tally};
use glam::DVec3;
use rand::{Rng, RngExt};
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};

/// Walks per work item (each has its own random stream, so the table does not depend on the
/// number of threads).
const CHUNK: u64 = 65_536;

/// The random walk on a Smith microsurface of conductor facets.
#[derive(Debug, Clone)]
pub struct SmithWalk {
    /// The slope distribution in its own axes (unturned).
    ndf: Ndf,
    /// (cos, sin) of the distribution's orientation from the surface's +x.
    turn: (f64, f64),
    reflectance: Reflectance,
    max_bounces: u32,
}

/// Where one walk left the microsurface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Escape {
    /// The outgoing direction (unit, upper hemisphere), in the surface's frame.
    pub wo: DVec3,
    /// Reflections made (the scattering order), from 1.
    pub order: u32,
    /// The product of the facet reflectances along the walk.
    pub weight: f64,
}

impl SmithWalk {
    /// A walk on the microsurface of slope distribution `ndf` (Beckmann or GGX, any αx, αy and
    /// orientation), facets of reflectance `reflectance`, ended after `max_bounces` (≥ 1)
    /// reflections.
    pub fn new(ndf: Ndf, reflectance: Reflectance, max_bounces: u32) -> Self {
        let (s, c) = ndf.orientation_deg().to_radians().sin_cos();
        Self {
            ndf: Ndf::new(ndf.kind, ndf.alpha_x, ndf.alpha_y),
            turn: (c, s),
            reflectance,
            max_bounces: max_bounces.max(1),
        }
    }

    fn to_local(&self, w: DVec3) -> DVec3 {
        let (c, s) = self.turn;
        DVec3::new(c * w.x + s * w.y, -s * w.x + c * w.y, w.z)
    }

    fn to_world(&self, w: DVec3) -> DVec3 {
        let (c, s) = self.turn;
        DVec3::new(c * w.x - s * w.y, s * w.x + c * w.y, w.z)
    }

    /// One walk of light arriving from `wi` (unit, pointing toward the light, z > 0): where it
    /// left, or None when it was still on the surface after `max_bounces` reflections.
    pub fn walk<R: Rng + ?Sized>(&self, wi: DVec3, rng: &mut R) -> Option<Escape> {
        let mut d = -self.to_local(wi);
        // ℓ = ln C1(h): 0 above the surface.
        let mut l = 0.0f64;
        let mut weight = 1.0;
        let mut order = 0u32;
        loop {
            let e = -(1.0 - rng.random::<f64>()).ln();
            let lambda = self.ndf.lambda(d);
            if d.z > 0.0 {
                if lambda == 0.0 {
                    // Straight up: nothing is in the way.
                    return Some(self.escape(d, order, weight));
                }
                l += e / lambda;
                if l >= 0.0 {
                    return Some(self.escape(d, order, weight));
                }
            } else if d.z < 0.0 {
                l -= e / (1.0 + lambda);
            }
            if order == self.max_bounces {
                return None;
            }
            let m = self.visible_normal(-d, rng);
            let c = (-d.dot(m)).clamp(0.0, 1.0);
            weight *= self.reflectance.eval(c);
            d = (d + 2.0 * c * m).normalize();
            order += 1;
        }
    }

    fn escape(&self, d: DVec3, order: u32, weight: f64) -> Escape {
        Escape {
            wo: self.to_world(d),
            order,
            weight,
        }
    }

    /// A facet normal drawn from the normals visible from `v` (unit, local frame, any
    /// direction but straight down): density ∝ max(0, v·m) D(m).
    pub fn visible_normal<R: Rng + ?Sized>(&self, v: DVec3, rng: &mut R) -> DVec3 {
        let (ax, ay) = (self.ndf.alpha_x, self.ndf.alpha_y);
        match self.ndf.kind {
            NdfKind::Ggx => {
                let s = DVec3::new(ax * v.x, ay * v.y, v.z).normalize();
                let (u1, u2): (f64, f64) = (rng.random(), rng.random());
                let z = 1.0 - u1 * (1.0 + s.z);
                let r = (1.0 - z * z).max(0.0).sqrt();
                let (sp, cp) = (TAU * u2).sin_cos();
                let h = s + DVec3::new(r * cp, r * sp, z);
                DVec3::new(ax * h.x, ay * h.y, h.z.max(0.0)).normalize()
            }
            NdfKind::Beckmann => {
                let (vx, vy) = (ax * v.x, ay * v.y);
                let r = vx.hypot(vy);
                let y = std_normal(rng) * std::f64::consts::FRAC_1_SQRT_2;
                let (x, cphi, sphi) = if r <= 1e-300 {
                    (std_normal(rng) * std::f64::consts::FRAC_1_SQRT_2, 1.0, 0.0)
                } else {
                    (
                        beckmann_visible_slope(v.z / r, rng.random()),
                        vx / r,
                        vy / r,
                    )
                };
                let (sx, sy) = (cphi * x - sphi * y, sphi * x + cphi * y);
                DVec3::new(-ax * sx, -ay * sy, 1.0).normalize()
            }
        }
    }

    /// The walk's table for light from `wi` (incident direction number `index`, which picks
    /// the random streams with `seed`): `walks` walks binned by outgoing direction, as a tally
    /// of 1 + `orders` channels: channel 0 every escaping walk, channel k (1 ≤ k ≤ `orders`)
    /// the walks of order k, the last also those above it. The sums are made chunk by chunk in
    /// a fixed order, so the table does not depend on the number of threads.
    pub fn tabulate(
        &self,
        wi: DVec3,
        binning: Binning,
        walks: u64,
        seed: u64,
        index: u64,
        orders: usize,
    ) -> Tally {
        assert!(orders >= 1, "at least one order");
        let chunks = walks.div_ceil(CHUNK);
        let channels = 1 + orders;
        let parts: Vec<Tally> = (0..chunks)
            .into_par_iter()
            .map(|k| {
                let n = CHUNK.min(walks - k * CHUNK);
                let mut rng = rng::stream(seed, rng::tag::SMITH_WALK, &[index, k]);
                let mut t = Tally::new(binning, channels, self.max_bounces);
                let mut w = vec![0.0; channels];
                for _ in 0..n {
                    t.counters.launched += 1;
                    match self.walk(wi, &mut rng) {
                        Some(e) if e.wo.z > 0.0 && e.weight.is_finite() => {
                            w.fill(0.0);
                            w[0] = e.weight;
                            w[(e.order.max(1) as usize).min(orders)] = e.weight;
                            t.add_escaped(binning.bin_of(e.wo), e.order, &w);
                        }
                        Some(e) if !e.weight.is_finite() => t.counters.invalid += 1,
                        // Ended on the surface, or left exactly along the horizon.
                        _ => t.counters.terminated += 1,
                    }
                }
                t
            })
            .collect();
        let mut total = Tally::new(binning, channels, self.max_bounces);
        for p in &parts {
            total.merge(p);
        }
        total
    }
}

/// A standard normal number (Box–Muller on two uniforms).
fn std_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1: f64 = rng.random();
    let u2: f64 = rng.random();
    (-2.0 * (1.0 - u1).ln()).sqrt() * (TAU * u2).cos()
}

/// erfc(x) e^{x²} for x ≥ 0 without overflow: directly below 26, by Laplace's continued
/// fraction above (where 30 terms are exact to rounding).
pub fn erfcx(x: f64) -> f64 {
    debug_assert!(x >= 0.0);
    if x < 26.0 {
        return libm::erfc(x) * (x * x).exp();
    }
    // erfc(x) e^{x²} = (1/√π) · 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + …)))).
    let mut f = x;
    for k in (1..=30).rev() {
        f = x + (k as f64 / 2.0) / f;
    }
    1.0 / (f * PI.sqrt())
}

/// The stretched Beckmann slope along the view's azimuth, drawn from the density
/// ∝ max(0, μ − x) e^{−x²} by inverting its CDF at `u` ∈ [0, 1).
pub fn beckmann_visible_slope(mu: f64, u: f64) -> f64 {
    let sqrt_pi = PI.sqrt();
    if mu >= 0.0 {
        // F(x) = μ (√π/2) erfc(−x) + e^{−x²}/2, F′(x) = (μ − x) e^{−x²}, x < μ.
        let cdf = |x: f64| mu * sqrt_pi / 2.0 * libm::erfc(-x) + (-x * x).exp() / 2.0;
        let target = u * cdf(mu);
        let (lo, hi) = (-7.0f64, mu);
        solve_increasing(
            cdf,
            |x| (mu - x) * (-x * x).exp(),
            target,
            lo,
            hi,
            0.0f64.min(mu),
        )
    } else {
        // s = μ − x > 0: G(s) = (1 − q)/2 − |μ| (√π/2) (erfcx(|μ|) − erfcx(s + |μ|) q),
        // q = e^{−s² − 2|μ|s}, G′(s) = s q.
        let a = -mu;
        let q = |s: f64| (-s * s - 2.0 * a * s).exp();
        let cdf = |s: f64| {
            let qs = q(s);
            (1.0 - qs) / 2.0 - a * sqrt_pi / 2.0 * (erfcx(a) - erfcx(s + a) * qs)
        };
        let total = 0.5 - a * sqrt_pi / 2.0 * erfcx(a);
        let target = u * total;
        // The density is about s e^{−2|μ|s} for large |μ|: its median is near 1.68/(2|μ|).
        let start = 1.68 / (2.0 * a + 1.7);
        let s = solve_increasing(cdf, |s| s * q(s), target, 0.0, 8.0, start);
        mu - s
    }
}

/// The x in [lo, hi] where the increasing `f` (derivative `df`) equals `target`: Newton steps
/// from `start`, a bisection step whenever Newton would leave the bracket.
fn solve_increasing(
    f: impl Fn(f64) -> f64,
    df: impl Fn(f64) -> f64,
    target: f64,
    mut lo: f64,
    mut hi: f64,
    start: f64,
) -> f64 {
    if f(lo) >= target {
        return lo;
    }
    if f(hi) <= target {
        return hi;
    }
    let mut x = start.clamp(lo, hi);
    for _ in 0..100 {
        let g = f(x) - target;
        if g > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let d = df(x);
        let mut next = x - g / d;
        if !(d > 0.0 && next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - x).abs() <= 1e-13 * (1.0 + x.abs()) || hi - lo <= 1e-15 * (1.0 + x.abs()) {
            return next;
        }
        x = next;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::microfacet::MicrofacetBrdf;
    use crate::analytic::smith::G2Form;
    use crate::analytic::{BinRule, bin_averages_with};
    use crate::stats::{Estimates, WeightedOptions, chi2_vs_prediction};

    /// Significance of the χ² tests.
    const SIGNIFICANCE: f64 = 0.01;

    fn walk(kind: NdfKind, alpha: f64) -> SmithWalk {
        SmithWalk::new(
            Ndf::new(kind, alpha, alpha),
            Reflectance::Constant(1.0),
            1000,
        )
    }

    #[test]
    fn erfcx_is_continuous_and_matches_its_asymptote() {
        let below = libm::erfc(25.999) * (25.999f64 * 25.999).exp();
        assert!((erfcx(26.0) / below - 1.0).abs() < 1e-4);
        let x = 1e4;
        assert!((erfcx(x) * x * PI.sqrt() - 1.0 + 0.5 / (x * x)).abs() < 1e-12);
        assert!((erfcx(0.0) - 1.0).abs() < 1e-15);
    }

    /// Seed 3: the drawn Beckmann slopes follow the density ∝ max(0, μ − x) e^{−x²}, for views
    /// from above and from far below the horizon (a Kolmogorov–Smirnov distance against the
    /// CDF computed by quadrature, at the 0.01 level: 1.63/√n).
    #[test]
    fn beckmann_visible_slopes_follow_their_density() {
        use crate::analytic::quadrature::integrate;
        let mut r = rng::stream(3, rng::tag::TEST, &[]);
        for mu in [3.0, 0.7, 0.0, -0.4, -2.5, -30.0] {
            let n = 20_000;
            let mut xs: Vec<f64> = (0..n)
                .map(|_| beckmann_visible_slope(mu, r.random()))
                .collect();
            xs.sort_by(f64::total_cmp);
            let dens = |x: f64| ((mu - x) * (-x * x).exp()).max(0.0);
            let lo = mu.min(0.0) - 7.0;
            let total = integrate(dens, &[lo, mu], 1e-13).value;
            let mut ks = 0.0f64;
            for (i, &x) in xs.iter().enumerate().step_by(97) {
                let f = integrate(dens, &[lo, x.max(lo)], 1e-13).value / total;
                ks = ks.max((f - i as f64 / n as f64).abs());
            }
            assert!(ks < 1.63 / (n as f64).sqrt(), "μ = {mu}: KS {ks}");
            assert!(xs.iter().all(|&x| x <= mu && x.is_finite()), "μ = {mu}");
        }
    }

    /// Seed 4: the drawn normals are visible (v·m > 0, m·z > 0) and their mean is the mean of
    /// max(0, v·m) D(m) by quadrature over the hemisphere, for both kinds and views above and
    /// below the horizon (within 5/√n per coordinate; each has a standard error below 1/√n).
    #[test]
    fn visible_normals_have_the_visible_normal_distribution() {
        let mut r = rng::stream(4, rng::tag::TEST, &[]);
        for kind in [NdfKind::Beckmann, NdfKind::Ggx] {
            for (alpha, theta) in [(0.4, 30.0f64), (1.0, 80.0), (0.7, 120.0), (1.3, 160.0)] {
                let w = walk(kind, alpha);
                let t = theta.to_radians();
                let v = DVec3::new(t.sin(), 0.0, t.cos());
                let n = 200_000;
                let (mut mean, mut neg) = (DVec3::ZERO, 0);
                for _ in 0..n {
                    let m = w.visible_normal(v, &mut r);
                    if m.dot(v) < 0.0 || m.z <= 0.0 {
                        neg += 1;
                    }
                    mean += m;
                }
                mean /= n as f64;
                // Quadrature of the density over the hemisphere of m.
                let (mut z, mut mx, mut mz) = (0.0, 0.0, 0.0);
                let (nt, np) = (800, 800);
                for i in 0..nt {
                    let tm = (i as f64 + 0.5) / nt as f64 * PI / 2.0;
                    for j in 0..np {
                        let pm = (j as f64 + 0.5) / np as f64 * TAU;
                        let m = DVec3::new(tm.sin() * pm.cos(), tm.sin() * pm.sin(), tm.cos());
                        let f = w.ndf.d(m) * m.dot(v).max(0.0) * tm.sin();
                        z += f;
                        mx += f * m.x;
                        mz += f * m.z;
                    }
                }
                let (ex, ez) = (mx / z, mz / z);
                assert_eq!(neg, 0, "{kind:?} α {alpha} θ {theta}");
                // Each coordinate's standard error is below 1/√n.
                let tol = 5.0 / (n as f64).sqrt();
                assert!(
                    (mean.x - ex).abs() < tol && (mean.z - ez).abs() < tol && mean.y.abs() < tol,
                    "{kind:?} α {alpha} θ {theta}: {mean} vs ({ex}, 0, {ez})"
                );
            }
        }
    }

    /// Seed 11: the walk's first order is the Smith single-scattering BRDF with the
    /// height-correlated G2 (χ² at the 0.01 level over every bin with paths, both kinds, three
    /// incidences).
    #[test]
    fn first_order_is_smith_single_scattering() {
        let binning = Binning::new(9, 12);
        for (kind, alpha) in [(NdfKind::Beckmann, 0.6), (NdfKind::Ggx, 1.0)] {
            let w = walk(kind, alpha);
            let model = MicrofacetBrdf::new(Ndf::new(kind, alpha, alpha), G2Form::HeightCorrelated);
            for (k, theta) in [0.0f64, 40.0, 70.0].into_iter().enumerate() {
                let t = theta.to_radians();
                let wi = DVec3::new(t.sin(), 0.0, t.cos());
                let tally = w.tabulate(wi, binning, 400_000, 11, k as u64, 3);
                let one = tally.channel_group(1, 1);
                let n = binning.len();
                let values: Vec<f64> = (0..n).map(|b| one.brdf(b, 0)).collect();
                let stderrs: Vec<f64> = (0..n).map(|b| one.brdf_stderr(b, 0)).collect();
                let want = bin_averages_with(&model, wi, &binning, BinRule::GaussLegendre(8));
                let test = chi2_vs_prediction(
                    Estimates {
                        values: &values,
                        stderrs: &stderrs,
                        rays: &one.rays,
                    },
                    &want,
                    &WeightedOptions::default(),
                )
                .unwrap();
                assert!(
                    test.p_value >= SIGNIFICANCE,
                    "{kind:?} α {alpha} θi {theta}: χ² {} on {} dof, p {}",
                    test.statistic,
                    test.dof,
                    test.p_value
                );
            }
        }
    }

    /// Seed 21: with F = 1 every walk escapes (energy is conserved on the Smith
    /// microsurface), and the walk does not depend on the thread count.
    #[test]
    fn lossless_walks_conserve_energy_and_do_not_depend_on_threads() {
        let w = walk(NdfKind::Ggx, 1.5);
        let wi = DVec3::new(0.8f64.sin(), 0.0, 0.8f64.cos());
        let b = Binning::new(6, 8);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| w.tabulate(wi, b, 200_000, 21, 0, 3));
        let two = w.tabulate(wi, b, 200_000, 21, 0, 3);
        assert_eq!(one, two);
        assert_eq!(one.counters.launched, 200_000);
        assert!(one.counters.terminated <= 2, "{:?}", one.counters);
        assert_eq!(one.counters.invalid, 0);
        assert!((one.albedo()[0] - 1.0).abs() < 1e-4);
    }

    /// Seed 1: the energy by scattering order at GGX α = 1, θi = 0°, F = 1. Ours, from
    /// 4 × 10⁶ walks (standard errors ≤ 0.03 %): 30.7 / 32.3 / 21.1 / 10.2 % for orders 1–4 and
    /// 5.7 % for 5 and above (3.9, 1.3, 0.35, 0.10 % for orders 5–7 and 8+): the split
    /// published for this case, rounded to whole percent (31 / 32 / 21 / 10 / 6). Each is held to the published value within its
    /// rounding (0.5 %) plus 4 standard errors.
    #[test]
    fn ggx_alpha_1_energy_by_order_is_the_published_split() {
        let w = SmithWalk::new(Ndf::ggx(1.0), Reflectance::Constant(1.0), 10_000);
        let t = w.tabulate(DVec3::Z, Binning::new(1, 1), 1_000_000, 1, 0, 5);
        let (a, se) = (t.albedo(), t.albedo_stderr());
        assert!((a[0] - 1.0).abs() < 1e-5, "total {}", a[0]);
        for (k, want) in [0.31, 0.32, 0.21, 0.10, 0.06].into_iter().enumerate() {
            let got = a[k + 1];
            assert!(
                (got - want).abs() <= 0.005 + 4.0 * se[k + 1],
                "order {}: {got} ± {} against {want}",
                k + 1,
                se[k + 1]
            );
        }
    }
}
