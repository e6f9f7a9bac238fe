//! The table as a MERL BRDF file (`microsurf export RUN_DIR --format merl`), the layout of
//! Matusik et al. (2003), "A data-driven reflectance model", read by the MERL reference reader
//! (`BRDFRead` / `lookup_brdf_val`) and by every renderer that loads the MERL database.
//!
//! **Layout.** Three int32 (90, 90, 180) = the resolutions of (θh, θd, φd), then 3 × 1 458 000
//! float64, channel-planar R, G, B, all little-endian. Cell (ih, id, ip) is at
//! ip + 180 (id + 90 ih), with the reference reader's indices: ih = ⌊√(90 · θh/(π/2) · 90)⌋
//! (square-root spacing, finest at the specular peak), id = ⌊90 θd/(π/2)⌋, ip = ⌊180 φd/π⌋
//! with φd folded into [0, π) (the BRDF of an isotropic, reciprocal surface is unchanged by
//! φd → φd + π). The values are the BRDF divided by the reader's scale factors 1/1500, 1.15/1500
//! and 1.66/1500 for R, G, B, so the reader's product is the BRDF in 1/sr.
//!
//! **How every cell is filled.** At the cell's centre (ih + ½)²/90 degrees in θh, id + ½ in θd
//! and ip + ½ in φd, the half and difference angles give (wi, wo) (φh = 0; the surface is
//! isotropic), and the table is evaluated there by [`super::lookup`]: bilinear between bin
//! centres within a simulated incident direction, even in φo − φi, linear in θi between simulated directions,
//! reciprocity where θ(wi) lies outside the simulated θi range and θ(wo) inside it, and the
//! nearest simulated θi otherwise. A centre whose wi or wo lies below the horizon (possible
//! only at θh + θd > 90°) is evaluated at that direction lowered onto the horizon (θ = 90°,
//! its azimuth kept), so every cell holds a non-negative value and the reader needs no
//! "missing" marker.
//!
//! Channels: r, g, b (any case) go to R, G, B; a single channel goes to all three; other sets
//! are refused. Only isotropic surfaces (MERL has no φh axis).

use super::lookup::BrdfLookup;
use crate::report::RunTable;
use crate::{Error, Result};
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::FRAC_PI_2;
use std::io::Write;

const WHAT: &str = "the MERL .binary export";

/// Resolution in θh.
pub const THETA_H: usize = 90;
/// Resolution in θd.
pub const THETA_D: usize = 90;
/// Resolution in φd over [0, π).
pub const PHI_D: usize = 180;
/// The reader's scale factors: stored value × scale = BRDF (1/sr), for R, G, B.
pub const SCALE: [f64; 3] = [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0];

/// (wi, wo) at the centre of cell (ih, id, ip), with φh = 0.
pub fn cell_directions(ih: usize, id: usize, ip: usize) -> (DVec3, DVec3) {
    let theta_h = ((ih as f64 + 0.5).powi(2) / THETA_H as f64).to_radians();
    let theta_d = (id as f64 + 0.5) / THETA_D as f64 * FRAC_PI_2;
    let phi_d = (ip as f64 + 0.5) / PHI_D as f64 * std::f64::consts::PI;
    let d = crate::geometry::direction(theta_d, phi_d);
    // wi is the difference vector rotated by θh about the binormal (+y); wo its mirror image
    // about the half vector h.
    let (s, c) = theta_h.sin_cos();
    let wi = DVec3::new(d.x * c + d.z * s, d.y, d.z * c - d.x * s);
    let h = DVec3::new(s, 0.0, c);
    let wo = 2.0 * wi.dot(h) * h - wi;
    (wi, wo)
}

/// `w` lowered onto the horizon when it points below it.
fn above(w: DVec3) -> DVec3 {
    if w.z >= 0.0 {
        return w;
    }
    let r = (w.x * w.x + w.y * w.y).sqrt();
    if r == 0.0 {
        DVec3::X
    } else {
        DVec3::new(w.x / r, w.y / r, 0.0)
    }
}

/// The table's channel behind each of R, G, B.
fn rgb_channels(channels: &[String]) -> Result<[usize; 3]> {
    if channels.len() == 1 {
        return Ok([0; 3]);
    }
    let find = |n: &str| channels.iter().position(|c| c.eq_ignore_ascii_case(n));
    match (channels.len(), find("r"), find("g"), find("b")) {
        (3, Some(r), Some(g), Some(b)) => Ok([r, g, b]),
        _ => Err(Error::field(
            "material.channels",
            format!("{channels:?}"),
            format!("for {WHAT}: r, g and b, or a single channel"),
        )),
    }
}

/// Writes `table` as a MERL .binary file to `w`.
pub fn write_merl(table: &RunTable, w: &mut dyn Write) -> Result<()> {
    let lookup = BrdfLookup::new(table, WHAT)?;
    let rgb = rgb_channels(table.channels())?;
    let nc = lookup.channels();
    let cells = THETA_H * THETA_D * PHI_D;
    // One θh slab per task: values[ch][cell].
    let slabs: Vec<Vec<[f64; 3]>> = (0..THETA_H)
        .into_par_iter()
        .map(|ih| {
            let (mut f, mut scratch) = (vec![0.0; nc], vec![0.0; 2 * nc]);
            let mut slab = Vec::with_capacity(THETA_D * PHI_D);
            for id in 0..THETA_D {
                for ip in 0..PHI_D {
                    let (wi, wo) = cell_directions(ih, id, ip);
                    lookup.eval(above(wi), above(wo), &mut f, &mut scratch);
                    slab.push([0, 1, 2].map(|k| f[rgb[k]].max(0.0) / SCALE[k]));
                }
            }
            slab
        })
        .collect();
    let mut out = Vec::with_capacity(12 + 3 * cells * 8);
    for dim in [THETA_H, THETA_D, PHI_D] {
        out.extend_from_slice(&(dim as i32).to_le_bytes());
    }
    for k in 0..3 {
        for slab in &slabs {
            for v in slab {
                if !v[k].is_finite() {
                    return Err(Error::Encode {
                        what: WHAT.into(),
                        message: format!("a value is not finite ({})", v[k]),
                    });
                }
                out.extend_from_slice(&v[k].to_le_bytes());
            }
        }
    }
    w.write_all(&out).map_err(|e| Error::Encode {
        what: WHAT.into(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_centres_give_the_half_and_difference_angles_back() {
        for (ih, id, ip) in [(0, 0, 0), (10, 40, 100), (60, 20, 179), (89, 89, 5)] {
            let (wi, wo) = cell_directions(ih, id, ip);
            let h = (wi + wo).normalize();
            let theta_h = h.z.acos().to_degrees();
            assert_eq!((theta_h * 90.0).sqrt() as usize, ih);
            // The difference angle θd is the angle between wi and h.
            let theta_d = wi.dot(h).acos().to_degrees();
            assert_eq!(theta_d as usize, id, "θd {theta_d}");
        }
    }

    #[test]
    fn the_file_has_the_merl_size_and_a_scaled_value() {
        let t = crate::fixtures::tables::synthetic_table(0.3, &[(0.0, 0.0), (60.0, 0.0)], (30, 60));
        let mut bytes = Vec::new();
        write_merl(&t, &mut bytes).unwrap();
        assert_eq!(bytes.len(), 12 + 3 * 90 * 90 * 180 * 8);
        let dims: Vec<i32> = bytes[..12]
            .chunks(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(dims, [90, 90, 180]);
        // One channel: G = R · 1/1.15 in stored units.
        let at = |ch: usize, i: usize| {
            let o = 12 + (ch * 90 * 90 * 180 + i) * 8;
            f64::from_le_bytes(bytes[o..o + 8].try_into().unwrap())
        };
        let i = 17 + 180 * (30 + 90 * 20);
        assert!((at(1, i) * 1.15 - at(0, i)).abs() < 1e-9 * at(0, i));
        assert!(at(0, i) > 0.0);
    }

    #[test]
    fn other_channel_sets_are_refused() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(rgb_channels(&s(&["b", "g", "r"])).unwrap(), [2, 1, 0]);
        let e = rgb_channels(&s(&["450nm", "550nm"]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("material.channels"), "{e}");
    }
}
