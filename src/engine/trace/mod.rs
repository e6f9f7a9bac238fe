//! Ray tracing against the periodic heightfield mesh.
//!
//! Rays live in the plane's coordinates: a triangle copy is identified by its index and the
//! integer translation (`shift`) at which it was met. Both the accelerated tracer ([`Grid`]) and
//! the brute-force oracle ([`brute::closest`]) decide hits with the same rule ([`Best::consider`]),
//! so they can only differ in which candidates they look at.
//!
//! Hit rule. A ray that passes (within rounding) through a vertex or an edge touches several
//! facets at the same t, some of them from behind; and a ray leaving a facet starts within
//! rounding of its neighbours. So:
//! - the facet just left (same index and same translation) is excluded, and the path lifts its
//!   departure point by [`LIFT`] so that it starts strictly above the (single-valued) surface;
//! - a ray lying (to rounding, |d·n̂| ≤ [`COPLANAR`]) in the plane of a facet it meets runs along
//!   the surface, and its t there is rounding-dominated: that contact is a graze (below), on
//!   whichever side rounding put it;
//! - a front-face crossing (d·n < 0) counts from t > −[`T_TOL`];
//! - a back-face crossing (d·n > 0) means the ray is under the surface, unless a front-face
//!   crossing lies no further than [`T_TOL`] beyond it (a tie at a shared edge or vertex, where
//!   the front face wins); one within |t| ≤ [`T_TOL`] with no front face is rounding at the
//!   departure and is skipped (counted as an edge skip); so is one through the facet's boundary
//!   (a relative 1e-9 of an edge or vertex), which a ray running along the surface (tangent to a
//!   facet, or along an edge) makes without ever being under it: only a crossing of a facet's
//!   interior from behind proves the ray is under the surface. A crossing from behind at a
//!   grazing angle (|d·n̂| ≤ [`GRAZE`]) is skipped too: a ray running along a facet's plane or an
//!   edge has an ill-conditioned entry (its t is rounding-dominated), and what looks like an exit
//!   from behind is the ray grazing the surface, not travelling under it.
//!
//! The nearest surviving front-face crossing is the hit; a surviving back-face crossing through
//! a facet's interior at a clear angle, nearer than any front face, is a leak; one through a
//! boundary or at a grazing angle is a graze, from which the ray is relaunched ([`trace_with`]).

pub mod brute;
pub mod grid;
pub mod triangle;

use glam::DVec3;
pub use grid::Grid;
pub use triangle::{WoopHit, WoopRay};

/// Distance (torus units along a unit direction) within which crossings count as the same point.
/// Facets are ~1/√points ≫ this in size.
pub const T_TOL: f64 = 1e-9;

/// Cosine below which a crossing from behind counts as grazing the surface (≈ 0.006° from
/// tangent).
pub const GRAZE: f64 = 1e-4;

/// Cosine below which a contact counts as the ray lying in the facet's plane.
pub const COPLANAR: f64 = 1e-12;

/// Height by which a path lifts the point it leaves a facet from, so that rounding cannot put
/// it under a neighbouring facet (a heightfield has nothing above a point of its surface).
pub const LIFT: f64 = 1e-12;

/// ⌊x⌋ as an integer, for |x| < 2⁶³ (no libm call: the baseline x86-64 has no rounding
/// instruction).
#[inline(always)]
pub fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    i - i64::from((i as f64) > x)
}

/// A triangle copy: index into the mesh and the integer translation it is met at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FacetRef {
    /// Index of the triangle in [`crate::mesh::Mesh::triangles`].
    pub tri: u32,
    /// Integer translation (x, y) of this copy, in tile widths (torus units): the copy's
    /// corners are [`Mesh::corners`](crate::mesh::Mesh::corners) plus `(shift[0], shift[1], 0)`.
    pub shift: [i64; 2],
}

/// A ray/surface hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit (the hit point projected on the ray as given).
    pub t: f64,
    /// The triangle copy that was hit (its front face).
    pub facet: FacetRef,
    /// The hit point, in the frame of the ray's origin.
    pub p: DVec3,
    /// Unit normal of the facet (bit-identical to [`crate::mesh::Mesh::normal`]), carried so
    /// that a path need not fetch it again.
    pub n: DVec3,
}

/// How a traced ray segment ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Hit the front of a facet.
    Hit(Hit),
    /// Heading up (or level) and above every facet: it leaves the surface.
    Escaped,
    /// Crossed a facet from behind, or went below the lowest point without a hit.
    Leaked,
}

/// Running nearest candidates for one ray.
#[derive(Debug, Clone, Copy)]
pub struct Best {
    /// Nearest front-face crossing.
    pub t_front: f64,
    /// The triangle copy of that crossing (`tri` = `u32::MAX` while there is none).
    pub facet: FacetRef,
    /// (b − a) × (c − a) of that facet.
    pub cross: DVec3,
    /// Nearest back-face crossing beyond T_TOL through a facet's interior at a clear angle.
    pub t_back: f64,
    /// Nearest back-face crossing beyond T_TOL through a facet's boundary or at a grazing angle.
    pub t_graze: f64,
    /// A back-face crossing within |t| ≤ T_TOL was seen.
    pub skipped: bool,
    /// The ray lies (to rounding) in the plane of a facet it met: that contact's t means little.
    pub coplanar: bool,
}

impl Default for Best {
    fn default() -> Self {
        Self {
            t_front: f64::INFINITY,
            facet: FacetRef {
                tri: u32::MAX,
                shift: [0, 0],
            },
            cross: DVec3::ZERO,
            t_back: f64::INFINITY,
            t_graze: f64::INFINITY,
            skipped: false,
            coplanar: false,
        }
    }
}

impl Best {
    /// Tests triangle copy `facet` with corners `a, b, c` (translation applied).
    #[inline(always)]
    pub fn consider(
        &mut self,
        ray: &WoopRay,
        facet: FacetRef,
        a: DVec3,
        b: DVec3,
        c: DVec3,
        exclude: Option<FacetRef>,
    ) {
        if exclude == Some(facet) {
            return;
        }
        if let Some(hit) = ray.intersect_full(a, b, c) {
            self.take(ray.d, facet, a, b, c, hit);
        }
    }

    /// Applies the hit rule to `hit`, the crossing of the ray along `d` with triangle copy
    /// `facet` (corners `a, b, c`, translation applied).
    #[inline(always)]
    pub fn take(&mut self, d: DVec3, facet: FacetRef, a: DVec3, b: DVec3, c: DVec3, hit: WoopHit) {
        let t = hit.t;
        if t >= self.t_front && t >= self.t_back {
            return;
        }
        let cr = (b - a).cross(c - a);
        let dn = d.dot(cr);
        let scale = cr.length() * d.length();
        if dn.abs() <= COPLANAR * scale {
            // The ray lies (to rounding) in the facet's plane and runs along the surface: its t
            // is rounding-dominated, so this is a graze, whichever side rounding put it on.
            if t > T_TOL {
                self.t_graze = self.t_graze.min(t);
                self.coplanar = true;
            } else if t > -T_TOL {
                self.skipped = true;
            }
        } else if dn < 0.0 {
            if t > -T_TOL && t < self.t_front {
                self.t_front = t;
                self.facet = facet;
                self.cross = cr;
            }
        } else if t <= T_TOL {
            if t > -T_TOL {
                self.skipped = true;
            }
        } else if hit.on_boundary() || dn <= GRAZE * scale {
            self.t_graze = self.t_graze.min(t);
        } else {
            self.t_back = self.t_back.min(t);
        }
    }

    /// Parameter beyond which no further crossing can change the outcome.
    #[inline]
    pub fn settled_at(&self) -> f64 {
        self.t_front.min(self.t_back.min(self.t_graze) + T_TOL)
    }

    /// What the search found.
    pub fn resolve(&self) -> Found {
        if self.t_front.is_finite() && self.t_front <= self.t_back.min(self.t_graze) + T_TOL {
            Found::Hit(self.t_front, self.facet, self.cross)
        } else if self.t_graze < self.t_back || (self.coplanar && self.t_back.is_finite()) {
            // A ray in a facet's plane may have slipped under the surface through that facet at
            // any point of it: raise it rather than call the later crossing from behind a leak.
            Found::Graze(self.t_graze)
        } else if self.t_back.is_finite() {
            Found::Leak
        } else {
            Found::Nothing
        }
    }
}

/// What one walk of a ray found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Found {
    /// Parameter, facet and its (b − a) × (c − a).
    Hit(f64, FacetRef, DVec3),
    /// The nearest event is a crossing from behind at a facet's boundary or at a grazing angle:
    /// the ray ran along the surface (tangent to a facet or along an edge) to there.
    Graze(f64),
    /// The nearest event is a crossing from behind through a facet's interior at a clear
    /// angle: the ray is under the surface ([`Outcome::Leaked`]).
    Leak,
    /// No crossing at all: the ray escapes if it heads up (or level) and has leaked if it
    /// heads down.
    Nothing,
}

/// First height by which a grazing ray is raised (doubled at each further graze).
const GRAZE_RAISE: f64 = 1e-9;

/// Most relaunches after grazing contacts before a ray is given up as leaked.
const MAX_GRAZES: usize = 64;

/// Traces `o + t d` with `walk` (one search for the nearest crossing). A ray that grazes the
/// surface (runs along a facet's plane or an edge, where it would otherwise slip into the
/// surface through a vertex without any crossing) is raised by a hair and traced again. Returns the outcome and whether a skip or graze
/// happened.
pub fn trace_with(
    o: DVec3,
    d: DVec3,
    exclude: Option<FacetRef>,
    walk: impl Fn(DVec3, Option<FacetRef>) -> Best,
) -> (Outcome, bool) {
    let none = if d.z >= 0.0 {
        Outcome::Escaped
    } else {
        Outcome::Leaked
    };
    let (mut org, ex, mut skipped) = (o, exclude, false);
    let mut grazes = 0u32;
    for _ in 0..=MAX_GRAZES {
        let best = walk(org, ex);
        skipped |= best.skipped;
        match best.resolve() {
            Found::Hit(t, facet, cross) => {
                let p = org + d * t;
                let t = if org == o {
                    t
                } else {
                    (p - o).dot(d) / d.length_squared()
                };
                let n = cross.normalize();
                return (Outcome::Hit(Hit { t, facet, p, n }), skipped);
            }
            Found::Graze(_) => {
                // The contact's t is ill-conditioned (the ray is nearly in the facet's plane),
                // so the whole ray is raised instead, by 1e-9, 2e-9, 4e-9, …: it then passes
                // strictly above the facet it touched and meets the surface properly.
                org.z += GRAZE_RAISE * f64::from(1u32 << grazes.min(20));
                grazes += 1;
                skipped = true;
            }
            Found::Leak => return (Outcome::Leaked, skipped),
            Found::Nothing => return (none, skipped),
        }
    }
    (Outcome::Leaked, true)
}

#[cfg(test)]
mod tests {
    use super::floor_i64;

    #[test]
    fn floor_i64_is_floor() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1e-300,
            -1e-300,
            2.0f64.powi(52) + 0.5,
        ];
        for k in -2000..2000 {
            let x = k as f64 / 7.0;
            xs.extend([
                x,
                x.next_up(),
                x.next_down(),
                k as f64,
                (k as f64).next_down(),
            ]);
        }
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "x = {x:e}");
        }
    }
}
