//! `sylva skeleton`: the turtle's skeleton, its numbers, and JSON for other tools.

use crate::output::{keep_stdout_for, write_one, Output};
use crate::source::{SimplifyArg, TreeArgs};
use anyhow::Result;
use std::path::PathBuf;
use sylva::Skeleton;

/// Arguments of `sylva skeleton`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub tree: TreeArgs,
    #[command(flatten)]
    pub simplify: SimplifyArg,
    /// Write the nodes (id, parent, p0, p1, a0, a1) to this JSON file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    let json_out = a.json.as_deref().map(Output::check).transpose()?;
    keep_stdout_for(json_out.iter())?;
    let grown = a.tree.grow(a.simplify)?;
    let sk = grown.skeleton();
    let s = sk.stats();
    println!(
        "grammar:      {} ({} iterations, {} symbols)",
        grown.name(),
        grown.iterations,
        grown.string.symbols
    );
    if grown.simplified.is_some() {
        println!(
            "nodes:        {} ({} before simplification)",
            s.nodes,
            grown.raw.len()
        );
    } else {
        println!("nodes:        {}", s.nodes);
    }
    println!("leaves:       {} (nodes without children)", s.leaves);
    println!("depth:        {}", s.depth);
    println!("total length: {:.4}", s.total_length);
    let [x0, y0, z0] = s.bbox_min;
    let [x1, y1, z1] = s.bbox_max;
    println!("bounding box: ({x0:.4}, {y0:.4}, {z0:.4}) to ({x1:.4}, {y1:.4}, {z1:.4})");
    if let Some(out) = &json_out {
        write_one(out, |w| Ok(serde_json::to_writer(w, &NodesJson(sk))?))?;
        println!("wrote {}", out.path().display());
    }
    Ok(())
}

/// The skeleton as `{"nodes": [{"id", "parent", "p0", "p1", "a0", "a1"}, ...]}`
/// (each node's `color` too, and `"polygons": [{"node", "color", "vertices"}]`,
/// when an ABOP grammar made them), serialized node by node as it is written (no document tree in memory:
/// a 20 M-node skeleton would otherwise need tens of GB).
struct NodesJson<'a>(&'a Skeleton);

#[derive(serde::Serialize)]
struct NodeJson {
    id: usize,
    parent: Option<u32>,
    p0: [f32; 3],
    p1: [f32; 3],
    a0: f32,
    a1: f32,
    #[serde(skip_serializing_if = "Option::is_none")]
    color: Option<u8>,
}

#[derive(serde::Serialize)]
struct PolygonJson {
    node: Option<u32>,
    color: u8,
    vertices: Vec<[f32; 3]>,
}

impl serde::Serialize for NodesJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let polygons = !self.0.polygons.is_empty();
        let mut m = s.serialize_map(Some(1 + polygons as usize))?;
        m.serialize_entry("nodes", &Nodes(self.0))?;
        if polygons {
            let list: Vec<PolygonJson> = self
                .0
                .polygons
                .iter()
                .map(|p| PolygonJson {
                    node: p.node.map(|n| n.0),
                    color: p.color,
                    vertices: p.vertices.iter().map(|v| v.to_array()).collect(),
                })
                .collect();
            m.serialize_entry("polygons", &list)?;
        }
        m.end()
    }
}

/// The node list of [`NodesJson`].
struct Nodes<'a>(&'a Skeleton);

impl serde::Serialize for Nodes<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.nodes.iter().enumerate().map(|(id, n)| NodeJson {
            id,
            parent: n.parent.map(|p| p.0),
            p0: n.p0.to_array(),
            p1: n.p1.to_array(),
            a0: n.a0,
            a1: n.a1,
            color: self.0.colors.get(id).copied(),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_stream_in_order_with_f32_values() {
        let mut sk = Skeleton::default();
        let root = sk.push(None, glam::Vec3::ZERO, glam::Vec3::Y, 0.2, 0.176);
        sk.push(
            Some(root),
            glam::Vec3::Y,
            glam::Vec3::new(0.5, 2.0, -1.0),
            0.176,
            0.1,
        );
        let text = serde_json::to_string(&NodesJson(&sk)).unwrap();
        assert_eq!(
            text,
            r#"{"nodes":[{"id":0,"parent":null,"p0":[0.0,0.0,0.0],"p1":[0.0,1.0,0.0],"a0":0.2,"a1":0.176},{"id":1,"parent":0,"p0":[0.0,1.0,0.0],"p1":[0.5,2.0,-1.0],"a0":0.176,"a1":0.1}]}"#
        );
    }
}
