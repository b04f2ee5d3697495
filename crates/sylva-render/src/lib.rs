//! `sylva-render`: Sylva's wgpu renderer. It sits at the end of the data flow
//! and knows nothing of grammars: it draws what `sylva::scene` describes
//! (camera, world, materials, line and point batches) and the meshes of
//! `sylva::mesh`, skinned on the GPU by a `sylva::sim::Pose`.
//!
//! - [`Gpu`]: instance, adapter, device, queue on any adapter (llvmpipe included),
//!   with a clear error and install hint when there is none.
//! - [`Renderer`]: pipelines (Lambert bark, double-sided Phong leaves, ground,
//!   2048^2 PCF shadow map, ambient + hemisphere + directional light, lines,
//!   points) with three.js's legacy shading, so renders match the assignment's
//!   references; draws a [`Frame`] into any colour view of its format, with any
//!   device and queue (a window's, e.g. eframe's `egui_wgpu` render state).
//! - [`GpuTree`]: a tree mesh uploaded once; per frame only its per-node
//!   transforms are written ([`GpuTree::set_pose`]); the shadow map is redrawn
//!   only when a pose, the trees or the light change.
//! - [`GpuTextures`]: `sylva::texture` images uploaded once with their mip
//!   chains and shared by trees ([`Renderer::upload_textured_tree`]): bark
//!   base colour and normal map (repeating), a leaf atlas (clamped) whose
//!   alpha cuts the leaves at one half in the colour and the shadow pass.
//! - [`SceneGpu`]: a `sylva::scene::SceneContent` on the GPU; [`preview`] frames any tree.
//! - [`TextureTarget`] (a colour texture to show in a window) and [`Offscreen`]
//!   (4x MSAA sRGB target read back into an RGBA image).
//! - [`animation`]: PNG, GIF and APNG files.
//!
//! Drawing a scene with a window's device and queue:
//!
//! ```no_run
//! # fn demo(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<(), Box<dyn std::error::Error>> {
//! use sylva::scene::SceneId;
//! use sylva_render::{Renderer, SceneGpu, TextureTarget};
//! let spec = SceneId::C2.spec();
//! let trees = spec.grow(0)?;
//! let content = spec.content(&trees, 0)?;
//! let format = wgpu::TextureFormat::Rgba8UnormSrgb;
//! let mut renderer = Renderer::new(device, format, 4);
//! let target = TextureTarget::new(device, format, 4, 1280, 720);
//! let scene = SceneGpu::new(&renderer, device, queue, &content, trees[0].tree.skeleton().len())?;
//! let mut encoder = device.create_command_encoder(&Default::default());
//! scene.with_frame(&spec, |frame| renderer.render_to(device, queue, &mut encoder, &target, frame));
//! queue.submit([encoder.finish()]);
//! // target.texture now holds the frame (register it with the window's renderer to show it).
//! # Ok(()) }
//! ```

pub mod animation;
mod gpu;
pub mod impostor;
mod offscreen;
mod renderer;
mod scene;

pub use gpu::{describe, Gpu, NO_ADAPTER_HINT};
pub use offscreen::{Offscreen, MAX_PIXELS, OFFSCREEN_FORMAT, OFFSCREEN_SAMPLES};
pub use renderer::{
    srgb_to_linear, texture_entry, Frame, GpuLines, GpuPoints, GpuTextures, GpuTree, Joint, Output,
    Renderer, Targets, TextureTarget, DEPTH_FORMAT, MAX_JOINTS, SHADOW_FORMAT,
};
pub use scene::{preview, SceneGpu};

/// Why rendering failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// No adapter at all.
    #[error("{0}")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the GPU adapter refused to open a device: {0}")]
    Device(String),
    /// A GPU operation failed.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// The image size is zero or over the adapter's limit.
    #[error("image size {width}x{height} is invalid: each side must be 1..={max} pixels on this adapter")]
    Size {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// The adapter's largest 2D texture side.
        max: u32,
    },
    /// The image has more pixels than offscreen rendering allows.
    #[error("image size {width}x{height} is over the limit of {limit} pixels")]
    TooManyPixels {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// The limit ([`MAX_PIXELS`]).
        limit: u64,
    },
    /// A mesh is inconsistent.
    #[error("{mesh} mesh: {problem}")]
    Mesh {
        /// Which mesh (bark or leaves).
        mesh: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// A texture that cannot be uploaded.
    #[error("{texture} texture: {problem}")]
    Texture {
        /// Which texture (bark base colour, bark normal map, leaf atlas).
        texture: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// Joint count out of range.
    #[error("a skinned tree needs 1..={limit} joints, not {joints}")]
    JointCount {
        /// Requested joints.
        joints: usize,
        /// The limit.
        limit: usize,
    },
    /// A pose for another tree.
    #[error("the pose has {pose} nodes but the tree is skinned by {joints} joints")]
    PoseSize {
        /// Nodes in the pose.
        pose: usize,
        /// Joints of the tree.
        joints: usize,
    },
    /// Writing an image or animation failed.
    #[error("encoding the image: {0}")]
    Encode(String),
}
