//! Writing a run directory: run.json, table.csv, table.exr and (when asked) surface.ply.
//!
//! [`write_run_dir`] is the entry point; each format lives in its own file and writes to any
//! [`std::io::Write`], so the formats can also be produced on their own (for example to stdout).
//! No output ever holds a non-finite number: a NaN or infinity anywhere in the report is an
//! [`Error::Encode`] and nothing is installed.

pub mod atomic;
pub mod csv;
mod digest;
pub mod exr;
pub mod heightmap;
pub mod json;
pub mod lookup;
pub mod merl;
pub mod npz;
pub mod ply;
pub mod read;
pub mod rgl;
pub mod shard;

use crate::mesh::Mesh;
use crate::report::{RunReport, RunTable};
use crate::{Error, Result};
use std::path::Path;

/// Writes the run directory `out` atomically: every file goes into a fresh temporary sibling
/// directory, is synced, and the directory is renamed into place.
///
/// An existing `out` is replaced only when it is empty or provably a previous run directory with
/// nothing else inside ([`atomic::check_replaceable`]); anything else is an
/// [`Error::OutputDir`] and is left untouched. The parent directory is created if needed. On any
/// error the temporary directory is removed, so nothing half-written is left behind and a
/// previous run stays as it was. To add more files (the comparison, the pictures) to the same
/// directory before it is installed, use [`atomic::Staging`] and [`write_run_files`].
///
/// Files: `run.json`, `table.csv`, `table.exr`, and `surface.ply` when `mesh` is given.
pub fn write_run_dir(report: &RunReport, mesh: Option<&Mesh>, out: &Path) -> Result<()> {
    let stage = atomic::Staging::create(out, atomic::DirKind::Run, false)?;
    write_run_files(report, mesh, &stage, "")?;
    stage.commit()
}

/// Writes the files of a run directory into `stage`, at its subdirectory `sub` ("" for the
/// staged directory itself; a subdirectory also gets its run marker). run.json records
/// table.csv's SHA-256 as `table_csv_sha256`.
pub fn write_run_files(
    report: &RunReport,
    mesh: Option<&Mesh>,
    stage: &atomic::Staging,
    sub: &str,
) -> Result<()> {
    write_table_files(&RunTable::from_report(report), mesh, stage, sub)
}

/// [`write_run_files`] of a table: a fresh run's ([`RunTable::from_report`]) or one read back
/// from a run directory (`read::read_run_dir`), which is written again byte for byte.
pub fn write_table_files(
    table: &RunTable,
    mesh: Option<&Mesh>,
    stage: &atomic::Staging,
    sub: &str,
) -> Result<()> {
    let at = |f: &str| {
        if sub.is_empty() {
            f.to_string()
        } else {
            format!("{sub}/{f}")
        }
    };
    // table.csv first: run.json records its digest.
    let mut table_csv_sha256 = String::new();
    stage.write_file(&at("table.csv"), |w| {
        let mut h = digest::HashingWriter::new(w);
        csv::write_table(table, &mut h)?;
        table_csv_sha256 = h.finish();
        Ok(())
    })?;
    stage.write_file(&at("run.json"), |w| {
        json::write_table_json(table, Some(&table_csv_sha256), w)
    })?;
    if table.scene.table.orders {
        stage.write_file(&at("orders.csv"), |w| csv::write_orders(table, w))?;
    }
    stage.write_file(&at("table.exr"), |w| exr::write_table(table, w))?;
    if let Some(mesh) = mesh {
        stage.write_file(&at("surface.ply"), |w| ply::write_surface_ply(mesh, w))?;
    }
    if !sub.is_empty() {
        stage.write_marker(sub, atomic::DirKind::Run)?;
    }
    Ok(())
}

/// `x` if it is finite, else an [`Error::Encode`] for output `what` naming the value.
pub(crate) fn finite(x: f64, what: &str, name: impl FnOnce() -> String) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::Encode {
            what: what.into(),
            message: format!("{} is {x}, not a finite number", name()),
        })
    }
}

/// Checks that every tally (the orders' too) has one weight per channel name of the scene's
/// material.
pub(crate) fn check_channels(table: &RunTable, what: &str) -> Result<()> {
    let names = table.scene.material.channels.len();
    let bins = table.binning.len();
    for r in table.incidents.iter().chain(table.orders.iter().flatten()) {
        if r.channels() != names || r.brdf.len() != bins * names || r.rays.len() != bins {
            return Err(Error::Encode {
                what: what.into(),
                message: format!(
                    "the table for theta_i = {}°, phi_i = {}° has {} channels but the material names {names}",
                    r.incident.theta_i_deg,
                    r.incident.phi_i_deg,
                    r.channels()
                ),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::io::names;
    use std::fs;
    use std::path::PathBuf;

    fn setup() -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        (tmp, out)
    }

    #[test]
    fn writes_every_file_and_the_mesh_only_when_given() {
        let (tmp, out) = setup();
        let report = crate::fixtures::io::report();
        write_run_dir(
            &report,
            Some(&crate::fixtures::io::one_vertex_torus()),
            &out,
        )
        .unwrap();
        assert_eq!(
            names(&out),
            [
                atomic::MARKER,
                "run.json",
                "surface.ply",
                "table.csv",
                "table.exr"
            ]
        );
        write_run_dir(&report, None, &out).unwrap();
        assert_eq!(
            names(&out),
            [atomic::MARKER, "run.json", "table.csv", "table.exr"]
        );
        assert_eq!(names(tmp.path()), ["run"]);
    }

    #[test]
    fn creates_a_missing_parent() {
        let (tmp, _) = setup();
        let out = tmp.path().join("a").join("b").join("run");
        write_run_dir(&crate::fixtures::io::report(), None, &out).unwrap();
        assert!(out.join("run.json").is_file());
    }

    #[test]
    fn replaces_a_previous_run_directory_and_an_empty_one() {
        let (tmp, out) = setup();
        fs::create_dir(&out).unwrap();
        write_run_dir(&crate::fixtures::io::report(), None, &out).unwrap();
        // A file the older run wrote and the new one does not is gone with it.
        fs::write(out.join("lobes.png"), "from an older run").unwrap();
        let mut report = crate::fixtures::io::report();
        report.scene.seed = 7;
        write_run_dir(&report, None, &out).unwrap();
        assert_eq!(
            names(&out),
            [atomic::MARKER, "run.json", "table.csv", "table.exr"]
        );
        assert!(
            fs::read_to_string(out.join("run.json"))
                .unwrap()
                .contains("\"seed\": 7")
        );
        assert_eq!(names(tmp.path()), ["run"]);
    }

    #[test]
    fn refuses_a_foreign_directory_and_leaves_it_untouched() {
        let (tmp, out) = setup();
        fs::create_dir(&out).unwrap();
        fs::write(out.join("thesis.tex"), "precious").unwrap();
        let err = write_run_dir(&crate::fixtures::io::report(), None, &out).unwrap_err();
        assert!(
            matches!(&err, Error::OutputDir { path, .. } if path == &out),
            "{err}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("not a directory microsurf wrote") && msg.contains("will not be replaced"),
            "{msg}"
        );
        assert_eq!(names(&out), ["thesis.tex"]);
        assert_eq!(
            fs::read_to_string(out.join("thesis.tex")).unwrap(),
            "precious"
        );
        assert_eq!(names(tmp.path()), ["run"]);
    }

    #[test]
    fn refuses_a_plain_file() {
        let (tmp, out) = setup();
        fs::write(&out, "not a directory").unwrap();
        assert!(matches!(
            write_run_dir(&crate::fixtures::io::report(), None, &out),
            Err(Error::OutputDir { .. })
        ));
        assert_eq!(fs::read_to_string(&out).unwrap(), "not a directory");
        assert_eq!(names(tmp.path()), ["run"]);
    }

    #[test]
    fn a_failed_write_leaves_no_temporary_directory() {
        let (tmp, out) = setup();
        let mut report = crate::fixtures::io::report();
        report.timing.trace_s = f64::NAN;
        let err = write_run_dir(&report, None, &out).unwrap_err();
        assert!(matches!(err, Error::Encode { .. }), "{err}");
        assert!(names(tmp.path()).is_empty(), "{:?}", names(tmp.path()));
    }

    #[test]
    fn a_failure_after_some_files_keeps_the_previous_run() {
        let (tmp, out) = setup();
        write_run_dir(&crate::fixtures::io::report(), None, &out).unwrap();
        let before = fs::read(out.join("run.json")).unwrap();
        // run.json is fine (albedo sums are separate) but the table has a NaN bin.
        let mut report = crate::fixtures::io::report();
        report.scene.seed = 9;
        report.incidents[1].tally.sum_w[5] = f64::NAN;
        let err = write_run_dir(&report, None, &out).unwrap_err();
        assert!(
            matches!(&err, Error::Encode { what, .. } if what == "table.csv"),
            "{err}"
        );
        assert_eq!(fs::read(out.join("run.json")).unwrap(), before);
        assert_eq!(names(tmp.path()), ["run"]);
    }
}
