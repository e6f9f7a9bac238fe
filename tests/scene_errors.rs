//! Bad scenes are rejected with messages that name the field and say what is accepted; every
//! example scene parses and survives a TOML round trip.

use microsurf::Error;
use microsurf::scene::Scene;
use std::path::{Path, PathBuf};

/// A valid scene with every section present; cases replace or append lines.
const BASE: &str = r#"seed = 1

[surface]
alpha = 0.3

[effects]
masking = true

[material]
channels = ["r", "g", "b"]

[beam]
rays = 1000
theta_i_deg = [0, 30]

[table]
theta_bins = 45
"#;

/// `BASE` with `old` replaced by `new` (which must change it).
fn edit(old: &str, new: &str) -> String {
    assert!(BASE.contains(old), "{old:?} is not in BASE");
    BASE.replacen(old, new, 1)
}

fn rejection(text: &str) -> Error {
    match Scene::from_toml_str(text, "case.toml") {
        Ok(scene) => panic!("accepted:\n{text}\nas {scene:?}"),
        Err(e) => e,
    }
}

#[test]
fn base_scene_is_valid() {
    Scene::from_toml_str(BASE, "base.toml").unwrap();
}

#[test]
fn bad_scenes_name_the_field_and_what_is_accepted() {
    // (what, scene text, substrings the message must contain)
    let cases: Vec<(&str, String, &[&str])> = vec![
        (
            "unknown top-level key",
            format!("colour = 3\n{BASE}"),
            &["unknown field `colour`", "line 1", "expected one of"],
        ),
        (
            "unknown key in a table",
            edit("alpha = 0.3", "alpha = 0.3\nroughness = 0.5"),
            &["unknown field `roughness`", "line 5", "alpha_x"],
        ),
        (
            "alpha = 0",
            edit("alpha = 0.3", "alpha = 0"),
            &["surface.alpha = 0", "a finite number > 0 and <= 5"],
        ),
        (
            "negative alpha",
            edit("alpha = 0.3", "alpha = -0.1"),
            &["surface.alpha = -0.1", "> 0 and <= 5"],
        ),
        (
            "alpha = nan",
            edit("alpha = 0.3", "alpha = nan"),
            &["surface.alpha = nan", "a finite number"],
        ),
        (
            "alpha and alpha_x together",
            edit("alpha = 0.3", "alpha = 0.3\nalpha_x = 0.2\nalpha_y = 0.2"),
            &["surface.alpha_x", "not together with surface.alpha"],
        ),
        (
            "only alpha_x",
            edit("alpha = 0.3", "alpha_x = 0.2"),
            &["surface.alpha_y", "required with surface.alpha_x"],
        ),
        (
            "theta_i_deg = 90",
            edit("theta_i_deg = [0, 30]", "theta_i_deg = 90"),
            &["beam.theta_i_deg = 90", "[0, 89.99] degrees"],
        ),
        (
            "negative theta",
            edit("theta_i_deg = [0, 30]", "theta_i_deg = [0, -10]"),
            &["beam.theta_i_deg[1] = -10", "[0, 89.99] degrees"],
        ),
        (
            "duplicate incident direction",
            edit("theta_i_deg = [0, 30]", "theta_i_deg = [30, 0, 30]"),
            &["beam.theta_i_deg[2] = 30", "distinct angles"],
        ),
        (
            "rays = 0",
            edit("rays = 1000", "rays = 0"),
            &["beam.rays = 0", "an integer from 1 to 100000000000"],
        ),
        (
            "too many rays in all",
            edit(
                "rays = 1000",
                "rays = 100000000000\nphi_i_deg = [0, 1, 2, 3, 4, 5]",
            ),
            &["beam.rays", "at most 10^12", "12 directions"],
        ),
        (
            "points = 0",
            edit("alpha = 0.3", "alpha = 0.3\npoints = 0"),
            &["surface.points = 0", "an integer from 1 to 50000000"],
        ),
        (
            "theta_bins = 0",
            edit("theta_bins = 45", "theta_bins = 0"),
            &["table.theta_bins = 0", "an integer from 1 to 1800"],
        ),
        (
            "phi_bins = 0",
            edit("theta_bins = 45", "theta_bins = 45\nphi_bins = 0"),
            &["table.phi_bins = 0", "an integer from 1 to 3600"],
        ),
        (
            "masking = false with max_bounces = 4",
            edit("masking = true", "masking = false\nmax_bounces = 4"),
            &["effects.max_bounces = 4", "1 when effects.masking = false"],
        ),
        (
            "reflectance 1.5",
            edit("channels = [\"r\", \"g\", \"b\"]", "reflectance = 1.5"),
            &["material.reflectance = 1.5", "in [0, 1]"],
        ),
        (
            "wrong-length per-channel list",
            edit(
                "channels = [\"r\", \"g\", \"b\"]",
                "channels = [\"r\", \"g\", \"b\"]\nreflectance = [0.5, 0.5]",
            ),
            &[
                "material.reflectance",
                "3 values for the 3 channels",
                "not 2",
            ],
        ),
        (
            "preset with 2 channels",
            edit(
                "channels = [\"r\", \"g\", \"b\"]",
                "channels = [\"r\", \"g\"]\nfresnel = \"conductor\"\npreset = \"gold\"",
            ),
            &["material.preset = \"gold\"", "exactly 3 channels", "has 2"],
        ),
        (
            "unknown preset",
            edit(
                "channels = [\"r\", \"g\", \"b\"]",
                "fresnel = \"conductor\"\npreset = \"platinum\"",
            ),
            &[
                "material.preset = \"platinum\"",
                "\"gold\"",
                "\"aluminium\"",
            ],
        ),
        (
            "unknown fresnel mode",
            edit("channels = [\"r\", \"g\", \"b\"]", "fresnel = \"metal\""),
            &[
                "material.fresnel = \"metal\"",
                "one of \"none\", \"schlick\", \"conductor\"",
            ],
        ),
        (
            "f0 with fresnel none",
            edit(
                "channels = [\"r\", \"g\", \"b\"]",
                "fresnel = \"none\"\nf0 = 0.04",
            ),
            &["material.f0 = 0.04", "only with fresnel = \"schlick\""],
        ),
        (
            "bad channel name",
            edit(
                "channels = [\"r\", \"g\", \"b\"]",
                "channels = [\"r\", \"g b\"]",
            ),
            &["material.channels[1] = \"g b\"", "letters", "digits"],
        ),
        (
            "empty channel name",
            edit("channels = [\"r\", \"g\", \"b\"]", "channels = [\"\"]"),
            &["material.channels[0] = \"\"", "non-empty"],
        ),
        (
            "duplicate channel",
            edit(
                "channels = [\"r\", \"g\", \"b\"]",
                "channels = [\"r\", \"g\", \"r\"]",
            ),
            &["material.channels[2] = \"r\"", "distinct channel names"],
        ),
        (
            "bad TOML syntax",
            edit("[beam]", "[beam"),
            &["scene case.toml", "TOML parse error", "line 12"],
        ),
        (
            "wrong type",
            edit("rays = 1000", "rays = \"many\""),
            &["line 13", "rays", "invalid type"],
        ),
    ];
    let mut failures = Vec::new();
    for (what, text, wanted) in &cases {
        let message = rejection(text).to_string();
        let missing: Vec<&&str> = wanted.iter().filter(|w| !message.contains(**w)).collect();
        if !missing.is_empty() {
            failures.push(format!("{what}: message lacks {missing:?}:\n{message}\n"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn syntax_errors_are_scene_syntax_and_range_errors_are_invalid_field() {
    assert!(matches!(
        rejection(&format!("colour = 3\n{BASE}")),
        Error::SceneSyntax { ref origin, .. } if origin == "case.toml"
    ));
    assert!(matches!(
        rejection(&edit("alpha = 0.3", "alpha = 0")),
        Error::InvalidField { ref field, .. } if field == "surface.alpha"
    ));
}

#[test]
fn unreadable_file_is_an_io_error_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no-such-scene.toml");
    let e = Scene::load(&path).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Io {
                action: "reading",
                ..
            }
        ),
        "{e:?}"
    );
    let message = e.to_string();
    assert!(
        message.contains("reading") && message.contains("no-such-scene.toml"),
        "{message}"
    );
    // A directory is not a readable scene either.
    let e = Scene::load(dir.path()).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e:?}");
}

fn example_scenes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    paths
}

#[test]
fn every_example_scene_parses_and_round_trips() {
    let paths = example_scenes();
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for expected in [
        "anisotropic",
        "default",
        "glossy",
        "gold",
        "mirror",
        "rough",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected}.toml missing: {names:?}"
        );
    }
    for path in &paths {
        let scene = Scene::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let text = scene.to_toml_string();
        let back = Scene::from_toml_str(&text, "round trip")
            .unwrap_or_else(|e| panic!("{}: {e}\n{text}", path.display()));
        assert_eq!(back, scene, "{}", path.display());
    }
}

#[test]
fn example_scenes_stay_small() {
    for path in example_scenes() {
        let scene = Scene::load(&path).unwrap();
        let total = scene.beam().rays * scene.beam().incident.len() as u64;
        assert!(scene.surface().points <= 262_144, "{}", path.display());
        assert!(total <= 2_500_000, "{}: {total} rays", path.display());
    }
}

#[test]
fn default_scene_matches_its_file() {
    let file =
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/default.toml"));
    assert_eq!(file.unwrap(), Scene::default_scene());
}
