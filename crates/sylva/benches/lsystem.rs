//! Rewriting and turtle throughput on SmallTree, one core and all cores.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::turtle::{interpret, TurtleParams};

fn rewrite(c: &mut Criterion) {
    let g = sylva::preset::get("small-tree").unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("rewrite/small-tree");
    group.sample_size(10);
    for (mode_name, mode) in [
        ("deterministic", Mode::Deterministic),
        ("stochastic", Mode::Stochastic { seed: 1 }),
    ] {
        for iterations in [18u32, 20] {
            let opts = RewriteOptions::new(iterations, mode);
            let len = derive(&g, &opts).unwrap().symbols.len() as u64;
            group.throughput(Throughput::Elements(len));
            let id = format!("{mode_name}/{iterations}it");
            group.bench_function(BenchmarkId::new("1-thread", &id), |b| {
                b.iter(|| one.install(|| derive(&g, &opts).unwrap()))
            });
            group.bench_function(BenchmarkId::new("all-threads", &id), |b| {
                b.iter(|| derive(&g, &opts).unwrap())
            });
        }
    }
    group.finish();
}

fn turtle(c: &mut Criterion) {
    let g = sylva::preset::get("small-tree").unwrap();
    let symbols = derive(&g, &RewriteOptions::new(16, Mode::Deterministic))
        .unwrap()
        .symbols;
    let params = TurtleParams::of(&g);
    let mut group = c.benchmark_group("turtle/small-tree");
    group.sample_size(10);
    group.throughput(Throughput::Elements(symbols.len() as u64));
    group.bench_function("16it", |b| b.iter(|| interpret(&symbols, &params).unwrap()));
    let sk = interpret(&symbols, &params).unwrap();
    group.throughput(Throughput::Elements(sk.len() as u64));
    group.bench_function("simplify/16it", |b| b.iter(|| sk.simplified(1e-4)));
    group.finish();
}

criterion_group!(benches, rewrite, turtle);
criterion_main!(benches);
