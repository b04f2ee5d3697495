//! The renderer: pipelines (lit skinned meshes, ground, shadow map, lines,
//! points) and the GPU copies of what they draw. It draws a [`Frame`] into
//! any colour view of its format, so a window (e.g. eframe's `egui_wgpu`
//! device, queue and texture) and the offscreen target share it.
//!
//! [`Renderer`] and its public API live here; `targets` holds the attachments,
//! `uniforms` the records the shaders read, `pipelines` the layouts and
//! pipelines, `drawables` the uploaded trees, lines and points, `textures`
//! the uploaded bark maps and leaf atlases with their mip chains, and
//! `passes` the recording of the shadow and colour passes.

mod drawables;
mod passes;
mod pipelines;
mod targets;
pub(crate) mod textures;
mod uniforms;

pub use drawables::{GpuLines, GpuPoints, GpuTree};
pub use pipelines::texture_entry;
pub use targets::{Targets, TextureTarget};
pub use textures::GpuTextures;
pub use uniforms::Joint;

use crate::RenderError;
use passes::ShadowKey;
use pipelines::{Layouts, Pipelines};
use sylva::mesh::TreeMesh;
use sylva::scene::{Camera, Color, LineBatch, Materials, PointBatch, World};
use sylva::texture::{BarkMaps, LeafAtlas};
use targets::ShadowMap;
use uniforms::{Globals, MaterialUniform};

/// The depth format of the main pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The shadow map's format.
pub const SHADOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The most joints (skeleton nodes) one skinned tree may have.
pub const MAX_JOINTS: usize = 4_000_000;

fn rgba(c: Color, a: f32) -> [f32; 4] {
    [c.r, c.g, c.b, a]
}

fn scaled(c: Color, k: f32) -> [f32; 4] {
    [c.r * k, c.g * k, c.b * k, 0.0]
}

/// The linear-light value of a display-encoded channel (for clear colours on sRGB targets).
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// What one frame shows: camera, world, materials and the uploaded drawables.
pub struct Frame<'a> {
    /// The camera.
    pub camera: Camera,
    /// Sky, ground and lights.
    pub world: &'a World,
    /// Bark and leaves materials.
    pub materials: &'a Materials,
    /// Lit, skinned trees.
    pub trees: &'a [&'a GpuTree],
    /// Unlit lines.
    pub lines: &'a [&'a GpuLines],
    /// Unlit points.
    pub points: &'a [&'a GpuPoints],
}

/// What the colour pass writes for each lit surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Output {
    /// Its lit colour, over the sky (every picture and window).
    #[default]
    Shaded,
    /// Its unlit colour (the material's or the texture's), over a
    /// transparent background (alpha 0): an impostor's base colour.
    Albedo,
    /// Its unit normal in world space (normal-mapped where the bark has a
    /// map), stored as the bytes of `n * 0.5 + 0.5` in either target format,
    /// over a transparent background.
    Normals,
}

/// Pipelines and per-frame uniforms; draws [`Frame`]s into views of one colour format.
pub struct Renderer {
    format: wgpu::TextureFormat,
    sample_count: u32,
    globals: wgpu::Buffer,
    layouts: Layouts,
    main_bind: wgpu::BindGroup,
    shadow_bind: wgpu::BindGroup,
    shadow: ShadowMap,
    shadow_sampler: wgpu::Sampler,
    material_buffers: [wgpu::Buffer; 3],
    material_binds: [wgpu::BindGroup; 3],
    pipelines: Pipelines,
    depth_prepass: bool,
    output: Output,
    /// What the shadow map holds: the light's matrix and each tree's joints buffer and pose generation.
    shadow_key: Option<ShadowKey>,
}

/// A uniform buffer the size of `T`, written each frame.
fn uniform_buffer<T>(device: &wgpu::Device, label: &str) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: std::mem::size_of::<T>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl Renderer {
    /// A renderer for colour targets of `format` with `sample_count` samples (1 or 4).
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat, sample_count: u32) -> Renderer {
        let layouts = Layouts::new(device);
        let globals = uniform_buffer::<Globals>(device, "sylva globals");
        let material_buffers =
            [0, 1, 2].map(|_| uniform_buffer::<MaterialUniform>(device, "sylva material"));
        let material_binds = [0, 1, 2].map(|i| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("sylva material"),
                layout: &layouts.material,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: material_buffers[i].as_entire_binding(),
                }],
            })
        });
        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("sylva shadow sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let shadow = ShadowMap::new(device, 1);
        let main_bind = layouts.main_bind(device, &globals, &shadow, &shadow_sampler);
        let shadow_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sylva globals (shadow pass)"),
            layout: &layouts.globals,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let pipelines = Pipelines::new(device, &layouts, format, sample_count);
        Renderer {
            format,
            sample_count,
            globals,
            layouts,
            main_bind,
            shadow_bind,
            shadow,
            shadow_sampler,
            material_buffers,
            material_binds,
            pipelines,
            depth_prepass: false,
            output: Output::Shaded,
            shadow_key: None,
        }
    }

    /// Records `frame` into `target` (see [`Renderer::render`]).
    pub fn render_to(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &TextureTarget,
        frame: &Frame<'_>,
    ) {
        self.render(device, queue, encoder, &target.targets, &target.view, frame);
    }

    /// Draws the trees' depth first so each pixel is shaded once (default off:
    /// on llvmpipe the cost is fill rate, not shading, and the extra pass does not pay).
    pub fn set_depth_prepass(&mut self, on: bool) {
        self.depth_prepass = on;
    }

    /// What the colour pass writes: lit colour (default), or an
    /// impostor's unlit colour or normals on a transparent background.
    pub fn set_output(&mut self, output: Output) {
        self.output = output;
    }

    /// The colour format it draws into.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }
    /// Its samples per pixel.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Uploads a tree mesh skinned by `joint_count` nodes, at rest. Every
    /// vertex's joints must be below `joint_count`.
    pub fn upload_tree(
        &self,
        device: &wgpu::Device,
        mesh: &TreeMesh,
        joint_count: usize,
    ) -> Result<GpuTree, RenderError> {
        GpuTree::new(device, &self.layouts.skin, mesh, joint_count, None)
    }

    /// Uploads textures once (to share between trees): a bark's base colour
    /// and normal map, a leaf atlas, or both; each with a mip chain, cut
    /// down to the adapter's largest texture side.
    pub fn upload_textures(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        bark: Option<&BarkMaps>,
        leaves: Option<&LeafAtlas>,
    ) -> Result<GpuTextures, RenderError> {
        GpuTextures::new(device, queue, &self.layouts.surface, bark, leaves, None)
    }

    /// [`Renderer::upload_textures`] with a tangent-space normal map over the
    /// leaf atlas (an impostor's: leaves with tangents are lit through it).
    pub fn upload_textures_with_leaf_normals(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        bark: Option<&BarkMaps>,
        leaves: Option<&LeafAtlas>,
        leaf_normals: Option<&sylva::texture::Image>,
    ) -> Result<GpuTextures, RenderError> {
        GpuTextures::new(
            device,
            queue,
            &self.layouts.surface,
            bark,
            leaves,
            leaf_normals,
        )
    }

    /// [`Renderer::upload_tree`] drawing the bark and the leaves with the
    /// `textures` they have: the bark with its base colour and (where the
    /// mesh has tangents) normal map, the leaves alpha-tested at one half
    /// in the colour and the shadow pass. A textured part needs a texture
    /// coordinate per vertex.
    pub fn upload_textured_tree(
        &self,
        device: &wgpu::Device,
        mesh: &TreeMesh,
        joint_count: usize,
        textures: &GpuTextures,
    ) -> Result<GpuTree, RenderError> {
        GpuTree::new(
            device,
            &self.layouts.skin,
            mesh,
            joint_count,
            Some(textures),
        )
    }

    /// Uploads line batches.
    pub fn upload_lines(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        batches: &[LineBatch],
    ) -> GpuLines {
        GpuLines::new(device, queue, batches)
    }

    /// Uploads point batches.
    pub fn upload_points(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        batches: &[PointBatch],
    ) -> GpuPoints {
        GpuPoints::new(device, queue, batches)
    }

    /// Records the frame: the shadow pass (when the sun casts shadows and there
    /// are trees), then the main pass into `targets`, resolved into `output`
    /// (a view of this renderer's format, `targets`' size). The uniforms are
    /// written through `queue`, so submit one frame per encoder.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
        output: &wgpu::TextureView,
        frame: &Frame<'_>,
    ) {
        let world = frame.world;
        let shadow_cfg = world.sun.and_then(|s| s.shadow);
        let want = shadow_cfg.map_or(1, |s| s.size.clamp(1, 8192));
        if want != self.shadow.size {
            self.shadow = ShadowMap::new(device, want);
            self.shadow_key = None;
            self.main_bind =
                self.layouts
                    .main_bind(device, &self.globals, &self.shadow, &self.shadow_sampler);
        }
        let globals = Globals::new(
            &frame.camera,
            world,
            (targets.width, targets.height),
            self.format.is_srgb(),
            want,
            self.output,
        );
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let mats = MaterialUniform::slots(frame.materials, world);
        for (b, u) in self.material_buffers.iter().zip(&mats) {
            queue.write_buffer(b, 0, bytemuck::bytes_of(u));
        }

        // The shadow map is redrawn only when the light, the trees or a pose changed.
        let shadowed = shadow_cfg.is_some();
        let key = shadowed.then(|| ShadowKey::new(globals.light_view_proj, frame.trees));
        let redraw_shadow = shadowed && key != self.shadow_key;
        self.shadow_key = key;
        if redraw_shadow {
            self.record_shadow_pass(encoder, frame.trees);
        }
        self.record_colour_pass(encoder, targets, output, frame);
    }
}
