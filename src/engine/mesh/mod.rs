//! The periodic triangle mesh of a heightfield on the unit torus.

pub mod periodic;
pub mod verify;

use glam::DVec3;
pub use periodic::{Triangulation2d, triangulate};

/// A triangulated heightfield on the unit torus.
///
/// Corner `k` of triangle `t` lies at `vertices[triangles[t][k]] + (shifts[t][k][0], shifts[t][k][1], 0)`:
/// a triangle that crosses the tile border uses shifted copies of its vertices, so every triangle
/// is geometrically exact in the plane and tiling the mesh by integer translations covers the
/// plane exactly once. Corners are counter-clockwise seen from +z, so every facet normal points up.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// x, y in [0, 1) (multiples of 2⁻²⁶, so integer translations are exact), z the height.
    pub vertices: Vec<DVec3>,
    /// Three indices into `vertices` per triangle, counter-clockwise seen from +z.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle and corner, the integer (x, y) translation in tile widths applied to that
    /// corner's vertex (non-zero only in triangles that cross the tile border).
    pub shifts: Vec<[[i8; 2]; 3]>,
}

impl Mesh {
    /// The three corner positions of triangle `t`, shifts applied.
    #[inline]
    pub fn corners(&self, t: usize) -> [DVec3; 3] {
        let tri = self.triangles[t];
        let sh = self.shifts[t];
        std::array::from_fn(|k| {
            let v = self.vertices[tri[k] as usize];
            DVec3::new(v.x + sh[k][0] as f64, v.y + sh[k][1] as f64, v.z)
        })
    }
}

/// Slope statistics of a mesh, weighted by projected (xy) area, so that they estimate the
/// spatial averages that define α.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeStats {
    /// √(2⟨(∂h/∂x)²⟩).
    pub alpha_x: f64,
    /// √(2⟨(∂h/∂y)²⟩).
    pub alpha_y: f64,
    /// √⟨|∇h|²⟩ = √((αx² + αy²)/2).
    pub alpha: f64,
    /// 2⟨∂h/∂x ∂h/∂y⟩, the off-diagonal of the slope covariance in the units of α².
    pub alpha_xy: f64,
}

impl SlopeStats {
    /// (α_u, α_v, 2⟨∂h/∂u ∂h/∂v⟩) along the axes u = (c, s), v = (−s, c): the covariance
    /// rotated into that frame. Exactly (αx, αy, cross) for (c, s) = (1, 0).
    pub fn along(&self, (c, s): (f64, f64)) -> (f64, f64, f64) {
        if s == 0.0 && c == 1.0 {
            return (self.alpha_x, self.alpha_y, self.alpha_xy);
        }
        let (a, b, x) = (self.alpha_x.powi(2), self.alpha_y.powi(2), self.alpha_xy);
        let au2 = c * c * a + 2.0 * c * s * x + s * s * b;
        let av2 = s * s * a - 2.0 * c * s * x + c * c * b;
        let uv = c * s * (b - a) + (c * c - s * s) * x;
        (au2.max(0.0).sqrt(), av2.max(0.0).sqrt(), uv)
    }
}

impl Mesh {
    /// Joins a plane triangulation with the heights of its points.
    pub fn from_triangulation(tri: Triangulation2d, heights: &[f64]) -> Self {
        assert_eq!(tri.points.len(), heights.len(), "one height per point");
        let vertices = tri
            .points
            .iter()
            .zip(heights)
            .map(|(p, &z)| DVec3::new(p[0], p[1], z))
            .collect();
        Self {
            vertices,
            triangles: tri.triangles,
            shifts: tri.shifts,
        }
    }

    /// Unnormalised normal (b − a) × (c − a) of triangle `t`: length 2 × area, z = 2 × projected area.
    #[inline]
    pub fn cross(&self, t: usize) -> DVec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a)
    }

    /// Unit facet normal of triangle `t` (z > 0 for every triangle of a valid mesh).
    pub fn normal(&self, t: usize) -> DVec3 {
        self.cross(t).normalize()
    }

    /// Area-weighted slope statistics (weights: projected areas, which sum to 1).
    pub fn slope_stats(&self) -> SlopeStats {
        let (stats, gmax) = self.slope_stats_scaled(1.0);
        let m = crate::numeric::pow2_scale(gmax);
        if m == 1.0 {
            return stats;
        }
        // Slopes this small (α ≲ 1e-150) or large square to 0 or infinity: sum them scaled by
        // a power of two, which is exact, and scale the result back.
        let (s, _) = self.slope_stats_scaled(m);
        SlopeStats {
            alpha_x: s.alpha_x / m,
            alpha_y: s.alpha_y / m,
            alpha: s.alpha / m,
            alpha_xy: s.alpha_xy / (m * m),
        }
    }

    /// [`Mesh::slope_stats`] of the slopes multiplied by `m`, and the largest |slope| (unscaled).
    fn slope_stats_scaled(&self, m: f64) -> (SlopeStats, f64) {
        let (mut sx, mut sy, mut sxy, mut sa, mut gmax) = (0.0, 0.0, 0.0, 0.0, 0.0_f64);
        for t in 0..self.triangles.len() {
            let n = self.cross(t);
            let a = n.z / 2.0;
            let (gx, gy) = (-n.x / n.z, -n.y / n.z);
            gmax = gmax.max(gx.abs()).max(gy.abs());
            let (gx, gy) = (gx * m, gy * m);
            sx += a * gx * gx;
            sy += a * gy * gy;
            sxy += a * gx * gy;
            sa += a;
        }
        let alpha_x = (2.0 * sx / sa).sqrt();
        let alpha_y = (2.0 * sy / sa).sqrt();
        let stats = SlopeStats {
            alpha_x,
            alpha_y,
            alpha: ((sx + sy) / sa).sqrt(),
            alpha_xy: 2.0 * sxy / sa,
        };
        (stats, gmax)
    }

    /// Lowest and highest vertex height.
    pub fn height_range(&self) -> (f64, f64) {
        self.vertices
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v.z), hi.max(v.z))
            })
    }
}
