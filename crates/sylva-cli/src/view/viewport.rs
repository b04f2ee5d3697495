//! The 3D view inside the window: `sylva-render`'s [`Renderer`] drawing,
//! with eframe's own wgpu device and queue, into an offscreen 4x MSAA sRGB
//! texture that egui shows as an image. The texture is registered with egui
//! through a plain `Rgba8Unorm` view of the same memory, since egui's shader
//! treats texels as gamma-encoded: the bytes the sRGB pass wrote are shown
//! as they are, so the colours match `sylva render`'s PNGs exactly.

use eframe::egui;
use eframe::egui_wgpu::RenderState;
use eframe::wgpu;
use sylva::scene::{Camera, LineBatch, SceneSpec};
use sylva::sim::Pose;
use sylva_render::{Frame, RenderError, Renderer, SceneGpu, Targets, OFFSCREEN_SAMPLES};

/// The colour format the 3D view renders in.
pub const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

struct Target {
    width: u32,
    height: u32,
    targets: Targets,
    // Kept alive while egui samples it.
    _texture: wgpu::Texture,
    srgb_view: wgpu::TextureView,
    /// The view egui samples (registered with its renderer; kept alive here).
    _unorm_view: wgpu::TextureView,
}

/// The 3D view's GPU state: renderer, target and the uploaded scene.
pub struct Viewport {
    renderer: Renderer,
    target: Option<Target>,
    texture_id: Option<egui::TextureId>,
    /// The scene's drawables on the GPU.
    pub scene: Option<SceneGpu>,
    /// The joints of the uploaded tree (its first skeleton's nodes).
    pub joints: usize,
}

impl Viewport {
    /// A renderer on eframe's device.
    pub fn new(rs: &RenderState) -> Viewport {
        Viewport {
            renderer: Renderer::new(&rs.device, VIEW_FORMAT, OFFSCREEN_SAMPLES),
            target: None,
            texture_id: None,
            scene: None,
            joints: 0,
        }
    }

    /// The egui texture showing the view, once drawn.
    pub fn texture_id(&self) -> Option<egui::TextureId> {
        self.texture_id
    }

    /// Size of the target, pixels.
    pub fn size(&self) -> Option<(u32, u32)> {
        self.target.as_ref().map(|t| (t.width, t.height))
    }

    /// Makes the target `width` x `height` pixels (clamped to the device's
    /// limit); returns true when it was (re)made.
    pub fn ensure_size(&mut self, rs: &RenderState, width: u32, height: u32) -> bool {
        let max = rs.device.limits().max_texture_dimension_2d;
        let (width, height) = (width.clamp(1, max), height.clamp(1, max));
        if self
            .target
            .as_ref()
            .is_some_and(|t| t.width == width && t.height == height)
        {
            return false;
        }
        let device = &rs.device;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sylva view"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: VIEW_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[wgpu::TextureFormat::Rgba8Unorm],
        });
        let srgb_view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let unorm_view = texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(wgpu::TextureFormat::Rgba8Unorm),
            ..Default::default()
        });
        let targets = Targets::new(device, VIEW_FORMAT, OFFSCREEN_SAMPLES, width, height);
        {
            let mut r = rs.renderer.write();
            match self.texture_id {
                Some(id) => r.update_egui_texture_from_wgpu_texture(
                    device,
                    &unorm_view,
                    wgpu::FilterMode::Linear,
                    id,
                ),
                None => {
                    self.texture_id = Some(r.register_native_texture(
                        device,
                        &unorm_view,
                        wgpu::FilterMode::Linear,
                    ))
                }
            }
        }
        self.target = Some(Target {
            width,
            height,
            targets,
            _texture: texture,
            srgb_view,
            _unorm_view: unorm_view,
        });
        true
    }

    /// Uploads a new scene (the old one is dropped).
    pub fn upload(
        &mut self,
        rs: &RenderState,
        content: &sylva::scene::SceneContent,
        joints: usize,
    ) -> Result<(), RenderError> {
        let joints = joints.max(1);
        self.scene = Some(SceneGpu::new(
            &self.renderer,
            &rs.device,
            &rs.queue,
            content,
            joints,
        )?);
        self.joints = joints;
        Ok(())
    }

    /// Replaces the lines (the skeleton in the wind).
    pub fn set_lines(&mut self, rs: &RenderState, lines: &[LineBatch]) {
        if let Some(s) = &mut self.scene {
            s.set_lines(&rs.device, &rs.queue, lines);
        }
    }

    /// Uploads the tree's pose: the only per-frame upload of a mesh in the wind.
    pub fn set_pose(&mut self, rs: &RenderState, pose: &Pose) -> Result<(), RenderError> {
        match &mut self.scene {
            Some(s) => s.set_pose(&rs.queue, pose),
            None => Ok(()),
        }
    }

    /// Draws the scene through `camera` into the target and submits it.
    pub fn draw(&mut self, rs: &RenderState, spec: &SceneSpec, camera: Camera) {
        let (Some(target), Some(scene)) = (&self.target, &self.scene) else {
            return;
        };
        let trees: Vec<_> = scene.tree.iter().collect();
        let frame = Frame {
            camera,
            world: &spec.world,
            materials: &spec.materials,
            trees: &trees,
            lines: &[&scene.lines],
            points: &[&scene.points],
        };
        let mut enc = rs
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sylva view"),
            });
        self.renderer.render(
            &rs.device,
            &rs.queue,
            &mut enc,
            &target.targets,
            &target.srgb_view,
            &frame,
        );
        rs.queue.submit([enc.finish()]);
    }
}
