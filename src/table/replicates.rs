//! Standard errors from independent replicates, for beams whose rays are not independent
//! (stratified or Sobol starts, `beam.sampling`).
//!
//! The N rays of one incident direction (of one realization) are dealt into K replicates,
//! ray g into replicate g mod K, so replicate j has n_j rays (⌊N/K⌋ or one more). The tally
//! keeps, after its own channels, one more group of channels per replicate holding the sums
//! S_j of that replicate's rays alone. A bin's estimate is the mean over all rays, m = S/N with
//! S = Σ_j S_j; its variance is estimated by the ratio (cluster) estimator over replicates,
//!
//!   V = K/(K − 1) · Σ_j (S_j − n_j m)² / N²,
//!
//! which is the sample variance of the replicate means over K when every n_j is equal
//! (Cochran 1977, *Sampling Techniques*, §6.10 and §11.2). The replicates are independent and
//! identically distributed, so V is unbiased there and stays honest however much the
//! stratification reduces the variance within a replicate. It has K − 1 degrees of freedom per
//! bin.
//!
//! [`fold`] turns such a tally into a plain one: the replicate groups are dropped and the total
//! channels' Σw² is replaced by the value S²/N + N(N − 1)V for which the plain formula
//! ([`Tally::brdf_stderr`]) gives √V, so everything downstream of a tally (tables, ensembles,
//! comparisons) reads replicate errors without knowing how they were made. The order channels
//! of `table.orders` keep Σw², an error that ignores the stratification.

use super::Tally;

/// Rays g < `rays` with g mod `replicates` = `j`: the rays of replicate j.
pub fn replicate_rays(rays: u64, replicates: u64, j: u64) -> u64 {
    let k = replicates.max(1);
    rays / k + u64::from(j < rays % k)
}

/// The tally `t`, whose channels are `groups` groups of `c` followed by `replicates` replicate
/// groups of `c`, as a plain tally of the `groups` groups alone with replicate errors on group
/// 0 (see the module docs). With `replicates` ≤ 1 the tally is returned as it is.
///
/// Panics when `t.channels` is not c·(groups + replicates).
pub fn fold(t: &Tally, c: usize, groups: usize, replicates: usize) -> Tally {
    if replicates <= 1 {
        return t.clone();
    }
    let all = groups + replicates;
    assert_eq!(t.channels, c * all, "tally channels against its groups");
    let keep = c * groups;
    let pick = |v: &[f64]| -> Vec<f64> {
        v.chunks_exact(t.channels)
            .flat_map(|b| b[..keep].iter().copied())
            .collect()
    };
    let n = t.counters.launched as f64;
    let k = replicates as u64;
    let sizes: Vec<f64> = (0..k)
        .map(|j| replicate_rays(t.counters.launched, k, j) as f64)
        .collect();
    // Σw² that gives the replicate variance of a total with sum `s` whose replicate j sums to
    // `s_j(j)`.
    let equivalent = |s: f64, s_j: &dyn Fn(usize) -> f64| -> f64 {
        if n < 2.0 {
            return 0.0;
        }
        let m = s / n;
        let ss: f64 = (0..replicates)
            .zip(&sizes)
            .map(|(j, &nj)| (s_j(j) - nj * m).powi(2))
            .sum();
        let v = replicates as f64 / (replicates as f64 - 1.0) * ss / (n * n);
        s * s / n + n * (n - 1.0) * v
    };
    let mut sum_w2 = pick(&t.sum_w2);
    for (row, out) in t
        .sum_w
        .chunks_exact(t.channels)
        .zip(sum_w2.chunks_exact_mut(keep))
    {
        for ch in 0..c {
            out[ch] = equivalent(row[ch], &|j| row[(groups + j) * c + ch]);
        }
    }
    let mut albedo_w2 = t.albedo_w2[..keep].to_vec();
    for (ch, out) in albedo_w2.iter_mut().enumerate().take(c) {
        *out = equivalent(t.albedo_w[ch], &|j| t.albedo_w[(groups + j) * c + ch]);
    }
    Tally {
        binning: t.binning,
        channels: keep,
        sum_w: pick(&t.sum_w),
        sum_w2,
        rays: t.rays.clone(),
        albedo_w: t.albedo_w[..keep].to_vec(),
        albedo_w2,
        by_bounce: t.by_bounce.clone(),
        counters: t.counters,
        edge_skips: t.edge_skips,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::Binning;

    /// With equal replicates the folded error is the sample spread of the replicate means over
    /// √K, and the plain Σw² error is what the tally had before for independent rays.
    #[test]
    fn folded_error_is_the_replicate_spread() {
        let binning = Binning::new(1, 1);
        let (c, k) = (1usize, 4usize);
        let mut t = Tally::new(binning, c * (1 + k), 1);
        // 8 rays, replicate j = g mod 4; weights per ray.
        let w = [1.0, 2.0, 0.0, 4.0, 1.0, 0.0, 3.0, 0.5];
        for (g, &x) in w.iter().enumerate() {
            let mut wide = vec![0.0; 1 + k];
            wide[0] = x;
            wide[1 + g % k] = x;
            t.add_escaped(0, 1, &wide);
        }
        t.counters.launched = 8;
        let f = fold(&t, c, 1, k);
        assert_eq!(f.channels, 1);
        let means: Vec<f64> = (0..k).map(|j| (w[j] + w[j + 4]) / 2.0).collect();
        let mbar = means.iter().sum::<f64>() / k as f64;
        let var = means.iter().map(|m| (m - mbar).powi(2)).sum::<f64>() / (k as f64 - 1.0);
        let want = (var / k as f64).sqrt();
        let got = f.brdf_stderr(0, 0) * binning.projected_solid_angle(0);
        assert!((got - want).abs() < 1e-12 * want, "{got} against {want}");
        let ga = f.albedo_stderr()[0];
        assert!((ga - want).abs() < 1e-12 * want, "{ga} against {want}");
        assert_eq!(f.sum_w, vec![w.iter().sum::<f64>()]);
    }
}
