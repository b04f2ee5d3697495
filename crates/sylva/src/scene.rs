//! The assignment's eight scenes as plain data, and what a renderer draws.
//!
//! This module sits at the end of the data flow: a [`SceneSpec`] names the
//! grammar and the stages (iterations, mode, simplification, model, divisions,
//! leaves) and describes the picture (camera, lights, materials). It also holds
//! the renderer-neutral drawables of the debug scenes ([`LineBatch`],
//! [`PointBatch`]). No GPU code: `sylva-render` draws these, and the CLI and the
//! viewer compose them.
//!
//! Colours are three.js hex colours, display-encoded (sRGB) as the
//! assignment's renderer used them: its lighting ran on these values directly
//! (no colour management), so a renderer that wants to match the reference
//! images shades with them as given and writes the result as display colour.

use crate::skeleton::Skeleton;
use glam::{Mat4, Vec3};

/// The simplification threshold (radians) the scenes use.
pub const SIMPLIFY_THRESHOLD: f32 = 1e-4;

/// A display-encoded (sRGB) colour, channels in 0..=1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Color {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
}

impl Color {
    /// The colour of a `0xRRGGBB` literal.
    pub const fn hex(rgb: u32) -> Color {
        Color {
            r: ((rgb >> 16) & 0xff) as f32 / 255.0,
            g: ((rgb >> 8) & 0xff) as f32 / 255.0,
            b: (rgb & 0xff) as f32 / 255.0,
        }
    }
    /// Black.
    pub const BLACK: Color = Color::hex(0x000000);
    /// White.
    pub const WHITE: Color = Color::hex(0xffffff);
    /// The channels as an array.
    pub fn to_array(self) -> [f32; 3] {
        [self.r, self.g, self.b]
    }
    /// The colour as 8-bit channels (rounded).
    pub fn to_rgb8(self) -> [u8; 3] {
        self.to_array()
            .map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
    }
}

/// A perspective camera with three.js's conventions: vertical field of view in
/// degrees, looking from `eye` at `target` with `up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: Vec3,
    /// The point it looks at.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_degrees: f32,
    /// Near plane distance.
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
}

impl Camera {
    /// The assignment's camera (fov 75, near 0.1, far 1000) at `eye` looking at `target`.
    pub fn looking(eye: Vec3, target: Vec3) -> Camera {
        Camera {
            eye,
            target,
            up: Vec3::Y,
            fov_y_degrees: 75.0,
            near: 0.1,
            far: 1000.0,
        }
    }
    /// The assignment's camera looking along -Z at the box `lo..hi`, far
    /// enough that the box's bounding sphere fits the view at `aspect`.
    pub fn framing(lo: Vec3, hi: Vec3, aspect: f32) -> Camera {
        let centre = (lo + hi) * 0.5;
        let r = ((hi - lo).length() * 0.5).max(1e-3);
        let half_v = 37.5f32.to_radians();
        let half_h = (half_v.tan() * aspect.max(1e-3)).atan();
        let d = r / half_v.min(half_h).sin();
        Camera::looking(centre + Vec3::new(0.0, 0.0, d), centre)
    }
    /// World to view transform.
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye, self.target, self.up)
    }
    /// View to clip transform for `aspect` = width / height, depth 0..1 (wgpu, Vulkan, D3D).
    pub fn projection(&self, aspect: f32) -> Mat4 {
        Mat4::perspective_rh(self.fov_y_degrees.to_radians(), aspect, self.near, self.far)
    }
    /// World to clip transform.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }
}

/// The sun: a directional light shining from `position` towards `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Where the light sits (with `target`, gives its direction and its shadow camera).
    pub position: Vec3,
    /// Where it points.
    pub target: Vec3,
    /// Colour.
    pub color: Color,
    /// Intensity.
    pub intensity: f32,
    /// Its shadow map, if it casts shadows.
    pub shadow: Option<ShadowMap>,
}

/// A directional light's shadow: an orthographic camera at the light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowMap {
    /// The camera spans -half_extent..half_extent on both axes.
    pub half_extent: f32,
    /// Near plane distance from the light.
    pub near: f32,
    /// Far plane distance from the light.
    pub far: f32,
    /// Width and height of the map, texels.
    pub size: u32,
}

/// A hemisphere light: `sky` from above, `ground` from below, blended by the normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HemisphereLight {
    /// Colour from straight up.
    pub sky: Color,
    /// Colour from straight down.
    pub ground: Color,
    /// Intensity.
    pub intensity: f32,
}

/// The ground: a square at y = 0 that receives shadows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Its Lambert colour.
    pub color: Color,
    /// Side length.
    pub size: f32,
}

/// Everything around the tree: sky, ground and lights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    /// Clear colour.
    pub sky: Color,
    /// The ground plane, if any.
    pub ground: Option<Ground>,
    /// Ambient light colour (intensity 1).
    pub ambient: Color,
    /// Hemisphere light, if any.
    pub hemisphere: Option<HemisphereLight>,
    /// Directional light, if any.
    pub sun: Option<DirectionalLight>,
}

impl World {
    /// A black void with no light: the debug scenes (lines and points are unlit).
    pub fn void() -> World {
        World {
            sky: Color::BLACK,
            ground: None,
            ambient: Color::BLACK,
            hemisphere: None,
            sun: None,
        }
    }
    /// This world with its sun and shadow camera widened to cover the box
    /// `lo..hi` (trees larger than the assignment's): the sun stays at least
    /// 5 above the top, the shadow camera spans at least the box's reach.
    pub fn covering(mut self, lo: Vec3, hi: Vec3) -> World {
        if let Some(sun) = &mut self.sun {
            let reach = lo.abs().max(hi.abs());
            sun.position.y = sun.position.y.max(hi.y + 5.0);
            if let Some(sh) = &mut sun.shadow {
                sh.half_extent = sh.half_extent.max(reach.x.max(reach.z) * 1.1);
            }
        }
        self
    }
    /// The assignment's "world": sky 0x87CEEB, ground 2000 x 2000 Lambert 0x567D46,
    /// directional light 1 from (0,10,0) with a 2048^2 shadow map over -5..5,
    /// ambient 0x404040, hemisphere 0xFFFFBB / 0x080820 at 0.5.
    pub fn assignment() -> World {
        World {
            sky: Color::hex(0x87ceeb),
            ground: Some(Ground {
                color: Color::hex(0x567d46),
                size: 2000.0,
            }),
            ambient: Color::hex(0x404040),
            hemisphere: Some(HemisphereLight {
                sky: Color::hex(0xffffbb),
                ground: Color::hex(0x080820),
                intensity: 0.5,
            }),
            sun: Some(DirectionalLight {
                position: Vec3::new(0.0, 10.0, 0.0),
                target: Vec3::ZERO,
                color: Color::WHITE,
                intensity: 1.0,
                shadow: Some(ShadowMap {
                    half_extent: 5.0,
                    near: 0.5,
                    far: 1000.0,
                    size: 2048,
                }),
            }),
        }
    }
}

/// Surface materials of a tree mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Materials {
    /// Bark: Lambert (diffuse only), single-sided.
    pub bark: Color,
    /// Leaves: Phong, double-sided.
    pub leaves: Color,
    /// Leaves' specular colour (three.js's Phong default 0x111111).
    pub leaves_specular: Color,
    /// Leaves' shininess (three.js's Phong default 30).
    pub leaves_shininess: f32,
    /// Whether the bark receives shadows (the references: yes, it is dark under the canopy).
    pub bark_receives_shadows: bool,
    /// Whether the leaves receive shadows (the references: no, their lit share matches unshadowed leaves).
    pub leaves_receive_shadows: bool,
}

impl Default for Materials {
    fn default() -> Self {
        Materials {
            bark: Color::hex(0x8b5a2b),
            leaves: Color::hex(0x3a5f0b),
            leaves_specular: Color::hex(0x111111),
            leaves_shininess: 30.0,
            bark_receives_shadows: true,
            leaves_receive_shadows: false,
        }
    }
}

/// How a scene shows its tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// The skeleton as white lines.
    Skeleton,
    /// End points before (red) and after (green) simplification over the simplified skeleton (grey).
    Simplification,
    /// Rough cylinders and square leaves, lit.
    Rough,
    /// Hermite sections: centre lines, rings and frame ticks.
    Segments,
    /// Continuous generalized cylinders and triangle leaves, lit.
    Hermite,
}

/// Leaves options of the mesh models.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leaves {
    /// Leaves grow on branches with `a0 < alpha * cutoff`.
    pub cutoff: f32,
    /// Leaves per branch.
    pub density: u32,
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
    /// Rewriting iterations.
    pub iterations: u32,
    /// Stochastic rewriting (seeded) rather than deterministic.
    pub stochastic: bool,
    /// Simplify the skeleton (threshold [`SIMPLIFY_THRESHOLD`]).
    pub simplify: bool,
    /// How the tree is shown.
    pub model: Model,
    /// Hermite samples per branch.
    pub length_divisions: u32,
    /// Points per ring / cylinder sides.
    pub radial_divisions: u32,
    /// Leaves, for the mesh models.
    pub leaves: Option<Leaves>,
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
    /// Limit on the mesh's vertices, checked before it is built.
    pub max_vertices: u64,
}

impl SceneSpec {
    /// The description of scene `id` (the table of ../shared/reference/README.md).
    pub fn of(id: SceneId) -> SceneSpec {
        let cam = |y: f32, z: f32| Camera::looking(Vec3::new(0.0, y, z), Vec3::new(0.0, y, 0.0));
        let base = SceneSpec {
            id,
            title: "",
            preset: "small-tree",
            iterations: 8,
            stochastic: false,
            simplify: false,
            model: Model::Skeleton,
            length_divisions: 4,
            radial_divisions: 5,
            leaves: None,
            tree_offsets: vec![Vec3::ZERO],
            camera: cam(3.0, 6.0),
            world: World::void(),
            materials: Materials::default(),
            animated: false,
            max_vertices: crate::mesh::options::DEFAULT_MAX_VERTICES,
        };
        let leaves = |density| {
            Some(Leaves {
                cutoff: 0.1,
                density,
            })
        };
        match id {
            SceneId::A1 => SceneSpec {
                title: "skeleton",
                ..base
            },
            SceneId::A2 => SceneSpec {
                title: "random",
                iterations: 5,
                stochastic: true,
                tree_offsets: (0..10)
                    .map(|i| Vec3::new((i as f32 - 4.5) * 4.0, 0.0, 0.0))
                    .collect(),
                camera: cam(3.0, 20.0),
                ..base
            },
            SceneId::B1 => SceneSpec {
                title: "simplify",
                model: Model::Simplification,
                ..base
            },
            SceneId::B2 => SceneSpec {
                title: "rough",
                stochastic: true,
                model: Model::Rough,
                leaves: leaves(10),
                camera: cam(2.0, 8.0),
                world: World::assignment(),
                ..base
            },
            SceneId::C1 => SceneSpec {
                title: "segments",
                iterations: 5,
                simplify: true,
                model: Model::Segments,
                camera: cam(2.0, 3.0),
                ..base
            },
            SceneId::C2 => SceneSpec {
                title: "hermite",
                stochastic: true,
                model: Model::Hermite,
                leaves: leaves(10),
                camera: cam(2.0, 8.0),
                world: World::assignment(),
                ..base
            },
            SceneId::D1 => SceneSpec {
                title: "skeleton animate",
                iterations: 7,
                simplify: true,
                animated: true,
                ..base
            },
            SceneId::D2 => SceneSpec {
                title: "hermite animate",
                iterations: 7,
                stochastic: true,
                simplify: true,
                model: Model::Hermite,
                leaves: leaves(4),
                camera: cam(2.0, 8.0),
                world: World::assignment(),
                animated: true,
                ..base
            },
        }
    }

    /// True when the scene shows lit meshes (rough or Hermite) rather than lines.
    pub fn has_mesh(&self) -> bool {
        matches!(self.model, Model::Rough | Model::Hermite)
    }
}

/// Line segments of one colour (unlit, one pixel wide).
#[derive(Clone, Debug, PartialEq)]
pub struct LineBatch {
    /// Segment end points.
    pub segments: Vec<[Vec3; 2]>,
    /// Their colour.
    pub color: Color,
}

/// Points of one colour and size, drawn as screen-aligned squares whose side
/// is `size` world units at their depth (three.js's `sizeAttenuation`).
#[derive(Clone, Debug, PartialEq)]
pub struct PointBatch {
    /// Point centres.
    pub points: Vec<Vec3>,
    /// Their colour.
    pub color: Color,
    /// Side length, world units.
    pub size: f32,
}

/// The skeleton's branches as segments `p0 -> p1`, moved by `offset`.
pub fn skeleton_segments(sk: &Skeleton, offset: Vec3) -> Vec<[Vec3; 2]> {
    sk.nodes
        .iter()
        .map(|n| [n.p0 + offset, n.p1 + offset])
        .collect()
}

/// The skeleton's node end points: every root's `p0` and every node's `p1`.
pub fn end_points(sk: &Skeleton) -> Vec<Vec3> {
    let roots = sk.nodes.iter().filter(|n| n.parent.is_none()).map(|n| n.p0);
    roots.chain(sk.nodes.iter().map(|n| n.p1)).collect()
}

/// The B1 picture: the simplified skeleton in grey 0x6A6A6A under the end
/// points before (red, size 0.04) and after (green, 0.05) simplification.
pub fn simplification_drawables(
    before: &Skeleton,
    after: &Skeleton,
) -> (Vec<LineBatch>, Vec<PointBatch>) {
    let lines = vec![LineBatch {
        segments: skeleton_segments(after, Vec3::ZERO),
        color: Color::hex(0x6a6a6a),
    }];
    let points = vec![
        PointBatch {
            points: end_points(before),
            color: Color::hex(0xff0000),
            size: 0.04,
        },
        PointBatch {
            points: end_points(after),
            color: Color::hex(0x00ff00),
            size: 0.05,
        },
    ];
    (lines, points)
}

/// Why a scene could not be grown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The scene names a preset that does not exist.
    #[error("scene {scene}: no built-in preset `{preset}`")]
    UnknownPreset {
        /// The scene.
        scene: &'static str,
        /// The preset it names.
        preset: &'static str,
    },
    /// Rewriting failed (growth limit).
    #[error("scene {scene}: {error}")]
    Rewrite {
        /// The scene.
        scene: &'static str,
        /// Why.
        error: crate::lsystem::RewriteError,
    },
    /// The turtle failed.
    #[error("scene {scene}: {error}")]
    Turtle {
        /// The scene.
        scene: &'static str,
        /// Why.
        error: crate::turtle::TurtleError,
    },
    /// The mesh could not be built.
    #[error("scene {scene}: {error}")]
    Mesh {
        /// The scene.
        scene: &'static str,
        /// Why.
        error: crate::mesh::MeshError,
    },
    /// The simulation could not be set up.
    #[error("scene {scene}: {error}")]
    Sim {
        /// The scene.
        scene: &'static str,
        /// Why.
        error: crate::sim::SimError,
    },
}

/// One grown tree of a scene: its skeleton as the turtle made it, and the one
/// the scene uses (simplified when the scene says so).
#[derive(Clone, Debug, PartialEq)]
pub struct GrownTree {
    /// Where it stands.
    pub offset: Vec3,
    /// The turtle's skeleton.
    pub raw: Skeleton,
    /// The skeleton the scene shows (simplified or equal to `raw`).
    pub skeleton: Skeleton,
    /// The grammar's segment length (sizes the leaves).
    pub alpha: f32,
}

/// What a renderer draws for a scene at rest: unlit lines and points, and the
/// lit tree mesh (bark and leaves) of the mesh models, skinned by the nodes
/// of the first tree's skeleton.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneContent {
    /// Line batches.
    pub lines: Vec<LineBatch>,
    /// Point batches.
    pub points: Vec<PointBatch>,
    /// The tree mesh, for the rough and Hermite models.
    pub mesh: Option<crate::mesh::TreeMesh>,
}

impl SceneSpec {
    /// The seed of tree `index` of a scene grown with `seed` (A2's ten trees differ).
    pub fn tree_seed(seed: u64, index: usize) -> u64 {
        seed.wrapping_add(index as u64)
    }

    /// Grows the scene's trees: its grammar, iterations, mode (seeded) and simplification.
    pub fn grow(&self, seed: u64) -> Result<Vec<GrownTree>, SceneError> {
        let scene = self.id.name();
        let g = crate::preset::get(self.preset).ok_or(SceneError::UnknownPreset {
            scene,
            preset: self.preset,
        })?;
        let params = crate::turtle::TurtleParams::of(&g);
        let mut trees = Vec::with_capacity(self.tree_offsets.len());
        for (i, &offset) in self.tree_offsets.iter().enumerate() {
            let mode = if self.stochastic {
                crate::lsystem::Mode::Stochastic {
                    seed: Self::tree_seed(seed, i),
                }
            } else {
                crate::lsystem::Mode::Deterministic
            };
            let d = crate::lsystem::derive(
                &g,
                &crate::lsystem::RewriteOptions::new(self.iterations, mode),
            )
            .map_err(|error| SceneError::Rewrite { scene, error })?;
            let raw = crate::turtle::interpret(&d.symbols, &params)
                .map_err(|error| SceneError::Turtle { scene, error })?;
            let skeleton = if self.simplify {
                raw.simplified(SIMPLIFY_THRESHOLD)
            } else {
                raw.clone()
            };
            trees.push(GrownTree {
                offset,
                raw,
                skeleton,
                alpha: g.alpha as f32,
            });
        }
        Ok(trees)
    }

    /// The mesh options of the scene's model (leaves seeded by `seed`).
    pub fn mesh_options(&self, seed: u64) -> crate::mesh::MeshOptions {
        let leaves = self.leaves.unwrap_or(Leaves {
            cutoff: 0.0,
            density: 0,
        });
        crate::mesh::MeshOptions {
            model: if self.model == Model::Rough {
                crate::mesh::Model::Rough
            } else {
                crate::mesh::Model::Hermite
            },
            length_divisions: self.length_divisions,
            radial_divisions: self.radial_divisions,
            leaves_cutoff: leaves.cutoff,
            leaves_density: leaves.density,
            seed,
            max_vertices: self.max_vertices,
        }
    }

    /// What to draw for `trees` (grown by [`SceneSpec::grow`]) at rest.
    pub fn content(&self, trees: &[GrownTree], seed: u64) -> Result<SceneContent, SceneError> {
        let mut c = SceneContent::default();
        match self.model {
            Model::Skeleton => c.lines = skeleton_lines(trees, Color::WHITE),
            Model::Simplification => {
                for t in trees {
                    let (l, p) =
                        simplification_drawables(&t.raw, &t.raw.simplified(SIMPLIFY_THRESHOLD));
                    c.lines.extend(l);
                    c.points.extend(p);
                }
            }
            Model::Segments => {
                for t in trees {
                    c.lines.extend(segments_drawables(
                        &t.skeleton,
                        self.length_divisions,
                        self.radial_divisions,
                    ));
                }
            }
            Model::Rough | Model::Hermite => {
                if let Some(t) = trees.first() {
                    let mesh = crate::mesh::build(&t.skeleton, t.alpha, &self.mesh_options(seed))
                        .map_err(|error| SceneError::Mesh {
                        scene: self.id.name(),
                        error,
                    })?;
                    c.mesh = Some(mesh);
                }
            }
        }
        Ok(c)
    }
}

/// White (or `color`) lines of every tree's skeleton at its offset.
pub fn skeleton_lines(trees: &[GrownTree], color: Color) -> Vec<LineBatch> {
    trees
        .iter()
        .map(|t| LineBatch {
            segments: skeleton_segments(&t.skeleton, t.offset),
            color,
        })
        .collect()
}

/// The C1 picture: the Hermite centre lines in red, the rings in white and
/// each ring's frame orientation (centre -> first ring point) in green.
pub fn segments_drawables(
    sk: &Skeleton,
    length_divisions: u32,
    radial_divisions: u32,
) -> Vec<LineBatch> {
    let (mut centre, mut rings, mut frames) = (Vec::new(), Vec::new(), Vec::new());
    for b in crate::mesh::hermite::sections(sk, length_divisions, radial_divisions) {
        for w in b.sections.windows(2) {
            centre.push([w[0].centre, w[1].centre]);
        }
        for s in &b.sections {
            let n = s.ring.len();
            for k in 0..n {
                rings.push([s.ring[k], s.ring[(k + 1) % n]]);
            }
            if let Some(&first) = s.ring.first() {
                frames.push([s.centre, first]);
            }
        }
    }
    vec![
        LineBatch {
            segments: rings,
            color: Color::WHITE,
        },
        LineBatch {
            segments: frames,
            color: Color::hex(0x00ff00),
        },
        LineBatch {
            segments: centre,
            color: Color::hex(0xff0000),
        },
    ]
}

/// A scene's tree in the wind: the simulation and its current pose.
#[derive(Clone, Debug)]
pub struct Animated {
    sim: crate::sim::Sim,
    pose: crate::sim::Pose,
    offset: Vec3,
}

impl Animated {
    /// The tree at rest, moved by the assignment's wind and gravity (`params`).
    pub fn new(
        tree: &GrownTree,
        params: crate::sim::SimParams,
        scene: SceneId,
    ) -> Result<Animated, SceneError> {
        let sim =
            crate::sim::Sim::new(&tree.skeleton, params).map_err(|error| SceneError::Sim {
                scene: scene.name(),
                error,
            })?;
        let pose = crate::sim::Pose::rest(tree.skeleton.len());
        Ok(Animated {
            sim,
            pose,
            offset: tree.offset,
        })
    }
    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }
    /// Steps until simulated time reaches `t` seconds (never backwards); returns the steps taken.
    pub fn advance_to(&mut self, t: f64) -> u64 {
        let dt = self.sim.params().dt;
        let target = (t / dt).round().max(0.0) as u64;
        let n = target.saturating_sub(self.sim.step_count());
        self.sim.steps(n);
        n
    }
    /// The current pose (per node, from rest).
    pub fn pose(&mut self) -> &crate::sim::Pose {
        self.sim.write_pose(&mut self.pose);
        &self.pose
    }
    /// The current skeleton as segments, at the tree's offset.
    pub fn segments(&self) -> Vec<[Vec3; 2]> {
        self.sim
            .positions()
            .into_iter()
            .map(|(a, b)| [a.as_vec3() + self.offset, b.as_vec3() + self.offset])
            .collect()
    }
    /// The simulation.
    pub fn sim(&self) -> &crate::sim::Sim {
        &self.sim
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_is_an_error() {
        for id in SceneId::ALL {
            assert_eq!(SceneId::parse(id.name()), Ok(id));
            assert_eq!(SceneId::parse(&id.name().to_uppercase()), Ok(id));
            assert_eq!(id.spec().id, id);
        }
        assert!(SceneId::parse("e1").is_err());
    }

    #[test]
    fn table_values() {
        let a2 = SceneId::A2.spec();
        assert_eq!(a2.tree_offsets.len(), 10);
        assert_eq!(a2.tree_offsets[0].x, -18.0);
        assert_eq!(a2.tree_offsets[9].x, 18.0);
        let d2 = SceneId::D2.spec();
        assert_eq!((d2.iterations, d2.stochastic, d2.simplify), (7, true, true));
        assert_eq!(d2.leaves.unwrap().density, 4);
        assert!(d2.animated && d2.has_mesh());
        let c1 = SceneId::C1.spec();
        assert_eq!(c1.camera.eye, Vec3::new(0.0, 2.0, 3.0));
        assert_eq!(Color::hex(0x87ceeb).to_rgb8(), [0x87, 0xce, 0xeb]);
    }

    #[test]
    fn projection_matches_three_js() {
        // A point on the view axis projects to the centre; the top of the
        // frustum at distance d sits at d * tan(fov/2) and maps to y = 1.
        let c = Camera::looking(Vec3::new(0.0, 3.0, 6.0), Vec3::new(0.0, 3.0, 0.0));
        let m = c.view_projection(16.0 / 9.0);
        let centre = m.project_point3(Vec3::new(0.0, 3.0, 0.0));
        assert!(centre.x.abs() < 1e-6 && centre.y.abs() < 1e-6);
        let top = 3.0 + 6.0 * (37.5f32).to_radians().tan();
        let p = m.project_point3(Vec3::new(0.0, top, 0.0));
        assert!((p.y - 1.0).abs() < 1e-5, "{p}");
        assert!(p.z > 0.0 && p.z < 1.0);
    }

    #[test]
    fn a1_grows_the_deterministic_small_tree() {
        let t = SceneId::A1.spec().grow(0).unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].skeleton.len(), 2560);
        let b1 = SceneId::B1.spec().grow(0).unwrap();
        assert_eq!(b1[0].skeleton.len(), 2560);
        let d1 = SceneId::D1.spec().grow(0).unwrap();
        assert!(d1[0].skeleton.len() < d1[0].raw.len());
        let c1 = SceneId::C1.spec();
        let c1c = c1.content(&c1.grow(0).unwrap(), 0).unwrap();
        assert_eq!(c1c.lines.len(), 3);
        assert!(c1c.mesh.is_none() && c1c.lines.iter().all(|l| !l.segments.is_empty()));
        let b2 = SceneId::B2.spec();
        let b2c = b2.content(&b2.grow(1).unwrap(), 1).unwrap();
        let m = b2c.mesh.unwrap();
        assert!(m.bark.triangle_count() > 0 && m.leaves.triangle_count() > 0);
        let d1 = SceneId::D1.spec();
        let tree = &d1.grow(0).unwrap()[0];
        let mut anim = Animated::new(tree, Default::default(), d1.id).unwrap();
        assert_eq!(anim.advance_to(0.5), 50);
        assert_eq!(anim.advance_to(0.2), 0, "never backwards");
        assert_eq!(anim.pose().len(), tree.skeleton.len());
        assert_ne!(
            anim.segments(),
            skeleton_segments(&tree.skeleton, tree.offset)
        );
        let a2 = SceneId::A2.spec().grow(3).unwrap();
        assert_eq!(a2.len(), 10);
        assert_ne!(a2[0].raw, a2[1].raw, "A2's trees differ");
        assert_eq!(a2, SceneId::A2.spec().grow(3).unwrap(), "seeded");
    }

    #[test]
    fn framing_fits_the_box_and_covering_widens_the_shadow() {
        let (lo, hi) = (Vec3::new(-3.0, 0.0, -1.0), Vec3::new(3.0, 8.0, 1.0));
        let c = Camera::framing(lo, hi, 16.0 / 9.0);
        let m = c.view_projection(16.0 / 9.0);
        for x in [lo.x, hi.x] {
            for y in [lo.y, hi.y] {
                for z in [lo.z, hi.z] {
                    let p = m.project_point3(Vec3::new(x, y, z));
                    assert!(
                        p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && p.z > 0.0 && p.z < 1.0,
                        "{p}"
                    );
                }
            }
        }
        let w = World::assignment().covering(Vec3::new(-9.0, 0.0, -2.0), Vec3::new(4.0, 12.0, 2.0));
        let sun = w.sun.unwrap();
        assert!(sun.position.y >= 17.0);
        assert!(sun.shadow.unwrap().half_extent >= 9.9);
        // The assignment's own trees keep the assignment's light.
        let small = World::assignment().covering(Vec3::splat(-2.0), Vec3::splat(3.0));
        assert_eq!(small, World::assignment());
    }

    #[test]
    fn end_points_include_the_root_start() {
        let mut s = Skeleton::default();
        let a = s.push(None, Vec3::ZERO, Vec3::Y, 1.0, 0.5);
        s.push(Some(a), Vec3::Y, 2.0 * Vec3::Y, 0.5, 0.25);
        assert_eq!(end_points(&s), vec![Vec3::ZERO, Vec3::Y, 2.0 * Vec3::Y]);
    }
}
