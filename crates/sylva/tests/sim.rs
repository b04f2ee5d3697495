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
    let mut sim = Sim::new(&sk, SimParams::tp3()).unwrap();
    let (mut terminal, mut trunk) = (0f64, 0f64);
    let mut worst = sylva::sim::Measures::default();
    for step in 0..3000 {
        sim.step().unwrap();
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
    let mut p = SimParams::tp3();
    p.wind_scale = 0.0;
    let mut sim = Sim::new(&sk, p).unwrap();
    sim.steps(3000).unwrap();
    let mut before = sim.tips();
    let mut moved = 0f64;
    for _ in 0..10 {
        sim.step().unwrap();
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
    let mut sim = Sim::new(&sk, SimParams::tp3()).unwrap();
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
        sim.steps(1000).unwrap();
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
    sim.steps(10).unwrap();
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
    let mut sim = Sim::new(&sk, SimParams::tp3()).unwrap();
    sim.steps(250).unwrap();
    let pose = sim.pose();
    for (i, n) in sk.nodes.iter().enumerate() {
        let (p0, p1) = sim.node_points(NodeId(i as u32));
        let a = pose.affine(i);
        assert!((a.transform_point3(n.p0) - p0.as_vec3()).length() < 2e-6);
        assert!((a.transform_point3(n.p1) - p1.as_vec3()).length() < 2e-6);
    }
}

/// Random bracketed grammars in the turtle's alphabet (as in the pipeline tests).
fn grammar_text() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    let succ = prop::collection::vec(
        prop::sample::select(vec![
            "A", "B", "C", "+", "-", "/", "\\", "^", "_", "[A]", "[+B]", "[-C]", "[^A]",
        ]),
        0..8,
    )
    .prop_map(|v| v.concat());
    (succ.clone(), succ.clone(), succ, 0.0f64..3.2).prop_map(|(a, b, c, theta)| {
        format!("axiom: BA\ntheta: {theta}\nA -> {a}\nB (0.5) -> {b}\nB (0.5) -> B{c}\nC -> {c}\n")
    })
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(
        std::env::var("SYLVA_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(32)))]

    /// Any grammar, any wind and gravity: no NaN, lengths and joints kept
    /// (up to a divergence, which stops the run).
    #[test]
    fn any_tree_in_any_wind_keeps_lengths_and_joints(
        text in grammar_text(),
        seed in 0u64..1000,
        it in 0u32..5,
        wind_scale in -50.0f64..50.0,
        wind_direction in -7.0f64..7.0,
        gravity_scale in -10.0f64..10.0,
        stiffness in 0.0f64..5000.0,
        damping in 0.0f64..=1.0,
        simplify in proptest::bool::ANY,
    ) {
        let g = sylva::lsystem::parse(&text, "random").unwrap();
        let opts = RewriteOptions { iterations: it, mode: Mode::Stochastic { seed }, max_symbols: 20_000 };
        let Ok(d) = derive(&g, &opts) else { return Ok(()) };
        let mut sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
        if simplify {
            sk = sk.simplified(1e-4);
        }
        let mut params = SimParams::tp3();
        (params.wind_scale, params.wind_direction, params.gravity_scale) = (wind_scale, wind_direction, gravity_scale);
        (params.stiffness, params.damping) = (stiffness, damping);
        let mut sim = Sim::new(&sk, params).unwrap();
        // Issue 12: where the wind throws a nearly massless branch (a long
        // chain's far end) the run stops with the step and node named;
        // up to there every invariant holds.
        match sim.steps(300) {
            Ok(()) | Err(sylva::sim::SimError::Diverged { .. }) => {}
            Err(e) => proptest::prop_assert!(false, "{}", e),
        }
        let pos = sim.positions();
        for (i, &(p0, p1)) in pos.iter().enumerate() {
            proptest::prop_assert!(p0.is_finite() && p1.is_finite());
            let rest = (sk.nodes[i].p1.as_dvec3() - sk.nodes[i].p0.as_dvec3()).length();
            proptest::prop_assert!(((p1 - p0).length() - rest).abs() <= 1e-9 * rest.max(1.0));
            if let Some(p) = sk.nodes[i].parent {
                proptest::prop_assert!((p0 - pos[p.index()].1).length() < 1e-9);
            }
        }
        let m = sim.measure();
        proptest::prop_assert!(m.max_p0_gap < 1e-4, "{:?}", m);
        proptest::prop_assert!(sim.pose().rotations.iter().all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-5));
    }
}

/// How many random trees the physical model's million-step run takes (more
/// with `SYLVA_SOAK=1`).
fn physical_cases() -> u32 {
    if std::env::var("SYLVA_SOAK").is_ok_and(|v| v == "1") {
        64
    } else {
        4
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(physical_cases()))]

    /// Random grammars' small trees in the physical model, any wind speed
    /// and step up to 1/30 s: a million steps over the cases with every value
    /// finite, lengths kept and the energy bounded (the mechanical energy above
    /// the rest pose, `total`: elastic alone is negative while gravity's sag is
    /// held by the preloaded springs, which once made a first half's largest
    /// kinetic + elastic 0).
    #[test]
    fn random_trees_take_a_million_physical_steps(
        text in grammar_text(),
        seed in 0u64..1000,
        it in 1u32..4,
        wind_speed in 0.0f64..40.0,
        wind_direction in -7.0f64..7.0,
        dt in 0.001f64..(1.0 / 30.0),
        tree_size in 0.5f64..40.0,
    ) {
        let g = sylva::lsystem::parse(&text, "random").unwrap();
        let opts = RewriteOptions { iterations: it, mode: Mode::Stochastic { seed }, max_symbols: 400 };
        let Ok(d) = derive(&g, &opts) else { return Ok(()) };
        let sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap().simplified(1e-4);
        let mut params = SimParams::physical();
        (params.wind_speed, params.wind_direction, params.dt, params.tree_size) = (wind_speed, wind_direction, dt, tree_size);
        let mut sim = Sim::new(&sk, params).unwrap();
        let steps = 1_000_000 / 4;
        let mut most = [0f64; 2];
        for k in 0..steps / 1000 {
            sim.steps(1000).unwrap();
            let e = sim.energy().unwrap();
            proptest::prop_assert!(e.total().is_finite(), "{:?}", e);
            let half = (k >= steps / 2000) as usize;
            most[half] = most[half].max(e.total());
        }
        proptest::prop_assert!(most[1] <= 4.0 * most[0] + 1e-9, "energy grows: {:?}", most);
        for (i, &(p0, p1)) in sim.positions().iter().enumerate() {
            proptest::prop_assert!(p0.is_finite() && p1.is_finite());
            let rest = (sk.nodes[i].p1.as_dvec3() - sk.nodes[i].p0.as_dvec3()).length();
            proptest::prop_assert!(((p1 - p0).length() - rest).abs() <= 1e-6 * rest.max(1.0));
        }
    }
}

/// The case the property test above once rejected: a tree whose springs hold
/// its sag, in a 37 m/s wind, for 250,000 steps of 8 ms. Its mechanical
/// energy stays bounded (kinetic + elastic alone was negative all through the
/// first half, so the old bound compared against 0).
#[test]
fn a_sagging_tree_s_energy_stays_bounded_in_a_strong_wind() {
    let text = "axiom: BA\ntheta: 1.3906897125680204\nA -> -[^A][+B]\nB (0.5) -> [A]_/+\nB (0.5) -> B/\nC -> /\n";
    let g = sylva::lsystem::parse(text, "random").unwrap();
    let opts = RewriteOptions {
        iterations: 3,
        mode: Mode::Stochastic { seed: 753 },
        max_symbols: 400,
    };
    let d = derive(&g, &opts).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g))
        .unwrap()
        .simplified(1e-4);
    let mut params = SimParams::physical();
    (
        params.wind_speed,
        params.wind_direction,
        params.dt,
        params.tree_size,
    ) = (36.82, -2.349, 0.00814, 10.59);
    let mut sim = Sim::new(&sk, params).unwrap();
    let mut most = [0f64; 2];
    for k in 0..250 {
        sim.steps(1000).unwrap();
        let e = sim.energy().unwrap();
        assert!(e.total().is_finite(), "{e:?}");
        most[(k >= 125) as usize] = most[(k >= 125) as usize].max(e.total());
    }
    assert!(
        most[0] > 0.0 && most[1] <= 4.0 * most[0],
        "energy grows: {most:?}"
    );
}
