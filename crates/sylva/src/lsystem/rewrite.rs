//! Rewriting: deterministic and seeded stochastic iteration.
//!
//! Every iteration's length is known, and checked against the growth limit,
//! before its string is allocated.
//!
//! - Deterministic: lengths come from a per-symbol recurrence, then the final
//!   string is written by memoised expansion: the first occurrence of a
//!   symbol's k-fold expansion is written symbol by symbol, every later one is
//!   a block copy of it (in parallel when long). Memory-bandwidth bound.
//! - Stochastic: one iteration at a time, the input cut into chunks written in
//!   parallel into their own regions of the output (sized by each chunk's
//!   largest possible output), then closed up. The result does not depend on
//!   the chunking or the thread count.
//!
//! **Reproducibility promise.** A stochastic choice depends only on the seed,
//! the iteration number and the symbol's position in that iteration's input:
//! it is the `position`-th output of a wyrand stream (Wang Yi's generator: a
//! Weyl sequence finished by a 64x64->128-bit multiply) keyed by
//! `(seed, iteration)` through SplitMix64 (`choice_bits`), compared against
//! the cumulative probabilities scaled to 2^64. Same grammar, iterations and
//! seed: same string on every platform, thread count and later version of
//! Sylva; a test pins a hash.

use super::grammar::Grammar;
use rayon::prelude::*;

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
    /// The progress callback asked to stop.
    #[error("cancelled")]
    Cancelled,
}

/// A derived string and the length after each iteration.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Derivation {
    /// The final string.
    pub symbols: Vec<u8>,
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
    match opts.mode {
        Mode::Deterministic => derive_deterministic(g, opts, progress),
        Mode::Stochastic { .. } => derive_stochastic(g, opts, progress),
    }
}

/// Deterministic rewriting by memoised expansion. The string after `n`
/// iterations is the concatenation of each axiom symbol's `n`-fold expansion,
/// and `expand(c, k)` is the concatenation of `expand(c', k - 1)` over `c`'s
/// successor. Every `(c, k)` is expanded symbol by symbol once; each later
/// occurrence is a block copy of the first one, already in the output. So the
/// work is a few thousand small steps plus memory-speed copies.
fn derive_deterministic(
    g: &Grammar,
    opts: &RewriteOptions,
    progress: &mut dyn FnMut(u32, u64) -> bool,
) -> Result<Derivation, RewriteError> {
    let n = opts.iterations as usize;
    let identity: Vec<u8> = (0..=255u8).collect();
    let succ: Vec<&[u8]> = (0..=255u8)
        .map(
            |b| match g.rules.get(&b).and_then(|r| r.default.as_deref()) {
                Some(s) => s,
                None => &identity[b as usize..b as usize + 1],
            },
        )
        .collect();
    // lens[k][c]: length of c's k-fold expansion, saturating.
    let mut lens = vec![[1u64; 256]; n + 1];
    for k in 1..=n {
        for c in 0..256 {
            lens[k][c] = succ[c]
                .iter()
                .fold(0u64, |acc, &d| acc.saturating_add(lens[k - 1][d as usize]));
        }
    }
    let mut lengths = vec![g.axiom.len() as u64];
    for k in 1..=n {
        let total = g
            .axiom
            .iter()
            .fold(0u64, |acc, &c| acc.saturating_add(lens[k][c as usize]));
        if total > opts.max_symbols {
            let limit = opts.max_symbols;
            return Err(RewriteError::TooManySymbols {
                iteration: k as u32,
                needed: total,
                limit,
            });
        }
        lengths.push(total);
        if !progress(k as u32, total) {
            return Err(RewriteError::Cancelled);
        }
    }
    let mut out = vec![0u8; *lengths.last().expect("axiom length") as usize];
    let mut ex = Expander {
        out: &mut out,
        at: 0,
        first: vec![[usize::MAX; 256]; n + 1],
        lens: &lens,
        succ: &succ,
    };
    for &c in &g.axiom {
        ex.expand(c, n);
    }
    debug_assert_eq!(ex.at, out.len());
    Ok(Derivation {
        symbols: out,
        lengths,
    })
}

struct Expander<'a> {
    out: &'a mut [u8],
    at: usize,
    /// first[k][c]: where c's k-fold expansion was first written.
    first: Vec<[usize; 256]>,
    lens: &'a [[u64; 256]],
    succ: &'a [&'a [u8]],
}

impl Expander<'_> {
    fn expand(&mut self, c: u8, k: usize) {
        if k == 0 {
            self.out[self.at] = c;
            self.at += 1;
            return;
        }
        let len = self.lens[k][c as usize] as usize;
        let p = self.first[k][c as usize];
        if p != usize::MAX {
            copy_forward(self.out, p, self.at, len);
            self.at += len;
            return;
        }
        self.first[k][c as usize] = self.at;
        for &d in self.succ[c as usize] {
            self.expand(d, k - 1);
        }
    }
}

/// Copies `out[src..src + len]` to `out[dst..]` (`src + len <= dst`), in
/// parallel chunks when long.
fn copy_forward(out: &mut [u8], src: usize, dst: usize, len: usize) {
    const PARALLEL: usize = 1 << 21;
    let (head, tail) = out.split_at_mut(dst);
    let (from, to) = (&head[src..src + len], &mut tail[..len]);
    if len < PARALLEL {
        to.copy_from_slice(from);
    } else {
        to.par_chunks_mut(PARALLEL / 2)
            .zip(from.par_chunks(PARALLEL / 2))
            .for_each(|(t, f)| t.copy_from_slice(f));
    }
}

/// Stochastic rewriting, one iteration at a time. A cheap pass sums each
/// chunk's largest possible output (no random draws); when that bound is
/// within the limit, each chunk writes into its own bounded region in parallel
/// and the regions are closed up. Otherwise the exact lengths are summed first
/// (the same draws), so the limit is still checked before allocating.
fn derive_stochastic(
    g: &Grammar,
    opts: &RewriteOptions,
    progress: &mut dyn FnMut(u32, u64) -> bool,
) -> Result<Derivation, RewriteError> {
    let table = Table::new(g);
    let mut lengths = vec![g.axiom.len() as u64];
    let mut current = g.axiom.clone();
    for it in 0..opts.iterations {
        let key = iteration_key(&opts.mode, it);
        let chunks = chunk_bounds(current.len());
        let inputs: Vec<(usize, &[u8])> = chunks
            .windows(2)
            .map(|w| (w[0], &current[w[0]..w[1]]))
            .collect();
        let mut room: Vec<u64> = inputs
            .par_iter()
            .map(|(_, c)| table.output_bound(c))
            .collect();
        if room.iter().sum::<u64>() > opts.max_symbols {
            room = inputs
                .par_iter()
                .map(|&(at, c)| table.output_len(c, key, at as u64))
                .collect();
            let needed: u64 = room.iter().sum();
            if needed > opts.max_symbols {
                let limit = opts.max_symbols;
                return Err(RewriteError::TooManySymbols {
                    iteration: it + 1,
                    needed,
                    limit,
                });
            }
        }
        let mut next = vec![0u8; room.iter().sum::<u64>() as usize];
        let mut pieces = Vec::with_capacity(inputs.len());
        let mut rest: &mut [u8] = &mut next;
        for (&(at, input), &len) in inputs.iter().zip(&room) {
            let (piece, tail) = rest.split_at_mut(len as usize);
            pieces.push((at, input, piece));
            rest = tail;
        }
        let written: Vec<usize> = pieces
            .into_par_iter()
            .map(|(at, input, out)| table.write(input, out, key, at as u64))
            .collect();
        // Close up the regions, left to right.
        let (mut region, mut total) = (0usize, 0usize);
        for (&len, &room) in written.iter().zip(&room) {
            next.copy_within(region..region + len, total);
            region += room as usize;
            total += len;
        }
        next.truncate(total);
        current = next;
        lengths.push(total as u64);
        if !progress(it + 1, total as u64) {
            return Err(RewriteError::Cancelled);
        }
    }
    Ok(Derivation {
        symbols: current,
        lengths,
    })
}

/// Symbols per parallel chunk: big enough to amortise scheduling, small enough
/// to balance two to sixteen cores.
const CHUNK: usize = 1 << 18;

fn chunk_bounds(n: usize) -> Vec<usize> {
    let mut b: Vec<usize> = (0..n).step_by(CHUNK).collect();
    b.push(n);
    if b.len() == 1 {
        b.insert(0, 0);
    }
    b
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (Steele, Lea, Flood 2014).
#[inline]
fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn iteration_key(mode: &Mode, iteration: u32) -> u64 {
    match *mode {
        Mode::Deterministic => 0,
        Mode::Stochastic { seed } => {
            splitmix64(seed.wrapping_add(GOLDEN.wrapping_mul(iteration as u64 + 1)))
        }
    }
}

const WY0: u64 = 0xa076_1d64_78bd_642f;
const WY1: u64 = 0xe703_7ed1_a0b4_28db;

/// wyrand's output for Weyl state `s`.
#[inline(always)]
fn wyrand(s: u64) -> u64 {
    let m = (s as u128) * ((s ^ WY1) as u128);
    (m as u64) ^ ((m >> 64) as u64)
}

/// The Weyl state of the choice at `position` in an iteration keyed by `key`;
/// the next position's is `+ WY0`.
#[inline(always)]
fn weyl(key: u64, position: u64) -> u64 {
    key.wrapping_add(WY0.wrapping_mul(position.wrapping_add(1)))
}

/// The 64 random bits of the choice at `position` in an iteration keyed by `key`
/// (the rewriting loops compute exactly this, stepping the Weyl state).
#[cfg(test)]
#[inline]
pub(crate) fn choice_bits(key: u64, position: u64) -> u64 {
    wyrand(weyl(key, position))
}

const FIXED: u8 = 0;
const CHOICE: u8 = 1;
const SLOW: u8 = 2;

/// Alternatives of one symbol kept inline; more go through the slow path.
const FAST_ALTS: usize = 4;
/// Successor bytes kept inline for a one-store copy.
const PAD: usize = 16;

/// One symbol's successors laid out for a branch-free inner loop: the
/// alternative is the number of thresholds at or below the random bits.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Entry {
    /// Cumulative probabilities x 2^64 (u64::MAX where unused).
    thresholds: [u64; FAST_ALTS - 1],
    /// Number of alternatives (1 for a deterministic symbol).
    count: u8,
    /// Some alternative is longer than PAD, or there are more than FAST_ALTS.
    slow: bool,
    /// `FIXED` (one short successor), `CHOICE` (short alternatives) or `SLOW`.
    kind: u8,
    lens: [u8; FAST_ALTS],
    pads: [[u8; PAD]; FAST_ALTS],
}

/// Successors of every byte for stochastic rewriting.
struct Table {
    entries: Box<[Entry; 256]>,
    /// Longest successor of each byte.
    max_len: [u64; 256],
    /// Every alternative of every byte: threshold, offset in `bytes`, length.
    alts: Vec<Vec<(u64, usize, usize)>>,
    bytes: Vec<u8>,
}

impl Table {
    fn new(g: &Grammar) -> Table {
        let empty = Entry {
            thresholds: [u64::MAX; FAST_ALTS - 1],
            count: 1,
            slow: false,
            kind: FIXED,
            lens: [0; FAST_ALTS],
            pads: [[0; PAD]; FAST_ALTS],
        };
        let mut t = Table {
            entries: Box::new([empty; 256]),
            max_len: [0; 256],
            alts: Vec::with_capacity(256),
            bytes: Vec::new(),
        };
        for b in 0..=255u8 {
            let rule = g.rules.get(&b);
            let mut alts: Vec<(f64, Vec<u8>)> = match rule {
                Some(r) if !r.stochastic.is_empty() => r
                    .stochastic
                    .iter()
                    .map(|a| (a.probability, a.successor.clone()))
                    .collect(),
                _ => vec![(
                    1.0,
                    rule.and_then(|r| r.default.clone())
                        .unwrap_or_else(|| vec![b]),
                )],
            };
            let mut cumulative = 0.0f64;
            let mut list = Vec::with_capacity(alts.len());
            let count = alts.len();
            for (k, (p, s)) in alts.drain(..).enumerate() {
                cumulative += p;
                let threshold = if k + 1 == count {
                    u64::MAX
                } else {
                    (cumulative * 18446744073709551616.0) as u64
                };
                list.push((threshold, t.bytes.len(), s.len()));
                t.bytes.extend_from_slice(&s);
            }
            t.max_len[b as usize] = list.iter().map(|a| a.2 as u64).max().unwrap_or(0);
            let e = &mut t.entries[b as usize];
            e.count = count.min(FAST_ALTS) as u8;
            e.slow = count > FAST_ALTS || list.iter().any(|&(_, _, len)| len > PAD);
            e.kind = match (e.slow, count) {
                (true, _) => SLOW,
                (false, 1) => FIXED,
                _ => CHOICE,
            };
            if !e.slow {
                for (k, &(threshold, off, len)) in list.iter().enumerate() {
                    if k + 1 < count {
                        e.thresholds[k] = threshold;
                    }
                    e.lens[k] = len as u8;
                    e.pads[k][..len].copy_from_slice(&t.bytes[off..off + len]);
                }
            }
            t.alts.push(list);
        }
        t
    }

    /// Index of the alternative of a fast entry for random bits `r`.
    #[inline(always)]
    fn fast_pick(e: &Entry, r: u64) -> usize {
        let k = e
            .thresholds
            .iter()
            .map(|&t| (r >= t) as usize)
            .sum::<usize>();
        k.min(e.count as usize - 1)
    }

    /// (offset, length) of the successor of a slow entry.
    fn slow_pick(&self, b: u8, r: u64) -> (usize, usize) {
        let alts = &self.alts[b as usize];
        let &(_, off, len) = alts
            .iter()
            .find(|a| r < a.0)
            .unwrap_or(alts.last().expect("one or more"));
        (off, len)
    }

    /// The most symbols `input` can become.
    fn output_bound(&self, input: &[u8]) -> u64 {
        input.iter().map(|&b| self.max_len[b as usize]).sum()
    }

    /// The exact number of symbols `input` becomes.
    fn output_len(&self, input: &[u8], key: u64, first: u64) -> u64 {
        let mut total = 0u64;
        let mut state = weyl(key, first);
        for &b in input {
            let e = &self.entries[b as usize];
            total += if e.slow {
                self.slow_pick(b, wyrand(state)).1 as u64
            } else if e.count == 1 {
                e.lens[0] as u64
            } else {
                e.lens[Self::fast_pick(e, wyrand(state))] as u64
            };
            state = state.wrapping_add(WY0);
        }
        total
    }

    /// Writes the successors of `input` (whose first symbol is at `first` in
    /// the iteration's string) into `out`, which has room for them; returns
    /// the number written. The Weyl state advances by one step per symbol.
    fn write(&self, input: &[u8], out: &mut [u8], key: u64, first: u64) -> usize {
        let mut o = 0usize;
        let mut state = weyl(key, first);
        for &b in input {
            let e = &self.entries[b as usize];
            // The common case first: a short deterministic successor.
            let k = if e.kind == FIXED {
                0
            } else if e.kind == CHOICE {
                Self::fast_pick(e, wyrand(state))
            } else {
                let (off, len) = self.slow_pick(b, wyrand(state));
                out[o..o + len].copy_from_slice(&self.bytes[off..off + len]);
                o += len;
                state = state.wrapping_add(WY0);
                continue;
            };
            let len = e.lens[k & (FAST_ALTS - 1)] as usize;
            if let Some(dst) = out.get_mut(o..o + PAD) {
                dst.copy_from_slice(&e.pads[k & (FAST_ALTS - 1)]);
            } else {
                out[o..o + len].copy_from_slice(&e.pads[k & (FAST_ALTS - 1)][..len]);
            }
            o += len;
            state = state.wrapping_add(WY0);
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsystem::parse;

    fn run(text: &str, iterations: u32, mode: Mode) -> Vec<Vec<u8>> {
        let g = parse(text, "t").unwrap();
        (1..=iterations)
            .map(|n| derive(&g, &RewriteOptions::new(n, mode)).unwrap().symbols)
            .collect()
    }

    #[test]
    fn the_assignment_example_follows_its_rules() {
        let out = run(
            "axiom: AB\nA -> AA\nB -> BXB\nX ->\n",
            3,
            Mode::Deterministic,
        );
        assert_eq!(out[0], b"AABXB");
        assert_eq!(out[1], b"AAAABXBBXB");
        assert_eq!(out[2], b"AAAAAAAABXBBXBBXBBXB");
    }

    #[test]
    fn only_stochastic_symbols_stay_in_deterministic_mode() {
        let out = run("axiom: AB\nA (1) -> AA\nB -> BB\n", 2, Mode::Deterministic);
        assert_eq!(out[1], b"ABBBB");
    }

    #[test]
    fn stochastic_uses_default_where_no_alternatives() {
        let out = run(
            "axiom: AB\nA (1) -> AA\nB -> BB\n",
            2,
            Mode::Stochastic { seed: 1 },
        );
        assert_eq!(out[1], b"AAAABBBB");
    }

    #[test]
    fn stochastic_frequencies_follow_probabilities() {
        let g = parse("axiom: A\nA -> AA\nB -> X\nB(0.2)->X\nB(0.8)->Y\n", "t").unwrap();
        let mut g2 = g.clone();
        g2.axiom = vec![b'B'; 200_000];
        let d = derive(&g2, &RewriteOptions::new(1, Mode::Stochastic { seed: 7 })).unwrap();
        let x = d.symbols.iter().filter(|&&b| b == b'X').count() as f64 / 200_000.0;
        assert!((x - 0.2).abs() < 0.005, "{x}");
    }

    #[test]
    fn seeds_reproduce_and_differ() {
        let text = include_str!("../../presets/small-tree.lsys");
        let a = run(text, 6, Mode::Stochastic { seed: 3 });
        let b = run(text, 6, Mode::Stochastic { seed: 3 });
        let c = run(text, 6, Mode::Stochastic { seed: 4 });
        assert_eq!(a, b);
        assert_ne!(a[5], c[5]);
    }

    #[test]
    fn parallel_chunks_match_one_thread() {
        let text = include_str!("../../presets/small-tree.lsys");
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

    #[test]
    fn growth_limit_stops_before_allocating() {
        let g = parse("axiom: A\nA -> AAAAAAAAAA\n", "t").unwrap();
        let opts = RewriteOptions {
            iterations: 30,
            mode: Mode::Deterministic,
            max_symbols: 1000,
        };
        let e = derive(&g, &opts).unwrap_err();
        assert_eq!(
            e,
            RewriteError::TooManySymbols {
                iteration: 4,
                needed: 10_000,
                limit: 1000
            }
        );
        assert!(e.to_string().contains("max_symbols = 1000"));
        // 10^30 symbols would be asked for by the last iteration: it must fail fast.
        let opts = RewriteOptions::new(30, Mode::Deterministic);
        assert!(matches!(
            derive(&g, &opts),
            Err(RewriteError::TooManySymbols { iteration: 9, .. })
        ));
    }

    #[test]
    fn progress_can_cancel() {
        let g = parse("axiom: A\nA -> AA\n", "t").unwrap();
        let mut calls = 0;
        let r = derive_with(
            &g,
            &RewriteOptions::new(10, Mode::Deterministic),
            &mut |_, _| {
                calls += 1;
                calls < 3
            },
        );
        assert_eq!(r, Err(RewriteError::Cancelled));
        assert_eq!(calls, 3);
    }

    #[test]
    fn choices_follow_the_documented_stream() {
        let g = parse("axiom: A\nB (0.25) -> X\nB (0.75) -> Y\n", "t").unwrap();
        let mut g2 = g.clone();
        g2.axiom = vec![b'B'; 5000];
        let seed = 1234;
        let d = derive(&g2, &RewriteOptions::new(1, Mode::Stochastic { seed })).unwrap();
        let key = iteration_key(&Mode::Stochastic { seed }, 0);
        let threshold = (0.25 * 18446744073709551616.0) as u64;
        for (i, &b) in d.symbols.iter().enumerate() {
            let want = if choice_bits(key, i as u64) < threshold {
                b'X'
            } else {
                b'Y'
            };
            assert_eq!(b, want, "position {i}");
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
        let text = include_str!("../../presets/small-tree.lsys");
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
