//! Skins an engine accepts: a skeleton's nodes merged into at most N bones
//! and the clip re-fitted to them, each node's vertices blended over two.
//!
//! The tree is cut into connected clusters by motion: a node merged into
//! its parent's cluster can take its uncut subtree at most its largest turn
//! from rest over the clip times the subtree's reach away from where the
//! cluster puts it, on top of the subtree's own such stray; a node is cut
//! where that bound passes a tolerance, and the smallest tolerance that
//! gives at most N clusters is found by bisection. So the stiff trunk and
//! whole still chains follow one bone and the swinging tips get their own.
//! A bone sits at its cluster root's rest `p0`, is named after that node,
//! and hangs under the bone of the root's parent. Each frame, its rigid
//! transform starts as the least-squares fit to where the per-node skin
//! puts the vertices that follow its nodes (the nodes moved by forward
//! kinematics from the clip), re-fitted twice with each node weighed by how
//! far its box strays from the fit (the largest error is what shows).
//!
//! A rigid partition cannot follow twigs that swing each its own way (a
//! twig sharing a bone leaves its leaves behind), so the skin then blends,
//! as a skinning decomposition does (Le and Deng 2012, "Smooth Skinning
//! Decomposition with Rigid Bones"), by alternating a few rounds of:
//!
//! - (a) per node, a second bone and its weight `w` (its cluster's bone
//!   keeping `1 - w`): the node's squared error over the whole clip is a
//!   quadratic in `w` for each candidate bone, so the least-squares weight
//!   clamped to [0, 1] and the candidate that lowers the error most are
//!   found in closed form. The candidates are the bones the node, its
//!   parent and its children blend now, and the nearest of its cluster's
//!   parent, sibling and child bones (a twig blends its branch with a
//!   neighbouring twig's bone that swings the right way);
//! - (b) per frame, each bone in turn re-fitted rigidly given the weights
//!   and the other bones (the nodes' targets less the other bone's share,
//!   by Horn's method, SSDR's per-bone update), with the same two re-fits
//!   weighing up the nodes that stray most. What a bone gathers from its
//!   nodes does not depend on the other bones but through one sum per
//!   blended pair of bones, so a Gauss-Seidel sweep costs a pass over the
//!   bones and pairs, and four sweeps per fit are cheap (one converges too
//!   slowly where twigs blend each other's bones).
//!
//! The rounds before the last fit every fourth frame (the weights are one
//! per node for the whole clip, and a quarter of its frames chooses them as
//! well), the last every frame from its sampled neighbours' bones.
//!
//! Two bones per node, not more: a vertex follows two nodes, so four bones
//! at most, what `JOINTS_0`/`WEIGHTS_0` hold, with no second set of
//! attributes for engines to skip. The node's cluster's bone stays first so
//! the clusters stay the connected partition the bones are named after and
//! hang in; the second bone is where the node's residual goes.
//!
//! Each step lowers its least-squares objective, the bones stay rigid (so
//! they keep their hierarchy and are written as rotations and translations
//! relative to their parent bones), the weights are non-negative and two
//! per node (a vertex follows at most two nodes, so at most four bones, as
//! `JOINTS_0`/`WEIGHTS_0` hold), and everything is computed from each
//! node's vertex moments: a frame costs a few passes over the nodes, not
//! the vertices. [`rig_error`] measures the result against the per-node
//! animation, skinned as the exported file plays it ([`Rig::skin`]).

use super::animated::Clip;
use crate::mesh::TreeMesh;
use crate::skeleton::Skeleton;
use glam::{DMat3, DQuat, DVec3, Quat, Vec3};

/// Bytes a [`Rig`] holds per bone and frame (a rotation and a translation).
pub const RIG_BYTES_PER_BONE_FRAME: u64 = 28;
/// Bytes making a [`Rig`] holds per frame beyond its bones' (the lists of
/// its rotations and translations).
pub const RIG_BYTES_PER_FRAME: u64 = 48;
/// Bytes making a [`Rig`] holds per skeleton node at most: its two bones
/// and weights (16), its vertex moments and box (128), its candidate bones
/// and their sums (32 + 128), for one frame its pose (28), its motion and
/// moved moments (96 + 96), its weight in the re-fit and its stray (16);
/// its blended pair, twice while the pairs are rebuilt, with the sort's
/// list (52), and the pair's sums (104; there are at most as many pairs
/// as nodes).
pub const RIG_BYTES_PER_NODE: u64 = 16 + 128 + 32 + 128 + 28 + 96 + 96 + 16 + 52 + 104;
/// Bytes making a [`Rig`] holds per bone beyond its clip: its motion in one
/// frame (96), its sums (128), its pairs' list twice (16), its neighbours
/// (40), its root node and parent bone (24, counted twice for the lists'
/// growth).
pub const RIG_BYTES_PER_BONE: u64 = 96 + 128 + 16 + 40 + 48;

/// Bytes that [`rig`] holds for `nodes` nodes merged into at most
/// `max_joints` bones over `frames` frames.
pub fn rig_bytes(nodes: usize, max_joints: usize, frames: usize) -> u64 {
    let bones = max_joints.min(nodes) as u64;
    let frames = frames as u64;
    (bones * frames)
        .saturating_mul(RIG_BYTES_PER_BONE_FRAME)
        .saturating_add(frames * RIG_BYTES_PER_FRAME)
        .saturating_add(nodes as u64 * RIG_BYTES_PER_NODE)
        .saturating_add(bones * RIG_BYTES_PER_BONE)
}

/// Bones merged from skeleton nodes, with their re-fitted clip.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// Each bone's root node (parents before children).
    pub roots: Vec<usize>,
    /// Each bone's parent bone.
    pub parents: Vec<Option<usize>>,
    /// Each skeleton node's two bones and their weights (non-negative,
    /// summing to 1): first its cluster's bone (a bone's cluster is
    /// connected: its root node and the nodes under it that share its
    /// bone), then the bone blended in (the cluster's own, at weight 0,
    /// when none is).
    pub influences: Vec<[(u32, f32); 2]>,
    /// `rotations[frame][bone]`: the bone's rotation relative to its parent bone.
    pub rotations: Vec<Vec<Quat>>,
    /// `translations[frame][bone]`: its translation relative to its parent
    /// bone (the root bones': in the tree's frame).
    pub translations: Vec<Vec<Vec3>>,
}

/// Why a rig could not be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RigError {
    /// Fewer bones allowed than the skeleton has roots.
    #[error(
        "--max-joints {max}: the skeleton has {roots} roots, and each needs a bone of its own"
    )]
    TooFewJoints {
        /// The bones allowed.
        max: usize,
        /// The skeleton's roots.
        roots: usize,
    },
    /// The clip does not fit the skeleton.
    #[error("the clip has frames without {nodes} rotations")]
    Clip {
        /// Nodes in the skeleton.
        nodes: usize,
    },
}

/// Every node's world rotation and rest-to-now position of its `p0` in one
/// frame of `rotations` (relative to each parent), as the per-node skin
/// moves them: joint `i`'s world transform takes `x` to `R_i (x - p0_i) + p_i`.
pub fn world_pose(skeleton: &Skeleton, rotations: &[Quat]) -> (Vec<Quat>, Vec<Vec3>) {
    let n = skeleton.len();
    let mut rot = vec![Quat::IDENTITY; n];
    let mut pos = vec![Vec3::ZERO; n];
    for (i, node) in skeleton.nodes.iter().enumerate() {
        let q = rotations[i].normalize();
        match node.parent {
            Some(p) => {
                let p = p.index();
                rot[i] = (rot[p] * q).normalize();
                pos[i] = pos[p] + rot[p] * (node.p0 - skeleton.nodes[p].p0);
            }
            None => {
                rot[i] = q;
                pos[i] = node.p0;
            }
        }
    }
    (rot, pos)
}

/// Which nodes start a cluster when no vertex may stray more than `tol`
/// from its cluster root's motion (roots always start one). A node merged
/// into its parent's cluster moves its whole uncut subtree by at most its
/// `swing` (largest angle from rest over the clip) times the subtree's
/// reach from its `p0` (the farthest corner of the subtree's box), on top
/// of the subtree's own deviation: a node is cut where that sum passes
/// `tol`. Also returns each node's sum (0 for the roots).
fn cuts(
    skeleton: &Skeleton,
    swing: &[f32],
    boxes: &[(Vec3, Vec3)],
    tol: f32,
) -> (Vec<bool>, Vec<f32>) {
    let n = skeleton.len();
    let mut boxes = boxes.to_vec();
    let mut dev = vec![0f32; n];
    let mut cut = vec![false; n];
    let mut sums = vec![0f32; n];
    // Children come after parents: a backward pass sees subtrees first.
    for i in (0..n).rev() {
        let node = &skeleton.nodes[i];
        let Some(p) = node.parent else {
            cut[i] = true;
            continue;
        };
        let (lo, hi) = boxes[i];
        let reach = (lo - node.p0).abs().max((hi - node.p0).abs()).length();
        let d = dev[i] + swing[i] * reach;
        sums[i] = d;
        if d > tol {
            cut[i] = true;
        } else {
            let p = p.index();
            dev[p] = dev[p].max(d);
            boxes[p] = (boxes[p].0.min(lo), boxes[p].1.max(hi));
        }
    }
    (cut, sums)
}

/// The angle of rotation `q`, radians in [0, pi].
fn turn(q: Quat) -> f32 {
    // From the vector part: acos of w loses small angles in f32.
    2.0 * q.xyz().length().atan2(q.w.abs())
}

/// Merges the nodes of `skeleton` into at most `max_joints` bones and fits
/// each bone's motion in `clip` to the motion of the vertices of `tree`
/// that follow its nodes (`max_joints` at least the number of roots; a
/// skeleton within it keeps one bone per node).
pub fn rig(
    skeleton: &Skeleton,
    tree: &TreeMesh,
    clip: &Clip,
    max_joints: usize,
) -> Result<Rig, RigError> {
    let n = skeleton.len();
    if clip.rotations.iter().any(|r| r.len() != n) {
        return Err(RigError::Clip { nodes: n });
    }
    let roots = skeleton.roots().count();
    if max_joints < roots {
        return Err(RigError::TooFewJoints {
            max: max_joints,
            roots,
        });
    }
    let moments = Moments::of(skeleton, tree);
    let cut = if max_joints >= n {
        vec![true; n]
    } else {
        // Each node's largest turn from rest over the clip.
        let mut swing = vec![0f32; n];
        for frame in &clip.rotations {
            for (s, q) in swing.iter_mut().zip(frame) {
                *s = s.max(turn(*q));
            }
        }
        let count = |tol| {
            let (cut, _) = cuts(skeleton, &swing, &moments.boxes, tol);
            cut.iter().filter(|&&c| c).count()
        };
        // The smallest tolerance with at most max_joints clusters (the
        // largest sum with nothing cut but the roots cuts only the
        // roots), by bisection.
        let (_, loosest) = cuts(skeleton, &swing, &moments.boxes, f32::INFINITY);
        let (mut lo, mut hi) = (0f32, loosest.iter().copied().fold(0f32, f32::max));
        for _ in 0..64 {
            let mid = 0.5 * (lo + hi);
            if count(mid) <= max_joints {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let (mut cut, _) = cuts(skeleton, &swing, &moments.boxes, hi);
        // Nodes of equal sums (a regular tree has many) are cut together,
        // so the count can jump past max_joints between two tolerances:
        // the bones left are given to the nodes the tighter one cuts too,
        // largest sums first.
        let (tighter, sums) = cuts(skeleton, &swing, &moments.boxes, lo);
        let mut extra: Vec<usize> = (0..n).filter(|&i| tighter[i] && !cut[i]).collect();
        extra.sort_by(|&a, &b| sums[b].total_cmp(&sums[a]));
        let left = max_joints - cut.iter().filter(|&&c| c).count();
        for i in extra.into_iter().take(left) {
            cut[i] = true;
        }
        cut
    };
    let mut cluster = vec![0u32; n];
    let mut root_nodes = Vec::new();
    let mut parents = Vec::new();
    for (i, node) in skeleton.nodes.iter().enumerate() {
        if cut[i] {
            parents.push(node.parent.map(|p| cluster[p.index()] as usize));
            cluster[i] = root_nodes.len() as u32;
            root_nodes.push(i);
        } else {
            let p = node
                .parent
                .expect("only roots lack a parent, and they are cut");
            cluster[i] = cluster[p.index()];
        }
    }
    drop(cut);
    let bones = root_nodes.len();
    let mut influences: Vec<[(u32, f32); 2]> =
        cluster.iter().map(|&b| [(b, 1.0), (b, 0.0)]).collect();
    drop(cluster);
    let frames = clip.rotations.len();
    // While fitting, each bone's world motion `x -> R x + t` per frame.
    let mut rotations = vec![vec![Quat::IDENTITY; bones]; frames];
    let mut translations = vec![vec![Vec3::ZERO; bones]; frames];
    let mut work = Work::new(n, bones);
    let mut pairs = Pairs::new(&influences, bones);
    work.pairs(pairs.len());
    let blending = bones < n;
    let near = blending.then(|| Neighbours::of(skeleton, &parents, &root_nodes));
    let slots = if blending { n } else { 0 };
    let mut candidates = vec![[NONE; CANDIDATES]; slots];
    let mut sums = vec![[(0f64, 0f64); CANDIDATES]; slots];
    // Round 0 fits the clusters' bones rigidly to their nodes; each later
    // round first (a) picks every node's blend from the sums the round
    // before gathered, then (b) re-fits the bones given the blends,
    // frame by frame, gathering the next round's sums with them.
    for round in 0..=ROUNDS {
        if round > 0 {
            for (k, inf) in influences.iter_mut().enumerate() {
                *inf = best_blend(inf[0].0, &candidates[k], &sums[k]);
            }
            pairs = Pairs::new(&influences, bones);
            work.pairs(pairs.len());
        }
        let last = round == ROUNDS || !blending;
        let gather = !last;
        if gather {
            if let Some(near) = &near {
                for (k, c) in candidates.iter_mut().enumerate() {
                    *c = near.candidates(skeleton, &influences, k);
                }
            }
            sums.fill([(0.0, 0.0); CANDIDATES]);
        }
        let refits = if round == 0 || last {
            FINAL_REFITS
        } else {
            ROUND_REFITS
        };
        for (k, frame) in clip.rotations.iter().enumerate() {
            let sampled = k % ROUND_STRIDE == 0 || k + 1 == frames;
            if !(last || sampled) {
                continue;
            }
            work.pose(skeleton, &moments, frame);
            if round == 0 {
                work.fit.fill((DMat3::IDENTITY, DVec3::ZERO));
            } else if sampled {
                work.load(&rotations[k], &translations[k]);
            } else {
                // Between two sampled frames (the one before already
                // re-fitted), from where they have the bones.
                let k0 = k - k % ROUND_STRIDE;
                let k1 = (k0 + ROUND_STRIDE).min(frames - 1);
                let u = if k1 > k0 {
                    (k - k0) as f32 / (k1 - k0) as f32
                } else {
                    0.0
                };
                work.load_between(
                    (&rotations[k0], &translations[k0]),
                    (&rotations[k1], &translations[k1]),
                    u,
                );
            }
            work.fit_frame(&moments, &influences, &pairs, refits);
            work.store(&mut rotations[k], &mut translations[k]);
            if gather {
                work.blend_sums(&moments, &influences, &candidates, &mut sums);
            }
        }
        if last {
            break;
        }
    }
    drop(work);
    drop(pairs);
    // Relative to the parent bone: the rotation, and the joint's (the root
    // node's p0's) offset in the parent's frame.
    let rest: Vec<DVec3> = root_nodes
        .iter()
        .map(|&r| skeleton.nodes[r].p0.as_dvec3())
        .collect();
    let mut world = vec![(Quat::IDENTITY, Vec3::ZERO); bones];
    for (rot, tr) in rotations.iter_mut().zip(&mut translations) {
        for b in 0..bones {
            let r = rot[b].as_dquat();
            world[b] = (rot[b], (r * rest[b] + tr[b].as_dvec3()).as_vec3());
        }
        for b in 0..bones {
            let (r, p) = world[b];
            (rot[b], tr[b]) = match parents[b] {
                Some(pb) => {
                    let (pr, pp) = world[pb];
                    let inv = pr.inverse();
                    ((inv * r).normalize(), inv * (p - pp))
                }
                None => (r, p),
            };
        }
    }
    Ok(Rig {
        roots: root_nodes,
        parents,
        influences,
        rotations,
        translations,
    })
}

/// Rounds of choosing the blends and re-fitting the bones.
const ROUNDS: usize = 4;
/// Re-fits per frame of the first fit and the last, each weighing every
/// node by its stray so far.
const FINAL_REFITS: usize = 2;
/// The rounds before the last fit every this many frames and the last
/// frame (the blends, constant over the clip, are chosen on those); the
/// last round fits every frame, the others starting from their sampled
/// neighbours' bones.
const ROUND_STRIDE: usize = 4;
/// Re-fits per frame in the rounds between.
const ROUND_REFITS: usize = 2;
/// Sweeps over the bones per fit (each bone fitted given the others).
const SWEEPS: usize = 4;
/// The weight a node that follows its bone exactly keeps in a re-fit
/// (relative to the node that strays most).
const REWEIGH_FLOOR: f64 = 1e-3;
/// Bones a node may blend in that are tried per round.
const CANDIDATES: usize = 8;
/// No candidate.
const NONE: u32 = u32::MAX;
/// A blend weight below this is none (and one above 1 minus it is all).
const LEAST_WEIGHT: f64 = 1e-3;

/// `x -> R x + t`.
type Motion = (DMat3, DVec3);

/// One frame's state of the fit: every node's motion in the per-node skin,
/// every bone's fitted motion, and the re-fit's weights.
struct Work {
    motion: Vec<Motion>,
    /// Per node, what its vertices moved by its motion `(R, t)` add to a
    /// fit at full weight: the moved first moment `R s + m t` and the cross
    /// moment `S R^T + s t^T`.
    moved: Vec<(DVec3, DMat3)>,
    fit: Vec<Motion>,
    factor: Vec<f64>,
    worst: Vec<f64>,
    /// Per bone, [`Work::gather`]'s weight, rest and moved first moments
    /// and cross moment.
    bone_sums: Vec<(f64, DVec3, DVec3, DMat3)>,
    /// Per blended pair of bones, [`Work::gather`]'s second and first
    /// moments and weight.
    pair_sums: Vec<(DMat3, DVec3, f64)>,
}

impl Work {
    fn new(nodes: usize, bones: usize) -> Work {
        Work {
            motion: Vec::with_capacity(nodes),
            moved: Vec::with_capacity(nodes),
            fit: vec![(DMat3::IDENTITY, DVec3::ZERO); bones],
            factor: vec![1.0; nodes],
            worst: vec![0.0; nodes],
            bone_sums: vec![(0.0, DVec3::ZERO, DVec3::ZERO, DMat3::ZERO); bones],
            pair_sums: Vec::new(),
        }
    }

    /// The nodes' motions in the frame of `rotations`.
    fn pose(&mut self, skeleton: &Skeleton, moments: &Moments, rotations: &[Quat]) {
        let (rot, pos) = world_pose(skeleton, rotations);
        self.motion.clear();
        self.motion
            .extend(skeleton.nodes.iter().enumerate().map(|(k, nd)| {
                let r = DMat3::from_quat(rot[k].as_dquat());
                (r, pos[k].as_dvec3() - r * nd.p0.as_dvec3())
            }));
        self.moved.clear();
        self.moved
            .extend(self.motion.iter().enumerate().map(|(k, &(r, t))| {
                let (m, s) = (moments.mass[k], moments.first[k]);
                (
                    r * s + m * t,
                    moments.second[k] * r.transpose() + outer(s, t),
                )
            }));
    }

    fn load(&mut self, rot: &[Quat], tr: &[Vec3]) {
        for ((f, r), t) in self.fit.iter_mut().zip(rot).zip(tr) {
            *f = (DMat3::from_quat(r.as_dquat()), t.as_dvec3());
        }
    }

    fn load_between(&mut self, a: (&[Quat], &[Vec3]), b: (&[Quat], &[Vec3]), u: f32) {
        for (b_, f) in self.fit.iter_mut().enumerate() {
            let (qa, qb) = (a.0[b_], b.0[b_]);
            let qb = if qa.dot(qb) < 0.0 { -qb } else { qb };
            let q = (qa * (1.0 - u) + qb * u).normalize();
            let t = a.1[b_].lerp(b.1[b_], u);
            *f = (DMat3::from_quat(q.as_dquat()), t.as_dvec3());
        }
    }

    fn store(&self, rot: &mut [Quat], tr: &mut [Vec3]) {
        for ((&(r, t), ro), to) in self.fit.iter().zip(rot).zip(tr) {
            *ro = DQuat::from_mat3(&r).normalize().as_quat();
            *to = t.as_vec3();
        }
    }

    /// Node `k`'s motion in the blended skin.
    fn blended(&self, inf: &[(u32, f32); 2]) -> Motion {
        let [(a, wa), (c, wc)] = *inf;
        let (ra, ta) = self.fit[a as usize];
        if a == c || wc <= 0.0 {
            return (ra, ta);
        }
        let (rc, tc) = self.fit[c as usize];
        let (wa, wc) = (wa as f64, wc as f64);
        (ra * wa + rc * wc, ta * wa + tc * wc)
    }

    /// Fits the bones to the nodes' motions given the blends, then re-fits
    /// `refits` times weighing up the nodes whose boxes stray most (least
    /// squares spreads the error; the largest is what shows).
    fn fit_frame(
        &mut self,
        moments: &Moments,
        influences: &[[(u32, f32); 2]],
        pairs: &Pairs,
        refits: usize,
    ) {
        self.factor.fill(1.0);
        self.gather(moments, influences, pairs);
        self.solve(pairs);
        for _ in 0..refits {
            for (k, inf) in influences.iter().enumerate() {
                let (r, t) = self.blended(inf);
                let (rk, tk) = self.motion[k];
                self.worst[k] = stray(&moments.boxes[k], r - rk, t - tk);
            }
            let top = self
                .worst
                .iter()
                .copied()
                .fold(0f64, f64::max)
                .max(f64::MIN_POSITIVE);
            for (f, w) in self.factor.iter_mut().zip(&self.worst) {
                *f *= REWEIGH_FLOOR + (w / top).powi(2);
            }
            self.gather(moments, influences, pairs);
            self.solve(pairs);
        }
    }

    /// Sizes the sums per blended pair of bones.
    fn pairs(&mut self, pairs: usize) {
        self.pair_sums.clear();
        self.pair_sums
            .resize(pairs, (DMat3::ZERO, DVec3::ZERO, 0.0));
    }

    /// The sums the bones' fits need that do not depend on the bones: node
    /// `k` with weight `x` on bone `b` and `y = 1 - x` on bone `o` asks for
    /// `x B v = T_k v - y T_o v` for each vertex `v`, weighed by `f_k`:
    /// bone `b` gathers `f x² m`, `f x² s` and `f x` times the node's moved
    /// moments, and the pair `(b, o)` gathers `f x y` times its moments
    /// `S`, `s` and `m` (what `T_o` takes off, once `T_o` is known).
    fn gather(&mut self, moments: &Moments, influences: &[[(u32, f32); 2]], pairs: &Pairs) {
        self.bone_sums
            .fill((0.0, DVec3::ZERO, DVec3::ZERO, DMat3::ZERO));
        for p in &mut self.pair_sums {
            *p = (DMat3::ZERO, DVec3::ZERO, 0.0);
        }
        for (k, inf) in influences.iter().enumerate() {
            let f = self.factor[k];
            let (m, s) = (moments.mass[k], moments.first[k]);
            let (mk, ck) = self.moved[k];
            let [(a, wa), (c, wc)] = *inf;
            let mut add = |b: u32, x: f64| {
                let e = &mut self.bone_sums[b as usize];
                let fx = f * x;
                e.0 += fx * x * m;
                e.1 += (fx * x) * s;
                e.2 += fx * mk;
                e.3 += ck * fx;
            };
            if a == c {
                add(a, 1.0);
                continue;
            }
            let (wa, wc) = (wa as f64, wc as f64);
            if wa > 0.0 {
                add(a, wa);
            }
            if wc > 0.0 {
                add(c, wc);
            }
            let p = pairs.of[k];
            if p != NONE {
                let fxy = f * wa * wc;
                let e = &mut self.pair_sums[p as usize];
                e.0 += moments.second[k] * fxy;
                e.1 += fxy * s;
                e.2 += fxy * m;
            }
        }
    }

    /// Each bone in turn, the rigid motion that best takes its nodes'
    /// vertices where the per-node skin puts them, the other bones blended
    /// in held (by Horn's method, from [`Work::gather`]'s sums; a bone
    /// without nodes keeps its motion); a few sweeps.
    fn solve(&mut self, pairs: &Pairs) {
        let sweeps = if pairs.is_empty() { 1 } else { SWEEPS };
        for _ in 0..sweeps {
            for b in 0..self.fit.len() {
                let (mass, first, mut moved, mut cross) = self.bone_sums[b];
                for &p in pairs.of_bone(b) {
                    let (x, y) = pairs.bones[p as usize];
                    let o = if x as usize == b { y } else { x };
                    let (ro, to) = self.fit[o as usize];
                    let (ss, s, m) = self.pair_sums[p as usize];
                    moved -= ro * s + m * to;
                    cross -= ss * ro.transpose() + outer(s, to);
                }
                if mass > 0.0 {
                    let (c, c2) = (first / mass, moved / mass);
                    let h = cross - mass * outer(c, c2);
                    let r = best_rotation(&h);
                    self.fit[b] = (r, c2 - r * c);
                }
            }
        }
    }

    /// Adds this frame's terms of each node's blend error over the clip per
    /// candidate bone: blending candidate `c` in at weight `w` changes node
    /// `k`'s error by `2 w α + w² β`, with `α = <D, E>` and `β = <D, D>`,
    /// `E = T_a - T_k` its error on its cluster's bone `a`, `D = T_c - T_a`,
    /// and `<X, Y>` the sum over its vertices of `X v · Y v` (from its moments).
    fn blend_sums(
        &self,
        moments: &Moments,
        influences: &[[(u32, f32); 2]],
        candidates: &[[u32; CANDIDATES]],
        sums: &mut [[(f64, f64); CANDIDATES]],
    ) {
        for (k, (cands, sum)) in candidates.iter().zip(sums.iter_mut()).enumerate() {
            let a = influences[k][0].0 as usize;
            let (ra, ta) = self.fit[a];
            let (rk, tk) = self.motion[k];
            let e = (ra - rk, ta - tk);
            let (m, s, ss) = (moments.mass[k], moments.first[k], &moments.second[k]);
            let es = e.0 * s;
            for (&c, (alpha, beta)) in cands.iter().zip(sum.iter_mut()) {
                if c == NONE {
                    break;
                }
                let (rc, tc) = self.fit[c as usize];
                let d = (rc - ra, tc - ta);
                let ds = d.0 * s;
                *alpha += quadratic(ss, &d.0, &e.0) + ds.dot(e.1) + es.dot(d.1) + m * d.1.dot(e.1);
                *beta += quadratic(ss, &d.0, &d.0) + 2.0 * ds.dot(d.1) + m * d.1.dot(d.1);
            }
        }
    }
}

/// `tr(X S Y^T)` for a symmetric `S`: the sum of `S_ij (x_i · y_j)` over
/// the columns `x_i`, `y_j` of `X`, `Y`.
fn quadratic(ss: &DMat3, x: &DMat3, y: &DMat3) -> f64 {
    let (x0, x1, x2) = (x.x_axis, x.y_axis, x.z_axis);
    let (y0, y1, y2) = (y.x_axis, y.y_axis, y.z_axis);
    let (s0, s1, s2) = (ss.x_axis, ss.y_axis, ss.z_axis);
    s0.x * x0.dot(y0)
        + s1.y * x1.dot(y1)
        + s2.z * x2.dot(y2)
        + s1.x * (x0.dot(y1) + x1.dot(y0))
        + s2.x * (x0.dot(y2) + x2.dot(y0))
        + s2.y * (x1.dot(y2) + x2.dot(y1))
}

/// The blend of cluster bone `a` and the candidate that lowers the error
/// most (from [`Work::blend_sums`]), its weight the least-squares one
/// clamped to [0, 1].
fn best_blend(
    a: u32,
    cands: &[u32; CANDIDATES],
    sums: &[(f64, f64); CANDIDATES],
) -> [(u32, f32); 2] {
    let mut best = (0f64, a, 0f64);
    for (&c, &(alpha, beta)) in cands.iter().zip(sums) {
        if c == NONE {
            break;
        }
        if beta > 0.0 {
            let w = (-alpha / beta).clamp(0.0, 1.0);
            let gain = 2.0 * w * alpha + w * w * beta;
            if gain < best.0 {
                best = (gain, c, w);
            }
        }
    }
    let (_, c, w) = best;
    if w < LEAST_WEIGHT {
        [(a, 1.0), (a, 0.0)]
    } else if w > 1.0 - LEAST_WEIGHT {
        [(a, 0.0), (c, 1.0)]
    } else {
        [(a, (1.0 - w) as f32), (c, w as f32)]
    }
}

/// Per bone, its child bones; and the bones a node may blend in.
struct Neighbours {
    start: Vec<u32>,
    children: Vec<u32>,
    parents: Vec<Option<usize>>,
    at: Vec<Vec3>,
}

impl Neighbours {
    fn of(skeleton: &Skeleton, parents: &[Option<usize>], roots: &[usize]) -> Neighbours {
        let bones = parents.len();
        let mut start = vec![0u32; bones + 1];
        for p in parents.iter().flatten() {
            start[p + 1] += 1;
        }
        for b in 0..bones {
            start[b + 1] += start[b];
        }
        let mut children = vec![0u32; start[bones] as usize];
        let mut fill = start.clone();
        for (b, p) in parents.iter().enumerate() {
            if let Some(p) = p {
                children[fill[*p] as usize] = b as u32;
                fill[*p] += 1;
            }
        }
        Neighbours {
            start,
            children,
            parents: parents.to_vec(),
            at: roots.iter().map(|&r| skeleton.nodes[r].p0).collect(),
        }
    }

    fn children(&self, b: usize) -> &[u32] {
        &self.children[self.start[b] as usize..self.start[b + 1] as usize]
    }

    /// The bones node `k` may blend in besides its cluster's: the one it
    /// blends in now, those its parent and children follow, then the
    /// nearest (from their joints) of its cluster's parent, sibling and
    /// child bones.
    fn candidates(
        &self,
        skeleton: &Skeleton,
        influences: &[[(u32, f32); 2]],
        k: usize,
    ) -> [u32; CANDIDATES] {
        let a = influences[k][0].0;
        let mut out = [NONE; CANDIDATES];
        let mut len = 0;
        let mut push = |b: u32, out: &mut [u32; CANDIDATES]| {
            if b != a && len < CANDIDATES && !out[..len].contains(&b) {
                out[len] = b;
                len += 1;
            }
        };
        let node = &skeleton.nodes[k];
        let follows = |i: usize| {
            let [(b, _), (c, wc)] = influences[i];
            [Some(b), (wc > 0.0).then_some(c)].into_iter().flatten()
        };
        for b in follows(k) {
            push(b, &mut out);
        }
        for i in node.parent.iter().chain(&node.children) {
            for b in follows(i.index()) {
                push(b, &mut out);
            }
        }
        let mid = 0.5 * (node.p0 + node.p1);
        let mut near = [(f32::INFINITY, NONE); CANDIDATES];
        let a = a as usize;
        let parent = self.parents[a];
        let around = parent
            .map(|p| p as u32)
            .into_iter()
            .chain(
                parent
                    .into_iter()
                    .flat_map(|p| self.children(p).iter().copied()),
            )
            .chain(self.children(a).iter().copied());
        for b in around {
            let d = (self.at[b as usize] - mid).length_squared();
            if d < near[CANDIDATES - 1].0 {
                let mut i = CANDIDATES - 1;
                while i > 0 && near[i - 1].0 > d {
                    near[i] = near[i - 1];
                    i -= 1;
                }
                near[i] = (d, b);
            }
        }
        for (_, b) in near {
            if b != NONE {
                push(b, &mut out);
            }
        }
        out
    }
}

/// The pairs of bones that nodes blend: per node its pair (or [`NONE`]),
/// per pair its two bones, and per bone its pairs.
struct Pairs {
    of: Vec<u32>,
    bones: Vec<(u32, u32)>,
    start: Vec<u32>,
    list: Vec<u32>,
}

impl Pairs {
    fn new(influences: &[[(u32, f32); 2]], bones: usize) -> Pairs {
        let mut of = vec![NONE; influences.len()];
        let mut blended: Vec<(u32, u32, u32)> = influences
            .iter()
            .enumerate()
            .filter(|(_, inf)| inf[0].0 != inf[1].0 && inf[0].1 > 0.0 && inf[1].1 > 0.0)
            .map(|(k, inf)| {
                let (a, c) = (inf[0].0, inf[1].0);
                (a.min(c), a.max(c), k as u32)
            })
            .collect();
        blended.sort_unstable();
        let mut pair_bones: Vec<(u32, u32)> = Vec::new();
        for &(a, c, k) in &blended {
            if pair_bones.last() != Some(&(a, c)) {
                pair_bones.push((a, c));
            }
            of[k as usize] = pair_bones.len() as u32 - 1;
        }
        drop(blended);
        let mut start = vec![0u32; bones + 1];
        for &(a, c) in &pair_bones {
            start[a as usize + 1] += 1;
            start[c as usize + 1] += 1;
        }
        for b in 0..bones {
            start[b + 1] += start[b];
        }
        let mut fill = start.clone();
        let mut list = vec![0u32; start[bones] as usize];
        for (p, &(a, c)) in pair_bones.iter().enumerate() {
            for b in [a, c] {
                let at = &mut fill[b as usize];
                list[*at as usize] = p as u32;
                *at += 1;
            }
        }
        Pairs {
            of,
            bones: pair_bones,
            start,
            list,
        }
    }

    fn len(&self) -> usize {
        self.bones.len()
    }

    fn is_empty(&self) -> bool {
        self.bones.is_empty()
    }

    fn of_bone(&self, b: usize) -> &[u32] {
        &self.list[self.start[b] as usize..self.start[b + 1] as usize]
    }
}

/// The farthest the affine map `x -> a x + d` takes a point of `bounds`
/// from the origin (at one of its corners).
fn stray(&(lo, hi): &(Vec3, Vec3), a: DMat3, d: DVec3) -> f64 {
    let (lo, span) = (lo.as_dvec3(), (hi - lo).as_dvec3());
    let base = a * lo + d;
    let (u, v, w) = (a.x_axis * span.x, a.y_axis * span.y, a.z_axis * span.z);
    let mut far = 0f64;
    for p in [base, base + u] {
        for q in [p, p + v] {
            far = far.max(q.length_squared()).max((q + w).length_squared());
        }
    }
    far.sqrt()
}

/// `a b^T`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Per node, the moments of the vertices that follow it (each by its
/// weight on the node) and of its two end points (by a little, so a node
/// without vertices still counts): the weight, the sum of w x and the sum
/// of w x x^T, at rest; and the box of those points.
struct Moments {
    mass: Vec<f64>,
    first: Vec<DVec3>,
    second: Vec<DMat3>,
    boxes: Vec<(Vec3, Vec3)>,
}

/// Weight of each end point of a node in [`Moments`].
const END_WEIGHT: f64 = 1e-3;

impl Moments {
    fn of(skeleton: &Skeleton, tree: &TreeMesh) -> Moments {
        let n = skeleton.len();
        let mut m = Moments {
            mass: vec![0.0; n],
            first: vec![DVec3::ZERO; n],
            second: vec![DMat3::ZERO; n],
            boxes: skeleton.nodes.iter().map(|nd| (nd.p0, nd.p0)).collect(),
        };
        let mut add = |k: usize, w: f64, x: Vec3| {
            if k < n && w > 0.0 {
                let (lo, hi) = m.boxes[k];
                m.boxes[k] = (lo.min(x), hi.max(x));
                let x = x.as_dvec3();
                m.mass[k] += w;
                m.first[k] += w * x;
                m.second[k] += w * outer(x, x);
            }
        };
        for (k, nd) in skeleton.nodes.iter().enumerate() {
            add(k, END_WEIGHT, nd.p0);
            add(k, END_WEIGHT, nd.p1);
        }
        for mesh in [&tree.bark, &tree.leaves] {
            for ((x, j), w) in mesh.positions.iter().zip(&mesh.joints).zip(&mesh.weights) {
                for (j, w) in j.iter().zip(w) {
                    add(*j as usize, *w as f64, *x);
                }
            }
        }
        m
    }
}

/// The rotation `R` that best takes centred rest points onto centred moved
/// ones given their cross moment `h` (sum of `x x'^T`), by Horn's method:
/// the unit quaternion of the largest eigenvalue of his symmetric 4 x 4
/// matrix (Jacobi sweeps).
fn best_rotation(h: &DMat3) -> DMat3 {
    let s = |a: usize, b: usize| h.col(b)[a];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    let mut a = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let mut v = [[0f64; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale: f64 = a.iter().flatten().map(|x| x * x).sum();
    for _ in 0..32 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off <= 1e-26 * scale || off < 1e-30 {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * c;
                for row in a.iter_mut() {
                    let (x, y) = (row[p], row[q]);
                    row[p] = c * x - sn * y;
                    row[q] = sn * x + c * y;
                }
                let (rp, rq) = (a[p], a[q]);
                a[p] = std::array::from_fn(|k| c * rp[k] - sn * rq[k]);
                a[q] = std::array::from_fn(|k| sn * rp[k] + c * rq[k]);
                for row in v.iter_mut() {
                    let (x, y) = (row[p], row[q]);
                    row[p] = c * x - sn * y;
                    row[q] = sn * x + c * y;
                }
            }
        }
    }
    let best = (0..4)
        .max_by(|&i, &j| a[i][i].total_cmp(&a[j][j]))
        .unwrap_or(0);
    let q = DQuat::from_xyzw(v[1][best], v[2][best], v[3][best], v[0][best]);
    if q.length_squared() > 0.0 {
        DMat3::from_quat(q.normalize())
    } else {
        DMat3::IDENTITY
    }
}

impl Rig {
    /// Bones.
    pub fn len(&self) -> usize {
        self.roots.len()
    }

    /// Whether there is no bone.
    pub fn is_empty(&self) -> bool {
        self.roots.is_empty()
    }

    /// The bone of node `node`'s cluster.
    pub fn cluster_of(&self, node: usize) -> usize {
        self.influences[node][0].0 as usize
    }

    /// The bones and weights of a vertex that follows the nodes and weights
    /// `pair` (as [`node_pair`] gives them): each node's weight shared among
    /// its bones, a bone met twice taking both shares; as glTF wants them:
    /// distinct bones for non-zero weights, heaviest first, bone 0 for zero
    /// weights, summing to 1.
    pub fn skin(&self, (j, w): ([u16; 4], [f32; 4])) -> ([u16; 4], [f32; 4]) {
        let mut bones = [(0u16, 0f32); 8];
        let mut len = 0;
        for (&j, &w) in j.iter().zip(&w) {
            if w <= 0.0 {
                continue;
            }
            for &(b, x) in &self.influences[j as usize] {
                let x = w * x;
                if x <= 0.0 {
                    continue;
                }
                match bones[..len].iter_mut().find(|(c, _)| u32::from(*c) == b) {
                    Some(e) => e.1 += x,
                    None => {
                        bones[len] = (b as u16, x);
                        len += 1;
                    }
                }
            }
        }
        if len == 0 {
            return ([0; 4], [1.0, 0.0, 0.0, 0.0]);
        }
        bones[..len].sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let len = len.min(4);
        let sum: f32 = bones[..len].iter().map(|b| b.1).sum();
        let (mut joints, mut weights) = ([0u16; 4], [0f32; 4]);
        for i in 1..len {
            joints[i] = bones[i].0;
            weights[i] = bones[i].1 / sum;
        }
        joints[0] = bones[0].0;
        weights[0] = 1.0 - weights[1..].iter().sum::<f32>();
        (joints, weights)
    }

    /// Each bone's world rotation and joint position in frame `k`.
    pub fn world(&self, k: usize) -> Vec<(Quat, Vec3)> {
        let mut out: Vec<(Quat, Vec3)> = Vec::with_capacity(self.len());
        for b in 0..self.len() {
            let (r, t) = (self.rotations[k][b], self.translations[k][b]);
            out.push(match self.parents[b] {
                Some(p) => {
                    let (pr, pp) = out[p];
                    ((pr * r).normalize(), pp + pr * t)
                }
                None => (r, t),
            });
        }
        out
    }
}

/// The largest distance over every frame of `clip` between a vertex of
/// `tree` skinned to the per-node joints and skinned to `rig`'s bones (by
/// [`Rig::skin`], as the exported file plays it), and that distance
/// relative to the tree's height (the bark's extent in y).
pub fn rig_error(skeleton: &Skeleton, tree: &TreeMesh, clip: &Clip, rig: &Rig) -> (f32, f32) {
    let (lo, hi) = tree.bark.bounds();
    let height = (hi.y - lo.y).max(f32::MIN_POSITIVE);
    let rest_joint: Vec<Vec3> = rig.roots.iter().map(|&r| skeleton.nodes[r].p0).collect();
    let mut worst = 0f32;
    for (k, frame) in clip.rotations.iter().enumerate() {
        let (rot, pos) = world_pose(skeleton, frame);
        let bones = rig.world(k);
        for mesh in [&tree.bark, &tree.leaves] {
            for v in 0..mesh.vertex_count() {
                let x = mesh.positions[v];
                let Some(pair) = node_pair(mesh.joints[v], mesh.weights[v]) else {
                    continue;
                };
                let mut per_node = Vec3::ZERO;
                for (j, w) in pair.0.iter().zip(pair.1) {
                    let j = *j as usize;
                    per_node += w * (rot[j] * (x - skeleton.nodes[j].p0) + pos[j]);
                }
                let (j, w) = rig.skin(pair);
                let mut merged = Vec3::ZERO;
                for (b, w) in j.iter().zip(w) {
                    let b = *b as usize;
                    let (r, p) = bones[b];
                    merged += w * (r * (x - rest_joint[b]) + p);
                }
                worst = worst.max((per_node - merged).length());
            }
        }
    }
    (worst, worst / height)
}

/// A vertex's nodes and weights (two of each) as the per-node skin's
/// `JOINTS_0`/`WEIGHTS_0`: distinct nodes for non-zero weights, node 0 for
/// zero weights, weights summing to 1 (`None` for weights that cannot be).
pub fn node_pair([j0, j1]: [u32; 2], [w0, w1]: [f32; 2]) -> Option<([u16; 4], [f32; 4])> {
    if !(w0.is_finite() && w1.is_finite() && w0 >= 0.0 && w1 >= 0.0 && w0 + w1 > 0.0) {
        return None;
    }
    Some(if j0 == j1 || w1 == 0.0 {
        ([j0 as u16, 0, 0, 0], [1.0, 0.0, 0.0, 0.0])
    } else if w0 == 0.0 {
        ([j1 as u16, 0, 0, 0], [1.0, 0.0, 0.0, 0.0])
    } else {
        let a = w0 / (w0 + w1);
        ([j0 as u16, j1 as u16, 0, 0], [a, 1.0 - a, 0.0, 0.0])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rig of three bones over three nodes with the given influences.
    fn with(influences: Vec<[(u32, f32); 2]>) -> Rig {
        Rig {
            roots: vec![0, 1, 2],
            parents: vec![None, Some(0), Some(0)],
            influences,
            rotations: Vec::new(),
            translations: Vec::new(),
        }
    }

    #[test]
    fn a_vertex_skin_merges_shared_bones_heaviest_first() {
        let r = with(vec![
            [(0, 0.6), (2, 0.4)],
            [(1, 0.5), (2, 0.5)],
            [(2, 1.0), (2, 0.0)],
        ]);
        // Nodes 0 and 1 at 0.5 each: bone 2 gets 0.2 + 0.25.
        let (j, w) = r.skin(([0, 1, 0, 0], [0.5, 0.5, 0.0, 0.0]));
        assert_eq!(j, [2, 0, 1, 0]);
        let want = [0.45, 0.3, 0.25, 0.0];
        for (a, b) in w.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{w:?}");
        }
        assert_eq!(w.iter().sum::<f32>(), 1.0);
        // A node that follows one bone: one joint, the others 0 at weight 0.
        assert_eq!(
            r.skin(([2, 0, 0, 0], [1.0, 0.0, 0.0, 0.0])),
            ([2, 0, 0, 0], [1.0, 0.0, 0.0, 0.0])
        );
        // Two nodes on the same bones: one weight per bone.
        let (j, w) = r.skin(([0, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]));
        assert_eq!(j, [0, 2, 0, 0]);
        assert!(
            (w[0] - 0.6).abs() < 1e-6 && (w[1] - 0.4).abs() < 1e-6,
            "{w:?}"
        );
        assert_eq!(&w[2..], &[0.0, 0.0]);
    }

    #[test]
    fn the_blend_weight_is_the_clamped_least_squares_one() {
        let cands = [3, 4, NONE, NONE, NONE, NONE, NONE, NONE];
        let mut sums = [(0.0, 0.0); CANDIDATES];
        // Candidate 3: the error 2 w a + w^2 b is least at w = -a / b = 0.25
        // (gain -0.125); candidate 4's least is past 1, so w = 1 (gain -0.5).
        sums[0] = (-0.5, 2.0);
        sums[1] = (-1.0, 1.0);
        assert_eq!(best_blend(7, &cands, &sums), [(7, 0.0), (4, 1.0)]);
        sums[1] = (-0.1, 1.0);
        assert_eq!(best_blend(7, &cands, &sums), [(7, 0.75), (3, 0.25)]);
        // No candidate lowers the error: none blended.
        sums = [(0.5, 1.0); CANDIDATES];
        assert_eq!(best_blend(7, &cands, &sums), [(7, 1.0), (7, 0.0)]);
    }
}
