//! The tree's two materials, `bark` and `leaves`, for every exporter: the
//! assignment's flat colours, or glTF 2.0 metallic-roughness materials over
//! PNG images ([`TexturePngs`]): bark with a base colour and a normal map
//! (tiling, roughness 0.9), leaves with a base colour whose alpha cuts the
//! card's outline (`MASK` at 0.5, double-sided, clamped to the atlas).

use super::glb::{Glb, Wrap};
use crate::color::{self, Color};
use crate::mesh::{Mesh, TreeMesh};
use serde_json::json;

/// Roughness of textured bark (glTF's `roughnessFactor`): rough, not a mirror.
pub const BARK_ROUGHNESS: f64 = 0.9;
/// Roughness of textured leaves: a little sheen.
pub const LEAF_ROUGHNESS: f64 = 0.7;
/// Alpha below which a leaf texel is cut away (glTF's `alphaCutoff`).
pub const ALPHA_CUTOFF: f64 = 0.5;

/// The bark's two images, PNG-encoded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BarkPngs {
    /// Base colour (sRGB).
    pub base_color: Vec<u8>,
    /// Tangent-space normal map (linear), when there is one.
    pub normal: Option<Vec<u8>>,
}

/// The PNG images an export dresses its materials in; a surface without
/// its image keeps its flat colour.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TexturePngs {
    /// The bark's base colour and normal map.
    pub bark: Option<BarkPngs>,
    /// The leaf atlas (base colour with alpha), for leaf cards.
    pub leaves: Option<Vec<u8>>,
}

impl BarkPngs {
    /// Sylva's bark maps, both encoded (side by side).
    pub fn of(maps: &crate::texture::BarkMaps) -> BarkPngs {
        let (base_color, normal) =
            rayon::join(|| maps.base_color.to_png(), || maps.normal.to_png());
        BarkPngs {
            base_color,
            normal: Some(normal),
        }
    }
}

impl TexturePngs {
    /// Sylva's bark maps and leaf atlas (a scene's [`crate::texture::Textures`]),
    /// encoded side by side.
    pub fn of(t: &crate::texture::Textures) -> TexturePngs {
        let (bark, leaves) = rayon::join(|| BarkPngs::of(&t.bark), || t.leaves.image.to_png());
        TexturePngs {
            bark: Some(bark),
            leaves: Some(leaves),
        }
    }

    /// Whether any surface is textured.
    pub fn is_empty(&self) -> bool {
        self.bark.is_none() && self.leaves.is_none()
    }

    /// The images' bytes in all.
    pub fn byte_len(&self) -> u64 {
        let bark = self.bark.as_ref().map_or(0, |b| {
            b.base_color.len() + b.normal.as_ref().map_or(0, Vec::len)
        });
        (bark + self.leaves.as_ref().map_or(0, Vec::len)) as u64
    }
}

/// One of the tree's two surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Surface {
    /// The branches.
    Bark,
    /// The leaves.
    Leaves,
}

impl Surface {
    /// Both, in file order.
    pub(crate) const ALL: [Surface; 2] = [Surface::Bark, Surface::Leaves];

    /// The name of its mesh, node and material.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Surface::Bark => "bark",
            Surface::Leaves => "leaves",
        }
    }

    /// Its flat colour.
    pub(crate) fn colour(self) -> Color {
        match self {
            Surface::Bark => color::BARK,
            Surface::Leaves => color::LEAVES,
        }
    }

    /// Its mesh in `tree`.
    pub(crate) fn mesh(self, tree: &TreeMesh) -> &Mesh {
        match self {
            Surface::Bark => &tree.bark,
            Surface::Leaves => &tree.leaves,
        }
    }

    /// Whether `pngs` texture it.
    pub(crate) fn is_textured(self, pngs: Option<&TexturePngs>) -> bool {
        match self {
            Surface::Bark => pngs.is_some_and(|p| p.bark.is_some()),
            Surface::Leaves => pngs.is_some_and(|p| p.leaves.is_some()),
        }
    }

    /// Which of its optional attributes an export with `pngs` writes:
    /// (uvs, tangents). Without images, the uvs as ever; with them, uvs
    /// only where a texture reads them and tangents only under a normal map
    /// (glTF validators report attributes that no material uses).
    pub(crate) fn attributes(self, pngs: Option<&TexturePngs>) -> (bool, bool) {
        let normal_map = match (self, pngs) {
            (Surface::Bark, Some(TexturePngs { bark: Some(b), .. })) => b.normal.is_some(),
            _ => false,
        };
        let uvs = pngs.is_none_or(TexturePngs::is_empty) || self.is_textured(pngs);
        (uvs, normal_map)
    }
}

impl<'a> Glb<'a> {
    /// The material of `surface`: textured from `pngs` when they hold its
    /// images (each image added to the binary chunk here, so only used
    /// images are written), else its flat colour as today.
    pub(crate) fn surface_material(
        &mut self,
        surface: Surface,
        pngs: Option<&'a TexturePngs>,
    ) -> usize {
        let name = surface.name();
        match (surface, pngs) {
            (Surface::Bark, Some(TexturePngs { bark: Some(b), .. })) => {
                let base = self.png_texture("bark_base_color", &b.base_color, Wrap::Repeat);
                let mut m = json!({
                    "name": name,
                    "pbrMetallicRoughness": {
                        "baseColorTexture": { "index": base },
                        "metallicFactor": 0.0,
                        "roughnessFactor": BARK_ROUGHNESS,
                    },
                });
                if let Some(normal) = &b.normal {
                    let normal = self.png_texture("bark_normal", normal, Wrap::Repeat);
                    m["normalTexture"] = json!({ "index": normal });
                }
                self.push_material(m)
            }
            (
                Surface::Leaves,
                Some(TexturePngs {
                    leaves: Some(png), ..
                }),
            ) => {
                let base = self.png_texture("leaf_atlas", png, Wrap::Clamp);
                self.push_material(json!({
                    "name": name,
                    "pbrMetallicRoughness": {
                        "baseColorTexture": { "index": base },
                        "metallicFactor": 0.0,
                        "roughnessFactor": LEAF_ROUGHNESS,
                    },
                    "alphaMode": "MASK",
                    "alphaCutoff": ALPHA_CUTOFF,
                    "doubleSided": true,
                }))
            }
            _ => self.material(name, surface.colour(), surface == Surface::Leaves),
        }
    }
}
