//! The table as a NumPy `.npz` archive (`microsurf export RUN_DIR --format npz`), loadable with
//! `numpy.load` alone (no pickles):
//!
//! | array | dtype | shape | meaning |
//! |---|---|---|---|
//! | `brdf` | float64 | \[incident, θo, φo, channel\] | BRDF, 1/sr (table.csv's `brdf`) |
//! | `stderr` | float64 | \[incident, θo, φo, channel\] | its standard error (`stderr`) |
//! | `stderr_ray` | float64 | \[incident, θo, φo, channel\] | the ray-only error (`stderr_ray`) |
//! | `rays` | uint64 | \[incident, θo, φo\] | paths that left through each bin (shared by the channels) |
//! | `albedo`, `albedo_stderr` | float64 | \[incident, channel\] | directional albedo and its error |
//! | `theta_o_edges_deg` | float64 | \[θo + 1\] | θo bin edges, 0 to 90 (exactly 90·k/n) |
//! | `phi_o_edges_deg` | float64 | \[φo + 1\] | φo bin edges, 0 to 360 |
//! | `theta_i_deg`, `phi_i_deg` | float64 | \[incident\] | the incident directions |
//! | `channels` | unicode | \[channel\] | channel names, in the table's order |
//! | `scene_json` | unicode | \[\] | the resolved scene, as run.json's `scene` |
//!
//! The values are the table's f64 values, so they equal table.csv's (which writes shortest
//! round-trip numbers) exactly; the edges are exact where table.csv rounds them to a
//! nanodegree. The arrays are stored uncompressed, each a `.npy` file (format 1.0) written by
//! the npyz crate, in a zip archive written by the zip crate.

use crate::report::RunTable;
use crate::{Error, Result};
use npyz::{AutoSerialize, WriterBuilder};
use std::io::{Seek, Write};

const WHAT: &str = "the .npz export";

fn enc(e: impl std::fmt::Display) -> Error {
    Error::Encode {
        what: WHAT.into(),
        message: e.to_string(),
    }
}

/// Writes `table` as an .npz archive to `w`.
pub fn write_npz<W: Write + Seek>(table: &RunTable, w: W) -> Result<()> {
    super::check_channels(table, WHAT)?;
    let b = table.binning;
    let ni = table.incidents.len() as u64;
    let (nt, np) = (b.theta_bins as u64, b.phi_bins as u64);
    let nc = table.scene.material.channels.len() as u64;
    let mut zip = zip::ZipWriter::new(w);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(true);
    let cat = |f: &dyn Fn(&crate::report::IncidentTable) -> &[f64]| -> Vec<f64> {
        table
            .incidents
            .iter()
            .flat_map(|i| f(i).iter().copied())
            .collect()
    };
    let f64s: Vec<(&str, Vec<u64>, Vec<f64>)> = vec![
        ("brdf", vec![ni, nt, np, nc], cat(&|i| &i.brdf)),
        ("stderr", vec![ni, nt, np, nc], cat(&|i| &i.stderr)),
        ("stderr_ray", vec![ni, nt, np, nc], cat(&|i| &i.stderr_ray)),
        ("albedo", vec![ni, nc], cat(&|i| &i.albedo)),
        ("albedo_stderr", vec![ni, nc], cat(&|i| &i.albedo_stderr)),
        (
            "theta_o_edges_deg",
            vec![nt + 1],
            (0..=nt).map(|k| 90.0 * k as f64 / nt as f64).collect(),
        ),
        (
            "phi_o_edges_deg",
            vec![np + 1],
            (0..=np).map(|k| 360.0 * k as f64 / np as f64).collect(),
        ),
        (
            "theta_i_deg",
            vec![ni],
            table
                .incidents
                .iter()
                .map(|i| i.incident.theta_i_deg)
                .collect(),
        ),
        (
            "phi_i_deg",
            vec![ni],
            table
                .incidents
                .iter()
                .map(|i| i.incident.phi_i_deg)
                .collect(),
        ),
    ];
    for (name, shape, data) in f64s {
        add_array(&mut zip, opts, name, &shape, f64::default_dtype(), data)?;
    }
    let rays: Vec<u64> = table
        .incidents
        .iter()
        .flat_map(|i| i.rays.iter().copied())
        .collect();
    add_array(
        &mut zip,
        opts,
        "rays",
        &[ni, nt, np],
        u64::default_dtype(),
        rays,
    )?;
    let scene_json = serde_json::to_string(&table.scene).map_err(enc)?;
    let strings: [(&str, Vec<u64>, Vec<String>); 2] = [
        ("channels", vec![nc], table.scene.material.channels.clone()),
        ("scene_json", vec![], vec![scene_json]),
    ];
    for (name, shape, data) in strings {
        let width = data
            .iter()
            .map(|s| s.chars().count())
            .max()
            .unwrap_or(0)
            .max(1);
        let dtype: npyz::TypeStr = format!("<U{width}").parse().map_err(enc)?;
        add_array(
            &mut zip,
            opts,
            name,
            &shape,
            npyz::DType::Plain(dtype),
            data,
        )?;
    }
    zip.finish().map_err(enc)?;
    Ok(())
}

/// Adds `NAME.npy` to the archive: `data` in C order with `shape` and `dtype`.
fn add_array<W: Write + Seek, T: npyz::Serialize>(
    zip: &mut zip::ZipWriter<W>,
    opts: zip::write::SimpleFileOptions,
    name: &str,
    shape: &[u64],
    dtype: npyz::DType,
    data: Vec<T>,
) -> Result<()> {
    zip.start_file(format!("{name}.npy"), opts).map_err(enc)?;
    let mut a = npyz::WriteOptions::<T>::new()
        .dtype(dtype)
        .shape(shape)
        .writer(&mut *zip)
        .begin_nd()
        .map_err(enc)?;
    a.extend(data).map_err(enc)?;
    a.finish().map_err(enc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arrays_hold_the_table_in_order() {
        let table = RunTable::from_report(&crate::fixtures::io::report());
        let mut buf = std::io::Cursor::new(Vec::new());
        write_npz(&table, &mut buf).unwrap();
        let bytes = buf.into_inner();
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        let mut names: Vec<String> = z.file_names().map(|n| n.unwrap().into_owned()).collect();
        names.sort();
        assert_eq!(
            names,
            [
                "albedo.npy",
                "albedo_stderr.npy",
                "brdf.npy",
                "channels.npy",
                "phi_i_deg.npy",
                "phi_o_edges_deg.npy",
                "rays.npy",
                "scene_json.npy",
                "stderr.npy",
                "stderr_ray.npy",
                "theta_i_deg.npy",
                "theta_o_edges_deg.npy"
            ]
        );
        let read = |z: &mut zip::ZipArchive<_>, name: &str| -> Vec<u8> {
            let mut v = Vec::new();
            std::io::Read::read_to_end(&mut z.by_name(name).unwrap(), &mut v).unwrap();
            v
        };
        let brdf = npyz::NpyFile::new(std::io::Cursor::new(read(&mut z, "brdf.npy"))).unwrap();
        let b = table.binning;
        let nc = table.scene.material.channels.len() as u64;
        assert_eq!(
            brdf.shape(),
            [
                table.incidents.len() as u64,
                b.theta_bins as u64,
                b.phi_bins as u64,
                nc
            ]
        );
        let v: Vec<f64> = brdf.into_vec().unwrap();
        // The last incident direction, bin (θ row 1, φ column 3), channel 0, in C order.
        let (i, ti, pi) = (table.incidents.len() - 1, 1, 3);
        let flat = ((i * b.theta_bins + ti) * b.phi_bins + pi) * nc as usize;
        assert_eq!(
            v[flat].to_bits(),
            table.incidents[i].brdf(ti * b.phi_bins + pi, 0).to_bits()
        );
        let rays = npyz::NpyFile::new(std::io::Cursor::new(read(&mut z, "rays.npy"))).unwrap();
        let r: Vec<u64> = rays.into_vec().unwrap();
        assert_eq!(
            r.iter().sum::<u64>(),
            table
                .incidents
                .iter()
                .map(|i| i.counters.escaped)
                .sum::<u64>()
        );
        let ch = npyz::NpyFile::new(std::io::Cursor::new(read(&mut z, "channels.npy"))).unwrap();
        let names: Vec<String> = ch.into_vec().unwrap();
        assert_eq!(names, table.scene.material.channels);
        let sj = npyz::NpyFile::new(std::io::Cursor::new(read(&mut z, "scene_json.npy"))).unwrap();
        assert!(sj.shape().is_empty());
        let s: Vec<String> = sj.into_vec().unwrap();
        let back =
            crate::Scene::from_json_value(serde_json::from_str(&s[0]).unwrap(), "npz").unwrap();
        assert_eq!(back, table.scene);
    }
}
