//! The periodic triangulation is a valid torus (F = 2V, E = 3V, every triangle once, all facet
//! normals up, total projected area 1) for every kind of point set.

use microsurf::engine::mesh::{Mesh, triangulate};
use microsurf::engine::surface::points::generate;
use microsurf::scene::Pattern;
use rand::RngExt;
use std::collections::HashSet;

/// Seed of the rough anisotropic field whose mesh is checked.
const FIELD_SEED: u64 = 8;

/// Independent re-check from the public output: Euler counts for a torus, one twin per directed
/// edge, counter-clockwise corners and unit total area.
fn assert_torus(points: &[[f64; 2]]) -> usize {
    let t = triangulate(points).expect("triangulation");
    let v = t.points.len();
    assert_eq!(t.triangles.len(), 2 * v, "F = 2V");
    let mut directed = HashSet::new();
    let mut area = 0.0;
    for (tri, sh) in t.triangles.iter().zip(&t.shifts) {
        let c: Vec<[f64; 2]> = (0..3)
            .map(|k| {
                let p = t.points[tri[k] as usize];
                [p[0] + sh[k][0] as f64, p[1] + sh[k][1] as f64]
            })
            .collect();
        let a2 =
            (c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0]);
        assert!(a2 > 0.0, "counter-clockwise");
        area += a2 / 2.0;
        for k in 0..3 {
            let k1 = (k + 1) % 3;
            let key = (tri[k], tri[k1], sh[k1][0] - sh[k][0], sh[k1][1] - sh[k][1]);
            assert!(directed.insert(key), "directed edge {key:?} twice");
        }
    }
    for &(a, b, dx, dy) in &directed {
        assert!(directed.contains(&(b, a, -dx, -dy)), "edge without twin");
    }
    assert_eq!(directed.len() / 2, 3 * v, "E = 3V");
    assert!((area - 1.0).abs() < 1e-9, "area {area}");
    // Canonical copies: every triangle's centroid lies in the tile, so no triangle is kept twice.
    let mut seen = HashSet::new();
    for (tri, sh) in t.triangles.iter().zip(&t.shifts) {
        let mut key: Vec<(u32, i8, i8)> = (0..3).map(|k| (tri[k], sh[k][0], sh[k][1])).collect();
        key.sort();
        assert!(seen.insert(key), "triangle twice");
    }
    v
}

#[test]
fn random_and_jittered_sets_are_tori() {
    for &n in &[50usize, 1000, 30_000] {
        assert_eq!(assert_torus(&generate(Pattern::Uniform, n, 1)), n);
        assert_eq!(assert_torus(&generate(Pattern::Jittered, n, 2)), n);
    }
}

#[test]
fn tiny_sets_are_tori() {
    for n in 1..=12 {
        for seed in 0..5 {
            assert_torus(&generate(Pattern::Uniform, n, seed));
        }
    }
}

#[test]
fn duplicate_heavy_sets_are_tori_with_duplicates_merged() {
    let mut r = microsurf::engine::rng::stream(3, microsurf::engine::rng::tag::TEST, &[0]);
    let base = generate(Pattern::Uniform, 200, 4);
    let pts: Vec<[f64; 2]> = (0..5000).map(|_| base[r.random_range(0..200)]).collect();
    let t = triangulate(&pts).unwrap();
    assert_eq!(t.points.len(), 200);
    assert_eq!(t.duplicates_merged, 4800);
    assert_eq!(assert_torus(&pts), 200);
    // Copies that differ by whole tiles are the same torus point.
    let shifted: Vec<[f64; 2]> = base
        .iter()
        .flat_map(|p| [*p, [p[0] + 1.0, p[1] - 2.0]])
        .collect();
    assert_eq!(assert_torus(&shifted), 200);
}

#[test]
fn all_duplicate_collinear_and_lattice_sets_are_tori() {
    assert_eq!(assert_torus(&vec![[0.3, 0.7]; 100]), 1);
    // Points on one horizontal, one vertical and one diagonal line.
    let row: Vec<[f64; 2]> = (0..37).map(|i| [i as f64 / 37.0, 0.5]).collect();
    assert_eq!(assert_torus(&row), 37);
    let col: Vec<[f64; 2]> = (0..20).map(|i| [0.25, i as f64 / 20.0]).collect();
    assert_eq!(assert_torus(&col), 20);
    let diag: Vec<[f64; 2]> = (0..16)
        .map(|i| [i as f64 / 16.0, i as f64 / 16.0])
        .collect();
    assert_eq!(assert_torus(&diag), 16);
    // A regular lattice: every cell's corners are cocircular.
    let grid: Vec<[f64; 2]> = (0..400)
        .map(|i| [(i % 20) as f64 / 20.0, (i / 20) as f64 / 20.0])
        .collect();
    assert_eq!(assert_torus(&grid), 400);
    // Slivers: two nearly coincident rows.
    let slivers: Vec<[f64; 2]> = (0..60)
        .map(|i| {
            [
                (i / 2) as f64 / 30.0 + 1e-7 * (i % 2) as f64,
                0.5 + 1e-7 * (i % 2) as f64,
            ]
        })
        .collect();
    assert_torus(&slivers);
}

#[test]
fn facet_normals_point_up_on_a_rough_surface() {
    let spec = microsurf::scene::SurfaceSpec {
        alpha_x: 2.0,
        alpha_y: 2.0,
        correlation_length: 0.1,
        points: 2000,
        pattern: Pattern::Jittered,
        realizations: 1,
        spectrum: microsurf::scene::Spectrum::Gaussian,
        orientation_deg: 0.0,
        heightmap: None,
    };
    let hf = microsurf::engine::surface::Heightfield::gaussian(&spec, FIELD_SEED).unwrap();
    let t = triangulate(&generate(Pattern::Jittered, 2000, 8)).unwrap();
    let h = hf.heights(&t.points);
    let mesh = Mesh::from_triangulation(t, &h);
    for i in 0..mesh.triangles.len() {
        assert!(mesh.normal(i).z > 0.0);
    }
}
