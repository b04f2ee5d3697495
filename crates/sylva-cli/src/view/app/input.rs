//! Every input event applied in order, none lost. egui applies a frame's
//! events as one batch: a pointer press moves the keyboard focus at the
//! start of the frame, so text typed before a click in the same frame went
//! to the widget clicked, or nowhere (typing a path and clicking Open at a
//! low frame rate opened a truncated path). [`Ordered`] cuts each frame's
//! events where the keyboard and the pointer buttons take turns and holds
//! the rest for the next frame, which it asks for at once.

use eframe::egui::{Event, RawInput};

/// Which device an event comes from, where it matters for the order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    /// Keys, text, paste, copy, cut, input methods.
    Keyboard,
    /// Pointer buttons (moves and wheel go with either).
    Button,
}

fn side(e: &Event) -> Option<Side> {
    match e {
        Event::Key { .. }
        | Event::Text(_)
        | Event::Paste(_)
        | Event::PasteImage(_)
        | Event::MiddleClickPaste { .. }
        | Event::Copy
        | Event::Cut
        | Event::Ime(_) => Some(Side::Keyboard),
        Event::PointerButton { .. } => Some(Side::Button),
        _ => None,
    }
}

/// Events held back for the next frame.
#[derive(Default)]
pub struct Ordered {
    held: Vec<Event>,
}

impl Ordered {
    /// Puts the held events before this frame's, then keeps only the events
    /// up to the first change between keyboard and pointer buttons; returns
    /// true when some were held back (ask for another frame).
    pub fn split(&mut self, raw: &mut RawInput) -> bool {
        if !self.held.is_empty() {
            let mut all = std::mem::take(&mut self.held);
            all.append(&mut raw.events);
            raw.events = all;
        }
        let mut current = None;
        let cut = raw.events.iter().position(|e| match (current, side(e)) {
            (Some(a), Some(b)) if a != b => true,
            (_, Some(b)) => {
                current = Some(b);
                false
            }
            _ => false,
        });
        if let Some(at) = cut {
            self.held = raw.events.split_off(at);
        }
        !self.held.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eframe::egui::{pos2, Modifiers, PointerButton};

    fn press(pressed: bool) -> Event {
        Event::PointerButton {
            pos: pos2(10.0, 10.0),
            button: PointerButton::Primary,
            pressed,
            modifiers: Modifiers::NONE,
        }
    }

    #[test]
    fn typing_then_clicking_takes_two_frames_in_order() {
        let mut o = Ordered::default();
        let mut raw = RawInput {
            events: vec![
                Event::Text("xyz".into()),
                Event::PointerMoved(pos2(10.0, 10.0)),
                press(true),
                press(false),
                Event::Text("after".into()),
            ],
            ..Default::default()
        };
        assert!(o.split(&mut raw));
        assert_eq!(raw.events.len(), 2, "{:?}", raw.events);
        let mut next = RawInput {
            events: vec![Event::Text("new".into())],
            ..Default::default()
        };
        assert!(o.split(&mut next));
        assert_eq!(next.events, vec![press(true), press(false)]);
        let mut last = RawInput::default();
        assert!(!o.split(&mut last));
        assert_eq!(
            last.events,
            vec![Event::Text("after".into()), Event::Text("new".into())]
        );
    }
}
