//! `microsurf export`: a run directory's table in the formats other tools read. The formats
//! live in io ([`crate::io::npz`], [`crate::io::rgl`], [`crate::io::merl`]); this layer adds
//! what a format needs beyond the table: the RGL file's NDF and projected area come from the
//! run's own facets, re-synthesised from its scene (every realization, from the seeds in
//! run.json).

use crate::analytic::measured::{HistogramSpec, MeasuredNdf, ThetaSpacing};
use crate::geometry::direction;
use crate::report::RunTable;
use crate::tile::build_surface;
use crate::{Error, Result};
use glam::DVec3;
use std::f64::consts::TAU;

/// The formats `export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// NumPy .npz ([`crate::io::npz`]).
    Npz,
    /// The RGL measured-BSDF tensor file of Mitsuba 3 and pbrt-v4 ([`crate::io::rgl`]).
    Rgl,
    /// MERL .binary ([`crate::io::merl`]).
    Merl,
}

/// The facets' NDF histogram behind the RGL file's `ndf`: rings of equal projected area
/// ([`ThetaSpacing::EqualArea`]), between MIN_RINGS and MAX_RINGS of them, FACETS_PER_BIN
/// facets per bin on average.
const MIN_RINGS: usize = 8;
const MAX_RINGS: usize = 180;
const FACETS_PER_BIN: usize = 256;

/// Sectors of the facets' NDF histogram of an anisotropic surface (10° each).
const NDF_SECTORS: usize = 36;

/// Azimuths the projected area σ(θi) is averaged over (an isotropic surface's σ depends on θi
/// alone; one tile's facets are isotropic only statistically).
const SIGMA_AZIMUTHS: usize = 32;

/// The bytes of `table` in `format`.
pub fn export(table: &RunTable, format: Format) -> Result<Vec<u8>> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    match format {
        Format::Npz => crate::io::npz::write_npz(table, &mut bytes)?,
        Format::Merl => crate::io::merl::write_merl(table, &mut bytes)?,
        Format::Rgl => {
            // Refuse what the file cannot hold before building any surface.
            crate::io::rgl::check_exportable(table)?;
            let isotropic = table.isotropic();
            let ndf = facet_ndf(table, if isotropic { 1 } else { NDF_SECTORS })?;
            let d = |theta: f64, phi: f64| density(&ndf, theta, phi);
            let sigma = |theta: f64, phi: f64| {
                if isotropic {
                    (0..SIGMA_AZIMUTHS)
                        .map(|k| {
                            let p = TAU * k as f64 / SIGMA_AZIMUTHS as f64;
                            ndf.projected_area(direction(theta, p))
                        })
                        .sum::<f64>()
                        / SIGMA_AZIMUTHS as f64
                } else {
                    ndf.projected_area(direction(theta, phi))
                }
            };
            let facets = crate::io::rgl::RglFacets {
                ndf: &d,
                sigma: &sigma,
            };
            crate::io::rgl::write_rgl(table, &facets, &mut bytes)?;
        }
    }
    Ok(bytes.into_inner())
}

/// The NDF histogram (`sectors` φm bins; 1 is isotropic) of the facets of every realization of
/// `table`'s run.
fn facet_ndf(table: &RunTable, sectors: usize) -> Result<MeasuredNdf> {
    let mut facets: Vec<(DVec3, f64)> = Vec::new();
    let seeds: Vec<u64> = if table.ensemble.members.is_empty() {
        vec![table.scene.seed]
    } else {
        table.ensemble.members.iter().map(|m| m.seed).collect()
    };
    for seed in seeds {
        let surface = build_surface(&table.scene.surface, seed)?;
        facets.extend(crate::compare::mesh_facets(&surface.mesh));
    }
    // Rings of equal projected area for a Beckmann surface of the facets' α, as many as keep
    // FACETS_PER_BIN facets in each (θ, φ) bin on average: the loaders multiply by D between
    // nodes, so a noisy D would add noise there.
    let rings = (facets.len() / (FACETS_PER_BIN * sectors)).clamp(MIN_RINGS, MAX_RINGS);
    let spec = HistogramSpec::anisotropic(rings, sectors).with_spacing(ThetaSpacing::EqualArea);
    MeasuredNdf::new(&facets, spec).map_err(|e| Error::Encode {
        what: "the RGL .bsdf export".into(),
        message: format!("the facets' NDF: {e}"),
    })
}

/// D of the histogram at (θ, φ): linear between ring centres in θ (the end rings' values
/// beyond the first and last centres) and, with more than one sector, between sector centres
/// in φ (periodically).
fn density(ndf: &MeasuredNdf, theta: f64, phi: f64) -> f64 {
    let edges = ndf.theta_edges();
    let rings = edges.len() - 1;
    let sectors = ndf.spec().phi_bins;
    let centre = |k: usize| (edges[k] + edges[k + 1]) / 2.0;
    // (ring, weight) pairs along θ.
    let along_theta: [(usize, f64); 2] = if theta <= centre(0) {
        [(0, 1.0), (0, 0.0)]
    } else if theta >= centre(rings - 1) {
        [(rings - 1, 1.0), (rings - 1, 0.0)]
    } else {
        let k = (0..rings - 1)
            .find(|&k| theta < centre(k + 1))
            .unwrap_or(rings - 2);
        let t = (theta - centre(k)) / (centre(k + 1) - centre(k));
        [(k, 1.0 - t), (k + 1, t)]
    };
    let x = phi.rem_euclid(TAU) / TAU * sectors as f64 - 0.5;
    let x0 = x.floor();
    let w = x - x0;
    let s0 = (x0 as i64).rem_euclid(sectors as i64) as usize;
    let s1 = (s0 + 1) % sectors;
    along_theta
        .iter()
        .map(|&(ring, wt)| {
            wt * ((1.0 - w) * ndf.bin_density(ring * sectors + s0)
                + w * ndf.bin_density(ring * sectors + s1))
        })
        .sum()
}
