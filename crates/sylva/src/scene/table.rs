//! The assignment's eight scenes as data: which grammar, how to grow and
//! dress it (pipeline options), and how to look at it.

use super::{Camera, Materials, World};
use crate::mesh::{self, MeshOptions};
use crate::pipeline::{GrowOptions, DEFAULT_SIMPLIFY_THRESHOLD};
use crate::sim::SimParams;
use glam::Vec3;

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
    /// leaves, or continuous Hermite bark and triangle leaves.
    Mesh,
}

/// One of the assignment's eight scenes.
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
}

/// Why a scene name was not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown scene `{0}`: expected one of a1, a2, b1, b2, c1, c2, d1, d2")]
pub struct UnknownScene(pub String);

impl SceneId {
    /// All scenes, in order.
    pub const ALL: [SceneId; 8] = [
        SceneId::A1,
        SceneId::A2,
        SceneId::B1,
        SceneId::B2,
        SceneId::C1,
        SceneId::C2,
        SceneId::D1,
        SceneId::D2,
    ];
    /// Its lower-case name (`a1` ... `d2`).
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
        }
    }
    /// Parses `a1` ... `d2` (any case).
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
    /// Moved by the wind.
    pub animated: bool,
    /// The wind when animated: the assignment's model for D1 and D2, the
    /// physical one for the other layouts (a source drawn on one of them).
    pub sim: SimParams,
}

impl SceneSpec {
    /// The description of scene `id` (the table of ../shared/reference/README.md).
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
