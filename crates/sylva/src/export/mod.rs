//! Export: the last stage of the data flow. A [`crate::mesh::TreeMesh`] is written as
//! glTF 2.0 binary ([`glb`]: meshes `bark` and `leaves` with materials and
//! normals) or Wavefront OBJ + MTL ([`obj`]), in flat colours or textured by
//! PNG images ([`materials`]: the two surfaces' materials for every
//! writer); both formats can be read back
//! ([`read_glb`], [`read_obj`]) for `sylva check` and the tests; the bark
//! alone as binary STL for 3D printing ([`stl`], read back by [`read_stl`]).
//!
//! `glb::Glb` (crate-private) is a small GLB builder (buffer views, accessors with bounds,
//! meshes, materials, nodes) that other exporters in this module reuse.

pub mod animated;
pub mod glb;
mod glb_read;
pub mod materials;
pub mod obj;
pub mod stl;

pub use glb::{glb_bytes, glb_bytes_with, write_glb, write_glb_with};
pub use glb_read::{read_glb, read_glb_materials, ImageInfo, MaterialInfo};
pub use materials::{BarkPngs, TexturePngs};
pub use obj::{read_obj, write_mtl, write_mtl_with, write_obj, MtlImages};
pub use stl::{read_stl, write_stl};

use crate::mesh::Mesh;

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
