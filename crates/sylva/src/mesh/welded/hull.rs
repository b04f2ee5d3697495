//! The surface of one hub: the convex hull of its ports' rings projected on
//! the unit sphere around the branch point, without the rings' own facets,
//! found by gift wrapping from the ring edges with exact predicates.
//!
//! Points on a sphere are all extreme, so the hull of `m` rings of `R` points
//! has `2 m R - 4` triangles; when every ring's spherical cap holds no other
//! point, each ring is one facet of `R - 2` triangles, and what is left, the
//! hub, has `m (R + 2) - 4` triangles bounded by exactly the ring edges. Its
//! triangles never hold three points of one ring, and two points of one
//! ring only when they are neighbours on it: the wrapping only tries such
//! candidates, which also keeps it away from the rings' coplanar points.

use crate::mesh::predicates::orient3d;
use glam::DVec3;

/// Triangles of the hub of `m = points.len() / r` rings of `r` points each,
/// ring-major, every ring counter-clockwise seen from outside its cap; the
/// triangles are counter-clockwise seen from outside. None when the points
/// are not in the position the construction needs (caps that overlap).
pub(crate) fn hub(points: &[DVec3], r: usize, out: &mut Vec<[u32; 3]>) -> Option<()> {
    let n = points.len();
    let m = n / r;
    let want = m * (r + 2) - 4;
    let start = out.len();
    let ring = |p: usize| p / r;
    let next = |p: usize| ring(p) * r + (p % r + 1) % r;
    let prev = |p: usize| ring(p) * r + (p % r + r - 1) % r;
    let adjacent = |a: usize, b: usize| next(a) == b || prev(a) == b;
    // Directed edges with a face on one side and none yet on the other.
    let mut open: Vec<(u32, u32)> = (0..n).map(|p| (p as u32, next(p) as u32)).collect();
    let mut todo = open.clone();
    while let Some((x, y)) = todo.pop() {
        let Some(k) = open.iter().position(|&e| e == (x, y)) else {
            continue;
        };
        open.swap_remove(k);
        if out.len() - start >= want {
            return None;
        }
        let (xu, yu) = (x as usize, y as usize);
        let valid = |p: usize| {
            if p == xu || p == yu {
                return false;
            }
            if ring(xu) == ring(yu) {
                return ring(p) != ring(xu);
            }
            (ring(p) != ring(xu) || adjacent(p, xu)) && (ring(p) != ring(yu) || adjacent(p, yu))
        };
        let (a, b) = (points[yu], points[xu]);
        let mut best: Option<usize> = None;
        for q in (0..n).filter(|&q| valid(q)) {
            match best {
                None => best = Some(q),
                Some(p) if orient3d(a, b, points[p], points[q]) < 0.0 => best = Some(q),
                _ => {}
            }
        }
        let p = best? as u32;
        out.push([y, x, p]);
        for e in [(x, p), (p, y)] {
            match open.iter().position(|&o| o == (e.1, e.0)) {
                Some(k) => {
                    open.swap_remove(k);
                }
                None => {
                    open.push(e);
                    todo.push(e);
                }
            }
        }
    }
    (open.is_empty() && out.len() - start == want).then_some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `m` rings of `r` points around the directions `dirs` with angular radius `alpha`.
    fn rings(dirs: &[DVec3], r: usize, alpha: f64) -> Vec<DVec3> {
        let mut pts = Vec::new();
        for &u in dirs {
            let u = u.normalize();
            let n = u.any_orthonormal_vector();
            let b = u.cross(n);
            for j in 0..r {
                let a = std::f64::consts::TAU * j as f64 / r as f64;
                pts.push((u * alpha.cos() + (n * a.cos() + b * a.sin()) * alpha.sin()).normalize());
            }
        }
        pts
    }

    #[test]
    fn hubs_have_the_counted_triangles_and_close_up() {
        for (dirs, r) in [
            (vec![DVec3::NEG_Y, DVec3::Y], 5),
            (
                vec![
                    DVec3::NEG_Y,
                    DVec3::new(1.0, 1.0, 0.0),
                    DVec3::new(-1.0, 1.0, 0.0),
                ],
                8,
            ),
            (
                vec![
                    DVec3::NEG_Y,
                    DVec3::X,
                    DVec3::NEG_X,
                    DVec3::Z,
                    DVec3::NEG_Z,
                    DVec3::Y,
                ],
                3,
            ),
        ] {
            let pts = rings(&dirs, r, 0.3);
            let mut t = Vec::new();
            hub(&pts, r, &mut t).unwrap();
            let m = dirs.len();
            assert_eq!(t.len(), m * (r + 2) - 4);
            // With the ring facets (fans), every directed edge has its twin.
            let mut all = t.clone();
            for k in 0..m {
                for j in 1..r - 1 {
                    let b = (k * r) as u32;
                    all.push([b, b + j as u32, b + j as u32 + 1]);
                }
            }
            let mut edges = std::collections::HashSet::new();
            for f in &all {
                for e in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                    assert!(edges.insert(e), "edge {e:?} twice");
                }
            }
            for &(a, b) in &edges {
                assert!(edges.contains(&(b, a)));
            }
            // Outward: the centre is below every face.
            for f in &t {
                let [a, b, c] = f.map(|i| pts[i as usize]);
                assert!(orient3d(a, b, c, DVec3::ZERO) > 0.0);
            }
        }
    }

    #[test]
    fn overlapping_caps_are_refused() {
        let pts = rings(&[DVec3::NEG_Y, DVec3::Y, DVec3::new(0.1, 1.0, 0.0)], 6, 0.4);
        assert!(hub(&pts, 6, &mut Vec::new()).is_none());
    }
}
