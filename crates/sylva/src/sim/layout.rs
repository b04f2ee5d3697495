//! The model's memory layout and stepping plan: the order of the nodes
//! (breadth-first within subtree chunks, parents first), their constants,
//! offsets and rest points in that order with the maps to and from node ids,
//! and which index ranges step first and which in parallel on all cores.

use super::kernel::{step_range, Dynamic, Fixed, StepConsts, NO_PARENT};
use crate::skeleton::Skeleton;
use glam::{DQuat, DVec3};
use rayon::prelude::*;

/// Below this many nodes a step runs on one thread.
pub(super) const PARALLEL_MIN_NODES: usize = 16_384;

/// How a step is split: the `top` nodes (indices `0..top`, the ancestors of
/// the chunks) run first, then the chunks (whole subtrees, contiguous index
/// ranges covering `top..n`) in parallel.
#[derive(Clone, Debug, Default)]
pub(super) struct Plan {
    /// Number of top nodes.
    top: u32,
    /// `(start, end)` index ranges, sorted.
    chunks: Vec<(u32, u32)>,
}

/// A skeleton's per-node data in the model's order, as [`super::Sim`] keeps it.
pub(super) struct Layout {
    /// Per-node constants.
    pub(super) fixed: Vec<Fixed>,
    /// Rest `p0` minus the parent's rest `p1` (zero when attached; a root:
    /// its rest `p0`).
    pub(super) offsets: Vec<DVec3>,
    /// Rest `p0`.
    pub(super) rest_p0: Vec<DVec3>,
    /// Rest `p1`.
    pub(super) rest_p1: Vec<DVec3>,
    /// Model index -> node id and node id -> model index (`None`: the identity).
    pub(super) to_node: Option<(Vec<u32>, Vec<u32>)>,
    /// How a step is split over threads (`None`: one range on one thread).
    pub(super) plan: Option<Plan>,
}

impl Layout {
    /// Lays out `skeleton`, whose links are sound and whose node count is
    /// below `NO_PARENT`; `parallel: false` never splits steps over threads.
    pub(super) fn new(skeleton: &Skeleton, parallel: bool) -> Layout {
        let n = skeleton.len();
        let (order, plan) = order_and_plan(skeleton, parallel);
        let identity = order.iter().enumerate().all(|(i, &o)| i as u32 == o);
        let mut index_of = vec![0u32; n];
        for (i, &o) in order.iter().enumerate() {
            index_of[o as usize] = i as u32;
        }
        // Masses, by node id, children after parents: a reverse pass.
        let mut mass = vec![0f64; n];
        for i in (0..n).rev() {
            let node = &skeleton.nodes[i];
            mass[i] += node.a1 as f64;
            if let Some(p) = node.parent {
                mass[p.index()] += mass[i];
            }
        }
        let mut fixed = Vec::with_capacity(n);
        let (mut rest_p0, mut rest_p1) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut offsets = Vec::with_capacity(n);
        for &o in &order {
            let node = &skeleton.nodes[o as usize];
            let (p0, p1) = (node.p0.as_dvec3(), node.p1.as_dvec3());
            let axis = p1 - p0;
            let len = axis.length();
            let m = mass[o as usize];
            let (parent, offset) = match node.parent {
                Some(p) => (index_of[p.index()], p0 - skeleton.node(p).p1.as_dvec3()),
                None => (NO_PARENT, p0),
            };
            fixed.push(Fixed {
                parent,
                detached: offset != DVec3::ZERO,
                axis0: if len > 0.0 { axis } else { DVec3::ZERO },
                len,
                inv_sqrt_mass: if m > 0.0 { 1.0 / m.sqrt() } else { 0.0 },
                mass: m,
                a0: node.a0 as f64,
            });
            offsets.push(offset);
            rest_p0.push(p0);
            rest_p1.push(p1);
        }
        Layout {
            fixed,
            offsets,
            rest_p0,
            rest_p1,
            to_node: (!identity).then_some((order, index_of)),
            plan,
        }
    }
}

/// The model's order of the nodes (model index -> node id) and, for a large
/// skeleton, its parallel plan. Nodes are laid out breadth-first (within
/// the top part, and within each chunk), so consecutive nodes rarely depend
/// on each other and a core overlaps their work; parents still come first.
fn order_and_plan(skeleton: &Skeleton, parallel: bool) -> (Vec<u32>, Option<Plan>) {
    let n = skeleton.len();
    let roots: Vec<u32> = skeleton.roots().map(|r| r.0).collect();
    let breadth_first = |from: &[u32], keep: &dyn Fn(u32) -> bool, out: &mut Vec<u32>| {
        let mut head = out.len();
        out.extend(from.iter().copied().filter(|&i| keep(i)));
        while head < out.len() {
            let i = out[head];
            head += 1;
            for c in &skeleton.nodes[i as usize].children {
                if keep(c.0) {
                    out.push(c.0);
                }
            }
        }
    };
    let mut order = Vec::with_capacity(n);
    if n < PARALLEL_MIN_NODES || !parallel {
        breadth_first(&roots, &|_| true, &mut order);
        return (order, None);
    }
    // Subtree sizes (children after parents: a reverse pass).
    let mut size = vec![1u32; n];
    for i in (0..n).rev() {
        if let Some(p) = skeleton.nodes[i].parent {
            size[p.index()] += size[i];
        }
    }
    let target = (n / 64).max(2048) as u32;
    let mut is_top = vec![false; n];
    let mut chunk_roots = Vec::new();
    let mut stack = roots.clone();
    while let Some(i) = stack.pop() {
        if size[i as usize] <= target {
            chunk_roots.push(i);
        } else {
            is_top[i as usize] = true;
            stack.extend(skeleton.nodes[i as usize].children.iter().map(|c| c.0));
        }
    }
    breadth_first(&roots, &|i| is_top[i as usize], &mut order);
    let top = order.len() as u32;
    let mut chunks = Vec::with_capacity(chunk_roots.len());
    for &r in &chunk_roots {
        let start = order.len() as u32;
        breadth_first(&[r], &|_| true, &mut order);
        chunks.push((start, order.len() as u32));
    }
    (order, Some(Plan { top, chunks }))
}

/// Steps every node of `state` once, parents first: in one range, or by
/// `plan` (the top nodes, then the chunks in parallel).
pub(super) fn step(
    plan: Option<&Plan>,
    fixed: &[Fixed],
    offsets: &[DVec3],
    k: &StepConsts,
    state: &mut [Dynamic],
) {
    match plan {
        None => step_range(fixed, offsets, k, 0, state, (DQuat::IDENTITY, DVec3::ZERO)),
        Some(plan) => {
            let top = plan.top as usize;
            step_range(
                fixed,
                offsets,
                k,
                0,
                &mut state[..top],
                (DQuat::IDENTITY, DVec3::ZERO),
            );
            // The chunk roots' parents are top nodes, already stepped:
            // read them, then split the state into the chunks' ranges.
            let mut tasks = Vec::with_capacity(plan.chunks.len());
            for &(start, _) in &plan.chunks {
                tasks.push((start as usize, parent_state(state, fixed, start as usize)));
            }
            let mut chunks = Vec::with_capacity(plan.chunks.len());
            let mut rest: &mut [Dynamic] = state;
            let mut consumed = 0usize;
            for &(start, end) in &plan.chunks {
                let (start, end) = (start as usize, end as usize);
                let (_, tail) = std::mem::take(&mut rest).split_at_mut(start - consumed);
                let (chunk, tail) = tail.split_at_mut(end - start);
                chunks.push(chunk);
                rest = tail;
                consumed = end;
            }
            tasks
                .into_par_iter()
                .zip(chunks)
                .for_each(|((start, parent), chunk)| {
                    step_range(fixed, offsets, k, start, chunk, parent)
                });
        }
    }
}

/// The new rotation and tip of node `i`'s parent (a root: identity, zero).
#[inline(always)]
fn parent_state(state: &[Dynamic], fixed: &[Fixed], i: usize) -> (DQuat, DVec3) {
    let p = fixed[i].parent;
    if p == NO_PARENT {
        (DQuat::IDENTITY, DVec3::ZERO)
    } else {
        let d = &state[p as usize];
        (d.world, d.p1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Sim, SimParams};

    #[test]
    fn parallel_steps_equal_sequential_ones() {
        use crate::lsystem::{derive, Mode, RewriteOptions};
        let g = crate::preset::get("small-tree").unwrap();
        let d = derive(&g, &RewriteOptions::new(12, Mode::Deterministic)).unwrap();
        let sk = crate::turtle::interpret(&d.symbols, &crate::turtle::TurtleParams::of(&g))
            .unwrap()
            .simplified(1e-4);
        assert!(sk.len() >= PARALLEL_MIN_NODES);
        let mut par = Sim::new(&sk, SimParams::default()).unwrap();
        let mut seq = Sim::with_layout(&sk, SimParams::default(), false).unwrap();
        assert!(par.plan.as_ref().is_some_and(|p| p.chunks.len() > 4));
        assert!(seq.plan.is_none());
        for _ in 0..30 {
            par.step();
            seq.step();
        }
        assert_eq!(par.pose(), seq.pose());
        assert_eq!(par.positions(), seq.positions());
    }
}
