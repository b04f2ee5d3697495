//! `sylva man`: the manual pages (clap_mangen), `sylva.1` on standard output
//! or one page per command (`sylva.1`, `sylva-generate.1`, ...) in a folder.

use crate::output::write_atomic;
use anyhow::{bail, Result};
use clap_mangen::Man;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `sylva man`.
#[derive(clap::Args)]
#[command(after_help = "Read it with `sylva man | man -l -`.")]
pub struct Args {
    /// Write every page into this folder (which must exist) instead of printing sylva.1.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// The page of `cmd` (a built command tree or one of its subcommands) and its file name.
fn page(cmd: &clap::Command) -> Result<(String, Vec<u8>)> {
    let man = Man::new(cmd.clone());
    let mut roff = Vec::new();
    man.render(&mut roff)?;
    Ok((man.get_filename(), roff))
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    let mut cmd = crate::cli().disable_help_subcommand(true);
    // Built, the subcommands know their full names (`sylva-generate`).
    cmd.build();
    let Some(dir) = a.out else {
        let (_, roff) = page(&cmd)?;
        let mut out = std::io::stdout().lock();
        out.write_all(&roff)?;
        out.flush()?;
        return Ok(());
    };
    if !dir.is_dir() {
        bail!("--out {}: not a folder", dir.display());
    }
    // Every page is rendered before any is written.
    let pages = std::iter::once(&cmd)
        .chain(cmd.get_subcommands())
        .map(page)
        .collect::<Result<Vec<_>>>()?;
    for (name, roff) in &pages {
        let path = dir.join(name);
        write_atomic(&path, |w| Ok(w.write_all(roff)?))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
