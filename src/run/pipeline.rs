//! The whole job: scene → realizations (each a tile: heightfield → mesh → grid) → beams →
//! report.

use crate::error::{Error, Result};
use crate::gonio::Gonio;
use crate::mesh::Mesh;
use crate::report::{EnsembleReport, IncidentResult, RealizationReport, RunReport, Timing};
use crate::scene::Scene;
use crate::table::Binning;
use crate::tile::{BYTES_PER_POINT, Surface, available_memory, build_surface};
use crate::trace::Grid;
use std::time::Instant;

/// How to run (not part of the scene: it does not change the result).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads; `None` uses every core. The result is the same for any value.
    pub threads: Option<usize>,
}

/// Told the rays traced so far and the rays in all, as tracing goes (from any worker thread).
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// A [`Progress`] that reports nothing.
pub fn no_progress(_done: u64, _total: u64) {}

/// Bytes per vertex of a finished mesh (vertices, two triangles with their shifts): an
/// ensemble keeps its first realization's mesh for surface.ply while it builds the others.
const MESH_BYTES_PER_POINT: u64 = 100;

/// Rough peak memory of a run, bytes: one realization's triangulation (spade's DCEL and
/// ghosts), mesh and grid, twice for an ensemble (the next realization is built while one is
/// traced; each is dropped once traced), the first realization's mesh of an ensemble, and the
/// tallies: per incident direction the sums over
/// every realization, the ensemble's means and spreads, and the realization being added.
pub fn estimate_memory(scene: &Scene) -> u64 {
    let p = scene.surface.points as u64;
    let bins = (scene.table.theta_bins * scene.table.phi_bins) as u64;
    let ch = scene.material.channels.len() as u64;
    let tally = bins * (ch * 16 + 8);
    let ensemble = bins * ch * 24;
    let (tiles, kept_mesh) = if scene.surface.realizations > 1 {
        (2, p * MESH_BYTES_PER_POINT)
    } else {
        (1, 0)
    };
    let chunk_batch = 64 * crate::gonio::CHUNK * (8 + 8 * ch) * 2;
    tiles * p * BYTES_PER_POINT
        + kept_mesh
        + (2 * tally + ensemble) * scene.beam.incident.len() as u64
        + tally
        + chunk_batch
}

/// Fails with [`Error::TooLarge`] when the run would not fit in memory.
pub fn check_memory(scene: &Scene) -> Result<()> {
    let need = estimate_memory(scene);
    let avail = available_memory()?;
    if need > avail {
        return Err(Error::TooLarge {
            needed_mib: need >> 20,
            available_mib: avail >> 20,
            what: format!(
                "{} points, {} x {} bins x {} channels x {} directions",
                scene.surface.points,
                scene.table.theta_bins,
                scene.table.phi_bins,
                scene.material.channels.len(),
                scene.beam.incident.len()
            ),
            hint: "surface.points or the table resolution".into(),
        });
    }
    Ok(())
}

/// What a run produces.
#[derive(Debug)]
pub struct RunOutput {
    /// Tables, counters, surface statistics and timing of the run.
    pub report: RunReport,
    /// The first realization's mesh (what surface.ply holds).
    pub mesh: Mesh,
}

/// Runs `scene` on a thread pool of its own with `opts.threads` workers. A caller that already
/// runs in a pool (the command line, a sweep, a check) uses [`simulate`] instead.
pub fn run(scene: &Scene, opts: &RunOptions) -> Result<RunOutput> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = opts.threads {
        builder = builder.num_threads(n);
    }
    let pool = builder.build().map_err(|e| {
        Error::field(
            "RunOptions::threads",
            opts.threads.unwrap_or(0),
            format!("a thread count the system can start ({e})"),
        )
    })?;
    pool.install(|| simulate(scene, &no_progress))
}

/// [`run`] on the current thread pool, telling `progress` how far tracing has got: checks
/// memory, then builds and traces every realization.
pub fn simulate(scene: &Scene, progress: Progress<'_>) -> Result<RunOutput> {
    check_memory(scene)?;
    run_in_pool(scene, progress, rayon::current_num_threads())
}

fn run_in_pool(scene: &Scene, report_progress: Progress<'_>, threads: usize) -> Result<RunOutput> {
    let start = Instant::now();
    let spec = &scene.surface;
    let realizations = spec.realizations.max(1);
    crate::scene::check_realization_rays("beam.rays", scene.beam.rays, realizations)?;
    let directions = scene.beam.incident.len() as u64;
    let total = scene.beam.rays * directions;
    let mut timing = Timing {
        threads,
        ..Timing::default()
    };
    let mut incidents: Vec<IncidentResult> = Vec::new();
    let mut members = Vec::with_capacity(realizations);
    let mut first_mesh = None;
    let mut segments = 0u64;
    let mut done_before = 0u64;
    // Realization r + 1 is built (spade triangulates on one thread) while r is traced, so at
    // most two tiles are in memory; each is dropped once traced.
    let build = |r: usize| -> Result<Built> {
        let seed = crate::rng::realization_seed(scene.seed, r);
        let surface = build_surface(spec, seed)?;
        let (surface_s, mesh_s) = (surface.timing.surface_s, surface.timing.mesh_s);
        let t_accel = Instant::now();
        let grid = Grid::build(&surface.mesh);
        Ok(Built {
            seed,
            surface,
            grid,
            surface_s,
            mesh_s,
            accel_s: t_accel.elapsed().as_secs_f64(),
        })
    };
    let mut next = Some(build(0)?);
    for r in 0..realizations {
        let b = next.take().expect("built before its turn");
        timing.surface_s += b.surface_s;
        timing.mesh_s += b.mesh_s;
        timing.accel_s += b.accel_s;
        let rays = realization_rays(scene.beam.rays, realizations, r);
        let progress = |done: u64| report_progress(done_before + done, total);
        let trace_this = || trace_with(scene, b.seed, &b.surface.mesh, &b.grid, rays, &progress);
        let ((res, trace_s), built) = if r + 1 < realizations {
            let (traced, built) = rayon::join(trace_this, || build(r + 1));
            (traced, Some(built?))
        } else {
            (trace_this(), None)
        };
        next = built;
        done_before += rays * directions;
        timing.trace_s += trace_s;
        segments += res.iter().map(|i| i.segments).sum::<u64>();
        if incidents.is_empty() {
            incidents = res;
        } else {
            for (acc, x) in incidents.iter_mut().zip(&res) {
                acc.add_realization(x);
            }
        }
        members.push(RealizationReport {
            index: r,
            seed: b.seed,
            rays,
            surface: b.surface.report,
            albedo: Vec::new(),
        });
        if r == 0 {
            first_mesh = Some(b.surface.mesh);
        }
    }
    for (r, m) in members.iter_mut().enumerate() {
        m.albedo = incidents
            .iter()
            .map(|i| i.ensemble.albedo_of[r].clone())
            .collect();
    }
    timing.total_s = start.elapsed().as_secs_f64();
    timing.rays_per_s = total as f64 / timing.trace_s.max(1e-9);
    timing.segments_per_s = segments as f64 / timing.trace_s.max(1e-9);
    let ensemble = EnsembleReport::new(members);
    let report = RunReport {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scene: scene.clone(),
        surface: ensemble.surface(),
        ensemble,
        timing,
        incidents,
    };
    Ok(RunOutput {
        report,
        mesh: first_mesh.expect("at least one realization"),
    })
}

/// A realization's surface and grid, ready to trace.
struct Built {
    seed: u64,
    surface: Surface,
    grid: Grid,
    surface_s: f64,
    mesh_s: f64,
    accel_s: f64,
}

pub use crate::report::realization_rays;

/// Re-synthesises a run's mesh from its scene (deterministic in the seed), after the memory
/// check every surface build makes ([`crate::tile::check_surface_memory`]): a run.json
/// whose `scene.surface.points` cannot be built here is an [`Error::TooLarge`], not an
/// allocation failure.
pub fn rebuild_mesh(table: &crate::report::RunTable) -> Result<Mesh> {
    Ok(build_surface(&table.scene.surface, table.scene.seed)?.mesh)
}

/// Traces `rays` rays for every incident direction of `scene` against a built surface, with the
/// scene's seed. Returns the results and the tracing wall time in seconds.
pub fn trace(scene: &Scene, mesh: &Mesh, grid: &Grid, rays: u64) -> (Vec<IncidentResult>, f64) {
    trace_with(scene, scene.seed, mesh, grid, rays, &|_| {})
}

/// [`trace`] with the beam's streams drawn from `seed` (a realization's), calling `progress`
/// with the rays finished so far over every direction.
pub fn trace_with(
    scene: &Scene,
    seed: u64,
    mesh: &Mesh,
    grid: &Grid,
    rays: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> (Vec<IncidentResult>, f64) {
    let binning = Binning::new(scene.table.theta_bins, scene.table.phi_bins);
    let gonio = Gonio::new(
        mesh,
        grid,
        scene.effects.clone(),
        scene.material.fresnel.clone(),
        scene.material.channels.len(),
        binning,
        seed,
    );
    let t_trace = Instant::now();
    let mut incidents = Vec::with_capacity(scene.beam.incident.len());
    for (k, inc) in scene.beam.incident.iter().enumerate() {
        let before = k as u64 * rays;
        incidents.push(gonio.run_incident(k, *inc, rays, &|done| progress(before + done)));
    }
    (incidents, t_trace.elapsed().as_secs_f64())
}
