//! What each effect costs: one surface, one incident direction, the tracer run with effect
//! sets switched on one after another. Prints the median over repeats of rays/s and ray
//! segments/s, and each set's time relative to the NDF-only set (median of per-repeat ratios;
//! each repeat runs every set once, in turn).
//!
//! cargo bench --bench effects -- [POINTS] [RAYS] [REPEATS] [THREADS]
//! (defaults: 1 000 000 points, 400 000 rays, 5 repeats, all cores; α = 0.3, θi = 45°)

use microsurf::engine::gonio::Gonio;
use microsurf::engine::tile::build_surface;
use microsurf::engine::trace::Grid;
use microsurf::scene::{Effects, Fresnel, Incident, Pattern, SurfaceSpec};
use microsurf::table::Binning;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let arg = |i: usize, d: u64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let points = arg(0, 1_000_000) as usize;
    let rays = arg(1, 400_000);
    let repeats = arg(2, 5) as usize;
    let threads = arg(3, 0) as usize;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let spec = SurfaceSpec {
        alpha_x: 0.3,
        alpha_y: 0.3,
        correlation_length: 0.05,
        points,
        pattern: Pattern::Jittered,
        realizations: 1,
        spectrum: microsurf::scene::Spectrum::Gaussian,
        orientation_deg: 0.0,
        heightmap: None,
    };
    pool.install(|| {
        let t0 = Instant::now();
        let surface = build_surface(&spec, 1).unwrap();
        let t1 = Instant::now();
        let grid = Grid::build(&surface.mesh);
        let t2 = Instant::now();
        println!(
            "surface: {points} points, {} triangles; surface+mesh {:.2} s, grid {:.2} s ({} cells/axis, {:.2} refs/cell, {} MiB), threads {}",
            surface.mesh.triangles.len(),
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            grid.cells_per_axis(),
            grid.refs_per_cell(),
            grid.memory_bytes() >> 20,
            rayon::current_num_threads()
        );
        let white = |n: usize| Fresnel::None { reflectance: vec![1.0; n] };
        let gold = |n: usize| Fresnel::Conductor { preset: None, eta: vec![0.143; n], k: vec![3.98; n] };
        let sets: Vec<(&str, Effects, Fresnel, usize)> = vec![
            ("ndf only", Effects { shadowing: false, masking: false, max_bounces: 1 }, white(1), 1),
            ("+shadowing", Effects { shadowing: true, masking: false, max_bounces: 1 }, white(1), 1),
            ("+masking", Effects { shadowing: true, masking: true, max_bounces: 1 }, white(1), 1),
            ("+bounces (32)", Effects { shadowing: true, masking: true, max_bounces: 32 }, white(1), 1),
            ("+fresnel, 3 ch", Effects { shadowing: true, masking: true, max_bounces: 32 }, gold(3), 3),
            ("+fresnel, 16 ch", Effects { shadowing: true, masking: true, max_bounces: 32 }, gold(16), 16),
        ];
        let inc = Incident { theta_i_deg: 45.0, phi_i_deg: 0.0 };
        // Every repeat runs each set once, in turn, so that a drift in the machine's speed
        // falls on all sets alike; each set's figure is its median over the repeats, and its
        // cost relative to NDF-only is the median of the per-repeat ratios.
        let gonios: Vec<(&str, Gonio)> = sets
            .into_iter()
            .map(|(name, eff, fr, ch)| {
                (name, Gonio::new(&surface.mesh, &grid, eff, fr, ch, Binning::new(45, 90), 1))
            })
            .collect();
        let mut times = vec![Vec::new(); gonios.len()];
        let mut segs = vec![0; gonios.len()];
        for _ in 0..repeats {
            for (k, (_, gonio)) in gonios.iter().enumerate() {
                let t = Instant::now();
                let r = gonio.run_incident(0, inc, rays, &|_| {});
                times[k].push(t.elapsed().as_secs_f64());
                segs[k] = r.segments;
                assert_eq!(r.tally.counters.leaked + r.tally.counters.invalid, 0);
            }
        }
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        println!("{:<18} {:>12} {:>12} {:>14} {:>10}", "effects", "median s", "M rays/s", "M segments/s", "x ndf-only");
        for (k, (name, _)) in gonios.iter().enumerate() {
            let med = median(times[k].clone());
            let ratio = median(times[k].iter().zip(&times[0]).map(|(t, b)| t / b).collect());
            println!(
                "{:<18} {:>12.4} {:>12.3} {:>14.3} {:>10.2}",
                name,
                med,
                rays as f64 / med / 1e6,
                segs[k] as f64 / med / 1e6,
                ratio
            );
        }
    });
}
