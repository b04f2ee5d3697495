//! The parser of `turtle: abop` files: keys, `define:` constants, the
//! parametric axiom, and rules `LEFT < PRED > RIGHT : COND -> SUCC` (or
//! `->(p) SUCC` for a stochastic alternative), with every error at its
//! line and column.

use super::abop::{Abop, AbopTurtle, Arg, CtxModule, ParamRule, RightItem, Successor};
use super::expr::{excerpt, ExprError, Name, Parser, MAX_BOUND};
use super::grammar::{check_parameter, check_probability, is_symbol, Grammar, MAX_ITERATIONS};
use super::look::Look;
use super::modules::{Params, MAX_PARAMS};
use super::parse::{angle_value, Cursor, ParseError, ParseErrorKind};
use std::collections::HashMap;
use std::sync::Arc;

/// The keys of the textbook dialect.
const KEYS: &str =
    "name, axiom, theta, alpha, decay, iterations, turtle, define, ignore, length, width_scale, tropism, elasticity, leaves, bark, leaf, leaves_density, leaves_cutoff, leaf_size";

/// Is `b` a module symbol in `turtle: abop` (a symbol of the assignment's
/// dialect other than `( ) , : < >`, which are syntax here)?
pub fn is_abop_symbol(b: u8) -> bool {
    is_symbol(b) && !matches!(b, b'(' | b')' | b',' | b':' | b'<' | b'>')
}

/// One module as written: its symbol, where, and the byte ranges of its arguments.
struct Written {
    symbol: u8,
    at: usize,
    args: Vec<(usize, usize)>,
}

/// A line split into its parts, for messages and parsing.
struct Line<'a> {
    cur: Cursor<'a>,
}

impl<'a> Line<'a> {
    fn text(&self) -> &'a str {
        self.cur.text
    }
    fn err(&self, byte: usize, kind: ParseErrorKind) -> ParseError {
        self.cur.err_at(byte, kind)
    }
    fn syntax(&self, byte: usize, message: impl Into<String>) -> ParseError {
        self.err(byte, ParseErrorKind::Syntax(message.into()))
    }
    fn expr_err(&self, e: ExprError) -> ParseError {
        ParseError {
            source_name: self.cur.source.to_string(),
            line: self.cur.line,
            column: e.column,
            kind: ParseErrorKind::Syntax(e.message),
        }
    }

    /// The modules of `text[start..end]`: symbols, each optionally followed by
    /// `(arguments)`; white space between modules is ignored.
    fn modules(&self, start: usize, end: usize) -> Result<Vec<Written>, ParseError> {
        let b = self.text().as_bytes();
        let mut out = Vec::new();
        let mut k = start;
        while k < end {
            let c = b[k];
            if c.is_ascii_whitespace() {
                k += 1;
                continue;
            }
            if !c.is_ascii() {
                let ch = self.text()[k..].chars().next().unwrap_or('?');
                return Err(self.err(k, ParseErrorKind::InvalidSymbol(ch)));
            }
            if c == b'(' {
                return Err(self.syntax(
                    k,
                    "`(` must follow a module's symbol (arguments), e.g. `F(1)`",
                ));
            }
            if !is_abop_symbol(c) {
                return Err(self.syntax(
                    k,
                    format!(
                        "`{}` is not a module symbol in `turtle: abop` (`( ) , : < >` are syntax)",
                        c as char
                    ),
                ));
            }
            let at = k;
            k += 1;
            let mut j = k;
            while j < end && b[j].is_ascii_whitespace() {
                j += 1;
            }
            let mut args = Vec::new();
            if j < end && b[j] == b'(' {
                let close = matching_paren(b, j, end)
                    .ok_or_else(|| self.syntax(j, "this `(` is never closed"))?;
                let mut depth = 0usize;
                let mut from = j + 1;
                for (q, &ch) in b.iter().enumerate().take(close).skip(j + 1) {
                    match ch {
                        b'(' => depth += 1,
                        b')' => depth -= 1,
                        b',' if depth == 0 => {
                            args.push((from, q));
                            from = q + 1;
                        }
                        _ => {}
                    }
                }
                args.push((from, close));
                if args.len() == 1 && self.text()[from..close].trim().is_empty() {
                    return Err(self.syntax(j, "empty `()`: write the module without parentheses"));
                }
                if args.len() > MAX_PARAMS {
                    return Err(self.syntax(
                        j,
                        format!(
                            "`{}` has {} parameters; a module has at most {MAX_PARAMS}",
                            c as char,
                            args.len()
                        ),
                    ));
                }
                k = close + 1;
            }
            out.push(Written {
                symbol: c,
                at,
                args,
            });
        }
        Ok(out)
    }
}

/// The `)` matching the `(` at `open`, before `end`.
fn matching_paren(b: &[u8], open: usize, end: usize) -> Option<usize> {
    let mut depth = 0usize;
    for (q, &c) in b.iter().enumerate().take(end).skip(open) {
        match c {
            b'(' => depth += 1,
            b')' => {
                depth -= 1;
                if depth == 0 {
                    return Some(q);
                }
            }
            _ => {}
        }
    }
    None
}

/// The first byte of `pat` at parenthesis depth 0 in `text[start..end]`.
fn find_top(text: &str, start: usize, end: usize, pat: &str) -> Option<usize> {
    let b = text.as_bytes();
    let mut depth = 0i64;
    let mut k = start;
    while k < end {
        match b[k] {
            b'(' => depth += 1,
            b')' => depth -= 1,
            // Bytes, not a str slice: `k` may be inside a character.
            _ if depth == 0 && b[k..end].starts_with(pat.as_bytes()) => return Some(k),
            _ => {}
        }
        k += 1;
    }
    None
}

/// Byte ranges of `text[start..end]` trimmed of white space.
fn trim(text: &str, start: usize, end: usize) -> (usize, usize) {
    let s = &text[start..end];
    if s.trim().is_empty() {
        return (end, end);
    }
    let lead = s.len() - s.trim_start().len();
    let trail = s.len() - s.trim_end().len();
    (start + lead, end - trail)
}

/// Is `s` a name (letter or `_`, then letters, digits, `_`)?
fn is_name(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

/// The parser's state across lines.
struct State {
    defines: Vec<(String, f64)>,
    define_lines: HashMap<String, usize>,
    rules: Vec<ParamRule>,
    /// Stochastic groups by (predecessor and condition, as written): rule index.
    groups: HashMap<String, usize>,
    /// Every context module's symbol and place, checked against `ignore:` at the end.
    context_places: Vec<(u8, usize, usize)>,
}

impl State {
    fn define(&self, name: &str) -> Option<f64> {
        self.defines
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    fn constant(&self, line: &Line<'_>, start: usize, end: usize) -> Result<f64, ParseError> {
        let names = |n: &str| self.define(n).map(Name::Const);
        Parser::new(line.text(), start, end, &names)
            .constant()
            .map_err(|e| line.expr_err(e))
    }
}

/// Parses a `turtle: abop` file (comments already allowed by the caller's rules).
pub(super) fn parse_abop(text: &str, source_name: &str) -> Result<Grammar, ParseError> {
    let mut g = Grammar {
        name: source_name.to_string(),
        source: source_name.to_string(),
        ..Grammar::default()
    };
    let mut st = State {
        defines: Vec::new(),
        define_lines: HashMap::new(),
        rules: Vec::new(),
        groups: HashMap::new(),
        context_places: Vec::new(),
    };
    let mut turtle = AbopTurtle::default();
    let mut axiom: Option<(usize, String)> = None;
    let mut ignore: Vec<u8> = Vec::new();
    let mut seen: Vec<(String, usize)> = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    let content_of = |raw: &'_ str| -> usize { raw.find('#').unwrap_or(raw.len()) };

    // Pass 1: defines (in order) and the plain keys; rules and the axiom
    // wait for every define.
    let mut rule_lines = Vec::new();
    for (i, raw) in lines.iter().enumerate() {
        let line = Line {
            cur: Cursor {
                source: source_name,
                line: i + 1,
                text: raw,
            },
        };
        let end = content_of(raw);
        if raw[..end].trim().is_empty() {
            continue;
        }
        if find_top(raw, 0, end, "->").is_some() {
            rule_lines.push(i);
            continue;
        }
        let Some(colon) = raw[..end].find(':') else {
            let (s, _) = trim(raw, 0, end);
            return Err(line.err(s, ParseErrorKind::MissingArrow));
        };
        let (ks, ke) = trim(raw, 0, colon);
        let key = &raw[ks..ke];
        let (vs, ve) = trim(raw, colon + 1, end);
        let value = &raw[vs..ve];
        if key != "define" {
            if let Some((_, first)) = seen.iter().find(|(k, _)| k == key) {
                let kind = ParseErrorKind::DuplicateKey {
                    key: excerpt(key),
                    first_line: *first,
                };
                return Err(line.err(ks, kind));
            }
            seen.push((key.to_string(), i + 1));
        }
        match key {
            "name" => g.name = value.to_string(),
            "turtle" => {} // checked by the caller
            "axiom" => axiom = Some((i, value.to_string())),
            "define" => {
                let Some(eq) = raw[vs..ve].find('=').map(|k| vs + k) else {
                    return Err(line.syntax(vs, "expected `define: NAME = VALUE`"));
                };
                let (ns, ne) = trim(raw, vs, eq);
                let name = &raw[ns..ne];
                if !is_name(name) {
                    return Err(line.syntax(
                        ns,
                        format!(
                            "`{}` is not a name (a letter or `_`, then letters, digits, `_`)",
                            excerpt(name)
                        ),
                    ));
                }
                if super::expr::is_function(name) {
                    return Err(line.syntax(ns, format!("`{name}` is a function's name")));
                }
                if let Some(first) = st.define_lines.get(name) {
                    let kind = ParseErrorKind::DuplicateKey {
                        key: format!("define {name}"),
                        first_line: *first,
                    };
                    return Err(line.err(ns, kind));
                }
                let v = st.constant(&line, eq + 1, ve)?;
                st.define_lines.insert(name.to_string(), i + 1);
                st.defines.push((name.to_string(), v));
            }
            "theta" => g.theta = angle_value(&line.cur, key, value, vs)?,
            "alpha" | "decay" => {
                let v = st.constant(&line, vs, ve)?;
                check_parameter(key, v).map_err(|m| line.err(vs, ParseErrorKind::BadValue(m)))?;
                if key == "alpha" {
                    g.alpha = v
                } else {
                    g.decay = v
                }
            }
            "iterations" => {
                let n: u64 = value.parse().map_err(|_| {
                    line.err(
                        vs,
                        ParseErrorKind::BadValue(format!(
                            "`iterations`: `{}` is not a whole number >= 0",
                            excerpt(value)
                        )),
                    )
                })?;
                if n > MAX_ITERATIONS as u64 {
                    return Err(line.err(vs, ParseErrorKind::TooManyIterations(n)));
                }
                g.iterations = n as u32;
            }
            "length" | "width_scale" => {
                let v = st.constant(&line, vs, ve)?;
                check_parameter("alpha", v).map_err(|m| {
                    line.err(vs, ParseErrorKind::BadValue(m.replacen("alpha", key, 1)))
                })?;
                if key == "length" {
                    turtle.length = v
                } else {
                    turtle.width_scale = v
                }
            }
            "elasticity" => {
                let v = st.constant(&line, vs, ve)?;
                if !(0.0..=1e3).contains(&v) {
                    return Err(line.err(
                        vs,
                        ParseErrorKind::BadValue(format!("elasticity = {v} must be in 0..=1000")),
                    ));
                }
                turtle.elasticity = v;
            }
            "tropism" => {
                let mut parts = Vec::new();
                let mut from = vs;
                for (k, c) in raw[vs..ve].char_indices() {
                    if c == ',' {
                        parts.push((from, vs + k));
                        from = vs + k + 1;
                    }
                }
                parts.push((from, ve));
                if parts.len() != 3 {
                    return Err(line.syntax(vs, "expected `tropism: X, Y, Z` (three numbers)"));
                }
                for (k, &(a, b)) in parts.iter().enumerate() {
                    let v = st.constant(&line, a, b)?;
                    if v.abs() > 1e6 {
                        return Err(line.err(
                            a,
                            ParseErrorKind::BadValue(format!(
                                "tropism component {v} is over 1e6 in size"
                            )),
                        ));
                    }
                    turtle.tropism[k] = v;
                }
            }
            "ignore" => {
                for (k, c) in raw[vs..ve].char_indices() {
                    if c.is_whitespace() || c == ',' {
                        continue;
                    }
                    if !c.is_ascii() || !is_abop_symbol(c as u8) || c == '[' || c == ']' {
                        return Err(line.syntax(
                            vs + k,
                            format!("`{c}` cannot be ignored (brackets and syntax characters are never skipped)"),
                        ));
                    }
                    if !ignore.contains(&(c as u8)) {
                        ignore.push(c as u8);
                    }
                }
            }
            _ if Look::is_key(key) => g
                .look
                .set(key, value)
                .map_err(|m| line.err(vs, ParseErrorKind::BadValue(m)))?,
            _ => {
                return Err(line.err(
                    ks,
                    ParseErrorKind::UnknownKeyIn {
                        key: excerpt(key),
                        known: KEYS,
                    },
                ))
            }
        }
    }

    // The axiom: constant arguments.
    let Some((ai, _)) = axiom else {
        return Err(ParseError {
            source_name: source_name.to_string(),
            line: lines.len().max(1),
            column: 1,
            kind: ParseErrorKind::MissingAxiom,
        });
    };
    let raw = lines[ai];
    let line = Line {
        cur: Cursor {
            source: source_name,
            line: ai + 1,
            text: raw,
        },
    };
    let end = content_of(raw);
    let colon = raw.find(':').unwrap_or(0);
    let written = line.modules(colon + 1, end)?;
    if written.is_empty() {
        let (vs, _) = trim(raw, colon + 1, end);
        return Err(line.err(vs, ParseErrorKind::EmptyAxiom));
    }
    let mut params = Params::default();
    for m in &written {
        g.axiom.push(m.symbol);
        params.arities.push(m.args.len() as u8);
        for &(a, b) in &m.args {
            params.values.push(st.constant(&line, a, b)?);
        }
    }

    // Pass 2: rules.
    for &i in &rule_lines {
        let raw = lines[i];
        let line = Line {
            cur: Cursor {
                source: source_name,
                line: i + 1,
                text: raw,
            },
        };
        parse_rule(&mut st, &line, content_of(raw))?;
    }
    for &(sym, line_no, byte) in &st.context_places {
        if ignore.contains(&sym) {
            let cur = Cursor {
                source: source_name,
                line: line_no,
                text: lines[line_no - 1],
            };
            return Err(cur.err_at(
                byte,
                ParseErrorKind::Syntax(format!(
                    "context `{}` can never match: `ignore:` lists it, so context matching skips it",
                    sym as char
                )),
            ));
        }
    }
    for r in &st.rules {
        if r.stochastic {
            let alts: Vec<f64> = r.successors.iter().map(|s| s.probability).collect();
            if let Err(message) = super::grammar::check_sum(&alts) {
                return Err(ParseError {
                    source_name: source_name.to_string(),
                    line: r.line as usize,
                    column: r.column as usize,
                    kind: ParseErrorKind::Probability {
                        symbol: r.symbol as char,
                        message,
                    },
                });
            }
        }
    }
    let mut rules = st.rules;
    for r in &mut rules {
        let mut acc = 0.0f64;
        let n = r.successors.len();
        for (k, s) in r.successors.iter_mut().enumerate() {
            acc += s.probability;
            s.threshold = if k + 1 == n {
                u64::MAX
            } else {
                (acc.min(1.0) * 18_446_744_073_709_551_616.0) as u64
            };
        }
    }
    g.abop = Some(Arc::new(Abop {
        source: source_name.to_string(),
        axiom: params,
        rules,
        ignore,
        defines: st.defines,
        turtle,
    }));
    let at = trim(raw, colon + 1, end).0;
    super::parse::check_axiom_brackets(&g, &line.cur, at)?;
    Ok(g)
}

/// The formal parameters of a predecessor or context module, bound from `next`.
fn formals(
    line: &Line<'_>,
    m: &Written,
    names: &mut Vec<(String, usize)>,
    st: &State,
) -> Result<(), ParseError> {
    for &(a, b) in &m.args {
        let (s, e) = trim(line.text(), a, b);
        let name = &line.text()[s..e];
        if !is_name(name) {
            let hint = if name.parse::<f64>().is_ok() {
                " (in `turtle: abop` a probability goes after the arrow: `X ->(0.5) ...`)"
            } else {
                ""
            };
            return Err(line.syntax(
                s,
                format!("expected a parameter name, found `{}`{hint}", excerpt(name)),
            ));
        }
        if names.iter().any(|(n, _)| n == name) {
            return Err(line.syntax(s, format!("parameter `{name}` is named twice in this rule")));
        }
        if let Some(first) = st.define_lines.get(name) {
            return Err(line.syntax(
                s,
                format!("parameter `{name}` has the name of a define (line {first})"),
            ));
        }
        if names.len() == MAX_BOUND {
            return Err(line.syntax(
                s,
                format!("a rule binds at most {MAX_BOUND} parameters (predecessor and contexts)"),
            ));
        }
        names.push((name.to_string(), s));
    }
    Ok(())
}

fn ctx_module(m: &Written, names: &[(String, usize)]) -> CtxModule {
    CtxModule {
        symbol: m.symbol,
        arity: m.args.len() as u8,
        first: (names.len() - m.args.len()) as u8,
    }
}

fn parse_rule(st: &mut State, line: &Line<'_>, end: usize) -> Result<(), ParseError> {
    let text = line.text();
    // The last arrow: a successor has no `>`, so `*<->*->+` splits right.
    let mut arrow = find_top(text, 0, end, "->").expect("rule lines have an arrow");
    while let Some(next) = find_top(text, arrow + 2, end, "->") {
        arrow = next;
    }
    // An optional probability right after the arrow: `->(p)`.
    let mut succ_start = arrow + 2;
    let mut probability_at = None;
    let (after, _) = trim(text, succ_start, end);
    if text[after..end].starts_with('(') {
        let close = matching_paren(text.as_bytes(), after, end)
            .ok_or_else(|| line.syntax(after, "this `(` is never closed"))?;
        probability_at = Some((after + 1, close));
        succ_start = close + 1;
    }
    // Predecessor side: contexts, then the condition after `:`.
    let (cond_at, lhs_end) = match find_top(text, 0, arrow, ":") {
        Some(c) => (Some(c), c),
        None => (None, arrow),
    };
    let lt = find_top(text, 0, lhs_end, "<");
    let gt = find_top(text, 0, lhs_end, ">");
    if let (Some(l), Some(g)) = (lt, gt) {
        if g < l {
            return Err(line.syntax(
                g,
                "write the left context before `<` and the right after `>`",
            ));
        }
    }
    for (sep, what) in [(lt, "<"), (gt, ">")] {
        if let Some(k) = sep {
            if find_top(text, k + 1, lhs_end, what).is_some() {
                return Err(line.syntax(k, format!("`{what}` appears twice on the left side")));
            }
        }
    }
    let pred_range = (lt.map_or(0, |k| k + 1), gt.unwrap_or(lhs_end));
    let left_range = lt.map(|k| (0, k));
    let right_range = gt.map(|k| (k + 1, lhs_end));

    let mut names: Vec<(String, usize)> = Vec::new();
    let pred = line.modules(pred_range.0, pred_range.1)?;
    let (ps, _) = trim(text, pred_range.0, pred_range.1);
    let [pm] = &pred[..] else {
        let kind = ParseErrorKind::BadPredecessor(excerpt(text[pred_range.0..pred_range.1].trim()));
        return Err(line.err(ps, kind));
    };
    formals(line, pm, &mut names, st)?;
    let probability = match probability_at {
        None => None,
        Some((a, b)) => {
            let p = st.constant(line, a, b)?;
            check_probability(p).map_err(|message| {
                let symbol = pm.symbol as char;
                line.err(a, ParseErrorKind::Probability { symbol, message })
            })?;
            Some(p)
        }
    };

    let is_star = |r: (usize, usize)| text[r.0..r.1].trim() == "*";
    let mut left = Vec::new();
    if let Some(r) = left_range.filter(|&r| !is_star(r)) {
        let ms = line.modules(r.0, r.1)?;
        if ms.is_empty() {
            return Err(line.syntax(r.0, "empty left context (write `*` or leave out `<`)"));
        }
        for m in &ms {
            if m.symbol == b'[' || m.symbol == b']' {
                return Err(line.syntax(
                    m.at,
                    "a left context cannot hold brackets (it skips branches and steps out of them)",
                ));
            }
            formals(line, m, &mut names, st)?;
            left.push(ctx_module(m, &names));
            st.context_places.push((m.symbol, line.cur.line, m.at));
        }
    }
    let mut right = Vec::new();
    if let Some(r) = right_range.filter(|&r| !is_star(r)) {
        let ms = line.modules(r.0, r.1)?;
        if ms.is_empty() {
            return Err(line.syntax(r.0, "empty right context (write `*` or leave out `>`)"));
        }
        let mut depth = 0usize;
        for m in &ms {
            match m.symbol {
                b'[' | b']' if !m.args.is_empty() => {
                    return Err(line.syntax(m.at, "a bracket in a context takes no parameters"))
                }
                b'[' => {
                    depth += 1;
                    right.push(RightItem::Open);
                }
                b']' => {
                    if depth == 0 {
                        return Err(line.syntax(
                            m.at,
                            "this `]` closes no `[` of the right context, so it can never match",
                        ));
                    }
                    depth -= 1;
                    right.push(RightItem::Close);
                }
                _ => {
                    formals(line, m, &mut names, st)?;
                    right.push(RightItem::Module(ctx_module(m, &names)));
                    st.context_places.push((m.symbol, line.cur.line, m.at));
                }
            }
        }
    }
    let lookup = |n: &str| -> Option<Name> {
        names
            .iter()
            .position(|(m, _)| m == n)
            .map(|k| Name::Param(k as u8))
            .or_else(|| st.define(n).map(Name::Const))
    };
    let condition = match cond_at {
        None => None,
        Some(c) => {
            let (cs, ce) = trim(text, c + 1, arrow);
            if cs == ce {
                return Err(line.syntax(c, "empty condition after `:` (write `*` for always)"));
            }
            if &text[cs..ce] == "*" {
                None
            } else {
                let cond = Parser::new(text, cs, ce, &lookup)
                    .condition()
                    .map_err(|e| line.expr_err(e))?;
                let column = text[..cs].chars().count() as u32 + 1;
                Some((cond, column))
            }
        }
    };
    let ms = line.modules(succ_start, end)?;
    let mut successor = Successor {
        probability: probability.unwrap_or(1.0),
        threshold: u64::MAX,
        symbols: Box::new([]),
        arities: Box::new([]),
        args: Box::new([]),
        draws: false,
        line: line.cur.line as u32,
    };
    let (mut syms, mut ars, mut args) = (Vec::new(), Vec::new(), Vec::new());
    for m in &ms {
        syms.push(m.symbol);
        ars.push(m.args.len() as u8);
        for &(a, b) in &m.args {
            let num = Parser::new(text, a, b, &lookup)
                .number()
                .map_err(|e| line.expr_err(e))?;
            let (s, _) = trim(text, a, b);
            args.push(Arg {
                column: text[..s].chars().count() as u32 + 1,
                num,
            });
        }
    }
    successor.draws = args.iter().any(|a| a.num.draws());
    successor.symbols = syms.into();
    successor.arities = ars.into();
    successor.args = args.into();
    let column = text[..ps].chars().count() as u32 + 1;
    let rule = ParamRule {
        line: line.cur.line as u32,
        column,
        symbol: pm.symbol,
        arity: pm.args.len() as u8,
        left: left.into(),
        right: right.into(),
        condition,
        successors: vec![successor],
        stochastic: probability.is_some(),
        bound: names.len() as u8,
    };
    if rule.stochastic {
        // Alternatives with the same predecessor, context and condition (as
        // written, white space aside) form one group.
        let key: String = text[..arrow]
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        if let Some(&k) = st.groups.get(&key) {
            let alt = rule.successors.into_iter().next().expect("one successor");
            st.rules[k].successors.push(alt);
            return Ok(());
        }
        st.groups.insert(key, st.rules.len());
    }
    st.rules.push(rule);
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::lsystem::{parse, ParseError};

    fn err(body: &str) -> ParseError {
        parse(&format!("turtle: abop\n{body}"), "g.lsys").unwrap_err()
    }

    /// (line, column, message) of an error, the line counted in `body` (after `turtle: abop`).
    fn at(body: &str) -> (usize, usize, String) {
        let e = err(body);
        (e.line - 1, e.column, e.kind.to_string())
    }

    #[test]
    fn parses_the_books_notation() {
        let g = parse(
            "turtle: abop
define: r1 = 0.9
define: r2 = r1 * 2 / 3   # later defines use earlier ones
axiom: A(1, r2)
A(l,w) : l > 0.1 && w < 5 -> !(w)F(l)[&(45)B(l*r2,w)]/(137.5)A(l*r1,w)
B < A(l) > [C]D(x) : * -> X
ignore: + -
length: 2
width_scale: 0.01
tropism: 0, -1, 0
elasticity: 0.2
",
            "g.lsys",
        )
        .unwrap();
        let a = g.abop.as_ref().unwrap();
        assert_eq!(g.axiom, b"A");
        assert_eq!(a.axiom_params().values, vec![1.0, 0.6]);
        assert_eq!(a.rule_count(), 2);
        assert!(a.has_context());
        assert_eq!(a.ignored(), b"+-");
        assert_eq!(a.turtle.length, 2.0);
        assert_eq!(a.turtle.tropism, [0.0, -1.0, 0.0]);
        assert!(!g.is_stochastic());
        assert_eq!(a.defines()[1].0, "r2");
        // A BOM is skipped.
        assert!(parse("\u{feff}turtle: abop\naxiom: A\n", "b").is_ok());
    }

    #[test]
    fn every_error_names_line_and_column() {
        let cases: &[(&str, (usize, usize), &str)] = &[
            ("axiom: A(q)\n", (1, 10), "undefined name `q`"),
            (
                "axiom: A\nA(l) -> F(l * w)\n",
                (2, 15),
                "undefined name `w`",
            ),
            (
                "axiom: A\nA(l) : l + 1 -> A\n",
                (2, 8),
                "must be a comparison",
            ),
            (
                "axiom: A\nA(l) -> F(sin(l, 2))\n",
                (2, 11),
                "takes 1 argument, given 2",
            ),
            ("axiom: A\nA(l) -> F(l / 0)\n", (2, 13), "division by zero"),
            ("axiom: A\nA(1) -> B\n", (2, 3), "expected a parameter name"),
            (
                "axiom: A\nA (0.5) -> B\n",
                (2, 4),
                "a probability goes after the arrow",
            ),
            ("axiom: A\nA(l, l) -> B\n", (2, 6), "named twice"),
            (
                "define: l = 1\naxiom: A\nA(l) -> B\n",
                (3, 3),
                "name of a define",
            ),
            ("axiom: A(1,2,3,4,5,6,7,8,9)\n", (1, 9), "at most 8"),
            ("axiom: A()\n", (1, 9), "empty `()`"),
            ("axiom: A(1\n", (1, 9), "never closed"),
            (
                "axiom: A\nignore: +\n+ < X -> A\n",
                (3, 1),
                "can never match",
            ),
            ("axiom: A\n[ < A -> B\n", (2, 1), "cannot hold brackets"),
            ("axiom: A\nA > ]B -> B\n", (2, 5), "closes no `[`"),
            ("axiom: A\nA ->(0.5) B\nA ->(0.4) C\n", (2, 1), "sum to 0.9"),
            ("axiom: A\nA ->(1.5) B\n", (2, 6), "outside (0, 1]"),
            ("axiom: A\nAB -> C\n", (2, 1), "one symbol"),
            ("axiom: A\nA -> B(x)\n", (2, 8), "undefined name `x`"),
            ("axiom: A\ncolour: red\n", (2, 1), "unknown key `colour`"),
            ("axiom: A\ndefine: 2x = 1\n", (2, 9), "not a name"),
            (
                "axiom: A\ndefine: x = 1\ndefine: x = 2\n",
                (3, 9),
                "given twice",
            ),
            ("axiom: A\nalpha: 3.4e38\n", (2, 8), "outside"),
            ("axiom: A\nalpha: 1e-320\n", (2, 8), "outside"),
            ("axiom: A\nA : x -> B\n", (2, 5), "undefined name `x`"),
            ("axiom: A\nA(x) : -> B\n", (2, 6), "empty condition"),
            ("axiom: A\ntropism: 0, 1\n", (2, 10), "three numbers"),
            ("axiom: A\nA -> B(rand(1))\n", (2, 8), "0 or 2 arguments"),
        ];
        for (body, (line, column), msg) in cases {
            let (l, c, m) = at(body);
            assert!(m.contains(msg), "{body:?}: {m}");
            assert_eq!((l, c), (*line, *column), "{body:?}: {m}");
        }
        assert!(err("A -> B\n").to_string().contains("no `axiom:` line"));
        let long = format!("axiom: A\n{} : 1\n", "k".repeat(100_000));
        // The key is excerpted: the message stays a line (it lists the known keys).
        assert!(err(&long).to_string().len() < 300);
        let e = parse("turtle: lpy\naxiom: A\n", "g.lsys").unwrap_err();
        assert_eq!((e.line, e.column), (1, 9));
        assert!(e.to_string().contains("unknown turtle `lpy`"));
    }

    #[test]
    fn stochastic_groups_are_keyed_by_predecessor_and_condition() {
        let g = parse(
            "turtle: abop
axiom: A(1)
A(t) : t > 0 ->(0.3) X
B -> C
A(t) : t > 0 ->(0.7) Y
A(t) : t > 2 ->(1) Z
",
            "g",
        )
        .unwrap();
        let a = g.abop.as_ref().unwrap();
        assert_eq!(a.rule_count(), 3);
        assert!(g.is_stochastic());
        assert!(parse("turtle: abop\naxiom: A\nA -> F(rand())\n", "g")
            .unwrap()
            .is_stochastic());
    }
}
