//! Build budget: sample points → periodic Delaunay mesh with heights → grid (the path
//! `microsurf run` takes), for a given point count. Prints the median over repeats of each stage and of the total, and the peak memory
//! of the process (VmHWM) at the end.
//!
//! cargo bench --bench build -- [POINTS] [REPEATS] [THREADS]
//! (defaults: 1 000 000 points, 3 repeats, all cores; α = 0.3, ℓ = 0.05, jittered)

use microsurf::engine::tile::build_surface;
use microsurf::engine::trace::Grid;
use microsurf::scene::{Pattern, SurfaceSpec};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let arg = |i: usize, d: u64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let n = arg(0, 1_000_000) as usize;
    let repeats = arg(1, 3) as usize;
    let threads = arg(2, 0) as usize;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let spec = SurfaceSpec {
        alpha_x: 0.3,
        alpha_y: 0.3,
        correlation_length: 0.05,
        points: n,
        pattern: Pattern::Jittered,
        realizations: 1,
        spectrum: microsurf::scene::Spectrum::Gaussian,
        orientation_deg: 0.0,
        heightmap: None,
    };
    let mut stages: Vec<[f64; 4]> = Vec::new();
    pool.install(|| {
        for _ in 0..repeats {
            let t0 = Instant::now();
            let surface = build_surface(&spec, 1).unwrap();
            let (surface_s, mesh_s) = (surface.timing.surface_s, surface.timing.mesh_s);
            let t1 = Instant::now();
            let grid = Grid::build(&surface.mesh);
            let t2 = Instant::now();
            std::hint::black_box(&grid);
            let s = |a: Instant, b: Instant| (b - a).as_secs_f64();
            stages.push([surface_s, mesh_s, s(t1, t2), s(t0, t2)]);
        }
    });
    let names = ["spectrum, points", "mesh + heights", "grid", "total"];
    println!(
        "{n} points, {} threads, median of {repeats}:",
        pool.current_num_threads()
    );
    for (k, name) in names.iter().enumerate() {
        println!(
            "  {:<18} {:>8.3} s",
            name,
            median(stages.iter().map(|s| s[k]).collect())
        );
    }
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    if let Some(l) = status.lines().find(|l| l.starts_with("VmHWM")) {
        println!(
            "  peak memory        {}",
            l.trim_start_matches("VmHWM:").trim()
        );
    }
}
