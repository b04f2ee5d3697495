//! Binary STL, the 3D-printing format: an 80-byte header, the triangle
//! count, then per triangle its unit normal, its three corners and a zero
//! attribute word, little-endian `f32`. Only positions travel (no indices:
//! a reader welds corners by their exact coordinates, as [`read_stl`] does).

use super::{ExportError, NamedMesh, ReadError};
use crate::mesh::Mesh;
use glam::Vec3;
use std::collections::HashMap;
use std::io::Write;

/// Bytes of one triangle record.
const RECORD: usize = 50;

/// Writes `mesh` as binary STL with every position multiplied by `scale`
/// (for example model units to millimetres).
pub fn write_stl(out: &mut dyn Write, mesh: &Mesh, scale: f32) -> Result<(), ExportError> {
    let n = mesh.triangle_count();
    if n > u32::MAX as usize {
        return Err(ExportError::TooLarge {
            what: "the STL triangle count",
            size: n as u64,
            limit: u32::MAX as u64,
        });
    }
    let mut header = [b' '; 80];
    let text = b"sylva bark, binary STL";
    header[..text.len()].copy_from_slice(text);
    out.write_all(&header)?;
    out.write_all(&(n as u32).to_le_bytes())?;
    let mut buf = Vec::with_capacity(RECORD * 4096);
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize] * scale);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        for v in [normal, a, b, c] {
            for x in v.to_array() {
                buf.extend_from_slice(&x.to_le_bytes());
            }
        }
        buf.extend_from_slice(&[0, 0]);
        if buf.len() >= RECORD * 4096 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    out.write_all(&buf)?;
    Ok(())
}

/// Reads a binary STL back as one indexed mesh named `stl`: corners with the
/// same coordinates (bit for bit) become one vertex.
pub fn read_stl(bytes: &[u8]) -> Result<Vec<NamedMesh>, ReadError> {
    let err = |at: &str, message: String| ReadError::Stl {
        at: at.to_string(),
        message,
    };
    if bytes.len() < 84 {
        return Err(err(
            "header",
            format!("{} bytes, fewer than the 84 of a header", bytes.len()),
        ));
    }
    let n = u32::from_le_bytes(bytes[80..84].try_into().expect("4 bytes")) as usize;
    let want = 84 + n as u64 * RECORD as u64;
    if bytes.len() as u64 != want {
        return Err(err(
            "triangle count",
            format!(
                "{n} triangles need {want} bytes, the file has {}",
                bytes.len()
            ),
        ));
    }
    let mut mesh = Mesh::default();
    let mut index: HashMap<[u32; 3], u32> = HashMap::with_capacity(n / 2 + 1);
    for rec in bytes[84..].chunks_exact(RECORD) {
        let f = |k: usize| f32::from_le_bytes(rec[4 * k..4 * k + 4].try_into().expect("4 bytes"));
        for corner in 1..4 {
            let p = Vec3::new(f(3 * corner), f(3 * corner + 1), f(3 * corner + 2));
            let key = p.to_array().map(f32::to_bits);
            let next = mesh.positions.len() as u32;
            let i = *index.entry(key).or_insert_with(|| {
                mesh.positions.push(p);
                next
            });
            mesh.indices.push(i);
        }
    }
    Ok(vec![NamedMesh {
        name: "bark".to_string(),
        mesh,
    }])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mesh_round_trips_scaled_and_welded() {
        let m = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            indices: vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
            ..Mesh::default()
        };
        let mut out = Vec::new();
        write_stl(&mut out, &m, 10.0).unwrap();
        assert_eq!(out.len(), 84 + 4 * RECORD);
        let back = read_stl(&out).unwrap();
        let b = &back[0].mesh;
        // Corners welded back into 4 vertices, triangles at the scaled points.
        assert_eq!((b.vertex_count(), b.triangle_count()), (4, 4));
        for (x, y) in b.indices.iter().zip(&m.indices) {
            assert_eq!(b.positions[*x as usize], m.positions[*y as usize] * 10.0);
        }
        // Normals of the records point outward.
        let nz = f32::from_le_bytes(out[84 + 8..84 + 12].try_into().unwrap());
        assert_eq!(nz, -1.0);
        assert!(read_stl(&out[..out.len() - 1])
            .unwrap_err()
            .to_string()
            .contains("triangle count"));
        assert!(read_stl(&out[..10]).is_err());
    }
}
