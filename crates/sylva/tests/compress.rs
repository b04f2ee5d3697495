//! Smaller files: `KHR_mesh_quantization` and `EXT_meshopt_compression`
//! exports against the plain file of the same tree. Each compressed file
//! passes the Khronos glTF-Validator with no error and no warning, loads in
//! three.js (with its meshopt decoder) to the plain file's vertices within
//! the quantisation error (tests/js/compressed.mjs), reads back through
//! [`read_glb`] the same way, and quantization alone saves a quarter of
//! the plain file or more. Animated files with merged bones play in
//! three.js where the rig puts every bone and vertex (tests/js/animated.mjs).

use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::Command;
use sylva::export::animated::{self, AnimationOptions, Clip};
use sylva::export::quantize::{PositionQuant, UvQuant};
use sylva::export::rig::{node_pair, rig, Rig};
use sylva::export::{glb_bytes_options, read_glb, Compression, GlbOptions};
use sylva::mesh::{LeafKind, Mesh, MeshOptions};
use sylva::pipeline::{BarkSource, LeafSource, TextureChoice};
use sylva::sim::SimParams;
use sylva::texture::{BarkStyle, LeafForm};
use sylva::{Grown, Skeleton, Tree, TreeMesh};

/// A file in a folder of test `test`'s own.
fn scratch(test: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sylva-compress-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn js_dir() -> PathBuf {
    let js = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/js");
    assert!(
        js.join("node_modules/three").is_dir() && js.join("node_modules/gltf-validator").is_dir(),
        "tests/js/node_modules is missing: run `npm ci --prefix tests/js` (scripts/test.sh does)"
    );
    js
}

/// Runs `node SCRIPT args` in tests/js; its JSON report (fails the test
/// when the script fails).
fn node(script: &str, args: &[&str]) -> Value {
    let js = js_dir();
    let out = Command::new("node")
        .arg(js.join(script))
        .args(args)
        .current_dir(&js)
        .output()
        .expect("node must be installed (scripts/test.sh installs it)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{script} failed:\n{stdout}\n{stderr}");
    eprintln!("{script}: {}", stdout.trim());
    serde_json::from_str(stdout.trim()).unwrap()
}

fn grow(preset: &str, iterations: u32) -> Grown {
    Tree::from_preset(preset)
        .unwrap()
        .iterations(iterations)
        .stochastic(true)
        .seed(1)
        .grow()
        .unwrap()
}

/// The largest distance between a quantized position and its float.
fn position_tolerance(tree: &TreeMesh) -> f32 {
    PositionQuant::of(&[&tree.bark, &tree.leaves]).scale * 0.87 + 1e-6
}

/// Triangles as their rotation starting at the smallest index (meshopt's
/// index codec may rotate a triangle, keeping its winding).
fn triangles(m: &Mesh) -> Vec<[u32; 3]> {
    m.triangles()
        .map(|t| {
            let k = (0..3).min_by_key(|&k| t[k]).unwrap();
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        })
        .collect()
}

/// `read_glb` of a compressed file gives the plain meshes within `tol`.
fn reads_back_like(plain: &TreeMesh, file: &[u8], tol: f32) {
    let meshes = read_glb(file).unwrap();
    for (name, want) in [("bark", &plain.bark), ("leaves", &plain.leaves)] {
        let got = &meshes.iter().find(|m| m.name == name).unwrap().mesh;
        assert_eq!(got.vertex_count(), want.vertex_count(), "{name}");
        assert_eq!(triangles(got), triangles(want), "{name}");
        for (a, b) in got.positions.iter().zip(&want.positions) {
            assert!((*a - *b).length() <= tol, "{name}: {a} vs {b}");
        }
        for (a, b) in got.normals.iter().zip(&want.normals) {
            assert!((*a - *b).length() <= 0.02, "{name}: normal {a} vs {b}");
        }
    }
}

#[test]
fn quantized_and_meshopt_files_decode_to_the_plain_vertices() {
    // Untextured SmallTree (float uvs kept: no texture reads them).
    let g = grow("small-tree", 6);
    let tree = g.mesh(&MeshOptions::new().with_leaves_density(4)).unwrap();
    let plain = glb_bytes_options(&tree, None, &GlbOptions::default()).unwrap();
    let plain_path = scratch("decode", "plain.glb");
    std::fs::write(&plain_path, &plain).unwrap();
    let tol = position_tolerance(&tree);
    let mut sizes = vec![("none", plain.len())];
    for c in [Compression::Quantize, Compression::Meshopt] {
        let bytes =
            glb_bytes_options(&tree, None, &GlbOptions::default().with_compression(c)).unwrap();
        let path = scratch("decode", &format!("{}.glb", c.name()));
        std::fs::write(&path, &bytes).unwrap();
        let r = node(
            "compressed.mjs",
            &[
                plain_path.to_str().unwrap(),
                path.to_str().unwrap(),
                &tol.to_string(),
            ],
        );
        assert_eq!(
            (r["errors"].as_u64(), r["warnings"].as_u64()),
            (Some(0), Some(0))
        );
        let required: Vec<&str> = r["extensionsRequired"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_str().unwrap())
            .collect();
        assert!(required.contains(&"KHR_mesh_quantization"), "{r}");
        assert_eq!(
            required.contains(&"EXT_meshopt_compression"),
            c == Compression::Meshopt,
            "{r}"
        );
        reads_back_like(&tree, &bytes, tol);
        sizes.push((c.name(), bytes.len()));
    }
    eprintln!("sizes: {sizes:?}");
    // Quantization alone saves a quarter or more; meshopt more still.
    assert!(sizes[1].1 * 4 <= plain.len() * 3, "{sizes:?}");
    assert!(sizes[2].1 < sizes[1].1, "{sizes:?}");
    let _ = std::fs::remove_dir_all(plain_path.parent().unwrap());
}

#[test]
fn textured_cards_quantize_their_uvs_under_a_texture_transform() {
    let g = grow("silver-birch", 5);
    let choice = TextureChoice::new()
        .with_bark(BarkSource::Style(BarkStyle::Furrowed))
        .with_leaves(LeafSource::Form(LeafForm::Ovate))
        .with_size(64)
        .with_seed(2);
    let tex = g.textures(&choice).unwrap();
    let mut opts = MeshOptions::default().with_leaves(LeafKind::Cards);
    if let Some((c, r)) = tex.atlas_grid {
        opts.cards = opts.cards.with_atlas(c, r);
    }
    let tree = g.mesh(&opts).unwrap();
    let pngs = Some(&tex.pngs);
    let plain = glb_bytes_options(&tree, pngs, &GlbOptions::default()).unwrap();
    let plain_path = scratch("uv", "plain.glb");
    std::fs::write(&plain_path, &plain).unwrap();
    let uv_tol = [&tree.bark, &tree.leaves]
        .iter()
        .map(|m| UvQuant::of(&m.uvs).scale.max_element() / 65535.0)
        .fold(0f32, f32::max)
        + 1e-5;
    for c in [Compression::Quantize, Compression::Meshopt] {
        let bytes =
            glb_bytes_options(&tree, pngs, &GlbOptions::default().with_compression(c)).unwrap();
        let doc = json_of(&bytes);
        let transform =
            &doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"];
        assert!(transform.get("KHR_texture_transform").is_some(), "{doc}");
        assert!(doc["materials"][0]["normalTexture"]["extensions"]
            .get("KHR_texture_transform")
            .is_some());
        let path = scratch("uv", &format!("{}.glb", c.name()));
        std::fs::write(&path, &bytes).unwrap();
        let r = node(
            "compressed.mjs",
            &[
                plain_path.to_str().unwrap(),
                path.to_str().unwrap(),
                &position_tolerance(&tree).to_string(),
                "0.02",
                &uv_tol.to_string(),
            ],
        );
        assert_eq!(
            (r["errors"].as_u64(), r["warnings"].as_u64()),
            (Some(0), Some(0))
        );
        // Read back, the uvs keep their seams (u = 0 and 1 at one position).
        let back = read_glb(&bytes).unwrap();
        let bark = &back.iter().find(|m| m.name == "bark").unwrap().mesh;
        for (a, b) in bark.uvs.iter().zip(&tree.bark.uvs) {
            assert!((*a - *b).abs().max_element() <= uv_tol, "{a} vs {b}");
        }
    }
    let _ = std::fs::remove_dir_all(plain_path.parent().unwrap());
}

fn json_of(glb: &[u8]) -> Value {
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&glb[20..20 + len]).unwrap()
}

/// Where `rig`'s bones and skin put the joints and a sample of vertices at
/// a few frames, in the form tests/js/animated.mjs reads.
fn rig_frames(sk: &Skeleton, tree: &TreeMesh, clip: &Clip, r: &Rig) -> Vec<Value> {
    let rest: Vec<glam::Vec3> = r.roots.iter().map(|&n| sk.nodes[n].p0).collect();
    [5usize, 17, clip.times.len() - 1]
        .into_iter()
        .map(|k| {
            let bones = r.world(k);
            let joints: serde_json::Map<String, Value> = r
                .roots
                .iter()
                .zip(&bones)
                .map(|(n, (_, p))| (format!("node_{n}"), json!(p.to_array())))
                .collect();
            let pick = |m: &Mesh| -> Vec<[f64; 4]> {
                (0..m.vertex_count())
                    .step_by((m.vertex_count() / 300).max(1))
                    .map(|v| {
                        let x = m.positions[v];
                        let mut p = glam::Vec3::ZERO;
                        let pair = node_pair(m.joints[v], m.weights[v]).unwrap();
                        let (j, w) = r.skin(pair);
                        for (b, w) in j.iter().zip(w) {
                            let b = *b as usize;
                            let (q, t) = bones[b];
                            p += w * (q * (x - rest[b]) + t);
                        }
                        [v as f64, p.x as f64, p.y as f64, p.z as f64]
                    })
                    .collect()
            };
            json!({
                "time": clip.times[k],
                "joints": joints,
                "vertices": { "bark": pick(&tree.bark), "leaves": pick(&tree.leaves) },
            })
        })
        .collect()
}

#[test]
fn merged_bones_play_in_three_js_plain_and_quantized() {
    let g = grow("small-tree", 6);
    let tree = g.mesh(&MeshOptions::new().with_leaves_density(4)).unwrap();
    let (_, clip) = g
        .record(&SimParams::tp3(), &AnimationOptions::new(1.0, 30.0))
        .unwrap();
    let sk = g.skeleton();
    let r = rig(sk, &tree, &clip, 128).unwrap();
    let frames = rig_frames(sk, &tree, &clip, &r);
    let (lo, hi) = tree.bark.bounds();
    let height = hi.y - lo.y;
    for (c, tolerance) in [
        (Compression::None, 1e-4),
        // 16-bit positions, 8-bit weights, 16-bit rotations.
        (Compression::Quantize, 2e-3 * height),
        (Compression::Meshopt, 2e-3 * height),
    ] {
        let opts = GlbOptions::default().with_compression(c);
        let glb = animated::glb_with(sk, &tree, &clip, None, &opts).unwrap();
        let glb_path = scratch("rig", &format!("{}.glb", c.name()));
        std::fs::write(&glb_path, &glb).unwrap();
        let expected = scratch("rig", &format!("{}.json", c.name()));
        std::fs::write(
            &expected,
            serde_json::to_vec(&json!({ "tolerance": tolerance, "frames": frames })).unwrap(),
        )
        .unwrap();
        let report = node(
            "animated.mjs",
            &[glb_path.to_str().unwrap(), expected.to_str().unwrap()],
        );
        assert_eq!(report["errors"], 0);
        assert_eq!(report["warnings"], 0);
        assert_eq!(report["bones"], r.len());
        assert_eq!(
            report["tracks"],
            2 * r.len(),
            "a rotation and a translation per bone"
        );
    }
    let _ = std::fs::remove_dir_all(scratch("rig", "x").parent().unwrap());
}
