//! Mesh building throughput on the workload: SmallTree, deterministic,
//! 14 iterations (163,840 nodes), L = 4, R = 8, leaves on (cutoff 0.1,
//! density 10), on one core and on all cores; welded against shared-ring
//! junctions on the same tree; plus the peak memory the build uses beyond the
//! meshes it returns, measured by a counting allocator. Leaf cards against
//! today's triangles on SmallTree 11 iterations and on norway-spruce with
//! its own leaves, per leaf.

// `criterion_group!` defines a public function it cannot document.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::mesh::{
    self, cards, hermite, leaves, rough, welded, CardOptions, Junctions, LeafShape, MeshOptions,
    Model,
};
use sylva::turtle::{interpret, TurtleParams};
use sylva::Skeleton;

/// Counts live heap bytes and their peak.
struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

/// Counts `size` more live bytes.
fn grew(size: usize) {
    let now = LIVE.fetch_add(size, Relaxed) + size;
    PEAK.fetch_max(now, Relaxed);
}

// Zeroed allocations and reallocations go to the system's own (calloc's
// fresh zero pages, mremap), as without the counter: the defaults would
// zero and copy by hand, and the timings would not be the real program's.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = System.alloc(l);
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = System.alloc_zeroed(l);
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, size: usize) -> *mut u8 {
        let q = System.realloc(p, l, size);
        if !q.is_null() {
            LIVE.fetch_sub(l.size(), Relaxed);
            grew(size);
        }
        q
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l);
        LIVE.fetch_sub(l.size(), Relaxed);
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

fn workload() -> (Skeleton, f32, MeshOptions) {
    let g = sylva::preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(14, Mode::Deterministic)).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
    assert_eq!(sk.len(), 163_840);
    let opts = MeshOptions::new()
        .with_model(Model::Hermite)
        .with_length_divisions(4)
        .with_radial_divisions(8);
    (sk, g.alpha as f32, opts)
}

fn bytes_of(m: &mesh::Mesh) -> usize {
    m.positions.capacity() * 12
        + m.normals.capacity() * 12
        + m.uvs.capacity() * 8
        + m.tangents.capacity() * 16
        + m.joints.capacity() * 8
        + m.weights.capacity() * 8
        + m.indices.capacity() * 4
}

/// Prints the build's peak heap use beyond the skeleton and the result.
fn report_memory(sk: &Skeleton, alpha: f32, opts: &MeshOptions) {
    let before = LIVE.load(Relaxed);
    PEAK.store(before, Relaxed);
    let t = mesh::build(sk, alpha, opts).unwrap();
    let peak = PEAK.load(Relaxed) - before;
    let out = bytes_of(&t.bark) + bytes_of(&t.leaves);
    let vertices = t.bark.vertex_count() + t.leaves.vertex_count();
    eprintln!(
        "memory: meshes {:.1} MB ({} vertices, {} bark + {} leaf triangles); peak {:.1} MB; \
         beyond the meshes {:.1} MB = {:.2} bytes per output vertex",
        out as f64 / 1e6,
        vertices,
        t.bark.triangle_count(),
        t.leaves.triangle_count(),
        peak as f64 / 1e6,
        (peak - out) as f64 / 1e6,
        (peak - out) as f64 / vertices as f64
    );
}

fn meshes(c: &mut Criterion) {
    let (sk, alpha, opts) = workload();
    report_memory(&sk, alpha, &opts);
    let welded_opts = opts.with_junctions(Junctions::Welded);
    eprint!("welded: ");
    report_memory(&sk, alpha, &welded_opts);
    let (v, t, rep) = welded::counts(&sk, 4, 8);
    eprintln!("welded bark: {v} vertices, {t} triangles, {rep:?}");
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let counts = mesh::Counts::of(&sk, alpha, &opts);
    let mut group = c.benchmark_group("mesh/small-tree-14");
    group.sample_size(10);

    group.throughput(Throughput::Elements(counts.bark_triangles));
    let all = rayon::ThreadPoolBuilder::new().build().unwrap();
    for (name, pool) in [("1-thread", &one), ("all-threads", &all)] {
        group.bench_function(BenchmarkId::new("hermite-bark", name), |b| {
            b.iter(|| pool.install(|| hermite::bark(&sk, 4, 8)))
        });
        group.throughput(Throughput::Elements(t));
        group.bench_function(BenchmarkId::new("welded-bark", name), |b| {
            b.iter(|| pool.install(|| welded::bark(&sk, 4, 8)))
        });
        group.throughput(Throughput::Elements(counts.bark_triangles));
        group.bench_function(BenchmarkId::new("build-with-leaves", name), |b| {
            b.iter(|| pool.install(|| mesh::build(&sk, alpha, &opts).unwrap()))
        });
        // A rebuild into the meshes of the last one (a viewer regrowing a
        // tree): the same work without faulting in fresh pages.
        let mut reused = hermite::bark(&sk, 4, 8);
        group.bench_function(BenchmarkId::new("hermite-bark-reused", name), |b| {
            b.iter(|| pool.install(|| hermite::bark_into(&sk, 4, 8, &mut reused)))
        });
    }
    group.throughput(Throughput::Elements(4 * 8 * sk.len() as u64));
    group.bench_function(BenchmarkId::new("rough-bark", "all-threads"), |b| {
        b.iter(|| rough::bark(&sk, 8))
    });
    group.throughput(Throughput::Elements(counts.leaf_triangles));
    for (name, pool) in [("1-thread", &one), ("all-threads", &all)] {
        group.bench_function(BenchmarkId::new("leaves", name), |b| {
            b.iter(|| pool.install(|| leaves::leaves(&sk, alpha, 0.1, 10, LeafShape::Triangle, 0)))
        });
    }
    group.finish();
}

/// Cards (single and crossed) against triangles, throughput in leaves.
fn leaf_kinds(c: &mut Criterion) {
    let g = sylva::preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(11, Mode::Deterministic)).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
    let alpha = g.alpha as f32;
    let leafy = mesh::options::leafy_branches(&sk, alpha, 0.1);
    let mut group = c.benchmark_group("leaves/small-tree-11");
    group.sample_size(20);
    group.throughput(Throughput::Elements(leafy * 10));
    group.bench_function("triangles", |b| {
        b.iter(|| leaves::leaves(&sk, alpha, 0.1, 10, LeafShape::Triangle, 0))
    });
    for (name, crossed) in [("cards", false), ("cards-crossed", true)] {
        let opts = CardOptions::default().with_crossed(crossed);
        group.bench_function(name, |b| {
            b.iter(|| cards::cards(&sk, alpha, 0.1, 10, &opts, 0))
        });
    }
    group.finish();
}

fn checks(c: &mut Criterion) {
    let g = sylva::preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(10, Mode::Deterministic)).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
    let m = hermite::bark(&sk, 4, 8);
    let mut group = c.benchmark_group("check/small-tree-10");
    group.sample_size(10);
    group.throughput(Throughput::Elements(m.triangle_count() as u64));
    group.bench_function("hermite-bark", |b| b.iter(|| mesh::check::check(&m)));
    group.finish();
}

/// Cards against triangles on a species preset's own tree and leaves
/// (its grammar's density, cutoff and card size), throughput in leaves.
fn species_leaves(c: &mut Criterion) {
    let grown = sylva::Tree::from_preset("norway-spruce")
        .unwrap()
        .grow()
        .unwrap();
    let (sk, alpha) = (grown.skeleton(), grown.alpha());
    let look = grown.grammar().look;
    let opts = look.dress(MeshOptions::new());
    let (cutoff, density) = (opts.leaves_cutoff, opts.leaves_density);
    let leafy = mesh::options::leafy_branches(sk, alpha, cutoff);
    let mut group = c.benchmark_group("leaves/norway-spruce");
    group.sample_size(20);
    group.throughput(Throughput::Elements(leafy * density as u64));
    group.bench_function("triangles", |b| {
        b.iter(|| leaves::leaves(sk, alpha, cutoff, density, LeafShape::Triangle, 0))
    });
    for (name, crossed) in [("cards", false), ("cards-crossed", true)] {
        let cards_opts = opts.cards.with_crossed(crossed);
        group.bench_function(name, |b| {
            b.iter(|| cards::cards(sk, alpha, cutoff, density, &cards_opts, 0))
        });
    }
    group.finish();
}

criterion_group!(benches, meshes, leaf_kinds, species_leaves, checks);
criterion_main!(benches);
