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
    let grown = a.tree.grow()?;
    let mut out = std::io::stdout().lock();
    if a.print {
        out.write_all(&grown.symbols)?;
        writeln!(out)?;
        return Ok(());
    }
    let secs = grown.rewrite_time.as_secs_f64();
    writeln!(out, "grammar:    {}", grown.grammar.name)?;
    writeln!(out, "iterations: {}", grown.iterations)?;
    writeln!(out, "length:     {} symbols", grown.symbols.len())?;
    writeln!(
        out,
        "rewrite:    {:.3} ms ({:.0} M symbols/s)",
        secs * 1e3,
        grown.symbols.len() as f64 / secs.max(1e-9) / 1e6
    )?;
    let mut counts = [0u64; 256];
    for &b in &grown.symbols {
        counts[b as usize] += 1;
    }
    write!(out, "symbols:   ")?;
    for (b, &c) in counts.iter().enumerate().filter(|(_, &c)| c > 0) {
        write!(out, " {}:{c}", b as u8 as char)?;
    }
    writeln!(out)?;
    Ok(())
}
