//! microsurf: a virtual gonioreflectometer for rough mirror surfaces.
//!
//! A random Gaussian heightfield on the unit torus is triangulated (periodic Delaunay), a
//! parallel beam is traced against it with mirror reflection at every facet, and the energy
//! leaving in each outgoing direction is tabulated as a BRDF with standard errors.
//!
//! Conventions: directions point away from the surface in the local frame where the macro
//! normal is +z; `wi` points toward the light, `wo` toward the viewer; argument order is always
//! `(wi, wo)`. θ is polar from +z, φ azimuth from +x. Radians in code, degrees in files.
//!
//! # Using the library
//!
//! A scene (TOML, the same format the command line reads; see docs/scene.md) is parsed and
//! validated by [`scene::Scene::from_toml_str`], run by [`run::pipeline::run`] (on a thread
//! pool of its own) or [`run::pipeline::simulate`] (on the caller's), and its table read
//! through [`report::RunTable`]. [`compare::compare_run`] fits and judges the reference models;
//! [`io::write_run_dir`] writes a run directory and [`io::read::read_run_dir`] reads one back.
//!
//! The entry points are re-exported at the crate root:
//!
//! ```
//! use microsurf::{RunOptions, RunTable, Scene, run};
//!
//! let scene = Scene::from_toml_str(
//!     "[surface]\nalpha = 0.3\npoints = 1024\nrealizations = 2\n\
//!      [beam]\nrays = 4000\ntheta_i_deg = 30\n\
//!      [table]\ntheta_bins = 9\nphi_bins = 12\n",
//!     "example",
//! )?;
//! let report = run(&scene, &RunOptions::default())?.report;
//! let table = RunTable::from_report(&report);
//! let inc = &table.incidents[0];
//! // Every launched ray is accounted for, and a lossless surface reflects at most what it gets.
//! assert!(inc.counters.balanced());
//! assert!(inc.albedo[0] > 0.9 && inc.albedo[0] <= 1.0);
//! // The table is a BRDF per bin (1/sr) with a standard error that includes the tiles.
//! let bin = table.binning.bin_of(glam::DVec3::new(-0.5, 0.0, 0.75f64.sqrt()));
//! assert!(inc.brdf(bin, 0) > 0.0 && inc.stderr(bin, 0) > 0.0);
//! # Ok::<(), microsurf::Error>(())
//! ```
//!
//! A fuller example, comparing the table with a microfacet model, is `examples/library.rs`.
#![forbid(unsafe_code)]
#![deny(rustdoc::broken_intra_doc_links)]
#![warn(missing_docs)]

pub mod analytic;
pub mod compare;
pub mod engine;
mod error;
#[cfg(test)]
pub(crate) mod fixtures;
pub mod fresnel;
pub mod geometry;
pub mod io;
mod numeric;
pub mod plot;
pub mod report;
pub mod run;
pub mod scene;
pub mod stats;
pub mod table;

// Inside the crate the engine's modules are addressed as `crate::mesh` and so on.
use engine::{gonio, mesh, rng, surface, tile, trace};

pub use error::{Error, Result};

// The entry points a library user needs first, at the crate root (the modules keep the rest).
pub use compare::{CompareOptions, Comparison, compare_run};
pub use io::read::read_run_dir;
pub use io::{write_run_dir, write_table_files};
pub use report::{IncidentTable, RunReport, RunTable};
pub use run::pipeline::{RunOptions, RunOutput, run, simulate};
pub use scene::Scene;
