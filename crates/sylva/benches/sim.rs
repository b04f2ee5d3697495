//! Simulation and deformation throughput on the mesh issue's large tree
//! (SmallTree, deterministic, 14 iterations, simplified), one core and all cores.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::sim::{Sim, SimParams};
use sylva::turtle::{interpret, TurtleParams};
use sylva::Skeleton;

fn tree(iterations: u32) -> Skeleton {
    let g = sylva::preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(iterations, Mode::Deterministic)).unwrap();
    interpret(&d.symbols, &TurtleParams::of(&g))
        .unwrap()
        .simplified(1e-4)
}

fn one_thread() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
}

fn step(c: &mut Criterion) {
    let one = one_thread();
    let mut group = c.benchmark_group("sim/step");
    for iterations in [7u32, 14] {
        let sk = tree(iterations);
        let mut sim = Sim::new(&sk, SimParams::default()).unwrap();
        sim.steps(100); // out of rest, into the wind
        group.throughput(Throughput::Elements(sk.len() as u64));
        let id = format!("small-tree-{iterations}it-{}nodes", sk.len());
        group.bench_function(BenchmarkId::new("1-thread", &id), |b| {
            b.iter(|| one.install(|| sim.step()))
        });
        group.bench_function(BenchmarkId::new("all-threads", &id), |b| {
            b.iter(|| sim.step())
        });
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
