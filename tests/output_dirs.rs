//! A user's files are never lost: an output directory is replaced only when microsurf can prove
//! it wrote it and nothing else is inside, every file of an output comes from one command, an
//! interrupted command leaves nothing behind, and a refusal comes before the first ray.

mod common;
use common::{microsurf, names};
use std::fs;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const SMALL: &str = r#"
seed = 3
[surface]
alpha = 0.4
correlation_length = 0.1
points = 1024
[beam]
rays = 4000
theta_i_deg = [0, 45]
[table]
theta_bins = 9
phi_bins = 18
"#;

/// A scene that would trace for hours (10¹¹ rays per direction).
fn endless() -> String {
    SMALL.replace("rays = 4000", "rays = 100000000000")
}

fn scene_file(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// A child process that is killed when the test lets go of it, so that a failing test never
/// leaves a simulation of 10¹¹ rays running.
struct Kid(Child);

impl Drop for Kid {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl std::ops::Deref for Kid {
    type Target = Child;
    fn deref(&self) -> &Child {
        &self.0
    }
}

impl std::ops::DerefMut for Kid {
    fn deref_mut(&mut self) -> &mut Child {
        &mut self.0
    }
}

fn spawn(args: &[&str], cwd: &Path) -> Kid {
    Kid(Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap())
}

/// Waits for `child` at most `limit`; fails if it runs longer (it is killed when dropped).
fn wait_at_most(child: &mut Child, limit: Duration, what: &str) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        assert!(
            t0.elapsed() <= limit,
            "{what}: still running after {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until a path in `dir` satisfies `pred`; returns its name.
fn wait_for_entry(dir: &Path, pred: impl Fn(&str) -> bool, what: &str) -> String {
    let t0 = Instant::now();
    loop {
        if let Some(n) = names(dir).into_iter().find(|n| pred(n)) {
            return n;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{what}: never appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_foreign_run_json_does_not_get_a_directory_deleted() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene_file(tmp.path(), "small.toml", SMALL);
    for out in ["o/proj", "microsurf-out"] {
        let proj = tmp.path().join(out);
        fs::create_dir_all(&proj).unwrap();
        fs::write(proj.join("run.json"), r#"{"my":"config"}"#).unwrap();
        fs::write(proj.join("thesis.tex"), "precious").unwrap();
        for force in [false, true] {
            let mut args = vec!["run", &scene, "--out", out];
            if force {
                args.push("--force");
            }
            let (code, _, err) = microsurf(&args, tmp.path());
            assert_eq!(code, 2, "{out} force={force}: {err}");
            assert!(
                err.contains(out) && err.contains("will not be replaced"),
                "{err}"
            );
            assert_eq!(
                fs::read_to_string(proj.join("thesis.tex")).unwrap(),
                "precious"
            );
            assert_eq!(names(&proj), ["run.json", "thesis.tex"]);
        }
    }
    // The default scene's default output, with no arguments at all.
    let (code, _, err) = microsurf(&[], tmp.path());
    assert_eq!(code, 2, "{err}");
    assert_eq!(
        fs::read_to_string(tmp.path().join("microsurf-out/thesis.tex")).unwrap(),
        "precious"
    );
}

#[test]
fn files_added_to_a_run_directory_are_named_and_kept_unless_forced() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene_file(tmp.path(), "small.toml", SMALL);
    let (code, _, err) = microsurf(&["run", &scene, "--out", "r", "--ply"], tmp.path());
    assert_eq!(code, 0, "{err}");
    let run = tmp.path().join("r");
    // Everything run writes (with --ply and the pictures), plot and compare included, is its
    // own: a plain rerun replaces it.
    let (code, _, err) = microsurf(&["compare", "r", "--no-mesh"], tmp.path());
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = microsurf(&["plot", "r"], tmp.path());
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = microsurf(&["run", &scene, "--out", "r"], tmp.path());
    assert_eq!(code, 0, "{err}");
    assert!(!run.join("surface.ply").exists());
    fs::write(run.join("notes.txt"), "mine").unwrap();
    fs::create_dir(run.join("analysis")).unwrap();
    fs::write(run.join("analysis/fit.py"), "mine").unwrap();
    let before = names(&run);
    let (code, _, err) = microsurf(&["run", &scene, "--out", "r"], tmp.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("analysis") && err.contains("notes.txt") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(names(&run), before);
    assert_eq!(fs::read_to_string(run.join("notes.txt")).unwrap(), "mine");
    let (code, _, err) = microsurf(&["run", &scene, "--out", "r", "--force"], tmp.path());
    assert_eq!(code, 0, "{err}");
    assert!(!run.join("notes.txt").exists() && !run.join("analysis").exists());
    assert!(run.join("run.json").is_file());
    assert_eq!(names(tmp.path()), ["r", "small.toml"]);
}

#[test]
fn sweep_and_accuracy_never_overwrite_a_users_files() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene_file(
        tmp.path(),
        "small.toml",
        &SMALL.replace("rays = 4000", "rays = 2000"),
    );
    let mine = tmp.path().join("mine");
    fs::create_dir(&mine).unwrap();
    for f in ["sweep.csv", "accuracy.csv", "accuracy.png"] {
        fs::write(mine.join(f), "my own").unwrap();
    }
    let (code, _, err) = microsurf(
        &[
            "sweep",
            &scene,
            "--alphas",
            "0.2",
            "--out",
            "mine",
            "--no-plots",
        ],
        tmp.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("mine") && err.contains("will not be replaced"),
        "{err}"
    );
    let (code, _, err) = microsurf(&["accuracy", &scene, "--out", "mine"], tmp.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("will not be replaced"), "{err}");
    for f in ["sweep.csv", "accuracy.csv", "accuracy.png"] {
        assert_eq!(fs::read_to_string(mine.join(f)).unwrap(), "my own", "{f}");
    }
    assert_eq!(names(&mine), ["accuracy.csv", "accuracy.png", "sweep.csv"]);
    // Their own previous outputs are replaced; a run directory is neither.
    for _ in 0..2 {
        let (code, _, err) = microsurf(
            &[
                "sweep",
                &scene,
                "--alphas",
                "0.2,0.3",
                "--out",
                "sw",
                "--no-plots",
            ],
            tmp.path(),
        );
        assert_eq!(code, 0, "{err}");
        let (code, _, err) = microsurf(
            &["accuracy", &scene, "--out", "acc", "--panels"],
            tmp.path(),
        );
        assert_eq!(code, 0, "{err}");
    }
    assert_eq!(
        names(&tmp.path().join("acc")),
        [
            ".microsurf",
            "accuracy.csv",
            "accuracy.png",
            "accuracy.svg",
            "panel-accuracy-scene.png",
            "panel-accuracy-scene.svg"
        ]
    );
    assert_eq!(
        names(&tmp.path().join("sw")),
        [".microsurf", "alpha_0.2", "alpha_0.3", "sweep.csv"]
    );
    let (code, _, err) = microsurf(&["accuracy", &scene, "--out", "sw"], tmp.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("sweep output, not a accuracy") || err.contains("not a"),
        "{err}"
    );
}

#[test]
fn concurrent_runs_to_one_directory_leave_one_runs_files() {
    // Each file of the result must be the same file as in a run made alone with one of the two
    // seeds, and all of them with the same seed. Before the whole directory was staged, 3 of
    // 12 tries mixed the two (the comparison and the pictures were written after the rename).
    let tmp = tempfile::tempdir().unwrap();
    let files = [
        "table.csv",
        "compare.json",
        "compare.csv",
        "lobes.png",
        "hemisphere.png",
    ];
    let mut reference = Vec::new();
    for seed in [3, 4] {
        let text = SMALL.replace("seed = 3", &format!("seed = {seed}"));
        let scene = scene_file(tmp.path(), &format!("s{seed}.toml"), &text);
        let out = format!("ref{seed}");
        let (code, _, err) = microsurf(&["run", &scene, "--out", &out], tmp.path());
        assert_eq!(code, 0, "{err}");
        let d = tmp.path().join(&out);
        reference.push(files.map(|f| fs::read(d.join(f)).unwrap()));
    }
    for attempt in 0..4 {
        let mut kids: Vec<Kid> = ["s3.toml", "s4.toml"]
            .iter()
            .map(|s| spawn(&["run", s, "--out", "shared", "--threads", "1"], tmp.path()))
            .collect();
        for k in &mut kids {
            wait_at_most(k, Duration::from_secs(120), "concurrent run");
        }
        let d = tmp.path().join("shared");
        let got = files.map(|f| fs::read(d.join(f)).unwrap());
        let which: Vec<Option<usize>> = (0..files.len())
            .map(|i| reference.iter().position(|r| r[i] == got[i]))
            .collect();
        assert!(
            which.iter().all(|w| w.is_some() && *w == which[0]),
            "attempt {attempt}: the files come from different runs: {:?}",
            files.iter().zip(&which).collect::<Vec<_>>()
        );
        let leftovers: Vec<String> = names(tmp.path())
            .into_iter()
            .filter(|n| n.starts_with(".shared"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }
}

#[test]
#[cfg(unix)]
fn an_interrupted_run_leaves_no_staging_directory() {
    use std::os::unix::process::ExitStatusExt;
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene_file(tmp.path(), "endless.toml", &endless());
    for (sig, num) in [("INT", 2), ("TERM", 15), ("HUP", 1)] {
        let mut child = spawn(&["run", &scene, "--out", "o"], tmp.path());
        let staging = wait_for_entry(tmp.path(), |n| n.starts_with(".o.tmp-"), "staging");
        let kill = Command::new("kill")
            .args([format!("-{sig}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let status = wait_at_most(&mut child, Duration::from_secs(30), "interrupted run");
        assert!(
            !tmp.path().join(&staging).exists(),
            "SIG{sig} left {staging}"
        );
        if sig == "HUP" {
            // Not a request to stop and resume: the process ends as the signal would end it.
            assert_eq!(status.signal(), Some(num), "SIG{sig}: {status:?}");
            assert_eq!(names(tmp.path()), ["endless.toml"], "SIG{sig}");
        } else {
            // SIGINT and SIGTERM stop a run after its batch in hand, write its checkpoint and
            // exit 128 + the signal; the output directory is not installed.
            assert_eq!(status.code(), Some(128 + num), "SIG{sig}: {status:?}");
            assert_eq!(
                names(tmp.path()),
                ["endless.toml", "o.checkpoint"],
                "SIG{sig}"
            );
            assert!(tmp.path().join("o.checkpoint/tallies.bin").exists());
            fs::remove_dir_all(tmp.path().join("o.checkpoint")).unwrap();
        }
    }
    // SIGKILL cannot be caught: the next run to the same output removes what it left.
    let mut child = spawn(&["run", &scene, "--out", "o"], tmp.path());
    let staging = wait_for_entry(tmp.path(), |n| n.starts_with(".o.tmp-"), "staging");
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(tmp.path().join(&staging).exists());
    let small = scene_file(tmp.path(), "small.toml", SMALL);
    let (code, _, err) = microsurf(&["run", &small, "--out", "o", "--no-plots"], tmp.path());
    assert_eq!(code, 0, "{err}");
    assert_eq!(names(tmp.path()), ["endless.toml", "o", "small.toml"]);
}

#[test]
fn a_refused_output_is_refused_before_the_first_ray() {
    // With 10¹¹ rays per direction the simulation would take hours: the refusal must come
    // first, for run, sweep and accuracy alike.
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene_file(tmp.path(), "endless.toml", &endless());
    let taken = tmp.path().join("taken");
    fs::create_dir(&taken).unwrap();
    fs::write(taken.join("thesis.tex"), "precious").unwrap();
    for args in [
        vec!["run", &scene, "--out", "taken"],
        vec!["sweep", &scene, "--alphas", "0.2", "--out", "taken"],
        vec!["accuracy", &scene, "--out", "taken"],
    ] {
        let mut child = spawn(&args, tmp.path());
        let status = wait_at_most(&mut child, Duration::from_secs(60), args[0]);
        assert_eq!(status.code(), Some(2), "{}", args[0]);
        let mut err = String::new();
        std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert!(err.contains("will not be replaced"), "{}: {err}", args[0]);
    }
    assert_eq!(names(&taken), ["thesis.tex"]);
    assert_eq!(names(tmp.path()), ["endless.toml", "taken"]);
}
