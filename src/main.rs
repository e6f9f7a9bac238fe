use microsurf::scene::*;
fn main() {
    let a: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(0.3);
    let pts: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(262144);
    let scene = Scene {
        seed: 1,
        surface: SurfaceSpec { alpha_x: a, alpha_y: a, correlation_length: 0.05, points: pts, pattern: Pattern::Jittered },
        effects: Effects { shadowing: true, masking: true, max_bounces: 32 },
        material: Material { channels: vec!["r".into(), "g".into(), "b".into()], fresnel: Fresnel::None { reflectance: vec![1.0; 3] } },
        beam: Beam { rays: 500_000, incident: [0.0, 30.0, 60.0, 75.0, 89.0].iter().map(|&t| Incident { theta_i_deg: t, phi_i_deg: 0.0 }).collect() },
        table: TableSpec { theta_bins: 45, phi_bins: 90 },
    };
    let (r, _) = microsurf::pipeline::run(&scene, &microsurf::pipeline::RunOptions { threads: None, progress: true }).unwrap();
    println!("{:?}", r.surface);
    println!("{:?}", r.timing);
    for i in &r.incidents {
        println!("{} {:?} albedo {:?} bounce {:?} skips {} seg {}", i.incident.theta_i_deg, i.tally.counters, i.tally.albedo(), &i.tally.albedo_by_bounce()[..4], i.tally.edge_skips, i.segments);
    }
}
