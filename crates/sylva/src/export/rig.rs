//! Skins an engine accepts: a skeleton's nodes merged into at most N bones
//! and the clip re-fitted to them.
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
//! transform is the least-squares fit to where the per-node skin puts the
//! vertices that follow its nodes (the nodes moved by forward kinematics
//! from the clip), re-fitted twice with each node weighed by how far its
//! box strays from the fit (the largest error is what shows): computed
//! from each node's vertex moments, so a frame costs a few passes over the
//! nodes, not the vertices. [`rig_error`] measures the result against the
//! per-node animation.

use super::animated::Clip;
use crate::mesh::TreeMesh;
use crate::skeleton::Skeleton;
use glam::{DMat3, DQuat, DVec3, Quat, Vec3};

/// Bytes a [`Rig`] holds per bone and frame (a rotation and a translation).
pub const RIG_BYTES_PER_BONE_FRAME: u64 = 28;
/// Bytes making a [`Rig`] holds per skeleton node at most (its bone, its
/// vertex moments and box, and for one frame its pose, its motion as a
/// matrix and a vector, its weight in the re-fit and its stray).
pub const RIG_BYTES_PER_NODE: u64 = 4 + 128 + 28 + 96 + 8 + 8;

/// Bytes that [`rig`] holds for `nodes` nodes merged into at most
/// `max_joints` bones over `frames` frames.
pub fn rig_bytes(nodes: usize, max_joints: usize, frames: usize) -> u64 {
    let bones = max_joints.min(nodes) as u64;
    (bones * frames as u64)
        .saturating_mul(RIG_BYTES_PER_BONE_FRAME)
        .saturating_add(nodes as u64 * RIG_BYTES_PER_NODE)
}

/// Bones merged from skeleton nodes, with their re-fitted clip.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// Each bone's root node (parents before children).
    pub roots: Vec<usize>,
    /// Each bone's parent bone.
    pub parents: Vec<Option<usize>>,
    /// The bone each skeleton node follows.
    pub bone_of: Vec<u32>,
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
    let mut bone_of = vec![0u32; n];
    let mut root_nodes = Vec::new();
    let mut parents = Vec::new();
    for (i, node) in skeleton.nodes.iter().enumerate() {
        if cut[i] {
            parents.push(node.parent.map(|p| bone_of[p.index()] as usize));
            bone_of[i] = root_nodes.len() as u32;
            root_nodes.push(i);
        } else {
            let p = node
                .parent
                .expect("only roots lack a parent, and they are cut");
            bone_of[i] = bone_of[p.index()];
        }
    }
    let bones = root_nodes.len();
    let mut rotations = Vec::with_capacity(clip.rotations.len());
    let mut translations = Vec::with_capacity(clip.rotations.len());
    let mut factor = vec![1f64; n];
    let mut motion = Vec::with_capacity(n);
    for frame in &clip.rotations {
        let (rot, pos) = world_pose(skeleton, frame);
        motion.clear();
        motion.extend(skeleton.nodes.iter().enumerate().map(|(k, nd)| {
            let r = DMat3::from_quat(rot[k].as_dquat());
            (r, pos[k].as_dvec3() - r * nd.p0.as_dvec3())
        }));
        factor.fill(1.0);
        let mut fit = fit_bones(&moments, &bone_of, bones, &motion, &factor);
        // Least squares spreads the error; the largest is what shows, so
        // the nodes that stray most are weighed up and the bones re-fitted.
        for _ in 0..REFITS {
            let worst: Vec<f64> = (0..n)
                .map(|k| {
                    let (r, t) = fit[bone_of[k] as usize];
                    let (rk, tk) = motion[k];
                    stray(&moments.boxes[k], r - rk, t - tk)
                })
                .collect();
            let top = worst
                .iter()
                .copied()
                .fold(0f64, f64::max)
                .max(f64::MIN_POSITIVE);
            for (f, w) in factor.iter_mut().zip(&worst) {
                *f *= REWEIGH_FLOOR + (w / top).powi(2);
            }
            fit = fit_bones(&moments, &bone_of, bones, &motion, &factor);
        }
        // World rotation and the joint's world position per bone.
        let world: Vec<(Quat, Vec3)> = fit
            .iter()
            .zip(&root_nodes)
            .map(|(&(r, t), &root)| {
                let joint = r * skeleton.nodes[root].p0.as_dvec3() + t;
                (DQuat::from_mat3(&r).as_quat().normalize(), joint.as_vec3())
            })
            .collect();
        let mut local_r = Vec::with_capacity(bones);
        let mut local_t = Vec::with_capacity(bones);
        for b in 0..bones {
            let (r, p) = world[b];
            match parents[b] {
                Some(pb) => {
                    let (pr, pp) = world[pb];
                    let inv = pr.inverse();
                    local_r.push((inv * r).normalize());
                    local_t.push(inv * (p - pp));
                }
                None => {
                    local_r.push(r);
                    local_t.push(p);
                }
            }
        }
        rotations.push(local_r);
        translations.push(local_t);
    }
    Ok(Rig {
        roots: root_nodes,
        parents,
        bone_of,
        rotations,
        translations,
    })
}

/// Re-fits per frame, each weighing every node by its stray so far.
const REFITS: usize = 2;
/// The weight a node that follows its bone exactly keeps in a re-fit
/// (relative to the node that strays most).
const REWEIGH_FLOOR: f64 = 1e-3;

/// Each bone's rigid motion `x -> R x + t` that best follows the motions
/// `motion` of its nodes (node `k`'s vertices `x -> R_k x + t_k`, weighed
/// by its moments times `factor[k]`), by Horn's method.
fn fit_bones(
    moments: &Moments,
    bone_of: &[u32],
    bones: usize,
    motion: &[(DMat3, DVec3)],
    factor: &[f64],
) -> Vec<(DMat3, DVec3)> {
    // Per bone: weight, rest and moved first moments, and the cross
    // moment sum of w x x'^T over its vertices (x' = R_k x + t_k).
    let mut mass = vec![0f64; bones];
    let mut first = vec![DVec3::ZERO; bones];
    let mut moved = vec![DVec3::ZERO; bones];
    let mut cross = vec![DMat3::ZERO; bones];
    for (k, &(r, t)) in motion.iter().enumerate() {
        let b = bone_of[k] as usize;
        let f = factor[k];
        let (m, s, ss) = (
            f * moments.mass[k],
            f * moments.first[k],
            f * moments.second[k],
        );
        mass[b] += m;
        first[b] += s;
        moved[b] += r * s + m * t;
        cross[b] += ss * r.transpose() + outer(s, t);
    }
    (0..bones)
        .map(|b| {
            let m = mass[b];
            let (c, c2) = (first[b] / m, moved[b] / m);
            let h = cross[b] - m * outer(c, c2);
            let r = best_rotation(&h);
            (r, c2 - r * c)
        })
        .collect()
}

/// The farthest the affine map `x -> a x + d` takes a point of `bounds`
/// from the origin (at one of its corners).
fn stray(&(lo, hi): &(Vec3, Vec3), a: DMat3, d: DVec3) -> f64 {
    (0..8)
        .map(|c| {
            let pick = |bit: usize, l: f32, h: f32| if c & bit == 0 { l } else { h } as f64;
            let x = DVec3::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
            );
            (a * x + d).length()
        })
        .fold(0.0, f64::max)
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
    for _ in 0..32 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-30 {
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
/// `tree` skinned to the per-node joints and skinned to `rig`'s bones,
/// and that distance relative to the tree's height (the bark's extent in y).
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
                let (mut per_node, mut merged) = (Vec3::ZERO, Vec3::ZERO);
                for (j, w) in mesh.joints[v].iter().zip(mesh.weights[v]) {
                    let j = *j as usize;
                    per_node += w * (rot[j] * (x - skeleton.nodes[j].p0) + pos[j]);
                    let b = rig.bone_of[j] as usize;
                    let (r, p) = bones[b];
                    merged += w * (r * (x - rest_joint[b]) + p);
                }
                let sum: f32 = mesh.weights[v].iter().sum();
                worst = worst.max((per_node - merged).length() / sum.max(f32::MIN_POSITIVE));
            }
        }
    }
    (worst, worst / height)
}
