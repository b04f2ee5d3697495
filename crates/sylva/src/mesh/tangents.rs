//! Tangents for normal maps (glTF `TANGENT`): xyz a unit vector along +u
//! orthogonal to the normal, w = +1 or -1 so that the bitangent
//! `w * normal × tangent` runs along +v.
//!
//! The models write their tangents from their analytic frames (a ring's
//! direction of turn, a leaf's plane); [`from_uvs`] derives them for any mesh
//! with normals and uvs, by accumulating each triangle's uv gradients at its
//! corners (weighted by the triangle's area) and making the sum orthogonal
//! to the vertex normal.

use super::Mesh;
use crate::curve::any_perpendicular;
use glam::{Vec3, Vec4};

/// The tangent of a vertex with unit normal `n` whose +u runs along `du` and
/// +v along `dv`: `du` made orthogonal to `n` and unit (any perpendicular of
/// `n` when `du` is parallel to it or zero), w the side `dv` lies on.
#[inline]
pub fn orthonormal(n: Vec3, du: Vec3, dv: Vec3) -> Vec4 {
    let t = (du - n * n.dot(du))
        .try_normalize()
        .unwrap_or_else(|| any_perpendicular(n));
    let w = if n.cross(t).dot(dv) < 0.0 { -1.0 } else { 1.0 };
    t.extend(w)
}

/// Per-vertex tangents of `mesh` from its uvs: each triangle's directions of
/// increasing u and v (scaled by its area) summed at its corners, then
/// [`orthonormal`] against the vertex normal. A vertex no triangle with a
/// usable uv mapping touches gets any perpendicular of its normal, w = +1.
/// Needs normals and uvs for every vertex (missing ones count as zero).
pub fn from_uvs(mesh: &Mesh) -> Vec<Vec4> {
    let n = mesh.positions.len();
    let mut du = vec![Vec3::ZERO; n];
    let mut dv = vec![Vec3::ZERO; n];
    let uv = |i: usize| mesh.uvs.get(i).copied().unwrap_or_default();
    for t in mesh.triangles() {
        if t.iter().any(|&i| i as usize >= n) {
            continue;
        }
        let [a, b, c] = t.map(|i| i as usize);
        let (e1, e2) = (
            mesh.positions[b] - mesh.positions[a],
            mesh.positions[c] - mesh.positions[a],
        );
        let (d1, d2) = (uv(b) - uv(a), uv(c) - uv(a));
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() <= f32::MIN_POSITIVE || !det.is_finite() {
            continue;
        }
        // Gradients times twice the area: (e1 d2.y - e2 d1.y) / det is the
        // direction of +u; multiplying by |e1 × e2| weights it by area.
        let area = e1.cross(e2).length();
        let k = area / det;
        let su = (e1 * d2.y - e2 * d1.y) * k;
        let sv = (e2 * d1.x - e1 * d2.x) * k;
        for i in [a, b, c] {
            du[i] += su;
            dv[i] += sv;
        }
    }
    (0..n)
        .map(|i| {
            let nrm = mesh.normals.get(i).copied().unwrap_or(Vec3::Z);
            let nrm = nrm.try_normalize().unwrap_or(Vec3::Z);
            orthonormal(nrm, du[i], dv[i])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn a_mirrored_quad_gets_negative_handedness() {
        // A quad in the xy plane facing +z, u along +x; v along +y, then -y.
        for (v_sign, w) in [(1.0, 1.0), (-1.0, -1.0)] {
            let mut m = Mesh::default();
            for (p, uv) in [
                (Vec3::ZERO, Vec2::new(0.0, 0.0)),
                (Vec3::X, Vec2::new(1.0, 0.0)),
                (Vec3::X + Vec3::Y, Vec2::new(1.0, v_sign)),
                (Vec3::Y, Vec2::new(0.0, v_sign)),
            ] {
                m.push_vertex(p, Vec3::Z, uv, Vec4::ZERO, [0, 0], [1.0, 0.0]);
            }
            m.indices = vec![0, 1, 2, 0, 2, 3];
            for t in from_uvs(&m) {
                assert!((t.truncate() - Vec3::X).length() < 1e-6, "{t}");
                assert_eq!(t.w, w);
            }
        }
    }

    #[test]
    fn orthonormal_falls_back_to_a_perpendicular() {
        let t = orthonormal(Vec3::Y, Vec3::Y * 3.0, Vec3::ZERO);
        assert!(t.truncate().dot(Vec3::Y).abs() < 1e-6);
        assert!((t.truncate().length() - 1.0).abs() < 1e-6 && t.w == 1.0);
    }
}
