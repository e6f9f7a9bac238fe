//! The whole job: scene → realizations (each a tile: heightfield → mesh → grid) → beams →
//! report.

use crate::error::{Error, Result};
use crate::gonio::Gonio;
use crate::mesh::Mesh;
use crate::report::partial::PartialRun;
use crate::report::{IncidentResult, RunReport};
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
/// tallies: per incident direction the sums over every realization, the ensemble's means and
/// spreads, and the realization being added; and every realization's own tallies, which a run
/// that can be checkpointed (the command line's) keeps until its end.
pub fn estimate_memory(scene: &Scene) -> u64 {
    let p = scene.surface.points as u64;
    let bins = (scene.table.theta_bins * scene.table.phi_bins) as u64;
    let ch = scene.tally_channels() as u64;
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
        + tally * scene.beam.incident.len() as u64 * scene.surface.realizations.max(1) as u64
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
                "{} points, {} x {} bins x {} channels x {} directions, {} replicates",
                scene.surface.points,
                scene.table.theta_bins,
                scene.table.phi_bins,
                scene.material.channels.len(),
                scene.beam.incident.len(),
                scene.beam.replicates
            ),
            hint: if scene.beam.replicates > 1 {
                "surface.points, the table resolution or beam.replicates (each replicate keeps \
                 a table of its own)"
                    .into()
            } else {
                "surface.points or the table resolution".into()
            },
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
    crate::scene::check_realization_rays(
        "beam.rays",
        scene.beam.rays,
        scene.surface.realizations.max(1),
    )?;
    let mut state = PartialRun::new(scene, true);
    state.timing.threads = threads;
    let all = 0..state.plan.len();
    let out = execute(&mut state, all, report_progress, &mut |_| Ok(false))?;
    let mesh = out.first_mesh.expect("a whole run builds realization 0");
    let report = state
        .finish(start.elapsed().as_secs_f64())
        .expect("every unit of the run was traced");
    Ok(RunOutput { report, mesh })
}

/// How [`execute`] ended.
#[derive(Debug)]
pub struct Executed {
    /// Realization 0's mesh, when it was built.
    pub first_mesh: Option<Mesh>,
    /// True when `after_batch` asked to stop before every unit was traced.
    pub stopped: bool,
}

/// Traces the units `units` of `state`'s run that it does not hold yet, into it: each
/// realization that has such units is built (realization r + 1 while r is traced, so at most two
/// tiles are in memory), and its batches are traced and added one by one. After each batch
/// `after_batch` sees the state and may write it out (a checkpoint) or return true to stop.
/// `progress` is told the rays traced and the rays of `units` in all.
pub fn execute(
    state: &mut PartialRun,
    units: std::ops::Range<u64>,
    progress: Progress<'_>,
    after_batch: &mut (dyn FnMut(&PartialRun) -> Result<bool> + Send),
) -> Result<Executed> {
    let scene = state.scene.clone();
    let plan = state.plan.clone();
    let unit_rays = |r: usize, b: u64| crate::gonio::batch_rays(plan.rays(r), b);
    // The work left, realization by realization: (r, [(d, batch)]).
    let mut todo: Vec<(usize, Vec<(usize, u64)>)> = Vec::new();
    let mut total = 0u64;
    for (r, d, batches) in plan.cells(units) {
        for b in batches {
            if state.has_unit(plan.index(r, d, b)) {
                continue;
            }
            total += unit_rays(r, b);
            match todo.last_mut() {
                Some((last, v)) if *last == r => v.push((d, b)),
                _ => todo.push((r, vec![(d, b)])),
            }
        }
    }
    let build = |r: usize| -> Result<Built> {
        let seed = crate::rng::realization_seed(scene.seed, r);
        let surface = build_surface(&scene.surface, seed)?;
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
    let binning = Binning::new(scene.table.theta_bins, scene.table.phi_bins);
    let mut first_mesh = None;
    let mut done = 0u64;
    let mut next = match todo.first() {
        Some((r, _)) => Some(build(*r)?),
        None => None,
    };
    for k in 0..todo.len() {
        let (r, ref work) = todo[k];
        let b = next.take().expect("built before its turn");
        state.timing.surface_s += b.surface_s;
        state.timing.mesh_s += b.mesh_s;
        state.timing.accel_s += b.accel_s;
        state
            .add_surface(r, &b.surface.report)
            .unwrap_or_else(|e| panic!("realization {r}: {e}"));
        let mut trace_this = |state: &mut PartialRun, done: &mut u64| -> Result<bool> {
            let gonio = Gonio::new(
                &b.surface.mesh,
                &b.grid,
                scene.effects.clone(),
                scene.material.fresnel.clone(),
                scene.material.channels.len(),
                binning,
                b.seed,
            )
            .with_facet(scene.material.facet)
            .with_orders(scene.table.orders)
            .with_sampling(scene.beam.sampling, scene.beam.replicates as usize);
            for &(d, batch) in work {
                let t = Instant::now();
                let before = *done;
                let out = gonio.run_batches(
                    d,
                    scene.beam.incident[d],
                    plan.rays(r),
                    batch..batch + 1,
                    &|n| progress(before + n, total),
                );
                state.timing.trace_s += t.elapsed().as_secs_f64();
                *done += unit_rays(r, batch);
                state
                    .add_batches(r, d, batch..batch + 1, out.tally, out.segments)
                    .unwrap_or_else(|e| panic!("realization {r}: {e}"));
                if after_batch(state)? {
                    return Ok(true);
                }
            }
            Ok(false)
        };
        let (stopped, built) = match todo.get(k + 1) {
            Some(&(r1, _)) => {
                let (stopped, built) = rayon::join(|| trace_this(state, &mut done), || build(r1));
                (stopped?, Some(built?))
            }
            None => (trace_this(state, &mut done)?, None),
        };
        next = built;
        if r == 0 {
            first_mesh = Some(b.surface.mesh);
        }
        if stopped {
            return Ok(Executed {
                first_mesh,
                stopped: true,
            });
        }
    }
    Ok(Executed {
        first_mesh,
        stopped: false,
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
/// with the rays finished so far over every direction. The results hold the material's
/// channels only (`table.orders` is for the run's own tables).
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
    )
    .with_facet(scene.material.facet)
    .with_sampling(scene.beam.sampling, scene.beam.replicates as usize);
    let t_trace = Instant::now();
    let mut incidents = Vec::with_capacity(scene.beam.incident.len());
    for (k, inc) in scene.beam.incident.iter().enumerate() {
        let before = k as u64 * rays;
        incidents.push(gonio.run_incident(k, *inc, rays, &|done| progress(before + done)));
    }
    (incidents, t_trace.elapsed().as_secs_f64())
}
