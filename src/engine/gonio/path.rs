//! One light path: from the beam (or a lit facet) through its bounces to its end.

use super::Effects;
use crate::fresnel;
use crate::fresnel::Fresnel;
use crate::table::Binning;
use crate::trace::{FacetRef, Grid, LIFT, Outcome, floor_i64};
use glam::DVec3;

/// The most channels a path carries (weights live on the stack).
pub const MAX_CHANNELS: usize = 32;

/// How one path ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// Left through `bin` after `bounces` reflections.
    Escaped {
        /// Outgoing-direction bin of the last reflected direction ([`Binning::bin_of`]).
        bin: u32,
        /// Reflections made, from 1.
        bounces: u32,
    },
    /// Hit the surface again after its last allowed reflection ([`Effects::max_bounces`]) or,
    /// with masking off, was reflected below the horizon: its energy is lost.
    Terminated,
    /// Crossed the surface from behind, went below the lowest point without a hit
    /// ([`Outcome::Leaked`]), or was a beam ray that missed the surface. Should be 0 on a valid
    /// mesh.
    Leaked,
    /// Produced a non-finite position, direction or weight. Should be 0.
    Invalid,
}

/// How a facet reflects a path (`material.facet`). A further model is one more variant here and
/// one more arm where [`PathContext::bounce_step`] picks the outgoing direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FacetModel {
    /// Mirror reflection about the facet normal.
    #[default]
    Mirror,
    /// Lambertian: a direction drawn from the cosine-weighted hemisphere about the facet
    /// normal, weight the facet albedo (the reflectance per channel; cos/π over its density
    /// cos/π leaves exactly that).
    Lambertian,
}

impl FacetModel {
    /// The scene's name for it.
    pub fn name(&self) -> &'static str {
        match self {
            FacetModel::Mirror => "mirror",
            FacetModel::Lambertian => "lambertian",
        }
    }
}

/// A unit direction from the cosine-weighted hemisphere about the unit normal `n`, from two
/// uniform numbers (Malley's method in the branchless orthonormal basis of Duff et al. 2017).
#[inline]
pub fn cosine_direction(n: DVec3, u1: f64, u2: f64) -> DVec3 {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = DVec3::new(b, sign + n.y * n.y * a, -n.y);
    let r = u1.sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    (t * (r * c) + bt * (r * s) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}

/// What a path needs to know about the scene, shared by all paths of a run.
pub struct PathContext<'a> {
    /// The acceleration grid over the mesh that reflected rays are traced against.
    pub grid: &'a Grid,
    /// Unit normal per triangle.
    pub normals: &'a [DVec3],
    /// Whether reflected rays are traced (masking) and how many reflections a path may make.
    pub effects: &'a Effects,
    /// Reflectance of a facet per channel, applied to the weights at each reflection.
    pub fresnel: &'a Fresnel,
    /// Outgoing-direction bins an escaping path is sorted into.
    pub binning: Binning,
    /// How a facet reflects.
    pub facet: FacetModel,
}

/// Per-path counters the caller accumulates.
#[derive(Debug, Default, Clone, Copy)]
pub struct PathStats {
    /// Ray segments traced against the surface: each beam ray's search for its first hit (with
    /// shadowing) and each reflected ray (with masking).
    pub segments: u64,
    /// Segments whose trace skipped a crossing from behind within rounding distance of its
    /// start, or was raised after grazing the surface (a diagnostic, not an end state; the hit
    /// rule is in [`crate::trace`]).
    pub edge_skips: u64,
}

/// A path between reflections: at `p` on `facet` (unit normal `n`), arriving along `d` (unit),
/// about to make reflection number `bounce` (from 1).
#[derive(Debug, Clone, Copy)]
pub struct PathState {
    /// Point on the facet copy, in the plane's coordinates (torus units, the tile being
    /// [0, 1)²); it may lie outside the tile, and the next step wraps it back together with
    /// `facet.shift`.
    pub p: DVec3,
    /// Unit direction of travel toward `p`.
    pub d: DVec3,
    /// The facet copy the path is on.
    pub facet: FacetRef,
    /// Unit normal of `facet`.
    pub n: DVec3,
    /// Number of the reflection about to be made, from 1.
    pub bounce: u32,
    /// The key of the path's own random numbers ([`crate::rng::path_uniforms`]), used by
    /// facet models that draw directions.
    pub key: u64,
}

impl PathState {
    /// A path arriving at `p` on `facet` (unit normal `n`) along `d`, before its first
    /// reflection.
    pub fn arriving(p: DVec3, d: DVec3, facet: FacetRef, n: DVec3) -> Self {
        Self {
            p,
            d,
            facet,
            n,
            bounce: 1,
            key: 0,
        }
    }

    /// The same path with its random key.
    pub fn with_key(self, key: u64) -> Self {
        Self { key, ..self }
    }
}

impl PathContext<'_> {
    /// Traces a path that arrives at `p` on `facet` (unit normal `n`) travelling along `d`
    /// (unit), with per-channel weights `w` (updated in place), through at most `max_bounces`
    /// reflections.
    #[allow(clippy::too_many_arguments)]
    pub fn bounce_loop(
        &self,
        p: DVec3,
        d: DVec3,
        facet: FacetRef,
        n: DVec3,
        w: &mut [f64],
        st: &mut PathStats,
    ) -> End {
        let mut s = PathState::arriving(p, d, facet, n);
        loop {
            if let Some(end) = self.bounce_step(&mut s, w, st) {
                return end;
            }
        }
    }

    /// Makes reflection number `s.bounce` and traces the reflected ray: returns how the path
    /// ended, or None with `s` moved on to the next facet. [`PathContext::bounce_loop`] is this
    /// step repeated; the gonioreflectometer interleaves the steps of many paths instead.
    #[inline]
    pub fn bounce_step(&self, s: &mut PathState, w: &mut [f64], st: &mut PathStats) -> Option<End> {
        let max = self.effects.max_bounces;
        let b = s.bounce;
        if b > max {
            return Some(End::Terminated);
        }
        let (mut p, d, n) = (s.p, s.d, s.n);
        let dn = d.dot(n);
        apply_fresnel(self.fresnel, -dn, w);
        let r = match self.facet {
            FacetModel::Mirror => (d - 2.0 * dn * n).normalize(),
            FacetModel::Lambertian => {
                let (u1, u2) = crate::rng::path_uniforms(s.key, b);
                cosine_direction(n, u1, u2)
            }
        };
        if !(r.is_finite() && p.is_finite() && w.iter().all(|x| x.is_finite())) {
            return Some(End::Invalid);
        }
        if !self.effects.masking {
            return Some(if r.z > 0.0 {
                End::Escaped {
                    bin: self.binning.bin_of(r) as u32,
                    bounces: b,
                }
            } else {
                End::Terminated
            });
        }
        // Re-enter the tile: translate the origin and the facet copy by the same integers.
        let (fx, fy) = (floor_i64(p.x), floor_i64(p.y));
        p.x -= fx as f64;
        p.y -= fy as f64;
        let mut facet = s.facet;
        facet.shift[0] -= fx;
        facet.shift[1] -= fy;
        p.z += LIFT;
        let (out, skipped) = self.grid.closest(p, r, Some(facet));
        st.segments += 1;
        st.edge_skips += u64::from(skipped);
        match out {
            Outcome::Escaped => Some(End::Escaped {
                bin: self.binning.bin_of(r) as u32,
                bounces: b,
            }),
            Outcome::Leaked => Some(End::Leaked),
            Outcome::Hit(_) if b == max => Some(End::Terminated),
            Outcome::Hit(h) => {
                *s = PathState {
                    p: h.p,
                    d: r,
                    facet: h.facet,
                    n: h.n,
                    bounce: b + 1,
                    key: s.key,
                };
                None
            }
        }
    }
}

#[inline]
fn apply_fresnel(f: &Fresnel, cos_i: f64, w: &mut [f64]) {
    match f {
        // Reflectance 1 everywhere is the common furnace case: skip the multiply.
        Fresnel::None { reflectance } if reflectance.iter().all(|&r| r == 1.0) => {}
        _ => f.apply(cos_i, w),
    }
}

/// Schlick and conductor reflectance of the facet for a path; exposed for tests.
pub fn facet_reflectance(f: &Fresnel, cos_i: f64, channel: usize) -> f64 {
    match f {
        Fresnel::None { reflectance } => reflectance[channel],
        Fresnel::Schlick { f0 } => fresnel::schlick(cos_i, f0[channel]),
        Fresnel::Conductor { eta, k, .. } => fresnel::conductor(cos_i, eta[channel], k[channel]),
    }
}
