//! What every hard case must satisfy, and the runners that check it.

use glam::DVec3;
use microsurf::engine::gonio::direction;
use microsurf::engine::mesh::Mesh;
use microsurf::report::RunReport;
use microsurf::run::pipeline::{RunOptions, run};
use microsurf::scene::{Fresnel, Scene, conductor_preset};
use microsurf::table::Tally;
use proptest::test_runner::{Config as ProptestConfig, RngSeed};

/// Largest facet reflectance of a Fresnel model over all angles (Schlick and conductors reach 1
/// at grazing).
pub fn max_reflectance(f: &Fresnel) -> f64 {
    match f {
        Fresnel::None { reflectance } => reflectance.iter().copied().fold(0.0, f64::max),
        Fresnel::Schlick { .. } | Fresnel::Conductor { .. } => 1.0,
    }
}

/// Σ A·max(0, wi·n) / cos θi: the weight of every path when shadowing is off (≥ 1), and so the
/// largest albedo possible there.
pub fn lit_weight(mesh: &Mesh, wi: DVec3) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| (0.5 * mesh.cross(t).dot(wi)).max(0.0))
        .sum::<f64>()
        / wi.z
}

pub fn all_finite_non_negative(what: &str, name: &str, v: &[f64]) {
    if let Some((i, x)) = v
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite() || **x < 0.0)
    {
        panic!("{what}: {name}[{i}] = {x}");
    }
}

/// Every property a tally must have, whatever the case: `bound` is the largest albedo that
/// conserves energy (the largest path weight).
pub fn check_tally(what: &str, t: &Tally, rays: u64, bound: f64) {
    let c = t.counters;
    assert_eq!(c.launched, rays, "{what}: launched {c:?}");
    assert!(c.balanced(), "{what}: counters do not add up: {c:?}");
    assert_eq!(c.leaked, 0, "{what}: leaked rays: {c:?}");
    assert_eq!(c.invalid, 0, "{what}: invalid rays: {c:?}");
    assert_eq!(
        t.rays.iter().sum::<u64>(),
        c.escaped,
        "{what}: binned rays vs escaped"
    );
    all_finite_non_negative(what, "sum_w", &t.sum_w);
    all_finite_non_negative(what, "sum_w2", &t.sum_w2);
    all_finite_non_negative(what, "albedo_w", &t.albedo_w);
    all_finite_non_negative(what, "albedo_w2", &t.albedo_w2);
    all_finite_non_negative(what, "by_bounce", &t.by_bounce);
    for bin in 0..t.binning.len() {
        for ch in 0..t.channels {
            let (f, s) = (t.brdf(bin, ch), t.brdf_stderr(bin, ch));
            assert!(
                f.is_finite() && f >= 0.0 && s.is_finite() && s >= 0.0,
                "{what}: bin {bin} channel {ch}: brdf {f} stderr {s}"
            );
        }
    }
    let albedo = t.albedo();
    all_finite_non_negative(what, "albedo", &albedo);
    all_finite_non_negative(what, "albedo_stderr", &t.albedo_stderr());
    for (ch, a) in albedo.iter().enumerate() {
        assert!(
            *a <= bound * (1.0 + 1e-12) + 1e-15,
            "{what}: channel {ch} albedo {a} exceeds the energy bound {bound}"
        );
    }
    let by_bounce: f64 = t.albedo_by_bounce().iter().sum();
    assert!(
        (by_bounce - albedo[0]).abs() <= 1e-12 * (1.0 + albedo[0]),
        "{what}: albedo by bounce sums to {by_bounce}, albedo {}",
        albedo[0]
    );
}

/// [`check_tally`] for every incident direction of a run, plus finite surface statistics.
/// With shadowing on and reflectance 1 everywhere, also the furnace identity: the albedo is
/// exactly the fraction of paths that were not terminated.
pub fn check_report(what: &str, r: &RunReport, mesh: &Mesh) {
    let s = &r.surface;
    for (name, v) in [
        ("alpha_measured", s.alpha_measured),
        ("alpha_x_measured", s.alpha_x_measured),
        ("alpha_y_measured", s.alpha_y_measured),
        ("alpha_field", s.alpha_field),
        ("height_min", s.height_min),
        ("height_max", s.height_max),
        ("height_rms", s.height_rms),
    ] {
        assert!(v.is_finite(), "{what}: surface {name} = {v}");
    }
    assert_eq!(s.triangles, 2 * s.points, "{what}: a torus has F = 2V");
    let scene = &r.scene;
    let rmax = max_reflectance(&scene.material().fresnel);
    let furnace = scene.effects().shadowing
        && matches!(&scene.material().fresnel,
            Fresnel::None { reflectance } if reflectance.iter().all(|&x| x == 1.0));
    for inc in &r.incidents {
        let i = inc.incident;
        let wi = direction(i.theta_i_deg.to_radians(), i.phi_i_deg.to_radians());
        let bound = if scene.effects().shadowing {
            rmax
        } else {
            rmax * lit_weight(mesh, wi)
        };
        let w = format!("{what} θi {} φi {}", i.theta_i_deg, i.phi_i_deg);
        check_tally(&w, &inc.tally, scene.beam().rays, bound);
        if furnace {
            let c = inc.tally.counters;
            let kept = 1.0 - c.terminated as f64 / c.launched as f64;
            for a in inc.tally.albedo() {
                assert!((a - kept).abs() < 1e-12, "{w}: albedo {a} vs {kept}");
            }
        }
    }
}

pub fn opts(threads: usize) -> RunOptions {
    RunOptions {
        threads: Some(threads),
    }
}

/// Runs `scene` on `threads` threads and checks everything.
pub fn run_checked(what: &str, scene: &Scene, threads: usize) -> RunReport {
    let microsurf::RunOutput { report: r, mesh } =
        run(scene, &opts(threads)).unwrap_or_else(|e| panic!("{what}: {e}"));
    check_report(what, &r, &mesh);
    r
}

/// The same scene on 1 and 3 threads gives identical tallies and segment counts.
pub fn check_thread_independence(what: &str, scene: &Scene) {
    let a = run_checked(what, scene, 1);
    let b = run_checked(what, scene, 3);
    for (x, y) in a.incidents.iter().zip(&b.incidents) {
        assert!(
            x.tally == y.tally && x.segments == y.segments,
            "{what} θi {}: 1 and 3 threads differ",
            x.incident.theta_i_deg
        );
    }
}

pub fn gold() -> Fresnel {
    let p = conductor_preset("gold").expect("gold preset");
    Fresnel::Conductor {
        preset: None,
        eta: p.eta.to_vec(),
        k: p.k.to_vec(),
    }
}

pub const EXTREME_THETA: [f64; 5] = [0.0, 80.0, 85.0, 89.0, 89.9];

pub fn config(cases: u32, seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        max_shrink_iters: 64,
        ..ProptestConfig::default()
    }
}
