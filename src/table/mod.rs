//! Outgoing-direction bins, the per-direction tally of plain sums, and the BRDF table derived
//! from it.
//!
//! A bin [θ0, θ1] × [φ0, φ1] has projected solid angle Ω⊥ = (φ1 − φ0)(sin²θ1 − sin²θ0)/2, and its
//! BRDF estimate is f = P / Ω⊥ with P the fraction of launched flux leaving through it. The
//! standard error comes from the per-path weights (Σw, Σw²), so it stays right when weights vary.

mod ensemble;
pub mod exact;
pub mod replicates;
mod result;
pub use ensemble::{Ensemble, stderr_dof};
pub use result::IncidentResult;

use glam::DVec3;
use serde::Serialize;
use std::f64::consts::{FRAC_PI_2, TAU};

/// Angle (radians) within which [`Binning::bin_of`] leaves a direction to libm: more than
/// twice the error of [`acos_approx`] and [`phi_approx`] (a test measures both).
pub const FAST_MARGIN: f64 = 1e-6;

/// acos(z) for z in [0, 1] as √(1 − z) times a degree-7 least-squares polynomial: error
/// below 1.5e-8.
#[inline]
pub fn acos_approx(z: f64) -> f64 {
    const C: [f64; 8] = [
        1.570_796_312_510_952,
        -0.214_599_689_730_710_4,
        0.088_995_616_810_968_93,
        -0.050_288_470_951_090_26,
        0.031_259_076_299_435_49,
        -0.017_686_781_270_227_5,
        0.007_149_185_552_292_56,
        -0.001_411_865_587_636_958,
    ];
    let p = C.iter().rev().fold(0.0, |acc, &c| acc * z + c);
    (1.0 - z).sqrt() * p
}

/// The azimuth atan2(y, x) in [0, 2π), from atan on [0, 1] as t times a degree-6 least-squares
/// polynomial in t²: error below 3e-7. (x, y) must not be (0, 0).
#[inline]
pub fn phi_approx(x: f64, y: f64) -> f64 {
    const C: [f64; 7] = [
        0.999_996_634_619_214_7,
        -0.333_183_026_056_758_3,
        0.198_132_107_048_163_45,
        -0.132_475_116_950_990_5,
        0.079_810_996_780_773_25,
        -0.033_725_753_083_084_57,
        0.006_842_562_354_744_595,
    ];
    let (ax, ay) = (x.abs(), y.abs());
    let t = ax.min(ay) / ax.max(ay);
    let t2 = t * t;
    let a = t * C.iter().rev().fold(0.0, |acc, &c| acc * t2 + c);
    // Angle within the quadrant, then the quadrant.
    let a = if ay > ax { FRAC_PI_2 - a } else { a };
    match (x >= 0.0, y >= 0.0) {
        (true, true) => a,
        (false, true) => std::f64::consts::PI - a,
        (false, false) => std::f64::consts::PI + a,
        (true, false) => TAU - a,
    }
}

/// Resolution of the outgoing-direction table: uniform bins in θo ∈ [0°, 90°] and φo ∈ [0°, 360°).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TableSpec {
    /// Bins in θo over [0°, 90°].
    pub theta_bins: usize,
    /// Bins in φo over [0°, 360°).
    pub phi_bins: usize,
    /// Also tabulate the paths that left after exactly 1, 2 and 3 or more bounces, each as a
    /// table of its own (`orders.csv`).
    pub orders: bool,
}

/// Scattering orders tabulated apart when [`TableSpec::orders`] is set: exactly 1, exactly 2,
/// and 3 or more bounces.
pub const ORDERS: usize = 3;

/// The names of the [`ORDERS`] scattering orders, as written in `orders.csv`.
pub const ORDER_NAMES: [&str; ORDERS] = ["1", "2", "3+"];

/// Uniform bins in θo ∈ [0, π/2] (rows) and φo ∈ [0, 2π) (columns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Binning {
    /// Rows: bins in θo over [0, π/2], each π/(2 · theta_bins) radians wide. At least 1.
    pub theta_bins: usize,
    /// Columns: bins in φo over [0, 2π), each 2π/phi_bins radians wide. At least 1.
    pub phi_bins: usize,
}

impl Binning {
    /// `theta_bins` rows by `phi_bins` columns.
    ///
    /// Panics when either is 0.
    pub fn new(theta_bins: usize, phi_bins: usize) -> Self {
        assert!(
            theta_bins > 0 && phi_bins > 0,
            "a binning needs at least one bin per axis"
        );
        Self {
            theta_bins,
            phi_bins,
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.theta_bins * self.phi_bins
    }

    /// Always false: a binning has at least one bin.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The bin of an upward direction (wo.z ≥ 0; a horizontal direction falls in the last row).
    /// Index = θ row × phi_bins + φ column.
    ///
    /// Always equal to [`Binning::bin_of_exact`], at a fraction of its cost: θ and φ come from
    /// polynomial approximations, and only a direction within [`FAST_MARGIN`] of a bin edge
    /// (about 1 in 10⁴) is binned with libm's acos and atan2.
    #[inline]
    pub fn bin_of(&self, wo: DVec3) -> usize {
        if (0.0..=1.0).contains(&wo.z) && (wo.x != 0.0 || wo.y != 0.0) {
            let (n, m) = (self.theta_bins as f64, self.phi_bins as f64);
            let u = acos_approx(wo.z) * (n / FRAC_PI_2);
            let v = phi_approx(wo.x, wo.y) * (m / TAU);
            // u, v ≥ 0, so truncation is the floor.
            let (fu, fv) = ((u as u64) as f64, (v as u64) as f64);
            let (mu, mv) = (FAST_MARGIN * n / FRAC_PI_2, FAST_MARGIN * m / TAU);
            if u - fu > mu && fu + 1.0 - u > mu && v - fv > mv && fv + 1.0 - v > mv {
                let (ti, pi) = (fu as usize, fv as usize);
                return ti.min(self.theta_bins - 1) * self.phi_bins + pi.min(self.phi_bins - 1);
            }
        }
        self.bin_of_exact(wo)
    }

    /// [`Binning::bin_of`] from libm's acos and atan2: θ row ⌊θ / (π/2) · θ bins⌋ and φ column
    /// ⌊φ / 2π · φ bins⌋, capped at the last row and column.
    pub fn bin_of_exact(&self, wo: DVec3) -> usize {
        let theta = wo.z.clamp(-1.0, 1.0).acos();
        let mut phi = wo.y.atan2(wo.x);
        if phi < 0.0 {
            phi += TAU;
        }
        let ti = ((theta / FRAC_PI_2) * self.theta_bins as f64) as usize;
        let pi = ((phi / TAU) * self.phi_bins as f64) as usize;
        ti.min(self.theta_bins - 1) * self.phi_bins + pi.min(self.phi_bins - 1)
    }

    /// θ edges of row `ti`, radians.
    pub fn theta_edges(&self, ti: usize) -> (f64, f64) {
        let w = FRAC_PI_2 / self.theta_bins as f64;
        (
            ti as f64 * w,
            if ti + 1 == self.theta_bins {
                FRAC_PI_2
            } else {
                (ti + 1) as f64 * w
            },
        )
    }

    /// φ edges of column `pi`, radians.
    pub fn phi_edges(&self, pi: usize) -> (f64, f64) {
        let w = TAU / self.phi_bins as f64;
        (
            pi as f64 * w,
            if pi + 1 == self.phi_bins {
                TAU
            } else {
                (pi + 1) as f64 * w
            },
        )
    }

    /// Projected solid angle of one bin in row `ti`: (φ1 − φ0)(sin²θ1 − sin²θ0)/2.
    pub fn projected_solid_angle(&self, ti: usize) -> f64 {
        let (t0, t1) = self.theta_edges(ti);
        let dphi = TAU / self.phi_bins as f64;
        dphi * (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0
    }
}

/// How every launched path ended. The four counts add up to `launched` exactly.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counters {
    /// Paths started: beam rays (with shadowing) or facet-lit points (without).
    pub launched: u64,
    /// Left the surface upward.
    pub escaped: u64,
    /// Hit the surface after its last allowed bounce (or, with masking off, was reflected
    /// below the horizon); its energy is lost.
    pub terminated: u64,
    /// Passed through the surface, or missed it where it cannot. Should be 0.
    pub leaked: u64,
    /// Produced a non-finite position, direction or weight. Should be 0.
    pub invalid: u64,
}

impl Counters {
    /// Adds the counts of `o` (another chunk, seed or realization) to these.
    pub fn add(&mut self, o: &Counters) {
        self.launched += o.launched;
        self.escaped += o.escaped;
        self.terminated += o.terminated;
        self.leaked += o.leaked;
        self.invalid += o.invalid;
    }

    /// True when every launched path is accounted for exactly once.
    pub fn balanced(&self) -> bool {
        self.escaped + self.terminated + self.leaked + self.invalid == self.launched
    }
}

/// Plain sums for one incident direction: merging two tallies of the same scene (different
/// seeds or ray chunks) is adding them.
#[derive(Debug, Clone, PartialEq)]
pub struct Tally {
    /// The outgoing-direction bins the sums are kept for.
    pub binning: Binning,
    /// Weights per path: one per channel named by the scene's material (spectral or colour
    /// channels).
    pub channels: usize,
    /// Σ w per bin and channel, index bin × channels + channel.
    pub sum_w: Vec<f64>,
    /// Σ w² per bin and channel.
    pub sum_w2: Vec<f64>,
    /// Paths that left through each bin.
    pub rays: Vec<u64>,
    /// Σ w over all escaped paths, per channel.
    pub albedo_w: Vec<f64>,
    /// Σ w² over all escaped paths, per channel.
    pub albedo_w2: Vec<f64>,
    /// Σ w (first channel) of paths that left after exactly b + 1 bounces.
    pub by_bounce: Vec<f64>,
    /// How every launched path ended.
    pub counters: Counters,
    /// Departures near a shared edge where the neighbouring facet was crossed from behind within
    /// rounding distance and ignored (a diagnostic, not an end state).
    pub edge_skips: u64,
}

impl Tally {
    /// An empty tally over `binning` with `channels` weights per bin, and one
    /// [`Tally::by_bounce`] entry per allowed reflection (`max_bounces`, at least 1).
    pub fn new(binning: Binning, channels: usize, max_bounces: u32) -> Self {
        let n = binning.len();
        Self {
            binning,
            channels,
            sum_w: vec![0.0; n * channels],
            sum_w2: vec![0.0; n * channels],
            rays: vec![0; n],
            albedo_w: vec![0.0; channels],
            albedo_w2: vec![0.0; channels],
            by_bounce: vec![0.0; max_bounces.max(1) as usize],
            counters: Counters::default(),
            edge_skips: 0,
        }
    }

    /// Records one escaped path: its bin, its bounce count (≥ 1) and its per-channel weight.
    #[inline]
    pub fn add_escaped(&mut self, bin: usize, bounces: u32, w: &[f64]) {
        debug_assert_eq!(w.len(), self.channels);
        self.add_escaped_to(bin, bounces, w, &[0]);
    }

    /// Records one escaped path whose per-channel weight `w` (one group of channels) counts in
    /// each channel group of `groups` (group g is channels g·|w| .. (g + 1)·|w|) and is zero in
    /// every other: the same tally as [`Tally::add_escaped`] of the full-width weight with `w`
    /// in those groups and zeros elsewhere (adding +0 leaves a sum of non-negative weights as
    /// it is), without the work for the zeros. The bounce histogram takes `w[0]`, the first
    /// group's first channel, so `groups[0]` must be 0.
    #[inline]
    pub fn add_escaped_to(&mut self, bin: usize, bounces: u32, w: &[f64], groups: &[usize]) {
        let c = w.len();
        debug_assert!(groups.first() == Some(&0) && self.channels.is_multiple_of(c));
        let base = bin * self.channels;
        for &g in groups {
            debug_assert!((g + 1) * c <= self.channels);
            for (k, &wc) in w.iter().enumerate() {
                let i = g * c + k;
                self.sum_w[base + i] += wc;
                self.sum_w2[base + i] += wc * wc;
                self.albedo_w[i] += wc;
                self.albedo_w2[i] += wc * wc;
            }
        }
        self.rays[bin] += 1;
        let b = (bounces.max(1) as usize - 1).min(self.by_bounce.len() - 1);
        self.by_bounce[b] += w[0];
        self.counters.escaped += 1;
    }

    /// Adds another tally of the same binning and channels.
    pub fn merge(&mut self, o: &Tally) {
        assert_eq!(
            self.binning, o.binning,
            "merging tallies of different binnings"
        );
        assert_eq!(
            self.channels, o.channels,
            "merging tallies of different channels"
        );
        assert_eq!(
            self.by_bounce.len(),
            o.by_bounce.len(),
            "merging tallies of different max_bounces"
        );
        add_all(&mut self.sum_w, &o.sum_w);
        add_all(&mut self.sum_w2, &o.sum_w2);
        for (a, b) in self.rays.iter_mut().zip(&o.rays) {
            *a += b;
        }
        add_all(&mut self.albedo_w, &o.albedo_w);
        add_all(&mut self.albedo_w2, &o.albedo_w2);
        add_all(&mut self.by_bounce, &o.by_bounce);
        self.counters.add(&o.counters);
        self.edge_skips += o.edge_skips;
    }

    /// The tally of channels `k·c .. (k+1)·c` alone: the k-th group of `c` channels of a tally
    /// whose channels are groups of `c` (the scattering orders after the total, see
    /// [`crate::scene::Scene::tally_channels`]). Counters, rays per bin and the bounce sums
    /// are the whole tally's.
    pub fn channel_group(&self, k: usize, c: usize) -> Tally {
        let pick = |v: &[f64]| channel_group(v, self.channels, k, c);
        Tally {
            binning: self.binning,
            channels: c,
            sum_w: pick(&self.sum_w),
            sum_w2: pick(&self.sum_w2),
            rays: self.rays.clone(),
            albedo_w: pick(&self.albedo_w),
            albedo_w2: pick(&self.albedo_w2),
            by_bounce: self.by_bounce.clone(),
            counters: self.counters,
            edge_skips: self.edge_skips,
        }
    }

    fn n(&self) -> f64 {
        self.counters.launched.max(1) as f64
    }

    /// Standard error of a mean of `n` per-path values with sums `s1`, `s2` (paths that did not
    /// contribute count as zeros).
    fn stderr_of_mean(s1: f64, s2: f64, n: f64) -> f64 {
        if n < 2.0 {
            return 0.0;
        }
        ((s2 - s1 * s1 / n).max(0.0) / (n * (n - 1.0))).sqrt()
    }

    /// BRDF estimate (1/sr) of bin `bin`, channel `c`.
    pub fn brdf(&self, bin: usize, c: usize) -> f64 {
        let ti = bin / self.binning.phi_bins;
        self.sum_w[bin * self.channels + c] / self.n() / self.binning.projected_solid_angle(ti)
    }

    /// Standard error (1/sr) of [`Tally::brdf`].
    pub fn brdf_stderr(&self, bin: usize, c: usize) -> f64 {
        let ti = bin / self.binning.phi_bins;
        let i = bin * self.channels + c;
        Self::stderr_of_mean(self.sum_w[i], self.sum_w2[i], self.n())
            / self.binning.projected_solid_angle(ti)
    }

    /// Directional albedo per channel: escaped flux over launched flux.
    pub fn albedo(&self) -> Vec<f64> {
        self.albedo_w.iter().map(|s| s / self.n()).collect()
    }

    /// Standard error of the albedo per channel.
    pub fn albedo_stderr(&self) -> Vec<f64> {
        self.albedo_w
            .iter()
            .zip(&self.albedo_w2)
            .map(|(&s1, &s2)| Self::stderr_of_mean(s1, s2, self.n()))
            .collect()
    }

    /// Energy fraction (first channel) leaving after exactly 1, 2, … bounces.
    pub fn albedo_by_bounce(&self) -> Vec<f64> {
        self.by_bounce.iter().map(|s| s / self.n()).collect()
    }
}

/// Group `k` of `c` channels of `v`, a vector of `channels` values per entry (bin × channels
/// + channel, or one entry): the values of channels `k·c .. (k+1)·c` of every entry.
pub(crate) fn channel_group(v: &[f64], channels: usize, k: usize, c: usize) -> Vec<f64> {
    assert!(
        c > 0 && channels.is_multiple_of(c) && k < channels / c,
        "channel group {k} of {c} channels out of {channels}"
    );
    v.chunks_exact(channels)
        .flat_map(|b| b[k * c..(k + 1) * c].iter().copied())
        .collect()
}

fn add_all(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::RngExt;

    /// A path added to some channel groups is the full-width path with zeros in the others,
    /// bit for bit.
    #[test]
    fn adding_to_groups_is_adding_the_zero_padded_weight() {
        let binning = Binning::new(3, 4);
        let (c, groups) = (3usize, 6usize);
        let mut r = rng::stream(5, 0, &[]);
        let mut a = Tally::new(binning, c * groups, 4);
        let mut b = a.clone();
        for _ in 0..500 {
            let w: Vec<f64> = (0..c).map(|_| r.random::<f64>()).collect();
            let bin = r.random_range(0..binning.len());
            let bounces = r.random_range(1..6u32);
            let to = [0, r.random_range(1..3usize), r.random_range(3..groups)];
            let mut wide = vec![0.0; c * groups];
            for &g in &to {
                wide[g * c..(g + 1) * c].copy_from_slice(&w);
            }
            a.add_escaped(bin, bounces, &wide);
            b.add_escaped_to(bin, bounces, &w, &to);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn angle_approximations_are_within_half_the_margin() {
        let (mut ea, mut ep) = (0.0f64, 0.0f64);
        for i in 0..=1_000_000 {
            let z = i as f64 / 1e6;
            ea = ea.max((acos_approx(z) - z.acos()).abs());
            let phi = i as f64 / 1e6 * TAU;
            let (y, x) = phi.sin_cos();
            let mut want = y.atan2(x);
            if want < 0.0 {
                want += TAU;
            }
            // Near φ = 0 the two may sit on either side of 2π.
            let d = (phi_approx(x, y) - want).abs();
            ep = ep.max(d.min(TAU - d));
        }
        assert!(ea < FAST_MARGIN / 2.0, "acos error {ea:e}");
        assert!(ep < FAST_MARGIN / 2.0, "atan2 error {ep:e}");
    }

    /// Seed 9: random upward directions, and directions on and beside every bin edge.
    #[test]
    fn fast_binning_equals_libm_binning() {
        let mut r = rng::stream(9, rng::tag::TEST, &[]);
        for b in [
            Binning::new(45, 90),
            Binning::new(9, 36),
            Binning::new(90, 360),
            Binning::new(1, 1),
            Binning::new(7, 5),
        ] {
            let mut dirs = Vec::new();
            for _ in 0..200_000 {
                let z: f64 = r.random();
                let phi = r.random::<f64>() * TAU;
                let s = (1.0 - z * z).sqrt();
                dirs.push(DVec3::new(s * phi.cos(), s * phi.sin(), z));
            }
            for k in 0..=b.theta_bins {
                for j in 0..=b.phi_bins {
                    for e in [0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 3e-6, -3e-6] {
                        let t =
                            (k as f64 * FRAC_PI_2 / b.theta_bins as f64 + e).clamp(0.0, FRAC_PI_2);
                        let p = j as f64 * TAU / b.phi_bins as f64 + 0.37 * e;
                        dirs.push(DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()));
                    }
                }
            }
            dirs.extend([
                DVec3::Z,
                DVec3::X,
                -DVec3::X,
                DVec3::Y,
                -DVec3::Y,
                DVec3::new(1.0, -0.0, 0.0),
            ]);
            for w in dirs {
                assert_eq!(b.bin_of(w), b.bin_of_exact(w), "{b:?} {w:?}");
            }
        }
    }

    #[test]
    fn projected_solid_angles_sum_to_pi() {
        let b = Binning::new(17, 23);
        let total: f64 = (0..b.theta_bins)
            .map(|t| b.projected_solid_angle(t) * b.phi_bins as f64)
            .sum();
        assert!((total - std::f64::consts::PI).abs() < 1e-12, "{total}");
    }

    #[test]
    fn bins_cover_directions_by_their_angles() {
        let b = Binning::new(9, 36);
        let (t, p) = (25f64.to_radians(), 95f64.to_radians());
        let w = DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
        assert_eq!(b.bin_of(w), 2 * 36 + 9);
        assert_eq!(b.bin_of(DVec3::Z), 0);
        assert_eq!(b.bin_of(DVec3::new(1.0, -1e-18, 0.0)), 8 * 36 + 35);
    }

    #[test]
    fn merge_is_addition_and_stderr_matches_binomial() {
        let b = Binning::new(2, 2);
        let mut t = Tally::new(b, 1, 4);
        t.counters.launched = 100;
        for _ in 0..25 {
            t.add_escaped(1, 1, &[1.0]);
        }
        t.counters.terminated = 75;
        let mut u = t.clone();
        u.merge(&t);
        assert_eq!(u.counters.launched, 200);
        assert!(u.counters.balanced());
        assert_eq!(u.rays[1], 50);
        // p = 0.25: stderr of the mean = sqrt(p(1-p)/(n-1)) for 0/1 weights.
        let se = Tally::stderr_of_mean(u.sum_w[1], u.sum_w2[1], 200.0);
        assert!((se - (0.25f64 * 0.75 / 199.0).sqrt()).abs() < 1e-12);
        assert!((u.albedo()[0] - 0.25).abs() < 1e-15);
    }
}
