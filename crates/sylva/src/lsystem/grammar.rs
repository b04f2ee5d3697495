//! The grammar model: axiom, rules and the turtle's parameters.

use std::collections::BTreeMap;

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
    /// Display name (preset name or file stem).
    pub name: String,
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
    /// Rules by predecessor symbol.
    pub rules: BTreeMap<u8, Rule>,
}

impl Default for Grammar {
    fn default() -> Self {
        Grammar {
            name: String::new(),
            axiom: Vec::new(),
            theta: 0.3142,
            alpha: 0.2,
            decay: 0.88,
            iterations: 5,
            rules: BTreeMap::new(),
        }
    }
}

/// Is `b` allowed as a grammar symbol (printable ASCII, not `#`, which starts comments)?
pub fn is_symbol(b: u8) -> bool {
    b.is_ascii_graphic() && b != b'#'
}

/// Tolerance on the sum of a symbol's stochastic probabilities.
pub const PROBABILITY_SUM_TOLERANCE: f64 = 1e-6;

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

    /// Does any symbol have stochastic successors?
    pub fn is_stochastic(&self) -> bool {
        self.rules.values().any(|r| !r.stochastic.is_empty())
    }
}

/// A turtle parameter must be finite and not negative; alpha and decay must be positive.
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
    Ok(())
}

pub(crate) fn check_probability(p: f64) -> Result<(), String> {
    if !(p.is_finite() && p > 0.0 && p <= 1.0) {
        return Err(format!("probability {p} is outside (0, 1]"));
    }
    Ok(())
}

pub(crate) fn check_probability_sum(alts: &[StochasticSuccessor]) -> Result<(), String> {
    if alts.is_empty() {
        return Ok(());
    }
    let sum: f64 = alts.iter().map(|a| a.probability).sum();
    if (sum - 1.0).abs() > PROBABILITY_SUM_TOLERANCE {
        return Err(format!(
            "probabilities sum to {sum}, not 1 (tolerance 1e-6)"
        ));
    }
    Ok(())
}
