//! The skeleton: an arena of branches made by [`crate::turtle`], and its
//! simplification. Meshes ([`crate::mesh`]) and the simulation ([`crate::sim`])
//! read it.

use glam::Vec3;

/// Index of a node in its [`Skeleton`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(transparent)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The index as `usize`, for arrays indexed by node.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One branch: a segment from `p0` to `p1`, radius `a0` at `p0` and `a1` at `p1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// The branch this one grows from (`None` for a root).
    pub parent: Option<NodeId>,
    /// Branches growing from `p1`, in creation order.
    pub children: Vec<NodeId>,
    /// Start point.
    pub p0: Vec3,
    /// End point.
    pub p1: Vec3,
    /// Radius at `p0`.
    pub a0: f32,
    /// Radius at `p1`.
    pub a1: f32,
}

impl Node {
    /// `p1 - p0`.
    #[inline]
    pub fn axis(&self) -> Vec3 {
        self.p1 - self.p0
    }
    /// Length of the branch.
    #[inline]
    pub fn length(&self) -> f32 {
        self.axis().length()
    }
    /// The radius a fraction `t` of the way from `p0` to `p1` (the linear
    /// taper from `a0` to `a1`).
    #[inline]
    pub fn radius_at(&self, t: f32) -> f32 {
        self.a0 + (self.a1 - self.a0) * t
    }
}

/// A flat leaf recorded by the ABOP turtle's `{ . }`: its vertices in order
/// (at least three, no repeats, none on the line through its neighbours),
/// the node it follows in the wind and its colour index.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// The node current when it was opened (`None` before the first segment: it follows node 0).
    pub node: Option<NodeId>,
    /// Colour index (`'` and `;`).
    pub color: u8,
    /// Its corners.
    pub vertices: Vec<Vec3>,
}

/// A forest of branches in an index arena. Parents always come before their
/// children (`parent.index() < child.index()`), so a forward pass visits
/// parents first.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skeleton {
    /// All nodes; a node's id is its index.
    pub nodes: Vec<Node>,
    /// Leaf polygons (ABOP turtle's `{ . }`); empty otherwise.
    pub polygons: Vec<Polygon>,
    /// Each node's colour index (ABOP turtle's `'` and `;`); empty when the
    /// string sets none.
    pub colors: Vec<u8>,
}

/// Summary numbers of a skeleton.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Number of nodes.
    pub nodes: usize,
    /// Nodes without children.
    pub leaves: usize,
    /// Nodes without a parent.
    pub roots: usize,
    /// Most nodes on a root-to-tip path.
    pub depth: usize,
    /// Sum of branch lengths.
    pub total_length: f64,
    /// Bounding box of all end points (min).
    pub bbox_min: [f32; 3],
    /// Bounding box of all end points (max).
    pub bbox_max: [f32; 3],
}

impl Skeleton {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    /// True when there is no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    /// The node `id`.
    pub fn node(&self, id: NodeId) -> &Node {
        &self.nodes[id.index()]
    }
    /// Ids of nodes without a parent.
    pub fn roots(&self) -> impl Iterator<Item = NodeId> + '_ {
        self.ids().filter(|&id| self.node(id).parent.is_none())
    }
    /// All ids, parents before children.
    pub fn ids(&self) -> impl Iterator<Item = NodeId> + '_ {
        (0..self.nodes.len() as u32).map(NodeId)
    }
    /// Appends a node (its parent must exist) and links it to its parent.
    pub fn push(&mut self, parent: Option<NodeId>, p0: Vec3, p1: Vec3, a0: f32, a1: f32) -> NodeId {
        let id = NodeId(self.nodes.len() as u32);
        if let Some(p) = parent {
            self.nodes[p.index()].children.push(id);
        }
        self.nodes.push(Node {
            parent,
            children: Vec::new(),
            p0,
            p1,
            a0,
            a1,
        });
        id
    }

    /// Counts, depth, length and bounding box.
    pub fn stats(&self) -> Stats {
        let mut depth = vec![0usize; self.len()];
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let mut total_length = 0.0f64;
        for (i, n) in self.nodes.iter().enumerate() {
            depth[i] = 1 + n.parent.map_or(0, |p| depth[p.index()]);
            lo = lo.min(n.p0).min(n.p1);
            hi = hi.max(n.p0).max(n.p1);
            total_length += n.length() as f64;
        }
        if self.is_empty() {
            (lo, hi) = (Vec3::ZERO, Vec3::ZERO);
        }
        Stats {
            nodes: self.len(),
            leaves: self.nodes.iter().filter(|n| n.children.is_empty()).count(),
            roots: self.nodes.iter().filter(|n| n.parent.is_none()).count(),
            depth: depth.into_iter().max().unwrap_or(0),
            total_length,
            bbox_min: lo.to_array(),
            bbox_max: hi.to_array(),
        }
    }

    /// Checks the arena's invariants: ids in range, parents before children,
    /// each child listed by its parent exactly once and vice versa.
    pub fn check_links(&self) -> Result<(), String> {
        let n = self.len();
        for (i, node) in self.nodes.iter().enumerate() {
            if let Some(p) = node.parent {
                if p.index() >= i {
                    return Err(format!("node {i}: parent {} does not come before it", p.0));
                }
                let listed = self.nodes[p.index()]
                    .children
                    .iter()
                    .filter(|c| c.index() == i)
                    .count();
                if listed != 1 {
                    return Err(format!(
                        "node {i}: listed {listed} times by its parent {}",
                        p.0
                    ));
                }
            }
            for c in &node.children {
                if c.index() >= n || self.nodes[c.index()].parent != Some(NodeId(i as u32)) {
                    return Err(format!(
                        "node {i}: child {} does not name it as parent",
                        c.0
                    ));
                }
            }
        }
        if !self.colors.is_empty() && self.colors.len() != n {
            return Err(format!("{} colours for {n} nodes", self.colors.len()));
        }
        for (k, p) in self.polygons.iter().enumerate() {
            if p.node.is_some_and(|id| id.index() >= n) || p.vertices.len() < 3 {
                return Err(format!(
                    "polygon {k}: no such node or fewer than 3 vertices"
                ));
            }
        }
        Ok(())
    }

    /// Merges straight runs: a node whose only child continues in the same
    /// direction (angle below `threshold` radians) absorbs that child, taking
    /// its `p1`, `a1` and children, repeatedly. Branch points and bends stay.
    /// Returns the new skeleton (ids renumbered, parents still first).
    /// Polygons follow the node their node merged into; a merged node keeps
    /// the colour of the first node of its run.
    pub fn simplified(&self, threshold: f32) -> Skeleton {
        let mut out = Skeleton {
            nodes: Vec::with_capacity(self.len()),
            ..Skeleton::default()
        };
        let remap = !self.polygons.is_empty();
        let mut new_id: Vec<u32> = if remap {
            vec![0; self.len()]
        } else {
            Vec::new()
        };
        // (old node, new parent); old roots first, in order.
        let mut stack: Vec<(NodeId, Option<NodeId>)> = Vec::new();
        for root in self.roots().collect::<Vec<_>>().into_iter().rev() {
            stack.push((root, None));
        }
        while let Some((start, new_parent)) = stack.pop() {
            let first = self.node(start);
            let mut end = first;
            let mut run = Vec::new();
            if remap {
                run.push(start);
            }
            while let [only] = end.children[..] {
                let child = self.node(only);
                if angle_between(end.p1 - first.p0, child.axis()) >= threshold {
                    break;
                }
                end = child;
                if remap {
                    run.push(only);
                }
            }
            let id = out.push(new_parent, first.p0, end.p1, first.a0, end.a1);
            if remap {
                for old in run {
                    new_id[old.index()] = id.0;
                }
            }
            if !self.colors.is_empty() {
                out.colors.push(self.colors[start.index()]);
            }
            for &c in end.children.iter().rev() {
                stack.push((c, Some(id)));
            }
        }
        // The stack order gives a depth-first numbering; children were pushed
        // reversed so each node's children keep their creation order.
        out.polygons = self
            .polygons
            .iter()
            .map(|p| Polygon {
                node: p.node.map(|n| NodeId(new_id[n.index()])),
                ..p.clone()
            })
            .collect();
        out
    }
}

/// Angle between two vectors, accurate near 0 (atan2 of |cross| and dot).
pub fn angle_between(a: Vec3, b: Vec3) -> f32 {
    let (a, b) = (a.as_dvec3(), b.as_dvec3());
    a.cross(b).length().atan2(a.dot(b)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_runs_merge_and_bends_stay() {
        let mut s = Skeleton::default();
        let y = Vec3::Y;
        let a = s.push(None, Vec3::ZERO, y, 1.0, 0.9);
        let b = s.push(Some(a), y, 2.0 * y, 0.9, 0.8);
        let c = s.push(Some(b), 2.0 * y, 2.0 * y + Vec3::X, 0.8, 0.7); // a bend
        let _d = s.push(
            Some(c),
            2.0 * y + Vec3::X,
            2.0 * y + 2.0 * Vec3::X,
            0.7,
            0.6,
        );
        let _e = s.push(Some(b), 2.0 * y, 3.0 * y, 0.8, 0.5); // b branches: c and e
        let t = s.simplified(1e-4);
        t.check_links().unwrap();
        assert_eq!(t.len(), 3);
        assert_eq!(t.nodes[0].p1, 2.0 * y);
        assert_eq!(t.nodes[0].a1, 0.8);
        assert_eq!(t.nodes[1].p1, 2.0 * y + 2.0 * Vec3::X);
        assert_eq!(t.nodes[1].a1, 0.6);
        assert_eq!(t.nodes[2].p1, 3.0 * y);
        assert!((t.stats().total_length - s.stats().total_length).abs() < 1e-6);
    }

    #[test]
    fn angle_is_accurate_when_small() {
        let a = Vec3::Y;
        let b = Vec3::new(1e-5, 1.0, 0.0);
        assert!((angle_between(a, b) - 1e-5).abs() < 1e-9);
        assert_eq!(angle_between(a, a), 0.0);
    }
}
