//! Sylva grows trees: a grammar ([`lsystem`]) is rewritten into turtle symbols,
//! the [`turtle`] reads them into a [`skeleton`] of branches, which is
//! simplified, dressed in meshes, moved by wind and gravity, and exported.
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
//! Every stage is a plain function over plain data; randomness is always
//! seeded and explicit. No GPU, window, global state or printing here.

pub mod budget;
pub mod color;
pub mod curve;
pub mod export;
pub mod lsystem;
pub mod mesh;
pub mod output;
pub mod pipeline;
pub mod preset;
pub mod rng;
pub mod scene;
pub mod sim;
pub mod skeleton;
pub mod turtle;

pub use mesh::{MeshOptions, TreeMesh};
pub use pipeline::{Error, Event, GrowOptions, Grown, Observer, Tree};
pub use sim::SimParams;
pub use skeleton::{Node, NodeId, Skeleton};
