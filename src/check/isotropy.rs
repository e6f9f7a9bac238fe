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

use super::{Context, Line, Status, fmt_p, stats_err};
use crate::error::Result;
use crate::mesh::Mesh;
use crate::report::IncidentResult;
use crate::scene::Effects;
use crate::stats::{
    Chi2Test, Estimates, SIGNIFICANCE, StatsError, WeightedOptions, chi2_difference, sidak_level,
};
use crate::trace::Grid;

/// Incident polar angles (degrees).
pub const THETA_I: [f64; 2] = [40.0, 70.0];
/// Table resolution (θ, φ bins): 10° columns.
pub const BINS: (usize, usize) = (18, 36);
/// Mixed into the seed of the rotated surface's runs.
const ROTATED_SEED: u64 = 0x0090_DE60_0000_0007;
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

/// χ² of `a`'s table against `b`'s rotated by 90° (b's column c + 9 against a's column c).
/// `Err` when it cannot be made (no bin pair rests on enough paths, e.g. on a flat mesh).
pub fn rotated_difference(
    a: &IncidentResult,
    b: &IncidentResult,
) -> std::result::Result<Chi2Test, StatsError> {
    let (nt, np) = BINS;
    let shift = np / 4;
    let idx_a: Vec<usize> = (0..nt * np).collect();
    let idx_b: Vec<usize> = idx_a
        .iter()
        .map(|&k| (k / np) * np + (k % np + shift) % np)
        .collect();
    let pick = |t: &crate::table::Tally, idx: &[usize]| {
        (
            idx.iter().map(|&k| t.brdf(k, 0)).collect::<Vec<_>>(),
            idx.iter().map(|&k| t.brdf_stderr(k, 0)).collect::<Vec<_>>(),
            idx.iter().map(|&k| t.rays[k]).collect::<Vec<_>>(),
        )
    };
    let (va, sa, ra) = pick(&a.tally, &idx_a);
    let (vb, sb, rb) = pick(&b.tally, &idx_b);
    chi2_difference(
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
        };
        let (s, _, _) = crate::pipeline::build_surface(&spec, 5).unwrap();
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
