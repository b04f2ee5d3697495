//! The grammar and skeleton commands, run as a user would: outputs, figures,
//! and errors (clear message, non-zero exit, no file left behind).

use std::path::Path;
use std::process::Output;

mod common;
use common::{sylva, text};

fn stdout(o: &Output) -> String {
    text(o).0
}

fn stderr(o: &Output) -> String {
    text(o).1
}

#[test]
fn presets_are_listed() {
    let o = sylva(&["presets"]);
    assert!(o.status.success());
    for name in sylva::preset::names() {
        assert!(stdout(&o).contains(name), "{name} missing");
    }
    let o = sylva(&["presets", "--show", "small-tree"]);
    assert!(stdout(&o).contains("axiom: BBBBBA"));
}

#[test]
fn grammar_prints_length_and_counts() {
    let o = sylva(&["grammar", "small-tree", "-n", "8"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("length:     14545 symbols"), "{out}");
    assert!(out.contains("A:256"), "{out}");
    let o = sylva(&["grammar", "small-tree", "-n", "1", "--print"]);
    assert_eq!(
        stdout(&o).trim(),
        "\\B\\B\\B\\B\\B[++BB[--C][++C][__C][^^C]A]/////+BBB[--C][++C][__C][^^C]A"
    );
}

#[test]
fn skeleton_prints_figures_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    let o = sylva(&[
        "skeleton",
        "small-tree",
        "-n",
        "8",
        "--simplify",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("nodes:        1791 (2560 before simplification)"),
        "{out}"
    );
    assert!(out.contains("leaves:       1280"), "{out}");
    assert!(out.contains("total length: 512.0000"), "{out}");
    assert!(
        out.contains("(-2.7138, 0.0000, -3.1014) to (2.9526, 5.6396, 3.4080)"),
        "{out}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let nodes = v["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 1791);
    assert_eq!(nodes[0]["parent"], serde_json::Value::Null);
    assert_eq!(nodes[1]["parent"], 0);
    assert_eq!(nodes[0]["a0"].as_f64().unwrap() as f32, 0.2f32);
}

#[test]
fn json_presets_are_read_by_name() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../sylva/presets/tp3-presets.json"
    );
    let spec = format!("{path}:SmallTree");
    let o = sylva(&["grammar", &spec, "-n", "8"]);
    assert!(stdout(&o).contains("14545"), "{}", stderr(&o));
    let o = sylva(&["grammar", path]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("pick one of"), "{}", stderr(&o));
}

fn fails_with(args: &[&str], needle: &str) {
    let o = sylva(args);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains(needle),
        "{args:?}: expected `{needle}` in: {}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.lsys");
    std::fs::write(&bad, "axiom: A\nA -> B\nA (1.5) -> C\n").unwrap();
    let bad = bad.to_str().unwrap();
    fails_with(
        &["grammar", bad],
        "bad.lsys:3:4: symbol `A`: probability 1.5 is outside (0, 1]",
    );
    fails_with(&["grammar", "no-such-tree"], "neither a preset");
    fails_with(
        &["grammar", "small-tree", "-n", "65"],
        "over the limit of 64",
    );
    fails_with(
        &[
            "grammar",
            "small-tree",
            "-n",
            "30",
            "--max-symbols",
            "1000000",
        ],
        "max_symbols = 1000000",
    );
    let unbalanced = dir.path().join("u.lsys");
    std::fs::write(&unbalanced, "axiom: A]B\n").unwrap();
    fails_with(
        &["skeleton", unbalanced.to_str().unwrap()],
        "u.lsys:1:9: this `]` of the axiom closes no `[`",
    );
    fails_with(
        &["skeleton", "small-tree", "--simplify", "NaN"],
        "threshold",
    );
}

#[test]
fn no_partial_file_on_failure() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("out.json");
    let o = sylva(&[
        "skeleton",
        "small-tree",
        "-n",
        "30",
        "--max-symbols",
        "1000",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(!json.exists());
    // A folder that does not exist: an error, and nothing written anywhere.
    let missing = dir.path().join("no/such/dir/out.json");
    let o = sylva(&[
        "skeleton",
        "small-tree",
        "--json",
        missing.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot create"), "{}", stderr(&o));
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    assert!(!Path::new(&missing).exists());
}

#[test]
fn textbook_grammars_print_their_parameters_and_export_polygons() {
    let o = sylva(&["grammar", "honda-2.6a", "-n", "1", "--print"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o).trim(),
        "!(10)F(1)[&(45)B(0.6,7.069999999999999)]/(137.5)A(0.9,7.069999999999999)"
    );
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("plant.json");
    let o = sylva(&[
        "skeleton",
        "plant-1.26",
        "-n",
        "3",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let polygons = v["polygons"].as_array().unwrap();
    assert!(!polygons.is_empty());
    assert!(polygons[0]["vertices"].as_array().unwrap().len() >= 3);
    assert!(v["nodes"][0]["color"].is_u64());
    // Errors of the textbook dialect: file:line:column.
    let bad = dir.path().join("bad.lsys");
    std::fs::write(&bad, "turtle: abop\naxiom: A(1)\nA(x) -> F(x * y)\n").unwrap();
    fails_with(
        &["grammar", bad.to_str().unwrap()],
        "bad.lsys:3:15: undefined name `y`",
    );
    std::fs::write(
        &bad,
        "turtle: abop\naxiom: A(1)\nA(x) -> A(x - 1)F(1 / x)\n",
    )
    .unwrap();
    fails_with(
        &["skeleton", bad.to_str().unwrap(), "-n", "3"],
        "bad.lsys:3:21: division by zero at iteration 2, module A(0)",
    );
}
