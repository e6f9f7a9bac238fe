//! The simulation engine, in the order a run uses it: [`surface`] synthesises a periodic Gaussian
//! heightfield and its sample points, [`mesh`] triangulates them on the torus, [`tile`] builds
//! both into a [`tile::Surface`] with its statistics, [`trace`] finds where rays hit it,
//! [`gonio`] shoots the beam and follows every path into a [`crate::table::Tally`], and [`rng`]
//! gives every random stream its own reproducible seed.
//!
//! Most users need none of this directly: [`crate::run`](mod@crate::run) drives it from a [`crate::Scene`].
//! It is public for experiments on a mesh of one's own (tracing it, timing it, comparing it with
//! another tracer), as the benches and the tests do.

pub mod gonio;
pub mod mesh;
pub mod rng;
pub mod surface;
pub mod tile;
pub mod trace;
