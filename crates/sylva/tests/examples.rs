//! The examples of `examples/` run as tests: each example's body is a
//! function its `main` calls, included here and run into a scratch folder,
//! and what it returns and writes is checked.

use std::path::PathBuf;
use sylva::export::{read_glb, read_obj};
use sylva::mesh::check::check;

// Each example's `main` is for `cargo run --example`; only its body runs here.
#[allow(dead_code)]
#[path = "../examples/grow_and_export.rs"]
mod grow_and_export;

#[allow(dead_code)]
#[path = "../examples/animated_gltf.rs"]
mod animated_gltf;

#[allow(dead_code)]
#[path = "../examples/custom_grammar.rs"]
mod custom_grammar;

#[allow(dead_code)]
#[path = "../examples/plain_arrays.rs"]
mod plain_arrays;

#[allow(dead_code)]
#[path = "../examples/textures.rs"]
mod textures;

/// A fresh folder for one test, removed by the test when it passes.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sylva-examples-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn grow_and_export_writes_clean_glb_and_obj() {
    let dir = scratch("export");
    let files = grow_and_export::grow_and_export(&dir).unwrap();
    let names: Vec<_> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
        .collect();
    assert_eq!(names, ["tree.glb", "tree.obj", "tree.mtl"]);
    let glb = read_glb(&std::fs::read(&files[0]).unwrap()).unwrap();
    let obj = read_obj(&std::fs::read_to_string(&files[1]).unwrap()).unwrap();
    for meshes in [&glb, &obj] {
        let names: Vec<_> = meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["bark", "leaves"]);
        let bark = check(&meshes[0].mesh);
        assert_eq!((bark.boundary_edges, bark.inconsistent_edges), (0, 0));
        assert!(meshes[1].mesh.triangle_count() > 0);
    }
    assert_eq!(
        glb[0].mesh.triangle_count(),
        obj[0].mesh.triangle_count(),
        "the two formats hold the same bark"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn animated_gltf_writes_a_skinned_clip() {
    let dir = scratch("animated");
    let path = dir.join("animated.glb");
    let r = animated_gltf::animated_gltf(&path).unwrap();
    // D2's tree: 895 nodes merged into at most 128 bones; 2 s at 24 fps
    // from frame 0; dt 0.01 s.
    assert_eq!((r.nodes, r.frames, r.steps), (895, 49, 200));
    assert!(r.joints <= 128 && r.joints > 64, "{} joints", r.joints);
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[0..4], b"glTF");
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
    assert_eq!(
        json["skins"][0]["joints"].as_array().unwrap().len(),
        r.joints
    );
    assert_eq!(json["animations"][0]["name"], "wind");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn custom_grammar_grows_both_ways_and_errors_say_where() {
    let found = custom_grammar::custom_grammar().unwrap();
    // Deterministic: a segment per apex and three new apexes: 1 + 3 + ... + 3^4 = 121.
    assert_eq!(found.deterministic_nodes, 121);
    assert!(
        found.stochastic_nodes > 1 && found.stochastic_nodes < 121,
        "{found:?}"
    );
    assert!(
        found.error.contains("broken.lsys:2:")
            && found.error.contains("probability 1.5 is outside (0, 1]"),
        "{}",
        found.error
    );
}

#[test]
fn plain_arrays_hold_the_meshes_flat() {
    let (bark, leaves) = plain_arrays::plain_arrays().unwrap();
    let tree = sylva::Tree::from_preset("small-tree")
        .unwrap()
        .iterations(5)
        .grow()
        .unwrap();
    let mesh = tree.mesh(&sylva::MeshOptions::new()).unwrap();
    for (plain, m) in [(&bark, &mesh.bark), (&leaves, &mesh.leaves)] {
        let n = m.vertex_count();
        assert!(n > 0);
        assert_eq!(plain.positions.len(), 3 * n);
        assert_eq!(plain.normals.len(), 3 * n);
        assert_eq!(
            (plain.uvs.len(), plain.joints.len(), plain.weights.len()),
            (2 * n, 2 * n, 2 * n)
        );
        assert_eq!(plain.indices, m.indices);
        assert!(plain.indices.iter().all(|&i| (i as usize) < n));
        assert_eq!(plain.positions[3..6], m.positions[1].to_array());
        assert!(plain
            .weights
            .chunks(2)
            .all(|w| (w[0] + w[1] - 1.0).abs() < 1e-6));
    }
}

#[test]
fn textures_make_a_contact_sheet() {
    let sheet = textures::contact_sheet(32, 1);
    assert_eq!((sheet.width, sheet.height), (96, 128));
    assert!(sheet.pixels.iter().all(|p| p[3] == 255));
    // Each bark row holds its colour map as made.
    let smooth = sylva::texture::bark(sylva::texture::BarkStyle::Smooth, 32, 1);
    assert_eq!(sheet.get(5, 7), smooth.base_color.get(5, 7));
    assert_eq!(sheet.get(32 + 5, 7), smooth.normal.get(5, 7));
    // The tube is lit: its left (toward the light) is brighter than its right.
    let lum = |x: u32| {
        (0..32)
            .map(|y| sheet.get(64 + x, 32 + y)[1] as u32)
            .sum::<u32>()
    };
    assert!(lum(6) > lum(25), "{} {}", lum(6), lum(25));
    let dir = scratch("textures");
    let path = dir.join("sheet.png");
    textures::write_sheet(&path).unwrap();
    let back = sylva::texture::Image::load(&path).unwrap();
    assert_eq!((back.width, back.height), (1536, 2048));
    std::fs::remove_dir_all(&dir).unwrap();
}
