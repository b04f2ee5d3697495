//! The physical wind model against physics: a cantilever's static sag and
//! first natural frequency against beam theory (converging as segments are
//! added), SmallTree's sway at several sizes and wind speeds, coming to rest
//! without wind, stability at the largest step, and bounded energy on large
//! trees. Heavy runs (SmallTree at 12 and 14 iterations, the presets near
//! 100 k nodes, 10,000 steps) only with `SYLVA_SOAK=1`.

use glam::Vec3;
use std::f64::consts::PI;
use sylva::sim::{Sim, SimParams};
use sylva::{NodeId, Skeleton, Tree};

/// Young's modulus, density and gravity the defaults use (SI).
const E: f64 = 10e9;
const RHO: f64 = 700.0;
const G: f64 = 9.80665;
/// The cantilever: 2 m long, 2 cm in radius.
const LENGTH: f64 = 2.0;
const RADIUS: f64 = 0.02;

fn soak() -> bool {
    std::env::var("SYLVA_SOAK").is_ok_and(|v| v == "1")
}

/// A horizontal cantilever of `n` equal segments along +X, one model unit
/// long (so `tree_size` makes it `LENGTH` metres), of radius `RADIUS`.
fn cantilever(n: usize) -> Skeleton {
    let mut sk = Skeleton::default();
    let r = (RADIUS / LENGTH) as f32;
    let mut parent = None;
    for i in 0..n {
        let x0 = i as f32 / n as f32;
        let x1 = (i + 1) as f32 / n as f32;
        parent = Some(sk.push(
            parent,
            Vec3::new(x0, 0.0, 0.0),
            Vec3::new(x1, 0.0, 0.0),
            r,
            r,
        ));
    }
    sk
}

/// The cantilever's parameters: no wind, built straight (it sags under its
/// weight), joints damped by `zeta`.
fn beam_params(dt: f64, zeta: f64) -> SimParams {
    let mut p = SimParams::physical();
    p.wind_speed = 0.0;
    p.tree_size = LENGTH;
    p.dt = dt;
    p.physics.grown_under_gravity = false;
    p.physics.damping_ratio = zeta;
    p
}

/// The tip's height below the beam's line, metres.
fn tip_drop(sim: &Sim, n: usize) -> f64 {
    -sim.node_points(NodeId((n - 1) as u32)).1.y * LENGTH
}

fn second_moment() -> f64 {
    PI * RADIUS.powi(4) / 4.0
}

#[test]
fn a_cantilever_sags_as_beam_theory_says_and_converges() {
    let q = RHO * G * PI * RADIUS * RADIUS;
    let want = q * LENGTH.powi(4) / (8.0 * E * second_moment());
    let mut errors = Vec::new();
    for n in [2usize, 4, 8, 16] {
        // Heavily damped, run to rest.
        let mut sim = Sim::new(&cantilever(n), beam_params(1e-3, 1.0)).unwrap();
        sim.steps(3000).unwrap();
        let before = tip_drop(&sim, n);
        sim.steps(10).unwrap();
        let got = tip_drop(&sim, n);
        assert!((got - before).abs() < 1e-4 * want, "n {n}: still moving");
        errors.push(((got - want) / want).abs());
    }
    for w in errors.windows(2) {
        assert!(w[1] <= w[0] + 1e-3, "not converging: {errors:?}");
    }
    eprintln!("static tip sag {want:.5} m, relative errors at 2, 4, 8, 16 segments: {errors:.4?}");
    assert!(errors[3] < 0.1, "{errors:?} of {want} m");
}

#[test]
fn a_cantilever_swings_at_its_first_natural_frequency() {
    let a = PI * RADIUS * RADIUS;
    let want =
        1.875f64.powi(2) / (2.0 * PI) * (E * second_moment() / (RHO * a * LENGTH.powi(4))).sqrt();
    let dt = 1e-4;
    let mut errors = Vec::new();
    for n in [2usize, 4, 8, 16] {
        // Undamped, released straight: it swings about its static sag.
        let mut sim = Sim::new(&cantilever(n), beam_params(dt, 0.0)).unwrap();
        let steps = (2.0 / dt) as usize;
        let mut y = Vec::with_capacity(steps);
        for _ in 0..steps {
            sim.step().unwrap();
            y.push(tip_drop(&sim, n));
        }
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        // Upward crossings of the mean: whole periods between the first and last.
        let ups: Vec<usize> = (1..y.len())
            .filter(|&k| y[k - 1] < mean && y[k] >= mean)
            .collect();
        assert!(ups.len() > 4, "n {n}: {} crossings", ups.len());
        let period = (ups[ups.len() - 1] - ups[0]) as f64 * dt / (ups.len() - 1) as f64;
        errors.push(((1.0 / period - want) / want).abs());
    }
    for w in errors.windows(2) {
        assert!(w[1] <= w[0] + 1e-3, "not converging: {errors:?}");
    }
    eprintln!(
        "first frequency {want:.3} Hz, relative errors at 2, 4, 8, 16 segments: {errors:.4?}"
    );
    assert!(errors[3] < 0.1, "{errors:?} of {want} Hz");
}

/// SmallTree grown to `iterations`, simplified.
fn small_tree(iterations: u32) -> Skeleton {
    Tree::from_preset("small-tree")
        .unwrap()
        .iterations(iterations)
        .simplify(1e-4)
        .grow()
        .unwrap()
        .skeleton()
        .clone()
}

/// The largest sway of any branch and of the trunk (the roots) from rest
/// over `seconds` in a wind of `speed` m/s, degrees.
fn sways(sk: &Skeleton, speed: f64, seconds: f64) -> (f64, f64) {
    let mut p = SimParams::physical();
    p.wind_speed = speed;
    let mut sim = Sim::new(sk, p).unwrap();
    let (mut any, mut trunk) = (0f64, 0f64);
    let steps = (seconds / p.dt) as u64;
    for _ in 0..steps / 10 {
        sim.steps(10).unwrap();
        any = any.max(sim.measure().max_sway_degrees);
        for r in sk.roots() {
            let (p0, p1) = sim.node_points(r);
            let rest = sk.nodes[r.index()].axis().as_dvec3();
            trunk = trunk.max((p1 - p0).angle_between(rest).to_degrees());
        }
    }
    (any, trunk)
}

#[test]
fn small_tree_sways_less_than_45_degrees_and_its_trunk_less_than_5() {
    let sizes: &[u32] = if soak() { &[7, 10, 12, 14] } else { &[7, 10] };
    // Every size is measured before any is judged, so a failure shows them all.
    let got: Vec<(u32, f64, f64)> = sizes
        .iter()
        .map(|&it| {
            let sk = small_tree(it);
            let (any, trunk) = sways(&sk, 10.0, if soak() { 60.0 } else { 20.0 });
            eprintln!(
                "{it} iterations ({} nodes), 10 m/s: sway {any:.2} deg, trunk {trunk:.3} deg",
                sk.len()
            );
            (it, any, trunk)
        })
        .collect();
    for (it, any, trunk) in got {
        assert!(
            any < 45.0 && trunk < 5.0,
            "{it} iterations: {any} deg, trunk {trunk} deg"
        );
        assert!(any > 0.5, "{it} iterations: the wind moves it ({any} deg)");
    }
}

#[test]
fn sway_grows_with_wind_speed() {
    let sk = small_tree(7);
    let got: Vec<(f64, f64)> = [2.0, 5.0, 10.0, 20.0]
        .iter()
        .map(|&u| sways(&sk, u, 20.0))
        .collect();
    eprintln!("sway, trunk (deg) at 2, 5, 10, 20 m/s: {got:.3?}");
    for w in got.windows(2) {
        assert!(w[1].0 > w[0].0 && w[1].1 > w[0].1, "{got:?}");
    }
}

#[test]
fn without_wind_the_tree_comes_to_rest() {
    let sk = small_tree(7);
    let mut sim = Sim::new(&sk, SimParams::physical()).unwrap();
    sim.steps(500).unwrap();
    let moving = sim.energy().unwrap().kinetic;
    assert!(moving > 0.0);
    let mut calm = *sim.params();
    calm.wind_speed = 0.0;
    sim.set_params(calm).unwrap();
    sim.steps(3000).unwrap();
    let e = sim.energy().unwrap();
    assert!(e.kinetic < 1e-4 * moving, "{e:?} from {moving} J");
    let fastest = (0..sk.len() as u32)
        .map(|i| sim.velocity(NodeId(i)).length())
        .fold(0.0, f64::max);
    assert!(fastest < 1e-3, "a tip still moves at {fastest} units/s");
}

/// Steps `sim` `steps` times checking every value stays finite and the
/// energy bounded: the second half's largest mechanical energy above the
/// rest pose (kinetic + elastic + gravitational; the springs' preload holds
/// the grown shape against gravity, so elastic alone goes negative as a branch
/// sags) no more than four times the first half's (a runaway grows without
/// bound).
fn bounded(sim: &mut Sim, steps: u64) {
    let mut most = [0f64; 2];
    for k in 0..steps / 10 {
        sim.steps(10).unwrap();
        let e = sim.energy().unwrap();
        assert!(e.total().is_finite(), "{e:?}");
        let half = (k >= steps / 20) as usize;
        most[half] = most[half].max(e.total());
    }
    assert!(sim
        .positions()
        .iter()
        .all(|(a, b)| a.is_finite() && b.is_finite()));
    assert!(most[1] <= 4.0 * most[0] + 1e-9, "energy grows: {most:?}");
}

#[test]
fn the_largest_step_runs_every_size_without_tuning() {
    let sizes: &[u32] = if soak() { &[5, 8, 11, 14] } else { &[5, 8] };
    for &it in sizes {
        for speed in [10.0, 40.0] {
            let mut p = SimParams::physical();
            p.dt = 1.0 / 30.0;
            p.wind_speed = speed;
            let mut sim = Sim::new(&small_tree(it), p).unwrap();
            bounded(&mut sim, 600);
        }
    }
}

#[test]
fn large_trees_keep_finite_bounded_energy() {
    // SmallTree at 12 iterations simplified, and every preset grown to about
    // 100 k nodes; without the soak, a few hundred steps at smaller sizes.
    let (steps, target) = if soak() {
        (10_000, 100_000)
    } else {
        (200, 5_000)
    };
    let mut sim = Sim::new(
        &small_tree(if soak() { 12 } else { 9 }),
        SimParams::physical(),
    )
    .unwrap();
    bounded(&mut sim, steps);
    for name in sylva::preset::names() {
        let mut it = 1;
        let sk = loop {
            let grown = Tree::from_preset(name)
                .unwrap()
                .iterations(it)
                .simplify(1e-4)
                .grow()
                .unwrap();
            if grown.skeleton().len() >= target || it == 16 {
                break grown.skeleton().clone();
            }
            it += 1;
        };
        let mut sim = Sim::new(&sk, SimParams::physical()).unwrap();
        bounded(&mut sim, steps);
    }
}

/// A chain of `4^iterations` segments (`A -> AAAA`, issue 12's divergence).
fn chain(iterations: u32) -> Skeleton {
    Tree::parse("axiom: A\nA -> AAAA\n", "chain")
        .unwrap()
        .iterations(iterations)
        .grow()
        .unwrap()
        .skeleton()
        .clone()
}

#[test]
fn the_assignments_model_stops_on_a_long_chain_and_names_the_step_and_node() {
    // Radii decay 0.88 per segment, so the far end's mass (a1 plus what it
    // carries) is nearly zero and tp3's wind, divided by sqrt(mass), throws
    // it many lengths a step: stopped before the step, with its place.
    let sk = chain(5);
    let mut sim = Sim::new(&sk, SimParams::tp3()).unwrap();
    let e = sim.steps(1000).unwrap_err();
    let sylva::sim::SimError::Diverged { step, node, .. } = e.clone() else {
        panic!("{e}");
    };
    assert!(step >= 1 && (node as usize) < sk.len(), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains(&format!("step {step}")) && msg.contains(&format!("node {node}")),
        "{msg}"
    );
    assert_eq!(sim.step().unwrap_err(), e, "stays stopped");
    assert_eq!(sim.divergence(), Some(&e));
    sim.reset();
    assert!(sim.divergence().is_none());
    // The physical model carries the same chain (its wood is no thinner than
    // a shoot) without diverging.
    let mut sim = Sim::new(&sk, SimParams::physical()).unwrap();
    bounded(&mut sim, 1000);
}
