//! Rewriting and turtle throughput on SmallTree, one core and all cores;
//! parametric rewriting (`turtle: abop`) of ABOP fig. 2.6's grammar,
//! context-sensitive and stochastic parametric rewriting, and the ABOP turtle.

// `criterion_group!` defines a public function it cannot document.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sylva::lsystem::{derive, parse, Grammar, Mode, RewriteOptions, Text};
use sylva::turtle::{abop, interpret, TurtleParams};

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

/// Times `g` rewritten `iterations` times, on one thread and on all,
/// counting the final string's modules.
fn rewrite_group(c: &mut Criterion, group: &str, g: &Grammar, iterations: u32, mode: Mode) {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let opts = RewriteOptions::new(iterations, mode);
    let len = derive(g, &opts).unwrap().symbols.len() as u64;
    let mut group = c.benchmark_group(group);
    group.sample_size(20);
    group.throughput(Throughput::Elements(len));
    let id = format!("{iterations}it/{len}");
    group.bench_function(BenchmarkId::new("1-thread", &id), |b| {
        b.iter(|| one.install(|| derive(g, &opts).unwrap()))
    });
    group.bench_function(BenchmarkId::new("all-threads", &id), |b| {
        b.iter(|| derive(g, &opts).unwrap())
    });
    group.finish();
}

fn parametric(c: &mut Criterion) {
    // Honda's tree (three rules, two parameters each), to 458,746 modules.
    let honda = sylva::preset::get("honda-2.6a").unwrap();
    rewrite_group(c, "parametric/honda-2.6a", &honda, 16, Mode::Deterministic);

    // The same tree with stochastic groups and rand() in the successors.
    let text = "turtle: abop
define: r1 = 0.9
define: r2 = 0.6
define: wr = 0.707
axiom: A(1, 10)
A(l, w) ->(0.5) !(w)F(l)[&(45)B(l*r2, w*wr)]/(137.5)A(l*r1, w*wr)
A(l, w) ->(0.5) !(w)F(l*rand(0.9, 1.1))[&(40 + rand(0, 10))B(l*r2, w*wr)]/(137.5)A(l*r1, w*wr)
B(l, w) ->(0.7) !(w)F(l)[-(45)$C(l*r2, w*wr)]C(l*r1, w*wr)
B(l, w) ->(0.3) !(w)F(l)[+(45)$C(l*r2, w*wr)]C(l*r1, w*wr)
C(l, w) -> !(w)F(l)[+(45)$B(l*r2, w*wr)]B(l*r1, w*wr)
";
    let g = parse(text, "stochastic").unwrap();
    rewrite_group(
        c,
        "parametric/stochastic",
        &g,
        16,
        Mode::Stochastic { seed: 1 },
    );

    // Context: every F of Honda's 16-iteration tree looks at its neighbours
    // (skipping branches, stepping out of them, ignoring the turns).
    let d = derive(&honda, &RewriteOptions::new(16, Mode::Deterministic)).unwrap();
    let axiom = Text {
        symbols: &d.symbols,
        params: d.params.as_ref().unwrap(),
    };
    let text = format!(
        "turtle: abop\nignore: ! & / $ - +\naxiom: {axiom}\nF(a) < F(b) > F(c) -> F((a + b + c) / 3)\nF(a) < F(b) -> F((a + b) / 2)\n"
    );
    let g = parse(&text, "context").unwrap();
    rewrite_group(c, "parametric/context", &g, 1, Mode::Deterministic);

    // The ABOP turtle on Honda's 16-iteration tree.
    let params = abop::AbopParams::of(&honda);
    let values = d.params.as_ref().unwrap();
    let mut group = c.benchmark_group("turtle/honda-2.6a");
    group.sample_size(20);
    group.throughput(Throughput::Elements(d.symbols.len() as u64));
    group.bench_function("16it", |b| {
        b.iter(|| abop::interpret(&d.symbols, values, &params).unwrap())
    });
    group.finish();
}

criterion_group!(benches, rewrite, turtle, parametric);
criterion_main!(benches);
