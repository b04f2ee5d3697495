//! `sylva view`: the interactive tree editor, an eframe window (OpenGL by
//! default, or wgpu) over `sylva-render`. It only composes the library's stages:
//!
//! ```text
//! side panel ──Params (text + fields)──▶ worker thread: the pipeline → mesh / drawables
//!     ▲                                                  │ Built (newest job only)
//!     │                                                  ▼
//! settings (JSON)        3D view thread (own device): SceneGpu → Renderer → pixels
//!                                  ▲                                       │ newest frame
//!          wind thread: Sim → Pose (GPU skinning) or lines      viewport: image + egui overlays
//! ```
//!
//! - [`core`]: everything without egui (parameters and their text, worker,
//!   3D view thread, wind, camera, timing, settings, export).
//! - [`app`]: the window's state in parts and the per-frame loop;
//!   [`panel`]: the side panel; [`viewport`]: the 3D view in the window;
//!   [`blit`]: in a wgpu window, its last frame drawn by a pipeline of ours.

pub mod app;
pub mod blit;
pub mod core;
pub mod panel;
pub mod viewport;

use self::core::{camera, params, settings};

use anyhow::{bail, Context, Result};
use eframe::egui;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use sylva::scene::SceneId;

/// Arguments of `sylva view`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Start on a scene: the assignment's a1, a2, b1, b2, c1, c2, d1, d2, or Sylva's e1.
    #[arg(long, value_parser = parse_scene, conflicts_with = "source")]
    pub scene: Option<SceneId>,
    /// Or start on a preset name (see `sylva presets`) or a grammar file (.lsys, .json, FILE.json:NAME).
    pub source: Option<String>,
    /// Seed of the stochastic rules and the leaves.
    #[arg(long)]
    pub seed: Option<u64>,
    /// How the tree is shown: skeleton, simplification, rough, segments or hermite.
    #[arg(long)]
    pub model: Option<String>,
    /// Rewriting iterations.
    #[arg(long, short = 'n')]
    pub iterations: Option<u32>,
    /// Window size (inside), WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800")]
    pub size: String,
    /// Scripted run: after this many frames showing the tree, save --screenshot (if given) and quit.
    #[arg(long, value_name = "N")]
    pub quit_after_frames: Option<u64>,
    /// With --quit-after-frames: write a PNG of the whole window here first.
    #[arg(long, value_name = "PNG", requires = "quit_after_frames")]
    pub screenshot: Option<PathBuf>,
    /// Settings file (default: $XDG_CONFIG_HOME/sylva/view.json or ~/.config/sylva/view.json).
    #[arg(long, value_name = "FILE")]
    pub settings: Option<PathBuf>,
    /// Neither read nor write settings.
    #[arg(long, conflicts_with = "settings")]
    pub no_settings: bool,
    /// Print what happens (trees built, grammar errors, screenshots) on stderr.
    #[arg(long)]
    pub log: bool,
    /// Print frame time, fps and the UI thread's CPU time per frame on exit.
    #[arg(long)]
    pub stats: bool,
    /// Redraw every frame even when nothing moves (for measuring).
    #[arg(long)]
    pub continuous: bool,
    /// Present without waiting for vertical sync.
    #[arg(long)]
    pub no_vsync: bool,
    /// Start with the side panel hidden (H shows it).
    #[arg(long)]
    pub no_panel: bool,
    /// How the window itself is drawn: glow (OpenGL, the default: egui's
    /// GL shader costs a software rasteriser a quarter of its wgpu one) or
    /// wgpu. The 3D view has its own wgpu device either way.
    #[arg(long, value_name = "BACKEND", value_enum, default_value_t = WindowRenderer::Glow)]
    pub window_renderer: WindowRenderer,
    /// Start with levels of detail on: coarser levels, down to an
    /// impostor, as the tree gets smaller on screen (the Tree page's switch).
    #[arg(long)]
    pub lod: bool,
    /// The 3D view's highest resolution as a fraction of the window's pixels, 0.25..=1.
    #[arg(long, default_value_t = 1.0)]
    pub resolution: f32,
    /// For tests: sleep this many milliseconds at the end of every UI frame,
    /// so input piles up as it does at a low frame rate.
    #[arg(long, value_name = "MS", hide = true)]
    pub test_frame_delay: Option<u64>,
}

/// What draws the window itself (`--window-renderer`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WindowRenderer {
    /// OpenGL, egui's glow backend.
    Glow,
    /// wgpu.
    Wgpu,
}

/// The options the running app needs.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Scripted run: frames before quitting.
    pub quit_after_frames: Option<u64>,
    /// Scripted run: screenshot path.
    pub screenshot: Option<PathBuf>,
    /// Log events on stderr.
    pub log: bool,
    /// Print timing on exit.
    pub stats: bool,
    /// Redraw continuously.
    pub continuous: bool,
    /// Tests: a pause at the end of each UI frame.
    pub frame_delay: Option<std::time::Duration>,
}

fn parse_scene(s: &str) -> Result<SceneId, String> {
    SceneId::parse(s).map_err(|e| e.to_string())
}

/// Parses `WIDTHxHEIGHT` for the window.
fn parse_window_size(s: &str) -> Result<(f32, f32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s}: expected WIDTHxHEIGHT, e.g. 1280x800"))?;
    let num = |v: &str, what: &str| -> Result<f32> {
        let n: u32 = v
            .trim()
            .parse()
            .with_context(|| format!("--size {s}: the {what} `{v}` is not a whole number"))?;
        if !(200..=8192).contains(&n) {
            bail!("--size {s}: the {what} must be 200..=8192 pixels");
        }
        Ok(n as f32)
    };
    Ok((num(w, "width")?, num(h, "height")?))
}

/// Runs the viewer until its window closes.
pub fn run(a: Args) -> Result<()> {
    let (w, h) = parse_window_size(&a.size)?;
    let model = match &a.model {
        Some(m) => Some(params::ViewModel::parse(m).with_context(|| {
            format!("--model {m}: expected skeleton, simplification, rough, segments or hermite")
        })?),
        None => None,
    };
    if let Some(n) = a.iterations {
        if n > sylva::lsystem::MAX_ITERATIONS {
            bail!(
                "--iterations {n} is over the limit of {}",
                sylva::lsystem::MAX_ITERATIONS
            );
        }
    }
    if !(0.25..=1.0).contains(&a.resolution) {
        bail!(
            "--resolution {}: expected a fraction in 0.25..=1",
            a.resolution
        );
    }
    if a.quit_after_frames == Some(0) {
        bail!("--quit-after-frames 0: give at least one frame");
    }
    if let Some(p) = &a.screenshot {
        if p.extension().and_then(|e| e.to_str()) != Some("png") {
            bail!(
                "--screenshot {}: screenshots are written as .png",
                p.display()
            );
        }
    }
    // A file named on the command line must open, or the command fails.
    if let Some(src) = &a.source {
        if sylva::preset::get(src).is_none() {
            app::read_grammar_file(src)?;
        }
    }
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        bail!(
            "no display: DISPLAY (X11) and WAYLAND_DISPLAY are unset. On a machine without one, \
             run under a virtual X server, e.g. `Xvfb :99 -screen 0 1280x800x24 & DISPLAY=:99 sylva view`"
        );
    }

    let settings_path = if a.no_settings {
        None
    } else {
        a.settings.clone().or_else(settings::default_path)
    };
    let mut loaded = None;
    let mut settings_path_ok = settings_path.clone();
    if let Some(p) = &settings_path {
        match settings::load(p) {
            Ok(s) => loaded = s,
            Err(e) => {
                eprintln!("warning: {e:#}; starting from defaults and not saving over it");
                settings_path_ok = None;
            }
        }
    }
    let restored = loaded.is_some();
    let (mut params, mut orbit, path_field) = match loaded {
        Some(s) => (s.params, s.camera.unwrap_or_default(), s.path_field),
        None => {
            let p = params::Params::default();
            let spec = SceneId::D2.spec();
            (
                p,
                camera::Orbit::of_camera(&spec.camera, true),
                String::new(),
            )
        }
    };
    if let Some(id) = a.scene {
        params = params::Params::of_scene(id);
        let spec = id.spec();
        orbit = camera::Orbit::of_camera(&spec.camera, spec.world.ground.is_some());
    }
    // A restored file source is read again (it may have changed on disk).
    let reopen = match (&a.source, a.scene, &params.source) {
        (Some(s), _, _) => Some(s.clone()),
        (None, None, params::Source::File(f)) if restored => {
            match app::read_grammar_file(f) {
                Ok(_) => Some(f.clone()),
                Err(_) => None, // keep the saved text
            }
        }
        _ => None,
    };
    let opts = Options {
        quit_after_frames: a.quit_after_frames,
        screenshot: a.screenshot.clone(),
        log: a.log,
        stats: a.stats,
        continuous: a.continuous,
        frame_delay: a.test_frame_delay.map(std::time::Duration::from_millis),
    };
    let exit_error = Arc::new(Mutex::new(None::<String>));
    let exit_for_app = exit_error.clone();
    let mut native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Sylva")
            .with_app_id("sylva")
            .with_inner_size([w, h])
            .with_drag_and_drop(true),
        persist_window: false,
        ..Default::default()
    };
    native.renderer = match a.window_renderer {
        WindowRenderer::Glow => eframe::Renderer::Glow,
        WindowRenderer::Wgpu => eframe::Renderer::Wgpu,
    };
    if a.no_vsync {
        native.wgpu_options.surface.present_mode = eframe::wgpu::PresentMode::AutoNoVsync;
        native.glow_options.vsync = false;
    }
    let (seed, iterations, source_is_preset) = (
        a.seed,
        a.iterations,
        a.source
            .as_deref()
            .is_some_and(|s| sylva::preset::get(s).is_some()),
    );
    let source = a.source.clone();
    let no_panel = a.no_panel;
    let lod = a.lod;
    let resolution = a.resolution;
    let a_row = a.scene.is_some_and(|id| id.spec().tree_offsets.len() > 1);
    let result = eframe::run_native(
        "sylva",
        native,
        Box::new(move |cc| {
            let window = app::WindowGpu::of(cc).ok_or("eframe started without a renderer")?;
            let start = settings::Settings {
                version: 1,
                params,
                camera: Some(orbit),
                path_field,
            };
            let mut app = app::ViewerApp::new(
                window,
                &cc.egui_ctx,
                start,
                opts,
                settings_path_ok,
                exit_for_app,
            );
            match (&source, reopen) {
                (Some(s), _) if source_is_preset => app.pick_preset(s),
                (_, Some(f)) => {
                    let keep = (app.params.clone(), app.orbit);
                    app.open_file(&f);
                    if source.is_none() {
                        // Restoring: keep the saved settings and camera, only
                        // the text (with its own parameters) is re-read.
                        let text = app.params.text.clone();
                        app.params = keep.0;
                        app.params.text = text;
                        app.orbit = keep.1;
                        app.builds.frame_next = false;
                    }
                }
                _ => {}
            }
            if let Some(m) = model {
                app.params.model = m;
                app.orbit.above_ground = m.has_mesh();
                app.builds.frame_next = true;
            }
            if let Some(s) = seed {
                app.params.seed = s;
            }
            if lod {
                app.params.lod = true;
            }
            if let Some(n) = iterations {
                // The text says the tree's iterations.
                app.set_key(core::text::Key::Iterations, &n.to_string());
                app.builds.frame_next = true;
            }
            if restored {
                app.mark_saved();
            }
            app.view.fit_width = a_row;
            app.show_panel = !no_panel;
            app.view.resolution = resolution;
            Ok(Box::new(app))
        }),
    );
    result.map_err(|e| anyhow::anyhow!("the viewer's window failed: {e}"))?;
    if let Some(e) = exit_error.lock().ok().and_then(|mut e| e.take()) {
        bail!("{e}");
    }
    Ok(())
}
