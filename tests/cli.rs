//! The command line: bad input exits 2 with a message naming the field and leaves no output;
//! a good scene writes a complete run directory.

mod common;
use common::microsurf;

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
fn bad_scenes_exit_2_naming_the_field_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            SMALL.replace("alpha = 0.4", "alpha = -0.4"),
            "surface.alpha",
        ),
        (SMALL.replace("alpha = 0.4", "alpha = nan"), "surface.alpha"),
        (SMALL.replace("rays = 20000", "rays = 0"), "beam.rays"),
        (
            SMALL.replace("theta_i_deg = [0, 45]", "theta_i_deg = [0, 90]"),
            "beam.theta_i_deg",
        ),
        (
            SMALL.replace("phi_bins = 18", "phi_bins = 0"),
            "table.phi_bins",
        ),
        (
            SMALL.replace("points = 2048", "points = 2048\ncolour = 1"),
            "colour",
        ),
    ];
    for (i, (text, field)) in cases.iter().enumerate() {
        let scene = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&scene, text).unwrap();
        let out = format!("out{i}");
        let (code, _, err) =
            microsurf(&["run", scene.to_str().unwrap(), "--out", &out], dir.path());
        assert_eq!(code, 2, "case {i}: {err}");
        assert!(
            err.contains(field),
            "case {i}: error does not name {field}: {err}"
        );
        assert!(
            !dir.path().join(&out).exists(),
            "case {i} left an output directory"
        );
    }
    // Too large for any machine's memory: refused before any work starts.
    let huge = SMALL
        .replace("points = 2048", "points = 50000000")
        .replace("theta_i_deg = [0, 45]", "theta_i_deg = [0, 10, 20, 30, 40, 50, 60, 70, 80]\nphi_i_deg = [0, 10, 20, 30, 40, 50, 60, 70, 80, 90]")
        .replace("theta_bins = 9", "theta_bins = 1800")
        .replace("phi_bins = 18", "phi_bins = 3600");
    let scene = dir.path().join("huge.toml");
    std::fs::write(&scene, huge).unwrap();
    let (code, _, err) = microsurf(
        &["run", scene.to_str().unwrap(), "--out", "huge"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("too large") && err.contains("MiB"), "{err}");
    assert!(!dir.path().join("huge").exists());
    // Tables too large on a small surface: a Sobol beam's replicates each keep a table, so the
    // message counts them and names the key.
    let wide = SMALL
        .replace("theta_i_deg = [0, 45]", "theta_i_deg = [0, 10, 20, 30, 40, 50, 60, 70, 80]\nphi_i_deg = [0, 10, 20, 30, 40, 50, 60, 70, 80, 90]")
        .replace("theta_bins = 9", "theta_bins = 1800")
        .replace("phi_bins = 18", "phi_bins = 3600");
    std::fs::write(&scene, wide).unwrap();
    let (code, _, err) = microsurf(
        &["run", scene.to_str().unwrap(), "--out", "huge"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("16 replicates") && err.contains("beam.replicates"),
        "{err}"
    );
    assert!(!dir.path().join("huge").exists());
    let (code, _, err) = microsurf(&["run", "missing.toml", "--out", "o"], dir.path());
    assert_eq!(code, 2);
    assert!(err.contains("missing.toml"), "{err}");
    let (code, _, _) = microsurf(&["run", "missing.toml", "--threads", "0"], dir.path());
    assert_eq!(code, 2);
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .collect();
    assert!(
        leftovers.is_empty(),
        "directories left behind: {leftovers:?}"
    );
}

#[test]
fn a_scene_runs_into_a_complete_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("small.toml");
    std::fs::write(&scene, SMALL).unwrap();
    let (code, stdout, err) = microsurf(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            "run",
            "--ply",
            "--threads",
            "2",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("alpha requested 0.4000"), "{stdout}");
    let run = dir.path().join("run");
    for f in ["run.json", "table.csv", "table.exr", "surface.ply"] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("run.json")).unwrap()).unwrap();
    assert_eq!(json["seed"], 3);
    let inc = json["incident"].as_array().unwrap();
    assert_eq!(inc.len(), 2);
    for i in inc {
        let n = |k: &str| i[k].as_u64().unwrap();
        assert_eq!(n("launched"), 20000);
        assert_eq!(
            n("escaped") + n("terminated") + n("leaked") + n("invalid"),
            n("launched")
        );
        assert_eq!(n("leaked"), 0);
    }
    let csv = std::fs::read_to_string(run.join("table.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 9 * 18 * 3);
    // The pictures' viewer and lights are options; a malformed one is refused with exit 2.
    let (code, _, err) = microsurf(&["plot", "run", "--viewer", "1,2"], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--viewer"), "{err}");
    let (code, _, err) = microsurf(
        &["plot", "run", "--light-dir", "0,0,1", "--spot", "0,1,4"],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(run.join("spheres.png").is_file());
    // Running again replaces the previous run directory.
    let (code, _, err) = microsurf(
        &["run", scene.to_str().unwrap(), "--out", "run"],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        !run.join("surface.ply").exists(),
        "the previous run was not replaced"
    );
}

#[test]
fn a_closed_stdout_pipe_ends_the_command_quietly_after_installing_its_output() {
    // `microsurf run … | head -0`: the reader is gone before the summary is printed.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SMALL).unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(["run", "s.toml", "--out", "o", "--no-plots", "--quiet"])
        .current_dir(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(dir.path().join("o").join("table.csv").exists());
}

#[test]
fn export_writes_an_npz_atomically_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.toml"), SMALL).unwrap();
    let (code, _, err) = microsurf(&["run", "s.toml", "--out", "o", "--no-plots", "--quiet"], d);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = microsurf(&["export", "o", "--format", "npz", "--out", "o.npz"], d);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(d.join("o.npz")).unwrap();
    // A zip archive (local file header magic) holding .npy files (their magic, stored).
    assert_eq!(&bytes[..4], b"PK\x03\x04");
    assert!(bytes.windows(6).any(|w| w == b"\x93NUMPY"));
    // An existing file is not replaced without --force; with it, it is.
    let (code, _, err) = microsurf(&["export", "o", "--format", "npz", "--out", "o.npz"], d);
    assert_eq!(code, 2);
    assert!(err.contains("--out = o.npz"), "{err}");
    let (code, _, err) = microsurf(
        &[
            "export", "o", "--format", "npz", "--out", "o.npz", "--force",
        ],
        d,
    );
    assert_eq!(code, 0, "{err}");
    // Not a run directory; an unknown format.
    let (code, _, err) = microsurf(
        &["export", "nowhere", "--format", "npz", "--out", "x.npz"],
        d,
    );
    assert_eq!(code, 2);
    assert!(err.contains("nowhere"), "{err}");
    let (code, _, err) = microsurf(&["export", "o", "--format", "csv", "--out", "x"], d);
    assert_eq!(code, 2);
    assert!(err.contains("possible values: npz"), "{err}");
    assert!(!d.join("x.npz").exists() && !d.join("x").exists());
}

#[test]
fn export_rgl_and_merl_write_their_files_and_refuse_what_they_cannot_hold() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.toml"), SMALL).unwrap();
    let (code, _, err) = microsurf(&["run", "s.toml", "--out", "o", "--no-plots", "--quiet"], d);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = microsurf(&["export", "o", "--format", "rgl", "--out", "o.bsdf"], d);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote o.bsdf"), "{out}");
    let bytes = std::fs::read(d.join("o.bsdf")).unwrap();
    assert_eq!(&bytes[..12], b"tensor_file\0");
    let (code, _, err) = microsurf(&["export", "o", "--format", "merl", "--out", "o.binary"], d);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::metadata(d.join("o.binary")).unwrap().len(),
        12 + 3 * 90 * 90 * 180 * 8
    );
    // An anisotropic surface: MERL has no φh axis; an RGL file needs a θi × φi grid with
    // φi = 180°, which one φi is not. Both refuse, naming the field, and write nothing.
    let aniso = SMALL.replace("alpha = 0.4", "alpha_x = 0.2\nalpha_y = 0.5");
    std::fs::write(d.join("a.toml"), aniso).unwrap();
    let (code, _, err) = microsurf(&["run", "a.toml", "--out", "a", "--no-plots", "--quiet"], d);
    assert_eq!(code, 0, "{err}");
    for (format, file, field) in [
        ("rgl", "a.bsdf", "beam.phi_i_deg"),
        ("merl", "a.binary", "surface.alpha_x"),
    ] {
        let (code, _, err) = microsurf(&["export", "a", "--format", format, "--out", file], d);
        assert_eq!(code, 2, "{format}: {err}");
        assert!(err.contains(field), "{format}: {err}");
        assert!(!d.join(file).exists(), "{format} left {file}");
    }
    // On a θi × φi grid the anisotropic RGL file is written, with its φi axis over a full turn.
    let grid = SMALL
        .replace("alpha = 0.4", "alpha_x = 0.2\nalpha_y = 0.5")
        .replace(
            "theta_i_deg = [0, 45]",
            "incident = [[0, 0], [0, 180], [45, 0], [45, 180]]",
        );
    std::fs::write(d.join("g.toml"), grid).unwrap();
    let (code, _, err) = microsurf(&["run", "g.toml", "--out", "g", "--no-plots", "--quiet"], d);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = microsurf(&["export", "g", "--format", "rgl", "--out", "g.bsdf"], d);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = microsurf(&["export", "g", "--format", "merl", "--out", "g.binary"], d);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("isotropic"), "{err}");
    // Two incident directions at one θi cannot be an isotropic file's θi axis.
    let twice = SMALL.replace("theta_i_deg = [0, 45]", "incident = [[45, 0], [45, 90]]");
    std::fs::write(d.join("t.toml"), twice).unwrap();
    let (code, _, err) = microsurf(&["run", "t.toml", "--out", "t", "--no-plots", "--quiet"], d);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = microsurf(&["export", "t", "--format", "rgl", "--out", "t.bsdf"], d);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("beam.theta_i_deg = 45"), "{err}");
    assert!(!d.join("t.bsdf").exists());
}

#[test]
fn overlay_draws_runs_that_share_directions_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.toml"), SMALL).unwrap();
    let exp = SMALL.replace(
        "alpha = 0.4",
        "alpha = 0.4\nspectrum = \"exponential\"\ncutoff_length = 0.1",
    );
    std::fs::write(d.join("e.toml"), exp).unwrap();
    let other = SMALL.replace("theta_i_deg = [0, 45]", "theta_i_deg = [30]");
    std::fs::write(d.join("o.toml"), other).unwrap();
    for (scene, out) in [("s.toml", "a"), ("e.toml", "b"), ("o.toml", "c")] {
        let (code, _, err) = microsurf(&["run", scene, "--out", out, "--no-plots", "--quiet"], d);
        assert_eq!(code, 0, "{err}");
    }
    let (code, out, err) = microsurf(&["overlay", "a", "b", "--out", "f.png"], d);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote f.png and f.svg"), "{out}");
    assert_eq!(&std::fs::read(d.join("f.png")).unwrap()[1..4], b"PNG");
    assert!(
        std::fs::read_to_string(d.join("f.svg"))
            .unwrap()
            .starts_with("<svg")
    );
    // Not again without --force, nor over another file's SVG twin; the picture is a .png;
    // names must match the runs; runs must share a direction.
    let (code, _, err) = microsurf(&["overlay", "a", "b", "--out", "f.png"], d);
    assert_eq!(code, 2);
    assert!(err.contains("--out = f.png"), "{err}");
    std::fs::write(d.join("k.svg"), "a user's drawing").unwrap();
    let (code, _, err) = microsurf(&["overlay", "a", "b", "--out", "k.png"], d);
    assert_eq!(code, 2);
    assert!(err.contains("k.svg does"), "{err}");
    assert_eq!(std::fs::read(d.join("k.svg")).unwrap(), b"a user's drawing");
    assert!(!d.join("k.png").exists());
    let (code, _, err) = microsurf(&["overlay", "a", "b", "--out", "f.svg"], d);
    assert_eq!(code, 2);
    assert!(err.contains("a path ending in .png"), "{err}");
    let (code, _, err) = microsurf(&["overlay", "a", "b", "--out", "g.png", "--names", "x"], d);
    assert_eq!(code, 2);
    assert!(err.contains("--names"), "{err}");
    let (code, _, err) = microsurf(&["overlay", "a", "c", "--out", "h.png"], d);
    assert_eq!(code, 2);
    assert!(
        err.contains("share at least one incident direction"),
        "{err}"
    );
    let (code, _, _) = microsurf(&["overlay", "a", "--out", "i.png"], d);
    assert_eq!(code, 2, "one run is not an overlay");
    // --panels: one column-wide figure per shared direction beside the figure, each refused
    // as the figure is, unless --force.
    let panels = ["overlay", "a", "b", "--out", "p.png", "--panels"];
    let (code, out, err) = microsurf(&panels, d);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains(", plus 2 single-panel figures"), "{out}");
    for f in [
        "panel-p-ti0.png",
        "panel-p-ti0.svg",
        "panel-p-ti45.png",
        "panel-p-ti45.svg",
    ] {
        assert!(d.join(f).is_file(), "{f}");
    }
    std::fs::remove_file(d.join("p.png")).unwrap();
    std::fs::remove_file(d.join("p.svg")).unwrap();
    let (code, _, err) = microsurf(&panels, d);
    assert_eq!(code, 2);
    assert!(err.contains("panel-p-ti0.png does"), "{err}");
    assert!(!d.join("p.png").exists());
    let (code, _, err) = microsurf(&[&panels[..], &["--force"]].concat(), d);
    assert_eq!(code, 0, "{err}");
    assert!(!d.join("g.png").exists() && !d.join("h.png").exists() && !d.join("i.png").exists());
}
