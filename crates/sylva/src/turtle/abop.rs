//! The textbook's turtle (`turtle: abop`, ABOP sections 1.5, 2.2, 2.3).
//!
//! The state is a position and three unit vectors: heading H, left L and up
//! U, with `H x L = U`; it starts at the origin with H = +Y (up), L = -X,
//! U = +Z. Angles given as arguments are in degrees, as in the book; a module
//! without one turns by `theta` (radians). Symbols:
//!
//! - `F(l)` draws a segment of length `l` (default `length:`) along H: a
//!   skeleton node, child of the current one; then tropism turns H toward T
//!   by `e * |H x T|` about `H x T` (the whole frame turns). `F(0)` draws nothing.
//! - `f(l)` moves without drawing; outside a polygon the next `F` starts a
//!   new root (a gap in the tree). `G(l)` moves without drawing and without
//!   recording a polygon vertex.
//! - `+(a)` `-(a)` turn left and right about U (H toward L, away from L);
//!   `&(a)` `^(a)` pitch down and up about L (H toward -U, toward U);
//!   `\(a)` `/(a)` roll left and right about H (L toward U, away from U);
//!   `|` turns 180 degrees about U; `$` rolls about H until L is horizontal
//!   (`L = Y x H / |Y x H|`, `U = H x L`).
//! - `!(w)` sets the width (a diameter, times `width_scale:`) of the next
//!   segments; `!` alone multiplies it by `decay`. Without any `!` a segment
//!   starts at its parent's end radius (the root at `alpha`) and ends `decay`
//!   times thinner, as the assignment's turtle does.
//! - `[` `]` push and pop the whole state (frame, position, node, width, colour).
//! - `{` opens a polygon, `}` closes it; inside, `.` records the position as
//!   a vertex, and so does every `f` and `F` after its move (as in ABOP fig.
//!   1.26). Polygons nest on their own stack, apart from `[ ]`; each follows
//!   the node current at its `{` and goes into the leaves mesh.
//! - `'` and `;` raise and lower the colour index (`'(n)` and `;(n)` set it);
//!   each node and polygon keeps the index current when it is made.
//!
//! Every other symbol draws nothing.

use super::{TurtleError, DEFAULT_MAX_NODES, MAX_DEPTH};
use crate::lsystem::{AbopTurtle, Grammar, Params};
use crate::skeleton::{NodeId, Polygon, Skeleton};
use glam::{DVec3, Vec3};

/// The ABOP turtle's parameters, usually taken from the grammar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AbopParams {
    /// Angle of a turn without an argument, radians.
    pub theta: f64,
    /// Root radius where no `!` is given.
    pub alpha: f64,
    /// Radius factor per segment where no `!` is given (and of `!` alone).
    pub decay: f64,
    /// Length, width scale, tropism and elasticity.
    pub turtle: AbopTurtle,
    /// Node limit, checked before work.
    pub max_nodes: usize,
}

impl AbopParams {
    /// The parameters of a grammar (its `turtle: abop` settings, or the
    /// defaults), with the default node limit.
    pub fn of(g: &Grammar) -> Self {
        AbopParams {
            theta: g.theta,
            alpha: g.alpha,
            decay: g.decay,
            turtle: g.abop.as_ref().map(|a| a.turtle).unwrap_or_default(),
            max_nodes: DEFAULT_MAX_NODES,
        }
    }
}

/// Bytes of one saved turtle (what each open `[` holds on the stack).
pub(super) const STATE_BYTES: usize = std::mem::size_of::<State>();

#[derive(Clone, Copy)]
struct State {
    h: DVec3,
    l: DVec3,
    u: DVec3,
    pos: DVec3,
    node: Option<NodeId>,
    /// The next segment's start radius.
    radius: f64,
    /// A `!` set the width: segments keep it along their length.
    fixed: bool,
    color: u8,
    /// After an `f` outside a polygon: the next segment is a new root.
    detached: bool,
}

/// A polygon being recorded.
struct Open {
    at: usize,
    node: Option<NodeId>,
    color: u8,
    vertices: Vec<Vec3>,
}

/// Rotates `(a, b)` by `angle` in their plane: `a` toward `b`.
#[inline]
fn turn(a: &mut DVec3, b: &mut DVec3, angle: f64) {
    let (s, c) = angle.sin_cos();
    let (na, nb) = (*a * c + *b * s, *b * c - *a * s);
    *a = na;
    *b = nb;
}

/// Rotates `v` about the unit `axis` by `angle` (Rodrigues).
#[inline]
fn rotate(v: DVec3, axis: DVec3, angle: f64) -> DVec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
}

/// Reads a parametric string (`symbols` with `params`) into a skeleton.
pub fn interpret(symbols: &[u8], params: &Params, p: &AbopParams) -> Result<Skeleton, TurtleError> {
    let segments = params
        .modules(symbols)
        .filter(|&(s, v)| s == b'F' && v.first() != Some(&0.0))
        .count();
    if segments > p.max_nodes {
        return Err(TurtleError::TooManyNodes { limit: p.max_nodes });
    }
    let t = &p.turtle;
    let tropism = DVec3::from_array(t.tropism);
    let bend = t.elasticity != 0.0 && tropism.length_squared() > 0.0;
    let mut sk = Skeleton {
        nodes: Vec::with_capacity(segments),
        ..Skeleton::default()
    };
    let mut colors: Vec<u8> = Vec::with_capacity(segments);
    let mut st = State {
        h: DVec3::Y,
        l: DVec3::NEG_X,
        u: DVec3::Z,
        pos: DVec3::ZERO,
        node: None,
        radius: p.alpha,
        fixed: false,
        color: 0,
        detached: false,
    };
    let mut stack: Vec<State> = Vec::new();
    let mut polygons: Vec<Open> = Vec::new();
    let angle = |v: &[f64]| v.first().map_or(p.theta, |d| d.to_radians());
    let length = |v: &[f64]| v.first().copied().unwrap_or(t.length);
    for (i, (s, v)) in params.modules(symbols).enumerate() {
        match s {
            b'F' => {
                let len = length(v);
                if len == 0.0 {
                    continue;
                }
                let p0 = st.pos;
                let p1 = p0 + st.h * len;
                let a0 = st.radius;
                let a1 = if st.fixed { a0 } else { a0 * p.decay };
                let (q0, q1) = (p0.as_vec3(), p1.as_vec3());
                if !(q0.is_finite()
                    && q1.is_finite()
                    && (a0 as f32).is_finite()
                    && (a1 as f32).is_finite())
                {
                    return Err(TurtleError::NonFinite { position: i });
                }
                let parent = if st.detached { None } else { st.node };
                let id = sk.push(parent, q0, q1, a0 as f32, a1 as f32);
                colors.push(st.color);
                st.node = Some(id);
                st.detached = false;
                st.pos = p1;
                st.radius = a1;
                if let Some(open) = polygons.last_mut() {
                    open.vertices.push(q1);
                }
                if bend {
                    let axis = st.h.cross(tropism);
                    let n = axis.length();
                    if n > 1e-12 {
                        let (axis, a) = (axis / n, t.elasticity * n);
                        st.h = rotate(st.h, axis, a).normalize();
                        st.l = rotate(st.l, axis, a);
                        st.l = (st.l - st.h * st.h.dot(st.l)).normalize();
                        st.u = st.h.cross(st.l);
                    }
                }
            }
            b'f' | b'G' => {
                st.pos += st.h * length(v);
                if !st.pos.as_vec3().is_finite() {
                    return Err(TurtleError::NonFinite { position: i });
                }
                match polygons.last_mut() {
                    Some(open) if s == b'f' => open.vertices.push(st.pos.as_vec3()),
                    Some(_) => {}
                    None => st.detached = true,
                }
            }
            b'+' => turn(&mut st.h, &mut st.l, angle(v)),
            b'-' => turn(&mut st.h, &mut st.l, -angle(v)),
            b'&' => turn(&mut st.h, &mut st.u, -angle(v)),
            b'^' => turn(&mut st.h, &mut st.u, angle(v)),
            b'\\' => turn(&mut st.l, &mut st.u, angle(v)),
            b'/' => turn(&mut st.l, &mut st.u, -angle(v)),
            b'|' => {
                st.h = -st.h;
                st.l = -st.l;
            }
            b'$' => {
                let l = DVec3::Y.cross(st.h);
                let n = l.length();
                if n > 1e-12 {
                    st.l = l / n;
                    st.u = st.h.cross(st.l);
                }
            }
            b'!' => {
                st.radius = match v.first() {
                    Some(w) => w * t.width_scale / 2.0,
                    None => st.radius * p.decay,
                };
                st.fixed = true;
                if !(st.radius.is_finite() && st.radius >= 0.0 && (st.radius as f32).is_finite()) {
                    return Err(TurtleError::BadWidth { position: i });
                }
            }
            b'\'' | b';' => {
                st.color = match (v.first(), s) {
                    (Some(n), _) => n.round().clamp(0.0, 255.0) as u8,
                    (None, b'\'') => st.color.saturating_add(1),
                    (None, _) => st.color.saturating_sub(1),
                };
            }
            b'[' => {
                if stack.len() == MAX_DEPTH {
                    return Err(TurtleError::TooDeep {
                        position: i,
                        limit: MAX_DEPTH,
                    });
                }
                stack.push(st);
            }
            b']' => {
                st = stack
                    .pop()
                    .ok_or(TurtleError::UnmatchedPop { position: i })?
            }
            b'{' => {
                if polygons.len() == MAX_DEPTH {
                    return Err(TurtleError::TooDeep {
                        position: i,
                        limit: MAX_DEPTH,
                    });
                }
                polygons.push(Open {
                    at: i,
                    node: st.node,
                    color: st.color,
                    vertices: Vec::new(),
                });
            }
            b'.' => {
                if let Some(open) = polygons.last_mut() {
                    open.vertices.push(st.pos.as_vec3());
                }
            }
            b'}' => {
                let open = polygons
                    .pop()
                    .ok_or(TurtleError::UnmatchedPolygonEnd { position: i })?;
                let vertices = clean(open.vertices);
                if vertices.len() >= 3 {
                    sk.polygons.push(Polygon {
                        node: open.node,
                        color: open.color,
                        vertices,
                    });
                }
            }
            _ => {}
        }
    }
    if let Some(open) = polygons.first() {
        return Err(TurtleError::UnclosedPolygon { position: open.at });
    }
    if colors.iter().any(|&c| c != 0) || sk.polygons.iter().any(|p| p.color != 0) {
        sk.colors = colors;
    }
    Ok(sk)
}

/// A polygon's vertices without repeats (consecutive or closing) and without
/// vertices on the line through their neighbours, so that its triangles have area.
fn clean(mut v: Vec<Vec3>) -> Vec<Vec3> {
    let close = |a: Vec3, b: Vec3| (a - b).length() <= 1e-6 * (1.0 + a.length().max(b.length()));
    v.dedup_by(|b, a| close(*a, *b));
    while v.len() > 1 && close(v[0], v[v.len() - 1]) {
        v.pop();
    }
    let mut changed = true;
    while changed && v.len() >= 3 {
        changed = false;
        let n = v.len();
        for k in 0..n {
            let (a, b, c) = (v[(k + n - 1) % n], v[k], v[(k + 1) % n]);
            let area = (b - a).cross(c - b).length();
            let scale = (b - a).length() * (c - b).length();
            if area <= 1e-6 * scale {
                v.remove(k);
                changed = true;
                break;
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(theta_deg: f64) -> AbopParams {
        AbopParams {
            theta: theta_deg.to_radians(),
            alpha: 0.1,
            decay: 0.5,
            turtle: AbopTurtle::default(),
            max_nodes: DEFAULT_MAX_NODES,
        }
    }

    /// Parses `text` as an ABOP axiom and reads it.
    fn read(axiom: &str, p: &AbopParams) -> Result<Skeleton, TurtleError> {
        let g = crate::lsystem::parse(&format!("turtle: abop\naxiom: {axiom}\n"), "t").unwrap();
        interpret(&g.axiom, g.abop.as_ref().unwrap().axiom_params(), p)
    }

    fn near(a: Vec3, b: [f32; 3]) -> bool {
        (a - Vec3::from_array(b)).length() < 1e-5
    }

    #[test]
    fn every_turn_against_hand_computed_positions() {
        let p = params(90.0);
        // F goes up (+Y); + turns H toward L = -X.
        let s = read("F(2)+F", &p).unwrap();
        assert!(near(s.nodes[0].p1, [0.0, 2.0, 0.0]));
        assert!(near(s.nodes[1].p1, [-1.0, 2.0, 0.0]), "{:?}", s.nodes[1].p1);
        assert_eq!(s.nodes[1].parent, Some(NodeId(0)));
        // - turns toward +X.
        assert!(near(read("-F", &p).unwrap().nodes[0].p1, [1.0, 0.0, 0.0]));
        // & pitches down, toward -U = -Z; ^ up, toward +Z.
        assert!(near(read("&F", &p).unwrap().nodes[0].p1, [0.0, 0.0, -1.0]));
        assert!(near(read("^F", &p).unwrap().nodes[0].p1, [0.0, 0.0, 1.0]));
        // \ rolls L toward U: then + turns toward the new L = +Z.
        assert!(near(read("\\+F", &p).unwrap().nodes[0].p1, [0.0, 0.0, 1.0]));
        // / rolls L away from U: + then turns toward -Z.
        assert!(near(read("/+F", &p).unwrap().nodes[0].p1, [0.0, 0.0, -1.0]));
        // | turns around.
        assert!(near(read("F|F", &p).unwrap().nodes[1].p1, [0.0, 0.0, 0.0]));
        // Arguments are degrees; without one, theta.
        let s = read("+(30)F(2)", &p).unwrap();
        let (sn, cs) = 30f32.to_radians().sin_cos();
        assert!(near(s.nodes[0].p1, [-2.0 * sn, 2.0 * cs, 0.0]));
        let s = read("+F", &params(30.0)).unwrap();
        assert!(near(s.nodes[0].p1, [-sn, cs, 0.0]));
    }

    #[test]
    fn dollar_makes_l_horizontal() {
        let p = params(90.0);
        // Pitch down 45 (H in the YZ plane), roll 30: L leaves the horizontal.
        // $ brings it back: L = Y x H / |Y x H|; then + turns H toward L.
        let s = read("&(45)\\(30)$+F", &p).unwrap();
        let h = DVec3::new(0.0, 45f64.to_radians().cos(), -45f64.to_radians().sin());
        let l = DVec3::Y.cross(h).normalize();
        assert!(l.y.abs() < 1e-12);
        assert!(
            near(s.nodes[0].p1, l.as_vec3().to_array()),
            "{:?} vs {l:?}",
            s.nodes[0].p1
        );
        // Without $, the roll shows: + goes elsewhere.
        let s = read("&(45)\\(30)+F", &p).unwrap();
        assert!(!near(s.nodes[0].p1, l.as_vec3().to_array()));
    }

    #[test]
    fn tropism_bends_the_heading_by_the_books_formula() {
        let mut p = params(90.0);
        p.turtle.tropism = [0.0, -1.0, 0.0];
        p.turtle.elasticity = 0.5;
        // Heading along -X (after +(90)): |H x T| = 1, so H turns 0.5 rad toward -Y.
        let s = read("+(90)FF", &p).unwrap();
        assert!(near(s.nodes[0].p1, [-1.0, 0.0, 0.0]));
        let d = s.nodes[1].p1 - s.nodes[1].p0;
        let want = [-(0.5f32).cos(), -(0.5f32).sin(), 0.0];
        assert!(near(d, want), "{d:?}");
        // Along T itself nothing turns.
        let s = read("+(180)FF", &p).unwrap();
        assert!(near(s.nodes[1].p1, [0.0, -2.0, 0.0]));
    }

    #[test]
    fn widths_brackets_moves_and_colours() {
        let mut p = params(90.0);
        p.turtle.width_scale = 0.1;
        let s = read("F!(4)F[+F]!F'F", &p).unwrap();
        // No ! yet: alpha, then decay.
        assert_eq!((s.nodes[0].a0, s.nodes[0].a1), (0.1, 0.05));
        // !(4): diameter 4 * 0.1, radius 0.2, kept along the segment.
        assert!((s.nodes[1].a0 - 0.2).abs() < 1e-7 && s.nodes[1].a1 == s.nodes[1].a0);
        assert_eq!(s.nodes[2].parent, Some(NodeId(1)));
        // ! alone: times decay; the branch did not change the trunk's width.
        assert!((s.nodes[3].a0 - 0.1).abs() < 1e-7);
        assert_eq!(s.nodes[3].parent, Some(NodeId(1)));
        assert_eq!(s.colors, vec![0, 0, 0, 0, 1]);
        // f leaves a gap: the next segment is a new root; G too.
        let s = read("Ff(2)FG(1)F", &p).unwrap();
        assert_eq!(s.nodes[1].parent, None);
        assert!(near(s.nodes[1].p0, [0.0, 3.0, 0.0]));
        assert!(near(s.nodes[2].p0, [0.0, 5.0, 0.0]));
        assert!(s.colors.is_empty());
        assert_eq!(s.roots().count(), 3);
        // F(0) draws nothing.
        assert_eq!(read("F(0)F", &p).unwrap().len(), 1);
    }

    #[test]
    fn polygons_record_dots_and_moves() {
        let p = params(90.0);
        // A unit square from `.` vertices, following node 0.
        let s = read("F{.+f.-f.-f.}", &p).unwrap();
        assert_eq!(s.polygons.len(), 1);
        let poly = &s.polygons[0];
        assert_eq!(poly.node, Some(NodeId(0)));
        assert_eq!(poly.vertices.len(), 4, "{:?}", poly.vertices);
        assert!(near(poly.vertices[0], [0.0, 1.0, 0.0]));
        assert!(near(poly.vertices[2], [-1.0, 2.0, 0.0]));
        // The book's fig. 1.26 leaf: vertices after each f, the closing one dropped.
        let s = read("[{+f-ff-f+|+f-ff-f}]", &params(18.0)).unwrap();
        assert_eq!(
            s.polygons[0].vertices.len(),
            6,
            "{:?}",
            s.polygons[0].vertices
        );
        assert!(s.is_empty());
        // Polygons nest apart from brackets: `{` in a branch, `}` after it.
        let s = read("{.[+f.{.f.-f.}]f.-f.}", &p).unwrap();
        assert_eq!(s.polygons.len(), 2);
        // Unbalanced polygons are errors with the module's position.
        assert_eq!(
            read("F}", &p),
            Err(TurtleError::UnmatchedPolygonEnd { position: 1 })
        );
        assert_eq!(
            read("F{.f", &p),
            Err(TurtleError::UnclosedPolygon { position: 1 })
        );
    }

    #[test]
    fn limits_and_non_finite_values_are_errors() {
        let p = AbopParams {
            max_nodes: 2,
            ..params(90.0)
        };
        assert_eq!(
            read("FFF(0)F", &p),
            Err(TurtleError::TooManyNodes { limit: 2 })
        );
        assert_eq!(
            read("F(1e300)F(1e300)", &params(0.0)),
            Err(TurtleError::NonFinite { position: 0 })
        );
        assert_eq!(
            read("F!(1e300)F", &params(0.0)),
            Err(TurtleError::BadWidth { position: 1 })
        );
        // The parser finds an axiom's stray `]` at its column; a string that
        // rewriting made unbalanced reaches the turtle, which names the place.
        assert!(crate::lsystem::parse("turtle: abop\naxiom: F]\n", "t").is_err());
        let g = crate::lsystem::parse("turtle: abop\naxiom: FA\n", "t").unwrap();
        let mut unbalanced = g.axiom.clone();
        unbalanced[1] = b']';
        assert_eq!(
            interpret(
                &unbalanced,
                g.abop.as_ref().unwrap().axiom_params(),
                &params(0.0)
            ),
            Err(TurtleError::UnmatchedPop { position: 1 })
        );
    }
}
