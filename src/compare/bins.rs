//! The bins a comparison judges ([`BinSet`]) and the bins the fits use ([`FitSet`]).
//!
//! A bin is *judged* when it rests on at least `min_rays` paths (default 100, as in
//! [`crate::stats::DEFAULT_MIN_RAYS`]), its standard error is positive and its value is positive:
//! below ~100 paths the estimate and its error are too noisy to weigh a relative error by. The
//! reported errors (`rel_rms`, `chi2_per_dof`, `bins`) are taken over the judged bins.
//!
//! The fits use *every* bin of each incident direction ([`FitSet`]), empty ones included, as
//! energies P = f Ω⊥ ([`super::fit`] says why). A model's bin average ∫_bin f cos θo dωo / Ω⊥ is
//! taken there with the n × n midpoint rule in (sin²θo, φo) — exactly
//! [`crate::analytic::bin_average`] with `n` nodes, but with the outgoing directions computed
//! once per bin instead of at every evaluation (a unit test checks the two agree). The final
//! errors are re-evaluated on the judged bins with a finer rule through
//! [`crate::analytic::bin_average_with`].

use crate::analytic::{BinRule, Brdf, bin_average_with};
use crate::report::IncidentTable;
use crate::table::Binning;
use glam::DVec3;
use rayon::prelude::*;

/// The judged bins of one incident direction.
#[derive(Debug, Clone)]
pub struct BinSet {
    /// Direction toward the light.
    pub wi: DVec3,
    /// Table bin indices (θ row × phi_bins + φ column).
    pub bins: Vec<usize>,
    /// Simulated BRDF (1/sr) of each bin, the chosen channel.
    pub value: Vec<f64>,
    /// Its standard error (1/sr).
    pub stderr: Vec<f64>,
    /// Paths behind each bin.
    pub rays: Vec<u64>,
    /// Projected solid angle Ω⊥ of each bin.
    pub omega: Vec<f64>,
}

impl BinSet {
    /// The bins of `inc` (channel `channel`) with at least `min_rays` paths, a positive value and
    /// a positive standard error.
    pub fn new(inc: &IncidentTable, binning: &Binning, channel: usize, min_rays: u64) -> Self {
        let mut s = Self {
            wi: incident_direction(inc),
            bins: vec![],
            value: vec![],
            stderr: vec![],
            rays: vec![],
            omega: vec![],
        };
        for bin in 0..binning.len() {
            let (v, e, r) = (
                inc.brdf(bin, channel),
                inc.stderr(bin, channel),
                inc.rays[bin],
            );
            let usable = v > 0.0 && e > 0.0 && v.is_finite() && e.is_finite();
            if r < min_rays || !usable {
                continue;
            }
            s.bins.push(bin);
            s.value.push(v);
            s.stderr.push(e);
            s.rays.push(r);
            s.omega
                .push(binning.projected_solid_angle(bin / binning.phi_bins));
        }
        s
    }

    /// Number of judged bins.
    pub fn len(&self) -> usize {
        self.bins.len()
    }

    /// True when no bin is judged.
    pub fn is_empty(&self) -> bool {
        self.bins.is_empty()
    }

    /// The model's bin averages with `rule`, one per judged bin.
    pub fn averages_with<B: Brdf + ?Sized>(
        &self,
        model: &B,
        binning: &Binning,
        rule: BinRule,
    ) -> Vec<f64> {
        self.bins
            .iter()
            .map(|&b| bin_average_with(model, self.wi, binning, b, rule))
            .collect()
    }
}

fn incident_direction(inc: &IncidentTable) -> DVec3 {
    crate::analytic::direction(
        inc.incident.theta_i_deg.to_radians(),
        inc.incident.phi_i_deg.to_radians(),
    )
}

/// Every bin of one incident direction, as energies, with the fit rule's nodes: what the fits
/// see ([`super::fit`]).
#[derive(Debug, Clone)]
pub struct FitSet {
    /// Direction toward the light.
    pub wi: DVec3,
    /// Projected solid angle Ω⊥ of each bin (every bin of the table, in table order).
    pub omega: Vec<f64>,
    /// Simulated energy fraction P_s = f_sim Ω⊥ of each bin (0 for an empty bin, and for a value
    /// that is not a finite number ≥ 0).
    pub energy: Vec<f64>,
    /// Its standard error, σ_f Ω⊥ (0 where the table's is not a finite number ≥ 0).
    pub sigma: Vec<f64>,
    /// Outgoing directions of the fit rule, `nodes_per_bin` per bin, bin-major.
    nodes: Vec<DVec3>,
    nodes_per_bin: usize,
}

/// Bins per parallel work item of [`FitSet::energies`].
const BINS_PER_TASK: usize = 256;

impl FitSet {
    /// Every bin of `inc` (channel `channel`), with `fit_nodes` × `fit_nodes` midpoint nodes per
    /// bin.
    pub fn new(inc: &IncidentTable, binning: &Binning, channel: usize, fit_nodes: usize) -> Self {
        let n = fit_nodes.max(1);
        let finite = |v: f64| if v.is_finite() && v > 0.0 { v } else { 0.0 };
        let mut s = Self {
            wi: incident_direction(inc),
            omega: Vec::with_capacity(binning.len()),
            energy: Vec::with_capacity(binning.len()),
            sigma: Vec::with_capacity(binning.len()),
            nodes: Vec::with_capacity(binning.len() * n * n),
            nodes_per_bin: n * n,
        };
        for bin in 0..binning.len() {
            let o = binning.projected_solid_angle(bin / binning.phi_bins);
            s.omega.push(o);
            s.energy.push(finite(inc.brdf(bin, channel)) * o);
            s.sigma.push(finite(inc.stderr(bin, channel)) * o);
            let (t0, t1) = binning.theta_edges(bin / binning.phi_bins);
            let (p0, p1) = binning.phi_edges(bin % binning.phi_bins);
            let (s0, s1) = (t0.sin().powi(2), t1.sin().powi(2));
            for ju in 0..n {
                let sq = s0 + (s1 - s0) * (ju as f64 + 0.5) / n as f64;
                let (st, ct) = (sq.sqrt(), (1.0 - sq).max(0.0).sqrt());
                for jv in 0..n {
                    let phi = p0 + (p1 - p0) * (jv as f64 + 0.5) / n as f64;
                    s.nodes.push(DVec3::new(st * phi.cos(), st * phi.sin(), ct));
                }
            }
        }
        s
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.omega.len()
    }

    /// True when the table has no bin.
    pub fn is_empty(&self) -> bool {
        self.omega.is_empty()
    }

    /// The model's bin averages with the fit rule (1/sr), one per bin.
    pub fn fit_averages<B: Brdf + Sync + ?Sized>(&self, model: &B) -> Vec<f64> {
        let w = 1.0 / self.nodes_per_bin as f64;
        self.nodes
            .par_chunks(self.nodes_per_bin * BINS_PER_TASK)
            .flat_map_iter(|task| {
                task.chunks(self.nodes_per_bin)
                    .map(|c| c.iter().map(|&wo| model.eval(self.wi, wo)).sum::<f64>() * w)
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// The model's bin energies P_m = (bin average) Ω⊥ with the fit rule, one per bin.
    pub fn energies<B: Brdf + Sync + ?Sized>(&self, model: &B) -> Vec<f64> {
        let mut e = self.fit_averages(model);
        for (e, o) in e.iter_mut().zip(&self.omega) {
            *e *= o;
        }
        e
    }
}

/// sqrt(Σ Ω⊥ ((f_model − f_sim)/f_sim)² / Σ Ω⊥) over several directions' judged bins
/// (`pred[k]` belongs to `sets[k]`). NaN when no bin is judged.
pub fn rel_rms(sets: &[&BinSet], pred: &[Vec<f64>]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (s, p) in sets.iter().zip(pred) {
        for ((pi, v), o) in p.iter().zip(&s.value).zip(&s.omega) {
            let r = (pi - v) / v;
            num += o * r * r;
            den += o;
        }
    }
    (num / den).sqrt()
}

/// The [`rel_rms`] a model equal to the truth would show, from the bins' standard errors alone:
/// sqrt(Σ Ω⊥ (σ/f_sim)² / Σ Ω⊥) over the judged bins, to leading order in σ/f (dividing by the
/// simulated value makes the truth's own error larger by a relative 3(σ/f)², about 7 % at
/// σ/f = 0.15). A fit error near it is as small as the table can tell apart from noise. NaN
/// when no bin is judged.
pub fn noise_rel_rms(sets: &[&BinSet]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for s in sets {
        for ((e, v), o) in s.stderr.iter().zip(&s.value).zip(&s.omega) {
            let r = e / v;
            num += o * r * r;
            den += o;
        }
    }
    (num / den).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::{Phong, bin_average};
    use crate::scene::Incident;
    use crate::table::Counters;

    #[test]
    fn the_noise_floor_is_the_error_of_the_truth_itself() {
        // Bins whose values scatter about the truth t by their stated standard errors (Gaussian,
        // 1 % to 5 %, seed 5): the truth's own rel_rms is the noise floor within 2 % (the
        // leading-order bias is under 0.5 % here; 20 000 bins make the spread about 0.5 %).
        use rand::RngExt;
        let mut rng = crate::engine::rng::stream(5, 0, &[]);
        let mut s = BinSet {
            wi: DVec3::Z,
            bins: vec![],
            value: vec![],
            stderr: vec![],
            rays: vec![],
            omega: vec![],
        };
        let mut truth = Vec::new();
        for k in 0..20_000 {
            let t = 0.1 + (k % 7) as f64;
            let rel = 0.01 + 0.04 * rng.random::<f64>();
            // Box–Muller.
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            let v = t * (1.0 + rel * z);
            if v <= 0.0 {
                continue;
            }
            s.bins.push(k);
            s.value.push(v);
            s.stderr.push(rel * t);
            s.rays.push(1000);
            s.omega.push(0.5 + (k % 3) as f64);
            truth.push(t);
        }
        let floor = noise_rel_rms(&[&s]);
        let own = rel_rms(&[&s], &[truth]);
        assert!((own / floor - 1.0).abs() < 0.02, "{own} against {floor}");
        assert!(noise_rel_rms(&[]).is_nan());
    }

    #[test]
    fn fit_rule_equals_the_analytic_midpoint_bin_average() {
        let b = Binning::new(6, 12);
        let n = b.len();
        let inc = IncidentTable {
            incident: Incident {
                theta_i_deg: 35.0,
                phi_i_deg: 10.0,
            },
            counters: Counters::default(),
            albedo: vec![1.0],
            albedo_stderr: vec![0.0],
            albedo_stderr_ray: vec![0.0],
            albedo_by_bounce: vec![],
            brdf: vec![0.3; n],
            stderr_ray: vec![0.01; n],
            stderr: vec![0.01; n],
            rays: (0..n as u64).map(|i| 50 + 10 * i).collect(),
            segments: 0,
            edge_skips: 0,
        };
        let s = BinSet::new(&inc, &b, 0, 100);
        assert_eq!(s.len(), (0..n).filter(|&i| 50 + 10 * i >= 100).count());
        let f = FitSet::new(&inc, &b, 0, 3);
        assert_eq!(f.len(), n);
        let m = Phong::normalized(0.2, 0.7, 15.0);
        let fit = f.fit_averages(&m);
        let energy = f.energies(&m);
        for bin in 0..n {
            let want = bin_average(&m, f.wi, &b, bin, 3);
            assert!(
                (fit[bin] - want).abs() <= 1e-12 * want.abs().max(1.0),
                "bin {bin}"
            );
            let o = b.projected_solid_angle(bin / b.phi_bins);
            assert!((energy[bin] - want * o).abs() <= 1e-12 * (want * o).max(1.0));
            assert!((f.energy[bin] - 0.3 * o).abs() <= 1e-15);
        }
    }
}
