//! The renderer: pipelines (lit skinned meshes, ground, shadow map, lines,
//! points) and the GPU copies of what they draw. It draws a [`Frame`] into
//! any colour view of its format, so a window (e.g. eframe's `egui_wgpu`
//! device, queue and texture) and the offscreen target share it.

use crate::RenderError;
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use sylva::mesh::{Mesh, TreeMesh};
use sylva::scene::{Camera, Color, LineBatch, Materials, PointBatch, World};
use sylva::sim::Pose;
use wgpu::util::DeviceExt;

/// The depth format of the main pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The shadow map's format.
pub const SHADOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The most joints (skeleton nodes) one skinned tree may have.
pub const MAX_JOINTS: usize = 4_000_000;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    light_view_proj: [[f32; 4]; 4],
    camera_pos: [f32; 4],
    viewport: [f32; 4],
    sun_dir: [f32; 4],
    sun_color: [f32; 4],
    ambient: [f32; 4],
    hemi_sky: [f32; 4],
    hemi_ground: [f32; 4],
    params: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct MaterialUniform {
    color: [f32; 4],
    specular: [f32; 4],
    flags: [f32; 4],
}

/// One skinning vertex as the shaders read it.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct MeshVertex {
    position: [f32; 3],
    normal: [f32; 3],
    joints: [u32; 2],
    weights: [f32; 2],
}

/// A node's transform from rest, as the shaders read it.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug, PartialEq)]
pub struct Joint {
    /// Unit quaternion (x, y, z, w).
    pub rotation: [f32; 4],
    /// Translation (w unused).
    pub translation: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct LineVertex {
    position: [f32; 3],
    color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct PointInstance {
    position: [f32; 3],
    size: f32,
    color: [f32; 4],
}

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

/// The multisampled colour and depth attachments of a given size.
pub struct Targets {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
}

impl Targets {
    /// Attachments for `format` at `sample_count` samples and `width` x `height`.
    pub fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        sample_count: u32,
        width: u32,
        height: u32,
    ) -> Targets {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let make = |label, format, samples| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let msaa = (sample_count > 1).then(|| make("sylva msaa colour", format, sample_count));
        let depth = make("sylva depth", DEPTH_FORMAT, sample_count);
        Targets {
            width,
            height,
            msaa,
            depth,
        }
    }
}

/// A colour texture with its multisampled attachments: where a window draws
/// a frame it then shows as an image (e.g. registered with `egui_wgpu`'s
/// renderer as a native texture), or reads back.
pub struct TextureTarget {
    /// The resolved colour texture (render attachment, sampled, copy source).
    pub texture: wgpu::Texture,
    /// The view the renderer draws into, in the target's format.
    pub view: wgpu::TextureView,
    /// The view a window samples to show the frame: the same texels seen as
    /// the sample format (see [`TextureTarget::with_sample_format`]).
    pub sample_view: wgpu::TextureView,
    /// The multisampled colour and depth attachments.
    pub targets: Targets,
    format: wgpu::TextureFormat,
    sample_format: wgpu::TextureFormat,
    sample_count: u32,
}

impl TextureTarget {
    /// A `width` x `height` target of `format` at `sample_count` samples,
    /// sampled in its own format.
    pub fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        sample_count: u32,
        width: u32,
        height: u32,
    ) -> TextureTarget {
        TextureTarget::with_sample_format(device, format, format, sample_count, width, height)
    }

    /// A target drawn in `format` and sampled as `sample_format`, which may
    /// differ from `format` only in being sRGB or not (wgpu's rule for view
    /// formats). A UI whose shader takes texels as gamma-encoded, as egui's
    /// does, draws in `Rgba8UnormSrgb` and samples as `Rgba8Unorm`: the bytes
    /// the sRGB pass wrote are shown as they are.
    pub fn with_sample_format(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        sample_format: wgpu::TextureFormat,
        sample_count: u32,
        width: u32,
        height: u32,
    ) -> TextureTarget {
        let other = [sample_format];
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sylva target"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: if sample_format == format { &[] } else { &other },
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let sample_view = texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(sample_format),
            ..Default::default()
        });
        TextureTarget {
            texture,
            view,
            sample_view,
            targets: Targets::new(device, format, sample_count, width, height),
            format,
            sample_format,
            sample_count,
        }
    }
    /// Width and height, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.targets.width, self.targets.height)
    }
    /// Recreates the textures when the size changed; returns whether it did
    /// (a window must then re-register the texture).
    pub fn ensure_size(&mut self, device: &wgpu::Device, width: u32, height: u32) -> bool {
        let (width, height) = (width.max(1), height.max(1));
        if self.size() == (width, height) {
            return false;
        }
        *self = TextureTarget::with_sample_format(
            device,
            self.format,
            self.sample_format,
            self.sample_count,
            width,
            height,
        );
        true
    }
}

struct MeshBuffers {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// A tree mesh on the GPU: bark and leaves uploaded once, skinned by a storage
/// buffer of per-node transforms that [`GpuTree::set_pose`] rewrites.
pub struct GpuTree {
    bark: Option<MeshBuffers>,
    leaves: Option<MeshBuffers>,
    joints: wgpu::Buffer,
    joint_count: usize,
    skin: wgpu::BindGroup,
    scratch: Vec<Joint>,
    generation: u64,
}

impl GpuTree {
    /// Number of joints (skeleton nodes) it is skinned by.
    pub fn joint_count(&self) -> usize {
        self.joint_count
    }
    /// Uploads `pose` (one transform per node): the only per-frame upload of an animated tree.
    pub fn set_pose(&mut self, queue: &wgpu::Queue, pose: &Pose) -> Result<(), RenderError> {
        if pose.len() != self.joint_count || pose.translations.len() != pose.rotations.len() {
            return Err(RenderError::PoseSize {
                pose: pose.len(),
                joints: self.joint_count,
            });
        }
        self.scratch.clear();
        self.scratch.extend(
            pose.rotations
                .iter()
                .zip(&pose.translations)
                .map(|(r, t)| Joint {
                    rotation: r.to_array(),
                    translation: [t.x, t.y, t.z, 0.0],
                }),
        );
        queue.write_buffer(&self.joints, 0, bytemuck::cast_slice(&self.scratch));
        self.generation += 1;
        Ok(())
    }
    /// Triangles drawn per frame (bark + leaves).
    pub fn triangle_count(&self) -> u64 {
        [&self.bark, &self.leaves]
            .iter()
            .filter_map(|m| m.as_ref())
            .map(|m| m.index_count as u64 / 3)
            .sum()
    }
}

/// Line segments on the GPU.
pub struct GpuLines {
    buffer: Option<wgpu::Buffer>,
    vertex_count: u32,
}

impl GpuLines {
    /// Replaces the segments, reusing the buffer when they fit.
    pub fn update(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, batches: &[LineBatch]) {
        let data: Vec<LineVertex> = batches
            .iter()
            .flat_map(|b| {
                let color = rgba(b.color, 1.0);
                b.segments.iter().flat_map(move |s| {
                    s.iter().map(move |p| LineVertex {
                        position: p.to_array(),
                        color,
                    })
                })
            })
            .collect();
        self.vertex_count = data.len() as u32;
        write_or_grow(
            device,
            queue,
            &mut self.buffer,
            bytemuck::cast_slice(&data),
            wgpu::BufferUsages::VERTEX,
        );
    }
}

/// Points on the GPU.
pub struct GpuPoints {
    buffer: Option<wgpu::Buffer>,
    count: u32,
}

impl GpuPoints {
    /// Replaces the points, reusing the buffer when they fit.
    pub fn update(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, batches: &[PointBatch]) {
        let data: Vec<PointInstance> = batches
            .iter()
            .flat_map(|b| {
                let color = rgba(b.color, 1.0);
                b.points.iter().map(move |p| PointInstance {
                    position: p.to_array(),
                    size: b.size,
                    color,
                })
            })
            .collect();
        self.count = data.len() as u32;
        write_or_grow(
            device,
            queue,
            &mut self.buffer,
            bytemuck::cast_slice(&data),
            wgpu::BufferUsages::VERTEX,
        );
    }
}

fn write_or_grow(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &mut Option<wgpu::Buffer>,
    bytes: &[u8],
    usage: wgpu::BufferUsages,
) {
    if bytes.is_empty() {
        return;
    }
    match buffer {
        Some(b) if b.size() >= bytes.len() as u64 => queue.write_buffer(b, 0, bytes),
        _ => {
            *buffer = Some(
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("sylva drawables"),
                    contents: bytes,
                    usage: usage | wgpu::BufferUsages::COPY_DST,
                }),
            )
        }
    }
}

#[derive(PartialEq)]
struct ShadowKey {
    light: [f32; 16],
    trees: Vec<(wgpu::Buffer, u64)>,
}

struct Shadow {
    size: u32,
    view: wgpu::TextureView,
}

/// Pipelines and per-frame uniforms; draws [`Frame`]s into views of one colour format.
pub struct Renderer {
    format: wgpu::TextureFormat,
    sample_count: u32,
    globals: wgpu::Buffer,
    main_layout: wgpu::BindGroupLayout,
    main_bind: wgpu::BindGroup,
    shadow_bind: wgpu::BindGroup,
    skin_layout: wgpu::BindGroupLayout,
    shadow: Shadow,
    shadow_sampler: wgpu::Sampler,
    material_buffers: [wgpu::Buffer; 3],
    material_binds: [wgpu::BindGroup; 3],
    bark_pipeline: wgpu::RenderPipeline,
    leaves_pipeline: wgpu::RenderPipeline,
    ground_pipeline: wgpu::RenderPipeline,
    shadow_pipeline: wgpu::RenderPipeline,
    prepass_pipeline: wgpu::RenderPipeline,
    bark_direct: wgpu::RenderPipeline,
    leaves_direct: wgpu::RenderPipeline,
    depth_prepass: bool,
    /// What the shadow map holds: the light's matrix and each tree's joints buffer and pose generation.
    shadow_key: Option<ShadowKey>,
    line_pipeline: wgpu::RenderPipeline,
    point_pipeline: wgpu::RenderPipeline,
}

const BARK: usize = 0;
const LEAVES: usize = 1;
const GROUND: usize = 2;

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl Renderer {
    /// A renderer for colour targets of `format` with `sample_count` samples (1 or 4).
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat, sample_count: u32) -> Renderer {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sylva shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let vs_fs = wgpu::ShaderStages::VERTEX_FRAGMENT;
        let main_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sylva globals + shadow"),
            entries: &[
                uniform_entry(0, vs_fs),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
            ],
        });
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sylva globals"),
            entries: &[uniform_entry(0, vs_fs)],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sylva material"),
            entries: &[uniform_entry(0, vs_fs)],
        });
        let skin_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sylva skin"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sylva globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let material_buffers = [0, 1, 2].map(|_| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("sylva material"),
                size: std::mem::size_of::<MaterialUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        let material_binds = [0, 1, 2].map(|i| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("sylva material"),
                layout: &material_layout,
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
        let shadow = Self::make_shadow(device, 1);
        let main_bind =
            Self::make_main_bind(device, &main_layout, &globals, &shadow, &shadow_sampler);
        let shadow_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sylva globals (shadow pass)"),
            layout: &globals_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });

        let main_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sylva mesh layout"),
            bind_group_layouts: &[
                Some(&main_layout),
                Some(&material_layout),
                Some(&skin_layout),
            ],
            immediate_size: 0,
        });
        let ground_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sylva ground layout"),
            bind_group_layouts: &[Some(&main_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let shadow_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sylva shadow layout"),
            bind_group_layouts: &[Some(&globals_layout), None, Some(&skin_layout)],
            immediate_size: 0,
        });
        let unlit_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sylva unlit layout"),
            bind_group_layouts: &[Some(&main_layout)],
            immediate_size: 0,
        });

        const MESH_ATTRS: [wgpu::VertexAttribute; 4] = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Uint32x2, 3 => Float32x2
        ];
        let mesh_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &MESH_ATTRS,
        })];
        const LINE_ATTRS: [wgpu::VertexAttribute; 2] =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let line_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &LINE_ATTRS,
        })];
        const POINT_ATTRS: [wgpu::VertexAttribute; 3] =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x4];
        let point_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<PointInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &POINT_ATTRS,
        })];

        let depth = |(compare, write): (wgpu::CompareFunction, bool)| {
            Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(write),
                depth_compare: Some(compare),
                stencil: Default::default(),
                bias: Default::default(),
            })
        };
        let targets = [Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let multisample = wgpu::MultisampleState {
            count: sample_count,
            mask: !0,
            alpha_to_coverage_enabled: false,
        };
        let pipeline = |label,
                        layout: &wgpu::PipelineLayout,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology,
                        cull_mode,
                        compare| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode,
                    ..Default::default()
                },
                depth_stencil: depth(compare),
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        use wgpu::CompareFunction::{Less, LessEqual};
        use wgpu::PrimitiveTopology::{LineList, TriangleList};
        let bark_pipeline = pipeline(
            "sylva bark",
            &main_pl,
            "mesh_vs",
            "mesh_fs",
            &mesh_buffers,
            TriangleList,
            Some(wgpu::Face::Back),
            (LessEqual, false),
        );
        let leaves_pipeline = pipeline(
            "sylva leaves",
            &main_pl,
            "mesh_vs",
            "mesh_fs",
            &mesh_buffers,
            TriangleList,
            None,
            (LessEqual, false),
        );
        let bark_direct = pipeline(
            "sylva bark (no pre-pass)",
            &main_pl,
            "mesh_vs",
            "mesh_fs",
            &mesh_buffers,
            TriangleList,
            Some(wgpu::Face::Back),
            (Less, true),
        );
        let leaves_direct = pipeline(
            "sylva leaves (no pre-pass)",
            &main_pl,
            "mesh_vs",
            "mesh_fs",
            &mesh_buffers,
            TriangleList,
            None,
            (Less, true),
        );
        let ground_pipeline = pipeline(
            "sylva ground",
            &ground_pl,
            "ground_vs",
            "mesh_fs",
            &[],
            TriangleList,
            None,
            (Less, true),
        );
        let line_pipeline = pipeline(
            "sylva lines",
            &unlit_pl,
            "line_vs",
            "color_fs",
            &line_buffers,
            LineList,
            None,
            (LessEqual, true),
        );
        let point_pipeline = pipeline(
            "sylva points",
            &unlit_pl,
            "point_vs",
            "color_fs",
            &point_buffers,
            TriangleList,
            None,
            (LessEqual, true),
        );
        let prepass_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sylva depth pre-pass"),
            layout: Some(&main_pl),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("prepass_vs"),
                compilation_options: Default::default(),
                buffers: &mesh_buffers,
            },
            primitive: wgpu::PrimitiveState {
                topology: TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: depth((Less, true)),
            multisample,
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("depth_fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::empty(),
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let shadow_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sylva shadow"),
            layout: Some(&shadow_pl),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("shadow_vs"),
                compilation_options: Default::default(),
                buffers: &mesh_buffers,
            },
            primitive: wgpu::PrimitiveState {
                topology: TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: SHADOW_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(LessEqual),
                stencil: Default::default(),
                bias: wgpu::DepthBiasState {
                    constant: 0,
                    slope_scale: 1.5,
                    clamp: 0.0,
                },
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        Renderer {
            format,
            sample_count,
            globals,
            main_layout,
            main_bind,
            shadow_bind,
            skin_layout,
            shadow,
            shadow_sampler,
            material_buffers,
            material_binds,
            bark_pipeline,
            leaves_pipeline,
            ground_pipeline,
            shadow_pipeline,
            prepass_pipeline,
            bark_direct,
            leaves_direct,
            depth_prepass: false,
            shadow_key: None,
            line_pipeline,
            point_pipeline,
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

    fn make_shadow(device: &wgpu::Device, size: u32) -> Shadow {
        let tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sylva shadow map"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: SHADOW_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        Shadow {
            size,
            view: tex.create_view(&wgpu::TextureViewDescriptor::default()),
        }
    }

    fn make_main_bind(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        globals: &wgpu::Buffer,
        shadow: &Shadow,
        sampler: &wgpu::Sampler,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sylva globals + shadow"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&shadow.view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(sampler),
                },
            ],
        })
    }

    /// Draws the trees' depth first so each pixel is shaded once (default off:
    /// on llvmpipe the cost is fill rate, not shading, and the extra pass does not pay).
    pub fn set_depth_prepass(&mut self, on: bool) {
        self.depth_prepass = on;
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
        let by_adapter = (device.limits().max_storage_buffer_binding_size as usize)
            / std::mem::size_of::<Joint>();
        if joint_count == 0 || joint_count > MAX_JOINTS.min(by_adapter) {
            return Err(RenderError::JointCount {
                joints: joint_count,
                limit: MAX_JOINTS.min(by_adapter),
            });
        }
        let upload = |m: &Mesh, what: &'static str| -> Result<Option<MeshBuffers>, RenderError> {
            check_mesh(m, what, joint_count)?;
            if m.indices.is_empty() {
                return Ok(None);
            }
            let limit = device.limits().max_buffer_size;
            let bytes = (m.vertex_count() * std::mem::size_of::<MeshVertex>()) as u64;
            if bytes > limit || m.indices.len() as u64 * 4 > limit {
                return Err(RenderError::Mesh {
                    mesh: what,
                    problem: format!(
                        "{} vertices ({bytes} bytes) and {} indices are over this adapter's buffer limit of {limit} bytes",
                        m.vertex_count(),
                        m.indices.len()
                    ),
                });
            }
            let verts: Vec<MeshVertex> = (0..m.vertex_count())
                .map(|i| MeshVertex {
                    position: m.positions[i].to_array(),
                    normal: m.normals[i].to_array(),
                    joints: m.joints[i],
                    weights: m.weights[i],
                })
                .collect();
            Ok(Some(MeshBuffers {
                vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(what),
                    contents: bytemuck::cast_slice(&verts),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(what),
                    contents: bytemuck::cast_slice(&m.indices),
                    usage: wgpu::BufferUsages::INDEX,
                }),
                index_count: m.indices.len() as u32,
            }))
        };
        let bark = upload(&mesh.bark, "bark")?;
        let leaves = upload(&mesh.leaves, "leaves")?;
        let rest = vec![
            Joint {
                rotation: [0.0, 0.0, 0.0, 1.0],
                translation: [0.0; 4],
            };
            joint_count
        ];
        let joints = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sylva joints"),
            contents: bytemuck::cast_slice(&rest),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        let skin = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sylva skin"),
            layout: &self.skin_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: joints.as_entire_binding(),
            }],
        });
        Ok(GpuTree {
            bark,
            leaves,
            joints,
            joint_count,
            skin,
            scratch: Vec::with_capacity(joint_count),
            generation: 0,
        })
    }

    /// Uploads line batches.
    pub fn upload_lines(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        batches: &[LineBatch],
    ) -> GpuLines {
        let mut l = GpuLines {
            buffer: None,
            vertex_count: 0,
        };
        l.update(device, queue, batches);
        l
    }

    /// Uploads point batches.
    pub fn upload_points(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        batches: &[PointBatch],
    ) -> GpuPoints {
        let mut p = GpuPoints {
            buffer: None,
            count: 0,
        };
        p.update(device, queue, batches);
        p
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
            self.shadow = Self::make_shadow(device, want);
            self.shadow_key = None;
            self.main_bind = Self::make_main_bind(
                device,
                &self.main_layout,
                &self.globals,
                &self.shadow,
                &self.shadow_sampler,
            );
        }
        let aspect = targets.width as f32 / targets.height.max(1) as f32;
        let view_proj = frame.camera.view_projection(aspect);
        let (sun_dir, sun_color, light_view_proj, shadowed) = match world.sun {
            Some(s) => {
                let d = (s.position - s.target).normalize_or(Vec3::Y);
                let lvp = match s.shadow {
                    Some(sh) => {
                        let up = if d.cross(Vec3::Y).length() < 1e-4 {
                            Vec3::NEG_Z
                        } else {
                            Vec3::Y
                        };
                        let e = sh.half_extent;
                        Mat4::orthographic_rh(-e, e, -e, e, sh.near, sh.far)
                            * Mat4::look_at_rh(s.position, s.target, up)
                    }
                    None => Mat4::IDENTITY,
                };
                (
                    [d.x, d.y, d.z, 1.0],
                    {
                        let mut c = scaled(s.color, s.intensity);
                        c[3] = if s.shadow.is_some() { 1.0 } else { 0.0 };
                        c
                    },
                    lvp,
                    s.shadow.is_some(),
                )
            }
            None => ([0.0, 1.0, 0.0, 0.0], [0.0; 4], Mat4::IDENTITY, false),
        };
        let (hemi_sky, hemi_ground) = match world.hemisphere {
            Some(h) => (scaled(h.sky, h.intensity), scaled(h.ground, h.intensity)),
            None => ([0.0; 4], [0.0; 4]),
        };
        let bias = shadow_cfg.map_or(0.0, |s| 0.01 / (s.far - s.near).max(1e-3));
        let decode = self.format.is_srgb();
        let globals = Globals {
            view_proj: view_proj.to_cols_array_2d(),
            light_view_proj: light_view_proj.to_cols_array_2d(),
            camera_pos: frame.camera.eye.extend(1.0).to_array(),
            viewport: [
                targets.width as f32,
                targets.height as f32,
                1.0 / targets.width.max(1) as f32,
                1.0 / targets.height.max(1) as f32,
            ],
            sun_dir,
            sun_color,
            ambient: scaled(world.ambient, 1.0),
            hemi_sky,
            hemi_ground,
            params: [if decode { 1.0 } else { 0.0 }, bias, 1.0 / want as f32, 0.0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let m = frame.materials;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let mats = [
            MaterialUniform {
                color: rgba(m.bark, 1.0),
                specular: [0.0; 4],
                flags: [0.0, 0.0, 0.0, flag(m.bark_receives_shadows)],
            },
            MaterialUniform {
                color: rgba(m.leaves, 1.0),
                specular: rgba(m.leaves_specular, m.leaves_shininess),
                flags: [1.0, 1.0, 0.0, flag(m.leaves_receive_shadows)],
            },
            MaterialUniform {
                color: rgba(world.ground.map_or(Color::BLACK, |g| g.color), 1.0),
                specular: [0.0; 4],
                flags: [0.0, 0.0, world.ground.map_or(0.0, |g| g.size * 0.5), 1.0],
            },
        ];
        for (b, u) in self.material_buffers.iter().zip(&mats) {
            queue.write_buffer(b, 0, bytemuck::bytes_of(u));
        }

        // The shadow map is redrawn only when the light, the trees or a pose changed.
        let key = shadowed.then(|| ShadowKey {
            light: light_view_proj.to_cols_array(),
            trees: frame
                .trees
                .iter()
                .map(|t| (t.joints.clone(), t.generation))
                .collect(),
        });
        let redraw_shadow = shadowed && key != self.shadow_key;
        self.shadow_key = key;
        if redraw_shadow {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sylva shadow pass"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.shadow.view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(&self.shadow_pipeline);
            pass.set_bind_group(0, &self.shadow_bind, &[]);
            for t in frame.trees {
                pass.set_bind_group(2, &t.skin, &[]);
                for mb in [&t.bark, &t.leaves].into_iter().flatten() {
                    pass.set_vertex_buffer(0, mb.vertices.slice(..));
                    pass.set_index_buffer(mb.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mb.index_count, 0, 0..1);
                }
            }
        }

        let sky = world.sky;
        let clear = if decode {
            [sky.r, sky.g, sky.b].map(srgb_to_linear)
        } else {
            [sky.r, sky.g, sky.b]
        };
        let (view, resolve) = match &targets.msaa {
            Some(msaa) => (msaa, Some(output)),
            None => (output, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sylva main pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: clear[0] as f64,
                        g: clear[1] as f64,
                        b: clear[2] as f64,
                        a: 1.0,
                    }),
                    store: if resolve.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_bind_group(0, &self.main_bind, &[]);
        // Optionally the trees' depth first: the shaded pass then shades each
        // pixel once however many leaves overlap.
        pass.set_pipeline(&self.prepass_pipeline);
        pass.set_bind_group(1, &self.material_binds[BARK], &[]);
        for t in frame.trees.iter().filter(|_| self.depth_prepass) {
            pass.set_bind_group(2, &t.skin, &[]);
            for mb in [&t.bark, &t.leaves].into_iter().flatten() {
                pass.set_vertex_buffer(0, mb.vertices.slice(..));
                pass.set_index_buffer(mb.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mb.index_count, 0, 0..1);
            }
        }
        if world.ground.is_some() {
            pass.set_pipeline(&self.ground_pipeline);
            pass.set_bind_group(1, &self.material_binds[GROUND], &[]);
            pass.draw(0..6, 0..1);
        }
        let shaded = if self.depth_prepass {
            [(BARK, &self.bark_pipeline), (LEAVES, &self.leaves_pipeline)]
        } else {
            [(BARK, &self.bark_direct), (LEAVES, &self.leaves_direct)]
        };
        for (which, pipeline) in shaded {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, &self.material_binds[which], &[]);
            for t in frame.trees {
                let mb = if which == BARK { &t.bark } else { &t.leaves };
                if let Some(mb) = mb {
                    pass.set_bind_group(2, &t.skin, &[]);
                    pass.set_vertex_buffer(0, mb.vertices.slice(..));
                    pass.set_index_buffer(mb.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mb.index_count, 0, 0..1);
                }
            }
        }
        pass.set_pipeline(&self.line_pipeline);
        for l in frame.lines {
            if let (Some(b), true) = (&l.buffer, l.vertex_count > 0) {
                pass.set_vertex_buffer(0, b.slice(..));
                pass.draw(0..l.vertex_count, 0..1);
            }
        }
        pass.set_pipeline(&self.point_pipeline);
        for p in frame.points {
            if let (Some(b), true) = (&p.buffer, p.count > 0) {
                pass.set_vertex_buffer(0, b.slice(..));
                pass.draw(0..6, 0..p.count);
            }
        }
    }
}

fn check_mesh(m: &Mesh, what: &'static str, joints: usize) -> Result<(), RenderError> {
    let n = m.positions.len();
    if m.normals.len() != n || m.joints.len() != n || m.weights.len() != n {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!(
                "{n} positions but {} normals, {} joints, {} weights",
                m.normals.len(),
                m.joints.len(),
                m.weights.len()
            ),
        });
    }
    if m.indices.len() % 3 != 0 {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!("{} indices is not a multiple of 3", m.indices.len()),
        });
    }
    if let Some(i) = m.indices.iter().find(|&&i| i as usize >= n) {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!("index {i} is out of range ({n} vertices)"),
        });
    }
    if let Some((v, j)) = m
        .joints
        .iter()
        .enumerate()
        .find(|(_, j)| j[0] as usize >= joints || j[1] as usize >= joints)
    {
        return Err(RenderError::Mesh {
            mesh: what,
            problem: format!("vertex {v} follows joint {j:?}, but there are only {joints} joints"),
        });
    }
    Ok(())
}
