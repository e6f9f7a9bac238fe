//! Brute-force oracle: every triangle at every translation the ray can reach.

use super::{Best, FacetRef, Outcome, WoopRay};
use crate::mesh::Mesh;
use glam::DVec3;

/// Nearest acceptable crossing of `o + t d` (t from −T_TOL) with the periodic mesh, testing
/// every triangle copy whose translation lies within the ray's xy extent between the heights
/// `zmin` and `zmax` (plus one tile on each side). Meant for small meshes in tests.
/// Returns the outcome and whether an edge skip happened.
pub fn closest(mesh: &Mesh, o: DVec3, d: DVec3, exclude: Option<FacetRef>) -> (Outcome, bool) {
    super::trace_with(o, d, exclude, |o, ex| walk(mesh, o, d, ex))
}

fn walk(mesh: &Mesh, o: DVec3, d: DVec3, exclude: Option<FacetRef>) -> Best {
    let (zmin, zmax) = mesh.height_range();
    // Parameter range in which the ray is inside the slab [zmin, zmax].
    let (t0, t1) = if d.z.abs() < 1e-300 {
        (0.0, 4.0)
    } else {
        let ta = (zmin - o.z) / d.z;
        let tb = (zmax - o.z) / d.z;
        (ta.min(tb).max(0.0), ta.max(tb).max(0.0))
    };
    let t1 = t1.min(1000.0);
    let (p0, p1) = (o + d * t0, o + d * t1);
    let lo = p0.min(p1).floor();
    let hi = p0.max(p1).floor();
    let ray = WoopRay::new(o, d);
    let mut best = Best::default();
    for ty in (lo.y as i64 - 2)..=(hi.y as i64 + 1) {
        for tx in (lo.x as i64 - 2)..=(hi.x as i64 + 1) {
            let off = DVec3::new(tx as f64, ty as f64, 0.0);
            for t in 0..mesh.triangles.len() {
                let [a, b, c] = mesh.corners(t);
                let facet = FacetRef {
                    tri: t as u32,
                    shift: [tx, ty],
                };
                best.consider(&ray, facet, a + off, b + off, c + off, exclude);
            }
        }
    }
    best
}
