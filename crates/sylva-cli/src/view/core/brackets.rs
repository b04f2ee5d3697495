//! Where in the grammar text a stray `]` comes from. The turtle reports an
//! unmatched `]` by its position in the rewritten string, which means nothing
//! in the editor; this traces it back, through the bracket depth of every
//! symbol's expansion, to the `]` of the axiom or of a successor that closes
//! a `[` never opened, so the error is shown at that line and column.

use super::text;
use sylva::lsystem::Grammar;

/// Net depth change and lowest depth reached (from 0) of a string.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Depth {
    net: i64,
    low: i64,
}

impl Depth {
    fn then(self, next: Depth) -> Depth {
        Depth {
            net: self.net + next.net,
            low: self.low.min(self.net + next.low),
        }
    }
}

/// The successor used for `sym` when tracing: the default in deterministic
/// mode; in stochastic mode the alternative that dips lowest (the one that
/// can break the string).
fn successor<'a>(
    g: &'a Grammar,
    sym: u8,
    stochastic: bool,
    depth: &[Depth; 256],
) -> Option<(&'a [u8], bool)> {
    let rule = g.rules.get(&sym)?;
    if stochastic && !rule.stochastic.is_empty() {
        let low = |s: &[u8]| {
            s.iter()
                .fold(Depth::default(), |d, &c| d.then(depth[c as usize]))
                .low
        };
        return rule
            .stochastic
            .iter()
            .map(|a| a.successor.as_slice())
            .min_by_key(|s| low(s))
            .map(|s| (s, false));
    }
    rule.default.as_deref().map(|s| (s, true))
}

/// Depths of every symbol's expansion after 0..=n iterations.
fn table(g: &Grammar, n: u32, stochastic: bool) -> Vec<[Depth; 256]> {
    let mut level = [Depth::default(); 256];
    level[b'[' as usize] = Depth { net: 1, low: 0 };
    level[b']' as usize] = Depth { net: -1, low: -1 };
    let mut out = vec![level];
    for _ in 0..n {
        let prev = *out.last().unwrap_or(&level);
        let mut next = prev;
        for sym in 0..=255u8 {
            if let Some((s, _)) = successor(g, sym, stochastic, &prev) {
                next[sym as usize] = s
                    .iter()
                    .fold(Depth::default(), |d, &c| d.then(prev[c as usize]));
            }
        }
        out.push(next);
    }
    out
}

/// A stray `]` found in the text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stray {
    /// 1-based line and column in the text (0, 0 when the format keeps no positions).
    pub line: usize,
    /// See `line`.
    pub column: usize,
    /// What is wrong, in words.
    pub message: String,
}

/// Traces an unmatched `]` of `g` rewritten `n` times back to the text.
/// `None` when the grammar's brackets never go below zero (the turtle's
/// error came from elsewhere).
pub fn stray_pop(g: &Grammar, text: &str, n: u32, stochastic: bool) -> Option<Stray> {
    let depths = table(g, n, stochastic);
    // Walk down from the axiom: at each level, the first symbol whose
    // expansion dips below zero from the depth reached so far.
    let mut string: &[u8] = &g.axiom;
    let mut rule: Option<u8> = None;
    let mut base = 0i64;
    let mut k = n as usize;
    loop {
        let level = &depths[k];
        let mut d = base;
        let mut culprit = None;
        for (i, &c) in string.iter().enumerate() {
            if d + level[c as usize].low < 0 {
                culprit = Some((i, c));
                break;
            }
            d += level[c as usize].net;
        }
        let (i, c) = culprit?;
        let below = k.checked_sub(1);
        match below.and_then(|b| successor(g, c, stochastic, &depths[b]).map(|s| (b, s))) {
            Some((b, (s, true))) => {
                // `c` is rewritten by its default rule: the stray bracket is inside it.
                string = s;
                rule = Some(c);
                base = d;
                k = b;
            }
            // A stochastic alternative has no single place in the text.
            Some((_, (_, false))) => return Some(locate(text, Some(c), None, c, d, n)),
            None => return Some(locate(text, rule, Some(i), c, d, n)),
        }
    }
}

/// The message and place of the stray bracket at symbol `index` of the
/// axiom (`rule: None`) or of `rule`'s successor.
fn locate(
    text: &str,
    rule: Option<u8>,
    index: Option<usize>,
    sym: u8,
    depth: i64,
    n: u32,
) -> Stray {
    let (line, column) = index
        .and_then(|i| text::symbol_offset(text, rule, i))
        .or_else(|| rule.and_then(|r| text::symbol_offset(text, Some(r), 0)))
        .map_or((0, 0), |at| text::line_column(text, at));
    let message = match (rule, index, sym) {
        (None, _, b']') => format!(
            "this `]` closes a `[` that was never opened (depth {depth} before it): the turtle cannot pop an empty stack"
        ),
        (Some(r), Some(_), b']') => format!(
            "this `]` in the successor of `{}` closes a `[` it did not open: after {n} iterations the turtle pops an empty stack",
            r as char
        ),
        (Some(r), _, _) => format!(
            "a successor of `{}` closes more `[` than it opens: after {n} iterations the turtle pops an empty stack",
            r as char
        ),
        (None, _, c) => format!(
            "the expansion of `{}` closes more `[` than it opens: after {n} iterations the turtle pops an empty stack",
            c as char
        ),
    };
    Stray {
        line,
        column,
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stray(text: &str, n: u32) -> Option<Stray> {
        let g = sylva::lsystem::parse(text, "t").unwrap();
        stray_pop(&g, text, n, false)
    }

    #[test]
    fn a_stray_bracket_in_the_axiom_is_found_at_its_column() {
        // With balanced successors the parser itself finds it.
        let e = sylva::lsystem::parse("axiom: FF]A\nA -> F[+A]A\n", "t").unwrap_err();
        assert_eq!((e.line, e.column), (1, 10), "{e}");
        // An unbalanced successor leaves it to the turtle, traced back here.
        let text = "axiom: FF]A\nA -> F[+A]A\nB -> F]\n";
        let s = stray(text, 3).unwrap();
        assert_eq!((s.line, s.column), (1, 10), "{s:?}");
        assert!(s.message.contains("never opened"), "{}", s.message);
        // The turtle agrees that the string is broken.
        let tree = sylva::Tree::parse(text, "t").unwrap().iterations(3);
        assert!(tree.grow().is_err());
    }

    #[test]
    fn a_stray_bracket_in_a_successor_is_found_in_its_rule() {
        let text = "axiom: A\nA -> F[+A]]B\nB -> F\n";
        let s = stray(text, 2).unwrap();
        assert_eq!((s.line, s.column), (2, 10), "{s:?}");
        assert!(s.message.contains("successor of `A`"), "{}", s.message);
        // Balanced grammars have none, however deep.
        assert_eq!(stray("axiom: [A]\nA -> F[+A][-A]\n", 6), None);
        // A `]` that the axiom opens a bracket for is fine.
        assert_eq!(stray("axiom: [A\nA -> F]\n", 1), None);
    }
}
