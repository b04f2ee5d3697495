//! The editor part: the grammar text's last good parse, its errors (the
//! parser's, and a stray `]` traced back from the turtle), the file it came
//! from (watched for changes on disk), and what picking a scene, a preset or
//! a file does to the text. The text is the one source of truth of the
//! grammar's parameters: picking writes them into it, fields edit it in
//! place, and every good parse is what the tree is grown from.

use super::ViewerApp;
use crate::view::core::brackets::{self, Stray};
use crate::view::core::camera::Orbit;
use crate::view::core::params::{Params, Source};
use crate::view::core::text::Key;
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use sylva::lsystem::{Grammar, ParseError};
use sylva::scene::SceneId;

/// Largest grammar file the editor opens.
pub const MAX_GRAMMAR_FILE: u64 = 8 << 20;

/// A grammar file watched for changes on disk.
struct Watch {
    path: PathBuf,
    modified: Option<std::time::SystemTime>,
    /// The text as read: edits in the window stop the reloads.
    text: String,
    checked: Instant,
}

fn modified(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

fn hash_text(s: &str) -> u64 {
    let mut h = DefaultHasher::new();
    s.hash(&mut h);
    h.finish()
}

/// The grammar editor's state.
pub struct Editor {
    /// The last good parse of the text (what the tree is grown from).
    pub parsed: Option<Grammar>,
    /// Hash of the grammar `parsed` holds (comments and layout do not regrow the tree).
    pub parsed_hash: u64,
    /// Hash of the last text parsed (good or bad).
    seen_hash: u64,
    /// The text's parse error, if any.
    pub parse_error: Option<ParseError>,
    /// A stray `]` the turtle met, traced back to the text, with the hash of that text.
    pub stray: Option<(u64, Stray)>,
    /// The presets of an opened JSON file with several.
    pub json_presets: Vec<String>,
    /// The path typed in the file field.
    pub path_field: String,
    /// Put the cursor in the editor on the next frame.
    pub focus: bool,
    watch: Option<Watch>,
}

impl Editor {
    /// The editor of `params`' text, with `path_field` in the file field.
    pub fn new(params: &Params, path_field: String) -> Editor {
        let json_presets = match params.source.path() {
            Some(p) if p.ends_with(".json") => sylva::lsystem::json::preset_names(&params.text),
            _ => Vec::new(),
        };
        Editor {
            parsed: None,
            parsed_hash: 0,
            seen_hash: 0,
            parse_error: None,
            stray: None,
            json_presets,
            path_field,
            focus: false,
            watch: None,
        }
    }

    /// Does the grammar have stochastic rules?
    pub fn stochastic(&self) -> bool {
        self.parsed.as_ref().is_some_and(|g| g.is_stochastic())
    }

    /// Is a file being watched for changes?
    pub fn watching(&self) -> bool {
        self.watch.is_some()
    }

    /// The stray bracket of the current text, if the turtle met one.
    pub fn stray_now(&self, text: &str) -> Option<&Stray> {
        self.stray
            .as_ref()
            .filter(|(h, _)| *h == hash_text(text))
            .map(|(_, s)| s)
    }

    /// The grammar's error as (line, column, message), if any: the parser's,
    /// or the turtle's stray bracket traced back to the text.
    pub fn error(&self, text: &str) -> Option<(usize, usize, String)> {
        match (&self.parse_error, self.stray_now(text)) {
            (Some(e), _) => Some((e.line, e.column, e.kind.to_string())),
            (None, Some(s)) => Some((s.line, s.column, s.message.clone())),
            (None, None) => None,
        }
    }

    /// Parse the text again on the next frame (same text, another source).
    pub fn reparse_soon(&mut self) {
        self.seen_hash = 0;
    }
}

impl ViewerApp {
    /// Shows one of the assignment's scenes with its parameters and camera:
    /// always that scene's tree, whatever was shown before.
    pub(in crate::view) fn pick_scene(&mut self, id: SceneId) {
        self.params = Params::of_scene(id);
        let spec = id.spec();
        self.orbit = Orbit::of_camera(&spec.camera, spec.world.ground.is_some());
        self.view.fit_width = spec.tree_offsets.len() > 1;
        self.builds.frame_next = false;
        self.builds.scene_camera = true;
        self.editor.json_presets.clear();
        self.editor.path_field.clear();
        self.say(format!("scene {} ({})", id.name(), spec.title));
    }

    /// Shows a built-in preset with its own parameters and mode.
    pub(in crate::view) fn pick_preset(&mut self, name: &str) {
        let Some(text) = sylva::preset::text(name) else {
            self.fail(format!("no preset `{name}`"));
            return;
        };
        self.params.leave_scene();
        self.params.source = Source::Preset(name.to_string());
        self.params.text = text.to_string();
        if let Ok(g) = self.params.parse() {
            self.params.take_grammar_mode(&g);
        }
        self.editor.json_presets.clear();
        self.editor.path_field.clear();
        self.builds.frame_next = true;
        self.say(format!("preset {name}"));
    }

    /// Opens a grammar file (`.lsys`, `.json`, `FILE.json:NAME`) into the editor.
    pub(in crate::view) fn open_file(&mut self, spec: &str) {
        let (source, text, names) = match read_grammar_file(spec) {
            Ok(r) => r,
            Err(e) => return self.fail(format!("cannot open {spec}: {e:#}")),
        };
        self.params.leave_scene();
        self.params.source = source;
        self.params.text = text;
        self.editor.json_presets = names;
        if self.editor.json_presets.len() > 1
            && self
                .params
                .source
                .json_parts()
                .is_some_and(|(_, n)| n.is_none())
        {
            let first = self.editor.json_presets[0].clone();
            if let Source::File(p) = &mut self.params.source {
                *p = format!("{p}:{first}");
            }
        }
        if let Ok(g) = self.params.parse() {
            self.params.take_grammar_mode(&g);
        }
        self.editor.path_field = spec.to_string();
        self.builds.frame_next = true;
        self.editor.watch = self.params.source.path().map(|p| Watch {
            path: PathBuf::from(p),
            modified: modified(Path::new(p)),
            text: self.params.text.clone(),
            checked: Instant::now(),
        });
        self.say(format!("opened {spec}"));
    }

    /// Reloads the opened file when another editor changed it (twice a second).
    pub(super) fn check_file(&mut self) {
        let Some(w) = &mut self.editor.watch else {
            return;
        };
        if w.checked.elapsed() < Duration::from_millis(500) {
            return;
        }
        w.checked = Instant::now();
        if self.params.text != w.text || self.params.source.path() != w.path.to_str() {
            self.editor.watch = None; // edited here, or another source: stop watching
            return;
        }
        let now = modified(&w.path);
        if now == w.modified {
            return;
        }
        w.modified = now;
        let read = sylva::output::read_limited(&w.path, MAX_GRAMMAR_FILE, "editor's")
            .ok()
            .and_then(|b| String::from_utf8(b).ok());
        if let Some(text) = read {
            w.text = text.clone();
            self.params.text = text;
            let msg = format!("reloaded {}", w.path.display());
            self.say(msg);
        }
    }

    /// Picks one preset of a JSON file with several.
    pub(in crate::view) fn pick_json_preset(&mut self, name: &str) {
        if let Some(path) = self.params.source.path().map(str::to_string) {
            self.params.source = Source::File(format!("{path}:{name}"));
            self.editor.reparse_soon();
            if let Ok(g) = self.params.parse() {
                self.params.take_grammar_mode(&g);
            }
            self.builds.frame_next = true;
        }
    }

    /// A field edited a grammar key: its value is written into the text in place.
    pub(in crate::view) fn set_key(&mut self, key: Key, value: &str) {
        if !self.params.set_text_value(key, value) {
            self.fail(format!(
                "cannot set {} in this text: fix the grammar first",
                key.lsys()
            ));
        }
    }

    /// Writes the editor's text to `path` (Save, Save as).
    pub(in crate::view) fn save_grammar(&mut self, path: &Path) {
        let text = self.params.text.clone();
        match crate::output::write_atomic(path, |w| Ok(w.write_all(text.as_bytes())?)) {
            Ok(()) => {
                let p = path.to_string_lossy().to_string();
                self.params.scene = None;
                self.params.source = Source::File(p.clone());
                self.editor.path_field = p;
                self.say(format!("wrote {}", path.display()));
            }
            Err(e) => self.fail(format!("{e:#}")),
        }
    }

    /// Parses the editor's text when it changed. A good parse is the tree's
    /// grammar, with its own iterations, theta, alpha and decay.
    pub(super) fn reparse(&mut self) {
        let h = hash_text(&self.params.text) ^ hash_text(&self.params.source.label());
        if h == self.editor.seen_hash {
            return;
        }
        self.editor.seen_hash = h;
        match self.params.parse() {
            Ok(g) => {
                if self.editor.parse_error.take().is_some() {
                    self.log("grammar ok");
                }
                let key = hash_text(&format!("{g:?}"));
                if key != self.editor.parsed_hash {
                    self.log(&format!(
                        "grammar ok: axiom of {} symbols, {} rules, {} iterations",
                        g.axiom.len(),
                        g.rules.len(),
                        g.iterations
                    ));
                }
                // Key the build on the grammar, not the text: comments and
                // blank lines do not regrow the tree.
                self.editor.parsed_hash = key;
                self.editor.parsed = Some(g);
            }
            Err(e) => {
                if self.editor.parse_error.as_ref() != Some(&e) {
                    self.log(&format!(
                        "grammar error at {}:{}: {} (keeping the last good tree)",
                        e.line, e.column, e.kind
                    ));
                }
                self.editor.parse_error = Some(e);
            }
        }
    }

    /// The turtle met a `]` with nothing to pop: find it in the text, and
    /// show it as the grammar's error.
    pub(super) fn trace_stray(&mut self, position: usize) {
        let Some(g) = &self.editor.parsed else { return };
        let stochastic = self.params.stochastic && g.is_stochastic();
        let found = brackets::stray_pop(g, &self.params.text, g.iterations, stochastic)
            .unwrap_or_else(|| Stray {
                line: 0,
                column: 0,
                message: format!(
                    "`]` at symbol {position} of the rewritten string has no matching `[`"
                ),
            });
        self.log(&format!(
            "grammar error at {}:{}: {} (keeping the last good tree)",
            found.line, found.column, found.message
        ));
        self.editor.stray = Some((hash_text(&self.params.text), found));
    }
}

/// Reads a grammar file for the editor: its source, text and (JSON) preset names.
pub fn read_grammar_file(spec: &str) -> anyhow::Result<(Source, String, Vec<String>)> {
    use anyhow::Context;
    let (path, name) = match spec.rsplit_once(':') {
        Some((p, n)) if !Path::new(spec).exists() && p.ends_with(".json") => (p, Some(n)),
        _ => (spec, None),
    };
    let meta = std::fs::metadata(path).with_context(|| format!("cannot read {path}"))?;
    if meta.is_dir() {
        anyhow::bail!("{path} is a folder, not a grammar file");
    }
    let bytes = sylva::output::read_limited(Path::new(path), MAX_GRAMMAR_FILE, "editor's")?;
    let text = String::from_utf8(bytes).with_context(|| format!("{path} is not UTF-8 text"))?;
    let names = if path.ends_with(".json") {
        sylva::lsystem::json::preset_names(&text)
    } else {
        Vec::new()
    };
    let source = match name {
        Some(n) => Source::File(format!("{path}:{n}")),
        None => Source::File(path.to_string()),
    };
    Ok((source, text, names))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grammar_files_open_with_their_presets() {
        let dir = tempfile::tempdir().unwrap();
        let json = dir.path().join("two.json");
        let one = r#"{"theta": 0.3, "alpha": 0.2, "decay": 0.9, "iters": 2, "str": "A", "dict": {"A": {"default": "F[+A]A"}}}"#;
        std::fs::write(&json, format!(r#"{{"First": {one}, "Second": {one}}}"#)).unwrap();
        let p = json.to_str().unwrap();
        let (source, text, names) = read_grammar_file(p).unwrap();
        assert_eq!(source, Source::File(p.to_string()));
        assert_eq!(names, vec!["First".to_string(), "Second".to_string()]);
        let params = Params {
            source: Source::File(format!("{p}:Second")),
            text,
            ..Params::default()
        };
        assert_eq!(params.parse().unwrap().iterations, 2);
        let (source, _, _) = read_grammar_file(&format!("{p}:Second")).unwrap();
        assert_eq!(source, Source::File(format!("{p}:Second")));
        let e = read_grammar_file(dir.path().to_str().unwrap()).unwrap_err();
        assert!(e.to_string().contains("folder"), "{e}");
        let e = read_grammar_file("/no/such/file.lsys").unwrap_err();
        assert!(e.to_string().contains("/no/such/file.lsys"), "{e}");
    }
}
