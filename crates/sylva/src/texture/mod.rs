//! Sylva's own procedural textures: tileable bark (base colour and normal
//! map) in three styles and leaf atlases with alpha in three forms, made on
//! the CPU, deterministic from a seed, and PNG encoding and decoding.
//!
//! Conventions (those of glTF 2.0):
//!
//! - Images are RGBA8, rows top first; texture coordinate `u` runs along a
//!   row (left to right), `v` down the rows (top to bottom), as in glTF.
//! - Bark maps tile in both directions: `u` wraps around a branch, `v`
//!   repeats along it, so the image's vertical is the branch's length.
//! - Base colours are display-encoded sRGB; the normal map is linear.
//! - The normal map is tangent-space with glTF's convention (the
//!   `normalTexture` of the glTF 2.0 specification): `+X` is right (red,
//!   toward `+u`), `+Y` is up (green, toward the image's top row, that is
//!   toward `-v`), `+Z` toward the viewer (blue); each channel maps
//!   `[-1, 1]` to `[0, 255]`. This is the "OpenGL" (Y+) convention;
//!   DirectX-convention engines flip green.
//! - A [`LeafAtlas`] is a grid of `cols x rows` equal cells, one leaf each;
//!   in every cell the petiole's base is at the bottom centre (cell
//!   `u = 0.5, v = 1`) and the leaf points up toward the top centre, filling
//!   most of the cell's height. Alpha is 255 inside the silhouette and 0
//!   outside, with a one-pixel antialiased edge (alpha-test it at 0.5).
//!
//! Files: `image.rs` ([`Image`], PNG), `noise.rs` (tileable gradient noise,
//! fBm and Worley noise on a torus), `bark.rs`, `leaf.rs`.

mod bark;
mod image;
mod leaf;
mod noise;

pub use bark::bark;
pub use image::{Image, MAX_PNG_BYTES};
pub use leaf::leaf_atlas;

use std::str::FromStr;

/// The smallest texture side.
pub const MIN_SIZE: u32 = 16;
/// The largest texture side (generated or read).
pub const MAX_SIZE: u32 = 8192;
/// The default side of the bark maps and of the leaf atlas.
pub const DEFAULT_SIZE: u32 = 1024;
/// Cells across and down of every leaf atlas Sylva makes (variants of one form).
pub const LEAF_ATLAS_GRID: u32 = 2;

/// A bark pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum BarkStyle {
    /// Smooth grey bark with light mottling and horizontal lenticels (beech).
    Smooth,
    /// Deep vertical furrows between brown-grey ridges (oak).
    #[default]
    Furrowed,
    /// Irregular reddish-brown plates separated by dark cracks (pine).
    Plated,
}

impl BarkStyle {
    /// Every style, in order.
    pub const ALL: [BarkStyle; 3] = [BarkStyle::Smooth, BarkStyle::Furrowed, BarkStyle::Plated];

    /// The style's name as options and grammars spell it.
    pub fn name(self) -> &'static str {
        match self {
            BarkStyle::Smooth => "smooth",
            BarkStyle::Furrowed => "furrowed",
            BarkStyle::Plated => "plated",
        }
    }
}

impl FromStr for BarkStyle {
    type Err = TextureError;
    fn from_str(s: &str) -> Result<Self, TextureError> {
        BarkStyle::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| TextureError::UnknownName {
                kind: "bark style",
                value: s.to_string(),
                choices: names(BarkStyle::ALL.map(BarkStyle::name)),
            })
    }
}

impl std::fmt::Display for BarkStyle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A leaf silhouette for the atlas.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum LeafForm {
    /// An egg-shaped, finely toothed leaf (beech, birch).
    #[default]
    Ovate,
    /// A leaf with rounded lobes and deep sinuses (oak).
    Lobed,
    /// A cluster (fascicle) of needles from one base (pine).
    Needles,
}

impl LeafForm {
    /// Every form, in order.
    pub const ALL: [LeafForm; 3] = [LeafForm::Ovate, LeafForm::Lobed, LeafForm::Needles];

    /// The form's name as options and grammars spell it.
    pub fn name(self) -> &'static str {
        match self {
            LeafForm::Ovate => "ovate",
            LeafForm::Lobed => "lobed",
            LeafForm::Needles => "needles",
        }
    }
}

impl FromStr for LeafForm {
    type Err = TextureError;
    fn from_str(s: &str) -> Result<Self, TextureError> {
        LeafForm::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| TextureError::UnknownName {
                kind: "leaf form",
                value: s.to_string(),
                choices: names(LeafForm::ALL.map(LeafForm::name)),
            })
    }
}

impl std::fmt::Display for LeafForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

fn names(all: [&str; 3]) -> String {
    all.join(", ")
}

/// A bark's two maps, the same size, tileable in both directions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BarkMaps {
    /// Base colour, sRGB, opaque.
    pub base_color: Image,
    /// Tangent-space normal map, linear, glTF convention (see the module).
    pub normal: Image,
}

/// Leaves in a grid of equal cells (the layout is in the module's docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LeafAtlas {
    /// Base colour (sRGB) with alpha.
    pub image: Image,
    /// Cells across.
    pub cols: u32,
    /// Cells down.
    pub rows: u32,
}

impl LeafAtlas {
    /// The cells, each as `(u0, v0, u1, v1)` in the atlas's texture
    /// coordinates, row by row from the top left.
    pub fn cells(&self) -> Vec<[f32; 4]> {
        let (c, r) = (self.cols as f32, self.rows as f32);
        (0..self.rows)
            .flat_map(|j| {
                (0..self.cols).map(move |i| {
                    let (i, j) = (i as f32, j as f32);
                    [i / c, j / r, (i + 1.0) / c, (j + 1.0) / r]
                })
            })
            .collect()
    }
}

/// What [`generate`] makes.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct TextureOptions {
    /// The bark's style.
    pub bark: BarkStyle,
    /// The leaves' form.
    pub leaf: LeafForm,
    /// The bark maps' side, pixels (a power of two, 16 to 8192).
    pub size: u32,
    /// The leaf atlas's side, pixels (a power of two, 16 to 8192).
    pub leaf_size: u32,
    /// The seed of every random choice.
    pub seed: u64,
}

impl Default for TextureOptions {
    fn default() -> Self {
        TextureOptions {
            bark: BarkStyle::default(),
            leaf: LeafForm::default(),
            size: DEFAULT_SIZE,
            leaf_size: DEFAULT_SIZE,
            seed: 0,
        }
    }
}

impl TextureOptions {
    /// The defaults: furrowed bark, ovate leaves, 1024 pixels, seed 0.
    pub fn new() -> Self {
        Self::default()
    }
    /// These options with bark style `bark`.
    pub fn with_bark(mut self, bark: BarkStyle) -> Self {
        self.bark = bark;
        self
    }
    /// These options with leaf form `leaf`.
    pub fn with_leaf(mut self, leaf: LeafForm) -> Self {
        self.leaf = leaf;
        self
    }
    /// These options with bark maps of `size x size` pixels.
    pub fn with_size(mut self, size: u32) -> Self {
        self.size = size;
        self
    }
    /// These options with a leaf atlas of `size x size` pixels.
    pub fn with_leaf_size(mut self, size: u32) -> Self {
        self.leaf_size = size;
        self
    }
    /// These options with seed `seed`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Checks both sizes; the error names the option.
    pub fn validate(&self) -> Result<(), TextureError> {
        validate_size("size", self.size)?;
        validate_size("leaf_size", self.leaf_size)
    }
}

/// Checks that `size` (the option `option`) is a power of two from
/// [`MIN_SIZE`] to [`MAX_SIZE`].
pub fn validate_size(option: &'static str, size: u32) -> Result<(), TextureError> {
    if size.is_power_of_two() && (MIN_SIZE..=MAX_SIZE).contains(&size) {
        Ok(())
    } else {
        Err(TextureError::InvalidSize { option, size })
    }
}

/// A tree's textures.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Textures {
    /// The bark's maps.
    pub bark: BarkMaps,
    /// The leaf atlas.
    pub leaves: LeafAtlas,
}

/// The bark maps and the leaf atlas of `opts`, made side by side.
///
/// Panics when a size is invalid: check [`TextureOptions::validate`] first,
/// or call [`try_generate`].
pub fn generate(opts: &TextureOptions) -> Textures {
    if let Err(e) = opts.validate() {
        panic!("{e}");
    }
    let (bark, leaves) = rayon::join(
        || bark::bark(opts.bark, opts.size, opts.seed),
        || leaf::leaf_atlas(opts.leaf, opts.leaf_size, opts.seed),
    );
    Textures { bark, leaves }
}

/// [`generate`] after [`TextureOptions::validate`].
pub fn try_generate(opts: &TextureOptions) -> Result<Textures, TextureError> {
    opts.validate()?;
    Ok(generate(opts))
}

/// Why a texture could not be made or read.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// A size that is not a power of two from 16 to 8192.
    #[error(
        "{option} = {size}: a texture side must be a power of two from {MIN_SIZE} to {MAX_SIZE}"
    )]
    InvalidSize {
        /// The option's name.
        option: &'static str,
        /// Its value.
        size: u32,
    },
    /// A name outside a closed set.
    #[error("unknown {kind} '{value}' (choose one of: {choices})")]
    UnknownName {
        /// What was named (`bark style`, `leaf form`).
        kind: &'static str,
        /// The name given.
        value: String,
        /// The accepted names.
        choices: String,
    },
    /// Bytes that are not a readable PNG.
    #[error("{what}: {reason}")]
    Png {
        /// The source (a file path).
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// A PNG of zero or too large a side.
    #[error("{what}: a {width} x {height} image; each side must be 1 to {MAX_SIZE} pixels")]
    PngSize {
        /// The source (a file path).
        what: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] crate::output::ReadError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_choices() {
        for b in BarkStyle::ALL {
            assert_eq!(b.name().parse::<BarkStyle>().unwrap(), b);
        }
        for l in LeafForm::ALL {
            assert_eq!(l.name().parse::<LeafForm>().unwrap(), l);
        }
        let e = "birch".parse::<BarkStyle>().unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown bark style 'birch' (choose one of: smooth, furrowed, plated)"
        );
        let e = "palm".parse::<LeafForm>().unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown leaf form 'palm' (choose one of: ovate, lobed, needles)"
        );
    }

    #[test]
    fn sizes_are_powers_of_two_in_range() {
        assert!(TextureOptions::new().validate().is_ok());
        for s in [16, 256, 8192] {
            assert!(TextureOptions::new()
                .with_size(s)
                .with_leaf_size(s)
                .validate()
                .is_ok());
        }
        for s in [0, 8, 100, 1000, 16384, u32::MAX] {
            let e = TextureOptions::new()
                .with_size(s)
                .validate()
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with(&format!("size = {s}: ")) && e.contains("power of two"),
                "{e}"
            );
            let e = try_generate(&TextureOptions::new().with_leaf_size(s))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("leaf_size = {s}: ")), "{e}");
        }
    }

    #[test]
    fn atlas_cells_cover_the_unit_square() {
        let atlas = LeafAtlas {
            image: Image::new(4, 4, [0; 4]),
            cols: 2,
            rows: 2,
        };
        assert_eq!(
            atlas.cells(),
            [
                [0.0, 0.0, 0.5, 0.5],
                [0.5, 0.0, 1.0, 0.5],
                [0.0, 0.5, 0.5, 1.0],
                [0.5, 0.5, 1.0, 1.0]
            ]
        );
    }
}
