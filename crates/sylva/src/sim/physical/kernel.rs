//! One step of the physical model over a range of nodes: the inward pass of
//! the articulated-body algorithm (each node's articulated inertia and bias
//! wrench, its joint solved with the spring implicit, handed to its parent)
//! and the outward pass (accelerations, the semi-implicit Euler update of
//! joint velocities then rotations, the new kinematics). Both are written
//! once over [`Lane`]s and run on one, two (SSE2) or four (AVX) independent
//! consecutive nodes, bit for bit alike.
//!
//! Frames: every spatial quantity is in world axes at the node's joint `p0`
//! (angular part first), so moving one to the parent's joint is a pure
//! translation by `r = p0 - parent's p0`. Lengths are metres (model units
//! times the scale), velocities metres per second, except the stored tips,
//! joints and tip velocities, which stay in model units.

#[cfg(target_arch = "x86_64")]
use super::super::lanes::F4;
use super::super::lanes::{Avx, Lane, F2, M3, Q4, V3};
use super::algebra::{
    add_m3, exp, log, rotate_back, scale_m3, select_m3, select_s3, skew, skew_sym_skew, sym_part2,
    sym_times, times_skew, transpose_times_sym, S3,
};
use glam::{DQuat, DVec3};

/// Floats in a node's slot: the articulated inertia and bias handed up by
/// its children (27), then, after the inward pass, the solve the outward
/// pass reads (25).
pub(in crate::sim) const SLOT: usize = 28;
/// A node's slot.
pub(in crate::sim) type Slot = [f64; SLOT];

// The articulated inertia and bias in a slot: A (symmetric), H (columns),
// M (symmetric), n, f.
const ACC_A: usize = 0;
const ACC_H: usize = 6;
const ACC_M: usize = 15;
const ACC_N: usize = 21;
const ACC_F: usize = 24;
/// Floats of an articulated inertia and bias.
pub(in crate::sim) const ACC: usize = 27;
// The solve in a slot: W = (A + lambda I)^-1, W u, W H, r (metres), the
// parent's rotation at the step's start.
const SOL_W: usize = 0;
const SOL_WU: usize = 6;
const SOL_GA: usize = 9;
const SOL_R: usize = 18;
const SOL_RP: usize = 21;
const SOL: usize = 25;

// The inward kernel's inputs.
const I_RP: usize = 0;
const I_LOCAL: usize = 4;
const I_B: usize = 8;
const I_OMEGA: usize = 11;
const I_OMEGA_P: usize = 14;
const I_V0: usize = 17;
const I_R: usize = 20;
const I_WIND: usize = 23;
const I_ACC: usize = 26;
const I_BODY: usize = I_ACC + ACC;
const IN: usize = I_BODY + BODY;

// The outward kernel's inputs.
const O_SOL: usize = 0;
const O_ACCEL_P: usize = SOL;
const O_W: usize = O_ACCEL_P + 6;
const O_LOCAL: usize = O_W + 3;
const O_RP: usize = O_LOCAL + 4;
const O_PP1: usize = O_RP + 4;
const O_OMEGA_P: usize = O_PP1 + 3;
const O_VEL_P: usize = O_OMEGA_P + 3;
const O_OFFSET: usize = O_VEL_P + 3;
const O_AXIS0: usize = O_OFFSET + 3;
const O_LAMBDA: usize = O_AXIS0 + 3;
const O_FREE: usize = O_LAMBDA + 1;
const OIN: usize = O_FREE + 1;

// The outward kernel's outputs.
const R_ACCEL: usize = 0;
const R_W: usize = 6;
const R_LOCAL: usize = 9;
const R_WORLD: usize = 13;
const R_P0: usize = 17;
const R_P1: usize = 20;
const R_OMEGA: usize = 23;
const R_VEL: usize = 26;
const R_OK: usize = 29;
const ROUT: usize = 30;

/// Per-node constants of the physical model, in the model's order (SI).
#[derive(Clone, Copy, Debug, Default)]
pub(in crate::sim) struct Body {
    /// Mass of the segment and its leaves, kg.
    pub(in crate::sim) m: f64,
    /// Moment of inertia about the joint, across the segment: `m L² / 3`.
    pub(in crate::sim) j: f64,
    /// Moment of inertia about the segment's own axis: `m r² / 2`.
    pub(in crate::sim) jax: f64,
    /// First moment about the joint: `m L / 2`.
    pub(in crate::sim) h: f64,
    /// Joint stiffness `E I / L`, N m per radian.
    pub(in crate::sim) k: f64,
    /// The joint's damping plus `dt k` (the spring's velocity term taken at
    /// the step's end), N m s per radian.
    pub(in crate::sim) kd: f64,
    /// The joint's implicit inertia `dt c + dt² k`, kg m².
    pub(in crate::sim) lambda: f64,
    /// Drag factor of the wood, `rho C_d (r0 + r1) L / 2`, kg/m.
    pub(in crate::sim) b_wood: f64,
    /// Drag factor of the leaves, `rho C_d A / 2`, kg/m.
    pub(in crate::sim) b_leaf: f64,
    /// `2 dt / m` (0 when massless): drag taken semi-implicitly.
    pub(in crate::sim) drag_inv: f64,
    /// `1 / L` in model units (0 for a zero-length segment).
    pub(in crate::sim) inv_len: f64,
    /// The torque the joint holds at rest, N m, in the parent's rest frame:
    /// what its subtree's weight puts on it in the grown shape (zero when
    /// the tree is not taken as grown under its weight).
    pub(in crate::sim) preload: [f64; 3],
    /// 1 for a joint that turns, 0 for one held rigid (zero length or no
    /// stiffness: the segment goes with its parent).
    pub(in crate::sim) free: f64,
    /// The wind lattice cell of the rest midpoint.
    pub(in crate::sim) cell: u32,
    /// The rest midpoint's place in the cell.
    pub(in crate::sim) frac: [f32; 3],
}

/// Floats of [`Body`] the inward kernel reads.
const BODY: usize = 14;

impl Body {
    /// The floats the inward kernel reads, in its order.
    fn floats(&self) -> [f64; BODY] {
        [
            self.m,
            self.j,
            self.jax,
            self.h,
            self.k,
            self.kd,
            self.lambda,
            self.b_wood,
            self.b_leaf,
            self.drag_inv,
            self.inv_len,
            self.preload[0],
            self.preload[1],
            self.preload[2],
        ]
    }
}

/// Writes `v` into lane `l` of `x`'s columns from float `at`.
#[inline(always)]
fn put<const N: usize, const K: usize>(x: &mut Columns<N>, l: usize, at: usize, v: &[f64; K]) {
    for (col, &v) in x[at..at + K].iter_mut().zip(v) {
        col[l] = v;
    }
}

/// Per-node motion beyond [`super::super::kernel::Dynamic`]: the joint's
/// angular velocity in the parent's rest frame, the segment's angular
/// velocity in world axes, and its current joint point (model units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(in crate::sim) struct Motion {
    /// Joint angular velocity, rad/s, in the parent's rest frame.
    pub(in crate::sim) w: DVec3,
    /// Angular velocity of the segment, rad/s, world.
    pub(in crate::sim) omega: DVec3,
    /// Current `p0`, model units.
    pub(in crate::sim) p0: DVec3,
}

/// Step-wide constants.
#[derive(Clone, Copy, Debug)]
pub(in crate::sim) struct PhysConsts {
    /// Metres per model unit.
    pub(in crate::sim) scale: f64,
    /// Step, seconds.
    pub(in crate::sim) dt: f64,
    /// Gravity's acceleration downwards, m/s².
    pub(in crate::sim) gravity: f64,
}

/// A node's parent as the inward pass reads it (the step's start).
#[derive(Clone, Copy, Debug)]
pub(in crate::sim) struct ParentOld {
    pub(in crate::sim) world: DQuat,
    pub(in crate::sim) p0: DVec3,
    pub(in crate::sim) p1: DVec3,
    pub(in crate::sim) omega: DVec3,
    pub(in crate::sim) vel: DVec3,
}

/// A node's parent as the outward pass reads it (already stepped).
#[derive(Clone, Copy, Debug)]
pub(in crate::sim) struct ParentNew {
    pub(in crate::sim) world: DQuat,
    pub(in crate::sim) p1: DVec3,
    pub(in crate::sim) omega: DVec3,
    pub(in crate::sim) vel: DVec3,
    pub(in crate::sim) accel: [f64; 6],
}

impl ParentOld {
    /// The ground under a root: fixed, at rest.
    pub(in crate::sim) const GROUND: ParentOld = ParentOld {
        world: DQuat::IDENTITY,
        p0: DVec3::ZERO,
        p1: DVec3::ZERO,
        omega: DVec3::ZERO,
        vel: DVec3::ZERO,
    };
}

impl ParentNew {
    /// The ground under a root.
    pub(in crate::sim) const GROUND: ParentNew = ParentNew {
        world: DQuat::IDENTITY,
        p1: DVec3::ZERO,
        omega: DVec3::ZERO,
        vel: DVec3::ZERO,
        accel: [0.0; 6],
    };
}

#[inline(always)]
fn v3<L: Lane>(x: &[L], i: usize) -> V3<L> {
    V3(x[i], x[i + 1], x[i + 2])
}

#[inline(always)]
fn q4<L: Lane>(x: &[L], i: usize) -> Q4<L> {
    Q4(x[i], x[i + 1], x[i + 2], x[i + 3])
}

#[inline(always)]
fn s3<L: Lane>(x: &[L], i: usize) -> S3<L> {
    S3(x[i], x[i + 1], x[i + 2], x[i + 3], x[i + 4], x[i + 5])
}

#[inline(always)]
fn m3<L: Lane>(x: &[L], i: usize) -> M3<L> {
    M3(v3(x, i), v3(x, i + 3), v3(x, i + 6))
}

#[inline(always)]
fn put_v3<L: Lane>(x: &mut [L], i: usize, v: V3<L>) {
    (x[i], x[i + 1], x[i + 2]) = (v.0, v.1, v.2);
}

#[inline(always)]
fn put_q4<L: Lane>(x: &mut [L], i: usize, q: Q4<L>) {
    (x[i], x[i + 1], x[i + 2], x[i + 3]) = (q.0, q.1, q.2, q.3);
}

#[inline(always)]
fn put_s3<L: Lane>(x: &mut [L], i: usize, s: S3<L>) {
    x[i..i + 6].copy_from_slice(&[s.0, s.1, s.2, s.3, s.4, s.5]);
}

#[inline(always)]
fn put_m3<L: Lane>(x: &mut [L], i: usize, m: M3<L>) {
    put_v3(x, i, m.0);
    put_v3(x, i + 3, m.1);
    put_v3(x, i + 6, m.2);
}

/// The inward pass for one node (per lane): its articulated inertia and
/// bias handed to its parent's joint (`[..ACC]`), and its solve (`[ACC..]`).
#[inline(always)]
fn inward<L: Lane>(k: &PhysConsts, x: &[L; IN]) -> [L; ACC + SOL] {
    let z = x[0].splat(0.0);
    let c = |v: f64| z.splat(v);
    let body = &x[I_BODY..];
    let (m, j, jax, h) = (body[0], body[1], body[2], body[3]);
    let (stiff, kd, lambda) = (body[4], body[5], body[6]);
    let (b_wood, b_leaf, drag_inv, inv_len) = (body[7], body[8], body[9], body[10]);
    let scale = c(k.scale);
    let b = v3(x, I_B);
    let d = b.scale(inv_len);
    // The segment's spatial inertia at its joint.
    let a_body = S3::iso_plus_outer(j, jax - j, d);
    let hd = d.scale(h);
    // Gravity at the centre of mass, drag at the midpoint on the velocity
    // relative to the air (the wood's on its part normal to the segment).
    let g = c(k.gravity);
    let f_grav = V3(z, z - m * g, z);
    let n_grav = hd.cross(V3(z, z - g, z));
    let half = b.scale(c(0.5));
    let v_mid = v3(x, I_V0).add(v3(x, I_OMEGA).cross(half)).scale(scale);
    let v_rel = v3(x, I_WIND).sub(v_mid);
    let v_n = v_rel.sub(d.scale(v_rel.dot(d)));
    let (cw, cl) = (
        b_wood * v_n.dot(v_n).sqrt(),
        b_leaf * v_rel.dot(v_rel).sqrt(),
    );
    let semi = c(1.0) / (c(1.0) + drag_inv * (cw + cl));
    let f_air = v_n.scale(cw).add(v_rel.scale(cl)).scale(semi);
    let n_air = half.scale(scale).cross(f_air);
    // Articulated inertia and bias wrench (p = -f_ext) with the children's.
    let a_art = a_body.add(s3(x, I_ACC + ACC_A));
    let h_art = add_m3(skew(hd), m3(x, I_ACC + ACC_H));
    let m_art = s3(x, I_ACC + ACC_M).add_diagonal(m);
    let n_art = v3(x, I_ACC + ACC_N).sub(n_grav.add(n_air));
    let f_art = v3(x, I_ACC + ACC_F).sub(f_grav.add(f_air));
    // The joint: spring and damper, the spring's next-step part implicit.
    let rp = q4(x, I_RP);
    let phi = rp.rotate(log(q4(x, I_LOCAL)));
    let omega_rel = v3(x, I_OMEGA).sub(v3(x, I_OMEGA_P));
    let preload = rp.rotate(v3(body, 11));
    let tau = phi.scale(z - stiff).sub(omega_rel.scale(kd)).add(preload);
    let w = a_art.add_diagonal(lambda).inverse();
    let u = tau.sub(n_art);
    let wu = w.mul(u);
    let ga = sym_times(w, h_art);
    // What the joint passes on: A - A W A = lambda (I - lambda W),
    // H - A W H = lambda W H, M - H^T W H, and the bias plus U W u.
    // A joint held rigid (no length or no stiffness) passes everything on.
    let free = L::and(stiff.gt(z), inv_len.gt(z));
    let a1 = select_s3(
        free,
        w.scale(z - lambda * lambda).add_diagonal(lambda),
        a_art,
    );
    let h1 = select_m3(free, scale_m3(ga, lambda), h_art);
    let m1 = select_s3(free, m_art.sub(transpose_times_sym(h_art, ga)), m_art);
    let n1 = V3::select(free, tau.sub(wu.scale(lambda)), n_art);
    let f1 = V3::select(free, f_art.add(h_art.mul_transpose(wu)), f_art);
    // Moved to the parent's joint.
    let r = v3(x, I_R).scale(scale);
    let p = times_skew(h1, r);
    let a2 = a1.sub(sym_part2(p)).sub(skew_sym_skew(r, m1));
    let [mc0, mc1, mc2] = m1.columns();
    let h2 = M3(
        h1.0.add(r.cross(mc0)),
        h1.1.add(r.cross(mc1)),
        h1.2.add(r.cross(mc2)),
    );
    let n2 = n1.add(r.cross(f1));
    let mut out = [z; ACC + SOL];
    put_s3(&mut out, ACC_A, a2);
    put_m3(&mut out, ACC_H, h2);
    put_s3(&mut out, ACC_M, m1);
    put_v3(&mut out, ACC_N, n2);
    put_v3(&mut out, ACC_F, f1);
    let sol = &mut out[ACC..];
    put_s3(sol, SOL_W, w);
    put_v3(sol, SOL_WU, wu);
    put_m3(sol, SOL_GA, ga);
    put_v3(sol, SOL_R, r);
    put_q4(sol, SOL_RP, rp);
    out
}

/// The outward pass for one node (per lane): its accelerations, the joint's
/// new velocity and rotation (semi-implicit Euler), and the new kinematics
/// under its already stepped parent.
#[inline(always)]
fn outward<L: Lane>(k: &PhysConsts, x: &[L; OIN]) -> [L; ROUT] {
    let z = x[0].splat(0.0);
    let c = |v: f64| z.splat(v);
    let dt = c(k.dt);
    let sol = &x[O_SOL..];
    let (w, wu, ga, r) = (
        s3(sol, SOL_W),
        v3(sol, SOL_WU),
        m3(sol, SOL_GA),
        v3(sol, SOL_R),
    );
    let alpha = v3(x, O_ACCEL_P);
    let a = v3(x, O_ACCEL_P + 3).add(alpha.cross(r));
    let lambda = x[O_LAMBDA];
    let free = x[O_FREE].gt(z);
    let qdd = wu.sub(alpha).add(w.mul(alpha).scale(lambda)).sub(ga.mul(a));
    let qdd = V3::select(free, qdd, V3(z, z, z));
    let w_new = v3(x, O_W).add(rotate_back(q4(sol, SOL_RP), qdd).scale(dt));
    let local = exp(w_new.scale(dt)).mul(q4(x, O_LOCAL));
    // First-order renormalisation of the product.
    let drift = local.0 * local.0 + local.1 * local.1 + local.2 * local.2 + local.3 * local.3;
    let fix = c(1.5) - c(0.5) * drift;
    let local = Q4(local.0 * fix, local.1 * fix, local.2 * fix, local.3 * fix);
    let rp = q4(x, O_RP);
    let world = rp.mul(local);
    let off = rp.rotate(v3(x, O_OFFSET));
    let p0 = v3(x, O_PP1).add(off);
    let b = world.rotate(v3(x, O_AXIS0));
    let omega_p = v3(x, O_OMEGA_P);
    let omega = omega_p.add(rp.rotate(w_new));
    let vel = v3(x, O_VEL_P).add(omega_p.cross(off)).add(omega.cross(b));
    let mut out = [z; ROUT];
    put_v3(&mut out, R_ACCEL, alpha.add(qdd));
    put_v3(&mut out, R_ACCEL + 3, a);
    put_v3(&mut out, R_W, w_new);
    put_q4(&mut out, R_LOCAL, local);
    put_q4(&mut out, R_WORLD, world);
    put_v3(&mut out, R_P0, p0);
    put_v3(&mut out, R_P1, p0.add(b));
    put_v3(&mut out, R_OMEGA, omega);
    put_v3(&mut out, R_VEL, vel);
    // Finite and not running away: any infinity or NaN in the new tip or
    // its velocity makes the sum NaN, which fails the comparison.
    let p1 = p0.add(b);
    let w2 = w_new.dot(w_new);
    let any = (p1.0 + p1.1 + p1.2 + vel.0 + vel.1 + vel.2) * z;
    let ok = c(MAX_JOINT_SPEED * MAX_JOINT_SPEED).gt(w2 + any);
    out[R_OK] = L::select(ok, c(1.0), z);
    out
}

/// Lanes loaded from and stored to columns of up to four nodes' floats
/// (column `o` holds float `o` of each node, node `l` in place `l`), a
/// vector at a time.
trait Pack: Lane {
    /// What a value of the type needs to exist (AVX's token).
    type Token: Copy;
    /// The value whose lane `l` is `col[l]`.
    fn pack(t: Self::Token, col: &[f64; 4]) -> Self;
    /// Writes lane `l` into `col[l]`.
    fn store(self, col: &mut [f64; 4]);
}

impl Pack for f64 {
    type Token = ();
    #[inline(always)]
    fn pack(_: (), col: &[f64; 4]) -> f64 {
        col[0]
    }
    #[inline(always)]
    fn store(self, col: &mut [f64; 4]) {
        col[0] = self;
    }
}

impl Pack for F2 {
    type Token = ();
    #[inline(always)]
    fn pack(_: (), col: &[f64; 4]) -> F2 {
        F2::new(col[0], col[1])
    }
    #[inline(always)]
    fn store(self, col: &mut [f64; 4]) {
        col[..2].copy_from_slice(&self.lanes());
    }
}

#[cfg(target_arch = "x86_64")]
impl Pack for F4 {
    type Token = Avx;
    #[inline(always)]
    fn pack(avx: Avx, col: &[f64; 4]) -> F4 {
        F4::load(avx, col)
    }
    #[inline(always)]
    fn store(self, col: &mut [f64; 4]) {
        *col = self.lanes();
    }
}

/// Columns of up to four nodes' floats.
type Columns<const N: usize> = [[f64; 4]; N];

/// [`inward`] on the nodes of rows `x` as lanes of `L`, into columns `y`
/// (no closure: one would be compiled apart from the AVX code calling it).
#[inline(always)]
fn inward_lanes<L: Pack>(
    t: L::Token,
    k: &PhysConsts,
    x: &Columns<IN>,
    y: &mut Columns<{ ACC + SOL }>,
) {
    let lanes: [L; IN] = std::array::from_fn(|i| L::pack(t, &x[i]));
    for (col, v) in y.iter_mut().zip(inward(k, &lanes)) {
        v.store(col);
    }
}

/// [`outward`] on the nodes of rows `x` as lanes of `L`, into columns `y`.
#[inline(always)]
fn outward_lanes<L: Pack>(t: L::Token, k: &PhysConsts, x: &Columns<OIN>, y: &mut Columns<ROUT>) {
    let lanes: [L; OIN] = std::array::from_fn(|i| L::pack(t, &x[i]));
    for (col, v) in y.iter_mut().zip(outward(k, &lanes)) {
        v.store(col);
    }
}

/// The arrays one range of nodes steps, in the model's order: `fixed`,
/// `offsets` and `bodies` whole, the rest the range's own.
pub(in crate::sim) struct Range<'a> {
    pub(in crate::sim) fixed: &'a [super::super::kernel::Fixed],
    pub(in crate::sim) offsets: &'a [DVec3],
    pub(in crate::sim) bodies: &'a [Body],
    pub(in crate::sim) wind: &'a super::wind::WindField,
    /// First model index of the range.
    pub(in crate::sim) start: usize,
    pub(in crate::sim) state: &'a mut [super::super::kernel::Dynamic],
    pub(in crate::sim) motion: &'a mut [Motion],
    pub(in crate::sim) slots: &'a mut [Slot],
    pub(in crate::sim) accel: &'a mut [[f64; 6]],
}

impl Range<'_> {
    /// The inward kernel's inputs of range node `i`; `root` is the parent of
    /// a node whose parent lies before the range.
    fn gather_in(&self, i: usize, root: &ParentOld, x: &mut Columns<IN>, l: usize) {
        let g = self.start + i;
        let f = &self.fixed[g];
        let (d, mo) = (&self.state[i], &self.motion[i]);
        let p = if f.parent == super::super::kernel::NO_PARENT {
            ParentOld {
                p0: mo.p0,
                p1: mo.p0,
                ..ParentOld::GROUND
            }
        } else if (f.parent as usize) < self.start {
            *root
        } else {
            let j = f.parent as usize - self.start;
            let (pd, pm) = (&self.state[j], &self.motion[j]);
            ParentOld {
                world: pd.world,
                p0: pm.p0,
                p1: pd.p1,
                omega: pm.omega,
                vel: pd.vel,
            }
        };
        let body = &self.bodies[g];
        put(x, l, I_RP, &p.world.to_array());
        put(x, l, I_LOCAL, &d.local.to_array());
        put(x, l, I_B, &(d.p1 - mo.p0).to_array());
        put(x, l, I_OMEGA, &mo.omega.to_array());
        put(x, l, I_OMEGA_P, &p.omega.to_array());
        let v0 = p.vel + p.omega.cross(mo.p0 - p.p1);
        put(x, l, I_V0, &v0.to_array());
        put(x, l, I_R, &(mo.p0 - p.p0).to_array());
        put(x, l, I_WIND, &self.wind.at(body.cell, body.frac).to_array());
        put::<IN, ACC>(x, l, I_ACC, self.slots[i][..ACC].try_into().unwrap());
        put(x, l, I_BODY, &body.floats());
    }

    /// Stores range node `i`'s inward results: its solve in its own slot,
    /// its articulated inertia and bias added to its parent's slot, or to
    /// `out` when the parent lies before the range (a root's go nowhere).
    fn scatter_in(&mut self, i: usize, y: &Columns<{ ACC + SOL }>, l: usize, out: &mut [f64; ACC]) {
        let f = &self.fixed[self.start + i];
        for (s, col) in self.slots[i][..SOL].iter_mut().zip(&y[ACC..]) {
            *s = col[l];
        }
        let target: &mut [f64] = if f.parent == super::super::kernel::NO_PARENT {
            return;
        } else if (f.parent as usize) < self.start {
            out
        } else {
            &mut self.slots[f.parent as usize - self.start][..ACC]
        };
        for (t, col) in target.iter_mut().zip(&y[..ACC]) {
            *t += col[l];
        }
    }

    /// The outward kernel's inputs of range node `i` (its parent stepped).
    fn gather_out(&self, i: usize, root: &ParentNew, x: &mut Columns<OIN>, l: usize) {
        let g = self.start + i;
        let f = &self.fixed[g];
        let p = if f.parent == super::super::kernel::NO_PARENT {
            ParentNew {
                p1: self.motion[i].p0,
                ..ParentNew::GROUND
            }
        } else if (f.parent as usize) < self.start {
            *root
        } else {
            let j = f.parent as usize - self.start;
            let pd = &self.state[j];
            ParentNew {
                world: pd.world,
                p1: pd.p1,
                omega: self.motion[j].omega,
                vel: pd.vel,
                accel: self.accel[j],
            }
        };
        let body = &self.bodies[g];
        put::<OIN, SOL>(x, l, O_SOL, self.slots[i][..SOL].try_into().unwrap());
        put(x, l, O_ACCEL_P, &p.accel);
        put(x, l, O_W, &self.motion[i].w.to_array());
        put(x, l, O_LOCAL, &self.state[i].local.to_array());
        put(x, l, O_RP, &p.world.to_array());
        put(x, l, O_PP1, &p.p1.to_array());
        put(x, l, O_OMEGA_P, &p.omega.to_array());
        put(x, l, O_VEL_P, &p.vel.to_array());
        // A root's offset is its rest p0, which its p0 already is.
        let offset = if f.parent == super::super::kernel::NO_PARENT {
            DVec3::ZERO
        } else {
            self.offsets[g]
        };
        put(x, l, O_OFFSET, &offset.to_array());
        put(x, l, O_AXIS0, &f.axis0.to_array());
        put(x, l, O_LAMBDA, &[body.lambda, body.free]);
    }

    /// Stores range node `i`'s outward results and clears its slot for the
    /// next step's inward pass; false when a value is not finite or the
    /// joint turns faster than [`MAX_JOINT_SPEED`].
    fn scatter_out(&mut self, i: usize, y: &Columns<ROUT>, l: usize) -> bool {
        let v = |o: usize| DVec3::new(y[o][l], y[o + 1][l], y[o + 2][l]);
        let q = |o: usize| DQuat::from_xyzw(y[o][l], y[o + 1][l], y[o + 2][l], y[o + 3][l]);
        for (a, col) in self.accel[i].iter_mut().zip(&y[R_ACCEL..R_ACCEL + 6]) {
            *a = col[l];
        }
        self.motion[i] = Motion {
            w: v(R_W),
            omega: v(R_OMEGA),
            p0: v(R_P0),
        };
        let d = &mut self.state[i];
        d.local = q(R_LOCAL);
        d.world = q(R_WORLD);
        d.p1 = v(R_P1);
        d.vel = v(R_VEL);
        self.slots[i] = [0.0; SLOT];
        y[R_OK][l] == 1.0
    }
}

/// A joint turning faster than this, rad/s, has run away (no wind turns a
/// branch a thousand times a second): the step stops with an error.
pub(in crate::sim) const MAX_JOINT_SPEED: f64 = 1e4;

/// The inward pass over `range`, last node first; `root` is the state of
/// the parent of the range's first node when it lies before the range, and
/// `out` receives what that node hands up.
pub(in crate::sim) fn inward_range(
    k: &PhysConsts,
    range: &mut Range<'_>,
    root: &ParentOld,
    out: &mut [f64; ACC],
) {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx) = Avx::detect() {
        // SAFETY: the token proves the CPU has AVX, the feature enabled.
        return unsafe { inward_range_avx(avx, k, range, root, out) };
    }
    inward_body(None, k, range, root, out)
}

/// [`inward_body`] compiled with AVX.
///
/// # Safety
///
/// The CPU must have AVX; holding `avx` proves it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn inward_range_avx(
    avx: Avx,
    k: &PhysConsts,
    range: &mut Range<'_>,
    root: &ParentOld,
    out: &mut [f64; ACC],
) {
    inward_body(Some(avx), k, range, root, out)
}

/// How many of the nodes `i..` (at most four, or two without AVX) step
/// together: consecutive nodes none of which is another's parent.
#[inline(always)]
fn group(
    fixed: &[super::super::kernel::Fixed],
    start: usize,
    i: usize,
    n: usize,
    four: bool,
) -> usize {
    let first = start + i;
    let independent = |j: usize| {
        let p = fixed[start + j].parent;
        p == super::super::kernel::NO_PARENT || (p as usize) < first
    };
    if four && i + 3 < n && (i + 1..i + 4).all(independent) {
        4
    } else if i + 1 < n && independent(i + 1) {
        2
    } else {
        1
    }
}

#[inline(always)]
fn inward_body(
    avx: Option<Avx>,
    k: &PhysConsts,
    range: &mut Range<'_>,
    root: &ParentOld,
    out: &mut [f64; ACC],
) {
    let n = range.state.len();
    let (mut x, mut y) = ([[0.0; 4]; IN], [[0.0; 4]; ACC + SOL]);
    // Groups are formed going down from the end: nodes e-g..e, none the
    // parent of another (parents come first, so the test is on the first).
    let mut e = n;
    while e > 0 {
        let mut size = 1;
        for want in [4usize, 2] {
            if e >= want && (want == 2 || avx.is_some()) {
                let s = e - want;
                if group(range.fixed, range.start, s, n, want == 4) >= want {
                    size = want;
                    break;
                }
            }
        }
        let s = e - size;
        for l in 0..size {
            range.gather_in(s + l, root, &mut x, l);
        }
        match (size, avx) {
            #[cfg(target_arch = "x86_64")]
            (4, Some(avx)) => inward_lanes::<F4>(avx, k, &x, &mut y),
            (2, _) => inward_lanes::<F2>((), k, &x, &mut y),
            _ => inward_lanes::<f64>((), k, &x, &mut y),
        }
        // The last node first, as one node at a time would.
        for l in (0..size).rev() {
            range.scatter_in(s + l, &y, l, out);
        }
        e = s;
    }
}

/// The outward pass over `range`, first node first; `root` is the new state
/// of the parent of nodes whose parent lies before the range. Returns the
/// range index of the first node that ran away or went non-finite.
pub(in crate::sim) fn outward_range(
    k: &PhysConsts,
    range: &mut Range<'_>,
    root: &ParentNew,
) -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx) = Avx::detect() {
        // SAFETY: the token proves the CPU has AVX, the feature enabled.
        return unsafe { outward_range_avx(avx, k, range, root) };
    }
    outward_body(None, k, range, root)
}

/// [`outward_body`] compiled with AVX.
///
/// # Safety
///
/// The CPU must have AVX; holding `avx` proves it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn outward_range_avx(
    avx: Avx,
    k: &PhysConsts,
    range: &mut Range<'_>,
    root: &ParentNew,
) -> Option<usize> {
    outward_body(Some(avx), k, range, root)
}

#[inline(always)]
fn outward_body(
    avx: Option<Avx>,
    k: &PhysConsts,
    range: &mut Range<'_>,
    root: &ParentNew,
) -> Option<usize> {
    let n = range.state.len();
    let (mut x, mut y) = ([[0.0; 4]; OIN], [[0.0; 4]; ROUT]);
    let mut bad = None;
    let mut i = 0;
    while i < n {
        let size = group(range.fixed, range.start, i, n, avx.is_some());
        for l in 0..size {
            range.gather_out(i + l, root, &mut x, l);
        }
        match (size, avx) {
            #[cfg(target_arch = "x86_64")]
            (4, Some(avx)) => outward_lanes::<F4>(avx, k, &x, &mut y),
            (2, _) => outward_lanes::<F2>((), k, &x, &mut y),
            _ => outward_lanes::<f64>((), k, &x, &mut y),
        }
        for l in 0..size {
            if !range.scatter_out(i + l, &y, l) && bad.is_none() {
                bad = Some(i + l);
            }
        }
        i += size;
    }
    bad
}
