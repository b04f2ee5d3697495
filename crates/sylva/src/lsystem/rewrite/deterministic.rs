//! Deterministic rewriting: every iteration's length from a per-symbol
//! recurrence, then the final string by memoised expansion.

use super::{Derivation, RewriteError, RewriteOptions};
use crate::lsystem::Grammar;
use rayon::prelude::*;

/// Deterministic rewriting by memoised expansion. The string after `n`
/// iterations is the concatenation of each axiom symbol's `n`-fold expansion,
/// and `expand(c, k)` is the concatenation of `expand(c', k - 1)` over `c`'s
/// successor. Every `(c, k)` is expanded symbol by symbol once; each later
/// occurrence is a block copy of the first one, already in the output. So the
/// work is a few thousand small steps plus memory-speed copies.
pub(super) fn derive_deterministic(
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
        params: None,
        lengths,
    })
}

/// The state of one memoised expansion: the output and where it has got to.
struct Expander<'a> {
    out: &'a mut [u8],
    at: usize,
    /// `first[k][c]`: where c's k-fold expansion was first written.
    first: Vec<[usize; 256]>,
    lens: &'a [[u64; 256]],
    succ: &'a [&'a [u8]],
}

impl Expander<'_> {
    /// Writes `c`'s `k`-fold expansion at `at` and moves `at` past it.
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

#[cfg(test)]
mod tests {
    use super::super::testing::run;
    use super::super::{derive, derive_with, Mode};
    use super::*;
    use crate::lsystem::parse;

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
}
