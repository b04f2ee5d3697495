//! Blender as a client: textured `.glb` files from `sylva generate` import
//! into Blender 5 (the `bpy` module, headless, through
//! tests/py/check_gltf_blender.py) with image textures on the bark and leaf
//! materials, the leaves' alpha reaching the Principled BSDF, a UV map on
//! every mesh, and, animated, an armature and an action as long as the clip;
//! levels of detail come in as objects named `<name>_LOD<k>`.
//!
//! Runs with `SYLVA_TEST_PYTHON` (scripts/test.sh sets it to its virtual
//! environment, where it installs bpy==5.0.1). Without it, or without bpy in
//! it, the test says so and passes, except under CI (`CI=true`), where it fails.

mod common;
use common::{sylva, text};
use serde_json::Value;
use std::process::Command;

/// The Python with bpy, or `None` (after saying why) when there is none
/// outside CI; fails under CI.
fn blender_python() -> Option<String> {
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    let missing = |why: String| {
        assert!(
            !ci,
            "CI=true but {why}: run scripts/test.sh (it installs bpy==5.0.1)"
        );
        eprintln!("skipping the Blender check: {why}");
        None
    };
    let Ok(py) = std::env::var("SYLVA_TEST_PYTHON") else {
        return missing("SYLVA_TEST_PYTHON is not set".into());
    };
    let o = Command::new(&py)
        .args(["-c", "import bpy; print(bpy.app.version_string)"])
        .output();
    match o {
        Ok(o) if o.status.success() => Some(py),
        Ok(o) => missing(format!("{py} cannot import bpy: {}", text(&o).1.trim())),
        Err(e) => missing(format!("cannot run {py}: {e}")),
    }
}

#[test]
fn textured_exports_import_into_blender_with_their_textures_uvs_and_animation() {
    let Some(py) = blender_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let still = dir.path().join("spruce.glb");
    let moving = dir.path().join("birch.glb");
    let (seconds, fps) = (2.0, 12.0);
    for (args, path) in [
        (vec!["norway-spruce", "-n", "5"], &still),
        (
            vec!["silver-birch", "-n", "5", "--animate", "2", "--fps", "12"],
            &moving,
        ),
    ] {
        let mut a = vec!["generate"];
        a.extend(args);
        a.extend(["--texture-size", "128", "-o", path.to_str().unwrap()]);
        let o = sylva(&a);
        assert!(o.status.success(), "{a:?}: {}", text(&o).1);
    }
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/py/check_gltf_blender.py"
    );
    let o = Command::new(&py)
        .arg(script)
        .arg(&still)
        .arg(&moving)
        .output()
        .unwrap();
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let reports: Vec<Value> = out
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(reports.len(), 2, "{out}");
    for r in &reports {
        let mats = &r["materials"];
        let bark = &mats["bark"];
        let leaves = &mats["leaves"];
        assert_eq!(bark["images"].as_array().map(Vec::len), Some(2), "{r}");
        assert_eq!(bark["base_color_image"], true, "{r}");
        assert_eq!(bark["normal_map"], true, "{r}");
        assert_eq!(leaves["images"].as_array().map(Vec::len), Some(1), "{r}");
        assert_eq!(leaves["base_color_image"], true, "{r}");
        assert_eq!(leaves["alpha_from_image"], true, "{r}");
        for image in bark["images"].as_array().unwrap() {
            assert_eq!(image, &serde_json::json!([128, 128]), "{r}");
        }
        // (The importer adds a shape for the bones of an armature, an
        // Icosphere with no material: not the tree's.)
        for list in ["meshes", "uv_meshes"] {
            for name in ["bark", "leaves"] {
                assert!(
                    r[list].as_array().unwrap().iter().any(|m| m == name),
                    "{list} lacks {name}: {r}"
                );
            }
        }
    }
    assert_eq!(reports[0]["armatures"], 0, "{}", reports[0]);
    let animated = &reports[1];
    assert_eq!(animated["armatures"], 1, "{animated}");
    assert_actions_last(animated, seconds, fps);
}

/// The report's actions (at least one) each last the clip's `seconds` in
/// Blender's frames (its scene rate, not the clip's `fps`).
fn assert_actions_last(report: &Value, seconds: f64, fps: f64) {
    let actions = report["actions"].as_array().unwrap();
    assert!(!actions.is_empty(), "{report}");
    let scene_fps = report["fps"].as_f64().unwrap();
    for a in actions {
        let f = a["frames"].as_array().unwrap();
        let frames = f[1].as_f64().unwrap() - f[0].as_f64().unwrap();
        assert!(
            (frames - seconds * scene_fps).abs() <= 1.0,
            "{a}: {frames} frames at {scene_fps} fps for {seconds} s (clip sampled at {fps})"
        );
    }
}

/// Runs tests/py/check_gltf_blender.py on `files`; its exit status and
/// one report per file.
fn blender_reports(py: &str, files: &[&std::path::Path]) -> (bool, Vec<Value>) {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/py/check_gltf_blender.py"
    );
    let o = Command::new(py).arg(script).args(files).output().unwrap();
    let (out, _) = text(&o);
    let reports = out
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (o.status.success(), reports)
}

#[test]
fn quantized_and_rigged_exports_import_into_blender_and_meshopt_is_refused() {
    let Some(py) = blender_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let tree = ["small-tree", "-n", "6", "--stochastic", "--seed", "1"];
    let path = |name: &str| dir.path().join(name);
    let (plain, quantized, meshopt, animated) = (
        path("plain.glb"),
        path("quantized.glb"),
        path("meshopt.glb"),
        path("animated.glb"),
    );
    let (seconds, fps) = (2.0, 12.0);
    for (extra, out) in [
        (vec![], &plain),
        (vec!["--compress", "quantize"], &quantized),
        (vec!["--compress", "meshopt"], &meshopt),
        (
            vec![
                "--compress",
                "quantize",
                "--animate",
                "2",
                "--fps",
                "12",
                "--max-joints",
                "128",
            ],
            &animated,
        ),
    ] {
        let mut a = vec!["generate"];
        a.extend(tree);
        a.extend(extra);
        a.extend(["-o", out.to_str().unwrap()]);
        let o = sylva(&a);
        assert!(o.status.success(), "{a:?}: {}", text(&o).1);
    }
    let (ok, reports) = blender_reports(&py, &[&plain, &quantized, &animated]);
    assert!(ok, "{reports:?}");
    let [plain_r, quant_r, anim_r] = &reports[..] else {
        panic!("{reports:?}")
    };
    // The quantized meshes come back with the plain ones' vertices, in place.
    let height = {
        let b = &plain_r["bounds"]["bark"];
        b[1][1].as_f64().unwrap() - b[0][1].as_f64().unwrap()
    };
    for name in ["bark", "leaves"] {
        assert_eq!(
            plain_r["vertices"][name], quant_r["vertices"][name],
            "{quant_r}"
        );
        for corner in 0..2 {
            for k in 0..3 {
                let a = plain_r["bounds"][name][corner][k].as_f64().unwrap();
                let b = quant_r["bounds"][name][corner][k].as_f64().unwrap();
                assert!((a - b).abs() <= 1e-4 * height, "{name}: {a} vs {b}");
            }
        }
    }
    // At most --max-joints bones, an action as long as the clip.
    assert_eq!(anim_r["armatures"], 1, "{anim_r}");
    let bones = anim_r["bones"].as_u64().unwrap();
    assert!(bones <= 128 && bones > 64, "{bones} bones: {anim_r}");
    assert_actions_last(anim_r, seconds, fps);
    // Blender 5's importer does not know EXT_meshopt_compression, which
    // the meshopt file requires: it refuses the file (the README says so).
    let (ok, reports) = blender_reports(&py, &[&meshopt]);
    assert!(!ok, "{reports:?}");
    let error = reports[0]["error"].as_str().unwrap_or_default();
    assert!(error.contains("EXT_meshopt_compression"), "{error}");
}

#[test]
fn levels_of_detail_import_into_blender_by_name_with_the_impostor_textured() {
    let Some(py) = blender_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("birch.glb");
    let a = [
        "generate",
        "silver-birch",
        "-n",
        "6",
        "--leaves",
        "cards",
        "--lod",
        "3",
        "--compress",
        "quantize",
        "--texture-size",
        "128",
        "--impostor-size",
        "32",
        "-o",
        file.to_str().unwrap(),
    ];
    let o = sylva(&a);
    assert!(o.status.success(), "{a:?}: {}", text(&o).1);
    let (ok, reports) = blender_reports(&py, &[&file]);
    assert!(ok, "{reports:?}");
    let r = &reports[0];
    assert_eq!(
        r["meshes"],
        serde_json::json!([
            "silver-birch_LOD0",
            "silver-birch_LOD1",
            "silver-birch_LOD2"
        ]),
        "{r}"
    );
    assert_eq!(r["uv_meshes"], r["meshes"], "{r}");
    let imp = &r["materials"]["impostor"];
    assert_eq!(
        imp["images"],
        serde_json::json!([[128, 64], [128, 64]]),
        "{r}"
    );
    assert_eq!(imp["base_color_image"], true, "{r}");
    assert_eq!(imp["normal_map"], true, "{r}");
    assert_eq!(imp["alpha_from_image"], true, "{r}");
    // Every level stands where the full tree does (quantized, each under
    // its own transform).
    let top = |name: &str| r["bounds"][name][1][1].as_f64().unwrap();
    let h = top("silver-birch_LOD0");
    for name in ["silver-birch_LOD1", "silver-birch_LOD2"] {
        assert!(
            (top(name) - h).abs() < 0.1 * h,
            "{name}: {} vs {h}",
            top(name)
        );
    }
    // Animated: one armature of at most 128 bones drives every mesh level.
    let moving = dir.path().join("moving.glb");
    let mut a = a.to_vec();
    let last = a.len() - 1;
    a[last] = moving.to_str().unwrap();
    a.extend(["--animate", "2", "--fps", "12"]);
    let o = sylva(&a);
    assert!(o.status.success(), "{a:?}: {}", text(&o).1);
    let (ok, reports) = blender_reports(&py, &[&moving]);
    assert!(ok, "{reports:?}");
    let r = &reports[0];
    assert_eq!(r["armatures"], 1, "{r}");
    let bones = r["bones"].as_u64().unwrap();
    assert!(bones <= 128 && bones > 32, "{bones} bones: {r}");
    assert_actions_last(r, 2.0, 12.0);
    for level in [
        "silver-birch_LOD0",
        "silver-birch_LOD1",
        "silver-birch_LOD2",
    ] {
        assert!(
            r["meshes"].as_array().unwrap().iter().any(|m| m == level),
            "{level}: {r}"
        );
    }
}
