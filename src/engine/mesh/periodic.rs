//! Periodic Delaunay triangulation of points on the unit torus, built with spade.
//!
//! Method: points are quantised to multiples of 2⁻²⁶ (so every integer translation is exact),
//! duplicates are merged, and spade triangulates the points together with ghost copies of those
//! within a margin of the tile border. Of every triangle of that planar triangulation, the one
//! translate whose centroid lies in [0, 1)² (decided in exact integer arithmetic) is kept.
//!
//! Degeneracies: a regular lattice of copies (a single point, or points on one line) makes many
//! cocircular quadruples, where a Delaunay triangulation is not unique and spade could resolve
//! two translates differently. The triangulation is therefore computed in slightly sheared
//! coordinates (x + s·y, y) with s = 2⁻¹⁶ (exact in f64): shear maps the lattice squares to
//! parallelograms, which have a unique diagonal. The result is Delaunay for that metric, which
//! differs from the Euclidean one by a relative 1.5e-5.
//!
//! Every result is verified before it is returned: each directed edge has exactly one twin with
//! the opposite shift, every triangle is counter-clockwise, and the projected areas add up to
//! exactly 1 (integer arithmetic). A failed check retries with a wider margin and another shear.

use super::verify;
use crate::error::{Error, Result};
use crate::surface::points::{QUANTA, QUANTUM, quantize};
use rayon::prelude::*;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

/// A periodic triangulation of the plane coordinates only (no heights yet).
#[derive(Debug, Clone, PartialEq)]
pub struct Triangulation2d {
    /// Distinct points in [0, 1)², multiples of 2⁻²⁶, sorted by (y, x).
    pub points: Vec<[f64; 2]>,
    /// Counter-clockwise corners.
    pub triangles: Vec<[u32; 3]>,
    /// Integer translation of each corner.
    pub shifts: Vec<[[i8; 2]; 3]>,
    /// Input points dropped because they coincided (after quantisation) with another.
    pub duplicates_merged: usize,
}

#[derive(Clone, Copy)]
struct Ghost {
    pos: Point2<f64>,
    idx: u32,
    dx: i8,
    dy: i8,
}

impl HasPosition for Ghost {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

/// Triangulates `points` (any finite coordinates; they are wrapped onto the torus).
pub fn triangulate(points: &[[f64; 2]]) -> Result<Triangulation2d> {
    let (distinct, duplicates_merged) = distinct_points(points)?;
    triangulate_distinct(&distinct, duplicates_merged)
}

/// The distinct torus points of `points` in the order the triangulation uses (quantised to
/// 2⁻²⁶, wrapped into [0, 1)², sorted by (y, x)), and how many duplicates were dropped. Heights
/// can be evaluated at these while [`triangulate_distinct`] runs.
pub fn distinct_points(points: &[[f64; 2]]) -> Result<(Vec<[f64; 2]>, usize)> {
    if points.is_empty() {
        return Err(Error::Triangulation("no points".into()));
    }
    if let Some(p) = points
        .iter()
        .find(|p| !p[0].is_finite() || !p[1].is_finite())
    {
        return Err(Error::Triangulation(format!(
            "point ({}, {}) is not finite",
            p[0], p[1]
        )));
    }
    let mut q: Vec<(i64, i64)> = points
        .par_iter()
        .map(|p| (quantize(p[1]), quantize(p[0])))
        .collect();
    q.par_sort_unstable();
    q.dedup();
    let duplicates = points.len() - q.len();
    Ok((
        q.iter()
            .map(|&(y, x)| [x as f64 * QUANTUM, y as f64 * QUANTUM])
            .collect(),
        duplicates,
    ))
}

/// Triangulates points that are already distinct and in [`distinct_points`] order.
pub fn triangulate_distinct(
    distinct: &[[f64; 2]],
    duplicates_merged: usize,
) -> Result<Triangulation2d> {
    let ij: Vec<[i64; 2]> = distinct
        .iter()
        .map(|p| [quantize(p[0]), quantize(p[1])])
        .collect();
    let n = ij.len();
    if n == 0 {
        return Err(Error::Triangulation("no points".into()));
    }
    if n > (u32::MAX / 4) as usize {
        return Err(Error::Triangulation(format!(
            "{n} points is more than supported"
        )));
    }
    // Largest empty circle of n uniform points has radius ≈ √(ln n / (π n)); ghosts within three
    // such radii of the border cover every circumcircle of a triangle touching the tile.
    let nf = n as f64;
    let base_margin = 3.0 * ((nf.ln().max(0.0) + 5.0) / (std::f64::consts::PI * nf)).sqrt();
    let mut last = String::new();
    for attempt in 0..4 {
        let margin = (base_margin * f64::from(1u32 << attempt)).min(6.0);
        let shear_bits = 16 + attempt;
        match attempt_triangulation(&ij, margin, shear_bits) {
            Ok((triangles, shifts)) => {
                return Ok(Triangulation2d {
                    points: ij
                        .iter()
                        .map(|p| [p[0] as f64 * QUANTUM, p[1] as f64 * QUANTUM])
                        .collect(),
                    triangles,
                    shifts,
                    duplicates_merged,
                });
            }
            Err(e) => last = e,
        }
    }
    Err(Error::Triangulation(format!(
        "{n} distinct points did not give a valid torus triangulation: {last}"
    )))
}

type Tris = (Vec<[u32; 3]>, Vec<[[i8; 2]; 3]>);

fn attempt_triangulation(ij: &[[i64; 2]], margin: f64, shear_bits: u32) -> Result<Tris, String> {
    let tiles = margin.ceil() as i64;
    let m = (margin * QUANTA as f64).ceil() as i64;
    let (lo, hi) = (-m, QUANTA + m);
    let mut ghosts = Vec::with_capacity(ij.len() + ij.len() / 4);
    let to_f = |v: i64| v as f64 * QUANTUM;
    let shear = 1.0 / (1u64 << shear_bits) as f64;
    for dy in -tiles..=tiles {
        for dx in -tiles..=tiles {
            for (i, p) in ij.iter().enumerate() {
                let x = p[0] + dx * QUANTA;
                let y = p[1] + dy * QUANTA;
                if x < lo || x >= hi || y < lo || y >= hi {
                    continue;
                }
                // Exact: x, y have at most 29 significant bits and the shear is a power of two.
                let pos = Point2::new(to_f(x) + shear * to_f(y), to_f(y));
                ghosts.push(Ghost {
                    pos,
                    idx: i as u32,
                    dx: dx as i8,
                    dy: dy as i8,
                });
            }
        }
    }
    let dt: DelaunayTriangulation<Ghost> =
        DelaunayTriangulation::bulk_load(ghosts).map_err(|e| format!("spade: {e:?}"))?;
    let mut triangles = Vec::with_capacity(2 * ij.len());
    let mut shifts = Vec::with_capacity(2 * ij.len());
    for f in dt.inner_faces() {
        let v = f.vertices().map(|h| *h.data());
        let abs = v.map(|g| {
            let p = ij[g.idx as usize];
            [p[0] + g.dx as i64 * QUANTA, p[1] + g.dy as i64 * QUANTA]
        });
        let sx: i64 = abs.iter().map(|a| a[0]).sum();
        let sy: i64 = abs.iter().map(|a| a[1]).sum();
        if (0..3 * QUANTA).contains(&sx) && (0..3 * QUANTA).contains(&sy) {
            triangles.push(v.map(|g| g.idx));
            shifts.push(v.map(|g| [g.dx, g.dy]));
        }
    }
    verify::check_torus(ij, &triangles, &shifts)?;
    Ok(spatial_order(ij, triangles, shifts))
}

/// Sorts triangles along a Morton (Z-order) curve of their centroids, so that triangles close
/// on the surface are close in memory (the tracer's grid cells and ray chunks then touch few
/// cache lines). Ties (never for distinct triangles of a torus) fall back to corner indices.
fn spatial_order(ij: &[[i64; 2]], triangles: Vec<[u32; 3]>, shifts: Vec<[[i8; 2]; 3]>) -> Tris {
    let mut keyed: Vec<(u32, [u32; 3], [[i8; 2]; 3])> = triangles
        .into_iter()
        .zip(shifts)
        .map(|(t, s)| {
            let c = |a: usize| -> i64 {
                (0..3)
                    .map(|k| ij[t[k] as usize][a] + s[k][a] as i64 * QUANTA)
                    .sum::<i64>()
                    / 3
            };
            // 16 bits per axis of the centroid in the tile.
            let q = |v: i64| (v.clamp(0, QUANTA - 1) >> 10) as u32;
            (morton(q(c(0)), q(c(1))), t, s)
        })
        .collect();
    keyed.par_sort_unstable_by_key(|k| (k.0, k.1));
    keyed.into_iter().map(|(_, t, s)| (t, s)).unzip()
}

/// Interleaves the low 16 bits of x and y (x in the even bits).
pub fn morton(x: u32, y: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0xFFFF;
        v = (v | (v << 8)) & 0x00FF_00FF;
        v = (v | (v << 4)) & 0x0F0F_0F0F;
        v = (v | (v << 2)) & 0x3333_3333;
        v = (v | (v << 1)) & 0x5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}
