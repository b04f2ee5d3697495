//! Rewriting a grammar's axiom into its derived string: the public API lives
//! here, each algorithm and its machinery in a submodule.
//!
//! Every iteration's length is known, and checked against the growth limit,
//! before its string is allocated.
//!
//! - Deterministic: lengths come from a per-symbol recurrence, then the final
//!   string is written by memoised expansion: the first occurrence of a
//!   symbol's k-fold expansion is written symbol by symbol, every later one is
//!   a block copy of it (in parallel when long). Memory-bandwidth bound.
//! - Stochastic: one iteration at a time. Only the symbols that do not stay
//!   themselves are looked up (found 64 bytes at a time, with SSE2 on
//!   x86_64); the runs between them are block copies. On one thread the
//!   input is written in one pass into a buffer of the iteration's bound (the
//!   largest possible output, a by-product of the previous pass); on several,
//!   chunks' exact lengths are summed first and the chunks are written in
//!   parallel into their final places. The result does not depend on the
//!   chunking or the thread count.
//!
//! **Reproducibility promise.** A stochastic choice depends only on the seed,
//! the iteration number and the symbol's position in that iteration's input:
//! it is the `position`-th output of a wyrand stream (Wang Yi's generator: a
//! Weyl sequence finished by a 64x64->128-bit multiply) keyed by
//! `(seed, iteration)` through SplitMix64 (`choice_bits`), compared against
//! the cumulative probabilities scaled to 2^64. Same grammar, iterations and
//! seed: same string on every platform, thread count and later version of
//! Sylva; a test pins a hash.
//!
//! - `deterministic.rs`: the length recurrence and the memoised expansion.
//! - `stochastic.rs`: the iteration loop, on one thread or in parallel chunks.
//! - `table.rs`: the successor table and the loops that count and write an
//!   input's successors.
//! - `classify.rs`: the 64-byte classifiers of special bytes (SSE2, table).
//! - `stream.rs`: the random streams (SplitMix64 keys, wyrand on a Weyl
//!   sequence).
//! - `parametric.rs`: rewriting of `turtle: abop` grammars (parameters,
//!   conditions, context, stochastic groups, `rand()`), with `context.rs`,
//!   the branch-aware context matching of ABOP section 1.8.

mod classify;
mod context;
mod deterministic;
mod parametric;
mod stochastic;
mod stream;
mod table;
#[cfg(test)]
mod testing;

use super::grammar::Grammar;
use super::modules::Params;
use deterministic::derive_deterministic;
pub use parametric::BYTES_PER_SYMBOL;
use stochastic::derive_stochastic;

/// The default growth limit: the most symbols one iteration may produce.
pub const DEFAULT_MAX_SYMBOLS: u64 = 200_000_000;

/// Which successors rewriting uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Every symbol with a default successor becomes it.
    Deterministic,
    /// Symbols with stochastic successors pick one by probability, from `seed`.
    Stochastic {
        /// The seed of every choice.
        seed: u64,
    },
}

/// How to derive a grammar's string.
#[derive(Clone, Copy, Debug)]
pub struct RewriteOptions {
    /// Number of iterations.
    pub iterations: u32,
    /// Deterministic or stochastic.
    pub mode: Mode,
    /// Growth limit: the most symbols any iteration may produce.
    pub max_symbols: u64,
}

impl RewriteOptions {
    /// Options with the default growth limit.
    pub fn new(iterations: u32, mode: Mode) -> Self {
        RewriteOptions {
            iterations,
            mode,
            max_symbols: DEFAULT_MAX_SYMBOLS,
        }
    }
}

/// Why rewriting stopped.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RewriteError {
    /// The next iteration would exceed the growth limit; nothing was allocated for it.
    #[error(
        "iteration {iteration} would produce {needed} symbols, over the growth limit max_symbols = {limit}"
    )]
    TooManySymbols {
        /// The iteration (1-based) that would exceed it.
        iteration: u32,
        /// Its output length.
        needed: u64,
        /// The limit in force.
        limit: u64,
    },
    /// The next iteration's parametric string would take more bytes than
    /// the growth limit allows ([`BYTES_PER_SYMBOL`] per symbol).
    #[error(
        "iteration {iteration} would take {needed} bytes, over the growth limit of {limit} bytes ({BYTES_PER_SYMBOL} per symbol of max_symbols)"
    )]
    TooManyBytes {
        /// The iteration (1-based) that would exceed it.
        iteration: u32,
        /// Its size in bytes.
        needed: u64,
        /// The limit in force.
        limit: u64,
    },
    /// An expression failed while rewriting (`turtle: abop`).
    #[error("{}: {} at iteration {}, module {} (position {})", .0.place, .0.what, .0.iteration, .0.module, .0.position)]
    Eval(Box<EvalFailure>),
    /// The progress callback asked to stop.
    #[error("cancelled")]
    Cancelled,
}

/// An expression that failed at rewrite time: where, on what, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EvalFailure {
    /// The iteration (1-based) being written.
    pub iteration: u32,
    /// The module's index in that iteration's input.
    pub position: u64,
    /// The module, as text (a short excerpt).
    pub module: String,
    /// `file:line:column` of the failing expression.
    pub place: String,
    /// What went wrong (division by zero, a value that is not finite).
    pub what: String,
}

/// A derived string and the length after each iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct Derivation {
    /// The final string (in `turtle: abop`, each module's symbol).
    pub symbols: Vec<u8>,
    /// The modules' parameters (`turtle: abop`); `None` for the assignment's dialect.
    pub params: Option<Params>,
    /// `lengths[i]` is the length after `i` iterations (`lengths[0]`: the axiom).
    pub lengths: Vec<u64>,
}

/// Derives `g`'s string with no progress reporting.
pub fn derive(g: &Grammar, opts: &RewriteOptions) -> Result<Derivation, RewriteError> {
    derive_with(g, opts, &mut |_, _| true)
}

/// Derives `g`'s string; `progress(iteration, length)` is called once each
/// iteration's length is known and returns `false` to cancel.
pub fn derive_with(
    g: &Grammar,
    opts: &RewriteOptions,
    progress: &mut dyn FnMut(u32, u64) -> bool,
) -> Result<Derivation, RewriteError> {
    if g.axiom.len() as u64 > opts.max_symbols {
        let (needed, limit) = (g.axiom.len() as u64, opts.max_symbols);
        return Err(RewriteError::TooManySymbols {
            iteration: 0,
            needed,
            limit,
        });
    }
    if let Some(sys) = &g.abop {
        return parametric::derive_parametric(g, sys, opts, progress);
    }
    match opts.mode {
        Mode::Deterministic => derive_deterministic(g, opts, progress),
        Mode::Stochastic { .. } => derive_stochastic(g, opts, progress),
    }
}

#[cfg(test)]
mod tests {
    use super::stochastic::CHUNK;
    use super::*;
    use crate::lsystem::parse;

    #[test]
    fn parallel_chunks_match_one_thread() {
        let text = include_str!("../../../presets/small-tree.lsys");
        let g = parse(text, "t").unwrap();
        for mode in [Mode::Deterministic, Mode::Stochastic { seed: 11 }] {
            let opts = RewriteOptions::new(15, mode);
            let many = derive(&g, &opts).unwrap();
            assert!(many.symbols.len() > 2 * CHUNK);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            let one = pool.install(|| derive(&g, &opts).unwrap());
            assert_eq!(many, one);
        }
    }

    /// The textbook loop, as a reference for both algorithms.
    fn naive(g: &Grammar, iterations: u32) -> Vec<u8> {
        let mut s = g.axiom.clone();
        for _ in 0..iterations {
            let mut next = Vec::new();
            for &b in &s {
                match g.rules.get(&b).and_then(|r| r.default.as_ref()) {
                    Some(succ) => next.extend_from_slice(succ),
                    None => next.push(b),
                }
            }
            s = next;
        }
        s
    }

    proptest::proptest! {
        #[test]
        fn both_algorithms_match_the_textbook_loop(
            rules in proptest::collection::vec("[ABC+\\[\\]]{0,6}", 3),
            axiom in "[ABC]{1,4}",
            iterations in 0u32..9,
        ) {
            let text = format!("axiom: {axiom}\nA -> {}\nB -> {}\nC -> {}\n", rules[0], rules[1], rules[2]);
            let g = parse(&text, "t").unwrap();
            let want = naive(&g, iterations);
            let det = derive(&g, &RewriteOptions::new(iterations, Mode::Deterministic)).unwrap();
            proptest::prop_assert_eq!(&det.symbols, &want);
            // Without stochastic rules, the stochastic path must give the same string.
            let sto = derive(&g, &RewriteOptions::new(iterations, Mode::Stochastic { seed: 9 })).unwrap();
            proptest::prop_assert_eq!(&sto.symbols, &want);
            proptest::prop_assert_eq!(det.lengths, sto.lengths);
        }
    }

    /// FNV-1a, to pin derived strings in tests.
    fn fnv1a(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        })
    }

    #[test]
    fn pinned_hashes_of_small_tree() {
        let text = include_str!("../../../presets/small-tree.lsys");
        let g = parse(text, "t").unwrap();
        let det = derive(&g, &RewriteOptions::new(8, Mode::Deterministic))
            .unwrap()
            .symbols;
        assert_eq!(det.len(), 14_545);
        let sto = derive(&g, &RewriteOptions::new(8, Mode::Stochastic { seed: 42 }))
            .unwrap()
            .symbols;
        // Pinned: changing these breaks the reproducibility promise.
        assert_eq!((fnv1a(&det), sto.len(), fnv1a(&sto)), PINNED);
    }
    const PINNED: (u64, usize, u64) = (8014913230966795749, 14504, 4411002581975253587);
}
