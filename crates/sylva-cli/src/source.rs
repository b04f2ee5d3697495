//! Where a grammar comes from: a built-in preset name or a file
//! (`.lsys` text, or `.json` in the assignment's format, `FILE.json:NAME` to
//! pick one preset of several), and the options shared by the tree commands.

use crate::progress::Progress;
use anyhow::{bail, Context, Result};
use std::path::Path;
use std::time::{Duration, Instant};
use sylva::lsystem::{self, Grammar, Mode, RewriteOptions};
use sylva::{turtle, Skeleton};

/// Loads a grammar from a preset name or a file path.
pub fn load(spec: &str) -> Result<Grammar> {
    if let Some(g) = sylva::preset::get(spec) {
        return Ok(g);
    }
    let (path, name) = match spec.rsplit_once(':') {
        Some((p, n)) if !Path::new(spec).exists() && p.ends_with(".json") => (p, Some(n)),
        _ => (spec, None),
    };
    let p = Path::new(path);
    if !p.exists() {
        let names: Vec<_> = sylva::preset::names().collect();
        bail!(
            "`{spec}` is neither a preset ({}) nor a file",
            names.join(", ")
        );
    }
    const MAX_FILE: u64 = 64 << 20;
    let bytes = read_limited(p, MAX_FILE, "grammar file")?;
    let text = String::from_utf8(bytes).with_context(|| format!("{path} is not UTF-8 text"))?;
    let g = if path.ends_with(".json") {
        lsystem::json::parse_json(&text, path, name)?
    } else {
        lsystem::parse(&text, path)?
    };
    Ok(g)
}

/// Reads a whole file of at most `limit` bytes; `what` names the limit in
/// the error. The bound holds for pipes and devices too (`/dev/stdin`,
/// `/dev/zero`), whose size is not known in advance.
pub fn read_limited(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>> {
    use std::io::Read;
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let size = file.metadata().map_or(0, |m| m.len());
    if size > limit {
        bail!(
            "{}: {size} bytes is over the {what} limit of {limit} bytes",
            path.display()
        );
    }
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("cannot read {}", path.display()))?;
    if bytes.len() as u64 > limit {
        bail!(
            "{}: more than the {what} limit of {limit} bytes",
            path.display()
        );
    }
    Ok(bytes)
}

/// Checks a `--simplify` threshold: a finite angle >= 0, in radians.
pub fn check_simplify(threshold: Option<f32>) -> Result<()> {
    match threshold {
        Some(t) if !(t.is_finite() && t >= 0.0) => {
            bail!("--simplify {t}: the threshold must be a finite angle >= 0 (radians)")
        }
        _ => Ok(()),
    }
}

/// The largest `--max-symbols` accepted: 4 G symbols (a 4 GB string). A
/// larger limit would let the growth check pass strings no machine can hold,
/// turning its clear error into an allocation failure.
pub const MAX_MAX_SYMBOLS: u64 = 1 << 32;

/// Options that pick a grammar and how to grow it.
#[derive(clap::Args, Clone, Debug)]
pub struct TreeArgs {
    /// A preset name (see `sylva presets`) or a grammar file (.lsys, .json, FILE.json:NAME).
    pub source: String,
    /// Rewriting iterations (default: the grammar's own).
    #[arg(long, short = 'n')]
    pub iterations: Option<u32>,
    /// Use the stochastic rules.
    #[arg(long)]
    pub stochastic: bool,
    /// Seed of the stochastic choices.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Growth limit: the most symbols one iteration may produce.
    #[arg(long, default_value_t = lsystem::DEFAULT_MAX_SYMBOLS)]
    pub max_symbols: u64,
}

/// A derived string with its grammar and timing.
pub struct Grown {
    pub grammar: Grammar,
    pub symbols: Vec<u8>,
    pub iterations: u32,
    pub rewrite_time: Duration,
}

impl TreeArgs {
    /// Loads and rewrites the grammar, showing progress on a terminal.
    pub fn grow(&self) -> Result<Grown> {
        let grammar = load(&self.source)?;
        let iterations = self.iterations.unwrap_or(grammar.iterations);
        if iterations > lsystem::MAX_ITERATIONS {
            bail!(
                "--iterations {iterations} is over the limit of {}",
                lsystem::MAX_ITERATIONS
            );
        }
        if self.max_symbols > MAX_MAX_SYMBOLS {
            bail!(
                "--max-symbols {} is over the limit of {MAX_MAX_SYMBOLS}",
                self.max_symbols
            );
        }
        let mode = if self.stochastic {
            Mode::Stochastic { seed: self.seed }
        } else {
            Mode::Deterministic
        };
        let opts = RewriteOptions {
            iterations,
            mode,
            max_symbols: self.max_symbols,
        };
        let mut progress = Progress::new();
        let start = Instant::now();
        let d = lsystem::derive_with(&grammar, &opts, &mut |it, len| {
            progress.update(&format!(
                "rewriting: iteration {it}/{iterations}, {len} symbols"
            ));
            true
        })
        .with_context(|| format!("rewriting {}", grammar.name))?;
        progress.finish();
        Ok(Grown {
            grammar,
            symbols: d.symbols,
            iterations,
            rewrite_time: start.elapsed(),
        })
    }
}

impl Grown {
    /// Reads the string into a skeleton.
    pub fn skeleton(&self) -> Result<Skeleton> {
        let mut progress = Progress::new();
        progress.update(&format!("turtle: reading {} symbols", self.symbols.len()));
        let sk = turtle::interpret(&self.symbols, &turtle::TurtleParams::of(&self.grammar))
            .with_context(|| format!("reading {} with the turtle", self.grammar.name))?;
        Ok(sk)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_are_bounded_even_without_a_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.lsys");
        std::fs::write(&p, "axiom: A\n").unwrap();
        assert_eq!(read_limited(&p, 9, "test").unwrap(), b"axiom: A\n");
        let e = read_limited(&p, 8, "test").unwrap_err().to_string();
        assert!(e.contains("limit of 8 bytes"), "{e}");
        // A device that never ends: refused at the limit, not read forever.
        let e = read_limited(Path::new("/dev/zero"), 1 << 20, "test")
            .unwrap_err()
            .to_string();
        assert!(e.contains("more than the test limit"), "{e}");
        let e = load("/dev/zero").unwrap_err().to_string();
        assert!(e.contains("grammar file limit"), "{e}");
    }

    #[test]
    fn the_growth_limit_itself_is_bounded() {
        let args = |max_symbols| TreeArgs {
            source: "small-tree".into(),
            iterations: Some(64),
            stochastic: false,
            seed: 0,
            max_symbols,
        };
        // Without the bound, the rewriter sized a string of 10^19 bytes (a panic).
        let e = format!("{:#}", args(u64::MAX).grow().err().unwrap());
        assert!(
            e.contains("--max-symbols 18446744073709551615 is over"),
            "{e}"
        );
        let e = format!("{:#}", args(MAX_MAX_SYMBOLS).grow().err().unwrap());
        assert!(e.contains("growth limit"), "{e}");
    }
}
