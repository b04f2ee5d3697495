//! One module per subcommand.

pub mod check;
pub mod completions;
pub mod generate;
pub mod grammar;
pub mod man;
pub mod presets;
pub mod render;
pub mod simulate;
pub mod skeleton;
pub mod view;
