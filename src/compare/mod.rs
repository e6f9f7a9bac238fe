//! Simulated tables against the reference models: fits, predictions and their errors.
//!
//! This is the one module that sees both the simulator's output (a [`RunTable`], a [`Mesh`])
//! and the analytic models ([`crate::analytic`]); the models stay independent of what they
//! judge.
//!
//! For each incident direction, and for the table as a whole (one parameter set for every
//! direction), [`compare_run`] reports, for the first channel by default:
//!
//! | model | parameters | fitted |
//! |---|---|---|
//! | `lambert` | k_d | 1 |
//! | `phong` (energy-normalised, (n+2)/2π) | k_d, k_s, n | 3 |
//! | `blinn-phong` (Giesen's exact normalisation) | k_d, k_s, n | 3 |
//! | `beckmann-separable`, `beckmann-correlated` | α (F from the material) | 1 |
//! | `ggx-separable`, `ggx-correlated` | α (F from the material) | 1 |
//! | `beckmann-measured` | αx, αy measured on the mesh (run.json), height-correlated | 0 |
//! | `measured-ndf` | the mesh's own facet histogram and Smith Λ, height-correlated | 0 |
//!
//! `measured-ndf` needs the mesh ([`compare_run`]'s `mesh`); for a run read from disk
//! `run::pipeline::rebuild_mesh` re-synthesises it from the scene (deterministic in the seed).
//!
//! Fits: every model's parameters minimise a symmetric χ² on bin *energies* (f Ω⊥) over every
//! bin of the scope's directions, empty bins included, with no ray threshold ([`fit`]): bounded
//! by the albedos, so faint tail bins cannot set the result, and convergent as rays grow. Each
//! fitted parameter gets a standard error from the objective's curvature and the table's
//! standard errors (a sandwich, bins treated as independent); one held at a bound gets none.
//!
//! Judged bins: those with at least `min_rays` paths (default 100), a positive value and a positive
//! standard error ([`bins`]); the reported errors below are over them. When no bin of any direction qualifies (too few rays for the
//! bins, reflectance 0, a flat mirror whose one bin has standard error 0, a single bin), the
//! comparison *cannot be made*: that is not an error, [`compare_run`] returns a [`Comparison`]
//! with no fits and the reason in [`Comparison::cannot_compare`] (written to compare.json; the
//! command line warns on stderr and exits 0).
//!
//! Models that need α > 0 (every microfacet model through [`Ndf`]) are skipped, with the
//! reason in [`ScopeComparison::skipped`], when the α they would use is not usable
//! ([`Ndf::alphas_usable`]): `beckmann-measured` on a mesh whose measured α is 0 on an axis (a
//! flat mesh, or one of 1 or 2 points that varies along one axis only). A measured α that is
//! negative or not finite cannot come from a mesh: it is damaged input, an error. Model values are bin averages ∫_bin f cos θo dωo / Ω⊥, never
//! centre values: 3 × 3 midpoint nodes per bin while fitting, then 8 × 8 for the reported
//! errors (fine enough for the piecewise-constant measured-NDF model).
//!
//! Errors:
//! - `rel_rms` = sqrt(Σ Ω⊥ ((f_model − f_sim)/f_sim)² / Σ Ω⊥) over the judged bins: the relative
//!   error averaged over projected solid angle (each bin counts by the share of the cosine-
//!   weighted hemisphere it covers, so refining the table does not change the measure). It is
//!   what the fits were judged by before they moved to energies, and stays comparable.
//! - `chi2_per_dof` = Σ ((f_model − f_sim)/σ)² / (bins − fitted parameters) against the table's
//!   standard errors ([`crate::stats::chi2_vs_prediction_with_dof`]: for an ensemble each
//!   term is calibrated through Student's t on the R − 1 degrees of freedom of its errors); 1
//!   means the model is as good as
//!   the noise can tell, and large values measure how many standard errors the model misses by.
//!   The simulation includes multiple scattering, which no single-scattering model here has.

pub mod bins;
pub mod fit;
pub mod microsurface;
pub mod renderers;
pub mod retro;
pub mod write;

pub use bins::{BinSet, FitSet};
pub use write::{format_comparison, print_comparison, write_comparison};

use crate::analytic::oren_nayar::sigma_from_alpha;
use crate::analytic::{
    BinRule, BlinnPhong, Brdf, G2Form, HistogramSpec, LambdaTableSpec, Lambert, MeasuredNdf,
    MicrofacetBrdf, Ndf, NdfKind, OrenNayar, OrenNayarForm, Phong,
};
use crate::mesh::Mesh;
use crate::report::RunTable;
use crate::scene::{Fresnel, Incident};
use crate::stats::{Estimates, WeightedOptions, chi2_vs_prediction_with_dof};
use crate::{Error, Result};
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

/// How to compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CompareOptions {
    /// Channel compared (index into the material's channels).
    pub channel: usize,
    /// Bins resting on fewer paths are not judged.
    pub min_rays: u64,
    /// Midpoint nodes per bin side while fitting.
    pub fit_nodes: usize,
    /// Midpoint nodes per bin side for the reported errors.
    pub final_nodes: usize,
    /// The most walks per incident direction on the Smith microsurface ([`microsurface`]):
    /// it walks as many as the table has rays per direction, up to this.
    pub max_walks: u64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            channel: 0,
            min_rays: crate::stats::DEFAULT_MIN_RAYS,
            fit_nodes: 3,
            final_nodes: 8,
            max_walks: microsurface::MAX_WALKS,
        }
    }
}

/// Which model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Lambertian k_d/π; k_d fitted.
    Lambert,
    /// Energy-normalised Phong k_d/π + k_s (n+2)/(2π) (r·wo)ⁿ; k_d, k_s and n fitted.
    Phong,
    /// Blinn-Phong k_d/π + k_s C (n·h)ⁿ with Giesen's exact normalisation C; k_d, k_s and n
    /// fitted.
    BlinnPhong,
    /// Cook-Torrance with a Beckmann NDF and separable Smith masking-shadowing G1(wi) G1(wo),
    /// Fresnel from the material; isotropic α fitted.
    BeckmannSeparable,
    /// Beckmann NDF with height-correlated Smith masking-shadowing, Fresnel from the material;
    /// isotropic α fitted.
    BeckmannCorrelated,
    /// GGX (Trowbridge-Reitz) NDF with separable Smith masking-shadowing, Fresnel from the
    /// material; isotropic α fitted.
    GgxSeparable,
    /// GGX NDF with height-correlated Smith masking-shadowing, Fresnel from the material;
    /// isotropic α fitted.
    GgxCorrelated,
    /// Beckmann, height-correlated Smith, α measured on the mesh: no fit.
    BeckmannMeasured,
    /// The mesh's facet histogram with its exact Smith Λ, height-correlated: no fit.
    MeasuredNdf,
    /// Oren–Nayar's full model (direct + interreflection) with the facet albedo and
    /// σ = atan(α/√2) from the measured α: no fit. Judged for Lambertian-facet tables only.
    OrenNayar,
    /// Oren–Nayar's qualitative model at the same ρ and σ: no fit; Lambertian-facet tables.
    OrenNayarQualitative,
    /// Oren–Nayar's full model at the facet albedo with σ fitted (reported as the α with
    /// σ = atan(α/√2)); Lambertian-facet tables.
    OrenNayarFit,
}

impl ModelKind {
    /// The name used in tables and files.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Lambert => "lambert",
            ModelKind::Phong => "phong",
            ModelKind::BlinnPhong => "blinn-phong",
            ModelKind::BeckmannSeparable => "beckmann-separable",
            ModelKind::BeckmannCorrelated => "beckmann-correlated",
            ModelKind::GgxSeparable => "ggx-separable",
            ModelKind::GgxCorrelated => "ggx-correlated",
            ModelKind::BeckmannMeasured => "beckmann-measured",
            ModelKind::MeasuredNdf => "measured-ndf",
            ModelKind::OrenNayar => "oren-nayar",
            ModelKind::OrenNayarQualitative => "oren-nayar-qual",
            ModelKind::OrenNayarFit => "oren-nayar-fit",
        }
    }

    /// Parameters fitted to the table.
    pub fn fitted_params(self) -> usize {
        match self {
            ModelKind::Lambert => 1,
            ModelKind::Phong | ModelKind::BlinnPhong => 3,
            ModelKind::BeckmannSeparable
            | ModelKind::BeckmannCorrelated
            | ModelKind::GgxSeparable
            | ModelKind::GgxCorrelated
            | ModelKind::OrenNayarFit => 1,
            ModelKind::BeckmannMeasured
            | ModelKind::MeasuredNdf
            | ModelKind::OrenNayar
            | ModelKind::OrenNayarQualitative => 0,
        }
    }
}

/// A model's parameters (those it has) and its errors against the judged bins.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFit {
    /// Which model.
    pub model: ModelKind,
    /// Diffuse albedo k_d (dimensionless, 1 reflects all); `None` for the microfacet models.
    pub kd: Option<f64>,
    /// Weight k_s of the Phong / Blinn-Phong lobe (its albedo at normal incidence); `None` for
    /// the other models.
    pub ks: Option<f64>,
    /// Phong / Blinn-Phong exponent n (dimensionless); `None` for the other models.
    pub exponent: Option<f64>,
    /// Microfacet roughness αx (fitted, equal to `alpha_y` for the isotropic fits; measured on
    /// the mesh for `beckmann-measured`); `None` for Lambert, Phong, Blinn-Phong and the
    /// measured NDF.
    pub alpha_x: Option<f64>,
    /// Microfacet roughness αy, as `alpha_x`.
    pub alpha_y: Option<f64>,
    /// The angle of the `alpha_x` axis from +x, degrees, for `beckmann-measured` on a surface
    /// whose axes `surface.orientation_deg` rotates; `None` (written as nothing) otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientation_deg: Option<f64>,
    /// Parameters fitted to this table (0 for a prediction).
    pub fitted_params: usize,
    /// Bins judged.
    pub bins: usize,
    /// Projected-solid-angle-weighted RMS relative error.
    pub rel_rms: f64,
    /// χ² against the standard errors.
    pub chi2: f64,
    /// Degrees of freedom of `chi2`: judged bins with at least `min_rays` paths less
    /// `fitted_params` (0 when the test could not be computed).
    pub dof: usize,
    /// χ²/dof (NaN when no degree of freedom is left).
    pub chi2_per_dof: f64,
    /// Standard errors of the fitted parameters ([`fit`]): `None` for a parameter the model does
    /// not have or did not fit, one held at a bound (a weight at 0, an exponent or α at an end
    /// of its search range), or when the fit's curvature is singular.
    pub kd_stderr: Option<f64>,
    /// Standard error of `ks`, with the same `None` cases as `kd_stderr`.
    pub ks_stderr: Option<f64>,
    /// Standard error of `exponent`, with the same `None` cases as `kd_stderr`.
    pub exponent_stderr: Option<f64>,
    /// Of the isotropic α (alpha_x = alpha_y).
    pub alpha_stderr: Option<f64>,
    /// What is wrong with the fitted parameters, if anything ([`FitFlag`]): a parameter at an
    /// end of its search range, or weights that reflect more energy than they receive.
    pub flags: Vec<FitFlag>,
}

/// A warning about a fit's parameters. A flagged fit is still the best within its ranges, but
/// its parameters do not describe the table physically, and should not be read as a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitFlag {
    /// The Phong / Blinn-Phong exponent ended at the lower end of its search range (0.1).
    ExponentAtLowerBound,
    /// The exponent ended at the upper end (10⁵): the lobe is narrower than the fit can
    /// express (a near-mirror table).
    ExponentAtUpperBound,
    /// The microfacet α ended at the lower end of its search range (0.003).
    AlphaAtLowerBound,
    /// The microfacet α ended at the upper end (4).
    AlphaAtUpperBound,
    /// Lambert's k_d > 1: a diffuse reflector with albedo k_d reflects more than it receives.
    KdAboveOne,
    /// Phong's or Blinn-Phong's k_d + k_s > 1: both lobes are normalised to albedo 1 at normal
    /// incidence (the energy-normalised Phong (n+2)/2π and Giesen's exact Blinn-Phong factor),
    /// so the model reflects more than it receives there.
    KdPlusKsAboveOne,
}

impl Serialize for FitFlag {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl FitFlag {
    /// The flag's name in compare.csv and compare.json.
    pub fn name(self) -> &'static str {
        match self {
            FitFlag::ExponentAtLowerBound => "exponent-at-lower-bound",
            FitFlag::ExponentAtUpperBound => "exponent-at-upper-bound",
            FitFlag::AlphaAtLowerBound => "alpha-at-lower-bound",
            FitFlag::AlphaAtUpperBound => "alpha-at-upper-bound",
            FitFlag::KdAboveOne => "kd-above-1",
            FitFlag::KdPlusKsAboveOne => "kd-plus-ks-above-1",
        }
    }

    /// The flag in words, for the printed table.
    pub fn describe(self) -> String {
        let (elo, ehi) = fit::EXPONENT_SEARCH.range();
        let (alo, ahi) = fit::ALPHA_SEARCH.range();
        match self {
            FitFlag::ExponentAtLowerBound => format!(
                "exponent at the lower end of its search range ({elo:.2}): the best fit may lie below it"
            ),
            FitFlag::ExponentAtUpperBound => format!(
                "exponent at the upper end of its search range ({ehi:.0}): the lobe is narrower than the fit can express"
            ),
            FitFlag::AlphaAtLowerBound => format!(
                "alpha at the lower end of its search range ({alo:.3}): the best fit may lie below it"
            ),
            FitFlag::AlphaAtUpperBound => format!(
                "alpha at the upper end of its search range ({ahi:.0}): the best fit may lie above it"
            ),
            FitFlag::KdAboveOne => {
                "kd > 1: reflects more than it receives (a Lambertian albedo is at most 1)".into()
            }
            FitFlag::KdPlusKsAboveOne => {
                "kd + ks > 1: reflects more than it receives at normal incidence".into()
            }
        }
    }

    /// The flags of a fit of `model` with these parameters.
    fn of(model: ModelKind, f: &fit::Fitted) -> Vec<FitFlag> {
        use fit::SearchEnd::{Lower, Upper};
        let mut v = Vec::new();
        match model {
            ModelKind::Lambert => {
                if f.kd > 1.0 {
                    v.push(FitFlag::KdAboveOne);
                }
            }
            ModelKind::Phong | ModelKind::BlinnPhong => {
                match f.at_bound {
                    Some(Lower) => v.push(FitFlag::ExponentAtLowerBound),
                    Some(Upper) => v.push(FitFlag::ExponentAtUpperBound),
                    None => {}
                }
                if f.kd + f.ks > 1.0 {
                    v.push(FitFlag::KdPlusKsAboveOne);
                }
            }
            _ => match f.at_bound {
                Some(Lower) => v.push(FitFlag::AlphaAtLowerBound),
                Some(Upper) => v.push(FitFlag::AlphaAtUpperBound),
                None => {}
            },
        }
        v
    }
}

impl ModelFit {
    /// The fitted model as a BRDF (the material's first-channel reflectance for microfacet
    /// models). `None` for the measured-NDF model, which needs its mesh, and for a microfacet
    /// model whose α is missing or not usable ([`Ndf::alphas_usable`]).
    pub fn brdf(&self, fresnel: &Fresnel, channel: usize) -> Option<Model> {
        let p = |v: Option<f64>| v.unwrap_or(0.0);
        let mf = |ndf: Result<Ndf, String>, g2| {
            let ndf = ndf.ok()?;
            Some(Model::Microfacet(
                MicrofacetBrdf::new(ndf, g2).with_fresnel(fresnel, channel),
            ))
        };
        let iso = |kind| Ndf::try_new(kind, p(self.alpha_x), p(self.alpha_x));
        Some(match self.model {
            ModelKind::Lambert => Model::Lambert(Lambert::new(p(self.kd))),
            ModelKind::Phong => {
                Model::Phong(Phong::normalized(p(self.kd), p(self.ks), p(self.exponent)))
            }
            ModelKind::BlinnPhong => {
                Model::Blinn(BlinnPhong::exact(p(self.kd), p(self.ks), p(self.exponent)))
            }
            ModelKind::BeckmannSeparable => mf(iso(NdfKind::Beckmann), G2Form::Separable)?,
            ModelKind::BeckmannCorrelated => mf(iso(NdfKind::Beckmann), G2Form::HeightCorrelated)?,
            ModelKind::GgxSeparable => mf(iso(NdfKind::Ggx), G2Form::Separable)?,
            ModelKind::GgxCorrelated => mf(iso(NdfKind::Ggx), G2Form::HeightCorrelated)?,
            ModelKind::BeckmannMeasured => mf(
                Ndf::try_new(NdfKind::Beckmann, p(self.alpha_x), p(self.alpha_y))
                    .map(|d| d.with_orientation(self.orientation_deg.unwrap_or(0.0))),
                G2Form::HeightCorrelated,
            )?,
            ModelKind::MeasuredNdf => return None,
            ModelKind::OrenNayar | ModelKind::OrenNayarQualitative | ModelKind::OrenNayarFit => {
                let form = if self.model == ModelKind::OrenNayarQualitative {
                    OrenNayarForm::Qualitative
                } else {
                    OrenNayarForm::Full
                };
                Model::OrenNayar(OrenNayar::new(
                    p(self.kd),
                    sigma_from_alpha(p(self.alpha_x)),
                    form,
                ))
            }
        })
    }
}

/// A closed-form model, ready to evaluate (Send + Sync, for plot overlays).
#[derive(Debug, Clone)]
pub enum Model {
    /// A fitted [`ModelKind::Lambert`].
    Lambert(Lambert),
    /// A fitted energy-normalised [`ModelKind::Phong`].
    Phong(Phong),
    /// A fitted [`ModelKind::BlinnPhong`] with Giesen's exact normalisation.
    Blinn(BlinnPhong),
    /// A microfacet model with an analytic Beckmann or GGX NDF (fitted, or
    /// [`ModelKind::BeckmannMeasured`]), with the material's Fresnel term.
    Microfacet(MicrofacetBrdf<Ndf>),
    /// Oren–Nayar ([`ModelKind::OrenNayar`], [`ModelKind::OrenNayarQualitative`]).
    OrenNayar(OrenNayar),
}

impl Brdf for Model {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        match self {
            Model::Lambert(m) => m.eval(wi, wo),
            Model::Phong(m) => m.eval(wi, wo),
            Model::Blinn(m) => m.eval(wi, wo),
            Model::Microfacet(m) => m.eval(wi, wo),
            Model::OrenNayar(m) => m.eval(wi, wo),
        }
    }
}

/// A model that was not fitted or judged, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    /// The model left out.
    pub model: ModelKind,
    /// Why, in words (an unusable measured α, or an ensemble's table for the measured NDF).
    pub reason: String,
}

/// One scope's results: an incident direction, or the whole table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScopeComparison {
    /// The incident direction; `None` for the whole table.
    pub incident: Option<Incident>,
    /// Judged bins.
    pub bins: usize,
    /// One entry per model fitted or predicted and judged in this scope (none when no bin can
    /// be judged).
    pub fits: Vec<ModelFit>,
    /// Models left out of this scope, with the reason (e.g. α measured 0 on an axis).
    pub skipped: Vec<Skipped>,
}

/// Everything [`compare_run`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Name of the compared channel (from the material).
    pub channel: String,
    /// Bins resting on fewer paths were not judged ([`CompareOptions::min_rays`]).
    pub min_rays: u64,
    /// Requested √((αx² + αy²)/2) of the surface.
    pub alpha_requested: f64,
    /// The same, measured on the mesh (RMS over the realizations of an ensemble).
    pub alpha_measured: f64,
    /// Beckmann αx measured on the mesh (the `beckmann-measured` model's αx).
    pub alpha_x_measured: f64,
    /// Beckmann αy measured on the mesh (the `beckmann-measured` model's αy).
    pub alpha_y_measured: f64,
    /// Directional albedo of the compared channel, per incident direction.
    pub albedo: Vec<f64>,
    /// One scope per incident direction, each fitted on its own, in the scene's order.
    pub directions: Vec<ScopeComparison>,
    /// The whole table: one parameter set per model for every incident direction.
    pub overall: ScopeComparison,
    /// Why no model could be judged (no bin qualifies; see the module notes), or `None` when
    /// the comparison was made. When set, every scope has 0 bins and no fits.
    pub cannot_compare: Option<String>,
    /// The whole-table microfacet fits as Mitsuba 3, pbrt-v4 and Blender take them
    /// ([`renderers`]).
    pub renderers: Vec<renderers::RendererMaterial>,
    /// The table against the random walk on the Smith microsurface of the same slopes
    /// ([`microsurface`]), for tables with `table.orders`; absent otherwise, for Lambertian
    /// facets and where no bin can be judged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub microsurface: Option<microsurface::MicrosurfaceComparison>,
    /// The retro-reflection ratio of each oblique incident direction ([`retro`]), the
    /// compared channel.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub retroreflection: Vec<retro::Retroreflection>,
}

impl Comparison {
    /// The comparison with its `renderers` filled from its whole-table fits (`anisotropic`: the
    /// requested surface is).
    fn with_renderers(mut self, anisotropic: bool) -> Self {
        self.renderers = renderers::renderer_materials(&self, anisotropic);
        self
    }

    /// The whole-table fit of `kind`, if reported.
    pub fn overall_fit(&self, kind: ModelKind) -> Option<&ModelFit> {
        self.overall.fits.iter().find(|f| f.model == kind)
    }
}

/// Whether the comparison of `table` uses its mesh (the measured-NDF model): only for a table
/// of one tile, whose mesh it is. An ensemble's table is the mean over many tiles.
pub fn uses_mesh(table: &RunTable) -> bool {
    table.ensemble.realizations == 1
}

/// The measured-NDF microfacet model of a mesh: facet normals and true areas, 90 uniform θm
/// bins (1°) × 72 φm bins (5°), Λ from a cached table. The φm bins are needed even for an
/// isotropic spectrum: one realisation's facets are not isotropic at the scale of a table bin
/// (on a 16 384-point α = 0.1 surface with ~100 correlation patches, one φm bin gave 44 % rel
/// RMS at θi = 0 and 72 bins 6 %, χ²/dof 1.5).
pub fn measured_model(
    mesh: &Mesh,
    fresnel: &Fresnel,
    channel: usize,
) -> Result<MicrofacetBrdf<MeasuredNdf>> {
    let facets = mesh_facets(mesh);
    let spec = HistogramSpec::anisotropic(90, 72);
    let ndf = MeasuredNdf::new(&facets, spec)?.with_lambda_table(LambdaTableSpec::default());
    Ok(MicrofacetBrdf::new(ndf, G2Form::HeightCorrelated).with_fresnel(fresnel, channel))
}

/// The facets of `mesh` as the measured-NDF model takes them: (unit normal, area) per triangle
/// (a degenerate triangle gets +z and area 0, which the model skips and counts).
pub fn mesh_facets(mesh: &Mesh) -> Vec<(DVec3, f64)> {
    (0..mesh.triangles.len())
        .map(|t| {
            let c = mesh.cross(t);
            let len = c.length();
            (if len > 0.0 { c / len } else { DVec3::Z }, len / 2.0)
        })
        .collect()
}

/// Fits and judges every model against `table`; `mesh` (the run's own) adds the measured-NDF
/// prediction.
pub fn compare_run(
    table: &RunTable,
    mesh: Option<&Mesh>,
    opts: &CompareOptions,
) -> Result<Comparison> {
    let channels = table.channels();
    if opts.channel >= channels.len() {
        return Err(Error::field(
            "channel",
            opts.channel,
            format!("a channel index below {}", channels.len()),
        ));
    }
    let s = &table.surface;
    validate_surface(s).map_err(|(field, value)| {
        Error::field(
            format!("surface.{field}"),
            value,
            MEASURED_ALPHA_ACCEPTED.to_string(),
        )
    })?;
    let fresnel = &table.scene.material.fresnel;
    let sets: Vec<BinSet> = table
        .incidents
        .iter()
        .map(|inc| BinSet::new(inc, &table.binning, opts.channel, opts.min_rays))
        .collect();
    let cannot_compare = sets
        .iter()
        .all(|s| s.is_empty())
        .then(|| no_bin_reason(table, opts));
    let measured = match (mesh, &cannot_compare) {
        (Some(m), None) if uses_mesh(table) => Some(measured_model(m, fresnel, opts.channel)?),
        _ => None,
    };
    let measured_skipped = (!uses_mesh(table)).then(|| {
        format!(
            "the measured-NDF model is built from one tile's facets, and this table is the mean \
             of {} realizations (each its own tile); compare a run of one realization with it",
            table.ensemble.realizations
        )
    });
    let ctx = Ctx {
        table,
        fresnel,
        opts,
        measured: measured.as_ref(),
        measured_skipped,
        alpha: (s.alpha_x_measured, s.alpha_y_measured),
        orientation_deg: table.scene.surface.orientation_deg,
    };
    // The fits see every bin (as energies); nothing to fit when no bin can be judged.
    let fit_sets: Vec<FitSet> = match cannot_compare {
        None => table
            .incidents
            .par_iter()
            .map(|inc| FitSet::new(inc, &table.binning, opts.channel, opts.fit_nodes))
            .collect(),
        Some(_) => vec![],
    };
    let directions = sets
        .par_iter()
        .enumerate()
        .map(|(k, set)| {
            ctx.scope(
                &[set],
                &fit_sets.get(k).into_iter().collect::<Vec<_>>(),
                Some(table.incidents[k].incident),
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let all: Vec<&BinSet> = sets.iter().collect();
    let all_fit: Vec<&FitSet> = fit_sets.iter().collect();
    let overall = ctx.scope(&all, &all_fit, None)?;
    let comparison = Comparison {
        channel: channels[opts.channel].clone(),
        min_rays: opts.min_rays,
        alpha_requested: s.alpha_requested,
        alpha_measured: s.alpha_measured,
        alpha_x_measured: s.alpha_x_measured,
        alpha_y_measured: s.alpha_y_measured,
        albedo: table
            .incidents
            .iter()
            .map(|i| i.albedo[opts.channel])
            .collect(),
        directions,
        overall,
        // The walk costs about a second per 2 × 10⁶ walks: it is made for the tables that ask
        // for the scattering-order study.
        microsurface: match cannot_compare {
            None if table.scene.table.orders => microsurface::compare(table, opts),
            _ => None,
        },
        retroreflection: table
            .incidents
            .iter()
            .filter_map(|i| retro::retroreflection(i, &table.binning, opts.channel))
            .collect(),
        cannot_compare,
        renderers: vec![],
    };
    // A conductor's parameters describe mirror facets only: a Lambertian-facet table gets none.
    Ok(match table.scene.material.facet {
        crate::scene::FacetModel::Mirror => comparison.with_renderers(!table.isotropic()),
        _ => comparison,
    })
}

/// What a measured α in run.json must be.
pub const MEASURED_ALPHA_ACCEPTED: &str =
    "a finite number >= 0 (alpha measured on a mesh; 0 is a flat surface)";

/// The measured α of a run's surface report must be finite and ≥ 0 (a mesh cannot measure
/// anything else; 0 is a flat surface). `Err((field, value))` names the first that is not.
pub fn validate_surface(
    s: &crate::report::SurfaceReport,
) -> std::result::Result<(), (&'static str, f64)> {
    for (field, v) in [
        ("alpha_measured", s.alpha_measured),
        ("alpha_x_measured", s.alpha_x_measured),
        ("alpha_y_measured", s.alpha_y_measured),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err((field, v));
        }
    }
    Ok(())
}

/// Why no bin of `table` can be judged, with the counts that show it.
fn no_bin_reason(table: &RunTable, opts: &CompareOptions) -> String {
    let (mut total, mut enough, mut zero_value, mut zero_err) = (0usize, 0usize, 0usize, 0usize);
    for inc in &table.incidents {
        for bin in 0..table.binning.len() {
            total += 1;
            if inc.rays[bin] < opts.min_rays {
                continue;
            }
            enough += 1;
            let (v, e) = (inc.brdf(bin, opts.channel), inc.stderr(bin, opts.channel));
            if !(v > 0.0 && v.is_finite()) {
                zero_value += 1;
            } else if !(e > 0.0 && e.is_finite()) {
                zero_err += 1;
            }
        }
    }
    let mut why = format!(
        "no bin can be judged: a model is judged on bins with at least {} rays, a positive value \
         and a positive standard error, and of the {total} bins ({} incident directions x {} \
         bins) {enough} have {} or more rays",
        opts.min_rays,
        table.incidents.len(),
        table.binning.len(),
        opts.min_rays
    );
    if zero_value > 0 {
        why += &format!(
            ", {zero_value} of them with value 0 (nothing reflected in the compared channel)"
        );
    }
    if zero_err > 0 {
        why += &format!(
            ", {zero_err} of them with standard error 0 (every launched path leaves through \
             the bin with the same weight, as off a flat mirror or into a table of one bin)"
        );
    }
    why += "; more rays, coarser bins or a lower --min-rays would give bins to judge";
    why
}

struct Ctx<'a> {
    table: &'a RunTable,
    fresnel: &'a Fresnel,
    opts: &'a CompareOptions,
    measured: Option<&'a MicrofacetBrdf<MeasuredNdf>>,
    /// Why the measured-NDF model is left out (an ensemble), if it is.
    measured_skipped: Option<String>,
    alpha: (f64, f64),
    /// `surface.orientation_deg`: the axes of `alpha`.
    orientation_deg: f64,
}

impl Ctx<'_> {
    /// Fits every model to `fit_sets` and judges it on `sets` (the same directions).
    fn scope(
        &self,
        sets: &[&BinSet],
        fit_sets: &[&FitSet],
        incident: Option<Incident>,
    ) -> Result<ScopeComparison> {
        let bins: usize = sets.iter().map(|s| s.len()).sum();
        let mut fits = Vec::new();
        let mut skipped = Vec::new();
        if bins == 0 {
            return Ok(ScopeComparison {
                incident,
                bins,
                fits,
                skipped,
            });
        }
        let ch = self.opts.channel;
        let blank = |model: ModelKind| ModelFit {
            model,
            kd: None,
            ks: None,
            exponent: None,
            alpha_x: None,
            alpha_y: None,
            orientation_deg: None,
            fitted_params: model.fitted_params(),
            bins,
            rel_rms: f64::NAN,
            chi2: f64::NAN,
            dof: 0,
            chi2_per_dof: f64::NAN,
            kd_stderr: None,
            ks_stderr: None,
            exponent_stderr: None,
            alpha_stderr: None,
            flags: Vec::new(),
        };
        let l = fit::fit_lambert(fit_sets);
        fits.push(ModelFit {
            kd: Some(l.kd),
            kd_stderr: l.stderr.kd,
            flags: FitFlag::of(ModelKind::Lambert, &l),
            ..blank(ModelKind::Lambert)
        });
        let lobe = |kind, f: fit::Fitted| ModelFit {
            kd: Some(f.kd),
            ks: Some(f.ks),
            exponent: Some(f.param),
            kd_stderr: f.stderr.kd,
            ks_stderr: f.stderr.ks,
            exponent_stderr: f.stderr.param,
            flags: FitFlag::of(kind, &f),
            ..blank(kind)
        };
        let p = fit::fit_lobe(fit_sets, |n| Phong::normalized(0.0, 1.0, n));
        fits.push(lobe(ModelKind::Phong, p));
        let b = fit::fit_lobe(fit_sets, |n| BlinnPhong::exact(0.0, 1.0, n));
        fits.push(lobe(ModelKind::BlinnPhong, b));
        for (kind, ggx, g2) in [
            (ModelKind::BeckmannSeparable, false, G2Form::Separable),
            (
                ModelKind::BeckmannCorrelated,
                false,
                G2Form::HeightCorrelated,
            ),
            (ModelKind::GgxSeparable, true, G2Form::Separable),
            (ModelKind::GgxCorrelated, true, G2Form::HeightCorrelated),
        ] {
            let f = fit::fit_alpha(fit_sets, |a| {
                let ndf = if ggx { Ndf::ggx(a) } else { Ndf::beckmann(a) };
                MicrofacetBrdf::new(ndf, g2).with_fresnel(self.fresnel, ch)
            });
            fits.push(ModelFit {
                alpha_x: Some(f.param),
                alpha_y: Some(f.param),
                alpha_stderr: f.stderr.param,
                flags: FitFlag::of(kind, &f),
                ..blank(kind)
            });
        }
        match Ndf::alphas_usable(self.alpha.0, self.alpha.1) {
            Ok(()) => fits.push(ModelFit {
                alpha_x: Some(self.alpha.0),
                alpha_y: Some(self.alpha.1),
                orientation_deg: (self.orientation_deg != 0.0).then_some(self.orientation_deg),
                ..blank(ModelKind::BeckmannMeasured)
            }),
            Err(why) => skipped.push(Skipped {
                model: ModelKind::BeckmannMeasured,
                reason: format!("the alpha measured on the mesh is not usable: {why}"),
            }),
        }
        // Lambertian facets: Oren–Nayar at the facet albedo and the measured α's σ.
        if self.table.scene.material.facet == crate::scene::FacetModel::Lambertian
            && let Fresnel::None { reflectance } = self.fresnel
        {
            let alpha = crate::tile::rms_alpha(self.alpha.0, self.alpha.1);
            let rho = reflectance[ch];
            for kind in [ModelKind::OrenNayar, ModelKind::OrenNayarQualitative] {
                fits.push(ModelFit {
                    kd: Some(rho),
                    alpha_x: Some(alpha),
                    alpha_y: Some(alpha),
                    ..blank(kind)
                });
            }
            // And the full model with its σ fitted, as the microfacet models fit α.
            let f = fit::fit_alpha(fit_sets, |a| {
                OrenNayar::new(rho, sigma_from_alpha(a), OrenNayarForm::Full)
            });
            fits.push(ModelFit {
                kd: Some(rho),
                alpha_x: Some(f.param),
                alpha_y: Some(f.param),
                alpha_stderr: f.stderr.param,
                flags: FitFlag::of(ModelKind::OrenNayarFit, &f),
                ..blank(ModelKind::OrenNayarFit)
            });
        }
        for f in &mut fits {
            if let Some(m) = f.brdf(self.fresnel, ch) {
                self.judge(f, sets, &m)?;
            }
        }
        if let Some(m) = self.measured {
            let mut f = blank(ModelKind::MeasuredNdf);
            self.judge(&mut f, sets, m)?;
            fits.push(f);
        } else if let Some(why) = &self.measured_skipped {
            skipped.push(Skipped {
                model: ModelKind::MeasuredNdf,
                reason: why.clone(),
            });
        }
        Ok(ScopeComparison {
            incident,
            bins,
            fits,
            skipped,
        })
    }

    /// Fills in `f`'s errors from `model`'s bin averages with the final rule.
    fn judge<B: Brdf + Sync + ?Sized>(
        &self,
        f: &mut ModelFit,
        sets: &[&BinSet],
        model: &B,
    ) -> Result<()> {
        let rule = BinRule::Midpoint(self.opts.final_nodes.max(1));
        let pred: Vec<Vec<f64>> = sets
            .par_iter()
            .map(|s| s.averages_with(model, &self.table.binning, rule))
            .collect();
        f.rel_rms = bins::rel_rms(sets, &pred);
        let cat = |g: fn(&BinSet) -> &[f64]| -> Vec<f64> {
            sets.iter().flat_map(|s| g(s).iter().copied()).collect()
        };
        let values = cat(|s| &s.value);
        let stderrs = cat(|s| &s.stderr);
        let rays: Vec<u64> = sets.iter().flat_map(|s| s.rays.iter().copied()).collect();
        let preds: Vec<f64> = pred.into_iter().flatten().collect();
        let est = Estimates {
            values: &values,
            stderrs: &stderrs,
            rays: &rays,
        };
        let w = WeightedOptions {
            min_rays: self.opts.min_rays,
            fitted_params: f.fitted_params,
        };
        if let Ok(t) = chi2_vs_prediction_with_dof(est, self.table.stderr_dof(), &preds, &w) {
            f.chi2 = t.statistic;
            f.dof = t.dof;
            f.chi2_per_dof = t.statistic / t.dof as f64;
        }
        Ok(())
    }
}
