//! `sylva generate --lod N`, run as a user would: the levels are nodes
//! `<name>_LOD0..` of one `.glb` that passes the Khronos glTF-Validator
//! with no error and no warning and loads into three.js (tests/js/
//! textured.mjs) with the impostor's colour and normal maps in its
//! material; mesh level k has at most a 4^k-th of level 0's triangles and the impostor at most 64; animated, the mesh levels share
//! one skin and clip; without a GPU adapter the file
//! gets the mesh levels only, said on standard error; misused flags exit
//! non-zero and write nothing.

mod common;
use common::{seen, sylva, text};
use std::process::Command;

/// The triangles of each level from `generate`'s report, level 0 first.
fn level_triangles(report: &str) -> Vec<u64> {
    report
        .lines()
        .filter(|l| l.contains("_LOD"))
        .map(|l| {
            let words: Vec<&str> = l.split_whitespace().collect();
            let at = words.iter().position(|w| w.contains("_LOD")).unwrap();
            words[at + 1].parse().unwrap()
        })
        .collect()
}

fn generate(args: &[&str]) -> (String, String) {
    let mut a = vec!["generate"];
    a.extend(args);
    let o = sylva(&a);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{a:?}: {err}");
    (out, err)
}

#[test]
fn levels_validate_load_and_shrink_by_quarters_down_to_the_impostor() {
    let dir = tempfile::tempdir().unwrap();
    let cards = dir.path().join("birch.glb");
    let triangles = dir.path().join("small.glb");
    let (out, _) = generate(&[
        "silver-birch",
        "-n",
        "7",
        "--leaves",
        "cards",
        "--lod",
        "3",
        "--compress",
        "quantize",
        "--texture-size",
        "128",
        "--impostor-size",
        "64",
        "-o",
        cards.to_str().unwrap(),
    ]);
    let (out2, _) = generate(&[
        "small-tree",
        "-n",
        "7",
        "--lod",
        "4",
        "--impostor-size",
        "64",
        "-o",
        triangles.to_str().unwrap(),
    ]);
    for (report, levels, name) in [(&out, 3, "silver-birch"), (&out2, 4, "small-tree")] {
        let tris = level_triangles(report);
        assert_eq!(tris.len(), levels, "{report}");
        // Level k at most a 4^k-th of level 0 (so LOD1 a quarter).
        for k in 1..levels - 1 {
            assert!(
                tris[k] << (2 * k) <= tris[0],
                "level {k}: {tris:?}\n{report}"
            );
        }
        assert!(tris[levels - 1] <= 64, "the impostor: {tris:?}");
        assert!(report.contains(&format!("{name}_LOD{} 16 triangles (impostor", levels - 1)));
    }
    for (file, levels, name) in [(&cards, 3, "silver-birch"), (&triangles, 4, "small-tree")] {
        let s = seen(file);
        assert_eq!(s["validator"]["errors"], 0, "{s}");
        assert_eq!(s["validator"]["warnings"], 0, "{s}");
        let meshes = s["meshes"].as_array().unwrap();
        for k in 0..levels {
            let level = format!("{name}_LOD{k}");
            assert!(
                meshes
                    .iter()
                    .any(|m| m["name"].as_str().unwrap().starts_with(&level)),
                "{level} in {s}"
            );
        }
        let imp = meshes
            .iter()
            .find(|m| m["name"] == format!("{name}_LOD{}", levels - 1))
            .unwrap();
        let m = &imp["material"];
        assert_eq!(m["alphaTest"], 0.5, "{imp}");
        assert_eq!(m["map"]["width"], 4 * 64, "{imp}");
        assert_eq!(m["normalMap"]["height"], 2 * 64, "{imp}");
        assert_eq!(imp["tangent"], true);
    }
    // `sylva check` reads every level, each without defects.
    let o = sylva(&["check", cards.to_str().unwrap()]);
    let (report, err) = text(&o);
    assert!(o.status.success(), "{report}{err}");
    assert_eq!(report.matches("=> ok").count(), 3, "{report}");
    assert!(
        report.contains("silver-birch_LOD2: 32 vertices, 16 triangles"),
        "{report}"
    );
}

#[test]
fn animated_levels_share_one_skin_and_clip() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("anim.glb");
    let (out, _) = generate(&[
        "silver-birch",
        "-n",
        "6",
        "--lod",
        "3",
        "--animate",
        "1",
        "--fps",
        "10",
        "--texture-size",
        "64",
        "--impostor-size",
        "32",
        "--compress",
        "quantize",
        "-o",
        file.to_str().unwrap(),
    ]);
    assert!(out.contains("animated: "), "{out}");
    let s = seen(&file);
    assert_eq!(s["validator"]["errors"], 0, "{s}");
    assert_eq!(s["validator"]["warnings"], 0, "{s}");
    assert_eq!(s["animations"][0]["duration"], 1.0, "{s}");
    for m in s["meshes"].as_array().unwrap() {
        let name = m["name"].as_str().unwrap();
        // The mesh levels follow the skin; the impostor stands still.
        let impostor = name == "silver-birch_LOD2";
        assert_eq!(m["skinned"], !impostor, "{m}");
    }
}

#[test]
fn without_an_adapter_the_mesh_levels_are_written_and_the_user_told() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.glb");
    // No adapter on Linux: the only backend asked for is Direct3D 12.
    let o = Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(["generate", "small-tree", "-n", "6", "--lod", "3", "-o"])
        .arg(&out)
        .env("WGPU_BACKEND", "dx12")
        .output()
        .unwrap();
    let (report, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("no GPU adapter to draw the impostor"), "{err}");
    assert!(report.contains("no impostor (no GPU adapter)"), "{report}");
    assert_eq!(level_triangles(&report).len(), 2, "{report}");
    let s = seen(&out);
    assert_eq!(s["validator"]["errors"], 0, "{s}");
    assert_eq!(s["validator"]["warnings"], 0, "{s}");
}

#[test]
fn misused_lod_flags_exit_non_zero_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (extra, file, says) in [
        (&["--lod", "1"][..], "t.glb", "'1'"),
        (&["--lod", "9"][..], "t.glb", "'9'"),
        (
            &["--lod", "3"][..],
            "t.obj",
            "--lod 3: only for .glb output",
        ),
        (
            &["--lod", "3"][..],
            "t.stl",
            "--lod 3: only for .glb output",
        ),
        (&["--lod", "3", "--impostor-size", "8"][..], "t.glb", "'8'"),
        (&["--impostor-size", "64"][..], "t.glb", "--lod <N>"),
    ] {
        let out = dir.path().join(file);
        let mut a = vec!["generate", "small-tree", "-n", "4"];
        a.extend(extra);
        a.extend(["-o", out.to_str().unwrap()]);
        let o = sylva(&a);
        let (_, err) = text(&o);
        assert!(!o.status.success(), "{a:?}");
        assert!(err.contains(says), "{a:?}: {err}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "{a:?}");
    }
}
