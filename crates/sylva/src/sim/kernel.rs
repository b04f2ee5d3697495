//! One node's step and a range's: the per-node constants and state
//! ([`Fixed`], [`Dynamic`]), the branch-free kernel over [`Lane`]s for the
//! common case and how one, two or four nodes are packed into it, the general
//! step with every special case, and the loop that steps a contiguous range
//! of nodes in the model's order (four lanes only behind an [`Avx`] token).

#[cfg(target_arch = "x86_64")]
use super::lanes::F4;
use super::lanes::{Avx, Lane, F2, M3, Q4, V3};
use super::model::rotation_between;
use glam::{DMat3, DQuat, DVec3};

/// Marks a root in `Fixed::parent`.
pub(super) const NO_PARENT: u32 = u32::MAX;

/// Per-node constants, in the model's order (64 bytes: one cache line).
#[derive(Clone, Copy, Debug)]
pub(super) struct Fixed {
    /// Parent's index in the model's order, or `NO_PARENT`.
    pub(super) parent: u32,
    /// True when the node's rest `p0` is off its parent's rest `p1` (its
    /// offset, in `Sim::offsets`, is carried too).
    pub(super) detached: bool,
    /// Rest `p1 - p0` (zero for a zero-length branch).
    pub(super) axis0: DVec3,
    /// Rest length.
    pub(super) len: f64,
    /// `1 / sqrt(mass)` (0 for a massless branch: no wind load).
    pub(super) inv_sqrt_mass: f64,
    /// Subtree mass: `a1` plus the children's masses.
    pub(super) mass: f64,
    /// Strength: `a0`.
    pub(super) a0: f64,
}

/// Per-node state, in the model's order.
#[derive(Clone, Copy, Debug)]
pub(super) struct Dynamic {
    /// Rotation from rest relative to the parent's.
    pub(super) local: DQuat,
    /// Rotation from rest: `parent.world * local`.
    pub(super) world: DQuat,
    /// Current tip.
    pub(super) p1: DVec3,
    /// Tip velocity.
    pub(super) vel: DVec3,
}

impl Dynamic {
    /// At rest at the origin: no rotation, no velocity.
    pub(super) const REST: Dynamic = Dynamic {
        local: DQuat::IDENTITY,
        world: DQuat::IDENTITY,
        p1: DVec3::ZERO,
        vel: DVec3::ZERO,
    };
}

/// Step-wide constants.
#[derive(Clone, Copy)]
pub(super) struct StepConsts {
    /// Wind velocity change before the mass factor: `wind * dt`.
    pub(super) wind_dt: DVec3,
    /// Gravity velocity change per unit mass: `gravity_scale * dt`.
    pub(super) gravity_dt: f64,
    /// The step, seconds.
    pub(super) dt: f64,
    /// `damping / dt`: a displacement to a damped velocity.
    pub(super) damping_inv_dt: f64,
    /// `damping * stiffness`.
    pub(super) damping_stiffness: f64,
}

/// [`angle_of`] for `s >= 0` and `(s, c)` not both zero, over lanes.
#[inline(always)]
fn angle_of_lanes<L: Lane>(s: L, c: L) -> L {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI};
    const TAN_PI_12: f64 = 0.267_949_192_431_122_7;
    const SQRT_3: f64 = 1.732_050_807_568_877_2;
    let k = |x: f64| s.splat(x);
    let ac = c.abs();
    let swap = s.gt(ac);
    let num = L::select(swap, ac, s);
    let den = L::select(swap, s, ac);
    let reduce = num.gt(k(TAN_PI_12) * den);
    let sq3 = k(SQRT_3);
    let top = L::select(reduce, sq3 * num - den, num);
    let bottom = L::select(reduce, sq3 * den + num, den);
    let base = L::select(reduce, k(FRAC_PI_6), k(0.0));
    let x = top / bottom;
    let z = x * x;
    let z2 = z * z;
    let z4 = z2 * z2;
    let series = (k(1.0) - z * k(1.0 / 3.0))
        + z2 * (k(1.0 / 5.0) - z * k(1.0 / 7.0))
        + z4 * ((k(1.0 / 9.0) - z * k(1.0 / 11.0)) + z2 * (k(1.0 / 13.0) - z * k(1.0 / 15.0)))
        + z4 * z4 * k(1.0 / 17.0);
    let a = base + x * series;
    let a = L::select(swap, k(FRAC_PI_2) - a, a);
    L::select(k(0.0).gt(c), k(PI) - a, a)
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
    let s = |x: f64| n.len.splat(x);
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

/// Four independent attached, non-zero-length nodes' steps at once, one per
/// AVX lane (the same results as [`step_node`] on each); `avx` proves the CPU
/// has AVX.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn step_quad(
    avx: Avx,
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
    let l =
        |g: &dyn Fn(&KernelIn<f64>) -> f64| F4::new(avx, g(&n[0]), g(&n[1]), g(&n[2]), g(&n[3]));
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

/// Off x86_64 no [`Avx`] token exists, so there is no four-lane step to take.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn step_quad(
    avx: Avx,
    _: [&Fixed; 4],
    _: &[DVec3],
    _: &StepConsts,
    _: [(DQuat, DVec3); 4],
    _: &mut [Dynamic],
) {
    match avx {}
}

/// Steps the nodes of `chunk`, model indices `start..start + chunk.len()`,
/// in order: a whole subtree rooted at `start` (whose parent's new state is
/// `root_parent`), or the whole skeleton with `start == 0`. Where the CPU has
/// AVX the same code runs with its three-operand encoding (fewer register
/// copies; the same IEEE operations, so the same results).
pub(super) fn step_range(
    fixed: &[Fixed],
    offsets: &[DVec3],
    k: &StepConsts,
    start: usize,
    chunk: &mut [Dynamic],
    root_parent: (DQuat, DVec3),
) {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx) = Avx::detect() {
        return step_range_on_avx(avx, fixed, offsets, k, start, chunk, root_parent);
    }
    step_range_body(None, fixed, offsets, k, start, chunk, root_parent)
}

/// [`step_range_body`] compiled for AVX, four nodes at a time where it can:
/// safe, because only a CPU with AVX has an [`Avx`] token to pass.
#[cfg(target_arch = "x86_64")]
fn step_range_on_avx(
    avx: Avx,
    fixed: &[Fixed],
    offsets: &[DVec3],
    k: &StepConsts,
    start: usize,
    chunk: &mut [Dynamic],
    root_parent: (DQuat, DVec3),
) {
    // SAFETY: `avx` is a token, which only `Avx::detect` makes and only after
    // the run-time check found AVX, the one feature `step_range_avx` enables.
    unsafe { step_range_avx(avx, fixed, offsets, k, start, chunk, root_parent) }
}

/// [`step_range_body`] with AVX enabled, four nodes at a time where it can.
///
/// # Safety
///
/// The CPU must have AVX. Holding `avx` proves it, so [`step_range_on_avx`]
/// is the safe way in; the function is `unsafe` only because Rust before
/// 1.86 (the workspace supports 1.85) admits `#[target_feature]` on unsafe
/// functions alone.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn step_range_avx(
    avx: Avx,
    fixed: &[Fixed],
    offsets: &[DVec3],
    k: &StepConsts,
    start: usize,
    chunk: &mut [Dynamic],
    root_parent: (DQuat, DVec3),
) {
    step_range_body(Some(avx), fixed, offsets, k, start, chunk, root_parent)
}

/// [`step_range`]'s loop; with an `avx` token, four nodes per AVX register
/// where four consecutive nodes are independent (only in AVX code).
#[inline(always)]
fn step_range_body(
    avx: Option<Avx>,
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
        if let (Some(avx), true) = (avx, i + 3 < n) {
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
                step_quad(avx, g, &offsets[i..i + 4], k, parents, &mut chunk[i..i + 4]);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::model::tests::chain;
    use crate::sim::{Sim, SimParams};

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
            step_range_body(None, &b.fixed, &b.offsets, &k, 0, &mut b.state, root);
            b.time += b.params.dt;
        }
        assert_eq!(a.positions(), b.positions());
        assert_eq!(a.local_rotations(), b.local_rotations());
        assert!(a.tips() != Sim::new(&sk, SimParams::default()).unwrap().tips());
    }
}
