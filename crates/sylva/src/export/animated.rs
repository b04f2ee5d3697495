//! Animated glTF: a tree's meshes skinned to its skeleton, with the wind's
//! motion as an animation clip. Reads a [`Skeleton`], its [`TreeMesh`] and a
//! [`Sim`]; writes a binary glTF (`.glb`) for any viewer (Three.js's
//! `AnimationMixer`, Blender, ...).
//!
//! Layout: a root node `tree` holds one joint node per skeleton node, in the
//! skeleton's hierarchy. Joint `i` sits at the branch's rest `p0` (its local
//! translation is `p0 - parent.p0`, constant) and turns by the node's rotation
//! from rest relative to its parent: then its world transform is
//! `x -> R_i x + p0_i(now)` and, with the inverse bind matrix
//! `translate(-p0_i(rest))`, skinning gives exactly the model's
//! [`crate::sim::Pose`]. The clip animates only these rotations, sampled
//! every `1 / fps` seconds at the simulated time of the nearest step. The
//! meshes `bark` and `leaves` (root nodes, as skinned meshes must be) carry
//! `JOINTS_0`/`WEIGHTS_0` from the mesh's blend weights.
//!
//! With [`GlbOptions::max_joints`] below the skeleton's nodes, the joints are
//! [`Rig`] bones instead (named after their root nodes, in the clusters'
//! hierarchy), each animated in rotation and translation by the re-fitted
//! clip, and every vertex follows the bones its nodes blend (at most four,
//! [`Rig::skin`]). Quantized files
//! ([`GlbOptions::compression`]) fold the positions' dequantization into
//! the inverse bind matrices (glTF ignores a skinned mesh node's own
//! transform) and store the rotations as normalized shorts.

use super::glb::{primitive, Gather, Glb, ARRAY_BUFFER, FLOAT, UNSIGNED_SHORT};
use super::lod::{impostor_node, level_name, ImpostorLevel};
use super::materials::{Surface, TexturePngs};
use super::quantize::PositionQuant;
use super::quantize::{per_element, snorm16, weights8x4, Stream, SHORT, UNSIGNED_BYTE};
use super::rig::{rig, Rig, RigError};
use super::{Compression, ExportError, GlbOptions};
use crate::mesh::{Mesh, TreeMesh};
use crate::sim::{Sim, SimError};
use crate::skeleton::Skeleton;
use glam::{Mat4, Quat, Vec3};
use serde_json::json;
use std::io::Write;
use std::sync::Arc;

/// Most joints one skin may have (`JOINTS_0` holds unsigned shorts).
pub const MAX_JOINTS: usize = 65_536;
/// Most bytes of animation data (joints x frames x 16) one file may hold.
pub const MAX_ANIMATION_BYTES: u64 = 1 << 30;
/// Bytes of a recorded [`Clip`] per node and frame (one rotation).
pub const CLIP_BYTES_PER_NODE: u64 = std::mem::size_of::<Quat>() as u64;
/// Bytes of a recorded [`Clip`] per frame beyond its rotations (the time,
/// the step count, the frame's list with the allocator's rounding).
pub const CLIP_BYTES_PER_FRAME: u64 = 64;
/// Most seconds of animation.
pub const MAX_SECONDS: f64 = 3600.0;

/// How much of the wind to record, and how finely.
///
/// ```
/// use sylva::export::animated::AnimationOptions;
/// let opts = AnimationOptions::new(2.0, 24.0);
/// assert_eq!(opts.frames(0.01).unwrap(), 49);
/// assert_eq!(AnimationOptions::default().with_fps(10.0).frames(0.01).unwrap(), 101);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct AnimationOptions {
    /// Length of the clip, seconds of simulated time.
    pub seconds: f64,
    /// Samples per second (at most one per simulation step).
    pub fps: f64,
}

impl Default for AnimationOptions {
    /// Ten seconds of wind at 30 frames per second.
    fn default() -> Self {
        AnimationOptions {
            seconds: 10.0,
            fps: 30.0,
        }
    }
}

/// Why an animated glTF could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AnimatedError {
    /// An option out of range.
    #[error("animation option {name} = {value}: {expected}")]
    Option {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: String,
    },
    /// More skeleton nodes than a skin's joints can address.
    #[error("the skeleton has {joints} nodes, over the {limit} joints one glTF skin can address (use fewer iterations or --simplify)")]
    TooManyJoints {
        /// Nodes in the skeleton.
        joints: usize,
        /// The limit.
        limit: usize,
    },
    /// The clip would be too large.
    #[error("the animation would take {bytes} bytes ({joints} joints x {frames} frames), over the limit of {limit}")]
    TooLarge {
        /// Its size.
        bytes: u64,
        /// Joints.
        joints: usize,
        /// Frames.
        frames: usize,
        /// The limit.
        limit: u64,
    },
    /// The mesh does not fit the skeleton.
    #[error("{mesh} mesh: {what}")]
    Mesh {
        /// `bark` or `leaves`.
        mesh: &'static str,
        /// What is wrong.
        what: String,
    },
    /// Nothing to export.
    #[error("the tree has no skeleton node or no bark vertex to export")]
    Empty,
    /// The simulation's own error.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing failed or the file would be too large.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// The nodes could not be merged into bones.
    #[error(transparent)]
    Rig(#[from] RigError),
}

/// A recorded clip: per frame its simulated time and every node's rotation
/// from rest relative to its parent (by node id).
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Simulated time of each frame, seconds, strictly increasing from 0.
    pub times: Vec<f32>,
    /// Steps taken before each frame.
    pub steps: Vec<u64>,
    /// `rotations[frame][node]`.
    pub rotations: Vec<Vec<Quat>>,
}

impl AnimationOptions {
    /// `seconds` of simulated wind sampled `fps` times a second.
    pub fn new(seconds: f64, fps: f64) -> Self {
        AnimationOptions { seconds, fps }
    }
    /// These options with a clip of `seconds` of simulated time.
    pub fn with_seconds(mut self, seconds: f64) -> Self {
        self.seconds = seconds;
        self
    }
    /// These options sampled `fps` times a second.
    pub fn with_fps(mut self, fps: f64) -> Self {
        self.fps = fps;
        self
    }

    /// Checks the options against a step of `dt` seconds and returns the
    /// number of frames (including the one at time 0).
    pub fn frames(&self, dt: f64) -> Result<usize, AnimatedError> {
        let bad = |name, value, expected: String| {
            Err(AnimatedError::Option {
                name,
                value,
                expected,
            })
        };
        if !(self.seconds.is_finite() && self.seconds > 0.0 && self.seconds <= MAX_SECONDS) {
            return bad(
                "seconds",
                self.seconds,
                format!("a duration in (0, {MAX_SECONDS}]"),
            );
        }
        let max_fps = 1.0 / dt;
        if !(self.fps.is_finite() && self.fps >= 1.0 && self.fps <= max_fps * (1.0 + 1e-9)) {
            return bad(
                "fps",
                self.fps,
                format!("a rate in [1, {max_fps}] (at most one frame per step of {dt} s)"),
            );
        }
        let steps = (self.seconds / dt).round();
        if steps > crate::sim::MAX_STEPS as f64 {
            return bad(
                "seconds",
                self.seconds,
                format!(
                    "at most {} steps of {dt} s ({} s)",
                    crate::sim::MAX_STEPS,
                    crate::sim::MAX_STEPS as f64 * dt
                ),
            );
        }
        Ok((self.seconds * self.fps).round() as usize + 1)
    }
}

/// Steps `sim` from where it is for `opts.seconds`, recording a frame every
/// `1 / fps` seconds (the step nearest each frame time). Frame 0 is the
/// current state.
pub fn record(sim: &mut Sim, opts: &AnimationOptions) -> Result<Clip, AnimatedError> {
    let dt = sim.params().dt;
    let frames = opts.frames(dt)?;
    check_limits(sim.len(), frames)?;
    let start_steps = sim.step_count();
    let start_time = sim.time();
    let mut clip = Clip {
        times: Vec::with_capacity(frames),
        steps: Vec::with_capacity(frames),
        rotations: Vec::with_capacity(frames),
    };
    for k in 0..frames {
        let target = ((k as f64 / opts.fps) / dt).round() as u64;
        while sim.step_count() - start_steps < target {
            sim.step()?;
        }
        clip.times.push((sim.time() - start_time) as f32);
        clip.steps.push(sim.step_count() - start_steps);
        clip.rotations.push(sim.local_rotations());
    }
    Ok(clip)
}

/// Checks the joint and size limits for `joints` nodes and `frames` frames.
pub fn check_limits(joints: usize, frames: usize) -> Result<(), AnimatedError> {
    if joints > MAX_JOINTS {
        return Err(AnimatedError::TooManyJoints {
            joints,
            limit: MAX_JOINTS,
        });
    }
    let bytes = joints as u64 * frames as u64 * 16;
    if bytes > MAX_ANIMATION_BYTES {
        return Err(AnimatedError::TooLarge {
            bytes,
            joints,
            frames,
            limit: MAX_ANIMATION_BYTES,
        });
    }
    Ok(())
}

/// `JOINTS_0`/`WEIGHTS_0` of one vertex as glTF wants them: distinct joints
/// for non-zero weights, joint 0 for zero weights, weights summing to 1.
fn skin_pair(
    mesh: &'static str,
    v: usize,
    [j0, j1]: [u32; 2],
    [w0, w1]: [f32; 2],
    joints: usize,
) -> Result<([u16; 4], [f32; 4]), AnimatedError> {
    let bad = |what: String| AnimatedError::Mesh { mesh, what };
    for j in [j0, j1] {
        if j as usize >= joints {
            return Err(bad(format!(
                "vertex {v} follows node {j}, but the skeleton has {joints} nodes"
            )));
        }
    }
    super::rig::node_pair([j0, j1], [w0, w1])
        .ok_or_else(|| bad(format!("vertex {v} has weights {w0}, {w1}")))
}

/// Adds one skinned mesh (left out when empty) and its node; returns the node.
/// Every vertex's joints and weights are checked here; they are written
/// while the file is written, through a bounded buffer. Its vertices follow
/// the bones of `rig` ([`Rig::skin`]) when given.
fn skinned_primitive<'a>(
    g: &mut Glb<'a>,
    surface: Surface,
    mesh: &'a Mesh,
    pngs: Option<&'a TexturePngs>,
    joints: usize,
    rig: Option<Arc<Rig>>,
    pq: Option<super::quantize::PositionQuant>,
) -> Result<Option<serde_json::Value>, AnimatedError> {
    let name = surface.name();
    let n = mesh.vertex_count();
    if n == 0 || mesh.indices.is_empty() {
        return Ok(None);
    }
    let bad = |what: String| AnimatedError::Mesh { mesh: name, what };
    for (what, len) in [
        ("normals", mesh.normals.len()),
        ("joints", mesh.joints.len()),
        ("weights", mesh.weights.len()),
    ] {
        if len != n {
            return Err(bad(format!("{len} {what} for {n} vertices")));
        }
    }
    if let Some(&i) = mesh.indices.iter().find(|&&i| i as usize >= n) {
        return Err(bad(format!("index {i} past the last vertex ({n})")));
    }
    for v in 0..n {
        skin_pair(name, v, mesh.joints[v], mesh.weights[v], joints)?;
    }
    let bones = rig.as_ref().map_or(joints, |r| r.len());
    let pair_of = move || {
        let rig = rig.clone();
        move |v: usize| {
            skin_pair(name, v, mesh.joints[v], mesh.weights[v], joints)
                .map(|p| rig.as_deref().map_or(p, |r| r.skin(p)))
                .map_err(|e| std::io::Error::other(e.to_string()))
        }
    };
    let material = g.surface_material(surface, pngs);
    let (mut attributes, indices) = g.surface_geometry(surface, mesh, pngs, material, pq)?;
    if pq.is_some() {
        // Checked above: every vertex has its pair. A weight that rounds
        // to 0 in a byte takes joint 0 (as glTF wants zero weights).
        let pair_of = move || {
            let pair = pair_of();
            move |v: usize| {
                let (mut j, w) = pair(v).unwrap_or(([0; 4], [1.0, 0.0, 0.0, 0.0]));
                for (j, q) in j.iter_mut().zip(weights8x4(w)) {
                    if q == 0 {
                        *j = 0;
                    }
                }
                (j, w)
            }
        };
        let (component_type, stride) = if bones <= 256 {
            (UNSIGNED_BYTE, 4)
        } else {
            (UNSIGNED_SHORT, 8)
        };
        let joints_0 = g.stream(Stream {
            count: n,
            stride,
            component_type,
            ty: "VEC4",
            normalized: false,
            bounds: None,
            indices: false,
            fill: {
                let pair = pair_of();
                if stride == 4 {
                    per_element(move |v, e: &mut [u8; 4]| *e = pair(v).0.map(|x| x as u8))
                } else {
                    per_element(move |v, e: &mut [u8; 8]| {
                        *e = bytemuck::cast(pair(v).0.map(u16::to_le));
                    })
                }
            },
        })?;
        attributes.insert("JOINTS_0".into(), json!(joints_0));
        let weights_0 = g.stream(Stream {
            count: n,
            stride: 4,
            component_type: UNSIGNED_BYTE,
            ty: "VEC4",
            normalized: true,
            bounds: None,
            indices: false,
            fill: {
                let pair = pair_of();
                per_element(move |v, e: &mut [u8; 4]| {
                    *e = weights8x4(pair(v).1);
                })
            },
        })?;
        attributes.insert("WEIGHTS_0".into(), json!(weights_0));
        return Ok(Some(primitive(attributes, indices, material)));
    }
    let joints_0 = g.produced(
        UNSIGNED_SHORT,
        n,
        "VEC4",
        8 * n,
        Some(ARRAY_BUFFER),
        Box::new({
            let pair = pair_of();
            move |w| {
                let mut out = Gather::new(w, 8 * n);
                for v in 0..n {
                    let (j, _) = pair(v)?;
                    let mut b = [0u8; 8];
                    for (k, x) in j.iter().enumerate() {
                        b[2 * k..2 * k + 2].copy_from_slice(&x.to_le_bytes());
                    }
                    out.put(&b)?;
                }
                out.finish()
            }
        }),
    );
    attributes.insert("JOINTS_0".into(), json!(joints_0));
    let pair = pair_of();
    let weights_0 = g.produced_floats(n, "VEC4", move |v| Ok(pair(v)?.1));
    attributes.insert("WEIGHTS_0".into(), json!(weights_0));
    Ok(Some(primitive(attributes, indices, material)))
}

/// An animated GLB with every check made, ready to be written: it borrows
/// the meshes and the clip, and produces the skin data and the rotation
/// tracks as it is written.
pub struct AnimatedGlb<'a> {
    glb: Glb<'a>,
    rig: Option<Arc<Rig>>,
    joints: usize,
}

impl AnimatedGlb<'_> {
    /// Writes the file to `w`, streaming (nothing of the meshes' size is allocated).
    pub fn write_to(self, w: &mut dyn Write) -> Result<(), ExportError> {
        self.glb.write_to(w)
    }

    /// The joints of its skin.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// The bones nodes were merged into, when they were.
    pub fn rig(&self) -> Option<&Rig> {
        self.rig.as_deref()
    }
}

/// The animated binary glTF of `skeleton` dressed in `tree`, moving as
/// `clip`, in flat colours, one joint per node.
pub fn glb(skeleton: &Skeleton, tree: &TreeMesh, clip: &Clip) -> Result<Vec<u8>, AnimatedError> {
    Ok(encode(skeleton, tree, clip, None)?.glb.finish()?)
}

/// [`glb`] textured by `pngs` when given, stored and rigged as `opts` say.
pub fn glb_with(
    skeleton: &Skeleton,
    tree: &TreeMesh,
    clip: &Clip,
    pngs: Option<&TexturePngs>,
    opts: &GlbOptions,
) -> Result<Vec<u8>, AnimatedError> {
    Ok(encode_with(skeleton, tree, clip, pngs, opts)?
        .glb
        .finish()?)
}

/// Writes the animated binary glTF of [`glb`] to `w`, streaming.
pub fn write_glb(
    skeleton: &Skeleton,
    tree: &TreeMesh,
    clip: &Clip,
    w: &mut dyn Write,
) -> Result<(), AnimatedError> {
    Ok(encode(skeleton, tree, clip, None)?.write_to(w)?)
}

/// Checks and lays out the animated binary glTF of `skeleton` dressed in
/// `tree`, moving as `clip`, for [`AnimatedGlb::write_to`]; its materials
/// textured by `pngs` when given (the same materials as the static export);
/// one joint per node, floats.
pub fn encode<'a>(
    skeleton: &'a Skeleton,
    tree: &'a TreeMesh,
    clip: &'a Clip,
    pngs: Option<&'a TexturePngs>,
) -> Result<AnimatedGlb<'a>, AnimatedError> {
    encode_with(
        skeleton,
        tree,
        clip,
        pngs,
        &GlbOptions::default().with_max_joints(0),
    )
}

/// The skin's joints: per joint its name, rest translation relative to its
/// parent joint and child joints, and its rest world position.
struct Joints {
    names: Vec<String>,
    rest: Vec<Vec3>,
    children: Vec<Vec<usize>>,
    at: Vec<Vec3>,
    roots: Vec<usize>,
}

impl Joints {
    /// One joint per node, in the skeleton's hierarchy.
    fn per_node(skeleton: &Skeleton) -> Joints {
        let nodes = &skeleton.nodes;
        Joints {
            names: (0..nodes.len()).map(|i| format!("node_{i}")).collect(),
            rest: nodes
                .iter()
                .map(|n| n.p0 - n.parent.map_or(Vec3::ZERO, |p| skeleton.node(p).p0))
                .collect(),
            children: nodes
                .iter()
                .map(|n| n.children.iter().map(|c| c.index()).collect())
                .collect(),
            at: nodes.iter().map(|n| n.p0).collect(),
            roots: skeleton.roots().map(|r| r.index()).collect(),
        }
    }

    /// One joint per bone of `rig`, named after its root node.
    fn of_rig(skeleton: &Skeleton, rig: &Rig) -> Joints {
        let at: Vec<Vec3> = rig.roots.iter().map(|&r| skeleton.nodes[r].p0).collect();
        let mut children = vec![Vec::new(); rig.len()];
        let mut roots = Vec::new();
        for (b, p) in rig.parents.iter().enumerate() {
            match p {
                Some(p) => children[*p].push(b),
                None => roots.push(b),
            }
        }
        Joints {
            names: rig.roots.iter().map(|r| format!("node_{r}")).collect(),
            rest: (0..rig.len())
                .map(|b| at[b] - rig.parents[b].map_or(Vec3::ZERO, |p| at[p]))
                .collect(),
            children,
            at,
            roots,
        }
    }
}

/// [`encode`] with the vertex data stored as `opts.compression` says and
/// the nodes merged into at most `opts.max_joints` bones (0: one per node).
pub fn encode_with<'a>(
    skeleton: &'a Skeleton,
    tree: &'a TreeMesh,
    clip: &'a Clip,
    pngs: Option<&'a TexturePngs>,
    opts: &GlbOptions,
) -> Result<AnimatedGlb<'a>, AnimatedError> {
    encode_layout(skeleton, Layout::Tree(tree), clip, pngs, opts)
}

/// [`encode_with`] of levels of detail: `levels` (level 0, the tree the rig
/// is fitted to, first) as skinned meshes `<name>_LOD0`, ... sharing one
/// skin and clip, each with a bark and a leaves primitive, and the
/// impostor after them as a static mesh (it stands on the trunk's base,
/// which the wind does not move).
pub fn encode_lods<'a>(
    skeleton: &'a Skeleton,
    name: &'a str,
    levels: &[&'a TreeMesh],
    impostor: Option<ImpostorLevel<'a>>,
    clip: &'a Clip,
    pngs: Option<&'a TexturePngs>,
    opts: &GlbOptions,
) -> Result<AnimatedGlb<'a>, AnimatedError> {
    let layout = Layout::Lods {
        name,
        levels: levels.to_vec(),
        impostor,
    };
    encode_layout(skeleton, layout, clip, pngs, opts)
}

/// The meshes an animated file carries.
enum Layout<'a> {
    /// One tree: root nodes `bark` and `leaves`.
    Tree(&'a TreeMesh),
    /// Levels of detail ([`encode_lods`]).
    Lods {
        name: &'a str,
        levels: Vec<&'a TreeMesh>,
        impostor: Option<ImpostorLevel<'a>>,
    },
}

impl<'a> Layout<'a> {
    /// The skinned trees, the full one first.
    fn trees(&self) -> Vec<&'a TreeMesh> {
        match self {
            Layout::Tree(t) => vec![*t],
            Layout::Lods { levels, .. } => levels.clone(),
        }
    }
}

fn encode_layout<'a>(
    skeleton: &'a Skeleton,
    layout: Layout<'a>,
    clip: &'a Clip,
    pngs: Option<&'a TexturePngs>,
    opts: &GlbOptions,
) -> Result<AnimatedGlb<'a>, AnimatedError> {
    let trees = layout.trees();
    let Some(&tree) = trees.first() else {
        return Err(AnimatedError::Empty);
    };
    let n = skeleton.len();
    if n == 0 || tree.bark.vertex_count() == 0 {
        return Err(AnimatedError::Empty);
    }
    check_limits(n, clip.times.len())?;
    if clip.times.is_empty()
        || clip.rotations.len() != clip.times.len()
        || clip.rotations.iter().any(|r| r.len() != n)
    {
        return Err(AnimatedError::Option {
            name: "clip",
            value: clip.times.len() as f64,
            expected: format!("at least one frame, each with {n} rotations"),
        });
    }
    let rig = match opts.max_joints {
        m if m > 0 && n > m => Some(Arc::new(rig(skeleton, tree, clip, m)?)),
        _ => None,
    };
    let joints = match &rig {
        Some(r) => Joints::of_rig(skeleton, r),
        None => Joints::per_node(skeleton),
    };
    let count = joints.names.len();
    let mut g = Glb::compressed(opts.compression);
    // One dequantization for every skinned mesh (it is in the inverse bind
    // matrices), so over every level's bounds.
    let pq = (opts.compression != Compression::None).then(|| {
        let meshes: Vec<&Mesh> = trees.iter().flat_map(|t| [&t.bark, &t.leaves]).collect();
        PositionQuant::of(&meshes)
    });
    // Node 0 is the tree; joint i is node 1 + i.
    let joint = |i: usize| i + 1;
    let roots: Vec<usize> = joints.roots.iter().map(|&r| joint(r)).collect();
    let tree_node = g.node(json!({ "name": "tree", "children": roots }));
    g.root(tree_node);
    for i in 0..count {
        let mut j = json!({ "name": joints.names[i] });
        if joints.rest[i] != Vec3::ZERO {
            j["translation"] = json!(joints.rest[i].to_array());
        }
        if !joints.children[i].is_empty() {
            j["children"] = json!(joints.children[i]
                .iter()
                .map(|&c| joint(c))
                .collect::<Vec<_>>());
        }
        let id = g.node(j);
        debug_assert_eq!(id, joint(i));
    }
    // Skinned meshes are scene roots without a transform of their own.
    match &layout {
        Layout::Tree(_) => {
            for surface in Surface::ALL {
                let mesh = surface.mesh(tree);
                if let Some(p) = skinned_primitive(&mut g, surface, mesh, pngs, n, rig.clone(), pq)?
                {
                    let m = g.mesh_of(surface.name(), vec![p]);
                    let node = g.node(json!({ "name": surface.name(), "mesh": m, "skin": 0 }));
                    g.root(node);
                }
            }
        }
        Layout::Lods {
            name,
            levels,
            impostor,
        } => {
            for (k, level) in levels.iter().enumerate() {
                let mut primitives = Vec::new();
                for surface in Surface::ALL {
                    let mesh = surface.mesh(level);
                    if let Some(p) =
                        skinned_primitive(&mut g, surface, mesh, pngs, n, rig.clone(), pq)?
                    {
                        primitives.push(p);
                    }
                }
                if primitives.is_empty() {
                    continue;
                }
                let level = level_name(name, k);
                let m = g.mesh_of(&level, primitives);
                let node = g.node(json!({ "name": level, "mesh": m, "skin": 0 }));
                g.root(node);
            }
            if let Some(imp) = impostor {
                let node = impostor_node(&mut g, &level_name(name, levels.len()), imp);
                g.root(node);
            }
        }
    }
    // Skin: inverse bind matrices translate(-rest position), after the
    // positions' dequantization when they are quantized.
    let dequantize = pq.map_or(Mat4::IDENTITY, |q| q.matrix());
    let ibm: Vec<Mat4> = joints
        .at
        .iter()
        .map(|&p| Mat4::from_translation(-p) * dequantize)
        .collect();
    let ibm = g.mat4s(&ibm);
    g.set(
        "skins",
        json!([{
            "name": "skeleton",
            "inverseBindMatrices": ibm,
            "joints": (0..count).map(joint).collect::<Vec<_>>(),
            "skeleton": tree_node,
        }]),
    );
    // Animation: shared times, one rotation track per joint, each written
    // as the file is; bones also move by a translation track.
    let times: Vec<[f32; 1]> = clip.times.iter().map(|&t| [t]).collect();
    let input = g.owned_floats(&times, "SCALAR", true);
    let frames = clip.times.len();
    let short = opts.compression != Compression::None;
    let mut samplers = Vec::with_capacity(count);
    let mut channels = Vec::with_capacity(count);
    let source = match &rig {
        Some(r) => Source::Rig(r.clone()),
        None => Source::Clip(clip),
    };
    for j in 0..count {
        let output = rotation_track(&mut g, frames, short, source.clone(), j);
        samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
        channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": joint(j), "path": "rotation" } }));
        if let Some(r) = &rig {
            let r = r.clone();
            let output = g.produced(
                FLOAT,
                frames,
                "VEC3",
                12 * frames,
                None,
                Box::new(move |w| {
                    let mut out = Gather::new(w, 12 * frames);
                    for t in &r.translations {
                        out.put(bytemuck::cast_slice(&t[j].to_array().map(f32::to_le_bytes)))?;
                    }
                    out.finish()
                }),
            );
            samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": joint(j), "path": "translation" } }));
        }
    }
    g.set(
        "animations",
        json!([{ "name": "wind", "samplers": samplers, "channels": channels }]),
    );
    Ok(AnimatedGlb {
        glb: g,
        rig,
        joints: count,
    })
}

/// Where the joints' rotations come from: the clip (one joint per node) or
/// a rig's re-fitted bones; shared by the tracks, which read it as the file
/// is written.
#[derive(Clone)]
enum Source<'a> {
    Clip(&'a Clip),
    Rig(Arc<Rig>),
}

impl Source<'_> {
    /// Joint `j`'s rotation in frame `k`.
    fn rotation(&self, k: usize, j: usize) -> Quat {
        match self {
            Source::Clip(c) => c.rotations[k][j],
            Source::Rig(r) => r.rotations[k][j],
        }
    }
}

/// Joint `j`'s rotation track of `frames` quaternions from `source`,
/// sign-continuous (so interpolation takes the short way), produced as the
/// file is written: floats, or normalized shorts when `short`.
fn rotation_track<'a>(
    g: &mut Glb<'a>,
    frames: usize,
    short: bool,
    source: Source<'a>,
    j: usize,
) -> usize {
    let (component_type, size) = if short { (SHORT, 8) } else { (FLOAT, 16) };
    let a = g.produced(
        component_type,
        frames,
        "VEC4",
        size * frames,
        None,
        Box::new(move |w| {
            let mut out = Gather::new(w, size * frames);
            let mut prev = Quat::IDENTITY;
            for k in 0..frames {
                let mut q = source.rotation(k, j).normalize();
                if q.dot(prev) < 0.0 {
                    q = -q;
                }
                prev = q;
                let c = q.to_array();
                if short {
                    out.put(bytemuck::cast_slice(&c.map(|x| snorm16(x).to_le_bytes())))?;
                } else {
                    out.put(bytemuck::cast_slice(&c.map(f32::to_le_bytes)))?;
                }
            }
            out.finish()
        }),
    );
    if short {
        g.accessors[a]["normalized"] = json!(true);
    }
    a
}

/// Records `opts.seconds` of `sim` and writes the animated GLB to `w`.
pub fn write_animated_glb(
    skeleton: &Skeleton,
    tree: &TreeMesh,
    sim: &mut Sim,
    opts: &AnimationOptions,
    w: &mut dyn Write,
) -> Result<Clip, AnimatedError> {
    let clip = record(sim, opts)?;
    write_glb(skeleton, tree, &clip, w)?;
    Ok(clip)
}
