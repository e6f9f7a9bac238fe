//! The virtual gonioreflectometer: a parallel beam per incident direction, traced in parallel
//! chunks and reduced in chunk order, so the tally is bit-identical for any thread count.
//!
//! With `shadowing` on, each ray starts above the highest point at a uniform position over the
//! tile and its first hit is traced. With it off, facets are lit in proportion to their area
//! projected toward wi, with no occlusion: a facet is drawn with probability ∝ A·max(0, wi·n), a
//! point uniformly on it, and the path weight is Σ A·max(0, wi·n) / (A_macro cos θi).
//!
//! Rays are drawn a batch (64 chunks of 8192) at a time: the batch's starts are an i.i.d. sample,
//! sorted along a Morton curve (beam origins) or by facet (facets are stored in Morton order),
//! and cut into chunks, so each chunk works on one patch of the surface and stays in cache.

pub mod alias;
pub mod exact;
pub mod path;

use crate::mesh::Mesh;
use crate::report::IncidentResult;
use crate::rng;
use crate::scene::{Effects, Fresnel, Incident};
use crate::table::{Binning, Counters, Tally};
use crate::trace::{FacetRef, Grid, Outcome};
use alias::Alias;
use glam::DVec3;
use path::{End, MAX_CHANNELS, PathContext, PathStats};
use rand::RngExt;
use rayon::prelude::*;

/// Rays per work item. Fixed, so that the reduction order does not depend on threads.
pub const CHUNK: u64 = 8192;
/// Chunks whose starts are drawn and sorted together, then traced in parallel.
pub const BATCH: u64 = 64;

/// Direction toward (θ, φ) in radians.
pub fn direction(theta: f64, phi: f64) -> DVec3 {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(st * cp, st * sp, ct)
}

/// Everything needed to shoot beams at one mesh.
pub struct Gonio<'a> {
    mesh: &'a Mesh,
    grid: &'a Grid,
    normals: Vec<DVec3>,
    effects: Effects,
    fresnel: Fresnel,
    channels: usize,
    binning: Binning,
    seed: u64,
}

/// The facet lighting used when shadowing is off: facets drawn ∝ projected area toward wi.
struct Lit {
    alias: Alias,
    weight: f64,
}

/// Where one path starts: a beam origin (a, b) with shadowing; without, the facet in the high
/// 32 bits of `key` (the low bits break ties) and (a, b) unused.
#[derive(Debug, Clone, Copy)]
struct Start {
    key: u64,
    a: f64,
    b: f64,
}

/// Sparse per-chunk output: escaped paths in ray order, plus end counts.
struct ChunkOut {
    counters: Counters,
    escapes: Vec<(u32, u32)>,
    weights: Vec<f64>,
    segments: u64,
    edge_skips: u64,
}

impl<'a> Gonio<'a> {
    pub fn new(
        mesh: &'a Mesh,
        grid: &'a Grid,
        effects: Effects,
        fresnel: Fresnel,
        channels: usize,
        binning: Binning,
        seed: u64,
    ) -> Self {
        assert!((1..=MAX_CHANNELS).contains(&channels), "1..=32 channels");
        let normals = (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect();
        Self {
            mesh,
            grid,
            normals,
            effects,
            fresnel,
            channels,
            binning,
            seed,
        }
    }

    /// Shoots `rays` rays from `inc` (incident direction number `index`, which selects the random
    /// streams). `progress` is called with the number of rays finished so far.
    pub fn run_incident(
        &self,
        index: usize,
        inc: Incident,
        rays: u64,
        progress: &(dyn Fn(u64) + Sync),
    ) -> IncidentResult {
        let wi = direction(inc.theta_i_deg.to_radians(), inc.phi_i_deg.to_radians());
        let lit = (!self.effects.shadowing).then(|| self.lit_facets(wi));
        let ctx = PathContext {
            grid: self.grid,
            normals: &self.normals,
            effects: &self.effects,
            fresnel: &self.fresnel,
            binning: self.binning,
        };
        let mut tally = Tally::new(self.binning, self.channels, self.effects.max_bounces);
        let mut segments = 0;
        let mut done = 0;
        let per_batch = BATCH * CHUNK;
        for batch in 0..rays.div_ceil(per_batch) {
            let n = per_batch.min(rays - batch * per_batch);
            let starts = self.starts(index, batch, n, lit.as_ref());
            let outs: Vec<ChunkOut> = starts
                .par_chunks(CHUNK as usize)
                .enumerate()
                .map(|(c, s)| {
                    let chunk = batch * BATCH + c as u64;
                    self.run_chunk(&ctx, index, chunk, s, wi, lit.as_ref())
                })
                .collect();
            for o in &outs {
                for (e, w) in o.escapes.iter().zip(o.weights.chunks_exact(self.channels)) {
                    tally.add_escaped(e.0 as usize, e.1, w);
                }
                let c = &mut tally.counters;
                c.launched += o.counters.launched;
                c.terminated += o.counters.terminated;
                c.leaked += o.counters.leaked;
                c.invalid += o.counters.invalid;
                debug_assert_eq!(o.counters.escaped as usize, o.escapes.len());
                tally.edge_skips += o.edge_skips;
                segments += o.segments;
                done += o.counters.launched;
            }
            progress(done);
        }
        IncidentResult {
            incident: inc,
            tally,
            segments,
        }
    }

    fn lit_facets(&self, wi: DVec3) -> Lit {
        let w: Vec<f64> = (0..self.mesh.triangles.len())
            .map(|t| (0.5 * self.mesh.cross(t).dot(wi)).max(0.0))
            .collect();
        let total: f64 = w.iter().sum();
        // A_macro = 1 (the unit tile).
        Lit {
            alias: Alias::new(&w),
            weight: total / wi.z,
        }
    }

    /// The `n` path starts of batch `batch`, sorted for locality.
    fn starts(&self, index: usize, batch: u64, n: u64, lit: Option<&Lit>) -> Vec<Start> {
        let mut r = rng::stream(self.seed, rng::tag::STARTS, &[index as u64, batch]);
        let mut v: Vec<Start> = (0..n)
            .map(|i| {
                let (a, b): (f64, f64) = (r.random(), r.random());
                let key = match lit {
                    None => {
                        let q = |x: f64| ((x * 65536.0) as u32).min(65535);
                        crate::mesh::periodic::morton(q(a), q(b)) as u64
                    }
                    Some(l) => l.alias.sample(a, b) as u64,
                };
                // The ray index breaks ties: the order is total, whatever the sort algorithm.
                Start {
                    key: key << 32 | i,
                    a,
                    b,
                }
            })
            .collect();
        v.par_sort_unstable_by_key(|s| s.key);
        v
    }

    fn run_chunk(
        &self,
        ctx: &PathContext,
        index: usize,
        chunk: u64,
        starts: &[Start],
        wi: DVec3,
        lit: Option<&Lit>,
    ) -> ChunkOut {
        let mut r = rng::stream(self.seed, rng::tag::BEAM, &[index as u64, chunk]);
        let mut out = ChunkOut {
            counters: Counters::default(),
            escapes: Vec::with_capacity(starts.len()),
            weights: Vec::with_capacity(starts.len() * self.channels),
            segments: 0,
            edge_skips: 0,
        };
        let (zmin, zmax) = self.grid.height_range();
        let z_top = zmax + (1e-6 * (zmax - zmin)).max(1e-9);
        let d = -wi;
        let mut w = [0.0f64; MAX_CHANNELS];
        let w = &mut w[..self.channels];
        let mut st = PathStats::default();
        for s in starts {
            out.counters.launched += 1;
            let end = match lit {
                None => {
                    w.fill(1.0);
                    let o = DVec3::new(s.a, s.b, z_top);
                    let (hit, skipped) = self.grid.closest(o, d, None);
                    st.segments += 1;
                    st.edge_skips += u64::from(skipped);
                    match hit {
                        Outcome::Hit(h) => ctx.bounce_loop(h.p, d, h.facet, h.n, w, &mut st),
                        // A descending beam ray must meet the surface.
                        Outcome::Escaped | Outcome::Leaked => End::Leaked,
                    }
                }
                Some(lit) => {
                    w.fill(lit.weight);
                    let t = (s.key >> 32) as usize;
                    let [a, b, c] = self.mesh.corners(t);
                    let su = r.random::<f64>().sqrt();
                    let v: f64 = r.random();
                    let p = a * (1.0 - su) + b * (su * (1.0 - v)) + c * (su * v);
                    let facet = FacetRef {
                        tri: t as u32,
                        shift: [0, 0],
                    };
                    ctx.bounce_loop(p, d, facet, self.normals[t], w, &mut st)
                }
            };
            match end {
                End::Escaped { bin, bounces } => {
                    out.counters.escaped += 1;
                    out.escapes.push((bin, bounces));
                    out.weights.extend_from_slice(w);
                }
                End::Terminated => out.counters.terminated += 1,
                End::Leaked => out.counters.leaked += 1,
                End::Invalid => out.counters.invalid += 1,
            }
        }
        out.segments = st.segments;
        out.edge_skips = st.edge_skips;
        out
    }
}
