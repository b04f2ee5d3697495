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
//! depend on the number of threads. Normals face the light's side. Cards
//! carry no tangents (no leaf material has a normal map); derived from the
//! uvs ([`super::tangents::from_uvs`]) they run along the card's width (+u)
//! with w = -1 (v grows from tip to petiole).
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

/// The corners of a quad: bottom left, bottom right (the petiole between
/// them), top right, top left; their place across the card (a fraction of
/// its width), along it (of its length), and their uvs in cell coordinates.
const ACROSS: [f32; 4] = [-0.5, 0.5, 0.5, -0.5];
const ALONG: [f32; 4] = [0.0, 0.0, 1.0, 1.0];
const CELL_UVS: [Vec2; 4] = [
    Vec2::new(0.0, 1.0),
    Vec2::new(1.0, 1.0),
    Vec2::new(1.0, 0.0),
    Vec2::new(0.0, 0.0),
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
    // No tangents: no leaf material has a normal map.
    mesh.reset_with(
        voff[leafy.len()] as usize,
        toff[leafy.len()] as usize,
        false,
    );
    if density == 0 {
        return;
    }
    let shape = Shape {
        light: opts.light.normalize_or(Vec3::Y),
        tilt: opts.tilt,
        sin_cos_angle: opts.angle_deg.to_radians().sin_cos(),
    };
    let (div, jit) = (
        opts.divergence_deg.to_radians(),
        opts.turn_jitter_deg.to_radians(),
    );
    let cells = opts.cols * opts.rows;
    let cell = Vec2::new(1.0 / opts.cols as f32, 1.0 / opts.rows as f32);
    let uvs = CELL_UVS.map(|uv| uv * cell);
    let crossed = quads == 2;
    fill(mesh, &voff, &toff, |items, mut out, vblock, tblock| {
        let mut b = Batch::default();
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
            for c0 in (0..density).step_by(LANES) {
                let n = (density - c0).min(LANES as u32) as usize;
                // Each card's draws in the generator's order: turn, length, cell.
                for l in 0..n {
                    let c = (c0 as usize + l) as f32;
                    b.f[l] = (c + 0.5) / density as f32;
                    b.az[l] = phase + c * div + jit * (2.0 * rng.next_f32() - 1.0);
                    b.length[l] =
                        alpha * opts.size * (1.0 + opts.size_jitter * (2.0 * rng.next_f32() - 1.0));
                    b.pick[l] = ((rng.next_f32() * cells as f32) as u32).min(cells - 1);
                }
                b.frames(node, dir, [e1, e2], &shape);
                for l in 0..n {
                    let (at, d, side, normal) =
                        (b.at.get(l), b.d.get(l), b.side.get(l), b.normal.get(l));
                    let (length, pick) = (b.length[l], b.pick[l]);
                    let width = length * opts.width;
                    let origin =
                        Vec2::new((pick % opts.cols) as f32, (pick / opts.cols) as f32) * cell;
                    let w = ACROSS.map(|x| x * width);
                    let h = ALONG.map(|y| y * length);
                    let uv = [
                        origin + uvs[0],
                        origin + uvs[1],
                        origin + uvs[2],
                        origin + uvs[3],
                    ];
                    let mut quad = |across: Vec3, n: Vec3| {
                        let p = [
                            at + across * w[0] + d * h[0],
                            at + across * w[1] + d * h[1],
                            at + across * w[2] + d * h[2],
                            at + across * w[3] + d * h[3],
                        ];
                        out.quad(v, p, n, uv, id);
                        let i = vblock + v as u32;
                        let f = FAN;
                        let t = [i + f[0], i + f[1], i + f[2], i + f[3], i + f[4], i + f[5]];
                        out.indices[ti..ti + FAN.len()].copy_from_slice(&t);
                        v += QUAD_VERTICES as usize;
                        ti += FAN.len();
                    };
                    quad(side, normal);
                    if crossed {
                        // The second quad of a crossed card: turned 90 degrees about `d`.
                        quad(normal, -side);
                    }
                }
            }
            debug_assert_eq!(v, (voff[k + 1] - vblock) as usize);
        }
    });
}

/// How many cards of a branch are placed together: one array per quantity,
/// so the same instructions serve `LANES` cards side by side (packed
/// arithmetic), where one card at a time waited on each square root,
/// division and polynomial in turn.
const LANES: usize = 8;

/// The options every card's frame follows.
struct Shape {
    /// Unit direction the cards tilt toward and face.
    light: Vec3,
    /// How far a card's length turns toward `light`.
    tilt: f32,
    /// Sine and cosine of the angle between the branch axis and a card.
    sin_cos_angle: (f32, f32),
}

/// `LANES` vectors, one array per component.
#[derive(Default)]
struct Lanes3 {
    x: [f32; LANES],
    y: [f32; LANES],
    z: [f32; LANES],
}

impl Lanes3 {
    #[inline(always)]
    fn get(&self, l: usize) -> Vec3 {
        Vec3::new(self.x[l], self.y[l], self.z[l])
    }
    #[inline(always)]
    fn set(&mut self, l: usize, v: Vec3) {
        (self.x[l], self.y[l], self.z[l]) = (v.x, v.y, v.z);
    }
}

/// Up to `LANES` cards of one branch: their draws in, their frames out.
#[derive(Default)]
struct Batch {
    /// Where along the branch (a fraction of it).
    f: [f32; LANES],
    /// Azimuth about the branch's axis, radians.
    az: [f32; LANES],
    /// Length.
    length: [f32; LANES],
    /// Atlas cell.
    pick: [u32; LANES],
    /// Sine and cosine of `az`.
    sin: [f32; LANES],
    cos: [f32; LANES],
    /// Out from the axis at the azimuth.
    radial: Lanes3,
    /// The petiole on the twig's surface.
    at: Lanes3,
    /// Unit direction of the card's length.
    d: Lanes3,
    /// Unit direction of its width.
    side: Lanes3,
    /// Its unit normal.
    normal: Lanes3,
    /// Cards whose length lies along the light: `side` comes from `radial`.
    along_light: [bool; LANES],
}

impl Batch {
    /// Every lane's frame on `node` (axis `dir`, `e` perpendicular to it and
    /// to each other) from its `f` and `az`; lanes past the branch's cards
    /// compute values nobody reads.
    #[inline(always)]
    fn frames(&mut self, node: &crate::skeleton::Node, dir: Vec3, e: [Vec3; 2], k: &Shape) {
        for l in 0..LANES {
            (self.sin[l], self.cos[l]) = sin_cos(self.az[l]);
        }
        for l in 0..LANES {
            if self.az[l].abs() > LARGE {
                (self.sin[l], self.cos[l]) = self.az[l].sin_cos();
            }
        }
        let (light, tilt, (sin_a, cos_a)) = (k.light, k.tilt, k.sin_cos_angle);
        let (axis, a0, a1) = (node.axis(), node.a0, node.a1);
        for l in 0..LANES {
            let f = self.f[l];
            let radial = e[0] * self.cos[l] + e[1] * self.sin[l];
            let at = node.p0 + axis * f + radial * (a0 + (a1 - a0) * f);
            let d0 = radial * sin_a + dir * cos_a;
            // `try_normalize` without its branch: a select that packs.
            let m = d0 * (1.0 - tilt) + light * tilt;
            let rcp = 1.0 / m.length();
            let d = if rcp.is_finite() & (rcp > 0.0) {
                m * rcp
            } else {
                d0
            };
            let across = d.cross(light);
            let rcp = 1.0 / across.length();
            self.along_light[l] = !(rcp.is_finite() & (rcp > 0.0));
            self.radial.set(l, radial);
            self.at.set(l, at);
            self.d.set(l, d);
            self.side.set(l, across * rcp);
        }
        for l in 0..LANES {
            if self.along_light[l] {
                let (d, radial) = (self.d.get(l), self.radial.get(l));
                let side = d
                    .cross(radial)
                    .try_normalize()
                    .unwrap_or_else(|| any_perpendicular(d));
                self.side.set(l, side);
            }
        }
        for l in 0..LANES {
            self.normal.set(l, self.side.get(l).cross(self.d.get(l)));
        }
    }
}

/// Beyond this many radians [`sin_cos`]'s reduction would lose bits, and
/// the library's `sin_cos` serves instead; validated options stay below it
/// (a phase under a turn, at most 999 divergences of at most a turn, and
/// half a turn of jitter: 6286).
const LARGE: f32 = 6400.0;

/// `(x.sin(), x.cos())` to within about an ulp for `|x| <=` [`LARGE`],
/// without a call or a branch, so that lanes of it pack: range reduction by
/// quarter turns q (pi / 2 in three parts, the first two of 8 and 12 bits,
/// so their products with `|q| < 4096` are exact) and Cephes'
/// single-precision polynomials on [-pi/4, pi/4].
#[inline(always)]
fn sin_cos(x: f32) -> (f32, f32) {
    // Round to nearest by the float adder (1.5 * 2^23: no fraction bits left).
    const ROUND: f32 = 12_582_912.0;
    let q = (x * std::f32::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = ((x - q * 1.570_312_5) - q * 4.837_513e-4) - q * 7.549_79e-8;
    let z = r * r;
    let s = ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * r + r;
    let c = ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0;
    // Quarter turn q: odd ones swap sine and cosine, then signs by q mod 4.
    let q = q as i32;
    let (s, c) = if q & 1 != 0 { (c, s) } else { (s, c) };
    let s = if q & 2 != 0 { -s } else { s };
    let c = if (q + 1) & 2 != 0 { -c } else { c };
    (s, c)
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
        // No tangents of their own; the uvs' frame (as a normal map would
        // see it) runs along the card.
        assert!(m.tangents.is_empty());
        let tangents = crate::mesh::tangents::from_uvs(&m);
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
            for (&nrm, &g) in m.normals[v0..v0 + 4].iter().zip(&tangents[v0..v0 + 4]) {
                assert!(
                    (nrm.length() - 1.0).abs() < 1e-5 && (g.truncate().length() - 1.0).abs() < 1e-5
                );
                assert!(nrm.dot(g.truncate()).abs() < 1e-5 && g.w == -1.0);
                // +u runs along the width, +v (tip to petiole) is w * normal x tangent.
                assert!(g.truncate().dot(quad[1] - quad[0]) > 0.0);
                let bitangent = nrm.cross(g.truncate()) * g.w;
                assert!(bitangent.dot(quad[0] - quad[3]) > 0.0);
            }
        }
    }

    #[test]
    fn cards_have_no_tangents_and_polygons_appended_to_them_neither() {
        let (sk, alpha) = small_tree(5);
        let opts = CardOptions::default();
        // Into a mesh that had tangents (a viewer switching leaf kinds).
        let mut m =
            crate::mesh::leaves::leaves(&sk, alpha, 0.1, 5, crate::mesh::LeafShape::Square, 1);
        assert!(m.has_tangents() && !m.tangents.is_empty());
        cards_into(&sk, alpha, 0.1, 5, &opts, 1, &mut m);
        assert!(m.vertex_count() > 0 && m.tangents.is_empty());
        assert_eq!(m, cards(&sk, alpha, 0.1, 5, &opts, 1));
        let mut with_polygon = sk.clone();
        with_polygon.polygons.push(crate::skeleton::Polygon {
            node: Some(crate::NodeId(0)),
            color: 2,
            vertices: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        });
        let n = m.vertex_count();
        super::super::leaves::append_polygons(&with_polygon, &mut m);
        assert_eq!((m.vertex_count(), m.tangents.len()), (n + 3, 0));
        // And back: triangles into the cards' mesh have their tangents again.
        crate::mesh::leaves::leaves_into(
            &sk,
            alpha,
            0.1,
            5,
            crate::mesh::LeafShape::Triangle,
            1,
            &mut m,
        );
        assert!(m.vertex_count() > 0 && m.has_tangents());
    }

    #[test]
    fn sin_cos_agrees_with_the_library() {
        let mut worst = (0f64, 0f32);
        let mut check = |x: f32| {
            let (s, c) = sin_cos(x);
            let (ws, wc) = (x as f64).sin_cos();
            let e = (s as f64 - ws).abs().max((c as f64 - wc).abs());
            if e > worst.0 {
                worst = (e, x);
            }
        };
        for k in -200_000..=200_000 {
            check(k as f32 * (LARGE / 200_000.0));
            check(k as f32 * 1e-4);
        }
        for x in [
            0.0,
            -0.0,
            f32::MIN_POSITIVE,
            std::f32::consts::FRAC_PI_4,
            LARGE,
            -LARGE,
        ] {
            check(x);
        }
        assert!(worst.0 < 1.2e-7, "{worst:?}");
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
