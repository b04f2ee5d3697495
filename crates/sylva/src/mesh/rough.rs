//! The rough model (the assignment's `drawTreeRough`): one closed cylinder
//! per branch, from `p0` (radius `a0`) to `p1` (radius `a1`), all merged
//! into one bark mesh.
//!
//! Skeleton -> per-branch cylinders -> [`Mesh`]. Each cylinder has a ring of
//! `R` vertices at each end and one centre vertex per cap: `2 R + 2`
//! vertices, `4 R` triangles, closed (every edge has two faces). Ring normals
//! are the cone's, caps' centres point along the axis. Every vertex follows
//! its own branch's node with weight 1 (rigid cylinders).

use super::fill::{fill, prefix};
use super::hermite::{radius_floor, ring_table};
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
    let (per_v, per_t) = (2 * rd + 2, 4 * rd);
    let (voff, toff) = prefix(sk.len(), |_| (per_v, per_t));
    mesh.reset(voff[sk.len()] as usize, toff[sk.len()] as usize);
    let table = ring_table(rd);
    let inv_r = 1.0 / rd as f32;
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
            let (ring0, ring1, c0, c1) = (base, base + rd, base + 2 * rd, base + 2 * rd + 1);
            let w = ([id, id], [1.0, 0.0]);
            for (j, &(c, s)) in table.iter().enumerate() {
                let dir = r * c + b * s;
                let n = (dir - t * slope) * inv_norm;
                let u = j as f32 * inv_r;
                out.vertex(v + j, node.p0 + dir * a0, n, Vec2::new(u, 0.0), w.0, w.1);
                out.vertex(
                    v + rd as usize + j,
                    node.p1 + dir * a1,
                    n,
                    Vec2::new(u, 1.0),
                    w.0,
                    w.1,
                );
            }
            out.vertex(
                v + 2 * rd as usize,
                node.p0,
                -t,
                Vec2::new(0.5, 0.0),
                w.0,
                w.1,
            );
            out.vertex(
                v + 2 * rd as usize + 1,
                node.p1,
                t,
                Vec2::new(0.5, 1.0),
                w.0,
                w.1,
            );
            let tri = &mut out.indices[3 * (toff[i] - tblock) as usize..][..12 * rd as usize];
            for j in 0..rd {
                let j1 = if j + 1 == rd { 0 } else { j + 1 };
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
