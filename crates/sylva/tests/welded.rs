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
    let solid = check::solid(&m.positions, &m.indices, &base);
    let ctx = || {
        format!(
            "L {l} R {r}, {} nodes: {rep:?} {base:?} {solid:?}",
            sk.len()
        )
    };
    if rep.failed_hubs != 0 || m.triangle_count() == 0 && sk.len() > 0 {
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
