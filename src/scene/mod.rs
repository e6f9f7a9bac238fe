//! Scenes: the TOML a user writes, validated into the resolved [`Scene`] the simulator runs.
//!
//! The resolved scene serialises to the `scene` object of run.json; that object uses the same
//! field names as the TOML, so it can be read back as a scene (run.json lists the incident
//! directions as `beam.incident`, which a scene file may use instead of `theta_i_deg` ×
//! `phi_i_deg`). The schema, defaults and accepted ranges are in docs/scene.md (checked against [`fields::FIELDS`]).
//!
//! - `raw.rs`: the TOML schema as written (serde, unknown keys rejected).
//! - `validate.rs`: defaults, ranges and cross-field rules, raw → [`Scene`].
//! - `incident.rs`: incident directions (product or list) and the ray budget.
//! - `presets.rs`: named conductors.

mod field;
pub mod fields;
mod incident;
pub use incident::{MAX_REPLICATES, default_replicates};
mod presets;
mod raw;
mod validate;

pub use incident::check_rays;
pub use presets::{CONDUCTOR_PRESETS, ConductorPreset, conductor_preset};
pub use validate::{
    MAX_ALPHA, MAX_BOUNCES, MAX_CHANNEL_NAME_BYTES, MAX_CHANNELS, MAX_INCIDENT, MAX_PHI_BINS,
    MAX_POINTS, MAX_RAYS, MAX_REALIZATIONS, MAX_THETA_BINS, MAX_THETA_I_DEG, MAX_TOTAL_RAYS,
    axis_correlation_lengths, check_realization_rays,
};

pub use crate::fresnel::Fresnel;
pub use crate::geometry::Incident;
pub use crate::gonio::sampling::Sampling;
pub use crate::gonio::{Effects, FacetModel};
pub use crate::surface::{MAX_CORRELATION_LENGTH, Pattern, Spectrum, SurfaceSpec, axis_lengths};
pub use crate::table::TableSpec;

use crate::{Error, Result};
use serde::Serialize;
use std::path::Path;

/// Largest scene file [`Scene::load`] reads, in bytes (32 MiB).
///
/// The largest valid scene lists [`MAX_INCIDENT`] directions explicitly; written as run.json's
/// scene comes back (`[[beam.incident]]` tables of two shortest round-trip numbers, about 85
/// bytes each) that is about 8.5 MB, and every other section together is a few kilobytes. 32
/// MiB leaves room for hand formatting and comments nearly four times over.
pub const MAX_SCENE_BYTES: u64 = 32 << 20;

/// The default scene's TOML text (examples/scenes/default.toml), embedded in the library.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../examples/scenes/default.toml");

/// Facet material: channel names and Fresnel model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Material {
    /// Channel names, 1 to 32, distinct, of `[A-Za-z0-9_-]`.
    pub channels: Vec<String>,
    /// The reflectance model; its values have one entry per channel.
    #[serde(flatten)]
    pub fresnel: Fresnel,
    /// How a facet reflects (`material.facet`): a mirror, or a Lambertian reflector of albedo
    /// `reflectance`.
    pub facet: FacetModel,
}

/// The parallel beam: rays per incident direction and the list of incident directions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Beam {
    /// Rays launched per incident direction.
    pub rays: u64,
    /// Distinct incident directions, in the order they are traced and reported.
    pub incident: Vec<Incident>,
    /// How the rays' start points are placed on the tile (`beam.sampling`).
    pub sampling: Sampling,
    /// Independent replicates the rays of each direction and realization are dealt into, for
    /// the standard errors of stratified and Sobol starts (`beam.replicates`; 1 for independent
    /// starts).
    pub replicates: u32,
}

/// A validated scene.
///
/// Its parts are read through accessors ([`Scene::surface`], [`Scene::beam`], …) and cannot be
/// changed in place, so a `Scene` is always one that validation accepted. To derive a scene
/// from another, edit its [`SceneParts`] and validate them again ([`Scene::edit`], or the
/// shorthands [`Scene::with_alpha`], [`Scene::with_rays`], [`Scene::with_seed`],
/// [`Scene::with_points`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    pub(crate) seed: u64,
    pub(crate) surface: SurfaceSpec,
    pub(crate) effects: Effects,
    pub(crate) material: Material,
    pub(crate) beam: Beam,
    pub(crate) table: TableSpec,
}

/// The parts of a scene, open for editing; [`SceneParts::validate`] turns them into a
/// [`Scene`] through the same rules as a scene file.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneParts {
    /// The one seed every random stream of the run derives from.
    pub seed: u64,
    /// The random surface.
    pub surface: SurfaceSpec,
    /// Which effects are simulated.
    pub effects: Effects,
    /// Facet material.
    pub material: Material,
    /// The incident beam.
    pub beam: Beam,
    /// Outgoing-direction table resolution.
    pub table: TableSpec,
}

impl SceneParts {
    /// Validates the parts as a scene file would be validated (ranges, cross-field rules), so
    /// an edit that leaves an invalid scene is an [`Error::InvalidField`] naming the field.
    pub fn validate(self) -> Result<Scene> {
        let unchecked = Scene {
            seed: self.seed,
            surface: self.surface,
            effects: self.effects,
            material: self.material,
            beam: self.beam,
            table: self.table,
        };
        validate::resolve(raw::RawScene::from(&unchecked))
    }
}

impl Scene {
    /// Parses and validates a scene from TOML text. `origin` (a path, or `"<default>"`) names
    /// the text in syntax errors.
    ///
    /// Syntax errors, wrong types and unknown keys are [`Error::SceneSyntax`] with the toml
    /// crate's message (key and line); missing, out-of-range or conflicting values are
    /// [`Error::InvalidField`].
    ///
    /// ```
    /// use microsurf::scene::Scene;
    /// let s = Scene::from_toml_str("[surface]\nalpha = 0.2\n", "inline")?;
    /// assert_eq!((s.surface().alpha_x, s.surface().realizations), (0.2, 1));
    /// // A bad value names the field, the value and what is accepted.
    /// let e = Scene::from_toml_str("[surface]\nalpha = -1\n", "inline").unwrap_err();
    /// assert!(e.to_string().contains("surface.alpha = -1"));
    /// # Ok::<(), microsurf::Error>(())
    /// ```
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scene> {
        let raw: raw::RawScene = toml::from_str(text).map_err(|e| Error::SceneSyntax {
            origin: origin.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        validate::resolve(raw)
    }

    /// Validates a scene given as the JSON form a run.json holds under `scene` (the serialised
    /// [`Scene`]: the scene file's field names, every value explicit). Through the same
    /// deserialiser and validation as a TOML file, so it reads back as the same scene; `origin`
    /// names the source in errors.
    pub fn from_json_value(value: serde_json::Value, origin: &str) -> Result<Scene> {
        let raw: raw::RawScene = serde_json::from_value(value).map_err(|e| Error::SceneSyntax {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        validate::resolve(raw)
    }

    /// Reads and validates a scene file of at most [`MAX_SCENE_BYTES`] bytes.
    ///
    /// The file is read through a limit, so an endless or huge source (`/dev/zero`, a pipe
    /// that never ends) is an [`Error::SceneSyntax`] after [`MAX_SCENE_BYTES`] + 1 bytes, not a
    /// process that grows until the kernel kills it. Pipes and process substitution
    /// (`<(…)`) are still read.
    pub fn load(path: &Path) -> Result<Scene> {
        use std::io::Read;
        let origin = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| Error::io("reading", path, e))?;
        let mut bytes = Vec::new();
        file.take(MAX_SCENE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| Error::io("reading", path, e))?;
        if bytes.len() as u64 > MAX_SCENE_BYTES {
            return Err(Error::SceneSyntax {
                origin,
                message: format!(
                    "the file is larger than {} MiB ({MAX_SCENE_BYTES} bytes), the most a scene \
                     file may hold (the largest valid scene, {MAX_INCIDENT} explicit incident \
                     directions, takes about 8.5 MB)",
                    MAX_SCENE_BYTES >> 20
                ),
            });
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            Error::io(
                "reading",
                path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("not UTF-8 text: {e}"),
                ),
            )
        })?;
        let raw: raw::RawScene = toml::from_str(&text).map_err(|e| Error::SceneSyntax {
            origin: origin.clone(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        // A relative surface.heightmap is the scene file's neighbour.
        validate::resolve_in(raw, path.parent())
    }

    /// The built-in default scene ([`DEFAULT_SCENE_TOML`]).
    ///
    /// # Panics
    ///
    /// Never: the embedded text is a valid scene (tested).
    pub fn default_scene() -> Scene {
        Scene::from_toml_str(DEFAULT_SCENE_TOML, "<default>")
            .expect("the embedded default scene is valid")
    }

    /// The one seed every random stream of the run derives from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The random surface.
    pub fn surface(&self) -> &SurfaceSpec {
        &self.surface
    }

    /// Which effects are simulated.
    pub fn effects(&self) -> &Effects {
        &self.effects
    }

    /// Facet material.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// The incident beam.
    pub fn beam(&self) -> &Beam {
        &self.beam
    }

    /// Outgoing-direction table resolution.
    pub fn table(&self) -> &TableSpec {
        &self.table
    }

    /// The scene's parts, open for editing; [`SceneParts::validate`] makes a scene of them.
    pub fn to_parts(&self) -> SceneParts {
        SceneParts {
            seed: self.seed,
            surface: self.surface.clone(),
            effects: self.effects.clone(),
            material: self.material.clone(),
            beam: self.beam.clone(),
            table: self.table,
        }
    }

    /// A scene derived from this one: `change` edits a copy of its parts, which are then
    /// validated again.
    ///
    /// ```
    /// use microsurf::scene::Scene;
    /// let s = Scene::from_toml_str("[surface]\nalpha = 0.2\n", "inline")?;
    /// let t = s.edit(|p| p.effects.max_bounces = 1)?;
    /// assert_eq!((t.effects().max_bounces, t.surface().alpha_x), (1, 0.2));
    /// // An edit that breaks a rule is refused with the field's name.
    /// let e = s.edit(|p| p.beam.rays = 0).unwrap_err();
    /// assert!(e.to_string().contains("beam.rays = 0"), "{e}");
    /// # Ok::<(), microsurf::Error>(())
    /// ```
    pub fn edit(&self, change: impl FnOnce(&mut SceneParts)) -> Result<Scene> {
        let mut parts = self.to_parts();
        change(&mut parts);
        parts.validate()
    }

    /// The same scene with an isotropic roughness `alpha` (α_x = α_y = alpha).
    pub fn with_alpha(&self, alpha: f64) -> Result<Scene> {
        self.edit(|p| {
            p.surface.alpha_x = alpha;
            p.surface.alpha_y = alpha;
        })
    }

    /// The same scene with `rays` rays per incident direction.
    ///
    /// Replicates that the new count cannot give a ray each in every tile are lowered to what
    /// it can (stratified and Sobol beams become independent below 2 rays per tile).
    pub fn with_rays(&self, rays: u64) -> Result<Scene> {
        self.edit(|p| {
            p.beam.rays = rays;
            let per_tile = rays / p.surface.realizations.max(1) as u64;
            if p.beam.sampling != Sampling::Independent && u64::from(p.beam.replicates) > per_tile {
                if per_tile < 2 {
                    p.beam.sampling = Sampling::Independent;
                    p.beam.replicates = 1;
                } else {
                    p.beam.replicates = per_tile as u32;
                }
            }
        })
    }

    /// The same scene with its rays' starts placed by `sampling`, in the default number of
    /// replicates for it ([`default_replicates`]); the scene itself when it already uses
    /// `sampling` (its `beam.replicates` kept).
    pub fn with_sampling(&self, sampling: Sampling) -> Result<Scene> {
        if sampling == self.beam.sampling {
            // The scene's own sampling keeps its own `beam.replicates`.
            return Ok(self.clone());
        }
        self.edit(|p| {
            let per_tile = p.beam.rays / p.surface.realizations.max(1) as u64;
            p.beam.sampling = sampling;
            p.beam.replicates =
                incident::default_replicates(sampling, p.surface.realizations, per_tile);
        })
    }

    /// The same scene with another seed.
    pub fn with_seed(&self, seed: u64) -> Result<Scene> {
        self.edit(|p| p.seed = seed)
    }

    /// The same scene with `points` heightfield samples per realization.
    pub fn with_points(&self, points: usize) -> Result<Scene> {
        self.edit(|p| p.surface.points = points)
    }

    /// Number of spectral channels each path carries.
    pub fn channel_count(&self) -> usize {
        self.material.channels.len()
    }

    /// Channels of the run's tallies: the material's, followed (with `table.orders`) by the
    /// material's again for each scattering order ([`crate::table::ORDERS`]), so a tally's
    /// channel `(1 + k) · C + c` holds channel c of the paths of order k + 1.
    pub fn tally_channels(&self) -> usize {
        self.channel_count() * (self.tally_groups() + self.replicate_groups())
    }

    /// Channel groups of a run's tables: the total, and with `table.orders` one per
    /// scattering order.
    pub fn tally_groups(&self) -> usize {
        if self.table.orders {
            1 + crate::table::ORDERS
        } else {
            1
        }
    }

    /// Replicate groups a tally holds after [`Scene::tally_groups`] while it is traced: one per
    /// replicate of a stratified or Sobol beam, none for independent rays.
    pub fn replicate_groups(&self) -> usize {
        if self.beam.replicates > 1 {
            self.beam.replicates as usize
        } else {
            0
        }
    }

    /// A traced tally (of [`Scene::tally_channels`]) with its replicate groups folded into the
    /// total's standard errors ([`crate::table::replicates::fold`]).
    pub fn fold_replicates(&self, t: &crate::table::Tally) -> crate::table::Tally {
        crate::table::replicates::fold(
            t,
            self.channel_count(),
            self.tally_groups(),
            self.replicate_groups(),
        )
    }

    /// The scene as TOML that [`Scene::from_toml_str`] reads back to an equal scene: every
    /// value explicit, `alpha` when isotropic, a conductor preset by name, and the incident
    /// directions as `theta_i_deg` × `phi_i_deg` when they form that product (otherwise as
    /// a `[[beam.incident]]` list).
    pub fn to_toml_string(&self) -> String {
        match toml::to_string(&raw::RawScene::from(self)) {
            Ok(text) => format!("# microsurf scene (resolved)\n{text}"),
            // The raw structs hold only integers, floats, strings and lists of them, which
            // TOML can always represent; keep the error visible rather than panic.
            Err(e) => format!("# this scene could not be written as TOML: {e}\n"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene> {
        Scene::from_toml_str(text, "test.toml")
    }

    fn error(text: &str) -> String {
        match parse(text) {
            Ok(scene) => panic!("accepted: {scene:?}"),
            Err(e) => e.to_string(),
        }
    }

    const MINIMAL: &str = "[surface]\nalpha = 0.3\n";

    #[test]
    fn default_scene_parses() {
        let scene = Scene::default_scene();
        assert_eq!(scene.surface.alpha_x, 0.3);
        assert_eq!(scene.surface.alpha_y, 0.3);
        assert_eq!(scene.surface.points, 65_536);
        assert_eq!(scene.surface.correlation_length, 0.1);
        assert_eq!(scene.surface.realizations, 16);
        assert_eq!(scene.beam.rays, 500_000);
        assert_eq!(scene.beam.incident.len(), 4);
        assert_eq!(scene.channel_count(), 3);
        assert_eq!(
            scene.table,
            TableSpec {
                theta_bins: 45,
                phi_bins: 90,
                orders: false,
            }
        );
    }

    #[test]
    fn minimal_scene_gets_the_documented_defaults() {
        let scene = parse(MINIMAL).unwrap();
        assert_eq!(scene.seed, 1);
        assert_eq!(
            scene.surface,
            SurfaceSpec {
                alpha_x: 0.3,
                alpha_y: 0.3,
                correlation_length: 0.05,
                points: 262_144,
                pattern: Pattern::Jittered,
                realizations: 1,
                spectrum: crate::surface::Spectrum::Gaussian,
                orientation_deg: 0.0,
                heightmap: None,
            }
        );
        assert_eq!(
            scene.effects,
            Effects {
                shadowing: true,
                masking: true,
                max_bounces: 32
            }
        );
        assert_eq!(scene.material.channels, ["r", "g", "b"]);
        assert_eq!(
            scene.material.fresnel,
            Fresnel::None {
                reflectance: vec![1.0; 3]
            }
        );
        assert_eq!(scene.beam.rays, 1_000_000);
        let theta: Vec<f64> = scene.beam.incident.iter().map(|d| d.theta_i_deg).collect();
        assert_eq!(theta, [0.0, 30.0, 60.0]);
        assert!(scene.beam.incident.iter().all(|d| d.phi_i_deg == 0.0));
        assert_eq!(
            scene.table,
            TableSpec {
                theta_bins: 45,
                phi_bins: 90,
                orders: false,
            }
        );
    }

    #[test]
    fn without_masking_max_bounces_defaults_to_one() {
        let scene = parse(&format!("{MINIMAL}[effects]\nmasking = false\n")).unwrap();
        assert_eq!(scene.effects.max_bounces, 1);
        assert!(!scene.effects.masking);
    }

    #[test]
    fn incident_directions_are_theta_major() {
        let scene = parse(&format!(
            "{MINIMAL}[beam]\ntheta_i_deg = [10, 20]\nphi_i_deg = [0, 90, 180]\n"
        ))
        .unwrap();
        let pairs: Vec<(f64, f64)> = scene
            .beam
            .incident
            .iter()
            .map(|d| (d.theta_i_deg, d.phi_i_deg))
            .collect();
        assert_eq!(
            pairs,
            [
                (10., 0.),
                (10., 90.),
                (10., 180.),
                (20., 0.),
                (20., 90.),
                (20., 180.)
            ]
        );
    }

    #[test]
    fn numbers_broadcast_to_every_channel() {
        let scene = parse(&format!(
            "{MINIMAL}[material]\nchannels = [\"a\", \"b\", \"c\", \"d\"]\nfresnel = \"schlick\"\nf0 = 0.04\n"
        ))
        .unwrap();
        assert_eq!(
            scene.material.fresnel,
            Fresnel::Schlick { f0: vec![0.04; 4] }
        );
        assert_eq!(scene.channel_count(), 4);
    }

    #[test]
    fn conductor_preset_keeps_its_name_and_values() {
        let scene = parse(&format!(
            "{MINIMAL}[material]\nfresnel = \"conductor\"\npreset = \"aluminum\"\n"
        ))
        .unwrap();
        let al = conductor_preset("aluminium").unwrap();
        assert_eq!(
            scene.material.fresnel,
            Fresnel::Conductor {
                preset: Some("aluminium".into()),
                eta: al.eta.to_vec(),
                k: al.k.to_vec(),
            }
        );
    }

    #[test]
    fn conductor_with_explicit_eta_and_k() {
        let scene = parse(&format!(
            "{MINIMAL}[material]\nchannels = [\"x\"]\nfresnel = \"conductor\"\neta = [0.2]\nk = 3\n"
        ))
        .unwrap();
        assert_eq!(
            scene.material.fresnel,
            Fresnel::Conductor {
                preset: None,
                eta: vec![0.2],
                k: vec![3.0]
            }
        );
    }

    #[test]
    fn conductor_needs_eta_and_k_without_a_preset() {
        let e = error(&format!(
            "{MINIMAL}[material]\nfresnel = \"conductor\"\neta = 1\n"
        ));
        assert!(e.contains("material.k") && e.contains("required"), "{e}");
    }

    #[test]
    fn preset_with_other_values_is_rejected() {
        let e = error(&format!(
            "{MINIMAL}[material]\nfresnel = \"conductor\"\npreset = \"gold\"\neta = 1\n"
        ));
        assert!(e.contains("material.eta") && e.contains("preset"), "{e}");
    }

    #[test]
    fn schlick_needs_f0() {
        let e = error(&format!("{MINIMAL}[material]\nfresnel = \"schlick\"\n"));
        assert!(e.contains("material.f0") && e.contains("required"), "{e}");
    }

    #[test]
    fn missing_surface_is_an_error() {
        let e = error("seed = 3\n");
        assert!(e.contains("surface") && e.contains("alpha"), "{e}");
        let e = error("[surface]\npoints = 10\n");
        assert!(e.contains("surface.alpha") && e.contains("required"), "{e}");
    }

    #[test]
    fn out_of_range_values_name_the_field_and_the_range() {
        let cases = [
            (
                "[surface]\nalpha = 5.5\n",
                "surface.alpha = 5.5: a finite number > 0 and <= 5",
            ),
            ("[surface]\nalpha = inf\n", "surface.alpha = inf"),
            (
                "[surface]\nalpha = 0.3\ncorrelation_length = 0.6\n",
                "surface.correlation_length = 0.6",
            ),
            (
                "[surface]\nalpha = 0.3\npattern = \"grid\"\n",
                "surface.pattern = \"grid\"",
            ),
            ("seed = -1\n[surface]\nalpha = 0.3\n", "seed = -1"),
            (
                &format!("{MINIMAL}[effects]\nmax_bounces = 2000\n"),
                "effects.max_bounces = 2000: an integer from 1 to 1024",
            ),
            (
                &format!("{MINIMAL}[beam]\nphi_i_deg = 360\n"),
                "beam.phi_i_deg = 360",
            ),
            (
                &format!("{MINIMAL}[beam]\ntheta_i_deg = [0, 30, 30]\n"),
                "beam.theta_i_deg[2] = 30: distinct angles",
            ),
            (
                &format!("{MINIMAL}[beam]\ntheta_i_deg = []\n"),
                "beam.theta_i_deg = []",
            ),
            (
                &format!(
                    "{MINIMAL}[beam]\nrays = 100000000000\ntheta_i_deg = [0, 10, 20, 30, 40, 50, 60, 70, 80, 85, 89]\n"
                ),
                "beam.rays = 100000000000: beam.rays × incident directions at most 10^12",
            ),
            (
                &format!("{MINIMAL}[table]\ntheta_bins = 1801\n"),
                "table.theta_bins = 1801: an integer from 1 to 1800",
            ),
            (
                &format!("{MINIMAL}[material]\nfresnel = \"conductor\"\neta = 0\nk = 1\n"),
                "material.eta = 0",
            ),
            (
                &format!("{MINIMAL}[material]\nfresnel = \"conductor\"\neta = 1\nk = [1, -1, 1]\n"),
                "material.k[1] = -1",
            ),
            (
                &format!("{MINIMAL}[material]\nchannels = []\n"),
                "material.channels",
            ),
        ];
        for (text, expected) in cases {
            let e = error(text);
            assert!(
                e.contains(expected),
                "{text:?}\n  gave {e:?}\n  want {expected:?}"
            );
        }
    }

    #[test]
    fn large_seeds_are_written_as_strings() {
        let scene = parse(&format!("seed = \"18446744073709551615\"\n{MINIMAL}")).unwrap();
        assert_eq!(scene.seed, u64::MAX);
        assert_eq!(parse(&scene.to_toml_string()).unwrap(), scene);
    }

    #[test]
    fn explicit_incident_list_is_accepted_and_checked() {
        let scene = parse(&format!(
            "{MINIMAL}[beam]\nincident = [{{ theta_i_deg = 30, phi_i_deg = 0 }}, {{ theta_i_deg = 0, phi_i_deg = 90 }}]\n"
        ))
        .unwrap();
        assert_eq!(
            scene.beam.incident,
            [
                Incident {
                    theta_i_deg: 30.0,
                    phi_i_deg: 0.0
                },
                Incident {
                    theta_i_deg: 0.0,
                    phi_i_deg: 90.0
                }
            ]
        );
        assert_eq!(parse(&scene.to_toml_string()).unwrap(), scene);
        let e = error(&format!(
            "{MINIMAL}[beam]\nincident = [{{ theta_i_deg = 30, phi_i_deg = 0 }}, {{ theta_i_deg = 30, phi_i_deg = 0 }}]\n"
        ));
        assert!(
            e.contains("beam.incident[1]") && e.contains("repeats beam.incident[0]"),
            "{e}"
        );
        let e = error(&format!(
            "{MINIMAL}[beam]\ntheta_i_deg = 0\nincident = [{{ theta_i_deg = 30, phi_i_deg = 0 }}]\n"
        ));
        assert!(e.contains("beam.incident") && e.contains("not both"), "{e}");
    }

    #[test]
    fn to_toml_round_trips_non_default_values() {
        let text = r#"
            seed = 42
            [surface]
            alpha_x = 0.12345678901234567
            alpha_y = 2e-3
            correlation_length = 0.05
            points = 1000
            pattern = "uniform"
            [effects]
            shadowing = false
            masking = false
            [material]
            channels = ["450nm", "550nm"]
            fresnel = "schlick"
            f0 = [0.04, 0.9]
            [beam]
            rays = 12345
            theta_i_deg = [89.5, 0.1]
            phi_i_deg = [359.9, 1e-9]
            [table]
            theta_bins = 7
            phi_bins = 3
        "#;
        let scene = parse(text).unwrap();
        let back = parse(&scene.to_toml_string()).unwrap();
        assert_eq!(back, scene);
    }

    #[test]
    fn run_json_scene_object_reads_back_as_a_scene() {
        // run.json's `scene` is the derived Serialize of Scene; written as TOML it must parse.
        for text in [
            DEFAULT_SCENE_TOML,
            &format!("{MINIMAL}[material]\nfresnel = \"conductor\"\npreset = \"copper\"\n"),
        ] {
            let scene = parse(text).unwrap();
            let table = toml::Table::try_from(&scene).unwrap();
            let back = parse(&toml::to_string(&table).unwrap()).unwrap();
            assert_eq!(back, scene);
        }
    }

    #[test]
    fn load_names_the_file_in_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, "[surface\n").unwrap();
        let e = Scene::load(&path).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("line 1"), "{e}");
        let e = Scene::load(&dir.path().join("absent.toml")).unwrap_err();
        assert!(
            matches!(
                e,
                Error::Io {
                    action: "reading",
                    ..
                }
            ),
            "{e}"
        );
    }
}
