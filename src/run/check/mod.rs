//! `microsurf check`: the scene's surface run through a battery of checks against theory.
//!
//! Each check is one file and returns [`Line`]s: a name, a statistic, the threshold it is held
//! to and a verdict. A line is [`Status::Pass`] or [`Status::Fail`] where theory makes the
//! expectation exact (up to sampling noise, judged at significance 0.01 with the Šidák
//! correction over the asserted tests of that check), and [`Status::Info`] where theory only
//! approximates the simulated surface (the statistic is reported, nothing is asserted). The
//! bounded checks ([`Status::Pass`]/[`Status::Fail`] against a stated tolerance rather than a
//! p-value) say so in their threshold column. A check that *cannot be made* on this surface is
//! [`Status::Skip`] with the reason in its statistic column (e.g. a flat mesh, whose every ray
//! leaves through one bin, leaves a χ² test no degrees of freedom; a mesh with measured α = 0
//! on an axis has no Beckmann distribution to compare with): it is neither a failure nor bad
//! input, so the command still exits 0 when nothing failed.
//!
//! - `ndf.rs`: facet-normal histogram against Beckmann (INFO) and α against point density.
//! - `oracle.rs`: shadowing and masking off, one bounce, against the exact NDF-only table.
//! - `masking.rs`: traced visible fraction toward ω against the mesh's exact projected-area
//!   identity (asserted) and against Smith–Beckmann G1 (bounded).
//! - `single.rs`: single scattering against the height-correlated Smith–Beckmann model.
//! - `furnace.rs`: all bounces, reflectance 1: albedo = 1 − terminated fraction.
//! - `extended.rs`: a light spread over a table bin, one incident direction per ray.
//! - `reciprocity.rs`: f(wi, wo) against f(wo, wi) over pairs of simulated directions.
//! - `isotropy.rs`: the table under a 90° rotation of the light.
//!
//! The check's ray counts are fixed by [`Sizes`] (not by the scene's `beam.rays`), so a check
//! of the default scene takes well under a minute on 2 cores. Only the scene's `seed` and
//! `surface` are used; effects, material, beam and table are the check's own.

pub mod extended;
pub mod furnace;
pub mod isotropy;
pub mod masking;
pub mod ndf;
pub mod oracle;
pub mod reciprocity;
pub mod single;

use crate::error::Result;
use crate::report::IncidentResult;
use crate::scene::{Beam, Effects, Fresnel, Incident, Material, Scene, TableSpec};
use crate::tile::{Surface, build_surface};
use crate::trace::Grid;
use std::fmt;

/// The verdict of one line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// The expectation holds: the p-value or the bounded gap is within the threshold.
    Pass,
    /// The expectation is violated beyond the threshold; `microsurf check` exits non-zero.
    Fail,
    /// Reported, not asserted.
    Info,
    /// The check cannot be made on this surface (the reason is in the statistic column).
    Skip,
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Status::Pass => "PASS",
            Status::Fail => "FAIL",
            Status::Info => "INFO",
            Status::Skip => "SKIP",
        })
    }
}

/// One line of the battery's output.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Check and case, e.g. `oracle theta_i=30`.
    pub name: String,
    /// What is measured, with its value, e.g. `chi2/dof = 1.02 (p = 0.31)`.
    pub statistic: String,
    /// What it is held to, e.g. `p >= 2.5e-3 (Sidak 0.01/4)` or `|gap| <= 0.02`.
    pub threshold: String,
    /// The verdict.
    pub status: Status,
}

impl Line {
    /// A line with an explicit verdict.
    pub fn new(
        name: impl Into<String>,
        statistic: impl Into<String>,
        threshold: impl Into<String>,
        status: Status,
    ) -> Self {
        Self {
            name: name.into(),
            statistic: statistic.into(),
            threshold: threshold.into(),
            status,
        }
    }

    /// Pass or Fail from a condition.
    pub fn assert(
        name: impl Into<String>,
        statistic: impl Into<String>,
        threshold: impl Into<String>,
        ok: bool,
    ) -> Self {
        Self::new(
            name,
            statistic,
            threshold,
            if ok { Status::Pass } else { Status::Fail },
        )
    }

    /// An INFO line: the statistic is reported, the threshold is `-` and nothing is asserted.
    pub fn info(name: impl Into<String>, statistic: impl Into<String>) -> Self {
        Self::new(name, statistic, "-", Status::Info)
    }

    /// A check that cannot be made, and why.
    pub fn skip(name: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        Self::new(name, format!("cannot be made: {reason}"), "-", Status::Skip)
    }
}

/// True when no line failed (skipped and INFO lines do not fail).
pub fn all_pass(lines: &[Line]) -> bool {
    lines.iter().all(|l| l.status != Status::Fail)
}

/// Prints lines as an aligned table (name, statistic, threshold, verdict).
pub fn format_lines(lines: &[Line]) -> String {
    let w0 = lines
        .iter()
        .map(|l| l.name.chars().count())
        .max()
        .unwrap_or(0);
    let w1 = lines
        .iter()
        .map(|l| l.statistic.chars().count())
        .max()
        .unwrap_or(0);
    let w2 = lines
        .iter()
        .map(|l| l.threshold.chars().count())
        .max()
        .unwrap_or(0);
    let mut s = String::new();
    for l in lines {
        let pad = |t: &str, w: usize| format!("{t}{}", " ".repeat(w - t.chars().count()));
        s.push_str(&format!(
            "{}  {}  {}  {}\n",
            pad(&l.name, w0),
            pad(&l.statistic, w1),
            pad(&l.threshold, w2),
            l.status
        ));
    }
    s
}

/// Ray and sample counts of the battery (independent of the scene's `beam.rays`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizes {
    /// Rays per incident direction of the oracle check.
    pub oracle_rays: u64,
    /// Visibility samples per direction of the masking check.
    pub masking_samples: u64,
    /// Rays per incident direction of the single-scattering check.
    pub single_rays: u64,
    /// Rays per incident direction of the furnace.
    pub furnace_rays: u64,
    /// Rays per incident direction of the reciprocity check.
    pub reciprocity_rays: u64,
    /// Rays per incident direction of the isotropy check.
    pub isotropy_rays: u64,
    /// Run the α-against-point-density study (builds two more surfaces).
    pub alpha_study: bool,
}

impl Default for Sizes {
    fn default() -> Self {
        Self {
            oracle_rays: 200_000,
            masking_samples: 50_000,
            single_rays: 200_000,
            furnace_rays: 100_000,
            reciprocity_rays: 300_000,
            isotropy_rays: 200_000,
            alpha_study: true,
        }
    }
}

/// The built surface of a scene with its grid, shared by the checks.
pub struct Context<'a> {
    /// The scene checked; only its `seed` and `surface` are used.
    pub scene: &'a Scene,
    /// The scene's surface (field, mesh on the unit torus, and their statistics), built once.
    pub surface: Surface,
    /// The ray-tracing grid over `surface.mesh`.
    pub grid: Grid,
    /// Ray and sample counts of the checks.
    pub sizes: Sizes,
}

impl<'a> Context<'a> {
    /// Builds the scene's surface and grid.
    pub fn new(scene: &'a Scene, sizes: Sizes) -> Result<Self> {
        let surface = build_surface(&scene.surface, scene.seed)?;
        let grid = Grid::build(&surface.mesh);
        Ok(Self {
            scene,
            surface,
            grid,
            sizes,
        })
    }

    /// Measured (αx, αy) of the mesh.
    pub fn alpha_measured(&self) -> (f64, f64) {
        (
            self.surface.report.alpha_x_measured,
            self.surface.report.alpha_y_measured,
        )
    }

    /// Traces the check's own configuration against the scene's surface: reflectance 1 on one
    /// channel, the given effects, incident directions (degrees) and table resolution.
    pub fn simulate(
        &self,
        effects: Effects,
        incident: &[(f64, f64)],
        rays: u64,
        bins: (usize, usize),
    ) -> Vec<IncidentResult> {
        let seed = self.scene.seed;
        self.simulate_on(
            &self.surface.mesh,
            &self.grid,
            seed,
            effects,
            incident,
            rays,
            bins,
        )
    }

    /// [`Context::simulate`] against another mesh (e.g. the rotated copy of the surface), with
    /// the beam's random streams drawn from `seed`.
    #[allow(clippy::too_many_arguments)]
    pub fn simulate_on(
        &self,
        mesh: &crate::mesh::Mesh,
        grid: &Grid,
        seed: u64,
        effects: Effects,
        incident: &[(f64, f64)],
        rays: u64,
        bins: (usize, usize),
    ) -> Vec<IncidentResult> {
        let mut scene = self.check_scene(effects, incident, rays, bins);
        scene.seed = seed;
        crate::run::pipeline::trace(&scene, mesh, grid, rays).0
    }

    fn check_scene(
        &self,
        effects: Effects,
        incident: &[(f64, f64)],
        rays: u64,
        bins: (usize, usize),
    ) -> Scene {
        Scene {
            seed: self.scene.seed,
            surface: self.scene.surface.clone(),
            effects,
            material: Material {
                channels: vec!["r".into()],
                facet: crate::scene::FacetModel::Mirror,
                fresnel: Fresnel::None {
                    reflectance: vec![1.0],
                },
            },
            beam: Beam {
                rays,
                incident: incident
                    .iter()
                    .map(|&(t, p)| Incident {
                        theta_i_deg: t,
                        phi_i_deg: p,
                    })
                    .collect(),
                sampling: crate::scene::Sampling::Independent,
                replicates: 1,
            },
            table: TableSpec {
                theta_bins: bins.0,
                phi_bins: bins.1,
                orders: false,
            },
        }
    }
}

/// Runs the whole battery on the scene's surface, in the order of the module list.
pub fn run_battery(scene: &Scene, sizes: Sizes) -> Result<Vec<Line>> {
    crate::run::pipeline::check_memory(scene)?;
    let ctx = Context::new(scene, sizes)?;
    let mut lines = ndf::check(&ctx)?;
    lines.extend(oracle::check(&ctx)?);
    lines.extend(masking::check(&ctx)?);
    lines.extend(single::check(&ctx)?);
    lines.extend(furnace::check(&ctx)?);
    lines.extend(reciprocity::check(&ctx)?);
    lines.extend(isotropy::check(&ctx)?);
    Ok(lines)
}

/// A statistics error as a crate error, for the tests whose inputs are the check's own
/// constants (a Šidák level over a fixed number of tests); a test that cannot be made on the
/// surface's data is a [`Line::skip`] instead.
pub(crate) fn stats_err(what: &str, e: crate::stats::StatsError) -> crate::Error {
    crate::Error::field(what, "check", e.to_string())
}

/// Why Beckmann at the mesh's measured (αx, αy) cannot be compared with, if it cannot.
pub(crate) fn beckmann_unusable(ctx: &Context) -> Option<String> {
    let (ax, ay) = ctx.alpha_measured();
    crate::analytic::Ndf::alphas_usable(ax, ay)
        .err()
        .map(|why| format!("no Beckmann distribution at the measured alpha ({why})"))
}

/// `p` formatted for a line.
pub(crate) fn fmt_p(p: f64) -> String {
    format!("{p:.3e}")
}
