//! Degenerate point sets (3, 4, 10 points, duplicates, collinear, slivers, lattices), traced
//! directly: the pipeline only makes random point sets.

use crate::checks::*;
use crate::common;
use glam::DVec3;
use microsurf::Error;
use microsurf::engine::gonio::{Gonio, direction};
use microsurf::engine::mesh::{Mesh, Triangulation2d, triangulate};
use microsurf::engine::rng;
use microsurf::engine::trace::{Grid, Outcome, brute};
use microsurf::scene::{Effects, Fresnel, Incident};
use microsurf::table::Binning;
use proptest::prelude::*;
use rand::RngExt;
use std::f64::consts::TAU;

/// Seed of the property test over random point sets.
const POINT_SETS_SEED: u64 = 0x5eed_0001;

/// Heights of a smooth periodic field of amplitude `amp` (plus a little per-point noise).
pub fn heights(points: &[[f64; 2]], amp: f64, seed: u64) -> Vec<f64> {
    let mut r = rng::stream(seed, rng::tag::TEST, &[points.len() as u64]);
    points
        .iter()
        .map(|p| {
            let (x, y) = (p[0] * TAU, p[1] * TAU);
            amp * (x.sin() * (2.0 * y).cos()
                + 0.5 * (x + y).cos()
                + 0.2 * (r.random::<f64>() - 0.5))
        })
        .collect()
}

/// The exact torus invariants of a plane triangulation: F = 2V, counter-clockwise triangles
/// whose projected areas add up to 1.
pub fn check_triangulation(what: &str, t: &Triangulation2d) {
    assert_eq!(t.triangles.len(), 2 * t.points.len(), "{what}: F = 2V");
    let mesh = Mesh::from_triangulation(t.clone(), &vec![0.0; t.points.len()]);
    let mut area = 0.0;
    for k in 0..mesh.triangles.len() {
        let z = mesh.cross(k).z;
        assert!(z > 0.0, "{what}: triangle {k} is not counter-clockwise");
        area += z / 2.0;
    }
    assert!((area - 1.0).abs() < 1e-9, "{what}: projected area {area}");
}

/// Effects, Fresnel and channel count of the direct traces.
pub fn direct_setups() -> Vec<(Effects, Fresnel, usize)> {
    vec![
        (
            common::effects(true, true, 32),
            Fresnel::None {
                reflectance: vec![1.0],
            },
            1,
        ),
        (common::effects(false, true, 16), gold(), 3),
        (
            common::effects(false, false, 1),
            Fresnel::Schlick { f0: vec![0.04] },
            1,
        ),
    ]
}

/// Shoots `rays` rays per incident direction at `mesh` with every setup and grid size, and
/// checks every tally.
pub fn trace_mesh(what: &str, mesh: &Mesh, thetas: &[f64], rays: u64) {
    let cells = [None, Some(1), Some(7)];
    for g in cells {
        let grid = match g {
            None => Grid::build(mesh),
            Some(g) => Grid::with_cells(mesh, g),
        };
        for (k, (effects, fresnel, channels)) in direct_setups().into_iter().enumerate() {
            let shadowing = effects.shadowing;
            let gonio = Gonio::new(
                mesh,
                &grid,
                effects,
                fresnel.clone(),
                channels,
                Binning::new(9, 36),
                5,
            );
            for (i, &theta) in thetas.iter().enumerate() {
                let inc = Incident {
                    theta_i_deg: theta,
                    phi_i_deg: 23.0 * i as f64,
                };
                let res = gonio.run_incident(i, inc, rays, &|_| {});
                let wi = direction(theta.to_radians(), inc.phi_i_deg.to_radians());
                let bound =
                    max_reflectance(&fresnel) * if shadowing { 1.0 } else { lit_weight(mesh, wi) };
                let w = format!("{what}, grid {g:?}, setup {k}, θi {theta}");
                check_tally(&w, &res.tally, rays, bound);
            }
        }
    }
}

/// Grid against brute force on beam and departure rays of a small mesh.
pub fn grid_matches_brute(what: &str, mesh: &Mesh, rays: usize) {
    let grid = Grid::build(mesh);
    let (_, zmax) = mesh.height_range();
    let mut r = rng::stream(9, rng::tag::TEST, &[mesh.vertices.len() as u64]);
    for i in 0..rays {
        let theta = r.random::<f64>() * 89.0f64.to_radians();
        let phi = r.random::<f64>() * TAU;
        let o = DVec3::new(r.random(), r.random(), zmax + 0.01);
        let d = -direction(theta, phi);
        let (a, _) = grid.closest(o, d, None);
        let (b, _) = brute::closest(mesh, o, d, None);
        let same = match (a, b) {
            (Outcome::Hit(x), Outcome::Hit(y)) => {
                x.facet == y.facet && (x.t - y.t).abs() <= 1e-12 * (1.0 + x.t.abs())
            }
            _ => a == b,
        };
        assert!(
            same,
            "{what}: ray {i} o {o:?} d {d:?}: grid {a:?} brute {b:?}"
        );
        assert!(
            !matches!(a, Outcome::Leaked),
            "{what}: ray {i} o {o:?} d {d:?} leaked"
        );
    }
}

/// Named degenerate point sets.
pub fn degenerate_point_sets() -> Vec<(&'static str, Vec<[f64; 2]>)> {
    let q = 1.0 / (1u64 << 26) as f64;
    let mut r = rng::stream(3, rng::tag::TEST, &[]);
    let random10: Vec<[f64; 2]> = (0..10).map(|_| [r.random(), r.random()]).collect();
    vec![
        ("three points", vec![[0.1, 0.2], [0.5, 0.7], [0.8, 0.3]]),
        (
            "four points",
            vec![[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]],
        ),
        ("ten random points", random10),
        ("all duplicates", vec![[0.3, 0.4]; 7]),
        (
            "duplicates after wrapping",
            vec![
                [0.0, 0.0],
                [1.0, 1.0],
                [-1.0, 2.0],
                [1.0 - 1e-12, 0.0],
                [0.5, 0.5],
            ],
        ),
        (
            "collinear along x",
            (0..10).map(|i| [i as f64 / 10.0, 0.5]).collect(),
        ),
        (
            "collinear on the diagonal",
            (0..10)
                .map(|i| [i as f64 / 10.0, i as f64 / 10.0])
                .collect(),
        ),
        (
            "collinear at slope 1/3",
            (0..12)
                .map(|i| [i as f64 / 12.0, (i as f64 / 36.0).fract()])
                .collect(),
        ),
        (
            "slivers: a zig-zag one quantum off a line",
            (0..16)
                .map(|i| [i as f64 / 16.0, 0.5 + q * (i % 2) as f64])
                .collect(),
        ),
        (
            "slivers: pairs one quantum apart",
            (0..6)
                .flat_map(|i| {
                    let x = 0.1 + i as f64 * 0.15;
                    [[x, 0.3], [x + q, 0.3 + q]]
                })
                .collect(),
        ),
        (
            "a 4 x 4 lattice (cocircular everywhere)",
            (0..16)
                .map(|i| [(i % 4) as f64 / 4.0, (i / 4) as f64 / 4.0])
                .collect(),
        ),
    ]
}

#[test]
pub fn degenerate_point_sets_triangulate_and_trace_without_leaks() {
    for (what, pts) in degenerate_point_sets() {
        let t = triangulate(&pts).unwrap_or_else(|e| panic!("{what}: {e}"));
        check_triangulation(what, &t);
        assert_eq!(t.points.len() + t.duplicates_merged, pts.len(), "{what}");
        for &amp in &[0.02, 0.3, 3.0] {
            let h = heights(&t.points, amp, 1);
            let mesh = Mesh::from_triangulation(t.clone(), &h);
            let w = format!("{what}, amplitude {amp}");
            grid_matches_brute(&w, &mesh, 300);
            // Heights of ±4 at 89.9° need walks beyond 64 tiles: see
            // `near_level_rays_are_traced_beyond_64_tiles`.
            let thetas: &[f64] = if amp > 1.0 {
                &[0.0, 45.0, 85.0]
            } else {
                &[0.0, 45.0, 85.0, 89.9]
            };
            trace_mesh(&w, &mesh, thetas, 1_200);
        }
    }
    // The all-duplicate set is one point: two flat triangles.
    let t = triangulate(&[[0.3, 0.4]; 7]).unwrap();
    assert_eq!(
        (t.points.len(), t.triangles.len(), t.duplicates_merged),
        (1, 2, 6)
    );
}

#[test]
fn degenerate_meshes_trace_the_same_on_any_thread_count() {
    // 30 000 rays (four chunks) at 85° and 89.9° on the three-point mesh and the 4 x 4
    // lattice, in pools of 1 and 3 threads: identical tallies and segment counts.
    for (what, pts) in degenerate_point_sets() {
        if what != "three points" && !what.starts_with("a 4 x 4") {
            continue;
        }
        let t = triangulate(&pts).unwrap();
        let h = heights(&t.points, 0.3, 1);
        let mesh = Mesh::from_triangulation(t, &h);
        let grid = Grid::build(&mesh);
        let (effects, fresnel, channels) = direct_setups().remove(1);
        let gonio = Gonio::new(
            &mesh,
            &grid,
            effects,
            fresnel,
            channels,
            Binning::new(9, 36),
            5,
        );
        let shoot = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                [85.0, 89.9]
                    .iter()
                    .enumerate()
                    .map(|(i, &theta)| {
                        let inc = Incident {
                            theta_i_deg: theta,
                            phi_i_deg: 10.0,
                        };
                        let r = gonio.run_incident(i, inc, 30_000, &|_| {});
                        (r.tally, r.segments)
                    })
                    .collect::<Vec<_>>()
            })
        };
        let (a, b) = (shoot(1), shoot(3));
        assert!(a == b, "{what}: 1 and 3 threads differ");
        for ((tally, _), theta) in a.iter().zip([85.0f64, 89.9]) {
            // Shadowing is off in this setup: every path carries the lit weight.
            let wi = direction(theta.to_radians(), 10f64.to_radians());
            check_tally(what, tally, 30_000, lit_weight(&mesh, wi));
        }
    }
}

#[test]
fn empty_and_non_finite_point_sets_are_errors() {
    for (what, pts) in [
        ("no points", vec![]),
        ("NaN", vec![[0.1, 0.2], [f64::NAN, 0.5]]),
        ("infinity", vec![[0.1, f64::INFINITY]]),
    ] {
        match triangulate(&pts) {
            Err(Error::Triangulation(m)) => assert!(!m.is_empty(), "{what}"),
            other => panic!("{what}: {other:?}"),
        }
    }
}

pub fn lattice_points() -> impl Strategy<Value = Vec<[f64; 2]>> {
    // Points on an 8 x 8 lattice (duplicates, collinear and cocircular sets are common), some
    // moved by a few quanta (slivers).
    let q = 1.0 / (1u64 << 26) as f64;
    prop::collection::vec((0u8..8, 0u8..8, -2i8..=2, -2i8..=2), 1..=12).prop_map(move |v| {
        v.into_iter()
            .map(|(i, j, di, dj)| {
                let jit = |d: i8| if d.abs() == 2 { 0.0 } else { d as f64 * q };
                [i as f64 / 8.0 + jit(di), j as f64 / 8.0 + jit(dj)]
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(config(24, POINT_SETS_SEED))]

    /// Random small lattice point sets with random heights: a valid torus or a clear error,
    /// and if valid, no leaks in any setup.
    #[test]
    fn random_degenerate_point_sets(
        pts in lattice_points(),
        amp in prop::sample::select(vec![0.01, 0.2, 2.0]),
        theta in 0.0f64..89.9,
        seed in 0u64..1000,
    ) {
        let t = match triangulate(&pts) {
            Ok(t) => t,
            Err(Error::Triangulation(m)) => {
                prop_assert!(!m.is_empty());
                return Ok(());
            }
            Err(e) => panic!("unexpected error {e}"),
        };
        check_triangulation(&format!("{pts:?}"), &t);
        let h = heights(&t.points, amp, seed);
        let mesh = Mesh::from_triangulation(t, &h);
        let what = format!("points {pts:?}, amplitude {amp}, seed {seed}");
        grid_matches_brute(&what, &mesh, 100);
        // Tall few-point meshes at grazing need walks beyond 64 tiles (a known leak, tested
        // on its own): keep them to 85°.
        let theta = if amp > 1.0 { theta.min(85.0) } else { theta };
        trace_mesh(&what, &mesh, &[theta], 1_000);
    }
}
