//! Parametric rewriting (`turtle: abop`): one iteration at a time over the
//! flat string of [`Params`]. Modules whose symbol has no rule are copied in
//! runs (three block copies); each other module tries its symbol's rules in
//! file order (arity, context, condition), and the first that matches writes
//! its successor: the symbols and arities as blocks, each argument from its
//! compiled expression.
//!
//! Every iteration's size is bounded before it is allocated: the bound
//! (each module's largest successor) is checked against the growth limit,
//! and when it is over, the exact size is counted first (conditions and
//! context evaluated, nothing written). Stochastic choices and `rand()`
//! depend only on the seed, the iteration and the module's position, so the
//! string is the same on any number of threads; long strings are rewritten
//! in chunks on all cores and joined.

use super::context::Nav;
use super::stream::{iteration_key, weyl, wyrand};
use super::{Derivation, EvalFailure, Mode, RewriteError, RewriteOptions};
use crate::lsystem::abop::{Abop, Successor};
use crate::lsystem::expr::{excerpt, Draw, EvalError, Mean, MAX_BOUND};
use crate::lsystem::modules::{module_text, Params};
use crate::lsystem::Grammar;
use rayon::prelude::*;

/// Bytes a parametric string may take per module of the growth limit:
/// a string holds at most `max_symbols` modules in `4 * max_symbols` bytes.
pub const BYTES_PER_SYMBOL: u64 = 4;

/// Strings shorter than this are rewritten on one thread.
const PARALLEL_MIN: usize = 1 << 16;

/// Salt that separates `rand()`'s stream from the choices' stream.
const RAND_SALT: u64 = 0x5851_f42d_4c95_7f2d;

/// The rules of a grammar laid out per symbol for rewriting.
struct Compiled<'a> {
    sys: &'a Abop,
    /// Rule indices of symbol `s`: `order[first[s]..first[s + 1]]`, in file order.
    first: [u32; 257],
    order: Vec<u32>,
    /// Largest successor of each symbol (modules, values); 1 and the
    /// module's own arity for a module kept as it is.
    max_modules: [u64; 256],
    max_values: [u64; 256],
    context: bool,
    stochastic: bool,
}

impl<'a> Compiled<'a> {
    fn new(sys: &'a Abop, stochastic: bool) -> Self {
        let mut by: Vec<Vec<u32>> = vec![Vec::new(); 256];
        for (k, r) in sys.rules.iter().enumerate() {
            if r.stochastic && !stochastic {
                continue;
            }
            by[r.symbol as usize].push(k as u32);
        }
        let mut first = [0u32; 257];
        let mut order = Vec::new();
        let mut max_modules = [1u64; 256];
        let mut max_values = [0u64; 256];
        for s in 0..256 {
            first[s] = order.len() as u32;
            for &k in &by[s] {
                for succ in &sys.rules[k as usize].successors {
                    max_modules[s] = max_modules[s].max(succ.symbols.len() as u64);
                    max_values[s] = max_values[s].max(succ.args.len() as u64);
                }
            }
            order.extend_from_slice(&by[s]);
        }
        first[256] = order.len() as u32;
        Compiled {
            sys,
            first,
            order,
            max_modules,
            max_values,
            context: sys.has_context(),
            stochastic,
        }
    }

    #[inline]
    fn rules_of(&self, s: u8) -> &[u32] {
        &self.order[self.first[s as usize] as usize..self.first[s as usize + 1] as usize]
    }

    #[inline]
    fn has_rules(&self, s: u8) -> bool {
        self.first[s as usize] != self.first[s as usize + 1]
    }
}

/// The random draws of one module for `rand()`: a stream keyed by the
/// iteration and the module's position, started when first used.
struct Draws {
    key: u64,
    position: u64,
    state: Option<u64>,
}

impl Draw for Draws {
    #[inline]
    fn next(&mut self) -> f64 {
        let s = self.state.get_or_insert_with(|| {
            splitmix(self.key ^ self.position.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        });
        *s = s.wrapping_add(0xa076_1d64_78bd_642f);
        (wyrand(*s) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[inline]
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Where rewriting writes: a counter of the output's size, or the output.
trait Sink {
    /// Copies a run of modules unchanged.
    fn copy(&mut self, syms: &[u8], arities: &[u8], values: &[f64]);
    /// Writes a successor with the rule's bound parameters; on failure, the
    /// index of the argument that failed.
    fn successor(
        &mut self,
        succ: &Successor,
        bound: &[f64],
        draw: &mut dyn Draw,
    ) -> Result<(), (usize, EvalError)>;
}

/// Counts modules and values.
#[derive(Default)]
struct Count {
    modules: u64,
    values: u64,
}

impl Sink for Count {
    fn copy(&mut self, syms: &[u8], _: &[u8], values: &[f64]) {
        self.modules += syms.len() as u64;
        self.values += values.len() as u64;
    }
    fn successor(
        &mut self,
        s: &Successor,
        _: &[f64],
        _: &mut dyn Draw,
    ) -> Result<(), (usize, EvalError)> {
        self.modules += s.symbols.len() as u64;
        self.values += s.args.len() as u64;
        Ok(())
    }
}

/// The output string being written.
#[derive(Default)]
struct Out {
    syms: Vec<u8>,
    arities: Vec<u8>,
    values: Vec<f64>,
}

impl Out {
    fn with_capacity(modules: usize, values: usize) -> Out {
        Out {
            syms: Vec::with_capacity(modules),
            arities: Vec::with_capacity(modules),
            values: Vec::with_capacity(values),
        }
    }
}

impl Sink for Out {
    #[inline]
    fn copy(&mut self, syms: &[u8], arities: &[u8], values: &[f64]) {
        self.syms.extend_from_slice(syms);
        self.arities.extend_from_slice(arities);
        self.values.extend_from_slice(values);
    }
    #[inline]
    fn successor(
        &mut self,
        s: &Successor,
        bound: &[f64],
        draw: &mut dyn Draw,
    ) -> Result<(), (usize, EvalError)> {
        self.syms.extend_from_slice(&s.symbols);
        self.arities.extend_from_slice(&s.arities);
        for (k, a) in s.args.iter().enumerate() {
            let v = a.num.eval(bound, draw).map_err(|e| (k, e))?;
            self.values.push(v);
        }
        Ok(())
    }
}

/// One iteration's input and what it needs.
struct Input<'a> {
    syms: &'a [u8],
    arities: &'a [u8],
    values: &'a [f64],
    nav: Option<Nav<'a>>,
    /// Key of the iteration's choices.
    key: u64,
    /// Key of the iteration's `rand()` draws.
    rand_key: u64,
    /// 1-based iteration, for errors.
    iteration: u32,
}

/// Rewrites modules `range` (values from `v0`) into `sink`.
fn run<S: Sink>(
    c: &Compiled<'_>,
    input: &Input<'_>,
    range: std::ops::Range<usize>,
    v0: usize,
    sink: &mut S,
) -> Result<(), RewriteError> {
    let (syms, ars, vals) = (input.syms, input.arities, input.values);
    let mut bound = [0.0f64; MAX_BOUND];
    let (mut run_start, mut run_v) = (range.start, v0);
    let mut v = v0;
    for i in range.clone() {
        let s = syms[i];
        let a = ars[i] as usize;
        if !c.has_rules(s) {
            v += a;
            continue;
        }
        if run_start < i {
            sink.copy(&syms[run_start..i], &ars[run_start..i], &vals[run_v..v]);
        }
        let p = &vals[v..v + a];
        if !apply(c, input, i, s, p, &mut bound, sink)? {
            sink.copy(&syms[i..i + 1], &ars[i..i + 1], p);
        }
        v += a;
        run_start = i + 1;
        run_v = v;
    }
    if run_start < range.end {
        sink.copy(
            &syms[run_start..range.end],
            &ars[run_start..range.end],
            &vals[run_v..v],
        );
    }
    Ok(())
}

/// Applies the first matching rule of module `i` (symbol `s`, values `p`);
/// false when none matches.
#[inline]
fn apply<S: Sink>(
    c: &Compiled<'_>,
    input: &Input<'_>,
    i: usize,
    s: u8,
    p: &[f64],
    bound: &mut [f64; MAX_BOUND],
    sink: &mut S,
) -> Result<bool, RewriteError> {
    for &k in c.rules_of(s) {
        let rule = &c.sys.rules[k as usize];
        if rule.arity as usize != p.len() {
            continue;
        }
        bound[..p.len()].copy_from_slice(p);
        if c.context {
            let nav = input.nav.as_ref().expect("context grammars navigate");
            if !rule.left.is_empty() && !nav.left(i, &rule.left, bound) {
                continue;
            }
            if !rule.right.is_empty() && !nav.right(i, &rule.right, bound) {
                continue;
            }
        }
        let bound = &bound[..rule.bound as usize];
        let mut draws = Draws {
            key: input.rand_key,
            position: i as u64,
            state: None,
        };
        let draw: &mut dyn Draw = if c.stochastic { &mut draws } else { &mut Mean };
        if let Some((cond, column)) = &rule.condition {
            match cond.eval(bound, draw) {
                Ok(true) => {}
                Ok(false) => continue,
                Err(e) => return Err(failure(c, input, i, p, rule.line, *column, e)),
            }
        }
        let succ = match &rule.successors[..] {
            [one] => one,
            alts => {
                let r = wyrand(weyl(input.key, i as u64));
                alts.iter()
                    .find(|a| r < a.threshold)
                    .unwrap_or(&alts[alts.len() - 1])
            }
        };
        if let Err((arg, e)) = sink.successor(succ, bound, draw) {
            let column = succ.args[arg].column;
            return Err(failure(c, input, i, p, succ.line, column, e));
        }
        return Ok(true);
    }
    Ok(false)
}

#[cold]
fn failure(
    c: &Compiled<'_>,
    input: &Input<'_>,
    i: usize,
    p: &[f64],
    line: u32,
    column: u32,
    e: EvalError,
) -> RewriteError {
    let column = match e {
        EvalError::DivisionByZero { column } | EvalError::NonFiniteComparison { column }
            if column > 0 =>
        {
            column
        }
        _ => column,
    };
    RewriteError::Eval(Box::new(EvalFailure {
        iteration: input.iteration,
        position: i as u64,
        module: excerpt(&module_text(input.syms[i], p)),
        place: format!("{}:{line}:{column}", c.sys.source),
        what: e.to_string(),
    }))
}

/// The largest output of `input`: each module's largest successor.
fn bound(c: &Compiled<'_>, syms: &[u8], arities: &[u8]) -> (u64, u64) {
    let (mut m, mut v) = (0u64, 0u64);
    for (&s, &a) in syms.iter().zip(arities) {
        m += c.max_modules[s as usize];
        v += if c.has_rules(s) {
            c.max_values[s as usize].max(a as u64)
        } else {
            a as u64
        };
    }
    (m, v)
}

/// Checks a size against the growth limit.
fn check(
    iteration: u32,
    modules: u64,
    values: u64,
    opts: &RewriteOptions,
) -> Result<(), RewriteError> {
    if modules > opts.max_symbols {
        return Err(RewriteError::TooManySymbols {
            iteration,
            needed: modules,
            limit: opts.max_symbols,
        });
    }
    let bytes = Params::bytes_of(modules, values);
    let limit = opts.max_symbols.saturating_mul(BYTES_PER_SYMBOL);
    if bytes > limit {
        return Err(RewriteError::TooManyBytes {
            iteration,
            needed: bytes,
            limit,
        });
    }
    Ok(())
}

/// Chunk boundaries (module index, value offset) of `n` modules for `parts` workers.
fn chunks(arities: &[u8], parts: usize) -> Vec<(usize, usize)> {
    let n = arities.len();
    let size = n.div_ceil(parts).max(PARALLEL_MIN / 4);
    let starts: Vec<usize> = (0..n).step_by(size).collect();
    let sums: Vec<usize> = starts
        .par_iter()
        .map(|&s| {
            arities[s..(s + size).min(n)]
                .iter()
                .map(|&a| a as usize)
                .sum()
        })
        .collect();
    let mut out = Vec::with_capacity(starts.len() + 1);
    let mut v = 0usize;
    for (k, &s) in starts.iter().enumerate() {
        out.push((s, v));
        v += sums[k];
    }
    out.push((n, v));
    out
}

/// Derives a `turtle: abop` grammar's string.
pub(super) fn derive_parametric(
    g: &Grammar,
    sys: &Abop,
    opts: &RewriteOptions,
    progress: &mut dyn FnMut(u32, u64) -> bool,
) -> Result<Derivation, RewriteError> {
    let stochastic = matches!(opts.mode, Mode::Stochastic { .. });
    let c = Compiled::new(sys, stochastic);
    let mut syms = g.axiom.clone();
    let mut params = sys.axiom.clone();
    check(0, syms.len() as u64, params.values.len() as u64, opts)?;
    let mut lengths = vec![syms.len() as u64];
    for it in 0..opts.iterations {
        let key = iteration_key(&opts.mode, it);
        let input = Input {
            syms: &syms,
            arities: &params.arities,
            values: &params.values,
            nav: c
                .context
                .then(|| Nav::new(&syms, &params.arities, &params.values, &sys.ignore)),
            key,
            rand_key: splitmix(key ^ RAND_SALT),
            iteration: it + 1,
        };
        let n = syms.len();
        let threads = rayon::current_num_threads();
        let parts = if n >= PARALLEL_MIN && threads > 1 {
            chunks(&params.arities, 4 * threads)
        } else {
            vec![(0, 0), (n, params.values.len())]
        };
        let (bm, bv) = bound(&c, &syms, &params.arities);
        let (cap_m, cap_v) = if check(it + 1, bm, bv, opts).is_ok() {
            (bm, bv)
        } else {
            let counts: Vec<Count> = parts
                .par_windows(2)
                .map(|w| {
                    let mut k = Count::default();
                    run(&c, &input, w[0].0..w[1].0, w[0].1, &mut k).map(|_| k)
                })
                .collect::<Result<_, _>>()?;
            let m = counts.iter().map(|k| k.modules).sum();
            let v = counts.iter().map(|k| k.values).sum();
            check(it + 1, m, v, opts)?;
            (m, v)
        };
        let out = if parts.len() == 2 {
            let mut out = Out::with_capacity(cap_m as usize, cap_v as usize);
            run(&c, &input, 0..n, 0, &mut out)?;
            out
        } else {
            let pieces: Vec<Out> = parts
                .par_windows(2)
                .map(|w| {
                    let (a, b) = (w[0].0, w[1].0);
                    let (bm, bv) = bound(&c, &syms[a..b], &params.arities[a..b]);
                    let mut out = Out::with_capacity(bm as usize, bv as usize);
                    run(&c, &input, a..b, w[0].1, &mut out).map(|_| out)
                })
                .collect::<Result<_, _>>()?;
            join(pieces)
        };
        drop(input);
        syms = out.syms;
        params = Params {
            arities: out.arities,
            values: out.values,
        };
        lengths.push(syms.len() as u64);
        if !progress(it + 1, syms.len() as u64) {
            return Err(RewriteError::Cancelled);
        }
    }
    Ok(Derivation {
        symbols: syms,
        params: Some(params),
        lengths,
    })
}

/// Joins the chunks' outputs into one string.
fn join(pieces: Vec<Out>) -> Out {
    let m: usize = pieces.iter().map(|p| p.syms.len()).sum();
    let v: usize = pieces.iter().map(|p| p.values.len()).sum();
    let mut out = Out::with_capacity(m, v);
    for p in pieces {
        out.copy(&p.syms, &p.arities, &p.values);
    }
    out
}
