//! Least-squares fits of the reference models to judged bins.
//!
//! Every fit minimises the projected-solid-angle-weighted squared relative error
//!
//!   S = Σ_bins Ω⊥ ((f_model − f_sim)/f_sim)² = Σ w (f_model − f_sim)², w = Ω⊥/f_sim²,
//!
//! the square of the reported relative RMS error times Σ Ω⊥, so the fit minimises exactly the
//! error it is judged by. Dividing by f_sim (not by the model) keeps S quadratic in the linear
//! parameters; its price is a bias of order σ_rel² (the relative noise per bin squared, ≤ 1 % at
//! ≥ 100 rays) toward low values, well below the model errors it is used to measure.
//!
//! Parametrisation keeps every parameter valid: the linear weights k_d, k_s ≥ 0 are solved in
//! closed form for each trial of the nonlinear parameter (variable projection: a 2 × 2 weighted
//! least-squares problem, with the best one-term solution when the unconstrained one has a
//! negative weight), and the one nonlinear parameter (the Phong / Blinn-Phong exponent n, or the
//! microfacet α) is searched in its logarithm: first on a coarse grid over the whole valid range
//! (so a local minimum cannot trap the search), then refined by Nelder-Mead (`argmin`) from the
//! best grid point, and clamped to the range.

use super::bins::BinSet;
use crate::analytic::Brdf;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// Range of the searched logarithm and grid points on it.
#[derive(Debug, Clone, Copy)]
pub struct Search {
    pub lo: f64,
    pub hi: f64,
    pub grid: usize,
}

/// Phong / Blinn-Phong exponent: 0.1 to 10⁵.
pub const EXPONENT_SEARCH: Search = Search {
    lo: -std::f64::consts::LN_10,
    hi: 11.512_925_464_970_229,
    grid: 28,
};

/// Microfacet α: 0.003 to 4.
pub const ALPHA_SEARCH: Search = Search {
    lo: -5.809_142_990_314_028,
    hi: 1.386_294_361_119_890_6,
    grid: 24,
};

/// Result of a fit: the nonlinear parameter, the linear weights and S.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fitted {
    pub param: f64,
    pub kd: f64,
    pub ks: f64,
    pub cost: f64,
    /// Whether the nonlinear parameter ended at an end of its search range (then the best fit
    /// may lie beyond it, and the parameter says only "at least" or "at most").
    pub at_bound: Option<SearchEnd>,
}

/// An end of a parameter's search range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchEnd {
    Lower,
    Upper,
}

impl Search {
    /// The range's ends in the parameter itself (not its logarithm).
    pub fn range(&self) -> (f64, f64) {
        (self.lo.exp(), self.hi.exp())
    }

    /// Which end, if any, the parameter `p` lies at (within 1e-9 of the logarithmic range).
    pub fn end_of(&self, p: f64) -> Option<SearchEnd> {
        let x = p.ln();
        let tol = 1e-9 * (self.hi - self.lo);
        if x <= self.lo + tol {
            Some(SearchEnd::Lower)
        } else if x >= self.hi - tol {
            Some(SearchEnd::Upper)
        } else {
            None
        }
    }
}

/// Σ w (k_d/π + k_s g − y)² minimised over k_d, k_s ≥ 0 (each optional): returns (k_d, k_s, S).
fn linear_weights(
    sets: &[&BinSet],
    lobes: &[Vec<f64>],
    use_kd: bool,
    use_ks: bool,
) -> (f64, f64, f64) {
    // Sums of w a², w a g, w g², w a y, w g y, w y² with a = 1/π.
    let (mut aa, mut ag, mut gg, mut ay, mut gy, mut yy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (s, g) in sets.iter().zip(lobes) {
        for ((&gi, &y), &o) in g.iter().zip(&s.value).zip(&s.omega) {
            let w = o / (y * y);
            let (a, gi) = (FRAC_1_PI, if use_ks { gi } else { 0.0 });
            aa += w * a * a;
            ag += w * a * gi;
            gg += w * gi * gi;
            ay += w * a * y;
            gy += w * gi * y;
            yy += w * y * y;
        }
    }
    let cost = |kd: f64, ks: f64| {
        (yy - 2.0 * kd * ay - 2.0 * ks * gy + kd * kd * aa + 2.0 * kd * ks * ag + ks * ks * gg)
            .max(0.0)
    };
    let mut best = (0.0, 0.0, cost(0.0, 0.0));
    let mut consider = |kd: f64, ks: f64| {
        if kd >= 0.0 && ks >= 0.0 && kd.is_finite() && ks.is_finite() {
            let c = cost(kd, ks);
            if c < best.2 {
                best = (kd, ks, c);
            }
        }
    };
    if use_kd && aa > 0.0 {
        consider(ay / aa, 0.0);
    }
    if use_ks && gg > 0.0 {
        consider(0.0, gy / gg);
    }
    let det = aa * gg - ag * ag;
    if use_kd && use_ks && det > 1e-300 * aa * gg {
        consider((ay * gg - gy * ag) / det, (gy * aa - ay * ag) / det);
    }
    best
}

/// Lambert: k_d = π Σ w y / Σ w, in closed form.
pub fn fit_lambert(sets: &[&BinSet]) -> Fitted {
    let empty: Vec<Vec<f64>> = sets.iter().map(|s| vec![0.0; s.len()]).collect();
    let (kd, _, cost) = linear_weights(sets, &empty, true, false);
    Fitted {
        param: f64::NAN,
        kd,
        ks: 0.0,
        cost,
        at_bound: None,
    }
}

/// A lobe-plus-diffuse model k_d/π + k_s lobe(n): `lobe(n)` builds the unit lobe (k_d = 0,
/// k_s = 1) for exponent n. Searches n (in log) with k_d, k_s solved at each trial.
pub fn fit_lobe<B, F>(sets: &[&BinSet], lobe: F) -> Fitted
where
    B: Brdf + Sync,
    F: Fn(f64) -> B + Sync,
{
    let eval = |log_n: f64| {
        let m = lobe(log_n.exp());
        let g: Vec<Vec<f64>> = sets.par_iter().map(|s| s.fit_averages(&m)).collect();
        let (kd, ks, cost) = linear_weights(sets, &g, true, true);
        Fitted {
            param: log_n.exp(),
            kd,
            ks,
            cost,
            at_bound: None,
        }
    };
    search(EXPONENT_SEARCH, eval)
}

/// A model with one parameter α and nothing else fitted (reflectance from the material).
pub fn fit_alpha<B, F>(sets: &[&BinSet], model: F) -> Fitted
where
    B: Brdf + Sync,
    F: Fn(f64) -> B + Sync,
{
    let eval = |log_a: f64| {
        let m = model(log_a.exp());
        let cost: f64 = sets
            .par_iter()
            .map(|s| {
                let p = s.fit_averages(&m);
                (0..s.len())
                    .map(|i| s.omega[i] * ((p[i] - s.value[i]) / s.value[i]).powi(2))
                    .sum::<f64>()
            })
            .sum();
        Fitted {
            param: log_a.exp(),
            kd: 0.0,
            ks: 0.0,
            cost,
            at_bound: None,
        }
    };
    search(ALPHA_SEARCH, eval)
}

/// Grid over [lo, hi], then Nelder-Mead from the best grid point.
fn search(s: Search, eval: impl Fn(f64) -> Fitted) -> Fitted {
    let step = (s.hi - s.lo) / (s.grid - 1) as f64;
    let mut best = eval(s.lo);
    let mut best_x = s.lo;
    for k in 1..s.grid {
        let x = s.lo + step * k as f64;
        let f = eval(x);
        if f.cost < best.cost {
            best = f;
            best_x = x;
        }
    }
    let problem = Problem {
        eval: &eval,
        lo: s.lo,
        hi: s.hi,
    };
    let simplex = vec![vec![best_x], vec![(best_x + step / 2.0).min(s.hi)]];
    let refined = NelderMead::new(simplex)
        .with_sd_tolerance(1e-12)
        .ok()
        .and_then(|solver| {
            Executor::new(problem, solver)
                .configure(|st| st.max_iters(60))
                .run()
                .ok()
        })
        .and_then(|r| r.state().get_best_param().map(|p| p[0]));
    if let Some(x) = refined {
        let f = eval(x.clamp(s.lo, s.hi));
        if f.cost < best.cost {
            best = f;
        }
    }
    best.at_bound = s.end_of(best.param);
    best
}

struct Problem<'a, F> {
    eval: &'a F,
    lo: f64,
    hi: f64,
}

impl<F: Fn(f64) -> Fitted> CostFunction for Problem<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        let x = p[0];
        // Outside the valid range: the boundary's cost plus a penalty that grows outward.
        let c = x.clamp(self.lo, self.hi);
        Ok((self.eval)(c).cost * (1.0 + (x - c).abs()))
    }
}
