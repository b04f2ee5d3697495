//! The physical wind model: the skeleton as a tree of rigid wooden segments
//! in SI units, joined at their `p0` by elastic joints, moved by gravity and
//! by aerodynamic drag in a gusty wind.
//!
//! - **Scale.** The rest skeleton's largest bounding-box extent is taken as
//!   [`SimParams::tree_size`] metres (default 10: SmallTree is a 10 m tree;
//!   at 8 iterations that is 2.0 m per model unit).
//! - **Wood.** Each segment is a frustum of wood of the wood's density, of
//!   radii `a0` and `a1` or, where those are thinner, the pipe model's
//!   (Shinozaki et al. 1964, Leonardo's rule): a branch carries the shoots at
//!   the tips beyond it, so its cross-section is at least theirs together,
//!   each shoot [`Physics::shoot_radius`] thick. A grammar's radius decay
//!   (SmallTree's 0.88 per segment) draws the periphery of a tree grown to
//!   many iterations thinner than any living shoot; the simulated wood does
//!   not follow it below that.
//! - **Leaves.** a leafy segment (base radius under
//!   [`Physics::leaf_cutoff`] of the root's, as the meshes draw leaves) adds
//!   leaves and their mass: the crown carries [`Physics::leaf_area_index`]
//!   times its projected area (the ellipse in the leafy branches' horizontal
//!   extent), spread evenly over the leafy branches' length, so a grammar
//!   grown further spreads the same foliage over more, smaller twigs. The
//!   mass is spread evenly along each segment.
//! - **Stiffness.** A segment's bending stiffness is `E I / L`, with
//!   `I = pi r^4 / 4` the second moment of area (for a taper from `a0` to
//!   `a1`, the `I` whose compliance `L / (E I)` equals the tapered rod's,
//!   `3 pi a0³ a1³ / (4 (a0² + a0 a1 + a1²))`). Each joint takes the halves of
//!   the segments on either side of it in series, `1 / k = L_p / (2 E I_p) +
//!   L / (2 E I)` (the ground under a root is rigid), as discrete elastic rods
//!   put a vertex's bending on the half-edges around it: the segments' shape
//!   between joints is then second-order accurate, where a joint holding its
//!   whole segment's compliance makes a coarse chain several times too soft
//!   (a cantilever of one segment would sag four times too far). It resists
//!   the joint's rotation from rest in every direction (twist as bending: a
//!   simplification, wood twists more easily, but twist barely shows in a
//!   tree's sway). Each joint is damped at [`Physics::damping_ratio`] of the
//!   oscillator its stiffness makes with its subtree's inertia.
//! - **Grown under its weight.** A tree grows into its shape under gravity
//!   (reaction wood holds each branch's posture), so by default each joint
//!   holds, at rest, the moment its subtree's weight puts on it: with no
//!   wind the tree stays as grown and the wind moves it about that shape
//!   ([`Physics::grown_under_gravity`]; off, the grown shape is unloaded and
//!   sags under its weight, as a beam built straight does).
//! - **Loads.** Gravity at each segment's centre of mass; drag
//!   `1/2 rho C_d A |v| v` at its midpoint on the velocity relative to the
//!   air, from the wind field of `wind` (a mean wind with seeded gusts that
//!   vary in time and, coherently, in space). A bare branch's on the part
//!   normal to it, on its projected area `2 r L`; the crown's (its leaves
//!   and leafy twigs shelter each other, so a crown is measured whole) on
//!   all of it, the crown's `C_d` times its frontal area (the ellipse in the
//!   leafy branches' extent facing the wind) shared out over the leafy
//!   branches by length.
//! - **Dynamics.** The articulated-body algorithm (Featherstone) solves the
//!   coupled equations of the whole tree exactly in two passes per step,
//!   one from the tips in, one from the root out (see `kernel`); Coriolis
//!   and centrifugal terms are left out (small at a branch's angular
//!   speeds; damping and drag keep the energy bounded).
//! - **Integrator.** Semi-implicit Euler: velocities first, with the
//!   spring's force taken at the step's end (it adds `dt c + dt² k` to each
//!   joint's inertia, which the algorithm absorbs at no cost) and the drag
//!   semi-implicitly (no step can reverse the air's relative velocity), then
//!   the rotations with the new velocities. Stiff thin segments are damped
//!   instead of blowing up, so any `dt` up to 1/30 s runs every tree within
//!   the limits without tuning.

mod algebra;
pub(super) mod kernel;
mod wind;

use super::kernel::{Dynamic, Fixed, NO_PARENT};
use super::layout::{try_filled, Plan};
use super::model::SimError;
use super::params::{Physics, SimParams};
use glam::{DQuat, DVec3};
use kernel::{Body, Motion, ParentNew, ParentOld, PhysConsts, Range, Slot, ACC, SLOT};
use rayon::prelude::*;
use wind::{WindField, WindSpec};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.80665;

/// The rest skeleton as the physical model reads it, in the model's order.
pub(super) struct Geometry<'a> {
    pub(super) fixed: &'a [Fixed],
    pub(super) offsets: &'a [DVec3],
    pub(super) rest_p0: &'a [DVec3],
    pub(super) rest_p1: &'a [DVec3],
    pub(super) radii: &'a [[f32; 2]],
}

/// The physical model's constants and state beyond [`Dynamic`].
#[derive(Clone, Debug)]
pub(super) struct Physical {
    bodies: Vec<Body>,
    /// Subtree masses, kg (by model index).
    subtree_mass: Vec<f64>,
    motion: Vec<Motion>,
    slots: Vec<Slot>,
    accel: Vec<[f64; 6]>,
    /// What each chunk's root hands up to its parent (a top node).
    chunk_out: Vec<[f64; ACC]>,
    wind: WindField,
    scale: f64,
    gravity: f64,
    dt: f64,
    /// Total leaf area, m².
    leaf_area: f64,
}

/// Bytes the physical model allocates per node beyond the common arrays.
pub(super) const BYTES_PER_NODE: u64 = (std::mem::size_of::<Body>()
    + std::mem::size_of::<f64>()
    + std::mem::size_of::<Motion>()
    + std::mem::size_of::<Slot>()
    + std::mem::size_of::<[f64; 6]>()) as u64;
/// Bytes per node [`Physical::configure`] holds only while it runs (subtree
/// sums and shoot counts), beside the arrays above.
pub(super) const SCRATCH_PER_NODE: u64 =
    (std::mem::size_of::<(f64, DVec3, f64)>() + std::mem::size_of::<u32>()) as u64;

/// The frustum `I` whose compliance matches a rod tapering from `r0` to `r1`.
fn second_moment(r0: f64, r1: f64) -> f64 {
    // The thin end is taken no thinner than half the base, so a cone keeps
    // a finite stiffness.
    let r1 = r1.max(0.5 * r0);
    let den = r0 * r0 + r0 * r1 + r1 * r1;
    if den > 0.0 {
        3.0 * std::f64::consts::PI * (r0 * r1).powi(3) / (4.0 * den)
    } else {
        0.0
    }
}

impl Physical {
    /// Sets up the model of `geo` at rest under `params`.
    pub(super) fn new(
        geo: &Geometry<'_>,
        params: &SimParams,
        plan: Option<&Plan>,
    ) -> Result<Physical, SimError> {
        let n = geo.fixed.len();
        let chunks = plan.map_or(0, |p| p.chunks().len());
        let mut p = Physical {
            bodies: try_filled(n, Body::default())?,
            subtree_mass: try_filled(n, 0.0)?,
            motion: try_filled(n, Motion::default())?,
            slots: try_filled(n, [0.0; SLOT])?,
            accel: try_filled(n, [0.0; 6])?,
            chunk_out: try_filled(chunks, [0.0; ACC])?,
            wind: WindField::new(wind_spec(params), DVec3::ZERO, DVec3::ONE, 0.0),
            scale: 1.0,
            gravity: 0.0,
            dt: params.dt,
            leaf_area: 0.0,
        };
        p.configure(geo, params)?;
        p.reset(geo);
        Ok(p)
    }

    /// Back to rest: joints still, at their rest points.
    pub(super) fn reset(&mut self, geo: &Geometry<'_>) {
        for (m, &p0) in self.motion.iter_mut().zip(geo.rest_p0) {
            *m = Motion {
                p0,
                ..Motion::default()
            };
        }
        self.slots.iter_mut().for_each(|s| *s = [0.0; SLOT]);
        self.accel.iter_mut().for_each(|a| *a = [0.0; 6]);
    }

    /// Takes over a pose from the other model: joints at their current
    /// points, every segment still.
    pub(super) fn take_pose(&mut self, geo: &Geometry<'_>, state: &[Dynamic]) {
        for (i, m) in self.motion.iter_mut().enumerate() {
            let f = &geo.fixed[i];
            let p0 = if f.parent == NO_PARENT {
                geo.rest_p0[i]
            } else {
                let p = &state[f.parent as usize];
                p.p1 + p.world * geo.offsets[i]
            };
            *m = Motion {
                p0,
                ..Motion::default()
            };
        }
    }

    /// Computes every constant from `geo` and `params` (the state is kept).
    pub(super) fn configure(
        &mut self,
        geo: &Geometry<'_>,
        params: &SimParams,
    ) -> Result<(), SimError> {
        let n = geo.fixed.len();
        let ph: &Physics = &params.physics;
        // The scale: the rest skeleton's largest extent is tree_size metres.
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for (a, b) in geo.rest_p0.iter().zip(geo.rest_p1) {
            lo = lo.min(a.min(*b));
            hi = hi.max(a.max(*b));
        }
        let extent = if n > 0 { (hi - lo).max_element() } else { 0.0 };
        let s = if extent > 0.0 {
            params.tree_size / extent
        } else {
            1.0
        };
        self.scale = s;
        self.gravity = GRAVITY * params.gravity_scale;
        self.dt = params.dt;
        let root_radius = geo.radii.iter().map(|r| r[0] as f64).fold(0.0, f64::max);
        let placement = DVec3::from(params.placement);
        let ground = geo
            .fixed
            .iter()
            .zip(geo.rest_p0)
            .filter(|(f, _)| f.parent == NO_PARENT)
            .map(|(_, p)| p.y)
            .fold(f64::INFINITY, f64::min);
        let ground = if ground.is_finite() {
            (ground + placement.y) * s
        } else {
            0.0
        };
        let mid = |i: usize| (geo.rest_p0[i] + geo.rest_p1[i]) * 0.5 + placement;
        let (mut mlo, mut mhi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for i in 0..n {
            mlo = mlo.min(mid(i) * s);
            mhi = mhi.max(mid(i) * s);
        }
        if n == 0 {
            (mlo, mhi) = (DVec3::ZERO, DVec3::ONE);
        }
        self.wind = WindField::new(wind_spec(params), mlo, mhi, ground);
        // Leaves: the crown's leaf area (the leaf area index times the
        // ellipse in the leafy branches' horizontal extent) spread over the
        // leafy branches' length.
        let leafy = |i: usize| {
            geo.fixed[i].len > 0.0 && (geo.radii[i][0] as f64) < ph.leaf_cutoff * root_radius
        };
        let (mut leafy_len, mut clo, mut chi) = (
            0.0,
            DVec3::splat(f64::INFINITY),
            DVec3::splat(f64::NEG_INFINITY),
        );
        for i in (0..n).filter(|&i| leafy(i)) {
            leafy_len += geo.fixed[i].len * s;
            clo = clo.min(mid(i) * s);
            chi = chi.max(mid(i) * s);
        }
        // The crown's projected area (from above) and frontal area (facing
        // the mean wind), each the ellipse in the leafy midpoints' extent.
        let (sin, cos) = params.wind_direction.sin_cos();
        let across = DVec3::new(sin, 0.0, cos);
        let (mut wlo, mut whi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in (0..n).filter(|&i| leafy(i)) {
            let a = (mid(i) * s).dot(across);
            (wlo, whi) = (wlo.min(a), whi.max(a));
        }
        let quarter = std::f64::consts::FRAC_PI_4;
        let (projected, frontal) = if leafy_len > 0.0 {
            (
                quarter * (chi.x - clo.x) * (chi.z - clo.z),
                quarter * (whi - wlo) * (chi.y - clo.y),
            )
        } else {
            (0.0, 0.0)
        };
        let per_length = |total: f64| {
            if leafy_len > 0.0 {
                total / leafy_len
            } else {
                0.0
            }
        };
        let leaf_per_length = per_length(ph.leaf_area_index * projected);
        let drag_per_length = per_length(0.5 * ph.air_density * ph.crown_drag * frontal);
        self.leaf_area = leaf_per_length * leafy_len;
        // Subtree sums for the joints' damping: mass, first moment and
        // second moment about the origin, in metres, tips first.
        let mut sums = try_filled(n, (0.0f64, DVec3::ZERO, 0.0f64))?;
        // The pipe model: a segment's wood carries the shoots at the tips
        // beyond it, so its cross-section is at least theirs together.
        let mut shoots = try_filled(n, 0u32)?;
        for i in (0..n).rev() {
            if shoots[i] == 0 && geo.fixed[i].len > 0.0 {
                shoots[i] = 1; // a tip: a shoot of its own
            }
            let p = geo.fixed[i].parent;
            if p != NO_PARENT {
                shoots[p as usize] = shoots[p as usize].saturating_add(shoots[i]);
            }
        }
        for i in 0..n {
            let f = &geo.fixed[i];
            let pipe = if geo.radii[i][0] > 0.0 {
                ph.shoot_radius * (shoots[i] as f64).sqrt()
            } else {
                0.0
            };
            let [a0, a1] = geo.radii[i].map(|r| (r as f64 * s).max(pipe));
            let len = f.len * s;
            let pi = std::f64::consts::PI;
            let wood = ph.wood_density * pi * len * (a0 * a0 + a0 * a1 + a1 * a1) / 3.0;
            let leaf_area = if leafy(i) { leaf_per_length * len } else { 0.0 };
            let m = wood + leaf_area * ph.leaf_mass_per_area;
            // Half the segment's bending compliance `L / (E I)`; the joint
            // adds its parent's half below.
            let ei = ph.youngs_modulus * second_moment(a0, a1);
            let k = if len > 0.0 && ei > 0.0 {
                2.0 * ei / len
            } else {
                0.0
            };
            let (cell, frac) = self.wind.locate(mid(i) * s);
            self.bodies[i] = Body {
                m,
                j: m * len * len / 3.0,
                jax: 0.5 * wood * 0.5 * (a0 * a0 + a1 * a1),
                h: 0.5 * m * len,
                k,
                kd: 0.0,
                lambda: 0.0,
                // A leafy branch's own drag is in the crown's, measured whole.
                b_wood: if leafy(i) {
                    0.0
                } else {
                    0.5 * ph.air_density * ph.branch_drag * (a0 + a1) * len
                },
                b_leaf: if leafy(i) { drag_per_length * len } else { 0.0 },
                drag_inv: 0.0,
                inv_len: if f.len > 0.0 { 1.0 / f.len } else { 0.0 },
                preload: [0.0; 3],
                free: if k > 0.0 && f.len > 0.0 { 1.0 } else { 0.0 },
                cell,
                frac,
            };
            let c = mid(i) * s;
            sums[i] = (m, c * m, m * (c.length_squared() + len * len / 12.0));
        }
        // A joint's spring: the halves of the segments on either side of it
        // in series, 1 / k = L_p / (2 E I_p) + L / (2 E I) (a root's parent
        // is the rigid ground; a rigid parent adds nothing).
        for i in (0..n).rev() {
            let p = geo.fixed[i].parent;
            let own = self.bodies[i].k;
            if p != NO_PARENT && own > 0.0 {
                let theirs = self.bodies[p as usize].k;
                if theirs > 0.0 {
                    self.bodies[i].k = 1.0 / (1.0 / own + 1.0 / theirs);
                }
            }
        }
        for i in (0..n).rev() {
            let p = geo.fixed[i].parent;
            if p != NO_PARENT {
                let (m, mc, m2) = sums[i];
                let t = &mut sums[p as usize];
                t.0 += m;
                t.1 += mc;
                t.2 += m2;
            }
        }
        for (i, body) in self.bodies.iter_mut().enumerate() {
            let (m, mc, m2) = sums[i];
            let o = (geo.rest_p0[i] + placement) * s;
            let inertia = (m2 - 2.0 * o.dot(mc) + o.length_squared() * m).max(0.0);
            let c = 2.0 * ph.damping_ratio * (body.k * inertia).sqrt();
            // The subtree's weight about the joint at rest, which the grown
            // shape holds: minus (c_sub - o) x (M g).
            if ph.grown_under_gravity && body.free > 0.0 {
                let weight = DVec3::new(0.0, -self.gravity * m, 0.0);
                let arm = if m > 0.0 { mc / m - o } else { DVec3::ZERO };
                body.preload = (-arm.cross(weight)).to_array();
            }
            let dt = params.dt;
            body.kd = c + dt * body.k;
            body.lambda = dt * c + dt * dt * body.k;
            body.drag_inv = if body.m > 0.0 { 2.0 * dt / body.m } else { 0.0 };
            self.subtree_mass[i] = m;
        }
        Ok(())
    }

    /// This step's constants.
    fn consts(&self) -> PhysConsts {
        PhysConsts {
            scale: self.scale,
            dt: self.dt,
            gravity: self.gravity,
        }
    }

    /// Metres per model unit.
    pub(super) fn scale(&self) -> f64 {
        self.scale
    }

    /// The tree's total leaf area, m².
    pub(super) fn leaf_area(&self) -> f64 {
        self.leaf_area
    }

    /// Subtree mass of model index `i`, kg.
    pub(super) fn subtree_mass(&self, i: usize) -> f64 {
        self.subtree_mass[i]
    }

    /// The motion of model index `i`.
    pub(super) fn motion(&self, i: usize) -> &Motion {
        &self.motion[i]
    }

    /// One step from simulated time `t`; the first node (model index) that
    /// ran away or went non-finite, if one did.
    pub(super) fn step(
        &mut self,
        plan: Option<&Plan>,
        fixed: &[Fixed],
        offsets: &[DVec3],
        state: &mut [Dynamic],
        t: f64,
    ) -> Option<usize> {
        self.wind.update(t);
        let k = self.consts();
        let Physical {
            bodies,
            motion,
            slots,
            accel,
            chunk_out,
            wind,
            ..
        } = self;
        let n = state.len();
        let shared = Shared {
            fixed,
            offsets,
            bodies,
            wind,
        };
        let Some(plan) = plan else {
            let mut range = shared.range(prefix(n, state, motion, slots, accel));
            let mut sink = [0.0; ACC];
            kernel::inward_range(&k, &mut range, &ParentOld::GROUND, &mut sink);
            return kernel::outward_range(&k, &mut range, &ParentNew::GROUND);
        };
        let top = plan.top() as usize;
        // Inward: the chunks (whole subtrees) in parallel, then what their
        // roots hand up added to the top nodes in chunk order, then the top.
        let parents_old = per_chunk_parent(plan, fixed, ParentOld::GROUND, |p| ParentOld {
            world: state[p].world,
            p0: motion[p].p0,
            p1: state[p].p1,
            omega: motion[p].omega,
            vel: state[p].vel,
        });
        {
            let ranges = split_ranges(plan, state, motion, slots, accel);
            ranges
                .into_par_iter()
                .zip(chunk_out.par_iter_mut())
                .zip(parents_old.par_iter())
                .for_each(|((parts, out), parent)| {
                    *out = [0.0; ACC];
                    let mut range = shared.range(parts);
                    kernel::inward_range(&k, &mut range, parent, out);
                });
        }
        for (&(s, _), out) in plan.chunks().iter().zip(chunk_out.iter()) {
            let p = fixed[s as usize].parent;
            if p != NO_PARENT {
                for (t, v) in slots[p as usize][..ACC].iter_mut().zip(out) {
                    *t += v;
                }
            }
        }
        let mut top_range = shared.range(prefix(top, state, motion, slots, accel));
        let mut sink = [0.0; ACC];
        kernel::inward_range(&k, &mut top_range, &ParentOld::GROUND, &mut sink);
        // Outward: the top, then the chunks in parallel.
        let mut bad = kernel::outward_range(&k, &mut top_range, &ParentNew::GROUND);
        let parents_new = per_chunk_parent(plan, fixed, ParentNew::GROUND, |p| ParentNew {
            world: state[p].world,
            p1: state[p].p1,
            omega: motion[p].omega,
            vel: state[p].vel,
            accel: accel[p],
        });
        let ranges = split_ranges(plan, state, motion, slots, accel);
        let chunk_bad = ranges
            .into_par_iter()
            .zip(parents_new.par_iter())
            .filter_map(|(parts, parent)| {
                let start = parts.0;
                let mut range = shared.range(parts);
                kernel::outward_range(&k, &mut range, parent).map(|i| start + i)
            })
            .min();
        if bad.is_none() {
            bad = chunk_bad;
        }
        bad
    }

    /// The energies now, joules.
    pub(super) fn energy(&self, geo: &Geometry<'_>, state: &[Dynamic]) -> Energy {
        let s = self.scale;
        let mut e = Energy::default();
        for (i, (b, (d, mo))) in self
            .bodies
            .iter()
            .zip(state.iter().zip(&self.motion))
            .enumerate()
        {
            let f = &geo.fixed[i];
            let v0 = if f.parent == NO_PARENT {
                DVec3::ZERO
            } else {
                let p = f.parent as usize;
                state[p].vel + self.motion[p].omega.cross(mo.p0 - state[p].p1)
            };
            let half = (d.p1 - mo.p0) * 0.5;
            let v_com = (v0 + mo.omega.cross(half)) * s;
            let dir = (d.p1 - mo.p0) * b.inv_len;
            let along = mo.omega.dot(dir);
            let across2 = (mo.omega.length_squared() - along * along).max(0.0);
            // About the centre of mass: m L² / 12 across, the axial part along.
            let j_com = b.j - if b.m > 0.0 { b.h * b.h / b.m } else { 0.0 };
            e.kinetic += 0.5 * b.m * v_com.length_squared()
                + 0.5 * (j_com * across2 + b.jax * along * along);
            let phi = log64(d.local);
            e.elastic += 0.5 * b.k * phi.length_squared() - DVec3::from(b.preload).dot(phi);
            let rest_mid = (geo.rest_p0[i] + geo.rest_p1[i]) * 0.5;
            let mid = mo.p0 + half;
            e.gravity += b.m * self.gravity * (mid.y - rest_mid.y) * s;
        }
        e
    }
}

/// The rotation vector of a unit quaternion (f64, the shorter way round).
pub(super) fn log64(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let n = v.length();
    if n > 1e-12 {
        v * (2.0 * n.atan2(q.w) / n)
    } else {
        v * 2.0
    }
}

/// The physical model's energies, joules: kinetic, elastic (the joints'
/// springs) and gravitational (from rest).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Energy {
    /// Kinetic energy of the segments, translation and rotation.
    pub kinetic: f64,
    /// Energy stored in the joints' springs.
    pub elastic: f64,
    /// Gravitational potential energy relative to the rest pose.
    pub gravity: f64,
}

impl Energy {
    /// The sum of the three.
    pub fn total(&self) -> f64 {
        self.kinetic + self.elastic + self.gravity
    }
}

/// The wind's inputs from `params`.
fn wind_spec(params: &SimParams) -> WindSpec {
    let ph = &params.physics;
    WindSpec {
        speed: params.wind_speed,
        direction: params.wind_direction,
        gusts: params.gusts,
        seed: params.seed,
        intensity: ph.turbulence_intensity,
        length_scale: ph.gust_length_scale,
        shear: ph.shear_exponent,
        reference_height: ph.reference_height,
    }
}

/// For each chunk of `plan`, `at(p)` of its root's parent `p` (a model
/// index), or `ground` where the chunk's root is a root of the tree.
fn per_chunk_parent<T: Copy>(
    plan: &Plan,
    fixed: &[Fixed],
    ground: T,
    at: impl Fn(usize) -> T,
) -> Vec<T> {
    plan.chunks()
        .iter()
        .map(|&(s, _)| match fixed[s as usize].parent {
            NO_PARENT => ground,
            p => at(p as usize),
        })
        .collect()
}

/// A range's own parts of the per-node arrays, with its first index.
type Parts<'a> = (
    usize,
    &'a mut [Dynamic],
    &'a mut [Motion],
    &'a mut [Slot],
    &'a mut [[f64; 6]],
);

/// What every range of one step reads and none writes.
#[derive(Clone, Copy)]
struct Shared<'a> {
    fixed: &'a [Fixed],
    offsets: &'a [DVec3],
    bodies: &'a [Body],
    wind: &'a WindField,
}

impl<'a> Shared<'a> {
    /// The kernel's range over `parts`.
    fn range(self, (start, state, motion, slots, accel): Parts<'a>) -> Range<'a> {
        Range {
            fixed: self.fixed,
            offsets: self.offsets,
            bodies: self.bodies,
            wind: self.wind,
            start,
            state,
            motion,
            slots,
            accel,
        }
    }
}

/// The first `n` nodes' parts of the per-node arrays.
fn prefix<'a>(
    n: usize,
    state: &'a mut [Dynamic],
    motion: &'a mut [Motion],
    slots: &'a mut [Slot],
    accel: &'a mut [[f64; 6]],
) -> Parts<'a> {
    (
        0,
        &mut state[..n],
        &mut motion[..n],
        &mut slots[..n],
        &mut accel[..n],
    )
}

/// The chunks' own parts of the per-node arrays, with their first index.
fn split_ranges<'a>(
    plan: &Plan,
    state: &'a mut [Dynamic],
    motion: &'a mut [Motion],
    slots: &'a mut [Slot],
    accel: &'a mut [[f64; 6]],
) -> Vec<Parts<'a>> {
    let mut out = Vec::with_capacity(plan.chunks().len());
    let (mut st, mut mo, mut sl, mut ac) = (state, motion, slots, accel);
    let mut consumed = 0usize;
    for &(start, end) in plan.chunks() {
        let (start, end) = (start as usize, end as usize);
        let skip = start - consumed;
        let len = end - start;
        let (_, t) = std::mem::take(&mut st).split_at_mut(skip);
        let (a, t) = t.split_at_mut(len);
        st = t;
        let (_, t) = std::mem::take(&mut mo).split_at_mut(skip);
        let (b, t) = t.split_at_mut(len);
        mo = t;
        let (_, t) = std::mem::take(&mut sl).split_at_mut(skip);
        let (c, t) = t.split_at_mut(len);
        sl = t;
        let (_, t) = std::mem::take(&mut ac).split_at_mut(skip);
        let (d, t) = t.split_at_mut(len);
        ac = t;
        out.push((start, a, b, c, d));
        consumed = end;
    }
    out
}
