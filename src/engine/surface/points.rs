//! Sample-point patterns on the unit torus.
//!
//! Positions are quantised to multiples of 2⁻²⁶ so that integer translations of them (the
//! periodic copies the mesh and the tracer use) are exact in f64.

use super::Pattern;
use crate::rng;
use rand::RngExt;

/// Quantisation step of point coordinates: 2⁻²⁶ ≈ 1.5e-8 torus units.
pub const QUANTUM: f64 = 1.0 / (1u64 << 26) as f64;
/// Number of quanta per torus unit.
pub const QUANTA: i64 = 1 << 26;

/// Wraps a coordinate into [0, 1) and rounds it to the nearest multiple of [`QUANTUM`]
/// (a value that rounds up to 1 wraps to 0). Returns the integer number of quanta.
#[inline]
pub fn quantize(x: f64) -> i64 {
    let w = x - x.floor();
    let q = (w * QUANTA as f64).round() as i64;
    q.rem_euclid(QUANTA)
}

/// `count` points in `pattern`, deterministic in `seed`, already quantised.
///
/// `Jittered` splits the torus into `rows = round(√count)` rows of equal height; row `j` holds
/// `count / rows` or one more equal cells, and each cell gets one uniform point, so every cell has
/// area within a factor (1 ± 1/√count) of 1/count and the point count is exact.
pub fn generate(pattern: Pattern, count: usize, seed: u64) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(count);
    match pattern {
        Pattern::Uniform => {
            let mut r = rng::stream(seed, rng::tag::POINTS, &[0]);
            for _ in 0..count {
                let x: f64 = r.random();
                let y: f64 = r.random();
                out.push([x, y]);
            }
        }
        Pattern::Jittered => {
            let rows = ((count as f64).sqrt().round() as usize).max(1);
            let base = count / rows;
            let extra = count % rows;
            for j in 0..rows {
                let mut r = rng::stream(seed, rng::tag::POINTS, &[1, j as u64]);
                let n = base + usize::from(j < extra);
                for i in 0..n {
                    let x = (i as f64 + r.random::<f64>()) / n as f64;
                    let y = (j as f64 + r.random::<f64>()) / rows as f64;
                    out.push([x, y]);
                }
            }
        }
    }
    for p in &mut out {
        *p = [
            quantize(p[0]) as f64 * QUANTUM,
            quantize(p[1]) as f64 * QUANTUM,
        ];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_give_exact_counts_inside_the_tile() {
        for &n in &[1usize, 2, 3, 10, 99, 1000, 4097] {
            for pat in [Pattern::Uniform, Pattern::Jittered] {
                let p = generate(pat, n, 5);
                assert_eq!(p.len(), n);
                assert!(
                    p.iter()
                        .all(|q| (0.0..1.0).contains(&q[0]) && (0.0..1.0).contains(&q[1]))
                );
                assert!(p.iter().all(|q| (q[0] / QUANTUM).fract() == 0.0));
            }
        }
    }

    #[test]
    fn jittered_points_are_stratified() {
        // 10 000 points in 100 rows: each row of height 0.01 holds exactly 100 points.
        let p = generate(Pattern::Jittered, 10_000, 9);
        let mut rows = vec![0usize; 100];
        for q in &p {
            rows[(q[1] * 100.0) as usize] += 1;
        }
        assert!(rows.iter().all(|&c| c == 100), "{rows:?}");
    }

    #[test]
    fn quantize_wraps_and_rounds() {
        assert_eq!(quantize(0.0), 0);
        assert_eq!(quantize(1.0), 0);
        assert_eq!(quantize(-0.25), 3 * QUANTA / 4);
        assert_eq!(quantize(1.0 - 1e-12), 0);
    }
}
