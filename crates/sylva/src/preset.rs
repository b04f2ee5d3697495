//! Built-in grammars: text files in `presets/`, compiled into the binary:
//! the assignment's and ours in its dialect, and the textbook's figures
//! (`turtle: abop`) named after them.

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
    ("honda-2.6a", include_str!("../presets/honda-2.6a.lsys")),
    ("honda-2.6b", include_str!("../presets/honda-2.6b.lsys")),
    ("honda-2.6c", include_str!("../presets/honda-2.6c.lsys")),
    ("honda-2.6d", include_str!("../presets/honda-2.6d.lsys")),
    (
        "sympodial-2.7",
        include_str!("../presets/sympodial-2.7.lsys"),
    ),
    ("ternary-2.8a", include_str!("../presets/ternary-2.8a.lsys")),
    ("ternary-2.8b", include_str!("../presets/ternary-2.8b.lsys")),
    ("ternary-2.8c", include_str!("../presets/ternary-2.8c.lsys")),
    ("ternary-2.8d", include_str!("../presets/ternary-2.8d.lsys")),
    (
        "hogeweg-1.31a",
        include_str!("../presets/hogeweg-1.31a.lsys"),
    ),
    (
        "hogeweg-1.31b",
        include_str!("../presets/hogeweg-1.31b.lsys"),
    ),
    (
        "hogeweg-1.31c",
        include_str!("../presets/hogeweg-1.31c.lsys"),
    ),
    (
        "hogeweg-1.31d",
        include_str!("../presets/hogeweg-1.31d.lsys"),
    ),
    (
        "hogeweg-1.31e",
        include_str!("../presets/hogeweg-1.31e.lsys"),
    ),
    ("plant-1.26", include_str!("../presets/plant-1.26.lsys")),
    (
        "norway-spruce",
        include_str!("../presets/norway-spruce.lsys"),
    ),
    ("silver-birch", include_str!("../presets/silver-birch.lsys")),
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
