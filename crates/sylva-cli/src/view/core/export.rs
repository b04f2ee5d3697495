//! Export from the window, through `sylva::export`: the tree on screen as
//! `.glb` (at rest, or animated by the current wind), `.obj` + `.mtl`.
//! Screenshots (`.png`) go through the app's screenshot request instead.
//! Every file is written whole or not at all.

use super::worker::Built;
use anyhow::{bail, Context, Result};
use std::path::Path;
use sylva::export::animated::AnimationOptions;
use sylva::export::TexturePngs;
use sylva::mesh::{Model, TreeMesh};
use sylva::sim::SimParams;

/// (button label, extension, animated) of the mesh formats offered.
pub const MESH_FORMATS: &[(&str, &str, bool)] = &[
    (".glb", "glb", false),
    (".glb animated", "glb", true),
    (".obj", "obj", false),
];

/// Default seconds of wind an animated export records.
pub const ANIMATION_SECONDS: f64 = 10.0;
/// Default frames per second of an animated export.
pub const ANIMATION_FPS: f64 = 30.0;

/// The clip of an animated export: `seconds` of wind sampled at `fps`.
pub fn clip(seconds: f64, fps: f64) -> AnimationOptions {
    AnimationOptions::new(seconds, fps)
}

/// The mesh of the tree on screen at full detail: the one shown (unless
/// the view lowered its detail: then it is built again as asked), or (for
/// the line views) a Hermite mesh of the first tree with the current
/// divisions and leaves.
pub fn mesh_of(b: &Built, seed: u64, cutoff: f32, density: u32) -> Result<TreeMesh> {
    if let (Some(m), None) = (&b.content.mesh, &b.detail) {
        return Ok(m.clone());
    }
    let t = b.trees.first().context("no tree to export")?;
    let mut opts = b.spec.mesh;
    if b.content.mesh.is_none() {
        opts = opts
            .with_model(Model::Hermite)
            .with_leaves_cutoff(cutoff)
            .with_leaves_density(density);
    }
    let opts = opts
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
    animated: Option<AnimationOptions>,
    params: SimParams,
) -> Result<String> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    // The textures on screen go into the file, as generate writes them.
    let encode = || b.content.textures.as_ref().map(TexturePngs::of);
    let textured = if b.content.textures.is_some() {
        ", textured"
    } else {
        ""
    };
    match (ext, animated) {
        ("glb", None) => {
            mesh.write_glb_with(path, encode().as_ref())?;
            Ok(format!("wrote {} (static glTF{textured})", path.display()))
        }
        ("glb", Some(opts)) => {
            let t = b.trees.first().context("no tree to export")?;
            let (_, clip) = t.tree.record(&params, &opts)?;
            t.tree
                .write_animated_glb_with(path, mesh, &clip, encode().as_ref())?;
            Ok(format!(
                "wrote {} ({} s of wind at {} fps{textured})",
                path.display(),
                opts.seconds,
                opts.fps
            ))
        }
        ("obj", None) => {
            let pngs = encode();
            mesh.write_obj_with(path, pngs.as_ref())?;
            let mtl = path.with_extension("mtl");
            let images = if pngs.is_some() {
                " and the textures beside it"
            } else {
                ""
            };
            Ok(format!(
                "wrote {} and {}{images}",
                path.display(),
                mtl.display()
            ))
        }
        ("obj", Some(_)) => bail!("OBJ has no animation: choose .glb animated"),
        _ => bail!(
            "{}: export as .glb or .obj (or PNG for a screenshot)",
            path.display()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::core::params::Params;
    use crate::view::core::text::Key;
    use crate::view::core::worker::{build, Job};
    use sylva::scene::SceneId;

    fn job(id: SceneId) -> Job {
        let mut p = Params::of_scene(id);
        let n = p.parse().unwrap().iterations.min(5);
        p.set_text_value(Key::Iterations, &n.to_string());
        let g = p.parse().unwrap();
        Job {
            id: 1,
            spec: p.spec(&g),
            grammar: g,
            seed: 3,
            max_vertices: crate::view::core::worker::VIEW_MAX_VERTICES,
            vertex_budget: u64::MAX,
            lods: false,
        }
    }

    fn built(id: SceneId) -> Built {
        build(&job(id), &|| true, &mut |_, _| {}).unwrap()
    }

    #[test]
    fn writes_every_format_and_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let b = built(SceneId::C2);
        let m = mesh_of(&b, 3, 0.1, 10).unwrap();
        let glb = dir.path().join("t.glb");
        export(&glb, &b, &m, None, SimParams::tp3()).unwrap();
        let meshes = sylva::export::read_glb(&std::fs::read(&glb).unwrap()).unwrap();
        assert!(!meshes.is_empty());
        let anim = dir.path().join("a.glb");
        let msg = export(&anim, &b, &m, Some(clip(2.0, 10.0)), SimParams::tp3()).unwrap();
        assert!(msg.contains("2 s of wind at 10 fps"), "{msg}");
        assert!(std::fs::metadata(&anim).unwrap().len() > std::fs::metadata(&glb).unwrap().len());
        let obj = dir.path().join("t.obj");
        let msg = export(&obj, &b, &m, None, SimParams::tp3()).unwrap();
        assert!(msg.contains("t.mtl"));
        let text = std::fs::read_to_string(&obj).unwrap();
        assert!(text.contains("mtllib t.mtl"));
        assert!(dir.path().join("t.mtl").exists());
        assert!(export(&dir.path().join("t.stl"), &b, &m, None, SimParams::tp3()).is_err());
        assert!(export(&obj, &b, &m, Some(clip(1.0, 10.0)), SimParams::tp3()).is_err());
        // The assignment's scenes are flat.
        let flat = sylva::export::read_glb_materials(&std::fs::read(&glb).unwrap()).unwrap();
        assert!(flat.iter().all(|m| m.base_color.is_none()));
    }

    #[test]
    fn a_textured_tree_is_exported_with_its_textures() {
        let dir = tempfile::tempdir().unwrap();
        let b = built(SceneId::E1);
        let tex = b.content.textures.as_ref().expect("e1 is textured");
        let m = mesh_of(&b, 3, 0.1, 10).unwrap();
        let glb = dir.path().join("t.glb");
        let msg = export(&glb, &b, &m, None, SimParams::physical()).unwrap();
        assert!(msg.contains("textured"), "{msg}");
        let anim = dir.path().join("a.glb");
        export(&anim, &b, &m, Some(clip(1.0, 10.0)), SimParams::physical()).unwrap();
        for file in [&glb, &anim] {
            let mats = sylva::export::read_glb_materials(&std::fs::read(file).unwrap()).unwrap();
            let get = |name: &str| mats.iter().find(|m| m.name == name).unwrap();
            let (bark, leaves) = (get("bark"), get("leaves"));
            let side = tex.bark.base_color.width;
            assert_eq!(bark.base_color.as_ref().unwrap().width, side, "{file:?}");
            assert!(bark.normal.is_some(), "{file:?}");
            assert!(
                leaves.base_color.is_some() && leaves.alpha_mode == "MASK",
                "{file:?}"
            );
        }
        let obj = dir.path().join("t.obj");
        export(&obj, &b, &m, None, SimParams::physical()).unwrap();
        for png in ["t_bark.png", "t_bark_normal.png", "t_leaves.png"] {
            assert!(dir.path().join(png).exists(), "{png}");
        }
    }

    #[test]
    fn a_view_with_less_detail_exports_full_detail() {
        let full = built(SceneId::C2);
        let mut j = job(SceneId::C2);
        j.vertex_budget = full.vertices / 3;
        let reduced = build(&j, &|| true, &mut |_, _| {}).unwrap();
        assert!(reduced.detail.is_some());
        let m = mesh_of(&reduced, 3, 0.1, 10).unwrap();
        let n = (m.bark.vertex_count() + m.leaves.vertex_count()) as u64;
        assert_eq!(n, full.vertices);
    }

    #[test]
    fn line_views_export_a_hermite_mesh() {
        let b = built(SceneId::A1);
        assert!(b.content.mesh.is_none());
        let m = mesh_of(&b, 0, 0.1, 4).unwrap();
        assert!(m.bark.triangle_count() > 0 && m.leaves.triangle_count() > 0);
    }
}
