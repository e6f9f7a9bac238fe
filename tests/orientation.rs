//! `surface.orientation_deg`: a surface whose anisotropy axes are turned by θ, lit from φi = θ,
//! gives the table of the unturned surface lit from φi = 0, turned by θ.
//!
//! One tile is not its ensemble (a finite tile has its own random anisotropy and facet
//! structure, which a high ray count resolves), so the claim is tested on ensembles: R tiles
//! of each, independent seeds. The statistic is Σ over bins of (m₁ − m₂)²/(v₁/R + v₂/R), the
//! χ²-like sum of squared differences of the two ensembles' bin means over their standard
//! errors; its reference distribution is that of random re-splits of the 2R tables into two
//! groups of R (under the claim the 2R tables are exchangeable), since the bins of one tile are
//! correlated and the ensembles' errors are estimated from R values. Significance 0.01, seeds
//! fixed below; a control with the axes turned the wrong way must be rejected at the same level.

use microsurf::report::IncidentResult;
use microsurf::run::check::isotropy::split_statistic;
use microsurf::run::pipeline::{no_progress, simulate};
use microsurf::scene::Scene;
use rand::SeedableRng;
use rand::seq::SliceRandom;

/// Tiles per ensemble.
const R: usize = 12;
/// θ, φ bins of the tables: 15° columns, so a turn of 30° is two columns.
const BINS: (usize, usize) = (9, 24);
const SIGNIFICANCE: f64 = 0.01;
const SPLITS: usize = 999;

/// R one-tile runs of a surface (αx, αy) = (0.5, 0.2) turned by `orientation`, lit from
/// (40°, `phi_i`), seeds `seed0 + k`.
fn ensemble(orientation: f64, phi_i: f64, seed0: u64) -> Vec<IncidentResult> {
    (0..R as u64)
        .map(|k| {
            let text = format!(
                "seed = {}\n[surface]\nalpha_x = 0.5\nalpha_y = 0.2\norientation_deg = \
                 {orientation}\npoints = 16384\n[effects]\nmax_bounces = 8\n\
                 [material]\nchannels = [\"y\"]\n[beam]\nrays = 60000\ntheta_i_deg = [40]\n\
                 phi_i_deg = [{phi_i}]\n[table]\ntheta_bins = {}\nphi_bins = {}\n",
                seed0 + k,
                BINS.0,
                BINS.1
            );
            let scene = Scene::from_toml_str(&text, "<test>").unwrap();
            let mut out = simulate(&scene, &no_progress).unwrap();
            out.report.incidents.remove(0)
        })
        .collect()
}

/// The permutation p-value of `a`'s tables against `b`'s, `b`'s column c + `shift` read as
/// `a`'s column c, over bins with at least 100 paths in all.
fn p_value(a: &[IncidentResult], b: &[IncidentResult], shift: usize, seed: u64) -> f64 {
    let (nt, np) = BINS;
    let at = |i: usize| (i / np) * np + (i % np + shift) % np;
    let mut tables = Vec::new();
    let mut rays = vec![0u64; nt * np];
    for t in a {
        tables.push((0..nt * np).map(|i| t.brdf(i, 0)).collect::<Vec<_>>());
        for (i, r) in rays.iter_mut().enumerate() {
            *r += t.tally.rays[i];
        }
    }
    for t in b {
        tables.push((0..nt * np).map(|i| t.brdf(at(i), 0)).collect::<Vec<_>>());
        for (i, r) in rays.iter_mut().enumerate() {
            *r += t.tally.rays[at(i)];
        }
    }
    let bins: Vec<usize> = (0..nt * np).filter(|&i| rays[i] >= 100).collect();
    assert!(bins.len() > 50, "{} bins to judge", bins.len());
    let mut group: Vec<bool> = (0..2 * R).map(|i| i >= R).collect();
    let observed = split_statistic(&tables, &group, &bins);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let above = (0..SPLITS)
        .filter(|_| {
            group.shuffle(&mut rng);
            split_statistic(&tables, &group, &bins) >= observed
        })
        .count();
    (1 + above) as f64 / (1 + SPLITS) as f64
}

#[test]
fn a_turned_surface_gives_the_turned_table() {
    let unturned = ensemble(0.0, 0.0, 100);
    let turned = ensemble(30.0, 30.0, 200);
    // 30° is two 15° columns: the turned table's column c + 2 is the unturned one's column c.
    let p = p_value(&unturned, &turned, 2, 7);
    eprintln!("turned by 30° against unturned: p = {p}");
    assert!(p >= SIGNIFICANCE, "turned by 30° against unturned: p = {p}");
    // The axes turned the other way (θ = −30°, lit from φi = 30°: 60° from the αx axis)
    // scatter differently, and the same test rejects them.
    let wrong = ensemble(-30.0, 30.0, 300);
    let p = p_value(&unturned, &wrong, 2, 8);
    eprintln!("turned the wrong way: p = {p}");
    assert!(p < SIGNIFICANCE, "the wrong turn was not rejected: p = {p}");
}

#[test]
fn a_quarter_turn_swaps_the_axes_on_the_lattice() {
    // At 90° the axes map the wave-vector lattice onto itself: αx along y and αy along −x, and
    // every alpha exact, as for the unturned field.
    let spec = |o: f64| {
        Scene::from_toml_str(
            &format!(
                "[surface]\nalpha_x = 0.4\nalpha_y = 0.1\norientation_deg = {o}\npoints = 65536\n"
            ),
            "<test>",
        )
        .unwrap()
    };
    for o in [90.0, 30.0, -75.0] {
        let s = spec(o);
        let built = microsurf::engine::tile::build_surface(s.surface(), 5).unwrap();
        let f = &built.field;
        assert!(
            (f.alpha_x() / 0.4 - 1.0).abs() < 1e-12,
            "{o}: {}",
            f.alpha_x()
        );
        assert!(
            (f.alpha_y() / 0.1 - 1.0).abs() < 1e-12,
            "{o}: {}",
            f.alpha_y()
        );
        // The facets' principal axis follows the turn (to the realisation's few degrees).
        let axis = built.report.orientation_deg_measured.unwrap();
        let gap = (axis - o + 90.0).rem_euclid(180.0) - 90.0;
        assert!(
            gap.abs() <= 4.0 * f.axis_sigma_deg() + 0.5,
            "{o}: the mesh's axis is at {axis}"
        );
        // Along x the turned surface has α = √(cos²θ αx² + sin²θ αy²) (less the realisation's
        // small cross term and the mesh's few per cent).
        let (c, sn) = (o.to_radians().cos(), o.to_radians().sin());
        let along_x = (c * c * 0.16 + sn * sn * 0.01).sqrt();
        let mesh = built.mesh.slope_stats();
        assert!(
            (mesh.alpha_x / along_x - 1.0).abs() < 0.1,
            "{o}: αx on the mesh {} against {along_x}",
            mesh.alpha_x
        );
    }
}

#[test]
fn orientation_is_checked() {
    for (text, says) in [
        ("alpha = 0.3\norientation_deg = 20", "isotropic"),
        (
            "alpha_x = 0.3\nalpha_y = 0.1\norientation_deg = 181",
            "-180 to 180",
        ),
        (
            "alpha_x = 0.3\nalpha_y = 0.1\norientation_deg = nan",
            "-180 to 180",
        ),
    ] {
        let e = Scene::from_toml_str(&format!("[surface]\n{text}\n"), "<test>")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("surface.orientation_deg") && e.contains(says),
            "{e}"
        );
    }
}
