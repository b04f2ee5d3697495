//! The assignment's turtle (`turtle: tp3`): reads a derived string into a
//! [`Skeleton`], as the assignment says.
//!
//! The turtle starts at the identity. A letter `A`-`Z` creates a node, child of
//! the current one, from the turtle's position along its local +Y for `alpha`,
//! radius `a0` = parent's `a1` (root: `alpha`) and `a1 = a0 * decay`; the turtle
//! moves to its end and the node becomes current. `[`/`]` push and pop (node,
//! turtle). `+ -` rotate about local x by ±theta, `/ \` about local y, `^ _`
//! about local z, composed in the turtle's frame (T <- T * R). Other bytes are
//! ignored. Orientation and position are kept in f64.

use super::{TurtleError, DEFAULT_MAX_NODES, MAX_DEPTH};
use crate::skeleton::{NodeId, Skeleton};
use glam::{DMat3, DVec3};

/// Turtle parameters, usually taken from the grammar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurtleParams {
    /// Rotation angle, radians.
    pub theta: f64,
    /// Segment length and root radius.
    pub alpha: f64,
    /// Radius factor per segment.
    pub decay: f64,
    /// Node limit, checked as nodes are made.
    pub max_nodes: usize,
}

impl TurtleParams {
    /// The parameters of a grammar, with the default node limit.
    pub fn of(g: &crate::lsystem::Grammar) -> Self {
        TurtleParams {
            theta: g.theta,
            alpha: g.alpha,
            decay: g.decay,
            max_nodes: DEFAULT_MAX_NODES,
        }
    }
}

/// Bytes of one saved turtle (what each open `[` holds on the stack).
pub(super) const STATE_BYTES: usize = std::mem::size_of::<State>();

#[derive(Clone, Copy)]
struct State {
    rot: DMat3,
    pos: DVec3,
    node: Option<NodeId>,
    radius: f64,
}

/// Reads `symbols` into a skeleton.
pub fn interpret(symbols: &[u8], p: &TurtleParams) -> Result<Skeleton, TurtleError> {
    let (c, s) = (p.theta.cos(), p.theta.sin());
    let rx = |sign: f64| DMat3::from_cols_array(&[1., 0., 0., 0., c, sign * s, 0., -sign * s, c]);
    let ry = |sign: f64| DMat3::from_cols_array(&[c, 0., -sign * s, 0., 1., 0., sign * s, 0., c]);
    let rz = |sign: f64| DMat3::from_cols_array(&[c, sign * s, 0., -sign * s, c, 0., 0., 0., 1.]);
    let mut rot_of = [None; 256];
    for (b, m) in [
        (b'+', rx(1.)),
        (b'-', rx(-1.)),
        (b'/', ry(1.)),
        (b'\\', ry(-1.)),
        (b'^', rz(1.)),
        (b'_', rz(-1.)),
    ] {
        rot_of[b as usize] = Some(m);
    }
    let letters = symbols.iter().filter(|b| b.is_ascii_uppercase()).count();
    if letters > p.max_nodes {
        return Err(TurtleError::TooManyNodes { limit: p.max_nodes });
    }
    let mut sk = Skeleton {
        nodes: Vec::with_capacity(letters),
        ..Skeleton::default()
    };
    let mut t = State {
        rot: DMat3::IDENTITY,
        pos: DVec3::ZERO,
        node: None,
        radius: p.alpha,
    };
    let mut stack: Vec<State> = Vec::new();
    for (i, &b) in symbols.iter().enumerate() {
        match b {
            b'A'..=b'Z' => {
                let dir = t.rot.y_axis;
                let p0 = t.pos;
                let p1 = p0 + dir * p.alpha;
                let a0 = t.radius;
                let a1 = a0 * p.decay;
                let (q1, r1) = (p1.as_vec3(), a1 as f32);
                if !(q1.is_finite() && r1.is_finite() && (a0 as f32).is_finite()) {
                    return Err(TurtleError::NonFinite { position: i });
                }
                let id = sk.push(t.node, p0.as_vec3(), q1, a0 as f32, r1);
                t = State {
                    rot: t.rot,
                    pos: p1,
                    node: Some(id),
                    radius: a1,
                };
            }
            b'[' => {
                if stack.len() == MAX_DEPTH {
                    return Err(TurtleError::TooDeep {
                        position: i,
                        limit: MAX_DEPTH,
                    });
                }
                stack.push(t)
            }
            b']' => {
                t = stack
                    .pop()
                    .ok_or(TurtleError::UnmatchedPop { position: i })?
            }
            _ => {
                if let Some(r) = rot_of[b as usize] {
                    t.rot *= r;
                }
            }
        }
    }
    Ok(sk)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(theta: f64) -> TurtleParams {
        TurtleParams {
            theta,
            alpha: 1.0,
            decay: 0.5,
            max_nodes: DEFAULT_MAX_NODES,
        }
    }

    #[test]
    fn letters_grow_along_local_y() {
        let s = interpret(b"AB", &params(0.3)).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s.nodes[1].p0, glam::Vec3::Y);
        assert_eq!(s.nodes[1].p1, 2.0 * glam::Vec3::Y);
        assert_eq!(
            (s.nodes[0].a0, s.nodes[0].a1, s.nodes[1].a1),
            (1.0, 0.5, 0.25)
        );
        assert_eq!(s.nodes[1].parent, Some(NodeId(0)));
    }

    #[test]
    fn rotations_follow_the_right_hand_rule() {
        let q = std::f64::consts::FRAC_PI_2;
        // + about x: +Y goes to +Z.
        let s = interpret(b"+A", &params(q)).unwrap();
        assert!((s.nodes[0].p1 - glam::Vec3::Z).length() < 1e-6);
        // ^ about z: +Y goes to -X.
        let s = interpret(b"^A", &params(q)).unwrap();
        assert!((s.nodes[0].p1 + glam::Vec3::X).length() < 1e-6);
        // / about y then + about the new local x: composed in the turtle's frame.
        let s = interpret(b"/+A", &params(q)).unwrap();
        // Ry(90) maps local x to -Z; rotating +Y about -Z by 90 gives +X.
        assert!(
            (s.nodes[0].p1 - glam::Vec3::X).length() < 1e-6,
            "{:?}",
            s.nodes[0].p1
        );
    }

    #[test]
    fn brackets_restore_node_and_turtle() {
        let s = interpret(b"A[+B]C", &params(0.5)).unwrap();
        assert_eq!(s.nodes[2].parent, Some(NodeId(0)));
        assert_eq!(s.nodes[2].p1, 2.0 * glam::Vec3::Y);
        assert_eq!(s.nodes[2].a0, s.nodes[0].a1);
    }

    #[test]
    fn unmatched_pop_is_an_error_with_position() {
        assert_eq!(
            interpret(b"A]B", &params(0.5)),
            Err(TurtleError::UnmatchedPop { position: 1 })
        );
    }

    #[test]
    fn node_limit_is_checked_before_work() {
        let p = TurtleParams {
            max_nodes: 2,
            ..params(0.5)
        };
        assert_eq!(
            interpret(b"AAA", &p),
            Err(TurtleError::TooManyNodes { limit: 2 })
        );
    }

    #[test]
    fn overflowing_sizes_are_errors_not_infinities() {
        let p = TurtleParams {
            alpha: 1e300,
            ..params(0.5)
        };
        assert_eq!(
            interpret(b"+AB", &p),
            Err(TurtleError::NonFinite { position: 1 })
        );
        let p = TurtleParams {
            alpha: 1.0,
            decay: 1e30,
            ..params(0.5)
        };
        assert_eq!(
            interpret(b"AB", &p),
            Err(TurtleError::NonFinite { position: 1 })
        );
    }

    #[test]
    fn nesting_is_bounded() {
        let mut s = vec![b'['; MAX_DEPTH];
        s.push(b'A');
        s.extend(std::iter::repeat_n(b']', MAX_DEPTH));
        assert_eq!(interpret(&s, &params(0.5)).unwrap().len(), 1);
        let deeper = vec![b'['; MAX_DEPTH + 1];
        assert_eq!(
            interpret(&deeper, &params(0.5)),
            Err(TurtleError::TooDeep {
                position: MAX_DEPTH,
                limit: MAX_DEPTH
            })
        );
    }
}
