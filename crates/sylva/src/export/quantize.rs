//! Smaller vertex data for [`super::Compression::Quantize`] and
//! [`super::Compression::Meshopt`]: the `KHR_mesh_quantization` encodings
//! (positions as 16-bit integers under one dequantizing transform, unit
//! vectors as normalized bytes, uvs as normalized 16-bit integers under a
//! `KHR_texture_transform`, weights as normalized bytes summing exactly to
//! 255) and the builder's streams that write them: produced in fixed-size
//! chunks while the file is written, or, for meshopt, encoded by
//! meshoptimizer's vertex and index codecs into the binary chunk with the
//! uncompressed views in a fallback buffer that holds no data
//! (`EXT_meshopt_compression`).

use super::glb::{Glb, Part, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, STREAM_BUFFER};
use super::{Compression, ExportError};
use crate::mesh::Mesh;
use glam::{Mat4, Vec2, Vec3};
use serde_json::{json, Map, Value};

/// glTF component type `BYTE`.
pub(crate) const BYTE: u32 = 5120;
/// glTF component type `UNSIGNED_BYTE`.
pub(crate) const UNSIGNED_BYTE: u32 = 5121;
/// glTF component type `SHORT`.
pub(crate) const SHORT: u32 = 5122;

/// `x` rounded half away from zero, as an integer (a float-to-integer
/// conversion, not a libm call: x86-64's baseline has no rounding
/// instruction); saturates at the `i32` range, NaN gives 0.
#[inline]
fn round_i32(x: f32) -> i32 {
    (x + 0.5f32.copysign(x)) as i32
}

/// The largest magnitude of a quantized position component.
pub const POSITION_RANGE: f32 = 32767.0;

/// Positions as 16-bit integers `q`, the point being `offset + scale * q`
/// (one uniform scale, so normals need no correction).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionQuant {
    /// The centre of the bounds.
    pub offset: Vec3,
    /// Model units per integer step.
    pub scale: f32,
}

impl PositionQuant {
    /// The quantization that covers every position of `meshes`.
    pub fn of(meshes: &[&Mesh]) -> PositionQuant {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in meshes.iter().flat_map(|m| &m.positions) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return PositionQuant {
                offset: Vec3::ZERO,
                scale: 1.0,
            };
        }
        let offset = (lo + hi) * 0.5;
        let half = (hi - lo).max_element() * 0.5;
        let scale = if half > 0.0 {
            half / POSITION_RANGE
        } else {
            1.0
        };
        PositionQuant { offset, scale }
    }

    /// The integers of `p`.
    pub fn encode(&self, p: Vec3) -> [i16; 3] {
        let q = (p - self.offset) / self.scale;
        q.to_array()
            .map(|c| round_i32(c).clamp(-(POSITION_RANGE as i32), POSITION_RANGE as i32) as i16)
    }

    /// The point the integers `q` stand for.
    pub fn decode(&self, q: [i16; 3]) -> Vec3 {
        self.offset + self.scale * Vec3::from_array(q.map(f32::from))
    }

    /// The transform from integers to model units.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_translation(self.offset) * Mat4::from_scale(Vec3::splat(self.scale))
    }
}

/// A unit-range value as a normalized signed byte.
pub fn snorm8(x: f32) -> i8 {
    round_i32(x.clamp(-1.0, 1.0) * 127.0) as i8
}

/// Four weights summing to 1 as normalized bytes summing exactly to 255
/// (the rounding's excess or lack taken from or given to the heaviest).
pub fn weights8x4(w: [f32; 4]) -> [u8; 4] {
    let mut q = w.map(|x| (x * 255.0).round().clamp(0.0, 255.0) as i32);
    let heaviest = (0..4)
        .max_by_key(|&i| (q[i], std::cmp::Reverse(i)))
        .unwrap_or(0);
    q[heaviest] += 255 - q.iter().sum::<i32>();
    q.map(|x| x.clamp(0, 255) as u8)
}

/// A unit-range quaternion component as a normalized signed short.
pub fn snorm16(x: f32) -> i16 {
    round_i32(x.clamp(-1.0, 1.0) * 32767.0) as i16
}

/// Two weights summing to 1 as normalized bytes summing exactly to 255.
pub fn weights8([w0, w1]: [f32; 2]) -> [u8; 2] {
    let a = (w0 / (w0 + w1) * 255.0).round().clamp(0.0, 255.0) as u8;
    [a, 255 - a]
}

/// Uvs as normalized 16-bit integers `q`, the uv being
/// `offset + scale * q / 65535` (a `KHR_texture_transform`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvQuant {
    /// The smallest uv.
    pub offset: Vec2,
    /// The uvs' extent.
    pub scale: Vec2,
}

impl UvQuant {
    /// The quantization that covers `uvs`.
    pub fn of(uvs: &[Vec2]) -> UvQuant {
        let mut lo = Vec2::splat(f32::INFINITY);
        let mut hi = Vec2::splat(f32::NEG_INFINITY);
        for uv in uvs {
            lo = lo.min(*uv);
            hi = hi.max(*uv);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return UvQuant {
                offset: Vec2::ZERO,
                scale: Vec2::ONE,
            };
        }
        let extent = hi - lo;
        let scale = Vec2::new(
            if extent.x > 0.0 { extent.x } else { 1.0 },
            if extent.y > 0.0 { extent.y } else { 1.0 },
        );
        UvQuant { offset: lo, scale }
    }

    /// The integers of `uv`.
    pub fn encode(&self, uv: Vec2) -> [u16; 2] {
        let q = (uv - self.offset) / self.scale * 65535.0;
        q.to_array().map(|c| round_i32(c).clamp(0, 65535) as u16)
    }

    /// The `KHR_texture_transform` that turns the integers back into uvs.
    pub(crate) fn transform(&self) -> Value {
        json!({ "offset": self.offset.to_array(), "scale": self.scale.to_array() })
    }
}

/// Most bytes one vertex takes quantized (position 8, normal, uv, tangent
/// and weights 4 each, joints 8).
pub const QUANTIZED_VERTEX_BYTES: u64 = 32;

/// Bytes that laying out `tree` under [`Compression::Meshopt`] holds at
/// most beyond the meshes: every stream's encoding (each within its
/// uncompressed size and meshoptimizer's margin, counted as twice that)
/// and the one stream being encoded.
pub fn meshopt_bytes(tree: &crate::mesh::TreeMesh) -> u64 {
    let raw: u64 = [&tree.bark, &tree.leaves]
        .iter()
        .map(|m| m.vertex_count() as u64 * QUANTIZED_VERTEX_BYTES + 4 * m.indices.len() as u64)
        .sum();
    raw.saturating_mul(3).saturating_add(1 << 20)
}

/// Writes the elements of a stream from index `start` on into the bytes
/// it is given (a whole number of elements).
pub(crate) type Fill<'a> = Box<dyn Fn(usize, &mut [u8]) + Send + Sync + 'a>;

/// A [`Fill`] of elements of `S` bytes, each written by `element(i, bytes)`
/// (one dynamic call per chunk, the loop over its elements inlined).
pub(crate) fn per_element<'a, const S: usize>(
    element: impl Fn(usize, &mut [u8; S]) + Send + Sync + 'a,
) -> Fill<'a> {
    Box::new(move |start, bytes| {
        let (elements, rest) = bytes.as_chunks_mut::<S>();
        debug_assert!(rest.is_empty());
        for (k, e) in elements.iter_mut().enumerate() {
            element(start + k, e);
        }
    })
}

/// A [`Fill`] of one element of `S` bytes per item of `data`, written by
/// `element(item, bytes)` (the two walked together, without indexing).
pub(crate) fn per_item<'a, T: Sync, const S: usize>(
    data: &'a [T],
    element: impl Fn(&T, &mut [u8; S]) + Send + Sync + 'a,
) -> Fill<'a> {
    Box::new(move |start, bytes| {
        let (elements, rest) = bytes.as_chunks_mut::<S>();
        debug_assert!(rest.is_empty());
        for (x, e) in data[start..].iter().zip(elements) {
            element(x, e);
        }
    })
}

/// One vertex attribute or index list of a quantized mesh.
pub(crate) struct Stream<'a> {
    /// Elements.
    pub count: usize,
    /// Bytes per element (a multiple of 4 for attributes).
    pub stride: usize,
    /// glTF component type.
    pub component_type: u32,
    /// glTF accessor type.
    pub ty: &'static str,
    /// Whether the integers are normalized.
    pub normalized: bool,
    /// Bounds (`POSITION` requires them).
    pub bounds: Option<(Value, Value)>,
    /// Indices (else a vertex attribute).
    pub indices: bool,
    /// Makes the elements.
    pub fill: Fill<'a>,
}

/// Bytes of `count` elements of `stride` bytes made by `fill`.
fn filled(count: usize, stride: usize, fill: &Fill) -> Vec<u8> {
    let mut bytes = vec![0u8; count * stride];
    fill(0, &mut bytes);
    bytes
}

/// meshoptimizer's vertex codec (format version 0, the one
/// `EXT_meshopt_compression` names) over elements of `N` bytes.
fn encode_vertices<const N: usize>(bytes: &[u8]) -> Result<Vec<u8>, ExportError> {
    let (elements, rest) = bytes.as_chunks::<N>();
    debug_assert!(rest.is_empty());
    meshopt::encode_vertex_buffer_level(elements, 2, Some(0))
        .map_err(|e| ExportError::Io(std::io::Error::other(format!("meshopt: {e}"))))
}

impl<'a> Glb<'a> {
    /// Adds `s` as an accessor, its view produced while the file is
    /// written (quantize) or compressed now (meshopt); returns the accessor.
    pub(crate) fn stream(&mut self, s: Stream<'a>) -> Result<usize, ExportError> {
        let len = s.count * s.stride;
        let target = if s.indices {
            ELEMENT_ARRAY_BUFFER
        } else {
            ARRAY_BUFFER
        };
        let view = if self.compression == Compression::Meshopt {
            let bytes = filled(s.count, s.stride, &s.fill);
            let (encoded, mode) = if s.indices {
                let indices: Vec<u32> = match s.stride {
                    2 => bytemuck::cast_slice::<u8, u16>(&bytes)
                        .iter()
                        .map(|&i| i as u32)
                        .collect(),
                    _ => bytemuck::cast_slice::<u8, u32>(&bytes).to_vec(),
                };
                let vertices = indices.iter().max().map_or(0, |&m| m as usize + 1);
                let e = meshopt::encode_index_buffer(&indices, vertices)
                    .map_err(|e| ExportError::Io(std::io::Error::other(format!("meshopt: {e}"))))?;
                (e, "TRIANGLES")
            } else {
                let e = match s.stride {
                    4 => encode_vertices::<4>(&bytes)?,
                    8 => encode_vertices::<8>(&bytes)?,
                    12 => encode_vertices::<12>(&bytes)?,
                    16 => encode_vertices::<16>(&bytes)?,
                    n => {
                        return Err(ExportError::Io(std::io::Error::other(format!(
                            "meshopt: no vertex stream of {n} bytes"
                        ))))
                    }
                };
                (e, "ATTRIBUTES")
            };
            self.meshopt_view(encoded, len, s.stride, s.count, mode, target, s.indices)
        } else {
            let (count, stride) = (s.count, s.stride);
            let fill = s.fill;
            let part = Part::Produced {
                len,
                write: Box::new(move |w| {
                    // Whole elements per chunk of about STREAM_BUFFER bytes.
                    let per = (STREAM_BUFFER / stride).max(1);
                    let mut buf = vec![0u8; per * stride];
                    let mut i = 0;
                    while i < count {
                        let n = per.min(count - i);
                        fill(i, &mut buf[..n * stride]);
                        w.write_all(&buf[..n * stride])?;
                        i += n;
                    }
                    Ok(())
                }),
            };
            let v = self.view(part, Some(target));
            if !s.indices {
                self.buffer_views[v]["byteStride"] = json!(stride);
            }
            v
        };
        let mut a = json!({
            "bufferView": view,
            "componentType": s.component_type,
            "count": s.count,
            "type": s.ty,
        });
        if s.normalized {
            a["normalized"] = json!(true);
        }
        if let Some((min, max)) = s.bounds {
            a["min"] = min;
            a["max"] = max;
        }
        self.accessors.push(a);
        Ok(self.accessors.len() - 1)
    }

    /// A view of `len` uncompressed bytes in the fallback buffer whose data
    /// is `encoded` in the binary chunk (`EXT_meshopt_compression`).
    #[allow(clippy::too_many_arguments)]
    fn meshopt_view(
        &mut self,
        encoded: Vec<u8>,
        len: usize,
        stride: usize,
        count: usize,
        mode: &str,
        target: u32,
        indices: bool,
    ) -> usize {
        self.require("EXT_meshopt_compression");
        let compressed = self.view(Part::OwnedBytes(encoded), None);
        let c = self.buffer_views.pop().expect("the view just added");
        debug_assert_eq!(compressed, self.buffer_views.len());
        let offset = self.fallback_len.next_multiple_of(4);
        self.fallback_len = offset + len;
        let mut v = json!({
            "buffer": 1,
            "byteOffset": offset,
            "byteLength": len,
            "target": target,
            "extensions": { "EXT_meshopt_compression": {
                "buffer": 0,
                "byteOffset": c["byteOffset"],
                "byteLength": c["byteLength"],
                "byteStride": stride,
                "count": count,
                "mode": mode,
            } },
        });
        if !indices {
            v["byteStride"] = json!(stride);
        }
        self.buffer_views.push(v);
        self.buffer_views.len() - 1
    }

    /// Quantized accessors for a mesh's positions (under `pq`), normals
    /// and, as `(uvs, tangents)` ask, uvs (under `uq`) and tangents.
    pub(crate) fn quantized_attributes(
        &mut self,
        m: &'a Mesh,
        (uvs, tangents): (bool, bool),
        pq: PositionQuant,
        uq: Option<UvQuant>,
    ) -> Result<Map<String, Value>, ExportError> {
        self.require("KHR_mesh_quantization");
        let n = m.vertex_count();
        // Encoding is monotonic in each component: the bounds' integers
        // bound the integers.
        let (min, max) = m.bounds();
        let (lo, hi) = (pq.encode(min), pq.encode(max));
        let mut attrs = Map::new();
        let position = self.stream(Stream {
            count: n,
            stride: 8,
            component_type: SHORT,
            ty: "VEC3",
            normalized: false,
            bounds: Some((json!(lo), json!(hi))),
            indices: false,
            fill: per_item(&m.positions, move |p, e: &mut [u8; 8]| {
                e[..6].copy_from_slice(bytemuck::cast_slice(&pq.encode(*p)));
            }),
        })?;
        attrs.insert("POSITION".into(), json!(position));
        if m.normals.len() == n {
            let normal = self.stream(Stream {
                count: n,
                stride: 4,
                component_type: BYTE,
                ty: "VEC3",
                normalized: true,
                bounds: None,
                indices: false,
                fill: per_item(&m.normals, |v, e: &mut [u8; 4]| {
                    e[..3]
                        .copy_from_slice(&[snorm8(v.x), snorm8(v.y), snorm8(v.z)].map(|c| c as u8));
                }),
            })?;
            attrs.insert("NORMAL".into(), json!(normal));
        }
        if let (true, Some(uq)) = (uvs && m.uvs.len() == n, uq) {
            let uv = self.stream(Stream {
                count: n,
                stride: 4,
                component_type: super::glb::UNSIGNED_SHORT,
                ty: "VEC2",
                normalized: true,
                bounds: None,
                indices: false,
                fill: per_item(&m.uvs, move |uv, e: &mut [u8; 4]| {
                    e.copy_from_slice(bytemuck::cast_slice(&uq.encode(*uv)));
                }),
            })?;
            attrs.insert("TEXCOORD_0".into(), json!(uv));
        } else if uvs && m.uvs.len() == n {
            // No texture reads them: kept exact.
            attrs.insert("TEXCOORD_0".into(), json!(self.vec2s(&m.uvs)));
        }
        if tangents && m.tangents.len() == n {
            let tangent = self.stream(Stream {
                count: n,
                stride: 4,
                component_type: BYTE,
                ty: "VEC4",
                normalized: true,
                bounds: None,
                indices: false,
                // glTF's handedness: w negated (see `Glb::vec4s`).
                fill: per_item(&m.tangents, |t, e: &mut [u8; 4]| {
                    e.copy_from_slice(
                        &[snorm8(t.x), snorm8(t.y), snorm8(t.z), snorm8(-t.w)].map(|c| c as u8),
                    );
                }),
            })?;
            attrs.insert("TANGENT".into(), json!(tangent));
        }
        Ok(attrs)
    }

    /// Triangle indices as 16-bit integers where every index fits below
    /// the primitive-restart value, else 32-bit.
    pub(crate) fn quantized_indices(&mut self, m: &'a Mesh) -> Result<usize, ExportError> {
        let short = m.vertex_count() < u16::MAX as usize;
        let (stride, component_type) = if short {
            (2, super::glb::UNSIGNED_SHORT)
        } else {
            (4, super::glb::UNSIGNED_INT)
        };
        self.stream(Stream {
            count: m.indices.len(),
            stride,
            component_type,
            ty: "SCALAR",
            normalized: false,
            bounds: None,
            indices: true,
            fill: if short {
                per_item(&m.indices, |i, e: &mut [u8; 2]| {
                    *e = (*i as u16).to_le_bytes()
                })
            } else {
                per_item(&m.indices, |i, e: &mut [u8; 4]| *e = i.to_le_bytes())
            },
        })
    }

    /// Adds `KHR_texture_transform` (the uvs' dequantization `uq`) to every
    /// texture of material `material`.
    pub(crate) fn transform_textures(&mut self, material: usize, uq: UvQuant) {
        let mut any = false;
        let m = &mut self.materials[material];
        if let Some(t) = m.get_mut("normalTexture") {
            t["extensions"] = json!({ "KHR_texture_transform": uq.transform() });
            any = true;
        }
        if let Some(t) = m
            .get_mut("pbrMetallicRoughness")
            .and_then(|p| p.get_mut("baseColorTexture"))
        {
            t["extensions"] = json!({ "KHR_texture_transform": uq.transform() });
            any = true;
        }
        if any {
            self.require("KHR_texture_transform");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_round_trip_within_half_a_step() {
        let m = Mesh {
            positions: vec![
                Vec3::new(-1.0, 0.0, 2.0),
                Vec3::new(3.0, 10.0, -2.0),
                Vec3::new(0.123, 4.567, 0.89),
            ],
            ..Mesh::default()
        };
        let pq = PositionQuant::of(&[&m]);
        assert!((pq.scale - 5.0 / POSITION_RANGE).abs() < 1e-9);
        for p in &m.positions {
            let back = pq.decode(pq.encode(*p));
            assert!(
                (back - *p).abs().max_element() <= pq.scale * 0.5 + 1e-6,
                "{p} {back}"
            );
            let via = pq
                .matrix()
                .transform_point3(Vec3::from_array(pq.encode(*p).map(f32::from)));
            assert!((via - back).length() < 1e-5);
        }
        // The extremes land on the range's ends.
        assert_eq!(pq.encode(Vec3::new(1.0, 10.0, 0.0))[1], 32767);
        assert_eq!(pq.encode(Vec3::new(1.0, 0.0, 0.0))[1], -32767);
    }

    #[test]
    fn weights_sum_to_255_and_unit_values_to_127() {
        for w in [[1.0, 0.0], [0.5, 0.5], [0.3, 0.7], [0.001, 0.999]] {
            let [a, b] = weights8(w);
            assert_eq!(a as u32 + b as u32, 255);
            assert!((a as f32 / 255.0 - w[0]).abs() <= 0.5 / 255.0 + 1e-6);
        }
        assert_eq!((snorm8(1.0), snorm8(-1.0), snorm8(0.0)), (127, -127, 0));
        assert_eq!(snorm16(-1.0), -32767);
    }

    #[test]
    fn uvs_round_trip_through_the_texture_transform() {
        let uvs = [
            Vec2::new(0.0, -2.0),
            Vec2::new(1.0, 30.0),
            Vec2::new(0.25, 7.3),
        ];
        let uq = UvQuant::of(&uvs);
        for uv in uvs {
            let q = uq.encode(uv);
            let back = uq.offset + uq.scale * Vec2::new(q[0] as f32, q[1] as f32) / 65535.0;
            assert!((back - uv).abs().max_element() <= uq.scale.max_element() / 65535.0);
        }
    }
}
