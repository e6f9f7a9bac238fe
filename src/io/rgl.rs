//! The table as an RGL measured-BSDF tensor file (`microsurf export RUN_DIR --format rgl`), the
//! format of Dupuy and Jakob (2018), "An adaptive parameterization for efficient material
//! acquisition and rendering", read by Mitsuba 3's `measured` plugin and pbrt-v4's `measured`
//! material.
//!
//! **Container.** The magic `tensor_file\0`, version 1.0 (two bytes), the field count (u32),
//! then per field its name (u16 length, UTF-8), rank (u16), dtype (u8: 1 = uint8,
//! 10 = float32), data offset (u64) and shape (u64 each); the data follow, each field aligned
//! to 8 bytes. All little-endian.
//!
//! **Fields**, for an isotropic surface (`phi_i` has one entry, so both loaders treat the
//! material as isotropic and use φm − φi):
//!
//! | field | shape | content |
//! |---|---|---|
//! | `description` | \[bytes\] | `microsurf <version>`, the surface and the seed |
//! | `jacobian` | \[1\] | 1: `spectra` is divided by D(ωm)/(4σ(ωi)), as in the published files |
//! | `theta_i` | \[nθi\] | the run's incident polar angles, ascending, radians |
//! | `phi_i` | \[1\] | 0 |
//! | `wavelengths` | \[nλ\] | nm, from the channel names (below) |
//! | `ndf` | \[2, 128\] | D(θm) of the facets at u = √(2θm/π) = k/127 (two equal φ rows) |
//! | `sigma` | \[2, 128\] | σ(θi) = ∫ D(ωm) max(0, ωi·ωm) dωm of the facets, same grid |
//! | `vndf` | \[1, nθi, 128, 128\] | 1 everywhere: the identity warp (below) |
//! | `luminance` | \[1, nθi, 128, 128\] | the mean over channels of f cos θo dωo/du, for sampling |
//! | `spectra` | \[1, nθi, nλ, 128, 128\] | f cos θo · 4σ(θi) / D(θm), per node and wavelength |
//!
//! **Parameterization.** A node (x, y) of the 128 × 128 grid is the half vector ωm of polar
//! angle θm = (π/2)(x/127)² and azimuth φm − φi = π(2y/127 − 1); ωo is ωi reflected about ωm
//! (the loaders' own mapping); the node holds the table's value there, even in φo − φi and at
//! θi = 0 averaged over φo ([`super::lookup`]). The published files warp this grid by the measured VNDF so that
//! nodes crowd into the lobe; here `vndf` is constant, which makes the loaders' warp the
//! identity, so the grid is uniform in (√θm, φm) — already fine at the specular peak (0.3° in
//! θm at θm = 1°, 1.6° at 30°) — and the node values are exact: at a node the loaders return
//! the table's interpolated BRDF ([`super::lookup`]) to float32 rounding. A node whose ωo lies
//! below the horizon holds 0.
//!
//! **D and σ** are what the facets give ([`RglFacets`]). The loaders multiply `spectra` by
//! D(ωm)/(4σ(ωi)) between nodes too, so where D falls by orders of magnitude from node to node
//! while the BRDF does not (multiply scattered light at steep half vectors) the product would
//! overshoot between nodes; D is therefore floored at [`NDF_FLOOR`] of its peak. The floor
//! changes no node value, only how the loaders interpolate between nodes.
//!
//! **Channels → wavelengths.** `r`, `g`, `b` (any case) become 612, 549 and 465 nm; names such
//! as `550nm` their number; a single channel of any name becomes 550 nm (the loaders hold the
//! end values beyond the range, so one channel is grey). Any other set is refused.
//!
//! Which runs can be exported: an isotropic surface (αx = αy) and one incident direction per
//! θi (any φi; the tables are rotated to φi = 0). Directions between the simulated θi are
//! interpolated linearly by the loaders; outside the simulated range they hold the end values,
//! so a run meant for rendering should span θi from 0 to at least 75°
//! (`examples/scenes/render.toml`).

use super::lookup::BrdfLookup;
use crate::report::RunTable;
use crate::{Error, Result};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, PI};
use std::io::Write;

const WHAT: &str = "the RGL .bsdf export";

/// Nodes per axis of the `spectra`, `luminance` and `vndf` grids.
pub const NODES: usize = 128;

/// Nodes of the `ndf` and `sigma` grids along θ.
pub const NDF_NODES: usize = 128;

/// D is stored as max(D, NDF_FLOOR · max D) (see the module notes).
pub const NDF_FLOOR: f64 = 0.01;

/// The facets' NDF and projected area, as functions of the polar angle (radians) of ωm and of
/// ωi (isotropic: averaged over the azimuth by the caller).
pub struct RglFacets<'a> {
    /// D(θm), normalised so that ∫ D(ωm) cos θm dωm = 1.
    pub ndf: &'a dyn Fn(f64) -> f64,
    /// σ(θi) = ∫ D(ωm) max(0, ωi·ωm) dωm (1 at θi = 0).
    pub sigma: &'a dyn Fn(f64) -> f64,
}

/// The wavelengths (nm) of the channels, in the channels' order; refuses a set that has none.
pub fn channel_wavelengths(channels: &[String]) -> Result<Vec<f64>> {
    if channels.len() == 1 {
        return Ok(vec![550.0]);
    }
    let of = |name: &str| -> Option<f64> {
        match name.to_ascii_lowercase().as_str() {
            "r" => Some(612.0),
            "g" => Some(549.0),
            "b" => Some(465.0),
            n => n
                .strip_suffix("nm")
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite() && *v > 0.0),
        }
    };
    let w: Option<Vec<f64>> = channels.iter().map(|c| of(c)).collect();
    let w = w.ok_or_else(|| {
        Error::field(
            "material.channels",
            format!("{channels:?}"),
            format!(
                "for {WHAT}: r, g, b, or wavelengths named like \"550nm\", or a single channel"
            ),
        )
    })?;
    let mut sorted = w.clone();
    sorted.sort_by(f64::total_cmp);
    if sorted.windows(2).any(|p| p[0] == p[1]) {
        return Err(Error::field(
            "material.channels",
            format!("{channels:?}"),
            format!("for {WHAT}: channels at distinct wavelengths"),
        ));
    }
    Ok(w)
}

fn theta2u(theta: f64) -> f64 {
    (theta * 2.0 / PI).max(0.0).sqrt()
}

/// Linear interpolation of float32 node values at u ∈ [0, 1], as the loaders evaluate them.
fn interp(nodes: &[f32], u: f64) -> f64 {
    let x = u.clamp(0.0, 1.0) * (nodes.len() - 1) as f64;
    let i = (x.floor() as usize).min(nodes.len() - 2);
    let t = x - i as f64;
    (1.0 - t) * nodes[i] as f64 + t * nodes[i + 1] as f64
}

/// One field of a tensor file.
struct Field {
    name: &'static str,
    dtype: u8,
    shape: Vec<u64>,
    data: Vec<u8>,
}

fn f32_field(name: &'static str, shape: Vec<u64>, v: &[f32]) -> Field {
    debug_assert_eq!(shape.iter().product::<u64>() as usize, v.len());
    Field {
        name,
        dtype: 10,
        shape,
        data: v.iter().flat_map(|x| x.to_le_bytes()).collect(),
    }
}

/// Writes the fields as a tensor file.
fn write_tensor_file(fields: &[Field], w: &mut dyn Write) -> std::io::Result<()> {
    let header: usize = 12
        + 2
        + 4
        + fields
            .iter()
            .map(|f| 2 + f.name.len() + 2 + 1 + 8 + 8 * f.shape.len())
            .sum::<usize>();
    let align = |x: usize| x.div_ceil(8) * 8;
    let mut offsets = Vec::with_capacity(fields.len());
    let mut at = align(header);
    for f in fields {
        offsets.push(at);
        at = align(at + f.data.len());
    }
    let mut out = Vec::with_capacity(at);
    out.extend_from_slice(b"tensor_file\0");
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(fields.len() as u32).to_le_bytes());
    for (f, &off) in fields.iter().zip(&offsets) {
        out.extend_from_slice(&(f.name.len() as u16).to_le_bytes());
        out.extend_from_slice(f.name.as_bytes());
        out.extend_from_slice(&(f.shape.len() as u16).to_le_bytes());
        out.push(f.dtype);
        out.extend_from_slice(&(off as u64).to_le_bytes());
        for s in &f.shape {
            out.extend_from_slice(&s.to_le_bytes());
        }
    }
    for (f, &off) in fields.iter().zip(&offsets) {
        out.resize(off, 0);
        out.extend_from_slice(&f.data);
    }
    out.resize(at, 0);
    w.write_all(&out)
}

/// Writes `table` as an RGL tensor file to `w`, with the facets' D and σ from `facets`.
pub fn write_rgl(table: &RunTable, facets: &RglFacets, w: &mut dyn Write) -> Result<()> {
    let lookup = BrdfLookup::new(table, WHAT)?;
    let waves = channel_wavelengths(table.channels())?;
    let nc = waves.len();
    // The wavelength axis ascends; `chan[j]` is the channel of the j-th wavelength.
    let mut chan: Vec<usize> = (0..nc).collect();
    chan.sort_by(|&a, &b| waves[a].total_cmp(&waves[b]));
    let ni = lookup.theta_i().len();
    let n = NODES;

    // D and σ on their grids (two equal φ rows each), as float32.
    let node_theta = |k: usize, count: usize| {
        let u = k as f64 / (count - 1) as f64;
        u * u * FRAC_PI_2
    };
    let d: Vec<f64> = (0..NDF_NODES)
        .map(|k| (facets.ndf)(node_theta(k, NDF_NODES)))
        .collect();
    let d_max = d.iter().fold(0.0_f64, |a, &b| a.max(b));
    if !(d_max.is_finite() && d_max > 0.0) {
        return Err(Error::Encode {
            what: WHAT.into(),
            message: format!("the facets' NDF has no positive finite value (max {d_max})"),
        });
    }
    let ndf: Vec<f32> = d.iter().map(|&v| v.max(NDF_FLOOR * d_max) as f32).collect();
    let sigma: Vec<f32> = (0..NDF_NODES)
        .map(|k| (facets.sigma)(node_theta(k, NDF_NODES)) as f32)
        .collect();
    if sigma.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(Error::Encode {
            what: WHAT.into(),
            message: "the facets' projected area is not positive and finite at every θi".into(),
        });
    }

    let mut spectra = vec![0.0_f32; ni * nc * n * n];
    let mut luminance = vec![0.0_f32; ni * n * n];
    let (mut f, mut scratch) = (vec![0.0; nc], vec![0.0; nc]);
    for (k, &ti) in lookup.theta_i().iter().enumerate() {
        let wi = crate::geometry::direction(ti, 0.0);
        let sigma_i = interp(&sigma, theta2u(ti));
        for y in 0..n {
            let phi_m = PI * (2.0 * y as f64 / (n - 1) as f64 - 1.0);
            for x in 0..n {
                let u = x as f64 / (n - 1) as f64;
                let theta_m = u * u * FRAC_PI_2;
                let m = crate::geometry::direction(theta_m, phi_m);
                let wo: DVec3 = 2.0 * wi.dot(m) * m - wi;
                if wo.z <= 0.0 || wi.dot(m) <= 0.0 {
                    continue;
                }
                let theta_o = wo.z.min(1.0).acos();
                lookup.at_incident_even(k, theta_o, wo.y.atan2(wo.x), &mut f, &mut scratch);
                let scale = wo.z * 4.0 * sigma_i / interp(&ndf, u);
                let node = y * n + x;
                let mut mean = 0.0;
                for (j, &c) in chan.iter().enumerate() {
                    let v = f[c].max(0.0) * scale;
                    spectra[((k * nc + j) * n) * n + node] = v as f32;
                    mean += f[c].max(0.0) / nc as f64;
                }
                // f cos θo |dωo/du|, with dωo/dωm = 4 (ωi·ωm) and dωm/du = 2π² u sin θm.
                let jac = 4.0 * wi.dot(m) * 2.0 * PI * PI * u * theta_m.sin();
                luminance[k * n * n + node] = (mean * wo.z * jac) as f32;
            }
        }
        // Sampling must reach every node where the BRDF is not zero.
        let lum = &mut luminance[k * n * n..(k + 1) * n * n];
        let top = lum.iter().fold(0.0_f32, |a, &b| a.max(b));
        if top > 0.0 {
            for v in lum.iter_mut() {
                *v = v.max(1e-6 * top);
            }
        } else {
            lum.fill(1.0);
        }
    }
    if spectra.iter().any(|v| !v.is_finite()) {
        return Err(Error::Encode {
            what: WHAT.into(),
            message: "a spectral value is not finite in float32".into(),
        });
    }

    let s = &table.scene.surface;
    let description = format!(
        "microsurf {}: simulated microfacet surface, alpha = {}, correlation length {}, {} \
         points, {} realization(s), seed {}, channels {:?}",
        table.version,
        s.alpha_x,
        s.correlation_length,
        s.points,
        s.realizations,
        table.scene.seed,
        table.channels()
    );
    let ni64 = ni as u64;
    let (n64, nc64, nd64) = (n as u64, nc as u64, NDF_NODES as u64);
    let two_rows = |v: &[f32]| [v, v].concat();
    let mut sorted_waves: Vec<f32> = chan.iter().map(|&c| waves[c] as f32).collect();
    sorted_waves.dedup();
    let fields = vec![
        Field {
            name: "description",
            dtype: 1,
            shape: vec![description.len() as u64],
            data: description.into_bytes(),
        },
        Field {
            name: "jacobian",
            dtype: 1,
            shape: vec![1],
            data: vec![1],
        },
        f32_field(
            "theta_i",
            vec![ni64],
            &lookup
                .theta_i()
                .iter()
                .map(|&t| t as f32)
                .collect::<Vec<_>>(),
        ),
        f32_field("phi_i", vec![1], &[0.0]),
        f32_field("wavelengths", vec![nc64], &sorted_waves),
        f32_field("ndf", vec![2, nd64], &two_rows(&ndf)),
        f32_field("sigma", vec![2, nd64], &two_rows(&sigma)),
        f32_field("vndf", vec![1, ni64, n64, n64], &vec![1.0; ni * n * n]),
        f32_field("luminance", vec![1, ni64, n64, n64], &luminance),
        f32_field("spectra", vec![1, ni64, nc64, n64, n64], &spectra),
    ];
    write_tensor_file(&fields, w).map_err(|e| Error::Encode {
        what: WHAT.into(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads a tensor file back: name → (dtype, shape, bytes).
    fn read(bytes: &[u8]) -> Vec<(String, u8, Vec<u64>, Vec<u8>)> {
        assert_eq!(&bytes[..12], b"tensor_file\0");
        assert_eq!(&bytes[12..14], &[1, 0]);
        let n = u32::from_le_bytes(bytes[14..18].try_into().unwrap());
        let mut at = 18;
        let mut take = |k: usize| {
            let s = &bytes[at..at + k];
            at += k;
            s.to_vec()
        };
        let mut out = Vec::new();
        for _ in 0..n {
            let len = u16::from_le_bytes(take(2).try_into().unwrap()) as usize;
            let name = String::from_utf8(take(len)).unwrap();
            let rank = u16::from_le_bytes(take(2).try_into().unwrap()) as usize;
            let dtype = take(1)[0];
            let off = u64::from_le_bytes(take(8).try_into().unwrap()) as usize;
            let shape: Vec<u64> = (0..rank)
                .map(|_| u64::from_le_bytes(take(8).try_into().unwrap()))
                .collect();
            let size = if dtype == 10 { 4 } else { 1 };
            let count = shape.iter().product::<u64>() as usize;
            assert_eq!(off % 8, 0, "{name} is aligned");
            out.push((name, dtype, shape, bytes[off..off + count * size].to_vec()));
        }
        out
    }

    fn beckmann(alpha: f64) -> impl Fn(f64) -> f64 {
        move |t: f64| {
            let c = t.cos();
            let t2 = t.tan().powi(2);
            (-t2 / (alpha * alpha)).exp() / (PI * alpha * alpha * c.powi(4))
        }
    }

    #[test]
    fn the_file_has_the_loaders_fields_and_a_node_returns_the_table() {
        let t =
            crate::fixtures::tables::synthetic_table(0.3, &[(40.0, 90.0), (0.0, 0.0)], (30, 60));
        let d = beckmann(0.3);
        let sigma = |t: f64| t.cos().max(0.05);
        let facets = RglFacets {
            ndf: &d,
            sigma: &sigma,
        };
        let mut bytes = Vec::new();
        write_rgl(&t, &facets, &mut bytes).unwrap();
        let fields = read(&bytes);
        let names: Vec<&str> = fields.iter().map(|f| f.0.as_str()).collect();
        assert_eq!(
            names,
            [
                "description",
                "jacobian",
                "theta_i",
                "phi_i",
                "wavelengths",
                "ndf",
                "sigma",
                "vndf",
                "luminance",
                "spectra"
            ]
        );
        let get = |name: &str| fields.iter().find(|f| f.0 == name).unwrap();
        let f32s = |b: &[u8]| -> Vec<f32> {
            b.chunks(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        let theta_i = f32s(&get("theta_i").3);
        assert_eq!(theta_i, [0.0, 40f64.to_radians() as f32], "ascending θi");
        assert_eq!(get("spectra").2, [1, 2, 1, NODES as u64, NODES as u64]);
        // A node, decoded as the loaders do: f = spectra · D / (4 σ cos θo).
        let spectra = f32s(&get("spectra").3);
        let ndf = f32s(&get("ndf").3)[..NDF_NODES].to_vec();
        let sig = f32s(&get("sigma").3)[..NDF_NODES].to_vec();
        let (x, y) = (20usize, 90usize);
        let u = x as f64 / (NODES - 1) as f64;
        let (tm, pm) = (
            u * u * FRAC_PI_2,
            PI * (2.0 * y as f64 / (NODES - 1) as f64 - 1.0),
        );
        let ti = 40f64.to_radians();
        let wi = crate::geometry::direction(ti, 0.0);
        let m = crate::geometry::direction(tm, pm);
        let wo = 2.0 * wi.dot(m) * m - wi;
        let s = spectra[NODES * NODES + y * NODES + x] as f64;
        let got = s * interp(&ndf, u) / (4.0 * interp(&sig, theta2u(ti)) * wo.z);
        let lookup = BrdfLookup::new(&t, "t").unwrap();
        let (mut want, mut scratch) = ([0.0], [0.0]);
        lookup.at_incident_even(1, wo.z.acos(), wo.y.atan2(wo.x), &mut want, &mut scratch);
        assert!(
            (got - want[0]).abs() < 1e-5 * want[0],
            "node gives {got}, the table {}",
            want[0]
        );
    }

    #[test]
    fn channel_names_map_to_wavelengths_or_are_refused() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(
            channel_wavelengths(&s(&["r", "G", "b"])).unwrap(),
            [612.0, 549.0, 465.0]
        );
        assert_eq!(
            channel_wavelengths(&s(&["450nm", "650nm"])).unwrap(),
            [450.0, 650.0]
        );
        assert_eq!(channel_wavelengths(&s(&["grey"])).unwrap(), [550.0]);
        let e = channel_wavelengths(&s(&["a", "b"]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("material.channels") && e.contains("550nm"),
            "{e}"
        );
    }
}
