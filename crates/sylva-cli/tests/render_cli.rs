//! `sylva render` run as a user would, on whatever adapter wgpu finds
//! (Mesa's llvmpipe in the tests): a source drawn by every model it accepts,
//! a scene with its seed, and flags that do not apply to a scene refused.

mod common;
use common::{sylva, text};

#[test]
fn a_source_is_drawn_by_every_model() {
    let dir = tempfile::tempdir().unwrap();
    for model in ["skeleton", "simplification", "segments", "rough", "hermite"] {
        let png = dir.path().join(format!("{model}.png"));
        let o = sylva(&[
            "render",
            "small-tree",
            "-n",
            "4",
            "--stochastic",
            "--seed",
            "2",
            "--model",
            model,
            "--radial-divisions",
            "6",
            "--size",
            "96x54",
            "-o",
            png.to_str().unwrap(),
        ]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{model}: {err}");
        assert!(out.contains(&format!("small-tree as {model}")), "{out}");
        let img = image::open(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (96, 54), "{model}");
        // Something drawn over the background: more than one colour.
        let first = img.get_pixel(0, 0);
        assert!(img.pixels().any(|p| p != first), "{model}: a blank image");
    }
}

#[test]
fn a_scene_takes_its_seed_and_refuses_tree_flags() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("a2.png");
    let o = sylva(&[
        "render",
        "--scene",
        "A2",
        "--seed",
        "4",
        "--size",
        "64x36",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).0.contains("scene a2 random"), "{}", text(&o).0);
    for flag in [
        &["--stochastic"][..],
        &["--simplify"],
        &["--max-symbols", "10"],
        &["--model", "rough"],
        &["--radial-divisions", "6"],
        &["--max-vertices", "10"],
        &["small-tree"],
    ] {
        let out = dir.path().join("x.png");
        let mut args = vec!["render", "--scene", "b2", "-o", out.to_str().unwrap()];
        args.extend(flag);
        let o = sylva(&args);
        assert_eq!(o.status.code(), Some(2), "{flag:?}");
        assert!(text(&o).1.contains("cannot be used with"), "{}", text(&o).1);
        assert!(!out.exists());
    }
}

#[test]
fn mesh_flags_of_a_source_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("x.png");
    let o = sylva(&[
        "render",
        "small-tree",
        "--model",
        "segments",
        "--radial-divisions",
        "2",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).1.contains("--radial-divisions = 2"),
        "{}",
        text(&o).1
    );
    assert!(!png.exists());
}

/// A species preset's keys (leaf cards, bark and leaf textures) reach the
/// picture as they reach `generate`'s files: textured differs from
/// `--no-textures`; the user's PNGs and bark textures without cards are
/// refused with what to do instead, before any file is written.
#[test]
fn a_source_is_drawn_with_its_textures() {
    let dir = tempfile::tempdir().unwrap();
    let draw = |name: &str, extra: &[&str]| {
        let png = dir.path().join(name);
        let mut args = vec!["render", "silver-birch", "-n", "6", "--size", "160x90"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", png.to_str().unwrap()]);
        let o = sylva(&args);
        (o, png)
    };
    let (o, textured) = draw("textured.png", &["--texture-size", "64"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let (o, flat) = draw("flat.png", &["--no-textures"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let (a, b) = (
        image::open(&textured).unwrap().to_rgb8(),
        image::open(&flat).unwrap().to_rgb8(),
    );
    let differ = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(differ > 20, "textures change the picture ({differ} pixels)");
    for (extra, needle) in [
        (
            &["--bark-texture", "mine.png"][..],
            "--bark-texture mine.png: the renderer draws Sylva's own textures",
        ),
        (
            &["--leaves", "triangles", "--bark-style", "plated"][..],
            "textures are drawn with leaf cards",
        ),
    ] {
        let (o, png) = draw("refused.png", extra);
        let err = text(&o).1;
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
        assert!(!png.exists(), "{extra:?}: nothing written");
    }
    let o = sylva(&[
        "render",
        "--scene",
        "e1",
        "--bark-style",
        "plated",
        "-o",
        "x.png",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o).1);
}
