//! The textbook dialect's grammar (`turtle: abop`): parametric rules with
//! conditions and context, stochastic groups, the axiom's parameters, the
//! `ignore:` list and the ABOP turtle's settings. [`super::parse()`] builds it;
//! the parametric rewriter and [`crate::turtle::abop`] read it.

use super::expr::{Cond, Num};
use super::modules::Params;

/// The ABOP turtle's settings (`length:`, `width_scale:`, `tropism:`, `elasticity:`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AbopTurtle {
    /// Length of `F` and `f` without an argument.
    pub length: f64,
    /// Scene units per unit of `!` width (a diameter).
    pub width_scale: f64,
    /// The tropism vector T.
    pub tropism: [f64; 3],
    /// The elasticity e: after each `F`, H turns toward T by `e * |H x T|`.
    pub elasticity: f64,
}

impl Default for AbopTurtle {
    /// Length 1, width scale 1, no tropism.
    fn default() -> Self {
        AbopTurtle {
            length: 1.0,
            width_scale: 1.0,
            tropism: [0.0, -1.0, 0.0],
            elasticity: 0.0,
        }
    }
}

/// One module of a context: its symbol, arity and the index of its first
/// parameter among the rule's bound parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct CtxModule {
    pub symbol: u8,
    pub arity: u8,
    pub first: u8,
}

/// One item of a right context: a module, or `[` / `]` (enter a branch, skip
/// to the end of the branch entered).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RightItem {
    Module(CtxModule),
    Open,
    Close,
}

/// A successor argument and the column it starts at (for rewrite-time errors).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Arg {
    pub num: Num,
    pub column: u32,
}

/// One successor: its modules' symbols and arities, the argument expressions
/// in order, and its probability (1 for a plain rule).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Successor {
    pub probability: f64,
    /// Cumulative probability scaled to 2^64 (u64::MAX for the last).
    pub threshold: u64,
    pub symbols: Box<[u8]>,
    pub arities: Box<[u8]>,
    pub args: Box<[Arg]>,
    /// Does evaluating it call `rand()`?
    pub draws: bool,
    /// Line of its rule.
    pub line: u32,
}

/// A rule (or a stochastic group of rules that share predecessor, context
/// and condition): tried in file order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ParamRule {
    /// Line and column of the predecessor.
    pub line: u32,
    pub column: u32,
    pub symbol: u8,
    pub arity: u8,
    pub left: Box<[CtxModule]>,
    pub right: Box<[RightItem]>,
    pub condition: Option<(Cond, u32)>,
    /// One successor, or the alternatives of a stochastic group.
    pub successors: Vec<Successor>,
    /// Written with `->(p)`: used only by stochastic rewriting.
    pub stochastic: bool,
    /// Number of parameters it binds (predecessor and contexts).
    pub bound: u8,
}

impl ParamRule {
    /// Does applying it draw random numbers (a choice or `rand()`)?
    pub fn draws(&self) -> bool {
        self.condition.as_ref().is_some_and(|(c, _)| c.draws())
            || self.successors.iter().any(|s| s.draws)
    }
}

/// The parts of a grammar that only the textbook dialect has.
#[derive(Clone, Debug, PartialEq)]
pub struct Abop {
    /// The file or preset the grammar came from, for rewrite-time errors.
    pub(crate) source: String,
    /// The axiom's parameters (its symbols are [`super::Grammar::axiom`]).
    pub(crate) axiom: Params,
    /// Rules in file order.
    pub(crate) rules: Vec<ParamRule>,
    /// Symbols that context matching skips.
    pub(crate) ignore: Vec<u8>,
    /// The defines, in order, with their values.
    pub(crate) defines: Vec<(String, f64)>,
    /// The turtle's settings.
    pub turtle: AbopTurtle,
}

impl Abop {
    /// The axiom's parameters.
    pub fn axiom_params(&self) -> &Params {
        &self.axiom
    }
    /// Number of rules (a stochastic group counts once).
    pub fn rule_count(&self) -> usize {
        self.rules.len()
    }
    /// The defines and their values, in file order.
    pub fn defines(&self) -> &[(String, f64)] {
        &self.defines
    }
    /// Symbols skipped by context matching.
    pub fn ignored(&self) -> &[u8] {
        &self.ignore
    }
    /// Does any rule have a left or right context?
    pub fn has_context(&self) -> bool {
        self.rules
            .iter()
            .any(|r| !r.left.is_empty() || !r.right.is_empty())
    }
    /// Does any rule choose at random (`->(p)` or `rand()`)?
    pub fn is_stochastic(&self) -> bool {
        self.rules.iter().any(|r| r.stochastic || r.draws())
    }
}
