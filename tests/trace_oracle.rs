//! The grid tracer against the brute-force oracle, and watertightness at vertices and edges.

mod common;

use glam::DVec3;
use microsurf::engine::gonio::{direction, path::End, path::PathContext, path::PathStats};
use microsurf::engine::mesh::Mesh;
use microsurf::engine::rng;
use microsurf::engine::trace::{FacetRef, Grid, Outcome, brute};
use microsurf::scene::{Fresnel, Pattern};
use microsurf::table::Binning;
use rand::RngExt;

/// Seed of the mesh whose vertices and shared edges are aimed at.
const VERTEX_MESH_SEED: u64 = 5;
/// Seed of the mesh the grid shortcuts are checked on.
const SHORTCUT_MESH_SEED: u64 = 7;

fn same(a: Outcome, b: Outcome) -> bool {
    match (a, b) {
        (Outcome::Hit(x), Outcome::Hit(y)) => {
            x.facet == y.facet && (x.t - y.t).abs() <= 1e-12 * (1.0 + x.t.abs())
        }
        _ => a == b,
    }
}

/// A ray leaving a uniformly drawn point of a random facet toward (θ, φ), mirrored to the
/// facet's front side, with its origin in the tile and the facet excluded.
fn leaving_facet(
    mesh: &Mesh,
    r: &mut impl rand::Rng,
    theta: f64,
    phi: f64,
) -> (DVec3, DVec3, Option<FacetRef>) {
    let t = r.random_range(0..mesh.triangles.len());
    let [a, b, c] = mesh.corners(t);
    let s = r.random::<f64>().sqrt();
    let v: f64 = r.random();
    let mut p = a * (1.0 - s) + b * (s * (1.0 - v)) + c * (s * v);
    let n = mesh.normal(t);
    let mut d = direction(theta, phi);
    if d.dot(n) < 0.0 {
        d = d - 2.0 * d.dot(n) * n;
    }
    let f = p.floor();
    p.x -= f.x;
    p.y -= f.y;
    let ex = FacetRef {
        tri: t as u32,
        shift: [-f.x as i64, -f.y as i64],
    };
    (p, d, Some(ex))
}

#[test]
fn grid_matches_brute_force_on_beam_and_bounce_rays() {
    for &(alpha, n, g) in &[
        (0.5, 800usize, None),
        (1.5, 500, Some(7)),
        (0.05, 300, Some(40)),
    ] {
        let mesh = common::mesh(&common::spec(alpha, n), 3);
        let grid = match g {
            Some(g) => Grid::with_cells(&mesh, g),
            None => Grid::build(&mesh),
        };
        let (zmin, zmax) = mesh.height_range();
        let mut r = rng::stream(1, rng::tag::TEST, &[n as u64]);
        let mut hits = 0;
        for i in 0..1500 {
            let theta = r.random::<f64>() * 1.55;
            let phi = r.random::<f64>() * std::f64::consts::TAU;
            let (o, d, ex) = if i % 2 == 0 {
                // Beam ray from above.
                let o = DVec3::new(r.random(), r.random(), zmax + 0.01);
                (o, -direction(theta, phi), None)
            } else {
                // Leaving a facet, upward on its front side.
                leaving_facet(&mesh, &mut r, theta, phi)
            };
            let (a, _) = grid.closest(o, d, ex);
            let (b, _) = brute::closest(&mesh, o, d, ex);
            assert!(
                same(a, b),
                "alpha {alpha} ray {i}: grid {a:?} brute {b:?} (z range {zmin}..{zmax})"
            );
            if let Outcome::Hit(h) = a {
                // The hit carries its facet's normal, bit for bit the mesh's.
                assert_eq!(h.n, mesh.normal(h.facet.tri as usize), "normal on ray {i}");
                hits += 1;
            }
            assert!(!matches!(a, Outcome::Leaked), "leak on ray {i}");
        }
        assert!(hits > 750, "too few hits to be a test: {hits}");
    }
}

#[test]
fn rays_at_vertices_and_shared_edges_never_leak() {
    // 10⁶ rays, each aimed exactly at a vertex or at a point of a shared edge, traced through
    // up to 32 bounces with masking.
    let mesh = common::mesh(&common::spec(0.6, 4096), VERTEX_MESH_SEED);
    let grid = Grid::build(&mesh);
    let normals: Vec<DVec3> = (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect();
    let effects = common::effects(true, true, 32);
    let fresnel = Fresnel::None {
        reflectance: vec![1.0],
    };
    let ctx = PathContext {
        grid: &grid,
        normals: &normals,
        effects: &effects,
        fresnel: &fresnel,
        binning: Binning::new(9, 36),
        facet: microsurf::engine::gonio::FacetModel::Mirror,
    };
    let (_, zmax) = mesh.height_range();
    let mut r = rng::stream(2, rng::tag::TEST, &[]);
    let (mut leaked, mut invalid, mut escaped) = (0, 0, 0);
    let mut st = PathStats::default();
    for i in 0..1_000_000u32 {
        let t = r.random_range(0..mesh.triangles.len());
        let c = mesh.corners(t);
        let k = r.random_range(0..3);
        let target = if i % 2 == 0 {
            c[k]
        } else {
            let s: f64 = r.random();
            c[k] + (c[(k + 1) % 3] - c[k]) * s
        };
        let theta = r.random::<f64>() * 89f64.to_radians();
        let wi = direction(theta, r.random::<f64>() * std::f64::consts::TAU);
        let mut o = target + wi * ((zmax + 0.01 - target.z) / wi.z);
        let f = o.floor();
        o.x -= f.x;
        o.y -= f.y;
        let (hit, _) = grid.closest(o, -wi, None);
        let end = match hit {
            Outcome::Hit(h) => {
                let mut w = [1.0];
                ctx.bounce_loop(h.p, -wi, h.facet, h.n, &mut w, &mut st)
            }
            _ => End::Leaked,
        };
        match end {
            End::Leaked => leaked += 1,
            End::Invalid => invalid += 1,
            End::Escaped { .. } => escaped += 1,
            End::Terminated => {}
        }
    }
    assert_eq!(leaked, 0, "leaked rays");
    assert_eq!(invalid, 0, "invalid rays");
    assert!(escaped > 990_000, "escaped {escaped}");
}

/// The grid's shortcuts (blocks passed over in one step, rays rising clear of the highest
/// nearby block and of the highest vertex stopped early) against a grid without blocks, on a
/// mesh with enough blocks for the shortcuts to act: beam rays, upward rays leaving facets
/// (mostly beyond 70°), and free rays rising at 0.5° to 5° just below the highest vertex.
/// Seed 7.
#[test]
fn grid_shortcuts_match_a_grid_without_blocks() {
    let mut spec = common::spec(0.4, 60_000);
    spec.correlation_length = 0.02;
    let mesh = common::mesh(&spec, SHORTCUT_MESH_SEED);
    let fine = Grid::build(&mesh);
    let g = fine.cells_per_axis();
    assert!(g >= 40 * 8, "too few blocks: {g}");
    // One more cell per side: not a multiple of the block size, so no blocks.
    let coarse = Grid::with_cells(&mesh, g + 1);
    let (_, zmax) = mesh.height_range();
    let mut r = rng::stream(7, rng::tag::TEST, &[]);
    let (mut hits, mut escapes) = (0, 0);
    for i in 0..12_000 {
        // Mostly shallow: a ray low over the surface is the one a wrong shortcut lets escape.
        let theta = if i % 4 == 0 {
            r.random::<f64>() * 70.0
        } else {
            70.0 + 18.0 * r.random::<f64>()
        };
        let theta = theta.to_radians();
        let phi = r.random::<f64>() * std::f64::consts::TAU;
        let (o, d, ex) = if i % 3 == 0 {
            let o = DVec3::new(r.random(), r.random(), zmax + 1e-3);
            (o, -direction(theta, phi), None)
        } else if i % 3 == 1 {
            // Free rays just below the highest vertex, rising at 0.5° to 5°: the ones the
            // early stop decides for, and a wrong stop lets escape past a distant peak.
            let h = zmax - 0.01 * r.random::<f64>();
            let o = DVec3::new(r.random(), r.random(), h);
            let elev = (0.5 + 4.5 * r.random::<f64>()).to_radians();
            (o, direction(std::f64::consts::FRAC_PI_2 - elev, phi), None)
        } else {
            leaving_facet(&mesh, &mut r, theta, phi)
        };
        let (a, _) = fine.closest(o, d, ex);
        let (b, _) = coarse.closest(o, d, ex);
        assert!(same(a, b), "ray {i}: grid {a:?} coarse grid {b:?}");
        hits += matches!(a, Outcome::Hit(_)) as usize;
        escapes += matches!(a, Outcome::Escaped) as usize;
    }
    assert!(
        hits > 1000 && escapes > 1000,
        "hits {hits}, escapes {escapes}"
    );
}

/// The early stop of rising rays, where it decides: low terrain with one tall peak, and rays at
/// 0.05 to 0.45 from the peak aimed at its flank from just above the terrain, or at its summit
/// nearly level from just below the highest vertex. Seed 11. Every ray must hit the
/// peak (or terrain before it), never escape: a stop that trusted a wider neighbourhood than
/// it checked would let the far ones out. The no-blocks grid gives the same outcomes.
#[test]
fn rising_rays_are_not_stopped_short_of_a_distant_peak() {
    let pts = microsurf::engine::surface::points::generate(Pattern::Jittered, 60_000, 3);
    let t = microsurf::engine::mesh::triangulate(&pts).unwrap();
    let (px, py) = (0.5, 0.5);
    let height = |x: f64, y: f64| {
        let r2 = (x - px).powi(2) + (y - py).powi(2);
        0.001 * (std::f64::consts::TAU * 7.0 * x).sin() * (std::f64::consts::TAU * 5.0 * y).cos()
            + 0.08 * (-r2 / (0.04f64 * 0.04)).exp()
    };
    let h: Vec<f64> = t.points.iter().map(|p| height(p[0], p[1])).collect();
    let mesh = microsurf::engine::mesh::Mesh::from_triangulation(t, &h);
    let grid = Grid::build(&mesh);
    let plain = Grid::with_cells(&mesh, grid.cells_per_axis() + 1);
    let mut r = rng::stream(11, rng::tag::TEST, &[]);
    let (_, zmax) = mesh.height_range();
    let top = *mesh
        .vertices
        .iter()
        .max_by(|a, b| a.z.total_cmp(&b.z))
        .unwrap();
    for i in 0..6000 {
        let dist = 0.05 + 0.4 * r.random::<f64>();
        let ang = r.random::<f64>() * std::f64::consts::TAU;
        let (cx, cy) = if i % 2 == 0 { (px, py) } else { (top.x, top.y) };
        let (x, y) = (cx + dist * ang.cos(), cy + dist * ang.sin());
        let (z0, target) = if i % 2 == 0 {
            // From just above the terrain into the flank: 0.03 from the peak's axis, at 0.3 to
            // 0.7 of its height there.
            let z0 = height(x, y) + 0.0005;
            let zt = (0.3 + 0.4 * r.random::<f64>()) * height(px + 0.03, py);
            (
                z0,
                DVec3::new(px + 0.03 * ang.cos(), py + 0.03 * ang.sin(), zt),
            )
        } else {
            // Nearly level, just below the summit, aimed under the highest vertex a tenth of
            // the way up from the start: the ray meets the summit while still below the
            // highest vertex, up to twice as far away as the stop's neighbourhood reaches.
            let delta = 0.0005 + 0.0035 * r.random::<f64>();
            (zmax - delta, DVec3::new(top.x, top.y, zmax - 0.1 * delta))
        };
        let o = DVec3::new(x.rem_euclid(1.0), y.rem_euclid(1.0), z0);
        let d = (target - DVec3::new(x, y, z0)).normalize();
        let (a, _) = grid.closest(o, d, None);
        let (b, _) = plain.closest(o, d, None);
        assert!(
            matches!(a, Outcome::Hit(_)),
            "ray {i} from {dist:.3} away: {a:?}, plain {b:?}, o {o:?} d {d:?}"
        );
        assert!(same(a, b), "ray {i}: grid {a:?} plain grid {b:?}");
    }
}
