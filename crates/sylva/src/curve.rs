//! Curves for the continuous model ([`crate::mesh::hermite`]): cubic Hermite
//! segments evaluated through their Bezier form with de Casteljau, and
//! rotation-minimising frames by double reflection (Wang, Jüttler, Zheng and
//! Liu 2008, "Computation of rotation minimizing frames").
//!
//! Skeleton branch -> Hermite curve (`h0 = p0`, `h1 = p1`, `v0`, `v1`) ->
//! samples (point, unit tangent) -> frames -> rings of the tube mesh.

use glam::Vec3;

/// Squared lengths below this are treated as zero (a vanishing derivative or step).
const TINY2: f32 = 1e-24;

/// The Bezier control points of the Hermite segment `(h0, h1, v0, v1)`:
/// `h0`, `h0 + v0 / 3`, `h1 - v1 / 3`, `h1`.
#[inline]
pub fn hermite_to_bezier(h0: Vec3, h1: Vec3, v0: Vec3, v1: Vec3) -> [Vec3; 4] {
    [h0, h0 + v0 / 3.0, h1 - v1 / 3.0, h1]
}

/// Point and unit tangent of a cubic Bezier curve at `t` by de Casteljau; the
/// tangent is the direction of the last level's two points.
///
/// Where the derivative vanishes (a cusp or coinciding control points) the
/// tangent falls back to the next non-zero difference of the control polygon,
/// then to the chord, then to +Y: it is always a finite unit vector.
#[inline]
pub fn bezier(b: &[Vec3; 4], t: f32) -> (Vec3, Vec3) {
    let a0 = b[0].lerp(b[1], t);
    let a1 = b[1].lerp(b[2], t);
    let a2 = b[2].lerp(b[3], t);
    let c0 = a0.lerp(a1, t);
    let c1 = a1.lerp(a2, t);
    let p = c0.lerp(c1, t);
    let d = c1 - c0;
    let tangent = if d.length_squared() > TINY2 {
        d
    } else {
        fallback_direction(b)
    };
    (p, tangent.normalize())
}

/// A non-zero direction of the control polygon, else +Y.
#[cold]
fn fallback_direction(b: &[Vec3; 4]) -> Vec3 {
    for d in [b[2] - b[1], b[3] - b[0], b[1] - b[0], b[3] - b[2]] {
        if d.length_squared() > TINY2 {
            return d;
        }
    }
    Vec3::Y
}

/// Point and unit tangent at `t` in [0, 1] of the cubic Hermite curve from
/// `h0` (tangent `v0`) to `h1` (tangent `v1`).
#[inline]
pub fn hermite(h0: Vec3, h1: Vec3, v0: Vec3, v1: Vec3, t: f32) -> (Vec3, Vec3) {
    bezier(&hermite_to_bezier(h0, h1, v0, v1), t)
}

/// A unit vector perpendicular to the unit vector `t`, chosen continuously
/// from the world axis least aligned with it.
pub fn any_perpendicular(t: Vec3) -> Vec3 {
    let a = t.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vec3::X
    } else if a.z <= a.y {
        Vec3::Z
    } else {
        Vec3::Y
    };
    (axis - t * t.dot(axis)).normalize()
}

/// One step of the double-reflection method: the frame's reference vector `r0`
/// at point `x0` with unit tangent `t0`, carried to `x1` with unit tangent
/// `t1`. The result is re-orthonormalised against `t1` (it is a unit vector
/// perpendicular to `t1`). No cross product is divided by: a zero step skips
/// its reflection.
#[inline]
pub fn rmf_step(x0: Vec3, t0: Vec3, r0: Vec3, x1: Vec3, t1: Vec3) -> Vec3 {
    let v1 = x1 - x0;
    let c1 = v1.length_squared();
    let (r_l, t_l) = if c1 > TINY2 {
        let k = 2.0 / c1;
        (r0 - v1 * (k * v1.dot(r0)), t0 - v1 * (k * v1.dot(t0)))
    } else {
        (r0, t0)
    };
    let v2 = t1 - t_l;
    let c2 = v2.length_squared();
    let r1 = if c2 > TINY2 {
        r_l - v2 * ((2.0 / c2) * v2.dot(r_l))
    } else {
        r_l
    };
    orthonormal_to(r1, t1)
}

/// `r` made a unit vector perpendicular to the unit vector `t` (Gram-Schmidt),
/// or any perpendicular if `r` is (nearly) parallel to `t`.
#[inline]
pub fn orthonormal_to(r: Vec3, t: Vec3) -> Vec3 {
    let q = r - t * t.dot(r);
    let l2 = q.length_squared();
    if l2 > 1e-12 {
        q * l2.sqrt().recip()
    } else {
        any_perpendicular(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn basis(h0: Vec3, h1: Vec3, v0: Vec3, v1: Vec3, t: f32) -> (Vec3, Vec3) {
        let (t2, t3) = (t * t, t * t * t);
        let p = h0 * (2.0 * t3 - 3.0 * t2 + 1.0)
            + v0 * (t3 - 2.0 * t2 + t)
            + h1 * (-2.0 * t3 + 3.0 * t2)
            + v1 * (t3 - t2);
        let d = h0 * (6.0 * t2 - 6.0 * t)
            + v0 * (3.0 * t2 - 4.0 * t + 1.0)
            + h1 * (-6.0 * t2 + 6.0 * t)
            + v1 * (3.0 * t2 - 2.0 * t);
        (p, d)
    }

    const H0: Vec3 = Vec3::new(0.1, -0.2, 0.3);
    const H1: Vec3 = Vec3::new(1.0, 2.0, -0.5);
    const V0: Vec3 = Vec3::new(0.0, 3.0, 1.0);
    const V1: Vec3 = Vec3::new(2.0, 0.5, -1.0);

    #[test]
    fn end_points_and_end_tangents() {
        let (p, t) = hermite(H0, H1, V0, V1, 0.0);
        assert!((p - H0).length() < 1e-6);
        assert!(t.cross(V0.normalize()).length() < 1e-6 && t.dot(V0) > 0.0);
        let (p, t) = hermite(H0, H1, V0, V1, 1.0);
        assert!((p - H1).length() < 1e-6);
        assert!(t.cross(V1.normalize()).length() < 1e-6 && t.dot(V1) > 0.0);
    }

    #[test]
    fn agrees_with_the_hermite_basis() {
        for i in 0..=200 {
            let t = i as f32 / 200.0;
            let (p, tan) = hermite(H0, H1, V0, V1, t);
            let (q, d) = basis(H0, H1, V0, V1, t);
            assert!((p - q).length() < 1e-5, "t {t}: {p} vs {q}");
            assert!((tan - d.normalize()).length() < 1e-5, "t {t}: {tan} vs {d}");
            assert!((tan.length() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn zero_tangents_never_give_nan() {
        let z = Vec3::ZERO;
        for (h0, h1, v0, v1) in [
            (H0, H1, z, z),
            (H0, H0, z, z),
            (H0, H1, z, V1),
            (H0, H1, V0, z),
            (z, Vec3::Y, Vec3::Y * 3.0, -Vec3::Y * 3.0),
        ] {
            for i in 0..=16 {
                let (p, t) = hermite(h0, h1, v0, v1, i as f32 / 16.0);
                assert!(p.is_finite() && t.is_finite(), "{h0} {h1} {v0} {v1}");
                assert!((t.length() - 1.0).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn rmf_keeps_a_frame_on_a_straight_line_and_a_plane_curve() {
        // Straight line: the frame does not turn.
        let r = rmf_step(Vec3::ZERO, Vec3::Y, Vec3::X, Vec3::Y, Vec3::Y);
        assert!((r - Vec3::X).length() < 1e-6);
        // A plane curve in the xy-plane: the binormal direction z is kept.
        let b = hermite_to_bezier(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y, Vec3::X);
        let (mut x, mut t) = bezier(&b, 0.0);
        let mut r = Vec3::Z;
        for i in 1..=32 {
            let (x1, t1) = bezier(&b, i as f32 / 32.0);
            r = rmf_step(x, t, r, x1, t1);
            (x, t) = (x1, t1);
            assert!((r - Vec3::Z).length() < 1e-5, "{r}");
        }
    }

    #[test]
    fn rmf_is_fourth_order_on_a_helix() {
        // Along a helix the rotation-minimising frame turns about the tangent
        // at a known rate; compare the frame after a full turn with the
        // analytic one, for two step counts: the error must fall ~16x.
        let (a, c) = (1.0f64, 0.5f64);
        let point = |s: f64| glam::DVec3::new(a * s.cos(), c * s, a * s.sin());
        let tangent = |s: f64| glam::DVec3::new(-a * s.sin(), c, a * s.cos()).normalize();
        let err = |n: usize| -> f64 {
            let s_end = std::f64::consts::TAU;
            // Start from the principal normal at s = 0: -(cos 0, 0, sin 0).
            let mut rf = Vec3::new(-1.0, 0.0, 0.0);
            for i in 0..n {
                let (s0, s1) = (
                    s_end * i as f64 / n as f64,
                    s_end * (i + 1) as f64 / n as f64,
                );
                rf = rmf_step(
                    point(s0).as_vec3(),
                    tangent(s0).as_vec3(),
                    rf,
                    point(s1).as_vec3(),
                    tangent(s1).as_vec3(),
                );
            }
            // Analytic RMF: the principal normal rotated by -tau * arclength,
            // torsion tau = c / (a^2 + c^2), arclength = sqrt(a^2 + c^2) * s.
            let tau = c / (a * a + c * c);
            let arc = (a * a + c * c).sqrt() * s_end;
            let phi = tau * arc;
            let n_end = -glam::DVec3::new(s_end.cos(), 0.0, s_end.sin());
            let b_end = tangent(s_end).cross(n_end);
            let want = n_end * phi.cos() + b_end * phi.sin();
            let want2 = n_end * phi.cos() - b_end * phi.sin();
            let got = rf.as_dvec3();
            (got - want).length().min((got - want2).length())
        };
        let (e1, e2) = (err(8), err(16));
        assert!(e1 < 0.05, "{e1}");
        assert!(e2 < e1 / 10.0, "{e1} -> {e2}");
    }
}
