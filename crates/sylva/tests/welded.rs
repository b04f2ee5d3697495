//! The welded bark against its invariants: one closed, consistently oriented
//! 2-manifold per root (Euler characteristic 2 each), positive volume, finite
//! vertices, no faces crossing at collars, the counts of its plan; on every
//! preset at several (L, R) and on random grammars.

use proptest::prelude::*;
use sylva::lsystem::{derive, parse, Mode, RewriteOptions};
use sylva::mesh::{self, check, welded, Junctions, MeshOptions};
use sylva::turtle::{interpret, TurtleParams};
use sylva::{preset, Skeleton};

fn grow(name: &str, iterations: u32, mode: Mode) -> Skeleton {
    let g = preset::get(name).unwrap();
    let d = derive(&g, &RewriteOptions::new(iterations, mode)).unwrap();
    interpret(&d.symbols, &TurtleParams::of(&g)).unwrap()
}

/// Random bracketed grammars in the turtle's alphabet (as in mesh.rs).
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

/// Checks the welded bark of `sk`; returns the number of self-intersecting
/// face pairs and the report.
fn assert_welded(sk: &Skeleton, l: u32, r: u32) -> Result<(usize, welded::WeldReport), String> {
    let (m, rep) = welded::bark(sk, l, r);
    let (v, t, _) = welded::counts(sk, l, r);
    if (m.vertex_count() as u64, m.triangle_count() as u64) != (v, t) {
        return Err(format!(
            "counts {v} {t} vs mesh {} {}",
            m.vertex_count(),
            m.triangle_count()
        ));
    }
    let base = check::check(&m);
    let solid = check::solid_of(&m, &base);
    let ctx = || {
        format!(
            "L {l} R {r}, {} nodes: {rep:?} {base:?} {solid:?}",
            sk.len()
        )
    };
    if rep.failed_hubs != 0 || m.triangle_count() == 0 && !sk.is_empty() {
        return Err(format!("failed hubs: {}", ctx()));
    }
    if !(solid.closed_manifold
        && base.non_finite == 0
        && base.degenerate_faces == 0
        && base.duplicate_faces == 0
        && solid.euler_characteristic == 2 * solid.components as i64
        && solid.volume > 0.0)
    {
        return Err(ctx());
    }
    if m.normals.iter().any(|n| (n.length() - 1.0).abs() > 1e-3) {
        return Err(format!("non-unit normal: {}", ctx()));
    }
    Ok((solid.self_intersecting_pairs, rep))
}

#[test]
fn a_fork_is_one_closed_manifold() {
    let mut sk = Skeleton::default();
    let a = sk.push(None, glam::Vec3::ZERO, glam::Vec3::Y, 0.2, 0.15);
    sk.push(
        Some(a),
        glam::Vec3::Y,
        glam::Vec3::new(0.5, 1.8, 0.0),
        0.15,
        0.1,
    );
    sk.push(
        Some(a),
        glam::Vec3::Y,
        glam::Vec3::new(-0.5, 1.8, 0.2),
        0.15,
        0.1,
    );
    for (l, r) in [(1, 3), (4, 5), (4, 8), (3, 16)] {
        let (x, rep) = assert_welded(&sk, l, r).unwrap();
        assert_eq!((x, rep.hubs, rep.separated_ports), (0, 1, 0), "L {l} R {r}");
    }
}

#[test]
fn every_preset_is_welded() {
    for name in preset::names() {
        let g = preset::get(name).unwrap();
        for mode in [Mode::Deterministic, Mode::Stochastic { seed: 5 }] {
            let sk = grow(name, g.iterations.min(5), mode);
            for sk in [sk.clone(), sk.simplified(1e-4)] {
                for (l, r) in [(1, 3), (4, 5), (4, 8)] {
                    let (x, rep) =
                        assert_welded(&sk, l, r).unwrap_or_else(|e| panic!("{name}: {e}"));
                    eprintln!(
                        "{name} {mode:?} L{l} R{r}: {} nodes, {x} crossing pairs, {rep:?}",
                        sk.len()
                    );
                }
            }
        }
    }
}

#[test]
fn degenerate_skeletons_stay_manifold() {
    use glam::Vec3;
    // Coincident siblings, a zero-length branch, a zero-length root, a child
    // folding back, children thicker and much thinner than their parent, a
    // near-parallel pair and radii at zero (floored).
    let mut sk = Skeleton::default();
    let a = sk.push(None, Vec3::ZERO, Vec3::Y, 0.1, 0.08);
    sk.push(Some(a), Vec3::Y, Vec3::new(0.3, 1.9, 0.0), 0.08, 0.05);
    sk.push(Some(a), Vec3::Y, Vec3::new(0.3, 1.9, 0.0), 0.08, 0.05);
    let z = sk.push(Some(a), Vec3::Y, Vec3::Y, 0.08, 0.08);
    sk.push(Some(z), Vec3::Y, Vec3::new(-0.8, 1.5, 0.1), 0.2, 0.15);
    sk.push(Some(z), Vec3::Y, Vec3::new(0.0, 1.4, -0.9), 0.004, 0.0);
    sk.push(Some(a), Vec3::Y, Vec3::new(0.31, 1.9, 0.01), 0.0, 0.0);
    let r = sk.push(
        None,
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(5.0, 0.0, 0.0),
        0.1,
        0.1,
    );
    sk.push(
        Some(r),
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(5.0, 1.0, 0.0),
        0.1,
        0.05,
    );
    sk.push(
        Some(r),
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(6.0, 0.1, 0.0),
        0.1,
        0.05,
    );
    for (l, r) in [(1, 3), (4, 5), (4, 8)] {
        let (_, rep) = assert_welded(&sk, l, r).unwrap();
        assert_eq!(
            (rep.merged, rep.zero_length, rep.hubs),
            (1, 2, 2),
            "{rep:?}"
        );
        assert!(rep.separated_ports > 0);
    }
}

#[test]
fn skin_weights_blend_from_parent_to_child_and_name_real_nodes() {
    let sk = grow("small-tree", 5, Mode::Stochastic { seed: 2 });
    let (m, _) = welded::bark(&sk, 4, 5);
    for (j, w) in m.joints.iter().zip(&m.weights) {
        assert!((w[0] + w[1] - 1.0).abs() < 1e-6 && w.iter().all(|x| (0.0..=1.0).contains(x)));
        let own = sk.node(sylva::NodeId(j[1]));
        assert!(j[0] == j[1] || own.parent == Some(sylva::NodeId(j[0])));
    }
    // Across every hub face the weights of the parent change by less than
    // a collar's share of a branch.
    let w_parent = |v: u32| {
        let (j, w) = (m.joints[v as usize], m.weights[v as usize]);
        (j, w)
    };
    for t in m.triangles() {
        let js: Vec<_> = t.iter().map(|&v| w_parent(v)).collect();
        for (ja, wa) in &js {
            for (jb, wb) in &js {
                if ja == jb {
                    assert!((wa[0] - wb[0]).abs() <= 0.5 + 1e-6, "{ja:?} {wa:?} {wb:?}");
                }
            }
        }
    }
}

#[test]
fn build_dispatches_and_counts_welded_bark() {
    let g = preset::get("ternary").unwrap();
    let sk = grow("ternary", 4, Mode::Deterministic);
    let o = MeshOptions::default()
        .with_junctions(Junctions::Welded)
        .with_radial_divisions(6);
    let t = mesh::build(&sk, g.alpha as f32, &o).unwrap();
    let c = mesh::Counts::of(&sk, g.alpha as f32, &o);
    assert_eq!(
        (t.bark.vertex_count() as u64, t.bark.triangle_count() as u64),
        (c.bark_vertices, c.bark_triangles)
    );
    assert_eq!(t.bark, welded::bark(&sk, 4, 6).0);
    // Leaves stay their own mesh, the same as with shared junctions.
    let shared = mesh::build(&sk, g.alpha as f32, &o.with_junctions(Junctions::Shared)).unwrap();
    assert_eq!(t.leaves, shared.leaves);
    assert_ne!(t.bark, shared.bark);
    // Thickened branches: no ring thinner than the minimum.
    let thick = mesh::build(&sk, g.alpha as f32, &o.with_min_radius(0.05)).unwrap();
    // Counted on the thickened radii, as built (hubs depend on them): the
    // STL path (`generate --min-radius`), through the pipeline.
    let grown = sylva::Tree::from_preset("norway-spruce")
        .unwrap()
        .iterations(3)
        .grow()
        .unwrap();
    let trunk = grown.skeleton().nodes[0].a0;
    for share in [0.05, 0.2, 0.5] {
        let o = o.with_min_radius(trunk * share).with_radial_divisions(8);
        let t = grown.mesh(&o).unwrap();
        let c = grown.mesh_counts(&o);
        assert_eq!(
            (t.bark.vertex_count() as u64, t.bark.triangle_count() as u64),
            (c.bark_vertices, c.bark_triangles),
            "min radius {share} of the trunk's"
        );
    }
    let rep = check::check(&thick.bark);
    assert_eq!((rep.boundary_edges, rep.non_manifold_edges), (0, 0));
    let bad = o.with_min_radius(-1.0);
    assert!(mesh::build(&sk, 1.0, &bad)
        .unwrap_err()
        .to_string()
        .contains("min_radius"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("SYLVA_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(32)))]

    #[test]
    fn welded_bark_is_a_closed_manifold_for_any_grammar(
        text in grammar_text(), seed in 0u64..1000, it in 0u32..5,
        l in 1u32..6, r in 3u32..9, simplify in any::<bool>(),
    ) {
        let g = parse(&text, "random").unwrap();
        let opts = RewriteOptions { iterations: it, mode: Mode::Stochastic { seed }, max_symbols: 4_000 };
        let Ok(d) = derive(&g, &opts) else { return Ok(()) };
        let mut sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
        if simplify {
            sk = sk.simplified(1e-4);
        }
        // A grammar that erases everything leaves no bark to judge (the
        // pipeline refuses such a tree with "no branch to mesh").
        if sk.is_empty() {
            return Ok(());
        }
        if let Err(e) = assert_welded(&sk, l, r) {
            return Err(TestCaseError::fail(e));
        }
    }
}

/// Largest angle (radians) between the normals of two faces of `m` that
/// share an edge, both with their centroid within `reach` of `at`.
fn largest_crease(m: &sylva::mesh::Mesh, at: glam::Vec3, reach: f32) -> f32 {
    use std::collections::HashMap;
    // Edges by their end positions (a ring's seam copies share positions).
    let key = |v: u32| m.positions[v as usize].to_array().map(f32::to_bits);
    let mut faces: HashMap<_, Vec<glam::Vec3>> = HashMap::new();
    for t in m.triangles() {
        let [a, b, c] = t.map(|v| m.positions[v as usize]);
        if ((a + b + c) / 3.0 - at).length() > reach {
            continue;
        }
        let n = (b - a).cross(c - a).normalize();
        for (x, y) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (kx, ky) = (key(x), key(y));
            faces
                .entry(if kx < ky { (kx, ky) } else { (ky, kx) })
                .or_default()
                .push(n);
        }
    }
    faces
        .values()
        .filter(|n| n.len() == 2)
        .map(|n| n[0].dot(n[1]).clamp(-1.0, 1.0).acos())
        .fold(0.0, f32::max)
}

/// A trunk from the origin to (0, 1, 0) of radius 0.1 and `n` children of
/// length 1 and radius `a` at `spread` from its axis, evenly around it.
fn fork(n: usize, spread: f32, a: f32) -> Skeleton {
    use glam::Vec3;
    let mut sk = Skeleton::default();
    let t = sk.push(None, Vec3::ZERO, Vec3::Y, 0.1, 0.1);
    for k in 0..n {
        let phi = std::f32::consts::TAU * k as f32 / n as f32 + 0.3;
        let d = Vec3::new(
            spread.sin() * phi.cos(),
            spread.cos(),
            spread.sin() * phi.sin(),
        );
        sk.push(Some(t), Vec3::Y, Vec3::Y + d, a, a * 0.8);
    }
    sk
}

/// The crease of the hub and collars of forks of 2 to 5 children, nearly
/// parallel to perpendicular, thin to thicker than the trunk, in units of
/// the tubes' own facet angle `2 pi / R`, and the forks stay closed
/// manifolds without crossing faces. Every fork is within the tubes' own
/// facets (the largest crease is the tubes' own, 1.00; measured today,
/// README: at most 1.0001 at R 24, float rounding). Before the collars'
/// fillets were circular arcs and the fillers finer: the median fork 1.00,
/// 1.02 and 1.11 facets at R 8, 16 and 24, up to 1.27, 2.5 and 3.8.
#[test]
fn collars_bend_no_more_than_the_tubes_facets() {
    for r in [8u32, 16, 24] {
        for n in 2..=5 {
            for deg in [10.0f32, 30.0, 60.0, 90.0] {
                for a in [0.02f32, 0.06, 0.1, 0.14] {
                    let sk = fork(n, deg.to_radians(), a);
                    let (crossing, rep) = assert_welded(&sk, 8, r).unwrap();
                    let (m, _) = welded::bark(&sk, 8, r);
                    let ratio =
                        largest_crease(&m, glam::Vec3::Y, 0.5) * r as f32 / std::f32::consts::TAU;
                    let what = format!(
                        "R {r}, {n} children at {deg} deg, radius {a}: {ratio:.4} facets, {rep:?}"
                    );
                    if rep.separated_ports == 0 {
                        assert_eq!(crossing, 0, "{what}");
                    }
                    assert!(ratio < 1.005, "{what}");
                }
            }
        }
    }
}

/// A child: angle from the trunk, azimuth, radius (in trunk radii), length.
type Child = (f32, f32, f32, f32);

/// Two to seven children, R and L.
fn random_fork() -> impl Strategy<Value = (Vec<Child>, u32, u32)> {
    (
        prop::collection::vec(
            (
                0.0f32..2.8,
                0.0f32..std::f32::consts::TAU,
                0.05f32..2.0,
                0.3f32..1.8,
            ),
            2..8,
        ),
        prop::sample::select(vec![3u32, 4, 5, 6, 8, 12, 16, 24, 32]),
        1u32..9,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("SYLVA_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(64)))]

    /// A branch point's children in random directions (nearly parallel,
    /// perpendicular, folding back), thinner and thicker than the trunk, short
    /// and long, at random (L, R): a closed manifold, and where every collar fits
    /// no crease sharper than the tubes' facets (1.001 measured, 1.01 allowed)
    /// and no faces crossing. Where a port had to be turned or made thinner
    /// to fit (crowded children), the crease stays within 2 facets (at most
    /// 1.62 over 3,407 such forks, README).
    #[test]
    fn random_forks_crease_no_more_than_the_tubes((kids, r, l) in random_fork()) {
        use glam::Vec3;
        let mut sk = Skeleton::default();
        let t = sk.push(None, Vec3::ZERO, Vec3::Y, 0.1, 0.1);
        let mut reach = 0.85f32;
        for &(spread, phi, size, len) in &kids {
            let d = Vec3::new(spread.sin() * phi.cos(), spread.cos(), spread.sin() * phi.sin());
            let a = 0.1 * size;
            sk.push(Some(t), Vec3::Y, Vec3::Y + d * len, a, a * 0.8);
            reach = reach.min(0.85 * len);
        }
        let (crossing, rep) = assert_welded(&sk, l, r).map_err(TestCaseError::fail)?;
        let (m, _) = welded::bark(&sk, l, r);
        let ratio = largest_crease(&m, Vec3::Y, reach) * r as f32 / std::f32::consts::TAU;
        if rep.separated_ports == 0 {
            prop_assert_eq!(crossing, 0);
            // Measured at most 1.001 over 4,000 such forks (README).
            prop_assert!(ratio < 1.01, "{} facets, {:?}", ratio, rep);
        } else {
            prop_assert!(ratio < 2.0, "{} facets, {:?}", ratio, rep);
        }
    }
}

/// Whorls one internode apart (each about two trunk radii): a hub apiece
/// would leave no room for the collars between them and pinch the trunk to
/// a thread; a fork that close is taken into the first hub instead, and the
/// trunk keeps at least half its radius everywhere between the whorls.
#[test]
fn close_whorls_share_a_hub_instead_of_pinching_the_trunk() {
    use glam::Vec3;
    let mut sk = Skeleton::default();
    let base = sk.push(None, Vec3::ZERO, Vec3::Y, 0.12, 0.12);
    let whorl = |sk: &mut Skeleton, at: sylva::skeleton::NodeId, y: f32, turn: f32| {
        for k in 0..3 {
            let phi = turn + std::f32::consts::TAU * k as f32 / 3.0;
            let d = Vec3::new(phi.cos() * 0.8, 0.6, phi.sin() * 0.8);
            sk.push(Some(at), Vec3::Y * y, Vec3::Y * y + d, 0.05, 0.04);
        }
    };
    whorl(&mut sk, base, 1.0, 0.0);
    let mid = sk.push(Some(base), Vec3::Y, Vec3::Y * 1.25, 0.12, 0.115);
    whorl(&mut sk, mid, 1.25, 1.0);
    sk.push(Some(mid), Vec3::Y * 1.25, Vec3::Y * 2.5, 0.115, 0.1);
    let (_, rep) = assert_welded(&sk, 4, 16).unwrap();
    let (m, _) = welded::bark(&sk, 4, 16);
    // Vertices around the trunk's axis from below the first whorl to above
    // the second: none nearer the axis than half the trunk's radius.
    let nearest = m
        .positions
        .iter()
        .filter(|p| (0.7..1.6).contains(&p.y))
        .map(|p| Vec3::new(p.x, 0.0, p.z).length())
        .fold(f32::INFINITY, f32::min);
    assert!(nearest > 0.06, "the trunk pinched to {nearest}: {rep:?}");
    assert_eq!(rep.close_forks, 1, "{rep:?}");
}

/// What an STL keeps of the welded bark, positions alone, welded within
/// the checker's tolerance: still one closed 2-manifold per root with no
/// non-manifold vertex, on every preset at the most iterations (up to its
/// own) whose welded bark stays under 150,000 triangles. fern-2d at 4 and
/// more iterations and hogeweg-1.31c and d at their own gave branch tips
/// and rings of one radius around one point (overlapping fronds of a flat
/// plant) a shared vertex until caps stood off their rings by a hair and
/// each hub started its rings at its own angle.
#[test]
fn every_preset_stays_a_manifold_welded_by_position() {
    for name in preset::names() {
        let g = preset::get(name).unwrap();
        let mut it = g.iterations;
        let sk = loop {
            let sk = grow(name, it, Mode::Deterministic);
            if it == 0 || welded::counts(&sk, 4, 5).1 <= 150_000 {
                break sk;
            }
            it -= 1;
        };
        let (bark, _) = welded::bark(&sk, 4, 5);
        let mut stl = Vec::new();
        sylva::export::write_stl(&mut stl, &bark, 1.0).unwrap();
        let m = &sylva::export::read_stl(&stl).unwrap()[0].mesh;
        let base = check::check(m);
        let solid = check::solid_of(m, &base);
        assert!(
            solid.closed_manifold
                && solid.non_manifold_vertices == 0
                && solid.euler_characteristic == 2 * solid.components as i64,
            "{name} at {it} iterations: {base:?} {solid:?}"
        );
    }
}
