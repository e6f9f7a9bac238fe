//! `material.facet = "lambertian"`: a near-flat surface of Lambertian facets is Lambert's
//! reflector; on rough surfaces the furnace holds, every ray is accounted for, the output does
//! not depend on the thread count, and the backscatter that Oren and Nayar explained appears.

use microsurf::report::{IncidentResult, RunReport};
use microsurf::run::pipeline::{no_progress, simulate};
use microsurf::scene::Scene;
use microsurf::stats::{Estimates, WeightedOptions, chi2_vs_prediction_with_dof};

/// Significance of the χ² test.
const SIGNIFICANCE: f64 = 0.01;

fn scene(surface: &str, rest: &str) -> Scene {
    Scene::from_toml_str(
        &format!(
            "seed = 12\n[surface]\n{surface}\npoints = 16384\n[material]\nfacet = \
             \"lambertian\"\nchannels = [\"y\"]\n{rest}"
        ),
        "<test>",
    )
    .unwrap()
}

fn run(s: &Scene) -> RunReport {
    simulate(s, &no_progress).unwrap().report
}

#[test]
fn lambertian_facets_on_a_near_flat_surface_are_lamberts_reflector() {
    // α = 1e-3: the facets are within a fraction of a degree of the plane, so one bounce off a
    // facet of albedo 0.8 is k_d/π in every direction.
    let s = scene(
        "alpha = 0.001",
        "reflectance = 0.8\n[effects]\nmax_bounces = 1\n[beam]\nrays = 400000\n\
         theta_i_deg = [0, 40, 75]\n[table]\ntheta_bins = 9\nphi_bins = 12\n",
    );
    let out = run(&s);
    for inc in &out.incidents {
        let n = inc.tally.rays.len();
        let values: Vec<f64> = (0..n).map(|k| inc.brdf(k, 0)).collect();
        let stderrs: Vec<f64> = (0..n).map(|k| inc.stderr(k, 0)).collect();
        let lambert = vec![0.8 / std::f64::consts::PI; n];
        // The table's errors rest on K − 1 degrees of freedom (a Sobol beam in K replicates):
        // each term is calibrated through Student's t.
        let t = chi2_vs_prediction_with_dof(
            Estimates {
                values: &values,
                stderrs: &stderrs,
                rays: &inc.tally.rays,
            },
            out.stderr_dof(),
            &lambert,
            &WeightedOptions::default(),
        )
        .unwrap();
        eprintln!(
            "θi {}: χ² {:.1} on {} dof, p = {:.3}",
            inc.incident.theta_i_deg, t.statistic, t.dof, t.p_value
        );
        assert!(
            t.p_value >= SIGNIFICANCE,
            "θi = {}: χ² = {} on {} dof, p = {}",
            inc.incident.theta_i_deg,
            t.statistic,
            t.dof,
            t.p_value
        );
        // And the test can fail: the same table against a Lambertian of albedo 0.78.
        let off = vec![0.78 / std::f64::consts::PI; n];
        let t = chi2_vs_prediction_with_dof(
            Estimates {
                values: &values,
                stderrs: &stderrs,
                rays: &inc.tally.rays,
            },
            out.stderr_dof(),
            &off,
            &WeightedOptions::default(),
        )
        .unwrap();
        assert!(
            t.p_value < SIGNIFICANCE,
            "albedo 0.78 passes: p = {}",
            t.p_value
        );
    }
}

fn counters_add_up(inc: &IncidentResult) {
    let c = &inc.tally.counters;
    assert_eq!(c.launched, c.escaped + c.terminated + c.leaked + c.invalid);
    assert_eq!(
        (c.leaked, c.invalid),
        (0, 0),
        "leaked or invalid rays: {c:?}"
    );
}

#[test]
fn the_furnace_holds_on_rough_lambertian_surfaces() {
    // Albedo 1: every path's energy leaves or is cut at the bounce limit, to rounding.
    for alpha in [0.5, 1.5] {
        let s = scene(
            &format!("alpha = {alpha}"),
            "[effects]\nmax_bounces = 64\n[beam]\nrays = 100000\ntheta_i_deg = [0, 60, 85]\n\
             [table]\ntheta_bins = 9\nphi_bins = 12\n",
        );
        let out = run(&s);
        for inc in &out.incidents {
            counters_add_up(inc);
            let c = &inc.tally.counters;
            let albedo = inc.tally.albedo()[0];
            let kept = 1.0 - c.terminated as f64 / c.launched as f64;
            assert!(
                (albedo - kept).abs() < 1e-12,
                "α {alpha}, θi {}: albedo {albedo} against 1 − terminated {kept}",
                inc.incident.theta_i_deg
            );
            // A rough Lambertian surface interreflects: the second bounce carries energy.
            assert!(inc.tally.by_bounce.len() > 1 && inc.tally.by_bounce[1] > 0.0);
        }
    }
}

#[test]
fn lambertian_tables_do_not_depend_on_the_thread_count() {
    let s = scene(
        "alpha = 0.8",
        "[beam]\nrays = 60000\ntheta_i_deg = [30, 70]\n[table]\ntheta_bins = 9\nphi_bins = 12\n",
    );
    let table = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run(&s))
    };
    let (a, b) = (table(1), table(2));
    for (x, y) in a.incidents.iter().zip(&b.incidents) {
        assert_eq!(x.tally.sum_w, y.tally.sum_w);
        assert_eq!(x.tally.rays, y.tally.rays);
        assert_eq!(x.tally.counters, y.tally.counters);
    }
}

#[test]
fn rough_lambertian_surfaces_scatter_back_toward_the_light() {
    // The retro-reflection ratio (compare's: backscatter θo = θi toward the light over the
    // forward direction, with its standard error by propagation) at θi = 60°: near 1 on a
    // smooth surface, and rising with α, each step by more than 4 combined standard errors.
    let ratio = |alpha: f64| {
        let s = scene(
            &format!("alpha = {alpha}"),
            "[beam]\nrays = 600000\ntheta_i_deg = [60]\n[table]\ntheta_bins = 18\nphi_bins = \
             36\n",
        );
        let table = microsurf::report::RunTable::from_report(&run(&s));
        let r = microsurf::compare::retro::retroreflection(&table.incidents[0], &table.binning, 0)
            .unwrap();
        (r.ratio, r.ratio_stderr)
    };
    let steps: Vec<(f64, f64, f64)> = [0.05, 0.5, 1.0]
        .into_iter()
        .map(|a| {
            let (r, s) = ratio(a);
            (a, r, s)
        })
        .collect();
    eprintln!("retro-reflection ratio at θi 60° (α, ratio, stderr): {steps:?}");
    let (_, smooth, s_smooth) = steps[0];
    assert!(
        (smooth - 1.0).abs() < 4.0 * s_smooth + 0.05,
        "α 0.05: {smooth} ± {s_smooth}"
    );
    for w in steps.windows(2) {
        let ((a0, r0, s0), (a1, r1, s1)) = (w[0], w[1]);
        assert!(
            r1 - r0 > 4.0 * s0.hypot(s1),
            "α {a1}: {r1} ± {s1} against α {a0}: {r0} ± {s0}"
        );
    }
}

/// Ω⊥-weighted RMS relative error of `model` (bin averages) against the table, over bins with
/// at least 100 paths.
fn rel_rms(inc: &IncidentResult, model: &dyn microsurf::analytic::Brdf) -> f64 {
    let b = inc.tally.binning;
    let wi = microsurf::analytic::direction(
        inc.incident.theta_i_deg.to_radians(),
        inc.incident.phi_i_deg.to_radians(),
    );
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..inc.tally.rays.len() {
        if inc.tally.rays[k] < 100 {
            continue;
        }
        let sim = inc.brdf(k, 0);
        let m = microsurf::analytic::bin_average(model, wi, &b, k, 6);
        let w = b.projected_solid_angle(k / b.phi_bins);
        num += w * ((m - sim) / sim).powi(2);
        den += w;
    }
    (num / den).sqrt()
}

#[test]
fn oren_nayar_predicts_rough_lambertian_surfaces_better_than_lambert() {
    use microsurf::analytic::oren_nayar::sigma_from_alpha;
    use microsurf::analytic::{Lambert, OrenNayar, OrenNayarForm};
    for alpha in [0.5, 1.0] {
        let s = scene(
            &format!("alpha = {alpha}"),
            "reflectance = 0.9\n[beam]\nrays = 300000\ntheta_i_deg = [30, 60]\n[table]\n\
             theta_bins = 9\nphi_bins = 12\n",
        );
        let out = run(&s);
        // σ from the mesh's measured α (see analytic::oren_nayar for the mapping).
        let sigma = sigma_from_alpha(out.ensemble.surface().alpha_measured);
        for inc in &out.incidents {
            // Lambert at the table's own albedo: the best a constant can do for the energy.
            let lambert = Lambert::new(inc.tally.albedo()[0]);
            let full = OrenNayar::new(0.9, sigma, OrenNayarForm::Full);
            let qualitative = OrenNayar::new(0.9, sigma, OrenNayarForm::Qualitative);
            let (l, f, q) = (
                rel_rms(inc, &lambert),
                rel_rms(inc, &full),
                rel_rms(inc, &qualitative),
            );
            eprintln!(
                "α {alpha}, θi {}: rel RMS Lambert {l:.4}, Oren-Nayar full {f:.4}, \
                 qualitative {q:.4} (σ = {sigma:.4})",
                inc.incident.theta_i_deg
            );
            assert!(
                f < l,
                "α {alpha}, θi {}: full O-N {f} against Lambert {l}",
                inc.incident.theta_i_deg
            );
        }
    }
}

#[test]
fn compare_predicts_oren_nayar_for_lambertian_facets_only() {
    let s = scene(
        "alpha = 0.8",
        "reflectance = 0.9\n[beam]\nrays = 200000\ntheta_i_deg = [60]\n[table]\ntheta_bins = 9\n\
         phi_bins = 12\n",
    );
    let out = microsurf::run::pipeline::simulate(&s, &no_progress).unwrap();
    let table = microsurf::report::RunTable::from_report(&out.report);
    let c = microsurf::compare_run(
        &table,
        Some(&out.mesh),
        &microsurf::CompareOptions::default(),
    )
    .unwrap();
    let fit = |k| c.overall_fit(k).unwrap();
    use microsurf::compare::ModelKind;
    let (on, lambert) = (fit(ModelKind::OrenNayar), fit(ModelKind::Lambert));
    assert_eq!(on.kd, Some(0.9));
    // Even against Lambert's fitted albedo, the prediction with nothing fitted is closer.
    assert!(
        on.rel_rms < lambert.rel_rms,
        "{} {}",
        on.rel_rms,
        lambert.rel_rms
    );
    // The full model with σ fitted does at least about as well as the prediction, and its α
    // has a standard error.
    let fitted = fit(ModelKind::OrenNayarFit);
    assert_eq!(fitted.kd, Some(0.9));
    assert!(fitted.alpha_stderr.is_some_and(|e| e > 0.0), "{fitted:?}");
    assert!(
        fitted.chi2_per_dof <= 1.1 * on.chi2_per_dof,
        "{} {}",
        fitted.chi2_per_dof,
        on.chi2_per_dof
    );
    assert!(c.renderers.is_empty());
    // No Smith microsurface walk for Lambertian facets; the retro-reflection is reported.
    assert!(c.microsurface.is_none());
    assert_eq!(c.retroreflection.len(), 1);
    assert!(c.retroreflection[0].ratio > 1.0);
    // A mirror table has no Oren–Nayar row.
    let mirror = Scene::from_toml_str(
        "seed = 12\n[surface]\nalpha = 0.8\npoints = 16384\n[beam]\nrays = 50000\n\
         theta_i_deg = [60]\n[table]\ntheta_bins = 9\nphi_bins = 12\norders = true\n",
        "<test>",
    )
    .unwrap();
    let out = microsurf::run::pipeline::simulate(&mirror, &no_progress).unwrap();
    let table = microsurf::report::RunTable::from_report(&out.report);
    let c = microsurf::compare_run(
        &table,
        Some(&out.mesh),
        &microsurf::CompareOptions::default(),
    )
    .unwrap();
    assert!(c.overall_fit(ModelKind::OrenNayar).is_none());
    assert!(c.overall_fit(ModelKind::OrenNayarFit).is_none());
    assert!(c.cannot_compare.is_none() && c.microsurface.is_some());
}
