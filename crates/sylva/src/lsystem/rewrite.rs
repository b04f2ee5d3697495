//! Rewriting: deterministic and seeded stochastic iteration.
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
    for (k, lens_k) in lens.iter().enumerate().skip(1) {
        let total = g
            .axiom
            .iter()
            .fold(0u64, |acc, &c| acc.saturating_add(lens_k[c as usize]));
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

/// Stochastic rewriting, one iteration at a time. Each iteration's largest
/// possible output (its bound) is a by-product of writing the previous one,
/// so the limit is checked before allocating without an extra pass; when the
/// bound is over the limit, the exact length is summed first (the same
/// draws). On one thread the whole input is written in one pass into a
/// buffer of the bound's size. On several, the exact length of every chunk is
/// summed first (cheap: only the non-identity symbols are looked at), then the
/// chunks write in parallel straight into their final places.
fn derive_stochastic(
    g: &Grammar,
    opts: &RewriteOptions,
    progress: &mut dyn FnMut(u32, u64) -> bool,
) -> Result<Derivation, RewriteError> {
    let parallel = rayon::current_num_threads() > 1;
    derive_stochastic_in(g, opts, progress, CHUNK, parallel)
}

/// [`derive_stochastic`] with the chunk size and the strategy given (the
/// string does not depend on either; tests vary them).
fn derive_stochastic_in(
    g: &Grammar,
    opts: &RewriteOptions,
    progress: &mut dyn FnMut(u32, u64) -> bool,
    chunk: usize,
    parallel: bool,
) -> Result<Derivation, RewriteError> {
    let table = Table::new(g);
    let mut lengths = vec![g.axiom.len() as u64];
    let mut current = g.axiom.clone();
    let mut bound = table.output_bound(&current);
    for it in 0..opts.iterations {
        let key = iteration_key(&opts.mode, it);
        let n = current.len();
        let too_many = |needed: u64| RewriteError::TooManySymbols {
            iteration: it + 1,
            needed,
            limit: opts.max_symbols,
        };
        let (next, next_bound) = if !parallel || n <= chunk {
            let mut room = bound;
            if room > opts.max_symbols {
                room = table.output_len(&current, 0, n, key);
                if room > opts.max_symbols {
                    return Err(too_many(room));
                }
            }
            let mut next = vec![0u8; room as usize];
            let (written, next_bound) = table.write(&current, 0, n, &mut next, key);
            next.truncate(written);
            (next, next_bound)
        } else {
            let chunks = chunk_bounds(n, chunk);
            let ranges: Vec<(usize, usize)> = chunks.windows(2).map(|w| (w[0], w[1])).collect();
            let room: Vec<u64> = ranges
                .par_iter()
                .map(|&(a, b)| table.output_len(&current, a, b, key))
                .collect();
            let needed = room.iter().fold(0u64, |s, &r| s.saturating_add(r));
            if needed > opts.max_symbols {
                return Err(too_many(needed));
            }
            let mut next = vec![0u8; needed as usize];
            let mut pieces = Vec::with_capacity(ranges.len());
            let mut rest: &mut [u8] = &mut next;
            for (&range, &len) in ranges.iter().zip(&room) {
                let (piece, tail) = rest.split_at_mut(len as usize);
                pieces.push((range, piece));
                rest = tail;
            }
            let input = &current;
            let next_bound = pieces
                .into_par_iter()
                .map(|((a, b), out)| {
                    let (written, next_bound) = table.write(input, a, b, out, key);
                    debug_assert_eq!(written, out.len());
                    next_bound
                })
                .reduce(|| 0, u64::saturating_add);
            (next, next_bound)
        };
        current = next;
        bound = next_bound;
        lengths.push(current.len() as u64);
        if !progress(it + 1, current.len() as u64) {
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

fn chunk_bounds(n: usize, chunk: usize) -> Vec<usize> {
    let mut b: Vec<usize> = (0..n).step_by(chunk).collect();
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

/// Alternatives of one symbol kept inline; more go through the slow path.
const FAST_ALTS: usize = 4;
/// Successors and identity runs up to this long are copied as one block of
/// this size (the excess is overwritten by what follows).
const PAD: usize = 32;

/// One symbol's successors laid out for a branch-free pick: the alternative
/// is the number of thresholds at or below the random bits.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Entry {
    /// Cumulative probabilities x 2^64 (u64::MAX where unused).
    thresholds: [u64; FAST_ALTS - 1],
    /// Each alternative's successor: offset in `Table::bytes`, length, and
    /// the largest output it can become in the next iteration.
    alts: [Alt; FAST_ALTS],
    /// Number of alternatives (1 for a deterministic symbol), at most FAST_ALTS.
    count: u8,
    /// More than FAST_ALTS alternatives: picked from `Table::alts`.
    slow: bool,
}

/// One alternative successor.
#[derive(Clone, Copy, Default)]
struct Alt {
    /// Cumulative probability x 2^64 (u64::MAX for the last alternative).
    threshold: u64,
    /// Offset of the successor in `Table::bytes`.
    off: usize,
    /// Length of the successor.
    len: usize,
    /// Sum of the longest successors of its symbols: its share of the next
    /// iteration's bound.
    next_bound: u64,
}

/// Successors of every byte for stochastic rewriting.
struct Table {
    entries: Box<[Entry; 256]>,
    /// Longest successor of each byte.
    max_len: [u64; 256],
    /// Every alternative of every byte.
    alts: Vec<Vec<Alt>>,
    /// All successors, then PAD zero bytes so that a PAD-byte copy from any
    /// successor stays in bounds.
    bytes: Vec<u8>,
    /// Bytes that do not simply stay themselves ("special"): the only ones the
    /// rewriting loops look up; the others are copied in runs.
    special: [bool; 256],
    /// The special bytes, for the SSE2 classifier.
    special_list: Vec<u8>,
}

impl Table {
    fn new(g: &Grammar) -> Table {
        let mut successors: Vec<Vec<(f64, Vec<u8>)>> = Vec::with_capacity(256);
        let mut max_len = [0u64; 256];
        for b in 0..=255u8 {
            let rule = g.rules.get(&b);
            let alts: Vec<(f64, Vec<u8>)> = match rule {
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
            max_len[b as usize] = alts.iter().map(|a| a.1.len() as u64).max().unwrap_or(0);
            successors.push(alts);
        }
        let unused = Alt {
            threshold: u64::MAX,
            ..Alt::default()
        };
        let empty = Entry {
            thresholds: [u64::MAX; FAST_ALTS - 1],
            alts: [unused; FAST_ALTS],
            count: 1,
            slow: false,
        };
        let mut t = Table {
            entries: Box::new([empty; 256]),
            max_len,
            alts: Vec::with_capacity(256),
            bytes: Vec::new(),
            special: [false; 256],
            special_list: Vec::new(),
        };
        for (b, alts) in successors.into_iter().enumerate() {
            let count = alts.len();
            t.special[b] = !(count == 1 && alts[0].1 == [b as u8]);
            if t.special[b] {
                t.special_list.push(b as u8);
            }
            let mut cumulative = 0.0f64;
            let mut list = Vec::with_capacity(count);
            for (k, (p, s)) in alts.into_iter().enumerate() {
                cumulative += p;
                let threshold = if k + 1 == count {
                    u64::MAX
                } else {
                    (cumulative * 18446744073709551616.0) as u64
                };
                let next_bound = s.iter().map(|&c| max_len[c as usize]).sum();
                list.push(Alt {
                    threshold,
                    off: t.bytes.len(),
                    len: s.len(),
                    next_bound,
                });
                t.bytes.extend_from_slice(&s);
            }
            let e = &mut t.entries[b];
            e.count = count.min(FAST_ALTS) as u8;
            e.slow = count > FAST_ALTS;
            if !e.slow {
                for (k, a) in list.iter().enumerate() {
                    if k + 1 < count {
                        e.thresholds[k] = a.threshold;
                    }
                    e.alts[k] = *a;
                }
            }
            t.alts.push(list);
        }
        t.bytes.extend_from_slice(&[0; PAD]);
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

    /// The successor of a slow entry for random bits `r`.
    #[cold]
    fn slow_pick(&self, b: u8, r: u64) -> &Alt {
        let alts = &self.alts[b as usize];
        alts.iter()
            .find(|a| r < a.threshold)
            .unwrap_or(alts.last().expect("one or more"))
    }

    /// The successor chosen for `b` at `position` in an iteration keyed by `key`.
    #[inline(always)]
    fn pick(&self, b: u8, key: u64, position: usize) -> &Alt {
        let e = &self.entries[b as usize];
        // A deterministic symbol draws too (branch-free); its thresholds make
        // the draw irrelevant.
        let r = wyrand(weyl(key, position as u64));
        if e.slow {
            return self.slow_pick(b, r);
        }
        &e.alts[Self::fast_pick(e, r) & (FAST_ALTS - 1)]
    }

    /// The most symbols `input` can become.
    fn output_bound(&self, input: &[u8]) -> u64 {
        input.iter().map(|&b| self.max_len[b as usize]).sum()
    }

    /// The exact number of symbols `input[start..end]` becomes (`input` is
    /// the whole iteration's string, positions are indices in it).
    fn output_len(&self, input: &[u8], start: usize, end: usize, key: u64) -> u64 {
        #[cfg(target_arch = "x86_64")]
        match self.special_list.len() {
            1..=4 => return self.output_len_with(&Sse2::<4>::new(self), input, start, end, key),
            5..=8 => return self.output_len_with(&Sse2::<8>::new(self), input, start, end, key),
            _ => {}
        }
        self.output_len_with(&ByTable(&self.special), input, start, end, key)
    }

    #[inline(always)]
    fn output_len_with<C: Classify>(
        &self,
        c: &C,
        input: &[u8],
        start: usize,
        end: usize,
        key: u64,
    ) -> u64 {
        let (mut total, mut specials) = (0u64, 0u64);
        for_each_special(c, &self.special, input, start, end, |p| {
            total += self.pick(input[p], key, p).len as u64;
            specials += 1;
        });
        total + (end - start) as u64 - specials
    }

    /// Writes the successors of `input[start..end]` (`input` is the whole
    /// iteration's string, positions are indices in it) into `out`, which has
    /// room for them. Returns the number written and the largest number of
    /// symbols those can become in the next iteration.
    fn write(
        &self,
        input: &[u8],
        start: usize,
        end: usize,
        out: &mut [u8],
        key: u64,
    ) -> (usize, u64) {
        #[cfg(target_arch = "x86_64")]
        match self.special_list.len() {
            1..=4 => return self.write_with(&Sse2::<4>::new(self), input, start, end, out, key),
            5..=8 => return self.write_with(&Sse2::<8>::new(self), input, start, end, out, key),
            _ => {}
        }
        self.write_with(&ByTable(&self.special), input, start, end, out, key)
    }

    /// [`Table::write`] with a given classifier: runs of bytes that stay
    /// themselves are block copies, only the special bytes are looked up.
    #[inline(always)]
    fn write_with<C: Classify>(
        &self,
        c: &C,
        input: &[u8],
        start: usize,
        end: usize,
        out: &mut [u8],
        key: u64,
    ) -> (usize, u64) {
        // `extra`: the next bound less one per symbol (wrapping; one per
        // symbol is added back at the end).
        let (mut o, mut run, mut extra) = (0usize, start, 0u64);
        for_each_special(c, &self.special, input, start, end, |p| {
            copy_padded(input, run, p - run, out, o);
            o += p - run;
            let a = self.pick(input[p], key, p);
            copy_padded(&self.bytes, a.off, a.len, out, o);
            o += a.len;
            extra = extra.wrapping_add(a.next_bound.wrapping_sub(1));
            run = p + 1;
        });
        copy_padded(input, run, end - run, out, o);
        o += end - run;
        (o, extra.wrapping_add((end - start) as u64))
    }
}

/// Copies `src[s..s + len]` to `out[o..o + len]` (both in bounds). A short
/// copy where both slices have room is one PAD-byte block (bytes past
/// `o + len` may be overwritten); anything else is an exact copy.
#[inline(always)]
fn copy_padded(src: &[u8], s: usize, len: usize, out: &mut [u8], o: usize) {
    if len <= PAD {
        let to = out.get_mut(o..).and_then(|t| t.first_chunk_mut::<PAD>());
        let from = src.get(s..).and_then(|t| t.first_chunk::<PAD>());
        if let (Some(to), Some(from)) = (to, from) {
            *to = *from;
            return;
        }
    }
    copy_exact(src, s, len, out, o);
}

#[inline(never)]
fn copy_exact(src: &[u8], s: usize, len: usize, out: &mut [u8], o: usize) {
    out[o..o + len].copy_from_slice(&src[s..s + len]);
}

/// Finds the special bytes of 64 bytes at a time.
trait Classify {
    /// Bit `j` is set if `block[j]` is special.
    fn block(&self, block: &[u8; 64]) -> u64;
}

/// The portable classifier: one table lookup per byte.
struct ByTable<'a>(&'a [bool; 256]);

impl Classify for ByTable<'_> {
    #[inline(always)]
    fn block(&self, block: &[u8; 64]) -> u64 {
        block
            .iter()
            .enumerate()
            .fold(0, |m, (j, &b)| m | (self.0[b as usize] as u64) << j)
    }
}

/// The SSE2 classifier for up to `N` special bytes: 16 bytes compared with
/// each of them at once (unused slots repeat a special byte).
#[cfg(target_arch = "x86_64")]
struct Sse2<const N: usize>([core::arch::x86_64::__m128i; N]);

#[cfg(target_arch = "x86_64")]
impl<const N: usize> Sse2<N> {
    fn new(t: &Table) -> Self {
        use core::arch::x86_64::_mm_set1_epi8;
        let list = &t.special_list;
        debug_assert!(!list.is_empty() && list.len() <= N);
        // SAFETY: SSE2 is part of the x86_64 baseline, always available.
        Sse2(core::array::from_fn(|k| unsafe {
            _mm_set1_epi8(list[k.min(list.len() - 1)] as i8)
        }))
    }
}

#[cfg(target_arch = "x86_64")]
impl<const N: usize> Classify for Sse2<N> {
    #[inline(always)]
    fn block(&self, block: &[u8; 64]) -> u64 {
        use core::arch::x86_64::*;
        let mut m = 0u64;
        for q in 0..4 {
            // SAFETY: SSE2 is part of the x86_64 baseline, always available;
            // the load reads bytes 16q..16q+16, inside the 64-byte array, and
            // `_mm_loadu_si128` has no alignment requirement.
            let hits = unsafe {
                let v = _mm_loadu_si128(block.as_ptr().add(16 * q).cast());
                let mut hit = _mm_cmpeq_epi8(v, self.0[0]);
                for s in &self.0[1..] {
                    hit = _mm_or_si128(hit, _mm_cmpeq_epi8(v, *s));
                }
                _mm_movemask_epi8(hit)
            };
            m |= (hits as u16 as u64) << (16 * q);
        }
        m
    }
}

/// Calls `f(p)` for every `p` in `start..end` where `input[p]` is special,
/// in order, classifying 64 bytes at a time (the last block, where `input`
/// has fewer than 64 bytes left, through the table).
#[inline(always)]
fn for_each_special<C: Classify>(
    c: &C,
    special: &[bool; 256],
    input: &[u8],
    start: usize,
    end: usize,
    mut f: impl FnMut(usize),
) {
    let mut base = start;
    while base < end {
        let mut m = match input.get(base..base + 64) {
            Some(block) => c.block(block.try_into().expect("64 bytes")),
            None => input[base..]
                .iter()
                .enumerate()
                .fold(0, |m, (j, &b)| m | (special[b as usize] as u64) << j),
        };
        if end - base < 64 {
            m &= (1u64 << (end - base)) - 1;
        }
        while m != 0 {
            f(base + m.trailing_zeros() as usize);
            m &= m - 1;
        }
        base += 64;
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

    /// The successors of `input[start..end]` symbol by symbol, straight from
    /// the grammar and the documented stream: the reference for the fast path.
    fn reference(g: &Grammar, input: &[u8], start: usize, end: usize, key: u64) -> Vec<u8> {
        let mut out = Vec::new();
        for (p, &b) in input.iter().enumerate().take(end).skip(start) {
            let rule = g.rules.get(&b);
            match rule {
                Some(r) if !r.stochastic.is_empty() => {
                    let bits = choice_bits(key, p as u64);
                    let (mut cumulative, count) = (0.0f64, r.stochastic.len());
                    let chosen = r.stochastic.iter().enumerate().find(|(k, a)| {
                        cumulative += a.probability;
                        *k + 1 == count || bits < (cumulative * 18446744073709551616.0) as u64
                    });
                    out.extend_from_slice(&chosen.unwrap().1.successor);
                }
                Some(Rule {
                    default: Some(d), ..
                }) => out.extend_from_slice(d),
                _ => out.push(b),
            }
        }
        out
    }

    /// One random rule: weighted successors (indices into the alphabet), or
    /// the identity.
    type RuleSpec = (Vec<(u32, Vec<usize>)>, bool);

    /// A grammar over `symbols` (the first `rules.len()` get rules: a
    /// default successor or weighted alternatives, possibly the identity).
    fn random_grammar(symbols: &[u8], rules: &[RuleSpec], axiom: Vec<u8>) -> Grammar {
        let mut g = Grammar {
            axiom,
            ..Grammar::default()
        };
        for (&b, (alts, identity)) in symbols.iter().zip(rules) {
            let succ = |s: &Vec<usize>| s.iter().map(|&i| symbols[i % symbols.len()]).collect();
            let rule = if *identity {
                Rule {
                    default: Some(vec![b]),
                    stochastic: vec![],
                }
            } else if alts.len() == 1 {
                Rule {
                    default: Some(succ(&alts[0].1)),
                    stochastic: vec![],
                }
            } else {
                let total: u32 = alts.iter().map(|a| a.0).sum();
                Rule {
                    default: None,
                    stochastic: alts
                        .iter()
                        .map(|(w, s)| StochasticSuccessor {
                            probability: *w as f64 / total as f64,
                            successor: succ(s),
                        })
                        .collect(),
                }
            };
            g.rules.insert(b, rule);
        }
        g
    }

    use crate::lsystem::{Rule, StochasticSuccessor};
    use proptest::prelude::*;

    /// Symbols of the random grammars: printable ones, a NUL and high bytes.
    const ALPHABET: &[u8] = b"A\x80B\x00CDEFGH\xffIJK[]+-/\\^_";

    fn rules_strategy() -> impl Strategy<Value = Vec<RuleSpec>> {
        let succ = prop::collection::vec(0usize..64, 0..40);
        let alts = prop::collection::vec((1u32..10, succ), 1..7);
        prop::collection::vec((alts, prop::bool::weighted(0.15)), 0..12)
    }

    /// An input of identity runs (of the symbols without rules, lengths
    /// 0..80) and other symbols.
    fn input_strategy() -> impl Strategy<Value = Vec<(usize, usize, usize)>> {
        prop::collection::vec((0usize..80, 0usize..64, 0usize..64), 0..24)
    }

    fn build_input(g: &Grammar, parts: &[(usize, usize, usize)]) -> Vec<u8> {
        let free: Vec<u8> = ALPHABET
            .iter()
            .copied()
            .filter(|b| !g.rules.contains_key(b))
            .collect();
        let mut input = Vec::new();
        for &(run, a, b) in parts {
            for j in 0..run {
                input.push(free[(a + j) % free.len()]);
            }
            input.push(ALPHABET[b % ALPHABET.len()]);
        }
        input
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("SYLVA_PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64)
        ))]
        #[test]
        fn fast_writes_match_the_symbol_by_symbol_reference(
            rules in rules_strategy(),
            parts in input_strategy(),
            cuts in prop::collection::vec(0usize..2000, 0..6),
            key in any::<u64>(),
            spare in 0usize..70,
        ) {
            let g = random_grammar(ALPHABET, &rules, vec![]);
            let table = Table::new(&g);
            let input = build_input(&g, &parts);
            let mut bounds: Vec<usize> = cuts.iter().map(|c| c % (input.len() + 1)).collect();
            bounds.extend([0, input.len()]);
            bounds.sort();
            let want = reference(&g, &input, 0, input.len(), key);
            let (mut got, mut next_bound) = (Vec::new(), 0u64);
            for w in bounds.windows(2) {
                let (a, b) = (w[0], w[1]);
                let piece = reference(&g, &input, a, b, key);
                prop_assert_eq!(table.output_len(&input, a, b, key), piece.len() as u64);
                prop_assert!(table.output_bound(&input[a..b]) >= piece.len() as u64);
                // Exact room, and room to spare (over-long padded stores).
                for room in [piece.len(), piece.len() + spare] {
                    let mut out = vec![0xAA; room];
                    let (n, nb) = table.write(&input, a, b, &mut out, key);
                    prop_assert_eq!(&out[..n], &piece[..]);
                    prop_assert_eq!(nb, table.output_bound(&piece));
                    let mut by_table = vec![0x55; room];
                    let r = table.write_with(&ByTable(&table.special), &input, a, b, &mut by_table, key);
                    prop_assert_eq!(r, (n, nb));
                    prop_assert_eq!(&by_table[..n], &piece[..]);
                    prop_assert_eq!(
                        table.output_len_with(&ByTable(&table.special), &input, a, b, key),
                        n as u64
                    );
                }
                got.extend_from_slice(&piece);
                next_bound += table.output_bound(&piece);
            }
            prop_assert_eq!(&got, &want);
            prop_assert_eq!(next_bound, table.output_bound(&want));
        }

        #[test]
        fn stochastic_strategies_and_chunkings_agree(
            rules in rules_strategy(),
            parts in input_strategy(),
            chunk in 1usize..300,
            iterations in 0u32..4,
            seed in any::<u64>(),
        ) {
            let mut g = random_grammar(ALPHABET, &rules, vec![]);
            g.axiom = build_input(&g, &parts);
            let mut opts = RewriteOptions::new(iterations, Mode::Stochastic { seed });
            opts.max_symbols = 1 << 16;
            let mut quiet = |_, _| true;
            let one = derive_stochastic_in(&g, &opts, &mut quiet, CHUNK, false);
            let many = derive_stochastic_in(&g, &opts, &mut quiet, chunk, true);
            prop_assert_eq!(&one, &many);
            if let Ok(d) = one {
                let mut s = g.axiom.clone();
                for it in 0..iterations {
                    s = reference(&g, &s, 0, s.len(), iteration_key(&opts.mode, it));
                    prop_assert_eq!(d.lengths[it as usize + 1], s.len() as u64);
                }
                prop_assert_eq!(d.symbols, s);
            }
        }
    }

    #[test]
    fn stochastic_growth_limit_counts_the_draws_when_the_bound_is_over() {
        // Each B becomes B or BBBBBBBBBB: bound 10 per B, about 5.5 on average.
        let mut g = parse("axiom: A\nB (0.5) -> B\nB (0.5) -> BBBBBBBBBB\n", "t").unwrap();
        g.axiom = vec![b'B'; 1000];
        let mode = Mode::Stochastic { seed: 5 };
        let exact = derive(&g, &RewriteOptions::new(1, mode))
            .unwrap()
            .symbols
            .len() as u64;
        assert!(exact > 1000 && exact < 10_000);
        for parallel in [false, true] {
            let mut quiet = |_, _| true;
            let mut opts = RewriteOptions::new(1, mode);
            opts.max_symbols = exact;
            let d = derive_stochastic_in(&g, &opts, &mut quiet, 100, parallel).unwrap();
            assert_eq!(d.lengths, vec![1000, exact]);
            opts.max_symbols = exact - 1;
            let e = derive_stochastic_in(&g, &opts, &mut quiet, 100, parallel).unwrap_err();
            assert_eq!(
                e,
                RewriteError::TooManySymbols {
                    iteration: 1,
                    needed: exact,
                    limit: exact - 1
                }
            );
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
