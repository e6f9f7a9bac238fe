//! `microsurf export`: a run directory's table in the formats other tools read. The formats
//! live in io ([`crate::io::npz`], [`crate::io::rgl`], [`crate::io::merl`]); this layer adds
//! what a format needs beyond the table: the RGL file's NDF and projected area come from the
//! run's own facets, re-synthesised from its scene (every realization, from the seeds in
//! run.json).

use crate::analytic::measured::{HistogramSpec, MeasuredNdf};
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

/// Rings of the facets' NDF histogram behind the RGL file's `ndf` (0.5° each).
const NDF_RINGS: usize = 180;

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
            crate::io::lookup::BrdfLookup::new(table, "the RGL .bsdf export")?;
            crate::io::rgl::channel_wavelengths(table.channels())?;
            let ndf = facet_ndf(table)?;
            let d = |theta: f64| ring_density(&ndf, theta);
            let sigma = |theta: f64| {
                (0..SIGMA_AZIMUTHS)
                    .map(|k| {
                        ndf.projected_area(direction(theta, TAU * k as f64 / SIGMA_AZIMUTHS as f64))
                    })
                    .sum::<f64>()
                    / SIGMA_AZIMUTHS as f64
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

/// The isotropic NDF histogram of the facets of every realization of `table`'s run.
fn facet_ndf(table: &RunTable) -> Result<MeasuredNdf> {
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
    MeasuredNdf::new(&facets, HistogramSpec::isotropic(NDF_RINGS)).map_err(|e| Error::Encode {
        what: "the RGL .bsdf export".into(),
        message: format!("the facets' NDF: {e}"),
    })
}

/// D at polar angle `theta` of an isotropic histogram: linear between ring centres, the end
/// rings' values beyond the first and last centres.
fn ring_density(ndf: &MeasuredNdf, theta: f64) -> f64 {
    let edges = ndf.theta_edges();
    let n = edges.len() - 1;
    let centre = |k: usize| (edges[k] + edges[k + 1]) / 2.0;
    if theta <= centre(0) {
        return ndf.bin_density(0);
    }
    if theta >= centre(n - 1) {
        return ndf.bin_density(n - 1);
    }
    let k = (0..n - 1).find(|&k| theta < centre(k + 1)).unwrap_or(n - 2);
    let t = (theta - centre(k)) / (centre(k + 1) - centre(k));
    (1.0 - t) * ndf.bin_density(k) + t * ndf.bin_density(k + 1)
}
