//! microsurf's tracer against Embree (and Mitsuba 3) on the same mesh and the same rays.
//!
//! cargo bench --bench peer -- OUT_DIR [POINTS] [RAYS] [REPEATS]
//! (defaults: 1 000 000 points, 200 000 beam rays, 5 repeats; α = 0.3, θi = 45°, masking,
//! shadowing, 32 bounces.)
//!
//! Writes to OUT_DIR: surface.ply (the tile), rays.npy (float32, N × 6: origin, direction of
//! every ray segment a simulation of the beam traces: beam rays and every bounce, in the order
//! microsurf traces them; a ray leaving a facet starts 2e-5 along its direction, since Embree
//! cannot exclude the facet it leaves), hits.npy (float64, N × 2: the triangle microsurf hits, −1 for none,
//! and t), and microsurf.json with the medians of
//! - `simulation_segments_per_s`: the full simulation (beam rays, every bounce, Fresnel-free
//!   binning and tallies) in ray segments per second of wall time;
//! - `closest_hit_per_s`: microsurf's bare closest-hit queries on exactly the rays of rays.npy,
//!   in that order, and `closest_hit_shuffled_per_s` in a random order.
//!
//! benches/peers/embree_bench.py then times Embree on the same files and prints the ratios.

use glam::DVec3;
use microsurf::engine::gonio::{Gonio, direction};
use microsurf::engine::rng;
use microsurf::engine::tile::build_surface;
use microsurf::engine::trace::{FacetRef, Grid, LIFT, Outcome};
use microsurf::scene::{Effects, Fresnel, Incident, Pattern, SurfaceSpec};
use microsurf::table::Binning;
use rand::RngExt;
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

fn write_npy(path: &Path, descr: &str, cols: usize, bytes: &[u8], rows: usize) {
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    f.write_all(b"\x93NUMPY\x01\x00").unwrap();
    f.write_all(&(header.len() as u16).to_le_bytes()).unwrap();
    f.write_all(header.as_bytes()).unwrap();
    f.write_all(bytes).unwrap();
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let out = Path::new(
        args.first()
            .expect("usage: peer OUT_DIR [POINTS] [RAYS] [REPEATS]"),
    );
    let arg = |i: usize, d: u64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let points = arg(1, 1_000_000) as usize;
    let rays = arg(2, 200_000);
    let repeats = arg(3, 5) as usize;
    std::fs::create_dir_all(out).unwrap();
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
    let surface = build_surface(&spec, 1).unwrap();
    let mesh = &surface.mesh;
    let grid = Grid::build(mesh);
    let effects = Effects {
        shadowing: true,
        masking: true,
        max_bounces: 32,
    };
    let inc = Incident {
        theta_i_deg: 45.0,
        phi_i_deg: 0.0,
    };
    let threads = rayon::current_num_threads();

    // 1. The full simulation.
    let gonio = Gonio::new(
        mesh,
        &grid,
        effects.clone(),
        Fresnel::None {
            reflectance: vec![1.0],
        },
        1,
        Binning::new(45, 90),
        1,
    );
    let mut sim = Vec::new();
    for _ in 0..repeats {
        let t = Instant::now();
        let r = gonio.run_incident(0, inc, rays, &|_| {});
        sim.push(r.segments as f64 / t.elapsed().as_secs_f64());
    }

    // 2. The segments of such a simulation, recorded in tracing order (beam rays sorted along a
    //    Morton curve as the simulation does, each path's bounces after its beam ray).
    let wi = direction(45f64.to_radians(), 0.0);
    let normals: Vec<DVec3> = (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect();
    let (zmin, zmax) = grid.height_range();
    let z_top = zmax + (1e-6 * (zmax - zmin)).max(1e-9);
    let mut r = rng::stream(1, rng::tag::TEST, &[45]);
    let mut starts: Vec<(u32, f64, f64)> = (0..rays)
        .map(|_| {
            let (a, b): (f64, f64) = (r.random(), r.random());
            let q = |x: f64| ((x * 65536.0) as u32).min(65535);
            (microsurf::engine::mesh::periodic::morton(q(a), q(b)), a, b)
        })
        .collect();
    starts.sort_by_key(|s| s.0);
    let mut segs: Vec<(DVec3, DVec3, Option<FacetRef>)> = Vec::new();
    for &(_, a, b) in &starts {
        let (mut o, mut d, mut ex) = (DVec3::new(a, b, z_top), -wi, None);
        for _ in 0..=effects.max_bounces {
            segs.push((o, d, ex));
            let (hit, _) = grid.closest(o, d, ex);
            let Outcome::Hit(h) = hit else { break };
            let mut p = h.p;
            let n = normals[h.facet.tri as usize];
            d = (d - 2.0 * d.dot(n) * n).normalize();
            let f = p.floor();
            p.x -= f.x;
            p.y -= f.y;
            p.z += LIFT;
            ex = Some(FacetRef {
                tri: h.facet.tri,
                shift: [h.facet.shift[0] - f.x as i64, h.facet.shift[1] - f.y as i64],
            });
            o = p;
        }
    }
    let n = segs.len();
    let mut ray_bytes = Vec::with_capacity(n * 24);
    for (o, d, ex) in &segs {
        // Embree has no facet exclusion: a ray leaving a facet starts 2e-5 along its direction,
        // clear of the f32 rounding of its origin (6e-8 at coordinates near 1).
        let o = if ex.is_some() { *o + *d * 2e-5 } else { *o };
        for v in [o.x, o.y, o.z, d.x, d.y, d.z] {
            ray_bytes.extend_from_slice(&(v as f32).to_le_bytes());
        }
    }

    // 3. Bare closest-hit queries on exactly those rays, in parallel like the simulation.
    let run = |order: &[usize]| -> (f64, Vec<(f64, f64)>) {
        let t = Instant::now();
        let hits: Vec<(f64, f64)> = order
            .par_chunks(8192)
            .flat_map_iter(|c| {
                c.iter().map(|&i| {
                    let (o, d, ex) = segs[i];
                    match grid.closest(o, d, ex).0 {
                        Outcome::Hit(h) => (h.facet.tri as f64, h.t),
                        _ => (-1.0, f64::INFINITY),
                    }
                })
            })
            .collect();
        (n as f64 / t.elapsed().as_secs_f64(), hits)
    };
    let ordered: Vec<usize> = (0..n).collect();
    let mut shuffled = ordered.clone();
    let mut r = rng::stream(2, rng::tag::TEST, &[]);
    for i in (1..n).rev() {
        shuffled.swap(i, r.random_range(0..=i));
    }
    let mut coherent = Vec::new();
    let mut random = Vec::new();
    let mut hits = Vec::new();
    for _ in 0..repeats {
        let (rate, h) = run(&ordered);
        coherent.push(rate);
        hits = h;
        random.push(run(&shuffled).0);
    }
    let mut hit_bytes = Vec::with_capacity(n * 16);
    for (tri, t) in &hits {
        hit_bytes.extend_from_slice(&tri.to_le_bytes());
        hit_bytes.extend_from_slice(&t.to_le_bytes());
    }
    // Files are written after all timing, so that the kernel's write-back of them does not
    // run during it.
    let mut ply = std::io::BufWriter::new(std::fs::File::create(out.join("surface.ply")).unwrap());
    microsurf::io::ply::write_surface_ply(mesh, &mut ply).unwrap();
    drop(ply);
    write_npy(&out.join("rays.npy"), "<f4", 6, &ray_bytes, n);
    write_npy(&out.join("hits.npy"), "<f8", 2, &hit_bytes, n);
    let json = format!(
        "{{\n  \"points\": {points},\n  \"triangles\": {},\n  \"beam_rays\": {rays},\n  \"segments\": {n},\n  \"threads\": {threads},\n  \"repeats\": {repeats},\n  \"simulation_segments_per_s\": {},\n  \"closest_hit_per_s\": {},\n  \"closest_hit_shuffled_per_s\": {}\n}}\n",
        mesh.triangles.len(),
        median(sim),
        median(coherent),
        median(random)
    );
    std::fs::write(out.join("microsurf.json"), &json).unwrap();
    print!("{json}");
}
