//! Textured exports from the command line: `sylva generate` with leaf cards
//! and Sylva's textures validates with the Khronos glTF-Validator (no error,
//! no warning, no info) and loads into three.js with its texture slots filled
//! (tests/js/textured.mjs), static and animated, cards and triangles; the
//! texture flags and the grammar's keys follow their override rules, bad
//! values are refused with nothing written, a textured .obj writes its PNGs
//! beside its .mtl, and `sylva check` reports the materials.

mod common;
use common::{seen, sylva, text};
use serde_json::Value;
use std::path::Path;

/// Runs `sylva generate ARGS` and expects success.
fn generate(args: &[&str]) -> String {
    let mut a = vec!["generate"];
    a.extend(args);
    let o = sylva(&a);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{a:?}: {out}{err}");
    out
}

fn mesh<'a>(v: &'a Value, name: &str) -> &'a Value {
    v["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == name)
        .unwrap_or_else(|| panic!("no mesh {name}: {v}"))
}

/// The validator found nothing at all: no error, warning or info.
fn assert_clean(v: &Value) {
    let r = &v["validator"];
    assert_eq!(
        (
            r["errors"].as_u64(),
            r["warnings"].as_u64(),
            r["infos"].as_u64()
        ),
        (Some(0), Some(0), Some(0)),
        "{r}"
    );
}

/// Bark: base colour and normal map, tiling, opaque, one-sided, rough.
fn assert_textured_bark(v: &Value, size: u64) {
    let bark = mesh(v, "bark");
    let m = &bark["material"];
    assert_eq!(m["type"], "MeshStandardMaterial", "{m}");
    for slot in ["map", "normalMap"] {
        let t = &m[slot];
        assert_eq!(
            (t["width"].as_u64(), t["height"].as_u64()),
            (Some(size), Some(size)),
            "{slot}: {m}"
        );
        assert_eq!(
            (&t["wrapS"], &t["wrapT"]),
            (&"repeat".into(), &"repeat".into()),
            "{m}"
        );
        assert_eq!(t["mipmaps"], true, "{m}");
    }
    assert_eq!(m["map"]["srgb"], true, "{m}");
    assert_eq!(m["normalMap"]["srgb"], false, "{m}");
    assert_eq!(m["side"], "front");
    assert!((m["roughness"].as_f64().unwrap() - 0.9).abs() < 1e-6, "{m}");
    assert_eq!(m["metalness"], 0.0);
    assert!(bark["uv"] == true && bark["tangent"] == true, "{bark}");
}

/// Leaves: the atlas with alpha, alpha-tested (not blended), double-sided.
fn assert_textured_leaves(v: &Value) {
    let leaves = mesh(v, "leaves");
    let m = &leaves["material"];
    assert!(m["map"]["width"].as_u64().is_some(), "{m}");
    assert_eq!(
        (&m["map"]["wrapS"], &m["map"]["wrapT"]),
        (&"clamp".into(), &"clamp".into())
    );
    assert!(m["normalMap"].is_null(), "{m}");
    assert_eq!(m["alphaTest"], 0.5, "{m}");
    assert_eq!(m["transparent"], false, "{m}");
    assert_eq!(m["side"], "double");
    // Uvs for the atlas; no tangents without a normal map.
    assert!(
        leaves["uv"] == true && leaves["tangent"] == false,
        "{leaves}"
    );
}

#[test]
fn a_species_preset_generates_a_textured_tree_that_validates_and_loads_in_three_js() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("spruce.glb");
    // The grammar's keys: cards, plated bark, needles; no flag needed.
    let out = generate(&[
        "norway-spruce",
        "-n",
        "5",
        "--texture-size",
        "256",
        "-o",
        glb.to_str().unwrap(),
    ]);
    assert!(out.contains("crossed cards"), "{out}");
    assert!(out.contains("textures: bark plated 256x256"), "{out}");
    assert!(out.contains("leaves needles 256x256 (2x2 atlas)"), "{out}");
    let v = seen(&glb);
    assert_clean(&v);
    assert_textured_bark(&v, 256);
    assert_textured_leaves(&v);
    assert_eq!(v["images"].as_array().unwrap().len(), 3, "{v}");
    // colour type 6: RGBA.
    assert!(
        v["images"]
            .as_array()
            .unwrap()
            .iter()
            .all(|i| i["colorType"] == 6),
        "{v}"
    );

    // `sylva check` reports the materials and still checks the meshes.
    let o = sylva(&["check", glb.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(out.contains("materials:"), "{out}");
    assert!(
        out.contains("bark: base colour 256x256 image/png")
            && out.contains("normal map 256x256 image/png"),
        "{out}"
    );
    assert!(
        out.contains("leaves: base colour 256x256 image/png")
            && out.contains("alpha MASK at 0.5, double-sided"),
        "{out}"
    );
    // And in JSON, each mesh with its material.
    let o = sylva(&["check", "--json", glb.to_str().unwrap()]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let of = |name: &str| {
        v.as_array()
            .unwrap()
            .iter()
            .find(|m| m["name"] == name)
            .unwrap()["material"]
            .clone()
    };
    let (bark, leaves) = (of("bark"), of("leaves"));
    assert_eq!(bark["base_color"]["width"], 256, "{bark}");
    assert_eq!(bark["normal"]["mime_type"], "image/png", "{bark}");
    assert_eq!(leaves["alpha_mode"], "MASK", "{leaves}");
    assert_eq!(leaves["alpha_cutoff"], 0.5, "{leaves}");
    assert_eq!(leaves["double_sided"], true, "{leaves}");
}

#[test]
fn the_animated_textured_export_validates_and_plays_in_three_js() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("birch.glb");
    let out = generate(&[
        "silver-birch",
        "-n",
        "5",
        "--texture-size",
        "128",
        "--animate",
        "2",
        "--fps",
        "10",
        "-o",
        glb.to_str().unwrap(),
    ]);
    assert!(out.contains("animated:"), "{out}");
    let v = seen(&glb);
    assert_clean(&v);
    assert_textured_bark(&v, 128);
    assert_textured_leaves(&v);
    for name in ["bark", "leaves"] {
        assert_eq!(mesh(&v, name)["skinned"], true, "{v}");
    }
    let anim = &v["animations"][0];
    assert!(
        (anim["duration"].as_f64().unwrap() - 2.0).abs() < 1e-3,
        "{anim}"
    );
}

#[test]
fn textured_bark_over_triangle_leaves_validates_too() {
    let dir = tempfile::tempdir().unwrap();
    for (args, file) in [
        (
            vec!["small-tree", "-n", "5", "--bark-style", "smooth"],
            "static.glb",
        ),
        (
            vec![
                "small-tree",
                "-n",
                "5",
                "--bark-style",
                "furrowed",
                "--animate",
                "1",
            ],
            "animated.glb",
        ),
    ] {
        let glb = dir.path().join(file);
        let mut a = args.clone();
        a.extend(["--texture-size", "64", "-o", glb.to_str().unwrap()]);
        let out = generate(&a);
        assert!(
            out.contains("leaves flat") && out.contains("), triangles\n"),
            "{out}"
        );
        let v = seen(&glb);
        assert_clean(&v);
        assert_textured_bark(&v, 64);
        let leaves = &mesh(&v, "leaves")["material"];
        assert!(
            leaves["map"].is_null() && leaves["side"] == "double",
            "{leaves}"
        );
        assert_eq!(leaves["alphaTest"], 0.0, "{leaves}");
        assert_eq!(mesh(&v, "leaves")["tangent"], false);
        assert_eq!(mesh(&v, "leaves")["uv"], false, "flat leaves need no uvs");
    }
}

/// The materials of a .glb as (name, has a texture).
fn textured(glb: &Path) -> Vec<(String, bool)> {
    let bytes = std::fs::read(glb).unwrap();
    sylva::export::read_glb_materials(&bytes)
        .unwrap()
        .into_iter()
        .map(|m| (m.name, m.base_color.is_some()))
        .collect()
}

#[test]
fn flags_override_the_grammar_and_the_assignments_presets_stay_flat() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("t.glb");
    let g = glb.to_str().unwrap();
    let t = |b: bool, l: bool| vec![("bark".to_string(), b), ("leaves".to_string(), l)];
    for (args, want, leaves) in [
        // The assignment's presets: flat, triangles, as before.
        (vec!["small-tree"], t(false, false), "triangles"),
        (
            vec!["small-tree", "--model", "rough"],
            t(false, false),
            "squares",
        ),
        // Cards turn textures on.
        (
            vec!["small-tree", "--leaves", "cards"],
            t(true, true),
            "cards",
        ),
        // A leaf form makes cards.
        (
            vec!["small-tree", "--leaf-form", "lobed"],
            t(true, true),
            "cards",
        ),
        // The grammar's cards, overridden.
        (
            vec!["norway-spruce", "--leaves", "triangles"],
            t(true, false),
            "triangles",
        ),
        (
            vec!["norway-spruce", "--no-textures"],
            t(false, false),
            "crossed cards",
        ),
        (
            vec!["silver-birch", "--leaves", "squares", "--no-textures"],
            t(false, false),
            "squares",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["-n", "5", "--texture-size", "32", "-o", g]);
        let out = generate(&a);
        assert!(out.contains(&format!("), {leaves}\n")), "{args:?}: {out}");
        assert_eq!(textured(&glb), want, "{args:?}");
    }
    // The flag's bark style wins over the grammar's.
    let out = generate(&[
        "norway-spruce",
        "-n",
        "3",
        "--bark-style",
        "smooth",
        "--texture-size",
        "32",
        "-o",
        g,
    ]);
    assert!(
        out.contains("bark smooth 32x32") && out.contains("leaves needles"),
        "{out}"
    );
    let out = generate(&[
        "silver-birch",
        "-n",
        "3",
        "--leaf-form",
        "lobed",
        "--texture-size",
        "32",
        "-o",
        g,
    ]);
    assert!(
        out.contains("bark smooth 32x32") && out.contains("leaves lobed"),
        "{out}"
    );
}

#[test]
fn bad_texture_flags_fail_clearly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("t.glb");
    let g = glb.to_str().unwrap();
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"no png here").unwrap();
    let opaque = dir.path().join("opaque.png");
    let img = sylva::texture::Image {
        width: 8,
        height: 8,
        pixels: vec![[10, 90, 10, 255]; 64],
    };
    std::fs::write(&opaque, img.to_png()).unwrap();
    let (j, op) = (junk.to_str().unwrap(), opaque.to_str().unwrap());
    let stl = dir.path().join("t.stl");
    for (args, want, status) in [
        (
            vec!["--leaves", "cones"],
            "invalid value 'cones' for '--leaves <KIND>'",
            2,
        ),
        (
            vec!["--bark-style", "rough"],
            "[possible values: smooth, furrowed, plated]",
            2,
        ),
        (
            vec!["--leaf-form", "pinnate"],
            "[possible values: ovate, lobed, needles]",
            2,
        ),
        (
            vec!["--texture-size", "1000"],
            "a texture side must be a power of two from 16 to 8192",
            2,
        ),
        (
            vec!["--texture-size", "16384"],
            "a texture side must be a power of two",
            2,
        ),
        (
            vec!["--leaf-atlas-grid", "2x2"],
            "--leaf-texture <FILE.png>",
            2,
        ),
        (
            vec!["--leaf-texture", op, "--leaf-atlas-grid", "0x2"],
            "the columns must be 1..=64",
            2,
        ),
        (
            vec!["--leaf-texture", op, "--leaf-atlas-grid", "2"],
            "expected COLSxROWS",
            2,
        ),
        (
            vec!["--no-textures", "--bark-style", "smooth"],
            "cannot be used with",
            2,
        ),
        (
            vec!["--bark-style", "smooth", "--bark-texture", j],
            "cannot be used with",
            2,
        ),
        (vec!["--bark-texture", j], "junk.png", 1),
        (
            vec!["--bark-texture", "/nonexistent/b.png"],
            "/nonexistent/b.png",
            1,
        ),
        (vec!["--leaf-texture", op], "every texel is opaque", 1),
        (
            vec!["--leaves", "triangles", "--leaf-form", "ovate"],
            "--leaf-form: leaf textures go on leaf cards",
            1,
        ),
    ] {
        let mut a = vec!["generate", "small-tree", "-n", "3"];
        a.extend(&args);
        a.extend(["-o", g]);
        let o = sylva(&a);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(status), "{args:?}: {out}{err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!glb.exists(), "{args:?} wrote {g}");
    }
    let o = sylva(&[
        "generate",
        "small-tree",
        "-n",
        "2",
        "--bark-style",
        "plated",
        "-o",
        stl.to_str().unwrap(),
    ]);
    let (_, err) = text(&o);
    assert!(
        !o.status.success() && err.contains("--bark-style: .stl output has no materials"),
        "{err}"
    );
    assert!(!stl.exists());
    // A grammar's bad key: its file, line and column.
    let lsys = dir.path().join("t.lsys");
    std::fs::write(&lsys, "axiom: F\nleaves: needles\n").unwrap();
    let o = sylva(&["generate", lsys.to_str().unwrap(), "-o", g]);
    let (_, err) = text(&o);
    assert!(
        !o.status.success()
            && err.contains("t.lsys:2:9")
            && err.contains("`leaves`: `needles` is not one of cards, triangles, squares"),
        "{err}"
    );
    assert!(!glb.exists());
}

#[test]
fn a_textured_obj_writes_its_pngs_beside_the_mtl_or_none_of_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("tree.obj");
    let out = generate(&[
        "norway-spruce",
        "-n",
        "3",
        "--texture-size",
        "32",
        "-o",
        obj.to_str().unwrap(),
    ]);
    let names = [
        "tree.obj",
        "tree.mtl",
        "tree_bark.png",
        "tree_bark_normal.png",
        "tree_leaves.png",
    ];
    for n in names {
        let p = dir.path().join(n);
        assert!(p.is_file(), "{n}");
        assert!(
            out.contains(&format!("wrote     {}", p.display())),
            "{n}: {out}"
        );
    }
    let mtl = std::fs::read_to_string(dir.path().join("tree.mtl")).unwrap();
    for line in [
        "map_Kd tree_bark.png",
        "norm tree_bark_normal.png",
        "map_Kd tree_leaves.png",
        "map_d tree_leaves.png",
    ] {
        assert!(mtl.contains(line), "{line}: {mtl}");
    }
    for n in &names[2..] {
        let png = std::fs::read(dir.path().join(n)).unwrap();
        sylva::texture::Image::from_png(&png, n).unwrap();
    }
    // A PNG that cannot be written (a folder in its place): checked before
    // any work, and nothing of the set is written.
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("tree.obj");
    std::fs::create_dir(dir.path().join("tree_bark_normal.png")).unwrap();
    let o = sylva(&[
        "generate",
        "norway-spruce",
        "-n",
        "3",
        "--texture-size",
        "32",
        "-o",
        obj.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(
        !o.status.success() && err.contains("tree_bark_normal.png"),
        "{out}{err}"
    );
    assert!(!out.contains("grammar:"), "refused before growing: {out}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["tree_bark_normal.png"]);
}

/// The `leaves:` line of `generate`'s report: (vertices, leafy branches, per branch).
fn leaf_report(out: &str) -> (u64, u64, u64) {
    let line = out
        .lines()
        .find(|l| l.starts_with("leaves:"))
        .unwrap_or_else(|| panic!("no leaves line: {out}"));
    let nums: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    (nums[0], nums[2], nums[3])
}

#[test]
fn the_grammars_leaf_keys_set_how_many_leaves_and_flags_win() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("keys.lsys");
    std::fs::write(
        &g,
        "axiom: FA\nalpha: 0.2\niterations: 3\nleaves: cards\nleaves_density: 3\nleaves_cutoff: 10\nleaf_size: 2\nA -> F[+FA][-FA]\n",
    )
    .unwrap();
    let glb = dir.path().join("t.glb");
    let (g, glb) = (g.to_str().unwrap(), glb.to_str().unwrap());
    let keys = leaf_report(&generate(&[g, "--no-textures", "-o", glb]));
    assert!(keys.1 > 0, "every branch is leafy at cutoff 10: {keys:?}");
    assert_eq!(keys, (keys.1 * 3 * 4, keys.1, 3), "three cards per branch");
    let flags = leaf_report(&generate(&[
        g,
        "--no-textures",
        "--leaves-density",
        "5",
        "--leaves-cutoff",
        "0",
        "-o",
        glb,
    ]));
    assert_eq!(flags, (0, 0, 5), "the flags win: no leafy branch below 0");
    // A bad key is refused at its place, a bad flag by its name; nothing written.
    std::fs::write(
        dir.path().join("bad.lsys"),
        "axiom: FA\nleaf_size: 0\nA -> F\n",
    )
    .unwrap();
    let bad = dir.path().join("bad.lsys");
    let never = dir.path().join("never.glb");
    let never = never.to_str().unwrap();
    for (args, needle) in [
        (
            vec![bad.to_str().unwrap(), "-o", never],
            "bad.lsys:2:12: `leaf_size`: `0` is not a number above 0",
        ),
        (vec![g, "--leaf-size", "0", "-o", never], "--leaf-size = 0"),
    ] {
        let mut a = vec!["generate"];
        a.extend(args);
        let o = sylva(&a);
        let err = text(&o).1;
        assert_eq!(o.status.code(), Some(1), "{a:?}: {err}");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert!(!Path::new(never).exists(), "{a:?}: nothing written");
    }
}
