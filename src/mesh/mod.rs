//! The periodic triangle mesh of a heightfield on the unit torus.

use glam::DVec3;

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
    pub triangles: Vec<[u32; 3]>,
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
