//! Meshes: the type shared by every model, exporter and the renderer.
//!
//! Indexed triangles (u32), counter-clockwise seen from outside. Each vertex
//! carries a position, a normal, a uv, a tangent (glTF `TANGENT`: unit xyz
//! along +u, w = ±1 so that `w * normal × tangent` runs along +v; see
//! [`tangents`]), and the skeleton nodes it follows with
//! their weights (linear blend: `p' = Σ w_k (R_k p + t_k)` over the node
//! transforms of a [`crate::sim::Pose`]), so one mesh serves CPU deformation,
//! GPU skinning and glTF skins.
//!
//! Skeleton -> [`build`] (options in [`MeshOptions`]) -> [`TreeMesh`]: the
//! bark from [`rough`], [`hermite`] or [`welded`], the leaves from [`leaves`];
//! [`check`] counts defects ([`intersect`] finds faces that cross, with the
//! exact [`predicates`]); [`crate::export`] writes files.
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

pub mod cards;
pub mod check;
pub(crate) mod fill;
pub mod hermite;
pub mod intersect;
pub mod leaves;
pub mod lod;
pub mod options;
pub mod predicates;
pub mod rough;
pub mod tangents;
pub mod welded;

pub use cards::cards_into;
pub use leaves::LeafShape;
pub use options::{
    CardOptions, Counts, Junctions, LeafKind, MeshError, MeshOptions, Model, Topology,
};

use crate::skeleton::Skeleton;
use glam::{Vec2, Vec3, Vec4};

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
    let thickened;
    let sk = if opts.min_radius > 0.0 {
        thickened = with_min_radius(sk, opts.min_radius);
        &thickened
    } else {
        sk
    };
    let counts = Counts::of(sk, alpha, opts);
    let total = counts.bark_vertices + counts.leaf_vertices;
    if total > opts.max_vertices {
        return Err(MeshError::TooLarge {
            count: total,
            limit: opts.max_vertices,
        });
    }
    let (l, r) = (opts.length_divisions, opts.radial_divisions);
    match opts.model {
        Model::Rough => rough::bark_into(sk, r, &mut tree.bark),
        Model::Hermite if opts.junctions == Junctions::Welded => {
            welded::bark_into(sk, l, r, &mut tree.bark);
        }
        Model::Hermite => hermite::bark_into(sk, l, r, &mut tree.bark),
    }
    let (cutoff, density) = (opts.leaves_cutoff, opts.leaves_density);
    let (leaves, seed) = (&mut tree.leaves, opts.seed);
    match opts.leaves.resolve(opts.model) {
        LeafKind::Cards => cards_into(sk, alpha, cutoff, density, &opts.cards, seed, leaves),
        kind => {
            let shape = match kind {
                LeafKind::Squares => LeafShape::Square,
                _ => LeafShape::Triangle,
            };
            leaves::leaves_into(sk, alpha, cutoff, density, shape, seed, leaves);
        }
    }
    if !sk.polygons.is_empty() {
        leaves::append_polygons(sk, &mut tree.leaves);
    }
    Ok(())
}

/// `sk` with every radius at least `min` (branches too thin to print thickened).
pub fn with_min_radius(sk: &Skeleton, min: f32) -> Skeleton {
    let mut out = sk.clone();
    for n in &mut out.nodes {
        n.a0 = n.a0.max(min);
        n.a1 = n.a1.max(min);
    }
    out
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
    /// Texture coordinates (bark: u = k / R around a ring, its seam column at
    /// u = 0 and 1; v = the integral of ds / (2 pi r) along the branch;
    /// leaves: their own square, cards: their atlas cell).
    pub uvs: Vec<Vec2>,
    /// Tangents: unit xyz along +u, w = ±1 the handedness (bitangent
    /// `w * normal × tangent` along +v). Empty for leaf cards (no leaf
    /// material has a normal map) and for meshes read from files without them.
    pub tangents: Vec<Vec4>,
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
    /// Appends a vertex and returns its index; `tangent` is kept only when
    /// the mesh has tangents (see [`Mesh::has_tangents`]).
    #[inline]
    pub fn push_vertex(
        &mut self,
        p: Vec3,
        n: Vec3,
        uv: Vec2,
        tangent: Vec4,
        joints: [u32; 2],
        weights: [f32; 2],
    ) -> u32 {
        if self.has_tangents() {
            self.tangents.push(tangent);
        }
        let i = self.positions.len() as u32;
        self.positions.push(p);
        self.normals.push(n);
        self.uvs.push(uv);
        self.joints.push(joints);
        self.weights.push(weights);
        i
    }
    /// Whether every vertex has a tangent (leaf cards and meshes read from
    /// files without them have none; an empty mesh counts as having them).
    pub fn has_tangents(&self) -> bool {
        self.tangents.len() == self.positions.len()
    }
    /// Appends `other`, offsetting its indices; the result keeps tangents
    /// only when both meshes have them.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        if self.has_tangents() && other.has_tangents() {
            self.tangents.extend_from_slice(&other.tangents);
        } else {
            self.tangents = Vec::new();
        }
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
