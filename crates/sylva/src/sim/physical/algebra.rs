//! The 3x3 algebra of the articulated-body passes over lanes: symmetric
//! matrices ([`S3`]), general ones by columns ([`M3`]), and the few products
//! the passes need, each written once for `f64`, SSE2's and AVX's lanes (the
//! same IEEE operations in the same order, so every lane type agrees bit for
//! bit).

use super::super::lanes::{Lane, M3, Q4, V3};

/// A symmetric 3x3 matrix `(xx, yy, zz, xy, xz, yz)`.
#[derive(Clone, Copy)]
pub(in crate::sim) struct S3<L>(
    pub(in crate::sim) L,
    pub(in crate::sim) L,
    pub(in crate::sim) L,
    pub(in crate::sim) L,
    pub(in crate::sim) L,
    pub(in crate::sim) L,
);

impl<L: Lane> S3<L> {
    /// `s * I + t * d d^T`.
    #[inline(always)]
    pub(in crate::sim) fn iso_plus_outer(s: L, t: L, d: V3<L>) -> Self {
        let (tx, ty) = (t * d.0, t * d.1);
        S3(
            s + tx * d.0,
            s + ty * d.1,
            s + t * d.2 * d.2,
            tx * d.1,
            tx * d.2,
            ty * d.2,
        )
    }
    /// `self * v`.
    #[inline(always)]
    pub(in crate::sim) fn mul(self, v: V3<L>) -> V3<L> {
        V3(
            self.0 * v.0 + self.3 * v.1 + self.4 * v.2,
            self.3 * v.0 + self.1 * v.1 + self.5 * v.2,
            self.4 * v.0 + self.5 * v.1 + self.2 * v.2,
        )
    }
    /// `self + o`.
    #[inline(always)]
    pub(in crate::sim) fn add(self, o: Self) -> Self {
        S3(
            self.0 + o.0,
            self.1 + o.1,
            self.2 + o.2,
            self.3 + o.3,
            self.4 + o.4,
            self.5 + o.5,
        )
    }
    /// `self - o`.
    #[inline(always)]
    pub(in crate::sim) fn sub(self, o: Self) -> Self {
        S3(
            self.0 - o.0,
            self.1 - o.1,
            self.2 - o.2,
            self.3 - o.3,
            self.4 - o.4,
            self.5 - o.5,
        )
    }
    /// `self * s`.
    #[inline(always)]
    pub(in crate::sim) fn scale(self, s: L) -> Self {
        S3(
            self.0 * s,
            self.1 * s,
            self.2 * s,
            self.3 * s,
            self.4 * s,
            self.5 * s,
        )
    }
    /// `self + l * I`.
    #[inline(always)]
    pub(in crate::sim) fn add_diagonal(self, l: L) -> Self {
        S3(self.0 + l, self.1 + l, self.2 + l, self.3, self.4, self.5)
    }
    /// The inverse, by cofactors (the caller keeps the matrix positive definite).
    #[inline(always)]
    pub(in crate::sim) fn inverse(self) -> Self {
        let S3(xx, yy, zz, xy, xz, yz) = self;
        let cxx = yy * zz - yz * yz;
        let cxy = xz * yz - xy * zz;
        let cxz = xy * yz - xz * yy;
        let det = xx * cxx + xy * cxy + xz * cxz;
        let inv = xx.splat(1.0) / det;
        S3(
            cxx * inv,
            (xx * zz - xz * xz) * inv,
            (xx * yy - xy * xy) * inv,
            cxy * inv,
            cxz * inv,
            (xy * xz - xx * yz) * inv,
        )
    }
    /// Column `0`, `1` or `2`.
    #[inline(always)]
    pub(in crate::sim) fn columns(self) -> [V3<L>; 3] {
        [
            V3(self.0, self.3, self.4),
            V3(self.3, self.1, self.5),
            V3(self.4, self.5, self.2),
        ]
    }
}

/// `[a]x`, the cross-product matrix of `a` (`[a]x v = a x v`), by columns.
#[inline(always)]
pub(in crate::sim) fn skew<L: Lane>(a: V3<L>) -> M3<L> {
    let z = a.0.splat(0.0);
    M3(
        V3(z, a.2, z - a.1),
        V3(z - a.2, z, a.0),
        V3(a.1, z - a.0, z),
    )
}

/// `w * h` for symmetric `w` and general `h` (by columns).
#[inline(always)]
pub(in crate::sim) fn sym_times<L: Lane>(w: S3<L>, h: M3<L>) -> M3<L> {
    M3(w.mul(h.0), w.mul(h.1), w.mul(h.2))
}

/// `h^T g`, known to be symmetric (`h^T w h` with `w` symmetric).
#[inline(always)]
pub(in crate::sim) fn transpose_times_sym<L: Lane>(h: M3<L>, g: M3<L>) -> S3<L> {
    S3(
        h.0.dot(g.0),
        h.1.dot(g.1),
        h.2.dot(g.2),
        h.0.dot(g.1),
        h.0.dot(g.2),
        h.1.dot(g.2),
    )
}

/// `h * s`.
#[inline(always)]
pub(in crate::sim) fn scale_m3<L: Lane>(h: M3<L>, s: L) -> M3<L> {
    M3(h.0.scale(s), h.1.scale(s), h.2.scale(s))
}

/// `a + b`.
#[inline(always)]
pub(in crate::sim) fn add_m3<L: Lane>(a: M3<L>, b: M3<L>) -> M3<L> {
    M3(a.0.add(b.0), a.1.add(b.1), a.2.add(b.2))
}

/// `h [r]x`, by columns: column `j` is `h (r x e_j)`.
#[inline(always)]
pub(in crate::sim) fn times_skew<L: Lane>(h: M3<L>, r: V3<L>) -> M3<L> {
    M3(
        h.1.scale(r.2).sub(h.2.scale(r.1)),
        h.2.scale(r.0).sub(h.0.scale(r.2)),
        h.0.scale(r.1).sub(h.1.scale(r.0)),
    )
}

/// `a` where `m` holds, else `b`, per lane.
#[inline(always)]
pub(in crate::sim) fn select_s3<L: Lane>(m: L::M, a: S3<L>, b: S3<L>) -> S3<L> {
    S3(
        L::select(m, a.0, b.0),
        L::select(m, a.1, b.1),
        L::select(m, a.2, b.2),
        L::select(m, a.3, b.3),
        L::select(m, a.4, b.4),
        L::select(m, a.5, b.5),
    )
}

/// `a` where `m` holds, else `b`, per lane.
#[inline(always)]
pub(in crate::sim) fn select_m3<L: Lane>(m: L::M, a: M3<L>, b: M3<L>) -> M3<L> {
    M3(
        V3::select(m, a.0, b.0),
        V3::select(m, a.1, b.1),
        V3::select(m, a.2, b.2),
    )
}

/// `p + p^T` of a general `p`, symmetric.
#[inline(always)]
pub(in crate::sim) fn sym_part2<L: Lane>(p: M3<L>) -> S3<L> {
    S3(
        p.0 .0 + p.0 .0,
        p.1 .1 + p.1 .1,
        p.2 .2 + p.2 .2,
        p.1 .0 + p.0 .1,
        p.2 .0 + p.0 .2,
        p.2 .1 + p.1 .2,
    )
}

/// `[r]x m [r]x` for symmetric `m`, which is symmetric.
#[inline(always)]
pub(in crate::sim) fn skew_sym_skew<L: Lane>(r: V3<L>, m: S3<L>) -> S3<L> {
    let [c0, c1, c2] = m.columns();
    // n = m [r]x by columns, then [r]x n column by column.
    let n = times_skew(M3(c0, c1, c2), r);
    let (a, b, c) = (r.cross(n.0), r.cross(n.1), r.cross(n.2));
    S3(a.0, b.1, c.2, b.0, c.0, c.1)
}

/// `q^-1 v` for a unit quaternion `q`.
#[inline(always)]
pub(in crate::sim) fn rotate_back<L: Lane>(q: Q4<L>, v: V3<L>) -> V3<L> {
    let z = q.0.splat(0.0);
    Q4(z - q.0, z - q.1, z - q.2, q.3).rotate(v)
}

/// The rotation vector of the unit quaternion `q` (angle times axis, the
/// shorter way round), through [`super::super::kernel::angle_of`]'s series.
#[inline(always)]
pub(in crate::sim) fn log<L: Lane>(q: Q4<L>) -> V3<L> {
    let k = |x: f64| q.3.splat(x);
    // The same rotation with w >= 0.
    let flip = k(0.0).gt(q.3);
    let sign = L::select(flip, k(-1.0), k(1.0));
    let v = V3(q.0 * sign, q.1 * sign, q.2 * sign);
    let w = q.3 * sign;
    let n2 = v.dot(v);
    let n = n2.sqrt();
    let big = n.gt(k(1e-9));
    let angle = super::super::kernel::angle_of_lanes(n, w);
    // angle / n tends to 1 / w as n -> 0 (w -> 1).
    let factor = L::select(big, k(2.0) * angle / L::select(big, n, k(1.0)), k(2.0) / w);
    v.scale(factor)
}

/// The unit quaternion turning by the rotation vector `t` (to about 2e-9 up
/// to 2 radians, the series' first term left out; beyond, still a unit rotation about `t`, its angle less
/// exact): the half angle's sine and cosine by their series, normalised.
#[inline(always)]
pub(in crate::sim) fn exp<L: Lane>(t: V3<L>) -> Q4<L> {
    let k = |x: f64| t.0.splat(x);
    let x = t.dot(t) * k(0.25); // (angle / 2)^2
    let x2 = x * x;
    // sin(a/2) / a and cos(a/2), to the x^4 term.
    let x4 = x2 * x2;
    let s = k(0.5)
        * ((k(1.0) - x * k(1.0 / 6.0))
            + x2 * (k(1.0 / 120.0) - x * k(1.0 / 5040.0))
            + x4 * (k(1.0 / 362_880.0) - x * k(1.0 / 39_916_800.0)));
    let c = (k(1.0) - x * k(0.5))
        + x2 * (k(1.0 / 24.0) - x * k(1.0 / 720.0))
        + x4 * (k(1.0 / 40_320.0) - x * k(1.0 / 3_628_800.0));
    let q = Q4(t.0 * s, t.1 * s, t.2 * s, c);
    let n2 = q.0 * q.0 + q.1 * q.1 + q.2 * q.2 + q.3 * q.3;
    let inv = k(1.0) / n2.sqrt();
    Q4(q.0 * inv, q.1 * inv, q.2 * inv, q.3 * inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DMat3, DQuat, DVec3};

    fn v(a: DVec3) -> V3<f64> {
        V3(a.x, a.y, a.z)
    }
    fn dv(a: V3<f64>) -> DVec3 {
        DVec3::new(a.0, a.1, a.2)
    }
    fn dm(m: M3<f64>) -> DMat3 {
        DMat3::from_cols(dv(m.0), dv(m.1), dv(m.2))
    }
    fn ds(s: S3<f64>) -> DMat3 {
        let [a, b, c] = s.columns();
        DMat3::from_cols(dv(a), dv(b), dv(c))
    }
    fn close(a: DMat3, b: DMat3) -> bool {
        (a - b).to_cols_array().iter().all(|x| x.abs() < 1e-9)
    }

    #[test]
    fn products_agree_with_glam() {
        let mut rng = crate::rng::Pcg32::seeded(5);
        let mut r = move || rng.next_f32() as f64 * 2.0 - 1.0;
        for _ in 0..200 {
            let (a, d) = (DVec3::new(r(), r(), r()), DVec3::new(r(), r(), r()));
            let s = S3::iso_plus_outer(2.0 + r(), r(), v(d.normalize()));
            let h = M3(v(a), v(d), v(DVec3::new(r(), r(), r())));
            let (sm, hm) = (ds(s), dm(h));
            assert!((dv(s.mul(v(a))) - sm * a).length() < 1e-12);
            assert!(close(ds(s.inverse()), sm.inverse()));
            assert!(close(
                dm(skew(v(a))),
                DMat3::from_cols(a.cross(DVec3::X), a.cross(DVec3::Y), a.cross(DVec3::Z))
            ));
            assert!(close(dm(sym_times(s, h)), sm * hm));
            assert!(close(
                ds(transpose_times_sym(h, sym_times(s, h))),
                hm.transpose() * sm * hm
            ));
            let sk = dm(skew(v(d)));
            assert!(close(dm(times_skew(h, v(d))), hm * sk));
            assert!(close(ds(sym_part2(h)), hm + hm.transpose()));
            assert!(close(ds(skew_sym_skew(v(d), s)), sk * sm * sk));
            let q = DQuat::from_xyzw(r(), r(), r(), r() + 2.0).normalize();
            let back = rotate_back(Q4(q.x, q.y, q.z, q.w), v(a));
            assert!((dv(back) - q.inverse() * a).length() < 1e-12);
        }
    }

    #[test]
    fn log_and_exp_invert_each_other_and_match_glam() {
        for (axis, angle) in [
            (DVec3::X, 0.0),
            (DVec3::Y, 1e-12),
            (DVec3::new(1.0, 2.0, -0.5).normalize(), 0.3),
            (DVec3::Z, 2.0),
            (DVec3::new(-1.0, 0.2, 0.1).normalize(), 3.1),
        ] {
            let t = axis * angle;
            let q = exp(v(t));
            let g = DQuat::from_scaled_axis(t);
            let tolerance = if angle <= 2.0 { 3e-9 } else { 1e-6 };
            assert!(
                (DQuat::from_xyzw(q.0, q.1, q.2, q.3) - g).length() < tolerance,
                "{t}"
            );
            assert!((dv(log(Q4(g.x, g.y, g.z, g.w))) - t).length() < 1e-9, "{t}");
            // The other hemisphere: the same rotation.
            assert!(
                (dv(log(Q4(-g.x, -g.y, -g.z, -g.w))) - t).length() < 1e-9,
                "{t}"
            );
        }
    }
}
