//! The welded model's plan: which branches get a tube, where each tube
//! starts and ends, the hubs at branch points with their sphere, filler
//! points and ports (direction, tube ring distance and radius, cap angle,
//! frame, fillet), and every node's share of the mesh.
//! One pass over the nodes, parents first; the mesh is filled from it in
//! parallel.

use crate::curve::{any_perpendicular, bezier, hermite_to_bezier, orthonormal_to, rmf_step};
use crate::mesh::hermite::radius_floor;
use crate::skeleton::Skeleton;
use glam::Vec3;

/// Largest angular radius of a ring seen from its hub's centre (radians).
const ALPHA_MAX: f32 = 0.9;
/// Share of the angle between two ports that their two caps may take.
const GAP_SHARE: f32 = 0.8;
/// A branch that forks again within this many of its radii of the branch
/// point it leaves is meshed into that branch point's hub (see [`close_fork`]).
const CLOSE_FORK: f32 = 3.0;
/// Ports whose directions are closer than this are pulled apart (radians).
const THETA_MIN: f32 = 0.02;
/// Most of a tube's length that one collar may take.
const COLLAR_SHARE: f32 = 0.45;
/// Ratio of a hub ring's radius to its tube's (how much a collar flares),
/// and the least one a collar is given before its tube is made thinner.
const FLARE: f32 = 1.25;
const FLARE_MIN: f32 = 1.05;

/// Where a tube starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Start {
    /// A cap closes its first ring (a root).
    Cap,
    /// It continues its only-child parent's last ring (that node's id).
    Shared(u32),
    /// From ring `port` of the hub owned by node `owner`.
    Hub { owner: u32, port: u32 },
}

/// One tube: a Hermite curve from `h0` to the node's `p1` with tangents
/// `v0`, `v1`, sampled at `t = t_end k / L`, the frame starting at `n0`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tube {
    pub start: Start,
    pub h0: Vec3,
    pub v0: Vec3,
    pub v1: Vec3,
    /// Frame normal of the first ring.
    pub n0: Vec3,
    /// Curve parameter of the last ring.
    pub t_end: f32,
    /// Fractions along the node (for radius and skin weights) of the first
    /// and last rings.
    pub s0: f32,
    pub s1: f32,
    /// Radius of the first ring when it differs from the node's (a collar).
    pub r0: Option<f32>,
    /// The last ring's centre and radius when it is a hub's collar.
    pub collar: Option<(Vec3, f32)>,
    /// How much the first and last rings' radii differ from the node's
    /// taper there (see [`ring_radius`]).
    pub off0: f32,
    pub off1: f32,
    /// Distance from the root along the tree at the node's `p0` (uv v).
    pub v_start: f32,
    /// Whether a cap closes the last ring.
    pub end_cap: bool,
}

/// A port of a hub: its tube ends (or starts) at a ring around
/// `centre + dir * dist`, perpendicular to `dir`, of radius `radius`, its
/// first point along `normal`; a fillet of rings flares from there to the
/// hub's ring, on the hub's sphere at angle `alpha` around `dir`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Port {
    /// The node whose tube meets the hub here.
    pub node: u32,
    pub dir: Vec3,
    pub dist: f32,
    pub radius: f32,
    pub normal: Vec3,
    /// Angular radius of the hub's ring seen from the hub's centre.
    pub alpha: f32,
}

/// A branch point meshed as one hub.
#[derive(Clone, Debug)]
pub(crate) struct Hub {
    pub centre: Vec3,
    /// Radius of the sphere that holds the hub's rings.
    pub rho: f32,
    /// Filler points on that sphere between the rings (see [`fillers`]).
    pub fill: u32,
    /// Turn of the fillers' grid, so hubs at one point do not share them.
    pub turn: f32,
    /// Whether `ports[first]` is the owner's own (parent) port.
    pub has_parent: bool,
    /// This hub's ports: `ports[first..first + count]` of [`Plan::ports`].
    pub first: u32,
    pub count: u32,
}

/// What the welded mesher did with the hard parts of a skeleton.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct WeldReport {
    /// Branch points meshed as hubs.
    pub hubs: usize,
    /// Zero-length branches (no tube; their children start where they are).
    pub zero_length: usize,
    /// Branches that fork again within a few radii of the branch point they
    /// leave: no tube of their own, their children leave that branch
    /// point's hub.
    pub close_forks: usize,
    /// Branches equal to a sibling (same end and radii), welded into it.
    pub merged: usize,
    /// Ports whose direction had to be turned (coincident branches) or whose
    /// collar had to be thinner than the branch to fit: their tubes may meet.
    pub separated_ports: usize,
    /// Hubs the construction could not close (their triangles are left degenerate).
    pub failed_hubs: usize,
}

/// The plan of a whole skeleton.
pub(crate) struct Plan {
    pub l: u32,
    pub r: u32,
    /// Rings of a fillet between its tube's ring and its hub's.
    pub k: u32,
    /// Per node: its tube (None: no geometry).
    pub tubes: Vec<Option<Tube>>,
    /// Per node: the hub it owns (at its end, or at its point for a zero-length root).
    pub hub_of: Vec<Option<u32>>,
    pub hubs: Vec<Hub>,
    pub ports: Vec<Port>,
    pub report: WeldReport,
}

/// Vertices and triangles of node `i` in the layout of [`super`].
pub(crate) fn node_counts(plan: &Plan, i: usize) -> (u32, u32) {
    let (l, r) = (plan.l, plan.r);
    let mut v = 0;
    let mut t = 0;
    if let Some(tube) = &plan.tubes[i] {
        let own_first = tube.start == Start::Cap;
        v += (r + 1) * (l + own_first as u32);
        t += 2 * r * l;
        if tube.start == Start::Cap {
            v += 1;
            t += r;
        }
        if tube.end_cap {
            v += 1;
            t += r;
        }
    }
    if let Some(h) = plan.hub_of[i] {
        let h = &plan.hubs[h as usize];
        v += (r + 1) * port_rings(plan, h) + h.fill;
        t += h.count * (2 * r * (plan.k + 1) + r + 2) + 2 * h.fill - 4;
    }
    (v, t)
}

/// Fillet rings between a tube's ring and its hub's ring, for `r` radial
/// divisions: enough that the turn from tube to hub (a quarter turn at
/// most, for a thin port), in `k + 1` equal steps, stays under a facet's
/// angle `2 pi / r` with room to spare. With `k + 1 = ceil(r / 4)` a thin
/// port's step was a whole facet at `r` a multiple of 4, and its quads'
/// two triangles bent up to 2 % further.
pub(crate) fn fillet_rings(r: u32) -> u32 {
    (r / 4).max(1)
}

/// Spacing of a hub's filler points (radians) for `r` radial divisions:
/// under a facet's angle, so the hub's triangles bend no more than a tube's.
/// Two neighbouring hull faces on a sphere bend by the angle between their
/// circumcentres; at 0.9 of a facet, with the grid kept half a spacing off
/// the caps, the wider triangles between a cap and the grid bent by up to
/// 1.27 facets; at 0.8, kept 0.35 of a spacing off, none bends by more than
/// a facet over the forks of the welded tests (README).
/// Below 6 divisions the grid stays at 6's spacing: so few points on a
/// sphere make wide triangles whose circumcentres lie far apart.
fn filler_spacing(r: u32) -> f32 {
    0.8 * std::f32::consts::TAU / r.max(6) as f32
}

/// Filler points keep this share of their spacing off every port's cap.
const CAP_MARGIN: f32 = 0.35;

/// Calls `f(direction, starts_group)` for each filler point of a hub whose
/// ports are `ports`, for `r` radial divisions, its grid turned by `turn` of a step: an equal-area grid of
/// latitude bands around the first port's direction, less the points within
/// [`CAP_MARGIN`] of a spacing of a port's cap, so the hub's triangles stay small. Runs of
/// neighbouring points in one band form groups (of at most six), which the
/// hull bounds as one.
pub(crate) fn fillers(ports: &[Port], r: u32, turn: f32, mut f: impl FnMut(Vec3, bool)) {
    let s = filler_spacing(r);
    let u = ports[0].dir;
    let a = any_perpendicular(u);
    let b = u.cross(a);
    let limits: Vec<f32> = ports
        .iter()
        .map(|p| {
            let lim = p.alpha + CAP_MARGIN * s;
            if lim < std::f32::consts::PI {
                lim.cos()
            } else {
                -2.0
            }
        })
        .collect();
    let bands = (std::f32::consts::PI / s).round().max(1.0) as u32;
    for i in 0..bands {
        let theta = (i as f32 + 0.5) * std::f32::consts::PI / bands as f32;
        let (st, ct) = theta.sin_cos();
        let count = (std::f32::consts::TAU * st / s).round().max(1.0) as u32;
        let mut run = 0;
        for j in 0..count {
            let phi =
                (j as f32 + 0.5 * (i % 2) as f32 + turn) * std::f32::consts::TAU / count as f32;
            let (sp, cp) = phi.sin_cos();
            let d = u * ct + (a * cp + b * sp) * st;
            if ports.iter().zip(&limits).any(|(p, &c)| d.dot(p.dir) >= c) {
                run = 0;
                continue;
            }
            f(d, run == 0);
            run = (run + 1) % 6;
        }
    }
}

/// Rings hub `h` writes: its parent port's fillet and hub ring (the tube's
/// own last ring starts it), and each child port's tube ring, fillet and hub ring.
pub(crate) fn port_rings(plan: &Plan, h: &Hub) -> u32 {
    let children = h.count - h.has_parent as u32;
    (plan.k + 1) * h.has_parent as u32 + (plan.k + 2) * children
}

/// Ring `j` of port `p`'s fillet on a hub of radius `rho`, `j = 0` its
/// tube's ring and `j = k + 1` its hub ring: the distance along the port's
/// direction, the radius, and the outward normal's components along the
/// direction and away from the axis. The fillet's profile is a circular
/// arc, tangent to the tube at its ring and to the hub's sphere at the hub
/// ring (its centre on the line from the hub's centre through the hub
/// ring, see [`collar_dist`]), with the rings at equal steps of its angle:
/// every chord turns from the one before by the same angle, at most a
/// facet's, where rings at equal turns of a curve of uneven curvature have
/// chords turning up to twice as much.
pub(crate) fn fillet(p: &Port, rho: f32, j: u32, k: u32) -> (f32, f32, f32, f32) {
    let (sa, ca) = p.alpha.sin_cos();
    if j > k {
        // Exactly on the sphere.
        return (rho * ca, rho * sa, ca, sa);
    }
    let (x0, y0) = (p.dist, p.radius);
    // The arc's radius, from its tangency to the sphere at the hub ring.
    let c = ((rho * sa - y0) / (1.0 - sa)).max(0.0);
    let phi = (std::f32::consts::FRAC_PI_2 - p.alpha) * j as f32 / (k + 1) as f32;
    let (sp, cp) = phi.sin_cos();
    (x0 - c * sp, y0 + c * (1.0 - cp), sp, cp)
}

/// Distance from the hub's centre of the tube ring of a port whose hub ring
/// lies at angle `alpha` on a sphere of radius `rho`, for a tube of radius
/// `radius`: where the circular fillet of [`fillet`] leaves the tube. The
/// arc's centre lies on the ray through the hub ring at `(rho + c)` from the
/// hub's centre, `c` its radius, and level with the tube's surface plus `c`.
pub(crate) fn collar_dist(rho: f32, alpha: f32, radius: f32) -> f32 {
    let (sa, ca) = alpha.sin_cos();
    ca * (rho - radius).max(0.0) / (1.0 - sa)
}

/// The largest hub radius at which a port of angle `alpha`, of radius
/// `radius` (or `rho sin(alpha) / flare_min` where that is thinner), fits
/// its collar within `maxd` of the hub's centre ([`collar_dist`] grows
/// with the sphere).
fn collar_fit(alpha: f32, radius: f32, maxd: f32, flare_min: f32) -> f32 {
    let (sa, ca) = alpha.sin_cos();
    let span = maxd * (1.0 - sa) / ca;
    // Below rho = radius * flare_min / sin(alpha) the port is made thinner.
    let thinned = span / (1.0 - sa / flare_min);
    if thinned * sa <= radius * flare_min {
        thinned
    } else {
        radius + span
    }
}

/// Vertex offset, within its owner's range, of the first ring its hub
/// writes (its parent port's fillet, then the child ports').
pub(crate) fn hub_rings_offset(plan: &Plan, owner: usize) -> u32 {
    match &plan.tubes[owner] {
        Some(t) => (plan.r + 1) * (plan.l + (t.start == Start::Cap) as u32),
        None => 0,
    }
}

/// Point and unit tangent of ring `k` of `tube` (node end `p1`, axis `axis`).
#[inline]
pub(crate) fn ring_sample(tube: &Tube, p1: Vec3, axis: Vec3, k: u32, l: u32) -> (Vec3, Vec3) {
    if k == l {
        let dir = axis.normalize_or(tube.v1.normalize_or(Vec3::Y));
        return match tube.collar {
            Some((c, _)) => (c, dir),
            None => (
                p1,
                bezier(&hermite_to_bezier(tube.h0, p1, tube.v0, tube.v1), 1.0).1,
            ),
        };
    }
    if k == 0 {
        return (
            tube.h0,
            bezier(&hermite_to_bezier(tube.h0, p1, tube.v0, tube.v1), 0.0).1,
        );
    }
    let b = hermite_to_bezier(tube.h0, p1, tube.v0, tube.v1);
    bezier(&b, tube.t_end * k as f32 / l as f32)
}

/// The frame normal at the last ring of `tube`.
fn end_normal(tube: &Tube, p1: Vec3, axis: Vec3, l: u32) -> Vec3 {
    let (mut x, mut t) = ring_sample(tube, p1, axis, 0, l);
    let mut r = tube.n0;
    for k in 1..=l {
        let (x1, t1) = ring_sample(tube, p1, axis, k, l);
        r = rmf_step(x, t, r, x1, t1);
        (x, t) = (x1, t1);
    }
    r
}

/// Radius of ring `k` of node `i`'s tube: the node's taper, floored like
/// the continuous model's, plus an offset running linearly from the tube's
/// `off0` to its `off1`. A collar ring's radius may differ from the taper
/// (a port made thinner to fit its hub, or a port's radius taken at the
/// branch's base while its ring sits further along): the tube takes the
/// difference back gradually, along its
/// length and, where that is too short, along the branches that continue
/// it ([`fade`]), so no ring turns the surface by more than a facet.
#[inline]
pub(crate) fn ring_radius(
    sk: &Skeleton,
    i: usize,
    tube: &Tube,
    k: u32,
    l: u32,
    x: Vec3,
    r: u32,
) -> f32 {
    let n = &sk.nodes[i];
    if k == 0 {
        if let Some(r0) = tube.r0 {
            return r0;
        }
    }
    if k == l {
        if let Some((_, rc)) = tube.collar {
            return rc;
        }
    }
    let f = k as f32 / l as f32;
    let s = tube.s0 + (tube.s1 - tube.s0) * f;
    let radius = n.radius_at(s) + tube.off0 * (1.0 - f) + tube.off1 * f;
    let step = n.length() * (tube.s1 - tube.s0) / l as f32;
    radius.max(radius_floor(x, step, r))
}

/// The offset left at the end of a tube of length `span` that starts
/// `off0` off its taper, for `r` radial divisions: taken back at a slope
/// that turns the surface by at most half a facet (`pi / r`), which with
/// the fillet's half step keeps the crease at the collar within a facet.
fn fade(off0: f32, span: f32, r: u32) -> f32 {
    let most = (0.9 * std::f32::consts::PI / r as f32).tan() * span.max(0.0);
    off0.signum() * (off0.abs() - most).max(0.0)
}

/// The radius's change per unit length along `tube` of node `i` (for the
/// normals' tilt): the node's taper and the offset's fading.
pub(crate) fn tube_slope(sk: &Skeleton, i: usize, tube: &Tube) -> f32 {
    let n = &sk.nodes[i];
    let len = n.length();
    if len <= 0.0 {
        return 0.0;
    }
    let span = len * (tube.s1 - tube.s0);
    let fading = if span > 0.0 {
        (tube.off1 - tube.off0) / span
    } else {
        0.0
    };
    (n.a1 - n.a0) / len + fading
}

/// Whether node `i` has no length to speak of.
fn zero_length(sk: &Skeleton, i: usize) -> bool {
    let n = &sk.nodes[i];
    let scale = n.p0.abs().max_element().max(n.p1.abs().max_element());
    n.length() <= 8.0 * f32::EPSILON * scale || n.length() == 0.0
}

/// Whether node `i`, a branch leaving a branch point at `centre`, forks
/// again so close to it that the two hubs' spheres (each a few radii wide)
/// would overlap and leave no room for the collars between them: its end
/// lies within [`CLOSE_FORK`] of its radii from `centre`. Its children then
/// leave the first hub, as a zero-length branch's do, and its own short
/// tube is left out (a whorl of branches every internode or so, as on
/// norway-spruce's trunk, is meshed as one hub instead of a string of
/// pinched ones).
fn close_fork(sk: &Skeleton, i: usize, centre: Vec3) -> bool {
    let n = &sk.nodes[i];
    n.children.len() >= 2 && (n.p1 - centre).length() < CLOSE_FORK * n.a0.max(n.a1)
}

/// Whether siblings `a` and `b` (same start point) are the same branch.
fn same_branch(sk: &Skeleton, a: usize, b: usize) -> bool {
    let (x, y) = (&sk.nodes[a], &sk.nodes[b]);
    let scale = x.p1.abs().max_element().max(1e-30);
    (x.p1 - y.p1).length() <= 4.0 * f32::EPSILON * scale
        && (x.a0 - y.a0).abs() <= 1e-6 * x.a0.max(y.a0)
        && (x.a1 - y.a1).abs() <= 1e-6 * x.a1.max(y.a1)
}

impl Plan {
    /// Plans the welded bark of `sk` with `l` length and `r` radial divisions.
    pub(crate) fn new(sk: &Skeleton, l: u32, r: u32) -> Plan {
        let n = sk.len();
        let mut plan = Plan {
            l,
            r,
            k: fillet_rings(r),
            tubes: vec![None; n],
            hub_of: vec![None; n],
            hubs: Vec::new(),
            ports: Vec::new(),
            report: WeldReport::default(),
        };
        // Nodes welded into an equal sibling, by the sibling kept.
        let mut absorbed: Vec<Vec<u32>> = vec![Vec::new(); n];
        // Start of each node (set by its parent's pass) and distance from the root.
        let mut start: Vec<Option<(Start, f32)>> = vec![None; n];
        let mut end_normals = vec![Vec3::ZERO; n];
        let mut outs = Vec::new();
        // Nodes whose start is known, parents (as welded) before children: a
        // branch welded into a sibling hands its children to that sibling,
        // whose id may come after theirs.
        let mut ready: Vec<u32> = sk.roots().map(|r| r.0).collect();
        ready.reverse();
        while let Some(i) = ready.pop() {
            let i = i as usize;
            let node = &sk.nodes[i];
            let zero = zero_length(sk, i);
            if zero {
                plan.report.zero_length += 1;
            }
            if node.parent.is_none() && !zero {
                start[i] = Some((Start::Cap, 0.0));
            }
            // The branches leaving this node's end (or its point, when zero-length).
            outs.clear();
            // (branch, whether it leaves a close fork: one such step only,
            // so a hub never takes in a chain of forks)
            let mut stack: Vec<(u32, bool)> =
                node.children.iter().rev().map(|c| (c.0, false)).collect();
            for &a in absorbed[i].iter().rev() {
                stack.extend(
                    sk.nodes[a as usize]
                        .children
                        .iter()
                        .rev()
                        .map(|c| (c.0, false)),
                );
            }
            while let Some((c, from_close)) = stack.pop() {
                let kids = sk.nodes[c as usize].children.iter().rev();
                if zero_length(sk, c as usize) {
                    plan.report.zero_length += 1;
                    stack.extend(kids.map(|g| (g.0, from_close)));
                    continue;
                }
                if !from_close && close_fork(sk, c as usize, node.p1) {
                    plan.report.close_forks += 1;
                    stack.extend(kids.map(|g| (g.0, true)));
                    // Its equal siblings go with it (their children too):
                    // left out, one would keep an end cap where the hub was,
                    // on another branch's.
                    let twin = |o: u32| same_branch(sk, o as usize, c as usize);
                    let mut twins: Vec<u32> = outs.iter().copied().filter(|&o| twin(o)).collect();
                    twins.extend(stack.iter().filter(|&&(o, _)| twin(o)).map(|&(o, _)| o));
                    outs.retain(|&o| !twin(o));
                    stack.retain(|&(o, _)| !twin(o));
                    for t in twins {
                        plan.report.merged += 1;
                        let grand = sk.nodes[t as usize].children.iter().rev();
                        stack.extend(grand.map(|g| (g.0, true)));
                    }
                    continue;
                }
                if let Some(&keep) = outs
                    .iter()
                    .find(|&&o| same_branch(sk, o as usize, c as usize))
                {
                    absorbed[keep as usize].push(c);
                    plan.report.merged += 1;
                    continue;
                }
                outs.push(c);
            }
            ready.extend(outs.iter().rev());
            if zero {
                // A zero-length root: its branches start at its point; a
                // zero-length non-root was expanded into its parent's outs.
                if node.parent.is_none() {
                    match outs.len() {
                        0 => {}
                        1 => start[outs[0] as usize] = Some((Start::Cap, 0.0)),
                        _ => plan.add_hub(sk, i, None, &outs, &mut start, 0.0),
                    }
                }
                continue;
            }
            let (st, v_start) = start[i].expect("its welded parent came first");
            let len = node.length();
            let axis = node.axis();
            let dir = axis / len;
            let (h0, v0, v1, n0, s0, r0) = match st {
                Start::Cap => {
                    let t0 = bezier(&hermite_to_bezier(node.p0, node.p1, axis, axis), 0.0).1;
                    let n0 = twisted(any_perpendicular(t0), t0, golden_turn(i), r);
                    (node.p0, axis, axis, n0, 0.0, None)
                }
                Start::Shared(p) => {
                    let pa = sk.nodes[p as usize].axis();
                    (node.p0, pa, axis, end_normals[p as usize], 0.0, None)
                }
                Start::Hub { owner, port } => {
                    let pt = plan.ports[port as usize];
                    let centre = plan.hub_centre(owner as usize);
                    let h0 = pt.centre_of(centre);
                    let chord = (node.p1 - h0).length();
                    (
                        h0,
                        pt.dir * chord,
                        dir * chord,
                        pt.normal,
                        along_node(node, centre, pt.dist),
                        Some(pt.radius),
                    )
                }
            };
            let off0 = match (st, r0) {
                (Start::Shared(p), _) => plan.tubes[p as usize].as_ref().map_or(0.0, |t| t.off1),
                (_, Some(r0)) => r0 - node.radius_at(s0),
                _ => 0.0,
            };
            let mut tube = Tube {
                start: st,
                h0,
                v0,
                v1,
                n0,
                t_end: 1.0,
                s0,
                s1: 1.0,
                r0,
                collar: None,
                off0,
                off1: fade(off0, len * (1.0 - s0), r),
                v_start,
                end_cap: outs.is_empty(),
            };
            let v_next = v_start + crate::mesh::hermite::bark_v(node.a0, node.a1, len, 1.0);
            match outs.len() {
                0 => {
                    plan.tubes[i] = Some(tube);
                }
                1 => {
                    end_normals[i] = end_normal(&tube, node.p1, axis, l);
                    plan.tubes[i] = Some(tube);
                    start[outs[0] as usize] = Some((Start::Shared(i as u32), v_next));
                }
                _ => {
                    // The parent port's collar distance is decided with the hub;
                    // its frame is the tube's own, carried to the collar.
                    // The tube arrives as thick as its offset leaves it
                    // (taken back over at least the length its collar
                    // leaves it).
                    let chord = (node.p1 - h0).length();
                    let maxd = chord * COLLAR_SHARE;
                    // (no thinner than half the branch: a collar pinched far
                    // thinner in a crowded hub widens faster rather than carry
                    // a thread into the next hub, whose ring would vanish)
                    let arrives =
                        (node.a1 + fade(off0, len * (1.0 - s0) - maxd, r)).max(0.5 * node.a1);
                    let hub_at = plan.hubs.len();
                    plan.add_hub(sk, i, Some((dir, maxd, arrives)), &outs, &mut start, v_next);
                    let h = &plan.hubs[hub_at];
                    let pp = plan.ports[h.first as usize];
                    tube.collar = Some((node.p1 - dir * pp.dist, pp.radius));
                    tube.t_end = (1.0 - pp.dist / chord).clamp(0.0, 1.0);
                    tube.s1 = (1.0 - pp.dist / len).max(s0);
                    tube.off1 = pp.radius - node.radius_at(tube.s1);
                    let nrm = end_normal(&tube, node.p1, axis, l);
                    plan.tubes[i] = Some(tube);
                    plan.set_hub_frames(hub_at, nrm);
                }
            }
        }
        plan
    }

    /// Adds the hub owned by `owner` at its end (or point), with its parent
    /// port `(tube direction at the end, longest collar, radius)` if any and
    /// one port per branch in `outs`; sets their starts. Frames come later
    /// ([`Plan::set_hub_frames`]) for a hub with a parent port.
    fn add_hub(
        &mut self,
        sk: &Skeleton,
        owner: usize,
        parent: Option<(Vec3, f32, f32)>,
        outs: &[u32],
        start: &mut [Option<(Start, f32)>],
        v_next: f32,
    ) {
        let node = &sk.nodes[owner];
        let centre = node.p1;
        let r = self.r;
        let floor = |x: Vec3, step: f32| radius_floor(x, step, r);
        // (node, direction, radius, longest collar distance)
        let mut cand: Vec<(u32, Vec3, f32, f32)> = Vec::with_capacity(outs.len() + 1);
        if let Some((dir, maxd, a)) = parent {
            cand.push((owner as u32, -dir, a.max(floor(centre, maxd)), maxd));
        }
        for &c in outs {
            let cn = &sk.nodes[c as usize];
            let len = cn.length();
            // From the hub's centre to the branch's end: the branch's own
            // axis unless it starts past the centre (a close fork's child).
            let to_end = cn.p1 - centre;
            let reach = to_end.length();
            let (dir, reach) = if reach >= 0.5 * len {
                (to_end / reach, reach)
            } else {
                (cn.axis() / len, len)
            };
            cand.push((
                c,
                dir,
                cn.a0.max(floor(centre, reach)),
                reach * COLLAR_SHARE,
            ));
        }
        // Pull coincident directions apart.
        let mut separated = vec![false; cand.len()];
        for i in 1..cand.len() {
            let clash = |u: Vec3, cand: &[(u32, Vec3, f32, f32)]| {
                cand[..i]
                    .iter()
                    .any(|c| c.1.dot(u).clamp(-1.0, 1.0).acos() < THETA_MIN)
            };
            if !clash(cand[i].1, &cand) {
                continue;
            }
            let u = cand[i].1;
            let a = any_perpendicular(u);
            let b = u.cross(a);
            let mut turned = u;
            'tries: for step in 1..=4 {
                for k in 0..8 {
                    let phi = std::f32::consts::TAU * (k as f32 + 0.5 * step as f32) / 8.0;
                    let ang = THETA_MIN * 1.5 * step as f32;
                    let w =
                        (u * ang.cos() + (a * phi.cos() + b * phi.sin()) * ang.sin()).normalize();
                    if !clash(w, &cand) {
                        turned = w;
                        break 'tries;
                    }
                }
            }
            cand[i].1 = turned;
            separated[i] = true;
        }
        // Angular radius each ring may take, then the hub's sphere: wide
        // enough that every ring flares from its tube, small enough that
        // every collar fits its branch.
        let alphas: Vec<f32> = cand
            .iter()
            .enumerate()
            .map(|(i, &(_, dir, a, _))| {
                let mut alpha = ALPHA_MAX;
                for (j, o) in cand.iter().enumerate() {
                    if j != i {
                        let theta = dir.dot(o.1).clamp(-1.0, 1.0).acos();
                        alpha = alpha.min(theta * GAP_SHARE * a / (a + o.2));
                    }
                }
                alpha
            })
            .collect();
        // The golden ratio's multiples: well spread, different for each
        // owner. The sphere shrinks by up to a hundredth with it, so hubs at
        // one point (overlapping branches) do not share their rings; only
        // the flare is less for it, no tube thinner.
        let turn = golden_turn(owner);
        let shrink = 1.0 - 0.01 * turn;
        let need = cand
            .iter()
            .zip(&alphas)
            .map(|(c, &alpha)| FLARE * c.2 / alpha.sin())
            .fold(0.0f32, f32::max);
        // A ring whose collar would not fit its branch on that sphere takes
        // the angle that flares it by FLARE, no more: the wider ring would
        // flare further and its fillet's arc take more of the branch. The
        // others keep their whole cap (fewer filler points to wrap).
        let alphas: Vec<f32> = cand
            .iter()
            .zip(&alphas)
            .map(|(c, &alpha)| {
                if collar_fit(alpha, c.2, c.3, FLARE_MIN) >= need {
                    alpha
                } else {
                    alpha.min((FLARE * c.2 / need).min(1.0).asin())
                }
            })
            .collect();
        let fit = cand
            .iter()
            .zip(&alphas)
            .map(|(c, &alpha)| collar_fit(alpha, c.2, c.3, FLARE_MIN))
            .fold(f32::INFINITY, f32::min);
        let rho = need.min(fit) * shrink;
        let first = self.ports.len() as u32;
        for (i, (&(nd, dir, a, _), &alpha)) in cand.iter().zip(&alphas).enumerate() {
            let sa = alpha.sin();
            let radius = a.min(rho * sa / (FLARE_MIN * shrink));
            if radius < a * 0.999 {
                separated[i] = true;
            }
            self.ports.push(Port {
                node: nd,
                dir,
                dist: collar_dist(rho, alpha, radius),
                radius,
                normal: Vec3::ZERO,
                alpha,
            });
        }
        self.report.separated_ports += separated.iter().filter(|&&s| s).count();
        let hub = self.hubs.len() as u32;
        let mut fill = 0;
        fillers(&self.ports[first as usize..], r, turn, |_, _| fill += 1);
        self.hubs.push(Hub {
            centre,
            rho,
            fill,
            turn,
            has_parent: parent.is_some(),
            first,
            count: cand.len() as u32,
        });
        self.hub_of[owner] = Some(hub);
        self.report.hubs += 1;
        for (k, &c) in outs.iter().enumerate() {
            let port = first + k as u32 + parent.is_some() as u32;
            start[c as usize] = Some((
                Start::Hub {
                    owner: owner as u32,
                    port,
                },
                v_next,
            ));
        }
        if parent.is_none() {
            self.set_hub_frames(hub as usize, Vec3::ZERO);
        }
    }

    /// The centre of the hub owned by node `owner`.
    fn hub_centre(&self, owner: usize) -> Vec3 {
        self.hubs[self.hub_of[owner].expect("a hub's owner") as usize].centre
    }

    /// Frames of hub `h`'s ports: the parent port's is `parent_normal`, the
    /// others carry it onto their rings (or start fresh without a parent);
    /// each child tube starts its frame from its port's.
    fn set_hub_frames(&mut self, h: usize, parent_normal: Vec3) {
        let hub = self.hubs[h].clone();
        let r = self.r;
        for k in 0..hub.count {
            let p = &mut self.ports[(hub.first + k) as usize];
            p.normal = if hub.has_parent && k == 0 {
                parent_normal
            } else if hub.has_parent {
                twisted(orthonormal_to(parent_normal, p.dir), p.dir, hub.turn, r)
            } else {
                twisted(any_perpendicular(p.dir), p.dir, hub.turn, r)
            };
        }
    }
}

/// `id` times the golden ratio, modulo 1: well spread in [0, 1) and
/// different for each node, so what a hub, root or cap varies by it (its
/// sphere's shrink, its rings' start, a cap's stand-off) never repeats
/// between neighbours.
pub(crate) fn golden_turn(id: usize) -> f32 {
    (id as f64 * 0.618_033_988_749_895).fract() as f32
}

/// Frame normal `n` turned about `axis` by `turn` of a facet angle `2 pi /
/// r`: each hub (and root) starts its tubes' rings at its own angle, so in
/// a flat tree, where every frame would start at the plane's normal, two
/// branches' rings of one radius around one point (fern-2d's overlapping
/// fronds) never share a vertex (an STL, welded by position, would make it
/// non-manifold).
fn twisted(n: Vec3, axis: Vec3, turn: f32, r: u32) -> Vec3 {
    let (s, c) = (turn * std::f32::consts::TAU / r as f32).sin_cos();
    (n * c + axis.cross(n) * s).normalize_or(n)
}

/// The fraction along `node` (for its taper and skin weights) of the point
/// `x` from a hub's `centre` towards the node's end: a child of a zero-length
/// or close fork starts at a hub centred before its own `p0`.
pub(crate) fn along_node(node: &crate::skeleton::Node, centre: Vec3, x: f32) -> f32 {
    let len = node.length();
    if len > 0.0 {
        (1.0 - ((node.p1 - centre).length() - x) / len).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

impl Port {
    /// The centre of the port's ring, on a hub at `centre`.
    #[inline]
    pub(crate) fn centre_of(&self, centre: Vec3) -> Vec3 {
        centre + self.dir * self.dist
    }
}
