//! L-systems: the first stage of the pipeline.
//!
//! A [`Grammar`] (axiom, rules, turtle parameters) is read from the hand-written
//! text format ([`parse()`]: the assignment's dialect, or the textbook's with
//! `turtle: abop`: parametric modules, conditions, context, [`expr`]essions)
//! or the assignment's JSON ([`json`]), then rewritten ([`derive()`]) into a
//! string of turtle symbols for [`crate::turtle`] (with [`Params`] for the
//! textbook dialect's modules). A grammar may also say how its tree is
//! dressed ([`Look`]: leaf cards, bark and leaf textures).

pub mod abop;
pub mod expr;
mod grammar;
pub mod json;
mod look;
pub mod modules;
mod parse;
mod parse_abop;
mod rewrite;

pub use abop::{Abop, AbopTurtle};
pub use grammar::{Grammar, Rule, StochasticSuccessor, MAX_ITERATIONS};
pub use look::Look;
pub use modules::{Params, Text, MAX_PARAMS};
pub use parse::{parse, ParseError, ParseErrorKind};
pub use rewrite::{
    derive, derive_with, Derivation, EvalFailure, Mode, RewriteError, RewriteOptions,
    BYTES_PER_SYMBOL, DEFAULT_MAX_SYMBOLS,
};
