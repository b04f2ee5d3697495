//! A grammar of your own, written as a string in the `.lsys` format, grown
//! deterministically and stochastically; a mistake in it is an error that
//! says where (file:line:column).
//!
//! `cargo run -p sylva-trees --example custom_grammar`

use sylva::Tree;

/// A ternary tree: each apex `a` (lower case: not drawn) grows a segment
/// `B` and three branches turned 120 degrees apart about the segment;
/// stochastically, an apex sometimes grows only two.
pub const TERNARY: &str = "\
name: ternary-example
axiom: a
theta: 30deg
alpha: 0.3
decay: 0.8
iterations: 5
a -> B[+a]////[+a]////[+a]
a (0.7) -> B[+a]////[+a]////[+a]
a (0.3) -> B[+a]//////[+a]
";

/// What the example found.
#[derive(Debug)]
pub struct Found {
    /// Branches of the deterministic tree.
    pub deterministic_nodes: usize,
    /// Branches of the stochastic tree grown with seed 3.
    pub stochastic_nodes: usize,
    /// The error of a grammar with a probability out of range.
    pub error: String,
}

/// Grows [`TERNARY`] both ways and parses a broken grammar.
pub fn custom_grammar() -> Result<Found, sylva::Error> {
    let tree = Tree::parse(TERNARY, "ternary.lsys")?;
    let deterministic = tree.clone().grow()?;
    let stochastic = tree.stochastic(true).seed(3).grow()?;
    let error = match Tree::parse("axiom: A\nA (1.5) -> B\n", "broken.lsys") {
        Ok(_) => String::new(),
        Err(e) => format!("{}", ErrorChain(&e)),
    };
    Ok(Found {
        deterministic_nodes: deterministic.skeleton().len(),
        stochastic_nodes: stochastic.skeleton().len(),
        error,
    })
}

/// An error with its causes, `outer: inner: ...`.
struct ErrorChain<'a>(&'a dyn std::error::Error);

impl std::fmt::Display for ErrorChain<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)?;
        let mut cause = self.0.source();
        while let Some(c) = cause {
            write!(f, ": {c}")?;
            cause = c.source();
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let g = custom_grammar()?;
    println!("deterministic: {} branches", g.deterministic_nodes);
    println!("stochastic (seed 3): {} branches", g.stochastic_nodes);
    println!("a broken grammar: {}", g.error);
    Ok(())
}
