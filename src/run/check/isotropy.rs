//! Check 7: isotropy.
//!
//! **Simulator (asserted).** The surface rotated by 90° about the normal, (x, y) → (−y, x)
//! (exact: coordinates are multiples of 2⁻²⁶, the same triangles with rotated shifts), lit from
//! φi = 90°, is the original configuration rotated: its table must equal the original's at
//! φi = 0° rotated by 90° (bin (θo, φo) against (θo, φo − 90°); 10° columns map onto columns
//! exactly), up to noise, whatever the surface. χ² of the differences through the standard
//! errors ([`crate::stats::chi2_difference`]), one test per θi, Šidák 0.01 over them. This
//! tests that tracing, the grid and the binning have no preferred axis.
//!
//! **Surface.** The same surface lit from φi = 0° and 90° (the rotation compared the same
//! way). For an anisotropic scene (αx and αy more than 20 % apart) every θi must give
//! p < 1e-6 (asserted). For an isotropic scene the line is INFO: isotropy holds for the
//! *ensemble* of surfaces, not for one finite tile, whose slope distribution has random
//! anisotropy of order 1/√(correlation areas) (≈ 5 % on a tile of 400 correlation areas), and
//! a mesh of flat facets has a spiky BRDF, so a fixed light direction and its rotation read
//! different windows of facet normals. At this check's ray counts both are resolved, so the χ²
//! measures the tile's own structure (measured on the default scene: χ² ≈ 22 per dof), not the
//! simulator's; the rotated-surface test above is the one that judges the simulator.
//!
//! **Ensemble (asserted).** For a scene of R ≥ 2 realizations, isotropy is a property the
//! table must have: φi = 0° on the scene's R tiles against φi = 90° on R independent tiles,
//! rotated, through the ensembles' own standard errors, judged by a permutation test over the
//! 2R realization tables, one test per θi, Šidák 0.01 over them ([`ensemble_tests`]).

use super::{Context, Line, Status, fmt_p, stats_err};
use crate::error::Result;
use crate::mesh::Mesh;
use crate::report::IncidentResult;
use crate::scene::Effects;
use crate::stats::{
    Chi2Test, Estimates, SIGNIFICANCE, StatsError, WeightedOptions, chi2_difference_with_dof,
    sidak_level,
};
use crate::trace::Grid;

/// Incident polar angles (degrees).
pub const THETA_I: [f64; 2] = [40.0, 70.0];
/// Table resolution (θ, φ bins): 10° columns.
pub const BINS: (usize, usize) = (18, 36);
/// Mixed into the seed of the rotated surface's runs.
const ROTATED_SEED: u64 = 0x0090_DE60_0000_0007;
/// Mixed into the seed of the second ensemble (lit from φi = 90°), so that its realizations
/// are independent of the first's.
const SECOND_ENSEMBLE_SEED: u64 = 0x0090_E115_0000_0007;
/// Below this p-value an anisotropic surface counts as detected.
pub const ANISOTROPIC_P: f64 = 1e-6;

/// The mesh rotated by +90° about z, (x, y) → (−y, x), wrapped onto the tile.
pub fn rotate_quarter(mesh: &Mesh) -> Mesh {
    // v' = (1 − y, x) for y > 0 and (0, x) for y = 0: offset o = v'.x − (−y) ∈ {0, 1}.
    let offset: Vec<i8> = mesh.vertices.iter().map(|v| i8::from(v.y > 0.0)).collect();
    let vertices = mesh
        .vertices
        .iter()
        .zip(&offset)
        .map(|(v, &o)| glam::DVec3::new(f64::from(o) - v.y, v.x, v.z))
        .collect();
    // Corner R(v + s) = v' − (o, 0) + (−sy, sx).
    let shifts = mesh
        .triangles
        .iter()
        .zip(&mesh.shifts)
        .map(|(t, sh)| std::array::from_fn(|k| [-sh[k][1] - offset[t[k] as usize], sh[k][0]]))
        .collect();
    Mesh {
        vertices,
        triangles: mesh.triangles.clone(),
        shifts,
    }
}

/// The bin of a table lit from φi + 90° that bin `k` of a table lit from φi maps onto under
/// the 90° rotation: the same θ row, the φ column a quarter turn on ([`BINS`]).
fn rotated_bin(k: usize) -> usize {
    let np = BINS.1;
    (k / np) * np + (k % np + np / 4) % np
}

/// χ² of `a`'s table against `b`'s rotated by 90° (b's column c + 9 against a's column c).
/// `Err` when it cannot be made (no bin pair rests on enough paths, e.g. on a flat mesh).
pub fn rotated_difference(
    a: &IncidentResult,
    b: &IncidentResult,
) -> std::result::Result<Chi2Test, StatsError> {
    // An ensemble's errors are estimated on R − 1 degrees of freedom (stats module notes); the
    // check's scenes have independent rays (one replicate).
    let dof = |r: &IncidentResult| crate::table::stderr_dof(r.realizations(), 1);
    let (nt, np) = BINS;
    let idx_a: Vec<usize> = (0..nt * np).collect();
    let idx_b: Vec<usize> = idx_a.iter().map(|&k| rotated_bin(k)).collect();
    // The result's own estimates: an ensemble's mean and spread, or one tile's.
    let pick = |t: &IncidentResult, idx: &[usize]| {
        (
            idx.iter().map(|&k| t.brdf(k, 0)).collect::<Vec<_>>(),
            idx.iter().map(|&k| t.stderr(k, 0)).collect::<Vec<_>>(),
            idx.iter().map(|&k| t.tally.rays[k]).collect::<Vec<_>>(),
        )
    };
    let (va, sa, ra) = pick(a, &idx_a);
    let (vb, sb, rb) = pick(b, &idx_b);
    chi2_difference_with_dof(
        Estimates {
            values: &va,
            stderrs: &sa,
            rays: &ra,
        },
        Estimates {
            values: &vb,
            stderrs: &sb,
            rays: &rb,
        },
        (dof(a), dof(b)),
        &WeightedOptions::default(),
    )
}

fn effects(ctx: &Context) -> Effects {
    Effects {
        shadowing: true,
        masking: true,
        max_bounces: ctx.scene.effects.max_bounces.max(32),
    }
}

/// A test of [`tests`], or why it cannot be made.
pub type Outcome = std::result::Result<Chi2Test, StatsError>;

/// Per θi: (θi, simulator test on the rotated surface, surface test φi 0 vs 90).
pub fn tests(ctx: &Context) -> Vec<(f64, Outcome, Outcome)> {
    let inc: Vec<(f64, f64)> = THETA_I
        .iter()
        .flat_map(|&t| [(t, 0.0), (t, 90.0)])
        .collect();
    let rays = ctx.sizes.isotropy_rays;
    let runs = ctx.simulate(effects(ctx), &inc, rays, BINS);
    let rotated = rotate_quarter(&ctx.surface.mesh);
    let grid = Grid::build(&rotated);
    let inc_rot: Vec<(f64, f64)> = THETA_I.iter().map(|&t| (t, 90.0)).collect();
    // Its own seed, so that its beam streams are independent of the original runs'.
    let rot = ctx.simulate_on(
        &rotated,
        &grid,
        ctx.scene.seed ^ ROTATED_SEED,
        effects(ctx),
        &inc_rot,
        rays,
        BINS,
    );
    (0..THETA_I.len())
        .map(|k| {
            let sim = rotated_difference(&runs[2 * k], &rot[k]);
            let surf = rotated_difference(&runs[2 * k], &runs[2 * k + 1]);
            (THETA_I[k], sim, surf)
        })
        .collect()
}

/// Random splits of the permutation test of [`ensemble_tests`].
pub const PERMUTATIONS: usize = 999;

/// The permutation test of one θi: the observed statistic, the bins it sums over, and its
/// p-value among [`PERMUTATIONS`] random splits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PermutationTest {
    /// Σ over the bins of (m₁ − m₂)²/(v₁/n₁ + v₂/n₂) for the actual split (φi = 0° tiles
    /// against the rotated φi = 90° tiles), dimensionless.
    pub statistic: f64,
    /// Bins summed over: those with at least 100 paths over all 2R tables.
    pub bins: usize,
    /// (1 + splits at least as large as observed)/(1 + [`PERMUTATIONS`]), in (0, 1].
    pub p_value: f64,
}

/// Σ over `bins` of (m₁ − m₂)² / (v₁/n₁ + v₂/n₂): the two groups' means and sample variances
/// of each bin, over the realizations in `group` (true: group 1).
pub fn split_statistic(tables: &[Vec<f64>], group: &[bool], bins: &[usize]) -> f64 {
    bins.iter()
        .map(|&b| {
            let (mut n, mut s, mut q) = ([0.0f64; 2], [0.0f64; 2], [0.0f64; 2]);
            for (t, &g) in tables.iter().zip(group) {
                let k = usize::from(g);
                n[k] += 1.0;
                s[k] += t[b];
                q[k] += t[b] * t[b];
            }
            let m = [s[0] / n[0], s[1] / n[1]];
            let v = [
                (q[0] - s[0] * m[0]).max(0.0) / (n[0] - 1.0),
                (q[1] - s[1] * m[1]).max(0.0) / (n[1] - 1.0),
            ];
            let var = v[0] / n[0] + v[1] / n[1];
            if var > 0.0 {
                (m[0] - m[1]).powi(2) / var
            } else {
                0.0
            }
        })
        .sum()
}

/// For an ensemble scene (R ≥ 2 realizations): per θi, the scene's own R tiles lit from
/// φi = 0° against R independent tiles lit from φi = 90° (rotated by 90°). Isotropy holds for
/// the ensemble, so this is asserted. The statistic is the χ²-like sum of squared
/// differences of the two ensembles' means over their standard errors; its reference
/// distribution comes from [`PERMUTATIONS`] random re-splits of the 2R realization tables
/// into two groups of R (under isotropy the 2R tables are exchangeable), because the bins of
/// one tile are correlated (one patch of facets lights neighbouring bins together) and an
/// ensemble's errors are estimated from R values, so the plain χ² on the bins would be
/// overdispersed (measured on the default scene: χ²/dof 1.04 to 1.34 over seed pairs).
/// Bins with fewer than 100 paths over all 2R tables are left out.
pub fn ensemble_tests(ctx: &Context) -> Result<Vec<(f64, Option<PermutationTest>)>> {
    use rand::seq::SliceRandom;
    let r = ctx.scene.surface.realizations;
    let rays = ctx.sizes.isotropy_rays.max(r as u64);
    let (nt, np) = BINS;
    // Realization k of an ensemble seeded `seed` is the one-tile run seeded
    // realization_seed(seed, k) with its share of the rays.
    let tiles = |seed: u64, phi: f64| -> Result<Vec<Vec<IncidentResult>>> {
        (0..r)
            .map(|k| {
                let inc: Vec<(f64, f64)> = THETA_I.iter().map(|&t| (t, phi)).collect();
                let n = crate::run::pipeline::realization_rays(rays, r, k);
                let mut s = ctx.check_scene(effects(ctx), &inc, n, BINS);
                s.seed = crate::rng::realization_seed(seed, k);
                s.surface.realizations = 1;
                Ok(
                    crate::run::pipeline::simulate(&s, &crate::run::pipeline::no_progress)?
                        .report
                        .incidents,
                )
            })
            .collect()
    };
    let a = tiles(ctx.scene.seed, 0.0)?;
    let b = tiles(ctx.scene.seed ^ SECOND_ENSEMBLE_SEED, 90.0)?;
    let mut out = Vec::new();
    for (k, &theta) in THETA_I.iter().enumerate() {
        // B's column c + 9 against A's column c.
        let rotated = |t: &IncidentResult| -> (Vec<f64>, Vec<u64>) {
            (0..nt * np)
                .map(|i| {
                    let j = rotated_bin(i);
                    (t.brdf(j, 0), t.tally.rays[j])
                })
                .unzip()
        };
        let mut tables = Vec::with_capacity(2 * r);
        let mut rays_per_bin = vec![0u64; nt * np];
        for (set, rotate) in [(&a, false), (&b, true)] {
            for tile in set {
                let (v, n) = if rotate {
                    rotated(&tile[k])
                } else {
                    (
                        (0..nt * np).map(|i| tile[k].brdf(i, 0)).collect(),
                        tile[k].tally.rays.clone(),
                    )
                };
                for (acc, x) in rays_per_bin.iter_mut().zip(n) {
                    *acc += x;
                }
                tables.push(v);
            }
        }
        let bins: Vec<usize> = (0..nt * np)
            .filter(|&i| rays_per_bin[i] >= crate::stats::DEFAULT_MIN_RAYS)
            .collect();
        if bins.is_empty() {
            out.push((theta, None));
            continue;
        }
        let mut group: Vec<bool> = (0..2 * r).map(|i| i >= r).collect();
        let observed = split_statistic(&tables, &group, &bins);
        let mut rng = crate::rng::stream(ctx.scene.seed, crate::rng::tag::CHECK, &[90, k as u64]);
        let above = (0..PERMUTATIONS)
            .filter(|_| {
                group.shuffle(&mut rng);
                split_statistic(&tables, &group, &bins) >= observed
            })
            .count();
        out.push((
            theta,
            Some(PermutationTest {
                statistic: observed,
                bins: bins.len(),
                p_value: (1 + above) as f64 / (1 + PERMUTATIONS) as f64,
            }),
        ));
    }
    Ok(out)
}

/// Runs the isotropy check (see the module docs): one asserted rotated-surface line per θi of
/// [`THETA_I`], one φi 0° against 90° line per θi (asserted only for an anisotropic scene),
/// and for an isotropic ensemble scene the asserted permutation tests. A θi whose χ² cannot be
/// formed is a SKIP line; `Err` only when a run of the ensemble test fails.
pub fn check(ctx: &Context) -> Result<Vec<Line>> {
    let s = &ctx.scene.surface;
    let ratio = s.alpha_x.max(s.alpha_y) / s.alpha_x.min(s.alpha_y);
    let isotropic = s.alpha_x == s.alpha_y;
    let level =
        sidak_level(SIGNIFICANCE, THETA_I.len()).map_err(|e| stats_err("check.isotropy", e))?;
    let mut lines = Vec::new();
    let rows = tests(ctx);
    for (theta, sim, _) in &rows {
        let name = format!("isotropy rotated surface theta_i={theta}");
        let sim = match sim {
            Ok(t) => t,
            Err(e) => {
                lines.push(Line::skip(name, e));
                continue;
            }
        };
        lines.push(Line::assert(
            name,
            format!(
                "chi2 = {:.1} on {} dof, p = {}",
                sim.statistic,
                sim.dof,
                fmt_p(sim.p_value)
            ),
            format!("p >= {} (Sidak 0.01 over {})", fmt_p(level), THETA_I.len()),
            sim.p_value >= level,
        ));
    }
    for (theta, _, t) in &rows {
        let name = format!("isotropy phi_i 0 vs 90 theta_i={theta}");
        let t = match t {
            Ok(t) => t,
            Err(e) => {
                lines.push(Line::skip(name, e));
                continue;
            }
        };
        let stat = format!(
            "chi2 = {:.1} on {} dof, p = {}",
            t.statistic,
            t.dof,
            fmt_p(t.p_value)
        );
        lines.push(if isotropic {
            Line::new(
                name,
                stat + " (this tile's own anisotropy and facet graininess)",
                "-",
                Status::Info,
            )
        } else if ratio >= 1.2 {
            Line::assert(
                name + " (anisotropic)",
                stat,
                format!("p < {ANISOTROPIC_P:e}"),
                t.p_value < ANISOTROPIC_P,
            )
        } else {
            Line::new(name + " (mildly anisotropic)", stat, "-", Status::Info)
        });
    }
    if isotropic && s.realizations > 1 {
        for (theta, t) in ensemble_tests(ctx)? {
            let name = format!(
                "isotropy phi_i 0 vs 90 ensemble of {} theta_i={theta}",
                s.realizations
            );
            lines.push(match t {
                None => Line::skip(name, "no bin rests on 100 paths"),
                Some(t) => Line::assert(
                    name,
                    format!(
                        "sum of squared z = {:.1} over {} bins, permutation p = {:.4} \
                         ({PERMUTATIONS} splits)",
                        t.statistic, t.bins, t.p_value
                    ),
                    format!("p >= {} (Sidak 0.01 over {})", fmt_p(level), THETA_I.len()),
                    t.p_value >= level,
                ),
            });
        }
    }
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Pattern, SurfaceSpec};

    /// Every rotated corner is the original corner rotated by 90°, translated by one integer
    /// vector per triangle, and the rotated facets still cover the tile once.
    #[test]
    fn quarter_rotation_is_exact() {
        let spec = SurfaceSpec {
            alpha_x: 0.3,
            alpha_y: 0.3,
            correlation_length: 0.1,
            points: 1024,
            pattern: Pattern::Jittered,
            realizations: 1,
            spectrum: crate::surface::Spectrum::Gaussian,
            orientation_deg: 0.0,
            heightmap: None,
        };
        let s = crate::tile::build_surface(&spec, 5).unwrap();
        let m = &s.mesh;
        let r = rotate_quarter(m);
        let mut area = 0.0;
        for t in 0..m.triangles.len() {
            let (a, b) = (m.corners(t), r.corners(t));
            let d0 = b[0] - glam::DVec3::new(-a[0].y, a[0].x, a[0].z);
            assert_eq!(d0, d0.round(), "translation is integer");
            for k in 0..3 {
                let rk = glam::DVec3::new(-a[k].y, a[k].x, a[k].z) + d0;
                assert_eq!(b[k], rk, "triangle {t} corner {k}");
            }
            assert!(r.cross(t).z > 0.0, "counter-clockwise");
            area += r.cross(t).z / 2.0;
        }
        assert!((area - 1.0).abs() < 1e-12, "{area}");
        assert!(r.vertices.iter().all(|v| (0.0..1.0).contains(&v.x)));
    }
}
