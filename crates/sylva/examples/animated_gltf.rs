//! Grow a tree, let the wind move it, and write the motion as an animated,
//! skinned glTF (at most 128 bones, each following a connected run of
//! branches, and a `wind` clip) that three.js, Blender or any glTF viewer
//! plays.
//!
//! `cargo run -p sylva-trees --example animated_gltf -- OUT.glb`

use std::path::{Path, PathBuf};
use sylva::export::animated::AnimationOptions;
use sylva::pipeline::DEFAULT_SIMPLIFY_THRESHOLD;
use sylva::{MeshOptions, SimParams, Tree};

/// What was recorded.
#[derive(Debug)]
pub struct Recorded {
    /// Nodes of the skeleton.
    pub nodes: usize,
    /// Joints of the skin: the bones the nodes were merged into.
    pub joints: usize,
    /// Frames of the clip.
    pub frames: usize,
    /// Simulation steps taken.
    pub steps: u64,
}

/// Grows the D2 scene's tree (SmallTree, 7 iterations, stochastic,
/// simplified), records two seconds of the assignment's wind and gravity at
/// 24 frames per second, and writes the animated `.glb` at `path`.
pub fn animated_gltf(path: &Path) -> Result<Recorded, sylva::Error> {
    let tree = Tree::from_preset("small-tree")?
        .iterations(7)
        .stochastic(true)
        .simplify(DEFAULT_SIMPLIFY_THRESHOLD)
        .grow()?;
    let mesh = tree.mesh(&MeshOptions::new().with_leaves_density(4))?;
    let wind = SimParams::tp3();
    let (sim, clip) = tree.record(&wind, &AnimationOptions::new(2.0, 24.0))?;
    let joints = tree.write_animated_glb(path, &mesh, &clip)?;
    Ok(Recorded {
        nodes: tree.skeleton().len(),
        joints,
        frames: clip.times.len(),
        steps: sim.step_count(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args_os()
        .nth(1)
        .map_or(PathBuf::from("animated.glb"), PathBuf::from);
    let r = animated_gltf(&path)?;
    println!(
        "wrote {}: {} joints for {} nodes, {} frames, {} steps",
        path.display(),
        r.joints,
        r.nodes,
        r.frames,
        r.steps
    );
    Ok(())
}
