//! The surface of one hub: the convex hull of its ports' hub rings and its
//! filler points projected on the unit sphere around the branch point,
//! without the rings' own facets, found by gift wrapping from the ring edges
//! with exact predicates.
//!
//! Points on a sphere are all extreme, so the hull of `m` rings of `R` points
//! and `F` filler points has `2 (m R + F) - 4` triangles; when every ring's
//! spherical cap holds no other point, each ring is one facet of `R - 2`
//! triangles, and what is left, the hub, has `m (R + 2) + 2 F - 4`
//! triangles bounded by exactly the ring edges. Its triangles never hold
//! three points of one ring, and two points of one ring only when they are
//! neighbours on it: the wrapping only tries such candidates, which also
//! keeps it away from the rings' coplanar points.

use crate::mesh::predicates::Plane;
use glam::DVec3;

/// Reusable buffers of [`hub`] (one per worker, so hubs allocate nothing).
#[derive(Default)]
pub(crate) struct Scratch {
    /// Directed edges with a face on one side and none yet on the other.
    open: EdgeSet,
    /// Edges still to wrap from, with a likely apex.
    todo: Vec<(u32, u32, u32)>,
    /// Point ranges of the rings, then of the filler groups.
    ranges: Vec<(u32, u32)>,
    /// Per range: the unit direction of its centre, the cosine and sine of
    /// an angle that holds every point of it, and its points' largest norm.
    caps: Vec<(DVec3, f64, f64, f64)>,
}

/// A set of directed edges: open addressing with linear probing, sized for
/// every edge a hub can insert, so it never fills.
#[derive(Default)]
struct EdgeSet {
    slots: Vec<u64>,
    len: usize,
}

const EMPTY: u64 = u64::MAX;
const GONE: u64 = u64::MAX - 1;

impl EdgeSet {
    /// Empties the set, with room for `cap` insertions.
    fn reset(&mut self, cap: usize) {
        let size = (4 * cap).next_power_of_two().max(16);
        self.slots.clear();
        self.slots.resize(size, EMPTY);
        self.len = 0;
    }

    #[inline]
    fn slot(&self, k: u64) -> usize {
        (k.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize & (self.slots.len() - 1)
    }

    fn insert(&mut self, x: u32, y: u32) {
        let k = (x as u64) << 32 | y as u64;
        let mut i = self.slot(k);
        while self.slots[i] < GONE {
            i = (i + 1) & (self.slots.len() - 1);
        }
        self.slots[i] = k;
        self.len += 1;
    }

    /// Removes edge `(x, y)`; false if it was not in the set.
    fn remove(&mut self, x: u32, y: u32) -> bool {
        let k = (x as u64) << 32 | y as u64;
        let mut i = self.slot(k);
        loop {
            match self.slots[i] {
                EMPTY => return false,
                v if v == k => {
                    self.slots[i] = GONE;
                    self.len -= 1;
                    return true;
                }
                _ => i = (i + 1) & (self.slots.len() - 1),
            }
        }
    }
}

/// Angular slack of the ring bounds (radians): far above their rounding.
const CAP_SLACK: f64 = 1e-6;

/// Triangles of the hub of `m` rings of `r` points each (`points[..m * r]`,
/// ring-major, every ring counter-clockwise seen from outside its cap) and
/// filler points (the rest, in groups of neighbours starting at
/// `groups`), all on or near the unit sphere; the triangles are
/// counter-clockwise seen from outside. None when the points are not in the
/// position the construction needs (caps that overlap or hold a point).
///
/// Each edge is wrapped by taking, among its candidates, the one that
/// leaves every other below the plane through the edge and it (exact
/// `orient3d`). All candidates lie on one side of the face already on the
/// edge, so a candidate below the current best's plane stays below every
/// later best's: a whole ring or group whose bounding cap lies below it is
/// skipped.
pub(crate) fn hub(
    points: &[DVec3],
    r: usize,
    m: usize,
    groups: &[u32],
    s: &mut Scratch,
    out: &mut Vec<[u32; 3]>,
) -> Option<()> {
    let n = points.len();
    let rings = (m * r) as u32;
    let want = 2 * (n - m * r) + m * (r + 2) - 4;
    let start = out.len();
    let ru = r as u32;
    // Neighbours of `p` on its ring (`base`: the ring's first point).
    let next = |p: u32, base: u32| if p + 1 == base + ru { base } else { p + 1 };
    let prev = |p: u32, base: u32| if p == base { base + ru - 1 } else { p - 1 };
    // The ring of `p`, or NONE for a filler point.
    const NONE: u32 = u32::MAX;
    let ring_of = |p: u32| if p < rings { p / ru } else { NONE };
    s.ranges.clear();
    s.ranges
        .extend((0..m as u32).map(|g| (g * ru, (g + 1) * ru)));
    for (k, &g) in groups.iter().enumerate() {
        let end = groups.get(k + 1).copied().unwrap_or(n as u32);
        s.ranges.push((g, end));
    }
    s.caps.clear();
    for &(lo, hi) in &s.ranges {
        let set = &points[lo as usize..hi as usize];
        let c = set.iter().map(|q| q.normalize()).sum::<DVec3>().normalize();
        let cos = set
            .iter()
            .map(|q| q.normalize().dot(c))
            .fold(1.0f64, f64::min);
        let beta = cos.clamp(-1.0, 1.0).acos() + CAP_SLACK;
        let norm = set.iter().map(|q| q.length()).fold(0.0f64, f64::max) * (1.0 + 1e-12);
        if !(c.is_finite() && beta.is_finite()) {
            return None;
        }
        s.caps.push((c, beta.cos(), beta.sin(), norm));
    }
    // Every edge inserted: the ring edges and at most two per triangle.
    s.open.reset(m * r + 2 * want);
    s.todo.clear();
    // Ring edges are wrapped first, in order around each ring (the stack is
    // popped from its end), each hinting the next with its apex.
    for g in (0..m as u32).rev() {
        let base = g * ru;
        for p in (base..base + ru).rev() {
            s.open.insert(p, next(p, base));
            s.todo.push((p, next(p, base), NONE));
        }
    }
    let mut hint = NONE;
    while let Some((x, y, h)) = s.todo.pop() {
        if !s.open.remove(x, y) {
            continue;
        }
        if out.len() - start >= want {
            return None;
        }
        let (rx, ry) = (ring_of(x), ring_of(y));
        let (a, b) = (points[y as usize], points[x as usize]);
        // Candidates: no point of x's or y's ring but their neighbours on it
        // (none on a ring edge), any point of another ring, any filler but
        // x and y.
        let mut best = NONE;
        let mut plane = Plane::new(a, b, a);
        let take = |q: u32, best: &mut u32, plane: &mut Plane| {
            let pq = points[q as usize];
            if *best == NONE || plane.orient(pq) < 0.0 {
                *best = q;
                *plane = Plane::new(a, b, pq);
            }
        };
        let h = if h != NONE { h } else { hint };
        if h != NONE
            && h != x
            && h != y
            && (ring_of(h) == NONE || (ring_of(h) != rx && ring_of(h) != ry))
        {
            take(h, &mut best, &mut plane);
        }
        if rx != ry {
            for (p, rp) in [(x, rx), (y, ry)] {
                if rp != NONE {
                    let base = rp * ru;
                    take(prev(p, base), &mut best, &mut plane);
                    take(next(p, base), &mut best, &mut plane);
                }
            }
        }
        // The unit normal and offset of the best's plane, and that best.
        let mut unit = (NONE, None);
        for (g, &(lo, hi)) in s.ranges.iter().enumerate() {
            let g = g as u32;
            if g == rx || g == ry {
                continue;
            }
            if best != NONE {
                if unit.0 != best {
                    unit = (best, plane.unit());
                }
                if let Some((nrm, off)) = unit.1 {
                    let (c, cb, sb, norm) = s.caps[g as usize];
                    let cg = nrm.dot(c);
                    let top = if cg >= cb {
                        1.0
                    } else {
                        cg * cb + (1.0 - cg * cg).max(0.0).sqrt() * sb
                    };
                    if top * norm + 1e-9 < off {
                        continue;
                    }
                }
            }
            for q in lo..hi {
                if q != x && q != y {
                    take(q, &mut best, &mut plane);
                }
            }
        }
        if best == NONE {
            return None;
        }
        let p = best;
        hint = p;
        out.push([y, x, p]);
        for (e0, e1) in [(x, p), (p, y)] {
            if !s.open.remove(e1, e0) {
                s.open.insert(e0, e1);
                s.todo.push((e0, e1, y));
            }
        }
    }
    (s.open.len == 0 && out.len() - start == want).then_some(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::predicates::orient3d;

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
            hub(&pts, r, dirs.len(), &[], &mut Scratch::default(), &mut t).unwrap();
            assert!(is_hull(&pts, &t));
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

    /// Every triangle of `t` leaves every point of `pts` on or below its plane.
    fn is_hull(pts: &[DVec3], t: &[[u32; 3]]) -> bool {
        t.iter().all(|f| {
            let [a, b, c] = f.map(|i| pts[i as usize]);
            pts.iter().all(|&q| orient3d(a, b, c, q) >= 0.0)
        })
    }

    #[test]
    fn random_hubs_are_convex_hulls() {
        let mut seed = 99u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..300 {
            let m = 2 + case % 6;
            let r = 3 + (case / 6) % 10;
            let dirs: Vec<DVec3> = (0..m)
                .map(|_| {
                    let z = 2.0 * rnd() - 1.0;
                    let phi = std::f64::consts::TAU * rnd();
                    let s = (1.0 - z * z).sqrt();
                    DVec3::new(s * phi.cos(), s * phi.sin(), z)
                })
                .collect();
            // Caps a little narrower than half the closest pair's angle.
            let mut gap = std::f64::consts::PI;
            for i in 0..m {
                for j in 0..i {
                    gap = gap.min(dirs[i].angle_between(dirs[j]));
                }
            }
            let alpha = (0.45 * gap * (0.2 + 0.8 * rnd())).min(0.9);
            let pts = rings(&dirs, r, alpha);
            let mut t = Vec::new();
            hub(&pts, r, dirs.len(), &[], &mut Scratch::default(), &mut t)
                .unwrap_or_else(|| panic!("case {case}: m {m} r {r} alpha {alpha}"));
            assert_eq!(t.len(), m * (r + 2) - 4);
            assert!(is_hull(&pts, &t), "case {case}");
        }
    }

    #[test]
    fn overlapping_caps_are_refused() {
        let pts = rings(&[DVec3::NEG_Y, DVec3::Y, DVec3::new(0.1, 1.0, 0.0)], 6, 0.4);
        assert!(hub(&pts, 6, 3, &[], &mut Scratch::default(), &mut Vec::new()).is_none());
    }
}
