//! The screenshots part (whole-window PNGs through eframe, and the scripted
//! run's screenshot and exit) and the persistence part (the settings file,
//! written when it changed). PNGs of the 3D view alone come from the 3D
//! view's own thread (see [`crate::view::viewport`]).

use super::ViewerApp;
use crate::view::core::settings::{self, Settings};
use eframe::egui;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What a requested window screenshot is for.
#[derive(Clone, Debug)]
pub enum Shot {
    /// The whole window, to a PNG.
    Window(PathBuf),
    /// The scripted run's screenshot, then quit.
    Scripted(PathBuf),
}

/// A screenshot on its way back from the integration.
type ShotSlot = Arc<Mutex<Option<(Shot, Arc<egui::ColorImage>)>>>;

/// Screenshots and the scripted run.
pub struct Shots {
    slot: ShotSlot,
    /// The scripted run's end was asked for.
    pub scripted_requested: bool,
    /// Frames shown with the current tree drawn (the scripted run counts them).
    frames_with_tree: u64,
    /// Errors to report when the window closes (scripted runs).
    exit_error: Arc<Mutex<Option<String>>>,
}

impl Shots {
    /// No screenshot yet; a scripted run's error goes to `exit_error`.
    pub fn new(exit_error: Arc<Mutex<Option<String>>>) -> Shots {
        Shots {
            slot: Arc::new(Mutex::new(None)),
            scripted_requested: false,
            frames_with_tree: 0,
            exit_error,
        }
    }
}

/// The settings file and what was last written to it.
pub struct Persistence {
    path: Option<PathBuf>,
    saved: Option<Settings>,
    last_check: Instant,
}

impl Persistence {
    /// Saving to `path` (none: never).
    pub fn new(path: Option<PathBuf>) -> Persistence {
        Persistence {
            path,
            saved: None,
            last_check: Instant::now(),
        }
    }
}

impl ViewerApp {
    /// Asks for a screenshot of the next frame.
    pub(in crate::view) fn request_shot(&mut self, ctx: &egui::Context, shot: Shot) {
        let slot = self.shots.slot.clone();
        let wake = ctx.clone();
        ctx.request_screenshot(move |img| {
            if let Ok(mut s) = slot.lock() {
                *s = Some((shot, img));
            }
            wake.request_repaint();
        });
    }

    pub(super) fn finish_shots(&mut self, ctx: &egui::Context) {
        if let Some(r) = self.view.take_export() {
            match r {
                Ok(p) => self.say(format!("wrote {} (the 3D view)", p.display())),
                Err(e) => self.fail(format!("PNG not written: {e}")),
            }
        }
        let Some((shot, img)) = self.shots.slot.lock().ok().and_then(|mut s| s.take()) else {
            return;
        };
        let (Shot::Window(p) | Shot::Scripted(p)) = &shot;
        let result = save_png(p, &img);
        match (&shot, result) {
            (Shot::Scripted(p), Ok(())) => {
                self.log(&format!("screenshot {}", p.display()));
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            (Shot::Scripted(_), Err(e)) => {
                if let Ok(mut x) = self.shots.exit_error.lock() {
                    *x = Some(format!("{e:#}"));
                }
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            (Shot::Window(p), Ok(())) => {
                self.say(format!("wrote {} (the whole window)", p.display()))
            }
            (Shot::Window(_), Err(e)) => self.fail(format!("PNG not written: {e:#}")),
        }
    }

    /// The scripted run: after N frames with the tree drawn, screenshot (if asked) and quit.
    pub(super) fn scripted(&mut self, ctx: &egui::Context) {
        let Some(n) = self.opts.quit_after_frames else {
            return;
        };
        let drawn = self
            .builds
            .built
            .as_ref()
            .is_some_and(|b| self.view.shows(b.id));
        let settled = self.builds.pending.is_none() && (drawn || self.builds.error.is_some());
        if settled {
            self.shots.frames_with_tree += 1;
        }
        if self.shots.frames_with_tree == (n / 2).clamp(1, 10) {
            // The first frames compile shaders; measure from here.
            self.stats.reset_totals();
            self.view.reset_totals();
        }
        if self.shots.frames_with_tree >= n && !self.shots.scripted_requested {
            self.shots.scripted_requested = true;
            if self.opts.stats {
                self.print_stats();
            }
            match &self.opts.screenshot {
                Some(p) => {
                    let p = p.clone();
                    self.request_shot(ctx, Shot::Scripted(p));
                }
                None => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
            }
        }
    }

    /// Prints frame statistics on stdout.
    pub(super) fn print_stats(&self) {
        let t = self.stats.total();
        let (w, h) = self.view.size();
        let cpu = if crate::view::core::stats::has_cpu_clock() {
            format!(
                "UI thread CPU {:.3} ms per frame (app code {:.3} ms)",
                t.thread_cpu_ms, t.ui_cpu_ms
            )
        } else {
            "no UI-thread CPU clock on this platform".to_string()
        };
        println!(
            "window on {}: {} UI frames, {:.2} ms per frame ({:.1} fps), {cpu}",
            self.adapter, t.frames, t.frame_ms, t.fps
        );
        let v = self.view.totals();
        println!(
            "3D view {w}x{h} px on {}: {} frames, {:.2} ms per frame ({:.1} fps) at {:.0}% resolution",
            self.view.adapter().unwrap_or_default(),
            v.0,
            v.1,
            if v.1 > 0.0 { 1e3 / v.1 } else { 0.0 },
            self.view.scale() * 100.0
        );
        let (wind, _, steps, wind_thread) = self.stats.parts_per_frame();
        println!(
            "  of which: wind hand-over {wind:.3} ms, the rest (UI layout, input, the 3D image) {:.3} ms; the wind thread took {steps:.1} steps per frame ({wind_thread:.3} ms of its own CPU)",
            (t.ui_cpu_ms - wind).max(0.0)
        );
        if let Some(b) = &self.builds.built {
            println!(
                "tree: {} nodes, {} vertices, {} triangles",
                b.nodes, b.vertices, b.triangles
            );
        }
    }

    fn current_settings(&self) -> Settings {
        Settings {
            version: 1,
            params: self.params.clone(),
            camera: Some(self.orbit),
            path_field: self.editor.path_field.clone(),
        }
    }

    /// Writes the settings when they changed (checked once a second).
    pub(super) fn save_settings(&mut self, force: bool) {
        let Some(path) = self.persist.path.clone() else {
            return;
        };
        if !force && self.persist.last_check.elapsed() < Duration::from_secs(1) {
            return;
        }
        self.persist.last_check = Instant::now();
        let s = self.current_settings();
        if self.persist.saved.as_ref() == Some(&s) {
            return;
        }
        match settings::save(&path, &s) {
            Ok(()) => self.persist.saved = Some(s),
            Err(e) => {
                self.fail(format!("settings not saved: {e:#}"));
                self.persist.path = None;
            }
        }
    }

    /// Marks settings as saved (they came from the file).
    pub(in crate::view) fn mark_saved(&mut self) {
        self.persist.saved = Some(self.current_settings());
    }
}

/// Writes a window screenshot as a PNG, atomically.
fn save_png(path: &Path, img: &egui::ColorImage) -> anyhow::Result<()> {
    let [w, h] = img.size;
    if w == 0 || h == 0 {
        anyhow::bail!("the screenshot is empty");
    }
    let mut px = Vec::with_capacity(w * h * 4);
    for c in &img.pixels {
        px.extend_from_slice(&c.to_srgba_unmultiplied());
    }
    crate::view::core::render::write_png(path, px, (w as u32, h as u32))
}
