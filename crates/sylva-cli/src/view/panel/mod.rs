//! The side panel: the scene picker and five pages (the tree's parameters,
//! the wind, the grammar in [`grammar`], the numbers and export in
//! [`pages`]). The grammar's own parameters are fields over the editor's
//! text: each shows its key's value as typed and writes a change into the
//! text in place. Sliders never clamp a value they did not set, and controls
//! that do not apply to the model shown are disabled.

pub mod grammar;
pub mod pages;

use super::app::{keys, ViewerApp};
use super::core::params::ViewModel;
use super::core::text::{self, Key};
use eframe::egui;
use sylva::scene::SceneId;
use sylva::sim::WindModel;

/// A number row: label, then the widget, in a two-column grid; the widget's response.
fn row_with(
    ui: &mut egui::Ui,
    label: &str,
    hint: &str,
    add: impl FnOnce(&mut egui::Ui) -> egui::Response,
) -> egui::Response {
    ui.label(label).on_hover_text(hint);
    let r = add(ui).on_hover_text(hint);
    ui.end_row();
    r
}

/// A number row: label, then the widget, in a two-column grid.
fn row(
    ui: &mut egui::Ui,
    label: &str,
    hint: &str,
    add: impl FnOnce(&mut egui::Ui) -> egui::Response,
) {
    let _ = row_with(ui, label, hint, add);
}

/// A slider that shows any value as it is (out of its range too) and
/// applies a typed number on Enter, not at each keystroke.
fn slider<'a, T: egui::emath::Numeric>(
    value: &'a mut T,
    range: std::ops::RangeInclusive<T>,
) -> egui::Slider<'a> {
    egui::Slider::new(value, range)
        .clamping(egui::SliderClamping::Never)
        .update_while_editing(false)
}

/// The widest label of the panel's grids.
const WIDEST_LABEL: &str = "leaves density";

/// A slider's value box at its widest (a theta in radians, say).
const WIDEST_VALUE: &str = "0.00001 rad";

/// The width `text` takes as a button (`small`: an [`egui::Button::small`] one).
pub(super) fn button_width(ui: &egui::Ui, text: &str, small: bool) -> f32 {
    let (style, pad) = if small {
        (egui::TextStyle::Body, 0.0)
    } else {
        (egui::TextStyle::Button, ui.spacing().button_padding.x)
    };
    let galley = egui::WidgetText::from(text).into_galley(
        ui,
        Some(egui::TextWrapMode::Extend),
        f32::INFINITY,
        style,
    );
    // A pixel to spare for rounding.
    galley.size().x + 2.0 * pad + 1.0
}

/// Narrows the sliders so that a grid row (label, slider, value) fits the
/// panel's width: content wider than the panel would otherwise need
/// scrolling sideways.
fn fit_sliders(ui: &mut egui::Ui) {
    let label = button_width(ui, WIDEST_LABEL, true);
    let value = button_width(ui, WIDEST_VALUE, false);
    let gap = ui.spacing().item_spacing.x;
    let room = ui.available_width() - label - value - 2.0 * gap;
    ui.spacing_mut().slider_width = room.clamp(40.0, 100.0);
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

    fn name(self) -> &'static str {
        match self {
            Tab::Tree => "tab-tree",
            Tab::Wind => "tab-wind",
            Tab::Grammar => "tab-grammar",
            Tab::Numbers => "tab-numbers",
            Tab::Export => "tab-export",
        }
    }

    fn hint(self) -> &'static str {
        match self {
            Tab::Tree => "iterations, angles, simplification, model, divisions, leaves",
            Tab::Wind => "play, pause, step, rest; wind model, speed, gusts, gravity, time scale",
            Tab::Grammar => "preset, grammar file, the grammar editor (Ctrl+E)",
            Tab::Numbers => "nodes, vertices, triangles, stage times, frame time, fps, adapter",
            Tab::Export => ".glb (static or animated), .obj, PNG",
        }
    }
}

/// How a grammar key's field reads and writes its number.
struct KeyField {
    key: Key,
    label: &'static str,
    hint: &'static str,
    range: std::ops::RangeInclusive<f64>,
    logarithmic: bool,
    decimals: usize,
}

const KEY_FIELDS: [KeyField; 4] = [
    KeyField {
        key: Key::Iterations,
        label: "iterations",
        hint: "rewriting iterations (the grammar's `iterations:`; 0 to 64, the growth limit guards big ones)",
        range: 0.0..=sylva::lsystem::MAX_ITERATIONS as f64,
        logarithmic: false,
        decimals: 0,
    },
    KeyField {
        key: Key::Theta,
        label: "theta",
        hint: "turtle rotation angle, radians (the grammar's `theta:`)",
        range: 0.0..=std::f64::consts::TAU,
        logarithmic: false,
        decimals: 4,
    },
    KeyField {
        key: Key::Alpha,
        label: "alpha",
        hint: "segment length and root radius, > 0 (the grammar's `alpha:`)",
        range: 0.001..=100.0,
        logarithmic: true,
        decimals: 4,
    },
    KeyField {
        key: Key::Decay,
        label: "decay",
        hint: "radius factor per segment, > 0 (the grammar's `decay:`)",
        range: 0.01..=2.0,
        logarithmic: true,
        decimals: 4,
    },
];

impl ViewerApp {
    /// Draws the side panel.
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        // Scrolling both ways keeps the panel at the width it was given (or
        // dragged to): a vertical-only area widens to fit its content, and
        // the panel keeps that width from one frame to the next, so a row
        // wider than the panel grew it, frame after frame, up to its maximum.
        egui::ScrollArea::both()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                fit_sliders(ui);
                ui.add_space(4.0);
                ui.heading("Sylva");
                ui.label(egui::RichText::new(keys::hint()).weak());
                ui.separator();
                self.scene_section(ui);
                ui.horizontal_wrapped(|ui| {
                    for tab in Tab::ALL {
                        let r = ui
                            .selectable_label(
                                self.tab == tab,
                                egui::RichText::new(tab.label()).strong(),
                            )
                            .on_hover_text(tab.hint());
                        self.place(tab.name(), &r);
                        if r.clicked() {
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
                let r = ui
                    .selectable_label(current == Some(id), label)
                    .on_hover_text(id.spec().title);
                self.place(scene_widget(id), &r);
                if r.clicked() {
                    picked = Some(id);
                }
            }
        });
        if let Some(id) = picked {
            self.pick_scene(id);
        }
        ui.horizontal_wrapped(|ui| {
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

    /// A field over a grammar key of the text.
    fn key_field(&mut self, ui: &mut egui::Ui, f: &KeyField) {
        let typed = self.params.text_value(f.key).map(str::to_string);
        let parsed = self.editor.parsed.as_ref().map(|g| match f.key {
            Key::Iterations => g.iterations as f64,
            Key::Theta => g.theta,
            Key::Alpha => g.alpha,
            Key::Decay => g.decay,
        });
        // The value as typed; `18deg` is an angle in degrees.
        let (value, degrees) = match typed.as_deref() {
            Some(t) => match t.strip_suffix("deg").or_else(|| t.strip_suffix('°')) {
                Some(d) if f.key == Key::Theta => {
                    (d.trim().parse::<f64>().ok().map(f64::to_radians), true)
                }
                _ => (t.parse::<f64>().ok(), false),
            },
            None => (parsed, false),
        };
        let (hint, label) = (f.hint, f.label);
        let Some(mut v) = value else {
            row(ui, label, hint, |ui| {
                ui.colored_label(
                    egui::Color32::from_rgb(255, 110, 100),
                    format!("`{}`: fix it in the editor", typed.unwrap_or_default()),
                )
            });
            return;
        };
        let before = v;
        let r = row_with(ui, label, hint, |ui| {
            let mut s = slider(&mut v, f.range.clone()).logarithmic(f.logarithmic);
            s = if f.decimals == 0 {
                s.integer()
            } else {
                s.max_decimals(f.decimals)
            };
            if f.key == Key::Theta {
                s = s.suffix(" rad");
            }
            ui.add(s)
        });
        self.place(key_widget(f.key), &r);
        if v != before && v.is_finite() {
            let written = match (f.key, degrees) {
                (Key::Iterations, _) => format!("{}", v.round().max(0.0) as u64),
                (Key::Theta, true) => format!("{}deg", text::format_number(v.to_degrees(), 2)),
                _ => text::format_number(v, f.decimals),
            };
            self.set_key(f.key, &written);
        }
    }

    fn tree_section(&mut self, ui: &mut egui::Ui) {
        let stochastic_grammar = self.editor.stochastic();
        egui::Grid::new("tree-grid")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                for f in &KEY_FIELDS {
                    self.key_field(ui, f);
                }
                let p = &mut self.params;
                let model = p.model;
                row(
                    ui,
                    "seed",
                    "seed of the stochastic rules and of the leaves",
                    |ui| {
                        ui.add(
                            egui::DragValue::new(&mut p.seed)
                                .speed(1.0)
                                .update_while_editing(false),
                        )
                    },
                );
                row(
                    ui,
                    "stochastic",
                    "use the grammar's stochastic rules (only a grammar with some has them)",
                    |ui| {
                        ui.add_enabled(
                            stochastic_grammar,
                            egui::Checkbox::new(&mut p.stochastic, ""),
                        )
                    },
                );
                let always = model == ViewModel::Simplification;
                row(ui, "simplify", "merge straight runs of branches", |ui| {
                    if always {
                        // The simplification picture always simplifies.
                        let mut on = true;
                        ui.add_enabled(false, egui::Checkbox::new(&mut on, "(this model)"))
                    } else {
                        ui.checkbox(&mut p.simplify, "")
                    }
                });
                row(
                    ui,
                    "threshold",
                    "simplification angle threshold, radians (with simplify on)",
                    |ui| {
                        ui.add_enabled(
                            p.simplify || always,
                            slider(&mut p.threshold, 1e-6..=0.5)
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
                row(
                    ui,
                    "length div.",
                    "Hermite samples per branch (hermite, segments)",
                    |ui| {
                        ui.add_enabled(
                            model.uses_length_divisions(),
                            slider(&mut p.length_divisions, 1..=16),
                        )
                    },
                );
                row(
                    ui,
                    "radial div.",
                    "points per ring / cylinder sides (hermite, rough, segments)",
                    |ui| {
                        ui.add_enabled(
                            model.uses_radial_divisions(),
                            slider(&mut p.radial_divisions, 3..=32),
                        )
                    },
                );
                let leaves = model.has_mesh();
                row(
                    ui,
                    "leaves cutoff",
                    "leaves on branches with a0 < alpha * cutoff (hermite, rough)",
                    |ui| ui.add_enabled(leaves, slider(&mut p.leaves_cutoff, 0.0..=1.0)),
                );
                row(
                    ui,
                    "leaves density",
                    "leaves per leafy branch (hermite, rough)",
                    |ui| ui.add_enabled(leaves, slider(&mut p.leaves_density, 0..=50)),
                );
                row(
                    ui,
                    "levels of detail",
                    "draw coarser levels, down to an impostor, as the tree gets smaller on screen (zoom out to see them switch; the overlay names the level)",
                    |ui| ui.add_enabled(leaves, egui::Checkbox::new(&mut p.lod, "")),
                );
            });
    }

    fn wind_section(&mut self, ui: &mut egui::Ui) {
        let can = self.wind.motion.is_some();
        ui.horizontal(|ui| {
            let label = if self.params.wind.playing {
                "Pause (P)"
            } else {
                "Play (P)"
            };
            if ui.add_enabled(can, egui::Button::new(label)).clicked() {
                self.toggle_play();
            }
            if ui
                .add_enabled(can, egui::Button::new("Step (S)"))
                .on_hover_text("a tenth of a second of wind")
                .clicked()
            {
                self.step_wind();
            }
            if ui.add_enabled(can, egui::Button::new("Rest (R)")).clicked() {
                self.reset_wind();
            }
        });
        let shown = self.readout().1;
        match &self.wind.motion {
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
        let mut pickers = Vec::new();
        egui::Grid::new("wind-grid")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                ui.label("model").on_hover_text(MODEL_HINT);
                ui.horizontal(|ui| {
                    for m in WindModel::ALL {
                        let r = ui
                            .radio_value(&mut w.model, m, m.name())
                            .on_hover_text(MODEL_HINT);
                        pickers.push((m, r));
                    }
                });
                ui.end_row();
                let physical = w.model == WindModel::Physical;
                row(
                    ui,
                    "wind speed",
                    "physical: mean wind speed (a 10 m tree; 0: no wind)",
                    |ui| ui.add_enabled(physical, slider(&mut w.speed, 0.0..=40.0).suffix(" m/s")),
                );
                row(
                    ui,
                    "gusts",
                    "physical: seeded gusts that vary in time and space (off: a steady wind)",
                    |ui| ui.add_enabled(physical, egui::Checkbox::without_text(&mut w.gusts)),
                );
                row(
                    ui,
                    "strength",
                    "tp3: factor on the wind (1: the assignment's)",
                    |ui| ui.add_enabled(!physical, slider(&mut w.strength, 0.0..=5.0)),
                );
                row(ui, "direction", "turn of the wind about +Y", |ui| {
                    ui.add(slider(&mut w.direction_degrees, -180.0..=180.0).suffix("°"))
                });
                row(ui, "gravity", "factor on gravity", |ui| {
                    ui.add(slider(&mut w.gravity, 0.0..=5.0))
                });
                row(
                    ui,
                    "stiffness",
                    "tp3: restitution towards rest (at 0 nothing holds the branches up)",
                    |ui| {
                        ui.add_enabled(
                            !physical,
                            slider(&mut w.stiffness, 1.0..=100_000.0)
                                .logarithmic(true)
                                .max_decimals(0),
                        )
                    },
                );
                row(ui, "damping", "tp3: velocity kept per step", |ui| {
                    ui.add_enabled(!physical, slider(&mut w.damping, 0.0..=1.0))
                });
                row(ui, "time scale", "simulated seconds per second", |ui| {
                    ui.add(slider(&mut w.time_scale, 0.0..=4.0))
                });
            });
        for (m, r) in pickers {
            self.place(model_widget(m), &r);
            if r.changed() {
                self.log(&format!("wind model {} picked", m.name()));
            }
        }
        if self.params.wind.model == WindModel::Tp3 && self.params.wind.stiffness < 1.0 {
            ui.colored_label(
                egui::Color32::LIGHT_YELLOW,
                "stiffness below 1: the branches barely spring back and sag through the ground",
            );
        }
    }
}

/// The wind model picker's hint.
const MODEL_HINT: &str = "tp3: the assignment's model (D1 and D2 use it); \
physical: beam physics in SI units, a 10 m tree in a gusty wind";

/// The logged name of a wind model's radio button.
fn model_widget(m: WindModel) -> &'static str {
    match m {
        WindModel::Tp3 => "wind-model-tp3",
        WindModel::Physical => "wind-model-physical",
    }
}

/// The logged name of a scene's button.
fn scene_widget(id: SceneId) -> &'static str {
    match id {
        SceneId::A1 => "scene-a1",
        SceneId::A2 => "scene-a2",
        SceneId::B1 => "scene-b1",
        SceneId::B2 => "scene-b2",
        SceneId::C1 => "scene-c1",
        SceneId::C2 => "scene-c2",
        SceneId::D1 => "scene-d1",
        SceneId::D2 => "scene-d2",
        SceneId::E1 => "scene-e1",
    }
}

/// The logged name of a grammar key's field.
fn key_widget(k: Key) -> &'static str {
    match k {
        Key::Iterations => "field-iterations",
        Key::Theta => "field-theta",
        Key::Alpha => "field-alpha",
        Key::Decay => "field-decay",
    }
}
