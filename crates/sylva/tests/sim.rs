//! The wind-and-gravity model on real trees: the issue's figures (sway, trunk,
//! rest sag), a million steps, and the invariants (lengths, joints, bounds).

use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::sim::{Sim, SimParams};
use sylva::turtle::{interpret, TurtleParams};
use sylva::{preset, NodeId, Skeleton};

fn small_tree(iterations: u32) -> Skeleton {
    let g = preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(iterations, Mode::Deterministic)).unwrap();
    interpret(&d.symbols, &TurtleParams::of(&g))
        .unwrap()
        .simplified(1e-4)
}

/// Largest local bend (degrees) among terminal branches, and the trunk's.
fn bends(sim: &Sim, sk: &Skeleton) -> (f64, f64) {
    let mut terminal = 0f64;
    let mut trunk = 0f64;
    let pose = sim.pose();
    for (i, node) in sk.nodes.iter().enumerate() {
        let (p0, p1) = sim.node_points(NodeId(i as u32));
        let rest_dir = node.axis().as_dvec3().normalize();
        let carried = match node.parent {
            Some(p) => pose.rotations[p.index()].as_dquat() * rest_dir,
            None => rest_dir,
        };
        let bend = (p1 - p0).angle_between(carried).to_degrees();
        if node.children.is_empty() {
            terminal = terminal.max(bend);
        }
        if node.parent.is_none() {
            trunk = trunk.max(bend);
        }
    }
    (terminal, trunk)
}

#[test]
fn figures_match_the_issues_quick_model() {
    let sk = small_tree(7);
    let mut sim = Sim::new(&sk, SimParams::default()).unwrap();
    let (mut terminal, mut trunk) = (0f64, 0f64);
    let mut worst = sylva::sim::Measures::default();
    for step in 0..3000 {
        sim.step();
        if step % 5 == 0 {
            let (a, b) = bends(&sim, &sk);
            terminal = terminal.max(a);
            trunk = trunk.max(b);
            let m = sim.measure();
            worst.max_length_error = worst.max_length_error.max(m.max_length_error);
            worst.max_p0_gap = worst.max_p0_gap.max(m.max_p0_gap);
            worst.max_bend_degrees = worst.max_bend_degrees.max(m.max_bend_degrees);
        }
    }
    // The quick model: terminal branches up to about 25 degrees, trunk under 1.
    assert!((15.0..35.0).contains(&terminal), "terminal {terminal}");
    assert!(trunk < 1.0 && trunk > 0.05, "trunk {trunk}");
    assert!(worst.max_length_error < 1e-12, "{worst:?}");
    assert!(worst.max_p0_gap < 1e-5, "{worst:?}");
    assert!(worst.max_bend_degrees < 35.0, "{worst:?}");
}

#[test]
fn without_wind_the_tree_comes_to_rest_at_a_bounded_sag() {
    let sk = small_tree(7);
    let p = SimParams {
        wind_scale: 0.0,
        ..SimParams::default()
    };
    let mut sim = Sim::new(&sk, p).unwrap();
    sim.steps(3000);
    let mut before = sim.tips();
    let mut moved = 0f64;
    for _ in 0..10 {
        sim.step();
        let now = sim.tips();
        for (a, b) in now.iter().zip(&before) {
            moved = moved.max((*a - *b).length());
        }
        before = now;
    }
    assert!(moved < 1e-7, "tips still move {moved} per step");
    let m = sim.measure();
    // The quick model: about 1.2 degrees of static sag at most.
    assert!(
        (0.8..1.6).contains(&m.max_bend_degrees),
        "sag {}",
        m.max_bend_degrees
    );
    // Restitution balances gravity: the stored velocity need not vanish.
    assert!(sim.velocity(NodeId(1)).is_finite());
}

#[test]
fn a_million_steps_keep_lengths_joints_and_bounds() {
    let sk = small_tree(2);
    let reach: f64 = sk.stats().total_length;
    let root = sk.nodes[0].p0.as_dvec3();
    let rest: Vec<f64> = sk
        .nodes
        .iter()
        .map(|n| (n.p1.as_dvec3() - n.p0.as_dvec3()).length())
        .collect();
    let mut sim = Sim::new(&sk, SimParams::default()).unwrap();
    let check = |sim: &Sim| {
        let pos = sim.positions();
        for (i, &(p0, p1)) in pos.iter().enumerate() {
            assert!(
                p0.is_finite() && p1.is_finite(),
                "node {i} at {}",
                sim.time()
            );
            let err = ((p1 - p0).length() - rest[i]).abs() / rest[i];
            assert!(err < 1e-4, "node {i} length error {err}");
            if let Some(p) = sk.nodes[i].parent {
                let gap = (p0 - pos[p.index()].1).length();
                assert!(gap < 1e-5, "node {i} gap {gap}");
            }
            assert!((p1 - root).length() <= reach * (1.0 + 1e-9));
        }
        let m = sim.measure();
        assert!(m.max_length_error < 1e-4 && m.max_p0_gap < 1e-5, "{m:?}");
    };
    let mut max_len_err = 0f64;
    for block in 0..1000 {
        sim.steps(1000);
        if block % 50 == 0 {
            check(&sim);
        }
        max_len_err = max_len_err.max(sim.measure().max_length_error);
    }
    check(&sim);
    assert_eq!(sim.step_count(), 1_000_000);
    assert!((sim.time() - 10_000.0).abs() < 1e-6);
    // In f64 the lengths stay far inside the bound.
    assert!(max_len_err < 1e-10, "{max_len_err}");
    // Still moving: the wind is on.
    let before = sim.tips();
    sim.steps(10);
    let moved = sim
        .tips()
        .iter()
        .zip(&before)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    assert!(moved > 1e-6);
}

#[test]
fn the_pose_moves_rest_points_to_the_current_ones() {
    let sk = small_tree(5);
    let mut sim = Sim::new(&sk, SimParams::default()).unwrap();
    sim.steps(250);
    let pose = sim.pose();
    for (i, n) in sk.nodes.iter().enumerate() {
        let (p0, p1) = sim.node_points(NodeId(i as u32));
        let a = pose.affine(i);
        assert!((a.transform_point3(n.p0) - p0.as_vec3()).length() < 2e-6);
        assert!((a.transform_point3(n.p1) - p1.as_vec3()).length() < 2e-6);
    }
}
