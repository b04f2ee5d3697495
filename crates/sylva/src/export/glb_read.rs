//! Reading a GLB back into meshes, for `sylva check` and the tests: every
//! triangle primitive's positions, normals and indices (all component types),
//! each glTF mesh merged into one [`Mesh`]; and the materials with the
//! images their textures show ([`read_glb_materials`]). Every offset and count is
//! checked against the file; nothing here can panic or over-allocate on a
//! malformed file.
//!
//! Quantized files (`KHR_mesh_quantization`) are decoded: integer
//! positions through their mesh node's transform (a skinned mesh's: its
//! first joint's rest transform times that joint's inverse bind matrix,
//! where glTF puts the dequantization), normalized normals and uvs (the
//! latter through their material's `KHR_texture_transform`); views
//! compressed by meshoptimizer (`EXT_meshopt_compression`, attribute and
//! triangle modes without filters) are decoded first, at most
//! [`DECODE_FACTOR`] times the BIN chunk's bytes in all.

use super::{NamedMesh, ReadError};
use crate::mesh::Mesh;
use glam::{Mat4, Quat, Vec2, Vec3};
use serde_json::Value;

/// Decoded meshopt views may hold at most this many times the BIN chunk's bytes.
pub const DECODE_FACTOR: u64 = 16;

fn err(at: impl Into<String>, message: impl Into<String>) -> ReadError {
    ReadError::Glb {
        at: at.into(),
        message: message.into(),
    }
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// The JSON document and the BIN chunk (empty when there is none) of a GLB
/// file, its header and chunk lengths checked.
fn chunks(bytes: &[u8]) -> Result<(Value, &[u8]), ReadError> {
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
    Ok((doc, bin.unwrap_or(&[])))
}

/// The meshes of a GLB file.
pub fn read_glb(bytes: &[u8]) -> Result<Vec<NamedMesh>, ReadError> {
    let (doc, bin) = chunks(bytes)?;
    let decoded = decode_meshopt_views(&doc, bin)?;
    let decoded_len: u64 = decoded.iter().flatten().map(|v| v.len() as u64).sum();
    let reader = Reader {
        doc: &doc,
        bin,
        decoded,
        budget: std::cell::Cell::new(
            (bin.len() as u64 + decoded_len)
                .saturating_mul(READ_FACTOR)
                .max(1 << 16),
        ),
    };
    let transforms = mesh_transforms(&reader)?;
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
            let (mut positions, quantized) = reader.vec3s(pos_acc as usize)?;
            if quantized {
                // Integers: into the mesh's frame through the dequantizing transform.
                let m = transforms
                    .get(mi)
                    .copied()
                    .flatten()
                    .unwrap_or(Mat4::IDENTITY);
                for p in &mut positions {
                    *p = m.transform_point3(*p);
                }
            }
            let normals = match attrs.get("NORMAL").and_then(Value::as_u64) {
                Some(a) => {
                    let (mut n, quantized) = reader.vec3s(a as usize)?;
                    if quantized {
                        for v in &mut n {
                            *v = v.normalize_or_zero();
                        }
                    }
                    Some(n)
                }
                None => None,
            };
            if normals.as_ref().is_some_and(|n| n.len() != positions.len()) {
                return Err(err(&where_, "NORMAL and POSITION counts differ"));
            }
            let uvs = match attrs.get("TEXCOORD_0").and_then(Value::as_u64) {
                Some(a) => {
                    let (mut uvs, quantized) = reader.vec2s(a as usize)?;
                    if quantized {
                        let (offset, scale) = uv_transform(&doc, p);
                        for uv in &mut uvs {
                            *uv = offset + scale * *uv;
                        }
                    }
                    uvs
                }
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

/// The extensions a GLB file requires (`extensionsRequired`), in its order.
pub fn read_glb_extensions(bytes: &[u8]) -> Result<Vec<String>, ReadError> {
    let (doc, _) = chunks(bytes)?;
    Ok(doc
        .get("extensionsRequired")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .filter_map(|e| e.as_str().map(str::to_string))
        .collect())
}

/// An image a material's texture shows, as the file embeds it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ImageInfo {
    /// Its MIME type.
    pub mime_type: String,
    /// Pixels across and down, from its PNG header.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// Bytes it takes in the BIN chunk.
    pub bytes: usize,
}

/// A material of a GLB file, as `sylva check` reports it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MaterialInfo {
    /// Its name.
    pub name: String,
    /// `OPAQUE`, `MASK` or `BLEND`.
    pub alpha_mode: String,
    /// Its alpha cutoff under `MASK`.
    pub alpha_cutoff: Option<f64>,
    /// Whether both sides are drawn.
    pub double_sided: bool,
    /// The base colour texture's image.
    pub base_color: Option<ImageInfo>,
    /// The normal map's image.
    pub normal: Option<ImageInfo>,
}

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// The materials of a GLB file with the images their textures show; every
/// texture, image and buffer view they name is checked to exist, and an
/// embedded PNG to start with a PNG header.
pub fn read_glb_materials(bytes: &[u8]) -> Result<Vec<MaterialInfo>, ReadError> {
    let (doc, bin) = chunks(bytes)?;
    let get = |key: &str, i: u64| doc.get(key).and_then(|v| v.get(i as usize));
    let image_of = |slot: Option<&Value>, at: &str| -> Result<Option<ImageInfo>, ReadError> {
        let Some(slot) = slot else { return Ok(None) };
        let t = slot
            .get("index")
            .and_then(Value::as_u64)
            .ok_or_else(|| err(at, "a texture slot without an index"))?;
        let texture =
            get("textures", t).ok_or_else(|| err(at, format!("texture {t} does not exist")))?;
        let i = texture
            .get("source")
            .and_then(Value::as_u64)
            .ok_or_else(|| err(format!("texture {t}"), "no source image"))?;
        let image = get("images", i)
            .ok_or_else(|| err(format!("texture {t}"), format!("image {i} does not exist")))?;
        let at = format!("image {i}");
        let mime_type = image
            .get("mimeType")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let v = image
            .get("bufferView")
            .and_then(Value::as_u64)
            .ok_or_else(|| err(&at, "not embedded (no bufferView)"))?;
        let view = get("bufferViews", v)
            .ok_or_else(|| err(&at, format!("bufferView {v} does not exist")))?;
        let u = |k: &str| view.get(k).and_then(Value::as_u64).unwrap_or(0) as usize;
        let data = bin
            .get(u("byteOffset")..u("byteOffset").saturating_add(u("byteLength")))
            .ok_or_else(|| err(&at, format!("bufferView {v} runs past the BIN chunk")))?;
        if mime_type != "image/png" {
            return Err(err(
                &at,
                format!("mimeType `{mime_type}`: only image/png can be checked"),
            ));
        }
        if data.len() < 24 || data[..8] != PNG_SIGNATURE || &data[12..16] != b"IHDR" {
            return Err(err(&at, "not a PNG (no PNG signature and IHDR chunk)"));
        }
        let be = |k: usize| u32::from_be_bytes(data[k..k + 4].try_into().expect("4 bytes"));
        Ok(Some(ImageInfo {
            mime_type,
            width: be(16),
            height: be(20),
            bytes: data.len(),
        }))
    };
    let materials = doc
        .get("materials")
        .and_then(Value::as_array)
        .map_or(&[][..], |v| v.as_slice());
    materials
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let at = format!("material {k}");
            let pbr = m.get("pbrMetallicRoughness");
            Ok(MaterialInfo {
                name: m
                    .get("name")
                    .and_then(Value::as_str)
                    .map_or_else(|| at.clone(), str::to_string),
                alpha_mode: m
                    .get("alphaMode")
                    .and_then(Value::as_str)
                    .unwrap_or("OPAQUE")
                    .to_string(),
                alpha_cutoff: m.get("alphaCutoff").and_then(Value::as_f64),
                double_sided: m
                    .get("doubleSided")
                    .and_then(Value::as_bool)
                    .unwrap_or(false),
                base_color: image_of(pbr.and_then(|p| p.get("baseColorTexture")), &at)?,
                normal: image_of(m.get("normalTexture"), &at)?,
            })
        })
        .collect()
}

/// The `KHR_texture_transform` (offset, scale) of the base colour (else
/// the normal) texture of primitive `p`'s material; none is the identity.
fn uv_transform(doc: &Value, p: &Value) -> (Vec2, Vec2) {
    let material = p
        .get("material")
        .and_then(Value::as_u64)
        .and_then(|m| doc.get("materials")?.get(m as usize));
    let t = material.and_then(|m| {
        let slot = m
            .get("pbrMetallicRoughness")
            .and_then(|p| p.get("baseColorTexture"))
            .or_else(|| m.get("normalTexture"))?;
        slot.get("extensions")?.get("KHR_texture_transform")
    });
    let pair = |key: &str, default: f32| -> Vec2 {
        let v = t.and_then(|t| t.get(key)).and_then(Value::as_array);
        let at = |k: usize| {
            v.and_then(|v| v.get(k))
                .and_then(Value::as_f64)
                .map_or(default, |x| x as f32)
        };
        Vec2::new(at(0), at(1))
    };
    (pair("offset", 0.0), pair("scale", 1.0))
}

/// Floats of `key` in `v` (`n` of them), or `None` when absent or malformed.
fn floats<const N: usize>(v: &Value, key: &str) -> Option<[f32; N]> {
    let a = v.get(key)?.as_array()?;
    if a.len() != N {
        return None;
    }
    let mut out = [0f32; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64()? as f32;
    }
    Some(out)
}

/// The local transform of a node (its matrix, else its TRS).
fn local_transform(node: &Value) -> Mat4 {
    if let Some(m) = floats::<16>(node, "matrix") {
        return Mat4::from_cols_array(&m);
    }
    let t = floats::<3>(node, "translation").map_or(Vec3::ZERO, Vec3::from_array);
    let r =
        floats::<4>(node, "rotation").map_or(Quat::IDENTITY, |q| Quat::from_array(q).normalize());
    let s = floats::<3>(node, "scale").map_or(Vec3::ONE, Vec3::from_array);
    Mat4::from_scale_rotation_translation(s, r, t)
}

/// Per mesh, the transform that takes its positions into the scene at
/// rest: its first node's world transform, or for a skinned node its skin's
/// first joint's world transform times that joint's inverse bind matrix.
fn mesh_transforms(reader: &Reader) -> Result<Vec<Option<Mat4>>, ReadError> {
    let doc = reader.doc;
    let nodes = doc
        .get("nodes")
        .and_then(Value::as_array)
        .map_or(&[][..], |v| v.as_slice());
    let mut parent = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n
            .get("children")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if let Some(c) = c.as_u64().filter(|&c| (c as usize) < nodes.len()) {
                parent[c as usize] = Some(i);
            }
        }
    }
    // Up the parents, at most one step per node (a cycle ends there).
    let world = |mut i: usize| {
        let mut m = Mat4::IDENTITY;
        for _ in 0..=nodes.len() {
            m = local_transform(&nodes[i]) * m;
            match parent[i] {
                Some(p) => i = p,
                None => break,
            }
        }
        m
    };
    let meshes = doc
        .get("meshes")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let mut out = vec![None; meshes];
    for (i, n) in nodes.iter().enumerate() {
        let Some(m) = n.get("mesh").and_then(Value::as_u64).map(|m| m as usize) else {
            continue;
        };
        if m >= meshes || out[m].is_some() {
            continue;
        }
        out[m] = Some(match n.get("skin").and_then(Value::as_u64) {
            None => world(i),
            Some(s) => {
                let at = format!("skin {s}");
                let skin = doc
                    .get("skins")
                    .and_then(|v| v.get(s as usize))
                    .ok_or_else(|| err(&at, "does not exist"))?;
                let joint = skin
                    .get("joints")
                    .and_then(|j| j.get(0))
                    .and_then(Value::as_u64)
                    .filter(|&j| (j as usize) < nodes.len())
                    .ok_or_else(|| err(&at, "no first joint among the nodes"))?;
                let ibm = match skin.get("inverseBindMatrices").and_then(Value::as_u64) {
                    Some(a) => reader.first_matrix(a as usize)?,
                    None => Mat4::IDENTITY,
                };
                world(joint as usize) * ibm
            }
        });
    }
    Ok(out)
}

/// The bytes of every buffer view compressed by `EXT_meshopt_compression`
/// (by view index), decoded from the BIN chunk.
fn decode_meshopt_views(doc: &Value, bin: &[u8]) -> Result<Vec<Option<Vec<u8>>>, ReadError> {
    let views = doc
        .get("bufferViews")
        .and_then(Value::as_array)
        .map_or(&[][..], |v| v.as_slice());
    let mut left = (bin.len() as u64).saturating_mul(DECODE_FACTOR);
    let mut out = Vec::with_capacity(views.len());
    for (i, v) in views.iter().enumerate() {
        let Some(ext) = v
            .get("extensions")
            .and_then(|e| e.get("EXT_meshopt_compression"))
        else {
            out.push(None);
            continue;
        };
        let at = format!("bufferView {i} (EXT_meshopt_compression)");
        let u = |k: &str| ext.get(k).and_then(Value::as_u64);
        if u("buffer") != Some(0) {
            return Err(err(
                &at,
                "only data in buffer 0 (the BIN chunk) can be decoded",
            ));
        }
        let (count, stride) = match (u("count"), u("byteStride")) {
            (Some(c), Some(s)) => (c, s),
            _ => return Err(err(&at, "no count or byteStride")),
        };
        if let Some(f) = ext
            .get("filter")
            .and_then(Value::as_str)
            .filter(|f| *f != "NONE")
        {
            return Err(err(&at, format!("filter {f} cannot be decoded")));
        }
        let offset = u("byteOffset").unwrap_or(0) as usize;
        let len = u("byteLength").unwrap_or(0) as usize;
        let data = bin
            .get(offset..offset.saturating_add(len))
            .ok_or_else(|| err(&at, "runs past the BIN chunk"))?;
        let bytes = count.saturating_mul(stride);
        if bytes > left {
            return Err(err(
                &at,
                format!(
                    "{bytes} bytes decoded would pass {DECODE_FACTOR} times the BIN chunk's {}",
                    bin.len()
                ),
            ));
        }
        left -= bytes;
        let failed = |e: meshopt::Error| err(&at, format!("cannot decode: {e}"));
        let count = count as usize;
        let decoded: Vec<u8> = match (ext.get("mode").and_then(Value::as_str), stride) {
            (Some("ATTRIBUTES"), s) if s % 4 == 0 && (4..=32).contains(&s) => {
                decode_vertices(data, count, s as usize / 4).map_err(failed)?
            }
            (Some(mode @ ("TRIANGLES" | "INDICES")), 2) => {
                decode_indices::<u16>(mode == "TRIANGLES", data, count).map_err(failed)?
            }
            (Some(mode @ ("TRIANGLES" | "INDICES")), 4) => {
                decode_indices::<u32>(mode == "TRIANGLES", data, count).map_err(failed)?
            }
            (mode, s) => {
                return Err(err(
                    &at,
                    format!(
                        "mode {} with byteStride {s} cannot be decoded",
                        mode.unwrap_or("(none)")
                    ),
                ))
            }
        };
        out.push(Some(decoded));
    }
    Ok(out)
}

/// `count` indices of type `T` decoded by meshoptimizer's index codec
/// (`triangles`) or its sequence codec, as their bytes.
fn decode_indices<T: meshopt::IndexType + bytemuck::Pod>(
    triangles: bool,
    data: &[u8],
    count: usize,
) -> Result<Vec<u8>, meshopt::Error> {
    let v: Vec<T> = if triangles {
        meshopt::decode_index_buffer(data, count)?
    } else {
        meshopt::decode_index_sequence(data, count)?
    };
    Ok(bytemuck::cast_slice(&v).to_vec())
}

/// `count` vertices of `words` 32-bit words each, decoded by meshoptimizer.
fn decode_vertices(data: &[u8], count: usize, words: usize) -> Result<Vec<u8>, meshopt::Error> {
    /// One vertex of `K` words (the decoder wants a `Default` element).
    #[derive(Clone, Copy)]
    struct Words<const K: usize>([u32; K]);
    impl<const K: usize> Default for Words<K> {
        fn default() -> Self {
            Words([0; K])
        }
    }
    fn of<const K: usize>(data: &[u8], count: usize) -> Result<Vec<u8>, meshopt::Error> {
        let v: Vec<Words<K>> = meshopt::decode_vertex_buffer(data, count)?;
        Ok(v.iter()
            .flat_map(|w| w.0)
            .flat_map(u32::to_ne_bytes)
            .collect())
    }
    match words {
        1 => of::<1>(data, count),
        2 => of::<2>(data, count),
        3 => of::<3>(data, count),
        4 => of::<4>(data, count),
        5 => of::<5>(data, count),
        6 => of::<6>(data, count),
        7 => of::<7>(data, count),
        _ => of::<8>(data, count),
    }
}

/// Accessors may together read at most this many times the BIN chunk's bytes
/// (accessors shared by many primitives, or overlapping strides, would
/// otherwise multiply a small file into an unbounded allocation).
const READ_FACTOR: u64 = 4;

/// Reads component `k` of an element's bytes as a float.
type ReadComponent = Box<dyn Fn(&[u8], usize) -> f32>;

struct Reader<'a> {
    doc: &'a Value,
    bin: &'a [u8],
    /// Decoded meshopt views, by view index.
    decoded: Vec<Option<Vec<u8>>>,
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
        let u = |v: &Value, k: &str| v.get(k).and_then(Value::as_u64).unwrap_or(0) as usize;
        let stride = match u(view, "byteStride") {
            0 => elem,
            s => s,
        };
        let view_bytes = match self.decoded.get(view_i as usize).and_then(Option::as_deref) {
            Some(d) => d,
            None => {
                if view.get("buffer").and_then(Value::as_u64) != Some(0) {
                    return Err(err(&at, "only buffer 0 (the GLB's BIN chunk) is supported"));
                }
                let (voff, vlen) = (u(view, "byteOffset"), u(view, "byteLength"));
                self.bin
                    .get(voff..voff.saturating_add(vlen))
                    .ok_or_else(|| {
                        err(&at, format!("bufferView {view_i} runs past the BIN chunk"))
                    })?
            }
        };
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

    /// Accessor `a`'s components as floats, `N` per element (`ty`), from
    /// floats or (`KHR_mesh_quantization`) integers, normalized ones
    /// mapped to [-1, 1] or [0, 1]; and whether they were integers.
    fn components<const N: usize>(
        &self,
        a: usize,
        ty: &str,
    ) -> Result<(Vec<[f32; N]>, bool), ReadError> {
        let (data, ctype, found) = self.elements(a)?;
        if found != ty {
            return Err(err(
                format!("accessor {a}"),
                format!("expected {ty}, found {found}"),
            ));
        }
        let normalized = self
            .doc
            .get("accessors")
            .and_then(|v| v.get(a))
            .and_then(|acc| acc.get("normalized"))
            .and_then(Value::as_bool)
            .unwrap_or(false);
        let scale = |max: f32| if normalized { 1.0 / max } else { 1.0 };
        let read: ReadComponent = match ctype {
            5126 => Box::new(|b, k| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap())),
            5120 => {
                let s = scale(127.0);
                Box::new(move |b, k| {
                    (b[k] as i8 as f32 * s).max(if normalized { -1.0 } else { f32::MIN })
                })
            }
            5121 => {
                let s = scale(255.0);
                Box::new(move |b, k| b[k] as f32 * s)
            }
            5122 => {
                let s = scale(32767.0);
                Box::new(move |b, k| {
                    (i16::from_le_bytes([b[2 * k], b[2 * k + 1]]) as f32 * s).max(if normalized {
                        -1.0
                    } else {
                        f32::MIN
                    })
                })
            }
            5123 => {
                let s = scale(65535.0);
                Box::new(move |b, k| u16::from_le_bytes([b[2 * k], b[2 * k + 1]]) as f32 * s)
            }
            _ => {
                return Err(err(
                    format!("accessor {a}"),
                    format!("componentType {ctype} cannot hold {ty} attributes"),
                ))
            }
        };
        let out = data
            .iter()
            .map(|b| std::array::from_fn(|k| read(b, k)))
            .collect();
        Ok((out, ctype != 5126))
    }

    fn vec3s(&self, a: usize) -> Result<(Vec<Vec3>, bool), ReadError> {
        let (v, quantized) = self.components::<3>(a, "VEC3")?;
        Ok((v.into_iter().map(Vec3::from_array).collect(), quantized))
    }

    fn vec2s(&self, a: usize) -> Result<(Vec<Vec2>, bool), ReadError> {
        let (v, quantized) = self.components::<2>(a, "VEC2")?;
        Ok((v.into_iter().map(Vec2::from_array).collect(), quantized))
    }

    /// The first matrix of float MAT4 accessor `a` (an inverse bind matrix).
    fn first_matrix(&self, a: usize) -> Result<Mat4, ReadError> {
        let (data, ctype, ty) = self.elements(a)?;
        if ctype != 5126 || ty != "MAT4" {
            return Err(err(format!("accessor {a}"), "expected float MAT4"));
        }
        let first = data
            .iter()
            .next()
            .ok_or_else(|| err(format!("accessor {a}"), "no matrix"))?;
        let m: [f32; 16] = std::array::from_fn(|k| {
            f32::from_le_bytes(first[4 * k..4 * k + 4].try_into().unwrap())
        });
        Ok(Mat4::from_cols_array(&m))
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

    /// A GLB whose only mesh reads positions from a meshopt view of
    /// `count` elements over `bin` bytes of (garbage) data.
    fn meshopt_doc(count: usize, bin: usize) -> String {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsRequired":["EXT_meshopt_compression"],
            "buffers":[{{"byteLength":{bin}}},{{"byteLength":{len},"extensions":{{"EXT_meshopt_compression":{{"fallback":true}}}}}}],
            "bufferViews":[{{"buffer":1,"byteLength":{len},"byteStride":12,
              "extensions":{{"EXT_meshopt_compression":{{"buffer":0,"byteOffset":0,"byteLength":{bin},
              "byteStride":12,"count":{count},"mode":"ATTRIBUTES"}}}}}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3"}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}]}}"#,
            len = 12 * count,
        )
    }

    #[test]
    fn bad_meshopt_views_are_errors_not_panics_or_huge_allocations() {
        // Garbage bytes: the decoder says so.
        let e = read_glb(&glb(&meshopt_doc(100, 400), 400)).unwrap_err();
        assert!(e.to_string().contains("cannot decode"), "{e}");
        // A count that would decode to far more than the file: refused first.
        let e = read_glb(&glb(&meshopt_doc(1 << 30, 400), 400)).unwrap_err();
        assert!(e.to_string().contains("16 times the BIN chunk"), "{e}");
        // A filter, a mode or a stride it does not decode.
        let doc = meshopt_doc(10, 400).replace(
            r#""mode":"ATTRIBUTES""#,
            r#""mode":"ATTRIBUTES","filter":"OCTAHEDRAL""#,
        );
        let e = read_glb(&glb(&doc, 400)).unwrap_err();
        assert!(e.to_string().contains("filter OCTAHEDRAL"), "{e}");
        let doc =
            meshopt_doc(10, 400).replace(r#""byteStride":12,"count""#, r#""byteStride":6,"count""#);
        let e = read_glb(&glb(&doc, 400)).unwrap_err();
        assert!(e.to_string().contains("byteStride 6"), "{e}");
        // Data outside the BIN chunk.
        let e = read_glb(&glb(&meshopt_doc(10, 400), 40)).unwrap_err();
        assert!(e.to_string().contains("past the BIN chunk"), "{e}");
    }

    #[test]
    fn normalized_integers_decode_to_unit_range() {
        // Three SHORT normalized VEC2 elements: -32767, 0, 32767 and 16384.
        let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":12}],
            "bufferViews":[{"buffer":0,"byteLength":12}],
            "accessors":[{"bufferView":0,"componentType":5122,"normalized":true,"count":3,"type":"VEC2"}]}"#;
        let mut bytes = glb(json, 12);
        let bin = bytes.len() - 12;
        for (k, v) in [-32767i16, 0, 32767, 16384, -32768, 1].iter().enumerate() {
            bytes[bin + 2 * k..bin + 2 * k + 2].copy_from_slice(&v.to_le_bytes());
        }
        let (doc, bin) = chunks(&bytes).unwrap();
        let reader = Reader {
            doc: &doc,
            bin,
            decoded: Vec::new(),
            budget: std::cell::Cell::new(1 << 16),
        };
        let (v, quantized) = reader.vec2s(0).unwrap();
        assert!(quantized);
        assert_eq!(v[0], Vec2::new(-1.0, 0.0));
        assert_eq!(v[1].x, 1.0);
        assert!((v[1].y - 0.5).abs() < 1e-4);
        // -32768 clamps to -1, as glTF says.
        assert_eq!(v[2], Vec2::new(-1.0, 1.0 / 32767.0));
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
