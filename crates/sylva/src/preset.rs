//! Built-in grammars: text files in `presets/`, compiled into the binary.

use crate::lsystem::{parse, Grammar};

/// Built-in presets: (name, grammar text).
pub const PRESETS: &[(&str, &str)] = &[
    ("small-tree", include_str!("../presets/small-tree.lsys")),
    ("fan-tree", include_str!("../presets/fan-tree.lsys")),
    ("tiny-tree", include_str!("../presets/tiny-tree.lsys")),
    ("fern-2d", include_str!("../presets/fern-2d.lsys")),
    ("ternary", include_str!("../presets/ternary.lsys")),
    ("bush", include_str!("../presets/bush.lsys")),
    ("conifer", include_str!("../presets/conifer.lsys")),
    ("willow", include_str!("../presets/willow.lsys")),
    ("weed", include_str!("../presets/weed.lsys")),
];

/// Names of the built-in presets.
pub fn names() -> impl Iterator<Item = &'static str> {
    PRESETS.iter().map(|(n, _)| *n)
}

/// The grammar text of a preset.
pub fn text(name: &str) -> Option<&'static str> {
    PRESETS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The parsed grammar of a preset.
pub fn get(name: &str) -> Option<Grammar> {
    let g = parse(text(name)?, name).expect("built-in presets parse (tested)");
    Some(g)
}

/// The first comment line of a preset: what it is.
pub fn description(name: &str) -> Option<&'static str> {
    let first = text(name)?.lines().next()?;
    let d = first.trim_start_matches('#').trim();
    Some(d.split_once(": ").map_or(d, |(_, rest)| rest))
}
