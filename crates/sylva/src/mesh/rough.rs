//! The rough model (the assignment's `drawTreeRough`): one closed cylinder
//! per branch, from `p0` (radius `a0`) to `p1` (radius `a1`), all merged
//! into one bark mesh.
//!
//! Skeleton -> per-branch cylinders -> [`Mesh`]. Each cylinder has a ring of
//! `R + 1` vertices at each end (the seam column: `u = j / R`, the copies at
//! u = 0 and 1 share position and normal) and one centre vertex per cap:
//! `2 R + 4` vertices, `4 R` triangles, closed once the seam is welded.
//! Ring normals are the cone's, caps' centres point along the axis; v is
//! the continuous model's ([`super::hermite::bark_v`], continued from the
//! parent's end), tangents run along +u. Every vertex follows its own
//! branch's node with weight 1 (rigid cylinders).

use super::fill::{fill, prefix};
use super::hermite::{bark_v, radius_floor, ring_table, CAP_V};
use super::Mesh;
use crate::curve::any_perpendicular;
use crate::skeleton::Skeleton;
use glam::{Vec2, Vec3};

/// The rough bark mesh with `R = radial_divisions` (>= 3).
pub fn bark(sk: &Skeleton, radial_divisions: u32) -> Mesh {
    let mut mesh = Mesh::default();
    bark_into(sk, radial_divisions, &mut mesh);
    mesh
}

/// [`bark`] into `mesh`, reusing its allocations when they are large enough.
pub fn bark_into(sk: &Skeleton, radial_divisions: u32, mesh: &mut Mesh) {
    let rd = radial_divisions.max(3);
    let (per_v, per_t) = (2 * rd + 4, 4 * rd);
    let (voff, toff) = prefix(sk.len(), |_| (per_v, per_t));
    mesh.reset(voff[sk.len()] as usize, toff[sk.len()] as usize);
    let table = ring_table(rd);
    let inv_r = 1.0 / rd as f32;
    // Each node's v at its start: its parent's at its end (parents come first).
    let mut v_start = vec![0.0f32; sk.len()];
    for (i, n) in sk.nodes.iter().enumerate() {
        if let Some(p) = n.parent.filter(|p| p.index() < i) {
            let q = &sk.nodes[p.index()];
            v_start[i] = v_start[p.index()] + bark_v(q.a0, q.a1, q.length(), 1.0);
        }
    }
    fill(mesh, &voff, &toff, |items, mut out, vblock, tblock| {
        for i in items {
            let node = &sk.nodes[i];
            let id = i as u32;
            let axis = node.axis();
            let len = axis.length();
            let t = if len > 0.0 { axis / len } else { Vec3::Y };
            let r = any_perpendicular(t);
            let b = t.cross(r);
            let slope = if len > 0.0 {
                (node.a1 - node.a0) / len
            } else {
                0.0
            };
            let inv_norm = (1.0 + slope * slope).sqrt().recip();
            let a0 = node.a0.max(radius_floor(node.p0, len, rd));
            let a1 = node.a1.max(radius_floor(node.p1, len, rd));
            let v = (voff[i] - vblock) as usize;
            let base = voff[i];
            let ru = rd as usize + 1;
            let (ring0, ring1) = (base, base + rd + 1);
            let (c0, c1) = (base + 2 * rd + 2, base + 2 * rd + 3);
            let (v0, v1) = (v_start[i], v_start[i] + bark_v(node.a0, node.a1, len, 1.0));
            let w = ([id, id], [1.0, 0.0]);
            for j in 0..ru {
                let (c, s) = table[j % rd as usize];
                let dir = r * c + b * s;
                let n = (dir - t * slope) * inv_norm;
                let g = (b * c - r * s).extend(1.0);
                let u = j as f32 * inv_r;
                out.vertex(v + j, node.p0 + dir * a0, n, Vec2::new(u, v0), g, w.0, w.1);
                let p1 = node.p1 + dir * a1;
                out.vertex(v + ru + j, p1, n, Vec2::new(u, v1), g, w.0, w.1);
            }
            let g = r.extend(1.0);
            let uv0 = Vec2::new(0.5, v0 - CAP_V);
            out.vertex(v + 2 * ru, node.p0, -t, uv0, g, w.0, w.1);
            let uv1 = Vec2::new(0.5, v1 + CAP_V);
            out.vertex(v + 2 * ru + 1, node.p1, t, uv1, g, w.0, w.1);
            let tri = &mut out.indices[3 * (toff[i] - tblock) as usize..][..12 * rd as usize];
            for j in 0..rd {
                let j1 = j + 1;
                let q = &mut tri[12 * j as usize..12 * j as usize + 12];
                q.copy_from_slice(&[
                    ring0 + j,
                    ring0 + j1,
                    ring1 + j,
                    ring0 + j1,
                    ring1 + j1,
                    ring1 + j,
                    c0,
                    ring0 + j1,
                    ring0 + j,
                    c1,
                    ring1 + j,
                    ring1 + j1,
                ]);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinders_have_a_seam_and_carry_v_from_their_parent() {
        let mut sk = Skeleton::default();
        let a = sk.push(None, Vec3::ZERO, Vec3::Y, 0.2, 0.1);
        sk.push(Some(a), Vec3::Y, Vec3::new(0.3, 2.0, 0.0), 0.1, 0.05);
        let r = 6u32;
        let m = bark(&sk, r);
        let per = (2 * r + 4) as usize;
        assert_eq!(m.vertex_count(), 2 * per);
        let rep = crate::mesh::check::check(&m);
        assert_eq!((rep.boundary_edges, rep.seam_splits), (0, 8), "{rep:?}");
        // Seam copies: same position and normal, u = 0 and 1.
        assert_eq!(m.positions[0], m.positions[r as usize]);
        assert_eq!(m.normals[0], m.normals[r as usize]);
        assert_eq!((m.uvs[0].x, m.uvs[r as usize].x), (0.0, 1.0));
        // The child's first ring starts at the parent's end v.
        let n0 = &sk.nodes[0];
        let end = bark_v(n0.a0, n0.a1, n0.length(), 1.0);
        assert_eq!(m.uvs[(r + 1) as usize].y, end);
        assert_eq!(m.uvs[per].y, end);
        for (n, g) in m.normals.iter().zip(&m.tangents) {
            assert!(
                g.truncate().dot(*n).abs() < 1e-5 && (g.truncate().length() - 1.0).abs() < 1e-5
            );
        }
    }
}
