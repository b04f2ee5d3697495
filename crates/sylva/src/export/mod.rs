//! Export: the last stage of the data flow. A [`crate::mesh::TreeMesh`] is written as
//! glTF 2.0 binary ([`glb`]: meshes `bark` and `leaves` with materials and
//! normals) or Wavefront OBJ + MTL ([`obj`]), in flat colours or textured by
//! PNG images ([`materials`]: the two surfaces' materials for every
//! writer); both formats can be read back
//! ([`read_glb`], [`read_obj`]) for `sylva check` and the tests; the bark
//! alone as binary STL for 3D printing ([`stl`], read back by [`read_stl`]).
//!
//! [`lod`] writes levels of detail and an impostor into one `.glb`.
//!
//! `glb::Glb` (crate-private) is a small GLB builder (buffer views, accessors with bounds,
//! meshes, materials, nodes) that other exporters in this module reuse;
//! [`GlbOptions`] say how its vertex data is stored ([`Compression`]:
//! floats, `KHR_mesh_quantization` integers in [`quantize`], or those
//! integers through meshoptimizer's codecs, `EXT_meshopt_compression`) and
//! how many bones an animated file's skin may have ([`rig`]: nodes merged
//! into bones, the clip re-fitted).

pub mod animated;
pub mod glb;
mod glb_read;
pub mod lod;
pub mod materials;
pub mod obj;
pub mod quantize;
pub mod rig;
pub mod stl;

pub use glb::{
    glb_bytes, glb_bytes_options, glb_bytes_with, write_glb, write_glb_options, write_glb_with,
};
pub use glb_read::{
    read_glb, read_glb_extensions, read_glb_materials, ImageInfo, MaterialInfo, DECODE_FACTOR,
};
pub use lod::{lod_glb_bytes, write_lod_glb, ImpostorLevel, ImpostorPngs};
pub use materials::{BarkPngs, TexturePngs};
pub use obj::{read_obj, write_mtl, write_mtl_with, write_obj, MtlImages};
pub use stl::{read_stl, write_stl};

use crate::mesh::Mesh;

/// How a `.glb` stores its vertex data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    /// 32-bit floats and indices, as the meshes hold them.
    #[default]
    None,
    /// `KHR_mesh_quantization`: positions as 16-bit integers under a
    /// dequantizing transform, normals and tangents as normalized bytes,
    /// textured uvs as normalized 16-bit integers under
    /// `KHR_texture_transform`, skin weights as normalized bytes, 16-bit
    /// indices where they fit.
    Quantize,
    /// [`Compression::Quantize`]'s integers, each vertex stream and index
    /// list compressed by meshoptimizer's codecs (`EXT_meshopt_compression`,
    /// required: there is no uncompressed copy in the file).
    Meshopt,
}

impl Compression {
    /// Its name, as `--compress` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Quantize => "quantize",
            Compression::Meshopt => "meshopt",
        }
    }
}

/// Bones an animated file's skin has at most unless told otherwise (Bevy
/// refuses skins over 256 joints; mobile engines take fewer).
pub const DEFAULT_MAX_JOINTS: usize = 128;

/// Options of the `.glb` writers.
///
/// ```
/// use sylva::export::{Compression, GlbOptions};
/// let o = GlbOptions::default().with_compression(Compression::Quantize).with_max_joints(0);
/// assert_eq!((o.compression, o.max_joints), (Compression::Quantize, 0));
/// assert_eq!(GlbOptions::default().max_joints, 128);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct GlbOptions {
    /// How the vertex data is stored.
    pub compression: Compression,
    /// Animated files: most bones in the skin (nodes are merged into bones
    /// beyond it, [`rig`]); 0 keeps one joint per skeleton node.
    pub max_joints: usize,
}

impl Default for GlbOptions {
    /// Plain floats, at most [`DEFAULT_MAX_JOINTS`] bones.
    fn default() -> Self {
        GlbOptions {
            compression: Compression::None,
            max_joints: DEFAULT_MAX_JOINTS,
        }
    }
}

impl GlbOptions {
    /// These options storing vertex data as `compression` says.
    pub fn with_compression(mut self, compression: Compression) -> Self {
        self.compression = compression;
        self
    }
    /// These options with at most `max_joints` bones (0: one per node).
    pub fn with_max_joints(mut self, max_joints: usize) -> Self {
        self.max_joints = max_joints;
        self
    }
}

/// A mesh read back from a file, with its name there.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedMesh {
    /// The mesh's (or OBJ object's) name.
    pub name: String,
    /// Positions, normals when the file has them, and triangles.
    pub mesh: Mesh,
}

/// Why a file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The writer failed.
    #[error("writing failed: {0}")]
    Io(#[from] std::io::Error),
    /// The output would exceed the format's size limit.
    #[error("{what} would be {size} bytes, over the format's limit of {limit}")]
    TooLarge {
        /// What is too large.
        what: &'static str,
        /// Its size.
        size: u64,
        /// The limit.
        limit: u64,
    },
}

/// Why a file could not be read back.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReadError {
    /// A GLB structure error (`at` says where: header, chunk, accessor N...).
    #[error("invalid GLB ({at}): {message}")]
    Glb {
        /// Where in the file.
        at: String,
        /// What is wrong.
        message: String,
    },
    /// A binary STL structure error (`at` says where).
    #[error("invalid binary STL ({at}): {message}")]
    Stl {
        /// Where in the file.
        at: String,
        /// What is wrong.
        message: String,
    },
    /// An OBJ line that cannot be read.
    #[error("line {line}: {message}")]
    Obj {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}
