//! The hand-written grammar format (`.lsys`): `key: value` lines and rules
//! `X -> successor` or `X (p) -> successor`; `#` starts a comment. A file
//! with `turtle: abop` is the textbook dialect, read by `parse_abop`.

use super::grammar::{
    check_parameter, check_probability, check_probability_sum, is_symbol, Grammar,
    StochasticSuccessor, MAX_ITERATIONS,
};
use super::look::Look;
use std::fmt;

/// Where a grammar went wrong: source name, 1-based line and column (0 when
/// the format keeps no position, as for JSON values), and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ParseError {
    /// File name or preset name the text came from.
    pub source_name: String,
    /// 1-based line; 0 when unknown.
    pub line: usize,
    /// 1-based column (characters); 0 when unknown.
    pub column: usize,
    /// What is wrong.
    pub kind: ParseErrorKind,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "{}:{}:{}: {}",
                self.source_name, self.line, self.column, self.kind
            )
        } else {
            write!(f, "{}: {}", self.source_name, self.kind)
        }
    }
}

/// The kinds of grammar error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParseErrorKind {
    /// A `key:` that the format does not know.
    #[error("unknown key `{0}` (known: name, axiom, theta, alpha, decay, iterations, turtle, leaves, bark, leaf, leaves_density, leaves_cutoff, leaf_size)")]
    UnknownKey(String),
    /// A `key:` that the textbook dialect does not know.
    #[error("unknown key `{key}` (known: {known})")]
    UnknownKeyIn {
        /// The key (a short excerpt).
        key: String,
        /// The keys of the dialect.
        known: &'static str,
    },
    /// `turtle:` names no known turtle.
    #[error("unknown turtle `{0}` (known: tp3, abop)")]
    UnknownTurtle(String),
    /// A syntax or meaning error of the textbook dialect.
    #[error("{0}")]
    Syntax(String),
    /// Brackets that cannot balance, found at parse time.
    #[error("{0}")]
    Unbalanced(String),
    /// The same key twice.
    #[error("`{key}` is given twice (first on line {first_line})")]
    DuplicateKey { key: String, first_line: usize },
    /// A line that is neither `key: value` nor a rule.
    #[error("expected a rule `X -> successor` (missing `->`) or `key: value`")]
    MissingArrow,
    /// Left of `->` is not one symbol.
    #[error("a rule's left side must be one symbol, found `{0}`")]
    BadPredecessor(String),
    /// A byte that cannot be a symbol.
    #[error("`{0}` is not a symbol (symbols are printable ASCII characters other than `#`)")]
    InvalidSymbol(char),
    /// A value that does not parse as a number.
    #[error("`{key}`: `{text}` is not a number")]
    BadNumber { key: String, text: String },
    /// A number that is out of range, NaN or infinite.
    #[error("{0}")]
    BadValue(String),
    /// A probability outside (0, 1] or a bad sum.
    #[error("symbol `{symbol}`: {message}")]
    Probability { symbol: char, message: String },
    /// Two successors without probability for one symbol.
    #[error("symbol `{symbol}` has two default rules (first on line {first_line})")]
    DuplicateDefault { symbol: char, first_line: usize },
    /// `axiom:` with nothing after it.
    #[error("the axiom is empty")]
    EmptyAxiom,
    /// No `axiom:` line.
    #[error("no `axiom:` line")]
    MissingAxiom,
    /// Iterations over [`MAX_ITERATIONS`].
    #[error("iterations = {0} is over the limit of {MAX_ITERATIONS}")]
    TooManyIterations(u64),
    /// JSON that does not parse, or has the wrong shape.
    #[error("{0}")]
    Json(String),
}

/// One line being parsed: where it comes from and its text.
pub(super) struct Cursor<'a> {
    pub(super) source: &'a str,
    pub(super) line: usize,
    pub(super) text: &'a str,
}

impl Cursor<'_> {
    /// An error at byte `byte` of the line (its column counted in characters).
    pub(super) fn err_at(&self, byte: usize, kind: ParseErrorKind) -> ParseError {
        let column = self.text[..byte.min(self.text.len())].chars().count() + 1;
        ParseError {
            source_name: self.source.to_string(),
            line: self.line,
            column,
            kind,
        }
    }
    fn offset_of(&self, part: &str) -> usize {
        part.as_ptr() as usize - self.text.as_ptr() as usize
    }
}

/// Parses the text format. `source_name` (a file name) is used in errors.
/// A UTF-8 byte-order mark at the start is skipped; `turtle: abop` anywhere
/// in the file selects the textbook dialect.
pub fn parse(text: &str, source_name: &str) -> Result<Grammar, ParseError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if dialect(text, source_name)? == Dialect::Abop {
        return super::parse_abop::parse_abop(text, source_name);
    }
    parse_tp3(text, source_name)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Dialect {
    Tp3,
    Abop,
}

/// The dialect a file's `turtle:` line asks for (tp3 without one).
fn dialect(text: &str, source_name: &str) -> Result<Dialect, ParseError> {
    for (i, raw) in text.lines().enumerate() {
        let content = raw.find('#').map_or(raw, |k| &raw[..k]);
        if content.contains("->") {
            continue;
        }
        let Some((key, value)) = content.split_once(':') else {
            continue;
        };
        if key.trim() != "turtle" {
            continue;
        }
        return match value.trim() {
            "tp3" => Ok(Dialect::Tp3),
            "abop" => Ok(Dialect::Abop),
            other => {
                let cur = Cursor {
                    source: source_name,
                    line: i + 1,
                    text: raw,
                };
                let at = key.len() + 1 + (value.len() - value.trim_start().len());
                let kind = ParseErrorKind::UnknownTurtle(super::expr::excerpt(other));
                Err(cur.err_at(at, kind))
            }
        };
    }
    Ok(Dialect::Tp3)
}

fn parse_tp3(text: &str, source_name: &str) -> Result<Grammar, ParseError> {
    let mut g = Grammar {
        name: source_name.to_string(),
        source: source_name.to_string(),
        ..Grammar::default()
    };
    let mut seen_keys: Vec<(String, usize)> = Vec::new();
    let mut default_line = [0usize; 256];
    let mut stochastic_line = [0usize; 256];
    let mut axiom_seen = false;
    let mut axiom_place = (0usize, "", 0usize);

    for (i, raw) in text.lines().enumerate() {
        let cur = Cursor {
            source: source_name,
            line: i + 1,
            text: raw,
        };
        let content = match raw.find('#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        if content.trim().is_empty() {
            continue;
        }
        if let Some(arrow) = content.find("->") {
            parse_rule(
                &cur,
                content,
                arrow,
                &mut g,
                &mut default_line,
                &mut stochastic_line,
            )?;
            continue;
        }
        let Some(colon) = content.find(':') else {
            let start = content.len() - content.trim_start().len();
            return Err(cur.err_at(start, ParseErrorKind::MissingArrow));
        };
        let key_part = &content[..colon];
        let key = key_part.trim();
        let key_at = cur.offset_of(key_part) + (key_part.len() - key_part.trim_start().len());
        let value_part = &content[colon + 1..];
        let value = value_part.trim();
        let value_at =
            cur.offset_of(value_part) + (value_part.len() - value_part.trim_start().len());
        if let Some((_, first)) = seen_keys.iter().find(|(k, _)| k == key) {
            let kind = ParseErrorKind::DuplicateKey {
                key: super::expr::excerpt(key),
                first_line: *first,
            };
            return Err(cur.err_at(key_at, kind));
        }
        seen_keys.push((key.to_string(), cur.line));
        match key {
            "name" => g.name = value.to_string(),
            "turtle" => {} // `tp3`: checked by `dialect`
            "axiom" => {
                g.axiom = symbols(&cur, value, value_at)?;
                if g.axiom.is_empty() {
                    return Err(cur.err_at(value_at, ParseErrorKind::EmptyAxiom));
                }
                axiom_seen = true;
                axiom_place = (cur.line, raw, value_at);
            }
            "theta" => g.theta = angle_value(&cur, key, value, value_at)?,
            "alpha" => g.alpha = number(&cur, key, value, value_at, false)?,
            "decay" => g.decay = number(&cur, key, value, value_at, false)?,
            "iterations" => {
                let n: u64 = value.parse().map_err(|_| {
                    let kind = ParseErrorKind::BadValue(format!(
                        "`iterations`: `{}` is not a whole number >= 0",
                        super::expr::excerpt(value)
                    ));
                    cur.err_at(value_at, kind)
                })?;
                if n > MAX_ITERATIONS as u64 {
                    return Err(cur.err_at(value_at, ParseErrorKind::TooManyIterations(n)));
                }
                g.iterations = n as u32;
            }
            _ if Look::is_key(key) => g
                .look
                .set(key, value)
                .map_err(|m| cur.err_at(value_at, ParseErrorKind::BadValue(m)))?,
            _ => {
                let kind = ParseErrorKind::UnknownKey(super::expr::excerpt(key));
                return Err(cur.err_at(key_at, kind));
            }
        }
    }
    if !axiom_seen {
        let line = text.lines().count().max(1);
        return Err(ParseError {
            source_name: source_name.to_string(),
            line,
            column: 1,
            kind: ParseErrorKind::MissingAxiom,
        });
    }
    let (line, raw, at) = axiom_place;
    check_axiom_brackets(
        &g,
        &Cursor {
            source: source_name,
            line,
            text: raw,
        },
        at,
    )?;
    for (&sym, rule) in &g.rules {
        if let Err(message) = check_probability_sum(&rule.stochastic) {
            return Err(ParseError {
                source_name: source_name.to_string(),
                line: stochastic_line[sym as usize],
                column: 1,
                kind: ParseErrorKind::Probability {
                    symbol: sym as char,
                    message,
                },
            });
        }
    }
    Ok(g)
}

fn parse_rule(
    cur: &Cursor<'_>,
    content: &str,
    arrow: usize,
    g: &mut Grammar,
    default_line: &mut [usize; 256],
    stochastic_line: &mut [usize; 256],
) -> Result<(), ParseError> {
    let base = cur.offset_of(content);
    let lhs = &content[..arrow];
    let succ_part = &content[arrow + 2..];
    let succ_at = base + arrow + 2;
    let lhs_trim = lhs.trim();
    let lhs_at = base + (lhs.len() - lhs.trim_start().len());
    let (pred_text, prob) = match (lhs_trim.find('('), lhs_trim.ends_with(')')) {
        (Some(open), true) => {
            let inner = &lhs_trim[open + 1..lhs_trim.len() - 1];
            let at = lhs_at + open + 1;
            let p: f64 = inner.trim().parse().map_err(|_| {
                let kind = ParseErrorKind::BadNumber {
                    key: "probability".into(),
                    text: super::expr::excerpt(inner),
                };
                cur.err_at(at, kind)
            })?;
            (lhs_trim[..open].trim_end(), Some((p, at)))
        }
        _ => (lhs_trim, None),
    };
    let pred = match pred_text.as_bytes() {
        [b] if is_symbol(*b) => *b,
        [] => return Err(cur.err_at(lhs_at, ParseErrorKind::BadPredecessor(String::new()))),
        _ => {
            return Err(cur.err_at(
                lhs_at,
                ParseErrorKind::BadPredecessor(super::expr::excerpt(pred_text)),
            ))
        }
    };
    let successor = symbols(cur, succ_part, succ_at)?;
    let rule = g.rules.entry(pred).or_default();
    match prob {
        None => {
            if rule.default.is_some() {
                let first_line = default_line[pred as usize];
                let kind = ParseErrorKind::DuplicateDefault {
                    symbol: pred as char,
                    first_line,
                };
                return Err(cur.err_at(lhs_at, kind));
            }
            rule.default = Some(successor);
            default_line[pred as usize] = cur.line;
        }
        Some((probability, at)) => {
            if let Err(message) = check_probability(probability) {
                let kind = ParseErrorKind::Probability {
                    symbol: pred as char,
                    message,
                };
                return Err(cur.err_at(at, kind));
            }
            if stochastic_line[pred as usize] == 0 {
                stochastic_line[pred as usize] = cur.line;
            }
            rule.stochastic.push(StochasticSuccessor {
                probability,
                successor,
            });
        }
    }
    Ok(())
}

/// The symbols of `text` (white space ignored); `at` is `text`'s byte offset in the line.
fn symbols(cur: &Cursor<'_>, text: &str, at: usize) -> Result<Vec<u8>, ParseError> {
    let mut out = Vec::with_capacity(text.len());
    for (k, ch) in text.char_indices() {
        if ch.is_whitespace() {
            continue;
        }
        if !ch.is_ascii() || !is_symbol(ch as u8) {
            return Err(cur.err_at(at + k, ParseErrorKind::InvalidSymbol(ch)));
        }
        out.push(ch as u8);
    }
    Ok(out)
}

/// When rewriting keeps the axiom's bracket structure, an unmatched `]` or
/// `[` in the axiom (which starts at byte `at` of its line) is an error here,
/// at its column, rather than later in the turtle.
pub(super) fn check_axiom_brackets(
    g: &Grammar,
    cur: &Cursor<'_>,
    at: usize,
) -> Result<(), ParseError> {
    let Some((k, close)) = super::grammar::unmatched_bracket(&g.axiom) else {
        return Ok(());
    };
    if !g.brackets_conserved() {
        return Ok(());
    }
    let want = if close { b']' } else { b'[' };
    let nth = g.axiom[..k].iter().filter(|&&b| b == want).count();
    let byte = cur.text[at..]
        .char_indices()
        .filter(|&(_, c)| c == want as char)
        .nth(nth)
        .map_or(at, |(q, _)| at + q);
    let message = if close {
        "this `]` of the axiom closes no `[` (no rule can open one before it)"
    } else {
        "this `[` of the axiom is never closed (no rule can close it)"
    };
    Err(cur.err_at(byte, ParseErrorKind::Unbalanced(message.into())))
}

/// An angle: radians, or degrees written `18deg` / `18°`.
pub(super) fn angle_value(
    cur: &Cursor<'_>,
    key: &str,
    value: &str,
    at: usize,
) -> Result<f64, ParseError> {
    number(cur, key, value, at, true)
}

/// A number: plain (radians for theta) or, for angles, `18deg` / `18°`.
fn number(
    cur: &Cursor<'_>,
    key: &str,
    value: &str,
    at: usize,
    angle: bool,
) -> Result<f64, ParseError> {
    let (digits, scale) = match value
        .strip_suffix("deg")
        .or_else(|| value.strip_suffix('°'))
    {
        Some(d) if angle => (d.trim_end(), std::f64::consts::PI / 180.0),
        _ => (value, 1.0),
    };
    let v: f64 = digits.parse().map_err(|_| {
        cur.err_at(
            at,
            ParseErrorKind::BadNumber {
                key: key.into(),
                text: super::expr::excerpt(value),
            },
        )
    })?;
    let v = v * scale;
    check_parameter(key, v).map_err(|m| cur.err_at(at, ParseErrorKind::BadValue(m)))?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "# SmallTree, from the assignment
axiom: BBBBBA
theta: 0.3142        # radians; 18deg also accepted
alpha: 0.2
decay: 0.88
iterations: 8
A -> [++BB[--C][++C][__C][^^C]A]/////+BBB[--C][++C][__C][^^C]A
B -> \\B
B (0.5) -> B
B (0.5) -> \\\\B
C ->
";

    #[test]
    fn parses_the_issue_example() {
        let g = parse(SMALL, "small.lsys").unwrap();
        assert_eq!(g.axiom, b"BBBBBA");
        assert_eq!(g.iterations, 8);
        assert!((g.theta - 0.3142).abs() < 1e-12);
        let b = &g.rules[&b'B'];
        assert_eq!(b.default.as_deref(), Some(&b"\\B"[..]));
        assert_eq!(b.stochastic.len(), 2);
        assert_eq!(b.stochastic[1].successor, b"\\\\B");
        assert_eq!(g.rules[&b'C'].default.as_deref(), Some(&b""[..]));
    }

    #[test]
    fn degrees_are_accepted() {
        let g = parse("axiom: A\ntheta: 18deg\n", "t").unwrap();
        assert!((g.theta - 18f64.to_radians()).abs() < 1e-12);
        let g = parse("axiom: A\ntheta: 18 °\n", "t").unwrap();
        assert!((g.theta - 18f64.to_radians()).abs() < 1e-12);
    }

    fn err(text: &str) -> ParseError {
        parse(text, "g.lsys").unwrap_err()
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = err("axiom: A\ncolour: red\n");
        assert_eq!((e.line, e.column), (2, 1));
        assert!(matches!(e.kind, ParseErrorKind::UnknownKey(ref k) if k == "colour"));
        assert_eq!(e.to_string().split(": ").next(), Some("g.lsys:2:1"));

        let e = err("axiom: A\n  A = B\n");
        assert_eq!(
            (e.line, e.column, e.kind),
            (2, 3, ParseErrorKind::MissingArrow)
        );

        let e = err("axiom: A\nA (1.5) -> B\n");
        assert_eq!((e.line, e.column), (2, 4));
        assert!(matches!(
            e.kind,
            ParseErrorKind::Probability { symbol: 'A', .. }
        ));

        let e = err("axiom: A\nA (0) -> B\n");
        assert!(matches!(e.kind, ParseErrorKind::Probability { .. }));

        let e = err("axiom: A\nA (0.5) -> B\nA (0.4) -> C\n");
        assert_eq!(e.line, 2);
        assert!(e.to_string().contains("sum to 0.9"), "{e}");

        let e = err("axiom: A\nA -> B\nA -> C\n");
        assert_eq!((e.line, e.column), (3, 1));
        assert_eq!(
            e.kind,
            ParseErrorKind::DuplicateDefault {
                symbol: 'A',
                first_line: 2
            }
        );

        let e = err("axiom: A\nalpha: inf\n");
        assert_eq!((e.line, e.column), (2, 8));
        assert!(matches!(e.kind, ParseErrorKind::BadValue(_)));
        assert!(matches!(
            err("axiom: A\ndecay: NaN\n").kind,
            ParseErrorKind::BadValue(_)
        ));
        assert!(matches!(
            err("axiom: A\nalpha: -1\n").kind,
            ParseErrorKind::BadValue(_)
        ));
        assert!(matches!(
            err("axiom: A\nalpha: 0\n").kind,
            ParseErrorKind::BadValue(_)
        ));
        assert!(matches!(
            err("axiom: A\ntheta: x\n").kind,
            ParseErrorKind::BadNumber { .. }
        ));

        let e = err("axiom:   # nothing\n");
        assert_eq!(e.kind, ParseErrorKind::EmptyAxiom);
        assert_eq!(err("A -> B\n").kind, ParseErrorKind::MissingAxiom);
        assert!(matches!(
            err("axiom: A\nAB -> B\n").kind,
            ParseErrorKind::BadPredecessor(_)
        ));
        let e = err("axiom: A\nA -> Bé\n");
        assert_eq!(
            (e.line, e.column, e.kind),
            (2, 7, ParseErrorKind::InvalidSymbol('é'))
        );
        assert!(matches!(
            err("axiom: A\niterations: 65\n").kind,
            ParseErrorKind::TooManyIterations(65)
        ));
        assert!(matches!(
            err("axiom: A\niterations: -1\n").kind,
            ParseErrorKind::BadValue(_)
        ));
        assert!(matches!(
            err("axiom: A\naxiom: B\n").kind,
            ParseErrorKind::DuplicateKey { .. }
        ));
    }

    #[test]
    fn sum_within_tolerance_is_accepted() {
        let g = parse("axiom: A\nA (0.3333333) -> B\nA (0.6666667) -> C\n", "t");
        assert!(g.is_ok());
        // One tolerance either way, its bounds included.
        for (p, ok) in [
            (0.499999, true),
            (0.500001, true),
            (0.4999989, false),
            (0.5000011, false),
        ] {
            let text = format!("axiom: A\nA (0.5) -> B\nA ({p}) -> C\n");
            assert_eq!(parse(&text, "t").is_ok(), ok, "0.5 + {p}");
        }
    }

    #[test]
    fn errors_of_issue_12_are_at_their_place() {
        // A byte-order mark is accepted.
        assert!(parse("\u{feff}axiom: A\n", "t").is_ok());
        // An unmatched bracket of the axiom, when no rule can balance it.
        let e = err("axiom: AB]C\nA -> AB\n");
        assert_eq!((e.line, e.column), (1, 10), "{e}");
        assert!(e.to_string().contains("closes no `[`"), "{e}");
        let e = err("iterations: 2\naxiom: [A][B\n");
        assert_eq!((e.line, e.column), (2, 11), "{e}");
        assert!(e.to_string().contains("never closed"), "{e}");
        // When successors can open or close branches, the turtle decides.
        assert!(parse("axiom: A]\nA -> [A\n", "t").is_ok());
        assert!(parse("axiom: A]\n] -> \n", "t").is_ok());
        // Numbers that would take the tree out of f32.
        for bad in [
            "alpha: 3.4e38",
            "alpha: 1e-320",
            "decay: 1e-320",
            "theta: 1e-310",
            "theta: 1e300",
        ] {
            let e = err(&format!("axiom: A\n{bad}\n"));
            assert_eq!(e.line, 2, "{bad}");
            assert!(e.to_string().contains("outside"), "{bad}: {e}");
        }
        // Messages quote a short excerpt.
        let e = err(&format!("axiom: A\n{}: 1\n", "k".repeat(1 << 20)));
        assert!(e.to_string().len() < 200, "{}", e.to_string().len());
        let e = err(&format!("axiom: A\ntheta: {}\n", "9".repeat(1 << 16) + "x"));
        assert!(e.to_string().len() < 200);
    }
}
