//! Single rays aimed at vertices and edges (within rounding, and exactly at θ = 0) and paths
//! arriving tangentially at a facet, traced through the bounce loop.

use crate::common;
use crate::point_sets::{degenerate_point_sets, heights};
use glam::DVec3;
use microsurf::engine::gonio::direction;
use microsurf::engine::gonio::path::{End, PathContext, PathStats};
use microsurf::engine::mesh::{Mesh, triangulate};
use microsurf::engine::rng;
use microsurf::engine::trace::{FacetRef, Grid, Outcome};
use microsurf::scene::{Effects, Fresnel};
use microsurf::table::Binning;
use rand::RngExt;
use std::f64::consts::TAU;

/// Traces single rays with masking, 32 bounces, through the bounce loop.
pub struct Shooter<'a> {
    pub mesh: &'a Mesh,
    pub grid: Grid,
    pub normals: Vec<DVec3>,
    pub effects: Effects,
    pub fresnel: Fresnel,
}

#[derive(Debug, Default)]
pub struct Ends {
    pub escaped: u64,
    pub terminated: u64,
    pub leaked: u64,
    pub invalid: u64,
    /// The first bad ray, for a reproduction.
    pub first_bad: Option<String>,
}

impl<'a> Shooter<'a> {
    pub fn new(mesh: &'a Mesh) -> Self {
        Self {
            mesh,
            grid: Grid::build(mesh),
            normals: (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect(),
            effects: common::effects(true, true, 32),
            fresnel: Fresnel::None {
                reflectance: vec![1.0],
            },
        }
    }

    pub fn ctx(&self) -> PathContext<'_> {
        PathContext {
            grid: &self.grid,
            normals: &self.normals,
            effects: &self.effects,
            fresnel: &self.fresnel,
            binning: Binning::new(9, 36),
            facet: microsurf::engine::gonio::FacetModel::Mirror,
        }
    }

    pub fn record(ends: &mut Ends, end: End, describe: impl FnOnce() -> String) {
        match end {
            End::Escaped { .. } => ends.escaped += 1,
            End::Terminated => ends.terminated += 1,
            End::Leaked => ends.leaked += 1,
            End::Invalid => ends.invalid += 1,
        }
        if matches!(end, End::Leaked | End::Invalid) && ends.first_bad.is_none() {
            ends.first_bad = Some(format!("{end:?}: {}", describe()));
        }
    }

    /// A beam ray from `o` (x, y in [0, 1)) along `d` (downward), through all its bounces.
    pub fn beam(&self, ends: &mut Ends, o: DVec3, d: DVec3) {
        let (hit, _) = self.grid.closest(o, d, None);
        let end = match hit {
            Outcome::Hit(h) => {
                let mut w = [1.0];
                let mut st = PathStats::default();
                self.ctx()
                    .bounce_loop(h.p, d, h.facet, h.n, &mut w, &mut st)
            }
            Outcome::Escaped | Outcome::Leaked => End::Leaked,
        };
        Self::record(ends, end, || {
            format!("beam ray o {o:?} d {d:?} first {hit:?}")
        });
    }

    /// A path arriving at `p` on `facet` along `d`, through all its bounces.
    pub fn arrive(&self, ends: &mut Ends, p: DVec3, d: DVec3, facet: FacetRef) {
        let mut w = [1.0];
        let mut st = PathStats::default();
        let n = self.normals[facet.tri as usize];
        let end = self.ctx().bounce_loop(p, d, facet, n, &mut w, &mut st);
        Self::record(ends, end, || {
            format!("arrival at p {p:?} along d {d:?} on {facet:?}")
        });
    }

    /// The beam ray along −wi that passes through `target`, started above the surface.
    pub fn aim(&self, ends: &mut Ends, target: DVec3, wi: DVec3) {
        let (_, zmax) = self.mesh.height_range();
        let mut o = target + wi * ((zmax + 0.01 - target.z) / wi.z);
        let f = o.floor();
        o.x -= f.x;
        o.y -= f.y;
        self.beam(ends, o, -wi);
    }
}

pub fn assert_clean(what: &str, ends: &Ends, total: u64) {
    assert_eq!(
        ends.escaped + ends.terminated + ends.leaked + ends.invalid,
        total,
        "{what}: {ends:?}"
    );
    assert!(
        ends.leaked == 0 && ends.invalid == 0,
        "{what}: {} leaked, {} invalid of {total}; first: {}",
        ends.leaked,
        ends.invalid,
        ends.first_bad.as_deref().unwrap_or("-")
    );
}

/// Meshes for the single-ray cases: random Gaussian surfaces and two degenerate point sets,
/// each with the largest θ its rays are aimed from (beyond it, rays would need walks longer
/// than 64 tiles: see `near_level_rays_are_traced_beyond_64_tiles`).
pub fn single_ray_meshes() -> Vec<(String, Mesh, f64)> {
    let mut v: Vec<(String, Mesh, f64)> =
        [(0.05, 2048, 89.9), (0.6, 4096, 89.9), (3.0, 2048, 89.0)]
            .iter()
            .map(|&(a, n, max)| {
                let mesh = common::mesh(&common::spec(a, n), 5);
                (format!("alpha {a}, {n} points"), mesh, max)
            })
            .collect();
    for (what, pts) in degenerate_point_sets() {
        if what.starts_with("collinear at") || what.starts_with("slivers: a zig") {
            let t = triangulate(&pts).unwrap();
            let h = heights(&t.points, 0.3, 2);
            v.push((what.to_string(), Mesh::from_triangulation(t, &h), 89.0));
        }
    }
    v
}

/// A point of triangle `t`: a corner, a point of an edge or an interior point.
pub fn point_on(mesh: &Mesh, t: usize, kind: u32, r: &mut impl rand::Rng) -> DVec3 {
    let c = mesh.corners(t);
    let k = r.random_range(0..3);
    match kind {
        0 => c[k],
        1 => c[k] + (c[(k + 1) % 3] - c[k]) * r.random::<f64>(),
        _ => {
            let s = r.random::<f64>().sqrt();
            let v: f64 = r.random();
            c[0] * (1.0 - s) + c[1] * (s * (1.0 - v)) + c[2] * (s * v)
        }
    }
}

#[test]
fn rays_at_vertices_and_edges_up_to_grazing_never_leak() {
    // 40 000 rays per mesh (seed 4), half aimed at a vertex and half at a point of an edge
    // (within rounding), a fifth of them from the mesh's largest θ, through 32 bounces. (On
    // the collinear mesh one of them reflects off the highest vertex almost level and is lost
    // to the 64-tile limit: it is in `near_level_rays_are_traced_beyond_64_tiles`.)
    for (what, mesh, max_theta) in single_ray_meshes() {
        if what.starts_with("collinear") {
            continue;
        }
        let sh = Shooter::new(&mesh);
        let mut r = rng::stream(4, rng::tag::TEST, &[mesh.vertices.len() as u64]);
        let mut ends = Ends::default();
        let n = 40_000u64;
        for i in 0..n {
            let t = r.random_range(0..mesh.triangles.len());
            let target = point_on(&mesh, t, (i % 2) as u32, &mut r);
            let theta = if i % 5 == 0 {
                max_theta
            } else {
                r.random::<f64>() * max_theta
            };
            let wi = direction(theta.to_radians(), r.random::<f64>() * TAU);
            sh.aim(&mut ends, target, wi);
        }
        assert_clean(&format!("{what}: aimed at vertices and edges"), &ends, n);
    }
}

#[test]
fn vertical_rays_exactly_through_vertices_and_edge_points_never_leak() {
    // θi = 0: the ray's xy is exact, so it passes exactly through the vertex or the edge point
    // (edge points at k/8 of an edge are exact multiples of 2⁻²⁹).
    for (what, mesh, _) in single_ray_meshes() {
        let sh = Shooter::new(&mesh);
        let (_, zmax) = mesh.height_range();
        let mut ends = Ends::default();
        let mut n = 0;
        let down = DVec3::new(0.0, 0.0, -1.0);
        for t in 0..mesh.triangles.len().min(4000) {
            let c = mesh.corners(t);
            for k in 0..3 {
                for e in 0..8 {
                    let p = c[k] + (c[(k + 1) % 3] - c[k]) * (e as f64 / 8.0);
                    let mut o = DVec3::new(p.x, p.y, zmax + 0.01);
                    let f = o.floor();
                    o.x -= f.x;
                    o.y -= f.y;
                    sh.beam(&mut ends, o, down);
                    n += 1;
                }
            }
        }
        assert_clean(&format!("{what}: vertical rays"), &ends, n);
    }
}

/// An in-plane direction of facet `t`: unit, perpendicular to its normal, rising (z ≥ 0),
/// at angle β from the steepest ascent; `None` for a level facet.
pub fn in_plane(sh: &Shooter, t: usize, beta: f64) -> Option<DVec3> {
    let nrm = sh.normals[t];
    let up = DVec3::Z - nrm * nrm.z;
    if up.length() < 1e-9 {
        return None;
    }
    let u = up.normalize();
    let v = nrm.cross(u);
    Some((u * beta.cos() + v * beta.sin()).normalize())
}

#[test]
fn paths_arriving_tangentially_at_a_facet_never_leak() {
    // 20 000 paths per mesh (seed 6) that arrive at an interior point of a facet along a
    // direction in its plane (d·n = 0 to rounding), so that the reflection is d itself, up or
    // down the facet. Directions within 0.02 of level are left to
    // `near_level_rays_are_traced_beyond_64_tiles`.
    for (what, mesh, _) in single_ray_meshes() {
        let sh = Shooter::new(&mesh);
        let mut r = rng::stream(6, rng::tag::TEST, &[mesh.vertices.len() as u64]);
        let mut ends = Ends::default();
        let mut n = 0;
        for i in 0..20_000u64 {
            let t = r.random_range(0..mesh.triangles.len());
            let beta = (r.random::<f64>() - 0.5) * 0.999 * std::f64::consts::PI;
            let Some(w) = in_plane(&sh, t, beta) else {
                continue;
            };
            if w.z < 0.02 {
                continue;
            }
            let d = if i % 2 == 0 { -w } else { w };
            let mut p = point_on(&mesh, t, 2, &mut r);
            let f = p.floor();
            p.x -= f.x;
            p.y -= f.y;
            let facet = FacetRef {
                tri: t as u32,
                shift: [-f.x as i64, -f.y as i64],
            };
            sh.arrive(&mut ends, p, d, facet);
            n += 1;
        }
        assert!(n > 10_000, "{what}: only {n} arrivals");
        assert_clean(&format!("{what}: tangential arrivals"), &ends, n);
    }
}
