//! The tree options shared by the tree commands: which grammar (a preset
//! name or a file) and how to grow it, turned into a [`sylva::Tree`] and
//! grown through the one pipeline with terminal progress.

use crate::progress::Progress;
use anyhow::Result;
use sylva::pipeline::{Derived, Event};
use sylva::{lsystem, GrowOptions, Grown, Tree};

/// Options that pick a grammar and how to grow it.
#[derive(clap::Args, Clone, Debug)]
pub struct TreeArgs {
    /// A preset name (see `sylva presets`) or a grammar file (.lsys, .json, FILE.json:NAME).
    pub source: String,
    #[command(flatten)]
    pub grow: GrowArgs,
}

/// How to grow a grammar (every tree command, `render` included).
#[derive(clap::Args, Clone, Debug)]
pub struct GrowArgs {
    /// Rewriting iterations (default: the grammar's own).
    #[arg(long, short = 'n')]
    pub iterations: Option<u32>,
    /// Use the stochastic rules.
    #[arg(long)]
    pub stochastic: bool,
    /// Seed of the stochastic choices (and of the leaves).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Growth limit: the most symbols one iteration may produce.
    #[arg(long, default_value_t = lsystem::DEFAULT_MAX_SYMBOLS)]
    pub max_symbols: u64,
    #[command(flatten)]
    pub memory: MemoryArg,
}

/// `--max-memory SIZE`: the memory budget every stage keeps to.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct MemoryArg {
    #[arg(long, value_name = "SIZE", value_parser = sylva::budget::parse_size, help = memory_help())]
    pub max_memory: Option<u64>,
}

impl MemoryArg {
    /// The budget in force: the flag's, else the machine's default.
    pub fn budget(&self) -> sylva::budget::Budget {
        sylva::budget::Budget::resolve(self.max_memory)
    }
}

/// The help of `--max-memory`, with this machine's default.
fn memory_help() -> String {
    let b = sylva::budget::Budget::of_machine();
    format!(
        "Memory budget (bytes, or with K, M, G, T): every stage refuses beforehand what would not fit. \
         Default: {}% of the machine's memory (or its cgroup's limit) or of what the address-space \
         limit (ulimit -v) leaves, whichever is less; here {}",
        sylva::budget::DEFAULT_SHARE_PERCENT,
        sylva::budget::Bytes(b.bytes())
    )
}

/// `--simplify [THRESHOLD]`: merge straight runs, the optional value the
/// angle threshold in radians.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct SimplifyArg {
    /// Merge straight runs; the optional value is the angle threshold in radians.
    #[arg(long, num_args = 0..=1, default_missing_value = "1e-4", value_name = "THRESHOLD")]
    pub simplify: Option<f32>,
}

impl GrowArgs {
    /// The pipeline's options, simplified by `simplify` when given.
    pub fn options(&self, simplify: SimplifyArg) -> GrowOptions {
        let mut o = GrowOptions::new();
        o.iterations = self.iterations;
        o.stochastic = self.stochastic;
        o.seed = self.seed;
        o.max_symbols = self.max_symbols;
        o.max_memory = self.memory.max_memory;
        o.simplify = simplify.simplify;
        o
    }
}

/// The message of a pipeline error in flag terms: option names as the
/// command line spells them (`--max-symbols`, not `max_symbols`).
pub fn flag_error(e: sylva::Error) -> anyhow::Error {
    match e {
        sylva::Error::InvalidOption {
            option,
            value,
            reason,
        } => anyhow::anyhow!("--{} {value}: {reason}", option.replace('_', "-")),
        sylva::Error::Mesh { grammar, source } => {
            mesh_flag_error(&source).context(format!("building the meshes of {grammar}"))
        }
        sylva::Error::Budget {
            stage,
            grammar,
            source,
        } => budget_flag_error(&source).context(format!("{stage} {grammar}")),
        e => e.into(),
    }
}

/// A refusal of the memory budget in flag terms (`--max-memory`).
pub fn budget_flag_error(e: &sylva::budget::OverBudget) -> anyhow::Error {
    anyhow::anyhow!(e.to_string().replace("max_memory", "--max-memory"))
}

/// A mesh error in flag terms (`--length-divisions = 0: ...`).
pub fn mesh_flag_error(e: &sylva::mesh::MeshError) -> anyhow::Error {
    use sylva::mesh::MeshError;
    let text = e.to_string();
    anyhow::anyhow!(match e {
        // The card length is the one card option with a flag of its own.
        MeshError::InvalidOption { option, .. } if *option == "cards.size" => {
            format!("--{}", text.replacen(option, "leaf-size", 1))
        }
        MeshError::InvalidOption { option, .. } => {
            format!("--{}", text.replacen(option, &option.replace('_', "-"), 1))
        }
        MeshError::TooLarge { .. } => text.replace("max_vertices", "--max-vertices"),
        _ => text,
    })
}

impl TreeArgs {
    /// The tree these options describe (the grammar loaded, not grown yet).
    pub fn tree(&self, simplify: SimplifyArg) -> Result<Tree> {
        let tree = Tree::load(&self.source)?.with_options(self.grow.options(simplify));
        tree.options().validate().map_err(flag_error)?;
        Ok(tree)
    }

    /// Loads and grows the tree, showing progress on a terminal.
    pub fn grow(&self, simplify: SimplifyArg) -> Result<Grown> {
        grow(&self.tree(simplify)?)
    }

    /// Loads and rewrites the grammar only (no turtle), with progress.
    pub fn derive(&self) -> Result<(Tree, Derived)> {
        let tree = self.tree(SimplifyArg::default())?;
        let mut progress = Progress::new();
        let d = tree
            .derive_with(&mut |e: &Event| {
                progress.update(&e.to_string());
                true
            })
            .map_err(flag_error)?;
        Ok((tree, d))
    }
}

/// Grows `tree` through the pipeline, showing its stages on a terminal.
pub fn grow(tree: &Tree) -> Result<Grown> {
    let mut progress = Progress::new();
    let grown = tree
        .grow_with(&mut |e: &Event| {
            progress.update(&e.to_string());
            true
        })
        .map_err(flag_error)?;
    Ok(grown)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_growth_limit_itself_is_bounded() {
        let args = |max_symbols| TreeArgs {
            source: "small-tree".into(),
            grow: GrowArgs {
                iterations: Some(64),
                stochastic: false,
                seed: 0,
                max_symbols,
                memory: MemoryArg::default(),
            },
        };
        // Without the bound, the rewriter sized a string of 10^19 bytes (a panic).
        let e = format!(
            "{:#}",
            args(u64::MAX).grow(SimplifyArg::default()).err().unwrap()
        );
        assert!(
            e.contains("--max-symbols 18446744073709551615: is over"),
            "{e}"
        );
        let e = format!(
            "{:#}",
            args(sylva::pipeline::MAX_MAX_SYMBOLS)
                .grow(SimplifyArg::default())
                .err()
                .unwrap()
        );
        assert!(e.contains("growth limit"), "{e}");
    }
}
