//! Regression tests for simulator bugs the hard cases found (far grazing walks, rays along the
//! surface, Fresnel at grazing, absurd scene values), each with the case and its reproduction.

use crate::checks::*;
use crate::common;
use crate::fresnel_grazing::grazing_cosines;
use crate::point_sets::heights;
use crate::scene_values::BASE;
use crate::single_rays::{Ends, Shooter, in_plane, point_on, single_ray_meshes};
use glam::DVec3;
use microsurf::engine::mesh::{Mesh, triangulate};
use microsurf::engine::rng;
use microsurf::engine::trace::{FacetRef, Grid, Outcome};
use microsurf::fresnel;
use microsurf::scene::{Fresnel, Scene};
use rand::RngExt;

/// Seed of the meshes the fixed bugs were reproduced on.
const REPRO_MESH_SEED: u64 = 5;

#[test]
fn axis_aligned_grazing_beam_on_a_rough_surface_does_not_leak() {
    // Reproduction (also from the command line): seed 7, alpha 3, correlation_length 0.1,
    // 4096 jittered points, theta_i_deg = 89.9, phi_i_deg = 0, 20 000 rays: 10 360 leaked
    // (as the third of θi = 89°, 89.5°, 89.9°: α = 2: 1 331, α = 3: 10 462, α = 5: 17 503;
    // none at 89° or 89.5°, and none at φi = 37°). Along φi = 0 the beam sees only one
    // height profile, repeated every tile, and must descend from above the highest vertex to
    // that profile's maximum at a slope of cot 89.9° = 0.0017: more than 64 tiles.
    let s = common::scene(
        common::spec(3.0, 4096),
        common::effects(true, true, 32),
        &[89.9],
        20_000,
        (9, 36),
    );
    run_checked("alpha 3, θi 89.9°, φi 0", &s, 2);
}

#[test]
fn near_level_rays_are_traced_beyond_64_tiles() {
    let mut failures = Vec::new();
    // A beam ray at θ = 89.9° on an α = 3 mesh: its first crossing, a front face at
    // translation (−99, 34), is at t = 104.805 (the brute-force oracle agrees).
    let mesh = common::mesh(&common::spec(3.0, 2048), REPRO_MESH_SEED);
    let grid = Grid::build(&mesh);
    let o = DVec3::new(0.6231576542870698, 0.9507334779962804, 0.4052016780502188);
    let d = DVec3::new(
        -0.9482935208625568,
        0.3173899055089667,
        -0.0017453283658982615,
    );
    let (out, _) = grid.closest(o, d, None);
    if !matches!(out, Outcome::Hit(h) if h.facet.shift == [-99, 34] && (h.t - 104.805316).abs() < 1e-5)
    {
        failures.push(format!(
            "alpha 3 mesh, o {o:?} d {d:?}: {out:?}, want a hit at translation (-99, 34), t = 104.805"
        ));
    }
    let (brute, _) = microsurf::engine::trace::brute::closest(&mesh, o, d, None);
    if !matches!((out, brute), (Outcome::Hit(a), Outcome::Hit(b)) if a.facet == b.facet) {
        failures.push(format!(
            "alpha 3 mesh: grid {out:?} but brute force {brute:?}"
        ));
    }
    // The same through the bounce loop: a path arriving in the plane of a sliver facet at
    // 0.04° below level, whose next crossing is at t = 227.
    let q = 1.0 / (1u64 << 26) as f64;
    let pts: Vec<[f64; 2]> = (0..16)
        .map(|i| [i as f64 / 16.0, 0.5 + q * (i % 2) as f64])
        .collect();
    let t = triangulate(&pts).unwrap();
    let h = heights(&t.points, 0.3, 2);
    let mesh = Mesh::from_triangulation(t, &h);
    let sh = Shooter::new(&mesh);
    let mut ends = Ends::default();
    sh.arrive(
        &mut ends,
        DVec3::new(0.3014417273961182, 0.19750527686213476, 0.32449814842978164),
        DVec3::new(
            -0.003540888180986839,
            -0.9999935140749517,
            -0.0006587252229731807,
        ),
        FacetRef {
            tri: 11,
            shift: [0, 0],
        },
    );
    if let Some(bad) = ends.first_bad {
        failures.push(format!("sliver mesh, near-level tangential arrival: {bad}"));
    }
    // And after a bounce: on the collinear mesh (12 points at slope 1/3, heights as in
    // `single_ray_meshes`) this beam ray hits the highest vertex, (0.75, 0.25), and reflects
    // 0.018° below level; its next crossing (the front of triangle 3 at translation
    // (48, 95)) is at t = 106.47.
    let (_, mesh, _) = single_ray_meshes()
        .into_iter()
        .find(|m| m.0.starts_with("collinear"))
        .unwrap();
    let sh = Shooter::new(&mesh);
    let mut ends = Ends::default();
    sh.beam(
        &mut ends,
        DVec3::new(0.7347834457422271, 0.23188240519821587, 0.4482184399525579),
        DVec3::new(0.5923974804017378, 0.7053382342480079, -0.3893111872545856),
    );
    if let Some(bad) = ends.first_bad {
        failures.push(format!(
            "collinear mesh, reflection off the top vertex: {bad}"
        ));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn beam_rays_along_edges_never_leak() {
    tangent_or_along_edges(&["along an edge"]);
}

#[test]
fn beam_rays_tangent_to_facets_never_leak() {
    tangent_or_along_edges(&["tangent to a facet"]);
}

/// Fewest rays of each kind [`tangent_or_along_edges`] must build on each mesh.
const MIN_BUILT: u64 = 5000;

/// Beam rays built to lie exactly in a facet's plane, or along an edge: none may leak.
fn tangent_or_along_edges(kinds: &[&str]) {
    let mut failures = Vec::new();
    // Minimal reproduction: the α = 0.6 mesh of 4096 points (seed 5); this beam ray runs down
    // an edge from its upper to its lower vertex, where it crosses a facet of that vertex
    // from behind (d·n = +0.026) at t = 0.26795 and is declared leaked; sampled every 1e-5,
    // it is never below the surface before it enters through a front face at t = 0.28080.
    let mesh = common::mesh(&common::spec(0.6, 4096), REPRO_MESH_SEED);
    let sh = Shooter::new(&mesh);
    let o = DVec3::new(0.5938311486905624, 0.5132181815378579, 0.08871865720162375);
    let d = DVec3::new(-0.594445785654394, 0.7026097149731922, -0.3911186473987397);
    let (out, _) = sh.grid.closest(o, d, None);
    // It touches the surface at the edge's lower vertex (t = 0.2673) and enters a front face at
    // t = 0.2808: either is a hit; it must not be a leak.
    if !matches!(out, Outcome::Hit(h) if (0.2672..0.2809).contains(&h.t)) {
        failures.push(format!(
            "o {o:?} d {d:?}: {out:?}, want a hit at the lower vertex or at t = 0.2808"
        ));
    }
    // And in bulk (seed 6): 20 000 tries per mesh of a beam ray tangent to a random facet's
    // plane (rising at least 0.02) through a corner, an edge point or an interior point, and
    // of a beam ray along a rising edge (at least 0.02) through both its ends. Found: 7, 58,
    // 62, 264, 397 leaks of ~20 000 tangent rays and 285, 152, 251, 1130, 398 of ~12 000 to
    // 20 000 along-edge rays on the α = 0.05, 0.6, 3, collinear and sliver meshes.
    for (what, mesh, _) in single_ray_meshes() {
        let sh = Shooter::new(&mesh);
        let mut r = rng::stream(6, rng::tag::TEST, &[mesh.vertices.len() as u64]);
        let (mut tangent, mut along) = (Ends::default(), Ends::default());
        for i in 0..20_000u64 {
            let t = r.random_range(0..mesh.triangles.len());
            let beta = (r.random::<f64>() - 0.5) * 0.999 * std::f64::consts::PI;
            if let Some(wi) = in_plane(&sh, t, beta).filter(|w| w.z > 0.02) {
                sh.aim(&mut tangent, point_on(&mesh, t, (i % 3) as u32, &mut r), wi);
            }
            let c = mesh.corners(t);
            let k = r.random_range(0..3);
            let (a, b) = (c[k], c[(k + 1) % 3]);
            let (hi, lo) = if a.z > b.z { (a, b) } else { (b, a) };
            let edge = (hi - lo).normalize();
            if edge.z > 0.02 {
                sh.aim(&mut along, lo, edge);
            }
        }
        for (kind, e) in [("tangent to a facet", &tangent), ("along an edge", &along)] {
            if !kinds.contains(&kind) {
                continue;
            }
            let n = e.escaped + e.terminated + e.leaked + e.invalid;
            // The test means something only if it built the rays it is about: of 20 000 tries
            // per mesh, 11 671 to 20 000 qualify (the fewest on the smoothest mesh, α = 0.05,
            // which has the fewest steep edges); a generator that silently builds none fails.
            if n < MIN_BUILT {
                failures.push(format!(
                    "{what}: beam {kind}: only {n} rays were built, fewer than {MIN_BUILT}"
                ));
            }
            // An exactly tangent ray may graze several facets in a row; each graze relaunches
            // it (up to 64 times), and none may leak.
            if e.invalid > 0 || e.leaked > 0 {
                failures.push(format!(
                    "{what}: beam {kind}: {} leaked, {} invalid of {n}; first: {}",
                    e.leaked,
                    e.invalid,
                    e.first_bad.as_deref().unwrap_or("-")
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn conductor_fresnel_never_exceeds_one() {
    // Reproduction: conductor(6.6e-8, 0.5, 0.0) = 1.0000000000000004 (n = 0.5, k = 0 is
    // accepted by the scene rules: n > 0, k >= 0).
    for (eta, k) in [(0.5, 0.0), (0.9, 0.0), (0.2, 0.0)] {
        for c in grazing_cosines()
            .into_iter()
            .chain((0..=2000).map(|i| i as f64 / 2000.0))
        {
            let f = fresnel::conductor(c, eta, k);
            assert!(f <= 1.0, "conductor({c:e}, {eta}, {k}) = {f:e}");
        }
    }
}

#[test]
fn conductor_fresnel_is_finite_at_exact_grazing_for_a_matched_index() {
    let f = fresnel::conductor(0.0, 1.0, 0.0);
    assert!(f.is_finite() && (0.0..=1.0).contains(&f), "F = {f}");
}

#[test]
fn conductor_indices_that_break_the_fresnel_formula_are_rejected() {
    // Reproduction: BASE with material `channels = ["r"]`, `fresnel = "conductor"`,
    // `eta = 1e-300`, `k = 0`: accepted, and `microsurf run` counts 2000 of 2000 rays invalid
    // (fresnel::conductor(0.5, 1e-300, 0) = NaN; also (0.5, 1e300, 0) and (0.5, 1, 1e300)).
    for (eta, k) in [("1e-300", "0"), ("1e300", "1e300"), ("1", "1e300")] {
        let text = BASE.replacen(
            "channels = [\"r\", \"g\", \"b\"]",
            &format!("channels = [\"r\"]\nfresnel = \"conductor\"\neta = {eta}\nk = {k}"),
            1,
        );
        if let Ok(s) = Scene::from_toml_str(&text, "absurd.toml") {
            let Fresnel::Conductor { eta, k, .. } = &s.material().fresnel else {
                unreachable!()
            };
            let f = fresnel::conductor(0.5, eta[0], k[0]);
            panic!("accepted eta = {eta:?}, k = {k:?}, for which F(0.5) = {f}");
        }
    }
}

#[test]
fn absurd_anisotropy_is_rejected_before_the_surface_is_built() {
    // Only parsed here: running it would hang or exhaust memory. (αx/αy = 1e4 runs in 50 ms
    // with 2 700 modes; the mode count grows as √(αx/αy).)
    let text = BASE.replacen("alpha = 0.3", "alpha_x = 5\nalpha_y = 1e-300", 1);
    if let Ok(s) = Scene::from_toml_str(&text, "absurd.toml") {
        panic!(
            "accepted alpha_x = {}, alpha_y = {} (ratio {:e})",
            s.surface().alpha_x,
            s.surface().alpha_y,
            s.surface().alpha_x / s.surface().alpha_y
        );
    }
}
