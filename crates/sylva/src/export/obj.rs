//! Wavefront OBJ + MTL: objects `bark` and `leaves` with positions, uvs and
//! normals, materials of the same names in the MTL file (colours as sRGB
//! `Kd`, the convention of OBJ viewers). Floats are written in their
//! shortest exact form, so a file read back gives the same positions.
//! The reader takes `v`, `vn`, `f` (any of `v`, `v/t`, `v//n`, `v/t/n`,
//! negative indices, polygons fanned into triangles) and `o`/`g` objects.

use super::{ExportError, NamedMesh, ReadError};
use crate::color;
use crate::mesh::{Mesh, TreeMesh};
use glam::Vec3;
use std::io::Write;

/// Writes the tree as OBJ, naming `mtl_file` (the MTL file's name, beside it) in `mtllib`.
pub fn write_obj(tree: &TreeMesh, mtl_file: &str, w: &mut dyn Write) -> Result<(), ExportError> {
    let mut w = std::io::BufWriter::with_capacity(1 << 20, w);
    writeln!(w, "# sylva {}", env!("CARGO_PKG_VERSION"))?;
    writeln!(w, "mtllib {mtl_file}")?;
    let mut base = 1u64;
    for (name, m) in [("bark", &tree.bark), ("leaves", &tree.leaves)] {
        if m.positions.is_empty() {
            continue;
        }
        writeln!(w, "o {name}")?;
        writeln!(w, "usemtl {name}")?;
        for p in &m.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        let with_uv = m.uvs.len() == m.positions.len();
        let with_n = m.normals.len() == m.positions.len();
        if with_uv {
            for t in &m.uvs {
                writeln!(w, "vt {} {}", t.x, t.y)?;
            }
        }
        if with_n {
            for n in &m.normals {
                writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
            }
        }
        for t in m.triangles() {
            let [a, b, c] = t.map(|i| i as u64 + base);
            match (with_uv, with_n) {
                (true, true) => writeln!(w, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?,
                (false, true) => writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?,
                (true, false) => writeln!(w, "f {a}/{a} {b}/{b} {c}/{c}")?,
                (false, false) => writeln!(w, "f {a} {b} {c}")?,
            }
        }
        base += m.positions.len() as u64;
    }
    w.flush()?;
    Ok(())
}

/// Writes the MTL file of [`write_obj`]'s materials.
pub fn write_mtl(w: &mut dyn Write) -> Result<(), ExportError> {
    writeln!(w, "# sylva {}", env!("CARGO_PKG_VERSION"))?;
    for (name, colour) in [("bark", color::BARK), ("leaves", color::LEAVES)] {
        let [r, g, b] = colour.to_array();
        writeln!(w, "newmtl {name}")?;
        writeln!(w, "Ka 0 0 0")?;
        writeln!(w, "Kd {r:.6} {g:.6} {b:.6}")?;
        writeln!(w, "Ks 0 0 0")?;
        writeln!(w, "illum 1")?;
    }
    Ok(())
}

/// A triangle's corners: (position index, normal index, uv index).
type Face = [(u32, Option<u32>, Option<u32>); 3];

/// The objects of an OBJ file as meshes (vertices renumbered per object, in
/// file order); a file without `o`/`g` gives one mesh named `obj`.
pub fn read_obj(text: &str) -> Result<Vec<NamedMesh>, ReadError> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut uvs: Vec<glam::Vec2> = Vec::new();
    let mut objects: Vec<(String, Vec<Face>)> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let bad = |message: String| ReadError::Obj { line, message };
        let mut parts = raw.split_whitespace();
        let Some(tag) = parts.next() else { continue };
        match tag {
            "vt" => {
                let mut uv = [0f32; 2];
                for c in &mut uv {
                    let s = parts
                        .next()
                        .ok_or_else(|| bad("`vt` needs 2 numbers".into()))?;
                    *c = s
                        .parse()
                        .map_err(|_| bad(format!("`{s}` is not a number")))?;
                }
                uvs.push(glam::Vec2::from_array(uv));
            }
            "v" | "vn" => {
                let mut xyz = [0f32; 3];
                for c in &mut xyz {
                    let s = parts
                        .next()
                        .ok_or_else(|| bad(format!("`{tag}` needs 3 numbers")))?;
                    *c = s
                        .parse()
                        .map_err(|_| bad(format!("`{s}` is not a number")))?;
                }
                let v = Vec3::from_array(xyz);
                if tag == "v" {
                    positions.push(v);
                } else {
                    normals.push(v);
                }
            }
            "o" | "g" => {
                let name = parts.collect::<Vec<_>>().join(" ");
                objects.push((
                    if name.is_empty() {
                        "unnamed".into()
                    } else {
                        name
                    },
                    Vec::new(),
                ));
            }
            "f" => {
                let mut corners = Vec::new();
                for c in parts {
                    let mut it = c.split('/');
                    let resolve = |s: &str, n: usize, what: &str| -> Result<u32, ReadError> {
                        let i: i64 = s
                            .parse()
                            .map_err(|_| bad(format!("`{c}`: `{s}` is not an index")))?;
                        let r = if i > 0 { i - 1 } else { n as i64 + i };
                        if i == 0 || r < 0 || r >= n as i64 {
                            return Err(bad(format!(
                                "`{c}`: {what} index {i} is out of range (1..={n})"
                            )));
                        }
                        Ok(r as u32)
                    };
                    let v = resolve(it.next().unwrap_or(""), positions.len(), "vertex")?;
                    let uv = match it.next() {
                        Some(s) if !s.is_empty() => Some(resolve(s, uvs.len(), "uv")?),
                        _ => None,
                    };
                    let n = match it.next() {
                        Some(s) if !s.is_empty() => Some(resolve(s, normals.len(), "normal")?),
                        _ => None,
                    };
                    corners.push((v, n, uv));
                }
                if corners.len() < 3 {
                    return Err(bad(format!(
                        "a face needs 3 corners, got {}",
                        corners.len()
                    )));
                }
                if objects.is_empty() {
                    objects.push(("obj".into(), Vec::new()));
                }
                let faces = &mut objects.last_mut().unwrap().1;
                for i in 1..corners.len() - 1 {
                    faces.push([corners[0], corners[i], corners[i + 1]]);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    for (name, faces) in objects {
        if faces.is_empty() {
            continue;
        }
        // Renumber the positions this object uses, in file order.
        let mut used: Vec<u32> = faces.iter().flatten().map(|c| c.0).collect();
        used.sort_unstable();
        used.dedup();
        let local = |v: u32| used.binary_search(&v).unwrap() as u32;
        let mut mesh = Mesh {
            positions: used.iter().map(|&v| positions[v as usize]).collect(),
            ..Mesh::default()
        };
        let mut vn = vec![None; used.len()];
        let mut vt = vec![None; used.len()];
        for f in &faces {
            for &(v, n, uv) in f {
                mesh.indices.push(local(v));
                if let Some(n) = n {
                    vn[local(v) as usize] = Some(normals[n as usize]);
                }
                if let Some(uv) = uv {
                    vt[local(v) as usize] = Some(uvs[uv as usize]);
                }
            }
        }
        if vn.iter().all(Option::is_some) {
            mesh.normals = vn.into_iter().flatten().collect();
        }
        if vt.iter().all(Option::is_some) {
            mesh.uvs = vt.into_iter().flatten().collect();
        }
        out.push(NamedMesh { name, mesh });
    }
    Ok(out)
}
