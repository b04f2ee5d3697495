//! The welded model: the continuous model's tubes joined at every branch
//! point by one hub, so the whole bark of a tree is one closed, consistently
//! oriented 2-manifold (every edge in two faces, one sphere-like component
//! per root).
//!
//! Skeleton -> `plan` (tubes, hubs, ports, collars; zero-length branches
//! skipped, branches equal to a sibling welded into it, forks within a few
//! radii of a branch point taken into its hub, coincident ports pulled
//! apart) -> `hull` (each hub's triangles) -> [`Mesh`], filled in
//! parallel. A node with one child continues into it through a shared ring,
//! as in [`crate::mesh::hermite`]; a node with several children owns a hub:
//! a sphere around its end. Its tube ends at a ring short of the end, each
//! child's starts at a ring of its own, straight along its axis; from each
//! such tube ring a fillet of `K` rings flares out to a hub ring on the
//! sphere, met tangentially, and the hub's triangles join the hub rings and
//! filler points on the sphere between them.
//!
//! Vertex layout, node by node in id order: the tube's first ring (unless it
//! continues its parent's last ring), its rings `1..=L` (with a hub, ring `L`
//! is the parent's tube ring), then the hub's: the parent port's fillet and
//! hub ring, each child port's tube ring, fillet and hub ring, the filler
//! points; a root's start-cap centre, a terminal's end-cap centre. Every ring
//! has `R + 1` vertices, the seam column of [`crate::mesh::hermite`] (same u,
//! v and tangent rules; along a fillet v runs by arc length); a hub joins the
//! hub rings' first `R` vertices, so its triangles take their uvs from the
//! rings they touch (no seam inside a hub; a filler point takes its nearest
//! port's, u by its angle around that port's axis). Normals are the
//! fillet's and, on the sphere, the sphere's, so they are continuous across
//! every seam. Triangles: the tube's quads, the fillets' quads, the caps,
//! the hub. Skinning: tube rings follow (parent, own node) with weights
//! `(1 - s, s)`, `s` the fraction along the node (a root's rings and every
//! `s = 1` ring their own node alone); a child's fillet rings follow
//! (parent, child) by their own fraction, a filler point its nearest port's
//! hub ring, so the hub blends from the parent into each child.

pub(crate) mod hull;
pub(crate) mod plan;

pub use plan::WeldReport;

use super::fill::{fill, prefix, Slices};
use super::hermite::{bark_v, cap, quad_row, CapAt, CAP_V};
use super::Mesh;
use crate::curve::rmf_step;
use crate::skeleton::Skeleton;
use glam::{DVec3, Vec2};
use plan::{
    along_node, fillet, golden_turn, hub_rings_offset, node_counts, port_rings, ring_radius,
    ring_sample, tube_slope, Plan, Start,
};

/// Vertex and triangle counts of the welded bark of `sk` (what
/// [`bark_into`] makes), with the plan's report.
pub fn counts(
    sk: &Skeleton,
    length_divisions: u32,
    radial_divisions: u32,
) -> (u64, u64, WeldReport) {
    let plan = Plan::new(sk, length_divisions.max(1), radial_divisions.max(3));
    let (mut v, mut t) = (0u64, 0u64);
    for i in 0..sk.len() {
        let (a, b) = node_counts(&plan, i);
        v += a as u64;
        t += b as u64;
    }
    (v, t, plan.report)
}

/// The welded bark mesh (`L` length and `R` radial divisions) and what was
/// done with the skeleton's hard parts.
pub fn bark(sk: &Skeleton, length_divisions: u32, radial_divisions: u32) -> (Mesh, WeldReport) {
    let mut mesh = Mesh::default();
    let report = bark_into(sk, length_divisions, radial_divisions, &mut mesh);
    (mesh, report)
}

/// [`bark`] into `mesh`, reusing its allocations when they are large enough.
pub fn bark_into(
    sk: &Skeleton,
    length_divisions: u32,
    radial_divisions: u32,
    mesh: &mut Mesh,
) -> WeldReport {
    let (l, rd) = (length_divisions.max(1), radial_divisions.max(3));
    let plan = Plan::new(sk, l, rd);
    let (voff, toff) = prefix(sk.len(), |i| node_counts(&plan, i));
    mesh.reset(voff[sk.len()] as usize, toff[sk.len()] as usize);
    let table = super::hermite::ring_table(rd);
    let failed = std::sync::atomic::AtomicUsize::new(0);
    let ctx = Ctx {
        sk,
        plan: &plan,
        voff: &voff,
        toff: &toff,
        table: &table,
    };
    fill(mesh, &voff, &toff, |items, mut out, vblock, tblock| {
        let mut bufs = HubBuffers::default();
        for i in items {
            if !ctx.node(i, &mut out, vblock, tblock, &mut bufs) {
                failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        }
    });
    let mut report = plan.report;
    report.failed_hubs = failed.into_inner();
    report
}

/// A worker's reusable buffers for its hubs.
#[derive(Default)]
struct HubBuffers {
    /// Mesh vertices of every port's ring.
    verts: Vec<u32>,
    /// Their directions from the hub's centre.
    points: Vec<DVec3>,
    tris: Vec<[u32; 3]>,
    /// First points of the hub's filler groups (set by `hub_rings`, read by
    /// `hub_faces`).
    groups: Vec<u32>,
    /// Per port of the hub being written: its hub ring's skin and uv v.
    ports: Vec<([u32; 2], [f32; 2], f32)>,
    hull: hull::Scratch,
}

/// What every node's filling reads.
struct Ctx<'a> {
    sk: &'a Skeleton,
    plan: &'a Plan,
    voff: &'a [u32],
    toff: &'a [u32],
    table: &'a [(f32, f32)],
}

impl Ctx<'_> {
    /// First vertex of ring `k` of node `i`'s tube.
    fn ring_index(&self, i: usize, k: u32) -> u32 {
        let (l, r) = (self.plan.l, self.plan.r);
        let tube = self.plan.tubes[i].as_ref().expect("a tube");
        if k == 0 {
            match tube.start {
                Start::Shared(p) => return self.ring_index(p as usize, l),
                Start::Hub { owner, port } => {
                    let h = &self.plan.hubs[self.plan.hub_of[owner as usize].unwrap() as usize];
                    return self.port_ring(owner as usize, h, port - h.first, 0);
                }
                Start::Cap => return self.voff[i],
            }
        }
        let own_first = (tube.start == Start::Cap) as u32;
        self.voff[i] + (r + 1) * (k - 1 + own_first)
    }

    /// First vertex of ring `j` of the fillet of port `q` (0 is the parent's,
    /// when there is one) of hub `h`, owned by node `owner`.
    fn port_ring(&self, owner: usize, h: &plan::Hub, q: u32, j: u32) -> u32 {
        let (l, r, k) = (self.plan.l, self.plan.r, self.plan.k);
        if h.has_parent && q == 0 {
            if j == 0 {
                return self.ring_index(owner, l);
            }
            return self.voff[owner] + hub_rings_offset(self.plan, owner) + (r + 1) * (j - 1);
        }
        let before = h.has_parent as u32 * (k + 1) + (q - h.has_parent as u32) * (k + 2);
        self.voff[owner] + hub_rings_offset(self.plan, owner) + (r + 1) * (before + j)
    }

    /// Fills node `i` (its tube, caps and hub); false if its hub failed.
    fn node(
        &self,
        i: usize,
        out: &mut Slices<'_>,
        vblock: u32,
        tblock: u32,
        bufs: &mut HubBuffers,
    ) -> bool {
        let (l, rd) = (self.plan.l, self.plan.r);
        let ru = rd as usize + 1;
        let sk = self.sk;
        let node = &sk.nodes[i];
        let id = i as u32;
        let mut v = (self.voff[i] - vblock) as usize;
        let mut ti = 3 * (self.toff[i] - tblock) as usize;
        let inv_r = 1.0 / rd as f32;
        if let Some(tube) = &self.plan.tubes[i] {
            let len = node.length();
            let axis = node.axis();
            let slope = tube_slope(sk, i, tube);
            let inv_norm = (1.0 + slope * slope).sqrt().recip();
            let root_like = tube.start == Start::Cap && node.parent.is_none();
            let parent = node.parent.map_or(id, |p| p.0);
            let (mut x, mut t) = ring_sample(tube, node.p1, axis, 0, l);
            let mut r = tube.n0;
            let mut prev = self.ring_index(i, 0);
            let first_ring = prev;
            let k_first = if matches!(tube.start, Start::Cap) {
                0
            } else {
                1
            };
            for k in 0..=l {
                if k > 0 {
                    let (x1, t1) = ring_sample(tube, node.p1, axis, k, l);
                    r = rmf_step(x, t, r, x1, t1);
                    (x, t) = (x1, t1);
                }
                if k < k_first {
                    continue;
                }
                let s = tube.s0 + (tube.s1 - tube.s0) * k as f32 / l as f32;
                let radius = ring_radius(sk, i, tube, k, l, x, rd);
                let b = t.cross(r);
                let along = t * slope;
                let (j2, w2) = if root_like || s >= 1.0 {
                    ([id, id], [1.0, 0.0])
                } else {
                    ([parent, id], [1.0 - s, s])
                };
                let vcoord = tube.v_start + bark_v(node.a0, node.a1, len, s);
                for j in 0..ru {
                    let (c, sn) = self.table[j % rd as usize];
                    let dir = r * c + b * sn;
                    out.vertex(
                        v + j,
                        x + dir * radius,
                        (dir - along) * inv_norm,
                        Vec2::new(j as f32 * inv_r, vcoord),
                        (b * c - r * sn).extend(1.0),
                        j2,
                        w2,
                    );
                }
                let cur = vblock + v as u32;
                if k > 0 {
                    quad_row(&mut out.indices[ti..ti + 6 * rd as usize], prev, cur, rd);
                    ti += 6 * rd as usize;
                }
                prev = cur;
                v += ru;
            }
            let last = prev;
            if let Some(h) = self.plan.hub_of[i] {
                // The hub's fillets come right after the tube's rings.
                v = self.hub_rings(h as usize, v, out, vblock, &mut ti, bufs);
            }
            // A cap's centre stands off its ring's plane by a hair that
            // differs from node to node, so branches whose tips meet (fern-2d's
            // overlapping fronds) never share a point: an STL, welded by
            // position, would make it a non-manifold vertex.
            // (a thousandth of the radius, and for a hair-thin tip at least
            // a few units in the last place of its position and the
            // checkers' 1e-6 welding tolerance)
            let bulge = |radius: f32, x: glam::Vec3| {
                let least = 2e-6 + 4e-6 * x.abs().max_element();
                (radius * 1e-3).max(least) * (1.0 + golden_turn(id as usize))
            };
            if tube.start == Start::Cap {
                let (x0, t0) = ring_sample(tube, node.p1, axis, 0, l);
                let r0 = ring_radius(sk, i, tube, 0, l, x0, rd);
                let at = CapAt {
                    centre: x0 - t0 * bulge(r0, x0),
                    normal: -t0,
                    tangent: tube.n0,
                    v: tube.v_start + bark_v(node.a0, node.a1, len, tube.s0) - CAP_V,
                };
                cap(out, &mut v, &mut ti, vblock, first_ring, at, id, rd, true);
            }
            if tube.end_cap {
                let (x1, t1) = ring_sample(tube, node.p1, axis, l, l);
                let r1 = ring_radius(sk, i, tube, l, l, x1, rd);
                let at = CapAt {
                    centre: x1 + t1 * bulge(r1, x1),
                    normal: t1,
                    tangent: r,
                    v: tube.v_start + bark_v(node.a0, node.a1, len, tube.s1) + CAP_V,
                };
                cap(out, &mut v, &mut ti, vblock, last, at, id, rd, false);
            }
        } else if let Some(h) = self.plan.hub_of[i] {
            v = self.hub_rings(h as usize, v, out, vblock, &mut ti, bufs);
        }
        let _ = v;
        match self.plan.hub_of[i] {
            Some(h) => self.hub_faces(i, h as usize, out, vblock, &mut ti, bufs),
            None => true,
        }
    }

    /// Writes hub `h`'s fillets from slice vertex `v` on and their quads from
    /// slice index `ti` on: the parent port's fillet rings and hub ring (its
    /// tube's last ring starts it), then each child port's tube ring, fillet
    /// rings and hub ring, then the hub's filler points. Returns the next
    /// slice vertex.
    fn hub_rings(
        &self,
        h: usize,
        mut v: usize,
        out: &mut Slices<'_>,
        vblock: u32,
        ti: &mut usize,
        bufs: &mut HubBuffers,
    ) -> usize {
        let plan = self.plan;
        let hub = &plan.hubs[h];
        let (rd, k) = (plan.r, plan.k);
        let inv_r = 1.0 / rd as f32;
        let quads = 6 * rd as usize;
        bufs.ports.clear();
        for q in 0..hub.count {
            let p = plan.ports[(hub.first + q) as usize];
            let parent = hub.has_parent && q == 0;
            let c = p.node as usize;
            let cn = &self.sk.nodes[c];
            let tube = plan.tubes[c].as_ref().expect("a port's tube");
            let len = cn.length();
            let slope = tube_slope(self.sk, c, tube);
            let inv_norm = (1.0 + slope * slope).sqrt().recip();
            // The tube's direction at its ring here, and its frame.
            let t = if parent { -p.dir } else { p.dir };
            let b = t.cross(p.normal);
            let grand = cn.parent.map_or(p.node, |g| g.0);
            let root_like = parent && tube.start == Start::Cap && cn.parent.is_none();
            // uv v runs with the branch: up the parent's fillet, down a child's.
            let (mut vcoord, sign) = if parent {
                (tube.v_start + bark_v(cn.a0, cn.a1, len, tube.s1), 1.0)
            } else {
                (tube.v_start + bark_v(cn.a0, cn.a1, len, tube.s0), -1.0)
            };
            let (mut px, mut py, _, _) = fillet(&p, hub.rho, 0, k);
            let mut prev = self.ring_index(c, plan.l);
            for j in parent as u32..=k + 1 {
                let (x, y, nx, ny) = fillet(&p, hub.rho, j, k);
                let ds = ((x - px).powi(2) + (y - py).powi(2)).sqrt();
                vcoord += sign * ds / (std::f32::consts::PI * (y + py)).max(f32::MIN_POSITIVE);
                (px, py) = (x, y);
                let s = if parent {
                    1.0 - x / len
                } else {
                    along_node(cn, hub.centre, x)
                };
                let s = if s.is_finite() {
                    s.clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let (j2, w2) = if parent && (root_like || s >= 1.0) {
                    ([p.node, p.node], [1.0, 0.0])
                } else {
                    ([grand, p.node], [1.0 - s, s])
                };
                let axial = hub.centre + p.dir * x;
                for col in 0..=rd as usize {
                    let (co, si) = self.table[col % rd as usize];
                    let dir = p.normal * co + b * si;
                    let n = if j == 0 {
                        (dir - t * slope) * inv_norm
                    } else {
                        (p.dir * nx + dir * ny).normalize_or(dir)
                    };
                    out.vertex(
                        v + col,
                        axial + dir * y,
                        n,
                        Vec2::new(col as f32 * inv_r, vcoord),
                        (b * co - p.normal * si).extend(1.0),
                        j2,
                        w2,
                    );
                }
                let cur = vblock + v as u32;
                if j > 0 {
                    // Along the tube's direction: the parent's fillet runs
                    // towards the hub, a child's away from it.
                    let (from, to) = if parent { (prev, cur) } else { (cur, prev) };
                    quad_row(&mut out.indices[*ti..*ti + quads], from, to, rd);
                    *ti += quads;
                }
                prev = cur;
                v += rd as usize + 1;
                if j == k + 1 {
                    bufs.ports.push((j2, w2, vcoord));
                }
            }
        }
        // Filler points: the sphere's normal, the skin and uv v of the port
        // whose cap is nearest, u by the angle around its direction.
        // Their groups, for the hull: numbered after the rings' points.
        let ports = &plan.ports[hub.first as usize..(hub.first + hub.count) as usize];
        bufs.groups.clear();
        let mut next = hub.count * rd;
        plan::fillers(ports, rd, hub.turn, |d, starts| {
            if starts {
                bufs.groups.push(next);
            }
            next += 1;
            let (q, p) = ports
                .iter()
                .enumerate()
                .min_by(|x, y| {
                    let gap = |p: &plan::Port| d.dot(p.dir).clamp(-1.0, 1.0).acos() - p.alpha;
                    gap(x.1).total_cmp(&gap(y.1))
                })
                .expect("a hub has ports");
            let (j2, w2, vcoord) = bufs.ports[q];
            let b = p.dir.cross(p.normal);
            let around = d.dot(b).atan2(d.dot(p.normal)) / std::f32::consts::TAU;
            let tangent = p
                .dir
                .cross(d)
                .normalize_or(crate::curve::any_perpendicular(d));
            out.vertex(
                v,
                hub.centre + d * hub.rho,
                d,
                Vec2::new(around.rem_euclid(1.0), vcoord),
                tangent.extend(1.0),
                j2,
                w2,
            );
            v += 1;
        });
        v
    }

    /// Triangulates hub `h` of node `i`.
    fn hub_faces(
        &self,
        i: usize,
        h: usize,
        out: &mut Slices<'_>,
        vblock: u32,
        ti: &mut usize,
        bufs: &mut HubBuffers,
    ) -> bool {
        let hub = &self.plan.hubs[h];
        let r = self.plan.r;
        let ru = r as usize;
        let first_filler =
            self.voff[i] + hub_rings_offset(self.plan, i) + (r + 1) * port_rings(self.plan, hub);
        // Mesh vertices of every port's ring, counter-clockwise around its outward direction.
        let verts = &mut bufs.verts;
        verts.clear();
        for q in 0..hub.count {
            let ring = self.port_ring(i, hub, q, self.plan.k + 1);
            if hub.has_parent && q == 0 {
                verts.extend((0..r).map(|j| ring + (r - j) % r));
            } else {
                verts.extend(ring..ring + r);
            }
        }
        // (The filler groups were found as the fillers were written.)
        verts.extend(first_filler..first_filler + hub.fill);
        let local = |g: u32| (g - vblock) as usize;
        let c = hub.centre.as_dvec3();
        let tris = &mut bufs.tris;
        let mut ok = false;
        for attempt in 0..3 {
            // A tiny radial jitter breaks exact symmetric ties between rings.
            let amp = [1e-9, 1e-6, 1e-4][attempt];
            bufs.points.clear();
            bufs.points.extend(verts.iter().enumerate().map(|(k, &g)| {
                let d = (out.positions[local(g)].as_dvec3() - c).normalize();
                d * (1.0 + amp * jitter(k as u64 + 977 * i as u64))
            }));
            tris.clear();
            let m = hub.count as usize;
            if hull::hub(&bufs.points, ru, m, &bufs.groups, &mut bufs.hull, tris).is_some() {
                ok = true;
                break;
            }
        }
        let want = hub.count as usize * (ru + 2) + 2 * hub.fill as usize - 4;
        if !ok {
            // Left degenerate (reported): every slot one vertex repeated.
            for k in 0..want {
                out.indices[*ti + 3 * k..*ti + 3 * k + 3].fill(verts[0]);
            }
            *ti += 3 * want;
            return false;
        }
        // The hub rings' normals are the sphere's, set with their fillets.
        for (k, t) in tris.iter().enumerate() {
            let g = t.map(|p| verts[p as usize]);
            out.indices[*ti + 3 * k..*ti + 3 * k + 3].copy_from_slice(&g);
        }
        *ti += 3 * want;
        true
    }
}

/// A deterministic value in [0, 1) from `k` (SplitMix64's finaliser).
fn jitter(k: u64) -> f64 {
    let mut z = k.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) as f64 / u64::MAX as f64
}
