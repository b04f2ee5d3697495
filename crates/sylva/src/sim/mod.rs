//! Wind and gravity: the skeleton moves; meshes follow through a [`Pose`].
//!
//! [`model`] holds the simulation ([`Sim`], [`SimParams`], [`FixedStep`] for
//! real time), served by private modules: `layout` orders the nodes and
//! plans which ranges step on which thread, `kernel` steps them, and `lanes`
//! is the arithmetic the kernel runs on one, two (SSE2) or four (AVX) nodes
//! at once.
//! [`deform`](mod@deform) applies a pose to a mesh by linear blend skinning.
//!
//! ```
//! use sylva::{lsystem, mesh, preset, sim, turtle};
//! let g = preset::get("small-tree").unwrap();
//! let d = lsystem::derive(&g, &lsystem::RewriteOptions::new(5, lsystem::Mode::Deterministic)).unwrap();
//! let sk = turtle::interpret(&d.symbols, &turtle::TurtleParams::of(&g)).unwrap().simplified(1e-4);
//! let tree = mesh::build(&sk, g.alpha as f32, &mesh::MeshOptions::default()).unwrap();
//!
//! let mut wind = sim::Sim::new(&sk, sim::SimParams::default()).unwrap();
//! let mut clock = sim::FixedStep::new();
//! for _frame in 0..60 {
//!     clock.advance(&mut wind, 1.0 / 60.0); // whole steps of dt = 0.01 s
//! }
//! assert_eq!(wind.step_count(), 100);
//! let moved = sim::deform_tree(&tree, &wind.pose()).unwrap();
//! assert_eq!(moved.bark.indices, tree.bark.indices); // same topology, new positions
//! assert!(wind.measure().max_length_error < 1e-12); // branches keep their lengths
//! ```

pub mod deform;
mod kernel;
mod lanes;
mod layout;
pub mod model;

pub use deform::{deform, deform_into, deform_tree, DeformError};
pub use model::{rotation_between, wind, FixedStep, Measures, Sim, SimError, SimParams};

/// The most steps one headless run may take (`sylva simulate`, an animated
/// export, a rendered pose or animation): 10 M, checked before stepping.
pub const MAX_STEPS: u64 = 10_000_000;

use glam::{Affine3A, Quat, Vec3};

/// Per-node rigid transforms from rest: a rest point `x` of node `i` is now at
/// `rotations[i] * x + translations[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// Rotation of each node from rest.
    pub rotations: Vec<Quat>,
    /// Translation of each node from rest (applied after the rotation).
    pub translations: Vec<Vec3>,
}

impl Pose {
    /// The rest pose of `n` nodes (identity everywhere).
    pub fn rest(n: usize) -> Pose {
        Pose {
            rotations: vec![Quat::IDENTITY; n],
            translations: vec![Vec3::ZERO; n],
        }
    }
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.rotations.len()
    }
    /// True when the pose has no node.
    pub fn is_empty(&self) -> bool {
        self.rotations.is_empty()
    }
    /// Node `i`'s transform as an affine map.
    pub fn affine(&self, i: usize) -> Affine3A {
        Affine3A::from_rotation_translation(self.rotations[i], self.translations[i])
    }
}
