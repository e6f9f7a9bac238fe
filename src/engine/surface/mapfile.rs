//! Measured surface heightmaps (profilometer and AFM scans): readers for five file formats and
//! writers for two.
//!
//! [`read_heightmap`] picks the reader from the file name's extension ([`MapFormat::from_path`])
//! and returns the pixels as stored ([`RawHeightmap`]): row-major, NaN for a missing pixel, in
//! the file's own units, with the factor to metres and the pixel pitch where the file carries
//! them. What to do with NaN pixels, which units to assume where the file names none, and how
//! to turn the grid into a surface are the caller's decisions.
//!
//! | extension | format | values | pitch | z units |
//! |---|---|---|---|---|
//! | `.gsf` | Gwyddion Simple Field 1.0 | little-endian float32 | `XReal/XRes`, `YReal/YRes` | `ZUnits` |
//! | `.npy` | NumPy array, 2-D, `<f4` `<f8` `>f4` `>f8`, C or Fortran order | as stored | none | none |
//! | `.exr` | OpenEXR, first layer, exactly one f16 or f32 channel | as stored | none | none |
//! | `.png` | 16-bit grayscale PNG | the raw integers 0 to 65535 | none | none |
//! | `.txt` `.asc` `.dat` | plain-text grid (Gwyddion's ASCII export) | as written | none | none |
//!
//! Every problem with a file's content is an [`Error::Heightmap`] that says what is wrong and
//! where (the header key, the byte offset, the line and column, the pixel); an operating-system
//! error reading the file is an [`Error::Io`]. A heightmap has at least 2 × 2 and at most
//! [`MAX_PIXELS`] = 2^28 pixels. A NaN pixel is returned as NaN; an infinite one is an error
//! naming the first such pixel.
//!
//! The readers never panic, whatever the bytes: a size a header declares is multiplied out with
//! checked arithmetic and compared with the bytes that actually follow before anything of that
//! size is allocated. The compressed formats (EXR, PNG) cannot be checked exactly, so their
//! declared pixels may take at most [`MAX_EXPANSION`] decoded bytes per byte of the file
//! (lossless compression of a real scan comes nowhere near that), and their decoders run behind
//! [`std::panic::catch_unwind`] so that a fault in a decoder is an error too.
//!
//! **Gwyddion Simple Field.** The file starts with the line `Gwyddion Simple Field 1.0` and a
//! line feed, then header lines `Key = Value` (whitespace around the key, the `=` and the value
//! is ignored; blank lines and unknown keys are ignored; a known key given twice is an error),
//! then 1 to 4 NUL bytes that end the header and pad it to a multiple of 4 bytes, then
//! `XRes × YRes` little-endian IEEE float32 values, row by row, first row first, and nothing
//! after them. `XRes` and `YRes` are required; `XReal` and `YReal` (the physical width and
//! height, in `XYUnits`) are optional, and the pixel pitch is reported only when both are
//! given. `XYUnits` and `ZUnits` default to `m` and must be one of the length units m, mm, um
//! (µm, μm), nm, pm and Å (Angstrom). `A` alone is refused: in Gwyddion's SI units it is the
//! ampere, the unit of an STM current channel, and reading it as ångströms would turn a
//! current map into heights.

use crate::{Error, Result};
use std::fmt::Write as _;
use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// The fewest pixels a heightmap may have along each side.
pub const MIN_SIDE: usize = 2;

/// The most pixels a heightmap may have: 2^28 (a 16384 × 16384 scan).
pub const MAX_PIXELS: usize = 1 << 28;

/// The magic line a Gwyddion Simple Field file starts with.
pub const GSF_MAGIC: &str = "Gwyddion Simple Field 1.0\n";

/// How far into a .gsf file the NUL that ends its header is looked for.
pub const GSF_HEADER_MAX_BYTES: usize = 64 * 1024;

/// The most decoded sample bytes an EXR or PNG file may declare per byte of the file (deflate,
/// the strongest lossless coder either uses, expands at most about 1032 times).
pub const MAX_EXPANSION: u64 = 4096;

/// Decoded bytes an EXR or PNG file may declare on top of [`MAX_EXPANSION`] × its length.
const EXPANSION_SLACK: u64 = 1 << 20;

const NPY_MAGIC: &[u8] = b"\x93NUMPY";
const EXR_MAGIC: &[u8] = &[0x76, 0x2f, 0x31, 0x01];
const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// What a .npy file must hold, for messages.
const NPY_ACCEPTED: &str =
    "a heightmap .npy must hold a 2-D float32 or float64 array ('<f4', '<f8', '>f4' or '>f8')";

/// The length units a .gsf header may name, for messages.
const GSF_UNITS: &str = "m, mm, um (or µm), nm, pm, Å (or Angstrom)";

/// Which reader a file goes to, from its extension (case-insensitive): `.gsf`, `.npy`, `.exr`,
/// `.png`, and `.txt`, `.asc` or `.dat` for the plain-text grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MapFormat {
    /// Gwyddion Simple Field (`.gsf`).
    Gsf,
    /// NumPy array (`.npy`).
    Npy,
    /// OpenEXR image (`.exr`).
    Exr,
    /// 16-bit grayscale PNG (`.png`).
    Png,
    /// Plain-text grid (`.txt`, `.asc`, `.dat`).
    Text,
}

impl MapFormat {
    /// The format of `path`, from its extension; any other extension, or none, is an
    /// [`Error::Heightmap`] listing the extensions read.
    pub fn from_path(path: &Path) -> Result<Self> {
        const KNOWN: &str = ".gsf, .npy, .exr, .png, .txt, .asc or .dat";
        let Some(ext) = path.extension() else {
            return Err(bad(
                path,
                format!("the file name has no extension; a heightmap file name ends in {KNOWN}"),
            ));
        };
        match ext.to_string_lossy().to_ascii_lowercase().as_str() {
            "gsf" => Ok(MapFormat::Gsf),
            "npy" => Ok(MapFormat::Npy),
            "exr" => Ok(MapFormat::Exr),
            "png" => Ok(MapFormat::Png),
            "txt" | "asc" | "dat" => Ok(MapFormat::Text),
            _ => Err(bad(
                path,
                format!(
                    "unknown heightmap extension \".{}\"; a heightmap file name ends in {KNOWN}",
                    ext.to_string_lossy()
                ),
            )),
        }
    }

    /// The format's name as serialized: `gsf`, `npy`, `exr`, `png` or `text`.
    pub fn name(&self) -> &'static str {
        match self {
            MapFormat::Gsf => "gsf",
            MapFormat::Npy => "npy",
            MapFormat::Exr => "exr",
            MapFormat::Png => "png",
            MapFormat::Text => "text",
        }
    }
}

/// A heightmap as read: row-major, `ny` rows of `nx` columns.
#[derive(Debug, Clone, PartialEq)]
pub struct RawHeightmap {
    /// The format it was read from.
    pub format: MapFormat,
    /// Columns (pixels along x).
    pub nx: usize,
    /// Rows (pixels along y).
    pub ny: usize,
    /// `z[j * nx + i]` is the pixel at column i, row j; NaN marks a missing pixel.
    pub z: Vec<f64>,
    /// (dx, dy) pixel pitch in metres, when the file carries it (only .gsf with both `XReal`
    /// and `YReal`: `XReal/XRes` and `YReal/YRes`, converted from `XYUnits`).
    pub pixel_size_m: Option<(f64, f64)>,
    /// Factor turning stored values into metres, when the file says (.gsf: from `ZUnits`,
    /// default `m` → 1).
    pub z_to_m: Option<f64>,
}

/// Reads the heightmap file `path` with the reader its extension names
/// ([`MapFormat::from_path`]).
pub fn read_heightmap(path: &Path) -> Result<RawHeightmap> {
    MapFormat::from_path(path)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io("reading", path, e))?;
    parse_bytes(path, &bytes)
}

/// Parses `bytes`, the content of `path`, with the reader the path's extension names.
pub fn parse_bytes(path: &Path, bytes: &[u8]) -> Result<RawHeightmap> {
    match MapFormat::from_path(path)? {
        MapFormat::Gsf => parse_gsf(path, bytes),
        MapFormat::Npy => parse_npy(path, bytes),
        MapFormat::Exr => parse_exr(path, bytes),
        MapFormat::Png => parse_png16(path, bytes),
        MapFormat::Text => parse_text(path, bytes),
    }
}

// ---------------------------------------------------------------------------------------------
// Shared checks

/// Fails unless exactly `need` data bytes follow the header (`have` do): "truncated" when
/// fewer, "trailing bytes" when more, each with what the header `declares`.
fn check_data_len(
    path: &Path,
    have: usize,
    need: usize,
    declares: impl Fn() -> String,
) -> Result<()> {
    if have < need {
        return Err(bad(
            path,
            format!("truncated: {} but {have} bytes follow it", declares()),
        ));
    }
    if have > need {
        return Err(bad(
            path,
            format!(
                "{} trailing bytes after the data: {} and {have} bytes follow it",
                have - need,
                declares()
            ),
        ));
    }
    Ok(())
}

/// An [`Error::Heightmap`] for `path`.
fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::Heightmap {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The number of pixels of an `nx` × `ny` map, or an error starting with `what()` when a side
/// is below [`MIN_SIDE`] or the count above [`MAX_PIXELS`].
fn check_dims(path: &Path, nx: usize, ny: usize, what: impl Fn() -> String) -> Result<usize> {
    if nx < MIN_SIDE || ny < MIN_SIDE {
        return Err(bad(
            path,
            format!(
                "{}: a heightmap needs at least {MIN_SIDE} × {MIN_SIDE} pixels",
                what()
            ),
        ));
    }
    match nx.checked_mul(ny) {
        Some(n) if n <= MAX_PIXELS => Ok(n),
        _ => Err(bad(
            path,
            format!(
                "{}: {nx} × {ny} = {} pixels is more than the {MAX_PIXELS} (2^28) a heightmap may have",
                what(),
                nx as u128 * ny as u128
            ),
        )),
    }
}

/// An error naming the first infinite pixel of `z` (row-major, `nx` columns), if any.
fn check_finite(path: &Path, nx: usize, z: &[f64]) -> Result<()> {
    match z.iter().enumerate().find(|(_, v)| v.is_infinite()) {
        None => Ok(()),
        Some((k, v)) => Err(bad(
            path,
            format!(
                "pixel ({}, {}) (column, row) is {v}: heights must be finite (NaN marks a missing pixel)",
                k % nx.max(1),
                k / nx.max(1)
            ),
        )),
    }
}

/// The first bytes of a file, escaped, for a message naming what it starts with: up to `max`
/// bytes, stopping before the first line feed or NUL.
fn file_start(bytes: &[u8], max: usize) -> String {
    let end = bytes
        .iter()
        .take(max)
        .position(|&b| b == b'\n' || b == 0)
        .unwrap_or(bytes.len().min(max));
    bytes
        .get(..end)
        .unwrap_or_default()
        .escape_ascii()
        .to_string()
}

/// "not {what}: the file starts with "...", expected "{expected}"" (or "is empty").
fn wrong_magic(bytes: &[u8], what: &str, expected: &[u8]) -> String {
    if !bytes.is_empty() && expected.starts_with(bytes) {
        return format!(
            "truncated: the file is only {} bytes, the start of the signature \"{}\" of {what}",
            bytes.len(),
            expected.escape_ascii()
        );
    }
    let expected = expected.escape_ascii();
    if bytes.is_empty() {
        format!("not {what}: the file is empty, expected it to start with \"{expected}\"")
    } else {
        format!(
            "not {what}: the file starts with \"{}\", expected \"{expected}\"",
            file_start(bytes, 26)
        )
    }
}

/// An error when a compressed file declares more decoded bytes than it can plausibly hold.
fn check_expansion(path: &Path, file_len: usize, declared: u64, what: &str) -> Result<()> {
    let limit = (file_len as u64)
        .saturating_mul(MAX_EXPANSION)
        .saturating_add(EXPANSION_SLACK);
    if declared > limit {
        return Err(bad(
            path,
            format!(
                "truncated or corrupt: the header declares {what} ({declared} bytes of samples) \
                 but the file has only {file_len} bytes, more than {MAX_EXPANSION} times less"
            ),
        ));
    }
    Ok(())
}

/// The panic payload of a decoder, as text.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "no message".to_string()
    }
}

// ---------------------------------------------------------------------------------------------
// Gwyddion Simple Field

/// The header keys of a .gsf file that are read, with the line each was given on.
#[derive(Default)]
struct GsfHeader {
    xres: Option<(usize, String)>,
    yres: Option<(usize, String)>,
    xreal: Option<(usize, String)>,
    yreal: Option<(usize, String)>,
    xyunits: Option<(usize, String)>,
    zunits: Option<(usize, String)>,
}

/// Parses a Gwyddion Simple Field file (see the module documentation); `path` is used only in
/// messages.
pub fn parse_gsf(path: &Path, bytes: &[u8]) -> Result<RawHeightmap> {
    let magic = GSF_MAGIC.as_bytes();
    if !bytes.starts_with(magic) {
        return Err(bad(path, gsf_wrong_magic(bytes)));
    }
    // The header ends at the first NUL.
    let search = bytes
        .get(..bytes.len().min(GSF_HEADER_MAX_BYTES))
        .unwrap_or(bytes);
    let Some(nul) = search.iter().position(|&b| b == 0) else {
        return Err(bad(
            path,
            if bytes.len() > GSF_HEADER_MAX_BYTES {
                format!(
                    "no NUL terminator in the first {GSF_HEADER_MAX_BYTES} bytes: the header must \
                     end with 1 to 4 NUL bytes before the data"
                )
            } else {
                format!(
                    "no NUL terminator: none of the file's {} bytes is NUL, but the header must \
                     end with 1 to 4 NUL bytes before the data",
                    bytes.len()
                )
            },
        ));
    };
    let text = String::from_utf8_lossy(bytes.get(magic.len()..nul).unwrap_or_default());
    let header = gsf_header(path, &text)?;

    // Sizes.
    let Some((_, xres)) = &header.xres else {
        return Err(bad(
            path,
            "the header has no XRes (the width in pixels), which a Gwyddion Simple Field requires",
        ));
    };
    let Some((_, yres)) = &header.yres else {
        return Err(bad(
            path,
            "the header has no YRes (the height in pixels), which a Gwyddion Simple Field requires",
        ));
    };
    let nx = gsf_res(path, "XRes", xres, "width")?;
    let ny = gsf_res(path, "YRes", yres, "height")?;
    for (key, v) in [("XRes", nx), ("YRes", ny)] {
        if v < MIN_SIDE {
            return Err(bad(
                path,
                format!("{key} = {v}: a heightmap needs at least {MIN_SIDE} × {MIN_SIDE} pixels"),
            ));
        }
    }
    let n = check_dims(path, nx, ny, || format!("XRes = {nx}, YRes = {ny}"))?;
    let xreal = header
        .xreal
        .as_ref()
        .map(|(_, v)| gsf_real(path, "XReal", v, "width"))
        .transpose()?;
    let yreal = header
        .yreal
        .as_ref()
        .map(|(_, v)| gsf_real(path, "YReal", v, "height"))
        .transpose()?;
    let xy_to_m = gsf_unit(path, "XYUnits", header.xyunits.as_ref())?;
    let z_to_m = gsf_unit(path, "ZUnits", header.zunits.as_ref())?;

    // NUL padding up to the next multiple of 4 (1 to 4 bytes).
    let data_start = (nul / 4 + 1) * 4;
    let need = n.checked_mul(4).ok_or_else(|| bad(path, "size overflow"))?;
    let declares = || format!("the header declares {nx} × {ny} float32 pixels ({need} bytes)");
    let padding = bytes
        .get(nul..data_start.min(bytes.len()))
        .unwrap_or_default();
    if let Some(k) = padding.iter().position(|&b| b != 0) {
        return Err(bad(
            path,
            format!(
                "bad NUL padding: the header ends at byte {nul}, so bytes {nul} to {} must be NUL \
                 and the data must start at byte {data_start} (the next multiple of 4), but byte \
                 {} is 0x{:02x}",
                data_start - 1,
                nul + k,
                padding.get(k).copied().unwrap_or_default()
            ),
        ));
    }
    if bytes.len() < data_start {
        return Err(bad(
            path,
            format!(
                "truncated: {} but the file ends inside the NUL padding after the header",
                declares()
            ),
        ));
    }
    let data = bytes.get(data_start..).unwrap_or_default();
    check_data_len(path, data.len(), need, declares)?;
    let z: Vec<f64> = data
        .chunks_exact(4)
        .map(|c| <[u8; 4]>::try_from(c).map_or(f64::NAN, |a| f64::from(f32::from_le_bytes(a))))
        .collect();
    check_finite(path, nx, &z)?;

    let pixel_size_m = match (xreal, yreal) {
        (Some(xr), Some(yr)) => {
            let (dx, dy) = (xr * xy_to_m / nx as f64, yr * xy_to_m / ny as f64);
            for (key, real, d) in [("XReal", xr, dx), ("YReal", yr, dy)] {
                if !(d.is_finite() && d > 0.0) {
                    return Err(bad(
                        path,
                        format!(
                            "{key} = {real}: the pixel pitch it gives, {d} m, is not a usable length"
                        ),
                    ));
                }
            }
            Some((dx, dy))
        }
        _ => None,
    };
    Ok(RawHeightmap {
        format: MapFormat::Gsf,
        nx,
        ny,
        z,
        pixel_size_m,
        z_to_m: Some(z_to_m),
    })
}

/// What is wrong with the start of a file that does not start with [`GSF_MAGIC`].
fn gsf_wrong_magic(bytes: &[u8]) -> String {
    let line = GSF_MAGIC.trim_end().as_bytes();
    if bytes.starts_with(line) {
        const ENDS: &str = "truncated: the file ends right after \"Gwyddion Simple Field 1.0\", \
                            before the line feed and the header";
        const DOS: &str = "not a Gwyddion Simple Field as written: the magic line ends in \\r\\n \
                           (DOS line endings); the file is binary and its header lines must end \
                           in \\n alone";
        return match bytes.get(line.len()..) {
            Some([]) | None => ENDS.into(),
            Some([b'\r', b'\n', ..]) => DOS.into(),
            Some(rest) => format!(
                "not a Gwyddion Simple Field: \"Gwyddion Simple Field 1.0\" is followed by \
                 \"{}\" instead of a line feed",
                file_start(rest, 16)
            ),
        };
    }
    let family = b"Gwyddion Simple Field ";
    if bytes.starts_with(family) {
        return format!(
            "unsupported Gwyddion Simple Field version: the file starts with \"{}\", expected \
             \"Gwyddion Simple Field 1.0\"",
            file_start(bytes, 40)
        );
    }
    wrong_magic(bytes, "a Gwyddion Simple Field", line)
}

/// The known keys of a .gsf header (`text`, after the magic line, before the NUL).
fn gsf_header(path: &Path, text: &str) -> Result<GsfHeader> {
    let mut h = GsfHeader::default();
    for (k, line) in text.split('\n').enumerate() {
        let lineno = k + 2; // the magic line is line 1
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        let Some((key, value)) = t.split_once('=') else {
            let shown: String = t.chars().take(60).collect();
            return Err(bad(
                path,
                format!("header line {lineno} (\"{shown}\") is not of the form Key = Value"),
            ));
        };
        let (key, value) = (key.trim(), value.trim());
        let slot = match key {
            "XRes" => &mut h.xres,
            "YRes" => &mut h.yres,
            "XReal" => &mut h.xreal,
            "YReal" => &mut h.yreal,
            "XYUnits" => &mut h.xyunits,
            "ZUnits" => &mut h.zunits,
            _ => continue,
        };
        if let Some((first, _)) = slot {
            return Err(bad(
                path,
                format!("{key} is given twice in the header (lines {first} and {lineno})"),
            ));
        }
        *slot = Some((lineno, value.to_string()));
    }
    Ok(h)
}

/// `XRes`/`YRes`: a whole number of pixels.
fn gsf_res(path: &Path, key: &str, value: &str, what: &str) -> Result<usize> {
    value.parse::<usize>().map_err(|_| {
        let digits = !value.is_empty() && value.bytes().all(|b| b.is_ascii_digit());
        bad(
            path,
            if digits {
                format!("{key} = {value}: too many pixels")
            } else {
                format!("{key} = {value}: the {what} in pixels must be a positive whole number")
            },
        )
    })
}

/// `XReal`/`YReal`: a finite positive length.
fn gsf_real(path: &Path, key: &str, value: &str, what: &str) -> Result<f64> {
    match value.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(bad(
            path,
            format!("{key} = {value}: the physical {what} must be finite and positive"),
        )),
        Err(_) => Err(bad(
            path,
            format!(
                "{key} = {value}: not a number; the physical {what} must be finite and positive"
            ),
        )),
    }
}

/// Metres per unit of `XYUnits`/`ZUnits` (`m` when absent).
fn gsf_unit(path: &Path, key: &str, value: Option<&(usize, String)>) -> Result<f64> {
    let Some((_, value)) = value else {
        return Ok(1.0);
    };
    let factor = match value.as_str() {
        "m" => 1.0,
        "mm" => 1e-3,
        "um" | "\u{b5}m" | "\u{3bc}m" => 1e-6,
        "nm" => 1e-9,
        "pm" => 1e-12,
        "\u{c5}" | "\u{212b}" | "Angstrom" | "angstrom" => 1e-10,
        "A" => {
            return Err(bad(
                path,
                format!(
                    "{key} = A: in Gwyddion's SI units A is the ampere (a current channel, not \
                     heights); for ångströms write Å or Angstrom; accepted length units: \
                     {GSF_UNITS}"
                ),
            ));
        }
        _ => {
            return Err(bad(
                path,
                format!("{key} = \"{value}\": not a length unit; accepted: {GSF_UNITS}"),
            ));
        }
    };
    Ok(factor)
}

/// A Gwyddion Simple Field file of the `nx` × `ny` map `z` (row-major, in metres), `x_real_m`
/// wide and `y_real_m` high: float32 values, `XYUnits = m`, `ZUnits = m`.
///
/// # Panics
/// If `z.len() != nx * ny`.
pub fn gsf_bytes(nx: usize, ny: usize, z: &[f64], x_real_m: f64, y_real_m: f64) -> Vec<u8> {
    assert_eq!(
        Some(z.len()),
        nx.checked_mul(ny),
        "a {nx} × {ny} heightmap needs {nx} × {ny} values"
    );
    let mut out = String::from(GSF_MAGIC);
    // `{:e}` is the shortest text that reads back to the same f64.
    let _ = write!(
        out,
        "XRes = {nx}\nYRes = {ny}\nXReal = {x_real_m:e}\nYReal = {y_real_m:e}\nXYUnits = m\nZUnits = m\n"
    );
    let mut out = out.into_bytes();
    let padded = (out.len() / 4 + 1) * 4;
    out.resize(padded, 0);
    out.reserve(4 * z.len());
    for &v in z {
        out.extend_from_slice(&(v as f32).to_le_bytes());
    }
    out
}

// ---------------------------------------------------------------------------------------------
// NumPy .npy

/// A Python literal as it appears in a .npy header.
#[derive(Debug, Clone, PartialEq)]
enum Py {
    Str(String),
    Bool(bool),
    Int(i128),
    None,
    Tuple(Vec<Py>),
    List(Vec<Py>),
    Dict(Vec<(Py, Py)>),
}

impl std::fmt::Display for Py {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let seq = |f: &mut std::fmt::Formatter<'_>, items: &[Py]| -> std::fmt::Result {
            for (k, item) in items.iter().enumerate() {
                if k > 0 {
                    f.write_str(", ")?;
                }
                write!(f, "{item}")?;
            }
            Ok(())
        };
        match self {
            Py::Str(s) => write!(f, "'{s}'"),
            Py::Bool(true) => f.write_str("True"),
            Py::Bool(false) => f.write_str("False"),
            Py::Int(n) => write!(f, "{n}"),
            Py::None => f.write_str("None"),
            Py::Tuple(items) => {
                f.write_str("(")?;
                seq(f, items)?;
                f.write_str(if items.len() == 1 { ",)" } else { ")" })
            }
            Py::List(items) => {
                f.write_str("[")?;
                seq(f, items)?;
                f.write_str("]")
            }
            Py::Dict(items) => {
                f.write_str("{")?;
                for (k, (key, value)) in items.iter().enumerate() {
                    if k > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{key}: {value}")?;
                }
                f.write_str("}")
            }
        }
    }
}

/// A parser of the Python literals a .npy header holds (strings, booleans, integers, None,
/// tuples, lists, dicts), nested at most [`PyLit::MAX_DEPTH`] deep.
struct PyLit<'a> {
    s: &'a [u8],
    i: usize,
}

impl PyLit<'_> {
    const MAX_DEPTH: usize = 32;

    fn ws(&mut self) {
        while matches!(self.s.get(self.i), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn unexpected(&self) -> String {
        match self.peek() {
            None => "it ends too early".into(),
            Some(c) => format!(
                "unexpected \"{}\" at offset {} of the header",
                [c].escape_ascii(),
                self.i
            ),
        }
    }

    fn value(&mut self, depth: usize) -> std::result::Result<Py, String> {
        if depth > Self::MAX_DEPTH {
            return Err(format!(
                "it nests more than {} levels deep",
                Self::MAX_DEPTH
            ));
        }
        self.ws();
        match self.peek() {
            Some(q @ (b'\'' | b'"')) => self.string(q),
            Some(b'(') => {
                let (items, trailing_comma) = self.seq(b')', depth)?;
                // `(x)` is x itself in Python; `(x,)` is a tuple.
                if items.len() == 1 && !trailing_comma {
                    Ok(items.into_iter().next().unwrap_or(Py::None))
                } else {
                    Ok(Py::Tuple(items))
                }
            }
            Some(b'[') => Ok(Py::List(self.seq(b']', depth)?.0)),
            Some(b'{') => self.dict(depth),
            Some(b'0'..=b'9' | b'-' | b'+') => self.int(),
            Some(c) if c.is_ascii_alphabetic() => {
                let start = self.i;
                while self
                    .peek()
                    .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
                {
                    self.i += 1;
                }
                match self.s.get(start..self.i).unwrap_or_default() {
                    b"True" => Ok(Py::Bool(true)),
                    b"False" => Ok(Py::Bool(false)),
                    b"None" => Ok(Py::None),
                    word => Err(format!(
                        "unexpected \"{}\" at offset {start} of the header",
                        word.escape_ascii()
                    )),
                }
            }
            _ => Err(self.unexpected()),
        }
    }

    fn string(&mut self, quote: u8) -> std::result::Result<Py, String> {
        let start = self.i;
        self.i += 1;
        let mut out = Vec::new();
        loop {
            match self.peek() {
                None => return Err(format!("the string at offset {start} is not closed")),
                Some(b'\\') => {
                    self.i += 1;
                    match self.peek() {
                        Some(c) => out.push(c),
                        None => return Err(format!("the string at offset {start} is not closed")),
                    }
                }
                Some(c) if c == quote => {
                    self.i += 1;
                    return Ok(Py::Str(String::from_utf8_lossy(&out).into_owned()));
                }
                Some(c) => out.push(c),
            }
            self.i += 1;
        }
    }

    fn int(&mut self) -> std::result::Result<Py, String> {
        let start = self.i;
        let negative = self.peek() == Some(b'-');
        if matches!(self.peek(), Some(b'-' | b'+')) {
            self.i += 1;
        }
        let mut n: i128 = 0;
        let mut digits = 0;
        while let Some(c @ b'0'..=b'9') = self.peek() {
            n = n
                .checked_mul(10)
                .and_then(|n| n.checked_add(i128::from(c - b'0')))
                .ok_or_else(|| format!("the integer at offset {start} is too large"))?;
            digits += 1;
            self.i += 1;
        }
        if digits == 0 {
            return Err(self.unexpected());
        }
        // Python 2 wrote long integers with an L suffix: (512L, 512L).
        if matches!(self.peek(), Some(b'L' | b'l')) {
            self.i += 1;
        }
        if matches!(
            self.peek(),
            Some(b'.' | b'e' | b'E' | b'j' | b'J' | b'x' | b'X')
        ) {
            return Err(format!("the number at offset {start} is not an integer"));
        }
        Ok(Py::Int(if negative { -n } else { n }))
    }

    /// Items up to `close`, and whether a comma followed the last one.
    fn seq(&mut self, close: u8, depth: usize) -> std::result::Result<(Vec<Py>, bool), String> {
        self.i += 1; // the opening bracket
        let mut items = Vec::new();
        self.ws();
        if self.peek() == Some(close) {
            self.i += 1;
            return Ok((items, false));
        }
        loop {
            items.push(self.value(depth + 1)?);
            self.ws();
            match self.peek() {
                Some(b',') => {
                    self.i += 1;
                    self.ws();
                    if self.peek() == Some(close) {
                        self.i += 1;
                        return Ok((items, true));
                    }
                }
                Some(c) if c == close => {
                    self.i += 1;
                    return Ok((items, false));
                }
                _ => return Err(self.unexpected()),
            }
        }
    }

    fn dict(&mut self, depth: usize) -> std::result::Result<Py, String> {
        self.i += 1; // {
        let mut items = Vec::new();
        loop {
            self.ws();
            if self.peek() == Some(b'}') {
                self.i += 1;
                return Ok(Py::Dict(items));
            }
            let key = self.value(depth + 1)?;
            self.ws();
            if self.peek() != Some(b':') {
                return Err(self.unexpected());
            }
            self.i += 1;
            let value = self.value(depth + 1)?;
            items.push((key, value));
            self.ws();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b'}') => {}
                _ => return Err(self.unexpected()),
            }
        }
    }
}

/// What the type character of a NumPy dtype string holds, for messages.
fn npy_kind(descr: &str) -> String {
    let body = descr.trim_start_matches(['<', '>', '=', '|']);
    let mut chars = body.chars();
    let kind = chars.next();
    let size: Option<usize> = chars.as_str().parse().ok();
    match (kind, size) {
        (Some('f'), Some(n)) => format!("{}-bit floats", n * 8),
        (Some('f'), None) => "floats".into(),
        (Some('i'), _) => "signed integers".into(),
        (Some('u'), _) => "unsigned integers".into(),
        (Some('c'), _) => "complex numbers".into(),
        (Some('b' | '?'), _) => "booleans".into(),
        (Some('O'), _) => "Python objects".into(),
        (Some('U'), _) => "Unicode strings".into(),
        (Some('S' | 'a'), _) => "byte strings".into(),
        (Some('V'), _) => "raw bytes".into(),
        (Some('M'), _) => "datetimes".into(),
        (Some('m'), _) => "timedeltas".into(),
        _ => "an unknown type".into(),
    }
}

/// Parses a NumPy .npy file (format version 1.0, 2.0 or 3.0) holding a 2-D float32 or float64
/// array in C or Fortran order; shape (rows, columns) = (`ny`, `nx`). `path` is used only in
/// messages.
pub fn parse_npy(path: &Path, bytes: &[u8]) -> Result<RawHeightmap> {
    if !bytes.starts_with(NPY_MAGIC) {
        return Err(bad(
            path,
            wrong_magic(bytes, "a NumPy .npy file", NPY_MAGIC),
        ));
    }
    let (major, minor) = match (bytes.get(6), bytes.get(7)) {
        (Some(&a), Some(&b)) => (a, b),
        _ => {
            return Err(bad(
                path,
                "truncated: the file ends inside the .npy preamble (magic, version, header length)",
            ));
        }
    };
    let len_bytes = match (major, minor) {
        (1, 0) => 2,
        (2 | 3, 0) => 4,
        _ => {
            return Err(bad(
                path,
                format!(
                    "unsupported .npy format version {major}.{minor}: versions 1.0, 2.0 and 3.0 \
                     are read"
                ),
            ));
        }
    };
    let Some(len_field) = bytes.get(8..8 + len_bytes) else {
        return Err(bad(
            path,
            "truncated: the file ends inside the .npy preamble (magic, version, header length)",
        ));
    };
    let header_len = len_field
        .iter()
        .rev()
        .fold(0usize, |acc, &b| (acc << 8) | usize::from(b));
    let header_start = 8 + len_bytes;
    let data_start = header_start
        .checked_add(header_len)
        .ok_or_else(|| bad(path, "the header length overflows"))?;
    let Some(header) = bytes.get(header_start..data_start) else {
        return Err(bad(
            path,
            format!(
                "truncated: the preamble declares a {header_len}-byte header but {} bytes follow it",
                bytes.len() - header_start.min(bytes.len())
            ),
        ));
    };
    let header = std::str::from_utf8(header).map_err(|e| {
        bad(
            path,
            format!(
                "the header is not text: byte {} of the file is not ASCII or UTF-8",
                header_start + e.valid_up_to()
            ),
        )
    })?;
    let mut lit = PyLit {
        s: header.as_bytes(),
        i: 0,
    };
    let dict = lit.value(0).and_then(|v| {
        lit.ws();
        match (lit.peek(), v) {
            (None, Py::Dict(items)) => Ok(items),
            (None, other) => Err(format!("it is {other}, not a dict")),
            (Some(_), _) => Err(lit.unexpected()),
        }
    });
    let dict = dict.map_err(|e| {
        bad(
            path,
            format!(
                "the header is not a Python dict literal with 'descr', 'fortran_order' and \
                 'shape': {e}"
            ),
        )
    })?;
    let get = |key: &str| -> Result<&Py> {
        dict.iter()
            .find(|(k, _)| matches!(k, Py::Str(s) if s == key))
            .map(|(_, v)| v)
            .ok_or_else(|| {
                bad(
                    path,
                    format!(
                        "the header has no '{key}' (it is {})",
                        Py::Dict(dict.clone())
                    ),
                )
            })
    };

    let (big_endian, item) = match get("descr")? {
        Py::Str(d) => match d.as_str() {
            "<f4" => (false, 4),
            "<f8" => (false, 8),
            ">f4" => (true, 4),
            ">f8" => (true, 8),
            other => {
                return Err(bad(
                    path,
                    format!("dtype '{other}' ({}): {NPY_ACCEPTED}", npy_kind(other)),
                ));
            }
        },
        other => {
            return Err(bad(
                path,
                format!("dtype {other} (a structured dtype of named fields): {NPY_ACCEPTED}"),
            ));
        }
    };
    let dtype_name = if item == 4 { "float32" } else { "float64" };
    let fortran = match get("fortran_order")? {
        Py::Bool(b) => *b,
        other => {
            return Err(bad(
                path,
                format!("'fortran_order' is {other}, not True or False"),
            ));
        }
    };
    let shape = get("shape")?;
    let dims = match shape {
        Py::Tuple(items) => items
            .iter()
            .map(|d| match d {
                Py::Int(n) => usize::try_from(*n).ok(),
                _ => None,
            })
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| {
                bad(
                    path,
                    format!("shape {shape}: every dimension must be a non-negative integer"),
                )
            })?,
        other => {
            return Err(bad(
                path,
                format!("shape {other} is not a tuple of integers"),
            ));
        }
    };
    let [ny, nx] = dims[..] else {
        return Err(bad(
            path,
            format!("shape {shape} is {}-D: {NPY_ACCEPTED}", dims.len()),
        ));
    };
    let n = check_dims(path, nx, ny, || format!("shape {shape}"))?;
    let need = n
        .checked_mul(item)
        .ok_or_else(|| bad(path, "size overflow"))?;
    let data = bytes.get(data_start..).unwrap_or_default();
    let declares = || format!("the header declares shape {shape} of {dtype_name} ({need} bytes)");
    check_data_len(path, data.len(), need, declares)?;
    let raw: Vec<f64> = if item == 4 {
        data.chunks_exact(4)
            .map(|c| {
                <[u8; 4]>::try_from(c).map_or(f64::NAN, |a| {
                    f64::from(if big_endian {
                        f32::from_be_bytes(a)
                    } else {
                        f32::from_le_bytes(a)
                    })
                })
            })
            .collect()
    } else {
        data.chunks_exact(8)
            .map(|c| {
                <[u8; 8]>::try_from(c).map_or(f64::NAN, |a| {
                    if big_endian {
                        f64::from_be_bytes(a)
                    } else {
                        f64::from_le_bytes(a)
                    }
                })
            })
            .collect()
    };
    // Fortran order stores element (row j, column i) at i * ny + j.
    let z = if fortran {
        let mut z = Vec::with_capacity(n);
        for j in 0..ny {
            for i in 0..nx {
                z.push(raw.get(i * ny + j).copied().unwrap_or(f64::NAN));
            }
        }
        z
    } else {
        raw
    };
    check_finite(path, nx, &z)?;
    Ok(RawHeightmap {
        format: MapFormat::Npy,
        nx,
        ny,
        z,
        pixel_size_m: None,
        z_to_m: None,
    })
}

/// A NumPy .npy file (format 1.0) of the `nx` × `ny` map `z` (row-major): little-endian
/// float64, C order, shape (`ny`, `nx`).
///
/// # Panics
/// If `z.len() != nx * ny`.
pub fn npy_bytes(nx: usize, ny: usize, z: &[f64]) -> Vec<u8> {
    assert_eq!(
        Some(z.len()),
        nx.checked_mul(ny),
        "a {nx} × {ny} heightmap needs {nx} × {ny} values"
    );
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({ny}, {nx}), }}");
    // NumPy pads the header with spaces and a line feed so that the data starts at a multiple
    // of 64 bytes.
    let preamble = NPY_MAGIC.len() + 4;
    let total = (preamble + header.len() + 1).div_ceil(64) * 64;
    while preamble + header.len() + 1 < total {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(total + 8 * z.len());
    out.extend_from_slice(NPY_MAGIC);
    out.extend_from_slice(&[1, 0]);
    // The header of a 2-D shape is well under 64 KiB.
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for &v in z {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

// ---------------------------------------------------------------------------------------------
// OpenEXR

/// Parses an OpenEXR file whose first layer has exactly one channel of f16 or f32 samples (of
/// any name): `nx` × `ny` is the layer's data window, row 0 its top scanline. `path` is used
/// only in messages.
pub fn parse_exr(path: &Path, bytes: &[u8]) -> Result<RawHeightmap> {
    use ::exr::meta::attribute::SampleType;
    use ::exr::prelude::*;

    if !bytes.starts_with(EXR_MAGIC) {
        return Err(bad(path, wrong_magic(bytes, "an OpenEXR file", EXR_MAGIC)));
    }
    let meta = catch_unwind(AssertUnwindSafe(|| {
        ::exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
    }))
    .map_err(|p| exr_panic(path, p.as_ref()))?
    .map_err(|e| exr_error(path, e))?;
    let Some(header) = meta.headers.first() else {
        return Err(bad(path, "the file has no layers"));
    };
    if header.deep {
        return Err(bad(
            path,
            "the first layer holds deep data; a heightmap EXR must be a flat image",
        ));
    }
    let channels = &header.channels.list;
    let names = || {
        channels
            .iter()
            .map(|c| c.name.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let [channel] = channels.as_slice() else {
        return Err(bad(
            path,
            format!(
                "the first layer has {} channels ({}): a heightmap EXR must have exactly one \
                 channel of f16 or f32 samples",
                channels.len(),
                names()
            ),
        ));
    };
    let sample_bytes: u64 = match channel.sample_type {
        SampleType::F16 => 2,
        SampleType::F32 => 4,
        SampleType::U32 => {
            return Err(bad(
                path,
                format!(
                    "channel {} holds u32 samples: a heightmap EXR channel must hold f16 or f32 \
                     samples",
                    channel.name
                ),
            ));
        }
    };
    if channel.sampling != Vec2(1, 1) {
        return Err(bad(
            path,
            format!(
                "channel {} is subsampled ({} × {}): a heightmap EXR channel must have a sample \
                 for every pixel",
                channel.name, channel.sampling.0, channel.sampling.1
            ),
        ));
    }
    let Vec2(nx, ny) = header.layer_size;
    let n = check_dims(path, nx, ny, || {
        format!("the data window is {nx} × {ny} pixels")
    })?;
    check_expansion(
        path,
        bytes.len(),
        (n as u64).saturating_mul(sample_bytes),
        &format!("{nx} × {ny} pixels"),
    )?;

    let image = catch_unwind(AssertUnwindSafe(|| {
        read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .from_buffered(Cursor::new(bytes))
    }))
    .map_err(|p| exr_panic(path, p.as_ref()))?
    .map_err(|e| exr_error(path, e))?;
    let layer = &image.layer_data;
    let Vec2(lx, ly) = layer.size;
    let Some(data) = layer.channel_data.list.first().map(|c| &c.sample_data) else {
        return Err(bad(path, "the first layer has no channels"));
    };
    let z: Vec<f64> = match data {
        FlatSamples::F16(v) => v.iter().map(|s| s.to_f64()).collect(),
        FlatSamples::F32(v) => v.iter().map(|&s| f64::from(s)).collect(),
        FlatSamples::U32(_) => {
            return Err(bad(
                path,
                "the channel holds u32 samples: a heightmap EXR channel must hold f16 or f32 samples",
            ));
        }
    };
    if (lx, ly) != (nx, ny) || z.len() != n {
        return Err(bad(
            path,
            format!(
                "the decoded layer has {} samples for {lx} × {ly} pixels, but the header \
                 declares {nx} × {ny}",
                z.len()
            ),
        ));
    }
    check_finite(path, nx, &z)?;
    Ok(RawHeightmap {
        format: MapFormat::Exr,
        nx,
        ny,
        z,
        pixel_size_m: None,
        z_to_m: None,
    })
}

/// An [`Error::Heightmap`] from an error of the exr crate.
fn exr_error(path: &Path, e: ::exr::error::Error) -> Error {
    let text = e.to_string();
    let truncated = text.contains("missing bytes")
        || matches!(&e, ::exr::error::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof);
    bad(
        path,
        if truncated {
            format!("truncated: the file ends before the data its header declares ({text})")
        } else {
            format!("not a readable OpenEXR file: {text}")
        },
    )
}

fn exr_panic(path: &Path, payload: &(dyn std::any::Any + Send)) -> Error {
    bad(
        path,
        format!(
            "not a readable OpenEXR file: the decoder failed ({})",
            panic_text(payload)
        ),
    )
}

// ---------------------------------------------------------------------------------------------
// 16-bit PNG

/// "an 8-bit RGB image" and the like, from a PNG's IHDR chunk.
fn png_kind(bytes: &[u8]) -> String {
    let depth = bytes.get(24).copied().unwrap_or(0);
    let colour = match bytes.get(25) {
        Some(0) => "grayscale",
        Some(2) => "RGB",
        Some(3) => "palette (indexed-colour)",
        Some(4) => "grayscale + alpha",
        Some(6) => "RGBA",
        _ => "unknown colour type",
    };
    let article = if depth == 8 { "an" } else { "a" };
    format!("{article} {depth}-bit {colour} image")
}

/// Parses a 16-bit grayscale PNG: the pixels are the raw integers 0 to 65535 (the caller
/// scales them), row 0 the top row. `path` is used only in messages.
pub fn parse_png16(path: &Path, bytes: &[u8]) -> Result<RawHeightmap> {
    use image::ImageDecoder;
    use image::codecs::png::PngDecoder;

    if !bytes.starts_with(PNG_SIGNATURE) {
        return Err(bad(path, wrong_magic(bytes, "a PNG", PNG_SIGNATURE)));
    }
    let decoder = catch_unwind(AssertUnwindSafe(|| PngDecoder::new(Cursor::new(bytes))))
        .map_err(|p| png_panic(path, p.as_ref()))?
        .map_err(|e| png_error(path, e))?;
    let (w, h) = decoder.dimensions();
    let (nx, ny) = (w as usize, h as usize);
    match decoder.color_type() {
        image::ColorType::L16 => {}
        image::ColorType::La16 if bytes.get(24..26) == Some(&[16, 0]) => {
            return Err(bad(
                path,
                "a 16-bit grayscale image with a transparency (tRNS) chunk; a heightmap PNG \
                 must be 16-bit grayscale without transparency",
            ));
        }
        _ => {
            return Err(bad(
                path,
                format!(
                    "{}; a heightmap PNG must be 16-bit grayscale",
                    png_kind(bytes)
                ),
            ));
        }
    }
    let n = check_dims(path, nx, ny, || format!("the image is {nx} × {ny} pixels"))?;
    check_expansion(
        path,
        bytes.len(),
        (n as u64).saturating_mul(2),
        &format!("{nx} × {ny} 16-bit pixels"),
    )?;
    let image = catch_unwind(AssertUnwindSafe(|| {
        image::DynamicImage::from_decoder(decoder)
    }))
    .map_err(|p| png_panic(path, p.as_ref()))?
    .map_err(|e| png_error(path, e))?;
    let image::DynamicImage::ImageLuma16(buf) = image else {
        return Err(bad(
            path,
            "the PNG did not decode to 16-bit grayscale pixels",
        ));
    };
    let z: Vec<f64> = buf.into_raw().into_iter().map(f64::from).collect();
    if z.len() != n {
        return Err(bad(
            path,
            format!(
                "the image decoded to {} pixels, but its header declares {nx} × {ny}",
                z.len()
            ),
        ));
    }
    Ok(RawHeightmap {
        format: MapFormat::Png,
        nx,
        ny,
        z,
        pixel_size_m: None,
        z_to_m: None,
    })
}

/// An [`Error::Heightmap`] from an error of the image crate.
fn png_error(path: &Path, e: image::ImageError) -> Error {
    let truncated = matches!(&e, image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof);
    bad(
        path,
        if truncated {
            format!("truncated: the file ends inside the PNG data ({e})")
        } else {
            format!("not a readable PNG: {e}")
        },
    )
}

fn png_panic(path: &Path, payload: &(dyn std::any::Any + Send)) -> Error {
    bad(
        path,
        format!(
            "not a readable PNG: the decoder failed ({})",
            panic_text(payload)
        ),
    )
}

// ---------------------------------------------------------------------------------------------
// Plain text

/// Parses a plain-text grid: UTF-8 (a leading byte-order mark is skipped); lines whose first
/// non-blank character is `#` are comments and blank lines are skipped; every other line is one
/// row of numbers separated by whitespace, commas or semicolons (one separator at the end of a
/// row is allowed), the same count on every row. `nan` (any case) is a missing pixel. `path` is
/// used only in messages.
pub fn parse_text(path: &Path, bytes: &[u8]) -> Result<RawHeightmap> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let before = bytes.get(..at).unwrap_or_default();
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        bad(
            path,
            format!(
                "not UTF-8 text: byte {at} (line {line}) is 0x{:02x}",
                bytes.get(at).copied().unwrap_or_default()
            ),
        )
    })?;
    let mut z = Vec::new();
    let (mut nx, mut ny, mut first_row_line) = (0usize, 0usize, 0usize);
    for (k, line) in text.lines().enumerate() {
        let lineno = k + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let before = z.len();
        let fields: Vec<&str> = t.split([',', ';']).collect();
        let mut column = 0usize;
        for (f, field) in fields.iter().enumerate() {
            let mut any = false;
            for token in field.split_whitespace() {
                any = true;
                column += 1;
                let v = token.parse::<f64>().map_err(|_| {
                    let shown: String = token.chars().take(40).collect();
                    bad(
                        path,
                        format!("line {lineno}, column {column}: \"{shown}\" is not a number"),
                    )
                })?;
                z.push(v);
            }
            if !any && f + 1 < fields.len() {
                return Err(bad(
                    path,
                    format!(
                        "line {lineno}, column {}: an empty value (two separators in a row, or \
                         one at the start of the line)",
                        column + 1
                    ),
                ));
            }
        }
        let count = z.len() - before;
        if ny == 0 {
            nx = count;
            first_row_line = lineno;
        } else if count != nx {
            return Err(bad(
                path,
                format!(
                    "line {lineno} has {count} values but line {first_row_line}, the first row, \
                     has {nx}: every row must have the same number of values"
                ),
            ));
        }
        ny += 1;
        if z.len() > MAX_PIXELS {
            return Err(bad(
                path,
                format!(
                    "more than {MAX_PIXELS} (2^28) values by line {lineno}: too many pixels for \
                     a heightmap"
                ),
            ));
        }
    }
    if ny == 0 {
        return Err(bad(
            path,
            if text.trim().is_empty() {
                format!(
                    "the file is empty: a heightmap needs at least {MIN_SIDE} × {MIN_SIDE} pixels"
                )
            } else {
                format!(
                    "no rows of numbers, only comments and blank lines: a heightmap needs at \
                     least {MIN_SIDE} × {MIN_SIDE} pixels"
                )
            },
        ));
    }
    check_dims(path, nx, ny, || {
        format!(
            "{ny} row{} of {nx} value{}",
            if ny == 1 { "" } else { "s" },
            if nx == 1 { "" } else { "s" }
        )
    })?;
    check_finite(path, nx, &z)?;
    Ok(RawHeightmap {
        format: MapFormat::Text,
        nx,
        ny,
        z,
        pixel_size_m: None,
        z_to_m: None,
    })
}

// ---------------------------------------------------------------------------------------------
// Writing

/// The bytes of the `nx` × `ny` map `z` (row-major, in metres, NaN for a missing pixel) with
/// pixel pitch `pixel_size_m`, in the format `path`'s extension names: `.gsf` ([`gsf_bytes`]:
/// float32, `XReal = nx · pitch`, `YReal = ny · pitch`) or `.npy` ([`npy_bytes`]: float64; a
/// .npy file holds no pitch). Any other extension is an [`Error::InvalidField`] for `--out`; a
/// map the readers would refuse (fewer than 2 × 2 or more than 2^28 pixels, a value count other
/// than `nx · ny`, an infinite value, a value beyond float32 for .gsf, a pitch that is not
/// finite and positive) is an [`Error::Encode`]. `crate::io::heightmap::write_heightmap`
/// writes them atomically.
pub fn heightmap_bytes(
    path: &Path,
    nx: usize,
    ny: usize,
    z: &[f64],
    pixel_size_m: f64,
) -> Result<Vec<u8>> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let gsf = match ext.as_deref() {
        Some("gsf") => true,
        Some("npy") => false,
        _ => {
            return Err(Error::field(
                "--out",
                path.display(),
                "a .gsf or .npy file name",
            ));
        }
    };
    let encode = |message: String| Error::Encode {
        what: path.display().to_string(),
        message,
    };
    if nx < MIN_SIDE || ny < MIN_SIDE {
        return Err(encode(format!(
            "a {nx} × {ny} heightmap: a heightmap needs at least {MIN_SIDE} × {MIN_SIDE} pixels"
        )));
    }
    match nx.checked_mul(ny) {
        Some(n) if n <= MAX_PIXELS && n == z.len() => {}
        Some(n) if n <= MAX_PIXELS => {
            return Err(encode(format!(
                "a {nx} × {ny} heightmap needs {n} values, not {}",
                z.len()
            )));
        }
        _ => {
            return Err(encode(format!(
                "a {nx} × {ny} heightmap has more than the {MAX_PIXELS} (2^28) pixels a heightmap may have"
            )));
        }
    }
    if let Some((k, v)) = z
        .iter()
        .enumerate()
        .find(|(_, v)| v.is_infinite() || (gsf && !v.is_nan() && (**v as f32).is_infinite()))
    {
        return Err(encode(format!(
            "pixel ({}, {}) (column, row) is {v}, {}",
            k % nx,
            k / nx,
            if v.is_infinite() {
                "not a finite height"
            } else {
                "beyond the range of float32"
            }
        )));
    }
    let bytes = if gsf {
        let (xr, yr) = (nx as f64 * pixel_size_m, ny as f64 * pixel_size_m);
        if !(pixel_size_m > 0.0 && xr.is_finite() && yr.is_finite()) {
            return Err(encode(format!(
                "the pixel size {pixel_size_m} m must be finite and positive"
            )));
        }
        gsf_bytes(nx, ny, z, xr, yr)
    } else {
        npy_bytes(nx, ny, z)
    };
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    /// [`heightmap_bytes`] written (plainly: the atomic writer is the io layer's).
    fn write_heightmap(path: &Path, nx: usize, ny: usize, z: &[f64], px: f64) -> Result<()> {
        let bytes = heightmap_bytes(path, nx, ny, z, px)?;
        std::fs::write(path, bytes).unwrap();
        Ok(())
    }

    use super::*;
    use std::path::PathBuf;

    fn p(name: &str) -> PathBuf {
        PathBuf::from(name)
    }

    /// The message of an [`Error::Heightmap`] for `path`; panics on any other result.
    fn msg(r: Result<RawHeightmap>, path: &Path) -> String {
        match r {
            Err(Error::Heightmap { path: at, message }) => {
                assert_eq!(at, path);
                message
            }
            Err(other) => panic!("expected Error::Heightmap, got {other:?}"),
            Ok(m) => panic!("expected an error, read {} × {}", m.nx, m.ny),
        }
    }

    /// Asserts that `r` is an [`Error::Heightmap`] whose message contains every one of `parts`.
    #[track_caller]
    fn fails(r: Result<RawHeightmap>, path: &Path, parts: &[&str]) {
        let m = msg(r, path);
        for part in parts {
            assert!(m.contains(part), "{m:?} does not contain {part:?}");
        }
    }

    fn ramp(nx: usize, ny: usize) -> Vec<f64> {
        (0..nx * ny)
            .map(|k| (k as f64 * 0.37).sin() * 1e-6 + if k == 3 { f64::NAN } else { 0.0 })
            .collect()
    }

    fn same(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
    }

    /// A .gsf file with the given header lines (after the magic line) and float32 data.
    fn gsf_with(header: &str, z: &[f32]) -> Vec<u8> {
        let mut out = format!("{GSF_MAGIC}{header}").into_bytes();
        let padded = (out.len() / 4 + 1) * 4;
        out.resize(padded, 0);
        for v in z {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// A .npy file with the given header dict and raw data.
    fn npy_with(dict: &str, data: &[u8]) -> Vec<u8> {
        let mut header = dict.to_string();
        while !(10 + header.len() + 1).is_multiple_of(64) {
            header.push(' ');
        }
        header.push('\n');
        let mut out = NPY_MAGIC.to_vec();
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn formats_come_from_the_extension_in_any_case() {
        for (name, f) in [
            ("a.gsf", MapFormat::Gsf),
            ("dir.x/A.GSF", MapFormat::Gsf),
            ("a.npy", MapFormat::Npy),
            ("a.Exr", MapFormat::Exr),
            ("a.png", MapFormat::Png),
            ("a.txt", MapFormat::Text),
            ("a.ASC", MapFormat::Text),
            ("a.dat", MapFormat::Text),
        ] {
            assert_eq!(MapFormat::from_path(&p(name)).unwrap(), f, "{name}");
        }
        for name in ["a.xyz", "a.tif", "scan", "a.csv"] {
            let err = MapFormat::from_path(&p(name)).unwrap_err();
            assert!(matches!(err, Error::Heightmap { .. }), "{err:?}");
            assert!(err.to_string().contains(".gsf, .npy"), "{err}");
        }
        let names: Vec<&str> = [
            MapFormat::Gsf,
            MapFormat::Npy,
            MapFormat::Exr,
            MapFormat::Png,
            MapFormat::Text,
        ]
        .iter()
        .map(MapFormat::name)
        .collect();
        assert_eq!(names, ["gsf", "npy", "exr", "png", "text"]);
        assert_eq!(serde_json::to_string(&MapFormat::Text).unwrap(), "\"text\"");
    }

    #[test]
    fn gsf_round_trips_to_float32_with_its_pixel_size() {
        let (nx, ny) = (5, 3);
        let z = ramp(nx, ny);
        let bytes = gsf_bytes(nx, ny, &z, 5e-6, 3e-6);
        assert_eq!(
            bytes.iter().position(|&b| b == 0).map(|k| (k / 4 + 1) * 4),
            Some(bytes.len() - 4 * nx * ny),
            "the data starts at the first multiple of 4 after the header's NUL"
        );
        let m = parse_gsf(&p("a.gsf"), &bytes).unwrap();
        assert_eq!((m.format, m.nx, m.ny), (MapFormat::Gsf, nx, ny));
        let rounded: Vec<f64> = z.iter().map(|&v| f64::from(v as f32)).collect();
        assert!(same(&m.z, &rounded), "{:?} vs {rounded:?}", m.z);
        assert!(m.z[3].is_nan());
        let (dx, dy) = m.pixel_size_m.unwrap();
        assert!(
            (dx - 1e-6).abs() < 1e-21 && (dy - 1e-6).abs() < 1e-21,
            "{dx} {dy}"
        );
        assert_eq!(m.z_to_m, Some(1.0));
    }

    #[test]
    fn gsf_header_keys_units_and_padding_follow_gwyddion() {
        // Spaces around `=` are optional, unknown keys and blank lines are ignored, units convert.
        let z = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let header = "XRes=3\n  YRes =  2 \n\nTitle = scan µ\nXReal = 6\nYReal=4\nXOffset = 1\n\
                      XYUnits = µm\nZUnits = nm\nDwellTime = 1\n";
        let m = parse_gsf(&p("a.gsf"), &gsf_with(header, &z)).unwrap();
        assert_eq!((m.nx, m.ny), (3, 2));
        assert_eq!(m.z, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let (dx, dy) = m.pixel_size_m.unwrap();
        assert!((dx - 2e-6).abs() < 1e-20 && (dy - 2e-6).abs() < 1e-20);
        assert_eq!(m.z_to_m, Some(1e-9));
        for (unit, f) in [
            ("m", 1.0),
            ("mm", 1e-3),
            ("um", 1e-6),
            ("\u{b5}m", 1e-6),
            ("\u{3bc}m", 1e-6),
            ("nm", 1e-9),
            ("pm", 1e-12),
            ("Å", 1e-10),
            ("Angstrom", 1e-10),
        ] {
            let h = format!("XRes = 2\nYRes = 2\nZUnits = {unit}\n");
            let m = parse_gsf(&p("a.gsf"), &gsf_with(&h, &[0.0; 4])).unwrap();
            assert_eq!(m.z_to_m, Some(f), "{unit}");
            assert_eq!(m.pixel_size_m, None, "no XReal/YReal, no pitch");
        }
        // Only XReal: no pitch is reported.
        let h = "XRes = 2\nYRes = 2\nXReal = 1e-6\n";
        assert_eq!(
            parse_gsf(&p("a.gsf"), &gsf_with(h, &[0.0; 4]))
                .unwrap()
                .pixel_size_m,
            None
        );
        // A header whose length is already a multiple of 4 takes 4 NULs, and a last line without
        // a line feed is read.
        for header in [
            "XRes = 2\nYRes = 2\n",
            "XRes = 2\nYRes = 2",
            "XRes = 2\nYRes = 2\n  ",
        ] {
            let bytes = gsf_with(header, &[1.0; 4]);
            let m = parse_gsf(&p("a.gsf"), &bytes).unwrap();
            assert_eq!(m.z, [1.0; 4], "{header:?}");
        }
    }

    #[test]
    fn gsf_refuses_a_wrong_magic_line() {
        let path = p("scan.gsf");
        fails(
            parse_gsf(&path, b"PK\x03\x04\x14\x00\x00\x00"),
            &path,
            &[
                "not a Gwyddion Simple Field",
                "starts with \"PK\\x03\\x04\\x14\"",
                "expected \"Gwyddion Simple Field 1.0\"",
            ],
        );
        fails(parse_gsf(&path, b""), &path, &["the file is empty"]);
        fails(
            parse_gsf(&path, b"Gwyddion Simple Field 1.0\r\nXRes = 2\r\n"),
            &path,
            &["\\r\\n"],
        );
        fails(
            parse_gsf(&path, b"Gwyddion Simple Field 2.0\nXRes = 2\n"),
            &path,
            &["unsupported", "\"Gwyddion Simple Field 2.0\""],
        );
        fails(
            parse_gsf(&path, b"Gwyddion Simple Field 1.0"),
            &path,
            &["truncated", "right after"],
        );
        fails(
            parse_gsf(&path, b"Gwyddion Simple Field 1.01\n"),
            &path,
            &["is followed by \"1\" instead of a line feed"],
        );
    }

    #[test]
    fn gsf_refuses_bad_header_values() {
        let path = p("scan.gsf");
        let z = [0.0f32; 4];
        let case = |header: &str, parts: &[&str]| {
            fails(parse_gsf(&path, &gsf_with(header, &z)), &path, parts);
        };
        case("YRes = 2\n", &["no XRes"]);
        case("XRes = 2\n", &["no YRes"]);
        case(
            "XRes = 0\nYRes = 2\n",
            &["XRes = 0: a heightmap needs at least 2 × 2 pixels"],
        );
        case("XRes = 2\nYRes = 1\n", &["YRes = 1: a heightmap needs"]);
        case(
            "XRes = -2\nYRes = 2\n",
            &["XRes = -2", "positive whole number"],
        );
        case("XRes = 2.5\nYRes = 2\n", &["XRes = 2.5", "whole number"]);
        case(
            "XRes = 99999999999999999999999\nYRes = 2\n",
            &["XRes = 99999999999999999999999", "too many"],
        );
        case(
            "XRes = 100000\nYRes = 100000\n",
            &["XRes = 100000, YRes = 100000", "more than the 268435456"],
        );
        case(
            "XRes = 2\nYRes = 2\nXReal = wide\n",
            &["XReal = wide: not a number"],
        );
        case(
            "XRes = 2\nYRes = 2\nXReal = -1\nYReal = 1\n",
            &["XReal = -1: the physical width must be finite and positive"],
        );
        case(
            "XRes = 2\nYRes = 2\nXReal = 1\nYReal = 0\n",
            &["YReal = 0: the physical height must be finite and positive"],
        );
        case(
            "XRes = 2\nYRes = 2\nXReal = inf\n",
            &["XReal = inf", "finite and positive"],
        );
        case(
            "XRes = 2\nYRes = 2\nZUnits = V\n",
            &["ZUnits = \"V\": not a length unit", "accepted: m, mm"],
        );
        case(
            "XRes = 2\nYRes = 2\nXYUnits = km\n",
            &["XYUnits = \"km\"", "not a length unit"],
        );
        case(
            "XRes = 2\nYRes = 2\nZUnits = A\n",
            &["ZUnits = A", "ampere", "Å"],
        );
        case(
            "XRes = 2\nYRes = 2\nXRes = 2\n",
            &["XRes is given twice", "lines 2 and 4"],
        );
        case(
            "XRes = 2\nYRes = 2\nthis line has no equals sign\n",
            &["header line 4", "not of the form Key = Value"],
        );
    }

    #[test]
    fn gsf_refuses_bad_padding_truncation_and_trailing_bytes() {
        let path = p("scan.gsf");
        let good = gsf_with("XRes = 2\nYRes = 2\n", &[1.0, 2.0, 3.0, 4.0]);
        let nul = good.iter().position(|&b| b == 0).unwrap();
        let data_start = good.len() - 16;
        assert!(data_start - nul >= 2, "the test needs 2 or more NULs");

        // A non-NUL byte inside the padding.
        let mut bytes = good.clone();
        bytes[nul + 1] = b'x';
        fails(
            parse_gsf(&path, &bytes),
            &path,
            &["bad NUL padding", &format!("byte {} is 0x78", nul + 1)],
        );
        // Data starting right after the NUL instead of at the next multiple of 4: the first data
        // bytes land in the padding.
        let mut bytes = good[..=nul].to_vec();
        bytes.extend_from_slice(&[0x3f; 16]);
        fails(parse_gsf(&path, &bytes), &path, &["bad NUL padding"]);
        // No NUL at all.
        fails(
            parse_gsf(&path, b"Gwyddion Simple Field 1.0\nXRes = 2\nYRes = 2\n"),
            &path,
            &["no NUL terminator"],
        );
        let mut long = GSF_MAGIC.as_bytes().to_vec();
        long.resize(GSF_HEADER_MAX_BYTES + 100, b'\n');
        long.push(0);
        fails(
            parse_gsf(&path, &long),
            &path,
            &["no NUL terminator in the first 65536 bytes"],
        );
        // Truncated data.
        fails(
            parse_gsf(&path, &good[..good.len() - 3]),
            &path,
            &[
                "truncated: the header declares 2 × 2 float32 pixels (16 bytes) but 13 bytes follow it",
            ],
        );
        fails(
            parse_gsf(&path, &good[..nul + 1]),
            &path,
            &["truncated", "inside the NUL padding"],
        );
        // Trailing bytes.
        let mut bytes = good.clone();
        bytes.extend_from_slice(&[0; 5]);
        fails(
            parse_gsf(&path, &bytes),
            &path,
            &["5 trailing bytes after the data"],
        );
    }

    #[test]
    fn infinite_pixels_are_refused_by_position_and_nan_pixels_kept() {
        let path = p("scan.gsf");
        let z = [
            0.0,
            1.0,
            f32::NAN,
            2.0,
            3.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
        ];
        fails(
            parse_gsf(&path, &gsf_with("XRes = 4\nYRes = 2\n", &z)),
            &path,
            &["pixel (1, 1) (column, row) is inf", "finite"],
        );
        let z64 = [0.0, f64::NEG_INFINITY, 1.0, 2.0];
        let npath = p("scan.npy");
        fails(
            parse_npy(&npath, &npy_bytes(2, 2, &z64)),
            &npath,
            &["pixel (1, 0) (column, row) is -inf"],
        );
        let tpath = p("scan.txt");
        fails(
            parse_text(&tpath, b"1 2\n3 inf\n"),
            &tpath,
            &["pixel (1, 1) (column, row) is inf"],
        );
        let m = parse_text(&tpath, b"1 nan\nNaN 4\n").unwrap();
        assert!(m.z[1].is_nan() && m.z[2].is_nan());
        let m = parse_gsf(&path, &gsf_with("XRes = 2\nYRes = 2\n", &[f32::NAN; 4])).unwrap();
        assert!(m.z.iter().all(|v| v.is_nan()));
    }

    #[test]
    fn npy_round_trips_and_is_read_by_npyz() {
        let (nx, ny) = (4, 3);
        let z = ramp(nx, ny);
        let bytes = npy_bytes(nx, ny, &z);
        let header_end = bytes.len() - 8 * nx * ny;
        assert_eq!(header_end % 64, 0);
        assert_eq!(bytes[header_end - 1], b'\n');
        let m = parse_npy(&p("a.npy"), &bytes).unwrap();
        assert_eq!((m.format, m.nx, m.ny), (MapFormat::Npy, nx, ny));
        assert!(same(&m.z, &z));
        assert_eq!((m.pixel_size_m, m.z_to_m), (None, None));
        // An independent reader agrees.
        let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
        assert_eq!(npy.shape(), [ny as u64, nx as u64]);
        let back: Vec<f64> = npy.into_vec().unwrap();
        assert!(same(&back, &z));
    }

    #[test]
    fn npy_reads_float32_fortran_order_big_endian_and_old_headers() {
        let (nx, ny) = (3, 2);
        // Row-major values 0..6: element (row j, column i) = 10 j + i.
        let value = |j: usize, i: usize| (10 * j + i) as f64;
        let expect: Vec<f64> = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| value(j, i)))
            .collect();

        // float32, Fortran order, written by npyz.
        let mut buf = Vec::new();
        {
            use npyz::WriterBuilder;
            let mut w = npyz::WriteOptions::<f32>::new()
                .default_dtype()
                .shape(&[ny as u64, nx as u64])
                .order(npyz::Order::Fortran)
                .writer(&mut buf)
                .begin_nd()
                .unwrap();
            for i in 0..nx {
                for j in 0..ny {
                    w.push(&(value(j, i) as f32)).unwrap();
                }
            }
            w.finish().unwrap();
        }
        let m = parse_npy(&p("f.npy"), &buf).unwrap();
        assert_eq!((m.nx, m.ny), (nx, ny));
        assert_eq!(m.z, expect);

        // Big-endian float64, C order, by hand; a Python 2 header with long integers and
        // double quotes.
        let data: Vec<u8> = expect.iter().flat_map(|v| v.to_be_bytes()).collect();
        let bytes = npy_with(
            "{\"descr\": \">f8\", \"fortran_order\": False, \"shape\": (2L, 3L)}",
            &data,
        );
        assert_eq!(parse_npy(&p("b.npy"), &bytes).unwrap().z, expect);

        // Big-endian float32 in Fortran order, by hand.
        let data: Vec<u8> = (0..nx)
            .flat_map(|i| (0..ny).map(move |j| value(j, i) as f32))
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let bytes = npy_with(
            "{'descr': '>f4', 'fortran_order': True, 'shape': (2, 3), }",
            &data,
        );
        assert_eq!(parse_npy(&p("c.npy"), &bytes).unwrap().z, expect);

        // Format version 2.0 (a 4-byte header length).
        let v1 = npy_bytes(nx, ny, &expect);
        let hlen = u16::from_le_bytes([v1[8], v1[9]]) as usize;
        let mut v2 = NPY_MAGIC.to_vec();
        v2.extend_from_slice(&[2, 0]);
        v2.extend_from_slice(&(hlen as u32).to_le_bytes());
        v2.extend_from_slice(&v1[10..]);
        assert_eq!(parse_npy(&p("v2.npy"), &v2).unwrap().z, expect);
    }

    #[test]
    fn npy_refuses_bad_input() {
        let path = p("scan.npy");
        let four: Vec<u8> = [1.0f64; 4].iter().flat_map(|v| v.to_le_bytes()).collect();
        let case = |bytes: &[u8], parts: &[&str]| fails(parse_npy(&path, bytes), &path, parts);
        case(
            b"\x89PNG\r\n\x1a\n",
            &[
                "not a NumPy .npy file",
                "\\x89PNG",
                "expected \"\\x93NUMPY\"",
            ],
        );
        case(b"", &["the file is empty"]);
        case(b"\x93NUMPY\x01", &["truncated", "preamble"]);
        case(b"\x93NUMPY\x04\x00\x10\x00", &["version 4.0"]);
        case(
            b"\x93NUMPY\x01\x00\x80\x00{'descr'",
            &["truncated", "128-byte header"],
        );
        case(
            &npy_with(
                "{'descr': '<i4', 'fortran_order': False, 'shape': (2, 2), }",
                &[0; 16],
            ),
            &["dtype '<i4' (signed integers)", "2-D float32 or float64"],
        );
        case(
            &npy_with(
                "{'descr': '<c16', 'fortran_order': False, 'shape': (2, 2), }",
                &[0; 64],
            ),
            &["dtype '<c16' (complex numbers)"],
        );
        case(
            &npy_with(
                "{'descr': '|O', 'fortran_order': False, 'shape': (2, 2), }",
                &[0; 32],
            ),
            &["dtype '|O' (Python objects)"],
        );
        case(
            &npy_with(
                "{'descr': '<f2', 'fortran_order': False, 'shape': (2, 2), }",
                &[0; 8],
            ),
            &["dtype '<f2' (16-bit floats)"],
        );
        case(
            &npy_with(
                "{'descr': [('x', '<f8'), ('y', '<f8')], 'fortran_order': False, 'shape': (2,), }",
                &[0; 32],
            ),
            &["structured dtype", "[('x', '<f8'), ('y', '<f8')]"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (4,), }",
                &four,
            ),
            &["shape (4,) is 1-D", "2-D float32 or float64 array"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2, 2), }",
                &four,
            ),
            &["shape (1, 2, 2) is 3-D"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (0, 5), }",
                &[],
            ),
            &["shape (0, 5): a heightmap needs at least 2 × 2 pixels"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (2, -2), }",
                &four,
            ),
            &["shape (2, -2)", "non-negative"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296), }",
                &four,
            ),
            &["more than the 268435456"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }",
                &four[..30],
            ),
            &[
                "truncated: the header declares shape (2, 2) of float64 (32 bytes) but 30 bytes follow it",
            ],
        );
        let mut long = four.clone();
        long.extend_from_slice(&[0; 8]);
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }",
                &long,
            ),
            &["8 trailing bytes after the data"],
        );
        case(
            &npy_with("{'descr': '<f8', 'shape': (2, 2), }", &four),
            &["no 'fortran_order'"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': 0, 'shape': (2, 2), }",
                &four,
            ),
            &["'fortran_order' is 0"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2) ",
                &four,
            ),
            &["not a Python dict literal"],
        );
        case(
            &npy_with(
                "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), } x",
                &four,
            ),
            &["not a Python dict literal", "unexpected \"x\""],
        );
        case(
            &npy_with(&format!("{}{}", "(".repeat(200), ")".repeat(200)), &four),
            &["not a Python dict literal", "nests more than"],
        );
    }

    fn exr_bytes(
        nx: usize,
        ny: usize,
        channels: Vec<::exr::prelude::AnyChannel<::exr::prelude::FlatSamples>>,
    ) -> Vec<u8> {
        use ::exr::prelude::*;
        let layer = Layer::new(
            (nx, ny),
            LayerAttributes::named("height"),
            Encoding::SMALL_LOSSLESS,
            AnyChannels::sort(channels.into()),
        );
        let mut out = Cursor::new(Vec::new());
        Image::from_layer(layer)
            .write()
            .non_parallel()
            .to_buffered(&mut out)
            .unwrap();
        out.into_inner()
    }

    #[test]
    fn exr_with_one_f32_or_f16_channel_reads_back_top_row_first() {
        use ::exr::prelude::*;
        let (nx, ny) = (5, 4);
        let z: Vec<f32> = (0..nx * ny).map(|k| k as f32 * 0.25 - 1.0).collect();
        let bytes = exr_bytes(
            nx,
            ny,
            vec![AnyChannel::new("Z", FlatSamples::F32(z.clone()))],
        );
        let m = parse_exr(&p("a.exr"), &bytes).unwrap();
        assert_eq!((m.format, m.nx, m.ny), (MapFormat::Exr, nx, ny));
        let expect: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
        assert_eq!(m.z, expect, "pixel (i, j) at j * nx + i, row 0 on top");
        assert_eq!((m.pixel_size_m, m.z_to_m), (None, None));

        let h: Vec<f16> = z.iter().map(|&v| f16::from_f32(v)).collect();
        let bytes = exr_bytes(nx, ny, vec![AnyChannel::new("Y", FlatSamples::F16(h))]);
        assert_eq!(parse_exr(&p("a.exr"), &bytes).unwrap().z, expect);
    }

    #[test]
    fn exr_refuses_bad_input() {
        use ::exr::prelude::*;
        let path = p("scan.exr");
        let (nx, ny) = (4, 3);
        let f = |v: f32| FlatSamples::F32(vec![v; nx * ny]);
        let good = exr_bytes(nx, ny, vec![AnyChannel::new("Z", f(1.0))]);
        let rgb = exr_bytes(
            nx,
            ny,
            vec![
                AnyChannel::new("R", f(1.0)),
                AnyChannel::new("G", f(1.0)),
                AnyChannel::new("B", f(1.0)),
            ],
        );
        fails(
            parse_exr(&path, &rgb),
            &path,
            &["3 channels (B, G, R)", "exactly one channel"],
        );
        let u = exr_bytes(
            nx,
            ny,
            vec![AnyChannel::new("Z", FlatSamples::U32(vec![1; nx * ny]))],
        );
        fails(
            parse_exr(&path, &u),
            &path,
            &["channel Z holds u32 samples"],
        );
        let thin = exr_bytes(
            1,
            5,
            vec![AnyChannel::new("Z", FlatSamples::F32(vec![0.0; 5]))],
        );
        fails(
            parse_exr(&path, &thin),
            &path,
            &["the data window is 1 × 5 pixels: a heightmap needs at least 2 × 2 pixels"],
        );
        let mut inf = vec![0.0f32; nx * ny];
        inf[6] = f32::NEG_INFINITY;
        let bytes = exr_bytes(nx, ny, vec![AnyChannel::new("Z", FlatSamples::F32(inf))]);
        fails(
            parse_exr(&path, &bytes),
            &path,
            &["pixel (2, 1) (column, row) is -inf"],
        );
        fails(
            parse_exr(&path, b"GIF89a....."),
            &path,
            &["not an OpenEXR file", "\"GIF89a"],
        );
        fails(parse_exr(&path, &good[..4]), &path, &["truncated"]);
        for cut in [good.len() / 2, good.len() - 1] {
            let m = msg(parse_exr(&path, &good[..cut]), &path);
            assert!(
                m.contains("truncated") || m.contains("not a readable"),
                "{cut}: {m}"
            );
        }
        assert!(parse_exr(&path, &good).is_ok());
    }

    fn png_bytes(image: image::DynamicImage) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        image.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn png16_reads_back_the_raw_integers() {
        let (w, h) = (6u32, 3u32);
        let raw: Vec<u16> = (0..w * h).map(|k| (k * 3000) as u16).collect();
        let image =
            image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(w, h, raw.clone()).unwrap();
        let bytes = png_bytes(image::DynamicImage::ImageLuma16(image));
        let m = parse_png16(&p("a.png"), &bytes).unwrap();
        assert_eq!((m.format, m.nx, m.ny), (MapFormat::Png, 6, 3));
        assert_eq!(m.z, raw.iter().map(|&v| f64::from(v)).collect::<Vec<_>>());
        assert_eq!(m.z[17], 51000.0);
        assert_eq!((m.pixel_size_m, m.z_to_m), (None, None));
    }

    #[test]
    fn png_refuses_bad_input() {
        let path = p("scan.png");
        let rgb = png_bytes(image::DynamicImage::ImageRgb8(image::RgbImage::new(4, 4)));
        fails(
            parse_png16(&path, &rgb),
            &path,
            &["an 8-bit RGB image; a heightmap PNG must be 16-bit grayscale"],
        );
        let gray8 = png_bytes(image::DynamicImage::ImageLuma8(image::GrayImage::new(4, 4)));
        fails(
            parse_png16(&path, &gray8),
            &path,
            &["an 8-bit grayscale image"],
        );
        let rgba16 = png_bytes(image::DynamicImage::ImageRgba16(image::ImageBuffer::new(
            4, 4,
        )));
        fails(parse_png16(&path, &rgba16), &path, &["a 16-bit RGBA image"]);
        let thin = png_bytes(image::DynamicImage::ImageLuma16(image::ImageBuffer::new(
            1, 8,
        )));
        fails(
            parse_png16(&path, &thin),
            &path,
            &["the image is 1 × 8 pixels: a heightmap needs at least 2 × 2 pixels"],
        );
        fails(
            parse_png16(&path, b"GIF89a"),
            &path,
            &["not a PNG", "expected \"\\x89PNG\\r\\n\\x1a\\n\""],
        );
        let raw: Vec<u16> = (0..64 * 64).map(|k| (k * 7919 % 65536) as u16).collect();
        let good = png_bytes(image::DynamicImage::ImageLuma16(
            image::ImageBuffer::from_raw(64, 64, raw).unwrap(),
        ));
        fails(
            parse_png16(&path, &good[..good.len() / 2]),
            &path,
            &["truncated"],
        );
        fails(parse_png16(&path, &good[..20]), &path, &["truncated"]);
        assert!(parse_png16(&path, &good).is_ok());
    }

    #[test]
    fn text_grid_with_comments_and_separators_reads_back() {
        let text = "\u{feff}# Channel: Height\r\n# Width: 3 µm\n\n  1.5e-9\t2 3\r\n4,5,6,\n 7; 8 ;9\n   # end\n";
        let m = parse_text(&p("a.txt"), text.as_bytes()).unwrap();
        assert_eq!((m.format, m.nx, m.ny), (MapFormat::Text, 3, 3));
        assert_eq!(m.z, [1.5e-9, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        assert_eq!((m.pixel_size_m, m.z_to_m), (None, None));
    }

    #[test]
    fn text_refuses_bad_input() {
        let path = p("scan.asc");
        let case = |bytes: &[u8], parts: &[&str]| fails(parse_text(&path, bytes), &path, parts);
        case(b"", &["the file is empty", "at least 2 × 2 pixels"]);
        case(
            b"# only\n# comments\n\n",
            &["only comments", "at least 2 × 2"],
        );
        case(
            b"1 2 3\n",
            &["1 row of 3 values: a heightmap needs at least 2 × 2 pixels"],
        );
        case(b"1\n2\n", &["2 rows of 1 value: a heightmap needs"]);
        case(
            b"# h\n1 2 3\n4 5\n",
            &["line 3 has 2 values but line 2, the first row, has 3"],
        );
        case(
            b"1 2 3\n4 x5 6\n",
            &["line 2, column 2: \"x5\" is not a number"],
        );
        case(b"1,,2\n3,4,5\n", &["line 1, column 2: an empty value"]);
        case(b"1 2\n3 \xff\n", &["not UTF-8", "line 2", "0xff"]);
    }

    /// A tiny linear congruential generator: the same corruptions on every run.
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            self.0 >> 33
        }
    }

    /// Every truncation and `corruptions` seeded single-byte corruptions of `good` give `Ok` or
    /// `Err`, never a panic.
    fn survives(parse: fn(&Path, &[u8]) -> Result<RawHeightmap>, good: &[u8], corruptions: usize) {
        let path = p("fuzz");
        assert!(parse(&path, good).is_ok());
        for len in 0..good.len() {
            let _ = parse(&path, &good[..len]);
        }
        let mut rng = Lcg(0x5eed);
        for _ in 0..corruptions {
            let mut bytes = good.to_vec();
            let at = rng.next() as usize % bytes.len();
            bytes[at] = rng.next() as u8;
            let _ = parse(&path, &bytes);
            // And the same corruption with the file cut short after it.
            let cut = at + rng.next() as usize % (bytes.len() - at);
            let _ = parse(&path, &bytes[..cut]);
        }
    }

    #[test]
    fn readers_never_panic_on_truncated_or_corrupted_files() {
        let z = ramp(4, 3);
        survives(parse_gsf, &gsf_bytes(4, 3, &z, 4e-6, 3e-6), 500);
        survives(parse_npy, &npy_bytes(4, 3, &z), 500);
        survives(parse_text, b"# c\n1 2 3\n4,5,6\n7;8;9\n", 300);
        let f: Vec<f32> = z.iter().map(|&v| v as f32).collect();
        let exr = exr_bytes(
            4,
            3,
            vec![::exr::prelude::AnyChannel::new(
                "Z",
                ::exr::prelude::FlatSamples::F32(f),
            )],
        );
        survives(parse_exr, &exr, 300);
        let raw: Vec<u16> = (0..12).map(|k| k * 5000).collect();
        let png = png_bytes(image::DynamicImage::ImageLuma16(
            image::ImageBuffer::from_raw(4, 3, raw).unwrap(),
        ));
        survives(parse_png16, &png, 300);
    }

    #[test]
    fn read_and_write_by_extension() {
        let dir = tempfile::tempdir().unwrap();
        let (nx, ny) = (4, 3);
        let z = ramp(nx, ny);

        let gsf = dir.path().join("out.gsf");
        write_heightmap(&gsf, nx, ny, &z, 2e-7).unwrap();
        let m = read_heightmap(&gsf).unwrap();
        assert_eq!((m.format, m.nx, m.ny), (MapFormat::Gsf, nx, ny));
        let (dx, dy) = m.pixel_size_m.unwrap();
        assert!((dx / 2e-7 - 1.0).abs() < 1e-12 && (dy / 2e-7 - 1.0).abs() < 1e-12);

        let npy = dir.path().join("OUT.NPY");
        write_heightmap(&npy, nx, ny, &z, 2e-7).unwrap();
        let m = read_heightmap(&npy).unwrap();
        assert_eq!(m.format, MapFormat::Npy);
        assert!(same(&m.z, &z));

        let txt = dir.path().join("grid.dat");
        std::fs::write(&txt, "1 2\n3 4\n").unwrap();
        assert_eq!(read_heightmap(&txt).unwrap().z, [1.0, 2.0, 3.0, 4.0]);

        // Only the writer's temporary-free outputs are left.
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["OUT.NPY", "grid.dat", "out.gsf"]);

        // A missing file is an OS error; an unknown extension a heightmap error.
        let missing = dir.path().join("missing.gsf");
        let err = read_heightmap(&missing).unwrap_err();
        assert!(
            matches!(&err, Error::Io { action: "reading", path, .. } if path == &missing),
            "{err:?}"
        );
        let err = read_heightmap(&dir.path().join("scan.tif")).unwrap_err();
        assert!(matches!(err, Error::Heightmap { .. }), "{err:?}");

        // The writer refuses other extensions and maps the readers would refuse.
        let err = write_heightmap(&dir.path().join("out.png"), nx, ny, &z, 1e-6).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidField { field, expected, .. }
                if field == "--out" && expected == "a .gsf or .npy file name"),
            "{err:?}"
        );
        let enc = |r: Result<()>, part: &str| match r {
            Err(Error::Encode { message, .. }) => {
                assert!(message.contains(part), "{message:?} lacks {part:?}")
            }
            other => panic!("expected Error::Encode, got {other:?}"),
        };
        enc(
            write_heightmap(&gsf, nx, ny, &z[1..], 1e-6),
            "needs 12 values, not 11",
        );
        enc(write_heightmap(&gsf, 1, 12, &z, 1e-6), "at least 2 × 2");
        enc(write_heightmap(&gsf, nx, ny, &z, -1.0), "pixel size -1 m");
        enc(
            write_heightmap(&gsf, nx, ny, &z, f64::NAN),
            "pixel size NaN m",
        );
        let mut big = z.clone();
        big[5] = 1e300;
        enc(
            write_heightmap(&gsf, nx, ny, &big, 1e-6),
            "beyond the range of float32",
        );
        assert!(
            write_heightmap(&npy, nx, ny, &big, 1e-6).is_ok(),
            "float64 holds it"
        );
        big[5] = f64::INFINITY;
        enc(
            write_heightmap(&npy, nx, ny, &big, 1e-6),
            "pixel (1, 1) (column, row) is inf",
        );
    }
}
