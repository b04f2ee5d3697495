//! The eframe application: the viewer's state, grouped into parts (the
//! grammar [`editor`], the [`builds`], the wind, the screenshots and the
//! persisted settings in [`shots`]), and the per-frame loop. The keys are
//! one table ([`keys`]); input events keep their order ([`input`]). The
//! side panel's widgets are in [`super::panel`], the 3D view in
//! [`super::viewport`].

pub mod builds;
pub mod editor;
pub mod input;
pub mod keys;
pub mod shots;

use super::core::camera::Orbit;
use super::core::motion::{Update, WindThread};
use super::core::params::Params;
use super::core::render::Moved;
use super::core::settings::Settings;
use super::core::stats::{FrameStats, Readout, Summary};
use super::viewport::View3d;
use super::Options;
use builds::Builds;
use editor::Editor;
use eframe::egui;
use eframe::egui_wgpu::RenderState;
use shots::{Persistence, Shots};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub use editor::read_grammar_file;
pub use shots::Shot;

/// A message for the user in the view, and when it was set.
pub struct Status {
    /// What happened.
    pub text: String,
    /// Shown as an error (red, and longer).
    pub error: bool,
    /// When.
    pub at: Instant,
}

impl Status {
    /// How long it stays on screen.
    pub fn lifetime(&self) -> Duration {
        Duration::from_secs(if self.error { 12 } else { 4 })
    }
}

/// The wind part: the wind thread of the tree on screen and what it said.
#[derive(Default)]
pub struct WindPart {
    /// The wind thread (for the trees that move).
    pub motion: Option<WindThread>,
    /// Its error (bad parameters), if any.
    pub error: Option<String>,
    /// Bumped at each new pose or lines handed to the 3D view.
    version: u64,
}

/// The export page's fields.
pub struct ExportForm {
    /// Where to write (the extension follows the button).
    pub path: String,
    /// Seconds of wind an animated export records.
    pub seconds: f64,
    /// Its frames per second.
    pub fps: f64,
    /// PNG of the whole window rather than the 3D view.
    pub whole_window: bool,
}

/// Everything the viewer holds.
pub struct ViewerApp {
    pub(super) egui_ctx: egui::Context,
    pub(super) opts: Options,
    /// The tree's parameters and the grammar text (the one source of truth).
    pub(super) params: Params,
    /// The camera.
    pub(super) orbit: Orbit,
    /// The grammar editor's state.
    pub(super) editor: Editor,
    /// Trees asked for and on screen.
    pub(super) builds: Builds,
    /// The wind.
    pub(super) wind: WindPart,
    /// The 3D view (its own render thread).
    pub(super) view: View3d,
    /// Screenshots and the scripted run.
    pub(super) shots: Shots,
    /// The settings file.
    persist: Persistence,
    /// The status line.
    pub(super) status: Option<Status>,
    /// The side panel's page.
    pub(super) tab: super::panel::Tab,
    /// Is the side panel shown (H toggles it)?
    pub(super) show_panel: bool,
    /// The in-window file browser, when open.
    pub(super) browser: Option<super::panel::grammar::Browser>,
    /// A native file dialog running on its own thread, if one is open.
    pub(super) dialog: Option<super::panel::grammar::Dialog>,
    /// The export page.
    pub(super) export: ExportForm,
    pub(super) stats: FrameStats,
    /// What the numbers show: recent frame timing and the wind's simulated
    /// time and steps, refreshed a few times a second.
    readout: Readout<(Summary, Option<(f64, u64)>)>,
    rng: sylva::rng::Pcg32,
    /// The window's adapter.
    pub(super) adapter: String,
    title: String,
    /// Input events held for the next frame.
    ordered: input::Ordered,
    /// Where each named widget was last seen (logged for scripted tests).
    placed: std::collections::HashMap<String, egui::Pos2>,
}

/// What draws the window: eframe's wgpu state, or its OpenGL context.
pub enum WindowGpu {
    /// wgpu: the 3D view's frames go through [`crate::view::blit`].
    Wgpu(RenderState),
    /// OpenGL (glow), with its renderer's name: the frames are an egui
    /// texture, which egui's GL shader draws cheaply.
    Gl(String),
}

impl WindowGpu {
    /// The renderer eframe started with.
    pub fn of(cc: &eframe::CreationContext<'_>) -> Option<WindowGpu> {
        if let Some(rs) = &cc.wgpu_render_state {
            return Some(WindowGpu::Wgpu(rs.clone()));
        }
        let gl = cc.gl.as_ref()?;
        use eframe::glow::HasContext;
        // SAFETY: the context is current on this (the UI) thread while
        // eframe runs the app's creator; the queries only read strings.
        let (renderer, version) = unsafe {
            (
                gl.get_parameter_string(eframe::glow::RENDERER),
                gl.get_parameter_string(eframe::glow::VERSION),
            )
        };
        Some(WindowGpu::Gl(format!("{renderer} (OpenGL {version})")))
    }

    /// The adapter in words, whether it is a software rasteriser, and the
    /// most vertices one buffer takes (for OpenGL: wgpu's default limit,
    /// which the 3D view's device has at least).
    fn describe(&self) -> (String, bool, u64) {
        match self {
            WindowGpu::Wgpu(rs) => {
                let info = rs.adapter.get_info();
                (
                    sylva_render::describe(&info),
                    info.device_type == eframe::wgpu::DeviceType::Cpu,
                    rs.device.limits().max_buffer_size / 40,
                )
            }
            WindowGpu::Gl(name) => {
                let lower = name.to_lowercase();
                let software = ["llvmpipe", "softpipe", "swiftshader", "software"]
                    .iter()
                    .any(|s| lower.contains(s));
                let max = eframe::wgpu::Limits::default().max_buffer_size / 40;
                (name.clone(), software, max)
            }
        }
    }
}

impl ViewerApp {
    /// The app on eframe's renderer `window`, starting from `start`
    /// (parameters, camera, file field); settings are saved to
    /// `settings_path`.
    pub fn new(
        window: WindowGpu,
        ctx: &egui::Context,
        start: Settings,
        opts: Options,
        settings_path: Option<PathBuf>,
        exit_error: Arc<Mutex<Option<String>>>,
    ) -> ViewerApp {
        let Settings {
            params,
            camera,
            path_field,
            ..
        } = start;
        let (adapter, software, max_vertices) = window.describe();
        if opts.log {
            eprintln!("sylva view: adapter {adapter}");
        }
        let seed = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64);
        ViewerApp {
            editor: Editor::new(&params, path_field),
            builds: Builds::new(ctx, max_vertices, software),
            view: View3d::new(ctx, window),
            egui_ctx: ctx.clone(),
            params,
            orbit: camera.unwrap_or_default(),
            wind: WindPart::default(),
            shots: Shots::new(exit_error),
            persist: Persistence::new(settings_path),
            status: None,
            tab: super::panel::Tab::default(),
            show_panel: true,
            browser: None,
            dialog: None,
            export: ExportForm {
                path: "tree.glb".into(),
                seconds: super::core::export::ANIMATION_SECONDS,
                fps: super::core::export::ANIMATION_FPS,
                whole_window: false,
            },
            stats: FrameStats::new(120),
            readout: Readout::new(Duration::from_millis(500)),
            rng: sylva::rng::Pcg32::seeded(seed),
            adapter,
            title: String::new(),
            opts,
            ordered: input::Ordered::default(),
            placed: Default::default(),
        }
    }

    /// Logs a line on stderr with `--log`.
    pub(super) fn log(&self, msg: &str) {
        if self.opts.log {
            eprintln!("sylva view: {msg}");
        }
    }

    /// Shows `msg` in the status line (and logs it).
    pub(super) fn say(&mut self, msg: impl Into<String>) {
        let text = msg.into();
        self.log(&text);
        self.status = Some(Status {
            text,
            error: false,
            at: Instant::now(),
        });
    }

    /// Shows `msg` as an error in the status line (and logs it).
    pub(super) fn fail(&mut self, msg: impl Into<String>) {
        let text = msg.into();
        self.log(&format!("error: {text}"));
        self.status = Some(Status {
            text,
            error: true,
            at: Instant::now(),
        });
    }

    /// Notes where a named widget is, for scripted tests (`--log` only,
    /// when it moves): `widget NAME at X,Y` in window pixels.
    pub(super) fn place(&mut self, name: &str, r: &egui::Response) {
        if !self.opts.log {
            return;
        }
        let ppp = r.ctx.pixels_per_point();
        let c = r.rect.center() * ppp;
        let c = egui::pos2(c.x.round(), c.y.round());
        if self.placed.insert(name.to_string(), c) != Some(c) {
            eprintln!("sylva view: widget {name} at {},{}", c.x, c.y);
        }
    }

    // ---- the camera and the wind ---------------------------------------

    /// A new seed for a stochastic tree (the space bar).
    pub(super) fn new_seed(&mut self) {
        let stochastic_grammar = self.editor.stochastic();
        if self.params.reseedable(stochastic_grammar) {
            self.params.seed = self.rng.next_u32() as u64;
            self.say(format!("new seed {}", self.params.seed));
        } else if stochastic_grammar {
            self.say("this tree is deterministic: tick `stochastic` for random trees");
        } else {
            self.say("this grammar has no stochastic rule: every seed gives the same tree");
        }
    }

    /// Frames the tree on screen.
    pub(super) fn frame_tree(&mut self) {
        if let Some(b) = &self.builds.built {
            self.orbit.frame(b.bounds.0, b.bounds.1, self.view.aspect());
        }
    }

    /// Back to the scene's camera (or framing, for a preset or file).
    pub(super) fn reset_camera(&mut self) {
        match self.params.scene_id() {
            Some(id) => {
                let spec = id.spec();
                self.orbit = Orbit::of_camera(&spec.camera, self.params.model.has_mesh());
                self.view.fit_width = spec.tree_offsets.len() > 1;
            }
            None => {
                self.orbit = Orbit {
                    above_ground: self.params.model.has_mesh(),
                    ..Orbit::default()
                };
                self.frame_tree();
            }
        }
    }

    /// Back to rest (wind time 0).
    pub(super) fn reset_wind(&mut self) {
        if let Some(m) = &mut self.wind.motion {
            m.reset();
            self.say("wind: back to rest");
        }
    }

    /// One press of Step: a tenth of a second of wind (pauses it).
    pub(super) fn step_wind(&mut self) {
        self.params.wind.playing = false;
        let w = self.params.wind;
        if let Some(m) = &mut self.wind.motion {
            m.set(w.sim_params(), false, w.time_scale);
            let n = m.steps_per_press();
            m.step(n);
            let s = n as f64 * w.sim_params().dt;
            self.say(format!("wind: paused, stepped {s:.2} s ({n} steps)"));
        }
    }

    /// Plays or pauses the wind.
    pub(super) fn toggle_play(&mut self) {
        self.params.wind.playing = !self.params.wind.playing;
        let t = self
            .wind
            .motion
            .as_ref()
            .map_or(0.0, |m| m.time_and_steps().0);
        let what = if self.params.wind.playing {
            "playing"
        } else {
            "paused"
        };
        self.say(format!("wind: {what} at t = {t:.2} s"));
    }

    /// Hands the wind controls to the wind thread and its newest state to the 3D view.
    fn animate(&mut self) {
        let w = self.params.wind;
        let WindPart {
            motion,
            error,
            version,
        } = &mut self.wind;
        let Some(m) = motion else {
            return;
        };
        m.set(w.sim_params(), w.playing, w.time_scale);
        let joints = self.view.joints();
        let mut moved = None;
        let (taken, ui_cpu) = super::core::stats::cpu_time(|| {
            m.take(|u, pose| {
                *version += 1;
                moved = Some(match u {
                    Update::Pose if pose.len() == joints => {
                        Moved::Pose(Arc::new(pose.clone()), *version)
                    }
                    Update::Pose => Moved::Rest,
                    Update::Lines(lines) => Moved::Lines(Arc::new(lines), *version),
                });
            })
        });
        if let Some((thread_cpu, steps)) = taken {
            self.stats.add_wind(ui_cpu, steps, thread_cpu);
        }
        if let Some(mv) = moved {
            self.view.set_moved(mv);
        }
        *error = m.error();
    }

    // ---- input -----------------------------------------------------------

    fn keyboard(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect::<Vec<_>>()
        });
        if let Some(p) = dropped.first() {
            let p = p.to_string_lossy().to_string();
            self.open_file(&p);
        }
        let text = ctx.egui_wants_keyboard_input();
        for action in ctx.input_mut(|i| keys::pressed(i, text)) {
            use keys::Action;
            match action {
                Action::NewSeed => self.new_seed(),
                Action::Frame => self.frame_tree(),
                Action::Camera => self.reset_camera(),
                Action::Play => self.toggle_play(),
                Action::Step => self.step_wind(),
                Action::Rest => self.reset_wind(),
                Action::HidePanel => self.show_panel = !self.show_panel,
                Action::Editor => {
                    self.editor.focus = true;
                    self.tab = super::panel::Tab::Grammar;
                    self.show_panel = true;
                }
            }
        }
    }

    /// The numbers to show now (see [`Readout`]): recent frame timing, and
    /// the wind's simulated time and steps where the view moves.
    pub(super) fn readout(&mut self) -> (Summary, Option<(f64, u64)>) {
        let (stats, motion) = (&self.stats, &self.wind.motion);
        self.readout.get(Instant::now(), || {
            (stats.recent(), motion.as_ref().map(|m| m.time_and_steps()))
        })
    }

    /// The panel's width range for a window `width` points wide: narrow
    /// windows keep most of their width for the 3D view.
    fn panel_range(width: f32) -> (f32, std::ops::RangeInclusive<f32>) {
        let max = (width * 0.5).clamp(160.0, 440.0);
        let default = (width * 0.3).clamp(160.0, 360.0);
        (default, 160.0..=max)
    }
}

impl eframe::App for ViewerApp {
    /// The panel's colour: the panel leaves its fill to this clear.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn raw_input_hook(&mut self, ctx: &egui::Context, raw: &mut egui::RawInput) {
        if self.ordered.split(raw) {
            ctx.request_repaint();
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.stats.begin(0.0);
        let ctx = ui.ctx().clone();
        self.finish_shots(&ctx);
        self.keyboard(&ctx);
        self.poll_worker();
        self.poll_dialog();
        if self.show_panel {
            let (default, range) = Self::panel_range(ctx.content_rect().width());
            // The panel's fill is the window's clear colour (see
            // `clear_color`), not a rectangle over it: egui's shader costs a
            // software rasteriser tens of nanoseconds a pixel (see
            // `view::blit`), the clear next to nothing.
            let frame = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
            egui::Panel::left("sylva-panel")
                .frame(frame)
                .resizable(true)
                .default_size(default)
                .size_range(range)
                .show(ui, |ui| self.side_panel(ui));
        } else {
            self.browser = None;
        }
        self.reparse();
        self.maybe_submit();
        self.animate();
        egui::CentralPanel::no_frame().show(ui, |ui| self.central(ui));
        self.scripted(&ctx);
        self.save_settings(false);
        self.check_file();
        let title = match self.params.scene_id() {
            Some(id) => format!("Sylva: scene {} ({})", id.name(), id.spec().title),
            None => format!("Sylva: {}", self.params.source.label()),
        };
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        if self
            .status
            .as_ref()
            .is_some_and(|s| s.at.elapsed() > s.lifetime())
        {
            self.status = None;
        }
        let animating = self.params.wind.playing && self.wind.motion.is_some();
        if animating || self.opts.quit_after_frames.is_some() || self.opts.continuous {
            ctx.request_repaint();
        } else if self.builds.pending.is_some() || self.status.is_some() || self.view.waiting() {
            ctx.request_repaint_after(Duration::from_millis(100));
        } else if self.editor.watching() {
            ctx.request_repaint_after(Duration::from_millis(500));
        }
        self.stats.end();
        if let Some(d) = self.opts.frame_delay {
            // Tests: a slow frame, so events pile up as they do at a low frame rate.
            std::thread::sleep(d);
        }
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        self.save_settings(true);
        if self.opts.stats && !self.shots.scripted_requested {
            self.print_stats();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_narrow_window_keeps_most_of_its_width_for_the_view() {
        let (default, range) = ViewerApp::panel_range(500.0);
        assert!(
            default <= 160.0 && *range.start() <= 160.0,
            "{default} {range:?}"
        );
        let (default, range) = ViewerApp::panel_range(1280.0);
        assert_eq!(default, 360.0);
        assert_eq!(*range.end(), 440.0);
        let s = Status {
            text: "x".into(),
            error: true,
            at: Instant::now(),
        };
        assert!(s.lifetime() > Duration::from_secs(4), "errors stay longer");
    }
}
