//! The side panel: scene and preset pickers, the grammar file field and
//! folder browser, the grammar editor with its live error, a slider or
//! field for every parameter, the wind controls, the numbers and export.

use super::app::{Shot, ViewerApp};
use super::params::{ViewModel, MAX_ITERATIONS_SLIDER};
use eframe::egui;
use std::path::{Path, PathBuf};
use sylva::scene::SceneId;

/// The in-window file browser (a folder listing of grammar files).
pub struct Browser {
    /// The folder shown.
    pub dir: PathBuf,
    /// Why the folder could not be listed, if it could not.
    pub error: Option<String>,
    entries: Vec<(String, bool)>,
}

impl Browser {
    /// Lists `dir`: sub-folders and `.lsys` / `.json` files.
    pub fn open(dir: PathBuf) -> Browser {
        let mut b = Browser {
            dir,
            error: None,
            entries: Vec::new(),
        };
        b.refresh();
        b
    }

    fn refresh(&mut self) {
        self.entries.clear();
        self.error = None;
        match std::fs::read_dir(&self.dir) {
            Ok(rd) => {
                for e in rd.flatten() {
                    let name = e.file_name().to_string_lossy().to_string();
                    if name.starts_with('.') {
                        continue;
                    }
                    let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
                    if is_dir || name.ends_with(".lsys") || name.ends_with(".json") {
                        self.entries.push((name, is_dir));
                    }
                }
                self.entries
                    .sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
            }
            Err(e) => self.error = Some(format!("{}: {e}", self.dir.display())),
        }
    }
}

/// The keys and mouse gestures, under the panel's title.
const KEYS_HINT: &str = "drag: orbit · right/shift-drag: pan · wheel: zoom · F: frame · \
C: camera · space: new seed · P: play · S: step · R: rest · H: hide panel · Ctrl+E: editor";

/// The hint of the 3D resolution slider.
const RESOLUTION_HINT: &str = "fraction of the window's pixels the 3D view renders; \
lower it for big trees on a slow adapter";

/// A number row: label, then the widget, in a two-column grid.
fn row(
    ui: &mut egui::Ui,
    label: &str,
    hint: &str,
    add: impl FnOnce(&mut egui::Ui) -> egui::Response,
) {
    ui.label(label).on_hover_text(hint);
    add(ui).on_hover_text(hint);
    ui.end_row();
}

/// The side panel's pages, below the scene picker. One page is laid out per
/// frame: egui lays out every widget shown on every frame, so a panel with
/// all ~90 widgets open costs the UI thread over a millisecond per frame on
/// a slow CPU, several times what one page costs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Tab {
    /// Iterations, angles, simplification, model, divisions, leaves.
    #[default]
    Tree,
    /// Play, pause, step, rest and the wind's parameters.
    Wind,
    /// Preset, grammar file and the grammar editor.
    Grammar,
    /// Counts, stage times, frame timing, adapter, 3D resolution.
    Numbers,
    /// Mesh and PNG export.
    Export,
}

impl Tab {
    /// Every page, in the order shown.
    pub const ALL: [Tab; 5] = [
        Tab::Tree,
        Tab::Wind,
        Tab::Grammar,
        Tab::Numbers,
        Tab::Export,
    ];

    fn label(self) -> &'static str {
        match self {
            Tab::Tree => "Tree",
            Tab::Wind => "Wind",
            Tab::Grammar => "Grammar",
            Tab::Numbers => "Numbers",
            Tab::Export => "Export",
        }
    }

    fn hint(self) -> &'static str {
        match self {
            Tab::Tree => "iterations, angles, simplification, model, divisions, leaves",
            Tab::Wind => "play, pause, step, rest; wind, gravity, stiffness, damping, time scale",
            Tab::Grammar => "preset, grammar file, the grammar editor (Ctrl+E)",
            Tab::Numbers => "nodes, vertices, triangles, stage times, frame time, fps, adapter",
            Tab::Export => ".glb (static or animated), .obj, PNG",
        }
    }
}

impl ViewerApp {
    /// Draws the side panel.
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                ui.add_space(4.0);
                ui.heading("Sylva");
                ui.label(egui::RichText::new(KEYS_HINT).small().weak());
                ui.separator();
                self.scene_section(ui);
                ui.horizontal(|ui| {
                    for tab in Tab::ALL {
                        if ui
                            .selectable_label(
                                self.tab == tab,
                                egui::RichText::new(tab.label()).strong(),
                            )
                            .on_hover_text(tab.hint())
                            .clicked()
                        {
                            self.tab = tab;
                        }
                    }
                });
                ui.separator();
                match self.tab {
                    Tab::Tree => self.tree_section(ui),
                    Tab::Wind => self.wind_section(ui),
                    Tab::Grammar => self.grammar_section(ui),
                    Tab::Numbers => self.numbers_section(ui),
                    Tab::Export => self.export_section(ui),
                }
            });
        self.browser_window(ui.ctx());
    }

    fn scene_section(&mut self, ui: &mut egui::Ui) {
        ui.label(egui::RichText::new("Scene").strong());
        let current = self.params.scene_id();
        let mut picked = None;
        ui.horizontal_wrapped(|ui| {
            for id in SceneId::ALL {
                let label = id.name().to_uppercase();
                if ui
                    .selectable_label(current == Some(id), label)
                    .on_hover_text(id.spec().title)
                    .clicked()
                {
                    picked = Some(id);
                }
            }
        });
        if let Some(id) = picked {
            self.pick_scene(id);
        }
        ui.horizontal(|ui| {
            if ui.button("New seed (space)").clicked() {
                self.new_seed();
            }
            if ui.button("Frame (F)").clicked() {
                self.frame_tree();
            }
            if ui
                .button("Camera (C)")
                .on_hover_text("back to the scene's camera")
                .clicked()
            {
                self.reset_camera();
            }
        });
        ui.separator();
    }

    fn grammar_section(&mut self, ui: &mut egui::Ui) {
        let preset_now = match &self.params.source {
            super::params::Source::Preset(n) => n.clone(),
            super::params::Source::File(_) => "(file)".into(),
        };
        let mut chosen = None;
        egui::ComboBox::from_label("preset")
            .selected_text(preset_now.clone())
            .show_ui(ui, |ui| {
                for name in sylva::preset::names() {
                    let desc = sylva::preset::description(name).unwrap_or_default();
                    if ui
                        .selectable_label(preset_now == name, name)
                        .on_hover_text(desc)
                        .clicked()
                    {
                        chosen = Some(name);
                    }
                }
            });
        if let Some(n) = chosen {
            self.pick_preset(n);
        }
        ui.horizontal(|ui| {
            let field = ui.add(
                egui::TextEdit::singleline(&mut self.path_field)
                    .hint_text("grammar file (.lsys, .json, FILE.json:NAME)")
                    .desired_width(ui.available_width() - 130.0),
            );
            let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if ui.button("Open").clicked() || enter {
                let p = self.path_field.trim().to_string();
                if !p.is_empty() {
                    self.open_file(&p);
                }
            }
            if ui.button("Browse").clicked() {
                let dir = Path::new(self.path_field.trim())
                    .parent()
                    .filter(|d| d.is_dir())
                    .map(Path::to_path_buf)
                    .or_else(|| std::env::current_dir().ok())
                    .unwrap_or_else(|| PathBuf::from("."));
                self.browser = Some(Browser::open(dir));
            }
        });
        if self.json_presets.len() > 1 {
            let now = self
                .params
                .source
                .json_parts()
                .and_then(|(_, n)| n.map(str::to_string))
                .unwrap_or_default();
            let mut pick = None;
            egui::ComboBox::from_label("preset in file")
                .selected_text(now.clone())
                .show_ui(ui, |ui| {
                    for n in &self.json_presets {
                        if ui.selectable_label(*n == now, n).clicked() {
                            pick = Some(n.clone());
                        }
                    }
                });
            if let Some(n) = pick {
                self.pick_json_preset(&n);
            }
        }
        ui.horizontal(|ui| {
            ui.label(
                egui::RichText::new(format!("editing: {}", self.params.source.label()))
                    .small()
                    .weak(),
            );
            if ui
                .small_button("Save as path")
                .on_hover_text("write the editor's text to the file field's path")
                .clicked()
            {
                self.save_grammar();
            }
        });
        let error_line = self.parse_error.as_ref().map(|e| e.line).filter(|&l| l > 0);
        let mut layouter = |ui: &egui::Ui, buf: &dyn egui::TextBuffer, wrap: f32| {
            let job = highlight(ui, buf.as_str(), error_line, wrap);
            ui.fonts_mut(|f| f.layout_job(job))
        };
        let mut editor = egui::TextEdit::multiline(&mut self.params.text)
            .code_editor()
            .desired_rows(12)
            .desired_width(ui.available_width() - 8.0)
            .id_salt("grammar-editor");
        if error_line.is_some() {
            editor = editor.layouter(&mut layouter);
        }
        let out = egui::ScrollArea::vertical()
            .id_salt("grammar-editor-scroll")
            .max_height(320.0)
            .show(ui, |ui| editor.show(ui))
            .inner;
        if self.focus_editor {
            self.focus_editor = false;
            out.response.request_focus();
            self.log("editor focused (Ctrl+E)");
        }
        match &self.parse_error {
            Some(e) => {
                ui.colored_label(
                    egui::Color32::from_rgb(255, 110, 100),
                    format!("line {}, column {}: {}", e.line, e.column, e.kind),
                );
                ui.label(
                    egui::RichText::new("the last good tree stays on screen")
                        .small()
                        .weak(),
                );
            }
            None => {
                if let Some(g) = &self.parsed {
                    ui.label(
                        egui::RichText::new(format!(
                            "ok: axiom of {} symbols, {} rules{}",
                            g.axiom.len(),
                            g.rules.len(),
                            if g.is_stochastic() {
                                ", stochastic"
                            } else {
                                ""
                            }
                        ))
                        .small()
                        .weak(),
                    );
                }
            }
        }
    }

    fn save_grammar(&mut self) {
        let p = PathBuf::from(self.path_field.trim());
        if p.as_os_str().is_empty() {
            self.say("type a path in the file field first");
            return;
        }
        let text = self.params.text.clone();
        match crate::output::write_atomic(&p, |w| Ok(w.write_all(text.as_bytes())?)) {
            Ok(()) => {
                self.params.source = super::params::Source::File(p.to_string_lossy().to_string());
                self.say(format!("wrote {}", p.display()));
            }
            Err(e) => self.say(format!("{e:#}")),
        }
    }

    fn tree_section(&mut self, ui: &mut egui::Ui) {
        let stochastic_grammar = self.parsed.as_ref().is_some_and(|g| g.is_stochastic());
        let p = &mut self.params;
        egui::Grid::new("tree-grid")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                row(ui, "iterations", "rewriting iterations", |ui| {
                    ui.add(egui::Slider::new(
                        &mut p.iterations,
                        0..=MAX_ITERATIONS_SLIDER,
                    ))
                });
                row(ui, "theta", "turtle rotation angle, radians", |ui| {
                    ui.add(
                        egui::Slider::new(&mut p.theta, 0.0..=std::f64::consts::PI).suffix(" rad"),
                    )
                });
                row(ui, "alpha", "segment length and root radius", |ui| {
                    ui.add(egui::Slider::new(&mut p.alpha, 0.01..=2.0).logarithmic(true))
                });
                row(ui, "decay", "radius factor per segment", |ui| {
                    ui.add(egui::Slider::new(&mut p.decay, 0.5..=1.0))
                });
                row(
                    ui,
                    "seed",
                    "seed of the stochastic rules and of the leaves",
                    |ui| ui.add(egui::DragValue::new(&mut p.seed).speed(1.0)),
                );
                row(
                    ui,
                    "stochastic",
                    "use the grammar's stochastic rules",
                    |ui| {
                        ui.add_enabled(
                            stochastic_grammar,
                            egui::Checkbox::new(&mut p.stochastic, ""),
                        )
                    },
                );
                row(ui, "simplify", "merge straight runs of branches", |ui| {
                    ui.checkbox(&mut p.simplify, "")
                });
                row(
                    ui,
                    "threshold",
                    "simplification angle threshold, radians",
                    |ui| {
                        ui.add(
                            egui::Slider::new(&mut p.threshold, 1e-6..=0.5)
                                .logarithmic(true)
                                .suffix(" rad"),
                        )
                    },
                );
                row(ui, "model", "how the tree is shown", |ui| {
                    egui::ComboBox::from_id_salt("model")
                        .selected_text(p.model.label())
                        .show_ui(ui, |ui| {
                            for m in ViewModel::ALL {
                                ui.selectable_value(&mut p.model, m, m.label());
                            }
                        })
                        .response
                });
                row(ui, "length div.", "Hermite samples per branch", |ui| {
                    ui.add(egui::Slider::new(&mut p.length_divisions, 1..=16))
                });
                row(
                    ui,
                    "radial div.",
                    "points per ring / cylinder sides",
                    |ui| ui.add(egui::Slider::new(&mut p.radial_divisions, 3..=32)),
                );
                row(
                    ui,
                    "leaves cutoff",
                    "leaves on branches with a0 < alpha * cutoff",
                    |ui| ui.add(egui::Slider::new(&mut p.leaves_cutoff, 0.0..=1.0)),
                );
                row(ui, "leaves density", "leaves per leafy branch", |ui| {
                    ui.add(egui::Slider::new(&mut p.leaves_density, 0..=50))
                });
            });
    }

    fn wind_section(&mut self, ui: &mut egui::Ui) {
        let can = self.motion.is_some();
        ui.horizontal(|ui| {
            let label = if self.params.wind.playing {
                "Pause (P)"
            } else {
                "Play (P)"
            };
            if ui.add_enabled(can, egui::Button::new(label)).clicked() {
                self.toggle_play();
            }
            if ui.add_enabled(can, egui::Button::new("Step (S)")).clicked() {
                self.step_wind();
            }
            if ui.add_enabled(can, egui::Button::new("Rest (R)")).clicked() {
                self.reset_wind();
            }
        });
        let shown = self.readout().1;
        match &self.motion {
            Some(_) => ui.label({
                let (t, n) = shown.unwrap_or((0.0, 0));
                egui::RichText::new(format!("t = {t:.2} s, {n} steps"))
                    .small()
                    .weak()
            }),
            None => ui.label(
                egui::RichText::new("this view does not move (skeleton, rough or hermite do)")
                    .small()
                    .weak(),
            ),
        };
        let w = &mut self.params.wind;
        egui::Grid::new("wind-grid")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                row(
                    ui,
                    "strength",
                    "factor on the wind (1: the assignment's)",
                    |ui| ui.add(egui::Slider::new(&mut w.strength, 0.0..=5.0)),
                );
                row(ui, "direction", "turn of the wind about +Y", |ui| {
                    ui.add(egui::Slider::new(&mut w.direction_degrees, -180.0..=180.0).suffix("°"))
                });
                row(ui, "gravity", "factor on gravity", |ui| {
                    ui.add(egui::Slider::new(&mut w.gravity, 0.0..=5.0))
                });
                row(ui, "stiffness", "restitution towards rest", |ui| {
                    ui.add(egui::Slider::new(&mut w.stiffness, 0.0..=10_000.0).logarithmic(true))
                });
                row(ui, "damping", "velocity kept per step", |ui| {
                    ui.add(egui::Slider::new(&mut w.damping, 0.0..=1.0))
                });
                row(ui, "time scale", "simulated seconds per second", |ui| {
                    ui.add(egui::Slider::new(&mut w.time_scale, 0.0..=4.0))
                });
            });
    }

    fn numbers_section(&mut self, ui: &mut egui::Ui) {
        let (s, _) = self.readout();
        let ms = |d: std::time::Duration| format!("{:.1} ms", d.as_secs_f64() * 1e3);
        egui::Grid::new("numbers")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                if let Some(b) = &self.built {
                    let kv = |ui: &mut egui::Ui, k: &str, v: String| {
                        ui.label(k);
                        ui.monospace(v);
                        ui.end_row();
                    };
                    kv(ui, "symbols", b.symbols.to_string());
                    kv(
                        ui,
                        "nodes",
                        format!("{} (turtle: {})", b.nodes, b.raw_nodes),
                    );
                    kv(ui, "vertices", b.vertices.to_string());
                    kv(ui, "triangles", b.triangles.to_string());
                    kv(ui, "line segments", b.segments.to_string());
                    kv(ui, "rewrite", ms(b.times.rewrite));
                    kv(ui, "turtle", ms(b.times.turtle));
                    kv(ui, "simplify", ms(b.times.simplify));
                    kv(ui, "mesh", ms(b.times.mesh));
                    kv(ui, "upload", ms(self.upload_time));
                }
                ui.label("frame");
                ui.monospace(format!("{:.2} ms, {:.0} fps", s.frame_ms, s.fps));
                ui.end_row();
                ui.label("UI thread CPU");
                ui.monospace(format!("{:.2} ms/frame", s.thread_cpu_ms));
                ui.end_row();
                ui.label("adapter");
                ui.label(egui::RichText::new(&self.adapter).small());
                ui.end_row();
                ui.label("3D resolution").on_hover_text(RESOLUTION_HINT);
                ui.add(
                    egui::Slider::new(&mut self.resolution, 0.25..=1.0)
                        .step_by(0.05)
                        .custom_formatter(|v, _| format!("{:.0}%", v * 100.0)),
                );
                ui.end_row();
            });
    }

    fn export_section(&mut self, ui: &mut egui::Ui) {
        ui.add(
            egui::TextEdit::singleline(&mut self.export_path)
                .hint_text("output path")
                .desired_width(ui.available_width()),
        );
        ui.horizontal_wrapped(|ui| {
            for (label, ext, animated) in super::export::MESH_FORMATS {
                if ui.button(*label).clicked() {
                    let mut p = with_extension(&self.export_path, ext);
                    if *animated {
                        p = super::export::animated_name(&p);
                    }
                    self.export_path = p.to_string_lossy().to_string();
                    self.export_mesh(&p, *animated);
                }
            }
            if ui.button("PNG window").clicked() {
                let p = with_extension(&self.export_path, "png");
                self.export_path = p.to_string_lossy().to_string();
                let ctx = ui.ctx().clone();
                self.request_shot(&ctx, Shot::Window(p));
            }
            if ui.button("PNG view").clicked() {
                let p = with_extension(&self.export_path, "png");
                self.export_path = p.to_string_lossy().to_string();
                let ctx = ui.ctx().clone();
                let r = self.view_rect;
                self.request_shot(&ctx, Shot::View(p, r));
            }
        });
    }

    fn browser_window(&mut self, ctx: &egui::Context) {
        let Some(b) = &mut self.browser else { return };
        let mut open = true;
        let mut chosen: Option<PathBuf> = None;
        let mut go: Option<PathBuf> = None;
        egui::Window::new("Open a grammar")
            .open(&mut open)
            .default_size([360.0, 420.0])
            .show(ctx, |ui| {
                ui.monospace(b.dir.display().to_string());
                if let Some(e) = &b.error {
                    ui.colored_label(egui::Color32::from_rgb(255, 110, 100), e);
                }
                egui::ScrollArea::vertical().show(ui, |ui| {
                    if let Some(parent) = b.dir.parent() {
                        if ui.selectable_label(false, "../").clicked() {
                            go = Some(parent.to_path_buf());
                        }
                    }
                    for (name, is_dir) in &b.entries {
                        let label = if *is_dir {
                            format!("{name}/")
                        } else {
                            name.clone()
                        };
                        if ui.selectable_label(false, label).clicked() {
                            let p = b.dir.join(name);
                            if *is_dir {
                                go = Some(p);
                            } else {
                                chosen = Some(p);
                            }
                        }
                    }
                });
            });
        if let Some(d) = go {
            *b = Browser::open(d);
        }
        if let Some(p) = chosen {
            self.browser = None;
            self.open_file(&p.to_string_lossy());
        } else if !open {
            self.browser = None;
        }
    }
}

/// The editor's text in monospace with the erroneous line (1-based) on a red background.
fn highlight(
    ui: &egui::Ui,
    text: &str,
    error_line: Option<usize>,
    wrap: f32,
) -> egui::text::LayoutJob {
    let font = egui::TextStyle::Monospace.resolve(ui.style());
    let normal = egui::TextFormat::simple(font.clone(), ui.visuals().text_color());
    let bad = egui::TextFormat {
        background: egui::Color32::from_rgb(110, 30, 30),
        ..egui::TextFormat::simple(font, egui::Color32::WHITE)
    };
    let mut job = egui::text::LayoutJob::default();
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let f = if Some(i + 1) == error_line {
            &bad
        } else {
            &normal
        };
        job.append(line, 0.0, f.clone());
    }
    job.wrap.max_width = wrap;
    job
}

/// `path` with its extension set to `ext`.
fn with_extension(path: &str, ext: &str) -> PathBuf {
    let p = PathBuf::from(if path.trim().is_empty() {
        "tree"
    } else {
        path.trim()
    });
    p.with_extension(ext)
}
