//! glTF 2.0 binary (GLB) writing: a small builder that other exporters of
//! this module reuse (the skinned, animated export adds skins, inverse bind
//! matrices and animations through the same methods), and the static tree
//! export: meshes `bark` (material 0x8B5A2B) and `leaves` (0x3A5F0B,
//! double-sided), one node each, with positions, normals and uvs; or, given
//! PNG images, textured materials ([`super::materials`]) with the images in
//! the binary chunk.
//!
//! The builder does not copy the meshes: its binary chunk is a list of
//! `Part`s that borrow the meshes' own buffers (written as they are on a
//! little-endian machine, in one call per buffer) or produce their bytes
//! while the file is written, through a bounded buffer. So writing a mesh
//! holds nothing beyond the mesh but the JSON and [`STREAM_BUFFER`] bytes;
//! quantized vertex data ([`super::quantize`]) is produced the same way,
//! and only meshopt's encodings are held (they are made before the first
//! byte is written).
//!
//! Colours are converted from sRGB to linear, as glTF requires. Empty meshes
//! are left out (glTF forbids empty accessors).

use super::materials::{Surface, TexturePngs};
use super::quantize::{PositionQuant, UvQuant};
use super::{Compression, ExportError, GlbOptions};
use crate::color::Color;
use crate::mesh::{Mesh, TreeMesh};
use glam::{Mat4, Vec2, Vec3, Vec4};
use serde_json::{json, Map, Value};
use std::io::{self, Write};

/// glTF `bufferView.target` for vertex attributes.
pub(crate) const ARRAY_BUFFER: u32 = 34962;
/// glTF `bufferView.target` for indices.
pub(crate) const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// glTF component type `FLOAT`.
pub(crate) const FLOAT: u32 = 5126;
/// glTF component type `UNSIGNED_INT`.
pub(crate) const UNSIGNED_INT: u32 = 5125;
/// glTF component type `UNSIGNED_SHORT`.
pub(crate) const UNSIGNED_SHORT: u32 = 5123;
/// glTF sampler filter `LINEAR`.
const LINEAR: u32 = 9729;
/// glTF sampler filter `LINEAR_MIPMAP_LINEAR` (trilinear).
const LINEAR_MIPMAP_LINEAR: u32 = 9987;
/// glTF sampler wrap `REPEAT`.
const REPEAT: u32 = 10497;
/// glTF sampler wrap `CLAMP_TO_EDGE`.
const CLAMP_TO_EDGE: u32 = 33071;

/// How a texture wraps outside [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Wrap {
    /// Tiles (bark: around the tube and along it).
    Repeat,
    /// Holds the edge texel (a leaf atlas: no bleeding from the next cell).
    Clamp,
}

/// Bytes of the buffer through which produced parts (and, on a big-endian
/// machine, converted words) are written.
pub const STREAM_BUFFER: usize = 1 << 16;

/// Writes the bytes of a produced part into the writer it is given.
pub(crate) type Produce<'a> = Box<dyn Fn(&mut dyn Write) -> io::Result<()> + 'a>;

/// One piece of the binary chunk, written when the file is written.
pub(crate) enum Part<'a> {
    /// 32-bit words (floats as their bits, indices), borrowed and written
    /// little-endian.
    Words(&'a [u32]),
    /// 32-bit words the builder owns (small tables: matrices, times).
    OwnedWords(Vec<u32>),
    /// `len` bytes written by a function as the file is written.
    Produced {
        /// How many bytes it writes.
        len: usize,
        /// Writes them.
        write: Produce<'a>,
    },
    /// Bytes borrowed and written as they are (PNG images).
    Bytes(&'a [u8]),
    /// Bytes the builder owns (compressed streams).
    OwnedBytes(Vec<u8>),
    /// Zero bytes (alignment).
    Zeros(usize),
}

/// Writes `words` little-endian: as they are on a little-endian machine,
/// else converted through a bounded buffer.
pub(crate) fn write_words(w: &mut dyn Write, words: &[u32]) -> io::Result<()> {
    if cfg!(target_endian = "little") {
        w.write_all(bytemuck::cast_slice(words))
    } else {
        let mut buf = Vec::with_capacity(STREAM_BUFFER);
        for chunk in words.chunks(STREAM_BUFFER / 4) {
            buf.clear();
            buf.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
            w.write_all(&buf)?;
        }
        Ok(())
    }
}

/// Gathers small writes into writes of up to [`STREAM_BUFFER`] bytes.
pub(crate) struct Gather<'w> {
    out: &'w mut dyn Write,
    buf: Vec<u8>,
}

impl<'w> Gather<'w> {
    /// Gathers writes into `out`, about `len` bytes in all (sizes the buffer).
    pub(crate) fn new(out: &'w mut dyn Write, len: usize) -> Self {
        Gather {
            out,
            buf: Vec::with_capacity(len.min(STREAM_BUFFER)),
        }
    }
    /// Appends `bytes`.
    #[inline]
    pub(crate) fn put(&mut self, bytes: &[u8]) -> io::Result<()> {
        if self.buf.len() + bytes.len() > STREAM_BUFFER {
            self.out.write_all(&self.buf)?;
            self.buf.clear();
        }
        self.buf.extend_from_slice(bytes);
        Ok(())
    }
    /// Writes what is left.
    pub(crate) fn finish(self) -> io::Result<()> {
        self.out.write_all(&self.buf)
    }
}

impl Part<'_> {
    fn len(&self) -> usize {
        match self {
            Part::Words(w) => 4 * w.len(),
            Part::OwnedWords(w) => 4 * w.len(),
            Part::Produced { len, .. } => *len,
            Part::Bytes(b) => b.len(),
            Part::OwnedBytes(b) => b.len(),
            Part::Zeros(n) => *n,
        }
    }

    fn write(&self, w: &mut dyn Write) -> io::Result<()> {
        match self {
            Part::Words(words) => write_words(w, words),
            Part::OwnedWords(words) => write_words(w, words),
            Part::Produced { len, write } => {
                let mut counted = Counted { out: w, count: 0 };
                write(&mut counted)?;
                if counted.count != *len {
                    return Err(io::Error::other(format!(
                        "a GLB part wrote {} bytes instead of {len}",
                        counted.count
                    )));
                }
                Ok(())
            }
            Part::Bytes(b) => w.write_all(b),
            Part::OwnedBytes(b) => w.write_all(b),
            Part::Zeros(n) => w.write_all(&[0u8; 3][..*n]),
        }
    }
}

/// Counts the bytes written through it.
struct Counted<'w> {
    out: &'w mut dyn Write,
    count: usize,
}

impl Write for Counted<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.out.write(buf)?;
        self.count += n;
        Ok(n)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.out.write_all(buf)?;
        self.count += buf.len();
        Ok(())
    }
    fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// A GLB under construction: the parts of one binary buffer and the JSON
/// arrays that index into it. Methods return the index of what they add.
#[derive(Default)]
pub(crate) struct Glb<'a> {
    parts: Vec<Part<'a>>,
    bin_len: usize,
    /// How vertex data is stored ([`super::quantize`]).
    pub(crate) compression: Compression,
    /// Bytes of the meshopt fallback buffer (buffer 1, no data of its own).
    pub(crate) fallback_len: usize,
    extensions_used: Vec<&'static str>,
    extensions_required: Vec<&'static str>,
    pub(crate) buffer_views: Vec<Value>,
    pub(crate) accessors: Vec<Value>,
    meshes: Vec<Value>,
    pub(crate) materials: Vec<Value>,
    images: Vec<Value>,
    samplers: Vec<Value>,
    textures: Vec<Value>,
    nodes: Vec<Value>,
    scene_nodes: Vec<usize>,
    extra: Map<String, Value>,
    /// Each embedded PNG (its address and length) with its wrap and texture,
    /// so levels of detail that share an image share its texture.
    png_textures: Vec<(usize, usize, Wrap, usize)>,
}

impl<'a> Glb<'a> {
    /// An empty GLB.
    pub(crate) fn new() -> Self {
        Glb::default()
    }

    /// An empty GLB whose vertex data will be stored as `compression` says.
    pub(crate) fn compressed(compression: Compression) -> Self {
        Glb {
            compression,
            ..Glb::new()
        }
    }

    /// Names `extension` in `extensionsUsed` and `extensionsRequired`.
    pub(crate) fn require(&mut self, extension: &'static str) {
        if !self.extensions_required.contains(&extension) {
            self.extensions_required.push(extension);
        }
        if !self.extensions_used.contains(&extension) {
            self.extensions_used.push(extension);
        }
    }

    /// Appends `part` as a buffer view (4-byte aligned) with an optional target.
    pub(crate) fn view(&mut self, part: Part<'a>, target: Option<u32>) -> usize {
        let pad = self.bin_len.next_multiple_of(4) - self.bin_len;
        if pad > 0 {
            self.parts.push(Part::Zeros(pad));
            self.bin_len += pad;
        }
        let offset = self.bin_len;
        let len = part.len();
        self.parts.push(part);
        self.bin_len += len;
        let mut v = json!({ "buffer": 0, "byteOffset": offset, "byteLength": len });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.buffer_views.push(v);
        self.buffer_views.len() - 1
    }

    /// Adds an accessor over a whole buffer view.
    pub(crate) fn accessor(
        &mut self,
        view: usize,
        component_type: u32,
        count: usize,
        ty: &str,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        let mut a = json!({
            "bufferView": view,
            "componentType": component_type,
            "count": count,
            "type": ty,
        });
        if let Some((min, max)) = bounds {
            a["min"] = json!(min);
            a["max"] = json!(max);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// Floats, `N` per element, borrowed, as an accessor of type `ty`, with
    /// bounds if asked.
    pub(crate) fn floats<const N: usize>(
        &mut self,
        data: &'a [[f32; N]],
        ty: &str,
        target: Option<u32>,
        with_bounds: bool,
    ) -> usize {
        let bounds = with_bounds.then(|| bounds_of(data));
        let view = self.view(
            Part::Words(bytemuck::cast_slice(data.as_flattened())),
            target,
        );
        self.accessor(view, FLOAT, data.len(), ty, bounds)
    }

    /// Floats, `N` per element, owned by the builder (small tables).
    pub(crate) fn owned_floats<const N: usize>(
        &mut self,
        data: &[[f32; N]],
        ty: &str,
        with_bounds: bool,
    ) -> usize {
        let bounds = with_bounds.then(|| bounds_of(data));
        let words = data.as_flattened().iter().map(|f| f.to_bits()).collect();
        let view = self.view(Part::OwnedWords(words), None);
        self.accessor(view, FLOAT, data.len(), ty, bounds)
    }

    /// `count` elements of `ty` produced while writing, `len` bytes in all.
    pub(crate) fn produced(
        &mut self,
        component_type: u32,
        count: usize,
        ty: &str,
        len: usize,
        target: Option<u32>,
        write: Produce<'a>,
    ) -> usize {
        let view = self.view(Part::Produced { len, write }, target);
        self.accessor(view, component_type, count, ty, None)
    }

    /// `count` float elements of `ty` (`N` floats each) made one by one by
    /// `element` as the file is written, for the vertex-array target.
    pub(crate) fn produced_floats<const N: usize>(
        &mut self,
        count: usize,
        ty: &str,
        element: impl Fn(usize) -> io::Result<[f32; N]> + 'a,
    ) -> usize {
        let len = 4 * N * count;
        self.produced(
            FLOAT,
            count,
            ty,
            len,
            Some(ARRAY_BUFFER),
            Box::new(move |w| {
                let mut out = Gather::new(w, len);
                for i in 0..count {
                    out.put(bytemuck::cast_slice(&element(i)?.map(f32::to_le_bytes)))?;
                }
                out.finish()
            }),
        )
    }

    /// Vertex positions (with the bounds glTF requires) or normals.
    pub(crate) fn vec3s(&mut self, data: &'a [Vec3], with_bounds: bool) -> usize {
        let arrays: &'a [[f32; 3]] = bytemuck::cast_slice(data);
        self.floats(arrays, "VEC3", Some(ARRAY_BUFFER), with_bounds)
    }

    /// Texture coordinates.
    pub(crate) fn vec2s(&mut self, data: &'a [Vec2]) -> usize {
        let arrays: &'a [[f32; 2]] = bytemuck::cast_slice(data);
        self.floats(arrays, "VEC2", Some(ARRAY_BUFFER), false)
    }

    /// Tangents (xyz unit, w the handedness), streamed with w negated: a
    /// [`Mesh`]'s bitangent `w * normal × tangent` runs along +v, while
    /// glTF's runs along the normal texture's +Y, toward the image's top
    /// row, which is -v (glTF 2.0, 3.9.3 and `normalTexture`).
    pub(crate) fn vec4s(&mut self, data: &'a [Vec4]) -> usize {
        self.produced_floats(data.len(), "VEC4", move |i| {
            let t = data[i];
            Ok([t.x, t.y, t.z, -t.w])
        })
    }

    /// 4x4 matrices (inverse bind matrices), no target.
    pub(crate) fn mat4s(&mut self, data: &[Mat4]) -> usize {
        let a: Vec<[f32; 16]> = data.iter().map(|m| m.to_cols_array()).collect();
        self.owned_floats(&a, "MAT4", false)
    }

    /// Triangle indices (`UNSIGNED_INT`).
    pub(crate) fn indices(&mut self, data: &'a [u32]) -> usize {
        let view = self.view(Part::Words(data), Some(ELEMENT_ARRAY_BUFFER));
        self.accessor(view, UNSIGNED_INT, data.len(), "SCALAR", None)
    }

    /// A PNG image (borrowed into the binary chunk) as a texture sampled
    /// with `wrap`, linear filtering and mipmaps; returns the texture.
    /// The same bytes with the same wrap are embedded once.
    pub(crate) fn png_texture(&mut self, name: &str, png: &'a [u8], wrap: Wrap) -> usize {
        let key = (png.as_ptr() as usize, png.len(), wrap);
        if let Some(&(.., t)) = self
            .png_textures
            .iter()
            .find(|(p, n, w, _)| (*p, *n, *w) == key)
        {
            return t;
        }
        let view = self.view(Part::Bytes(png), None);
        self.images
            .push(json!({ "name": name, "bufferView": view, "mimeType": "image/png" }));
        let mode = match wrap {
            Wrap::Repeat => REPEAT,
            Wrap::Clamp => CLAMP_TO_EDGE,
        };
        let sampler = json!({
            "magFilter": LINEAR,
            "minFilter": LINEAR_MIPMAP_LINEAR,
            "wrapS": mode,
            "wrapT": mode,
        });
        let sampler = match self.samplers.iter().position(|s| *s == sampler) {
            Some(i) => i,
            None => {
                self.samplers.push(sampler);
                self.samplers.len() - 1
            }
        };
        self.textures
            .push(json!({ "sampler": sampler, "source": self.images.len() - 1 }));
        self.png_textures
            .push((key.0, key.1, wrap, self.textures.len() - 1));
        self.textures.len() - 1
    }

    /// Adds a material (any glTF material object).
    pub(crate) fn push_material(&mut self, material: Value) -> usize {
        self.materials.push(material);
        self.materials.len() - 1
    }

    /// A metallic-roughness material of an sRGB colour, rough and not metallic.
    pub(crate) fn material(&mut self, name: &str, colour: Color, double_sided: bool) -> usize {
        let [r, g, b] = colour.to_linear();
        let mut m = json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [r, g, b, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
            },
        });
        if double_sided {
            m["doubleSided"] = json!(true);
        }
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// Accessors for a mesh's positions, normals and, as `(uvs, tangents)`
    /// ask ([`Surface::attributes`]), uvs and tangents, as attributes.
    pub(crate) fn mesh_attributes(
        &mut self,
        m: &'a Mesh,
        (uvs, tangents): (bool, bool),
    ) -> Map<String, Value> {
        let mut attrs = Map::new();
        attrs.insert("POSITION".into(), json!(self.vec3s(&m.positions, true)));
        if m.normals.len() == m.positions.len() {
            attrs.insert("NORMAL".into(), json!(self.vec3s(&m.normals, false)));
        }
        if uvs && m.uvs.len() == m.positions.len() {
            attrs.insert("TEXCOORD_0".into(), json!(self.vec2s(&m.uvs)));
        }
        if tangents && m.tangents.len() == m.positions.len() {
            attrs.insert("TANGENT".into(), json!(self.vec4s(&m.tangents)));
        }
        attrs
    }

    /// A mesh of one triangle primitive.
    pub(crate) fn mesh(
        &mut self,
        name: &str,
        attributes: Map<String, Value>,
        indices: usize,
        material: usize,
    ) -> usize {
        self.mesh_of(name, vec![primitive(attributes, indices, material)])
    }

    /// A mesh of several primitives ([`primitive`]).
    pub(crate) fn mesh_of(&mut self, name: &str, primitives: Vec<Value>) -> usize {
        self.meshes
            .push(json!({ "name": name, "primitives": primitives }));
        self.meshes.len() - 1
    }

    /// Adds a node (any glTF node object).
    pub(crate) fn node(&mut self, node: Value) -> usize {
        self.nodes.push(node);
        self.nodes.len() - 1
    }

    /// Makes `node` a root of the scene.
    pub(crate) fn root(&mut self, node: usize) {
        self.scene_nodes.push(node);
    }

    /// Sets another top-level array or object (`skins`, `animations`...).
    pub(crate) fn set(&mut self, key: &str, value: Value) {
        self.extra.insert(key.to_string(), value);
    }

    /// The finished GLB file in memory (small files and tests).
    pub(crate) fn finish(self) -> Result<Vec<u8>, ExportError> {
        let (head, parts, bin_len) = self.into_parts()?;
        let mut out = Vec::with_capacity(head.len() + bin_len.next_multiple_of(4));
        write_parts(&mut out, &head, &parts, bin_len)?;
        Ok(out)
    }

    /// Writes the finished GLB file to `w`, the parts straight from where
    /// they are. Every check is made before the first byte is written.
    pub(crate) fn write_to(self, w: &mut dyn Write) -> Result<(), ExportError> {
        let (head, parts, bin_len) = self.into_parts()?;
        write_parts(w, &head, &parts, bin_len)?;
        Ok(())
    }

    /// The file up to the BIN chunk's data (header, JSON chunk, BIN chunk
    /// header), the parts of that data and its length before padding.
    fn into_parts(self) -> Result<(Vec<u8>, Vec<Part<'a>>, usize), ExportError> {
        let bin_len = self.bin_len.next_multiple_of(4);
        let mut doc = json!({
            "asset": { "version": "2.0", "generator": concat!("sylva ", env!("CARGO_PKG_VERSION")) },
            "scene": 0,
            "scenes": [{}],
        });
        if !self.scene_nodes.is_empty() {
            doc["scenes"][0]["nodes"] = json!(self.scene_nodes);
        }
        let put = |doc: &mut Value, key: &str, v: Vec<Value>| {
            if !v.is_empty() {
                doc[key] = Value::Array(v);
            }
        };
        put(&mut doc, "nodes", self.nodes);
        put(&mut doc, "meshes", self.meshes);
        put(&mut doc, "materials", self.materials);
        put(&mut doc, "textures", self.textures);
        put(&mut doc, "images", self.images);
        put(&mut doc, "samplers", self.samplers);
        put(&mut doc, "accessors", self.accessors);
        put(&mut doc, "bufferViews", self.buffer_views);
        if bin_len > 0 || self.fallback_len > 0 {
            let mut buffers = vec![json!({ "byteLength": bin_len })];
            if self.fallback_len > 0 {
                buffers.push(json!({
                    "byteLength": self.fallback_len,
                    "extensions": { "EXT_meshopt_compression": { "fallback": true } },
                }));
            }
            doc["buffers"] = json!(buffers);
        }
        if !self.extensions_used.is_empty() {
            doc["extensionsUsed"] = json!(self.extensions_used);
            doc["extensionsRequired"] = json!(self.extensions_required);
        }
        for (k, v) in self.extra {
            doc[k] = v;
        }
        let mut text = serde_json::to_vec(&doc).expect("JSON of plain values");
        while !text.len().is_multiple_of(4) {
            text.push(b' ');
        }
        let bin_chunk = if bin_len == 0 { 0 } else { 8 + bin_len };
        let total = 12 + 8 + text.len() as u64 + bin_chunk as u64;
        if total > u32::MAX as u64 {
            return Err(ExportError::TooLarge {
                what: "the GLB file",
                size: total,
                limit: u32::MAX as u64,
            });
        }
        let mut head = Vec::with_capacity(28 + text.len());
        head.extend_from_slice(b"glTF");
        head.extend_from_slice(&2u32.to_le_bytes());
        head.extend_from_slice(&(total as u32).to_le_bytes());
        head.extend_from_slice(&(text.len() as u32).to_le_bytes());
        head.extend_from_slice(b"JSON");
        head.extend_from_slice(&text);
        if bin_len > 0 {
            head.extend_from_slice(&(bin_len as u32).to_le_bytes());
            head.extend_from_slice(b"BIN\0");
        }
        let mut parts = self.parts;
        let pad = bin_len - self.bin_len;
        if pad > 0 {
            parts.push(Part::Zeros(pad));
        }
        Ok((head, parts, bin_len))
    }
}

/// Writes the head, then every part (`bin_len` bytes in all).
fn write_parts(w: &mut dyn Write, head: &[u8], parts: &[Part], bin_len: usize) -> io::Result<()> {
    debug_assert_eq!(parts.iter().map(Part::len).sum::<usize>(), bin_len);
    w.write_all(head)?;
    for p in parts {
        p.write(w)?;
    }
    Ok(())
}

/// Per-component minimum and maximum of `data`.
fn bounds_of<const N: usize>(data: &[[f32; N]]) -> (Vec<f32>, Vec<f32>) {
    let mut lo = [f32::INFINITY; N];
    let mut hi = [f32::NEG_INFINITY; N];
    for e in data {
        for k in 0..N {
            lo[k] = lo[k].min(e[k]);
            hi[k] = hi[k].max(e[k]);
        }
    }
    (lo.to_vec(), hi.to_vec())
}

/// A triangle primitive of `attributes` and `indices` in `material`.
pub(crate) fn primitive(attributes: Map<String, Value>, indices: usize, material: usize) -> Value {
    json!({
        "attributes": attributes,
        "indices": indices,
        "material": material,
        "mode": 4,
    })
}

/// The static tree as a GLB file: meshes `bark` and `leaves` (each left
/// out when empty), one node each, with their flat-coloured materials.
pub fn glb_bytes(tree: &TreeMesh) -> Result<Vec<u8>, ExportError> {
    static_glb(tree, None, &GlbOptions::default())?.finish()
}

/// [`glb_bytes`] with the materials textured by `pngs` when given (flat
/// colours for a surface they leave out).
pub fn glb_bytes_with(tree: &TreeMesh, pngs: Option<&TexturePngs>) -> Result<Vec<u8>, ExportError> {
    static_glb(tree, pngs, &GlbOptions::default())?.finish()
}

/// [`glb_bytes_with`] with the vertex data stored as `opts` say.
pub fn glb_bytes_options(
    tree: &TreeMesh,
    pngs: Option<&TexturePngs>,
    opts: &GlbOptions,
) -> Result<Vec<u8>, ExportError> {
    static_glb(tree, pngs, opts)?.finish()
}

/// The quantization of a tree's positions (both meshes under one
/// transform, as one skin needs) when `g` quantizes.
pub(crate) fn position_quant(g: &Glb, tree: &TreeMesh) -> Option<PositionQuant> {
    (g.compression != Compression::None).then(|| PositionQuant::of(&[&tree.bark, &tree.leaves]))
}

impl<'a> Glb<'a> {
    /// The attributes and indices of `surface`'s mesh under `material`,
    /// quantized under `pq` when given; returns (attributes, indices).
    pub(crate) fn surface_geometry(
        &mut self,
        surface: Surface,
        mesh: &'a Mesh,
        pngs: Option<&TexturePngs>,
        material: usize,
        pq: Option<PositionQuant>,
    ) -> Result<(Map<String, Value>, usize), ExportError> {
        let wanted = surface.attributes(pngs);
        Ok(match pq {
            None => (
                self.mesh_attributes(mesh, wanted),
                self.indices(&mesh.indices),
            ),
            Some(pq) => {
                // Quantized uvs need a texture to carry their transform.
                let uq = (surface.is_textured(pngs)
                    && wanted.0
                    && mesh.uvs.len() == mesh.vertex_count())
                .then(|| UvQuant::of(&mesh.uvs));
                let attributes = self.quantized_attributes(mesh, wanted, pq, uq)?;
                if let Some(uq) = uq {
                    self.transform_textures(material, uq);
                }
                (attributes, self.quantized_indices(mesh)?)
            }
        })
    }
}

fn static_glb<'a>(
    tree: &'a TreeMesh,
    pngs: Option<&'a TexturePngs>,
    opts: &GlbOptions,
) -> Result<Glb<'a>, ExportError> {
    let mut g = Glb::compressed(opts.compression);
    let pq = position_quant(&g, tree);
    for surface in Surface::ALL {
        let mesh = surface.mesh(tree);
        if mesh.positions.is_empty() || mesh.indices.is_empty() {
            continue;
        }
        let name = surface.name();
        let material = g.surface_material(surface, pngs);
        let (attributes, indices) = g.surface_geometry(surface, mesh, pngs, material, pq)?;
        let m = g.mesh(name, attributes, indices, material);
        let mut node = json!({ "name": name, "mesh": m });
        if let Some(pq) = pq {
            // The integers' dequantization (KHR_mesh_quantization).
            node["translation"] = json!(pq.offset.to_array());
            node["scale"] = json!([pq.scale, pq.scale, pq.scale]);
        }
        let n = g.node(node);
        g.root(n);
    }
    Ok(g)
}

/// Writes the static tree as GLB to `w`, streaming from the meshes' own
/// buffers (nothing of the size of the meshes is allocated).
pub fn write_glb(tree: &TreeMesh, w: &mut dyn Write) -> Result<(), ExportError> {
    write_glb_with(tree, None, w)
}

/// [`write_glb`] with the materials textured by `pngs` when given.
pub fn write_glb_with(
    tree: &TreeMesh,
    pngs: Option<&TexturePngs>,
    w: &mut dyn Write,
) -> Result<(), ExportError> {
    static_glb(tree, pngs, &GlbOptions::default())?.write_to(w)
}

/// [`write_glb_with`] with the vertex data stored as `opts` say (plain
/// floats stream from the meshes' buffers; quantized integers are made in
/// bounded chunks as the file is written; meshopt streams are compressed
/// before the first byte is written).
pub fn write_glb_options(
    tree: &TreeMesh,
    pngs: Option<&TexturePngs>,
    opts: &GlbOptions,
    w: &mut dyn Write,
) -> Result<(), ExportError> {
    static_glb(tree, pngs, opts)?.write_to(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color;

    #[test]
    fn colours_are_linear() {
        let [r, g, b] = color::BARK.to_linear();
        assert!((r - 0.258183).abs() < 1e-5, "{r}");
        assert!((g - 0.102242).abs() < 1e-5, "{g}");
        assert!((b - 0.024158).abs() < 1e-5, "{b}");
    }

    #[test]
    fn an_empty_tree_is_a_valid_empty_scene() {
        let bytes = glb_bytes(&TreeMesh::default()).unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        assert_eq!(bytes.len() % 4, 0);
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
            bytes.len()
        );
        assert!(crate::export::read_glb(&bytes).unwrap().is_empty());
    }

    #[test]
    fn words_are_little_endian_and_parts_are_padded() {
        let mut out = Vec::new();
        write_words(&mut out, &[1, 0x0403_0201]).unwrap();
        assert_eq!(out, [1, 0, 0, 0, 1, 2, 3, 4]);
        let mut g = Glb::new();
        let v = g.view(
            Part::Produced {
                len: 3,
                write: Box::new(|w| w.write_all(b"abc")),
            },
            None,
        );
        let words = [7u32];
        let v2 = g.view(Part::Words(&words), None);
        assert_eq!((v, v2), (0, 1));
        assert_eq!(g.buffer_views[1]["byteOffset"], 4);
        let bytes = g.finish().unwrap();
        let bin = &bytes[bytes.len() - 8..];
        assert_eq!(bin, [b'a', b'b', b'c', 0, 7, 0, 0, 0]);
    }

    #[test]
    fn tangents_leave_with_gltf_handedness() {
        // A mesh's w = +1 puts the bitangent along +v; glTF wants it toward
        // the texture's top (-v), so the file says -1, xyz kept.
        let t = [
            Vec4::new(1.0, 0.0, 0.0, 1.0),
            Vec4::new(0.0, 0.0, 1.0, -1.0),
        ];
        let mut g = Glb::new();
        assert_eq!(g.vec4s(&t), 0);
        let bytes = g.finish().unwrap();
        let bin: Vec<f32> = bytes[bytes.len() - 32..]
            .chunks(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(bin, [1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 1.0]);
    }

    #[test]
    fn a_part_that_writes_the_wrong_length_is_an_error() {
        let mut g = Glb::new();
        g.view(
            Part::Produced {
                len: 8,
                write: Box::new(|w| w.write_all(b"abc")),
            },
            None,
        );
        let e = g.finish().unwrap_err().to_string();
        assert!(e.contains("wrote 3 bytes instead of 8"), "{e}");
    }
}
