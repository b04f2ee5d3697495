//! Grow a tree from a built-in preset and write its meshes as glTF 2.0
//! binary and as Wavefront OBJ (with its `.mtl`).
//!
//! `cargo run -p sylva-trees --example grow_and_export -- OUT_DIR`

use std::path::{Path, PathBuf};
use sylva::pipeline::DEFAULT_SIMPLIFY_THRESHOLD;
use sylva::{MeshOptions, Tree};

/// Grows a stochastic SmallTree (seed 7, straight runs merged) and writes
/// `tree.glb`, `tree.obj` and `tree.mtl` into `dir`; returns the files.
pub fn grow_and_export(dir: &Path) -> Result<Vec<PathBuf>, sylva::Error> {
    let tree = Tree::from_preset("small-tree")?
        .iterations(6)
        .stochastic(true)
        .seed(7)
        .simplify(DEFAULT_SIMPLIFY_THRESHOLD)
        .grow()?;
    let mesh = tree.mesh(&MeshOptions::new().with_radial_divisions(8).with_seed(7))?;
    let (glb, obj) = (dir.join("tree.glb"), dir.join("tree.obj"));
    mesh.write_glb(&glb)?;
    mesh.write_obj(&obj)?;
    Ok(vec![glb, obj.clone(), obj.with_extension("mtl")])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os()
        .nth(1)
        .map_or(PathBuf::from("."), PathBuf::from);
    for path in grow_and_export(&dir)? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
