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
//! - a front-face crossing (d·n < 0) counts from t > −[`T_TOL`];
//! - a back-face crossing (d·n > 0) means the ray is under the surface, unless a front-face
//!   crossing lies no further than [`T_TOL`] beyond it (a tie at a shared edge or vertex, where
//!   the front face wins); one within |t| ≤ [`T_TOL`] with no front face is rounding at the
//!   departure and is skipped (counted as an edge skip).
//!
//! The nearest surviving front-face crossing is the hit; a surviving back-face crossing nearer
//! than any front face is a leak.

pub mod brute;
pub mod grid;
pub mod triangle;

use glam::DVec3;
pub use grid::Grid;
pub use triangle::WoopRay;

/// Distance (torus units along a unit direction) within which crossings count as the same point.
/// Facets are ~1/√points ≫ this in size.
pub const T_TOL: f64 = 1e-9;

/// Height by which a path lifts the point it leaves a facet from, so that rounding cannot put
/// it under a neighbouring facet (a heightfield has nothing above a point of its surface).
pub const LIFT: f64 = 1e-12;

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

/// Running nearest candidates for one ray.
#[derive(Debug, Clone, Copy)]
pub struct Best {
    /// Nearest front-face crossing.
    pub t_front: f64,
    pub facet: FacetRef,
    /// Nearest back-face crossing beyond T_TOL.
    pub t_back: f64,
    /// A back-face crossing within |t| ≤ T_TOL was seen.
    pub skipped: bool,
}

impl Default for Best {
    fn default() -> Self {
        Self {
            t_front: f64::INFINITY,
            facet: FacetRef {
                tri: u32::MAX,
                shift: [0, 0],
            },
            t_back: f64::INFINITY,
            skipped: false,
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
        let Some(t) = ray.intersect(a, b, c) else {
            return;
        };
        if t >= self.t_front && t >= self.t_back {
            return;
        }
        let dn = ray.d.dot((b - a).cross(c - a));
        if dn < 0.0 {
            if t > -T_TOL && t < self.t_front {
                self.t_front = t;
                self.facet = facet;
            }
        } else if dn > 0.0 {
            if t > T_TOL {
                self.t_back = self.t_back.min(t);
            } else if t > -T_TOL {
                self.skipped = true;
            }
        }
    }

    /// Parameter beyond which no further crossing can change the outcome.
    #[inline]
    pub fn settled_at(&self) -> f64 {
        self.t_front.min(self.t_back + T_TOL)
    }

    /// The outcome once the search is complete; `none` is what a ray with no crossing does.
    pub fn outcome(&self, none: Outcome) -> Outcome {
        if self.t_front.is_finite() && self.t_front <= self.t_back + T_TOL {
            Outcome::Hit(Hit {
                t: self.t_front,
                facet: self.facet,
            })
        } else if self.t_back.is_finite() {
            Outcome::Leaked
        } else {
            none
        }
    }
}
