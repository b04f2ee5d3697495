//! `sylva view`: the interactive tree editor (see [`crate::view`]).

pub use crate::view::Args;

/// Runs the command.
pub fn run(a: Args) -> anyhow::Result<()> {
    crate::view::run(a)
}
