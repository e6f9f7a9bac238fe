//! run.json: the run's identity, resolved scene, surface statistics, timing and per-direction
//! counters and albedos.
//!
//! Keys: `version`, `seed`, `table_csv_sha256` (when written with a run directory), `scene`,
//! `surface` (the ensemble's statistics, [`crate::report::EnsembleReport::surface`]),
//! `ensemble` (`realizations`, `tile_variance_in_stderr`, `alpha_measured_mean`,
//! `alpha_measured_sd`, `alpha_measured_rms`, and `members`: per realization its `index`,
//! `seed`, `rays` per direction, `surface` and `albedo` per direction and channel), `timing`,
//! and `incident` (one object per incident direction with `theta_i_deg`, `phi_i_deg`,
//! `launched`, `escaped`, `terminated`, `leaked`, `invalid` (over every realization),
//! `albedo`, `albedo_stderr` (with tile variance for an ensemble), `albedo_stderr_ray`
//! (ray-only), `albedo_by_bounce`, `segments`, `edge_skips`, and with `table.orders`
//! `albedo_by_order` and `albedo_by_order_stderr`: per scattering order 1, 2, ≥ 3, per channel).
//!
//! `version` is the version of the microsurf that wrote the file (the crate version);
//! `table_csv_sha256` is the SHA-256 of table.csv's bytes as written beside it, in lower-case
//! hexadecimal. Both are checked when the run directory is read back (`io::read`).

use crate::report::{EnsembleReport, IncidentTable, RunReport, RunTable, SurfaceReport, Timing};
use crate::scene::Scene;
use crate::{Error, Result};
use serde::Serialize;
use serde_json::Value;
use std::io::Write;

const WHAT: &str = "run.json";

#[derive(Serialize)]
struct RunJson<'a> {
    version: &'a str,
    seed: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    table_csv_sha256: Option<&'a str>,
    scene: &'a Scene,
    surface: &'a SurfaceReport,
    ensemble: &'a EnsembleReport,
    timing: &'a Timing,
    incident: Vec<IncidentJson>,
}

/// One object of run.json's `incident` array: written by this module, read back by `io::read`.
#[derive(Serialize, serde::Deserialize)]
pub(crate) struct IncidentJson {
    pub theta_i_deg: f64,
    pub phi_i_deg: f64,
    pub launched: u64,
    pub escaped: u64,
    pub terminated: u64,
    pub leaked: u64,
    pub invalid: u64,
    /// Directional albedo per channel.
    pub albedo: Vec<f64>,
    pub albedo_stderr: Vec<f64>,
    /// Ray-only standard error of the albedo (absent in runs written before ensembles: then
    /// equal to `albedo_stderr`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub albedo_stderr_ray: Option<Vec<f64>>,
    /// Energy fraction (first channel) leaving after exactly 1, 2, … bounces.
    pub albedo_by_bounce: Vec<f64>,
    #[serde(default)]
    pub segments: u64,
    #[serde(default)]
    pub edge_skips: u64,
    /// With `table.orders`: per scattering order (1, 2, ≥ 3), the albedo per channel of the
    /// paths that left after that many bounces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub albedo_by_order: Option<Vec<Vec<f64>>>,
    /// Standard errors of `albedo_by_order` (as `albedo_stderr`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub albedo_by_order_stderr: Option<Vec<Vec<f64>>>,
}

impl IncidentJson {
    fn new(r: &IncidentTable, orders: Option<&Vec<IncidentTable>>) -> Self {
        let c = r.counters;
        Self {
            theta_i_deg: r.incident.theta_i_deg,
            phi_i_deg: r.incident.phi_i_deg,
            launched: c.launched,
            escaped: c.escaped,
            terminated: c.terminated,
            leaked: c.leaked,
            invalid: c.invalid,
            albedo: r.albedo.clone(),
            albedo_stderr: r.albedo_stderr.clone(),
            albedo_stderr_ray: Some(r.albedo_stderr_ray.clone()),
            albedo_by_bounce: r.albedo_by_bounce.clone(),
            segments: r.segments,
            edge_skips: r.edge_skips,
            albedo_by_order: orders.map(|o| o.iter().map(|t| t.albedo.clone()).collect()),
            albedo_by_order_stderr: orders
                .map(|o| o.iter().map(|t| t.albedo_stderr.clone()).collect()),
        }
    }
}

/// The run.json document of `report`. An [`Error::Encode`] naming the key when any number in it
/// is not finite (serde_json would silently write `null`).
pub fn run_json_value(report: &RunReport) -> Result<Value> {
    to_checked_value(&document(&RunTable::from_report(report), None))
}

/// Writes run.json (pretty-printed, keys in schema order, with a final newline) to `w`;
/// `table_csv_sha256` is the digest of the table.csv written beside it (omitted when `None`).
pub fn write_run_json<W: Write>(
    report: &RunReport,
    table_csv_sha256: Option<&str>,
    w: &mut W,
) -> Result<()> {
    write_table_json(&RunTable::from_report(report), table_csv_sha256, w)
}

/// [`write_run_json`] of a table (a fresh run's, or one read back from a run directory).
pub fn write_table_json<W: Write>(
    table: &RunTable,
    table_csv_sha256: Option<&str>,
    w: &mut W,
) -> Result<()> {
    let doc = document(table, table_csv_sha256);
    to_checked_value(&doc)?;
    serde_json::to_writer_pretty(&mut *w, &doc).map_err(|e| {
        if e.is_io() {
            Error::io("writing", WHAT, e.into())
        } else {
            Error::Encode {
                what: WHAT.into(),
                message: e.to_string(),
            }
        }
    })?;
    writeln!(w).map_err(|e| Error::io("writing", WHAT, e))
}

fn document<'a>(t: &'a RunTable, table_csv_sha256: Option<&'a str>) -> RunJson<'a> {
    RunJson {
        version: &t.version,
        seed: t.scene.seed,
        table_csv_sha256,
        scene: &t.scene,
        surface: &t.surface,
        ensemble: &t.ensemble,
        timing: &t.timing,
        incident: t
            .incidents
            .iter()
            .enumerate()
            .map(|(k, r)| IncidentJson::new(r, t.orders.get(k)))
            .collect(),
    }
}

fn to_checked_value(doc: &RunJson<'_>) -> Result<Value> {
    let value = serde_json::to_value(doc).map_err(|e| Error::Encode {
        what: WHAT.into(),
        message: e.to_string(),
    })?;
    // The schema has no optional values (absent options are skipped), so a null can only be a
    // number serde_json could not represent.
    let mut path = String::new();
    if find_null(&value, &mut path) {
        return Err(Error::Encode {
            what: WHAT.into(),
            message: format!("{path} is not a finite number"),
        });
    }
    Ok(value)
}

/// True when `v` holds a null; `path` is then its location (`incident[1].albedo[0]`).
fn find_null(v: &Value, path: &mut String) -> bool {
    match v {
        Value::Null => true,
        Value::Array(items) => items.iter().enumerate().any(|(i, x)| {
            let len = path.len();
            path.push_str(&format!("[{i}]"));
            let found = find_null(x, path);
            if !found {
                path.truncate(len);
            }
            found
        }),
        Value::Object(map) => map.iter().any(|(k, x)| {
            let len = path.len();
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(k);
            let found = find_null(x, path);
            if !found {
                path.truncate(len);
            }
            found
        }),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(v: &Value) -> Vec<&str> {
        let mut k: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        k.sort_unstable();
        k
    }

    fn written(report: &RunReport) -> Value {
        let mut buf = Vec::new();
        write_run_json(report, None, &mut buf).unwrap();
        assert!(buf.ends_with(b"}\n"));
        let text = std::str::from_utf8(&buf).unwrap();
        assert!(
            text.starts_with("{\n  \"version\": "),
            "keys in schema order"
        );
        serde_json::from_slice(&buf).unwrap()
    }

    #[test]
    fn top_level_and_incident_keys_are_exact() {
        let v = written(&crate::fixtures::io::report());
        assert_eq!(
            keys(&v),
            [
                "ensemble", "incident", "scene", "seed", "surface", "timing", "version"
            ]
        );
        let inc = v["incident"].as_array().unwrap();
        assert_eq!(inc.len(), 2);
        assert_eq!(
            keys(&inc[0]),
            [
                "albedo",
                "albedo_by_bounce",
                "albedo_stderr",
                "albedo_stderr_ray",
                "edge_skips",
                "escaped",
                "invalid",
                "launched",
                "leaked",
                "phi_i_deg",
                "segments",
                "terminated",
                "theta_i_deg"
            ]
        );
        // 17 always; the measured and field axes only for an anisotropic surface.
        assert_eq!(keys(&v["surface"]).len(), 17);
        assert_eq!(
            keys(&v["ensemble"]),
            [
                "alpha_measured_mean",
                "alpha_measured_rms",
                "alpha_measured_sd",
                "members",
                "realizations",
                "tile_variance_in_stderr"
            ]
        );
        assert_eq!(
            keys(&v["ensemble"]["members"][0]),
            ["albedo", "index", "rays", "seed", "surface"]
        );
        assert!(v["timing"]["rays_per_s"].is_f64());
        assert_eq!(v["scene"]["material"]["fresnel"], "schlick");
        assert_eq!(v["scene"]["surface"]["pattern"], "jittered");
    }

    #[test]
    fn counters_are_integers_that_add_up() {
        let v = written(&crate::fixtures::io::report());
        assert_eq!(v["seed"].as_u64(), Some(42));
        assert_eq!(v["version"], "0.1.0");
        for inc in v["incident"].as_array().unwrap() {
            let n = |k: &str| {
                inc[k]
                    .as_u64()
                    .unwrap_or_else(|| panic!("{k} = {} is not an integer", inc[k]))
            };
            assert_eq!(n("launched"), 100);
            assert_eq!(
                n("escaped") + n("terminated") + n("leaked") + n("invalid"),
                n("launched")
            );
            assert_eq!(n("edge_skips"), 3);
            assert!(n("segments") >= 250);
        }
    }

    #[test]
    fn albedos_match_the_tally() {
        let report = crate::fixtures::io::report();
        let v = written(&report);
        let t = &report.incidents[0].tally;
        let albedo: Vec<f64> = serde_json::from_value(v["incident"][0]["albedo"].clone()).unwrap();
        assert_eq!(albedo, t.albedo());
        assert_eq!(albedo.len(), 2);
        assert!(
            (albedo[1] - 0.3).abs() < 1e-15,
            "60 of 100 paths at weight 0.5"
        );
        let by_bounce: Vec<f64> =
            serde_json::from_value(v["incident"][0]["albedo_by_bounce"].clone()).unwrap();
        assert_eq!(by_bounce.len(), 3);
        assert!((by_bounce.iter().sum::<f64>() - albedo[0]).abs() < 1e-12);
        assert_eq!(
            v["incident"][0]["albedo_stderr"].as_array().unwrap().len(),
            2
        );
    }

    #[test]
    fn large_seeds_are_exact() {
        let mut report = crate::fixtures::io::report();
        report.scene.seed = u64::MAX - 1;
        let v = written(&report);
        assert_eq!(v["seed"].as_u64(), Some(u64::MAX - 1));
        assert_eq!(v["scene"]["seed"].as_u64(), Some(u64::MAX - 1));
    }

    #[test]
    fn non_finite_numbers_are_refused_by_name() {
        let mut report = crate::fixtures::io::report();
        report.surface.alpha_measured = f64::INFINITY;
        let err = write_run_json(&report, None, &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert!(err.contains("surface.alpha_measured"), "{err}");

        let mut report = crate::fixtures::io::report();
        report.incidents[1].tally.albedo_w[1] = f64::NAN;
        let err = run_json_value(&report).unwrap_err().to_string();
        assert!(err.contains("incident[1].albedo"), "{err}");

        let mut report = crate::fixtures::io::report();
        report.scene.beam.incident[0].phi_i_deg = f64::NAN;
        assert!(matches!(run_json_value(&report), Err(Error::Encode { .. })));
    }
}
