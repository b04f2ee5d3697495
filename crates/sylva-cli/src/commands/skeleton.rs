//! `sylva skeleton`: the turtle's skeleton, its numbers, and JSON for other tools.

use crate::output::write_atomic;
use crate::progress::Progress;
use crate::source::TreeArgs;
use anyhow::Result;
use std::path::PathBuf;
use sylva::Skeleton;

/// Arguments of `sylva skeleton`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub tree: TreeArgs,
    /// Merge straight runs; the optional value is the angle threshold in radians.
    #[arg(long, num_args = 0..=1, default_missing_value = "1e-4", value_name = "THRESHOLD")]
    pub simplify: Option<f32>,
    /// Write the nodes (id, parent, p0, p1, a0, a1) to this JSON file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    crate::source::check_simplify(a.simplify)?;
    let grown = a.tree.grow()?;
    let mut sk = grown.skeleton()?;
    let before = sk.len();
    if let Some(t) = a.simplify {
        let mut progress = Progress::new();
        progress.update(&format!("simplifying {before} nodes"));
        sk = sk.simplified(t);
    }
    let s = sk.stats();
    println!(
        "grammar:      {} ({} iterations, {} symbols)",
        grown.grammar.name,
        grown.iterations,
        grown.symbols.len()
    );
    if a.simplify.is_some() {
        println!("nodes:        {} ({before} before simplification)", s.nodes);
    } else {
        println!("nodes:        {}", s.nodes);
    }
    println!("leaves:       {} (nodes without children)", s.leaves);
    println!("depth:        {}", s.depth);
    println!("total length: {:.4}", s.total_length);
    let [x0, y0, z0] = s.bbox_min;
    let [x1, y1, z1] = s.bbox_max;
    println!("bounding box: ({x0:.4}, {y0:.4}, {z0:.4}) to ({x1:.4}, {y1:.4}, {z1:.4})");
    if let Some(path) = &a.json {
        write_atomic(path, |w| Ok(serde_json::to_writer(w, &to_json(&sk))?))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn to_json(sk: &Skeleton) -> serde_json::Value {
    let nodes: Vec<_> = sk
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| {
            serde_json::json!({
                "id": i,
                "parent": n.parent.map(|p| p.0),
                "p0": n.p0.to_array(),
                "p1": n.p1.to_array(),
                "a0": n.a0,
                "a1": n.a1,
            })
        })
        .collect();
    serde_json::json!({ "nodes": nodes })
}
