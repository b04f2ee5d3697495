//! `sylva grammar`: rewrite and count.

use crate::source::TreeArgs;
use anyhow::Result;
use std::io::Write;

/// Arguments of `sylva grammar`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub tree: TreeArgs,
    /// Print the derived string itself.
    #[arg(long)]
    pub print: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    let (tree, derived) = a.tree.derive()?;
    let mut out = std::io::stdout().lock();
    if a.print {
        derived.write_text(&mut out)?;
        writeln!(out)?;
        return Ok(());
    }
    let secs = derived.time.as_secs_f64();
    let len = derived.symbols.len();
    writeln!(out, "grammar:    {}", tree.grammar().name)?;
    writeln!(out, "iterations: {}", derived.iterations)?;
    writeln!(out, "length:     {len} symbols")?;
    writeln!(
        out,
        "rewrite:    {:.3} ms ({:.0} M symbols/s)",
        secs * 1e3,
        len as f64 / secs.max(1e-9) / 1e6
    )?;
    let counts = derived.counts();
    write!(out, "symbols:   ")?;
    for (b, &c) in counts.iter().enumerate().filter(|(_, &c)| c > 0) {
        write!(out, " {}:{c}", b as u8 as char)?;
    }
    writeln!(out)?;
    Ok(())
}
