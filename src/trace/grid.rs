//! A uniform grid over the unit torus with per-cell height bounds: the heightfield tracer.
//!
//! A ray is walked through the cells of the plane in order (2D DDA); a plane cell maps to the
//! tile cell `(i mod G, j mod G)` at translation `(i div G, j div G)`, so a ray that leaves the
//! tile through a side re-enters from the opposite side without any special case. Each cell lists
//! the triangle copies whose (slightly padded) xy bounding box overlaps it, and a cell is only
//! opened when the ray's height over the cell overlaps the cell's height range. The walk ends at
//! the first cell whose exit lies beyond the nearest hit found, when an upward ray is above the
//! highest vertex (escaped), or when a downward ray is below the lowest (leaked).
//!
//! Triangle corners are stored with their shifts applied; corner x, y are multiples of 2⁻²⁶, so
//! adding a translation is exact and triangles that share an edge evaluate it from identical
//! numbers, which keeps the watertight test watertight across tile borders.

use super::{Best, FacetRef, Outcome, WoopRay};
use crate::mesh::Mesh;
use glam::DVec3;

/// Padding of triangle bounding boxes when they are binned, in torus units: covers rounding in
/// the DDA's accumulated cell boundaries.
const PAD: f64 = 1e-9;
/// A walk that crosses this many tiles without an event ends (see [`Grid::closest`]).
const MAX_TILES: u64 = 64;

#[derive(Debug, Clone, Copy)]
struct CellRef {
    tri: u32,
    sx: i8,
    sy: i8,
}

/// Uniform grid acceleration structure over a periodic mesh.
#[derive(Debug, Clone)]
pub struct Grid {
    g: usize,
    tris: Vec<[DVec3; 3]>,
    cell_start: Vec<u32>,
    refs: Vec<CellRef>,
    cell_z: Vec<[f64; 2]>,
    zmin: f64,
    zmax: f64,
}

impl Grid {
    /// Builds a grid with about one cell per vertex.
    pub fn build(mesh: &Mesh) -> Self {
        let g = ((mesh.vertices.len() as f64).sqrt().round() as usize).clamp(1, 8192);
        Self::with_cells(mesh, g)
    }

    /// Builds a grid of `g × g` cells.
    pub fn with_cells(mesh: &Mesh, g: usize) -> Self {
        let gf = g as f64;
        let tris: Vec<[DVec3; 3]> = (0..mesh.triangles.len()).map(|t| mesh.corners(t)).collect();
        // Pass 1: count references per cell; pass 2: fill (CSR layout).
        let cells = |tr: &[DVec3; 3], f: &mut dyn FnMut(usize, i8, i8)| {
            let lo = tr[0].min(tr[1]).min(tr[2]);
            let hi = tr[0].max(tr[1]).max(tr[2]);
            let (i0, i1) = (
                ((lo.x - PAD) * gf).floor() as i64,
                ((hi.x + PAD) * gf).floor() as i64,
            );
            let (j0, j1) = (
                ((lo.y - PAD) * gf).floor() as i64,
                ((hi.y + PAD) * gf).floor() as i64,
            );
            let gi = g as i64;
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = (j.rem_euclid(gi) * gi + i.rem_euclid(gi)) as usize;
                    f(c, -i.div_euclid(gi) as i8, -j.div_euclid(gi) as i8);
                }
            }
        };
        let mut count = vec![0u32; g * g + 1];
        for tr in &tris {
            cells(tr, &mut |c, _, _| count[c + 1] += 1);
        }
        for c in 0..g * g {
            count[c + 1] += count[c];
        }
        let cell_start = count.clone();
        let mut fill = count;
        let mut refs = vec![
            CellRef {
                tri: 0,
                sx: 0,
                sy: 0
            };
            cell_start[g * g] as usize
        ];
        let mut cell_z = vec![[f64::INFINITY, f64::NEG_INFINITY]; g * g];
        for (t, tr) in tris.iter().enumerate() {
            let zlo = tr[0].z.min(tr[1].z).min(tr[2].z);
            let zhi = tr[0].z.max(tr[1].z).max(tr[2].z);
            cells(tr, &mut |c, sx, sy| {
                refs[fill[c] as usize] = CellRef {
                    tri: t as u32,
                    sx,
                    sy,
                };
                fill[c] += 1;
                cell_z[c][0] = cell_z[c][0].min(zlo);
                cell_z[c][1] = cell_z[c][1].max(zhi);
            });
        }
        let (zmin, zmax) = mesh.height_range();
        Self {
            g,
            tris,
            cell_start,
            refs,
            cell_z,
            zmin,
            zmax,
        }
    }

    /// Cells per axis.
    pub fn cells_per_axis(&self) -> usize {
        self.g
    }

    /// Lowest and highest vertex height.
    pub fn height_range(&self) -> (f64, f64) {
        (self.zmin, self.zmax)
    }

    /// Average number of triangle references per cell.
    pub fn refs_per_cell(&self) -> f64 {
        self.refs.len() as f64 / (self.g * self.g) as f64
    }

    /// Bytes held by the structure.
    pub fn memory_bytes(&self) -> usize {
        self.tris.len() * std::mem::size_of::<[DVec3; 3]>()
            + self.cell_start.len() * 4
            + self.refs.len() * std::mem::size_of::<CellRef>()
            + self.cell_z.len() * 16
    }

    /// Nearest acceptable crossing of the ray `o + t d` (o.x, o.y in [0, 1)) with the periodic
    /// mesh, excluding `exclude`. Returns the outcome and whether an edge skip happened.
    ///
    /// A walk that crosses 64 tiles without a hit (only possible for rays within ~1e-3 of level)
    /// ends as escaped when the ray is level or rising, and as leaked when it is falling.
    pub fn closest(&self, o: DVec3, d: DVec3, exclude: Option<FacetRef>) -> (Outcome, bool) {
        let g = self.g as i64;
        let gf = self.g as f64;
        let ray = WoopRay::new(o, d);
        let mut ix = ((o.x * gf).floor() as i64).clamp(0, g - 1);
        let mut iy = ((o.y * gf).floor() as i64).clamp(0, g - 1);
        let (step_x, mut t_max_x, t_dx) = axis(o.x, d.x, ix, gf);
        let (step_y, mut t_max_y, t_dy) = axis(o.y, d.y, iy, gf);
        let mut t_enter = 0.0f64;
        let mut best = Best::default();
        let eps = 1e-12 * (1.0 + self.zmax.abs().max(self.zmin.abs()));
        let max_steps = MAX_TILES * 2 * g as u64 + 16;
        let none = if d.z >= 0.0 {
            Outcome::Escaped
        } else {
            Outcome::Leaked
        };
        for _ in 0..max_steps {
            let t_exit = t_max_x.min(t_max_y);
            let z_in = o.z + d.z * t_enter;
            if (d.z > 0.0 && z_in > self.zmax + eps) || (d.z < 0.0 && z_in < self.zmin - eps) {
                return (best.outcome(none), best.skipped);
            }
            let z_out = o.z + d.z * t_exit.min(1e300);
            let (zlo, zhi) = if d.z >= 0.0 {
                (z_in, z_out)
            } else {
                (z_out, z_in)
            };
            let (cx, tx) = (ix.rem_euclid(g), ix.div_euclid(g));
            let (cy, ty) = (iy.rem_euclid(g), iy.div_euclid(g));
            let c = (cy * g + cx) as usize;
            let [czlo, czhi] = self.cell_z[c];
            if zhi >= czlo - eps && zlo <= czhi + eps {
                for r in &self.refs[self.cell_start[c] as usize..self.cell_start[c + 1] as usize] {
                    let shift = [r.sx as i64 + tx, r.sy as i64 + ty];
                    let off = DVec3::new(shift[0] as f64, shift[1] as f64, 0.0);
                    let tr = &self.tris[r.tri as usize];
                    let facet = FacetRef { tri: r.tri, shift };
                    best.consider(&ray, facet, tr[0] + off, tr[1] + off, tr[2] + off, exclude);
                }
            }
            if best.settled_at() <= t_exit {
                return (best.outcome(none), best.skipped);
            }
            if t_max_x < t_max_y {
                ix += step_x;
                t_enter = t_max_x;
                t_max_x += t_dx;
            } else {
                iy += step_y;
                t_enter = t_max_y;
                t_max_y += t_dy;
            }
            if !t_enter.is_finite() {
                break;
            }
        }
        (best.outcome(none), best.skipped)
    }
}

/// DDA constants along one axis: step, parameter of the first boundary, parameter per cell.
#[inline]
fn axis(o: f64, d: f64, i: i64, gf: f64) -> (i64, f64, f64) {
    if d > 0.0 {
        (1, ((i + 1) as f64 / gf - o) / d, 1.0 / (gf * d))
    } else if d < 0.0 {
        (-1, (i as f64 / gf - o) / d, -1.0 / (gf * d))
    } else {
        (0, f64::INFINITY, f64::INFINITY)
    }
}
