//! Levels of detail in one `.glb`: a root node named after the tree over
//! one node per level, `<name>_LOD0`, `<name>_LOD1`, ... (the suffix that
//! Unity's and Godot's importers group into a LOD group), each a mesh with
//! a bark and a leaves primitive; the impostor, when drawn, is the last
//! level: its cards in a material of their own (the atlas's colour with
//! alpha, `MASK`, and its normal map). Levels share the bark and leaf
//! images (and, unquantized, their materials); quantized levels each carry
//! their own dequantizing transform.

use super::glb::{position_quant, primitive, Glb, Wrap};
use super::materials::{Surface, TexturePngs, ALPHA_CUTOFF};
use super::{ExportError, GlbOptions};
use crate::mesh::{Mesh, TreeMesh};
use serde_json::json;
use std::io::Write;

/// Roughness of the impostor's cards.
pub const IMPOSTOR_ROUGHNESS: f64 = 0.8;

/// The impostor's atlas, PNG-encoded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImpostorPngs {
    /// Base colour (sRGB) with alpha.
    pub color: Vec<u8>,
    /// Tangent-space normal map (linear), when there is one.
    pub normal: Option<Vec<u8>>,
}

/// The impostor level: its cards and their atlas.
#[derive(Clone, Copy, Debug)]
pub struct ImpostorLevel<'a> {
    /// The cards (uvs in the atlas, tangents along +u).
    pub mesh: &'a Mesh,
    /// The atlas.
    pub pngs: &'a ImpostorPngs,
}

/// The name of level `k` of `name`.
pub fn level_name(name: &str, k: usize) -> String {
    format!("{name}_LOD{k}")
}

/// The impostor's node `level`: its cards (plain floats whatever the
/// compression: a few dozen vertices) in a material of their own.
pub(crate) fn impostor_node<'a>(g: &mut Glb<'a>, level: &str, imp: &ImpostorLevel<'a>) -> usize {
    let base = g.png_texture("impostor_color", &imp.pngs.color, Wrap::Clamp);
    let mut material = json!({
        "name": "impostor",
        "pbrMetallicRoughness": {
            "baseColorTexture": { "index": base },
            "metallicFactor": 0.0,
            "roughnessFactor": IMPOSTOR_ROUGHNESS,
        },
        "alphaMode": "MASK",
        "alphaCutoff": ALPHA_CUTOFF,
    });
    if let Some(normal) = &imp.pngs.normal {
        let n = g.png_texture("impostor_normal", normal, Wrap::Clamp);
        material["normalTexture"] = json!({ "index": n });
    }
    let material = g.push_material(material);
    let attributes = g.mesh_attributes(imp.mesh, (true, imp.pngs.normal.is_some()));
    let indices = g.indices(&imp.mesh.indices);
    let m = g.mesh_of(level, vec![primitive(attributes, indices, material)]);
    g.node(json!({ "name": level, "mesh": m }))
}

fn lod_glb<'a>(
    name: &str,
    levels: &[&'a TreeMesh],
    impostor: Option<ImpostorLevel<'a>>,
    pngs: Option<&'a TexturePngs>,
    opts: &GlbOptions,
) -> Result<Glb<'a>, ExportError> {
    let mut g = Glb::compressed(opts.compression);
    let mut children = Vec::new();
    // Plain levels share each surface's material; quantized ones each need
    // their own (its texture transform follows the level's uvs).
    let mut shared = [None; 2];
    for (k, tree) in levels.iter().enumerate() {
        let pq = position_quant(&g, tree);
        let mut primitives = Vec::new();
        for (s, surface) in Surface::ALL.into_iter().enumerate() {
            let mesh = surface.mesh(tree);
            if mesh.positions.is_empty() || mesh.indices.is_empty() {
                continue;
            }
            let material = match (pq, shared[s]) {
                (None, Some(m)) => m,
                _ => g.surface_material(surface, pngs),
            };
            if pq.is_none() {
                shared[s] = Some(material);
            }
            let (attributes, indices) = g.surface_geometry(surface, mesh, pngs, material, pq)?;
            primitives.push(primitive(attributes, indices, material));
        }
        if primitives.is_empty() {
            continue;
        }
        let level = level_name(name, k);
        let m = g.mesh_of(&level, primitives);
        let mut node = json!({ "name": level, "mesh": m });
        if let Some(pq) = pq {
            node["translation"] = json!(pq.offset.to_array());
            node["scale"] = json!([pq.scale, pq.scale, pq.scale]);
        }
        children.push(g.node(node));
    }
    if let Some(imp) = impostor {
        children.push(impostor_node(&mut g, &level_name(name, levels.len()), &imp));
    }
    let root = g.node(json!({ "name": name, "children": children }));
    g.root(root);
    Ok(g)
}

/// Writes `levels` (level 0 first) and the impostor after them as one GLB
/// to `w`, the trees' materials textured by `pngs` when given, the vertex
/// data stored as `opts` say (the impostor's cards stay floats).
pub fn write_lod_glb(
    name: &str,
    levels: &[&TreeMesh],
    impostor: Option<ImpostorLevel<'_>>,
    pngs: Option<&TexturePngs>,
    opts: &GlbOptions,
    w: &mut dyn Write,
) -> Result<(), ExportError> {
    lod_glb(name, levels, impostor, pngs, opts)?.write_to(w)
}

/// [`write_lod_glb`] into memory.
pub fn lod_glb_bytes(
    name: &str,
    levels: &[&TreeMesh],
    impostor: Option<ImpostorLevel<'_>>,
    pngs: Option<&TexturePngs>,
    opts: &GlbOptions,
) -> Result<Vec<u8>, ExportError> {
    lod_glb(name, levels, impostor, pngs, opts)?.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{lod, MeshOptions};
    use crate::{lsystem, preset, turtle};

    fn levels() -> Vec<lod::Level> {
        let g = preset::get("small-tree").unwrap();
        let d = lsystem::derive(
            &g,
            &lsystem::RewriteOptions::new(6, lsystem::Mode::Deterministic),
        )
        .unwrap();
        let sk = turtle::interpret(&d.symbols, &turtle::TurtleParams::of(&g)).unwrap();
        lod::levels(&sk, g.alpha as f32, &MeshOptions::default(), 2).unwrap()
    }

    #[test]
    fn levels_are_named_nodes_under_the_tree_and_read_back() {
        let levels = levels();
        let imp = lod::impostor(&levels[0].mesh, glam::Vec3::ZERO);
        let png = crate::texture::Image::new(8, 4, [10, 120, 20, 255]).to_png();
        let pngs = ImpostorPngs {
            color: png.clone(),
            normal: Some(png),
        };
        let trees: Vec<&TreeMesh> = levels.iter().map(|l| &l.mesh).collect();
        for compression in [
            super::super::Compression::None,
            super::super::Compression::Quantize,
        ] {
            let opts = GlbOptions::default().with_compression(compression);
            let imp_level = ImpostorLevel {
                mesh: &imp.mesh,
                pngs: &pngs,
            };
            let bytes = lod_glb_bytes("oak", &trees, Some(imp_level), None, &opts).unwrap();
            let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
            let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
            let names: Vec<&str> = doc["nodes"]
                .as_array()
                .unwrap()
                .iter()
                .map(|n| n["name"].as_str().unwrap())
                .collect();
            assert_eq!(names, ["oak_LOD0", "oak_LOD1", "oak_LOD2", "oak"]);
            assert_eq!(doc["scenes"][0]["nodes"], json!([3]));
            assert_eq!(doc["nodes"][3]["children"], json!([0, 1, 2]));
            // Two primitives per mesh level, one for the impostor.
            let prims = |m: usize| doc["meshes"][m]["primitives"].as_array().unwrap().len();
            assert_eq!((prims(0), prims(1), prims(2)), (2, 2, 1));
            let read = super::super::read_glb(&bytes).unwrap();
            let tris: usize = read.iter().map(|m| m.mesh.triangle_count()).sum();
            let want: usize = levels.iter().map(|l| l.triangles() as usize).sum::<usize>()
                + imp.mesh.triangle_count();
            assert_eq!(tris, want);
        }
    }
}
