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
//! vertex follows its branch's node with weight 1.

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
fn rng_of(seed: u64, node: u32) -> Pcg32 {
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
    let limit = alpha * cutoff;
    let leafy: Vec<u32> = sk
        .nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| n.a0 < limit)
        .map(|(i, _)| i as u32)
        .collect();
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
                let first = vblock + v as u32;
                for (corner, uv) in corners.iter().zip(&uvs) {
                    out.vertex(v, centre + q * *corner, normal, *uv, [id, id], [1.0, 0.0]);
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
