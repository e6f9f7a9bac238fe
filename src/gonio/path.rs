//! One light path: from the beam (or a lit facet) through its bounces to its end.

use crate::fresnel;
use crate::scene::{Effects, Fresnel};
use crate::table::Binning;
use crate::trace::{FacetRef, Grid, LIFT, Outcome};
use glam::DVec3;

/// The most channels a path carries (weights live on the stack).
pub const MAX_CHANNELS: usize = 32;

/// How one path ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// Left through `bin` after `bounces` reflections.
    Escaped {
        bin: u32,
        bounces: u32,
    },
    Terminated,
    Leaked,
    Invalid,
}

/// What a path needs to know about the scene, shared by all paths of a run.
pub struct PathContext<'a> {
    pub grid: &'a Grid,
    /// Unit normal per triangle.
    pub normals: &'a [DVec3],
    pub effects: &'a Effects,
    pub fresnel: &'a Fresnel,
    pub binning: Binning,
}

/// Per-path counters the caller accumulates.
#[derive(Debug, Default, Clone, Copy)]
pub struct PathStats {
    pub segments: u64,
    pub edge_skips: u64,
}

impl PathContext<'_> {
    /// Traces a path that arrives at `p` on `facet` (unit normal `n`) travelling along `d`
    /// (unit), with per-channel weights `w` (updated in place), through at most `max_bounces`
    /// reflections.
    #[allow(clippy::too_many_arguments)]
    pub fn bounce_loop(
        &self,
        mut p: DVec3,
        mut d: DVec3,
        mut facet: FacetRef,
        mut n: DVec3,
        w: &mut [f64],
        st: &mut PathStats,
    ) -> End {
        let max = self.effects.max_bounces;
        for b in 1..=max {
            let dn = d.dot(n);
            apply_fresnel(self.fresnel, -dn, w);
            let r = (d - 2.0 * dn * n).normalize();
            if !(r.is_finite() && p.is_finite() && w.iter().all(|x| x.is_finite())) {
                return End::Invalid;
            }
            if !self.effects.masking {
                return if r.z > 0.0 {
                    End::Escaped {
                        bin: self.binning.bin_of(r) as u32,
                        bounces: b,
                    }
                } else {
                    End::Terminated
                };
            }
            // Re-enter the tile: translate the origin and the facet copy by the same integers.
            let f = p.floor();
            p.x -= f.x;
            p.y -= f.y;
            facet.shift[0] -= f.x as i64;
            facet.shift[1] -= f.y as i64;
            p.z += LIFT;
            let (out, skipped) = self.grid.closest(p, r, Some(facet));
            st.segments += 1;
            st.edge_skips += u64::from(skipped);
            match out {
                Outcome::Escaped => {
                    return End::Escaped {
                        bin: self.binning.bin_of(r) as u32,
                        bounces: b,
                    };
                }
                Outcome::Leaked => return End::Leaked,
                Outcome::Hit(h) => {
                    if b == max {
                        return End::Terminated;
                    }
                    p = h.p;
                    facet = h.facet;
                    n = h.n;
                    d = r;
                }
            }
        }
        End::Terminated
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
