//! Incidence from 0° to 89.9°, α from 1e-300 to 5, anisotropy up to 20:1, through the whole
//! pipeline.

use crate::checks::*;
use crate::common;
use microsurf::engine::gonio::direction;
use microsurf::scene::{Fresnel, Incident, SurfaceSpec};
use proptest::prelude::*;

/// Seed of the property test over random scenes and incident directions.
const INCIDENCE_SEED: u64 = 0x5eed_0002;

#[test]
fn normal_and_grazing_incidence_account_for_every_ray() {
    for &alpha in &[0.3, 1.0] {
        let s = common::scene(
            common::spec(alpha, 4096),
            common::effects(true, true, 32),
            &EXTREME_THETA,
            20_000,
            (18, 36),
        );
        let r = run_checked(&format!("alpha {alpha}"), &s, 2);
        // Sensible: at normal incidence almost nothing survives 32 bounces unescaped.
        let c = r.incidents[0].tally.counters;
        assert!(c.terminated * 1000 < c.launched, "alpha {alpha}: {c:?}");
    }
}

#[test]
fn grazing_incidence_off_axis_and_with_fresnel() {
    let mut s = common::parts(
        common::spec(0.5, 4096),
        common::effects(true, true, 32),
        &EXTREME_THETA,
        10_000,
        (18, 36),
    );
    for i in &mut s.beam.incident {
        i.phi_i_deg = 37.0;
    }
    s.material.fresnel = gold();
    let s = s.validate().unwrap();
    run_checked("gold, φi 37°", &s, 2);
}

#[test]
fn grazing_incidence_without_shadowing_or_masking() {
    for eff in [
        common::effects(false, false, 1),
        common::effects(false, true, 8),
        common::effects(true, false, 1),
        common::effects(true, true, 1),
    ] {
        let s = common::scene(
            common::spec(0.4, 2048),
            eff.clone(),
            &EXTREME_THETA,
            10_000,
            (9, 36),
        );
        run_checked(&format!("{eff:?}"), &s, 2);
    }
}

#[test]
fn roughness_from_near_flat_to_alpha_5() {
    // 1e-300 is accepted by the scene rules (α > 0) and gives a perfectly flat mirror.
    for &alpha in &[1e-300, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 2.5, 5.0] {
        let s = common::scene(
            common::spec(alpha, 2048),
            common::effects(true, true, 32),
            &[0.0, 60.0, 89.0],
            5_000,
            (45, 90),
        );
        let r = run_checked(&format!("alpha {alpha}"), &s, 2);
        if alpha <= 1e-3 {
            // Sensible: a near-flat mirror sends (almost) everything into the mirror bin. The
            // mirror direction (θi, 180°) lies on bin edges here, so take every bin touching
            // it; at θi = 0 it is the pole, touching the whole first row.
            for inc in &r.incidents[..2] {
                let t = &inc.tally;
                let theta = inc.incident.theta_i_deg.to_radians();
                let mut bins: Vec<usize> = if theta == 0.0 {
                    (0..t.binning.phi_bins).collect()
                } else {
                    [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                        .iter()
                        .map(|(a, b)| {
                            let wo = direction(theta + a * 1e-9, std::f64::consts::PI + b * 1e-9);
                            t.binning.bin_of(wo)
                        })
                        .collect()
                };
                bins.sort_unstable();
                bins.dedup();
                let held: f64 = bins.iter().map(|b| t.sum_w[b * t.channels]).sum();
                let frac = held / t.counters.launched as f64;
                assert!(
                    frac > 0.99,
                    "alpha {alpha} θi {theta}: mirror bin holds {frac}"
                );
            }
        }
    }
}

#[test]
fn anisotropy_up_to_twenty_to_one() {
    for &(ax, ay) in &[(1.0, 0.05), (0.05, 1.0), (2.0, 0.1), (0.3, 0.015)] {
        let mut s = common::parts(
            SurfaceSpec {
                alpha_x: ax,
                alpha_y: ay,
                ..common::spec(ax, 4096)
            },
            common::effects(true, true, 32),
            &[0.0],
            5_000,
            (18, 36),
        );
        s.beam.incident = [0.0, 60.0, 89.0]
            .iter()
            .flat_map(|&t| {
                [0.0, 45.0, 90.0].map(|p| Incident {
                    theta_i_deg: t,
                    phi_i_deg: p,
                })
            })
            .collect();
        let s = s.validate().unwrap();
        let r = run_checked(&format!("alpha {ax} x {ay}"), &s, 2);
        // Sensible: the measured anisotropy points the requested way.
        let (mx, my) = (r.surface.alpha_x_measured, r.surface.alpha_y_measured);
        assert!(
            (mx > 3.0 * my) == (ax > ay) && (my > 3.0 * mx) == (ay > ax),
            "alpha {ax} x {ay}: measured {mx} x {my}"
        );
    }
}

#[test]
fn results_do_not_depend_on_thread_count_in_hard_cases() {
    let grazing = common::scene(
        common::spec(0.3, 4096),
        common::effects(true, true, 32),
        &[89.9],
        20_000,
        (18, 36),
    );
    check_thread_independence("grazing 89.9°", &grazing);
    let rough = common::scene(
        common::spec(5.0, 2048),
        common::effects(true, true, 32),
        &[60.0],
        20_000,
        (18, 36),
    );
    check_thread_independence("alpha 5", &rough);
    let mut aniso = common::parts(
        SurfaceSpec {
            alpha_x: 1.0,
            alpha_y: 0.05,
            ..common::spec(1.0, 4096)
        },
        common::effects(false, true, 8),
        &[85.0],
        20_000,
        (18, 36),
    );
    aniso.beam.incident[0].phi_i_deg = 45.0;
    aniso.material.fresnel = gold();
    let aniso = aniso.validate().unwrap();
    check_thread_independence("anisotropic 20:1, unshadowed, gold", &aniso);
}

proptest! {
    #![proptest_config(config(12, INCIDENCE_SEED))]

    /// Random scenes over the whole accepted range of α, anisotropy up to 20, incidence up to
    /// 89.9°, every effect switch and Fresnel model.
    #[test]
    fn random_scenes_account_for_every_ray(
        log_alpha in (1e-4f64).ln()..(5.0f64).ln(),
        ratio in 1.0f64..20.0,
        x_rough in any::<bool>(),
        theta in prop::sample::select(EXTREME_THETA.to_vec()),
        phi in 0.0f64..360.0,
        shadowing in any::<bool>(),
        masking in any::<bool>(),
        bounces in 1u32..=32,
        fresnel in 0usize..3,
        points in 1000usize..3000,
        rays in 2000u64..6000,
        seed in 0u64..1_000_000,
    ) {
        let alpha = log_alpha.exp();
        let (ax, ay) = if x_rough { (alpha, alpha / ratio) } else { (alpha / ratio, alpha) };
        let mut s = common::parts(
            SurfaceSpec { alpha_x: ax, alpha_y: ay, ..common::spec(alpha, points) },
            common::effects(shadowing, masking, if masking { bounces } else { 1 }),
            &[theta],
            rays,
            (18, 36),
        );
        s.seed = seed;
        s.beam.incident[0].phi_i_deg = phi;
        s.material.fresnel = match fresnel {
            0 => Fresnel::None { reflectance: vec![1.0, 0.5, 0.0] },
            1 => Fresnel::Schlick { f0: vec![0.04, 0.5, 1.0] },
            _ => gold(),
        };
        let s = s.validate().unwrap();
        run_checked(&format!("{s:?}"), &s, 2);
    }
}
