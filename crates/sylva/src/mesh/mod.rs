//! Meshes: the type shared by every model, exporter and the renderer.
//!
//! Indexed triangles (u32), counter-clockwise seen from outside. Each vertex
//! carries a position, a normal, a uv, and the skeleton nodes it follows with
//! their weights (linear blend: `p' = Σ w_k (R_k p + t_k)` over the node
//! transforms of a [`crate::sim::Pose`]), so one mesh serves CPU deformation,
//! GPU skinning and glTF skins.
//!
//! Skeleton -> [`build`] (options in [`MeshOptions`]) -> [`TreeMesh`]: the
//! bark from [`rough`] or [`hermite`], the leaves from [`leaves`]; [`check`]
//! counts defects; [`crate::export`] writes files.
//!
//! ```
//! use sylva::{lsystem, mesh, preset, turtle};
//! let g = preset::get("small-tree").unwrap();
//! let d = lsystem::derive(&g, &lsystem::RewriteOptions::new(5, lsystem::Mode::Deterministic)).unwrap();
//! let sk = turtle::interpret(&d.symbols, &turtle::TurtleParams::of(&g)).unwrap();
//! let opts = mesh::MeshOptions::default();
//! let tree = mesh::build(&sk, g.alpha as f32, &opts).unwrap();
//! let counts = mesh::Counts::of(&sk, g.alpha as f32, &opts);
//! assert_eq!(tree.bark.vertex_count() as u64, counts.bark_vertices);
//! assert_eq!(mesh::check::check(&tree.bark).boundary_edges, 0);
//! ```

pub mod check;
pub(crate) mod fill;
pub mod hermite;
pub mod leaves;
pub mod options;
pub mod rough;

pub use leaves::LeafShape;
pub use options::{Counts, MeshError, MeshOptions, Model, Topology};

use crate::skeleton::Skeleton;
use glam::{Vec2, Vec3};

/// Dresses `sk` in bark and leaves; `alpha` (the grammar's segment length)
/// sizes the leaves and scales `leaves_cutoff`. Options and the skeleton are
/// checked, and the output sized by [`Counts::formula`], before any work.
pub fn build(sk: &Skeleton, alpha: f32, opts: &MeshOptions) -> Result<TreeMesh, MeshError> {
    let mut tree = TreeMesh::default();
    build_into(sk, alpha, opts, &mut tree)?;
    Ok(tree)
}

/// [`build`] into `tree`, reusing its meshes' allocations when they are
/// large enough (for a viewer that rebuilds trees: no fresh pages to fault
/// in). On error `tree` is left as it was.
pub fn build_into(
    sk: &Skeleton,
    alpha: f32,
    opts: &MeshOptions,
    tree: &mut TreeMesh,
) -> Result<(), MeshError> {
    opts.validate()?;
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(MeshError::InvalidOption {
            option: "alpha",
            value: alpha.to_string(),
            reason: "must be a finite number > 0".into(),
        });
    }
    check_nodes(sk)?;
    let counts = Counts::of(sk, alpha, opts);
    let total = counts.bark_vertices + counts.leaf_vertices;
    if total > opts.max_vertices {
        return Err(MeshError::TooLarge {
            count: total,
            limit: opts.max_vertices,
        });
    }
    let shape = match opts.model {
        Model::Rough => {
            rough::bark_into(sk, opts.radial_divisions, &mut tree.bark);
            LeafShape::Square
        }
        Model::Hermite => {
            hermite::bark_into(
                sk,
                opts.length_divisions,
                opts.radial_divisions,
                &mut tree.bark,
            );
            LeafShape::Triangle
        }
    };
    leaves::leaves_into(
        sk,
        alpha,
        opts.leaves_cutoff,
        opts.leaves_density,
        shape,
        opts.seed,
        &mut tree.leaves,
    );
    if !sk.polygons.is_empty() {
        leaves::append_polygons(sk, &mut tree.leaves);
    }
    Ok(())
}

/// Refuses non-finite points and non-finite or negative radii (of nodes and
/// of polygon vertices).
fn check_nodes(sk: &Skeleton) -> Result<(), MeshError> {
    for p in &sk.polygons {
        if let Some(q) = p.vertices.iter().find(|q| !q.is_finite()) {
            return Err(MeshError::BadNode {
                node: p.node.map_or(0, |n| n.0),
                what: "polygon vertex",
                value: format!("{q}"),
                negative: false,
            });
        }
    }
    for (i, n) in sk.nodes.iter().enumerate() {
        let bad = |what: &'static str, value: String, negative: bool| MeshError::BadNode {
            node: i as u32,
            what,
            value,
            negative,
        };
        if !n.p0.is_finite() {
            return Err(bad("p0", format!("{}", n.p0), false));
        }
        if !n.p1.is_finite() {
            return Err(bad("p1", format!("{}", n.p1), false));
        }
        if !(n.a0.is_finite() && n.a0 >= 0.0) {
            return Err(bad("a0", n.a0.to_string(), true));
        }
        if !(n.a1.is_finite() && n.a1 >= 0.0) {
            return Err(bad("a1", n.a1.to_string(), true));
        }
    }
    Ok(())
}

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
