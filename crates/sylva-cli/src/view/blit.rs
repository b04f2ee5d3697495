//! The 3D view's last finished image, drawn into a wgpu window
//! (`--window-renderer wgpu`) by a pipeline of our own inside egui's render
//! pass (an `egui_wgpu` paint callback). An OpenGL window, the default,
//! shows it as an egui texture: egui's GL shader has no such branches.
//!
//! Why not an egui texture: egui's fragment shader carries its optional
//! paths (software bilinear filtering with wrap modes, dithering) behind
//! uniform branches, and a software rasteriser such as llvmpipe runs every
//! path of a branch under a lane mask. Measured here (llvmpipe, 1280 x 800,
//! panel hidden, nothing else drawn): the window took 83 ms a frame with the
//! image as an egui texture, 51 ms with only a flat egui rectangle in its
//! place and 9 ms with nothing; this one texture read per pixel, no
//! blending, costs a few milliseconds. On a GPU either is free.

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu, CallbackResources, CallbackTrait, RenderState};

const SHADER: &str = r#"
@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var linear: sampler;

struct Out {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

// One triangle over the whole viewport (the view's rectangle).
@vertex
fn vs(@builtin(vertex_index) i: u32) -> Out {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: Out;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

@fragment
fn fs(in: Out) -> @location(0) vec4<f32> {
    return textureSample(image, linear, in.uv);
}
"#;

/// The GPU side, kept in egui's callback resources.
struct Resources {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    /// The image's format: sRGB-encoded texels read as they are into a
    /// non-sRGB window, or decoded and re-encoded by an sRGB one.
    format: wgpu::TextureFormat,
    /// The image's texture and its size, once a frame has arrived.
    image: Option<(wgpu::Texture, wgpu::BindGroup, (u32, u32))>,
}

/// Puts the pipeline into `rs`'s callback resources (once per window).
pub fn install(rs: &RenderState) {
    let device = &rs.device;
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("sylva view image"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("sylva view image"),
        entries: &[
            sylva_render::texture_entry(0),
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("sylva view image"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("sylva view image"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        // eframe's render pass: one sample (NativeOptions::multisampling is
        // left at 0), no depth.
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: rs.target_format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("sylva view image"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let format = if rs.target_format.is_srgb() {
        wgpu::TextureFormat::Rgba8UnormSrgb
    } else {
        wgpu::TextureFormat::Rgba8Unorm
    };
    rs.renderer.write().callback_resources.insert(Resources {
        pipeline,
        layout,
        sampler,
        format,
        image: None,
    });
}

/// Writes a finished frame (`size` pixels, RGBA, display sRGB, rows top to
/// bottom) into the image texture, made anew when the size changes. False
/// (and nothing written) for an empty or mis-sized frame, or before
/// [`install`].
pub fn upload(rs: &RenderState, size: (u32, u32), pixels: &[u8]) -> bool {
    let (w, h) = size;
    if w == 0 || h == 0 || pixels.len() != 4 * w as usize * h as usize {
        return false;
    }
    let mut renderer = rs.renderer.write();
    let Some(res) = renderer.callback_resources.get_mut::<Resources>() else {
        return false;
    };
    if res.image.as_ref().is_none_or(|i| i.2 != size) {
        let texture = rs.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sylva view image"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: res.format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let bind = rs.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sylva view image"),
            layout: &res.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&res.sampler),
                },
            ],
        });
        res.image = Some((texture, bind, size));
    }
    let Some((texture, _, _)) = &res.image else {
        return false;
    };
    rs.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        pixels,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * w),
            rows_per_image: Some(h),
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    true
}

/// The paint callback: the image stretched over `rect`.
pub fn paint(rect: egui::Rect) -> egui::PaintCallback {
    egui_wgpu::Callback::new_paint_callback(rect, Draw)
}

struct Draw;

impl CallbackTrait for Draw {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(res) = resources.get::<Resources>() else {
            return;
        };
        let Some((_, bind, _)) = &res.image else {
            return;
        };
        pass.set_pipeline(&res.pipeline);
        pass.set_bind_group(0, bind, &[]);
        pass.draw(0..3, 0..1);
    }
}
