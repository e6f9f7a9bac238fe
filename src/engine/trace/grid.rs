//! A two-level uniform grid over the unit torus with height bounds: the heightfield tracer.
//!
//! A ray is walked through the cells of the plane in order (2D DDA); a plane cell maps to the
//! tile cell `(i mod G, j mod G)` at translation `(i div G, j div G)`, so a ray that leaves the
//! tile through a side re-enters from the opposite side without any special case. Each cell lists
//! the triangle copies that overlap it (padded) and the heights they have over the cell, and is
//! only opened when the ray's height over the cell meets that range. Cells are grouped in blocks
//! of 8 × 8 with their own height range: a ray that passes over (or under) a whole block jumps
//! to the block's exit. The walk ends at the first cell whose exit lies beyond the nearest hit
//! found; when an upward ray is above the highest vertex, or above everything within NEAR
//! blocks and bound to clear the highest vertex before it leaves them (escaped); or when a
//! downward ray is below the lowest vertex (leaked).
//!
//! Triangle corners are stored with their shifts applied; corner x, y are multiples of 2⁻²⁶, so
//! adding a translation is exact and triangles that share an edge evaluate it from identical
//! numbers, which keeps the watertight test watertight across tile borders.

use super::{Best, FacetRef, Outcome, WoopRay, floor_i64};
use crate::mesh::Mesh;
use glam::DVec3;

/// Padding of triangles when they are binned into cells, in torus units: covers rounding in
/// the walk's cell boundaries (accumulated DDA steps and block jumps).
const PAD: f64 = 1e-9;
/// A walk crosses at most this many tiles (see [`Grid::closest`]), unless it descends at
/// least as steeply as [`UNCAPPED_DESCENT`].
const MAX_TILES: f64 = 100_000.0;
/// A ray descending with −d.z ≥ this × |d| is walked to its hit however far that is: it must
/// meet the surface before it falls below the lowest vertex, within R/(this) of travel for a
/// height range R, so the walk is bounded without a cap. Just under cos 89.99° = 1.745e-4, so
/// that it holds every beam ray of an accepted scene (`scene::MAX_THETA_I_DEG`).
pub const UNCAPPED_DESCENT: f64 = 1.745e-4;
/// Cells per block side.
const B: i64 = 8;
/// Blocks on each side of a block whose highest point bounds a rising ray's early stop (see the
/// module documentation).
const NEAR: i64 = 8;

#[derive(Debug, Clone, Copy)]
struct CellRef {
    tri: u32,
    sx: i8,
    sy: i8,
}

/// A cell: its slice of `refs` and its height range.
#[derive(Debug, Clone, Copy)]
struct Cell {
    start: u32,
    end: u32,
    zlo: f64,
    zhi: f64,
}

/// Uniform grid acceleration structure over a periodic mesh.
#[derive(Debug, Clone)]
pub struct Grid {
    g: usize,
    tris: Vec<[DVec3; 3]>,
    cells: Vec<Cell>,
    refs: Vec<CellRef>,
    /// Per block of B × B cells (empty when the grid is smaller than two blocks): its height
    /// range, and the highest height of the blocks within NEAR blocks of it (periodic).
    blocks: Vec<[f64; 3]>,
    /// Blocks per side (0: none).
    nb: usize,
    /// Distance from any point of a block to the edge of its NEAR neighbourhood, shortened a
    /// hair for rounding.
    near_reach: f64,
    zmin: f64,
    zmax: f64,
}

/// Blocks per side of a `g × g` grid: g / B when the grid holds at least two blocks per side
/// and B divides it, else 0 (no blocks).
fn blocks_per_side(g: usize) -> usize {
    if g as i64 % B == 0 && g as i64 >= 2 * B {
        g / B as usize
    } else {
        0
    }
}

/// Storage index of tile cell (x, y) of a `g × g` grid with `nb` blocks per side. With blocks,
/// cells are stored block by block (each block's B × B cells row by row, blocks row by row), so
/// that a ray crossing a block reads one small stretch of memory whichever way it goes; without,
/// row by row.
#[inline(always)]
fn cell_index(g: i64, nb: i64, x: i64, y: i64) -> usize {
    if nb > 0 {
        (((y / B) * nb + x / B) * (B * B) + (y % B) * B + x % B) as usize
    } else {
        (y * g + x) as usize
    }
}

/// Storage index of block (x, y) of `nb × nb`: blocks are stored in squares of 8 × 8.
#[inline(always)]
fn block_index(nb: i64, x: i64, y: i64) -> usize {
    let sq = (nb + 7) / 8;
    (((y / 8) * sq + x / 8) * 64 + (y % 8) * 8 + x % 8) as usize
}

/// The heights a triangle can have over a square, for narrowing a cell's height range to the
/// part of the triangle over the cell.
#[derive(Debug, Clone, Copy)]
struct Heights {
    zlo: f64,
    zhi: f64,
    /// Plane z = z0 + gx·x + gy·y, or None for a (near-)vertical facet.
    plane: Option<[f64; 3]>,
    margin: f64,
}

impl Heights {
    fn of(tr: &[DVec3; 3]) -> Self {
        let n = (tr[1] - tr[0]).cross(tr[2] - tr[0]);
        let slope = (n.x.abs() + n.y.abs()) / n.z;
        let a = tr[0];
        let (gx, gy) = (-n.x / n.z, -n.y / n.z);
        Self {
            zlo: tr[0].z.min(tr[1].z).min(tr[2].z),
            zhi: tr[0].z.max(tr[1].z).max(tr[2].z),
            plane: (n.z > 0.0 && slope < 1e6).then_some([a.z - gx * a.x - gy * a.y, gx, gy]),
            margin: 1e-11 * (1.0 + a.z.abs() + slope * (1.0 + a.x.abs() + a.y.abs())),
        }
    }

    /// Heights the triangle can have over [x0, x1] × [y0, y1] padded by PAD: its range,
    /// narrowed to its plane's range over the padded square (widened for rounding). A cell's
    /// range is the union of these, so a ray is only tested against a cell's triangles when it
    /// passes at the height of the surface over that cell, not at the height of the far ends
    /// of triangles that merely reach into it.
    fn over(&self, [x0, x1, y0, y1]: [f64; 4]) -> (f64, f64) {
        let Some([z0, gx, gy]) = self.plane else {
            return (self.zlo, self.zhi);
        };
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hx, hy) = (0.5 * (x1 - x0) + PAD, 0.5 * (y1 - y0) + PAD);
        let mid = z0 + gx * cx + gy * cy;
        let half = gx.abs() * hx + gy.abs() * hy + self.margin;
        let (lo, hi) = (self.zlo.max(mid - half), self.zhi.min(mid + half));
        if lo <= hi {
            (lo, hi)
        } else {
            (self.zlo, self.zhi)
        }
    }
}

/// Whether the closed triangle `tr` (padded by PAD) overlaps the square [x0, x1] × [y0, y1]:
/// bounding boxes overlap and no triangle edge separates the square (separating axis test).
fn overlaps(tr: &[DVec3; 3], x0: f64, x1: f64, y0: f64, y1: f64) -> bool {
    let area2 =
        (tr[1].x - tr[0].x) * (tr[2].y - tr[0].y) - (tr[1].y - tr[0].y) * (tr[2].x - tr[0].x);
    for k in 0..3 {
        let (a, b) = (tr[k], tr[(k + 1) % 3]);
        // Inward normal of edge a→b for a counter-clockwise triangle.
        let (nx, ny) = if area2 >= 0.0 {
            (-(b.y - a.y), b.x - a.x)
        } else {
            (b.y - a.y, -(b.x - a.x))
        };
        // Square corner furthest along the inward normal.
        let cx = if nx >= 0.0 { x1 } else { x0 };
        let cy = if ny >= 0.0 { y1 } else { y0 };
        let len = (nx * nx + ny * ny).sqrt();
        if nx * (cx - a.x) + ny * (cy - a.y) < -PAD * len {
            return false;
        }
    }
    true
}

impl Grid {
    /// Builds a grid with 1.5² cells per vertex (a multiple of the block size when it has at
    /// least two blocks per side): about 4.8 triangle references per cell. Measured at 10⁶
    /// points, 2 threads, with cell height ranges narrowed to the surface over the cell: 1.5
    /// simulates about 3 % faster than 1.0 (which needs 57 MiB less), and its bare closest-hit
    /// is 7 % faster than 2.0's.
    pub fn build(mesh: &Mesh) -> Self {
        let s = 1.5 * (mesh.vertices.len() as f64).sqrt();
        let g = if s >= 2.0 * B as f64 {
            ((s / B as f64).round() as usize) * B as usize
        } else {
            s.round() as usize
        };
        Self::with_cells(mesh, g.clamp(1, 8192))
    }

    /// Builds a grid of `g × g` cells.
    pub fn with_cells(mesh: &Mesh, g: usize) -> Self {
        assert!(g >= 1, "a grid needs at least one cell");
        let gf = g as f64;
        let gi = g as i64;
        let nb = blocks_per_side(g);
        let tris: Vec<[DVec3; 3]> = (0..mesh.triangles.len()).map(|t| mesh.corners(t)).collect();
        // Calls f(cell, shift x, shift y, square) for every tile cell the triangle overlaps,
        // with the cell's square [x0, x1] × [y0, y1] where the triangle meets it.
        let visit = |tr: &[DVec3; 3], f: &mut dyn FnMut(usize, i8, i8, [f64; 4])| {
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
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let (x0, y0) = (i as f64 / gf, j as f64 / gf);
                    let (x1, y1) = ((i + 1) as f64 / gf, (j + 1) as f64 / gf);
                    if (i1 > i0 || j1 > j0) && !overlaps(tr, x0, x1, y0, y1) {
                        continue;
                    }
                    let c = cell_index(gi, nb as i64, i.rem_euclid(gi), j.rem_euclid(gi));
                    f(
                        c,
                        -i.div_euclid(gi) as i8,
                        -j.div_euclid(gi) as i8,
                        [x0, x1, y0, y1],
                    );
                }
            }
        };
        // Pass 1: count references per cell; pass 2: fill (CSR layout).
        let mut count = vec![0u32; g * g + 1];
        for tr in &tris {
            visit(tr, &mut |c, _, _, _| count[c + 1] += 1);
        }
        for c in 0..g * g {
            count[c + 1] += count[c];
        }
        let mut cells: Vec<Cell> = (0..g * g)
            .map(|c| Cell {
                start: count[c],
                end: count[c + 1],
                zlo: f64::INFINITY,
                zhi: f64::NEG_INFINITY,
            })
            .collect();
        let mut fill = count;
        let mut refs = vec![
            CellRef {
                tri: 0,
                sx: 0,
                sy: 0
            };
            cells.last().map_or(0, |c| c.end as usize)
        ];
        for (t, tr) in tris.iter().enumerate() {
            let heights = Heights::of(tr);
            visit(tr, &mut |c, sx, sy, square| {
                refs[fill[c] as usize] = CellRef {
                    tri: t as u32,
                    sx,
                    sy,
                };
                fill[c] += 1;
                let (lo, hi) = heights.over(square);
                cells[c].zlo = cells[c].zlo.min(lo);
                cells[c].zhi = cells[c].zhi.max(hi);
            });
        }
        let mut blocks = vec![
            [f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
            nb.div_ceil(8).pow(2) * 64 * usize::from(nb > 0)
        ];
        if nb > 0 {
            // Block b's cells are stored at b·B², …, (b + 1)·B² − 1.
            for (c, cell) in cells.iter().enumerate() {
                let b = c / (B * B) as usize;
                let b = &mut blocks[block_index(nb as i64, (b % nb) as i64, (b / nb) as i64)];
                b[0] = b[0].min(cell.zlo);
                b[1] = b[1].max(cell.zhi);
            }
            // Highest height within NEAR blocks (a square, wrapping round the tile): a sliding
            // maximum along rows, then along columns.
            let n = nb as i64;
            let top = |x: i64, y: i64| blocks[block_index(n, x.rem_euclid(n), y.rem_euclid(n))][1];
            let mut rows = vec![f64::NEG_INFINITY; nb * nb];
            for y in 0..n {
                for x in 0..n {
                    rows[(y * n + x) as usize] = (-NEAR..=NEAR)
                        .map(|k| top(x + k, y))
                        .fold(f64::NEG_INFINITY, f64::max);
                }
            }
            for y in 0..n {
                for x in 0..n {
                    let near = (-NEAR..=NEAR)
                        .map(|k| rows[((y + k).rem_euclid(n) * n + x) as usize])
                        .fold(f64::NEG_INFINITY, f64::max);
                    blocks[block_index(n, x, y)][2] = near;
                }
            }
        }
        let (zmin, zmax) = mesh.height_range();
        Self {
            g,
            tris,
            cells,
            refs,
            blocks,
            nb,
            near_reach: (NEAR * B) as f64 / gf * (1.0 - 1e-9),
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
            + self.cells.len() * std::mem::size_of::<Cell>()
            + self.refs.len() * std::mem::size_of::<CellRef>()
            + self.blocks.len() * 24
    }

    /// Nearest acceptable crossing of the ray `o + t d` (o.x, o.y in [0, 1)) with the periodic
    /// mesh, excluding `exclude`. Returns the outcome and whether an edge skip happened.
    ///
    /// The walk goes on until the ray is above the highest vertex (rising) or below the lowest
    /// (falling), however far that is: a beam at θi = 89.9° along a lattice axis of a rough
    /// surface can travel a hundred tiles before it meets a peak tall enough. Only a ray so close
    /// to level that this takes more than 100 000 tiles, and that does not descend at least as
    /// steeply as [`UNCAPPED_DESCENT`] (which every beam ray of an accepted scene does), is cut
    /// short: escaped when rising or level, leaked when falling.
    pub fn closest(&self, o: DVec3, d: DVec3, exclude: Option<FacetRef>) -> (Outcome, bool) {
        // One walk per permutation of the axes (see `WoopRay::intersect_axes`).
        macro_rules! walk {
            ($kx:literal, $ky:literal, $kz:literal) => {
                super::trace_with(o, d, exclude, |o, ex| self.walk::<$kx, $ky, $kz>(o, d, ex))
            };
        }
        match WoopRay::new(o, d).axes() {
            (1, 2, 0) => walk!(1, 2, 0),
            (2, 1, 0) => walk!(2, 1, 0),
            (2, 0, 1) => walk!(2, 0, 1),
            (0, 2, 1) => walk!(0, 2, 1),
            (0, 1, 2) => walk!(0, 1, 2),
            _ => walk!(1, 0, 2),
        }
    }

    /// One walk: the nearest crossings of `o + t d` (any o; plane cells map onto the tile), for
    /// a ray whose Woop permutation is `(KX, KY, KZ)`.
    fn walk<const KX: usize, const KY: usize, const KZ: usize>(
        &self,
        o: DVec3,
        d: DVec3,
        exclude: Option<FacetRef>,
    ) -> Best {
        let g = self.g as i64;
        let gf = self.g as f64;
        let ray = WoopRay::new(o, d);
        // Plane cell (ix, iy), kept split as ix = tx·G + lx with 0 ≤ lx < G (tile and cell in
        // the tile) by carrying at the tile edges, so that no step divides.
        let mut ix = floor_i64(o.x * gf);
        let mut iy = floor_i64(o.y * gf);
        let (mut tx, mut ty) = (ix.div_euclid(g), iy.div_euclid(g));
        let (mut lx, mut ly) = (ix - tx * g, iy - ty * g);
        let sign = |v: f64| i64::from(v > 0.0) - i64::from(v < 0.0);
        let (step_x, step_y) = (sign(d.x), sign(d.y));
        // Parameter at which the ray crosses the plane line x = i / G (or y = j / G), as
        // i·kx + cx: no division per step. Only used along an axis the ray moves on.
        let (kx, cx) = (1.0 / (gf * d.x), -o.x / d.x);
        let (ky, cy) = (1.0 / (gf * d.y), -o.y / d.y);
        let cross_x = |i: i64| i as f64 * kx + cx;
        let cross_y = |j: i64| j as f64 * ky + cy;
        let next_x = |i: i64| {
            if step_x == 0 {
                f64::INFINITY
            } else {
                cross_x(i + i64::from(step_x > 0))
            }
        };
        let next_y = |j: i64| {
            if step_y == 0 {
                f64::INFINITY
            } else {
                cross_y(j + i64::from(step_y > 0))
            }
        };
        let (mut t_max_x, mut t_max_y) = (next_x(ix), next_y(iy));
        let nb = self.nb as i64;
        let mut block_checked = (i64::MIN, i64::MIN);
        let mut t_enter = 0.0f64;
        let mut best = Best::default();
        let eps = 1e-12 * (1.0 + self.zmax.abs().max(self.zmin.abs()));
        let (z_stop_hi, z_stop_lo) = (self.zmax + eps, self.zmin - eps);
        let t_slab = if d.z > 0.0 {
            (self.zmax - o.z) / d.z
        } else if d.z < 0.0 {
            (o.z - self.zmin) / -d.z
        } else {
            f64::INFINITY
        };
        let dxy = (d.x * d.x + d.y * d.y).sqrt();
        let tiles = t_slab.max(0.0) * dxy;
        let tiles = if -d.z >= UNCAPPED_DESCENT * d.length() {
            tiles
        } else {
            tiles.min(MAX_TILES)
        };
        let max_steps = ((tiles + 2.0) * 2.0 * gf) as u64 + 16;
        let z_range = |t0: f64, t1: f64| {
            let (za, zb) = (o.z + d.z * t0, o.z + d.z * t1.min(1e300));
            if d.z >= 0.0 { (za, zb) } else { (zb, za) }
        };
        // Re-splits a plane cell after a move of at most a few cells.
        let resplit = |i: i64, t: &mut i64, l: &mut i64| {
            *l = i - *t * g;
            while *l >= g {
                *l -= g;
                *t += 1;
            }
            while *l < 0 {
                *l += g;
                *t -= 1;
            }
        };
        for _ in 0..max_steps {
            let z_in = o.z + d.z * t_enter;
            if (d.z > 0.0 && z_in > z_stop_hi) || (d.z < 0.0 && z_in < z_stop_lo) {
                break;
            }
            if nb > 0 {
                let (bx, by) = (ix.div_euclid(B), iy.div_euclid(B));
                if (bx, by) != block_checked {
                    block_checked = (bx, by);
                    let t_bx = if step_x == 0 {
                        f64::INFINITY
                    } else {
                        cross_x((bx + i64::from(step_x > 0)) * B)
                    };
                    let t_by = if step_y == 0 {
                        f64::INFINITY
                    } else {
                        cross_y((by + i64::from(step_y > 0)) * B)
                    };
                    let t_bexit = t_bx.min(t_by);
                    // The tile's blocks: G is a multiple of B, so lx / B is the block column.
                    let [bzlo, bzhi, bnear] = self.blocks[block_index(nb, lx / B, ly / B)];
                    if d.z > 0.0
                        && z_in > bnear + eps
                        && (z_stop_hi - z_in) * dxy <= self.near_reach * d.z
                    {
                        // Rising, above everything within NEAR blocks, and above the highest
                        // vertex before it can leave them: nothing more can be crossed.
                        break;
                    }
                    let (zlo, zhi) = z_range(t_enter, t_bexit);
                    if t_bexit.is_finite() && (zhi < bzlo - eps || zlo > bzhi + eps) {
                        // Nothing in this block can be hit: continue at its exit.
                        t_enter = t_bexit;
                        if t_bx <= t_by {
                            ix = (bx + step_x) * B + if step_x > 0 { 0 } else { B - 1 };
                            let y = floor_i64((o.y + d.y * t_enter) * gf);
                            iy = y.clamp(by * B, by * B + B - 1);
                        } else {
                            iy = (by + step_y) * B + if step_y > 0 { 0 } else { B - 1 };
                            let x = floor_i64((o.x + d.x * t_enter) * gf);
                            ix = x.clamp(bx * B, bx * B + B - 1);
                        }
                        resplit(ix, &mut tx, &mut lx);
                        resplit(iy, &mut ty, &mut ly);
                        t_max_x = next_x(ix);
                        t_max_y = next_y(iy);
                        if best.settled_at() <= t_enter {
                            break;
                        }
                        continue;
                    }
                }
            }
            let t_exit = t_max_x.min(t_max_y);
            let (zlo, zhi) = z_range(t_enter, t_exit);
            let cell = &self.cells[cell_index(g, nb, lx, ly)];
            if zhi >= cell.zlo - eps && zlo <= cell.zhi + eps {
                for r in &self.refs[cell.start as usize..cell.end as usize] {
                    let shift = [i64::from(r.sx) + tx, i64::from(r.sy) + ty];
                    let facet = FacetRef { tri: r.tri, shift };
                    if exclude == Some(facet) {
                        continue;
                    }
                    let off = DVec3::new(shift[0] as f64, shift[1] as f64, 0.0);
                    let tr = &self.tris[r.tri as usize];
                    let (a, b, c) = (tr[0] + off, tr[1] + off, tr[2] + off);
                    if let Some(hit) = ray.intersect_axes::<KX, KY, KZ>(a, b, c) {
                        best.take(d, facet, a, b, c, hit);
                    }
                }
            }
            if best.settled_at() <= t_exit {
                break;
            }
            if t_max_x < t_max_y {
                ix += step_x;
                lx += step_x;
                if lx == g {
                    (lx, tx) = (0, tx + 1);
                } else if lx < 0 {
                    (lx, tx) = (g - 1, tx - 1);
                }
                t_enter = t_max_x;
                t_max_x = next_x(ix);
            } else {
                iy += step_y;
                ly += step_y;
                if ly == g {
                    (ly, ty) = (0, ty + 1);
                } else if ly < 0 {
                    (ly, ty) = (g - 1, ty - 1);
                }
                t_enter = t_max_y;
                t_max_y = next_y(iy);
            }
            if !t_enter.is_finite() {
                break;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::RngExt;

    /// Seed 3: every point of a triangle over a padded square lies within `Heights::over`, for
    /// random triangles (gentle to near-vertical) and squares that cut them anywhere.
    #[test]
    fn heights_cover_the_triangle_over_the_square() {
        let mut r = rng::stream(3, rng::tag::TEST, &[]);
        let mut narrowed = 0;
        for _ in 0..20_000 {
            let steep = [0.1, 1.0, 30.0][r.random_range(0..3)];
            let mut v = [DVec3::ZERO; 3];
            for p in &mut v {
                *p = DVec3::new(r.random(), r.random(), steep * (r.random::<f64>() - 0.5));
            }
            // Counter-clockwise, as in a mesh.
            if (v[1] - v[0]).cross(v[2] - v[0]).z < 0.0 {
                v.swap(1, 2);
            }
            let (x0, y0): (f64, f64) = (r.random(), r.random());
            let w = 0.02 + 0.3 * r.random::<f64>();
            let sq = [x0, x0 + w, y0, y0 + w];
            let zlo = v[0].z.min(v[1].z).min(v[2].z);
            let zhi = v[0].z.max(v[1].z).max(v[2].z);
            let (lo, hi) = Heights::of(&v).over(sq);
            assert!(zlo <= lo && hi <= zhi);
            narrowed += usize::from(hi - lo < 0.9 * (zhi - zlo));
            for _ in 0..50 {
                let s = r.random::<f64>().sqrt();
                let t: f64 = r.random();
                let p = v[0] * (1.0 - s) + v[1] * (s * (1.0 - t)) + v[2] * (s * t);
                let inside = p.x >= sq[0] - PAD
                    && p.x <= sq[1] + PAD
                    && p.y >= sq[2] - PAD
                    && p.y <= sq[3] + PAD;
                if inside {
                    assert!(
                        p.z >= lo && p.z <= hi,
                        "{p:?} outside {lo}..{hi} for {v:?} over {sq:?}"
                    );
                }
            }
        }
        assert!(
            narrowed > 5_000,
            "the narrowing is not exercised: {narrowed}"
        );
    }
}
