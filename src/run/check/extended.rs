//! An extended light source: every ray draws its own incident direction, uniformly in the
//! projected measure of one table bin (sin²θ and φ uniform), and starts uniformly over the tile
//! above the highest point, like the beam of [`crate::gonio`]. The bin counts are then exactly
//! multinomial, with expectation the bin-to-bin transfer
//! ∫_A ∫_B f(wi, wo) cos θi cos θo dωi dωo / Ω⊥_A, so their standard errors are the
//! multinomial ones. Reflectance 1, masking and shadowing on; the path is the simulator's own
//! ([`crate::gonio::path::PathContext::bounce_loop`]).

use crate::gonio::path::{End, PathContext, PathStats};
use crate::mesh::Mesh;
use crate::rng;
use crate::scene::{Effects, Fresnel};
use crate::table::Binning;
use crate::trace::{Grid, Outcome};
use glam::DVec3;
use rand::RngExt;
use rayon::prelude::*;

/// Rays per work item.
const CHUNK: u64 = 8192;

/// Ray counts of one extended-source run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BinCounts {
    /// Rays launched: the multinomial's trial count, the denominator of every bin's estimate.
    pub launched: u64,
    /// Escaped paths per outgoing bin.
    pub rays: Vec<u64>,
    /// Paths lost through the mesh: the first ray missed the surface, or a path crossed a facet
    /// from behind or fell below the lowest point (0 on a sound mesh).
    pub leaked: u64,
    /// Paths abandoned because a position, direction or weight became non-finite.
    pub invalid: u64,
}

impl BinCounts {
    /// Bin-to-bin BRDF estimate of bin `b` and its standard error (1/sr).
    pub fn brdf(&self, binning: &Binning, b: usize) -> (f64, f64) {
        let n = self.launched as f64;
        let p = self.rays[b] as f64 / n;
        let o = binning.projected_solid_angle(b / binning.phi_bins);
        (p / o, (p * (1.0 - p) / n).sqrt() / o)
    }
}

/// Traces `rays` rays with light spread over bin `light_bin` of `binning`; `index` selects the
/// random streams.
#[allow(clippy::too_many_arguments)]
pub fn run(
    mesh: &Mesh,
    grid: &Grid,
    max_bounces: u32,
    binning: Binning,
    light_bin: usize,
    rays: u64,
    seed: u64,
    index: u64,
) -> BinCounts {
    let normals: Vec<DVec3> = (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect();
    let effects = Effects {
        shadowing: true,
        masking: true,
        max_bounces,
    };
    let fresnel = Fresnel::None {
        reflectance: vec![1.0],
    };
    let ctx = PathContext {
        grid,
        normals: &normals,
        effects: &effects,
        fresnel: &fresnel,
        binning,
        facet: crate::gonio::FacetModel::Mirror,
    };
    let (t0, t1) = binning.theta_edges(light_bin / binning.phi_bins);
    let (p0, p1) = binning.phi_edges(light_bin % binning.phi_bins);
    let (s0, s1) = (t0.sin().powi(2), t1.sin().powi(2));
    let (zmin, zmax) = grid.height_range();
    let z_top = zmax + (1e-6 * (zmax - zmin)).max(1e-9);
    let parts: Vec<BinCounts> = (0..rays.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut r = rng::stream(seed, rng::tag::CHECK, &[2 << 32 | index, c]);
            let mut out = BinCounts {
                launched: 0,
                rays: vec![0; binning.len()],
                leaked: 0,
                invalid: 0,
            };
            let mut st = PathStats::default();
            let mut w = [1.0f64];
            for _ in 0..CHUNK.min(rays - c * CHUNK) {
                out.launched += 1;
                let s = s0 + (s1 - s0) * r.random::<f64>();
                let phi = p0 + (p1 - p0) * r.random::<f64>();
                let (st_, ct) = (s.sqrt(), (1.0 - s).max(0.0).sqrt());
                let wi = DVec3::new(st_ * phi.cos(), st_ * phi.sin(), ct);
                let o = DVec3::new(r.random(), r.random(), z_top);
                w[0] = 1.0;
                let end = match grid.closest(o, -wi, None).0 {
                    Outcome::Hit(h) => ctx.bounce_loop(h.p, -wi, h.facet, h.n, &mut w, &mut st),
                    Outcome::Escaped | Outcome::Leaked => End::Leaked,
                };
                match end {
                    End::Escaped { bin, .. } => out.rays[bin as usize] += 1,
                    End::Terminated => {}
                    End::Leaked => out.leaked += 1,
                    End::Invalid => out.invalid += 1,
                }
            }
            out
        })
        .collect();
    let mut total = BinCounts {
        launched: 0,
        rays: vec![0; binning.len()],
        leaked: 0,
        invalid: 0,
    };
    for p in parts {
        total.launched += p.launched;
        total.leaked += p.leaked;
        total.invalid += p.invalid;
        for (a, b) in total.rays.iter_mut().zip(&p.rays) {
            *a += b;
        }
    }
    total
}
