//! Scene-file fuzzing: mutations of the example scenes (examples/scenes/*.toml) run through
//! `microsurf run --no-plots`, the binary itself, so that a panic shows as exit 101.
//!
//! Each case applies one or two mutations to one example scene: delete a line, duplicate a
//! line, change a number (scale it, negate it, set it to 0, huge, tiny, nan, ±inf), change a
//! type (number → string, bool → number, string → number, array → string), insert a junk key
//! or a line that is not TOML, truncate the file, or swap two section headers. Then it clamps
//! the sizes so that every run takes well under a second (see [`clamp`]) and asserts:
//!
//! - the exit code is 0 or 2 (never a panic, never anything else), within [`TIMEOUT`];
//! - on exit 2: stderr names a field (`section.key`, or a key of the schema) or a line
//!   (`line N`), and no output directory was made;
//! - on exit 0: run.json exists and for every incident direction
//!   launched = escaped + terminated + leaked + invalid, with launched = beam.rays, and
//!   `compare --no-mesh` on the run directory exits 0.
//!
//! Fixed proptest seeds, no persistence: the same cases every run (2 × 150 of them;
//! MICROSURF_FUZZ_CASES=N runs N per seed instead, for a longer search).

use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngSeed};
use std::cell::Cell;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Seeds of the two halves of the scene fuzz.
const FUZZ_SEED_A: u64 = 0x5CE9_E001;
const FUZZ_SEED_B: u64 = 0x5CE9_E002;

/// A case that runs longer than this fails (the clamped scenes take about 0.1–0.2 s).
const TIMEOUT: Duration = Duration::from_secs(30);

/// The example scenes, by name.
fn examples() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes");
    let mut v: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                // The cases run in a temporary directory: a map the scene names beside it is
                // named by its absolute path instead.
                std::fs::read_to_string(&p).unwrap().replace(
                    "\"../maps/",
                    &format!("\"{}/examples/maps/", env!("CARGO_MANIFEST_DIR")),
                ),
            )
        })
        .collect();
    v.sort();
    assert!(v.len() >= 6, "examples/scenes holds {} scenes", v.len());
    v
}

/// How a number is changed.
#[derive(Debug, Clone, Copy)]
enum NumberChange {
    Scale(f64),
    Negate,
    Zero,
    Huge,
    Tiny,
    Nan,
    Inf,
    NegInf,
}

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    Number(usize, NumberChange),
    Type(usize),
    Junk(usize, usize),
    Truncate(usize),
    SwapSections(usize, usize),
}

fn number_change() -> impl Strategy<Value = NumberChange> {
    prop_oneof![
        4 => prop::sample::select(vec![0.5, 2.0, 10.0, 0.1, 1000.0, 1e-3, 1.5, 0.99])
            .prop_map(NumberChange::Scale),
        1 => Just(NumberChange::Negate),
        1 => Just(NumberChange::Zero),
        1 => Just(NumberChange::Huge),
        1 => Just(NumberChange::Tiny),
        1 => Just(NumberChange::Nan),
        1 => Just(NumberChange::Inf),
        1 => Just(NumberChange::NegInf),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        3 => (any::<usize>(), number_change()).prop_map(|(i, c)| Mutation::Number(i, c)),
        1 => any::<usize>().prop_map(Mutation::Type),
        1 => (any::<usize>(), 0..JUNK.len()).prop_map(|(i, k)| Mutation::Junk(i, k)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapSections(a, b)),
    ]
}

/// Lines a junk insertion adds.
const JUNK: [&str; 6] = [
    "junk_key = 1",
    "junk_flag = true",
    "[junk_section]",
    "surface.junk_dotted = 2",
    "=== not toml",
    "alpha = \"rough\"",
];

/// Splits `key = value # comment` into (indent + key, value, comment), or None.
fn split_kv(line: &str) -> Option<(&str, &str, &str)> {
    let t = line.trim_start();
    if t.starts_with('[') || t.starts_with('#') {
        return None;
    }
    let eq = line.find('=')?;
    let rest = &line[eq + 1..];
    // A '#' inside a string is rare in these files; a cut there only makes another bad case.
    let (value, comment) = match rest.find('#') {
        Some(h) => (&rest[..h], &rest[h..]),
        None => (rest, ""),
    };
    Some((&line[..eq], value, comment))
}

fn key_of(line: &str) -> Option<String> {
    split_kv(line).map(|(k, _, _)| k.trim().to_string())
}

/// Byte range of the first number in `s` (optional sign, digits, '.', exponent).
fn first_number(s: &str) -> Option<(usize, usize)> {
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            || ((b[i] == b'-' || b[i] == b'+' || b[i] == b'.')
                && b.get(i + 1).is_some_and(|c| c.is_ascii_digit()));
        // Not inside a word (e.g. the 2 of "r2").
        let in_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !in_word {
            let mut j = i + 1;
            while j < b.len()
                && (b[j].is_ascii_digit()
                    || b[j] == b'.'
                    || b[j] == b'e'
                    || b[j] == b'E'
                    || b[j] == b'_'
                    || ((b[j] == b'-' || b[j] == b'+') && matches!(b[j - 1], b'e' | b'E')))
            {
                j += 1;
            }
            return Some((i, j));
        }
        i += 1;
    }
    None
}

fn change_number(text: &str, c: NumberChange) -> String {
    let is_int = !text.contains(['.', 'e', 'E']);
    let v: f64 = text.replace('_', "").parse().unwrap_or(1.0);
    match c {
        NumberChange::Scale(f) => {
            let x = v * f;
            if is_int && x.fract() == 0.0 && x.abs() < 9e15 {
                format!("{}", x as i64)
            } else {
                format!("{x:?}")
            }
        }
        NumberChange::Negate => {
            if let Some(t) = text.strip_prefix('-') {
                t.to_string()
            } else {
                format!("-{}", text.trim_start_matches('+'))
            }
        }
        NumberChange::Zero => if is_int { "0" } else { "0.0" }.into(),
        NumberChange::Huge => if is_int {
            "9223372036854775807"
        } else {
            "1e300"
        }
        .into(),
        NumberChange::Tiny => "1e-300".into(),
        NumberChange::Nan => "nan".into(),
        NumberChange::Inf => "inf".into(),
        NumberChange::NegInf => "-inf".into(),
    }
}

/// Applies `m` to `lines` (indices wrap onto the current lines).
fn apply(lines: &mut Vec<String>, m: &Mutation) {
    if lines.is_empty() {
        return;
    }
    let n = lines.len();
    match m {
        Mutation::DeleteLine(i) => {
            lines.remove(i % n);
        }
        Mutation::DuplicateLine(i) => {
            let k = i % n;
            lines.insert(k + 1, lines[k].clone());
        }
        Mutation::Number(i, c) => {
            // The first line at or after i with a number in its value.
            for d in 0..n {
                let k = (i % n + d) % n;
                let line = lines[k].clone();
                let Some((key, value, comment)) = split_kv(&line) else {
                    continue;
                };
                if let Some((a, b)) = first_number(value) {
                    let new = format!(
                        "{key}={}{}{}{comment}",
                        &value[..a],
                        change_number(&value[a..b], *c),
                        &value[b..]
                    );
                    lines[k] = new;
                    return;
                }
            }
        }
        Mutation::Type(i) => {
            for d in 0..n {
                let k = (i % n + d) % n;
                let line = lines[k].clone();
                let Some((key, value, comment)) = split_kv(&line) else {
                    continue;
                };
                let v = value.trim();
                let new = if v == "true" || v == "false" {
                    "1".to_string()
                } else if v.starts_with('"') {
                    "3".to_string()
                } else if v.starts_with('[') {
                    format!("\"{}\"", v.replace('"', ""))
                } else {
                    format!("\"{v}\"")
                };
                lines[k] = format!("{key}= {new} {comment}");
                return;
            }
        }
        Mutation::Junk(i, j) => lines.insert(i % (n + 1), JUNK[*j].to_string()),
        Mutation::Truncate(i) => {
            let text = lines.join("\n");
            let mut cut = i % (text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            *lines = text[..cut].split('\n').map(String::from).collect();
        }
        Mutation::SwapSections(a, b) => {
            let heads: Vec<usize> = (0..n)
                .filter(|&k| lines[k].trim_start().starts_with('['))
                .collect();
            if heads.len() >= 2 {
                let (x, y) = (heads[a % heads.len()], heads[b % heads.len()]);
                lines.swap(x, y);
            }
        }
    }
}

/// Upper limits on the sizes, each applied to an integer value above it (and added where the
/// key is missing, so a deleted line cannot fall back to the large defaults of 262 144 points
/// and 500 000 rays): 1024 points, 5000 rays, 18 × 36 bins. Incident lists keep their first
/// two angles. A positive `correlation_length` below 0.01 becomes 0.01: the scene accepts
/// lengths whose synthesis takes minutes on 1024 points (0.001: 24 s), which is no test of
/// exit codes. Values that are not valid sizes (negative, 0, floats, strings, nan) are left
/// alone: they must be rejected.
fn clamp(text: &str) -> String {
    const LIMITS: [(&str, &str, i64); 4] = [
        ("surface", "points", 1024),
        ("beam", "rays", 5000),
        ("table", "theta_bins", 18),
        ("table", "phi_bins", 36),
    ];
    let mut lines: Vec<String> = text.split('\n').map(String::from).collect();
    for line in &mut lines {
        let Some((key, value, comment)) = split_kv(line) else {
            continue;
        };
        let k = key.trim();
        let v = value.trim();
        let new = if let Some(&(_, _, lim)) = LIMITS.iter().find(|l| l.1 == k) {
            match v.replace('_', "").parse::<i64>() {
                Ok(x) if x > lim => Some(lim.to_string()),
                _ => None,
            }
        } else if k == "theta_i_deg" || k == "phi_i_deg" {
            v.strip_prefix('[').and_then(|inner| {
                let inner = inner.strip_suffix(']')?;
                let parts: Vec<&str> = inner.split(',').collect();
                (parts.len() > 2).then(|| format!("[{}]", parts[..2].join(",")))
            })
        } else if k == "correlation_length" {
            match v.parse::<f64>() {
                Ok(x) if x > 0.0 && x < 0.01 => Some("0.01".to_string()),
                _ => None,
            }
        } else {
            None
        };
        if let Some(new) = new {
            *line = format!("{key}= {new} {comment}");
        }
    }
    for (section, key, lim) in LIMITS {
        if lines.iter().any(|l| key_of(l).as_deref() == Some(key)) {
            continue;
        }
        let head = format!("[{section}]");
        match lines.iter().position(|l| l.trim() == head) {
            Some(p) => lines.insert(p + 1, format!("{key} = {lim}")),
            None => {
                lines.push(head);
                lines.push(format!("{key} = {lim}"));
            }
        }
    }
    lines.join("\n")
}

/// The scene's fields as dotted TOML paths: an exit-2 message that does not point at a line
/// names one of these (or the `seed`).
/// Fragments that name where a scene is wrong besides its documented keys.
const OTHER_NAMES: [&str; 2] = ["seed =", "`seed`"];

/// Whether `stderr` points at a line (`line N`) or names a field (the scene file's own name,
/// which every message carries, does not count).
fn names_field_or_line(stderr: &str) -> bool {
    let s = stderr.replace("scene.toml", "");
    let line_no = s
        .match_indices("line ")
        .any(|(i, m)| s[i + m.len()..].starts_with(|c: char| c.is_ascii_digit()));
    line_no
        || microsurf::scene::fields::FIELDS
            .iter()
            .any(|f| s.contains(f.name))
        || OTHER_NAMES.iter().any(|f| s.contains(f))
}

/// Runs the binary with a time limit: (exit code, or None after TIMEOUT; stderr).
fn run_case(dir: &Path, scene: &str) -> (Option<i32>, String) {
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    let out = dir.join("out");
    let _ = std::fs::remove_dir_all(&out);
    let err_path = dir.join("stderr.txt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args([
            "run",
            "scene.toml",
            "--out",
            "out",
            "--no-plots",
            "--threads",
            "1",
        ])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let code = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s.code().unwrap_or(-1));
        }
        if t0.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (code, std::fs::read_to_string(&err_path).unwrap_or_default())
}

/// Checks one case; Err says what is wrong.
fn check_case(dir: &Path, scene: &str) -> Result<(), String> {
    let (code, stderr) = run_case(dir, scene);
    let out = dir.join("out");
    match code {
        None => Err(format!("ran longer than {TIMEOUT:?}")),
        Some(2) => {
            if !names_field_or_line(&stderr) {
                return Err(format!("exit 2 without a field or line: {stderr}"));
            }
            if out.exists() {
                return Err(format!("exit 2 left {} behind: {stderr}", out.display()));
            }
            Ok(())
        }
        Some(0) => {
            let text = std::fs::read_to_string(out.join("run.json"))
                .map_err(|e| format!("exit 0 but no run.json ({e}): {stderr}"))?;
            let r: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| format!("run.json: {e}"))?;
            let rays = r["scene"]["beam"]["rays"].as_u64();
            let incidents = r["incident"]
                .as_array()
                .ok_or("run.json has no incident list")?;
            if incidents.is_empty() {
                return Err("run.json: no incident direction".into());
            }
            for inc in incidents {
                let n = |k: &str| inc[k].as_u64().ok_or(format!("incident.{k}: {inc}"));
                let launched = n("launched")?;
                let sum = n("escaped")? + n("terminated")? + n("leaked")? + n("invalid")?;
                if launched != sum {
                    return Err(format!("counters do not add up: {inc}"));
                }
                if rays.is_some_and(|r| r != launched) {
                    return Err(format!("launched {launched}, beam.rays {rays:?}"));
                }
            }
            if !out.join("compare.json").exists() {
                return Err(format!("exit 0 but no compare.json: {stderr}"));
            }
            // The run directory reads back and compares again (exit 0, also when it cannot
            // be compared).
            let c = Command::new(env!("CARGO_BIN_EXE_microsurf"))
                .args(["compare", "out", "--no-mesh", "--threads", "1"])
                .current_dir(dir)
                .output()
                .unwrap();
            if c.status.code() != Some(0) {
                return Err(format!(
                    "compare on the run: {:?}: {}",
                    c.status.code(),
                    String::from_utf8_lossy(&c.stderr)
                ));
            }
            Ok(())
        }
        Some(c) => Err(format!("exit {c}: {stderr}")),
    }
}

fn config(cases: u32, seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        max_shrink_iters: 32,
        ..ProptestConfig::default()
    }
}

/// `cases`, or MICROSURF_FUZZ_CASES when set (for a longer local search).
fn fuzz(cases: u32, seed: u64) {
    let cases = std::env::var("MICROSURF_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(cases);
    let scenes = examples();
    let dir = tempfile::tempdir().unwrap();
    let (exit0, exit2) = (Cell::new(0u32), Cell::new(0u32));
    proptest!(config(cases, seed), |(pick in any::<usize>(), muts in prop::collection::vec(mutation(), 1..=2))| {
        let (name, text) = &scenes[pick % scenes.len()];
        let mut lines: Vec<String> = text.split('\n').map(String::from).collect();
        for m in &muts {
            apply(&mut lines, m);
        }
        let scene = clamp(&lines.join("\n"));
        let r = check_case(dir.path(), &scene);
        prop_assert!(r.is_ok(), "{name} with {muts:?}: {}\n--- scene ---\n{scene}", r.unwrap_err());
        let c = if dir.path().join("out").exists() { &exit0 } else { &exit2 };
        c.set(c.get() + 1);
    });
    // Both outcomes must occur, or the generator has stopped testing one of them.
    let (exit0, exit2) = (exit0.get(), exit2.get());
    eprintln!("{cases} cases: exit 0 {exit0}, exit 2 {exit2}");
    assert!(
        exit0 >= cases / 10 && exit2 >= cases / 10,
        "exit 0: {exit0}, exit 2: {exit2}"
    );
}

#[test]
fn mutated_example_scenes_exit_0_or_2_with_sound_output_a() {
    fuzz(150, FUZZ_SEED_A);
}

#[test]
fn mutated_example_scenes_exit_0_or_2_with_sound_output_b() {
    fuzz(150, FUZZ_SEED_B);
}

#[test]
fn the_generator_helpers_clamp_sizes_mutate_and_judge_messages() {
    let s = "seed = 1\n[surface]\nalpha = 0.3\npoints = 262144 # x\ncorrelation_length = 1e-5\n\
             [beam]\nrays = -4\ntheta_i_deg = [0, 30, 60, 75]\n";
    let c = clamp(s);
    assert!(c.contains("points = 1024 # x"), "{c}");
    assert!(c.contains("rays = -4"), "{c}");
    assert!(c.contains("correlation_length = 0.01"), "{c}");
    assert!(c.contains("theta_i_deg = [0, 30]"), "{c}");
    // Missing sizes are added under their section, or with it.
    assert!(
        c.contains("[table]\ntheta_bins = 18") || c.contains("phi_bins = 36"),
        "{c}"
    );
    let mut lines: Vec<String> = vec!["a = 1.5".into(), "b = true".into()];
    apply(&mut lines, &Mutation::Number(0, NumberChange::Negate));
    apply(&mut lines, &Mutation::Type(1));
    assert_eq!(lines, ["a = -1.5", "b = 1 "]);
    // The file's own name is not a field.
    assert!(!names_field_or_line(
        "error: loading scene scene.toml\n  caused by: something went wrong"
    ));
    assert!(names_field_or_line("surface.points = 0: at least 1"));
    assert!(names_field_or_line("TOML parse error at line 3, column 1"));
}
