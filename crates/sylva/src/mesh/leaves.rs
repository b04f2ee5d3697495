//! Leaves: `density` flat leaves on every branch with `a0 < alpha * cutoff`,
//! squares of side `alpha` (rough model) or equilateral triangles of side
//! `alpha` (continuous model), merged into one leaves mesh rendered
//! double-sided.
//!
//! Skeleton -> leafy branches -> [`Mesh`]. A leaf's centre lies at a random
//! distance along the branch (on a terminal branch the region goes `alpha`
//! past the tip), within `alpha / 2` of its axis, and the leaf has a uniformly
//! random rotation. Each branch draws from its own generator, seeded from
//! (`seed`, node id), so the leaves do not depend on the order of work: the
//! same seed gives the same leaves on any number of threads. Every leaf
//! vertex follows its branch's node with weight 1. Tangents lie in the
//! leaf's plane along +u, w = +1.
//!
//! The ABOP turtle's polygons ([`crate::skeleton::Polygon`]) are appended by
//! [`append_polygons`]: each a fan of triangles with its plane's normal.

use super::fill::{fill, prefix};
use super::Mesh;
use crate::curve::any_perpendicular;
use crate::rng::Pcg32;
use crate::skeleton::Skeleton;
use glam::{Quat, Vec2, Vec3};

/// The shape of a leaf.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeafShape {
    /// A square of side `alpha` (4 vertices, 2 triangles).
    Square,
    /// An equilateral triangle of side `alpha` (3 vertices, 1 triangle).
    Triangle,
}

impl LeafShape {
    fn vertices(self) -> u32 {
        match self {
            LeafShape::Square => 4,
            LeafShape::Triangle => 3,
        }
    }
    fn triangles(self) -> u32 {
        match self {
            LeafShape::Square => 2,
            LeafShape::Triangle => 1,
        }
    }
}

/// The generator of node `node`'s leaves (SplitMix64 of seed and node).
pub(crate) fn rng_of(seed: u64, node: u32) -> Pcg32 {
    let mut z = seed ^ (node as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    Pcg32::seeded(z ^ (z >> 31))
}

/// A uniform random point of the unit disc (rejection: no trigonometry).
#[inline]
fn disc(rng: &mut Pcg32) -> (f32, f32) {
    loop {
        let (x, y) = (2.0 * rng.next_f32() - 1.0, 2.0 * rng.next_f32() - 1.0);
        if x * x + y * y <= 1.0 {
            return (x, y);
        }
    }
}

/// A uniformly random rotation (Marsaglia 1972: two points of the unit
/// disc make a uniform point of the unit 3-sphere; one square root).
#[inline]
fn random_rotation(rng: &mut Pcg32) -> Quat {
    loop {
        let (x1, y1) = disc(rng);
        let (x2, y2) = disc(rng);
        let (s1, s2) = (x1 * x1 + y1 * y1, x2 * x2 + y2 * y2);
        if s2 > 1e-12 {
            let k = ((1.0 - s1) / s2).sqrt();
            return Quat::from_xyzw(x1, y1, x2 * k, y2 * k).normalize();
        }
    }
}

/// The branches with `a0 < alpha * cutoff` (those that carry leaves), in id order.
pub(crate) fn leafy(sk: &Skeleton, alpha: f32, cutoff: f32) -> Vec<u32> {
    let limit = alpha * cutoff;
    sk.nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| n.a0 < limit)
        .map(|(i, _)| i as u32)
        .collect()
}

/// The leaves mesh: `density` leaves of size `alpha` on every branch with
/// `a0 < alpha * cutoff`.
pub fn leaves(
    sk: &Skeleton,
    alpha: f32,
    cutoff: f32,
    density: u32,
    shape: LeafShape,
    seed: u64,
) -> Mesh {
    let mut mesh = Mesh::default();
    leaves_into(sk, alpha, cutoff, density, shape, seed, &mut mesh);
    mesh
}

/// [`leaves`] into `mesh`, reusing its allocations when they are large enough.
pub fn leaves_into(
    sk: &Skeleton,
    alpha: f32,
    cutoff: f32,
    density: u32,
    shape: LeafShape,
    seed: u64,
    mesh: &mut Mesh,
) {
    let leafy = leafy(sk, alpha, cutoff);
    let (pv, pt) = (shape.vertices() * density, shape.triangles() * density);
    let (voff, toff) = prefix(leafy.len(), |_| (pv, pt));
    mesh.reset(voff[leafy.len()] as usize, toff[leafy.len()] as usize);
    if density == 0 {
        return;
    }
    let h = alpha / 2.0;
    // Corners in the leaf's plane (z = 0), counter-clockwise seen from +z.
    let (corners, uvs, tris): (Vec<Vec3>, Vec<Vec2>, &[u32]) = match shape {
        LeafShape::Square => (
            vec![
                Vec3::new(-h, -h, 0.0),
                Vec3::new(h, -h, 0.0),
                Vec3::new(h, h, 0.0),
                Vec3::new(-h, h, 0.0),
            ],
            vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(0.0, 1.0),
            ],
            &[0, 1, 2, 0, 2, 3],
        ),
        LeafShape::Triangle => {
            // Circumradius alpha / sqrt(3), centroid at the origin.
            let rc = alpha / 3f32.sqrt();
            let c30 = 3f32.sqrt() / 2.0;
            (
                vec![
                    Vec3::new(0.0, rc, 0.0),
                    Vec3::new(-rc * c30, -rc / 2.0, 0.0),
                    Vec3::new(rc * c30, -rc / 2.0, 0.0),
                ],
                vec![
                    Vec2::new(0.5, 1.0),
                    Vec2::new(0.0, 0.0),
                    Vec2::new(1.0, 0.0),
                ],
                &[0, 1, 2],
            )
        }
    };
    let tn = tris.len();
    fill(mesh, &voff, &toff, |items, mut out, vblock, tblock| {
        for k in items {
            let id = leafy[k];
            let node = &sk.nodes[id as usize];
            let mut rng = rng_of(seed, id);
            let axis = node.axis();
            let len = axis.length();
            let dir = if len > 0.0 { axis / len } else { Vec3::Y };
            let e1 = any_perpendicular(dir);
            let e2 = dir.cross(e1);
            let reach = len + if node.children.is_empty() { alpha } else { 0.0 };
            let mut v = (voff[k] - vblock) as usize;
            let mut ti = 3 * (toff[k] - tblock) as usize;
            for _ in 0..density {
                let along = rng.next_f32() * reach;
                let (x, y) = disc(&mut rng);
                let centre = node.p0 + dir * along + (e1 * x + e2 * y) * h;
                let q = glam::Mat3::from_quat(random_rotation(&mut rng));
                let normal = q.z_axis;
                // +u runs along the leaf's x, +v along its y: w = +1.
                let g = q.x_axis.extend(1.0);
                let first = vblock + v as u32;
                for (corner, uv) in corners.iter().zip(&uvs) {
                    let p = centre + q * *corner;
                    out.vertex(v, p, normal, *uv, g, [id, id], [1.0, 0.0]);
                    v += 1;
                }
                for (slot, &t) in out.indices[ti..ti + tn].iter_mut().zip(tris) {
                    *slot = first + t;
                }
                ti += tn;
            }
            debug_assert_eq!(v, (voff[k + 1] - vblock) as usize);
        }
    });
}

/// Vertices and triangles the skeleton's polygons add to the leaves mesh.
pub fn polygon_counts(sk: &Skeleton) -> (u64, u64) {
    sk.polygons.iter().fold((0, 0), |(v, t), p| {
        let n = p.vertices.len() as u64;
        (v + n, t + n.saturating_sub(2))
    })
}

/// Appends the skeleton's polygons to `mesh`: each a fan from its first
/// vertex (exact for convex polygons and those star-shaped from it), one
/// normal (Newell's) for all its vertices, uvs from its plane scaled to its
/// bounds, following its node (node 0 for a polygon made before any segment).
/// Their tangents are written when `mesh` has them ([`Mesh::push_vertex`]:
/// leaf cards have none).
pub fn append_polygons(sk: &Skeleton, mesh: &mut Mesh) {
    let (nv, nt) = polygon_counts(sk);
    mesh.positions.reserve(nv as usize);
    mesh.normals.reserve(nv as usize);
    mesh.uvs.reserve(nv as usize);
    if mesh.has_tangents() {
        mesh.tangents.reserve(nv as usize);
    }
    mesh.joints.reserve(nv as usize);
    mesh.weights.reserve(nv as usize);
    mesh.indices.reserve(3 * nt as usize);
    for p in &sk.polygons {
        let v = &p.vertices;
        let mut normal = Vec3::ZERO;
        for (k, a) in v.iter().enumerate() {
            let b = v[(k + 1) % v.len()];
            normal += Vec3::new(
                (a.y - b.y) * (a.z + b.z),
                (a.z - b.z) * (a.x + b.x),
                (a.x - b.x) * (a.y + b.y),
            );
        }
        let normal = normal.try_normalize().unwrap_or(Vec3::Z);
        let e1 = (v[1] - v[0])
            .try_normalize()
            .unwrap_or_else(|| any_perpendicular(normal));
        let e2 = normal.cross(e1);
        let flat: Vec<Vec2> = v
            .iter()
            .map(|&q| Vec2::new((q - v[0]).dot(e1), (q - v[0]).dot(e2)))
            .collect();
        let (lo, hi) = flat.iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), &q| {
            (lo.min(q), hi.max(q))
        });
        let span = (hi - lo).max(Vec2::splat(1e-12));
        let node = p.node.map_or(0, |n| n.0);
        let first = mesh.positions.len() as u32;
        // u runs along e1, v along e2 = normal x e1: w = +1.
        let g = e1.extend(1.0);
        for (q, f) in v.iter().zip(&flat) {
            mesh.push_vertex(*q, normal, (*f - lo) / span, g, [node, node], [1.0, 0.0]);
        }
        for k in 1..v.len() as u32 - 1 {
            mesh.indices
                .extend_from_slice(&[first, first + k, first + k + 1]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{NodeId, Polygon};

    #[test]
    fn polygons_become_fans_with_their_plane_normal() {
        let mut sk = Skeleton::default();
        sk.push(None, Vec3::ZERO, Vec3::Y, 0.1, 0.1);
        sk.polygons.push(Polygon {
            node: Some(NodeId(0)),
            color: 2,
            vertices: vec![Vec3::ZERO, Vec3::X, Vec3::X + Vec3::Y, Vec3::Y],
        });
        let mut m = Mesh::default();
        append_polygons(&sk, &mut m);
        assert_eq!(polygon_counts(&sk), (4, 2));
        assert_eq!((m.vertex_count(), m.triangle_count()), (4, 2));
        assert_eq!(m.indices, vec![0, 1, 2, 0, 2, 3]);
        assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
        assert_eq!(m.uvs[2], Vec2::ONE);
        assert!(m.joints.iter().all(|j| *j == [0, 0]));
    }
}
