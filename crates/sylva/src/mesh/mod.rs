//! Meshes: the type shared by every model, exporter and the renderer.
//!
//! Indexed triangles (u32), counter-clockwise seen from outside. Each vertex
//! carries a position, a normal, a uv, and the skeleton nodes it follows with
//! their weights (linear blend: `p' = Σ w_k (R_k p + t_k)` over the node
//! transforms of a [`crate::sim::Pose`]), so one mesh serves CPU deformation,
//! GPU skinning and glTF skins.

use glam::{Vec2, Vec3};

/// An indexed triangle mesh with skinning data.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, outward.
    pub normals: Vec<Vec3>,
    /// Texture coordinates (u around a tube, v along it; leaves: their own square).
    pub uvs: Vec<Vec2>,
    /// The two skeleton nodes each vertex follows.
    pub joints: Vec<[u32; 2]>,
    /// Their weights, summing to 1.
    pub weights: Vec<[f32; 2]>,
    /// Triangles, three indices each, counter-clockwise seen from outside.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
    /// The triangles as index triples.
    pub fn triangles(&self) -> impl Iterator<Item = [u32; 3]> + '_ {
        self.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]])
    }
    /// Appends a vertex and returns its index.
    #[inline]
    pub fn push_vertex(
        &mut self,
        p: Vec3,
        n: Vec3,
        uv: Vec2,
        joints: [u32; 2],
        weights: [f32; 2],
    ) -> u32 {
        let i = self.positions.len() as u32;
        self.positions.push(p);
        self.normals.push(n);
        self.uvs.push(uv);
        self.joints.push(joints);
        self.weights.push(weights);
        i
    }
    /// Appends `other`, offsetting its indices.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        self.joints.extend_from_slice(&other.joints);
        self.weights.extend_from_slice(&other.weights);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }
    /// Axis-aligned bounds of the positions (zeros when empty).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        )
    }
}

/// A tree's two meshes: bark (closed, single-sided) and leaves (double-sided).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TreeMesh {
    /// Branches.
    pub bark: Mesh,
    /// Leaves.
    pub leaves: Mesh,
}
