//! Levels of detail: one skeleton dressed at decreasing cost, and the
//! impostor that ends the chain.
//!
//! Level 0 is the tree as [`super::build`] makes it. Level `k >= 1` aims at
//! a 4^k-th of level 0's triangles (`tri_0 / 4^k`, so LOD1 a quarter):
//!
//! - fewer divisions: `R >> k` points per ring (at least 3) and `L >> k`
//!   rings per branch (at least 1);
//! - leaves merged: `4^k` leaves become one, `sqrt` of the count larger, so
//!   the total leaf area stays the same on average (fewer leaves per
//!   branch, then fewer leafy branches: every `s`-th in id order, which is
//!   the turtle's walk, so the kept ones spread over the crown); the ABOP
//!   turtle's polygons are thinned and grown the same way;
//! - thin branches dropped: branches ranked by base radius (equal radii,
//!   as an ABOP plant drawn at one width has, by the length of their
//!   subtree), the lowest-ranked go with their subtrees, as few as make
//!   the bark's counted triangles fit what the leaves leave of the level's
//!   budget (a bisection over the ranks). Leaves stay where the twigs were (a distant crown keeps
//!   its outline), and every vertex keeps the joint of its original node,
//!   so the wind moves all levels alike.
//!
//! The impostor ([`impostor`]) is a handful of cards through the trunk's
//! vertical axis (three planes at 60 degrees, each with a front and a back
//! face, and a horizontal card seen from above and below), 16 triangles,
//! each face mapped to its own cell of a 4 x 2 atlas. The atlas itself is
//! drawn by a renderer from each [`ImpostorView`] (orthographic, the view's
//! axes): this crate has no GPU.

use super::{cards_into, leaves, LeafKind, LeafShape, Mesh, MeshError, MeshOptions, TreeMesh};
use crate::skeleton::{Node, NodeId, Skeleton};
use glam::{Vec2, Vec3, Vec4};

/// The most levels one tree may have (the impostor counted).
pub const MAX_LEVELS: u32 = 8;

/// How one level was made and what it holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Its bark and leaves.
    pub mesh: TreeMesh,
    /// Points per ring.
    pub radial_divisions: u32,
    /// Rings per branch after the first.
    pub length_divisions: u32,
    /// The base radius of the thickest branch dropped with its subtree (0:
    /// none); of branches that thick, the smaller subtrees went first.
    pub cut_radius: f32,
    /// Branches kept.
    pub branches: u64,
    /// Leaves of level 0 per leaf of this level (1 at level 0).
    pub leaf_merge: f32,
}

impl Level {
    /// Triangles of bark and leaves.
    pub fn triangles(&self) -> u64 {
        (self.mesh.bark.triangle_count() + self.mesh.leaves.triangle_count()) as u64
    }
}

/// `count` mesh levels of `sk` (level 0 as `opts` say, level k aiming
/// at a 4^k-th of level 0's triangles); `alpha` as in
/// [`super::build`]. The impostor is not among them ([`impostor`]).
pub fn levels(
    sk: &Skeleton,
    alpha: f32,
    opts: &MeshOptions,
    count: u32,
) -> Result<Vec<Level>, MeshError> {
    check_count(count)?;
    let full = super::build(sk, alpha, opts)?;
    let mut out = coarser(sk, alpha, opts, &full, count - 1)?;
    out.insert(
        0,
        Level {
            mesh: full,
            radial_divisions: opts.radial_divisions,
            length_divisions: opts.length_divisions,
            cut_radius: 0.0,
            branches: sk.len() as u64,
            leaf_merge: 1.0,
        },
    );
    Ok(out)
}

fn check_count(count: u32) -> Result<(), MeshError> {
    if count == 0 || count > MAX_LEVELS {
        return Err(MeshError::InvalidOption {
            option: "levels",
            value: count.to_string(),
            reason: format!("must be 1 to {MAX_LEVELS}"),
        });
    }
    Ok(())
}

/// Levels 1 to `count` of `sk` after `full`, its level 0 as
/// [`super::build`] made it with `opts`.
pub fn coarser(
    sk: &Skeleton,
    alpha: f32,
    opts: &MeshOptions,
    full: &TreeMesh,
    count: u32,
) -> Result<Vec<Level>, MeshError> {
    if count > 0 {
        check_count(count)?;
    }
    opts.validate()?;
    let tri0 = (full.bark.triangle_count() + full.leaves.triangle_count()) as u64;
    let leaves0 = leaf_count(sk, alpha, opts);
    let mut out = Vec::new();
    let ranks = Ranks::of(sk);
    for k in 1..=count {
        let target = tri0 >> (2 * k);
        let merge = 4f64.powi(k as i32);
        let mut o = *opts;
        o.radial_divisions = (opts.radial_divisions >> k).max(3);
        o.length_divisions = (opts.length_divisions >> k).max(1);
        let (leaf_mesh, merged) = merged_leaves(sk, alpha, &o, leaves0, merge)?;
        let budget = target.saturating_sub(leaf_mesh.triangle_count() as u64);
        let (bark, cut, branches) = cut_bark(sk, alpha, &o, &ranks, Budget::Triangles(budget))?;
        out.push(Level {
            mesh: TreeMesh {
                bark,
                leaves: leaf_mesh,
            },
            radial_divisions: o.radial_divisions,
            length_divisions: o.length_divisions,
            cut_radius: cut,
            branches,
            leaf_merge: merged as f32,
        });
    }
    Ok(out)
}

/// The order in which cuts drop branches: by base radius, thinnest first,
/// and among equal radii (an ABOP plant drawn at one width) by the length
/// of their subtree, smallest first. A cut at `c` drops every branch of
/// rank under `c` with its subtree.
struct Ranks {
    /// Each node's rank (equal keys share one).
    rank: Vec<u32>,
    /// Each rank's base radius.
    radius: Vec<f32>,
}

impl Ranks {
    fn of(sk: &Skeleton) -> Ranks {
        // Subtree lengths, children before parents (ids run parents first).
        let mut reach: Vec<f32> = sk.nodes.iter().map(Node::length).collect();
        for i in (0..sk.len()).rev() {
            if let Some(p) = sk.nodes[i].parent {
                reach[p.index()] += reach[i];
            }
        }
        let key = |i: usize| (sk.nodes[i].a0, reach[i]);
        let mut order: Vec<usize> = (0..sk.len()).collect();
        order.sort_by(|&a, &b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        });
        let mut rank = vec![0u32; sk.len()];
        let mut radius = Vec::new();
        let mut last = None;
        for i in order {
            let k = key(i);
            if last != Some(k) {
                radius.push(k.0);
                last = Some(k);
            }
            rank[i] = radius.len() as u32 - 1;
        }
        Ranks { rank, radius }
    }

    /// Cuts there are: 0 (nothing dropped) to one past the last rank.
    fn cuts(&self) -> usize {
        self.radius.len()
    }

    /// The base radius of the thickest branch a cut at `c` drops (0: none).
    fn radius_of(&self, c: usize) -> f32 {
        if c == 0 {
            0.0
        } else {
            self.radius[c - 1]
        }
    }
}

/// What a cut bark must fit.
#[derive(Clone, Copy)]
enum Budget {
    Triangles(u64),
    Vertices(u64),
}

impl Budget {
    fn holds(self, (vertices, triangles): (u64, u64)) -> bool {
        match self {
            Budget::Triangles(t) => triangles <= t,
            Budget::Vertices(v) => vertices <= v,
        }
    }
}

/// The bark of `sk` with `opts` after the smallest cut that fits `budget`
/// (the lowest-ranked subtrees dropped; all but the roots' branches at the
/// most), its joints those of `sk`'s nodes; with the base radius of the
/// thickest branch dropped (0: nothing cut) and the branches kept.
fn cut_bark(
    sk: &Skeleton,
    alpha: f32,
    opts: &MeshOptions,
    ranks: &Ranks,
    budget: Budget,
) -> Result<(Mesh, f32, u64), MeshError> {
    // Cuts keep fewer branches as they grow, and fewer branches never
    // count more: the fitting cuts are a suffix, found by bisection.
    let fits = |c: usize| budget.holds(bark_counts(sk, &kept(sk, ranks, c), opts));
    let (mut lo, mut hi) = (0, ranks.cuts());
    while lo < hi {
        let mid = (lo + hi) / 2;
        if fits(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    let mut at = lo;
    let (mut pruned, mut ids) = pruned(sk, &kept(sk, ranks, at));
    let mut bark = bark_of(&pruned, alpha, opts)?;
    // Welded bark is counted from its plan, not the formula: drop more
    // until the built bark fits (each step a quarter of the remaining ranks).
    let built = |m: &Mesh| (m.vertex_count() as u64, m.triangle_count() as u64);
    while !budget.holds(built(&bark)) && at < ranks.cuts() {
        at += (ranks.cuts() - at).div_ceil(4);
        (pruned, ids) = self::pruned(sk, &kept(sk, ranks, at));
        bark = bark_of(&pruned, alpha, opts)?;
    }
    for j in &mut bark.joints {
        *j = [ids[j[0] as usize], ids[j[1] as usize]];
    }
    Ok((bark, ranks.radius_of(at), pruned.len() as u64))
}

/// The bark of `sk` dressed as `opts` say with thin subtrees cut until it
/// has at most `max_vertices` vertices (a view's budget), its joints those
/// of `sk`'s nodes; with the cut radius (0: nothing cut) and the branches
/// kept. Roots' branches are never cut, so a tree of many roots may stay over.
pub fn fit_bark(
    sk: &Skeleton,
    alpha: f32,
    opts: &MeshOptions,
    max_vertices: u64,
) -> Result<(Mesh, f32, u64), MeshError> {
    opts.validate()?;
    let ranks = Ranks::of(sk);
    cut_bark(sk, alpha, opts, &ranks, Budget::Vertices(max_vertices))
}

/// Which nodes survive a cut at `c`: roots, and every branch of rank `c`
/// or more whose parent survives.
fn kept(sk: &Skeleton, ranks: &Ranks, c: usize) -> Vec<bool> {
    let mut keep = vec![false; sk.len()];
    for (i, n) in sk.nodes.iter().enumerate() {
        keep[i] = match n.parent {
            None => true,
            Some(p) => keep[p.index()] && ranks.rank[i] as usize >= c,
        };
    }
    keep
}

/// The bark vertices and triangles of the nodes of `sk` that `keep` marks,
/// by the counting formula (shared rings; welded bark is close to it).
fn bark_counts(sk: &Skeleton, keep: &[bool], opts: &MeshOptions) -> (u64, u64) {
    let mut t = super::Topology::default();
    let mut has_child = vec![false; sk.len()];
    for (i, n) in sk.nodes.iter().enumerate() {
        if keep[i] {
            t.nodes += 1;
            match n.parent {
                None => t.roots += 1,
                Some(p) => has_child[p.index()] = true,
            }
        }
    }
    t.terminals = (0..sk.len()).filter(|&i| keep[i] && !has_child[i]).count() as u64;
    let mut o = *opts;
    o.leaves_density = 0;
    let c = super::Counts::formula(t, &o, 0);
    (c.bark_vertices, c.bark_triangles)
}

/// The skeleton of the branches `keep` marks, renumbered, with each new
/// node's original id.
fn pruned(sk: &Skeleton, keep: &[bool]) -> (Skeleton, Vec<u32>) {
    let mut new_id = vec![u32::MAX; sk.len()];
    let mut ids = Vec::new();
    let mut nodes: Vec<Node> = Vec::new();
    for (i, n) in sk.nodes.iter().enumerate() {
        if !keep[i] {
            continue;
        }
        new_id[i] = nodes.len() as u32;
        ids.push(i as u32);
        let parent = n.parent.map(|p| NodeId(new_id[p.index()]));
        if let Some(p) = parent {
            let id = NodeId(nodes.len() as u32);
            nodes[p.index()].children.push(id);
        }
        nodes.push(Node {
            parent,
            children: Vec::new(),
            ..n.clone()
        });
    }
    (
        Skeleton {
            nodes,
            polygons: Vec::new(),
            colors: Vec::new(),
        },
        ids,
    )
}

/// The bark of `sk` alone, as `opts` say.
fn bark_of(sk: &Skeleton, alpha: f32, opts: &MeshOptions) -> Result<Mesh, MeshError> {
    let mut o = *opts;
    o.leaves_density = 0;
    Ok(super::build(sk, alpha, &o)?.bark)
}

/// Leaves of level 0 with `opts` (the ABOP polygons apart).
fn leaf_count(sk: &Skeleton, alpha: f32, opts: &MeshOptions) -> u64 {
    super::options::leafy_branches(sk, alpha, opts.leaves_cutoff) * opts.leaves_density as u64
}

/// The leaves of `sk` merged `merge` to one: fewer per branch, then fewer
/// leafy branches, each leaf grown so the area stays; returns the mesh and
/// the merge factor it reached (level-0 leaves per leaf).
fn merged_leaves(
    sk: &Skeleton,
    alpha: f32,
    opts: &MeshOptions,
    leaves0: u64,
    merge: f64,
) -> Result<(Mesh, f64), MeshError> {
    let d = opts.leaves_density;
    let (density, stride) = if d as f64 >= merge {
        ((d as f64 / merge) as u32, 1usize)
    } else {
        (d.min(1), (merge / d.max(1) as f64).ceil() as usize)
    };
    let limit = alpha * opts.leaves_cutoff;
    let mut thinned = sk.clone();
    let mut leafy_seen = 0usize;
    let mut kept_leafy = 0u64;
    for n in &mut thinned.nodes {
        if n.a0 < limit {
            if !leafy_seen.is_multiple_of(stride) {
                // Not leafy in this level.
                n.a0 = f32::MAX;
            } else {
                kept_leafy += 1;
            }
            leafy_seen += 1;
        }
    }
    let leaves = kept_leafy * density as u64;
    let factor = if leaves == 0 {
        1.0
    } else {
        leaves0 as f64 / leaves as f64
    };
    let grow = factor.sqrt() as f32;
    // Polygons: every `pstride`-th, grown about its centroid.
    let pstride = merge.round().max(1.0) as usize;
    let pmerge = sk.polygons.len() as f64 / sk.polygons.len().div_ceil(pstride).max(1) as f64;
    let pgrow = pmerge.sqrt() as f32;
    thinned.polygons = sk
        .polygons
        .iter()
        .step_by(pstride)
        .map(|p| {
            let c = p.vertices.iter().copied().sum::<Vec3>() / p.vertices.len().max(1) as f32;
            let mut q = p.clone();
            for v in &mut q.vertices {
                *v = c + (*v - c) * pgrow;
            }
            q
        })
        .collect();
    let mut mesh = Mesh::default();
    let (cutoff, seed) = (opts.leaves_cutoff, opts.seed);
    match opts.leaves.resolve(opts.model) {
        LeafKind::Cards => {
            let mut cards = opts.cards;
            cards.size = (cards.size * grow).min(super::options::MAX_CARD_SIZE);
            cards.validate()?;
            cards_into(&thinned, alpha, cutoff, density, &cards, seed, &mut mesh);
            about_their_centres(&mut mesh, grow);
        }
        kind => {
            let shape = match kind {
                LeafKind::Squares => LeafShape::Square,
                _ => LeafShape::Triangle,
            };
            // Leaves are `alpha` across; the cutoff scales with alpha too.
            let a = alpha * grow;
            leaves::leaves_into(
                &thinned,
                a,
                cutoff * alpha / a,
                density,
                shape,
                seed,
                &mut mesh,
            );
        }
    }
    if !thinned.polygons.is_empty() {
        leaves::append_polygons(&thinned, &mut mesh);
    }
    // A tree leaved by polygons alone reports theirs.
    let factor = if leaves0 == 0 && !sk.polygons.is_empty() {
        pmerge
    } else {
        factor
    };
    Ok((mesh, factor))
}

/// Moves each card of `mesh` (four vertices, the petiole between the first
/// two) so that, grown `grow` times about its petiole, it is grown about
/// its centre instead: merged leaves stay where the crown was, not a
/// card's length beyond it.
fn about_their_centres(mesh: &mut Mesh, grow: f32) {
    let keep = 1.0 - 1.0 / grow.max(1.0);
    for quad in mesh
        .positions
        .chunks_exact_mut(super::cards::QUAD_VERTICES as usize)
    {
        let petiole = (quad[0] + quad[1]) * 0.5;
        let centre = (quad[0] + quad[1] + quad[2] + quad[3]) * 0.25;
        let shift = (petiole - centre) * keep;
        for p in quad {
            *p += shift;
        }
    }
}

/// Total area of a mesh's triangles.
pub fn area(mesh: &Mesh) -> f64 {
    mesh.triangles()
        .map(|[a, b, c]| {
            let p = |i: u32| mesh.positions[i as usize];
            0.5 * (p(b) - p(a)).cross(p(c) - p(a)).length() as f64
        })
        .sum()
}

/// Columns and rows of the impostor's atlas.
pub const IMPOSTOR_GRID: (u32, u32) = (4, 2);
/// Triangles of the impostor.
pub const IMPOSTOR_TRIANGLES: u32 = 16;
/// The margin around the tree in each view, as a fraction of its extent
/// (keeps each cell's border transparent, so mip levels do not bleed).
const MARGIN: f32 = 0.03;

/// One face of the impostor: what a renderer draws into its atlas cell.
///
/// An orthographic camera at `centre + normal * depth` looking along
/// `-normal` with `up` up sees the rectangle `centre ± right * half.x ±
/// up * half.y`, which is the face's quad; the cell's column and row are
/// in `cell`. The face's texture space is (right, up, normal), so a normal
/// map drawn in that frame is the glTF tangent-space map of the quad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpostorView {
    /// Unit normal of the face, toward its viewer.
    pub normal: Vec3,
    /// Unit direction of the image's columns (+u).
    pub right: Vec3,
    /// Unit direction of the image's top (-v).
    pub up: Vec3,
    /// Centre of the face's rectangle.
    pub centre: Vec3,
    /// Half width and half height of the rectangle.
    pub half: Vec2,
    /// How far the tree reaches from the face along its normal, either way.
    pub depth: f32,
    /// The atlas cell: (column, row), row 0 at the top.
    pub cell: (u32, u32),
}

/// The impostor's cards and the views that draw its atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct Impostor {
    /// The cards: [`IMPOSTOR_TRIANGLES`] triangles, single-sided (each face
    /// its own quad), uvs in the atlas, tangents along `right`.
    pub mesh: Mesh,
    /// One view per face, in the mesh's quad order.
    pub views: Vec<ImpostorView>,
    /// Atlas columns and rows ([`IMPOSTOR_GRID`]).
    pub grid: (u32, u32),
}

/// The impostor of `tree` (its bounds from both meshes): three vertical
/// planes at 0, 60 and 120 degrees through the vertical line through
/// `axis` (the trunk's base: every face then draws the trunk where it
/// stands, and the faces do not show it three times), and a horizontal one
/// at the bounds' middle height, each with two faces.
pub fn impostor(tree: &TreeMesh, axis: Vec3) -> Impostor {
    let points = || tree.bark.positions.iter().chain(&tree.leaves.positions);
    let (lo, hi) = points().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let (lo, hi) = if lo.x <= hi.x {
        (lo, hi)
    } else {
        (Vec3::ZERO, Vec3::ZERO)
    };
    let c = Vec3::new(axis.x, (lo.y + hi.y) * 0.5, axis.z);
    let mut faces: Vec<(Vec3, Vec3, Vec3)> = (0..6)
        .map(|k| {
            let t = (k as f32 * 60.0).to_radians();
            let n = Vec3::new(t.sin(), 0.0, t.cos());
            (n, Vec3::Y.cross(n), Vec3::Y)
        })
        .collect();
    faces.push((Vec3::Y, Vec3::X, Vec3::NEG_Z));
    faces.push((Vec3::NEG_Y, Vec3::X, Vec3::Z));
    let (cols, rows) = IMPOSTOR_GRID;
    let mut mesh = Mesh::default();
    let mut views = Vec::with_capacity(faces.len());
    for (i, (n, right, up)) in faces.into_iter().enumerate() {
        // The tree's extent in the face's frame, about the axis point c.
        let (mut a, mut b, mut depth) = (
            Vec2::splat(f32::INFINITY),
            Vec2::splat(f32::NEG_INFINITY),
            0f32,
        );
        for &p in points() {
            let d = p - c;
            let q = Vec2::new(d.dot(right), d.dot(up));
            (a, b) = (a.min(q), b.max(q));
            depth = depth.max(d.dot(n).abs());
        }
        if a.x > b.x {
            (a, b) = (Vec2::ZERO, Vec2::ZERO);
        }
        let pad =
            (b - a).max(Vec2::splat((b - a).max_element() * 0.05).max(Vec2::splat(1e-3))) * MARGIN;
        let (a, b) = (a - pad, b + pad);
        let centre = c + right * (a.x + b.x) * 0.5 + up * (a.y + b.y) * 0.5;
        let half = (b - a) * 0.5;
        let cell = (i as u32 % cols, i as u32 / cols);
        views.push(ImpostorView {
            normal: n,
            right,
            up,
            centre,
            half,
            depth: depth.max(1e-3),
            cell,
        });
        let first = mesh.vertex_count() as u32;
        // Back-to-back faces of one plane sit a hair apart (no two cards
        // share a vertex).
        let lift = n * (half.max_element() * 1e-4);
        // Counter-clockwise seen from n: (-,-), (+,-), (+,+), (-,+).
        for (sx, sy) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p = centre + lift + right * (sx * half.x) + up * (sy * half.y);
            let uv = Vec2::new(
                (cell.0 as f32 + (sx + 1.0) * 0.5) / cols as f32,
                (cell.1 as f32 + (1.0 - sy) * 0.5) / rows as f32,
            );
            // +u along `right`, +v down the image: w * n x right = -up runs along +v.
            mesh.push_vertex(p, n, uv, Vec4::from((right, -1.0)), [0, 0], [1.0, 0.0]);
        }
        mesh.indices.extend([0, 1, 2, 0, 2, 3].map(|k| first + k));
    }
    Impostor {
        mesh,
        views,
        grid: IMPOSTOR_GRID,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{lsystem, preset, turtle};

    fn tree(name: &str, iterations: u32) -> (Skeleton, f32) {
        let g = preset::get(name).unwrap();
        let d = lsystem::derive(
            &g,
            &lsystem::RewriteOptions::new(iterations, lsystem::Mode::Deterministic),
        )
        .unwrap();
        let sk = turtle::interpret(&d.symbols, &turtle::TurtleParams::of(&g)).unwrap();
        (sk.simplified(0.0), g.alpha as f32)
    }

    #[test]
    fn each_level_is_at_most_a_quarter_of_the_previous_and_keeps_the_leaf_area() {
        let (sk, alpha) = tree("small-tree", 9);
        for opts in [
            MeshOptions::default(),
            MeshOptions::default().with_leaves(LeafKind::Cards),
            MeshOptions::default()
                .with_model(crate::mesh::Model::Rough)
                .with_radial_divisions(8),
        ] {
            let levels = levels(&sk, alpha, &opts, 4).unwrap();
            assert_eq!(levels.len(), 4);
            let area0 = area(&levels[0].mesh.leaves);
            for k in 1..levels.len() {
                let (prev, this) = (&levels[k - 1], &levels[k]);
                assert!(
                    this.triangles() * 4 <= levels[0].triangles() >> (2 * (k - 1)),
                    "level {k}: {} triangles after {}",
                    this.triangles(),
                    prev.triangles()
                );
                let a = area(&this.mesh.leaves);
                assert!(
                    (a / area0 - 1.0).abs() < 0.10,
                    "level {k}: leaf area {a} vs {area0}"
                );
                assert!(this.branches <= prev.branches);
                assert!(crate::mesh::check::check(&this.mesh.bark).boundary_edges == 0);
                // Every joint is a node of the full skeleton.
                let n = sk.len() as u32;
                assert!(this.mesh.bark.joints.iter().all(|j| j[0] < n && j[1] < n));
            }
        }
    }

    #[test]
    fn the_cut_drops_thin_branches_with_their_subtrees() {
        let (sk, _) = tree("small-tree", 7);
        let ranks = Ranks::of(&sk);
        let c = ranks.cuts() / 2;
        let r = ranks.radius_of(c);
        let (p, ids) = pruned(&sk, &kept(&sk, &ranks, c));
        p.check_links().unwrap();
        for (new, &old) in ids.iter().enumerate() {
            let n = &sk.nodes[old as usize];
            assert_eq!(n.p0, p.nodes[new].p0);
            assert!(n.parent.is_none() || n.a0 >= r);
            assert!(n.parent.is_none() || ranks.rank[old as usize] as usize >= c);
            if let Some(parent) = n.parent {
                assert!(ids.contains(&parent.0), "{old}'s parent was dropped");
            }
        }
        assert!(p.len() < sk.len());
    }

    #[test]
    fn branches_of_one_width_go_by_the_size_of_their_subtree() {
        // A binary tree eight deep, every branch 0.05 thick (as an ABOP
        // plant drawn at one width).
        let mut sk = Skeleton::default();
        let root = sk.push(None, Vec3::ZERO, Vec3::Y, 0.05, 0.05);
        let mut tips = vec![(root, Vec3::Y, Vec3::Y)];
        for depth in 1..8 {
            let mut next = Vec::new();
            for (id, at, dir) in tips {
                for side in [-1.0f32, 1.0] {
                    let d = (dir + Vec3::X * side * 0.5).normalize() * 0.8f32.powi(depth);
                    let child = sk.push(Some(id), at, at + d, 0.05, 0.05);
                    next.push((child, at + d, d.normalize()));
                }
            }
            tips = next;
        }
        let opts = MeshOptions::default();
        let levels = levels(&sk, 0.1, &opts, 2).unwrap();
        let l1 = &levels[1];
        assert!(l1.triangles() * 4 <= levels[0].triangles());
        // Not cut down to the trunk: the tips went, the limbs stayed.
        assert!(
            l1.branches > 10 && (l1.branches as usize) < sk.len(),
            "{}",
            l1.branches
        );
        assert_eq!(l1.cut_radius, 0.05);
    }

    #[test]
    fn impostor_faces_cover_the_tree_in_their_cells() {
        let (sk, alpha) = tree("small-tree", 7);
        let t = crate::mesh::build(&sk, alpha, &MeshOptions::default()).unwrap();
        let imp = impostor(&t, sk.nodes[0].p0);
        assert_eq!(imp.mesh.triangle_count() as u32, IMPOSTOR_TRIANGLES);
        // The tangents are the uv frame's (the normal map's convention).
        for (t, u) in imp
            .mesh
            .tangents
            .iter()
            .zip(crate::mesh::tangents::from_uvs(&imp.mesh))
        {
            assert!(
                (t.truncate() - u.truncate()).length() < 1e-4 && t.w == u.w,
                "{t} vs {u}"
            );
        }
        assert_eq!(imp.views.len(), 8);
        let mut cells: Vec<_> = imp.views.iter().map(|v| v.cell).collect();
        cells.sort();
        cells.dedup();
        assert_eq!(cells.len(), 8, "each face its own cell");
        for (i, v) in imp.views.iter().enumerate() {
            assert!(
                (v.right.cross(v.up) - v.normal).length() < 1e-5,
                "right-handed frame"
            );
            // Every tree point projects inside the face's rectangle.
            for &p in t.bark.positions.iter().chain(&t.leaves.positions) {
                let d = p - v.centre;
                assert!(d.dot(v.right).abs() <= v.half.x * 1.0001);
                assert!(d.dot(v.up).abs() <= v.half.y * 1.0001);
                assert!(d.dot(v.normal).abs() <= v.depth * 1.0001 + 1e-3);
            }
            // The quad faces its normal (counter-clockwise seen from it).
            let q = &imp.mesh.indices[6 * i..6 * i + 3];
            let p = |k: u32| imp.mesh.positions[k as usize];
            let face = (p(q[1]) - p(q[0])).cross(p(q[2]) - p(q[0]));
            assert!(face.dot(v.normal) > 0.0);
            for k in 0..4 {
                let uv = imp.mesh.uvs[4 * i + k];
                let (c, r) = v.cell;
                assert!(uv.x >= c as f32 / 4.0 && uv.x <= (c + 1) as f32 / 4.0);
                assert!(uv.y >= r as f32 / 2.0 && uv.y <= (r + 1) as f32 / 2.0);
            }
        }
    }

    #[test]
    fn a_bark_fitted_to_a_vertex_budget_keeps_it_and_its_joints() {
        let (sk, alpha) = tree("small-tree", 9);
        let opts = MeshOptions::default();
        let full = crate::mesh::build(&sk, alpha, &opts).unwrap().bark;
        for budget in [full.vertex_count() as u64 / 4, 2_000, 1] {
            let (bark, cut, branches) = fit_bark(&sk, alpha, &opts, budget).unwrap();
            assert!(cut > 0.0 && (branches as usize) < sk.len());
            let roots_only = branches == 1;
            assert!(
                bark.vertex_count() as u64 <= budget || roots_only,
                "{budget}"
            );
            assert_eq!(crate::mesh::check::check(&bark).boundary_edges, 0);
            assert!(bark.joints.iter().all(|j| (j[0] as usize) < sk.len()));
        }
        let (all, cut, _) = fit_bark(&sk, alpha, &opts, u64::MAX).unwrap();
        assert_eq!((all.vertex_count(), cut), (full.vertex_count(), 0.0));
    }

    #[test]
    fn a_level_count_out_of_range_is_refused() {
        let (sk, alpha) = tree("small-tree", 3);
        for n in [0, MAX_LEVELS + 1] {
            let e = levels(&sk, alpha, &MeshOptions::default(), n).unwrap_err();
            assert!(e.to_string().contains("levels"), "{e}");
        }
    }
}
