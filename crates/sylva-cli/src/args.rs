//! Argument types shared by several commands: the mesh options, the closed
//! sets of values (bark models, scenes) as clap [`ValueEnum`]s, so `--help`
//! lists them and a wrong one is a usage error, and the `WIDTHxHEIGHT` size.

use clap::builder::PossibleValue;
use clap::ValueEnum;
use std::fmt;
use sylva::mesh::{self, Junctions, MeshOptions, Model};
use sylva::scene::SceneId;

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
    /// Branches thinner than alpha * CUTOFF at their start carry leaves.
    #[arg(long, default_value_t = 0.1, value_name = "CUTOFF")]
    pub leaves_cutoff: f32,
    /// Leaves per leafy branch.
    #[arg(long, default_value_t = 10, value_name = "N")]
    pub leaves_density: u32,
    /// Refuse meshes with more vertices than this (bark and leaves together); the memory
    /// budget (--max-memory) also bounds them, at 49 bytes per vertex and 12 per triangle.
    #[arg(long, default_value_t = mesh::options::DEFAULT_MAX_VERTICES)]
    pub max_vertices: u64,
    /// How Hermite branch points join: `shared` rings (the assignment's) or one
    /// `welded` closed 2-manifold (the default for .stl output).
    #[arg(long, value_enum, value_name = "KIND")]
    pub junctions: Option<JunctionsArg>,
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
    /// The library's options for bark model `model`, with the leaves' seed.
    pub fn options(&self, model: Model, seed: u64) -> MeshOptions {
        MeshOptions::new()
            .with_model(model)
            .with_length_divisions(self.length_divisions)
            .with_radial_divisions(self.radial_divisions)
            .with_leaves_cutoff(self.leaves_cutoff)
            .with_leaves_density(self.leaves_density)
            .with_seed(seed)
            .with_max_vertices(self.max_vertices)
            .with_junctions(self.junctions.map_or(Junctions::Shared, Junctions::from))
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
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| "expected WIDTHxHEIGHT, e.g. 1920x1080".to_string())?;
    let side = |v: &str, what: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("the {what} `{v}` is not a whole number"))?;
        if !(1..=MAX_SIDE).contains(&n) {
            return Err(format!("the {what} must be 1..={MAX_SIDE} pixels"));
        }
        Ok(n)
    };
    Ok(Size {
        width: side(w, "width")?,
        height: side(h, "height")?,
    })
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
