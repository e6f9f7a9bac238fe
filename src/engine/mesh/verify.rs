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
    // Directed edges grouped by source vertex (counting sort: O(F)).
    let mut start = vec![0u32; v + 1];
    for tri in triangles {
        for &a in tri {
            start[a as usize + 1] += 1;
        }
    }
    for i in 0..v {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut out: Vec<(u32, i8, i8)> = vec![(0, 0, 0); 3 * triangles.len()];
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
            let src = triangles[t][k] as usize;
            out[fill[src] as usize] = (triangles[t][k1], sb[0] - sa[0], sb[1] - sa[1]);
            fill[src] += 1;
        }
    }
    let tile2 = 2 * (QUANTA as i128) * (QUANTA as i128);
    if area2 != tile2 {
        return Err(format!(
            "triangles cover {} tiles instead of 1",
            area2 as f64 / tile2 as f64
        ));
    }
    // Each directed edge once, and its twin (b → a, −d) once in b's list.
    let edges = |a: usize| &out[start[a] as usize..start[a + 1] as usize];
    for a in 0..v {
        let list = edges(a);
        for (i, e) in list.iter().enumerate() {
            if list[..i].contains(e) {
                return Err(format!(
                    "directed edge {:?} appears twice",
                    (a, e.0, e.1, e.2)
                ));
            }
            let twin = (a as u32, -e.1, -e.2);
            if !edges(e.0 as usize).contains(&twin) {
                return Err(format!(
                    "directed edge {:?} has no twin",
                    (a, e.0, e.1, e.2)
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::triangulate;
    use crate::scene::Pattern;
    use crate::surface::points::{QUANTUM, generate};

    #[test]
    fn broken_triangulations_are_rejected() {
        let t = triangulate(&generate(Pattern::Uniform, 300, 1)).unwrap();
        let ij: Vec<[i64; 2]> = t
            .points
            .iter()
            .map(|p| [(p[0] / QUANTUM) as i64, (p[1] / QUANTUM) as i64])
            .collect();
        assert!(check_torus(&ij, &t.triangles, &t.shifts).is_ok());
        // A triangle missing (and one doubled, to keep F = 2V).
        let (mut tr, mut sh) = (t.triangles.clone(), t.shifts.clone());
        tr[5] = tr[6];
        sh[5] = sh[6];
        assert!(check_torus(&ij, &tr, &sh).is_err());
        // A corner shifted by a whole tile: edges lose their twins.
        let mut sh = t.shifts.clone();
        sh[7][0][0] += 1;
        assert!(check_torus(&ij, &t.triangles, &sh).is_err());
        // Orientation flipped.
        let mut tr = t.triangles.clone();
        let mut sh = t.shifts.clone();
        tr[3].swap(1, 2);
        sh[3].swap(1, 2);
        assert!(check_torus(&ij, &tr, &sh).is_err());
        // Wrong count.
        assert!(check_torus(&ij, &t.triangles[1..], &t.shifts[1..]).is_err());
    }
}
