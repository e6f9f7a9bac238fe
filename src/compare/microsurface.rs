//! The simulated table against the Smith microsurface: the explicit-geometry versus
//! Smith-microsurface experiment of Heitz et al. (2016), with error bars on both sides.
//!
//! For a table of mirror facets, the random walk of [`crate::analytic::heitz`] is run on the
//! Smith microsurface of the surface's own slope statistics (Beckmann, αx, αy and orientation
//! measured on the mesh; heights independent of slopes), with the material's facet reflectance
//! for the compared channel and the scene's `max_bounces`, and binned like the table. Both
//! sides are estimates with standard errors, so a bin's discrepancy is judged against both:
//!
//!   χ² = Σ (f_sim − f_walk)² / (σ_sim² + σ_walk²)
//!
//! over the judged bins of the simulated table ([`super::bins::BinSet`]), with one degree of
//! freedom per bin (nothing is fitted), and the relative RMS is the comparison's usual one. The
//! directional albedos are compared the same way, as a gap in combined standard errors. With
//! `table.orders`, the same is done for the paths of order 1, 2 and ≥ 3.
//!
//! What this measures is the Smith microsurface's assumption: a real Gaussian surface's
//! heights and slopes are correlated (a facet high on the surface is more often a gentle one,
//! near a peak), the Smith microsurface's are not. Single scattering is where the difference
//! shows first.

use super::CompareOptions;
use super::bins::{BinSet, rel_rms};
use crate::analytic::heitz::SmithWalk;
use crate::analytic::microfacet::Reflectance;
use crate::analytic::ndf::{Ndf, NdfKind};
use crate::report::{IncidentTable, RunTable};
use crate::scene::Incident;
use crate::table::{ORDER_NAMES, ORDERS, Tally};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The most walks per incident direction ([`CompareOptions::max_walks`]'s default).
pub const MAX_WALKS: u64 = 1_000_000;

/// The comparison with the Smith microsurface's random walk.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MicrosurfaceComparison {
    /// The slope distribution of the microsurface (`beckmann`).
    pub slopes: &'static str,
    /// Its αx (measured on the mesh).
    pub alpha_x: f64,
    /// Its αy (measured on the mesh).
    pub alpha_y: f64,
    /// The angle of its αx axis from +x, degrees (`surface.orientation_deg`).
    pub orientation_deg: f64,
    /// Walks per incident direction: the table's rays per direction, at most
    /// [`CompareOptions::max_walks`].
    pub walks: u64,
    /// Reflections after which a walk ends on the surface (the scene's `max_bounces`).
    pub max_bounces: u32,
    /// One entry per incident direction, in the scene's order.
    pub directions: Vec<WalkScope>,
    /// Every direction's judged bins together.
    pub overall: Vec<WalkPart>,
}

/// One incident direction's comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WalkScope {
    /// The incident direction.
    pub incident: Incident,
    /// The whole table (`all`), then with `table.orders` orders `1`, `2` and `3+`.
    pub parts: Vec<WalkPart>,
}

/// The simulation against the walk for one set of paths (all, or one scattering order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WalkPart {
    /// `all`, `1`, `2` or `3+`.
    pub order: String,
    /// The simulated directional albedo of these paths (the compared channel; for the overall
    /// scope the mean over directions), and its standard error.
    pub albedo_sim: f64,
    /// Standard error of `albedo_sim`.
    pub albedo_sim_stderr: f64,
    /// The walk's albedo of the same paths.
    pub albedo_walk: f64,
    /// Standard error of `albedo_walk`.
    pub albedo_walk_stderr: f64,
    /// (sim − walk) / √(σ_sim² + σ_walk²).
    pub albedo_gap_sigmas: f64,
    /// Judged bins.
    pub bins: usize,
    /// Projected-solid-angle-weighted RMS of (walk − sim)/sim over the judged bins.
    pub rel_rms: f64,
    /// χ² of the bins against both standard errors.
    pub chi2: f64,
    /// Degrees of freedom: the judged bins.
    pub dof: usize,
    /// χ²/dof (NaN without a judged bin).
    pub chi2_per_dof: f64,
    /// P(χ²_dof ≥ chi2) if the two tables estimated the same BRDF.
    pub p_value: f64,
}

/// Why the comparison is not made for `table`, or None when it is.
pub fn unavailable(table: &RunTable) -> Option<String> {
    if table.scene.material.facet != crate::scene::FacetModel::Mirror {
        return Some("the Smith microsurface walk is for mirror (conductor) facets".into());
    }
    let s = &table.surface;
    Ndf::try_new(NdfKind::Beckmann, s.alpha_x_measured, s.alpha_y_measured)
        .err()
        .map(|why| format!("the measured α cannot make a Smith microsurface: {why}"))
}

/// The comparison of `table` with the walk (None where [`unavailable`] says why not).
pub fn compare(table: &RunTable, opts: &CompareOptions) -> Option<MicrosurfaceComparison> {
    if unavailable(table).is_some() {
        return None;
    }
    let s = &table.surface;
    let scene = &table.scene;
    let ndf = Ndf::new(NdfKind::Beckmann, s.alpha_x_measured, s.alpha_y_measured)
        .with_orientation(scene.surface.orientation_deg);
    let reflectance = Reflectance::from_fresnel(&scene.material.fresnel, opts.channel);
    let walk = SmithWalk::new(ndf, reflectance, scene.effects.max_bounces);
    let walks = scene.beam.rays.min(opts.max_walks).max(1);
    let with_orders = !table.orders.is_empty();
    let b = table.binning;
    let c = opts.channel;
    let mut directions = Vec::new();
    // Per part: the directions' (set, walk values, walk errors) and albedo terms.
    let parts = if with_orders { 1 + ORDERS } else { 1 };
    let mut pooled: Vec<Vec<Judged>> = vec![Vec::new(); parts];
    for (k, inc) in table.incidents.iter().enumerate() {
        let wi = crate::analytic::direction(
            inc.incident.theta_i_deg.to_radians(),
            inc.incident.phi_i_deg.to_radians(),
        );
        let tally = walk.tabulate(wi, b, walks, scene.seed, k as u64, ORDERS);
        let mut scope = WalkScope {
            incident: inc.incident,
            parts: Vec::new(),
        };
        for (g, pool) in pooled.iter_mut().enumerate() {
            let sim: &IncidentTable = if g == 0 { inc } else { &table.orders[k][g - 1] };
            let judged = Judged::new(sim, &tally, g, &b, c, opts.min_rays);
            let name = if g == 0 { "all" } else { ORDER_NAMES[g - 1] };
            scope.parts.push(part(name, std::slice::from_ref(&judged)));
            pool.push(judged);
        }
        directions.push(scope);
    }
    let overall = pooled
        .iter()
        .enumerate()
        .map(|(g, p)| part(if g == 0 { "all" } else { ORDER_NAMES[g - 1] }, p))
        .collect();
    Some(MicrosurfaceComparison {
        slopes: "beckmann",
        alpha_x: s.alpha_x_measured,
        alpha_y: s.alpha_y_measured,
        orientation_deg: scene.surface.orientation_deg,
        walks,
        max_bounces: scene.effects.max_bounces,
        directions,
        overall,
    })
}

/// One direction's judged bins of one part, with the walk's values there and both albedos.
#[derive(Debug, Clone)]
struct Judged {
    set: BinSet,
    walk: Vec<f64>,
    walk_stderr: Vec<f64>,
    albedo: (f64, f64),
    albedo_walk: (f64, f64),
}

impl Judged {
    fn new(
        sim: &IncidentTable,
        tally: &Tally,
        group: usize,
        b: &crate::table::Binning,
        c: usize,
        min_rays: u64,
    ) -> Self {
        let set = BinSet::new(sim, b, c, min_rays);
        let walk = set.bins.iter().map(|&i| tally.brdf(i, group)).collect();
        let walk_stderr = set
            .bins
            .iter()
            .map(|&i| tally.brdf_stderr(i, group))
            .collect();
        Self {
            set,
            walk,
            walk_stderr,
            albedo: (sim.albedo[c], sim.albedo_stderr[c]),
            albedo_walk: (tally.albedo()[group], tally.albedo_stderr()[group]),
        }
    }
}

fn part(order: &str, judged: &[Judged]) -> WalkPart {
    let (mut chi2, mut dof) = (0.0, 0usize);
    for j in judged {
        for ((v, e), (w, ew)) in j
            .set
            .value
            .iter()
            .zip(&j.set.stderr)
            .zip(j.walk.iter().zip(&j.walk_stderr))
        {
            chi2 += (v - w).powi(2) / (e * e + ew * ew);
            dof += 1;
        }
    }
    let sets: Vec<&BinSet> = judged.iter().map(|j| &j.set).collect();
    let preds: Vec<Vec<f64>> = judged.iter().map(|j| j.walk.clone()).collect();
    let n = judged.len().max(1) as f64;
    let mean = |f: &dyn Fn(&Judged) -> f64| judged.iter().map(f).sum::<f64>() / n;
    let rms =
        |f: &dyn Fn(&Judged) -> f64| judged.iter().map(|j| f(j).powi(2)).sum::<f64>().sqrt() / n;
    let (a, ae) = (mean(&|j| j.albedo.0), rms(&|j| j.albedo.1));
    let (w, we) = (mean(&|j| j.albedo_walk.0), rms(&|j| j.albedo_walk.1));
    let p_value = if dof > 0 {
        ChiSquared::new(dof as f64).map_or(f64::NAN, |d| d.sf(chi2))
    } else {
        f64::NAN
    };
    WalkPart {
        order: order.into(),
        albedo_sim: a,
        albedo_sim_stderr: ae,
        albedo_walk: w,
        albedo_walk_stderr: we,
        albedo_gap_sigmas: (a - w) / (ae * ae + we * we).sqrt(),
        bins: dof,
        rel_rms: if dof > 0 {
            rel_rms(&sets, &preds)
        } else {
            f64::NAN
        },
        chi2,
        dof,
        chi2_per_dof: if dof > 0 { chi2 / dof as f64 } else { f64::NAN },
        p_value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::IncidentResult;

    /// Significance of the χ² tests, shared over the parts judged (Bonferroni).
    const SIGNIFICANCE: f64 = 0.01;

    /// A table of mirror facets whose simulated side is itself the walk on a microsurface of
    /// Beckmann α = `alpha_sim` (seed 99), with orders, at θi = 0° and 50°.
    fn walked_table(alpha_sim: f64, alpha_surface: f64) -> RunTable {
        let mut t = crate::fixtures::tables::synthetic_table(
            alpha_surface,
            &[(0.0, 0.0), (50.0, 0.0)],
            (9, 12),
        );
        t.scene.beam.rays = 200_000;
        t.scene.table.orders = true;
        let walk = SmithWalk::new(
            Ndf::new(NdfKind::Beckmann, alpha_sim, alpha_sim),
            Reflectance::Constant(1.0),
            t.scene.effects.max_bounces,
        );
        let mut incidents = Vec::new();
        let mut orders = Vec::new();
        for (k, inc) in t.incidents.iter().enumerate() {
            let wi = crate::analytic::direction(inc.incident.theta_i_deg.to_radians(), 0.0);
            let tally = walk.tabulate(wi, t.binning, 200_000, 99, k as u64, ORDERS);
            let group = |g| {
                IncidentTable::from_result(&IncidentResult::single(
                    inc.incident,
                    tally.channel_group(g, 1),
                    0,
                ))
            };
            incidents.push(group(0));
            orders.push((1..=ORDERS).map(group).collect());
        }
        t.incidents = incidents;
        t.orders = orders;
        t
    }

    /// Seeds 99 (the "simulation") and 1 (the comparison's walk): two walks on the same
    /// microsurface agree by the combined χ² in every part (each p ≥ 0.01/parts), and a walk
    /// on α 10 % rougher is told apart in single scattering (p < 1e-6).
    #[test]
    fn a_walk_agrees_with_itself_and_not_with_another_roughness() {
        let opts = CompareOptions::default();
        let same = compare(&walked_table(0.7, 0.7), &opts).unwrap();
        assert_eq!(same.walks, 200_000);
        let parts: Vec<&WalkPart> = same
            .directions
            .iter()
            .flat_map(|d| &d.parts)
            .chain(&same.overall)
            .collect();
        assert_eq!(parts.len(), 3 * (1 + ORDERS));
        for p in &parts {
            assert!(p.dof > 50, "{p:?}");
            assert!(p.p_value >= SIGNIFICANCE / parts.len() as f64, "{p:?}");
            if p.order != "all" {
                assert!(p.albedo_gap_sigmas.abs() < 4.0, "{p:?}");
            }
        }
        let other = compare(&walked_table(0.77, 0.7), &opts).unwrap();
        for d in &other.directions {
            let single = &d.parts[1];
            assert_eq!(single.order, "1");
            assert!(single.p_value < 1e-6, "{single:?}");
        }
    }

    #[test]
    fn lambertian_facets_have_no_microsurface_comparison() {
        let mut t = walked_table(0.5, 0.5);
        t.scene.material.facet = crate::scene::FacetModel::Lambertian;
        assert!(unavailable(&t).unwrap().contains("mirror"));
        assert!(compare(&t, &CompareOptions::default()).is_none());
    }
}
