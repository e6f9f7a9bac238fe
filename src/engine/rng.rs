//! Deterministic random streams. Every work item derives its own generator from the scene seed
//! and its indices, so results do not depend on scheduling or thread count.

use rand_pcg::Pcg64Mcg;

/// Stream tags: one per kind of work item, so two kinds never share a stream.
pub mod tag {
    /// Spectral amplitudes and phases of the heightfield.
    pub const SPECTRUM: u64 = 1;
    /// Sample point positions.
    pub const POINTS: u64 = 2;
    /// A chunk of beam rays: indices (incident direction, chunk).
    pub const BEAM: u64 = 3;
    /// Test and oracle rays.
    pub const TEST: u64 = 4;
    /// Path starts of a batch: indices (incident direction, batch).
    pub const STARTS: u64 = 5;
    /// Visibility samples of `microsurf check`: indices (direction).
    pub const CHECK: u64 = 6;
    /// The seed of an ensemble's realization: indices (realization).
    pub const REALIZATION: u64 = 7;
    /// A path's own numbers (a diffuse facet's directions): keys of (direction, chunk, path).
    pub const PATH: u64 = 8;
    /// A chunk of walks on the Smith microsurface (`analytic::heitz`): indices (direction,
    /// chunk).
    pub const SMITH_WALK: u64 = 9;
    /// The scrambles of a stratified or Sobol beam: indices (incident direction), then
    /// (replicate).
    pub const SCRAMBLE: u64 = 10;
    /// The beam of an accuracy study's independent reference run: no indices.
    pub const REFERENCE: u64 = 11;
}

/// The seed of realization `r` of a scene seeded `seed`: `seed` itself for realization 0 (so a
/// one-tile scene is what it always was), else a seed drawn from its own stream of (`seed`, r).
/// Every stream of realization r (spectrum, points, beam) derives from this seed, so any subset
/// of an ensemble's realizations can be simulated on its own.
pub fn realization_seed(seed: u64, r: usize) -> u64 {
    use rand::RngExt;
    if r == 0 {
        seed
    } else {
        stream(seed, tag::REALIZATION, &[r as u64]).random()
    }
}

/// The key of one path's own random numbers: path `i` of chunk `chunk` of incident direction
/// `index`, in the beam of `seed` (see [`path_uniforms`]).
pub fn path_key(seed: u64, index: u64, chunk: u64, i: u64) -> u64 {
    mix(mix(mix(seed ^ mix(tag::PATH)) ^ index) ^ mix(chunk) ^ i.rotate_left(32))
}

/// Two uniform numbers in [0, 1) for bounce `bounce` of the path keyed `key`: a counter-based
/// draw (SplitMix64 of key and bounce), so a path's numbers do not depend on how the paths of a
/// chunk are interleaved.
#[inline]
pub fn path_uniforms(key: u64, bounce: u32) -> (f64, f64) {
    let a = mix(key ^ mix(u64::from(bounce)));
    let b = mix(a);
    let unit = |z: u64| (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    (unit(a), unit(b))
}

/// A 64-bit key for work item `indices` of kind `tag` under `seed` (a counter-based hash, where
/// a value rather than a stream is needed: a replicate's scramble).
pub fn stream_key(seed: u64, tag: u64, indices: &[u64]) -> u64 {
    let mut a = mix(seed ^ mix(tag));
    for &i in indices {
        a = mix(a ^ mix(i));
    }
    a
}

/// SplitMix64 finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator for work item `indices` of kind `tag` under `seed`.
pub fn stream(seed: u64, tag: u64, indices: &[u64]) -> Pcg64Mcg {
    let mut a = mix(seed ^ mix(tag));
    let mut b = mix(a ^ 0x5851_F42D_4C95_7F2D);
    for &i in indices {
        a = mix(a ^ mix(i));
        b = mix(b.wrapping_add(a) ^ i.rotate_left(17));
    }
    // Pcg64Mcg needs an odd state; the low bit is forced.
    Pcg64Mcg::new(((a as u128) << 64 | b as u128) | 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_by_index_and_repeat_by_value() {
        let x: u64 = stream(1, tag::BEAM, &[0, 0]).random();
        let y: u64 = stream(1, tag::BEAM, &[0, 1]).random();
        let z: u64 = stream(1, tag::BEAM, &[1, 0]).random();
        let w: u64 = stream(1, tag::BEAM, &[0, 0]).random();
        assert_ne!(x, y);
        assert_ne!(x, z);
        assert_ne!(y, z);
        assert_eq!(x, w);
    }
}
