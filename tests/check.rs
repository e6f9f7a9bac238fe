//! The `microsurf check` battery on small scenes: what theory makes exact is asserted at
//! significance 0.01 (Šidák-corrected within each check, see `src/run/check/`), what it only
//! approximates is bounded by the tolerances stated and justified in `src/run/check/`. Every scene
//! here uses seed 7 (`common::scene`), so each statistical test is one fixed draw.

mod common;

use microsurf::run::check::{self, Context, Line, Sizes, Status};
use microsurf::scene::Scene;
use std::process::Command;

/// Sizes for 16 384-point tiles: enough rays for the tests to have power, small enough to run
/// the whole file in well under a minute on 2 cores.
fn sizes() -> Sizes {
    Sizes {
        oracle_rays: 200_000,
        masking_samples: 50_000,
        single_rays: 200_000,
        furnace_rays: 60_000,
        reciprocity_rays: 200_000,
        isotropy_rays: 150_000,
        alpha_study: false,
    }
}

fn scene(alpha_x: f64, alpha_y: f64) -> Scene {
    let mut spec = common::spec(alpha_x, 16384);
    spec.alpha_y = alpha_y;
    spec.correlation_length = 0.05;
    common::scene(spec, common::effects(true, true, 32), &[0.0], 1, (9, 36))
}

fn assert_all_pass(lines: &[Line]) {
    print!("{}", check::format_lines(lines));
    for l in lines {
        // A check that cannot be made (SKIP) used to be an error here: it must not pass.
        assert!(matches!(l.status, Status::Pass | Status::Info), "{l:?}");
    }
}

/// Shadowing and masking off, one bounce: Pearson χ² against the mesh's exact table, four
/// incident directions, Šidák 0.01 over them, seed 7.
#[test]
fn ndf_only_table_matches_the_exact_prediction() {
    let s = scene(0.3, 0.3);
    let ctx = Context::new(&s, sizes()).unwrap();
    let lines = check::oracle::check(&ctx).unwrap();
    assert_eq!(lines.len(), 4);
    assert_all_pass(&lines);
}

/// Reflectance 1, all bounces: albedo = 1 − terminated to 1e-12, nothing leaked (exact).
#[test]
fn furnace_albedo_is_one_minus_terminated() {
    for alpha in [0.3, 1.0] {
        let s = scene(alpha, alpha);
        let ctx = Context::new(&s, sizes()).unwrap();
        assert_all_pass(&check::furnace::check(&ctx).unwrap());
    }
}

/// Bin-to-bin reciprocity with masking, shadowing and 32 bounces: one χ² test of 120 pairs at
/// 0.01, seed 7.
#[test]
fn reciprocity_holds_bin_to_bin() {
    let s = scene(0.3, 0.3);
    let ctx = Context::new(&s, sizes()).unwrap();
    let lines = check::reciprocity::check(&ctx).unwrap();
    assert_eq!(lines.len(), 1);
    assert_all_pass(&lines);
}

/// The rotated surface lit from the rotated direction gives the rotated table (Šidák 0.01
/// over two θi, seed 7); an anisotropic surface (αx = 0.1, αy = 0.4) depends on φi with
/// p < 1e-6 at every θi.
#[test]
fn tables_rotate_with_the_surface_and_anisotropy_is_detected() {
    let s = scene(0.3, 0.3);
    let ctx = Context::new(&s, sizes()).unwrap();
    let lines = check::isotropy::check(&ctx).unwrap();
    assert!(lines.iter().filter(|l| l.status == Status::Pass).count() == 2);
    assert_all_pass(&lines);
    let s = scene(0.1, 0.4);
    let ctx = Context::new(&s, sizes()).unwrap();
    let lines = check::isotropy::check(&ctx).unwrap();
    assert!(lines.iter().all(|l| l.status == Status::Pass), "{lines:#?}");
    assert_eq!(lines.len(), 4);
}

/// The visible fraction toward ω is exactly cos θ/Σ A max(0, ω·n) for the mesh (binomial z,
/// Šidák 0.01 over 8 directions, seed 7) and within the stated bounds of Smith–Beckmann G1.
#[test]
fn visible_fraction_matches_the_projected_area_identity() {
    for alpha in [0.3, 1.0] {
        let s = scene(alpha, alpha);
        let ctx = Context::new(&s, sizes()).unwrap();
        assert_all_pass(&check::masking::check(&ctx).unwrap());
    }
}

/// Single scattering within the stated bounds of the height-correlated Smith–Beckmann model,
/// α = 0.1, 0.3 and 1.0.
#[test]
fn single_scattering_is_close_to_smith() {
    for alpha in [0.1, 0.3, 1.0] {
        let s = scene(alpha, alpha);
        let ctx = Context::new(&s, sizes()).unwrap();
        assert_all_pass(&check::single::check(&ctx).unwrap());
    }
}

/// The mesh's α falls short of the field's by a gap that shrinks like (√points·ℓ)⁻²: on a mesh
/// that resolves ℓ (6.4 to 25.6 points per ℓ) each 4× in points cuts the gap by 3× or more.
#[test]
fn alpha_gap_shrinks_with_points_per_correlation_length() {
    let mut spec = common::spec(0.3, 4096);
    spec.correlation_length = 0.1;
    let rows = check::ndf::alpha_study(&spec, 7, &[4096, 16384, 65536]).unwrap();
    for w in rows.windows(2) {
        assert!(w[0].rel_gap < 0.0 && w[1].rel_gap < 0.0, "{rows:?}");
        assert!(w[1].rel_gap.abs() * 3.0 < w[0].rel_gap.abs(), "{rows:?}");
    }
    assert!(rows[2].rel_gap.abs() < 1e-3, "{rows:?}");
}

/// The command prints one line per check and exits 0 when every asserted check passes; a bad
/// scene exits 2.
#[test]
fn check_command_exits_by_verdict() {
    let dir = std::env::temp_dir().join(format!("microsurf-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.toml");
    std::fs::write(
        &good,
        "seed = 3\n[surface]\nalpha = 0.3\ncorrelation_length = 0.1\npoints = 4096\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(["check", good.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.lines().count() > 20, "{text}");
    assert!(
        text.lines()
            .all(|l| l.ends_with("PASS") || l.ends_with("INFO"))
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[surface]\nalpha = -1\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(["check", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}
