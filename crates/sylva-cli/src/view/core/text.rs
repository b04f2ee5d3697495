//! The grammar text as the one source of truth of its own parameters
//! (`theta`, `alpha`, `decay`, `iterations`): reading a key's value as
//! typed, and writing a new value in place, keeping comments and layout,
//! adding the key where it is absent. Works on the `.lsys` format and on the
//! assignment's JSON (keys `theta`, `alpha`, `decay`, `iters`).

use std::ops::Range;

/// A parameter the grammar text holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    /// Rewriting iterations.
    Iterations,
    /// The turtle's rotation angle, radians.
    Theta,
    /// Segment length and root radius.
    Alpha,
    /// Radius factor per segment.
    Decay,
}

impl Key {
    /// Its name in a `.lsys` file.
    pub fn lsys(self) -> &'static str {
        match self {
            Key::Iterations => "iterations",
            Key::Theta => "theta",
            Key::Alpha => "alpha",
            Key::Decay => "decay",
        }
    }

    /// Its name in the assignment's JSON.
    pub fn json(self) -> &'static str {
        match self {
            Key::Iterations => "iters",
            k => k.lsys(),
        }
    }
}

/// The format of a grammar text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// The `.lsys` text format.
    Lsys,
    /// The assignment's JSON, with the preset picked by name when the file holds several.
    Json,
}

/// Where a key's value sits in the text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Found {
    /// Byte range of the value as typed (trimmed, without a comment).
    pub value: Range<usize>,
}

/// Byte ranges of each line's content (without the line break).
fn lines(text: &str) -> impl Iterator<Item = Range<usize>> + '_ {
    let mut start = 0;
    text.split_inclusive('\n').map(move |l| {
        let r = start..start + l.trim_end_matches(['\n', '\r']).len();
        start += l.len();
        r
    })
}

/// What a `.lsys` line holds before its comment: `(key, value range)` for a
/// `key: value` line, `None` for a rule, a comment or a blank line.
fn lsys_key_line(text: &str, line: Range<usize>) -> Option<(&str, Range<usize>)> {
    let raw = &text[line.clone()];
    let content = raw.find('#').map_or(raw, |k| &raw[..k]);
    if content.contains("->") {
        return None;
    }
    let colon = content.find(':')?;
    let key = content[..colon].trim();
    let value = &content[colon + 1..];
    let lead = value.len() - value.trim_start().len();
    let start = line.start + colon + 1 + lead;
    Some((key, start..start + value.trim().len()))
}

/// Finds `key`'s value in a `.lsys` text.
fn find_lsys(text: &str, key: Key) -> Option<Found> {
    lines(text)
        .filter_map(|l| lsys_key_line(text, l))
        .find(|(k, _)| *k == key.lsys())
        .map(|(_, value)| Found { value })
}

/// The value of `key` as typed, if the text has it.
pub fn value<'a>(text: &'a str, format: Format, preset: Option<&str>, key: Key) -> Option<&'a str> {
    find(text, format, preset, key).map(|f| &text[f.value])
}

/// Where `key`'s value is, if the text has it.
pub fn find(text: &str, format: Format, preset: Option<&str>, key: Key) -> Option<Found> {
    match format {
        Format::Lsys => find_lsys(text, key),
        Format::Json => json::object(text, preset)
            .and_then(|obj| json::member(text, obj, key.json()))
            .map(|value| Found { value }),
    }
}

/// `text` with `key` set to `value` (already formatted): the old value is
/// replaced in place; an absent key is added (in `.lsys`, after the last
/// `key:` line, else at the top; in JSON, first in the preset's object).
/// `None` when the text has no place for it (JSON that does not parse).
pub fn set(
    text: &str,
    format: Format,
    preset: Option<&str>,
    key: Key,
    value: &str,
) -> Option<String> {
    if let Some(f) = find(text, format, preset, key) {
        let mut out = String::with_capacity(text.len() + value.len());
        out.push_str(&text[..f.value.start]);
        out.push_str(value);
        out.push_str(&text[f.value.end..]);
        return Some(out);
    }
    let (at, insert) = match format {
        Format::Lsys => {
            let last_key = lines(text)
                .filter(|l| lsys_key_line(text, l.clone()).is_some())
                .last();
            let at = match last_key {
                Some(l) => (l.end + 1).min(text.len()),
                None => 0,
            };
            let before_break = at == text.len() && !text.is_empty() && !text.ends_with('\n');
            let lead = if before_break { "\n" } else { "" };
            (at, format!("{lead}{}: {value}\n", key.lsys()))
        }
        Format::Json => {
            let obj = json::object(text, preset)?;
            let empty = text[obj.start + 1..obj.end - 1].trim().is_empty();
            let sep = if empty { "" } else { ", " };
            (obj.start + 1, format!("\"{}\": {value}{sep}", key.json()))
        }
    };
    let mut out = String::with_capacity(text.len() + insert.len());
    out.push_str(&text[..at]);
    out.push_str(&insert);
    out.push_str(&text[at..]);
    Some(out)
}

/// A number as the text shows it: at most `decimals` decimals, trailing zeros dropped.
pub fn format_number(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// 1-based line and column (characters) of byte `at` in `text`.
pub fn line_column(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |k| k + 1);
    (line, text[start..at].chars().count() + 1)
}

/// Byte offset in a `.lsys` text of symbol `index` (white space skipped) of
/// the axiom (`rule: None`) or of the default successor of `rule`.
pub fn symbol_offset(text: &str, rule: Option<u8>, index: usize) -> Option<usize> {
    for l in lines(text) {
        let raw = &text[l.clone()];
        let content = raw.find('#').map_or(raw, |k| &raw[..k]);
        let body = match (rule, content.find("->")) {
            (None, None) => match lsys_key_line(text, l.clone()) {
                Some(("axiom", v)) => v.start,
                _ => continue,
            },
            (Some(sym), Some(arrow)) => {
                let lhs = content[..arrow].trim();
                if lhs.len() != 1 || lhs.as_bytes()[0] != sym {
                    continue; // another symbol, or a stochastic alternative `X (p)`
                }
                l.start + arrow + 2
            }
            _ => continue,
        };
        let end = l.start + content.len();
        return text[body..end]
            .char_indices()
            .filter(|(_, c)| !c.is_whitespace())
            .nth(index)
            .map(|(k, _)| body + k);
    }
    None
}

/// A small scanner of the assignment's JSON: just enough to find a preset's
/// object and a member's number, skipping strings and nested values.
mod json {
    use std::ops::Range;

    fn skip_ws(b: &[u8], mut i: usize) -> usize {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        i
    }

    /// End (exclusive) of the string starting at `i` (a `"`).
    fn string_end(b: &[u8], mut i: usize) -> Option<usize> {
        i += 1;
        while i < b.len() {
            match b[i] {
                b'\\' => i += 2,
                b'"' => return Some(i + 1),
                _ => i += 1,
            }
        }
        None
    }

    /// End (exclusive) of the value starting at `i`.
    fn value_end(b: &[u8], i: usize) -> Option<usize> {
        match *b.get(i)? {
            b'"' => string_end(b, i),
            b'{' | b'[' => {
                let mut depth = 0usize;
                let mut k = i;
                while k < b.len() {
                    match b[k] {
                        b'"' => {
                            k = string_end(b, k)?;
                            continue;
                        }
                        b'{' | b'[' => depth += 1,
                        b'}' | b']' => {
                            depth -= 1;
                            if depth == 0 {
                                return Some(k + 1);
                            }
                        }
                        _ => {}
                    }
                    k += 1;
                }
                None
            }
            _ => {
                let mut k = i;
                while k < b.len()
                    && !matches!(b[k], b',' | b'}' | b']')
                    && !b[k].is_ascii_whitespace()
                {
                    k += 1;
                }
                Some(k)
            }
        }
    }

    /// The members of the object spanning `obj`: (key without quotes, value range).
    fn members(text: &str, obj: Range<usize>) -> Option<Vec<(&str, Range<usize>)>> {
        let b = text.as_bytes();
        let mut out = Vec::new();
        let mut i = skip_ws(b, obj.start + 1);
        while i < obj.end - 1 {
            if b[i] != b'"' {
                return None;
            }
            let kend = string_end(b, i)?;
            let key = &text[i + 1..kend - 1];
            i = skip_ws(b, kend);
            if b.get(i) != Some(&b':') {
                return None;
            }
            let vstart = skip_ws(b, i + 1);
            let vend = value_end(b, vstart)?;
            out.push((key, vstart..vend));
            i = skip_ws(b, vend);
            if b.get(i) == Some(&b',') {
                i = skip_ws(b, i + 1);
            }
        }
        Some(out)
    }

    /// The byte range of the preset's object: the top-level object itself
    /// for a single preset, else the member named `preset` (or the only one).
    pub fn object(text: &str, preset: Option<&str>) -> Option<Range<usize>> {
        let b = text.as_bytes();
        let start = skip_ws(b, 0);
        if b.get(start) != Some(&b'{') {
            return None;
        }
        let top = start..value_end(b, start)?;
        let m = members(text, top.clone())?;
        if m.iter().any(|(k, _)| *k == "str") {
            return Some(top);
        }
        let pick = match preset {
            Some(p) => m.iter().find(|(k, _)| *k == p),
            None if m.len() == 1 => m.first(),
            None => None,
        }?;
        (b.get(pick.1.start) == Some(&b'{')).then(|| pick.1.clone())
    }

    /// The value range of member `key` of the object spanning `obj`.
    pub fn member(text: &str, obj: Range<usize>, key: &str) -> Option<Range<usize>> {
        members(text, obj)?
            .into_iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str =
        "# my tree\naxiom: FA   # start\ntheta: 18deg\niterations: 5  # a few\nA -> F[+A][-A]\n";

    #[test]
    fn values_are_read_as_typed() {
        let v = |k| value(TEXT, Format::Lsys, None, k);
        assert_eq!(v(Key::Theta), Some("18deg"));
        assert_eq!(v(Key::Iterations), Some("5"));
        assert_eq!(v(Key::Alpha), None);
        assert_eq!(
            value("iterations: 99\n", Format::Lsys, None, Key::Iterations),
            Some("99")
        );
    }

    #[test]
    fn a_value_is_replaced_in_place_keeping_comments_and_layout() {
        let t = set(TEXT, Format::Lsys, None, Key::Iterations, "7").unwrap();
        assert_eq!(
            t,
            TEXT.replace("iterations: 5  # a few", "iterations: 7  # a few")
        );
        let t = set(&t, Format::Lsys, None, Key::Theta, "20deg").unwrap();
        assert!(t.contains("theta: 20deg\n"), "{t}");
    }

    #[test]
    fn an_absent_key_is_added_after_the_last_key() {
        let t = set(TEXT, Format::Lsys, None, Key::Alpha, "0.3").unwrap();
        assert_eq!(
            t,
            TEXT.replace(
                "iterations: 5  # a few\n",
                "iterations: 5  # a few\nalpha: 0.3\n"
            )
        );
        sylva::lsystem::parse(&t, "t").unwrap();
        let t = set("A -> AB", Format::Lsys, None, Key::Decay, "0.9").unwrap();
        assert_eq!(t, "decay: 0.9\nA -> AB");
        let t = set("axiom: A", Format::Lsys, None, Key::Decay, "0.9").unwrap();
        assert_eq!(t, "axiom: A\ndecay: 0.9\n");
    }

    #[test]
    fn json_members_are_edited_in_the_picked_preset() {
        let one = r#"{"theta": 0.3, "alpha": 0.2, "decay": 0.9, "iters": 2, "str": "A", "dict": {"A": {"default": "F[+A]A"}}}"#;
        let two = format!("{{\n  \"First\": {one},\n  \"Second\": {one}\n}}");
        let t = set(&two, Format::Json, Some("Second"), Key::Iterations, "4").unwrap();
        let g = sylva::lsystem::json::parse_json(&t, "t.json", Some("Second")).unwrap();
        assert_eq!(g.iterations, 4);
        let g = sylva::lsystem::json::parse_json(&t, "t.json", Some("First")).unwrap();
        assert_eq!(g.iterations, 2, "the other preset is untouched");
        assert_eq!(
            value(&t, Format::Json, Some("Second"), Key::Alpha),
            Some("0.2")
        );
        let lone = r#"{"str": "A", "dict": {}}"#;
        let t = set(lone, Format::Json, None, Key::Theta, "0.5").unwrap();
        assert_eq!(t, r#"{"theta": 0.5, "str": "A", "dict": {}}"#);
        assert_eq!(set("not json", Format::Json, None, Key::Theta, "1"), None);
    }

    #[test]
    fn numbers_are_short_and_positions_are_line_column() {
        assert_eq!(format_number(0.314159, 4), "0.3142");
        assert_eq!(format_number(2.0, 4), "2");
        assert_eq!(format_number(-0.00001, 3), "0");
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
        let at = symbol_offset(TEXT, None, 1).unwrap();
        assert_eq!(&TEXT[at..at + 1], "A");
        assert_eq!(line_column(TEXT, at), (2, 9));
        let at = symbol_offset(TEXT, Some(b'A'), 3).unwrap();
        assert_eq!(&TEXT[at..at + 1], "A");
        assert_eq!(line_column(TEXT, at), (5, 9));
        assert_eq!(symbol_offset(TEXT, Some(b'B'), 0), None);
    }
}
