//! The Grammar page: presets, the file field, the native file dialog (the
//! desktop's, through the XDG portal, where a desktop session has one) or
//! the in-window browser (everywhere else, and always on offer), Save and
//! Save as, and the editor: line numbers, no wrapping, the erroneous line
//! highlighted, and a status that says the same as the error overlay.

use crate::view::app::ViewerApp;
use crate::view::core::params::Source;
use eframe::egui;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, TryRecvError};

/// The in-window file browser (a folder listing of grammar files).
pub struct Browser {
    /// The folder shown.
    pub dir: PathBuf,
    /// Why the folder could not be listed, if it could not.
    pub error: Option<String>,
    entries: Vec<(String, bool)>,
    /// Opening (a grammar) or saving (the editor's text) a file.
    pub saving: bool,
    /// The file name typed when saving.
    pub name: String,
}

impl Browser {
    /// Lists `dir`: sub-folders and `.lsys` / `.json` files.
    pub fn open(dir: PathBuf, saving: bool) -> Browser {
        let mut b = Browser {
            dir,
            error: None,
            entries: Vec::new(),
            saving,
            name: String::new(),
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

/// Why the native dialog is not used, or `None` when it is: the desktop
/// portal runs in a desktop session, which has a session bus and says
/// which desktop it is.
pub fn no_native_dialog(env: impl Fn(&str) -> Option<String>) -> Option<&'static str> {
    let set = |k: &str| env(k).is_some_and(|v| !v.is_empty());
    if !set("DBUS_SESSION_BUS_ADDRESS") {
        return Some("no session bus");
    }
    if !set("XDG_CURRENT_DESKTOP") {
        return Some("no desktop session");
    }
    None
}

/// A native dialog open on its own thread (it blocks until the user answers).
pub struct Dialog {
    answer: Receiver<Option<PathBuf>>,
    saving: bool,
}

impl Dialog {
    fn start(dir: PathBuf, saving: bool) -> Dialog {
        let (tx, answer) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let d = rfd::FileDialog::new()
                .set_directory(dir)
                .add_filter("grammar", &["lsys", "json"]);
            let picked = if saving {
                d.set_file_name("tree.lsys").save_file()
            } else {
                d.pick_file()
            };
            let _ = tx.send(picked);
        });
        Dialog { answer, saving }
    }
}

/// The folder a dialog starts in: the file field's, else the working folder.
fn start_dir(field: &str) -> PathBuf {
    Path::new(field.trim())
        .parent()
        .filter(|d| d.is_dir())
        .map(Path::to_path_buf)
        .or_else(|| std::env::current_dir().ok())
        .unwrap_or_else(|| PathBuf::from("."))
}

impl ViewerApp {
    /// Opens the file dialog: the desktop's where there is one, else the in-window browser.
    fn browse(&mut self, saving: bool, in_window: bool) {
        let dir = start_dir(&self.editor.path_field);
        let why = no_native_dialog(|k| std::env::var(k).ok());
        match (in_window, why) {
            (false, None) => {
                self.log("file dialog: the desktop's (XDG portal)");
                self.dialog = Some(Dialog::start(dir, saving));
            }
            (_, why) => {
                self.log(&format!(
                    "file dialog: the in-window browser ({})",
                    why.unwrap_or("asked for")
                ));
                self.browser = Some(Browser::open(dir, saving));
            }
        }
    }

    /// Takes the native dialog's answer, once it has one.
    pub(in crate::view) fn poll_dialog(&mut self) {
        let Some(d) = &self.dialog else { return };
        let answer = match d.answer.try_recv() {
            Ok(a) => a,
            Err(TryRecvError::Empty) => {
                self.egui_repaint_soon();
                return;
            }
            Err(TryRecvError::Disconnected) => None,
        };
        let saving = d.saving;
        self.dialog = None;
        match (answer, saving) {
            (Some(p), false) => self.open_file(&p.to_string_lossy()),
            (Some(p), true) => self.save_grammar(&p),
            (None, _) => self.say("no file chosen"),
        }
    }

    fn egui_repaint_soon(&self) {
        self.egui_ctx
            .request_repaint_after(std::time::Duration::from_millis(200));
    }

    /// The grammar file's path field, `width` wide.
    fn file_field(&mut self, ui: &mut egui::Ui, width: f32) -> egui::Response {
        let field = ui.add(
            egui::TextEdit::singleline(&mut self.editor.path_field)
                .hint_text("grammar file (.lsys, .json, FILE.json:NAME)")
                .desired_width(width),
        );
        self.place("file-field", &field);
        field
    }

    pub(super) fn grammar_section(&mut self, ui: &mut egui::Ui) {
        let preset_now = match &self.params.source {
            Source::Preset(n) => n.clone(),
            Source::File(_) => "(file)".into(),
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
        // The field takes what the buttons leave of the row, or a row of
        // its own in a narrow panel: a row wider than the panel scrolls.
        let in_window = no_native_dialog(|k| std::env::var(k).ok()).is_none();
        let gap = ui.spacing().item_spacing.x;
        let buttons = super::button_width(ui, "Open", false)
            + super::button_width(ui, "Browse…", false)
            + if in_window {
                super::button_width(ui, "in window", true) + gap
            } else {
                0.0
            }
            + 2.0 * gap;
        let beside = ui.available_width() - buttons;
        let own_row = beside < 100.0;
        let mut field = None;
        if own_row {
            field = Some(self.file_field(ui, ui.available_width()));
        }
        ui.horizontal(|ui| {
            let field = match field {
                Some(f) => f,
                None => self.file_field(ui, beside),
            };
            let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            let open = ui
                .button("Open")
                .on_hover_text("open the file named in the field");
            self.place("open-file", &open);
            if open.clicked() || enter {
                let p = self.editor.path_field.trim().to_string();
                if p.is_empty() {
                    self.fail("type a grammar file's path in the field first");
                } else {
                    self.open_file(&p);
                }
            }
            let browse = ui.button("Browse…").on_hover_text("choose a grammar file");
            self.place("browse", &browse);
            if browse.clicked() {
                self.browse(false, false);
            }
            if in_window
                && ui
                    .small_button("in window")
                    .on_hover_text("browse in this window instead of the desktop's dialog")
                    .clicked()
            {
                self.browse(false, true);
            }
        });
        if self.dialog.is_some() {
            ui.label(egui::RichText::new("waiting for the file dialog…").weak());
        }
        if self.editor.json_presets.len() > 1 {
            let now = self.params.json_preset().unwrap_or_default().to_string();
            let mut pick = None;
            egui::ComboBox::from_label("preset in file")
                .selected_text(now.clone())
                .show_ui(ui, |ui| {
                    for n in &self.editor.json_presets {
                        if ui.selectable_label(*n == now, n).clicked() {
                            pick = Some(n.clone());
                        }
                    }
                });
            if let Some(n) = pick {
                self.pick_json_preset(&n);
            }
        }
        ui.horizontal_wrapped(|ui| {
            ui.label(
                egui::RichText::new(format!("editing: {}", self.params.source.label()))
                    .small()
                    .weak(),
            );
            let file = self.params.source.path().map(PathBuf::from);
            let save = ui
                .add_enabled(file.is_some(), egui::Button::new("Save").small())
                .on_hover_text("write the text back to the file it came from")
                .on_disabled_hover_text("a preset has no file: use Save as…");
            self.place("save", &save);
            if save.clicked() {
                if let Some(p) = file {
                    self.save_grammar(&p);
                }
            }
            let save_as = ui
                .add(egui::Button::new("Save as…").small())
                .on_hover_text("write the text to a new file");
            self.place("save-as", &save_as);
            if save_as.clicked() {
                self.browse(true, false);
            }
        });
        self.editor_box(ui);
        match self.editor.error(&self.params.text) {
            Some((line, column, msg)) => {
                let at = if line > 0 {
                    format!("line {line}, column {column}: ")
                } else {
                    String::new()
                };
                ui.colored_label(
                    egui::Color32::from_rgb(255, 110, 100),
                    format!("error: {at}{msg}"),
                );
                ui.label(
                    egui::RichText::new("the last good tree stays on screen")
                        .small()
                        .weak(),
                );
            }
            None => {
                if let Some(g) = &self.editor.parsed {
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

    /// The editor: line numbers beside the text, long lines scrolled, not wrapped.
    fn editor_box(&mut self, ui: &mut egui::Ui) {
        let error_line = self
            .editor
            .error(&self.params.text)
            .map(|e| e.0)
            .filter(|&l| l > 0);
        let lines = self.params.text.split('\n').count().max(1);
        let numbers: String = (1..=lines).map(|n| format!("{n:>3}\n")).collect();
        let mut layouter = |ui: &egui::Ui, buf: &dyn egui::TextBuffer, _wrap: f32| {
            let job = highlight(ui, buf.as_str(), error_line);
            ui.fonts_mut(|f| f.layout_job(job))
        };
        let out = egui::ScrollArea::both()
            .id_salt("grammar-editor-scroll")
            .max_height(320.0)
            .auto_shrink([false, true])
            .show(ui, |ui| {
                ui.horizontal_top(|ui| {
                    ui.add(
                        egui::Label::new(
                            egui::RichText::new(numbers.trim_end_matches('\n'))
                                .monospace()
                                .weak(),
                        )
                        .selectable(false),
                    );
                    egui::TextEdit::multiline(&mut self.params.text)
                        .code_editor()
                        .desired_rows(12)
                        .desired_width(f32::INFINITY)
                        .id_salt("grammar-editor")
                        .layouter(&mut layouter)
                        .show(ui)
                })
                .inner
            })
            .inner;
        self.place("editor", &out.response);
        if self.editor.focus {
            self.editor.focus = false;
            out.response.request_focus();
            self.log("editor focused (Ctrl+E)");
        }
    }

    /// The in-window browser: open a grammar file, or name one to save to.
    pub(super) fn browser_window(&mut self, ctx: &egui::Context) {
        let Some(b) = &mut self.browser else { return };
        let mut open = true;
        let mut chosen: Option<PathBuf> = None;
        let mut go: Option<PathBuf> = None;
        let title = if b.saving {
            "Save the grammar as"
        } else {
            "Open a grammar"
        };
        let mut placed = Vec::new();
        egui::Window::new(title)
            .open(&mut open)
            .default_size([360.0, 420.0])
            .show(ctx, |ui| {
                ui.monospace(b.dir.display().to_string());
                if let Some(e) = &b.error {
                    ui.colored_label(egui::Color32::from_rgb(255, 110, 100), e);
                }
                if b.saving {
                    ui.horizontal(|ui| {
                        ui.label("name");
                        ui.text_edit_singleline(&mut b.name);
                        if ui.button("Save").clicked() && !b.name.trim().is_empty() {
                            chosen = Some(b.dir.join(b.name.trim()));
                        }
                    });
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
                        let r = ui.selectable_label(false, label);
                        // A window's first frame only measures it: nothing
                        // in it takes a click yet, so it is not placed.
                        if !ui.is_sizing_pass() {
                            placed.push((name.clone(), r.clone()));
                        }
                        if r.clicked() {
                            let p = b.dir.join(name);
                            if *is_dir {
                                go = Some(p);
                            } else if b.saving {
                                b.name = name.clone();
                            } else {
                                chosen = Some(p);
                            }
                        }
                    }
                });
            });
        for (name, r) in placed {
            self.place(&format!("browser-{name}"), &r);
        }
        let Some(b) = &mut self.browser else { return };
        let saving = b.saving;
        if let Some(d) = go {
            *b = Browser::open(d, saving);
        }
        match (chosen, saving) {
            (Some(p), false) => {
                self.browser = None;
                self.open_file(&p.to_string_lossy());
            }
            (Some(p), true) => {
                self.browser = None;
                self.save_grammar(&p);
            }
            (None, _) if !open => self.browser = None,
            _ => {}
        }
    }
}

/// The editor's text in monospace, unwrapped, with the erroneous line (1-based) on a red background.
fn highlight(ui: &egui::Ui, text: &str, error_line: Option<usize>) -> egui::text::LayoutJob {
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
    job.wrap.max_width = f32::INFINITY;
    job
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_native_dialog_needs_a_desktop_session() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(no_native_dialog(env(&[])), Some("no session bus"));
        assert_eq!(
            no_native_dialog(env(&[("DBUS_SESSION_BUS_ADDRESS", "unix:path=/run/bus")])),
            Some("no desktop session")
        );
        assert_eq!(
            no_native_dialog(env(&[
                ("DBUS_SESSION_BUS_ADDRESS", "unix:path=/run/bus"),
                ("XDG_CURRENT_DESKTOP", "GNOME")
            ])),
            None
        );
    }

    #[test]
    fn the_browser_lists_folders_then_grammar_files() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        for f in ["b.lsys", "a.json", "notes.txt", ".hidden.lsys"] {
            std::fs::write(dir.path().join(f), "").unwrap();
        }
        let b = Browser::open(dir.path().to_path_buf(), false);
        let names: Vec<_> = b.entries.iter().map(|e| e.0.as_str()).collect();
        assert_eq!(names, ["sub", "a.json", "b.lsys"]);
        let missing = Browser::open(dir.path().join("nope"), false);
        assert!(missing.error.is_some());
    }
}
