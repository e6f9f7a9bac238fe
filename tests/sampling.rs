//! Stratified and Sobol beams (`beam.sampling`): their standard errors, from independent
//! replicates, stay within ±30 % of the measured error (against the exact NDF-only table, and
//! against an independent run 16 times larger with every effect on); they beat independent
//! rays where the surface is finely sampled; and they keep the tables bit-identical across
//! thread counts and shards.

mod common;

use common::microsurf;
use microsurf::run::accuracy::{AccuracyRow, EffectSet, StudyOptions, study_with};
use microsurf::run::pipeline::{RunOptions, run};
use microsurf::scene::{Sampling, Scene};

const ALL: [Sampling; 3] = [Sampling::Independent, Sampling::Stratified, Sampling::Sobol];

fn rows_of<'a>(rows: &'a [AccuracyRow], sampling: &str) -> Vec<&'a AccuracyRow> {
    rows.iter().filter(|r| r.sampling == sampling).collect()
}

/// Reported error against measured error: within ±30 % for every run of every sampling.
fn assert_honest(rows: &[AccuracyRow]) {
    for r in rows {
        let e = r.ref_error.expect("an error against the reference");
        let q = r.rel_stderr / e;
        assert!(
            (0.7..1.3).contains(&q),
            "{} at {} rays: reported {:.4} % against measured {:.4} % (ratio {q:.2})",
            r.sampling,
            r.rays,
            100.0 * r.rel_stderr,
            100.0 * e
        );
    }
}

#[test]
fn every_sampling_reports_its_error_against_the_exact_ndf_only_table() {
    // Seed 7; 4096 points (about 8200 facets), NDF-only so the table is known exactly,
    // 9 × 36 bins, θi = 35°, 100 000 to 400 000 rays. The check is an average over hundreds of
    // busy bins of 16 replicates each: its own spread is a few per cent, far inside ±30 %.
    let s = common::scene(
        common::spec(0.3, 4096),
        common::effects(false, false, 1),
        &[35.0],
        400_000,
        (9, 36),
    );
    let rows = study_with(
        &s,
        &StudyOptions {
            levels: 3,
            points_levels: 0,
            samplings: ALL.to_vec(),
            effects: vec![EffectSet::Scene],
            reference_factor: 0,
        },
    )
    .unwrap();
    assert_eq!(rows.len(), 9);
    assert!(rows.iter().all(|r| r.reference == "exact"));
    assert_honest(&rows);
    // With 50 rays per facet, spreading the starts evenly removes much of the noise. Without
    // shadowing a start's first number picks the facet: Sobol's x alone is a van der Corput
    // sequence, the multi-jittered x is stratified in n intervals with a random point in each,
    // so at the largest count Sobol measures under half the independent error and
    // stratified under three quarters.
    let last = |m: &str| rows_of(&rows, m).last().unwrap().ref_error.unwrap();
    let ind = last("independent");
    for (m, most) in [("stratified", 0.75), ("sobol", 0.5)] {
        assert!(last(m) < most * ind, "{m}: {} against {ind}", last(m));
        assert_eq!(rows_of(&rows, m)[0].replicates, 16);
    }
}

#[test]
fn every_sampling_reports_its_error_with_every_effect_on() {
    // Seed 7; 4096 points, shadowing, masking and 8 bounces, θi = 0° and 60°, 9 × 36 bins,
    // 200 000 rays per direction, against an independent run of 3.2 million rays on a beam
    // stream of its own (its own noise removed from the measured error). The same study also
    // runs the scene as a single-bounce set (shadowing and masking, one bounce), against an
    // independent reference of its own, and as the NDF-only set, against the exact table.
    let s = common::scene(
        common::spec(0.5, 4096),
        common::effects(true, true, 8),
        &[0.0, 60.0],
        200_000,
        (9, 36),
    );
    let rows = study_with(
        &s,
        &StudyOptions {
            levels: 1,
            points_levels: 0,
            samplings: ALL.to_vec(),
            effects: vec![EffectSet::Full, EffectSet::SingleBounce, EffectSet::NdfOnly],
            reference_factor: 16,
        },
    )
    .unwrap();
    assert_eq!(rows.len(), 9);
    let sets: Vec<&str> = rows.iter().map(|r| r.effects).collect();
    assert_eq!(sets, [["full"; 3], ["single"; 3], ["ndf-only"; 3]].concat());
    for r in &rows {
        let exact = r.effects == "ndf-only";
        assert_eq!(r.reference, if exact { "exact" } else { "independent" });
        assert_eq!(r.reference_rays, (!exact).then_some(3_200_000));
    }
    assert_honest(&rows);
    // The sets simulate what they say (θi = 0°, white facets, first row of each set): with 8
    // bounces nearly every path leaves (the furnace), one bounce terminates the paths that hit
    // the surface again, and NDF-only loses only the rays that facets send below the horizon
    // (without masking nothing sends them back up).
    let albedo = |set: &str| rows.iter().find(|r| r.effects == set).unwrap().albedo;
    let (full, single, ndf) = (albedo("full"), albedo("single"), albedo("ndf-only"));
    assert!(full > 0.999, "full {full}");
    assert!(single < full - 0.01, "single {single}, full {full}");
    assert!(ndf < 1.0 && ndf > single, "ndf-only {ndf}, single {single}");
}

/// A one-tile scene with `sampling`, table.orders on (so the replicate channels sit after the
/// order channels) and three batches of rays per direction.
fn scene(sampling: &str) -> Scene {
    let text = format!(
        "seed = 3
[surface]
alpha = 0.4
points = 2048
correlation_length = 0.1
[material]
fresnel = \"conductor\"
preset = \"gold\"
[beam]
rays = 1100000
theta_i_deg = [10, 65]
sampling = \"{sampling}\"
[table]
theta_bins = 9
phi_bins = 18
orders = true
"
    );
    Scene::from_toml_str(&text, "test.toml").unwrap()
}

#[test]
fn even_samplings_are_bit_identical_across_thread_counts() {
    for m in ["stratified", "sobol"] {
        let s = scene(m);
        assert_eq!(s.beam().replicates, 16);
        let a = run(&s, &RunOptions { threads: Some(1) }).unwrap().report;
        let b = run(&s, &RunOptions { threads: Some(2) }).unwrap().report;
        for (x, y) in a.incidents.iter().zip(&b.incidents) {
            assert_eq!(x.tally, y.tally, "{m}");
            assert_eq!(x.ensemble, y.ensemble, "{m}");
        }
        assert_eq!(a.orders.len(), 2);
        for (x, y) in a.orders.iter().zip(&b.orders) {
            for (p, q) in x.iter().zip(y) {
                assert_eq!(p.tally, q.tally, "{m}");
            }
        }
        // The replicate error is not the independent-ray formula: it is smaller where the
        // starts are spread evenly (the total albedo's error, gold and 1.1M rays).
        let ind = run(&scene("independent"), &RunOptions { threads: None })
            .unwrap()
            .report;
        let (se, se_ind) = (
            a.incidents[0].tally.albedo_stderr()[0],
            ind.incidents[0].tally.albedo_stderr()[0],
        );
        assert!(se > 0.0 && se < se_ind, "{m}: {se} against {se_ind}");
    }
}

#[test]
fn sobol_shards_merge_to_the_one_process_run_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("s.toml"), scene("sobol").to_toml_string()).unwrap();
    let ok = |args: &[&str]| {
        let (code, _, err) = microsurf(args, d);
        assert_eq!(code, 0, "{args:?}: {err}");
    };
    ok(&["run", "s.toml", "--out", "whole", "--no-plots", "--quiet"]);
    // 6 units (2 directions × 3 batches) in 4 shards: some cut a direction between batches.
    for k in 0..4 {
        let (shard, out) = (format!("{k}/4"), format!("four/shard-{k}"));
        ok(&["run", "s.toml", "--shard", &shard, "--out", &out, "--quiet"]);
    }
    ok(&["merge", "four", "--out", "merged", "--no-plots"]);
    for f in ["table.csv", "orders.csv"] {
        let a = std::fs::read(d.join("whole").join(f)).unwrap();
        let b = std::fs::read(d.join("merged").join(f)).unwrap();
        assert!(a == b, "{f} differs");
    }
    // The run directory reads back: its replicate errors pass the reader's bounds (a
    // replicate spread may exceed the independent-path bound, and did before the reader knew
    // replicates), so compare and plot accept it.
    ok(&["compare", "merged"]);
    ok(&["plot", "whole"]);
    let lobes = || std::fs::read_to_string(d.join("whole/lobes.svg")).unwrap();
    assert!(lobes().contains(" in this panel") && !lobes().contains("of this column"));
    // Redrawn with one scale per column, every polar panel says so.
    ok(&["plot", "whole", "--shared-scale", "--per-panel-colour"]);
    assert!(
        lobes().contains("in every panel of this column") && !lobes().contains(" in this panel")
    );
}

#[test]
fn bad_sampling_keys_are_refused_naming_the_field() {
    let base = "[surface]\nalpha = 0.3\n[beam]\nrays = 100\n";
    let cases = [
        (
            "sampling = \"halton\"",
            "beam.sampling = \"halton\"",
            "\"sobol\"",
        ),
        (
            "sampling = \"independent\"\nreplicates = 4",
            "beam.replicates = 4",
            "independent",
        ),
        (
            "sampling = \"sobol\"\nreplicates = 1",
            "beam.replicates = 1",
            "2 to 64",
        ),
        (
            "sampling = \"stratified\"\nreplicates = 65",
            "beam.replicates = 65",
            "2 to 64",
        ),
    ];
    for (extra, field, accepted) in cases {
        let text = format!("{base}{extra}\n");
        let e = Scene::from_toml_str(&text, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(field) && e.contains(accepted), "{extra}: {e}");
    }
    // Every replicate of every tile needs a ray: 100 rays over 20 tiles is 5 each.
    let text = "[surface]\nalpha = 0.3\nrealizations = 20\n[beam]\nrays = 100\n\
                sampling = \"sobol\"\nreplicates = 6\n";
    let e = Scene::from_toml_str(text, "t.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("beam.replicates = 6") && e.contains("(5 ="),
        "{e}"
    );
    // An ensemble's default is 2 replicates, and the writer's scene reads back equal.
    let text = "[surface]\nalpha = 0.3\nrealizations = 4\n[beam]\nsampling = \"stratified\"\n";
    let s = Scene::from_toml_str(text, "t.toml").unwrap();
    assert_eq!(
        (s.beam().sampling, s.beam().replicates),
        (Sampling::Stratified, 2)
    );
    let back = Scene::from_toml_str(&s.to_toml_string(), "back.toml").unwrap();
    assert_eq!(back, s);
    // A ray count that leaves a tile fewer rays than replicates lowers them (here 16 → 5 for
    // one tile of 5 rays), and below 2 rays per tile the beam becomes independent.
    let one = Scene::from_toml_str(
        "[surface]\nalpha = 0.3\n[beam]\nsampling = \"sobol\"\n",
        "t.toml",
    )
    .unwrap();
    assert_eq!(one.beam().replicates, 16);
    let five = one.with_rays(5).unwrap();
    assert_eq!(
        (five.beam().sampling, five.beam().replicates),
        (Sampling::Sobol, 5)
    );
    // Without `beam.sampling` the beam is Sobol in 16 replicates for one tile and 2 for an
    // ensemble, and independent where a tile has a single ray.
    let unsaid = |rest: &str| {
        let s = Scene::from_toml_str(&format!("[surface]\nalpha = 0.3\n{rest}"), "t.toml").unwrap();
        (s.beam().sampling, s.beam().replicates)
    };
    assert_eq!(unsaid(""), (Sampling::Sobol, 16));
    assert_eq!(unsaid("realizations = 4\n"), (Sampling::Sobol, 2));
    assert_eq!(unsaid("[beam]\nrays = 10\n"), (Sampling::Sobol, 10));
    assert_eq!(
        unsaid("realizations = 4\n[beam]\nrays = 4\n"),
        (Sampling::Independent, 1)
    );
    let single = one.with_rays(1).unwrap();
    assert_eq!(
        (single.beam().sampling, single.beam().replicates),
        (Sampling::Independent, 1)
    );
}

#[test]
fn a_run_directory_from_before_beam_sampling_reads_back_as_independent_rays() {
    // run.json of a run written before `beam.sampling` existed has no sampling key: its rays
    // were independent, whatever today's default (Sobol) is, so its errors keep infinite
    // degrees of freedom and the reader's independent-path bounds.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(
        d.join("s.toml"),
        "seed = 4\n[surface]\nalpha = 0.3\npoints = 1024\n[beam]\nrays = 20000\n\
         theta_i_deg = [20]\nsampling = \"independent\"\n[table]\ntheta_bins = 9\nphi_bins = 18\n",
    )
    .unwrap();
    let (code, _, err) = microsurf(
        &["run", "s.toml", "--out", "old", "--no-plots", "--quiet"],
        d,
    );
    assert_eq!(code, 0, "{err}");
    let path = d.join("old/run.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let beam = json["scene"]["beam"].as_object_mut().unwrap();
    assert!(beam.remove("sampling").is_some() && beam.remove("replicates").is_some());
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    let table = microsurf::read_run_dir(&d.join("old")).unwrap();
    assert_eq!(
        (table.scene.beam().sampling, table.scene.beam().replicates),
        (Sampling::Independent, 1)
    );
    assert!(table.stderr_dof().is_infinite());
    // A scene file without the key is today's default.
    let s = Scene::from_toml_str("[surface]\nalpha = 0.3\n", "t.toml").unwrap();
    assert_eq!(s.beam().sampling, Sampling::Sobol);
}
