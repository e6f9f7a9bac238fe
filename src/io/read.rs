//! Reading a run directory back: run.json and table.csv into a [`RunTable`].
//!
//! table.csv holds `brdf`, `stderr` and `rays` but not the raw sums a [`crate::table::Tally`]
//! keeps, so what comes back is a [`RunTable`]: the scene (run.json's `scene` object, which
//! reads back as the same scene), the surface statistics, each incident direction's counters
//! and albedos from run.json, and every bin's `brdf`, `stderr` and `rays` from table.csv.
//!
//! Every problem is an [`Error::RunFile`] naming the directory or file and what is wrong: a
//! missing directory or file, malformed JSON (with serde_json's line and column), a scene that
//! does not validate, a wrong CSV header, a row with the wrong number of fields, a field that is
//! not a number, a row in the wrong place (its incident direction, bin edges or channel differ
//! from what run.json's scene implies), or too few or too many rows.
//!
//! # Bounded reading
//!
//! Only regular files are read (a FIFO named run.json would block forever, a device never
//! end), each within a size derived from the format's limits: run.json at most
//! [`MAX_RUN_JSON_BYTES`], table.csv at most one [`MAX_CSV_LINE_BYTES`] line per row the scene
//! needs (plus the header), every CSV line at most [`MAX_CSV_LINE_BYTES`]. Values quoted in
//! messages are cut to [`SHOWN_CHARS`] characters.
//!
//! # What is checked, so that a damaged run is not taken for a good one
//!
//! - `version` (the microsurf version that wrote the run) is `MAJOR.MINOR.PATCH` (an optional
//!   `-pre-release` suffix is ignored) and not newer than this build's own version: a build reads
//!   the run directories of its own and every earlier version, never a later one, whose format it
//!   cannot know.
//! - `table_csv_sha256`, when present, is table.csv's SHA-256: a table copied from another run
//!   of the same shape, or edited, is refused. Runs written before the field existed read
//!   without this check (`compare` and `plot` add files to a run directory but never change
//!   table.csv, so the digest stays valid).
//! - Counters: `escaped + terminated + leaked + invalid = launched = scene.beam.rays`, and
//!   `leaked = invalid = 0` (a ray that leaked through the surface or went non-finite means the
//!   trace went wrong, so the table is not trusted). The `rays` of an incident direction's bins
//!   add up to its `escaped`.
//! - Every value is finite and ≥ 0 (`brdf`, `stderr`, `albedo`, `albedo_stderr`,
//!   `albedo_by_bounce`, the `surface` α's and RMS height; the height range finite), and
//!   `albedo_by_bounce` has one value per bounce count (`scene.effects.max_bounces`).
//! - Energy bounds. Each path carries a weight w ≤ w_max: with shadowing traced, the product of
//!   its Fresnel factors, each ≤ 1, so w_max = 1; without shadowing the start weight is
//!   Σ A·max(0, wi·n) / cos θi ≤ (Σ A) / cos θi, and the facet area of the unit tile is
//!   Σ A_⊥ √(1 + |∇h|²) ≤ √(1 + α²) by Jensen's inequality, where α² is the projected-area mean of
//!   |∇h|² (`surface.alpha_measured`), so w_max = √(1 + α_measured²) / cos θi. Then a bin
//!   through which `rays` of the `launched` paths left holds the flux fraction
//!   P = brdf · Ω⊥ ≤ w_max · rays / launched, its standard error
//!   stderr · Ω⊥ ≤ √(w_max · P / (launched − 1)) (the sample variance of values in [0, w_max]
//!   with mean P is at most w_max · P), and the albedo ≤ w_max. The bins' P of a channel add up
//!   to its albedo. Each comparison allows the rounding of sums of `launched` terms,
//!   (4 · launched + 64) · ε relative (ε = 2⁻⁵²), so a good table always passes, while a value
//!   like 1e308 (or one whose square overflows) is refused with its line and field.

use super::csv::{HEADER, HEADER_ONE_TILE, number};
use super::digest::{HashingReader, is_sha256_hex};
use super::json::IncidentJson;
use crate::report::{EnsembleReport, IncidentTable, RunTable, SurfaceReport};
use crate::scene::{MAX_BOUNCES, MAX_CHANNELS, MAX_INCIDENT, MAX_SCENE_BYTES, Scene};
use crate::table::{Binning, Counters, ORDERS};
use crate::{Error, Result};
use serde::Deserialize;
use serde_json::Value;
use std::fs::File;
use std::io::{BufRead, BufReader, ErrorKind, Read};
use std::path::Path;

/// Longest table.csv line read, in bytes. The longest valid row is about 250 bytes: six angle
/// fields, `brdf` and `stderr` of at most 24 characters each (the longest shortest round-trip
/// f64, `-1.2345678901234567e-308`), a channel name of at most 24 bytes, `rays` of at most 20
/// digits, 9 commas and a CR LF. 1 KiB leaves room to spare.
pub const MAX_CSV_LINE_BYTES: usize = 1024;

/// Largest run.json read, in bytes (about 4.5 GB): the largest valid run.json, pretty-printed.
/// Each of at most [`MAX_INCIDENT`] incident objects holds at most 2 × [`MAX_CHANNELS`] albedo
/// values and [`MAX_BOUNCES`] `albedo_by_bounce` values, each on its own line of at most 40
/// bytes, and 1 KiB of keys and counters; the scene object and the rest take at most twice
/// [`MAX_SCENE_BYTES`].
pub const MAX_RUN_JSON_BYTES: u64 = MAX_INCIDENT as u64
    * (1024 + (2 * MAX_CHANNELS as u64 + MAX_BOUNCES) * 40)
    + 2 * MAX_SCENE_BYTES;

/// Characters of a value quoted in an error message; longer values are cut and marked `…`.
pub const SHOWN_CHARS: usize = 60;

#[derive(Deserialize)]
struct RunJsonIn {
    version: String,
    seed: u64,
    #[serde(default)]
    table_csv_sha256: Option<String>,
    scene: Value,
    surface: SurfaceReport,
    /// Absent in runs written before ensembles (one tile each).
    #[serde(default)]
    ensemble: Option<EnsembleReport>,
    #[serde(default)]
    timing: crate::report::Timing,
    incident: Vec<IncidentJson>,
}

fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::RunFile {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// `s` quoted for a message, cut to [`SHOWN_CHARS`] characters.
fn shown(s: &str) -> String {
    let mut chars = s.chars();
    let head: String = chars.by_ref().take(SHOWN_CHARS).collect();
    if chars.next().is_some() {
        format!("{head:?}… ({} bytes)", s.len())
    } else {
        format!("{head:?}")
    }
}

/// Reads the run directory `dir` (run.json and table.csv); see the module doc for what is
/// checked.
pub fn read_run_dir(dir: &Path) -> Result<RunTable> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(bad(
                dir,
                "is not a directory (expected a microsurf run directory)",
            ));
        }
        Err(e) if e.kind() == ErrorKind::NotFound => {
            return Err(bad(dir, "no such run directory"));
        }
        Err(e) => return Err(Error::io("inspecting", dir, e)),
    }
    let json_path = dir.join("run.json");
    let json = read_run_json(&json_path)?;
    let csv_path = dir.join("table.csv");
    let expected = json.expected_rows();
    let max_bytes = (expected as u64 + 1).saturating_mul(MAX_CSV_LINE_BYTES as u64);
    let (file, len) = open_regular(&csv_path, "missing: the run directory has no such file")?;
    if len > max_bytes {
        return Err(bad(
            &csv_path,
            format!(
                "is {len} bytes, more than the {expected} rows run.json's scene needs can hold \
                 (at most {max_bytes} bytes: {MAX_CSV_LINE_BYTES} per line)"
            ),
        ));
    }
    let mut reader = BufReader::new(HashingReader::new(file.take(max_bytes)));
    let tables = read_table_csv(&mut reader, &csv_path, &json)?;
    let binning = Binning::new(json.scene.table.theta_bins, json.scene.table.phi_bins);
    let orders = if json.scene.table.orders {
        read_orders_csv(&dir.join("orders.csv"), &json, &tables)?
    } else {
        Vec::new()
    };
    Ok(RunTable {
        version: json.version,
        scene: json.scene,
        surface: json.surface,
        ensemble: json.ensemble,
        timing: json.timing,
        binning,
        incidents: tables,
        orders,
    })
}

/// Reads orders.csv (`table.orders`): the header, every row's incident direction, bin, order
/// and channel in the order written, finite non-negative values, each order's energy against
/// run.json's `albedo_by_order`, and the three orders adding up to table.csv's `brdf` (to
/// rounding: each is its own sum of the same paths' weights, rounded once per batch, so they
/// agree to a relative (4 · 524 288 + 64) · 2⁻⁵² ≈ 4.7e-10).
fn read_orders_csv(
    path: &Path,
    json: &JsonPart,
    totals: &[IncidentTable],
) -> Result<Vec<Vec<IncidentTable>>> {
    use super::csv::ORDERS_HEADER;
    use crate::table::ORDER_NAMES;
    let scene = &json.scene;
    let b = Binning::new(scene.table.theta_bins, scene.table.phi_bins);
    let names = &scene.material.channels;
    let nc = names.len();
    let per_order = b.len() * nc;
    let expected = json.expected_rows() * ORDERS;
    let max_bytes = (expected as u64 + 1).saturating_mul(MAX_CSV_LINE_BYTES as u64);
    let (file, len) = open_regular(
        path,
        "missing: scene.table.orders is true, so the run directory holds orders.csv",
    )?;
    if len > max_bytes {
        return Err(bad(
            path,
            format!("is {len} bytes, more than the {expected} rows it needs can hold"),
        ));
    }
    let mut r = BufReader::new(file.take(max_bytes));
    let mut orders: Vec<Vec<IncidentTable>> = totals
        .iter()
        .zip(&json.order_albedo)
        .map(|(t, by)| {
            by.iter()
                .map(|(a, se)| IncidentTable {
                    albedo: a.clone(),
                    albedo_stderr: se.clone(),
                    albedo_stderr_ray: se.clone(),
                    brdf: Vec::with_capacity(per_order),
                    stderr: Vec::with_capacity(per_order),
                    stderr_ray: Vec::with_capacity(per_order),
                    ..t.clone()
                })
                .collect()
        })
        .collect();
    let mut buf = Vec::new();
    let text = |buf: &[u8], lineno: usize| -> Result<String> {
        String::from_utf8(buf.to_vec())
            .map_err(|_| bad(path, format!("line {lineno} is not UTF-8 text")))
    };
    if !read_line(&mut r, &mut buf, path, 1)? || text(&buf, 1)? != ORDERS_HEADER {
        return Err(bad(
            path,
            format!("line 1: expected the header {ORDERS_HEADER:?}"),
        ));
    }
    let columns: Vec<&str> = ORDERS_HEADER.split(',').collect();
    let (mut row, mut lineno) = (0usize, 1usize);
    while read_line(&mut r, &mut buf, path, lineno + 1)? {
        lineno += 1;
        if buf.is_empty() {
            continue;
        }
        let line = text(&buf, lineno)?;
        let at = |msg: String| bad(path, format!("line {lineno}: {msg}"));
        if row >= expected {
            return Err(at(format!(
                "more rows than the {expected} run.json's scene needs"
            )));
        }
        let fields = split_csv(&line).map_err(|m| at(m.into()))?;
        if fields.len() != columns.len() {
            return Err(at(format!(
                "{} fields, expected {} ({ORDERS_HEADER})",
                fields.len(),
                columns.len()
            )));
        }
        let num = |j: usize| -> Result<f64> {
            match fields[j].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(at(format!(
                    "{} = {} is not a finite number",
                    columns[j],
                    shown(&fields[j])
                ))),
            }
        };
        let k = row / (ORDERS * per_order);
        let o = row / per_order % ORDERS;
        let rest = row % per_order;
        let (bin, c) = (rest / nc, rest % nc);
        let inc = totals[k].incident;
        check_row_key(&b, inc, bin, &num, &at, |j, v, w| {
            format!(
                "{} = {v} but row {} should be incident ({}°, {}°), bin (theta {}, phi {}), order {}, channel {}: expected {w}",
                columns[j],
                row + 1,
                inc.theta_i_deg,
                inc.phi_i_deg,
                bin / b.phi_bins,
                bin % b.phi_bins,
                ORDER_NAMES[o],
                names[c]
            )
        })?;
        if fields[6] != ORDER_NAMES[o] || fields[7] != names[c] {
            return Err(at(format!(
                "order, channel = {}, {} but expected {}, {:?} (orders {} in order, channels {} within each)",
                shown(&fields[6]),
                shown(&fields[7]),
                ORDER_NAMES[o],
                names[c],
                ORDER_NAMES.join(", "),
                names.join(", ")
            )));
        }
        let mut vals = [0.0; 3];
        for (v, j) in vals.iter_mut().zip(8..11) {
            *v = num(j)?;
            if *v < 0.0 {
                return Err(at(format!(
                    "{} = {}: a BRDF and its errors are at least 0",
                    columns[j], fields[j]
                )));
            }
        }
        let t = &mut orders[k][o];
        t.brdf.push(vals[0]);
        t.stderr.push(vals[1]);
        t.stderr_ray.push(vals[2]);
        row += 1;
    }
    if row != expected {
        return Err(bad(
            path,
            format!(
                "has {row} data rows but run.json's scene needs {expected} ({} incident \
                 directions × {ORDERS} orders × {} bins × {nc} channels)",
                totals.len(),
                b.len()
            ),
        ));
    }
    for (k, (total, by)) in totals.iter().zip(&orders).enumerate() {
        for i in 0..per_order {
            let parts: f64 = by.iter().map(|t| t.brdf[i]).sum();
            // Each is rounded once per batch of at most BATCH_RAYS paths.
            let tol = tolerance(crate::gonio::BATCH_RAYS) * total.brdf[i].max(parts);
            if (parts - total.brdf[i]).abs() > tol {
                let (bin, c) = (i / nc, i % nc);
                return Err(bad(
                    path,
                    format!(
                        "the orders of incident direction {k}, bin {bin}, channel {} add up to \
                         {} but table.csv's brdf is {}",
                        names[c],
                        number(parts),
                        number(total.brdf[i])
                    ),
                ));
            }
        }
        check_sums(by, &b, path)?;
    }
    Ok(orders)
}

/// Opens `path` for reading if it is a regular file (following symbolic links); returns the
/// file and its length. `missing` is the message when it does not exist.
///
/// The type is checked before the file is opened: opening a FIFO blocks until a writer comes.
fn open_regular(path: &Path, missing: &str) -> Result<(File, u64)> {
    let not_found = |e: std::io::Error| {
        if e.kind() == ErrorKind::NotFound {
            bad(path, missing)
        } else {
            Error::io("opening", path, e)
        }
    };
    let meta = std::fs::metadata(path).map_err(not_found)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a FIFO, socket or device)"
        };
        return Err(bad(
            path,
            format!("is {kind}; a run directory's files are read only from regular files"),
        ));
    }
    let file = File::open(path).map_err(not_found)?;
    let len = file
        .metadata()
        .map_err(|e| Error::io("inspecting", path, e))?
        .len();
    Ok((file, len))
}

/// What run.json gives: everything but the bins.
struct JsonPart {
    version: String,
    scene: Scene,
    surface: SurfaceReport,
    ensemble: EnsembleReport,
    timing: crate::report::Timing,
    incidents: Vec<IncidentTable>,
    /// With `table.orders`: per incident direction, per order, its albedo and standard error
    /// per channel.
    order_albedo: Vec<Vec<(Vec<f64>, Vec<f64>)>>,
    /// Largest path weight per incident direction (module doc, "Energy bounds").
    w_max: Vec<f64>,
    table_csv_sha256: Option<String>,
    /// run.json's path, for messages that compare table.csv with it.
    path: std::path::PathBuf,
}

impl JsonPart {
    fn expected_rows(&self) -> usize {
        let t = &self.scene.table;
        t.theta_bins * t.phi_bins * self.scene.material.channels.len() * self.incidents.len()
    }
}

fn read_run_json(path: &Path) -> Result<JsonPart> {
    let (file, len) = open_regular(path, "missing: not a microsurf run directory (no run.json)")?;
    if len > MAX_RUN_JSON_BYTES {
        return Err(bad(
            path,
            format!(
                "is {len} bytes, more than the largest valid run.json ({MAX_RUN_JSON_BYTES} bytes)"
            ),
        ));
    }
    let reader = BufReader::new(file.take(MAX_RUN_JSON_BYTES));
    let raw: RunJsonIn = serde_json::from_reader(reader).map_err(|e| {
        if e.is_io() {
            Error::io("reading", path, e.into())
        } else {
            bad(path, format!("malformed run.json: {e}"))
        }
    })?;
    check_raw(raw, path)
}

/// `MAJOR.MINOR.PATCH` of a version string, an optional `-pre-release` suffix ignored.
fn version_triple(v: &str) -> Option<(u64, u64, u64)> {
    let core = v.split_once('-').map_or(v, |(c, _)| c);
    let mut parts = core.split('.');
    let mut next = || {
        let p = parts.next()?;
        if p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        p.parse::<u64>().ok()
    };
    let t = (next()?, next()?, next()?);
    parts.next().is_none().then_some(t)
}

/// Checks run.json's `version` against this build's (module doc).
fn check_version(version: &str, path: &Path) -> Result<()> {
    let build = env!("CARGO_PKG_VERSION");
    let ours = version_triple(build).unwrap_or((u64::MAX, u64::MAX, u64::MAX));
    match version_triple(version) {
        None => Err(bad(
            path,
            format!(
                "version = {} is not a microsurf version (MAJOR.MINOR.PATCH, such as {build})",
                shown(version)
            ),
        )),
        Some(v) if v > ours => Err(bad(
            path,
            format!(
                "version = {} is newer than this microsurf ({build}), which reads run \
                 directories written by version {build} and earlier; use a microsurf of version \
                 {} or later",
                shown(version),
                shown(version)
            ),
        )),
        Some(_) => Ok(()),
    }
}

/// Rounding allowance of a sum of `n` terms (module doc).
/// The largest variance of a bin's mean flux fraction P over n paths with weights in
/// [0, w_max], as a multiple of w_max · P. Independent paths: 1/(n − 1) (the sample variance of
/// values in [0, w_max] with mean P is at most n · w_max · P / (n − 1)). K ≥ 2 replicates of
/// at most ⌈n/K⌉ paths each, whose sums S_j lie in [0, w_max n_j]: the ratio estimator
/// K/(K − 1) · Σ (S_j − n_j P)² / n² is at most K ⌈n/K⌉ / ((K − 1) n), because
/// Σ (S_j − n_j P)² ≤ (w_max − 2P) Σ n_j S_j + P² Σ n_j² ≤ ⌈n/K⌉ n w_max P (S_j² ≤ w_max n_j S_j
/// and Σ n_j S_j ≤ ⌈n/K⌉ n P).
fn variance_factor(n: u64, replicates: u64) -> f64 {
    if replicates <= 1 {
        1.0 / (n.max(2) - 1) as f64
    } else {
        let k = replicates as f64;
        k * n.div_ceil(replicates) as f64 / ((k - 1.0) * n as f64)
    }
}

fn tolerance(n: u64) -> f64 {
    (4.0 * n as f64 + 64.0) * f64::EPSILON
}

fn check_raw(raw: RunJsonIn, path: &Path) -> Result<JsonPart> {
    check_version(&raw.version, path)?;
    if let Some(d) = &raw.table_csv_sha256
        && !is_sha256_hex(d)
    {
        return Err(bad(
            path,
            format!(
                "table_csv_sha256 = {} is not a SHA-256 digest (64 lower-case hexadecimal digits)",
                shown(d)
            ),
        ));
    }
    let scene = scene_from_json(raw.scene, path)?;
    if scene.seed != raw.seed {
        return Err(bad(
            path,
            format!("seed = {} but scene.seed = {}", raw.seed, scene.seed),
        ));
    }
    let want = &scene.beam.incident;
    if raw.incident.len() != want.len() {
        return Err(bad(
            path,
            format!(
                "incident has {} entries but scene.beam.incident lists {} directions",
                raw.incident.len(),
                want.len()
            ),
        ));
    }
    check_surface(&raw.surface, "surface", path)?;
    let realizations = scene.surface.realizations;
    let channels = scene.material.channels.len();
    let ensemble = match raw.ensemble {
        Some(e) => check_ensemble(e, &raw.surface, &scene, path)?,
        None if realizations == 1 => EnsembleReport::one_tile(
            scene.seed,
            scene.beam.rays,
            raw.surface.clone(),
            raw.incident.iter().map(|i| i.albedo.clone()).collect(),
        ),
        None => {
            return Err(bad(
                path,
                format!(
                    "has no ensemble object but scene.surface.realizations = {realizations}: \
                     a run of several realizations records each of them"
                ),
            ));
        }
    };
    // The largest weight bound of any realization (module doc, "Ensembles").
    let alpha = ensemble
        .members
        .iter()
        .map(|m| m.surface.alpha_measured)
        .fold(0.0, f64::max);
    let mut incidents = Vec::with_capacity(want.len());
    let mut w_max = Vec::with_capacity(want.len());
    let mut order_albedo = Vec::with_capacity(want.len());
    for (k, (r, w)) in raw.incident.into_iter().zip(want).enumerate() {
        if r.theta_i_deg != w.theta_i_deg || r.phi_i_deg != w.phi_i_deg {
            return Err(bad(
                path,
                format!(
                    "incident[{k}] is theta_i = {}°, phi_i = {}° but scene.beam.incident[{k}] is {}°, {}°",
                    r.theta_i_deg, r.phi_i_deg, w.theta_i_deg, w.phi_i_deg
                ),
            ));
        }
        let albedo_stderr_ray = r
            .albedo_stderr_ray
            .clone()
            .unwrap_or_else(|| r.albedo_stderr.clone());
        for (name, v) in [
            ("albedo", &r.albedo),
            ("albedo_stderr", &r.albedo_stderr),
            ("albedo_stderr_ray", &albedo_stderr_ray),
        ] {
            if v.len() != channels {
                return Err(bad(
                    path,
                    format!(
                        "incident[{k}].{name} has {} values but the material has {channels} channels",
                        v.len()
                    ),
                ));
            }
        }
        let bounces = scene.effects.max_bounces.max(1) as usize;
        if r.albedo_by_bounce.len() != bounces {
            return Err(bad(
                path,
                format!(
                    "incident[{k}].albedo_by_bounce has {} values but scene.effects.max_bounces \
                     = {bounces} (one per bounce count)",
                    r.albedo_by_bounce.len()
                ),
            ));
        }
        let counters = Counters {
            launched: r.launched,
            escaped: r.escaped,
            terminated: r.terminated,
            leaked: r.leaked,
            invalid: r.invalid,
        };
        let sum = [
            counters.escaped,
            counters.terminated,
            counters.leaked,
            counters.invalid,
        ]
        .iter()
        .try_fold(0u64, |a, &b| a.checked_add(b));
        if sum != Some(counters.launched) {
            return Err(bad(
                path,
                format!(
                    "incident[{k}]: escaped + terminated + leaked + invalid = {} but launched = {}",
                    sum.map_or("more than 2^64".to_string(), |s| s.to_string()),
                    counters.launched
                ),
            ));
        }
        if counters.launched != scene.beam.rays {
            return Err(bad(
                path,
                format!(
                    "incident[{k}].launched = {} but scene.beam.rays = {}: every incident \
                     direction launches beam.rays rays",
                    counters.launched, scene.beam.rays
                ),
            ));
        }
        for (name, n) in [("leaked", counters.leaked), ("invalid", counters.invalid)] {
            if n > 0 {
                return Err(bad(
                    path,
                    format!(
                        "incident[{k}].{name} = {n}: 0 (rays that {} mean the trace went wrong, \
                         so this table is not trusted)",
                        if name == "leaked" {
                            "leak through the surface"
                        } else {
                            "become non-finite"
                        }
                    ),
                ));
            }
        }
        let wm = if scene.effects.shadowing {
            1.0
        } else {
            (1.0 + alpha * alpha).sqrt() / w.theta_i_deg.to_radians().cos()
        };
        let limit = wm * (1.0 + tolerance(counters.launched));
        for (name, values) in [
            ("albedo", &r.albedo),
            ("albedo_stderr", &r.albedo_stderr),
            ("albedo_stderr_ray", &albedo_stderr_ray),
            ("albedo_by_bounce", &r.albedo_by_bounce),
        ] {
            for (c, &v) in values.iter().enumerate() {
                if !(v.is_finite() && (0.0..=limit).contains(&v)) {
                    return Err(bad(
                        path,
                        format!(
                            "incident[{k}].{name}[{c}] = {}: a fraction of the launched energy, \
                             from 0 to {} (the largest weight a path of this scene can carry)",
                            number(v),
                            number(wm)
                        ),
                    ));
                }
            }
        }
        if counters.escaped == 0 && r.albedo.iter().any(|&a| a != 0.0) {
            return Err(bad(
                path,
                format!("incident[{k}].albedo is not 0 but no ray escaped (escaped = 0)"),
            ));
        }
        let by_order = match (
            scene.table.orders,
            r.albedo_by_order,
            r.albedo_by_order_stderr,
        ) {
            (false, None, None) => Vec::new(),
            (true, Some(a), Some(se)) => {
                let shape_ok =
                    |v: &Vec<Vec<f64>>| v.len() == ORDERS && v.iter().all(|o| o.len() == channels);
                if !(shape_ok(&a) && shape_ok(&se)) {
                    return Err(bad(
                        path,
                        format!(
                            "incident[{k}].albedo_by_order and albedo_by_order_stderr need {ORDERS} lists (orders 1, 2, 3+) of {channels} values (one per channel)"
                        ),
                    ));
                }
                for (name, v) in [("albedo_by_order", &a), ("albedo_by_order_stderr", &se)] {
                    for (o, vals) in v.iter().enumerate() {
                        for (c, &x) in vals.iter().enumerate() {
                            if !(x.is_finite() && (0.0..=limit).contains(&x)) {
                                return Err(bad(
                                    path,
                                    format!(
                                        "incident[{k}].{name}[{o}][{c}] = {}: a fraction of the launched energy, from 0 to {}",
                                        number(x),
                                        number(wm)
                                    ),
                                ));
                            }
                        }
                    }
                }
                a.into_iter().zip(se).collect()
            }
            (orders, _, _) => {
                return Err(bad(
                    path,
                    format!(
                        "incident[{k}]: albedo_by_order and albedo_by_order_stderr are written exactly when scene.table.orders is true (it is {orders})"
                    ),
                ));
            }
        };
        order_albedo.push(by_order);
        w_max.push(wm);
        incidents.push(IncidentTable {
            incident: *w,
            counters,
            albedo: r.albedo,
            albedo_stderr: r.albedo_stderr,
            albedo_stderr_ray,
            albedo_by_bounce: r.albedo_by_bounce,
            brdf: Vec::new(),
            stderr: Vec::new(),
            stderr_ray: Vec::new(),
            rays: Vec::new(),
            segments: r.segments,
            edge_skips: r.edge_skips,
        });
    }
    Ok(JsonPart {
        version: raw.version,
        scene,
        surface: raw.surface,
        ensemble,
        timing: raw.timing,
        incidents,
        order_albedo,
        w_max,
        table_csv_sha256: raw.table_csv_sha256,
        path: path.to_path_buf(),
    })
}

/// The statistics of a surface report (`what` = `surface` or `ensemble.members[r].surface`)
/// are finite, and ≥ 0 where they must be.
fn check_surface(sf: &SurfaceReport, what: &str, path: &Path) -> Result<()> {
    for (name, v) in [
        ("alpha_requested", sf.alpha_requested),
        ("alpha_measured", sf.alpha_measured),
        ("alpha_x_requested", sf.alpha_x_requested),
        ("alpha_y_requested", sf.alpha_y_requested),
        ("alpha_x_measured", sf.alpha_x_measured),
        ("alpha_y_measured", sf.alpha_y_measured),
        ("alpha_field", sf.alpha_field),
        (
            "points_per_correlation_length",
            sf.points_per_correlation_length,
        ),
        ("height_rms", sf.height_rms),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(
                path,
                format!("{what}.{name} = {}: a finite number >= 0", number(v)),
            ));
        }
    }
    for (name, v) in [("height_min", sf.height_min), ("height_max", sf.height_max)] {
        if !v.is_finite() {
            return Err(bad(
                path,
                format!("{what}.{name} = {}: a finite number", number(v)),
            ));
        }
    }
    Ok(())
}

/// run.json's `ensemble` object: one member per realization of the scene, in order, with the
/// seed and rays that realization has, finite statistics and albedos, and the summaries
/// (`ensemble`'s α's and `surface`) that its members give.
fn check_ensemble(
    e: EnsembleReport,
    surface: &SurfaceReport,
    scene: &Scene,
    path: &Path,
) -> Result<EnsembleReport> {
    let want = scene.surface.realizations;
    if e.realizations != want || e.members.len() != want {
        return Err(bad(
            path,
            format!(
                "ensemble.realizations = {} with {} members but scene.surface.realizations = {want}",
                e.realizations,
                e.members.len()
            ),
        ));
    }
    let (dirs, channels) = (scene.beam.incident.len(), scene.material.channels.len());
    for (r, m) in e.members.iter().enumerate() {
        let at = format!("ensemble.members[{r}]");
        let seed = crate::rng::realization_seed(scene.seed, r);
        let rays = crate::report::realization_rays(scene.beam.rays, want, r);
        if m.index != r || m.seed != seed || m.rays != rays {
            return Err(bad(
                path,
                format!(
                    "{at} has index {}, seed {}, rays {} but realization {r} of this scene has \
                     seed {seed} and {rays} rays per direction",
                    m.index, m.seed, m.rays
                ),
            ));
        }
        check_surface(&m.surface, &format!("{at}.surface"), path)?;
        if m.albedo.len() != dirs || m.albedo.iter().any(|a| a.len() != channels) {
            return Err(bad(
                path,
                format!(
                    "{at}.albedo: one list of {channels} values per incident direction ({dirs})"
                ),
            ));
        }
        if let Some(v) = m
            .albedo
            .iter()
            .flatten()
            .find(|v| !(v.is_finite() && **v >= 0.0))
        {
            return Err(bad(
                path,
                format!("{at}.albedo holds {}: a finite number >= 0", number(*v)),
            ));
        }
    }
    let again = EnsembleReport::new(e.members.clone());
    if again != e {
        return Err(bad(
            path,
            "ensemble: its alpha_measured_mean, _sd, _rms or tile_variance_in_stderr are not \
             those of its members",
        ));
    }
    if &e.surface() != surface {
        return Err(bad(
            path,
            "surface is not the ensemble's summary of its members' surfaces (the RMS of their \
             measured alphas and heights, their height range, the first member's counts)",
        ));
    }
    Ok(e)
}

/// run.json's `scene` object as a validated [`Scene`]: it has the scene file's field names, so
/// it goes through the scene's own deserialiser and validation ([`Scene::from_json_value`]).
fn scene_from_json(mut v: Value, path: &Path) -> Result<Scene> {
    if !v.is_object() {
        return Err(bad(path, "scene is not an object"));
    }
    // A run written before `beam.sampling` existed traced independent rays, whatever today's
    // default is.
    if let Some(beam) = v.get_mut("beam").and_then(Value::as_object_mut)
        && !beam.contains_key("sampling")
    {
        beam.insert("sampling".into(), Value::from("independent"));
    }
    Scene::from_json_value(v, &format!("{} (scene)", path.display()))
        .map_err(|e| bad(path, format!("scene is not a valid scene: {e}")))
}

/// Reads one line of at most [`MAX_CSV_LINE_BYTES`] bytes (without its line break) into `buf`;
/// `Ok(false)` at the end of the file.
fn read_line<R: BufRead>(r: &mut R, buf: &mut Vec<u8>, path: &Path, lineno: usize) -> Result<bool> {
    buf.clear();
    let n = r
        .by_ref()
        .take(MAX_CSV_LINE_BYTES as u64 + 1)
        .read_until(b'\n', buf)
        .map_err(|e| Error::io("reading", path, e))?;
    if n == 0 {
        return Ok(false);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
    } else if buf.len() > MAX_CSV_LINE_BYTES {
        return Err(bad(
            path,
            format!(
                "line {lineno} is longer than {MAX_CSV_LINE_BYTES} bytes (no valid table.csv line is)"
            ),
        ));
    }
    if buf.last() == Some(&b'\r') {
        buf.pop();
    }
    Ok(true)
}

/// Reads table.csv rows into the incident tables of `json`.
fn read_table_csv<R: Read>(
    r: &mut BufReader<HashingReader<R>>,
    path: &Path,
    json: &JsonPart,
) -> Result<Vec<IncidentTable>> {
    let scene = &json.scene;
    let b = Binning::new(scene.table.theta_bins, scene.table.phi_bins);
    let names = &scene.material.channels;
    let nc = names.len();
    let per_incident = b.len() * nc;
    let expected = json.expected_rows();
    let need = || {
        format!(
            "run.json's scene needs {expected} data rows ({} incident directions × {} × {} bins × {nc} channels)",
            json.incidents.len(),
            b.theta_bins,
            b.phi_bins
        )
    };
    let mut tables: Vec<IncidentTable> = json.incidents.clone();
    for t in &mut tables {
        t.brdf.reserve(per_incident);
        t.stderr.reserve(per_incident);
        t.stderr_ray.reserve(per_incident);
        t.rays.reserve(b.len());
    }
    let mut buf = Vec::new();
    let text = |buf: &[u8], lineno: usize| -> Result<String> {
        String::from_utf8(buf.to_vec())
            .map_err(|_| bad(path, format!("line {lineno} is not UTF-8 text")))
    };
    if !read_line(r, &mut buf, path, 1)? {
        return Err(bad(path, "is empty (expected the header line)"));
    }
    let h = text(&buf, 1)?;
    let realizations = json.ensemble.realizations;
    // A table without the stderr_ray column is one tile's (written before ensembles).
    let width = if h == HEADER {
        11
    } else if h == HEADER_ONE_TILE && realizations == 1 {
        10
    } else {
        return Err(bad(
            path,
            format!("line 1: wrong header {}; expected {HEADER:?}", shown(&h)),
        ));
    };
    // Energy bounds of an ensemble (module doc): each realization's paths number at least
    // q = ⌊rays / R⌋, so a mean over realizations of rays_r / n_r is at most rays / (R q).
    let q = scene.beam.rays / realizations as u64;
    let ensemble_slack = scene.beam.rays as f64 / (realizations as u64 * q) as f64;
    let replicates = u64::from(scene.beam.replicates);
    let mut row = 0usize;
    let mut lineno = 1;
    loop {
        lineno += 1;
        if !read_line(r, &mut buf, path, lineno)? {
            break;
        }
        if buf.is_empty() {
            continue;
        }
        let line = text(&buf, lineno)?;
        if row >= expected {
            return Err(bad(
                path,
                format!("line {lineno}: more rows than expected; {}", need()),
            ));
        }
        let at = |msg: String| bad(path, format!("line {lineno}: {msg}"));
        let fields = split_csv(&line).map_err(|m| at(m.into()))?;
        if fields.len() != width {
            return Err(at(format!(
                "{} fields, expected {width} ({h})",
                fields.len()
            )));
        }
        let num = |k: usize| -> Result<f64> {
            let name = HEADER.split(',').nth(k).unwrap_or("?");
            let v: f64 = fields[k]
                .parse()
                .map_err(|_| at(format!("{name} = {} is not a number", shown(&fields[k]))))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(at(format!(
                    "{name} = {} is not a finite number",
                    shown(&fields[k])
                )))
            }
        };
        let (k, rest) = (row / per_incident, row % per_incident);
        let (bin, c) = (rest / nc, rest % nc);
        let (ti, pi) = (bin / b.phi_bins, bin % b.phi_bins);
        let inc = tables[k].incident;
        check_row_key(&b, inc, bin, &num, &at, |j, v, w| {
            format!(
                "{} = {v} but row {} of {expected} should be incident ({}°, {}°), bin (theta {ti}, phi {pi}), channel {}: expected {w}",
                HEADER.split(',').nth(j).unwrap_or("?"),
                row + 1,
                inc.theta_i_deg,
                inc.phi_i_deg,
                names[c],
            )
        })?;
        if fields[6] != names[c] {
            return Err(at(format!(
                "channel = {} but expected {:?} (channels {} in order)",
                shown(&fields[6]),
                names[c],
                names.join(", ")
            )));
        }
        let brdf = num(7)?;
        let stderr = num(8)?;
        let rays: u64 = fields[9].parse().map_err(|_| {
            at(format!(
                "rays = {} is not a non-negative integer",
                shown(&fields[9])
            ))
        })?;
        let t = &mut tables[k];
        let launched = t.counters.launched;
        if rays > t.counters.escaped {
            return Err(at(format!(
                "rays = {rays}: at most the {} paths that escaped (run.json's incident[{k}].escaped)",
                t.counters.escaped
            )));
        }
        // Energy bounds (module doc).
        let omega = b.projected_solid_angle(ti);
        let wm = json.w_max[k];
        let slack = 1.0 + tolerance(launched);
        let p = brdf * omega;
        let p_max = wm * rays as f64 / launched as f64 * ensemble_slack;
        if !(brdf >= 0.0 && p <= p_max * slack) {
            return Err(at(format!(
                "brdf = {}: from 0 to {} 1/sr; this bin's {rays} of {launched} paths can carry \
                 at most a flux fraction of {} through a projected solid angle of {} sr",
                number(brdf),
                number(p_max * slack / omega),
                number(p_max),
                number(omega)
            )));
        }
        // Ray-only: at most √(w_max · P / (n − 1)) for one tile of n paths, and for R tiles of
        // at least q paths √(w_max · P / (R (q − 1))). Between realizations (R ≥ 2): R values
        // in [0, w_max] with mean P have a sample variance of at most R · w_max · P / (R − 1).
        // With K replicates (a stratified or Sobol beam) 1/(n − 1) becomes
        // K ⌈n/K⌉ / ((K − 1) n): see `variance_factor`.
        let p = p.max(0.0);
        let se_ray_max = if realizations == 1 {
            if launched >= 2 {
                (wm * p * variance_factor(launched, replicates)).sqrt()
            } else {
                0.0
            }
        } else {
            (wm * p * ensemble_slack * variance_factor(q.max(2), replicates) / realizations as f64)
                .sqrt()
        };
        let se_max = if realizations == 1 {
            se_ray_max
        } else {
            (wm * p / (realizations - 1) as f64).sqrt()
        };
        let stderr_ray = if width == 11 { num(10)? } else { stderr };
        for (name, v, max, what) in [
            (
                "stderr",
                stderr,
                se_max,
                if realizations == 1 {
                    "paths"
                } else {
                    "realizations"
                },
            ),
            ("stderr_ray", stderr_ray, se_ray_max, "paths"),
        ] {
            if !(v >= 0.0 && v * omega <= max * slack) {
                let n = if what == "paths" {
                    launched
                } else {
                    realizations as u64
                };
                return Err(at(format!(
                    "{name} = {}: from 0 to {} 1/sr (the largest standard error of a mean of \
                     {n} {what}' values between 0 and {} whose mean is the bin's flux fraction \
                     {})",
                    number(v),
                    number(max * slack / omega),
                    number(wm),
                    number(p)
                )));
            }
        }
        t.brdf.push(brdf);
        t.stderr.push(stderr);
        t.stderr_ray.push(stderr_ray);
        if c == 0 {
            t.rays.push(rays);
        } else if t.rays.last() != Some(&rays) {
            return Err(at(format!(
                "rays = {rays} differs from the bin's first channel ({})",
                t.rays.last().copied().unwrap_or(0)
            )));
        }
        row += 1;
    }
    if row != expected {
        return Err(bad(
            path,
            format!("ends after {row} data rows (truncated?); {}", need()),
        ));
    }
    if let Some(recorded) = &json.table_csv_sha256 {
        let actual = r.get_ref().digest();
        if &actual != recorded {
            return Err(bad(
                path,
                format!(
                    "its SHA-256 is {actual} but {} records table_csv_sha256 = {recorded}: this is \
                     not the table that run wrote (copied from another run, or edited)",
                    json.path.display()
                ),
            ));
        }
    }
    check_sums(&tables, &b, path)?;
    Ok(tables)
}

/// Each incident direction's bins add up to its counters and albedos (module doc).
/// Checks the six fields every row of table.csv and orders.csv starts with (`num(j)` reads
/// field j): the incident direction `inc` and the edges of bin `bin`, in degrees, each within
/// 1e-6 of the expected value; `message(j, found, expected)` says what is wrong.
fn check_row_key(
    b: &Binning,
    inc: crate::scene::Incident,
    bin: usize,
    num: &dyn Fn(usize) -> Result<f64>,
    at: &dyn Fn(String) -> Error,
    message: impl Fn(usize, f64, f64) -> String,
) -> Result<()> {
    let (t0, t1) = b.theta_edges(bin / b.phi_bins);
    let (p0, p1) = b.phi_edges(bin % b.phi_bins);
    let want = [
        inc.theta_i_deg,
        inc.phi_i_deg,
        t0.to_degrees(),
        t1.to_degrees(),
        p0.to_degrees(),
        p1.to_degrees(),
    ];
    for (j, &w) in want.iter().enumerate() {
        let v = num(j)?;
        if (v - w).abs() > 1e-6 {
            return Err(at(message(j, v, w)));
        }
    }
    Ok(())
}

fn check_sums(tables: &[IncidentTable], b: &Binning, path: &Path) -> Result<()> {
    for (k, t) in tables.iter().enumerate() {
        let rays: u64 = t.rays.iter().sum();
        if rays != t.counters.escaped {
            return Err(bad(
                path,
                format!(
                    "the rays of incident direction {k} (theta_i = {}°, phi_i = {}°) add up to \
                     {rays} but run.json's incident[{k}].escaped = {}",
                    t.incident.theta_i_deg, t.incident.phi_i_deg, t.counters.escaped
                ),
            ));
        }
        let nc = t.channels();
        for c in 0..nc {
            let flux: f64 = (0..b.len())
                .map(|bin| t.brdf(bin, c) * b.projected_solid_angle(bin / b.phi_bins))
                .sum();
            let albedo = t.albedo[c];
            let tol = tolerance(t.counters.launched + b.len() as u64) * flux.max(albedo);
            if (flux - albedo).abs() > tol {
                return Err(bad(
                    path,
                    format!(
                        "the brdf × projected solid angle of incident direction {k} (theta_i = \
                         {}°, phi_i = {}°), channel {c}, adds up to {} but run.json's \
                         incident[{k}].albedo[{c}] = {}",
                        t.incident.theta_i_deg,
                        t.incident.phi_i_deg,
                        number(flux),
                        number(albedo)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The fields of one CSV line (RFC 4180 quoting).
fn split_csv(line: &str) -> std::result::Result<Vec<String>, &'static str> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut at_start = true;
    while let Some(ch) = chars.next() {
        if quoted {
            if ch == '"' {
                if chars.peek() == Some(&'"') {
                    cur.push('"');
                    chars.next();
                } else {
                    quoted = false;
                }
            } else {
                cur.push(ch);
            }
        } else if ch == ',' {
            out.push(std::mem::take(&mut cur));
            at_start = true;
            continue;
        } else if ch == '"' && at_start {
            quoted = true;
        } else {
            cur.push(ch);
        }
        at_start = false;
    }
    if quoted {
        return Err("unterminated quoted field");
    }
    out.push(cur);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::write_run_dir;
    use std::fs;
    use std::path::PathBuf;

    fn written() -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        write_run_dir(&crate::fixtures::io::report(), None, &out).unwrap();
        (tmp, out)
    }

    fn err(dir: &Path) -> String {
        read_run_dir(dir).unwrap_err().to_string()
    }

    #[test]
    fn a_written_run_reads_back_as_its_table() {
        let (_tmp, out) = written();
        let report = crate::fixtures::io::report();
        let t = read_run_dir(&out).unwrap();
        assert_eq!(t, RunTable::from_report(&report));
    }

    /// What is read can be written: a run directory read back and written again holds the same
    /// bytes in run.json, table.csv and table.exr.
    #[test]
    fn a_run_read_back_writes_the_same_bytes() {
        let (tmp, out) = written();
        let t = read_run_dir(&out).unwrap();
        let again = tmp.path().join("again");
        let stage =
            crate::io::atomic::Staging::create(&again, crate::io::atomic::DirKind::Run, false)
                .unwrap();
        crate::io::write_table_files(&t, None, &stage, "").unwrap();
        stage.commit().unwrap();
        for f in ["run.json", "table.csv", "table.exr"] {
            let (a, b) = (
                fs::read(out.join(f)).unwrap(),
                fs::read(again.join(f)).unwrap(),
            );
            assert!(a == b, "{f} differs after reading and writing again");
        }
        assert_eq!(read_run_dir(&again).unwrap(), t);
    }

    #[test]
    fn a_large_seed_reads_back() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let mut report = crate::fixtures::io::report();
        report.scene.seed = u64::MAX;
        report.ensemble.members[0].seed = u64::MAX;
        write_run_dir(&report, None, &out).unwrap();
        assert_eq!(read_run_dir(&out).unwrap().scene.seed, u64::MAX);
    }

    #[test]
    fn missing_directory_and_files_are_named() {
        let tmp = tempfile::tempdir().unwrap();
        let gone = tmp.path().join("nothing-here");
        let e = err(&gone);
        assert!(
            e.contains("nothing-here") && e.contains("no such run directory"),
            "{e}"
        );
        let file = tmp.path().join("plain");
        fs::write(&file, "x").unwrap();
        assert!(err(&file).contains("not a directory"));
        let (_tmp, out) = written();
        fs::remove_file(out.join("table.csv")).unwrap();
        let e = err(&out);
        assert!(e.contains("table.csv") && e.contains("missing"), "{e}");
        fs::remove_file(out.join("run.json")).unwrap();
        let e = err(&out);
        assert!(e.contains("run.json") && e.contains("missing"), "{e}");
    }

    #[test]
    fn malformed_json_is_named_with_its_position() {
        let (_tmp, out) = written();
        let p = out.join("run.json");
        let text = fs::read_to_string(&p).unwrap();
        fs::write(&p, &text[..text.len() / 2]).unwrap();
        let e = err(&out);
        assert!(
            e.contains("run.json") && e.contains("malformed") && e.contains("line"),
            "{e}"
        );
        fs::write(&p, text.replace("\"seed\": 42,", "")).unwrap();
        let e = err(&out);
        assert!(e.contains("missing field `seed`"), "{e}");
        fs::write(&p, text.replace("\"theta_bins\": 2", "\"theta_bins\": 0")).unwrap();
        let e = err(&out);
        assert!(e.contains("table.theta_bins"), "{e}");
    }

    #[test]
    fn csv_problems_are_named_with_their_line() {
        let (_tmp, out) = written();
        let p = out.join("table.csv");
        let text = fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let write = |s: String| fs::write(&p, s).unwrap();

        write(text.replacen("theta_i_deg,", "theta_in_deg,", 1));
        let e = err(&out);
        assert!(
            e.contains("table.csv") && e.contains("line 1: wrong header"),
            "{e}"
        );

        write(lines[..20].join("\n") + "\n");
        let e = err(&out);
        assert!(
            e.contains("ends after 19 data rows") && e.contains("needs 32"),
            "{e}"
        );

        write(text.clone() + lines[1] + "\n");
        assert!(err(&out).contains("line 34: more rows"));

        let mut bad_rows = lines.clone();
        let broken = bad_rows[5].replacen(",r,", ",r,abc,", 1);
        let broken = broken.rsplit_once(',').unwrap().0.to_string();
        bad_rows[5] = &broken;
        write(bad_rows.join("\n") + "\n");
        let e = err(&out);
        assert!(e.contains("line 6: brdf = \"abc\" is not a number"), "{e}");

        let mut short = lines.clone();
        short[3] = lines[3].rsplit_once(',').unwrap().0;
        write(short.join("\n") + "\n");
        let e = err(&out);
        assert!(e.contains("line 4: 10 fields, expected 11"), "{e}");

        let mut swapped = lines.clone();
        swapped.swap(1, 2);
        write(swapped.join("\n") + "\n");
        let e = err(&out);
        assert!(
            e.contains("line 2: channel = \"g\" but expected \"r\""),
            "{e}"
        );

        let mut moved = lines.clone();
        moved.swap(1, 3);
        write(moved.join("\n") + "\n");
        assert!(err(&out).contains("line 2: phi_o_min_deg"), "{}", err(&out));
    }

    #[test]
    fn versions_are_compared_as_numbers() {
        assert_eq!(version_triple("0.1.0"), Some((0, 1, 0)));
        assert_eq!(version_triple("1.10.2-rc.1"), Some((1, 10, 2)));
        for bad in [
            "", "1", "1.2", "1.2.3.4", "1.x.3", "v1.2.3", "1..3", "+1.2.3",
        ] {
            assert_eq!(version_triple(bad), None, "{bad:?}");
        }
        assert!(version_triple("0.10.0") > version_triple("0.9.9"));
        let p = Path::new("run.json");
        check_version(env!("CARGO_PKG_VERSION"), p).unwrap();
        check_version("0.0.1", p).unwrap();
        let e = check_version("0.1000.0", p).unwrap_err().to_string();
        assert!(e.contains("newer than this microsurf"), "{e}");
    }

    #[test]
    fn long_values_are_cut_in_messages() {
        assert_eq!(shown("abc"), "\"abc\"");
        let s = shown(&"x".repeat(10_000));
        assert!(s.len() < 100 && s.ends_with("… (10000 bytes)"), "{s}");
    }

    #[test]
    fn quoted_fields_split() {
        assert_eq!(
            split_csv("a,\"b,c\",\"d\"\"e\"").unwrap(),
            ["a", "b,c", "d\"e"]
        );
        assert!(split_csv("a,\"b").is_err());
    }
}
