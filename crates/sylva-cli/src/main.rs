//! `sylva`: the command line over the Sylva library. Thin: parses arguments,
//! calls the library's stages, reports.
//!
//! Exit status: 0 on success, 2 on a usage error (clap's), 1 on any other
//! error, except `sylva check`, which (as grep) exits 1 when a mesh has
//! defects and 2 on any error (a file it cannot read or parse).

mod args;
mod commands;
mod lod;
mod output;
mod progress;
mod source;
mod view;

use clap::{CommandFactory, Parser, Subcommand};
use std::process::ExitCode;

/// Procedural trees from L-systems.
#[derive(Parser)]
#[command(name = "sylva", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in presets.
    Presets(commands::presets::Args),
    /// Rewrite a grammar and print the string's length and symbol counts (or the string).
    Grammar(commands::grammar::Args),
    /// Build a tree's skeleton, print its numbers, optionally write it as JSON.
    Skeleton(commands::skeleton::Args),
    /// Grow a tree and write its meshes (bark, leaves) as .glb or .obj, with counts and timings.
    Generate(commands::generate::Args),
    /// Read a .glb or .obj back and report the mesh checks of each mesh.
    Check(commands::check::Args),
    /// Run the wind-and-gravity model headless and print per-second stability figures.
    Simulate(commands::simulate::Args),
    /// Draw a scene (a1..e1) or any tree into a PNG, or its animation in the wind into a GIF/APNG.
    Render(commands::render::Args),
    /// Open the interactive viewer: scenes, presets, a live grammar editor, the wind.
    View(commands::view::Args),
    /// Print the shell completion script of `sylva` for a shell.
    Completions(commands::completions::Args),
    /// Print the manual page of `sylva` (roff), or write one page per command into a folder.
    Man(commands::man::Args),
}

/// The whole command tree, for completions and manual pages.
pub fn cli() -> clap::Command {
    Cli::command()
}

/// The exit status of a command that failed with `e`: 1, but `check`
/// keeps 1 for meshes with defects and gives 2 for every other error.
fn failure_status(check: bool, e: &anyhow::Error) -> u8 {
    match check {
        true if e.is::<commands::check::Defects>() => 1,
        true => 2,
        false => 1,
    }
}

/// Whether `e` comes from writing to a pipe whose reader has gone.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Gives SIGPIPE its default action, so that a command whose output pipe
/// closes (`sylva grammar ... --print | head`) ends quietly, as Unix tools
/// do, instead of failing on its next write. Rust ignores SIGPIPE by default.
#[cfg(unix)]
fn default_sigpipe() {
    // SAFETY: called at the start of `main`, before any thread exists;
    // `signal` with `SIG_DFL` installs no handler and touches no memory of
    // this program.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// No SIGPIPE off Unix: a closed pipe is a write error, ended quietly in `main`.
#[cfg(not(unix))]
fn default_sigpipe() {}

fn main() -> ExitCode {
    // Named temporary files (where O_TMPFILE is missing) go on a signal too.
    sylva::output::remove_temporaries_on_signals();
    let cli = Cli::parse();
    // The viewer keeps SIGPIPE ignored: a closed display connection must be
    // an error it reports, not a silent death.
    if !matches!(cli.command, Command::View(_)) {
        default_sigpipe();
    }
    let check = matches!(cli.command, Command::Check(_));
    let result = match cli.command {
        Command::Presets(a) => commands::presets::run(a),
        Command::Grammar(a) => commands::grammar::run(a),
        Command::Skeleton(a) => commands::skeleton::run(a),
        Command::Generate(a) => commands::generate::run(a),
        Command::Check(a) => commands::check::run(a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::View(a) => commands::view::run(a),
        Command::Completions(a) => commands::completions::run(a),
        Command::Man(a) => commands::man::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(failure_status(check, &e))
        }
    }
}
