//! The wind-and-gravity model: the skeleton's state, its parameters and one
//! fixed step of simulated time. Reads a [`Skeleton`]; writes a [`Pose`] that
//! [`super::deform()`] and the exporters apply to meshes.
//!
//! State per node (arrays in the model's own order, breadth-first within
//! subtree chunks so consecutive nodes rarely depend on each other and large
//! trees step on all cores; mapped to [`NodeId`] at the edges): the node's rotation from rest relative to its
//! parent (`local`), its rotation from rest (`world`), its current tip `p1` and
//! the tip's velocity `vel`. The current `p0` is always the parent's current
//! `p1` (carried), so joints hold by construction. One step, parents first:
//!
//! 1. **Carry**: the node takes its parent's rotation of this step
//!    (`world = parent.world * local`), so its `p0` is the parent's new `p1`.
//! 2. **Forces**: `vel += wind(t) / sqrt(mass) * dt`, `vel += (0, -mass, 0) * dt`.
//! 3. **Projection**: the branch rotates about `p0` by the rotation taking the
//!    direction of `p1 - p0` to that of `p1 + vel * dt - p0` (length kept
//!    exactly); `vel` becomes the tip's real displacement over `dt`.
//! 4. **Restitution**: `vel` gains `stiffness * a0 * phi^2` towards the rest
//!    direction (the initial direction carried by the parent's rotation),
//!    perpendicular to the branch, `phi` the angle between the two.
//! 5. **Damping**: `vel *= damping`.
//!
//! Steps 2-5 are one branch-free kernel written over lanes (a trait): four
//! consecutive independent nodes go through it together in AVX's four f64
//! lanes where the CPU has AVX (checked at run time), else two in SSE2's,
//! bit for bit what each would get alone (the same IEEE operations in the
//! same order, no fused multiply-add), so the result never depends on the
//! layout or the CPU; zero-length, detached and degenerate nodes take the
//! general step with every special case.
//!
//! State is kept in f64 (a million steps keep lengths to about 1e-15); the
//! [`Pose`] handed to meshes is f32. [`FixedStep`] spends wall time in whole
//! steps, so the motion does not depend on the frame rate; the wind's `t` is
//! simulated time.

use super::kernel::{Dynamic, Fixed, StepConsts, NO_PARENT};
use super::layout::{self, Layout, Plan, PARALLEL_MIN_NODES};
use super::Pose;
use crate::skeleton::{NodeId, Skeleton};
use glam::{DQuat, DVec3, Quat, Vec3};
use rayon::prelude::*;

pub use super::kernel::angle_of;

/// The assignment's wind at simulated time `t`: `(u(t), v(t))`, the x and z
/// components before scaling and turning.
pub fn wind(t: f64) -> (f64, f64) {
    const PHASE: f64 = 56485.0;
    let u = 4.0 * t.sin() + 2.0 * (2.5 * t).sin() + 0.4 * (5.0 * t).sin();
    let v = 4.0 * (t + PHASE).cos() + 2.0 * (2.5 * t + PHASE).cos() + 0.4 * (5.0 * t + PHASE).cos();
    (u, v)
}

/// The model's parameters; [`Default`] reproduces the assignment.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SimParams {
    /// Step of simulated time, seconds (default 0.01).
    pub dt: f64,
    /// Velocity factor kept after each step, in `[0, 1]` (default 0.7).
    pub damping: f64,
    /// Restitution factor: a bend of `phi` adds `stiffness * a0 * phi^2` (default 1000).
    pub stiffness: f64,
    /// Factor on the wind's strength (default 1; 0 turns the wind off).
    pub wind_scale: f64,
    /// Turn of the wind about +Y, radians (default 0: the assignment's `(u, 0, v)`).
    pub wind_direction: f64,
    /// Factor on gravity (default 1; 0 turns it off).
    pub gravity_scale: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            dt: 0.01,
            damping: 0.7,
            stiffness: 1000.0,
            wind_scale: 1.0,
            wind_direction: 0.0,
            gravity_scale: 1.0,
        }
    }
}

/// Largest step of simulated time accepted, seconds.
pub const MAX_DT: f64 = 1.0;
/// Largest `|wind_scale|`, `|gravity_scale|` and `stiffness` accepted.
pub const MAX_FACTOR: f64 = 1e6;

/// Why a simulation could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A parameter out of its range.
    #[error("simulation parameter {name} = {value} is invalid: {expected}")]
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// A node with a non-finite coordinate or radius, or a negative radius.
    #[error("skeleton node {node}: {what}")]
    BadNode {
        /// The node's id.
        node: u32,
        /// What is wrong with it.
        what: &'static str,
    },
    /// The skeleton's links are broken.
    #[error("skeleton links: {0}")]
    Links(String),
    /// The skeleton is larger than ids can address.
    #[error("the skeleton has {0} nodes, more than the simulation's limit of {limit}", limit = u32::MAX - 1)]
    TooManyNodes(usize),
}

impl SimParams {
    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<(), SimError> {
        let check = |name, value: f64, ok: bool, expected| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(SimError::Parameter {
                    name,
                    value,
                    expected,
                })
            }
        };
        check(
            "dt",
            self.dt,
            self.dt > 0.0 && self.dt <= MAX_DT,
            "a step in (0, 1] seconds",
        )?;
        check(
            "damping",
            self.damping,
            (0.0..=1.0).contains(&self.damping),
            "a factor in [0, 1]",
        )?;
        check(
            "stiffness",
            self.stiffness,
            (0.0..=MAX_FACTOR).contains(&self.stiffness),
            "a factor in [0, 1e6]",
        )?;
        check(
            "wind_scale",
            self.wind_scale,
            self.wind_scale.abs() <= MAX_FACTOR,
            "a factor in [-1e6, 1e6]",
        )?;
        check(
            "wind_direction",
            self.wind_direction,
            true,
            "a finite angle in radians",
        )?;
        check(
            "gravity_scale",
            self.gravity_scale,
            self.gravity_scale.abs() <= MAX_FACTOR,
            "a factor in [-1e6, 1e6]",
        )?;
        Ok(())
    }
}

/// The rotation taking the direction of `a` to that of `b`, along the
/// shortest arc. Never NaN: zero or non-finite input gives the identity,
/// opposite directions a half turn about an axis perpendicular to `a`.
pub fn rotation_between(a: DVec3, b: DVec3) -> DQuat {
    let (la, lb) = (a.length(), b.length());
    if !(la > 0.0 && lb > 0.0 && la.is_finite() && lb.is_finite()) {
        return DQuat::IDENTITY;
    }
    let (a, b) = (a / la, b / lb);
    let w = 1.0 + a.dot(b);
    if w < 1e-12 {
        // (Nearly) opposite: any perpendicular axis is a shortest arc.
        let axis = a.any_orthonormal_vector();
        return DQuat::from_xyzw(axis.x, axis.y, axis.z, 0.0);
    }
    let c = a.cross(b);
    DQuat::from_xyzw(c.x, c.y, c.z, w).normalize()
}

/// Per-step figures of how well the model keeps its invariants.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Measures {
    /// Largest `|length - rest length| / rest length` over branches.
    pub max_length_error: f64,
    /// Largest distance between where a node's transform and its parent's
    /// put their shared joint (the [`Pose`] the mesh sees, in f32).
    pub max_p0_gap: f64,
    /// Largest angle, degrees, between a branch and its rest direction carried
    /// by its parent (the angle the restitution acts on).
    pub max_bend_degrees: f64,
    /// Largest angle, degrees, between a branch and its initial direction.
    pub max_sway_degrees: f64,
    /// Largest tip distance from the tree's rest root (bounded region).
    pub max_extent: f64,
}

/// The wind-and-gravity simulation of one skeleton.
#[derive(Clone, Debug)]
pub struct Sim {
    pub(super) params: SimParams,
    pub(super) fixed: Vec<Fixed>,
    /// Rest `p0` minus the parent's rest `p1` by model index (zero when
    /// attached; a root: its rest `p0`).
    pub(super) offsets: Vec<DVec3>,
    pub(super) state: Vec<Dynamic>,
    /// Rest `p0` and `p1` by model index.
    rest_p0: Vec<DVec3>,
    rest_p1: Vec<DVec3>,
    /// Model index -> node id and node id -> model index (`None`: the identity).
    to_node: Option<(Vec<u32>, Vec<u32>)>,
    pub(super) plan: Option<Plan>,
    pub(super) time: f64,
    steps: u64,
}

impl Sim {
    /// Sets up the model at rest for `skeleton` (velocity 0, time 0).
    pub fn new(skeleton: &Skeleton, params: SimParams) -> Result<Sim, SimError> {
        Sim::with_layout(skeleton, params, true)
    }

    /// [`Sim::new`], optionally never splitting steps over threads (tests
    /// compare both layouts).
    pub(crate) fn with_layout(
        skeleton: &Skeleton,
        params: SimParams,
        parallel: bool,
    ) -> Result<Sim, SimError> {
        params.validate()?;
        let n = skeleton.len();
        if n >= NO_PARENT as usize {
            return Err(SimError::TooManyNodes(n));
        }
        skeleton.check_links().map_err(SimError::Links)?;
        for (i, node) in skeleton.nodes.iter().enumerate() {
            let bad = |what| {
                Err(SimError::BadNode {
                    node: i as u32,
                    what,
                })
            };
            if !(node.p0.is_finite() && node.p1.is_finite()) {
                return bad("non-finite end point");
            }
            if !(node.a0.is_finite() && node.a1.is_finite()) {
                return bad("non-finite radius");
            }
            if node.a0 < 0.0 || node.a1 < 0.0 {
                return bad("negative radius");
            }
        }
        let Layout {
            fixed,
            offsets,
            rest_p0,
            rest_p1,
            to_node,
            plan,
        } = Layout::new(skeleton, parallel);
        let mut sim = Sim {
            params,
            fixed,
            offsets,
            state: vec![Dynamic::REST; n],
            rest_p0,
            rest_p1,
            to_node,
            plan,
            time: 0.0,
            steps: 0,
        };
        sim.reset();
        Ok(sim)
    }

    /// Back to rest: velocity 0, time 0.
    pub fn reset(&mut self) {
        for (d, &p1) in self.state.iter_mut().zip(&self.rest_p1) {
            *d = Dynamic {
                p1,
                ..Dynamic::REST
            };
        }
        self.time = 0.0;
        self.steps = 0;
    }

    /// The parameters in force.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Changes the parameters (checked); the state is kept.
    pub fn set_params(&mut self, params: SimParams) -> Result<(), SimError> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.fixed.len()
    }

    /// True when the skeleton has no node.
    pub fn is_empty(&self) -> bool {
        self.fixed.is_empty()
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken since rest.
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    /// This step's constants (wind at the current time).
    pub(super) fn consts(&self) -> StepConsts {
        let p = &self.params;
        let (u, v) = wind(self.time);
        let (s, c) = p.wind_direction.sin_cos();
        // Turn (u, 0, v) about +Y by wind_direction.
        let w = DVec3::new(c * u + s * v, 0.0, -s * u + c * v) * p.wind_scale;
        StepConsts {
            wind_dt: w * p.dt,
            gravity_dt: p.gravity_scale * p.dt,
            dt: p.dt,
            damping_inv_dt: p.damping / p.dt,
            damping_stiffness: p.damping * p.stiffness,
        }
    }

    /// Advances simulated time by one step of `dt`.
    pub fn step(&mut self) {
        let k = self.consts();
        layout::step(
            self.plan.as_ref(),
            &self.fixed,
            &self.offsets,
            &k,
            &mut self.state,
        );
        self.time += self.params.dt;
        self.steps += 1;
    }
}

impl Sim {
    /// Takes `n` steps.
    pub fn steps(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// The model index of node `id`.
    #[inline]
    fn index_of(&self, id: NodeId) -> usize {
        match &self.to_node {
            None => id.index(),
            Some((_, index_of)) => index_of[id.index()] as usize,
        }
    }

    /// The node id at model index `i`.
    #[inline]
    fn node_at(&self, i: usize) -> usize {
        match &self.to_node {
            None => i,
            Some((order, _)) => order[i] as usize,
        }
    }

    /// Current `p0` at model index `i`.
    #[inline]
    fn p0_at(&self, i: usize) -> DVec3 {
        let f = &self.fixed[i];
        if f.parent == NO_PARENT {
            return self.offsets[i];
        }
        let p = &self.state[f.parent as usize];
        if f.detached {
            p.p1 + p.world * self.offsets[i]
        } else {
            p.p1
        }
    }

    /// Current start and end points of every node, by node id.
    pub fn positions(&self) -> Vec<(DVec3, DVec3)> {
        let mut out = vec![(DVec3::ZERO, DVec3::ZERO); self.len()];
        for i in 0..self.len() {
            out[self.node_at(i)] = (self.p0_at(i), self.state[i].p1);
        }
        out
    }

    /// Current end point of every node, by node id (f64).
    pub fn tips(&self) -> Vec<DVec3> {
        let mut out = vec![DVec3::ZERO; self.len()];
        self.tips_into(&mut out);
        out
    }

    /// Writes the current end point of every node, by node id, into `out`
    /// (resized to the node count).
    pub fn tips_into(&self, out: &mut Vec<DVec3>) {
        out.resize(self.len(), DVec3::ZERO);
        for (i, d) in self.state.iter().enumerate() {
            out[self.node_at(i)] = d.p1;
        }
    }

    /// Current `(p0, p1)` of node `id` (f64).
    pub fn node_points(&self, id: NodeId) -> (DVec3, DVec3) {
        let i = self.index_of(id);
        (self.p0_at(i), self.state[i].p1)
    }

    /// Tip velocity stored for node `id` (after damping).
    pub fn velocity(&self, id: NodeId) -> DVec3 {
        self.state[self.index_of(id)].vel
    }

    /// Mass of node `id`: its `a1` plus its children's masses.
    pub fn mass(&self, id: NodeId) -> f64 {
        self.fixed[self.index_of(id)].mass
    }

    /// Node `id`'s rotation from rest relative to its parent's (f64).
    pub fn local_rotation(&self, id: NodeId) -> DQuat {
        self.state[self.index_of(id)].local
    }

    /// The current pose: per node, by id, its rotation and translation from rest.
    pub fn pose(&self) -> Pose {
        let mut pose = Pose::rest(self.len());
        self.write_pose(&mut pose);
        pose
    }

    /// Writes the current pose into `pose` (resized to the node count).
    pub fn write_pose(&self, pose: &mut Pose) {
        let n = self.len();
        pose.rotations.resize(n, Quat::IDENTITY);
        pose.translations.resize(n, Vec3::ZERO);
        // By node id (a gather from the model's order), in parallel when large.
        pose.rotations
            .par_iter_mut()
            .zip(pose.translations.par_iter_mut())
            .enumerate()
            .with_min_len(PARALLEL_MIN_NODES)
            .for_each(|(id, (rot, tr))| {
                let i = self.index_of(NodeId(id as u32));
                let r = self.state[i].world;
                *rot = r.as_quat().normalize();
                *tr = (self.p0_at(i) - r * self.rest_p0[i]).as_vec3();
            });
    }

    /// Every node's rotation from rest relative to its parent's, by id, as
    /// f32 unit quaternions: a joint's local rotation in an animated export.
    pub fn local_rotations(&self) -> Vec<Quat> {
        let mut out = vec![Quat::IDENTITY; self.len()];
        for (i, d) in self.state.iter().enumerate() {
            out[self.node_at(i)] = d.local.as_quat().normalize();
        }
        out
    }

    /// How well the invariants hold now, over every node.
    pub fn measure(&self) -> Measures {
        let pose = self.pose();
        let mut m = Measures::default();
        let root = self
            .fixed
            .iter()
            .position(|f| f.parent == NO_PARENT)
            .map_or(DVec3::ZERO, |i| self.rest_p0[i]);
        for i in 0..self.len() {
            let f = &self.fixed[i];
            let d = &self.state[i];
            let p0 = self.p0_at(i);
            let axis = d.p1 - p0;
            m.max_extent = m.max_extent.max((d.p1 - root).length());
            if f.len > 0.0 {
                let len = axis.length();
                m.max_length_error = m.max_length_error.max((len - f.len).abs() / f.len);
                let dir0 = f.axis0 / f.len;
                let sway = crate::skeleton::angle_between(axis.as_vec3(), dir0.as_vec3());
                let rest_dir = if f.parent == NO_PARENT {
                    dir0
                } else {
                    self.state[f.parent as usize].world * dir0
                };
                let bend = angle64(axis, rest_dir);
                m.max_bend_degrees = m.max_bend_degrees.max(bend.to_degrees());
                m.max_sway_degrees = m.max_sway_degrees.max((sway as f64).to_degrees());
            }
            if f.parent != NO_PARENT {
                // The joint as the node's transform and the parent's place it.
                let (id, pid) = (self.node_at(i), self.node_at(f.parent as usize));
                let mine = pose.affine(id).transform_point3(self.rest_p0[i].as_vec3());
                let joint_in_parent = self.rest_p1[f.parent as usize] + self.offsets[i];
                let theirs = pose.affine(pid).transform_point3(joint_in_parent.as_vec3());
                m.max_p0_gap = m.max_p0_gap.max((mine - theirs).length() as f64);
            }
        }
        m
    }
}

/// Angle between two vectors (atan2 of |cross| and dot, f64).
fn angle64(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Most steps one [`FixedStep::advance`] takes by default (a second at the default `dt`).
pub const DEFAULT_MAX_STEPS_PER_ADVANCE: u32 = 100;

/// Runs a [`Sim`] in real time with fixed steps: elapsed wall time is
/// accumulated and spent in whole steps of `dt`, so the motion does not
/// depend on the display's frame rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedStep {
    accumulator: f64,
    /// Most steps one call takes; time beyond them is dropped (a long stall
    /// does not make the next frame catch up for seconds).
    pub max_steps: u32,
}

impl Default for FixedStep {
    fn default() -> Self {
        FixedStep {
            accumulator: 0.0,
            max_steps: DEFAULT_MAX_STEPS_PER_ADVANCE,
        }
    }
}

impl FixedStep {
    /// An empty accumulator with the default step cap.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `elapsed` seconds (negative or non-finite counts as 0) and takes
    /// as many whole steps as they pay for; returns the number taken.
    pub fn advance(&mut self, sim: &mut Sim, elapsed: f64) -> u32 {
        if elapsed.is_finite() && elapsed > 0.0 {
            self.accumulator += elapsed;
        }
        let dt = sim.params().dt;
        let mut taken = 0;
        // A small tolerance so 0.1 s of frames pays for 10 steps despite rounding.
        while self.accumulator >= dt * (1.0 - 1e-9) {
            if taken == self.max_steps {
                self.accumulator = 0.0;
                break;
            }
            sim.step();
            self.accumulator -= dt;
            taken += 1;
        }
        self.accumulator = self.accumulator.max(0.0);
        taken
    }

    /// Time accumulated but not yet stepped, as a fraction of `dt` (for
    /// interpolating between the last two steps).
    pub fn alpha(&self, sim: &Sim) -> f64 {
        (self.accumulator / sim.params().dt).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use glam::Vec3;

    fn dirs() -> Vec<DVec3> {
        let mut v = vec![
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            -DVec3::X,
            -DVec3::Y,
            -DVec3::Z,
            DVec3::new(1.0, 1e-9, 0.0),
            DVec3::new(0.3, -0.4, 0.5),
            DVec3::new(1e-30, 0.0, 1e-30),
            DVec3::new(1e30, -1e30, 1.0),
        ];
        let mut rng = crate::rng::Pcg32::seeded(7);
        for _ in 0..200 {
            let mut r = || rng.next_f32() as f64 * 2.0 - 1.0;
            v.push(DVec3::new(r(), r(), r()));
        }
        v
    }

    #[test]
    fn rotation_between_takes_a_to_b_and_is_never_nan() {
        for a in dirs() {
            for b in dirs() {
                for b in [
                    b,
                    -a,
                    a,
                    a * 3.0,
                    -a * 1e-3,
                    -a + a.any_orthonormal_vector() * 1e-13,
                ] {
                    let q = rotation_between(a, b);
                    assert!(
                        q.is_finite() && (q.length() - 1.0).abs() < 1e-12,
                        "{a} {b}: {q}"
                    );
                    let got = q * a.normalize();
                    assert!(
                        (got - b.normalize()).length() < 1e-6,
                        "{a} -> {b}: got {got}"
                    );
                }
            }
        }
        assert_eq!(rotation_between(DVec3::Y, DVec3::Y), DQuat::IDENTITY);
        let half = rotation_between(DVec3::Y, -DVec3::Y);
        assert!((half * DVec3::Y + DVec3::Y).length() < 1e-15);
        for bad in [DVec3::ZERO, DVec3::NAN, DVec3::INFINITY] {
            assert_eq!(rotation_between(bad, DVec3::X), DQuat::IDENTITY);
            assert_eq!(rotation_between(DVec3::X, bad), DQuat::IDENTITY);
        }
    }

    #[test]
    fn wind_is_the_assignments() {
        let (u, v) = wind(0.0);
        assert_eq!(u, 0.0);
        assert!((v - 6.4 * 56485f64.cos()).abs() < 1e-12);
        let t = 1.7f64;
        let (u, _) = wind(t);
        assert!(
            (u - (4.0 * t.sin() + 2.0 * (2.5 * t).sin() + 0.4 * (5.0 * t).sin())).abs() < 1e-15
        );
    }

    #[test]
    fn parameters_are_checked_by_name() {
        let ok = SimParams::default();
        ok.validate().unwrap();
        let cases: [(&str, SimParams); 7] = [
            ("dt", SimParams { dt: 0.0, ..ok }),
            ("dt", SimParams { dt: f64::NAN, ..ok }),
            ("damping", SimParams { damping: 1.5, ..ok }),
            (
                "stiffness",
                SimParams {
                    stiffness: -1.0,
                    ..ok
                },
            ),
            (
                "wind_scale",
                SimParams {
                    wind_scale: f64::INFINITY,
                    ..ok
                },
            ),
            (
                "wind_direction",
                SimParams {
                    wind_direction: f64::NAN,
                    ..ok
                },
            ),
            (
                "gravity_scale",
                SimParams {
                    gravity_scale: 1e9,
                    ..ok
                },
            ),
        ];
        for (name, p) in cases {
            match p.validate() {
                Err(SimError::Parameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name}: {other:?}"),
            }
            let sk = chain(&[1.0]);
            assert!(Sim::new(&sk, p).is_err());
        }
    }

    /// A vertical chain of branches with the given lengths, radii 0.1 down to 0.05.
    pub(in crate::sim) fn chain(lengths: &[f32]) -> Skeleton {
        let mut s = Skeleton::default();
        let mut parent = None;
        let mut y = 0.0;
        for (i, &l) in lengths.iter().enumerate() {
            let a0 = 0.1 - 0.05 * i as f32 / lengths.len() as f32;
            let id = s.push(
                parent,
                Vec3::new(0.0, y, 0.0),
                Vec3::new(0.0, y + l, 0.0),
                a0,
                a0 * 0.9,
            );
            y += l;
            parent = Some(id);
        }
        s
    }

    #[test]
    fn bad_nodes_are_errors() {
        let mut s = chain(&[1.0, 1.0]);
        s.nodes[1].p1.x = f32::NAN;
        assert_eq!(
            Sim::new(&s, SimParams::default()).unwrap_err(),
            SimError::BadNode {
                node: 1,
                what: "non-finite end point"
            }
        );
        let mut s = chain(&[1.0, 1.0]);
        s.nodes[0].a1 = -1.0;
        assert!(matches!(
            Sim::new(&s, SimParams::default()),
            Err(SimError::BadNode { node: 0, .. })
        ));
        let mut s = chain(&[1.0, 1.0]);
        s.nodes[0].children.clear();
        assert!(matches!(
            Sim::new(&s, SimParams::default()),
            Err(SimError::Links(_))
        ));
    }

    fn assert_sound(sim: &Sim, sk: &Skeleton) {
        for (i, (p0, p1)) in sim.positions().into_iter().enumerate() {
            assert!(p0.is_finite() && p1.is_finite(), "node {i}");
            let rest = (sk.nodes[i].p1.as_dvec3() - sk.nodes[i].p0.as_dvec3()).length();
            assert!(
                ((p1 - p0).length() - rest).abs() <= 1e-9 * rest.max(1.0),
                "node {i}"
            );
            if let Some(p) = sk.nodes[i].parent {
                let (_, pp1) = sim.node_points(p);
                let offset = (sk.nodes[i].p0 - sk.node(p).p1).length() as f64;
                assert!(((p0 - pp1).length() - offset).abs() < 1e-9, "node {i}");
            }
        }
        let pose = sim.pose();
        assert!(pose.rotations.iter().all(|q| q.is_finite()));
        assert!(pose.translations.iter().all(|t| t.is_finite()));
    }

    #[test]
    fn zero_length_and_zero_mass_branches_are_handled() {
        // A zero-length branch in the middle, massless tips, a detached child.
        let mut s = chain(&[1.0, 0.0, 0.5]);
        let tip = s.push(
            Some(NodeId(2)),
            Vec3::new(0.0, 1.5, 0.0),
            Vec3::new(0.3, 1.8, 0.0),
            0.0,
            0.0,
        );
        s.push(
            Some(tip),
            Vec3::new(0.3, 1.8, 0.0),
            Vec3::new(0.3, 1.8, 0.0),
            0.0,
            0.0,
        );
        s.push(
            Some(NodeId(0)),
            Vec3::new(0.1, 1.0, 0.0),
            Vec3::new(0.5, 1.2, 0.0),
            0.02,
            0.01,
        );
        let mut zero = Skeleton::default();
        zero.push(None, Vec3::ONE, Vec3::ONE, 0.0, 0.0);
        for sk in [s, zero, Skeleton::default()] {
            for wind_scale in [1.0, 100.0] {
                let p = SimParams {
                    wind_scale,
                    ..SimParams::default()
                };
                let mut sim = Sim::new(&sk, p).unwrap();
                for _ in 0..2000 {
                    sim.step();
                }
                assert_sound(&sim, &sk);
            }
        }
    }

    #[test]
    fn a_massless_branch_feels_no_wind_and_stays_at_rest() {
        let mut s = Skeleton::default();
        s.push(None, Vec3::ZERO, Vec3::Y, 0.0, 0.0);
        let mut sim = Sim::new(&s, SimParams::default()).unwrap();
        sim.steps(100);
        assert_eq!(sim.node_points(NodeId(0)).1, DVec3::Y);
        assert_eq!(sim.mass(NodeId(0)), 0.0);
    }

    #[test]
    fn mass_is_the_subtree_sum_of_a1() {
        let mut s = chain(&[1.0, 1.0]);
        s.push(
            Some(NodeId(0)),
            Vec3::Y,
            Vec3::new(1.0, 1.0, 0.0),
            0.07,
            0.5,
        );
        let sim = Sim::new(&s, SimParams::default()).unwrap();
        let a1: Vec<f64> = s.nodes.iter().map(|n| n.a1 as f64).collect();
        assert!((sim.mass(NodeId(0)) - (a1[0] + a1[1] + a1[2])).abs() < 1e-12);
        assert_eq!(sim.mass(NodeId(1)), a1[1]);
    }

    #[test]
    fn gravity_bends_a_horizontal_branch_down_and_restitution_holds_it() {
        let mut s = Skeleton::default();
        s.push(None, Vec3::ZERO, Vec3::X, 0.1, 0.1);
        let p = SimParams {
            wind_scale: 0.0,
            ..SimParams::default()
        };
        let mut sim = Sim::new(&s, p).unwrap();
        sim.steps(5000);
        let (_, p1) = sim.node_points(NodeId(0));
        assert!(p1.y < 0.0, "{p1}");
        // At rest restitution balances gravity: 0.7 k a0 phi^2 = m dt (cos phi).
        let phi = (-p1.y).atan2(p1.x);
        let want = (0.1f64 * 0.01 / (0.7 * 1000.0 * 0.1)).sqrt();
        assert!((phi - want).abs() < 0.05 * want, "{phi} vs {want}");
        let before = sim.tips();
        sim.step();
        assert!((sim.tips()[0] - before[0]).length() < 1e-12);
    }

    #[test]
    fn wind_direction_turns_the_push() {
        let mut s = Skeleton::default();
        s.push(None, Vec3::ZERO, Vec3::Y, 0.05, 0.05);
        let tip_after = |dir: f64| {
            let p = SimParams {
                wind_direction: dir,
                gravity_scale: 0.0,
                ..SimParams::default()
            };
            let mut sim = Sim::new(&s, p).unwrap();
            sim.steps(150);
            sim.node_points(NodeId(0)).1
        };
        let a = tip_after(0.0);
        let b = tip_after(std::f64::consts::FRAC_PI_2);
        // Turned by 90 degrees about +Y: (x, z) -> (z, -x).
        assert!((DVec3::new(a.z, a.y, -a.x) - b).length() < 1e-9, "{a} {b}");
        assert!(a.x.abs() + a.z.abs() > 1e-3);
    }

    #[test]
    fn fixed_step_is_independent_of_the_frame_rate() {
        let sk = chain(&[1.0, 1.0]);
        let mut counts = Vec::new();
        for fps in [30.0, 60.0, 144.0, 1000.0] {
            let mut sim = Sim::new(&sk, SimParams::default()).unwrap();
            let mut clock = FixedStep::new();
            let mut steps = 0;
            for _ in 0..(fps as usize * 2) {
                steps += clock.advance(&mut sim, 1.0 / fps);
            }
            assert!((sim.time() - steps as f64 * 0.01).abs() < 1e-9);
            assert!(clock.alpha(&sim) < 1.0);
            counts.push((steps, sim.tips()));
        }
        for (steps, tips) in &counts {
            assert!((199..=200).contains(steps), "{steps}");
            if *steps == counts[0].0 {
                assert_eq!(tips, &counts[0].1);
            }
        }
        let mut sim = Sim::new(&sk, SimParams::default()).unwrap();
        let mut clock = FixedStep::new();
        assert_eq!(clock.advance(&mut sim, 10.0), DEFAULT_MAX_STEPS_PER_ADVANCE);
        assert_eq!(
            clock.advance(&mut sim, 0.0),
            0,
            "a stall's excess is dropped"
        );
        assert_eq!(clock.advance(&mut sim, -1.0), 0);
        assert_eq!(clock.advance(&mut sim, f64::NAN), 0);
        assert_eq!(clock.advance(&mut sim, 0.025), 2);
    }
}
