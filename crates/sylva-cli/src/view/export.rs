//! Export from the window, through `sylva::export`: the tree on screen as
//! `.glb` (at rest, or animated by the current wind), `.obj` + `.mtl`.
//! Screenshots (`.png`) go through the app's screenshot request instead.
//! Every file is written whole or not at all.

use super::app::ViewerApp;
use super::worker::Built;
use anyhow::{bail, Context, Result};
use std::path::Path;
use sylva::export::animated::AnimationOptions;
use sylva::mesh::{Model, TreeMesh};
use sylva::sim::SimParams;

/// (button label, extension, animated) of the mesh formats offered.
pub const MESH_FORMATS: &[(&str, &str, bool)] = &[
    (".glb", "glb", false),
    (".glb animated", "glb", true),
    (".obj", "obj", false),
];

/// Seconds of wind an animated export records.
pub const ANIMATION_SECONDS: f64 = 10.0;
/// Frames per second of an animated export.
pub const ANIMATION_FPS: f64 = 30.0;

/// `tree.glb` -> `tree-animated.glb` (kept when already so named), so the
/// static and animated exports of one tree sit side by side.
pub fn animated_name(p: &Path) -> std::path::PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    if stem.ends_with("-animated") {
        return p.to_path_buf();
    }
    p.with_file_name(format!("{stem}-animated.glb"))
}

/// The mesh of the tree on screen: the one shown, or (for the line views)
/// a Hermite mesh of the first tree with the current divisions and leaves.
pub fn mesh_of(b: &Built, seed: u64, cutoff: f32, density: u32) -> Result<TreeMesh> {
    if let Some(m) = &b.content.mesh {
        return Ok(m.clone());
    }
    let t = b.trees.first().context("no tree to export")?;
    let opts = b
        .spec
        .mesh
        .with_model(Model::Hermite)
        .with_leaves_cutoff(cutoff)
        .with_leaves_density(density)
        .with_seed(seed)
        .with_max_vertices(super::worker::VIEW_MAX_VERTICES);
    Ok(t.tree.mesh(&opts)?)
}

/// Writes `b`'s tree to `path` (`.glb` or `.obj`; `animated`: a clip of the
/// wind `params` from rest); returns what was written, in words.
pub fn export(
    path: &Path,
    b: &Built,
    mesh: &TreeMesh,
    animated: bool,
    params: SimParams,
) -> Result<String> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    match (ext, animated) {
        ("glb", false) => {
            mesh.write_glb(path)?;
            Ok(format!("wrote {} (static glTF)", path.display()))
        }
        ("glb", true) => {
            let t = b.trees.first().context("no tree to export")?;
            let opts = AnimationOptions::new(ANIMATION_SECONDS, ANIMATION_FPS);
            let (_, clip) = t.tree.record(&params, &opts)?;
            t.tree.write_animated_glb(path, mesh, &clip)?;
            Ok(format!(
                "wrote {} ({ANIMATION_SECONDS} s of wind at {ANIMATION_FPS} fps)",
                path.display()
            ))
        }
        ("obj", false) => {
            mesh.write_obj(path)?;
            let mtl = path.with_extension("mtl");
            Ok(format!("wrote {} and {}", path.display(), mtl.display()))
        }
        ("obj", true) => bail!("OBJ has no animation: choose .glb animated"),
        _ => bail!(
            "{}: export as .glb or .obj (or PNG for a screenshot)",
            path.display()
        ),
    }
}

impl ViewerApp {
    /// Writes the tree on screen to `path`, saying how it went.
    pub(super) fn export_mesh(&mut self, path: &Path, animated: bool) {
        let Some(b) = &self.built else {
            self.say("no tree to export yet");
            return;
        };
        let p = &self.params;
        let result = mesh_of(b, p.seed, p.leaves_cutoff, p.leaves_density)
            .and_then(|m| export(path, b, &m, animated, p.wind.sim_params()));
        match result {
            Ok(msg) => self.say(msg),
            Err(e) => self.say(format!("export failed: {e:#}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::params::Params;
    use crate::view::worker::{build, Job};
    use sylva::scene::SceneId;

    fn built(id: SceneId) -> Built {
        let mut p = Params::of_scene(id);
        p.iterations = p.iterations.min(5);
        let g = p.grammar(&p.parse().unwrap()).unwrap();
        let job = Job {
            id: 1,
            grammar: g,
            spec: p.spec(),
            seed: 3,
            max_vertices: crate::view::worker::VIEW_MAX_VERTICES,
        };
        build(&job, &|| true, &mut |_, _| {}).unwrap()
    }

    #[test]
    fn writes_every_format_and_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let b = built(SceneId::C2);
        let m = mesh_of(&b, 3, 0.1, 10).unwrap();
        let glb = dir.path().join("t.glb");
        export(&glb, &b, &m, false, SimParams::default()).unwrap();
        let meshes = sylva::export::read_glb(&std::fs::read(&glb).unwrap()).unwrap();
        assert!(!meshes.is_empty());
        let anim = dir.path().join("a.glb");
        export(&anim, &b, &m, true, SimParams::default()).unwrap();
        assert!(std::fs::metadata(&anim).unwrap().len() > std::fs::metadata(&glb).unwrap().len());
        let obj = dir.path().join("t.obj");
        let msg = export(&obj, &b, &m, false, SimParams::default()).unwrap();
        assert!(msg.contains("t.mtl"));
        let text = std::fs::read_to_string(&obj).unwrap();
        assert!(text.contains("mtllib t.mtl"));
        assert!(dir.path().join("t.mtl").exists());
        assert!(export(
            &dir.path().join("t.stl"),
            &b,
            &m,
            false,
            SimParams::default()
        )
        .is_err());
        assert!(export(&obj, &b, &m, true, SimParams::default()).is_err());
    }

    #[test]
    fn animated_exports_sit_beside_static_ones() {
        assert_eq!(
            animated_name(Path::new("a/tree.glb")),
            Path::new("a/tree-animated.glb")
        );
        assert_eq!(
            animated_name(Path::new("tree-animated.glb")),
            Path::new("tree-animated.glb")
        );
    }

    #[test]
    fn line_views_export_a_hermite_mesh() {
        let b = built(SceneId::A1);
        assert!(b.content.mesh.is_none());
        let m = mesh_of(&b, 0, 0.1, 4).unwrap();
        assert!(m.bark.triangle_count() > 0 && m.leaves.triangle_count() > 0);
    }
}
