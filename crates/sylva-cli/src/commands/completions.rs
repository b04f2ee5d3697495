//! `sylva completions SHELL`: the shell completion script (clap_complete).

use anyhow::Result;
use clap_complete::Shell;
use std::io::Write;

/// Arguments of `sylva completions`.
#[derive(clap::Args)]
#[command(after_help = "Install, for example: \
    `sylva completions bash > ~/.local/share/bash-completion/completions/sylva`, \
    `sylva completions zsh > ~/.zfunc/_sylva`, \
    `sylva completions fish > ~/.config/fish/completions/sylva.fish`.")]
pub struct Args {
    /// The shell to complete in.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Runs the command: the script on standard output.
pub fn run(a: Args) -> Result<()> {
    // Generated into memory first: clap_complete panics on a failed write,
    // and a closed pipe must end quietly.
    let mut script = Vec::new();
    clap_complete::generate(a.shell, &mut crate::cli(), "sylva", &mut script);
    let mut out = std::io::stdout().lock();
    out.write_all(&script)?;
    out.flush()?;
    Ok(())
}
