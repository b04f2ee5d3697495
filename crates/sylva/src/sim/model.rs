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

use super::Pose;
use crate::skeleton::{NodeId, Skeleton};
use glam::{DMat3, DQuat, DVec3, Quat, Vec3};
use rayon::prelude::*;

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

/// Marks a root in `Fixed::parent`.
const NO_PARENT: u32 = u32::MAX;

/// Per-node constants, in the model's order (64 bytes: one cache line).
#[derive(Clone, Copy, Debug)]
struct Fixed {
    /// Parent's index in the model's order, or `NO_PARENT`.
    parent: u32,
    /// True when the node's rest `p0` is off its parent's rest `p1` (its
    /// offset, in `Sim::offsets`, is carried too).
    detached: bool,
    /// Rest `p1 - p0` (zero for a zero-length branch).
    axis0: DVec3,
    /// Rest length.
    len: f64,
    /// `1 / sqrt(mass)` (0 for a massless branch: no wind load).
    inv_sqrt_mass: f64,
    /// Subtree mass: `a1` plus the children's masses.
    mass: f64,
    /// Strength: `a0`.
    a0: f64,
}

/// Per-node state, in the model's order.
#[derive(Clone, Copy, Debug)]
struct Dynamic {
    /// Rotation from rest relative to the parent's.
    local: DQuat,
    /// Rotation from rest: `parent.world * local`.
    world: DQuat,
    /// Current tip.
    p1: DVec3,
    /// Tip velocity.
    vel: DVec3,
}

impl Dynamic {
    const REST: Dynamic = Dynamic {
        local: DQuat::IDENTITY,
        world: DQuat::IDENTITY,
        p1: DVec3::ZERO,
        vel: DVec3::ZERO,
    };
}

/// Step-wide constants.
#[derive(Clone, Copy)]
struct StepConsts {
    /// Wind velocity change before the mass factor: `wind * dt`.
    wind_dt: DVec3,
    /// Gravity velocity change per unit mass: `gravity_scale * dt`.
    gravity_dt: f64,
    dt: f64,
    /// `damping / dt`: a displacement to a damped velocity.
    damping_inv_dt: f64,
    /// `damping * stiffness`.
    damping_stiffness: f64,
}

/// Arithmetic on one node (`f64`) or two at once ([`F2`]): the step's
/// kernel is written once over this, so a node gets bit-identical results
/// whichever way it is stepped (IEEE operations lane by lane, same order).
trait Lane:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    /// A per-lane condition.
    type M: Copy;
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `self > o` per lane (false with NaN).
    fn gt(self, o: Self) -> Self::M;
    fn select(m: Self::M, a: Self, b: Self) -> Self;
    fn and(a: Self::M, b: Self::M) -> Self::M;
    fn or(a: Self::M, b: Self::M) -> Self::M;
    fn not(a: Self::M) -> Self::M;
}

impl Lane for f64 {
    type M = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn not(a: bool) -> bool {
        !a
    }
}

#[cfg(target_arch = "x86_64")]
mod f2 {
    //! Two f64 lanes in one SSE2 register (SSE2 is part of x86_64).
    use std::arch::x86_64::*;

    /// Two nodes' values.
    #[derive(Clone, Copy)]
    pub(super) struct F2(__m128d);

    impl F2 {
        #[inline(always)]
        pub(super) fn new(a: f64, b: f64) -> F2 {
            // SAFETY: SSE2 is always present on x86_64.
            F2(unsafe { _mm_set_pd(b, a) })
        }
        #[inline(always)]
        pub(super) fn lanes(self) -> [f64; 2] {
            let mut out = [0.0; 2];
            // SAFETY: SSE2; an unaligned store into two f64.
            unsafe { _mm_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        /// True when either lane's condition holds.
        #[inline(always)]
        pub(super) fn any(m: F2) -> bool {
            // SAFETY: SSE2.
            unsafe { _mm_movemask_pd(m.0) != 0 }
        }
    }

    macro_rules! op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl std::ops::$tr for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    // SAFETY: SSE2.
                    F2(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    op!(Add, add, _mm_add_pd);
    op!(Sub, sub, _mm_sub_pd);
    op!(Mul, mul, _mm_mul_pd);
    op!(Div, div, _mm_div_pd);

    impl super::Lane for F2 {
        type M = F2;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: SSE2.
            F2(unsafe { _mm_set1_pd(x) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // SAFETY: SSE2.
            F2(unsafe { _mm_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: SSE2.
            F2(unsafe { _mm_andnot_pd(_mm_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> F2 {
            // SAFETY: SSE2.
            F2(unsafe { _mm_cmpgt_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: F2, a: Self, b: Self) -> Self {
            // SAFETY: SSE2.
            F2(unsafe { _mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0)) })
        }
        #[inline(always)]
        fn and(a: F2, b: F2) -> F2 {
            // SAFETY: SSE2.
            F2(unsafe { _mm_and_pd(a.0, b.0) })
        }
        #[inline(always)]
        fn or(a: F2, b: F2) -> F2 {
            // SAFETY: SSE2.
            F2(unsafe { _mm_or_pd(a.0, b.0) })
        }
        #[inline(always)]
        fn not(a: F2) -> F2 {
            // SAFETY: SSE2.
            F2(unsafe { _mm_xor_pd(a.0, _mm_castsi128_pd(_mm_set1_epi64x(-1))) })
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod f2 {
    //! Two f64 lanes as a pair (the compiler may vectorise it).

    /// Two nodes' values.
    #[derive(Clone, Copy)]
    pub(super) struct F2([f64; 2]);

    impl F2 {
        #[inline(always)]
        pub(super) fn new(a: f64, b: f64) -> F2 {
            F2([a, b])
        }
        #[inline(always)]
        pub(super) fn lanes(self) -> [f64; 2] {
            self.0
        }
        /// True when either lane's condition holds.
        #[inline(always)]
        pub(super) fn any(m: [bool; 2]) -> bool {
            m[0] | m[1]
        }
    }

    macro_rules! op {
        ($tr:ident, $f:ident, $o:tt) => {
            impl std::ops::$tr for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    F2([self.0[0] $o o.0[0], self.0[1] $o o.0[1]])
                }
            }
        };
    }
    op!(Add, add, +);
    op!(Sub, sub, -);
    op!(Mul, mul, *);
    op!(Div, div, /);

    impl super::Lane for F2 {
        type M = [bool; 2];
        #[inline(always)]
        fn splat(x: f64) -> Self {
            F2([x, x])
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F2([self.0[0].sqrt(), self.0[1].sqrt()])
        }
        #[inline(always)]
        fn abs(self) -> Self {
            F2([self.0[0].abs(), self.0[1].abs()])
        }
        #[inline(always)]
        fn gt(self, o: Self) -> [bool; 2] {
            [self.0[0] > o.0[0], self.0[1] > o.0[1]]
        }
        #[inline(always)]
        fn select(m: [bool; 2], a: Self, b: Self) -> Self {
            F2([
                if m[0] { a.0[0] } else { b.0[0] },
                if m[1] { a.0[1] } else { b.0[1] },
            ])
        }
        #[inline(always)]
        fn and(a: [bool; 2], b: [bool; 2]) -> [bool; 2] {
            [a[0] & b[0], a[1] & b[1]]
        }
        #[inline(always)]
        fn or(a: [bool; 2], b: [bool; 2]) -> [bool; 2] {
            [a[0] | b[0], a[1] | b[1]]
        }
        #[inline(always)]
        fn not(a: [bool; 2]) -> [bool; 2] {
            [!a[0], !a[1]]
        }
    }
}

use f2::F2;

/// A 3-vector of lanes.
#[derive(Clone, Copy)]
struct V3<L>(L, L, L);

impl<L: Lane> V3<L> {
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3(self.0 + o.0, self.1 + o.1, self.2 + o.2)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3(self.0 - o.0, self.1 - o.1, self.2 - o.2)
    }
    #[inline(always)]
    fn scale(self, s: L) -> Self {
        V3(self.0 * s, self.1 * s, self.2 * s)
    }
    #[inline(always)]
    fn dot(self, o: Self) -> L {
        (self.0 * o.0) + (self.1 * o.1) + (self.2 * o.2)
    }
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        V3(
            self.1 * o.2 - o.1 * self.2,
            self.2 * o.0 - o.2 * self.0,
            self.0 * o.1 - o.0 * self.1,
        )
    }
    #[inline(always)]
    fn select(m: L::M, a: Self, b: Self) -> Self {
        V3(
            L::select(m, a.0, b.0),
            L::select(m, a.1, b.1),
            L::select(m, a.2, b.2),
        )
    }
}

/// A quaternion of lanes `(x, y, z, w)`.
#[derive(Clone, Copy)]
struct Q4<L>(L, L, L, L);

impl<L: Lane> Q4<L> {
    /// The Hamilton product `self * r` (glam's order of operations).
    #[inline(always)]
    fn mul(self, r: Self) -> Self {
        let (x0, y0, z0, w0) = (self.0, self.1, self.2, self.3);
        let (x1, y1, z1, w1) = (r.0, r.1, r.2, r.3);
        Q4(
            w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
            w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
        )
    }
    /// Rotates `v` (glam's `mul_vec3`).
    #[inline(always)]
    fn rotate(self, v: V3<L>) -> V3<L> {
        let b = V3(self.0, self.1, self.2);
        let w = self.3;
        let b2 = b.dot(b);
        let two = L::splat(2.0);
        v.scale(w * w - b2)
            .add(b.scale(v.dot(b) * two))
            .add(b.cross(v).scale(w * two))
    }
}

/// A rotation matrix of lanes, by columns.
#[derive(Clone, Copy)]
struct M3<L>(V3<L>, V3<L>, V3<L>);

impl<L: Lane> M3<L> {
    /// glam's `DMat3::from_quat`.
    #[inline(always)]
    fn from_quat(q: Q4<L>) -> Self {
        let (x, y, z, w) = (q.0, q.1, q.2, q.3);
        let (x2, y2, z2) = (x + x, y + y, z + z);
        let (xx, xy, xz) = (x * x2, x * y2, x * z2);
        let (yy, yz, zz) = (y * y2, y * z2, z * z2);
        let (wx, wy, wz) = (w * x2, w * y2, w * z2);
        let one = L::splat(1.0);
        M3(
            V3(one - (yy + zz), xy + wz, xz - wy),
            V3(xy - wz, one - (xx + zz), yz + wx),
            V3(xz + wy, yz - wx, one - (xx + yy)),
        )
    }
    #[inline(always)]
    fn mul(self, v: V3<L>) -> V3<L> {
        self.0
            .scale(v.0)
            .add(self.1.scale(v.1))
            .add(self.2.scale(v.2))
    }
    #[inline(always)]
    fn mul_transpose(self, v: V3<L>) -> V3<L> {
        V3(self.0.dot(v), self.1.dot(v), self.2.dot(v))
    }
}

/// [`angle_of`] for `s >= 0` and `(s, c)` not both zero, over lanes.
#[inline(always)]
fn angle_of_lanes<L: Lane>(s: L, c: L) -> L {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI};
    const TAN_PI_12: f64 = 0.267_949_192_431_122_7;
    const SQRT_3: f64 = 1.732_050_807_568_877_2;
    let ac = c.abs();
    let swap = s.gt(ac);
    let num = L::select(swap, ac, s);
    let den = L::select(swap, s, ac);
    let reduce = num.gt(L::splat(TAN_PI_12) * den);
    let sq3 = L::splat(SQRT_3);
    let top = L::select(reduce, sq3 * num - den, num);
    let bottom = L::select(reduce, sq3 * den + num, den);
    let base = L::select(reduce, L::splat(FRAC_PI_6), L::splat(0.0));
    let x = top / bottom;
    let k = L::splat;
    let z = x * x;
    let z2 = z * z;
    let z4 = z2 * z2;
    let series = (k(1.0) - z * k(1.0 / 3.0))
        + z2 * (k(1.0 / 5.0) - z * k(1.0 / 7.0))
        + z4 * ((k(1.0 / 9.0) - z * k(1.0 / 11.0)) + z2 * (k(1.0 / 13.0) - z * k(1.0 / 15.0)))
        + z4 * z4 * k(1.0 / 17.0);
    let a = base + x * series;
    let a = L::select(swap, k(FRAC_PI_2) - a, a);
    L::select(L::splat(0.0).gt(c), k(PI) - a, a)
}

/// One attached, non-zero-length node's inputs, in lanes.
#[derive(Clone, Copy)]
struct KernelIn<L> {
    rp: Q4<L>,
    local: Q4<L>,
    vel: V3<L>,
    axis0: V3<L>,
    len: L,
    inv_sqrt_mass: L,
    mass: L,
    a0: L,
}

/// The kernel's results: new `local`, `world`, `vel`, and the branch's
/// world vector `p1 - p0`; `rare` marks a lane the kernel does not cover
/// (degenerate projection, a nearly opposite turn, a half-turned bend),
/// which [`step_node_general`] steps instead.
struct KernelOut<L: Lane> {
    local: Q4<L>,
    world: Q4<L>,
    vel: V3<L>,
    branch: V3<L>,
    rare: L::M,
}

/// Steps 2-5 of the model for the common case, branch-free (see
/// [`step_node_general`] for the same steps with every special case).
#[inline(always)]
fn kernel<L: Lane>(k: &StepConsts, n: KernelIn<L>) -> KernelOut<L> {
    let s = L::splat;
    let m = M3::from_quat(n.rp);
    let dl = n.local.rotate(n.axis0); // current p1 - p0, parent's rest frame
                                      // 2. Forces (world).
    let wind = V3(s(k.wind_dt.x), s(k.wind_dt.y), s(k.wind_dt.z));
    let mut vel = n.vel.add(wind.scale(n.inv_sqrt_mass));
    vel.1 = vel.1 - n.mass * s(k.gravity_dt);
    // 3. Projection in the parent's frame.
    let q = dl.add(m.mul_transpose(vel.scale(s(k.dt))));
    let q_len2 = q.dot(q);
    let valid = L::and(q_len2.gt(s(0.0)), s(f64::INFINITY).gt(q_len2));
    let q_len = q_len2.sqrt();
    let lq = n.len * q_len;
    let w = lq + dl.dot(q);
    let turned = w.gt(s(1e-12) * lq);
    let c = dl.cross(q);
    let norm = s(1.0) / (s(2.0) * lq * w).sqrt();
    let turn = Q4(c.0 * norm, c.1 * norm, c.2 * norm, w * norm);
    let local = turn.mul(n.local);
    let drift = local.0 * local.0 + local.1 * local.1 + local.2 * local.2 + local.3 * local.3;
    let fix = s(1.5) - s(0.5) * drift;
    let local = Q4(local.0 * fix, local.1 * fix, local.2 * fix, local.3 * fix);
    let dl2 = q.scale(n.len / q_len);
    let vl = dl2.sub(dl).scale(s(k.damping_inv_dt));
    // 4. Restitution from q (see step_node_general).
    let a = q.cross(n.axis0);
    let a2 = a.dot(a);
    let cq = q.dot(n.axis0);
    let bent = a2.gt(s(1e-24) * (q_len2 * n.len * n.len));
    let sa = a2.sqrt();
    let phi = angle_of_lanes(sa, cq);
    let towards = n
        .axis0
        .scale(q_len2)
        .sub(q.scale(cq))
        .scale(s(1.0) / (q_len * sa));
    let gain = s(k.damping_stiffness) * n.a0 * phi * phi;
    let vl = V3::select(bent, vl.add(towards.scale(gain)), vl);
    let half_turned = L::and(L::not(bent), s(0.0).gt(cq));
    let rare = L::or(L::or(L::not(valid), L::not(turned)), half_turned);
    // 5. Damping (in the factors); back to world.
    KernelOut {
        local,
        world: n.rp.mul(local),
        vel: m.mul(vl),
        branch: m.mul(dl2),
        rare,
    }
}

#[inline(always)]
fn q4(q: DQuat) -> Q4<f64> {
    Q4(q.x, q.y, q.z, q.w)
}

#[inline(always)]
fn v3(v: DVec3) -> V3<f64> {
    V3(v.x, v.y, v.z)
}

/// The kernel's inputs for node `f` with state `d` under parent rotation `rp`.
#[inline(always)]
fn kernel_in(f: &Fixed, rp: DQuat, d: &Dynamic) -> KernelIn<f64> {
    KernelIn {
        rp: q4(rp),
        local: q4(d.local),
        vel: v3(d.vel),
        axis0: v3(f.axis0),
        len: f.len,
        inv_sqrt_mass: f.inv_sqrt_mass,
        mass: f.mass,
        a0: f.a0,
    }
}

/// One node's step given its parent's new rotation `rp` and new tip `pp1`
/// (a root: identity and zero): the kernel, or [`step_node_general`] for
/// the cases it does not cover.
#[inline(always)]
fn step_node(f: &Fixed, offset: &DVec3, k: &StepConsts, rp: DQuat, pp1: DVec3, d: &mut Dynamic) {
    if !f.detached && f.len != 0.0 {
        let o = kernel::<f64>(k, kernel_in(f, rp, d));
        if !o.rare {
            d.local = DQuat::from_xyzw(o.local.0, o.local.1, o.local.2, o.local.3);
            d.world = DQuat::from_xyzw(o.world.0, o.world.1, o.world.2, o.world.3);
            d.vel = DVec3::new(o.vel.0, o.vel.1, o.vel.2);
            d.p1 = pp1 + DVec3::new(o.branch.0, o.branch.1, o.branch.2);
            return;
        }
    }
    step_node_general(f, offset, k, rp, pp1, d);
}

/// Two independent attached, non-zero-length nodes' steps at once, one per
/// lane (the same results as [`step_node`] on each).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn step_pair(
    (fa, fb): (&Fixed, &Fixed),
    (oa, ob): (&DVec3, &DVec3),
    k: &StepConsts,
    (rpa, ppa): (DQuat, DVec3),
    (rpb, ppb): (DQuat, DVec3),
    da: &mut Dynamic,
    db: &mut Dynamic,
) {
    let (a, b) = (kernel_in(fa, rpa, da), kernel_in(fb, rpb, db));
    let q = |a: Q4<f64>, b: Q4<f64>| {
        Q4(
            F2::new(a.0, b.0),
            F2::new(a.1, b.1),
            F2::new(a.2, b.2),
            F2::new(a.3, b.3),
        )
    };
    let v = |a: V3<f64>, b: V3<f64>| V3(F2::new(a.0, b.0), F2::new(a.1, b.1), F2::new(a.2, b.2));
    let o = kernel::<F2>(
        k,
        KernelIn {
            rp: q(a.rp, b.rp),
            local: q(a.local, b.local),
            vel: v(a.vel, b.vel),
            axis0: v(a.axis0, b.axis0),
            len: F2::new(a.len, b.len),
            inv_sqrt_mass: F2::new(a.inv_sqrt_mass, b.inv_sqrt_mass),
            mass: F2::new(a.mass, b.mass),
            a0: F2::new(a.a0, b.a0),
        },
    );
    if F2::any(o.rare) {
        step_node(fa, oa, k, rpa, ppa, da);
        step_node(fb, ob, k, rpb, ppb, db);
        return;
    }
    let ql = |q: Q4<F2>| {
        let (x, y, z, w) = (q.0.lanes(), q.1.lanes(), q.2.lanes(), q.3.lanes());
        [
            DQuat::from_xyzw(x[0], y[0], z[0], w[0]),
            DQuat::from_xyzw(x[1], y[1], z[1], w[1]),
        ]
    };
    let vl = |v: V3<F2>| {
        let (x, y, z) = (v.0.lanes(), v.1.lanes(), v.2.lanes());
        [DVec3::new(x[0], y[0], z[0]), DVec3::new(x[1], y[1], z[1])]
    };
    let ([la, lb], [wa, wb]) = (ql(o.local), ql(o.world));
    let ([va, vb], [ba, bb]) = (vl(o.vel), vl(o.branch));
    (da.local, da.world, da.vel, da.p1) = (la, wa, va, ppa + ba);
    (db.local, db.world, db.vel, db.p1) = (lb, wb, vb, ppb + bb);
}

#[cfg(target_arch = "x86_64")]
mod f4 {
    //! Four f64 lanes in one AVX register: used only inside functions
    //! compiled for AVX, after checking the CPU has it.
    use std::arch::x86_64::*;

    /// Four nodes' values.
    #[derive(Clone, Copy)]
    pub(super) struct F4(__m256d);

    impl F4 {
        #[inline(always)]
        pub(super) fn new(a: f64, b: f64, c: f64, d: f64) -> F4 {
            // SAFETY: only reached from AVX code (see the module docs).
            F4(unsafe { _mm256_set_pd(d, c, b, a) })
        }
        #[inline(always)]
        pub(super) fn lanes(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            // SAFETY: AVX; an unaligned store into four f64.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        /// True when any lane's condition holds.
        #[inline(always)]
        pub(super) fn any(m: F4) -> bool {
            // SAFETY: AVX.
            unsafe { _mm256_movemask_pd(m.0) != 0 }
        }
    }

    macro_rules! op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl std::ops::$tr for F4 {
                type Output = F4;
                #[inline(always)]
                fn $f(self, o: F4) -> F4 {
                    // SAFETY: AVX.
                    F4(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    op!(Add, add, _mm256_add_pd);
    op!(Sub, sub, _mm256_sub_pd);
    op!(Mul, mul, _mm256_mul_pd);
    op!(Div, div, _mm256_div_pd);

    impl super::Lane for F4 {
        type M = F4;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: AVX.
            F4(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // SAFETY: AVX.
            F4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: AVX.
            F4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> F4 {
            // SAFETY: AVX. Ordered, non-signalling: false with NaN, like `>`.
            F4(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: F4, a: Self, b: Self) -> Self {
            // SAFETY: AVX.
            F4(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn and(a: F4, b: F4) -> F4 {
            // SAFETY: AVX.
            F4(unsafe { _mm256_and_pd(a.0, b.0) })
        }
        #[inline(always)]
        fn or(a: F4, b: F4) -> F4 {
            // SAFETY: AVX.
            F4(unsafe { _mm256_or_pd(a.0, b.0) })
        }
        #[inline(always)]
        fn not(a: F4) -> F4 {
            // SAFETY: AVX.
            F4(unsafe { _mm256_xor_pd(a.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
        }
    }
}

#[cfg(target_arch = "x86_64")]
use f4::F4;

/// Four independent attached, non-zero-length nodes' steps at once, one per
/// AVX lane (the same results as [`step_node`] on each). Only for AVX code.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn step_quad(
    f: [&Fixed; 4],
    offsets: &[DVec3],
    k: &StepConsts,
    parents: [(DQuat, DVec3); 4],
    d: &mut [Dynamic],
) {
    let n = [
        kernel_in(f[0], parents[0].0, &d[0]),
        kernel_in(f[1], parents[1].0, &d[1]),
        kernel_in(f[2], parents[2].0, &d[2]),
        kernel_in(f[3], parents[3].0, &d[3]),
    ];
    let l = |g: &dyn Fn(&KernelIn<f64>) -> f64| F4::new(g(&n[0]), g(&n[1]), g(&n[2]), g(&n[3]));
    let o = kernel::<F4>(
        k,
        KernelIn {
            rp: Q4(
                l(&|n| n.rp.0),
                l(&|n| n.rp.1),
                l(&|n| n.rp.2),
                l(&|n| n.rp.3),
            ),
            local: Q4(
                l(&|n| n.local.0),
                l(&|n| n.local.1),
                l(&|n| n.local.2),
                l(&|n| n.local.3),
            ),
            vel: V3(l(&|n| n.vel.0), l(&|n| n.vel.1), l(&|n| n.vel.2)),
            axis0: V3(l(&|n| n.axis0.0), l(&|n| n.axis0.1), l(&|n| n.axis0.2)),
            len: l(&|n| n.len),
            inv_sqrt_mass: l(&|n| n.inv_sqrt_mass),
            mass: l(&|n| n.mass),
            a0: l(&|n| n.a0),
        },
    );
    if F4::any(o.rare) {
        for j in 0..4 {
            step_node(f[j], &offsets[j], k, parents[j].0, parents[j].1, &mut d[j]);
        }
        return;
    }
    let (lx, ly, lz, lw) = (
        o.local.0.lanes(),
        o.local.1.lanes(),
        o.local.2.lanes(),
        o.local.3.lanes(),
    );
    let (wx, wy, wz, ww) = (
        o.world.0.lanes(),
        o.world.1.lanes(),
        o.world.2.lanes(),
        o.world.3.lanes(),
    );
    let (vx, vy, vz) = (o.vel.0.lanes(), o.vel.1.lanes(), o.vel.2.lanes());
    let (bx, by, bz) = (o.branch.0.lanes(), o.branch.1.lanes(), o.branch.2.lanes());
    for j in 0..4 {
        let e = &mut d[j];
        e.local = DQuat::from_xyzw(lx[j], ly[j], lz[j], lw[j]);
        e.world = DQuat::from_xyzw(wx[j], wy[j], wz[j], ww[j]);
        e.vel = DVec3::new(vx[j], vy[j], vz[j]);
        e.p1 = parents[j].1 + DVec3::new(bx[j], by[j], bz[j]);
    }
}

/// One node's step with every special case (zero length, detached, a
/// degenerate projection, a nearly opposite turn, a half-turned bend), the
/// reference for [`kernel`]; `offset` is read only for a detached node.
///
/// Work is done in the parent's rest frame, and the restitution is computed
/// from the unnormalised projected tip `q`, so its square root and divisions
/// run alongside the projection's instead of after them.
#[inline(never)]
fn step_node_general(
    f: &Fixed,
    offset: &DVec3,
    k: &StepConsts,
    rp: DQuat,
    pp1: DVec3,
    d: &mut Dynamic,
) {
    // The parent's rotation as a matrix: three products with it below.
    let m = DMat3::from_quat(rp);
    // 1. Carry.
    let p0 = if f.detached { pp1 + m * *offset } else { pp1 };
    if f.len == 0.0 {
        d.world = rp * d.local;
        d.p1 = p0;
        d.vel = DVec3::ZERO;
        return;
    }
    let dl = d.local * f.axis0; // current p1 - p0, in the parent's rest frame
                                // 2. Forces (world).
    let mut vel = d.vel + k.wind_dt * f.inv_sqrt_mass;
    vel.y -= f.mass * k.gravity_dt;
    // 3. Projection, done in the parent's frame (the same rotation, conjugated):
    // the tip goes to p0 + len * dir(q), the branch turns by the shortest arc.
    let v = vel * k.dt;
    let mut q = dl + DVec3::new(m.x_axis.dot(v), m.y_axis.dot(v), m.z_axis.dot(v));
    let mut q_len2 = q.length_squared();
    let (local, dl2, q_len) = if q_len2 > 0.0 && q_len2.is_finite() {
        let q_len = q_len2.sqrt();
        let lq = f.len * q_len;
        let w = lq + dl.dot(q);
        let turn = if w > 1e-12 * lq {
            // |(dl x q, w)|^2 = 2 |dl| |q| w exactly.
            let c = dl.cross(q);
            DQuat::from_xyzw(c.x, c.y, c.z, w) * (1.0 / (2.0 * lq * w).sqrt())
        } else {
            rotation_between(dl, q) // (nearly) opposite
        };
        (renormalize(turn * d.local), q * (f.len / q_len), q_len)
    } else {
        q = dl;
        q_len2 = f.len * f.len;
        (d.local, dl, f.len)
    };
    let mut vl = (dl2 - dl) * k.damping_inv_dt;
    // 4. Restitution towards the rest direction (axis0 in the parent's frame),
    // from q (the new direction): with s and c the sine and cosine of the
    // bend, |q x axis0| = |q| len s and q . axis0 = |q| len c.
    let a = q.cross(f.axis0);
    let a2 = a.length_squared();
    let cq = q.dot(f.axis0);
    let bent = a2 > 1e-24 * (q_len2 * f.len * f.len);
    if bent || cq < 0.0 {
        let sa = a2.sqrt();
        let phi = angle_of(sa, cq);
        // axis0 |q|^2 - q (q . axis0) has length len |q|^2 s = |q| |q x axis0|.
        let towards = if bent {
            (f.axis0 * q_len2 - q * cq) * (1.0 / (q_len * sa))
        } else {
            (q / q_len).any_orthonormal_vector()
        };
        vl += towards * (k.damping_stiffness * f.a0 * phi * phi);
    }
    // 5. Damping (folded into the factors above); back to world.
    d.vel = m * vl;
    d.local = local;
    d.world = rp * local;
    d.p1 = p0 + m * dl2;
}

/// The angle in `[0, pi]` whose sine and cosine are proportional to `s >= 0`
/// and `c`: `atan2(s, c)` to about 1e-12 radians, without a libm call (a
/// quarter of a step's time otherwise). Range reduction to `|x| <= tan(pi/12)`
/// (one division), then the odd series of `atan` up to `x^17`.
#[inline(always)]
pub fn angle_of(s: f64, c: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI};
    const TAN_PI_12: f64 = 0.267_949_192_431_122_7;
    const SQRT_3: f64 = 1.732_050_807_568_877_2;
    /// atan(num / den) for 0 <= num <= den, den > 0.
    #[inline(always)]
    fn atan_ratio(num: f64, den: f64) -> f64 {
        // atan(t) = pi/6 + atan((sqrt3 t - 1) / (sqrt3 + t)) above tan(pi/12);
        // the operands are selected, then divided once.
        let reduce = num > TAN_PI_12 * den;
        let (base, top, bottom) = if reduce {
            (FRAC_PI_6, SQRT_3 * num - den, SQRT_3 * den + num)
        } else {
            (0.0, num, den)
        };
        let x = top / bottom;
        // The series in z = x^2 by Estrin's scheme (short dependency chains).
        let z = x * x;
        let z2 = z * z;
        let z4 = z2 * z2;
        let series = (1.0 - z * (1.0 / 3.0))
            + z2 * (1.0 / 5.0 - z * (1.0 / 7.0))
            + z4 * ((1.0 / 9.0 - z * (1.0 / 11.0)) + z2 * (1.0 / 13.0 - z * (1.0 / 15.0)))
            + z4 * z4 * (1.0 / 17.0);
        base + x * series
    }
    let s = s.abs();
    let ac = c.abs();
    if !(s >= 0.0 && ac >= 0.0) || (s == 0.0 && ac == 0.0) {
        return 0.0; // NaN, or both zero
    }
    // atan_ratio(s, ac) or pi/2 - atan_ratio(ac, s): selects, not branches
    // (the bend's angle is not predictable).
    let swap = s > ac;
    let (num, den) = if swap { (ac, s) } else { (s, ac) };
    let a = atan_ratio(num, den);
    let a = if swap { FRAC_PI_2 - a } else { a };
    if c < 0.0 {
        PI - a
    } else {
        a
    }
}

/// A unit quaternion's drift after one product, removed to first order
/// (`q * (3 - |q|^2) / 2`, no square root).
#[inline(always)]
fn renormalize(q: DQuat) -> DQuat {
    q * (1.5 - 0.5 * q.length_squared())
}

/// Below this many nodes a step runs on one thread.
const PARALLEL_MIN_NODES: usize = 16_384;

/// How a step is split: the `top` nodes (indices `0..top`, the ancestors of
/// the chunks) run first, then the chunks (whole subtrees, contiguous index
/// ranges covering `top..n`) in parallel.
#[derive(Clone, Debug, Default)]
struct Plan {
    top: u32,
    /// `(start, end)` index ranges, sorted.
    chunks: Vec<(u32, u32)>,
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
    params: SimParams,
    fixed: Vec<Fixed>,
    /// Rest `p0` minus the parent's rest `p1` by model index (zero when
    /// attached; a root: its rest `p0`).
    offsets: Vec<DVec3>,
    state: Vec<Dynamic>,
    /// Rest `p0` and `p1` by model index.
    rest_p0: Vec<DVec3>,
    rest_p1: Vec<DVec3>,
    /// Model index -> node id and node id -> model index (`None`: the identity).
    to_node: Option<(Vec<u32>, Vec<u32>)>,
    plan: Option<Plan>,
    time: f64,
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
        let (order, plan) = layout(skeleton, parallel);
        let identity = order.iter().enumerate().all(|(i, &o)| i as u32 == o);
        let mut index_of = vec![0u32; n];
        for (i, &o) in order.iter().enumerate() {
            index_of[o as usize] = i as u32;
        }
        // Masses, by node id, children after parents: a reverse pass.
        let mut mass = vec![0f64; n];
        for i in (0..n).rev() {
            let node = &skeleton.nodes[i];
            mass[i] += node.a1 as f64;
            if let Some(p) = node.parent {
                mass[p.index()] += mass[i];
            }
        }
        let mut fixed = Vec::with_capacity(n);
        let (mut rest_p0, mut rest_p1) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut offsets = Vec::with_capacity(n);
        for &o in &order {
            let node = &skeleton.nodes[o as usize];
            let (p0, p1) = (node.p0.as_dvec3(), node.p1.as_dvec3());
            let axis = p1 - p0;
            let len = axis.length();
            let m = mass[o as usize];
            let (parent, offset) = match node.parent {
                Some(p) => (index_of[p.index()], p0 - skeleton.node(p).p1.as_dvec3()),
                None => (NO_PARENT, p0),
            };
            fixed.push(Fixed {
                parent,
                detached: offset != DVec3::ZERO,
                axis0: if len > 0.0 { axis } else { DVec3::ZERO },
                len,
                inv_sqrt_mass: if m > 0.0 { 1.0 / m.sqrt() } else { 0.0 },
                mass: m,
                a0: node.a0 as f64,
            });
            offsets.push(offset);
            rest_p0.push(p0);
            rest_p1.push(p1);
        }
        let mut sim = Sim {
            params,
            fixed,
            offsets,
            state: vec![Dynamic::REST; n],
            rest_p0,
            rest_p1,
            to_node: (!identity).then_some((order, index_of)),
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

    fn consts(&self) -> StepConsts {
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
        let fixed = &self.fixed;
        let offsets = &self.offsets;
        let state = &mut self.state;
        match &self.plan {
            None => step_range(fixed, offsets, &k, 0, state, (DQuat::IDENTITY, DVec3::ZERO)),
            Some(plan) => {
                let top = plan.top as usize;
                step_range(
                    fixed,
                    offsets,
                    &k,
                    0,
                    &mut state[..top],
                    (DQuat::IDENTITY, DVec3::ZERO),
                );
                // The chunk roots' parents are top nodes, already stepped:
                // read them, then split the state into the chunks' ranges.
                let mut tasks = Vec::with_capacity(plan.chunks.len());
                for &(start, _) in &plan.chunks {
                    tasks.push((start as usize, parent_state(state, fixed, start as usize)));
                }
                let mut chunks = Vec::with_capacity(plan.chunks.len());
                let mut rest: &mut [Dynamic] = &mut state[..];
                let mut consumed = 0usize;
                for &(start, end) in &plan.chunks {
                    let (start, end) = (start as usize, end as usize);
                    let (_, tail) = std::mem::take(&mut rest).split_at_mut(start - consumed);
                    let (chunk, tail) = tail.split_at_mut(end - start);
                    chunks.push(chunk);
                    rest = tail;
                    consumed = end;
                }
                tasks
                    .into_par_iter()
                    .zip(chunks)
                    .for_each(|((start, parent), chunk)| {
                        step_range(fixed, offsets, &k, start, chunk, parent)
                    });
            }
        }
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

/// The new rotation and tip of node `i`'s parent (a root: identity, zero).
#[inline(always)]
fn parent_state(state: &[Dynamic], fixed: &[Fixed], i: usize) -> (DQuat, DVec3) {
    let p = fixed[i].parent;
    if p == NO_PARENT {
        (DQuat::IDENTITY, DVec3::ZERO)
    } else {
        let d = &state[p as usize];
        (d.world, d.p1)
    }
}

/// Steps the nodes of `chunk`, model indices `start..start + chunk.len()`,
/// in order: a whole subtree rooted at `start` (whose parent's new state is
/// `root_parent`), or the whole skeleton with `start == 0`. Where the CPU has
/// AVX the same code runs with its three-operand encoding (fewer register
/// copies; the same IEEE operations, so the same results).
fn step_range(
    fixed: &[Fixed],
    offsets: &[DVec3],
    k: &StepConsts,
    start: usize,
    chunk: &mut [Dynamic],
    root_parent: (DQuat, DVec3),
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        return unsafe { step_range_avx(fixed, offsets, k, start, chunk, root_parent) };
    }
    step_range_body::<false>(fixed, offsets, k, start, chunk, root_parent)
}

/// [`step_range_body`] compiled for AVX, four nodes at a time where it can.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn step_range_avx(
    fixed: &[Fixed],
    offsets: &[DVec3],
    k: &StepConsts,
    start: usize,
    chunk: &mut [Dynamic],
    root_parent: (DQuat, DVec3),
) {
    step_range_body::<true>(fixed, offsets, k, start, chunk, root_parent)
}

/// [`step_range`]'s loop; `QUADS`: four nodes per AVX register where four
/// consecutive nodes are independent (only in AVX code).
#[inline(always)]
fn step_range_body<const QUADS: bool>(
    fixed: &[Fixed],
    offsets: &[DVec3],
    k: &StepConsts,
    start: usize,
    chunk: &mut [Dynamic],
    root_parent: (DQuat, DVec3),
) {
    let fixed = &fixed[start..start + chunk.len()];
    let offsets = &offsets[start..start + chunk.len()];
    let parent = |chunk: &[Dynamic], f: &Fixed| {
        if f.parent == NO_PARENT {
            (DQuat::IDENTITY, DVec3::ZERO)
        } else if (f.parent as usize) < start {
            root_parent
        } else {
            let d = &chunk[f.parent as usize - start];
            (d.world, d.p1)
        }
    };
    let n = chunk.len();
    let mut i = 0;
    while i < n {
        let f = &fixed[i];
        #[cfg(target_arch = "x86_64")]
        if QUADS && i + 3 < n {
            let g = [f, &fixed[i + 1], &fixed[i + 2], &fixed[i + 3]];
            let regular = |f: &Fixed| !f.detached && f.len != 0.0;
            // Parents come first: none of the four is another's child when
            // the last three's parents lie before the first.
            if g.iter().all(|f| regular(f))
                && g[1..]
                    .iter()
                    .all(|f| f.parent == NO_PARENT || (f.parent as usize) < start + i)
            {
                let parents = [
                    parent(chunk, g[0]),
                    parent(chunk, g[1]),
                    parent(chunk, g[2]),
                    parent(chunk, g[3]),
                ];
                step_quad(g, &offsets[i..i + 4], k, parents, &mut chunk[i..i + 4]);
                i += 4;
                continue;
            }
        }
        // Two consecutive nodes in lanes, unless the second is the first's
        // child or either needs the general step.
        if i + 1 < n {
            let g = &fixed[i + 1];
            if !(f.detached | g.detached)
                && f.len != 0.0
                && g.len != 0.0
                && g.parent as usize != start + i
            {
                let (pa, pb) = (parent(chunk, f), parent(chunk, g));
                let (head, tail) = chunk.split_at_mut(i + 1);
                step_pair(
                    (f, g),
                    (&offsets[i], &offsets[i + 1]),
                    k,
                    pa,
                    pb,
                    &mut head[i],
                    &mut tail[0],
                );
                i += 2;
                continue;
            }
        }
        let (rp, pp1) = parent(chunk, f);
        step_node(f, &offsets[i], k, rp, pp1, &mut chunk[i]);
        i += 1;
    }
}

/// The model's order of the nodes (model index -> node id) and, for a large
/// skeleton, its parallel plan. Nodes are laid out breadth-first (within
/// the top part, and within each chunk), so consecutive nodes rarely depend
/// on each other and a core overlaps their work; parents still come first.
fn layout(skeleton: &Skeleton, parallel: bool) -> (Vec<u32>, Option<Plan>) {
    let n = skeleton.len();
    let roots: Vec<u32> = skeleton.roots().map(|r| r.0).collect();
    let breadth_first = |from: &[u32], keep: &dyn Fn(u32) -> bool, out: &mut Vec<u32>| {
        let mut head = out.len();
        out.extend(from.iter().copied().filter(|&i| keep(i)));
        while head < out.len() {
            let i = out[head];
            head += 1;
            for c in &skeleton.nodes[i as usize].children {
                if keep(c.0) {
                    out.push(c.0);
                }
            }
        }
    };
    let mut order = Vec::with_capacity(n);
    if n < PARALLEL_MIN_NODES || !parallel {
        breadth_first(&roots, &|_| true, &mut order);
        return (order, None);
    }
    // Subtree sizes (children after parents: a reverse pass).
    let mut size = vec![1u32; n];
    for i in (0..n).rev() {
        if let Some(p) = skeleton.nodes[i].parent {
            size[p.index()] += size[i];
        }
    }
    let target = (n / 64).max(2048) as u32;
    let mut is_top = vec![false; n];
    let mut chunk_roots = Vec::new();
    let mut stack = roots.clone();
    while let Some(i) = stack.pop() {
        if size[i as usize] <= target {
            chunk_roots.push(i);
        } else {
            is_top[i as usize] = true;
            stack.extend(skeleton.nodes[i as usize].children.iter().map(|c| c.0));
        }
    }
    breadth_first(&roots, &|i| is_top[i as usize], &mut order);
    let top = order.len() as u32;
    let mut chunks = Vec::with_capacity(chunk_roots.len());
    for &r in &chunk_roots {
        let start = order.len() as u32;
        breadth_first(&[r], &|_| true, &mut order);
        chunks.push((start, order.len() as u32));
    }
    (order, Some(Plan { top, chunks }))
}

#[cfg(test)]
mod tests {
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
    fn angle_of_agrees_with_atan2() {
        let mut worst = 0f64;
        for i in 0..=20_000 {
            let a = std::f64::consts::PI * i as f64 / 20_000.0;
            for r in [1.0, 1e-3, 7.5] {
                let (s, c) = (a.sin() * r, a.cos() * r);
                worst = worst.max((angle_of(s, c) - s.atan2(c)).abs());
            }
        }
        assert!(worst < 2e-12, "{worst}");
        assert_eq!(angle_of(0.0, 0.0), 0.0);
        assert_eq!(angle_of(f64::NAN, 1.0), 0.0);
        assert_eq!(angle_of(0.0, -1.0), std::f64::consts::PI);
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
    fn chain(lengths: &[f32]) -> Skeleton {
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

    #[test]
    fn the_kernel_agrees_with_the_general_step_and_two_lanes_with_one() {
        let mut rng = crate::rng::Pcg32::seeded(11);
        let mut r = move || rng.next_f32() as f64 * 2.0 - 1.0;
        let sim = Sim::new(&chain(&[1.0]), SimParams::default()).unwrap();
        let mut k = sim.consts();
        let (mut kernel_steps, mut checked) = (0, 0);
        let node = |r: &mut dyn FnMut() -> f64| {
            let axis0 = DVec3::new(r(), r(), r()) * 2.0;
            let mass = r().abs() * 0.5;
            let f = Fixed {
                parent: 0,
                detached: false,
                axis0,
                len: axis0.length(),
                inv_sqrt_mass: if mass > 0.0 { 1.0 / mass.sqrt() } else { 0.0 },
                mass,
                a0: r().abs() * 0.1,
            };
            let quat = |r: &mut dyn FnMut() -> f64| {
                DQuat::from_xyzw(r(), r(), r(), r() + 2.0 * r().signum()).normalize()
            };
            let (rp, local) = (quat(r), quat(r));
            let d = Dynamic {
                local,
                world: rp * local,
                p1: DVec3::new(r(), r(), r()),
                vel: DVec3::new(r(), r(), r()) * 10.0,
            };
            (f, rp, DVec3::new(r(), r(), r()), d)
        };
        let bits = |d: &Dynamic| {
            let (l, w) = (d.local.to_array(), d.world.to_array());
            let (p, v) = (d.p1.to_array(), d.vel.to_array());
            l.into_iter()
                .chain(w)
                .chain(p)
                .chain(v)
                .map(f64::to_bits)
                .collect::<Vec<_>>()
        };
        for i in 0..4000 {
            k.wind_dt = DVec3::new(r(), 0.0, r()) * 0.1;
            let (f, rp, pp1, d) = node(&mut r);
            let (g, rq, pq1, e) = node(&mut r);
            let (mut one, mut general) = (d, d);
            step_node(&f, &DVec3::ZERO, &k, rp, pp1, &mut one);
            step_node_general(&f, &DVec3::ZERO, &k, rp, pp1, &mut general);
            let close = |a: DVec3, b: DVec3| (a - b).length() <= 1e-9 * (1.0 + b.length());
            assert!(
                (one.local - general.local).length() < 1e-12
                    && (one.world - general.world).length() < 1e-12
                    && close(one.p1, general.p1)
                    && close(one.vel, general.vel),
                "{i}: {one:?} vs {general:?}"
            );
            if !kernel::<f64>(&k, kernel_in(&f, rp, &d)).rare {
                kernel_steps += 1;
            }
            // Two nodes in lanes: bit for bit what each gets alone.
            let (mut a, mut b, mut lone_b) = (d, e, e);
            step_node(&g, &DVec3::ZERO, &k, rq, pq1, &mut lone_b);
            step_pair(
                (&f, &g),
                (&DVec3::ZERO, &DVec3::ZERO),
                &k,
                (rp, pp1),
                (rq, pq1),
                &mut a,
                &mut b,
            );
            assert_eq!(bits(&a), bits(&one), "{i}");
            assert_eq!(bits(&b), bits(&lone_b), "{i}");
            checked += 1;
        }
        // Four nodes in AVX lanes (where the CPU has it): a parent and four
        // children stepped as one range, against each child alone.
        for i in 0..500 {
            let (f0, _, _, d0) = node(&mut r);
            let kids: Vec<_> = (0..4).map(|_| node(&mut r)).collect();
            let mut fixed = vec![Fixed {
                parent: NO_PARENT,
                ..f0
            }];
            fixed.extend(kids.iter().map(|(f, ..)| *f));
            let mut state = vec![d0];
            state.extend(kids.iter().map(|(.., d)| *d));
            let offsets = vec![DVec3::ZERO; 5];
            step_range(
                &fixed,
                &offsets,
                &k,
                0,
                &mut state,
                (DQuat::IDENTITY, DVec3::ZERO),
            );
            for (j, (f, .., d)) in kids.iter().enumerate() {
                let mut alone = *d;
                step_node(f, &DVec3::ZERO, &k, state[0].world, state[0].p1, &mut alone);
                assert_eq!(bits(&state[j + 1]), bits(&alone), "{i} {j}");
            }
        }
        // Random states take the kernel (its special cases are the general
        // step's, exercised by the zero-length and half-turn tests).
        assert!(
            kernel_steps > checked * 9 / 10,
            "{kernel_steps} of {checked}"
        );
    }

    #[test]
    fn two_lanes_and_four_lanes_step_alike() {
        use crate::lsystem::{derive, Mode, RewriteOptions};
        let g = crate::preset::get("small-tree").unwrap();
        let d = derive(&g, &RewriteOptions::new(7, Mode::Deterministic)).unwrap();
        let sk = crate::turtle::interpret(&d.symbols, &crate::turtle::TurtleParams::of(&g))
            .unwrap()
            .simplified(1e-4);
        let mut a = Sim::with_layout(&sk, SimParams::default(), false).unwrap();
        let mut b = a.clone();
        for _ in 0..60 {
            a.step(); // four lanes where the CPU has AVX
            let k = b.consts();
            let root = (DQuat::IDENTITY, DVec3::ZERO);
            step_range_body::<false>(&b.fixed, &b.offsets, &k, 0, &mut b.state, root);
            b.time += b.params.dt;
        }
        assert_eq!(a.positions(), b.positions());
        assert_eq!(a.local_rotations(), b.local_rotations());
        assert!(a.tips() != Sim::new(&sk, SimParams::default()).unwrap().tips());
    }

    #[test]
    fn parallel_steps_equal_sequential_ones() {
        use crate::lsystem::{derive, Mode, RewriteOptions};
        let g = crate::preset::get("small-tree").unwrap();
        let d = derive(&g, &RewriteOptions::new(12, Mode::Deterministic)).unwrap();
        let sk = crate::turtle::interpret(&d.symbols, &crate::turtle::TurtleParams::of(&g))
            .unwrap()
            .simplified(1e-4);
        assert!(sk.len() >= PARALLEL_MIN_NODES);
        let mut par = Sim::new(&sk, SimParams::default()).unwrap();
        let mut seq = Sim::with_layout(&sk, SimParams::default(), false).unwrap();
        assert!(par.plan.as_ref().is_some_and(|p| p.chunks.len() > 4));
        assert!(seq.plan.is_none());
        for _ in 0..30 {
            par.step();
            seq.step();
        }
        assert_eq!(par.pose(), seq.pose());
        assert_eq!(par.positions(), seq.positions());
    }
}
