//! Where the beam's rays start on the tile: independent uniform points, jittered strata, or
//! Owen-scrambled Sobol points (`beam.sampling`).
//!
//! A table bin is an integral over the start point (a, b) ∈ [0, 1)² (beam origins with
//! shadowing, the alias table's two numbers without). Independent starts estimate it with
//! variance σ²/N. Stratified and Sobol starts spread the N points evenly, which removes the part
//! of the variance that comes from how a bin's paths are distributed over the tile at scales
//! above the points' spacing; each point is still uniform on the tile, so every bin's estimate
//! stays unbiased.
//!
//! The points of such a beam are not independent, so Σw² no longer gives the error. The rays of
//! one incident direction (of one realization) are dealt round-robin into K independent
//! *replicates* (`beam.replicates`): ray g belongs to replicate g mod K and is point g div K of
//! that replicate's own point set, randomised by its own seed. The replicates' estimates are
//! independent and identically distributed, and the spread between them is the error
//! ([`crate::table::replicates`]).
//!
//! - **Stratified**: replicate j with n_j points lays a grid of kx × ky strata over the tile,
//!   kx = ⌊√n_j⌋ and ky = ⌊n_j / kx⌋; point i < kx·ky lies in stratum i (row-major), and the
//!   n_j − kx·ky points left over are uniform on the whole tile. The strata are multi-jittered
//!   (Chiu, Shirley and Wang 1994; with hash-based permutations as in Kensler 2013,
//!   "Correlated Multi-Jittered Sampling"): within its stratum a point sits in one of ky
//!   columns of sub-strata chosen by a random permutation of the rows of its column (and in
//!   one of kx rows by a permutation of the columns of its row), so x alone and y alone are
//!   also stratified into kx·ky intervals, each point is uniform in its stratum, and the
//!   ray's own two uniform numbers jitter it within its sub-stratum. Without shadowing the two
//!   numbers pick a facet from the alias table, and it is the stratification of the first one
//!   alone that spreads the picks over the facets.
//! - **Sobol**: point i is the i-th point of the two-dimensional Sobol sequence (van der Corput
//!   in x, the Pascal-matrix second dimension in y), 64 digits each, under a nested uniform
//!   scramble of Owen's kind drawn from the replicate's seed. The scramble is hash based (Burley
//!   2020, "Practical Hash-based Owen Scrambling", JCGT 9(4)): in bit-reversed order, each digit
//!   is flipped by a function of the digits above it, which keeps the (0, m, 2)-net property of
//!   every aligned block of 2^m points and, with the seed added first, makes each point uniform.
//!   Any block of a batch is such an aligned block: a batch of 2^19 rays gives each of K = 2^k
//!   replicates 2^(19−k) consecutive points.

use crate::rng;
use serde::Serialize;

/// How the beam's start points are placed on the tile (`beam.sampling`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampling {
    /// Independent uniform points: the standard error comes from Σw² of the paths.
    #[default]
    Independent,
    /// One jittered point per stratum of a grid over the tile, per replicate.
    Stratified,
    /// Owen-scrambled Sobol points, per replicate.
    Sobol,
}

impl Sampling {
    /// The scene's name for it.
    pub fn name(&self) -> &'static str {
        match self {
            Sampling::Independent => "independent",
            Sampling::Stratified => "stratified",
            Sampling::Sobol => "sobol",
        }
    }

    /// The sampling named `s` in a scene, if any.
    pub fn from_name(s: &str) -> Option<Sampling> {
        match s {
            "independent" => Some(Sampling::Independent),
            "stratified" => Some(Sampling::Stratified),
            "sobol" => Some(Sampling::Sobol),
            _ => None,
        }
    }
}

/// Every sampling, in the order the accuracy study runs them.
pub const ALL: [Sampling; 3] = [Sampling::Independent, Sampling::Stratified, Sampling::Sobol];

/// The beam's start points for one incident direction of one realization: `rays` rays in
/// `replicates` replicates, randomised from `seed`.
#[derive(Debug, Clone)]
pub struct StartPoints {
    /// How points are placed.
    pub sampling: Sampling,
    /// Rays of the direction (of the realization).
    pub rays: u64,
    /// Independent replicates the rays are dealt into (1 for independent sampling).
    pub replicates: u64,
    /// The x and y scramble seeds of each replicate (Sobol and stratified).
    scrambles: Vec<(u64, u64)>,
    /// The strata grid (kx, ky) of each replicate (stratified only).
    grids: Vec<(u64, u64)>,
    /// log2 of `replicates` when it is a power of two: the replicate and the point's place in
    /// it are then a mask and a shift, not a division.
    shift: Option<u32>,
}

impl StartPoints {
    /// The start points of incident direction `index` of a beam seeded `seed`.
    pub fn new(sampling: Sampling, rays: u64, replicates: u64, seed: u64, index: u64) -> Self {
        let replicates = replicates.max(1);
        let key = rng::stream_key(seed, rng::tag::SCRAMBLE, &[index]);
        let scrambles = match sampling {
            Sampling::Sobol | Sampling::Stratified => (0..replicates)
                .map(|j| {
                    let s = rng::stream_key(key, 0, &[j]);
                    (s, rng::stream_key(s, 1, &[j]))
                })
                .collect(),
            _ => Vec::new(),
        };
        let grids = match sampling {
            Sampling::Stratified => (0..replicates)
                .map(|j| strata(replicate_rays(rays, replicates, j)))
                .collect(),
            _ => Vec::new(),
        };
        Self {
            sampling,
            rays,
            replicates,
            scrambles,
            grids,
            shift: replicates
                .is_power_of_two()
                .then(|| replicates.trailing_zeros()),
        }
    }

    /// Ray `g`'s replicate j = g mod K and its point's number i = g div K in that replicate.
    #[inline]
    fn split(&self, g: u64) -> (u64, u64) {
        match self.shift {
            Some(s) => (g & (self.replicates - 1), g >> s),
            None => (g % self.replicates, g / self.replicates),
        }
    }

    /// The replicate of ray `g` (its number among the direction's rays, from 0).
    #[inline]
    pub fn replicate(&self, g: u64) -> u64 {
        self.split(g).0
    }

    /// Rays in replicate `j`: those g < rays with g mod K = j.
    pub fn replicate_rays(&self, j: u64) -> u64 {
        replicate_rays(self.rays, self.replicates, j)
    }

    /// The start point of ray `g`, from the ray's own two uniform numbers `(u, v)`, which an
    /// independent beam uses as they are and a stratified one as the jitter in its stratum (a
    /// Sobol point needs none).
    #[inline]
    pub fn point(&self, g: u64, u: f64, v: f64) -> (f64, f64) {
        match self.sampling {
            Sampling::Independent => (u, v),
            Sampling::Stratified => {
                let (j, i) = self.split(g);
                let (kx, ky) = self.grids[j as usize];
                if i >= kx * ky {
                    return (u, v);
                }
                let (cx, cy) = (i % kx, i / kx);
                let key = self.scrambles[j as usize];
                // Multi-jittered: the point's place in the kx·ky one-dimensional strata of x
                // (and of y) is a permutation of the rows within its column (of the columns
                // within its row), so x and y are each stratified in n_j intervals too.
                let sy = permute(cy, ky, rng::stream_key(key.0, cx, &[]));
                let sx = permute(cx, kx, rng::stream_key(key.1, cy, &[]));
                (
                    below_one((cx as f64 + (sy as f64 + u) / ky as f64) / kx as f64),
                    below_one((cy as f64 + (sx as f64 + v) / kx as f64) / ky as f64),
                )
            }
            Sampling::Sobol => {
                let (j, i) = self.split(g);
                // In digit-reversed form (the first digit in bit 0) both the sequence and the
                // scramble need no bit reversal but the last: the same numbers as
                // scramble(sobol2(i)), with two reversals instead of five.
                let (x, y) = sobol2_reversed(i);
                let (kx, ky) = self.scrambles[j as usize];
                (
                    unit(scramble_reversed(x, kx).reverse_bits()),
                    unit(scramble_reversed(y, ky).reverse_bits()),
                )
            }
        }
    }
}

pub use crate::table::replicates::replicate_rays;

/// The stratified grid of `n` points: kx = ⌊√n⌋ columns and ⌊n/kx⌋ rows (kx·ky ≤ n).
pub fn strata(n: u64) -> (u64, u64) {
    if n == 0 {
        return (1, 0);
    }
    let mut kx = (n as f64).sqrt() as u64;
    while kx * kx > n {
        kx -= 1;
    }
    while (kx + 1) * (kx + 1) <= n {
        kx += 1;
    }
    (kx, n / kx)
}

/// A random permutation of 0..l, applied to `i` < l, drawn from `key`: uniform in the sense
/// that for a fixed i the image is uniform over 0..l as the key varies (a bijection of the
/// enclosing power of two, walked until it lands below l, then rotated by a uniform offset).
#[inline]
pub fn permute(i: u64, l: u64, key: u64) -> u64 {
    if l <= 1 {
        return 0;
    }
    let bits = 64 - (l - 1).leading_zeros();
    let mask = if bits == 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    };
    let m1 = (key | 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let m2 = (key.rotate_left(29) | 1).wrapping_mul(0xD1B5_4A32_D192_ED03) | 1;
    let mut x = i;
    loop {
        // Each step is a bijection of 0..2^bits.
        x = x.wrapping_mul(m1) & mask;
        x ^= x >> (bits / 2).max(1);
        x = x.wrapping_add(key.rotate_left(13)) & mask;
        x = x.wrapping_mul(m2) & mask;
        x ^= x >> (bits / 3).max(1);
        if x < l {
            break;
        }
    }
    let offset = rng::stream_key(key, l, &[]) % l;
    (x + offset) % l
}

/// Rounding can carry (c + u)/k up to 1; the tile is [0, 1).
#[inline]
fn below_one(x: f64) -> f64 {
    x.min(1.0 - f64::EPSILON / 2.0)
}

/// 64 binary digits as a number in [0, 1) (the top 53).
#[inline]
fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Point `i` of the two-dimensional Sobol sequence as 64-digit fractions: dimension 0 is the
/// van der Corput sequence (the digits of i reversed), dimension 1 uses the direction numbers
/// of the primitive polynomial x + 1, v_1 = 1/2 and v_k = v_(k−1) ⊕ (v_(k−1) / 2) (the rows of
/// Pascal's triangle mod 2).
#[inline]
pub fn sobol2(i: u64) -> (u64, u64) {
    let x = i.reverse_bits();
    let mut y = 0u64;
    let mut v = 1u64 << 63;
    let mut rest = i;
    while rest != 0 {
        if rest & 1 == 1 {
            y ^= v;
        }
        v ^= v >> 1;
        rest >>= 1;
    }
    (x, y)
}

/// The digits of [`sobol2`]`(i)` reversed (digit 1 in bit 0): dimension 0 is i itself and
/// dimension 1 the XOR of the reversed direction numbers of i's set bits, without a branch per
/// digit.
#[inline]
pub fn sobol2_reversed(i: u64) -> (u64, u64) {
    let mut y = 0u64;
    let mut rest = i;
    while rest != 0 {
        y ^= SOBOL_Y_REVERSED[rest.trailing_zeros() as usize];
        rest &= rest - 1;
    }
    (i, y)
}

/// The direction numbers of [`sobol2`]'s dimension 1, digits reversed: r_1 = 1 and
/// r_k = r_(k−1) ⊕ (r_(k−1) · 2).
const SOBOL_Y_REVERSED: [u64; 64] = {
    let mut t = [0u64; 64];
    let mut r = 1u64;
    let mut k = 0;
    while k < 64 {
        t[k] = r;
        r ^= r << 1;
        k += 1;
    }
    t
};

/// A nested uniform scramble of the 64-digit fraction `x`, drawn from `seed`. In bit-reversed
/// order (most significant digit first in bit 0) digit d is flipped by a function of digits
/// 0..d only: adding the seed (the carry moves toward later digits) and x ⊕= x·c for even c
/// (bit d of x·c depends on bits below d) both have that form, and so has their composition.
#[inline]
pub fn scramble(x: u64, seed: u64) -> u64 {
    scramble_reversed(x.reverse_bits(), seed).reverse_bits()
}

/// [`scramble`] on digit-reversed fractions: `scramble(x, seed)` is
/// `scramble_reversed(x.reverse_bits(), seed).reverse_bits()`.
#[inline]
pub fn scramble_reversed(mut r: u64, seed: u64) -> u64 {
    r = r.wrapping_add(seed);
    let c1 = (seed.rotate_left(17) ^ 0x9E37_79B9_7F4A_7C15) << 1;
    let c2 = (seed.rotate_left(41) ^ 0xD1B5_4A32_D192_ED03) << 1;
    let c3 = (seed.rotate_left(7) ^ 0x8CB9_2BA7_2F3D_8DD7) << 1;
    r ^= r.wrapping_mul(c1);
    r ^= r.wrapping_mul(c2);
    r = r.wrapping_add(seed.rotate_left(32));
    r ^= r.wrapping_mul(c3);
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every aligned block of 2^m points of the scrambled sequence is a (0, m, 2)-net: each of
    /// the 2^m boxes 2^−k × 2^−(m−k) holds exactly one point, for every k. (This fails for a
    /// scramble that is not nested, e.g. a plain hash of the digits.)
    #[test]
    fn scrambled_sobol_blocks_are_nets() {
        for seed in [1u64, 0xDEAD_BEEF, u64::MAX] {
            let p = StartPoints::new(Sampling::Sobol, 1 << 12, 1, seed, 3);
            for m in [4u32, 7, 10] {
                let n = 1u64 << m;
                for block in [0u64, 1, 3] {
                    let pts: Vec<(f64, f64)> = (block * n..(block + 1) * n)
                        .map(|g| p.point(g, 0.0, 0.0))
                        .collect();
                    for k in 0..=m {
                        let mut seen = vec![false; n as usize];
                        for &(x, y) in &pts {
                            let cx = (x * (1u64 << k) as f64) as u64;
                            let cy = (y * (1u64 << (m - k)) as f64) as u64;
                            let cell = (cx << (m - k) | cy) as usize;
                            assert!(!seen[cell], "seed {seed} m {m} block {block} k {k}");
                            seen[cell] = true;
                        }
                    }
                }
            }
        }
    }

    /// The digit-reversed sequence is the sequence, reversed, for small and large indices.
    #[test]
    fn reversed_sobol_is_sobol_reversed() {
        let big = (0..64).map(|k| (1u64 << k) | 0x5555_5555_5555_5555 >> (63 - k));
        for i in (0..5000u64).chain(big).chain([u64::MAX]) {
            let (x, y) = sobol2(i);
            assert_eq!(
                sobol2_reversed(i),
                (x.reverse_bits(), y.reverse_bits()),
                "i = {i}"
            );
        }
    }

    /// The permutation is one, for lengths that are and are not powers of two.
    #[test]
    fn permute_is_a_permutation() {
        for l in [1u64, 2, 3, 7, 8, 100, 1000] {
            for key in [0u64, 5, u64::MAX] {
                let mut seen = vec![false; l as usize];
                for i in 0..l {
                    let p = permute(i, l, key) as usize;
                    assert!(!seen[p], "l {l} key {key}");
                    seen[p] = true;
                }
            }
        }
    }

    /// The scramble is a bijection of the first digits: 2^16 distinct inputs stay distinct in
    /// their top 16 digits (a nested scramble permutes each level's intervals).
    #[test]
    fn scramble_permutes_intervals() {
        let mut seen = vec![false; 1 << 16];
        for i in 0..1u64 << 16 {
            let s = scramble(i << 48, 42) >> 48;
            assert!(!seen[s as usize]);
            seen[s as usize] = true;
        }
    }

    /// Each point is uniform over the scrambles: over 4000 seeds the first point's x and y
    /// have mean 1/2 and variance 1/12 within 4.5 standard errors (α ≈ 1e−5 each).
    #[test]
    fn scrambled_points_are_uniform() {
        let n = 4000;
        for g in [0u64, 5] {
            let (mut sx, mut sy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0);
            for seed in 0..n {
                let (x, y) = StartPoints::new(Sampling::Sobol, 64, 1, seed, 0).point(g, 0.0, 0.0);
                sx += x;
                sy += y;
                sxx += x * x;
                syy += y * y;
            }
            let nf = n as f64;
            let tol = 4.5 * (1.0f64 / 12.0 / nf).sqrt();
            assert!((sx / nf - 0.5).abs() < tol, "x mean {}", sx / nf);
            assert!((sy / nf - 0.5).abs() < tol, "y mean {}", sy / nf);
            // Var of u² is 4/45: the second moment 1/3 within 4.5 of its standard errors.
            let tol2 = 4.5 * (4.0f64 / 45.0 / nf).sqrt();
            assert!((sxx / nf - 1.0 / 3.0).abs() < tol2);
            assert!((syy / nf - 1.0 / 3.0).abs() < tol2);
        }
    }

    /// A stratified replicate puts exactly one point in each stratum, inside the tile, and the
    /// rays dealt to each replicate add up to the beam's.
    #[test]
    fn stratified_fills_each_stratum_once() {
        let rays = 3 * 1000 + 2;
        let p = StartPoints::new(Sampling::Stratified, rays, 3, 9, 1);
        let total: u64 = (0..3).map(|j| p.replicate_rays(j)).sum();
        assert_eq!(total, rays);
        for j in 0..3 {
            let n = p.replicate_rays(j);
            let (kx, ky) = strata(n);
            assert!(kx * ky <= n && (kx + 1) * (n / (kx + 1)) <= n);
            let mut count = vec![0u32; (kx * ky) as usize];
            let mut outside = 0;
            for g in (j..rays).step_by(3) {
                let (x, y) = p.point(g, 0.999_999_999, 0.5);
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
                if g / 3 < kx * ky {
                    let c = ((y * ky as f64) as u64 * kx + (x * kx as f64) as u64) as usize;
                    count[c] += 1;
                } else {
                    outside += 1;
                }
            }
            assert!(count.iter().all(|&c| c == 1), "replicate {j}");
            assert_eq!(outside, n - kx * ky);
            // Multi-jittered: x and y alone each put one point in each of kx·ky intervals.
            let m = kx * ky;
            for axis in 0..2 {
                let mut seen = vec![false; m as usize];
                for g in (j..rays).step_by(3).filter(|g| g / 3 < m) {
                    let (x, y) = p.point(g, 0.5, 0.5);
                    let c = ((if axis == 0 { x } else { y }) * m as f64) as usize;
                    assert!(!seen[c], "replicate {j} axis {axis}");
                    seen[c] = true;
                }
            }
        }
        for n in [1u64, 2, 3, 4, 99, 100, 101, 1 << 19] {
            let (kx, ky) = strata(n);
            assert!(kx * kx <= n && (kx + 1) * (kx + 1) > n && kx * ky <= n && kx * (ky + 1) > n);
        }
    }

    /// The Sobol digits are those of the sequence's definition for the first points.
    #[test]
    fn sobol_first_points() {
        let f = |i| {
            let (x, y) = sobol2(i);
            (unit(x), unit(y))
        };
        assert_eq!(f(0), (0.0, 0.0));
        assert_eq!(f(1), (0.5, 0.5));
        assert_eq!(f(2), (0.25, 0.75));
        assert_eq!(f(3), (0.75, 0.25));
        assert_eq!(f(4), (0.125, 0.625));
    }
}
