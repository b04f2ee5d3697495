//! Offscreen rendering: a [`Renderer`] drawing into its own sRGB texture,
//! read back into an RGBA image (for PNG files, tests and animations).

use crate::renderer::{Frame, Renderer, TextureTarget};
use crate::{Gpu, RenderError};

/// The colour format of offscreen images (sRGB: stored bytes are display colour).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The most pixels of one offscreen image (8K UHD: about 1.3 GB of targets at 4x MSAA).
pub const MAX_PIXELS: u64 = 7680 * 4320;
/// Samples per pixel of offscreen renders (4x MSAA).
pub const OFFSCREEN_SAMPLES: u32 = 4;

/// A renderer with an offscreen target of a fixed size and a readback buffer.
pub struct Offscreen {
    /// The renderer (upload trees, lines and points with it).
    pub renderer: Renderer,
    target: TextureTarget,
    readback: wgpu::Buffer,
    padded_row: u32,
}

impl Offscreen {
    /// An offscreen target of `width` x `height` pixels ([`OFFSCREEN_FORMAT`]).
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> Result<Offscreen, RenderError> {
        Self::with_format(gpu, width, height, OFFSCREEN_FORMAT)
    }

    /// An offscreen target of another 4-byte RGBA format (e.g. `Rgba8Unorm`,
    /// as a window surface without sRGB would be); images read back as they are stored.
    pub fn with_format(
        gpu: &Gpu,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Offscreen, RenderError> {
        Self::with_samples(gpu, width, height, format, OFFSCREEN_SAMPLES)
    }

    /// An offscreen target with `samples` per pixel (1 or 4).
    pub fn with_samples(
        gpu: &Gpu,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Result<Offscreen, RenderError> {
        if samples != 1 && samples != 4 {
            return Err(RenderError::Gpu(format!(
                "{samples} samples per pixel: expected 1 or 4"
            )));
        }
        if !matches!(
            format,
            wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Rgba8UnormSrgb
        ) {
            return Err(RenderError::Gpu(format!(
                "offscreen images are Rgba8Unorm or Rgba8UnormSrgb, not {format:?}"
            )));
        }
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Size { width, height, max });
        }
        if width as u64 * height as u64 > MAX_PIXELS {
            return Err(RenderError::TooManyPixels {
                width,
                height,
                limit: MAX_PIXELS,
            });
        }
        let device = &gpu.device;
        let renderer = Renderer::new(device, format, samples);
        let target = TextureTarget::new(device, format, samples, width, height);
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded_row = (width * 4).div_ceil(align) * align;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sylva readback"),
            size: padded_row as u64 * height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Offscreen {
            renderer,
            target,
            readback,
            padded_row,
        })
    }

    /// The colour target (its texture holds the last frame).
    pub fn target(&self) -> &TextureTarget {
        &self.target
    }

    /// Width and height, pixels.
    pub fn size(&self) -> (u32, u32) {
        self.target.size()
    }

    /// A command encoder holding the passes that draw `frame` into the target.
    fn encode(&mut self, gpu: &Gpu, frame: &Frame<'_>) -> wgpu::CommandEncoder {
        let mut enc = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sylva frame"),
            });
        self.renderer
            .render_to(&gpu.device, &gpu.queue, &mut enc, &self.target, frame);
        enc
    }

    /// Draws `frame` and waits for the GPU, without reading the image back (for timing).
    pub fn draw(&mut self, gpu: &Gpu, frame: &Frame<'_>) -> Result<(), RenderError> {
        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let enc = self.encode(gpu, frame);
        gpu.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(e.to_string()));
        }
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        Ok(())
    }

    /// Draws `frame` and reads it back as an RGBA image (display-encoded sRGB).
    pub fn render(
        &mut self,
        gpu: &Gpu,
        frame: &Frame<'_>,
    ) -> Result<image::RgbaImage, RenderError> {
        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let (w, h) = self.size();
        let mut enc = self.encode(gpu, frame);
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.target.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        gpu.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(e.to_string()));
        }
        let slice = self.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Gpu(e.to_string()))?
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let mut pixels = Vec::with_capacity((w * h * 4) as usize);
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            for row in data.chunks_exact(self.padded_row as usize) {
                pixels.extend_from_slice(&row[..(w * 4) as usize]);
            }
        }
        self.readback.unmap();
        image::RgbaImage::from_raw(w, h, pixels)
            .ok_or_else(|| RenderError::Gpu("readback has the wrong size".into()))
    }
}
