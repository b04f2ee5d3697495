//! Rewriting: deterministic and seeded stochastic iteration, in parallel.
//!
//! Each iteration first sums the successor lengths of its input (so the
//! output's length is known, and checked against the growth limit, before any
//! allocation), then writes every input chunk's successors into its own slice
//! of the output, chunks in parallel. The prefix sums of the chunk lengths give
//! each chunk its place, so the result does not depend on the thread count.
//!
//! **Reproducibility promise.** A stochastic choice depends only on the seed,
//! the iteration number and the symbol's position in that iteration's input:
//! it is the `position`-th output of a SplitMix64 stream keyed by
//! `(seed, iteration)` (see [`choice_bits`]), compared against the cumulative
//! probabilities scaled to 2^64. Same grammar, iterations and seed: same string
//! on every platform, thread count and later version of Sylva; a test pins a hash.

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

/// Derives `g`'s string; `progress(iteration, length)` is called after each
/// iteration and returns `false` to cancel.
pub fn derive_with(
    g: &Grammar,
    opts: &RewriteOptions,
    progress: &mut dyn FnMut(u32, u64) -> bool,
) -> Result<Derivation, RewriteError> {
    let table = Table::new(g, opts.mode);
    let mut lengths = vec![g.axiom.len() as u64];
    if g.axiom.len() as u64 > opts.max_symbols {
        let (needed, limit) = (g.axiom.len() as u64, opts.max_symbols);
        return Err(RewriteError::TooManySymbols {
            iteration: 0,
            needed,
            limit,
        });
    }
    let mut current = g.axiom.clone();
    for it in 0..opts.iterations {
        let key = iteration_key(&opts.mode, it);
        let chunks = chunk_bounds(current.len());
        let chunk_lens: Vec<u64> = chunks
            .par_windows(2)
            .map(|w| table.output_len(&current[w[0]..w[1]], key, w[0] as u64))
            .collect();
        let total: u64 = chunk_lens.iter().sum();
        if total > opts.max_symbols {
            let limit = opts.max_symbols;
            return Err(RewriteError::TooManySymbols {
                iteration: it + 1,
                needed: total,
                limit,
            });
        }
        let mut next = vec![0u8; total as usize];
        let mut pieces = Vec::with_capacity(chunk_lens.len());
        let mut rest: &mut [u8] = &mut next;
        for (w, &len) in chunks.windows(2).zip(&chunk_lens) {
            let (piece, tail) = rest.split_at_mut(len as usize);
            pieces.push((w[0], w[1], piece));
            rest = tail;
        }
        pieces
            .into_par_iter()
            .for_each(|(a, b, out)| table.write(&current[a..b], out, key, a as u64));
        current = next;
        lengths.push(total);
        if !progress(it + 1, total) {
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

/// The 64 random bits of the choice at `position` in an iteration keyed by `key`.
#[inline]
pub(crate) fn choice_bits(key: u64, position: u64) -> u64 {
    splitmix64(key.wrapping_add(GOLDEN.wrapping_mul(position.wrapping_add(1))))
}

const PAD: usize = 16;

/// Successors laid out for the inner loops.
struct Table {
    /// Deterministic successor of each byte (identity where none): offset, length.
    det: [(u32, u32); 256],
    /// The first `PAD` bytes of each deterministic successor, for one-store copies.
    pad: [[u8; PAD]; 256],
    /// Stochastic alternatives of each byte: start and count in `alts`.
    stoch: [(u32, u32); 256],
    /// Alternatives: threshold (cumulative probability x 2^64), offset, length.
    alts: Vec<(u64, u32, u32)>,
    bytes: Vec<u8>,
    stochastic: bool,
}

impl Table {
    fn new(g: &Grammar, mode: Mode) -> Table {
        let mut t = Table {
            det: [(0, 0); 256],
            pad: [[0; PAD]; 256],
            stoch: [(0, 0); 256],
            alts: Vec::new(),
            bytes: Vec::new(),
            stochastic: matches!(mode, Mode::Stochastic { .. }),
        };
        for b in 0..=255u8 {
            let rule = g.rules.get(&b);
            let succ: Vec<u8> = match rule.and_then(|r| r.default.as_ref()) {
                Some(s) => s.clone(),
                None => vec![b],
            };
            t.det[b as usize] = t.push(&succ);
            let n = succ.len().min(PAD);
            t.pad[b as usize][..n].copy_from_slice(&succ[..n]);
            if let (true, Some(r)) = (t.stochastic, rule) {
                if !r.stochastic.is_empty() {
                    let start = t.alts.len() as u32;
                    let mut cumulative = 0.0f64;
                    for (k, alt) in r.stochastic.iter().enumerate() {
                        cumulative += alt.probability;
                        let last = k + 1 == r.stochastic.len();
                        let threshold = if last {
                            u64::MAX
                        } else {
                            (cumulative * 18446744073709551616.0) as u64
                        };
                        let (off, len) = t.push(&alt.successor);
                        t.alts.push((threshold, off, len));
                    }
                    t.stoch[b as usize] = (start, r.stochastic.len() as u32);
                }
            }
        }
        t
    }

    fn push(&mut self, s: &[u8]) -> (u32, u32) {
        let off = self.bytes.len() as u32;
        self.bytes.extend_from_slice(s);
        (off, s.len() as u32)
    }

    /// The successor (offset, length) of `b` at `position`.
    #[inline]
    fn pick(&self, b: u8, key: u64, position: u64) -> (u32, u32) {
        let (start, count) = self.stoch[b as usize];
        if count == 0 {
            return self.det[b as usize];
        }
        let r = choice_bits(key, position);
        let alts = &self.alts[start as usize..(start + count) as usize];
        for &(threshold, off, len) in alts {
            if r < threshold {
                return (off, len);
            }
        }
        let &(_, off, len) = alts.last().expect("count > 0");
        (off, len)
    }

    fn output_len(&self, input: &[u8], key: u64, first: u64) -> u64 {
        if !self.stochastic {
            return input.iter().map(|&b| self.det[b as usize].1 as u64).sum();
        }
        let mut total = 0u64;
        for (i, &b) in input.iter().enumerate() {
            total += self.pick(b, key, first + i as u64).1 as u64;
        }
        total
    }

    fn write(&self, input: &[u8], out: &mut [u8], key: u64, first: u64) {
        let n = out.len();
        let mut o = 0usize;
        for (i, &b) in input.iter().enumerate() {
            let (off, len) = if self.stochastic && self.stoch[b as usize].1 != 0 {
                self.pick(b, key, first + i as u64)
            } else {
                // Short deterministic successor: one 16-byte store while room remains.
                let (off, len) = self.det[b as usize];
                if let Some(dst) = out.get_mut(o..o + PAD) {
                    if len as usize <= PAD {
                        dst.copy_from_slice(&self.pad[b as usize]);
                        o += len as usize;
                        continue;
                    }
                }
                (off, len)
            };
            let (off, len) = (off as usize, len as usize);
            out[o..o + len].copy_from_slice(&self.bytes[off..off + len]);
            o += len;
        }
        debug_assert_eq!(o, n);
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
    const PINNED: (u64, usize, u64) = (8014913230966795749, 14542, 16350601794493665611);
}
