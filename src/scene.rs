//! Scenes: the TOML a user writes, validated into the resolved [`Scene`] the simulator runs.
//!
//! The resolved scene serialises to the `scene` object of run.json; that object uses the same
//! field names as the TOML, so it can be read back as a scene.

use serde::Serialize;

/// How sample points are laid on the unit torus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Pattern {
    /// Independent uniform points.
    Uniform,
    /// One uniform point per cell of a near-square stratification with exactly `points` cells.
    Jittered,
}

/// The random surface.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurfaceSpec {
    /// Beckmann α along x: √2 × RMS slope ∂h/∂x.
    pub alpha_x: f64,
    /// Beckmann α along y.
    pub alpha_y: f64,
    /// Correlation length of the Gaussian autocorrelation exp(−r²/ℓ²), torus units.
    /// For anisotropic surfaces this is the geometric mean √(ℓx ℓy).
    pub correlation_length: f64,
    /// Number of sample points (vertices before duplicates are merged).
    pub points: usize,
    pub pattern: Pattern,
}

/// Which physical effects are simulated.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Effects {
    /// Trace the beam's first hit (true) or light facets by projected area without occlusion.
    pub shadowing: bool,
    /// Trace reflected rays against the surface (true) or let them leave after one bounce.
    pub masking: bool,
    /// Reflections allowed before a path that hits the surface again is terminated.
    pub max_bounces: u32,
}

/// The facet reflectance model, one value per channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "fresnel", rename_all = "lowercase")]
pub enum Fresnel {
    /// A constant reflectance per channel.
    None { reflectance: Vec<f64> },
    /// Schlick's approximation with normal-incidence reflectance `f0` per channel.
    Schlick { f0: Vec<f64> },
    /// A conductor with complex index of refraction n + ik per channel.
    Conductor {
        #[serde(skip_serializing_if = "Option::is_none")]
        preset: Option<String>,
        eta: Vec<f64>,
        k: Vec<f64>,
    },
}

/// Facet material: channel names and Fresnel model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Material {
    pub channels: Vec<String>,
    #[serde(flatten)]
    pub fresnel: Fresnel,
}

/// One incident direction, in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Incident {
    pub theta_i_deg: f64,
    pub phi_i_deg: f64,
}

/// The parallel beam: rays per incident direction and the list of incident directions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Beam {
    pub rays: u64,
    pub incident: Vec<Incident>,
}

/// Resolution of the outgoing-direction table: uniform bins in θo ∈ [0°, 90°] and φo ∈ [0°, 360°).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TableSpec {
    pub theta_bins: usize,
    pub phi_bins: usize,
}

/// A validated scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    pub seed: u64,
    pub surface: SurfaceSpec,
    pub effects: Effects,
    pub material: Material,
    pub beam: Beam,
    pub table: TableSpec,
}
