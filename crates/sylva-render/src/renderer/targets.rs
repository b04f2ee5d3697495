//! Where a frame is drawn: the multisampled colour and depth attachments,
//! a colour texture a window can show, and the sun's shadow map.

use super::{DEPTH_FORMAT, SHADOW_FORMAT};

/// The multisampled colour and depth attachments of a given size.
pub struct Targets {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    pub(super) msaa: Option<wgpu::TextureView>,
    pub(super) depth: wgpu::TextureView,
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

/// The sun's depth map, `size` texels square, sampled by the main pass.
pub(super) struct ShadowMap {
    /// Its side, texels.
    pub(super) size: u32,
    /// The view drawn by the shadow pass and sampled by the main pass.
    pub(super) view: wgpu::TextureView,
}

impl ShadowMap {
    /// A `size` x `size` shadow map.
    pub(super) fn new(device: &wgpu::Device, size: u32) -> ShadowMap {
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
        ShadowMap {
            size,
            view: tex.create_view(&wgpu::TextureViewDescriptor::default()),
        }
    }
}
