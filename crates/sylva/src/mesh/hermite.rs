//! The continuous model (the assignment's `generateSegmentsHermite` +
//! `drawTreeHermite`): every branch is a generalized cylinder along a cubic
//! Hermite curve, and the whole tree is one connected bark mesh.
//!
//! Skeleton -> per-branch samples and rotation-minimising frames
//! ([`crate::curve`]) -> rings -> [`Mesh`]. Branch `i` follows the curve
//! `h0 = p0`, `h1 = p1`, `v0` = its parent's `p1 - p0` (a root: its own),
//! `v1 = p1 - p0`, sampled at `t = k / L`. A child starts from its parent's
//! last frame, and its `t = 0` ring IS its parent's `t = 1` ring (the same
//! vertices). The root's first ring and every terminal branch's last ring are
//! closed by a fan around one centre vertex.
//!
//! Each ring has `R + 1` vertices: `u = j / R`, `j = 0..=R`, the seam's two
//! copies (`j = 0` and `j = R`) at one position with one normal. `v` runs
//! along the branch as the integral of `ds / (2 pi r)` ([`bark_v`]) from the
//! root, so a child's shared first ring carries its parent's end value. A
//! cap's centre sits `1 / (2 pi)` further along v (the radius over the
//! circumference). Tangents run along the ring's direction of turn (+u),
//! w = +1 (the bitangent follows the curve, +v).
//!
//! Vertex layout, node by node in id order: a root's first ring (`R + 1`
//! vertices), then rings `k = 1..=L` (`L (R + 1)`), then a root's start-cap
//! centre, then a terminal's end-cap centre. Skinning: a ring at `0 < t < 1` of a
//! non-root follows (parent, own node) with weights `(1 - t, t)`; a `t = 1`
//! ring, every ring of a root, and the caps follow their own node with weight 1.

use super::fill::{fill, prefix, Slices};
use super::Mesh;
use crate::curve::{any_perpendicular, bezier, hermite_to_bezier, rmf_step};
use crate::skeleton::{NodeId, Skeleton};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// One sample of a branch: where a ring sits and how it is oriented.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// Curve parameter in [0, 1].
    pub t: f32,
    /// Point on the curve (the ring's centre).
    pub centre: Vec3,
    /// Unit tangent of the curve.
    pub tangent: Vec3,
    /// The rotation-minimising frame's normal: unit, perpendicular to the
    /// tangent, pointing from the centre to the ring's first point.
    pub normal: Vec3,
    /// Ring radius (linear from `a0` to `a1`, never below [`radius_floor`]).
    pub radius: f32,
    /// The ring's `R` points, counter-clockwise seen from the tangent's tip.
    pub ring: Vec<Vec3>,
}

/// The sampled sections of one branch, `t = 0, 1/L, ..., 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct BranchSections {
    /// The branch.
    pub node: NodeId,
    /// `L + 1` sections.
    pub sections: Vec<Section>,
}

/// Per-node samples of the curve with their frames: `(L + 1)` per node.
pub(crate) struct Frames {
    l: usize,
    /// Sample point, unit tangent, frame normal.
    pub samples: Vec<Sample>,
    /// The v each node's bark gains along it ([`bark_v`] at 1) and its v at its start.
    pub dv_and_v0: Vec<(f32, f32)>,
}

impl Frames {
    #[inline]
    fn get(&self, node: usize, k: usize) -> (Vec3, Vec3, Vec3) {
        self.samples[node * (self.l + 1) + k]
    }
}

/// The Bezier control points of branch `i`'s Hermite curve.
#[inline]
fn curve_of(sk: &Skeleton, i: usize) -> [Vec3; 4] {
    let n = &sk.nodes[i];
    let v1 = n.axis();
    let v0 = n.parent.map_or(v1, |p| sk.nodes[p.index()].axis());
    hermite_to_bezier(n.p0, n.p1, v0, v1)
}

/// One sample: point, unit tangent, frame normal.
type Sample = (Vec3, Vec3, Vec3);

/// Where a branch's frames start: its first sample and its distance from the
/// root along the tree.
#[derive(Clone, Copy)]
struct Start {
    sample: Sample,
    v0: f32,
}

/// The start of node `i`: a root's own first sample and a frame normal from
/// its tangent, else its parent's last sample (`parent_end`).
#[inline]
fn start_of(sk: &Skeleton, i: usize, parent_end: Option<(Sample, (f32, f32))>) -> Start {
    match parent_end {
        None => {
            let t0 = bezier(&curve_of(sk, i), 0.0).1;
            Start {
                sample: (sk.nodes[i].p0, t0, any_perpendicular(t0)),
                v0: 0.0,
            }
        }
        Some((sample, (plen, pv0))) => Start {
            sample,
            v0: pv0 + plen,
        },
    }
}

/// Samples node `i` from `start` into `out` (`L + 1` samples).
#[inline]
fn node_frames(sk: &Skeleton, i: usize, start: Start, out: &mut [Sample]) -> (f32, f32) {
    let node = &sk.nodes[i];
    let b = curve_of(sk, i);
    let l = out.len() - 1;
    let inv_l = 1.0 / l as f32;
    out[0] = start.sample;
    let (mut x, mut t, mut r) = start.sample;
    for (k, slot) in out.iter_mut().enumerate().skip(1) {
        let (mut x1, t1) = bezier(&b, k as f32 * inv_l);
        if k == l {
            x1 = node.p1;
        }
        r = rmf_step(x, t, r, x1, t1);
        (x, t) = (x1, t1);
        *slot = (x, t, r);
    }
    (bark_v(node.a0, node.a1, node.length(), 1.0), start.v0)
}

/// The radius below which [`bark_v`] stops following a branch's radius, as
/// a fraction of the branch's length (a needle-thin tip would run v away).
pub const BARK_V_MIN_RADIUS: f32 = 1.0 / 64.0;

/// The bark's v gained over fraction `s` of a branch of length `len` whose
/// radius runs linearly from `a0` to `a1`: the integral of `ds / (2 pi r)`
/// (radii below `len * BARK_V_MIN_RADIUS` count as that). Texels stay about
/// square on thick and thin branches alike.
#[inline]
pub fn bark_v(a0: f32, a1: f32, len: f32, s: f32) -> f32 {
    if len.is_nan() || len <= 0.0 {
        return 0.0;
    }
    let m = len * BARK_V_MIN_RADIUS;
    let (a0, a1) = (a0.max(m), a1.max(m));
    let d = a1 - a0;
    let x = d * s / a0;
    let k = len / std::f32::consts::TAU;
    if x.abs() < 1e-4 {
        // ln(1 + x) / x = 1 - x / 2 + ...: the linear radius's series.
        k * s / a0 * (1.0 - 0.5 * x)
    } else {
        k / d * x.ln_1p()
    }
}

/// The v offset of a cap's centre from its ring: its radius over its circumference.
pub(crate) const CAP_V: f32 = 1.0 / std::f32::consts::TAU;

/// Samples the nodes `range` in order into `samples` / `dv_and_v0` (which
/// start at `range.start`); a node whose parent lies before the range starts
/// from `outside`.
fn frames_of_range(
    sk: &Skeleton,
    range: std::ops::Range<usize>,
    outside: Option<(Sample, (f32, f32))>,
    samples: &mut [Sample],
    dv_and_v0: &mut [(f32, f32)],
) {
    let per = samples.len() / range.len().max(1);
    let first = range.start;
    for i in range {
        let parent_end = match sk.nodes[i].parent {
            Some(p) if p.index() >= first => {
                let p = p.index() - first;
                Some((samples[p * per + per - 1], dv_and_v0[p]))
            }
            Some(_) => outside,
            None => None,
        };
        let start = start_of(sk, i, parent_end);
        let k = i - first;
        dv_and_v0[k] = node_frames(sk, i, start, &mut samples[k * per..(k + 1) * per]);
    }
}

/// The subtree size of every node when the skeleton is in depth-first
/// order (every subtree a contiguous id range starting at its root), else None.
fn preorder_sizes(sk: &Skeleton) -> Option<Vec<u32>> {
    let n = sk.len();
    let mut size = vec![1u32; n];
    for i in (0..n).rev() {
        if let Some(p) = sk.nodes[i].parent {
            size[p.index()] += size[i];
        }
    }
    let contiguous = |first: usize, kids: &mut dyn Iterator<Item = usize>| {
        let mut next = first;
        for c in kids {
            if c != next {
                return false;
            }
            next += size[c] as usize;
        }
        true
    };
    let mut roots = (0..n).filter(|&i| sk.nodes[i].parent.is_none());
    let preorder = contiguous(0, &mut roots)
        && (0..n).all(|i| contiguous(i + 1, &mut sk.nodes[i].children.iter().map(|c| c.index())));
    preorder.then_some(size)
}

/// Samples every branch and carries the frames down the tree (parents first).
///
/// A skeleton in depth-first order (every subtree a contiguous id range, as
/// the turtle and simplification make them) is cut into subtrees sampled in
/// parallel; each node's samples depend only on its parent's last sample, so
/// the result is the same as [`frames_sequential`]'s, on any number of threads.
pub(crate) fn frames(sk: &Skeleton, l: u32) -> Frames {
    let n = sk.len();
    const MIN_TASK: u32 = 2048;
    if n < 4 * MIN_TASK as usize {
        return frames_sequential(sk, l);
    }
    let Some(size) = preorder_sizes(sk) else {
        return frames_sequential(sk, l);
    };
    let per = l as usize + 1;
    let cut = (n as u32 / 64).max(MIN_TASK);
    let mut samples = vec![(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO); n * per];
    let mut dv_and_v0 = vec![(0.0f32, 0.0f32); n];
    // The top of the tree (subtrees above the cut) first, in order.
    for i in 0..n {
        if size[i] > cut {
            let parent_end = sk.nodes[i]
                .parent
                .map(|p| (samples[p.index() * per + per - 1], dv_and_v0[p.index()]));
            let start = start_of(sk, i, parent_end);
            dv_and_v0[i] = node_frames(sk, i, start, &mut samples[i * per..(i + 1) * per]);
        }
    }
    // The subtrees just below the cut: their ranges and their parents' ends.
    let mut ranges = Vec::new();
    let mut i = 0usize;
    while i < n {
        if size[i] > cut {
            i += 1;
            continue;
        }
        let end = i + size[i] as usize;
        let outside = sk.nodes[i]
            .parent
            .map(|p| (samples[p.index() * per + per - 1], dv_and_v0[p.index()]));
        ranges.push((i..end, outside));
        i = end;
    }
    // Carve the disjoint slices of each subtree and sample them in parallel.
    let mut tasks = Vec::with_capacity(ranges.len());
    let (mut rest_s, mut rest_l) = (&mut samples[..], &mut dv_and_v0[..]);
    let mut at = 0usize;
    for (range, outside) in ranges {
        let (_, s_tail) = std::mem::take(&mut rest_s).split_at_mut((range.start - at) * per);
        let (s_task, s_rest) = s_tail.split_at_mut(range.len() * per);
        let (_, l_tail) = std::mem::take(&mut rest_l).split_at_mut(range.start - at);
        let (l_task, l_rest) = l_tail.split_at_mut(range.len());
        at = range.end;
        tasks.push((range, outside, s_task, l_task));
        (rest_s, rest_l) = (s_rest, l_rest);
    }
    tasks
        .into_par_iter()
        .for_each(|(range, outside, s, lv)| frames_of_range(sk, range, outside, s, lv));
    Frames {
        l: l as usize,
        samples,
        dv_and_v0,
    }
}

/// [`frames`] in one pass over the nodes in id order (any skeleton whose
/// parents come first).
pub(crate) fn frames_sequential(sk: &Skeleton, l: u32) -> Frames {
    let per = l as usize + 1;
    let n = sk.len();
    let mut samples = vec![(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO); n * per];
    let mut dv_and_v0 = vec![(0.0f32, 0.0f32); n];
    frames_of_range(sk, 0..n, None, &mut samples, &mut dv_and_v0);
    Frames {
        l: l as usize,
        samples,
        dv_and_v0,
    }
}

/// The smallest ring radius used: `2^-16` of the ring centre's largest
/// coordinate or of the sample spacing `step`, and at least `R * 1e-6`, so
/// that a ring's points stay distinct in f32 and no face is degenerate
/// however thin a grammar's twigs get (it only touches sub-resolution radii).
#[inline]
pub fn radius_floor(centre: Vec3, step: f32, radial_divisions: u32) -> f32 {
    let rel = centre.abs().max_element().max(step) * (1.0 / 65536.0);
    rel.max(radial_divisions as f32 * 1e-6)
}

/// Cosines and sines of the ring angles `2 pi j / R`.
pub(crate) fn ring_table(r: u32) -> Vec<(f32, f32)> {
    (0..r)
        .map(|j| {
            let a = std::f64::consts::TAU * j as f64 / r as f64;
            (a.cos() as f32, a.sin() as f32)
        })
        .collect()
}

/// The sections of every branch: the debug geometry of the continuous model
/// (centre line, rings, frame normals), the very frames the mesh is made of.
pub fn sections(
    sk: &Skeleton,
    length_divisions: u32,
    radial_divisions: u32,
) -> Vec<BranchSections> {
    let (l, rd) = (length_divisions.max(1), radial_divisions.max(3));
    let fr = frames(sk, l);
    let table = ring_table(rd);
    (0..sk.len())
        .map(|i| {
            let node = &sk.nodes[i];
            let sections = (0..=l as usize)
                .map(|k| {
                    let t = k as f32 / l as f32;
                    let (x, tan, r) = fr.get(i, k);
                    let step = node.length() / l as f32;
                    let radius = node.radius_at(t).max(radius_floor(x, step, rd));
                    let b = tan.cross(r);
                    Section {
                        t,
                        centre: x,
                        tangent: tan,
                        normal: r,
                        radius,
                        ring: table
                            .iter()
                            .map(|&(c, s)| x + (r * c + b * s) * radius)
                            .collect(),
                    }
                })
                .collect();
            BranchSections {
                node: NodeId(i as u32),
                sections,
            }
        })
        .collect()
}

/// Vertices and triangles of node `i` in the layout above.
#[inline]
fn node_counts(sk: &Skeleton, i: usize, l: u32, r: u32) -> (u32, u32) {
    let n = &sk.nodes[i];
    let root = n.parent.is_none() as u32;
    let term = n.children.is_empty() as u32;
    (
        (r + 1) * (root + l) + root + term,
        2 * r * l + r * (root + term),
    )
}

/// The continuous bark mesh (`L` length and `R` radial divisions, both >= 1
/// and >= 3; see [`super::MeshOptions::validate`]). Sizes come from
/// [`super::Counts::formula`]; the work runs on all cores of rayon's pool.
pub fn bark(sk: &Skeleton, length_divisions: u32, radial_divisions: u32) -> Mesh {
    let mut mesh = Mesh::default();
    bark_into(sk, length_divisions, radial_divisions, &mut mesh);
    mesh
}

/// [`bark`] into `mesh`, reusing its allocations when they are large enough.
pub fn bark_into(sk: &Skeleton, length_divisions: u32, radial_divisions: u32, mesh: &mut Mesh) {
    let (l, rd) = (length_divisions.max(1), radial_divisions.max(3));
    let fr = frames(sk, l);
    let (voff, toff) = prefix(sk.len(), |i| node_counts(sk, i, l, rd));
    mesh.reset(voff[sk.len()] as usize, toff[sk.len()] as usize);
    let table = ring_table(rd);
    let (ru, lu) = (rd as usize + 1, l as usize);
    let inv_l = 1.0 / l as f32;
    // The ring with its seam column: j = 0..=R, the last the first again.
    let seam: Vec<((f32, f32), f32)> = (0..=rd)
        .map(|j| (table[(j % rd) as usize], j as f32 / rd as f32))
        .collect();
    // First vertex of node p's t = 1 ring.
    let last_ring = |p: usize| voff[p] + (rd + 1) * (l - 1 + sk.nodes[p].parent.is_none() as u32);
    fill(mesh, &voff, &toff, |items, mut out, vblock, tblock| {
        for i in items {
            let node = &sk.nodes[i];
            let id = i as u32;
            let root = node.parent.is_none();
            let v_start = fr.dv_and_v0[i].1;
            let len = node.length();
            let slope = if len > 0.0 {
                (node.a1 - node.a0) / len
            } else {
                0.0
            };
            let inv_norm = (1.0 + slope * slope).sqrt().recip();
            let mut v = (voff[i] - vblock) as usize;
            let mut ti = 3 * (toff[i] - tblock) as usize;
            // The ring the first quad row starts from.
            let mut prev = match node.parent {
                Some(p) => last_ring(p.index()),
                None => voff[i],
            };
            let k_first = if root { 0 } else { 1 };
            for k in k_first..=lu {
                let t = k as f32 * inv_l;
                let (x, tan, r) = fr.get(i, k);
                let b = tan.cross(r);
                let radius = node.radius_at(t).max(radius_floor(x, len * inv_l, rd));
                let along = tan * slope;
                let (j2, w2) = if k == lu || root {
                    ([id, id], [1.0, 0.0])
                } else {
                    let p = node.parent.map_or(id, |p| p.0);
                    ([p, id], [1.0 - t, t])
                };
                let vcoord = v_start + bark_v(node.a0, node.a1, len, t);
                let ring = v..v + ru;
                out.joints[ring.clone()].fill(j2);
                out.weights[ring.clone()].fill(w2);
                for ((((&((c, s), u), p), n), uv), g) in seam
                    .iter()
                    .zip(&mut out.positions[ring.clone()])
                    .zip(&mut out.normals[ring.clone()])
                    .zip(&mut out.uvs[ring.clone()])
                    .zip(&mut out.tangents[ring])
                {
                    let dir = r * c + b * s;
                    *p = x + dir * radius;
                    *n = (dir - along) * inv_norm;
                    *uv = Vec2::new(u, vcoord);
                    // d dir / d angle: along +u, orthogonal to the normal.
                    *g = (b * c - r * s).extend(1.0);
                }
                if k > 0 {
                    let cur = vblock + v as u32;
                    quad_row(&mut out.indices[ti..ti + 6 * (ru - 1)], prev, cur, rd);
                    ti += 6 * (ru - 1);
                    prev = cur;
                }
                v += ru;
            }
            let last = prev;
            if root {
                let (x, tan, r) = fr.get(i, 0);
                let at = CapAt {
                    centre: x,
                    normal: -tan,
                    tangent: r,
                    v: v_start - CAP_V,
                };
                cap(&mut out, &mut v, &mut ti, vblock, voff[i], at, id, rd, true);
            }
            if node.children.is_empty() {
                let (x, tan, r) = fr.get(i, lu);
                let at = CapAt {
                    centre: x,
                    normal: tan,
                    tangent: r,
                    v: v_start + fr.dv_and_v0[i].0 + CAP_V,
                };
                cap(&mut out, &mut v, &mut ti, vblock, last, at, id, rd, false);
            }
        }
    });
}

/// The quads between two rings of `rd + 1` vertices (seam column included),
/// both counter-clockwise seen from the tube's tangent; shared with the
/// welded mesher.
#[inline]
pub(super) fn quad_row(out: &mut [u32], prev: u32, cur: u32, rd: u32) {
    for j in 0..rd {
        let j1 = j + 1;
        out[6 * j as usize..6 * j as usize + 6].copy_from_slice(&[
            prev + j,
            prev + j1,
            cur + j,
            prev + j1,
            cur + j1,
            cur + j,
        ]);
    }
}

/// Where a cap's centre vertex goes: position, normal, tangent (any unit
/// perpendicular of the normal), v.
pub(super) struct CapAt {
    pub centre: Vec3,
    pub normal: Vec3,
    pub tangent: Vec3,
    pub v: f32,
}

/// A cap: one centre vertex `at` (vertex `v` of the block starting at
/// `vblock`, u = 1/2) and a fan over the `rd + 1` points of `ring` (seam
/// column included), wound outward for a start cap (`start`) or an end cap;
/// shared with the welded mesher.
#[allow(clippy::too_many_arguments)]
pub(super) fn cap(
    out: &mut Slices<'_>,
    v: &mut usize,
    ti: &mut usize,
    vblock: u32,
    ring: u32,
    at: CapAt,
    id: u32,
    rd: u32,
    start: bool,
) {
    let c = vblock + *v as u32;
    let uv = Vec2::new(0.5, at.v);
    let g = at.tangent.extend(1.0);
    out.vertex(*v, at.centre, at.normal, uv, g, [id, id], [1.0, 0.0]);
    *v += 1;
    for j in 0..rd {
        let j1 = j + 1;
        let tri = if start {
            [c, ring + j1, ring + j]
        } else {
            [c, ring + j, ring + j1]
        };
        out.indices[*ti..*ti + 3].copy_from_slice(&tri);
        *ti += 3;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_branches() -> Skeleton {
        let mut sk = Skeleton::default();
        let a = sk.push(None, Vec3::ZERO, Vec3::Y, 0.2, 0.15);
        sk.push(Some(a), Vec3::Y, Vec3::new(0.5, 1.8, 0.0), 0.15, 0.1);
        sk.push(Some(a), Vec3::Y, Vec3::new(-0.5, 1.8, 0.2), 0.15, 0.1);
        sk
    }

    #[test]
    fn children_share_their_parents_last_ring() {
        let sk = two_branches();
        let (l, r) = (4u32, 5u32);
        let m = bark(&sk, l, r);
        // Root: (R + 1)(L + 1) ring vertices + cap; children: (R + 1) L + cap each.
        assert_eq!(m.vertex_count(), (5 * 6 + 1) + 2 * (4 * 6 + 1));
        // The first quad row of child 1 starts at the root's last ring.
        let root_last = (r + 1) * l;
        let child_first_tri = 2 * r * l + r; // after the root's quads and cap
        let t = &m.indices[3 * child_first_tri as usize..][..3];
        assert_eq!(&t[..2], &[root_last, root_last + 1]);
        let s = sections(&sk, l, r);
        for (a, b) in s[0].sections[4].ring.iter().zip(&s[1].sections[0].ring) {
            assert_eq!(a, b);
        }
        assert_eq!(s[1].sections[0].normal, s[0].sections[4].normal);
    }

    #[test]
    fn frames_are_orthonormal_and_normals_point_out() {
        let sk = two_branches();
        for b in sections(&sk, 6, 7) {
            for s in &b.sections {
                assert!((s.tangent.length() - 1.0).abs() < 1e-5);
                assert!((s.normal.length() - 1.0).abs() < 1e-5);
                assert!(s.tangent.dot(s.normal).abs() < 1e-5);
                assert!(((s.ring[0] - s.centre).normalize() - s.normal).length() < 1e-4);
            }
        }
        let m = bark(&sk, 6, 7);
        let s = sections(&sk, 6, 7);
        // Ring vertices of the root: normal within 90 degrees of the radial direction.
        for k in 0..=6 {
            let sec = &s[0].sections[k];
            for j in 0..7 {
                let v = k * 8 + j;
                let radial = m.positions[v] - sec.centre;
                assert!(m.normals[v].dot(radial) > 0.0);
                assert!((m.normals[v].length() - 1.0).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn parallel_frames_equal_sequential_frames() {
        use crate::lsystem::{derive, Mode, RewriteOptions};
        let g = crate::preset::get("small-tree").unwrap();
        for (it, mode) in [
            (11, Mode::Deterministic),
            (12, Mode::Stochastic { seed: 3 }),
        ] {
            let d = derive(&g, &RewriteOptions::new(it, mode)).unwrap();
            let sk =
                crate::turtle::interpret(&d.symbols, &crate::turtle::TurtleParams::of(&g)).unwrap();
            for sk in [sk.simplified(1e-4), sk] {
                assert!(
                    sk.len() >= 8192 && preorder_sizes(&sk).is_some(),
                    "{}",
                    sk.len()
                );
                let (a, b) = (frames(&sk, 4), frames_sequential(&sk, 4));
                assert!(a.samples == b.samples && a.dv_and_v0 == b.dv_and_v0);
            }
        }
    }

    #[test]
    fn v_is_the_integral_of_ds_over_the_circumference() {
        use std::f32::consts::TAU;
        // Constant radius: length over circumference.
        assert!((bark_v(0.5, 0.5, 2.0, 1.0) - 2.0 / (TAU * 0.5)).abs() < 1e-6);
        // A taper against the midpoint rule over 10,000 steps.
        let (a0, a1, len) = (0.3f32, 0.05f32, 1.7f32);
        let n = 10_000;
        let num: f64 = (0..n)
            .map(|k| {
                let s = (k as f64 + 0.5) / n as f64;
                let r = a0 as f64 + (a1 - a0) as f64 * s;
                len as f64 / n as f64 / (std::f64::consts::TAU * r)
            })
            .sum();
        assert!((bark_v(a0, a1, len, 1.0) as f64 - num).abs() < 1e-4 * num);
        // Needle-thin radii are floored, zero length gains nothing.
        assert!(bark_v(0.0, 0.0, 1.0, 1.0).is_finite());
        assert_eq!(bark_v(0.2, 0.1, 0.0, 1.0), 0.0);
        // Along a tree: each ring's v, the child's start is the parent's end.
        let sk = two_branches();
        let (l, r) = (4u32, 5u32);
        let m = bark(&sk, l, r);
        let root_end = m.uvs[((r + 1) * l) as usize].y;
        let n0 = &sk.nodes[0];
        assert!((root_end - bark_v(n0.a0, n0.a1, n0.length(), 1.0)).abs() < 1e-6);
        let child_ring1 = m.uvs[((r + 1) * (l + 1) + 1) as usize].y;
        let n1 = &sk.nodes[1];
        let want = root_end + bark_v(n1.a0, n1.a1, n1.length(), 0.25);
        assert!((child_ring1 - want).abs() < 1e-5, "{child_ring1} vs {want}");
    }

    #[test]
    fn ring_tangents_agree_with_the_generic_accumulation() {
        let sk = two_branches();
        let (l, r) = (6u32, 16u32);
        let m = bark(&sk, l, r);
        let generic = crate::mesh::tangents::from_uvs(&m);
        // Ring vertices of the root past its first ring (its cap's fan turns
        // the generic sum), each against its own frame.
        let rows = (r + 1) as usize..((r + 1) * l) as usize;
        for (v, (&a, &b)) in m
            .tangents
            .iter()
            .zip(&generic)
            .enumerate()
            .skip(rows.start)
            .take(rows.len())
        {
            assert!(
                a.truncate().dot(b.truncate()) > 0.98,
                "vertex {v}: {a} vs {b}"
            );
            assert_eq!(a.w, b.w);
            assert!(a.truncate().dot(m.normals[v]).abs() < 1e-5);
        }
    }

    #[test]
    fn skin_weights_follow_the_rule() {
        let sk = two_branches();
        let m = bark(&sk, 4, 3);
        // Root: every vertex weight 1 on node 0.
        for v in 0..(5 * 4 + 1) {
            assert_eq!((m.joints[v], m.weights[v]), ([0, 0], [1.0, 0.0]));
        }
        // Child 1's ring k=1 (t = 0.25): (parent 0, own 1), (0.75, 0.25).
        let v = 21;
        assert_eq!((m.joints[v], m.weights[v]), ([0, 1], [0.75, 0.25]));
        // Its t = 1 ring: own node.
        let v = 21 + 3 * 4;
        assert_eq!((m.joints[v], m.weights[v]), ([1, 1], [1.0, 0.0]));
    }
}
