//! The textbook dialect (`turtle: abop`) against results the book states,
//! the old dialect under both parsers, and every ABOP preset through the
//! whole pipeline.

use proptest::prelude::*;
use sylva::lsystem::{derive, parse, Mode, RewriteOptions, Text};
use sylva::{preset, MeshOptions, Tree};

/// The string after `n` iterations, as the book writes it.
fn string(text: &str, n: u32, mode: Mode) -> String {
    let g = parse(text, "t.lsys").unwrap();
    let d = derive(&g, &RewriteOptions::new(n, mode)).unwrap();
    let params = d.params.expect("a parametric string");
    Text {
        symbols: &d.symbols,
        params: &params,
    }
    .to_string()
}

/// ABOP section 1.10 (p. 43, fig. 1.32): the parametric example and its derivation.
#[test]
fn the_parametric_example_of_section_1_10() {
    let text = "turtle: abop
axiom: B(2)A(4,4)
A(x,y) : y <= 3 -> A(x*2, x+y)
A(x,y) : y > 3 -> B(x)A(x/y, 0)
B(x) : x < 1 -> C
B(x) : x >= 1 -> B(x-1)
";
    let want = [
        "B(2)A(4,4)",
        "B(1)B(4)A(1,0)",
        "B(0)B(3)A(2,1)",
        "CB(2)A(4,3)",
        "CB(1)A(8,7)",
    ];
    for (n, w) in want.iter().enumerate() {
        assert_eq!(string(text, n as u32, Mode::Deterministic), *w, "step {n}");
    }
    // The book prints the fifth step as C B(0) B(8) A(1.143, 0).
    let last = string(text, 5, Mode::Deterministic);
    assert!(last.starts_with("CB(0)B(8)A(1.142857"), "{last}");
    assert!(last.ends_with(",0)"), "{last}");
}

/// ABOP section 1.8 (p. 30): a signal propagated by a context-sensitive rule.
#[test]
fn the_signal_of_section_1_8() {
    let text = "turtle: abop\naxiom: baaaaaaaa\nb < a -> b\nb -> a\n";
    for n in 0..9u32 {
        let mut want = [b'a'; 9];
        want[n as usize] = b'b';
        assert_eq!(
            string(text, n, Mode::Deterministic).as_bytes(),
            &want[..],
            "step {n}"
        );
    }
}

/// ABOP p. 32: in a bracketed string, context skips branches and steps out
/// of them (section 1.8); `ignore:` skips symbols.
#[test]
fn bracketed_context_of_section_1_8() {
    let text = "turtle: abop
axiom: ABC[DE][SG[HI[JK]L]MNO]
BC < S > G[H]M -> X
ignore: +
";
    assert_eq!(
        string(text, 1, Mode::Deterministic),
        "ABC[DE][XG[HI[JK]L]MNO]"
    );
    // A right context ends at the `]` of its branch.
    let text = "turtle: abop\naxiom: A[B]C\nB > C -> X\nA > C -> Y\nignore: +\n";
    assert_eq!(string(text, 1, Mode::Deterministic), "Y[B]C");
    // Ignored symbols are skipped; others are not.
    let text = "turtle: abop\naxiom: A+-B-C\nA > B -> X\nB > C -> Y\nignore: + -\n";
    assert_eq!(string(text, 1, Mode::Deterministic), "X+-Y-C");
}

/// Honda's tree (fig. 2.6): module counts grow as the rules say, and the
/// widths and lengths follow the contraction ratios.
#[test]
fn honda_counts_and_values() {
    let g = preset::get("honda-2.6a").unwrap();
    let d = derive(&g, &RewriteOptions::new(3, Mode::Deterministic)).unwrap();
    // Each apex becomes 8 modules, two of them apices: 1, 8, 8 + 2*7, ...
    assert_eq!(d.lengths, vec![1, 8, 22, 50]);
    let t = Text {
        symbols: &d.symbols,
        params: d.params.as_ref().unwrap(),
    }
    .to_string();
    assert!(t.starts_with("!(10)F(1)[&(45)!("), "{t}");
    let values = &d.params.as_ref().unwrap().values;
    // !(10) F(1) &(45) !(10 wr) F(r2) -(45) !(10 wr^2) F(r2^2) ...
    let want = [10.0, 1.0, 45.0, 7.07, 0.6, 45.0, 7.07 * 0.707, 0.36];
    for (k, (v, w)) in values.iter().zip(want).enumerate() {
        assert!((v - w).abs() < 1e-12, "value {k}: {v} vs {w}");
    }
    let d = derive(&g, &RewriteOptions::new(16, Mode::Deterministic)).unwrap();
    assert_eq!(
        d.symbols.len(),
        458_746,
        "the issue's figure for 16 iterations"
    );
}

/// Stochastic groups: the alternatives' frequencies follow their
/// probabilities; conditions pick the group; rand() is seeded and its mean
/// in deterministic mode.
#[test]
fn stochastic_groups_conditions_and_rand() {
    let text = "turtle: abop
axiom: A(0)
A(t) : t < 1 ->(0.25) A(t)X
A(t) : t < 1 ->(0.75) A(t)Y
A(t) : t >= 1 -> A(t)Z
";
    // One draw per iteration on the A: count X against Y over many seeds.
    let mut x = 0;
    for seed in 0..2000 {
        let s = string(text, 1, Mode::Stochastic { seed });
        x += (s == "A(0)X") as u32;
        assert!(s == "A(0)X" || s == "A(0)Y", "{s}");
    }
    assert!((400..600).contains(&x), "{x} of 2000");
    // In deterministic mode stochastic rules are skipped: A stays.
    assert_eq!(string(text, 2, Mode::Deterministic), "A(0)");
    let text = "turtle: abop\naxiom: A\nA -> F(rand(1, 3))A\n";
    assert_eq!(string(text, 2, Mode::Deterministic), "F(2)F(2)A");
    let a = string(text, 20, Mode::Stochastic { seed: 4 });
    let b = string(text, 20, Mode::Stochastic { seed: 4 });
    let c = string(text, 20, Mode::Stochastic { seed: 5 });
    assert_eq!(a, b);
    assert_ne!(a, c);
    let many = format!(
        "turtle: abop\naxiom: {}\nA -> F(rand(1, 3))\n",
        "A".repeat(2000)
    );
    let g = parse(&many, "t").unwrap();
    let d = derive(&g, &RewriteOptions::new(1, Mode::Stochastic { seed: 4 }));
    let values = d.unwrap().params.unwrap().values;
    assert_eq!(values.len(), 2000);
    assert!(values.iter().all(|v| (1.0..3.0).contains(v)));
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    assert!((mean - 2.0).abs() < 0.1, "{mean}");
}

trait WithMax {
    fn with_max(self, n: u64) -> Self;
}
impl WithMax for RewriteOptions {
    fn with_max(mut self, n: u64) -> Self {
        self.max_symbols = n;
        self
    }
}

/// Rewrite-time failures name the iteration, the module and the place.
#[test]
fn rewrite_errors_name_iteration_module_and_place() {
    let text = "turtle: abop\naxiom: A(2)\nA(x) -> A(x - 1)B(1 / x)\n";
    let g = parse(text, "d.lsys").unwrap();
    let e = derive(&g, &RewriteOptions::new(5, Mode::Deterministic)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "d.lsys:3:21: division by zero at iteration 3, module A(0) (position 0)"
    );
    let text = "turtle: abop\naxiom: A(2)\nA(x) -> A(x * 1e300)\n";
    let e = derive(
        &parse(text, "d.lsys").unwrap(),
        &RewriteOptions::new(5, Mode::Deterministic),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("d.lsys:3:11: the value is not a finite number at iteration 2"),
        "{e}"
    );
    // The growth limit counts modules and bytes, before allocating.
    let text = "turtle: abop\naxiom: A(1,2,3,4,5,6,7,8)\nA(a,b,c,d,e,f,g,h) -> A(a,b,c,d,e,f,g,h)A(a,b,c,d,e,f,g,h)\n";
    let g = parse(text, "b.lsys").unwrap();
    let e = derive(
        &g,
        &RewriteOptions::new(20, Mode::Deterministic).with_max(1000),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("bytes, over the growth limit of 4000 bytes"),
        "{e}"
    );
    let text = "turtle: abop\naxiom: A\nA : * -> AA\n";
    let g = parse(text, "b.lsys").unwrap();
    let e = derive(
        &g,
        &RewriteOptions::new(20, Mode::Deterministic).with_max(1000),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("iteration 10 would produce 1024 symbols"),
        "{e}"
    );
}

/// Random grammars of the old dialect, written as the textbook dialect
/// (letters marked for drawing as `F` plus a symbol, angles as `theta`),
/// give the same skeleton: the two parsers and turtles agree where the
/// dialects coincide.
fn old_dialect() -> impl Strategy<Value = (String, u32)> {
    let succ = prop::collection::vec(
        prop::sample::select(vec![
            "A", "B", "+", "-", "^", "[A]", "[+B]", "[-A]", "[^B]", "AB",
        ]),
        0..6,
    )
    .prop_map(|v| v.concat());
    (succ.clone(), succ, 0u32..5).prop_map(|(a, b, n)| {
        (
            format!("axiom: A\ntheta: 0.4\nalpha: 0.3\ndecay: 0.9\nA -> {a}B\nB -> {b}\n"),
            n,
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("SYLVA_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(48)
    ))]
    #[test]
    fn old_grammars_read_the_same_in_both_dialects((text, n) in old_dialect()) {
        // The strings coincide: both parsers, both rewriters.
        let old = parse(&text, "old").unwrap();
        let new = parse(&format!("turtle: abop\n{text}"), "new").unwrap();
        let a = derive(&old, &RewriteOptions::new(n, Mode::Deterministic)).unwrap();
        let b = derive(&new, &RewriteOptions::new(n, Mode::Deterministic)).unwrap();
        prop_assert_eq!(&a.symbols, &b.symbols);
        prop_assert_eq!(&a.lengths, &b.lengths);
        prop_assert!(b.params.as_ref().unwrap().values.is_empty());
        // The skeletons coincide when every letter draws (`F`) and each
        // rotation is spelled in the ABOP turtle's axes: its H, L, U start
        // as the old turtle's local y, -x, z, so the old `+ -` (about x) are
        // `^ &`, and the old `^` (about z) is `+`, at theta = 0.4 rad.
        let mapped: String = a.symbols.iter().map(|&s| match s {
            b'A' | b'B' => "F",
            b'+' => "^(22.918311805232928)",
            b'-' => "&(22.918311805232928)",
            b'^' => "+(22.918311805232928)",
            b'[' => "[",
            b']' => "]",
            _ => "",
        }).collect();
        let abop = format!("turtle: abop\nlength: 0.3\nalpha: 0.3\ndecay: 0.9\naxiom: {}\n", if mapped.is_empty() { "X".to_string() } else { mapped });
        let sk_abop = Tree::parse(&abop, "mapped").unwrap().iterations(0).grow().unwrap().raw;
        let sk_old = Tree::parse(&text, "old").unwrap().iterations(n).grow().unwrap().raw;
        prop_assert_eq!(sk_old.len(), sk_abop.len());
        for (p, q) in sk_old.nodes.iter().zip(&sk_abop.nodes) {
            prop_assert!((p.p1 - q.p1).length() < 1e-4, "{:?} vs {:?}", p.p1, q.p1);
            prop_assert_eq!(p.parent, q.parent);
            prop_assert!((p.a0 - q.a0).abs() < 1e-6 && (p.a1 - q.a1).abs() < 1e-6);
        }
    }
}

/// Every ABOP preset grows, meshes with both models (polygons included),
/// simulates and writes a .glb.
#[test]
fn every_abop_preset_goes_through_the_pipeline() {
    let dir = std::env::temp_dir().join(format!("sylva-abop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in preset::names() {
        let g = preset::get(name).unwrap();
        if g.abop.is_none() {
            continue;
        }
        let tree = Tree::from_preset(name)
            .unwrap()
            .iterations(g.iterations)
            .simplify(1e-4)
            .grow()
            .unwrap();
        tree.skeleton().check_links().unwrap();
        assert!(tree.skeleton().len() > 10, "{name}");
        for model in [sylva::mesh::Model::Rough, sylva::mesh::Model::Hermite] {
            let opts = MeshOptions::new().with_model(model);
            let m = tree.mesh(&opts).unwrap();
            let c = tree.mesh_counts(&opts);
            assert_eq!(m.leaves.vertex_count() as u64, c.leaf_vertices, "{name}");
            assert_eq!(m.bark.vertex_count() as u64, c.bark_vertices, "{name}");
            let r = sylva::mesh::check::check(&m.leaves);
            assert_eq!(
                (r.non_finite, r.bad_indices, r.degenerate_faces),
                (0, 0, 0),
                "{name}"
            );
        }
        let m = tree.mesh(&MeshOptions::default()).unwrap();
        let path = dir.join(format!("{name}.glb"));
        m.write_glb(&path).unwrap();
        assert!(path.metadata().unwrap().len() > 1000);
        let mut sim = tree.simulate(&sylva::SimParams::default()).unwrap();
        sim.step().unwrap();
    }
    let plant = Tree::from_preset("plant-1.26").unwrap().grow().unwrap();
    assert!(
        plant.raw.polygons.len() > 100,
        "{}",
        plant.raw.polygons.len()
    );
    assert!(plant.raw.colors.iter().any(|&c| c > 0));
    std::fs::remove_dir_all(&dir).unwrap();
}
