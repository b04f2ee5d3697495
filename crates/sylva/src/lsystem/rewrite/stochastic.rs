//! Stochastic rewriting: one iteration at a time, each checked against the
//! growth limit before its string is allocated, on one thread or in parallel
//! chunks (the string is the same either way).

use super::stream::iteration_key;
use super::table::Table;
use super::{Derivation, RewriteError, RewriteOptions};
use crate::lsystem::Grammar;
use rayon::prelude::*;

/// Stochastic rewriting, one iteration at a time. Each iteration's largest
/// possible output (its bound) is a by-product of writing the previous one,
/// so the limit is checked before allocating without an extra pass; when the
/// bound is over the limit, the exact length is summed first (the same
/// draws). On one thread the whole input is written in one pass into a
/// buffer of the bound's size. On several, the exact length of every chunk is
/// summed first (cheap: only the non-identity symbols are looked at), then the
/// chunks write in parallel straight into their final places.
pub(super) fn derive_stochastic(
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
        params: None,
        lengths,
    })
}

/// Symbols per parallel chunk: big enough to amortise scheduling, small enough
/// to balance two to sixteen cores.
pub(super) const CHUNK: usize = 1 << 18;

/// The boundaries of `0..n` cut every `chunk` symbols: the multiples of
/// `chunk` below `n`, then `n` (`[0, 0]` when `n` is 0).
fn chunk_bounds(n: usize, chunk: usize) -> Vec<usize> {
    let mut b: Vec<usize> = (0..n).step_by(chunk).collect();
    b.push(n);
    if b.len() == 1 {
        b.insert(0, 0);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::super::stream::choice_bits;
    use super::super::testing::{
        build_input, config, input_strategy, random_grammar, reference, rules_strategy, run,
        ALPHABET,
    };
    use super::super::{derive, Mode};
    use super::*;
    use crate::lsystem::parse;
    use proptest::prelude::*;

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
        let text = include_str!("../../../presets/small-tree.lsys");
        let a = run(text, 6, Mode::Stochastic { seed: 3 });
        let b = run(text, 6, Mode::Stochastic { seed: 3 });
        let c = run(text, 6, Mode::Stochastic { seed: 4 });
        assert_eq!(a, b);
        assert_ne!(a[5], c[5]);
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

    proptest! {
        #![proptest_config(config())]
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
}
