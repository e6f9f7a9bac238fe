//! table.exr: the table as images, one layer per incident direction.
//!
//! A layer is named `theta_i={θi}_phi_i={φi}` (degrees as printed by `{}`, with the decimal
//! point written `p`, since OpenEXR tools split names at dots: θi = 22.5° is
//! `theta_i=22p5_phi_i=0`), is `phi_bins` wide and `theta_bins` high (row = θo bin, column =
//! φo bin, so pixel index = bin index), and holds f32 channels `brdf.<channel>` and
//! `stderr.<channel>` (1/sr) and a u32 channel `rays`: the values of table.csv's `brdf`,
//! `stderr` and `rays` (its ray-only `stderr_ray` is in table.csv alone). Channels named `r`,
//! `g` and `b` are written `R`, `G` and `B` (unless the scene also has a channel of that
//! upper-case name), the names OpenEXR viewers read as colour, so `brdf` of an RGB scene shows
//! as an RGB image.
//! Compression is ZIP (lossless).
//!
//! Names: the file is written without OpenEXR's long-names flag (the exr crate never sets it
//! for channel names), so every channel name must be at most [`MAX_NAME_BYTES`] = 31 bytes;
//! the scene limits channel names to `31 − ".stderr".len()` = 24 bytes
//! ([`crate::scene::MAX_CHANNEL_NAME_BYTES`]), and this writer checks again.
//!
//! Cost: the exr crate's parallel compressor clones the whole header list (one header per
//! layer) for every block it compresses, so parallel writing costs O(blocks × layers): with one
//! block per layer that is quadratic in the number of incident directions (measured: 5 000
//! directions of a 2 × 4 table took 18.5 s, 10 000 about 115 s). Above
//! [`PARALLEL_MAX_LAYERS`] layers the blocks are compressed on this thread instead, which is
//! linear (5 000 directions: 0.06 s).

use super::{check_channels, finite};
use crate::report::{IncidentTable, RunReport, RunTable};
use crate::{Error, Result};
use ::exr::prelude::*;
use std::io::{Seek, Write};

const WHAT: &str = "table.exr";

/// Longest channel name an EXR file without the long-names flag may hold, in bytes.
pub const MAX_NAME_BYTES: usize = 31;

/// Most layers written with the exr crate's parallel block compressor (see the module doc):
/// at 16 layers its per-block header clones cost at most 16 header copies per block, while a
/// few large layers (a fine table, few directions) still compress on every core.
pub const PARALLEL_MAX_LAYERS: usize = 16;

/// The layer name of an incident direction: no dots (`p` for the decimal point).
pub fn layer_name(theta_i_deg: f64, phi_i_deg: f64) -> String {
    format!("theta_i={theta_i_deg}_phi_i={phi_i_deg}").replace('.', "p")
}

/// The EXR name of channel `name` among `all`: `R`, `G`, `B` for `r`, `g`, `b` (the names
/// viewers read as colour) unless `all` also holds that upper-case name; otherwise `name`.
fn colour_name<'a>(name: &'a str, all: &[String]) -> &'a str {
    let upper = match name {
        "r" => "R",
        "g" => "G",
        "b" => "B",
        _ => return name,
    };
    if all.iter().any(|c| c == upper) {
        name
    } else {
        upper
    }
}

/// Writes the table.exr of a fresh run to `w`.
pub fn write_table_exr<W: Write + Seek>(report: &RunReport, w: &mut W) -> Result<()> {
    write_table(&RunTable::from_report(report), w)
}

/// Writes table.exr of `table` to `w`.
pub fn write_table<W: Write + Seek>(table: &RunTable, w: &mut W) -> Result<()> {
    check_channels(table, WHAT)?;
    if table.incidents.is_empty() {
        return Err(encode(
            "a table needs at least one incident direction".into(),
        ));
    };
    let layers = table
        .incidents
        .iter()
        .map(|r| layer(table, r))
        .collect::<Result<Vec<_>>>()?;
    let b = table.binning;
    let attributes =
        ImageAttributes::new(IntegerBounds::from_dimensions((b.phi_bins, b.theta_bins)));
    let parallel = layers.len() <= PARALLEL_MAX_LAYERS;
    let image = Image::from_layers(attributes, layers);
    let writer = image.write();
    let writer = if parallel {
        writer
    } else {
        writer.non_parallel()
    };
    writer.to_buffered(&mut *w).map_err(|e| match e {
        ::exr::error::Error::Io(e) => Error::io("writing", WHAT, e),
        other => encode(other.to_string()),
    })
}

fn layer(table: &RunTable, r: &IncidentTable) -> Result<Layer<AnyChannels<FlatSamples>>> {
    let b = table.binning;
    let nc = r.channels();
    let (theta_i, phi_i) = (r.incident.theta_i_deg, r.incident.phi_i_deg);
    finite(theta_i, WHAT, || "theta_i_deg".into())?;
    finite(phi_i, WHAT, || "phi_i_deg".into())?;
    let at = |c: &str, bin: usize| {
        format!("bin {bin} of channel {c} at theta_i = {theta_i}°, phi_i = {phi_i}°")
    };
    let mut channels = Vec::with_capacity(2 * nc + 1);
    for (c, name) in table.scene.material.channels.iter().enumerate() {
        let brdf = (0..b.len())
            .map(|bin| {
                single(r.brdf[bin * nc + c], || {
                    format!("brdf of {}", at(name, bin))
                })
            })
            .collect::<Result<Vec<f32>>>()?;
        let stderr = (0..b.len())
            .map(|bin| {
                single(r.stderr[bin * nc + c], || {
                    format!("stderr of {}", at(name, bin))
                })
            })
            .collect::<Result<Vec<f32>>>()?;
        let shown = colour_name(name, &table.scene.material.channels);
        channels.push(AnyChannel::new(
            channel_name(&format!("brdf.{shown}"))?,
            FlatSamples::F32(brdf),
        ));
        channels.push(AnyChannel::new(
            channel_name(&format!("stderr.{shown}"))?,
            FlatSamples::F32(stderr),
        ));
    }
    let rays = r
        .rays
        .iter()
        .map(|&n| {
            u32::try_from(n)
                .map_err(|_| encode(format!("{n} rays in one bin do not fit a u32 channel")))
        })
        .collect::<Result<Vec<u32>>>()?;
    channels.push(AnyChannel::new(
        channel_name("rays")?,
        FlatSamples::U32(rays),
    ));

    let mut attributes = LayerAttributes::named(text(&layer_name(theta_i, phi_i))?);
    attributes.software_name = Text::new_or_none(format!("microsurf {}", table.version));
    Ok(Layer::new(
        (b.phi_bins, b.theta_bins),
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    ))
}

/// `x` as a finite f32.
fn single(x: f64, name: impl Fn() -> String) -> Result<f32> {
    let x = finite(x, WHAT, &name)?;
    let y = x as f32;
    if y.is_finite() {
        Ok(y)
    } else {
        Err(encode(format!(
            "{} is {x}, beyond the range of f32",
            name()
        )))
    }
}

/// An EXR channel name: at most [`MAX_NAME_BYTES`] bytes (the file has no long-names flag).
fn channel_name(s: &str) -> Result<Text> {
    if s.len() > MAX_NAME_BYTES {
        let shown: String = s.chars().take(40).collect();
        return Err(encode(format!(
            "the channel name {shown:?}{} is {} bytes; EXR channel names hold at most \
             {MAX_NAME_BYTES} bytes",
            if shown.len() < s.len() { "…" } else { "" },
            s.len()
        )));
    }
    text(s)
}

/// An EXR text attribute (Latin-1 only).
fn text(s: &str) -> Result<Text> {
    Text::new_or_none(s)
        .ok_or_else(|| encode(format!("the name {s:?} has characters EXR cannot store")))
}

fn encode(message: String) -> Error {
    Error::Encode {
        what: WHAT.into(),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn read_back(report: &RunReport) -> Image<Layers<AnyChannels<FlatSamples>>> {
        let mut buf = Cursor::new(Vec::new());
        write_table_exr(report, &mut buf).unwrap();
        buf.set_position(0);
        read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_buffered(buf)
            .unwrap()
    }

    #[test]
    fn layers_and_channels_are_named_and_sized_as_the_table() {
        let image = read_back(&crate::fixtures::io::report());
        let names: Vec<String> = image
            .layer_data
            .iter()
            .map(|l| l.attributes.layer_name.as_ref().unwrap().to_string())
            .collect();
        assert_eq!(names, ["theta_i=30_phi_i=0", "theta_i=60_phi_i=90"]);
        for l in &image.layer_data {
            assert_eq!(l.size, Vec2(4, 2), "width = phi bins, height = theta bins");
            let channels: Vec<String> = l
                .channel_data
                .list
                .iter()
                .map(|c| c.name.to_string())
                .collect();
            assert_eq!(
                channels,
                ["brdf.G", "brdf.R", "rays", "stderr.G", "stderr.R"]
            );
        }
    }

    #[test]
    fn names_have_no_dots_in_layers_and_colour_channels_are_r_g_b() {
        let mut report = crate::fixtures::io::report();
        report.incidents[0].incident.theta_i_deg = 22.5;
        let names = |image: &Image<Layers<AnyChannels<FlatSamples>>>| -> Vec<Vec<String>> {
            image
                .layer_data
                .iter()
                .map(|l| {
                    let mut v = vec![l.attributes.layer_name.as_ref().unwrap().to_string()];
                    v.extend(l.channel_data.list.iter().map(|c| c.name.to_string()));
                    v
                })
                .collect()
        };
        let image = read_back(&report);
        assert_eq!(
            names(&image)[0],
            [
                "theta_i=22p5_phi_i=0",
                "brdf.G",
                "brdf.R",
                "rays",
                "stderr.G",
                "stderr.R"
            ]
        );
        // A scene with both "r" and "R" keeps the lower-case name as given.
        report.scene.material.channels = vec!["r".into(), "R".into()];
        let image = read_back(&report);
        assert_eq!(
            names(&image)[0][1..],
            ["brdf.R", "brdf.r", "rays", "stderr.R", "stderr.r"]
        );
    }

    #[test]
    fn pixels_hold_the_bin_values() {
        let report = crate::fixtures::io::report();
        let image = read_back(&report);
        let layer = &image.layer_data[1];
        let t = &report.incidents[1].tally;
        let channel = |name: &str| {
            &layer
                .channel_data
                .list
                .iter()
                .find(|c| c.name.to_string() == name)
                .unwrap()
                .sample_data
        };
        // Bin 6 is θo row 1, φo column 2: pixel (x = 2, y = 1) at index 1 × 4 + 2.
        let FlatSamples::F32(brdf) = channel("brdf.R") else {
            panic!("brdf.R is not f32")
        };
        assert!(t.brdf(6, 0) > 0.0);
        assert_eq!(brdf[6], t.brdf(6, 0) as f32);
        let FlatSamples::F32(stderr) = channel("stderr.G") else {
            panic!("stderr.G is not f32")
        };
        assert_eq!(stderr[6], t.brdf_stderr(6, 1) as f32);
        let FlatSamples::U32(rays) = channel("rays") else {
            panic!("rays is not u32")
        };
        let expected: Vec<u32> = t.rays.iter().map(|&n| n as u32).collect();
        assert_eq!(rays, &expected);
    }

    #[test]
    fn non_finite_values_and_empty_tables_are_refused() {
        let mut report = crate::fixtures::io::report();
        report.incidents[0].tally.sum_w[0] = f64::NAN;
        let err = write_table_exr(&report, &mut Cursor::new(Vec::new())).unwrap_err();
        assert!(
            matches!(&err, Error::Encode { what, .. } if what == WHAT),
            "{err}"
        );
        report.incidents.clear();
        assert!(write_table_exr(&report, &mut Cursor::new(Vec::new())).is_err());
    }
}
