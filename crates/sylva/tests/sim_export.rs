//! The animated glTF: its structure, its limits, and (through Node) the Khronos
//! glTF-Validator and three.js's AnimationMixer, whose bones and skinned
//! vertices must land where the simulation and `deform` put them.

use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::Command;
use sylva::export::animated::{self, AnimatedError, AnimationOptions};
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::mesh::{self, MeshOptions, TreeMesh};
use sylva::sim::{deform_tree, Sim, SimParams};
use sylva::turtle::{interpret, TurtleParams};
use sylva::{preset, NodeId, Skeleton};

fn tree(iterations: u32, mode: Mode) -> (Skeleton, TreeMesh) {
    let g = preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(iterations, mode)).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g))
        .unwrap()
        .simplified(1e-4);
    let opts = MeshOptions::new().with_leaves_density(4);
    let m = mesh::build(&sk, g.alpha as f32, &opts).unwrap();
    (sk, m)
}

/// The GLB's JSON chunk.
fn json_chunk(glb: &[u8]) -> Value {
    assert_eq!(&glb[0..4], b"glTF");
    assert_eq!(
        u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize,
        glb.len()
    );
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    assert_eq!(&glb[16..20], b"JSON");
    serde_json::from_slice(&glb[20..20 + len]).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sylva-sim-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn structure_one_joint_per_node_rotation_tracks_and_skin() {
    let (sk, m) = tree(4, Mode::Deterministic);
    let mut sim = Sim::new(&sk, SimParams::tp3()).unwrap();
    let opts = AnimationOptions::new(1.0, 30.0);
    let clip = animated::record(&mut sim, &opts).unwrap();
    assert_eq!(clip.times.len(), 31);
    assert_eq!(clip.times[0], 0.0);
    assert!(clip.times.windows(2).all(|w| w[1] > w[0]));
    assert!((clip.times[30] - 1.0).abs() < 1e-6);
    assert_eq!(sim.step_count(), 100);
    let glb = animated::glb(&sk, &m, &clip).unwrap();
    let doc = json_chunk(&glb);
    let n = sk.len();
    let nodes = doc["nodes"].as_array().unwrap();
    let meshes = 1 + (m.leaves.vertex_count() > 0) as usize;
    assert_eq!(nodes.len(), n + 1 + meshes, "tree + joints + meshes");
    assert_eq!(doc["meshes"].as_array().unwrap().len(), meshes);
    let skin = &doc["skins"][0];
    assert_eq!(skin["joints"].as_array().unwrap().len(), n);
    // The hierarchy is the skeleton's.
    for (i, node) in sk.nodes.iter().enumerate() {
        let children: Vec<u64> = nodes[i + 1]["children"]
            .as_array()
            .map(|c| c.iter().map(|x| x.as_u64().unwrap()).collect())
            .unwrap_or_default();
        let want: Vec<u64> = node.children.iter().map(|c| c.0 as u64 + 1).collect();
        assert_eq!(children, want, "node {i}");
    }
    let anim = &doc["animations"][0];
    assert_eq!(anim["channels"].as_array().unwrap().len(), n);
    assert!(anim["channels"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["target"]["path"] == "rotation"));
    for mesh in doc["meshes"].as_array().unwrap() {
        let attrs = &mesh["primitives"][0]["attributes"];
        assert!(attrs.get("JOINTS_0").is_some() && attrs.get("WEIGHTS_0").is_some());
    }
}

#[test]
fn limits_and_bad_options_are_errors_before_any_work() {
    let (sk, m) = tree(2, Mode::Deterministic);
    let mut sim = Sim::new(&sk, SimParams::tp3()).unwrap();
    for (seconds, fps) in [
        (0.0, 30.0),
        (f64::NAN, 30.0),
        (1e9, 30.0),
        (1.0, 0.5),
        (1.0, 101.0),
    ] {
        let e = animated::record(&mut sim, &AnimationOptions::new(seconds, fps)).unwrap_err();
        assert!(matches!(e, AnimatedError::Option { .. }), "{e}");
    }
    // A tiny step makes an hour of wind billions of steps: refused before stepping.
    let mut fine = SimParams::tp3();
    fine.dt = 1e-7;
    let mut fine_sim = Sim::new(&sk, fine).unwrap();
    let opts = AnimationOptions::new(3600.0, 1.0);
    let e = animated::record(&mut fine_sim, &opts).unwrap_err();
    assert!(e.to_string().contains("10000000 steps"), "{e}");
    assert_eq!(fine_sim.step_count(), 0);
    assert_eq!(sim.step_count(), 0);
    // More nodes than a skin can address.
    let mut big = Skeleton::default();
    let mut parent = None;
    for i in 0..70_000 {
        let y = i as f32 * 0.01;
        parent = Some(big.push(
            parent,
            glam::Vec3::new(0.0, y, 0.0),
            glam::Vec3::new(0.0, y + 0.01, 0.0),
            0.1,
            0.1,
        ));
    }
    let mut big_sim = Sim::new(&big, SimParams::tp3()).unwrap();
    let e = animated::record(&mut big_sim, &AnimationOptions::default()).unwrap_err();
    assert!(
        matches!(e, AnimatedError::TooManyJoints { joints: 70_000, .. }),
        "{e}"
    );
    assert_eq!(big_sim.step_count(), 0);
    // A mesh that names a node the skeleton lacks.
    let clip = animated::record(&mut sim, &AnimationOptions::new(0.1, 10.0)).unwrap();
    let mut broken = m.clone();
    broken.bark.joints[0] = [999, 0];
    let e = animated::glb(&sk, &broken, &clip).unwrap_err();
    assert!(e.to_string().contains("node 999"), "{e}");
}

/// Writes the animated GLB of a D2-like tree and the simulation's own figures
/// at a few sampled frames, and asks three.js (and the validator) about them.
#[test]
fn validates_and_plays_in_three_js_like_the_simulation() {
    let (sk, m) = tree(6, Mode::Stochastic { seed: 1 });
    assert!(m.leaves.vertex_count() > 0);
    let params = SimParams::tp3();
    let opts = AnimationOptions::new(2.0, 30.0);
    let mut sim = Sim::new(&sk, params).unwrap();
    let clip = animated::record(&mut sim, &opts).unwrap();
    // One joint per node (max_joints 0), so every bone is a node to check.
    let per_node = sylva::export::GlbOptions::default().with_max_joints(0);
    let glb = animated::glb_with(&sk, &m, &clip, None, &per_node).unwrap();
    let glb_path = scratch("tree.glb");
    std::fs::write(&glb_path, &glb).unwrap();

    // The simulation replayed to three sampled frames.
    let mut frames = Vec::new();
    let mut replay = Sim::new(&sk, params).unwrap();
    for k in [7usize, 31, 60] {
        let steps = clip.steps[k];
        replay.steps(steps - replay.step_count()).unwrap();
        let joints: Vec<[f64; 3]> = (0..sk.len())
            .map(|i| replay.node_points(NodeId(i as u32)).0.to_array())
            .collect();
        let moved = deform_tree(&m, &replay.pose()).unwrap();
        let pick = |mesh: &sylva::mesh::Mesh| -> Vec<[f64; 4]> {
            (0..mesh.vertex_count())
                .step_by((mesh.vertex_count() / 400).max(1))
                .map(|v| {
                    let p = mesh.positions[v];
                    [v as f64, p.x as f64, p.y as f64, p.z as f64]
                })
                .collect()
        };
        frames.push(json!({
            "time": clip.times[k],
            "joints": joints,
            "vertices": { "bark": pick(&moved.bark), "leaves": pick(&moved.leaves) },
        }));
    }
    let expected_path = scratch("expected.json");
    std::fs::write(
        &expected_path,
        serde_json::to_vec(&json!({ "tolerance": 1e-4, "frames": frames })).unwrap(),
    )
    .unwrap();

    let js = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/js");
    assert!(
        js.join("node_modules/three").is_dir() && js.join("node_modules/gltf-validator").is_dir(),
        "tests/js/node_modules is missing: run `npm ci --prefix tests/js` (scripts/test.sh does)"
    );
    let out = Command::new("node")
        .arg(js.join("animated.mjs"))
        .arg(&glb_path)
        .arg(&expected_path)
        .current_dir(&js)
        .output()
        .expect("node must be installed (scripts/test.sh installs it)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "animated.mjs failed:\n{stdout}\n{stderr}"
    );
    eprintln!("animated.mjs: {}", stdout.trim());
    let report: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(report["errors"], 0);
    assert_eq!(report["warnings"], 0);
    assert_eq!(report["bones"], sk.len());
    assert_eq!(report["tracks"], sk.len());
    let _ = std::fs::remove_dir_all(glb_path.parent().unwrap());
}
