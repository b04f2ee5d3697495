//! The pipeline's one error type: which stage failed, on what, with the
//! stage's own error (what and where) as its source.

use std::path::PathBuf;

/// Why growing, meshing, simulating or writing a tree failed.
///
/// Each variant names the stage and the grammar or file it worked on; the
/// stage's own error, which says what and where, is the [`source`]
/// (`{:#}` with anyhow, or walk [`std::error::Error::source`]).
///
/// [`source`]: std::error::Error::source
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A name that is neither a built-in preset nor an existing file.
    #[error("`{name}` is neither a preset ({}) nor a file", crate::preset::names().collect::<Vec<_>>().join(", "))]
    UnknownSource {
        /// The name as given.
        name: String,
    },
    /// A grammar file that could not be read, or is over the reading limit.
    #[error(transparent)]
    Read(#[from] crate::output::ReadError),
    /// A grammar file that is not UTF-8 text.
    #[error("{}:{line}:{column}: not UTF-8 text (byte {byte:#04x})", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// 1-based line of the first bad byte.
        line: usize,
        /// 1-based column (characters) of the first bad byte.
        column: usize,
        /// The byte.
        byte: u8,
    },
    /// Grammar text that does not parse (the source says file:line:column).
    #[error(transparent)]
    Parse(#[from] crate::lsystem::ParseError),
    /// A grammar built in code that does not validate.
    #[error("grammar {grammar}: {message}")]
    Grammar {
        /// The grammar's name.
        grammar: String,
        /// What is wrong.
        message: String,
    },
    /// A pipeline option out of its range.
    #[error("{option} = {value}: {reason}")]
    InvalidOption {
        /// The option's name.
        option: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        reason: String,
    },
    /// Rewriting failed (the growth limit).
    #[error("rewriting {grammar}")]
    Rewrite {
        /// The grammar's name.
        grammar: String,
        /// Why.
        #[source]
        source: crate::lsystem::RewriteError,
    },
    /// The turtle could not read the string.
    #[error("reading {grammar} with the turtle{origin}")]
    Turtle {
        /// The grammar's file or name.
        grammar: String,
        /// Where the faulty symbol came from, when that is known (else empty).
        origin: String,
        /// Why.
        #[source]
        source: crate::turtle::TurtleError,
    },
    /// The skeleton has no branch, so there is nothing to mesh or move.
    #[error("{grammar}: the tree has no branch to mesh (its string has no letter A-Z)")]
    NoBranch {
        /// The grammar's name.
        grammar: String,
    },
    /// The meshes could not be built.
    #[error("building the meshes of {grammar}")]
    Mesh {
        /// The grammar's name.
        grammar: String,
        /// Why.
        #[source]
        source: crate::mesh::MeshError,
    },
    /// The simulation could not be set up, or stopped (it diverged).
    #[error("simulating {grammar}")]
    Sim {
        /// The grammar's name.
        grammar: String,
        /// Why.
        #[source]
        source: crate::sim::SimError,
    },
    /// The animation could not be recorded or encoded.
    #[error("animating {grammar}")]
    Animation {
        /// The grammar's name.
        grammar: String,
        /// Why.
        #[source]
        source: crate::export::animated::AnimatedError,
    },
    /// A texture could not be made or read (the source names the file or option).
    #[error("texturing")]
    Texture {
        /// Why.
        #[source]
        source: crate::texture::TextureError,
    },
    /// An output file could not be written (nothing is left behind).
    #[error("writing {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: crate::output::OutputError,
    },
    /// A stage would need more memory than the budget: nothing was allocated for it.
    #[error("{stage} {grammar}")]
    Budget {
        /// The stage (`rewriting`, `reading`, `simplifying`, `meshing`, `texturing`, `simulating`, `recording`).
        stage: &'static str,
        /// The grammar's name.
        grammar: String,
        /// The figure and the budget.
        #[source]
        source: crate::budget::OverBudget,
    },
    /// The observer asked to stop.
    #[error("cancelled")]
    Cancelled,
}
