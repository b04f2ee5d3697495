//! The keyboard as one table: each key, its modifiers, what it does and its
//! hint. The table drives the key handling and writes the keys hint under
//! the panel's title, so the two cannot disagree.

use eframe::egui::{Key, Modifiers};

/// What a key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// A new seed for a stochastic tree.
    NewSeed,
    /// Frame the tree.
    Frame,
    /// Back to the scene's camera.
    Camera,
    /// Play or pause the wind.
    Play,
    /// One step of the wind.
    Step,
    /// The wind back to rest.
    Rest,
    /// Hide or show the side panel.
    HidePanel,
    /// Put the cursor in the grammar editor.
    Editor,
}

/// One key of the table.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    /// The key.
    pub key: Key,
    /// The modifiers held with it.
    pub modifiers: Modifiers,
    /// What it does.
    pub action: Action,
    /// How the hint names the key (empty: a second key for an action, not in the hint).
    pub label: &'static str,
    /// What the hint says it does.
    pub hint: &'static str,
    /// Works while a text field has the keyboard (a key with Ctrl does not type).
    pub in_text: bool,
}

const fn key(key: Key, action: Action, label: &'static str, hint: &'static str) -> Binding {
    Binding {
        key,
        modifiers: Modifiers::NONE,
        action,
        label,
        hint,
        in_text: false,
    }
}

/// Every key.
pub const KEYS: &[Binding] = &[
    key(Key::F, Action::Frame, "F", "frame"),
    key(Key::C, Action::Camera, "C", "camera"),
    key(Key::Space, Action::NewSeed, "space", "new seed"),
    key(Key::P, Action::Play, "P", "play"),
    key(Key::S, Action::Step, "S", "step"),
    key(Key::Period, Action::Step, "", "step"),
    key(Key::R, Action::Rest, "R", "rest"),
    key(Key::H, Action::HidePanel, "H", "hide panel"),
    Binding {
        modifiers: Modifiers::CTRL,
        in_text: true,
        ..key(Key::E, Action::Editor, "Ctrl+E", "editor")
    },
];

/// The mouse gestures, before the keys in the hint.
const GESTURES: &str = "drag: orbit · right/shift-drag: pan · wheel: zoom";

/// The keys hint: the gestures, then every labelled key of [`KEYS`].
pub fn hint() -> String {
    let mut s = GESTURES.to_string();
    for b in KEYS.iter().filter(|b| !b.label.is_empty()) {
        s.push_str(&format!(" · {}: {}", b.label, b.hint));
    }
    s
}

/// The actions of this frame's key presses, in the table's order; only the
/// keys that work in a text field when one has the keyboard.
pub fn pressed(input: &mut eframe::egui::InputState, text_has_keyboard: bool) -> Vec<Action> {
    let mut out = Vec::new();
    for b in KEYS {
        if text_has_keyboard && !b.in_text {
            continue;
        }
        if input.consume_key(b.modifiers, b.key) && !out.contains(&b.action) {
            out.push(b.action);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hint_is_written_from_the_table() {
        let h = hint();
        for b in KEYS.iter().filter(|b| !b.label.is_empty()) {
            assert!(h.contains(&format!("{}: {}", b.label, b.hint)), "{h}");
        }
        assert_eq!(
            h.matches("step").count(),
            1,
            "a second key is not repeated: {h}"
        );
        assert!(h.starts_with("drag: orbit"));
        // Every action has a key.
        for a in [
            Action::NewSeed,
            Action::Frame,
            Action::Camera,
            Action::Play,
            Action::Step,
            Action::Rest,
            Action::HidePanel,
            Action::Editor,
        ] {
            assert!(KEYS.iter().any(|b| b.action == a), "{a:?}");
        }
    }
}
