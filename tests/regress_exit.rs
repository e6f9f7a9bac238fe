//! Valid input that panicked or exited 2 (issue #10, items 7–9): a measured α of 0, runs with
//! no bin to judge, checks that cannot be made, and an accuracy study with one ray.

mod common;

use common::microsurf;
use std::path::Path;

/// A small scene: `alpha`, `points`, `rays` per direction at θi = 10° and 60°, `bins`, and the
/// constant reflectance `reflectance`. (Not θi = 0°: a flat mirror reflects a normal beam to
/// exactly +z, whose azimuth is φ = 0° or 180° by the sign of a zero, so its rays share two
/// bins.)
fn scene(alpha: f64, points: usize, rays: u64, bins: (usize, usize), reflectance: f64) -> String {
    format!(
        "seed = 3\n[surface]\nalpha = {alpha:e}\npoints = {points}\n[material]\nreflectance = {reflectance}\n\
         [beam]\nrays = {rays}\ntheta_i_deg = [10, 60]\n[table]\ntheta_bins = {}\nphi_bins = {}\n",
        bins.0, bins.1
    )
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    std::fs::write(dir.join(name), text).unwrap();
    name.to_string()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `run` with `--no-plots`; returns (exit code, stderr) and asserts nothing.
fn run(dir: &Path, scene_file: &str, out: &str) -> (i32, String) {
    let (code, _, err) = microsurf(&["run", scene_file, "--out", out, "--no-plots"], dir);
    (code, err)
}

#[test]
fn tiny_alpha_is_recorded_faithfully_and_a_flat_mesh_is_compared_without_panic() {
    // Item 7. Before: alpha 1e-300 was recorded as alpha_requested 0.0 (its square underflows);
    // a 2-point mesh (measured alpha_y 0) panicked in Ndf::new (exit 101).
    let d = tempfile::tempdir().unwrap();
    let s = write(d.path(), "tiny.toml", &scene(1e-300, 1, 2000, (9, 18), 1.0));
    let (code, err) = run(d.path(), &s, "tiny");
    assert_eq!(code, 0, "{err}");
    let r = json(&d.path().join("tiny/run.json"));
    assert_eq!(r["surface"]["alpha_requested"].as_f64(), Some(1e-300));
    assert_eq!(r["surface"]["alpha_x_requested"].as_f64(), Some(1e-300));

    let s = write(d.path(), "two.toml", &scene(0.3, 2, 20_000, (9, 18), 1.0));
    let (code, err) = run(d.path(), &s, "two");
    assert_eq!(code, 0, "{err}");
    let r = json(&d.path().join("two/run.json"));
    let (ax, ay) = (
        r["surface"]["alpha_x_measured"].as_f64().unwrap(),
        r["surface"]["alpha_y_measured"].as_f64().unwrap(),
    );
    // Two points make a mesh that varies along one axis only.
    let flat = match (ax == 0.0, ay == 0.0) {
        (true, false) => "alpha_x = 0",
        (false, true) => "alpha_y = 0",
        other => panic!("2-point mesh: measured alpha ({ax}, {ay}), {other:?}"),
    };
    let c = json(&d.path().join("two/compare.json"));
    assert!(c["cannot_compare"].is_null(), "{c}");
    let skipped = &c["overall"]["skipped"];
    assert_eq!(skipped[0]["model"], "beckmann-measured", "{skipped}");
    assert!(
        skipped[0]["reason"].as_str().unwrap().contains(flat),
        "{skipped}"
    );
    // The fitted models are still judged.
    let fits = c["overall"]["fits"].as_array().unwrap();
    assert!(fits.iter().any(|f| f["model"] == "lambert"), "{c}");
    assert!(fits.iter().all(|f| f["model"] != "beckmann-measured"));
}

#[test]
fn compare_on_a_damaged_measured_alpha_names_run_json_and_the_field() {
    // Item 7. Before: alpha_x_measured <= 0 in run.json panicked in Ndf::new (exit 101).
    let d = tempfile::tempdir().unwrap();
    let s = write(d.path(), "ok.toml", &scene(0.3, 1024, 20_000, (9, 18), 1.0));
    let (code, err) = run(d.path(), &s, "ok");
    assert_eq!(code, 0, "{err}");
    let run_json = d.path().join("ok/run.json");
    let mut r = json(&run_json);
    for (value, want) in [(-0.1, 2), (0.0, 0)] {
        // The surface and its one realization's record, which must agree.
        r["surface"]["alpha_x_measured"] = serde_json::json!(value);
        r["ensemble"]["members"][0]["surface"]["alpha_x_measured"] = serde_json::json!(value);
        std::fs::write(&run_json, serde_json::to_string_pretty(&r).unwrap()).unwrap();
        let _ = std::fs::remove_file(d.path().join("ok/compare.json"));
        let (code, _, err) = microsurf(&["compare", "ok", "--no-mesh"], d.path());
        assert_eq!(code, want, "alpha_x_measured {value}: {err}");
        if want == 2 {
            assert!(err.contains("run.json"), "{err}");
            assert!(err.contains("surface.alpha_x_measured = -0.1"), "{err}");
            assert!(!d.path().join("ok/compare.json").exists());
        } else {
            // 0 is a flat axis: the measured-alpha prediction is skipped, the rest compared.
            let c = json(&d.path().join("ok/compare.json"));
            let reason = c["overall"]["skipped"][0]["reason"].as_str().unwrap();
            assert!(reason.contains("alpha_x = 0"), "{c}");
            assert!(!c["overall"]["fits"].as_array().unwrap().is_empty());
        }
    }
}

#[test]
fn a_tiny_alpha_surface_reports_its_statistics_instead_of_zero() {
    // Item 7 (surface statistics). Heights and slopes scale linearly with α on the same points
    // and spectrum, so α = 1e-300 must report the same ratios to the request as α = 0.3. Before,
    // the squares of its slopes and heights underflowed: alpha_measured, alpha_field and
    // height_rms were all 0.
    let d = tempfile::tempdir().unwrap();
    let mut ratios = Vec::new();
    for (name, alpha) in [("tiny", 1e-300), ("glossy", 0.3)] {
        let s = write(
            d.path(),
            &format!("{name}.toml"),
            &scene(alpha, 1024, 2000, (9, 18), 1.0),
        );
        let (code, err) = run(d.path(), &s, name);
        assert_eq!(code, 0, "{err}");
        let r = json(&d.path().join(name).join("run.json"));
        let f = |k: &str| r["surface"][k].as_f64().unwrap() / alpha;
        ratios.push([
            f("alpha_measured"),
            f("alpha_x_measured"),
            f("alpha_field"),
            f("height_rms"),
        ]);
    }
    for (k, name) in [
        "alpha_measured",
        "alpha_x_measured",
        "alpha_field",
        "height_rms",
    ]
    .iter()
    .enumerate()
    {
        let (tiny, glossy) = (ratios[0][k], ratios[1][k]);
        assert!(glossy > 0.0, "{name}");
        assert!(
            (tiny / glossy - 1.0).abs() < 1e-9,
            "{name}: {tiny} of the request at alpha 1e-300, {glossy} at 0.3"
        );
    }
}

#[test]
fn runs_with_no_bin_to_judge_warn_and_exit_0_with_their_files() {
    // Item 8. Before: each exited 2 after writing run.json and the table ("at least one bin
    // with 100 or more rays").
    let d = tempfile::tempdir().unwrap();
    let cases = [
        (
            "ten rays",
            scene(0.3, 1024, 10, (9, 18), 1.0),
            "0 have 100 or more rays",
        ),
        (
            "reflectance 0",
            scene(0.3, 1024, 20_000, (9, 18), 0.0),
            "or more rays",
        ),
        (
            "one bin",
            scene(0.3, 1024, 2000, (1, 1), 1.0),
            "standard error 0",
        ),
        (
            "flat mirror",
            scene(1e-300, 1, 2000, (9, 18), 1.0),
            "standard error 0",
        ),
    ];
    for (k, (what, text, why)) in cases.iter().enumerate() {
        let s = write(d.path(), &format!("s{k}.toml"), text);
        let out = format!("o{k}");
        let (code, err) = run(d.path(), &s, &out);
        assert_eq!(code, 0, "{what}: {err}");
        assert!(
            err.contains("warning:") && err.contains(why),
            "{what}: {err}"
        );
        for f in [
            "run.json",
            "table.csv",
            "table.exr",
            "compare.csv",
            "compare.json",
        ] {
            assert!(d.path().join(&out).join(f).exists(), "{what}: {f}");
        }
        let c = json(&d.path().join(&out).join("compare.json"));
        assert!(
            c["cannot_compare"].as_str().unwrap().contains(why),
            "{what}: {c}"
        );
        // compare on the same directory says the same, and exits 0.
        let (code, _, err) = microsurf(&["compare", &out, "--no-mesh"], d.path());
        assert_eq!(code, 0, "{what}: compare: {err}");
        assert!(err.contains("warning:"), "{what}: {err}");
    }
    // A sweep whose runs have no bin to judge (before: exit 2 after the first run).
    let s = write(d.path(), "sw.toml", &scene(0.3, 256, 10, (9, 18), 1.0));
    let (code, _, err) = microsurf(
        &[
            "sweep",
            &s,
            "--alphas",
            "3,0.2",
            "--out",
            "sw",
            "--no-plots",
        ],
        d.path(),
    );
    assert_eq!(code, 0, "sweep: {err}");
    assert_eq!(err.matches("warning:").count(), 2, "{err}");
    let csv = std::fs::read_to_string(d.path().join("sw/sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
}

#[test]
fn check_reports_checks_it_cannot_make_as_skip_not_bad_input() {
    // Item 8. Before: `check` exited 2 ("check.ndf = check: Pearson chi-square: every expected
    // count is zero") on these valid scenes.
    let d = tempfile::tempdir().unwrap();
    for (k, (alpha, points)) in [(0.3, 1), (0.3, 2), (1e-300, 64)].into_iter().enumerate() {
        let text = format!("seed = 1\n[surface]\nalpha = {alpha:e}\npoints = {points}\n");
        let s = write(d.path(), &format!("c{k}.toml"), &text);
        let (code, out, err) = microsurf(&["check", &s], d.path());
        assert_eq!(code, 0, "alpha {alpha}, {points} points: {err}\n{out}");
        let skips: Vec<&str> = out.lines().filter(|l| l.ends_with("SKIP")).collect();
        assert!(!skips.is_empty(), "{out}");
        assert!(
            skips.iter().all(|l| l.contains("cannot be made: ")),
            "{out}"
        );
        // The exact checks that need no theory still run and pass (the furnace).
        assert!(
            out.lines()
                .any(|l| l.starts_with("furnace") && l.ends_with("PASS")),
            "{out}"
        );
    }
}

#[test]
fn accuracy_rejects_one_ray_and_writes_distinct_finite_rows() {
    // Item 9. Before: rays = 1 wrote seven identical rows with rel_stderr inf.
    let d = tempfile::tempdir().unwrap();
    let s = write(d.path(), "one.toml", &scene(0.3, 256, 1, (9, 18), 1.0));
    let (code, _, err) = microsurf(&["accuracy", &s, "--out", "one"], d.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("beam.rays = 1") && err.contains("at least 2"),
        "{err}"
    );
    assert!(!d.path().join("one").exists());
    // An effect set that does not exist is refused the same way, naming the flag.
    let s10 = write(d.path(), "ten.toml", &scene(0.3, 256, 10, (45, 90), 1.0));
    let (code, _, err) = microsurf(
        &["accuracy", &s10, "--out", "bad", "--effects", "full,glossy"],
        d.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--effects") && err.contains("\"full,glossy\"") && err.contains("ndf-only"),
        "{err}"
    );
    assert!(!d.path().join("bad").exists());

    let s = write(d.path(), "ten.toml", &scene(0.3, 256, 10, (45, 90), 1.0));
    let (code, _, err) = microsurf(&["accuracy", &s, "--out", "ten", "--points"], d.path());
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(d.path().join("ten/accuracy.csv")).unwrap();
    let lower = csv.to_lowercase();
    assert!(!lower.contains("inf") && !lower.contains("nan"), "{csv}");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let rays = |sampling: &str| -> Vec<&str> {
        rows.iter()
            .filter(|r| r[0] == "rays" && r[11] == sampling)
            .map(|r| r[2])
            .collect()
    };
    // 10 >> 6 … 10 >> 0, at least 1: 1, 1, 1, 1, 2, 5, 10 → four distinct counts. A sampling
    // with 10 replicates (the default 16, capped at the 10 rays) runs only the counts that give
    // each replicate a ray.
    assert_eq!(rays("independent"), ["1", "2", "5", "10"], "{csv}");
    assert_eq!(rays("sobol"), ["10"], "{csv}");
    let points: Vec<&str> = rows
        .iter()
        .filter(|r| r[0] == "points")
        .map(|r| r[1])
        .collect();
    // 256 >> 8, 6, 4, 2, 0, at least 3: 3, 4, 16, 64, 256.
    assert_eq!(points, ["3", "4", "16", "64", "256"], "{csv}");
    // At 10 rays over 4050 bins no bin holds two paths: the lobe error is undefined, empty.
    assert!(rows.iter().any(|r| r[5].is_empty()), "{csv}");
}

#[test]
fn sweep_of_a_tiny_alpha_names_its_run_directory_in_scientific_notation() {
    // Found while fixing item 7: --alphas accepts (0, 5], but alpha 1e-300 was written as a
    // 300-digit directory name ("File name too long", exit 2).
    let d = tempfile::tempdir().unwrap();
    let s = write(d.path(), "sw.toml", &scene(0.3, 64, 2000, (9, 18), 1.0));
    let (code, _, err) = microsurf(
        &[
            "sweep",
            &s,
            "--alphas",
            "1e-300",
            "--out",
            "sw",
            "--no-plots",
        ],
        d.path(),
    );
    assert_eq!(code, 0, "{err}");
    let r = json(&d.path().join("sw/alpha_1e-300/run.json"));
    assert_eq!(r["surface"]["alpha_requested"].as_f64(), Some(1e-300));
    let csv = std::fs::read_to_string(d.path().join("sw/sweep.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().starts_with("1e-300,"), "{csv}");
}
