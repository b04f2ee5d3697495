//! The bind group layouts the shader declares and the renderer's render
//! pipelines, each described by a [`PipelineDesc`] and built by [`build_pipeline`].

use super::targets::ShadowMap;
use super::uniforms::{LineVertex, MeshVertex, PointInstance, SurfaceVertex};
use super::{DEPTH_FORMAT, SHADOW_FORMAT};

/// The bind group layouts of `shader.wgsl`.
pub(super) struct Layouts {
    /// Group 0 of the lit and unlit pipelines: globals, shadow map, comparison sampler.
    pub(super) main: wgpu::BindGroupLayout,
    /// Group 0 of the shadow pipeline: the globals alone.
    pub(super) globals: wgpu::BindGroupLayout,
    /// Group 1: one material.
    pub(super) material: wgpu::BindGroupLayout,
    /// Group 2: a tree's joints (read-only storage).
    pub(super) skin: wgpu::BindGroupLayout,
    /// Group 3 of the textured pipelines: base colour, normal map, their sampler.
    pub(super) surface: wgpu::BindGroupLayout,
}

/// A filterable 2D texture entry at `binding`, read by the fragment stage
/// (also the viewer's own image pipeline's).
pub fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// A uniform buffer entry at `binding`, seen by `visibility`.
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

impl Layouts {
    /// The five layouts on `device`.
    pub(super) fn new(device: &wgpu::Device) -> Layouts {
        let vs_fs = wgpu::ShaderStages::VERTEX_FRAGMENT;
        let main = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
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
        let globals = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sylva globals"),
            entries: &[uniform_entry(0, vs_fs)],
        });
        let material = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sylva material"),
            entries: &[uniform_entry(0, vs_fs)],
        });
        let skin = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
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
        let surface = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sylva surface textures"),
            entries: &[
                texture_entry(0),
                texture_entry(1),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        Layouts {
            main,
            globals,
            material,
            skin,
            surface,
        }
    }

    /// Group 0 of the lit and unlit pipelines: `globals`, `shadow`'s view and `sampler`.
    pub(super) fn main_bind(
        &self,
        device: &wgpu::Device,
        globals: &wgpu::Buffer,
        shadow: &ShadowMap,
        sampler: &wgpu::Sampler,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sylva globals + shadow"),
            layout: &self.main,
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
}

/// A pipeline layout named `label` with these groups (`None`: a group the pipeline does not use).
fn pipeline_layout(
    device: &wgpu::Device,
    label: &str,
    groups: &[Option<&wgpu::BindGroupLayout>],
) -> wgpu::PipelineLayout {
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: groups,
        immediate_size: 0,
    })
}

/// What a pipeline's fragment stage writes into the colour attachment.
#[derive(Clone, Copy)]
pub(super) struct ColorOutput {
    /// The fragment shader's entry point.
    pub(super) entry: &'static str,
    /// The colour attachment's format.
    pub(super) format: wgpu::TextureFormat,
    /// How it blends (`None`: replaces).
    pub(super) blend: Option<wgpu::BlendState>,
    /// Which channels it writes (none for a depth-only pass over a colour target).
    pub(super) writes: wgpu::ColorWrites,
}

/// A pipeline's fragment stage.
#[derive(Clone, Copy)]
pub(super) enum Fragment {
    /// None: depth only.
    DepthOnly,
    /// An entry point that only discards (alpha-tested depth, no colour attachment).
    Cutout(&'static str),
    /// An entry point writing the colour attachment.
    Color(ColorOutput),
}

/// Everything that tells one of the renderer's pipelines from another.
#[derive(Clone, Copy)]
pub(super) struct PipelineDesc<'a> {
    /// Debug label.
    pub(super) label: &'static str,
    /// The module holding both entry points.
    pub(super) shader: &'a wgpu::ShaderModule,
    /// Its bind group layouts.
    pub(super) layout: &'a wgpu::PipelineLayout,
    /// The vertex shader's entry point.
    pub(super) vertex_entry: &'static str,
    /// The vertex (or instance) buffers it reads.
    pub(super) vertex_buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    /// Triangles or lines.
    pub(super) topology: wgpu::PrimitiveTopology,
    /// Which faces are culled (front faces wind counter-clockwise).
    pub(super) cull_mode: Option<wgpu::Face>,
    /// The depth attachment's format.
    pub(super) depth_format: wgpu::TextureFormat,
    /// Whether it writes depth.
    pub(super) depth_write: bool,
    /// Which fragments pass the depth test.
    pub(super) depth_compare: wgpu::CompareFunction,
    /// The depth bias it adds (the shadow pass's slope bias).
    pub(super) depth_bias: wgpu::DepthBiasState,
    /// The fragment stage and its colour target.
    pub(super) fragment: Fragment,
    /// Samples per pixel of its attachments.
    pub(super) sample_count: u32,
}

/// The render pipeline `desc` describes.
pub(super) fn build_pipeline(
    device: &wgpu::Device,
    desc: &PipelineDesc<'_>,
) -> wgpu::RenderPipeline {
    let targets;
    let stage = |entry, targets| wgpu::FragmentState {
        module: desc.shader,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        targets,
    };
    let fragment = match desc.fragment {
        Fragment::Color(c) => {
            targets = [Some(wgpu::ColorTargetState {
                format: c.format,
                blend: c.blend,
                write_mask: c.writes,
            })];
            Some(stage(c.entry, &targets[..]))
        }
        Fragment::Cutout(entry) => Some(stage(entry, &[])),
        Fragment::DepthOnly => None,
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(desc.label),
        layout: Some(desc.layout),
        vertex: wgpu::VertexState {
            module: desc.shader,
            entry_point: Some(desc.vertex_entry),
            compilation_options: Default::default(),
            buffers: desc.vertex_buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology: desc.topology,
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: desc.cull_mode,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: desc.depth_format,
            depth_write_enabled: Some(desc.depth_write),
            depth_compare: Some(desc.depth_compare),
            stencil: Default::default(),
            bias: desc.depth_bias,
        }),
        multisample: wgpu::MultisampleState {
            count: desc.sample_count,
            mask: !0,
            alpha_to_coverage_enabled: false,
        },
        fragment,
        multiview_mask: None,
        cache: None,
    })
}

/// Every pipeline the renderer draws with.
pub(super) struct Pipelines {
    /// Lambert bark, back faces culled, over the depth pre-pass.
    pub(super) bark: wgpu::RenderPipeline,
    /// Double-sided Phong leaves over the depth pre-pass.
    pub(super) leaves: wgpu::RenderPipeline,
    /// Bark writing its own depth (no pre-pass).
    pub(super) bark_direct: wgpu::RenderPipeline,
    /// Leaves writing their own depth (no pre-pass).
    pub(super) leaves_direct: wgpu::RenderPipeline,
    /// The ground quad.
    pub(super) ground: wgpu::RenderPipeline,
    /// Unlit line segments.
    pub(super) lines: wgpu::RenderPipeline,
    /// Unlit points (instanced quads).
    pub(super) points: wgpu::RenderPipeline,
    /// The trees' depth alone.
    pub(super) prepass: wgpu::RenderPipeline,
    /// The trees' depth from the sun into the shadow map.
    pub(super) shadow: wgpu::RenderPipeline,
    /// Textured, normal-mapped bark over the depth pre-pass.
    pub(super) bark_textured: wgpu::RenderPipeline,
    /// Textured bark writing its own depth.
    pub(super) bark_textured_direct: wgpu::RenderPipeline,
    /// Alpha-tested leaf cards over the depth pre-pass.
    pub(super) leaves_textured: wgpu::RenderPipeline,
    /// Alpha-tested leaf cards writing their own depth.
    pub(super) leaves_textured_direct: wgpu::RenderPipeline,
    /// The alpha-tested leaves' depth alone.
    pub(super) prepass_cutout: wgpu::RenderPipeline,
    /// The alpha-tested leaves' depth from the sun (card-shaped shadows).
    pub(super) shadow_cutout: wgpu::RenderPipeline,
}

impl Pipelines {
    /// The pipelines for colour targets of `format` at `sample_count` samples.
    pub(super) fn new(
        device: &wgpu::Device,
        layouts: &Layouts,
        format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Pipelines {
        use wgpu::CompareFunction::{Less, LessEqual};
        use wgpu::PrimitiveTopology::{LineList, TriangleList};
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sylva shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../shader.wgsl").into()),
        });
        let (main, material, skin) = (&layouts.main, &layouts.material, &layouts.skin);
        let mesh_pl = pipeline_layout(
            device,
            "sylva mesh layout",
            &[Some(main), Some(material), Some(skin)],
        );
        let ground_pl =
            pipeline_layout(device, "sylva ground layout", &[Some(main), Some(material)]);
        let shadow_pl = pipeline_layout(
            device,
            "sylva shadow layout",
            &[Some(&layouts.globals), None, Some(skin)],
        );
        let unlit_pl = pipeline_layout(device, "sylva unlit layout", &[Some(main)]);
        let surface = &layouts.surface;
        let textured_pl = pipeline_layout(
            device,
            "sylva textured layout",
            &[Some(main), Some(material), Some(skin), Some(surface)],
        );
        let shadow_cutout_pl = pipeline_layout(
            device,
            "sylva shadow cutout layout",
            &[Some(&layouts.globals), None, Some(skin), Some(surface)],
        );
        let mesh_buffers = [Some(MeshVertex::LAYOUT)];
        let textured_buffers = [Some(MeshVertex::LAYOUT), Some(SurfaceVertex::LAYOUT)];
        let line_buffers = [Some(LineVertex::LAYOUT)];
        let point_buffers = [Some(PointInstance::LAYOUT)];
        let shaded = ColorOutput {
            entry: "mesh_fs",
            format,
            blend: None,
            writes: wgpu::ColorWrites::ALL,
        };
        // Bark over the depth pre-pass; the others change what differs.
        let bark = PipelineDesc {
            label: "sylva bark",
            shader: &shader,
            layout: &mesh_pl,
            vertex_entry: "mesh_vs",
            vertex_buffers: &mesh_buffers,
            topology: TriangleList,
            cull_mode: Some(wgpu::Face::Back),
            depth_format: DEPTH_FORMAT,
            depth_write: false,
            depth_compare: LessEqual,
            depth_bias: Default::default(),
            fragment: Fragment::Color(shaded),
            sample_count,
        };
        let lines = PipelineDesc {
            label: "sylva lines",
            layout: &unlit_pl,
            vertex_entry: "line_vs",
            vertex_buffers: &line_buffers,
            topology: LineList,
            cull_mode: None,
            depth_write: true,
            fragment: Fragment::Color(ColorOutput {
                entry: "color_fs",
                ..shaded
            }),
            ..bark
        };
        let prepass = PipelineDesc {
            label: "sylva depth pre-pass",
            vertex_entry: "prepass_vs",
            cull_mode: None,
            depth_write: true,
            depth_compare: Less,
            fragment: Fragment::Color(ColorOutput {
                entry: "depth_fs",
                writes: wgpu::ColorWrites::empty(),
                ..shaded
            }),
            ..bark
        };
        let shadow = PipelineDesc {
            label: "sylva shadow",
            layout: &shadow_pl,
            vertex_entry: "shadow_vs",
            cull_mode: None,
            depth_format: SHADOW_FORMAT,
            depth_write: true,
            depth_compare: LessEqual,
            depth_bias: wgpu::DepthBiasState {
                constant: 0,
                slope_scale: 1.5,
                clamp: 0.0,
            },
            fragment: Fragment::DepthOnly,
            sample_count: 1,
            ..bark
        };
        let bark_textured = PipelineDesc {
            label: "sylva textured bark",
            layout: &textured_pl,
            vertex_entry: "mesh_tex_vs",
            vertex_buffers: &textured_buffers,
            fragment: Fragment::Color(ColorOutput {
                entry: "bark_tex_fs",
                ..shaded
            }),
            ..bark
        };
        let leaves_textured = PipelineDesc {
            label: "sylva textured leaves",
            cull_mode: None,
            fragment: Fragment::Color(ColorOutput {
                entry: "leaf_tex_fs",
                ..shaded
            }),
            ..bark_textured
        };
        let build = |desc: PipelineDesc<'_>| build_pipeline(device, &desc);
        Pipelines {
            bark: build(bark),
            leaves: build(PipelineDesc {
                label: "sylva leaves",
                cull_mode: None,
                ..bark
            }),
            bark_direct: build(PipelineDesc {
                label: "sylva bark (no pre-pass)",
                depth_write: true,
                depth_compare: Less,
                ..bark
            }),
            leaves_direct: build(PipelineDesc {
                label: "sylva leaves (no pre-pass)",
                cull_mode: None,
                depth_write: true,
                depth_compare: Less,
                ..bark
            }),
            ground: build(PipelineDesc {
                label: "sylva ground",
                layout: &ground_pl,
                vertex_entry: "ground_vs",
                vertex_buffers: &[],
                cull_mode: None,
                depth_write: true,
                depth_compare: Less,
                ..bark
            }),
            lines: build(lines),
            points: build(PipelineDesc {
                label: "sylva points",
                vertex_entry: "point_vs",
                vertex_buffers: &point_buffers,
                topology: TriangleList,
                ..lines
            }),
            prepass: build(prepass),
            shadow: build(shadow),
            bark_textured: build(bark_textured),
            bark_textured_direct: build(PipelineDesc {
                label: "sylva textured bark (no pre-pass)",
                depth_write: true,
                depth_compare: Less,
                ..bark_textured
            }),
            leaves_textured: build(leaves_textured),
            leaves_textured_direct: build(PipelineDesc {
                label: "sylva textured leaves (no pre-pass)",
                depth_write: true,
                depth_compare: Less,
                ..leaves_textured
            }),
            prepass_cutout: build(PipelineDesc {
                label: "sylva depth pre-pass (alpha-tested)",
                layout: &textured_pl,
                vertex_entry: "mesh_tex_vs",
                vertex_buffers: &textured_buffers,
                fragment: Fragment::Color(ColorOutput {
                    entry: "cutout_fs",
                    writes: wgpu::ColorWrites::empty(),
                    ..shaded
                }),
                ..prepass
            }),
            shadow_cutout: build(PipelineDesc {
                label: "sylva shadow (alpha-tested)",
                layout: &shadow_cutout_pl,
                vertex_entry: "shadow_tex_vs",
                vertex_buffers: &textured_buffers,
                fragment: Fragment::Cutout("shadow_cutout_fs"),
                ..shadow
            }),
        }
    }
}
