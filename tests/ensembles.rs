//! Ensembles of surfaces (`[surface] realizations = R`): the table is the mean of R independent
//! tiles, its standard error comes from their spread, and two ensembles of different seeds
//! agree within those errors, which one tile's ray-only errors cannot do.

mod common;

use common::microsurf;
use microsurf::engine::rng::realization_seed;
use microsurf::engine::tile::build_surface;
use microsurf::report::{IncidentTable, RunTable};
use microsurf::run::pipeline::{RunOptions, realization_rays, run};
use microsurf::scene::Scene;
use microsurf::stats::{Estimates, WeightedOptions, chi2_difference};

/// α = 0.3, 16 384 points (ℓ = 0.05), one bounce, θi = 0° and 30°, 18 × 24 bins.
fn single_scattering(seed: u64, realizations: usize, rays: u64) -> Scene {
    let mut spec = common::spec(0.3, 16_384);
    spec.correlation_length = 0.05;
    spec.realizations = realizations;
    let mut s = common::parts(
        spec,
        common::effects(true, true, 1),
        &[0.0, 30.0],
        rays,
        (18, 24),
    );
    s.seed = seed;
    s.material.channels = vec!["r".into()];
    s.material.fresnel = microsurf::scene::Fresnel::None {
        reflectance: vec![1.0],
    };
    s.validate().unwrap()
}

fn table(scene: &Scene, threads: Option<usize>) -> RunTable {
    let opts = RunOptions { threads };
    RunTable::from_report(&run(scene, &opts).unwrap().report)
}

/// χ² of the bin-by-bin differences of two tables through their own standard errors
/// (`stderr`, or the ray-only `stderr_ray`), over bin pairs with at least 100 paths together.
fn agreement(a: &RunTable, b: &RunTable, ray_only: bool) -> microsurf::stats::Chi2Test {
    let cat = |t: &RunTable, f: fn(&IncidentTable) -> &Vec<f64>| -> Vec<f64> {
        t.incidents.iter().flat_map(|i| f(i).clone()).collect()
    };
    fn ray(i: &IncidentTable) -> &Vec<f64> {
        &i.stderr_ray
    }
    fn both(i: &IncidentTable) -> &Vec<f64> {
        &i.stderr
    }
    let err: fn(&IncidentTable) -> &Vec<f64> = if ray_only { ray } else { both };
    let (va, sa) = (cat(a, |i| &i.brdf), cat(a, err));
    let (vb, sb) = (cat(b, |i| &i.brdf), cat(b, err));
    let rays =
        |t: &RunTable| -> Vec<u64> { t.incidents.iter().flat_map(|i| i.rays.clone()).collect() };
    let (ra, rb) = (rays(a), rays(b));
    chi2_difference(
        Estimates {
            values: &va,
            stderrs: &sa,
            rays: &ra,
        },
        Estimates {
            values: &vb,
            stderrs: &sb,
            rays: &rb,
        },
        &WeightedOptions::default(),
    )
    .unwrap()
}

/// Seeds 1 and 2, 400 000 rays per direction, significance 0.01. Measured: R = 16 gives
/// χ²/dof 0.97 on 648 bins through the ensemble errors (3.9 through the ray-only errors, which
/// leave the tiles out); one tile each gives χ²/dof 61: tile-to-tile variance is 60 times the
/// ray noise here, and only the ensemble's error bars hold it.
#[test]
fn ensembles_of_different_seeds_agree_within_their_own_error_bars() {
    let rays = 400_000;
    let a = table(&single_scattering(1, 16, rays), None);
    let b = table(&single_scattering(2, 16, rays), None);
    let t = agreement(&a, &b, false);
    let per_dof = t.statistic / t.dof as f64;
    eprintln!(
        "R = 16: chi2/dof {per_dof:.3} on {} dof, p = {:.3}",
        t.dof, t.p_value
    );
    assert!(t.dof > 400, "{} bins judged", t.dof);
    assert!(
        (0.8..=1.25).contains(&per_dof) && t.p_value >= 0.01,
        "chi2/dof {per_dof} on {} dof, p = {}",
        t.dof,
        t.p_value
    );
    // The ray-only errors leave tile variance out: the same differences are far beyond them.
    let ray = agreement(&a, &b, true);
    assert!(
        ray.statistic / ray.dof as f64 > 2.0,
        "ray-only chi2/dof {}",
        ray.statistic / ray.dof as f64
    );
    // Reported, not asserted: one tile per seed.
    let one = agreement(
        &table(&single_scattering(1, 1, rays), None),
        &table(&single_scattering(2, 1, rays), None),
        false,
    );
    eprintln!(
        "R = 1: chi2/dof {:.1} on {} dof (ray-only errors: tile variance not included)",
        one.statistic / one.dof as f64,
        one.dof
    );
}

#[test]
fn an_ensemble_does_not_depend_on_the_thread_count() {
    let s = single_scattering(3, 5, 20_003);
    let one = run(&s, &RunOptions { threads: Some(1) }).unwrap();
    let two = run(&s, &RunOptions { threads: Some(2) }).unwrap();
    assert_eq!(one.report.incidents, two.report.incidents);
    assert_eq!(one.report.ensemble, two.report.ensemble);
    // The rays are split evenly: 20 003 = 4 × 4 001 + 3 999.
    let rays: Vec<u64> = one.report.ensemble.members.iter().map(|m| m.rays).collect();
    assert_eq!(rays, [4001, 4001, 4001, 4000, 4000]);
    assert!(
        one.report
            .incidents
            .iter()
            .all(|i| i.tally.counters.launched == 20_003)
    );
}

#[test]
fn realization_zero_is_the_one_tile_run_and_each_realization_stands_alone() {
    let mut s = single_scattering(4, 1, 6_000);
    let single = run(&s, &RunOptions::default()).unwrap().report;
    s = s
        .edit(|p| {
            p.surface.realizations = 3;
            p.beam.rays = 18_000;
        })
        .unwrap();
    let ens = run(&s, &RunOptions::default()).unwrap().report;
    // Realization 0 has the scene's seed and a third of the rays: the one-tile run exactly.
    assert_eq!(ens.ensemble.members[0].seed, s.seed());
    assert_eq!(ens.ensemble.members[0].surface, single.surface);
    assert_eq!(
        ens.ensemble.members[0].albedo,
        single
            .incidents
            .iter()
            .map(|i| i.tally.albedo())
            .collect::<Vec<_>>()
    );
    // Realization 2 rebuilt alone from its seed has the statistics the ensemble recorded.
    let seed = realization_seed(s.seed(), 2);
    assert_ne!(seed, s.seed());
    let alone = build_surface(s.surface(), seed).unwrap();
    assert_eq!(alone.report, ens.ensemble.members[2].surface);
    assert_eq!(realization_rays(18_000, 3, 2), 6_000);
    // The table is the mean of the members' albedos, and the counts add up.
    for (k, inc) in ens.incidents.iter().enumerate() {
        let mean: f64 = ens
            .ensemble
            .members
            .iter()
            .map(|m| m.albedo[k][0])
            .sum::<f64>()
            / 3.0;
        assert!((inc.albedo()[0] - mean).abs() < 1e-15, "{k}");
        assert_eq!(inc.tally.counters.launched, 18_000);
        assert!(inc.tally.counters.balanced());
    }
    // The ensemble's α is the RMS of its members'.
    let a: Vec<f64> = ens
        .ensemble
        .members
        .iter()
        .map(|m| m.surface.alpha_measured)
        .collect();
    let rms = (a.iter().map(|x| x * x).sum::<f64>() / 3.0).sqrt();
    assert!((ens.surface.alpha_measured - rms).abs() < 1e-15);
}

fn write_scene(dir: &std::path::Path, name: &str, realizations: usize, rays: u64) -> String {
    let text = format!(
        "seed = 5\n[surface]\nalpha = 0.3\npoints = 2048\nrealizations = {realizations}\n\
         [effects]\nmax_bounces = 4\n[material]\nchannels = [\"r\"]\n[beam]\nrays = {rays}\n\
         theta_i_deg = [0, 40]\n[table]\ntheta_bins = 9\nphi_bins = 12\n"
    );
    std::fs::write(dir.join(name), text).unwrap();
    name.to_string()
}

#[test]
fn an_ensemble_run_directory_reads_back_and_its_records_are_checked() {
    let d = tempfile::tempdir().unwrap();
    let s = write_scene(d.path(), "e.toml", 4, 40_000);
    let (code, out, err) = microsurf(&["run", &s, "--out", "e", "--no-plots"], d.path());
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("ensemble: 4 realizations"), "{out}");
    let back = microsurf::io::read::read_run_dir(&d.path().join("e")).unwrap();
    assert_eq!(back.ensemble.realizations, 4);
    assert!(back.ensemble.tile_variance_in_stderr);
    // stderr and stderr_ray are both read, and differ for an ensemble.
    let inc = &back.incidents[0];
    assert!(inc.stderr.iter().zip(&inc.stderr_ray).any(|(a, b)| a != b));
    let csv = std::fs::read_to_string(d.path().join("e/table.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",rays,stderr_ray"));
    // What is read can be written again, byte for byte.
    let again = d.path().join("again");
    let stage =
        microsurf::io::atomic::Staging::create(&again, microsurf::io::atomic::DirKind::Run, false)
            .unwrap();
    microsurf::io::write_table_files(&back, None, &stage, "").unwrap();
    stage.commit().unwrap();
    for f in ["run.json", "table.csv", "table.exr"] {
        let a = std::fs::read(d.path().join("e").join(f)).unwrap();
        assert!(a == std::fs::read(again.join(f)).unwrap(), "{f}");
    }
    // The measured-NDF model is one tile's: skipped for an ensemble, with the reason.
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("e/compare.json")).unwrap())
            .unwrap();
    let skipped = c["overall"]["skipped"].as_array().unwrap();
    assert!(
        skipped.iter().any(|k| k["model"] == "measured-ndf"
            && k["reason"].as_str().unwrap().contains("4 realizations")),
        "{skipped:?}"
    );
    // A member whose seed is not its realization's is refused by compare, naming it.
    let path = d.path().join("e/run.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v["ensemble"]["members"][2]["seed"] = serde_json::json!(12345);
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let (code, _, err) = microsurf(&["compare", "e"], d.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("ensemble.members[2]"), "{err}");
}

#[test]
fn too_few_rays_for_the_realizations_is_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let s = write_scene(d.path(), "few.toml", 8, 5);
    let (code, _, err) = microsurf(&["run", &s, "--out", "few", "--no-plots"], d.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("beam.rays = 5") && err.contains("surface.realizations = 8"),
        "{err}"
    );
    assert!(!d.path().join("few").exists());
    let s = write_scene(d.path(), "many.toml", 2000, 5000);
    let (code, _, err) = microsurf(&["run", &s, "--out", "many", "--no-plots"], d.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("surface.realizations = 2000"), "{err}");
}

/// Seed 3, 16 realizations of 4 096 points (ℓ = 0.1), 100 000 rays per direction,
/// significance 0.01 (Šidák over the two θi). The isotropic ensemble passes the permutation
/// test; an anisotropic one (αx = 0.2, αy = 0.4) is detected at the smallest p the 999
/// splits can give.
#[test]
fn isotropy_phi_0_vs_90_is_asserted_for_ensembles_and_detects_anisotropy() {
    use microsurf::run::check::{Context, Sizes, isotropy};
    let make = |ax: f64, ay: f64| {
        let mut spec = common::spec(ax, 4096);
        spec.alpha_y = ay;
        spec.realizations = 16;
        common::scene(spec, common::effects(true, true, 32), &[0.0], 1000, (9, 12))
            .with_seed(3)
            .unwrap()
    };
    let sizes = Sizes {
        isotropy_rays: 100_000,
        ..Sizes::default()
    };
    let level = microsurf::stats::sidak_level(0.01, isotropy::THETA_I.len()).unwrap();
    let iso = make(0.3, 0.3);
    let ctx = Context::new(&iso, sizes).unwrap();
    for (theta, t) in isotropy::ensemble_tests(&ctx).unwrap() {
        let t = t.expect("bins to judge");
        eprintln!("isotropic theta_i {theta}: p = {}", t.p_value);
        assert!(t.p_value >= level, "theta_i {theta}: {t:?}");
    }
    let aniso = make(0.2, 0.4);
    let ctx = Context::new(&aniso, sizes).unwrap();
    for (theta, t) in isotropy::ensemble_tests(&ctx).unwrap() {
        let t = t.expect("bins to judge");
        assert_eq!(t.p_value, 1.0 / 1000.0, "theta_i {theta}: {t:?}");
    }
}
