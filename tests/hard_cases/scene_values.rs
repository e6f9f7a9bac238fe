//! Absurd scene values are rejected when the scene is read, before any work.

use microsurf::Error;
use microsurf::scene::Scene;

pub const BASE: &str = r#"seed = 1

[surface]
alpha = 0.3
points = 1024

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

#[test]
fn absurd_scene_values_are_rejected() {
    Scene::from_toml_str(BASE, "base.toml").unwrap();
    let edits: &[(&str, &str)] = &[
        ("alpha = 0.3", "alpha = inf"),
        ("alpha = 0.3", "alpha = -inf"),
        ("alpha = 0.3", "alpha = nan"),
        ("alpha = 0.3", "alpha = 1e308"),
        ("alpha = 0.3", "alpha_x = 0.3\nalpha_y = inf"),
        ("alpha = 0.3", "alpha = 0.3\ncorrelation_length = nan"),
        ("alpha = 0.3", "alpha = 0.3\ncorrelation_length = inf"),
        ("alpha = 0.3", "alpha = 0.3\ncorrelation_length = -0.1"),
        ("points = 1024", "points = -5"),
        ("points = 1024", "points = 1e308"),
        ("points = 1024", "points = 9223372036854775807"),
        ("rays = 1000", "rays = 1e308"),
        ("rays = 1000", "rays = -1"),
        ("rays = 1000", "rays = 9223372036854775807"),
        ("rays = 1000", "rays = inf"),
        ("theta_i_deg = [0, 30]", "theta_i_deg = [0, inf]"),
        ("theta_i_deg = [0, 30]", "theta_i_deg = [nan]"),
        ("theta_i_deg = [0, 30]", "theta_i_deg = [1e308]"),
        ("theta_i_deg = [0, 30]", "theta_i_deg = [-1e-300]"),
        (
            "theta_i_deg = [0, 30]",
            "theta_i_deg = 0\nphi_i_deg = [nan]",
        ),
        (
            "theta_i_deg = [0, 30]",
            "theta_i_deg = 0\nphi_i_deg = [-inf]",
        ),
        ("theta_i_deg = [0, 30]", "theta_i_deg = 0\nphi_i_deg = 360"),
        ("masking = true", "masking = true\nmax_bounces = -1"),
        ("masking = true", "masking = true\nmax_bounces = 1e308"),
        ("masking = true", "masking = true\nmax_bounces = 0"),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nreflectance = nan",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nreflectance = inf",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nreflectance = 1.0000001",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nfresnel = \"schlick\"\nf0 = nan",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nfresnel = \"conductor\"\neta = inf\nk = 1",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nfresnel = \"conductor\"\neta = nan\nk = 1",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nfresnel = \"conductor\"\neta = 0\nk = 1",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nfresnel = \"conductor\"\neta = 1\nk = -1",
        ),
        (
            "channels = [\"r\", \"g\", \"b\"]",
            "channels = [\"r\"]\nfresnel = \"conductor\"\neta = 1\nk = inf",
        ),
        ("theta_bins = 45", "theta_bins = 1e308"),
        ("theta_bins = 45", "theta_bins = -1"),
        ("theta_bins = 45", "theta_bins = 99999999999"),
        ("theta_bins = 45", "theta_bins = 45\nphi_bins = nan"),
        ("seed = 1", "seed = nan"),
        ("seed = 1", "seed = -1"),
        ("seed = 1", "seed = 1e308"),
    ];
    for (old, new) in edits {
        assert!(BASE.contains(old), "{old:?}");
        let text = BASE.replacen(old, new, 1);
        match Scene::from_toml_str(&text, "absurd.toml") {
            Ok(s) => panic!("accepted {new:?} as {s:?}"),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    matches!(e, Error::InvalidField { .. } | Error::SceneSyntax { .. }),
                    "{new:?}: {msg}"
                );
                assert!(!msg.is_empty());
            }
        }
    }
}
