//! Helpers shared by the CLI tests: run the built `sylva` binary as a user would.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `sylva` with `args` and waits for it.
pub fn sylva(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(args)
        .output()
        .expect("run sylva")
}

/// Its standard output and standard error, as text.
pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `tests/js`, with the Node packages its scripts import installed.
#[allow(dead_code)] // Not every test crate runs Node.
pub fn js_dir() -> PathBuf {
    let js = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/js");
    assert!(
        js.join("node_modules/gltf-validator").is_dir() && js.join("node_modules/three").is_dir(),
        "tests/js/node_modules is missing: run `npm ci --prefix tests/js` (needs Node.js and npm)"
    );
    js
}

/// The JSON line that tests/js's `script` prints for `glb`.
#[allow(dead_code)] // Not every test crate runs Node.
pub fn node_json(script: &str, glb: &Path) -> serde_json::Value {
    let o = Command::new("node")
        .arg(js_dir().join(script))
        .arg(glb)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run `node` ({e}): install Node.js, then `npm ci --prefix tests/js`")
        });
    let (out, err) = text(&o);
    assert!(o.status.success(), "{script}: {out}{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with('{'))
        .expect("a JSON line");
    serde_json::from_str(line).unwrap()
}

/// What the validator and three.js saw in `glb` (tests/js/textured.mjs).
#[allow(dead_code)] // Not every test crate runs Node.
pub fn seen(glb: &Path) -> serde_json::Value {
    node_json("textured.mjs", glb)
}
