//! Grazing incidence: every accepted θi traces with no leaks at a bounded cost per ray (issue
//! #10, item 11).
//!
//! Before: θi = 89.999999° leaked 12 of 64 rays and θi = 89.9999999999° all 64 (α = 0.3, 4 096
//! points, φi = 0), at 0.1 to 0.3 s per ray. A beam along a lattice axis sees one height profile
//! repeated every tile and descends cot θi per tile toward its maximum: (R·tan θi) tiles for a
//! height range R, which the walk cut at 100 000 tiles and called a leak. θi is now at most
//! `MAX_THETA_I_DEG` = 89.99° (5 730·R tiles at most), and beam rays are never cut short.

mod common;

use common::microsurf;
use glam::DVec3;
use microsurf::engine::gonio::direction;
use microsurf::engine::mesh::{Mesh, triangulate};
use microsurf::engine::surface::{Heightfield, points};
use microsurf::engine::trace::grid::UNCAPPED_DESCENT;
use microsurf::engine::trace::{Grid, Outcome};
use microsurf::run::pipeline::{RunOptions, run};
use microsurf::scene::{Incident, MAX_THETA_I_DEG, Scene};

/// Seed of the very rough field of the grazing regression.
const FIELD_SEED: u64 = 4;

const SCENE: &str = "seed = 1\n[surface]\nalpha = 0.3\npoints = 4096\n[beam]\nrays = 64\n\
                     theta_i_deg = [THETA]\n[table]\ntheta_bins = 9\nphi_bins = 18\n";

#[test]
fn the_limit_is_the_tracers_uncapped_descent() {
    // Every beam ray of an accepted scene descends steeply enough not to be cut short.
    assert!(MAX_THETA_I_DEG.to_radians().cos() >= UNCAPPED_DESCENT);
}

#[test]
fn theta_i_beyond_the_grazing_limit_is_rejected_on_reading() {
    for theta in ["89.999999", "89.9999999999", "89.990001", "89.995"] {
        let text = SCENE.replace("THETA", theta);
        let e = Scene::from_toml_str(&text, "grazing.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("beam.theta_i_deg[0] = {theta}")) && e.contains("[0, 89.99]"),
            "{theta}: {e}"
        );
        let list = SCENE.replace(
            "theta_i_deg = [THETA]",
            &format!("incident = [{{ theta_i_deg = 30, phi_i_deg = 0 }}, {{ theta_i_deg = {theta}, phi_i_deg = 90 }}]"),
        );
        let e = Scene::from_toml_str(&list, "grazing.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("beam.incident[1].theta_i_deg = {theta}")) && e.contains("89.99"),
            "{theta}: {e}"
        );
    }
    for theta in ["89.99", "89.98999999", "0"] {
        Scene::from_toml_str(&SCENE.replace("THETA", theta), "ok.toml").unwrap();
    }
}

#[test]
fn the_command_line_refuses_the_reported_angle_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("grazing.toml");
    std::fs::write(&scene, SCENE.replace("THETA", "89.999999")).unwrap();
    let (code, _, err) = microsurf(
        &["run", scene.to_str().unwrap(), "--out", "out", "--no-plots"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("beam.theta_i_deg[0] = 89.999999"), "{err}");
    assert!(
        !dir.path().join("out").exists(),
        "an output directory was left"
    );
}

/// At the limit and just below it, along both lattice axes (the longest walks) and off them:
/// the reported surface (α = 0.3, 4 096 points) and a rough one (α = 3, correlation length
/// 0.1, 2 048 points: R ≈ 1.3, so a lattice-axis ray may walk 7 000 tiles). Every ray is
/// accounted for and none leaks.
#[test]
fn beams_at_and_just_below_the_limit_do_not_leak() {
    let thetas = [MAX_THETA_I_DEG, MAX_THETA_I_DEG.next_down(), 89.9899];
    for (alpha, l, points, rays) in [(0.3, 0.05, 4096, 256), (3.0, 0.1, 2048, 96)] {
        let text = SCENE
            .replace(
                "alpha = 0.3",
                &format!("alpha = {alpha}\ncorrelation_length = {l}"),
            )
            .replace("points = 4096", &format!("points = {points}"))
            .replace("rays = 64", &format!("rays = {rays}"))
            .replace("[THETA]", "89");
        let scene = Scene::from_toml_str(&text, "grazing.toml")
            .unwrap()
            .edit(|s| {
                s.beam.incident = thetas
                    .iter()
                    .flat_map(|&t| {
                        [0.0, 90.0, 37.0].map(|p| Incident {
                            theta_i_deg: t,
                            phi_i_deg: p,
                        })
                    })
                    .collect()
            })
            .unwrap();
        let t0 = std::time::Instant::now();
        let microsurf::RunOutput { report, mesh: _ } =
            run(&scene, &RunOptions { threads: Some(2) }).unwrap();
        let per_ray =
            t0.elapsed().as_secs_f64() / (rays as f64 * scene.beam().incident.len() as f64);
        for inc in &report.incidents {
            let c = inc.tally.counters;
            let what = format!("alpha {alpha}, {:?}", inc.incident);
            assert_eq!(c.launched, rays, "{what}: {c:?}");
            assert!(c.balanced(), "{what}: {c:?}");
            assert_eq!(c.leaked + c.invalid, 0, "{what}: {c:?}");
        }
        eprintln!("alpha {alpha}: {:.2} ms per ray", per_ray * 1e3);
    }
}

/// Beam rays at the limit along the lattice axes over a surface so tall (heights × 80) that
/// some walk further than the tracer allows a near-level ray (2·G cell steps per tile for
/// 100 000 tiles: 200 000 tiles along an axis of a grid without blocks, as here with G = 12):
/// each is walked to its hit (they used to be cut short and counted as leaked), and the hit
/// lies within the R·tan θ of horizontal travel that bounds the walk.
#[test]
fn beam_rays_are_walked_to_their_hit_however_far() {
    let spec = microsurf::scene::SurfaceSpec {
        alpha_x: 5.0,
        alpha_y: 5.0,
        correlation_length: 0.5,
        points: 256,
        pattern: microsurf::scene::Pattern::Jittered,
        realizations: 1,
        spectrum: microsurf::scene::Spectrum::Gaussian,
        orientation_deg: 0.0,
        heightmap: None,
    };
    let hf = Heightfield::gaussian(&spec, FIELD_SEED).unwrap();
    let t = triangulate(&points::generate(spec.pattern, spec.points, 4)).unwrap();
    let h: Vec<f64> = hf.heights(&t.points).iter().map(|h| 80.0 * h).collect();
    let mesh = Mesh::from_triangulation(t, &h);
    let grid = Grid::with_cells(&mesh, 12);
    let (zmin, zmax) = grid.height_range();
    let z_top = zmax + 1e-6 * (zmax - zmin);
    let theta = MAX_THETA_I_DEG.to_radians();
    let reach = (z_top - zmin) * theta.tan();
    assert!(
        reach > 4e5,
        "the surface is not tall enough: R·tan θ = {reach}"
    );
    let mut longest = 0.0f64;
    for (k, phi) in [0.0f64, 90.0].into_iter().enumerate() {
        let d = -direction(theta, phi.to_radians());
        for i in 0..16 {
            let (a, b) = ((i as f64 + 0.5) / 16.0, (k as f64 + 0.37) / 2.0);
            let (a, b) = if k == 0 { (b, a) } else { (a, b) };
            let o = DVec3::new(a, b, z_top);
            match grid.closest(o, d, None).0 {
                Outcome::Hit(h) => {
                    let travel = h.t * theta.sin();
                    assert!(
                        travel <= reach + 2.0,
                        "ray {i} φ {phi}: {travel} tiles > {reach}"
                    );
                    longest = longest.max(travel);
                }
                other => panic!("ray {i} φ {phi} from {o:?}: {other:?}"),
            }
        }
    }
    // Some ray must have walked past the old budget, or this test tests nothing.
    assert!(longest > 2.1e5, "longest walk {longest} tiles");
}
