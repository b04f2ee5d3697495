//! Whole-pipeline checks of grammar -> string -> skeleton against the
//! assignment's figures, and invariants over random grammars.

use proptest::prelude::*;
use sylva::lsystem::{derive, parse, Mode, RewriteOptions};
use sylva::turtle::{interpret, TurtleParams};
use sylva::{preset, Skeleton};

/// A preset's string length and skeleton through the pipeline (either dialect).
fn skeleton(name: &str, iterations: u32, mode: Mode) -> (usize, Skeleton) {
    let t = sylva::Tree::from_preset(name)
        .unwrap()
        .iterations(iterations)
        .with_mode(mode)
        .grow()
        .unwrap();
    (t.string.symbols as usize, t.raw)
}

#[test]
fn small_tree_matches_the_assignment_figures() {
    let (len, sk) = skeleton("small-tree", 8, Mode::Deterministic);
    assert_eq!(len, 14_545);
    assert_eq!(sk.len(), 2_560);
    sk.check_links().unwrap();
    let s = sk.stats();
    assert_eq!(s.leaves, 1_280);
    assert!((s.total_length - 512.0).abs() < 1e-3, "{}", s.total_length);
    let want_min = [-2.7138, 0.0, -3.1014];
    let want_max = [2.9526, 5.6396, 3.4080];
    for k in 0..3 {
        assert!(
            (s.bbox_min[k] - want_min[k]).abs() < 1e-3,
            "min {:?}",
            s.bbox_min
        );
        assert!(
            (s.bbox_max[k] - want_max[k]).abs() < 1e-3,
            "max {:?}",
            s.bbox_max
        );
    }
    let simple = sk.simplified(1e-4);
    simple.check_links().unwrap();
    assert_eq!(simple.len(), 1_791);
    assert_eq!(simple.stats().leaves, 1_280);
    assert!((simple.stats().total_length - 512.0).abs() < 1e-3);
}

#[test]
fn every_preset_parses_and_grows_a_plant() {
    for name in preset::names() {
        let g = preset::get(name).unwrap();
        g.validate().unwrap();
        for mode in [Mode::Deterministic, Mode::Stochastic { seed: 5 }] {
            let (_, sk) = skeleton(name, g.iterations, mode);
            sk.check_links().unwrap();
            let s = sk.stats();
            assert!(
                s.nodes > 100 && s.nodes < 200_000,
                "{name}: {} nodes",
                s.nodes
            );
            assert_eq!(s.roots, 1, "{name}");
            // A plant: taller than deep, grows up from the ground.
            let height = s.bbox_max[1] - s.bbox_min[1];
            assert!(
                s.bbox_min[1] > -0.05 * height,
                "{name} grows below ground: {s:?}"
            );
            assert!(height > 1.0, "{name}: height {height}");
        }
    }
}

/// Random bracketed grammars in the turtle's alphabet.
fn grammar_text() -> impl Strategy<Value = String> {
    let succ = prop::collection::vec(
        prop::sample::select(vec![
            "A", "B", "C", "+", "-", "/", "\\", "^", "_", "[A]", "[+B]", "[-C]", "[^A]",
        ]),
        0..8,
    )
    .prop_map(|v| v.concat());
    (succ.clone(), succ.clone(), succ, 0.0f64..1.5).prop_map(|(a, b, c, theta)| {
        format!("axiom: BA\ntheta: {theta}\nA -> {a}\nB (0.5) -> {b}\nB (0.5) -> B{c}\nC -> {c}\n")
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("SYLVA_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(64)))]

    #[test]
    fn simplification_keeps_links_length_and_tips(text in grammar_text(), seed in 0u64..1000, it in 0u32..6) {
        let g = parse(&text, "random").unwrap();
        let opts = RewriteOptions { iterations: it, mode: Mode::Stochastic { seed }, max_symbols: 200_000 };
        let Ok(d) = derive(&g, &opts) else { return Ok(()) };
        let sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
        sk.check_links().unwrap();
        let simple = sk.simplified(1e-4);
        simple.check_links().unwrap();
        prop_assert!(simple.len() <= sk.len());
        let (a, b) = (sk.stats(), simple.stats());
        prop_assert_eq!(a.leaves, b.leaves);
        prop_assert_eq!(a.roots, b.roots);
        prop_assert!((a.total_length - b.total_length).abs() <= 1e-4 * a.total_length.max(1.0));
        // No node left that should have absorbed its only child.
        for n in &simple.nodes {
            if let [c] = n.children[..] {
                let child = simple.node(c);
                prop_assert!(sylva::skeleton::angle_between(n.axis(), child.axis()) >= 1e-4);
            }
        }
        // Every p0 still meets its parent's p1.
        for n in &simple.nodes {
            if let Some(p) = n.parent {
                prop_assert!((simple.node(p).p1 - n.p0).length() < 1e-5);
            }
        }
    }
}

/// Issue 12 item 4: a simulation whose state does not fit the memory budget
/// is refused before `Sim::new` allocates, naming the stage and the figure.
#[test]
fn a_simulation_over_the_budget_is_refused_before_it_allocates() {
    use std::error::Error as _;
    let text = "axiom: A\niterations: 14\nA -> AA\n";
    let params = sylva::SimParams::physical();
    let free = sylva::Tree::parse(text, "chain").unwrap().grow().unwrap();
    assert!(free.simulate(&params).is_ok());
    let nodes = free.skeleton().len();
    let need = sylva::sim::Sim::memory_needed(nodes, &params);
    // Room for the skeleton and all but one byte of the simulation.
    let budget = free.skeleton_bytes() + need - 1;
    let grown = sylva::Tree::parse(text, "chain")
        .unwrap()
        .max_memory(budget)
        .grow()
        .unwrap();
    let e = grown.simulate(&params).unwrap_err();
    assert!(matches!(e, sylva::Error::Budget { .. }), "{e:?}");
    assert!(e.to_string().starts_with("simulating"), "{e}");
    let why = e.source().unwrap().to_string();
    assert!(why.contains(&format!("{nodes} nodes")), "{why}");
}
