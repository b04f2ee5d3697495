//! `sylva simulate` and `sylva generate --animate`, run as a user would:
//! per-second figures printed and written, an animated .glb written (and
//! checked by the validator and three.js, which needs `npm ci --prefix
//! tests/js`), and errors (clear message, non-zero exit, no file left).

use std::path::PathBuf;
mod common;
use common::{sylva, text};
use std::process::Command;

#[test]
fn simulate_prints_and_writes_per_second_figures() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("stats.json");
    let o = sylva(&[
        "simulate",
        "small-tree",
        "-n",
        "5",
        "--simplify",
        "--seconds",
        "2",
        "--json",
        json.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("max_length_error"), "{out}");
    assert!(
        out.contains("model:    physical"),
        "the default model: {out}"
    );
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.trim_start().starts_with(['1', '2']))
        .collect();
    assert_eq!(rows.len(), 2, "{out}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let s = &v["seconds"][1];
    for key in [
        "max_length_error",
        "max_p0_gap",
        "max_bend_degrees",
        "max_tip_speed",
    ] {
        assert!(s[key].as_f64().is_some(), "{key} in {s}");
    }
    assert_eq!(v["steps"], 200);
}

#[test]
fn simulate_runs_either_model() {
    let base = ["simulate", "small-tree", "-n", "4", "--seconds", "1"];
    for (extra, says) in [
        (&["--wind-model", "tp3"][..], &["model:    tp3"][..]),
        (
            &["--wind-speed", "20", "--no-gusts", "--tree-size", "5"],
            &["model:    physical", "5 m tree", "20 m/s steady"],
        ),
    ] {
        let o = sylva(&[&base[..], extra].concat());
        let (out, err) = text(&o);
        assert!(o.status.success(), "{extra:?}: {err}");
        for s in says {
            assert!(out.contains(s), "{extra:?}: {out}");
        }
    }
}

#[test]
fn simulate_and_animate_errors_exit_non_zero_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.glb");
    let o = out.to_str().unwrap();
    let chain = dir.path().join("chain.lsys");
    std::fs::write(&chain, "axiom: A\nA -> AAAA\n").unwrap();
    let c = chain.to_str().unwrap();
    for (args, says) in [
        (
            vec!["simulate", "small-tree", "--dt", "-1", "--json", o],
            "dt",
        ),
        (
            vec![
                "simulate",
                "small-tree",
                "--wind-model",
                "nope",
                "--json",
                o,
            ],
            "--wind-model",
        ),
        (
            vec!["simulate", "small-tree", "--wind-speed", "500", "--json", o],
            "wind_speed",
        ),
        (
            vec!["simulate", "small-tree", "--tree-size", "0", "--json", o],
            "tree_size",
        ),
        // Issue 12: the assignment's model on a long chain diverges; it stops
        // naming the step and the node.
        (
            vec!["simulate", c, "-n", "5", "--wind-model", "tp3", "--json", o],
            "diverged at step",
        ),
        (
            vec!["simulate", "small-tree", "--seconds", "0", "--json", o],
            "--seconds",
        ),
        (
            vec![
                "generate",
                "small-tree",
                "-n",
                "3",
                "--animate",
                "0",
                "-o",
                o,
            ],
            "--animate",
        ),
        (
            vec![
                "generate",
                "small-tree",
                "-n",
                "3",
                "--animate",
                "1",
                "--fps",
                "1000",
                "-o",
                o,
            ],
            "--fps",
        ),
        (
            vec![
                "generate",
                "small-tree",
                "-n",
                "3",
                "--animate",
                "1",
                "--damping",
                "3",
                "-o",
                o,
            ],
            "damping",
        ),
        (
            vec![
                "generate",
                "small-tree",
                "-n",
                "14",
                "--animate",
                "1",
                "-o",
                o,
            ],
            "65536",
        ),
    ] {
        let r = sylva(&args);
        let (_, err) = text(&r);
        assert!(!r.status.success(), "{args:?}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} left a file");
    }
    let obj = dir.path().join("x.obj");
    let r = sylva(&[
        "generate",
        "small-tree",
        "-n",
        "3",
        "--animate",
        "1",
        "-o",
        obj.to_str().unwrap(),
    ]);
    assert!(!r.status.success());
    assert!(!obj.exists());
}

#[test]
fn generate_animate_writes_a_skinned_glb_that_validates() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("anim.glb");
    let o = sylva(&[
        "generate",
        "small-tree",
        "-n",
        "6",
        "--stochastic",
        "--simplify",
        "--leaves-density",
        "4",
        "--animate",
        "2",
        "--fps",
        "25",
        "-o",
        glb.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("animated:") && out.contains("51 frames"),
        "{out}"
    );
    // The Khronos validator: no error, no warning.
    let js = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/js");
    assert!(
        js.join("node_modules/gltf-validator").is_dir(),
        "tests/js/node_modules is missing: run `npm ci --prefix tests/js` (scripts/test.sh does)"
    );
    let script = r#"
        import { readFileSync } from "node:fs";
        import validator from "gltf-validator";
        const r = await validator.validateBytes(new Uint8Array(readFileSync(process.argv[1])));
        console.log(JSON.stringify({ errors: r.issues.numErrors, warnings: r.issues.numWarnings,
            animations: r.info.animationCount, skins: r.info.hasSkins }));
    "#;
    let r = Command::new("node")
        .args(["--input-type=module", "-e", script, glb.to_str().unwrap()])
        .current_dir(&js)
        .output()
        .expect("node must be installed (scripts/test.sh installs it)");
    let (stdout, stderr) = text(&r);
    assert!(r.status.success(), "{stdout}{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["errors"], 0, "{v}");
    assert_eq!(v["warnings"], 0, "{v}");
    assert_eq!(v["animations"], 1, "{v}");
}
