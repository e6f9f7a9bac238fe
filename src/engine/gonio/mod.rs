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
//! Each batch is tallied on its own (chunks in order) and the batches are added exactly
//! ([`crate::table::exact`]), so a run split into batch ranges (shards, a resumed checkpoint)
//! gives the same table bit for bit.

pub mod alias;
pub mod exact;
pub mod path;
pub mod sampling;

use crate::fresnel::Fresnel;
use crate::geometry::Incident;
use crate::mesh::Mesh;
use crate::rng;
use crate::table::exact::ExactTally;
use crate::table::{Binning, Counters, IncidentResult, ORDERS, Tally};
use crate::trace::{FacetRef, Grid, Outcome};
use alias::Alias;
use glam::DVec3;
pub use path::FacetModel;
use path::{End, MAX_CHANNELS, PathContext, PathState, PathStats};
use rand::RngExt;
use rayon::prelude::*;
use sampling::{Sampling, StartPoints};
use serde::Serialize;
use std::ops::Range;

/// Rays per work item. Fixed, so that the reduction order does not depend on threads.
pub const CHUNK: u64 = 8192;
/// Chunks whose starts are drawn and sorted together, then traced in parallel.
pub const BATCH: u64 = 64;
/// Paths of a chunk traced together, breadth first (see `Gonio::run_chunk`). Measured with
/// the peer bench's simulation (10⁶ points, 2 threads): 4 to 32 are alike and about 10 %
/// faster than 1 (depth first); 256 loses a little, 8192 loses 10 % (paths' surroundings
/// are out of cache by their next sweep).
pub const WAVE: usize = 16;

pub use crate::geometry::direction;

/// Batches of [`BATCH`] × [`CHUNK`] rays that `rays` rays of one incident direction take (the
/// last may be short): the units a run is split into for shards and checkpoints.
pub fn batches(rays: u64) -> u64 {
    rays.div_ceil(BATCH_RAYS)
}

/// Rays in one full batch: [`BATCH`] chunks of [`CHUNK`].
pub const BATCH_RAYS: u64 = BATCH * CHUNK;

/// Rays in batch `batch` of the `rays` rays of one incident direction (the last may be short).
pub fn batch_rays(rays: u64, batch: u64) -> u64 {
    BATCH_RAYS.min(rays - batch * BATCH_RAYS)
}

/// What a range of batches contributes to one incident direction.
#[derive(Debug, Clone)]
pub struct BatchesOut {
    /// The exact sums of the batches' tallies.
    pub tally: ExactTally,
    /// Ray segments traced.
    pub segments: u64,
}

/// Which physical effects are simulated.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Effects {
    /// Trace the beam's first hit (true) or light facets by projected area without occlusion.
    pub shadowing: bool,
    /// Trace reflected rays against the surface (true) or let them leave after one bounce.
    pub masking: bool,
    /// Reflections allowed before a path that hits the surface again is terminated.
    pub max_bounces: u32,
}

/// Everything needed to shoot beams at one mesh.
pub struct Gonio<'a> {
    mesh: &'a Mesh,
    grid: &'a Grid,
    normals: Vec<DVec3>,
    /// Half the unnormalised normal of each facet (area × unit normal), for lighting facets by
    /// projected area without shadowing; empty with shadowing.
    area_normals: Vec<DVec3>,
    effects: Effects,
    fresnel: Fresnel,
    channels: usize,
    binning: Binning,
    seed: u64,
    facet: FacetModel,
    orders: bool,
    sampling: Sampling,
    replicates: usize,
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
    /// The number among the direction's rays of each escaped path's start (empty with one
    /// replicate): its replicate is [`StartPoints::replicate`] of it.
    rays: Vec<u64>,
    weights: Vec<f64>,
    segments: u64,
    edge_skips: u64,
}

impl<'a> Gonio<'a> {
    /// A gonioreflectometer for `mesh`, traced through `grid` (built over the same mesh) with
    /// the physical `effects`: each path carries `channels` weights (1 to [`MAX_CHANNELS`]),
    /// scaled at every reflection by `fresnel`, and escapes into a bin of `binning`. `seed`
    /// selects the random streams of every beam.
    ///
    /// Panics when `channels` is 0 or above [`MAX_CHANNELS`].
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
        let n = mesh.triangles.len();
        let normals = (0..n).into_par_iter().map(|t| mesh.normal(t)).collect();
        let area_normals = if effects.shadowing {
            Vec::new()
        } else {
            (0..n)
                .into_par_iter()
                .map(|t| 0.5 * mesh.cross(t))
                .collect()
        };
        Self {
            mesh,
            grid,
            normals,
            area_normals,
            effects,
            fresnel,
            channels,
            binning,
            seed,
            facet: FacetModel::Mirror,
            orders: false,
            sampling: Sampling::Independent,
            replicates: 1,
        }
    }

    /// The same gonioreflectometer with beam starts placed by `sampling` and dealt into
    /// `replicates` independent replicates ([`sampling`]; 1 for independent starts). With more
    /// than one replicate the tallies of [`Gonio::run_batches`] hold one more group of channels
    /// per replicate ([`crate::table::replicates`]), which [`Gonio::run_incident`] folds into
    /// the total's standard errors.
    pub fn with_sampling(self, sampling: Sampling, replicates: usize) -> Self {
        Self {
            sampling,
            replicates: replicates.max(1),
            ..self
        }
    }

    /// The same gonioreflectometer with facets that reflect by `facet` (mirror unless set).
    pub fn with_facet(self, facet: FacetModel) -> Self {
        Self { facet, ..self }
    }

    /// The same gonioreflectometer tallying each path also by its scattering order: the
    /// tallies get [`crate::table::ORDERS`] more copies of the channels
    /// ([`crate::scene::Scene::tally_channels`]), and a path that left after b bounces adds its
    /// weights to the total's channels and to those of order min(b, 3). The paths are the same
    /// with or without: the total's channels do not change.
    pub fn with_orders(self, orders: bool) -> Self {
        Self { orders, ..self }
    }

    /// Channel groups of this gonioreflectometer's tallies before the replicates: the total,
    /// then with orders one group per scattering order.
    pub fn groups(&self) -> usize {
        if self.orders { 1 + ORDERS } else { 1 }
    }

    /// Replicate groups after those ([`Gonio::with_sampling`]): 0 with one replicate.
    fn replicate_groups(&self) -> usize {
        if self.replicates > 1 {
            self.replicates
        } else {
            0
        }
    }

    /// Channels of this gonioreflectometer's tallies: [`Gonio::groups`] and the replicate
    /// groups, each of the material's channels.
    pub fn tally_channels(&self) -> usize {
        self.channels * (self.groups() + self.replicate_groups())
    }

    /// A tally of [`Gonio::run_batches`] with its replicate groups folded into the total's
    /// standard errors ([`crate::table::replicates::fold`]).
    pub fn fold(&self, t: &Tally) -> Tally {
        crate::table::replicates::fold(t, self.channels, self.groups(), self.replicate_groups())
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
        let part = self.run_batches(index, inc, rays, 0..batches(rays), progress);
        IncidentResult::single(inc, self.fold(&part.tally.round()), part.segments)
    }

    /// Traces batches `range` (of [`batches`]`(rays)`) of the `rays` rays from `inc`: the part
    /// of [`Gonio::run_incident`] those batches contribute. Each batch is tallied on its own and
    /// added exactly ([`ExactTally`]), so any split of the batches into ranges, merged, gives
    /// the same table as one range. `progress` is called with the rays of `range` done so far.
    pub fn run_batches(
        &self,
        index: usize,
        inc: Incident,
        rays: u64,
        range: Range<u64>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> BatchesOut {
        let wi = direction(inc.theta_i_deg.to_radians(), inc.phi_i_deg.to_radians());
        let lit = (!self.effects.shadowing).then(|| self.lit_facets(wi));
        let ctx = PathContext {
            grid: self.grid,
            normals: &self.normals,
            effects: &self.effects,
            fresnel: &self.fresnel,
            binning: self.binning,
            facet: self.facet,
        };
        let empty = Tally::new(
            self.binning,
            self.tally_channels(),
            self.effects.max_bounces,
        );
        let mut exact = ExactTally::empty_like(&empty);
        let mut segments = 0;
        let mut done = 0;
        let points = StartPoints::new(
            self.sampling,
            rays,
            self.replicates as u64,
            self.seed,
            index as u64,
        );
        let groups = self.groups();
        let split = self.orders || self.replicates > 1;
        for batch in range.start..range.end.min(batches(rays)) {
            let n = batch_rays(rays, batch);
            let starts = self.starts(index, batch, n, lit.as_ref(), &points);
            let outs: Vec<ChunkOut> = starts
                .par_chunks(CHUNK as usize)
                .enumerate()
                .map(|(c, s)| {
                    let chunk = batch * BATCH + c as u64;
                    self.run_chunk(&ctx, index, chunk, s, wi, lit.as_ref())
                })
                .collect();
            let mut tally = empty.clone();
            for o in &outs {
                let paths = o.escapes.iter().zip(o.weights.chunks_exact(self.channels));
                if split {
                    // Each path counts in the total's group, its order's and its replicate's.
                    for (p, (e, w)) in paths.enumerate() {
                        let mut to = [0usize; 3];
                        let mut n = 1;
                        if self.orders {
                            to[n] = (e.1.max(1) as usize).min(ORDERS);
                            n += 1;
                        }
                        if let Some(&g) = o.rays.get(p) {
                            to[n] = groups + points.replicate(g) as usize;
                            n += 1;
                        }
                        tally.add_escaped_to(e.0 as usize, e.1, w, &to[..n]);
                    }
                } else {
                    for (e, w) in paths {
                        tally.add_escaped(e.0 as usize, e.1, w);
                    }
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
            exact.add(&tally);
            progress(done);
        }
        BatchesOut {
            tally: exact,
            segments,
        }
    }

    fn lit_facets(&self, wi: DVec3) -> Lit {
        // (½ c)·wi is ½ (c·wi) exactly: halving is exact.
        let w: Vec<f64> = self
            .area_normals
            .par_iter()
            .map(|h| h.dot(wi).max(0.0))
            .collect();
        let total: f64 = w.iter().sum();
        // A_macro = 1 (the unit tile).
        Lit {
            alias: Alias::new(&w),
            weight: total / wi.z,
        }
    }

    /// The `n` path starts of batch `batch`, sorted for locality. The batch's stream is drawn
    /// in parallel pieces, each generator advanced to its piece's place in the stream, so the
    /// numbers are those of drawing them one after another; `points` places each start from
    /// its two numbers (as they are for independent starts).
    fn starts(
        &self,
        index: usize,
        batch: u64,
        n: u64,
        lit: Option<&Lit>,
        points: &StartPoints,
    ) -> Vec<Start> {
        let stream = rng::stream(self.seed, rng::tag::STARTS, &[index as u64, batch]);
        let mut v = vec![
            Start {
                key: 0,
                a: 0.0,
                b: 0.0
            };
            n as usize
        ];
        let mut keys = vec![0u64; n as usize];
        v.par_chunks_mut(CHUNK as usize)
            .zip(keys.par_chunks_mut(CHUNK as usize))
            .enumerate()
            .for_each(|(piece, (v, keys))| {
                let first = piece as u64 * CHUNK;
                let mut r = stream.clone();
                // Two draws of one 64-bit step each per start.
                r.advance(u128::from(2 * first));
                for (k, (s, key)) in v.iter_mut().zip(keys.iter_mut()).enumerate() {
                    let (u, w): (f64, f64) = (r.random(), r.random());
                    let (a, b) = points.point(batch * BATCH_RAYS + first + k as u64, u, w);
                    let place = match lit {
                        None => {
                            let q = |x: f64| ((x * 65536.0) as u32).min(65535);
                            crate::mesh::periodic::morton(q(a), q(b)) as u64
                        }
                        Some(l) => l.alias.sample(a, b) as u64,
                    };
                    // The ray index breaks ties: the order is total, whatever the sort algorithm.
                    *key = place << 32 | (first + k as u64);
                    *s = Start { key: *key, a, b };
                }
            });
        // Sort the 8-byte keys, then gather: moving 24-byte starts through the sort costs more.
        // The low 32 bits of a key are the start's index.
        keys.par_sort_unstable();
        keys.par_iter()
            .map(|&k| v[(k & 0xFFFF_FFFF) as usize])
            .collect()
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
            rays: Vec::new(),
            weights: Vec::with_capacity(starts.len() * self.channels),
            segments: 0,
            edge_skips: 0,
        };
        let (zmin, zmax) = self.grid.height_range();
        let z_top = zmax + (1e-6 * (zmax - zmin)).max(1e-9);
        let d = -wi;
        let ch = self.channels;
        let mut st = PathStats::default();
        // Paths are traced a wave at a time, breadth first: every live path of the wave makes
        // one reflection per sweep. Consecutive rays of a sweep are independent, so the
        // processor overlaps one ray's memory accesses with the next one's work, where a
        // depth-first path waits on each hit before it can start its next ray. A wave is
        // small enough that a path's surroundings are still in cache at its next sweep. Each
        // path's arithmetic and the order of its random numbers and of the recorded ends are
        // those of depth-first tracing.
        let mut w = vec![0.0f64; WAVE * ch];
        let mut ends: Vec<End> = Vec::with_capacity(WAVE);
        let mut live: Vec<(usize, PathState)> = Vec::with_capacity(WAVE);
        for (wave_no, wave) in starts.chunks(WAVE).enumerate() {
            ends.clear();
            for (i, s) in wave.iter().enumerate() {
                out.counters.launched += 1;
                let wp = &mut w[i * ch..(i + 1) * ch];
                let first = match lit {
                    None => {
                        wp.fill(1.0);
                        let o = DVec3::new(s.a, s.b, z_top);
                        let (hit, skipped) = self.grid.closest(o, d, None);
                        st.segments += 1;
                        st.edge_skips += u64::from(skipped);
                        match hit {
                            Outcome::Hit(h) => Ok(PathState::arriving(h.p, d, h.facet, h.n)),
                            // A descending beam ray must meet the surface.
                            Outcome::Escaped | Outcome::Leaked => Err(End::Leaked),
                        }
                    }
                    Some(lit) => {
                        wp.fill(lit.weight);
                        let t = (s.key >> 32) as usize;
                        let [a, b, c] = self.mesh.corners(t);
                        let su = r.random::<f64>().sqrt();
                        let v: f64 = r.random();
                        let p = a * (1.0 - su) + b * (su * (1.0 - v)) + c * (su * v);
                        let facet = FacetRef {
                            tri: t as u32,
                            shift: [0, 0],
                        };
                        Ok(PathState::arriving(p, d, facet, self.normals[t]))
                    }
                };
                match first {
                    Ok(path) => {
                        // Only a facet model that draws directions needs the path's key.
                        let path = match self.facet {
                            FacetModel::Mirror => path,
                            _ => path.with_key(rng::path_key(
                                self.seed,
                                index as u64,
                                chunk,
                                (wave_no * WAVE + i) as u64,
                            )),
                        };
                        // Overwritten when the path ends.
                        ends.push(End::Terminated);
                        live.push((i, path));
                    }
                    Err(end) => ends.push(end),
                }
            }
            while !live.is_empty() {
                live.retain_mut(|(i, path)| {
                    match ctx.bounce_step(path, &mut w[*i * ch..(*i + 1) * ch], &mut st) {
                        Some(end) => {
                            ends[*i] = end;
                            false
                        }
                        None => true,
                    }
                });
            }
            for (i, end) in ends.iter().enumerate() {
                match *end {
                    End::Escaped { bin, bounces } => {
                        out.counters.escaped += 1;
                        out.escapes.push((bin, bounces));
                        if self.replicates > 1 {
                            // The start's number among the direction's rays (the low 32 bits
                            // of its key are its number in the batch).
                            out.rays
                                .push((chunk / BATCH) * BATCH_RAYS + (wave[i].key & 0xFFFF_FFFF));
                        }
                        out.weights.extend_from_slice(&w[i * ch..(i + 1) * ch]);
                    }
                    End::Terminated => out.counters.terminated += 1,
                    End::Leaked => out.counters.leaked += 1,
                    End::Invalid => out.counters.invalid += 1,
                }
            }
        }
        out.segments = st.segments;
        out.edge_skips = st.edge_skips;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Pattern, SurfaceSpec};
    use crate::tile::build_surface;

    /// The breadth-first waves give bit for bit the tally of tracing each path depth first
    /// with `bounce_loop`, in start order, with and without shadowing and with 3 channels.
    #[test]
    fn waves_equal_depth_first_paths() {
        let spec = SurfaceSpec {
            alpha_x: 0.6,
            alpha_y: 0.4,
            correlation_length: 0.2,
            points: 2000,
            pattern: Pattern::Jittered,
            realizations: 1,
            spectrum: crate::surface::Spectrum::Gaussian,
            orientation_deg: 0.0,
            heightmap: None,
        };
        let surface = build_surface(&spec, 5).unwrap();
        let mesh = &surface.mesh;
        let grid = Grid::build(mesh);
        let gold = Fresnel::Conductor {
            preset: None,
            eta: vec![0.143, 0.37, 1.44],
            k: vec![3.98, 2.38, 1.6],
        };
        for shadowing in [true, false] {
            let effects = Effects {
                shadowing,
                masking: true,
                max_bounces: 8,
            };
            let binning = Binning::new(9, 36);
            let gonio = Gonio::new(mesh, &grid, effects, gold.clone(), 3, binning, 11);
            let inc = Incident {
                theta_i_deg: 75.0,
                phi_i_deg: 20.0,
            };
            let rays = 3 * CHUNK + 100;
            let got = gonio.run_incident(2, inc, rays, &|_| {});

            // Reference: the same starts, each path traced to its end before the next.
            let wi = direction(75f64.to_radians(), 20f64.to_radians());
            let lit = (!shadowing).then(|| gonio.lit_facets(wi));
            let ctx = PathContext {
                grid: &grid,
                normals: &gonio.normals,
                effects: &gonio.effects,
                fresnel: &gonio.fresnel,
                binning,
                facet: FacetModel::Mirror,
            };
            let mut want = Tally::new(binning, 3, 8);
            let mut segments = 0;
            let points = StartPoints::new(Sampling::Independent, rays, 1, 11, 2);
            let starts = gonio.starts(2, 0, rays, lit.as_ref(), &points);
            let (zmin, zmax) = grid.height_range();
            let z_top = zmax + (1e-6 * (zmax - zmin)).max(1e-9);
            for (c, chunk) in starts.chunks(CHUNK as usize).enumerate() {
                let mut r = rng::stream(11, rng::tag::BEAM, &[2, c as u64]);
                for s in chunk {
                    let mut st = PathStats::default();
                    let mut w = [0.0; 3];
                    let end = match &lit {
                        None => {
                            w.fill(1.0);
                            let o = DVec3::new(s.a, s.b, z_top);
                            st.segments += 1;
                            match grid.closest(o, -wi, None).0 {
                                Outcome::Hit(h) => {
                                    ctx.bounce_loop(h.p, -wi, h.facet, h.n, &mut w, &mut st)
                                }
                                _ => End::Leaked,
                            }
                        }
                        Some(l) => {
                            w.fill(l.weight);
                            let t = (s.key >> 32) as usize;
                            let [a, b, c] = mesh.corners(t);
                            let su = r.random::<f64>().sqrt();
                            let v: f64 = r.random();
                            let p = a * (1.0 - su) + b * (su * (1.0 - v)) + c * (su * v);
                            let facet = FacetRef {
                                tri: t as u32,
                                shift: [0, 0],
                            };
                            ctx.bounce_loop(p, -wi, facet, mesh.normal(t), &mut w, &mut st)
                        }
                    };
                    segments += st.segments;
                    want.counters.launched += 1;
                    match end {
                        End::Escaped { bin, bounces } => {
                            want.add_escaped(bin as usize, bounces, &w)
                        }
                        End::Terminated => want.counters.terminated += 1,
                        End::Leaked => want.counters.leaked += 1,
                        End::Invalid => want.counters.invalid += 1,
                    }
                }
            }
            assert!(
                want.counters.escaped > rays / 2,
                "too few escapes to be a test"
            );
            assert_eq!(got.segments, segments, "shadowing {shadowing}");
            assert_eq!(got.tally.counters, want.counters, "shadowing {shadowing}");
            assert_eq!(got.tally.sum_w, want.sum_w, "shadowing {shadowing}");
            assert_eq!(got.tally.sum_w2, want.sum_w2, "shadowing {shadowing}");
            assert_eq!(got.tally.by_bounce, want.by_bounce, "shadowing {shadowing}");
        }
    }

    /// Drawing the starts in parallel pieces gives the numbers of one sequential stream.
    #[test]
    fn parallel_starts_are_the_sequential_draws() {
        let spec = SurfaceSpec {
            alpha_x: 0.3,
            alpha_y: 0.3,
            correlation_length: 0.2,
            points: 500,
            pattern: Pattern::Jittered,
            realizations: 1,
            spectrum: crate::surface::Spectrum::Gaussian,
            orientation_deg: 0.0,
            heightmap: None,
        };
        let surface = build_surface(&spec, 2).unwrap();
        let grid = Grid::build(&surface.mesh);
        let fresnel = Fresnel::None {
            reflectance: vec![1.0],
        };
        let gonio = Gonio::new(
            &surface.mesh,
            &grid,
            Effects {
                shadowing: true,
                masking: true,
                max_bounces: 4,
            },
            fresnel,
            1,
            Binning::new(9, 36),
            4,
        );
        let n = 2 * CHUNK + 5;
        let points = StartPoints::new(Sampling::Independent, 2 * BATCH_RAYS, 1, 4, 3);
        let got = gonio.starts(3, 1, n, None, &points);
        let mut r = rng::stream(4, rng::tag::STARTS, &[3, 1]);
        let mut want: Vec<(f64, f64)> = (0..n).map(|_| (r.random(), r.random())).collect();
        let mut got: Vec<(f64, f64)> = got.iter().map(|s| (s.a, s.b)).collect();
        want.sort_by(|x, y| x.partial_cmp(y).unwrap());
        got.sort_by(|x, y| x.partial_cmp(y).unwrap());
        assert_eq!(got, want);
    }
}
