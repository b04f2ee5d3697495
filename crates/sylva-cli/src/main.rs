//! `sylva`: the command line over the Sylva library. Thin: parses arguments,
//! calls the library's stages, reports.

mod commands;
mod output;
mod progress;
mod source;
mod view;

use clap::{Parser, Subcommand};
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
    /// Draw a scene (a1..d2) or any tree into a PNG, or its animation in the wind into a GIF/APNG.
    Render(commands::render::Args),
    /// Open the interactive viewer: scenes, presets, a live grammar editor, the wind.
    View(commands::view::Args),
}

fn main() -> ExitCode {
    // Named temporary files (where O_TMPFILE is missing) go on a signal too.
    sylva::output::remove_temporaries_on_signals();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Presets(a) => commands::presets::run(a),
        Command::Grammar(a) => commands::grammar::run(a),
        Command::Skeleton(a) => commands::skeleton::run(a),
        Command::Generate(a) => commands::generate::run(a),
        Command::Check(a) => commands::check::run(a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::View(a) => commands::view::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
