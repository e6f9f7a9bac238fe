//! Physical properties of the simulated gonioreflectometer that hold exactly.

mod common;

use microsurf::engine::gonio::direction;
use microsurf::engine::tile::build_surface;
use microsurf::run::pipeline::{RunOptions, run};
use microsurf::scene::Incident;
use microsurf::table::Binning;
use statrs::distribution::{ChiSquared, ContinuousCDF};

fn opts() -> RunOptions {
    RunOptions { threads: None }
}

#[test]
fn flat_mirror_reflects_into_one_bin() {
    let mut s = common::parts(
        common::spec(1e-4, 16384),
        common::effects(true, true, 4),
        &[31.0],
        100_000,
        (45, 90),
    );
    s.beam.incident = vec![Incident {
        theta_i_deg: 31.0,
        phi_i_deg: 2.0,
    }];
    let s = s.validate().unwrap();
    let microsurf::RunOutput { report: r, mesh: _ } = run(&s, &opts()).unwrap();
    let t = &r.incidents[0].tally;
    // Mirror direction θo = 31°, φo = 182°: row 15 ([30°, 32°)), column 45 ([180°, 184°)).
    let bin = 15 * 90 + 45;
    let frac = t.sum_w[bin * 3] / t.counters.launched as f64;
    assert!(frac > 0.9999, "mirror bin holds {frac}");
    assert_eq!(t.counters.leaked + t.counters.invalid, 0);
}

#[test]
fn furnace_conserves_energy() {
    // Reflectance 1, masking and shadowing on, 32 bounces: every launched ray either escapes
    // with weight 1 or is terminated, so albedo = 1 − terminated fraction exactly, and for
    // α ≤ 1 almost nothing survives 32 bounces.
    for &alpha in &[0.1, 0.5, 1.0] {
        let s = common::scene(
            common::spec(alpha, 16384),
            common::effects(true, true, 32),
            &[0.0, 60.0, 85.0],
            60_000,
            (9, 36),
        );
        let microsurf::RunOutput { report: r, mesh: _ } = run(&s, &opts()).unwrap();
        for inc in &r.incidents {
            let t = &inc.tally;
            let c = t.counters;
            assert!(c.balanced(), "{c:?}");
            assert_eq!(c.leaked, 0, "alpha {alpha}: {c:?}");
            assert_eq!(c.invalid, 0, "alpha {alpha}: {c:?}");
            let n = c.launched as f64;
            let term = c.terminated as f64 / n;
            for a in t.albedo() {
                assert!(
                    (a - (1.0 - term)).abs() < 1e-12,
                    "alpha {alpha}: albedo {a} vs 1 - {term}"
                );
            }
            assert!(
                term < 1e-3,
                "alpha {alpha} θi {}: terminated {term}",
                inc.incident.theta_i_deg
            );
            let by_bounce: f64 = t.albedo_by_bounce().iter().sum();
            assert!((by_bounce - t.albedo()[0]).abs() < 1e-12);
        }
    }
}

/// With shadowing and masking off and one bounce, each ray reflects off one facet drawn with
/// probability ∝ A·max(0, wi·n), so the bin counts are multinomial with probabilities given
/// exactly by the mesh's own facets. Pearson χ² (cells with expected count < 5 pooled; the
/// below-horizon reflections are one more cell), significance 0.01, seed 7, one test.
#[test]
fn ndf_only_table_matches_the_mesh_half_vector_histogram() {
    let theta_i = 40.0f64;
    let s = common::scene(
        common::spec(0.4, 4096),
        common::effects(false, false, 1),
        &[theta_i],
        300_000,
        (18, 36),
    );
    let microsurf::RunOutput { report: r, mesh: _ } = run(&s, &opts()).unwrap();
    let t = &r.incidents[0].tally;
    let surf = build_surface(s.surface(), s.seed()).unwrap();
    let mesh = &surf.mesh;
    let wi = direction(theta_i.to_radians(), 0.0);
    let binning = Binning::new(18, 36);
    let mut p = vec![0.0; binning.len() + 1];
    let mut total = 0.0;
    for k in 0..mesh.triangles.len() {
        let a = (0.5 * mesh.cross(k).dot(wi)).max(0.0);
        let n = mesh.normal(k);
        let wo = 2.0 * wi.dot(n) * n - wi;
        total += a;
        if wo.z > 0.0 {
            p[binning.bin_of(wo)] += a;
        } else {
            p[binning.len()] += a;
        }
    }
    let n = t.counters.launched as f64;
    let mut obs: Vec<f64> = t.rays.iter().map(|&c| c as f64).collect();
    obs.push(t.counters.terminated as f64);
    let (mut chi2, mut cells, mut pool_o, mut pool_e) = (0.0, 0usize, 0.0, 0.0);
    for (o, pe) in obs.iter().zip(&p) {
        let e = n * pe / total;
        if e < 5.0 {
            pool_o += o;
            pool_e += e;
        } else {
            chi2 += (o - e).powi(2) / e;
            cells += 1;
        }
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        cells += 1;
    }
    let dof = (cells - 1) as f64;
    let pval = ChiSquared::new(dof).unwrap().sf(chi2);
    assert!(cells > 100, "too few cells to be a test: {cells}");
    assert!(pval > 0.01, "χ² = {chi2} on {dof} dof, p = {pval}");
    // The BRDF estimate carries the lighting weight Σ A max(0, wi·n)/cos θi.
    let bin = (0..binning.len())
        .max_by(|&a, &b| p[a].total_cmp(&p[b]))
        .unwrap();
    let exact = p[bin] / wi.z / binning.projected_solid_angle(bin / 36);
    let est = t.brdf(bin, 0);
    assert!(
        (est - exact).abs() < 4.0 * t.brdf_stderr(bin, 0),
        "{est} vs {exact}"
    );
}
