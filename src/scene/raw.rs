//! The scene file exactly as written: every key optional, nothing validated yet.
//!
//! These structs are the TOML schema. Unknown keys are rejected by serde
//! (`deny_unknown_fields`), wrong types by the toml crate; both become
//! [`Error::SceneSyntax`](crate::Error::SceneSyntax) with a message naming the key and line.
//! Ranges, defaults and cross-field rules live in `validate.rs`. The same structs, filled from
//! a resolved [`Scene`], are what [`Scene::to_toml_string`] writes.

use super::presets::conductor_preset;
use super::{Fresnel, Incident, Pattern, Scene, Spectrum};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The whole file.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawScene {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<RawSeed>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<RawSurface>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effects: Option<RawEffects>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<RawMaterial>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beam: Option<RawBeam>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<RawTable>,
}

/// `[surface]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSurface {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_x: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_y: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation_length: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pattern: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realizations: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hurst: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cutoff_length: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heightmap: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heightmap_sha256: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixel_size: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_scale: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub periodize: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detrend: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill_nan: Option<bool>,
}

/// `[effects]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEffects {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shadowing: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub masking: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_bounces: Option<i64>,
}

/// `[material]`: the keys of every Fresnel mode; which are allowed depends on `fresnel`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMaterial {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channels: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fresnel: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reflectance: Option<NumOrList>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f0: Option<NumOrList>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<NumOrList>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<NumOrList>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub facet: Option<String>,
}

/// `[beam]`: either the product `theta_i_deg` × `phi_i_deg` or an explicit `incident` list
/// (the form run.json's `scene.beam` uses).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBeam {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rays: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_i_deg: Option<NumOrList>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_i_deg: Option<NumOrList>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub incident: Option<Vec<RawIncident>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampling: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replicates: Option<i64>,
}

/// One entry of `beam.incident`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawIncident {
    pub theta_i_deg: f64,
    pub phi_i_deg: f64,
}

/// `[table]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTable {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_bins: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_bins: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orders: Option<bool>,
}

/// `seed`: a TOML integer, or a decimal string for seeds above `i64::MAX` (TOML integers are
/// 64-bit signed).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum RawSeed {
    Int(i64),
    Text(String),
}

impl<'de> Deserialize<'de> for RawSeed {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct SeedVisitor;
        impl Visitor<'_> for SeedVisitor {
            type Value = RawSeed;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an integer, or a decimal string for seeds above 9223372036854775807")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawSeed, E> {
                Ok(RawSeed::Int(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawSeed, E> {
                Ok(i64::try_from(v).map_or_else(|_| RawSeed::Text(v.to_string()), RawSeed::Int))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawSeed, E> {
                Ok(RawSeed::Text(v.to_owned()))
            }
        }
        deserializer.deserialize_any(SeedVisitor)
    }
}

impl Serialize for RawSeed {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            RawSeed::Int(v) => serializer.serialize_i64(*v),
            RawSeed::Text(v) => serializer.serialize_str(v),
        }
    }
}

/// A value given either as one number (broadcast) or as a list.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum NumOrList {
    One(f64),
    Many(Vec<f64>),
}

impl<'de> Deserialize<'de> for NumOrList {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct NumOrListVisitor;
        impl<'de> Visitor<'de> for NumOrListVisitor {
            type Value = NumOrList;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a list of numbers")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<NumOrList, E> {
                Ok(NumOrList::One(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<NumOrList, E> {
                Ok(NumOrList::One(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<NumOrList, E> {
                Ok(NumOrList::One(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<NumOrList, A::Error> {
                let mut values = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(4096));
                while let Some(v) = seq.next_element::<f64>()? {
                    values.push(v);
                }
                Ok(NumOrList::Many(values))
            }
        }
        deserializer.deserialize_any(NumOrListVisitor)
    }
}

impl Serialize for NumOrList {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            NumOrList::One(v) => serializer.serialize_f64(*v),
            NumOrList::Many(v) => v.serialize(serializer),
        }
    }
}

impl From<&Scene> for RawScene {
    /// The TOML form of a resolved scene: every value explicit, `alpha` when isotropic, a
    /// preset by name when its values are the preset's, and incident directions as
    /// `theta_i_deg` × `phi_i_deg` when they form that product (else as an `incident` list).
    fn from(scene: &Scene) -> Self {
        let s = &scene.surface;
        let isotropic = s.alpha_x == s.alpha_y;
        let surface = RawSurface {
            alpha: isotropic.then_some(s.alpha_x),
            alpha_x: (!isotropic).then_some(s.alpha_x),
            alpha_y: (!isotropic).then_some(s.alpha_y),
            correlation_length: Some(s.correlation_length),
            points: Some(saturating_i64(s.points as u64)),
            pattern: Some(
                match s.pattern {
                    Pattern::Uniform => "uniform",
                    Pattern::Jittered => "jittered",
                }
                .to_owned(),
            ),
            realizations: Some(saturating_i64(s.realizations as u64)),
            spectrum: Some(
                match s.spectrum {
                    Spectrum::Gaussian => "gaussian",
                    Spectrum::Exponential { .. } => "exponential",
                    Spectrum::PowerLaw { .. } => "power_law",
                }
                .to_owned(),
            ),
            hurst: match s.spectrum {
                Spectrum::PowerLaw { hurst, .. } => Some(hurst),
                _ => None,
            },
            cutoff_length: match s.spectrum {
                Spectrum::Gaussian => None,
                Spectrum::Exponential { cutoff_length }
                | Spectrum::PowerLaw { cutoff_length, .. } => Some(cutoff_length),
            },
            orientation_deg: Some(s.orientation_deg),
            ..RawSurface::default()
        };
        let surface = match &s.heightmap {
            None => surface,
            // The map's own α and length, with the map named by its resolved path and digest
            // (so that the scene reads back without reading the map again).
            Some(m) => RawSurface {
                spectrum: None,
                hurst: None,
                cutoff_length: None,
                orientation_deg: None,
                heightmap: Some(m.path.display().to_string()),
                heightmap_sha256: Some(m.sha256.clone()),
                pixel_size: m.pixel_size,
                z_scale: m.z_scale,
                periodize: Some(m.periodize.name().to_owned()),
                detrend: Some(m.detrend.name().to_owned()),
                fill_nan: Some(m.fill_nan),
                ..surface
            },
        };
        let effects = RawEffects {
            shadowing: Some(scene.effects.shadowing),
            masking: Some(scene.effects.masking),
            max_bounces: Some(i64::from(scene.effects.max_bounces)),
        };
        let mut material = RawMaterial {
            channels: Some(scene.material.channels.clone()),
            facet: Some(scene.material.facet.name().to_owned()),
            ..RawMaterial::default()
        };
        match &scene.material.fresnel {
            Fresnel::None { reflectance } => {
                material.fresnel = Some("none".to_owned());
                material.reflectance = Some(NumOrList::Many(reflectance.clone()));
            }
            Fresnel::Schlick { f0 } => {
                material.fresnel = Some("schlick".to_owned());
                material.f0 = Some(NumOrList::Many(f0.clone()));
            }
            Fresnel::Conductor { preset, eta, k } => {
                material.fresnel = Some("conductor".to_owned());
                material.preset = preset.clone();
                let is_preset = preset
                    .as_deref()
                    .and_then(conductor_preset)
                    .is_some_and(|p| p.eta[..] == eta[..] && p.k[..] == k[..]);
                if !is_preset {
                    material.eta = Some(NumOrList::Many(eta.clone()));
                    material.k = Some(NumOrList::Many(k.clone()));
                }
            }
        }
        let mut beam = RawBeam {
            rays: Some(saturating_i64(scene.beam.rays)),
            sampling: Some(scene.beam.sampling.name().to_string()),
            replicates: Some(i64::from(scene.beam.replicates)),
            ..RawBeam::default()
        };
        match as_product(&scene.beam.incident) {
            Some((theta, phi)) => {
                beam.theta_i_deg = Some(NumOrList::Many(theta));
                beam.phi_i_deg = Some(NumOrList::Many(phi));
            }
            None => {
                beam.incident = Some(
                    scene
                        .beam
                        .incident
                        .iter()
                        .map(|d| RawIncident {
                            theta_i_deg: d.theta_i_deg,
                            phi_i_deg: d.phi_i_deg,
                        })
                        .collect(),
                );
            }
        }
        let table = RawTable {
            theta_bins: Some(saturating_i64(scene.table.theta_bins as u64)),
            phi_bins: Some(saturating_i64(scene.table.phi_bins as u64)),
            orders: Some(scene.table.orders),
        };
        RawScene {
            seed: Some(
                i64::try_from(scene.seed)
                    .map_or_else(|_| RawSeed::Text(scene.seed.to_string()), RawSeed::Int),
            ),
            surface: Some(surface),
            effects: Some(effects),
            material: Some(material),
            beam: Some(beam),
            table: Some(table),
        }
    }
}

/// Counts above `i64::MAX` cannot be written as TOML integers; no valid scene has one.
fn saturating_i64(v: u64) -> i64 {
    i64::try_from(v).unwrap_or(i64::MAX)
}

/// The (θ list, φ list) whose theta-major product is exactly `incident`, with distinct
/// entries in each list, if there is one.
fn as_product(incident: &[Incident]) -> Option<(Vec<f64>, Vec<f64>)> {
    let first = incident.first()?;
    let phi: Vec<f64> = incident
        .iter()
        .take_while(|d| d.theta_i_deg == first.theta_i_deg)
        .map(|d| d.phi_i_deg)
        .collect();
    if !incident.len().is_multiple_of(phi.len()) {
        return None;
    }
    let theta: Vec<f64> = incident
        .iter()
        .step_by(phi.len())
        .map(|d| d.theta_i_deg)
        .collect();
    let is_product = incident
        .iter()
        .enumerate()
        .all(|(i, d)| d.theta_i_deg == theta[i / phi.len()] && d.phi_i_deg == phi[i % phi.len()]);
    (is_product && all_distinct(&theta) && all_distinct(&phi)).then_some((theta, phi))
}

fn all_distinct(values: &[f64]) -> bool {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.windows(2).all(|w| w[0] != w[1])
}
