//! Exact checks that a set of triangles is a triangulation of the unit torus.

use crate::surface::points::QUANTA;

/// Checks, in exact integer arithmetic on the quantised coordinates `ij`:
/// F = 2V; every triangle counter-clockwise; every directed edge (a → b, shift d) appears once
/// and its twin (b → a, −d) appears once (so E = 3V and the surface is closed); the projected
/// areas add up to exactly the tile's area, so the triangles cover the torus exactly once.
pub fn check_torus(
    ij: &[[i64; 2]],
    triangles: &[[u32; 3]],
    shifts: &[[[i8; 2]; 3]],
) -> Result<(), String> {
    let v = ij.len();
    if triangles.len() != 2 * v {
        return Err(format!(
            "{} triangles for {v} vertices (expected {})",
            triangles.len(),
            2 * v
        ));
    }
    let corner = |t: usize, k: usize| -> [i64; 2] {
        let p = ij[triangles[t][k] as usize];
        let s = shifts[t][k];
        [p[0] + s[0] as i64 * QUANTA, p[1] + s[1] as i64 * QUANTA]
    };
    let mut area2: i128 = 0;
    let mut edges: Vec<(u32, u32, i8, i8)> = Vec::with_capacity(triangles.len() * 3);
    for t in 0..triangles.len() {
        let [a, b, c] = [corner(t, 0), corner(t, 1), corner(t, 2)];
        let cross = (b[0] - a[0]) as i128 * (c[1] - a[1]) as i128
            - (b[1] - a[1]) as i128 * (c[0] - a[0]) as i128;
        if cross <= 0 {
            return Err(format!(
                "triangle {t} is not counter-clockwise (2A = {cross})"
            ));
        }
        area2 += cross;
        for k in 0..3 {
            let k1 = (k + 1) % 3;
            let (sa, sb) = (shifts[t][k], shifts[t][k1]);
            edges.push((
                triangles[t][k],
                triangles[t][k1],
                sb[0] - sa[0],
                sb[1] - sa[1],
            ));
        }
    }
    let tile2 = 2 * (QUANTA as i128) * (QUANTA as i128);
    if area2 != tile2 {
        return Err(format!(
            "triangles cover {} tiles instead of 1",
            area2 as f64 / tile2 as f64
        ));
    }
    edges.sort_unstable();
    if let Some(w) = edges.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("directed edge {:?} appears twice", w[0]));
    }
    for e in &edges {
        let twin = (e.1, e.0, -e.2, -e.3);
        if edges.binary_search(&twin).is_err() {
            return Err(format!("directed edge {e:?} has no twin"));
        }
    }
    Ok(())
}
