//! The exponential and power-law spectra: the mesh of the default resolution has the requested
//! α, and the scene keys are checked.

use microsurf::Error;
use microsurf::engine::tile::build_surface;
use microsurf::scene::{Scene, Spectrum};

fn scene(extra: &str) -> Result<Scene, Error> {
    Scene::from_toml_str(
        &format!("seed = 4\n[surface]\nalpha = 0.3\ncorrelation_length = 0.05\n{extra}\n"),
        "<test>",
    )
}

#[test]
fn the_default_resolution_meshes_the_requested_alpha_within_half_a_percent() {
    // 2^18 points and the default cutoff ℓ/2: 12.8 points per shortest wavelength.
    for (extra, name) in [
        ("spectrum = \"exponential\"", "exponential"),
        ("spectrum = \"power_law\"\nhurst = 0.6", "power_law"),
    ] {
        let s = scene(extra).unwrap();
        assert_eq!(s.surface().points, 1 << 18);
        match s.surface().spectrum {
            Spectrum::Exponential { cutoff_length } | Spectrum::PowerLaw { cutoff_length, .. } => {
                assert_eq!(cutoff_length, 0.025, "{name}: the default cutoff is ℓ/2")
            }
            Spectrum::Gaussian => panic!("{name} parsed as Gaussian"),
        }
        let surface = build_surface(s.surface(), s.seed()).unwrap();
        let measured = surface.report.alpha_measured;
        assert!(
            (measured / 0.3 - 1.0).abs() < 0.005,
            "{name}: the mesh's α is {measured}"
        );
        // The continuous field is exact; the mesh falls short by the slope its triangles miss.
        assert!((surface.report.alpha_field / 0.3 - 1.0).abs() < 1e-12);
    }
}

#[test]
fn spectrum_keys_are_checked_with_the_field_named() {
    for (extra, field, says) in [
        ("spectrum = \"fractal\"", "surface.spectrum", "power_law"),
        ("cutoff_length = 0.01", "surface.cutoff_length", "only with"),
        (
            "spectrum = \"exponential\"\nhurst = 0.5",
            "surface.hurst",
            "only with",
        ),
        (
            "spectrum = \"power_law\"\nhurst = 1.0",
            "surface.hurst",
            "< 1",
        ),
        (
            "spectrum = \"power_law\"\ncutoff_length = 0.06",
            "surface.cutoff_length",
            "<=",
        ),
        (
            "spectrum = \"exponential\"\ncutoff_length = 0.004\npoints = 65536",
            "surface.cutoff_length",
            "resolves",
        ),
    ] {
        let e = scene(extra).unwrap_err().to_string();
        assert!(e.contains(field) && e.contains(says), "{extra}: {e}");
    }
    // A written scene reads back with its spectrum.
    let s = scene("spectrum = \"power_law\"\nhurst = 0.35\ncutoff_length = 0.01").unwrap();
    let back = Scene::from_toml_str(&s.to_toml_string(), "<round trip>").unwrap();
    assert_eq!(back, s);
    assert_eq!(
        back.surface().spectrum,
        Spectrum::PowerLaw {
            hurst: 0.35,
            cutoff_length: 0.01
        }
    );
}
