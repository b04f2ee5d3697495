//! Where an export's textures come from: Sylva's own ([`crate::texture`],
//! seeded) or the user's PNG files, chosen per surface by a
//! [`TextureChoice`] and made once by [`Grown::textures`] into a
//! [`Texturing`]: the [`TexturePngs`] that every writer (static and animated
//! `.glb`, `.obj`) takes, and the leaf atlas's grid that leaf cards follow.

use super::{Error, Grown};
use crate::budget;
use crate::export::{BarkPngs, TexturePngs};
use crate::texture::{self, BarkStyle, Image, LeafForm, TextureError};
use std::path::{Path, PathBuf};

/// Where the bark's texture comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BarkSource {
    /// Made by Sylva in this style (base colour and normal map).
    Style(BarkStyle),
    /// The user's PNG, as the base colour (no normal map).
    File(PathBuf),
}

/// Where the leaf atlas comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LeafSource {
    /// Made by Sylva in this form.
    Form(LeafForm),
    /// The user's PNG with alpha: a grid of `cols x rows` leaves, each with
    /// its petiole at its cell's bottom centre.
    File {
        /// The file.
        path: PathBuf,
        /// Cells across.
        cols: u32,
        /// Cells down.
        rows: u32,
    },
}

/// Which surfaces are textured, and from what; `None` keeps a surface's
/// flat colour.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct TextureChoice {
    /// The bark's texture.
    pub bark: Option<BarkSource>,
    /// The leaves' atlas (for leaf cards).
    pub leaves: Option<LeafSource>,
    /// The side of the maps Sylva makes, pixels (a power of two, 16 to 8192).
    pub size: u32,
    /// The seed of the maps Sylva makes.
    pub seed: u64,
}

impl Default for TextureChoice {
    /// Nothing textured; 1024-pixel maps, seed 0, when something is.
    fn default() -> Self {
        TextureChoice {
            bark: None,
            leaves: None,
            size: texture::DEFAULT_SIZE,
            seed: 0,
        }
    }
}

impl TextureChoice {
    /// Nothing textured (the defaults).
    pub fn new() -> Self {
        Self::default()
    }
    /// This choice with the bark textured from `bark`.
    pub fn with_bark(mut self, bark: BarkSource) -> Self {
        self.bark = Some(bark);
        self
    }
    /// This choice with the leaves textured from `leaves`.
    pub fn with_leaves(mut self, leaves: LeafSource) -> Self {
        self.leaves = Some(leaves);
        self
    }
    /// This choice with generated maps of `size x size` pixels.
    pub fn with_size(mut self, size: u32) -> Self {
        self.size = size;
        self
    }
    /// This choice with generated maps seeded by `seed`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Whether nothing is textured.
    pub fn is_empty(&self) -> bool {
        self.bark.is_none() && self.leaves.is_none()
    }

    /// Checks the size; the error names the option (the atlas grid is
    /// checked with the cards that follow it, `mesh::CardOptions`).
    pub fn validate(&self) -> Result<(), Error> {
        texture::validate_size("texture size", self.size).map_err(texture_error)
    }

    /// Bytes making the maps holds at most: per generated texel its RGBA
    /// images, height field and PNG ([`budget::TEXTURE_BYTES_PER_TEXEL`]).
    pub fn bytes(&self) -> u64 {
        let texels = (self.size as u64).pow(2);
        let generated = matches!(self.bark, Some(BarkSource::Style(_))) as u64 * 2
            + matches!(self.leaves, Some(LeafSource::Form(_))) as u64;
        generated * texels * budget::TEXTURE_BYTES_PER_TEXEL
    }
}

/// A tree's textures, made: the images for the writers, and the grid of
/// the leaf atlas (cells across, down) when the leaves are textured, which
/// leaf cards' uvs must follow (`MeshOptions::cards`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Texturing {
    /// The PNG images.
    pub pngs: TexturePngs,
    /// The leaf atlas's grid.
    pub atlas_grid: Option<(u32, u32)>,
}

/// A texture error as a pipeline error.
fn texture_error(source: TextureError) -> Error {
    Error::Texture { source }
}

/// Reads a user's PNG: its bytes as they are (embedded unchanged) and its
/// decoded image (to check it).
fn read_png(path: &Path) -> Result<(Vec<u8>, Image), Error> {
    let bytes = crate::output::read_limited(path, texture::MAX_PNG_BYTES, "texture")?;
    let image = Image::from_png(&bytes, &path.display().to_string()).map_err(texture_error)?;
    Ok((bytes, image))
}

impl Grown {
    /// The textures of `choice`, PNG-encoded for the writers: Sylva's maps
    /// made from the choice's seed (refused beforehand when they would not
    /// fit the memory budget), the user's files read, checked and kept as
    /// they are (a leaf atlas must have transparent texels to cut its
    /// leaves out).
    pub fn textures(&self, choice: &TextureChoice) -> Result<Texturing, Error> {
        choice.validate()?;
        let what = format!("the textures of {} x {} texels", choice.size, choice.size);
        self.check_beside_skeletons("texturing", what, choice.bytes())?;
        let (size, seed) = (choice.size, choice.seed);
        let (bark, leaves) = rayon::join(
            || {
                choice.bark.as_ref().map(|b| match b {
                    BarkSource::Style(style) => {
                        Ok::<_, Error>(BarkPngs::of(&texture::bark(*style, size, seed)))
                    }
                    BarkSource::File(path) => Ok(BarkPngs {
                        base_color: read_png(path)?.0,
                        normal: None,
                    }),
                })
            },
            || {
                choice.leaves.as_ref().map(|l| match l {
                    LeafSource::Form(form) => {
                        let atlas = texture::leaf_atlas(*form, size, seed);
                        Ok::<_, Error>((atlas.image.to_png(), (atlas.cols, atlas.rows)))
                    }
                    LeafSource::File { path, cols, rows } => {
                        let (bytes, image) = read_png(path)?;
                        let cut = image.pixels.iter().any(|p| p[3] < 128);
                        let kept = image.pixels.iter().any(|p| p[3] >= 128);
                        if !(cut && kept) {
                            return Err(texture_error(TextureError::Png {
                                what: path.display().to_string(),
                                reason: format!(
                                    "a leaf atlas's alpha must cut its leaves out (alpha < 128 around them, >= 128 inside), but every texel is {}",
                                    if cut { "transparent" } else { "opaque" }
                                ),
                            }));
                        }
                        Ok((bytes, (*cols, *rows)))
                    }
                })
            },
        );
        let leaves = leaves.transpose()?;
        Ok(Texturing {
            atlas_grid: leaves.as_ref().map(|(_, grid)| *grid),
            pngs: TexturePngs {
                bark: bark.transpose()?,
                leaves: leaves.map(|(png, _)| png),
            },
        })
    }
}
