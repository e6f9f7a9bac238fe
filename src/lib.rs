//! microsurf: a virtual gonioreflectometer for rough mirror surfaces.
//!
//! A random Gaussian heightfield on the unit torus is triangulated (periodic Delaunay), a
//! parallel beam is traced against it with mirror reflection at every facet, and the energy
//! leaving in each outgoing direction is tabulated as a BRDF with standard errors.
//!
//! Conventions: directions point away from the surface in the local frame where the macro
//! normal is +z; `wi` points toward the light, `wo` toward the viewer; argument order is always
//! `(wi, wo)`. θ is polar from +z, φ azimuth from +x. Radians in code, degrees in files.
#![forbid(unsafe_code)]
#![deny(rustdoc::broken_intra_doc_links)]
#![warn(missing_docs)]

pub mod analytic;
pub mod compare;
pub mod error;
#[cfg(test)]
pub(crate) mod fixtures;
pub mod fresnel;
pub mod geometry;
pub mod gonio;
pub mod io;
pub mod mesh;
pub mod numeric;
pub mod plot;
pub mod report;
pub mod rng;
pub mod run;
pub mod scene;
pub mod stats;
pub mod surface;
pub mod table;
pub mod tile;
pub mod trace;

pub use error::{Error, Result};
