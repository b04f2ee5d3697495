//! The turtles: they read a derived string into a [`crate::Skeleton`].
//!
//! - `tp3.rs`: the assignment's turtle (`turtle: tp3`, the default): every
//!   letter draws, one angle, rotations about local x, y, z.
//! - `abop.rs`: the textbook's turtle (`turtle: abop`, ABOP sections 1.5,
//!   2.2, 2.3): H, L, U, `F(l)`, angles in degrees, `$`, widths `!`,
//!   polygons `{ . }`, colours `'` `;`, tropism.
//!
//! Both check the node limit before work and keep their state in f64.

pub mod abop;
mod tp3;

pub use tp3::{interpret, TurtleParams};

/// The default most nodes one skeleton may have (about 1.5 GB of nodes).
pub const DEFAULT_MAX_NODES: usize = 20_000_000;

/// The most `[` open at once (each saved turtle takes about 100 bytes).
pub const MAX_DEPTH: usize = 1 << 20;

/// Bytes of one saved turtle state, the larger of the two turtles' (what
/// each open `[` holds on the stack).
pub const STATE_BYTES: usize = if tp3::STATE_BYTES > abop::STATE_BYTES {
    tp3::STATE_BYTES
} else {
    abop::STATE_BYTES
};

/// Why the turtle could not read a string.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TurtleError {
    /// A `]` with nothing pushed.
    #[error("`]` at symbol {position} (0-based) has no matching `[`")]
    UnmatchedPop {
        /// Its index in the string.
        position: usize,
    },
    /// More nodes than the limit.
    #[error("the skeleton would have more than max_nodes = {limit} nodes")]
    TooManyNodes {
        /// The limit in force.
        limit: usize,
    },
    /// More nested `[` than [`MAX_DEPTH`].
    #[error("`[` at symbol {position} (0-based) nests deeper than the limit of {limit}")]
    TooDeep {
        /// Its index in the string.
        position: usize,
        /// The limit in force.
        limit: usize,
    },
    /// A node whose position or radius does not fit in an f32 (alpha or decay too large).
    #[error("the node of symbol {position} (0-based) has a non-finite position or radius (a length, alpha or decay too large)")]
    NonFinite {
        /// Its index in the string.
        position: usize,
    },
    /// A `!(w)` whose width is negative or does not fit in an f32.
    #[error("`!` at module {position} (0-based) sets a width that is negative or too large")]
    BadWidth {
        /// Its index in the string.
        position: usize,
    },
    /// A `}` with no polygon open.
    #[error("`}}` at module {position} (0-based) closes no polygon (no `{{` before it)")]
    UnmatchedPolygonEnd {
        /// Its index in the string.
        position: usize,
    },
    /// A `{` never closed.
    #[error("`{{` at module {position} (0-based) opens a polygon that no `}}` closes")]
    UnclosedPolygon {
        /// Its index in the string.
        position: usize,
    },
}

impl TurtleError {
    /// The index in the string of the module the error is about, if any.
    pub fn position(&self) -> Option<usize> {
        match *self {
            TurtleError::UnmatchedPop { position }
            | TurtleError::TooDeep { position, .. }
            | TurtleError::NonFinite { position }
            | TurtleError::BadWidth { position }
            | TurtleError::UnmatchedPolygonEnd { position }
            | TurtleError::UnclosedPolygon { position } => Some(position),
            TurtleError::TooManyNodes { .. } => None,
        }
    }
}
