//! Regressions of issue #10, items 12 to 16 and "damaged inputs accepted as good": every read
//! of a file is bounded, every command that builds a surface checks memory first, a sweep
//! validates its flags before it simulates, table.exr is written in linear time with channel
//! names EXR can hold, and a damaged run directory is refused with exit 2 naming the file and
//! the field.

mod common;
use common::microsurf;
use microsurf::io::read::read_run_dir;
use microsurf::io::write_run_dir;
use microsurf::run::pipeline::{RunOptions, run};
use microsurf::scene::Scene;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Two incident directions, two channels, a 4 × 8 table: a run takes a few milliseconds.
const TINY: &str = r#"
seed = 5
[surface]
alpha = 0.4
correlation_length = 0.1
points = 1024
[material]
channels = ["r", "g"]
fresnel = "schlick"
f0 = [0.9, 0.5]
[beam]
rays = 4000
theta_i_deg = [0, 45]
[table]
theta_bins = 4
phi_bins = 8
"#;

fn write_run(text: &str, out: &Path) {
    let scene = Scene::from_toml_str(text, "tiny").unwrap();
    let microsurf::RunOutput { report, mesh: _ } = run(&scene, &RunOptions::default()).unwrap();
    write_run_dir(&report, None, out).unwrap();
}

/// A fresh run directory of [`TINY`] (seed `seed`) under a new temporary directory.
fn tiny_run(seed: u64) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    write_run(&TINY.replace("seed = 5", &format!("seed = {seed}")), &out);
    (tmp, out)
}

fn err(dir: &Path) -> String {
    match read_run_dir(dir) {
        Ok(_) => panic!("{} was accepted", dir.display()),
        Err(e) => e.to_string(),
    }
}

fn edit_json(dir: &Path, f: impl FnOnce(&mut Value)) {
    let p = dir.join("run.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

/// Replaces field `field` (0-based) of table.csv's line `line` (1-based, 1 is the header).
fn edit_csv(dir: &Path, line: usize, field: usize, value: &str) {
    let p = dir.join("table.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut fields: Vec<&str> = lines[line - 1].split(',').collect();
    fields[field] = value;
    lines[line - 1] = fields.join(",");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
}

/// Runs the binary with `args` in `cwd`, killing it after `limit`: (exit code, stderr), exit
/// code `None` when it had to be killed.
fn microsurf_within(args: &[&str], cwd: &Path, limit: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), err);
        }
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            return (None, String::new());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

// ---- item 12: bounded reads ----

#[test]
fn a_scene_file_beyond_the_size_cap_is_refused_before_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    // A valid scene followed by 40 MiB of comments: 8 MiB more than any scene file may hold.
    let mut text = TINY.to_string();
    let comment = format!("# {}\n", "x".repeat(1021));
    text.push_str(&comment.repeat(40 << 10));
    std::fs::write(dir.path().join("big.toml"), &text).unwrap();
    let (code, _, err) = microsurf(&["run", "big.toml", "--out", "o", "--no-plots"], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("big.toml") && err.contains("larger than 32 MiB"),
        "{err}"
    );
    assert!(!dir.path().join("o").exists());
    // An endless source stops at the cap too, in well under the limit.
    if Path::new("/dev/zero").exists() {
        let (code, err) = microsurf_within(
            &["run", "/dev/zero", "--out", "z"],
            dir.path(),
            Duration::from_secs(60),
        );
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("larger than 32 MiB"), "{err}");
        assert!(!dir.path().join("z").exists());
    }
}

#[test]
fn a_table_csv_without_line_breaks_gives_a_short_message() {
    let (_tmp, out) = tiny_run(5);
    // 100 kB without a line break where the header should be (the table needs 128 rows, so
    // the file is within its size cap of 129 lines of 1 KiB).
    std::fs::write(out.join("table.csv"), "x".repeat(100_000)).unwrap();
    let e = err(&out);
    assert!(
        e.contains("table.csv") && e.contains("line 1 is longer than 1024 bytes"),
        "{}",
        &e[..e.len().min(300)]
    );
    assert!(e.len() < 1024, "message of {} bytes", e.len());
    // 8 MiB is beyond what the rows could fill, and refused before it is read.
    std::fs::write(out.join("table.csv"), "x".repeat(8 << 20)).unwrap();
    let e = err(&out);
    assert!(
        e.contains("is 8388608 bytes, more than the 128 rows"),
        "{e}"
    );
    // A header-length line of junk is quoted cut short.
    std::fs::write(out.join("table.csv"), "y".repeat(1000) + "\n").unwrap();
    let e = err(&out);
    assert!(e.contains("wrong header") && e.contains('…'), "{e}");
    assert!(e.len() < 512, "message of {} bytes: {e}", e.len());
}

#[cfg(unix)]
#[test]
fn fifos_in_a_run_directory_are_refused_not_waited_on() {
    let (_tmp, out) = tiny_run(5);
    for name in ["run.json", "table.csv"] {
        let saved = std::fs::read(out.join(name)).unwrap();
        std::fs::remove_file(out.join(name)).unwrap();
        let ok = Command::new("mkfifo")
            .arg(out.join(name))
            .status()
            .unwrap()
            .success();
        assert!(ok, "mkfifo failed");
        let (code, err) = microsurf_within(
            &["plot", out.to_str().unwrap()],
            out.parent().unwrap(),
            Duration::from_secs(30),
        );
        assert_eq!(code, Some(2), "{name}: plot did not exit 2 in 30 s: {err}");
        assert!(
            err.contains(name) && err.contains("not a regular file"),
            "{name}: {err}"
        );
        std::fs::remove_file(out.join(name)).unwrap();
        std::fs::write(out.join(name), saved).unwrap();
    }
    read_run_dir(&out).unwrap();
}

// ---- item 13: memory check before every surface build ----

#[test]
fn compare_checks_memory_before_rebuilding_the_mesh() {
    let (tmp, out) = tiny_run(5);
    // 2 million points need about 1.1 GiB to build; allow 256 MiB.
    edit_json(&out, |v| v["scene"]["surface"]["points"] = 2_000_000.into());
    let run_dir = out.to_str().unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(["compare", run_dir])
        .env(microsurf::engine::tile::MEMORY_LIMIT_VAR, "256")
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("too large") && err.contains("2000000 points"),
        "{err}"
    );
    assert!(!out.join("compare.csv").exists());
    // Without the mesh nothing is built, and the comparison runs.
    let run = Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(["compare", run_dir, "--no-mesh"])
        .env(microsurf::engine::tile::MEMORY_LIMIT_VAR, "256")
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

// ---- item 14: sweep flags validated before any simulation ----

#[test]
fn sweep_rays_obey_the_scene_limits_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), TINY).unwrap();
    for rays in ["1000000000000", "500000000001"] {
        // 10^12 is above beam.rays' own limit; 5·10^11 + 1 on 2 directions is above the total.
        let (code, err) = microsurf_within(
            &[
                "sweep", "s.toml", "--alphas", "0.3", "--rays", rays, "--out", "sw",
            ],
            dir.path(),
            Duration::from_secs(60),
        );
        assert_eq!(code, Some(2), "--rays {rays}: {err}");
        assert!(err.contains(&format!("--rays = {rays}")), "{err}");
        assert!(!dir.path().join("sw").exists(), "--rays {rays} left output");
    }
    // The rule is the scene's: exactly the counts beam.rays may hold pass, per direction and in
    // all (20 directions: at most 10^12 / 20 each).
    let thetas: Vec<String> = (0..20).map(|k| (4 * k).to_string()).collect();
    let twenty = TINY.replace("[0, 45]", &format!("[{}]", thetas.join(", ")));
    for (text, limit) in [
        (TINY.to_string(), microsurf::scene::MAX_RAYS),
        (twenty, microsurf::scene::MAX_TOTAL_RAYS / 20),
    ] {
        let scene = Scene::from_toml_str(&text, "tiny").unwrap();
        let opts = |rays| microsurf::run::sweep::SweepOptions {
            alphas: vec![0.3],
            rays: Some(rays),
            threads: None,
            compare: Default::default(),
            plots: false,
            panels: false,
            force: false,
        };
        microsurf::run::sweep::validate_sweep(&scene, &opts(limit)).unwrap();
        let e = microsurf::run::sweep::validate_sweep(&scene, &opts(limit + 1))
            .unwrap_err()
            .to_string();
        // The library names its own option; the command line calls it --rays.
        assert!(e.starts_with(&format!("rays = {}", limit + 1)), "{e}");
        let in_scene = Scene::from_toml_str(
            &text.replace("rays = 4000", &format!("rays = {}", limit + 1)),
            "tiny",
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            in_scene.replace("beam.rays", "rays"),
            e,
            "the flag and the scene field have one rule"
        );
    }
}

#[test]
fn every_accepted_alpha_names_a_short_directory() {
    use microsurf::run::sweep::{alpha_dir_name, parse_alphas};
    let dir = tempfile::tempdir().unwrap();
    let alphas =
        parse_alphas("1e-300,5e-324,2.2250738585072014e-308,0.1,0.30000000000000004,5").unwrap();
    let mut names = Vec::new();
    for a in alphas {
        let name = alpha_dir_name(a);
        assert!(name.len() <= 30, "{a}: {name}");
        let back: f64 = name.strip_prefix("alpha_").unwrap().parse().unwrap();
        assert_eq!(back, a, "{name} does not read back");
        std::fs::create_dir(dir.path().join(&name)).unwrap();
        names.push(name);
    }
    assert_eq!(names[0], "alpha_1e-300");
    assert_eq!(names[3], "alpha_0.1");
}

// ---- item 15: table.exr in linear time ----

#[test]
fn table_exr_of_5000_directions_is_written_in_linear_time() {
    // 5 000 directions of a 2 × 4 table: 18.5 s before (the exr crate's parallel writer copied
    // every layer's header for each block), 0.32 s after on the same 2-core machine. This guards
    // the complexity, not a speed target: the bound leaves a factor of 12 for a slower or busy
    // machine and is still 4.6 times below the quadratic cost.
    let mut inc = String::new();
    for k in 0..5000 {
        inc.push_str(&format!(
            "{{ theta_i_deg = {}, phi_i_deg = {} }},",
            (k / 360) as f64,
            (k % 360) as f64
        ));
    }
    let text = format!(
        "seed = 1\n[surface]\nalpha = 0.3\npoints = 256\ncorrelation_length = 0.2\n[beam]\n\
         rays = 4\nincident = [{inc}]\n[table]\ntheta_bins = 2\nphi_bins = 4\n"
    );
    let scene = Scene::from_toml_str(&text, "many").unwrap();
    let microsurf::RunOutput { report, mesh: _ } = run(&scene, &RunOptions::default()).unwrap();
    let t = Instant::now();
    let mut buf = std::io::Cursor::new(Vec::new());
    microsurf::io::exr::write_table_exr(&report, &mut buf).unwrap();
    let s = t.elapsed().as_secs_f64();
    assert!(s < 4.0, "table.exr of 5000 directions took {s:.2} s");
    buf.set_position(0);
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(buf)
        .unwrap();
    assert_eq!(image.layer_data.len(), 5000);
}

// ---- item 16: EXR channel names ----

#[test]
fn channel_names_longer_than_exr_holds_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for len in [25, 300, 100_000] {
        let name = "c".repeat(len);
        let text = TINY.replace("[\"r\", \"g\"]", &format!("[\"r\", \"{name}\"]"));
        std::fs::write(dir.path().join("s.toml"), text).unwrap();
        let (code, _, err) = microsurf(&["run", "s.toml", "--out", "o"], dir.path());
        assert_eq!(code, 2, "{len}: {err}");
        assert!(
            err.contains("material.channels[1]") && err.contains("at most 24"),
            "{len}: {err}"
        );
        assert!(err.len() < 1024, "{len}: message of {} bytes", err.len());
        assert!(!dir.path().join("o").exists());
    }
    // 24 bytes is the longest: "stderr.<name>" is then 31, and the file reads back.
    let name = "c".repeat(24);
    let out = dir.path().join("ok");
    write_run(
        &TINY.replace("[\"r\", \"g\"]", &format!("[\"r\", \"{name}\"]")),
        &out,
    );
    let image = exr::prelude::read_all_flat_layers_from_file(out.join("table.exr")).unwrap();
    let longest = image.layer_data[0]
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string().len())
        .max();
    assert_eq!(longest, Some(31));
}

// ---- damaged inputs accepted as good ----

#[test]
fn negative_or_absurd_bin_values_are_refused_naming_line_and_field() {
    let (_tmp, out) = tiny_run(5);
    let good = std::fs::read(out.join("table.csv")).unwrap();
    // Line 2 is incident 0, bin (0, 0), channel r; fields 7 = brdf, 8 = stderr.
    for (field, value, name) in [
        (7, "-0.5", "brdf = -0.5"),
        (8, "-1e-3", "stderr = -0.001"),
        (7, "1e308", "brdf = 1e308"),
        (8, "1e200", "stderr = 1e200"),
    ] {
        std::fs::write(out.join("table.csv"), &good).unwrap();
        edit_csv(&out, 2, field, value);
        let e = err(&out);
        assert!(
            e.contains("table.csv") && e.contains(&format!("line 2: {name}")),
            "{value}: {e}"
        );
    }
    // Through the command line: exit 2, nothing written.
    let (code, _, e) = microsurf(&["compare", "run", "--no-mesh"], out.parent().unwrap());
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("line 2: stderr = 1e200"), "{e}");
    assert!(!out.join("compare.csv").exists());
}

#[test]
fn damaged_counters_albedos_and_versions_are_refused_naming_the_field() {
    let (_tmp, out) = tiny_run(5);
    let good = std::fs::read(out.join("run.json")).unwrap();
    type Damage = fn(&mut Value);
    let cases: [(&str, Damage); 5] = [
        ("incident[1].leaked = 1", |v| {
            let t = v["incident"][1]["escaped"].as_u64().unwrap();
            v["incident"][1]["escaped"] = (t - 1).into();
            v["incident"][1]["leaked"] = 1.into();
        }),
        ("incident[0].invalid = 2", |v| {
            let t = v["incident"][0]["escaped"].as_u64().unwrap();
            v["incident"][0]["escaped"] = (t - 2).into();
            v["incident"][0]["invalid"] = 2.into();
        }),
        ("incident[0].albedo[1] = -1", |v| {
            v["incident"][0]["albedo"][1] = (-1.0).into()
        }),
        ("version = \"99.0.0\" is newer than this microsurf", |v| {
            v["version"] = "99.0.0".into()
        }),
        ("version = \"banana\" is not a microsurf version", |v| {
            v["version"] = "banana".into()
        }),
    ];
    for (want, damage) in cases {
        std::fs::write(out.join("run.json"), &good).unwrap();
        edit_json(&out, damage);
        let e = err(&out);
        assert!(e.contains("run.json") && e.contains(want), "{want}: {e}");
        let (code, _, e) = microsurf(&["plot", "run"], out.parent().unwrap());
        assert_eq!(code, 2, "{want}: {e}");
        assert!(e.contains(want), "{want}: {e}");
    }
    // An older version still reads.
    std::fs::write(out.join("run.json"), &good).unwrap();
    edit_json(&out, |v| v["version"] = "0.0.9".into());
    read_run_dir(&out).unwrap();
}

#[test]
fn a_table_from_another_run_of_the_same_shape_is_refused() {
    let (_a_tmp, a) = tiny_run(5);
    let (_b_tmp, b) = tiny_run(6);
    let digest = |dir: &Path| {
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
        v["table_csv_sha256"].as_str().unwrap().to_owned()
    };
    assert_ne!(digest(&a), digest(&b));
    std::fs::copy(b.join("table.csv"), a.join("table.csv")).unwrap();
    let e = err(&a);
    assert!(
        e.contains("table.csv") && e.contains("table_csv_sha256") && e.contains(&digest(&a)),
        "{e}"
    );
    let (code, _, e) = microsurf(&["compare", "run", "--no-mesh"], a.parent().unwrap());
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("table_csv_sha256"), "{e}");
    // A run written before the digest existed reads without it, and the bins are still held to
    // the counters and albedos: the other run's bins do not add up to this run's.
    edit_json(&a, |v| {
        v.as_object_mut().unwrap().remove("table_csv_sha256");
    });
    let e = err(&a);
    assert!(
        e.contains("table.csv") && e.contains("adds up to") && e.contains("incident[0].albedo"),
        "{e}"
    );
    std::fs::copy(b.join("run.json"), a.join("run.json")).unwrap();
    edit_json(&a, |v| {
        v.as_object_mut().unwrap().remove("table_csv_sha256");
    });
    read_run_dir(&a).unwrap();
}

#[test]
fn good_runs_of_every_effect_read_back() {
    // The energy bounds must hold for real runs, including grazing incidence without shadowing,
    // where a path's weight is far above 1.
    let tmp = tempfile::tempdir().unwrap();
    for (k, effects) in [
        "shadowing = true\nmasking = true",
        "shadowing = false\nmasking = false",
        "shadowing = false\nmasking = true",
        "shadowing = true\nmasking = false",
    ]
    .iter()
    .enumerate()
    {
        let text = TINY
            .replace("alpha = 0.4", "alpha = 1.5")
            .replace("theta_i_deg = [0, 45]", "theta_i_deg = [0, 60, 89]")
            .replace("[material]", &format!("[effects]\n{effects}\n[material]"));
        let out = tmp.path().join(format!("run{k}"));
        write_run(&text, &out);
        let t = read_run_dir(&out).unwrap_or_else(|e| panic!("{effects}: {e}"));
        assert_eq!(t.incidents.len(), 3);
    }
}
