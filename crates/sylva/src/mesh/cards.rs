//! Leaf cards: each leaf a textured quad attached by its petiole to its
//! twig, for an alpha-tested leaf texture atlas ([`LeafKind::Cards`],
//! shaped by [`CardOptions`]).
//!
//! The contract with the atlas: it is a grid of `cols x rows` equal cells
//! (row 0 at the top, v growing downward as in glTF); in a cell the petiole
//! base is the bottom centre (u = 1/2, v = 1 in cell coordinates) and the
//! leaf points to the top centre. A card is that cell's rectangle: its
//! bottom-centre vertex (the petiole) sits on the twig's surface, its length
//! runs away from the twig, its width across. Each quad is four vertices,
//! two triangles, counter-clockwise seen from its normal; the bottom pair's
//! midpoint (the petiole) is the attachment point on the twig's surface.
//! Crossed cards (needle clusters) add a second quad turned 90 degrees
//! about the length.
//!
//! Placement, per leafy branch (the same rule and density as [`super::leaves`]):
//! card `k` of `d` sits at `(k + 1/2) / d` along the branch, at azimuth
//! `phase + k * divergence` (plus a seeded turn jitter) around its axis,
//! leaving it `angle_deg` from the axis, then tilted toward `light` by
//! `tilt`; its length is jittered, its atlas cell drawn, both from the
//! branch's own generator (seeded from seed and node id), so cards do not
//! depend on the number of threads. Normals face the light's side, tangents
//! run along the card's width (+u) with w = -1 (v grows from tip to petiole).
//! Every vertex follows its branch's node with weight 1.
//!
//! [`LeafKind::Cards`]: super::LeafKind::Cards

use super::fill::{fill, prefix};
use super::leaves::{leafy, rng_of};
use super::{CardOptions, Mesh};
use crate::curve::any_perpendicular;
use crate::skeleton::Skeleton;
use glam::{Vec2, Vec3};

/// Vertices of one card quad.
pub const QUAD_VERTICES: u32 = 4;
/// Triangles of one card quad.
pub const QUAD_TRIANGLES: u32 = 2;

/// The corners of a quad in (across, along) card coordinates and their uvs
/// in cell coordinates: bottom left, bottom right (the petiole between
/// them), top right, top left.
const CORNERS: [(f32, f32, Vec2); 4] = [
    (-0.5, 0.0, Vec2::new(0.0, 1.0)),
    (0.5, 0.0, Vec2::new(1.0, 1.0)),
    (0.5, 1.0, Vec2::new(1.0, 0.0)),
    (-0.5, 1.0, Vec2::new(0.0, 0.0)),
];
/// The quad's two triangles.
const FAN: [u32; 6] = [0, 1, 2, 0, 2, 3];

/// The cards mesh: `density` cards on every branch with `a0 < alpha * cutoff`,
/// `alpha * opts.size` long (options checked by [`CardOptions::validate`]).
pub fn cards(
    sk: &Skeleton,
    alpha: f32,
    cutoff: f32,
    density: u32,
    opts: &CardOptions,
    seed: u64,
) -> Mesh {
    let mut mesh = Mesh::default();
    cards_into(sk, alpha, cutoff, density, opts, seed, &mut mesh);
    mesh
}

/// [`cards`] into `mesh`, reusing its allocations when they are large enough.
pub fn cards_into(
    sk: &Skeleton,
    alpha: f32,
    cutoff: f32,
    density: u32,
    opts: &CardOptions,
    seed: u64,
    mesh: &mut Mesh,
) {
    let leafy = leafy(sk, alpha, cutoff);
    let quads = opts.quads() as u32;
    let (pv, pt) = (
        QUAD_VERTICES * quads * density,
        QUAD_TRIANGLES * quads * density,
    );
    let (voff, toff) = prefix(leafy.len(), |_| (pv, pt));
    mesh.reset(voff[leafy.len()] as usize, toff[leafy.len()] as usize);
    if density == 0 {
        return;
    }
    let light = opts.light.normalize_or(Vec3::Y);
    let (div, jit) = (
        opts.divergence_deg.to_radians(),
        opts.turn_jitter_deg.to_radians(),
    );
    let (sin_a, cos_a) = opts.angle_deg.to_radians().sin_cos();
    let cells = opts.cols * opts.rows;
    let cell = Vec2::new(1.0 / opts.cols as f32, 1.0 / opts.rows as f32);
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
            let phase = rng.next_f32() * std::f32::consts::TAU;
            let mut v = (voff[k] - vblock) as usize;
            let mut ti = 3 * (toff[k] - tblock) as usize;
            for c in 0..density {
                let f = (c as f32 + 0.5) / density as f32;
                let az = phase + c as f32 * div + jit * (2.0 * rng.next_f32() - 1.0);
                let (s, co) = az.sin_cos();
                let radial = e1 * co + e2 * s;
                let at = node.p0 + axis * f + radial * (node.a0 + (node.a1 - node.a0) * f);
                let d0 = radial * sin_a + dir * cos_a;
                let d = (d0 * (1.0 - opts.tilt) + light * opts.tilt)
                    .try_normalize()
                    .unwrap_or(d0);
                let side = d
                    .cross(light)
                    .try_normalize()
                    .or_else(|| d.cross(radial).try_normalize())
                    .unwrap_or_else(|| any_perpendicular(d));
                let normal = side.cross(d);
                let length =
                    alpha * opts.size * (1.0 + opts.size_jitter * (2.0 * rng.next_f32() - 1.0));
                let width = length * opts.width;
                let pick = ((rng.next_f32() * cells as f32) as u32).min(cells - 1);
                let origin = Vec2::new((pick % opts.cols) as f32, (pick / opts.cols) as f32) * cell;
                // The second quad of a crossed card: turned 90 degrees about `d`.
                for (across, n) in [(side, normal), (normal, -side)]
                    .into_iter()
                    .take(quads as usize)
                {
                    let first = vblock + v as u32;
                    let g = across.extend(-1.0);
                    for &(x, y, uv) in &CORNERS {
                        let p = at + across * (x * width) + d * (y * length);
                        out.vertex(v, p, n, origin + uv * cell, g, [id, id], [1.0, 0.0]);
                        v += 1;
                    }
                    for (slot, &t) in out.indices[ti..ti + FAN.len()].iter_mut().zip(&FAN) {
                        *slot = first + t;
                    }
                    ti += FAN.len();
                }
            }
            debug_assert_eq!(v, (voff[k + 1] - vblock) as usize);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{build, Counts, LeafKind, MeshOptions};

    fn small_tree(iterations: u32) -> (Skeleton, f32) {
        let t = crate::Tree::from_preset("small-tree")
            .unwrap()
            .iterations(iterations)
            .grow()
            .unwrap();
        (t.raw.clone(), t.alpha())
    }

    fn card_opts(cards: CardOptions) -> MeshOptions {
        MeshOptions::new()
            .with_leaves(LeafKind::Cards)
            .with_cards(cards)
    }

    #[test]
    fn counts_follow_leafy_branches_times_density() {
        let (sk, alpha) = small_tree(5);
        for crossed in [false, true] {
            let opts = card_opts(CardOptions::default().with_crossed(crossed));
            let tree = build(&sk, alpha, &opts).unwrap();
            let c = Counts::of(&sk, alpha, &opts);
            let q = 1 + crossed as u64;
            let cards = c.leafy_branches * opts.leaves_density as u64;
            assert!(cards > 0);
            assert_eq!(tree.leaves.vertex_count() as u64, cards * q * 4);
            assert_eq!(tree.leaves.triangle_count() as u64, cards * q * 2);
            assert_eq!(c.leaf_vertices, tree.leaves.vertex_count() as u64);
        }
    }

    /// Distance from `p` to the segment `a`-`b`.
    fn to_segment(p: Vec3, a: Vec3, b: Vec3) -> f32 {
        let ab = b - a;
        let t = if ab.length_squared() > 0.0 {
            ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (a + ab * t)).length()
    }

    #[test]
    fn cards_sit_on_their_twig_in_their_cell_with_unit_frames() {
        let (sk, alpha) = small_tree(5);
        let opts = CardOptions::default().with_atlas(3, 2).with_crossed(true);
        let m = cards(&sk, alpha, 0.1, 7, &opts, 4);
        for (q, quad) in m.positions.chunks_exact(4).enumerate() {
            let v0 = q * 4;
            let id = m.joints[v0][0];
            let n = sk.node(crate::NodeId(id));
            // The petiole (the bottom pair's midpoint) on the twig's surface.
            let petiole = to_segment((quad[0] + quad[1]) * 0.5, n.p0, n.p1);
            assert!(
                petiole <= n.a0.max(n.a1) + 1e-5,
                "quad {q}: {petiole} from its twig"
            );
            // UVs inside one cell of the 3 x 2 grid, the petiole at its bottom centre.
            let uvs = &m.uvs[v0..v0 + 4];
            let cell = (uvs[3] * Vec2::new(3.0, 2.0)).floor();
            for uv in uvs {
                let local = *uv * Vec2::new(3.0, 2.0) - cell;
                assert!(local.min_element() >= -1e-5 && local.max_element() <= 1.0 + 1e-5);
            }
            let bottom = (uvs[0] + uvs[1]) * 0.5 * Vec2::new(3.0, 2.0) - cell;
            assert!((bottom - Vec2::new(0.5, 1.0)).length() < 1e-5, "{bottom}");
            // Seen from its normal, the quad winds counter-clockwise.
            let face = (quad[1] - quad[0]).cross(quad[2] - quad[0]);
            assert!(face.dot(m.normals[v0]) > 0.0);
            for k in v0..v0 + 4 {
                let (nrm, g) = (m.normals[k], m.tangents[k]);
                assert!(
                    (nrm.length() - 1.0).abs() < 1e-5 && (g.truncate().length() - 1.0).abs() < 1e-5
                );
                assert!(nrm.dot(g.truncate()).abs() < 1e-5 && g.w == -1.0);
                // +v (tip to petiole) is w * normal x tangent.
                let bitangent = nrm.cross(g.truncate()) * g.w;
                assert!(bitangent.dot(quad[0] - quad[3]) > 0.0);
            }
        }
        let tangents = crate::mesh::tangents::from_uvs(&m);
        for (a, b) in tangents.iter().zip(&m.tangents) {
            assert!((*a - *b).length() < 1e-3, "{a} vs {b}");
        }
    }

    #[test]
    fn successive_cards_turn_by_the_divergence() {
        // Twigs thick enough to read an azimuth off, in several directions.
        let mut sk = Skeleton::default();
        let root = sk.push(None, Vec3::ZERO, Vec3::Y, 0.06, 0.05);
        for (k, tip) in [
            Vec3::new(1.0, 2.0, 0.3),
            Vec3::new(-0.7, 1.5, -0.4),
            Vec3::new(0.1, 1.0, 1.2),
        ]
        .into_iter()
        .enumerate()
        {
            let at = sk.push(Some(root), Vec3::Y, tip, 0.05, 0.03);
            sk.push(Some(at), tip, tip * (1.3 + k as f32 * 0.1), 0.03, 0.02);
        }
        let alpha = 0.2;
        let mut checked = 0;
        for jitter in [0.0f32, 10.0] {
            let opts = CardOptions::default().with_jitter(0.2, jitter);
            let d = 6;
            let m = cards(&sk, alpha, 1.0, d, &opts, 9);
            let per = 4 * d as usize;
            for (b, branch) in m.positions.chunks_exact(per).enumerate() {
                let n = sk.node(crate::NodeId(m.joints[b * per][0]));
                let dir = n.axis().normalize();
                let e1 = any_perpendicular(dir);
                let e2 = dir.cross(e1);
                let az: Vec<f32> = branch
                    .chunks_exact(4)
                    .map(|q| {
                        let r = (q[0] + q[1]) * 0.5 - n.p0;
                        r.dot(e2).atan2(r.dot(e1))
                    })
                    .collect();
                for w in az.windows(2) {
                    let turn = (w[1] - w[0]).rem_euclid(std::f32::consts::TAU);
                    let off = (turn - 137.5f32.to_radians() + std::f32::consts::PI)
                        .rem_euclid(std::f32::consts::TAU)
                        - std::f32::consts::PI;
                    assert!(
                        off.abs() <= 2.0 * jitter.to_radians() + 1e-3,
                        "{off} with jitter {jitter}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 2 * 7 * 5, "every turn of every branch checked");
    }

    #[test]
    fn cards_are_deterministic_per_seed_and_tilt_toward_the_light() {
        let (sk, alpha) = small_tree(5);
        let opts = CardOptions::default();
        let a = cards(&sk, alpha, 0.1, 5, &opts, 1);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(a, one.install(|| cards(&sk, alpha, 0.1, 5, &opts, 1)));
        assert_ne!(a.positions, cards(&sk, alpha, 0.1, 5, &opts, 2).positions);
        // Tilted all the way up, every card's length points up.
        let up = cards(&sk, alpha, 0.1, 5, &opts.with_tilt(1.0, Vec3::Y), 1);
        for q in up.positions.chunks_exact(4) {
            let along = ((q[3] + q[2]) * 0.5 - (q[0] + q[1]) * 0.5).normalize();
            assert!((along - Vec3::Y).length() < 1e-4, "{along}");
        }
    }
}
