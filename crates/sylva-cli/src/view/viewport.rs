//! The 3D view inside the window: what the UI thread does for it. It hands
//! the 3D view's thread ([`crate::view::core::render`], its own device and
//! queue) what to draw, shows the last finished frame (never waiting for the
//! next: an egui texture in an OpenGL window, [`super::blit`]'s own
//! pipeline in a wgpu one), turns the pointer into camera moves, and
//! paints the overlays (numbers, notes, errors) on top. The overlays are
//! egui's: a PNG of the 3D view, drawn by its thread, never contains them.

use super::app::ViewerApp;
use super::app::WindowGpu;
use super::core::render::{Finished, Moved, RenderThread, Request, Scene};
use super::core::worker::Built;
use eframe::egui;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

/// A 3D frame request's inputs: scene id, camera, size, resolution scale, pose version.
type Asked = (u64, sylva::scene::Camera, (u32, u32), f32, u64);

/// The 3D view's last finished frame in the window.
enum Image {
    /// A wgpu window: drawn by [`super::blit`] (egui's wgpu shader is
    /// costly on a software rasteriser); whether a frame has arrived.
    Blit(eframe::egui_wgpu::RenderState, bool),
    /// An OpenGL window: an egui texture, once a frame has arrived.
    Texture(Option<egui::TextureHandle>),
}

impl Image {
    /// Takes the finished frame `f` in.
    fn take(&mut self, ctx: &egui::Context, f: &Finished) {
        match self {
            Image::Blit(rs, shown) => {
                if super::blit::upload(rs, f.size, &f.pixels) {
                    *shown = true;
                }
            }
            Image::Texture(t) => {
                let size = [f.size.0 as usize, f.size.1 as usize];
                let image = egui::ColorImage::from_rgba_premultiplied(size, &f.pixels);
                match t {
                    Some(t) => t.set(image, egui::TextureOptions::LINEAR),
                    None => {
                        *t = Some(ctx.load_texture(
                            "sylva-3d-view",
                            image,
                            egui::TextureOptions::LINEAR,
                        ))
                    }
                }
            }
        }
    }
}

/// What the UI knows of the 3D view.
pub struct View3d {
    thread: RenderThread,
    /// Where the finished frames go.
    image: Image,
    /// The scene handed to the thread.
    scene: Option<Arc<Scene>>,
    moved: Moved,
    /// The last frame shown: scene id, size drawn, scale, vertex-bound.
    shown: Option<(u64, (u32, u32), f32, bool)>,
    /// The level of detail of the last frame shown, when the scene has levels.
    level: Option<usize>,
    /// The last request's inputs, to skip identical ones.
    asked: Option<Asked>,
    /// Recent 3D frame times, seconds.
    recent: VecDeque<f64>,
    totals: (u64, f64),
    export: Option<PathBuf>,
    export_done: Option<Result<PathBuf, String>>,
    /// The view's rectangle in the window, points.
    pub rect: egui::Rect,
    /// The 3D view's highest resolution, a fraction of the window's pixels.
    pub resolution: f32,
    /// Step the scene's camera back to the reference width once the view's size is known.
    pub fit_width: bool,
}

impl View3d {
    /// Starts the 3D view's thread (it wakes `ctx` after each frame); its
    /// frames are shown in `window`.
    pub fn new(ctx: &egui::Context, window: WindowGpu) -> View3d {
        let wake = ctx.clone();
        let image = match window {
            WindowGpu::Wgpu(rs) => {
                super::blit::install(&rs);
                Image::Blit(rs, false)
            }
            WindowGpu::Gl(_) => Image::Texture(None),
        };
        View3d {
            thread: RenderThread::start(move || wake.request_repaint()),
            image,
            scene: None,
            moved: Moved::Rest,
            shown: None,
            level: None,
            asked: None,
            recent: VecDeque::new(),
            totals: (0, 0.0),
            export: None,
            export_done: None,
            rect: egui::Rect::NOTHING,
            resolution: 1.0,
            fit_width: false,
        }
    }

    /// Width over height of the view (16:9 before it is laid out).
    pub fn aspect(&self) -> f32 {
        let a = self.rect.aspect_ratio();
        if a.is_finite() && a > 0.0 {
            a
        } else {
            16.0 / 9.0
        }
    }

    /// Joints of the skinned tree handed over.
    pub fn joints(&self) -> usize {
        self.scene.as_ref().map_or(0, |s| s.joints)
    }

    /// Shows `b` from the next frame on (at rest).
    pub fn set_scene(&mut self, b: &Built) {
        let mut spec = b.spec.clone();
        fit_sun(&mut spec, b.bounds);
        self.scene = Some(Arc::new(Scene {
            id: b.id,
            spec,
            content: b.content.clone(),
            joints: b.trees.first().map_or(1, |t| t.tree.skeleton().len()),
            lods: b.lods.clone().map(Arc::new),
            height: b.bounds.1.y - b.bounds.0.y,
        }));
        self.moved = Moved::Rest;
    }

    /// The wind's newest state.
    pub fn set_moved(&mut self, m: Moved) {
        self.moved = m;
    }

    /// Does the view show tree `id` (a frame of it is finished)?
    pub fn shows(&self, id: u64) -> bool {
        self.shown.is_some_and(|s| s.0 == id)
    }

    /// Is a frame on its way (the UI polls for it)?
    pub fn waiting(&self) -> bool {
        match (&self.scene, &self.shown) {
            (Some(s), Some(f)) => s.id != f.0,
            (Some(_), None) => true,
            _ => false,
        }
    }

    /// The size last drawn, pixels.
    pub fn size(&self) -> (u32, u32) {
        self.shown.map_or((0, 0), |s| s.1)
    }

    /// The resolution last drawn, a fraction of the window's pixels.
    pub fn scale(&self) -> f32 {
        self.shown.map_or(1.0, |s| s.2)
    }

    /// Was the last frame slow even at the lowest resolution?
    pub fn vertex_bound(&self) -> bool {
        self.shown.is_some_and(|s| s.3)
    }

    /// The level of detail last drawn (0 the full mesh), when the scene has levels.
    pub fn level(&self) -> Option<usize> {
        self.level
    }

    /// Mean of the recent 3D frames, ms.
    pub fn recent_ms(&self) -> f64 {
        let n = self.recent.len().max(1) as f64;
        self.recent.iter().sum::<f64>() * 1e3 / n
    }

    /// Frames and mean ms per frame since the last reset.
    pub fn totals(&self) -> (u64, f64) {
        let (n, t) = self.totals;
        (n, if n > 0 { t * 1e3 / n as f64 } else { 0.0 })
    }

    /// Forgets the totals (after the first frames).
    pub fn reset_totals(&mut self) {
        self.totals = (0, 0.0);
    }

    /// The 3D view's adapter in words, once known.
    pub fn adapter(&self) -> Option<String> {
        self.thread.adapter()
    }

    /// The 3D view's error, if any.
    pub fn error(&self) -> Option<String> {
        self.thread.error()
    }

    /// Writes the next frame of the 3D view alone, at full size, to `path`.
    pub fn export_png(&mut self, path: PathBuf) {
        self.export = Some(path);
        self.asked = None;
    }

    /// The result of the last PNG of the 3D view, once.
    pub fn take_export(&mut self) -> Option<Result<PathBuf, String>> {
        self.export_done.take()
    }

    /// Takes a finished frame into the view's image.
    fn receive(&mut self, ctx: &egui::Context) -> Option<Finished> {
        let mut f = self.thread.take()?;
        if let Some(e) = f.export.take() {
            self.export_done = Some(e);
        }
        self.image.take(ctx, &f);
        let secs = f.frame_time.as_secs_f64();
        self.recent.push_back(secs);
        while self.recent.len() > 20 {
            self.recent.pop_front();
        }
        self.totals.0 += 1;
        self.totals.1 += secs;
        self.shown = Some((f.scene_id, f.size, f.scale, f.vertex_bound));
        self.level = f.level;
        Some(f)
    }

    /// Asks for a frame of the scene through `camera` when anything changed.
    fn request(&mut self, camera: sylva::scene::Camera, size: (u32, u32)) {
        let Some(scene) = &self.scene else { return };
        let version = match &self.moved {
            Moved::Rest => 0,
            Moved::Pose(_, v) | Moved::Lines(_, v) => *v,
        };
        let key = (scene.id, camera, size, self.resolution, version);
        if self.asked == Some(key) && self.export.is_none() {
            return;
        }
        self.asked = Some(key);
        self.thread.request(Request {
            scene: scene.clone(),
            camera,
            moved: self.moved.clone(),
            size,
            max_scale: self.resolution,
            export: self.export.take(),
        });
    }
}

/// Moves the sun's shadow camera over a large tree (as `sylva render` does).
fn fit_sun(spec: &mut sylva::scene::SceneSpec, (lo, hi): (glam::Vec3, glam::Vec3)) {
    if let Some(sun) = &mut spec.world.sun {
        let reach = lo.abs().max(hi.abs());
        if reach.is_finite() {
            sun.position.y = sun.position.y.max(hi.y + 5.0);
            if let Some(sh) = &mut sun.shadow {
                sh.half_extent = sh.half_extent.max(reach.x.max(reach.z) * 1.1);
            }
        }
    }
}

impl ViewerApp {
    /// Orbit, pan and zoom from the pointer over the view.
    fn camera_input(&mut self, ui: &egui::Ui, response: &egui::Response) {
        let h = response.rect.height();
        let d = response.drag_delta();
        let shift = ui.input(|i| i.modifiers.shift);
        if response.dragged_by(egui::PointerButton::Primary) && !shift {
            self.orbit.rotate(d.x, d.y, h);
        } else if response.dragged_by(egui::PointerButton::Secondary)
            || (response.dragged_by(egui::PointerButton::Primary) && shift)
        {
            self.orbit.pan(d.x, d.y, h);
        } else if response.dragged_by(egui::PointerButton::Middle) {
            self.orbit.zoom(-d.y / 10.0);
        }
        if response.contains_pointer() {
            let notches: f32 = ui.input(|i| {
                i.raw
                    .events
                    .iter()
                    .map(|e| match e {
                        egui::Event::MouseWheel { unit, delta, .. } => match unit {
                            egui::MouseWheelUnit::Line => delta.y,
                            egui::MouseWheelUnit::Point => delta.y / 50.0,
                            egui::MouseWheelUnit::Page => delta.y * 10.0,
                        },
                        _ => 0.0,
                    })
                    .sum()
            });
            if notches != 0.0 {
                self.orbit.zoom(notches);
            }
        }
        if response.double_clicked() {
            self.frame_tree();
        }
    }

    /// The central panel: the 3D view's last frame and the overlays.
    pub(super) fn central(&mut self, ui: &mut egui::Ui) {
        let (rect, response) =
            ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        self.view.rect = rect;
        if self.view.fit_width && rect.width() > 1.0 {
            self.view.fit_width = false;
            self.orbit.fit_reference_width(rect.aspect_ratio());
        }
        self.camera_input(ui, &response);
        let before = self.view.shown.map(|s| s.0);
        if let Some(f) = self.view.receive(ui.ctx()) {
            if before != Some(f.scene_id) {
                self.log(&format!("3D view: tree {} drawn", f.scene_id));
            }
            if self.view.vertex_bound() && self.builds.lower_budget() {
                self.log(&format!(
                    "3D view: slow at the lowest resolution, fewer vertices ({})",
                    self.builds.vertex_budget
                ));
            }
        }
        let ppp = ui.ctx().pixels_per_point();
        let size = (
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        );
        self.view.request(self.orbit.camera(), size);
        let painter = ui.painter_at(rect);
        match (&self.view.image, &self.builds.built) {
            (Image::Blit(_, true), Some(_)) => {
                painter.add(super::blit::paint(rect));
            }
            (Image::Texture(Some(t)), Some(_)) => {
                painter.image(
                    t.id(),
                    rect,
                    egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                    egui::Color32::WHITE,
                );
            }
            _ => {
                painter.rect_filled(rect, 0.0, egui::Color32::from_gray(20));
            }
        }
        self.overlays(ui, rect);
    }

    /// The note on a view that lowered its resolution or detail, if it did.
    fn lowered_note(&self) -> Option<String> {
        let b = self.builds.built.as_ref()?;
        let scale = self.view.scale();
        let res = (scale < self.view.resolution.min(1.0) - 1e-3)
            .then(|| format!("{:.0}% resolution", scale * 100.0));
        let detail = b.detail.map(|d| {
            let cut = d.cut.map_or(String::new(), |c| {
                format!(", {} branches kept, none dropped thicker than {:.4}", c.branches, c.radius)
            });
            format!(
                "less detail ({} instead of {}{cut}: {} vertices are over the {} this adapter draws interactively)",
                d.shown.describe(),
                d.asked.describe(),
                d.asked_vertices,
                d.budget
            )
        });
        let what = match (res, detail) {
            (None, None) => return None,
            (Some(r), None) => r,
            (None, Some(d)) => d,
            (Some(r), Some(d)) => format!("{r}, {d}"),
        };
        Some(format!(
            "3D view at {what}, {:.0} ms per frame. Hint: fewer iterations or simplify; exports keep full detail",
            self.view.recent_ms()
        ))
    }

    fn overlays(&mut self, ui: &mut egui::Ui, rect: egui::Rect) {
        let painter = ui.painter_at(rect);
        let font = egui::FontId::monospace(12.0);
        let (s, _) = self.readout();
        let mut y = rect.top() + 6.0;
        let wrap = (rect.width() - 16.0).max(50.0);
        let mut line = |text: String, color: egui::Color32| {
            let galley = painter.layout(text, font.clone(), color, wrap);
            let height = galley.size().y;
            let r = egui::Rect::from_min_size(egui::pos2(rect.left() + 6.0, y), galley.size())
                .expand(3.0);
            painter.rect_filled(r, 3.0, egui::Color32::from_black_alpha(150));
            painter.galley(egui::pos2(rect.left() + 6.0, y), galley, color);
            y += height + 6.0;
        };
        if let Some(b) = &self.builds.built {
            let lod = match (self.view.level(), &b.lods) {
                (Some(k), Some(l)) if k > l.levels.len() => {
                    format!(
                        "  LOD{k}: impostor, {} triangles",
                        l.impostor.mesh.triangle_count()
                    )
                }
                (Some(k), Some(l)) if k > 0 => {
                    let m = &l.levels[k - 1];
                    let t = m.bark.triangle_count() + m.leaves.triangle_count();
                    format!("  LOD{k}: {t} triangles")
                }
                (Some(_), Some(_)) => "  LOD0".into(),
                _ => String::new(),
            };
            line(
                format!(
                    "{} nodes  {} vertices  {} triangles{lod}  3D {:.0} ms/frame  UI {:.0} fps",
                    b.nodes,
                    b.vertices,
                    b.triangles,
                    self.view.recent_ms(),
                    s.fps
                ),
                egui::Color32::WHITE,
            );
        }
        if let Some(note) = self.lowered_note() {
            line(note, egui::Color32::LIGHT_YELLOW);
        }
        if let Some((t, msg)) = self.builds.progress() {
            line(
                format!("generating ({t:.1} s): {msg}"),
                egui::Color32::LIGHT_YELLOW,
            );
        } else if self.view.waiting() && self.builds.built.is_some() {
            line("drawing the 3D view...".into(), egui::Color32::LIGHT_YELLOW);
        }
        let red = egui::Color32::from_rgb(255, 110, 100);
        if let Some((l, c, msg)) = self.editor.error(&self.params.text) {
            line(
                format!("grammar error at {l}:{c}: {msg}  (showing the last good tree)"),
                red,
            );
        } else if let Some(e) = &self.builds.error {
            line(e.to_string(), red);
        }
        for e in [&self.wind.error, &self.view.error()].into_iter().flatten() {
            line(e.clone(), red);
        }
        if let Some(st) = &self.status {
            let color = if st.error {
                red
            } else {
                egui::Color32::from_rgb(180, 220, 255)
            };
            line(st.text.clone(), color);
        }
        if ui.ctx().input(|i| !i.raw.hovered_files.is_empty()) {
            painter.rect_filled(rect, 0.0, egui::Color32::from_black_alpha(120));
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "drop a grammar file (.lsys, .json) to open it",
                egui::FontId::proportional(22.0),
                egui::Color32::WHITE,
            );
        }
    }
}
