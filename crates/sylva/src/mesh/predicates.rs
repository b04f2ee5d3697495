//! Exact geometric predicates on `f64` points (so exact on the meshes' `f32`
//! positions): the sign of `orient3d` and `orient2d`. A floating-point
//! evaluation with a forward error bound answers almost every call; the rest
//! are decided by exact expansion arithmetic (sums of non-overlapping `f64`
//! components, after Shewchuk 1997), so the sign is always the true one.

use glam::DVec3;

/// `2^-53`, the unit roundoff.
const EPS: f64 = 1.1102230246251565e-16;
/// Forward error bound factor of the 3D determinant.
const O3D_BOUND: f64 = (7.0 + 56.0 * EPS) * EPS;
/// Forward error bound factor of the 2D determinant.
const O2D_BOUND: f64 = (3.0 + 16.0 * EPS) * EPS;

/// Positive when `d` lies below the plane through `a`, `b`, `c` (which are
/// counter-clockwise seen from above), negative above, zero when coplanar;
/// only the sign is meaningful. Exact for finite inputs.
pub fn orient3d(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let (ad, bd, cd) = (a - d, b - d, c - d);
    let bc = bd.y * cd.z - bd.z * cd.y;
    let ca = cd.y * ad.z - cd.z * ad.y;
    let ab = ad.y * bd.z - ad.z * bd.y;
    let det = ad.x * bc + bd.x * ca + cd.x * ab;
    let perm = ad.x.abs() * ((bd.y * cd.z).abs() + (bd.z * cd.y).abs())
        + bd.x.abs() * ((cd.y * ad.z).abs() + (cd.z * ad.y).abs())
        + cd.x.abs() * ((ad.y * bd.z).abs() + (ad.z * bd.y).abs());
    if det.abs() > O3D_BOUND * perm {
        return det;
    }
    orient3d_exact(a, b, c, d)
}

/// [`orient3d`] against one fixed triangle `a`, `b`, `c`: its plane's
/// normal and error-bound terms are computed once, so testing a point costs
/// a dot product; the exact predicate decides what the filter cannot.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plane {
    a: DVec3,
    b: DVec3,
    c: DVec3,
    normal: DVec3,
    /// Absolute values of the normal's terms (its share of the permanent).
    bound: DVec3,
}

impl Plane {
    /// The plane of `a`, `b`, `c` (in [`orient3d`]'s order).
    #[inline]
    pub(crate) fn new(a: DVec3, b: DVec3, c: DVec3) -> Self {
        let (e, f) = (b - a, c - a);
        let normal = e.cross(f);
        let bound = DVec3::new(
            (e.y * f.z).abs() + (e.z * f.y).abs(),
            (e.z * f.x).abs() + (e.x * f.z).abs(),
            (e.x * f.y).abs() + (e.y * f.x).abs(),
        );
        Plane {
            a,
            b,
            c,
            normal,
            bound,
        }
    }

    /// The sign of `orient3d(a, b, c, d)`: `(a - d) . ((b - a) x (c - a))`
    /// with the same operations, so the same error bound, as [`orient3d`].
    #[inline]
    pub(crate) fn orient(&self, d: DVec3) -> f64 {
        let w = self.a - d;
        let det = w.dot(self.normal);
        if det.abs() > O3D_BOUND * w.abs().dot(self.bound) {
            return det;
        }
        self.exact(d)
    }

    #[cold]
    #[inline(never)]
    fn exact(&self, d: DVec3) -> f64 {
        orient3d(self.a, self.b, self.c, d)
    }

    /// The plane's unit normal (towards the points [`Plane::orient`] calls
    /// above) and its offset `n . a`, in floating point; None when the
    /// three points are (nearly) collinear.
    #[inline]
    pub(crate) fn unit(&self) -> Option<(DVec3, f64)> {
        let len = self.normal.length();
        let floor = 1e-12 * self.bound.element_sum().max(f64::MIN_POSITIVE);
        if len.is_nan() || len <= floor {
            return None;
        }
        let n = self.normal / len;
        Some((n, n.dot(self.a)))
    }
}

/// Positive when `a`, `b`, `c` turn counter-clockwise, negative clockwise,
/// zero when collinear; only the sign is meaningful. Exact for finite inputs.
pub fn orient2d(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let l = (a[0] - c[0]) * (b[1] - c[1]);
    let r = (a[1] - c[1]) * (b[0] - c[0]);
    let det = l - r;
    if det.abs() > O2D_BOUND * (l.abs() + r.abs()) {
        return det;
    }
    let d = |p: f64, q: f64| Expansion::diff(p, q);
    let l = d(a[0], c[0]).mul(&d(b[1], c[1]));
    let r = d(a[1], c[1]).mul(&d(b[0], c[0]));
    l.sub(&r).sign()
}

#[cold]
fn orient3d_exact(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let d3 = |p: DVec3| {
        [
            Expansion::diff(p.x, d.x),
            Expansion::diff(p.y, d.y),
            Expansion::diff(p.z, d.z),
        ]
    };
    let (ad, bd, cd) = (d3(a), d3(b), d3(c));
    let minor = |p: &[Expansion; 3], q: &[Expansion; 3]| p[1].mul(&q[2]).sub(&p[2].mul(&q[1]));
    let bc = minor(&bd, &cd);
    let ca = minor(&cd, &ad);
    let ab = minor(&ad, &bd);
    ad[0]
        .mul(&bc)
        .add(&bd[0].mul(&ca))
        .add(&cd[0].mul(&ab))
        .sign()
}

/// An exact sum of `f64` components, smallest magnitude first.
#[derive(Clone, Debug)]
struct Expansion(Vec<f64>);

#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    let bv = x - a;
    let av = x - bv;
    (x, (a - av) + (b - bv))
}

/// Dekker's split of `a` into two halves of 26 bits.
#[inline]
fn split(a: f64) -> (f64, f64) {
    const SPLITTER: f64 = 134217729.0; // 2^27 + 1
    let c = SPLITTER * a;
    let hi = c - (c - a);
    (hi, a - hi)
}

#[inline]
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let x = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    let err = x - ah * bh - al * bh - ah * bl;
    (x, al * bl - err)
}

impl Expansion {
    /// `a - b`, exactly.
    fn diff(a: f64, b: f64) -> Self {
        let (x, y) = two_sum(a, -b);
        Expansion(vec![y, x])
    }

    /// Adds one component (Shewchuk's Grow-Expansion).
    fn grow(&mut self, b: f64) {
        let mut q = b;
        for h in self.0.iter_mut() {
            let (s, e) = two_sum(q, *h);
            *h = e;
            q = s;
        }
        self.0.push(q);
    }

    fn add(&self, o: &Expansion) -> Expansion {
        let mut r = self.clone();
        for &c in &o.0 {
            r.grow(c);
        }
        r.compress()
    }

    fn sub(&self, o: &Expansion) -> Expansion {
        let mut r = self.clone();
        for &c in &o.0 {
            r.grow(-c);
        }
        r.compress()
    }

    /// The expansion times one `f64` (Scale-Expansion).
    fn scale(&self, b: f64) -> Expansion {
        let mut out = Expansion(Vec::with_capacity(2 * self.0.len()));
        for &c in &self.0 {
            let (hi, lo) = two_product(c, b);
            out.grow(lo);
            out.grow(hi);
        }
        out
    }

    fn mul(&self, o: &Expansion) -> Expansion {
        let mut r = Expansion(Vec::new());
        for &c in &o.0 {
            r = r.add(&self.scale(c));
        }
        r
    }

    /// Drops zero components (the sum is unchanged).
    fn compress(mut self) -> Expansion {
        self.0.retain(|&c| c != 0.0);
        self
    }

    /// The sign of the sum: that of its largest non-zero component.
    fn sign(&self) -> f64 {
        self.0
            .iter()
            .rev()
            .find(|&&c| c != 0.0)
            .map_or(0.0, |&c| c.signum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signs_follow_the_convention() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        assert!(orient3d(a, b, c, DVec3::NEG_Z) > 0.0);
        assert!(orient3d(a, b, c, DVec3::Z) < 0.0);
        assert_eq!(orient3d(a, b, c, DVec3::new(3.0, 7.0, 0.0)), 0.0);
        assert!(orient2d([0.0, 0.0], [1.0, 0.0], [0.0, 1.0]) > 0.0);
        assert_eq!(orient2d([0.0, 0.0], [1.0, 1.0], [3.0, 3.0]), 0.0);
    }

    #[test]
    fn near_degenerate_cases_are_exact() {
        // Points on a line x = y with tiny offsets: floating-point evaluation
        // of these determinants rounds to the wrong sign or to zero.
        let p = |x: f64, y: f64| [x, y];
        let a = p(0.5, 0.5);
        let b = p(12.0, 12.0);
        let c = p(24.0, 24.0);
        assert_eq!(orient2d(a, b, c), 0.0);
        let tiny = f64::EPSILON * 0.5;
        let d = p(0.5 + tiny, 0.5);
        assert!(orient2d(d, b, c) < 0.0);
        assert!(orient2d(p(0.5, 0.5 + tiny), b, c) > 0.0);
        // A point lifted by one ulp above a plane far from the origin.
        let (a, b, c) = (
            DVec3::new(1e8, 1e8, 1.0),
            DVec3::new(1e8 + 1.0, 1e8, 1.0),
            DVec3::new(1e8, 1e8 + 1.0, 1.0),
        );
        let on = DVec3::new(1e8 + 0.5, 1e8 + 0.25, 1.0);
        assert_eq!(orient3d(a, b, c, on), 0.0);
        let above = DVec3::new(1e8 + 0.5, 1e8 + 0.25, 1.0 + f64::EPSILON);
        assert!(orient3d(a, b, c, above) < 0.0);
        let below = DVec3::new(1e8 + 0.5, 1e8 + 0.25, 1.0 - f64::EPSILON / 2.0);
        assert!(orient3d(a, b, c, below) > 0.0);
    }

    #[test]
    fn a_fixed_plane_agrees_with_orient3d() {
        let mut s = 777u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for k in 0..2000 {
            let v: Vec<DVec3> = (0..3).map(|_| DVec3::new(r(), r(), r())).collect();
            let plane = Plane::new(v[0], v[1], v[2]);
            // Random points, and points on the plane or within an ulp of it.
            let d = if k % 2 == 0 {
                DVec3::new(r(), r(), r())
            } else {
                let (x, y) = (r(), r());
                let p = v[0] + (v[1] - v[0]) * x + (v[2] - v[0]) * y;
                p + DVec3::splat(f64::EPSILON * r())
            };
            assert_eq!(
                plane.orient(d).signum(),
                orient3d(v[0], v[1], v[2], d).signum(),
                "{v:?} {d:?}"
            );
        }
    }

    #[test]
    fn exact_path_agrees_with_the_filter_on_clear_cases() {
        let mut s = 12345u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..1000 {
            let v: Vec<DVec3> = (0..4).map(|_| DVec3::new(r(), r(), r())).collect();
            let f = orient3d(v[0], v[1], v[2], v[3]).signum();
            assert_eq!(f, orient3d_exact(v[0], v[1], v[2], v[3]));
        }
    }
}
