//! The grammar model: axiom, rules and the turtle's parameters.

use super::abop::Abop;
use super::look::Look;
use std::collections::BTreeMap;
use std::sync::Arc;

/// The most iterations a grammar may ask for; the growth limit bounds the rest.
pub const MAX_ITERATIONS: u32 = 64;

/// One weighted alternative of a stochastic rule.
#[derive(Clone, Debug, PartialEq)]
pub struct StochasticSuccessor {
    /// Probability in (0, 1]; a symbol's probabilities sum to 1.
    pub probability: f64,
    /// The symbols this occurrence becomes.
    pub successor: Vec<u8>,
}

/// What one symbol rewrites to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rule {
    /// Successor used by deterministic rewriting (and by stochastic rewriting
    /// when `stochastic` is empty).
    pub default: Option<Vec<u8>>,
    /// Weighted successors used by stochastic rewriting.
    pub stochastic: Vec<StochasticSuccessor>,
}

/// An L-system with the turtle parameters of the assignment.
#[derive(Clone, Debug, PartialEq)]
pub struct Grammar {
    /// Display name (preset name, file name, or its `name:` key).
    pub name: String,
    /// The file or preset it was read from (empty for grammars built in
    /// code): what errors name.
    pub source: String,
    /// The initial string.
    pub axiom: Vec<u8>,
    /// Turtle rotation angle, radians.
    pub theta: f64,
    /// Segment length and root radius.
    pub alpha: f64,
    /// Radius factor per segment.
    pub decay: f64,
    /// Default number of rewriting iterations.
    pub iterations: u32,
    /// Rules by predecessor symbol (the assignment's dialect).
    pub rules: BTreeMap<u8, Rule>,
    /// The textbook dialect's rules, parameters and turtle (`turtle: abop`);
    /// `None` for the assignment's dialect. With it, `axiom` holds the
    /// axiom's symbols and `rules` is empty.
    pub abop: Option<Arc<Abop>>,
    /// The leaves and textures it asks for (`leaves:`, `bark:`, `leaf:`).
    pub look: Look,
}

impl Default for Grammar {
    fn default() -> Self {
        Grammar {
            name: String::new(),
            source: String::new(),
            axiom: Vec::new(),
            theta: 0.3142,
            alpha: 0.2,
            decay: 0.88,
            iterations: 5,
            rules: BTreeMap::new(),
            abop: None,
            look: Look::default(),
        }
    }
}

/// Is `b` allowed as a grammar symbol (printable ASCII, not `#`, which starts comments)?
pub fn is_symbol(b: u8) -> bool {
    b.is_ascii_graphic() && b != b'#'
}

/// Tolerance on the sum of a symbol's stochastic probabilities, either way
/// (a sum in `[1 - 1e-6, 1 + 1e-6]` passes, bounds included).
pub const PROBABILITY_SUM_TOLERANCE: f64 = 1e-6;

/// The range of `alpha` (and of the ABOP `length` and `width_scale`): wide
/// enough for any tree, narrow enough that positions and their squares stay
/// normal f32 numbers for every tree within the node limit.
pub const SIZE_RANGE: (f64, f64) = (1e-12, 1e10);

/// The range of `decay`: one segment's radius stays a normal f32 number.
pub const DECAY_RANGE: (f64, f64) = (1e-12, 1e10);

/// The largest `theta`, radians (a thousand and more turns).
pub const MAX_THETA: f64 = 1e4;

impl Grammar {
    /// Checks everything the parsers check, for grammars built in code (the
    /// viewer's sliders): parameters finite and in range, probabilities valid,
    /// symbols printable. Returns a message naming the faulty field.
    pub fn validate(&self) -> Result<(), String> {
        if self.axiom.is_empty() {
            return Err("the axiom is empty".into());
        }
        for (key, v) in [
            ("theta", self.theta),
            ("alpha", self.alpha),
            ("decay", self.decay),
        ] {
            check_parameter(key, v)?;
        }
        if self.iterations > MAX_ITERATIONS {
            return Err(format!(
                "iterations = {} is over the limit of {MAX_ITERATIONS}",
                self.iterations
            ));
        }
        if let Some(a) = &self.abop {
            if a.axiom.arities.len() != self.axiom.len() {
                return Err(format!(
                    "the axiom has {} symbols but {} parameter lists",
                    self.axiom.len(),
                    a.axiom.arities.len()
                ));
            }
            if !self.rules.is_empty() {
                return Err("a `turtle: abop` grammar has its rules in `abop`".into());
            }
        }
        if let Some(&b) = self.axiom.iter().find(|&&b| !is_symbol(b)) {
            return Err(format!(
                "the axiom holds a byte that is not a symbol: {b:#04x}"
            ));
        }
        for (&sym, rule) in &self.rules {
            let s = sym as char;
            if !is_symbol(sym) {
                return Err(format!("rule for byte {sym:#04x}, which is not a symbol"));
            }
            let all = rule
                .default
                .iter()
                .chain(rule.stochastic.iter().map(|s| &s.successor));
            for succ in all {
                if let Some(&b) = succ.iter().find(|&&b| !is_symbol(b)) {
                    return Err(format!("rule for {s}: byte {b:#04x} is not a symbol"));
                }
            }
            for alt in &rule.stochastic {
                check_probability(alt.probability).map_err(|e| format!("rule for {s}: {e}"))?;
            }
            check_probability_sum(&rule.stochastic).map_err(|e| format!("rule for {s}: {e}"))?;
        }
        Ok(())
    }

    /// What errors call the grammar: its file or preset, else its name.
    pub fn label(&self) -> &str {
        if self.source.is_empty() {
            &self.name
        } else {
            &self.source
        }
    }

    /// The successors that close more branches than they open (or leave
    /// some open), as `X -> successor` excerpts: with no rule for `[` or
    /// `]`, only they (or the axiom) can unbalance the string.
    pub fn unbalanced_successors(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (&sym, rule) in &self.rules {
            for succ in rule
                .default
                .iter()
                .chain(rule.stochastic.iter().map(|a| &a.successor))
            {
                if !balanced(succ) {
                    let text = String::from_utf8_lossy(succ);
                    out.push(format!(
                        "{} -> {}",
                        sym as char,
                        super::expr::excerpt(&text)
                    ));
                }
            }
        }
        if let Some(a) = &self.abop {
            for r in &a.rules {
                for succ in &r.successors {
                    if !balanced(&succ.symbols) {
                        out.push(format!(
                            "the rule for `{}` on line {}",
                            r.symbol as char, succ.line
                        ));
                    }
                }
            }
        }
        out
    }

    /// Is the bracket structure of every derived string the axiom's? True
    /// when no rule rewrites `[` or `]` and every successor is balanced.
    pub fn brackets_conserved(&self) -> bool {
        let rewritten = |b: u8| {
            self.rules.contains_key(&b)
                || self
                    .abop
                    .as_ref()
                    .is_some_and(|a| a.rules.iter().any(|r| r.symbol == b))
        };
        !rewritten(b'[') && !rewritten(b']') && self.unbalanced_successors().is_empty()
    }

    /// Does any symbol have stochastic successors (or, in `turtle: abop`,
    /// does any rule draw: `->(p)` or `rand()`)?
    pub fn is_stochastic(&self) -> bool {
        self.rules.values().any(|r| !r.stochastic.is_empty())
            || self.abop.as_ref().is_some_and(|a| a.is_stochastic())
    }
}

/// Does `s` close every `[` it opens, and no other?
fn balanced(s: &[u8]) -> bool {
    let mut depth = 0i64;
    for &b in s {
        match b {
            b'[' => depth += 1,
            b']' => {
                depth -= 1;
                if depth < 0 {
                    return false;
                }
            }
            _ => {}
        }
    }
    depth == 0
}

/// The first bracket of `s` that has no partner: its index and whether it is a `]`.
pub(crate) fn unmatched_bracket(s: &[u8]) -> Option<(usize, bool)> {
    let mut open = Vec::new();
    for (k, &b) in s.iter().enumerate() {
        match b {
            b'[' => open.push(k),
            b']' if open.pop().is_none() => {
                return Some((k, true));
            }
            _ => {}
        }
    }
    open.first().map(|&k| (k, false))
}

/// A turtle parameter must be finite and not negative; alpha and decay must
/// be positive; none may be subnormal or so large (or, for alpha and decay,
/// so small) that the tree's f32 numbers stop being normal.
pub(crate) fn check_parameter(key: &str, v: f64) -> Result<(), String> {
    if !v.is_finite() {
        return Err(format!("{key} = {v} is not a finite number"));
    }
    if v < 0.0 {
        return Err(format!("{key} = {v} is negative"));
    }
    if v == 0.0 && key != "theta" {
        return Err(format!("{key} must be greater than 0"));
    }
    let (lo, hi) = match key {
        "theta" => (f64::MIN_POSITIVE, MAX_THETA),
        "decay" => DECAY_RANGE,
        _ => SIZE_RANGE,
    };
    if v != 0.0 && !(lo..=hi).contains(&v) {
        return Err(format!(
            "{key} = {v:e} is outside {lo:e}..={hi:e} (the tree would leave the range of f32)"
        ));
    }
    Ok(())
}

pub(crate) fn check_probability(p: f64) -> Result<(), String> {
    if !(p.is_finite() && p > 0.0 && p <= 1.0) {
        return Err(format!("probability {p} is outside (0, 1]"));
    }
    Ok(())
}

pub(crate) fn check_probability_sum(alts: &[StochasticSuccessor]) -> Result<(), String> {
    let p: Vec<f64> = alts.iter().map(|a| a.probability).collect();
    check_sum(&p)
}

/// Probabilities (when any) must sum to 1 within [`PROBABILITY_SUM_TOLERANCE`]
/// either way. The sum is exact to a few ulps of 1, so the test allows 8 ulps
/// beyond the tolerance: 0.999999 and 1.000001 pass alike, 0.9999989 fails.
pub(crate) fn check_sum(p: &[f64]) -> Result<(), String> {
    if p.is_empty() {
        return Ok(());
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > PROBABILITY_SUM_TOLERANCE + 8.0 * f64::EPSILON {
        return Err(format!(
            "probabilities sum to {sum}, not 1 (tolerance 1e-6 either way)"
        ));
    }
    Ok(())
}
