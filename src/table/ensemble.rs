//! Mean and spread over an ensemble's realizations of one incident direction's estimates.
//!
//! Realization r of a scene is an independent tile of the same statistics traced with its own
//! rays (`n_r` of them). Its tally gives per-bin estimates f_r (1/sr) with ray-only standard
//! errors s_r. The ensemble estimate of a bin is the mean over the R realizations,
//!
//!   f = (1/R) Σ_r f_r,
//!
//! an unbiased estimate of the ensemble-average BRDF (each f_r is unbiased for its own tile).
//! Its standard error is estimated from the spread between realizations,
//!
//!   σ = √( Σ_r (f_r − f)² / (R (R − 1)) ),
//!
//! which holds ray noise and tile-to-tile variance together (each f_r differs from the
//! ensemble mean by both); and the ray-only error, the error the table would have if every
//! realization were the same tile, is
//!
//!   σ_ray = √(Σ_r s_r²) / R.
//!
//! With R = 1 there is no spread to estimate from: the standard error is the ray-only one, and
//! tile variance is not included. Means and spreads are accumulated with Welford's update in
//! realization order, so the result depends only on the realizations, never on threads.

use super::Tally;

/// Running per-bin means and spreads of an ensemble's realizations (one incident direction).
#[derive(Debug, Clone, PartialEq)]
pub struct Ensemble {
    /// Realizations added.
    pub realizations: usize,
    channels: usize,
    /// Mean BRDF per bin and channel (index bin × channels + channel).
    mean: Vec<f64>,
    /// Σ (f_r − mean)² per bin and channel (Welford's M2).
    m2: Vec<f64>,
    /// Σ s_r² per bin and channel.
    var_ray: Vec<f64>,
    albedo_mean: Vec<f64>,
    albedo_m2: Vec<f64>,
    albedo_var_ray: Vec<f64>,
    by_bounce_mean: Vec<f64>,
    /// Each realization's directional albedo per channel, in realization order.
    pub albedo_of: Vec<Vec<f64>>,
}

/// Degrees of freedom of the standard errors of a table of `realizations` tiles whose rays
/// were dealt into `replicates` replicates per tile: R − 1 for an ensemble (estimated from the
/// spread of R values), K − 1 for one tile traced in K replicates (a stratified or Sobol beam,
/// [`crate::table::replicates`]), infinite for one tile of independent rays (from its many
/// paths).
pub fn stderr_dof(realizations: usize, replicates: u32) -> f64 {
    if realizations > 1 {
        (realizations - 1) as f64
    } else if replicates > 1 {
        f64::from(replicates - 1)
    } else {
        f64::INFINITY
    }
}

/// Welford's update of (mean, M2) with the k-th value x.
#[inline]
fn welford(mean: &mut f64, m2: &mut f64, x: f64, k: f64) {
    let d = x - *mean;
    *mean += d / k;
    *m2 += d * (x - *mean);
}

impl Ensemble {
    /// An ensemble of one realization: `t`.
    pub fn of(t: &Tally) -> Self {
        let n = t.binning.len() * t.channels;
        let mut e = Self {
            realizations: 0,
            channels: t.channels,
            mean: vec![0.0; n],
            m2: vec![0.0; n],
            var_ray: vec![0.0; n],
            albedo_mean: vec![0.0; t.channels],
            albedo_m2: vec![0.0; t.channels],
            albedo_var_ray: vec![0.0; t.channels],
            by_bounce_mean: vec![0.0; t.by_bounce.len()],
            albedo_of: Vec::new(),
        };
        e.add(t);
        e
    }

    /// Adds the next realization's tally (same binning, channels and bounce limit).
    pub fn add(&mut self, t: &Tally) {
        assert_eq!(
            self.mean.len(),
            t.binning.len() * t.channels,
            "adding a realization of another binning or channel count"
        );
        assert_eq!(
            self.by_bounce_mean.len(),
            t.by_bounce.len(),
            "adding a realization of another max_bounces"
        );
        self.realizations += 1;
        let k = self.realizations as f64;
        let bins = t.binning.len();
        for bin in 0..bins {
            for c in 0..self.channels {
                let i = bin * self.channels + c;
                welford(&mut self.mean[i], &mut self.m2[i], t.brdf(bin, c), k);
                self.var_ray[i] += t.brdf_stderr(bin, c).powi(2);
            }
        }
        let (a, se) = (t.albedo(), t.albedo_stderr());
        for c in 0..self.channels {
            welford(&mut self.albedo_mean[c], &mut self.albedo_m2[c], a[c], k);
            self.albedo_var_ray[c] += se[c] * se[c];
        }
        for (m, x) in self.by_bounce_mean.iter_mut().zip(t.albedo_by_bounce()) {
            *m += (x - *m) / k;
        }
        self.albedo_of.push(a);
    }

    /// The ensemble of channels `k·c .. (k+1)·c` alone (as [`Tally::channel_group`]).
    pub fn channel_group(&self, k: usize, c: usize) -> Ensemble {
        let pick = |v: &[f64]| super::channel_group(v, self.channels, k, c);
        Ensemble {
            realizations: self.realizations,
            channels: c,
            mean: pick(&self.mean),
            m2: pick(&self.m2),
            var_ray: pick(&self.var_ray),
            albedo_mean: pick(&self.albedo_mean),
            albedo_m2: pick(&self.albedo_m2),
            albedo_var_ray: pick(&self.albedo_var_ray),
            by_bounce_mean: self.by_bounce_mean.clone(),
            albedo_of: self.albedo_of.iter().map(|a| pick(a)).collect(),
        }
    }

    fn spread(&self, m2: f64) -> f64 {
        let r = self.realizations as f64;
        (m2.max(0.0) / (r * (r - 1.0))).sqrt()
    }

    /// Mean BRDF (1/sr) of bin `bin`, channel `c`, over the realizations.
    pub fn brdf(&self, bin: usize, c: usize) -> f64 {
        self.mean[bin * self.channels + c]
    }

    /// Standard error (1/sr) of [`Ensemble::brdf`] from the spread between realizations (ray
    /// and tile noise). Needs at least 2 realizations (NaN with one).
    pub fn brdf_stderr(&self, bin: usize, c: usize) -> f64 {
        self.spread(self.m2[bin * self.channels + c])
    }

    /// Ray-only standard error (1/sr) of [`Ensemble::brdf`]: √(Σ s_r²)/R.
    pub fn brdf_stderr_ray(&self, bin: usize, c: usize) -> f64 {
        self.var_ray[bin * self.channels + c].sqrt() / self.realizations as f64
    }

    /// Mean directional albedo per channel.
    pub fn albedo(&self) -> Vec<f64> {
        self.albedo_mean.clone()
    }

    /// Standard error of [`Ensemble::albedo`] from the spread between realizations.
    pub fn albedo_stderr(&self) -> Vec<f64> {
        self.albedo_m2.iter().map(|&m| self.spread(m)).collect()
    }

    /// Ray-only standard error of [`Ensemble::albedo`].
    pub fn albedo_stderr_ray(&self) -> Vec<f64> {
        let r = self.realizations as f64;
        self.albedo_var_ray.iter().map(|v| v.sqrt() / r).collect()
    }

    /// Mean energy fraction (first channel) leaving after exactly 1, 2, … bounces.
    pub fn albedo_by_bounce(&self) -> Vec<f64> {
        self.by_bounce_mean.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::Binning;

    fn tally(hits: u64, launched: u64) -> Tally {
        let mut t = Tally::new(Binning::new(1, 2), 1, 2);
        t.counters.launched = launched;
        for _ in 0..hits {
            t.add_escaped(1, 1, &[1.0]);
        }
        t.counters.terminated = launched - hits;
        t
    }

    #[test]
    fn mean_and_spread_are_those_of_the_realizations() {
        let ts = [tally(10, 100), tally(30, 100), tally(20, 100)];
        let mut e = Ensemble::of(&ts[0]);
        for t in &ts[1..] {
            e.add(t);
        }
        let f: Vec<f64> = ts.iter().map(|t| t.brdf(1, 0)).collect();
        let mean = f.iter().sum::<f64>() / 3.0;
        let var = f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0;
        assert!((e.brdf(1, 0) - mean).abs() < 1e-14 * mean);
        assert!((e.brdf_stderr(1, 0) - (var / 3.0).sqrt()).abs() < 1e-12 * mean);
        let ray: f64 = ts.iter().map(|t| t.brdf_stderr(1, 0).powi(2)).sum();
        assert!((e.brdf_stderr_ray(1, 0) - ray.sqrt() / 3.0).abs() < 1e-15);
        assert_eq!(e.albedo_of.len(), 3);
        assert!((e.albedo()[0] - 0.2).abs() < 1e-15);
        assert_eq!(e.brdf(0, 0), 0.0);
        assert_eq!(e.brdf_stderr(0, 0), 0.0);
    }

    #[test]
    fn one_realization_is_its_tally() {
        let t = tally(25, 100);
        let e = Ensemble::of(&t);
        assert_eq!(e.brdf(1, 0), t.brdf(1, 0));
        assert_eq!(e.brdf_stderr_ray(1, 0), t.brdf_stderr(1, 0));
        assert_eq!(e.albedo(), t.albedo());
        assert!(e.brdf_stderr(1, 0).is_nan());
    }
}
