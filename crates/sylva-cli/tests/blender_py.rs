//! Blender as a client: textured `.glb` files from `sylva generate` import
//! into Blender 5 (the `bpy` module, headless, through
//! tests/py/check_gltf_blender.py) with image textures on the bark and leaf
//! materials, the leaves' alpha reaching the Principled BSDF, a UV map on
//! every mesh, and, animated, an armature and an action as long as the clip.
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
    let actions = animated["actions"].as_array().unwrap();
    assert!(!actions.is_empty(), "{animated}");
    // The clip's length in Blender's frames (its scene rate, not the clip's).
    let scene_fps = animated["fps"].as_f64().unwrap();
    for a in actions {
        let f = a["frames"].as_array().unwrap();
        let frames = f[1].as_f64().unwrap() - f[0].as_f64().unwrap();
        assert!(
            (frames - seconds * scene_fps).abs() <= 1.0,
            "{a}: {frames} frames at {scene_fps} fps for {seconds} s (clip sampled at {fps})"
        );
    }
}
