//! Simulation and deformation throughput on the mesh issue's large tree
//! (SmallTree, deterministic, 14 iterations, simplified), one core and all cores.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::sim::{deform_into, Sim, SimParams};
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
            one.install(|| b.iter(|| sim.step()))
        });
        group.bench_function(BenchmarkId::new("all-threads", &id), |b| {
            b.iter(|| sim.step())
        });
    }
    group.finish();
}

fn deform(c: &mut Criterion) {
    let one = one_thread();
    let g = sylva::preset::get("small-tree").unwrap();
    let sk = tree(14);
    // The mesh issue's large tree: L = 4, R = 8, leaves on.
    let opts = sylva::mesh::MeshOptions::new().with_radial_divisions(8);
    let mesh = sylva::mesh::build(&sk, g.alpha as f32, &opts).unwrap();
    let mut sim = Sim::new(&sk, SimParams::default()).unwrap();
    sim.steps(100);
    let pose = sim.pose();
    let mut group = c.benchmark_group("sim/deform");
    group.sample_size(20);
    for (name, m) in [("bark", &mesh.bark), ("leaves", &mesh.leaves)] {
        let (mut p, mut n) = (Vec::new(), Vec::new());
        group.throughput(Throughput::Elements(m.vertex_count() as u64));
        let id = format!("small-tree-14it-{name}-{}vertices", m.vertex_count());
        group.bench_function(BenchmarkId::new("1-thread", &id), |b| {
            one.install(|| b.iter(|| deform_into(m, &pose, &mut p, &mut n).unwrap()))
        });
        group.bench_function(BenchmarkId::new("all-threads", &id), |b| {
            b.iter(|| deform_into(m, &pose, &mut p, &mut n).unwrap())
        });
    }
    group.throughput(Throughput::Elements(sk.len() as u64));
    group.bench_function("write-pose/small-tree-14it", |b| {
        let mut pose = pose.clone();
        b.iter(|| sim.write_pose(&mut pose))
    });
    group.finish();
}

criterion_group!(benches, step, deform);
criterion_main!(benches);
