//! The mesh models against their invariants: the counting formula, the mesh
//! checks on every preset and on random grammars, seeded leaves, skinning.

use proptest::prelude::*;
use sylva::lsystem::{derive, parse, Mode, RewriteOptions};
use sylva::mesh::{self, check::check, hermite, Counts, MeshOptions, Model};
use sylva::turtle::{interpret, TurtleParams};
use sylva::{preset, Skeleton};

/// A preset's skeleton through the pipeline (either dialect) and its alpha.
fn grow(name: &str, iterations: u32, mode: Mode) -> (Skeleton, f32) {
    let t = sylva::Tree::from_preset(name)
        .unwrap()
        .iterations(iterations)
        .with_mode(mode)
        .grow()
        .unwrap();
    (t.raw.clone(), t.alpha())
}

/// Every duplicate vertex is explained by the skeleton, not made by the
/// mesher: it and its twin belong to two different branches that end at the
/// same point (coinciding siblings, tips that meet), lie along the same line
/// (overlapping collinear branches, as in a 2D lattice or with theta = 0,
/// whose rings meet where both radii are clamped to the same f32 floor), or
/// are roots starting at the same point. Their rings coincide. (A ring's
/// seam copies differ in uv: a seam split, not a duplicate.)
fn duplicates_explained(sk: &Skeleton, m: &mesh::Mesh) -> Result<(), String> {
    let eps = mesh::check::DUPLICATE_DISTANCE;
    let dups = mesh::check::weld(&m.positions, Some(&m.uvs), eps).duplicates;
    let near = |a: glam::Vec3, b: glam::Vec3| (a - b).length() <= 1e-5;
    let parallel =
        |a: glam::Vec3, b: glam::Vec3| a.cross(b).length() <= 1e-4 * a.length() * b.length();
    // Is `q` on the line through `n`'s branch?
    let on_line = |n: &sylva::Node, q: glam::Vec3| {
        let a = n.axis();
        match a.length() {
            len if len > 0.0 => (q - n.p0).cross(a).length() / len <= 1e-5,
            _ => near(n.p0, q),
        }
    };
    for &v in &dups {
        let p = m.positions[v as usize];
        let x = sk.node(sylva::NodeId(m.joints[v as usize][1]));
        let explained = dups.iter().any(|&w| {
            let y = sk.node(sylva::NodeId(m.joints[w as usize][1]));
            w != v
                && (m.positions[w as usize] - p).length() <= mesh::check::DUPLICATE_DISTANCE
                && !std::ptr::eq(x, y)
                && (near(x.p1, y.p1)
                    || (parallel(x.axis(), y.axis()) && on_line(x, y.p0))
                    || (x.parent.is_none() && y.parent.is_none() && near(x.p0, y.p0)))
        });
        if !explained {
            let twins: Vec<_> = dups
                .iter()
                .filter(|&&w| w != v && (m.positions[w as usize] - p).length() <= 1e-6)
                .map(|&w| {
                    (
                        w,
                        m.joints[w as usize],
                        sk.node(sylva::NodeId(m.joints[w as usize][1])),
                    )
                })
                .collect();
            return Err(format!(
                "duplicate vertex {v} at {p} of {:?} is not explained by the skeleton: {x:?}, twins {twins:?}",
                m.joints[v as usize]
            ));
        }
    }
    Ok(())
}

/// The continuous bark's invariants; returns an error message on failure.
/// Walks the documented vertex layout (per node: a root's first ring, rings
/// 1..=L, a root's start cap, a terminal's end cap) against the debug
/// sections: every ring vertex is its section's ring point (the seam copy
/// `j = R` its first again, with the same normal), with a unit normal
/// pointing away from the ring's centre, `u = j / R`, one v per ring, and a
/// unit tangent along the ring's turn orthogonal to the normal with w = 1;
/// caps sit on the centre line with the tangent (or its opposite) as normal.
fn layout_matches_sections(sk: &Skeleton, m: &mesh::Mesh, l: u32, r: u32) -> Result<(), String> {
    let secs = hermite::sections(sk, l, r);
    let mut v = 0usize;
    let ring = |v: &mut usize, s: &hermite::Section| -> Result<(), String> {
        let first = *v;
        for j in 0..=r as usize {
            let (p, n, uv, g) = (m.positions[*v], m.normals[*v], m.uvs[*v], m.tangents[*v]);
            let turn = s.tangent.cross(p - s.centre);
            if p != s.ring[j % r as usize]
                || !n.is_finite()
                || (n.length() - 1.0).abs() >= 1e-4
                || n.dot(p - s.centre) <= 0.0
                || uv != glam::Vec2::new(j as f32 / r as f32, m.uvs[first].y)
                || (g.truncate().length() - 1.0).abs() >= 1e-4
                || g.truncate().dot(n).abs() >= 1e-4
                || g.truncate().dot(turn) <= 0.0
                || g.w != 1.0
                || (j == r as usize && n != m.normals[first])
            {
                return Err(format!("vertex {}: {p} {n} {uv} {g} vs section {s:?}", *v));
            }
            *v += 1;
        }
        Ok(())
    };
    for (i, node) in sk.nodes.iter().enumerate() {
        let b = &secs[i].sections;
        if node.parent.is_none() {
            ring(&mut v, &b[0])?;
        }
        for s in &b[1..] {
            ring(&mut v, s)?;
        }
        let mut cap = |s: &hermite::Section, sign: f32| -> Result<(), String> {
            let ok =
                m.positions[v] == s.centre && (m.normals[v] - s.tangent * sign).length() < 1e-6;
            v += 1;
            ok.then_some(()).ok_or(format!("cap {} of node {i}", v - 1))
        };
        if node.parent.is_none() {
            cap(&b[0], -1.0)?;
        }
        if node.children.is_empty() {
            cap(&b[l as usize], 1.0)?;
        }
    }
    (v == m.vertex_count()).then_some(()).ok_or(format!(
        "layout covers {v} of {} vertices",
        m.vertex_count()
    ))
}

fn assert_hermite_bark(sk: &Skeleton, l: u32, r: u32) -> Result<(), String> {
    let m = hermite::bark(sk, l, r);
    layout_matches_sections(sk, &m, l, r)?;
    let rep = check(&m);
    let branching = sk.nodes.iter().filter(|n| n.children.len() >= 2).count();
    let ok = rep.boundary_edges == 0
        && rep.bad_indices == 0
        && rep.non_finite == 0
        && rep.duplicate_faces == 0
        && rep.degenerate_faces == 0
        && rep.inconsistent_edges == 0
        // Non-manifold edges exactly on the rings shared at branch points.
        && rep.non_manifold_edges == r as usize * branching;
    if !ok {
        return Err(format!(
            "L {l} R {r}, {} nodes, {branching} branching: {rep:?}",
            sk.len()
        ));
    }
    duplicates_explained(sk, &m)?;
    // Every non-manifold edge lies on a branching node's end ring.
    let mut counts = std::collections::HashMap::new();
    for t in m.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *counts.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    // The end-ring points of branching nodes, from the debug sections.
    let rings: std::collections::HashSet<[u32; 3]> = hermite::sections(sk, l, r)
        .iter()
        .filter(|b| sk.node(b.node).children.len() >= 2)
        .flat_map(|b| b.sections.last().unwrap().ring.clone())
        .map(|p| p.to_array().map(f32::to_bits))
        .collect();
    for ((a, b), uses) in counts {
        let on_ring =
            |v: u32| rings.contains(&m.positions[v as usize].to_array().map(f32::to_bits));
        if uses > 2 && !(on_ring(a) && on_ring(b)) {
            return Err(format!(
                "non-manifold edge ({a}, {b}) at {} is on no branch point's ring",
                m.positions[a as usize]
            ));
        }
    }
    Ok(())
}

#[test]
fn counts_follow_the_formula_on_every_preset_and_model() {
    for name in preset::names() {
        let (sk, alpha) = grow(name, 4, Mode::Stochastic { seed: 3 });
        let topo = mesh::Topology::of(&sk);
        for model in [Model::Rough, Model::Hermite] {
            for (l, r) in [(1, 3), (4, 5), (3, 8)] {
                let opts = MeshOptions::new()
                    .with_model(model)
                    .with_length_divisions(l)
                    .with_radial_divisions(r);
                let t = mesh::build(&sk, alpha, &opts).unwrap();
                let c = Counts::of(&sk, alpha, &opts);
                assert_eq!(
                    t.bark.vertex_count() as u64,
                    c.bark_vertices,
                    "{name} {model:?}"
                );
                assert_eq!(t.bark.triangle_count() as u64, c.bark_triangles, "{name}");
                assert_eq!(t.leaves.vertex_count() as u64, c.leaf_vertices, "{name}");
                assert_eq!(t.leaves.triangle_count() as u64, c.leaf_triangles, "{name}");
                // The formula by hand.
                let (n, ro, te) = (topo.nodes, topo.roots, topo.terminals);
                let (r, l) = (r as u64, l as u64);
                let want = match model {
                    Model::Hermite => (
                        (r + 1) * (ro + n * l) + ro + te,
                        2 * r * l * n + r * (ro + te),
                    ),
                    Model::Rough => ((2 * r + 4) * n, 4 * r * n),
                };
                assert_eq!((c.bark_vertices, c.bark_triangles), want);
                for m in [&t.bark, &t.leaves] {
                    assert_eq!(m.normals.len(), m.vertex_count());
                    assert_eq!(m.uvs.len(), m.vertex_count());
                    assert_eq!(m.tangents.len(), m.vertex_count());
                    assert_eq!(m.joints.len(), m.vertex_count());
                    assert_eq!(m.weights.len(), m.vertex_count());
                }
            }
        }
    }
}

#[test]
fn small_tree_at_8_iterations_has_the_expected_counts() {
    let (sk, alpha) = grow("small-tree", 8, Mode::Deterministic);
    // 2560 nodes, 1 root, 1280 terminals; rings of R + 1 = 6 (the seam column).
    let c = Counts::of(&sk, alpha, &MeshOptions::default());
    assert_eq!(c.bark_vertices, 6 * (1 + 2560 * 4) + 1 + 1280);
    assert_eq!(c.bark_triangles, 2 * 5 * 4 * 2560 + 5 * 1281);
}

#[test]
fn every_preset_gives_clean_meshes() {
    for name in preset::names() {
        let g = preset::get(name).unwrap();
        for mode in [Mode::Deterministic, Mode::Stochastic { seed: 11 }] {
            let (sk, alpha) = grow(name, g.iterations.min(5), mode);
            for sk in [sk.clone(), sk.simplified(1e-4)] {
                assert_hermite_bark(&sk, 4, 5).unwrap_or_else(|e| panic!("{name}: {e}"));
                // Rough: closed cylinders, consistently wound, non-degenerate.
                let t =
                    mesh::build(&sk, alpha, &MeshOptions::new().with_model(Model::Rough)).unwrap();
                let r = check(&t.bark);
                assert_eq!(
                    (r.boundary_edges, r.non_manifold_edges, r.inconsistent_edges),
                    (0, 0, 0),
                    "{name} rough: {r:?}"
                );
                assert_eq!(
                    (r.degenerate_faces, r.duplicate_faces, r.non_finite),
                    (0, 0, 0)
                );
                // Leaves: no degenerate face, all finite, unit normals.
                for m in [
                    &t.leaves,
                    &mesh::build(&sk, alpha, &MeshOptions::default())
                        .unwrap()
                        .leaves,
                ] {
                    let r = check(m);
                    assert_eq!(
                        (r.degenerate_faces, r.non_finite, r.bad_indices),
                        (0, 0, 0),
                        "{name}"
                    );
                    assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
                }
            }
        }
    }
}

#[test]
fn leaves_are_seeded_sized_and_placed() {
    let (sk, alpha) = grow("small-tree", 6, Mode::Deterministic);
    let opts = MeshOptions::default();
    let a = mesh::build(&sk, alpha, &opts).unwrap();
    let b = mesh::build(&sk, alpha, &opts).unwrap();
    assert_eq!(a, b, "same seed, same tree");
    let c = mesh::build(&sk, alpha, &opts.with_seed(1)).unwrap();
    assert_eq!(a.bark, c.bark);
    assert_ne!(a.leaves, c.leaves, "another seed moves the leaves");
    // Same leaves on one thread as on many.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    assert_eq!(one.install(|| mesh::build(&sk, alpha, &opts).unwrap()), a);
    // Triangles of side alpha, within alpha/2 of a leafy branch (alpha past a tip).
    let leafy: Vec<_> = sk
        .nodes
        .iter()
        .filter(|n| n.a0 < alpha * opts.leaves_cutoff)
        .collect();
    assert_eq!(a.leaves.triangle_count(), leafy.len() * 10);
    for (k, t) in a.leaves.triangles().enumerate() {
        let p: Vec<_> = t.iter().map(|&i| a.leaves.positions[i as usize]).collect();
        for e in [(0, 1), (1, 2), (2, 0)] {
            assert!(((p[e.0] - p[e.1]).length() - alpha).abs() < 1e-4 * alpha.max(1.0));
        }
        let centre = (p[0] + p[1] + p[2]) / 3.0;
        let node = sylva::NodeId(a.leaves.joints[t[0] as usize][0]);
        let n = sk.node(node);
        let dir = n.axis().normalize();
        let along = (centre - n.p0).dot(dir);
        let reach = n.length() + if n.children.is_empty() { alpha } else { 0.0 };
        assert!(
            along >= -1e-4 && along <= reach + 1e-4,
            "leaf {k}: {along} of {reach}"
        );
        let off = (centre - n.p0 - dir * along).length();
        assert!(off <= alpha / 2.0 + 1e-4, "leaf {k}: {off}");
        assert!(n.a0 < alpha * opts.leaves_cutoff);
    }
    // Rough: squares of side alpha.
    let r = mesh::build(&sk, alpha, &opts.with_model(Model::Rough)).unwrap();
    assert_eq!(r.leaves.vertex_count(), leafy.len() * 10 * 4);
    for q in r.leaves.positions.chunks_exact(4) {
        assert!(((q[0] - q[1]).length() - alpha).abs() < 1e-4);
        assert!(((q[0] - q[2]).length() - alpha * 2f32.sqrt()).abs() < 1e-4);
    }
    // Cutoff 0: no leaves; density 0: none either.
    for o in [opts.with_leaves_cutoff(0.0), opts.with_leaves_density(0)] {
        assert_eq!(
            mesh::build(&sk, alpha, &o).unwrap().leaves.vertex_count(),
            0
        );
    }
}

#[test]
fn rebuilding_into_a_used_tree_gives_the_same_meshes() {
    let (big, alpha) = grow("small-tree", 7, Mode::Deterministic);
    let (small, _) = grow("bush", 3, Mode::Stochastic { seed: 9 });
    let mut t = mesh::TreeMesh::default();
    for (sk, model) in [
        (&big, Model::Hermite),
        (&small, Model::Rough),
        (&big, Model::Rough),
        (&small, Model::Hermite),
    ] {
        let o = MeshOptions::new().with_model(model);
        mesh::build_into(sk, alpha, &o, &mut t).unwrap();
        assert_eq!(t, mesh::build(sk, alpha, &o).unwrap());
    }
    // An error leaves the tree as it was.
    let before = t.clone();
    let bad = MeshOptions::new().with_radial_divisions(1);
    assert!(mesh::build_into(&big, alpha, &bad, &mut t).is_err());
    assert_eq!(t, before);
}

#[test]
fn skinning_weights_sum_to_one_and_name_real_nodes() {
    let (sk, alpha) = grow("small-tree", 5, Mode::Stochastic { seed: 2 });
    for model in [Model::Rough, Model::Hermite] {
        let t = mesh::build(&sk, alpha, &MeshOptions::new().with_model(model)).unwrap();
        for m in [&t.bark, &t.leaves] {
            for (j, w) in m.joints.iter().zip(&m.weights) {
                assert!((w[0] + w[1] - 1.0).abs() < 1e-6);
                assert!(j.iter().all(|&n| (n as usize) < sk.len()));
                // Second joint is the own node, first is it or its parent.
                let own = sk.node(sylva::NodeId(j[1]));
                assert!(j[0] == j[1] || own.parent == Some(sylva::NodeId(j[0])));
            }
        }
    }
}

#[test]
fn bad_inputs_are_refused_with_the_option_named() {
    let (sk, alpha) = grow("tiny-tree", 0, Mode::Deterministic);
    let e = mesh::build(&sk, alpha, &MeshOptions::new().with_radial_divisions(2));
    assert!(e.unwrap_err().to_string().contains("radial_divisions"));
    let e = mesh::build(&sk, f32::NAN, &MeshOptions::default()).unwrap_err();
    assert!(e.to_string().contains("alpha"));
    let e = mesh::build(&sk, alpha, &MeshOptions::new().with_max_vertices(10));
    assert!(e.unwrap_err().to_string().contains("max_vertices = 10"));
    let mut bad = sk.clone();
    bad.nodes[0].a1 = -1.0;
    let e = mesh::build(&bad, alpha, &MeshOptions::default()).unwrap_err();
    assert!(e.to_string().contains("node 0: a1 is -1"), "{e}");
    bad.nodes[0].p1.x = f32::INFINITY;
    assert!(mesh::build(&bad, alpha, &MeshOptions::default()).is_err());
    // An empty skeleton gives empty meshes.
    let t = mesh::build(&Skeleton::default(), alpha, &MeshOptions::default()).unwrap();
    assert_eq!((t.bark.vertex_count(), t.leaves.vertex_count()), (0, 0));
}

#[test]
fn sections_match_the_mesh() {
    let (sk, _) = grow("small-tree", 5, Mode::Deterministic);
    let sk = sk.simplified(1e-4);
    let (l, r) = (4, 5);
    let s = hermite::sections(&sk, l, r);
    let m = hermite::bark(&sk, l, r);
    assert_eq!(s.len(), sk.len());
    // The root's rings are its first (R + 1) (L + 1) vertices, the seam
    // copy after each ring's R points.
    for (k, sec) in s[0].sections.iter().enumerate() {
        assert_eq!(sec.ring.len(), r as usize);
        assert!((sec.centre - glam::Vec3::ZERO).length() < 1e-6 || k > 0);
        let at = k * (r as usize + 1);
        for (j, p) in sec.ring.iter().enumerate() {
            assert!((m.positions[at + j] - *p).length() < 1e-6);
        }
        assert_eq!(m.positions[at + r as usize], m.positions[at]);
    }
    for b in &s {
        let n = sk.node(b.node);
        assert_eq!(b.sections.len(), l as usize + 1);
        assert!((b.sections[0].centre - n.p0).length() < 1e-5);
        assert!((b.sections[l as usize].centre - n.p1).length() < 1e-6);
        assert!((b.sections[l as usize].tangent - n.axis().normalize()).length() < 1e-4);
        if let Some(p) = n.parent {
            let ps = &s[p.index()].sections[l as usize];
            assert_eq!(
                ps.normal, b.sections[0].normal,
                "frames carry on into children"
            );
        }
    }
}

/// Random bracketed grammars in the turtle's alphabet (as in pipeline.rs).
fn grammar_text() -> impl Strategy<Value = String> {
    let succ = prop::collection::vec(
        prop::sample::select(vec![
            "A", "B", "C", "+", "-", "/", "\\", "^", "_", "[A]", "[+B]", "[-C]", "[^A]",
        ]),
        0..8,
    )
    .prop_map(|v| v.concat());
    (succ.clone(), succ.clone(), succ, 0.0f64..3.2, 0.5f64..1.0).prop_map(|(a, b, c, theta, decay)| {
        format!(
            "axiom: BA\ntheta: {theta}\ndecay: {decay}\nA -> {a}\nB (0.5) -> {b}\nB (0.5) -> B{c}\nC -> {c}\n"
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("SYLVA_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(48)))]

    #[test]
    fn continuous_bark_is_closed_for_any_grammar(
        text in grammar_text(), seed in 0u64..1000, it in 0u32..6,
        l in 1u32..6, r in 3u32..9, simplify in any::<bool>(),
    ) {
        let g = parse(&text, "random").unwrap();
        let opts = RewriteOptions { iterations: it, mode: Mode::Stochastic { seed }, max_symbols: 20_000 };
        let Ok(d) = derive(&g, &opts) else { return Ok(()) };
        let mut sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
        if simplify {
            sk = sk.simplified(1e-4);
        }
        if let Err(e) = assert_hermite_bark(&sk, l, r) {
            return Err(TestCaseError::fail(e));
        }
        let o = MeshOptions::new().with_length_divisions(l).with_radial_divisions(r).with_seed(seed);
        let t = mesh::build(&sk, g.alpha as f32, &o).unwrap();
        prop_assert_eq!(t.bark.vertex_count() as u64, Counts::of(&sk, g.alpha as f32, &o).bark_vertices);
        let rough = mesh::build(&sk, g.alpha as f32, &o.with_model(Model::Rough)).unwrap();
        let rep = check(&rough.bark);
        prop_assert_eq!((rep.boundary_edges, rep.inconsistent_edges, rep.degenerate_faces), (0, 0, 0));
    }
}
