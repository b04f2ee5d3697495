//! Skins an engine accepts: nodes merged into at most N bones
//! (`sylva::export::rig`), the clip re-fitted, and the visual error of the
//! merged skin against the per-node one measured over the whole clip.

use sylva::export::animated::{self, AnimationOptions};
use sylva::export::rig::{rig, rig_error, RigError};
use sylva::export::{Compression, GlbOptions};
use sylva::mesh::MeshOptions;
use sylva::sim::SimParams;
use sylva::Tree;

/// SmallTree grown stochastically at 6 iterations, seed 1 (640 nodes),
/// with 4 leaves per leafy branch, and a clip of its tp3 wind.
fn d2(seconds: f64) -> (sylva::Grown, sylva::TreeMesh, animated::Clip) {
    let grown = Tree::from_preset("small-tree")
        .unwrap()
        .iterations(6)
        .stochastic(true)
        .seed(1)
        .grow()
        .unwrap();
    let mesh = grown
        .mesh(&MeshOptions::new().with_leaves_density(4))
        .unwrap();
    let (_, clip) = grown
        .record(&SimParams::tp3(), &AnimationOptions::new(seconds, 30.0))
        .unwrap();
    (grown, mesh, clip)
}

#[test]
fn merged_bones_stay_within_two_percent_of_the_height() {
    let (grown, mesh, clip) = d2(4.0);
    let sk = grown.skeleton();
    assert!(sk.len() > 128, "{} nodes", sk.len());
    for max in [128, 64] {
        let r = rig(sk, &mesh, &clip, max).unwrap();
        assert!(
            r.len() <= max && r.len() > max / 2,
            "{} bones for {max}",
            r.len()
        );
        // Every cluster is connected: a node's cluster is its own or its parent's.
        for (i, node) in sk.nodes.iter().enumerate() {
            let b = r.cluster_of(i);
            match node.parent {
                Some(p) if r.roots[b] != i => assert_eq!(r.cluster_of(p.index()), b),
                _ => assert_eq!(r.roots[b], i),
            }
        }
        // Weights are non-negative and sum to 1.
        for inf in &r.influences {
            let [(_, a), (_, b)] = *inf;
            assert!(
                a >= 0.0 && b >= 0.0 && (a + b - 1.0).abs() < 1e-6,
                "{inf:?}"
            );
        }
        assert_eq!(r.rotations.len(), clip.times.len());
        let (distance, relative) = rig_error(sk, &mesh, &clip, &r);
        eprintln!(
            "{} nodes -> {} bones: largest vertex error {distance:.5} ({:.3} % of the height)",
            sk.len(),
            r.len(),
            relative * 100.0
        );
        // Today's figures (1.58 % and 1.90 %, from 1.79 % and 2.90 % with
        // rigid clusters), so that a change that makes them worse fails.
        let bound = if max == 128 { 0.0162 } else { 0.0195 };
        assert!(relative <= bound, "{max} bones: {relative}");
        assert!(
            relative > 0.0,
            "merged bones cannot follow every node exactly"
        );
    }
    // One bone per node reproduces the per-node skin.
    let r = rig(sk, &mesh, &clip, sk.len()).unwrap();
    assert_eq!(r.len(), sk.len());
    assert!(rig_error(sk, &mesh, &clip, &r).0 < 1e-4);
}

/// The D2 scene's tree (SmallTree, 7 iterations, stochastic, simplified:
/// 895 nodes, as the animated_gltf example grows it) in the tp3 wind and
/// in the physical one. 640 of its nodes are twigs that swing up to 0.3
/// rad from their parents, each its own way, so rigid clusters left their
/// leaves behind (3.27 % of the height in tp3's wind); blending each node
/// over two bones meets the goal of 2 % (1.85 %). The bounds pin
/// today's figures (1.85 % and 0.013 %) so that a change that makes them
/// worse fails.
#[test]
fn the_d2_tree_merged_into_128_bones() {
    let grown = Tree::from_preset("small-tree")
        .unwrap()
        .iterations(7)
        .stochastic(true)
        .simplify(sylva::pipeline::DEFAULT_SIMPLIFY_THRESHOLD)
        .grow()
        .unwrap();
    let mesh = grown
        .mesh(&MeshOptions::new().with_leaves_density(4))
        .unwrap();
    let sk = grown.skeleton();
    assert_eq!(sk.len(), 895);
    for (wind, params, bound) in [
        ("tp3", SimParams::tp3(), 0.0190),
        ("physical", SimParams::physical(), 0.00015),
    ] {
        let (_, clip) = grown
            .record(&params, &AnimationOptions::new(4.0, 30.0))
            .unwrap();
        let r = rig(sk, &mesh, &clip, 128).unwrap();
        let (distance, relative) = rig_error(sk, &mesh, &clip, &r);
        eprintln!(
            "D2, {wind} wind: {} nodes -> {} bones: largest vertex error {distance:.5} ({:.3} % of the height)",
            sk.len(),
            r.len(),
            relative * 100.0
        );
        assert_eq!(r.len(), 128, "{wind}");
        assert!(relative <= bound, "{wind}: {relative}");
        assert!(relative <= 0.02, "{wind}: the goal");
        // Most nodes blend two bones (the twigs all do).
        let blended = r
            .influences
            .iter()
            .filter(|i| i[0].1 > 0.0 && i[1].1 > 0.0)
            .count();
        eprintln!("D2, {wind} wind: {blended} nodes blend two bones");
        assert!(blended > sk.len() / 2, "{wind}: {blended}");
        assert!(relative > 0.0, "{wind}");
    }
}

/// A species preset of about D2's size (Norway spruce at 8 iterations,
/// 669 nodes) in the physical wind: its 10 m tree in 10 m/s gusts bends
/// little, and 128 blended bones follow it to 0.009 % of its height (0.010 %
/// with rigid clusters, 0.028 % with cuts by subtree length).
#[test]
fn a_spruce_in_the_physical_wind_merged_into_128_bones() {
    let grown = Tree::from_preset("norway-spruce")
        .unwrap()
        .iterations(8)
        .grow()
        .unwrap();
    let mesh = grown
        .mesh(&MeshOptions::new().with_leaves_density(4))
        .unwrap();
    let (_, clip) = grown
        .record(&SimParams::physical(), &AnimationOptions::new(4.0, 30.0))
        .unwrap();
    let sk = grown.skeleton();
    assert!(sk.len() > 600, "{} nodes", sk.len());
    let r = rig(sk, &mesh, &clip, 128).unwrap();
    let (distance, relative) = rig_error(sk, &mesh, &clip, &r);
    eprintln!(
        "spruce, physical wind: {} nodes -> {} bones: largest vertex error {distance:.5} ({:.3} % of the height)",
        sk.len(),
        r.len(),
        relative * 100.0
    );
    assert!(r.len() <= 128);
    assert!(relative <= 0.0001, "{relative}");
}

#[test]
fn too_few_bones_for_the_roots_is_an_error() {
    let (grown, _, clip) = d2(0.2);
    let e = rig(grown.skeleton(), &sylva::TreeMesh::default(), &clip, 0).unwrap_err();
    assert!(
        matches!(e, RigError::TooFewJoints { max: 0, roots: 1 }),
        "{e}"
    );
    assert!(e.to_string().contains("--max-joints 0"), "{e}");
}

#[test]
fn the_file_has_the_bones_and_their_tracks() {
    let (grown, mesh, clip) = d2(1.0);
    let sk = grown.skeleton();
    for compression in [Compression::None, Compression::Quantize] {
        let opts = GlbOptions::default()
            .with_compression(compression)
            .with_max_joints(100);
        let glb = animated::glb_with(sk, &mesh, &clip, None, &opts).unwrap();
        let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + len]).unwrap();
        let joints = doc["skins"][0]["joints"].as_array().unwrap().len();
        assert!(joints <= 100 && joints > 50, "{joints}");
        let channels = doc["animations"][0]["channels"].as_array().unwrap();
        assert_eq!(
            channels.len(),
            2 * joints,
            "a rotation and a translation per bone"
        );
        // One joint per node when asked (0) or when the skeleton fits.
        for max in [0, sk.len()] {
            let glb =
                animated::glb_with(sk, &mesh, &clip, None, &opts.with_max_joints(max)).unwrap();
            let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
            let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + len]).unwrap();
            assert_eq!(
                doc["skins"][0]["joints"].as_array().unwrap().len(),
                sk.len()
            );
        }
    }
}
