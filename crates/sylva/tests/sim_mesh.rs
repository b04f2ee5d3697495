//! The mesh follows the simulation with no crack: the deformed Hermite bark
//! (shared and welded junctions) passes the mesh checks after 0, 1, 100 and
//! 10,000 steps, normals stay unit, and leaves keep their shape.

use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::mesh::{self, check, MeshOptions, TreeMesh};
use sylva::sim::{deform, deform_tree, Sim, SimParams};
use sylva::turtle::{interpret, TurtleParams};
use sylva::{preset, Skeleton};

fn grown(name: &str, iterations: u32, mode: Mode) -> (Skeleton, f32) {
    let g = preset::get(name).unwrap();
    let d = derive(&g, &RewriteOptions::new(iterations, mode)).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g))
        .unwrap()
        .simplified(1e-4);
    (sk, g.alpha as f32)
}

fn assert_no_crack(rest: &check::CheckReport, now: &check::CheckReport, when: &str) {
    assert_eq!(now.non_finite, 0, "{when}: {now:?}");
    assert_eq!(now.boundary_edges, 0, "{when}: {now:?}");
    assert_eq!(now.inconsistent_edges, 0, "{when}: {now:?}");
    assert_eq!(now.duplicate_faces, 0, "{when}: {now:?}");
    assert_eq!(now.degenerate_faces, 0, "{when}: {now:?}");
    // Deformation adds no duplicate vertex (a preset whose rest mesh already
    // has some, where branches overlap, keeps at most those).
    assert!(
        now.duplicate_vertices <= rest.duplicate_vertices,
        "{when}: {now:?}"
    );
    // Only rings shared at branch points may carry more than two faces, and
    // deformation changes no topology.
    assert_eq!(now.non_manifold_edges, rest.non_manifold_edges, "{when}");
    assert_eq!(
        (now.vertices, now.triangles),
        (rest.vertices, rest.triangles)
    );
}

fn run_checks(sk: &Skeleton, alpha: f32, label: &str) {
    run_checks_with(sk, alpha, label, &MeshOptions::default());
}

fn run_checks_with(sk: &Skeleton, alpha: f32, label: &str, opts: &MeshOptions) {
    let tree: TreeMesh = mesh::build(sk, alpha, opts).unwrap();
    let rest = check::check(&tree.bark);
    assert_eq!(
        rest.boundary_edges + rest.degenerate_faces + rest.inconsistent_edges,
        0,
        "{label} at rest: {rest:?}"
    );
    let mut sim = Sim::new(sk, SimParams::tp3()).unwrap();
    let mut done = 0u64;
    for target in [0u64, 1, 100, 10_000] {
        sim.steps(target - done).unwrap();
        done = target;
        let pose = sim.pose();
        let moved = deform_tree(&tree, &pose).unwrap();
        assert_no_crack(
            &rest,
            &check::check(&moved.bark),
            &format!("{label} after {target} steps"),
        );
        assert_eq!(moved.bark.indices, tree.bark.indices);
        for n in moved.bark.normals.iter().chain(&moved.leaves.normals) {
            assert!((n.length() - 1.0).abs() < 1e-4, "{n}");
        }
        // Leaves follow one node rigidly: their edge lengths are kept.
        for t in tree.leaves.triangles().take(2000) {
            for (a, b) in [(t[0], t[1]), (t[1], t[2])] {
                let (a, b) = (a as usize, b as usize);
                let before = (tree.leaves.positions[a] - tree.leaves.positions[b]).length();
                let after = (moved.leaves.positions[a] - moved.leaves.positions[b]).length();
                assert!((before - after).abs() < 1e-4 * before.max(1.0));
            }
        }
        if target == 0 {
            // The rest pose moves nothing (normals renormalised: ulps).
            for (m, r) in [(&moved.bark, &tree.bark), (&moved.leaves, &tree.leaves)] {
                for (a, b) in m.positions.iter().zip(&r.positions) {
                    assert!((*a - *b).length() < 1e-6, "rest pose moved {b} to {a}");
                }
                for (a, b) in m.normals.iter().zip(&r.normals) {
                    assert!((*a - *b).length() < 1e-6, "rest pose turned {b} to {a}");
                }
            }
        }
    }
    assert!(
        sim.measure().max_bend_degrees > 1.0,
        "the wind bent the tree"
    );
}

#[test]
fn deformed_bark_never_cracks_small_tree() {
    let (sk, alpha) = grown("small-tree", 6, Mode::Deterministic);
    let tree = mesh::build(&sk, alpha, &MeshOptions::default()).unwrap();
    assert_eq!(check::check(&tree.bark).duplicate_vertices, 0);
    run_checks(&sk, alpha, "small-tree 6");
}

#[test]
fn deformed_bark_never_cracks_stochastic_and_other_presets() {
    let (sk, alpha) = grown("small-tree", 5, Mode::Stochastic { seed: 3 });
    run_checks(&sk, alpha, "small-tree stochastic 5");
    let tree = mesh::build(&sk, alpha, &MeshOptions::default()).unwrap();
    assert_eq!(check::check(&tree.bark).duplicate_vertices, 0);
    for name in ["fan-tree", "willow"] {
        let g = preset::get(name).unwrap();
        let (sk, alpha) = grown(name, g.iterations.min(4), Mode::Deterministic);
        run_checks(&sk, alpha, name);
    }
}

#[test]
fn joints_of_a_branch_and_its_parent_meet_after_deformation() {
    // A t = 0 ring is its parent's t = 1 ring: the same vertices. So the bark
    // stays closed; here also check that ring vertices weighted fully to one
    // node move rigidly with it.
    let (sk, alpha) = grown("small-tree", 4, Mode::Deterministic);
    let tree = mesh::build(&sk, alpha, &MeshOptions::default()).unwrap();
    let mut sim = Sim::new(&sk, SimParams::tp3()).unwrap();
    sim.steps(300).unwrap();
    let pose = sim.pose();
    let moved = deform(&tree.bark, &pose).unwrap();
    for v in 0..tree.bark.vertex_count() {
        let [j0, _] = tree.bark.joints[v];
        if tree.bark.weights[v][0] == 1.0 {
            let want = pose
                .affine(j0 as usize)
                .transform_point3(tree.bark.positions[v]);
            assert!((moved.positions[v] - want).length() < 1e-5);
        }
    }
}

#[test]
fn the_d2_scene_runs_welded_in_the_wind_without_cracks() {
    let spec = sylva::scene::SceneSpec::of(sylva::scene::SceneId::D2);
    let trees = spec.grow(0).unwrap();
    let t = &trees[0].tree;
    let sk = t.skeleton();
    let opts = spec.mesh.with_junctions(mesh::Junctions::Welded);
    let alpha = preset::get(spec.preset).unwrap().alpha as f32;
    let rest = check::check(&mesh::build(sk, alpha, &opts).unwrap().bark);
    assert_eq!(
        (rest.non_manifold_edges, rest.boundary_edges),
        (0, 0),
        "{rest:?}"
    );
    run_checks_with(sk, alpha, "d2 welded", &opts);
}
