//! `sylva generate` and `sylva check`, run as a user would: files written,
//! counts printed, the checks of the written files, and errors (clear
//! message, non-zero exit, no file left behind). The last test hands a
//! generated file to the Khronos validator and three.js (needs
//! `npm ci --prefix tests/js`).

use std::path::{Path, PathBuf};
mod common;
use common::{sylva, text};

fn field(out: &str, key: &str) -> String {
    out.lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no `{key}` line in:\n{out}"))
        .to_string()
}

#[test]
fn generate_writes_a_glb_that_checks_clean() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("tree.glb");
    let o = sylva(&["generate", "small-tree", "-o", glb.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    // SmallTree, 8 iterations: 2560 nodes, 1 root, 1280 tips; L 4, R 5
    // (rings of R + 1 vertices: the seam column).
    assert_eq!(field(&out, "nodes:"), "nodes:    2560");
    let bark = field(&out, "bark:");
    assert!(
        bark.contains(&format!("{} vertices", 6 * (1 + 2560 * 4) + 1 + 1280)),
        "{bark}"
    );
    assert!(
        bark.contains(&format!("{} triangles", 2 * 5 * 4 * 2560 + 5 * 1281)),
        "{bark}"
    );
    assert!(bark.contains("hermite, L 4, R 5"), "{bark}");
    let time = field(&out, "time:");
    for stage in ["rewrite", "turtle", "simplify", "mesh", "write"] {
        assert!(time.contains(stage), "{time}");
    }
    assert!(glb.is_file());
    let o = sylva(&["check", glb.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    // 10,241 rings of R + 1 = 6 (the seam column) and 1,281 cap centres.
    assert!(out.contains("bark: 62727 vertices"), "{out}");
    assert_eq!(out.matches("=> ok").count(), 2, "{out}");
    // JSON reports.
    let o = sylva(&["check", "--json", glb.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v[0]["name"], "bark");
    assert_eq!(v[0]["ok"], true);
    assert_eq!(v[0]["report"]["boundary_edges"], 0);
    // Non-manifold edges: R per branch point (511 nodes with two children).
    assert_eq!(v[0]["report"]["non_manifold_edges"], 5 * 511);
}

#[test]
fn generate_writes_obj_with_mtl_and_every_option_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("rough.OBJ");
    let o = sylva(&[
        "generate",
        "small-tree",
        "-n",
        "5",
        "--stochastic",
        "--seed",
        "7",
        "--simplify",
        "--model",
        "rough",
        "--radial-divisions",
        "6",
        "--leaves-cutoff",
        "0.5",
        "--leaves-density",
        "3",
        "-o",
        obj.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        field(&out, "nodes:").contains("before simplification"),
        "{out}"
    );
    assert!(field(&out, "bark:").contains("rough, R 6"), "{out}");
    assert!(field(&out, "leaves:").contains("x 3)"), "{out}");
    let mtl = dir.path().join("rough.mtl");
    assert!(mtl.is_file() && obj.is_file());
    let text_obj = std::fs::read_to_string(&obj).unwrap();
    assert!(text_obj.contains("mtllib rough.mtl\n"));
    let o = sylva(&["check", obj.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    // Same seed, same file; another seed, other leaves.
    let again = dir.path().join("again.obj");
    let other = dir.path().join("other.obj");
    for (p, seed) in [(&again, "7"), (&other, "8")] {
        let o = sylva(&[
            "generate",
            "small-tree",
            "-n",
            "5",
            "--stochastic",
            "--seed",
            seed,
            "--simplify",
            "--model",
            "rough",
            "--radial-divisions",
            "6",
            "--leaves-cutoff",
            "0.5",
            "--leaves-density",
            "3",
            "-o",
            p.to_str().unwrap(),
        ]);
        assert!(o.status.success());
    }
    let body = |p: &Path| {
        let t = std::fs::read_to_string(p).unwrap();
        t.lines().skip(2).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(body(&obj), body(&again));
    assert_ne!(body(&obj), body(&other));
}

#[test]
fn bad_arguments_fail_clearly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = |n: &str| dir.path().join(n);
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["small-tree".into(), "-o".into(), s(&path("t.ply"))],
            "unknown output extension `.ply`",
        ),
        (
            vec!["small-tree".into(), "-o".into(), s(&path("noext"))],
            "no extension",
        ),
        (
            vec![
                "small-tree".into(),
                "--radial-divisions".into(),
                "2".into(),
                "-o".into(),
                s(&path("a.glb")),
            ],
            "--radial-divisions = 2",
        ),
        (
            vec![
                "small-tree".into(),
                "--length-divisions".into(),
                "0".into(),
                "-o".into(),
                s(&path("a.glb")),
            ],
            "--length-divisions = 0",
        ),
        (
            vec![
                "small-tree".into(),
                "--leaves-cutoff".into(),
                "NaN".into(),
                "-o".into(),
                s(&path("a.glb")),
            ],
            "--leaves-cutoff = NaN",
        ),
        (
            vec![
                "small-tree".into(),
                "--leaves-density".into(),
                "100000".into(),
                "-o".into(),
                s(&path("a.glb")),
            ],
            "--leaves-density = 100000",
        ),
        (
            vec![
                "small-tree".into(),
                "--model".into(),
                "smooth".into(),
                "-o".into(),
                s(&path("a.glb")),
            ],
            "invalid value 'smooth' for '--model <MODEL>'",
        ),
        (
            vec![
                "small-tree".into(),
                "--max-vertices".into(),
                "1000".into(),
                "-o".into(),
                s(&path("a.glb")),
            ],
            "over --max-vertices = 1000",
        ),
        (
            vec![
                "small-tree".into(),
                "--simplify=-1".into(),
                "-o".into(),
                s(&path("a.glb")),
            ],
            "--simplify -1",
        ),
        (
            vec!["no-such-tree".into(), "-o".into(), s(&path("a.glb"))],
            "neither a preset",
        ),
        (
            vec!["small-tree".into(), "-o".into(), s(&path("missing/a.glb"))],
            "cannot create",
        ),
    ];
    for (args, want) in cases {
        let mut a = vec!["generate".to_string()];
        a.extend(args);
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = sylva(&refs);
        let (_, err) = text(&o);
        assert!(!o.status.success(), "{a:?} succeeded");
        assert!(err.contains(want), "{a:?}: `{err}` lacks `{want}`");
    }
    // Nothing was written, not even temporary files.
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
    // check: missing file, not a mesh, a broken GLB.
    let o = sylva(&["check", &s(&path("none.glb"))]);
    assert!(!o.status.success() && text(&o).1.contains("cannot read"));
    std::fs::write(path("x.txt"), "hello").unwrap();
    let o = sylva(&["check", &s(&path("x.txt"))]);
    assert!(!o.status.success() && text(&o).1.contains("use .glb, .obj or .stl"));
    std::fs::write(path("bad.glb"), b"glTF\x02\0\0\0\x10\0\0\0garbage!").unwrap();
    let o = sylva(&["check", &s(&path("bad.glb"))]);
    assert!(
        !o.status.success() && text(&o).1.contains("invalid GLB"),
        "{:?}",
        text(&o)
    );
    // A bark with a hole fails the check.
    std::fs::write(
        path("open.obj"),
        "o bark\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let o = sylva(&["check", &s(&path("open.obj"))]);
    let (out, err) = text(&o);
    assert!(!o.status.success(), "{out}");
    assert!(
        out.contains("FAILED: 3 boundary edges") && err.contains("1 of 1 mesh(es) failed"),
        "{out}{err}"
    );
}

#[test]
fn the_generated_glb_validates_and_loads_in_three_js_standing_up() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("tree.glb");
    let o = sylva(&["generate", "small-tree", "-o", glb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o).1);
    let node = |script: &str| common::node_json(script, &glb);
    let v = node("validate.mjs");
    assert_eq!(
        (v["errors"].as_u64(), v["warnings"].as_u64()),
        (Some(0), Some(0)),
        "{v}"
    );
    let b = node("bounds.mjs");
    let names: Vec<_> = b["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(names, ["bark", "leaves"]);
    let f = |k: &str| -> Vec<f64> {
        b[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (lo, hi) = (f("min"), f("max"));
    let height = hi[1] - lo[1];
    // Standing on the ground (y = 0) and growing up: SmallTree is 5.9 high.
    assert!(lo[1].abs() < 1e-3 && hi[1] > 5.5, "{b}");
    // Centred over its root in x and z (not lying along them).
    for k in [0, 2] {
        assert!(
            lo[k] < 0.0 && hi[k] > 0.0 && (hi[k] - lo[k]) < 2.0 * height,
            "{b}"
        );
    }
}

#[test]
fn generate_renders_a_preview_beside_the_export() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("tree.glb");
    let png = dir.path().join("tree.png");
    let o = sylva(&[
        "generate",
        "small-tree",
        "-n",
        "6",
        "-o",
        glb.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--png-size",
        "320x180",
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(field(&out, "preview:").contains("320x180"), "{out}");
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (320, 180));
    // Sky at the top, ground at the bottom, and bark or leaves in between.
    let sky = img.get_pixel(5, 5).0;
    assert!(sky[2] > sky[0] && sky[2] > 150, "sky {sky:?}");
    let ground = img.get_pixel(5, 175).0;
    assert!(
        ground[1] > ground[0] && ground[1] > ground[2],
        "ground {ground:?}"
    );
    let tree = img.pixels().filter(|p| p.0[1] < 120 && p.0[2] < 80).count();
    assert!(tree > 500, "only {tree} dark tree pixels");

    // A preview that cannot be written as PNG is refused before any work.
    let o = sylva(&[
        "generate",
        "small-tree",
        "-o",
        glb.to_str().unwrap(),
        "--png",
        "x.jpg",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("use a .png name"));
}

#[test]
fn a_tree_without_branches_is_refused_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let grammar = dir.path().join("empty.lsys");
    std::fs::write(&grammar, "axiom: +-[]\n").unwrap();
    let glb = dir.path().join("empty.glb");
    let o = sylva(&[
        "generate",
        grammar.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("no branch to mesh"), "{}", text(&o).1);
    assert!(!glb.exists());
}

#[test]
fn textbook_presets_generate_a_glb_and_a_picture() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["honda-2.6a", "plant-1.26"] {
        let glb = dir.path().join(format!("{name}.glb"));
        let png = dir.path().join(format!("{name}.png"));
        let o = sylva(&[
            "generate",
            name,
            "-n",
            "5",
            "-o",
            glb.to_str().unwrap(),
            "--png",
            png.to_str().unwrap(),
            "--png-size",
            "160x120",
        ]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{name}: {err}");
        assert!(field(&out, "leaves:").contains("vertices"), "{out}");
        assert!(glb.metadata().unwrap().len() > 1000, "{name}");
        assert!(png.metadata().unwrap().len() > 1000, "{name}");
        let o = sylva(&["check", glb.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", text(&o).1);
    }
}
