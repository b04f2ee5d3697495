//! Renderer-neutral drawables: unlit line and point batches (the debug
//! scenes' skeletons, end points and Hermite sections), and what a scene
//! draws at rest ([`SceneContent`]).

use super::Color;
use crate::skeleton::Skeleton;
use glam::Vec3;

/// Line segments of one colour (unlit, one pixel wide).
#[derive(Clone, Debug, PartialEq)]
pub struct LineBatch {
    /// Segment end points.
    pub segments: Vec<[Vec3; 2]>,
    /// Their colour.
    pub color: Color,
}

/// Points of one colour and size, drawn as screen-aligned squares whose side
/// is `size` world units at their depth (three.js's `sizeAttenuation`).
#[derive(Clone, Debug, PartialEq)]
pub struct PointBatch {
    /// Point centres.
    pub points: Vec<Vec3>,
    /// Their colour.
    pub color: Color,
    /// Side length, world units.
    pub size: f32,
}

/// The skeleton's branches as segments `p0 -> p1`, moved by `offset`.
pub fn skeleton_segments(sk: &Skeleton, offset: Vec3) -> Vec<[Vec3; 2]> {
    sk.nodes
        .iter()
        .map(|n| [n.p0 + offset, n.p1 + offset])
        .collect()
}

/// The skeleton's node end points: every root's `p0` and every node's `p1`.
pub fn end_points(sk: &Skeleton) -> Vec<Vec3> {
    let roots = sk.nodes.iter().filter(|n| n.parent.is_none()).map(|n| n.p0);
    roots.chain(sk.nodes.iter().map(|n| n.p1)).collect()
}

/// The B1 picture: the simplified skeleton in grey 0x6A6A6A under the end
/// points before (red, size 0.04) and after (green, 0.05) simplification.
pub fn simplification_drawables(
    before: &Skeleton,
    after: &Skeleton,
) -> (Vec<LineBatch>, Vec<PointBatch>) {
    let lines = vec![LineBatch {
        segments: skeleton_segments(after, Vec3::ZERO),
        color: Color::hex(0x6a6a6a),
    }];
    let points = vec![
        PointBatch {
            points: end_points(before),
            color: Color::hex(0xff0000),
            size: 0.04,
        },
        PointBatch {
            points: end_points(after),
            color: Color::hex(0x00ff00),
            size: 0.05,
        },
    ];
    (lines, points)
}

/// What a renderer draws for a scene at rest: unlit lines and points, and the
/// lit tree mesh (bark and leaves) of the mesh models, skinned by the nodes
/// of the first tree's skeleton, with its textures when the scene has them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneContent {
    /// Line batches.
    pub lines: Vec<LineBatch>,
    /// Point batches.
    pub points: Vec<PointBatch>,
    /// The tree mesh, for the rough and Hermite models.
    pub mesh: Option<crate::mesh::TreeMesh>,
    /// The mesh's bark maps and leaf atlas ([`super::SceneSpec::textures`]).
    pub textures: Option<crate::texture::Textures>,
    /// A tangent-space normal map over the leaf atlas (an impostor's),
    /// read where the leaves have tangents; none: the leaves' own normals.
    pub leaf_normals: Option<crate::texture::Image>,
}

/// The C1 picture: the Hermite centre lines in red, the rings in white and
/// each ring's frame orientation (centre -> first ring point) in green.
pub fn segments_drawables(
    sk: &Skeleton,
    length_divisions: u32,
    radial_divisions: u32,
) -> Vec<LineBatch> {
    let (mut centre, mut rings, mut frames) = (Vec::new(), Vec::new(), Vec::new());
    for b in crate::mesh::hermite::sections(sk, length_divisions, radial_divisions) {
        for w in b.sections.windows(2) {
            centre.push([w[0].centre, w[1].centre]);
        }
        for s in &b.sections {
            let n = s.ring.len();
            for k in 0..n {
                rings.push([s.ring[k], s.ring[(k + 1) % n]]);
            }
            if let Some(&first) = s.ring.first() {
                frames.push([s.centre, first]);
            }
        }
    }
    vec![
        LineBatch {
            segments: rings,
            color: Color::WHITE,
        },
        LineBatch {
            segments: frames,
            color: Color::hex(0x00ff00),
        },
        LineBatch {
            segments: centre,
            color: Color::hex(0xff0000),
        },
    ]
}

/// White (or `color`) lines of every tree's skeleton at its offset.
pub fn skeleton_lines(trees: &[super::GrownTree], color: Color) -> Vec<LineBatch> {
    trees
        .iter()
        .map(|t| LineBatch {
            segments: skeleton_segments(t.tree.skeleton(), t.offset),
            color,
        })
        .collect()
}
