//! What accuracy costs in time: error measures of a run and the accuracy-versus-time study.
//!
//! The lobe error of a table is energy-weighted: each bin's relative standard error σ_b/f_b
//! counts with the bin's share of the reflected energy P_b = f_b Ω⊥_b,
//! e_rel = √(Σ P_b (σ_b/f_b)² / Σ P_b) over bins with at least two paths (first channel, all
//! incident directions). It falls as 1/√N with the ray count N, so a target error e* takes about
//! t (e_rel/e*)² of tracing.
//!
//! The study needs at least [`MIN_RAYS`] rays per direction (fewer is rejected, naming
//! `beam.rays`), runs each distinct ray count once (rays/64, …, rays rounded down to at least 1
//! ray can repeat below 64 rays), and writes an error it cannot define (no bin holds two paths,
//! or the reference reflects nothing) as an empty field, never `inf` or `NaN`.

use crate::error::Result;
use crate::gonio::{direction, exact};
use crate::report::IncidentResult;
use crate::run::pipeline::trace;
use crate::scene::{Sampling, Scene};
use crate::table::{Binning, Tally};
use crate::tile::{Surface, build_surface};
use crate::trace::Grid;
use std::io::Write;
use std::time::Instant;

/// Energy-weighted relative standard error over the lobe (see the module docs).
pub fn lobe_rel_stderr(results: &[IncidentResult]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for r in results {
        let t = &r.tally;
        for b in 0..t.binning.len() {
            let f = t.brdf(b, 0);
            if t.rays[b] >= 2 && f > 0.0 {
                let p = f * t.binning.projected_solid_angle(b / t.binning.phi_bins);
                num += p * (t.brdf_stderr(b, 0) / f).powi(2);
                den += p;
            }
        }
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        f64::INFINITY
    }
}

/// Energy-weighted relative RMS difference of `results` from `reference` (per incident
/// direction, per bin, first channel), over bins where the reference is positive.
pub fn lobe_rel_error(results: &[IncidentResult], reference: &[Vec<f64>]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (r, refs) in results.iter().zip(reference) {
        let t = &r.tally;
        for (b, &fr) in refs.iter().enumerate() {
            if fr > 0.0 {
                let p = fr * t.binning.projected_solid_angle(b / t.binning.phi_bins);
                num += p * ((t.brdf(b, 0) - fr) / fr).powi(2);
                den += p;
            }
        }
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        f64::INFINITY
    }
}

/// Energy-weighted relative RMS difference of `results` from an independent `reference` with
/// standard errors `reference_se` (per direction and bin, first channel), and the reference's
/// own energy-weighted relative standard error with the same weights: in expectation the
/// first squared is the results' error squared plus the second squared.
pub fn lobe_rel_error_against(
    results: &[IncidentResult],
    reference: &[Vec<f64>],
    reference_se: &[Vec<f64>],
) -> (f64, f64) {
    let (mut num, mut own, mut den) = (0.0, 0.0, 0.0);
    for ((r, refs), ses) in results.iter().zip(reference).zip(reference_se) {
        let t = &r.tally;
        for (b, (&fr, &sr)) in refs.iter().zip(ses).enumerate() {
            if fr > 0.0 {
                let p = fr * t.binning.projected_solid_angle(b / t.binning.phi_bins);
                num += p * ((t.brdf(b, 0) - fr) / fr).powi(2);
                own += p * (sr / fr).powi(2);
                den += p;
            }
        }
    }
    if den > 0.0 {
        ((num / den).sqrt(), (own / den).sqrt())
    } else {
        (f64::INFINITY, f64::INFINITY)
    }
}

/// Tracing time for a target lobe error, from a run's error and time (1/√N scaling).
pub fn time_for_error(rel_stderr: f64, trace_s: f64, target: f64) -> f64 {
    trace_s * (rel_stderr / target).powi(2)
}

/// Which effects a study's runs simulate: the scene's own, or one of the four sets from the
/// cheapest to the whole simulation. Every set but the scene's own replaces the scene's
/// `[effects]`; the surface, material, beam and table stay the scene's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EffectSet {
    /// The scene's `[effects]` as they are.
    Scene,
    /// No shadowing, no masking, one bounce: facets lit by projected area (the table is known
    /// exactly, so it is the reference).
    NdfOnly,
    /// The beam's first hit traced, the reflected ray leaves: shadowing alone.
    Shadowing,
    /// Shadowing and masking, one bounce (a path that hits the surface again is terminated).
    SingleBounce,
    /// Shadowing, masking and interreflection: the scene's `max_bounces` where the scene has
    /// masking on, else 32 (the default).
    Full,
}

impl EffectSet {
    /// The four sets of `--effects all`, cheapest first.
    pub const ALL: [EffectSet; 4] = [
        EffectSet::NdfOnly,
        EffectSet::Shadowing,
        EffectSet::SingleBounce,
        EffectSet::Full,
    ];

    /// The set's name in accuracy.csv and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            EffectSet::Scene => "scene",
            EffectSet::NdfOnly => "ndf-only",
            EffectSet::Shadowing => "shadowing",
            EffectSet::SingleBounce => "single",
            EffectSet::Full => "full",
        }
    }

    /// The set named `name` ([`EffectSet::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        [EffectSet::Scene]
            .into_iter()
            .chain(Self::ALL)
            .find(|e| e.name() == name)
    }

    /// `scene` with this set's effects.
    pub fn apply(self, scene: &Scene) -> Result<Scene> {
        let e = &scene.effects;
        let (shadowing, masking, bounces) = match self {
            EffectSet::Scene => return Ok(scene.clone()),
            EffectSet::NdfOnly => (false, false, 1),
            EffectSet::Shadowing => (true, false, 1),
            EffectSet::SingleBounce => (true, true, 1),
            EffectSet::Full => (true, true, if e.masking { e.max_bounces } else { 32 }),
        };
        scene.edit(|p| {
            p.effects.shadowing = shadowing;
            p.effects.masking = masking;
            p.effects.max_bounces = bounces;
        })
    }
}

/// Fewest rays per direction an accuracy study accepts: it compares ray counts rays/2^k
/// (rounded down, at least 1), and those include two distinct counts exactly when rays ≥ 2;
/// with one ray every level is the same single-ray run and there is nothing to compare.
pub const MIN_RAYS: u64 = 2;

/// One line of accuracy.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracyRow {
    /// "rays" (ray count varied on one surface) or "points" (point count varied).
    pub study: &'static str,
    /// The beam's sampling ([`Sampling::name`]).
    pub sampling: &'static str,
    /// The effects simulated ([`EffectSet::name`]).
    pub effects: &'static str,
    /// Its replicates (`beam.replicates`; 1 for independent rays).
    pub replicates: u32,
    /// Mesh vertices of the surface traced (sample points after duplicates were merged).
    pub points: usize,
    /// Rays traced per incident direction.
    pub rays: u64,
    /// Tracing wall time over all incident directions, seconds.
    pub trace_s: f64,
    /// Wall time of the whole run, seconds: tracing plus setup, and for the "points" study
    /// also building the surface and its grid.
    pub wall_s: f64,
    /// [`lobe_rel_stderr`]: infinite when no bin holds two paths (an empty field in the file).
    pub rel_stderr: f64,
    /// Albedo and its standard error, first channel, first incident direction.
    pub albedo: f64,
    /// The albedo's standard error (ray noise of this one surface).
    pub albedo_stderr: f64,
    /// Error against the reference; None for the run that is the reference. Infinite when the
    /// reference reflects nothing into any bin (an empty field in the file).
    pub ref_error: Option<f64>,
    /// The reference's own energy-weighted standard error with the weights of `ref_error`
    /// (0 for the exact reference, None for the largest run).
    pub ref_stderr: Option<f64>,
    /// Rays per direction of an independent reference.
    pub reference_rays: Option<u64>,
    /// √((αx² + αy²)/2) measured on the traced mesh; it changes along the "points" study.
    pub alpha_measured: f64,
    /// What the reference is: "exact" (the mesh's NDF-only prediction), "independent" (a run
    /// of `reference_rays` rays on its own streams) or "largest".
    pub reference: &'static str,
}

impl AccuracyRow {
    /// The row as the accuracy figure draws it ([`crate::plot::accuracy::render_accuracy`]).
    pub fn point(&self) -> crate::plot::accuracy::AccuracyPoint {
        crate::plot::accuracy::AccuracyPoint {
            rays: self.rays,
            trace_s: self.trace_s,
            rel_stderr: self.rel_stderr,
            ref_error: self.ref_error,
            reference: self.reference,
            sampling: self.sampling,
            effects: self.effects,
        }
    }
}

/// What [`study_with`] runs.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyOptions {
    /// Ray counts rays/2^(levels−1), …, rays/2, rays.
    pub levels: u32,
    /// With more than 0, also point counts points/4^k for k = points_levels−1 … 0.
    pub points_levels: u32,
    /// The beam samplings the ray study runs, each at every ray count (the point study uses
    /// the scene's own).
    pub samplings: Vec<Sampling>,
    /// The effect sets the ray study runs, each with every sampling (the point study uses the
    /// scene's own effects).
    pub effects: Vec<EffectSet>,
    /// Where no exact reference exists, a factor F > 0 makes the reference an independent run
    /// of F × rays rays with a beam stream of its own; 0 makes it each sampling's largest run.
    pub reference_factor: u64,
}

/// Runs `scene` at `levels` ray counts rays/2^(levels−1), …, rays/2, rays on one surface, and
/// with `points_levels > 0` also at point counts points/4^(k) for k = points_levels−1 … 0 at
/// the scene's ray count (each count rounded down to at least 1 ray, and to at least 3 points
/// but never more than the scene's, and each distinct count run once), with the scene's own
/// sampling and the largest run as the reference where none is exact ([`study_with`]).
pub fn study(scene: &Scene, levels: u32, points_levels: u32) -> Result<Vec<AccuracyRow>> {
    study_with(
        scene,
        &StudyOptions {
            levels,
            points_levels,
            samplings: vec![scene.beam().sampling],
            effects: vec![EffectSet::Scene],
            reference_factor: 0,
        },
    )
}

/// The accuracy study of `opts`: the ray study for each effect set of `opts.effects` (rows in
/// that order, each set with its own reference), then the point study. The reference is the
/// exact NDF-only prediction when the set's shadowing and masking are off and max_bounces = 1
/// (ray study only); otherwise an independent run of
/// `reference_factor` × rays rays whose beam has its own streams (so no run shares rays with
/// it), or with factor 0 each sampling's largest run. Against an independent run the error is
/// corrected for the reference's own noise: √(max(0, d² − e_ref²)), d the energy-weighted RMS
/// difference and e_ref the reference's energy-weighted standard error with the same weights.
/// `beam.rays` below [`MIN_RAYS`] is an error.
pub fn study_with(scene: &Scene, opts: &StudyOptions) -> Result<Vec<AccuracyRow>> {
    let points_levels = opts.points_levels;
    if scene.beam.rays < MIN_RAYS {
        return Err(crate::Error::field(
            "beam.rays",
            scene.beam.rays,
            format!(
                "at least {MIN_RAYS} for an accuracy study, which compares the run at \
                 rays/64, ..., rays/2, rays (at least 1 ray each): with fewer there is one \
                 ray count and nothing to compare"
            ),
        ));
    }
    let mut rows = Vec::new();
    let surface = build_surface(&scene.surface, scene.seed)?;
    let grid = Grid::build(&surface.mesh);
    for &set in &opts.effects {
        let s = set.apply(scene)?;
        rows.extend(ray_study(&s, set, &surface, &grid, opts)?);
    }
    if points_levels > 0 {
        let mut counts: Vec<usize> = (0..points_levels)
            .rev()
            .map(|k| {
                let p = scene.surface.points;
                p.checked_shr(2 * k).unwrap_or(0).max(3).min(p)
            })
            .collect();
        counts.dedup();
        let mut runs = Vec::new();
        for points in counts {
            let s = scene.with_points(points)?;
            let t = Instant::now();
            let surf = build_surface(&s.surface, s.seed)?;
            let g = Grid::build(&surf.mesh);
            let (res, trace_s) = trace(&s, &surf.mesh, &g, s.beam.rays);
            runs.push((surf.report, res, trace_s, t.elapsed().as_secs_f64()));
        }
        let largest = runs.last().map(|r| brdf_table(&r.1)).unwrap_or_default();
        let n = runs.len();
        for (i, (rep, res, trace_s, wall_s)) in runs.into_iter().enumerate() {
            rows.push(AccuracyRow {
                study: "points",
                sampling: scene.beam.sampling.name(),
                effects: EffectSet::Scene.name(),
                replicates: scene.beam.replicates,
                points: rep.points,
                rays: scene.beam.rays,
                trace_s,
                wall_s,
                rel_stderr: lobe_rel_stderr(&res),
                albedo: res[0].tally.albedo()[0],
                albedo_stderr: res[0].tally.albedo_stderr()[0],
                ref_error: (i + 1 < n).then(|| lobe_rel_error(&res, &largest)),
                ref_stderr: None,
                reference_rays: None,
                alpha_measured: rep.alpha_measured,
                reference: "largest",
            });
        }
    }
    Ok(rows)
}

/// The ray-count study of `opts` for one effect set: `scene` already carries the set's effects.
fn ray_study(
    scene: &Scene,
    set: EffectSet,
    surface: &Surface,
    grid: &Grid,
    opts: &StudyOptions,
) -> Result<Vec<AccuracyRow>> {
    let levels = opts.levels;
    let mut rows = Vec::new();
    let exact_ok =
        !scene.effects.shadowing && !scene.effects.masking && scene.effects.max_bounces == 1;
    let binning = Binning::new(scene.table.theta_bins, scene.table.phi_bins);
    let exact_ref: Option<Vec<Vec<f64>>> = exact_ok.then(|| {
        scene
            .beam
            .incident
            .iter()
            .map(|i| {
                let wi = direction(i.theta_i_deg.to_radians(), i.phi_i_deg.to_radians());
                exact::ndf_only_brdf(&surface.mesh, wi, &scene.material.fresnel, 0, binning).0
            })
            .collect()
    });
    // An independent reference: the scene's own sampling at F × rays, on a beam stream no run
    // of the study uses.
    let independent_ref: Option<(Vec<IncidentResult>, u64)> =
        match (&exact_ref, opts.reference_factor) {
            (None, f) if f > 0 => {
                let rays = scene.beam.rays.saturating_mul(f);
                let s = scene.with_rays(rays)?;
                let seed = crate::rng::stream_key(scene.seed, crate::rng::tag::REFERENCE, &[]);
                let (res, _) =
                    crate::run::pipeline::trace_with(&s, seed, &surface.mesh, grid, rays, &|_| {});
                Some((res, rays))
            }
            _ => None,
        };
    let ref_table = independent_ref.as_ref().map(|(r, _)| brdf_table(r));
    let ref_se = independent_ref.as_ref().map(|(r, _)| stderr_table(r));
    let mut counts: Vec<u64> = (0..levels)
        .rev()
        .map(|k| scene.beam.rays.checked_shr(k).unwrap_or(0).max(1))
        .collect();
    counts.dedup();
    for &sampling in &opts.samplings {
        let s = scene.with_sampling(sampling)?;
        let mut runs = Vec::new();
        for &rays in &counts {
            // A count too small for the replicates is left out of this sampling's curve (the
            // study traces one tile).
            if rays < u64::from(s.beam.replicates) {
                continue;
            }
            let t = Instant::now();
            let (res, trace_s) = trace(&s, &surface.mesh, grid, rays);
            runs.push((rays, res, trace_s, t.elapsed().as_secs_f64()));
        }
        let largest = runs.last().map(|r| brdf_table(&r.1)).unwrap_or_default();
        let n = runs.len();
        for (i, (rays, res, trace_s, wall_s)) in runs.into_iter().enumerate() {
            let (reference, err, ref_stderr) = match (&exact_ref, &ref_table, &ref_se) {
                (Some(e), _, _) => ("exact", Some(lobe_rel_error(&res, e)), Some(0.0)),
                (None, Some(t), Some(se)) => {
                    let (d, e) = lobe_rel_error_against(&res, t, se);
                    (
                        "independent",
                        Some((d * d - e * e).max(0.0).sqrt()),
                        Some(e),
                    )
                }
                _ => (
                    "largest",
                    (i + 1 < n).then(|| lobe_rel_error(&res, &largest)),
                    None,
                ),
            };
            rows.push(AccuracyRow {
                study: "rays",
                sampling: sampling.name(),
                effects: set.name(),
                replicates: s.beam.replicates,
                points: surface.report.points,
                rays,
                trace_s,
                wall_s,
                rel_stderr: lobe_rel_stderr(&res),
                albedo: res[0].tally.albedo()[0],
                albedo_stderr: res[0].tally.albedo_stderr()[0],
                ref_error: err,
                ref_stderr,
                reference_rays: independent_ref.as_ref().map(|r| r.1),
                alpha_measured: surface.report.alpha_measured,
                reference,
            });
        }
    }
    Ok(rows)
}

/// First-channel BRDF per incident direction and bin.
fn brdf_table(results: &[IncidentResult]) -> Vec<Vec<f64>> {
    per_bin(results, |t, b| t.brdf(b, 0))
}

/// First-channel standard error per incident direction and bin.
fn stderr_table(results: &[IncidentResult]) -> Vec<Vec<f64>> {
    per_bin(results, |t, b| t.brdf_stderr(b, 0))
}

/// `f(tally, bin)` per incident direction and bin.
fn per_bin(results: &[IncidentResult], f: impl Fn(&Tally, usize) -> f64) -> Vec<Vec<f64>> {
    results
        .iter()
        .map(|r| (0..r.tally.binning.len()).map(|b| f(&r.tally, b)).collect())
        .collect()
}

/// Header of accuracy.csv.
pub const CSV_HEADER: &str = "study,points,rays,trace_s,wall_s,rel_stderr,albedo,albedo_stderr,ref_error,reference,alpha_measured,sampling,replicates,ref_stderr,reference_rays,effects";

/// A number for accuracy.csv: empty when not finite.
fn field(v: f64) -> String {
    if v.is_finite() {
        v.to_string()
    } else {
        String::new()
    }
}

/// Writes accuracy.csv rows (ref_error empty for the reference run itself; any error that is
/// not defined, e.g. rel_stderr when no bin holds two paths, empty too).
pub fn write_csv<W: Write>(rows: &[AccuracyRow], w: &mut W) -> std::io::Result<()> {
    writeln!(w, "{CSV_HEADER}")?;
    for r in rows {
        let e = r.ref_error.map(field).unwrap_or_default();
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.study,
            r.points,
            r.rays,
            r.trace_s,
            r.wall_s,
            field(r.rel_stderr),
            field(r.albedo),
            field(r.albedo_stderr),
            e,
            r.reference,
            r.alpha_measured,
            r.sampling,
            r.replicates,
            r.ref_stderr.map(field).unwrap_or_default(),
            r.reference_rays.map(|n| n.to_string()).unwrap_or_default(),
            r.effects
        )?;
    }
    Ok(())
}
