//! Strong anisotropy with a long correlation length: the field's α is the request exactly, or
//! the scene is rejected on reading with an error naming the fields (issue #10, item 10).
//!
//! Before: αx = 0.1, αy = 1, ℓ = 0.5 (4 096 points) ran the whole simulation and then failed
//! writing run.json ("surface.alpha_field is not a finite number"); αx = 0.2 gave alpha_field
//! 9.417 for 0.72 requested; αx = 1, αy = 0.1, ℓ = 0.5 gave αy = 0.013; αx = 0.1, αy = 1,
//! ℓ = 0.3 gave αy = 4.40. The correlation length along the smooth axis, ℓ√(αmax/αmin), was
//! longer than the tile holds modes for (1.58, 1.12, 1.58 and 0.95 tile widths), and the
//! anisotropy tilt gave up silently at the end of its bracket.

mod common;

use common::microsurf;
use microsurf::Error;
use microsurf::engine::surface::Heightfield;
use microsurf::engine::tile::build_surface;
use microsurf::scene::{MAX_CORRELATION_LENGTH, Pattern, Scene, SurfaceSpec};
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngSeed};

/// Seed of the fixed-field regressions.
const FIELD_SEED: u64 = 1;
/// Seed of the property test over random surfaces.
const PROPERTY_SEED: u64 = 0x0a11_5070;

fn surface_toml(ax: f64, ay: f64, l: f64, points: usize) -> String {
    format!(
        "seed = 1\n[surface]\nalpha_x = {ax:?}\nalpha_y = {ay:?}\ncorrelation_length = {l:?}\n\
         points = {points}\n[beam]\nrays = 2000\ntheta_i_deg = [30]\n[table]\ntheta_bins = 9\n\
         phi_bins = 18\n"
    )
}

/// The rejection of an over-long axis correlation length: the field, and a message that names
/// both alphas, their values and the accepted range.
fn assert_names_the_fields(e: &Error, ax: f64, ay: f64, what: &str) {
    let Error::InvalidField {
        field,
        value,
        expected,
    } = e
    else {
        panic!("{what}: not a field error: {e}");
    };
    assert_eq!(field, "surface.correlation_length", "{what}: {e}");
    let text = e.to_string();
    for part in [
        "surface.alpha_x",
        "surface.alpha_y",
        "at most",
        &format!("{MAX_CORRELATION_LENGTH}"),
    ] {
        assert!(text.contains(part), "{what}: {part:?} missing from {text}");
    }
    assert!(
        value.contains(&format!("{ax}")) && value.contains(&format!("{ay}")),
        "{what}: {e}"
    );
    // The accepted ℓ it states: 0.5·√(αmin/αmax).
    let l_max = MAX_CORRELATION_LENGTH * (ax.min(ay) / ax.max(ay)).sqrt();
    assert!(expected.contains(&format!("{l_max:.4}")), "{what}: {e}");
}

#[test]
fn long_axis_correlation_lengths_are_rejected_on_reading() {
    for (ax, ay, l) in [
        (0.1, 1.0, 0.5),
        (0.2, 1.0, 0.5),
        (1.0, 0.1, 0.5),
        (0.1, 1.0, 0.3),
    ] {
        let what = format!("alpha_x {ax}, alpha_y {ay}, l {l}");
        match Scene::from_toml_str(&surface_toml(ax, ay, l, 4096), "case.toml") {
            Ok(s) => panic!("{what}: accepted as {:?}", s.surface()),
            Err(e) => assert_names_the_fields(&e, ax, ay, &what),
        }
    }
}

#[test]
fn the_command_line_refuses_the_reported_scene_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("aniso.toml");
    std::fs::write(&scene, surface_toml(0.1, 1.0, 0.5, 4096)).unwrap();
    let (code, _, err) = microsurf(
        &["run", scene.to_str().unwrap(), "--out", "out", "--no-plots"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("surface.correlation_length") && err.contains("loading scene"),
        "{err}"
    );
    assert!(
        !dir.path().join("out").exists(),
        "an output directory was left"
    );
}

#[test]
fn field_alpha_is_exact_at_the_axis_limit() {
    // αx = 0.1, αy = 1 at the largest accepted ℓ (0.5·√0.1: ℓx = 0.5). Seed 0 used to stop the
    // tilt at the end of its bracket and give αy = 0.876 (a 12 % miss, written as if exact).
    let l = MAX_CORRELATION_LENGTH * 0.1f64.sqrt();
    Scene::from_toml_str(&surface_toml(0.1, 1.0, l, 4096), "edge.toml").unwrap();
    for (ax, ay) in [(0.1, 1.0), (1.0, 0.1)] {
        for seed in 0..8 {
            let spec = SurfaceSpec {
                alpha_x: ax,
                alpha_y: ay,
                correlation_length: l,
                points: 16,
                pattern: Pattern::Jittered,
                realizations: 1,
                spectrum: microsurf::scene::Spectrum::Gaussian,
                orientation_deg: 0.0,
                heightmap: None,
            };
            let hf = Heightfield::gaussian(&spec, seed).unwrap();
            assert!(
                (hf.alpha_x() / ax - 1.0).abs() < 1e-9 && (hf.alpha_y() / ay - 1.0).abs() < 1e-9,
                "seed {seed}, {ax} x {ay}: field {} x {}",
                hf.alpha_x(),
                hf.alpha_y()
            );
        }
    }
}

#[test]
fn an_axis_without_modes_is_a_typed_error_not_a_nan() {
    // Built in code, past the scene rules: ℓx = 1.58 leaves no mode with kx ≠ 0.
    let spec = SurfaceSpec {
        alpha_x: 0.1,
        alpha_y: 1.0,
        correlation_length: 0.5,
        points: 16,
        pattern: Pattern::Jittered,
        realizations: 1,
        spectrum: microsurf::scene::Spectrum::Gaussian,
        orientation_deg: 0.0,
        heightmap: None,
    };
    match Heightfield::gaussian(&spec, FIELD_SEED) {
        Ok(hf) => panic!("synthesised: {} x {}", hf.alpha_x(), hf.alpha_y()),
        Err(e) => assert!(e.to_string().contains("surface.correlation_length"), "{e}"),
    }
}

/// Mesh discretisation tolerance on the relative gap |α_mesh/α_field − 1| along axis a (the
/// other axis b), for N points and the shorter axis correlation length ℓmin:
/// (C1 + C2·(α_b/α_a)²) / (N·ℓmin²).
///
/// The mesh is a linear interpolant with facets of size h ≈ 1/√N. (1) It smooths the field: the
/// facet slope is the field's averaged over the facet, short of it by ∝ h²/ℓ² (`microsurf check`
/// measures −0.35/(√N·ℓ)² on the default isotropic surface). (2) On an anisotropic field the
/// facet's slope along the smooth axis a picks up the curvature along the rough axis b through
/// the triangle's vertex offsets: its squared error is ∝ h²⟨(∂²h/∂b²)²⟩ = 12σ²h²/ℓb⁴ against
/// ⟨(∂h/∂a)²⟩ = 2σ²/ℓa², a relative ∝ (h/ℓb)²(ℓa/ℓb)² = (α_b/α_a)²/(N ℓb²), and it raises α_a.
/// Measured on 4 096 and 16 384 jittered points (3 seeds, anisotropy 1, 2, 4, 10, longer axis ℓ
/// 0.15 to 0.5): the first coefficient up to 1.07, the second up to 0.16. C1 = 2 and C2 = 0.5
/// leave about 2× and 3× room for other realisations.
fn mesh_tolerance(alpha_a: f64, alpha_b: f64, points: usize, l_min: f64) -> f64 {
    const C1: f64 = 2.0;
    const C2: f64 = 0.5;
    (C1 + C2 * (alpha_b / alpha_a).powi(2)) / (points as f64 * l_min * l_min)
}

/// Meshes are built with as many points (from 1 024) as bring `mesh_tolerance` down to this,
/// up to [`MESH_POINTS`]; where that is not enough the mesh is too coarse for its α to say much
/// about the field's, and only the field is checked.
const MESH_TOLERANCE: f64 = 0.1;
/// Most points a mesh of the property test is built with.
const MESH_POINTS: usize = 16384;

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 128,
        rng_seed: RngSeed::Fixed(PROPERTY_SEED),
        failure_persistence: None,
        max_shrink_iters: 32,
        ..ProptestConfig::default()
    })]

    /// Over anisotropy 1 to 100 and a longer-axis correlation length 0.05 to 0.7 (both sides of
    /// the 0.5 limit): a scene with ℓ·√(αmax/αmin) ≤ 0.5 is accepted, its field has exactly the
    /// requested αx, αy (alpha_field exact) and, where the mesh resolves it, the mesh's measured
    /// αx, αy are within `mesh_tolerance`; a longer one is rejected on reading, naming
    /// surface.correlation_length with surface.alpha_x and surface.alpha_y.
    #[test]
    fn field_alpha_matches_the_request_or_the_scene_is_rejected(
        log_ratio in 0.0f64..(100.0f64).ln(),
        l_long in 0.05f64..0.7,
        x_rough in any::<bool>(),
        alpha_max in 0.05f64..5.0,
        seed in 0u64..1_000_000,
    ) {
        let ratio = log_ratio.exp();
        let (ax, ay) = if x_rough {
            (alpha_max, alpha_max / ratio)
        } else {
            (alpha_max / ratio, alpha_max)
        };
        let l = l_long / ratio.sqrt();
        let l_min = l / (ax.max(ay) / ax.min(ay)).sqrt();
        // Points for a tolerance of MESH_TOLERANCE on the smooth axis (the larger one).
        let need = mesh_tolerance(ax.min(ay), ax.max(ay), 1, l_min) / MESH_TOLERANCE;
        let points = (need.ceil() as usize).clamp(1024, MESH_POINTS);
        // The rule, written independently of the code: ℓ·√(αmax/αmin) ≤ 0.5.
        let long = l * (ax.max(ay) / ax.min(ay)).sqrt();
        prop_assume!((long / MAX_CORRELATION_LENGTH - 1.0).abs() > 1e-9);
        let what = format!("alpha_x {ax}, alpha_y {ay}, l {l} (longer axis {long})");
        let text = surface_toml(ax, ay, l, points).replace("seed = 1", &format!("seed = {seed}"));
        match Scene::from_toml_str(&text, "case.toml") {
            Err(e) => {
                prop_assert!(long > MAX_CORRELATION_LENGTH, "{what}: rejected: {e}");
                if l > MAX_CORRELATION_LENGTH {
                    // ℓ itself is over the limit, whatever the anisotropy.
                    let e = e.to_string();
                    prop_assert!(
                        e.starts_with("surface.correlation_length = ") && e.contains("<= 0.5"),
                        "{what}: {e}"
                    );
                } else {
                    assert_names_the_fields(&e, ax, ay, &what);
                }
            }
            Ok(scene) => {
                prop_assert!(long < MAX_CORRELATION_LENGTH, "{what}: accepted");
                let spec = scene.surface();
                let tol_x = mesh_tolerance(ax, ay, points, l_min);
                let tol_y = mesh_tolerance(ay, ax, points, l_min);
                if tol_x.max(tol_y) > MESH_TOLERANCE * (1.0 + 1e-12) {
                    let hf = Heightfield::gaussian(spec, seed).unwrap();
                    prop_assert!((hf.alpha_x() / ax - 1.0).abs() < 1e-9, "{what}: {}", hf.alpha_x());
                    prop_assert!((hf.alpha_y() / ay - 1.0).abs() < 1e-9, "{what}: {}", hf.alpha_y());
                } else {
                    let s = build_surface(spec, seed).unwrap();
                    let r = &s.report;
                    prop_assert!((s.field.alpha_x() / ax - 1.0).abs() < 1e-9, "{what}: {r:?}");
                    prop_assert!((s.field.alpha_y() / ay - 1.0).abs() < 1e-9, "{what}: {r:?}");
                    prop_assert!((r.alpha_field / r.alpha_requested - 1.0).abs() < 1e-9, "{what}: {r:?}");
                    let gx = r.alpha_x_measured / s.field.alpha_x() - 1.0;
                    let gy = r.alpha_y_measured / s.field.alpha_y() - 1.0;
                    prop_assert!(gx.abs() <= tol_x, "{what}: mesh αx gap {gx} > {tol_x}");
                    prop_assert!(gy.abs() <= tol_y, "{what}: mesh αy gap {gy} > {tol_y}");
                }
            }
        }
    }
}
