//! A scene on top of the pipeline: its trees grown by [`crate::Tree`] with
//! the scene's options, what to draw of them, and a tree in the wind.

use super::drawables::{
    segments_drawables, simplification_drawables, skeleton_lines, LineBatch, PointBatch,
    SceneContent,
};
use super::{Color, SceneSpec, View};
use crate::lsystem::Grammar;
use crate::pipeline::{Error, Event, Grown, Observer, Silent, Tree, DEFAULT_SIMPLIFY_THRESHOLD};
use crate::sim::{Pose, Sim, SimParams};
use crate::texture::{self, TextureError, TextureOptions, Textures};
use glam::Vec3;

/// One grown tree of a scene, and where it stands.
#[derive(Clone, Debug, PartialEq)]
pub struct GrownTree {
    /// Where it stands.
    pub offset: Vec3,
    /// The tree: its skeleton as the turtle read it, and the one the scene
    /// uses ([`Grown::skeleton`]: simplified when the scene says so).
    pub tree: Grown,
}

impl SceneSpec {
    /// Grows the scene's trees from its own preset.
    pub fn grow(&self, seed: u64) -> Result<Vec<GrownTree>, Error> {
        let tree = Tree::from_preset(self.preset)?;
        self.grow_grammar(tree.grammar(), seed, &mut Silent)
    }

    /// Grows the scene's trees from `grammar` (the scene's layout, options
    /// and seeds); `observer` sees each tree's stages and may cancel.
    pub fn grow_grammar(
        &self,
        grammar: &Grammar,
        seed: u64,
        observer: &mut dyn Observer,
    ) -> Result<Vec<GrownTree>, Error> {
        let base = Tree::from_grammar(grammar.clone())?;
        let count = self.tree_offsets.len();
        let mut trees = Vec::with_capacity(count);
        for (index, &offset) in self.tree_offsets.iter().enumerate() {
            let mut options = self.grow;
            options.seed = Self::tree_seed(seed, index);
            let tree = base.clone().with_options(options);
            let grown = if count > 1 {
                tree.grow_with(&mut |e: &Event| {
                    observer.event(&Event::Tree {
                        index,
                        count,
                        event: Box::new(e.clone()),
                    })
                })?
            } else {
                tree.grow_with(observer)?
            };
            trees.push(GrownTree {
                offset,
                tree: grown,
            });
        }
        Ok(trees)
    }

    /// What to draw for `trees` (grown by [`SceneSpec::grow`]) at rest.
    pub fn content(&self, trees: &[GrownTree], seed: u64) -> Result<SceneContent, Error> {
        self.content_with(trees, seed, &mut Silent)
    }

    /// [`SceneSpec::content`], reporting the meshing to `observer`.
    pub fn content_with(
        &self,
        trees: &[GrownTree],
        seed: u64,
        observer: &mut dyn Observer,
    ) -> Result<SceneContent, Error> {
        let mut c = SceneContent::default();
        match self.view {
            View::Skeleton => c.lines = skeleton_lines(trees, Color::WHITE),
            View::Simplification => {
                for t in trees {
                    let raw = &t.tree.raw;
                    let threshold = self.grow.simplify.unwrap_or(DEFAULT_SIMPLIFY_THRESHOLD);
                    let (l, p) = simplification_drawables(raw, &raw.simplified(threshold));
                    c.lines
                        .extend(l.into_iter().map(|b| moved_lines(b, t.offset)));
                    c.points
                        .extend(p.into_iter().map(|b| moved_points(b, t.offset)));
                }
            }
            View::Segments => {
                for t in trees {
                    let l = segments_drawables(
                        t.tree.skeleton(),
                        self.mesh.length_divisions,
                        self.mesh.radial_divisions,
                    );
                    c.lines
                        .extend(l.into_iter().map(|b| moved_lines(b, t.offset)));
                }
            }
            View::Mesh => {
                if let Some(t) = trees.first() {
                    let opts = crate::mesh::MeshOptions { seed, ..self.mesh };
                    c.mesh = Some(t.tree.mesh_with(&opts, observer)?);
                    if let Some(tex) = &self.textures {
                        c.textures = Some(textures(tex, seed)?);
                    }
                }
            }
        }
        Ok(c)
    }
}

/// The textures of `opts` with the scene's `seed`; an invalid size is an
/// option error naming it.
fn textures(opts: &TextureOptions, seed: u64) -> Result<Textures, Error> {
    let opts = opts.clone().with_seed(seed);
    texture::try_generate(&opts).map_err(|e| match e {
        TextureError::InvalidSize { option, size } => Error::InvalidOption {
            option: if option == "size" {
                "textures.size"
            } else {
                "textures.leaf_size"
            },
            value: size.to_string(),
            reason: format!(
                "a texture side must be a power of two from {} to {}",
                texture::MIN_SIZE,
                texture::MAX_SIZE
            ),
        },
        other => Error::InvalidOption {
            option: "textures",
            value: format!("{opts:?}"),
            reason: other.to_string(),
        },
    })
}

fn moved_lines(mut b: LineBatch, offset: Vec3) -> LineBatch {
    if offset != Vec3::ZERO {
        for s in &mut b.segments {
            s[0] += offset;
            s[1] += offset;
        }
    }
    b
}

fn moved_points(mut b: PointBatch, offset: Vec3) -> PointBatch {
    if offset != Vec3::ZERO {
        b.points.iter_mut().for_each(|q| *q += offset);
    }
    b
}

/// A scene's tree in the wind: the simulation and its current pose.
#[derive(Clone, Debug)]
pub struct Animated {
    sim: Sim,
    pose: Pose,
    offset: Vec3,
    grammar: String,
}

impl Animated {
    /// The tree at rest, moved by wind and gravity (`params`); the physical
    /// model's wind meets the tree where it stands (its offset).
    pub fn new(tree: &GrownTree, params: &SimParams) -> Result<Animated, Error> {
        let mut params = *params;
        params.placement = tree.offset.as_dvec3().to_array();
        let sim = tree.tree.simulate(&params)?;
        let pose = Pose::rest(tree.tree.skeleton().len());
        Ok(Animated {
            sim,
            pose,
            offset: tree.offset,
            grammar: tree.tree.name().to_string(),
        })
    }
    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }
    /// Steps until simulated time reaches `t` seconds (never backwards);
    /// returns the steps taken, or why the simulation stopped.
    pub fn advance_to(&mut self, t: f64) -> Result<u64, Error> {
        let dt = self.sim.params().dt;
        let target = (t / dt).round().max(0.0) as u64;
        let n = target.saturating_sub(self.sim.step_count());
        self.sim.steps(n).map_err(|source| Error::Sim {
            grammar: self.grammar.clone(),
            source,
        })?;
        Ok(n)
    }
    /// The current pose (per node, from rest).
    pub fn pose(&mut self) -> &Pose {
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
    pub fn sim(&self) -> &Sim {
        &self.sim
    }
}
