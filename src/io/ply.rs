//! surface.ply: the surface tile as a binary little-endian PLY mesh, every triangle geometrically
//! exact in the plane.
//!
//! The vertices are the mesh's own, followed by the shifted copies that border-crossing
//! triangles need (corner `k` of triangle `t` with shift (sx, sy) ≠ 0 becomes a copy of its
//! vertex at + (sx, sy, 0), one copy per distinct (vertex, shift)). Faces keep the mesh's order
//! and corner order (counter-clockwise from +z), so tiling the file by integer translations
//! covers the plane exactly once. The header records the torus mesh's own counts as `obj_info`.

use crate::mesh::Mesh;
use crate::{Error, Result};
use glam::DVec3;
use std::collections::HashMap;
use std::io::Write;

const WHAT: &str = "surface.ply";

/// Writes surface.ply for `mesh` to `w` (which should be buffered).
pub fn write_surface_ply<W: Write>(mesh: &Mesh, w: &mut W) -> Result<()> {
    let (copies, faces) = unfold(mesh)?;
    let nv = mesh.vertices.len() + copies.len();
    if i32::try_from(nv).is_err() {
        return Err(encode(format!("{nv} vertices exceed PLY's int indices")));
    }
    let io = |e| Error::io("writing", WHAT, e);
    write!(
        w,
        "ply\n\
         format binary_little_endian 1.0\n\
         comment microsurf surface tile on the unit torus: {} vertices and {} triangles, \
         followed by {} shifted vertex copies for triangles that cross the tile border\n\
         obj_info torus_vertices {}\n\
         obj_info torus_triangles {}\n\
         element vertex {nv}\n\
         property double x\n\
         property double y\n\
         property double z\n\
         element face {}\n\
         property list uchar int vertex_indices\n\
         end_header\n",
        mesh.vertices.len(),
        mesh.triangles.len(),
        copies.len(),
        mesh.vertices.len(),
        mesh.triangles.len(),
        faces.len()
    )
    .map_err(io)?;
    for (i, v) in mesh.vertices.iter().chain(&copies).enumerate() {
        if !v.is_finite() {
            return Err(encode(format!("vertex {i} is {v}, not finite")));
        }
        for x in v.to_array() {
            w.write_all(&x.to_le_bytes()).map_err(io)?;
        }
    }
    for f in &faces {
        w.write_all(&[3]).map_err(io)?;
        for &i in f {
            // Fits: every index is below nv, which fits an i32.
            w.write_all(&(i as i32).to_le_bytes()).map_err(io)?;
        }
    }
    Ok(())
}

/// The shifted vertex copies (indexed after the mesh's vertices) and the faces that use them.
fn unfold(mesh: &Mesh) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let n = mesh.vertices.len();
    if mesh.shifts.len() != mesh.triangles.len() {
        return Err(encode(format!(
            "the mesh has {} triangles but {} shift triples",
            mesh.triangles.len(),
            mesh.shifts.len()
        )));
    }
    let mut copies = Vec::new();
    let mut index: HashMap<(u32, i8, i8), u32> = HashMap::new();
    let mut faces = Vec::with_capacity(mesh.triangles.len());
    for (t, (tri, sh)) in mesh.triangles.iter().zip(&mesh.shifts).enumerate() {
        let mut face = [0u32; 3];
        for k in 0..3 {
            let v = tri[k];
            let Some(&p) = mesh.vertices.get(v as usize) else {
                return Err(encode(format!("triangle {t} uses vertex {v} of {n}")));
            };
            let [sx, sy] = sh[k];
            face[k] = if sx == 0 && sy == 0 {
                v
            } else {
                match index.get(&(v, sx, sy)) {
                    Some(&i) => i,
                    None => {
                        let i = u32::try_from(n + copies.len())
                            .map_err(|_| encode("too many vertex copies for u32 indices".into()))?;
                        copies.push(DVec3::new(p.x + sx as f64, p.y + sy as f64, p.z));
                        index.insert((v, sx, sy), i);
                        i
                    }
                }
            };
        }
        faces.push(face);
    }
    Ok((copies, faces))
}

fn encode(message: String) -> Error {
    Error::Encode {
        what: WHAT.into(),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A parsed PLY: header lines, vertices, faces.
    fn parse(bytes: &[u8]) -> (Vec<String>, Vec<DVec3>, Vec<[usize; 3]>) {
        let end = b"end_header\n";
        let split = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
        let header: Vec<String> = std::str::from_utf8(&bytes[..split])
            .unwrap()
            .lines()
            .map(String::from)
            .collect();
        let count = |element: &str| -> usize {
            let prefix = format!("element {element} ");
            header
                .iter()
                .find_map(|l| l.strip_prefix(&prefix))
                .unwrap()
                .parse()
                .unwrap()
        };
        let (nv, nf) = (count("vertex"), count("face"));
        let mut body = &bytes[split..];
        let mut take = |n: usize| {
            let (a, b) = body.split_at(n);
            body = b;
            a
        };
        let vertices = (0..nv)
            .map(|_| {
                let mut xyz = [0.0; 3];
                for c in &mut xyz {
                    *c = f64::from_le_bytes(take(8).try_into().unwrap());
                }
                DVec3::from_array(xyz)
            })
            .collect();
        let faces = (0..nf)
            .map(|_| {
                assert_eq!(take(1), [3]);
                std::array::from_fn(|_| i32::from_le_bytes(take(4).try_into().unwrap()) as usize)
            })
            .collect();
        assert!(body.is_empty(), "{} trailing bytes", body.len());
        (header, vertices, faces)
    }

    fn write(mesh: &Mesh) -> Vec<u8> {
        let mut buf = Vec::new();
        write_surface_ply(mesh, &mut buf).unwrap();
        buf
    }

    #[test]
    fn one_vertex_torus_unfolds_into_a_unit_square() {
        let mesh = crate::fixtures::io::one_vertex_torus();
        let (header, vertices, faces) = parse(&write(&mesh));
        assert_eq!(header[..2], ["ply", "format binary_little_endian 1.0"]);
        assert!(header.contains(&"obj_info torus_vertices 1".to_string()));
        assert!(header.contains(&"obj_info torus_triangles 2".to_string()));
        assert!(header.contains(&"property list uchar int vertex_indices".to_string()));
        // The vertex and its copies at +(1,0), +(1,1) (shared by both faces) and +(0,1).
        assert_eq!(vertices.len(), 4);
        assert_eq!(faces, [[0, 1, 2], [0, 2, 3]]);
        assert_eq!(vertices[2], DVec3::new(1.25, 1.25, 0.0));
        let mut area = 0.0;
        for f in &faces {
            let [a, b, c] = f.map(|i| vertices[i]);
            let n = (b - a).cross(c - a);
            assert!(n.z > 0.0, "counter-clockwise from +z");
            area += n.length() / 2.0;
        }
        assert!((area - 1.0).abs() < 1e-15, "{area}");
    }

    #[test]
    fn faces_reproduce_the_mesh_corners_exactly() {
        let mut mesh = crate::fixtures::io::one_vertex_torus();
        mesh.vertices[0].z = 0.125;
        let (_, vertices, faces) = parse(&write(&mesh));
        assert_eq!(&vertices[..1], &mesh.vertices[..]);
        for (t, f) in faces.iter().enumerate() {
            assert_eq!(f.map(|i| vertices[i]), mesh.corners(t));
        }
    }

    #[test]
    fn malformed_meshes_are_refused() {
        let mut mesh = crate::fixtures::io::one_vertex_torus();
        mesh.triangles[1][2] = 5;
        assert!(matches!(
            write_surface_ply(&mesh, &mut Vec::new()),
            Err(Error::Encode { .. })
        ));
        let mut mesh = crate::fixtures::io::one_vertex_torus();
        mesh.shifts.pop();
        assert!(write_surface_ply(&mesh, &mut Vec::new()).is_err());
        let mut mesh = crate::fixtures::io::one_vertex_torus();
        mesh.vertices[0].z = f64::NAN;
        assert!(write_surface_ply(&mesh, &mut Vec::new()).is_err());
    }
}
