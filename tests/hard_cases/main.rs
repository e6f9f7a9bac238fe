//! Hard cases: extreme incidence, roughness and anisotropy, degenerate point sets, rays aimed
//! exactly at vertices and edges or grazing along facets, Fresnel at grazing, and absurd scene
//! values. For every traced case: no NaN or infinity in any output, no leaked or invalid ray,
//! counters that add up, and no more energy out than in; a few cases also check that the
//! result does not depend on the thread count.
//!
//! - `checks.rs`: the properties every case must have, and the runners.
//! - `incidence.rs`: θi 0° to 89.9°, α 1e-300 to 5, anisotropy to 20:1, through the pipeline.
//! - `point_sets.rs`: 3, 4, 10 points, duplicates, collinear points, slivers, lattices.
//! - `single_rays.rs`: rays at vertices and edges, tangential arrivals at facets.
//! - `fresnel_grazing.rs`: conductor and Schlick reflectance at grazing.
//! - `scene_values.rs`: absurd scene values rejected on reading.
//! - `fixed_bugs.rs`: regression tests for the simulator bugs found here and fixed, each with its reproduction.
//!
//! Sizes are small (1 000 to 5 000 points, 2 000 to 20 000 rays) so that the suite runs in
//! seconds; the property tests use a fixed seed, a fixed case count and no failure files, so
//! every run draws the same cases.

#[path = "../common/mod.rs"]
mod common;

mod checks;
mod fixed_bugs;
mod fresnel_grazing;
mod incidence;
mod point_sets;
mod scene_values;
mod single_rays;
