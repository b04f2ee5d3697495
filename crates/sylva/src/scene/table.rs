//! The scenes as data: the assignment's eight and Sylva's own `e1` (a
//! textured species-like tree in the wind): which grammar, how to grow and
//! dress it (pipeline options, textures), and how to look at it.

use super::{Camera, Materials, World};
use crate::mesh::{self, CardOptions, LeafKind, MeshOptions};
use crate::pipeline::{GrowOptions, DEFAULT_SIMPLIFY_THRESHOLD};
use crate::sim::SimParams;
use crate::texture::{BarkStyle, LeafForm, TextureOptions};
use glam::Vec3;

/// E1's tree's box with its leaves (the birch's skeleton spans
/// -2.1..1.8 x 0..7.8 x -2.9..2.1 at seed 0), which its camera frames.
const E1_BOX: [[f32; 3]; 2] = [[-2.6, 0.0, -3.3], [2.3, 8.3, 2.5]];
/// E1's bark maps' and leaf atlas's side, pixels.
const E1_TEXTURE_SIZE: u32 = 512;

/// Where E1's sun stands (it shines at the origin).
const E1_SUN: Vec3 = Vec3::new(5.0, 12.0, 7.0);

/// E1's world: the assignment's sky, ground and lights, the sun moved from
/// overhead to the front right (so the trunk's bark is lit and the shadow
/// falls behind the tree), its shadow camera widened to the box `lo..hi`.
fn e1_world(lo: Vec3, hi: Vec3) -> World {
    let mut w = World::assignment().covering(lo, hi);
    if let Some(sun) = &mut w.sun {
        sun.position = E1_SUN;
        sun.target = Vec3::new(0.0, 0.0, 0.0);
        if let Some(sh) = &mut sun.shadow {
            let reach = (hi - lo).length();
            sh.half_extent = reach * 0.6;
            sh.far = 15.0 + 2.0 * reach;
        }
    }
    w
}

/// How a scene shows its tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// The skeleton as white lines.
    Skeleton,
    /// End points before (red) and after (green) simplification over the simplified skeleton (grey).
    Simplification,
    /// Hermite sections: centre lines, rings and frame ticks.
    Segments,
    /// The lit meshes of [`SceneSpec::mesh`]: rough cylinders and square
    /// leaves, or continuous Hermite bark and triangle leaves (or leaf
    /// cards), textured when [`SceneSpec::textures`] says so.
    Mesh,
}

/// One of the scenes: the assignment's eight, then Sylva's own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SceneId {
    /// Skeleton, deterministic.
    A1,
    /// Ten stochastic skeletons.
    A2,
    /// Simplification.
    B1,
    /// Rough model in the world.
    B2,
    /// Hermite sections.
    C1,
    /// Hermite model in the world.
    C2,
    /// Skeleton in the wind.
    D1,
    /// Hermite model in the wind.
    D2,
    /// A textured species-like tree (bark maps, leaf cards) in the wind:
    /// Sylva's own, not the assignment's (no reference picture).
    E1,
}

/// Why a scene name was not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown scene `{0}`: expected one of a1, a2, b1, b2, c1, c2, d1, d2, e1")]
pub struct UnknownScene(pub String);

impl SceneId {
    /// All scenes, in order.
    pub const ALL: [SceneId; 9] = [
        SceneId::A1,
        SceneId::A2,
        SceneId::B1,
        SceneId::B2,
        SceneId::C1,
        SceneId::C2,
        SceneId::D1,
        SceneId::D2,
        SceneId::E1,
    ];
    /// The assignment's eight scenes, each with a reference picture
    /// (`../shared/reference`).
    pub const ASSIGNMENT: [SceneId; 8] = [
        SceneId::A1,
        SceneId::A2,
        SceneId::B1,
        SceneId::B2,
        SceneId::C1,
        SceneId::C2,
        SceneId::D1,
        SceneId::D2,
    ];
    /// Whether it is one of the assignment's scenes (with a reference picture).
    pub fn is_assignment(self) -> bool {
        self != SceneId::E1
    }
    /// Its lower-case name (`a1` ... `e1`).
    pub fn name(self) -> &'static str {
        match self {
            SceneId::A1 => "a1",
            SceneId::A2 => "a2",
            SceneId::B1 => "b1",
            SceneId::B2 => "b2",
            SceneId::C1 => "c1",
            SceneId::C2 => "c2",
            SceneId::D1 => "d1",
            SceneId::D2 => "d2",
            SceneId::E1 => "e1",
        }
    }
    /// Parses `a1` ... `e1` (any case).
    pub fn parse(s: &str) -> Result<SceneId, UnknownScene> {
        SceneId::ALL
            .into_iter()
            .find(|id| id.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| UnknownScene(s.to_string()))
    }
    /// The scene's full description.
    pub fn spec(self) -> SceneSpec {
        SceneSpec::of(self)
    }
}

/// A scene: what to grow, how to dress it, and how to look at it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    /// Which scene.
    pub id: SceneId,
    /// Short title (`skeleton`, `random`, ...).
    pub title: &'static str,
    /// Built-in preset name of the grammar.
    pub preset: &'static str,
    /// How the trees grow: iterations, mode, simplification, limits. The
    /// seed is the scene's (tree `i` of a scene grown with seed `s` uses
    /// [`SceneSpec::tree_seed`]).
    pub grow: GrowOptions,
    /// How the trees are shown.
    pub view: View,
    /// The meshes of the [`View::Mesh`] view (model, divisions, leaves, vertex
    /// limit), and the divisions of [`View::Segments`]; the leaves' seed is
    /// the scene's.
    pub mesh: MeshOptions,
    /// Where each tree stands (A2 has ten).
    pub tree_offsets: Vec<Vec3>,
    /// The camera.
    pub camera: Camera,
    /// Sky, ground, lights.
    pub world: World,
    /// Bark and leaves.
    pub materials: Materials,
    /// The textures of the mesh view, made by [`crate::texture`] from
    /// these options (their seed replaced by the scene's); `None`: flat
    /// colours ([`SceneSpec::materials`]), as in the assignment's scenes.
    pub textures: Option<TextureOptions>,
    /// Moved by the wind.
    pub animated: bool,
    /// The wind when animated: the assignment's model for D1 and D2, the
    /// physical one for the other layouts (a source drawn on one of them).
    pub sim: SimParams,
}

impl SceneSpec {
    /// The description of scene `id` (the assignment's: the table of
    /// ../shared/reference/README.md).
    pub fn of(id: SceneId) -> SceneSpec {
        let cam = |y: f32, z: f32| Camera::looking(Vec3::new(0.0, y, z), Vec3::new(0.0, y, 0.0));
        let grow = |iterations, stochastic, simplify: bool| GrowOptions {
            iterations: Some(iterations),
            stochastic,
            simplify: simplify.then_some(DEFAULT_SIMPLIFY_THRESHOLD),
            ..GrowOptions::default()
        };
        let mesh = |model, leaves_density| MeshOptions {
            model,
            leaves_density,
            ..MeshOptions::default()
        };
        let base = SceneSpec {
            id,
            title: "",
            preset: "small-tree",
            grow: grow(8, false, false),
            view: View::Skeleton,
            mesh: mesh(mesh::Model::Hermite, 0),
            tree_offsets: vec![Vec3::ZERO],
            camera: cam(3.0, 6.0),
            world: World::void(),
            materials: Materials::default(),
            textures: None,
            animated: false,
            sim: SimParams::physical(),
        };
        match id {
            SceneId::A1 => SceneSpec {
                title: "skeleton",
                ..base
            },
            SceneId::A2 => SceneSpec {
                title: "random",
                grow: grow(5, true, false),
                tree_offsets: (0..10)
                    .map(|i| Vec3::new((i as f32 - 4.5) * 4.0, 0.0, 0.0))
                    .collect(),
                camera: cam(3.0, 20.0),
                ..base
            },
            SceneId::B1 => SceneSpec {
                title: "simplify",
                view: View::Simplification,
                ..base
            },
            SceneId::B2 => SceneSpec {
                title: "rough",
                grow: grow(8, true, false),
                view: View::Mesh,
                mesh: mesh(mesh::Model::Rough, 10),
                camera: cam(2.0, 8.0),
                world: World::assignment(),
                ..base
            },
            SceneId::C1 => SceneSpec {
                title: "segments",
                grow: grow(5, false, true),
                view: View::Segments,
                camera: cam(2.0, 3.0),
                ..base
            },
            SceneId::C2 => SceneSpec {
                title: "hermite",
                grow: grow(8, true, false),
                view: View::Mesh,
                mesh: mesh(mesh::Model::Hermite, 10),
                camera: cam(2.0, 8.0),
                world: World::assignment(),
                ..base
            },
            SceneId::D1 => SceneSpec {
                title: "skeleton animate",
                grow: grow(7, false, true),
                animated: true,
                sim: SimParams::tp3(),
                ..base
            },
            SceneId::D2 => SceneSpec {
                title: "hermite animate",
                grow: grow(7, true, true),
                view: View::Mesh,
                mesh: mesh(mesh::Model::Hermite, 4),
                camera: cam(2.0, 8.0),
                world: World::assignment(),
                animated: true,
                sim: SimParams::tp3(),
                ..base
            },
            SceneId::E1 => Self::e1(base),
        }
    }

    /// E1: the silver birch (9 iterations, its own) in Hermite bark with
    /// smooth bark maps and ovate leaf cards from a 2 x 2 atlas, in the
    /// assignment's world widened to its size, moved by the physical wind.
    fn e1(base: SceneSpec) -> SceneSpec {
        let [lo, hi] = E1_BOX.map(Vec3::from);
        let cards = CardOptions::default().with_atlas(2, 2).with_size(4.5, 0.6);
        SceneSpec {
            title: "textured birch in the wind",
            preset: "silver-birch",
            grow: GrowOptions {
                iterations: Some(9),
                ..GrowOptions::default()
            },
            view: View::Mesh,
            mesh: MeshOptions {
                leaves: LeafKind::Cards,
                cards,
                leaves_density: 16,
                leaves_cutoff: 0.5,
                ..MeshOptions::default()
            },
            camera: Camera::looking(Vec3::new(0.0, 2.4, 6.2), Vec3::new(0.0, 4.1, 0.0)),
            world: e1_world(lo, hi),
            materials: Materials::default(),
            textures: Some(
                TextureOptions::new()
                    .with_bark(BarkStyle::Smooth)
                    .with_leaf(LeafForm::Ovate)
                    .with_size(E1_TEXTURE_SIZE)
                    .with_leaf_size(E1_TEXTURE_SIZE),
            ),
            animated: true,
            sim: SimParams::physical(),
            ..base
        }
    }

    /// True when the scene shows lit meshes (rough or Hermite) rather than lines.
    pub fn has_mesh(&self) -> bool {
        self.view == View::Mesh
    }

    /// The seed of tree `index` of a scene grown with `seed` (A2's ten trees differ).
    pub fn tree_seed(seed: u64, index: usize) -> u64 {
        seed.wrapping_add(index as u64)
    }
}
