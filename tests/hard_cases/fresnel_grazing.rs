//! Fresnel reflectance at and near grazing incidence.

use microsurf::fresnel;
use microsurf::scene::{CONDUCTOR_PRESETS, Fresnel};

/// Cosines from exactly grazing to 1e-6, denser near 0.
pub fn grazing_cosines() -> Vec<f64> {
    let mut c = vec![0.0, 1e-300, 1e-200, 1e-100, 1e-18, 1e-12, 1e-9];
    c.extend((0..=1000).map(|i| i as f64 * 1e-9));
    c
}

#[test]
fn conductor_fresnel_at_grazing_is_finite_and_in_unit_range() {
    // Every preset channel and a spread of metals, at cos θ from 0 to 1e-6: finite, in [0, 1],
    // and 1 at exactly grazing.
    let mut cases: Vec<(String, f64, f64)> = CONDUCTOR_PRESETS
        .iter()
        .flat_map(|p| (0..3).map(move |c| (format!("{} channel {c}", p.name), p.eta[c], p.k[c])))
        .collect();
    for (eta, k) in [
        (1.5, 0.0),
        (1.0, 1e-9),
        (1e-3, 1e-3),
        (100.0, 0.0),
        (0.2, 100.0),
        (10.0, 10.0),
        (1e-6, 5.0),
    ] {
        cases.push((format!("n {eta} k {k}"), eta, k));
    }
    for (what, eta, k) in &cases {
        for c in grazing_cosines() {
            let f = fresnel::conductor(c, *eta, *k);
            assert!(
                f.is_finite() && (0.0..=1.0).contains(&f),
                "{what}: F({c:e}) = {f}"
            );
        }
        let f0 = fresnel::conductor(0.0, *eta, *k);
        assert!((f0 - 1.0).abs() < 1e-9, "{what}: F(0) = {f0}, want 1");
        let mut w = [1.0, 1.0];
        Fresnel::Conductor {
            preset: None,
            eta: vec![*eta; 2],
            k: vec![*k; 2],
        }
        .apply(0.0, &mut w);
        assert!(w.iter().all(|x| x.is_finite()), "{what}: apply at 0: {w:?}");
    }
    for c in [0.0, 1e-300, 1e-9, 1e-6] {
        let f = fresnel::schlick(c, 0.04);
        assert!(
            f.is_finite() && (0.0..=1.0).contains(&f),
            "schlick({c}) = {f}"
        );
    }
}
