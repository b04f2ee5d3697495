//! The 3D view inside the window: `sylva-render`'s [`Renderer`] drawing,
//! with eframe's own wgpu device and queue, into a 4x MSAA sRGB
//! [`TextureTarget`] that egui shows as an image. The texture is registered
//! with egui through its plain `Rgba8Unorm` sample view, since egui's shader
//! treats texels as gamma-encoded: the bytes the sRGB pass wrote are shown
//! as they are, so the colours match `sylva render`'s PNGs exactly.
//!
//! A frame of the 3D view is recorded by an egui paint callback into eframe's
//! own command encoder, ahead of egui's pass that samples the texture: one
//! submit per frame instead of two (a submit is the dearest call a frame makes
//! on the UI thread after presenting).

use eframe::egui;
use eframe::egui_wgpu::{self, RenderState};
use eframe::wgpu;
use std::sync::{Arc, Mutex, MutexGuard};
use sylva::scene::{Camera, LineBatch, SceneSpec};
use sylva::sim::Pose;
use sylva_render::{Frame, RenderError, Renderer, SceneGpu, TextureTarget, OFFSCREEN_SAMPLES};

/// The colour format the 3D view renders in.
pub const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The format egui samples the 3D view's texture as.
const SAMPLE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// What drawing a frame needs, shared with the paint callback.
struct Gpu {
    renderer: Renderer,
    target: Option<TextureTarget>,
    /// The scene's drawables on the GPU.
    scene: Option<SceneGpu>,
    /// UI-thread CPU seconds spent recording frames since the last `take_draw_cpu`.
    draw_cpu: f64,
}

/// Takes the shared state. Only the UI thread takes it (in `Viewport`'s
/// methods, and in the paint callback eframe runs on the same thread), so it
/// is never contended.
fn lock(gpu: &Mutex<Gpu>) -> MutexGuard<'_, Gpu> {
    gpu.lock().unwrap_or_else(|e| e.into_inner())
}

/// The 3D view's GPU state: renderer, target and the uploaded scene.
pub struct Viewport {
    gpu: Arc<Mutex<Gpu>>,
    texture_id: Option<egui::TextureId>,
    /// The joints of the uploaded tree (its first skeleton's nodes).
    pub joints: usize,
}

impl Viewport {
    /// A renderer on eframe's device.
    pub fn new(rs: &RenderState) -> Viewport {
        Viewport {
            gpu: Arc::new(Mutex::new(Gpu {
                renderer: Renderer::new(&rs.device, VIEW_FORMAT, OFFSCREEN_SAMPLES),
                target: None,
                scene: None,
                draw_cpu: 0.0,
            })),
            texture_id: None,
            joints: 0,
        }
    }

    fn gpu(&self) -> MutexGuard<'_, Gpu> {
        lock(&self.gpu)
    }

    /// The egui texture showing the view, once drawn.
    pub fn texture_id(&self) -> Option<egui::TextureId> {
        self.texture_id
    }

    /// Size of the target, pixels.
    pub fn size(&self) -> Option<(u32, u32)> {
        self.gpu().target.as_ref().map(TextureTarget::size)
    }

    /// Makes the target `width` x `height` pixels (clamped to the device's
    /// limit); returns true when it was (re)made.
    pub fn ensure_size(&mut self, rs: &RenderState, width: u32, height: u32) -> bool {
        let max = rs.device.limits().max_texture_dimension_2d;
        let (width, height) = (width.clamp(1, max), height.clamp(1, max));
        let device = &rs.device;
        let mut gpu = lock(&self.gpu);
        let made = match &mut gpu.target {
            Some(t) => t.ensure_size(device, width, height),
            None => {
                gpu.target = Some(TextureTarget::with_sample_format(
                    device,
                    VIEW_FORMAT,
                    SAMPLE_FORMAT,
                    OFFSCREEN_SAMPLES,
                    width,
                    height,
                ));
                true
            }
        };
        let Some(target) = gpu.target.as_ref().filter(|_| made) else {
            return false;
        };
        let view = &target.sample_view;
        let mut r = rs.renderer.write();
        match self.texture_id {
            Some(id) => {
                r.update_egui_texture_from_wgpu_texture(device, view, wgpu::FilterMode::Linear, id)
            }
            None => {
                self.texture_id =
                    Some(r.register_native_texture(device, view, wgpu::FilterMode::Linear))
            }
        }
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
        let mut guard = lock(&self.gpu);
        let gpu = &mut *guard;
        gpu.scene = Some(SceneGpu::new(
            &gpu.renderer,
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
        if let Some(s) = &mut self.gpu().scene {
            s.set_lines(&rs.device, &rs.queue, lines);
        }
    }

    /// Uploads the tree's pose: the only per-frame upload of a mesh in the wind.
    pub fn set_pose(&mut self, rs: &RenderState, pose: &Pose) -> Result<(), RenderError> {
        match &mut self.gpu().scene {
            Some(s) => s.set_pose(&rs.queue, pose),
            None => Ok(()),
        }
    }

    /// UI-thread CPU seconds spent recording frames since the last call.
    pub fn take_draw_cpu(&self) -> f64 {
        std::mem::take(&mut self.gpu().draw_cpu)
    }

    /// Draws the scene through `camera` into the target during this egui
    /// frame's paint: adds to `painter` a callback that records the frame
    /// into eframe's encoder before egui's pass samples the texture.
    pub fn draw(&self, painter: &egui::Painter, rect: egui::Rect, spec: SceneSpec, camera: Camera) {
        let draw = Draw {
            gpu: self.gpu.clone(),
            spec,
            camera,
        };
        painter.add(egui_wgpu::Callback::new_paint_callback(rect, draw));
    }
}

/// One frame of the 3D view, recorded in [`egui_wgpu::CallbackTrait::prepare`].
struct Draw {
    gpu: Arc<Mutex<Gpu>>,
    spec: SceneSpec,
    camera: Camera,
}

impl egui_wgpu::CallbackTrait for Draw {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        _resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let c0 = super::stats::thread_cpu_seconds();
        let mut gpu = lock(&self.gpu);
        let Gpu {
            renderer,
            target,
            scene,
            draw_cpu,
        } = &mut *gpu;
        if let (Some(target), Some(scene)) = (target, scene) {
            let trees: Vec<_> = scene.tree.iter().collect();
            let frame = Frame {
                camera: self.camera,
                world: &self.spec.world,
                materials: &self.spec.materials,
                trees: &trees,
                lines: &[&scene.lines],
                points: &[&scene.points],
            };
            renderer.render_to(device, queue, encoder, target, &frame);
        }
        *draw_cpu += super::stats::thread_cpu_seconds() - c0;
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        _pass: &mut wgpu::RenderPass<'static>,
        _resources: &egui_wgpu::CallbackResources,
    ) {
        // Everything was recorded in `prepare`; egui's image shows the result.
    }
}
