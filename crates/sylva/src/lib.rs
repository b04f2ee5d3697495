//! Sylva grows trees: a grammar ([`lsystem`]) is rewritten into turtle symbols,
//! the [`turtle`] reads them into a [`skeleton`] of branches, which is
//! simplified, dressed in meshes, moved by wind and gravity, and exported.
//!
//! ```text
//! Tree::from_preset / load / parse / from_grammar          (a Grammar and GrowOptions)
//!   │  .iterations(n) .stochastic(on) .seed(s) .simplify(t)
//!   ▼  grow(): rewrite ──▶ turtle ──▶ simplify              (an Observer sees and may cancel)
//! Grown: string statistics, the turtle's Skeleton, the simplified one, stage times
//!   ├─ mesh(&MeshOptions) ──▶ TreeMesh { bark, leaves } ──▶ write_glb / write_obj
//!   ├─ simulate(&SimParams) ──▶ sim::Sim ──step──▶ Pose ──▶ sim::deform (skinning)
//!   └─ record(&SimParams, &AnimationOptions) ──▶ Clip ──▶ write_animated_glb
//! ```
//!
//! A tree in five lines ([`Tree`] is the one pipeline; every failure is one
//! [`Error`] naming the stage):
//!
//! ```
//! use sylva::{MeshOptions, Tree};
//!
//! fn main() -> Result<(), sylva::Error> {
//!     let tree = Tree::from_preset("small-tree")?.iterations(6).stochastic(true).seed(3).grow()?;
//!     let mesh = tree.mesh(&MeshOptions::new())?;
//!     mesh.write_glb(std::env::temp_dir().join("small-tree.glb"))
//! }
//! ```
//!
//! Every stage is also a plain function over plain data, for callers that
//! want one stage alone:
//!
//! ```
//! use sylva::{lsystem, preset, turtle};
//! let g = preset::get("small-tree").unwrap();
//! let d = lsystem::derive(&g, &lsystem::RewriteOptions::new(8, lsystem::Mode::Deterministic)).unwrap();
//! let skeleton = turtle::interpret(&d.symbols, &turtle::TurtleParams::of(&g)).unwrap();
//! assert_eq!(skeleton.len(), 2560);
//! assert_eq!(skeleton.simplified(1e-4).len(), 1791);
//! ```
//!
//! Randomness is always seeded and explicit. No GPU, window, global state or
//! printing here (`sylva-trees-render` draws; the `sylva` binary is the
//! command line). The crate is published as `sylva-trees` and imported as
//! `sylva`; `examples/` has a tree exported, an animated glTF, a grammar
//! from a string, a mesh as plain arrays and the procedural textures
//! ([`texture`]) on a contact sheet.

#![deny(clippy::undocumented_unsafe_blocks)]

pub mod budget;
pub mod color;
pub mod curve;
pub mod export;
// missing_docs: being documented by the lsystem change (the fields of ParseError's variants).
#[allow(missing_docs)]
pub mod lsystem;
pub mod mesh;
pub mod output;
pub mod pipeline;
pub mod preset;
pub mod rng;
pub mod scene;
pub mod sim;
pub mod skeleton;
pub mod texture;
pub mod turtle;

pub use mesh::{MeshOptions, TreeMesh};
pub use pipeline::{Error, Event, GrowOptions, Grown, Observer, Tree};
pub use sim::SimParams;
pub use skeleton::{Node, NodeId, Skeleton};

/// The README's Rust examples (its Library section), compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
