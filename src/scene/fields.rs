//! Every scene key, documented once: the table of docs/scene.md is checked against [`FIELDS`]
//! row by row (tests/docs.rs), and every entry is checked to be a key the scene parser knows.
//!
//! The strings are the table's cells as written in docs/scene.md (Markdown inline text), so a
//! change of a default or a range is made here and in the document together.

/// One scene key: its dotted name and what docs/scene.md says about it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldDoc {
    /// Dotted TOML path, e.g. `surface.alpha`; `beam.incident[].theta_i_deg` is a key of each
    /// entry of the `beam.incident` list.
    pub name: &'static str,
    /// The TOML type accepted.
    pub ty: &'static str,
    /// The value taken when the key is absent (`—` when there is none, or when it is
    /// required).
    pub default: &'static str,
    /// The accepted values, and the rules that tie the key to others.
    pub range: &'static str,
    /// What the key controls.
    pub meaning: &'static str,
}

const fn field(
    name: &'static str,
    ty: &'static str,
    default: &'static str,
    range: &'static str,
    meaning: &'static str,
) -> FieldDoc {
    FieldDoc {
        name,
        ty,
        default,
        range,
        meaning,
    }
}

/// Every key of a scene file, in the order of docs/scene.md's table.
pub const FIELDS: &[FieldDoc] = &[
    field(
        "seed",
        "integer",
        "`1`",
        "0 to 2⁶⁴−1 (above 2⁶³−1 as a decimal string, e.g. `\"18446744073709551615\"`)",
        "Seed of every random stream in the run (surface, rays); written to every output.",
    ),
    field(
        "surface.alpha",
        "float",
        "required*",
        "(0, 5]",
        "Isotropic Beckmann α = √⟨\\|∇h\\|²⟩ (√2 × RMS slope per axis).",
    ),
    field(
        "surface.alpha_x",
        "float",
        "—",
        "(0, 5]; with `alpha_y`, not with `alpha`; αx/αy from 1/100 to 100",
        "Anisotropic Beckmann α along x (√2 × RMS slope along x).",
    ),
    field(
        "surface.alpha_y",
        "float",
        "—",
        "(0, 5]; with `alpha_x`, not with `alpha`",
        "Anisotropic Beckmann α along y (√2 × RMS slope along y).",
    ),
    field(
        "surface.correlation_length",
        "float",
        "`0.05`",
        "(0, 0.5], and ≤ 0.5·√(αmin/αmax) when anisotropic; at most 4·10⁶ Fourier modes and \
         modes × points ≤ 5·10¹⁰",
        "Length ℓ of the autocorrelation, in torus units: exp(−r²/ℓ²) for the Gaussian \
         spectrum, exp(−r/ℓ) for the exponential, the roll-off of the power law (for \
         anisotropic surfaces the geometric mean √(ℓx ℓy); each axis's length must be ≤ 0.5).",
    ),
    field(
        "surface.spectrum",
        "string",
        "`\"gaussian\"`",
        "`\"gaussian\"`, `\"exponential\"`, `\"power_law\"`",
        "The height spectrum: Gaussian autocorrelation; exponential exp(−r/ℓ) (von Kármán, \
         Hurst ½); or the von Kármán power law S ∝ (1 + 4π²ℓ²k²)^−(H+1). Every kind is a \
         Gaussian random field scaled to exactly the requested α.",
    ),
    field(
        "surface.cutoff_length",
        "float",
        "ℓ/2",
        "(0, `correlation_length`], and ≥ 4/√points; only with `exponential` or `power_law`",
        "Shortest wavelength kept, torus units: these spectra's slope variance grows without \
         bound with the wave number. The mesh resolves it with √points × cutoff points \
         (12.8 at the default gives the measured α within 0.4 %).",
    ),
    field(
        "surface.hurst",
        "float",
        "0.8",
        "(0, 1); only with `power_law`",
        "Hurst exponent H of the power law (roughness exponent; ½ is the exponential).",
    ),
    field(
        "surface.orientation_deg",
        "float",
        "`0`",
        "[−180, 180]; 0 unless anisotropic",
        "Angle of the anisotropy axes from +x toward +y, degrees: `alpha_x` is the roughness \
         along (cos θ, sin θ) and `alpha_y` along (−sin θ, cos θ).",
    ),
    field(
        "surface.heightmap",
        "string",
        "—",
        "a .gsf, .npy, .exr (one float channel), .png (16-bit grey) or .txt/.asc/.dat path, relative to the scene file",
        "A measured map to make the surface from instead of a synthesised spectrum ([Measured heightmaps](run-directory.md#measured-heightmaps)); `alpha`, `alpha_x`, `alpha_y`, `correlation_length`, `spectrum` and `orientation_deg` are then the map's and may not be given.",
    ),
    field(
        "surface.heightmap_sha256",
        "string",
        "—",
        "64 hex digits; only with `heightmap`",
        "SHA-256 of the map, written by microsurf into a resolved scene (run.json); a build refuses a map that no longer matches.",
    ),
    field(
        "surface.pixel_size",
        "float",
        "from a .gsf",
        "> 0; only with `heightmap`, required unless the file carries it",
        "Lateral pixel pitch, in the length unit of the heights (after `z_scale`).",
    ),
    field(
        "surface.z_scale",
        "float",
        "1 (a .gsf: its ZUnits)",
        "> 0; only with `heightmap`; required for .png",
        "Stored value × `z_scale` = height, in the unit of `pixel_size`.",
    ),
    field(
        "surface.periodize",
        "string",
        "\"spectrum\"",
        "`\"spectrum\"`, `\"periodic\"`, `\"mirror\"`; only with `heightmap`",
        "How the map becomes the torus: periodic fields with its spectrum and α (any number of realizations), its points as one period, or its points mirrored about its edges.",
    ),
    field(
        "surface.detrend",
        "string",
        "\"plane\"",
        "`\"none\"`, `\"mean\"`, `\"plane\"`, `\"quadratic\"`; only with `heightmap`",
        "Least-squares form removed before anything else, reported in run.json.",
    ),
    field(
        "surface.fill_nan",
        "bool",
        "false",
        "`true`, `false`; only with `heightmap`",
        "Fill NaN (missing) pixels from their neighbours; without it a map with NaN pixels is refused.",
    ),
    field(
        "surface.points",
        "integer",
        "`262144` (2¹⁸)",
        "1 to 50 000 000",
        "Sample points (mesh vertices before duplicates are merged).",
    ),
    field(
        "surface.realizations",
        "integer",
        "`1`",
        "1 to 1 024; realizations × points ≤ 5·10⁷ and realizations × points × Fourier modes \
         ≤ 5·10¹⁰; `beam.rays` ≥ realizations",
        "Independent tiles of these statistics simulated and averaged \
         ([Ensembles](../ARCHITECTURE.md#ensembles-error-bars-that-include-the-tile)); 1 is one \
         tile, whose error bars hold ray noise only. The default scene file sets 16.",
    ),
    field(
        "surface.pattern",
        "string",
        "`\"jittered\"`",
        "`\"uniform\"`, `\"jittered\"`",
        "Independent uniform points, or one uniform point per cell of a near-square \
         stratification.",
    ),
    field(
        "effects.shadowing",
        "bool",
        "`true`",
        "`true`, `false`",
        "Trace the beam's first hit (`false`: facets are lit by projected area, no occlusion).",
    ),
    field(
        "effects.masking",
        "bool",
        "`true`",
        "`true`, `false`",
        "Trace reflected rays against the surface (`false`: they leave after one bounce).",
    ),
    field(
        "effects.max_bounces",
        "integer",
        "`32` with masking, `1` without",
        "1 to 1024; must be 1 when `masking = false`",
        "Reflections allowed per path; a path that hits the surface again after its last \
         allowed bounce is counted as terminated.",
    ),
    field(
        "material.channels",
        "list of strings",
        "`[\"r\", \"g\", \"b\"]`",
        "1 to 32 distinct names of 1 to 24 characters `A-Z a-z 0-9 _ -`",
        "Channel names; they become EXR channel names (`<name>.stderr` must fit EXR's 31-byte \
         channel names) and CSV values.",
    ),
    field(
        "material.facet",
        "string",
        "`\"mirror\"`",
        "`\"mirror\"`, `\"lambertian\"`; `lambertian` only with `fresnel = \"none\"`",
        "How a facet reflects: by the mirror law, or into the cosine-weighted hemisphere about \
         its normal with albedo `reflectance` (Lambertian facets: Oren–Nayar's surfaces).",
    ),
    field(
        "material.fresnel",
        "string",
        "`\"none\"`",
        "`\"none\"`, `\"schlick\"`, `\"conductor\"`",
        "Reflectance model. Keys of the other modes are errors.",
    ),
    field(
        "material.reflectance",
        "float or list",
        "`1.0`",
        "each in [0, 1]; one number or one per channel",
        "`fresnel = \"none\"`: constant reflectance.",
    ),
    field(
        "material.f0",
        "float or list",
        "required with `schlick`",
        "each in [0, 1]; one number or one per channel",
        "`fresnel = \"schlick\"`: reflectance at normal incidence, F = F0 + (1 − F0)(1 − cos θ)⁵.",
    ),
    field(
        "material.eta",
        "float or list",
        "required with `conductor` unless `preset`",
        "each in [0.001, 1000]; one number or one per channel",
        "`fresnel = \"conductor\"`: real part n of the complex index of refraction.",
    ),
    field(
        "material.k",
        "float or list",
        "required with `conductor` unless `preset`",
        "each in [0, 1000]; one number or one per channel",
        "`fresnel = \"conductor\"`: extinction coefficient k.",
    ),
    field(
        "material.preset",
        "string",
        "—",
        "`\"gold\"`, `\"silver\"`, `\"copper\"`, `\"aluminium\"` (alias `\"aluminum\"`); needs \
         exactly 3 channels",
        "`fresnel = \"conductor\"`: RGB n and k of a named metal, applied to the channels in r, \
         g, b order. With a preset, `eta` and `k` must be omitted (or equal the preset's values, \
         as run.json writes them).",
    ),
    field(
        "beam.rays",
        "integer",
        "`1000000`",
        "1 to 10¹¹; rays × incident directions ≤ 10¹²; ≥ `surface.realizations`",
        "Rays launched per incident direction (split evenly over the realizations).",
    ),
    field(
        "beam.theta_i_deg",
        "float or list",
        "`[0, 30, 60]`",
        "each in [0, 89.99], distinct, non-empty",
        "Incident polar angles from the macro normal (the limit is explained below the table).",
    ),
    field(
        "beam.phi_i_deg",
        "float or list",
        "`0`",
        "each in [0, 360), distinct, non-empty",
        "Incident azimuths from +x, counter-clockwise. The incident directions are the product \
         θ × φ, θ-major (at most 100 000).",
    ),
    field(
        "beam.incident",
        "list of `{ theta_i_deg, phi_i_deg }`",
        "—",
        "not with `theta_i_deg` / `phi_i_deg`; 1 to 100 000 distinct directions",
        "An explicit list of incident directions instead of the product (the form run.json's \
         `scene.beam` uses).",
    ),
    field(
        "beam.incident[].theta_i_deg",
        "float",
        "required in each entry",
        "[0, 89.99]",
        "Polar angle of one listed incident direction.",
    ),
    field(
        "beam.incident[].phi_i_deg",
        "float",
        "required in each entry",
        "[0, 360)",
        "Azimuth of one listed incident direction.",
    ),
    field(
        "beam.sampling",
        "string",
        "`\"sobol\"` (`\"independent\"` below 2 rays per tile)",
        "`\"independent\"`, `\"stratified\"`, `\"sobol\"`",
        "Where the rays start on the tile: Owen-scrambled Sobol points, one multi-jittered \
         point per stratum of a grid, or independent uniform points. Sobol and stratified \
         starts spread the rays evenly and their errors come from independent replicates \
         (`beam.replicates`); see [sampling](sampling.md).",
    ),
    field(
        "beam.replicates",
        "integer",
        "1 (independent); 16 for one tile, 2 for an ensemble, at most the rays per tile",
        "1 with `\"independent\"`; 2 to 64 otherwise, at most `beam.rays` / realizations",
        "Independent replicates the rays of each direction and tile are dealt into (ray g into \
         replicate g mod K, each with its own scramble); the spread between them is the \
         standard error, with K − 1 degrees of freedom.",
    ),
    field(
        "table.theta_bins",
        "integer",
        "`45`",
        "1 to 1800",
        "Uniform bins in θo over [0°, 90°].",
    ),
    field(
        "table.phi_bins",
        "integer",
        "`90`",
        "1 to 3600",
        "Uniform bins in φo over [0°, 360°).",
    ),
    field(
        "table.orders",
        "bool",
        "`false`",
        "`true`, `false`",
        "Also write `orders.csv`: the table of the paths that left after exactly 1, 2 and ≥ 3 \
         bounces, each with its standard errors; the three add up to table.csv.",
    ),
];
