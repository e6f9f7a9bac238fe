//! Fits of the reference models to a table: a symmetric χ² on bin energies, and the
//! parameters' standard errors.
//!
//! # The objective
//!
//! Every fit compares bin *energies*, the fraction of the incident power that leaves through
//! each bin: P_s = f_sim Ω⊥ (simulated) and P_m = f̄_model Ω⊥ (f̄ the model's bin average), over
//! **every** bin of the table for the scope's incident directions ([`FitSet`]), empty simulated
//! bins included, and minimises the symmetric χ² (triangular discrimination)
//!
//!   S = Σ_bins t(P_m, P_s),  t(P, y) = (P − y)² / (P + y)  (t = 0 when P + y = 0).
//!
//! Properties (y = P_s ≥ 0, P = P_m ≥ 0):
//! - **Bounded.** |P − y| ≤ P + y, so t ≤ P + y and S ≤ Σ P_m + Σ P_s, the two albedos summed
//!   over the scope's directions. A faint bin can contribute at most its own (small) energy, so
//!   the tail bins cannot dominate the fit as they do a relative error (which weighs a bin of
//!   1e-6 of the energy like the peak).
//! - **Every bin counts, no ray threshold.** An empty simulated bin contributes t(P, 0) = P:
//!   light the model puts where the simulation has none counts against it. Nothing depends on
//!   which bins pass a ray threshold, which is what made the old relative-error fit follow the
//!   ray count.
//! - **Converges with rays.** With N paths per direction, P_s = P̄ + ε with E ε = 0 and
//!   Var ε ≈ P̄/N (per-path weights ≤ 1). t is smooth in y for P + y > 0, so
//!   E S = S(P̄) + O(Σ_b Var ε_b t_yy) = S(P̄) + O(bins/N) (t_yy = 8P²/(P+y)³ ≤ 8/(P+y)), and S
//!   and its minimiser tend to those of the noise-free table: the fitted parameters converge
//!   as rays grow instead of drifting with the judged bins.
//! - **Pearson's χ².** For Poisson-like counts Var P_s ∝ P̄, and (P_m − P_s)² / ((P_m + P_s)/2)
//!   is Pearson's χ² with that variance estimated by the mean of model and simulation: 2 S is
//!   the χ² of the energies in units of one path, without the division by a noisy P_s alone
//!   (which blows up on faint bins) or by P_m alone (which rewards a model that lights nothing).
//! - **Convex in the linear weights.** With u = P + y, t = u − 4y + 4y²/u, so
//!   t_P = 1 − 4y²/u² and t_PP = 8y²/u³ ≥ 0: each term is convex in P, and P_m = k_d a_b + k_s g_b
//!   is linear in the weights (a_b = Ω⊥/π the energy of a unit Lambertian in bin b, g_b that of
//!   the unit lobe), so S is convex in (k_d, k_s).
//!
//! # The search
//!
//! The linear weights k_d, k_s ≥ 0 are solved at each trial of the nonlinear parameter
//! (variable projection) by [`solve_weights`]: the 1-D problem on each edge k_d = 0, k_s = 0 by a
//! safeguarded Newton on the (monotone) derivative, the KKT condition checked at the better
//! one, and otherwise a projected Newton in the interior, converged to ~1e-12 relative with
//! capped iterations. Lambert is the 1-D case. The one nonlinear parameter (the Phong /
//! Blinn-Phong exponent n, or the microfacet α) is searched in its logarithm: first on a coarse
//! grid over the whole valid range (so a local minimum cannot trap the search), then refined by
//! Nelder-Mead (`argmin`) from the vertex of the parabola through the best grid point and its
//! neighbours, and clamped to the range.
//!
//! # Standard errors
//!
//! With p the fitted parameters (n or α in its own units, k_d, k_s) and J_b = ∂P_m,b/∂p (a
//! central difference of 1e-4 relative for n and α; a_b and g_b for the weights), the delta
//! method on the stationarity condition Σ_b t_P J_b = 0 gives (sandwich)
//!
//!   Cov p = H⁻¹ (Σ_b M_b M_bᵀ σ_b²) H⁻¹,  H = Σ_b t_PP J_b J_bᵀ,  M_b = t_Py J_b,
//!
//! with t_Py = −8Py/u³, σ_b = σ_f,b Ω⊥ the table's standard error of the bin's energy, and H
//! the Gauss–Newton curvature (the term t_P ∂²P/∂p² left out). The bins are treated as
//! independent (they are not quite: the paths of one direction are shared among its bins,
//! a small negative correlation), and the model held fixed in the quadrature rule. A parameter
//! held at a bound — a weight at 0 by the constraint, n or α at an end of its search range,
//! the exponent of a lobe whose weight is 0 — is left out of the system and gets no standard
//! error; so does every parameter when the system is singular.

use super::bins::FitSet;
use crate::analytic::Brdf;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// Range of the searched logarithm and grid points on it.
#[derive(Debug, Clone, Copy)]
pub struct Search {
    /// Natural logarithm of the smallest value searched (ln 0.1 for the exponent, ln 0.003 for
    /// α).
    pub lo: f64,
    /// Natural logarithm of the largest value searched (ln 10⁵ for the exponent, ln 4 for α).
    pub hi: f64,
    /// Points of the coarse, evenly spaced grid over [lo, hi], ends included (at least 2),
    /// whose best point Nelder-Mead then refines.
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

/// Standard errors of a fit's parameters; `None` for a parameter held at a bound or not fitted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stderrs {
    /// Of the diffuse albedo k_d (dimensionless).
    pub kd: Option<f64>,
    /// Of the lobe weight k_s (dimensionless).
    pub ks: Option<f64>,
    /// Of the nonlinear parameter (n or α).
    pub param: Option<f64>,
}

/// Result of a fit: the nonlinear parameter, the linear weights and S.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fitted {
    /// The nonlinear parameter: the Phong / Blinn-Phong exponent n, or the microfacet α
    /// (dimensionless). NaN for Lambert, which has none.
    pub param: f64,
    /// Diffuse albedo k_d ≥ 0 of the k_d/π term; 0 for the microfacet models, which fit no
    /// weights.
    pub kd: f64,
    /// Weight k_s ≥ 0 of the unit lobe (albedo k_s at normal incidence); 0 for Lambert and the
    /// microfacet models.
    pub ks: f64,
    /// The minimised objective S = Σ t(P_m, P_s) over every bin of the scope, in units of the
    /// incident power (fractions of it, summed over the scope's directions).
    pub cost: f64,
    /// Whether the nonlinear parameter ended at an end of its search range (then the best fit
    /// may lie beyond it, and the parameter says only "at least" or "at most").
    pub at_bound: Option<SearchEnd>,
    /// The parameters' standard errors.
    pub stderr: Stderrs,
}

/// An end of a parameter's search range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchEnd {
    /// At [`Search::lo`]: the best fit may lie below the range.
    Lower,
    /// At [`Search::hi`]: the best fit may lie above the range.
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

/// t(P, y) = (P − y)²/(P + y), 0 when P + y = 0.
pub fn term(p: f64, y: f64) -> f64 {
    let u = p + y;
    if u > 0.0 { (p - y) * (p - y) / u } else { 0.0 }
}

/// ∂t/∂P = 1 − 4y²/(P + y)² (1 when P + y = 0, the limit for y = 0).
fn term_p(p: f64, y: f64) -> f64 {
    let u = p + y;
    if u > 0.0 {
        1.0 - 4.0 * (y / u) * (y / u)
    } else {
        1.0
    }
}

/// ∂²t/∂P² = 8y²/(P + y)³, as 8 (y/u)²/u so that u³ cannot underflow.
fn term_pp(p: f64, y: f64) -> f64 {
    let u = p + y;
    let v = if u > 0.0 {
        8.0 * (y / u) * (y / u) / u
    } else {
        0.0
    };
    if v.is_finite() { v } else { 0.0 }
}

/// ∂²t/∂P∂y = −8Py/(P + y)³, as −8 (P/u)(y/u)/u.
fn term_py(p: f64, y: f64) -> f64 {
    let u = p + y;
    let v = if u > 0.0 {
        -8.0 * (p / u) * (y / u) / u
    } else {
        0.0
    };
    if v.is_finite() { v } else { 0.0 }
}

/// The scope's bins, flattened over its directions.
struct Scope {
    /// Simulated energies P_s.
    y: Vec<f64>,
    /// Their standard errors.
    sigma: Vec<f64>,
    /// Energies of a unit Lambertian, Ω⊥/π.
    a: Vec<f64>,
}

impl Scope {
    fn new(sets: &[&FitSet]) -> Self {
        let cat = |g: fn(&FitSet) -> &[f64]| -> Vec<f64> {
            sets.iter().flat_map(|s| g(s).iter().copied()).collect()
        };
        Self {
            y: cat(|s| &s.energy),
            sigma: cat(|s| &s.sigma),
            a: cat(|s| &s.omega).iter().map(|o| o * FRAC_1_PI).collect(),
        }
    }
}

/// A model's energies over every bin of `sets`, flattened.
fn energies<B: Brdf + Sync + ?Sized>(sets: &[&FitSet], model: &B) -> Vec<f64> {
    sets.iter().flat_map(|s| s.energies(model)).collect()
}

/// S = Σ t(k_d a + k_s g, y).
fn cost2(a: &[f64], g: &[f64], y: &[f64], kd: f64, ks: f64) -> f64 {
    a.iter()
        .zip(g)
        .zip(y)
        .map(|((&a, &g), &y)| term(kd * a + ks * g, y))
        .sum()
}

/// min over k ≥ 0 of Σ t(k c, y), by a safeguarded Newton on the derivative, which is monotone
/// (the sum is convex in k). 0 when the derivative at 0 is ≥ 0 (or the root cannot be bracketed).
fn solve_1d(c: &[f64], y: &[f64]) -> f64 {
    let deriv = |k: f64| -> (f64, f64) {
        let (mut d, mut h) = (0.0, 0.0);
        for (&c, &y) in c.iter().zip(y) {
            if c != 0.0 {
                let p = k * c;
                d += c * term_p(p, y);
                h += c * c * term_pp(p, y);
            }
        }
        (d, h)
    };
    let (d0, _) = deriv(0.0);
    if d0.is_nan() || d0 >= 0.0 {
        return 0.0;
    }
    // The derivative tends to Σ c > 0 as k grows: bracket its root.
    let (sc, sy): (f64, f64) = (c.iter().sum(), y.iter().sum());
    let mut lo = 0.0;
    let mut hi = if sc > 0.0 && sy > 0.0 { sy / sc } else { 1.0 };
    let mut found = false;
    for _ in 0..2200 {
        let (d, _) = deriv(hi);
        if !d.is_finite() {
            return 0.0;
        }
        if d >= 0.0 {
            found = true;
            break;
        }
        lo = hi;
        hi *= 2.0;
    }
    if !found {
        return 0.0;
    }
    let mut x = 0.5 * (lo + hi);
    for _ in 0..200 {
        let (d, h) = deriv(x);
        if d == 0.0 {
            break;
        }
        if d < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let mut xn = x - d / h;
        if !(xn > lo && xn < hi) {
            xn = 0.5 * (lo + hi);
        }
        let done = (xn - x).abs() <= 1e-14 * x.abs() || hi - lo <= 1e-15 * hi;
        x = xn;
        if done {
            break;
        }
    }
    x
}

/// The weights k_d, k_s ≥ 0 that minimise S = Σ t(k_d a + k_s g, y) (convex in them): returns
/// (k_d, k_s, S). The minimum lies on an edge (k_d = 0 or k_s = 0) when the edge's 1-D
/// minimiser meets the KKT condition there (the other weight's derivative ≥ 0); otherwise it is
/// interior, and a projected Newton with backtracking starts from the better edge solution.
pub fn solve_weights(a: &[f64], g: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let grad = |kd: f64, ks: f64| -> ([f64; 2], [f64; 3]) {
        let (mut d, mut h) = ([0.0; 2], [0.0; 3]);
        for ((&a, &g), &y) in a.iter().zip(g).zip(y) {
            let p = kd * a + ks * g;
            let (tp, tpp) = (term_p(p, y), term_pp(p, y));
            d[0] += a * tp;
            d[1] += g * tp;
            h[0] += a * a * tpp;
            h[1] += a * g * tpp;
            h[2] += g * g * tpp;
        }
        (d, h)
    };
    let kd1 = solve_1d(a, y);
    let ks1 = solve_1d(g, y);
    let edge_d = (kd1, 0.0, cost2(a, g, y, kd1, 0.0));
    let edge_s = (0.0, ks1, cost2(a, g, y, 0.0, ks1));
    let kkt_d = grad(kd1, 0.0).0[1] >= 0.0;
    let kkt_s = grad(0.0, ks1).0[0] >= 0.0;
    let better = if edge_d.2 <= edge_s.2 { edge_d } else { edge_s };
    match (kkt_d, kkt_s) {
        (true, true) => return better,
        (true, false) => return edge_d,
        (false, true) => return edge_s,
        (false, false) => {}
    }
    let mut x = [better.0, better.1];
    let mut s = better.2;
    for _ in 0..100 {
        let (d, h) = grad(x[0], x[1]);
        let det = h[0] * h[2] - h[1] * h[1];
        let mut step = if det > 1e-14 * h[0] * h[2] && det.is_finite() {
            [
                -(h[2] * d[0] - h[1] * d[1]) / det,
                -(h[0] * d[1] - h[1] * d[0]) / det,
            ]
        } else {
            // Nearly singular curvature: a diagonally scaled gradient step.
            [-d[0] / h[0].max(1e-300), -d[1] / h[2].max(1e-300)]
        };
        if !(step[0].is_finite() && step[1].is_finite()) {
            break;
        }
        let mut moved = false;
        for _ in 0..60 {
            let t = [(x[0] + step[0]).max(0.0), (x[1] + step[1]).max(0.0)];
            let st = cost2(a, g, y, t[0], t[1]);
            if st <= s {
                let change = (t[0] - x[0]).abs().max((t[1] - x[1]).abs());
                moved = change > 1e-12 * x[0].max(x[1]).max(1e-300);
                x = t;
                s = st;
                break;
            }
            step = [0.5 * step[0], 0.5 * step[1]];
        }
        if !moved {
            break;
        }
    }
    if s.is_finite() && s <= better.2 {
        (x[0], x[1], s)
    } else {
        better
    }
}

/// √diag of H⁻¹ B H⁻¹ for the columns `jac` (one per free parameter, over the scope's bins) at
/// the model energies `p`; `None` when the system is singular or a variance is not finite.
fn sandwich(scope: &Scope, p: &[f64], jac: &[Vec<f64>]) -> Option<Vec<f64>> {
    let k = jac.len();
    let mut h = vec![vec![0.0; k]; k];
    let mut b = vec![vec![0.0; k]; k];
    for i in 0..p.len() {
        let (tpp, tpy) = (term_pp(p[i], scope.y[i]), term_py(p[i], scope.y[i]));
        let s2 = scope.sigma[i] * scope.sigma[i];
        for r in 0..k {
            for c in 0..k {
                let jj = jac[r][i] * jac[c][i];
                h[r][c] += tpp * jj;
                b[r][c] += tpy * tpy * s2 * jj;
            }
        }
    }
    let hi = invert(h)?;
    let mut out = Vec::with_capacity(k);
    for (r, row) in hi.iter().enumerate() {
        // (H⁻¹ B H⁻¹)_rr = Σ_ij H⁻¹_ri B_ij H⁻¹_jr (H⁻¹ symmetric).
        let v: f64 = (0..k)
            .map(|i| (0..k).map(|j| row[i] * b[i][j] * hi[j][r]).sum::<f64>())
            .sum();
        if !(v.is_finite() && v >= 0.0) {
            return None;
        }
        out.push(v.sqrt());
    }
    Some(out)
}

/// Gauss-Jordan inverse with partial pivoting; `None` when singular.
fn invert(mut m: Vec<Vec<f64>>) -> Option<Vec<Vec<f64>>> {
    let n = m.len();
    let scale = (0..n).map(|i| m[i][i].abs()).fold(0.0, f64::max);
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for c in 0..n {
        let piv = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        let pivot = m[piv][c].abs();
        if pivot.is_nan() || pivot <= 1e-13 * scale {
            return None;
        }
        m.swap(c, piv);
        inv.swap(c, piv);
        let p = m[c][c];
        for j in 0..n {
            m[c][j] /= p;
            inv[c][j] /= p;
        }
        for r in 0..n {
            if r != c {
                let f = m[r][c];
                for j in 0..n {
                    m[r][j] -= f * m[c][j];
                    inv[r][j] -= f * inv[c][j];
                }
            }
        }
    }
    inv.iter().flatten().all(|v| v.is_finite()).then_some(inv)
}

/// Nelder-Mead stops when the spread of its simplex's costs falls below this fraction of S
/// (measured: the parameters then agree with a 1e-12 absolute tolerance's to 2e-5 relative,
/// ≤ 0.03 of their standard errors at 500 000 rays on the default scene).
const SD_REL: f64 = 1e-10;

/// Relative step of the central differences in n and α.
const DIFF_STEP: f64 = 1e-4;

/// Lambert: k_d minimising S, the 1-D case of [`solve_weights`].
pub fn fit_lambert(sets: &[&FitSet]) -> Fitted {
    let scope = Scope::new(sets);
    let kd = solve_1d(&scope.a, &scope.y);
    let p: Vec<f64> = scope.a.iter().map(|a| kd * a).collect();
    let cost = p.iter().zip(&scope.y).map(|(&p, &y)| term(p, y)).sum();
    let kd_se = if kd > 0.0 {
        sandwich(&scope, &p, std::slice::from_ref(&scope.a)).map(|v| v[0])
    } else {
        None
    };
    Fitted {
        param: f64::NAN,
        kd,
        ks: 0.0,
        cost,
        at_bound: None,
        stderr: Stderrs {
            kd: kd_se,
            ..Stderrs::default()
        },
    }
}

/// A lobe-plus-diffuse model k_d/π + k_s lobe(n): `lobe(n)` builds the unit lobe (k_d = 0,
/// k_s = 1) for exponent n. Searches n (in log) with k_d, k_s solved at each trial.
pub fn fit_lobe<B, F>(sets: &[&FitSet], lobe: F) -> Fitted
where
    B: Brdf + Sync,
    F: Fn(f64) -> B + Sync,
{
    let scope = Scope::new(sets);
    let eval = |log_n: f64| {
        let g = energies(sets, &lobe(log_n.exp()));
        let (kd, ks, cost) = solve_weights(&scope.a, &g, &scope.y);
        Fitted {
            param: log_n.exp(),
            kd,
            ks,
            cost,
            at_bound: None,
            stderr: Stderrs::default(),
        }
    };
    let mut f = search(EXPONENT_SEARCH, eval);
    // Standard errors: the free parameters among k_d, k_s, n.
    let n = f.param;
    let g = energies(sets, &lobe(n));
    let p: Vec<f64> = scope
        .a
        .iter()
        .zip(&g)
        .map(|(a, g)| f.kd * a + f.ks * g)
        .collect();
    let mut jac = vec![];
    let mut which = vec![];
    if f.kd > 0.0 {
        jac.push(scope.a.clone());
        which.push(0);
    }
    if f.ks > 0.0 {
        jac.push(g);
        which.push(1);
        if f.at_bound.is_none() {
            let h = DIFF_STEP * n;
            let (up, down) = (energies(sets, &lobe(n + h)), energies(sets, &lobe(n - h)));
            jac.push(
                up.iter()
                    .zip(&down)
                    .map(|(u, d)| f.ks * (u - d) / (2.0 * h))
                    .collect(),
            );
            which.push(2);
        }
    }
    if let Some(se) = sandwich(&scope, &p, &jac) {
        for (w, v) in which.into_iter().zip(se) {
            match w {
                0 => f.stderr.kd = Some(v),
                1 => f.stderr.ks = Some(v),
                _ => f.stderr.param = Some(v),
            }
        }
    }
    f
}

/// A model with one parameter α and nothing else fitted (reflectance from the material).
pub fn fit_alpha<B, F>(sets: &[&FitSet], model: F) -> Fitted
where
    B: Brdf + Sync,
    F: Fn(f64) -> B + Sync,
{
    let scope = Scope::new(sets);
    let eval = |log_a: f64| {
        let m = model(log_a.exp());
        let cost: f64 = sets
            .par_iter()
            .map(|s| {
                s.energies(&m)
                    .iter()
                    .zip(&s.energy)
                    .map(|(&p, &y)| term(p, y))
                    .sum::<f64>()
            })
            .sum();
        Fitted {
            param: log_a.exp(),
            kd: 0.0,
            ks: 0.0,
            cost,
            at_bound: None,
            stderr: Stderrs::default(),
        }
    };
    let mut f = search(ALPHA_SEARCH, eval);
    if f.at_bound.is_none() {
        let a = f.param;
        let h = DIFF_STEP * a;
        let p = energies(sets, &model(a));
        let (up, down) = (energies(sets, &model(a + h)), energies(sets, &model(a - h)));
        let j: Vec<f64> = up
            .iter()
            .zip(&down)
            .map(|(u, d)| (u - d) / (2.0 * h))
            .collect();
        f.stderr.param = sandwich(&scope, &p, std::slice::from_ref(&j)).map(|v| v[0]);
    }
    f
}

/// Grid over [lo, hi], then Nelder-Mead from the best grid point.
fn search(s: Search, eval: impl Fn(f64) -> Fitted) -> Fitted {
    let step = (s.hi - s.lo) / (s.grid - 1) as f64;
    let mut costs = Vec::with_capacity(s.grid);
    let mut best = eval(s.lo);
    let mut best_k = 0;
    costs.push(best.cost);
    for k in 1..s.grid {
        let f = eval(s.lo + step * k as f64);
        costs.push(f.cost);
        if f.cost < best.cost {
            best = f;
            best_k = k;
        }
    }
    let problem = Problem {
        eval: &eval,
        lo: s.lo,
        hi: s.hi,
    };
    // Nelder-Mead starts at the vertex of the parabola through the best grid point and its
    // neighbours (within half a step of the point), with a simplex of 1/32 step: the vertex is
    // already close (a quarter fewer evaluations than from the grid point with half a step),
    // and the simplex can still expand if it is not.
    let mut start = s.lo + step * best_k as f64;
    if best_k > 0 && best_k + 1 < s.grid {
        let (l, c, r) = (costs[best_k - 1], costs[best_k], costs[best_k + 1]);
        let curv = l - 2.0 * c + r;
        if curv > 0.0 && curv.is_finite() {
            start += (0.5 * step * (l - r) / curv).clamp(-0.5 * step, 0.5 * step);
        }
    }
    let side = step / 32.0;
    let second = if start + side <= s.hi {
        start + side
    } else {
        start - side
    };
    let simplex = vec![vec![start], vec![second]];
    let refined = NelderMead::new(simplex)
        .with_sd_tolerance(SD_REL * best.cost.max(f64::MIN_POSITIVE))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over a fine grid of the quadrant, for checking.
    fn brute(a: &[f64], g: &[f64], y: &[f64], kmax: f64) -> (f64, f64, f64) {
        let mut best = (0.0, 0.0, f64::INFINITY);
        let n = 400;
        for i in 0..=n {
            for j in 0..=n {
                let (kd, ks) = (kmax * i as f64 / n as f64, kmax * j as f64 / n as f64);
                let c = cost2(a, g, y, kd, ks);
                if c < best.2 {
                    best = (kd, ks, c);
                }
            }
        }
        best
    }

    #[test]
    fn weight_solve_recovers_exact_weights_and_stops_at_the_edges() {
        // Interior: y is exactly 0.3 a + 0.6 g, so S = 0 there and nowhere else.
        let a: Vec<f64> = (0..50).map(|i| 0.01 + 0.001 * i as f64).collect();
        let g: Vec<f64> = (0..50)
            .map(|i| (-((i as f64 - 20.0) / 5.0).powi(2)).exp() * 0.05)
            .collect();
        let y: Vec<f64> = a.iter().zip(&g).map(|(a, g)| 0.3 * a + 0.6 * g).collect();
        let (kd, ks, s) = solve_weights(&a, &g, &y);
        assert!((kd / 0.3 - 1.0).abs() < 1e-10, "kd {kd}");
        assert!((ks / 0.6 - 1.0).abs() < 1e-10, "ks {ks}");
        assert!(s < 1e-20, "S {s}");
        // Edge k_d = 0: the table is the lobe alone, minus something diffuse, so the
        // unconstrained k_d would be negative.
        let y2: Vec<f64> = a
            .iter()
            .zip(&g)
            .map(|(a, g)| (0.8 * g - 0.1 * a).max(0.0))
            .collect();
        let (kd, ks, s) = solve_weights(&a, &g, &y2);
        assert_eq!(kd, 0.0);
        assert!(ks > 0.0);
        // The 1-D optimum on the edge: the derivative in k_s vanishes ...
        let d: f64 = g
            .iter()
            .zip(&y2)
            .map(|(&g, &y)| g * term_p(ks * g, y))
            .sum();
        assert!(d.abs() < 1e-10 * g.iter().sum::<f64>(), "dS/dks {d}");
        // ... and nothing on a fine grid of the quadrant does better.
        let b = brute(&a, &g, &y2, 1.5);
        assert!(s <= b.2 * (1.0 + 1e-12), "{s} vs grid {b:?}");
        // Noisy, interior: agrees with the grid to its resolution.
        let y3: Vec<f64> = y
            .iter()
            .enumerate()
            .map(|(i, v)| v * (1.0 + 0.2 * ((i * 7919 % 13) as f64 / 13.0 - 0.5)))
            .collect();
        let (kd, ks, s) = solve_weights(&a, &g, &y3);
        let b = brute(&a, &g, &y3, 1.0);
        assert!(s <= b.2 * (1.0 + 1e-12), "{s} vs grid {b:?}");
        assert!((kd - b.0).abs() < 0.01 && (ks - b.1).abs() < 0.01);
        // Both weights at 0: nothing reflected; no weight solve returns NaN.
        let zero = vec![0.0; 50];
        assert_eq!(solve_weights(&a, &g, &zero), (0.0, 0.0, 0.0));
        let (kd, ks, s) = solve_weights(&zero, &zero, &y);
        assert!(kd == 0.0 && ks == 0.0 && s.is_finite());
    }

    #[test]
    fn one_dimensional_solve_matches_the_closed_form() {
        // One bin of energy y with Lambert share a0 and the rest of the hemisphere empty:
        // dS/dk = 1 − 4 a0 y²/(k a0 + y)², zero at k = y (2√a0 − 1)/a0 for a0 > 1/4, else k = 0.
        for (a0, y0) in [(0.5, 0.8), (0.3, 0.2), (0.2, 0.9)] {
            let a = [a0, 1.0 - a0];
            let y = [y0, 0.0];
            let want = (y0 * (2.0 * f64::sqrt(a0) - 1.0) / a0).max(0.0);
            let got = solve_1d(&a, &y);
            assert!(
                (got - want).abs() <= 1e-12 * want.max(1.0),
                "{got} vs {want}"
            );
        }
    }

    #[test]
    fn terms_are_bounded_by_the_energies() {
        for (p, y) in [(0.0, 0.0), (0.0, 0.3), (0.3, 0.0), (0.2, 0.5), (1e-9, 0.7)] {
            let t = term(p, y);
            assert!(t >= 0.0 && t <= p + y + 1e-18, "{p} {y}: {t}");
        }
    }
}
