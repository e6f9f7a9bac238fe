//! microsurf as a library: load a scene from TOML, run it, read the albedo and the table, and
//! compare the table with a microfacet model.
//!
//! Run it with `cargo run --release --example library`; `cargo test --release` runs it too
//! (tests/library_example.rs).

use microsurf::analytic::{G2Form, MicrofacetBrdf, Ndf, bin_averages};
use microsurf::compare::{CompareOptions, ModelKind, compare_run};
use microsurf::report::RunTable;
use microsurf::run::pipeline::{RunOptions, run};
use microsurf::scene::Scene;

/// A small ensemble: 8 tiles of an α = 0.3 Beckmann surface, one bounce, two incident angles.
const SCENE: &str = r#"
seed = 11
[surface]
alpha = 0.3
points = 4096
realizations = 8
[effects]
max_bounces = 1
[material]
channels = ["r"]
[beam]
rays = 80000
theta_i_deg = [0, 40]
[table]
theta_bins = 9
phi_bins = 12
"#;

pub fn main() -> Result<(), microsurf::Error> {
    let scene = Scene::from_toml_str(SCENE, "library example")?;
    let microsurf::RunOutput {
        report,
        mesh: _mesh,
    } = run(&scene, &RunOptions::default())?;
    let table = RunTable::from_report(&report);
    println!(
        "{} realizations, alpha measured {:.4} (requested {:.4})",
        table.ensemble.realizations, table.surface.alpha_measured, table.surface.alpha_requested
    );

    // The model: Beckmann with height-correlated Smith at the ensemble's measured α.
    let model = MicrofacetBrdf::new(
        Ndf::beckmann_aniso(
            table.surface.alpha_x_measured,
            table.surface.alpha_y_measured,
        ),
        G2Form::HeightCorrelated,
    );
    for inc in &table.incidents {
        let wi = inc.incident.wi();
        let predicted = bin_averages(&model, wi, &table.binning, 8);
        // The bin of the mirror direction (θo = θi, φo = φi + 180°).
        let mirror = table.binning.bin_of(glam::DVec3::new(-wi.x, -wi.y, wi.z));
        println!(
            "theta_i {:>4}: albedo {:.4} ± {:.4}; mirror bin {:.3} ± {:.3} 1/sr, model {:.3}",
            inc.incident.theta_i_deg,
            inc.albedo[0],
            inc.albedo_stderr[0],
            inc.brdf(mirror, 0),
            inc.stderr(mirror, 0),
            predicted[mirror]
        );
        assert!(inc.albedo[0] > 0.5 && inc.albedo[0] <= 1.0);
        assert!(
            (inc.brdf(mirror, 0) - predicted[mirror]).abs()
                < 5.0 * inc.stderr(mirror, 0) + 0.05 * predicted[mirror]
        );
    }

    // The full comparison: fits and predictions with their errors.
    let c = compare_run(&table, None, &CompareOptions::default())?;
    let fit = c
        .overall_fit(ModelKind::BeckmannCorrelated)
        .expect("a Beckmann fit");
    println!(
        "whole-table Beckmann fit: alpha {:.4} ± {:.4}, chi2/dof {:.2}",
        fit.alpha_x.unwrap_or(f64::NAN),
        fit.alpha_stderr.unwrap_or(f64::NAN),
        fit.chi2_per_dof
    );
    assert!((fit.alpha_x.unwrap() - table.surface.alpha_measured).abs() < 0.05);
    Ok(())
}
