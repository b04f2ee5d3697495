//! Argument types shared by several commands: the mesh options, the
//! textures (what the flags and the grammar's `leaves:`/`bark:`/`leaf:` keys
//! make of them: [`TextureArgs::resolve`]), the closed sets of values (bark
//! models, scenes, leaf kinds, bark styles, leaf forms) as clap value
//! parsers, so `--help` lists them and a wrong one is a usage error, and the
//! `WIDTHxHEIGHT` size.

use anyhow::{bail, Result};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::ValueEnum;
use std::fmt;
use std::path::PathBuf;
use sylva::lsystem::Look;
use sylva::mesh::{self, Junctions, LeafKind, MeshOptions, Model};
use sylva::pipeline::{BarkSource, LeafSource, TextureChoice};
use sylva::scene::{SceneId, SceneSpec};
use sylva::texture::{BarkStyle, LeafForm, TextureOptions, LEAF_ATLAS_GRID};

/// The bark models a mesh can be built with (`--model` of `generate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MeshModel {
    /// Continuous generalized cylinders along Hermite curves, triangle leaves.
    Hermite,
    /// One closed cylinder per branch, square leaves.
    Rough,
}

impl From<MeshModel> for Model {
    fn from(m: MeshModel) -> Model {
        match m {
            MeshModel::Hermite => Model::Hermite,
            MeshModel::Rough => Model::Rough,
        }
    }
}

/// The mesh model's options on the command line (`generate` and `render`
/// flatten the same group).
#[derive(clap::Args, Clone, Debug)]
#[group(id = "mesh")]
pub struct MeshArgs {
    /// Hermite samples per branch (rings at t = 0, 1/L, ..., 1).
    #[arg(long, default_value_t = 4, value_name = "L")]
    pub length_divisions: u32,
    /// Points per ring (sides of a rough cylinder).
    #[arg(long, default_value_t = 5, value_name = "R")]
    pub radial_divisions: u32,
    /// Branches thinner than alpha * CUTOFF at their start carry leaves
    /// [default: the grammar's `leaves_cutoff:`, else 0.1].
    #[arg(long, value_name = "CUTOFF")]
    pub leaves_cutoff: Option<f32>,
    /// Leaves per leafy branch [default: the grammar's `leaves_density:`, else 10].
    #[arg(long, value_name = "N")]
    pub leaves_density: Option<u32>,
    /// A leaf card's length, a multiple of alpha [default: the grammar's
    /// `leaf_size:`, else 1].
    #[arg(long, value_name = "SIZE")]
    pub leaf_size: Option<f32>,
    /// Refuse meshes with more vertices than this (bark and leaves together); the memory
    /// budget (--max-memory) also bounds them, at 49 bytes per vertex and 12 per triangle.
    #[arg(long, default_value_t = mesh::options::DEFAULT_MAX_VERTICES)]
    pub max_vertices: u64,
    /// How Hermite branch points join: `shared` rings (the assignment's) or one
    /// `welded` closed 2-manifold (the default for .stl output).
    #[arg(long, value_enum, value_name = "KIND")]
    pub junctions: Option<JunctionsArg>,
    /// Leaves: `triangles` (the hermite model's), `squares` (the rough
    /// model's) or textured `cards` (default: the grammar's `leaves:`, else
    /// the model's own).
    #[arg(long, value_name = "KIND", value_parser = leaf_kinds())]
    pub leaves: Option<LeafKind>,
}

/// The value parser of `--leaves`: the kinds a user names.
fn leaf_kinds() -> impl TypedValueParser<Value = LeafKind> {
    PossibleValuesParser::new(["triangles", "squares", "cards"])
        .map(|s| s.parse::<LeafKind>().expect("a listed leaf kind"))
}

/// The value parser of `--bark-style`.
fn bark_styles() -> impl TypedValueParser<Value = BarkStyle> {
    PossibleValuesParser::new(BarkStyle::ALL.map(BarkStyle::name))
        .map(|s| s.parse::<BarkStyle>().expect("a listed bark style"))
}

/// The value parser of `--leaf-form`.
fn leaf_forms() -> impl TypedValueParser<Value = LeafForm> {
    PossibleValuesParser::new(LeafForm::ALL.map(LeafForm::name))
        .map(|s| s.parse::<LeafForm>().expect("a listed leaf form"))
}

/// Textures on the command line (`generate`): Sylva's own in a style or
/// form, or the user's PNG files; on by default only where the grammar asks
/// for them or the leaves are cards.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct TextureArgs {
    /// Bark texture made by Sylva: smooth (beech), furrowed (oak) or plated
    /// (pine) [default: the grammar's `bark:`, else furrowed]; turns textures on.
    #[arg(long, value_name = "STYLE", value_parser = bark_styles())]
    pub bark_style: Option<BarkStyle>,
    /// Leaf atlas made by Sylva: ovate, lobed or needles (crossed cards)
    /// [default: the grammar's `leaf:`, else ovate]; turns leaf cards on.
    #[arg(long, value_name = "FORM", value_parser = leaf_forms())]
    pub leaf_form: Option<LeafForm>,
    /// Your own bark texture (a PNG, tiling; the base colour, no normal map).
    #[arg(long, value_name = "FILE.png", conflicts_with = "bark_style")]
    pub bark_texture: Option<PathBuf>,
    /// Your own leaf atlas (a PNG with alpha: a grid of leaves, each with
    /// its petiole at its cell's bottom centre); turns leaf cards on.
    #[arg(long, value_name = "FILE.png", conflicts_with = "leaf_form")]
    pub leaf_texture: Option<PathBuf>,
    /// The grid of --leaf-texture, COLSxROWS cells.
    #[arg(long, value_name = "CxR", requires = "leaf_texture", value_parser = parse_grid)]
    pub leaf_atlas_grid: Option<(u32, u32)>,
    /// Side of the textures Sylva makes, pixels (a power of two, 16 to 8192).
    #[arg(long, value_name = "N", default_value_t = sylva::texture::DEFAULT_SIZE, value_parser = parse_texture_size)]
    pub texture_size: u32,
    /// Flat colours only, whatever the grammar asks for (leaf cards stay cards).
    #[arg(long, conflicts_with_all = ["bark_style", "leaf_form", "bark_texture", "leaf_texture"])]
    pub no_textures: bool,
}

/// Parses `--texture-size`: a power of two from 16 to 8192.
pub fn parse_texture_size(s: &str) -> Result<u32, String> {
    let bad = || {
        format!(
            "a texture side must be a power of two from {} to {}",
            sylva::texture::MIN_SIZE,
            sylva::texture::MAX_SIZE
        )
    };
    let n: u32 = s.trim().parse().map_err(|_| bad())?;
    sylva::texture::validate_size("texture size", n).map_err(|_| bad())?;
    Ok(n)
}

/// Parses `COLSxROWS` (`x` or `X`), each 1..=[`mesh::options::MAX_ATLAS_CELLS`].
pub fn parse_grid(s: &str) -> Result<(u32, u32), String> {
    let max = mesh::options::MAX_ATLAS_CELLS;
    parse_pair(s, "COLSxROWS, e.g. 2x2", ["columns", "rows"], max, "")
}

/// Parses `AxB` (`x` or `X`, `expected` in the error when neither is
/// there): two whole numbers in 1..=`max`, named by `names` in errors,
/// `unit` after the range.
fn parse_pair(
    s: &str,
    expected: &str,
    names: [&str; 2],
    max: u32,
    unit: &str,
) -> Result<(u32, u32), String> {
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected {expected}"))?;
    let one = |v: &str, what: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("the {what} `{v}` is not a whole number"))?;
        if !(1..=max).contains(&n) {
            return Err(format!("the {what} must be 1..={max}{unit}"));
        }
        Ok(n)
    };
    Ok((one(a, names[0])?, one(b, names[1])?))
}

/// A tree's leaves and textures, resolved from the flags and the grammar.
#[derive(Clone, Debug, PartialEq)]
pub struct Dress {
    /// The leaf kind the mesh gets.
    pub leaves: LeafKind,
    /// What is textured, from what.
    pub textures: TextureChoice,
    /// Whether the leaf cards are crossed quads (needle clusters).
    pub crossed: bool,
}

impl Dress {
    /// Dresses `spec`, a source's scene, for drawing: these leaves, and the
    /// textures the renderer draws, which are Sylva's own maps on the bark
    /// and on leaf cards together (the renderer takes a scene's bark and
    /// atlas as a pair). The user's PNG files, and a textured bark without
    /// cards, are refused with what to do instead.
    pub fn put_on(&self, spec: &mut SceneSpec) -> Result<()> {
        spec.mesh.leaves = self.leaves;
        spec.mesh.cards = spec.mesh.cards.with_crossed(self.crossed);
        spec.textures = self.drawn()?;
        if spec.textures.is_some() {
            spec.mesh.cards = spec.mesh.cards.with_atlas(LEAF_ATLAS_GRID, LEAF_ATLAS_GRID);
        }
        Ok(())
    }

    /// The textures drawn for this dress (see [`Dress::put_on`]).
    fn drawn(&self) -> Result<Option<TextureOptions>> {
        let choice = &self.textures;
        if choice.is_empty() {
            return Ok(None);
        }
        let own =
            "the renderer draws Sylva's own textures; your PNG files go into generate's exports";
        let bark = match &choice.bark {
            Some(BarkSource::Style(s)) => *s,
            Some(BarkSource::File(p)) => bail!("--bark-texture {}: {own}", p.display()),
            None => Default::default(),
        };
        let leaf = match &choice.leaves {
            Some(LeafSource::Form(f)) => *f,
            Some(LeafSource::File { path, .. }) => bail!("--leaf-texture {}: {own}", path.display()),
            None => bail!(
                "a textured bark with {}: textures are drawn with leaf cards; add --leaves cards (or the grammar's `leaves: cards`), or --no-textures",
                match self.leaves {
                    LeafKind::Auto => "the model's own leaves".to_string(),
                    k => format!("--leaves {}", k.name()),
                }
            ),
        };
        Ok(Some(
            TextureOptions::new()
                .with_bark(bark)
                .with_leaf(leaf)
                .with_size(choice.size)
                .with_leaf_size(choice.size),
        ))
    }
}

impl TextureArgs {
    /// No texture flag given: the grammar's keys alone decide (the viewer,
    /// which has no texture flags).
    pub fn none() -> TextureArgs {
        TextureArgs {
            texture_size: sylva::texture::DEFAULT_SIZE,
            ..TextureArgs::default()
        }
    }

    /// The first texture flag given, as the command line spells it.
    pub fn first_flag(&self) -> Option<&'static str> {
        [
            ("--bark-style", self.bark_style.is_some()),
            ("--leaf-form", self.leaf_form.is_some()),
            ("--bark-texture", self.bark_texture.is_some()),
            ("--leaf-texture", self.leaf_texture.is_some()),
            ("--no-textures", self.no_textures),
        ]
        .into_iter()
        .find_map(|(flag, given)| given.then_some(flag))
    }

    /// The leaves and textures of a tree whose grammar says `look`, with
    /// `--leaves` at `leaves` and the textures seeded by `seed`. Flags
    /// override the grammar's keys; textures are on when the leaves are
    /// cards or a bark or leaf texture is asked for (by flag or key), unless
    /// `--no-textures`; a leaf form or file makes the leaves cards unless
    /// `--leaves` says otherwise (then with a flag it is an error).
    pub fn resolve(&self, leaves: Option<LeafKind>, look: &Look, seed: u64) -> Result<Dress> {
        let leaf_flag = match (&self.leaf_form, &self.leaf_texture) {
            (Some(_), _) => Some("--leaf-form"),
            (_, Some(_)) => Some("--leaf-texture"),
            _ => None,
        };
        if let (Some(flag), Some(kind)) = (leaf_flag, leaves) {
            if kind != LeafKind::Cards {
                bail!(
                    "{flag}: leaf textures go on leaf cards, not on --leaves {}; use --leaves cards or leave --leaves out",
                    kind.name()
                );
            }
        }
        let leaves =
            leaves
                .or(look.leaves)
                .unwrap_or(if leaf_flag.is_some() || look.leaf.is_some() {
                    LeafKind::Cards
                } else {
                    LeafKind::Auto
                });
        let cards = leaves == LeafKind::Cards;
        let bark_asked =
            self.bark_style.is_some() || self.bark_texture.is_some() || look.bark.is_some();
        let textured = !self.no_textures && (cards || bark_asked);
        let mut textures = TextureChoice::new()
            .with_size(self.texture_size)
            .with_seed(seed);
        let form = self.leaf_form.or(look.leaf).unwrap_or_default();
        if textured {
            textures = textures.with_bark(match &self.bark_texture {
                Some(path) => BarkSource::File(path.clone()),
                None => BarkSource::Style(self.bark_style.or(look.bark).unwrap_or_default()),
            });
            if cards {
                textures = textures.with_leaves(match &self.leaf_texture {
                    Some(path) => {
                        let (cols, rows) = self.leaf_atlas_grid.unwrap_or((1, 1));
                        LeafSource::File {
                            path: path.clone(),
                            cols,
                            rows,
                        }
                    }
                    None => LeafSource::Form(form),
                });
            }
        }
        Ok(Dress {
            leaves,
            crossed: cards && self.leaf_texture.is_none() && form == LeafForm::Needles,
            textures,
        })
    }
}

/// The values of `--junctions`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum JunctionsArg {
    /// Children start from their parent's last ring.
    Shared,
    /// One welded, watertight surface.
    Welded,
}

impl From<JunctionsArg> for Junctions {
    fn from(j: JunctionsArg) -> Junctions {
        match j {
            JunctionsArg::Shared => Junctions::Shared,
            JunctionsArg::Welded => Junctions::Welded,
        }
    }
}

impl MeshArgs {
    /// The library's options for bark model `model`, with the leaves' seed,
    /// for a grammar whose keys say `look` (the flags win over its leaf
    /// density, cutoff and card size).
    pub fn options(&self, model: Model, seed: u64, look: &Look) -> MeshOptions {
        // The flags are a look of their own, put on over the grammar's.
        let flags = Look {
            leaves_density: self.leaves_density,
            leaves_cutoff: self.leaves_cutoff,
            leaf_size: self.leaf_size,
            ..Look::default()
        };
        flags
            .dress(look.dress(MeshOptions::new()))
            .with_model(model)
            .with_length_divisions(self.length_divisions)
            .with_radial_divisions(self.radial_divisions)
            .with_seed(seed)
            .with_max_vertices(self.max_vertices)
            .with_junctions(self.junctions.map_or(Junctions::Shared, Junctions::from))
            .with_leaves(self.leaves.unwrap_or_default())
    }
}

/// One of the assignment's scenes, `a1` ... `d2` (`--scene`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SceneArg(pub SceneId);

/// Every scene, in the library's order.
const SCENES: [SceneArg; SceneId::ALL.len()] = {
    let mut all = [SceneArg(SceneId::A1); SceneId::ALL.len()];
    let mut i = 0;
    while i < all.len() {
        all[i] = SceneArg(SceneId::ALL[i]);
        i += 1;
    }
    all
};

impl ValueEnum for SceneArg {
    fn value_variants<'a>() -> &'a [Self] {
        &SCENES
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.0.name()).help(self.0.spec().title))
    }
}

/// The most pixels on either side of an image.
pub const MAX_SIDE: u32 = 16384;

/// An image size, `WIDTHxHEIGHT` on the command line (each side
/// 1..=[`MAX_SIDE`] pixels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
}

impl Size {
    /// Width over height.
    pub fn aspect(self) -> f32 {
        self.width as f32 / self.height as f32
    }
}

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// Parses `WIDTHxHEIGHT` (`x` or `X`): clap's value parser of `--size` and
/// `--png-size`, so a bad size is a usage error naming the flag.
pub fn parse_size(s: &str) -> Result<Size, String> {
    let (width, height) = parse_pair(
        s,
        "WIDTHxHEIGHT, e.g. 1920x1080",
        ["width", "height"],
        MAX_SIDE,
        " pixels",
    )?;
    Ok(Size { width, height })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_say_why() {
        assert_eq!(parse_size("1920x1080").unwrap().to_string(), "1920x1080");
        assert_eq!(
            parse_size("320X180").unwrap(),
            Size {
                width: 320,
                height: 180
            }
        );
        for (bad, why) in [
            ("1920", "expected WIDTHxHEIGHT"),
            ("0x10", "the width must be 1..=16384"),
            ("10x0", "the height must be 1..=16384"),
            ("axb", "the width `a` is not a whole number"),
            ("20000x10", "the width must be"),
            ("-1x5", "the width `-1`"),
        ] {
            let e = parse_size(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn every_scene_is_a_value_named_as_the_library_names_it() {
        let names: Vec<_> = SceneArg::value_variants()
            .iter()
            .map(|s| s.to_possible_value().unwrap().get_name().to_string())
            .collect();
        let want: Vec<_> = SceneId::ALL.iter().map(|id| id.name()).collect();
        assert_eq!(names, want);
        assert_eq!(
            SceneArg::from_str("C2", true).unwrap(),
            SceneArg(SceneId::C2)
        );
        assert_eq!(Model::from(MeshModel::Rough), Model::Rough);
    }
}
