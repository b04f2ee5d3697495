//! `sylva generate --compress`, `--sync` and `--max-joints`, run as a user
//! would: compressed files pass the Khronos glTF-Validator (tests/js/
//! validate.mjs) and `sylva check` decodes them; `--sync` writes the same
//! bytes; merged skins have at most the bones asked; misused flags exit
//! non-zero and write nothing.

mod common;
use common::{sylva, text};
use std::path::{Path, PathBuf};
use std::process::Command;

const TREE: [&str; 6] = ["small-tree", "-n", "6", "--stochastic", "--seed", "1"];

/// `sylva generate TREE extra... -o out`; its standard output (fails on error).
fn generate(extra: &[&str], out: &Path) -> String {
    let mut a = vec!["generate"];
    a.extend(TREE);
    a.extend(extra);
    a.extend(["-o", out.to_str().unwrap()]);
    let o = sylva(&a);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{a:?}: {stderr}");
    stdout
}

/// The validator's verdict on `files` (fails the test on an error or a warning).
fn validate(files: &[&Path]) {
    let js = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/js");
    assert!(
        js.join("node_modules/gltf-validator").is_dir(),
        "tests/js/node_modules is missing: run `npm ci --prefix tests/js` (scripts/test.sh does)"
    );
    let o = Command::new("node")
        .arg(js.join("validate.mjs"))
        .args(files)
        .current_dir(&js)
        .output()
        .expect("node must be installed (scripts/test.sh installs it)");
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
}

#[test]
fn compressed_files_validate_check_and_are_smaller() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.glb");
    let quantized = dir.path().join("quantized.glb");
    let meshopt = dir.path().join("meshopt.glb");
    generate(&[], &plain);
    generate(&["--compress", "quantize"], &quantized);
    generate(&["--compress", "meshopt"], &meshopt);
    validate(&[&plain, &quantized, &meshopt]);
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    assert!(
        size(&quantized) * 4 <= size(&plain) * 3,
        "a quarter smaller or more"
    );
    assert!(size(&meshopt) < size(&quantized));
    let plain_check = text(&sylva(&["check", plain.to_str().unwrap()])).0;
    for (file, requires) in [
        (&quantized, "requires: KHR_mesh_quantization (decoded)"),
        (
            &meshopt,
            "requires: KHR_mesh_quantization, EXT_meshopt_compression (decoded)",
        ),
    ] {
        let o = sylva(&["check", file.to_str().unwrap()]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{out}{err}");
        assert!(out.contains(requires), "{out}");
        // The same counts as the plain file's (the vertices decoded).
        for line in plain_check.lines().filter(|l| l.contains("vertices,")) {
            assert!(out.contains(line), "{line} not in\n{out}");
        }
    }
}

#[test]
fn sync_writes_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.glb"), dir.path().join("b.glb"));
    generate(&[], &a);
    generate(&["--sync"], &b);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn max_joints_merges_nodes_into_bones() {
    let dir = tempfile::tempdir().unwrap();
    let anim = ["--animate", "1", "--fps", "10"];
    let merged = dir.path().join("merged.glb");
    let out = generate(&[&anim[..], &["--max-joints", "100"]].concat(), &merged);
    // Bones: at most 100, each a connected run of the 640 nodes.
    let line = out.lines().find(|l| l.starts_with("animated:")).unwrap();
    let bones: usize = line["animated:".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(bones <= 100 && bones > 50, "{line}");
    assert!(
        line.contains("joints (640 nodes merged, --max-joints 100)"),
        "{line}"
    );
    let per_node = dir.path().join("per-node.glb");
    let out = generate(&[&anim[..], &["--max-joints", "0"]].concat(), &per_node);
    assert!(out.contains("animated: 640 joints, 11 frames"), "{out}");
    // The default is 128.
    let default = dir.path().join("default.glb");
    let out = generate(&anim, &default);
    assert!(out.contains("128 joints (640 nodes merged"), "{out}");
    let quantized = dir.path().join("quantized.glb");
    generate(
        &[&anim[..], &["--compress", "quantize"]].concat(),
        &quantized,
    );
    validate(&[&merged, &per_node, &default, &quantized]);
}

#[test]
fn misused_flags_exit_non_zero_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (extra, file, says) in [
        (
            &["--compress", "quantize"][..],
            "t.obj",
            "--compress: only for .glb output",
        ),
        (&["--compress", "zstd"][..], "t.glb", "invalid value 'zstd'"),
        (&["--max-joints", "64"][..], "t.glb", "--animate"),
        (
            &["--animate", "1", "--max-joints", "-3"][..],
            "t.glb",
            "'-3'",
        ),
        (
            &["--animate", "1", "--max-joints", "x"][..],
            "t.glb",
            "invalid value 'x'",
        ),
        // meshopt's encodings and the rig's bones are counted against the
        // budget before they are made.
        (
            &["--compress", "meshopt", "--max-memory", "5M"][..],
            "t.glb",
            "compressing small-tree: meshopt's encodings",
        ),
        (
            &["--animate", "30", "--max-memory", "11M"][..],
            "t.glb",
            "rigging small-tree: merging 640 nodes into at most 128 bones over 901 frames",
        ),
    ] {
        let out = dir.path().join(file);
        let mut a = vec!["generate"];
        a.extend(TREE);
        a.extend(extra);
        a.extend(["-o", out.to_str().unwrap()]);
        let o = sylva(&a);
        let (_, err) = text(&o);
        assert!(!o.status.success(), "{a:?}");
        assert!(err.contains(says), "{a:?}: {err}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "{a:?}");
    }
}
