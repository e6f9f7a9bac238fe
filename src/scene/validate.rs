//! Raw scene → resolved [`Scene`]: defaults, ranges and cross-field rules.
//!
//! Every rejection is an [`Error::InvalidField`] naming the dotted field, the value as given
//! and what is accepted. Numbers must be finite (TOML allows `nan` and `inf` literals).
//! `[beam]` is checked in `incident.rs`.

pub use super::field::{MAX_INCIDENT, MAX_RAYS, MAX_THETA_I_DEG, MAX_TOTAL_RAYS};
use super::field::{fmt_num, integer, number};
use super::presets::{PRESET_NAMES, conductor_preset};
use super::raw::{NumOrList, RawEffects, RawMaterial, RawScene, RawSeed, RawSurface, RawTable};
use super::{
    Effects, FacetModel, Fresnel, Material, Pattern, Scene, Spectrum, SurfaceSpec, TableSpec,
};
use crate::surface::{MAX_CORRELATION_LENGTH, axis_lengths, spectral_modes};
use crate::{Error, Result};

/// Largest accepted `surface.alpha` (and `alpha_x`, `alpha_y`).
pub const MAX_ALPHA: f64 = 5.0;
/// Largest accepted ratio alpha_x / alpha_y (and its inverse).
pub const MAX_ANISOTROPY: f64 = 100.0;
/// Most Fourier modes a heightfield may have.
pub const MAX_MODES: f64 = 4e6;
/// Most mode evaluations (modes × points) the height synthesis may take (about a minute).
pub const MAX_SYNTHESIS: f64 = 5e10;

/// Checks that the correlation lengths along x and y, ℓx = ℓ√(αy/αx) and ℓy = ℓ√(αx/αy)
/// ([`axis_lengths`]), are each at most [`MAX_CORRELATION_LENGTH`]: that is,
/// ℓ ≤ 0.5·√(min(αx, αy)/max(αx, αy)). Rejections name `surface.correlation_length` with
/// `surface.alpha_x` and `surface.alpha_y` and the largest accepted value of each.
pub fn axis_correlation_lengths(alpha_x: f64, alpha_y: f64, correlation_length: f64) -> Result<()> {
    let (lx, ly) = axis_lengths(alpha_x, alpha_y, correlation_length);
    let (long, axis) = if lx >= ly { (lx, "x") } else { (ly, "y") };
    if long <= MAX_CORRELATION_LENGTH {
        return Ok(());
    }
    let (lo, hi) = (alpha_x.min(alpha_y), alpha_x.max(alpha_y));
    let l_max = MAX_CORRELATION_LENGTH * (lo / hi).sqrt();
    // The ratio hi/lo at which this ℓ would be accepted.
    let ratio_max = (MAX_CORRELATION_LENGTH / correlation_length).powi(2);
    Err(Error::field(
        "surface.correlation_length",
        format!(
            "{} with surface.alpha_x = {}, surface.alpha_y = {}",
            fmt_num(correlation_length),
            fmt_num(alpha_x),
            fmt_num(alpha_y)
        ),
        format!(
            "at most {l_max:.4} for this anisotropy: the correlation length along {axis}, \
             correlation_length * sqrt({hi_name} / {lo_name}) = {long:.4}, must be at most \
             {MAX_CORRELATION_LENGTH} (the tile holds too few Fourier modes along {axis} for a \
             longer one); or an anisotropy max/min of surface.alpha_x, surface.alpha_y of at \
             most {ratio_max:.4} for this correlation_length",
            hi_name = if axis == "x" { "alpha_y" } else { "alpha_x" },
            lo_name = if axis == "x" { "alpha_x" } else { "alpha_y" },
        ),
    ))
}
/// Largest accepted `surface.points`.
pub const MAX_POINTS: u64 = 50_000_000;
/// Largest accepted `surface.realizations`. An ensemble may also cost at most what one largest
/// tile may: realizations × points ≤ [`MAX_POINTS`] and realizations × modes × points ≤ 5·10¹⁰
/// (the mode evaluations one tile's synthesis may take).
pub const MAX_REALIZATIONS: u64 = 1024;
/// Largest accepted `effects.max_bounces`.
pub const MAX_BOUNCES: u64 = 1024;
/// Most channels in `material.channels`: as many as a path carries
/// ([`crate::gonio::path::MAX_CHANNELS`], its weights live on the stack).
pub const MAX_CHANNELS: usize = crate::gonio::path::MAX_CHANNELS;
/// Longest channel name, in bytes. Each channel `c` becomes the EXR channels `brdf.c` and
/// `stderr.c`; table.exr is written without OpenEXR's long-names flag, whose channel names hold
/// at most 31 bytes, so a name may have 31 − `"stderr.".len()` = 24 bytes.
pub const MAX_CHANNEL_NAME_BYTES: usize = 31 - "stderr.".len();
/// Largest accepted `table.theta_bins`.
pub const MAX_THETA_BINS: u64 = 1800;
/// Largest accepted `table.phi_bins`.
pub const MAX_PHI_BINS: u64 = 3600;

const MISSING: &str = "(missing)";
const ALPHA_RANGE: &str = "a finite number > 0 and <= 5";
const UNIT_RANGE: &str = "finite and in [0, 1]";

/// Every realization of an ensemble needs at least one ray per incident direction: `rays` (per
/// direction; `field` names where it came from, `beam.rays` or a flag that overrides it) must
/// be at least `realizations`.
pub fn check_realization_rays(field: &str, rays: u64, realizations: usize) -> Result<()> {
    if rays < realizations as u64 {
        return Err(Error::field(
            field,
            rays,
            format!(
                "at least surface.realizations = {realizations} (the rays of each incident \
                 direction are split evenly over the realizations, and each needs one)"
            ),
        ));
    }
    Ok(())
}

/// Validates a parsed scene file and fills in defaults.
pub(crate) fn resolve(raw: RawScene) -> Result<Scene> {
    resolve_in(raw, None)
}

/// [`resolve`] with a relative `surface.heightmap` taken from the directory `base` (the scene
/// file's).
pub(crate) fn resolve_in(raw: RawScene, base: Option<&std::path::Path>) -> Result<Scene> {
    let seed = seed(raw.seed)?;
    let surface = match raw.surface {
        Some(s) if s.heightmap.is_some() => heightmap_surface(s, base)?,
        other => {
            if let Some(s) = &other {
                map_keys_absent(s)?;
            }
            surface(other)?
        }
    };
    let effects = effects(raw.effects.unwrap_or_default())?;
    let material = material(raw.material.unwrap_or_default())?;
    let beam = super::incident::beam(raw.beam.unwrap_or_default(), surface.realizations)?;
    let table = table(raw.table.unwrap_or_default())?;
    check_realization_rays("beam.rays", beam.rays, surface.realizations)?;
    Ok(Scene {
        seed,
        surface,
        effects,
        material,
        beam,
        table,
    })
}

fn seed(raw: Option<RawSeed>) -> Result<u64> {
    const EXPECTED: &str = "an integer from 0 to 18446744073709551615 (write seeds above 9223372036854775807 as a decimal string)";
    match raw {
        None => Ok(1),
        Some(RawSeed::Int(v)) => u64::try_from(v).map_err(|_| Error::field("seed", v, EXPECTED)),
        Some(RawSeed::Text(s)) => s
            .parse::<u64>()
            .map_err(|_| Error::field("seed", format!("{s:?}"), EXPECTED)),
    }
}

fn surface(raw: Option<RawSurface>) -> Result<SurfaceSpec> {
    let Some(raw) = raw else {
        return Err(Error::field(
            "surface",
            MISSING,
            "a [surface] table with alpha (or alpha_x and alpha_y)",
        ));
    };
    let alpha = |field: &str, v: f64| number(field, v, v > 0.0 && v <= MAX_ALPHA, ALPHA_RANGE);
    let (alpha_x, alpha_y) = match (raw.alpha, raw.alpha_x, raw.alpha_y) {
        (Some(a), None, None) => {
            let a = alpha("surface.alpha", a)?;
            (a, a)
        }
        (None, Some(ax), Some(ay)) => {
            (alpha("surface.alpha_x", ax)?, alpha("surface.alpha_y", ay)?)
        }
        (Some(_), Some(v), _) | (Some(_), None, Some(v)) => {
            let field = if raw.alpha_x.is_some() {
                "surface.alpha_x"
            } else {
                "surface.alpha_y"
            };
            return Err(Error::field(
                field,
                fmt_num(v),
                "not together with surface.alpha: give surface.alpha alone (isotropic) or \
                 surface.alpha_x and surface.alpha_y (anisotropic)",
            ));
        }
        (None, Some(_), None) => {
            return Err(Error::field(
                "surface.alpha_y",
                MISSING,
                "required with surface.alpha_x: a finite number > 0 and <= 5",
            ));
        }
        (None, None, Some(_)) => {
            return Err(Error::field(
                "surface.alpha_x",
                MISSING,
                "required with surface.alpha_y: a finite number > 0 and <= 5",
            ));
        }
        (None, None, None) => {
            return Err(Error::field(
                "surface.alpha",
                MISSING,
                "required: surface.alpha (isotropic), or surface.alpha_x and surface.alpha_y; \
                 each a finite number > 0 and <= 5",
            ));
        }
    };
    let correlation_length = match raw.correlation_length {
        None => 0.05,
        Some(v) => number(
            "surface.correlation_length",
            v,
            v > 0.0 && v <= MAX_CORRELATION_LENGTH,
            "a finite number > 0 and <= 0.5 (torus units)",
        )?,
    };
    let ratio = alpha_x / alpha_y;
    if !(1.0 / MAX_ANISOTROPY..=MAX_ANISOTROPY).contains(&ratio) {
        return Err(Error::field(
            "surface.alpha_x / surface.alpha_y",
            format!("{alpha_x} / {alpha_y} = {ratio:e}"),
            format!("an anisotropy ratio between 1/{MAX_ANISOTROPY} and {MAX_ANISOTROPY}"),
        ));
    }
    axis_correlation_lengths(alpha_x, alpha_y, correlation_length)?;
    let spectrum = spectrum(&raw, correlation_length)?;
    let orientation_deg = match raw.orientation_deg {
        None => 0.0,
        Some(v) => number(
            "surface.orientation_deg",
            v,
            (-180.0..=180.0).contains(&v),
            "a finite angle in degrees from -180 to 180: the angle of the alpha_x axis from +x \
             toward +y",
        )?,
    };
    if orientation_deg != 0.0 && alpha_x == alpha_y {
        return Err(Error::field(
            "surface.orientation_deg",
            fmt_num(orientation_deg),
            "0 for an isotropic surface (it has no axes to rotate): give surface.alpha_x and \
             surface.alpha_y to rotate an anisotropic one",
        ));
    }
    let points = integer("surface.points", raw.points, 1 << 18, 1, MAX_POINTS)? as usize;
    if let Spectrum::Exponential { cutoff_length } | Spectrum::PowerLaw { cutoff_length, .. } =
        spectrum
        && cutoff_length * (points as f64).sqrt() < MIN_POINTS_PER_CUTOFF
    {
        return Err(Error::field(
            "surface.cutoff_length",
            fmt_num(cutoff_length),
            format!(
                "a wavelength the mesh of {points} points resolves: at least \
                 {MIN_POINTS_PER_CUTOFF}/sqrt(points) = {:.4e} (or more surface.points)",
                MIN_POINTS_PER_CUTOFF / (points as f64).sqrt()
            ),
        ));
    }
    let modes = spectral_modes(alpha_x, alpha_y, correlation_length, spectrum);
    if modes > MAX_MODES || modes * points as f64 > MAX_SYNTHESIS {
        // Cost ∝ 1/ℓ²: the smallest ℓ that fits both limits.
        let fit = (modes / MAX_MODES).max(modes * points as f64 / MAX_SYNTHESIS);
        return Err(Error::field(
            "surface.correlation_length",
            correlation_length,
            format!(
                "a length the surface synthesis can afford: with {points} points it needs about \
                 {modes:.3e} Fourier modes ({:.3e} mode evaluations; at most {MAX_MODES:e} modes \
                 and {MAX_SYNTHESIS:e} evaluations are accepted), so correlation_length >= {:.3e} \
                 or fewer points",
                modes * points as f64,
                correlation_length * fit.sqrt()
            ),
        ));
    }
    let pattern = pattern(raw.pattern.as_deref())?;
    let realizations = realizations(raw.realizations)?;
    let r = realizations as f64;
    if realizations * points as u64 > MAX_POINTS || r * modes * points as f64 > MAX_SYNTHESIS {
        let most = ((MAX_POINTS / points as u64) as f64)
            .min((MAX_SYNTHESIS / (modes * points as f64)).floor())
            .max(1.0);
        return Err(Error::field(
            "surface.realizations",
            realizations,
            format!(
                "at most {most} for {points} points and correlation_length {correlation_length} \
                 (an ensemble may cost what one largest tile may: realizations x points <= \
                 {MAX_POINTS} and realizations x points x {modes:.3e} Fourier modes <= \
                 {MAX_SYNTHESIS:e})"
            ),
        ));
    }
    Ok(SurfaceSpec {
        alpha_x,
        alpha_y,
        correlation_length,
        points,
        pattern,
        realizations: realizations as usize,
        spectrum,
        orientation_deg,
        heightmap: None,
    })
}

/// Fewest mesh points per cutoff wavelength (√points × `surface.cutoff_length`): below it the
/// triangulation misses much of the shortest waves' slope (about 4 % of α at 4; 0.4 % at 12.8).
pub const MIN_POINTS_PER_CUTOFF: f64 = 4.0;

/// Largest accepted `surface.cutoff_length` relative to `surface.correlation_length`: the
/// power-law range of the spectrum runs from the roll-off 1/(2πℓ) to 1/cutoff, so a cutoff
/// longer than ℓ leaves it no range.
pub const MAX_CUTOFF_RATIO: f64 = 1.0;

/// `surface.spectrum` with its parameters.
fn spectrum(raw: &RawSurface, correlation_length: f64) -> Result<Spectrum> {
    let kind = raw.spectrum.as_deref().unwrap_or("gaussian");
    let only = |key: &str, value: f64, kinds: &str| {
        Error::field(
            format!("surface.{key}"),
            fmt_num(value),
            format!("only with surface.spectrum = {kinds} (the spectrum is {kind:?})"),
        )
    };
    let cutoff = || -> Result<f64> {
        match raw.cutoff_length {
            None => Ok(correlation_length / 2.0),
            Some(v) => number(
                "surface.cutoff_length",
                v,
                v > 0.0 && v <= MAX_CUTOFF_RATIO * correlation_length && v <= 0.5,
                &format!(
                    "a finite number > 0 and <= surface.correlation_length ({correlation_length}), torus units: the shortest wavelength kept"
                ),
            ),
        }
    };
    match kind {
        "gaussian" => {
            if let Some(v) = raw.cutoff_length {
                return Err(only("cutoff_length", v, "\"exponential\" or \"power_law\""));
            }
            if let Some(v) = raw.hurst {
                return Err(only("hurst", v, "\"power_law\""));
            }
            Ok(Spectrum::Gaussian)
        }
        "exponential" => {
            if let Some(v) = raw.hurst {
                return Err(only("hurst", v, "\"power_law\""));
            }
            Ok(Spectrum::Exponential {
                cutoff_length: cutoff()?,
            })
        }
        "power_law" => {
            let hurst = match raw.hurst {
                None => 0.8,
                Some(h) => number(
                    "surface.hurst",
                    h,
                    h > 0.0 && h < 1.0,
                    "a finite number > 0 and < 1 (the Hurst exponent)",
                )?,
            };
            Ok(Spectrum::PowerLaw {
                hurst,
                cutoff_length: cutoff()?,
            })
        }
        other => Err(Error::field(
            "surface.spectrum",
            format!("{other:?}"),
            "one of \"gaussian\", \"exponential\", \"power_law\"",
        )),
    }
}

fn effects(raw: RawEffects) -> Result<Effects> {
    let shadowing = raw.shadowing.unwrap_or(true);
    let masking = raw.masking.unwrap_or(true);
    let default_bounces = if masking { 32 } else { 1 };
    let max_bounces = integer(
        "effects.max_bounces",
        raw.max_bounces,
        default_bounces,
        1,
        MAX_BOUNCES,
    )?;
    if !masking && max_bounces > 1 {
        return Err(Error::field(
            "effects.max_bounces",
            max_bounces,
            "1 when effects.masking = false (without masking a reflected ray cannot be traced \
             to a second hit)",
        ));
    }
    Ok(Effects {
        shadowing,
        masking,
        // At most MAX_BOUNCES (1024), so it fits.
        max_bounces: max_bounces as u32,
    })
}

fn material(raw: RawMaterial) -> Result<Material> {
    let channels = channels(raw.channels.clone())?;
    let n = channels.len();
    let mode = raw.fresnel.as_deref().unwrap_or("none");
    if !matches!(mode, "none" | "schlick" | "conductor") {
        return Err(Error::field(
            "material.fresnel",
            format!("{mode:?}"),
            "one of \"none\", \"schlick\", \"conductor\"",
        ));
    }
    let foreign = [
        (
            "material.reflectance",
            raw.reflectance.as_ref().map(fmt_list),
            "none",
        ),
        ("material.f0", raw.f0.as_ref().map(fmt_list), "schlick"),
        (
            "material.preset",
            raw.preset.as_ref().map(|p| format!("{p:?}")),
            "conductor",
        ),
        ("material.eta", raw.eta.as_ref().map(fmt_list), "conductor"),
        ("material.k", raw.k.as_ref().map(fmt_list), "conductor"),
    ];
    for (field, value, owner) in foreign {
        if let Some(value) = value.filter(|_| owner != mode) {
            return Err(Error::field(
                field,
                value,
                format!(
                    "only with fresnel = \"{owner}\", not with fresnel = \"{mode}\" \
                     (reflectance belongs to \"none\", f0 to \"schlick\", eta, k and preset to \
                     \"conductor\")"
                ),
            ));
        }
    }
    let unit = |v: f64| (0.0..=1.0).contains(&v);
    let fresnel = match mode {
        "none" => Fresnel::None {
            reflectance: match &raw.reflectance {
                None => vec![1.0; n],
                Some(v) => per_channel("material.reflectance", v, n, unit, UNIT_RANGE)?,
            },
        },
        "schlick" => {
            let Some(f0) = &raw.f0 else {
                return Err(Error::field(
                    "material.f0",
                    MISSING,
                    "required with fresnel = \"schlick\": a number or one per channel, each \
                     finite and in [0, 1]",
                ));
            };
            Fresnel::Schlick {
                f0: per_channel("material.f0", f0, n, unit, UNIT_RANGE)?,
            }
        }
        _ => conductor(&raw, n)?,
    };
    let facet = match raw.facet.as_deref() {
        None | Some("mirror") => FacetModel::Mirror,
        Some("lambertian") => FacetModel::Lambertian,
        Some(other) => {
            return Err(Error::field(
                "material.facet",
                format!("{other:?}"),
                "one of \"mirror\", \"lambertian\"",
            ));
        }
    };
    if facet == FacetModel::Lambertian && mode != "none" {
        return Err(Error::field(
            "material.facet",
            "\"lambertian\"",
            format!(
                "only with material.fresnel = \"none\" (a Lambertian facet's albedo is \
                 material.reflectance), not with fresnel = \"{mode}\""
            ),
        ));
    }
    Ok(Material {
        channels,
        fresnel,
        facet,
    })
}

fn conductor(raw: &RawMaterial, n: usize) -> Result<Fresnel> {
    // Real conductors and dielectrics have n in ~[0.01, 50] and k in ~[0, 50]; far outside,
    // η² under- or overflows in the Fresnel formula.
    let eta_ok = |v: f64| (1e-3..=1e3).contains(&v);
    let k_ok = |v: f64| (0.0..=1e3).contains(&v);
    let eta =
        |v: &NumOrList| per_channel("material.eta", v, n, eta_ok, "finite, >= 0.001 and <= 1000");
    let k = |v: &NumOrList| per_channel("material.k", v, n, k_ok, "finite, >= 0 and <= 1000");
    let Some(name) = &raw.preset else {
        let required = |field: &str, each: &str| {
            Error::field(
                field,
                MISSING,
                format!(
                    "required with fresnel = \"conductor\" unless material.preset is given: a \
                     number or one per channel, each {each}"
                ),
            )
        };
        let eta = eta(raw
            .eta
            .as_ref()
            .ok_or_else(|| required("material.eta", "finite, >= 0.001 and <= 1000"))?)?;
        let k = k(raw
            .k
            .as_ref()
            .ok_or_else(|| required("material.k", "finite, >= 0 and <= 1000"))?)?;
        return Ok(Fresnel::Conductor {
            preset: None,
            eta,
            k,
        });
    };
    let Some(preset) = conductor_preset(name) else {
        return Err(Error::field(
            "material.preset",
            format!("{name:?}"),
            PRESET_NAMES,
        ));
    };
    if n != 3 {
        return Err(Error::field(
            "material.preset",
            format!("{name:?}"),
            format!(
                "a preset needs exactly 3 channels (r, g, b order), but material.channels has {n}"
            ),
        ));
    }
    // run.json writes a preset's eta and k next to its name: accept them back when they are
    // the preset's own values.
    for (field, given, own) in [
        ("material.eta", &raw.eta, &preset.eta),
        ("material.k", &raw.k, &preset.k),
    ] {
        if let Some(given) = given
            && !matches!(given, NumOrList::Many(v) if v[..] == own[..])
        {
            return Err(Error::field(
                field,
                fmt_list(given),
                format!(
                    "omitted with material.preset (the preset \"{}\" gives eta and k), or \
                     exactly the preset's values {}",
                    preset.name,
                    fmt_values(own)
                ),
            ));
        }
    }
    Ok(Fresnel::Conductor {
        preset: Some(preset.name.to_owned()),
        eta: preset.eta.to_vec(),
        k: preset.k.to_vec(),
    })
}

fn channels(raw: Option<Vec<String>>) -> Result<Vec<String>> {
    let Some(channels) = raw else {
        return Ok(vec!["r".to_owned(), "g".to_owned(), "b".to_owned()]);
    };
    if channels.is_empty() || channels.len() > MAX_CHANNELS {
        return Err(Error::field(
            "material.channels",
            format!("({} names)", channels.len()),
            "a list of 1 to 32 channel names",
        ));
    }
    for (i, name) in channels.iter().enumerate() {
        let valid = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
        if name.is_empty() || name.len() > MAX_CHANNEL_NAME_BYTES || !name.chars().all(valid) {
            let shown: String = name.chars().take(40).collect();
            let cut = if shown.len() < name.len() {
                format!("… ({} bytes)", name.len())
            } else {
                String::new()
            };
            return Err(Error::field(
                format!("material.channels[{i}]"),
                format!("{shown:?}{cut}"),
                format!(
                    "a non-empty name of at most {MAX_CHANNEL_NAME_BYTES} letters A-Z a-z, \
                     digits 0-9, '_' or '-' (channel names become EXR channel names, which hold \
                     at most 31 bytes with the \".stderr\" suffix, and CSV values)"
                ),
            ));
        }
        if channels[..i].contains(name) {
            return Err(Error::field(
                format!("material.channels[{i}]"),
                format!("{name:?}"),
                "distinct channel names: this one is already listed",
            ));
        }
    }
    Ok(channels)
}

fn table(raw: RawTable) -> Result<TableSpec> {
    Ok(TableSpec {
        theta_bins: integer("table.theta_bins", raw.theta_bins, 45, 1, MAX_THETA_BINS)? as usize,
        phi_bins: integer("table.phi_bins", raw.phi_bins, 90, 1, MAX_PHI_BINS)? as usize,
        orders: raw.orders.unwrap_or(false),
    })
}

/// One value per channel: a number broadcast to all, or a list of exactly `n`.
fn per_channel(
    field: &str,
    value: &NumOrList,
    n: usize,
    ok: impl Fn(f64) -> bool,
    each: &str,
) -> Result<Vec<f64>> {
    let expected = format!("a number or one per channel, each {each}");
    match value {
        NumOrList::One(v) => Ok(vec![number(field, *v, ok(*v), &expected)?; n]),
        NumOrList::Many(values) if values.len() != n => Err(Error::field(
            field,
            fmt_list(value),
            format!(
                "one number, or one value per channel: {n} values for the {n} channels of \
                 material.channels, not {}",
                values.len()
            ),
        )),
        NumOrList::Many(values) => values
            .iter()
            .enumerate()
            .map(|(i, &v)| number(&format!("{field}[{i}]"), v, ok(v), &expected))
            .collect(),
    }
}

fn fmt_values(values: &[f64]) -> String {
    const SHOWN: usize = 8;
    let mut parts: Vec<String> = values.iter().take(SHOWN).map(|&v| fmt_num(v)).collect();
    if values.len() > SHOWN {
        parts.push(format!("… ({} values)", values.len()));
    }
    format!("[{}]", parts.join(", "))
}

fn fmt_list(value: &NumOrList) -> String {
    match value {
        NumOrList::One(v) => fmt_num(*v),
        NumOrList::Many(v) => fmt_values(v),
    }
}

/// `surface.pattern`, `"jittered"` when absent.
fn pattern(raw: Option<&str>) -> Result<Pattern> {
    match raw {
        None | Some("jittered") => Ok(Pattern::Jittered),
        Some("uniform") => Ok(Pattern::Uniform),
        Some(other) => Err(Error::field(
            "surface.pattern",
            format!("{other:?}"),
            "one of \"uniform\", \"jittered\"",
        )),
    }
}

/// `surface.realizations`, 1 when absent.
fn realizations(raw: Option<i64>) -> Result<u64> {
    integer("surface.realizations", raw, 1, 1, MAX_REALIZATIONS)
}

/// Refuses the keys of `surface.heightmap` on a synthesised surface.
fn map_keys_absent(raw: &RawSurface) -> Result<()> {
    let only = |key: &str, value: String| {
        Err(Error::field(
            format!("surface.{key}"),
            value,
            "only with surface.heightmap (a measured map)",
        ))
    };
    if let Some(v) = &raw.heightmap_sha256 {
        return only("heightmap_sha256", format!("{v:?}"));
    }
    if let Some(v) = raw.pixel_size {
        return only("pixel_size", fmt_num(v));
    }
    if let Some(v) = raw.z_scale {
        return only("z_scale", fmt_num(v));
    }
    if let Some(v) = &raw.periodize {
        return only("periodize", format!("{v:?}"));
    }
    if let Some(v) = &raw.detrend {
        return only("detrend", format!("{v:?}"));
    }
    if let Some(v) = raw.fill_nan {
        return only("fill_nan", v.to_string());
    }
    Ok(())
}

/// `[surface]` with `heightmap`: the map read and processed (see
/// [`crate::surface::heightmap`]), its α and correlation length becoming the surface's. A
/// resolved scene (with `heightmap_sha256`, as run.json holds it) carries the map's α and
/// length and is not read until a surface is built.
fn heightmap_surface(raw: RawSurface, base: Option<&std::path::Path>) -> Result<SurfaceSpec> {
    use crate::surface::heightmap::{self, HeightmapSpec, Periodize};
    use crate::surface::measured::Detrend;
    let name = raw.heightmap.clone().unwrap_or_default();
    if name.is_empty() {
        return Err(Error::field(
            "surface.heightmap",
            "\"\"",
            "the path of a .gsf, .npy, .exr, .png (16-bit grey) or .txt/.asc/.dat map",
        ));
    }
    if crate::surface::mapfile::MapFormat::from_path(std::path::Path::new(&name)).is_err() {
        return Err(Error::field(
            "surface.heightmap",
            format!("{name:?}"),
            "the path of a map whose name ends .gsf, .npy, .exr, .png, .txt, .asc or .dat",
        ));
    }
    let resolved = raw.heightmap_sha256.clone();
    if let Some(h) = &resolved
        && !(h.len() == 64
            && h.bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)))
    {
        return Err(Error::field(
            "surface.heightmap_sha256",
            format!("{h:?}"),
            "64 lower-case hexadecimal digits (written by microsurf into a resolved scene)",
        ));
    }
    let not_with = |key: &str, value: String| {
        Err(Error::field(
            format!("surface.{key}"),
            value,
            "not with surface.heightmap: the map gives the surface its statistics",
        ))
    };
    if let Some(v) = &raw.spectrum {
        return not_with("spectrum", format!("{v:?}"));
    }
    if let Some(v) = raw.hurst {
        return not_with("hurst", fmt_num(v));
    }
    if let Some(v) = raw.cutoff_length {
        return not_with("cutoff_length", fmt_num(v));
    }
    if let Some(v) = raw.orientation_deg {
        return not_with("orientation_deg", fmt_num(v));
    }
    if resolved.is_none() {
        for (key, v) in [
            ("alpha", raw.alpha),
            ("alpha_x", raw.alpha_x),
            ("alpha_y", raw.alpha_y),
            ("correlation_length", raw.correlation_length),
        ] {
            if let Some(v) = v {
                return not_with(key, fmt_num(v));
            }
        }
    }
    let positive = |key: &str, v: Option<f64>| -> Result<Option<f64>> {
        v.map(|v| {
            number(
                key,
                v,
                v > 0.0 && v < 1e300,
                "a finite number > 0 (a length per pixel, or per stored height unit)",
            )
        })
        .transpose()
    };
    let pixel_size = positive("surface.pixel_size", raw.pixel_size)?;
    let z_scale = positive("surface.z_scale", raw.z_scale)?;
    let periodize = match raw.periodize.as_deref() {
        None | Some("spectrum") => Periodize::Spectrum,
        Some("periodic") => Periodize::Periodic,
        Some("mirror") => Periodize::Mirror,
        Some(other) => {
            return Err(Error::field(
                "surface.periodize",
                format!("{other:?}"),
                "one of \"spectrum\", \"periodic\", \"mirror\"",
            ));
        }
    };
    let detrend = match raw.detrend.as_deref() {
        None | Some("plane") => Detrend::Plane,
        Some("none") => Detrend::None,
        Some("mean") => Detrend::Mean,
        Some("quadratic") => Detrend::Quadratic,
        Some(other) => {
            return Err(Error::field(
                "surface.detrend",
                format!("{other:?}"),
                "one of \"none\", \"mean\", \"plane\", \"quadratic\"",
            ));
        }
    };
    let fill_nan = raw.fill_nan.unwrap_or(false);
    let points = integer("surface.points", raw.points, 1 << 18, 1, MAX_POINTS)? as usize;
    let pattern = pattern(raw.pattern.as_deref())?;
    let realizations = realizations(raw.realizations)? as usize;
    if realizations > 1 && periodize != Periodize::Spectrum {
        return Err(Error::field(
            "surface.realizations",
            realizations,
            format!(
                "1 with periodize = {:?}: a traced map is one surface; periodize = \"spectrum\" \
                 draws an ensemble of surfaces with its statistics",
                periodize.name()
            ),
        ));
    }
    if realizations as u64 * points as u64 > MAX_POINTS {
        return Err(Error::field(
            "surface.realizations",
            realizations,
            format!("at most {} for {points} points", MAX_POINTS / points as u64),
        ));
    }
    let path = heightmap::resolve_path(&name, base);
    let (map, alpha_x, alpha_y, correlation_length) = match resolved {
        Some(sha) => {
            let map = HeightmapSpec::deferred(
                path, sha, pixel_size, z_scale, periodize, detrend, fill_nan,
            );
            let (ax, ay) = match (raw.alpha, raw.alpha_x, raw.alpha_y) {
                (Some(a), None, None) => (a, a),
                (None, Some(ax), Some(ay)) => (ax, ay),
                _ => {
                    return Err(Error::field(
                        "surface.alpha",
                        MISSING,
                        "in a resolved heightmap scene, the map's alpha (or alpha_x and alpha_y)",
                    ));
                }
            };
            let ax = number(
                "surface.alpha_x",
                ax,
                ax > 0.0 && ax <= MAX_ALPHA,
                ALPHA_RANGE,
            )?;
            let ay = number(
                "surface.alpha_y",
                ay,
                ay > 0.0 && ay <= MAX_ALPHA,
                ALPHA_RANGE,
            )?;
            let l = raw.correlation_length.unwrap_or(MAX_CORRELATION_LENGTH);
            let l = number(
                "surface.correlation_length",
                l,
                l > 0.0 && l <= MAX_CORRELATION_LENGTH,
                "a finite number > 0 and <= 0.5 (torus units)",
            )?;
            (map, ax, ay, l)
        }
        None => {
            let map = HeightmapSpec::open(
                path, None, pixel_size, z_scale, periodize, detrend, fill_nan,
            )?;
            let p = map.prepared()?;
            if periodize == Periodize::Spectrum {
                let modes = heightmap::modes_for_mesh(&p.modes, points).len() as f64;
                if modes * (points * realizations) as f64 > MAX_SYNTHESIS {
                    return Err(Error::field(
                        "surface.points",
                        points,
                        format!(
                            "fewer points for this map: its spectrum keeps {modes} Fourier \
                             modes at {points} points, and points x realizations x modes may \
                             be at most {MAX_SYNTHESIS:e}"
                        ),
                    ));
                }
            }
            let l = p
                .stats
                .correlation_length
                .unwrap_or(MAX_CORRELATION_LENGTH)
                .min(MAX_CORRELATION_LENGTH);
            (map.clone(), p.stats.alpha_x, p.stats.alpha_y, l)
        }
    };
    Ok(SurfaceSpec {
        alpha_x,
        alpha_y,
        correlation_length,
        points,
        pattern,
        realizations,
        spectrum: Spectrum::Gaussian,
        orientation_deg: 0.0,
        heightmap: Some(map),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_as_written() {
        assert_eq!(fmt_num(1.0), "1");
        assert_eq!(fmt_num(-10.0), "-10");
        assert_eq!(fmt_num(0.3), "0.3");
        assert_eq!(fmt_num(1e-20), "1e-20");
        assert_eq!(fmt_num(f64::NAN), "nan");
        assert_eq!(fmt_num(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn long_lists_are_shortened() {
        let s = fmt_values(&[0.5; 20]);
        assert!(s.starts_with("[0.5, 0.5"), "{s}");
        assert!(s.contains("(20 values)"), "{s}");
    }

    #[test]
    fn integers_outside_the_range_name_it() {
        let e = integer("table.phi_bins", Some(-3), 90, 1, 3600).unwrap_err();
        assert_eq!(
            e.to_string(),
            "table.phi_bins = -3: an integer from 1 to 3600"
        );
        assert_eq!(integer("table.phi_bins", None, 90, 1, 3600).unwrap(), 90);
    }

    #[test]
    fn negative_zero_becomes_zero() {
        let v = number("x", -0.0, true, "").unwrap();
        assert!(v.is_sign_positive());
    }
}
