//! Fitting and comparison: fits recover the parameters of synthetic tables made from the model
//! itself, the fitted Blinn-Phong exponent follows Walter's 2/α² − 2 on simulated glossy
//! surfaces, Lambert fits worse the smoother the surface, and the CLI's compare and sweep fail
//! cleanly on bad input.

mod common;
use common::microsurf;

use microsurf::analytic::{
    BinRule, Brdf, G2Form, MicrofacetBrdf, Ndf, Phong, bin_averages_with, direction,
};
use microsurf::compare::{CompareOptions, FitSet, ModelKind, compare_run, fit};
use microsurf::engine::rng;
use microsurf::report::SurfaceReport;
use microsurf::report::{EnsembleReport, IncidentTable, RunTable};
use microsurf::run::pipeline::{self, RunOptions};
use microsurf::scene::Scene;
use microsurf::table::{Binning, Counters};
use rand::RngExt;

const SYNTHETIC: &str = r#"
seed = 11
[surface]
alpha = 0.25
[material]
channels = ["r"]
[beam]
rays = 1000000
theta_i_deg = [0, 30, 60]
[table]
theta_bins = 18
phi_bins = 36
"#;

/// Relative noise per bin of the synthetic tables.
const NOISE: f64 = 0.02;

/// A table whose bins are `model`'s bin averages (16 × 16 Gauss-Legendre nodes, far finer
/// than the fit's rule) times (1 + NOISE·N(0, 1)), standard error NOISE × value, and 1000
/// rays in every bin above 1e-3 of the direction's peak (0 elsewhere, so those are not judged).
fn synthetic_table<B: Brdf>(model: &B, seed: u64) -> (RunTable, Vec<Vec<f64>>) {
    let scene = Scene::from_toml_str(SYNTHETIC, "<test>").unwrap();
    let binning = Binning::new(18, 36);
    let mut exact = vec![];
    let incidents: Vec<IncidentTable> = scene
        .beam()
        .incident
        .iter()
        .enumerate()
        .map(|(k, inc)| {
            let wi = direction(inc.theta_i_deg.to_radians(), inc.phi_i_deg.to_radians());
            let avg = bin_averages_with(model, wi, &binning, BinRule::GaussLegendre(16));
            let peak = avg.iter().copied().fold(0.0, f64::max);
            let mut r = rng::stream(seed, rng::tag::TEST, &[k as u64]);
            let mut gauss = || {
                let (u, v): (f64, f64) = (r.random(), r.random());
                (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
            };
            let brdf: Vec<f64> = avg.iter().map(|a| a * (1.0 + NOISE * gauss())).collect();
            let table = IncidentTable {
                incident: *inc,
                counters: Counters::default(),
                albedo: vec![1.0],
                albedo_stderr: vec![0.0],
                albedo_stderr_ray: vec![0.0],
                albedo_by_bounce: vec![],
                stderr_ray: avg.iter().map(|a| NOISE * a).collect(),
                stderr: avg.iter().map(|a| NOISE * a).collect(),
                rays: avg
                    .iter()
                    .map(|&a| if a > 1e-3 * peak { 1000 } else { 0 })
                    .collect(),
                brdf,
                segments: 0,
                edge_skips: 0,
            };
            exact.push(avg);
            table
        })
        .collect();
    let surface = SurfaceReport {
        alpha_requested: 0.25,
        alpha_measured: 0.25,
        alpha_x_requested: 0.25,
        alpha_y_requested: 0.25,
        alpha_x_measured: 0.25,
        alpha_y_measured: 0.25,
        orientation_deg_requested: 0.0,
        orientation_deg_measured: None,
        orientation_deg_field: None,
        alpha_field: 0.25,
        points: 0,
        points_requested: 0,
        duplicates_merged: 0,
        triangles: 0,
        modes: 0,
        points_per_correlation_length: 0.0,
        height_min: 0.0,
        height_max: 0.0,
        height_rms: 0.0,
        heightmap: None,
    };
    let ensemble = EnsembleReport::one_tile(
        scene.seed(),
        scene.beam().rays,
        surface.clone(),
        incidents.iter().map(|i| i.albedo.clone()).collect(),
    );
    let t = RunTable {
        version: "test".into(),
        scene,
        surface,
        ensemble,
        timing: Default::default(),
        binning,
        incidents,
        orders: Vec::new(),
    };
    (t, exact)
}

/// Standard errors of the parameters of `make(p)` from the linearised fit: the inverse of
/// JᵀWJ with J the derivative of the judged bins' averages (central differences of 1e-4
/// relative) and W = 1/σ² = 1/(NOISE f)².
fn param_stderrs<B: Brdf>(table: &RunTable, p: &[f64], make: impl Fn(&[f64]) -> B) -> Vec<f64> {
    let k = p.len();
    let rule = BinRule::GaussLegendre(8);
    let mut rows: Vec<Vec<f64>> = vec![]; // one row of J per judged bin, pre-scaled by 1/σ
    let mut cols: Vec<Vec<f64>> = vec![vec![]; k];
    for (j, col) in cols.iter_mut().enumerate() {
        let h = 1e-4 * p[j].abs().max(1e-3);
        let (mut a, mut b) = (p.to_vec(), p.to_vec());
        a[j] += h;
        b[j] -= h;
        let (ma, mb, m0) = (make(&a), make(&b), make(p));
        for inc in &table.incidents {
            let wi = direction(
                inc.incident.theta_i_deg.to_radians(),
                inc.incident.phi_i_deg.to_radians(),
            );
            let fa = bin_averages_with(&ma, wi, &table.binning, rule);
            let fb = bin_averages_with(&mb, wi, &table.binning, rule);
            let f0 = bin_averages_with(&m0, wi, &table.binning, rule);
            for bin in 0..table.binning.len() {
                if inc.rays[bin] >= 100 {
                    col.push((fa[bin] - fb[bin]) / (2.0 * h) / (NOISE * f0[bin]));
                }
            }
        }
    }
    for i in 0..cols[0].len() {
        rows.push(cols.iter().map(|c| c[i]).collect());
    }
    let mut m = vec![vec![0.0; k]; k];
    for r in &rows {
        for a in 0..k {
            for b in 0..k {
                m[a][b] += r[a] * r[b];
            }
        }
    }
    invert(m)
        .iter()
        .enumerate()
        .map(|(i, r)| r[i].sqrt())
        .collect()
}

/// Gauss-Jordan inverse of a small symmetric positive definite matrix.
fn invert(mut m: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let n = m.len();
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for c in 0..n {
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
    inv
}

// The fit rule (3 × 3 midpoint nodes per bin by default) has its own systematic error, which
// with 2 % noise on ~1000 bins is larger than the statistical one: measured, the default rule
// fits n = 39.83 for 40 (−0.42 %, 5σ) and α = 0.25010 for 0.25 (+0.04 %, 4σ). So the recovery
// tests fit with 8 × 8 nodes (FINE), where what is left is the noise, and check the default
// rule separately against a bias allowance (QUADRATURE_BIAS, relative).
const FINE: CompareOptions = CompareOptions {
    channel: 0,
    min_rays: 100,
    fit_nodes: 8,
    final_nodes: 8,
    max_walks: 1,
};
const QUADRATURE_BIAS: f64 = 0.006;

// Tolerance of the recovery tests: 4 of the standard errors the fit reports (the sandwich of
// its objective, checked against the scatter over seeds by
// `reported_alpha_stderr_matches_the_scatter_over_seeds`). The objective (a symmetric χ² on
// bin energies, weights ∝ 1/P) is not the optimal one for these tables, whose noise is a
// constant relative 2 % (optimal weights ∝ 1/P², `param_stderrs`): its spread is larger than
// the optimal one (measured: 1.2–4 × for these models), never smaller, which the tests check
// too. 4σ has a false-failure rate far below 1 % for the fixed seeds used.
const SIGMAS: f64 = 4.0;

#[test]
fn phong_fit_recovers_the_parameters_of_a_noisy_phong_table() {
    let truth = [0.15, 0.7, 40.0];
    let make = |p: &[f64]| Phong::normalized(p[0], p[1], p[2]);
    let (table, _) = synthetic_table(&make(&truth), 5);
    let c = compare_run(&table, None, &FINE).unwrap();
    let f = c.overall_fit(ModelKind::Phong).unwrap();
    let got = [f.kd.unwrap(), f.ks.unwrap(), f.exponent.unwrap()];
    let optimal = param_stderrs(&table, &truth, make);
    let reported = [f.kd_stderr, f.ks_stderr, f.exponent_stderr].map(Option::unwrap);
    for i in 0..3 {
        let z = (got[i] - truth[i]) / reported[i];
        eprintln!(
            "param {i}: {} vs {} (reported stderr {}, z {z:.2}; optimal stderr {})",
            got[i], truth[i], reported[i], optimal[i]
        );
        assert!(
            z.abs() < SIGMAS,
            "param {i}: {} vs {} ± {}",
            got[i],
            truth[i],
            reported[i]
        );
        // No unbiased fit can beat the optimal weighting (Cramér–Rao); 10 × would mean the
        // objective had thrown most of the table away.
        assert!(
            (0.9 * optimal[i]..10.0 * optimal[i]).contains(&reported[i]),
            "param {i}: reported stderr {} vs optimal {}",
            reported[i],
            optimal[i]
        );
    }
    let d = compare_run(&table, None, &CompareOptions::default()).unwrap();
    let n = d.overall_fit(ModelKind::Phong).unwrap().exponent.unwrap();
    let allowed = SIGMAS * reported[2] + QUADRATURE_BIAS * truth[2];
    assert!((n - truth[2]).abs() < allowed, "default rule: n = {n}");
    // Every direction alone fits it too, within its own (larger) uncertainty: a loose 3 %.
    for d in &c.directions {
        let f = d.fits.iter().find(|f| f.model == ModelKind::Phong).unwrap();
        let n = f.exponent.unwrap();
        assert!(
            (n / truth[2] - 1.0).abs() < 0.03,
            "{:?}: n = {n}",
            d.incident
        );
    }
    // The fitted model is then as good as the noise: rel RMS ≈ NOISE, χ²/dof ≈ 1.
    assert!(f.rel_rms < 1.2 * NOISE, "rel RMS {}", f.rel_rms);
    assert!(
        (f.chi2_per_dof - 1.0).abs() < 0.15,
        "χ²/dof {}",
        f.chi2_per_dof
    );
}

#[test]
fn beckmann_fit_recovers_alpha_of_a_noisy_beckmann_table() {
    let truth = 0.25;
    let make = |p: &[f64]| MicrofacetBrdf::new(Ndf::beckmann(p[0]), G2Form::HeightCorrelated);
    let (table, _) = synthetic_table(&make(&[truth]), 6);
    let c = compare_run(&table, None, &FINE).unwrap();
    let f = c.overall_fit(ModelKind::BeckmannCorrelated).unwrap();
    let got = f.alpha_x.unwrap();
    let optimal = param_stderrs(&table, &[truth], make)[0];
    let se = f.alpha_stderr.unwrap();
    eprintln!("alpha {got} vs {truth} ± {se} (optimal stderr {optimal})");
    assert!(
        ((got - truth) / se).abs() < SIGMAS,
        "{got} vs {truth} ± {se}"
    );
    assert!(
        (0.9 * optimal..10.0 * optimal).contains(&se),
        "reported stderr {se} vs optimal {optimal}"
    );
    let d = compare_run(&table, None, &CompareOptions::default()).unwrap();
    let a = d
        .overall_fit(ModelKind::BeckmannCorrelated)
        .unwrap()
        .alpha_x
        .unwrap();
    let allowed = SIGMAS * se + QUADRATURE_BIAS * truth;
    assert!((a - truth).abs() < allowed, "default rule: α = {a}");
    // The prediction at the true α needs no fit and matches as well.
    let p = c.overall_fit(ModelKind::BeckmannMeasured).unwrap();
    assert!(
        (p.chi2_per_dof - 1.0).abs() < 0.15,
        "χ²/dof {}",
        p.chi2_per_dof
    );
    // Blinn-Phong is a different lobe: it must not look as good as the truth.
    let b = c.overall_fit(ModelKind::BlinnPhong).unwrap();
    assert!(
        b.chi2_per_dof > p.chi2_per_dof,
        "{} vs {}",
        b.chi2_per_dof,
        p.chi2_per_dof
    );
}

#[test]
fn reported_alpha_stderr_matches_the_scatter_over_seeds() {
    // 40 noisy Beckmann tables (seeds 100..140, the same truth): the standard deviation of the
    // fitted α over the seeds must match the mean reported standard error. With 40 samples the
    // sample deviation has a relative spread of 1/√78 ≈ 11 %; the band [0.65, 1.5] is > 3 of
    // those each side (false-failure rate < 0.3 %), and fails for a sandwich off by ~1.5 ×.
    let truth = 0.25;
    let make = |a: f64| MicrofacetBrdf::new(Ndf::beckmann(a), G2Form::HeightCorrelated);
    let (mut fitted, mut reported) = (vec![], vec![]);
    for seed in 100..140 {
        let (table, _) = synthetic_table(&make(truth), seed);
        let sets: Vec<FitSet> = table
            .incidents
            .iter()
            .map(|inc| FitSet::new(inc, &table.binning, 0, 3))
            .collect();
        let refs: Vec<&FitSet> = sets.iter().collect();
        let f = fit::fit_alpha(&refs, make);
        fitted.push(f.param);
        reported.push(f.stderr.param.unwrap());
    }
    let n = fitted.len() as f64;
    let mean = fitted.iter().sum::<f64>() / n;
    let sd = (fitted.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = reported.iter().sum::<f64>() / n;
    eprintln!("α over seeds: mean {mean}, sd {sd}; mean reported stderr {se}");
    assert!((0.65..1.5).contains(&(sd / se)), "sd {sd} vs reported {se}");
}

const GLOSSY: &str = r#"
seed = 3
[surface]
alpha = ALPHA
correlation_length = 0.1
points = 16384
[beam]
rays = 100000
theta_i_deg = [0, 30, 60]
[table]
theta_bins = 18
phi_bins = 36
"#;

fn simulate(alpha: f64) -> microsurf::compare::Comparison {
    let scene =
        Scene::from_toml_str(&GLOSSY.replace("ALPHA", &alpha.to_string()), "<test>").unwrap();
    let microsurf::RunOutput { report, mesh } =
        pipeline::run(&scene, &RunOptions::default()).unwrap();
    let table = RunTable::from_report(&report);
    compare_run(&table, Some(&mesh), &CompareOptions::default()).unwrap()
}

#[test]
fn fitted_blinn_phong_exponent_tracks_walter_and_lambert_error_falls_with_alpha() {
    // Measured on these scenes (seed 3): the whole-table Blinn-Phong exponent is 1.03, 1.03,
    // 1.00 × (2/α² − 2) at α = 0.1, 0.2, 0.3 (measured α). (The relative-error fit used before
    // the energy objective gave 1.25–1.28: it weighed every judged bin's relative error alike,
    // so the diffuse term took the multiply scattered tails and sharpened the lobe.) Tolerance:
    // the ratio in [0.9, 1.15], and the exponent falls with α.
    let mut last = f64::INFINITY;
    let mut lambert = vec![];
    for alpha in [0.1, 0.2, 0.3] {
        let c = simulate(alpha);
        let n = c
            .overall_fit(ModelKind::BlinnPhong)
            .unwrap()
            .exponent
            .unwrap();
        let walter = 2.0 / c.alpha_measured.powi(2) - 2.0;
        eprintln!("alpha {alpha}: Blinn-Phong n = {n:.2}, 2/α²−2 = {walter:.2}");
        assert!(
            (0.9..1.15).contains(&(n / walter)),
            "α = {alpha}: {n} vs {walter}"
        );
        assert!(n < last, "α = {alpha}: {n} not below {last}");
        last = n;
        if alpha == 0.1 {
            lambert.push(c.overall_fit(ModelKind::Lambert).unwrap().rel_rms);
        }
    }
    // Lambert's error at α = 0.1, 0.4, 1.0: measured 1.00 (k_d = 0: a Lambertian that lights
    // the whole hemisphere fits a sharp lobe worse than nothing), 0.47, 0.26; each step must
    // fall by at least 0.1.
    for alpha in [0.4, 1.0] {
        lambert.push(
            simulate(alpha)
                .overall_fit(ModelKind::Lambert)
                .unwrap()
                .rel_rms,
        );
    }
    eprintln!("Lambert rel RMS at α = 0.1, 0.4, 1.0: {lambert:?}");
    assert!(
        lambert[0] > lambert[1] + 0.1 && lambert[1] > lambert[2] + 0.1,
        "{lambert:?}"
    );
}

const SMALL: &str = r#"
seed = 3
[surface]
alpha = 0.4
correlation_length = 0.1
points = 2048
[beam]
rays = 20000
theta_i_deg = [0, 45]
[table]
theta_bins = 9
phi_bins = 18
"#;

#[test]
fn compare_fails_cleanly_on_missing_or_malformed_run_directories() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = microsurf(&["compare", "nowhere"], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nowhere"), "{err}");
    std::fs::create_dir(dir.path().join("bad")).unwrap();
    std::fs::write(dir.path().join("bad/run.json"), "{ not json").unwrap();
    let (code, _, err) = microsurf(&["compare", "bad"], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("run.json"), "{err}");
    assert!(!dir.path().join("bad/compare.csv").exists());
}

#[test]
fn compare_and_sweep_write_their_files() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SMALL).unwrap();
    let (code, _, err) = microsurf(&["run", "s.toml", "--out", "r", "--no-plots"], dir.path());
    assert_eq!(code, 0, "{err}");
    std::fs::remove_file(dir.path().join("r/compare.csv")).unwrap();
    let (code, out, err) = microsurf(&["compare", "r"], dir.path());
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("measured-ndf"), "{out}");
    let csv = std::fs::read_to_string(dir.path().join("r/compare.csv")).unwrap();
    assert!(
        csv.starts_with(microsurf::compare::write::CSV_HEADER),
        "{csv}"
    );
    // 2 directions + the whole table, 9 models each (the Smith microsurface walk is for
    // tables with orders).
    assert_eq!(csv.lines().count(), 1 + 3 * 9, "{csv}");
    assert!(!csv.contains("smith-walk"), "{csv}");
    // Every row has the header's fields; the fitted α carries its standard error, in the
    // file and in the printed table (alpha=0.1234±0.0012).
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in csv.lines() {
        assert_eq!(line.split(',').count(), header.len(), "{line}");
    }
    let row: Vec<&str> = csv
        .lines()
        .find(|l| l.starts_with("all,,,beckmann-correlated,"))
        .unwrap()
        .split(',')
        .collect();
    let se: f64 = row[col("alpha_stderr")].parse().unwrap();
    let alpha: f64 = row[col("alpha_x")].parse().unwrap();
    assert!(se > 0.0 && se < 0.1 * alpha, "α {alpha} ± {se}");
    assert_eq!(row[col("kd_stderr")], "");
    assert!(out.contains(&format!("alpha={alpha:.4}±{se:.4}")), "{out}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r/compare.json")).unwrap())
            .unwrap();
    assert_eq!(json["directions"].as_array().unwrap().len(), 2);

    // Twice, with --panels: the second sweep replaces the first one's panel figures.
    let args = [
        "sweep", "s.toml", "--alphas", "0.2,0.6", "--out", "sw", "--panels",
    ];
    for _ in 0..2 {
        let (code, out, err) = microsurf(&args, dir.path());
        assert_eq!(code, 0, "{err}");
        assert!(out.contains(", plus 4 single-panel figures"), "{out}");
    }
    let (code, _, err) = microsurf(&[&args[..], &["--no-plots"]].concat(), dir.path());
    assert_eq!(code, 2, "--panels draws nothing without plots: {err}");
    let sweep = std::fs::read_to_string(dir.path().join("sw/sweep.csv")).unwrap();
    assert!(sweep.starts_with("alpha_requested,alpha_measured,albedo_0,albedo_45,phong_n"));
    assert_eq!(sweep.lines().count(), 3, "{sweep}");
    for p in [
        "sw/sweep.png",
        "sw/panel-sweep-a0.2.png",
        "sw/panel-sweep-a0.6.svg",
        "sw/panel-sweep-exponents.png",
        "sw/panel-sweep-errors.svg",
        "sw/alpha_0.2/run.json",
        "sw/alpha_0.6/compare.csv",
    ] {
        assert!(dir.path().join(p).is_file(), "{p} missing");
    }
}

#[test]
fn sweep_rejects_bad_alphas_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SMALL).unwrap();
    for bad in ["0.1,abc", "0,0.2", "0.1,,0.2", "0.2,0.2", "7", "nan", ""] {
        let (code, _, err) = microsurf(
            &["sweep", "s.toml", "--alphas", bad, "--out", "sw"],
            dir.path(),
        );
        assert_eq!(code, 2, "{bad:?}: {err}");
        assert!(err.contains("--alphas"), "{bad:?}: {err}");
        assert!(!dir.path().join("sw").exists(), "{bad:?} left output");
    }
    let (code, _, err) = microsurf(&["sweep", "missing.toml", "--out", "sw"], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing.toml"), "{err}");
}

/// The flags a fit's parameters call for, worked out from compare.json's numbers alone: an
/// exponent or α at an end of its search range (0.1 – 1e5, 0.003 – 4, within 1e-6 relative),
/// Lambert's k_d > 1, Phong's or Blinn-Phong's k_d + k_s > 1.
fn expected_flags(f: &serde_json::Value) -> Vec<String> {
    let get = |k: &str| f[k].as_f64();
    let at = |v: f64, lo: f64, hi: f64, name: &str| {
        if v <= lo * (1.0 + 1e-6) {
            vec![format!("{name}-at-lower-bound")]
        } else if v >= hi * (1.0 - 1e-6) {
            vec![format!("{name}-at-upper-bound")]
        } else {
            vec![]
        }
    };
    match f["model"].as_str().unwrap() {
        "lambert" => match get("kd") {
            Some(kd) if kd > 1.0 => vec!["kd-above-1".to_string()],
            _ => vec![],
        },
        "phong" | "blinn-phong" => {
            let mut v = at(get("exponent").unwrap(), 0.1, 1e5, "exponent");
            if get("kd").unwrap() + get("ks").unwrap() > 1.0 {
                v.push("kd-plus-ks-above-1".to_string());
            }
            v
        }
        "beckmann-measured" | "measured-ndf" => vec![],
        _ => at(get("alpha_x").unwrap(), 0.003, 4.0, "alpha"),
    }
}

#[test]
fn fits_that_leave_physics_are_flagged_and_good_ones_are_not() {
    // A near-mirror (α = 1e-4) puts everything in a few bins. The energy objective keeps
    // Lambert's k_d near what the table reflects (a Lambertian lights the whole hemisphere,
    // which the empty bins count against it: here k_d = 0, where the old relative-error fit
    // gave k_d in the hundreds), but Phong's and Blinn-Phong's weights k_d + k_s exceed 1
    // (their lobes are normalised at normal incidence and lose energy at 30°–60°), which must
    // be flagged. Every fit of every scope carries exactly the flags its numbers call for. A
    // glossy α = 0.3 surface fits α well inside its range.
    let dir = tempfile::tempdir().unwrap();
    let scene = |alpha: f64| {
        format!(
            "seed = 1\n[surface]\nalpha = {alpha}\npoints = 16384\n[beam]\nrays = 100000\n\
             theta_i_deg = [30, 60]\n[table]\ntheta_bins = 18\nphi_bins = 36\n"
        )
    };
    let json_of = |out: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(out).join("compare.json")).unwrap(),
        )
        .unwrap()
    };
    let flags_of = |json: &serde_json::Value| {
        json["overall"]["fits"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                let flags: Vec<String> = f["flags"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|g| g.as_str().unwrap().to_string())
                    .collect();
                (f["model"].as_str().unwrap().to_string(), flags)
            })
            .collect::<std::collections::HashMap<_, _>>()
    };
    for (name, alpha) in [("mirror", 1e-4), ("glossy", 0.3)] {
        std::fs::write(dir.path().join(format!("{name}.toml")), scene(alpha)).unwrap();
        let (code, out, err) = microsurf(
            &["run", &format!("{name}.toml"), "--out", name, "--no-plots"],
            dir.path(),
        );
        assert_eq!(code, 0, "{err}");
        if name == "mirror" {
            assert!(out.contains("! kd + ks > 1"), "{out}");
        }
        let json = json_of(name);
        let scopes = json["directions"]
            .as_array()
            .unwrap()
            .iter()
            .chain(std::iter::once(&json["overall"]));
        for scope in scopes {
            for f in scope["fits"].as_array().unwrap() {
                let got: Vec<String> = f["flags"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|g| g.as_str().unwrap().to_string())
                    .collect();
                assert_eq!(got, expected_flags(f), "{name}: {f}");
            }
        }
    }
    let mj = json_of("mirror");
    let m = flags_of(&mj);
    let lambert = mj["overall"]["fits"][0].clone();
    assert_eq!(lambert["model"], "lambert");
    assert!(lambert["kd"].as_f64().unwrap() <= 1.0, "{lambert}");
    assert!(m["lambert"].is_empty(), "{m:?}");
    for model in ["phong", "blinn-phong"] {
        assert!(
            m[model].contains(&"kd-plus-ks-above-1".to_string()),
            "{model}: {m:?}"
        );
    }
    let csv = std::fs::read_to_string(dir.path().join("mirror/compare.csv")).unwrap();
    assert!(
        csv.lines()
            .any(|l| l.starts_with("all,,,phong,") && l.ends_with(",kd-plus-ks-above-1")),
        "{csv}"
    );
    let g = flags_of(&json_of("glossy"));
    for model in [
        "beckmann-correlated",
        "ggx-correlated",
        "phong",
        "blinn-phong",
    ] {
        assert!(
            g[model].iter().all(|f| !f.contains("bound")),
            "{model}: {:?}",
            g[model]
        );
    }
}

#[test]
fn a_table_brighter_than_lambert_allows_is_flagged() {
    // A Lambertian table of k_d = 1.5 (reflects more than it receives): the fit recovers it
    // and says it is not physical.
    let (table, _) = synthetic_table(&microsurf::analytic::Lambert::new(1.5), 7);
    let c = compare_run(&table, None, &CompareOptions::default()).unwrap();
    let f = c.overall_fit(ModelKind::Lambert).unwrap();
    let kd = f.kd.unwrap();
    assert!((kd / 1.5 - 1.0).abs() < 0.01, "k_d {kd}");
    assert_eq!(
        f.flags.iter().map(|g| g.name()).collect::<Vec<_>>(),
        ["kd-above-1"]
    );
}

const CONVERGENCE: &str = r#"
seed = 5
[surface]
alpha = 0.3
correlation_length = 0.1
points = 16384
[material]
channels = ["r"]
[beam]
rays = RAYS
theta_i_deg = [0, 45]
[table]
theta_bins = 18
phi_bins = 24
"#;

/// The whole-table fits of the convergence scene at `rays` rays per direction (Beckmann α,
/// GGX α, Lambert k_d), each with its reported standard error.
fn whole_table_fits(rays: u64) -> [(f64, f64); 3] {
    let scene =
        Scene::from_toml_str(&CONVERGENCE.replace("RAYS", &rays.to_string()), "<test>").unwrap();
    let microsurf::RunOutput { report, mesh: _ } =
        pipeline::run(&scene, &RunOptions::default()).unwrap();
    let c = compare_run(
        &RunTable::from_report(&report),
        None,
        &CompareOptions::default(),
    )
    .unwrap();
    let fit = |k| c.overall_fit(k).unwrap();
    let (b, g, l) = (
        fit(ModelKind::BeckmannCorrelated),
        fit(ModelKind::GgxCorrelated),
        fit(ModelKind::Lambert),
    );
    [
        (b.alpha_x.unwrap(), b.alpha_stderr.unwrap()),
        (g.alpha_x.unwrap(), g.alpha_stderr.unwrap()),
        (l.kd.unwrap(), l.kd_stderr.unwrap()),
    ]
}

#[test]
fn whole_table_fits_converge_as_rays_grow() {
    // The same surface (seed 5) at 80 000 and 16 × as many rays per direction: what the fit
    // estimates must not depend on how many bins the rays happen to fill. Tolerances: α within
    // 1 %, k_d within 2 %. Measured: Beckmann α 0.2942 / 0.2946 (−0.11 %), GGX α 0.2577 /
    // 0.2583 (−0.23 %), Lambert k_d 0.6769 / 0.6770 (−0.01 %); the relative-error fit this
    // replaced gave 0.3130 / 0.2509 (+24.8 %), 0.3069 / 0.1721 (+78 %), 0.860 / 0.116 (+644 %).
    // Significance: the tolerances are ≥ 3.3 combined reported standard errors of the two
    // counts (GGX, the noisiest, 0.30 % against 1 %; Beckmann 0.16 %; Lambert 0.32 % against
    // 2 %), so another seed would fail by noise alone with probability ≲ 0.1 %; each difference
    // must also stay within 4 of them (measured z = −0.69, −0.74, −0.04).
    let lo = whole_table_fits(80_000);
    let hi = whole_table_fits(1_280_000);
    eprintln!("80 000 rays: {lo:?}; 1 280 000 rays: {hi:?}");
    for (name, i, tol) in [
        ("beckmann α", 0, 0.01),
        ("ggx α", 1, 0.01),
        ("lambert k_d", 2, 0.02),
    ] {
        let ((lo, lo_se), (hi, hi_se)) = (lo[i], hi[i]);
        let r = lo / hi - 1.0;
        assert!(r.abs() < tol, "{name}: {lo} vs {hi} ({:+.2} %)", 100.0 * r);
        let z = (lo - hi) / lo_se.hypot(hi_se);
        eprintln!("{name}: {:+.2} %, z = {z:.2}", 100.0 * r);
        assert!(z.abs() < 4.0, "{name}: {lo} ± {lo_se} vs {hi} ± {hi_se}");
    }
}
