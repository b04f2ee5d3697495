//! The one pipeline: a [`Tree`] (a grammar and how to grow it) is grown into
//! a [`Grown`] tree (its string's statistics, its skeleton, simplified on
//! request), which is meshed, simulated and written. Every front end (the
//! CLI, the viewer, the scenes, the renderer's callers) grows trees here.
//!
//! ```
//! use sylva::{MeshOptions, Tree};
//! let tree = Tree::from_preset("small-tree")?.iterations(5).seed(3).stochastic(true).grow()?;
//! let mesh = tree.mesh(&MeshOptions::default())?;
//! assert_eq!(tree.skeleton().len(), 320);
//! assert!(mesh.bark.triangle_count() > 0 && mesh.leaves.triangle_count() > 0);
//! # Ok::<(), sylva::Error>(())
//! ```
//!
//! Progress and cancellation go through an optional [`Observer`]
//! ([`Tree::grow_with`]); every failure is one [`Error`] naming the stage,
//! with the stage's own error as its source.

mod error;
mod lods;
mod observer;
mod source;
mod texturing;

pub use error::Error;
pub use lods::Lods;
pub use observer::{Event, Observer, Silent};
pub use source::MAX_GRAMMAR_FILE;
pub use texturing::{BarkSource, LeafSource, TextureChoice, Texturing};

use crate::budget::{self, Budget, Bytes, Count, Need};
use crate::export::animated::{self, AnimationOptions, Clip};
use crate::export::{GlbOptions, MtlImages, TexturePngs};
use crate::lsystem::{self, Grammar, Mode, RewriteOptions};
use crate::mesh::{Counts, MeshOptions, TreeMesh};
use crate::output::{Output, OutputError, Outputs};
use crate::sim::{Sim, SimParams};
use crate::skeleton::Skeleton;
use crate::turtle::{self, TurtleParams};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The default simplification threshold, radians: runs straighter than this merge.
pub const DEFAULT_SIMPLIFY_THRESHOLD: f32 = 1e-4;

/// The largest growth limit accepted: 4 G symbols (a 4 GB string). A larger
/// limit would let the growth check pass strings no machine can hold,
/// turning its clear error into an allocation failure.
pub const MAX_MAX_SYMBOLS: u64 = 1 << 32;

/// How to grow a tree from its grammar.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct GrowOptions {
    /// Rewriting iterations; `None` takes the grammar's own.
    pub iterations: Option<u32>,
    /// Use the stochastic rules (seeded by `seed`).
    pub stochastic: bool,
    /// Seed of the stochastic choices.
    pub seed: u64,
    /// Simplify the skeleton with this angle threshold (radians), or not at all.
    pub simplify: Option<f32>,
    /// Growth limit: the most symbols one iteration may produce.
    pub max_symbols: u64,
    /// The most skeleton nodes.
    pub max_nodes: usize,
    /// The memory budget, bytes; `None` takes the machine's default
    /// ([`Budget::of_machine`]).
    pub max_memory: Option<u64>,
}

impl Default for GrowOptions {
    /// The grammar's iterations, deterministic, seed 0, not simplified, the default limits.
    fn default() -> Self {
        GrowOptions {
            iterations: None,
            stochastic: false,
            seed: 0,
            simplify: None,
            max_symbols: lsystem::DEFAULT_MAX_SYMBOLS,
            max_nodes: turtle::DEFAULT_MAX_NODES,
            max_memory: None,
        }
    }
}

impl GrowOptions {
    /// The defaults ([`GrowOptions::default`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// The rewriting mode these options ask for.
    pub fn mode(&self) -> Mode {
        if self.stochastic {
            Mode::Stochastic { seed: self.seed }
        } else {
            Mode::Deterministic
        }
    }

    /// Checks every option against its range; errors name the option.
    pub fn validate(&self) -> Result<(), Error> {
        let invalid = |option, value: String, reason: String| Error::InvalidOption {
            option,
            value,
            reason,
        };
        if let Some(n) = self.iterations {
            if n > lsystem::MAX_ITERATIONS {
                return Err(invalid(
                    "iterations",
                    n.to_string(),
                    format!("is over the limit of {}", lsystem::MAX_ITERATIONS),
                ));
            }
        }
        if let Some(t) = self.simplify {
            if !(t.is_finite() && t >= 0.0) {
                return Err(invalid(
                    "simplify",
                    t.to_string(),
                    "the threshold must be a finite angle >= 0 (radians)".into(),
                ));
            }
        }
        if self.max_memory == Some(0) {
            return Err(invalid(
                "max_memory",
                "0".into(),
                "the memory budget must be at least 1 byte".into(),
            ));
        }
        if self.max_symbols > MAX_MAX_SYMBOLS {
            return Err(invalid(
                "max_symbols",
                self.max_symbols.to_string(),
                format!("is over the limit of {MAX_MAX_SYMBOLS}"),
            ));
        }
        Ok(())
    }
}

/// A tree to grow: a grammar and the [`GrowOptions`] to grow it with.
///
/// Built from a preset, a file, text or a [`Grammar`], then adjusted with
/// the builder methods and grown with [`Tree::grow`].
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    grammar: Grammar,
    options: GrowOptions,
}

impl Tree {
    /// A built-in preset (see [`crate::preset::names`]).
    pub fn from_preset(name: &str) -> Result<Tree, Error> {
        let grammar = crate::preset::get(name).ok_or_else(|| Error::UnknownSource {
            name: name.to_string(),
        })?;
        Ok(Tree::new(grammar))
    }

    /// A grammar built in code, checked first ([`Grammar::validate`]).
    pub fn from_grammar(grammar: Grammar) -> Result<Tree, Error> {
        grammar.validate().map_err(|message| Error::Grammar {
            grammar: grammar.name.clone(),
            message,
        })?;
        Ok(Tree::new(grammar))
    }

    /// Grammar text in the `.lsys` format; `name` is used in errors (file:line:column).
    pub fn parse(text: &str, name: &str) -> Result<Tree, Error> {
        Ok(Tree::new(lsystem::parse(text, name)?))
    }

    /// A preset name or a grammar file: `.lsys` text, `.json` in the
    /// assignment's format, or `FILE.json:NAME` for one preset of a file
    /// that holds several. Files are read with a bound ([`MAX_GRAMMAR_FILE`]).
    pub fn load(spec: &str) -> Result<Tree, Error> {
        Ok(Tree::new(source::load(spec)?))
    }

    /// A grammar file (`.lsys`, or `.json` holding one preset).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Tree, Error> {
        Ok(Tree::new(source::read_file(path.as_ref(), None)?))
    }

    fn new(grammar: Grammar) -> Tree {
        Tree {
            grammar,
            options: GrowOptions::default(),
        }
    }

    /// Rewriting iterations (instead of the grammar's own).
    pub fn iterations(mut self, n: u32) -> Self {
        self.options.iterations = Some(n);
        self
    }
    /// Use the stochastic rules, or not.
    pub fn stochastic(mut self, on: bool) -> Self {
        self.options.stochastic = on;
        self
    }
    /// The seed of the stochastic choices.
    pub fn seed(mut self, seed: u64) -> Self {
        self.options.seed = seed;
        self
    }
    /// Deterministic, or stochastic with a seed, in one call (the inverse of
    /// [`GrowOptions::mode`]).
    pub fn with_mode(self, mode: Mode) -> Self {
        match mode {
            Mode::Deterministic => self.stochastic(false),
            Mode::Stochastic { seed } => self.stochastic(true).seed(seed),
        }
    }
    /// Simplify the skeleton with this angle threshold, radians
    /// ([`DEFAULT_SIMPLIFY_THRESHOLD`] is the usual one).
    pub fn simplify(mut self, threshold: f32) -> Self {
        self.options.simplify = Some(threshold);
        self
    }
    /// The growth limit: the most symbols one iteration may produce.
    pub fn max_symbols(mut self, n: u64) -> Self {
        self.options.max_symbols = n;
        self
    }
    /// The most skeleton nodes.
    pub fn max_nodes(mut self, n: usize) -> Self {
        self.options.max_nodes = n;
        self
    }
    /// The memory budget, bytes (instead of the machine's default).
    pub fn max_memory(mut self, bytes: u64) -> Self {
        self.options.max_memory = Some(bytes);
        self
    }
    /// All growing options at once.
    pub fn with_options(mut self, options: GrowOptions) -> Self {
        self.options = options;
        self
    }

    /// The grammar.
    pub fn grammar(&self) -> &Grammar {
        &self.grammar
    }
    /// The grammar, to edit (the viewer's sliders set its parameters).
    pub fn grammar_mut(&mut self) -> &mut Grammar {
        &mut self.grammar
    }
    /// The growing options.
    pub fn options(&self) -> &GrowOptions {
        &self.options
    }
    /// The iterations it will be rewritten: the option's, else the grammar's.
    pub fn iteration_count(&self) -> u32 {
        self.options.iterations.unwrap_or(self.grammar.iterations)
    }

    /// Rewrites the grammar into its string (no turtle).
    pub fn derive(&self) -> Result<Derived, Error> {
        self.derive_with(&mut Silent)
    }

    /// [`Tree::derive`], reporting each iteration to `observer`.
    pub fn derive_with(&self, observer: &mut dyn Observer) -> Result<Derived, Error> {
        self.options.validate()?;
        let iterations = self.iteration_count();
        let budget = Budget::resolve(self.options.max_memory);
        let (max_symbols, by_budget) = self.symbol_limit(budget);
        let opts = RewriteOptions {
            iterations,
            mode: self.options.mode(),
            max_symbols,
        };
        let start = Instant::now();
        let d = lsystem::derive_with(&self.grammar, &opts, &mut |iteration, symbols| {
            observer.event(&Event::Rewriting {
                iteration,
                iterations,
                symbols,
            })
        })
        .map_err(|source| match source {
            lsystem::RewriteError::Cancelled => Error::Cancelled,
            lsystem::RewriteError::TooManySymbols {
                iteration, needed, ..
            } if by_budget => self.rewrite_over_budget(budget, iteration, needed),
            // A parametric string's bytes, at most BYTES_PER_SYMBOL per symbol of the cap.
            lsystem::RewriteError::TooManyBytes {
                iteration, needed, ..
            } if by_budget => self.rewrite_over_budget(
                budget,
                iteration,
                needed.div_ceil(lsystem::BYTES_PER_SYMBOL),
            ),
            source => Error::Rewrite {
                grammar: self.grammar.label().to_string(),
                source,
            },
        })?;
        Ok(Derived {
            symbols: d.symbols,
            params: d.params,
            lengths: d.lengths,
            iterations,
            time: start.elapsed(),
        })
    }

    /// The growth limit rewriting runs under: the option's, or what the
    /// budget holds when that is less (then `true`).
    fn symbol_limit(&self, budget: Budget) -> (u64, bool) {
        let cap = budget.bytes() / self.rewrite_bytes().0;
        if cap < self.options.max_symbols {
            (cap, true)
        } else {
            (self.options.max_symbols, false)
        }
    }

    /// Bytes per symbol rewriting holds, and what they hold.
    fn rewrite_bytes(&self) -> (u64, &'static str) {
        if self.grammar.abop.is_some() {
            (
                budget::PARAMETRIC_BYTES_PER_SYMBOL,
                "modules and parameters, with the iteration before it",
            )
        } else if self.options.stochastic {
            (
                budget::STOCHASTIC_BYTES_PER_SYMBOL,
                "with the iteration before it",
            )
        } else {
            (budget::DETERMINISTIC_BYTES_PER_SYMBOL, "the final string")
        }
    }

    /// The budget's refusal of an iteration that would produce `needed` symbols.
    fn rewrite_over_budget(&self, budget: Budget, iteration: u32, needed: u64) -> Error {
        let (per_symbol, held) = self.rewrite_bytes();
        let need = Need {
            what: format!(
                "iteration {iteration}'s string of {} symbols ({held}, {per_symbol} byte(s) per symbol)",
                Count(needed)
            ),
            bytes: needed.saturating_mul(per_symbol),
        };
        self.over_budget("rewriting", budget, need)
    }

    /// [`Error::Budget`] for this tree's grammar.
    fn over_budget(&self, stage: &'static str, budget: Budget, need: Need) -> Error {
        over_budget(stage, &self.grammar.name, budget, need)
    }

    /// Refuses a turtle whose skeleton, with the string it reads, would not
    /// fit the budget: counts the nodes (letters) and pushes first.
    fn check_turtle_budget(&self, symbols: &[u8], held: u64, budget: Budget) -> Result<(), Error> {
        let (mut letters, mut pushes, mut points) = (0u64, 0u64, 0u64);
        for &b in symbols {
            letters += b.is_ascii_uppercase() as u64;
            pushes += (b == b'[') as u64;
            points += (b == b'.') as u64;
        }
        let pushes = pushes.min(turtle::MAX_DEPTH as u64);
        let bytes = held
            .saturating_add(letters.saturating_mul(budget::SKELETON_BYTES_PER_NODE))
            .saturating_add(pushes * budget::TURTLE_BYTES_PER_PUSH)
            .saturating_add(points * budget::POLYGON_BYTES_PER_POINT);
        let need = Need {
            what: format!(
                "the skeleton of {} nodes x {} bytes, with the string of {} symbols it is read from",
                Count(letters),
                budget::SKELETON_BYTES_PER_NODE,
                Count(symbols.len() as u64)
            ),
            bytes,
        };
        budget
            .check(need)
            .map_err(|e| self.over_budget("reading", budget, e.need))
    }

    /// Refuses a simplification that would not fit beside the skeleton it reads.
    fn check_simplify_budget(&self, nodes: usize, budget: Budget) -> Result<(), Error> {
        let n = nodes as u64;
        let need = Need {
            what: format!(
                "simplifying a skeleton of {} nodes ({} bytes per node, for the skeleton, its copy and the walk)",
                Count(n),
                budget::SKELETON_BYTES_PER_NODE + budget::SIMPLIFY_BYTES_PER_NODE
            ),
            bytes: n.saturating_mul(budget::SKELETON_BYTES_PER_NODE + budget::SIMPLIFY_BYTES_PER_NODE),
        };
        budget
            .check(need)
            .map_err(|e| self.over_budget("simplifying", budget, e.need))
    }

    /// Grows the tree: rewriting, the turtle, and simplification when asked.
    pub fn grow(&self) -> Result<Grown, Error> {
        self.grow_with(&mut Silent)
    }

    /// [`Tree::grow`], reporting each stage to `observer`, which may cancel.
    pub fn grow_with(&self, observer: &mut dyn Observer) -> Result<Grown, Error> {
        let derived = self.derive_with(observer)?;
        self.read(derived, observer)
    }

    /// The turtle and simplification over a derived string.
    fn read(&self, derived: Derived, observer: &mut dyn Observer) -> Result<Grown, Error> {
        let go = |observer: &mut dyn Observer, e: Event| match observer.event(&e) {
            true => Ok(()),
            false => Err(Error::Cancelled),
        };
        let symbols = derived.symbols.len() as u64;
        let budget = Budget::resolve(self.options.max_memory);
        let held = derived.symbols.capacity() as u64
            + derived.params.as_ref().map_or(0, |p| {
                lsystem::Params::bytes_of(p.arities.len() as u64, p.values.len() as u64)
            });
        self.check_turtle_budget(&derived.symbols, held, budget)?;
        go(observer, Event::Turtle { symbols })?;
        let t = Instant::now();
        let read = match &derived.params {
            None => {
                let params = TurtleParams {
                    max_nodes: self.options.max_nodes,
                    ..TurtleParams::of(&self.grammar)
                };
                turtle::interpret(&derived.symbols, &params)
            }
            Some(values) => {
                let params = turtle::abop::AbopParams {
                    max_nodes: self.options.max_nodes,
                    ..turtle::abop::AbopParams::of(&self.grammar)
                };
                turtle::abop::interpret(&derived.symbols, values, &params)
            }
        };
        let raw = read.map_err(|source| {
            // With no rule for `[` or `]`, only successors that close more
            // than they open (or the axiom, checked when parsed) unbalance the string.
            let unbalanced = self.grammar.unbalanced_successors();
            let origin = match source {
                turtle::TurtleError::UnmatchedPop { .. } if !unbalanced.is_empty() => format!(
                    " (the `]` comes from a successor that closes more than it opens: {})",
                    unbalanced.join("; ")
                ),
                _ => String::new(),
            };
            Error::Turtle {
                grammar: self.grammar.label().to_string(),
                origin,
                source,
            }
        })?;
        let turtle_time = t.elapsed();
        drop(derived.symbols);
        drop(derived.params);
        let mut times = StageTimes {
            rewrite: derived.time,
            turtle: turtle_time,
            simplify: None,
        };
        let simplified = match self.options.simplify {
            Some(threshold) => {
                self.check_simplify_budget(raw.len(), budget)?;
                go(observer, Event::Simplifying { nodes: raw.len() })?;
                let t = Instant::now();
                let s = raw.simplified(threshold);
                times.simplify = Some(t.elapsed());
                Some(s)
            }
            None => None,
        };
        Ok(Grown {
            grammar: self.grammar.clone(),
            iterations: derived.iterations,
            seed: self.options.seed,
            stochastic: self.options.stochastic,
            string: StringStats {
                symbols,
                lengths: derived.lengths,
            },
            raw,
            simplified,
            times,
            budget,
        })
    }
}

/// [`Error::Budget`]: `stage` of `grammar` would need more than `budget`.
fn over_budget(stage: &'static str, grammar: &str, budget: Budget, need: Need) -> Error {
    Error::Budget {
        stage,
        grammar: grammar.to_string(),
        source: budget::OverBudget { need, budget },
    }
}

/// A derived string: the grammar rewritten, before the turtle.
#[derive(Clone, Debug, PartialEq)]
pub struct Derived {
    /// The symbols (in `turtle: abop`, each module's symbol).
    pub symbols: Vec<u8>,
    /// The modules' parameters (`turtle: abop`); `None` for the assignment's dialect.
    pub params: Option<lsystem::Params>,
    /// `lengths[i]`: the length after `i` iterations (`lengths[0]`: the axiom).
    pub lengths: Vec<u64>,
    /// Iterations rewritten.
    pub iterations: u32,
    /// Time spent rewriting.
    pub time: Duration,
}

impl Derived {
    /// Writes the string as text: the symbols, or for `turtle: abop` the
    /// modules with their parameters (`F(1,0.5)`).
    pub fn write_text(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        match &self.params {
            None => w.write_all(&self.symbols),
            Some(params) => {
                let text = lsystem::Text {
                    symbols: &self.symbols,
                    params,
                };
                write!(w, "{text}")
            }
        }
    }

    /// How many times each symbol occurs.
    pub fn counts(&self) -> [u64; 256] {
        let mut counts = [0u64; 256];
        for &b in &self.symbols {
            counts[b as usize] += 1;
        }
        counts
    }
}

/// The numbers of a derived string that outlive it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct StringStats {
    /// Symbols in the final string.
    pub symbols: u64,
    /// The length after each iteration (`lengths[0]`: the axiom).
    pub lengths: Vec<u64>,
}

/// Time spent in each stage of growing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageTimes {
    /// Rewriting.
    pub rewrite: Duration,
    /// The turtle.
    pub turtle: Duration,
    /// Simplification, when it ran.
    pub simplify: Option<Duration>,
}

/// A grown tree: its grammar, its string's statistics, the turtle's
/// skeleton and the simplified one when simplification was asked for.
///
/// Two grown trees are equal when everything but their stage times is.
#[derive(Clone, Debug)]
pub struct Grown {
    grammar: Grammar,
    /// Iterations rewritten.
    pub iterations: u32,
    /// The seed it was grown with.
    pub seed: u64,
    /// Whether the stochastic rules were used.
    pub stochastic: bool,
    /// The derived string's numbers.
    pub string: StringStats,
    /// The skeleton as the turtle read it.
    pub raw: Skeleton,
    /// The simplified skeleton, when simplification was asked for.
    pub simplified: Option<Skeleton>,
    /// Time spent in each stage.
    pub times: StageTimes,
    /// The memory budget it was grown under, which its later stages keep to.
    budget: Budget,
}

impl PartialEq for Grown {
    fn eq(&self, o: &Self) -> bool {
        fn key(g: &Grown) -> impl PartialEq + '_ {
            (
                &g.grammar,
                g.iterations,
                g.seed,
                g.stochastic,
                &g.string,
                &g.raw,
                &g.simplified,
            )
        }
        key(self) == key(o)
    }
}

impl Grown {
    /// The grammar it grew from.
    pub fn grammar(&self) -> &Grammar {
        &self.grammar
    }
    /// The grammar's name (preset or file).
    pub fn name(&self) -> &str {
        &self.grammar.name
    }
    /// The skeleton the later stages use: the simplified one when there is one.
    pub fn skeleton(&self) -> &Skeleton {
        self.simplified.as_ref().unwrap_or(&self.raw)
    }
    /// The memory budget it was grown under (meshing and recording keep to it).
    pub fn budget(&self) -> Budget {
        self.budget
    }
    /// Bytes its skeletons hold (the turtle's and the simplified one).
    pub fn skeleton_bytes(&self) -> u64 {
        let nodes = self.raw.len() + self.simplified.as_ref().map_or(0, Skeleton::len);
        nodes as u64 * budget::SKELETON_BYTES_PER_NODE
    }
    /// Refuses meshes of `counts` that would not fit the budget beside the skeletons.
    pub fn check_mesh_budget(&self, counts: &Counts) -> Result<(), Error> {
        let what = format!(
            "the meshes of {} vertices x {} bytes and {} triangles x {} bytes",
            Count(counts.vertices()),
            crate::mesh::options::VERTEX_BYTES,
            Count(counts.triangles()),
            crate::mesh::options::TRIANGLE_BYTES,
        );
        self.check_beside_skeletons("meshing", what, counts.bytes())
    }

    /// Refuses an export of `tree` stored as `opts` say whose working
    /// memory (meshopt's encodings, [`crate::export::quantize::meshopt_bytes`])
    /// would not fit the budget beside the meshes and the skeletons.
    pub fn check_export_budget(&self, tree: &TreeMesh, opts: &GlbOptions) -> Result<(), Error> {
        if opts.compression != crate::export::Compression::Meshopt {
            return Ok(());
        }
        let vertices = (tree.bark.vertex_count() + tree.leaves.vertex_count()) as u64;
        let triangles = (tree.bark.triangle_count() + tree.leaves.triangle_count()) as u64;
        let meshes = vertices * crate::mesh::options::VERTEX_BYTES
            + triangles * crate::mesh::options::TRIANGLE_BYTES;
        let work = crate::export::quantize::meshopt_bytes(tree);
        let what = format!(
            "meshopt's encodings of {} vertices ({}) beside the meshes' {}",
            Count(vertices),
            Bytes(work),
            Bytes(meshes)
        );
        self.check_beside_skeletons("compressing", what, work.saturating_add(meshes))
    }

    /// Refuses `stage`'s `bytes` (for `what`) when they would not fit the
    /// budget beside the skeletons it holds already.
    fn check_beside_skeletons(
        &self,
        stage: &'static str,
        what: String,
        bytes: u64,
    ) -> Result<(), Error> {
        let held = self.skeleton_bytes();
        let need = Need {
            what: format!("{what}, with the skeletons' {}", Bytes(held)),
            bytes: bytes.saturating_add(held),
        };
        self.budget
            .check(need)
            .map_err(|e| over_budget(stage, &self.grammar.name, self.budget, e.need))
    }
    /// The grammar's segment length, which sizes the leaves and the root radius.
    pub fn alpha(&self) -> f32 {
        self.grammar.alpha as f32
    }

    /// Fails when the skeleton has no branch (nothing to mesh or move).
    pub fn require_branches(&self) -> Result<(), Error> {
        if self.skeleton().is_empty() {
            return Err(Error::NoBranch {
                grammar: self.grammar.name.clone(),
            });
        }
        Ok(())
    }

    /// The sizes the meshes of `opts` will have, without building them.
    pub fn mesh_counts(&self, opts: &MeshOptions) -> Counts {
        Counts::of(self.skeleton(), self.alpha(), opts)
    }

    /// Dresses the skeleton in bark and leaves.
    pub fn mesh(&self, opts: &MeshOptions) -> Result<TreeMesh, Error> {
        self.mesh_with(opts, &mut Silent)
    }

    /// [`Grown::mesh`], reporting to `observer`, which may cancel.
    pub fn mesh_with(
        &self,
        opts: &MeshOptions,
        observer: &mut dyn Observer,
    ) -> Result<TreeMesh, Error> {
        self.start_meshing(opts, 1, observer)?;
        crate::mesh::build(self.skeleton(), self.alpha(), opts).map_err(|e| self.mesh_error(e))
    }

    /// A mesh error of this tree's grammar.
    fn mesh_error(&self, source: crate::mesh::MeshError) -> Error {
        Error::Mesh {
            grammar: self.grammar.name.clone(),
            source,
        }
    }

    /// Checks `opts` and the skeleton, refuses `times` the meshes of `opts`
    /// when they would not fit the budget beside the skeletons, and tells
    /// `observer` (which may cancel) that meshing starts.
    fn start_meshing(
        &self,
        opts: &MeshOptions,
        times: u64,
        observer: &mut dyn Observer,
    ) -> Result<(), Error> {
        opts.validate().map_err(|e| self.mesh_error(e))?;
        self.require_branches()?;
        let c = self.mesh_counts(opts);
        let held = Counts {
            bark_vertices: c.bark_vertices.saturating_mul(times),
            bark_triangles: c.bark_triangles.saturating_mul(times),
            leaf_vertices: c.leaf_vertices.saturating_mul(times),
            leaf_triangles: c.leaf_triangles.saturating_mul(times),
            ..c
        };
        self.check_mesh_budget(&held)?;
        if !observer.event(&Event::Meshing {
            vertices: c.vertices(),
        }) {
            return Err(Error::Cancelled);
        }
        Ok(())
    }

    /// The wind-and-gravity simulation of the skeleton, at rest; refused
    /// beforehand when its state would not fit the budget.
    pub fn simulate(&self, params: &SimParams) -> Result<Sim, Error> {
        self.check_sim_budget(params)?;
        Sim::new(self.skeleton(), *params).map_err(|source| Error::Sim {
            grammar: self.grammar.name.clone(),
            source,
        })
    }

    /// Refuses a simulation whose state ([`Sim::memory_needed`]) would not
    /// fit the budget beside the skeletons.
    fn check_sim_budget(&self, params: &SimParams) -> Result<(), Error> {
        let nodes = self.skeleton().len();
        let state = Sim::memory_needed(nodes, params);
        let what = format!(
            "the simulation of {} nodes ({})",
            Count(nodes as u64),
            Bytes(state)
        );
        self.check_beside_skeletons("simulating", what, state)
    }

    /// Simulates `opts.seconds` of wind from rest and samples the clip of an
    /// animated glTF (one joint per node); returns the simulation as it ends.
    pub fn record(
        &self,
        params: &SimParams,
        opts: &AnimationOptions,
    ) -> Result<(Sim, Clip), Error> {
        let anim_error = |source| Error::Animation {
            grammar: self.grammar.name.clone(),
            source,
        };
        let frames = opts.frames(params.dt).map_err(anim_error)?;
        animated::check_limits(self.skeleton().len(), frames).map_err(anim_error)?;
        self.check_clip_budget(frames)?;
        let mut sim = self.simulate(params)?;
        let clip = animated::record(&mut sim, opts).map_err(anim_error)?;
        Ok((sim, clip))
    }

    /// Refuses a clip of `frames` frames that would not fit the budget
    /// beside the skeletons.
    fn check_clip_budget(&self, frames: usize) -> Result<(), Error> {
        let nodes = self.skeleton().len() as u64;
        let per_frame = nodes * animated::CLIP_BYTES_PER_NODE + animated::CLIP_BYTES_PER_FRAME;
        let what = format!("the clip of {frames} frames x {nodes} rotations");
        self.check_beside_skeletons("recording", what, (frames as u64).saturating_mul(per_frame))
    }

    /// Writes `mesh` (built from this tree) animated by `clip` as a skinned
    /// `.glb` at `path`, whole or not at all, with at most
    /// [`crate::export::DEFAULT_MAX_JOINTS`] bones (nodes merged beyond
    /// them); returns the skin's joints.
    pub fn write_animated_glb(
        &self,
        path: impl AsRef<Path>,
        mesh: &TreeMesh,
        clip: &Clip,
    ) -> Result<usize, Error> {
        self.write_animated_glb_with(path, mesh, clip, None)
    }

    /// [`Grown::write_animated_glb`] with the materials textured by `pngs`
    /// when given, the images embedded (as [`TreeMesh::write_glb_with`]);
    /// returns the skin's joints.
    pub fn write_animated_glb_with(
        &self,
        path: impl AsRef<Path>,
        mesh: &TreeMesh,
        clip: &Clip,
        pngs: Option<&TexturePngs>,
    ) -> Result<usize, Error> {
        write_one(path.as_ref(), |outputs, out| {
            self.write_animated_glb_to(outputs, out, mesh, clip, pngs, &GlbOptions::default())
        })
    }

    /// [`Grown::write_animated_glb`] as one of several outputs (moved into
    /// place by [`Outputs::commit`]), streaming from the meshes and the clip,
    /// its materials textured by `pngs` when given (as the static `.glb`),
    /// stored and rigged as `opts` say; returns the skin's joints.
    pub fn write_animated_glb_to(
        &self,
        outputs: &mut Outputs,
        out: &Output,
        mesh: &TreeMesh,
        clip: &Clip,
        pngs: Option<&TexturePngs>,
        opts: &GlbOptions,
    ) -> Result<usize, Error> {
        self.check_rig_budget(clip, opts)?;
        let glb = animated::encode_with(self.skeleton(), mesh, clip, pngs, opts);
        self.write_encoded(outputs, out, glb)
    }

    /// Writes an encoded animated file at `out`; returns its skin's joints.
    fn write_encoded(
        &self,
        outputs: &mut Outputs,
        out: &Output,
        glb: Result<animated::AnimatedGlb<'_>, animated::AnimatedError>,
    ) -> Result<usize, Error> {
        let glb = glb.map_err(|source| Error::Animation {
            grammar: self.grammar.name.clone(),
            source,
        })?;
        let joints = glb.joints();
        outputs
            .write(out, |w| Ok(glb.write_to(w)?))
            .map_err(write_error(out.path()))?;
        Ok(joints)
    }

    /// Refuses merging the skeleton's nodes into `opts.max_joints` bones
    /// over `clip` when it would not fit the budget beside the clip.
    fn check_rig_budget(&self, clip: &Clip, opts: &GlbOptions) -> Result<(), Error> {
        let nodes = self.skeleton().len();
        if opts.max_joints > 0 && nodes > opts.max_joints {
            let frames = clip.times.len();
            let bytes = crate::export::rig::rig_bytes(nodes, opts.max_joints, frames);
            let clip_bytes = (frames as u64).saturating_mul(
                nodes as u64 * animated::CLIP_BYTES_PER_NODE + animated::CLIP_BYTES_PER_FRAME,
            );
            let what = format!(
                "merging {} nodes into at most {} bones over {frames} frames ({}) beside the clip's {}",
                Count(nodes as u64),
                opts.max_joints,
                Bytes(bytes),
                Bytes(clip_bytes)
            );
            self.check_beside_skeletons("rigging", what, bytes.saturating_add(clip_bytes))?;
        }
        Ok(())
    }
}

/// An output path checked before any work, as a pipeline error.
pub fn check_output(path: &Path) -> Result<Output, Error> {
    Output::check(path).map_err(write_error(path))
}

/// [`Error::Write`] of `path`.
fn write_error(path: &Path) -> impl FnOnce(OutputError) -> Error {
    let path = path.to_path_buf();
    move |source| Error::Write { path, source }
}

/// Commits `outputs`; an error names `first`.
fn commit(outputs: Outputs, first: &Output) -> Result<(), Error> {
    outputs.commit().map_err(write_error(first.path()))
}

/// Writes the one output at `path` by `write`, whole or not at all: the
/// path checked before any work, the file moved into place at the end.
fn write_one<R>(
    path: &Path,
    write: impl FnOnce(&mut Outputs, &Output) -> Result<R, Error>,
) -> Result<R, Error> {
    let out = check_output(path)?;
    let mut outputs = Outputs::new();
    let r = write(&mut outputs, &out)?;
    commit(outputs, &out)?;
    Ok(r)
}

impl TreeMesh {
    /// Writes the meshes as glTF 2.0 binary at `path`, whole or not at all.
    pub fn write_glb(&self, path: impl AsRef<Path>) -> Result<(), Error> {
        self.write_glb_with(path, None)
    }

    /// [`TreeMesh::write_glb`] with the materials textured by `pngs` when
    /// given ([`Grown::textures`]), the images embedded.
    pub fn write_glb_with(
        &self,
        path: impl AsRef<Path>,
        pngs: Option<&TexturePngs>,
    ) -> Result<(), Error> {
        write_one(path.as_ref(), |outputs, out| {
            self.write_glb_to(outputs, out, pngs, &GlbOptions::default())
        })
    }

    /// [`TreeMesh::write_glb_with`] as one of several outputs (moved into
    /// place by [`Outputs::commit`]), streaming from the meshes' buffers,
    /// the vertex data stored as `opts` say.
    pub fn write_glb_to(
        &self,
        outputs: &mut Outputs,
        out: &Output,
        pngs: Option<&TexturePngs>,
        opts: &GlbOptions,
    ) -> Result<(), Error> {
        outputs
            .write(out, |w| {
                Ok(crate::export::write_glb_options(self, pngs, opts, w)?)
            })
            .map_err(write_error(out.path()))
    }

    /// The `.mtl` path that goes with an `.obj` path (same stem).
    pub fn mtl_path(obj: impl AsRef<Path>) -> PathBuf {
        obj.as_ref().with_extension("mtl")
    }

    /// Writes the bark alone as binary STL at `path`, positions times `scale`
    /// (model units to millimetres), whole or not at all.
    pub fn write_stl(&self, path: impl AsRef<Path>, scale: f32) -> Result<(), Error> {
        write_one(path.as_ref(), |outputs, out| {
            self.write_stl_to(outputs, out, scale)
        })
    }

    /// [`TreeMesh::write_stl`] as one of several outputs.
    pub fn write_stl_to(
        &self,
        outputs: &mut Outputs,
        out: &Output,
        scale: f32,
    ) -> Result<(), Error> {
        outputs
            .write(out, |w| Ok(crate::export::write_stl(w, &self.bark, scale)?))
            .map_err(write_error(out.path()))
    }

    /// The PNG files an `.obj` at `obj` writes beside its `.mtl` when it is
    /// textured (same stem): the bark's base colour and normal map, the leaf atlas.
    pub fn obj_texture_paths(obj: impl AsRef<Path>) -> ObjTexturePaths {
        let obj = obj.as_ref();
        let stem = obj
            .file_stem()
            .map_or("tree".into(), |s| s.to_string_lossy());
        let beside = |suffix: &str| obj.with_file_name(format!("{stem}_{suffix}.png"));
        ObjTexturePaths {
            bark: beside("bark"),
            bark_normal: beside("bark_normal"),
            leaves: beside("leaves"),
        }
    }

    /// Writes the meshes as Wavefront OBJ at `path` with its materials in a
    /// `.mtl` beside it ([`TreeMesh::mtl_path`]); both files or neither.
    pub fn write_obj(&self, path: impl AsRef<Path>) -> Result<(), Error> {
        self.write_obj_with(path, None)
    }

    /// [`TreeMesh::write_obj`] with the materials textured by `pngs` when
    /// given: their PNG files beside the `.mtl` ([`TreeMesh::obj_texture_paths`]);
    /// every file or none.
    pub fn write_obj_with(
        &self,
        path: impl AsRef<Path>,
        pngs: Option<&TexturePngs>,
    ) -> Result<(), Error> {
        let path = path.as_ref();
        let obj = check_output(path)?;
        let mtl = check_output(&TreeMesh::mtl_path(path))?;
        let mut outputs = Outputs::new();
        self.write_obj_to(&mut outputs, &obj, &mtl, pngs)?;
        commit(outputs, &obj)
    }

    /// [`TreeMesh::write_obj_with`] as some of several outputs: the OBJ at
    /// `obj` naming the materials file `mtl` (by its file name), that file,
    /// and the PNG files `pngs` give beside the OBJ.
    pub fn write_obj_to(
        &self,
        outputs: &mut Outputs,
        obj: &Output,
        mtl: &Output,
        pngs: Option<&TexturePngs>,
    ) -> Result<(), Error> {
        let name_of = |out: &Output| -> Result<String, Error> {
            Ok(out
                .path()
                .file_name()
                .ok_or_else(|| {
                    write_error(out.path())(OutputError::NotAFile {
                        path: out.path().to_path_buf(),
                    })
                })?
                .to_string_lossy()
                .into_owned())
        };
        let mtl_name = name_of(mtl)?;
        let paths = TreeMesh::obj_texture_paths(obj.path());
        let mut images = MtlImages::default();
        let mut files: Vec<(PathBuf, &[u8])> = Vec::new();
        if let Some(b) = pngs.and_then(|p| p.bark.as_ref()) {
            files.push((paths.bark.clone(), &b.base_color));
            let normal = b.normal.as_deref().map(|n| {
                files.push((paths.bark_normal.clone(), n));
                paths.bark_normal.as_path()
            });
            images.bark = Some((file_name(&paths.bark), normal.map(file_name)));
        }
        if let Some(l) = pngs.and_then(|p| p.leaves.as_ref()) {
            files.push((paths.leaves.clone(), l));
            images.leaves = Some(file_name(&paths.leaves));
        }
        for (path, bytes) in files {
            let out = check_output(&path)?;
            outputs
                .write(&out, |w| Ok(w.write_all(bytes)?))
                .map_err(write_error(&path))?;
        }
        outputs
            .write(mtl, |w| Ok(crate::export::write_mtl_with(w, &images)?))
            .map_err(write_error(mtl.path()))?;
        outputs
            .write(obj, |w| Ok(crate::export::write_obj(self, &mtl_name, w)?))
            .map_err(write_error(obj.path()))
    }
}

/// The name of a path's last component, as an MTL names a file beside it.
fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned())
}

/// The PNG files beside a textured `.obj` ([`TreeMesh::obj_texture_paths`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjTexturePaths {
    /// The bark's base colour, `STEM_bark.png`.
    pub bark: PathBuf,
    /// The bark's normal map, `STEM_bark_normal.png`.
    pub bark_normal: PathBuf,
    /// The leaf atlas, `STEM_leaves.png`.
    pub leaves: PathBuf,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builder_grows_what_the_stages_grow() {
        let g = crate::preset::get("small-tree").unwrap();
        let d = lsystem::derive(&g, &RewriteOptions::new(6, Mode::Stochastic { seed: 9 })).unwrap();
        let sk = turtle::interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
        let t = Tree::from_preset("small-tree")
            .unwrap()
            .iterations(6)
            .stochastic(true)
            .seed(9)
            .simplify(DEFAULT_SIMPLIFY_THRESHOLD)
            .grow()
            .unwrap();
        assert_eq!(t.raw, sk);
        assert_eq!(*t.skeleton(), sk.simplified(DEFAULT_SIMPLIFY_THRESHOLD));
        assert_eq!(t.string.symbols, d.symbols.len() as u64);
        assert_eq!(t.string.lengths, d.lengths);
        assert!(t.times.simplify.is_some());
    }

    #[test]
    fn observers_see_every_stage_and_can_cancel() {
        let tree = Tree::from_preset("small-tree")
            .unwrap()
            .iterations(4)
            .simplify(1e-4);
        let mut seen = Vec::new();
        tree.grow_with(&mut |e: &Event| {
            seen.push(e.to_string());
            true
        })
        .unwrap();
        assert_eq!(seen.len(), 4 + 2, "{seen:?}");
        assert!(seen[0].starts_with("rewriting: iteration 1/4"), "{seen:?}");
        assert!(seen[4].starts_with("turtle: reading"), "{seen:?}");
        assert!(seen[5].starts_with("simplifying"), "{seen:?}");
        let mut calls = 0;
        let e = tree
            .grow_with(&mut |_: &Event| {
                calls += 1;
                calls < 3
            })
            .unwrap_err();
        assert!(matches!(e, Error::Cancelled), "{e}");
        assert_eq!(calls, 3);
    }

    #[test]
    fn errors_name_the_stage_and_keep_the_cause() {
        use std::error::Error as _;
        let e = Tree::from_preset("small-tree")
            .unwrap()
            .iterations(30)
            .max_symbols(1000)
            .grow()
            .unwrap_err();
        assert_eq!(e.to_string(), "rewriting small-tree");
        let cause = e.source().unwrap().to_string();
        assert!(cause.contains("growth limit max_symbols = 1000"), "{cause}");
        let e = Tree::from_preset("no-such").unwrap_err().to_string();
        assert!(e.contains("neither a preset (small-tree"), "{e}");
        let e = Tree::from_preset("small-tree")
            .unwrap()
            .iterations(65)
            .grow()
            .unwrap_err()
            .to_string();
        assert_eq!(e, "iterations = 65: is over the limit of 64");
        let e = Tree::parse("axiom: +\n", "x.lsys")
            .unwrap()
            .max_nodes(10)
            .grow()
            .unwrap()
            .require_branches()
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.lsys: the tree has no branch"), "{e}");
    }

    #[test]
    fn turtle_errors_name_the_file_and_the_unbalanced_successor() {
        let text = "name: pretty\naxiom: A\nA -> B]\nB -> [B\n";
        let e = Tree::parse(text, "u.lsys")
            .unwrap()
            .iterations(1)
            .grow()
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "reading u.lsys with the turtle (the `]` comes from a successor that closes more than it opens: A -> B]; B -> [B)"
        );
    }

    #[test]
    fn writers_leave_both_obj_files_or_neither() {
        let d = std::env::temp_dir().join(format!("sylva-pipeline-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let t = Tree::from_preset("small-tree")
            .unwrap()
            .iterations(3)
            .grow()
            .unwrap();
        let m = t.mesh(&MeshOptions::default()).unwrap();
        m.write_obj(d.join("t.obj")).unwrap();
        m.write_glb(d.join("t.glb")).unwrap();
        for f in ["t.obj", "t.mtl", "t.glb"] {
            assert!(d.join(f).metadata().unwrap().len() > 0, "{f}");
        }
        let e = m
            .write_obj(d.join("missing/t.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("writing "), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
