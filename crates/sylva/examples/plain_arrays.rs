//! The meshes of a tree as plain arrays for another engine: flat `f32`
//! positions, normals and uvs and `u32` triangle indices (counter-clockwise
//! seen from outside, Y up), plus the two skinning joints and weights per
//! vertex that `sylva::sim::Pose` drives.
//!
//! `cargo run -p sylva-trees --example plain_arrays`

use sylva::mesh::Mesh;
use sylva::{MeshOptions, Tree};

/// One mesh as flat arrays, the layout vertex buffers take directly.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlainMesh {
    /// `x, y, z` per vertex.
    pub positions: Vec<f32>,
    /// `x, y, z` per vertex, unit length.
    pub normals: Vec<f32>,
    /// `u, v` per vertex.
    pub uvs: Vec<f32>,
    /// Two skeleton node ids per vertex.
    pub joints: Vec<u32>,
    /// Two weights per vertex, summing to 1.
    pub weights: Vec<f32>,
    /// Three vertex indices per triangle.
    pub indices: Vec<u32>,
}

impl From<&Mesh> for PlainMesh {
    fn from(m: &Mesh) -> PlainMesh {
        PlainMesh {
            positions: m.positions.iter().flat_map(|p| p.to_array()).collect(),
            normals: m.normals.iter().flat_map(|n| n.to_array()).collect(),
            uvs: m.uvs.iter().flat_map(|uv| uv.to_array()).collect(),
            joints: m.joints.iter().flatten().copied().collect(),
            weights: m.weights.iter().flatten().copied().collect(),
            indices: m.indices.clone(),
        }
    }
}

/// Grows the SmallTree (5 iterations) and returns its bark and its leaves as plain arrays.
pub fn plain_arrays() -> Result<(PlainMesh, PlainMesh), sylva::Error> {
    let tree = Tree::from_preset("small-tree")?.iterations(5).grow()?;
    let mesh = tree.mesh(&MeshOptions::new())?;
    Ok((PlainMesh::from(&mesh.bark), PlainMesh::from(&mesh.leaves)))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (bark, leaves) = plain_arrays()?;
    for (name, m) in [("bark", &bark), ("leaves", &leaves)] {
        println!(
            "{name}: {} vertices, {} triangles, first triangle {:?}",
            m.positions.len() / 3,
            m.indices.len() / 3,
            &m.indices[..3.min(m.indices.len())]
        );
    }
    Ok(())
}
