//! Watertight ray/triangle intersection (Woop, Benthin, Wald 2013, JCGT 2(1)).
//!
//! The ray is transformed so that it runs along +z (permute so |d| is largest in z, then shear),
//! and the three 2D edge functions of the sheared triangle are evaluated. A hit needs all three
//! of one sign; an edge function that is exactly 0 counts as inside, so a ray through a shared
//! edge or vertex hits at least one of the triangles that share it, and adjacent triangles
//! evaluate the shared edge from identical vertex values with identical arithmetic. (The paper's
//! double-precision recomputation of zero edge functions has no higher precision to go to here:
//! everything is already f64, and treating 0 as inside keeps the test watertight; the tracer
//! then takes the nearer of two hits deterministically.)

use glam::DVec3;

/// A ray prepared for the Woop test: permutation and shear constants.
#[derive(Debug, Clone, Copy)]
pub struct WoopRay {
    /// Origin of the ray (torus units, in the frame the triangle corners are given in).
    pub o: DVec3,
    /// Direction of the ray as given: not necessarily unit, so t is in units of |d|.
    pub d: DVec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f64,
    sy: f64,
    sz: f64,
}

impl WoopRay {
    /// Prepares `o + t d`. `d` need not be normalised but must be non-zero and finite.
    pub fn new(o: DVec3, d: DVec3) -> Self {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Self {
            o,
            d,
            kx,
            ky,
            kz,
            sx: d[kx] / d[kz],
            sy: d[ky] / d[kz],
            sz: 1.0 / d[kz],
        }
    }

    /// Ray parameter of the hit on triangle (a, b, c), or None. Hits behind the origin are
    /// returned too (t may be negative): the caller decides what to accept.
    #[inline(always)]
    pub fn intersect(&self, a: DVec3, b: DVec3, c: DVec3) -> Option<f64> {
        self.intersect_full(a, b, c).map(|h| h.t)
    }

    /// The axis permutation (kx, ky, kz): the ray runs along +kz after the shear.
    #[inline]
    pub fn axes(&self) -> (usize, usize, usize) {
        (self.kx, self.ky, self.kz)
    }

    /// Like [`WoopRay::intersect`], with the edge functions of the hit.
    #[inline(always)]
    pub fn intersect_full(&self, a: DVec3, b: DVec3, c: DVec3) -> Option<WoopHit> {
        match self.axes() {
            (1, 2, 0) => self.intersect_axes::<1, 2, 0>(a, b, c),
            (2, 1, 0) => self.intersect_axes::<2, 1, 0>(a, b, c),
            (2, 0, 1) => self.intersect_axes::<2, 0, 1>(a, b, c),
            (0, 2, 1) => self.intersect_axes::<0, 2, 1>(a, b, c),
            (0, 1, 2) => self.intersect_axes::<0, 1, 2>(a, b, c),
            _ => self.intersect_axes::<1, 0, 2>(a, b, c),
        }
    }

    /// [`WoopRay::intersect_full`] with the permutation fixed at compile time, so that the
    /// component selection costs nothing; `(KX, KY, KZ)` must equal [`WoopRay::axes`]. The
    /// tracer dispatches on the permutation once per ray and runs its whole walk with it.
    #[inline(always)]
    pub fn intersect_axes<const KX: usize, const KY: usize, const KZ: usize>(
        &self,
        a: DVec3,
        b: DVec3,
        c: DVec3,
    ) -> Option<WoopHit> {
        debug_assert_eq!((KX, KY, KZ), self.axes());
        let a = a - self.o;
        let b = b - self.o;
        let c = c - self.o;
        let ax = a[KX] - self.sx * a[KZ];
        let ay = a[KY] - self.sy * a[KZ];
        let bx = b[KX] - self.sx * b[KZ];
        let by = b[KY] - self.sy * b[KZ];
        let cx = c[KX] - self.sx * c[KZ];
        let cy = c[KY] - self.sy * c[KZ];
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let az = self.sz * a[KZ];
        let bz = self.sz * b[KZ];
        let cz = self.sz * c[KZ];
        Some(WoopHit {
            t: (u * az + v * bz + w * cz) / det,
            u,
            v,
            w,
        })
    }
}

/// A hit with its three (unnormalised) edge functions: their ratios are barycentric
/// coordinates, and one of them near zero means the ray passes through an edge or vertex.
#[derive(Debug, Clone, Copy)]
pub struct WoopHit {
    /// Ray parameter of the hit: the point is o + t d (may be negative, behind the origin).
    pub t: f64,
    /// Edge function of edge (b, c): the unnormalised barycentric weight of corner a.
    pub u: f64,
    /// Edge function of edge (c, a): the unnormalised barycentric weight of corner b.
    pub v: f64,
    /// Edge function of edge (a, b): the unnormalised barycentric weight of corner c. The
    /// point is (u a + v b + w c)/(u + v + w).
    pub w: f64,
}

impl WoopHit {
    /// True when the hit lies within a relative 1e-9 of the triangle's boundary.
    #[inline]
    pub fn on_boundary(&self) -> bool {
        let (u, v, w) = (self.u.abs(), self.v.abs(), self.w.abs());
        u.min(v).min(w) <= 1e-9 * (u + v + w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_misses_outside_and_reports_t() {
        let (a, b, c) = (
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        );
        let r = WoopRay::new(DVec3::new(0.2, 0.2, 2.0), DVec3::new(0.0, 0.0, -1.0));
        assert!((r.intersect(a, b, c).unwrap() - 2.0).abs() < 1e-15);
        let r = WoopRay::new(DVec3::new(0.7, 0.7, 2.0), DVec3::new(0.0, 0.0, -1.0));
        assert!(r.intersect(a, b, c).is_none());
        // Behind the origin: t < 0 is reported.
        let r = WoopRay::new(DVec3::new(0.2, 0.2, -1.0), DVec3::new(0.0, 0.0, -1.0));
        assert!((r.intersect(a, b, c).unwrap() + 1.0).abs() < 1e-15);
    }

    #[test]
    fn shared_edge_and_vertex_are_never_missed() {
        // Two triangles sharing the diagonal (0,0)-(1,1); a fan of six around (0.5, 0.5).
        let p = |x: f64, y: f64| DVec3::new(x, y, 0.1 * x - 0.05 * y);
        let quad = [
            [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)],
            [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)],
        ];
        for i in 0..=1000 {
            let s = i as f64 / 1000.0;
            let target = p(s, s);
            for d in [
                DVec3::new(0.3, -0.2, -1.0),
                DVec3::new(-0.9, 0.4, -0.1),
                DVec3::new(0.0, 0.0, -1.0),
            ] {
                let r = WoopRay::new(target - 3.0 * d, d);
                let hits = quad
                    .iter()
                    .filter(|t| r.intersect(t[0], t[1], t[2]).is_some())
                    .count();
                assert!(hits >= 1, "missed the shared edge at s = {s}");
            }
        }
    }
}
