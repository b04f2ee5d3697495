//! Self-intersection of a triangle mesh: a bounding-volume hierarchy over the
//! faces finds the pairs whose boxes overlap, and an exact triangle-triangle
//! test ([`super::predicates`]) decides each pair. Faces that share a vertex
//! (adjacent faces) are never compared; two faces that touch in a point or
//! along a segment count as intersecting.

use super::predicates::{orient2d, orient3d};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// Triangles per leaf of the hierarchy.
const LEAF: usize = 4;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug)]
struct Aabb {
    lo: Vec3,
    hi: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        lo: Vec3::splat(f32::INFINITY),
        hi: Vec3::splat(f32::NEG_INFINITY),
    };
    fn of(p: &[Vec3; 3]) -> Aabb {
        Aabb {
            lo: p[0].min(p[1]).min(p[2]),
            hi: p[0].max(p[1]).max(p[2]),
        }
    }
    fn union(self, o: Aabb) -> Aabb {
        Aabb {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }
    #[inline]
    fn overlaps(&self, o: &Aabb) -> bool {
        self.lo.cmple(o.hi).all() && o.lo.cmple(self.hi).all()
    }
}

/// A node: a box and either two children (`count == 0`) or a leaf's range of
/// `order`. The root is the last node.
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    first: u32,
    count: u32,
}

/// A hierarchy of boxes over a set of triangles.
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
    boxes: Vec<Aabb>,
}

impl Bvh {
    /// Builds the hierarchy over the triangles `tris` (given by their three
    /// points); triangles with a non-finite point are left out.
    pub fn new(tris: &[[Vec3; 3]]) -> Bvh {
        let boxes: Vec<Aabb> = tris.iter().map(Aabb::of).collect();
        let mut order: Vec<u32> = (0..tris.len() as u32)
            .filter(|&i| tris[i as usize].iter().all(|p| p.is_finite()))
            .collect();
        let mut nodes = Vec::with_capacity(2 * order.len() / LEAF + 1);
        if !order.is_empty() {
            let n = order.len();
            let root = build(&boxes, &mut order, 0, n, &mut nodes);
            nodes.push(root);
        }
        Bvh {
            nodes,
            order,
            boxes,
        }
    }

    /// Calls `f(j)` for every triangle `j` whose box overlaps `b`.
    fn visit(&self, b: &Aabb, mut f: impl FnMut(u32)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![self.nodes.len() as u32 - 1];
        while let Some(i) = stack.pop() {
            let n = &self.nodes[i as usize];
            if !n.bounds.overlaps(b) {
                continue;
            }
            if n.count > 0 {
                for &j in &self.order[n.first as usize..(n.first + n.count) as usize] {
                    if self.boxes[j as usize].overlaps(b) {
                        f(j);
                    }
                }
            } else {
                stack.push(n.first);
                stack.push(n.first + 1);
            }
        }
    }
}

/// Builds the subtree of `order[start..end]` and returns its root; the
/// children of an inner node are stored as a pair at `first`, `first + 1`.
fn build(
    boxes: &[Aabb],
    order: &mut [u32],
    start: usize,
    end: usize,
    nodes: &mut Vec<Node>,
) -> Node {
    let bounds = order[start..end]
        .iter()
        .fold(Aabb::EMPTY, |a, &i| a.union(boxes[i as usize]));
    if end - start <= LEAF {
        return Node {
            bounds,
            first: start as u32,
            count: (end - start) as u32,
        };
    }
    let ext = bounds.hi - bounds.lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = (start + end) / 2;
    let key = |i: &u32| {
        let b = boxes[*i as usize];
        b.lo[axis] + b.hi[axis]
    };
    order[start..end].select_nth_unstable_by(mid - start, |a, b| key(a).total_cmp(&key(b)));
    let slot = nodes.len();
    let blank = Node {
        bounds,
        first: 0,
        count: 0,
    };
    nodes.extend([blank, blank]);
    nodes[slot] = build(boxes, order, start, mid, nodes);
    nodes[slot + 1] = build(boxes, order, mid, end, nodes);
    Node {
        bounds,
        first: slot as u32,
        count: 0,
    }
}

/// The points of every triangle (indices past the last vertex give NaN points).
fn triangle_points(positions: &[Vec3], indices: &[u32]) -> Vec<[Vec3; 3]> {
    indices
        .chunks_exact(3)
        .map(|t| {
            let p = |i: u32| positions.get(i as usize).copied().unwrap_or(Vec3::NAN);
            [p(t[0]), p(t[1]), p(t[2])]
        })
        .collect()
}

/// The pairs `(i, j)`, `i < j`, of triangles that intersect without sharing
/// a vertex, in order; at most `limit` of them are returned, all are counted.
pub fn self_intersections(
    positions: &[Vec3],
    indices: &[u32],
    limit: usize,
) -> (usize, Vec<(u32, u32)>) {
    let tris = triangle_points(positions, indices);
    let bvh = Bvh::new(&tris);
    let idx: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    let per: Vec<Vec<(u32, u32)>> = bvh
        .order
        .par_chunks(1024)
        .map(|chunk| {
            let mut found = Vec::new();
            for &i in chunk {
                let b = bvh.boxes[i as usize];
                bvh.visit(&b, |j| {
                    if j > i
                        && !shares_vertex(&idx[i as usize], &idx[j as usize])
                        && triangles_intersect(&tris[i as usize], &tris[j as usize])
                    {
                        found.push((i, j));
                    }
                });
            }
            found
        })
        .collect();
    let count = per.iter().map(Vec::len).sum();
    let mut pairs: Vec<(u32, u32)> = per.into_iter().flatten().collect();
    pairs.par_sort_unstable();
    pairs.truncate(limit);
    (count, pairs)
}

/// The number of intersecting face pairs (see [`self_intersections`]).
pub fn count_self_intersections(positions: &[Vec3], indices: &[u32]) -> usize {
    self_intersections(positions, indices, 0).0
}

fn shares_vertex(a: &[u32; 3], b: &[u32; 3]) -> bool {
    a.iter().any(|v| b.contains(v))
}

/// -1, 0 or 1 (`f64::signum` gives 1 for zero).
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn d(p: Vec3) -> DVec3 {
    p.as_dvec3()
}

/// Whether two closed triangles share a point, exactly.
pub fn triangles_intersect(t1: &[Vec3; 3], t2: &[Vec3; 3]) -> bool {
    let a: [DVec3; 3] = t1.map(d);
    let b: [DVec3; 3] = t2.map(d);
    // Each triangle against the other's plane: all strictly on one side, apart.
    let side = |t: &[DVec3; 3], p: &[DVec3; 3]| p.map(|q| sign(orient3d(t[0], t[1], t[2], q)));
    let sb = side(&a, &b);
    if sb.iter().all(|&s| s > 0.0) || sb.iter().all(|&s| s < 0.0) {
        return false;
    }
    let sa = side(&b, &a);
    if sa.iter().all(|&s| s > 0.0) || sa.iter().all(|&s| s < 0.0) {
        return false;
    }
    // Two non-coplanar triangles meet iff an edge of one meets the other.
    (0..3).any(|k| segment_triangle(a[k], a[(k + 1) % 3], &b))
        || (0..3).any(|k| segment_triangle(b[k], b[(k + 1) % 3], &a))
}

/// Whether the closed segment `p q` meets the closed triangle `t`.
fn segment_triangle(p: DVec3, q: DVec3, t: &[DVec3; 3]) -> bool {
    let sp = sign(orient3d(t[0], t[1], t[2], p));
    let sq = sign(orient3d(t[0], t[1], t[2], q));
    if sp * sq > 0.0 {
        return false;
    }
    if sp == 0.0 && sq == 0.0 {
        return coplanar_segment_triangle(p, q, t);
    }
    let s: [f64; 3] = [0, 1, 2].map(|k| sign(orient3d(p, q, t[k], t[(k + 1) % 3])));
    s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0)
}

/// The coordinates that a projection along the axis `drop` keeps.
fn project(p: DVec3, drop: usize) -> [f64; 2] {
    match drop {
        0 => [p.y, p.z],
        1 => [p.z, p.x],
        _ => [p.x, p.y],
    }
}

/// Segment and triangle in one plane: compared in the projection along the
/// axis the plane's normal is largest on (exact: projection drops a coordinate).
fn coplanar_segment_triangle(p: DVec3, q: DVec3, t: &[DVec3; 3]) -> bool {
    let n = (t[1] - t[0]).cross(t[2] - t[0]).abs();
    if n.max_element() == 0.0 {
        // A collapsed triangle: compare with its edges as segments.
        let drop = (q - p).abs().min_position();
        let (a, b) = (project(p, drop), project(q, drop));
        return (0..3)
            .any(|k| segments_meet(a, b, project(t[k], drop), project(t[(k + 1) % 3], drop)));
    }
    let drop = n.max_position();
    let (a, b) = (project(p, drop), project(q, drop));
    let tt = t.map(|x| project(x, drop));
    point_in_triangle(a, &tt)
        || point_in_triangle(b, &tt)
        || (0..3).any(|k| segments_meet(a, b, tt[k], tt[(k + 1) % 3]))
}

fn point_in_triangle(p: [f64; 2], t: &[[f64; 2]; 3]) -> bool {
    let s = [0, 1, 2].map(|k| sign(orient2d(t[k], t[(k + 1) % 3], p)));
    s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0)
}

/// Whether the closed segments `a b` and `c d` share a point.
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let d1 = sign(orient2d(a, b, c));
    let d2 = sign(orient2d(a, b, d));
    let d3 = sign(orient2d(c, d, a));
    let d4 = sign(orient2d(c, d, b));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return true;
    }
    let within = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    (d1 == 0.0 && within(a, b, c))
        || (d2 == 0.0 && within(a, b, d))
        || (d3 == 0.0 && within(c, d, a))
        || (d4 == 0.0 && within(c, d, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [Vec3; 3] {
        [Vec3::from(a), Vec3::from(b), Vec3::from(c)]
    }

    #[test]
    fn triangle_pairs_are_decided_exactly() {
        let base = t([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        // Piercing.
        assert!(triangles_intersect(
            &base,
            &t([0.2, 0.2, -1.0], [0.2, 0.2, 1.0], [0.3, 0.9, 0.0])
        ));
        // Above, apart.
        assert!(!triangles_intersect(
            &base,
            &t([0.0, 0.0, 0.1], [1.0, 0.0, 0.1], [0.0, 1.0, 0.1])
        ));
        // Touching at one point (a vertex on the other's face).
        assert!(triangles_intersect(
            &base,
            &t([0.2, 0.2, 0.0], [0.2, 0.2, 1.0], [0.3, 0.9, 1.0])
        ));
        // Coplanar overlapping and coplanar apart.
        assert!(triangles_intersect(
            &base,
            &t([0.5, 0.5, 0.0], [-1.0, 0.2, 0.0], [0.2, -1.0, 0.0])
        ));
        assert!(!triangles_intersect(
            &base,
            &t([2.0, 2.0, 0.0], [3.0, 2.0, 0.0], [2.0, 3.0, 0.0])
        ));
        // Coplanar, one inside the other.
        assert!(triangles_intersect(
            &base,
            &t([0.1, 0.1, 0.0], [0.2, 0.1, 0.0], [0.1, 0.2, 0.0])
        ));
        // Just missing the edge by one ulp in the plane (f32).
        let e = 1.0 + f32::EPSILON;
        assert!(!triangles_intersect(
            &base,
            &t(
                [0.5 * e, 0.5 * e, -1.0],
                [0.5 * e, 0.5 * e, 1.0],
                [2.0, 2.0, 0.0]
            )
        ));
        assert!(triangles_intersect(
            &base,
            &t([0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [2.0, 2.0, 0.0])
        ));
    }

    #[test]
    fn a_closed_box_has_none_and_a_pierced_one_is_counted() {
        // Two tetrahedra: apart, then one moved through the other.
        let tet = |o: Vec3| vec![o, o + Vec3::X, o + Vec3::Y, o + Vec3::Z];
        let idx: Vec<u32> = vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];
        let both = |o: Vec3| {
            let mut p = tet(Vec3::ZERO);
            p.extend(tet(o));
            let mut i = idx.clone();
            i.extend(idx.iter().map(|k| k + 4));
            (p, i)
        };
        let (p, i) = both(Vec3::splat(3.0));
        assert_eq!(count_self_intersections(&p, &i), 0);
        let (p, i) = both(Vec3::splat(0.2));
        let (n, pairs) = self_intersections(&p, &i, 100);
        assert!(n > 0 && pairs.len() == n);
        assert!(pairs.iter().all(|&(a, b)| a < 4 && b >= 4));
    }
}
