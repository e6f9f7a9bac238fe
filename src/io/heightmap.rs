//! Heightmap files: the readers and encoders ([`crate::surface::mapfile`], re-exported here),
//! the atomic writer, and a scene's surface written as a map ([`write_field`]).

pub use crate::surface::mapfile::*;

use crate::surface::{Heightfield, SurfaceSpec};
use crate::{Error, Result};
use std::path::Path;

/// Writes the map `z` to `path` atomically, in the format its extension names (see
/// [`heightmap_bytes`], which says what is refused; nothing is written then).
pub fn write_heightmap(
    path: &Path,
    nx: usize,
    ny: usize,
    z: &[f64],
    pixel_size_m: f64,
) -> Result<()> {
    let bytes = heightmap_bytes(path, nx, ny, z, pixel_size_m)?;
    crate::io::atomic::write_file_atomic(path, &bytes)
}

/// Largest `--pixels` of [`write_field`]: 8192² float64 values (512 MiB) at most.
pub const MAX_FIELD_PIXELS: usize = 8192;

/// Writes realization `realization` of `spec`'s continuous field (seed `seed`, the scene's)
/// as a `pixels` × `pixels` heightmap sampled at (i, j)/pixels, to `out` (.gsf or .npy,
/// atomically): the tile is one length unit (a .gsf says XReal = YReal = 1 m), heights in the
/// same unit. Read back with `periodize = "periodic"` and `detrend = "none"` it is the same
/// surface, to the map's bilinear interpolation.
pub fn write_field(
    spec: &SurfaceSpec,
    seed: u64,
    realization: usize,
    pixels: usize,
    out: &Path,
) -> Result<()> {
    if !(2..=MAX_FIELD_PIXELS).contains(&pixels) {
        return Err(Error::field(
            "--pixels",
            pixels,
            format!("a whole number from 2 to {MAX_FIELD_PIXELS}"),
        ));
    }
    if realization >= spec.realizations {
        return Err(Error::field(
            "--realization",
            realization,
            format!(
                "an index below surface.realizations ({})",
                spec.realizations
            ),
        ));
    }
    let seed = crate::rng::realization_seed(seed, realization);
    let field = match &spec.heightmap {
        None => Heightfield::gaussian(spec, seed)?,
        Some(map) => crate::surface::heightmap::field(spec, map, seed)?,
    };
    let pts: Vec<[f64; 2]> = (0..pixels * pixels)
        .map(|k| {
            [
                (k % pixels) as f64 / pixels as f64,
                (k / pixels) as f64 / pixels as f64,
            ]
        })
        .collect();
    let z = field.heights(&pts);
    write_heightmap(out, pixels, pixels, &z, 1.0 / pixels as f64)
}
