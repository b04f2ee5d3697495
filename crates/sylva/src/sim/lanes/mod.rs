//! Arithmetic over lanes, which the step's kernel is written over: the
//! [`Lane`] trait and its one-node `f64` form, two nodes per SSE2 register
//! ([`F2`]), four per AVX register ([`F4`], only behind an [`Avx`] token),
//! and 3-vectors, quaternions and rotation matrices of lanes.
//!
//! Every lane type does the same IEEE operations lane by lane, in the order
//! written, with no fused multiply-add, so a node's results are bit for bit
//! the same whichever type steps it.

#[cfg(target_arch = "x86_64")]
mod avx;
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
mod pair;
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
mod sse2;

#[cfg(target_arch = "x86_64")]
pub(super) use avx::{Avx, F4};
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
pub(super) use pair::F2;
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
pub(super) use sse2::F2;

/// Proof that the CPU runs AVX; off x86_64 there is none, so no value exists.
#[cfg(not(target_arch = "x86_64"))]
#[derive(Clone, Copy)]
pub(super) enum Avx {}

/// Arithmetic on one node (`f64`), two ([`F2`]) or four ([`F4`]) at once.
pub(super) trait Lane:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    /// A per-lane condition.
    type M: Copy;
    /// `x` in every lane, of `self`'s type (`self` only witnesses the type:
    /// an [`F4`] carries the proof that the CPU has AVX).
    fn splat(self, x: f64) -> Self;
    /// Square root per lane.
    fn sqrt(self) -> Self;
    /// Absolute value per lane.
    fn abs(self) -> Self;
    /// `self > o` per lane (false with NaN).
    fn gt(self, o: Self) -> Self::M;
    /// `a` where `m` holds, else `b`, per lane.
    fn select(m: Self::M, a: Self, b: Self) -> Self;
    /// Both conditions, per lane.
    fn and(a: Self::M, b: Self::M) -> Self::M;
    /// Either condition, per lane.
    fn or(a: Self::M, b: Self::M) -> Self::M;
    /// The opposite condition, per lane.
    fn not(a: Self::M) -> Self::M;
}

impl Lane for f64 {
    type M = bool;
    #[inline(always)]
    fn splat(self, x: f64) -> Self {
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

/// A 3-vector of lanes.
#[derive(Clone, Copy)]
pub(super) struct V3<L>(pub(super) L, pub(super) L, pub(super) L);

impl<L: Lane> V3<L> {
    /// `self + o`.
    #[inline(always)]
    pub(super) fn add(self, o: Self) -> Self {
        V3(self.0 + o.0, self.1 + o.1, self.2 + o.2)
    }
    /// `self - o`.
    #[inline(always)]
    pub(super) fn sub(self, o: Self) -> Self {
        V3(self.0 - o.0, self.1 - o.1, self.2 - o.2)
    }
    /// `self * s`.
    #[inline(always)]
    pub(super) fn scale(self, s: L) -> Self {
        V3(self.0 * s, self.1 * s, self.2 * s)
    }
    /// The dot product.
    #[inline(always)]
    pub(super) fn dot(self, o: Self) -> L {
        (self.0 * o.0) + (self.1 * o.1) + (self.2 * o.2)
    }
    /// The cross product `self x o`.
    #[inline(always)]
    pub(super) fn cross(self, o: Self) -> Self {
        V3(
            self.1 * o.2 - o.1 * self.2,
            self.2 * o.0 - o.2 * self.0,
            self.0 * o.1 - o.0 * self.1,
        )
    }
    /// `a` where `m` holds, else `b`, per lane.
    #[inline(always)]
    pub(super) fn select(m: L::M, a: Self, b: Self) -> Self {
        V3(
            L::select(m, a.0, b.0),
            L::select(m, a.1, b.1),
            L::select(m, a.2, b.2),
        )
    }
}

/// A quaternion of lanes `(x, y, z, w)`.
#[derive(Clone, Copy)]
pub(super) struct Q4<L>(pub(super) L, pub(super) L, pub(super) L, pub(super) L);

impl<L: Lane> Q4<L> {
    /// The Hamilton product `self * r` (glam's order of operations).
    #[inline(always)]
    pub(super) fn mul(self, r: Self) -> Self {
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
    pub(super) fn rotate(self, v: V3<L>) -> V3<L> {
        let b = V3(self.0, self.1, self.2);
        let w = self.3;
        let b2 = b.dot(b);
        let two = w.splat(2.0);
        v.scale(w * w - b2)
            .add(b.scale(v.dot(b) * two))
            .add(b.cross(v).scale(w * two))
    }
}

/// A rotation matrix of lanes, by columns.
#[derive(Clone, Copy)]
pub(super) struct M3<L>(pub(super) V3<L>, pub(super) V3<L>, pub(super) V3<L>);

impl<L: Lane> M3<L> {
    /// glam's `DMat3::from_quat`.
    #[inline(always)]
    pub(super) fn from_quat(q: Q4<L>) -> Self {
        let (x, y, z, w) = (q.0, q.1, q.2, q.3);
        let (x2, y2, z2) = (x + x, y + y, z + z);
        let (xx, xy, xz) = (x * x2, x * y2, x * z2);
        let (yy, yz, zz) = (y * y2, y * z2, z * z2);
        let (wx, wy, wz) = (w * x2, w * y2, w * z2);
        let one = w.splat(1.0);
        M3(
            V3(one - (yy + zz), xy + wz, xz - wy),
            V3(xy - wz, one - (xx + zz), yz + wx),
            V3(xz + wy, yz - wx, one - (xx + yy)),
        )
    }
    /// `self * v`.
    #[inline(always)]
    pub(super) fn mul(self, v: V3<L>) -> V3<L> {
        self.0
            .scale(v.0)
            .add(self.1.scale(v.1))
            .add(self.2.scale(v.2))
    }
    /// `transpose(self) * v` (the inverse rotation).
    #[inline(always)]
    pub(super) fn mul_transpose(self, v: V3<L>) -> V3<L> {
        V3(self.0.dot(v), self.1.dot(v), self.2.dot(v))
    }
}
