//! The 3D view, drawn on its own thread with its own wgpu device and queue,
//! so the UI never waits for it: on one queue the window's submission waits
//! behind a slow 3D frame. The UI hands over what to draw (the newest
//! request wins); the thread uploads the scene, draws into a 4x MSAA sRGB
//! target, reads the pixels back and publishes the finished image, which
//! the window shows until the next one is ready. A slow frame lowers the
//! resolution by itself (down to [`MIN_SCALE`]); a fast one raises it again.
//! When even the lowest resolution is slow the frame is bound by its
//! vertices, which [`Finished::vertex_bound`] says so the caller can lower
//! the mesh's detail.

use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};
use sylva::scene::{Camera, LineBatch, SceneContent, SceneSpec};
use sylva::sim::Pose;
use sylva_render::{
    Frame, Gpu, GpuTextures, GpuTree, RenderError, Renderer, SceneGpu, TextureTarget,
    OFFSCREEN_SAMPLES,
};

/// The colour format of the 3D view (sRGB: the stored bytes are display colour).
pub const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// A frame slower than this lowers the resolution.
pub const SLOW_FRAME: Duration = Duration::from_millis(250);
/// A frame faster than this raises the resolution again (up to the asked one).
pub const FAST_FRAME: Duration = Duration::from_millis(80);
/// The lowest resolution, as a fraction of the view's pixels in each direction.
pub const MIN_SCALE: f32 = 0.25;

/// A scene to show: what the worker built, for the renderer.
pub struct Scene {
    /// The build it comes from (the UI's job id).
    pub id: u64,
    /// World, materials (the camera comes with each request).
    pub spec: SceneSpec,
    /// Lines, points and mesh at rest.
    pub content: Arc<SceneContent>,
    /// Joints of the skinned mesh (its skeleton's nodes).
    pub joints: usize,
    /// Its levels of detail, when asked for.
    pub lods: Option<Arc<super::worker::Lods>>,
    /// The height of what is drawn (the levels switch by its size on screen).
    pub height: f32,
}

/// How the tree moves now.
#[derive(Clone)]
pub enum Moved {
    /// At rest.
    Rest,
    /// The skinned tree's pose, and its version (bumped at each new pose).
    Pose(Arc<Pose>, u64),
    /// The skeletons as lines, and their version.
    Lines(Arc<Vec<LineBatch>>, u64),
}

/// What to draw.
#[derive(Clone)]
pub struct Request {
    /// The scene.
    pub scene: Arc<Scene>,
    /// The camera.
    pub camera: Camera,
    /// The wind's state.
    pub moved: Moved,
    /// The view's size in pixels at full resolution.
    pub size: (u32, u32),
    /// The most resolution wanted, a fraction in each direction (the panel's setting).
    pub max_scale: f32,
    /// Also draw this frame at full size and write it here as a PNG.
    pub export: Option<PathBuf>,
}

/// A finished frame.
pub struct Finished {
    /// RGBA pixels, display sRGB, rows top to bottom.
    pub pixels: Vec<u8>,
    /// Their width and height.
    pub size: (u32, u32),
    /// The scene drawn.
    pub scene_id: u64,
    /// Time the frame took to draw and read back.
    pub frame_time: Duration,
    /// The resolution drawn, as a fraction of the asked size.
    pub scale: f32,
    /// Slow even at the lowest resolution: the vertices are the cost.
    pub vertex_bound: bool,
    /// The level of detail drawn (0 the full mesh, the last the
    /// impostor), when the scene has levels.
    pub level: Option<usize>,
    /// What an export asked with the request gave.
    pub export: Option<Result<PathBuf, String>>,
}

struct Shared {
    request: Mutex<(u64, Option<Request>, bool)>,
    wake: Condvar,
    done: Mutex<Option<Finished>>,
    error: Mutex<Option<String>>,
    adapter: Mutex<Option<String>>,
}

/// The 3D view's thread.
pub struct RenderThread {
    shared: Arc<Shared>,
    handle: Option<std::thread::JoinHandle<()>>,
    version: u64,
}

impl RenderThread {
    /// Starts the thread, which opens its own device (as `sylva render`
    /// does: `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` pick one); `wake()` runs
    /// after each finished frame.
    pub fn start(wake: impl Fn() + Send + 'static) -> RenderThread {
        let shared = Arc::new(Shared {
            request: Mutex::new((0, None, false)),
            wake: Condvar::new(),
            done: Mutex::new(None),
            error: Mutex::new(None),
            adapter: Mutex::new(None),
        });
        let s = shared.clone();
        let handle = std::thread::Builder::new()
            .name("sylva-view-3d".into())
            .spawn(move || {
                // Before the device opens: a software adapter's threads inherit it.
                super::stats::lower_priority();
                match Gpu::new() {
                    Ok(gpu) => {
                        *lock(&s.adapter) = Some(gpu.adapter_description());
                        render_loop(gpu, &s, wake)
                    }
                    Err(e) => {
                        *lock(&s.error) = Some(format!("3D view: {e}"));
                        wake();
                    }
                }
            })
            .ok();
        if handle.is_none() {
            *lock(&shared.error) = Some("the 3D view's thread could not start".into());
        }
        RenderThread {
            shared,
            handle,
            version: 0,
        }
    }

    /// Asks for a frame (replacing any request not yet started; a PNG that
    /// request asked for goes with this one, so a moving tree's next frame
    /// never drops it).
    pub fn request(&mut self, mut r: Request) {
        self.version += 1;
        let mut q = lock(&self.shared.request);
        if r.export.is_none() {
            r.export = q.1.as_mut().and_then(|old| old.export.take());
        }
        q.0 = self.version;
        q.1 = Some(r);
        self.shared.wake.notify_all();
    }

    /// The newest finished frame, once.
    pub fn take(&self) -> Option<Finished> {
        lock(&self.shared.done).take()
    }

    /// The 3D view's adapter in words, once its device is open.
    pub fn adapter(&self) -> Option<String> {
        lock(&self.shared.adapter).clone()
    }

    /// The thread's error (a failed upload or draw), if any.
    pub fn error(&self) -> Option<String> {
        lock(&self.shared.error).clone()
    }
}

impl Drop for RenderThread {
    fn drop(&mut self) {
        lock(&self.shared.request).2 = true;
        self.shared.wake.notify_all();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The resolution the view draws at, following the frame times.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Resolution {
    /// A fraction of the asked size in each direction.
    scale: f32,
}

impl Resolution {
    /// The next resolution after a frame of `took`; true when the frame was
    /// slow at the lowest resolution already (vertex-bound).
    fn adapt(&mut self, took: Duration, max_scale: f32) -> bool {
        let max_scale = max_scale.clamp(MIN_SCALE, 1.0);
        let mut vertex_bound = false;
        if took > SLOW_FRAME {
            if self.scale > MIN_SCALE + 1e-3 {
                // Area (the pixel cost) about halves each step.
                self.scale = (self.scale * 0.7).max(MIN_SCALE);
            } else {
                vertex_bound = true;
            }
        } else if took < FAST_FRAME && self.scale < max_scale {
            self.scale = (self.scale / 0.85).min(max_scale);
        }
        self.scale = self.scale.min(max_scale);
        vertex_bound
    }
}

/// The GPU side: renderer, target, readback, and the uploaded scene.
struct Drawer {
    gpu: Gpu,
    renderer: Renderer,
    target: Option<TextureTarget>,
    readback: Option<wgpu::Buffer>,
    scene: Option<(u64, SceneGpu)>,
    /// The scene's coarser levels and its impostor (the last), with the
    /// impostor's atlas, when it has levels.
    lods: Vec<GpuTree>,
    impostor_textures: Option<GpuTextures>,
    /// Versions of the pose or lines uploaded.
    moved: u64,
}

/// Side of each impostor view drawn for the 3D view, pixels.
const IMPOSTOR_CELL: u32 = 128;
/// A level is drawn while the tree is at least this many pixels tall on
/// screen: the full mesh from 400, level 1 from 160, level 2 from 60,
/// the impostor below.
const LOD_HEIGHTS: [f32; 3] = [400.0, 160.0, 60.0];

/// Which of `levels` levels (the last the impostor) to draw of a tree
/// `height` tall seen through `camera` on a view `view_height` pixels tall.
pub fn level_for(camera: &Camera, target_height: f32, view_height: u32, levels: usize) -> usize {
    let d = (camera.eye - camera.target).length().max(1e-6);
    let half = (camera.fov_y_degrees.to_radians() * 0.5).tan().max(1e-6);
    let px = target_height / (2.0 * d * half) * view_height as f32;
    let k = LOD_HEIGHTS.iter().take_while(|&&h| px < h).count();
    k.min(levels.saturating_sub(1))
}

impl Drawer {
    fn upload(&mut self, r: &Request) -> Result<(), RenderError> {
        let s = &r.scene;
        if self.scene.as_ref().map(|(id, _)| *id) != Some(s.id) {
            self.scene = None; // free the old buffers first
            let g = SceneGpu::new(
                &self.renderer,
                &self.gpu.device,
                &self.gpu.queue,
                &s.content,
                s.joints.max(1),
            )?;
            self.lods.clear();
            self.impostor_textures = None;
            if let (Some(lods), Some(full)) = (&s.lods, &s.content.mesh) {
                self.upload_lods(lods, full, &g, s)?;
            }
            self.scene = Some((s.id, g));
            self.moved = 0;
        }
        let Some((_, scene)) = &mut self.scene else {
            return Ok(());
        };
        match &r.moved {
            Moved::Rest => {}
            Moved::Pose(p, v) if *v != self.moved => {
                if p.len() == s.joints {
                    scene.set_pose(&self.gpu.queue, p)?;
                    for t in &mut self.lods {
                        t.set_pose(&self.gpu.queue, p)?;
                    }
                }
                self.moved = *v;
            }
            Moved::Lines(l, v) if *v != self.moved => {
                scene.set_lines(&self.gpu.device, &self.gpu.queue, l);
                self.moved = *v;
            }
            _ => {}
        }
        Ok(())
    }

    /// Uploads the coarser levels with the scene's textures and draws the
    /// impostor's atlas from `full` on this thread's GPU.
    fn upload_lods(
        &mut self,
        lods: &super::worker::Lods,
        full: &sylva::mesh::TreeMesh,
        g: &SceneGpu,
        s: &Scene,
    ) -> Result<(), RenderError> {
        let (device, joints) = (&self.gpu.device, s.joints.max(1));
        for m in &lods.levels {
            self.lods.push(match &g.textures {
                Some(t) => self.renderer.upload_textured_tree(device, m, joints, t)?,
                None => self.renderer.upload_tree(device, m, joints)?,
            });
        }
        let dressed = sylva_render::impostor::Dressed::in_textures(
            full,
            s.content.textures.as_ref(),
            s.spec.materials,
        );
        let maps =
            sylva_render::impostor::bake(&self.gpu, &dressed, &lods.impostor, IMPOSTOR_CELL)?;
        let atlas = sylva::texture::LeafAtlas {
            image: maps.color,
            cols: 1,
            rows: 1,
        };
        let t = self.renderer.upload_textures_with_leaf_normals(
            device,
            &self.gpu.queue,
            None,
            Some(&atlas),
            Some(&maps.normal),
        )?;
        let mesh = sylva::mesh::TreeMesh {
            bark: Default::default(),
            leaves: lods.impostor.mesh.clone(),
        };
        self.lods.push(
            self.renderer
                .upload_textured_tree(device, &mesh, joints, &t)?,
        );
        self.impostor_textures = Some(t);
        Ok(())
    }

    /// The level drawn for `r` (None without levels), by the tree's size
    /// in the view's own pixels, whatever resolution it is drawn at.
    fn level(&self, r: &Request) -> Option<usize> {
        (!self.lods.is_empty())
            .then(|| level_for(&r.camera, r.scene.height, r.size.1, self.lods.len() + 1))
    }

    /// Draws the request at `size` and reads the pixels back.
    fn draw(&mut self, r: &Request, size: (u32, u32)) -> Result<Vec<u8>, RenderError> {
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        let (w, h) = (size.0.clamp(1, max), size.1.clamp(1, max));
        let device = &self.gpu.device;
        match &mut self.target {
            Some(t) => {
                t.ensure_size(device, w, h);
            }
            None => {
                self.target = Some(TextureTarget::new(
                    device,
                    VIEW_FORMAT,
                    OFFSCREEN_SAMPLES,
                    w,
                    h,
                ))
            }
        }
        let row = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let need = row as u64 * h as u64;
        if self.readback.as_ref().is_none_or(|b| b.size() < need) {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("sylva view readback"),
                size: need,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.readback = Some(buffer);
        }
        let (Some(target), Some(buffer), Some((_, scene))) =
            (&self.target, &self.readback, &self.scene)
        else {
            return Err(RenderError::Gpu("nothing to draw".into()));
        };
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("sylva view frame"),
        });
        let trees: Vec<_> = match self.level(r) {
            Some(k) if k > 0 => vec![&self.lods[k - 1]],
            _ => scene.tree.iter().collect(),
        };
        let frame = Frame {
            camera: r.camera,
            world: &r.scene.spec.world,
            materials: &r.scene.spec.materials,
            trees: &trees,
            lines: &[&scene.lines],
            points: &[&scene.points],
        };
        self.renderer
            .render_to(device, &self.gpu.queue, &mut enc, target, &frame);
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &target.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.gpu.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(e.to_string()));
        }
        let slice = buffer.slice(..need);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |m| {
            let _ = tx.send(m);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Gpu(e.to_string()))?
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let mut pixels = Vec::with_capacity((w * h * 4) as usize);
        {
            let mapped = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            for line in mapped.chunks_exact(row as usize) {
                pixels.extend_from_slice(&line[..(w * 4) as usize]);
            }
        }
        buffer.unmap();
        Ok(pixels)
    }
}

fn scaled((w, h): (u32, u32), scale: f32) -> (u32, u32) {
    let f = |v: u32| ((v as f32 * scale).round() as u32).max(1);
    (f(w), f(h))
}

/// Writes RGBA pixels as a PNG, whole or not at all.
pub fn write_png(
    path: &std::path::Path,
    pixels: Vec<u8>,
    (w, h): (u32, u32),
) -> anyhow::Result<()> {
    let mut img = image::RgbaImage::from_raw(w, h, pixels)
        .ok_or_else(|| anyhow::anyhow!("the image has the wrong size"))?;
    for p in img.pixels_mut() {
        p[3] = 255;
    }
    crate::output::write_atomic(path, |wr| {
        sylva_render::animation::write_png(wr, &img)?;
        Ok(())
    })
}

fn render_loop(gpu: Gpu, s: &Shared, wake: impl Fn()) {
    let renderer = Renderer::new(&gpu.device, VIEW_FORMAT, OFFSCREEN_SAMPLES);
    let mut d = Drawer {
        gpu,
        renderer,
        target: None,
        readback: None,
        scene: None,
        lods: Vec::new(),
        impostor_textures: None,
        moved: 0,
    };
    let mut res = Resolution { scale: 1.0 };
    let mut seen = 0;
    loop {
        let r = {
            let mut q = lock(&s.request);
            while q.0 == seen && !q.2 {
                q = s.wake.wait(q).unwrap_or_else(|e| e.into_inner());
            }
            if q.2 {
                return;
            }
            seen = q.0;
            match q.1.as_mut() {
                // The PNG goes with the frame that starts: the request left
                // in the slot asks for none.
                Some(p) => {
                    let r = p.clone();
                    p.export = None;
                    r
                }
                None => continue,
            }
        };
        let max_scale = r.max_scale.clamp(MIN_SCALE, 1.0);
        res.scale = res.scale.min(max_scale);
        let size = scaled(r.size, res.scale);
        // An upload is paid once per tree: only the drawing sets the resolution.
        let uploaded = d.upload(&r);
        let t = Instant::now();
        let drawn = uploaded.and_then(|()| d.draw(&r, size));
        let pixels = match drawn {
            Ok(p) => p,
            Err(e) => {
                *lock(&s.error) = Some(format!("3D view: {e}"));
                wake();
                continue;
            }
        };
        let frame_time = t.elapsed();
        let export = r.export.as_ref().map(|path| {
            let full = d.draw(&r, r.size).map_err(|e| e.to_string());
            full.and_then(|px| write_png(path, px, r.size).map_err(|e| format!("{e:#}")))
                .map(|()| path.clone())
        });
        let scale = res.scale;
        let level = d.level(&r);
        let vertex_bound = res.adapt(frame_time, max_scale);
        *lock(&s.error) = None;
        *lock(&s.done) = Some(Finished {
            pixels,
            size,
            scene_id: r.scene.id,
            frame_time,
            scale,
            vertex_bound,
            level,
            export,
        });
        wake();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn farther_trees_take_coarser_levels_down_to_the_impostor() {
        let at = |d: f32| {
            let mut c =
                Camera::looking(glam::Vec3::new(0.0, 5.0, d), glam::Vec3::new(0.0, 5.0, 0.0));
            c.fov_y_degrees = 60.0;
            level_for(&c, 10.0, 800, 4)
        };
        // 10 units tall at distance d on 800 pixels: 800 * 10 / (2 d tan 30).
        let px = |d: f32| 8000.0 / (2.0 * d * 30f32.to_radians().tan());
        assert!(px(10.0) >= 400.0);
        assert_eq!(at(10.0), 0);
        assert!(px(40.0) < 400.0 && px(40.0) >= 160.0);
        assert_eq!(at(40.0), 1);
        assert_eq!(at(100.0), 2);
        assert_eq!(at(1000.0), 3);
        let mut levels = (1..2000).map(|d| at(d as f32 * 0.5));
        let mut last = 0;
        assert!(levels.all(|k| {
            let ok = k >= last;
            last = k;
            ok
        }));
        // Fewer levels: the impostor is the last one there is.
        let c = Camera::looking(glam::Vec3::new(0.0, 0.0, 1e4), glam::Vec3::ZERO);
        assert_eq!(level_for(&c, 10.0, 800, 2), 1);
    }

    #[test]
    fn slow_frames_lower_the_resolution_and_fast_ones_raise_it() {
        let mut r = Resolution { scale: 1.0 };
        let slow = SLOW_FRAME * 2;
        assert!(!r.adapt(slow, 1.0));
        assert!(r.scale < 0.75);
        let mut bound = false;
        for _ in 0..10 {
            bound = r.adapt(slow, 1.0);
        }
        assert!(
            bound,
            "at the lowest resolution a slow frame is vertex-bound"
        );
        assert_eq!(r.scale, MIN_SCALE);
        for _ in 0..20 {
            r.adapt(Duration::from_millis(5), 0.8);
        }
        assert_eq!(r.scale, 0.8, "up to the asked resolution, not beyond");
        r.adapt(Duration::from_millis(100), 0.8);
        assert_eq!(r.scale, 0.8, "a frame between the two keeps it");
        assert_eq!(scaled((1000, 500), 0.5), (500, 250));
    }
}
