//! Mesh deformation: a [`Pose`] from the model moves a rest [`Mesh`] by
//! linear blend skinning, `p' = Σ w_k (R_k p + t_k)`, with the mesh's own
//! `joints`/`weights`; normals turn by the blended rotation `Σ w_k R_k` and are
//! renormalised, never recomputed from faces. The same formula runs on the GPU
//! and in glTF viewers, so every consumer of a pose agrees.

use super::Pose;
use crate::mesh::{Mesh, TreeMesh};
use glam::{Mat3A, Vec3, Vec3A};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Why a mesh could not be deformed by a pose.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DeformError {
    /// A per-vertex array whose length differs from the vertex count.
    #[error("mesh {what} has {found} entries for {expected} vertices")]
    Length {
        /// Which array.
        what: &'static str,
        /// The vertex count.
        expected: usize,
        /// Its length.
        found: usize,
    },
    /// A vertex follows a node the pose does not have.
    #[error("vertex {vertex} follows node {joint}, but the pose has {nodes} nodes")]
    Joint {
        /// The vertex.
        vertex: usize,
        /// The node it names.
        joint: u32,
        /// The pose's node count.
        nodes: usize,
    },
    /// The pose's rotation and translation arrays differ in length.
    #[error("pose has {rotations} rotations but {translations} translations")]
    Pose {
        /// Rotations.
        rotations: usize,
        /// Translations.
        translations: usize,
    },
}

/// One node's transform as a matrix (rotation) and a translation.
#[derive(Clone, Copy)]
struct Bone {
    m: Mat3A,
    t: Vec3A,
}

/// Vertices per parallel task.
const CHUNK: usize = 8192;

fn bones(pose: &Pose) -> Result<Vec<Bone>, DeformError> {
    if pose.rotations.len() != pose.translations.len() {
        return Err(DeformError::Pose {
            rotations: pose.rotations.len(),
            translations: pose.translations.len(),
        });
    }
    Ok(pose
        .rotations
        .iter()
        .zip(&pose.translations)
        .map(|(&r, &t)| Bone {
            m: Mat3A::from_quat(r),
            t: t.into(),
        })
        .collect())
}

fn check_lengths(mesh: &Mesh) -> Result<(), DeformError> {
    let n = mesh.positions.len();
    for (what, found) in [
        ("normals", mesh.normals.len()),
        ("joints", mesh.joints.len()),
        ("weights", mesh.weights.len()),
    ] {
        if found != n {
            return Err(DeformError::Length {
                what,
                expected: n,
                found,
            });
        }
    }
    Ok(())
}

/// Writes `mesh` deformed by `pose` into `positions` and `normals` (resized
/// to the vertex count). Runs over vertices in parallel. Weights are taken to
/// sum to 1 (the mesh's contract): a vertex with one joint moves rigidly.
pub fn deform_into(
    mesh: &Mesh,
    pose: &Pose,
    positions: &mut Vec<Vec3>,
    normals: &mut Vec<Vec3>,
) -> Result<(), DeformError> {
    check_lengths(mesh)?;
    let bones = bones(pose)?;
    let n = mesh.positions.len();
    positions.resize(n, Vec3::ZERO);
    normals.resize(n, Vec3::ZERO);
    // First vertex naming a missing node, or usize::MAX.
    let bad = AtomicUsize::new(usize::MAX);
    positions
        .par_chunks_mut(CHUNK)
        .zip(normals.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (out_p, out_n))| {
            let base = c * CHUNK;
            let range = base..base + out_p.len();
            let src = mesh.positions[range.clone()]
                .iter()
                .zip(&mesh.normals[range.clone()])
                .zip(&mesh.joints[range.clone()])
                .zip(&mesh.weights[range]);
            for (k, (((&p, &nrm), &[j0, j1]), &[w0, w1])) in src.enumerate() {
                let (Some(a), Some(b)) = (bones.get(j0 as usize), bones.get(j1 as usize)) else {
                    bad.fetch_min(base + k, Ordering::Relaxed);
                    continue;
                };
                if w1 == 0.0 || j0 == j1 {
                    // One rigid transform (weights sum to 1): a rotation
                    // keeps the normal unit, no renormalisation.
                    let a = if w0 == 0.0 { b } else { a };
                    out_p[k] = (a.m * Vec3A::from(p) + a.t).into();
                    out_n[k] = (a.m * Vec3A::from(nrm)).into();
                    continue;
                }
                let m = a.m * w0 + b.m * w1;
                let t = a.t * w0 + b.t * w1;
                let p2 = m * Vec3A::from(p) + t;
                let n2 = m * Vec3A::from(nrm);
                let len2 = n2.length_squared();
                out_p[k] = p2.into();
                out_n[k] = if len2 > 0.0 {
                    (n2 * len2.sqrt().recip()).into()
                } else {
                    nrm
                };
            }
        });
    let vertex = bad.into_inner();
    if vertex != usize::MAX {
        let [j0, j1] = mesh.joints[vertex];
        let joint = if (j0 as usize) < pose.len() { j1 } else { j0 };
        return Err(DeformError::Joint {
            vertex,
            joint,
            nodes: pose.len(),
        });
    }
    Ok(())
}

/// `mesh` deformed by `pose`: moved positions, turned normals and tangents
/// (w kept), the rest (topology, uvs, skinning) unchanged.
pub fn deform(mesh: &Mesh, pose: &Pose) -> Result<Mesh, DeformError> {
    let mut out = Mesh {
        positions: Vec::new(),
        normals: Vec::new(),
        ..mesh.clone()
    };
    deform_into(mesh, pose, &mut out.positions, &mut out.normals)?;
    // deform_into has checked every joint against the pose.
    let bones = bones(pose)?;
    out.tangents
        .par_iter_mut()
        .zip(&mesh.joints)
        .zip(&mesh.weights)
        .for_each(|((g, &[j0, j1]), &[w0, w1])| {
            let m = bones[j0 as usize].m * w0 + bones[j1 as usize].m * w1;
            let t = (m * Vec3A::from(g.truncate())).normalize_or(Vec3A::from(g.truncate()));
            *g = Vec3::from(t).extend(g.w);
        });
    Ok(out)
}

/// Both meshes of a tree deformed by `pose`.
pub fn deform_tree(tree: &TreeMesh, pose: &Pose) -> Result<TreeMesh, DeformError> {
    Ok(TreeMesh {
        bark: deform(&tree.bark, pose)?,
        leaves: deform(&tree.leaves, pose)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec2, Vec4};

    fn two_vertex_mesh() -> Mesh {
        let mut m = Mesh::default();
        m.push_vertex(Vec3::X, Vec3::X, Vec2::ZERO, Vec4::Y, [0, 1], [1.0, 0.0]);
        m.push_vertex(Vec3::Y, Vec3::Z, Vec2::ZERO, Vec4::X, [0, 1], [0.5, 0.5]);
        m
    }

    #[test]
    fn rest_pose_changes_nothing() {
        let m = two_vertex_mesh();
        let d = deform(&m, &Pose::rest(2)).unwrap();
        assert_eq!(d, m);
    }

    #[test]
    fn blends_transforms_linearly_and_renormalises_normals() {
        let m = two_vertex_mesh();
        let mut pose = Pose::rest(2);
        pose.rotations[1] = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        pose.translations[1] = Vec3::new(0.0, 2.0, 0.0);
        let d = deform(&m, &pose).unwrap();
        // Vertex 0 follows node 0 only: unchanged.
        assert_eq!(d.positions[0], Vec3::X);
        assert_eq!(d.normals[0], Vec3::X);
        // Vertex 1: half of Y and half of (R Y + t) = (0, 2, 0) + Y.
        assert!((d.positions[1] - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6);
        // Normal: half Z + half (R Z = X), renormalised.
        let want = (Vec3::Z + Vec3::X).normalize();
        assert!((d.normals[1] - want).length() < 1e-6, "{:?}", d.normals[1]);
        assert!((d.normals[1].length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_joint_and_lengths_are_errors() {
        let m = two_vertex_mesh();
        assert_eq!(
            deform(&m, &Pose::rest(1)),
            Err(DeformError::Joint {
                vertex: 0,
                joint: 1,
                nodes: 1
            })
        );
        let mut short = m.clone();
        short.weights.pop();
        assert!(matches!(
            deform(&short, &Pose::rest(2)),
            Err(DeformError::Length {
                what: "weights",
                ..
            })
        ));
        let mut pose = Pose::rest(2);
        pose.translations.pop();
        assert!(matches!(deform(&m, &pose), Err(DeformError::Pose { .. })));
    }
}
