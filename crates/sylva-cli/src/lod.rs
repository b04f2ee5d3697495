//! Levels of detail in the commands: `generate --lod`'s impostor, its
//! atlas drawn by `sylva-render` from the full tree dressed as the export
//! dresses it (the same textures, decoded from the PNGs the file embeds),
//! or, without a GPU adapter, a note that the file gets its mesh levels
//! only; and `render --lod`'s choice of the level to draw.

use anyhow::{bail, Context, Result};
use sylva::export::{ImpostorPngs, TexturePngs};
use sylva::mesh::lod::Impostor;
use sylva::mesh::TreeMesh;
use sylva::pipeline::Silent;
use sylva::scene::{GrownTree, Materials, SceneContent, SceneSpec};
use sylva::texture::{BarkMaps, Image, LeafAtlas, Textures};
use sylva_render::impostor::{self, Dressed};

/// A flat tangent-space normal (for a bark texture that has no normal map).
const FLAT_NORMAL: [u8; 4] = [128, 128, 255, 255];

/// The impostor's atlas of `full` (textured by `pngs`, leaf cells in
/// `grid`), `cell` pixels per view; `None` when there is no GPU adapter,
/// said on standard error.
pub fn bake(
    full: &TreeMesh,
    imp: &Impostor,
    pngs: Option<&TexturePngs>,
    grid: Option<(u32, u32)>,
    cell: u32,
) -> Result<Option<ImpostorPngs>> {
    let gpu = match sylva_render::Gpu::new() {
        Ok(gpu) => gpu,
        Err(e) => {
            eprintln!(
                "note: no GPU adapter to draw the impostor ({e}); writing the mesh levels only"
            );
            return Ok(None);
        }
    };
    let decode =
        |png: &[u8], what: &str| Image::from_png(png, what).context("reading back a texture");
    let bark = match pngs.and_then(|p| p.bark.as_ref()) {
        Some(b) => Some(BarkMaps {
            base_color: decode(&b.base_color, "bark base colour")?,
            normal: match &b.normal {
                Some(n) => decode(n, "bark normal map")?,
                None => Image::new(4, 4, FLAT_NORMAL),
            },
        }),
        None => None,
    };
    let leaves = match pngs.and_then(|p| p.leaves.as_ref()) {
        Some(png) => {
            let (cols, rows) = grid.unwrap_or((1, 1));
            Some(LeafAtlas {
                image: decode(png, "leaf atlas")?,
                cols,
                rows,
            })
        }
        None => None,
    };
    let dressed = Dressed {
        mesh: full,
        bark: bark.as_ref(),
        leaves: leaves.as_ref(),
        materials: Materials::default(),
    };
    let maps = impostor::bake(&gpu, &dressed, imp, cell).context("drawing the impostor")?;
    let (color, normal) = std::thread::scope(|s| {
        let normal = s.spawn(|| maps.normal.to_png());
        let color = maps.color.to_png();
        (color, normal.join().expect("PNG encoding does not panic"))
    });
    Ok(Some(ImpostorPngs {
        color,
        normal: Some(normal),
    }))
}

/// The tree's node name from its grammar's `name`: a grammar file's stem
/// (`dir/oak.lsys` -> `oak`, `trees.json:Oak` -> `Oak`), every character
/// but ASCII letters, digits, `-` and `_` as `_` (names an engine's
/// importer takes as they are).
pub fn node_name(name: &str) -> String {
    let name = match name.rsplit_once(':') {
        Some((file, entry)) if file.ends_with(".json") && !entry.is_empty() => entry,
        _ => name,
    };
    let path = std::path::Path::new(name);
    let is_file = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("lsys") || e.eq_ignore_ascii_case("json"));
    let name = match path.file_stem().and_then(|s| s.to_str()) {
        Some(stem) if is_file => stem,
        _ => name,
    };
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "tree".into()
    } else {
        s
    }
}

/// Replaces `content`'s tree by its level `k` of `count` (`count - 1` the
/// impostor, drawn on `gpu` from the full tree at `cell` pixels per view);
/// `spec` and `tree` are the scene's, which must hold one tree at the origin.
pub fn level_content(
    gpu: &sylva_render::Gpu,
    content: &mut SceneContent,
    spec: &SceneSpec,
    trees: &[GrownTree],
    (k, count): (u32, u32),
    cell: u32,
) -> Result<()> {
    let (Some(full), [tree]) = (content.mesh.take(), trees) else {
        bail!("--lod {k}: needs one tree drawn as a mesh (the hermite or rough model)");
    };
    if tree.offset != glam::Vec3::ZERO {
        bail!("--lod {k}: needs a tree at the origin");
    }
    if k + 1 < count {
        let mut lods = tree
            .tree
            .lods(&full, &spec.mesh, k, &mut Silent)
            .context("making the levels of detail")?;
        content.mesh = Some(match lods.levels.pop() {
            Some(level) => level.mesh,
            None => full,
        });
        return Ok(());
    }
    let imp = tree.tree.impostor(&full);
    let dressed = Dressed::in_textures(&full, content.textures.as_ref(), spec.materials);
    let maps = impostor::bake(gpu, &dressed, &imp, cell).context("drawing the impostor")?;
    let bark = match content.textures.take() {
        Some(t) => t.bark,
        None => BarkMaps {
            base_color: Image::new(4, 4, [255; 4]),
            normal: Image::new(4, 4, FLAT_NORMAL),
        },
    };
    content.textures = Some(Textures {
        bark,
        leaves: LeafAtlas {
            image: maps.color,
            cols: 1,
            rows: 1,
        },
    });
    content.leaf_normals = Some(maps.normal);
    content.mesh = Some(TreeMesh {
        bark: Default::default(),
        leaves: imp.mesh,
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::node_name;

    #[test]
    fn node_names_are_the_grammars_plain_names() {
        assert_eq!(node_name("silver-birch"), "silver-birch");
        assert_eq!(node_name("plant-1.26"), "plant-1_26");
        assert_eq!(node_name("/tmp/my trees/oak.lsys"), "oak");
        assert_eq!(node_name("trees.json:Small Tree"), "Small_Tree");
        assert_eq!(node_name("c:odd"), "c_odd");
        assert_eq!(node_name(""), "tree");
    }
}
