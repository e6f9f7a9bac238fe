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
//! material as isotropic and use φm − φi; an anisotropic one below):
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
//! **Anisotropic surfaces** (αx ≠ αy) need the φi axis: the incident directions must form a
//! grid, every θi at every φi, the φi including 180°. The file's `phi_i` runs over a full turn,
//! from −180° (the 180° tables again) to 180°, as pbrt-v4 requires and Mitsuba 3 reads without
//! folding, through the simulated φi and every 15°: a slice between two simulated φi blends
//! their tables in coordinates relative to φi (the loaders blend slices in absolute
//! half-vector coordinates, which between two far-apart φi would show two lobes). The half
//! vector's azimuth is absolute; `ndf` and `sigma` have 65 φ rows (D from a histogram of 36
//! sectors, σ exact per direction); the θi = 0 slices all hold the mean of the run's θi = 0
//! tables (one direction, whatever its φi).
//!
//! Which runs can be exported: an isotropic surface with one incident direction per θi (any
//! φi; the tables are rotated to φi = 0), or an anisotropic one on a θi × φi grid as above.
//! Directions between the simulated ones are interpolated linearly by the loaders; outside the
//! simulated range they hold the end values, so a run meant for rendering should span θi from
//! 0 to at least 75° (`examples/scenes/render.toml`).

use super::lookup::BrdfLookup;
use crate::report::RunTable;
use crate::{Error, Result};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::io::Write;

const WHAT: &str = "the RGL .bsdf export";

/// Nodes per axis of the `spectra`, `luminance` and `vndf` grids.
pub const NODES: usize = 128;

/// Nodes of the `ndf` and `sigma` grids along θ.
pub const NDF_NODES: usize = 128;

/// D is stored as max(D, NDF_FLOOR · max D) (see the module notes).
pub const NDF_FLOOR: f64 = 0.01;

/// Nodes of the `ndf` and `sigma` grids along φ for an anisotropic surface (5.6° apart).
pub const NDF_PHI_NODES: usize = 65;

/// The facets' NDF and projected area, as functions of the polar angle and azimuth (radians)
/// of ωm and of ωi (for an isotropic surface the caller averages over the azimuth, which is
/// then ignored).
pub struct RglFacets<'a> {
    /// D(θm, φm), normalised so that ∫ D(ωm) cos θm dωm = 1.
    pub ndf: &'a dyn Fn(f64, f64) -> f64,
    /// σ(θi, φi) = ∫ D(ωm) max(0, ωi·ωm) dωm (1 at θi = 0).
    pub sigma: &'a dyn Fn(f64, f64) -> f64,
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

/// The incident grid of the file: θi (ascending, radians), φi (the file's axis, radians) and
/// for each (φi, θi) slot the table's incident directions it blends, with their weights.
struct Grid {
    theta: Vec<f64>,
    phi: Vec<f64>,
    /// `slot[p][t]`: (index into `table.incidents`, weight) pairs.
    slot: Vec<Vec<[(usize, f64); 2]>>,
}

/// Spacing of the φi slices an anisotropic file has at least (degrees).
pub const PHI_STEP_DEG: f64 = 15.0;

/// The grid of an isotropic table: its θi, φi = 0.
fn isotropic_grid(lookup: &BrdfLookup, table: &RunTable) -> Grid {
    let mut order: Vec<usize> = (0..table.incidents.len()).collect();
    order.sort_by(|&a, &b| {
        table.incidents[a]
            .incident
            .theta_i_deg
            .total_cmp(&table.incidents[b].incident.theta_i_deg)
    });
    Grid {
        theta: lookup.theta_i().to_vec(),
        phi: vec![0.0],
        slot: vec![order.into_iter().map(|k| [(k, 1.0), (k, 0.0)]).collect()],
    }
}

/// The grid of an anisotropic table: every θi at every φi, φi including 180°. The file's φi
/// axis runs from −180° to 180° (a full turn, which both loaders need) through the simulated
/// φi and every PHI_STEP_DEG; a slice between two simulated φi blends their tables in
/// coordinates relative to φi (rotate, then blend: exact for an isotropic lobe, where blending
/// in the loaders' absolute half-vector coordinates would show two lobes).
fn anisotropic_grid(table: &RunTable) -> Result<Grid> {
    let signed = |p: f64| if p > 180.0 { p - 360.0 } else { p };
    let mut thetas: Vec<f64> = table
        .incidents
        .iter()
        .map(|r| r.incident.theta_i_deg)
        .collect();
    let mut phis: Vec<f64> = table
        .incidents
        .iter()
        .map(|r| signed(r.incident.phi_i_deg))
        .collect();
    for v in [&mut thetas, &mut phis] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let need = || {
        format!(
            "for {WHAT} of an anisotropic surface: incident directions on a grid, every \
             theta_i at every phi_i, the phi_i including 180 (e.g. `incident` = [θ, φ] for θ in \
             {{0, 30, 60, 80}} and φ in {{0, 90, 180, 270}})"
        )
    };
    if phis.len() < 2 || !phis.contains(&180.0) {
        return Err(Error::field("beam.phi_i_deg", format!("{phis:?}"), need()));
    }
    if table.incidents.len() != thetas.len() * phis.len() {
        return Err(Error::field(
            "beam.incident",
            format!(
                "{} directions for {} theta_i × {} phi_i",
                table.incidents.len(),
                thetas.len(),
                phis.len()
            ),
            need(),
        ));
    }
    let find = |t: f64, p: f64| -> Result<usize> {
        table
            .incidents
            .iter()
            .position(|r| r.incident.theta_i_deg == t && signed(r.incident.phi_i_deg) == p)
            .ok_or_else(|| {
                Error::field(
                    "beam.incident",
                    format!("no direction at theta_i = {t}°, phi_i = {p}°"),
                    need(),
                )
            })
    };
    // The file's φi: the simulated ones, every PHI_STEP_DEG, and −180°.
    let steps = (360.0 / PHI_STEP_DEG).round() as usize;
    let mut axis: Vec<f64> = (0..=steps)
        .map(|k| -180.0 + 360.0 * k as f64 / steps as f64)
        .chain(phis.iter().copied())
        .collect();
    axis.sort_by(f64::total_cmp);
    axis.dedup();
    // The simulated φi around each, periodically (−180° is 180°).
    let around = |p: f64| -> ((f64, f64), f64) {
        let k = phis.partition_point(|&q| q <= p);
        let (a, b) = if k == 0 {
            (phis[phis.len() - 1] - 360.0, phis[0])
        } else if k == phis.len() {
            (phis[k - 1], phis[0] + 360.0)
        } else {
            (phis[k - 1], phis[k])
        };
        let w = if b > a { (p - a) / (b - a) } else { 0.0 };
        (
            (signed(a.rem_euclid(360.0)), signed(b.rem_euclid(360.0))),
            w,
        )
    };
    let mut slot = Vec::with_capacity(axis.len());
    for &p in &axis {
        let ((a, b), w) = around(p);
        let mut row = Vec::with_capacity(thetas.len());
        for &t in &thetas {
            row.push([(find(t, a)?, 1.0 - w), (find(t, b)?, w)]);
        }
        slot.push(row);
    }
    Ok(Grid {
        theta: thetas.iter().map(|t| t.to_radians()).collect(),
        phi: axis.iter().map(|p| p.to_radians()).collect(),
        slot,
    })
}

/// Bilinear interpolation of a `[ny, nx]` grid of float32 node values at (ux, uy) ∈ [0, 1]²,
/// as the loaders evaluate `ndf` and `sigma`.
fn interp2(nodes: &[f32], nx: usize, ux: f64, uy: f64) -> f64 {
    let ny = nodes.len() / nx;
    let row = |y: usize| interp(&nodes[y * nx..(y + 1) * nx], ux);
    let y = uy.clamp(0.0, 1.0) * (ny - 1) as f64;
    let i = (y.floor() as usize).min(ny - 2);
    let t = y - i as f64;
    (1.0 - t) * row(i) + t * row(i + 1)
}

fn phi2u(phi: f64) -> f64 {
    ((phi + PI) / TAU).rem_euclid(1.0)
}

/// Checks that `table` can be written as an RGL file (the channels, and the incident
/// directions for the surface's kind), before its facets are built.
pub fn check_exportable(table: &RunTable) -> Result<()> {
    channel_wavelengths(table.channels())?;
    if table.isotropic() {
        BrdfLookup::new(table, WHAT).map(|_| ())
    } else {
        BrdfLookup::any_surface(table, WHAT)?;
        anisotropic_grid(table).map(|_| ())
    }
}

/// Writes `table` as an RGL tensor file to `w`, with the facets' D and σ from `facets`.
pub fn write_rgl(table: &RunTable, facets: &RglFacets, w: &mut dyn Write) -> Result<()> {
    let isotropic = table.isotropic();
    let (lookup, grid) = if isotropic {
        let l = BrdfLookup::new(table, WHAT)?;
        let g = isotropic_grid(&l, table);
        (l, g)
    } else {
        (
            BrdfLookup::any_surface(table, WHAT)?,
            anisotropic_grid(table)?,
        )
    };
    let waves = channel_wavelengths(table.channels())?;
    let nc = waves.len();
    // The wavelength axis ascends; `chan[j]` is the channel of the j-th wavelength.
    let mut chan: Vec<usize> = (0..nc).collect();
    chan.sort_by(|&a, &b| waves[a].total_cmp(&waves[b]));
    let (nt, np) = (grid.theta.len(), grid.phi.len());
    let n = NODES;

    // D over (θm, φm) and σ over (θi, φi) on their grids, as float32; an isotropic surface's
    // have two equal φ rows (its D is looked up at φm − φi).
    let nphi = if isotropic { 2 } else { NDF_PHI_NODES };
    let node = |k: usize, count: usize| k as f64 / (count - 1) as f64;
    let on_grid = |f: &dyn Fn(f64, f64) -> f64| -> Vec<f64> {
        (0..nphi)
            .flat_map(|j| {
                (0..NDF_NODES).map(move |k| {
                    let u = node(k, NDF_NODES);
                    (u * u * FRAC_PI_2, PI * (2.0 * node(j, nphi) - 1.0))
                })
            })
            .map(|(t, p)| f(t, p))
            .collect()
    };
    let d = on_grid(facets.ndf);
    let d_max = d.iter().fold(0.0_f64, |a, &b| a.max(b));
    if !(d_max.is_finite() && d_max > 0.0) {
        return Err(Error::Encode {
            what: WHAT.into(),
            message: format!("the facets' NDF has no positive finite value (max {d_max})"),
        });
    }
    let ndf: Vec<f32> = d.iter().map(|&v| v.max(NDF_FLOOR * d_max) as f32).collect();
    let sigma: Vec<f32> = on_grid(facets.sigma).iter().map(|&v| v as f32).collect();
    if sigma.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(Error::Encode {
            what: WHAT.into(),
            message: "the facets' projected area is not positive and finite at every θi".into(),
        });
    }

    let slices = np * nt;
    let mut spectra = vec![0.0_f32; slices * nc * n * n];
    let mut luminance = vec![0.0_f32; slices * n * n];
    let (mut f, mut scratch) = (vec![0.0; nc], vec![0.0; nc]);
    for (p, &phi_i) in grid.phi.iter().enumerate() {
        for (t, &theta_i) in grid.theta.iter().enumerate() {
            let k = p * nt + t;
            if !isotropic && theta_i == 0.0 && p > 0 {
                // Normal incidence is one direction whatever φi (the nodes' φm are absolute):
                // the first slice's values, computed once.
                let (from, to) = (t * n * n, k * n * n);
                luminance.copy_within(from..from + n * n, to);
                spectra.copy_within(t * nc * n * n..(t + 1) * nc * n * n, k * nc * n * n);
                continue;
            }
            let wi = crate::geometry::direction(theta_i, phi_i);
            let sigma_i = interp2(&sigma, NDF_NODES, theta2u(theta_i), phi2u(phi_i));
            for y in 0..n {
                // The node's φm: relative to φi for an isotropic file, absolute otherwise.
                let v = node(y, n);
                let phi_m = PI * (2.0 * v - 1.0) + if isotropic { phi_i } else { 0.0 };
                for x in 0..n {
                    let u = node(x, n);
                    let theta_m = u * u * FRAC_PI_2;
                    let m = crate::geometry::direction(theta_m, phi_m);
                    let wo: DVec3 = 2.0 * wi.dot(m) * m - wi;
                    if wo.z <= 0.0 || wi.dot(m) <= 0.0 {
                        continue;
                    }
                    let theta_o = wo.z.min(1.0).acos();
                    let dphi = wo.y.atan2(wo.x) - phi_i;
                    if isotropic {
                        lookup.at_incident_even(t, theta_o, dphi, &mut f, &mut scratch);
                    } else {
                        // Every φi of θi = 0 is one direction: the mean of its tables.
                        let blends: Vec<[(usize, f64); 2]> = if theta_i == 0.0 {
                            grid.slot.iter().map(|row| row[t]).collect()
                        } else {
                            vec![grid.slot[p][t]]
                        };
                        let scale = 1.0 / blends.len() as f64;
                        f.fill(0.0);
                        for pair in blends {
                            for (index, weight) in pair {
                                if weight == 0.0 {
                                    continue;
                                }
                                // At θi = 0 the lobe is fixed to the surface's axes: absolute
                                // φo; elsewhere relative to φi.
                                let d = if theta_i == 0.0 {
                                    let phi_table =
                                        table.incidents[index].incident.phi_i_deg.to_radians();
                                    wo.y.atan2(wo.x) - phi_table
                                } else {
                                    dphi
                                };
                                lookup.at_table(index, theta_o, d, &mut scratch);
                                for (o, v) in f.iter_mut().zip(&scratch) {
                                    *o += scale * weight * v;
                                }
                            }
                        }
                    }
                    let scale = wo.z * 4.0 * sigma_i / interp2(&ndf, NDF_NODES, u, v);
                    let at = y * n + x;
                    let mut mean = 0.0;
                    for (j, &c) in chan.iter().enumerate() {
                        spectra[((k * nc + j) * n) * n + at] = (f[c].max(0.0) * scale) as f32;
                        mean += f[c].max(0.0) / nc as f64;
                    }
                    // f cos θo |dωo/du|, with dωo/dωm = 4 (ωi·ωm) and dωm/du = 2π² u sin θm.
                    let jac = 4.0 * wi.dot(m) * 2.0 * PI * PI * u * theta_m.sin();
                    luminance[k * n * n + at] = (mean * wo.z * jac) as f32;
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
    }
    if spectra.iter().any(|v| !v.is_finite()) {
        return Err(Error::Encode {
            what: WHAT.into(),
            message: "a spectral value is not finite in float32".into(),
        });
    }

    let s = &table.scene.surface;
    let description = format!(
        "microsurf {}: simulated microfacet surface, alpha_x = {}, alpha_y = {}, correlation \
         length {}, {} points, {} realization(s), seed {}, channels {:?}",
        table.version,
        s.alpha_x,
        s.alpha_y,
        s.correlation_length,
        s.points,
        s.realizations,
        table.scene.seed,
        table.channels()
    );
    let (nt64, np64) = (nt as u64, np as u64);
    let (n64, nc64, nd64, nphi64) = (n as u64, nc as u64, NDF_NODES as u64, nphi as u64);
    let sorted_waves: Vec<f32> = chan.iter().map(|&c| waves[c] as f32).collect();
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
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
        f32_field("theta_i", vec![nt64], &f32s(&grid.theta)),
        f32_field("phi_i", vec![np64], &f32s(&grid.phi)),
        f32_field("wavelengths", vec![nc64], &sorted_waves),
        f32_field("ndf", vec![nphi64, nd64], &ndf),
        f32_field("sigma", vec![nphi64, nd64], &sigma),
        f32_field(
            "vndf",
            vec![np64, nt64, n64, n64],
            &vec![1.0; slices * n * n],
        ),
        f32_field("luminance", vec![np64, nt64, n64, n64], &luminance),
        f32_field("spectra", vec![np64, nt64, nc64, n64, n64], &spectra),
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

    /// `t` written with a Beckmann D of α = 0.3 and σ = max(cos θ, 0.05) as the facets'.
    fn write_with_test_facets(t: &RunTable) -> Result<Vec<u8>> {
        let b = beckmann(0.3);
        let d = |t: f64, _: f64| b(t);
        let sigma = |t: f64, _: f64| t.cos().max(0.05);
        let facets = RglFacets {
            ndf: &d,
            sigma: &sigma,
        };
        let mut bytes = Vec::new();
        write_rgl(t, &facets, &mut bytes)?;
        Ok(bytes)
    }

    #[test]
    fn the_file_has_the_loaders_fields_and_a_node_returns_the_table() {
        let t =
            crate::fixtures::tables::synthetic_table(0.3, &[(40.0, 90.0), (0.0, 0.0)], (30, 60));
        let fields = read(&write_with_test_facets(&t).unwrap());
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
    fn an_anisotropic_grid_gets_a_full_turn_of_phi_slices_and_blends_relative_to_phi_i() {
        let incident: Vec<(f64, f64)> = [0.0, 40.0]
            .iter()
            .flat_map(|&t| [0.0, 90.0, 180.0, 270.0].map(|p| (t, p)))
            .collect();
        let t = crate::fixtures::tables::synthetic_anisotropic(0.2, 0.4, &incident, (30, 60));
        let fields = read(&write_with_test_facets(&t).unwrap());
        let get = |name: &str| fields.iter().find(|f| f.0 == name).unwrap();
        let phi: Vec<f32> = get("phi_i")
            .3
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(phi.len(), 25, "every 15° from -180° to 180°");
        assert_eq!(phi[0], -PI as f32);
        assert_eq!(phi[24], PI as f32);
        assert_eq!(get("spectra").2, [25, 2, 1, NODES as u64, NODES as u64]);
        assert_eq!(get("ndf").2, [NDF_PHI_NODES as u64, NDF_NODES as u64]);
        // The slice at φi = 45° blends the 0° and 90° tables half and half, and holds light.
        let spectra: Vec<f32> = get("spectra")
            .3
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let slice = |p: usize| &spectra[(p * 2 + 1) * NODES * NODES..(p * 2 + 2) * NODES * NODES];
        let grid = anisotropic_grid(&t).unwrap();
        let p45 = grid
            .phi
            .iter()
            .position(|&p| (p - 45f64.to_radians()).abs() < 1e-12)
            .unwrap();
        let [(a, wa), (b2, wb)] = grid.slot[p45][1];
        assert_eq!(
            (
                t.incidents[a].incident.phi_i_deg,
                t.incidents[b2].incident.phi_i_deg
            ),
            (0.0, 90.0)
        );
        assert!((wa - 0.5).abs() < 1e-12 && (wb - 0.5).abs() < 1e-12);
        assert!(slice(p45).iter().any(|&v| v > 0.0));
        // A refused grid: a missing (θi, φi) pair.
        let mut holes = incident.clone();
        holes.pop();
        let t = crate::fixtures::tables::synthetic_anisotropic(0.2, 0.4, &holes, (30, 60));
        let e = write_with_test_facets(&t).unwrap_err().to_string();
        assert!(e.contains("beam.incident") && e.contains("grid"), "{e}");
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
