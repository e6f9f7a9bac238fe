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

use super::csv::HEADER;
use super::json::IncidentJson;
use crate::report::SurfaceReport;
use crate::report::{IncidentTable, RunTable};
use crate::scene::Scene;
use crate::table::{Binning, Counters};
use crate::{Error, Result};
use serde::Deserialize;
use serde_json::Value;
use std::fs::File;
use std::io::{BufRead, BufReader, ErrorKind};
use std::path::Path;

#[derive(Deserialize)]
struct RunJsonIn {
    version: String,
    seed: u64,
    scene: Value,
    surface: SurfaceReport,
    incident: Vec<IncidentJson>,
}

fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::RunFile {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads the run directory `dir` (run.json and table.csv).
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
    let file = open(&csv_path)?;
    let tables = read_table_csv(BufReader::new(file), &csv_path, &json)?;
    let binning = Binning::new(json.scene.table.theta_bins, json.scene.table.phi_bins);
    Ok(RunTable {
        version: json.version,
        scene: json.scene,
        surface: json.surface,
        binning,
        incidents: tables,
    })
}

fn open(path: &Path) -> Result<File> {
    File::open(path).map_err(|e| {
        if e.kind() == ErrorKind::NotFound {
            bad(path, "missing: the run directory has no such file")
        } else {
            Error::io("opening", path, e)
        }
    })
}

/// What run.json gives: everything but the bins.
struct JsonPart {
    version: String,
    scene: Scene,
    surface: SurfaceReport,
    incidents: Vec<IncidentTable>,
}

fn read_run_json(path: &Path) -> Result<JsonPart> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == ErrorKind::NotFound {
            bad(path, "missing: not a microsurf run directory (no run.json)")
        } else {
            Error::io("reading", path, e)
        }
    })?;
    parse_run_json(&text, path)
}

fn parse_run_json(text: &str, path: &Path) -> Result<JsonPart> {
    let raw: RunJsonIn =
        serde_json::from_str(text).map_err(|e| bad(path, format!("malformed run.json: {e}")))?;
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
    let channels = scene.material.channels.len();
    let mut incidents = Vec::with_capacity(want.len());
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
        for (name, v) in [("albedo", &r.albedo), ("albedo_stderr", &r.albedo_stderr)] {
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
        let counters = Counters {
            launched: r.launched,
            escaped: r.escaped,
            terminated: r.terminated,
            leaked: r.leaked,
            invalid: r.invalid,
        };
        if !counters.balanced() {
            return Err(bad(
                path,
                format!(
                    "incident[{k}]: escaped + terminated + leaked + invalid = {} but launched = {}",
                    counters.escaped + counters.terminated + counters.leaked + counters.invalid,
                    counters.launched
                ),
            ));
        }
        incidents.push(IncidentTable {
            incident: *w,
            counters,
            albedo: r.albedo,
            albedo_stderr: r.albedo_stderr,
            albedo_by_bounce: r.albedo_by_bounce,
            brdf: Vec::new(),
            stderr: Vec::new(),
            rays: Vec::new(),
        });
    }
    Ok(JsonPart {
        version: raw.version,
        scene,
        surface: raw.surface,
        incidents,
    })
}

/// run.json's `scene` object as a validated [`Scene`]: it has the scene file's field names, so
/// it is written as TOML and read back through the scene parser (a seed above i64::MAX becomes
/// the decimal string the scene format takes).
fn scene_from_json(mut v: Value, path: &Path) -> Result<Scene> {
    if let Some(seed) = v.get("seed").and_then(Value::as_u64)
        && i64::try_from(seed).is_err()
    {
        v["seed"] = Value::String(seed.to_string());
    }
    if !v.is_object() {
        return Err(bad(path, "scene is not an object"));
    }
    let text = toml::to_string(&v)
        .map_err(|e| bad(path, format!("scene cannot be read as a scene: {e}")))?;
    Scene::from_toml_str(&text, &format!("{} (scene)", path.display()))
        .map_err(|e| bad(path, format!("scene is not a valid scene: {e}")))
}

/// Reads table.csv rows into the incident tables of `json`.
fn read_table_csv<R: BufRead>(r: R, path: &Path, json: &JsonPart) -> Result<Vec<IncidentTable>> {
    let scene = &json.scene;
    let b = Binning::new(scene.table.theta_bins, scene.table.phi_bins);
    let names = &scene.material.channels;
    let nc = names.len();
    let per_incident = b.len() * nc;
    let expected = per_incident * json.incidents.len();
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
        t.rays.reserve(b.len());
    }
    let mut lines = r.lines();
    let io = |e| Error::io("reading", path, e);
    match lines.next() {
        None => return Err(bad(path, "is empty (expected the header line)")),
        Some(h) => {
            let h = h.map_err(io)?;
            let h = h.strip_suffix('\r').unwrap_or(&h);
            if h != HEADER {
                return Err(bad(
                    path,
                    format!("line 1: wrong header {h:?}; expected {HEADER:?}"),
                ));
            }
        }
    }
    let mut row = 0usize;
    for (i, line) in lines.enumerate() {
        let lineno = i + 2;
        let line = line.map_err(io)?;
        let line = line.strip_suffix('\r').unwrap_or(&line);
        if line.is_empty() {
            continue;
        }
        if row >= expected {
            return Err(bad(
                path,
                format!("line {lineno}: more rows than expected; {}", need()),
            ));
        }
        let at = |msg: String| bad(path, format!("line {lineno}: {msg}"));
        let fields = split_csv(line).map_err(|m| at(m.into()))?;
        if fields.len() != 10 {
            return Err(at(format!(
                "{} fields, expected 10 ({HEADER})",
                fields.len()
            )));
        }
        let num = |k: usize| -> Result<f64> {
            let name = HEADER.split(',').nth(k).unwrap_or("?");
            let v: f64 = fields[k]
                .parse()
                .map_err(|_| at(format!("{name} = {:?} is not a number", fields[k])))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(at(format!("{name} = {} is not a finite number", fields[k])))
            }
        };
        let (k, rest) = (row / per_incident, row % per_incident);
        let (bin, c) = (rest / nc, rest % nc);
        let (ti, pi) = (bin / b.phi_bins, bin % b.phi_bins);
        let inc = tables[k].incident;
        let (t0, t1) = b.theta_edges(ti);
        let (p0, p1) = b.phi_edges(pi);
        let want = [
            inc.theta_i_deg,
            inc.phi_i_deg,
            t0.to_degrees(),
            t1.to_degrees(),
            p0.to_degrees(),
            p1.to_degrees(),
        ];
        for (j, w) in want.iter().enumerate() {
            let v = num(j)?;
            if (v - w).abs() > 1e-6 {
                return Err(at(format!(
                    "{} = {v} but row {} of {expected} should be incident ({}°, {}°), bin (theta {ti}, phi {pi}), channel {}: expected {w}",
                    HEADER.split(',').nth(j).unwrap_or("?"),
                    row + 1,
                    inc.theta_i_deg,
                    inc.phi_i_deg,
                    names[c],
                )));
            }
        }
        if fields[6] != names[c] {
            return Err(at(format!(
                "channel = {:?} but expected {:?} (channels {} in order)",
                fields[6],
                names[c],
                names.join(", ")
            )));
        }
        let brdf = num(7)?;
        let stderr = num(8)?;
        let rays: u64 = fields[9].parse().map_err(|_| {
            at(format!(
                "rays = {:?} is not a non-negative integer",
                fields[9]
            ))
        })?;
        let t = &mut tables[k];
        t.brdf.push(brdf);
        t.stderr.push(stderr);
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
    Ok(tables)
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
    use crate::io::{fixtures, write_run_dir};
    use std::fs;
    use std::path::PathBuf;

    fn written() -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        write_run_dir(&fixtures::report(), None, &out).unwrap();
        (tmp, out)
    }

    fn err(dir: &Path) -> String {
        read_run_dir(dir).unwrap_err().to_string()
    }

    #[test]
    fn a_written_run_reads_back_as_its_table() {
        let (_tmp, out) = written();
        let report = fixtures::report();
        let t = read_run_dir(&out).unwrap();
        assert_eq!(t, RunTable::from_report(&report));
    }

    #[test]
    fn a_large_seed_reads_back() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let mut report = fixtures::report();
        report.scene.seed = u64::MAX;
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
        assert!(e.contains("line 4: 9 fields, expected 10"), "{e}");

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
    fn quoted_fields_split() {
        assert_eq!(
            split_csv("a,\"b,c\",\"d\"\"e\"").unwrap(),
            ["a", "b,c", "d\"e"]
        );
        assert!(split_csv("a,\"b").is_err());
    }
}
