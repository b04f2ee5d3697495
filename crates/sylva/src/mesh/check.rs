//! Mesh checks: the defects a closed, consistently wound triangle mesh must
//! not have, counted. Used by the tests of every model and by `sylva check`
//! on files read back by [`crate::export`].
//!
//! Edges are undirected index pairs; an edge used by one face is a boundary
//! edge, by more than two a non-manifold edge. A used edge whose faces all
//! run it in the same direction is inconsistently wound (two neighbours that
//! face opposite ways). Duplicate faces have the same three indices in any
//! order; degenerate faces have a repeated index or (nearly) zero area.
//!
//! Topology is judged on positions welded within `1e-6` ([`weld`]): a seam
//! split (vertices at one position whose uvs are a whole number of periods
//! apart, as a bark ring's seam column makes) is one vertex for the edges
//! and faces, and is counted apart from a real duplicate (a distinct vertex
//! at the same position: the same uv, another uv, or no uvs), which is not
//! welded.

use super::Mesh;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;

/// Distance under which two vertices are duplicates.
pub const DUPLICATE_DISTANCE: f32 = 1e-6;

/// The counts of each defect in one mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CheckReport {
    /// Vertices.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Indices past the last vertex (such triangles are skipped by the other checks).
    pub bad_indices: usize,
    /// Non-finite positions, normals, uvs or weights (count of vertices).
    pub non_finite: usize,
    /// Edges used by one face.
    pub boundary_edges: usize,
    /// Edges used by more than two faces.
    pub non_manifold_edges: usize,
    /// Edges whose faces all run them the same way.
    pub inconsistent_edges: usize,
    /// Faces whose index set repeats an earlier face's.
    pub duplicate_faces: usize,
    /// Faces with a repeated index or zero area.
    pub degenerate_faces: usize,
    /// Vertices within [`DUPLICATE_DISTANCE`] of a vertex that is not their seam twin.
    pub duplicate_vertices: usize,
    /// Vertices welded to another of a different uv (seam splits, not defects).
    pub seam_splits: usize,
}

impl CheckReport {
    /// True when the mesh is a closed, manifold, consistently wound surface
    /// without duplicate or degenerate faces or duplicate vertices.
    pub fn is_clean_closed(&self) -> bool {
        self.bad_indices == 0
            && self.non_finite == 0
            && self.boundary_edges == 0
            && self.non_manifold_edges == 0
            && self.inconsistent_edges == 0
            && self.duplicate_faces == 0
            && self.degenerate_faces == 0
            && self.duplicate_vertices == 0
    }
}

/// Runs every check on `mesh`, its topology on its seams welded (normals,
/// uvs, tangents and weights are checked for finiteness when present).
pub fn check(mesh: &Mesh) -> CheckReport {
    let w = weld(&mesh.positions, uvs_of(mesh), DUPLICATE_DISTANCE);
    let mut r = check_welded(&mesh.positions, &w.apply(&mesh.indices), &w);
    let bad_vertex = |i: usize| {
        !mesh.positions[i].is_finite()
            || mesh.normals.get(i).is_some_and(|n| !n.is_finite())
            || mesh.uvs.get(i).is_some_and(|u| !u.is_finite())
            || mesh.tangents.get(i).is_some_and(|t| !t.is_finite())
            || mesh
                .weights
                .get(i)
                .is_some_and(|w| !(w[0].is_finite() && w[1].is_finite()))
    };
    r.non_finite = (0..mesh.positions.len()).filter(|&i| bad_vertex(i)).count();
    r
}

/// The mesh's uvs when it has one per vertex.
fn uvs_of(mesh: &Mesh) -> Option<&[Vec2]> {
    (mesh.uvs.len() == mesh.positions.len()).then_some(&mesh.uvs[..])
}

/// [`solid`] of `mesh` with its seams welded as [`check`] welds them
/// (`base` its [`check`] report).
pub fn solid_of(mesh: &Mesh, base: &CheckReport) -> SolidReport {
    let w = weld(&mesh.positions, uvs_of(mesh), DUPLICATE_DISTANCE);
    solid(&mesh.positions, &w.apply(&mesh.indices), base)
}

/// How a mesh's vertices weld for the topology checks.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Weld {
    /// Per vertex, the vertex that stands for it (the smallest index welded with it).
    pub map: Vec<u32>,
    /// Vertices within the distance of one that stays apart (real duplicates), in index order.
    pub duplicates: Vec<u32>,
    /// Vertices welded with at least one other (seam splits).
    pub seam_splits: usize,
}

impl Weld {
    /// `indices` with every vertex replaced by the one that stands for it
    /// (indices past the vertices kept as they are).
    pub fn apply(&self, indices: &[u32]) -> Vec<u32> {
        indices
            .iter()
            .map(|&i| self.map.get(i as usize).copied().unwrap_or(i))
            .collect()
    }
}

/// How far apart two uvs may be and still count as equal (or a whole
/// number of periods apart): f32 resolution of v values in the thousands.
pub const UV_TOLERANCE: f32 = 1e-3;

/// Welds the vertices within `eps` of each other that are one vertex split
/// along a seam: at one position, uvs a whole number of periods apart (a
/// wrapped texture, as a bark ring's u = 0 and u = 1 copies). Vertices there
/// with the same uv (all of them without `uvs`) or with uvs that are not a
/// wrap apart are distinct vertices that coincide: they stay apart, and
/// every vertex of a position that still holds several vertices after
/// welding is listed as a duplicate. A position with `k` coinciding copies
/// of a seam (coinciding branches) is welded copy by copy: the `n`-th vertex
/// (in index order) of each uv welds with the `n`-th of the others.
pub fn weld(positions: &[Vec3], uvs: Option<&[Vec2]>, eps: f32) -> Weld {
    let nv = positions.len();
    let mut map: Vec<u32> = (0..nv as u32).collect();
    let mut w = Weld::default();
    let near = near_pairs(positions, eps);
    // Clusters: union-find over the pairs.
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    let mut root: Vec<u32> = (0..nv as u32).collect();
    for &(a, b) in &near {
        let (ra, rb) = (find(&mut root, a), find(&mut root, b));
        if ra != rb {
            root[ra.max(rb) as usize] = ra.min(rb);
        }
    }
    let mut clusters: HashMap<u32, Vec<u32>> = HashMap::new();
    for &(a, b) in &near {
        for v in [a, b] {
            let r = find(&mut root, v);
            clusters.entry(r).or_default().push(v);
        }
    }
    let mut clusters: Vec<Vec<u32>> = clusters.into_values().collect();
    clusters.sort_unstable_by_key(|c| c.iter().copied().min());
    // Uvs that differ by whole periods (a wrap) or not at all, within UV_TOLERANCE.
    let whole = |d: Vec2| (d - d.round()).abs().max_element() <= UV_TOLERANCE;
    let uv_of = |k: u32| uvs.map_or(Vec2::ZERO, |uv| uv[k as usize]);
    for mut c in clusters {
        c.sort_unstable();
        c.dedup();
        // Wraps: vertices whose uvs differ by whole periods; in each, classes
        // of one uv (index order, ordered by first member).
        let mut wraps: Vec<Vec<Vec<u32>>> = Vec::new();
        for &v in &c {
            let uv = uv_of(v);
            match wraps.iter_mut().find(|wr| whole(uv_of(wr[0][0]) - uv)) {
                Some(wr) => match wr
                    .iter_mut()
                    .find(|cl| (uv_of(cl[0]) - uv).abs().max_element() <= UV_TOLERANCE)
                {
                    Some(cl) => cl.push(v),
                    None => wr.push(vec![v]),
                },
                None => wraps.push(vec![vec![v]]),
            }
        }
        let mut groups = 0;
        for classes in &wraps {
            // The n-th vertex of each uv welds with the n-th of the others.
            let deepest = classes.iter().map(Vec::len).max().unwrap_or(0);
            for n in 0..deepest {
                let group: Vec<u32> = classes.iter().filter_map(|cl| cl.get(n).copied()).collect();
                groups += 1;
                if group.len() > 1 {
                    let first = group.iter().copied().min().unwrap_or(group[0]);
                    for &v in &group {
                        map[v as usize] = first;
                    }
                    w.seam_splits += group.len();
                }
            }
        }
        // Still more than one vertex there after welding: all are duplicates.
        if groups > 1 {
            w.duplicates.extend_from_slice(&c);
        }
    }
    w.duplicates.sort_unstable();
    w.map = map;
    w
}

/// The checks that need only positions and indices (`non_finite` counts
/// non-finite positions). Without uvs nothing is welded: every coinciding
/// vertex is a duplicate.
pub fn check_triangles(positions: &[Vec3], indices: &[u32]) -> CheckReport {
    let w = weld(positions, None, DUPLICATE_DISTANCE);
    check_welded(positions, indices, &w)
}

/// [`check_triangles`] on indices already welded by `w`.
fn check_welded(positions: &[Vec3], indices: &[u32], w: &Weld) -> CheckReport {
    let nv = positions.len();
    let mut r = CheckReport {
        vertices: nv,
        triangles: indices.len() / 3,
        non_finite: positions.iter().filter(|p| !p.is_finite()).count(),
        ..CheckReport::default()
    };
    let tris: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .filter(|t| t.iter().all(|&i| (i as usize) < nv))
        .collect();
    r.bad_indices = r.triangles - tris.len();

    // Degenerate: a repeated index, or twice the area below f32 resolution of
    // the longest edge squared (a needle or a collapsed triangle).
    r.degenerate_faces = tris
        .par_iter()
        .filter(|&&[a, b, c]| {
            if a == b || b == c || a == c {
                return true;
            }
            let (pa, pb, pc) = (
                positions[a as usize],
                positions[b as usize],
                positions[c as usize],
            );
            let (e0, e1, e2) = (pb - pa, pc - pb, pa - pc);
            let longest = e0
                .length_squared()
                .max(e1.length_squared())
                .max(e2.length_squared());
            let cross = e0.cross(pc - pa).length();
            let limit = f32::EPSILON * longest;
            // NaN (non-finite positions) counts as degenerate.
            cross.is_nan() || limit.is_nan() || cross <= limit
        })
        .count();

    // Duplicate faces: sorted index triples.
    let mut sorted: Vec<[u32; 3]> = tris
        .iter()
        .map(|t| {
            let mut s = *t;
            s.sort_unstable();
            s
        })
        .collect();
    sorted.par_sort_unstable();
    r.duplicate_faces = sorted.windows(2).filter(|w| w[0] == w[1]).count();
    drop(sorted);

    // Edges: (min, max, direction) packed in a u128-free way: sort pairs.
    let mut edges: Vec<(u64, bool)> = Vec::with_capacity(tris.len() * 3);
    for t in &tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if a == b {
                continue;
            }
            let (lo, hi, fwd) = if a < b { (a, b, true) } else { (b, a, false) };
            edges.push(((lo as u64) << 32 | hi as u64, fwd));
        }
    }
    edges.par_sort_unstable();
    let mut i = 0;
    while i < edges.len() {
        let key = edges[i].0;
        let mut j = i;
        let mut fwd = 0usize;
        while j < edges.len() && edges[j].0 == key {
            fwd += edges[j].1 as usize;
            j += 1;
        }
        let uses = j - i;
        match uses {
            1 => r.boundary_edges += 1,
            2 => {}
            _ => r.non_manifold_edges += 1,
        }
        if uses >= 2 && (fwd == 0 || fwd == uses) {
            r.inconsistent_edges += 1;
        }
        i = j;
    }
    drop(edges);

    r.duplicate_vertices = w.duplicates.len();
    r.seam_splits = w.seam_splits;
    r
}

/// Number of (finite) vertices within `eps` of another vertex.
pub fn duplicate_vertices(positions: &[Vec3], eps: f32) -> usize {
    duplicate_vertex_list(positions, eps).len()
}

/// The (finite) vertices within `eps` of another vertex, in index order.
pub fn duplicate_vertex_list(positions: &[Vec3], eps: f32) -> Vec<u32> {
    let mut v: Vec<u32> = near_pairs(positions, eps)
        .into_iter()
        .flat_map(|(a, b)| [a, b])
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The pairs `(a, b)`, `a < b`, of (finite) vertices within `eps` of each
/// other: a grid of cells of side `eps`, each vertex compared with the 27
/// cells around it.
fn near_pairs(positions: &[Vec3], eps: f32) -> Vec<(u32, u32)> {
    let cell = |p: Vec3| -> Option<[i64; 3]> {
        let q = (p / eps).floor();
        (q.is_finite() && q.abs().max_element() < 1e18)
            .then_some([q.x as i64, q.y as i64, q.z as i64])
    };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(positions.len());
    for (i, &p) in positions.iter().enumerate() {
        if let Some(c) = cell(p) {
            grid.entry(c).or_default().push(i as u32);
        }
    }
    let eps2 = eps * eps;
    positions
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, &p)| {
            let mut out = Vec::new();
            if let Some(c) = cell(p) {
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                                continue;
                            };
                            out.extend(
                                list.iter()
                                    .filter(|&&k| {
                                        (k as usize) > i
                                            && (positions[k as usize] - p).length_squared() <= eps2
                                    })
                                    .map(|&k| (i as u32, k)),
                            );
                        }
                    }
                }
            }
            out.into_iter()
        })
        .collect()
}

/// What a closed solid needs beyond [`CheckReport`]: the surface's topology,
/// its volume and whether it passes through itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SolidReport {
    /// `V - E + F` over the vertices and edges that faces use (2 per closed
    /// sphere-like component).
    pub euler_characteristic: i64,
    /// Connected components (faces joined by shared vertices).
    pub components: usize,
    /// Vertices whose faces do not form one fan closed around them.
    pub non_manifold_vertices: usize,
    /// Pairs of faces that intersect without sharing a vertex
    /// ([`super::intersect`]).
    pub self_intersecting_pairs: usize,
    /// Signed volume enclosed (positive when faces wind outward).
    pub volume: f64,
    /// True when the mesh is a closed, consistently oriented 2-manifold: every
    /// edge in exactly two faces running it both ways, every vertex a single
    /// closed fan, and no bad index.
    pub closed_manifold: bool,
}

/// Topology, volume and self-intersections of `positions` / `indices`;
/// `base` is their [`check_triangles`] report (its edge counts are reused).
pub fn solid(positions: &[Vec3], indices: &[u32], base: &CheckReport) -> SolidReport {
    let nv = positions.len();
    let tris: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .filter(|t| t.iter().all(|&i| (i as usize) < nv))
        .collect();
    // Union-find over vertices joined by faces.
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    let mut used = vec![false; nv];
    for t in &tris {
        for &v in t {
            used[v as usize] = true;
        }
        let r0 = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let r = find(&mut parent, v);
            if r != r0 {
                parent[r as usize] = r0;
            }
        }
    }
    let mut components = 0;
    for v in 0..nv as u32 {
        if used[v as usize] && find(&mut parent, v) == v {
            components += 1;
        }
    }
    let used_vertices = used.iter().filter(|&&u| u).count() as i64;
    // Edges: each used edge once.
    let mut edges: Vec<u64> = tris
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .filter(|(a, b)| a != b)
        .map(|(a, b)| (a.min(b) as u64) << 32 | a.max(b) as u64)
        .collect();
    edges.par_sort_unstable();
    edges.dedup();
    let euler_characteristic = used_vertices - edges.len() as i64 + tris.len() as i64;
    drop(edges);
    let non_manifold_vertices = non_manifold_vertices(&tris);
    let volume = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize].as_dvec3());
            a.dot(b.cross(c))
        })
        .sum::<f64>()
        / 6.0;
    let self_intersecting_pairs = super::intersect::count_self_intersections(positions, indices);
    SolidReport {
        euler_characteristic,
        components,
        non_manifold_vertices,
        self_intersecting_pairs,
        volume,
        closed_manifold: base.bad_indices == 0
            && base.boundary_edges == 0
            && base.non_manifold_edges == 0
            && base.inconsistent_edges == 0
            && non_manifold_vertices == 0
            && !tris.is_empty(),
    }
}

/// Vertices whose faces are not one closed fan: around each vertex `v`, the
/// faces `(v, b, c)` give link edges `b -> c`; they must chain into a single
/// cycle through every link vertex.
fn non_manifold_vertices(tris: &[[u32; 3]]) -> usize {
    let mut corners: Vec<(u32, u32, u32)> = tris
        .iter()
        .flat_map(|&[a, b, c]| [(a, b, c), (b, c, a), (c, a, b)])
        .collect();
    corners.par_sort_unstable();
    corners
        .par_chunk_by(|x, y| x.0 == y.0)
        .filter(|fan| {
            // Link edges sorted by their start: follow next links from the first.
            let n = fan.len();
            let starts_unique = fan.windows(2).all(|w| w[0].1 != w[1].1);
            if !starts_unique {
                return true;
            }
            let next = |b: u32| fan.binary_search_by_key(&b, |c| c.1).ok().map(|k| fan[k].2);
            let first = fan[0].1;
            let mut at = first;
            for step in 1..=n {
                match next(at) {
                    Some(c) => at = c,
                    None => return true,
                }
                if at == first {
                    return step != n;
                }
            }
            true
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> (Vec<Vec3>, Vec<u32>) {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        // Counter-clockwise seen from outside.
        let i = vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];
        (p, i)
    }

    #[test]
    fn a_tetrahedron_is_clean_and_closed() {
        let (p, i) = tetra();
        let r = check_triangles(&p, &i);
        assert!(r.is_clean_closed(), "{r:?}");
        assert_eq!((r.vertices, r.triangles), (4, 4));
    }

    #[test]
    fn each_defect_is_counted() {
        let (p, mut i) = tetra();
        // Flip one face: its three edges become inconsistent.
        i.swap(0, 1);
        let r = check_triangles(&p, &i);
        assert_eq!(r.inconsistent_edges, 3, "{r:?}");
        // Drop a face: three boundary edges.
        let (p, i) = tetra();
        let r = check_triangles(&p, &i[..9]);
        assert_eq!(r.boundary_edges, 3);
        // Repeat a face: duplicate, and its edges get three faces.
        let mut j = i.clone();
        j.extend_from_slice(&[2, 1, 0]);
        let r = check_triangles(&p, &j);
        assert_eq!((r.duplicate_faces, r.non_manifold_edges), (1, 3));
        // A degenerate face and a bad index.
        let mut j = i.clone();
        j.extend_from_slice(&[0, 0, 1, 0, 1, 9]);
        let r = check_triangles(&p, &j);
        assert_eq!((r.degenerate_faces, r.bad_indices), (1, 1));
        let mut q = p.clone();
        q.push(Vec3::new(0.5, 0.5, 0.5));
        q.push(Vec3::new(0.5, 0.5, 0.5 + 5e-7));
        q.push(Vec3::new(f32::NAN, 0.0, 0.0));
        let mut j = i.clone();
        j.extend_from_slice(&[0, 1, 4]);
        let r = check_triangles(&q, &j);
        assert_eq!((r.duplicate_vertices, r.non_finite), (2, 1));
        // Collinear points: zero area.
        let q = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert_eq!(check_triangles(&q, &[0, 1, 2]).degenerate_faces, 1);
    }

    #[test]
    fn seam_splits_are_welded_and_coinciding_branches_are_not() {
        use crate::skeleton::Skeleton;
        let (l, r) = (3, 5);
        let mut sk = Skeleton::default();
        let a = sk.push(None, Vec3::ZERO, Vec3::Y, 0.2, 0.1);
        let m = crate::mesh::hermite::bark(&sk, l, r);
        let rep = check(&m);
        assert!(rep.is_clean_closed(), "{rep:?}");
        assert_eq!(rep.seam_splits, 2 * (l as usize + 1));
        let s = solid_of(&m, &rep);
        assert!(s.closed_manifold && s.euler_characteristic == 2 && s.components == 1);
        // Without uvs the seam copies are duplicates and the seam an open
        // cut: both sides of each quad row and of each cap's fan.
        let bare = check_triangles(&m.positions, &m.indices);
        assert_eq!(bare.duplicate_vertices, 2 * (l as usize + 1));
        assert_eq!(bare.boundary_edges, 2 * l as usize + 4);
        // Two coinciding children: each seam welds with its own twin only.
        sk.push(Some(a), Vec3::Y, Vec3::new(0.3, 2.0, 0.0), 0.1, 0.05);
        sk.push(Some(a), Vec3::Y, Vec3::new(0.3, 2.0, 0.0), 0.1, 0.05);
        let m = crate::mesh::hermite::bark(&sk, l, r);
        let rep = check(&m);
        assert_eq!((rep.boundary_edges, rep.duplicate_faces), (0, 0), "{rep:?}");
        assert_eq!(
            rep.non_manifold_edges, r as usize,
            "only the shared ring: {rep:?}"
        );
        assert!(rep.duplicate_vertices > 0);
    }

    #[test]
    fn solids_report_topology_volume_and_intersections() {
        let (p, i) = tetra();
        let base = check_triangles(&p, &i);
        let s = solid(&p, &i, &base);
        assert_eq!((s.euler_characteristic, s.components), (2, 1));
        assert!(
            s.closed_manifold && s.non_manifold_vertices == 0 && s.self_intersecting_pairs == 0
        );
        assert!((s.volume - 1.0 / 6.0).abs() < 1e-12);
        // Two tetrahedra sharing one vertex: edges fine, that vertex pinched.
        let mut q = p.clone();
        q.extend([
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(0.0, 0.0, -1.0),
        ]);
        let mut j = i.clone();
        // Vertex 0 shared; the mirrored tetrahedron (0, 4, 5, 6) wound outward.
        j.extend_from_slice(&[0, 4, 5, 0, 5, 6, 0, 6, 4, 4, 6, 5]);
        let base = check_triangles(&q, &j);
        let s = solid(&q, &j, &base);
        assert_eq!(s.non_manifold_vertices, 1, "{s:?}");
        assert!(!s.closed_manifold);
        assert_eq!(s.components, 1);
        // Inverted winding: negative volume.
        let flipped: Vec<u32> = i.chunks(3).flat_map(|t| [t[0], t[2], t[1]]).collect();
        let s = solid(&p, &flipped, &check_triangles(&p, &flipped));
        assert!(s.volume < 0.0);
    }
}
