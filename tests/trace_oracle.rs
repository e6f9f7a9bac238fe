//! The grid tracer against the brute-force oracle, and watertightness at vertices and edges.

mod common;

use glam::DVec3;
use microsurf::gonio::{direction, path::End, path::PathContext, path::PathStats};
use microsurf::rng;
use microsurf::scene::Fresnel;
use microsurf::table::Binning;
use microsurf::trace::{FacetRef, Grid, Outcome, brute};
use rand::RngExt;

fn same(a: Outcome, b: Outcome) -> bool {
    match (a, b) {
        (Outcome::Hit(x), Outcome::Hit(y)) => {
            x.facet == y.facet && (x.t - y.t).abs() <= 1e-12 * (1.0 + x.t.abs())
        }
        _ => a == b,
    }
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
    let mesh = common::mesh(&common::spec(0.6, 4096), 5);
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
