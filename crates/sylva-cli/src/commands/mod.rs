//! One module per subcommand.

pub mod grammar;
pub mod presets;
pub mod render;
pub mod simulate;
pub mod skeleton;
pub mod view;
