//! Ray tracing against the periodic heightfield mesh.
//!
//! Rays live in the plane's coordinates: a triangle copy is identified by its index and the
//! integer translation (`shift`) at which it was met. Both the accelerated tracer ([`Grid`]) and
//! the brute-force oracle ([`brute::closest`]) decide hits with the same rule ([`Best::consider`]),
//! so they can only differ in which candidates they look at.
//!
//! Hit rule (for a ray leaving a facet, rounding can put its origin a hair on the wrong side of
//! a neighbouring facet that shares an edge or vertex):
//! - a front-face crossing (d·n < 0) counts from t > −[`T_TOL`];
//! - a back-face crossing (d·n > 0) within |t| ≤ [`T_TOL`] is such a rounding artefact and is
//!   skipped (and counted as an edge skip); a back-face crossing beyond it means the ray is under
//!   the surface, and if it is the nearest crossing the ray has leaked;
//! - the facet just left (same index and same translation) is excluded.

pub mod brute;
pub mod grid;
pub mod triangle;

use glam::DVec3;
pub use grid::Grid;
pub use triangle::WoopRay;

/// Distance (torus units along a unit direction) within which a back-face crossing is taken for
/// rounding at a shared edge. Facets are ~1/√points ≫ this in size.
pub const T_TOL: f64 = 1e-9;

/// A triangle copy: index into the mesh and the integer translation it is met at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FacetRef {
    pub tri: u32,
    pub shift: [i64; 2],
}

/// A ray/surface hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub t: f64,
    pub facet: FacetRef,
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

/// Running best candidate for one ray.
#[derive(Debug, Clone, Copy)]
pub struct Best {
    pub t: f64,
    pub facet: FacetRef,
    pub back: bool,
    pub found: bool,
    pub skipped: bool,
}

impl Default for Best {
    fn default() -> Self {
        Self {
            t: f64::INFINITY,
            facet: FacetRef { tri: u32::MAX, shift: [0, 0] },
            back: false,
            found: false,
            skipped: false,
        }
    }
}

impl Best {
    /// Tests triangle copy `facet` with corners `a, b, c` (translation applied) and keeps it if
    /// it is the nearest acceptable crossing so far.
    #[inline(always)]
    pub fn consider(&mut self, ray: &WoopRay, facet: FacetRef, a: DVec3, b: DVec3, c: DVec3, exclude: Option<FacetRef>) {
        if exclude == Some(facet) {
            return;
        }
        let Some(t) = ray.intersect(a, b, c) else {
            return;
        };
        if t >= self.t {
            return;
        }
        let dn = ray.d.dot((b - a).cross(c - a));
        if dn < 0.0 {
            if t > -T_TOL {
                *self = Best { t, facet, back: false, found: true, skipped: self.skipped };
            }
        } else if dn > 0.0 {
            if t > T_TOL {
                *self = Best { t, facet, back: true, found: true, skipped: self.skipped };
            } else if t > -T_TOL {
                self.skipped = true;
            }
        }
    }

    /// The outcome once the search is complete; `none` is what a ray with no crossing does.
    pub fn outcome(&self, none: Outcome) -> Outcome {
        if !self.found {
            none
        } else if self.back {
            Outcome::Leaked
        } else {
            Outcome::Hit(Hit { t: self.t, facet: self.facet })
        }
    }
}
