//! Reading a GLB back into meshes, for `sylva check` and the tests: every
//! triangle primitive's positions, normals and indices (all component types),
//! each glTF mesh merged into one [`Mesh`]. Every offset and count is
//! checked against the file; nothing here can panic or over-allocate on a
//! malformed file.

use super::{NamedMesh, ReadError};
use crate::mesh::Mesh;
use glam::Vec3;
use serde_json::Value;

fn err(at: impl Into<String>, message: impl Into<String>) -> ReadError {
    ReadError::Glb {
        at: at.into(),
        message: message.into(),
    }
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// The meshes of a GLB file.
pub fn read_glb(bytes: &[u8]) -> Result<Vec<NamedMesh>, ReadError> {
    if bytes.len() < 20 || &bytes[..4] != b"glTF" {
        return Err(err("header", "not a GLB file (no `glTF` magic)"));
    }
    let version = u32_at(bytes, 4).unwrap_or(0);
    if version != 2 {
        return Err(err("header", format!("version {version}, expected 2")));
    }
    let total = u32_at(bytes, 8).unwrap_or(0) as usize;
    if total != bytes.len() {
        return Err(err(
            "header",
            format!(
                "length field {total} but the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    let mut json: Option<&[u8]> = None;
    let mut bin: Option<&[u8]> = None;
    let mut at = 12;
    while at < bytes.len() {
        let (len, kind) = match (u32_at(bytes, at), u32_at(bytes, at + 4)) {
            (Some(l), Some(k)) => (l as usize, k),
            _ => return Err(err(format!("chunk at byte {at}"), "truncated chunk header")),
        };
        let data = bytes
            .get(at + 8..(at + 8).saturating_add(len))
            .ok_or_else(|| {
                err(
                    format!("chunk at byte {at}"),
                    format!("length {len} runs past the end"),
                )
            })?;
        match kind {
            0x4E4F_534A if json.is_none() => json = Some(data),
            0x004E_4942 if bin.is_none() => bin = Some(data),
            _ => {}
        }
        at += 8 + len;
        at = at.div_ceil(4) * 4;
    }
    let json = json.ok_or_else(|| err("chunks", "no JSON chunk"))?;
    let doc: Value = serde_json::from_slice(json).map_err(|e| err("JSON chunk", e.to_string()))?;
    let bin = bin.unwrap_or(&[]);
    let reader = Reader {
        doc: &doc,
        bin,
        budget: std::cell::Cell::new((bin.len() as u64).saturating_mul(READ_FACTOR).max(1 << 16)),
    };
    let mut out = Vec::new();
    let meshes = doc
        .get("meshes")
        .and_then(Value::as_array)
        .map_or(&[][..], |v| v.as_slice());
    for (mi, m) in meshes.iter().enumerate() {
        let name = m
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("mesh {mi}"), str::to_string);
        let mut mesh = Mesh::default();
        let prims = m
            .get("primitives")
            .and_then(Value::as_array)
            .ok_or_else(|| err(format!("mesh {mi}"), "no primitives"))?;
        for (pi, p) in prims.iter().enumerate() {
            let where_ = format!("mesh {mi} primitive {pi}");
            let mode = p.get("mode").and_then(Value::as_u64).unwrap_or(4);
            if mode != 4 {
                return Err(err(
                    where_,
                    format!("mode {mode}: only triangles (4) can be checked"),
                ));
            }
            let attrs = p
                .get("attributes")
                .ok_or_else(|| err(&where_, "no attributes"))?;
            let pos_acc = attrs
                .get("POSITION")
                .and_then(Value::as_u64)
                .ok_or_else(|| err(&where_, "no POSITION"))?;
            let positions = reader.vec3s(pos_acc as usize)?;
            let normals = match attrs.get("NORMAL").and_then(Value::as_u64) {
                Some(a) => Some(reader.vec3s(a as usize)?),
                None => None,
            };
            if normals.as_ref().is_some_and(|n| n.len() != positions.len()) {
                return Err(err(&where_, "NORMAL and POSITION counts differ"));
            }
            let uvs = match attrs.get("TEXCOORD_0").and_then(Value::as_u64) {
                Some(a) => reader.vec2s(a as usize)?,
                None => Vec::new(),
            };
            if !uvs.is_empty() && uvs.len() != positions.len() {
                return Err(err(&where_, "TEXCOORD_0 and POSITION counts differ"));
            }
            let indices = match p.get("indices").and_then(Value::as_u64) {
                Some(a) => reader.indices(a as usize)?,
                None => (0..positions.len() as u32).collect(),
            };
            let part = Mesh {
                normals: normals.unwrap_or_default(),
                uvs,
                positions,
                indices,
                ..Mesh::default()
            };
            let keep_normals = mesh.normals.len() == mesh.positions.len()
                && part.normals.len() == part.positions.len();
            let keep_uvs =
                mesh.uvs.len() == mesh.positions.len() && part.uvs.len() == part.positions.len();
            let base = mesh.positions.len() as u32;
            if keep_uvs {
                mesh.uvs.extend_from_slice(&part.uvs);
            } else {
                mesh.uvs.clear();
            }
            mesh.positions.extend_from_slice(&part.positions);
            if keep_normals {
                mesh.normals.extend_from_slice(&part.normals);
            } else {
                mesh.normals.clear();
            }
            mesh.indices
                .extend(part.indices.iter().map(|i| i.saturating_add(base)));
        }
        out.push(NamedMesh { name, mesh });
    }
    Ok(out)
}

/// Accessors may together read at most this many times the BIN chunk's bytes
/// (accessors shared by many primitives, or overlapping strides, would
/// otherwise multiply a small file into an unbounded allocation).
const READ_FACTOR: u64 = 4;

struct Reader<'a> {
    doc: &'a Value,
    bin: &'a [u8],
    /// Bytes of elements the accessors may still read.
    budget: std::cell::Cell<u64>,
}

/// The elements of one accessor, where they are in the BIN chunk.
struct Elements<'a> {
    view: &'a [u8],
    offset: usize,
    stride: usize,
    size: usize,
    count: usize,
}

impl<'a> Elements<'a> {
    /// The bytes of each element in turn (each checked to lie in the view).
    fn iter(&self) -> impl Iterator<Item = &'a [u8]> + '_ {
        (0..self.count).map(|i| {
            let at = self.offset + i * self.stride;
            &self.view[at..at + self.size]
        })
    }
}

impl Reader<'_> {
    /// Accessor `a`'s elements, component type and type, every offset
    /// checked against its buffer view and the view against the BIN chunk.
    fn elements(&self, a: usize) -> Result<(Elements<'_>, u64, &str), ReadError> {
        let at = format!("accessor {a}");
        let acc = self
            .doc
            .get("accessors")
            .and_then(|v| v.get(a))
            .ok_or_else(|| err(&at, "does not exist"))?;
        if acc.get("sparse").is_some() {
            return Err(err(&at, "sparse accessors are not supported"));
        }
        let count = acc
            .get("count")
            .and_then(Value::as_u64)
            .ok_or_else(|| err(&at, "no count"))? as usize;
        let ctype = acc
            .get("componentType")
            .and_then(Value::as_u64)
            .ok_or_else(|| err(&at, "no componentType"))?;
        let ty = acc
            .get("type")
            .and_then(Value::as_str)
            .ok_or_else(|| err(&at, "no type"))?;
        let comps = match ty {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            _ => return Err(err(&at, format!("type {ty} is not supported"))),
        };
        let csize = match ctype {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            5125 | 5126 => 4,
            _ => return Err(err(&at, format!("componentType {ctype} is unknown"))),
        };
        let elem = comps * csize;
        let view_i = acc
            .get("bufferView")
            .and_then(Value::as_u64)
            .ok_or_else(|| {
                err(
                    &at,
                    "no bufferView (zero-filled accessors are not supported)",
                )
            })?;
        let view = self
            .doc
            .get("bufferViews")
            .and_then(|v| v.get(view_i as usize))
            .ok_or_else(|| err(&at, format!("bufferView {view_i} does not exist")))?;
        if view.get("buffer").and_then(Value::as_u64) != Some(0) {
            return Err(err(&at, "only buffer 0 (the GLB's BIN chunk) is supported"));
        }
        let u = |v: &Value, k: &str| v.get(k).and_then(Value::as_u64).unwrap_or(0) as usize;
        let (voff, vlen) = (u(view, "byteOffset"), u(view, "byteLength"));
        let stride = match u(view, "byteStride") {
            0 => elem,
            s => s,
        };
        let view_bytes = self
            .bin
            .get(voff..voff.saturating_add(vlen))
            .ok_or_else(|| err(&at, format!("bufferView {view_i} runs past the BIN chunk")))?;
        let aoff = u(acc, "byteOffset");
        if count > 0 {
            let need = (count - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(aoff))
                .and_then(|x| x.checked_add(elem));
            if need.is_none_or(|n| n > view_bytes.len()) {
                return Err(err(
                    &at,
                    format!("{count} elements do not fit in bufferView {view_i}"),
                ));
            }
        }
        let bytes = (count as u64).saturating_mul(elem as u64);
        let left = self.budget.get();
        if bytes > left {
            return Err(err(
                &at,
                format!(
                    "{count} elements of {elem} bytes: the accessors read more than {READ_FACTOR} times the BIN chunk's {} bytes",
                    self.bin.len()
                ),
            ));
        }
        self.budget.set(left - bytes);
        let data = Elements {
            view: view_bytes,
            offset: aoff,
            stride,
            size: elem,
            count,
        };
        Ok((data, ctype, ty))
    }

    fn vec3s(&self, a: usize) -> Result<Vec<Vec3>, ReadError> {
        let (data, ctype, ty) = self.elements(a)?;
        if ctype != 5126 || ty != "VEC3" {
            return Err(err(format!("accessor {a}"), "expected float VEC3"));
        }
        let f = |b: &[u8], k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
        Ok(data
            .iter()
            .map(|b| Vec3::new(f(b, 0), f(b, 1), f(b, 2)))
            .collect())
    }

    /// Float VEC2 elements; none for other (quantized) uvs, which the checks do without.
    fn vec2s(&self, a: usize) -> Result<Vec<glam::Vec2>, ReadError> {
        let (data, ctype, ty) = self.elements(a)?;
        if ctype != 5126 || ty != "VEC2" {
            return Ok(Vec::new());
        }
        let f = |b: &[u8], k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
        Ok(data
            .iter()
            .map(|b| glam::Vec2::new(f(b, 0), f(b, 1)))
            .collect())
    }

    fn indices(&self, a: usize) -> Result<Vec<u32>, ReadError> {
        let (data, ctype, ty) = self.elements(a)?;
        if ty != "SCALAR" {
            return Err(err(format!("accessor {a}"), "indices must be SCALAR"));
        }
        Ok(match ctype {
            5121 => data.iter().map(|b| b[0] as u32).collect(),
            5123 => data
                .iter()
                .map(|b| u16::from_le_bytes([b[0], b[1]]) as u32)
                .collect(),
            5125 => data
                .iter()
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
            _ => {
                return Err(err(
                    format!("accessor {a}"),
                    "indices must be unsigned bytes, shorts or ints",
                ))
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A GLB of `json` and a BIN chunk of `bin` bytes.
    fn glb(json: &str, bin: usize) -> Vec<u8> {
        let mut j = json.as_bytes().to_vec();
        j.resize(j.len().div_ceil(4) * 4, b' ');
        let b = vec![0u8; bin.div_ceil(4) * 4];
        let total = 12 + 8 + j.len() + 8 + b.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(j.len() as u32).to_le_bytes());
        out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
        out.extend_from_slice(&j);
        out.extend_from_slice(&(b.len() as u32).to_le_bytes());
        out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
        out.extend_from_slice(&b);
        out
    }

    fn doc(primitives: usize, count: usize, stride: usize) -> String {
        let prims = vec![r#"{"attributes":{"POSITION":0}}"#; primitives].join(",");
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{len}}}],
            "bufferViews":[{{"buffer":0,"byteLength":{len},"byteStride":{stride}}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3"}}],
            "meshes":[{{"primitives":[{prims}]}}]}}"#,
            len = 12 * 10_000,
        )
    }

    #[test]
    fn reads_are_bounded_by_the_bin_chunk() {
        // One accessor of 10,000 vertices read by 4 primitives: within the budget.
        let ok = read_glb(&glb(&doc(4, 10_000, 12), 120_000)).unwrap();
        assert_eq!(ok[0].mesh.positions.len(), 40_000);
        // Read by 1,000 primitives it would allocate 250 times the file.
        let e = read_glb(&glb(&doc(1000, 10_000, 12), 120_000)).unwrap_err();
        assert!(e.to_string().contains("BIN chunk"), "{e}");
        // Overlapping elements (stride 1) read 12 times the bytes they span.
        let e = read_glb(&glb(&doc(1, 119_989, 1), 120_000)).unwrap_err();
        assert!(e.to_string().contains("BIN chunk"), "{e}");
    }
}
