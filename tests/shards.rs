//! Runs in pieces through the binary: shards merged, merges of merges, checkpoints resumed after
//! SIGINT and SIGKILL, all byte-identical to the one-process run; and every bad merge refused.

mod common;

use common::microsurf;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Three channels through a gold conductor, a three-tile ensemble, two incident directions,
/// and 3 batches of rays per (realization, direction) cell: 18 units, so shards cut cells.
const ENSEMBLE: &str = "seed = 9
[surface]
alpha = 0.4
points = 4096
correlation_length = 0.1
realizations = 3
[material]
fresnel = \"conductor\"
preset = \"gold\"
[beam]
rays = 3200000
theta_i_deg = [20, 70]
[table]
theta_bins = 18
phi_bins = 36
";

/// One tile, one direction, 16 batches: long enough (a few seconds) to be interrupted.
const LONG: &str = "seed = 4
[surface]
alpha = 0.5
points = 4096
correlation_length = 0.1
[material]
fresnel = \"schlick\"
f0 = [0.04, 0.5, 0.9]
[beam]
rays = 8000000
theta_i_deg = [40]
[table]
theta_bins = 18
phi_bins = 36
";

/// Seed of the moment the SIGINT test interrupts its run.
const INTERRUPT_SEED: u64 = 0x516e_7001;

fn ok(args: &[&str], dir: &Path) -> String {
    let (code, out, err) = microsurf(args, dir);
    assert_eq!(code, 0, "{args:?}: {err}");
    out
}

fn refused(args: &[&str], dir: &Path) -> String {
    let (code, _, err) = microsurf(args, dir);
    assert_eq!(code, 2, "{args:?} exited {code}: {err}");
    err
}

/// run.json without its timing (the one thing a merge or a resume may change).
fn run_json_sans_timing(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("run.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut()
        .unwrap()
        .remove("timing")
        .expect("a timing object");
    v
}

fn assert_same_run(a: &Path, b: &Path) {
    for f in ["table.csv", "table.exr"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{f} of {} and {} differ", a.display(), b.display());
    }
    assert_eq!(run_json_sans_timing(a), run_json_sans_timing(b));
}

#[test]
fn shards_merged_are_the_one_process_run_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("s.toml"), ENSEMBLE).unwrap();
    ok(
        &["run", "s.toml", "--out", "whole", "--no-plots", "--quiet"],
        d,
    );
    // 4 shards (some cut a cell between batches), merged in one go.
    for k in 0..4 {
        let shard = format!("{k}/4");
        let out = format!("four/shard-{k}");
        ok(
            &["run", "s.toml", "--shard", &shard, "--out", &out, "--quiet"],
            d,
        );
    }
    ok(&["merge", "four", "--out", "merged4", "--no-plots"], d);
    assert_same_run(&d.join("whole"), &d.join("merged4"));
    // Every unit its own shard (18), merged hierarchically: two partial merges, then the rest.
    for k in 0..18 {
        let shard = format!("{k}/18");
        let out = format!("u{k:02}");
        ok(
            &["run", "s.toml", "--shard", &shard, "--out", &out, "--quiet"],
            d,
        );
    }
    let names =
        |ks: std::ops::Range<usize>| -> Vec<String> { ks.map(|k| format!("u{k:02}")).collect() };
    let mut a: Vec<String> = vec!["merge".into(), "--partial".into()];
    a.extend(names(0..7));
    a.extend(["--out".into(), "p0".into()]);
    ok(&a.iter().map(String::as_str).collect::<Vec<_>>(), d);
    let mut b: Vec<String> = vec!["merge".into(), "--partial".into()];
    b.extend(names(11..18));
    b.extend(["--out".into(), "p2".into()]);
    ok(&b.iter().map(String::as_str).collect::<Vec<_>>(), d);
    let mut c: Vec<String> = vec!["merge".into(), "p2".into(), "p0".into()];
    c.extend(names(7..11));
    c.extend(["--out".into(), "merged18".into(), "--no-plots".into()]);
    ok(&c.iter().map(String::as_str).collect::<Vec<_>>(), d);
    assert_same_run(&d.join("whole"), &d.join("merged18"));
    // The merged run is a run directory like any other: compare reads it.
    ok(&["compare", "merged18"], d);
}

#[test]
fn bad_merges_are_refused_with_exit_2_and_no_output() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let small = ENSEMBLE.replace("rays = 3200000", "rays = 30000");
    std::fs::write(d.join("s.toml"), &small).unwrap();
    std::fs::write(d.join("t.toml"), small.replace("seed = 9", "seed = 10")).unwrap();
    for k in 0..3 {
        let (shard, out) = (format!("{k}/3"), format!("a{k}"));
        ok(
            &["run", "s.toml", "--shard", &shard, "--out", &out, "--quiet"],
            d,
        );
    }
    ok(
        &[
            "run", "t.toml", "--shard", "2/3", "--out", "other", "--quiet",
        ],
        d,
    );
    ok(
        &[
            "run", "s.toml", "--shard", "1/2", "--out", "half", "--quiet",
        ],
        d,
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["a0", "a1"], "missing: 2/3"),
        (vec!["a0", "a1", "a2", "a1"], "repeats shard 1/3"),
        (vec!["a0", "a1", "other"], "another scene"),
        (vec!["a0", "a1", "a2", "half"], "is shard 1/2 but"),
        (vec!["a0", "a1", "nowhere"], "nowhere"),
    ];
    for (dirs, why) in &cases {
        let mut args = vec!["merge"];
        args.extend(dirs);
        args.extend(["--out", "m"]);
        let err = refused(&args, d);
        assert!(err.contains(why), "{dirs:?}: {err}");
        assert!(!d.join("m").exists(), "{dirs:?} left an output");
    }
    // Damage: a flipped byte, a truncated file, an edited scene, another version.
    let copy = |to: &str| {
        let _ = std::fs::remove_dir_all(d.join(to));
        std::fs::create_dir(d.join(to)).unwrap();
        for f in [".microsurf", "shard.json", "tallies.bin"] {
            std::fs::copy(d.join("a2").join(f), d.join(to).join(f)).unwrap();
        }
        d.join(to)
    };
    let flipped = copy("flipped");
    let mut t = std::fs::read(flipped.join("tallies.bin")).unwrap();
    let mid = t.len() / 2;
    t[mid] ^= 0x10;
    std::fs::write(flipped.join("tallies.bin"), &t).unwrap();
    let truncated = copy("truncated");
    std::fs::write(truncated.join("tallies.bin"), &t[..t.len() - 8]).unwrap();
    let edited = copy("edited");
    let j = std::fs::read_to_string(edited.join("shard.json")).unwrap();
    std::fs::write(
        edited.join("shard.json"),
        j.replace("\"seed\": 9", "\"seed\": 11"),
    )
    .unwrap();
    let versioned = copy("versioned");
    let j = std::fs::read_to_string(versioned.join("shard.json")).unwrap();
    let v = env!("CARGO_PKG_VERSION");
    std::fs::write(
        versioned.join("shard.json"),
        j.replace(&format!("\"version\": \"{v}\""), "\"version\": \"0.0.1\""),
    )
    .unwrap();
    for (dir, why) in [
        ("flipped", "damaged"),
        ("truncated", "truncated or replaced"),
        ("edited", "scene_sha256"),
        ("versioned", "written by microsurf 0.0.1"),
    ] {
        let err = refused(&["merge", "a0", "a1", dir, "--out", "m"], d);
        assert!(err.contains(dir) && err.contains(why), "{dir}: {err}");
        assert!(!d.join("m").exists(), "{dir} left an output");
    }
    // A shard count the run cannot be cut into, and a malformed K/N.
    let err = refused(
        &[
            "run", "s.toml", "--shard", "0/1000", "--out", "x", "--quiet",
        ],
        d,
    );
    assert!(
        err.contains("--shard = 0/1000") && err.contains("at most 6 shards"),
        "{err}"
    );
    let err = refused(&["run", "s.toml", "--shard", "3/3", "--out", "x"], d);
    assert!(err.contains("--shard = \"3/3\""), "{err}");
    assert!(!d.join("x").exists());
    // The good merge still works.
    ok(&["merge", "a2", "a0", "a1", "--out", "m", "--no-plots"], d);
}

/// Waits for `child` up to `limit`; its exit status code (or 128 + the signal).
fn wait(child: &mut std::process::Child, limit: Duration) -> i32 {
    use std::os::unix::process::ExitStatusExt;
    let t = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s.code().unwrap_or_else(|| 128 + s.signal().unwrap_or(0));
        }
        assert!(t.elapsed() < limit, "the run did not end");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until `path` exists (a checkpoint, a finished α), at most a minute.
fn wait_for(path: &Path, what: &str) {
    let t = Instant::now();
    while !path.exists() {
        assert!(t.elapsed() < Duration::from_secs(60), "no {what} appeared");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn spawn(args: &[&str], dir: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn interrupted_runs_resume_to_the_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("c.toml"), LONG).unwrap();
    ok(
        &["run", "c.toml", "--out", "whole", "--no-plots", "--quiet"],
        d,
    );
    let args = [
        "run",
        "c.toml",
        "--out",
        "r",
        "--no-plots",
        "--quiet",
        "--checkpoint-every",
        "0.2",
    ];
    // SIGINT at a moment drawn from the seed, after the first checkpoint: exit 130 with a
    // checkpoint and no run directory.
    let delay = 0.2 + (INTERRUPT_SEED % 1000) as f64 / 1000.0;
    let mut child = spawn(&args, d);
    wait_for(&d.join("r.checkpoint"), "checkpoint");
    std::thread::sleep(Duration::from_secs_f64(delay));
    let pid = child.id().to_string();
    let killed = Command::new("kill").args(["-INT", &pid]).status().unwrap();
    assert!(killed.success());
    let code = wait(&mut child, Duration::from_secs(60));
    if code == 0 {
        // The run ended before the signal arrived: nothing to resume (the machine was fast).
        assert_same_run(&d.join("whole"), &d.join("r"));
        eprintln!("the run finished before SIGINT; the resume half is not exercised");
    } else {
        assert_eq!(code, 130, "SIGINT should exit 130 after the checkpoint");
        assert!(d.join("r.checkpoint").join("tallies.bin").exists());
        assert!(
            !d.join("r").exists(),
            "an interrupted run installs no output"
        );
        // Starting again without --resume would discard the work: refused.
        let err = refused(&args, d);
        assert!(err.contains("--resume"), "{err}");
        // Resuming another scene is refused.
        std::fs::write(d.join("other.toml"), LONG.replace("seed = 4", "seed = 5")).unwrap();
        let err = refused(
            &["run", "other.toml", "--out", "r", "--no-plots", "--resume"],
            d,
        );
        assert!(err.contains("another scene"), "{err}");
        let mut resume = args.to_vec();
        resume.push("--resume");
        ok(&resume, d);
        assert_same_run(&d.join("whole"), &d.join("r"));
        assert!(
            !d.join("r.checkpoint").exists(),
            "the checkpoint is removed at the end"
        );
    }
    // SIGKILL after a checkpoint: at most the work since it is lost.
    let mut args_k = args.to_vec();
    args_k[3] = "k";
    let mut child = spawn(&args_k, d);
    wait_for(&d.join("k.checkpoint"), "checkpoint");
    child.kill().unwrap();
    let code = wait(&mut child, Duration::from_secs(60));
    assert_eq!(code, 137);
    let mut resume = args_k.to_vec();
    resume.push("--resume");
    ok(&resume, d);
    assert_same_run(&d.join("whole"), &d.join("k"));
    // Without a checkpoint, --resume is an error naming it.
    let err = refused(
        &["run", "c.toml", "--out", "none", "--no-plots", "--resume"],
        d,
    );
    assert!(err.contains("none.checkpoint"), "{err}");
}

#[test]
fn progress_off_a_terminal_is_plain_lines_and_quiet_is_silent() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(
        d.join("c.toml"),
        LONG.replace("rays = 8000000", "rays = 2000000"),
    )
    .unwrap();
    let run = |quiet: bool| {
        let mut args = vec!["run", "c.toml", "--out", "o", "--no-plots", "--force"];
        if quiet {
            args.push("--quiet");
        }
        let out = Command::new(env!("CARGO_BIN_EXE_microsurf"))
            .args(&args)
            .current_dir(d)
            .env("MICROSURF_PROGRESS_SECONDS", "0")
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stderr).unwrap()
    };
    let err = run(false);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("microsurf: tracing "))
        .collect();
    // One line per batch: 2·10⁶ rays are 4 batches.
    assert_eq!(lines.len(), 4, "{err}");
    assert!(
        lines[3].contains("2000000 of 2000000 rays (100.0 %)"),
        "{err}"
    );
    assert!(lines.iter().all(|l| l.contains(" rays/s, ")), "{err}");
    assert!(
        !err.contains('\r') && !err.contains('\u{1b}'),
        "no terminal codes: {err}"
    );
    let quiet = run(true);
    assert!(!quiet.contains("microsurf: tracing"), "{quiet}");
}

#[test]
fn an_interrupted_sweep_reruns_only_the_alphas_it_had_not_finished() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(
        d.join("w.toml"),
        LONG.replace("rays = 8000000", "rays = 1500000"),
    )
    .unwrap();
    let sweep = |out: &str| -> Vec<String> {
        [
            "sweep",
            "w.toml",
            "--alphas",
            "0.2,0.5,1.0",
            "--out",
            out,
            "--no-plots",
        ]
        .map(String::from)
        .to_vec()
    };
    let args = sweep("whole");
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>(), d);
    let args = sweep("s");
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut child = spawn(&argv, d);
    wait_for(
        &d.join("s.checkpoint").join("alpha_0.2").join("run.json"),
        "α run",
    );
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let code = wait(&mut child, Duration::from_secs(60));
    if code == 0 {
        eprintln!("the sweep finished before SIGINT; the resume half is not exercised");
        return;
    }
    assert_eq!(code, 130);
    assert!(
        !d.join("s").exists(),
        "an interrupted sweep installs nothing"
    );
    let (code, _, err) = microsurf(&argv, d);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("alpha 0.2 (1 of 3): reusing"), "{err}");
    assert!(err.contains("alpha 1 (3 of 3): simulating"), "{err}");
    assert!(!d.join("s.checkpoint").exists());
    assert_eq!(
        std::fs::read(d.join("s/sweep.csv")).unwrap(),
        std::fs::read(d.join("whole/sweep.csv")).unwrap()
    );
    for a in ["alpha_0.2", "alpha_0.5", "alpha_1"] {
        assert_same_run(&d.join("whole").join(a), &d.join("s").join(a));
    }
}
