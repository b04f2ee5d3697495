//! `sylva presets`: the built-in grammars.

use anyhow::Result;
use clap::builder::{PossibleValue, PossibleValuesParser};

/// Arguments of `sylva presets`.
#[derive(clap::Args)]
pub struct Args {
    /// Print one preset's grammar text instead of the list.
    #[arg(long, value_name = "PRESET", value_parser = preset_names())]
    pub show: Option<String>,
}

/// The built-in presets as the values of `--show`, each with its description.
fn preset_names() -> PossibleValuesParser {
    PossibleValuesParser::new(sylva::preset::names().map(|name| {
        PossibleValue::new(name).help(sylva::preset::description(name).unwrap_or_default())
    }))
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    if let Some(name) = a.show {
        let text = sylva::preset::text(&name)
            .ok_or_else(|| anyhow::anyhow!("no preset `{name}` (see `sylva presets`)"))?;
        print!("{text}");
        return Ok(());
    }
    for name in sylva::preset::names() {
        let g = sylva::preset::get(name).expect("preset exists");
        let kind = if g.is_stochastic() {
            "stochastic"
        } else {
            "deterministic"
        };
        println!(
            "{name:<12} {kind:<13} {:>2} it.  {}",
            g.iterations,
            sylva::preset::description(name).unwrap_or("")
        );
    }
    Ok(())
}
