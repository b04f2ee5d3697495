//! Every input event applied in order, none lost. egui applies a frame's
//! events as one batch: a pointer press moves the keyboard focus at the
//! start of the frame, so text typed before a click in the same frame went
//! to the widget clicked, or nowhere (typing a path and clicking Open at a
//! low frame rate opened a truncated path). And a press released within
//! the same frame never shows the button down at the frame's end, which is
//! when a slider moves to the pointer, so a quick click on a slider was
//! lost at a low frame rate. [`Ordered`] cuts each frame's events where the
//! keyboard and the pointer buttons take turns, and before a button's
//! release that follows its press, and holds the rest for the next frame,
//! which it asks for at once. A frame that hands on held events is dated
//! a millisecond after the frame they were held from: they happened then,
//! and egui times a click from its press to its release (a press and
//! release a slow frame apart would otherwise be a long press, no click).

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
    /// The time of the last frame handed on, egui's clock.
    last_time: Option<f64>,
}

impl Ordered {
    /// Puts the held events before this frame's, then keeps only the events
    /// up to the first change between keyboard and pointer buttons or the
    /// first release of a button pressed in this frame; returns true when
    /// some were held back (ask for another frame).
    pub fn split(&mut self, raw: &mut RawInput) -> bool {
        if !self.held.is_empty() {
            let mut all = std::mem::take(&mut self.held);
            all.append(&mut raw.events);
            raw.events = all;
            if let (Some(t), Some(now)) = (self.last_time, raw.time) {
                raw.time = Some(now.min(t + 1e-3));
            }
        }
        self.last_time = raw.time;
        let mut current = None;
        let mut pressed = Vec::new();
        let cut = raw.events.iter().position(|e| {
            if let Event::PointerButton {
                button,
                pressed: down,
                ..
            } = e
            {
                if !down && pressed.contains(button) {
                    return true;
                }
                if *down {
                    pressed.push(*button);
                }
            }
            match (current, side(e)) {
                (Some(a), Some(b)) if a != b => true,
                (_, Some(b)) => {
                    current = Some(b);
                    false
                }
                _ => false,
            }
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
        // The click's press ends a frame with the button down, its release
        // starts the next.
        assert_eq!(next.events, vec![press(true)]);
        let mut release = RawInput::default();
        assert!(o.split(&mut release));
        assert_eq!(release.events, vec![press(false)]);
        let mut last = RawInput::default();
        assert!(!o.split(&mut last));
        assert_eq!(
            last.events,
            vec![Event::Text("after".into()), Event::Text("new".into())]
        );
    }

    #[test]
    fn held_events_keep_the_time_they_were_held_from() {
        let mut o = Ordered::default();
        let mut raw = RawInput {
            time: Some(10.0),
            events: vec![press(true), press(false)],
            ..Default::default()
        };
        assert!(o.split(&mut raw));
        // The release, handed on 1.5 s later by the clock, is dated just
        // after the press: egui sees a quick click.
        let mut next = RawInput {
            time: Some(11.5),
            ..Default::default()
        };
        assert!(!o.split(&mut next));
        assert_eq!(next.events, vec![press(false)]);
        assert_eq!(next.time, Some(10.001));
        // A frame without held events keeps its own time.
        let mut later = RawInput {
            time: Some(13.0),
            ..Default::default()
        };
        assert!(!o.split(&mut later));
        assert_eq!(later.time, Some(13.0));
    }

    #[test]
    fn a_quick_click_spans_two_frames_and_a_drag_is_kept_whole() {
        let mut o = Ordered::default();
        let moved = |x| Event::PointerMoved(pos2(x, 10.0));
        let mut raw = RawInput {
            events: vec![
                moved(1.0),
                press(true),
                moved(2.0),
                press(false),
                moved(3.0),
            ],
            ..Default::default()
        };
        assert!(o.split(&mut raw));
        assert_eq!(raw.events, vec![moved(1.0), press(true), moved(2.0)]);
        let mut next = RawInput::default();
        assert!(!o.split(&mut next));
        assert_eq!(next.events, vec![press(false), moved(3.0)]);
        // A release whose press came in an earlier frame is not held.
        let mut up = RawInput {
            events: vec![moved(4.0), press(false), moved(5.0)],
            ..Default::default()
        };
        assert!(!o.split(&mut up));
        assert_eq!(up.events.len(), 3);
    }
}
